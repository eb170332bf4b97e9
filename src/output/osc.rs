//! OSC out: bone rotations, parameters for VJ software, and the human joints in OSCeleton's
//! format, as bundles over UDP.
//!
//! # Format
//!
//! Per frame, one bundle (time-tagged with the wall clock) holding, for each selected bone,
//! its rotation under the `address` template: `{armature}` and `{bone}` are replaced by the
//! names (characters OSC reserves, `space # * , / ? [ ] { }`, become `_`) and `{kind}` by
//! `quat` or `euler`. A quaternion is `w x y z` (four floats, Blender's order), Euler angles
//! `x y z` in degrees in the bone's Euler order. Then each parameter, one float: a bone's angle
//! about an axis (`x`, `y`, `z` or `twist`, as for servo channels) mapped linearly from
//! `angle_deg` onto `range` and clamped (0..1 for Resolume, anything for TouchDesigner). A
//! bundle larger than `max_packet_bytes` is split into several, so no datagram fragments.
//!
//! With `passthrough`, the tracked human joints follow in a second bundle exactly as OSCeleton
//! sends them: `/joint s i f f f` (joint, user, x, y, z) for each joint tracked this frame, in
//! OSCeleton's normalised coordinates (or millimetres), and `/new_user i`, `/new_skel i`,
//! `/lost_user i` as users come and go; a kinect-v1 or kinect-v2 performer is sent as the
//! NiTE joints OSCeleton has (torso the spine's middle, feet the ankles). rigmap can so stand in
//! for OSCeleton, or feed another rigmap.
//!
//! Each destination has its own connected socket, so a send error (no listener, host
//! unreachable) is reported by the system, counted and logged once, never fatal; the socket does
//! not block (a full buffer drops the frame); `rate_hz` limits each destination. Messages are
//! built once; a frame rewrites their numbers in place and encodes into a reused buffer: no
//! allocation per frame.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant, SystemTime};

use nalgebra::{Point3, UnitQuaternion};
use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};

use super::{Output, OutputError, OutputFrame};
use crate::armature::Armature;
use crate::protocol::osceleton::{self, Coordinates};
use crate::report;
use crate::retarget::Axis;
use crate::retarget::{BonePose, Pose};
use crate::rotation::euler::{nearest_triple, to_euler_deg};
use crate::safety::Intent;
use crate::skeleton::Profile;
use crate::skeleton::frame::SkeletonFrame;
use crate::source::Event;

/// For each OSCeleton joint, the profile's joint standing for it.
fn osceleton_sources(profile: Profile) -> [&'static str; 15] {
    match profile {
        Profile::Nite => osceleton::JOINTS.map(|(_, nite)| nite),
        Profile::KinectV1 => [
            "Head",
            "ShoulderCenter",
            "Spine",
            "ShoulderLeft",
            "ElbowLeft",
            "HandLeft",
            "ShoulderRight",
            "ElbowRight",
            "HandRight",
            "HipLeft",
            "KneeLeft",
            "AnkleLeft",
            "HipRight",
            "KneeRight",
            "AnkleRight",
        ],
        Profile::KinectV2 => [
            "Head",
            "SpineShoulder",
            "SpineMid",
            "ShoulderLeft",
            "ElbowLeft",
            "HandLeft",
            "ShoulderRight",
            "ElbowRight",
            "HandRight",
            "HipLeft",
            "KneeLeft",
            "AnkleLeft",
            "HipRight",
            "KneeRight",
            "AnkleRight",
        ],
    }
}

/// Which rotations to send.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rotations {
    pub quaternion: bool,
    pub euler: bool,
}

/// A parameter: one float from one bone's angle.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    pub address: String,
    pub bone: usize,
    pub axis: Axis,
    pub angle_deg: [f64; 2],
    pub range: [f64; 2],
}

impl Param {
    pub fn value(&self, angle_deg: f64) -> f64 {
        let t = (angle_deg - self.angle_deg[0]) / (self.angle_deg[1] - self.angle_deg[0]);
        let t = if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.range[0] + t * (self.range[1] - self.range[0])
    }
}

