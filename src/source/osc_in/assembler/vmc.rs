//! VMC in (`format = "vmc"`, `[source] kind = "vmc"`): rigmap as a VMC *marionette*
//! ([`crate::protocol::vmc`]). The bones a performer sends (`/VMC/Ext/Root/Pos`,
//! `/VMC/Ext/Bone/Pos`, local to their parents, in Unity's frame) are put together by forward
//! kinematics into the kinect-v2 profile's 25 joints in performer space: the spine from Hips,
//! Chest and Neck, the head 12 cm up the Head bone, shoulders, elbows, wrists, hips, knees and
//! ankles at the bones that start there, the hand, its tip and the thumb from the middle
//! finger and thumb bones (or, for a performer without fingers, at rigmap's humanoid's offsets
//! turned with the hand, so the hand's turn still comes through), the feet at the toes.
//!
//! A frame ends at `/VMC/Ext/T`, which performers send once a frame (so a pose spread over
//! several bundles is one frame); from a performer that sends no `T`, at the end of each bundle
//! holding a bone, or at `/VMC/Ext/OK` for loose messages. A bone sent with no position (all zero: some performers send rotations only)
//! takes rigmap's humanoid's rest offset; a body bone never sent (a rig without UpperChest)
//! passes its parent's transform on. Joints whose bones never came are untracked.
//! `/VMC/Ext/OK 0` (no avatar loaded) loses the performer. One performer: user 1.

use heapless::Vec as HVec;
use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3};
use rosc::{OscMessage, OscType};

use super::super::{MAX_USERS, OscStats};
use super::{Assembler, Assembly, float, int};
use crate::protocol::vmc::{self, HUMANOID};
use crate::skeleton::frame::{NOT_TRACKED, TRACKED};
use crate::source::Event;

/// The user a VMC performer is.
pub(super) const VMC_USER: u32 = 1;

const BONES: usize = HUMANOID.len();

/// Bones that stand for a point of a part rather than a joint of the body (fingers, toes):
/// when never sent, they sit at the humanoid's offset from their parent.
fn is_point(name: &str) -> bool {
    name.contains("Toes") || name.contains("Middle") || name.contains("Thumb")
}

/// What a VMC performer has sent so far.
#[derive(Debug, Clone)]
pub(super) struct VmcBody {
    position: [Vector3<f64>; BONES],
    rotation: [UnitQuaternion<f64>; BONES],
    given: [bool; BONES],
    root: (Vector3<f64>, UnitQuaternion<f64>),
    /// Bones came since the last frame.
    changed: bool,
    /// The performer sends `/VMC/Ext/T`: frames end there (a pose spread over several
    /// bundles is one frame), not at each bundle's end.
    pub(super) timed: bool,
    world: [(Vector3<f64>, UnitQuaternion<f64>); BONES],
}

impl Default for VmcBody {
    fn default() -> VmcBody {
        VmcBody {
            position: [Vector3::zeros(); BONES],
            rotation: [UnitQuaternion::identity(); BONES],
            given: [false; BONES],
            root: (Vector3::zeros(), UnitQuaternion::identity()),
            changed: false,
            timed: false,
            world: [(Vector3::zeros(), UnitQuaternion::identity()); BONES],
        }
    }
}

/// The kinect-v2 joints, in the profile's order, as (bone, offset along it in the bone's own
/// Unity frame).
const JOINTS: [(&str, &str, [f64; 3]); 25] = [
    ("SpineBase", "Hips", [0.0; 3]),
    ("SpineMid", "Chest", [0.0; 3]),
    ("SpineShoulder", "Neck", [0.0; 3]),
    ("Neck", "Head", [0.0; 3]),
    ("Head", "Head", [0.0, 0.12, 0.0]),
    ("ShoulderLeft", "LeftUpperArm", [0.0; 3]),
    ("ElbowLeft", "LeftLowerArm", [0.0; 3]),
    ("WristLeft", "LeftHand", [0.0; 3]),
    ("HandLeft", "LeftMiddleProximal", [0.0; 3]),
    ("HandTipLeft", "LeftMiddleDistal", [-0.025, 0.0, 0.0]),
    ("ThumbLeft", "LeftThumbDistal", [0.0; 3]),
    ("ShoulderRight", "RightUpperArm", [0.0; 3]),
    ("ElbowRight", "RightLowerArm", [0.0; 3]),
    ("WristRight", "RightHand", [0.0; 3]),
    ("HandRight", "RightMiddleProximal", [0.0; 3]),
    ("HandTipRight", "RightMiddleDistal", [0.025, 0.0, 0.0]),
    ("ThumbRight", "RightThumbDistal", [0.0; 3]),
    ("HipLeft", "LeftUpperLeg", [0.0; 3]),
    ("KneeLeft", "LeftLowerLeg", [0.0; 3]),
    ("AnkleLeft", "LeftFoot", [0.0; 3]),
    ("FootLeft", "LeftToes", [0.0; 3]),
    ("HipRight", "RightUpperLeg", [0.0; 3]),
    ("KneeRight", "RightLowerLeg", [0.0; 3]),
    ("AnkleRight", "RightFoot", [0.0; 3]),
    ("FootRight", "RightToes", [0.0; 3]),
];

/// The bone's nearest ancestor (itself included) that was sent; `None` if none was.
fn sent_or_above(given: &[bool; BONES], mut i: usize) -> Option<usize> {
    loop {
        if given[i] {
            return Some(i);
        }
        i = HUMANOID[i].parent?;
    }
}

