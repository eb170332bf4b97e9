//! systemd's notify protocol: `READY=1`, `RELOADING=1`, `STOPPING=1`, `WATCHDOG=1` and
//! `STATUS=...` as datagrams to `$NOTIFY_SOCKET` (a path, or `@name` in the abstract namespace).
//! Without `NOTIFY_SOCKET` every call does nothing. Written here rather than taken from a crate
//! because the watchdog and status are sent from the frame loop, which must not allocate: the
//! status is formatted into a buffer kept between calls.

use std::fmt::Write as _;
use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::time::Duration;

pub struct Notifier {
    socket: Option<(UnixDatagram, SocketAddr)>,
    watchdog: Option<Duration>,
    buf: String,
}

impl Notifier {
    /// From `NOTIFY_SOCKET`, `WATCHDOG_USEC` and `WATCHDOG_PID` (the watchdog is ours only if
    /// that pid is ours, or unset).
    pub fn from_env() -> Notifier {
        let socket = std::env::var_os("NOTIFY_SOCKET").and_then(|path| {
            let path = path.to_string_lossy().into_owned();
            let addr = if let Some(name) = path.strip_prefix('@') {
                use std::os::linux::net::SocketAddrExt;
                SocketAddr::from_abstract_name(name.as_bytes()).ok()?
            } else {
                SocketAddr::from_pathname(&path).ok()?
            };
            Some((UnixDatagram::unbound().ok()?, addr))
        });
        let ours = std::env::var("WATCHDOG_PID")
            .ok()
            .is_none_or(|p| p.trim() == std::process::id().to_string());
        let watchdog = std::env::var("WATCHDOG_USEC")
            .ok()
            .and_then(|v| v.trim().parse::<u64>().ok())
            .filter(|&us| us > 0 && ours)
            .map(Duration::from_micros);
        Notifier {
            socket,
            watchdog,
            buf: String::with_capacity(256),
        }
    }

    pub fn enabled(&self) -> bool {
        self.socket.is_some()
    }

    /// How often to send `WATCHDOG=1`: half the watchdog interval, if there is one.
    pub fn watchdog_every(&self) -> Option<Duration> {
        self.watchdog.map(|w| w / 2)
    }

    fn send(&self, message: &[u8]) {
        if let Some((s, addr)) = &self.socket {
            let _ = s.send_to_addr(message, addr);
        }
    }

    pub fn ready(&self) {
        self.send(b"READY=1");
    }

    pub fn reloading(&self) {
        self.send(b"RELOADING=1");
    }

    pub fn stopping(&self) {
        self.send(b"STOPPING=1");
    }

    pub fn watchdog(&self) {
        self.send(b"WATCHDOG=1");
    }

    /// `STATUS=` and the formatted text.
    pub fn status(&mut self, args: std::fmt::Arguments<'_>) {
        if self.socket.is_none() {
            return;
        }
        self.buf.clear();
        self.buf.push_str("STATUS=");
        let _ = self.buf.write_fmt(args);
        if let Some((s, addr)) = &self.socket {
            let _ = s.send_to_addr(self.buf.as_bytes(), addr);
        }
    }
}