/// `[[output.osc]]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct OscOutputSettings {
    pub destinations: Vec<SocketAddr>,
    /// At most this many bundles a second per destination: the source's rate, capped at
    /// [`DEFAULT_RATE_HZ`] unless set (infinite: every frame).
    pub rate_hz: Option<f64>,
    /// What the rotations do while the performer is lost.
    pub tracking_lost: TrackingLost,
    /// How fast the rotations ease to rest, °/s.
    pub rest_speed_deg_s: f64,
    pub address: String,
    pub rotations: Rotations,
    /// Armature bone indices; `None`: every driven bone.
    pub bones: Option<Vec<usize>>,
    pub params: Vec<Param>,
    /// OSCeleton passthrough, in these coordinates.
    pub passthrough: Option<Coordinates>,
    pub max_packet_bytes: usize,
}

impl Default for OscOutputSettings {
    fn default() -> OscOutputSettings {
        OscOutputSettings {
            destinations: vec!["127.0.0.1:9000".parse().expect("address")],
            rate_hz: None,
            tracking_lost: TrackingLost::Rest,
            rest_speed_deg_s: 90.0,
            address: "/rigmap/{armature}/{bone}/{kind}".into(),
            rotations: Rotations {
                quaternion: true,
                euler: false,
            },
            bones: None,
            params: Vec::new(),
            passthrough: None,
            max_packet_bytes: 1472,
        }
    }
}

/// Bundles a second per destination when `rate_hz` is not set: a flood of input frames is not
/// passed on as a flood, and 60 Hz is as fast as any display or VJ tool refreshes.
pub const DEFAULT_RATE_HZ: f64 = 60.0;

/// `tracking_lost`: what the rotations sent do when the performer is lost (the safety layer's
/// phases, as for servos: hold for `[safety] hold_ms`, then rest).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackingLost {
    /// Hold, then ease to the rest pose (identity rotations) at `rest_speed_deg_s`.
    Rest,
    /// Hold the last pose for as long as the performer is gone.
    Hold,
    /// Keep sending whatever the retargeter holds (its own hold of untracked joints).
    Last,
}

impl TrackingLost {
    pub fn name(self) -> &'static str {
        match self {
            TrackingLost::Rest => "rest",
            TrackingLost::Hold => "hold",
            TrackingLost::Last => "last",
        }
    }
}

/// An OSC address part: OSC's reserved characters become `_`.
pub fn address_part(name: &str) -> String {
    name.chars()
        .map(|c| {
            if matches!(c, ' ' | '#' | '*' | ',' | '/' | '?' | '[' | ']' | '{' | '}')
                || c.is_control()
            {
                '_'
            } else {
                c
            }
        })
        .collect()
}

/// What one message carries.
#[derive(Debug, Clone, Copy)]
enum Fill {
    Quaternion(usize),
    Euler(usize),
    Param(usize),
}

pub(super) struct Destination {
    /// The protocol, for messages: `osc`, `vmc`.
    protocol: &'static str,
    pub(super) addr: SocketAddr,
    socket: UdpSocket,
    min_interval: Duration,
    /// When its next frame is due (rate limit): a fixed schedule, so frames that arrive
    /// between ticks still give the configured rate on average.
    next: Option<Instant>,
    pub(super) sent: u64,
    pub(super) failed: u64,
    /// When a failure was last reported, and failures since.
    reported: Option<Instant>,
    unreported: u64,
    /// Why the last send failed, for the status line.
    pub(super) last_error: Option<std::io::ErrorKind>,
}

/// A destination's failures are reported at most this often.
const REPORT_EVERY: Duration = Duration::from_secs(10);

impl Destination {
    /// A connected, non-blocking UDP socket to `addr`, sending at most `rate_hz` datagrams (or
    /// bundles of datagrams) a second.
    pub(super) fn open(
        protocol: &'static str,
        addr: SocketAddr,
        rate_hz: f64,
    ) -> Result<Destination, OutputError> {
        // OSC to a subnet's broadcast address is how many VJ setups reach every screen.
        let socket = super::udp_to(addr, protocol == "osc")?;
        socket
            .set_nonblocking(true)
            .map_err(|source| OutputError::Socket { addr, source })?;
        Ok(Destination {
            protocol,
            addr,
            socket,
            min_interval: Duration::from_secs_f64(1.0 / rate_hz),
            next: None,
            sent: 0,
            failed: 0,
            reported: None,
            unreported: 0,
            last_error: None,
        })
    }

