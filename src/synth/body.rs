//! A skinned glTF body: its armature (rigmap's own loader), its triangles, and linear blend
//! skinning from a retargeted pose.
//!
//! Vertices are read in the skin's bind space (glTF's rule: a skinned mesh's own node transform
//! is ignored). A joint's skinning matrix takes a vertex from bind space to the joint's rest
//! (its node's rest transform times its inverse bind matrix), then from the bone's rest frame
//! to its posed frame: `P · R⁻¹ · N · IBM`, with `R` and `P` the bone's rest and posed frames in
//! armature space (glTF's own axes: +Y up, facing +Z).

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix4, Point3, Translation3, UnitQuaternion, Vector3};

use crate::armature::Armature;
use crate::retarget::Pose;

/// Why a body could not be read.
#[derive(Debug, thiserror::Error)]
pub enum BodyError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {why}", path.display())]
    Invalid { path: PathBuf, why: String },
    #[error(transparent)]
    Armature(#[from] crate::armature::ArmatureError),
}

pub struct Body {
    pub armature: Armature,
    pub path: PathBuf,
    /// Bind-space positions, metres.
    positions: Vec<Point3<f64>>,
    /// Per vertex, up to four (skin joint, weight): indices into `joints`.
    influences: Vec<[(u32, f32); 4]>,
    pub triangles: Vec<[u32; 3]>,
    /// Every joint of every skin over the armature's bones: its armature bone, and the matrix
    /// from its skin's bind space to the bone's rest frame, `R⁻¹ · N · IBM`.
    joints: Vec<(usize, Matrix4<f64>)>,
    /// Per vertex, the armature bone with the largest weight.
    pub dominant: Vec<u32>,
    /// The lowest point of the body at rest (its soles), armature space.
    pub floor_y: f64,
    /// Its height at rest.
    pub height_m: f64,
}

