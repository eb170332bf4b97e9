//! Body parts per pixel by a randomised decision forest (after Shotton et al., CVPR 2011),
//! and the joints they propose.
//!
//! Each pixel of a person is taken down every tree by depth-difference features: the depth at
//! two offsets from the pixel, the offsets in millimetres across the image at the pixel's own
//! depth (so a feature means the same near and far, at 320×240 and 640×480), a pixel that is not
//! the person's reading as far background. Each leaf holds the share of the training pixels that
//! reached it per part; the trees' shares are summed. The parts are the 15 nite joints: a
//! training pixel is the part of the joint nearest it in space.
//!
//! A joint is where the leaves its person's pixels reach vote for it (after Girshick et al.,
//! ICCV 2011): each leaf holds, for the two joints most of its training pixels lay within 30 cm
//! of, where that joint lay from them (the mode of their offsets, in the sensor's axes: behind
//! the surface, and across and up or down) and the share of its pixels that near. A pixel casts
//! each of its leaves' votes, weighted by that share and its depth squared (the area a pixel
//! covers), and the joint is the densest mode of its votes (mean shift, Shotton's 6.5 cm). A
//! pixel of the forearm votes for the elbow and the hand, so a joint the sensor does not see
//! (an elbow behind the body) is still found from the pixels around it.
//!
//! A model without votes (versions 1 and 2) puts a joint at the densest mode of its part's
//! pixels (weights the part's probability times the depth squared), pushed behind the surface
//! by what training measured for that part with the body turned as it is. The offsets are
//! measured at five turns (−45°, −22.5°, 0°, 22.5°, 45°: the angle, seen from above, from
//! straight away from the sensor to the way the body's back is turned, positive towards the
//! sensor's +x) and read between them; version 3 keeps them too.
//!
//! # The model file (version 3; rigmap reads versions 1 and 2 too)
//!
//! All integers little-endian.
//!
//! ```text
//! "RMFOREST"                      8 bytes
//! version, parts, trees           u32 each
//! offsets                         per turn (−45°, −22.5°, 0°, 22.5°, 45°), per part:
//!                                 x y z (f32 each), mm from its mode to its joint
//!                                 (version 1: one turn's, for all of them)
//! per tree:
//!   splits, leaves                u32 each
//!   per split: u.x u.y v.x v.y threshold (i16 each), left right (u32 each; LEAF | k: leaf k)
//!   per leaf: one byte per part (its share, of 255)
//!   per leaf (version 3): two votes, each its part (u8), x y z (i16 each, mm from the
//!                         pixel to its joint), weight (u8, of 255; 0: no vote)
//! ```
//!
//! A version 3 file whose leaves cast no vote at all reads as a model without votes.

use std::path::Path;

use nalgebra::Point3;

/// The parts: the nite joints, in the profile's order.
pub const PARTS: usize = 15;
const MAGIC: &[u8; 8] = b"RMFOREST";
const VERSION: u32 = 3;
/// The turns the offsets are measured at, degrees.
pub const TURNS_DEG: [f32; 5] = [-45.0, -22.5, 0.0, 22.5, 45.0];
pub const TURNS: usize = TURNS_DEG.len();
/// A probe off the person reads as this far.
const BACKGROUND_MM: i32 = 10_000;
/// A child index with this bit is a leaf's.
const LEAF: u32 = 1 << 31;
/// A feature's offsets reach at most this far across the image (at the pixel's depth), mm.
pub const REACH_MM: i16 = 450;

/// One test: the depth at `u` less the depth at `v` (offsets in mm), below `threshold` goes
/// left.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Split {
    u: [i16; 2],
    v: [i16; 2],
    threshold: i16,
}

/// A split and where its two sides go (a split's index, or a leaf's with [`LEAF`]): one
/// read per step down the tree.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Node {
    split: Split,
    children: [u32; 2],
}

#[derive(Debug, Clone, Default, PartialEq)]
struct Tree {
    nodes: Vec<Node>,
    leaves: Vec<[u8; PARTS]>,
    /// Per leaf, its votes for joints (none in a model of version 1 or 2).
    votes: Vec<[LeafVote; LEAF_VOTES]>,
}

/// The votes a leaf casts, at most.
pub const LEAF_VOTES: usize = 2;

/// A leaf's vote for a joint (after Girshick et al., ICCV 2011): a pixel reaching the leaf
/// puts its joint `offset_mm` from itself (sensor axes), with `weight` (of 255: the share of
/// the leaf's training pixels near that joint). Weight 0: no vote.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LeafVote {
    pub part: u8,
    pub offset_mm: [i16; 3],
    pub weight: u8,
}

/// A trained forest: its trees and, per turn of the body ([`TURNS_DEG`]) and per part, where
/// its joint lies from its part's mode on the surface seen (sensor mm: mostly behind it).
#[derive(Debug, Clone, PartialEq)]
pub struct Forest {
    trees: Vec<Tree>,
    pub offset_mm: [[[f32; 3]; PARTS]; TURNS],
}

/// A person's depth, alone: 0 where the pixel is not theirs.
#[derive(Clone, Copy)]
pub struct Body<'a> {
    /// The depth of the [`Window`]'s pixels, row by row.
    pub depth: &'a [u16],
    pub window: Window,
    /// The frame's size, pixels.
    pub width: usize,
    pub height: usize,
    /// The focal length across, pixels.
    pub fx: f32,
    /// The image is mirrored (the offsets across are turned round).
    pub mirrored: bool,
    /// How the person is turned (the offsets to their joints are read for it), degrees:
    /// [`TURNS_DEG`].
    pub turn_deg: f32,
}

