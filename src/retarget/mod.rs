//! Retargeting: each tracked frame in, the armature's bone rotations out.
//!
//! Built once from the mapping, a [`Plan`] holds per armature bone: the human bone driving it,
//! the human bone its rotation is measured against, its share of a spread run, its rest frame
//! (the change of basis) and its options. Per frame, [`Retargeter::step`] runs the human
//! tracker ([`human`]) and then, parents first:
//!
//! - **transfer** (`mode = "transfer"`, the default, for puppets and non-human characters):
//!   the human bone's rotation relative to its reference, `Q = G_ref⁻¹ · G_h` (G being a
//!   bone's turn from its rest frame, in performer space), is given to the armature bone in
//!   its own rest frame, `P = A0⁻¹ · Q · A0`: the bone turns about the same axis of the room by
//!   the same angle. At the performer's rest pose every bone is at its rest pose: servo neutral
//!   is rest. The reference is the human bone driving the nearest driven armature ancestor
//!   when that is an ancestor in the human skeleton too (so a rig without clavicles or pelvis
//!   bones still composes exactly), else the human bone's own parent (so a lamp's upper half
//!   on the right arm turns with the right arm, not relative to the left).
//! - **match** (`mode = "match"`, for human-shaped rigs): the armature bone points where the
//!   performer's bone points, twisting with it, whatever the rig's rest pose (A-pose, T-pose):
//!   the world target is `align_y(G_h · A0, d_h)` and the local rotation follows from the
//!   armature's own parent as posed.
//!
//! A *spread* run (several armature bones on one human bone, consecutive in a chain) shares
//! the rotation: each bone takes `Q^(1/k)` about the same axis, so the run as a whole turns by
//! `Q`. Then each bone's options ([`options`]), then the optional One Euro filter on the output
//! rotation, then forward kinematics for world heads and tails. Unmapped bones keep their rest
//! rotation relative to their parent. Buffers are allocated when the retargeter is built; a
//! step allocates nothing.

pub mod filter;
pub mod human;
pub mod options;

use nalgebra::{Point3, UnitQuaternion, Vector3};

use crate::armature::{Armature, Motion};
use crate::mapping::Mapping;
use crate::rotation::align_y;
use crate::rotation::euler::{EulerOrder, to_euler_deg};
use crate::skeleton::HumanSkeleton;
use crate::skeleton::frame::SkeletonFrame;
use filter::{OneEuroParams, QuatFilter};
use human::{HumanTracker, TrackerSettings};
use options::BoneOptions;

/// How human rotations become armature rotations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Rotation from rest, bone by bone: for puppets (servo neutral = rest) and for
    /// characters unlike a person.
    #[default]
    Transfer,
    /// Directions matched: for human rigs, whatever their rest pose.
    Match,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Transfer => "transfer",
            Mode::Match => "match",
        }
    }

    pub fn from_name(s: &str) -> Option<Mode> {
        [Mode::Transfer, Mode::Match]
            .into_iter()
            .find(|m| m.name() == s)
    }
}

/// `[retarget]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct RetargetSettings {
    pub mode: Mode,
    /// Take the first fully tracked frame as the performer's rest pose.
    pub calibrate: bool,
    pub tracker: TrackerSettings,
    /// One Euro on the output rotations; `None`: off.
    pub rotation_filter: Option<OneEuroParams>,
    /// Euler order of bones without one of their own.
    pub euler: EulerOrder,
}

impl Default for RetargetSettings {
    fn default() -> RetargetSettings {
        RetargetSettings {
            mode: Mode::Transfer,
            calibrate: false,
            tracker: TrackerSettings::default(),
            rotation_filter: None,
            euler: EulerOrder::Xyz,
        }
    }
}

#[derive(Debug, Clone)]
struct PlanBone {
    parent: Option<usize>,
    human: Option<usize>,
    /// Transfer: the human bone the rotation is measured against (`None`: the world).
    reference: Option<usize>,
    /// First bone of this bone's spread run (itself when alone).
    run_head: usize,
    weight: f64,
    rest: UnitQuaternion<f64>,
    rest_local: UnitQuaternion<f64>,
    /// Rest head minus the parent's rest head (the rest head for a root).
    head_offset: Vector3<f64>,
    length: f64,
    motion: Motion,
    /// Index into [`Plan::options`]: bones without options of their own share one entry per
    /// Euler order, so a plan of 10⁶ bones holds a few option sets, not 10⁶.
    options: u32,
}

/// What is fixed for a mapping: computed once, used every frame.
#[derive(Debug, Clone)]
pub struct Plan {
    pub skeleton: &'static HumanSkeleton,
    pub settings: RetargetSettings,
    pub names: Vec<String>,
    bones: Vec<PlanBone>,
    options: Vec<BoneOptions>,
}

