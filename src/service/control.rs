//! Control over OSC: e-stop and release, from allowed addresses only (OSC has no
//! authentication). `[service] control` names the address to listen on; nothing listens
//! without it.
//!
//! - `/rigmap/estop` with no argument, or a non-zero number, or true: engage;
//!   with 0 or false: release.
//! - `/rigmap/release`: release.
//!
//! A message from an address not in `[service] allow` is dropped, counted, and logged at most
//! every 10 s.

use std::net::{IpAddr, SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use rosc::{OscPacket, OscType};

use crate::report;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    Estop,
    Release,
}

pub struct Control {
    socket: UdpSocket,
    allow: Vec<IpAddr>,
    buf: Vec<u8>,
    pub ignored: u64,
    reported: Option<Instant>,
}

impl Control {
    pub fn bind(addr: SocketAddr, allow: Vec<IpAddr>) -> Result<Control, String> {
        let socket = UdpSocket::bind(addr)
            .map_err(|e| format!("service.control {addr}: cannot listen: {e}"))?;
        socket
            .set_nonblocking(true)
            .map_err(|e| format!("service.control {addr}: {e}"))?;
        Ok(Control {
            socket,
            allow,
            buf: vec![0; 1536],
            ignored: 0,
            reported: None,
        })
    }

    pub fn set_allow(&mut self, allow: Vec<IpAddr>) {
        self.allow = allow;
    }

    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    /// The next command waiting, if any. Never blocks.
    pub fn poll(&mut self) -> Option<Command> {
        loop {
            let (n, from) = self.socket.recv_from(&mut self.buf).ok()?;
            if !self.allow.contains(&from.ip()) {
                self.ignored += 1;
                if self
                    .reported
                    .is_none_or(|r| r.elapsed() >= Duration::from_secs(10))
                {
                    self.reported = Some(Instant::now());
                    report::warn(format_args!(
                        "control: ignored a message from {} (not in [service] allow; {} ignored so far)",
                        from.ip(),
                        self.ignored
                    ));
                }
                continue;
            }
            let Ok(packet) = crate::osc_wire::decode(&self.buf[..n]) else {
                continue;
            };
            if let Some(c) = command(&packet) {
                return Some(c);
            }
        }
    }
}

fn command(packet: &OscPacket) -> Option<Command> {
    match packet {
        OscPacket::Bundle(b) => b.content.iter().find_map(command),
        OscPacket::Message(m) => match (m.addr.as_str(), m.args.first()) {
            ("/rigmap/release", _) => Some(Command::Release),
            ("/rigmap/estop", None) => Some(Command::Estop),
            ("/rigmap/estop", Some(a)) => {
                let on = match a {
                    OscType::Int(i) => *i != 0,
                    OscType::Long(i) => *i != 0,
                    OscType::Float(f) => *f != 0.0,
                    OscType::Double(f) => *f != 0.0,
                    OscType::Bool(b) => *b,
                    _ => true,
                };
                Some(if on { Command::Estop } else { Command::Release })
            }
            _ => None,
        },
    }
}
