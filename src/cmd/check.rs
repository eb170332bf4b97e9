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

use crate::config::ConfigFrom;
use crate::mapping::explain;
use crate::output::OutputSettings;
use crate::output::servo::Budget;
use crate::pipeline::Pipeline;

pub fn run(args: &super::run::Args) -> Result<()> {
    let from = ConfigFrom::find(args.config.clone());
    let config = from.load(&args.overrides()).map_err(|e| anyhow!("{e}"))?;
    println!("{}: valid", from.describe());
    for note in &config.armature.notes {
        println!("note: {note}");
    }
    let p = Pipeline::new(&config);
    print!("{}", explain::table(&p.mapping));
    println!("\nsource: {}", config.source.describe());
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
                    match s.rate_hz {
                        Some(r) if r.is_infinite() => ", every frame".to_string(),
                        Some(r) => format!(", at most {r} Hz"),
                        None => format!(", at most {} Hz", crate::output::osc::DEFAULT_RATE_HZ),
                    },
                    s.params.len(),
                    if s.passthrough.is_some() {
                        ", OSCeleton passthrough"
                    } else {
                        ""
                    },
                );
            }
            OutputSettings::Vmc(v) => {
                println!(
                    "output vmc → {}: {} humanoid, {} Hz, root {}",
                    v.target,
                    match v.humanoid {
                        crate::output::vmc::Humanoid::Embedded => "rigmap's".to_string(),
                        crate::output::vmc::Humanoid::Armature(ref b) =>
                            format!("the armature's ({} bones)", b.len()),
                    },
                    v.rate_hz,
                    if v.root_position {
                        "follows the performer"
                    } else {
                        "fixed"
                    },
                );
            }
            OutputSettings::Dmx(d) => {
                println!(
                    "output dmx {} ({} universe {} → {}, {} Hz)",
                    d.name,
                    d.protocol.name(),
                    d.universe,
                    d.target,
                    d.rate_hz
                );
                for c in &d.channels {
                    let s = &c.spec;
                    let u = crate::output::dmx::DmxChannel::unit(c.fine);
                    let driven = p.driven.get(s.bone).copied().unwrap_or(false);
                    println!(
                        "  channel {:>3}{}: {} axis {}{} {}..{}° → {}..{}, neutral {}, limits {}..{}{}",
                        c.slot + 1,
                        if c.fine { " (16-bit)" } else { "" },
                        s.bone_name,
                        s.axis.name(),
                        if s.invert { " inverted" } else { "" },
                        s.angle_deg[0],
                        s.angle_deg[1],
                        s.pulse_us[0] / u,
                        s.pulse_us[1] / u,
                        s.neutral_us / u,
                        s.limits.min_us() / u,
                        s.limits.max_us() / u,
                        if driven {
                            ""
                        } else {
                            "  (bone not driven: stays at neutral)"
                        },
                    );
                }
            }
            OutputSettings::Servo(s) => {
                let port = &s.port;
                let b = Budget::of(port);
                println!(
                    "output servo {} ({} on {}, {} baud, {} Hz, at_exit = \"{}\"): frame {} bytes = {:.1} ms of {:.1} ms{}",
                    port.name,
                    port.controller.name(),
                    port.port,
                    port.baud,
                    port.rate_hz,
                    port.at_exit.name(),
                    b.bytes,
                    b.wire_ms,
                    b.interval_ms,
                    if b.fits() { "" } else { "  OVER BUDGET" }
                );
                for c in &port.channels {
                    let driven = p.driven.get(c.bone).copied().unwrap_or(false);
                    println!(
                        "  channel {:>3}: {} axis {}{} {}..{}° → {}..{} µs, trim {}, neutral {} µs, limits {}..{} µs{}{}{}",
                        c.channel,
                        c.bone_name,
                        c.axis.name(),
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
        "safety: lost_after_ms = {}, hold_ms = {}, then neutral; stop_ms = {}; estop = \"{}\"",
        s.lost_after.as_millis(),
        s.hold.as_millis(),
        s.stop_within.as_millis(),
        s.estop.name(),
    );
    let service = &config.service;
    match service.control {
        Some(c) => println!(
            "control on {c}: e-stop from [{}]; release {}",
            service.allow,
            if service.secret.is_some() {
                "signed with the secret, or SIGUSR2"
            } else {
                "only by SIGUSR2 (no [service] secret)"
            }
        ),
        None => println!("control: none (e-stop by SIGUSR1, released by SIGUSR2)"),
    }
    for w in warnings_of(&config, &p) {
        println!("warning: {w}");
    }
    Ok(())
}

/// Every warning `rigmap check` gives for a config and its pipeline (the live view shows them).
pub fn warnings_of(config: &crate::config::Config, p: &Pipeline) -> Vec<String> {
    warnings(config)
        .into_iter()
        .chain(servo_warnings(config, p))
        .collect()
}

/// What in the servo channels and the mapping would surprise a puppeteer at the first show.
fn servo_warnings(config: &crate::config::Config, p: &Pipeline) -> Vec<String> {
    let mut out = Vec::new();
    let m = &p.mapping;
    for pair in &m.pairs {
        let (a, h) = (pair.armature_bone, pair.human_bone);
        if let (Some(sa), Some(sh)) = (m.armature.side[a], m.human.side[h])
            && sa != sh
        {
            out.push(format!(
                "mapping: {} ({sa:?}) is driven by {} ({sh:?}), from the other side of the body",
                m.armature.names[a], m.human.names[h]
            ));
        }
    }
    for o in &config.outputs {
        let OutputSettings::Servo(s) = o else {
            continue;
        };
        for c in &s.port.channels {
            let at = format!(
                "output servo {} channel {} ({})",
                s.port.name, c.channel, c.bone_name
            );
            if !p.driven.get(c.bone).copied().unwrap_or(false) {
                out.push(format!(
                    "{at}: the mapping drives no human bone onto {}, so this servo never moves: pin it in [mapping.pin], or see `rigmap map --explain {}`",
                    c.bone_name, c.bone_name
                ));
            }
            if (c.angle_deg[1] - c.angle_deg[0]).abs() >= 360.0 {
                out.push(format!(
                    "{at}: angle_deg [{}, {}] spans a full turn, so it reaches the angle's wrap: a bone turning past it jumps the servo across its range",
                    c.angle_deg[0], c.angle_deg[1]
                ));
            }
            // Limits equal to the pulse range are what a channel gets without limits_us.
            let (lo, hi) = (
                c.pulse_us[0].min(c.pulse_us[1]),
                c.pulse_us[0].max(c.pulse_us[1]),
            );
            if c.limits.min_us() == lo && c.limits.max_us() == hi {
                out.push(format!(
                    "{at}: no limits_us, so the whole pulse range {lo}..{hi} µs is allowed: find the mechanical stops with `rigmap servo` and set limits_us inside them"
                ));
            }
        }
    }
    out
}

/// What is valid but probably not what the technician meant.
fn warnings(config: &crate::config::Config) -> Vec<String> {
    let mut out = Vec::new();
    if let crate::source::SourceSettings::Osc(o) = &config.source
        && !o.bind.ip().is_loopback()
        && o.allow
            .as_ref()
            .is_none_or(crate::allow::Allow::only_loopback)
    {
        out.push(format!(
            "source.bind = \"{}\" listens on the network, but source.allow takes frames only from the loopback: \
             name the tracker's host or network in [source] allow",
            o.bind
        ));
    }
    if let Some(c) = config.service.control
        && !c.ip().is_loopback()
        && config.service.secret.is_none()
    {
        out.push(format!(
            "service.control = \"{c}\" listens on the network without [service] secret: an e-stop from there can only be released at the box (SIGUSR2)"
        ));
    }
    out
}
