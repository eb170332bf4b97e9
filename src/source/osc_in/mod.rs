//! Skeletons from other trackers over OSC.
//!
//! # Formats
//!
//! - **OSCeleton** (`format = "osceleton"`, the NiTE skeleton, profile `nite`):
//!   `/joint s i f f f` (joint name, user id, x, y, z), `/new_user i`, `/new_skel i`,
//!   `/lost_user i`, one bundle per user per frame (loose messages work too). Coordinates are
//!   OSCeleton's normalised ones by default, `x, y ∈ 0..1`, `z ∈ 0..7.8`, which it makes from
//!   OpenNI's millimetres as `(1280 − X)/2560`, `(1280 − Y)/2560`, `Z/1280`, so rigmap turns
//!   them back into millimetres exactly; with `coordinates = "millimetres"` they are taken as
//!   OpenNI's real-world millimetres (OSCeleton's `-xr`). OSCeleton sends only joints it is
//!   sure of; a joint missing from a frame is untracked in that frame.
//! - **NI mate** (`format = "nimate"`, profile `nite`): one message per joint, the address
//!   its name (`/Left_Hand f f f`, also `/left_hand`), then `/NI_mate_sync` at the end of a
//!   frame; positions in metres (or `scale` metres per unit), one user.
//! - **KinectV2-OSC** (`format = "kinectv2"`, profile `kinect-v2`):
//!   `/bodies/{id}/joints/{JointType} f f f s`, camera space in metres, the state
//!   `Tracked`, `Inferred` or `NotTracked`.
//!
//! Sensor coordinates (+X the sensor's left, +Y up, +Z away from the sensor, as OpenNI and
//! the Kinect SDK have them) become performer space by half a revolution about +Y. If left
//! and right come out exchanged (a tracker set to mirror), `mirror = true` swaps them back.
//!
//! # Users
//!
//! Several performers may be tracked at once; one is followed (`follow`): `"first"`, the one
//! tracked longest; `"nearest"`, the one nearest the sensor's centre line (switching only when
//! another is nearer by 0.25 m, so two performers side by side do not flicker); or a user id.
//! A user is lost on `/lost_user`, or after `lost_after_ms` without a frame.
//!
//! Malformed packets (truncated, wrong argument types, non-finite numbers, unknown addresses)
//! are counted in [`OscStats`] and dropped, never fatal. At most [`MAX_USERS`] users are kept,
//! so a flood of user ids cannot grow memory. The receiving thread keeps only the newest frame:
//! a consumer that reads slowly gets the latest pose, never a backlog.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

pub use super::follow::{Follow, MAX_USERS};
use super::mailbox::Mailbox;
use super::{Event, Source, SourceError};
use crate::protocol::osceleton::Coordinates;
use crate::report;
use crate::skeleton::Profile;
use crate::worker::Worker;

mod assembler;

pub use assembler::Assembler;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Format {
    OsCeleton {
        coordinates: Coordinates,
    },
    NiMate {
        metres_per_unit: f64,
    },
    KinectV2,
    /// The VMC protocol's humanoid (see `assembler/vmc.rs`), profile `kinect-v2`.
    Vmc,
}

impl Format {
    pub fn profile(self) -> Profile {
        match self {
            Format::OsCeleton { .. } | Format::NiMate { .. } => Profile::Nite,
            Format::KinectV2 | Format::Vmc => Profile::KinectV2,
        }
    }
}

/// `[source]` for OSC input, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct OscSettings {
    pub bind: SocketAddr,
    pub format: Format,
    pub follow: Follow,
    pub mirror: bool,
    pub lost_after_s: f64,
    /// Whose frames are taken; `None` until the config resolves its default (the loopback
    /// and `[service] allow`), and the loopback alone if it never does.
    pub allow: Option<crate::allow::Allow>,
}

impl Default for OscSettings {
    fn default() -> OscSettings {
        OscSettings {
            bind: "127.0.0.1:7110".parse().expect("address"),
            format: Format::OsCeleton {
                coordinates: Coordinates::Normalized,
            },
            follow: Follow::First,
            mirror: false,
            lost_after_s: 1.0,
            allow: None,
        }
    }
}

/// Counters, shared with the receiving thread.
#[derive(Debug, Default)]
pub struct OscStats {
    pub packets: AtomicU64,
    pub frames: AtomicU64,
    /// Not OSC at all, or truncated.
    pub malformed: AtomicU64,
    /// OSC, but with the wrong arguments for its address.
    pub bad_arguments: AtomicU64,
    /// Arguments that are NaN or infinite.
    pub non_finite: AtomicU64,
    /// Addresses no format of ours uses.
    pub unknown: AtomicU64,
    /// Users beyond [`MAX_USERS`], ignored.
    pub too_many_users: AtomicU64,
    /// Datagrams from hosts outside `[source] allow`, dropped unread.
    pub refused: AtomicU64,
    /// Datagrams whose handling hit a bug (a panic), dropped.
    pub panics: AtomicU64,
}