impl VmcBody {
    /// Forward kinematics, in Unity's frame.
    fn solve(&mut self) {
        for (i, b) in HUMANOID.iter().enumerate() {
            let (offset, turn) = if self.given[i] {
                let p = self.position[i];
                let p = if p.norm() < 1e-4 {
                    // No position sent: the humanoid's, from the nearest bone above that came.
                    let above = b
                        .parent
                        .and_then(|p| sent_or_above(&self.given, p))
                        .map_or(Point3::origin(), |a| HUMANOID[a].head());
                    vmc::point(b.head() - above)
                } else {
                    p
                };
                (p, self.rotation[i])
            } else if is_point(b.name) {
                (b.unity_offset(), UnitQuaternion::identity())
            } else {
                // A body bone the rig does not have: its parent's transform passes on.
                (Vector3::zeros(), UnitQuaternion::identity())
            };
            let (pp, pr) = match b.parent {
                Some(p) => self.world[p],
                None => self.root,
            };
            self.world[i] = (pp + pr * offset, pr * turn);
        }
    }
}

impl Assembler {
    /// VMC: `/VMC/Ext/Root/Pos`, `/VMC/Ext/Bone/Pos`, `/VMC/Ext/OK`, `/VMC/Ext/T`; the rest of
    /// the protocol (blend shapes, cameras, devices) is read and ignored.
    pub(super) fn vmc(
        &mut self,
        m: &OscMessage,
        now_s: f64,
        in_bundle: bool,
        touched: &mut HVec<u32, MAX_USERS>,
        out: &mut dyn FnMut(Event),
    ) {
        let args = &m.args;
        match m.addr.as_str() {
            vmc::BONE_POS | vmc::ROOT_POS => {
                let parsed = match args.as_slice() {
                    [OscType::String(name), rest @ ..] if rest.len() >= 7 => {
                        let f: HVec<f64, 7> = rest[..7].iter().filter_map(float).collect();
                        (f.len() == 7).then_some((name.as_str(), f))
                    }
                    _ => None,
                };
                let Some((name, f)) = parsed else {
                    return OscStats::add(&self.stats.bad_arguments);
                };
                if !f.iter().all(|v| v.is_finite()) {
                    return OscStats::add(&self.stats.non_finite);
                }
                let q = Quaternion::new(f[6], f[3], f[4], f[5]);
                if q.norm() < 1e-6 {
                    return OscStats::add(&self.stats.bad_arguments);
                }
                let rotation = UnitQuaternion::from_quaternion(q);
                let position = Vector3::new(f[0], f[1], f[2]);
                let body = self.vmc_body.get_or_insert_with(Box::default);
                if m.addr == vmc::ROOT_POS {
                    body.root = (position, rotation);
                } else if let Some(i) = vmc::humanoid_index(name) {
                    body.position[i] = position;
                    body.rotation[i] = rotation;
                    body.given[i] = true;
                    body.changed = true;
                } else if !vmc::BONE_NAMES.contains(&name) {
                    return OscStats::add(&self.stats.unknown);
                }
                if in_bundle && !touched.contains(&VMC_USER) {
                    let _ = touched.push(VMC_USER);
                }
            }
            vmc::OK => match args.first().and_then(int) {
                Some(0) => self.lose(i64::from(VMC_USER), out),
                Some(_) if !in_bundle && !self.vmc_body.as_ref().is_some_and(|b| b.timed) => {
                    self.vmc_frame(now_s, touched, out)
                }
                Some(_) => {}
                None => OscStats::add(&self.stats.bad_arguments),
            },
            vmc::TIME => {
                self.vmc_body.get_or_insert_with(Box::default).timed = true;
                self.vmc_frame(now_s, touched, out);
            }
            addr if addr.starts_with("/VMC/") => {}
            _ => OscStats::add(&self.stats.unknown),
        }
    }

    /// The joints from the bones sent so far, as user 1's frame in the making; finished here
    /// for loose messages, at the bundle's end otherwise.
    pub(super) fn vmc_frame(
        &mut self,
        now_s: f64,
        touched: &mut HVec<u32, MAX_USERS>,
        out: &mut dyn FnMut(Event),
    ) {
        let Some(mut body) = self.vmc_body.take() else {
            return;
        };
        if !body.changed || !body.given[0] {
            self.vmc_body = Some(body);
            return;
        }
        body.changed = false;
        body.solve();
        let skeleton = self.profile.skeleton();
        for (name, bone, along) in JOINTS {
            let (Some(j), Some(b)) = (
                skeleton.joints.iter().position(|x| x.name == name),
                vmc::humanoid_index(bone),
            ) else {
                continue;
            };
            let (p, r) = body.world[b];
            let p = p + r * Vector3::from(along);
            // Tracked where its bone (or, for a point of a hand or foot, the bone it hangs
            // from) came.
            let tracked = sent_or_above(&body.given, b).is_some_and(|s| {
                s == b || (is_point(HUMANOID[b].name) && !is_point(HUMANOID[s].name))
            });
            let confidence = if tracked { TRACKED } else { NOT_TRACKED };
            self.joint(
                i64::from(VMC_USER),
                j,
                Point3::from(vmc::point(p)),
                confidence,
                now_s,
                Assembly::Bundle,
                touched,
                out,
            );
        }
        self.vmc_body = Some(body);
        if let Some(k) = touched.iter().position(|&u| u == VMC_USER) {
            touched.swap_remove(k);
            self.finish(VMC_USER, now_s, out);
        }
    }
}
