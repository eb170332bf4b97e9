//! Kinematic chains: a skeleton split into runs of bones, and where each run hangs off the
//! trunk. Steps 4 (chain position) and 6 (limb exclusivity, spread) work on chains.
//!
//! A chain starts at a root, or at a bone that does not continue its parent's chain, and
//! continues from a bone into its *continuation* ([`tree::continuation`]): the only child on
//! the same side, or the same-side child with at least twice the bones of any other. Where no
//! child qualifies (a hand with five fingers), the chain ends and every child starts a chain
//! of its own. So a dog's
//! trunk runs spine → spine.001 → spine.002 → head while legs and tail branch off, a human
//! arm runs clavicle → upper arm → forearm → hand, and fingers are chains of their own.
//!
//! A chain's *length* is its reach, from its first head to its last tail, relative to the
//! skeleton's farthest-reaching chain: a human arm reaches about 4/5 as far as a leg, a
//! face's brow a few hundredths, however many bones wind around the face to make it.
//!
//! The *trunk* of a tree is its root chain. It runs on through the limbs and toward the head:
//! where a trunk bone has several children that could continue it, the only one carrying
//! limbs (sided bones) does (a dolphin's spine, not its head, off the root); where none or
//! several carry limbs, the one whose bones reach farthest toward the head does, whatever
//! their count (a rat's body carries its tail, its neck and its hips, each without legs, and
//! its seven-bone tail does not pass for the spine). Which way the head is comes with the
//! armature ([`head_direction`]); the human skeleton's trunk needs no such rule.
//!
//! A chain's A chain's *trunk position* is where the limb it
//! belongs to joins the trunk, from 0 at the trunk's root end to 1 at its far end, measured
//! in bones and refined by where along the attaching bone the limb starts. Human arms join
//! at about 2/3 (the top of the spine), legs at 0 (the hips). Trunks differ (a bird's runs on
//! through a long neck, a shark's through its jaw), so the scorer compares *limb positions*:
//! trunk positions rescaled over the skeleton's paired limbs, 0 for the pair nearest the root
//! end, 1 for the farthest. Human legs are at 0 and arms at 1; so are a bird's legs and wings,
//! a dog's back and front legs.

use nalgebra::{Point3, Vector3};

use super::graph::Graph;
use crate::side::Side;
use crate::tree;

/// A sided chain on the trunk at least this long (relative to the longest chain) is a limb
/// for [`Chain::limb_pos`]: arms and legs, not ears or brows.
const LIMB_LENGTH: f64 = 0.25;

#[derive(Debug, Clone)]
pub struct Chain {
    /// Bones from the chain's root end to its tip.
    pub bones: Vec<usize>,
    /// The bone this chain hangs from; `None` for a trunk.
    pub attach: Option<usize>,
    /// 0 for a trunk, 1 for a limb on the trunk, 2 for a finger on a limb, ...
    pub depth: usize,
    /// Where the chain's limb joins the trunk (0..=1); `None` for a trunk.
    pub trunk_pos: Option<f64>,
    /// The same, relative to the skeleton's other limbs: 0 where the limbs nearest the root
    /// end join, 1 where the farthest join (see the module doc); `None` for a trunk.
    pub limb_pos: Option<f64>,
    /// The chain's reach: from its first bone's head to its last bone's tail, as a fraction
    /// of the skeleton's farthest-reaching chain.
    pub length: f64,
}

#[derive(Debug, Clone)]
pub struct Chains {
    pub chain_of: Vec<usize>,
    pub chains: Vec<Chain>,
    /// The skeleton has paired limbs at more than one place along its trunk, so limb
    /// positions are rescaled; otherwise they equal trunk positions.
    pub limbs_spread: bool,
}

