//! Step 2 (paper §3.2, Zager 2005): coupled node-edge similarity between the armature graph A
//! (n bones) and the human graph B (m bones).
//!
//! The paper iterates `x ← (A⊗B + Aᵀ⊗Bᵀ + D_As⊗D_Bs + D_At⊗D_Bt) x` from all ones, dividing by
//! the Frobenius norm after every step, where x stacks the rows of the n × m score matrix X.
//! The Kronecker matrix has (nm)² entries; this module never builds it. One step is
//!
//! `X ← A X Bᵀ + Aᵀ X B + (outdeg_A outdeg_Bᵀ) ∘ X + (indeg_A indeg_Bᵀ) ∘ X`
//!
//! and on trees `A X Bᵀ` sums X over pairs of children and `Aᵀ X B` reads X at the pair of
//! parents, so a step costs O(nm). The iteration converges slowly on skeleton graphs (the two
//! leading eigenvalues differ by well under 1%), so the result depends on the iteration count;
//! it is the `mapping.iterations` setting, 11 by default as in the paper.

use nalgebra::DMatrix;

use super::graph::Graph;

/// The node similarity matrix after `iterations` steps, armature rows × human columns, with
/// Frobenius norm 1 (or all zeros when neither graph has an edge).
pub fn similarity(a: &Graph, b: &Graph, iterations: u32) -> DMatrix<f64> {
    let (n, m) = (a.len(), b.len());
    let mut x = DMatrix::from_element(n, m, 1.0);
    let mut next = DMatrix::zeros(n, m);
    for _ in 0..iterations {
        for i in 0..n {
            for j in 0..m {
                // A X Bᵀ at (i, j): X summed over pairs of children, each child's row summed
                // first (the order of additions of a stored X Bᵀ, without storing it: at 10⁶
                // bones that matrix alone is 150 MB).
                let children: f64 = a.children[i]
                    .iter()
                    .map(|&k| b.children[j].iter().map(|&l| x[(k, l)]).sum::<f64>())
                    .sum();
                let parents = match (a.parent[i], b.parent[j]) {
                    (Some(p), Some(q)) => x[(p, q)],
                    _ => 0.0,
                };
                let degrees = a.out_degree(i) * b.out_degree(j) + a.in_degree(i) * b.in_degree(j);
                next[(i, j)] = children + parents + degrees * x[(i, j)];
            }
        }
        let norm = next.norm();
        if norm == 0.0 {
            return DMatrix::zeros(n, m);
        }
        next /= norm;
        std::mem::swap(&mut x, &mut next);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Equation (1) literally: the Kronecker matrix, applied to the row-stacked vector.
    fn dense(a: &Graph, b: &Graph, iterations: u32) -> DMatrix<f64> {
        let (n, m) = (a.len(), b.len());
        let (a_s, a_t) = a.edge_matrices();
        let (b_s, b_t) = b.edge_matrices();
        let am = &a_s * a_t.transpose();
        let bm = &b_s * b_t.transpose();
        let kron = am.kronecker(&bm)
            + am.transpose().kronecker(&bm.transpose())
            + (&a_s * a_s.transpose()).kronecker(&(&b_s * b_s.transpose()))
            + (&a_t * a_t.transpose()).kronecker(&(&b_t * b_t.transpose()));
        let mut x = nalgebra::DVector::from_element(n * m, 1.0);
        for _ in 0..iterations {
            x = &kron * x;
            x /= x.norm();
        }
        // x[i * m + j] is X[i][j]
        DMatrix::from_fn(n, m, |i, j| x[i * m + j])
    }

    fn tree(parents: &[Option<usize>]) -> Graph {
        Graph::from_parents(parents.to_vec())
    }

    fn human(profile: crate::skeleton::Profile) -> Graph {
        Graph::from_parents(profile.skeleton().bones.iter().map(|b| b.parent).collect())
    }

    #[test]
    fn matrix_free_matches_the_kronecker_form() {
        let graphs = [
            tree(&[None, Some(0), Some(1), Some(2), Some(3)]), // lamp: a chain
            tree(&[None, Some(0), Some(1), Some(0), Some(3), Some(0), Some(5)]), // fish
            tree(&[
                None,
                Some(0),
                Some(1),
                Some(1),
                Some(1),
                Some(0),
                Some(0),
                Some(3),
                Some(4),
            ]),
            human(crate::skeleton::Profile::KinectV1),
            human(crate::skeleton::Profile::Nite),
        ];
        for a in &graphs {
            for b in &graphs {
                for iterations in [1, 2, 11, 12] {
                    let fast = similarity(a, b, iterations);
                    let slow = dense(a, b, iterations);
                    let diff = (&fast - &slow).abs().max();
                    assert!(
                        diff < 1e-9,
                        "{} × {} after {iterations}: {diff}",
                        a.len(),
                        b.len()
                    );
                }
            }
        }
    }

    #[test]
    fn frobenius_normalised_and_non_negative() {
        let a = tree(&[None, Some(0), Some(0), Some(1)]);
        let b = human(crate::skeleton::Profile::KinectV1);
        let x = similarity(&a, &b, 11);
        assert!((x.norm() - 1.0).abs() < 1e-12);
        assert!(x.iter().all(|&v| v >= 0.0));
    }

    #[test]
    fn hubs_match_hubs() {
        // A bone with three children is most like the human bones with three children.
        let human = human(crate::skeleton::Profile::KinectV1);
        let star = tree(&[None, Some(0), Some(0), Some(0)]);
        let x = similarity(&star, &human, 11);
        let best = (0..human.len())
            .max_by(|&p, &q| x[(0, p)].total_cmp(&x[(0, q)]))
            .unwrap();
        assert!(
            human.children[best].len() == 3,
            "best match has {} children",
            human.children[best].len()
        );
    }

    #[test]
    fn graphs_without_edges_score_zero() {
        let one = tree(&[None]);
        let x = similarity(&one, &one, 11);
        assert_eq!(x[(0, 0)], 0.0);
    }

    #[test]
    fn iteration_count_matters() {
        // Why the count is a setting: 11 and 12 steps differ measurably on skeletons.
        let human = human(crate::skeleton::Profile::KinectV1);
        let lamp = tree(&[None, Some(0), Some(1), Some(2), Some(3)]);
        let d = (similarity(&lamp, &human, 11) - similarity(&lamp, &human, 12))
            .abs()
            .max();
        assert!(d > 1e-4, "{d}");
    }
}
