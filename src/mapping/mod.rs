//! The scorer (paper §3): which human bone drives which armature bone.
//!
//! Every step is its own module and produces an n × m matrix (n armature bones as rows, m
//! human bones as columns) that `rigmap map --json` and `--explain` show:
//!
//! 1. [`graph`]: both skeletons as directed graphs;
//! 2. [`similarity`]: Zager's coupled node-edge similarity (`mapping.iterations` steps), scaled
//!    so its largest entry is `similarity_weight`;
//! 3. [`constraints`]: the degree-of-freedom penalty, and forbidden pairs;
//! 4. [`chain_position`]: the chain-position bonus and the attachment term; and, beyond the
//!    paper, how a limb hangs ([`chain_position::hang`]) and what a bone's name says it is
//!    ([`names`]), as bonuses;
//! 5. [`symmetry`]: multipliers 0 / 1 / 2 by side;
//! 6. [`preferences`]: what the performer should rather use;
//! 7. [`assign`]: the Hungarian method on the final matrix, maximising the sum of squared
//!    scores, then limb exclusivity and the second pass for bones still free, then spread.
//!
//! `final = (similarity + constraints + chain + hang + names) × symmetry + preferences`, and forbidden pairs
//! (by motion, or by the user's `[mapping.forbid]`) are −∞. The scorer keeps no state: [`map`]
//! is a pure function of the armature, the profile, the settings and the user's choices.

pub mod assign;
pub mod chain_position;
pub mod chains;
pub mod constraints;
pub mod explain;
pub mod graph;
pub mod helpers;
pub mod json;
pub mod names;
pub mod preferences;
pub mod similarity;
pub mod svg;
pub mod symmetry;

use nalgebra::{DMatrix, Point3};

use crate::armature::{Armature, MotionKind};
use crate::side::Side;
use crate::skeleton::{Group, HumanSkeleton, Profile};
use chains::Chains;
use graph::Graph;

/// The scorer's weights, validated (`[mapping]` in the TOML). The defaults reproduce the
/// paper's lamp, fish and dog with one set of weights.
#[derive(Debug, Clone, PartialEq)]
pub struct MappingSettings {
    /// Steps of the similarity iteration (the paper's 11).
    pub iterations: u32,
    /// The largest similarity entry after scaling.
    pub similarity_weight: f64,
    /// Penalty for a pair whose rotational degrees of freedom differ by three.
    pub dof_penalty: f64,
    /// Bonus for the same position counted from the chains' root ends.
    pub chain_root_bonus: f64,
    /// Bonus for the same position counted back from the end effector (arms).
    pub chain_tip_bonus: f64,
    /// Weight of the attachment term (where a limb joins the trunk).
    pub attach_weight: f64,
    /// Weight of the chain-length term (chains of like physical length).
    pub chain_length_weight: f64,
    /// Weight of the hang term ([`chain_position::hang`]): a limb hanging down like a leg.
    pub hang_weight: f64,
    /// Weight of the name term ([`names`]): a bone named for the human bone's part.
    pub name_weight: f64,
    /// Weight of the human bones' preferences.
    pub preference_weight: f64,
    /// Multiplier for a sided bone against its own side.
    pub symmetry_same: f64,
    /// Multiplier for a sided bone against the other side.
    pub symmetry_opposite: f64,
    /// Leave unmapped the rest of a human limb that an armature chain already uses, so that
    /// one human limb drives one armature chain (the paper's dog: head and tail stay free).
    pub exclusive_limbs: bool,
    /// Let runs of unmapped bones share a neighbouring mapped bone's human bone (per chain
    /// overrides in [`Choices::spread_chains`]).
    pub spread: bool,
    /// Let the trunk's unmapped bones between two mapped ones, and a head past a bone named
    /// neck, share a neighbour's human bone (see [`assign`]), whatever `spread` says.
    pub spread_trunk: bool,
}

impl Default for MappingSettings {
    fn default() -> MappingSettings {
        MappingSettings {
            iterations: 11,
            similarity_weight: 0.5,
            dof_penalty: 0.2,
            chain_root_bonus: 0.4,
            chain_tip_bonus: 0.5,
            attach_weight: 1.5,
            chain_length_weight: 1.0,
            hang_weight: 1.0,
            name_weight: 0.5,
            preference_weight: 2.0,
            symmetry_same: 2.0,
            symmetry_opposite: 0.0,
            exclusive_limbs: true,
            spread: false,
            spread_trunk: true,
        }
    }
}

