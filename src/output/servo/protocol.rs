//! The servo controllers' wire protocols: bytes only, no I/O.
//!
//! - **Pololu Maestro**, compact protocol: Set Target `84 ch lo hi` (the target in
//!   quarter-microseconds, seven bits a byte), Set Multiple Targets `9F count first lo hi ...`
//!   for a run of contiguous channels (Mini Maestro 12/18/24 only), Set Speed `87 ch lo hi`
//!   (0.25 µs per 10 ms), Set Acceleration `89 ch lo hi` (0.25 µs per 10 ms per 80 ms), Get
//!   Errors `A1` (a two-byte reply, low byte first), Go Home `A2`; target 0 stops a channel's
//!   pulses. The Pololu protocol, for daisy chains, is `AA device (command & 7F) data...`.
//! - **Lynxmotion SSC-32/SSC-32U**: ASCII, `#<ch>P<µs>` per servo then `T<ms>` and a carriage
//!   return for a group move, in which every servo arrives at once; `#<ch>P0` stops a channel.
//!   The board ignores `T` on its first move after power-up; rigmap's first move after
//!   opening the port is to neutral, without `T`, and its own slew limit does the rest.
//! - **Firmata** (StandardFirmata): `SERVO_CONFIG F0 70 pin min max F7` (µs, two 7-bit bytes
//!   each), `SET_PIN_MODE F4 pin 04` (servo), then `ANALOG_MESSAGE E0|pin lsb msb` for pins
//!   0–15 and `EXTENDED_ANALOG F0 6F pin lsb msb F7` above. Values under 544 are taken as
//!   degrees, so rigmap's Firmata pulses are 544 µs or more. `F4 pin 01` (output) detaches the
//!   servo: no more pulses.

use std::io::Write;

use super::channel::{ChannelSpec, Pulse};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaestroModel {
    Micro6,
    Mini12,
    Mini18,
    Mini24,
}

impl MaestroModel {
    pub fn from_name(s: &str) -> Option<MaestroModel> {
        Some(match s {
            "micro-maestro-6" | "micro6" => MaestroModel::Micro6,
            "mini-maestro-12" | "mini12" => MaestroModel::Mini12,
            "mini-maestro-18" | "mini18" => MaestroModel::Mini18,
            "mini-maestro-24" | "mini24" => MaestroModel::Mini24,
            _ => return None,
        })
    }

    pub fn channels(self) -> u8 {
        match self {
            MaestroModel::Micro6 => 6,
            MaestroModel::Mini12 => 12,
            MaestroModel::Mini18 => 18,
            MaestroModel::Mini24 => 24,
        }
    }

    /// Set Multiple Targets exists on the Mini Maestros only.
    pub fn has_multiple_targets(self) -> bool {
        self != MaestroModel::Micro6
    }
}

/// A controller and how rigmap talks to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Controller {
    /// `device`: the Pololu protocol's device number; `None` for the compact protocol.
    Maestro {
        model: MaestroModel,
        device: Option<u8>,
    },
    Ssc32,
    Firmata,
}

const FIRMATA_SERVO_MIN_US: f64 = 544.0;

