//! `rigmap retarget`: drive an armature with a motion file and print the poses.
//!
//! # Format
//!
//! `rigmap retarget --motion FILE --armature FILE [--skeleton PROFILE] [--config FILE]
//! [--mode transfer|match] [--jsonl]`
//!
//! The motion is a BVH file (read as kinect-v1) or a Kinect v2 CSV capture (kinect-v2); the
//! armature a `.toml`, `.gltf` or `.glb`; the config supplies `[mapping]` and `[retarget]`
//! (its own armature is replaced by `--armature`). With `--jsonl`, one JSON line per frame:
//!
//! ```text
//! {"t": 0.0083, "bones": {"<bone>": {"rotation": [w, x, y, z], "euler_deg": [x, y, z],
//!                                    "head": [x, y, z], "tail": [x, y, z]}, ...}}
//! ```
//!
//! for every armature bone: `rotation` is the bone's local rotation from its rest pose in its
//! own frame (Blender's pose-bone quaternion), `euler_deg` the same in the bone's Euler order
//! (`[x, y, z]` degrees), `head` and `tail` its posed world positions in the armature's own
//! space (rigmap's axes: +Y up, +Z front, +X the character's left; metres), and `t` the
//! frame's time in seconds. Without `--jsonl`, a summary per driven bone: the range each
//! Euler angle covered (what `remap_deg` wants) and how far the bone's direction was from its
//! human bone's direction in the input (near zero in match mode without filtering; the
//! position filter's lag shows here).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use serde::Serialize;

use super::map::parse_profile;
use crate::config::{Config, Overrides};
use crate::mapping;
use crate::retarget::{Mode, Plan, Pose, Retargeter};
use crate::skeleton::Profile;
use crate::source::read_take;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The performance: a .bvh file or a Kinect v2 .csv capture.
    #[arg(long, value_name = "FILE")]
    pub motion: PathBuf,
    /// The armature to drive (.toml, .gltf, .glb); default: the config's.
    #[arg(long, value_name = "FILE")]
    pub armature: Option<PathBuf>,
    /// Play the motion as this profile's frames (a BVH is kinect-v1, a Kinect v2 CSV
    /// kinect-v2; both play as nite, NiTE's and OSCeleton's).
    #[arg(long, value_parser = parse_profile)]
    pub skeleton: Option<Profile>,
    /// A rigmap config for [mapping] and [retarget].
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// transfer (rotation from rest: puppets) or match (directions: human rigs).
    #[arg(long, value_parser = parse_mode)]
    pub mode: Option<Mode>,
    /// Print one JSON line per frame.
    #[arg(long)]
    pub jsonl: bool,
}

fn parse_mode(s: &str) -> Result<Mode, String> {
    Mode::from_name(s).ok_or_else(|| format!("unknown mode {s:?} (expected transfer or match)"))
}

#[derive(Serialize)]
struct BoneLine {
    rotation: [f64; 4],
    euler_deg: [f64; 3],
    head: [f64; 3],
    tail: [f64; 3],
}

#[derive(Serialize)]
struct Line {
    t: f64,
    bones: serde_json::Map<String, serde_json::Value>,
}

fn round(v: f64) -> f64 {
    (v * 1e6).round() / 1e6 + 0.0
}

fn line(pose: &Pose, names: &[String]) -> Result<String> {
    let mut bones = serde_json::Map::new();
    for (b, name) in pose.bones.iter().zip(names) {
        let q = b.rotation.into_inner();
        let v = BoneLine {
            rotation: [q.w, q.i, q.j, q.k].map(round),
            euler_deg: b.euler_deg.map(round),
            head: [b.head.x, b.head.y, b.head.z].map(round),
            tail: [b.tail.x, b.tail.y, b.tail.z].map(round),
        };
        bones.insert(name.clone(), serde_json::to_value(v)?);
    }
    Ok(serde_json::to_string(&Line {
        t: round(pose.time_s),
        bones,
    })?)
}