/// A user's pinned mapping for one armature bone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pin {
    /// Driven by this human bone, whatever the scores say.
    To(usize),
    /// Left unmapped.
    Unmapped,
}

/// The user's choices from the TOML, resolved to bone indices.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Choices {
    /// `[mapping.pin]`: armature bone → pin.
    pub pins: Vec<(usize, Pin)>,
    /// `[mapping.forbid]`: (armature bone, human bone) pairs that may not be chosen.
    pub forbid: Vec<(usize, usize)>,
    /// `[mapping.spread_chain]`: the chain holding this armature bone spreads (or not).
    pub spread_chains: Vec<(usize, bool)>,
    /// `[mapping.preference]`: human bone → preference, replacing the profile's.
    pub preference: Vec<(usize, f64)>,
    /// `[mapping] include`: helper bones (see [`helpers`]) mapped like any other.
    pub include: Vec<usize>,
}

/// A bone lying with all it carries this far to one side of the root (a fraction of the
/// armature's width) is on that side.
const SIDE_OFFSET: f64 = 0.05;

/// Each bone's side, from its name (see [`crate::side`]) and from where it lies, and whether
/// where it lies overruled its name.
///
/// Armature space has the character's left at +X (glTF's convention, and Blender's turned
/// upright), so a bone whose tail and every descendant lie beyond [`SIDE_OFFSET`] of the
/// width to one side of the root's head, and which has a mirror twin on the other side, lies
/// on that side: an unnamed arm and its collarbone go to one side, a spine carrying both arms
/// to none, a tail curling to one side to none. Names are evidence, geometry decides: a bone
/// named `.L` that lies on the right with its twin on the left is a right bone (a copied leg
/// whose name was never fixed). An armature whose named bones mostly lie on the other side
/// than the convention says (a rig facing −Z) has its convention turned round instead.
pub fn sides(arm: &Armature) -> (Vec<Option<Side>>, Vec<bool>) {
    let n = arm.bones.len();
    let named: Vec<Option<Side>> = arm.bones.iter().map(|b| b.side).collect();
    let untouched = |named: Vec<Option<Side>>| (named, vec![false; n]);
    if n == 0 {
        return untouched(named);
    }
    let xs = arm.bones.iter().flat_map(|b| [b.head.x, b.tail.x]);
    let (lo, hi) = xs.fold((f64::MAX, f64::MIN), |(lo, hi), x| (lo.min(x), hi.max(x)));
    let width = hi - lo;
    if !(width > 0.0 && width.is_finite()) {
        return untouched(named);
    }
    let mid = arm
        .bones
        .iter()
        .find(|b| b.parent.is_none())
        .map_or(0.0, |b| b.head.x);
    // The x range of each bone's tail and everything below it; parents come first, so a
    // reverse pass sees every child before its parent.
    let mut range: Vec<(f64, f64)> = arm.bones.iter().map(|b| (b.tail.x, b.tail.x)).collect();
    for i in (0..n).rev() {
        let (lo, hi) = range[i];
        let h = arm.bones[i].head.x;
        let (lo, hi) = (lo.min(h), hi.max(h));
        if let Some(p) = arm.bones[i].parent {
            range[p].0 = range[p].0.min(lo);
            range[p].1 = range[p].1.max(hi);
        }
    }
    let margin = SIDE_OFFSET * width;
    let mut lateral: Vec<Option<Side>> = (0..n)
        .map(|i| {
            let (lo, hi) = range[i];
            if lo - mid > margin {
                Some(Side::Left)
            } else if mid - hi > margin {
                Some(Side::Right)
            } else {
                None
            }
        })
        .collect();
    let (agree, disagree) = (0..n).filter_map(|i| Some(named[i]? == lateral[i]?)).fold(
        (0usize, 0usize),
        |(a, d), same| {
            if same { (a + 1, d) } else { (a, d + 1) }
        },
    );
    if disagree > agree {
        for l in lateral.iter_mut() {
            *l = l.map(Side::mirror);
        }
    }
    // Only bones with a mirror twin take a side from where they lie: an arm has one across
    // the body, a tail that curls to one side has none. Twins are looked up in a grid of
    // cells as wide as the distance they may be apart, so the search is linear.
    let open: Vec<usize> = (0..n)
        .filter(|&i| lateral[i].is_some() && named[i] != lateral[i])
        .collect();
    if open.is_empty() {
        return untouched(named);
    }
    let reach = 2.0 * margin;
    let cell = |p: &Point3<f64>| {
        let c = |v: f64| (v / reach).floor() as i64;
        (c(p.x), c(p.y), c(p.z))
    };
    let mut grid: std::collections::HashMap<(i64, i64, i64), Vec<usize>> =
        std::collections::HashMap::new();
    for i in (0..n).filter(|&i| lateral[i].is_some()) {
        grid.entry(cell(&arm.bones[i].tail)).or_default().push(i);
    }
    let flip = |p: &Point3<f64>| Point3::new(2.0 * mid - p.x, p.y, p.z);
    let mirrored = |i: usize, j: usize| {
        let (a, b) = (&arm.bones[i], &arm.bones[j]);
        (flip(&a.tail) - b.tail).norm() < reach && (flip(&a.head) - b.head).norm() < reach
    };
    let mut side = named.clone();
    let mut overruled = vec![false; n];
    for &i in &open {
        let (x, y, z) = cell(&flip(&arm.bones[i].tail));
        let twin = (-1..=1).any(|dx| {
            (-1..=1).any(|dy| {
                (-1..=1).any(|dz| {
                    grid.get(&(x + dx, y + dy, z + dz)).is_some_and(|js| {
                        js.iter()
                            .any(|&j| lateral[j] != lateral[i] && mirrored(i, j))
                    })
                })
            })
        });
        if twin {
            side[i] = lateral[i];
            overruled[i] = named[i].is_some();
        }
    }
    (side, overruled)
}

