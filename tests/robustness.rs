//! Bad input never panics: every prefix of real armature files, and files with values
//! corrupted, either load or fail with an error that names the file.

mod common;

use std::path::Path;

use common::*;
use rigmap::armature::Armature;
use rigmap::config::{Config, Overrides};

fn scratch(name: &str) -> tempfile::TempDir {
    common::scratch("robust", name)
}

/// Loads `bytes` as `name` and maps it when it loads; errors must name the file.
fn try_load(dir: &Path, name: &str, bytes: &[u8]) {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    match Config::load(&path, &Overrides::default()) {
        Ok(c) => {
            let m = rigmap::mapping::map(&c.armature, c.profile.skeleton(), &c.mapping, &c.choices);
            assert_invariants(&m);
        }
        Err(e) => assert!(e.to_string().contains(name), "{e}"),
    }
}

#[test]
fn truncated_and_corrupted_toml_armatures() {
    let tmp = scratch("toml");
    let dir = tmp.path();
    let text = std::fs::read(armature("dog.toml")).unwrap();
    for cut in (0..text.len()).step_by(37) {
        try_load(dir, "cut.toml", &text[..cut]);
    }
    let s = String::from_utf8(text).unwrap();
    for (from, to) in [
        ("0.45]", "nan]"),
        ("0.45]", "inf]"),
        ("0.45]", "1e308]"),
        ("parent = \"spine\"", "parent = \"tail\""),
        ("parent = \"front_leg.L\"", "parent = \"front_leg.L.002\""),
        ("name = \"tail\"", "name = \"spine\""),
        ("tail = [0.0, 0.47, 0.56]", "tail = [0.0, 0.27, 0.47]"),
        ("up = \"z\"", "up = 3"),
        ("[[armature.bone]]", "[[armature.bones]]"),
    ] {
        try_load(dir, "changed.toml", s.replacen(from, to, 1).as_bytes());
    }
}

#[test]
fn truncated_and_corrupted_gltf() {
    let tmp = scratch("gltf");
    let dir = tmp.path();
    for file in [
        third_party("gltf/CesiumMan.glb"),
        fixture("blender/quadruped.glb"),
    ] {
        let bytes = std::fs::read(&file).unwrap();
        for cut in (0..bytes.len()).step_by(bytes.len() / 60 + 1) {
            try_load(dir, "cut.glb", &bytes[..cut]);
        }
        // Flip bytes through the JSON chunk.
        for at in (20..2000.min(bytes.len())).step_by(53) {
            let mut b = bytes.clone();
            b[at] ^= 0x5a;
            try_load(dir, "flipped.glb", &b);
        }
    }
    let json = std::fs::read_to_string(fixture("gltf/no_mesh_no_ibm.gltf")).unwrap();
    for (from, to) in [
        ("\"children\": [2, 4]", "\"children\": [2, 4, 1]"),
        ("\"children\": [3]", "\"children\": [2]"),
        ("\"joints\": [1, 2, 3, 4, 5]", "\"joints\": [1, 1, 2]"),
        ("\"joints\": [1, 2, 3, 4, 5]", "\"joints\": []"),
        ("\"joints\": [1, 2, 3, 4, 5]", "\"joints\": [9]"),
        ("[0.3, 0, 0]", "[0, 0, 0]"),
        ("[0.3, 0, 0]", "[1e39, 0, 0]"),
        (
            "\"rotation\": [-0.7071068, 0, 0, 0.7071068]",
            "\"rotation\": [0, 0, 0, 0]",
        ),
        (
            "\"rotation\": [-0.7071068, 0, 0, 0.7071068]",
            "\"scale\": [0, 0, 0]",
        ),
    ] {
        try_load(dir, "changed.gltf", json.replacen(from, to, 1).as_bytes());
    }
}

#[test]
fn every_loader_error_names_its_file() {
    let tmp = scratch("empty");
    let dir = tmp.path();
    for name in ["empty.toml", "empty.gltf", "empty.glb"] {
        std::fs::write(dir.join(name), b"").unwrap();
        let err = Armature::load(&dir.join(name), None).unwrap_err();
        assert!(err.to_string().contains(name), "{err}");
    }
}

