//! The VMC protocol (Virtual Motion Capture, <https://protocol.vmc.info>): a humanoid's pose as
//! OSC over UDP, between a *performer* (who tracks: VirtualMotionCapture, webcam and VR tracker
//! apps) and a *marionette* (who shows: VSeeFace, VNyan, Warudo, EVMC4U in Unity, VMC4B in
//! Blender). rigmap is both: `[[output.vmc]]` performs, `[source] kind = "vmc"` is a marionette.
//!
//! # What goes over the wire (performer → marionette, port 39539 by default)
//!
//! - `/VMC/Ext/Root/Pos ,sfffffff "root" px py pz qx qy qz qw`: the avatar's root transform;
//! - `/VMC/Ext/Bone/Pos ,sfffffff NAME px py pz qx qy qz qw`: one humanoid bone, `NAME` one of
//!   Unity's `HumanBodyBones` ([`BONE_NAMES`]), its transform's `localPosition` and
//!   `localRotation` relative to its parent bone, for a *normalised* humanoid (every bone's
//!   rest rotation the identity, in the T-pose, as VRM models are normalised);
//! - `/VMC/Ext/OK ,iiii loaded calibration_state calibration_mode tracking_status` (the
//!   protocol's v2.7 form; v2.0 has `loaded` alone, v2.5 the first three);
//! - `/VMC/Ext/T ,f seconds`: the performer's clock.
//!
//! Positions are metres and rotations quaternions in Unity's frame: left-handed, +Y up, the
//! avatar facing +Z, its left toward −X. rigmap's spaces (performer space, armature space) are
//! right-handed with +X the character's left, so a point changes as `(x, y, z) ↔ (−x, y, z)`
//! and a rotation as `(qx, qy, qz, qw) ↔ (qx, −qy, −qz, qw)` (a reflection of X: rotations
//! about X keep their sense, those about Y and Z reverse).

use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3};

/// Where a marionette listens unless told otherwise.
pub const DEFAULT_PORT: u16 = 39539;

pub const ROOT_POS: &str = "/VMC/Ext/Root/Pos";
pub const BONE_POS: &str = "/VMC/Ext/Bone/Pos";
pub const OK: &str = "/VMC/Ext/OK";
pub const TIME: &str = "/VMC/Ext/T";

/// `/VMC/Ext/OK`'s calibration state: calibrated (the protocol's 3).
pub const CALIBRATED: i32 = 3;
/// `/VMC/Ext/OK`'s calibration mode: normal (0).
pub const MODE_NORMAL: i32 = 0;

/// A point from Unity's frame to rigmap's, or back.
pub fn point(p: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-p.x, p.y, p.z)
}

/// A rotation from Unity's frame to rigmap's, or back.
pub fn rotation(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let q = q.quaternion();
    UnitQuaternion::new_unchecked(Quaternion::new(q.w, q.i, -q.j, -q.k))
}

/// Unity's `HumanBodyBones`, spelled as the protocol sends them (the enum's order).
pub const BONE_NAMES: [&str; 55] = [
    "Hips",
    "LeftUpperLeg",
    "RightUpperLeg",
    "LeftLowerLeg",
    "RightLowerLeg",
    "LeftFoot",
    "RightFoot",
    "Spine",
    "Chest",
    "Neck",
    "Head",
    "LeftShoulder",
    "RightShoulder",
    "LeftUpperArm",
    "RightUpperArm",
    "LeftLowerArm",
    "RightLowerArm",
    "LeftHand",
    "RightHand",
    "LeftToes",
    "RightToes",
    "LeftEye",
    "RightEye",
    "Jaw",
    "LeftThumbProximal",
    "LeftThumbIntermediate",
    "LeftThumbDistal",
    "LeftIndexProximal",
    "LeftIndexIntermediate",
    "LeftIndexDistal",
    "LeftMiddleProximal",
    "LeftMiddleIntermediate",
    "LeftMiddleDistal",
    "LeftRingProximal",
    "LeftRingIntermediate",
    "LeftRingDistal",
    "LeftLittleProximal",
    "LeftLittleIntermediate",
    "LeftLittleDistal",
    "RightThumbProximal",
    "RightThumbIntermediate",
    "RightThumbDistal",
    "RightIndexProximal",
    "RightIndexIntermediate",
    "RightIndexDistal",
    "RightMiddleProximal",
    "RightMiddleIntermediate",
    "RightMiddleDistal",
    "RightRingProximal",
    "RightRingIntermediate",
    "RightRingDistal",
    "RightLittleProximal",
    "RightLittleIntermediate",
    "RightLittleDistal",
    "UpperChest",
];

