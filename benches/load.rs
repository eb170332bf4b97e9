//! Loading and mapping at scale: `rigmap map`'s whole path (read the file, build the armature,
//! run the scorer) and the retargeting plan `rigmap check` and `run` build from it, for TOML and
//! glTF armatures of 10⁴ and 10⁵ bones, in the shapes that are worst for a loader that walks
//! parents (one chain listed leaf first; one root with every other bone its child; a spine
//! with a one-bone limb on every bone).
//! `RIGMAP_BENCH_MILLION=1` adds a single timed run at 10⁶ bones per file kind, each in a
//! fresh process, with the peak memory of loading and mapping, then of the plan.

use std::path::{Path, PathBuf};
use std::time::Instant;

use criterion::{BenchmarkId, Criterion, criterion_group};
use rigmap::armature::Armature;
use rigmap::armature::synthetic::{Shape, gltf_file, toml_file};
use rigmap::mapping::{Choices, MappingSettings, map};
use rigmap::retarget::{self, Plan};
use rigmap::skeleton::Profile;

fn write(dir: &Path, bones: usize, shape: Shape, ext: &str) -> PathBuf {
    let path = dir.join(format!("{shape:?}-{bones}.{ext}"));
    if !path.exists() {
        let text = match ext {
            "toml" => toml_file(bones, shape),
            _ => gltf_file(bones, shape),
        };
        std::fs::write(&path, text).unwrap();
    }
    path
}

fn load_and_map(path: &Path) -> (Armature, rigmap::mapping::Mapping) {
    let arm = Armature::load(path, None).unwrap();
    let m = map(
        &arm,
        Profile::KinectV1.skeleton(),
        &MappingSettings::default(),
        &Choices::default(),
    );
    (arm, m)
}

/// What `rigmap check` and `run` add: the retargeting plan.
fn load_map_and_plan(path: &Path) -> usize {
    let (arm, m) = load_and_map(path);
    Plan::new(&arm, &m, &retarget::RetargetSettings::default(), &[]).len()
}

fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join("rigmap-bench-load");
    std::fs::create_dir_all(&dir).unwrap();
    let mut group = c.benchmark_group("load_and_map");
    group.sample_size(10);
    for bones in [10_000, 100_000] {
        for (shape, ext) in [
            (Shape::Chain, "toml"),
            (Shape::Flat, "toml"),
            (Shape::Comb, "toml"),
            (Shape::Chain, "gltf"),
            (Shape::Flat, "gltf"),
            (Shape::Comb, "gltf"),
        ] {
            let path = write(&dir, bones, shape, ext);
            group.bench_with_input(
                BenchmarkId::new(format!("{ext}-{shape:?}"), bones),
                &path,
                |b, path| b.iter(|| load_map_and_plan(path)),
            );
        }
    }
    group.finish();
    if std::env::var("RIGMAP_BENCH_MILLION").is_ok_and(|v| v == "1") {
        for (shape, ext) in [
            (Shape::Chain, "gltf"),
            (Shape::Flat, "gltf"),
            (Shape::Comb, "gltf"),
            (Shape::Chain, "toml"),
            (Shape::Flat, "toml"),
            (Shape::Comb, "toml"),
        ] {
            let path = write(&dir, 1_000_000, shape, ext);
            // Each in a process of its own, as `rigmap map` or `check` would run: memory the
            // allocator kept from the runs above would count in this one's peak otherwise.
            let out = std::process::Command::new(std::env::current_exe().unwrap())
                .env(ONE, &path)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            print!(
                "load_and_map/{ext}-{shape:?}/1000000: {}",
                String::from_utf8_lossy(&out.stdout)
            );
        }
    }
}

/// Names the file a child process loads, maps and plans once, reporting times and peaks.
const ONE: &str = "RIGMAP_BENCH_ONE";

fn one(path: &Path) {
    let t = Instant::now();
    let (arm, m) = load_and_map(path);
    let (took, peak) = (t.elapsed().as_secs_f64(), peak_rss_mb());
    let t = Instant::now();
    let n = Plan::new(&arm, &m, &retarget::RetargetSettings::default(), &[]).len();
    println!(
        "{took:.2} s, peak memory {peak:.0} MiB; the plan of {n} bones {:.2} s more, peak {:.0} MiB",
        t.elapsed().as_secs_f64(),
        peak_rss_mb()
    );
}

criterion_group!(benches, bench);

fn main() {
    match std::env::var_os(ONE) {
        Some(path) => one(Path::new(&path)),
        None => {
            benches();
            Criterion::default().configure_from_args().final_summary();
        }
    }
}