impl Chains {
    pub fn decompose(
        graph: &Graph,
        side: &[Option<Side>],
        head: &[Point3<f64>],
        tail: &[Point3<f64>],
        toward_head: Option<Vector3<f64>>,
    ) -> Chains {
        let n = graph.len();
        let subtree = tree::subtree_sizes(&graph.parent, &graph.children);
        let reach = toward_head.map(|h| reach_toward(graph, side, head, tail, h));
        let continuation = |i: usize, trunk: bool| {
            let by_head = match (&reach, trunk) {
                (Some(r), true) => trunk_continuation(i, &graph.children[i], side, r, head[i]),
                _ => None,
            };
            by_head.or_else(|| tree::continuation(i, &graph.children[i], side, &subtree))
        };
        let mut chain_of = vec![usize::MAX; n];
        let mut chains: Vec<Chain> = Vec::new();
        // Chain starts, in order: roots first, then branches as found.
        let mut starts: std::collections::VecDeque<(usize, Option<usize>)> = (0..n)
            .filter(|&i| graph.parent[i].is_none())
            .map(|i| (i, None))
            .collect();
        while let Some((start, attach)) = starts.pop_front() {
            let id = chains.len();
            let mut bones = Vec::new();
            let mut cur = Some(start);
            while let Some(i) = cur {
                bones.push(i);
                chain_of[i] = id;
                let next = continuation(i, attach.is_none());
                for &c in &graph.children[i] {
                    if Some(c) != next {
                        starts.push_back((c, Some(i)));
                    }
                }
                cur = next;
            }
            let length = (tail[*bones.last().expect("a chain has bones")] - head[bones[0]]).norm();
            chains.push(Chain {
                bones,
                attach,
                depth: 0,
                trunk_pos: None,
                limb_pos: None,
                length,
            });
        }
        let longest = chains.iter().map(|c| c.length).fold(0.0, f64::max);
        for c in &mut chains {
            c.length = if longest > 0.0 {
                c.length / longest
            } else {
                1.0
            };
        }
        // Each bone's place along its chain.
        let mut place = vec![0usize; n];
        for c in &chains {
            for (k, &b) in c.bones.iter().enumerate() {
                place[b] = k;
            }
        }
        // Depth and trunk position, parents' chains first (they were created first).
        for id in 0..chains.len() {
            let Some(a) = chains[id].attach else { continue };
            let parent_chain = chain_of[a];
            let (depth, trunk_pos) = if chains[parent_chain].attach.is_none() {
                let trunk = &chains[parent_chain].bones;
                let k = place[a] as f64;
                // Along the trunk: toward the next trunk bone, which the bone's own tail
                // need not point at (a rat's body points down its tail).
                let end = trunk
                    .get(place[a] + 1)
                    .map(|&b| head[b])
                    .filter(|&e| (e - head[a]).norm() > 1e-9)
                    .unwrap_or(tail[a]);
                let t = along(head[a], end, head[chains[id].bones[0]]);
                (1, Some((k + t) / trunk.len() as f64))
            } else {
                (
                    chains[parent_chain].depth + 1,
                    chains[parent_chain].trunk_pos,
                )
            };
            chains[id].depth = depth;
            chains[id].trunk_pos = trunk_pos;
        }
        // A pair of limbs joins the trunk at one place: a left and a right chain hanging from
        // the same bone take the mean of their two positions, so that a joint bone pointing
        // sideways (a head between two wings) does not put one wing before the other.
        for id in 0..chains.len() {
            let (Some(a), Some(s)) = (chains[id].attach, side[chains[id].bones[0]]) else {
                continue;
            };
            // Its twin: of the other side's chains on the same bone, the one starting nearest
            // its mirror image (a quadruped's front legs both hang where the hind legs do).
            let start = head[chains[id].bones[0]];
            let mirror = Point3::new(2.0 * head[a].x - start.x, start.y, start.z);
            let twin = (0..chains.len())
                .filter(|&k| {
                    chains[k].attach == Some(a)
                        && side[chains[k].bones[0]].is_some_and(|t| t != s)
                        && chains[k].depth == chains[id].depth
                })
                .min_by(|&p, &q| {
                    let d = |k: usize| (head[chains[k].bones[0]] - mirror).norm();
                    d(p).total_cmp(&d(q))
                });
            if let (Some(k), Some(p), Some(q)) = (
                twin,
                chains[id].trunk_pos,
                twin.and_then(|k| chains[k].trunk_pos),
            ) {
                let mean = 0.5 * (p + q);
                chains[id].trunk_pos = Some(mean);
                chains[k].trunk_pos = Some(mean);
            }
        }
        // Limb positions: trunk positions rescaled so that the paired limbs (sided chains on
        // the trunk, at least a quarter of the longest chain) nearest the root end sit at 0
        // and the farthest at 1. With limbs at one place only, the trunk position stands.
        let limbs = chains
            .iter()
            .filter(|c| c.depth == 1 && side[c.bones[0]].is_some() && c.length >= LIMB_LENGTH);
        let (lo, hi) = limbs
            .filter_map(|c| c.trunk_pos)
            .fold((f64::MAX, f64::MIN), |(lo, hi), t| (lo.min(t), hi.max(t)));
        let limbs_spread = hi - lo > 1e-6;
        for c in &mut chains {
            c.limb_pos = c.trunk_pos.map(|t| {
                if limbs_spread {
                    ((t - lo) / (hi - lo)).clamp(0.0, 1.0)
                } else {
                    t
                }
            });
        }
        Chains {
            chain_of,
            chains,
            limbs_spread,
        }
    }

