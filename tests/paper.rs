//! The paper's three characters (Sanna et al. 2013, Figures 3–5), mapped onto the kinect-v1
//! skeleton with the default weights: one set of defaults for all three.

mod common;

use common::*;
use rigmap::mapping::MappingSettings;
use rigmap::skeleton::Group;

#[test]
fn lamp_bones_1_2_on_the_left_arm_and_3_5_on_the_right_in_chain_order() {
    let m = map(&armature("lamp.toml"));
    assert_invariants(&m);
    assert_chain_on(&m, &["base", "lower_arm"], Group::ArmL);
    assert_chain_on(&m, &["upper_arm", "neck", "shade"], Group::ArmR);
    // The right arm carries the lamp's head end whole: upper arm, forearm, hand.
    assert_eq!(human(&m, "upper_arm"), Some("upper_arm.R"));
    assert_eq!(human(&m, "neck"), Some("forearm.R"));
    assert_eq!(human(&m, "shade"), Some("hand.R"));
    // Arms are chosen for their preference; no clavicle drives the lamp.
    assert!(
        m.pairs
            .iter()
            .all(|p| !m.human.names[p.human_bone].starts_with("shoulder")),
        "{}",
        table(&m)
    );
}

#[test]
fn fish_body_on_the_spine_right_fin_on_the_right_arm_left_fin_on_the_left() {
    let m = map(&armature("fish.toml"));
    assert_invariants(&m);
    assert_chain_on(&m, &["body", "body.001", "body.002"], Group::Body);
    assert_eq!(human(&m, "body"), Some("spine"));
    assert_chain_on(&m, &["fin.R", "fin.R.001"], Group::ArmR);
    assert_chain_on(&m, &["fin.L", "fin.L.001"], Group::ArmL);
}

#[test]
fn dog_spine_on_spine_front_legs_on_arms_back_legs_on_legs_head_and_tail_unmapped() {
    let m = map(&armature("dog.toml"));
    assert_invariants(&m);
    assert_chain_on(&m, &["spine", "spine.001", "spine.002"], Group::Body);
    assert_eq!(human(&m, "spine"), Some("spine"));
    assert_eq!(human(&m, "spine.002"), Some("neck"));
    assert_chain_on(
        &m,
        &["front_leg.L", "front_leg.L.001", "front_leg.L.002"],
        Group::ArmL,
    );
    assert_chain_on(
        &m,
        &["front_leg.R", "front_leg.R.001", "front_leg.R.002"],
        Group::ArmR,
    );
    assert_chain_on(
        &m,
        &["back_leg.L", "back_leg.L.001", "back_leg.L.002"],
        Group::LegL,
    );
    assert_chain_on(
        &m,
        &["back_leg.R", "back_leg.R.001", "back_leg.R.002"],
        Group::LegR,
    );
    for leg in ["front_leg", "back_leg"] {
        for side in ["L", "R"] {
            assert!(human(&m, &format!("{leg}.{side}")).is_some());
        }
    }
    // The five human chains are used, so head and tail stay free (the paper's Figure 5).
    assert_eq!(human(&m, "head"), None);
    assert_eq!(human(&m, "tail"), None);
}

#[test]
fn dog_head_and_tail_are_mapped_when_the_user_asks() {
    let settings = MappingSettings {
        exclusive_limbs: false,
        ..MappingSettings::default()
    };
    let m = map_with(
        &armature("dog.toml"),
        rigmap::skeleton::Profile::KinectV1,
        &settings,
    );
    assert_invariants(&m);
    assert!(human(&m, "head").is_some(), "{}", table(&m));
    assert!(human(&m, "tail").is_some(), "{}", table(&m));
    // The main chains do not move to make room.
    assert_chain_on(
        &m,
        &["front_leg.L", "front_leg.L.001", "front_leg.L.002"],
        Group::ArmL,
    );
    assert_chain_on(
        &m,
        &["back_leg.R", "back_leg.R.001", "back_leg.R.002"],
        Group::LegR,
    );
}

#[test]
fn the_paper_iteration_count_is_the_default() {
    assert_eq!(MappingSettings::default().iterations, 11);
}
