//! A synthetic Kinect v1 with ground truth: a skinned glTF body, posed frame by frame by a BVH
//! clip through rigmap's own mapping and retargeting (match mode), placed in a room before a
//! simulated sensor ([`render`]), written as a depth recording ([`crate::depth::rdepth`]) whose
//! every frame carries the label plane (which pixel shows which person) and the truth: every
//! joint of the kinect-v1 and nite profiles of each posed body, in sensor millimetres.
//!
//! # Where the truth joints are
//!
//! The body's armature is mapped onto the kinect-v1 skeleton. A joint that begins a mapped
//! human bone is that armature bone's posed head (the elbow is the head of the bone mapped to
//! the forearm); a joint that only ends one (the head, the hands, the feet) is the centre of the
//! skin that bone and its children move (for the head, the skin of the bones beyond the neck),
//! so the head's truth is the middle of the head, not its crown or the neck. nite joints are read from the kinect-v1 ones as rigmap reads them anywhere
//! ([`crate::skeleton::convert`]).
//!
//! # The scene
//!
//! The sensor stands `sensor_height_m` (0.9 m) above the floor, level. The body faces it,
//! turned by `yaw_deg` (positive: turned to its left), its rest-pose middle `distance_m` away;
//! the clip's travel over the take is centred there (a walk passes through that distance, in a
//! take cut short too), and the hips' rise and fall is kept. A back wall 1.5 m behind the
//! farthest the clip takes the body (or the second person), side walls 2.5 m either side, and a
//! table beside the body. A second person stands 0.9 m to the first one's right and 0.6 m
//! farther away; or, with [`SynthSettings::second_crosses`], walks across the room 0.8 m behind
//! the farthest the first one's clip takes them, from the sensor's left to its right, turned
//! the way they walk (the clip's own travel dropped, its rise and fall kept), passing behind the
//! first person halfway through the take; the table is left out then, so nothing but the first
//! person hides them.

pub mod body;
pub mod render;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use crate::depth::rdepth::{Truth, TruthUser, Writer};
use crate::depth::{DepthError, DepthFrame, DepthInfo};
use crate::mapping::{self, Choices, MappingSettings};
use crate::retarget::{Mode, Plan, RetargetSettings, Retargeter};
use crate::skeleton::Profile;
use crate::skeleton::convert::Converter;
use crate::skeleton::frame::{JointSample, SkeletonFrame};
use crate::source::{Take, TakeError, read_take};
use body::{Body, BodyError};
use render::{Block, Kinect, Room};