/// The part of a frame a [`Body`]'s depth holds: the whole frame, or a training image cut to
/// its person (off the window, a pixel is off the person).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub left: usize,
    pub top: usize,
    pub width: usize,
}

impl Window {
    /// The whole of a frame this wide.
    pub fn whole(width: usize) -> Window {
        Window {
            left: 0,
            top: 0,
            width,
        }
    }
}

impl Body<'_> {
    /// The depth of the frame's pixel (x, y): 0 off the person, and off the window.
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> u16 {
        let w = self.window;
        match (x.checked_sub(w.left), y.checked_sub(w.top)) {
            (Some(c), Some(r)) if c < w.width => {
                self.depth.get(r * w.width + c).copied().unwrap_or(0)
            }
            _ => 0,
        }
    }

    /// Pixels per millimetre across at the depth of pixel (x, y), signed for a mirrored view.
    #[inline]
    fn scale(&self, x: usize, y: usize) -> f32 {
        let d = f32::from(self.at(x, y)).max(1.0);
        let s = self.fx / d;
        if self.mirrored { -s } else { s }
    }

    #[inline]
    fn feature(&self, x: usize, y: usize, scale: f32, s: &Split) -> i32 {
        // The y offset is not mirrored: only the x component of `scale` turns.
        let a = self.probe(x, y, scale, s.u);
        let b = self.probe(x, y, scale, s.v);
        (a - b).clamp(i32::from(i16::MIN), i32::from(i16::MAX))
    }

    /// The depth at `off` (mm across, at the pixel's depth) from pixel (x, y); off the person,
    /// far background.
    #[inline]
    fn probe(&self, x: usize, y: usize, scale: f32, off: [i16; 2]) -> i32 {
        if off == [0, 0] {
            return i32::from(self.at(x, y));
        }
        let down = scale.abs();
        let px = x as f32 + f32::from(off[0]) * scale;
        let py = y as f32 + f32::from(off[1]) * down;
        if px < 0.0 || py < 0.0 || px >= self.width as f32 || py >= self.height as f32 {
            return BACKGROUND_MM;
        }
        match self.at(px as usize, py as usize) {
            0 => BACKGROUND_MM,
            d => i32::from(d),
        }
    }
}

impl Tree {
    /// The leaf pixel (x, y) reaches.
    #[inline]
    fn leaf(&self, body: &Body<'_>, x: usize, y: usize, scale: f32) -> usize {
        if self.nodes.is_empty() {
            return 0;
        }
        let mut node = 0u32;
        loop {
            let Node { split: s, children } = &self.nodes[node as usize];
            let side = usize::from(body.feature(x, y, scale, s) >= i32::from(s.threshold));
            let next = children[side];
            if next & LEAF != 0 {
                return (next & !LEAF) as usize;
            }
            node = next;
        }
    }
}

impl Forest {
    /// The summed shares per part of pixel (x, y), which must be the person's (0 to 255 times
    /// the trees).
    pub fn classify(&self, body: &Body<'_>, x: usize, y: usize, out: &mut [u16; PARTS]) {
        out.fill(0);
        let scale = body.scale(x, y);
        for t in &self.trees {
            let leaf = &t.leaves[t.leaf(body, x, y, scale)];
            for (o, &l) in out.iter_mut().zip(leaf) {
                *o += u16::from(l);
            }
        }
    }

    pub fn trees(&self) -> usize {
        self.trees.len()
    }

    /// Tree `tree`'s leaves.
    pub fn leaves(&self, tree: usize) -> usize {
        self.trees[tree].leaves.len()
    }

    /// The leaf of tree `tree` pixel (x, y) reaches, which must be the person's.
    pub fn leaf_of(&self, tree: usize, body: &Body<'_>, x: usize, y: usize) -> usize {
        self.trees[tree].leaf(body, x, y, body.scale(x, y))
    }

    /// Sets tree `tree`'s votes, one set per leaf.
    pub fn set_votes(&mut self, tree: usize, votes: Vec<[LeafVote; LEAF_VOTES]>) {
        assert_eq!(votes.len(), self.trees[tree].leaves.len(), "a set per leaf");
        self.trees[tree].votes = votes;
    }

    /// Drops every leaf's votes (the joints are then its parts' modes, moved by the offsets).
    pub fn drop_votes(&mut self) {
        for t in &mut self.trees {
            t.votes.clear();
        }
    }

    /// The leaves cast votes for joints (a model of version 3 measured them).
    pub fn votes(&self) -> bool {
        self.trees.iter().any(|t| !t.votes.is_empty())
    }

