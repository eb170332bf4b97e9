//! The character armature: a tree of bones with rest heads, tails and orientations, sides and
//! motion limits, and the loaders that build one from TOML (hand-built puppets) or glTF 2.0
//! (rigs exported from Blender and other tools).
//!
//! Conventions, stated once and used everywhere:
//! - *Armature space* is rigmap's performer space: right-handed, +Y up, +X the character's
//!   left, +Z the way the character faces (glTF's convention). Loaders convert on import:
//!   Blender's Z-up space (character facing −Y) maps as `(x, y, z) → (x, z, −y)`.
//! - *Bone frame*, as in Blender: a bone's local +Y points from head to tail; X and Z follow
//!   from its roll (Blender's definition: roll 0 is the minimal rotation carrying +Y onto the
//!   bone in Blender's space, then the roll turns the frame about the bone).
//!
//! An [`Armature`] is immutable once built; [`Armature::from_specs`] validates every bone
//! (missing parents, cycles, duplicates, zero length) before anything else sees it.

mod error;
pub mod gltf;
pub mod synthetic;
pub mod toml;

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Rotation3, Unit, UnitQuaternion, Vector3};
use serde::Serialize;

pub use error::{ArmatureError, InvalidBone, Location};

use crate::rotation::euler::EulerOrder;
use crate::side::{Side, side_from_name};

/// What a bone's joint may do about one local axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum AxisMotion {
    Locked,
    Free,
    /// Rotation limited to `min_deg..=max_deg` about the axis, in the bone's rest frame.
    Limited {
        min_deg: f64,
        max_deg: f64,
    },
}

impl AxisMotion {
    pub fn is_free(self) -> bool {
        !matches!(self, AxisMotion::Locked)
    }
}

/// A bone's motion: rotation about its local X, Y (the bone's own axis: twist) and Z, and
/// whether it translates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Motion {
    pub rotation: [AxisMotion; 3],
    pub translate: bool,
    /// True when the file said nothing and the loader assumed (see the loaders' docs).
    pub inferred: bool,
}

/// The kind of motion, for the scorer's compatibility test (paper §3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MotionKind {
    Rigid,
    Rotates,
    TranslatesOnly,
}

impl Motion {
    /// Three free rotation axes, no translation: what a loader assumes when a file says
    /// nothing.
    pub const fn free() -> Motion {
        Motion {
            rotation: [AxisMotion::Free; 3],
            translate: false,
            inferred: true,
        }
    }

    /// Number of rotation axes that may turn.
    pub fn rotation_dof(&self) -> u8 {
        self.rotation.iter().filter(|a| a.is_free()).count() as u8
    }

    pub fn kind(&self) -> MotionKind {
        match (self.rotation_dof(), self.translate) {
            (0, false) => MotionKind::Rigid,
            (0, true) => MotionKind::TranslatesOnly,
            _ => MotionKind::Rotates,
        }
    }
}

/// One bone, in armature space.
#[derive(Debug, Clone, PartialEq)]
pub struct Bone {
    pub name: String,
    pub parent: Option<usize>,
    pub head: Point3<f64>,
    pub tail: Point3<f64>,
    /// The bone's rest frame in armature space: maps bone-local axes to armature axes, with
    /// local +Y along head → tail.
    pub rest: UnitQuaternion<f64>,
    pub motion: Motion,
    pub side: Option<Side>,
    /// Its rotation mode's Euler order (a Blender rig's, from the add-on's export); `None`:
    /// quaternion, or not said. Output angles use it unless `[retarget.bone]` says otherwise.
    pub euler: Option<EulerOrder>,
    /// Where the bone was defined, for error messages.
    pub line: Option<usize>,
}

impl Bone {
    pub fn length(&self) -> f64 {
        (self.tail - self.head).norm()
    }
}

/// A character armature.
#[derive(Debug, Clone, PartialEq)]
pub struct Armature {
    pub name: String,
    /// The file it came from (or the config that holds it inline).
    pub path: PathBuf,
    /// Bones with every parent before its children.
    pub bones: Vec<Bone>,
    pub children: Vec<Vec<usize>>,
    /// Notes from loading that are not errors (an assumed skin, inferred motion), for
    /// `rigmap map` and the logs.
    pub notes: Vec<String>,
    /// Per bone, whether some vertex weighs on it, where the file tells (a glTF skin whose
    /// meshes could be read); `None` where it does not.
    pub weighted: Option<Vec<bool>>,
}

