//! `rigmap servo`: move one servo channel by hand, slowly, inside its limits, to calibrate a
//! puppet.
//!
//! # Format
//!
//! `rigmap servo --config FILE [--output NAME] --channel N (--pulse US | --angle DEG | --sweep |
//! --neutral | --calibrate) [--speed-deg-s S] [--hold S]`
//!
//! Opens the servo output `--output` (its name or position among the `[[output.servo]]`
//! tables; the first by default) as `rigmap run` would, but tells the controller of channel N
//! only (the other servos stay where they are), puts it at neutral, then moves it at `--speed-deg-s` (default 20) to a pulse, to the pulse an angle maps
//! to, or through its whole range (`--sweep`: to the lower limit, the upper, back to neutral),
//! printing where it goes. Every pulse passes the channel's hard limits first; a target beyond
//! them stops at the limit and says so. Then it holds for `--hold` seconds (default 1) and
//! leaves the servos as `at_exit` says. `--calibrate` instead jogs the channel from the
//! keyboard and writes what was found into the config (see [`super::calibrate`]).

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};

use crate::config::{Config, Overrides};
use crate::output::OutputSettings;
use crate::output::servo::ServoSettings;
use crate::output::servo::channel::{ChannelSpec, Pulse};
use crate::output::servo::port::{PortSettings, Writer};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The rigmap config holding the servo output.
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    /// The servo output: its name, or its position among the [[output.servo]] tables.
    #[arg(long, value_name = "NAME")]
    pub output: Option<String>,
    /// The channel to move.
    #[arg(long, value_name = "N")]
    pub channel: u8,
    /// Move to this pulse width, µs.
    #[arg(long, value_name = "US", group = "target")]
    pub pulse: Option<f64>,
    /// Move to the pulse this bone angle maps to, degrees.
    #[arg(
        long,
        value_name = "DEG",
        group = "target",
        allow_negative_numbers = true
    )]
    pub angle: Option<f64>,
    /// Move to the lower limit, the upper limit, then neutral.
    #[arg(long, group = "target")]
    pub sweep: bool,
    /// Move to neutral.
    #[arg(long, group = "target")]
    pub neutral: bool,
    /// Calibrate the channel by hand in the terminal (keys jog it, mark its stops and
    /// neutral), then write what was found into the config.
    #[arg(long, group = "target")]
    pub calibrate: bool,
    /// How fast, in degrees of the channel's angle per second.
    #[arg(long, default_value_t = 20.0, value_name = "S")]
    pub speed_deg_s: f64,
    /// Stay at the end for this many seconds.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub hold: f64,
}

/// The servo output and its position among the `[[output.servo]]` tables.
fn servo_of<'a>(config: &'a Config, which: Option<&str>) -> Result<(usize, &'a ServoSettings)> {
    let servos: Vec<&ServoSettings> = config
        .outputs
        .iter()
        .filter_map(|o| match o {
            OutputSettings::Servo(s) => Some(s),
            _ => None,
        })
        .collect();
    let found = match which {
        None => servos.first().map(|s| (0, *s)),
        Some(w) => servos
            .iter()
            .position(|s| s.port.name == w)
            .or_else(|| w.parse::<usize>().ok().filter(|&k| k < servos.len()))
            .map(|k| (k, servos[k])),
    };
    found.with_context(|| match which {
        None => format!("{}: no [[output.servo]]", config.path.display()),
        Some(w) => format!("{}: no servo output {w:?}", config.path.display()),
    })
}

