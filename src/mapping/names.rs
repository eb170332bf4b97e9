//! Names as evidence (beyond the paper, in its spirit of using all the armature tells): what a
//! bone's name says it is, as a bonus that the topology and the geometry can overrule.
//!
//! A bone name's words ([`super::helpers::words`]: `mixamorig:LeftUpLeg` → `mixamorig`, `left`,
//! `up`, `leg`) name a part of a human body or none. The term scores `name_weight` for a pair
//! whose armature bone names the human bone's own part, half of it where the name only names
//! the part's arm or leg (`Wing.L` against any arm bone), and nothing otherwise; it adds to the
//! chain term, so symmetry gates it like the rest (a `.L` name never pulls toward the right
//! arm). With the default weight a name decides between bones the structure finds alike
//! (which of a human rig's trunk bones is the neck) and gives way where the structure is
//! clear: the attachment term alone outweighs it, so a quadruped's `BackShoulder.L` stays on
//! the leg.
//!
//! The words, by part (the human bone it names in brackets):
//! - hips, pelvis (`spine`, the trunk's root); spine, chest, torso, abdomen, waist, belly
//!   (`spine.001`, or `spine` where the profile has no `spine.001`); neck (`neck`); head
//!   (`head`, where the profile has one);
//! - clavicle, collar, collarbone, shoulder (`shoulder`); arm, upperarm, or up/upper with arm
//!   (`upper_arm`); forearm, lowerarm, elbow, or low/lower/fore with arm (`forearm`); hand,
//!   wrist, palm (`hand`); wing, fin, flipper (the arm, any bone of it);
//! - thigh, femur, upleg, upperleg, or up/upper with leg (`thigh`); leg, shin, calf, knee,
//!   lowerleg, lowleg, or low/lower with leg (`shin`); foot, ankle (`foot`);
//! - with front or fore, a leg word names the arm's part in the same place (a quadruped's
//!   `FrontUpperLeg.L` is an upper arm, as the animator's convention has it); with back, hind
//!   or rear it stays a leg, and a shoulder word a leg's girdle (the limb only).

use super::helpers::words;
use crate::skeleton::Group;

/// A part of the body a name can say.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Hips,
    Spine,
    Neck,
    Head,
    Clavicle,
    UpperArm,
    Forearm,
    Hand,
    Thigh,
    Shin,
    Foot,
}

/// The limb a part, or a name, belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limb {
    Trunk,
    Arm,
    Leg,
}

impl Part {
    pub fn limb(self) -> Limb {
        match self {
            Part::Hips | Part::Spine | Part::Neck | Part::Head => Limb::Trunk,
            Part::Clavicle | Part::UpperArm | Part::Forearm | Part::Hand => Limb::Arm,
            Part::Thigh | Part::Shin | Part::Foot => Limb::Leg,
        }
    }

    /// The arm's part in a leg part's place (a front leg's).
    fn front(self) -> Part {
        match self {
            Part::Thigh => Part::UpperArm,
            Part::Shin => Part::Forearm,
            Part::Foot => Part::Hand,
            p => p,
        }
    }
}

/// What a bone's name says: a part, or only a limb, or nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Said {
    pub part: Option<Part>,
    pub limb: Option<Limb>,
}

/// What an armature bone's name says.
pub fn said(name: &str) -> Said {
    let w = words(name);
    let has = |x: &str| w.iter().any(|v| v == x);
    let any = |xs: &[&str]| xs.iter().any(|x| has(x));
    let front = any(&["front", "fore"]);
    let back = any(&["back", "hind", "rear"]);
    let upper = any(&["up", "upper"]);
    let lower = any(&["low", "lower"]) || has("fore");
    let part = if has("neck") {
        Some(Part::Neck)
    } else if has("head") {
        Some(Part::Head)
    } else if any(&["hips", "pelvis"]) {
        Some(Part::Hips)
    } else if any(&["spine", "chest", "torso", "abdomen", "waist", "belly"]) {
        Some(Part::Spine)
    } else if any(&["clavicle", "collar", "collarbone", "shoulder"]) {
        Some(Part::Clavicle)
    } else if any(&["forearm", "lowerarm", "elbow"]) || (has("arm") && lower) {
        Some(Part::Forearm)
    } else if any(&["upperarm", "arm"]) {
        Some(Part::UpperArm)
    } else if any(&["hand", "wrist", "palm"]) {
        Some(Part::Hand)
    } else if any(&["thigh", "femur", "upleg", "upperleg"]) || (has("leg") && upper) {
        Some(Part::Thigh)
    } else if any(&["leg", "shin", "calf", "knee", "lowerleg", "lowleg"]) {
        Some(Part::Shin)
    } else if any(&["foot", "ankle"]) {
        Some(Part::Foot)
    } else {
        None
    };
    let part = match part {
        Some(p) if front && p.limb() == Limb::Leg => Some(p.front()),
        // A hind limb's girdle: a leg, though no leg bone is its part.
        Some(Part::Clavicle) if back => {
            return Said {
                part: None,
                limb: Some(Limb::Leg),
            };
        }
        p => p,
    };
    let limb = part
        .map(Part::limb)
        .or_else(|| any(&["wing", "fin", "flipper"]).then_some(Limb::Arm));
    Said { part, limb }
}

