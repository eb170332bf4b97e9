//! VMC out: rigmap as a VMC *performer* ([`crate::protocol::vmc`]), so VSeeFace, VNyan, Warudo,
//! EVMC4U or VMC4B show the performer on their avatar with no patching.
//!
//! The performer's pose goes onto a humanoid with Unity's bone names:
//!
//! - **rigmap's own humanoid** (`humanoid = "embedded"`, the default): a T-pose armature of
//!   Unity's 22 body bones ([`vmc::HUMANOID`]), mapped from the performer's skeleton by rigmap's
//!   own scorer and posed in `match` mode (each limb points where the performer's does), whatever
//!   the configured armature and retarget mode are;
//! - **the configured armature** (`humanoid = "armature"`), when it is the avatar the receiver
//!   shows (a humanoid rig exported from Blender or a VRM as glTF): its bones named as Unity's
//!   already, or through `[output.vmc.bones]` (`"mixamorig:LeftArm" = "LeftUpperArm"`).
//!
//! Each bone is sent as its turn from the T-pose in its parent, as a normalised (VRM) avatar's
//! `localRotation` is, with its rest `localPosition` (receivers such as EVMC4U set both; a zero
//! position would fold the avatar up); the root as `/VMC/Ext/Root/Pos`, at the origin, or with
//! `root_position = true` following the performer's travel from where they were first seen.
//! Then `/VMC/Ext/OK 1 3 0 tracked` and `/VMC/Ext/T seconds`, once per frame. Bundles hold at most
//! 1200 bytes (the protocol asks for under 1500), floats and ints are 32-bit as receivers
//! demand. A frame goes for each performer frame, at most `rate_hz` (60 by default) a second,
//! and on at the service's idle rate (`[service] idle_hz`) when performer frames stop, so a
//! receiver never sees the stream stall; while the performer is lost the tracking status in
//! `OK` is 0 and the rotations hold, then ease to the T-pose (`tracking_lost` as for OSC). Quaternions stay in the hemisphere
//! of the last one sent. Nothing is allocated per frame.

use std::net::SocketAddr;
use std::time::Instant;

use nalgebra::{Point3, UnitQuaternion, Vector3};
use rosc::{OscMessage, OscPacket, OscType};

use super::osc::{Destination, Shown, TrackingLost, pack, set_floats, why_failed};
use super::{Output, OutputError, OutputFrame};
use crate::armature::{Armature, BoneSpec};
use crate::mapping::{self, Choices, MappingSettings};
use crate::protocol::vmc;
use crate::retarget::{Mode, Plan, RetargetSettings, Retargeter};
use crate::safety::Intent;
use crate::skeleton::Profile;

/// The largest bundle sent, bytes.
const MAX_BUNDLE_BYTES: usize = 1200;