    /// Where `part`'s joint lies from its mode with the body turned `turn_deg` (read between
    /// the two turns measured either side; beyond ±45°, the last one's).
    pub fn offset(&self, part: usize, turn_deg: f32) -> [f32; 3] {
        let turn = turn_deg.clamp(TURNS_DEG[0], TURNS_DEG[TURNS - 1]);
        let hi = TURNS_DEG
            .iter()
            .position(|&t| t >= turn)
            .unwrap_or(TURNS - 1)
            .max(1);
        let (t0, t1) = (TURNS_DEG[hi - 1], TURNS_DEG[hi]);
        let a = ((turn - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let (o0, o1) = (self.offset_mm[hi - 1][part], self.offset_mm[hi][part]);
        [0, 1, 2].map(|i| o0[i] + (o1[i] - o0[i]) * a)
    }

    /// The model file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        self.written(VERSION)
    }

    /// The bytes of a model file of `version` (an older one without what it did not hold).
    fn written(&self, version: u32) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(MAGIC);
        for n in [version, PARTS as u32, self.trees.len() as u32] {
            b.extend_from_slice(&n.to_le_bytes());
        }
        let turns = if version == 1 { 1 } else { TURNS };
        for x in self.offset_mm[..turns].iter().flatten().flatten() {
            b.extend_from_slice(&x.to_le_bytes());
        }
        for t in &self.trees {
            b.extend_from_slice(&(t.nodes.len() as u32).to_le_bytes());
            b.extend_from_slice(&(t.leaves.len() as u32).to_le_bytes());
            for Node {
                split: s,
                children: c,
            } in &t.nodes
            {
                for x in [s.u[0], s.u[1], s.v[0], s.v[1], s.threshold] {
                    b.extend_from_slice(&x.to_le_bytes());
                }
                for x in c {
                    b.extend_from_slice(&x.to_le_bytes());
                }
            }
            for l in &t.leaves {
                b.extend_from_slice(l);
            }
            for k in (0..t.leaves.len()).filter(|_| version >= 3) {
                let votes = t.votes.get(k).copied().unwrap_or_default();
                for v in votes {
                    b.push(v.part);
                    for x in v.offset_mm {
                        b.extend_from_slice(&x.to_le_bytes());
                    }
                    b.push(v.weight);
                }
            }
        }
        b
    }

    /// Reads a model file's bytes; `Err` says what is wrong with them.
    pub fn from_bytes(bytes: &[u8]) -> Result<Forest, String> {
        let mut r = Cursor { bytes, at: 0 };
        if r.take(8)? != MAGIC {
            return Err("not a rigmap forest (no RMFOREST at the start)".into());
        }
        let (version, parts, trees) = (r.u32()?, r.u32()?, r.u32()?);
        if !(1..=VERSION).contains(&version) {
            return Err(format!("version {version}, rigmap reads 1 to {VERSION}"));
        }
        if parts as usize != PARTS {
            return Err(format!("{parts} parts, rigmap's are {PARTS}"));
        }
        if trees == 0 || trees > 64 {
            return Err(format!("{trees} trees (1 to 64)"));
        }
        // Version 1 measured one set of offsets, for every turn.
        let measured = if version == 1 { 1 } else { TURNS };
        let mut offset_mm = [[[0f32; 3]; PARTS]; TURNS];
        for b in offset_mm[..measured].iter_mut().flatten().flatten() {
            *b = f32::from_le_bytes(r.take(4)?.try_into().expect("4 bytes"));
            if !b.is_finite() {
                return Err("a part's offset is not a number".into());
            }
        }
        for t in measured..TURNS {
            offset_mm[t] = offset_mm[0];
        }
        let mut forest = Forest {
            trees: Vec::new(),
            offset_mm,
        };
        for k in 0..trees {
            let (splits, leaves) = (r.u32()? as usize, r.u32()? as usize);
            // Every split has two children, so a tree has one leaf more than splits.
            if leaves != splits + 1 || splits > bytes.len() / 18 {
                return Err(format!(
                    "tree {k}: {splits} splits and {leaves} leaves do not make a tree"
                ));
            }
            let mut t = Tree::default();
            for _ in 0..splits {
                let mut v = [0i16; 5];
                for x in &mut v {
                    *x = i16::from_le_bytes(r.take(2)?.try_into().expect("2 bytes"));
                }
                let children = [r.u32()?, r.u32()?];
                let split = Split {
                    u: [v[0], v[1]],
                    v: [v[2], v[3]],
                    threshold: v[4],
                };
                t.nodes.push(Node { split, children });
            }
            for _ in 0..leaves {
                t.leaves
                    .push(r.take(PARTS)?.try_into().expect("PARTS bytes"));
            }
            if version >= 3 {
                for leaf in 0..leaves {
                    let mut votes = [LeafVote::default(); LEAF_VOTES];
                    for v in &mut votes {
                        let b = r.take(8)?;
                        let i = |at: usize| i16::from_le_bytes([b[at], b[at + 1]]);
                        *v = LeafVote {
                            part: b[0],
                            offset_mm: [i(1), i(3), i(5)],
                            weight: b[7],
                        };
                        if v.weight > 0 && usize::from(v.part) >= PARTS {
                            return Err(format!("tree {k}: leaf {leaf} votes for part {}", v.part));
                        }
                    }
                    t.votes.push(votes);
                }
                // A tree whose leaves cast no vote has none.
                if t.votes.iter().flatten().all(|v| v.weight == 0) {
                    t.votes.clear();
                }
            }
            // Every child points forward to a split or at a leaf there is: the walk down ends.
            for (i, node) in t.nodes.iter().enumerate() {
                for &n in &node.children {
                    let ok = if n & LEAF != 0 {
                        ((n & !LEAF) as usize) < leaves
                    } else {
                        (n as usize) > i && (n as usize) < splits
                    };
                    if !ok {
                        return Err(format!("tree {k}: split {i} points at nothing"));
                    }
                }
            }
            forest.trees.push(t);
        }
        if r.at != bytes.len() {
            return Err(format!("{} bytes after the last tree", bytes.len() - r.at));
        }
        Ok(forest)
    }

    /// Reads a model file.
    pub fn load(path: &Path) -> Result<Forest, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Forest::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))
    }
}

struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| format!("cut off at byte {}", self.bytes.len()))?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
}

/// One training pixel: its image, where, and its part.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub image: u32,
    pub x: u16,
    pub y: u16,
    pub part: u8,
}

