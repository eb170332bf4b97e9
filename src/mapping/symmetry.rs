//! Step 5 (paper §3.5): symmetry. The human skeleton splits into five groups; an armature
//! bone with a side (`.L`, `Left...`, see [`crate::side`]) may only go to its own side's
//! groups. The scores so far are multiplied by `symmetry_same` (2) for a sided bone against a
//! group of its side, `symmetry_opposite` (0) against the other side, and 1 wherever either
//! has no side.

use super::{BoneSet, BySide, MappingSettings};
use crate::side::Side;

pub fn symmetry(arm: &BoneSet, human: &BoneSet, settings: &MappingSettings) -> BySide {
    let row = |side: Option<Side>| -> Vec<f64> {
        (0..human.len())
            .map(|j| match (side, human.side[j]) {
                (Some(a), Some(h)) if a == h => settings.symmetry_same,
                (Some(_), Some(_)) => settings.symmetry_opposite,
                _ => 1.0,
            })
            .collect()
    };
    BySide::of_sides(
        &arm.side,
        [row(None), row(Some(Side::Left)), row(Some(Side::Right))],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::tests::{human_set, set_of};
    use crate::skeleton::Profile;

    #[test]
    fn zero_one_two() {
        let fish = set_of(&crate::mapping::tests::load("fish.toml"));
        let human = human_set(Profile::KinectV1);
        let s = symmetry(&fish, &human, &MappingSettings::default());
        let fin_r = fish.index("fin.R");
        let body = fish.index("body");
        assert_eq!(s[(fin_r, human.index("upper_arm.R"))], 2.0);
        assert_eq!(s[(fin_r, human.index("thigh.R"))], 2.0);
        assert_eq!(s[(fin_r, human.index("upper_arm.L"))], 0.0);
        assert_eq!(s[(fin_r, human.index("spine"))], 1.0);
        assert_eq!(s[(body, human.index("upper_arm.L"))], 1.0);
    }
}
