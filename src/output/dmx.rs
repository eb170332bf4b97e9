//! DMX out over Ethernet: Art-Net or sACN (E1.31), for DMX servo decoders and lighting
//! consoles ([`crate::protocol::dmx`] for the packets).
//!
//! A channel is a servo channel in DMX values: an armature bone's angle about one axis mapped
//! linearly from `angle_deg` onto `value`, `invert`, `trim`, then slew-limited (`speed_deg_s`,
//! `accel_deg_s2`) and clamped to `limits` last, by the same code as servo channels
//! ([`crate::output::servo::channel`]): nothing can send a value outside the limits, a start
//! eases from neutral, tracking loss holds then eases to neutral. An 8-bit channel is one slot;
//! a 16-bit one is a coarse slot and the fine slot after it (`channel`, `channel + 1`), resolved
//! to the full 16 bits.
//!
//! The frame loop writes the universe into a slot; the output's own thread sends it at a steady
//! `rate_hz` (30 by default, at most 44, DMX512's own full-universe rate), whether it changed or
//! not: that is Art-Net's keep-alive (a node may drop a universe not refreshed within 4 s) and
//! sACN's (a receiver drops a source silent for 2.5 s) with room to spare, and a stall of the
//! frame loop never makes a receiver let go. Sequence numbers run 1–255 (Art-Net; 0 would
//! disable reordering at the receiver) and 0–255 (sACN). Pulses off (e-stop with `estop =
//! "off"`, shutdown): sending stops; an sACN source first sends three packets marked *stream
//! terminated*, as E1.31 asks, so receivers let go at once rather than after their time-out.
//! What a decoder then does with its servos (hold, park, go limp) is its own setting.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::servo::channel::{Channel, ChannelSpec, Pulse};
use super::{Output, OutputError, OutputFrame};
use crate::protocol::dmx::{self, SLOTS, STREAM_TERMINATED, SacnSource};
use crate::report;

/// Which protocol.
#[derive(Debug, Clone, PartialEq)]
pub enum Protocol {
    ArtNet,
    Sacn(SacnSource),
}

impl Protocol {
    pub fn name(&self) -> &'static str {
        match self {
            Protocol::ArtNet => "artnet",
            Protocol::Sacn(_) => "sacn",
        }
    }
}

/// A DMX channel: its first slot (0-based), 16-bit or not, and the servo channel it is (in DMX
/// values: an 8-bit value `v` is `v` "µs", a 16-bit one `v / 4`, so that a quarter-µs pulse is
/// one 16-bit step).
#[derive(Debug, Clone, PartialEq)]
pub struct DmxChannel {
    pub slot: u16,
    pub fine: bool,
    pub spec: ChannelSpec,
}

impl DmxChannel {
    /// Its first slot, with bit 15 set for a 16-bit channel: what a reload's hand-over matches
    /// (an 8-bit value is not a 16-bit one).
    pub fn key(&self) -> u16 {
        self.slot | (u16::from(self.fine) << 15)
    }

    /// The channel's value scale: "µs" per DMX value.
    pub fn unit(fine: bool) -> f64 {
        if fine { 0.25 } else { 1.0 }
    }

    /// Writes the pulse's value into the universe.
    fn write(&self, pulse: Pulse, universe: &mut [u8; SLOTS]) {
        let q = u32::from(pulse.quarter_us());
        let at = usize::from(self.slot);
        if self.fine {
            let v = q.min(0xFFFF);
            universe[at] = (v >> 8) as u8;
            if let Some(fine) = universe.get_mut(at + 1) {
                *fine = (v & 0xFF) as u8;
            }
        } else {
            universe[at] = ((q + 2) / 4).min(255) as u8;
        }
    }
}

/// `[[output.dmx]]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct DmxSettings {
    pub name: String,
    pub protocol: Protocol,
    pub target: SocketAddr,
    /// Art-Net: the Port-Address; sACN: the universe.
    pub universe: u16,
    pub rate_hz: f64,
    pub channels: Vec<DmxChannel>,
    pub safe_speed_deg_s: f64,
}

/// What the frame loop and the sender share.
struct Shared {
    universe: Mutex<[u8; SLOTS]>,
    /// Sending (pulses on).
    on: AtomicBool,
    stop: AtomicBool,
    sent: AtomicU64,
    failed: AtomicU64,
    last_error: Mutex<Option<std::io::ErrorKind>>,
}

pub struct DmxOutput {
    name: String,
    channels: Vec<Channel>,
    slots: Vec<DmxChannel>,
    universe: [u8; SLOTS],
    shared: Arc<Shared>,
    sender: Option<JoinHandle<()>>,
    safe_speed_deg_s: f64,
    off: bool,
}

