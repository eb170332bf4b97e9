//! Retargeting on real rigs and real motion: human glTF rigs follow the performer in match
//! mode, left stays left, spread runs turn as a whole, limits hold, and bad joints never
//! reach the output.

mod common;

use common::*;
use nalgebra::{Rotation3, Unit, UnitQuaternion, Vector3};
use rigmap::armature::{Armature, AxisMotion};
use rigmap::config::{Config, Overrides};
use rigmap::mapping::{self, Choices, Pin};
use rigmap::retarget::options::BoneOptions;
use rigmap::retarget::{Mode, Plan, Pose, RetargetSettings, Retargeter};
use rigmap::skeleton::Profile;
use rigmap::skeleton::frame::{JointSample, SkeletonFrame};
use rigmap::source::{Take, bvh, kinect_csv};

fn settings(mode: Mode, filtered: bool) -> RetargetSettings {
    let mut s = RetargetSettings {
        mode,
        ..RetargetSettings::default()
    };
    if !filtered {
        s.tracker.filter = None;
    }
    s
}

fn retargeter(
    arm: &Armature,
    profile: Profile,
    settings: &RetargetSettings,
    choices: &Choices,
) -> Retargeter {
    let m = mapping::map(
        arm,
        profile.skeleton(),
        &rigmap::mapping::MappingSettings::default(),
        choices,
    );
    Retargeter::new(Plan::new(arm, &m, settings, &[]))
}

fn clips() -> Vec<Take> {
    [
        "bvh/cmu_131_01_start_walk_stop.bvh",
        "bvh/cmu_131_03_start_hop_stop.bvh",
    ]
    .iter()
    .map(|c| bvh::read(&third_party(c), bvh::Units::Auto).unwrap())
    .collect()
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 - 1.0) * p).round() as usize]
}

#[test]
fn human_gltf_rigs_follow_the_performer_in_match_mode() {
    let s = Profile::KinectV1.skeleton();
    for rig in ["gltf/CesiumMan.glb", "gltf/RiggedFigure.glb"] {
        let arm = load(&third_party(rig));
        for motion in clips() {
            for filtered in [false, true] {
                let mut r = retargeter(
                    &arm,
                    Profile::KinectV1,
                    &settings(Mode::Match, filtered),
                    &Choices::default(),
                );
                // A human bone driving a run of bones (the trunk's spread) turns the run as a
                // whole, not each bone along it (see a_spread_chain_turns_as_a_whole_...);
                // every other driven bone, the limbs hanging past such runs included, points
                // exactly where the performer's bone does.
                let mut drives = vec![0usize; s.bones.len()];
                for i in 0..r.pose().bones.len() {
                    if let Some(h) = r.plan().human_of(i) {
                        drives[h] += 1;
                    }
                }
                let mut errors = Vec::new();
                for frame in &motion.frames {
                    r.step(frame);
                    for (i, b) in r.pose().bones.iter().enumerate() {
                        let Some(h) = r.plan().human_of(i).filter(|&h| drives[h] == 1) else {
                            continue;
                        };
                        let hb = &s.bones[h];
                        let want = frame.joints[hb.tail].position - frame.joints[hb.head].position;
                        errors.push(want.angle(&(b.tail - b.head)).to_degrees());
                    }
                }
                assert!(errors.len() > 10_000);
                let (p50, p95) = (percentile(&mut errors, 0.5), percentile(&mut errors, 0.95));
                eprintln!(
                    "{rig} {} filtered={filtered}: median {p50:.3}°, p95 {p95:.3}°",
                    motion.path.display()
                );
                if filtered {
                    assert!(p95 < 6.0, "{rig}: {p95}");
                } else {
                    assert!(
                        errors.iter().all(|&e| e < 0.01),
                        "{rig}: worst {}",
                        errors.last().unwrap()
                    );
                }
            }
        }
    }
}

fn joint(p: Profile, name: &str) -> usize {
    p.skeleton()
        .joints
        .iter()
        .position(|j| j.name == name)
        .unwrap()
}

