//! The profile tables: joint trees with T-pose rest positions, and per bone its group, degrees
//! of freedom, preference and chain positions. Facts about trackers live here and nowhere else.
//!
//! Rest positions are in performer space (metres, +Y up, +X the performer's left, +Z forward)
//! for an adult about 1.75 m tall: they set bone directions and proportions, which is what the
//! scorer and the retargeter use; the exact lengths of a given performer do not matter.

use super::{Group, Profile};

pub(super) type JointRow = (&'static str, Option<&'static str>, [f64; 3]);

pub(super) struct BoneRow {
    pub name: &'static str,
    pub head: &'static str,
    pub tail: &'static str,
    pub group: Group,
    pub dof: u8,
    pub preference: f64,
    pub root_pos: Option<u8>,
    pub tip_pos: Option<u8>,
}

/// How a bone's twist about its own axis is read from the joints (see [`super::Twist`]).
/// Bones not listed take their parent's ([`super::Twist::Parent`]).
pub(super) enum TwistRow {
    /// The line from the right joint to the left one.
    Across(&'static str, &'static str),
    /// The plane the bone bends in with this child bone; at rest (straight), this normal.
    Bend(&'static str, [f64; 3]),
    /// The direction of this other bone.
    Along(&'static str),
}

pub(super) struct Table {
    pub joints: &'static [JointRow],
    pub bones: &'static [BoneRow],
    pub twists: &'static [(&'static str, TwistRow)],
}

pub(super) fn table(profile: Profile) -> &'static Table {
    match profile {
        Profile::KinectV1 => &KINECT_V1,
        Profile::Nite => &NITE,
        Profile::KinectV2 => &KINECT_V2,
    }
}

// Preferences (paper §3.7): arms, forearms and hands are preferred over clavicles; the trunk
// and legs sit between.
const ARM: f64 = 1.0;
const TRUNK: f64 = 0.5;
const LEG: f64 = 0.5;
const MINOR: f64 = 0.2;

#[allow(clippy::too_many_arguments)]
const fn bone(
    name: &'static str,
    head: &'static str,
    tail: &'static str,
    group: Group,
    dof: u8,
    preference: f64,
    root_pos: Option<u8>,
    tip_pos: Option<u8>,
) -> BoneRow {
    BoneRow {
        name,
        head,
        tail,
        group,
        dof,
        preference,
        root_pos,
        tip_pos,
    }
}

use Group::{ArmL, ArmR, Body, LegL, LegR};
use TwistRow::{Across, Along, Bend};

// Rest bend normals: elbows flex the forearm forward (towards +Z) from the T-pose, knees flex
// the shin backwards: bone direction × flexed child direction.
const ELBOW_L: [f64; 3] = [0.0, -1.0, 0.0];
const ELBOW_R: [f64; 3] = [0.0, 1.0, 0.0];
const KNEE: [f64; 3] = [1.0, 0.0, 0.0];

