//! Bone-tree helpers shared by the loaders and the scorer: traversal orders, subtree sizes,
//! and the rule that says which child continues a bone's chain.

use crate::side::Side;

/// Children before parents, over a forest given by parent and child lists.
pub fn post_order(parent: &[Option<usize>], children: &[Vec<usize>]) -> Vec<usize> {
    let mut order = Vec::with_capacity(parent.len());
    let mut stack: Vec<(usize, bool)> = (0..parent.len())
        .filter(|&i| parent[i].is_none())
        .map(|i| (i, false))
        .collect();
    while let Some((i, expanded)) = stack.pop() {
        if expanded {
            order.push(i);
        } else {
            stack.push((i, true));
            stack.extend(children[i].iter().map(|&c| (c, false)));
        }
    }
    order
}

/// Number of bones in each bone's subtree, itself included.
pub fn subtree_sizes(parent: &[Option<usize>], children: &[Vec<usize>]) -> Vec<usize> {
    let mut size = vec![1usize; parent.len()];
    for i in post_order(parent, children) {
        if let Some(p) = parent[i] {
            size[p] += size[i];
        }
    }
    size
}

/// The child that continues bone `i`'s chain: its only child on the same side, or the
/// same-side child whose subtree holds at least twice as many bones as any other same-side
/// child's (a spine among a tail and legs, not one finger among several). `None` ends the
/// chain at `i`, and each child starts a chain of its own.
pub fn continuation(
    i: usize,
    children: &[usize],
    side: &[Option<Side>],
    subtree: &[usize],
) -> Option<usize> {
    let mut same: Vec<usize> = children
        .iter()
        .copied()
        .filter(|&c| side[c] == side[i])
        .collect();
    same.sort_by_key(|&c| std::cmp::Reverse(subtree[c]));
    match same.as_slice() {
        [] => None,
        [only] => Some(*only),
        [a, b, ..] => (subtree[*a] >= 2 * subtree[*b]).then_some(*a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn children(parent: &[Option<usize>]) -> Vec<Vec<usize>> {
        let mut c = vec![Vec::new(); parent.len()];
        for (i, p) in parent.iter().enumerate() {
            if let Some(p) = *p {
                c[p].push(i);
            }
        }
        c
    }

    #[test]
    fn sizes_and_order() {
        let parent = [None, Some(0), Some(1), Some(0)];
        let ch = children(&parent);
        assert_eq!(subtree_sizes(&parent, &ch), vec![4, 2, 1, 1]);
        let order = post_order(&parent, &ch);
        for (k, &i) in order.iter().enumerate() {
            if let Some(p) = parent[i] {
                assert!(order[k..].contains(&p));
            }
        }
    }

    #[test]
    fn a_spine_continues_equal_fingers_do_not() {
        // 0 → {1 → 2 → 3, 4}: 1 holds three bones, 4 one.
        let parent = [None, Some(0), Some(1), Some(2), Some(0)];
        let ch = children(&parent);
        let size = subtree_sizes(&parent, &ch);
        let side = [None; 5];
        assert_eq!(continuation(0, &ch[0], &side, &size), Some(1));
        // 0 → {1 → 2, 3 → 4}: equal.
        let parent = [None, Some(0), Some(1), Some(0), Some(3)];
        let ch = children(&parent);
        let size = subtree_sizes(&parent, &ch);
        assert_eq!(continuation(0, &ch[0], &side, &size), None);
        // A sided child never continues an unsided bone.
        let side = [None, Some(Side::Left), Some(Side::Left), None, None];
        assert_eq!(continuation(0, &ch[0], &side, &size), Some(3));
    }
}