/// Files that once panicked or overflowed the stack at boot and on SIGHUP.
#[test]
fn gltf_files_that_once_crashed_the_loader() {
    let tmp = scratch("crashed");
    let dir = tmp.path();
    let json = std::fs::read_to_string(fixture("gltf/no_mesh_no_ibm.gltf")).unwrap();
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();

    // A mesh primitive naming an accessor that does not exist panicked inside gltf-json's
    // validation. rigmap never reads meshes: the skeleton loads.
    let mut v = value.clone();
    v["meshes"] =
        serde_json::json!([{"primitives": [{"attributes": {"POSITION": 99}, "indices": 98}]}]);
    let path = dir.join("bad_accessor.gltf");
    std::fs::write(&path, v.to_string()).unwrap();
    let a = Armature::load(&path, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(a.bones.len(), 5);

    // Meshes compressed with Draco: the skeleton is plain JSON and loads, with a note.
    let mut v = value.clone();
    v["extensionsUsed"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    v["extensionsRequired"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    v["meshes"] = serde_json::json!([{"primitives": [{"attributes": {}, "extensions": {"KHR_draco_mesh_compression": {"bufferView": 7, "attributes": {"POSITION": 0}}}}]}]);
    let path = dir.join("draco.gltf");
    std::fs::write(&path, v.to_string()).unwrap();
    let a = Armature::load(&path, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(a.bones.len(), 5);
    assert!(
        a.notes
            .iter()
            .any(|n| n.contains("KHR_draco_mesh_compression")),
        "{:?}",
        a.notes
    );

    // 60,000 nested nodes listed leaf first overflowed the stack of a recursive walk. Loaded
    // on a thread with a small stack, to be sure nothing recurses per node.
    let path = dir.join("deep.gltf");
    std::fs::write(
        &path,
        rigmap::armature::synthetic::gltf_file(60_000, rigmap::armature::synthetic::Shape::Chain),
    )
    .unwrap();
    let loaded = std::thread::Builder::new()
        .stack_size(256 * 1024)
        .spawn(move || Armature::load(&path, None).map(|a| a.bones.len()))
        .unwrap()
        .join()
        .unwrap();
    assert_eq!(loaded.unwrap_or_else(|e| panic!("{e}")), 60_000);

    // Broken node trees are errors that name the file and the index.
    for (name, nodes, needle) in [
        (
            "child_out_of_range.gltf",
            serde_json::json!([{"children": [5]}]),
            "nodes[0].children[0] = 5",
        ),
        (
            "two_parents.gltf",
            serde_json::json!([{"children": [2]}, {"children": [2]}, {}]),
            "already a child of node 0",
        ),
        (
            "cycle.gltf",
            serde_json::json!([{"children": [1]}, {"children": [0]}]),
            "cycle",
        ),
    ] {
        let doc = serde_json::json!({
            "asset": {"version": "2.0"},
            "nodes": nodes,
            "skins": [{"joints": [0]}],
        });
        let path = dir.join(name);
        std::fs::write(&path, doc.to_string()).unwrap();
        let e = Armature::load(&path, None).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(needle), "{e}");
    }
}

/// Nesting that a recursive parser would follow until the stack overflows: TOML arrays and
/// inline tables in a config and an armature, nested BVH joints. Each is an error or a load,
/// on a thread with a small stack.
#[test]
fn deep_nesting_in_toml_and_bvh_is_refused_or_loaded_without_recursion() {
    let tmp = scratch("nesting");
    let dir = tmp.path();
    let deep = 100_000;
    let cases: Vec<(&str, String)> = vec![
        (
            "arrays.toml",
            format!("x = {}{}\n", "[".repeat(deep), "]".repeat(deep)),
        ),
        (
            "tables.toml",
            format!("x = {}{}\n", "{a = ".repeat(deep), "}".repeat(deep)),
        ),
        (
            "armature_arrays.toml",
            format!(
                "[armature]\n[[armature.bone]]\nname = \"a\"\nhead = {}{}\n",
                "[".repeat(deep),
                "]".repeat(deep)
            ),
        ),
    ];
    for (name, text) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let e = std::thread::Builder::new()
            .stack_size(1024 * 1024)
            .spawn(move || match Config::load(&path, &Overrides::default()) {
                Ok(_) => String::new(),
                Err(e) => e.to_string(),
            })
            .unwrap()
            .join()
            .unwrap();
        assert!(e.contains(name), "{name}: {e}");
    }
    let mut bvh = String::from(
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n",
    );
    for k in 0..deep {
        bvh.push_str(&format!("JOINT j{k}\n{{\nOFFSET 0 1 0\n"));
    }
    bvh.push_str(&"}\n".repeat(deep + 1));
    bvh.push_str("MOTION\nFrames: 1\nFrame Time: 0.0333\n0 0 0\n");
    let path = dir.join("deep.bvh");
    std::fs::write(&path, bvh).unwrap();
    let joints = std::thread::Builder::new()
        .stack_size(256 * 1024)
        .spawn(move || {
            rigmap::source::bvh::Bvh::parse(&std::fs::read_to_string(&path).unwrap(), &path)
                .map(|b| b.joints.len())
        })
        .unwrap()
        .join()
        .unwrap();
    assert_eq!(joints.unwrap(), deep + 1);
}