/// A limb's first bone shorter than this fraction of the next is a girdle.
const GIRDLE_RATIO: f64 = 0.5;

/// What the scorer needs of either skeleton, in one shape.
#[derive(Debug, Clone)]
pub struct BoneSet {
    pub names: Vec<String>,
    pub graph: Graph,
    pub side: Vec<Option<Side>>,
    /// Armature only: the bone's name says one side and where it lies the other, which won.
    pub side_overruled: Vec<bool>,
    pub head: Vec<Point3<f64>>,
    pub tail: Vec<Point3<f64>>,
    pub dof: Vec<u8>,
    pub kind: Vec<MotionKind>,
    pub chains: Chains,
    pub root_pos: Vec<Option<u8>>,
    pub tip_pos: Vec<Option<u8>>,
    /// Human only: the bone's group and preference.
    pub group: Vec<Option<Group>>,
    pub preference: Vec<f64>,
    /// Armature only: what its name says it is ([`names`]).
    pub said: Vec<names::Said>,
    /// Human only: the part of the body the bone is.
    pub part: Vec<Option<names::Part>>,
    /// Armature only: why a bone is a helper ([`helpers`]), set aside from the mapping.
    pub helper: Vec<Option<&'static str>>,
}

impl BoneSet {
    /// The armature's bones; `include` lists helper bones the user maps anyway (they count
    /// in chain positions like any other, where the rest of the helpers take no place).
    pub fn from_armature(arm: &Armature, include: &[usize]) -> BoneSet {
        let graph = Graph::from_parents(arm.bones.iter().map(|b| b.parent).collect());
        let (side, side_overruled) = sides(arm);
        let head: Vec<_> = arm.bones.iter().map(|b| b.head).collect();
        let tail: Vec<_> = arm.bones.iter().map(|b| b.tail).collect();
        let names: Vec<String> = arm.bones.iter().map(|b| b.name.clone()).collect();
        let helper = helpers::helpers(arm);
        let mut set_aside: Vec<bool> = helper.iter().map(Option::is_some).collect();
        for &i in include {
            if let Some(s) = set_aside.get_mut(i) {
                *s = false;
            }
        }
        let toward_head = chains::head_direction(&names, &head, &set_aside);
        let chains = Chains::decompose(&graph, &side, &head, &tail, Some(toward_head));
        let kind: Vec<_> = arm.bones.iter().map(|b| b.motion.kind()).collect();
        // Positions along chains count the bones that move, helpers set aside (a root bone
        // at the origin would push a trunk's count down a step).
        let movable: Vec<bool> = (0..arm.bones.len())
            .map(|i| kind[i] == MotionKind::Rotates && !set_aside[i])
            .collect();
        // Counting from the root skips girdles, as the human's count does: the first bone of
        // a limb, if it is under half as long as the next (a clavicle, a pelvis half).
        let mut counted = movable.clone();
        for c in chains.chains.iter().filter(|c| c.depth > 0) {
            if let [first, second, ..] = c.bones[..] {
                let len = |b: usize| (tail[b] - head[b]).norm();
                if len(first) < GIRDLE_RATIO * len(second) {
                    counted[first] = false;
                }
            }
        }
        BoneSet {
            names,
            side,
            side_overruled,
            head,
            tail,
            dof: arm.bones.iter().map(|b| b.motion.rotation_dof()).collect(),
            root_pos: chains.root_positions(&counted),
            tip_pos: chains.tip_positions(&movable),
            kind,
            chains,
            graph,
            group: vec![None; arm.bones.len()],
            preference: vec![0.0; arm.bones.len()],
            said: arm.bones.iter().map(|b| names::said(&b.name)).collect(),
            part: vec![None; arm.bones.len()],
            helper,
        }
    }

