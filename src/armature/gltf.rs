//! The glTF 2.0 loader (`.gltf` and `.glb`, what Blender exports): the joints of one skin
//! become the bones, their node tree the bone tree, their rest transforms the rest pose.
//!
//! - The skin: the one named by `skin`, or else the first (noted when there are several).
//! - A joint's parent bone is its nearest ancestor node that is also a joint of the skin, so
//!   the extra nodes exporters put above a skeleton (Blender's armature object, a `Z_UP`
//!   correction) are not bones; their transforms still place the skeleton in the scene.
//! - Rest pose: each joint node's transform in the scene (its default TRS). Inverse bind
//!   matrices are not needed, so skins without them load, and so do files without meshes.
//! - A bone runs from its joint to its main child joint: the only child, or the child that
//!   continues its chain ([`crate::tree::continuation`]), or else the child most along the
//!   joint's +Y axis. A
//!   leaf bone continues along its joint's +Y when the file's joints point +Y along their
//!   bones (as Blender's exports do), otherwise along its parent bone; its length is half its
//!   parent's.
//! - Degrees of freedom: glTF carries none. Every bone is assumed to rotate freely about all
//!   three axes; a joint whose translation is animated in any of the file's animations also
//!   translates (a root that carries the walk).

use std::path::Path;

use gltf::animation::Property;
use nalgebra::{Matrix3, Matrix4, Point3, Rotation3, UnitQuaternion, Vector3};

use super::{Armature, ArmatureError, BoneSpec, Location, Motion, align_y};
use crate::side::side_from_name;
use crate::tree;

/// Loads the armature of a glTF file.
pub fn load(path: &Path, skin_name: Option<&str>) -> Result<Armature, ArmatureError> {
    let bytes = std::fs::read(path).map_err(|source| ArmatureError::Io {
        path: path.into(),
        source,
    })?;
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| ArmatureError::Parse {
        at: Location::new(path, None),
        message: format!("not a valid glTF 2.0 file: {e}"),
    })?;
    let doc = &gltf.document;
    let skins: Vec<gltf::Skin<'_>> = doc.skins().collect();
    let mut notes = Vec::new();
    let skin = match skin_name {
        Some(name) => skins
            .iter()
            .find(|s| s.name() == Some(name))
            .cloned()
            .ok_or_else(|| ArmatureError::SkinNotFound {
                path: path.into(),
                name: name.into(),
                available: skins.iter().map(skin_label).collect(),
            })?,
        None => {
            let first = skins
                .first()
                .cloned()
                .ok_or_else(|| ArmatureError::NoSkin { path: path.into() })?;
            if skins.len() > 1 {
                notes.push(format!(
                    "{}: the file has {} skins ({}); using {:?} (choose with armature.skin)",
                    path.display(),
                    skins.len(),
                    skins
                        .iter()
                        .map(|s| format!("{:?}", skin_label(s)))
                        .collect::<Vec<_>>()
                        .join(", "),
                    skin_label(&first)
                ));
            }
            first
        }
    };

    let nodes: Vec<gltf::Node<'_>> = doc.nodes().collect();
    let mut node_parent = vec![None; nodes.len()];
    for n in &nodes {
        for c in n.children() {
            node_parent[c.index()] = Some(n.index());
        }
    }
    let world = world_matrices(&nodes, &node_parent);

    let joints: Vec<usize> = skin.joints().map(|n| n.index()).collect();
    if joints.is_empty() {
        return Err(ArmatureError::Empty { path: path.into() });
    }
    let joint_of_node = |node: usize| joints.iter().position(|&j| j == node);
    // Parent bone: nearest ancestor that is a joint.
    let parent: Vec<Option<usize>> = joints
        .iter()
        .map(|&node| {
            let mut cur = node_parent[node];
            // At most one step per node: a cyclic node tree (invalid glTF) cannot loop.
            for _ in 0..nodes.len() {
                let p = cur?;
                if let Some(j) = joint_of_node(p) {
                    return Some(j);
                }
                cur = node_parent[p];
            }
            None
        })
        .collect();
    let names: Vec<String> = joints
        .iter()
        .map(|&node| match nodes[node].name() {
            Some(name) if !name.is_empty() => name.to_string(),
            _ => format!("joint{node}"),
        })
        .collect();
    let heads: Vec<Point3<f64>> = joints
        .iter()
        .map(|&node| Point3::from(world[node].fixed_view::<3, 1>(0, 3).into_owned()))
        .collect();
    let frames: Vec<UnitQuaternion<f64>> = joints
        .iter()
        .map(|&node| rotation_of(&world[node]))
        .collect();
    let mut children = vec![Vec::new(); joints.len()];
    for (j, p) in parent.iter().enumerate() {
        if let Some(p) = *p {
            children[p].push(j);
        }
    }
    let subtree = tree::subtree_sizes(&parent, &children);
    let sides: Vec<_> = names.iter().map(|n| side_from_name(n)).collect();

    // Main children first: they tell whether this file's joint axes point along its bones.
    let main: Vec<Option<usize>> = (0..joints.len())
        .map(|j| {
            let away: Vec<usize> = children[j]
                .iter()
                .copied()
                .filter(|&c| (heads[c] - heads[j]).norm() > 1e-6)
                .collect();
            main_child(j, &away, &sides, &subtree, &heads, &frames)
        })
        .collect();
    let y_follows_bones = (0..joints.len()).all(|j| match main[j] {
        Some(c) => (frames[j] * Vector3::y()).dot(&(heads[c] - heads[j]).normalize()) > 0.99,
        None => true,
    });
    // Tails, parents before children (a leaf continues from its parent bone).
    let mut tails: Vec<Option<Point3<f64>>> = vec![None; joints.len()];
    for &j in &depth_order(&parent) {
        let head = heads[j];
        let tail = match main[j] {
            Some(c) => heads[c],
            None => {
                let (dir, len) = match parent[j].and_then(|p| tails[p].map(|t| (p, t))) {
                    Some((p, ptail)) => {
                        let pdir = ptail - heads[p];
                        let dir = if y_follows_bones {
                            frames[j] * Vector3::y()
                        } else {
                            pdir
                        };
                        (dir, 0.5 * pdir.norm())
                    }
                    None => (frames[j] * Vector3::y(), 0.1),
                };
                head + dir.normalize() * len.max(1e-3)
            }
        };
        tails[j] = Some(tail);
    }

    let translated: Vec<bool> = joints
        .iter()
        .map(|&node| {
            doc.animations().any(|a| {
                a.channels().any(|c| {
                    c.target().node().index() == node
                        && c.target().property() == Property::Translation
                })
            })
        })
        .collect();

    let specs = (0..joints.len())
        .map(|j| {
            let tail = tails[j].expect("every joint visited");
            let mut motion = Motion::free();
            motion.translate = translated[j];
            BoneSpec {
                name: names[j].clone(),
                parent: parent[j].map(|p| names[p].clone()),
                head: heads[j],
                tail,
                rest: align_y(&frames[j], &(tail - heads[j])),
                motion,
                euler: None,
                line: None,
            }
        })
        .collect();
    notes.push(format!(
        "{}: glTF gives no degrees of freedom; every bone is assumed to rotate about all three axes",
        path.display()
    ));
    let name = skin
        .name()
        .filter(|n| !n.is_empty() && *n != "Armature")
        .map(str::to_string)
        .or_else(|| {
            path.file_stem()
                .and_then(|s| s.to_str())
                .map(str::to_string)
        })
        .unwrap_or_else(|| "armature".into());
    Armature::from_specs(name, path, specs, notes)
}