fn world_matrices(doc: &gltf::Document) -> Vec<Matrix4<f64>> {
    let n = doc.nodes().count();
    let mut world = vec![Matrix4::identity(); n];
    let mut stack: Vec<(gltf::Node<'_>, Matrix4<f64>)> = Vec::new();
    let mut is_child = vec![false; n];
    for node in doc.nodes() {
        for c in node.children() {
            is_child[c.index()] = true;
        }
    }
    for node in doc.nodes().filter(|n| !is_child[n.index()]) {
        stack.push((node, Matrix4::identity()));
    }
    while let Some((node, parent)) = stack.pop() {
        let local = Matrix4::from(node.transform().matrix()).cast::<f64>();
        let w = parent * local;
        world[node.index()] = w;
        for c in node.children() {
            stack.push((c, w));
        }
    }
    world
}

impl Body {
    pub fn load(path: &Path) -> Result<Body, BodyError> {
        let bytes = std::fs::read(path).map_err(|source| BodyError::Io {
            path: path.into(),
            source,
        })?;
        let invalid = |why: String| BodyError::Invalid {
            path: path.into(),
            why,
        };
        let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| invalid(format!("glTF: {e}")))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let mut buffers: Vec<Vec<u8>> = Vec::new();
        for b in gltf.document.buffers() {
            buffers.push(match b.source() {
                gltf::buffer::Source::Bin => gltf
                    .blob
                    .clone()
                    .ok_or_else(|| invalid("a binary buffer without the GLB's BIN chunk".into()))?,
                gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                    return Err(invalid(
                        "embedded data: URIs are not read; export a .glb".into(),
                    ));
                }
                gltf::buffer::Source::Uri(uri) => {
                    let p = base.join(uri);
                    std::fs::read(&p).map_err(|source| BodyError::Io { path: p, source })?
                }
            });
        }
        let doc = &gltf.document;
        // The skin with the most joints, the first of those (as the armature loader picks).
        let skin = doc
            .skins()
            .fold(None, |best: Option<gltf::Skin<'_>>, s| match best {
                Some(b) if b.joints().count() >= s.joints().count() => Some(b),
                _ => Some(s),
            })
            .ok_or_else(|| invalid("no skin: a body must be a skinned mesh".into()))?;
        let armature = Armature::load(path, skin.name())?;
        let world = world_matrices(doc);
        let get = |b: gltf::Buffer<'_>| buffers.get(b.index()).map(|v| v.as_slice());
        // Every skin whose joints are the armature's bones (by the names the armature loader
        // gives) moves its meshes with them: exporters often give each part of a body (the
        // legs, the head) a skin of its own over the same joints.
        let mut joints: Vec<(usize, Matrix4<f64>)> = Vec::new();
        // Per skin, its joints' indices into `joints` (`None`: not a bone of the armature).
        let mut skin_joints: Vec<Vec<Option<u32>>> = Vec::new();
        for s in doc.skins() {
            let ibms: Vec<Matrix4<f64>> = match s.reader(get).read_inverse_bind_matrices() {
                Some(m) => m.map(|m| Matrix4::from(m).cast::<f64>()).collect(),
                None => s
                    .joints()
                    .map(|j| {
                        world[j.index()]
                            .try_inverse()
                            .unwrap_or_else(Matrix4::identity)
                    })
                    .collect(),
            };
            let mut of = Vec::new();
            for (k, joint) in s.joints().enumerate() {
                let name = match joint.name() {
                    Some(n) if !n.is_empty() => n.to_string(),
                    _ => format!("joint{}", joint.index()),
                };
                of.push(armature.bone_index(&name).map(|b| {
                    let bone = &armature.bones[b];
                    let rest =
                        Isometry3::from_parts(Translation3::from(bone.head.coords), bone.rest);
                    joints.push((
                        b,
                        rest.inverse().to_homogeneous()
                            * world[joint.index()]
                            * ibms.get(k).copied().unwrap_or_else(Matrix4::identity),
                    ));
                    (joints.len() - 1) as u32
                }));
            }
            skin_joints.push(of);
        }
        let mut positions = Vec::new();
        let mut influences = Vec::new();
        let mut triangles = Vec::new();
        for node in doc.nodes() {
            let (Some(mesh), Some(s)) = (node.mesh(), node.skin()) else {
                continue;
            };
            let bone_of = &skin_joints[s.index()];
            if bone_of.iter().all(Option::is_none) {
                continue;
            }
            for prim in mesh.primitives() {
                if prim.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let r = prim.reader(get);
                let (Some(pos), Some(joints), Some(weights)) =
                    (r.read_positions(), r.read_joints(0), r.read_weights(0))
                else {
                    continue;
                };
                let first = positions.len() as u32;
                positions.extend(pos.map(|p| Point3::new(p[0], p[1], p[2]).cast::<f64>()));
                let count = positions.len() - first as usize;
                let joints: Vec<[u16; 4]> = joints.into_u16().collect();
                let weights: Vec<[f32; 4]> = weights.into_f32().collect();
                if joints.len() != count || weights.len() != count {
                    return Err(invalid(format!(
                        "mesh {:?}: {} positions but {} joints and {} weights",
                        mesh.name().unwrap_or(""),
                        count,
                        joints.len(),
                        weights.len()
                    )));
                }
                for (j, w) in joints.iter().zip(&weights) {
                    let mut inf = [(0u32, 0f32); 4];
                    let total: f32 = w.iter().sum();
                    for k in 0..4 {
                        let joint = bone_of.get(usize::from(j[k])).copied().flatten();
                        if let Some(b) = joint.filter(|_| total > 0.0) {
                            inf[k] = (b, w[k] / total);
                        }
                    }
                    influences.push(inf);
                }
                match r.read_indices() {
                    Some(ix) => {
                        let ix: Vec<u32> = ix.into_u32().collect();
                        for t in ix.chunks_exact(3) {
                            if t.iter().all(|&i| (i as usize) < count) {
                                triangles.push([first + t[0], first + t[1], first + t[2]]);
                            }
                        }
                    }
                    None => {
                        for t in (0..count as u32).collect::<Vec<_>>().chunks_exact(3) {
                            triangles.push([first + t[0], first + t[1], first + t[2]]);
                        }
                    }
                }
            }
        }
        if triangles.is_empty() {
            return Err(invalid(
                "no skinned triangles with JOINTS_0 and WEIGHTS_0 on the skin".into(),
            ));
        }
        let dominant = influences
            .iter()
            .map(|inf| {
                inf.iter()
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .map_or(0, |x| joints[x.0 as usize].0 as u32)
            })
            .collect();
        let mut body = Body {
            armature,
            path: path.into(),
            positions,
            influences,
            triangles,
            joints,
            dominant,
            floor_y: 0.0,
            height_m: 0.0,
        };
        body.measure();
        Ok(body)
    }

    /// Its soles and its height, at rest.
    fn measure(&mut self) {
        let mut rest = Vec::new();
        self.skin_rest(&mut rest);
        let (lo, hi) = rest
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.y), hi.max(p.y))
            });
        self.floor_y = lo;
        self.height_m = hi - lo;
    }

    /// Reshapes the body at rest, for training on bodies no rig has: each bone `length[i]`
    /// times as long (what hangs from it moved with it), the skin it carries `girth[i]` times
    /// as far from its axis. A vertex moves as its bones' weights share it: each bone takes the
    /// point of its axis nearest the vertex along with the bone, and scales the vertex's
    /// distance from it. The bind space becomes the rest pose: poses skin the new shape.
    pub fn reshape(&mut self, length: &[f64], girth: &[f64]) {
        let n = self.armature.bones.len();
        let factor = |v: &[f64], i: usize| v.get(i).copied().filter(|f| f.is_finite() && *f > 0.0);
        let mut rest = Vec::new();
        self.skin_rest(&mut rest);
        let old: Vec<(Point3<f64>, Point3<f64>)> = self
            .armature
            .bones
            .iter()
            .map(|b| (b.head, b.tail))
            .collect();
        let mut new: Vec<(Point3<f64>, Point3<f64>)> = Vec::with_capacity(n);
        for (i, b) in self.armature.bones.iter().enumerate() {
            let head = match b.parent {
                Some(p) => new[p].0 + (old[i].0 - old[p].0) * factor(length, p).unwrap_or(1.0),
                None => old[i].0,
            };
            let tail = head + (old[i].1 - old[i].0) * factor(length, i).unwrap_or(1.0);
            new.push((head, tail));
        }
        for (p, (v, inf)) in self
            .positions
            .iter_mut()
            .zip(rest.iter().zip(&self.influences))
        {
            let (mut sum, mut total) = (Vector3::zeros(), 0.0);
            for &(j, w) in inf.iter().filter(|x| x.1 > 0.0) {
                let b = self.joints[j as usize].0;
                let ((h, t), (h2, t2)) = (old[b], new[b]);
                let axis = t - h;
                let along = if axis.norm_squared() > 1e-12 {
                    ((v - h).dot(&axis) / axis.norm_squared()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (at, at2) = (h + axis * along, h2 + (t2 - h2) * along);
                let moved = at2 + (v - at) * factor(girth, b).unwrap_or(1.0);
                sum += moved.coords * f64::from(w);
                total += f64::from(w);
            }
            *p = if total > 0.0 {
                Point3::from(sum / total)
            } else {
                *v
            };
        }
        for (b, (head, tail)) in self.armature.bones.iter_mut().zip(&new) {
            b.head = *head;
            b.tail = *tail;
        }
        for (b, m) in &mut self.joints {
            let bone = &self.armature.bones[*b];
            let at = Isometry3::from_parts(Translation3::from(bone.head.coords), bone.rest);
            *m = at.inverse().to_homogeneous();
        }
        self.measure();
    }

    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// The vertices at the armature's rest pose.
    pub fn skin_rest(&self, out: &mut Vec<Point3<f64>>) {
        let rest: Vec<Isometry3<f64>> = self
            .armature
            .bones
            .iter()
            .map(|b| Isometry3::from_parts(Translation3::from(b.head.coords), b.rest))
            .collect();
        self.skin_frames(&rest, out);
    }

    /// The vertices posed, in armature space, moved by `offset`.
    pub fn skin(&self, pose: &Pose, out: &mut Vec<Point3<f64>>, frames: &mut Vec<Isometry3<f64>>) {
        posed_frames(&self.armature, pose, frames);
        self.skin_frames(frames, out);
    }

    fn skin_frames(&self, frames: &[Isometry3<f64>], out: &mut Vec<Point3<f64>>) {
        let skinning: Vec<Matrix4<f64>> = self
            .joints
            .iter()
            .map(|(b, m)| frames[*b].to_homogeneous() * m)
            .collect();
        out.clear();
        for (p, inf) in self.positions.iter().zip(&self.influences) {
            let h = p.to_homogeneous();
            let mut acc = nalgebra::Vector4::zeros();
            let mut total = 0.0;
            for &(b, w) in inf {
                if w > 0.0 {
                    acc += skinning[b as usize] * h * f64::from(w);
                    total += f64::from(w);
                }
            }
            out.push(if total > 0.0 {
                Point3::from(acc.xyz() / total)
            } else {
                *p
            });
        }
    }
}

/// Each bone's posed frame in armature space, parents first: `W = W_parent · (R_parent⁻¹ · R)
/// · L`, with `L` the pose's rotation from rest in the bone's own frame; the head where the
/// pose put it.
pub fn posed_frames(armature: &Armature, pose: &Pose, out: &mut Vec<Isometry3<f64>>) {
    out.clear();
    let mut world: Vec<UnitQuaternion<f64>> = Vec::with_capacity(armature.bones.len());
    for (i, b) in armature.bones.iter().enumerate() {
        let local = pose.bones[i].rotation;
        let w = match b.parent {
            Some(p) => world[p] * (armature.bones[p].rest.inverse() * b.rest) * local,
            None => b.rest * local,
        };
        world.push(w);
        out.push(Isometry3::from_parts(
            Translation3::from(pose.bones[i].head.coords),
            w,
        ));
    }
}