/// A writer for `port` that tells the controller of `channel` only (the other servos stay
/// where they are), its first target `first` (by default neutral), once the port is open.
pub(super) fn start_alone(
    port: &PortSettings,
    channel: ChannelSpec,
    first: Option<Pulse>,
) -> Result<Writer> {
    let mut alone = port.clone();
    alone.channels = vec![channel];
    let writer =
        Writer::start_at(alone, first.map(|p| vec![p])).context("starting the servo writer")?;
    let status = writer.status();
    let deadline = Instant::now() + Duration::from_secs(10) + port.handshake_timeout;
    while status.epoch.load(Ordering::Relaxed) == 0 {
        if Instant::now() > deadline {
            let why = status
                .last_error
                .lock()
                .map(|l| l.clone())
                .unwrap_or_default();
            bail!("servo {}: could not open {}: {why}", port.name, port.port);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(writer)
}

pub fn run(args: &Args) -> Result<()> {
    if !(args.speed_deg_s.is_finite() && args.speed_deg_s > 0.0 && args.speed_deg_s <= 360.0) {
        bail!(
            "--speed-deg-s {}: expected more than 0 and at most 360",
            args.speed_deg_s
        );
    }
    if !(args.hold.is_finite() && args.hold >= 0.0) {
        bail!("--hold {}: expected 0 or more seconds", args.hold);
    }
    let config = Config::load(&args.config, &Overrides::default())?;
    let (output, servo) = servo_of(&config, args.output.as_deref())?;
    let p = &servo.port;
    let Some(k) = p.channels.iter().position(|c| c.channel == args.channel) else {
        let have: Vec<String> = p.channels.iter().map(|c| c.channel.to_string()).collect();
        bail!(
            "servo {}: no channel {} (it has {})",
            p.name,
            args.channel,
            have.join(", ")
        );
    };
    let spec = p.channels[k].clone();
    if args.calibrate {
        return super::calibrate::run(&config, output, p, &spec, args.speed_deg_s);
    }
    let (lo, hi) = (spec.limits.min_us(), spec.limits.max_us());
    let targets: Vec<(String, f64)> = if args.sweep {
        vec![
            ("lower limit".into(), lo),
            ("upper limit".into(), hi),
            ("neutral".into(), spec.neutral_us),
        ]
    } else if let Some(us) = args.pulse {
        vec![(format!("{us} µs"), us)]
    } else if let Some(a) = args.angle {
        vec![(format!("{a}° of {}", spec.bone_name), spec.target_us(a))]
    } else if args.neutral {
        vec![("neutral".into(), spec.neutral_us)]
    } else {
        bail!("say where to: --pulse US, --angle DEG, --sweep or --neutral");
    };
    let speed_us_s = args.speed_deg_s * spec.us_per_deg().abs();
    println!(
        "servo {} channel {} ({} {:?}): limits {lo}–{hi} µs, neutral {} µs, {:.0} µs/s",
        p.name, spec.channel, spec.bone_name, spec.axis, spec.neutral_us, speed_us_s
    );
    let writer = start_alone(p, spec.clone(), None)?;
    let status = writer.status();
    println!(
        "servo {}: {} open, channel {} at neutral, the others left alone",
        p.name, p.port, spec.channel
    );
    let mut pulses = vec![spec.limits.clamp(spec.neutral_us)];
    let tick = Duration::from_secs_f64(1.0 / p.rate_hz);
    let mut pos = spec.limits.clamp(spec.neutral_us).us() as f64;
    let mut epoch = status.epoch.load(Ordering::Relaxed);
    for (what, target) in targets {
        let clamped = target.clamp(lo, hi);
        if clamped != target {
            println!("  {what}: {target:.1} µs is beyond the limits; stopping at {clamped} µs");
        }
        let mut last = Instant::now();
        loop {
            let now_epoch = status.epoch.load(Ordering::Relaxed);
            if now_epoch != epoch {
                // Reopened: the controller is at neutral again.
                epoch = now_epoch;
                pos = spec.neutral_us;
            }
            let dt = last.elapsed().as_secs_f64();
            last = Instant::now();
            let step = speed_us_s * dt;
            pos = if (clamped - pos).abs() <= step {
                clamped
            } else {
                pos + step * (clamped - pos).signum()
            };
            pulses[0] = spec.limits.clamp(pos);
            writer.offer(&pulses, epoch);
            if pos == clamped {
                break;
            }
            std::thread::sleep(tick);
        }
        println!("  {what}: at {} µs", pulses[0].us());
    }
    std::thread::sleep(Duration::from_secs_f64(args.hold));
    drop(writer);
    Ok(())
}
