//! `rigmap track-train`: grows the body-part forest of rigmap's tracker
//! ([`crate::track::forest`]) from synthetic takes.
//!
//! # Format
//!
//! `rigmap track-train TAKE.rdepth|DIR ... --out MODEL.rmf [--trees N] [--depth N]
//! [--every N] [--pixels N] [--features N] [--thresholds N] [--min-samples N] [--seed N]
//! [--threads N]`
//!
//! Every `--every`th frame of each take `rigmap synth` made (with its truth and labels) is one
//! image per person in it: their depth alone, as rigmap's segmentation gives it (the person it
//! finds who holds most of their true pixels: the forest learns from what it will be given),
//! each pixel the part of the nite joint nearest it. Each tree is grown on `--pixels` pixels drawn
//! from every image; then, on the images, how far each part's joint lies behind its mode (the
//! median over them, per turn of the body), and each leaf's votes for the joints near its pixels
//! (see [`crate::track::forest`]). The model is written to `--out`, and its SHA-256 printed. The
//! same takes and options give the same bytes. `--trees-from MODEL.rmf` keeps that model's trees
//! and measures the rest again (4 minutes on the shipped model's takes, where growing takes 11).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use nalgebra::Point3;
use sha2::Digest;

use crate::depth::DepthFrame;
use crate::depth::paced::Frames;
use crate::depth::rdepth::Reader;
use crate::skeleton::Profile;
use crate::track::Tracker as _;
use crate::track::extrema::Extrema;
use crate::track::forest::{self, Forest, Growth, Image, PARTS, Window};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Synthetic takes (`rigmap synth`), or folders of them (their `.rdepth` files).
    #[arg(required = true)]
    pub takes: Vec<PathBuf>,
    /// The model file to write.
    #[arg(long, value_name = "MODEL.rmf")]
    pub out: PathBuf,
    #[arg(long, default_value_t = 3, value_name = "N")]
    pub trees: usize,
    /// The trees' greatest depth.
    #[arg(long, default_value_t = 20, value_name = "N")]
    pub depth: usize,
    /// Take every Nth frame of each take.
    #[arg(long, default_value_t = 4, value_name = "N")]
    pub every: usize,
    /// Pixels drawn per image for each tree.
    #[arg(long, default_value_t = 300, value_name = "N")]
    pub pixels: usize,
    /// Random features tried per node.
    #[arg(long, default_value_t = 200, value_name = "N")]
    pub features: usize,
    /// Thresholds tried per feature.
    #[arg(long, default_value_t = 20, value_name = "N")]
    pub thresholds: usize,
    /// A node with fewer training pixels than this is a leaf.
    #[arg(long, default_value_t = 20, value_name = "N")]
    pub min_samples: usize,
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub seed: u64,
    /// Threads that try a node's features.
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub threads: usize,
    /// Keep this model's trees and measure only the offsets on the takes (the growing options
    /// are then not used).
    #[arg(long, value_name = "MODEL.rmf")]
    pub trees_from: Option<PathBuf>,
}

/// The takes named: files as they are, folders' `.rdepth` files in name order.
fn takes(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut inside: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|e| e == "rdepth"))
                .collect();
            inside.sort();
            out.extend(inside);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// One image to train on, its true joints (sensor mm), and how its pixels unproject.
struct Example {
    image: Image,
    joints: [Point3<f64>; PARTS],
    take: usize,
    /// How the tracker reads the person's turn (`Extrema::turn_deg`).
    turn_deg: f32,
}