    pub fn from_skeleton(s: &HumanSkeleton, preference: &[(usize, f64)]) -> BoneSet {
        let graph = Graph::from_parents(s.bones.iter().map(|b| b.parent).collect());
        let side: Vec<_> = s.bones.iter().map(|b| b.group.side()).collect();
        let head: Vec<_> = (0..s.bones.len()).map(|i| s.head(i)).collect();
        let tail: Vec<_> = (0..s.bones.len()).map(|i| s.tail(i)).collect();
        let chains = Chains::decompose(&graph, &side, &head, &tail, None);
        let mut pref: Vec<f64> = s.bones.iter().map(|b| b.preference).collect();
        for &(j, p) in preference {
            pref[j] = p;
        }
        BoneSet {
            names: s.bones.iter().map(|b| b.name.to_string()).collect(),
            side_overruled: vec![false; side.len()],
            side,
            head,
            tail,
            dof: s.bones.iter().map(|b| b.dof).collect(),
            kind: s
                .bones
                .iter()
                .map(|b| {
                    if b.dof == 0 {
                        MotionKind::Rigid
                    } else {
                        MotionKind::Rotates
                    }
                })
                .collect(),
            chains,
            graph,
            root_pos: s.bones.iter().map(|b| b.root_pos).collect(),
            tip_pos: s.bones.iter().map(|b| b.tip_pos).collect(),
            group: s.bones.iter().map(|b| Some(b.group)).collect(),
            preference: pref,
            said: vec![names::Said::default(); s.bones.len()],
            part: {
                let has_spine_001 = s.bones.iter().any(|b| b.name == "spine.001");
                s.bones
                    .iter()
                    .map(|b| names::part_of(b.name, has_spine_001))
                    .collect()
            },
            helper: vec![None; s.bones.len()],
        }
    }

    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Index of a bone by name; panics on an unknown name (tests and internal use with
    /// names known to exist).
    pub fn index(&self, name: &str) -> usize {
        self.names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("no bone {name:?}"))
    }
}

/// A step's matrix whose rows depend only on the armature bone's side (symmetry, and the
/// preferences it gates): three rows of human-bone values, for no side, left and right, and
/// each armature bone's row. n × m values in 3 × m: at 10⁶ bones, kilobytes, not 150 MB.
#[derive(Debug, Clone, PartialEq)]
pub struct BySide {
    rows: [Vec<f64>; 3],
    row_of: Vec<u8>,
}

impl BySide {
    /// `rows`: for bones with no side, left, right.
    pub fn of_sides(sides: &[Option<crate::side::Side>], rows: [Vec<f64>; 3]) -> BySide {
        use crate::side::Side;
        BySide {
            rows,
            row_of: sides
                .iter()
                .map(|s| match s {
                    None => 0,
                    Some(Side::Left) => 1,
                    Some(Side::Right) => 2,
                })
                .collect(),
        }
    }

    /// Another table of the same shape: `f(row, column, value)` for each of the three rows.
    pub fn map(&self, f: impl Fn(usize, usize, f64) -> f64) -> BySide {
        let row = |r: usize| -> Vec<f64> {
            self.rows[r]
                .iter()
                .enumerate()
                .map(|(j, &v)| f(r, j, v))
                .collect()
        };
        BySide {
            rows: [row(0), row(1), row(2)],
            row_of: self.row_of.clone(),
        }
    }

