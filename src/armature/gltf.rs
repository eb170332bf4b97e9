//! The glTF 2.0 loader (`.gltf` and `.glb`, what Blender exports): the joints of one skin
//! become the bones, their node tree the bone tree, their rest transforms the rest pose.
//!
//! - The skin: the one named by `skin`, or else the one with the most joints, the first of
//!   those (noted when there are several: a body and a prop, a character's LODs).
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

use nalgebra::{Matrix3, Matrix4, Point3, Rotation3, UnitQuaternion, Vector3};
use serde::Deserialize;

use super::{Armature, ArmatureError, BoneSpec, Location, Motion, align_y};
use crate::side::side_from_name;
use crate::tree;

/// Loads the armature of a glTF file.
pub fn load(path: &Path, skin_name: Option<&str>) -> Result<Armature, ArmatureError> {
    let bytes = std::fs::read(path).map_err(|source| ArmatureError::Io {
        path: path.into(),
        source,
    })?;
    let invalid = |message: String| ArmatureError::Parse {
        at: Location::new(path, None),
        message,
    };
    let root = parse(&bytes).map_err(|e| invalid(format!("not a valid glTF 2.0 file: {e}")))?;
    let node_tree = NodeTree::of(&root).map_err(invalid)?;
    let mut notes = Vec::new();
    if !root.meshes.is_empty() {
        // Meshes are never read: Draco, meshopt or unknown extensions cannot stop a skeleton.
        let compressed: Vec<&str> = root
            .extensions_required
            .iter()
            .chain(&root.extensions_used)
            .map(String::as_str)
            .filter(|e| MESH_EXTENSIONS.contains(e))
            .collect();
        if let Some(e) = compressed.first() {
            notes.push(format!(
                "{}: meshes use {e}; rigmap reads only the skeleton, so they were not decoded",
                path.display()
            ));
        }
    }
    let skins = &root.skins;
    let label = |i: usize| skin_label(&root.skins[i], i);
    let skin = match skin_name {
        Some(name) => (0..skins.len())
            .find(|&i| skins[i].name.as_deref() == Some(name))
            .ok_or_else(|| ArmatureError::SkinNotFound {
                path: path.into(),
                name: name.into(),
                available: (0..skins.len()).map(label).collect(),
            })?,
        None => {
            if skins.is_empty() {
                return Err(ArmatureError::NoSkin { path: path.into() });
            }
            // The largest skin is the body (the others a prop's, a level of detail's); the
            // first of equals.
            let largest = (0..skins.len())
                .rev()
                .max_by_key(|&i| skins[i].joints.len())
                .expect("skins is not empty");
            if skins.len() > 1 {
                notes.push(format!(
                    "{}: the file has {} skins ({}); using {:?}, the one with the most joints ({}; choose with armature.skin)",
                    path.display(),
                    skins.len(),
                    (0..skins.len())
                        .map(|i| format!("{:?}", label(i)))
                        .collect::<Vec<_>>()
                        .join(", "),
                    label(largest),
                    skins[largest].joints.len()
                ));
            }
            largest
        }
    };
    let mut root = root;
    let node_count = root.nodes.len();
    let mut joint_of = vec![None; node_count];
    let mut joints: Vec<usize> = Vec::with_capacity(root.skins[skin].joints.len());
    for (k, &j) in root.skins[skin].joints.iter().enumerate() {
        let node = j as usize;
        if node >= node_count {
            return Err(invalid(format!(
                "skins[{skin}].joints[{k}] = {node}: there are only {node_count} nodes"
            )));
        }
        if joint_of[node].is_some() {
            return Err(invalid(format!(
                "skins[{skin}].joints[{k}] = {node}: the node is listed twice"
            )));
        }
        joint_of[node] = Some(joints.len());
        joints.push(node);
    }
    if joints.is_empty() {
        return Err(ArmatureError::Empty { path: path.into() });
    }
    let world = node_tree.world_matrices(&root);
    // Parent bone: the nearest ancestor node that is a joint, found parents first in one pass.
    let mut nearest_joint: Vec<Option<usize>> = vec![None; node_count];
    for &n in &node_tree.order {
        nearest_joint[n] = node_tree.parent[n].and_then(|p| joint_of[p].or(nearest_joint[p]));
    }
    let parent: Vec<Option<usize>> = joints.iter().map(|&node| nearest_joint[node]).collect();
    let names: Vec<String> = joints
        .iter()
        .map(|&node| match root.nodes[node].name.take() {
            Some(name) if !name.is_empty() => name,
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
    for &j in tree::post_order(&parent, &children).iter().rev() {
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

    let mut translated = vec![false; joints.len()];
    for c in root.animations.iter().flat_map(|a| &a.channels) {
        if c.target.path == "translation"
            && let Some(Some(j)) = c.target.node.and_then(|n| joint_of.get(n as usize))
        {
            translated[*j] = true;
        }
    }

    // Everything else read from the file goes before the bones are built: at 10⁶ nodes the
    // document and the world matrices are hundreds of megabytes.
    let skin_name = root.skins[skin].name.take();
    drop(root);
    drop(world);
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
    drop((names, heads, frames, tails, children, subtree, translated));
    let name = skin_name
        .as_deref()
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
fn skin_label(skin: &Skin, index: usize) -> String {
    match &skin.name {
        Some(n) => n.clone(),
        None => format!("#{index}"),
    }
}

/// Mesh extensions a skeleton does not need (and rigmap does not decode).
const MESH_EXTENSIONS: [&str; 3] = [
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
];

/// The parts of a glTF document a skeleton needs, as its JSON has them: nodes (names,
/// children, rest transforms), skins, animation targets, and which extensions meshes use.
/// Everything else (meshes, accessors, buffers, materials, ...) is skipped unread, so files
/// whose meshes rigmap could not decode (Draco, meshopt) load, and so do files that the `gltf`
/// crate's validation would panic on (it indexes accessors before checking them). rigmap
/// checks the indices it follows itself, in [`NodeTree::of`] and the skin's joints. The
/// document is also far smaller than `gltf_json::Root`: at 10⁶ nodes, hundreds of megabytes.
#[derive(Debug, Default, Deserialize)]
#[serde(default, rename_all = "camelCase")]
struct Document {
    nodes: Vec<Node>,
    skins: Vec<Skin>,
    animations: Vec<Animation>,
    meshes: Vec<serde::de::IgnoredAny>,
    extensions_used: Vec<String>,
    extensions_required: Vec<String>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct Node {
    name: Option<String>,
    children: Vec<u32>,
    /// Column-major.
    matrix: Option<[f32; 16]>,
    translation: Option<[f32; 3]>,
    /// x, y, z, w.
    rotation: Option<[f32; 4]>,
    scale: Option<[f32; 3]>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct Skin {
    name: Option<String>,
    joints: Vec<u32>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct Animation {
    channels: Vec<Channel>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct Channel {
    target: Target,
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct Target {
    node: Option<u32>,
    path: String,
}

/// The JSON of a `.gltf`, or the JSON chunk of a `.glb` (the `gltf` crate reads the binary
/// container). serde_json bounds the nesting of the JSON (128 levels).
fn parse(bytes: &[u8]) -> Result<Document, String> {
    if bytes.starts_with(b"glTF") {
        let glb = gltf::binary::Glb::from_slice(bytes).map_err(|e| e.to_string())?;
        serde_json::from_slice(&glb.json).map_err(|e| e.to_string())
    } else {
        serde_json::from_slice(bytes).map_err(|e| e.to_string())
    }
}

/// The node hierarchy, checked: every child index names a node, no node has two parents, and
/// there is no cycle. `order` lists every node parents first.
struct NodeTree {
    parent: Vec<Option<usize>>,
    order: Vec<usize>,
}

impl NodeTree {
    fn of(root: &Document) -> Result<NodeTree, String> {
        let n = root.nodes.len();
        let mut parent: Vec<Option<usize>> = vec![None; n];
        for (i, node) in root.nodes.iter().enumerate() {
            for (k, &c) in node.children.iter().enumerate() {
                let c = c as usize;
                if c >= n {
                    return Err(format!(
                        "nodes[{i}].children[{k}] = {c}: there are only {n} nodes"
                    ));
                }
                if let Some(first) = parent[c] {
                    return Err(format!(
                        "nodes[{i}].children[{k}] = {c}: node {c} is already a child of node {first}"
                    ));
                }
                parent[c] = Some(i);
            }
        }
        // Breadth first from the roots, with an explicit queue: a node never reached sits on a
        // cycle (or under one).
        let mut order: Vec<usize> = (0..n).filter(|&i| parent[i].is_none()).collect();
        let mut next = 0;
        while next < order.len() {
            let i = order[next];
            next += 1;
            order.extend(root.nodes[i].children.iter().map(|&c| c as usize));
        }
        if order.len() < n {
            let mut reached = vec![false; n];
            for &i in &order {
                reached[i] = true;
            }
            let stuck = (0..n).find(|&i| !reached[i]).unwrap_or(0);
            return Err(format!(
                "node {stuck} is its own ancestor: the node tree has a cycle"
            ));
        }
        Ok(NodeTree { parent, order })
    }

    /// Every node's transform in the scene, parents first, with no recursion.
    fn world_matrices(&self, root: &Document) -> Vec<Matrix4<f64>> {
        let mut world = vec![Matrix4::identity(); root.nodes.len()];
        for &i in &self.order {
            let local = local_matrix(&root.nodes[i]);
            world[i] = match self.parent[i] {
                Some(p) => world[p] * local,
                None => local,
            };
        }
        world
    }
}

/// A node's own transform: its `matrix` (column-major), or translation × rotation × scale.
fn local_matrix(node: &Node) -> Matrix4<f64> {
    if let Some(m) = node.matrix {
        return Matrix4::from_fn(|r, c| f64::from(m[4 * c + r]));
    }
    let t = node.translation.unwrap_or([0.0; 3]).map(f64::from);
    let [x, y, z, w] = node.rotation.unwrap_or([0.0, 0.0, 0.0, 1.0]).map(f64::from);
    let q = nalgebra::Quaternion::new(w, x, y, z);
    let r = if q.norm() > 1e-12 {
        UnitQuaternion::from_quaternion(q)
    } else {
        UnitQuaternion::identity()
    };
    let s = node.scale.unwrap_or([1.0; 3]).map(f64::from);
    Matrix4::new_translation(&Vector3::from(t))
        * r.to_homogeneous()
        * Matrix4::new_nonuniform_scaling(&Vector3::from(s))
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
