//! NiTE2's C API, loaded at run time: NiTE2 is proprietary and in no registry, so rigmap links
//! nothing of it and opens `libNiTE2.so` from the configured path with `libloading`.
//!
//! The layouts are facts from NiTE2's `NiteCTypes.h` (x86-64, no packing), asserted in the
//! tests below: NiteSkeletonJoint 40 bytes, NiteSkeleton 604, NiteUserData 664,
//! NiteUserTrackerFrame 88.

use std::ffi::c_void;
use std::path::Path;

pub type NiteStatus = i32;
pub const NITE_STATUS_OK: NiteStatus = 0;
pub type NiteUserTrackerHandle = *mut c_void;

/// Joint order of a NiteSkeleton.
pub const JOINTS: [&str; 15] = [
    "head",
    "neck",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_hand",
    "right_hand",
    "torso",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_foot",
    "right_foot",
];

/// NiteUserState bits.
pub const USER_VISIBLE: i32 = 1;
pub const USER_NEW: i32 = 2;
pub const USER_LOST: i32 = 4;

/// NiteSkeletonState.
pub const SKELETON_NONE: i32 = 0;
pub const SKELETON_CALIBRATING: i32 = 1;
pub const SKELETON_TRACKED: i32 = 2;
/// 3..=7 are calibration errors (not in pose, hands, head, legs, torso).
pub const SKELETON_ERRORS: std::ops::RangeInclusive<i32> = 3..=7;

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct NiteVector3 {
    pub x: f32,
    pub y: f32,
    pub z: f32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct NiteQuaternion {
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub w: f32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct NiteSkeletonJoint {
    pub joint_type: i32,
    pub position: NiteVector3,
    pub position_confidence: f32,
    pub orientation: NiteQuaternion,
    pub orientation_confidence: f32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct NiteSkeleton {
    pub joints: [NiteSkeletonJoint; 15],
    pub state: i32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct NiteBoundingBox {
    pub min: NiteVector3,
    pub max: NiteVector3,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct NitePoseData {
    pub pose_type: i32,
    pub state: i32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct NiteUserData {
    pub id: i16,
    pub bounding_box: NiteBoundingBox,
    pub center_of_mass: NiteVector3,
    pub state: i32,
    pub skeleton: NiteSkeleton,
    pub poses: [NitePoseData; 2],
}

#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct NiteUserMap {
    pub pixels: *mut i16,
    pub width: i32,
    pub height: i32,
    pub stride: i32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct NitePlane {
    pub point: NiteVector3,
    pub normal: NiteVector3,
}

#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct NiteUserTrackerFrame {
    pub user_count: i32,
    pub users: *mut NiteUserData,
    pub user_map: NiteUserMap,
    pub depth_frame: *mut c_void,
    pub timestamp: u64,
    pub frame_index: i32,
    pub floor_confidence: f32,
    pub floor: NitePlane,
}

type Init = unsafe extern "C" fn() -> NiteStatus;
type Shutdown = unsafe extern "C" fn();
type InitTrackerByDevice =
    unsafe extern "C" fn(*mut c_void, *mut NiteUserTrackerHandle) -> NiteStatus;
type ShutdownTracker = unsafe extern "C" fn(NiteUserTrackerHandle) -> NiteStatus;
type StartSkeleton = unsafe extern "C" fn(NiteUserTrackerHandle, i16) -> NiteStatus;
type ReadFrame =
    unsafe extern "C" fn(NiteUserTrackerHandle, *mut *mut NiteUserTrackerFrame) -> NiteStatus;
type ReleaseFrame =
    unsafe extern "C" fn(NiteUserTrackerHandle, *mut NiteUserTrackerFrame) -> NiteStatus;

/// libNiTE2, loaded.
pub struct Nite {
    pub initialize: Init,
    pub shutdown: Shutdown,
    pub init_tracker_by_device: InitTrackerByDevice,
    pub shutdown_tracker: ShutdownTracker,
    pub start_skeleton: StartSkeleton,
    pub read_frame: ReadFrame,
    pub release_frame: ReleaseFrame,
    // Keeps the functions above valid: dropped last.
    _lib: libloading::Library,
}

/// Why NiTE2 could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum NiteError {
    #[error(
        "cannot load NiTE2 from {} ({why}). NiTE2 is proprietary and in no package: unpack \
         NiTE-Linux-x64-2.2 (or NiTE for your board), point [source] nite at its \
         Redist/libNiTE2.so, and copy its Redist/NiTE2 data folder into rigmap's working directory",
        path.display()
    )]
    Missing {
        path: std::path::PathBuf,
        why: String,
    },
    #[error("{}: libNiTE2 lacks {symbol}: {why}", path.display())]
    Lacks {
        path: std::path::PathBuf,
        symbol: String,
        why: String,
    },
}

impl Nite {
    /// Loads libNiTE2 and its C API. NiTE reads its data from `./NiTE2/`, so that folder
    /// must be in the working directory as well.
    pub fn load(path: &Path) -> Result<Nite, NiteError> {
        // SAFETY: loading a shared library runs its initialisers; libNiTE2's are NiTE's own.
        let lib = unsafe { libloading::Library::new(path) }.map_err(|e| NiteError::Missing {
            path: path.into(),
            why: e.to_string(),
        })?;
        // SAFETY: the symbol types are NiteCAPI.h's.
        unsafe {
            let f = |name: &[u8]| -> Result<*mut c_void, NiteError> {
                lib.get::<*mut c_void>(name)
                    .map(|s| *s)
                    .map_err(|e| NiteError::Lacks {
                        path: path.into(),
                        symbol: String::from_utf8_lossy(&name[..name.len() - 1]).into_owned(),
                        why: e.to_string(),
                    })
            };
            let nite = Nite {
                initialize: std::mem::transmute::<*mut c_void, Init>(f(b"niteInitialize\0")?),
                shutdown: std::mem::transmute::<*mut c_void, Shutdown>(f(b"niteShutdown\0")?),
                init_tracker_by_device: std::mem::transmute::<*mut c_void, InitTrackerByDevice>(f(
                    b"niteInitializeUserTrackerByDevice\0",
                )?),
                shutdown_tracker: std::mem::transmute::<*mut c_void, ShutdownTracker>(f(
                    b"niteShutdownUserTracker\0",
                )?),
                start_skeleton: std::mem::transmute::<*mut c_void, StartSkeleton>(f(
                    b"niteStartSkeletonTracking\0",
                )?),
                read_frame: std::mem::transmute::<*mut c_void, ReadFrame>(f(
                    b"niteReadUserTrackerFrame\0",
                )?),
                release_frame: std::mem::transmute::<*mut c_void, ReleaseFrame>(f(
                    b"niteUserTrackerFrameRelease\0",
                )?),
                _lib: lib,
            };
            Ok(nite)
        }
    }
}

/// NiTE's data folder, which it looks for relative to the working directory.
pub fn data_folder_present() -> bool {
    crate::source::kinect_data_folder_present()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    #[test]
    fn layouts_are_nites() {
        assert_eq!(size_of::<NiteSkeletonJoint>(), 40);
        assert_eq!(offset_of!(NiteSkeletonJoint, joint_type), 0);
        assert_eq!(offset_of!(NiteSkeletonJoint, position), 4);
        assert_eq!(offset_of!(NiteSkeletonJoint, position_confidence), 16);
        assert_eq!(offset_of!(NiteSkeletonJoint, orientation), 20);
        assert_eq!(offset_of!(NiteSkeletonJoint, orientation_confidence), 36);

        assert_eq!(size_of::<NiteSkeleton>(), 604);
        assert_eq!(offset_of!(NiteSkeleton, state), 600);

        assert_eq!(size_of::<NiteUserData>(), 664);
        assert_eq!(offset_of!(NiteUserData, id), 0);
        assert_eq!(offset_of!(NiteUserData, bounding_box), 4);
        assert_eq!(offset_of!(NiteUserData, center_of_mass), 28);
        assert_eq!(offset_of!(NiteUserData, state), 40);
        assert_eq!(offset_of!(NiteUserData, skeleton), 44);
        assert_eq!(offset_of!(NiteUserData, poses), 648);

        assert_eq!(size_of::<NiteUserTrackerFrame>(), 88);
        assert_eq!(offset_of!(NiteUserTrackerFrame, user_count), 0);
        assert_eq!(offset_of!(NiteUserTrackerFrame, users), 8);
        assert_eq!(offset_of!(NiteUserTrackerFrame, user_map), 16);
        assert_eq!(size_of::<NiteUserMap>(), 24);
        assert_eq!(offset_of!(NiteUserTrackerFrame, depth_frame), 40);
        assert_eq!(offset_of!(NiteUserTrackerFrame, timestamp), 48);
        assert_eq!(offset_of!(NiteUserTrackerFrame, frame_index), 56);
        assert_eq!(offset_of!(NiteUserTrackerFrame, floor_confidence), 60);
        assert_eq!(offset_of!(NiteUserTrackerFrame, floor), 64);
    }

    #[test]
    fn enum_values_are_nites() {
        assert_eq!(JOINTS[0], "head");
        assert_eq!(JOINTS[8], "torso");
        assert_eq!(JOINTS[14], "right_foot");
        assert_eq!((USER_VISIBLE, USER_NEW, USER_LOST), (1, 2, 4));
        assert_eq!(
            (SKELETON_NONE, SKELETON_CALIBRATING, SKELETON_TRACKED),
            (0, 1, 2)
        );
        assert_eq!(SKELETON_ERRORS, 3..=7);
        // Every NiTE joint is a nite-profile joint.
        let profile = crate::skeleton::Profile::Nite.skeleton();
        for j in JOINTS {
            assert!(profile.joints.iter().any(|p| p.name == j), "{j}");
        }
    }

    #[test]
    fn a_missing_library_says_what_to_do() {
        let err = Nite::load(Path::new("/nonexistent/libNiTE2.so"))
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.starts_with("cannot load NiTE2 from /nonexistent/libNiTE2.so"),
            "{err}"
        );
        assert!(
            err.contains("NiTE2 is proprietary and in no package"),
            "{err}"
        );
        assert!(err.contains("Redist/NiTE2 data folder"), "{err}");
    }
}