#[rustfmt::skip]
static KINECT_V1: Table = Table {
    joints: &[
        ("HipCenter", None, [0.0, 0.95, 0.0]),
        ("Spine", Some("HipCenter"), [0.0, 1.20, 0.0]),
        ("ShoulderCenter", Some("Spine"), [0.0, 1.45, 0.0]),
        ("Head", Some("ShoulderCenter"), [0.0, 1.65, 0.0]),
        ("ShoulderLeft", Some("ShoulderCenter"), [0.18, 1.42, 0.0]),
        ("ElbowLeft", Some("ShoulderLeft"), [0.46, 1.42, 0.0]),
        ("WristLeft", Some("ElbowLeft"), [0.71, 1.42, 0.0]),
        ("HandLeft", Some("WristLeft"), [0.79, 1.42, 0.0]),
        ("ShoulderRight", Some("ShoulderCenter"), [-0.18, 1.42, 0.0]),
        ("ElbowRight", Some("ShoulderRight"), [-0.46, 1.42, 0.0]),
        ("WristRight", Some("ElbowRight"), [-0.71, 1.42, 0.0]),
        ("HandRight", Some("WristRight"), [-0.79, 1.42, 0.0]),
        ("HipLeft", Some("HipCenter"), [0.10, 0.90, 0.0]),
        ("KneeLeft", Some("HipLeft"), [0.10, 0.50, 0.0]),
        ("AnkleLeft", Some("KneeLeft"), [0.10, 0.08, 0.0]),
        ("FootLeft", Some("AnkleLeft"), [0.10, 0.02, 0.12]),
        ("HipRight", Some("HipCenter"), [-0.10, 0.90, 0.0]),
        ("KneeRight", Some("HipRight"), [-0.10, 0.50, 0.0]),
        ("AnkleRight", Some("KneeRight"), [-0.10, 0.08, 0.0]),
        ("FootRight", Some("AnkleRight"), [-0.10, 0.02, 0.12]),
    ],
    bones: &[
        bone("spine", "HipCenter", "Spine", Body, 3, TRUNK, Some(0), None),
        bone("spine.001", "Spine", "ShoulderCenter", Body, 3, TRUNK, Some(1), None),
        bone("neck", "ShoulderCenter", "Head", Body, 3, TRUNK, Some(2), None),
        bone("shoulder.L", "ShoulderCenter", "ShoulderLeft", ArmL, 2, MINOR, None, Some(3)),
        bone("upper_arm.L", "ShoulderLeft", "ElbowLeft", ArmL, 3, ARM, Some(0), Some(2)),
        bone("forearm.L", "ElbowLeft", "WristLeft", ArmL, 2, ARM, Some(1), Some(1)),
        bone("hand.L", "WristLeft", "HandLeft", ArmL, 2, ARM, Some(2), Some(0)),
        bone("shoulder.R", "ShoulderCenter", "ShoulderRight", ArmR, 2, MINOR, None, Some(3)),
        bone("upper_arm.R", "ShoulderRight", "ElbowRight", ArmR, 3, ARM, Some(0), Some(2)),
        bone("forearm.R", "ElbowRight", "WristRight", ArmR, 2, ARM, Some(1), Some(1)),
        bone("hand.R", "WristRight", "HandRight", ArmR, 2, ARM, Some(2), Some(0)),
        bone("pelvis.L", "HipCenter", "HipLeft", LegL, 0, 0.0, None, None),
        bone("thigh.L", "HipLeft", "KneeLeft", LegL, 3, LEG, Some(0), None),
        bone("shin.L", "KneeLeft", "AnkleLeft", LegL, 1, LEG, Some(1), None),
        bone("foot.L", "AnkleLeft", "FootLeft", LegL, 2, LEG, Some(2), None),
        bone("pelvis.R", "HipCenter", "HipRight", LegR, 0, 0.0, None, None),
        bone("thigh.R", "HipRight", "KneeRight", LegR, 3, LEG, Some(0), None),
        bone("shin.R", "KneeRight", "AnkleRight", LegR, 1, LEG, Some(1), None),
        bone("foot.R", "AnkleRight", "FootRight", LegR, 2, LEG, Some(2), None),
    ],
    twists: &[
        ("spine", Across("HipLeft", "HipRight")),
        ("spine.001", Across("ShoulderLeft", "ShoulderRight")),
        ("neck", Across("ShoulderLeft", "ShoulderRight")),
        ("shoulder.L", Along("spine.001")),
        ("shoulder.R", Along("spine.001")),
        ("upper_arm.L", Bend("forearm.L", ELBOW_L)),
        ("upper_arm.R", Bend("forearm.R", ELBOW_R)),
        ("pelvis.L", Along("spine")),
        ("pelvis.R", Along("spine")),
        ("thigh.L", Bend("shin.L", KNEE)),
        ("thigh.R", Bend("shin.R", KNEE)),
        ("shin.L", Along("foot.L")),
        ("shin.R", Along("foot.R")),
    ],
};

