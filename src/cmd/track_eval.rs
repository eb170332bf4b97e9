//! `rigmap track-eval`: how well a tracker finds people in a synthetic take.
//!
//! # Format
//!
//! `rigmap track-eval TAKE.rdepth [--tracker rigmap|extrema|baseline|nite] [--half] [--json]
//! [--png DIR] [--worst-png FILE.png] [--follow first|nearest|ID]`
//!
//! Runs the tracker (`rigmap`, rigmap's own, by default) over every frame of a recording
//! `rigmap synth` made and scores its nite joints against the truth ([`crate::track::eval`]):
//! per joint and overall the fraction within 10 cm, the median and mean error; the fraction of
//! frames the person was found in, of frames with a phantom (a user who is no one), identity
//! swaps, how soon people were found each time they came into view (first, or again after
//! being out of view or hidden), the time per frame.
//! `--json` prints one document, with these keys kept stable for scripts:
//!
//! ```text
//! {"frames": N, "tracker": "...", "recording": "...",
//!  "overall": {"within_10cm": f, "median_mm": x, "mean_mm": x, "bias_mm": [x, y, z], "count": n,
//!              "jitter_mm": x},
//!  "joints": {"head": {"within_10cm": f, "median_mm": x, "mean_mm": x, "bias_mm": [x, y, z],
//!                      "count": n, "jitter_mm": x}, ...},
//!  "in_frame": {...}, "joints_in_frame": {"head": {...}, ...},
//!  "found_fraction": f, "phantom_fraction": f, "id_swaps": n, "acquisitions": n,
//!  "slowest_acquisition_s": x, "acquired_within_half_s": f, "ms_per_frame": x}
//! ```
//!
//! Fractions are in 0..1; a median or mean with no joint found, a share with no joint counted,
//! is `null`. `bias_mm` is the mean
//! of estimate minus truth in the sensor's frame (x to its left, y up, z away), millimetres.
//! `jitter_mm` is how much the estimate shakes: the median distance between its change of
//! speed from frame to frame and the truth's, over joints found three frames in a row.
//! `in_frame` and `joints_in_frame` are the same scores over only the true joints inside the
//! sensor's view (in the picture, within its range): Shotton et al.'s measure does not count
//! a joint outside the picture against a tracker, as the feet and head of someone 1.5 m from
//! a Kinect are. The table's `in view` column is their `within_10cm`.
//!
//! A recording without truth (a real sensor's: a fakenect folder, a `.pcd`, PNGs, an
//! `.rdepth` that `rigmap record` wrote) is measured for steadiness instead. Every user seen:
//! in how many frames, how many in a row at most, in how many they were the one followed, how
//! far away, and per nite bone its median length and the share of their frames it stays within
//! 10% of it. Who is followed is chosen frame by frame by the service's own rule, as `--follow`
//! says (`[source] follow`'s values; `first` by default, as there); the user followed in most
//! frames is reported in full (`--json`: `{"frames", "frames_with_users", "ids", "follow",
//! "followed", "followed_frames", "longest_run", "bones": [[name, median_mm, share], ...],
//! "users": [{"id", "frames", "longest_run", "followed_frames", "distance_m", "bones"}, ...],
//! "ms_per_frame"}`; `followed_frames` at the top is the frames the followed user was seen in).

use std::path::PathBuf;

use anyhow::{Result, bail};

use crate::track::{self, eval};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A depth recording with ground truth (from `rigmap synth`), or any depth file rigmap
    /// reads without it (a real sensor's), whose skeletons are then measured for steadiness.
    pub take: PathBuf,
    /// The tracker to score: rigmap (rigmap's own), extrema, baseline (the simplest), nite.
    #[arg(long, default_value = "rigmap", value_name = "NAME")]
    pub tracker: String,
    /// Track frames 640 columns wide or wider at half their size, as `[source]
    /// tracker_resolution = "half"` does.
    #[arg(long)]
    pub half: bool,
    /// On a recording without truth: whom to follow, as `[source] follow` says (first,
    /// nearest or a user id); every user seen is reported, the followed one's bones in full.
    #[arg(long, default_value = "first", value_name = "RULE")]
    pub follow: crate::source::follow::Follow,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
    /// Write a picture of the frame the tracker did worst on: the true skeletons in white,
    /// the tracker's in red.
    #[arg(long, value_name = "FILE.png")]
    pub worst_png: Option<PathBuf>,
    /// Write the worst frames into this folder, truth (white, over the true people) and estimate
    /// (red, over the people the tracker segmented) side by side.
    #[arg(long, value_name = "DIR")]
    pub png: Option<PathBuf>,
    /// How many worst frames `--png` writes.
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub worst: usize,
}

