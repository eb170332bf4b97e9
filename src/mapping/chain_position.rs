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
//! depth, Δ being the difference of their limb positions ([`super::chains`]: human legs 0,
//! arms 1). Trunk against trunk scores the full weight, except for an
//! armature that is a single chain (a lamp, a snake): it has no trunk to tell from a limb, so
//! preferences decide.
//!
//! And the paper's *length of paths*, measured: a chain scores `chain_length_weight ×
//! shorter / longer` against a human chain, their lengths being their reach relative to each
//! skeleton's farthest-reaching chain ([`super::chains`]). So a thirteen-bone chain winding
//! round a face does not pass for an arm.

//!
//! Beyond the paper, the *hang* of a limb ([`hang`]): a limb chain scores `hang_weight ×
//! hang_a × hang_h`, each chain's hang being how steeply it runs down from its first bone's
//! head to its last bone's tail: 0 at 37° from straight down or more (arms held out in an
//! A-pose, level or rising chains), rising to 1 straight down. Human legs hang, arms
//! in the T-pose do not, so a body's long legs under short arms (a tyrannosaur's) stay legs,
//! and a two-legged robot's legs go to the legs; a quadruped's front legs hang as its hind
//! legs do, so between them the attachment term decides.

use super::{BoneSet, MappingSettings};

/// One pair's chain term: position, attachment and length together.
pub fn bonus(
    arm: &BoneSet,
    human: &BoneSet,
    settings: &MappingSettings,
    i: usize,
    j: usize,
) -> f64 {
    position(arm, human, settings, i, j)
        + settings.attach_weight * attachment(arm, human, i, j)
        + settings.chain_length_weight * length(arm, human, i, j)
}

/// The position bonus: the same place counted from the chains' root ends, or back from
/// their tips; the larger bonus where both hold.
pub fn position(
    arm: &BoneSet,
    human: &BoneSet,
    settings: &MappingSettings,
    i: usize,
    j: usize,
) -> f64 {
    let same = |a: Option<u8>, h: Option<u8>| a.is_some() && a == h;
    let mut bonus: f64 = 0.0;
    if same(arm.root_pos[i], human.root_pos[j]) {
        bonus = bonus.max(settings.chain_root_bonus);
    }
    if same(arm.tip_pos[i], human.tip_pos[j]) {
        bonus = bonus.max(settings.chain_tip_bonus);
    }
    bonus
}

/// The attachment term, 0..=1: how alike the places are where the two chains join the trunk.
pub fn attachment(arm: &BoneSet, human: &BoneSet, i: usize, j: usize) -> f64 {
    let ca = arm.chains.chain(i);
    let ch = human.chains.chain(j);
    // Limb positions compare limb against limb; an armature with limbs at one place only
    // (a fish's two fins) has no such scale, so both sides use trunk positions.
    let (pa, ph) = if arm.chains.limbs_spread {
        (ca.limb_pos, ch.limb_pos)
    } else {
        (ca.trunk_pos, ch.trunk_pos)
    };
    match (pa, ph) {
        (None, None) if arm.chains.chains.len() == 1 => 0.0,
        (None, None) => 1.0,
        (Some(a), Some(h)) if ca.depth == ch.depth => (1.0 - (a - h).abs()).max(0.0),
        _ => 0.0,
    }
}

/// A chain hangs from this cosine of its angle to straight down (37°) and hangs fully at 0°:
/// legs hang, and so do a quadruped's front legs, but arms held out in an A-pose (45°) do not.
const HANG_FROM: f64 = 0.8;

