//! `rigmap map` cost against armature size: the whole scorer (similarity, every step, both
//! assignment passes) for synthetic creatures of 10 to 2000 bones onto kinect-v1.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rigmap::armature::synthetic::creature;
use rigmap::mapping::{Choices, MappingSettings, map};
use rigmap::skeleton::Profile;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("map");
    let settings = MappingSettings::default();
    let choices = Choices::default();
    let skeleton = Profile::KinectV1.skeleton();
    for bones in [10, 100, 1000, 2000] {
        let arm = creature(bones, 1);
        group.bench_with_input(BenchmarkId::from_parameter(bones), &arm, |b, arm| {
            b.iter(|| map(arm, skeleton, &settings, &choices))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
