//! `rigmap synth`: a synthetic Kinect v1 recording with ground truth.
//!
//! # Format
//!
//! `rigmap synth --body B.glb --motion M.bvh [--distance 2.5] [--yaw 0]
//! [--resolution 640x480|320x240] [--seed N] [--second-body B2.glb --second-motion M2.bvh
//! [--second-crosses]] [--start S] [--frames N] [--vary DEG] [--bend DEG]
//! [--shape PCT [--shape-seed N]]
//! --out take.rdepth`
//!
//! Poses the skinned glTF body by the BVH clip (rigmap's mapping and match-mode retargeting),
//! places it `--distance` metres before a simulated Kinect v1, turned by `--yaw` degrees, in a
//! room with a table, and writes what the sensor would see, with its range, shadows, dropouts,
//! disparity quantisation and noise ([`crate::synth`]), as a depth recording: every frame with
//! its label plane and the truth, each person's kinect-v1 and nite joints in sensor
//! millimetres. `--seed` fixes the noise (and `--vary`'s swings). `--vary` makes new poses for
//! training: each limb swings up to that many degrees off the clip's ([`crate::synth::vary`]);
//! `--bend` bends the trunk forward at the hips, up to that many ([`crate::synth::bend`]).
//! `--shape` makes new bodies for training: the limbs, spine and neck longer or shorter and
//! thicker or thinner ([`crate::synth::shape`]).
//! Prints what it made and how fast.

use std::path::PathBuf;

use anyhow::{Result, bail};

use crate::synth::{Person, SynthSettings, synth};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A skinned glTF body (.glb or .gltf).
    #[arg(long, value_name = "B.glb")]
    pub body: PathBuf,
    /// The BVH clip that poses it.
    #[arg(long, value_name = "M.bvh")]
    pub motion: PathBuf,
    /// Metres from the sensor to the body.
    #[arg(long, default_value_t = 2.5, value_name = "M")]
    pub distance: f64,
    /// Degrees the body is turned to its left (negative: its right).
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "DEG",
        allow_negative_numbers = true
    )]
    pub yaw: f64,
    /// 640x480 or 320x240.
    #[arg(long, default_value = "640x480", value_name = "WxH")]
    pub resolution: String,
    /// The noise's seed.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub seed: u64,
    /// A second person's body.
    #[arg(long, value_name = "B2.glb", requires = "second_motion")]
    pub second_body: Option<PathBuf>,
    /// The second person's clip.
    #[arg(long, value_name = "M2.bvh", requires = "second_body")]
    pub second_motion: Option<PathBuf>,
    /// The second person walks across the room behind the first (from the sensor's left to its
    /// right, passing behind them halfway through) instead of standing beside them.
    #[arg(long, requires = "second_body")]
    pub second_crosses: bool,
    /// New poses, for training: each limb swings up to this many degrees off the clip's pose,
    /// slowly, about an axis drawn by `--seed` (0: the clip as it is).
    #[arg(long, default_value_t = 0.0, value_name = "DEG")]
    pub vary: f64,
    /// New poses, for training: the trunk bends forward at the hips, slowly, between upright
    /// and this many degrees (0: the clip as it is).
    #[arg(long, default_value_t = 0.0, value_name = "DEG")]
    pub bend: f64,
    /// A new body, for training: the first person's limbs, spine and neck each up to this
    /// many percent longer or shorter, their girth up to twice as many, drawn by `--seed`, the
    /// same on both sides (0: the body as it is).
    #[arg(long, default_value_t = 0.0, value_name = "PCT")]
    pub shape: f64,
    /// The seed `--shape` draws the body's shape by (`--seed` by default), so that takes
    /// with the same noise and swings can each have a body of their own.
    #[arg(long, value_name = "N", requires = "shape")]
    pub shape_seed: Option<u64>,
    /// Where in the clips the take begins, seconds from their first frame (by default the
    /// first frame, or the next where the first is a calibration pose, as CMU's T-pose frame
    /// is).
    #[arg(long, value_name = "S")]
    pub start: Option<f64>,
    /// At most this many frames (the whole clip by default, at 30 a second).
    #[arg(long, value_name = "N")]
    pub frames: Option<usize>,
    /// The recording to write.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

pub fn run(args: &Args) -> Result<()> {
    let (width, height) = match args.resolution.as_str() {
        "640x480" => (640, 480),
        "320x240" => (320, 240),
        other => bail!("--resolution {other}: expected 640x480 or 320x240"),
    };
    if !(0.5..=4.5).contains(&args.distance) {
        bail!(
            "--distance {}: a Kinect v1 sees from 0.5 to 4.5 m",
            args.distance
        );
    }
    if !args.yaw.is_finite() {
        bail!("--yaw {}: expected degrees", args.yaw);
    }
    if !(0.0..=90.0).contains(&args.vary) {
        bail!("--vary {}: expected 0 to 90 degrees", args.vary);
    }
    if !(0.0..=90.0).contains(&args.bend) {
        bail!("--bend {}: expected 0 to 90 degrees", args.bend);
    }
    if !(0.0..=30.0).contains(&args.shape) {
        bail!("--shape {}: expected 0 to 30 percent", args.shape);
    }
    if args.start.is_some_and(|s| !(s.is_finite() && s >= 0.0)) {
        bail!(
            "--start {}: expected seconds from the clip's first frame",
            args.start.unwrap_or(0.0)
        );
    }
    let settings = SynthSettings {
        person: Person {
            body: args.body.clone(),
            motion: args.motion.clone(),
        },
        second: args
            .second_body
            .clone()
            .zip(args.second_motion.clone())
            .map(|(body, motion)| Person { body, motion }),
        second_crosses: args.second_crosses,
        distance_m: args.distance,
        yaw_deg: args.yaw,
        width,
        height,
        seed: args.seed,
        max_frames: args.frames,
        vary_deg: args.vary,
        bend_deg: args.bend,
        shape_pct: args.shape,
        shape_seed: args.shape_seed,
        start_s: args.start,
        ..SynthSettings::default()
    };
    let r = synth(&settings, &args.out)?;
    eprintln!(
        "synth: {} frames {width}x{height} to {} ({:.1} MB, {:.0} MB per minute) in {:.1} s, {:.0} frames/s rendered",
        r.frames,
        args.out.display(),
        r.bytes as f64 / 1e6,
        r.bytes as f64 / 1e6 * 60.0 * 30.0 / r.frames.max(1) as f64,
        r.seconds,
        r.frames as f64 / r.render_s.max(1e-9)
    );
    Ok(())
}