pub fn run(args: &Args) -> Result<()> {
    let mut motion = read_take(&args.motion)?;
    // Another profile: the motion as that profile's tracker would give it, where it converts.
    if let Some(p) = args.skeleton {
        motion
            .play_as(p)
            .with_context(|| format!("--skeleton {p}"))?;
    }
    let overrides = Overrides {
        profile: Some(motion.profile),
        armature: args.armature.clone(),
        ..Overrides::default()
    };
    let config = match (&args.config, &args.armature) {
        (Some(c), _) => Config::load(c, &overrides)?,
        (None, Some(a)) => Config::load(
            a,
            &Overrides {
                armature: None,
                ..overrides
            },
        )?,
        (None, None) => bail!("give --armature FILE, or --config FILE with an [armature]"),
    };
    let m = mapping::map(
        &config.armature,
        motion.profile.skeleton(),
        &config.mapping,
        &config.choices,
    );
    let mut settings = config.retarget.clone();
    if let Some(mode) = args.mode {
        settings.mode = mode;
    }
    let plan = Plan::new(&config.armature, &m, &settings, &config.bone_options);
    let names = plan.names.clone();
    let mut r = Retargeter::new(plan);
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let n = names.len();
    let mut lo = vec![[f64::INFINITY; 3]; n];
    let mut hi = vec![[f64::NEG_INFINITY; 3]; n];
    let mut errors: Vec<Vec<f64>> = vec![Vec::new(); n];
    let human_of: Vec<Option<usize>> = (0..n).map(|i| r.plan().human_of(i)).collect();
    for frame in &motion.frames {
        r.step(frame);
        let pose = r.pose();
        if args.jsonl {
            writeln!(out, "{}", line(pose, &names)?).context("writing the poses")?;
            continue;
        }
        for (i, b) in pose.bones.iter().enumerate() {
            let Some(h) = human_of[i] else { continue };
            for k in 0..3 {
                lo[i][k] = lo[i][k].min(b.euler_deg[k]);
                hi[i][k] = hi[i][k].max(b.euler_deg[k]);
            }
            // Against the input joints as they came, before holding and filtering.
            let hb = &motion.profile.skeleton().bones[h];
            let (a, z) = (frame.joints[hb.head], frame.joints[hb.tail]);
            let want = z.position - a.position;
            if a.confidence >= settings.tracker.confidence_min
                && z.confidence >= settings.tracker.confidence_min
                && want.norm() > 1e-9
            {
                errors[i].push(want.angle(&(b.tail - b.head)).to_degrees());
            }
        }
    }
    if args.jsonl {
        return out.flush().context("writing the poses");
    }
    writeln!(
        out,
        "{} frames of {} ({}) → {} in {} mode",
        motion.frames.len(),
        args.motion.display(),
        motion.profile,
        config.armature.name,
        settings.mode.name()
    )?;
    writeln!(
        out,
        "{:<24} {:<14} {:>16} {:>16} {:>16}   direction vs performer",
        "bone", "human bone", "x range °", "y range °", "z range °"
    )?;
    for i in 0..n {
        let Some(h) = human_of[i] else { continue };
        let e = &mut errors[i];
        e.sort_by(f64::total_cmp);
        let pct = |p: f64| {
            e.get(((e.len() as f64 - 1.0) * p).round() as usize)
                .copied()
                .unwrap_or(f64::NAN)
        };
        let range = |k: usize| format!("{:.1}..{:.1}", lo[i][k], hi[i][k]);
        writeln!(
            out,
            "{:<24} {:<14} {:>16} {:>16} {:>16}   median {:.2}°, p95 {:.2}°",
            names[i],
            motion.profile.skeleton().bones[h].name,
            range(0),
            range(1),
            range(2),
            pct(0.5),
            pct(0.95)
        )?;
    }
    let mut all: Vec<f64> = errors.concat();
    all.sort_by(f64::total_cmp);
    let pct = |p: f64| {
        all.get(((all.len() as f64 - 1.0) * p).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    writeln!(
        out,
        "all driven bones: direction vs performer median {:.2}°, p95 {:.2}°",
        pct(0.5),
        pct(0.95)
    )?;
    out.flush()?;
    Ok(())
}