/// How a forest is grown.
#[derive(Debug, Clone)]
pub struct Growth {
    pub trees: usize,
    pub depth: usize,
    /// A node with fewer samples than this is a leaf.
    pub min_samples: usize,
    /// Random features tried per node, and thresholds per feature.
    pub features: usize,
    pub thresholds: usize,
    /// Pixels drawn per image for each tree.
    pub pixels_per_image: usize,
    pub seed: u64,
    /// Threads that try a node's features.
    pub threads: usize,
}

/// A person's depth alone (`depth`: the [`Window`]'s, 0 off them) and their pixels with their
/// parts (frame pixels).
pub struct Image {
    pub depth: Vec<u16>,
    pub window: Window,
    /// The frame's size.
    pub width: usize,
    pub height: usize,
    pub fx: f32,
    pub pixels: Vec<(u16, u16, u8)>,
}

impl Image {
    /// The image as the forest reads a person (not mirrored, facing the sensor).
    pub fn body(&self) -> Body<'_> {
        Body {
            depth: &self.depth,
            window: self.window,
            width: self.width,
            height: self.height,
            fx: self.fx,
            mirrored: false,
            turn_deg: 0.0,
        }
    }
}

fn entropy(h: &[u32; PARTS], n: u32) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let n = f64::from(n);
    h.iter()
        .filter(|&&c| c > 0)
        .map(|&c| {
            let p = f64::from(c) / n;
            -p * p.log2()
        })
        .sum()
}

fn random_offset(rng: &mut fastrand::Rng) -> [i16; 2] {
    [rng.i16(-REACH_MM..=REACH_MM), rng.i16(-REACH_MM..=REACH_MM)]
}

/// Grows a forest on `images` (the offsets left at 0: `rigmap track-train` measures them).
/// `progress` hears each tree as it is done.
pub fn grow(images: &[Image], growth: &Growth, mut progress: impl FnMut(usize)) -> Forest {
    let mut rng = fastrand::Rng::with_seed(growth.seed);
    let mut forest = Forest {
        trees: Vec::new(),
        offset_mm: [[[0.0; 3]; PARTS]; TURNS],
    };
    for t in 0..growth.trees {
        let mut samples = Vec::new();
        for (k, im) in images.iter().enumerate() {
            for _ in 0..growth.pixels_per_image.min(im.pixels.len()) {
                let (x, y, part) = im.pixels[rng.usize(..im.pixels.len())];
                samples.push(Sample {
                    image: k as u32,
                    x,
                    y,
                    part,
                });
            }
        }
        forest
            .trees
            .push(grow_tree(images, &mut samples, growth, &mut rng));
        progress(t);
    }
    forest
}

fn histogram(samples: &[Sample]) -> [u32; PARTS] {
    let mut h = [0u32; PARTS];
    for s in samples {
        h[usize::from(s.part)] += 1;
    }
    h
}

fn eval(images: &[Image], s: &Sample, split: &Split) -> i32 {
    let body = images[s.image as usize].body();
    let (x, y) = (usize::from(s.x), usize::from(s.y));
    body.feature(x, y, body.scale(x, y), split)
}

/// The best of `candidates` for `samples`: (gain, split). Sample by sample, every candidate's
/// feature of one pixel in turn: one image's depth is read while it is in the cache.
fn best_split(
    images: &[Image],
    samples: &[Sample],
    candidates: &[(Split, Vec<usize>)],
    parent: f64,
    xlogx: &[f64],
) -> Option<(f64, Split)> {
    let n = samples.len() as u32;
    // Each candidate's thresholds (the features of the pixels it picked), and where its bins
    // start: bin b of a candidate holds the values below its threshold b and at least b − 1.
    let mut thresholds: Vec<Vec<i32>> = Vec::with_capacity(candidates.len());
    let mut starts = Vec::with_capacity(candidates.len() + 1);
    let mut bins = 0;
    for (split, picks) in candidates {
        let mut t: Vec<i32> = picks
            .iter()
            .map(|&i| eval(images, &samples[i % samples.len()], split))
            .collect();
        t.sort_unstable();
        t.dedup();
        starts.push(bins);
        bins += t.len() + 1;
        thresholds.push(t);
    }
    let mut counts: Vec<[u32; PARTS]> = vec![[0; PARTS]; bins];
    for s in samples {
        let body = images[s.image as usize].body();
        let (x, y) = (usize::from(s.x), usize::from(s.y));
        let scale = body.scale(x, y);
        for (((split, _), t), &start) in candidates.iter().zip(&thresholds).zip(&starts) {
            let v = body.feature(x, y, scale, split);
            let b = t.partition_point(|&t| t <= v);
            counts[start + b][usize::from(s.part)] += 1;
        }
    }
    let mut best: Option<(f64, Split)> = None;
    for (((split, _), t), &start) in candidates.iter().zip(&thresholds).zip(&starts) {
        let own = &counts[start..start + t.len() + 1];
        let total = histogram_sum(own);
        let mut left = [0u32; PARTS];
        let mut nl = 0u32;
        for (b, &threshold) in t.iter().enumerate() {
            for (l, c) in left.iter_mut().zip(&own[b]) {
                *l += c;
                nl += c;
            }
            if nl == 0 || nl == n {
                continue;
            }
            let nr = n - nl;
            // n·H = n log n − Σ c log c on each side, from the table.
            let mut spread = xlogx[nl as usize] + xlogx[nr as usize];
            for (l, t) in left.iter().zip(&total) {
                spread -= xlogx[*l as usize] + xlogx[(t - l) as usize];
            }
            let gain = parent - spread / f64::from(n);
            if best.is_none_or(|(g, _)| gain > g) {
                let threshold = threshold.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16;
                best = Some((
                    gain,
                    Split {
                        threshold,
                        ..*split
                    },
                ));
            }
        }
    }
    best
}