/// Why a synthetic take could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error(transparent)]
    Body(#[from] BodyError),
    #[error(transparent)]
    Motion(#[from] TakeError),
    #[error(transparent)]
    Depth(#[from] DepthError),
    #[error("{}: {why}", path.display())]
    Unusable { path: PathBuf, why: String },
}

/// One person in the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Person {
    pub body: PathBuf,
    pub motion: PathBuf,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SynthSettings {
    pub person: Person,
    pub second: Option<Person>,
    /// The second person walks across behind the first instead of standing beside them.
    pub second_crosses: bool,
    pub distance_m: f64,
    pub yaw_deg: f64,
    pub width: u16,
    pub height: u16,
    pub seed: u64,
    pub sensor_height_m: f64,
    pub rate_hz: f64,
    /// At most this many frames (the whole clip by default).
    pub max_frames: Option<usize>,
    /// Each limb of the first person swings up to this many degrees off the clip's pose (see
    /// [`vary`]), 0 for the clip as it is.
    pub vary_deg: f64,
    /// The first person bends forward at the hips, slowly, between upright and this many
    /// degrees (see [`bend`]), 0 for the clip as it is.
    pub bend_deg: f64,
    /// The first person's body reshaped, for training on bodies no rig has (see [`shape`]):
    /// each limb's bones up to this many percent longer or shorter, its girth up to twice as
    /// many; 0 for the body as it is.
    pub shape_pct: f64,
    /// The seed the shape is drawn by (`seed` where `None`).
    pub shape_seed: Option<u64>,
    /// The clip time (seconds from its first frame) each take begins at; `None`: the first
    /// frame, or the one after it where it is a calibration pose ([`begin`]).
    pub start_s: Option<f64>,
}

impl Default for SynthSettings {
    fn default() -> SynthSettings {
        SynthSettings {
            person: Person {
                body: PathBuf::new(),
                motion: PathBuf::new(),
            },
            second: None,
            second_crosses: false,
            distance_m: 2.5,
            yaw_deg: 0.0,
            width: 640,
            height: 480,
            seed: 1,
            sensor_height_m: 0.9,
            rate_hz: 30.0,
            max_frames: None,
            vary_deg: 0.0,
            bend_deg: 0.0,
            shape_pct: 0.0,
            shape_seed: None,
            start_s: None,
        }
    }
}

/// A body driven by a clip, and where it stands.
struct Actor {
    body: Body,
    take: Take,
    retargeter: Retargeter,
    /// Per kinect-v1 joint, how its truth is found.
    truth_of: Vec<TruthSource>,
    /// Armature space → sensor millimetres (yaw, the half turn to face the sensor, place).
    place: Isometry3<f64>,
    /// The clip's root travel, metres in performer space, per take frame, scaled to the body.
    travel: Vec<Vector3<f64>>,
    /// How many of the clip's frames the take shows.
    shown: usize,
    user: u8,
    vertices: Vec<Point3<f64>>,
    frames: Vec<Isometry3<f64>>,
    sensor_vertices: Vec<Point3<f64>>,
    /// The clip's travel at the last pose.
    travel_now: Vector3<f64>,
    /// Where the body walks instead of the clip's own travel, as (start, velocity) in sensor
    /// metres and metres a second.
    walk: Option<(Vector3<f64>, Vector3<f64>)>,
    /// The walk's offset at the last pose, sensor metres.
    walk_now: Vector3<f64>,
}

#[derive(Debug, Clone)]
enum TruthSource {
    Head(usize),
    /// The centre of the skin these armature bones move.
    Skin(Vec<usize>, usize),
    Missing,
}

fn root_joint(take: &Take) -> usize {
    let joints = &take.profile.skeleton().joints;
    joints
        .iter()
        .position(|j| j.name == "HipCenter")
        .unwrap_or(0)
}

impl Actor {
    /// `shown_s`: how much of the clip the take shows (all of it, `None`), over which its travel
    /// is centred on `at`.
    fn new(
        person: &Person,
        user: u8,
        at: Vector3<f64>,
        yaw_deg: f64,
        start_s: Option<f64>,
        shown_s: Option<f64>,
        reshaped: Option<(f64, u64)>,
    ) -> Result<Actor, SynthError> {
        let mut body = Body::load(&person.body)?;
        let mut take = read_take(&person.motion)?;
        if take.profile != Profile::KinectV1 {
            return Err(SynthError::Unusable {
                path: person.motion.clone(),
                why: format!(
                    "a {} take: synth poses bodies from BVH clips (kinect-v1)",
                    take.profile
                ),
            });
        }
        if take.frames.is_empty() {
            return Err(SynthError::Unusable {
                path: person.motion.clone(),
                why: "no frames".into(),
            });
        }
        begin(&mut take, start_s);
        face_forward(&mut take);
        let skeleton = Profile::KinectV1.skeleton();
        if let Some((pct, seed)) = reshaped.filter(|s| s.0 > 0.0) {
            let plan = plan_of(&body);
            let (length, girth) = shape(&body.armature, |i| plan.human_of(i), pct, seed);
            body.reshape(&length, &girth);
        }
        let plan = plan_of(&body);
        let n = body.armature.bones.len();
        let human_of: Vec<Option<usize>> = (0..n).map(|i| plan.human_of(i)).collect();
        let truth_of = skeleton
            .joints
            .iter()
            .enumerate()
            .map(|(j, _)| {
                let begins = skeleton.bones.iter().position(|b| b.head == j);
                let arm_of = |h: usize| human_of.iter().position(|&x| x == Some(h));
                if let Some(a) = begins.and_then(arm_of) {
                    return TruthSource::Head(a);
                }
                let ends = skeleton.bones.iter().position(|b| b.tail == j);
                match ends.and_then(|h| arm_of(h).map(|a| (h, a))) {
                    Some((h, a)) => {
                        // The bone and its descendants that no other human bone drives (a run
                        // spread over one human bone, a neck and a head, counts as one).
                        let mut moved = vec![a];
                        let mut k = 0;
                        while k < moved.len() {
                            for &c in &body.armature.children[moved[k]] {
                                if human_of[c].is_none() || human_of[c] == Some(h) {
                                    moved.push(c);
                                }
                            }
                            k += 1;
                        }
                        // The head is what the neck carries, not the neck: where the rig has
                        // a head bone beyond the bone mapped to the human neck, its skin alone.
                        if skeleton.joints[j].name == "Head" && moved.len() > 1 {
                            moved.remove(0);
                        }
                        TruthSource::Skin(moved, a)
                    }
                    None => TruthSource::Missing,
                }
            })
            .collect::<Vec<_>>();
        if !truth_of
            .iter()
            .any(|t| matches!(t, TruthSource::Head(_) | TruthSource::Skin(..)))
        {
            return Err(SynthError::Unusable {
                path: person.body.clone(),
                why: "no bone of it maps onto the human skeleton".into(),
            });
        }
        // Its rest middle, on the floor, at `at`; facing the sensor (a half turn), then yaw.
        let mut rest = Vec::new();
        body.skin_rest(&mut rest);
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        for p in &rest {
            lo = lo.inf(&p.coords);
            hi = hi.sup(&p.coords);
        }
        let middle = Vector3::new((lo.x + hi.x) / 2.0, lo.y, (lo.z + hi.z) / 2.0);
        let turn = UnitQuaternion::from_axis_angle(
            &Vector3::y_axis(),
            std::f64::consts::PI + yaw_deg.to_radians(),
        );
        // Metres to millimetres is applied after this isometry (see `to_sensor`).
        let place = Isometry3::from_parts(nalgebra::Translation3::from(at), turn)
            * Isometry3::translation(-middle.x, -middle.y, -middle.z);
        // The clip's root travel, scaled from the performer's hip height to the body's.
        let root = root_joint(&take);
        let first = take.frames[0].joints[root].position;
        let performer_hips = (first.y
            - take.frames[0]
                .joints
                .iter()
                .map(|j| j.position.y)
                .fold(f64::INFINITY, f64::min))
        .max(0.3);
        let body_hips = human_of
            .iter()
            .position(|h| h.is_some())
            .map(|a| body.armature.bones[a].head.y - body.floor_y)
            .unwrap_or(body.height_m * 0.5)
            .max(0.3);
        let scale = body_hips / performer_hips;
        let mut travel: Vec<Vector3<f64>> = take
            .frames
            .iter()
            .map(|f| (f.joints[root].position - first) * scale)
            .collect();
        let (mut tlo, mut thi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        let t0 = take.frames[0].time_s;
        let shown = take
            .frames
            .partition_point(|f| shown_s.is_none_or(|s| f.time_s - t0 <= s))
            .max(1);
        for t in &travel[..shown] {
            tlo = tlo.inf(t);
            thi = thi.sup(t);
        }
        for t in &mut travel {
            t.x -= (tlo.x + thi.x) / 2.0;
            t.z -= (tlo.z + thi.z) / 2.0;
        }
        let retargeter = Retargeter::new(plan);
        Ok(Actor {
            body,
            take,
            retargeter,
            truth_of,
            place,
            travel,
            shown,
            user,
            vertices: Vec::new(),
            frames: Vec::new(),
            sensor_vertices: Vec::new(),
            travel_now: Vector3::zeros(),
            walk: None,
            walk_now: Vector3::zeros(),
        })
    }

    /// How much farther from the sensor than where it stands the clip's travel takes the body,
    /// at most, metres.
    fn farthest_m(&self) -> f64 {
        self.travel[..self.shown]
            .iter()
            .map(|t| (self.place.rotation * t).z)
            .fold(0.0, f64::max)
    }

    fn duration_s(&self) -> f64 {
        let f = &self.take.frames;
        f[f.len() - 1].time_s - f[0].time_s
    }

    /// Poses the body at clip time `t` (clamped to the clip), `take_s` into the take; its
    /// vertices in sensor mm.
    fn pose_at(&mut self, t: f64, take_s: f64) {
        let f = &self.take.frames;
        let t0 = f[0].time_s;
        let k = f.partition_point(|x| x.time_s - t0 < t).min(f.len() - 1);
        let pose = self.retargeter.step(&f[k]);
        self.body.skin(pose, &mut self.vertices, &mut self.frames);
        let mut travel = self.travel[k];
        self.walk_now = Vector3::zeros();
        if let Some((start, velocity)) = self.walk {
            travel.x = 0.0;
            travel.z = 0.0;
            self.walk_now = start + velocity * take_s;
        }
        self.travel_now = travel;
        self.sensor_vertices.clear();
        for p in &self.vertices {
            let q = to_sensor(&self.place, &(p + travel));
            self.sensor_vertices.push(q + self.walk_now * 1000.0);
        }
    }

    /// The kinect-v1 joints of the body as [`Actor::pose_at`] last posed it, sensor mm
    /// (`None` where the body has no bone for one).
    fn truth(&self) -> Vec<Option<Point3<f64>>> {
        let travel = self.travel_now;
        let walk = self.walk_now * 1000.0;
        self.truth_of
            .iter()
            .map(|s| match s {
                TruthSource::Head(a) => Some(
                    to_sensor(
                        &self.place,
                        &(Point3::from(self.frames[*a].translation.vector) + travel),
                    ) + walk,
                ),
                TruthSource::Skin(bones, a) => {
                    let (mut sum, mut count) = (Vector3::zeros(), 0usize);
                    for (v, &d) in self.sensor_vertices.iter().zip(&self.body.dominant) {
                        if bones.contains(&(d as usize)) {
                            sum += v.coords;
                            count += 1;
                        }
                    }
                    if count > 0 {
                        Some(Point3::from(sum / count as f64))
                    } else {
                        let tail = self.frames[*a]
                            * Point3::new(0.0, self.body.armature.bones[*a].length(), 0.0);
                        Some(to_sensor(&self.place, &(tail + travel)) + walk)
                    }
                }
                TruthSource::Missing => None,
            })
            .collect()
    }
}

/// A leading frame is a calibration pose when some joint leaps from it to the next farther than
/// this (metres) and [`CALIBRATION_LEAP`] times farther than any joint moves between two frames
/// over the second that follows: CMU's clips, as most converters write them, open on the
/// skeleton's T-pose and cut to the motion in the next frame (the arms drop 60 cm in 8 ms).
const CALIBRATION_M: f64 = 0.15;
const CALIBRATION_LEAP: f64 = 4.0;

/// Drops the frames before `start_s` (seconds from the first; at least one frame stays), or
/// where it is `None`, a leading calibration pose ([`CALIBRATION_M`]): the take then faces and
/// moves as the performer did, not as the converter's T-pose stood.
fn begin(take: &mut Take, start_s: Option<f64>) {
    let frames = &take.frames;
    let drop = match start_s {
        Some(s) => {
            let t0 = frames[0].time_s;
            frames
                .partition_point(|f| f.time_s - t0 < s)
                .min(frames.len() - 1)
        }
        None => usize::from(is_calibration(frames, root_joint(take))),
    };
    take.frames.drain(..drop);
}

/// Whether the first of `frames` is a calibration pose ([`CALIBRATION_M`]).
fn is_calibration(frames: &[SkeletonFrame], root: usize) -> bool {
    // The largest move of a joint between two frames, the root's travel taken out.
    let leap = |a: &SkeletonFrame, b: &SkeletonFrame| {
        let root = |f: &SkeletonFrame| f.joints.get(root).map(|j| j.position.coords);
        let travel = root(b)
            .zip(root(a))
            .map_or(Vector3::zeros(), |(b, a)| b - a);
        a.joints
            .iter()
            .zip(&b.joints)
            .map(|(a, b)| (b.position - a.position - travel).norm())
            .fold(0.0, f64::max)
    };
    let [first, second, ..] = frames else {
        return false;
    };
    let jump = leap(first, second);
    let within = frames[1..].partition_point(|f| f.time_s - second.time_s <= 1.0);
    let usual = frames[1..1 + within]
        .windows(2)
        .map(|w| leap(&w[0], &w[1]))
        .fold(0.0, f64::max);
    jump > CALIBRATION_M && jump > CALIBRATION_LEAP * usual
}

/// Turns a take about the vertical so the performer faces +Z at its first frame (from the line
/// between the hips): a clip recorded walking across the room then walks towards the sensor,
/// and `yaw_deg` is measured from facing it.
fn face_forward(take: &mut Take) {
    let joints = &take.profile.skeleton().joints;
    let at = |name: &str| joints.iter().position(|j| j.name == name);
    let (Some(l), Some(r)) = (at("HipLeft"), at("HipRight")) else {
        return;
    };
    let first = &take.frames[0];
    let left = first.joints[l].position - first.joints[r].position;
    // Front = left × up.
    let front = Vector3::new(-left.z, 0.0, left.x);
    if front.norm() < 1e-6 {
        return;
    }
    let heading = front.x.atan2(front.z);
    let turn = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -heading);
    for f in &mut take.frames {
        for j in f.joints.iter_mut() {
            j.position = turn * j.position;
            j.orientation = j.orientation.map(|o| turn * o);
        }
    }
}

/// The kinect-v1 joints [`vary`] turns what hangs from them about, and the share of its
/// amplitude each swings by: the arms at the shoulder and the elbow in full, the legs at the hip
/// and the knee less (a leg turned from hanging straight only lifts its foot; turned far, the
/// body would float off the floor it stands on), and the trunk at the spine a little.
const VARIED: [(&str, f64); 9] = [
    ("Spine", 0.25),
    ("ShoulderLeft", 1.0),
    ("ElbowLeft", 1.0),
    ("ShoulderRight", 1.0),
    ("ElbowRight", 1.0),
    ("HipLeft", 0.35),
    ("KneeLeft", 0.35),
    ("HipRight", 0.35),
    ("KneeRight", 0.35),
];

/// New poses from a clip, for training: at each joint of [`VARIED`], everything that hangs from
/// it turns about it, about an axis drawn at random, by `amplitude_deg` times the joint's share
/// times a sine of the take's time (a period of 1.7–5 s, its phase drawn at random), parents
/// first. The bones keep their lengths and the hips their place; `seed` fixes the draws.
pub fn vary(take: &mut Take, amplitude_deg: f64, seed: u64) {
    if amplitude_deg == 0.0 || take.profile != Profile::KinectV1 {
        return;
    }
    let joints = &Profile::KinectV1.skeleton().joints;
    let hangs_from = |d: usize, j: usize| {
        let mut k = joints[d].parent;
        while let Some(p) = k {
            if p == j {
                return true;
            }
            k = joints[p].parent;
        }
        false
    };
    // Drawn apart from the sensor's noise, which the same seed also fixes ("vary" in ASCII).
    let mut rng = fastrand::Rng::with_seed(seed ^ 0x7661_7279);
    let swings: Vec<(usize, Vector3<f64>, f64, f64, f64)> = VARIED
        .iter()
        .filter_map(|&(name, share)| {
            let j = joints.iter().position(|x| x.name == name)?;
            let axis = loop {
                let v = Vector3::new(rng.f64(), rng.f64(), rng.f64()) * 2.0
                    - Vector3::new(1.0, 1.0, 1.0);
                let n = v.norm();
                if (0.1..=1.0).contains(&n) {
                    break v / n;
                }
            };
            let hz = 0.2 + 0.4 * rng.f64();
            let phase = std::f64::consts::TAU * rng.f64();
            Some((j, axis, amplitude_deg.to_radians() * share, hz, phase))
        })
        .collect();
    let t0 = take.frames.first().map_or(0.0, |f| f.time_s);
    for f in &mut take.frames {
        let t = f.time_s - t0;
        for &(j, axis, amplitude, hz, phase) in &swings {
            let angle = amplitude * (std::f64::consts::TAU * hz * t + phase).sin();
            let turn = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(axis), angle);
            let about = f.joints[j].position;
            f.joints[j].orientation = f.joints[j].orientation.map(|o| turn * o);
            for d in 0..joints.len() {
                if hangs_from(d, j) {
                    let s = &mut f.joints[d];
                    s.position = about + turn * (s.position - about);
                    s.orientation = s.orientation.map(|o| turn * o);
                }
            }
        }
    }
}

/// New poses from a clip, for training: the trunk (the spine and all that hangs from it: the
/// head and the arms) turns forward about the hip centre, across the hips, between upright and
/// `max_deg` forward, slowly (a raised cosine with a period of 2–5 s, its phase drawn by
/// `seed`), as someone bends to pick something up or leans towards what is in front of them.
/// Forward is where the body faces, read each frame from its hips (left hip minus right,
/// crossed with up); the legs and the hips stay where the clip has them.
pub fn bend(take: &mut Take, max_deg: f64, seed: u64) {
    if max_deg == 0.0 || take.profile != Profile::KinectV1 {
        return;
    }
    let joints = &Profile::KinectV1.skeleton().joints;
    let at = |name: &str| joints.iter().position(|j| j.name == name);
    let (Some(root), Some(spine), Some(left), Some(right)) =
        (at("HipCenter"), at("Spine"), at("HipLeft"), at("HipRight"))
    else {
        return;
    };
    let trunk: Vec<usize> = (0..joints.len())
        .filter(|&d| {
            let mut k = Some(d);
            while let Some(j) = k {
                if j == spine {
                    return true;
                }
                k = joints[j].parent;
            }
            false
        })
        .collect();
    // Drawn apart from the noise and from `vary`'s swings ("bend" in ASCII).
    let mut rng = fastrand::Rng::with_seed(seed ^ 0x6265_6e64);
    let hz = 0.2 + 0.3 * rng.f64();
    let phase = std::f64::consts::TAU * rng.f64();
    let up = Vector3::y();
    let t0 = take.frames.first().map_or(0.0, |f| f.time_s);
    for f in &mut take.frames {
        let across = f.joints[left].position - f.joints[right].position;
        let facing = across.cross(&up);
        let axis = up.cross(&facing);
        let Some(axis) = nalgebra::Unit::try_new(axis, 1e-6) else {
            continue;
        };
        let t = f.time_s - t0;
        let share = 0.5 - 0.5 * (std::f64::consts::TAU * hz * t + phase).cos();
        let turn = UnitQuaternion::from_axis_angle(&axis, max_deg.to_radians() * share);
        let about = f.joints[root].position;
        for &d in &trunk {
            let s = &mut f.joints[d];
            s.position = about + turn * (s.position - about);
            s.orientation = s.orientation.map(|o| turn * o);
        }
    }
}

/// How rigmap maps the kinect-v1 skeleton onto a body and retargets it (match mode).
fn plan_of(body: &Body) -> Plan {
    let m = mapping::map(
        &body.armature,
        Profile::KinectV1.skeleton(),
        &MappingSettings::default(),
        &Choices::default(),
    );
    let settings = RetargetSettings {
        mode: Mode::Match,
        ..RetargetSettings::default()
    };
    Plan::new(&body.armature, &m, &settings, &[])
}

/// The kinect-v1 bones whose lengths and girths [`shape`] draws, as pairs of sides drawn once
/// (`.L` and `.R` alike): per bone, the share of `pct` its length may change by and the share
/// its girth may. The hands and feet keep their lengths (the joints at their ends are what a
/// tracker finds, and their bones are short); the neck carries the head, whose size varies
/// less than a waist.
const SHAPED: [(&str, f64, f64); 10] = [
    ("spine", 1.0, 2.0),
    ("spine.001", 1.0, 2.0),
    ("neck", 1.0, 1.0),
    ("shoulder", 1.0, 2.0),
    ("upper_arm", 1.0, 2.0),
    ("forearm", 1.0, 2.0),
    ("hand", 0.0, 2.0),
    ("pelvis", 1.0, 2.0),
    ("thigh", 1.0, 2.0),
    ("shin", 1.0, 2.0),
];

/// A new body's shape, for training: per armature bone, a factor for its length and one for
/// its girth ([`Body::reshape`]), drawn (by `seed`) for each kinect-v1 bone of [`SHAPED`] the
/// bone drives (`human_of`), the same on both sides, within `pct` percent times the bone's
/// shares. A bone that drives none (a finger, a head beyond the neck) takes those of the
/// nearest one above it that does; one with none above it stays as it is.
pub fn shape(
    armature: &crate::armature::Armature,
    human_of: impl Fn(usize) -> Option<usize>,
    pct: f64,
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    // Drawn apart from the noise and the swings the seed also fixes ("shap" in ASCII).
    let mut rng = fastrand::Rng::with_seed(seed ^ 0x7368_6170);
    let mut draw = |share: f64| 1.0 + share * pct / 100.0 * (2.0 * rng.f64() - 1.0);
    let drawn: Vec<(&str, f64, f64)> = SHAPED
        .iter()
        .map(|&(name, l, g)| (name, draw(l), draw(g)))
        .collect();
    let bones = &Profile::KinectV1.skeleton().bones;
    let of_human = |h: usize| {
        let name = bones[h].name;
        let group = name
            .strip_suffix(".L")
            .or_else(|| name.strip_suffix(".R"))
            .unwrap_or(name);
        drawn
            .iter()
            .find(|d| d.0 == group)
            .map_or((1.0, 1.0), |d| (d.1, d.2))
    };
    let n = armature.bones.len();
    let (mut length, mut girth) = (vec![1.0; n], vec![1.0; n]);
    for (i, b) in armature.bones.iter().enumerate() {
        let (l, g) = match (human_of(i), b.parent) {
            (Some(h), _) => of_human(h),
            (None, Some(p)) => (length[p], girth[p]),
            (None, None) => (1.0, 1.0),
        };
        length[i] = l;
        girth[i] = g;
    }
    (length, girth)
}

/// Armature metres → sensor millimetres: placed, then the sensor's axes (its +X the sensor's
/// left, which the half turn in `place` has made the body's right).
fn to_sensor(place: &Isometry3<f64>, p: &Point3<f64>) -> Point3<f64> {
    let q = place * p;
    Point3::new(q.x * 1000.0, q.y * 1000.0, q.z * 1000.0)
}

/// Progress of a synthetic take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthReport {
    pub frames: u64,
    pub bytes: u64,
    pub seconds: f64,
    pub render_s: f64,
}

