//! Synthetic creatures of any size, for benchmarks and scale tests: a trunk with paired limbs
//! (named with `.L`/`.R`), limbs ending in fingers, fingers splitting further, and a tail, grown
//! from a seed so every run builds the same armature.

use std::path::Path;

use nalgebra::{Point3, UnitQuaternion, Vector3};

use super::{Armature, BoneSpec, Motion, blender_bone_frame, blender_to_armature};

/// A deterministic creature with exactly `bones` bones (at least 1).
pub fn creature(bones: usize, seed: u64) -> Armature {
    let mut rng = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = move |k: u64| {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng >> 33) % k.max(1)
    };
    let mut specs: Vec<BoneSpec> = Vec::with_capacity(bones);
    let to_arm = blender_to_armature();
    let push =
        |specs: &mut Vec<BoneSpec>, name: String, parent: Option<usize>, dir: Vector3<f64>| {
            let head = parent.map_or(Point3::origin(), |p: usize| specs[p].tail);
            let tail = head + to_arm * dir;
            specs.push(BoneSpec {
                name,
                parent: parent.map(|p| specs[p].name.clone()),
                head,
                tail,
                rest: to_arm * blender_bone_frame(&dir, 0.0) * UnitQuaternion::identity(),
                motion: Motion::free(),
                euler: None,
                line: None,
            });
            specs.len() - 1
        };
    // Trunk of about a tenth of the bones, at least one.
    let trunk_len = (bones / 10).clamp(1, 40);
    let mut trunk = Vec::new();
    for k in 0..trunk_len.min(bones) {
        let parent = trunk.last().copied();
        trunk.push(push(
            &mut specs,
            format!("spine.{k:03}"),
            parent,
            Vector3::new(0.0, -0.1, 0.02),
        ));
    }
    // Limbs in pairs along the trunk, then fingers, until the count is reached.
    let mut limb = 0;
    while specs.len() < bones {
        let at = trunk[next(trunk.len() as u64) as usize];
        let len = 2 + next(4) as usize;
        let sides: &[(&str, f64)] = if specs.len() + 2 * len <= bones {
            &[("L", 1.0), ("R", -1.0)]
        } else {
            &[("C", 0.0)]
        };
        for &(side, sx) in sides {
            let mut parent = at;
            for k in 0..len {
                if specs.len() >= bones {
                    break;
                }
                let name = if side == "C" {
                    format!("tail{limb}.{k:03}")
                } else {
                    format!("limb{limb}.{k:03}.{side}")
                };
                let dir = Vector3::new(0.08 * sx, 0.0, -0.05);
                parent = push(&mut specs, name, Some(parent), dir);
            }
            // A few fingers at the end of the limb.
            for f in 0..next(4) {
                for k in 0..(1 + next(3)) {
                    if specs.len() >= bones {
                        break;
                    }
                    let name = if side == "C" {
                        format!("tail{limb}.f{f}.{k}")
                    } else {
                        format!("limb{limb}.f{f}.{k}.{side}")
                    };
                    let dir = Vector3::new(0.02 * sx, 0.005 * f as f64, -0.02);
                    let p = if k == 0 { parent } else { specs.len() - 1 };
                    push(&mut specs, name, Some(p), dir);
                }
            }
        }
        limb += 1;
    }
    Armature::from_specs(
        format!("creature{bones}"),
        Path::new("synthetic"),
        specs,
        Vec::new(),
    )
    .expect("a synthetic creature is a valid armature")
}

/// Shapes of armature file for scale tests: the worst cases for a loader that walks parents.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// One chain, listed leaf first (every parent comes after its child).
    Chain,
    /// One root and every other bone its child.
    Flat,
    /// A spine of every even bone, each with one leaf (the odd bone after it): a trunk of
    /// n/2 bones with n/2 one-bone limbs along it, listed leaf first.
    Comb,
}

impl Shape {
    /// Bone `k`'s parent in this shape.
    fn parent(self, k: usize) -> Option<usize> {
        match (self, k) {
            (_, 0) => None,
            (Shape::Chain, _) => Some(k - 1),
            (Shape::Flat, _) => Some(0),
            (Shape::Comb, _) if k % 2 == 1 => Some(k - 1),
            (Shape::Comb, _) => Some(k - 2),
        }
    }
}

