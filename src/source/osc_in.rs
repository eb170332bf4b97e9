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

use nalgebra::Point3;
use rosc::{OscMessage, OscPacket, OscType};

use super::follow::Follower;
pub use super::follow::{Follow, MAX_USERS};
use super::mailbox::Mailbox;
use super::{Event, Source, SourceError};
use crate::protocol::osceleton::{self, Coordinates, sensor_to_performer};
use crate::report;
use crate::skeleton::Profile;
use crate::skeleton::frame::{INFERRED, JointSample, NOT_TRACKED, SkeletonFrame, TRACKED};
use crate::worker::Worker;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Format {
    OsCeleton { coordinates: Coordinates },
    NiMate { metres_per_unit: f64 },
    KinectV2,
}

impl Format {
    pub fn profile(self) -> Profile {
        match self {
            Format::OsCeleton { .. } | Format::NiMate { .. } => Profile::Nite,
            Format::KinectV2 => Profile::KinectV2,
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

/// How joints make frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Assembly {
    /// A bundle is a frame.
    Bundle,
    /// Loose messages: a frame ends when a joint repeats or every joint has come.
    Loose,
    /// A frame ends at a sync message (NI mate), or when a joint repeats.
    UntilSync,
}

impl Assembly {
    fn of(in_bundle: bool) -> Assembly {
        if in_bundle {
            Assembly::Bundle
        } else {
            Assembly::Loose
        }
    }
}

/// A user's frame in the making.
#[derive(Debug, Clone)]
struct User {
    id: u32,
    partial: SkeletonFrame,
    /// Bit per joint set in `partial`.
    seen: u32,
}

/// Decoding and frame assembly, with no socket: fed packets, it hands out events. The UDP
/// source runs one in its thread; tests and benchmarks feed it directly.
pub struct Assembler {
    settings: OscSettings,
    profile: Profile,
    users: Vec<User>,
    follower: Follower,
    stats: Arc<OscStats>,
    /// Joints of the profile by the format's names.
    names: &'static [(&'static str, &'static str)],
}

const NIMATE_NAMES: [(&str, &str); 15] = [
    ("head", "head"),
    ("neck", "neck"),
    ("torso", "torso"),
    ("left_shoulder", "left_shoulder"),
    ("left_elbow", "left_elbow"),
    ("left_hand", "left_hand"),
    ("right_shoulder", "right_shoulder"),
    ("right_elbow", "right_elbow"),
    ("right_hand", "right_hand"),
    ("left_hip", "left_hip"),
    ("left_knee", "left_knee"),
    ("left_foot", "left_foot"),
    ("right_hip", "right_hip"),
    ("right_knee", "right_knee"),
    ("right_foot", "right_foot"),
];

fn float(arg: &OscType) -> Option<f64> {
    match *arg {
        OscType::Float(f) => Some(f64::from(f)),
        OscType::Double(d) => Some(d),
        OscType::Int(i) => Some(f64::from(i)),
        OscType::Long(l) => Some(l as f64),
        _ => None,
    }
}

fn int(arg: &OscType) -> Option<i64> {
    match *arg {
        OscType::Int(i) => Some(i64::from(i)),
        OscType::Long(l) => Some(l),
        OscType::Float(f) if f.fract() == 0.0 => Some(f as i64),
        _ => None,
    }
}

impl Assembler {
    pub fn new(settings: OscSettings, stats: Arc<OscStats>) -> Assembler {
        let names: &'static [(&'static str, &'static str)] = match settings.format {
            Format::OsCeleton { .. } => &osceleton::JOINTS,
            Format::NiMate { .. } => &NIMATE_NAMES,
            Format::KinectV2 => &[],
        };
        let follower = Follower::new(settings.follow, settings.lost_after_s);
        Assembler {
            profile: settings.format.profile(),
            settings,
            users: Vec::with_capacity(MAX_USERS),
            follower,
            stats,
            names,
        }
    }

    pub fn profile(&self) -> Profile {
        self.profile
    }

    pub fn followed(&self) -> Option<u32> {
        self.follower.followed()
    }

    /// Users currently known.
    pub fn users(&self) -> impl Iterator<Item = u32> + '_ {
        self.users.iter().map(|u| u.id)
    }