fn histogram_sum(bins: &[[u32; PARTS]]) -> [u32; PARTS] {
    let mut h = [0u32; PARTS];
    for b in bins {
        for (x, c) in h.iter_mut().zip(b) {
            *x += c;
        }
    }
    h
}

/// A node still to grow: where it hangs (its parent split and side, or none for the root), its
/// samples' range, its depth.
type Pending = (Option<(usize, usize)>, usize, usize, usize);

fn grow_tree(
    images: &[Image],
    samples: &mut [Sample],
    growth: &Growth,
    rng: &mut fastrand::Rng,
) -> Tree {
    let mut tree = Tree::default();
    let mut stack: Vec<Pending> = vec![(None, 0, samples.len(), 0)];
    let threads = growth.threads.max(1);
    let mut right: Vec<Sample> = Vec::new();
    // c log2 c for every count a node can hold.
    let xlogx: Vec<f64> = (0..=samples.len())
        .map(|c| {
            if c == 0 {
                0.0
            } else {
                c as f64 * (c as f64).log2()
            }
        })
        .collect();
    let xlogx = &xlogx[..];
    while let Some((parent, a, b, depth)) = stack.pop() {
        let node = &mut samples[a..b];
        let h = histogram(node);
        let n = node.len() as u32;
        let pure = h.iter().filter(|&&c| c > 0).count() <= 1;
        let mut split = None;
        if depth < growth.depth && node.len() >= 2 * growth.min_samples && !pure {
            let candidates: Vec<(Split, Vec<usize>)> = (0..growth.features)
                .map(|_| {
                    let u = random_offset(rng);
                    // Half the features compare with the pixel itself.
                    let v = if rng.bool() {
                        [0, 0]
                    } else {
                        random_offset(rng)
                    };
                    let picks = (0..growth.thresholds.min(node.len() / 2).max(1))
                        .map(|_| rng.usize(..node.len()))
                        .collect();
                    (Split { u, v, threshold: 0 }, picks)
                })
                .collect();
            let parent_h = entropy(&h, n);
            let node_ref: &[Sample] = node;
            let found = if node.len() > 20_000 && threads > 1 {
                let per = candidates.len().div_ceil(threads);
                std::thread::scope(|scope| {
                    let handles: Vec<_> = candidates
                        .chunks(per)
                        .map(|c| {
                            scope.spawn(move || best_split(images, node_ref, c, parent_h, xlogx))
                        })
                        .collect();
                    handles
                        .into_iter()
                        .filter_map(|h| h.join().ok().flatten())
                        .fold(None, |best: Option<(f64, Split)>, x| match best {
                            Some(b) if b.0 >= x.0 => Some(b),
                            _ => Some(x),
                        })
                })
            } else {
                best_split(images, node_ref, &candidates, parent_h, xlogx)
            };
            split = found.filter(|(g, _)| *g > 1e-6).map(|(_, s)| s);
        }
        let index = match split {
            Some(s) => {
                let k = tree.nodes.len();
                tree.nodes.push(Node {
                    split: s,
                    children: [0, 0],
                });
                // Those going left first, each side in the order it had (by image: the
                // features of one image's pixels are read together).
                right.clear();
                let mut m = 0;
                for i in 0..node.len() {
                    let sample = node[i];
                    if eval(images, &sample, &s) < i32::from(s.threshold) {
                        node[m] = sample;
                        m += 1;
                    } else {
                        right.push(sample);
                    }
                }
                node[m..].copy_from_slice(&right);
                stack.push((Some((k, 1)), a + m, b, depth + 1));
                stack.push((Some((k, 0)), a, a + m, depth + 1));
                k as u32
            }
            None => {
                let mut leaf = [0u8; PARTS];
                for (l, &c) in leaf.iter_mut().zip(&h) {
                    *l = (255.0 * f64::from(c) / f64::from(n.max(1))).round() as u8;
                }
                tree.leaves.push(leaf);
                (tree.leaves.len() - 1) as u32 | LEAF
            }
        };
        if let Some((p, side)) = parent {
            tree.nodes[p].children[side] = index;
        }
    }
    tree
}

/// One part's pixel for the mean shift: where (sensor mm) and its weight.
#[derive(Debug, Clone, Copy)]
pub struct Vote {
    pub p: Point3<f32>,
    pub weight: f32,
}

/// The mean shift's window (Shotton's 6.5 cm).
pub const BANDWIDTH_MM: f32 = 65.0;