/// A TOML armature file of `bones` bones in `shape`.
pub fn toml_file(bones: usize, shape: Shape) -> String {
    use std::fmt::Write;
    let mut out = String::with_capacity(bones * 64);
    out.push_str("[armature]\nname = \"scale\"\n");
    for k in (0..bones).rev() {
        let _ = write!(out, "\n[[armature.bone]]\nname = \"b{k}\"\n");
        match shape.parent(k) {
            None => out.push_str("head = [0.0, 0.0, 0.0]\n"),
            Some(p) => {
                let _ = writeln!(out, "parent = \"b{p}\"");
            }
        }
        out.push_str("length = 0.01\ndirection = [0.0, 0.0, 1.0]\n");
    }
    out
}

/// A glTF file (JSON, no buffers) whose one skin holds `bones` joint nodes in `shape`, the
/// nodes listed leaf first.
pub fn gltf_file(bones: usize, shape: Shape) -> String {
    use std::fmt::Write;
    let mut out = String::with_capacity(bones * 48);
    out.push_str("{\"asset\":{\"version\":\"2.0\"},\"nodes\":[");
    // Node i is bone bones-1-i: the root is the last node.
    for i in 0..bones {
        let k = bones - 1 - i;
        if i > 0 {
            out.push(',');
        }
        let _ = write!(out, "{{\"name\":\"b{k}\",\"translation\":[0,0.01,0]");
        // Node i is bone bones-1-i, so bone c is node bones-1-c.
        let children: Vec<usize> = match shape {
            Shape::Flat if k == 0 => (1..bones).collect(),
            Shape::Flat => Vec::new(),
            _ => [k + 1, k + 2]
                .into_iter()
                .filter(|&c| c < bones && shape.parent(c) == Some(k))
                .collect(),
        };
        for (n, c) in children.iter().enumerate() {
            out.push_str(if n == 0 { ",\"children\":[" } else { "," });
            let _ = write!(out, "{}", bones - 1 - c);
        }
        if !children.is_empty() {
            out.push(']');
        }
        out.push('}');
    }
    out.push_str("],\"skins\":[{\"joints\":[");
    for i in 0..bones {
        if i > 0 {
            out.push(',');
        }
        let _ = write!(out, "{i}");
    }
    let _ = write!(
        out,
        "]}}],\"scenes\":[{{\"nodes\":[{}]}}],\"scene\":0}}",
        bones - 1
    );
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn exact_sizes_and_deterministic() {
        for n in [1, 2, 10, 100, 2000] {
            let a = super::creature(n, 7);
            assert_eq!(a.bones.len(), n);
            let b = super::creature(n, 7);
            assert!(
                a.bones
                    .iter()
                    .zip(&b.bones)
                    .all(|(x, y)| x.name == y.name && x.parent == y.parent)
            );
        }
    }

    #[test]
    fn files_of_every_shape_load_with_their_bone_count() {
        for shape in [super::Shape::Chain, super::Shape::Flat, super::Shape::Comb] {
            let dir = std::env::temp_dir()
                .join(format!("rigmap-synthetic-{}-{shape:?}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            let toml = dir.join("a.toml");
            std::fs::write(&toml, super::toml_file(50, shape)).unwrap();
            let gltf = dir.join("a.gltf");
            std::fs::write(&gltf, super::gltf_file(50, shape)).unwrap();
            for path in [toml, gltf] {
                let a =
                    crate::armature::Armature::load(&path, None).unwrap_or_else(|e| panic!("{e}"));
                assert_eq!(a.bones.len(), 50, "{}", path.display());
                let roots = a.bones.iter().filter(|b| b.parent.is_none()).count();
                assert_eq!(roots, 1, "{shape:?}");
                let deepest = (0..a.bones.len())
                    .map(|mut i| {
                        let mut d = 0;
                        while let Some(p) = a.bones[i].parent {
                            i = p;
                            d += 1;
                        }
                        d
                    })
                    .max();
                let expected = match shape {
                    super::Shape::Chain => 49,
                    super::Shape::Flat => 1,
                    // The last spine bone is b48, 24 below the root; its leaf b49 one more.
                    super::Shape::Comb => 25,
                };
                assert_eq!(deepest, Some(expected), "{shape:?}");
            }
            std::fs::remove_dir_all(dir).ok();
        }
    }
}