    /// Due by its rate limit. A frame up to a quarter of the interval early counts as on time,
    /// so a source at exactly the cap is not thinned by its jitter.
    pub(super) fn due(&self, now: Instant) -> bool {
        self.next.is_none_or(|n| now + self.min_interval / 4 >= n)
    }

    /// Sent at `now`: the next one is due an interval later, on a fixed schedule (so frames that
    /// arrive between ticks still give the configured rate on average).
    pub(super) fn advance(&mut self, now: Instant) {
        let base = self.next.unwrap_or(now);
        // Late by more than a tick (a stall): start the schedule again from now.
        self.next = Some(if now.duration_since(base) > self.min_interval {
            now + self.min_interval
        } else {
            base + self.min_interval
        });
    }

    /// Sends one datagram; a failure is counted, and reported at most every ten seconds.
    pub(super) fn send(&mut self, buf: &[u8], now: Instant) {
        match self.socket.send(buf) {
            Ok(_) => self.sent += 1,
            Err(e) => {
                self.failed += 1;
                self.unreported += 1;
                self.last_error = Some(e.kind());
                if self
                    .reported
                    .is_none_or(|r| now.duration_since(r) >= REPORT_EVERY)
                {
                    report::warn(format_args!(
                        "{} {}: {e} ({} failed sends since the last report; carrying on)",
                        self.protocol, self.addr, self.unreported
                    ));
                    self.reported = Some(now);
                    self.unreported = 0;
                }
            }
        }
    }
}

pub struct OscOutput {
    name: String,
    destinations: Vec<Destination>,
    /// Bundles of rotation and parameter messages, each within the packet limit, and what
    /// fills each message.
    bundles: Vec<OscPacket>,
    fills: Vec<Vec<Fill>>,
    params: Vec<Param>,
    passthrough: Option<Passthrough>,
    buf: Vec<u8>,
    shown: Shown,
}

/// Per armature bone, what an output last sent (see [`Shown::update`]).
pub(super) struct Shown {
    pub(super) bones: Vec<BonePose>,
    /// Per armature bone: easing in to the pose after following started.
    easing: Vec<bool>,
    /// The intent of the last frame sent; `None` before the first.
    last_intent: Option<Intent>,
    tracking_lost: TrackingLost,
    rest_speed_rad_s: f64,
}

/// `from` turned toward `to` by at most `step_rad`, and whether it got there.
fn toward(
    from: UnitQuaternion<f64>,
    to: UnitQuaternion<f64>,
    step_rad: f64,
) -> (UnitQuaternion<f64>, bool) {
    let angle = from.angle_to(&to);
    if angle.is_nan() || angle <= step_rad {
        // Within a step (or NaN, which nothing upstream lets through): there.
        return (to, true);
    }
    let r = from.try_slerp(&to, step_rad / angle, 1e-9).unwrap_or(to);
    (r, false)
}

/// `deg` as the turn nearest `reference` (half a turn either way: as given).
fn unwrap_deg(deg: f64, reference: f64) -> f64 {
    let turns = ((reference - deg) / 360.0).round();
    if (deg - reference).abs() <= 180.0 || !turns.is_finite() {
        deg
    } else {
        deg + 360.0 * turns
    }
}

/// A bone at rest, as nothing has been sent yet.
const REST: BonePose = BonePose {
    rotation: UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(1.0, 0.0, 0.0, 0.0)),
    euler_deg: [0.0; 3],
    euler_order: crate::rotation::euler::EulerOrder::Xyz,
    head: Point3::new(0.0, 0.0, 0.0),
    tail: Point3::new(0.0, 0.0, 0.0),
    driven: false,
    tracked: false,
};

struct Passthrough {
    coordinates: Coordinates,
    /// `/joint` messages, one per OSCeleton joint, and the profile each was set up for.
    joints: Vec<OscPacket>,
    profile: Option<Profile>,
    sources: [usize; 15],
    /// `/new_user`, `/new_skel`, `/lost_user`.
    events: [OscPacket; 3],
}

