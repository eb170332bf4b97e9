//! Step 7 (paper §3.6–3.7): the assignment.
//!
//! In order:
//! 1. Pinned pairs (`[mapping.pin]`) are taken as they are; their human bones leave the pool.
//! 2. First pass: the Hungarian method (`pathfinding`'s Kuhn–Munkres) over the free bones,
//!    maximising the sum of squared scores. Pairs scoring zero or less, or forbidden, are not
//!    pairs. Rectangular either way: the smaller side is matched completely where it can be.
//! 3. Limb exclusivity (`exclusive_limbs`, the paper's "avoid the mapping of the unused parts
//!    of a mapped arm"): each human group used in the first pass belongs to the armature
//!    chain holding most of its bones; other bones placed in that group are unmapped, and
//!    the group's remaining bones are kept for the chain that owns it. A second pass assigns
//!    the bones still free to the free bones of groups no chain uses, and of groups their own
//!    chain owns. Before the owners are chosen and after the second pass, a limb chain keeps
//!    only the group holding most of its bones (a leg is never half on an arm), and the body
//!    belongs to the trunk whenever the trunk holds any of it.
//! 4. Tidying, which never lowers the score of a chain by more than a mirror's rounding:
//!    an unsided chain laid over both arms (or both legs) is rearranged into one run per
//!    side, its root end on the performer's left (a lamp: bones 1–2 left, 3–5 right); and the
//!    bones of one chain within one group are put back in chain order, unless that would make
//!    a forbidden pair.
//! 5. Spread. The trunk's (`spread_trunk`, on by default): its gaps
//!    between driven bones, and a head past a bone named neck. Then any chain's (`spread`, per
//!    chain `[mapping.spread_chain]`): a run of unmapped bones next to a mapped bone in its
//!    chain shares that bone's human bone, so one human bone drives a chain of several
//!    armature bones.

use nalgebra::DMatrix;
use pathfinding::kuhn_munkres::kuhn_munkres;
use pathfinding::matrix::Matrix;

use super::{BoneSet, Choices, MappingSettings, Matrices, Pair, Pin, Reason};
use crate::skeleton::Group;

/// Above this many rows per column, [`hungarian`] first keeps only the rows that can be in an
/// optimal matching (see there): far more than any hand-made rig has.
const PRUNE_ROWS_PER_COL: usize = 64;

/// Maximum-weight matching of `rows` to `cols` with weights `score²` (positive scores only).
/// `score` is read, not stored, so a masked or derived matrix costs nothing to pass.
pub fn hungarian(
    score: impl Fn(usize, usize) -> f64,
    rows: &[usize],
    cols: &[usize],
) -> Vec<(usize, usize)> {
    let weight = |i: usize, j: usize| {
        let s = score(i, j);
        if s.is_finite() && s > 0.0 { s * s } else { 0.0 }
    };
    let max = rows
        .iter()
        .flat_map(|&i| cols.iter().map(move |&j| (i, j)))
        .map(|(i, j)| weight(i, j))
        .fold(0.0, f64::max);
    if max <= 0.0 {
        return Vec::new();
    }
    // With many more rows than columns (an armature of thousands of bones onto 19 human bones),
    // only a column's `cols.len()` best rows can matter: a matching that used a worse row for
    // a column leaves one of that column's best rows free to take its place, at no loss. Among
    // rows of equal weight the first ones are kept (a long uniform chain ties everywhere), so
    // the result is one of the optimal matchings, and always the same one.
    let pruned: Vec<usize>;
    let rows = if rows.len() > PRUNE_ROWS_PER_COL * cols.len().max(1) {
        let k = cols.len();
        let mut keep = vec![false; rows.len()];
        let mut by_weight: Vec<(f64, usize)> = Vec::with_capacity(rows.len());
        let order = |a: &(f64, usize), b: &(f64, usize)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
        for &j in cols {
            by_weight.clear();
            by_weight.extend(
                rows.iter()
                    .enumerate()
                    .map(|(r, &i)| (weight(i, j), r))
                    .filter(|(w, _)| *w > 0.0),
            );
            if by_weight.len() > k {
                by_weight.select_nth_unstable_by(k - 1, order);
                by_weight.truncate(k);
            }
            for &(_, r) in &by_weight {
                keep[r] = true;
            }
        }
        pruned = rows
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(&i, _)| i)
            .collect();
        &pruned[..]
    } else {
        rows
    };
    // Kuhn–Munkres needs exact arithmetic: scale to integers. 1e12 at the largest weight keeps
    // sums over thousands of rows far from i64's limit and resolves weights to 1e-12.
    let scale = 1e12 / max;
    let int = |i: usize, j: usize| (weight(i, j) * scale).round() as i64;
    // Kuhn–Munkres wants no more rows than columns.
    let transposed = rows.len() > cols.len();
    let pairs: Vec<(usize, usize)> = if transposed {
        let m = Matrix::from_fn(cols.len(), rows.len(), |(c, r)| int(rows[r], cols[c]));
        let (_, assignment) = kuhn_munkres(&m);
        assignment
            .into_iter()
            .enumerate()
            .map(|(c, r)| (rows[r], cols[c]))
            .collect()
    } else {
        let m = Matrix::from_fn(rows.len(), cols.len(), |(r, c)| int(rows[r], cols[c]));
        let (_, assignment) = kuhn_munkres(&m);
        assignment
            .into_iter()
            .enumerate()
            .map(|(r, c)| (rows[r], cols[c]))
            .collect()
    };
    let mut pairs: Vec<_> = pairs
        .into_iter()
        .filter(|&(i, j)| weight(i, j) > 0.0)
        .collect();
    pairs.sort();
    pairs
}

