//! `rigmap check`: the config as `rigmap run` would load it, and what it makes.
//!
//! # Format
//!
//! `rigmap check [run's options]`
//!
//! Runs exactly the loader `rigmap run` runs (the same file search, the same overrides), then
//! prints the mapping, the source, every output, and for each servo channel its bone, axis,
//! ranges and hard limits, and each servo port's wire budget. Errors name the file, the line
//! and the offending value; the exit status says whether the config is good. Nothing is
//! opened: no port, no device.

use anyhow::{Result, anyhow};

use crate::mapping::explain;
use crate::output::OutputSettings;
use crate::output::servo::Budget;
use crate::pipeline::Pipeline;
use crate::service::ConfigFrom;

pub fn run(args: &super::run::Args) -> Result<()> {
    let from = ConfigFrom::find(args.config.clone());
    let config = from.load(&args.overrides()).map_err(|e| anyhow!("{e}"))?;
    println!("{}: valid", from.describe());
    for note in &config.armature.notes {
        println!("note: {note}");
    }
    let p = Pipeline::new(&config);
    print!("{}", explain::table(&p.mapping));
    println!("\nsource: {:?}", config.source);
    println!("retarget: {} mode", config.retarget.mode.name());
    if config.outputs.is_empty() {
        println!("outputs: none");
    }
    for o in &config.outputs {
        match o {
            OutputSettings::Osc(s) => {
                let to: Vec<String> = s.destinations.iter().map(ToString::to_string).collect();
                println!(
                    "output osc → {}: {} ({}{}{} bones{}, {} parameters{})",
                    to.join(", "),
                    s.address,
                    if s.rotations.quaternion {
                        "quaternion "
                    } else {
                        ""
                    },
                    if s.rotations.euler { "euler " } else { "" },
                    s.bones
                        .as_ref()
                        .map_or(p.driven.iter().filter(|d| **d).count(), Vec::len),
                    s.rate_hz
                        .map(|r| format!(", at most {r} Hz"))
                        .unwrap_or_default(),
                    s.params.len(),
                    if s.passthrough.is_some() {
                        ", OSCeleton passthrough"
                    } else {
                        ""
                    },
                );
            }
            OutputSettings::Servo(s) => {
                let port = &s.port;
                let b = Budget::of(port);
                println!(
                    "output servo {} ({} on {}, {} baud, {} Hz, at exit {:?}): frame {} bytes = {:.1} ms of {:.1} ms{}",
                    port.name,
                    port.controller.name(),
                    port.port,
                    port.baud,
                    port.rate_hz,
                    port.at_exit,
                    b.bytes,
                    b.wire_ms,
                    b.interval_ms,
                    if b.fits() { "" } else { "  OVER BUDGET" }
                );
                for c in &port.channels {
                    let driven = p.driven.get(c.bone).copied().unwrap_or(false);
                    println!(
                        "  channel {:>3}: {} {:?}{} {}..{}° → {}..{} µs, trim {}, neutral {} µs, limits {}..{} µs{}{}{}",
                        c.channel,
                        c.bone_name,
                        c.axis,
                        if c.invert { " inverted" } else { "" },
                        c.angle_deg[0],
                        c.angle_deg[1],
                        c.pulse_us[0],
                        c.pulse_us[1],
                        c.trim_us,
                        c.neutral_us,
                        c.limits.min_us(),
                        c.limits.max_us(),
                        c.speed_deg_s
                            .map(|v| format!(", ≤ {v} °/s"))
                            .unwrap_or_default(),
                        c.accel_deg_s2
                            .map(|v| format!(", ≤ {v} °/s²"))
                            .unwrap_or_default(),
                        if driven {
                            ""
                        } else {
                            "  (bone not driven: stays at neutral)"
                        },
                    );
                }
            }
        }
    }
    let s = &config.safety;
    println!(
        "safety: lost after {} ms, hold {} ms, then neutral; stop within {} ms; e-stop {:?}{}",
        s.lost_after.as_millis(),
        s.hold.as_millis(),
        s.stop_within.as_millis(),
        s.estop,
        config
            .service
            .control
            .map(|c| format!(" (control on {c})"))
            .unwrap_or_default()
    );
    Ok(())
}