/// A skin's name, or `#index` for an unnamed one.
fn skin_label(skin: &gltf::Skin<'_>) -> String {
    match skin.name() {
        Some(n) => n.to_string(),
        None => format!("#{}", skin.index()),
    }
}

fn world_matrices(nodes: &[gltf::Node<'_>], parent: &[Option<usize>]) -> Vec<Matrix4<f64>> {
    let local: Vec<Matrix4<f64>> = nodes
        .iter()
        .map(|n| {
            let m = n.transform().matrix();
            Matrix4::from_fn(|r, c| f64::from(m[c][r]))
        })
        .collect();
    let mut world: Vec<Option<Matrix4<f64>>> = vec![None; nodes.len()];
    fn get(
        i: usize,
        local: &[Matrix4<f64>],
        parent: &[Option<usize>],
        world: &mut Vec<Option<Matrix4<f64>>>,
        depth: usize,
    ) -> Matrix4<f64> {
        if let Some(m) = world[i] {
            return m;
        }
        // The glTF validator rejects cyclic node trees; a depth bound keeps a broken file
        // from recursing forever.
        let m = match parent[i] {
            Some(p) if depth < local.len() => get(p, local, parent, world, depth + 1) * local[i],
            _ => local[i],
        };
        world[i] = Some(m);
        m
    }
    (0..nodes.len())
        .map(|i| get(i, &local, parent, &mut world, 0))
        .collect()
}

/// The rotation part of a transform that may carry scale.
fn rotation_of(m: &Matrix4<f64>) -> UnitQuaternion<f64> {
    let mut r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    for mut c in r.column_iter_mut() {
        let n = c.norm();
        if n > 1e-12 {
            c /= n;
        }
    }
    // `Rotation3::from_matrix` iterates until machine precision, which some inputs never
    // reach; bound it.
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_eps(
        &r,
        1e-12,
        100,
        Rotation3::identity(),
    ))
}

/// Joints ordered so that parents come first.
fn depth_order(parent: &[Option<usize>]) -> Vec<usize> {
    let mut depth = vec![0usize; parent.len()];
    for (j, d) in depth.iter_mut().enumerate() {
        let mut cur = parent[j];
        while let Some(p) = cur {
            *d += 1;
            if *d > parent.len() {
                break;
            }
            cur = parent[p];
        }
    }
    let mut order: Vec<usize> = (0..parent.len()).collect();
    order.sort_by_key(|&j| depth[j]);
    order
}

fn main_child(
    j: usize,
    away: &[usize],
    sides: &[Option<crate::side::Side>],
    subtree: &[usize],
    heads: &[Point3<f64>],
    frames: &[UnitQuaternion<f64>],
) -> Option<usize> {
    match away {
        [] => None,
        [only] => Some(*only),
        _ => {
            if let Some(c) = tree::continuation(j, away, sides, subtree) {
                return Some(c);
            }
            let y = frames[j] * Vector3::y();
            away.iter().copied().max_by(|&a, &b| {
                let da = (heads[a] - heads[j]).normalize().dot(&y);
                let db = (heads[b] - heads[j]).normalize().dot(&y);
                da.total_cmp(&db)
            })
        }
    }
}