    /// The chain holding bone `i`.
    pub fn chain(&self, i: usize) -> &Chain {
        &self.chains[self.chain_of[i]]
    }

    /// Position of each bone counted from its chain's root end over movable bones only
    /// (rigid bones take no position).
    pub fn root_positions(&self, movable: &[bool]) -> Vec<Option<u8>> {
        let mut pos = vec![None; movable.len()];
        for c in &self.chains {
            let mut k = 0u8;
            for &b in &c.bones {
                if movable[b] {
                    pos[b] = Some(k);
                    k = k.saturating_add(1);
                }
            }
        }
        pos
    }

    /// Position of each bone counted back from its chain's tip, over movable bones only.
    pub fn tip_positions(&self, movable: &[bool]) -> Vec<Option<u8>> {
        let mut pos = vec![None; movable.len()];
        for c in &self.chains {
            let mut k = 0u8;
            for &b in c.bones.iter().rev() {
                if movable[b] {
                    pos[b] = Some(k);
                    k = k.saturating_add(1);
                }
            }
        }
        pos
    }
}

/// Which way an armature's head is, as a unit vector in armature space: from the middle of its
/// bones toward the bone named `head` (a word of its name, see [`super::helpers::words`]), or
/// else the convention's forward and up together (+Z and +Y: glTF's, and Blender's turned
/// upright), which points at a biped's head and a quadruped's, and away from their tails.
pub fn head_direction(names: &[String], head: &[Point3<f64>], skip: &[bool]) -> Vector3<f64> {
    let convention = Vector3::new(0.0, 1.0, 1.0).normalize();
    let kept: Vec<usize> = (0..names.len()).filter(|&i| !skip[i]).collect();
    if kept.is_empty() {
        return convention;
    }
    let middle = kept.iter().map(|&i| head[i].coords).sum::<Vector3<f64>>() / kept.len() as f64;
    kept.iter()
        .find(|&&i| super::helpers::words(&names[i]).iter().any(|w| w == "head"))
        .and_then(|&i| (head[i].coords - middle).try_normalize(1e-9))
        .unwrap_or(convention)
}

/// What the trunk rule needs of each bone's subtree: how far it reaches along the head
/// direction (over heads and tails), and whether it holds a sided bone.
struct Reach {
    toward: Vector3<f64>,
    far: Vec<f64>,
    sided: Vec<bool>,
}