pub fn assign(
    a: &BoneSet,
    h: &BoneSet,
    matrices: &Matrices,
    settings: &MappingSettings,
    choices: &Choices,
) -> (Vec<Pair>, Vec<(usize, Reason)>) {
    let (n, m) = (a.len(), h.len());
    let scores = &matrices.scores;
    let mut human_of: Vec<Option<usize>> = vec![None; n];
    let mut pinned = vec![false; n];
    let mut col_used = vec![false; m];
    for &(i, pin) in &choices.pins {
        pinned[i] = true;
        if let Pin::To(j) = pin {
            human_of[i] = Some(j);
            col_used[j] = true;
        }
    }

    // First pass.
    let rows: Vec<usize> = (0..n).filter(|&i| !pinned[i]).collect();
    let cols: Vec<usize> = (0..m).filter(|&j| !col_used[j]).collect();
    for (i, j) in hungarian(|i, j| scores[(i, j)], &rows, &cols) {
        human_of[i] = Some(j);
        col_used[j] = true;
    }

    // Limb exclusivity and the second pass.
    let mut limb_taken: Vec<Option<(Group, usize)>> = vec![None; n];
    if settings.exclusive_limbs {
        one_group_per_chain(a, h, scores, &pinned, &mut human_of, &mut col_used);
        // The chain that owns each human group used in the first pass.
        let mut owner: Vec<Option<usize>> = vec![None; Group::ALL.len()];
        for (g, group) in Group::ALL.into_iter().enumerate() {
            let members: Vec<usize> = (0..n)
                .filter(|&i| human_of[i].is_some_and(|j| h.group[j] == Some(group)))
                .collect();
            if members.is_empty() {
                continue;
            }
            let chain = owner_chain(a, scores, &human_of, &members, group == Group::Body);
            owner[g] = Some(chain);
            for &i in &members {
                if a.chains.chain_of[i] != chain && !pinned[i] {
                    let j = human_of[i].take().expect("member");
                    col_used[j] = false;
                    limb_taken[i] = Some((group, a.chains.chains[chain].bones[0]));
                }
            }
        }
        // Second pass: bones still free, onto the free bones of groups no chain uses, or of
        // groups their own chain uses (the rest of a limb stays with the chain that has it).
        let group_owner = |j: usize| {
            h.group[j]
                .and_then(|g| owner[Group::ALL.iter().position(|&x| x == g).expect("a group")])
        };
        let owners: Vec<Option<usize>> = (0..m).map(group_owner).collect();
        let masked = |i: usize, j: usize| match owners[j] {
            Some(c) if c != a.chains.chain_of[i] => f64::NEG_INFINITY,
            _ => scores[(i, j)],
        };
        let rows: Vec<usize> = (0..n)
            .filter(|&i| !pinned[i] && human_of[i].is_none())
            .collect();
        let cols: Vec<usize> = (0..m).filter(|&j| !col_used[j]).collect();
        for (i, j) in hungarian(masked, &rows, &cols) {
            human_of[i] = Some(j);
            col_used[j] = true;
            limb_taken[i] = None;
        }
        one_group_per_chain(a, h, scores, &pinned, &mut human_of, &mut col_used);
    }

    one_run_per_side(a, h, scores, &pinned, &mut human_of);
    chain_order(a, h, &matrices.forbidden, &pinned, &mut human_of);

    let mut spread = vec![false; n];
    if settings.spread_trunk {
        spread_trunk(
            a,
            h,
            &matrices.forbidden,
            &pinned,
            &mut human_of,
            &mut spread,
        );
    }
    spread_runs(
        a,
        settings,
        choices,
        &matrices.forbidden,
        &pinned,
        &mut human_of,
        &mut spread,
    );

    // The first armature bone each human bone drives, for the reasons given to the others.
    let mut holder: Vec<Option<usize>> = vec![None; m];
    for (i, j) in human_of.iter().enumerate() {
        if let Some(slot @ None) = j.and_then(|j| holder.get_mut(j)) {
            *slot = Some(i);
        }
    }
    let mut pairs = Vec::new();
    let mut unmapped = Vec::new();
    for i in 0..n {
        match human_of[i] {
            Some(j) => pairs.push(Pair {
                armature_bone: i,
                human_bone: j,
                score: scores[(i, j)],
                spread: spread[i],
                pinned: pinned[i],
            }),
            None => unmapped.push((
                i,
                reason(
                    i,
                    scores,
                    &matrices.forbidden,
                    pinned[i],
                    limb_taken[i],
                    &holder,
                ),
            )),
        }
    }
    (pairs, unmapped)
}

