//! Human skeleton profiles: the joints a tracker reports, the bones between them, and what the
//! scorer knows about each bone (group, degrees of freedom, preference, chain position).
//!
//! A source declares its profile (`kinect-v1`, `nite`, `kinect-v2`); the scorer builds the
//! human graph from it. Bones are the edges of the joint tree, named in Blender/Rigify style so
//! that users can write them in TOML. A bone's parent is the bone that ends where it starts;
//! the bones leaving the root joint (the hips) other than the first trunk bone are children of
//! that first trunk bone, as a Blender human rig parents the thighs to the pelvis.
//!
//! Coordinates are in rigmap's *performer space*: right-handed, metres, +Y up, +X to the
//! performer's left, +Z the way the performer faces (this is also glTF's convention for a
//! character). Every source converts to it. The rest pose is a T-pose of an adult about
//! 1.75 m tall, standing at the origin.
//!
//! This module holds static tables only; it keeps no state.

pub mod convert;
pub mod frame;
mod profiles;

use std::fmt;
use std::sync::OnceLock;

use nalgebra::{Point3, Vector3};
use serde::Serialize;

use crate::side::Side;

/// A tracker's skeleton layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Profile {
    /// Kinect for Windows SDK 1.x: 20 joints, 19 bones (the paper's skeleton).
    KinectV1,
    /// OpenNI2 + NiTE2, the Linux Kinect path: 15 joints, 14 bones.
    Nite,
    /// Kinect v2 SDK: 25 joints, 24 bones.
    KinectV2,
}

impl Profile {
    pub const ALL: [Profile; 3] = [Profile::KinectV1, Profile::Nite, Profile::KinectV2];

    /// The name used in TOML and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Profile::KinectV1 => "kinect-v1",
            Profile::Nite => "nite",
            Profile::KinectV2 => "kinect-v2",
        }
    }

    /// Parses a profile name as written in TOML or on the command line.
    pub fn from_name(name: &str) -> Option<Profile> {
        Profile::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The profile's skeleton, built once.
    pub fn skeleton(self) -> &'static HumanSkeleton {
        static CELLS: [OnceLock<HumanSkeleton>; 3] =
            [OnceLock::new(), OnceLock::new(), OnceLock::new()];
        let index = self as usize;
        CELLS[index].get_or_init(|| HumanSkeleton::build(self, profiles::table(self)))
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The paper's five groups of the human skeleton. Left and right are the performer's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Group {
    Body,
    ArmL,
    ArmR,
    LegL,
    LegR,
}

impl Group {
    pub const ALL: [Group; 5] = [
        Group::Body,
        Group::ArmL,
        Group::ArmR,
        Group::LegL,
        Group::LegR,
    ];

    /// `body`, `arm.L`, `arm.R`, `leg.L` or `leg.R`: the names `rigmap map --json` uses.
    pub fn name(self) -> &'static str {
        match self {
            Group::Body => "body",
            Group::ArmL => "arm.L",
            Group::ArmR => "arm.R",
            Group::LegL => "leg.L",
            Group::LegR => "leg.R",
        }
    }

    /// The side of the group; the body has none.
    pub fn side(self) -> Option<Side> {
        match self {
            Group::Body => None,
            Group::ArmL | Group::LegL => Some(Side::Left),
            Group::ArmR | Group::LegR => Some(Side::Right),
        }
    }
}