/// The part a human bone of a profile is, from its name and group (`None`: a rigid girdle,
/// fingers, a thumb). `has_spine_001`: the profile's trunk has a `spine.001` (NiTE's has
/// not: its `spine` is the whole back).
pub fn part_of(name: &str, has_spine_001: bool) -> Option<Part> {
    let base = name.split('.').next().unwrap_or(name);
    Some(match (base, name) {
        (_, "spine.001") => Part::Spine,
        ("spine", _) if has_spine_001 => Part::Hips,
        ("spine", _) => Part::Spine,
        ("neck", _) => Part::Neck,
        ("head", _) => Part::Head,
        ("shoulder", _) => Part::Clavicle,
        ("upper_arm", _) => Part::UpperArm,
        ("forearm", _) => Part::Forearm,
        ("hand", _) => Part::Hand,
        ("thigh", _) => Part::Thigh,
        ("shin", _) => Part::Shin,
        ("foot", _) => Part::Foot,
        _ => return None,
    })
}

/// A human group's limb.
pub fn limb_of(group: Group) -> Limb {
    match group {
        Group::Body => Limb::Trunk,
        Group::ArmL | Group::ArmR => Limb::Arm,
        Group::LegL | Group::LegR => Limb::Leg,
    }
}

/// The term for an armature bone whose name says `said` against a human bone of `part` in
/// `group`, 0..=1: 1 for the part itself, ½ for its arm or leg only (every trunk bone is on
/// the trunk: saying so tells none from another).
pub fn agreement(said: Said, part: Option<Part>, group: Option<Group>) -> f64 {
    if said.part.is_some() && said.part == part {
        1.0
    } else if said.limb.is_some_and(|l| l != Limb::Trunk) && said.limb == group.map(limb_of) {
        0.5
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(name: &str) -> Option<Part> {
        said(name).part
    }

    #[test]
    fn names_of_the_common_conventions() {
        use Part::*;
        for (name, expected) in [
            ("mixamorig:Hips", Some(Hips)),
            ("mixamorig:Spine2", Some(Spine)),
            ("mixamorig:Neck", Some(Neck)),
            ("mixamorig:LeftShoulder", Some(Clavicle)),
            ("mixamorig:LeftArm", Some(UpperArm)),
            ("mixamorig:LeftForeArm", Some(Forearm)),
            ("mixamorig:LeftHand", Some(Hand)),
            ("mixamorig:LeftUpLeg", Some(Thigh)),
            ("mixamorig:LeftLeg", Some(Shin)),
            ("mixamorig:LeftFoot", Some(Foot)),
            ("upperarm.l", Some(UpperArm)),
            ("lowerarm.l", Some(Forearm)),
            ("calf.r", Some(Shin)),
            ("clavicle.l", Some(Clavicle)),
            ("neck_01", Some(Neck)),
            ("UpperLeg.L", Some(Thigh)),
            ("LowerLeg.R", Some(Shin)),
            ("DEF-thigh.L", Some(Thigh)),
            ("Tail3", None),
            ("Ear1.L", None),
        ] {
            assert_eq!(part(name), expected, "{name}");
        }
    }

    #[test]
    fn front_legs_are_arms_and_hind_girdles_legs() {
        assert_eq!(part("FrontUpperLeg.L"), Some(Part::UpperArm));
        assert_eq!(part("FrontLowerLeg.R"), Some(Part::Forearm));
        assert_eq!(part("FrontFoot.L"), Some(Part::Hand));
        assert_eq!(part("FrontShoulder.L"), Some(Part::Clavicle));
        assert_eq!(part("BackUpperLeg.L"), Some(Part::Thigh));
        assert_eq!(part("HindFoot.R"), Some(Part::Foot));
        let girdle = said("BackShoulder.L");
        assert_eq!((girdle.part, girdle.limb), (None, Some(Limb::Leg)));
        assert_eq!(said("Wing.L").limb, Some(Limb::Arm));
    }

    #[test]
    fn agreement_is_the_part_or_half_for_the_limb() {
        let h = |n: &str| part_of(n, true);
        let wing = said("Wing.L");
        let thigh = said("thigh.L");
        assert_eq!(agreement(thigh, h("thigh.L"), Some(Group::LegL)), 1.0);
        assert_eq!(agreement(thigh, h("shin.L"), Some(Group::LegL)), 0.5);
        assert_eq!(agreement(thigh, h("upper_arm.L"), Some(Group::ArmL)), 0.0);
        assert_eq!(agreement(wing, h("forearm.L"), Some(Group::ArmL)), 0.5);
        assert_eq!(
            agreement(said("Bone.003"), h("spine"), Some(Group::Body)),
            0.0
        );
        assert_eq!(agreement(said("chest"), h("neck"), Some(Group::Body)), 0.0);
        // NiTE's spine is the whole back; elsewhere the trunk's root is the hips.
        assert_eq!(part_of("spine", false), Some(Part::Spine));
        assert_eq!(h("spine"), Some(Part::Hips));
        assert_eq!(h("pelvis.L"), None);
    }
}