/// A limb chain drives one human group: of the groups its bones were placed on, it keeps the
/// one holding most of them (ties to the larger score sum), and its bones elsewhere are
/// unmapped (so a leg is never half on an arm). Pinned bones stay and do not count.
fn one_group_per_chain(
    a: &BoneSet,
    h: &BoneSet,
    scores: &DMatrix<f64>,
    pinned: &[bool],
    human_of: &mut [Option<usize>],
    col_used: &mut [bool],
) {
    for chain in a.chains.chains.iter().filter(|c| c.attach.is_some()) {
        let placed: Vec<(usize, Group)> = chain
            .bones
            .iter()
            .filter(|&&i| !pinned[i])
            .filter_map(|&i| Some((i, h.group[human_of[i]?]?)))
            .collect();
        let tally = |g: Group| {
            placed
                .iter()
                .filter(|&&(_, x)| x == g)
                .fold((0usize, 0.0f64), |(k, s), &(i, _)| {
                    (k + 1, s + scores[(i, human_of[i].expect("placed"))])
                })
        };
        let Some(keep) = Group::ALL
            .into_iter()
            .filter(|&g| tally(g).0 > 0)
            .max_by(|&p, &q| {
                let (tp, tq) = (tally(p), tally(q));
                tp.0.cmp(&tq.0).then(tp.1.total_cmp(&tq.1))
            })
        else {
            continue;
        };
        for &(i, g) in &placed {
            if g != keep {
                let j = human_of[i].take().expect("placed");
                col_used[j] = false;
            }
        }
    }
}

/// The chain that owns a human group: the one holding most of the group's bones, ties to the
/// larger score sum; for the body (`trunk_first`), a trunk holding any of it before the rest (a
/// two-bone tail does not take the body from a two-bone trunk).
fn owner_chain(
    a: &BoneSet,
    scores: &DMatrix<f64>,
    human_of: &[Option<usize>],
    members: &[usize],
    trunk_first: bool,
) -> usize {
    let is_trunk = |c: usize| trunk_first && a.chains.chains[c].attach.is_none();
    let mut best: Option<(usize, usize, f64)> = None;
    for &i in members {
        let c = a.chains.chain_of[i];
        let in_chain: Vec<usize> = members
            .iter()
            .copied()
            .filter(|&k| a.chains.chain_of[k] == c)
            .collect();
        let score: f64 = in_chain
            .iter()
            .map(|&k| human_of[k].map_or(0.0, |j| scores[(k, j)].max(0.0)))
            .sum();
        let better = match best {
            None => true,
            Some((b, count, s)) => {
                (is_trunk(c), in_chain.len()) > (is_trunk(b), count)
                    || ((is_trunk(c), in_chain.len()) == (is_trunk(b), count) && score > s)
            }
        };
        if better {
            best = Some((c, in_chain.len(), score));
        }
    }
    best.expect("members is not empty").0
}