impl Serialize for Group {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// One tracked joint and its rest position.
#[derive(Debug, Clone)]
pub struct Joint {
    /// The tracker's own name for the joint (`ElbowLeft`, `LEFT_ELBOW` is `left_elbow` here).
    pub name: &'static str,
    pub parent: Option<usize>,
    /// Rest (T-pose) position in performer space, metres.
    pub rest: Point3<f64>,
}

/// One bone of the human skeleton: the edge from `head` joint to `tail` joint.
#[derive(Debug, Clone)]
pub struct HumanBone {
    pub name: &'static str,
    pub head: usize,
    pub tail: usize,
    pub parent: Option<usize>,
    pub group: Group,
    /// Rotational degrees of freedom of the joint at the bone's head, as a performer can use
    /// them and the tracker can see them: 0 for rigid bones (the pelvis halves), 1 for the
    /// knee, 2 for clavicles, elbows (flexion and forearm twist), wrists and ankles, 3 for
    /// ball joints and the spine.
    pub dof: u8,
    /// How much the scorer prefers driving armature bones with this bone (paper §3.7): upper
    /// arms, forearms and hands 1.0, trunk and legs 0.5, clavicles and fingers 0.2, rigid
    /// bones 0.
    pub preference: f64,
    /// Position along the group's chain counted from its root end, skipping the girdle bone
    /// (clavicle, pelvis): thigh 0, shin 1, foot 2. `None` for bones that take no chain
    /// position (girdles, fingers).
    pub root_pos: Option<u8>,
    /// Position counted back from the chain's end effector (arms of profiles with a hand
    /// bone: hand 0, forearm 1, upper arm 2, clavicle 3). Trunk and legs are counted from the
    /// root only, because rigs so often add bones past the human's ends (a head past the
    /// neck, toes past the foot).
    pub tip_pos: Option<u8>,
    /// Where the bone's twist comes from.
    pub twist: Twist,
}

/// How the retargeter reads a bone's twist (its turn about its own axis) from the joints,
/// when the source gives no orientation: the bone frame's Z axis follows a reference vector,
/// projected square to the bone. Where the reference is lost (a straight limb, a missing joint)
/// the last frame's twist is held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Twist {
    /// The line from joint `right` to joint `left` (hips, shoulders): trunk bones.
    Across { left: usize, right: usize },
    /// The normal of the plane the bone bends in with bone `child` (elbow, knee). A straight
    /// limb has no bend plane; `rest_normal` is the normal at rest, where the limb is straight.
    Bend {
        child: usize,
        rest_normal: Vector3<f64>,
    },
    /// The direction of another bone (a shin by its foot, a clavicle by the spine).
    Along { bone: usize },
    /// No reference of its own: the bone keeps its parent's twist (hands, feet, fingers).
    Parent,
}

/// A profile's skeleton: joints, bones, and the bone tree.
#[derive(Debug)]
pub struct HumanSkeleton {
    pub profile: Profile,
    pub joints: Vec<Joint>,
    pub bones: Vec<HumanBone>,
    /// Each joint's mirror image: the same joint on the other side (`left_hand` ↔
    /// `right_hand`, `HandLeft` ↔ `HandRight`), itself on the midline.
    mirror: Vec<usize>,
}

impl HumanSkeleton {
    fn build(profile: Profile, table: &profiles::Table) -> HumanSkeleton {
        let joint_index = |name: &str| {
            table
                .joints
                .iter()
                .position(|j| j.0 == name)
                .unwrap_or_else(|| panic!("profile {profile}: unknown joint {name}"))
        };
        let joints: Vec<Joint> = table
            .joints
            .iter()
            .map(|&(name, parent, rest)| Joint {
                name,
                parent: parent.map(joint_index),
                rest: Point3::from(rest),
            })
            .collect();
        let mut bones: Vec<HumanBone> = table
            .bones
            .iter()
            .map(|b| HumanBone {
                name: b.name,
                head: joint_index(b.head),
                tail: joint_index(b.tail),
                parent: None,
                group: b.group,
                dof: b.dof,
                preference: b.preference,
                root_pos: b.root_pos,
                tip_pos: b.tip_pos,
                twist: Twist::Parent,
            })
            .collect();
        let bone_index = |name: &str| {
            bones
                .iter()
                .position(|b| b.name == name)
                .unwrap_or_else(|| panic!("profile {profile}: unknown bone {name}"))
        };
        let twists: Vec<(usize, Twist)> = table
            .twists
            .iter()
            .map(|(name, row)| {
                let twist = match *row {
                    profiles::TwistRow::Across(l, r) => Twist::Across {
                        left: joint_index(l),
                        right: joint_index(r),
                    },
                    profiles::TwistRow::Bend(child, n) => Twist::Bend {
                        child: bone_index(child),
                        rest_normal: Vector3::from(n),
                    },
                    profiles::TwistRow::Along(other) => Twist::Along {
                        bone: bone_index(other),
                    },
                };
                (bone_index(name), twist)
            })
            .collect();
        for (i, t) in twists {
            bones[i].twist = t;
        }
        // The bone tree: a bone's parent is the bone that ends where it starts.
        // Bones leaving the root joint have none; the first of them (the first trunk bone)
        // becomes the root bone and the others its children.
        let root_bone = bones
            .iter()
            .position(|b| joints[b.head].parent.is_none())
            .expect("a profile has a bone at its root joint");
        for i in 0..bones.len() {
            let head = bones[i].head;
            bones[i].parent = match bones.iter().position(|p| p.tail == head) {
                Some(p) => Some(p),
                None if i == root_bone => None,
                None => Some(root_bone),
            };
        }
        let mirror = (0..joints.len())
            .map(|k| {
                let name = joints[k].name;
                let other = if let Some(r) = name.strip_prefix("left_") {
                    format!("right_{r}")
                } else if let Some(r) = name.strip_prefix("right_") {
                    format!("left_{r}")
                } else if let Some(r) = name.strip_suffix("Left") {
                    format!("{r}Right")
                } else if let Some(r) = name.strip_suffix("Right") {
                    format!("{r}Left")
                } else {
                    return k;
                };
                joints.iter().position(|j| j.name == other).unwrap_or(k)
            })
            .collect();
        HumanSkeleton {
            profile,
            joints,
            bones,
            mirror,
        }
    }

