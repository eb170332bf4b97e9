//! The glTF loader on real files: Khronos samples, Blender exports, and hand-written edge
//! cases (no meshes, no inverse bind matrices, several skins, no skin, which bones carry
//! weight).

mod common;

use common::*;
use nalgebra::Vector3;
use rigmap::armature::{Armature, ArmatureError};

#[test]
fn cesium_man_bones_follow_the_node_tree() {
    let a = load(&third_party("gltf/CesiumMan.glb"));
    assert_eq!(a.bones.len(), 19);
    let parent = |n: &str| {
        a.bones[a.bone_index(n).unwrap()]
            .parent
            .map(|p| a.bones[p].name.as_str())
    };
    // The Z_UP and Armature nodes above the skeleton are not bones.
    assert_eq!(parent("Skeleton_torso_joint_1"), None);
    assert_eq!(
        parent("Skeleton_torso_joint_2"),
        Some("Skeleton_torso_joint_1")
    );
    assert_eq!(parent("Skeleton_arm_joint_L__4_"), Some("torso_joint_3"));
    assert_eq!(parent("leg_joint_R_1"), Some("Skeleton_torso_joint_1"));
    // Their transforms still apply: the model stands up +Y, its head above its hips.
    let y = |n: &str| a.bones[a.bone_index(n).unwrap()].head.y;
    assert!(y("Skeleton_neck_joint_2") > y("Skeleton_torso_joint_1") + 0.3);
    assert!(y("leg_joint_L_5") < y("leg_joint_L_2"));
    for b in &a.bones {
        assert!(b.length() > 1e-4, "{}", b.name);
        assert!(
            (b.rest * Vector3::y() - (b.tail - b.head).normalize()).norm() < 1e-9,
            "{}",
            b.name
        );
        assert!(b.motion.inferred && b.motion.rotation_dof() == 3);
    }
}

#[test]
fn blender_export_left_is_plus_x_and_bones_point_along_y() {
    let a = load(&fixture("blender/biped.glb"));
    assert_eq!(
        a.bones.len(),
        21,
        "{:?}",
        a.bones.iter().map(|b| &b.name).collect::<Vec<_>>()
    );
    let bone = |n: &str| &a.bones[a.bone_index(n).unwrap()];
    // The armature object is an extra root node, not a bone.
    assert!(a.bone_index("biped").is_none());
    assert_eq!(bone("hips").parent, None);
    // Blender's (x, y, z) is glTF's (x, z, -y): the left hand at +X, the head up +Y.
    assert!((bone("hand.L").head - nalgebra::Point3::new(0.70, 1.42, -0.02)).norm() < 1e-4);
    // glTF keeps no tails: a leaf continues its joint's +Y for half its parent's length.
    let head = bone("head");
    assert!(head.tail.y > head.head.y + 0.04, "{head:?}");
    // Blender's joints point +Y along their bones, so leaves keep their own direction:
    // the toe points forward (+Z).
    let toe = bone("toe.L");
    let dir = (toe.tail - toe.head).normalize();
    assert!(dir.z > 0.9, "{dir:?}");
}

#[test]
fn skin_without_meshes_or_inverse_bind_matrices() {
    let a = load(&fixture("gltf/no_mesh_no_ibm.gltf"));
    assert_eq!(a.name, "rig");
    let names: Vec<_> = a.bones.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["root", "arm.L", "hand.L", "arm.R", "hand.R"]);
    // The Armature node's rotation turns Z up into Y up.
    assert!((a.bones[0].head - nalgebra::Point3::new(0.0, 1.0, 0.0)).norm() < 1e-6);
    assert!(a.bones[1].head.x > 0.0 && a.bones[3].head.x < 0.0);
    let m = map(&fixture("gltf/no_mesh_no_ibm.gltf"));
    assert_invariants(&m);
    assert_eq!(m.human_of("arm.L").map(|h| h.ends_with(".L")), Some(true));
}

