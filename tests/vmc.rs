//! The VMC protocol against independent implementations written from its specification with
//! python-osc (`tests/peers/vmc_marionette.py`, `tests/peers/vmc_performer.py`): rigmap as a
//! performer drives a marionette, and a performer drives rigmap.

mod common;

use std::io::BufRead;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::run::{Rigmap, arm_bundle, lines};
use common::*;

fn config_file(name: &str, text: &str) -> tempfile::TempPath {
    let path = scratch_file("vmc", name, ".toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot: f64 = (0..3).map(|k| a[k] * b[k]).sum();
    let n = |v: [f64; 3]| (0..3).map(|k| v[k] * v[k]).sum::<f64>().sqrt();
    (dot / (n(a) * n(b))).clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn a_marionette_shows_the_performers_pose_within_a_degree() {
    let Some(python) = python_with("pythonosc", "pip install python-osc") else {
        return;
    };
    let (osc_port, vmc_port) = (free_port(), free_port());
    let config = config_file(
        "performer.toml",
        &format!(
            "[armature]\nfile = {:?}\n[source]\nkind = \"osc\"\nbind = \"127.0.0.1:{osc_port}\"\ncoordinates = \"millimetres\"\n",
            armature("dog.toml")
        ),
    );
    let mut marionette = Command::new(&python)
        .arg(root().join("tests/peers/vmc_marionette.py"))
        .args([&vmc_port.to_string(), "30", "--until-stdin-closes"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let out = lines(marionette.stdout.take().unwrap());
    assert_eq!(out.recv_timeout(Duration::from_secs(10)).unwrap(), "ready");
    let mut rigmap = Rigmap::start(
        &[
            "run",
            "--config",
            config.to_str().unwrap(),
            "--vmc-out",
            &format!("127.0.0.1:{vmc_port}"),
        ],
        &[],
    );
    rigmap.wait_log("running", Duration::from_secs(20));
    let sender = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let bundle = arm_bundle(1, 40.0);
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(3000) {
        sender.send_to(&bundle, ("127.0.0.1", osc_port)).unwrap();
        std::thread::sleep(Duration::from_millis(33));
    }
    // The performer lost, then a little more of the frames that say so.
    rigmap.wait_log("holding", Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(300));
    drop(marionette.stdin.take());
    let report = out.recv_timeout(Duration::from_secs(10)).unwrap();
    let _ = marionette.wait();
    rigmap.signal("TERM");
    rigmap.wait_exit(Duration::from_secs(10));
    let r: serde_json::Value = serde_json::from_str(&report).unwrap();
    assert_eq!(r["errors"], serde_json::json!([]), "{report}");
    assert!(r["max_bytes"].as_u64().unwrap() <= 1200, "{report}");
    // A frame (T once a frame) for each performer frame (30 a second for three seconds), then
    // on at the service's idle rate once they stop: never a gap.
    let frames = r["frames"].as_u64().unwrap();
    assert!((100..=260).contains(&frames), "{frames} frames: {report}");
    let oks = |v: &serde_json::Value| -> Vec<i64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_i64().unwrap())
            .collect()
    };
    let seen: Vec<Vec<i64>> = r["ok_seen"].as_array().unwrap().iter().map(oks).collect();
    assert!(
        seen.contains(&vec![1, 3, 0, 1]),
        "loaded, calibrated, normal, tracked: {seen:?}"
    );
    // The performer gone (the sender stopped a second before the end): tracking status 0.
    assert_eq!(oks(&r["ok"]), vec![1, 3, 0, 0]);
    let bones = r["bones"].as_object().unwrap();
    for b in [
        "Hips",
        "Spine",
        "Chest",
        "UpperChest",
        "Neck",
        "Head",
        "LeftShoulder",
        "LeftUpperArm",
        "LeftLowerArm",
        "LeftHand",
        "RightUpperArm",
        "LeftUpperLeg",
        "RightFoot",
        "LeftToes",
    ] {
        assert!(bones.contains_key(b), "{b} not sent: {report}");
    }
    let world = |b: &str| -> [f64; 3] {
        let v = r["world"][b]
            .as_array()
            .unwrap_or_else(|| panic!("{b}: {report}"));
        [0, 1, 2].map(|k| v[k].as_f64().unwrap())
    };
    let dir = |a: &str, b: &str| {
        let (p, q) = (world(a), world(b));
        [q[0] - p[0], q[1] - p[1], q[2] - p[2]]
    };
    // The performer's left arm, 40° up, toward the performer's left: Unity's -X.
    let a = 40f64.to_radians();
    let left_arm = [-a.cos(), a.sin(), 0.0];
    for (from, to, want) in [
        ("LeftUpperArm", "LeftLowerArm", left_arm),
        ("LeftLowerArm", "LeftHand", left_arm),
        ("RightUpperArm", "RightLowerArm", [1.0, 0.0, 0.0]),
        ("LeftUpperLeg", "LeftLowerLeg", [0.0, -1.0, 0.0]),
        ("Spine", "Neck", [0.0, 1.0, 0.0]),
    ] {
        let got = dir(from, to);
        let e = angle_deg(got, want);
        assert!(e < 1.0, "{from}→{to}: {e:.2}° off ({got:?}): {report}");
    }
}

#[test]
fn a_vmc_performer_drives_rigmap() {
    let Some(python) = python_with("pythonosc", "pip install python-osc") else {
        return;
    };
    let (vmc_port, osc_port) = (free_port(), free_port());
    let listener = std::net::UdpSocket::bind(("127.0.0.1", osc_port)).unwrap();
    listener
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let config = config_file(
        "marionette.toml",
        &format!(
            "[armature]\nfile = {:?}\n[source]\nkind = \"vmc\"\nbind = \"127.0.0.1:{vmc_port}\"\n\
             [[output.osc]]\ndestinations = [\"127.0.0.1:{osc_port}\"]\nrotation = \"none\"\npassthrough = true\npassthrough_coordinates = \"millimetres\"\n",
            armature("dog.toml")
        ),
    );
    let mut rigmap = Rigmap::start(&["run", "--config", config.to_str().unwrap()], &[]);
    rigmap.wait_log("running", Duration::from_secs(20));
    let mut performer = Command::new(&python)
        .arg(root().join("tests/peers/vmc_performer.py"))
        .args([&vmc_port.to_string(), "3", "40"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    // The OSCeleton joints rigmap passes on: sensor millimetres (the sensor facing the
    // performer, so its X is the performer's right).
    let mut joints = std::collections::HashMap::<String, [f64; 3]>::new();
    let mut buf = [0u8; 65536];
    let deadline = Instant::now() + Duration::from_secs(6);
    while Instant::now() < deadline {
        let Ok(n) = listener.recv(&mut buf) else {
            continue;
        };
        let Ok((_, rosc::OscPacket::Bundle(b))) = rosc::decoder::decode_udp(&buf[..n]) else {
            continue;
        };
        for p in b.content {
            if let rosc::OscPacket::Message(m) = p
                && m.addr == "/joint"
                && let [
                    rosc::OscType::String(j),
                    _,
                    rosc::OscType::Float(x),
                    rosc::OscType::Float(y),
                    rosc::OscType::Float(z),
                ] = m.args.as_slice()
            {
                joints.insert(j.clone(), [*x as f64, *y as f64, *z as f64]);
            }
        }
    }
    let mut said = String::new();
    let _ = std::io::BufReader::new(performer.stdout.take().unwrap()).read_line(&mut said);
    let _ = performer.wait();
    rigmap.signal("TERM");
    rigmap.wait_exit(Duration::from_secs(10));
    assert_eq!(said.trim(), "sent");
    let get = |j: &str| {
        *joints
            .get(j)
            .unwrap_or_else(|| panic!("no {j}: {joints:?}"))
    };
    let dir = |a: &str, b: &str| {
        let (p, q) = (get(a), get(b));
        [q[0] - p[0], q[1] - p[1], q[2] - p[2]]
    };
    // The avatar's left upper arm 40° up toward its left: the sensor's -X.
    let a = 40f64.to_radians();
    for (from, to, want) in [
        ("l_shoulder", "l_elbow", [-a.cos(), a.sin(), 0.0]),
        ("r_shoulder", "r_elbow", [1.0, 0.0, 0.0]),
        ("l_hip", "l_knee", [0.0, -1.0, 0.0]),
    ] {
        let e = angle_deg(dir(from, to), want);
        assert!(e < 1.0, "{from}→{to}: {e:.2}° off: {joints:?}");
    }
    // Where the performer put the avatar: its root 1 m to its right (Unity's +X), performer
    // space's -X, the sensor's +X; the torso (SpineMid: the Chest bone) 1.19 m up.
    let torso = get("torso");
    assert!((torso[0] - 1000.0).abs() < 1.0, "{torso:?}");
    assert!((torso[1] - 1190.0).abs() < 1.0, "{torso:?}");
}

#[test]
fn the_vseeface_example_sends_a_waving_performer() {
    let Some(python) = python_with("pythonosc", "pip install python-osc") else {
        return;
    };
    let port = free_port();
    let mut marionette = Command::new(&python)
        .arg(root().join("tests/peers/vmc_marionette.py"))
        .args([&port.to_string(), "3"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let out = lines(marionette.stdout.take().unwrap());
    assert_eq!(out.recv_timeout(Duration::from_secs(10)).unwrap(), "ready");
    let config = root().join("config/examples/vseeface.toml");
    let mut rigmap = Rigmap::start(
        &[
            "run",
            "--config",
            config.to_str().unwrap(),
            "--source",
            &format!(
                "replay:{}",
                third_party("bvh/animdrawings_fair1_wave_hello.bvh").display()
            ),
            "--set",
            &format!("output.vmc.0.target=127.0.0.1:{port}"),
        ],
        &[],
    );
    let report = out.recv_timeout(Duration::from_secs(15)).unwrap();
    let _ = marionette.wait();
    rigmap.signal("TERM");
    rigmap.wait_exit(Duration::from_secs(10));
    let r: serde_json::Value = serde_json::from_str(&report).unwrap();
    assert_eq!(r["errors"], serde_json::json!([]), "{report}");
    assert!(r["frames"].as_u64().unwrap() > 50, "{report}");
    // The performer's pose, not the T-pose (where the hand is level with the shoulder): the
    // left arm hangs, more or less, as the clip's performer waves with the other (how far
    // depends on the moment the marionette's report catches).
    let y = |b: &str| r["world"][b][1].as_f64().unwrap_or(0.0);
    assert!(y("LeftHand") < y("LeftUpperArm") - 0.1, "{report}");
}