    pub fn nrows(&self) -> usize {
        self.row_of.len()
    }

    pub fn ncols(&self) -> usize {
        self.rows[0].len()
    }
}

impl std::ops::Index<(usize, usize)> for BySide {
    type Output = f64;

    fn index(&self, (i, j): (usize, usize)) -> &f64 {
        &self.rows[usize::from(self.row_of[i])][j]
    }
}

/// Every step's matrix, armature rows × human columns.
#[derive(Debug, Clone)]
pub struct Matrices {
    /// The similarity step, as shown (f32: see [`map`]). The constraints and chain steps are
    /// functions of the two bones alone, computed again when asked ([`Mapping::constraint`],
    /// [`Mapping::chain_term`]) rather than stored.
    pub similarity: DMatrix<f32>,
    pub symmetry: BySide,
    pub preferences: BySide,
    /// The final matrix, the one the assignment maximises over; −∞ where forbidden.
    pub scores: DMatrix<f64>,
    pub forbidden: DMatrix<bool>,
}

/// One driven armature bone.
#[derive(Debug, Clone, PartialEq)]
pub struct Pair {
    pub armature_bone: usize,
    pub human_bone: usize,
    /// The pair's final score (for a spread pair: the score of the bone it shares with).
    pub score: f64,
    /// The bone shares its human bone with a mapped neighbour in its chain.
    pub spread: bool,
    /// The pair came from `[mapping.pin]`.
    pub pinned: bool,
}

/// Why an armature bone is left unmapped.
#[derive(Debug, Clone, PartialEq)]
pub enum Reason {
    /// `[mapping.pin]` says so.
    Pinned,
    /// Its motion matches no human bone (rigid, or translation only), or the user forbade
    /// every candidate.
    Incompatible,
    /// No human bone scored above zero for it.
    NoPositiveScore,
    /// Its candidates belong to a human limb that another armature chain uses
    /// (`exclusive_limbs`); `owner` is the first bone of that chain.
    LimbTaken { group: Group, owner: usize },
    /// Its best candidate went to a bone that scored higher (`holder`), and no other was left.
    Outscored { best: usize, holder: Option<usize> },
    /// A helper bone (an IK or pole target, a control, a root): set aside, and why.
    Helper(&'static str),
    /// An unsided bone of a body with sided limbs takes only the human's unsided (trunk)
    /// bones, and those drive other bones (`trunk`: the first of them), under
    /// `exclusive_limbs`.
    Unsided { trunk: Option<usize> },
}

/// The scorer's result.
#[derive(Debug, Clone)]
pub struct Mapping {
    pub profile: Profile,
    pub settings: MappingSettings,
    pub armature: BoneSet,
    pub human: BoneSet,
    pub matrices: Matrices,
    /// At most one per armature bone, in armature order.
    pub pairs: Vec<Pair>,
    pub unmapped: Vec<(usize, Reason)>,
}

impl Mapping {
    /// The pair driving armature bone `i`, if any.
    pub fn pair_of(&self, i: usize) -> Option<&Pair> {
        self.pairs.iter().find(|p| p.armature_bone == i)
    }

    /// Step 3's penalty for armature bone `i` and human bone `j`.
    pub fn constraint(&self, i: usize, j: usize) -> f64 {
        constraints::penalty(&self.armature, &self.human, self.settings.dof_penalty, i, j)
    }

    /// Step 4's chain term for armature bone `i` and human bone `j`.
    pub fn chain_term(&self, i: usize, j: usize) -> f64 {
        chain_position::bonus(&self.armature, &self.human, &self.settings, i, j)
    }

    /// The hang term for armature bone `i` and human bone `j`.
    pub fn hang_term(&self, i: usize, j: usize) -> f64 {
        self.settings.hang_weight * chain_position::hang(&self.armature, &self.human, i, j)
    }

    /// The name term for armature bone `i` and human bone `j`.
    pub fn name_term(&self, i: usize, j: usize) -> f64 {
        name_term(&self.armature, &self.human, &self.settings, i, j)
    }

    /// For every armature bone, the human bone driving it: one pass over the pairs, for
    /// callers that would otherwise ask [`Mapping::pair_of`] once per bone.
    pub fn human_bones(&self) -> Vec<Option<usize>> {
        let mut human = vec![None; self.armature.len()];
        for p in &self.pairs {
            if let Some(h @ None) = human.get_mut(p.armature_bone) {
                *h = Some(p.human_bone);
            }
        }
        human
    }