/// The hang term, 0..=1: how both limb chains hang down (see the module doc); 0 for trunks.
pub fn hang(arm: &BoneSet, human: &BoneSet, i: usize, j: usize) -> f64 {
    let of = |set: &BoneSet, b: usize| {
        let c = set.chains.chain(b);
        if c.depth == 0 {
            return 0.0;
        }
        let d = set.tail[*c.bones.last().expect("a chain has bones")] - set.head[c.bones[0]];
        let len = d.norm();
        if len > 0.0 {
            ((-d.y / len - HANG_FROM) / (1.0 - HANG_FROM)).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    of(arm, i) * of(human, j)
}

/// The length term, 0..=1: the shorter reach over the longer.
pub fn length(arm: &BoneSet, human: &BoneSet, i: usize, j: usize) -> f64 {
    let (a, h) = (arm.chains.chain(i).length, human.chains.chain(j).length);
    if a > 0.0 && h > 0.0 {
        a.min(h) / a.max(h)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::tests::{human_set, lamp_set};
    use crate::skeleton::Profile;

    #[test]
    fn lamp_bones_meet_arm_bones_at_both_ends() {
        let s = MappingSettings::default();
        let lamp = lamp_set(5);
        let human = human_set(Profile::KinectV1);
        let c = |i: usize, h: &str| position(&lamp, &human, &s, i, human.index(h));
        // Counted from the root: lamp bone 1 ↔ upper arm; from the tip: lamp bone 5 ↔ hand.
        assert_eq!(c(0, "upper_arm.L"), s.chain_root_bonus);
        assert_eq!(c(4, "hand.L"), s.chain_tip_bonus);
        // Bone 3 is third from the root (hand) and third from the tip (upper arm): the tip wins.
        assert_eq!(c(2, "upper_arm.R"), s.chain_tip_bonus);
        assert_eq!(c(2, "hand.R"), s.chain_root_bonus);
        assert_eq!(c(3, "shin.L"), 0.0);
        assert_eq!(c(0, "spine"), s.chain_root_bonus);
        // A single chain is no trunk: no attachment bonus against the human trunk.
        assert_eq!(attachment(&lamp, &human, 0, human.index("spine")), 0.0);
        // The term is the three parts, weighted.
        let j = human.index("thigh.R");
        let expected = position(&lamp, &human, &s, 1, j)
            + s.attach_weight * attachment(&lamp, &human, 1, j)
            + s.chain_length_weight * length(&lamp, &human, 1, j);
        assert_eq!(bonus(&lamp, &human, &s, 1, j), expected);
    }

    #[test]
    fn reach_tells_a_limb_from_a_winding_chain() {
        use crate::mapping::tests::bones;
        // From a root: five short bones winding back to where they began, and a straight
        // two-bone limb.
        let set = bones(&[
            ("root", None, [0.0, 0.0, 0.0], [0.0, 0.1, 0.0]),
            ("w.L", Some("root"), [0.0, 0.1, 0.0], [0.1, 0.1, 0.0]),
            ("w.L.001", Some("w.L"), [0.1, 0.1, 0.0], [0.1, 0.2, 0.0]),
            ("w.L.002", Some("w.L.001"), [0.1, 0.2, 0.0], [0.0, 0.2, 0.0]),
            (
                "w.L.003",
                Some("w.L.002"),
                [0.0, 0.2, 0.0],
                [0.02, 0.12, 0.0],
            ),
            ("arm.R", Some("root"), [0.0, 0.1, 0.0], [-0.3, 0.1, 0.0]),
            (
                "arm.R.001",
                Some("arm.R"),
                [-0.3, 0.1, 0.0],
                [-0.6, 0.1, 0.0],
            ),
        ]);
        let human = human_set(Profile::KinectV1);
        let upper_arm = human.index("upper_arm.L");
        let winding = length(&set, &human, set.index("w.L"), upper_arm);
        let straight = length(&set, &human, set.index("arm.R"), human.index("upper_arm.R"));
        assert!(winding < 0.15, "{winding}");
        assert!(straight > 0.7, "{straight}");
    }

    #[test]
    fn limbs_attach_where_human_limbs_attach() {
        let s = MappingSettings::default();
        let dog = crate::mapping::tests::set_of(&crate::mapping::tests::load("dog.toml"));
        let human = human_set(Profile::KinectV1);
        let c = |i, j| bonus(&dog, &human, &s, i, j);
        let front = dog.index("front_leg.L");
        let back = dog.index("back_leg.L");
        let (arm, leg) = (human.index("upper_arm.L"), human.index("thigh.L"));
        assert!(c(front, arm) > c(front, leg) + 0.5 * s.attach_weight);
        assert!(c(back, leg) > c(back, arm) + 0.5 * s.attach_weight);
    }
}