#[test]
fn chooses_a_skin_by_name() {
    let path = fixture("gltf/two_skins.gltf");
    let first = Armature::load(&path, None).unwrap();
    assert_eq!(first.bones.len(), 3);
    assert!(
        first.notes.iter().any(|n| n.contains("2 skins")),
        "{:?}",
        first.notes
    );
    let second = Armature::load(&path, Some("second")).unwrap();
    assert_eq!(
        second
            .bones
            .iter()
            .map(|b| b.name.as_str())
            .collect::<Vec<_>>(),
        ["b_root", "b_tip"]
    );
    // Without a name, the skin with the most joints, wherever it is in the file.
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    doc["skins"].as_array_mut().unwrap().reverse();
    let tmp = scratch("gltf", "skins");
    let dir = tmp.path();
    let reversed = dir.join("two_skins_reversed.gltf");
    std::fs::write(&reversed, doc.to_string()).unwrap();
    let largest = Armature::load(&reversed, None).unwrap();
    assert_eq!(largest.bones.len(), 3);
    assert!(
        largest
            .notes
            .iter()
            .any(|n| n.contains("using \"first\", the one with the most joints (3")),
        "{:?}",
        largest.notes
    );
    let err = Armature::load(&path, Some("third"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("no skin named \"third\"") && err.contains("\"first\", \"second\""),
        "{err}"
    );
}

#[test]
fn clear_errors_for_bad_files() {
    let err = Armature::load(&fixture("gltf/no_skin.gltf"), None).unwrap_err();
    assert!(matches!(err, ArmatureError::NoSkin { .. }), "{err}");
    assert!(
        err.to_string()
            .contains("no_skin.gltf: the glTF file has no skin"),
        "{err}"
    );

    let err = Armature::load(&fixture("gltf/missing.glb"), None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("missing.glb: cannot read"), "{err}");

    let dir = std::env::temp_dir().join(format!("rigmap-gltf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let broken = dir.join("broken.glb");
    std::fs::write(&broken, b"glTF\x02\x00\x00\x00garbage").unwrap();
    let err = Armature::load(&broken, None).unwrap_err().to_string();
    assert!(
        err.contains("broken.glb: not a valid glTF 2.0 file"),
        "{err}"
    );
    // A header whose length is shorter than the header itself.
    let short = dir.join("short.glb");
    std::fs::write(&short, b"glTF\x02\x00\x00\x00\x04\x00\x00\x00JSON").unwrap();
    let err = Armature::load(&short, None).unwrap_err().to_string();
    assert!(
        err.contains("short.glb: not a valid glTF 2.0 file") && err.contains("length of 4 bytes"),
        "{err}"
    );
    let text = dir.join("notjson.gltf");
    std::fs::write(&text, "{ this is not json").unwrap();
    let err = Armature::load(&text, None).unwrap_err().to_string();
    assert!(
        err.contains("notjson.gltf: not a valid glTF 2.0 file"),
        "{err}"
    );
    let other = dir.join("rig.fbx");
    std::fs::write(&other, "").unwrap();
    let err = Armature::load(&other, None).unwrap_err().to_string();
    assert!(err.contains("unsupported armature format"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bones_that_deform_nothing_are_helpers_where_the_weights_can_be_read() {
    use rigmap::mapping::{Choices, MappingSettings, Reason, map};
    let helper = |arm: &Armature, bone: &str| {
        let m = map(
            arm,
            rigmap::skeleton::Profile::KinectV1.skeleton(),
            &MappingSettings::default(),
            &Choices::default(),
        );
        let i = arm.bone_index(bone).unwrap();
        m.unmapped.iter().any(|(k, r)| {
            *k == i && matches!(r, Reason::Helper(w) if w.contains("deforms nothing"))
        })
    };
    // The socket is listed with weight 0 only; every other joint carries a vertex.
    let path = fixture("gltf/weights.gltf");
    let arm = Armature::load(&path, None).unwrap();
    assert_eq!(
        arm.weighted.as_deref(),
        Some(&[true, true, true, false][..]),
        "hips, spine, arm.L, socket"
    );
    assert!(helper(&arm, "socket"));
    assert!(!helper(&arm, "spine"));

    // Where the weights cannot be read (the buffer missing, a compressed primitive), nothing
    // is set aside for it, and the skeleton still loads.
    let tmp = scratch("gltf", "weights");
    let dir = tmp.path();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let alone = dir.join("no_buffer.gltf");
    std::fs::write(&alone, doc.to_string()).unwrap();
    let mut draco = doc.clone();
    draco["meshes"][0]["primitives"][0]["extensions"] =
        serde_json::json!({"KHR_draco_mesh_compression": {"bufferView": 0, "attributes": {}}});
    draco["extensionsUsed"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    let compressed = dir.join("draco.gltf");
    std::fs::write(&compressed, draco.to_string()).unwrap();
    std::fs::remove_file(dir.join("weights.bin")).ok();
    for file in [&alone, &compressed] {
        let arm = Armature::load(file, None).unwrap();
        assert_eq!(arm.weighted, None, "{}", file.display());
        assert!(!helper(&arm, "socket"), "{}", file.display());
    }
    // With its buffer beside it, the compressed primitive is still not read.
    std::fs::copy(fixture("gltf/weights.bin"), dir.join("weights.bin")).unwrap();
    let arm = Armature::load(&compressed, None).unwrap();
    assert_eq!(arm.weighted, None);
    assert!(
        arm.notes
            .iter()
            .any(|n| n.contains("KHR_draco_mesh_compression"))
    );
}
