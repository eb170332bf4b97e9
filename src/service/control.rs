//! Control over OSC: the e-stop. `[service] control` names the address to listen on; nothing
//! listens without it. OSC has no authentication and a UDP source address can be forged, so:
//!
//! - a message from an address outside `[service] allow` is dropped, counted, and logged at
//!   most every 10 s;
//! - **engaging** the e-stop needs nothing more (stopping is always safe):
//!   `/rigmap/estop` with no argument, or with a non-zero number or true;
//! - **releasing** it needs the shared secret (`[service] secret` or `secret_file`): only an
//!   authenticated message releases, and an e-stop engaged locally (SIGUSR1) is released only
//!   locally (SIGUSR2).
//!
//! # Format of an authenticated message
//!
//! `/rigmap/release ,hs STAMP MAC` (or `/rigmap/estop ,hs STAMP MAC` to engage), where STAMP is
//! the sender's clock in milliseconds since the Unix epoch (an `h` or an `i`), and MAC is the
//! HMAC-SHA256 of the text `ADDRESS\nSTAMP` (the address, a newline, the stamp in decimal) under
//! the secret, as 64 lowercase hexadecimal digits (an `s`). A stamp is accepted once: it must be
//! later than the last one accepted and than the moment the service started, and within
//! `[service] auth_window_s` of the box's clock (30 s by default; 0 turns the clock check off,
//! for a box whose clock is not set, leaving only the order of stamps). A replayed message is
//! therefore refused.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use rosc::{OscMessage, OscPacket, OscType};

use crate::allow::Allow;
use crate::auth::Secret;
use crate::report;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    Estop,
    Release,
}

/// A command and whether it carried a valid MAC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Request {
    pub command: Command,
    pub authenticated: bool,
}

/// Who may send what.
#[derive(Debug, Clone, PartialEq)]
pub struct Access {
    pub allow: Allow,
    pub secret: Option<Secret>,
    /// How far a stamp may be from the box's clock; zero: not checked.
    pub window: Duration,
}

pub struct Control {
    socket: UdpSocket,
    access: Access,
    buf: Vec<u8>,
    /// The last stamp accepted; stamps at or before it are replays.
    last_stamp_ms: i64,
    pub ignored: u64,
    /// When each kind of refusal was last logged: each kind at most every 10 s.
    reported: Vec<(&'static str, Instant)>,
}

fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

impl Control {
    pub fn bind(addr: SocketAddr, access: Access) -> std::io::Result<Control> {
        let socket = UdpSocket::bind(addr)?;
        socket.set_nonblocking(true)?;
        Ok(Control {
            socket,
            access,
            buf: vec![0; 1536],
            // Nothing signed before the service started is taken: a message captured before a
            // restart cannot be replayed after it.
            last_stamp_ms: now_ms(),
            ignored: 0,
            reported: Vec::new(),
        })
    }

    /// A reload's new allow list and secret; stamps already seen stay seen.
    pub fn set_access(&mut self, access: Access) {
        self.access = access;
    }

    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    fn refuse(&mut self, kind: &'static str, from: std::net::IpAddr) {
        self.ignored += 1;
        let now = Instant::now();
        let due = match self.reported.iter_mut().find(|(k, _)| *k == kind) {
            Some((_, at)) if at.elapsed() < Duration::from_secs(10) => false,
            Some((_, at)) => {
                *at = now;
                true
            }
            None => {
                self.reported.push((kind, now));
                true
            }
        };
        if due {
            report::warn(format_args!(
                "control: ignored a message from {from}: {kind} ({} ignored so far)",
                self.ignored
            ));
        }
    }

    /// The next request waiting, if any. Never blocks.
    pub fn poll(&mut self) -> Option<Request> {
        loop {
            let (n, from) = self.socket.recv_from(&mut self.buf).ok()?;
            if !self.access.allow.contains(from.ip()) {
                self.refuse("the host is not in [service] allow", from.ip());
                continue;
            }
            let Ok(packet) = crate::protocol::osc::decode(&self.buf[..n]) else {
                self.refuse("not OSC", from.ip());
                continue;
            };
            let Some(m) = first_message(&packet) else {
                continue;
            };
            match self.request(m) {
                Ok(Some(r)) => return Some(r),
                Ok(None) => {}
                Err(why) => self.refuse(why, from.ip()),
            }
        }
    }

