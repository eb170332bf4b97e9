//! The Blender-built fixtures are what `tests/fixtures/blender/make_rigs.py` builds: Blender
//! (Debian's `blender`, headless) rebuilds every rig bone by bone and exports it with its own
//! glTF exporter, and rigmap loads and maps the result exactly as it does the committed file.
//!
//! Needs `blender` on PATH (and `python3-numpy`, which Blender's glTF exporter imports). Where
//! it is missing the test says so and passes, unless `RIGMAP_REQUIRE_PEERS=1` (set by
//! `.ci/run`), which makes a missing peer a failure.

mod common;

use std::process::Command;

use common::*;

#[test]
fn blender_rebuilds_the_committed_rigs() {
    let Some(blender) = peer("blender", "apt-get install blender python3-numpy") else {
        return;
    };
    let out = std::env::temp_dir().join(format!("rigmap-blender-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let script = fixture("blender/make_rigs.py");
    let run = Command::new(blender)
        .args([
            "-b",
            "--factory-startup",
            "--python-exit-code",
            "1",
            "--python",
        ])
        .arg(&script)
        .arg("--")
        .arg(&out)
        .output()
        .expect("run blender");
    let log = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "blender failed:\n{log}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    for rig in ["biped", "quadruped", "bird", "mixamo"] {
        let fresh = out.join(format!("{rig}.glb"));
        let committed = fixture(&format!("blender/{rig}.glb"));
        let (a, b) = (load(&fresh), load(&committed));
        assert_eq!(a.bones.len(), b.bones.len(), "{rig}");
        for (x, y) in a.bones.iter().zip(&b.bones) {
            assert_eq!((&x.name, x.parent), (&y.name, y.parent), "{rig}");
            assert!(
                (x.head - y.head).norm() < 1e-5 && (x.tail - y.tail).norm() < 1e-5,
                "{rig} {}",
                x.name
            );
        }
        let (ma, mb) = (map(&fresh), map(&committed));
        let pairs = |m: &rigmap::mapping::Mapping| {
            m.pairs
                .iter()
                .map(|p| (p.armature_bone, p.human_bone))
                .collect::<Vec<_>>()
        };
        assert_eq!(pairs(&ma), pairs(&mb), "{rig}");
    }
    std::fs::remove_dir_all(&out).ok();
}