    /// One UDP datagram.
    pub fn packet(&mut self, bytes: &[u8], now_s: f64, out: &mut dyn FnMut(Event)) {
        OscStats::add(&self.stats.packets);
        match crate::protocol::osc::decode(bytes) {
            Ok(packet) => {
                let mut touched: heapless::Vec<u32, MAX_USERS> = heapless::Vec::new();
                let in_bundle = matches!(packet, OscPacket::Bundle(_));
                self.walk(&packet, now_s, in_bundle, &mut touched, out, 0);
                // A bundle is a frame for each user it carried.
                for id in touched {
                    self.finish(id, now_s, out);
                }
            }
            Err(_) => OscStats::add(&self.stats.malformed),
        }
        self.tick(now_s, out);
    }

    fn walk(
        &mut self,
        p: &OscPacket,
        now_s: f64,
        in_bundle: bool,
        touched: &mut heapless::Vec<u32, MAX_USERS>,
        out: &mut dyn FnMut(Event),
        depth: usize,
    ) {
        match p {
            OscPacket::Message(m) => self.message(m, now_s, in_bundle, touched, out),
            // protocol::osc refused deeper nests before decoding; this bound is the second line.
            OscPacket::Bundle(b) if depth < crate::protocol::osc::MAX_DEPTH => {
                for c in &b.content {
                    self.walk(c, now_s, in_bundle, touched, out, depth + 1);
                }
            }
            OscPacket::Bundle(_) => OscStats::add(&self.stats.malformed),
        }
    }

    fn message(
        &mut self,
        m: &OscMessage,
        now_s: f64,
        in_bundle: bool,
        touched: &mut heapless::Vec<u32, MAX_USERS>,
        out: &mut dyn FnMut(Event),
    ) {
        let args = &m.args;
        match (self.settings.format, m.addr.as_str()) {
            (Format::OsCeleton { coordinates }, "/joint") => {
                let parsed = match args.as_slice() {
                    [OscType::String(name), id, x, y, z, ..] => int(id)
                        .zip(float(x))
                        .zip(float(y))
                        .zip(float(z))
                        .map(|(((id, x), y), z)| (name, id, x, y, z)),
                    _ => None,
                };
                let Some((name, id, x, y, z)) = parsed else {
                    return OscStats::add(&self.stats.bad_arguments);
                };
                let Some(joint) = self.joint_index(name) else {
                    if !osceleton::EXTRA_JOINTS.contains(&name.as_str()) {
                        OscStats::add(&self.stats.unknown);
                    }
                    return;
                };
                let p = osceleton::to_performer(x, y, z, coordinates);
                self.joint(
                    id,
                    joint,
                    p,
                    TRACKED,
                    now_s,
                    Assembly::of(in_bundle),
                    touched,
                    out,
                );
            }
            (Format::OsCeleton { .. }, "/new_user" | "/new_skel") => {
                match args.first().and_then(int) {
                    Some(id) => {
                        self.user(id, now_s, out);
                    }
                    None => OscStats::add(&self.stats.bad_arguments),
                }
            }
            (Format::OsCeleton { .. }, "/lost_user") => match args.first().and_then(int) {
                Some(id) => self.lose(id, out),
                None => OscStats::add(&self.stats.bad_arguments),
            },
            (Format::NiMate { .. }, "/NI_mate_sync") => self.finish(1, now_s, out),
            (Format::NiMate { metres_per_unit }, addr) => {
                let Some(joint) = self.joint_index(addr.trim_start_matches('/')) else {
                    return OscStats::add(&self.stats.unknown);
                };
                let xyz = match args.as_slice() {
                    [x, y, z, ..] => float(x).zip(float(y)).zip(float(z)),
                    _ => None,
                };
                let Some(((x, y), z)) = xyz else {
                    return OscStats::add(&self.stats.bad_arguments);
                };
                let p = sensor_to_performer(
                    x * metres_per_unit,
                    y * metres_per_unit,
                    z * metres_per_unit,
                );
                // NI mate's sync message ends its frames; until then joints accumulate.
                self.joint(
                    1,
                    joint,
                    p,
                    TRACKED,
                    now_s,
                    Assembly::UntilSync,
                    touched,
                    out,
                );
            }
            (Format::KinectV2, addr) if addr.starts_with("/bodies/") => {
                let mut parts = addr.split('/').skip(2);
                let (Some(id), Some("joints"), Some(name), None) =
                    (parts.next(), parts.next(), parts.next(), parts.next())
                else {
                    return OscStats::add(&self.stats.unknown);
                };
                // Body ids are 64-bit tracking ids; keep them as given, folded into u32.
                let Ok(id) = id.parse::<u64>() else {
                    return OscStats::add(&self.stats.bad_arguments);
                };
                let Some(joint) = self
                    .profile
                    .skeleton()
                    .joints
                    .iter()
                    .position(|j| j.name == name)
                else {
                    return OscStats::add(&self.stats.unknown);
                };
                let parsed = match args.as_slice() {
                    [x, y, z, rest @ ..] => float(x)
                        .zip(float(y))
                        .zip(float(z))
                        .map(|((x, y), z)| (x, y, z, rest.first())),
                    _ => None,
                };
                let Some((x, y, z, state)) = parsed else {
                    return OscStats::add(&self.stats.bad_arguments);
                };
                let confidence = match state {
                    Some(OscType::String(s)) if s == "Inferred" => INFERRED,
                    Some(OscType::String(s)) if s == "NotTracked" => NOT_TRACKED,
                    _ => TRACKED,
                };
                let id = (id ^ (id >> 32)) as u32;
                self.joint(
                    id as i64,
                    joint,
                    sensor_to_performer(x, y, z),
                    confidence,
                    now_s,
                    Assembly::of(in_bundle),
                    touched,
                    out,
                );
            }
            _ => OscStats::add(&self.stats.unknown),
        }
    }