impl Plan {
    /// `options` gives per-bone options by armature bone index; others get defaults.
    pub fn new(
        arm: &Armature,
        mapping: &Mapping,
        settings: &RetargetSettings,
        options: &[(usize, BoneOptions)],
    ) -> Plan {
        let skeleton = mapping.profile.skeleton();
        let n = arm.bones.len();
        let human_of = mapping.human_bones();
        // Every step below is one pass over the bones (parents come before children), so a
        // plan of 10⁶ bones takes no longer than reading them.
        let mut options_of: Vec<Option<&BoneOptions>> = vec![None; n];
        for (k, o) in options {
            if let Some(slot) = options_of.get_mut(*k) {
                *slot = Some(o);
            }
        }
        // The nearest ancestor that a human bone drives.
        let mut driven_above: Vec<Option<usize>> = vec![None; n];
        for (i, b) in arm.bones.iter().enumerate() {
            driven_above[i] = b.parent.and_then(|p| {
                if human_of[p].is_some() {
                    Some(p)
                } else {
                    driven_above[p]
                }
            });
        }
        let is_human_ancestor = |anc: usize, mut b: usize| {
            while let Some(p) = skeleton.bones[b].parent {
                if p == anc {
                    return true;
                }
                b = p;
            }
            false
        };
        let mut bones: Vec<PlanBone> = Vec::with_capacity(n);
        let mut option_sets: Vec<BoneOptions> = Vec::new();
        // The shared entry of defaults for each Euler order, once one is used.
        let mut defaults: Vec<(EulerOrder, u32)> = Vec::new();
        for (i, b) in arm.bones.iter().enumerate() {
            let h = human_of[i];
            let run_head = match (b.parent, h) {
                (Some(p), Some(_)) if human_of[p] == h => bones[p].run_head,
                _ => i,
            };
            let reference = h.and_then(|h| match driven_above[i].and_then(|p| human_of[p]) {
                Some(hp) if hp != h && is_human_ancestor(hp, h) => Some(hp),
                _ => skeleton.bones[h].parent,
            });
            let (rest_local, head_offset) = match b.parent {
                Some(p) => (
                    arm.bones[p].rest.inverse() * b.rest,
                    b.head - arm.bones[p].head,
                ),
                None => (b.rest, b.head.coords),
            };
            let opts = match options_of[i] {
                Some(o) => {
                    option_sets.push(o.clone());
                    option_sets.len() as u32 - 1
                }
                None => {
                    let euler = b.euler.unwrap_or(settings.euler);
                    match defaults.iter().find(|(e, _)| *e == euler) {
                        Some(&(_, k)) => k,
                        None => {
                            option_sets.push(BoneOptions {
                                euler,
                                ..BoneOptions::default()
                            });
                            let k = option_sets.len() as u32 - 1;
                            defaults.push((euler, k));
                            k
                        }
                    }
                }
            };
            bones.push(PlanBone {
                parent: b.parent,
                human: h,
                reference,
                run_head,
                weight: 1.0,
                rest: b.rest,
                rest_local,
                head_offset,
                length: b.length(),
                motion: b.motion,
                options: opts,
            });
        }
        // A run's rotation is spread evenly over its driven bones.
        let mut run_len = vec![0usize; n];
        for b in bones.iter().filter(|b| b.human.is_some()) {
            run_len[b.run_head] += 1;
        }
        for b in bones.iter_mut().filter(|b| b.human.is_some()) {
            b.weight = 1.0 / run_len[b.run_head].max(1) as f64;
        }
        Plan {
            skeleton,
            settings: settings.clone(),
            names: arm.bones.iter().map(|b| b.name.clone()).collect(),
            bones,
            options: option_sets,
        }
    }

    pub fn len(&self) -> usize {
        self.bones.len()
    }

    pub fn is_empty(&self) -> bool {
        self.bones.is_empty()
    }

    /// The human bone driving armature bone `i`.
    pub fn human_of(&self, i: usize) -> Option<usize> {
        self.bones[i].human
    }
}

/// One armature bone, posed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BonePose {
    /// Rotation relative to the bone's rest pose in its parent, in the bone's own frame (what
    /// Blender calls the pose bone's rotation).
    pub rotation: UnitQuaternion<f64>,
    /// The same as Euler angles `[x, y, z]` in degrees, in the bone's order.
    pub euler_deg: [f64; 3],
    /// The order `euler_deg` is in (the bone's own, or `[retarget] euler`).
    pub euler_order: EulerOrder,
    /// World head and tail in armature space, by forward kinematics.
    pub head: Point3<f64>,
    pub tail: Point3<f64>,
    /// A human bone drives this bone.
    pub driven: bool,
    /// Its human bone's joints are tracked (or held) this frame.
    pub tracked: bool,
}