/// A bone as a loader read it, before validation.
#[derive(Debug, Clone)]
pub struct BoneSpec {
    pub name: String,
    pub parent: Option<String>,
    pub head: Point3<f64>,
    pub tail: Point3<f64>,
    pub rest: UnitQuaternion<f64>,
    pub motion: Motion,
    /// The rig's Euler order for this bone (Blender's rotation mode), where it has one.
    pub euler: Option<EulerOrder>,
    pub line: Option<usize>,
}

impl BoneSpec {
    /// A bone free to rotate, with Blender's bone frame (no roll) at rest: for armatures built
    /// in code (a profile's skeleton, rigmap's humanoid).
    pub fn free(
        name: &str,
        parent: Option<&str>,
        head: Point3<f64>,
        tail: Point3<f64>,
    ) -> BoneSpec {
        let dir_blender = blender_to_armature().inverse() * (tail - head);
        BoneSpec {
            name: name.to_string(),
            parent: parent.map(str::to_string),
            head,
            tail,
            rest: blender_to_armature() * blender_bone_frame(&dir_blender, 0.0),
            motion: Motion::free(),
            euler: None,
            line: None,
        }
    }
}

impl Armature {
    /// Validates loader output and builds the armature: names must be unique, parents must
    /// exist, the parent relation must be a forest, bones must have length.
    pub fn from_specs(
        name: String,
        path: &Path,
        specs: Vec<BoneSpec>,
        notes: Vec<String>,
    ) -> Result<Armature, ArmatureError> {
        let at = |line: Option<usize>| Location::new(path, line);
        if specs.is_empty() {
            return Err(ArmatureError::Empty { path: path.into() });
        }
        let mut index = std::collections::HashMap::with_capacity(specs.len());
        for (i, s) in specs.iter().enumerate() {
            if let Some(&first) = index.get(s.name.as_str()) {
                let first: &BoneSpec = &specs[first];
                return Err(ArmatureError::DuplicateBone {
                    at: at(s.line),
                    name: s.name.clone(),
                    first: at(first.line),
                });
            }
            index.insert(s.name.as_str(), i);
            let length = (s.tail - s.head).norm();
            if !(length.is_finite() && length > 1e-9) {
                return Err(ArmatureError::InvalidBone(Box::new(InvalidBone {
                    at: at(s.line),
                    bone: s.name.clone(),
                    key: "tail".into(),
                    value: format!("{:?}", s.tail.coords.as_slice()),
                    reason: "the bone has no length (tail equals head) or a non-finite position"
                        .into(),
                })));
            }
        }
        let mut parent = vec![None; specs.len()];
        for (i, s) in specs.iter().enumerate() {
            if let Some(p) = &s.parent {
                match index.get(p.as_str()) {
                    Some(&j) => parent[i] = Some(j),
                    None => {
                        return Err(ArmatureError::MissingParent {
                            at: at(s.line),
                            bone: s.name.clone(),
                            parent: p.clone(),
                        });
                    }
                }
            }
        }
        // Parents before children, keeping file order where it already is (a stable
        // topological sort), so that users see their own order in tables. Bones the sort never
        // reaches sit on a cycle (or below one).
        let order = topological_order(&parent);
        if order.len() < specs.len() {
            return Err(ArmatureError::Cycle {
                path: path.into(),
                bones: cycle(&parent, &order)
                    .into_iter()
                    .map(|i| specs[i].name.clone())
                    .collect(),
            });
        }
        let mut new_index = vec![0; specs.len()];
        for (new, &old) in order.iter().enumerate() {
            new_index[old] = new;
        }
        let mut specs: Vec<Option<BoneSpec>> = specs.into_iter().map(Some).collect();
        let bones: Vec<Bone> = order
            .iter()
            .map(|&old| {
                let s = specs[old].take().expect("each bone once");
                Bone {
                    side: side_from_name(&s.name),
                    parent: parent[old].map(|p| new_index[p]),
                    name: s.name,
                    head: s.head,
                    tail: s.tail,
                    rest: s.rest,
                    motion: s.motion,
                    euler: s.euler,
                    line: s.line,
                }
            })
            .collect();
        let mut children = vec![Vec::new(); bones.len()];
        for (i, b) in bones.iter().enumerate() {
            if let Some(p) = b.parent {
                children[p].push(i);
            }
        }
        Ok(Armature {
            name,
            path: path.into(),
            bones,
            children,
            notes,
            weighted: None,
        })
    }

