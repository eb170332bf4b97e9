//! The performer's side of retargeting: from a frame's joints to a world frame for every
//! human bone, held where the data gives out.
//!
//! Per frame, per joint: a joint below `confidence_min`, or not finite, keeps its last good
//! position for `hold_ms`, and is dropped after that; positions may pass through a One Euro
//! filter. Per bone: its direction is its two joints; its twist comes from the source's
//! orientation where there is one, else from the profile's [`Twist`] reference (the hip or
//! shoulder line, the bend plane with the next bone, another bone's direction), else, where
//! the reference is lost (a straight limb, a missing joint), from the last frame. A bone with
//! a dropped joint, zero length or a non-finite position keeps its last frame, never NaN.
//!
//! A bone frame maps bone axes to performer space with +Y along the bone, as armature bone
//! frames do; its *world delta* `G = R · R0⁻¹` is how far it turned from its rest frame `R0`
//! (the profile's T-pose, or the pose taken by [`HumanTracker::calibrate`]).
//! Everything lives in fixed arrays: updating never allocates.

use nalgebra::{Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};

use super::filter::{OneEuro, OneEuroParams};
use crate::rotation::align_y;
use crate::skeleton::frame::{MAX_JOINTS, SkeletonFrame};
use crate::skeleton::{HumanSkeleton, Twist};

/// More than any profile has (kinect-v2: 24).
pub const MAX_BONES: usize = 32;

/// What the tracker does with joints and twists.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerSettings {
    pub confidence_min: f32,
    pub hold_s: f64,
    /// A bend below this angle counts as straight: no bend plane, twist held.
    pub straight_deg: f64,
    pub filter: Option<OneEuroParams>,
}

impl Default for TrackerSettings {
    fn default() -> TrackerSettings {
        TrackerSettings {
            confidence_min: 0.3,
            hold_s: 0.5,
            straight_deg: 10.0,
            filter: Some(OneEuroParams::default()),
        }
    }
}

/// The frame with +Y along `y` whose +Z is `z_ref` made square to it; `None` where `z_ref`
/// is (nearly) along `y`.
pub fn frame_from(y: &Vector3<f64>, z_ref: &Vector3<f64>) -> Option<UnitQuaternion<f64>> {
    let y = y.try_normalize(1e-12)?;
    let z = (z_ref - y * z_ref.dot(&y)).try_normalize(1e-6)?;
    let x = y.cross(&z);
    let m = Matrix3::from_columns(&[x, y, z]);
    Some(UnitQuaternion::from_rotation_matrix(
        &Rotation3::from_matrix_unchecked(m),
    ))
}

#[derive(Debug, Clone, Copy)]
struct JointState {
    position: Point3<f64>,
    ok: bool,
    last_good_s: f64,
    seen: bool,
}

/// Bone frames of one performer, kept from frame to frame.
pub struct HumanTracker {
    skeleton: &'static HumanSkeleton,
    settings: TrackerSettings,
    joints: [JointState; MAX_JOINTS],
    filters: [OneEuro<3>; MAX_JOINTS],
    rest: [UnitQuaternion<f64>; MAX_BONES],
    frame: [UnitQuaternion<f64>; MAX_BONES],
    dir: [Vector3<f64>; MAX_BONES],
    /// The bone has a frame from data (this frame or held).
    seen: [bool; MAX_BONES],
    /// The bone's joints are usable this frame.
    live: [bool; MAX_BONES],
    last_time_s: Option<f64>,
}

impl HumanTracker {
    pub fn new(skeleton: &'static HumanSkeleton, settings: TrackerSettings) -> HumanTracker {
        let filter = OneEuro::new(settings.filter.unwrap_or_default());
        let mut t = HumanTracker {
            skeleton,
            settings,
            joints: [JointState {
                position: Point3::origin(),
                ok: false,
                last_good_s: f64::NEG_INFINITY,
                seen: false,
            }; MAX_JOINTS],
            filters: [filter; MAX_JOINTS],
            rest: [UnitQuaternion::identity(); MAX_BONES],
            frame: [UnitQuaternion::identity(); MAX_BONES],
            dir: [Vector3::y(); MAX_BONES],
            seen: [false; MAX_BONES],
            live: [false; MAX_BONES],
            last_time_s: None,
        };
        let rest = SkeletonFrame::rest(skeleton.profile);
        let positions: Vec<Point3<f64>> = rest.joints.iter().map(|j| j.position).collect();
        t.rest_from(&positions);
        t
    }