fn floats(n: usize) -> Vec<OscType> {
    vec![OscType::Float(0.0); n]
}

/// Messages into bundles of at most `max_bytes` each ("#bundle\0", the time tag, then a length
/// and the message for each; a message larger than that goes alone), with what fills each.
pub(super) fn pack<F>(
    messages: Vec<(OscPacket, F)>,
    max_bytes: usize,
) -> (Vec<OscPacket>, Vec<Vec<F>>) {
    let bundle = |content| {
        OscPacket::Bundle(OscBundle {
            timetag: OscTime {
                seconds: 0,
                fractional: 1,
            },
            content,
        })
    };
    let mut bundles = Vec::new();
    let mut fills = Vec::new();
    let mut size = 16;
    let mut content = Vec::new();
    let mut fill = Vec::new();
    for (m, f) in messages {
        let n = 4 + message_bytes(&m);
        if !content.is_empty() && size + n > max_bytes {
            bundles.push(bundle(std::mem::take(&mut content)));
            fills.push(std::mem::take(&mut fill));
            size = 16;
        }
        size += n;
        content.push(m);
        fill.push(f);
    }
    if !content.is_empty() {
        bundles.push(bundle(content));
        fills.push(fill);
    }
    (bundles, fills)
}

pub(super) fn message_bytes(m: &OscPacket) -> usize {
    let mut v = Vec::new();
    let _ = rosc::encoder::encode_into(m, &mut v);
    v.len()
}

impl OscOutput {
    /// `driven[i]`: armature bone `i` has a human bone (for the default bone selection).
    pub fn open(
        settings: &OscOutputSettings,
        armature: &Armature,
        driven: &[bool],
    ) -> Result<OscOutput, OutputError> {
        let mut destinations = Vec::new();
        for &addr in &settings.destinations {
            destinations.push(Destination::open(
                "osc",
                addr,
                settings.rate_hz.unwrap_or(DEFAULT_RATE_HZ),
            )?);
        }
        let bones: Vec<usize> = match &settings.bones {
            Some(b) => b.clone(),
            None => (0..armature.bones.len())
                .filter(|&i| driven.get(i).copied().unwrap_or(false))
                .collect(),
        };
        let armature_name = address_part(&armature.name);
        let mut messages: Vec<(OscPacket, Fill)> = Vec::new();
        for &i in &bones {
            let bone = address_part(&armature.bones[i].name);
            let addr = |kind: &str| {
                settings
                    .address
                    .replace("{armature}", &armature_name)
                    .replace("{bone}", &bone)
                    .replace("{kind}", kind)
            };
            if settings.rotations.quaternion {
                messages.push((
                    OscPacket::Message(OscMessage {
                        addr: addr("quat"),
                        args: floats(4),
                    }),
                    Fill::Quaternion(i),
                ));
            }
            if settings.rotations.euler {
                messages.push((
                    OscPacket::Message(OscMessage {
                        addr: addr("euler"),
                        args: floats(3),
                    }),
                    Fill::Euler(i),
                ));
            }
        }
        for (k, p) in settings.params.iter().enumerate() {
            messages.push((
                OscPacket::Message(OscMessage {
                    addr: p.address.clone(),
                    args: floats(1),
                }),
                Fill::Param(k),
            ));
        }
        let (bundles, fills) = pack(messages, settings.max_packet_bytes);
        let passthrough = settings.passthrough.map(|coordinates| Passthrough {
            coordinates,
            joints: osceleton::JOINTS
                .iter()
                .map(|(j, _)| {
                    OscPacket::Message(OscMessage {
                        addr: "/joint".into(),
                        args: vec![
                            OscType::String((*j).into()),
                            OscType::Int(0),
                            OscType::Float(0.0),
                            OscType::Float(0.0),
                            OscType::Float(0.0),
                        ],
                    })
                })
                .collect(),
            profile: None,
            sources: [usize::MAX; 15],
            events: ["/new_user", "/new_skel", "/lost_user"].map(|a| {
                OscPacket::Message(OscMessage {
                    addr: a.into(),
                    args: vec![OscType::Int(0)],
                })
            }),
        });
        let names: Vec<String> = settings
            .destinations
            .iter()
            .map(ToString::to_string)
            .collect();
        Ok(OscOutput {
            name: format!("osc {}", names.join(", ")),
            destinations,
            bundles,
            fills,
            params: settings.params.clone(),
            passthrough,
            buf: Vec::with_capacity(settings.max_packet_bytes.max(2048)),
            shown: Shown::new(
                armature.bones.len(),
                settings.tracking_lost,
                settings.rest_speed_deg_s,
            ),
        })
    }