/// The human bone on the other side (`upper_arm.L` ↔ `upper_arm.R`).
fn mirror(h: &BoneSet, j: usize) -> Option<usize> {
    let name = &h.names[j];
    let (stem, other) = if let Some(s) = name.strip_suffix(".L") {
        (s, ".R")
    } else if let Some(s) = name.strip_suffix(".R") {
        (s, ".L")
    } else {
        return None;
    };
    let target = format!("{stem}{other}");
    h.names.iter().position(|n| *n == target)
}

/// An unsided chain laid over both sides of a mirrored pair of groups is rearranged into one
/// run per side, the chain's root end on the left. Mirror pairs score the same for a bone
/// without a side, so this changes which solution of equal score is kept, never the score.
fn one_run_per_side(
    a: &BoneSet,
    h: &BoneSet,
    scores: &DMatrix<f64>,
    pinned: &[bool],
    human_of: &mut [Option<usize>],
) {
    use crate::side::Side;
    for chain in &a.chains.chains {
        if a.side[chain.bones[0]].is_some() || chain.bones.iter().any(|&i| pinned[i]) {
            continue;
        }
        let mirrored: Vec<usize> = chain
            .bones
            .iter()
            .copied()
            .filter(|&i| human_of[i].is_some_and(|j| mirror(h, j).is_some()))
            .collect();
        let sides: std::collections::BTreeSet<_> = mirrored
            .iter()
            .map(|&i| h.side[human_of[i].expect("filtered")])
            .collect();
        if sides.len() < 2 {
            continue;
        }
        let held_elsewhere: Vec<usize> = (0..human_of.len())
            .filter(|i| !mirrored.contains(i))
            .filter_map(|i| human_of[i])
            .collect();
        let mut side = Side::Left;
        let mut taken: Vec<usize> = Vec::new();
        let mut plan = Vec::new();
        let ok = mirrored.iter().all(|&i| {
            let j = human_of[i].expect("filtered");
            let on = |s: Side| {
                if h.side[j] == Some(s) {
                    Some(j)
                } else {
                    mirror(h, j)
                }
            };
            let Some(mut want) = on(side) else {
                return false;
            };
            if taken.contains(&want) {
                if side == Side::Right {
                    return false;
                }
                side = Side::Right;
                match on(side) {
                    Some(w) => want = w,
                    None => return false,
                }
            }
            if held_elsewhere.contains(&want) || taken.contains(&want) {
                return false;
            }
            // Only ever trade a bone for its exact mirror image.
            if (scores[(i, want)] - scores[(i, j)]).abs() > 1e-9 * scores[(i, j)].abs().max(1.0) {
                return false;
            }
            taken.push(want);
            plan.push((i, want));
            true
        });
        if ok {
            for (i, j) in plan {
                human_of[i] = Some(j);
            }
        }
    }
}

/// Within each (armature chain, human group), armature bones earlier in their chain get the
/// human bones nearer the group's root: chain order is kept.
fn chain_order(
    a: &BoneSet,
    h: &BoneSet,
    forbidden: &DMatrix<bool>,
    pinned: &[bool],
    human_of: &mut [Option<usize>],
) {
    for chain in &a.chains.chains {
        for group in Group::ALL {
            let bones: Vec<usize> = chain
                .bones
                .iter()
                .copied()
                .filter(|&i| !pinned[i] && human_of[i].is_some_and(|j| h.group[j] == Some(group)))
                .collect();
            if bones.len() < 2 {
                continue;
            }
            // The profile lists each group from its root end outwards.
            let mut humans: Vec<usize> = bones
                .iter()
                .map(|&i| human_of[i].expect("filtered"))
                .collect();
            humans.sort_unstable();
            // Never into a forbidden pair (the user's `[mapping.forbid]`).
            if bones.iter().zip(&humans).any(|(&i, &j)| forbidden[(i, j)]) {
                continue;
            }
            for (&i, j) in bones.iter().zip(humans) {
                human_of[i] = Some(j);
            }
        }
    }
}

