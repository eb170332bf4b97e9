//! rigmap's Blender add-on (`tools/blender/rigmap_addon.py`) in Debian's headless Blender:
//! Blender builds a puppet bone by bone and the add-on exports it; rigmap loads it (rest
//! frames against Blender's own rest matrices, locks, IK limits, rotation modes), maps it (IK
//! limits change what the scorer sees), retargets onto it within the limits; then `rigmap run`
//! drives it over OSC, the stream is recorded, and the add-on's live receiver, fed that stream
//! inside Blender, poses the bones exactly as rigmap sent them.

mod common;

use std::collections::BTreeMap;
use std::net::UdpSocket;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use rigmap::armature::{Armature, AxisMotion, blender_to_armature};
use rigmap::config::{Config, Overrides};
use rigmap::pipeline::Pipeline;
use rigmap::rotation::euler::EulerOrder;
use rigmap::skeleton::Profile;
use rigmap::source::bvh;

fn blender(args: &[&str], blend: Option<&Path>) -> Option<String> {
    let tool = peer("blender", "apt-get install blender python3-numpy")?;
    let mut cmd = Command::new(tool);
    cmd.arg("-b");
    if let Some(b) = blend {
        cmd.arg(b);
    } else {
        cmd.arg("--factory-startup");
    }
    let o = cmd
        .args(["--python-exit-code", "1", "--python"])
        .arg(fixture("blender/addon_test.py"))
        .arg("--")
        .args(args)
        .output()
        .expect("run blender");
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "blender {args:?} failed:\n{log}");
    Some(log)
}