    /// The joint on the other side of `joint` (itself on the midline): what a mirrored
    /// performer moves.
    pub fn mirror_of(&self, joint: usize) -> usize {
        self.mirror[joint]
    }

    /// Index of the bone with this name.
    pub fn bone_index(&self, name: &str) -> Option<usize> {
        self.bones.iter().position(|b| b.name == name)
    }

    /// Rest position of a bone's head joint.
    pub fn head(&self, bone: usize) -> Point3<f64> {
        self.joints[self.bones[bone].head].rest
    }

    /// Rest position of a bone's tail joint.
    pub fn tail(&self, bone: usize) -> Point3<f64> {
        self.joints[self.bones[bone].tail].rest
    }

    /// The bone names, in profile order.
    pub fn bone_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.bones.iter().map(|b| b.name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mirror_table_swaps_sides_and_keeps_the_midline() {
        for p in Profile::ALL {
            let s = p.skeleton();
            for (k, j) in s.joints.iter().enumerate() {
                let m = s.mirror_of(k);
                assert_eq!(s.mirror_of(m), k, "{p}: {}", j.name);
                let sided = j.name.contains("left") || j.name.contains("Left");
                let right = j.name.contains("right") || j.name.contains("Right");
                assert_eq!(m != k, sided || right, "{p}: {}", j.name);
                // Mirror images sit across the midline.
                assert!(
                    (s.joints[m].rest.x + j.rest.x).abs() < 1e-9,
                    "{p}: {}",
                    j.name
                );
            }
        }
    }

    #[test]
    fn counts_match_design() {
        let v1 = Profile::KinectV1.skeleton();
        assert_eq!((v1.joints.len(), v1.bones.len()), (20, 19));
        let nite = Profile::Nite.skeleton();
        assert_eq!((nite.joints.len(), nite.bones.len()), (15, 14));
        let v2 = Profile::KinectV2.skeleton();
        assert_eq!((v2.joints.len(), v2.bones.len()), (25, 24));
    }

    #[test]
    fn bones_are_the_edges_of_the_joint_tree() {
        for profile in Profile::ALL {
            let s = profile.skeleton();
            for b in &s.bones {
                assert_eq!(
                    s.joints[b.tail].parent,
                    Some(b.head),
                    "{profile} {}",
                    b.name
                );
            }
            // Every joint but the root ends exactly one bone.
            for (j, joint) in s.joints.iter().enumerate() {
                let ending = s.bones.iter().filter(|b| b.tail == j).count();
                assert_eq!(
                    ending,
                    usize::from(joint.parent.is_some()),
                    "{}",
                    joint.name
                );
            }
        }
    }

    #[test]
    fn kinect_v1_bone_tree() {
        let s = Profile::KinectV1.skeleton();
        let parent = |name: &str| {
            s.bones[s.bone_index(name).unwrap()]
                .parent
                .map(|p| s.bones[p].name)
        };
        assert_eq!(parent("spine"), None);
        assert_eq!(parent("spine.001"), Some("spine"));
        assert_eq!(parent("neck"), Some("spine.001"));
        assert_eq!(parent("shoulder.L"), Some("spine.001"));
        assert_eq!(parent("upper_arm.L"), Some("shoulder.L"));
        assert_eq!(parent("hand.R"), Some("forearm.R"));
        // The root-joint rule: the pelvis halves hang from the first trunk bone.
        assert_eq!(parent("pelvis.L"), Some("spine"));
        assert_eq!(parent("pelvis.R"), Some("spine"));
        assert_eq!(parent("thigh.L"), Some("pelvis.L"));
        assert_eq!(parent("foot.R"), Some("shin.R"));
    }

    #[test]
    fn nite_arms_hang_from_the_trunk_bone_ending_at_the_neck() {
        let s = Profile::Nite.skeleton();
        let parent = |name: &str| {
            s.bones[s.bone_index(name).unwrap()]
                .parent
                .map(|p| s.bones[p].name)
        };
        assert_eq!(parent("spine"), None);
        assert_eq!(parent("neck"), Some("spine"));
        assert_eq!(parent("shoulder.L"), Some("spine"));
        assert_eq!(parent("pelvis.R"), Some("spine"));
        assert_eq!(parent("forearm.L"), Some("upper_arm.L"));
    }

    #[test]
    fn kinect_v2_thumb_hangs_from_the_forearm() {
        let s = Profile::KinectV2.skeleton();
        let parent = |name: &str| {
            s.bones[s.bone_index(name).unwrap()]
                .parent
                .map(|p| s.bones[p].name)
        };
        assert_eq!(parent("thumb.L"), Some("forearm.L"));
        assert_eq!(parent("fingers.L"), Some("hand.L"));
        assert_eq!(parent("head"), Some("neck"));
        assert_eq!(parent("shoulder.R"), Some("spine.001"));
    }

    #[test]
    fn names_are_unique_and_sides_match_groups() {
        for profile in Profile::ALL {
            let s = profile.skeleton();
            for (i, b) in s.bones.iter().enumerate() {
                assert!(s.bones[..i].iter().all(|o| o.name != b.name), "{}", b.name);
                assert_eq!(
                    crate::side::side_from_name(b.name),
                    b.group.side(),
                    "{}",
                    b.name
                );
            }
        }
    }

    #[test]
    fn rigid_bones_have_no_preference_and_no_position() {
        for profile in Profile::ALL {
            for b in &profile.skeleton().bones {
                if b.dof == 0 {
                    assert_eq!(b.preference, 0.0, "{}", b.name);
                    assert_eq!((b.root_pos, b.tip_pos), (None, None), "{}", b.name);
                }
            }
        }
    }

    #[test]
    fn left_is_plus_x_in_performer_space() {
        for profile in Profile::ALL {
            let s = profile.skeleton();
            for b in &s.bones {
                let x = s.tail(s.bone_index(b.name).unwrap()).x;
                match b.group.side() {
                    Some(Side::Left) => assert!(x > 0.0, "{profile} {}", b.name),
                    Some(Side::Right) => assert!(x < 0.0, "{profile} {}", b.name),
                    None => assert_eq!(x, 0.0, "{profile} {}", b.name),
                }
            }
        }
    }

    #[test]
    fn twist_references_are_usable_at_rest() {
        for profile in Profile::ALL {
            let s = profile.skeleton();
            for (i, b) in s.bones.iter().enumerate() {
                let d = (s.tail(i) - s.head(i)).normalize();
                let v = match b.twist {
                    Twist::Across { left, right } => s.joints[left].rest - s.joints[right].rest,
                    Twist::Bend { child, rest_normal } => {
                        assert_eq!(s.bones[child].parent, Some(i), "{}", b.name);
                        rest_normal
                    }
                    Twist::Along { bone } => s.tail(bone) - s.head(bone),
                    Twist::Parent => continue,
                };
                // A reference along the bone itself would say nothing about twist.
                let off_axis = (v.normalize() - d * v.normalize().dot(&d)).norm();
                assert!(off_axis > 0.5, "{profile} {}: {off_axis}", b.name);
            }
        }
    }

    #[test]
    fn profile_names_round_trip() {
        for p in Profile::ALL {
            assert_eq!(Profile::from_name(p.name()), Some(p));
        }
        assert_eq!(Profile::from_name("kinect"), None);
    }
}