/// The armature's pose for one frame, one entry per armature bone in armature order.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    pub time_s: f64,
    pub user: u32,
    pub bones: Vec<BonePose>,
}

/// Turns frames into poses.
pub struct Retargeter {
    plan: Plan,
    tracker: HumanTracker,
    calibrated: bool,
    pose: Pose,
    world: Vec<UnitQuaternion<f64>>,
    delta: Vec<UnitQuaternion<f64>>,
    run_rotation: Vec<UnitQuaternion<f64>>,
    filters: Vec<QuatFilter>,
    last_time_s: Option<f64>,
}

impl Retargeter {
    pub fn new(plan: Plan) -> Retargeter {
        let n = plan.len();
        let rest = Pose {
            time_s: 0.0,
            user: 0,
            bones: vec![
                BonePose {
                    rotation: UnitQuaternion::identity(),
                    euler_deg: [0.0; 3],
                    euler_order: EulerOrder::default(),
                    head: Point3::origin(),
                    tail: Point3::origin(),
                    driven: false,
                    tracked: false,
                };
                n
            ],
        };
        let filter = QuatFilter::new(plan.settings.rotation_filter.unwrap_or_default());
        let mut r = Retargeter {
            tracker: HumanTracker::new(plan.skeleton, plan.settings.tracker),
            calibrated: false,
            pose: rest,
            world: vec![UnitQuaternion::identity(); n],
            delta: vec![UnitQuaternion::identity(); n],
            run_rotation: vec![UnitQuaternion::identity(); n],
            filters: vec![filter; n],
            last_time_s: None,
            plan,
        };
        r.forward(None);
        r
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The human side, for tests and tools.
    pub fn tracker(&self) -> &HumanTracker {
        &self.tracker
    }

    /// The last pose.
    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    /// Takes `frame` as the performer's rest pose.
    pub fn calibrate(&mut self, frame: &SkeletonFrame) -> bool {
        self.calibrated = self.tracker.calibrate(frame);
        self.calibrated
    }

    /// One frame in, the pose out.
    pub fn step(&mut self, frame: &SkeletonFrame) -> &Pose {
        if self.plan.settings.calibrate
            && !self.calibrated
            && frame
                .joints
                .iter()
                .all(|j| j.confidence >= self.plan.settings.tracker.confidence_min)
        {
            self.calibrate(frame);
        }
        self.tracker.update(frame);
        let dt = match self.last_time_s {
            Some(t) if frame.time_s > t => frame.time_s - t,
            _ => 0.0,
        };
        if frame.time_s.is_finite() {
            self.last_time_s = Some(frame.time_s);
        }
        self.pose.time_s = frame.time_s;
        self.pose.user = frame.user;
        self.forward(Some(dt));
        &self.pose
    }

    /// Computes every bone's rotation and forward kinematics, parents first: for a frame
    /// `dt` seconds after the last, or with `None` the rest pose (at construction).
    fn forward(&mut self, dt: Option<f64>) {
        let mode = self.plan.settings.mode;
        for i in 0..self.plan.bones.len() {
            let b = &self.plan.bones[i];
            let (parent_world, parent_delta, parent_head) = match b.parent {
                Some(p) => (self.world[p], self.delta[p], self.pose.bones[p].head),
                None => (
                    UnitQuaternion::identity(),
                    UnitQuaternion::identity(),
                    Point3::origin(),
                ),
            };
            let mut local = UnitQuaternion::identity();
            let mut tracked = false;
            if let (Some(h), true) = (b.human, dt.is_some()) {
                tracked = self.tracker.live(h);
                if b.run_head == i {
                    let g_h = self.tracker.world_delta(h);
                    self.run_rotation[i] = match mode {
                        Mode::Transfer => {
                            let g_ref = b.reference.map_or_else(UnitQuaternion::identity, |r| {
                                self.tracker.world_delta(r)
                            });
                            g_ref.inverse() * g_h
                        }
                        Mode::Match => {
                            let target = align_y(&(g_h * b.rest), &self.tracker.direction(h))
                                * b.rest.inverse();
                            parent_delta.inverse() * target
                        }
                    };
                }
                let q = self.run_rotation[b.run_head];
                let share = if b.weight == 1.0 { q } else { q.powf(b.weight) };
                local = self.plan.options[b.options as usize]
                    .apply(b.rest.inverse() * share * b.rest, &b.motion);
                if let (Some(dt), Some(_)) = (dt, self.plan.settings.rotation_filter) {
                    local = self.filters[i].filter(local, dt);
                }
            }
            let world = parent_world * b.rest_local * local;
            self.world[i] = world;
            self.delta[i] = world * b.rest.inverse();
            let head = match b.parent {
                Some(_) => parent_head + parent_delta * b.head_offset,
                None => Point3::from(b.head_offset),
            };
            let out = &mut self.pose.bones[i];
            out.rotation = local;
            let euler = self.plan.options[b.options as usize].euler;
            out.euler_deg = to_euler_deg(&local, euler);
            out.euler_order = euler;
            out.head = head;
            out.tail = head + world * Vector3::new(0.0, b.length, 0.0);
            out.driven = b.human.is_some();
            out.tracked = tracked;
        }
    }
}

/// Which angle of a bone an output follows: one of its Euler angles (in the bone's order), or
/// its twist about its own axis. Servo channels and OSC parameters both take one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
    Twist,
}