/// Renders the take into `out`.
pub fn synth(settings: &SynthSettings, out: &Path) -> Result<SynthReport, SynthError> {
    let d = settings.distance_m;
    let floor = -settings.sensor_height_m;
    // Sensor space (metres, before the ×1000): the body faces the sensor along its +Z.
    // The clip time the take ends at, where it is cut short.
    let shown_s = settings
        .max_frames
        .map(|m| m.saturating_sub(1) as f64 / settings.rate_hz);
    let mut actors = vec![Actor::new(
        &settings.person,
        1,
        Vector3::new(0.0, floor, d),
        settings.yaw_deg,
        settings.start_s,
        shown_s,
        Some((
            settings.shape_pct,
            settings.shape_seed.unwrap_or(settings.seed),
        )),
    )?];
    vary(&mut actors[0].take, settings.vary_deg, settings.seed);
    bend(&mut actors[0].take, settings.bend_deg, settings.seed);
    let crossing = settings.second.is_some() && settings.second_crosses;
    // How far the first person's clip takes them back from their place.
    let farthest = actors[0].farthest_m();
    if let Some(second) = &settings.second {
        if crossing {
            // Turned a quarter to its left (towards the sensor's right), walking that way from
            // the sensor's left to its right over the take.
            let behind = Vector3::new(0.0, floor, d + farthest + CROSS_BEHIND_M);
            let mut a = Actor::new(
                second,
                2,
                behind,
                settings.yaw_deg + 90.0,
                settings.start_s,
                shown_s,
                None,
            )?;
            let take_s = take_frames(settings, actors[0].duration_s()) as f64 / settings.rate_hz;
            let half = CROSS_HALF_WIDTH_M;
            a.walk = Some((
                Vector3::new(half, 0.0, 0.0),
                Vector3::new(-2.0 * half / take_s.max(1e-3), 0.0, 0.0),
            ));
            actors.push(a);
        } else {
            actors.push(Actor::new(
                second,
                2,
                Vector3::new(-0.9, floor, d + 0.6),
                settings.yaw_deg,
                settings.start_s,
                shown_s,
                None,
            )?);
        }
    }
    // The back wall stands 1.5 m behind whoever stands farthest: the first person where their
    // clip takes them farthest (a walk or a hop that starts far back, which a short take
    // never leaves), the second where they stand or cross.
    let behind = match (&settings.second, crossing) {
        (None, _) => farthest,
        (Some(_), false) => farthest.max(0.6),
        (Some(_), true) => farthest + CROSS_BEHIND_M,
    };
    let room = Room {
        floor_y: floor * 1000.0,
        back_z: (d + 1.5 + behind) * 1000.0,
        side_x: 2500.0,
        blocks: if crossing {
            Vec::new()
        } else {
            vec![Block {
                // A table 0.75 m high beside the performer, on the sensor's left.
                min: Point3::new(900.0, floor * 1000.0, (d + 0.2) * 1000.0),
                max: Point3::new(1700.0, (floor + 0.75) * 1000.0, (d + 1.0) * 1000.0),
            }]
        },
    };
    let mut kinect = Kinect::new(settings.width, settings.height, &room, settings.seed);
    let info = DepthInfo {
        sensor: format!(
            "synthetic Kinect v1: {} doing {}{}, {:.2} m, yaw {:.0}°",
            file_name(&settings.person.body),
            file_name(&settings.person.motion),
            settings
                .second
                .as_ref()
                .map(|s| format!(" and {} doing {}", file_name(&s.body), file_name(&s.motion)))
                .unwrap_or_default(),
            d,
            settings.yaw_deg
        ),
        width: settings.width,
        height: settings.height,
        intrinsics: kinect.camera.intrinsics,
        mirrored: false,
        rate_hz: settings.rate_hz,
    };
    let mut writer = Writer::create(out, &info, true)?;
    let frames = take_frames(settings, actors[0].duration_s());
    let mut frame = DepthFrame::new(settings.width, settings.height);
    let mut labels = vec![0u8; frame.depth_mm.len()];
    let v1 = Profile::KinectV1.skeleton();
    let to_nite = Converter::new(Profile::KinectV1, Profile::Nite).expect("kinect-v1 → nite");
    let start = std::time::Instant::now();
    let mut render_s = 0.0;
    for k in 0..frames {
        let t = k as f64 / settings.rate_hz;
        let began = std::time::Instant::now();
        kinect.clear();
        for a in &mut actors {
            a.pose_at(t % (a.duration_s() + 1e-9), t);
            kinect
                .camera
                .draw(&a.sensor_vertices, &a.body.triangles, a.user);
            kinect
                .projector
                .draw(&a.sensor_vertices, &a.body.triangles, a.user);
        }
        kinect.measure(&mut frame.depth_mm, &mut labels);
        render_s += began.elapsed().as_secs_f64();
        let mut truth = Truth::default();
        for a in &actors {
            let joints = a.truth();
            let mut v1_frame = SkeletonFrame::empty(Profile::KinectV1, t, u32::from(a.user));
            let mut by_profile = BTreeMap::new();
            let mut named = BTreeMap::new();
            for (j, p) in joints.iter().enumerate() {
                if let Some(p) = p {
                    named.insert(v1.joints[j].name.to_string(), [p.x, p.y, p.z]);
                    v1_frame.joints[j] = JointSample::tracked(*p);
                }
            }
            by_profile.insert(Profile::KinectV1.name().to_string(), named);
            let nite = to_nite.convert(&v1_frame);
            let nite_joints = &Profile::Nite.skeleton().joints;
            by_profile.insert(
                Profile::Nite.name().to_string(),
                nite.joints
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.confidence > 0.0)
                    .map(|(j, s)| {
                        let p = s.position;
                        (nite_joints[j].name.to_string(), [p.x, p.y, p.z])
                    })
                    .collect(),
            );
            truth.users.push(TruthUser {
                id: a.user,
                joints: by_profile,
            });
        }
        frame.time_s = t;
        frame.seq = k as u64;
        writer.write(&frame, Some(&labels), Some(&truth))?;
    }
    let written = writer.frames();
    let bytes = writer.finish()?;
    Ok(SynthReport {
        frames: written,
        bytes,
        seconds: start.elapsed().as_secs_f64(),
        render_s,
    })
}

