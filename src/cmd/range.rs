//! `rigmap range`: the performer's range of motion for every servo channel, learned from a
//! recording (a calibration pass made with `rigmap record`, or any motion file), and, for
//! channels with `range = "kinetic"`, written into the config as their `angle_deg`. The
//! paper's future work (per-joint ranges): a lamp's hinge then uses its whole travel when the
//! performer's elbow uses its own.
//!
//! # Format
//!
//! `rigmap range --config FILE --motion FILE [--write]`
//!
//! The motion is retargeted as `rigmap run` would (the config's mapping, `[retarget]`, the
//! profile of its source: a BVH clip plays as NiTE frames for a Kinect config), and each
//! channel's angle is followed as its servo would follow it (continuous, after `invert`). The
//! range is the 2nd to the 98th percentile of that angle over the frames where the bone is
//! tracked, so that a glitch of one frame does not stretch it. The table says, per channel,
//! how much of the servo's travel the performer's motion reaches with the configured
//! `angle_deg`, and with the learned one.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::config::{Config, Overrides};
use crate::output::OutputSettings;
use crate::output::servo::channel::{Channel, ChannelSpec};
use crate::source::read_take;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The rigmap config with the servo outputs.
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    /// The performance to learn from: a rigmap recording (.jsonl), a .bvh or a Kinect v2 .csv.
    #[arg(long, value_name = "FILE")]
    pub motion: PathBuf,
    /// Write the learned range as angle_deg of every channel with range = "kinetic".
    #[arg(long)]
    pub write: bool,
}

/// A learned range narrower than this would make the servo jump at the performer's least
/// motion; one wider went round (the axis passes a wrap, or the bone swings so far that this
/// Euler angle loses its meaning: `axis = "twist"`, or another axis, serves better). Neither
/// is written.
pub const MIN_RANGE_DEG: f64 = 2.0;
pub const MAX_RANGE_DEG: f64 = 270.0;

/// One channel's learned range.
#[derive(Debug, Clone, PartialEq)]
pub struct Learned {
    pub output: usize,
    pub channel: u8,
    pub bone: String,
    pub kinetic: bool,
    pub configured_deg: [f64; 2],
    /// The performer's range of the channel's angle; `None` when the bone was never tracked.
    pub performer_deg: Option<[f64; 2]>,
}

impl Learned {
    /// How much of the configured angle range (so of the servo's travel) the performer's range
    /// covers, 0..=1.
    pub fn travel_used(&self) -> f64 {
        let Some([lo, hi]) = self.performer_deg else {
            return 0.0;
        };
        let [a0, a1] = self.configured_deg;
        let (c0, c1) = (a0.min(a1), a0.max(a1));
        ((hi.min(c1) - lo.max(c0)).max(0.0) / (c1 - c0)).clamp(0.0, 1.0)
    }

    /// The `angle_deg` to write: the performer's range, in the configured range's direction.
    pub fn kinetic_deg(&self) -> Option<[f64; 2]> {
        let [lo, hi] = self.performer_deg?;
        let r = |v: f64| (v * 10.0).round() / 10.0;
        Some(if self.configured_deg[0] <= self.configured_deg[1] {
            [r(lo), r(hi)]
        } else {
            [r(hi), r(lo)]
        })
    }
}

/// The `p`-quantile (0..=1) of sorted values.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

/// Learns every servo channel's range from `motion`.
pub fn learn(config: &Config, motion: &Path) -> Result<Vec<Learned>> {
    let mut m = read_take(motion)?;
    m.play_as(config.profile)
        .with_context(|| format!("the profile of {}", config.path.display()))?;
    let mut retargeter = crate::pipeline::Pipeline::new(config).retargeter;
    let specs: Vec<(usize, &ChannelSpec)> = config
        .outputs
        .iter()
        .filter_map(|o| match o {
            OutputSettings::Servo(s) => Some(s),
            _ => None,
        })
        .enumerate()
        .flat_map(|(k, s)| s.port.channels.iter().map(move |c| (k, c)))
        .collect();
    // Each angle followed about the middle of a whole turn, not of the configured range, so
    // that what is learned does not depend on what was learned before.
    let mut channels: Vec<Channel> = specs
        .iter()
        .map(|(_, s)| {
            Channel::new(ChannelSpec {
                angle_deg: [-180.0, 180.0],
                ..(*s).clone()
            })
        })
        .collect();
    let mut angles: Vec<Vec<f64>> = vec![Vec::new(); specs.len()];
    for f in &m.frames {
        let pose = retargeter.step(f);
        for ((ch, (_, spec)), seen) in channels.iter_mut().zip(&specs).zip(&mut angles) {
            let bone = &pose.bones[spec.bone];
            if !(bone.driven && bone.tracked) {
                continue;
            }
            if let Some(a) = ch.follow_angle(bone) {
                seen.push(if spec.invert { -a } else { a });
            }
        }
    }
    Ok(specs
        .iter()
        .zip(angles)
        .map(|((output, spec), mut seen)| {
            seen.sort_by(f64::total_cmp);
            Learned {
                output: *output,
                channel: spec.channel,
                bone: spec.bone_name.clone(),
                kinetic: spec.kinetic,
                configured_deg: spec.angle_deg,
                performer_deg: (!seen.is_empty())
                    .then(|| [quantile(&seen, 0.02), quantile(&seen, 0.98)]),
            }
        })
        .collect())
}