/// Which humanoid the pose goes onto.
#[derive(Debug, Clone, PartialEq)]
pub enum Humanoid {
    /// rigmap's own, mapped by the scorer.
    Embedded,
    /// The configured armature: (armature bone, Unity bone name) for each bone sent.
    Armature(Vec<(usize, &'static str)>),
}

/// `[[output.vmc]]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct VmcOutputSettings {
    pub target: SocketAddr,
    pub rate_hz: f64,
    pub humanoid: Humanoid,
    pub root_position: bool,
    pub tracking_lost: TrackingLost,
    pub rest_speed_deg_s: f64,
}

impl Default for VmcOutputSettings {
    fn default() -> VmcOutputSettings {
        VmcOutputSettings {
            target: SocketAddr::from(([127, 0, 0, 1], vmc::DEFAULT_PORT)),
            rate_hz: 60.0,
            humanoid: Humanoid::Embedded,
            root_position: false,
            tracking_lost: TrackingLost::Rest,
            rest_speed_deg_s: 90.0,
        }
    }
}

/// rigmap's humanoid as an armature: Unity's body bones in the T-pose, each free to turn.
pub fn embedded_armature() -> Armature {
    let specs = vmc::HUMANOID[..vmc::POSED]
        .iter()
        .map(|b| {
            BoneSpec::free(
                b.name,
                b.parent.map(|p| vmc::HUMANOID[p].name),
                b.head(),
                b.tail(),
            )
        })
        .collect();
    Armature::from_specs(
        "humanoid".into(),
        std::path::Path::new("humanoid"),
        specs,
        Vec::new(),
    )
    .expect("rigmap's humanoid is a valid armature")
}

/// What fills a message.
#[derive(Debug, Clone, Copy)]
enum Fill {
    /// The k-th bone sent.
    Bone(usize),
    Root,
    Ok,
    Time,
}

/// A bone sent: its armature bone, its nearest sent ancestor (by index into the bones sent,
/// `None` at the top), and its rest offset from that ancestor in Unity's frame.
#[derive(Debug, Clone)]
struct Sent {
    bone: usize,
    above: Option<usize>,
    offset: Vector3<f64>,
}

/// The embedded humanoid's own retargeter, built for the profile of the first frame.
struct Own {
    profile: Profile,
    retargeter: Retargeter,
}

pub struct VmcOutput {
    name: String,
    destination: Destination,
    /// The humanoid posed: the embedded one (with its retargeter), or the configured armature.
    armature: Armature,
    own: Option<Own>,
    embedded: bool,
    sent: Vec<Sent>,
    /// Per armature bone, its rest frame and its turn from rest in armature axes this frame.
    rest: Vec<UnitQuaternion<f64>>,
    world: Vec<UnitQuaternion<f64>>,
    /// Per bone sent, the quaternion last sent (for its hemisphere).
    last: Vec<UnitQuaternion<f64>>,
    shown: Shown,
    bundles: Vec<OscPacket>,
    fills: Vec<Vec<Fill>>,
    buf: Vec<u8>,
    root_position: bool,
    /// Where the performer's root joint was when following started, performer space.
    origin: Option<Point3<f64>>,
    travel: Vector3<f64>,
    tracked: bool,
    started: Instant,
}

fn message(addr: &str, args: Vec<OscType>) -> OscPacket {
    OscPacket::Message(OscMessage {
        addr: addr.into(),
        args,
    })
}

fn transform(name: &str) -> Vec<OscType> {
    let mut args = vec![OscType::String(name.into())];
    args.extend(std::iter::repeat_n(OscType::Float(0.0), 7));
    args
}

impl VmcOutput {
    pub fn open(
        settings: &VmcOutputSettings,
        armature: &Armature,
    ) -> Result<VmcOutput, OutputError> {
        let destination = Destination::open("vmc", settings.target, settings.rate_hz)?;
        let (posed, names): (Armature, Vec<(usize, &'static str)>) = match &settings.humanoid {
            Humanoid::Embedded => (
                embedded_armature(),
                vmc::HUMANOID[..vmc::POSED]
                    .iter()
                    .enumerate()
                    .map(|(i, b)| (i, b.name))
                    .collect(),
            ),
            Humanoid::Armature(names) => (armature.clone(), names.clone()),
        };
        let mut sent_of = vec![None; posed.bones.len()];
        for (k, (bone, _)) in names.iter().enumerate() {
            sent_of[*bone] = Some(k);
        }
        let sent: Vec<Sent> = names
            .iter()
            .map(|&(bone, _)| {
                let mut up = posed.bones[bone].parent;
                while let Some(p) = up {
                    if sent_of[p].is_some() {
                        break;
                    }
                    up = posed.bones[p].parent;
                }
                let from = up.map_or(Point3::origin(), |p| posed.bones[p].head);
                Sent {
                    bone,
                    above: up.and_then(|p| sent_of[p]),
                    offset: vmc::point(posed.bones[bone].head - from),
                }
            })
            .collect();
        let mut messages = Vec::new();
        for (k, (_, name)) in names.iter().enumerate() {
            messages.push((message(vmc::BONE_POS, transform(name)), Fill::Bone(k)));
        }
        messages.push((message(vmc::ROOT_POS, transform("root")), Fill::Root));
        messages.push((
            message(
                vmc::OK,
                vec![
                    OscType::Int(1),
                    OscType::Int(vmc::CALIBRATED),
                    OscType::Int(vmc::MODE_NORMAL),
                    OscType::Int(0),
                ],
            ),
            Fill::Ok,
        ));
        messages.push((message(vmc::TIME, vec![OscType::Float(0.0)]), Fill::Time));
        let (bundles, fills) = pack(messages, MAX_BUNDLE_BYTES);
        let n = posed.bones.len();
        Ok(VmcOutput {
            name: format!("vmc {}", settings.target),
            destination,
            rest: posed.bones.iter().map(|b| b.rest).collect(),
            world: vec![UnitQuaternion::identity(); n],
            last: vec![UnitQuaternion::identity(); sent.len()],
            shown: Shown::new(n, settings.tracking_lost, settings.rest_speed_deg_s),
            embedded: settings.humanoid == Humanoid::Embedded,
            armature: posed,
            own: None,
            sent,
            bundles,
            fills,
            buf: Vec::with_capacity(2 * MAX_BUNDLE_BYTES),
            root_position: settings.root_position,
            origin: None,
            travel: Vector3::zeros(),
            tracked: false,
            started: Instant::now(),
        })
    }

    /// The embedded humanoid's retargeter for `profile` (built when the profile first comes,
    /// or changes: never in steady state).
    fn own(&mut self, profile: Profile) -> &mut Retargeter {
        if self.own.as_ref().is_none_or(|o| o.profile != profile) {
            let mapping = mapping::map(
                &self.armature,
                profile.skeleton(),
                &MappingSettings::default(),
                &Choices::default(),
            );
            let settings = RetargetSettings {
                mode: Mode::Match,
                ..RetargetSettings::default()
            };
            let plan = Plan::new(&self.armature, &mapping, &settings, &[]);
            self.own = Some(Own {
                profile,
                retargeter: Retargeter::new(plan),
            });
        }
        &mut self.own.as_mut().expect("built above").retargeter
    }

    /// The bones sent, by Unity name, and the armature bone each is.
    pub fn bones(&self) -> impl Iterator<Item = usize> + '_ {
        self.sent.iter().map(|s| s.bone)
    }