/// The rest pose with the left arm (shoulder to hand) turned `deg` about `axis` at the
/// shoulder.
fn arm_turned(axis: Vector3<f64>, deg: f64, time_s: f64) -> SkeletonFrame {
    let p = Profile::KinectV1;
    let mut f = SkeletonFrame::rest(p);
    f.time_s = time_s;
    let shoulder = f.joints[joint(p, "ShoulderLeft")].position;
    let rot = Rotation3::from_axis_angle(&Unit::new_normalize(axis), deg.to_radians());
    for j in ["ElbowLeft", "WristLeft", "HandLeft"] {
        let k = joint(p, j);
        f.joints[k].position = shoulder + rot * (f.joints[k].position - shoulder);
    }
    f
}

#[test]
fn the_performers_left_arm_moves_only_left_bones() {
    for file in ["dog.toml", "fish.toml"] {
        let arm = load(&armature(file));
        for mode in [Mode::Transfer, Mode::Match] {
            let mut r = retargeter(
                &arm,
                Profile::KinectV1,
                &settings(mode, false),
                &Choices::default(),
            );
            let rest = r.step(&SkeletonFrame::rest(Profile::KinectV1)).clone();
            // Raise the left arm 60° (about the forward axis), in steps.
            let mut pose = rest.clone();
            for k in 1..=6 {
                pose = r
                    .step(&arm_turned(Vector3::z(), 10.0 * k as f64, k as f64 / 30.0))
                    .clone();
            }
            let mut moved_left = false;
            for (i, b) in arm.bones.iter().enumerate() {
                let turned = pose.bones[i]
                    .rotation
                    .angle_to(&rest.bones[i].rotation)
                    .to_degrees();
                match b.side {
                    Some(rigmap::side::Side::Left) => moved_left |= turned > 10.0,
                    _ => assert!(
                        turned < 1e-6,
                        "{file} {mode:?}: {} turned {turned}°",
                        b.name
                    ),
                }
            }
            assert!(moved_left, "{file} {mode:?}: nothing on the left moved");
        }
    }
}

/// A root and a four-bone tail, all of the tail on one human bone.
fn tentacle(limit_deg: Option<f64>) -> Armature {
    let limits = limit_deg.map_or(String::new(), |l| {
        format!("limits_deg = {{ x = [-{l}, {l}], y = [-{l}, {l}], z = [-{l}, {l}] }}\n")
    });
    let mut text = String::from(
        "[armature]\nname = \"tentacle\"\n[[armature.bone]]\nname = \"base\"\ntail = [0, 0, 0.1]\n",
    );
    for k in 0..4 {
        let parent = if k == 0 {
            "base".to_string()
        } else {
            format!("t{}", k - 1)
        };
        text += &format!(
            "[[armature.bone]]\nname = \"t{k}\"\nparent = \"{parent}\"\nlength = 0.1\n{limits}"
        );
    }
    let path = scratch_file("retarget", "tentacle", ".toml");
    std::fs::write(&path, text).unwrap();
    Armature::load(&path, None).unwrap()
}

fn tentacle_pins(arm: &Armature) -> Choices {
    let s = Profile::KinectV1.skeleton();
    let mut pins = vec![(0, Pin::To(s.bone_index("spine").unwrap()))];
    for k in 1..arm.bones.len() {
        pins.push((k, Pin::To(s.bone_index("upper_arm.L").unwrap())));
    }
    Choices {
        pins,
        ..Choices::default()
    }
}

#[test]
fn a_spread_chain_turns_as_a_whole_by_its_human_bone() {
    let arm = tentacle(None);
    let mut r = retargeter(
        &arm,
        Profile::KinectV1,
        &settings(Mode::Transfer, false),
        &tentacle_pins(&arm),
    );
    let axis = Vector3::new(0.3, -0.4, 1.0);
    let pose: Pose = r.step(&arm_turned(axis, 60.0, 0.0)).clone();
    // The human upper arm turned from rest; its clavicle did not, so the arm's rotation
    // relative to it is its whole turn. (A straight arm shows no twist, so this is the
    // shortest turn onto the arm's new direction.)
    let expected = r.tracker().world_delta(
        Profile::KinectV1
            .skeleton()
            .bone_index("upper_arm.L")
            .unwrap(),
    );
    let total = expected.angle().to_degrees();
    assert!(total > 30.0, "{total}");
    // Each of the four bones turns a quarter; the tip, relative to the base, by all of it.
    for k in 1..5 {
        assert!((pose.bones[k].rotation.angle().to_degrees() - total / 4.0).abs() < 1e-9);
    }
    let rest_tip = arm.bones[4].tail - arm.bones[4].head;
    let tip = pose.bones[4].tail - pose.bones[4].head;
    assert!((expected * rest_tip - tip).norm() < 1e-9, "{tip:?}");
    // The base stays: its human bone, the spine, did not move.
    assert!(pose.bones[0].rotation.angle() < 1e-9);
}