impl Axis {
    /// As the TOML writes it.
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
            Axis::Twist => "twist",
        }
    }

    pub fn from_name(s: &str) -> Option<Axis> {
        Some(match s {
            "x" => Axis::X,
            "y" => Axis::Y,
            "z" => Axis::Z,
            "twist" => Axis::Twist,
            _ => return None,
        })
    }

    /// The bone's angle about this axis, degrees.
    pub fn angle_deg(self, bone: &BonePose) -> f64 {
        match self {
            Axis::X => bone.euler_deg[0],
            Axis::Y => bone.euler_deg[1],
            Axis::Z => bone.euler_deg[2],
            Axis::Twist => {
                // The twist part of q about the bone's axis (+Y): (w, 0, y, 0) normalised.
                let q = bone.rotation.quaternion();
                let (w, y) = (q.w, q.j);
                if w.abs() + y.abs() < 1e-12 {
                    0.0
                } else {
                    let t = 2.0 * y.atan2(w).to_degrees();
                    // Into (−180, 180].
                    if t > 180.0 {
                        t - 360.0
                    } else if t <= -180.0 {
                        t + 360.0
                    } else {
                        t
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::{Choices, MappingSettings, map};
    use crate::skeleton::Profile;

    fn lamp() -> Armature {
        crate::mapping::tests::load("lamp.toml")
    }

    fn plan(arm: &Armature, settings: &RetargetSettings) -> Plan {
        let m = map(
            arm,
            Profile::KinectV1.skeleton(),
            &MappingSettings::default(),
            &Choices::default(),
        );
        Plan::new(arm, &m, settings, &[])
    }

    #[test]
    fn references_follow_the_human_skeleton() {
        let arm = lamp();
        let p = plan(&arm, &RetargetSettings::default());
        let s = Profile::KinectV1.skeleton();
        let name = |h: Option<usize>| h.map(|h| s.bones[h].name);
        // The lamp's third bone hangs from the second (left forearm) but is driven by the
        // right upper arm: it is measured against the right clavicle, not the left forearm.
        let upper = arm.bone_index("upper_arm").unwrap();
        assert_eq!(name(p.bones[upper].human), Some("upper_arm.R"));
        assert_eq!(name(p.bones[upper].reference), Some("shoulder.R"));
        // The second bone hangs from the first, driven by the human parent of its own human
        // bone: measured against it.
        let lower = arm.bone_index("lower_arm").unwrap();
        assert_eq!(name(p.bones[lower].reference), Some("upper_arm.L"));
    }

    #[test]
    fn the_rest_pose_is_the_rest_pose_and_calibration_moves_it() {
        let arm = lamp();
        let settings = RetargetSettings {
            tracker: TrackerSettings {
                filter: None,
                ..TrackerSettings::default()
            },
            ..RetargetSettings::default()
        };
        let mut r = Retargeter::new(plan(&arm, &settings));
        let rest = SkeletonFrame::rest(Profile::KinectV1);
        for b in &r.step(&rest).bones {
            assert!(b.rotation.angle() < 1e-9);
        }
        // Arms down: the lamp bends. Calibrated there, the same pose is the rest.
        let mut down = rest.clone();
        let s = Profile::KinectV1.skeleton();
        for side in ["Left", "Right"] {
            let shoulder = down.joint(&format!("Shoulder{side}")).unwrap().position;
            for (k, j) in ["Elbow", "Wrist", "Hand"].iter().enumerate() {
                let i = s
                    .joints
                    .iter()
                    .position(|x| x.name == format!("{j}{side}"))
                    .unwrap();
                down.joints[i].position = shoulder - Vector3::new(0.0, [0.28, 0.53, 0.61][k], 0.0);
            }
        }
        assert!(r.step(&down).bones.iter().any(|b| b.rotation.angle() > 0.5));
        assert!(r.calibrate(&down));
        for b in &r.step(&down).bones {
            assert!(b.rotation.angle() < 1e-9, "{b:?}");
        }
    }
}
