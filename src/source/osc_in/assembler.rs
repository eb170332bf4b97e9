//! The assembler: OSC datagrams in, skeleton frames and user events out. It walks bundles,
//! hands each message to its format ([`formats`]), gathers joints per user until a
//! frame is whole (a bundle's end, a joint repeating, NI mate's sync), and follows the user
//! the settings say.

use std::sync::Arc;

use nalgebra::Point3;
use rosc::{OscMessage, OscPacket, OscType};

use super::{Format, MAX_USERS, OscSettings, OscStats};
use crate::protocol::osceleton;
use crate::skeleton::Profile;
use crate::skeleton::frame::{JointSample, NOT_TRACKED, SkeletonFrame};
use crate::source::Event;
use crate::source::follow::Follower;

mod formats;
mod vmc;

/// How joints make frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Assembly {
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
    /// A VMC performer's bones (`format = "vmc"`).
    vmc_body: Option<Box<vmc::VmcBody>>,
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

pub(super) fn float(arg: &OscType) -> Option<f64> {
    match *arg {
        OscType::Float(f) => Some(f64::from(f)),
        OscType::Double(d) => Some(d),
        OscType::Int(i) => Some(f64::from(i)),
        OscType::Long(l) => Some(l as f64),
        _ => None,
    }
}

pub(super) fn int(arg: &OscType) -> Option<i64> {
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
            Format::KinectV2 | Format::Vmc => &[],
        };
        let follower = Follower::new(settings.follow, settings.lost_after_s);
        Assembler {
            profile: settings.format.profile(),
            settings,
            users: Vec::with_capacity(MAX_USERS),
            follower,
            stats,
            names,
            vmc_body: None,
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
                if self.settings.format == Format::Vmc
                    && touched.contains(&vmc::VMC_USER)
                    && !self.vmc_body.as_ref().is_some_and(|b| b.timed)
                {
                    self.vmc_frame(now_s, &mut touched, out);
                }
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
        match self.settings.format {
            Format::OsCeleton { coordinates } => {
                self.osceleton(m, now_s, in_bundle, touched, out, coordinates)
            }
            Format::NiMate { metres_per_unit } => {
                self.nimate(m, now_s, touched, out, metres_per_unit)
            }
            Format::KinectV2 => self.kinect_v2(m, now_s, in_bundle, touched, out),
            Format::Vmc => self.vmc(m, now_s, in_bundle, touched, out),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::osceleton::Coordinates;
    use crate::skeleton::frame::{INFERRED, TRACKED};
    use crate::source::osc_in::Follow;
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
