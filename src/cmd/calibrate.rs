//! `rigmap servo --calibrate`: find one channel's stops and neutral by hand, in a terminal,
//! and write them back into the config.
//!
//! Only the channel being calibrated is driven (the controller hears of no other, so the rest
//! stay where they are), and it moves toward where the keys put it at the calibration speed
//! (`--speed-deg-s`), never faster. It starts at its configured neutral. The keys:
//!
//! | key | does |
//! |---|---|
//! | ← → | 5 µs down, up |
//! | ↓ ↑ | 50 µs down, up |
//! | `[` `]` | the position now is the minimum, the maximum |
//! | `n` | the position now is neutral (and the pulse at angle 0: `trim_us`) |
//! | `i` | invert the channel's direction |
//! | `b` | allow steps past the configured limits, up to the controller's range (again: back inside) |
//! | `w` | write `limits_us`, `neutral_us`, `trim_us` and `invert` into the config |
//! | `q`, Esc | leave (the servo as `at_exit` says) |
//!
//! The config is edited in place like `rigmap map --write` does: comments and layout stay, the
//! result is loaded again before it replaces the file.

use std::io::Write;
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

use crate::config::{Config, Overrides};
use crate::output::servo::channel::{ChannelSpec, Limits};
use crate::output::servo::port::PortSettings;

/// A small step and a large one, µs.
const FINE_US: f64 = 5.0;
const COARSE_US: f64 = 50.0;
/// Past the configured limits a step goes no farther than the controller takes, nor than a
/// hobby servo's widest pulses.
const SERVO_RANGE_US: (f64, f64) = (400.0, 2600.0);

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Key {
    Down(f64),
    Up(f64),
    Min,
    Max,
    Neutral,
    Invert,
    Beyond,
    Write,
    Quit,
}

impl Key {
    fn of(e: &KeyEvent) -> Option<Key> {
        if e.kind == KeyEventKind::Release {
            return None;
        }
        Some(match e.code {
            KeyCode::Left => Key::Down(FINE_US),
            KeyCode::Right => Key::Up(FINE_US),
            KeyCode::Down => Key::Down(COARSE_US),
            KeyCode::Up => Key::Up(COARSE_US),
            KeyCode::Char('[') => Key::Min,
            KeyCode::Char(']') => Key::Max,
            KeyCode::Char('n') => Key::Neutral,
            KeyCode::Char('i') => Key::Invert,
            KeyCode::Char('b') => Key::Beyond,
            KeyCode::Char('w') => Key::Write,
            KeyCode::Char('c') if e.modifiers.contains(KeyModifiers::CONTROL) => Key::Quit,
            KeyCode::Char('q') | KeyCode::Esc => Key::Quit,
            _ => return None,
        })
    }
}

/// The calibration's state: where the channel is and is going, and what was marked.
#[derive(Debug, Clone)]
pub struct Calibration {
    pub spec: ChannelSpec,
    /// The controller's range, narrowed to a hobby servo's: how far `b` lets a step go.
    pub absolute: (f64, f64),
    pub position_us: f64,
    pub target_us: f64,
    pub min_us: Option<f64>,
    pub max_us: Option<f64>,
    pub neutral_us: Option<f64>,
    pub invert: bool,
    pub beyond: bool,
}

impl Calibration {
    pub fn new(spec: ChannelSpec, controller_range: (f64, f64)) -> Calibration {
        let absolute = (
            controller_range.0.max(SERVO_RANGE_US.0),
            controller_range.1.min(SERVO_RANGE_US.1),
        );
        let start = spec.limits.clamp(spec.neutral_us).us().into();
        Calibration {
            invert: spec.invert,
            spec,
            absolute,
            position_us: start,
            target_us: start,
            min_us: None,
            max_us: None,
            neutral_us: None,
            beyond: false,
        }
    }

    /// Where a step may go: the configured limits, or with `b` the absolute range.
    pub fn allowed(&self) -> (f64, f64) {
        if self.beyond {
            self.absolute
        } else {
            (self.spec.limits.min_us(), self.spec.limits.max_us())
        }
    }

    /// Applies a key; returns a message to show, if any.
    pub fn key(&mut self, k: Key) -> Option<String> {
        let (lo, hi) = self.allowed();
        let step = |t: f64, d: f64| (t + d).clamp(lo, hi);
        match k {
            Key::Down(d) => self.target_us = step(self.target_us, -d),
            Key::Up(d) => self.target_us = step(self.target_us, d),
            Key::Min => self.min_us = Some(self.position_us),
            Key::Max => self.max_us = Some(self.position_us),
            Key::Neutral => self.neutral_us = Some(self.position_us),
            Key::Invert => self.invert = !self.invert,
            Key::Beyond => {
                self.beyond = !self.beyond;
                if !self.beyond {
                    // Back inside the configured limits.
                    let (lo, hi) = self.allowed();
                    self.target_us = self.target_us.clamp(lo, hi);
                }
                return Some(if self.beyond {
                    format!(
                        "past the limits, up to {:.0}–{:.0} µs: careful near the stops",
                        self.absolute.0, self.absolute.1
                    )
                } else {
                    "inside the configured limits again".into()
                });
            }
            Key::Write | Key::Quit => {}
        }
        None
    }