    /// Sends `buf` to every destination that is due (or to all, for events).
    fn send_buf(buf: &[u8], destinations: &mut [Destination], now: Instant, due: &[bool]) {
        for (d, &due) in destinations.iter_mut().zip(due) {
            if due {
                d.send(buf, now);
            }
        }
    }

    /// Per destination: due by its rate limit. At most 16 destinations are rate-checked
    /// without allocating; more are always due. A frame up to a quarter of the interval early
    /// counts as on time, so a source at exactly the cap is not thinned by its jitter.
    fn due(&self, now: Instant) -> heapless::Vec<bool, 16> {
        let mut due = heapless::Vec::new();
        for d in &self.destinations {
            let _ = due.push(d.due(now));
        }
        due
    }

    /// Sent and failed datagrams per destination.
    pub fn counts(&self) -> Vec<(SocketAddr, u64, u64)> {
        self.destinations
            .iter()
            .map(|d| (d.addr, d.sent, d.failed))
            .collect()
    }
}

fn timetag() -> OscTime {
    OscTime::try_from(SystemTime::now()).unwrap_or(OscTime {
        seconds: 0,
        fractional: 1,
    })
}

pub(super) fn set_floats(args: &mut [OscType], values: &[f64]) {
    for (a, v) in args.iter_mut().zip(values) {
        *a = OscType::Float(if v.is_finite() { *v as f32 } else { 0.0 });
    }
}

impl Shown {
    pub(super) fn new(bones: usize, tracking_lost: TrackingLost, rest_speed_deg_s: f64) -> Shown {
        Shown {
            bones: vec![REST; bones],
            easing: vec![false; bones],
            last_intent: None,
            tracking_lost,
            rest_speed_rad_s: rest_speed_deg_s.to_radians(),
        }
    }

    /// What is sent for each bone this frame: the pose while following, or as
    /// `tracking_lost` says while the performer is gone (held, then eased to rest); when
    /// following starts (at start, or when a performer is found again) each bone eases from
    /// where it was to the pose at `rest_speed_deg_s` instead of jumping there. Every value is
    /// continuous from frame to frame: a quaternion stays in the hemisphere of the last one sent
    /// (q and −q are the same rotation, but tools that filter or interpolate component-wise
    /// jump between them), and Euler angles are the triple nearest the last one sent (see
    /// [`nearest_triple`]), unwrapped against it.
    pub(super) fn update(&mut self, pose: &Pose, intent: Intent, dt_s: f64) {
        let step_rad = self.rest_speed_rad_s * dt_s.clamp(0.0, 0.25);
        let starting = intent == Intent::Follow && self.last_intent != Some(Intent::Follow);
        self.last_intent = Some(intent);
        let policy = self.tracking_lost;
        for ((shown, easing), bone) in self
            .bones
            .iter_mut()
            .zip(self.easing.iter_mut())
            .zip(&pose.bones)
        {
            let before = *shown;
            if starting && policy != TrackingLost::Last {
                *easing = true;
            }
            let rotation = match (intent, policy) {
                (_, TrackingLost::Last) => bone.rotation,
                (Intent::Follow, _) if *easing => {
                    let (r, arrived) = toward(before.rotation, bone.rotation, step_rad);
                    *easing = !arrived;
                    r
                }
                (Intent::Follow, _) => bone.rotation,
                (Intent::Hold, _) | (Intent::Neutral, TrackingLost::Hold) => before.rotation,
                (Intent::Neutral, TrackingLost::Rest) => {
                    toward(before.rotation, UnitQuaternion::identity(), step_rad).0
                }
            };
            let euler = if rotation == bone.rotation {
                bone.euler_deg
            } else {
                to_euler_deg(&rotation, bone.euler_order)
            };
            let euler = if euler.iter().all(|a| a.is_finite()) {
                nearest_triple(euler, bone.euler_order, &before.euler_deg)
            } else {
                euler
            };
            *shown = BonePose { rotation, ..*bone };
            shown.euler_deg = [0, 1, 2].map(|k| unwrap_deg(euler[k], before.euler_deg[k]));
            if before
                .rotation
                .quaternion()
                .dot(shown.rotation.quaternion())
                < 0.0
            {
                shown.rotation = UnitQuaternion::new_unchecked(-shown.rotation.into_inner());
            }
        }
    }
}

