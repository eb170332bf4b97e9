//! The default weights on armatures no one tuned them for: human rigs map each limb onto the
//! same limb on the same side, quadrupeds put front legs on arms and hind legs on legs, wings
//! go to the arms, spines to the spine. Khronos samples and rigs built bone by bone in
//! Blender (tests/fixtures/blender/make_rigs.py).

mod common;

use common::*;
use rigmap::mapping::MappingSettings;
use rigmap::skeleton::{Group, Profile};

fn assert_exact(m: &rigmap::mapping::Mapping, pairs: &[(&str, &str)]) {
    for (a, h) in pairs {
        assert_eq!(human(m, a), Some(*h), "{a}; mapping:\n{}", table(m));
    }
}

#[test]
fn cesium_man() {
    let m = map(&third_party("gltf/CesiumMan.glb"));
    assert_invariants(&m);
    assert_exact(
        &m,
        &[
            ("Skeleton_torso_joint_1", "spine"),
            ("Skeleton_arm_joint_L__4_", "upper_arm.L"),
            ("Skeleton_arm_joint_L__3_", "forearm.L"),
            ("Skeleton_arm_joint_L__2_", "hand.L"),
            ("Skeleton_arm_joint_R", "upper_arm.R"),
            ("Skeleton_arm_joint_R__2_", "forearm.R"),
            ("Skeleton_arm_joint_R__3_", "hand.R"),
            ("leg_joint_L_1", "thigh.L"),
            ("leg_joint_L_2", "shin.L"),
            ("leg_joint_L_3", "foot.L"),
            ("leg_joint_R_1", "thigh.R"),
            ("leg_joint_R_2", "shin.R"),
            ("leg_joint_R_3", "foot.R"),
        ],
    );
    assert_neck_and_head(&m, "Skeleton_neck_joint_1", "Skeleton_neck_joint_2");
}

/// The human neck drives the rig's neck and, shared along it, its head; the chest bone the
/// arms hang from shares `spine.001`.
fn assert_neck_and_head(m: &rigmap::mapping::Mapping, neck: &str, head: &str) {
    for bone in [neck, head] {
        assert_eq!(
            human(m, bone),
            Some("neck"),
            "{bone}; mapping:\n{}",
            table(m)
        );
    }
    let i = m.armature.index(head);
    assert!(m.pair_of(i).unwrap().spread, "{}", table(m));
    let trunk: Vec<&str> = m
        .pairs
        .iter()
        .filter(|p| m.human.names[p.human_bone] == "spine.001")
        .map(|p| m.armature.names[p.armature_bone].as_str())
        .collect();
    assert_eq!(
        trunk.len(),
        2,
        "the two chest bones share spine.001: {trunk:?}"
    );
}

#[test]
fn rigged_figure() {
    let m = map(&third_party("gltf/RiggedFigure.glb"));
    assert_invariants(&m);
    assert_exact(
        &m,
        &[
            ("torso_joint_1", "spine"),
            ("arm_joint_L_1", "upper_arm.L"),
            ("arm_joint_L_2", "forearm.L"),
            ("arm_joint_L_3", "hand.L"),
            ("arm_joint_R_1", "upper_arm.R"),
            ("arm_joint_R_3", "hand.R"),
            ("leg_joint_L_1", "thigh.L"),
            ("leg_joint_R_2", "shin.R"),
            ("leg_joint_R_3", "foot.R"),
        ],
    );
    assert_neck_and_head(&m, "neck_joint_1", "neck_joint_2");
}

#[test]
fn blender_biped_with_clavicles_and_toes() {
    let m = map(&fixture("blender/biped.glb"));
    assert_invariants(&m);
    for s in ["L", "R"] {
        for b in [
            "shoulder",
            "upper_arm",
            "forearm",
            "hand",
            "thigh",
            "shin",
            "foot",
        ] {
            assert_exact(&m, &[(&format!("{b}.{s}"), &format!("{b}.{s}"))]);
        }
    }
    assert_exact(&m, &[("hips", "spine")]);
}