    fn request(&mut self, m: &OscMessage) -> Result<Option<Request>, &'static str> {
        let command = match m.addr.as_str() {
            "/rigmap/release" => Command::Release,
            "/rigmap/estop" => Command::Estop,
            _ => return Ok(None),
        };
        let stamp = match m.args.first() {
            Some(OscType::Long(s)) => Some(*s),
            Some(OscType::Int(s)) => Some(i64::from(*s)),
            _ => None,
        };
        let mac = match m.args.get(1) {
            Some(OscType::String(s)) => Some(s.as_str()),
            _ => None,
        };
        if let (Some(stamp), Some(mac), 2) = (stamp, mac, m.args.len()) {
            let Some(secret) = &self.access.secret else {
                return Err("a signed message, but no [service] secret is set");
            };
            if !secret.verify(&m.addr, stamp, mac) {
                return Err("its MAC is wrong (another secret, or a changed message)");
            }
            if stamp <= self.last_stamp_ms {
                return Err("its stamp was used before (a replay), or is older than the service");
            }
            if !self.access.window.is_zero()
                && (stamp - now_ms()).unsigned_abs() > self.access.window.as_millis() as u64
            {
                return Err("its stamp is too far from this box's clock ([service] auth_window_s)");
            }
            self.last_stamp_ms = stamp;
            return Ok(Some(Request {
                command,
                authenticated: true,
            }));
        }
        // Unsigned: `/rigmap/estop` engages with no argument or a true one; `/rigmap/estop 0`
        // and `/rigmap/release` ask to release, which the service refuses unauthenticated.
        let command = match (command, m.args.first()) {
            (Command::Estop, Some(a)) if !truthy(a) => Command::Release,
            (c, _) => c,
        };
        Ok(Some(Request {
            command,
            authenticated: false,
        }))
    }
}

fn first_message(packet: &OscPacket) -> Option<&OscMessage> {
    match packet {
        OscPacket::Message(m) => Some(m),
        OscPacket::Bundle(b) => b.content.iter().find_map(first_message),
    }
}

fn truthy(a: &OscType) -> bool {
    match a {
        OscType::Int(i) => *i != 0,
        OscType::Long(i) => *i != 0,
        OscType::Float(f) => *f != 0.0,
        OscType::Double(f) => *f != 0.0,
        OscType::Bool(b) => *b,
        _ => true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn control(secret: Option<&[u8]>, window_s: u64) -> Control {
        Control::bind(
            "127.0.0.1:0".parse().unwrap(),
            Access {
                allow: Allow::loopback(),
                secret: secret.map(|s| Secret::new(s.to_vec())),
                window: Duration::from_secs(window_s),
            },
        )
        .unwrap()
    }

    fn signed(addr: &str, stamp: i64, mac: String) -> OscMessage {
        OscMessage {
            addr: addr.into(),
            args: vec![OscType::Long(stamp), OscType::String(mac)],
        }
    }

    #[test]
    fn signed_releases_are_checked_and_never_replayed() {
        let secret = Secret::new(b"sesame".to_vec());
        let mut c = control(Some(b"sesame"), 30);
        let now = now_ms() + 5;
        let release = |stamp| {
            signed(
                "/rigmap/release",
                stamp,
                secret.sign("/rigmap/release", stamp),
            )
        };
        assert_eq!(
            c.request(&release(now)),
            Ok(Some(Request {
                command: Command::Release,
                authenticated: true
            }))
        );
        assert!(c.request(&release(now)).is_err(), "a replay");
        assert!(c.request(&release(now - 1)).is_err(), "an older stamp");
        assert!(
            c.request(&release(now + 120_000)).is_err(),
            "outside the window"
        );
        // A MAC made for another address or stamp, or with another secret.
        let other = Secret::new(b"open".to_vec());
        assert!(
            c.request(&signed(
                "/rigmap/release",
                now + 10,
                other.sign("/rigmap/release", now + 10)
            ))
            .is_err()
        );
        assert!(
            c.request(&signed(
                "/rigmap/release",
                now + 11,
                secret.sign("/rigmap/estop", now + 11)
            ))
            .is_err()
        );
        assert!(
            c.request(&signed("/rigmap/release", now + 12, "zz".into()))
                .is_err()
        );
        // Before the service started: refused even within the window.
        let mut c = control(Some(b"sesame"), 30);
        assert!(c.request(&release(now_ms() - 1000)).is_err());
        // No secret configured: a signed message is refused, an unsigned one is only a request.
        let mut c = control(None, 30);
        assert!(c.request(&release(now_ms() + 5)).is_err());
        let unsigned = OscMessage {
            addr: "/rigmap/estop".into(),
            args: vec![OscType::Int(0)],
        };
        assert_eq!(
            c.request(&unsigned),
            Ok(Some(Request {
                command: Command::Release,
                authenticated: false
            }))
        );
    }

    #[test]
    fn a_zero_window_checks_only_the_order_of_stamps() {
        let secret = Secret::new(b"sesame".to_vec());
        let mut c = control(Some(b"sesame"), 0);
        let far = now_ms() + 86_400_000;
        let m = signed("/rigmap/estop", far, secret.sign("/rigmap/estop", far));
        assert!(c.request(&m).unwrap().unwrap().authenticated);
        assert!(c.request(&m).is_err());
    }
}