#[test]
fn the_add_on_exports_what_rigmap_needs_and_previews_what_rigmap_sends() {
    let dir = std::env::temp_dir().join(format!("rigmap-addon-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let Some(_) = blender(&["build", dir.to_str().unwrap()], None) else {
        return;
    };

    // Rest frames: the bone's axes as Blender has them (its rest matrix, roll included), in
    // rigmap's armature space.
    let a = Armature::load(&dir.join("puppet.toml"), None).unwrap();
    assert_eq!(a.name, "puppet");
    assert_eq!(a.bones.len(), 15);
    let rest: BTreeMap<String, [[f64; 3]; 3]> =
        serde_json::from_str(&std::fs::read_to_string(dir.join("rest.json")).unwrap()).unwrap();
    for b in &a.bones {
        let m = rest[&b.name];
        let r = Rotation3::from_matrix_unchecked(Matrix3::from_fn(|i, j| m[i][j]));
        let want = blender_to_armature() * UnitQuaternion::from_rotation_matrix(&r);
        assert!(
            want.angle_to(&b.rest) < 1e-5,
            "{}: rest frame off by {} rad",
            b.name,
            want.angle_to(&b.rest)
        );
    }
    // Locks, IK locks and limits, rotation modes.
    let bone = |a: &Armature, n: &str| a.bones[a.bone_index(n).unwrap()].clone();
    let elbow = bone(&a, "forearm.L");
    assert_eq!(elbow.motion.rotation[1], AxisMotion::Locked);
    assert_eq!(elbow.motion.rotation[2], AxisMotion::Locked);
    match elbow.motion.rotation[0] {
        AxisMotion::Limited { min_deg, max_deg } => {
            assert!((min_deg + 5.0).abs() < 1e-4 && (max_deg - 140.0).abs() < 1e-4)
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(bone(&a, "tail").motion.rotation[1], AxisMotion::Locked);
    assert!(matches!(
        bone(&a, "head").motion.rotation[1],
        AxisMotion::Limited { .. }
    ));
    assert!(
        bone(&a, "hips").motion.inferred,
        "no locks or limits: free, as rigmap assumes"
    );
    assert_eq!(bone(&a, "neck").euler, Some(EulerOrder::Yzx));
    assert_eq!(bone(&a, "thigh.L").euler, Some(EulerOrder::Zxy));
    assert_eq!(bone(&a, "upper_arm.L").euler, None, "quaternion");

    // The same rig without its IK settings: the scorer sees other degrees of freedom.
    let free = Armature::load(&dir.join("puppet_free.toml"), None).unwrap();
    assert_eq!(bone(&free, "forearm.L").motion.rotation_dof(), 3);
    let m_limited = map_with(
        &dir.join("puppet.toml"),
        Profile::KinectV1,
        &Default::default(),
    );
    let m_free = map_with(
        &dir.join("puppet_free.toml"),
        Profile::KinectV1,
        &Default::default(),
    );
    let k = a.bone_index("forearm.L").unwrap();
    assert_eq!((m_limited.armature.dof[k], m_free.armature.dof[k]), (1, 3));
    let row = |m: &rigmap::mapping::Mapping| -> Vec<f64> {
        (0..m.human.len()).map(|j| m.constraint(k, j)).collect()
    };
    assert_ne!(row(&m_limited), row(&m_free));
    assert_eq!(human(&m_limited, "forearm.L"), Some("forearm.L"));
    assert_eq!(human(&m_limited, "shin.R"), Some("shin.R"));

    // Retargeting respects the limits: on a real walk, the elbows and knees only bend, within
    // −5..140°, and the head turns within ±70°.
    let config_text = |source: &str, out: &str| {
        format!(
            "[armature]\nfile = {:?}\n\n{source}\n{out}",
            dir.join("puppet.toml").display().to_string()
        )
    };
    let c = Config::from_str(
        &config_text("", ""),
        &dir.join("rigmap.toml"),
        &Overrides::default(),
    )
    .unwrap();
    let mut p = Pipeline::new(&c);
    let walk = bvh::read(
        &third_party("bvh/cmu_131_01_start_walk_stop.bvh"),
        bvh::Units::Auto,
    )
    .unwrap();
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for f in &walk.frames {
        let pose = p.retargeter.step(f);
        for n in ["forearm.L", "forearm.R", "shin.L", "shin.R"] {
            let e = pose.bones[a.bone_index(n).unwrap()].euler_deg;
            assert!(
                e[1].abs() < 1e-6 && e[2].abs() < 1e-6,
                "{n} turned about a locked axis: {e:?}"
            );
            assert!((-5.0 - 1e-6..=140.0 + 1e-6).contains(&e[0]), "{n}: {e:?}");
            lo = lo.min(e[0]);
            hi = hi.max(e[0]);
        }
        let h = pose.bones[a.bone_index("head").unwrap()].euler_deg;
        assert!(h[1].abs() <= 70.0 + 1e-6, "head: {h:?}");
    }
    assert!(hi - lo > 20.0, "the knees and elbows bend: {lo}..{hi}");

    // The mapping view: rigmap map --json, run from Blender, colours the bones by human limb.
    let log = blender(
        &["mapping", env!("CARGO_BIN_EXE_rigmap")],
        Some(&dir.join("puppet.blend")),
    )
    .unwrap();
    for line in [
        "colour forearm.L forearm.L rigmap arm.L THEME01",
        "colour shin.R shin.R rigmap leg.R THEME06",
        "colour hips spine rigmap body THEME09",
        "colour tail - - -",
    ] {
        assert!(log.contains(line), "{line}: {log}");
    }

    // Live: rigmap run replays the walk onto the puppet and sends OSC; the stream is recorded.
    let port = free_port();
    let sink = UdpSocket::bind(("127.0.0.1", port)).unwrap();
    sink.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let config = dir.join("live.toml");
    std::fs::write(
        &config,
        config_text(
            &format!(
                "[source]\nkind = \"replay\"\nfile = {:?}\n",
                third_party("bvh/cmu_131_01_start_walk_stop.bvh")
                    .display()
                    .to_string()
            ),
            &format!("[[output.osc]]\ndestinations = [\"127.0.0.1:{port}\"]\n"),
        ),
    )
    .unwrap();
    let mut run = Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args(["run", "--config", config.to_str().unwrap()])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut stream = Vec::new();
    let mut last: BTreeMap<String, [f64; 4]> = BTreeMap::new();
    let mut buf = [0u8; 65536];
    let start = Instant::now();
    let mut moving = 0;
    while start.elapsed() < Duration::from_secs(20) && (stream.len() < 300 || moving < 100) {
        let Ok(n) = sink.recv(&mut buf) else { continue };
        stream.extend_from_slice(&(n as u32).to_be_bytes());
        stream.extend_from_slice(&buf[..n]);
        // What was sent, decoded by rosc: the last rotation of each bone.
        let (_, packet) = rosc::decoder::decode_udp(&buf[..n]).unwrap();
        let rosc::OscPacket::Bundle(b) = packet else {
            panic!("a bundle per frame")
        };
        for m in b.content {
            let rosc::OscPacket::Message(m) = m else {
                continue;
            };
            let bone = m
                .addr
                .strip_prefix("/rigmap/puppet/")
                .and_then(|r| r.strip_suffix("/quat"))
                .unwrap()
                .to_string();
            let q: Vec<f64> = m
                .args
                .iter()
                .map(|a| f64::from(a.clone().float().unwrap()))
                .collect();
            if (q[0] - 1.0).abs() > 1e-3 {
                moving += 1;
            }
            last.insert(bone, [q[0], q[1], q[2], q[3]]);
        }
    }
    let _ = run.kill();
    let _ = run.wait();
    assert!(
        moving >= 100,
        "rigmap drove the puppet: {moving} rotations away from rest"
    );
    std::fs::write(dir.join("stream.bin"), &stream).unwrap();
    std::fs::write(
        dir.join("expected.json"),
        serde_json::to_string(&last).unwrap(),
    )
    .unwrap();
    let log = blender(
        &[
            "receive",
            dir.join("stream.bin").to_str().unwrap(),
            dir.join("expected.json").to_str().unwrap(),
        ],
        Some(&dir.join("puppet.blend")),
    )
    .unwrap();
    // Every driven bone, whatever its rotation mode, holds what rigmap sent last.
    // All 14: the head shares the neck's human bone (the trunk's spread along the neck).
    assert_eq!(last.len(), 14, "the driven bones: {:?}", last.keys());
    for name in last.keys() {
        assert!(log.contains(&format!("bone {name} ")), "{log}");
    }
    for mode in [
        "bone upper_arm.L QUATERNION",
        "bone upper_arm.R AXIS_ANGLE",
        "bone neck YZX",
        "bone thigh.L ZXY",
    ] {
        assert!(log.contains(mode), "{mode}: {log}");
    }
    assert!(log.contains("worst 0.00"), "{log}");
    std::fs::remove_dir_all(&dir).unwrap();
}
