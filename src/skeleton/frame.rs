//! `SkeletonFrame`: one tracked performer at one instant, as every source delivers it.
//!
//! Positions are in rigmap's performer space (right-handed, metres, +Y up, +X the performer's
//! left, +Z the way the performer faces when at rest: for a sensor in front of the performer,
//! towards the sensor). Every source converts to it: a Kinect's camera space is turned half a
//! revolution about +Y (`(x, y, z) → (−x, y, −z)`); BVH and glTF already are.
//!
//! A frame has fixed capacity ([`MAX_JOINTS`]) so that building, copying and filtering frames
//! never allocates; the joints are in the profile's joint order.

use nalgebra::{Point3, UnitQuaternion};

use super::Profile;

/// More than any profile has (kinect-v2: 25).
pub const MAX_JOINTS: usize = 32;

/// Confidence of a joint the tracker saw.
pub const TRACKED: f32 = 1.0;
/// Confidence of a joint the tracker guessed (Kinect's "inferred").
pub const INFERRED: f32 = 0.5;
/// Confidence of a joint the tracker lost.
pub const NOT_TRACKED: f32 = 0.0;

/// One joint of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSample {
    /// Performer space, metres.
    pub position: Point3<f64>,
    /// The source's orientation for the bone leaving this joint, where it has one: the world
    /// rotation from the profile's rest pose to the current pose.
    pub orientation: Option<UnitQuaternion<f64>>,
    /// 0 (lost) ..= 1 (tracked); Kinect's inferred joints are 0.5.
    pub confidence: f32,
}

impl JointSample {
    pub const MISSING: JointSample = JointSample {
        position: Point3::new(0.0, 0.0, 0.0),
        orientation: None,
        confidence: NOT_TRACKED,
    };

    pub fn tracked(position: Point3<f64>) -> JointSample {
        JointSample {
            position,
            orientation: None,
            confidence: TRACKED,
        }
    }
}

/// One performer at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct SkeletonFrame {
    pub profile: Profile,
    /// Seconds on the source's clock.
    pub time_s: f64,
    /// The tracker's user id.
    pub user: u32,
    pub joints: heapless::Vec<JointSample, MAX_JOINTS>,
}

impl SkeletonFrame {
    /// A frame with every joint missing.
    pub fn empty(profile: Profile, time_s: f64, user: u32) -> SkeletonFrame {
        let mut joints = heapless::Vec::new();
        for _ in 0..profile.skeleton().joints.len() {
            // Capacity exceeds every profile's joint count.
            let _ = joints.push(JointSample::MISSING);
        }
        SkeletonFrame {
            profile,
            time_s,
            user,
            joints,
        }
    }

    /// The profile's rest pose (T-pose), every joint tracked.
    pub fn rest(profile: Profile) -> SkeletonFrame {
        let mut f = SkeletonFrame::empty(profile, 0.0, 0);
        for (sample, joint) in f.joints.iter_mut().zip(&profile.skeleton().joints) {
            *sample = JointSample::tracked(joint.rest);
        }
        f
    }

    /// Sets joint `index` to a tracked position (ignored beyond the profile's joints).
    pub fn set(&mut self, index: usize, position: Point3<f64>, confidence: f32) {
        if let Some(j) = self.joints.get_mut(index) {
            j.position = position;
            j.confidence = confidence;
        }
    }

    /// Joint by the tracker's name.
    pub fn joint(&self, name: &str) -> Option<&JointSample> {
        let i = self
            .profile
            .skeleton()
            .joints
            .iter()
            .position(|j| j.name == name)?;
        self.joints.get(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_profile_fits() {
        for p in Profile::ALL {
            assert!(p.skeleton().joints.len() <= MAX_JOINTS);
            let f = SkeletonFrame::rest(p);
            assert_eq!(f.joints.len(), p.skeleton().joints.len());
            assert!(f.joints.iter().all(|j| j.confidence == TRACKED));
        }
        let e = SkeletonFrame::empty(Profile::Nite, 1.5, 3);
        assert_eq!(e.joints.len(), 15);
        assert!(e.joints.iter().all(|j| j.confidence == NOT_TRACKED));
        assert_eq!(e.joint("left_hand").unwrap().confidence, NOT_TRACKED);
    }
}