    /// Rest frames from joint positions (the T-pose, or a calibration pose).
    fn rest_from(&mut self, p: &[Point3<f64>]) {
        let s = self.skeleton;
        let sin_straight = self.settings.straight_deg.to_radians().sin();
        for (i, b) in s.bones.iter().enumerate() {
            let d = p[b.tail] - p[b.head];
            let reference = match b.twist {
                Twist::Across { left, right } => Some(p[left] - p[right]),
                Twist::Bend { child, rest_normal } => {
                    // The T-pose's bend normal, carried along the swing from the T-pose
                    // direction to this one; where the limb is bent, the bend itself (on
                    // that normal's side), as `update` reads it: otherwise a calibration
                    // pose with the elbow bent would differ from its own first frame by a
                    // twist.
                    let t_dir = s.joints[b.tail].rest - s.joints[b.head].rest;
                    let carried = UnitQuaternion::rotation_between(&t_dir, &d)
                        .map_or(rest_normal, |r| r * rest_normal);
                    let c = &s.bones[child];
                    let n = d
                        .try_normalize(1e-12)
                        .zip((p[c.tail] - p[c.head]).try_normalize(1e-12))
                        .map(|(d, c)| d.cross(&c));
                    match n {
                        Some(n) if n.norm() > sin_straight => {
                            Some(if n.dot(&carried) < 0.0 { -n } else { n })
                        }
                        _ => Some(carried),
                    }
                }
                Twist::Along { bone } => Some(p[s.bones[bone].tail] - p[s.bones[bone].head]),
                Twist::Parent => None,
            };
            self.rest[i] = reference
                .and_then(|v| frame_from(&d, &v))
                .or_else(|| {
                    // Parent twist: the parent's rest frame turned onto this bone.
                    let parent = b
                        .parent
                        .map_or_else(UnitQuaternion::identity, |q| self.rest[q]);
                    Some(align_y(&parent, &d))
                })
                .expect("rest frame");
            self.frame[i] = self.rest[i];
            self.dir[i] = d.normalize();
        }
    }

    /// Takes `frame` as the rest pose: from now on deltas are measured from it.
    pub fn calibrate(&mut self, frame: &SkeletonFrame) -> bool {
        let ok = frame
            .joints
            .iter()
            .all(|j| j.position.coords.iter().all(|v| v.is_finite()))
            && frame.joints.len() == self.skeleton.joints.len();
        if ok {
            let p: heapless::Vec<Point3<f64>, MAX_JOINTS> =
                frame.joints.iter().map(|j| j.position).collect();
            self.rest_from(&p);
        }
        ok
    }

    pub fn rest(&self, bone: usize) -> UnitQuaternion<f64> {
        self.rest[bone]
    }

    /// The bone's current world frame.
    pub fn frame(&self, bone: usize) -> UnitQuaternion<f64> {
        self.frame[bone]
    }

    /// The bone's current direction (unit).
    pub fn direction(&self, bone: usize) -> Vector3<f64> {
        self.dir[bone]
    }

    /// `R · R0⁻¹`: how far the bone turned from rest, in performer space.
    pub fn world_delta(&self, bone: usize) -> UnitQuaternion<f64> {
        self.frame[bone] * self.rest[bone].inverse()
    }

    /// The bone's joints are usable this frame (tracked, or held within `hold_ms`).
    pub fn live(&self, bone: usize) -> bool {
        self.live[bone]
    }

    /// The joint's position as the tracker uses it (filtered, or held).
    pub fn joint(&self, joint: usize) -> Option<Point3<f64>> {
        let j = self.joints.get(joint)?;
        j.ok.then_some(j.position)
    }