/// The trunk's spread (`spread_trunk`): a run of unmapped trunk bones between two bones
/// driven by human trunk bones shares one of them, and so does the rest of the trunk past a
/// bone named neck that the human neck drives (the head: "spread along the neck"). A run
/// between shares the bone before it, so that the run and that bone together turn as its
/// human bone does and the limbs on the run's far end hang as they hang on the performer
/// (a human rig's two chest bones share `spine.001`, and its arms follow). Only a run after
/// the trunk's first driven bone shares the bone after it instead: the first carries the
/// performer's whole turn and the legs, which a share of it would leave behind.
fn spread_trunk(
    a: &BoneSet,
    h: &BoneSet,
    forbidden: &DMatrix<bool>,
    pinned: &[bool],
    human_of: &mut [Option<usize>],
    spread: &mut [bool],
) {
    let body = |j: usize| h.group[j] == Some(Group::Body);
    let neck = h
        .chains
        .chains
        .iter()
        .find(|c| c.attach.is_none())
        .and_then(|c| c.bones.last().copied());
    for chain in a.chains.chains.iter().filter(|c| c.attach.is_none()) {
        let bones = &chain.bones;
        let driven: Vec<usize> = (0..bones.len())
            .filter(|&k| human_of[bones[k]].is_some_and(body))
            .collect();
        let free = |i: usize, human_of: &[Option<usize>], j: usize| {
            human_of[i].is_none() && !pinned[i] && !forbidden[(i, j)]
        };
        for (w, pair) in driven.windows(2).enumerate() {
            let (k1, k2) = (pair[0], pair[1]);
            if k2 == k1 + 1 {
                continue;
            }
            let shared = if w == 0 { bones[k2] } else { bones[k1] };
            let j = human_of[shared].expect("driven");
            let run = &bones[k1 + 1..k2];
            if run.iter().all(|&i| free(i, human_of, j)) {
                for &i in run {
                    human_of[i] = Some(j);
                    spread[i] = true;
                }
            }
        }
        if let Some(&last) = driven.last() {
            let i = bones[last];
            let j = human_of[i].expect("driven");
            let named_neck = a.said[i].part == Some(super::names::Part::Neck);
            if Some(j) == neck && named_neck {
                for &k in &bones[last + 1..] {
                    if !free(k, human_of, j) {
                        break;
                    }
                    human_of[k] = Some(j);
                    spread[k] = true;
                }
            }
        }
    }
}

fn spread_runs(
    a: &BoneSet,
    settings: &MappingSettings,
    choices: &Choices,
    forbidden: &DMatrix<bool>,
    pinned: &[bool],
    human_of: &mut [Option<usize>],
    spread: &mut [bool],
) {
    for (c, chain) in a.chains.chains.iter().enumerate() {
        let on = choices
            .spread_chains
            .iter()
            .rev()
            .find(|&&(bone, _)| a.chains.chain_of[bone] == c)
            .map_or(settings.spread, |&(_, on)| on);
        if !on {
            continue;
        }
        let bones = &chain.bones;
        let free = |i: usize, human_of: &[Option<usize>]| human_of[i].is_none() && !pinned[i];
        // Runs after a mapped bone take that bone's human bone.
        for k in 1..bones.len() {
            let (prev, cur) = (bones[k - 1], bones[k]);
            if let Some(j) = human_of[prev]
                && free(cur, human_of)
                && !forbidden[(cur, j)]
            {
                human_of[cur] = Some(j);
                spread[cur] = true;
            }
        }
        // A run at the start of the chain takes the first mapped bone's.
        if let Some(first) = bones.iter().position(|&i| human_of[i].is_some()) {
            let j = human_of[bones[first]].expect("found");
            for &i in bones[..first].iter().rev() {
                if !free(i, human_of) || forbidden[(i, j)] {
                    break;
                }
                human_of[i] = Some(j);
                spread[i] = true;
            }
        }
    }
}