impl Controller {
    pub fn name(self) -> &'static str {
        match self {
            Controller::Maestro { device: None, .. } => "maestro",
            Controller::Maestro {
                device: Some(_), ..
            } => "maestro (pololu protocol)",
            Controller::Ssc32 => "ssc32",
            Controller::Firmata => "firmata",
        }
    }

    /// The channels (Firmata: pins) it has: 0..this.
    pub fn channels(self) -> u8 {
        match self {
            Controller::Maestro { model, .. } => model.channels(),
            Controller::Ssc32 => 32,
            Controller::Firmata => 128,
        }
    }

    /// The pulses it takes, µs.
    pub fn pulse_range_us(self) -> (f64, f64) {
        match self {
            Controller::Maestro { .. } => (1.0, super::channel::MAX_PULSE_US),
            Controller::Ssc32 => (500.0, 2500.0),
            Controller::Firmata => (FIRMATA_SERVO_MIN_US, 4095.0),
        }
    }

    /// The default baud rate.
    pub fn default_baud(self) -> u32 {
        match self {
            // Over its USB command port the Maestro ignores the rate.
            Controller::Maestro { .. } => 115_200,
            Controller::Ssc32 => 115_200,
            Controller::Firmata => 57_600,
        }
    }

    fn maestro(self, out: &mut Vec<u8>, command: u8, data: &[u8]) {
        if let Controller::Maestro {
            device: Some(d), ..
        } = self
        {
            out.extend_from_slice(&[0xAA, d, command & 0x7F]);
        } else {
            out.push(command);
        }
        out.extend_from_slice(data);
    }

    /// What to send once the port is open, before any target: Maestro speeds and
    /// accelerations, Firmata servo configuration and pin modes.
    pub fn start(self, channels: &[ChannelSpec], out: &mut Vec<u8>) {
        match self {
            Controller::Maestro { .. } => {
                for c in channels {
                    let scale = c.us_per_deg().abs();
                    if let Some(s) = c.speed_deg_s {
                        // 1 = 0.25 µs per 10 ms = 25 µs/s.
                        let units = (s * scale / 25.0).round().clamp(1.0, 16383.0) as u16;
                        self.maestro(
                            out,
                            0x87,
                            &[c.channel, (units & 0x7F) as u8, (units >> 7) as u8],
                        );
                    }
                    if let Some(a) = c.accel_deg_s2 {
                        // 1 = 0.25 µs per 10 ms per 80 ms = 312.5 µs/s².
                        let units = (a * scale / 312.5).round().clamp(1.0, 255.0) as u16;
                        self.maestro(
                            out,
                            0x89,
                            &[c.channel, (units & 0x7F) as u8, (units >> 7) as u8],
                        );
                    }
                }
            }
            Controller::Ssc32 => {}
            Controller::Firmata => {
                for c in channels {
                    let min = c.limits.min_us().floor() as u16;
                    let max = c.limits.max_us().ceil() as u16;
                    out.extend_from_slice(&[
                        0xF0,
                        0x70,
                        c.channel,
                        (min & 0x7F) as u8,
                        (min >> 7) as u8,
                        (max & 0x7F) as u8,
                        (max >> 7) as u8,
                        0xF7,
                    ]);
                    out.extend_from_slice(&[0xF4, c.channel, 0x04]);
                }
            }
        }
    }

    /// Targets for the channels marked `changed`. `channels[k]` has `pulses[k]`. `move_ms` is
    /// the SSC-32's group move time (the frame interval); `None` leaves it out (the first move).
    pub fn targets(
        self,
        channels: &[ChannelSpec],
        pulses: &[Pulse],
        changed: &[bool],
        move_ms: Option<u32>,
        out: &mut Vec<u8>,
    ) {
        let items = channels
            .iter()
            .zip(pulses)
            .zip(changed)
            .filter(|(_, c)| **c)
            .map(|((s, p), _)| (s.channel, *p));
        match self {
            Controller::Maestro { model, .. } => {
                if model.has_multiple_targets() {
                    self.maestro_runs(channels, pulses, changed, out);
                } else {
                    for (ch, p) in items {
                        let q = p.quarter_us();
                        self.maestro(out, 0x84, &[ch, (q & 0x7F) as u8, ((q >> 7) & 0x7F) as u8]);
                    }
                }
            }
            Controller::Ssc32 => {
                let mut any = false;
                for (ch, p) in items {
                    let _ = write!(out, "#{ch}P{}", p.us());
                    any = true;
                }
                if any {
                    if let Some(t) = move_ms {
                        let _ = write!(out, "T{t}");
                    }
                    out.push(b'\r');
                }
            }
            Controller::Firmata => {
                for (pin, p) in items {
                    let v = p.us();
                    if pin <= 15 {
                        out.extend_from_slice(&[
                            0xE0 | pin,
                            (v & 0x7F) as u8,
                            ((v >> 7) & 0x7F) as u8,
                        ]);
                    } else {
                        out.extend_from_slice(&[
                            0xF0,
                            0x6F,
                            pin,
                            (v & 0x7F) as u8,
                            ((v >> 7) & 0x7F) as u8,
                            0xF7,
                        ]);
                    }
                }
            }
        }
    }

    /// Set Multiple Targets for each run of changed channels with consecutive numbers; Set
    /// Target for a run of one.
    fn maestro_runs(
        self,
        channels: &[ChannelSpec],
        pulses: &[Pulse],
        changed: &[bool],
        out: &mut Vec<u8>,
    ) {
        // Channels are sorted by number (the config loader sorts them).
        let mut k = 0;
        while k < channels.len() {
            if !changed[k] {
                k += 1;
                continue;
            }
            let mut end = k + 1;
            while end < channels.len()
                && changed[end]
                && channels[end].channel == channels[end - 1].channel + 1
            {
                end += 1;
            }
            let run = &pulses[k..end];
            if run.len() == 1 {
                let q = run[0].quarter_us();
                self.maestro(
                    out,
                    0x84,
                    &[
                        channels[k].channel,
                        (q & 0x7F) as u8,
                        ((q >> 7) & 0x7F) as u8,
                    ],
                );
            } else {
                self.maestro(out, 0x9F, &[run.len() as u8, channels[k].channel]);
                for p in run {
                    let q = p.quarter_us();
                    out.extend_from_slice(&[(q & 0x7F) as u8, ((q >> 7) & 0x7F) as u8]);
                }
            }
            k = end;
        }
    }

    /// Stops every channel's pulses.
    pub fn off(self, channels: &[ChannelSpec], out: &mut Vec<u8>) {
        for c in channels {
            match self {
                Controller::Maestro { .. } => self.maestro(out, 0x84, &[c.channel, 0, 0]),
                Controller::Ssc32 => {
                    let _ = write!(out, "#{}P0", c.channel);
                }
                Controller::Firmata => out.extend_from_slice(&[0xF4, c.channel, 0x01]),
            }
        }
        if self == Controller::Ssc32 && !channels.is_empty() {
            out.push(b'\r');
        }
    }

    /// Maestro Go Home: every channel to its configured home (or off). Other controllers have
    /// no home.
    pub fn home(self, out: &mut Vec<u8>) -> bool {
        if let Controller::Maestro { .. } = self {
            self.maestro(out, 0xA2, &[]);
            true
        } else {
            false
        }
    }

    /// Maestro Get Errors, answered by two bytes.
    pub fn get_errors(self, out: &mut Vec<u8>) -> bool {
        if let Controller::Maestro { .. } = self {
            self.maestro(out, 0xA1, &[]);
            true
        } else {
            false
        }
    }

    /// The bytes of a frame in which every channel changes, for the wire budget.
    pub fn frame_bytes(self, channels: &[ChannelSpec], move_ms: u32) -> usize {
        let mut out = Vec::new();
        let pulses: Vec<Pulse> = channels
            .iter()
            .map(|c| c.limits.clamp(c.limits.max_us()))
            .collect();
        self.targets(
            channels,
            &pulses,
            &vec![true; channels.len()],
            Some(move_ms),
            &mut out,
        );
        out.len()
    }
}

/// The Maestro's error bits, named (Maestro user's guide, "Error codes").
pub fn maestro_errors(bits: u16) -> String {
    const NAMES: [&str; 9] = [
        "serial signal error",
        "serial overrun error",
        "serial buffer full",
        "serial CRC error",
        "serial protocol error",
        "serial timeout",
        "script stack error",
        "script call stack error",
        "script program counter error",
    ];
    let named: Vec<&str> = NAMES
        .iter()
        .enumerate()
        .filter(|(k, _)| bits & (1 << k) != 0)
        .map(|(_, n)| *n)
        .collect();
    if named.is_empty() {
        format!("0x{bits:04x}")
    } else {
        named.join(", ")
    }
}
