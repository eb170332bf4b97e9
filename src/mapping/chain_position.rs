//! Step 4 (paper §3.4): chain position. A long chain should map onto a long chain, in its
//! natural order: pairs at the same position along their chains get a bonus, which also
//! favours keeping a chain's order.
//!
//! Positions are counted over movable bones. From the root end, every chain counts; for the
//! human, counting starts past the girdle (a human arm counts from the upper arm, a leg from
//! the thigh), because rigs differ in whether they have clavicles. Arms are also counted back
//! from the hand, since the end effector is what a performer controls best and armatures
//! without clavicles still end in something hand-like; where the two counts disagree the tip
//! count wins by its larger bonus (`chain_tip_bonus` > `chain_root_bonus`). Trunks and legs
//! are counted from the root only: rigs so often carry bones past the human's ends (a head
//! past the neck, toes past the foot).
//!
//! The same step adds the *attachment* term, the topological cue that tells arms from legs:
//! a limb chain scores `attach_weight × (1 − |Δ|)` against a human limb chain at the same
//! depth, Δ being the difference of their trunk positions (human legs join the trunk at the
//! hips, 0; arms near the top, 2/3). Trunk against trunk scores the full weight, except for an
//! armature that is a single chain (a lamp, a snake): it has no trunk to tell from a limb, so
//! preferences decide.

use nalgebra::DMatrix;

use super::{BoneSet, Settings};

pub fn chain_position(arm: &BoneSet, human: &BoneSet, settings: &Settings) -> DMatrix<f64> {
    let (n, m) = (arm.len(), human.len());
    let single_chain = arm.chains.chains.len() == 1;
    DMatrix::from_fn(n, m, |i, j| {
        let mut position: f64 = 0.0;
        if let (Some(a), Some(h)) = (arm.root_pos[i], human.root_pos[j])
            && a == h
        {
            position = position.max(settings.chain_root_bonus);
        }
        if let (Some(a), Some(h)) = (arm.tip_pos[i], human.tip_pos[j])
            && a == h
        {
            position = position.max(settings.chain_tip_bonus);
        }
        let ca = arm.chains.chain(i);
        let ch = human.chains.chain(j);
        let attach = match (ca.trunk_pos, ch.trunk_pos) {
            (None, None) if single_chain => 0.0,
            (None, None) => 1.0,
            (Some(a), Some(h)) if ca.depth == ch.depth => (1.0 - (a - h).abs()).max(0.0),
            _ => 0.0,
        };
        position + settings.attach_weight * attach
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::tests::{human_set, lamp_set};
    use crate::skeleton::Profile;

    #[test]
    fn lamp_bones_meet_arm_bones_at_both_ends() {
        let s = Settings::default();
        let lamp = lamp_set(5);
        let human = human_set(Profile::KinectV1);
        let c = chain_position(&lamp, &human, &s);
        let j = |n: &str| human.index(n);
        // Counted from the root: lamp bone 1 ↔ upper arm; from the tip: lamp bone 5 ↔ hand.
        assert_eq!(c[(0, j("upper_arm.L"))], s.chain_root_bonus);
        assert_eq!(c[(4, j("hand.L"))], s.chain_tip_bonus);
        // Bone 3 is third from the root (hand) and third from the tip (upper arm): the tip wins.
        assert_eq!(c[(2, j("upper_arm.R"))], s.chain_tip_bonus);
        assert_eq!(c[(2, j("hand.R"))], s.chain_root_bonus);
        assert_eq!(c[(3, j("shin.L"))], 0.0);
        // A single chain gets no trunk bonus.
        assert_eq!(c[(0, j("spine"))], s.chain_root_bonus);
    }

    #[test]
    fn limbs_attach_where_human_limbs_attach() {
        let s = Settings::default();
        let dog = crate::mapping::tests::set_of(&crate::mapping::tests::load("dog.toml"));
        let human = human_set(Profile::KinectV1);
        let c = chain_position(&dog, &human, &s);
        let front = dog.index("front_leg.L");
        let back = dog.index("back_leg.L");
        let (arm, leg) = (human.index("upper_arm.L"), human.index("thigh.L"));
        assert!(c[(front, arm)] > c[(front, leg)] + 0.5 * s.attach_weight);
        assert!(c[(back, leg)] > c[(back, arm)] + 0.5 * s.attach_weight);
    }
}
