//! Trackers: depth frames in, people's skeletons out.
//!
//! A [`Tracker`] takes each depth frame of a [`crate::depth::DepthSource`] and says who it
//! sees: per user a stable id and a nite-profile skeleton in performer space with per-joint
//! confidences, as every other source gives them. [`eval`] scores any tracker against a
//! synthetic take's truth, so rigmap's trackers, NiTE2 where someone has it, and the trivial
//! [`baseline`] are measured the same way.

pub mod baseline;
pub mod eval;
pub mod extrema;
pub mod floor;
pub mod forest;
pub mod halve;
pub mod learned;
pub mod segment;

use nalgebra::Point3;

use crate::depth::{DepthFrame, DepthInfo};
use crate::skeleton::frame::SkeletonFrame;

/// One person a tracker sees in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedUser {
    /// Stable while the tracker keeps the person.
    pub id: u32,
    /// The nite-profile skeleton, performer space.
    pub skeleton: SkeletonFrame,
}

/// Turns depth frames into people.
pub trait Tracker: Send {
    fn name(&self) -> &str;

    /// Tracks one frame: the users seen in it replace `users`' contents.
    fn track(&mut self, info: &DepthInfo, frame: &DepthFrame, users: &mut Vec<TrackedUser>);

    /// The last frame's segmentation, where the tracker has one: each pixel's region label,
    /// and the labels of the people found, in order (for pictures).
    fn labels(&self) -> Option<(&[u32], heapless::Vec<u32, 16>)> {
        None
    }
}

/// Sensor millimetres to performer metres (half a revolution about +Y, as every sensor's
/// points become performer space: [`crate::protocol::osceleton::sensor_to_performer`]).
pub fn to_performer(p: &Point3<f64>) -> Point3<f64> {
    let m = p / 1000.0;
    crate::protocol::osceleton::sensor_to_performer(m.x, m.y, m.z)
}

/// Performer metres to sensor millimetres.
pub fn to_sensor(p: &Point3<f64>) -> Point3<f64> {
    crate::protocol::osceleton::performer_to_sensor(p) * 1000.0
}

impl TrackedUser {
    /// The skeleton's joints that have a position, by name, in sensor millimetres (as a
    /// synthetic take's truth holds them, for pictures and comparisons).
    pub fn sensor_joints(&self) -> std::collections::BTreeMap<String, [f64; 3]> {
        let names = &self.skeleton.profile.skeleton().joints;
        names
            .iter()
            .zip(&self.skeleton.joints)
            .filter(|(_, s)| s.confidence > 0.0)
            .map(|(j, s)| {
                let p = to_sensor(&s.position);
                (j.name.to_string(), [p.x, p.y, p.z])
            })
            .collect()
    }
}

/// The trackers rigmap has, by name.
pub fn by_name(name: &str) -> Option<Box<dyn Tracker>> {
    match name {
        "baseline" => Some(Box::new(baseline::Baseline::default())),
        // rigmap's own, the default: the extrema tracker's people, their joints placed by the
        // body-part forest.
        "rigmap" => Some(Box::new(learned::Learned::default())),
        "extrema" => Some(Box::new(extrema::Extrema::default())),
        _ => None,
    }
}

/// What is within this many rows of the top or bottom of the view is cut by it: a region
/// (segmentation), a head (a person this near the top), an extremity where a leg leaves the
/// view (the extrema tracker). On the sweep's takes, 2 and 3 rows score the same, for either.
pub(crate) const EDGE_ROWS: usize = 3;

/// The names [`by_name`] knows.
pub const NAMES: &[&str] = &["rigmap", "extrema", "baseline"];

/// A Kinect v1's depth camera at 320×240, for the stages' tests.
#[cfg(test)]
pub(crate) fn test_info() -> crate::depth::DepthInfo {
    crate::depth::DepthInfo {
        sensor: "test".into(),
        width: 320,
        height: 240,
        intrinsics: crate::depth::Intrinsics::kinect_v1(320, 240),
        mirrored: false,
        rate_hz: 30.0,
    }
}