fn reach_toward(
    graph: &Graph,
    side: &[Option<Side>],
    head: &[Point3<f64>],
    tail: &[Point3<f64>],
    toward: Vector3<f64>,
) -> Reach {
    let mut far: Vec<f64> = (0..graph.len())
        .map(|i| head[i].coords.dot(&toward).max(tail[i].coords.dot(&toward)))
        .collect();
    let mut sided: Vec<bool> = side.iter().map(Option::is_some).collect();
    for i in tree::post_order(&graph.parent, &graph.children) {
        if let Some(p) = graph.parent[i] {
            far[p] = far[p].max(far[i]);
            sided[p] |= sided[i];
        }
    }
    Reach { toward, far, sided }
}

/// The child continuing trunk bone `i`, when it has several on its own side: the only one
/// carrying limbs, else (of those carrying limbs, or of all when none does) the one reaching
/// farthest toward the head beyond `i`'s head. `None` leaves the choice to
/// [`tree::continuation`] (one child or none, or none reaching toward the head).
fn trunk_continuation(
    i: usize,
    children: &[usize],
    side: &[Option<Side>],
    reach: &Reach,
    from: Point3<f64>,
) -> Option<usize> {
    let same: Vec<usize> = children
        .iter()
        .copied()
        .filter(|&c| side[c] == side[i])
        .collect();
    if same.len() < 2 {
        return None;
    }
    let limbed: Vec<usize> = same.iter().copied().filter(|&c| reach.sided[c]).collect();
    let candidates = match limbed.len() {
        1 => return Some(limbed[0]),
        0 => &same,
        _ => &limbed,
    };
    let best = candidates
        .iter()
        .copied()
        .max_by(|&a, &b| reach.far[a].total_cmp(&reach.far[b]))?;
    (reach.far[best] > from.coords.dot(&reach.toward)).then_some(best)
}

