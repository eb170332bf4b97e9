//! A servo controller's serial port and the thread that writes to it.
//!
//! The frame loop puts the newest targets in a single slot ([`Writer::offer`], which never
//! blocks on the port); the writer thread takes whatever is newest when it is ready, so a slow
//! or stalled port drops stale poses instead of queueing them. It sends only the channels that
//! changed, everything again every `keepalive`, and polls a Maestro's errors.
//!
//! A port that fails (USB unplugged, the device gone) is closed and looked for again with
//! backoff (0.25 s doubling to 5 s), by its path (a `/dev/serial/by-id/...` link survives
//! replugging) or by its USB ids. After every open: the controller's start bytes (speeds,
//! accelerations, Firmata's handshake and servo setup), then every channel at neutral, without
//! an SSC-32 move time; targets from the frame loop are taken again only once the frame loop has
//! seen the reopening (the open `epoch`) and restarted its channels from neutral, so the puppet
//! eases back from a safe pose instead of jumping.

use std::io::{Read, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use super::channel::{ChannelSpec, Pulse};
use super::protocol::{Controller, maestro_errors};
use crate::backoff::Backoff;
use crate::report;

/// Where the controller is.
#[derive(Debug, Clone, PartialEq)]
pub enum PortSpec {
    Path(PathBuf),
    Usb {
        vendor: u16,
        product: u16,
        serial: Option<String>,
        interface: Option<u8>,
    },
}

/// Why a controller's port could not be found, opened, started or written.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
    #[error(
        "no serial port on USB {vendor:04x}:{product:04x}{}",
        with_serial(serial)
    )]
    NoUsbPort {
        vendor: u16,
        product: u16,
        serial: Option<String>,
    },
    #[error("cannot open {}: {source}", path.display())]
    Open {
        path: PathBuf,
        source: serialport::Error,
    },
    #[error("no Firmata version report within {} ms: is StandardFirmata loaded, at 57600 baud?", timeout.as_millis())]
    NoFirmata { timeout: Duration },
    /// A read or write that failed; `doing` says which.
    #[error("{doing}: {source}")]
    Io {
        doing: &'static str,
        source: std::io::Error,
    },
    /// An error of the port at `path`, once it had been found.
    #[error("{}: {source}", path.display())]
    At {
        path: PathBuf,
        source: Box<PortError>,
    },
}

fn with_serial(serial: &Option<String>) -> String {
    serial
        .as_ref()
        .map(|s| format!(" with serial {s}"))
        .unwrap_or_default()
}

impl PortError {
    fn io(doing: &'static str) -> impl FnOnce(std::io::Error) -> PortError {
        move |source| PortError::Io { doing, source }
    }

    fn at(path: &std::path::Path) -> impl FnOnce(PortError) -> PortError + '_ {
        move |e| PortError::At {
            path: path.to_path_buf(),
            source: Box::new(e),
        }
    }
}

impl PortSpec {
    /// The port's path now.
    pub fn resolve(&self) -> Result<PathBuf, PortError> {
        match self {
            PortSpec::Path(p) => Ok(p.clone()),
            PortSpec::Usb {
                vendor,
                product,
                serial,
                interface,
            } => crate::devices::find_tty(
                std::path::Path::new(crate::devices::SYSFS_TTY),
                *vendor,
                *product,
                serial.as_deref(),
                *interface,
            )
            .ok_or_else(|| PortError::NoUsbPort {
                vendor: *vendor,
                product: *product,
                serial: serial.clone(),
            }),
        }
    }
}

impl std::fmt::Display for PortSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PortSpec::Path(p) => write!(f, "{}", p.display()),
            PortSpec::Usb {
                vendor,
                product,
                serial,
                ..
            } => {
                write!(f, "usb {vendor:04x}:{product:04x}")?;
                if let Some(s) = serial {
                    write!(f, " serial {s}")?;
                }
                Ok(())
            }
        }
    }
}

/// What to leave the servos doing when rigmap stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AtExit {
    /// Stop the pulses: hobby servos go limp (the default: nothing is left pushing).
    Off,
    /// Maestro Go Home: each channel to the home the Maestro is configured with.
    Home,
    /// Keep the last pulse.
    Hold,
}

impl AtExit {
    /// As the TOML writes it.
    pub fn name(self) -> &'static str {
        match self {
            AtExit::Off => "off",
            AtExit::Home => "home",
            AtExit::Hold => "hold",
        }
    }
}