/// Each person of every `every`th frame of `path` with truth.
fn read(
    path: &Path,
    every: usize,
    take: usize,
    out: &mut Vec<Example>,
) -> Result<crate::depth::DepthInfo> {
    let mut reader = Reader::open(path)?;
    if !reader.has_truth() {
        bail!(
            "{}: no truth in it (train on takes `rigmap synth` made)",
            path.display()
        );
    }
    let info = reader.info().clone();
    let names: Vec<&str> = Profile::Nite
        .skeleton()
        .joints
        .iter()
        .map(|j| j.name)
        .collect();
    let (w, h) = (usize::from(info.width), usize::from(info.height));
    let mut frame = DepthFrame::new(info.width, info.height);
    // The tracker's own segmentation over every frame (its floor and background learn from
    // them all): the forest learns from the pixels it will be given.
    let mut tracker = Extrema::default();
    let mut users = Vec::new();
    let mut k = 0usize;
    while reader.next_frame(&mut frame)? {
        k += 1;
        tracker.track(&info, &frame, &mut users);
        if (k - 1) % every.max(1) != 0 {
            continue;
        }
        let (people, segmented) = tracker.people();
        let Some(truth) = reader.truth() else {
            continue;
        };
        for user in &truth.users {
            let Some(nite) = user.joints.get("nite") else {
                continue;
            };
            let mut joints = [Point3::origin(); PARTS];
            if names.len() != PARTS
                || !names.iter().zip(&mut joints).all(|(n, j)| {
                    nite.get(*n)
                        .map(|p| *j = Point3::new(p[0], p[1], p[2]))
                        .is_some()
                })
            {
                continue;
            }
            // The person segmented who holds most of this user's pixels.
            let truth_labels = reader.labels();
            let Some((label, id)) = people
                .iter()
                .map(|p| {
                    let shared = segmented
                        .iter()
                        .zip(truth_labels)
                        .filter(|&(&s, &t)| s == p.label && t == user.id)
                        .count();
                    (shared, p.label, p.id)
                })
                .filter(|&(shared, _, _)| shared > 0)
                .max()
                .map(|(_, label, id)| (label, id))
            else {
                continue;
            };
            let turn_deg = tracker.turn_deg(id).unwrap_or(0.0);
            // The image holds the person's box alone: the trainer keeps tens of thousands.
            let theirs = |i: usize| segmented[i] == label && frame.depth_mm[i] != 0;
            let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
            for i in (0..w * h).filter(|&i| theirs(i)) {
                let (x, y) = (i % w, i / w);
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            }
            if x0 > x1 {
                continue;
            }
            let window = Window {
                left: x0,
                top: y0,
                width: x1 - x0 + 1,
            };
            let mut depth = vec![0u16; window.width * (y1 - y0 + 1)];
            let mut pixels = Vec::new();
            for (i, &d) in frame.depth_mm.iter().enumerate() {
                if !theirs(i) {
                    continue;
                }
                depth[(i / w - y0) * window.width + i % w - x0] = d;
                let p = info.point((i % w) as f64, (i / w) as f64, f64::from(d));
                let part = joints
                    .iter()
                    .enumerate()
                    .min_by(|a, b| (a.1 - p).norm().total_cmp(&(b.1 - p).norm()))
                    .map_or(0, |(k, _)| k);
                pixels.push(((i % w) as u16, (i / w) as u16, part as u8));
            }
            if pixels.len() < 50 {
                continue;
            }
            out.push(Example {
                image: Image {
                    depth,
                    window,
                    width: w,
                    height: h,
                    fx: info.intrinsics.fx as f32,
                    pixels,
                },
                joints,
                take,
                turn_deg,
            });
        }
    }
    Ok(info)
}