    fn joint_index(&self, name: &str) -> Option<usize> {
        let s = self.profile.skeleton();
        self.names
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .and_then(|(_, j)| s.joints.iter().position(|x| x.name == *j))
    }

    /// The user's slot, created if there is room.
    fn user(&mut self, id: i64, now_s: f64, out: &mut dyn FnMut(Event)) -> Option<usize> {
        let Ok(id) = u32::try_from(id) else {
            OscStats::add(&self.stats.bad_arguments);
            return None;
        };
        if let Some(k) = self.users.iter().position(|u| u.id == id) {
            return Some(k);
        }
        if !self.follower.seen(id, now_s, None, out) {
            OscStats::add(&self.stats.too_many_users);
            return None;
        }
        self.users.push(User {
            id,
            partial: SkeletonFrame::empty(self.profile, now_s, id),
            seen: 0,
        });
        Some(self.users.len() - 1)
    }

    #[allow(clippy::too_many_arguments)]
    fn joint(
        &mut self,
        id: i64,
        joint: usize,
        p: Point3<f64>,
        confidence: f32,
        now_s: f64,
        assembly: Assembly,
        touched: &mut heapless::Vec<u32, MAX_USERS>,
        out: &mut dyn FnMut(Event),
    ) {
        if !p.coords.iter().all(|v| v.is_finite()) {
            return OscStats::add(&self.stats.non_finite);
        }
        let Some(k) = self.user(id, now_s, out) else {
            return;
        };
        let joint = if self.settings.mirror {
            self.profile.skeleton().mirror_of(joint)
        } else {
            joint
        };
        let p = if self.settings.mirror {
            Point3::new(-p.x, p.y, p.z)
        } else {
            p
        };
        let uid = self.users[k].id;
        // Outside a bundle, a joint seen twice starts the next frame.
        if assembly != Assembly::Bundle && self.users[k].seen & (1 << joint) != 0 {
            self.finish(uid, now_s, out);
        }
        let u = &mut self.users[k];
        u.partial.joints[joint] = JointSample {
            position: p,
            orientation: None,
            confidence,
        };
        u.seen |= 1 << joint;
        match assembly {
            Assembly::Bundle if !touched.contains(&uid) => {
                let _ = touched.push(uid);
            }
            Assembly::Loose
                if u.seen.count_ones() as usize == self.profile.skeleton().joints.len() =>
            {
                self.finish(uid, now_s, out);
            }
            _ => {}
        }
    }

