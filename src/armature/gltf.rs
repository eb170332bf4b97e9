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
//! - Which joints carry weight, where the skinned meshes can be read (`weighted_joints`).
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

use super::{Armature, ArmatureError, BoneSpec, Location, Motion};
use crate::rotation::align_y;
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
    let (root, bin) =
        parse(&bytes).map_err(|e| invalid(format!("not a valid glTF 2.0 file: {e}")))?;
    drop(bytes);
    let node_tree = NodeTree::of(&root).map_err(|e| invalid(e.to_string()))?;
    let mut notes = Vec::new();
    if !root.meshes.is_empty() {
        // Meshes are read only for their weights (and leniently): Draco, meshopt or unknown
        // extensions cannot stop a skeleton.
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
    let weighted = weighted_joints(
        &root,
        skin,
        joints.len(),
        bin.as_deref(),
        path.parent().unwrap_or(Path::new(".")),
    );
    drop(bin);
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
    // Which bones carry weight, by name: the armature puts its bones in an order of its own.
    let weighted: Option<std::collections::HashMap<String, bool>> =
        weighted.map(|w| names.iter().cloned().zip(w).collect());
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
    let mut arm = Armature::from_specs(name, path, specs, notes)?;
    arm.weighted = weighted.map(|w| {
        arm.bones
            .iter()
            .map(|b| w.get(&b.name).copied().unwrap_or(false))
            .collect()
    });
    Ok(arm)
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
/// children, rest transforms), skins, animation targets, which extensions meshes use, and
/// (as loose JSON, for [`weighted_joints`]) meshes, accessors, buffer views and buffers.
/// Everything else (materials, textures, ...) is skipped unread, so files whose meshes rigmap
/// could not decode (Draco, meshopt) load, and so do files that the `gltf` crate's validation
/// would panic on (it indexes accessors before checking them). rigmap
/// checks the indices it follows itself, in [`NodeTree::of`] and the skin's joints. The
/// document is also far smaller than `gltf_json::Root`: at 10⁶ nodes, hundreds of megabytes.
#[derive(Debug, Default, Deserialize)]
#[serde(default, rename_all = "camelCase")]
struct Document {
    nodes: Vec<Node>,
    skins: Vec<Skin>,
    animations: Vec<Animation>,
    /// Meshes, accessors, buffer views and buffers are read leniently, as JSON values: they
    /// only tell which joints carry weight ([`weighted_joints`]), and a malformed one makes
    /// that unknown, never the file unreadable.
    meshes: Vec<serde_json::Value>,
    accessors: Vec<serde_json::Value>,
    buffer_views: Vec<serde_json::Value>,
    buffers: Vec<serde_json::Value>,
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
    mesh: Option<u32>,
    skin: Option<u32>,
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
/// container), with the `.glb`'s binary chunk. serde_json bounds the nesting of the JSON (128
/// levels).
fn parse(bytes: &[u8]) -> Result<(Document, Option<Vec<u8>>), String> {
    if bytes.starts_with(b"glTF") {
        // The `gltf` crate takes the header's own 12 bytes off the length the header gives
        // without checking it: a shorter length is refused here first.
        if let Some(length) = bytes.get(8..12)
            && let length = u32::from_le_bytes([length[0], length[1], length[2], length[3]])
            && length < 12
        {
            return Err(format!(
                "its header gives a length of {length} bytes, less than the header's own 12"
            ));
        }
        let glb = gltf::binary::Glb::from_slice(bytes).map_err(|e| e.to_string())?;
        let doc = serde_json::from_slice(&glb.json).map_err(|e| e.to_string())?;
        Ok((doc, glb.bin.map(|b| b.into_owned())))
    } else {
        Ok((
            serde_json::from_slice(bytes).map_err(|e| e.to_string())?,
            None,
        ))
    }
}

/// Which joints of skin `skin` carry weight: per joint, whether some vertex of a skinned mesh
/// (by this skin or another over the same joint nodes) weighs on it (`JOINTS_n` with a
/// `WEIGHTS_n` above zero). `None` where rigmap cannot
/// tell: no mesh uses the skin, or one of them is compressed (Draco, meshopt), sparse, kept in
/// an embedded data URI, or out of its buffer's bounds.
fn weighted_joints(
    doc: &Document,
    skin: usize,
    joints: usize,
    bin: Option<&[u8]>,
    dir: &Path,
) -> Option<Vec<bool>> {
    use serde_json::Value;
    let index = |v: &Value, key: &str| v.get(key).and_then(Value::as_u64).map(|x| x as usize);
    // Every skinned mesh counts, whichever skin it uses: files often give each body part a
    // skin of its own over the same joints.
    let skinned: Vec<(&[u32], &Value)> = doc
        .nodes
        .iter()
        .filter_map(|n| {
            let skin = doc.skins.get(n.skin? as usize)?;
            Some((skin.joints.as_slice(), doc.meshes.get(n.mesh? as usize)?))
        })
        .collect();
    if skinned.is_empty() {
        return None;
    }
    // The buffers: the .glb's binary chunk, or files beside the .gltf.
    let files: Vec<Option<Vec<u8>>> = (0..doc.buffers.len())
        .map(
            |b| match doc.buffers[b].get("uri").and_then(Value::as_str) {
                None if b == 0 => bin.map(<[u8]>::to_vec),
                Some(uri) if !uri.starts_with("data:") && !uri.contains("://") => {
                    std::fs::read(dir.join(uri)).ok()
                }
                _ => None,
            },
        )
        .collect();
    // One accessor's VEC4 elements, four numbers each.
    let read = |a: usize| -> Option<Vec<[f64; 4]>> {
        let acc = doc.accessors.get(a)?;
        if acc.get("sparse").is_some() || acc.get("type").and_then(Value::as_str) != Some("VEC4") {
            return None;
        }
        let count = index(acc, "count")?;
        let normalized = acc
            .get("normalized")
            .and_then(Value::as_bool)
            .unwrap_or(false);
        let size = match index(acc, "componentType")? {
            5121 => 1,
            5123 => 2,
            5126 => 4,
            _ => return None,
        };
        let view = doc.buffer_views.get(index(acc, "bufferView")?)?;
        let data = files.get(index(view, "buffer")?)?.as_deref()?;
        let view_start = index(view, "byteOffset").unwrap_or(0);
        let view_len = index(view, "byteLength")?;
        let stride = index(view, "byteStride").unwrap_or(4 * size).max(4 * size);
        let first = index(acc, "byteOffset").unwrap_or(0);
        let span = match count {
            0 => 0,
            _ => first.checked_add((count - 1).checked_mul(stride)?)? + 4 * size,
        };
        if span > view_len || view_start.checked_add(view_len)? > data.len() {
            return None;
        }
        let value = |at: usize| -> f64 {
            let b = &data[at..at + size];
            let raw = match size {
                1 => f64::from(b[0]),
                2 => f64::from(u16::from_le_bytes([b[0], b[1]])),
                _ => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            };
            match (size, normalized) {
                (1, true) => raw / 255.0,
                (2, true) => raw / 65535.0,
                _ => raw,
            }
        };
        Some(
            (0..count)
                .map(|i| {
                    let at = view_start + first + i * stride;
                    [0, 1, 2, 3].map(|c| value(at + c * size))
                })
                .collect(),
        )
    };
    let mut weighted_node = vec![false; doc.nodes.len()];
    let mut any = false;
    for (skin_joints, mesh) in skinned {
        for prim in mesh.get("primitives").and_then(Value::as_array)? {
            if prim.get("extensions").is_some() {
                // Draco, meshopt or another encoding: the attributes may not be what they say.
                return None;
            }
            let attributes = prim.get("attributes")?;
            for set in 0.. {
                let (Some(j), Some(w)) = (
                    index(attributes, &format!("JOINTS_{set}")),
                    index(attributes, &format!("WEIGHTS_{set}")),
                ) else {
                    break;
                };
                for (js, ws) in read(j)?.iter().zip(read(w)?) {
                    for c in 0..4 {
                        let node = skin_joints.get(js[c] as usize).map(|&n| n as usize);
                        if let Some(slot) = node.and_then(|n| weighted_node.get_mut(n))
                            && ws[c] > 0.0
                        {
                            *slot = true;
                        }
                    }
                }
                any = true;
            }
        }
    }
    let ours = &doc.skins.get(skin)?.joints;
    debug_assert_eq!(ours.len(), joints);
    any.then(|| {
        ours.iter()
            .map(|&n| weighted_node.get(n as usize).copied().unwrap_or(false))
            .collect()
    })
}

/// The node hierarchy, checked: every child index names a node, no node has two parents, and
/// there is no cycle. `order` lists every node parents first.
struct NodeTree {
    parent: Vec<Option<usize>>,
    order: Vec<usize>,
}

/// What is wrong with a node hierarchy.
#[derive(Debug, thiserror::Error)]
enum NodeTreeError {
    #[error("nodes[{node}].children[{k}] = {child}: there are only {count} nodes")]
    NoSuchNode {
        node: usize,
        k: usize,
        child: usize,
        count: usize,
    },
    #[error(
        "nodes[{node}].children[{k}] = {child}: node {child} is already a child of node {first}"
    )]
    TwoParents {
        node: usize,
        k: usize,
        child: usize,
        first: usize,
    },
    #[error("node {0} is its own ancestor: the node tree has a cycle")]
    Cycle(usize),
}

impl NodeTree {
    fn of(root: &Document) -> Result<NodeTree, NodeTreeError> {
        let n = root.nodes.len();
        let mut parent: Vec<Option<usize>> = vec![None; n];
        for (i, node) in root.nodes.iter().enumerate() {
            for (k, &c) in node.children.iter().enumerate() {
                let c = c as usize;
                if c >= n {
                    return Err(NodeTreeError::NoSuchNode {
                        node: i,
                        k,
                        child: c,
                        count: n,
                    });
                }
                if let Some(first) = parent[c] {
                    return Err(NodeTreeError::TwoParents {
                        node: i,
                        k,
                        child: c,
                        first,
                    });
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
            return Err(NodeTreeError::Cycle(stuck));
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