/// A writer's settings, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct PortSettings {
    pub name: String,
    pub controller: Controller,
    pub port: PortSpec,
    pub baud: u32,
    /// Sorted by channel number.
    pub channels: Vec<ChannelSpec>,
    /// At most this many frames a second to the controller.
    pub rate_hz: f64,
    pub keepalive: Duration,
    /// Maestro: ask for errors this often.
    pub errors_every: Option<Duration>,
    pub at_exit: AtExit,
    /// Firmata: how long to wait for the board's version report after opening.
    pub handshake_timeout: Duration,
}

/// Counters and state, shared with the writer thread.
#[derive(Debug, Default)]
pub struct PortStatus {
    pub connected: AtomicBool,
    /// Successful opens so far.
    pub epoch: AtomicU64,
    pub bytes: AtomicU64,
    pub frames: AtomicU64,
    /// Failed opens, writes and handshakes.
    pub failures: AtomicU64,
    /// Errors a Maestro reported.
    pub controller_errors: AtomicU64,
    /// Get Errors polls with no reply.
    pub no_reply: AtomicU64,
    pub last_error: Mutex<String>,
}

impl PortStatus {
    fn fail(&self, why: &str) -> bool {
        self.failures.fetch_add(1, Ordering::Relaxed);
        let mut last = self.last_error.lock().unwrap_or_else(|p| p.into_inner());
        let new = *last != why;
        if new {
            last.clear();
            last.push_str(why);
        }
        new
    }
}

#[derive(Debug)]
struct Slot {
    pulses: Vec<Pulse>,
    /// The open epoch the frame loop computed these pulses for.
    epoch: u64,
    seq: u64,
    off: bool,
    /// Stop, leaving the servos so.
    exit: Option<AtExit>,
}

struct Shared {
    slot: Mutex<Slot>,
    wake: Condvar,
    status: PortStatus,
}

impl Shared {
    /// For `n` channels, nothing offered yet.
    fn new(n: usize) -> Shared {
        Shared {
            slot: Mutex::new(Slot {
                pulses: vec![Pulse::default(); n],
                epoch: 0,
                seq: 0,
                off: false,
                exit: None,
            }),
            wake: Condvar::new(),
            status: PortStatus::default(),
        }
    }
}

