//! Raising the performer's left arm, as the paper's characters are played: which servos move
//! (and, for the fish, which have none, which bones). The performer stands with the arms down
//! (the calibration pose of the examples that calibrate), then raises the left arm forward to
//! the horizontal, elbow straight. The left arm's servos must move and the right side's, the
//! legs' and the trunk's must not.

mod common;

use std::path::Path;

use common::*;
use nalgebra::Vector3;
use rigmap::config::{Config, Overrides};
use rigmap::mapping;
use rigmap::output::OutputSettings;
use rigmap::output::servo::channel::Channel;
use rigmap::retarget::{Plan, Pose, Retargeter};
use rigmap::safety::Intent;
use rigmap::skeleton::Profile;
use rigmap::skeleton::frame::SkeletonFrame;

/// The arm joints of each profile, shoulder first.
fn arm(profile: Profile, side: &str) -> Vec<&'static str> {
    match (profile, side) {
        (Profile::Nite, "L") => vec!["left_shoulder", "left_elbow", "left_hand"],
        (Profile::Nite, _) => vec!["right_shoulder", "right_elbow", "right_hand"],
        (_, "L") => vec!["ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft"],
        (_, _) => vec!["ShoulderRight", "ElbowRight", "WristRight", "HandRight"],
    }
}

/// The rest pose with both arms hanging down, the left one turned forward by `left_deg`.
fn frame(profile: Profile, left_deg: f64, t: f64) -> SkeletonFrame {
    let s = profile.skeleton();
    let mut f = SkeletonFrame::rest(profile);
    f.time_s = t;
    for (side, deg) in [("L", left_deg), ("R", 0.0)] {
        let joints = arm(profile, side);
        let idx = |n: &str| s.joints.iter().position(|j| j.name == n).unwrap();
        let shoulder = f.joints[idx(joints[0])].position;
        let a = deg.to_radians();
        // Down is −y; forward is +z.
        let dir = Vector3::new(0.0, -a.cos(), a.sin());
        let mut reach = 0.0;
        for n in &joints[1..] {
            let k = idx(n);
            let rest = s.joints[k].rest;
            let parent = s.joints[s.joints[k].parent.unwrap()].rest;
            reach += (rest - parent).norm();
            f.joints[k].position = shoulder + dir * reach;
        }
    }
    f
}

/// The example's poses: arms down (held a second, which is also the calibration), then the
/// left arm raised (held two seconds).
fn poses(c: &Config) -> (Retargeter, Vec<(f64, Pose)>) {
    let m = mapping::map(&c.armature, c.profile.skeleton(), &c.mapping, &c.choices);
    let plan = Plan::new(&c.armature, &m, &c.retarget, &c.bone_options);
    let mut r = Retargeter::new(plan);
    let mut out = Vec::new();
    for k in 0..150 {
        let t = k as f64 * 0.02;
        let left = if t < 1.0 { 0.0 } else { 90.0 };
        out.push((t, r.step(&frame(c.profile, left, t)).clone()));
    }
    (r, out)
}

/// Per servo channel of the example: (bone, moved µs between arms down and the left arm up).
fn servo_moves(example: &Path) -> Vec<(String, f64)> {
    let c = Config::load(example, &Overrides::default()).unwrap_or_else(|e| panic!("{e}"));
    let (_, poses) = poses(&c);
    let mut moves = Vec::new();
    for o in &c.outputs {
        let OutputSettings::Servo(s) = o else {
            continue;
        };
        for spec in &s.port.channels {
            let mut ch = Channel::new(spec.clone());
            let mut down = 0.0;
            let mut up = 0.0;
            for (t, pose) in &poses {
                let p = ch.step(Some(&pose.bones[spec.bone]), Intent::Follow, 0.02, 60.0);
                let us = f64::from(p.quarter_us()) / 4.0;
                if (*t - 0.98).abs() < 1e-9 {
                    down = us;
                }
                up = us;
            }
            moves.push((spec.bone_name.clone(), (up - down).abs()));
        }
    }
    moves
}

fn assert_moves(example: &str, moving: &[&str]) {
    let path = root().join("config/examples").join(example);
    let moves = servo_moves(&path);
    assert!(!moves.is_empty(), "{example} has servos");
    for (bone, us) in &moves {
        if moving.contains(&bone.as_str()) {
            assert!(
                *us >= 100.0,
                "{example}: {bone} moved only {us} µs: {moves:?}"
            );
        } else {
            assert!(*us < 10.0, "{example}: {bone} moved {us} µs: {moves:?}");
        }
    }
}

#[test]
fn the_dog_swings_its_left_front_leg() {
    assert_moves("dog-ssc32.toml", &["front_leg.L"]);
}

#[test]
fn the_lamp_lifts_its_lower_arm() {
    // Maestro (NiTE's skeleton) and Firmata (the Kinect v1's).
    assert_moves("lamp-maestro.toml", &["lower_arm"]);
    assert_moves("lamp-firmata.toml", &["lower_arm"]);
}

#[test]
fn the_fish_moves_its_left_fin() {
    // No servo example: the bones that turn, with the default mapping.
    for profile in [Profile::KinectV1, Profile::Nite] {
        let overrides = Overrides {
            profile: Some(profile),
            ..Overrides::default()
        };
        let c = Config::load(&armature("fish.toml"), &overrides).unwrap();
        let (_, poses) = poses(&c);
        let (down, up) = (&poses[49].1, &poses[149].1);
        let turned: Vec<&str> = c
            .armature
            .bones
            .iter()
            .enumerate()
            .filter(|(i, _)| down.bones[*i].rotation.angle_to(&up.bones[*i].rotation) > 0.5)
            .map(|(_, b)| b.name.as_str())
            .collect();
        assert!(!turned.is_empty(), "{profile}: nothing turned");
        assert!(
            turned.iter().all(|b| b.starts_with("fin.L")),
            "{profile}: {turned:?}"
        );
    }
}
