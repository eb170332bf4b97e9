//! Step 6a (paper §3.7): preferences. The scorer alone readily picks clavicles, which are poor
//! controls; so every human bone carries a preference (its profile's value, or the user's
//! `[mapping.preference]`), added as `preference_weight × preference` wherever symmetry allows
//! the pair. Upper arms, forearms and hands score highest, which is also why a lamp, a chain
//! with nothing to tell limb from trunk, goes onto the arms. Forced pairs (`[mapping.pin]`),
//! forbidden pairs (`[mapping.forbid]`), limb exclusivity and the second assignment pass are
//! applied in [`super::assign`].

use super::BySide;

pub fn preferences(preference: &[f64], symmetry: &BySide, weight: f64) -> BySide {
    symmetry.map(|_, j, s| if s > 0.0 { weight * preference[j] } else { 0.0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn added_only_where_symmetry_allows() {
        // Bone 0 has no side, bone 1 is left.
        let sym = BySide::of_sides(
            &[None, Some(crate::side::Side::Left)],
            [vec![1.0, 0.0], vec![2.0, 1.0], vec![0.0, 0.0]],
        );
        let p = preferences(&[1.0, 0.2], &sym, 2.0);
        let got: Vec<f64> = [(0, 0), (0, 1), (1, 0), (1, 1)]
            .iter()
            .map(|&ij| p[ij])
            .collect();
        assert_eq!(got, [2.0, 0.0, 2.0, 0.4]);
    }
}
