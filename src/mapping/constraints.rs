//! Step 3 (paper §3.3): motion constraints. Two bones with similar degrees of freedom are the
//! better pair: each pair is penalised `dof_penalty × |dof_a − dof_h| / 3`, so a pair whose
//! rotational freedoms differ by all three axes loses the whole weight. Pairs whose kinds of
//! motion cannot correspond are forbidden: a rigid armature bone (nothing to drive), a
//! translation-only armature bone (human bones only rotate), and a rigid human bone (the
//! pelvis halves: nothing to drive with).

use nalgebra::DMatrix;

use super::BoneSet;
use crate::armature::MotionKind;

/// One pair's penalty (≤ 0): `dof_penalty` × the difference in degrees of freedom, over 3.
pub fn penalty(arm: &BoneSet, human: &BoneSet, dof_penalty: f64, i: usize, j: usize) -> f64 {
    -dof_penalty * f64::from(arm.dof[i].abs_diff(human.dof[j])) / 3.0
}

/// The pairs whose motions cannot correspond.
pub fn forbidden(arm: &BoneSet, human: &BoneSet) -> DMatrix<bool> {
    DMatrix::from_fn(arm.len(), human.len(), |i, j| {
        !compatible(arm.kind[i], human.kind[j])
    })
}

/// Whether an armature bone with motion `a` can be driven by a human bone with motion `h`.
pub fn compatible(a: MotionKind, h: MotionKind) -> bool {
    matches!((a, h), (MotionKind::Rotates, MotionKind::Rotates))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::tests::bone_set;

    #[test]
    fn penalty_grows_with_the_dof_difference() {
        let arm = bone_set(&[(None, 3), (Some(0), 1)]);
        let human = bone_set(&[(None, 3), (Some(0), 1), (Some(0), 2)]);
        let p = |i, j| penalty(&arm, &human, 0.3, i, j);
        assert_eq!(p(0, 0), 0.0);
        assert!((p(0, 1) + 0.2).abs() < 1e-12); // |3 − 1| / 3 × 0.3
        assert!((p(1, 2) + 0.1).abs() < 1e-12);
        assert!(forbidden(&arm, &human).iter().all(|&x| !x));
    }

    #[test]
    fn incompatible_motion_is_forbidden() {
        let arm = bone_set(&[(None, 3), (Some(0), 0)]);
        let human = bone_set(&[(None, 3), (Some(0), 0)]);
        let f = forbidden(&arm, &human);
        assert!(!f[(0, 0)]);
        assert!(f[(0, 1)], "a rigid human bone drives nothing");
        assert!(f[(1, 0)], "a rigid armature bone has nothing to drive");
        assert!(!compatible(MotionKind::TranslatesOnly, MotionKind::Rotates));
    }
}