#[test]
fn mixamo_style_rig_with_fingers() {
    let m = map(&fixture("blender/mixamo.glb"));
    assert_invariants(&m);
    for (s, side) in [("Left", "L"), ("Right", "R")] {
        for (b, h) in [
            ("Arm", "upper_arm"),
            ("ForeArm", "forearm"),
            ("Hand", "hand"),
            ("UpLeg", "thigh"),
            ("Leg", "shin"),
            ("Foot", "foot"),
        ] {
            assert_exact(
                &m,
                &[(&format!("mixamorig:{s}{b}"), &format!("{h}.{side}"))],
            );
        }
        // Fingers do not take the arm's bones.
        for f in ["Thumb", "Index", "Middle", "Ring", "Pinky"] {
            assert_eq!(human(&m, &format!("mixamorig:{s}Hand{f}1")), None);
        }
    }
    assert_exact(&m, &[("mixamorig:Hips", "spine")]);
}

#[test]
fn quadruped_front_legs_on_arms_hind_legs_on_legs() {
    let m = map(&fixture("blender/quadruped.glb"));
    assert_invariants(&m);
    assert_chain_on(
        &m,
        &[
            "FrontLeg_L_01",
            "FrontLeg_L_02",
            "FrontLeg_L_03",
            "FrontHoof_L",
        ],
        Group::ArmL,
    );
    assert_chain_on(
        &m,
        &[
            "FrontLeg_R_01",
            "FrontLeg_R_02",
            "FrontLeg_R_03",
            "FrontHoof_R",
        ],
        Group::ArmR,
    );
    assert_chain_on(
        &m,
        &["HindLeg_L_01", "HindLeg_L_02", "HindLeg_L_03"],
        Group::LegL,
    );
    assert_chain_on(
        &m,
        &["HindLeg_R_01", "HindLeg_R_02", "HindLeg_R_03"],
        Group::LegR,
    );
    assert_eq!(group_of(&m, "pelvis"), Some(Group::Body));
}

#[test]
fn bird_wings_on_arms_legs_on_legs() {
    let m = map(&fixture("blender/bird.glb"));
    assert_invariants(&m);
    assert_chain_on(&m, &["LeftWing1", "LeftWing2", "LeftWing3"], Group::ArmL);
    assert_chain_on(&m, &["RightWing1", "RightWing2", "RightWing3"], Group::ArmR);
    assert_chain_on(&m, &["LeftLeg1", "LeftLeg2", "LeftFoot"], Group::LegL);
    assert_chain_on(&m, &["RightLeg1", "RightLeg2", "RightFoot"], Group::LegR);
    assert_chain_on(&m, &["Spine1", "Spine2", "Spine3"], Group::Body);
}

#[test]
fn other_profiles_keep_limbs_on_limbs() {
    for profile in [Profile::Nite, Profile::KinectV2] {
        for rig in ["blender/biped.glb", "blender/mixamo.glb"] {
            let m = map_with(&fixture(rig), profile, &MappingSettings::default());
            assert_invariants(&m);
            let arm = if rig.contains("mixamo") {
                "mixamorig:LeftArm"
            } else {
                "upper_arm.L"
            };
            let thigh = if rig.contains("mixamo") {
                "mixamorig:RightUpLeg"
            } else {
                "thigh.R"
            };
            assert_eq!(
                human(&m, arm),
                Some("upper_arm.L"),
                "{profile} {rig}:\n{}",
                table(&m)
            );
            assert_eq!(
                human(&m, thigh),
                Some("thigh.R"),
                "{profile} {rig}:\n{}",
                table(&m)
            );
        }
        let m = map_with(&armature("dog.toml"), profile, &MappingSettings::default());
        assert_invariants(&m);
        assert_eq!(
            group_of(&m, "front_leg.L"),
            Some(Group::ArmL),
            "{profile}:\n{}",
            table(&m)
        );
        assert_eq!(
            group_of(&m, "back_leg.R"),
            Some(Group::LegR),
            "{profile}:\n{}",
            table(&m)
        );
    }
}
