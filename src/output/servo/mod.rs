//! Serial servo controllers: Pololu Maestro, Lynxmotion SSC-32, Firmata boards.
//!
//! Per frame (in the frame loop, allocating nothing): each channel ([`channel`]) turns its
//! bone's angle into a pulse, slew-limited and clamped to its hard limits, and the pulses go to
//! the port's writer thread ([`port`]) through a single slot. The writer encodes them
//! ([`protocol`]) and owns the port: reopening it when it vanishes, never holding up the frame
//! loop or the other outputs.

pub mod channel;
pub mod port;
pub mod protocol;

use std::sync::atomic::Ordering;

use channel::{Channel, Pulse};
use port::{PortSettings, Writer};

use super::{Output, OutputError, OutputFrame};
use crate::report;

/// The speed channels ease at on start, after a reopening, and to neutral, at most.
pub const SAFE_SPEED_DEG_S: f64 = 30.0;

/// `[[output.servo]]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoSettings {
    pub port: PortSettings,
    /// Easing speed (start, reopening, to neutral), degrees a second.
    pub safe_speed_deg_s: f64,
}

/// A frame on the wire: its bytes when every channel changes, their time at the port's baud
/// rate, and the time between frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    pub bytes: usize,
    pub wire_ms: f64,
    pub interval_ms: f64,
}

impl Budget {
    pub fn of(p: &PortSettings) -> Budget {
        let interval_ms = 1000.0 / p.rate_hz;
        let bytes = p
            .controller
            .frame_bytes(&p.channels, interval_ms.round() as u32);
        Budget {
            bytes,
            wire_ms: bytes as f64 * 10.0 * 1000.0 / f64::from(p.baud),
            interval_ms,
        }
    }

    pub fn fits(&self) -> bool {
        self.wire_ms <= self.interval_ms
    }
}

pub struct ServoOutput {
    name: String,
    channels: Vec<Channel>,
    pulses: Vec<Pulse>,
    writer: Writer,
    epoch: u64,
    safe_speed_deg_s: f64,
    off: bool,
    /// Started from a reload's pulses: the first opening keeps them.
    resumed: bool,
}

impl ServoOutput {
    pub fn open(settings: &ServoSettings) -> Result<ServoOutput, OutputError> {
        ServoOutput::open_resuming(settings, &[])
    }

    /// Opens with the channels in `resume` (channel number, pulse) starting at that pulse
    /// instead of neutral: a reload's replacement takes over where the servos are.
    pub fn open_resuming(
        settings: &ServoSettings,
        resume: &[(u8, Pulse)],
    ) -> Result<ServoOutput, OutputError> {
        let p = &settings.port;
        let budget = Budget::of(p);
        // A Maestro's USB command port is not limited by the baud rate.
        let usb_command_port = matches!(p.controller, protocol::Controller::Maestro { .. })
            && p.port.to_string().contains("ttyACM");
        if !budget.fits() && !usb_command_port {
            report::warn(format_args!(
                "servo {}: a frame of {} channels is {} bytes, {:.1} ms at {} baud, longer than the {:.1} ms between frames at {} Hz: \
                 raise baud, lower rate_hz or use fewer channels (only changed channels are sent, so most frames are shorter)",
                p.name,
                p.channels.len(),
                budget.bytes,
                budget.wire_ms,
                p.baud,
                budget.interval_ms,
                p.rate_hz
            ));
        }
        let channels: Vec<Channel> = p
            .channels
            .iter()
            .map(|spec| {
                let pulse = resume.iter().find(|(ch, _)| *ch == spec.channel);
                Channel::resuming(spec.clone(), pulse.map(|p| p.1))
            })
            .collect();
        let pulses: Vec<Pulse> = channels.iter().map(Channel::pulse).collect();
        let first = (!resume.is_empty()).then(|| pulses.clone());
        let writer = Writer::start_at(p.clone(), first).map_err(|source| OutputError::Writer {
            name: p.name.clone(),
            source,
        })?;
        Ok(ServoOutput {
            name: format!("servo {} ({} on {})", p.name, p.controller.name(), p.port),
            channels,
            pulses,
            writer,
            epoch: 0,
            safe_speed_deg_s: settings.safe_speed_deg_s,
            off: false,
            resumed: !resume.is_empty(),
        })
    }

    pub fn writer(&self) -> &Writer {
        &self.writer
    }

    /// The pulses last commanded.
    pub fn pulses(&self) -> &[Pulse] {
        &self.pulses
    }
}

impl ServoOutput {
    pub fn channel_pulses(&self) -> Vec<(u8, Pulse)> {
        self.channels
            .iter()
            .map(|c| (c.spec.channel, c.pulse()))
            .collect()
    }

    pub fn settled(&self) -> bool {
        self.channels
            .iter()
            .all(|c| c.pulse() == c.spec.limits.clamp(c.spec.neutral_us))
    }

    pub fn close(&mut self) {
        self.writer.finish_with(port::AtExit::Hold);
    }

    pub fn finish(&mut self) {
        self.writer.finish();
    }
}

impl Output for ServoOutput {
    fn name(&self) -> &str {
        &self.name
    }

    fn send(&mut self, frame: &OutputFrame<'_>) {
        let epoch = self.writer.status().epoch.load(Ordering::Relaxed);
        if epoch != self.epoch {
            // The controller was (re)opened and set to neutral (or, first after a reload, to
            // the pulses taken over): ease from there.
            let resumed = std::mem::take(&mut self.resumed) && self.epoch == 0;
            for c in &mut self.channels {
                if resumed {
                    c.restart_here()
                } else {
                    c.restart()
                }
            }
            self.epoch = epoch;
        }
        if frame.pulses_off {
            if !self.off {
                self.writer.off();
                self.off = true;
            }
            return;
        }
        if self.off {
            // Pulses resume where they stopped, then ease.
            for c in &mut self.channels {
                c.restart_here();
            }
            self.off = false;
        }
        for (c, p) in self.channels.iter_mut().zip(self.pulses.iter_mut()) {
            let bone = frame.pose.bones.get(c.spec.bone).filter(|b| b.driven);
            *p = c.step(bone, frame.intent, frame.dt_s, self.safe_speed_deg_s);
        }
        self.writer.offer(&self.pulses, epoch);
    }

    fn channels(&self, each: &mut dyn FnMut(&super::ChannelState<'_>)) {
        for c in &self.channels {
            each(&super::ChannelState {
                number: u16::from(c.spec.channel),
                bone: &c.spec.bone_name,
                axis: c.spec.axis.name(),
                angle_deg: c.angle_deg(),
                value: f64::from(c.pulse().quarter_us()) / 4.0,
                min: c.spec.limits.min_us(),
                max: c.spec.limits.max_us(),
                unit: "µs",
                at_limit: c.at_limit(),
                slewing: c.slewing(),
            });
        }
    }

    fn status(&self, out: &mut String) {
        use std::fmt::Write as _;
        let s = self.writer.status();
        let _ = write!(
            out,
            "{}: {}, {} frames, {} bytes, {} failures",
            self.name,
            if s.connected.load(Ordering::Relaxed) {
                "connected"
            } else {
                "not connected"
            },
            s.frames.load(Ordering::Relaxed),
            s.bytes.load(Ordering::Relaxed),
            s.failures.load(Ordering::Relaxed),
        );
        match s.controller_errors.load(Ordering::Relaxed) {
            0 => {}
            n => {
                let _ = write!(out, ", {n} controller errors");
            }
        }
        if let Ok(last) = s.last_error.lock()
            && !last.is_empty()
        {
            let _ = write!(out, " (last: {last})");
        }
    }
}