    /// Completes the user's frame in progress.
    fn finish(&mut self, id: u32, now_s: f64, out: &mut dyn FnMut(Event)) {
        let Some(k) = self.users.iter().position(|u| u.id == id) else {
            return;
        };
        if self.users[k].seen == 0 {
            return;
        }
        let torso = self
            .profile
            .skeleton()
            .joints
            .iter()
            .position(|j| j.name == "torso" || j.name == "SpineMid");
        let u = &self.users[k];
        let off_axis = torso
            .filter(|&t| u.seen & (1 << t) != 0)
            .map(|t| u.partial.joints[t].position.x.abs());
        self.follower.seen(id, now_s, off_axis, out);
        let u = &mut self.users[k];
        u.partial.time_s = now_s;
        if self.follower.followed() == Some(id) {
            OscStats::add(&self.stats.frames);
            out(Event::Frame(u.partial.clone()));
        }
        // The next frame starts empty: joints it does not carry are untracked in it.
        for j in u.partial.joints.iter_mut() {
            j.confidence = NOT_TRACKED;
        }
        u.seen = 0;
    }

    fn lose(&mut self, id: i64, out: &mut dyn FnMut(Event)) {
        let Ok(id) = u32::try_from(id) else { return };
        self.users.retain(|u| u.id != id);
        self.follower.lost(id, out);
    }