#[test]
fn spread_bones_stay_within_their_limits() {
    let arm = tentacle(Some(10.0));
    let mut r = retargeter(
        &arm,
        Profile::KinectV1,
        &settings(Mode::Transfer, false),
        &tentacle_pins(&arm),
    );
    for k in 0..40 {
        let pose = r.step(&arm_turned(
            Vector3::new(0.2, 1.0, 0.5),
            3.0 * k as f64,
            k as f64 / 30.0,
        ));
        for b in &pose.bones[1..] {
            for e in b.euler_deg {
                assert!(e.abs() <= 10.0 + 1e-9, "{e}");
            }
        }
    }
}

/// The dog with every leg bone limited and a remap on the front legs' bend.
fn limited_dog() -> Config {
    let mut text = std::fs::read_to_string(armature("dog.toml")).unwrap();
    text = text.replace("parent = \"spine.002\"\nhead = [0.08", "parent = \"spine.002\"\nlimits_deg = { x = [-40.0, 60.0], z = [-15.0, 15.0] }\nhead = [0.08");
    text = text.replace(
        "parent = \"front_leg.L\"\n",
        "parent = \"front_leg.L\"\nrotate = \"x\"\nlimits_deg = { x = [0.0, 90.0] }\n",
    );
    text = text.replace("parent = \"back_leg.R\"\n", "parent = \"back_leg.R\"\nlimits_deg = { x = [-90.0, 0.0], y = [-5.0, 5.0], z = [-5.0, 5.0] }\n");
    text += "\n[retarget.bone.\"front_leg.L.001\"]\nremap_deg = { x = [-30.0, 120.0] }\n";
    let path = scratch_file("retarget", "limited-dog", ".toml");
    std::fs::write(&path, text).unwrap();
    Config::load(&path, &Overrides::default()).unwrap()
}

#[test]
fn limits_are_never_exceeded_on_real_motion() {
    let c = limited_dog();
    let mut checked = 0;
    let mut motions = clips();
    motions.push(kinect_csv::read(&third_party("kinect-v2/Ges01_wavehand.csv")).unwrap());
    for motion in motions {
        let m = mapping::map(
            &c.armature,
            motion.profile.skeleton(),
            &c.mapping,
            &c.choices,
        );
        for mode in [Mode::Transfer, Mode::Match] {
            let s = RetargetSettings {
                mode,
                ..c.retarget.clone()
            };
            let mut r = Retargeter::new(Plan::new(&c.armature, &m, &s, &c.bone_options));
            for frame in &motion.frames {
                let pose = r.step(frame);
                for (b, out) in c.armature.bones.iter().zip(&pose.bones) {
                    for (k, axis) in b.motion.rotation.iter().enumerate() {
                        let e = out.euler_deg[k];
                        match *axis {
                            AxisMotion::Limited { min_deg, max_deg } => {
                                assert!(
                                    e >= min_deg - 1e-6 && e <= max_deg + 1e-6,
                                    "{} axis {k}: {e}",
                                    b.name
                                );
                                checked += 1;
                            }
                            AxisMotion::Locked => {
                                assert!(e.abs() < 1e-6, "{} axis {k}: {e}", b.name)
                            }
                            AxisMotion::Free => {}
                        }
                    }
                }
            }
        }
    }
    assert!(checked > 10_000);
}