    /// Each bone's turn from rest in armature axes, parents first: `G = G_parent · A0 P A0⁻¹`
    /// (`A0` the bone's rest frame, `P` its rotation in that frame).
    fn world_turns(&mut self) {
        for (i, b) in self.armature.bones.iter().enumerate() {
            let p = self.shown.bones[i].rotation;
            let local = self.rest[i] * p * self.rest[i].inverse();
            self.world[i] = match b.parent {
                Some(parent) => self.world[parent] * local,
                None => local,
            };
        }
    }

    /// Sent and failed datagrams.
    pub fn counts(&self) -> (u64, u64) {
        (self.destination.sent, self.destination.failed)
    }
}

impl Output for VmcOutput {
    fn name(&self) -> &str {
        &self.name
    }

    fn send(&mut self, frame: &OutputFrame<'_>) {
        let now = Instant::now();
        if let Some(human) = frame.human {
            if frame.intent == Intent::Follow {
                let skeleton = human.profile.skeleton();
                let root = skeleton
                    .joints
                    .iter()
                    .position(|j| j.parent.is_none())
                    .and_then(|r| human.joints.get(r))
                    .map(|j| j.position);
                if let Some(root) = root.filter(|p| p.coords.iter().all(|v| v.is_finite())) {
                    let origin = *self.origin.get_or_insert(root);
                    self.travel = root - origin;
                }
            }
            self.tracked = human.joints.iter().any(|j| j.confidence >= 0.5);
            if self.embedded {
                self.own(human.profile).step(human);
            }
        }
        if frame.intent != Intent::Follow {
            // Found again: the travel starts from where they are then.
            self.origin = None;
            self.tracked = false;
        }
        if !self.destination.due(now) {
            return;
        }
        self.destination.advance(now);
        // Before the first performer frame the embedded humanoid stands in the T-pose.
        let own = self.own.take();
        match (&own, self.embedded) {
            (Some(o), true) => self
                .shown
                .update(o.retargeter.pose(), frame.intent, frame.dt_s),
            (None, true) => {}
            (_, false) => self.shown.update(frame.pose, frame.intent, frame.dt_s),
        }
        self.own = own;
        self.fill_and_send(now);
    }

