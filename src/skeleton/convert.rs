//! One tracker's skeleton as another would give it: a Kinect v1 or v2 frame (or a mocap clip
//! read as one) turned into the frame NiTE would deliver, so that a config written for a
//! Kinect can be tried with a recorded clip and keep the mapping it has on stage.
//!
//! Each joint of the target profile takes the position and confidence of one joint of the
//! source profile: the joint of the same name, or the one the table below names (NiTE's
//! `torso` is a Kinect's spine joint, its `hand` the wrist, its `foot` the ankle). Orientations
//! are dropped: the profiles' bone frames differ. A target joint with no counterpart (a Kinect
//! v1 wrist from NiTE's single hand joint) means no conversion.

use super::Profile;
use super::frame::{JointSample, MAX_JOINTS, SkeletonFrame};

/// Target joint → the source joints that stand for it, first found wins.
const COUNTERPARTS: &[(Profile, &str, &[&str])] = &[
    (Profile::Nite, "torso", &["Spine", "SpineMid"]),
    (Profile::Nite, "neck", &["ShoulderCenter", "SpineShoulder"]),
    (Profile::Nite, "head", &["Head"]),
    (Profile::Nite, "left_shoulder", &["ShoulderLeft"]),
    (Profile::Nite, "left_elbow", &["ElbowLeft"]),
    (Profile::Nite, "left_hand", &["WristLeft"]),
    (Profile::Nite, "right_shoulder", &["ShoulderRight"]),
    (Profile::Nite, "right_elbow", &["ElbowRight"]),
    (Profile::Nite, "right_hand", &["WristRight"]),
    (Profile::Nite, "left_hip", &["HipLeft"]),
    (Profile::Nite, "left_knee", &["KneeLeft"]),
    (Profile::Nite, "left_foot", &["AnkleLeft"]),
    (Profile::Nite, "right_hip", &["HipRight"]),
    (Profile::Nite, "right_knee", &["KneeRight"]),
    (Profile::Nite, "right_foot", &["AnkleRight"]),
    (Profile::KinectV1, "HipCenter", &["SpineBase"]),
    (Profile::KinectV1, "Spine", &["SpineMid"]),
    (Profile::KinectV1, "ShoulderCenter", &["SpineShoulder"]),
];

/// Converts frames of one profile into another's.
#[derive(Debug, Clone)]
pub struct Converter {
    to: Profile,
    /// Per target joint, the source joint it is read from.
    source_of: heapless::Vec<usize, MAX_JOINTS>,
}

impl Converter {
    /// `None` when some joint of `to` has no counterpart in `from`.
    pub fn new(from: Profile, to: Profile) -> Option<Converter> {
        let source = from.skeleton();
        let mut source_of = heapless::Vec::new();
        for joint in &to.skeleton().joints {
            let named: &[&str] = COUNTERPARTS
                .iter()
                .find(|(p, name, _)| *p == to && *name == joint.name)
                .map_or(&[], |(_, _, from)| from);
            let found = named
                .iter()
                .chain(std::iter::once(&joint.name))
                .find_map(|n| source.joints.iter().position(|j| j.name == *n))?;
            source_of.push(found).ok()?;
        }
        Some(Converter { to, source_of })
    }

    pub fn to(&self) -> Profile {
        self.to
    }

    pub fn convert(&self, frame: &SkeletonFrame) -> SkeletonFrame {
        let mut out = SkeletonFrame::empty(self.to, frame.time_s, frame.user);
        for (slot, &k) in out.joints.iter_mut().zip(&self.source_of) {
            if let Some(j) = frame.joints.get(k) {
                *slot = JointSample {
                    orientation: None,
                    ..*j
                };
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinect_frames_become_nite_frames_joint_by_joint() {
        for from in [Profile::KinectV1, Profile::KinectV2] {
            let c = Converter::new(from, Profile::Nite).expect("a conversion");
            let rest = SkeletonFrame::rest(from);
            let nite = c.convert(&rest);
            assert_eq!(nite.profile, Profile::Nite);
            let s = Profile::Nite.skeleton();
            assert_eq!(nite.joints.len(), s.joints.len());
            let at =
                |name: &str| nite.joints[s.joints.iter().position(|j| j.name == name).unwrap()];
            // The left hand is on the performer's left (+x), at the wrist; the head on top.
            assert!((at("left_hand").position.x - 0.71).abs() < 1e-9, "{from}");
            assert!(at("head").position.y > at("neck").position.y);
            assert!(at("left_foot").position.y < 0.1);
            assert!(
                nite.joints
                    .iter()
                    .all(|j| j.confidence == 1.0 && j.orientation.is_none())
            );
        }
    }

    #[test]
    fn a_joint_without_counterpart_means_no_conversion() {
        // NiTE has one hand joint; a Kinect v1 has a wrist and a hand.
        assert!(Converter::new(Profile::Nite, Profile::KinectV1).is_none());
        assert!(Converter::new(Profile::KinectV2, Profile::KinectV1).is_some());
        assert!(Converter::new(Profile::Nite, Profile::Nite).is_some());
    }
}