pub fn run(args: &Args) -> Result<()> {
    if args.tracker == "nite" {
        bail!(
            "--tracker nite: NiTE2 tracks live OpenNI2 devices and .oni recordings, and rigmap's scored takes are .rdepth (with their truth), which NiTE2 cannot read; where NiTE2 is installed, compare it on the same scene live (`rigmap sensor` with [source] tracker = \"nite\", then \"rigmap\"), or score rigmap's trackers here"
        );
    }
    let open = || track::by_name(&args.tracker).map(|t| track::halve::halved_if(args.half, t));
    let Some(mut tracker) = open() else {
        bail!(
            "--tracker {:?}: expected one of {}",
            args.tracker,
            track::NAMES.join(", ")
        );
    };
    let pictures = eval::Pictures {
        worst: args.worst_png.as_deref(),
        dir: args.png.as_deref(),
        count: args.worst,
    };
    let synthetic = args.take.extension().is_some_and(|e| e == "rdepth");
    let r = match synthetic.then(|| eval::evaluate(&args.take, tracker.as_mut(), &pictures)) {
        Some(Ok(r)) => r,
        Some(Err(eval::EvalError::NoTruth(_))) | None => {
            // A recording without truth (a real sensor's): how steady the skeletons are.
            let mut tracker = open().expect("known above");
            return steadiness(args, tracker.as_mut());
        }
        Some(Err(e)) => return Err(e.into()),
    };
    if args.json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    println!(
        "{} on {}: {} frames, found in {:.0}%, a phantom in {:.0}%, {} id swaps, {:.2} ms a frame",
        r.tracker,
        r.recording,
        r.frames,
        100.0 * r.found_fraction,
        100.0 * r.phantom_fraction,
        r.id_swaps,
        r.ms_per_frame
    );
    println!(
        "came into view {} times: found within 0.5 s in {:.0}%, the slowest after {:.2} s",
        r.acquisitions,
        100.0 * r.acquired_within_half_s,
        r.slowest_acquisition_s
    );
    println!(
        "{:<16} {:>10} {:>8} {:>10} {:>9} {:>10}  bias mm (x to the sensor's left, y up, z away)",
        "joint", "within 10cm", "in view", "median mm", "mean mm", "jitter mm"
    );
    let overall = "overall".to_string();
    // A share with no joint counted (every one outside the picture) reads as a dash.
    let share = |x: f64| {
        if x.is_nan() {
            "-".to_string()
        } else {
            format!("{:.1}%", 100.0 * x)
        }
    };
    for ((name, s), inside) in r
        .joints
        .iter()
        .chain(std::iter::once((&overall, &r.overall)))
        .zip(
            r.joints_in_frame
                .values()
                .chain(std::iter::once(&r.in_frame)),
        )
    {
        println!(
            "{:<16} {:>11} {:>8} {:>10.0} {:>9.0} {:>10.1}  {:>5.0} {:>5.0} {:>5.0}",
            name,
            share(s.within_10cm),
            share(inside.within_10cm),
            s.median_mm,
            s.mean_mm,
            s.jitter_mm,
            s.bias_mm[0],
            s.bias_mm[1],
            s.bias_mm[2]
        );
    }
    Ok(())
}

/// The report on a recording without truth.
fn steadiness(args: &Args, tracker: &mut dyn track::Tracker) -> Result<()> {
    let r = eval::steadiness(&args.take, tracker, args.follow)?;
    if args.json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    println!(
        "{} on {} (no truth: steadiness): {} frames, someone seen in {}, {} ids, {:.2} ms a frame",
        r.tracker, r.recording, r.frames, r.frames_with_users, r.ids, r.ms_per_frame
    );
    if r.users.is_empty() {
        println!("nobody was found");
        return Ok(());
    }
    // Each user's bones, as the least steady, the median and the steadiest share.
    println!(
        "{:>5} {:>7} {:>8} {:>9} {:>11}  bones within 10% of their median length",
        "user", "frames", "in a row", "followed", "distance"
    );
    for u in &r.users {
        let mut shares: Vec<f64> = u.bones.iter().map(|b| b.2).collect();
        shares.sort_by(f64::total_cmp);
        let bones = match (shares.first(), shares.last()) {
            (Some(lo), Some(hi)) => format!(
                "{:.0}–{:.0}%, median {:.0}%",
                100.0 * lo,
                100.0 * hi,
                100.0 * shares[shares.len() / 2]
            ),
            _ => "-".to_string(),
        };
        println!(
            "{:>5} {:>7} {:>8} {:>9} {:>9.2} m  {bones}",
            u.id, u.frames, u.longest_run, u.followed_frames, u.distance_m
        );
    }
    let Some(id) = r.followed else {
        println!("follow = {}: nobody was followed", r.follow);
        return Ok(());
    };
    println!(
        "followed (follow = {}): user {id}, seen in {} frames, {} in a row at most",
        r.follow, r.followed_frames, r.longest_run
    );
    println!("{:<16} {:>10} {:>12}", "bone", "median mm", "within 10%");
    for (name, median, steady) in &r.bones {
        println!("{name:<16} {median:>10.0} {:>11.1}%", 100.0 * steady);
    }
    Ok(())
}