/// A bone of rigmap's humanoid: its name, its parent (by index into [`HUMANOID`]), and its
/// rest head and tail in armature space (metres; +Y up, facing +Z, +X the left), T-pose.
#[derive(Debug, Clone, Copy)]
pub struct HumanoidBone {
    pub name: &'static str,
    pub parent: Option<usize>,
    pub head: [f64; 3],
    pub tail: [f64; 3],
}

const fn bone(
    name: &'static str,
    parent: Option<usize>,
    head: [f64; 3],
    tail: [f64; 3],
) -> HumanoidBone {
    HumanoidBone {
        name,
        parent,
        head,
        tail,
    }
}

/// rigmap's humanoid, a 1.75 m person in the T-pose with Unity's bone names: the armature
/// `[[output.vmc]]` poses by default, and the rest offsets the VMC source falls back on for a
/// performer that sends no bone positions. Parents come before children.
pub const HUMANOID: [HumanoidBone; 30] = [
    bone("Hips", None, [0.0, 0.95, 0.0], [0.0, 1.05, 0.0]), // 0
    bone("Spine", Some(0), [0.0, 1.05, 0.0], [0.0, 1.19, 0.0]), // 1
    bone("Chest", Some(1), [0.0, 1.19, 0.0], [0.0, 1.32, 0.0]), // 2
    bone("UpperChest", Some(2), [0.0, 1.32, 0.0], [0.0, 1.44, 0.0]), // 3
    bone("Neck", Some(3), [0.0, 1.44, 0.0], [0.0, 1.53, 0.0]), // 4
    bone("Head", Some(4), [0.0, 1.53, 0.0], [0.0, 1.75, 0.0]), // 5
    bone(
        "LeftShoulder",
        Some(3),
        [0.03, 1.40, 0.0],
        [0.17, 1.41, 0.0],
    ), // 6
    bone(
        "LeftUpperArm",
        Some(6),
        [0.17, 1.41, 0.0],
        [0.46, 1.41, 0.0],
    ), // 7
    bone(
        "LeftLowerArm",
        Some(7),
        [0.46, 1.41, 0.0],
        [0.72, 1.41, 0.0],
    ), // 8
    bone("LeftHand", Some(8), [0.72, 1.41, 0.0], [0.80, 1.41, 0.0]), // 9
    bone(
        "RightShoulder",
        Some(3),
        [-0.03, 1.40, 0.0],
        [-0.17, 1.41, 0.0],
    ), // 10
    bone(
        "RightUpperArm",
        Some(10),
        [-0.17, 1.41, 0.0],
        [-0.46, 1.41, 0.0],
    ), // 11
    bone(
        "RightLowerArm",
        Some(11),
        [-0.46, 1.41, 0.0],
        [-0.72, 1.41, 0.0],
    ), // 12
    bone(
        "RightHand",
        Some(12),
        [-0.72, 1.41, 0.0],
        [-0.80, 1.41, 0.0],
    ), // 13
    bone(
        "LeftUpperLeg",
        Some(0),
        [0.09, 0.93, 0.0],
        [0.09, 0.51, 0.0],
    ), // 14
    bone(
        "LeftLowerLeg",
        Some(14),
        [0.09, 0.51, 0.0],
        [0.09, 0.08, 0.0],
    ), // 15
    bone("LeftFoot", Some(15), [0.09, 0.08, 0.0], [0.09, 0.02, 0.13]), // 16
    bone("LeftToes", Some(16), [0.09, 0.02, 0.13], [0.09, 0.02, 0.19]), // 17
    bone(
        "RightUpperLeg",
        Some(0),
        [-0.09, 0.93, 0.0],
        [-0.09, 0.51, 0.0],
    ), // 18
    bone(
        "RightLowerLeg",
        Some(18),
        [-0.09, 0.51, 0.0],
        [-0.09, 0.08, 0.0],
    ), // 19
    bone(
        "RightFoot",
        Some(19),
        [-0.09, 0.08, 0.0],
        [-0.09, 0.02, 0.13],
    ), // 20
    bone(
        "RightToes",
        Some(20),
        [-0.09, 0.02, 0.13],
        [-0.09, 0.02, 0.19],
    ), // 21
    // The fingers the VMC source reads the hand's turn from (not posed by the output).
    bone(
        "LeftMiddleProximal",
        Some(9),
        [0.80, 1.41, 0.0],
        [0.845, 1.41, 0.0],
    ), // 22
    bone(
        "LeftMiddleDistal",
        Some(22),
        [0.865, 1.41, 0.0],
        [0.89, 1.41, 0.0],
    ), // 23
    bone(
        "LeftThumbProximal",
        Some(9),
        [0.74, 1.40, 0.03],
        [0.77, 1.40, 0.05],
    ), // 24
    bone(
        "LeftThumbDistal",
        Some(24),
        [0.79, 1.40, 0.065],
        [0.81, 1.40, 0.075],
    ), // 25
    bone(
        "RightMiddleProximal",
        Some(13),
        [-0.80, 1.41, 0.0],
        [-0.845, 1.41, 0.0],
    ), // 26
    bone(
        "RightMiddleDistal",
        Some(26),
        [-0.865, 1.41, 0.0],
        [-0.89, 1.41, 0.0],
    ), // 27
    bone(
        "RightThumbProximal",
        Some(13),
        [-0.74, 1.40, 0.03],
        [-0.77, 1.40, 0.05],
    ), // 28
    bone(
        "RightThumbDistal",
        Some(28),
        [-0.79, 1.40, 0.065],
        [-0.81, 1.40, 0.075],
    ), // 29
];