pub fn run(args: &Args) -> Result<()> {
    let files = takes(&args.takes)?;
    if files.is_empty() {
        bail!("no takes to train on in {:?}", args.takes);
    }
    let start = Instant::now();
    let mut examples = Vec::new();
    let mut infos = Vec::new();
    for (k, f) in files.iter().enumerate() {
        infos.push(read(f, args.every, k, &mut examples)?);
    }
    let pixels: usize = examples.iter().map(|e| e.image.pixels.len()).sum();
    eprintln!(
        "track-train: {} images of {} takes, {pixels} pixels, read in {:.0} s",
        examples.len(),
        files.len(),
        start.elapsed().as_secs_f64()
    );
    let growth = Growth {
        trees: args.trees,
        depth: args.depth,
        min_samples: args.min_samples,
        features: args.features,
        thresholds: args.thresholds,
        pixels_per_image: args.pixels,
        seed: args.seed,
        threads: args.threads,
    };
    let (examples, images): (Vec<_>, Vec<_>) = examples
        .into_iter()
        .map(|e| ((e.joints, e.take, e.turn_deg), e.image))
        .unzip();
    let grown = Instant::now();
    let mut forest = match &args.trees_from {
        Some(path) => {
            let bytes =
                std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
            Forest::from_bytes(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?
        }
        None => forest::grow(&images, &growth, |t| {
            eprintln!(
                "track-train: tree {} grown, {:.0} s",
                t + 1,
                grown.elapsed().as_secs_f64()
            );
        }),
    };
    learn_behind(&mut forest, &images, &examples, &infos);
    let voting = Instant::now();
    learn_votes(&mut forest, &images, &examples, &infos, args.seed);
    eprintln!(
        "track-train: the leaves' votes measured in {:.0} s",
        voting.elapsed().as_secs_f64()
    );
    let bytes = forest.to_bytes();
    std::fs::write(&args.out, &bytes).with_context(|| format!("writing {}", args.out.display()))?;
    let digest = hex::encode(sha2::Sha256::digest(&bytes));
    println!(
        "track-train: {} ({} trees, {:.1} MB) in {:.0} s, sha256 {digest}",
        args.out.display(),
        forest.trees(),
        bytes.len() as f64 / 1e6,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The fewest images a turn's offsets are measured on; a turn seen in fewer takes the median
/// over every turn.
const TURN_IMAGES: usize = 20;

/// Where each joint lies from its part's mode (mostly behind it), per turn of the body: the
/// median over every fourth image whose turn is nearest that one, per axis.
fn learn_behind(
    forest: &mut Forest,
    images: &[Image],
    examples: &[([Point3<f64>; PARTS], usize, f32)],
    infos: &[crate::depth::DepthInfo],
) {
    // Per part, each image's offset and the turn nearest its own.
    let mut behind: Vec<Vec<([f32; 3], usize)>> = vec![Vec::new(); PARTS];
    let mut scratch = forest::Scratch::default();
    // The modes alone: the offsets are what is measured here (from the parts' modes, not from
    // the votes of a model measured before).
    forest.offset_mm = [[[0.0; 3]; PARTS]; forest::TURNS];
    forest.drop_votes();
    for (image, (joints, take, turn)) in images.iter().zip(examples).step_by(4) {
        let info = &infos[*take];
        let body = image.body();
        let rows = (0, image.height - 1);
        let columns = (0, image.width - 1);
        let point = |u: usize, v: usize, d: f64| info.point(u as f64, v as f64, d);
        let found = forest.joints(&body, rows, columns, 1, point, &mut scratch);
        let nearest = (0..forest::TURNS)
            .min_by(|&a, &b| {
                let d = |t: usize| (forest::TURNS_DEG[t] - turn).abs();
                d(a).total_cmp(&d(b))
            })
            .unwrap_or(0);
        for (k, p) in found.iter().enumerate() {
            if let Some(p) = p {
                let t = joints[k].map(|c| c as f32);
                behind[k].push(([t.x - p.p.x, t.y - p.p.y, t.z - p.p.z], nearest));
            }
        }
    }
    for (k, v) in behind.iter().enumerate() {
        let all = median(v.iter().map(|x| x.0));
        for t in 0..forest::TURNS {
            let seen = v.iter().filter(|x| x.1 == t);
            forest.offset_mm[t][k] = if seen.clone().count() < TURN_IMAGES {
                all
            } else {
                median(seen.map(|x| x.0))
            };
        }
    }
}

/// The median of `offsets`, per axis (0 where there are none).
fn median(offsets: impl Iterator<Item = [f32; 3]> + Clone) -> [f32; 3] {
    [0, 1, 2].map(|axis| {
        let mut a: Vec<f32> = offsets.clone().map(|o| o[axis]).collect();
        a.sort_by(f32::total_cmp);
        a.get(a.len() / 2).copied().unwrap_or(0.0)
    })
}

/// A leaf votes for the joints its training pixels lie within this of (Girshick et al.'s λ).
/// On the validation takes (with the pixels below), 58.9% of the joints within 10 cm; 20 cm for
/// every joint but the elbows and hands (neck 87% to 94%, hands 43% to 39%) 58.7%. With 400
/// pixels from every other image: 30 cm 58.3%, 20 cm 58.2%, 50 cm 56.4%.
const VOTE_REACH_MM: f64 = 300.0;
/// Pixels drawn from each image the leaves' votes are measured on (400 from every other image:
/// 58.3% on the validation takes, this: 58.9%).
const VOTE_PIXELS: usize = 1500;
/// A leaf votes for a joint at least this many of its pixels lie near.
const VOTE_FEWEST: usize = 4;
/// The offsets a leaf's vote is the mode of, at most (evenly drawn from those it has).
const VOTE_MODE_OF: usize = 256;

/// A training pixel near a joint: its leaf in the tree measured, the joint's part, and where
/// the joint lies from it (mm).
type Near = (u32, u8, [f32; 3]);

/// Each leaf's votes: for the [`forest::LEAF_VOTES`] joints most of its pixels lie within
/// [`VOTE_REACH_MM`] of, the mode of where the joint lies from them and the share of the leaf's
/// pixels that near. Measured on [`VOTE_PIXELS`] drawn from every image, the same pixels for
/// every tree, one tree at a time (a tree's pixels near joints are a few GB).
fn learn_votes(
    forest: &mut Forest,
    images: &[Image],
    examples: &[([Point3<f64>; PARTS], usize, f32)],
    infos: &[crate::depth::DepthInfo],
    seed: u64,
) {
    for t in 0..forest.trees() {
        let votes = tree_votes(forest, t, images, examples, infos, seed);
        forest.set_votes(t, votes);
    }
}

/// Tree `t`'s leaves' votes ([`learn_votes`]).
fn tree_votes(
    forest: &Forest,
    t: usize,
    images: &[Image],
    examples: &[([Point3<f64>; PARTS], usize, f32)],
    infos: &[crate::depth::DepthInfo],
    seed: u64,
) -> Vec<[forest::LeafVote; forest::LEAF_VOTES]> {
    let mut rng = fastrand::Rng::with_seed(seed);
    // Per leaf, the pixels that reached it; and every (leaf, part, offset).
    let mut reached = vec![0u32; forest.leaves(t)];
    let mut near: Vec<Near> = Vec::new();
    for (image, (joints, take, _)) in images.iter().zip(examples) {
        let info = &infos[*take];
        let body = image.body();
        for _ in 0..VOTE_PIXELS.min(image.pixels.len()) {
            let (x, y, _) = image.pixels[rng.usize(..image.pixels.len())];
            let (x, y) = (usize::from(x), usize::from(y));
            let d = f64::from(body.at(x, y));
            let p = info.point(x as f64, y as f64, d);
            let leaf = forest.leaf_of(t, &body, x, y);
            reached[leaf] += 1;
            for (k, j) in joints.iter().enumerate() {
                let o = j - p;
                if o.norm() < VOTE_REACH_MM {
                    let o = [o.x as f32, o.y as f32, o.z as f32];
                    near.push((leaf as u32, k as u8, o));
                }
            }
        }
    }
    near.sort_by_key(|&(leaf, k, _)| (leaf, k));
    let mut votes = vec![[forest::LeafVote::default(); forest::LEAF_VOTES]; forest.leaves(t)];
    // Per leaf, its parts' offsets in a run each.
    for leaf in near.chunk_by(|a, b| a.0 == b.0) {
        let l = leaf[0].0 as usize;
        let mut parts: Vec<&[Near]> = leaf.chunk_by(|a, b| a.1 == b.1).collect();
        parts.sort_by_key(|p| std::cmp::Reverse(p.len()));
        for (slot, part) in parts.iter().take(forest::LEAF_VOTES).enumerate() {
            if part.len() < VOTE_FEWEST {
                continue;
            }
            let step = part.len().div_ceil(VOTE_MODE_OF);
            let offsets: Vec<forest::Vote> = part
                .iter()
                .step_by(step)
                .map(|&(_, _, o)| forest::Vote {
                    p: Point3::new(o[0], o[1], o[2]),
                    weight: 1.0,
                })
                .collect();
            let Some((m, _)) = forest::mode(&offsets, 3) else {
                continue;
            };
            let share = part.len() as f64 / f64::from(reached[l].max(1));
            votes[l][slot] = forest::LeafVote {
                part: part[0].1,
                offset_mm: [m.x, m.y, m.z].map(|c| c.round() as i16),
                weight: (255.0 * share).round().clamp(1.0, 255.0) as u8,
            };
        }
    }
    votes
}