impl OscOutput {
    pub fn event(&mut self, event: &Event) {
        let Some(pt) = self.passthrough.as_mut() else {
            return;
        };
        let (first, last) = match event {
            Event::UserFound(_) => (0, 2),
            Event::UserLost(_) => (2, 3),
            _ => return,
        };
        let user = match event {
            Event::UserFound(u) | Event::UserLost(u) => *u,
            _ => return,
        };
        let now = Instant::now();
        let all = [true; 16];
        let n = self.destinations.len().min(16);
        for m in &mut pt.events[first..last] {
            if let OscPacket::Message(msg) = m {
                msg.args[0] = OscType::Int(user as i32);
            }
            self.buf.clear();
            let _ = rosc::encoder::encode_into(m, &mut self.buf);
            Self::send_buf(&self.buf, &mut self.destinations[..n], now, &all[..n]);
        }
    }

    /// `/rigmap/status s i f`: the service's phase (`waiting`, `following`, `holding`,
    /// `resting`, `stopping`, `estop`), the user (0 for none) and the frame rate.
    pub fn service_status(&mut self, phase: &str, user: Option<u32>, fps: f64) {
        let m = OscPacket::Message(OscMessage {
            addr: "/rigmap/status".into(),
            args: vec![
                OscType::String(phase.into()),
                OscType::Int(user.map_or(0, |u| u as i32)),
                OscType::Float(fps as f32),
            ],
        });
        self.buf.clear();
        let _ = rosc::encoder::encode_into(&m, &mut self.buf);
        let n = self.destinations.len().min(16);
        Self::send_buf(
            &self.buf,
            &mut self.destinations[..n],
            Instant::now(),
            &[true; 16][..n],
        );
    }
}

impl Output for OscOutput {
    fn name(&self) -> &str {
        &self.name
    }

    fn send(&mut self, frame: &OutputFrame<'_>) {
        let now = Instant::now();
        let due = self.due(now);
        if !due.iter().any(|&d| d) {
            return;
        }
        for (d, _) in self
            .destinations
            .iter_mut()
            .zip(&due)
            .filter(|(_, due)| **due)
        {
            d.advance(now);
        }
        self.shown.update(frame.pose, frame.intent, frame.dt_s);
        let tag = timetag();
        for (bundle, fills) in self.bundles.iter_mut().zip(&self.fills) {
            let OscPacket::Bundle(b) = bundle else {
                continue;
            };
            b.timetag = tag;
            for (packet, fill) in b.content.iter_mut().zip(fills) {
                let OscPacket::Message(m) = packet else {
                    continue;
                };
                match *fill {
                    Fill::Quaternion(i) => {
                        if let Some(bone) = self.shown.bones.get(i) {
                            let q = bone.rotation.quaternion();
                            set_floats(&mut m.args, &[q.w, q.i, q.j, q.k]);
                        }
                    }
                    Fill::Euler(i) => {
                        if let Some(bone) = self.shown.bones.get(i) {
                            set_floats(&mut m.args, &bone.euler_deg);
                        }
                    }
                    Fill::Param(k) => {
                        let p = &self.params[k];
                        if let Some(bone) = self.shown.bones.get(p.bone) {
                            set_floats(&mut m.args, &[p.value(p.axis.angle_deg(bone))]);
                        }
                    }
                }
            }
            self.buf.clear();
            let _ = rosc::encoder::encode_into(bundle, &mut self.buf);
            Self::send_buf(&self.buf, &mut self.destinations, now, &due);
        }
        if let (Some(pt), Some(human)) = (self.passthrough.as_mut(), frame.human) {
            encode_passthrough(pt, human, tag, &mut self.buf);
            if !self.buf.is_empty() {
                Self::send_buf(&self.buf, &mut self.destinations, now, &due);
            }
        }
    }

