//! The scorer at scale and on odd shapes: a 2000-bone armature, and creatures of every size up
//! to a few hundred bones, on every profile. Invariants only; speed is in benches/map.rs.

mod common;

use common::assert_invariants;
use rigmap::armature::synthetic::creature;
use rigmap::mapping::{Choices, MappingSettings, map};
use rigmap::skeleton::Profile;

#[test]
fn maps_a_2000_bone_armature() {
    let arm = creature(2000, 3);
    let m = map(
        &arm,
        Profile::KinectV1.skeleton(),
        &MappingSettings::default(),
        &Choices::default(),
    );
    assert_invariants(&m);
    assert_eq!(m.matrices.scores.shape(), (2000, 19));
    // The human skeleton is the short side: most of its movable bones find a partner.
    assert!(m.pairs.len() >= 12, "{}", m.pairs.len());
}

#[test]
fn every_size_and_profile_keeps_the_invariants() {
    for profile in Profile::ALL {
        for bones in (1..60).chain((60..400).step_by(37)) {
            for seed in 0..3 {
                let arm = creature(bones, seed);
                let m = map(
                    &arm,
                    profile.skeleton(),
                    &MappingSettings::default(),
                    &Choices::default(),
                );
                assert_invariants(&m);
            }
        }
    }
}

#[test]
fn spread_fills_long_chains_from_their_mapped_bones() {
    let arm = creature(300, 5);
    let settings = MappingSettings {
        spread: true,
        ..MappingSettings::default()
    };
    let m = map(
        &arm,
        Profile::KinectV1.skeleton(),
        &settings,
        &Choices::default(),
    );
    assert_invariants(&m);
    assert!(m.pairs.iter().any(|p| p.spread));
    for p in m.pairs.iter().filter(|p| p.spread) {
        // A spread bone shares its human bone with a neighbour in its own chain.
        let chain = m.armature.chains.chain(p.armature_bone);
        let k = chain
            .bones
            .iter()
            .position(|&b| b == p.armature_bone)
            .unwrap();
        let neighbours = [k.checked_sub(1), Some(k + 1)];
        assert!(
            neighbours
                .iter()
                .flatten()
                .filter_map(|&n| chain.bones.get(n))
                .any(|&nb| { m.pair_of(nb).is_some_and(|q| q.human_bone == p.human_bone) })
        );
    }
}