    /// Moves the position toward the target at no more than `speed_us_s` for `dt_s`.
    pub fn tick(&mut self, dt_s: f64, speed_us_s: f64) {
        let step = speed_us_s * dt_s.clamp(0.0, 0.25);
        let err = self.target_us - self.position_us;
        self.position_us = if err.abs() <= step {
            self.target_us
        } else {
            self.position_us + step * err.signum()
        };
    }

    /// The marked limits, the configured ones where one end is not marked.
    pub fn limits(&self) -> Result<Limits> {
        let lo = self.min_us.unwrap_or(self.spec.limits.min_us());
        let hi = self.max_us.unwrap_or(self.spec.limits.max_us());
        Limits::new(lo.min(hi), lo.max(hi)).map_err(|e| anyhow::anyhow!("limits_us {e}"))
    }

    pub fn status(&self) -> String {
        let mark = |m: Option<f64>| m.map_or("—".to_string(), |v| format!("{v:.0}"));
        let (lo, hi) = self.allowed();
        format!(
            "{:.0} µs → {:.0} | steps {lo:.0}–{hi:.0}{} | min {} max {} neutral {} | invert {}",
            self.position_us,
            self.target_us,
            if self.beyond {
                " (past the limits)"
            } else {
                ""
            },
            mark(self.min_us),
            mark(self.max_us),
            mark(self.neutral_us),
            self.invert
        )
    }
}

/// Writes what was found into `[[output.servo]]` number `output`, its channel `channel`, of
/// the config at `path`. Returns the keys written.
pub fn write_back(path: &Path, output: usize, cal: &Calibration) -> Result<Vec<String>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .with_context(|| format!("{}: not valid TOML", path.display()))?;
    let servo = doc
        .get_mut("output")
        .and_then(|o| o.get_mut("servo"))
        .and_then(|s| s.as_array_of_tables_mut())
        .and_then(|a| a.get_mut(output))
        .with_context(|| format!("{}: no [[output.servo]] number {output}", path.display()))?;
    let channel = servo
        .get_mut("channel")
        .and_then(|c| c.as_array_of_tables_mut())
        .and_then(|a| {
            a.iter_mut().find(|t| {
                t.get("channel").and_then(|v| v.as_integer()) == Some(i64::from(cal.spec.channel))
            })
        })
        .with_context(|| {
            format!(
                "{}: no [[output.servo.channel]] with channel = {}",
                path.display(),
                cal.spec.channel
            )
        })?;
    let mut written = Vec::new();
    if cal.min_us.is_some() || cal.max_us.is_some() {
        let l = cal.limits()?;
        let mut a = toml_edit::Array::new();
        a.push(l.min_us());
        a.push(l.max_us());
        channel.insert("limits_us", toml_edit::value(a));
        written.push(format!("limits_us = [{}, {}]", l.min_us(), l.max_us()));
    }
    if let Some(n) = cal.neutral_us {
        let middle = 0.5 * (cal.spec.pulse_us[0] + cal.spec.pulse_us[1]);
        let trim = n - middle;
        channel.insert("neutral_us", toml_edit::value(n));
        channel.insert("trim_us", toml_edit::value(trim));
        written.push(format!("neutral_us = {n}"));
        written.push(format!("trim_us = {trim}"));
    }
    if cal.invert != cal.spec.invert {
        channel.insert("invert", toml_edit::value(cal.invert));
        written.push(format!("invert = {}", cal.invert));
    }
    let out = doc.to_string();
    Config::from_str(&out, path, &Overrides::default())
        .with_context(|| format!("the calibrated config {} would not load", path.display()))?;
    std::fs::write(path, out).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(written)
}

/// Restores the terminal however the calibration ends.
struct RawMode;

impl RawMode {
    fn on() -> Result<RawMode> {
        crossterm::terminal::enable_raw_mode()
            .context("--calibrate needs a terminal (its keys are read one by one)")?;
        Ok(RawMode)
    }
}

impl Drop for RawMode {
    fn drop(&mut self) {
        let _ = crossterm::terminal::disable_raw_mode();
    }
}