/// The bones `[[output.vmc]]` poses: the body without fingers.
pub const POSED: usize = 22;

/// A humanoid bone's index in [`HUMANOID`].
pub fn humanoid_index(name: &str) -> Option<usize> {
    HUMANOID.iter().position(|b| b.name == name)
}

impl HumanoidBone {
    pub fn head(&self) -> Point3<f64> {
        Point3::from(self.head)
    }

    pub fn tail(&self) -> Point3<f64> {
        Point3::from(self.tail)
    }

    /// Its rest offset from its parent's head, in Unity's frame (what a normalised avatar's
    /// `localPosition` is at rest); for the root, its head.
    pub fn unity_offset(&self) -> Vector3<f64> {
        let parent = self.parent.map_or(Point3::origin(), |p| HUMANOID[p].head());
        point(self.head() - parent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn humanoid_names_are_unitys_and_parents_come_first() {
        for (i, b) in HUMANOID.iter().enumerate() {
            assert!(BONE_NAMES.contains(&b.name), "{}", b.name);
            assert!(b.parent.is_none_or(|p| p < i), "{}", b.name);
            assert!((b.tail() - b.head()).norm() > 0.01, "{}", b.name);
        }
        assert_eq!(
            HUMANOID[..POSED]
                .iter()
                .filter(|b| b.name.contains("Left"))
                .count(),
            8
        );
    }

    #[test]
    fn the_change_of_frame_is_a_reflection_of_x() {
        // Unity's avatar raises its left arm (toward −X) by turning it about +Z (left-handed:
        // +Z toward the viewer... ) — whatever the sense, the rigmap rotation must carry the
        // converted rest direction onto the converted posed direction.
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.7)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -0.3);
        let v = Vector3::new(-0.4, 0.1, 0.2);
        // Reflection M: rotations conjugate, M·(q·v) = q'·(M·v).
        let lhs = point(q * v);
        let rhs = rotation(&q) * point(v);
        assert_relative_eq!(lhs, rhs, epsilon = 1e-12);
        assert_relative_eq!(
            rotation(&rotation(&q)).quaternion().coords,
            q.quaternion().coords,
            epsilon = 1e-15
        );
    }
}