impl DmxOutput {
    pub fn open(settings: &DmxSettings) -> Result<DmxOutput, OutputError> {
        DmxOutput::open_resuming(settings, &[])
    }

    /// Opens with the channels in `resume` (key, value as a pulse) starting there: a reload's
    /// replacement takes over where the servos are. A channel whose slot or resolution changed
    /// starts at neutral: its old value is in other units.
    pub fn open_resuming(
        settings: &DmxSettings,
        resume: &[(u16, Pulse)],
    ) -> Result<DmxOutput, OutputError> {
        // Broadcast only where the config opted in (the loader refuses a broadcast address
        // otherwise); multicast stays on the local network.
        let socket = super::udp_to(settings.target, true)?;
        let _ = socket.set_multicast_ttl_v4(1);
        let channels: Vec<Channel> = settings
            .channels
            .iter()
            .map(|c| {
                let pulse = resume.iter().find(|(key, _)| *key == c.key());
                Channel::resuming(c.spec.clone(), pulse.map(|p| p.1))
            })
            .collect();
        let mut universe = [0u8; SLOTS];
        for (c, d) in channels.iter().zip(&settings.channels) {
            d.write(c.pulse(), &mut universe);
        }
        let shared = Arc::new(Shared {
            universe: Mutex::new(universe),
            on: AtomicBool::new(true),
            stop: AtomicBool::new(false),
            sent: AtomicU64::new(0),
            failed: AtomicU64::new(0),
            last_error: Mutex::new(None),
        });
        let name = format!(
            "dmx {} ({} universe {} to {})",
            settings.name,
            settings.protocol.name(),
            settings.universe,
            settings.target
        );
        let sender = {
            let shared = Arc::clone(&shared);
            let protocol = settings.protocol.clone();
            let (universe_no, interval) = (
                settings.universe,
                Duration::from_secs_f64(1.0 / settings.rate_hz),
            );
            let label = name.clone();
            std::thread::Builder::new()
                .name("rigmap-dmx".into())
                .spawn(move || send_loop(socket, shared, protocol, universe_no, interval, label))
                .map_err(|source| OutputError::Writer {
                    name: settings.name.clone(),
                    source,
                })?
        };
        Ok(DmxOutput {
            name,
            channels,
            slots: settings.channels.clone(),
            universe,
            shared,
            sender: Some(sender),
            safe_speed_deg_s: settings.safe_speed_deg_s,
            off: false,
        })
    }

    /// Each channel's key ([`DmxChannel::key`]) and the value last commanded (as a pulse), for
    /// a reload.
    pub fn channel_values(&self) -> Vec<(u16, Pulse)> {
        self.slots
            .iter()
            .zip(&self.channels)
            .map(|(d, c)| (d.key(), c.pulse()))
            .collect()
    }

    /// The universe as last written (what the sender sends).
    pub fn universe(&self) -> &[u8; SLOTS] {
        &self.universe
    }

    pub fn settled(&self) -> bool {
        self.channels
            .iter()
            .all(|c| c.pulse() == c.spec.limits.clamp(c.spec.neutral_us))
    }

    /// Stops sending, without the stream-terminated packets (a reload's replacement takes
    /// over at once).
    pub fn close(&mut self) {
        self.stop(false);
    }

    /// Stops sending; an sACN source says so first.
    pub fn finish(&mut self) {
        self.stop(true);
    }

    fn stop(&mut self, terminate: bool) {
        if !terminate {
            // Stopping "on" first would make the sender terminate the stream.
            self.shared.stop.store(true, Ordering::SeqCst);
        } else {
            self.shared.on.store(false, Ordering::SeqCst);
            self.shared.stop.store(true, Ordering::SeqCst);
        }
        if let Some(t) = self.sender.take() {
            let _ = t.join();
        }
    }
}

impl Drop for DmxOutput {
    fn drop(&mut self) {
        if self.sender.is_some() {
            self.stop(true);
        }
    }
}