/// Runs the calibration of `spec` on the servo output `port` (number `output` in the config).
pub fn run(
    config: &Config,
    output: usize,
    port: &PortSettings,
    spec: &ChannelSpec,
    speed_deg_s: f64,
) -> Result<()> {
    let mut cal = Calibration::new(spec.clone(), port.controller.pulse_range_us());
    // The controller hears of this channel only, its own limits widened to the absolute
    // range (a Firmata board clamps to what it is configured with); the calibration keeps
    // to the configured limits until `b`.
    let mut wide = spec.clone();
    wide.limits = Limits::new(cal.absolute.0, cal.absolute.1).map_err(anyhow::Error::msg)?;
    wide.speed_deg_s = None;
    wide.accel_deg_s2 = None;
    let first = wide.limits.clamp(cal.position_us);
    let writer = super::servo::start_alone(port, wide.clone(), Some(first))?;
    let status = writer.status();
    let speed_us_s = speed_deg_s * spec.us_per_deg().abs();
    let mut out = std::io::stdout();
    let _raw = RawMode::on()?;
    write!(
        out,
        "servo {} channel {} ({}): ← → 5 µs, ↓ ↑ 50 µs, [ ] mark min max, n neutral, i invert, b past the limits, w write, q quit\r\n",
        port.name, spec.channel, spec.bone_name
    )?;
    let tick = Duration::from_secs_f64(1.0 / port.rate_hz);
    let mut last = Instant::now();
    let mut epoch = status.epoch.load(Ordering::Relaxed);
    let mut shown = String::new();
    loop {
        if event::poll(tick)? {
            if let Event::Key(k) = event::read()? {
                match Key::of(&k) {
                    Some(Key::Quit) => break,
                    Some(Key::Write) => {
                        let said = match write_back(&config.path, output, &cal) {
                            Ok(w) if w.is_empty() => "nothing marked yet".to_string(),
                            Ok(w) => {
                                format!("wrote {} into {}", w.join(", "), config.path.display())
                            }
                            Err(e) => format!("not written: {e:#}"),
                        };
                        write!(out, "\r\x1b[K{said}\r\n")?;
                        shown.clear();
                    }
                    Some(k) => {
                        if let Some(said) = cal.key(k) {
                            write!(out, "\r\x1b[K{said}\r\n")?;
                            shown.clear();
                        }
                    }
                    None => {}
                }
            }
        }
        let now_epoch = status.epoch.load(Ordering::Relaxed);
        if now_epoch != epoch {
            epoch = now_epoch;
        }
        cal.tick(last.elapsed().as_secs_f64(), speed_us_s);
        last = Instant::now();
        writer.offer(&[wide.limits.clamp(cal.position_us)], epoch);
        let line = cal.status();
        if line != shown {
            write!(out, "\r\x1b[K{line}")?;
            out.flush()?;
            shown = line;
        }
    }
    write!(out, "\r\n")?;
    drop(writer);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::retarget::Axis;

    fn spec() -> ChannelSpec {
        ChannelSpec {
            channel: 1,
            bone: 0,
            bone_name: "lower_arm".into(),
            axis: Axis::X,
            angle_deg: [-60.0, 60.0],
            pulse_us: [1100.0, 1900.0],
            invert: false,
            trim_us: 0.0,
            neutral_us: 1500.0,
            limits: Limits::new(1200.0, 1800.0).unwrap(),
            speed_deg_s: None,
            accel_deg_s2: None,
            kinetic: false,
        }
    }

    #[test]
    fn steps_stop_at_the_limits_unless_told_and_never_past_the_servo_range() {
        let mut c = Calibration::new(spec(), (1.0, 4095.75));
        assert_eq!(c.position_us, 1500.0);
        for _ in 0..20 {
            c.key(Key::Up(COARSE_US));
        }
        assert_eq!(c.target_us, 1800.0, "held at the configured limit");
        c.key(Key::Beyond);
        for _ in 0..40 {
            c.key(Key::Up(COARSE_US));
        }
        assert_eq!(c.target_us, 2600.0, "the widest hobby servo pulse");
        c.key(Key::Beyond);
        assert_eq!(c.target_us, 1800.0, "back inside");
    }

    #[test]
    fn the_position_follows_the_target_at_the_calibration_speed() {
        let mut c = Calibration::new(spec(), (500.0, 2500.0));
        c.key(Key::Up(COARSE_US));
        c.key(Key::Up(COARSE_US));
        c.tick(0.1, 200.0);
        assert_eq!(c.position_us, 1520.0);
        c.tick(1.0, 200.0);
        assert_eq!(c.position_us, 1570.0, "0.25 s at most per tick");
        c.tick(1.0, 200.0);
        assert_eq!(c.position_us, 1600.0, "stops on the target");
    }

    #[test]
    fn marks_become_limits_neutral_and_trim() {
        let mut c = Calibration::new(spec(), (500.0, 2500.0));
        c.position_us = 1750.0;
        c.key(Key::Max);
        c.position_us = 1250.0;
        c.key(Key::Min);
        c.position_us = 1520.0;
        c.key(Key::Neutral);
        let l = c.limits().unwrap();
        assert_eq!((l.min_us(), l.max_us()), (1250.0, 1750.0));
        assert_eq!(c.neutral_us, Some(1520.0));
    }
}
