//! Retargeting checked by forward kinematics on real motion capture: an armature that is the
//! kinect-v1 skeleton itself, in the profile's rest pose, driven by the CMU clips, must point
//! every bone where the performer's bone points, on every frame, in both modes.

mod common;

use common::third_party;
use rigmap::armature::Armature;
use rigmap::mapping::{self, Choices, MappingSettings, Pin};
use rigmap::retarget::{Mode, Plan, RetargetSettings, Retargeter};
use rigmap::skeleton::Profile;
use rigmap::source::bvh;

fn identity(mode: Mode) -> (Armature, Retargeter) {
    let profile = Profile::KinectV1;
    let arm = Armature::from_profile(profile);
    let s = profile.skeleton();
    // Pin every bone to its namesake: this tests the retargeter, not the scorer (which leaves
    // the rigid pelvis halves unmapped, rightly).
    let choices = Choices {
        pins: (0..arm.bones.len())
            .map(|i| (i, Pin::To(s.bone_index(&arm.bones[i].name).unwrap())))
            .collect(),
        ..Choices::default()
    };
    let m = mapping::map(&arm, s, &MappingSettings::default(), &choices);
    let mut settings = RetargetSettings {
        mode,
        ..RetargetSettings::default()
    };
    settings.tracker.filter = None;
    let plan = Plan::new(&arm, &m, &settings, &[]);
    (arm, Retargeter::new(plan))
}

#[test]
fn the_scorer_maps_the_skeleton_onto_itself() {
    let profile = Profile::KinectV1;
    let arm = Armature::from_profile(profile);
    let m = mapping::map(
        &arm,
        profile.skeleton(),
        &MappingSettings::default(),
        &Choices::default(),
    );
    for (i, b) in arm.bones.iter().enumerate() {
        match m.pair_of(i) {
            Some(p) => assert_eq!(m.human.names[p.human_bone], b.name),
            None => assert!(b.name.starts_with("pelvis"), "{} unmapped", b.name),
        }
    }
}

#[test]
fn identity_armature_reproduces_every_bone_direction_within_one_degree() {
    let s = Profile::KinectV1.skeleton();
    for clip in [
        "bvh/cmu_131_01_start_walk_stop.bvh",
        "bvh/cmu_131_03_start_hop_stop.bvh",
    ] {
        let motion = bvh::read(&third_party(clip), bvh::Units::Auto).unwrap();
        assert!(motion.frames.len() > 900);
        for mode in [Mode::Transfer, Mode::Match] {
            let (arm, mut r) = identity(mode);
            let mut worst: f64 = 0.0;
            for frame in &motion.frames {
                let pose = r.step(frame);
                for (i, b) in arm.bones.iter().enumerate() {
                    let hb = &s.bones[s.bone_index(&b.name).unwrap()];
                    let want = frame.joints[hb.tail].position - frame.joints[hb.head].position;
                    let got = pose.bones[i].tail - pose.bones[i].head;
                    let angle = want.angle(&got).to_degrees();
                    worst = worst.max(angle);
                    assert!(
                        angle < 1.0,
                        "{clip} {mode:?} t={:.3} {}: {angle:.3}°",
                        frame.time_s,
                        b.name
                    );
                }
            }
            eprintln!("{clip} {mode:?}: worst bone direction error {worst:.2e}°");
        }
    }
}