/// The sender: the universe at a steady rate until stopped.
fn send_loop(
    socket: UdpSocket,
    shared: Arc<Shared>,
    protocol: Protocol,
    universe: u16,
    interval: Duration,
    name: String,
) {
    let mut buf = Vec::with_capacity(dmx::SACN_PACKET_BYTES);
    let mut data = [0u8; SLOTS];
    let mut sequence: u8 = 0;
    let mut next = Instant::now();
    let mut was_on = true;
    let mut reported: Option<Instant> = None;
    loop {
        // `stop` first: a stop that turns `on` off before setting `stop` is then seen whole,
        // and its stream-terminated packets go out.
        let stop = shared.stop.load(Ordering::SeqCst);
        let on = shared.on.load(Ordering::SeqCst);
        if let Ok(u) = shared.universe.lock() {
            data = *u;
        }
        let mut packets = 0;
        let mut options = 0;
        if on {
            packets = 1;
        } else if was_on {
            // Just turned off: sACN says so three times; Art-Net just goes quiet.
            if let Protocol::Sacn(_) = protocol {
                packets = 3;
                options = STREAM_TERMINATED;
            }
        }
        was_on = on;
        for _ in 0..packets {
            sequence = match protocol {
                Protocol::ArtNet => sequence % 255 + 1,
                Protocol::Sacn(_) => sequence.wrapping_add(1),
            };
            match &protocol {
                Protocol::ArtNet => dmx::artdmx(&mut buf, sequence, universe, &data),
                Protocol::Sacn(source) => {
                    dmx::e131(&mut buf, source, sequence, options, universe, &data)
                }
            }
            match socket.send(&buf) {
                Ok(_) => {
                    shared.sent.fetch_add(1, Ordering::Relaxed);
                }
                Err(e) => {
                    shared.failed.fetch_add(1, Ordering::Relaxed);
                    if let Ok(mut last) = shared.last_error.lock() {
                        *last = Some(e.kind());
                    }
                    let now = Instant::now();
                    if reported.is_none_or(|r| now.duration_since(r) >= Duration::from_secs(10)) {
                        report::warn(format_args!("{name}: {e} (carrying on)"));
                        reported = Some(now);
                    }
                }
            }
        }
        if stop {
            return;
        }
        next += interval;
        let now = Instant::now();
        if next <= now {
            // Behind by more than a tick (the machine stalled): start the schedule again.
            next = now + interval;
        }
        std::thread::sleep(next - now);
    }
}

impl Output for DmxOutput {
    fn name(&self) -> &str {
        &self.name
    }

    fn send(&mut self, frame: &OutputFrame<'_>) {
        if frame.pulses_off {
            if !self.off {
                self.shared.on.store(false, Ordering::SeqCst);
                self.off = true;
            }
            return;
        }
        if self.off {
            // Values resume where they stopped, then ease.
            for c in &mut self.channels {
                c.restart_here();
            }
            self.off = false;
        }
        for (c, d) in self.channels.iter_mut().zip(&self.slots) {
            let bone = frame.pose.bones.get(c.spec.bone).filter(|b| b.driven);
            let pulse = c.step(bone, frame.intent, frame.dt_s, self.safe_speed_deg_s);
            d.write(pulse, &mut self.universe);
        }
        if let Ok(mut u) = self.shared.universe.lock() {
            *u = self.universe;
        }
        self.shared.on.store(true, Ordering::SeqCst);
    }

    fn channels(&self, each: &mut dyn FnMut(&super::ChannelState<'_>)) {
        for (c, d) in self.channels.iter().zip(&self.slots) {
            let u = DmxChannel::unit(d.fine);
            each(&super::ChannelState {
                number: d.slot + 1,
                bone: &c.spec.bone_name,
                axis: c.spec.axis.name(),
                angle_deg: c.angle_deg(),
                value: (f64::from(c.pulse().quarter_us()) / 4.0 / u).round(),
                min: c.spec.limits.min_us() / u,
                max: c.spec.limits.max_us() / u,
                unit: if d.fine { "16-bit" } else { "8-bit" },
                at_limit: c.at_limit(),
                slewing: c.slewing(),
            });
        }
    }

    fn status(&self, out: &mut String) {
        use std::fmt::Write as _;
        let s = &self.shared;
        let _ = write!(
            out,
            "{}: {}, {} sent, {} failed",
            self.name,
            if self.off { "off" } else { "sending" },
            s.sent.load(Ordering::Relaxed),
            s.failed.load(Ordering::Relaxed)
        );
        if let Ok(last) = s.last_error.lock()
            && let Some(kind) = *last
        {
            let _ = write!(out, " (last: {})", super::osc::why_failed(kind));
        }
    }
}

/// An sACN component identifier that stays the same for the same output on the same box
/// (E1.31 asks for one per source, kept across restarts): a name-based UUID (version 5 layout)
/// from the machine's id, the output's name and its universe.
pub fn cid_for(name: &str, universe: u16) -> [u8; 16] {
    use sha2::Digest as _;
    let machine = std::fs::read_to_string("/etc/machine-id").unwrap_or_default();
    let mut h = sha2::Sha256::new();
    h.update(b"rigmap sACN source\0");
    h.update(machine.trim().as_bytes());
    h.update(b"\0");
    h.update(name.as_bytes());
    h.update(universe.to_be_bytes());
    let d = h.finalize();
    let mut cid = [0u8; 16];
    cid.copy_from_slice(&d[..16]);
    cid[6] = (cid[6] & 0x0F) | 0x50;
    cid[8] = (cid[8] & 0x3F) | 0x80;
    cid
}
