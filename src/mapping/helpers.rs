//! Helper bones: bones a rig has for its animators, not for its body. Inverse-kinematics
//! targets and pole targets (a foot control, a knee pointer), control and root bones. Left in,
//! they take slots from the body: a root bone at the origin takes `spine` and pushes the trunk
//! down a step, an IK foot takes a thigh and leaves the real leg unmapped. So the scorer sets
//! them aside by default (`[mapping] include` maps one anyway), and says so.
//!
//! A bone is a helper when
//! - its name says so: a word `ik`, `pole`, `target`, `ctrl`, `control`, `helper`, `handle`,
//!   `locator`, `marker` or `null` (words split at separators, case changes and digits, so
//!   `IKBackLeg.L`, `PoleTarget.R`, `foot_ctrl` and `CTRL_hand` are, `Spine` and `Pelvis` are
//!   not), or `control`, `ctrl`, `target` or `orient` inside a word (`r-LEGCONTROL`); or
//! - it is a root named `root`, `master`, `armature`, `rig`, `world`, `origin` or `god` with
//!   something under it (the body hangs from it); or
//! - it is in a small tree of its own: an armature of several root trees is one body and its
//!   loose controls, so every tree but the largest that holds at most a quarter of the largest's
//!   bones (and at most 8) is set aside, as IK chains exported as roots of their own are; or
//! - it is a leaf hanging from a helper root beside the body (an IK foot parented to the root);
//!   or
//! - it deforms nothing: where the file tells which bones carry weight (a glTF skin whose
//!   meshes rigmap can read), no vertex weighs on it or on any bone below it (a weapon socket,
//!   a bone kept for constraints).

use crate::armature::Armature;

const HELPER_WORDS: [&str; 10] = [
    "ik", "pole", "target", "ctrl", "control", "helper", "handle", "locator", "marker", "null",
];
/// Found inside a word too (`LEGCONTROL`, `ARMORIENT`: names in capitals have no case change
/// to split at).
const HELPER_INSIDE: [&str; 4] = ["control", "ctrl", "target", "orient"];
const ROOT_WORDS: [&str; 7] = [
    "root", "master", "armature", "rig", "world", "origin", "god",
];