#[test]
fn remap_spreads_the_performers_range_over_the_bones() {
    let c = limited_dog();
    let motion = &clips()[0];
    let m = mapping::map(
        &c.armature,
        motion.profile.skeleton(),
        &c.mapping,
        &c.choices,
    );
    let i = c.armature.bone_index("front_leg.L.001").unwrap();
    // The same bone without its remap, and unclamped, to see the performer's own angle.
    let mut plain: Vec<(usize, BoneOptions)> = c
        .bone_options
        .iter()
        .filter(|(k, _)| *k != i)
        .cloned()
        .collect();
    plain.push((
        i,
        BoneOptions {
            clamp: false,
            ..BoneOptions::default()
        },
    ));
    let mut with = Retargeter::new(Plan::new(&c.armature, &m, &c.retarget, &c.bone_options));
    let mut without = Retargeter::new(Plan::new(&c.armature, &m, &c.retarget, &plain));
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for frame in &motion.frames {
        let a = with.step(frame).bones[i].euler_deg[0];
        let b = without.step(frame).bones[i].euler_deg[0];
        // Monotonic: the remapped angle is the plain one put through one increasing map.
        let expect = rigmap::retarget::options::remap(b, (-30.0, 120.0), (0.0, 90.0));
        assert!((a - expect).abs() < 1e-6, "{a} vs {expect}");
        lo = lo.min(a);
        hi = hi.max(a);
    }
    assert!(lo >= 0.0 && hi <= 90.0 && hi - lo > 5.0, "{lo}..{hi}");
}

#[test]
fn bad_joints_never_reach_the_output() {
    let motion = &clips()[1];
    let arm = load(&armature("dog.toml"));
    let s = RetargetSettings {
        rotation_filter: Some(Default::default()),
        ..RetargetSettings::default()
    };
    let mut r = retargeter(&arm, Profile::KinectV1, &s, &Choices::default());
    let mut rng = 12345u64;
    let mut next = move |k: usize| {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng >> 33) as usize % k
    };
    let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, 0.0];
    for (n, frame) in motion.frames.iter().enumerate() {
        let mut f = frame.clone();
        for _ in 0..next(6) {
            let j = next(f.joints.len());
            match next(5) {
                0 => f.joints[j].position.x = bad[next(bad.len())],
                1 => f.joints[j].confidence = 0.0,
                2 => f.joints[j] = JointSample::MISSING,
                3 => {
                    let other = next(f.joints.len());
                    f.joints[j].position = f.joints[other].position; // zero-length bones
                }
                _ => {
                    f.joints[j].orientation = Some(UnitQuaternion::new_unchecked(
                        nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0),
                    ))
                }
            }
        }
        if n % 97 == 0 {
            f.time_s = f64::NAN;
        }
        let pose = r.step(&f).clone();
        for h in 0..19 {
            let g = r.tracker().world_delta(h);
            assert!(
                g.coords.iter().all(|v| v.is_finite()),
                "frame {n}: human {h} {:?} frame {:?} dir {:?}",
                g,
                r.tracker().frame(h),
                r.tracker().direction(h)
            );
        }
        for b in &pose.bones {
            assert!(
                b.rotation.coords.iter().all(|v| v.is_finite()),
                "frame {n}: {b:?}"
            );
            assert!((b.rotation.norm() - 1.0).abs() < 1e-9);
            assert!(b.euler_deg.iter().all(|v| v.is_finite()));
            assert!(
                b.head
                    .coords
                    .iter()
                    .chain(b.tail.coords.iter())
                    .all(|v| v.is_finite())
            );
        }
    }
    // A frame with nothing tracked at all.
    let empty = SkeletonFrame::empty(Profile::KinectV1, 100.0, 1);
    let pose = r.step(&empty);
    assert!(
        pose.bones
            .iter()
            .all(|b| b.rotation.coords.iter().all(|v| v.is_finite()) && !b.tracked)
    );
}

#[test]
fn kinect_v2_captures_drive_a_human_rig() {
    let arm = load(&fixture("blender/biped.glb"));
    for clip in [
        "kinect-v2/Ges01_wavehand.csv",
        "kinect-v2/Ges04_comehere.csv",
    ] {
        let motion = kinect_csv::read(&third_party(clip)).unwrap();
        let mut r = retargeter(
            &arm,
            Profile::KinectV2,
            &settings(Mode::Match, false),
            &Choices::default(),
        );
        let hand = arm.bone_index("forearm.R").unwrap();
        let (mut lowest, mut highest) = (f64::MAX, f64::MIN);
        for frame in &motion.frames {
            let pose = r.step(frame);
            let b = &pose.bones[hand];
            assert!(b.tracked);
            lowest = lowest.min(b.tail.y);
            highest = highest.max(b.tail.y);
        }
        // The performer's right hand goes up and down (a wave, a beckon): so does the rig's.
        assert!(highest - lowest > 0.2, "{clip}: {lowest}..{highest}");
    }
}