/// The densest mode of `votes` (each at most `seeds` of the heaviest tried as a start, and the
/// weighted mean): the mode and its density (the summed kernel weight there).
pub fn mode(votes: &[Vote], seeds: usize) -> Option<(Point3<f32>, f32)> {
    if votes.is_empty() {
        return None;
    }
    let b2 = BANDWIDTH_MM * BANDWIDTH_MM;
    let density = |m: &Point3<f32>| -> (f32, nalgebra::Vector3<f32>) {
        let mut sum = 0.0;
        let mut at = nalgebra::Vector3::zeros();
        for v in votes {
            let r2 = (v.p - m).norm_squared();
            if r2 < 4.0 * b2 {
                let k = v.weight * (-r2 / (2.0 * b2)).exp();
                sum += k;
                at += v.p.coords * k;
            }
        }
        (sum, at)
    };
    let total: f32 = votes.iter().map(|v| v.weight).sum();
    let mean = votes
        .iter()
        .fold(nalgebra::Vector3::zeros(), |a, v| a + v.p.coords * v.weight)
        / total.max(1e-9);
    let mut best: Option<(Point3<f32>, f32)> = None;
    let mut starts: heapless::Vec<Point3<f32>, 8> = heapless::Vec::new();
    let _ = starts.push(Point3::from(mean));
    // The heaviest votes, each once.
    let mut last = f32::INFINITY;
    for _ in 0..seeds.min(7) {
        let next = votes
            .iter()
            .filter(|v| v.weight < last)
            .max_by(|a, b| a.weight.total_cmp(&b.weight));
        let Some(v) = next else { break };
        last = v.weight;
        let _ = starts.push(v.p);
    }
    for start in starts {
        let mut m = start;
        let mut d = 0.0;
        for _ in 0..10 {
            let (sum, at) = density(&m);
            d = sum;
            if sum <= 0.0 {
                break;
            }
            let next = Point3::from(at / sum);
            let moved = (next - m).norm();
            m = next;
            if moved < 2.0 {
                break;
            }
        }
        if best.is_none_or(|(_, bd)| d > bd) {
            best = Some((m, d));
        }
    }
    best
}

/// A pixel's share of a part below this (of the most the trees can give) casts no vote for it.
const VOTE_SHARE: f32 = 0.2;

/// The most leaves' votes [`Forest::joints`] gathers: room for 16384 pixels' down three trees;
/// the pixels past it cast none (rigmap has about a thousand of a person's pixels vote).
const CAST: usize = 16_384 * 3 * LEAF_VOTES;

/// What [`Forest::joints`] works in, sized once.
#[derive(Default)]
pub struct Scratch {
    /// The person's pixels classified: where (sensor mm) and the summed shares.
    classified: Vec<(Point3<f32>, [u16; PARTS])>,
    votes: Vec<Vote>,
    /// The leaves' votes, with the part each is for.
    cast: Vec<(u8, Vote)>,
}

impl Scratch {
    /// Room for `pixels` classified pixels.
    pub fn with_capacity(pixels: usize) -> Scratch {
        Scratch {
            classified: Vec::with_capacity(pixels),
            votes: Vec::with_capacity(pixels.max(CAST)),
            cast: Vec::with_capacity(CAST),
        }
    }
}

/// A joint the forest proposes: where (sensor mm, behind the surface) and how dense its part's
/// mode is (the summed weights of its pixels there: the part's pixels in view, near by).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proposal {
    pub p: Point3<f32>,
    pub density: f32,
}

impl Forest {
    /// Each part's joint for the person `body` shows, over the pixels of `rows` × `columns`
    /// (every `stride`th across and down); `point` unprojects a pixel (u, v, depth mm).
    pub fn joints(
        &self,
        body: &Body<'_>,
        rows: (usize, usize),
        columns: (usize, usize),
        stride: usize,
        point: impl Fn(usize, usize, f64) -> Point3<f64>,
        scratch: &mut Scratch,
    ) -> [Option<Proposal>; PARTS] {
        if self.votes() {
            return self.voted(body, rows, columns, stride, point, scratch);
        }
        scratch.classified.clear();
        let mut shares = [0u16; PARTS];
        for v in (rows.0..=rows.1.min(body.height - 1)).step_by(stride.max(1)) {
            for u in (columns.0..=columns.1.min(body.width - 1)).step_by(stride.max(1)) {
                let d = body.at(u, v);
                if d == 0 {
                    continue;
                }
                self.classify(body, u, v, &mut shares);
                let p = point(u, v, f64::from(d));
                scratch
                    .classified
                    .push((Point3::new(p.x as f32, p.y as f32, p.z as f32), shares));
            }
        }
        let most = 255.0 * self.trees.len() as f32;
        let mut out = [None; PARTS];
        for (k, o) in out.iter_mut().enumerate() {
            scratch.votes.clear();
            for (p, s) in &scratch.classified {
                let share = f32::from(s[k]) / most;
                if share >= VOTE_SHARE {
                    let z = p.z / 1000.0;
                    scratch.votes.push(Vote {
                        p: *p,
                        weight: share * z * z,
                    });
                }
            }
            *o = mode(&scratch.votes, 3).map(|(mut p, density)| {
                let [x, y, z] = self.offset(k, body.turn_deg);
                p += nalgebra::Vector3::new(x, y, z);
                Proposal { p, density }
            });
        }
        out
    }

