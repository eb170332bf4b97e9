//! Where performers come from. For now, motion files read whole into frames: BVH motion
//! capture ([`bvh`]) and Kinect v2 captures ([`kinect_csv`]); the live sources (demo, replay,
//! OSC, Kinect) build on the same [`SkeletonFrame`](crate::skeleton::frame::SkeletonFrame).

pub mod bvh;
pub mod kinect_csv;

use std::path::{Path, PathBuf};

use crate::skeleton::Profile;
use crate::skeleton::frame::SkeletonFrame;

/// A recorded performance: frames in time order, all of one profile.
#[derive(Debug, Clone)]
pub struct Motion {
    pub profile: Profile,
    pub frames: Vec<SkeletonFrame>,
    /// Where it came from, for messages.
    pub path: PathBuf,
}

#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    #[error("{}: cannot read the motion: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}:{line}: {message}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    #[error("{}: unknown motion format (expected .bvh or a Kinect v2 .csv)", path.display())]
    UnsupportedFormat { path: PathBuf },
}

/// Reads a motion file, choosing the reader by extension: `.bvh` (as kinect-v1 frames) or
/// `.csv` (a Kinect v2 capture, kinect-v2 frames).
pub fn read_motion(path: &Path) -> Result<Motion, MotionError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("bvh") => bvh::read(path, bvh::Units::Auto),
        Some("csv") => kinect_csv::read(path),
        _ => Err(MotionError::UnsupportedFormat { path: path.into() }),
    }
}
