//! Step 1 (paper §3.1): a skeleton as a directed graph. Bones are nodes; each parent → child
//! relation is an edge. The paper's matrices are available in dense form (edge-source `A_s`,
//! edge-terminus `A_t`, adjacency `A = A_s A_tᵀ`, out- and in-degree diagonals) for tests and
//! for showing; the scorer itself works on the tree's parent and child lists, which describe
//! the same graph in O(n).

use nalgebra::DMatrix;

/// A forest of bones as parent and child lists.
#[derive(Debug, Clone)]
pub struct Graph {
    pub parent: Vec<Option<usize>>,
    pub children: Vec<Vec<usize>>,
}

impl Graph {
    pub fn from_parents(parent: Vec<Option<usize>>) -> Graph {
        let mut children = vec![Vec::new(); parent.len()];
        for (i, p) in parent.iter().enumerate() {
            if let Some(p) = *p {
                children[p].push(i);
            }
        }
        Graph { parent, children }
    }

    pub fn len(&self) -> usize {
        self.parent.len()
    }

    pub fn is_empty(&self) -> bool {
        self.parent.is_empty()
    }

    /// Number of outgoing edges (children) of node `i`: the diagonal of `D_As = A_s A_sᵀ`.
    pub fn out_degree(&self, i: usize) -> f64 {
        self.children[i].len() as f64
    }

    /// Number of incoming edges (1 for every bone but a root): the diagonal of `D_At`.
    pub fn in_degree(&self, i: usize) -> f64 {
        if self.parent[i].is_some() { 1.0 } else { 0.0 }
    }

    /// The edges, one per non-root bone, as (source, terminus) = (parent, child), ordered by
    /// child.
    pub fn edges(&self) -> Vec<(usize, usize)> {
        self.parent
            .iter()
            .enumerate()
            .filter_map(|(c, p)| p.map(|p| (p, c)))
            .collect()
    }

    /// The edge-source and edge-terminus matrices `A_s`, `A_t` (n × edges):
    /// `[A_s]_ij = 1` if edge j leaves node i, `[A_t]_ij = 1` if edge j ends at node i.
    pub fn edge_matrices(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let edges = self.edges();
        let mut source = DMatrix::zeros(self.len(), edges.len());
        let mut terminus = DMatrix::zeros(self.len(), edges.len());
        for (j, &(s, t)) in edges.iter().enumerate() {
            source[(s, j)] = 1.0;
            terminus[(t, j)] = 1.0;
        }
        (source, terminus)
    }

    /// The adjacency matrix `A = A_s A_tᵀ`: `[A]_ik = 1` if k is a child of i.
    pub fn adjacency(&self) -> DMatrix<f64> {
        let (s, t) = self.edge_matrices();
        s * t.transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0 → 1 → 2, 0 → 3
    fn small() -> Graph {
        Graph::from_parents(vec![None, Some(0), Some(1), Some(0)])
    }

    #[test]
    fn adjacency_is_source_times_terminus_transposed() {
        let g = small();
        let a = g.adjacency();
        let mut expected = DMatrix::zeros(4, 4);
        expected[(0, 1)] = 1.0;
        expected[(1, 2)] = 1.0;
        expected[(0, 3)] = 1.0;
        assert_eq!(a, expected);
    }

    #[test]
    fn degree_matrices_match_the_paper() {
        let g = small();
        let (s, t) = g.edge_matrices();
        let d_out = &s * s.transpose();
        let d_in = &t * t.transpose();
        for i in 0..4 {
            assert_eq!(d_out[(i, i)], g.out_degree(i));
            assert_eq!(d_in[(i, i)], g.in_degree(i));
            for k in 0..4 {
                if k != i {
                    assert_eq!((d_out[(i, k)], d_in[(i, k)]), (0.0, 0.0));
                }
            }
        }
        assert_eq!((g.out_degree(0), g.in_degree(0)), (2.0, 0.0));
        assert_eq!((g.out_degree(2), g.in_degree(2)), (0.0, 1.0));
    }
}