    /// Users silent for `lost_after` are lost.
    pub fn tick(&mut self, now_s: f64, out: &mut dyn FnMut(Event)) {
        self.follower.tick(now_s, out);
        let follower = &self.follower;
        self.users.retain(|u| follower.knows(u.id));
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
            .map_err(|message| SourceError::Open {
                source_name: "osc".into(),
                message,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rosc::{OscBundle, OscTime};

    fn msg(addr: &str, args: Vec<OscType>) -> OscPacket {
        OscPacket::Message(OscMessage {
            addr: addr.into(),
            args,
        })
    }

    fn bytes(p: &OscPacket) -> Vec<u8> {
        rosc::encoder::encode(p).unwrap()
    }

    fn joint(name: &str, user: i32, x: f32, y: f32, z: f32) -> OscPacket {
        msg(
            "/joint",
            vec![
                OscType::String(name.into()),
                OscType::Int(user),
                OscType::Float(x),
                OscType::Float(y),
                OscType::Float(z),
            ],
        )
    }

    fn bundle(content: Vec<OscPacket>) -> OscPacket {
        OscPacket::Bundle(OscBundle {
            timetag: OscTime {
                seconds: 0,
                fractional: 1,
            },
            content,
        })
    }

    fn run(a: &mut Assembler, packets: &[OscPacket], now: f64) -> Vec<Event> {
        let mut out = Vec::new();
        for p in packets {
            a.packet(&bytes(p), now, &mut |e| out.push(e));
        }
        out
    }

    fn assembler(settings: OscSettings) -> Assembler {
        Assembler::new(settings, Arc::new(OscStats::default()))
    }

    #[test]
    fn normalised_coordinates_turn_back_into_millimetres() {
        let mut a = assembler(OscSettings::default());
        // OSCeleton's (1280 − X)/2560 etc. for X = 300 mm, Y = 500 mm, Z = 2000 mm.
        let (x, y, z) = (
            (1280.0 - 300.0) / 2560.0,
            (1280.0 - 500.0) / 2560.0,
            2000.0 / 1280.0,
        );
        let out = run(&mut a, &[bundle(vec![joint("l_hand", 3, x, y, z)])], 0.1);
        let Some(Event::Frame(f)) = out.iter().find(|e| matches!(e, Event::Frame(_))) else {
            panic!("{out:?}")
        };
        let p = f.joint("left_hand").unwrap();
        assert!(
            (p.position - Point3::new(-0.3, 0.5, -2.0)).norm() < 1e-5,
            "{:?}",
            p.position
        );
        assert_eq!(p.confidence, TRACKED);
        assert_eq!(f.joint("head").unwrap().confidence, NOT_TRACKED);
        assert_eq!(f.user, 3);
    }

    #[test]
    fn loose_messages_make_a_frame_when_a_joint_repeats() {
        let mut a = assembler(OscSettings {
            format: Format::OsCeleton {
                coordinates: Coordinates::Millimetres,
            },
            ..OscSettings::default()
        });
        let out = run(
            &mut a,
            &[
                joint("head", 1, 0.0, 1600.0, 2000.0),
                joint("neck", 1, 0.0, 1400.0, 2000.0),
            ],
            0.0,
        );
        assert!(!out.iter().any(|e| matches!(e, Event::Frame(_))));
        let out = run(&mut a, &[joint("head", 1, 0.0, 1610.0, 2000.0)], 0.03);
        let frames: Vec<_> = out
            .iter()
            .filter_map(|e| {
                if let Event::Frame(f) = e {
                    Some(f)
                } else {
                    None
                }
            })
            .collect();
        assert_eq!(frames.len(), 1);
        assert!((frames[0].joint("head").unwrap().position.y - 1.6).abs() < 1e-9);
        assert!((frames[0].joint("neck").unwrap().position.y - 1.4).abs() < 1e-9);
    }

    #[test]
    fn users_are_found_followed_and_lost() {
        let mut a = assembler(OscSettings::default());
        let out = run(
            &mut a,
            &[
                msg("/new_user", vec![OscType::Int(5)]),
                msg("/new_skel", vec![OscType::Int(5)]),
            ],
            0.0,
        );
        assert_eq!(out, vec![Event::UserFound(5)]);
        let out = run(
            &mut a,
            &[bundle(vec![joint("torso", 7, 0.5, 0.5, 1.5)])],
            0.1,
        );
        assert!(
            !out.iter().any(|e| matches!(e, Event::Frame(_))),
            "user 7 is not followed: {out:?}"
        );
        let out = run(&mut a, &[msg("/lost_user", vec![OscType::Int(5)])], 0.2);
        assert_eq!(out, vec![Event::UserLost(5), Event::UserFound(7)]);
        // Silence loses a user too.
        let mut out = Vec::new();
        a.tick(5.0, &mut |e| out.push(e));
        assert_eq!(out, vec![Event::UserLost(7)]);
        assert_eq!(a.followed(), None);
    }

    #[test]
    fn nearest_follows_the_performer_on_the_centre_line() {
        let mut a = assembler(OscSettings {
            follow: Follow::Nearest,
            format: Format::OsCeleton {
                coordinates: Coordinates::Millimetres,
            },
            ..OscSettings::default()
        });
        run(
            &mut a,
            &[bundle(vec![joint("torso", 1, 900.0, 1000.0, 2500.0)])],
            0.0,
        );
        assert_eq!(a.followed(), Some(1));
        run(
            &mut a,
            &[bundle(vec![joint("torso", 2, 50.0, 1000.0, 2500.0)])],
            0.05,
        );
        assert_eq!(a.followed(), Some(2));
        // A small difference does not switch.
        run(
            &mut a,
            &[bundle(vec![joint("torso", 1, 100.0, 1000.0, 2500.0)])],
            0.1,
        );
        assert_eq!(a.followed(), Some(2));
    }

    #[test]
    fn nimate_frames_end_with_the_sync_message() {
        let mut a = assembler(OscSettings {
            format: Format::NiMate {
                metres_per_unit: 1.0,
            },
            ..OscSettings::default()
        });
        let f = |v: f32| OscType::Float(v);
        let out = run(
            &mut a,
            &[
                msg("/Left_Hand", vec![f(0.5), f(1.2), f(2.0)]),
                msg("/Head", vec![f(0.0), f(1.7), f(2.0)]),
            ],
            0.0,
        );
        assert!(!out.iter().any(|e| matches!(e, Event::Frame(_))));
        let out = run(&mut a, &[msg("/NI_mate_sync", vec![])], 0.01);
        let Some(Event::Frame(fr)) = out.iter().find(|e| matches!(e, Event::Frame(_))) else {
            panic!()
        };
        assert!(
            (fr.joint("left_hand").unwrap().position - Point3::new(-0.5, 1.2, -2.0)).norm() < 1e-6
        );
    }

    #[test]
    fn kinect_v2_osc_bodies() {
        let mut a = assembler(OscSettings {
            format: Format::KinectV2,
            ..OscSettings::default()
        });
        let f = |v: f32| OscType::Float(v);
        let s = |v: &str| OscType::String(v.into());
        let out = run(
            &mut a,
            &[bundle(vec![
                msg(
                    "/bodies/72057594037929235/joints/HandLeft",
                    vec![f(-0.3), f(0.1), f(2.0), s("Inferred")],
                ),
                msg(
                    "/bodies/72057594037929235/joints/Head",
                    vec![f(0.0), f(0.4), f(2.0), s("Tracked")],
                ),
            ])],
            0.0,
        );
        let Some(Event::Frame(fr)) = out.iter().find(|e| matches!(e, Event::Frame(_))) else {
            panic!("{out:?}")
        };
        assert_eq!(fr.profile, Profile::KinectV2);
        let hand = fr.joint("HandLeft").unwrap();
        assert!((hand.position - Point3::new(0.3, 0.1, -2.0)).norm() < 1e-6);
        assert_eq!(hand.confidence, INFERRED);
    }

    #[test]
    fn mirror_swaps_sides() {
        let mut a = assembler(OscSettings {
            mirror: true,
            format: Format::OsCeleton {
                coordinates: Coordinates::Millimetres,
            },
            ..OscSettings::default()
        });
        let out = run(
            &mut a,
            &[bundle(vec![joint("l_hand", 1, 300.0, 1000.0, 2000.0)])],
            0.0,
        );
        let Some(Event::Frame(fr)) = out.iter().find(|e| matches!(e, Event::Frame(_))) else {
            panic!()
        };
        let right = fr.joint("right_hand").unwrap();
        assert_eq!(right.confidence, TRACKED);
        assert!((right.position.x - 0.3).abs() < 1e-9);
        assert_eq!(fr.joint("left_hand").unwrap().confidence, NOT_TRACKED);
    }

    #[test]
    fn malformed_packets_are_counted_and_dropped() {
        let stats = Arc::new(OscStats::default());
        let mut a = Assembler::new(OscSettings::default(), stats.clone());
        let mut out = Vec::new();
        let good = bytes(&bundle(vec![joint("head", 1, 0.5, 0.5, 1.0)]));
        for cut in 0..good.len() {
            a.packet(&good[..cut], 0.0, &mut |e| out.push(e));
        }
        a.packet(
            &bytes(&msg("/joint", vec![OscType::Int(1)])),
            0.0,
            &mut |e| out.push(e),
        );
        a.packet(
            &bytes(&msg(
                "/joint",
                vec![
                    OscType::String("head".into()),
                    OscType::Int(1),
                    OscType::Float(f32::NAN),
                    OscType::Float(0.0),
                    OscType::Float(0.0),
                ],
            )),
            0.0,
            &mut |e| out.push(e),
        );
        a.packet(&bytes(&msg("/what", vec![])), 0.0, &mut |e| out.push(e));
        a.packet(
            &bytes(&msg(
                "/joint",
                vec![
                    OscType::String("tail".into()),
                    OscType::Int(1),
                    OscType::Float(0.0),
                    OscType::Float(0.0),
                    OscType::Float(0.0),
                ],
            )),
            0.0,
            &mut |e| out.push(e),
        );
        a.packet(&[0u8; 3], 0.0, &mut |e| out.push(e));
        assert!(OscStats::get(&stats.malformed) >= 10);
        assert_eq!(OscStats::get(&stats.bad_arguments), 1);
        assert_eq!(OscStats::get(&stats.non_finite), 1);
        assert_eq!(OscStats::get(&stats.unknown), 2);
        // Many user ids: memory stays bounded.
        for id in 0..1000 {
            a.packet(
                &bytes(&bundle(vec![joint("head", id, 0.5, 0.5, 1.0)])),
                0.0,
                &mut |_| {},
            );
        }
        assert!(a.users().count() <= MAX_USERS);
        assert!(OscStats::get(&stats.too_many_users) > 900);
    }
}
