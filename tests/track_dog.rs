//! End to end, open: a synthetic performer raises the left arm in front of a simulated Kinect,
//! rigmap's own tracker follows it in the depth frames, the scorer's mapping puts it on the
//! paper's dog, and `config/examples/dog-ssc32.toml` drives its servos on a pseudo-terminal:
//! the left front leg moves, the right one does not.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use common::board::{Kind, record};
use common::run::{Rigmap, pty};
use common::*;
use rigmap::synth::{Person, SynthSettings, synth};

/// A clip standing still with the arms down (a little away from the body) for 1.5 s, then
/// raising the left arm forward, a little out to the side, over 1.5 s, then holding it for a
/// second: CMU's walk's first pose with the arms' own turns cleared (their rest hangs them
/// down), the shoulders turned.
fn raise_left_arm() -> String {
    let walk =
        std::fs::read_to_string(root().join("tests/data/bvh/cmu_131_01_start_walk_stop.bvh"))
            .unwrap();
    let (hierarchy, motion) = walk.split_once("MOTION").unwrap();
    // Each joint's channels, in file order.
    let mut channels: Vec<(String, String)> = Vec::new();
    let mut joint = String::new();
    for line in hierarchy.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["ROOT" | "JOINT", name] => joint = name.to_string(),
            ["CHANNELS", _, names @ ..] => {
                channels.extend(names.iter().map(|c| (joint.clone(), c.to_string())))
            }
            _ => {}
        }
    }
    let first: Vec<f64> = motion
        .lines()
        .find(|l| l.split_whitespace().count() == channels.len())
        .unwrap()
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    let arm = [
        "LeftShoulder",
        "LeftElbow",
        "LeftWrist",
        "RightShoulder",
        "RightElbow",
        "RightWrist",
    ];
    let (still, raise, hold) = (45, 45, 30);
    let mut out = format!(
        "{hierarchy}MOTION\nFrames: {}\nFrame Time: 0.0333333\n",
        still + raise + hold
    );
    for f in 0..still + raise + hold {
        let t = ((f as f64 - still as f64) / raise as f64).clamp(0.0, 1.0);
        let row: Vec<String> = channels
            .iter()
            .zip(&first)
            .map(|((j, c), &v)| {
                let v = match (j.as_str(), c.as_str()) {
                    ("LeftShoulder", "Xrotation") => -90.0 * t,
                    // Both arms hang a little away from the body (a hand resting against the
                    // thigh is no extremity, and the tracker only guesses where it hangs: the
                    // README's limits); the left one ends 30° out.
                    ("LeftShoulder", "Zrotation") => 20.0 + 10.0 * t,
                    ("RightShoulder", "Zrotation") => -20.0,
                    (j, c) if arm.contains(&j) && c.ends_with("rotation") => 0.0,
                    _ => v,
                };
                format!("{v:.4}")
            })
            .collect();
        out.push_str(&row.join(" "));
        out.push('\n');
    }
    out
}

#[test]
fn a_performer_raising_the_left_arm_moves_the_dogs_left_front_leg_only() {
    let tmp = scratch("track-dog", "e2e");
    let dir = tmp.path();
    let clip = dir.join("raise.bvh");
    std::fs::write(&clip, raise_left_arm()).unwrap();
    let take = dir.join("raise.rdepth");
    let settings = SynthSettings {
        person: Person {
            body: root().join("tests/data/gltf/CesiumMan.glb"),
            motion: clip,
        },
        width: 320,
        height: 240,
        ..SynthSettings::default()
    };
    synth(&settings, &take).unwrap();

    let (board, _slave, pts) = pty();
    let stop = Arc::new(AtomicBool::new(false));
    let recorder = record(board, Kind::Ssc32, stop.clone());
    let example = root().join("config/examples/dog-ssc32.toml");
    let mut r = Rigmap::start(
        &[
            "run",
            "--config",
            example.to_str().unwrap(),
            "--source",
            &format!("replay:{}", take.display()),
            "--set",
            &format!("output.servo.0.port={pts:?}"),
        ],
        &[],
    );
    r.wait_log("running", Duration::from_secs(20));
    // The take lasts 4 s (longer where the tracker runs slower than the sensor's rate, as it
    // does unoptimised); its last pose is held a little past its end.
    r.wait_log("came to its end", Duration::from_secs(120));
    std::thread::sleep(Duration::from_millis(300));
    let log = r.log_so_far();
    r.signal("TERM");
    let status = r.wait_exit(Duration::from_secs(10));
    stop.store(true, Ordering::Relaxed);
    let targets = recorder.join().unwrap();
    assert!(status.success(), "{status}\n{log}");
    // How far each channel stays from where it stood while the performer was still (after
    // the start-up ease and the calibration): the 90th percentile of its distance from there,
    // so a sustained move counts and a single frame's jitter does not.
    let travel = |channel: u8| -> f64 {
        let moved: Vec<f64> = targets
            .iter()
            .filter(|(c, us)| *c == channel && *us > 0.0)
            .map(|(_, us)| *us)
            .collect();
        assert!(moved.len() >= 20, "channel {channel} got {moved:?}:\n{log}");
        let after = &moved[moved.len() / 4..];
        let mut still = after[..after.len() / 5].to_vec();
        still.sort_by(f64::total_cmp);
        let rest = still[still.len() / 2];
        let mut away: Vec<f64> = after.iter().map(|us| (us - rest).abs()).collect();
        away.sort_by(f64::total_cmp);
        away[away.len() * 9 / 10]
    };
    let (l0, l1, r0, r1) = (travel(4), travel(5), travel(8), travel(9));
    eprintln!("left front leg {l0:.0} / {l1:.0} µs, right {r0:.0} / {r1:.0} µs");
    assert!(
        l0.max(l1) >= 150.0,
        "the left leg barely moved: {l0} / {l1} µs\n{log}"
    );
    assert!(
        r0.max(r1) <= 0.4 * l0.max(l1),
        "the right leg moved too: {r0} / {r1} µs against {l0} / {l1} µs\n{log}"
    );
}
