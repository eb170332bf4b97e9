//! Per-frame cost of retargeting: one CMU walk frame into the tracker, the armature posed
//! (rotations, options, filters, forward kinematics), for synthetic creatures of 20, 50 and
//! 200 bones with spread on (so long chains are driven too), in both modes.

use std::path::Path;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rigmap::armature::synthetic::creature;
use rigmap::mapping::{Choices, MappingSettings, map};
use rigmap::retarget::{Mode, Plan, RetargetSettings, Retargeter};
use rigmap::source::bvh;

fn bench(c: &mut Criterion) {
    let walk = bvh::read(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/bvh/cmu_131_01_start_walk_stop.bvh"),
        bvh::Units::Auto,
    )
    .expect("the CMU walk in tests/data");
    let map_settings = MappingSettings {
        spread: true,
        ..MappingSettings::default()
    };
    let mut group = c.benchmark_group("retarget");
    for mode in [Mode::Transfer, Mode::Match] {
        for bones in [20, 50, 200] {
            let arm = creature(bones, 2);
            let m = map(
                &arm,
                walk.profile.skeleton(),
                &map_settings,
                &Choices::default(),
            );
            let settings = RetargetSettings {
                mode,
                ..RetargetSettings::default()
            };
            let mut r = Retargeter::new(Plan::new(&arm, &m, &settings, &[]));
            let mut k = 0;
            group.bench_with_input(BenchmarkId::new(mode.name(), bones), &bones, |b, _| {
                b.iter(|| {
                    k = (k + 1) % walk.frames.len();
                    r.step(&walk.frames[k]).bones[0].rotation
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
