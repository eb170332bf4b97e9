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
}