    /// Index of the bone with this name.
    pub fn bone_index(&self, name: &str) -> Option<usize> {
        self.bones.iter().position(|b| b.name == name)
    }

    /// Loads an armature from a file, choosing the loader by extension: `.toml` (an armature
    /// file), `.gltf` or `.glb`. `skin` picks a glTF skin by name.
    pub fn load(path: &Path, skin: Option<&str>) -> Result<Armature, ArmatureError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("gltf") | Some("glb") => gltf::load(path, skin),
            Some("toml") => toml::load_file(path),
            _ => Err(ArmatureError::UnsupportedFormat { path: path.into() }),
        }
    }
}

impl Armature {
    /// A tracker's own skeleton as an armature: its bones, named as the profile names them,
    /// in its rest pose (the T-pose), each free to rotate. The character that simply is the
    /// performer: for checking retargeting, and for tools that want a human to drive.
    pub fn from_profile(profile: crate::skeleton::Profile) -> Armature {
        let s = profile.skeleton();
        let specs = (0..s.bones.len())
            .map(|i| {
                BoneSpec::free(
                    s.bones[i].name,
                    s.bones[i].parent.map(|p| s.bones[p].name),
                    s.head(i),
                    s.tail(i),
                )
            })
            .collect();
        Armature::from_specs(
            profile.name().to_string(),
            Path::new(profile.name()),
            specs,
            Vec::new(),
        )
        .expect("a profile is a valid armature")
    }
}

/// One cycle among the bones `order` (a topological sort) did not reach, in parent order:
/// from any unreached bone, the parents lead into a cycle, which the walk finds when it meets
/// a bone for the second time. Linear: every bone is stepped on at most twice.
fn cycle(parent: &[Option<usize>], order: &[usize]) -> Vec<usize> {
    let mut reached = vec![false; parent.len()];
    for &i in order {
        reached[i] = true;
    }
    let Some(start) = (0..parent.len()).find(|&i| !reached[i]) else {
        return Vec::new();
    };
    let mut step = vec![usize::MAX; parent.len()];
    let mut walk = Vec::new();
    let mut cur = start;
    while step[cur] == usize::MAX {
        step[cur] = walk.len();
        walk.push(cur);
        match parent[cur] {
            Some(p) => cur = p,
            None => return walk, // cannot happen for an unreached bone
        }
    }
    let mut found = walk.split_off(step[cur]);
    found.reverse();
    found
}

/// Kahn's algorithm, always taking the lowest-numbered ready bone.
fn topological_order(parent: &[Option<usize>]) -> Vec<usize> {
    let n = parent.len();
    let mut children = vec![Vec::new(); n];
    for (i, p) in parent.iter().enumerate() {
        if let Some(p) = *p {
            children[p].push(i);
        }
    }
    let mut ready: std::collections::BTreeSet<usize> =
        (0..n).filter(|&i| parent[i].is_none()).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(i) = ready.pop_first() {
        order.push(i);
        ready.extend(children[i].iter().copied());
    }
    order
}

/// Blender's bone frame for a bone along `direction` with `roll_rad`, in Blender's own Z-up
/// space: the minimal rotation carrying +Y onto the bone, then a turn of `roll` about it.
/// Bones pointing straight down −Y, where the minimal rotation is undefined, turn 180° about
/// Z, as Blender does.
pub fn blender_bone_frame(direction: &Vector3<f64>, roll_rad: f64) -> UnitQuaternion<f64> {
    let y = Vector3::y();
    let dir = Unit::new_normalize(*direction);
    let minimal = UnitQuaternion::rotation_between(&y, &dir).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    });
    UnitQuaternion::from_axis_angle(&dir, roll_rad) * minimal
}