fn reason(
    i: usize,
    scores: &DMatrix<f64>,
    forbidden: &DMatrix<bool>,
    pinned: bool,
    limb_taken: Option<(Group, usize)>,
    holder: &[Option<usize>],
) -> Reason {
    if pinned {
        return Reason::Pinned;
    }
    let m = scores.ncols();
    if (0..m).all(|j| forbidden[(i, j)]) {
        return Reason::Incompatible;
    }
    if let Some((group, owner)) = limb_taken {
        return Reason::LimbTaken { group, owner };
    }
    let best = (0..m)
        .filter(|&j| !forbidden[(i, j)])
        .max_by(|&p, &q| scores[(i, p)].total_cmp(&scores[(i, q)]))
        .expect("some pair is allowed");
    if scores[(i, best)] <= 0.0 {
        return Reason::NoPositiveScore;
    }
    Reason::Outscored {
        best,
        holder: holder[best],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hungarian_maximises_squared_scores() {
        // Sum of scores prefers (0,0)+(1,1) = 2.0 + 0.1 vs (0,1)+(1,0) = 1.05 + 1.05; squares
        // prefer the first (4.01 vs 2.205).
        let s = DMatrix::from_row_slice(2, 2, &[2.0, 1.05, 1.05, 0.1]);
        assert_eq!(
            hungarian(|i, j| s[(i, j)], &[0, 1], &[0, 1]),
            vec![(0, 0), (1, 1)]
        );
        let s = DMatrix::from_row_slice(2, 2, &[1.0, 0.9, 0.9, 0.1]);
        // squares: 1 + 0.01 = 1.01 vs 0.81 + 0.81 = 1.62
        assert_eq!(
            hungarian(|i, j| s[(i, j)], &[0, 1], &[0, 1]),
            vec![(0, 1), (1, 0)]
        );
    }

    #[test]
    fn hungarian_is_rectangular_both_ways_and_drops_non_positive_pairs() {
        let wide = DMatrix::from_row_slice(2, 3, &[0.1, 0.9, 0.2, 0.8, 0.7, 0.0]);
        assert_eq!(
            hungarian(|i, j| wide[(i, j)], &[0, 1], &[0, 1, 2]),
            vec![(0, 1), (1, 0)]
        );
        let tall = wide.transpose();
        assert_eq!(
            hungarian(|i, j| tall[(i, j)], &[0, 1, 2], &[0, 1]),
            vec![(0, 1), (1, 0)]
        );
        let s = DMatrix::from_row_slice(2, 2, &[1.0, f64::NEG_INFINITY, -0.5, -1.0]);
        assert_eq!(hungarian(|i, j| s[(i, j)], &[0, 1], &[0, 1]), vec![(0, 0)]);
        assert!(hungarian(|i, j| s[(i, j)], &[1], &[0, 1]).is_empty());
        assert!(hungarian(|i, j| s[(i, j)], &[], &[0, 1]).is_empty());
    }

    /// Pruning keeps the optimum: on random tall matrices, the matching's total weight is the
    /// same with and without it.
    #[test]
    fn pruned_rows_give_the_same_optimum() {
        let mut seed = 12345u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..20 {
            let (n, m) = (3 * PRUNE_ROWS_PER_COL * 4 + 7, 4);
            let s = DMatrix::from_fn(n, m, |_, _| if rnd() < 0.3 { 0.0 } else { rnd() });
            let rows: Vec<usize> = (0..n).collect();
            let cols: Vec<usize> = (0..m).collect();
            let total = |pairs: &[(usize, usize)]| {
                pairs.iter().map(|&(i, j)| s[(i, j)].powi(2)).sum::<f64>()
            };
            let pruned = hungarian(|i, j| s[(i, j)], &rows, &cols);
            // Kuhn–Munkres on every row, unpruned, for the optimum.
            let w = DMatrix::from_fn(n, m, |i, j| s[(i, j)].powi(2));
            let max = w.max();
            let km = Matrix::from_fn(m, n, |(c, r)| (w[(r, c)] * 1e12 / max).round() as i64);
            let (_, assignment) = kuhn_munkres(&km);
            let best: f64 = assignment.iter().enumerate().map(|(c, &r)| w[(r, c)]).sum();
            assert!(
                (total(&pruned) - best).abs() < 1e-9,
                "{} vs {best}",
                total(&pruned)
            );
        }
    }

    #[test]
    fn mirror_names() {
        let h = crate::mapping::tests::human_set(crate::skeleton::Profile::KinectV1);
        assert_eq!(mirror(&h, h.index("hand.L")), Some(h.index("hand.R")));
        assert_eq!(mirror(&h, h.index("spine")), None);
    }
}