/// The words of a bone name, lower case: split at anything not a letter, and where a lower
/// case letter is followed by an upper case one (`IKBackLeg` → `ik`, `back`, `leg`).
pub fn words(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let chars: Vec<char> = name.chars().collect();
    for (k, &c) in chars.iter().enumerate() {
        if !c.is_alphabetic() {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            continue;
        }
        let boundary = k > 0 && c.is_uppercase() && {
            let prev = chars[k - 1];
            let next_lower = chars.get(k + 1).is_some_and(|n| n.is_lowercase());
            prev.is_lowercase() || (prev.is_uppercase() && next_lower)
        };
        if boundary && !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
        cur.extend(c.to_lowercase());
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Why a bone is a helper, or `None` for a bone of the body.
pub fn why(arm: &Armature, trees: &Trees, i: usize) -> Option<&'static str> {
    let w = words(&arm.bones[i].name);
    let inside = |w: &String| HELPER_INSIDE.iter().any(|h| w.contains(h));
    if w.iter()
        .any(|w| HELPER_WORDS.contains(&w.as_str()) || inside(w))
    {
        return Some("its name marks a control (IK or pole target, control, helper)");
    }
    if arm.bones[i].parent.is_none()
        && !arm.children[i].is_empty()
        && w.iter().any(|w| ROOT_WORDS.contains(&w.as_str()))
    {
        return Some("a root bone the body hangs from");
    }
    let t = trees.of[i];
    let largest = trees.size[trees.largest];
    if t != trees.largest && trees.size[t] * 4 <= largest && trees.size[t] <= 8 {
        return Some("a small tree of its own beside the body (a loose control)");
    }
    None
}

/// The armature's root trees: which tree each bone is in, their sizes, the largest.
pub struct Trees {
    pub of: Vec<usize>,
    pub size: Vec<usize>,
    pub largest: usize,
}

impl Trees {
    pub fn of(arm: &Armature) -> Trees {
        // Parents come before their children.
        let mut of = vec![0; arm.bones.len()];
        let mut size = Vec::new();
        for (i, b) in arm.bones.iter().enumerate() {
            of[i] = match b.parent {
                Some(p) => of[p],
                None => {
                    size.push(0);
                    size.len() - 1
                }
            };
            size[of[i]] += 1;
        }
        let largest = (0..size.len()).max_by_key(|&t| size[t]).unwrap_or(0);
        Trees { of, size, largest }
    }
}

/// Per bone, why it is a helper (`None`: a bone of the body). Besides [`why`]'s rules, a leaf
/// hanging from a helper root beside the body (any child of the root but the one carrying
/// the most bones) is one too: an IK-driven foot or a target parented to the root follows
/// its solver, not the limb it ends.
pub fn helpers(arm: &Armature) -> Vec<Option<&'static str>> {
    let trees = Trees::of(arm);
    let mut out: Vec<Option<&'static str>> =
        (0..arm.bones.len()).map(|i| why(arm, &trees, i)).collect();
    // A bone that deforms nothing, and carries nothing that does, where the file tells.
    if let Some(weighted) = &arm.weighted {
        let mut deforms = weighted.clone();
        for i in (0..arm.bones.len()).rev() {
            if let Some(p) = arm.bones[i].parent {
                deforms[p] |= deforms[i];
            }
        }
        for (i, d) in deforms.iter().enumerate() {
            if !d && out[i].is_none() {
                out[i] = Some(
                    "it deforms nothing: no vertex of the skin weighs on it or on a bone below it",
                );
            }
        }
    }
    let subtree = crate::tree::subtree_sizes(
        &arm.bones.iter().map(|b| b.parent).collect::<Vec<_>>(),
        &arm.children,
    );
    for (p, b) in arm.bones.iter().enumerate() {
        if b.parent.is_some() || out[p].is_none() {
            continue;
        }
        let body = arm.children[p].iter().copied().max_by_key(|&c| subtree[c]);
        for &c in &arm.children[p] {
            if Some(c) != body && arm.children[c].is_empty() && out[c].is_none() {
                out[c] =
                    Some("a loose end off the root beside the body (an IK-driven end or a target)");
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::armature::{BoneSpec, Motion};
    use crate::mapping::{Choices, MappingSettings, Reason, map};
    use crate::skeleton::Profile;
    use nalgebra::{Point3, UnitQuaternion};

    /// (name, parent, head, tail)
    type Row = (&'static str, Option<&'static str>, [f64; 3], [f64; 3]);

    /// An armature of free bones from rows.
    fn build(name: &str, rows: &[Row]) -> Armature {
        let specs = rows
            .iter()
            .map(|(bone, parent, h, t)| BoneSpec {
                name: bone.to_string(),
                parent: parent.map(str::to_string),
                head: Point3::from(*h),
                tail: Point3::from(*t),
                rest: UnitQuaternion::identity(),
                motion: Motion::free(),
                euler: None,
                line: None,
            })
            .collect();
        Armature::from_specs(name.into(), std::path::Path::new("r.toml"), specs, vec![]).unwrap()
    }

    /// A biped on a root bone at the origin, with a pole target under the hips and an IK
    /// foot control as a tree of its own.
    fn rigged() -> Armature {
        let rows: &[Row] = &[
            ("root", None, [0.0, 0.0, 0.0], [0.0, 0.3, 0.0]),
            ("hips", Some("root"), [0.0, 0.95, 0.0], [0.0, 1.2, 0.0]),
            ("chest", Some("hips"), [0.0, 1.2, 0.0], [0.0, 1.45, 0.0]),
            ("head", Some("chest"), [0.0, 1.45, 0.0], [0.0, 1.7, 0.0]),
            ("arm.L", Some("chest"), [0.2, 1.42, 0.0], [0.46, 1.42, 0.0]),
            (
                "forearm.L",
                Some("arm.L"),
                [0.46, 1.42, 0.0],
                [0.72, 1.42, 0.0],
            ),
            (
                "arm.R",
                Some("chest"),
                [-0.2, 1.42, 0.0],
                [-0.46, 1.42, 0.0],
            ),
            (
                "forearm.R",
                Some("arm.R"),
                [-0.46, 1.42, 0.0],
                [-0.72, 1.42, 0.0],
            ),
            ("thigh.L", Some("hips"), [0.1, 0.9, 0.0], [0.1, 0.5, 0.0]),
            ("shin.L", Some("thigh.L"), [0.1, 0.5, 0.0], [0.1, 0.08, 0.0]),
            ("thigh.R", Some("hips"), [-0.1, 0.9, 0.0], [-0.1, 0.5, 0.0]),
            (
                "shin.R",
                Some("thigh.R"),
                [-0.1, 0.5, 0.0],
                [-0.1, 0.08, 0.0],
            ),
            (
                "PoleTarget.L",
                Some("hips"),
                [0.1, 0.5, 0.6],
                [0.1, 0.55, 0.6],
            ),
            ("IKFoot.L", None, [0.1, 0.0, 0.0], [0.1, 0.0, 0.15]),
            (
                "IKToe.L",
                Some("IKFoot.L"),
                [0.1, 0.0, 0.15],
                [0.1, 0.0, 0.25],
            ),
        ];
        build("rigged", rows)
    }

    #[test]
    fn controls_roots_and_loose_trees_are_helpers_and_stay_unmapped() {
        let arm = rigged();
        let h = helpers(&arm);
        let name = |i: usize| arm.bones[i].name.as_str();
        let helper: Vec<&str> = (0..arm.bones.len())
            .filter(|&i| h[i].is_some())
            .map(name)
            .collect();
        assert_eq!(helper, ["root", "PoleTarget.L", "IKFoot.L", "IKToe.L"]);
        let m = map(
            &arm,
            Profile::KinectV1.skeleton(),
            &MappingSettings::default(),
            &Choices::default(),
        );
        for i in (0..arm.bones.len()).filter(|&i| h[i].is_some()) {
            assert!(m.pair_of(i).is_none(), "{} mapped", name(i));
            assert!(
                m.unmapped
                    .iter()
                    .any(|(k, r)| *k == i && matches!(r, Reason::Helper(_))),
                "{}: {:?}",
                name(i),
                m.unmapped
            );
        }
        // The body takes the human's bones: the hips the spine, the thighs the thighs.
        let human = |b: &str| m.human_of(b);
        assert_eq!(human("hips"), Some("spine"));
        assert_eq!(human("thigh.L"), Some("thigh.L"));
        assert_eq!(human("shin.R"), Some("shin.R"));
        // Included, a helper is mapped like any other bone.
        let ik = arm.bone_index("IKFoot.L").unwrap();
        let choices = Choices {
            include: vec![ik],
            ..Choices::default()
        };
        let m = map(
            &arm,
            Profile::KinectV1.skeleton(),
            &MappingSettings::default(),
            &choices,
        );
        assert!(
            !m.unmapped
                .iter()
                .any(|(k, r)| *k == ik && matches!(r, Reason::Helper(_)))
        );
    }

    #[test]
    fn a_long_trunk_stays_on_the_trunk() {
        // A limbless swimmer: a spine of six bones front to back, one pair of small fins.
        let mut rows: Vec<Row> = (0..6)
            .map(|k| {
                let name: &'static str = ["s0", "s1", "s2", "s3", "s4", "s5"][k];
                let parent = (k > 0).then(|| ["s0", "s1", "s2", "s3", "s4"][k - 1]);
                let z = -0.2 * k as f64;
                (name, parent, [0.0, 0.5, z], [0.0, 0.5, z - 0.2])
            })
            .collect();
        rows.push(("fin.L", Some("s1"), [0.05, 0.45, -0.25], [0.25, 0.4, -0.3]));
        rows.push((
            "fin.R",
            Some("s1"),
            [-0.05, 0.45, -0.25],
            [-0.25, 0.4, -0.3],
        ));
        let arm = build("swimmer", &rows);
        let m = map(
            &arm,
            Profile::KinectV1.skeleton(),
            &MappingSettings::default(),
            &Choices::default(),
        );
        for b in ["s0", "s1", "s2", "s3", "s4"] {
            let group = m
                .pair_of(arm.bone_index(b).unwrap())
                .and_then(|p| m.human.group[p.human_bone]);
            assert!(
                matches!(group, None | Some(crate::skeleton::Group::Body)),
                "{b} on {group:?}"
            );
        }
    }

    #[test]
    fn unnamed_sides_come_from_where_the_bones_lie() {
        // The rigged biped with its names' sides taken away: its left (+X) limbs are left,
        // its right ones right, the trunk and the root none.
        let mut arm = rigged();
        for b in &mut arm.bones {
            b.side = None;
        }
        let (sides, overruled) = crate::mapping::sides(&arm);
        assert!(overruled.iter().all(|o| !o), "no name to overrule");
        let side_of = |name: &str| sides[arm.bone_index(name).unwrap()];
        use crate::side::Side::{Left, Right};
        for (bone, side) in [
            ("arm.L", Some(Left)),
            ("forearm.L", Some(Left)),
            ("thigh.L", Some(Left)),
            ("arm.R", Some(Right)),
            ("shin.R", Some(Right)),
            ("hips", None),
            ("chest", None),
            ("head", None),
            ("root", None),
        ] {
            assert_eq!(side_of(bone), side, "{bone}");
        }
    }

    #[test]
    fn where_a_bone_lies_overrules_its_name() {
        use crate::side::Side::{Left, Right};
        // A leg copied to the right whose name kept `.L`: it lies at −X, its twin at +X.
        let mut arm = rigged();
        let copied = arm.bone_index("thigh.R").unwrap();
        arm.bones[copied].side = Some(Left);
        let (sides, overruled) = crate::mapping::sides(&arm);
        assert_eq!(sides[copied], Some(Right));
        assert!(overruled[copied]);
        assert_eq!(overruled.iter().filter(|&&o| o).count(), 1);
        // A rig facing −Z, its left at −X, every name right: the convention turns round,
        // and no name is overruled.
        let mut arm = rigged();
        for b in &mut arm.bones {
            b.head.x = -b.head.x;
            b.tail.x = -b.tail.x;
        }
        let named: Vec<_> = arm.bones.iter().map(|b| b.side).collect();
        let (sides, overruled) = crate::mapping::sides(&arm);
        assert_eq!(sides, named);
        assert!(overruled.iter().all(|o| !o));
    }

    #[test]
    fn words_split_at_case_separators_and_digits() {
        assert_eq!(words("IKBackLeg.L"), ["ik", "back", "leg", "l"]);
        assert_eq!(words("PoleTargetBack.R"), ["pole", "target", "back", "r"]);
        assert_eq!(
            words("mixamorig:LeftUpLeg"),
            ["mixamorig", "left", "up", "leg"]
        );
        assert_eq!(words("CTRL_hand"), ["ctrl", "hand"]);
        assert_eq!(words("thigh.r"), ["thigh", "r"]);
        assert_eq!(words("root.001"), ["root"]);
        assert_eq!(
            words("Skeleton_arm_joint_L__4_"),
            ["skeleton", "arm", "joint", "l"]
        );
    }
}