    /// The human bone name driving the armature bone `name`, if any.
    pub fn human_of(&self, name: &str) -> Option<&str> {
        let i = self.armature.names.iter().position(|n| n == name)?;
        self.pair_of(i)
            .map(|p| self.human.names[p.human_bone].as_str())
    }
}

/// The name term: `name_weight` × how far the armature bone's name says the human bone's part.
fn name_term(a: &BoneSet, h: &BoneSet, settings: &MappingSettings, i: usize, j: usize) -> f64 {
    settings.name_weight * names::agreement(a.said[i], h.part[j], h.group[j])
}

/// A single chain lying along the ground: its bones rise less than half as far as they reach
/// across (a snake, an eel; not a lamp, a crane or a tentacle hanging down).
fn lies_flat(a: &BoneSet) -> bool {
    let points = || a.head.iter().chain(&a.tail);
    let extent = |axis: usize| {
        let (lo, hi) = points().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
            (lo.min(p[axis]), hi.max(p[axis]))
        });
        (hi - lo).max(0.0)
    };
    let across = extent(0).max(extent(2));
    a.len() >= 3 && extent(1) < 0.5 * across
}

/// Runs the scorer.
pub fn map(
    arm: &Armature,
    skeleton: &HumanSkeleton,
    settings: &MappingSettings,
    choices: &Choices,
) -> Mapping {
    let a = BoneSet::from_armature(arm, &choices.include);
    let h = BoneSet::from_skeleton(skeleton, &choices.preference);
    let (n, m) = (a.len(), h.len());

    // The final matrix is summed in place, in f64, in the order the paper's formula reads:
    // ((((similarity + constraints) + chain) + hang) + names) × symmetry + preference. Only the similarity is
    // kept beside it (in f32, for `--explain` and the JSON, which show three decimals), so an
    // armature of 10⁶ bones holds one n × m matrix of f64, not six.
    let x = similarity::similarity(&a.graph, &h.graph, settings.iterations);
    let max = x.max();
    let mut scores = if max > 0.0 {
        x * (settings.similarity_weight / max)
    } else {
        DMatrix::zeros(n, m)
    };
    let similarity = scores.map(|v| v as f32);
    let mut forbidden = constraints::forbidden(&a, &h);
    // The trunk stays on the trunk: where the armature branches, the bones of its root
    // chains take only the human's body bones (a limbless fish's spine, not a leg), all but
    // the last, which is often a head (free, as a head off the trunk is). So does a single
    // chain lying along the ground (a snake's); one standing up (the lamp) has no trunk to
    // tell from a limb and keeps every choice.
    if a.chains.chains.len() > 1 || lies_flat(&a) {
        for c in a.chains.chains.iter().filter(|c| c.attach.is_none()) {
            for &i in &c.bones[..c.bones.len().saturating_sub(1)] {
                for j in 0..m {
                    if h.group[j] != Some(Group::Body) {
                        forbidden[(i, j)] = true;
                    }
                }
            }
        }
    }
    // On a body with sided limbs, an unsided bone (a tail, an antenna, a head at the trunk's
    // tip) takes no sided human bone: one arm for the tail would leave its twin's mirror image
    // to the other arm's chain, and the mapping lopsided. With `exclusive_limbs = false` the
    // user asks for every chain mapped, and it may.
    let unsided_rule = settings.exclusive_limbs && a.side.iter().any(Option::is_some);
    if unsided_rule {
        for i in (0..n).filter(|&i| a.side[i].is_none()) {
            for j in 0..m {
                if h.side[j].is_some() {
                    forbidden[(i, j)] = true;
                }
            }
        }
    }
    // Helper bones take no human bone, unless included or pinned.
    let mut helper_kept = vec![false; n];
    for &i in choices
        .include
        .iter()
        .chain(choices.pins.iter().map(|(i, _)| i))
    {
        if let Some(k) = helper_kept.get_mut(i) {
            *k = true;
        }
    }
    for (i, why) in a.helper.iter().enumerate() {
        if why.is_some() && !helper_kept[i] {
            for j in 0..m {
                forbidden[(i, j)] = true;
            }
        }
    }
    for &(i, j) in &choices.forbid {
        forbidden[(i, j)] = true;
    }
    // Constraints, chain, hang and names, a pair at a time: none is ever a matrix.
    for j in 0..m {
        for i in 0..n {
            let c = constraints::penalty(&a, &h, settings.dof_penalty, i, j);
            let ch = chain_position::bonus(&a, &h, settings, i, j);
            let hg = settings.hang_weight * chain_position::hang(&a, &h, i, j);
            let nm = name_term(&a, &h, settings, i, j);
            let v = &mut scores[(i, j)];
            *v = (((*v + c) + ch) + hg) + nm;
        }
    }
    let sym = symmetry::symmetry(&a, &h, settings);
    let pref = preferences::preferences(&h.preference, &sym, settings.preference_weight);
    for j in 0..m {
        for i in 0..n {
            let v = &mut scores[(i, j)];
            *v = if forbidden[(i, j)] {
                f64::NEG_INFINITY
            } else {
                *v * sym[(i, j)] + pref[(i, j)]
            };
        }
    }
    let matrices = Matrices {
        similarity,
        symmetry: sym,
        preferences: pref,
        scores,
        forbidden,
    };
    let (pairs, mut unmapped) = assign::assign(&a, &h, &matrices, settings, choices);
    // The first armature bone an unsided human bone drives, for the `unsided` reason: the same
    // for every bone it is given to, so found once.
    let trunk = (0..m)
        .filter(|&j| h.side[j].is_none())
        .find_map(|j| pairs.iter().find(|p| p.human_bone == j && !p.spread))
        .map(|p| p.armature_bone);
    for (i, reason) in &mut unmapped {
        if let (Some(why), false) = (a.helper[*i], helper_kept[*i]) {
            *reason = Reason::Helper(why);
        } else if unsided_rule
            && a.side[*i].is_none()
            && !matches!(reason, Reason::Pinned | Reason::Incompatible)
        {
            *reason = Reason::Unsided { trunk };
        }
    }
    Mapping {
        profile: skeleton.profile,
        settings: settings.clone(),
        armature: a,
        human: h,
        matrices,
        pairs,
        unmapped,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::armature::{AxisMotion, BoneSpec, Motion};
    use nalgebra::UnitQuaternion;
    use std::path::Path;

    /// A bone set from (parent, dof) rows, bones along +Y, no sides.
    pub fn bone_set(rows: &[(Option<usize>, u8)]) -> BoneSet {
        let specs = rows
            .iter()
            .enumerate()
            .map(|(i, &(parent, dof))| {
                let mut motion = Motion::free();
                for axis in dof as usize..3 {
                    motion.rotation[axis] = AxisMotion::Locked;
                }
                BoneSpec {
                    name: format!("b{i}"),
                    parent: parent.map(|p| format!("b{p}")),
                    head: Point3::new(0.0, i as f64, 0.0),
                    tail: Point3::new(0.0, i as f64 + 1.0, 0.0),
                    rest: UnitQuaternion::identity(),
                    motion,
                    euler: None,
                    line: None,
                }
            })
            .collect();
        set_of(&Armature::from_specs("t".into(), Path::new("t"), specs, vec![]).unwrap())
    }

    /// (name, parent, head, tail) in armature space.
    pub type Row<'a> = (&'a str, Option<&'a str>, [f64; 3], [f64; 3]);

    /// A bone set from rows.
    pub fn bones(rows: &[Row<'_>]) -> BoneSet {
        let specs = rows
            .iter()
            .map(|&(name, parent, head, tail)| BoneSpec {
                name: name.into(),
                parent: parent.map(Into::into),
                head: Point3::from(head),
                tail: Point3::from(tail),
                rest: UnitQuaternion::identity(),
                motion: Motion::free(),
                euler: None,
                line: None,
            })
            .collect();
        set_of(&Armature::from_specs("t".into(), Path::new("t"), specs, vec![]).unwrap())
    }

    pub fn lamp_set(k: usize) -> BoneSet {
        let rows: Vec<_> = (0..k).map(|i| (i.checked_sub(1), 3)).collect();
        bone_set(&rows)
    }

    pub fn set_of(arm: &Armature) -> BoneSet {
        BoneSet::from_armature(arm, &[])
    }

    pub fn human_set(p: Profile) -> BoneSet {
        BoneSet::from_skeleton(p.skeleton(), &[])
    }

    /// An armature from `config/armatures/`.
    pub fn load(file: &str) -> Armature {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("config/armatures")
            .join(file);
        Armature::load(&path, None).unwrap()
    }
}