// NiTE2 joint names, lower-cased from its NITE_JOINT_* enum. NiTE's "hand" is the wrist end of
// the forearm (there is no wrist joint) and its "foot" the ankle end of the shin. With no hand
// bone, NiTE's arm has no end effector to count back from: an armature's hand would line up
// with the forearm. So its arms are counted from the upper arm only.
#[rustfmt::skip]
static NITE: Table = Table {
    joints: &[
        ("torso", None, [0.0, 1.15, 0.0]),
        ("neck", Some("torso"), [0.0, 1.45, 0.0]),
        ("head", Some("neck"), [0.0, 1.65, 0.0]),
        ("left_shoulder", Some("neck"), [0.18, 1.42, 0.0]),
        ("left_elbow", Some("left_shoulder"), [0.46, 1.42, 0.0]),
        ("left_hand", Some("left_elbow"), [0.74, 1.42, 0.0]),
        ("right_shoulder", Some("neck"), [-0.18, 1.42, 0.0]),
        ("right_elbow", Some("right_shoulder"), [-0.46, 1.42, 0.0]),
        ("right_hand", Some("right_elbow"), [-0.74, 1.42, 0.0]),
        ("left_hip", Some("torso"), [0.10, 0.92, 0.0]),
        ("left_knee", Some("left_hip"), [0.10, 0.50, 0.0]),
        ("left_foot", Some("left_knee"), [0.10, 0.08, 0.0]),
        ("right_hip", Some("torso"), [-0.10, 0.92, 0.0]),
        ("right_knee", Some("right_hip"), [-0.10, 0.50, 0.0]),
        ("right_foot", Some("right_knee"), [-0.10, 0.08, 0.0]),
    ],
    bones: &[
        bone("spine", "torso", "neck", Body, 3, TRUNK, Some(0), None),
        bone("neck", "neck", "head", Body, 3, TRUNK, Some(1), None),
        bone("shoulder.L", "neck", "left_shoulder", ArmL, 2, MINOR, None, None),
        bone("upper_arm.L", "left_shoulder", "left_elbow", ArmL, 3, ARM, Some(0), None),
        bone("forearm.L", "left_elbow", "left_hand", ArmL, 2, ARM, Some(1), None),
        bone("shoulder.R", "neck", "right_shoulder", ArmR, 2, MINOR, None, None),
        bone("upper_arm.R", "right_shoulder", "right_elbow", ArmR, 3, ARM, Some(0), None),
        bone("forearm.R", "right_elbow", "right_hand", ArmR, 2, ARM, Some(1), None),
        bone("pelvis.L", "torso", "left_hip", LegL, 0, 0.0, None, None),
        bone("thigh.L", "left_hip", "left_knee", LegL, 3, LEG, Some(0), None),
        bone("shin.L", "left_knee", "left_foot", LegL, 1, LEG, Some(1), None),
        bone("pelvis.R", "torso", "right_hip", LegR, 0, 0.0, None, None),
        bone("thigh.R", "right_hip", "right_knee", LegR, 3, LEG, Some(0), None),
        bone("shin.R", "right_knee", "right_foot", LegR, 1, LEG, Some(1), None),
    ],
    twists: &[
        ("spine", Across("left_shoulder", "right_shoulder")),
        ("neck", Across("left_shoulder", "right_shoulder")),
        ("shoulder.L", Along("spine")),
        ("shoulder.R", Along("spine")),
        ("upper_arm.L", Bend("forearm.L", ELBOW_L)),
        ("upper_arm.R", Bend("forearm.R", ELBOW_R)),
        // NiTE's hips hang low from the torso, nearly along the spine: use the hip line.
        ("pelvis.L", Across("left_hip", "right_hip")),
        ("pelvis.R", Across("left_hip", "right_hip")),
        ("thigh.L", Bend("shin.L", KNEE)),
        ("thigh.R", Bend("shin.R", KNEE)),
    ],
};