/// Where `p` projects onto the segment head → tail, clamped to 0..=1.
fn along(head: Point3<f64>, tail: Point3<f64>, p: Point3<f64>) -> f64 {
    let d = tail - head;
    let len2 = d.norm_squared();
    if len2 <= 0.0 {
        return 0.0;
    }
    ((p - head).dot(&d) / len2).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::Profile;

    fn human(profile: Profile) -> (Chains, &'static crate::skeleton::HumanSkeleton) {
        let s = profile.skeleton();
        let g = Graph::from_parents(s.bones.iter().map(|b| b.parent).collect());
        let side: Vec<_> = s.bones.iter().map(|b| b.group.side()).collect();
        let head: Vec<_> = (0..s.bones.len()).map(|i| s.head(i)).collect();
        let tail: Vec<_> = (0..s.bones.len()).map(|i| s.tail(i)).collect();
        (Chains::decompose(&g, &side, &head, &tail, None), s)
    }

    fn names(c: &Chain, s: &crate::skeleton::HumanSkeleton) -> Vec<&'static str> {
        c.bones.iter().map(|&b| s.bones[b].name).collect()
    }

    #[test]
    fn a_pair_of_wings_joins_the_trunk_at_one_place() {
        // A body bone pointing sideways (+x) with a wing on each side starting at its two
        // ends: projected onto the bone, the wings would join at 0 and 1.
        let parents = vec![None, Some(0), Some(1), Some(0), Some(3)];
        let g = Graph::from_parents(parents);
        let side = vec![
            None,
            Some(Side::Left),
            Some(Side::Left),
            Some(Side::Right),
            Some(Side::Right),
        ];
        let p = |x: f64, y: f64| Point3::new(x, y, 0.0);
        let head = vec![
            p(-0.2, 1.0),
            p(0.2, 1.0),
            p(0.6, 1.0),
            p(-0.2, 1.0),
            p(-0.6, 1.0),
        ];
        let tail = vec![
            p(0.2, 1.0),
            p(0.6, 1.0),
            p(1.0, 1.0),
            p(-0.6, 1.0),
            p(-1.0, 1.0),
        ];
        let c = Chains::decompose(&g, &side, &head, &tail, None);
        let (l, r) = (c.chain(1), c.chain(3));
        assert_eq!(l.trunk_pos, r.trunk_pos);
        assert!(
            !c.limbs_spread,
            "one pair of limbs is not spread along the trunk"
        );
    }

    #[test]
    fn human_chains_are_the_groups() {
        let (chains, s) = human(Profile::KinectV1);
        let all: Vec<Vec<&str>> = chains.chains.iter().map(|c| names(c, s)).collect();
        assert_eq!(all[0], ["spine", "spine.001", "neck"]);
        assert!(all.contains(&vec!["shoulder.L", "upper_arm.L", "forearm.L", "hand.L"]));
        assert!(all.contains(&vec!["pelvis.R", "thigh.R", "shin.R", "foot.R"]));
        assert_eq!(all.len(), 5);
        for c in &chains.chains {
            let groups: std::collections::BTreeSet<_> =
                c.bones.iter().map(|&b| s.bones[b].group).collect();
            assert_eq!(groups.len(), 1, "{:?}", names(c, s));
        }
    }

    #[test]
    fn arms_join_high_legs_low() {
        for profile in Profile::ALL {
            let (chains, s) = human(profile);
            for c in &chains.chains[1..] {
                let first = &s.bones[c.bones[0]];
                let pos = c.trunk_pos.unwrap();
                if first.name.starts_with("shoulder") {
                    assert!(pos > 0.45, "{profile}: {} at {pos}", first.name);
                } else if first.name.starts_with("pelvis") {
                    assert!(pos < 0.01, "{profile}: {} at {pos}", first.name);
                }
            }
        }
        let (chains, _) = human(Profile::KinectV1);
        let arm = chains
            .chains
            .iter()
            .find(|c| c.depth == 1 && c.trunk_pos.unwrap() > 0.5)
            .unwrap();
        assert!((arm.trunk_pos.unwrap() - 2.0 / 3.0).abs() < 1e-9);
    }

    #[test]
    fn kinect_v2_thumb_is_a_finger_chain_on_the_arm() {
        let (chains, s) = human(Profile::KinectV2);
        let thumb = chains.chain(s.bone_index("thumb.L").unwrap());
        assert_eq!(thumb.depth, 2);
        assert_eq!(
            chains.chain(s.bone_index("fingers.L").unwrap()).bones.len(),
            5
        );
    }

    #[test]
    fn equal_fingers_end_the_chain_at_the_hand() {
        // arm(0) → hand(1) → three one-bone fingers
        let g = Graph::from_parents(vec![None, Some(0), Some(1), Some(1), Some(1)]);
        let p = Point3::origin();
        let c = Chains::decompose(
            &g,
            &[None; 5],
            &[p; 5],
            &[Point3::new(0.0, 1.0, 0.0); 5],
            None,
        );
        assert_eq!(c.chains[0].bones, vec![0, 1]);
        assert_eq!(c.chains.len(), 4);
        assert!(
            c.chains[1..]
                .iter()
                .all(|ch| ch.attach == Some(1) && ch.depth == 1)
        );
    }

    #[test]
    fn positions_skip_rigid_bones() {
        let (chains, s) = human(Profile::KinectV1);
        let movable: Vec<bool> = s.bones.iter().map(|b| b.dof > 0).collect();
        let root = chains.root_positions(&movable);
        let tip = chains.tip_positions(&movable);
        let i = |n: &str| s.bone_index(n).unwrap();
        assert_eq!(root[i("pelvis.L")], None);
        assert_eq!(root[i("thigh.L")], Some(0));
        assert_eq!(root[i("foot.L")], Some(2));
        assert_eq!(tip[i("hand.R")], Some(0));
        assert_eq!(tip[i("shoulder.R")], Some(3));
        // The profile's own table agrees with the computed positions where it has them.
        for (b, bone) in s.bones.iter().enumerate() {
            if let Some(t) = bone.tip_pos {
                assert_eq!(tip[b], Some(t), "{}", bone.name);
            }
        }
    }
}