/// The change of axes from Blender's space (Z up, character facing −Y) to armature space
/// (Y up, facing +Z): `(x, y, z) → (x, z, −y)`.
pub fn blender_to_armature() -> UnitQuaternion<f64> {
    let m = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
        1.0, 0.0, 0.0, //
        0.0, 0.0, 1.0, //
        0.0, -1.0, 0.0,
    ));
    UnitQuaternion::from_rotation_matrix(&m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn spec(name: &str, parent: Option<&str>, head: [f64; 3], tail: [f64; 3]) -> BoneSpec {
        BoneSpec {
            name: name.into(),
            parent: parent.map(Into::into),
            head: Point3::from(head),
            tail: Point3::from(tail),
            rest: UnitQuaternion::identity(),
            motion: Motion::free(),
            euler: None,
            line: Some(7),
        }
    }

    fn build(specs: Vec<BoneSpec>) -> Result<Armature, ArmatureError> {
        Armature::from_specs("t".into(), Path::new("t.toml"), specs, vec![])
    }

    #[test]
    fn orders_parents_first_and_keeps_file_order_otherwise() {
        let a = build(vec![
            spec("b", Some("a"), [0.0, 1.0, 0.0], [0.0, 2.0, 0.0]),
            spec("a", None, [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            spec("c", Some("a"), [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]),
        ])
        .unwrap();
        let names: Vec<_> = a.bones.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, ["a", "b", "c"]);
        assert_eq!(a.bones[1].parent, Some(0));
        assert_eq!(a.children[0], vec![1, 2]);
    }

    #[test]
    fn rejects_bad_trees_with_names() {
        let err = build(vec![]).unwrap_err();
        assert!(matches!(err, ArmatureError::Empty { .. }));

        let err = build(vec![
            spec("a", None, [0.0; 3], [0.0, 1.0, 0.0]),
            spec("a", None, [0.0; 3], [0.0, 1.0, 0.0]),
        ])
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.toml:7: bone \"a\" is defined twice (first at t.toml:7)"
        );

        let err = build(vec![spec("a", Some("nope"), [0.0; 3], [0.0, 1.0, 0.0])]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.toml:7: bone \"a\": parent \"nope\" is not a bone of this armature"
        );

        let err = build(vec![
            spec("a", Some("c"), [0.0; 3], [0.0, 1.0, 0.0]),
            spec("b", Some("a"), [0.0; 3], [0.0, 1.0, 0.0]),
            spec("c", Some("b"), [0.0; 3], [0.0, 1.0, 0.0]),
        ])
        .unwrap_err();
        assert!(err.to_string().contains("cycle"), "{err}");
        assert!(err.to_string().contains("\"a\""), "{err}");

        let err = build(vec![spec("a", None, [1.0; 3], [1.0; 3])]).unwrap_err();
        assert!(err.to_string().contains("no length"), "{err}");
    }

    #[test]
    fn blender_frame_follows_the_bone_and_the_roll() {
        let up = Vector3::z();
        let f = blender_bone_frame(&up, 0.0);
        assert_relative_eq!(f * Vector3::y(), up, epsilon = 1e-12);
        // Blender: a bone pointing up +Z with roll 0 has its local Z pointing −Y.
        assert_relative_eq!(f * Vector3::z(), -Vector3::y(), epsilon = 1e-12);
        let rolled = blender_bone_frame(&up, std::f64::consts::FRAC_PI_2);
        assert_relative_eq!(rolled * Vector3::y(), up, epsilon = 1e-12);
        assert_relative_eq!(rolled * Vector3::x(), Vector3::y(), epsilon = 1e-12);
        let down = blender_bone_frame(&-Vector3::y(), 0.0);
        assert_relative_eq!(down * Vector3::y(), -Vector3::y(), epsilon = 1e-12);
    }

    #[test]
    fn blender_axes_map_to_armature_axes() {
        let c = blender_to_armature();
        assert_relative_eq!(c * Vector3::z(), Vector3::y(), epsilon = 1e-12); // up stays up
        assert_relative_eq!(c * -Vector3::y(), Vector3::z(), epsilon = 1e-12); // front stays front
        assert_relative_eq!(c * Vector3::x(), Vector3::x(), epsilon = 1e-12); // left stays left
    }

    #[test]
    fn motion_counts() {
        let mut m = Motion::free();
        assert_eq!((m.rotation_dof(), m.kind()), (3, MotionKind::Rotates));
        m.rotation = [AxisMotion::Locked; 3];
        assert_eq!(m.kind(), MotionKind::Rigid);
        m.translate = true;
        assert_eq!(m.kind(), MotionKind::TranslatesOnly);
    }
}