#[rustfmt::skip]
static KINECT_V2: Table = Table {
    joints: &[
        ("SpineBase", None, [0.0, 0.95, 0.0]),
        ("SpineMid", Some("SpineBase"), [0.0, 1.22, 0.0]),
        ("SpineShoulder", Some("SpineMid"), [0.0, 1.42, 0.0]),
        ("Neck", Some("SpineShoulder"), [0.0, 1.50, 0.0]),
        ("Head", Some("Neck"), [0.0, 1.65, 0.0]),
        ("ShoulderLeft", Some("SpineShoulder"), [0.18, 1.40, 0.0]),
        ("ElbowLeft", Some("ShoulderLeft"), [0.46, 1.40, 0.0]),
        ("WristLeft", Some("ElbowLeft"), [0.71, 1.40, 0.0]),
        ("HandLeft", Some("WristLeft"), [0.78, 1.40, 0.0]),
        ("HandTipLeft", Some("HandLeft"), [0.86, 1.40, 0.0]),
        ("ThumbLeft", Some("WristLeft"), [0.75, 1.40, 0.05]),
        ("ShoulderRight", Some("SpineShoulder"), [-0.18, 1.40, 0.0]),
        ("ElbowRight", Some("ShoulderRight"), [-0.46, 1.40, 0.0]),
        ("WristRight", Some("ElbowRight"), [-0.71, 1.40, 0.0]),
        ("HandRight", Some("WristRight"), [-0.78, 1.40, 0.0]),
        ("HandTipRight", Some("HandRight"), [-0.86, 1.40, 0.0]),
        ("ThumbRight", Some("WristRight"), [-0.75, 1.40, 0.05]),
        ("HipLeft", Some("SpineBase"), [0.08, 0.92, 0.0]),
        ("KneeLeft", Some("HipLeft"), [0.09, 0.50, 0.0]),
        ("AnkleLeft", Some("KneeLeft"), [0.09, 0.08, 0.0]),
        ("FootLeft", Some("AnkleLeft"), [0.09, 0.02, 0.12]),
        ("HipRight", Some("SpineBase"), [-0.08, 0.92, 0.0]),
        ("KneeRight", Some("HipRight"), [-0.09, 0.50, 0.0]),
        ("AnkleRight", Some("KneeRight"), [-0.09, 0.08, 0.0]),
        ("FootRight", Some("AnkleRight"), [-0.09, 0.02, 0.12]),
    ],
    bones: &[
        bone("spine", "SpineBase", "SpineMid", Body, 3, TRUNK, Some(0), None),
        bone("spine.001", "SpineMid", "SpineShoulder", Body, 3, TRUNK, Some(1), None),
        bone("neck", "SpineShoulder", "Neck", Body, 3, TRUNK, Some(2), None),
        bone("head", "Neck", "Head", Body, 3, TRUNK, Some(3), None),
        bone("shoulder.L", "SpineShoulder", "ShoulderLeft", ArmL, 2, MINOR, None, Some(3)),
        bone("upper_arm.L", "ShoulderLeft", "ElbowLeft", ArmL, 3, ARM, Some(0), Some(2)),
        bone("forearm.L", "ElbowLeft", "WristLeft", ArmL, 2, ARM, Some(1), Some(1)),
        bone("hand.L", "WristLeft", "HandLeft", ArmL, 2, ARM, Some(2), Some(0)),
        bone("fingers.L", "HandLeft", "HandTipLeft", ArmL, 1, MINOR, None, None),
        bone("thumb.L", "WristLeft", "ThumbLeft", ArmL, 1, MINOR, None, None),
        bone("shoulder.R", "SpineShoulder", "ShoulderRight", ArmR, 2, MINOR, None, Some(3)),
        bone("upper_arm.R", "ShoulderRight", "ElbowRight", ArmR, 3, ARM, Some(0), Some(2)),
        bone("forearm.R", "ElbowRight", "WristRight", ArmR, 2, ARM, Some(1), Some(1)),
        bone("hand.R", "WristRight", "HandRight", ArmR, 2, ARM, Some(2), Some(0)),
        bone("fingers.R", "HandRight", "HandTipRight", ArmR, 1, MINOR, None, None),
        bone("thumb.R", "WristRight", "ThumbRight", ArmR, 1, MINOR, None, None),
        bone("pelvis.L", "SpineBase", "HipLeft", LegL, 0, 0.0, None, None),
        bone("thigh.L", "HipLeft", "KneeLeft", LegL, 3, LEG, Some(0), None),
        bone("shin.L", "KneeLeft", "AnkleLeft", LegL, 1, LEG, Some(1), None),
        bone("foot.L", "AnkleLeft", "FootLeft", LegL, 2, LEG, Some(2), None),
        bone("pelvis.R", "SpineBase", "HipRight", LegR, 0, 0.0, None, None),
        bone("thigh.R", "HipRight", "KneeRight", LegR, 3, LEG, Some(0), None),
        bone("shin.R", "KneeRight", "AnkleRight", LegR, 1, LEG, Some(1), None),
        bone("foot.R", "AnkleRight", "FootRight", LegR, 2, LEG, Some(2), None),
    ],
    // The thumb shows how the forearm and hand are turned.
    twists: &[
        ("spine", Across("HipLeft", "HipRight")),
        ("spine.001", Across("ShoulderLeft", "ShoulderRight")),
        ("neck", Across("ShoulderLeft", "ShoulderRight")),
        ("head", Across("ShoulderLeft", "ShoulderRight")),
        ("shoulder.L", Along("spine.001")),
        ("shoulder.R", Along("spine.001")),
        ("upper_arm.L", Bend("forearm.L", ELBOW_L)),
        ("upper_arm.R", Bend("forearm.R", ELBOW_R)),
        ("forearm.L", Along("thumb.L")),
        ("forearm.R", Along("thumb.R")),
        ("hand.L", Along("thumb.L")),
        ("hand.R", Along("thumb.R")),
        ("pelvis.L", Along("spine")),
        ("pelvis.R", Along("spine")),
        ("thigh.L", Bend("shin.L", KNEE)),
        ("thigh.R", Bend("shin.R", KNEE)),
        ("shin.L", Along("foot.L")),
        ("shin.R", Along("foot.R")),
    ],
};