/// How far behind the first person a crossing second person walks, metres.
const CROSS_BEHIND_M: f64 = 0.8;
/// A crossing person walks from this far on one side of the first person to as far on the
/// other, metres.
const CROSS_HALF_WIDTH_M: f64 = 1.6;

/// The frames of a take: the first person's clip at the rate, or fewer if asked.
fn take_frames(settings: &SynthSettings, duration_s: f64) -> usize {
    let frames = (duration_s * settings.rate_hz).floor() as usize + 1;
    settings.max_frames.map_or(frames, |m| frames.min(m))
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bent_clip_leans_its_trunk_forward_and_keeps_its_legs() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/bvh/animdrawings_fair1_wave_hello.bvh");
        let clip = read_take(&path).unwrap();
        let joints = &Profile::KinectV1.skeleton().joints;
        let at = |name: &str| joints.iter().position(|j| j.name == name).unwrap();
        let bent = |max_deg: f64, seed: u64| {
            let mut take = clip.clone();
            bend(&mut take, max_deg, seed);
            take
        };
        assert_eq!(bent(0.0, 1).frames, clip.frames);
        let a = bent(70.0, 1);
        assert_eq!(
            a.frames,
            bent(70.0, 1).frames,
            "the same seed, the same bends"
        );
        assert_ne!(a.frames, bent(70.0, 2).frames, "another seed, other bends");
        let (root, head) = (at("HipCenter"), at("Head"));
        let mut deepest: f64 = 0.0;
        for (f, b) in clip.frames.iter().zip(&a.frames) {
            // The legs stay; the trunk keeps its lengths.
            for leg in ["HipLeft", "KneeLeft", "AnkleRight", "FootRight"] {
                assert_eq!(f.joints[at(leg)].position, b.joints[at(leg)].position);
            }
            let length =
                |g: &SkeletonFrame| (g.joints[head].position - g.joints[root].position).norm();
            assert!((length(f) - length(b)).abs() < 1e-9);
            // Forward, where the toes point: the head moves that way and down.
            let toe = |foot: &str, ankle: &str| {
                f.joints[at(foot)].position - f.joints[at(ankle)].position
            };
            let toes = toe("FootLeft", "AnkleLeft") + toe("FootRight", "AnkleRight");
            let moved = b.joints[head].position - f.joints[head].position;
            let lean = |g: &SkeletonFrame| {
                let v = (g.joints[head].position - g.joints[root].position).normalize();
                v.y.clamp(-1.0, 1.0).acos().to_degrees()
            };
            let deeper = lean(b) - lean(f);
            if deeper > 5.0 {
                assert!(moved.dot(&toes) > 0.0, "the head moves forward: {moved:?}");
                assert!(moved.y < 0.0, "and down");
            }
            assert!(deeper < 70.0 + 1.0);
            deepest = deepest.max(deeper);
        }
        assert!(
            deepest > 40.0,
            "the take bends deep at times: {deepest:.0}°"
        );
    }

    #[test]
    fn a_varied_clip_has_new_poses_the_same_bones_and_the_same_draws_for_a_seed() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/bvh/animdrawings_fair1_wave_hello.bvh");
        let clip = read_take(&path).unwrap();
        let joints = &Profile::KinectV1.skeleton().joints;
        let at = |name: &str| joints.iter().position(|j| j.name == name).unwrap();
        let varied = |amplitude: f64, seed: u64| {
            let mut take = clip.clone();
            vary(&mut take, amplitude, seed);
            take
        };
        assert_eq!(varied(0.0, 1).frames, clip.frames);
        let (a, b) = (varied(30.0, 1), varied(30.0, 1));
        assert_eq!(a.frames, b.frames, "the same seed, the same poses");
        let other = varied(30.0, 2);
        let (mut moved, mut differ): (f64, usize) = (0.0, 0);
        for ((f, v), o) in clip.frames.iter().zip(&a.frames).zip(&other.frames) {
            // The hips stay; every bone keeps its length.
            let hip = at("HipCenter");
            assert!((f.joints[hip].position - v.joints[hip].position).norm() < 1e-9);
            for (d, joint) in joints.iter().enumerate() {
                if let Some(p) = joint.parent {
                    let length =
                        |g: &SkeletonFrame| (g.joints[d].position - g.joints[p].position).norm();
                    assert!((length(f) - length(v)).abs() < 1e-9, "{}", joint.name);
                }
            }
            let hand = at("HandLeft");
            moved = moved.max((f.joints[hand].position - v.joints[hand].position).norm());
            differ +=
                usize::from((o.joints[hand].position - v.joints[hand].position).norm() > 1e-3);
        }
        assert!(
            differ * 10 > clip.frames.len() * 9,
            "another seed, other poses"
        );
        // A shoulder and an elbow swung up to 30° move the hand by tens of centimetres.
        assert!(moved > 0.15, "the hand moved {moved} m at most");
    }

    #[test]
    fn a_shaped_body_has_its_limbs_lengths_and_girths_drawn_the_same_on_both_sides() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/gltf/godot_mannequiny.glb");
        let body = Body::load(&path).unwrap();
        let plan = plan_of(&body);
        let human = |i: usize| plan.human_of(i);
        let bones = &Profile::KinectV1.skeleton().bones;
        let arm = |name: &str| {
            let h = bones.iter().position(|b| b.name == name).unwrap();
            (0..body.armature.bones.len())
                .find(|&i| human(i) == Some(h))
                .unwrap()
        };
        let (length, girth) = shape(&body.armature, human, 20.0, 3);
        assert_eq!(
            (length.clone(), girth.clone()),
            shape(&body.armature, human, 20.0, 3)
        );
        assert_ne!(
            length,
            shape(&body.armature, human, 20.0, 4).0,
            "another seed, another body"
        );
        for (l, r) in [("thigh.L", "thigh.R"), ("forearm.L", "forearm.R")] {
            assert_eq!(length[arm(l)], length[arm(r)], "{l}");
            assert_eq!(girth[arm(l)], girth[arm(r)], "{l}");
        }
        assert!(length.iter().all(|l| (0.8..=1.2).contains(l)), "{length:?}");
        assert!(girth.iter().all(|g| (0.6..=1.4).contains(g)), "{girth:?}");
        assert_eq!(length[arm("hand.L")], 1.0, "the hands keep their length");
        // Reshaped: each bone as much longer as drawn, and its skin as much thicker.
        let mut shaped = Body::load(&path).unwrap();
        shaped.reshape(&length, &girth);
        let (old, new) = (&body.armature.bones, &shaped.armature.bones);
        for name in ["thigh.L", "shin.R", "upper_arm.L", "forearm.R", "spine"] {
            let i = arm(name);
            let want = old[i].length() * length[i];
            assert!((new[i].length() - want).abs() < 1e-9, "{name}");
        }
        // The legs hang from the hips: the soles move by what the thigh and the shin gained.
        let leg = |b: &Body| {
            let (t, s) = (arm("thigh.L"), arm("shin.L"));
            (b.armature.bones[t].tail - b.armature.bones[t].head).y
                + (b.armature.bones[s].tail - b.armature.bones[s].head).y
        };
        let (lower, longer) = (body.floor_y - shaped.floor_y, leg(&body) - leg(&shaped));
        assert!(
            (lower - longer).abs() < 0.01,
            "soles {lower} m lower, legs {longer} m longer"
        );
        assert!(longer.abs() > 0.01, "the draw changed the legs: {longer}");
        // A thigh's skin, as far from its axis as drawn.
        let (mut rest, mut moved) = (Vec::new(), Vec::new());
        body.skin_rest(&mut rest);
        shaped.skin_rest(&mut moved);
        let t = arm("thigh.L");
        let off_axis = |b: &Body, p: &Point3<f64>| {
            let (h, tail) = (b.armature.bones[t].head, b.armature.bones[t].tail);
            let axis = (tail - h).normalize();
            let v = p - h;
            (v - axis * v.dot(&axis)).norm()
        };
        let (mut before, mut after) = (0.0, 0.0);
        for (k, (a, b)) in rest.iter().zip(&moved).enumerate() {
            if body.dominant[k] as usize == t {
                before += off_axis(&body, a);
                after += off_axis(&shaped, b);
            }
        }
        let ratio = after / before;
        assert!(
            (ratio - girth[t]).abs() < 0.1 * girth[t],
            "{ratio} against {}",
            girth[t]
        );
        // Posed, the shaped body moves as the body does: its bones where its pose puts them.
        let mut frames = Vec::new();
        let pose = Retargeter::new(plan_of(&shaped))
            .step(
                &read_take(
                    &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                        .join("tests/data/bvh/animdrawings_fair1_wave_hello.bvh"),
                )
                .unwrap()
                .frames[10],
            )
            .clone();
        shaped.skin(&pose, &mut moved, &mut frames);
        assert!(moved.iter().all(|p| p.coords.iter().all(|c| c.is_finite())));
    }

    #[test]
    fn a_leading_calibration_pose_is_dropped_and_a_clip_that_moves_from_its_first_frame_is_not() {
        let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bvh");
        // CMU's 5/11 opens on its skeleton's T-pose, then cuts to the dance.
        let dance = read_take(&data.join("cmu_05_11_dance_sidesteps_pirouette.bvh")).unwrap();
        let mut begun = dance.clone();
        begin(&mut begun, None);
        assert_eq!(
            begun.frames[..],
            dance.frames[1..],
            "the T-pose frame is dropped"
        );
        let mut kept = dance.clone();
        begin(&mut kept, Some(0.0));
        assert_eq!(kept.frames, dance.frames, "--start 0 keeps it");
        // A walk moves from its first frame on: nothing is dropped.
        let walk = read_take(&data.join("cmu_131_01_start_walk_stop.bvh")).unwrap();
        let mut begun = walk.clone();
        begin(&mut begun, None);
        assert_eq!(begun.frames, walk.frames);
        let step = walk.frames[1].time_s - walk.frames[0].time_s;
        let mut later = walk.clone();
        begin(&mut later, Some(1.0));
        let t = later.frames[0].time_s - walk.frames[0].time_s;
        assert!((1.0..1.0 + step).contains(&t), "began {t} s in");
        let mut past = walk.clone();
        begin(&mut past, Some(1e6));
        assert_eq!(past.frames.len(), 1, "past the end, the last frame");
    }
}