/// The writer thread's handle.
pub struct Writer {
    shared: Arc<Shared>,
    at_exit: AtExit,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Writer {
    pub fn start(settings: PortSettings) -> std::io::Result<Writer> {
        Writer::start_at(settings, None)
    }

    /// As [`Writer::start`]; the first opening commands `first` (one pulse per channel)
    /// instead of neutral.
    pub fn start_at(settings: PortSettings, first: Option<Vec<Pulse>>) -> std::io::Result<Writer> {
        let at_exit = settings.at_exit;
        let n = settings.channels.len();
        let shared = Arc::new(Shared::new(n));
        let thread = {
            let shared = shared.clone();
            std::thread::Builder::new()
                .name(format!("rigmap-servo-{}", settings.name))
                .spawn(move || supervise(settings, first, &shared))?
        };
        Ok(Writer {
            at_exit,
            shared,
            thread: Some(thread),
        })
    }

    pub fn status(&self) -> &PortStatus {
        &self.shared.status
    }

    /// The newest targets, computed for open `epoch`. Never waits on the port.
    pub fn offer(&self, pulses: &[Pulse], epoch: u64) {
        let mut s = self.shared.slot.lock().unwrap_or_else(|p| p.into_inner());
        s.pulses.copy_from_slice(pulses);
        s.epoch = epoch;
        s.seq += 1;
        s.off = false;
        self.shared.wake.notify_one();
    }

    /// Stop every channel's pulses until the next [`Writer::offer`].
    pub fn off(&self) {
        let mut s = self.shared.slot.lock().unwrap_or_else(|p| p.into_inner());
        s.off = true;
        s.seq += 1;
        self.shared.wake.notify_one();
    }

    /// Sends the at-exit command and stops the thread.
    pub fn finish(&mut self) {
        self.finish_with(self.at_exit);
    }

    /// Stops the thread, leaving the servos as `at_exit` says.
    pub fn finish_with(&mut self, at_exit: AtExit) {
        {
            let mut s = self.shared.slot.lock().unwrap_or_else(|p| p.into_inner());
            s.exit.get_or_insert(at_exit);
            self.shared.wake.notify_one();
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Writer {
    fn drop(&mut self) {
        self.finish();
    }
}

type Port = Box<dyn serialport::SerialPort>;

/// How often an idle port is checked for having gone.
const HEALTH_EVERY: Duration = Duration::from_millis(250);

fn open(settings: &PortSettings) -> Result<(Port, PathBuf), PortError> {
    let path = settings.port.resolve()?;
    let port = serialport::new(path.to_string_lossy(), settings.baud)
        .timeout(Duration::from_millis(50))
        .open()
        .map_err(|source| PortError::Open {
            path: path.clone(),
            source,
        })?;
    Ok((port, path))
}

/// Firmata: ask for the version and wait for `F9 major minor` (the board may also be
/// restarting, having been reset by the port opening).
fn firmata_handshake(port: &mut Port, timeout: Duration) -> Result<(u8, u8), PortError> {
    port.write_all(&[0xF9])
        .map_err(PortError::io("writing the version request"))?;
    let deadline = Instant::now() + timeout;
    let mut buf = [0u8; 64];
    let mut seen: heapless::Vec<u8, 3> = heapless::Vec::new();
    while Instant::now() < deadline {
        match port.read(&mut buf) {
            Ok(n) => {
                for &b in &buf[..n] {
                    if b == 0xF9 {
                        seen.clear();
                    }
                    if !seen.is_empty() || b == 0xF9 {
                        let _ = seen.push(b);
                    }
                    if seen.len() == 3 {
                        return Ok((seen[1], seen[2]));
                    }
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => return Err(PortError::io("reading the version report")(e)),
        }
    }
    Err(PortError::NoFirmata { timeout })
}

/// Opens, starts the controller, and puts every channel at neutral (or at `first`).
fn connect(
    settings: &PortSettings,
    first: Option<&[Pulse]>,
    out: &mut Vec<u8>,
) -> Result<(Port, PathBuf), PortError> {
    let (mut port, path) = open(settings)?;
    if settings.controller == Controller::Firmata {
        let (major, minor) = firmata_handshake(&mut port, settings.handshake_timeout)
            .map_err(PortError::at(&path))?;
        report::info(format_args!(
            "servo {}: {} speaks Firmata {major}.{minor}",
            settings.name,
            path.display()
        ));
    }
    out.clear();
    settings.controller.start(&settings.channels, out);
    let neutral: Vec<Pulse> = match first {
        Some(f) => f.to_vec(),
        None => settings
            .channels
            .iter()
            .map(|c| c.limits.clamp(c.neutral_us))
            .collect(),
    };
    settings.controller.targets(
        &settings.channels,
        &neutral,
        &vec![true; neutral.len()],
        None,
        out,
    );
    port.write_all(out)
        .map_err(PortError::io("writing the start"))
        .map_err(PortError::at(&path))?;
    Ok((port, path))
}

/// Runs the writer; a panic in it (a bug) restarts it, from the pulses the frame loop last
/// offered, so the servos neither freeze at a stale pose nor jump to neutral. Restarts back off
/// from 0.1 s to 5 s, so a bug that repeats cannot spin.
fn supervise(settings: PortSettings, first: Option<Vec<Pulse>>, shared: &Shared) {
    supervise_with(settings, first, shared, run)
}

fn supervise_with(
    settings: PortSettings,
    first: Option<Vec<Pulse>>,
    shared: &Shared,
    run: impl Fn(PortSettings, Option<Vec<Pulse>>, &Shared),
) {
    let mut first = first;
    let mut backoff = Backoff::new(
        Duration::from_millis(100),
        Duration::from_secs(5),
        Instant::now(),
    );
    loop {
        let s = settings.clone();
        let name = format!("servo {} writer", settings.name);
        if crate::guard::catch(&name, || run(s, first.take(), shared)).is_ok() {
            return;
        }
        shared.status.connected.store(false, Ordering::Relaxed);
        let slot = shared.slot.lock().unwrap_or_else(|p| p.into_inner());
        if slot.exit.is_some() {
            // Stopping anyway, and the writer cannot be trusted to say goodbye twice.
            return;
        }
        first = (slot.seq > 0).then(|| slot.pulses.clone());
        drop(slot);
        report::warn(format_args!(
            "servo {}: writer restarting in {:.1} s",
            settings.name,
            backoff.delay().as_secs_f64()
        ));
        backoff.failed(Instant::now());
        std::thread::sleep(backoff.wait(Instant::now()));
    }
}

fn run(settings: PortSettings, mut first: Option<Vec<Pulse>>, shared: &Shared) {
    let status = &shared.status;
    let n = settings.channels.len();
    let interval = Duration::from_secs_f64(1.0 / settings.rate_hz.max(0.1));
    let mut out: Vec<u8> = Vec::with_capacity(64 + 16 * n);
    let mut pulses = vec![Pulse::default(); n];
    let mut sent = vec![Pulse::default(); n];
    let mut changed = vec![false; n];
    let mut port: Option<Port> = None;
    // Reopening: 0.25 s doubling to 5 s.
    let mut backoff = Backoff::new(
        Duration::from_millis(250),
        Duration::from_secs(5),
        Instant::now(),
    );
    let mut seen_seq = 0;
    let mut last_sent = Instant::now();
    let mut last_full = Instant::now();
    let mut last_poll = Instant::now();
    let mut last_check = Instant::now();
    let mut was_off = false;
    loop {
        // Take the newest slot, or wait for one (or for a keep-alive, a poll, a retry).
        let (exit, off, fresh) = {
            let mut s = shared.slot.lock().unwrap_or_else(|p| p.into_inner());
            let wait = if port.is_none() {
                backoff.wait(Instant::now())
            } else {
                settings
                    .keepalive
                    .saturating_sub(last_full.elapsed())
                    .min(
                        settings
                            .errors_every
                            .map_or(Duration::MAX, |e| e.saturating_sub(last_poll.elapsed())),
                    )
                    .min(HEALTH_EVERY.saturating_sub(last_check.elapsed()))
            };
            if s.seq == seen_seq && s.exit.is_none() && !wait.is_zero() {
                s = shared
                    .wake
                    .wait_timeout(s, wait)
                    .unwrap_or_else(|p| p.into_inner())
                    .0;
            }
            let fresh = s.seq != seen_seq && s.epoch == status.epoch.load(Ordering::Relaxed);
            if fresh {
                seen_seq = s.seq;
                pulses.copy_from_slice(&s.pulses);
            }
            (s.exit, s.off, fresh)
        };
        if port.is_none() && exit.is_none() {
            if !backoff.due(Instant::now()) {
                continue;
            }
            match connect(&settings, first.as_deref(), &mut out) {
                Ok((p, path)) => {
                    status.bytes.fetch_add(out.len() as u64, Ordering::Relaxed);
                    status.epoch.fetch_add(1, Ordering::Relaxed);
                    status.connected.store(true, Ordering::Relaxed);
                    report::info(format_args!(
                        "servo {}: {} open, {} channels at {}",
                        settings.name,
                        path.display(),
                        n,
                        if first.is_some() {
                            "the pulses taken over"
                        } else {
                            "neutral"
                        }
                    ));
                    port = Some(p);
                    backoff.succeeded();
                    match first.take() {
                        Some(f) => sent.copy_from_slice(&f),
                        None => {
                            for (s, c) in sent.iter_mut().zip(&settings.channels) {
                                *s = c.limits.clamp(c.neutral_us);
                            }
                        }
                    }
                    // What the controller now has: a keep-alive before the next fresh frame
                    // repeats this, never a pose from before the port went.
                    pulses.copy_from_slice(&sent);
                    last_full = Instant::now();
                    last_sent = Instant::now();
                }
                Err(e) => {
                    if status.fail(&e.to_string()) {
                        report::warn(format_args!("servo {}: {e}; trying again", settings.name));
                    }
                    backoff.failed(Instant::now());
                }
            }
            continue;
        }
        let Some(p) = port.as_mut() else {
            // Exit with no port: nothing to tell the servos.
            break;
        };
        out.clear();
        if let Some(at_exit) = exit {
            match at_exit {
                AtExit::Off => settings.controller.off(&settings.channels, &mut out),
                AtExit::Home => {
                    settings.controller.home(&mut out);
                }
                AtExit::Hold => {}
            }
            let _ = p.write_all(&out).and_then(|_| p.flush());
            status.bytes.fetch_add(out.len() as u64, Ordering::Relaxed);
            break;
        }
        if off {
            if !was_off {
                settings.controller.off(&settings.channels, &mut out);
                was_off = true;
            }
        } else {
            let full = last_full.elapsed() >= settings.keepalive || was_off;
            if fresh || full {
                // No faster than the rate: a frame that comes early waits its turn.
                let since = last_sent.elapsed();
                if since < interval && !full {
                    std::thread::sleep(interval - since);
                }
                let mut any = false;
                for k in 0..n {
                    changed[k] = full || pulses[k] != sent[k];
                    any |= changed[k];
                }
                if any {
                    // The first move (to neutral, in `connect`) went without a move time.
                    let move_ms = Some(last_sent.elapsed().as_millis().clamp(10, 100) as u32);
                    settings.controller.targets(
                        &settings.channels,
                        &pulses,
                        &changed,
                        move_ms,
                        &mut out,
                    );
                    sent.copy_from_slice(&pulses);
                    status.frames.fetch_add(1, Ordering::Relaxed);
                }
                if full {
                    last_full = Instant::now();
                }
                was_off = false;
            }
        }
        let poll = settings
            .errors_every
            .is_some_and(|e| last_poll.elapsed() >= e);
        if poll {
            settings.controller.get_errors(&mut out);
            last_poll = Instant::now();
        }
        if out.is_empty() && last_check.elapsed() < HEALTH_EVERY {
            continue;
        }
        // With nothing to send, an empty write still tells a port that has gone (a hung-up
        // tty, a USB adapter unplugged, answers every write with EIO).
        last_check = Instant::now();
        let written = if out.is_empty() {
            // write_all would not call write at all.
            p.write(&[]).map(|_| ())
        } else {
            p.write_all(&out).and_then(|_| p.flush())
        };
        let result = written
            .map_err(PortError::io("write failed"))
            .and_then(|_| {
                status.bytes.fetch_add(out.len() as u64, Ordering::Relaxed);
                last_sent = Instant::now();
                if poll {
                    read_errors(p, &settings, status)
                } else {
                    Ok(())
                }
            });
        if let Err(e) = result {
            status.connected.store(false, Ordering::Relaxed);
            let why = format!("{}: {e}; reopening", settings.port);
            if status.fail(&why) {
                report::warn(format_args!("servo {}: {why}", settings.name));
            }
            port = None;
            backoff.lost(Instant::now());
        }
    }
    status.connected.store(false, Ordering::Relaxed);
}

/// Reads a Maestro's two-byte error reply. No reply is not a failure of the port (a TTL link
/// may have no receive line), but it is counted once as a note.
fn read_errors(
    port: &mut Port,
    settings: &PortSettings,
    status: &PortStatus,
) -> Result<(), PortError> {
    let mut reply = [0u8; 2];
    let mut got = 0;
    let deadline = Instant::now() + Duration::from_millis(100);
    while got < 2 && Instant::now() < deadline {
        match port.read(&mut reply[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => return Err(PortError::io("reading errors")(e)),
        }
    }
    if got == 2 {
        let bits = u16::from_le_bytes(reply);
        if bits != 0 {
            status.controller_errors.fetch_add(1, Ordering::Relaxed);
            report::warn(format_args!(
                "servo {}: the Maestro reports {}",
                settings.name,
                maestro_errors(bits)
            ));
        }
    } else if status.no_reply.fetch_add(1, Ordering::Relaxed) == 0 {
        report::warn(format_args!(
            "servo {}: no reply to Get Errors (is the controller's TX connected?)",
            settings.name
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Config, Overrides};
    use crate::output::OutputSettings;

    fn settings() -> PortSettings {
        let text = "[armature]\nfile = \"armatures/lamp.toml\"\n\n[[output.servo]]\ncontroller = \"maestro\"\nport = \"/dev/null\"\n[[output.servo.channel]]\nchannel = 0\nbone = \"base\"\n";
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/rigmap.toml");
        let c = Config::from_str(text, &root, &Overrides::default()).unwrap();
        match &c.outputs[0] {
            OutputSettings::Servo(s) => s.port.clone(),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_writer_that_panics_restarts_from_the_pulses_last_offered() {
        let shared = Shared::new(1);
        let offered = settings().channels[0].limits.clamp(1700.0);
        {
            let mut s = shared.slot.lock().unwrap();
            s.pulses[0] = offered;
            s.seq = 3;
        }
        let runs = std::sync::Mutex::new(Vec::new());
        supervise_with(settings(), None, &shared, |_, first, _| {
            let count = {
                let mut r = runs.lock().unwrap();
                r.push(first);
                r.len()
            };
            if count < 3 {
                panic!("a bug in the writer");
            }
        });
        let runs = runs.into_inner().unwrap();
        assert_eq!(runs, [None, Some(vec![offered]), Some(vec![offered])]);
        // Asked to exit meanwhile: a panicking writer is not started again.
        shared.slot.lock().unwrap().exit = Some(AtExit::Off);
        let again = std::sync::atomic::AtomicU32::new(0);
        supervise_with(settings(), None, &shared, |_, _, _| {
            again.fetch_add(1, Ordering::Relaxed);
            panic!("again");
        });
        assert_eq!(again.load(Ordering::Relaxed), 1);
    }
}