    /// Reads a frame. Frames of another profile are ignored.
    pub fn update(&mut self, frame: &SkeletonFrame) {
        if frame.profile != self.skeleton.profile {
            return;
        }
        let t = frame.time_s;
        let dt = match self.last_time_s {
            Some(last) if t.is_finite() && t > last => t - last,
            _ => 0.0,
        };
        if t.is_finite() {
            self.last_time_s = Some(t);
        }
        for (k, sample) in frame.joints.iter().enumerate().take(MAX_JOINTS) {
            let j = &mut self.joints[k];
            // Finite, and within a kilometre: anything else is a broken sample.
            let finite = sample
                .position
                .coords
                .iter()
                .all(|v| v.is_finite() && v.abs() < 1e3);
            if finite && sample.confidence >= self.settings.confidence_min {
                j.position = match self.settings.filter {
                    Some(_) => self.filters[k].filter_point(sample.position, dt),
                    None => sample.position,
                };
                j.ok = true;
                j.seen = true;
                j.last_good_s = t;
            } else {
                // Held while recent; dropped after `hold_s`. A held joint restarts its filter
                // when it comes back.
                j.ok = j.seen && t - j.last_good_s <= self.settings.hold_s;
                self.filters[k].reset();
            }
        }
        let s = self.skeleton;
        let sin_straight = self.settings.straight_deg.to_radians().sin();
        for i in 0..s.bones.len() {
            let b = &s.bones[i];
            let (h, tl) = (self.joints[b.head], self.joints[b.tail]);
            let d = tl.position - h.position;
            let live = h.ok && tl.ok && d.norm() > 1e-6 && d.iter().all(|v| v.is_finite());
            self.live[i] = live;
            if live {
                self.dir[i] = d.normalize();
            }
        }
        for i in 0..s.bones.len() {
            if !self.live[i] {
                // Keep the last frame (or rest): never invent a rotation.
                continue;
            }
            let b = &s.bones[i];
            let d = self.dir[i];
            let from_source = frame
                .joints
                .get(b.head)
                .filter(|j| j.confidence >= self.settings.confidence_min)
                .and_then(|j| j.orientation)
                .and_then(|q| {
                    // Only finite, roughly unit quaternions are orientations.
                    let c = q.into_inner();
                    let n = c.norm();
                    (c.coords.iter().all(|v| v.is_finite()) && (0.5..2.0).contains(&n))
                        .then(|| UnitQuaternion::from_quaternion(c))
                });
            let parent_delta = b
                .parent
                .map_or_else(UnitQuaternion::identity, |p| self.world_delta(p));
            let next = if let Some(q) = from_source {
                Some(align_y(&(q * self.rest[i]), &d))
            } else {
                match b.twist {
                    Twist::Across { left, right } => match (self.joint(left), self.joint(right)) {
                        (Some(l), Some(r)) => frame_from(&d, &(l - r)),
                        _ => None,
                    },
                    Twist::Bend { child, .. } if self.live[child] => {
                        let n = d.cross(&self.dir[child]);
                        if n.norm() > sin_straight {
                            // Keep the bend on the side it was: a hinge does not flip. The
                            // frame's Z is its bend normal.
                            let expected = self.frame[i] * Vector3::z();
                            let n = if n.dot(&expected) < 0.0 { -n } else { n };
                            frame_from(&d, &n)
                        } else {
                            None
                        }
                    }
                    Twist::Bend { .. } => None,
                    Twist::Along { bone } if self.live[bone] => frame_from(&d, &self.dir[bone]),
                    Twist::Along { .. } => None,
                    Twist::Parent => Some(align_y(&(parent_delta * self.rest[i]), &d)),
                }
            };
            self.frame[i] = match next {
                Some(f) => f,
                // Reference lost: hold the twist of the last frame (or of the parent at first).
                None if self.seen[i] => align_y(&self.frame[i], &d),
                None => align_y(&(parent_delta * self.rest[i]), &d),
            };
            self.seen[i] = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::Profile;
    use crate::skeleton::frame::JointSample;

    fn no_filter() -> TrackerSettings {
        TrackerSettings {
            filter: None,
            ..TrackerSettings::default()
        }
    }

    #[test]
    fn a_calibration_pose_is_its_own_rest_whatever_the_elbows_do() {
        // Arms hanging down, elbows bent: the first frame after calibrating on it has
        // turned no bone (the upper arms' twist is read from the bend in both).
        for p in Profile::ALL {
            let s = p.skeleton();
            let mut f = SkeletonFrame::rest(p);
            let idx = |n: &str| s.joints.iter().position(|j| j.name == n);
            let arms: [&[&str]; 4] = [
                &["ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft"],
                &["ShoulderRight", "ElbowRight", "WristRight", "HandRight"],
                &["left_shoulder", "left_elbow", "left_hand"],
                &["right_shoulder", "right_elbow", "right_hand"],
            ];
            for (a, arm) in arms.iter().enumerate() {
                let Some(k) = idx(arm[0]) else { continue };
                // Left arms out to +x, right ones to −x; a little out and forward, the
                // forearm bent forward and in.
                let side = if a % 2 == 0 { 1.0 } else { -1.0 };
                let shoulder = f.joints[k].position;
                let elbow = shoulder + Vector3::new(0.35 * side, -0.9, 0.25).normalize() * 0.28;
                let bent = Vector3::new(-0.1 * side, -0.5, 0.8).normalize();
                f.joints[idx(arm[1]).unwrap()].position = elbow;
                for (n, reach) in arm[2..].iter().zip([0.25, 0.33]) {
                    f.joints[idx(n).unwrap()].position = elbow + bent * reach;
                }
            }
            let mut t = HumanTracker::new(s, no_filter());
            assert!(t.calibrate(&f));
            t.update(&f);
            for (i, b) in s.bones.iter().enumerate() {
                let turned = t.world_delta(i).angle().to_degrees();
                assert!(turned < 1e-6, "{p}: {} turned {turned}°", b.name);
            }
        }
    }

    #[test]
    fn rest_frames_point_along_the_bones() {
        for p in Profile::ALL {
            let t = HumanTracker::new(p.skeleton(), no_filter());
            for (i, b) in p.skeleton().bones.iter().enumerate() {
                let d = (p.skeleton().tail(i) - p.skeleton().head(i)).normalize();
                assert!(
                    (t.rest(i) * Vector3::y() - d).norm() < 1e-12,
                    "{p} {}",
                    b.name
                );
            }
        }
    }

    #[test]
    fn the_rest_pose_gives_no_rotation() {
        let p = Profile::KinectV1;
        let mut t = HumanTracker::new(p.skeleton(), no_filter());
        t.update(&SkeletonFrame::rest(p));
        for i in 0..p.skeleton().bones.len() {
            assert!(
                t.world_delta(i).angle() < 1e-9,
                "{}",
                p.skeleton().bones[i].name
            );
        }
    }

    #[test]
    fn a_bent_elbow_turns_the_upper_arm_about_its_axis() {
        let p = Profile::KinectV1;
        let s = p.skeleton();
        let mut t = HumanTracker::new(s, no_filter());
        let mut f = SkeletonFrame::rest(p);
        let j = |n: &str| s.joints.iter().position(|x| x.name == n).unwrap();
        // Forearm bent 90° upwards instead of forwards: the upper arm has twisted by 90°.
        let elbow = f.joints[j("ElbowLeft")].position;
        f.joints[j("WristLeft")].position = elbow + Vector3::new(0.0, 0.25, 0.0);
        f.joints[j("HandLeft")].position = elbow + Vector3::new(0.0, 0.33, 0.0);
        t.update(&f);
        let ua = s.bone_index("upper_arm.L").unwrap();
        let g = t.world_delta(ua);
        assert!(
            (g.angle().to_degrees() - 90.0).abs() < 1e-6,
            "{}",
            g.angle().to_degrees()
        );
        let axis = g.axis().unwrap();
        assert!(
            axis.x.abs() > 0.999,
            "twist about the arm's own axis, not {axis:?}"
        );
        // Straighten the arm again: the twist is held, not lost.
        let f2 = SkeletonFrame::rest(p);
        t.update(&f2);
        assert!((t.world_delta(ua).angle().to_degrees() - 90.0).abs() < 1e-6);
    }

    #[test]
    fn source_orientations_give_the_twist() {
        let p = Profile::KinectV1;
        let s = p.skeleton();
        let mut t = HumanTracker::new(s, no_filter());
        let mut f = SkeletonFrame::rest(p);
        let elbow = s.joints.iter().position(|x| x.name == "ElbowLeft").unwrap();
        // The forearm turned 40° about its own axis (+X for the left arm at rest): joint
        // positions cannot show it, the orientation does.
        let twist = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 40f64.to_radians());
        f.joints[elbow].orientation = Some(twist);
        t.update(&f);
        let fa = s.bone_index("forearm.L").unwrap();
        assert!(t.world_delta(fa).angle_to(&twist) < 1e-9);
        // Without it, the forearm keeps its parent's (untwisted) frame.
        f.joints[elbow].orientation = None;
        let mut u = HumanTracker::new(s, no_filter());
        u.update(&f);
        assert!(u.world_delta(fa).angle() < 1e-9);
    }

    #[test]
    fn lost_joints_are_held_then_dropped_and_never_nan() {
        let p = Profile::KinectV1;
        let s = p.skeleton();
        let mut t = HumanTracker::new(s, no_filter());
        let wrist = s.joints.iter().position(|x| x.name == "WristLeft").unwrap();
        let fa = s.bone_index("forearm.L").unwrap();
        let mut f = SkeletonFrame::rest(p);
        t.update(&f);
        f.time_s = 0.2;
        f.joints[wrist] = JointSample {
            position: Point3::new(f64::NAN, 0.0, 0.0),
            ..JointSample::MISSING
        };
        t.update(&f);
        assert!(t.live(fa), "held within hold_ms");
        f.time_s = 1.0;
        t.update(&f);
        assert!(!t.live(fa), "dropped after hold_ms");
        for i in 0..s.bones.len() {
            assert!(t.frame(i).coords.iter().all(|v| v.is_finite()));
        }
        // Zero-length bones and infinities keep the last frame.
        let mut g = SkeletonFrame::rest(p);
        g.time_s = 2.0;
        g.joints[wrist].position = g.joints[wrist - 1].position;
        g.joints[0].position = Point3::new(f64::INFINITY, 1.0, 0.0);
        t.update(&g);
        for i in 0..s.bones.len() {
            assert!(t.frame(i).coords.iter().all(|v| v.is_finite()));
            assert!(t.world_delta(i).angle().is_finite());
        }
    }
}