    fn status(&self, out: &mut String) {
        use std::fmt::Write as _;
        let d = &self.destination;
        let _ = write!(out, "{}: {} sent {} failed", self.name, d.sent, d.failed);
        if d.failed > 0
            && let Some(kind) = d.last_error
        {
            let _ = write!(out, " ({})", why_failed(kind));
        }
    }
}

impl VmcOutput {
    fn fill_and_send(&mut self, now: Instant) {
        self.world_turns();
        let seconds = now.duration_since(self.started).as_secs_f64();
        let travel = if self.root_position {
            vmc::point(self.travel)
        } else {
            Vector3::zeros()
        };
        for (bundle, fills) in self.bundles.iter_mut().zip(&self.fills) {
            let OscPacket::Bundle(b) = bundle else {
                continue;
            };
            for (packet, fill) in b.content.iter_mut().zip(fills) {
                let OscPacket::Message(m) = packet else {
                    continue;
                };
                match *fill {
                    Fill::Bone(k) => {
                        let s = &self.sent[k];
                        let g = self.world[s.bone];
                        let above = s.above.map_or(UnitQuaternion::identity(), |a| {
                            self.world[self.sent[a].bone]
                        });
                        let mut q = vmc::rotation(&(above.inverse() * g));
                        if q.quaternion().dot(self.last[k].quaternion()) < 0.0 {
                            q = UnitQuaternion::new_unchecked(-q.into_inner());
                        }
                        self.last[k] = q;
                        let q = q.quaternion();
                        let o = s.offset;
                        set_floats(&mut m.args[1..], &[o.x, o.y, o.z, q.i, q.j, q.k, q.w]);
                    }
                    Fill::Root => {
                        set_floats(
                            &mut m.args[1..],
                            &[travel.x, travel.y, travel.z, 0.0, 0.0, 0.0, 1.0],
                        );
                    }
                    Fill::Ok => m.args[3] = OscType::Int(i32::from(self.tracked)),
                    Fill::Time => set_floats(&mut m.args, &[seconds]),
                }
            }
            self.buf.clear();
            let _ = rosc::encoder::encode_into(bundle, &mut self.buf);
            self.destination.send(&self.buf, now);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::retarget::Pose;
    use crate::skeleton::frame::SkeletonFrame;
    use crate::source::Event;
    use crate::source::osc_in::{Assembler, Format, OscSettings, OscStats};
    use std::sync::Arc;
    use std::time::Duration;

    #[test]
    fn rigmaps_scorer_maps_the_humanoid_limb_for_limb() {
        let arm = embedded_armature();
        for profile in Profile::ALL {
            let skeleton = profile.skeleton();
            let m = mapping::map(
                &arm,
                skeleton,
                &MappingSettings::default(),
                &Choices::default(),
            );
            let human = m.human_bones();
            for (unity, expected) in [
                ("LeftUpperArm", "upper_arm.L"),
                ("LeftLowerArm", "forearm.L"),
                ("RightUpperArm", "upper_arm.R"),
                ("LeftUpperLeg", "thigh.L"),
                ("RightLowerLeg", "shin.R"),
            ] {
                let i = arm.bone_index(unity).unwrap();
                let got = human[i].map(|h| skeleton.bones[h].name);
                assert_eq!(got, Some(expected), "{profile}: {unity}");
            }
        }
    }

    /// The performer's T-pose with the left arm raised `deg` above the horizontal, in the
    /// frontal plane (the elbow and hand turned about the shoulder).
    fn raised_left_arm(deg: f64) -> SkeletonFrame {
        let mut f = SkeletonFrame::rest(Profile::Nite);
        let s = Profile::Nite.skeleton();
        let at = |n: &str| s.joints.iter().position(|j| j.name == n).unwrap();
        let shoulder = f.joints[at("left_shoulder")].position;
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg.to_radians());
        for j in ["left_elbow", "left_hand"] {
            let p = &mut f.joints[at(j)].position;
            *p = shoulder + turn * (*p - shoulder);
        }
        f
    }

    #[test]
    fn what_it_sends_a_marionette_reads_back_as_the_performers_pose() {
        let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        sink.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let settings = VmcOutputSettings {
            target: sink.local_addr().unwrap(),
            rate_hz: 240.0,
            ..VmcOutputSettings::default()
        };
        let arm = embedded_armature();
        let mut out = VmcOutput::open(&settings, &arm).unwrap();
        let performer = raised_left_arm(40.0);
        let pose = Pose {
            time_s: 0.0,
            user: 1,
            bones: Vec::new(),
        };
        // Following eases in from the T-pose (90°/s, at most a quarter second a step): a dozen
        // steps reach the pose.
        for k in 0..12 {
            std::thread::sleep(Duration::from_millis(6));
            out.send(&OutputFrame {
                pose: &pose,
                human: Some(&performer),
                dt_s: if k == 0 { 0.0 } else { 1.0 },
                intent: Intent::Follow,
                pulses_off: false,
            });
        }
        let mut marionette = Assembler::new(
            OscSettings {
                format: Format::Vmc,
                ..OscSettings::default()
            },
            Arc::new(OscStats::default()),
        );
        let mut frames = Vec::new();
        let mut buf = [0u8; 2048];
        let mut datagrams = 0;
        while let Ok(n) = sink.recv(&mut buf) {
            assert!(n <= MAX_BUNDLE_BYTES, "{n} bytes");
            datagrams += 1;
            marionette.packet(&buf[..n], 0.1, &mut |e| {
                if let Event::Frame(f) = e {
                    frames.push(f)
                }
            });
        }
        assert!(datagrams >= 6, "{datagrams} datagrams");
        let got = frames.last().expect("a frame");
        assert_eq!(got.profile, Profile::KinectV2);
        let dir = |f: &SkeletonFrame, a: &str, b: &str| {
            (f.joint(b).unwrap().position - f.joint(a).unwrap().position).normalize()
        };
        for ((a, b), (c, d)) in [
            (
                ("left_shoulder", "left_elbow"),
                ("ShoulderLeft", "ElbowLeft"),
            ),
            (("left_elbow", "left_hand"), ("ElbowLeft", "WristLeft")),
            (
                ("right_shoulder", "right_elbow"),
                ("ShoulderRight", "ElbowRight"),
            ),
            (("left_hip", "left_knee"), ("HipLeft", "KneeLeft")),
            (("torso", "neck"), ("SpineMid", "SpineShoulder")),
        ] {
            let want = dir(&performer, a, b);
            let have = dir(got, c, d);
            let angle = want.angle(&have).to_degrees();
            assert!(angle < 1.0, "{a}→{b}: {angle:.2}° ({want:?} vs {have:?})");
        }
        // The left arm is up: the marionette's left elbow is above its shoulder.
        assert!(dir(got, "ShoulderLeft", "ElbowLeft").y > 0.6);
    }
}