impl OscStats {
    fn add(c: &AtomicU64) {
        c.fetch_add(1, Ordering::Relaxed);
    }

    pub fn get(c: &AtomicU64) -> u64 {
        c.load(Ordering::Relaxed)
    }
}

/// The OSC source: a UDP socket and a thread running an [`Assembler`].
pub struct OscSource {
    profile: Profile,
    local: SocketAddr,
    mailbox: Arc<Mailbox>,
    stats: Arc<OscStats>,
    /// The receiving thread, stopped when the source is dropped.
    _worker: Worker,
}

impl OscSource {
    /// Binds and starts receiving.
    pub fn open(settings: OscSettings) -> Result<OscSource, SourceError> {
        let socket = UdpSocket::bind(settings.bind).map_err(|e| SourceError::Open {
            source_name: "osc".into(),
            message: format!("cannot listen on {}: {e}", settings.bind),
        })?;
        socket
            .set_read_timeout(Some(Duration::from_millis(50)))
            .map_err(|e| SourceError::Open {
                source_name: "osc".into(),
                message: e.to_string(),
            })?;
        let local = socket.local_addr().map_err(|e| SourceError::Open {
            source_name: "osc".into(),
            message: e.to_string(),
        })?;
        let stats = Arc::new(OscStats::default());
        let mailbox = Arc::new(Mailbox::new());
        let profile = settings.format.profile();
        let worker = {
            let (stats, mailbox) = (stats.clone(), mailbox.clone());
            Worker::spawn("rigmap-osc-in", move |stop| {
                mailbox.guard("osc input", || {
                    receive(socket, settings, stats, &mailbox, stop)
                })
            })
            .map_err(|e| SourceError::Open {
                source_name: "osc".into(),
                message: e.to_string(),
            })?
        };
        Ok(OscSource {
            profile,
            local,
            mailbox,
            stats,
            _worker: worker,
        })
    }

    /// The address actually bound (port 0 in the settings picks a free one).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    pub fn stats(&self) -> &OscStats {
        &self.stats
    }
}

fn receive(
    socket: UdpSocket,
    settings: OscSettings,
    stats: Arc<OscStats>,
    mailbox: &Mailbox,
    stop: Arc<AtomicBool>,
) {
    let allow = settings
        .allow
        .clone()
        .unwrap_or_else(crate::allow::Allow::loopback);
    let mut assembler = Assembler::new(settings.clone(), stats.clone());
    // The largest UDP payload: nothing larger can arrive, so nothing is cut short.
    let mut buf = vec![0u8; 65_536];
    let start = Instant::now();
    let mut reported: Option<Instant> = None;
    while !stop.load(Ordering::Relaxed) {
        let now = start.elapsed().as_secs_f64();
        let mut deliver = |e: Event| mailbox.deliver(e);
        match socket.recv_from(&mut buf) {
            Ok((_, from)) if !allow.contains(from.ip()) => {
                OscStats::add(&stats.refused);
                if reported.is_none_or(|r| r.elapsed() >= Duration::from_secs(10)) {
                    reported = Some(Instant::now());
                    report::warn(format_args!(
                        "osc input: ignored frames from {} (not in [source] allow; {} ignored so far)",
                        from.ip(),
                        OscStats::get(&stats.refused)
                    ));
                }
            }
            Ok((n, _from)) => {
                let handled = crate::guard::catch("osc input", || {
                    assembler.packet(&buf[..n], now, &mut deliver)
                });
                if handled.is_err() {
                    // Its state may be half-updated: start afresh; users are found again from
                    // the next frames.
                    OscStats::add(&stats.panics);
                    assembler = Assembler::new(settings.clone(), stats.clone());
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                assembler.tick(now, &mut deliver)
            }
            // Other errors (an ICMP refusal echoed back) are not fatal for a listener.
            Err(_) => {}
        }
    }
}

impl Source for OscSource {
    fn profile(&self) -> Profile {
        self.profile
    }

    fn name(&self) -> String {
        format!("osc {}", self.local)
    }

    fn next(&mut self, timeout: Duration) -> Result<Option<Event>, SourceError> {
        // The receiving thread never fails: a socket error is not fatal for a listener.
        self.mailbox
            .next(timeout)
            .map_err(|stopped| SourceError::Open {
                source_name: "osc".into(),
                message: stopped.0,
            })
    }
}