    fn status(&self, out: &mut String) {
        use std::fmt::Write as _;
        out.push_str("osc:");
        for (k, d) in self.destinations.iter().enumerate() {
            let _ = write!(
                out,
                "{} {} {} sent {} failed",
                if k == 0 { "" } else { ";" },
                d.addr,
                d.sent,
                d.failed
            );
            if d.failed > 0
                && let Some(kind) = d.last_error
            {
                let _ = write!(out, " ({})", why_failed(kind));
            }
        }
    }
}

/// A failed send in a technician's words. Linux reports an ICMP answer to the previous datagram
/// on the next send to that destination.
pub(super) fn why_failed(kind: std::io::ErrorKind) -> &'static str {
    use std::io::ErrorKind as K;
    match kind {
        K::ConnectionRefused => "connection refused: nothing listens at that port",
        K::HostUnreachable | K::NetworkUnreachable => "no route to that host",
        K::WouldBlock => "the send buffer was full: frames dropped",
        K::PermissionDenied => "not allowed: a broadcast address, or a firewall",
        _ => "the system refused the send",
    }
}

/// One OSCeleton bundle for `human`: a `/joint` for every tracked joint. rosc encodes each
/// message; the bundle's framing (`#bundle`, the time tag, a length before each element) is
/// written here because the set of joints changes from frame to frame.
fn encode_passthrough(
    pt: &mut Passthrough,
    human: &SkeletonFrame,
    tag: OscTime,
    buf: &mut Vec<u8>,
) {
    if pt.profile != Some(human.profile) {
        let joints = &human.profile.skeleton().joints;
        for (k, name) in osceleton_sources(human.profile).iter().enumerate() {
            pt.sources[k] = joints
                .iter()
                .position(|j| j.name == *name)
                .unwrap_or(usize::MAX);
        }
        pt.profile = Some(human.profile);
    }
    buf.clear();
    let header = OscPacket::Bundle(OscBundle {
        timetag: tag,
        content: Vec::new(),
    });
    let _ = rosc::encoder::encode_into(&header, buf);
    let mut any = false;
    for (k, m) in pt.joints.iter_mut().enumerate() {
        let Some(j) = human.joints.get(pt.sources[k]) else {
            continue;
        };
        if j.confidence < 0.5 || !j.position.coords.iter().all(|v| v.is_finite()) {
            continue;
        }
        if let OscPacket::Message(msg) = m {
            msg.args[1] = OscType::Int(human.user as i32);
            let c = osceleton::from_performer(&j.position, pt.coordinates);
            set_floats(&mut msg.args[2..], &c);
        }
        let at = buf.len();
        buf.extend_from_slice(&[0; 4]);
        let n = rosc::encoder::encode_into(m, buf).unwrap_or(0);
        buf[at..at + 4].copy_from_slice(&(n as u32).to_be_bytes());
        any = true;
    }
    if !any {
        buf.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_map_and_clamp() {
        let p = Param {
            address: "/x".into(),
            bone: 0,
            axis: Axis::X,
            angle_deg: [-90.0, 90.0],
            range: [0.0, 1.0],
        };
        assert_eq!(p.value(0.0), 0.5);
        assert_eq!(p.value(45.0), 0.75);
        assert_eq!(p.value(400.0), 1.0);
        assert_eq!(p.value(f64::NAN), 0.0);
        let td = Param {
            range: [100.0, -100.0],
            ..p
        };
        assert_eq!(td.value(-90.0), 100.0);
    }

    #[test]
    fn names_become_address_parts() {
        assert_eq!(address_part("front leg/L#1"), "front_leg_L_1");
        assert_eq!(address_part("shin.L"), "shin.L");
    }

    #[test]
    fn osceleton_sources_are_joints_of_every_profile() {
        // (Its coordinates, the inverse of what rigmap reads: protocol::osceleton's tests.)
        for p in Profile::ALL {
            let joints = &p.skeleton().joints;
            for name in osceleton_sources(p) {
                assert!(joints.iter().any(|j| j.name == name), "{p}: {name}");
            }
        }
    }
}
