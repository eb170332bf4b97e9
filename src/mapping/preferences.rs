//! Step 6a (paper §3.7): preferences. The scorer alone readily picks clavicles, which are poor
//! controls; so every human bone carries a preference (its profile's value, or the user's
//! `[mapping.preference]`), added as `preference_weight × preference` wherever symmetry allows
//! the pair. Upper arms, forearms and hands score highest, which is also why a lamp, a chain
//! with nothing to tell limb from trunk, goes onto the arms. Forced pairs (`[mapping.pin]`),
//! forbidden pairs (`[mapping.forbid]`), limb exclusivity and the second assignment pass are
//! applied in [`super::assign`].

use nalgebra::DMatrix;

pub fn preferences(preference: &[f64], symmetry: &DMatrix<f64>, weight: f64) -> DMatrix<f64> {
    DMatrix::from_fn(symmetry.nrows(), symmetry.ncols(), |i, j| {
        if symmetry[(i, j)] > 0.0 {
            weight * preference[j]
        } else {
            0.0
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn added_only_where_symmetry_allows() {
        let sym = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 2.0, 1.0]);
        let p = preferences(&[1.0, 0.2], &sym, 2.0);
        assert_eq!(p, DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 2.0, 0.4]));
    }
}