    /// [`Forest::joints`] by the leaves' votes: each pixel's leaves put their joints where
    /// training found them from pixels like it, and each joint is the densest mode of its
    /// votes (weighted by the vote's share and the pixel's depth squared).
    fn voted(
        &self,
        body: &Body<'_>,
        rows: (usize, usize),
        columns: (usize, usize),
        stride: usize,
        point: impl Fn(usize, usize, f64) -> Point3<f64>,
        scratch: &mut Scratch,
    ) -> [Option<Proposal>; PARTS] {
        scratch.cast.clear();
        let per = 1.0 / (255.0 * self.trees.len() as f32);
        'pixels: for v in (rows.0..=rows.1.min(body.height - 1)).step_by(stride.max(1)) {
            for u in (columns.0..=columns.1.min(body.width - 1)).step_by(stride.max(1)) {
                let d = body.at(u, v);
                if d == 0 {
                    continue;
                }
                if scratch.cast.len() + self.trees.len() * LEAF_VOTES > CAST {
                    break 'pixels;
                }
                let p = point(u, v, f64::from(d));
                let p = Point3::new(p.x as f32, p.y as f32, p.z as f32);
                let z = p.z / 1000.0;
                let scale = body.scale(u, v);
                for t in self.trees.iter().filter(|t| !t.votes.is_empty()) {
                    for leaf in &t.votes[t.leaf(body, u, v, scale)] {
                        if leaf.weight == 0 {
                            continue;
                        }
                        let o = leaf.offset_mm.map(f32::from);
                        let vote = Vote {
                            p: p + nalgebra::Vector3::new(o[0], o[1], o[2]),
                            weight: f32::from(leaf.weight) * per * z * z,
                        };
                        scratch.cast.push((leaf.part, vote));
                    }
                }
            }
        }
        let mut out = [None; PARTS];
        for (k, o) in out.iter_mut().enumerate() {
            scratch.votes.clear();
            let theirs = scratch
                .cast
                .iter()
                .filter(|(part, _)| usize::from(*part) == k);
            scratch.votes.extend(theirs.map(|(_, v)| *v));
            *o = mode(&scratch.votes, 3).map(|(p, density)| Proposal { p, density });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A person-sized board 2 m away, its top half part 0 and its bottom half part 1, with a
    /// step in depth between the halves (the top 20 cm nearer): a depth feature tells them.
    fn board() -> Image {
        let (w, h) = (64, 48);
        let mut depth = vec![0u16; w * h];
        let mut pixels = Vec::new();
        for y in 8..40 {
            for x in 24..40 {
                let top = y < 24;
                depth[y * w + x] = if top { 1800 } else { 2000 };
                pixels.push((x as u16, y as u16, u8::from(!top)));
            }
        }
        Image {
            depth,
            window: Window::whole(w),
            width: w,
            height: h,
            fx: 72.0,
            pixels,
        }
    }

    fn growth() -> Growth {
        Growth {
            trees: 2,
            depth: 6,
            min_samples: 4,
            features: 40,
            thresholds: 10,
            pixels_per_image: 200,
            seed: 3,
            threads: 1,
        }
    }

    #[test]
    fn a_grown_forest_tells_the_parts_it_was_shown_and_is_the_same_grown_again() {
        let images = [board()];
        let forest = grow(&images, &growth(), |_| {});
        let body = images[0].body();
        let mut shares = [0u16; PARTS];
        let mut right = 0;
        for &(x, y, part) in &images[0].pixels {
            forest.classify(&body, usize::from(x), usize::from(y), &mut shares);
            let best = (0..PARTS).max_by_key(|&k| shares[k]).unwrap();
            right += usize::from(best == usize::from(part));
        }
        assert!(
            right as f64 >= 0.95 * images[0].pixels.len() as f64,
            "{right} of {} pixels told right",
            images[0].pixels.len()
        );
        assert_eq!(
            grow(&images, &growth(), |_| {}),
            forest,
            "the same seed grows the same"
        );
    }

    #[test]
    fn an_image_cut_to_its_person_grows_and_reads_as_the_whole_frame() {
        let whole = board();
        let window = Window {
            left: 24,
            top: 8,
            width: 16,
        };
        let depth = (8..40)
            .flat_map(|y| (24..40).map(move |x| (x, y)))
            .map(|(x, y)| whole.depth[y * whole.width + x])
            .collect();
        let cut = Image {
            depth,
            window,
            pixels: whole.pixels.clone(),
            ..board()
        };
        let forest = grow(std::slice::from_ref(&whole), &growth(), |_| {});
        assert_eq!(grow(std::slice::from_ref(&cut), &growth(), |_| {}), forest);
        // Every pixel of the frame, the person's and off them, reads the same depth.
        let (a, b) = (whole.body(), cut.body());
        for y in 0..whole.height + 2 {
            for x in 0..whole.width + 2 {
                assert_eq!(a.at(x, y), b.at(x, y), "({x}, {y})");
            }
        }
        // A feature that reaches off the window reads the background, as off the person.
        let (mut sa, mut sb) = ([0u16; PARTS], [0u16; PARTS]);
        for &(x, y, _) in &whole.pixels {
            forest.classify(&a, usize::from(x), usize::from(y), &mut sa);
            forest.classify(&b, usize::from(x), usize::from(y), &mut sb);
            assert_eq!(sa, sb);
        }
    }

    #[test]
    fn a_model_file_reads_back_as_written_and_a_damaged_one_is_refused_with_what_is_wrong() {
        let mut forest = grow(&[board()], &growth(), |_| {});
        forest.offset_mm[1][3] = [1.5, -2.0, 42.5];
        let bytes = forest.to_bytes();
        assert_eq!(Forest::from_bytes(&bytes).unwrap(), forest);
        // Cut off anywhere: an error, never a panic.
        for n in 0..bytes.len() {
            assert!(Forest::from_bytes(&bytes[..n]).is_err(), "cut at {n} read");
        }
        let mut wrong = bytes.clone();
        wrong[0] = b'X';
        assert!(Forest::from_bytes(&wrong).unwrap_err().contains("RMFOREST"));
        let mut late = bytes.clone();
        late.push(0);
        assert!(
            Forest::from_bytes(&late)
                .unwrap_err()
                .contains("after the last tree")
        );
        // A split pointing back at itself would walk for ever: refused.
        let mut looped = bytes.clone();
        let first_child = 8 + 12 + 12 * PARTS * TURNS + 8 + 10;
        looped[first_child..first_child + 4].copy_from_slice(&0u32.to_le_bytes());
        assert!(
            Forest::from_bytes(&looped)
                .unwrap_err()
                .contains("points at nothing")
        );
        let mut version = bytes;
        version[8] = 9;
        assert!(
            Forest::from_bytes(&version)
                .unwrap_err()
                .contains("version 9")
        );
    }

    #[test]
    fn offsets_are_read_between_the_turns_measured_and_a_version_1_file_holds_one_set() {
        let mut forest = grow(&[board()], &growth(), |_| {});
        for (t, o) in forest.offset_mm.iter_mut().enumerate() {
            o[2] = [0.0, 10.0 * t as f32, 40.0 + 10.0 * t as f32];
        }
        assert_eq!(forest.offset(2, 0.0), [0.0, 20.0, 60.0]);
        // Halfway from 0 to 22.5 degrees, halfway between their offsets.
        assert_eq!(forest.offset(2, 11.25), [0.0, 25.0, 65.0]);
        assert_eq!(forest.offset(2, -33.75), [0.0, 5.0, 45.0]);
        // Turned past the last turn measured: its offsets.
        assert_eq!(forest.offset(2, 80.0), [0.0, 40.0, 80.0]);
        assert_eq!(forest.offset(2, -80.0), [0.0, 0.0, 40.0]);
        // Version 1: the same, with the first turn's offsets alone, taken for every turn.
        let v2 = forest.written(2);
        let set = 12 * PARTS;
        let mut v1 = v2[..20 + set].to_vec();
        v1[8..12].copy_from_slice(&1u32.to_le_bytes());
        v1.extend_from_slice(&v2[20 + set * TURNS..]);
        let old = Forest::from_bytes(&v1).unwrap();
        assert_eq!(old.trees, forest.trees);
        for t in 0..TURNS {
            assert_eq!(old.offset_mm[t], forest.offset_mm[0], "turn {t}");
        }
        // Version 2: every turn's offsets, and no votes.
        assert_eq!(Forest::from_bytes(&v2).unwrap(), forest);
        assert!(!forest.votes());
    }

    /// The board's forest, each leaf voting for its own part's joint: the top's 100 mm behind
    /// the pixel, the bottom's 300 mm below it and 50 mm behind.
    fn voting_board() -> Forest {
        let mut forest = grow(&[board()], &growth(), |_| {});
        for t in 0..forest.trees() {
            let votes = forest.trees[t]
                .leaves
                .iter()
                .map(|shares| {
                    let top = shares[0] >= shares[1];
                    let mut v = [LeafVote::default(); LEAF_VOTES];
                    v[0] = LeafVote {
                        part: u8::from(!top),
                        offset_mm: if top { [0, 0, 100] } else { [0, 300, 50] },
                        weight: 200,
                    };
                    v
                })
                .collect();
            forest.set_votes(t, votes);
        }
        forest
    }

    #[test]
    fn the_leaves_votes_put_each_joint_where_they_point_and_read_back_as_written() {
        let forest = voting_board();
        assert!(forest.votes());
        let image = board();
        let body = image.body();
        let point = |u: usize, v: usize, d: f64| {
            Point3::new(
                (u as f64 - 32.0) * d / 72.0,
                (v as f64 - 24.0) * d / 72.0,
                d,
            )
        };
        let mut scratch = Scratch::with_capacity(64 * 48);
        let found = forest.joints(&body, (0, 47), (0, 63), 1, point, &mut scratch);
        let top = found[0].expect("the top's joint");
        let bottom = found[1].expect("the bottom's joint");
        // The top's pixels lie 1800 mm away, 16 rows from y = -400 to -25 mm or so: its joint
        // 100 mm behind them, among them up and down.
        assert!((top.p.z - 1900.0).abs() < 1.0, "{:?}", top.p);
        assert!(top.p.y > -420.0 && top.p.y < 0.0, "{:?}", top.p);
        assert!((bottom.p.z - 2050.0).abs() < 1.0, "{:?}", bottom.p);
        assert!(bottom.p.y > 300.0, "{:?}", bottom.p);
        assert!(found[2..].iter().all(Option::is_none), "no votes, no joint");
        assert_eq!(Forest::from_bytes(&forest.to_bytes()).unwrap(), forest);
    }

    #[test]
    fn a_leaf_voting_for_a_part_there_is_not_is_refused() {
        let mut forest = voting_board();
        let mut votes = forest.trees[0].votes.clone();
        votes[0][0].part = 99;
        forest.set_votes(0, votes);
        let err = Forest::from_bytes(&forest.to_bytes()).unwrap_err();
        assert!(err.contains("votes for part 99"), "{err}");
    }

    #[test]
    fn the_mode_is_the_densest_cluster_not_the_mean_of_two() {
        let mut votes = Vec::new();
        // A dense cluster of 30 at x = 0 and a looser one of 12 at x = 400 mm.
        for k in 0..30 {
            votes.push(Vote {
                p: Point3::new((k % 5) as f32 * 4.0, (k / 5) as f32 * 4.0, 2000.0),
                weight: 1.0,
            });
        }
        for k in 0..12 {
            votes.push(Vote {
                p: Point3::new(400.0 + (k % 4) as f32 * 10.0, (k / 4) as f32 * 10.0, 2000.0),
                weight: 1.0,
            });
        }
        let (m, density) = mode(&votes, 3).unwrap();
        assert!(m.x < 20.0 && m.y < 25.0, "{m}");
        assert!(density > 12.0, "{density}");
        assert!(mode(&[], 3).is_none());
    }
}