/// Writes the learned `angle_deg` of the kinetic channels into the config, keeping its
/// comments and layout. Returns the channels written.
pub fn write(path: &Path, learned: &[Learned]) -> Result<Vec<String>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .with_context(|| format!("{}: not valid TOML", path.display()))?;
    let mut written = Vec::new();
    for l in learned.iter().filter(|l| l.kinetic) {
        let Some(deg) = l.kinetic_deg() else { continue };
        if !(MIN_RANGE_DEG..=MAX_RANGE_DEG).contains(&(deg[1] - deg[0]).abs()) {
            continue;
        }
        let table = doc
            .get_mut("output")
            .and_then(|o| o.get_mut("servo"))
            .and_then(|s| s.as_array_of_tables_mut())
            .and_then(|a| a.get_mut(l.output))
            .and_then(|s| s.get_mut("channel"))
            .and_then(|c| c.as_array_of_tables_mut())
            .and_then(|a| {
                a.iter_mut().find(|t| {
                    t.get("channel").and_then(|v| v.as_integer()) == Some(i64::from(l.channel))
                })
            })
            .with_context(|| format!("{}: no channel {} to write", path.display(), l.channel))?;
        let mut a = toml_edit::Array::new();
        a.push(deg[0]);
        a.push(deg[1]);
        table.insert("angle_deg", toml_edit::value(a));
        written.push(format!(
            "channel {} ({}): angle_deg = [{}, {}]",
            l.channel, l.bone, deg[0], deg[1]
        ));
    }
    let out = doc.to_string();
    Config::from_str(&out, path, &Overrides::default()).with_context(|| {
        format!(
            "the config with learned ranges {} would not load",
            path.display()
        )
    })?;
    std::fs::write(path, out).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(written)
}

pub fn run(args: &Args) -> Result<()> {
    let config = Config::load(&args.config, &Overrides::default())?;
    let learned = learn(&config, &args.motion)?;
    if learned.is_empty() {
        bail!("{}: no [[output.servo]] channels", config.path.display());
    }
    println!(
        "{:<8} {:<7} {:<18} {:<16} {:<18} {:>10} {:>10}",
        "output", "channel", "bone", "angle_deg", "performer", "travel", "kinetic"
    );
    for l in &learned {
        let range = |r: [f64; 2]| format!("[{:.1}, {:.1}]", r[0], r[1]);
        let width = l.performer_deg.map_or(0.0, |[lo, hi]| hi - lo);
        let after = match (l.kinetic, l.performer_deg) {
            (false, _) => "(angle)".to_string(),
            (true, None) => "—".to_string(),
            (true, Some(_)) if width < MIN_RANGE_DEG => "too narrow".to_string(),
            (true, Some(_)) if width > MAX_RANGE_DEG => "went round".to_string(),
            (true, Some(_)) => "100%".to_string(),
        };
        println!(
            "{:<8} {:<7} {:<18} {:<16} {:<18} {:>9.0}% {:>10}",
            l.output,
            l.channel,
            l.bone,
            range(l.configured_deg),
            l.performer_deg.map_or("never tracked".into(), range),
            100.0 * l.travel_used(),
            after
        );
    }
    if args.write {
        if !learned.iter().any(|l| l.kinetic) {
            println!("no channel has range = \"kinetic\": nothing written");
            return Ok(());
        }
        let written = write(&config.path, &learned)?;
        for w in &written {
            println!("wrote {w}");
        }
        if written.is_empty() {
            println!(
                "no kinetic channel moved through {MIN_RANGE_DEG}° to {MAX_RANGE_DEG}°: nothing written"
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn learned(configured: [f64; 2], performer: Option<[f64; 2]>) -> Learned {
        Learned {
            output: 0,
            channel: 1,
            bone: "b".into(),
            kinetic: true,
            configured_deg: configured,
            performer_deg: performer,
        }
    }

    #[test]
    fn travel_is_the_part_of_the_range_the_performer_reaches() {
        assert_eq!(
            learned([-90.0, 90.0], Some([0.0, 45.0])).travel_used(),
            0.25
        );
        assert_eq!(
            learned([90.0, -90.0], Some([-90.0, 200.0])).travel_used(),
            1.0
        );
        assert_eq!(learned([-90.0, 90.0], None).travel_used(), 0.0);
        assert_eq!(
            learned([60.0, -60.0], Some([-10.04, 35.06])).kinetic_deg(),
            Some([35.1, -10.0])
        );
    }

    #[test]
    fn quantiles_ignore_a_glitch() {
        let mut v: Vec<f64> = (0..100).map(f64::from).collect();
        v.push(10_000.0);
        v.sort_by(f64::total_cmp);
        assert!(quantile(&v, 0.98) < 100.0);
        assert_eq!(quantile(&v, 0.0), 0.0);
    }
}
