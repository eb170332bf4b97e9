//! A property-based fuzz harness over every loader a file or the network can reach: the TOML
//! armature, glTF (JSON and binary), BVH, the Kinect v2 CSV, rigmap's recordings and the config
//! itself, and the depth files (rigmap's `.rdepth`, PCD clouds, 16-bit PNGs, fakenect frames).
//! Each starts from a real file and mutates it (bytes flipped, ranges cut, hostile
//! tokens put in, the end cut off); whatever comes of it must load or fail with an error that
//! names the file, and never panic. `RIGMAP_FUZZ_CASES` sets the cases per loader (256 by
//! default: every CI run tries a fresh couple of thousand); failures are kept by proptest in
//! `proptest-regressions/fuzz_loaders.txt` and replayed first on every run.

mod common;

use std::path::Path;

use common::*;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use rigmap::armature::Armature;
use rigmap::config::{Config, Overrides};
use rigmap::source::{bvh, kinect_csv, recording};

fn cases() -> u32 {
    std::env::var("RIGMAP_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256)
}

/// Tokens that break parsers: numbers out of range, unbalanced brackets, quotes, control bytes.
const TOKENS: [&str; 16] = [
    "nan",
    "-1e309",
    "1e39",
    "999999999999",
    "-",
    "[",
    "]",
    "{",
    "}",
    "\"",
    "\n",
    "\0",
    ",",
    "=",
    "[[",
    "\u{feff}",
];

#[derive(Debug, Clone)]
enum Mutation {
    Flip(prop::sample::Index, u8),
    Cut(prop::sample::Index, usize),
    Insert(prop::sample::Index, usize),
    Truncate(prop::sample::Index),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<prop::sample::Index>(), 1u8..=255).prop_map(|(i, b)| Mutation::Flip(i, b)),
        (any::<prop::sample::Index>(), 1usize..64).prop_map(|(i, n)| Mutation::Cut(i, n)),
        (any::<prop::sample::Index>(), 0..TOKENS.len()).prop_map(|(i, t)| Mutation::Insert(i, t)),
        any::<prop::sample::Index>().prop_map(Mutation::Truncate),
    ]
}

fn mutate(seed: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for m in mutations {
        if b.is_empty() {
            break;
        }
        match m {
            Mutation::Flip(i, x) => {
                let i = i.index(b.len());
                b[i] ^= x;
            }
            Mutation::Cut(i, n) => {
                let i = i.index(b.len());
                let end = (i + n).min(b.len());
                b.drain(i..end);
            }
            Mutation::Insert(i, t) => {
                let i = i.index(b.len() + 1);
                b.splice(i..i, TOKENS[*t].bytes());
            }
            Mutation::Truncate(i) => {
                let i = i.index(b.len());
                b.truncate(i);
            }
        }
    }
    b
}

/// Writes `bytes` to a scratch file of its own ending in `name`, removed when dropped.
fn write(name: &str, bytes: &[u8]) -> tempfile::TempPath {
    let p = scratch_file("fuzz", "case", name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn names(e: impl std::fmt::Display, path: &Path) -> Result<(), TestCaseError> {
    let e = e.to_string();
    let file = path.file_name().unwrap().to_str().unwrap();
    prop_assert!(e.contains(file), "{e:?} does not name {file}");
    Ok(())
}

fn text(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap()
}

/// The hierarchy of the CMU walk and its first frames, with a frame count that agrees.
fn bvh_seed() -> Vec<u8> {
    let full = String::from_utf8(text(&third_party("bvh/cmu_131_01_start_walk_stop.bvh"))).unwrap();
    let (hierarchy, motion) = full.split_once("MOTION").unwrap();
    let rows: Vec<&str> = motion.lines().skip(3).take(4).collect();
    format!(
        "{hierarchy}MOTION\nFrames: 4\nFrame Time: 0.008333\n{}\n",
        rows.join("\n")
    )
    .into_bytes()
}

fn csv_seed() -> Vec<u8> {
    let full = text(&third_party("kinect-v2/Ges01_wavehand.csv"));
    let lines: Vec<&[u8]> = full.split(|&b| b == b'\n').take(6).collect();
    lines.join(&b'\n')
}

fn recording_seed() -> Vec<u8> {
    let joints = rigmap::skeleton::Profile::Nite.skeleton().joints.len();
    let frame = |t: f64| {
        let j: Vec<String> = (0..joints)
            .map(|k| format!("[{}, {}, 0.1, 1.0]", k as f64 * 0.1, 1.0 + t))
            .collect();
        format!(
            "{{\"t\": {t}, \"user\": 1, \"joints\": [{}]}}\n",
            j.join(", ")
        )
    };
    let names: Vec<String> = rigmap::skeleton::Profile::Nite
        .skeleton()
        .joints
        .iter()
        .map(|j| format!("{:?}", j.name))
        .collect();
    format!(
        "{{\"format\": \"rigmap-skeleton\", \"version\": 1, \"profile\": \"nite\", \"joints\": [{}]}}\n\
         {{\"t\": 0.0, \"event\": \"user-found\", \"user\": 1}}\n{}{}{{\"t\": 0.1, \"event\": \"user-lost\", \"user\": 1}}\n",
        names.join(", "),
        frame(0.033),
        frame(0.066)
    )
    .into_bytes()
}

/// A tiny organized cloud, `binary_compressed` as PCL writes it.
fn pcd_seed() -> Vec<u8> {
    let (w, h) = (4usize, 3usize);
    let mut planes: Vec<u8> = Vec::new();
    for axis in 0..3 {
        for k in 0..w * h {
            let v = match axis {
                0 => (k % w) as f32 * 0.1 - 0.15,
                1 => (k / w) as f32 * 0.1 - 0.1,
                _ => 2.0 + k as f32 * 0.01,
            };
            planes.extend_from_slice(&v.to_le_bytes());
        }
    }
    let packed = lzf::compress(&planes).unwrap();
    let mut out = format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {w}\nHEIGHT {h}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {}\nDATA binary_compressed\n",
        w * h
    )
    .into_bytes();
    out.extend_from_slice(&(packed.len() as u32).to_le_bytes());
    out.extend_from_slice(&(planes.len() as u32).to_le_bytes());
    out.extend_from_slice(&packed);
    out
}

/// Two frames of a small `.rdepth`, with labels and truth.
fn rdepth_seed() -> Vec<u8> {
    use rigmap::depth::rdepth::{Truth, Writer};
    use rigmap::depth::{DepthFrame, DepthInfo, Intrinsics};
    let path = write("seed_source.rdepth", b"");
    let info = DepthInfo {
        sensor: "seed".into(),
        width: 8,
        height: 6,
        intrinsics: Intrinsics::kinect_v1(8, 6),
        mirrored: false,
        rate_hz: 30.0,
    };
    let mut w = Writer::create(&path, &info, true).unwrap();
    for k in 0..2u16 {
        let mut f = DepthFrame::new(8, 6);
        for (i, d) in f.depth_mm.iter_mut().enumerate() {
            *d = 1000 + i as u16 * 3 + k;
        }
        w.write(&f, Some(&[1u8; 48]), Some(&Truth::default()))
            .unwrap();
    }
    w.finish().unwrap();
    std::fs::read(&path).unwrap()
}

/// Reads every frame of a depth file; an error names the file.
fn read_depth(path: &Path) -> Result<(), TestCaseError> {
    use rigmap::depth::{DepthFrame, Playback, Read, open_file};
    let playback = Playback {
        speed: 0.0,
        looping: false,
    };
    match open_file(path, playback) {
        Ok(mut source) => {
            let mut f = DepthFrame::new(1, 1);
            for _ in 0..8 {
                match source.read(&mut f, std::time::Duration::ZERO) {
                    Ok(Read::Frame) | Ok(Read::Waiting) => {}
                    Ok(Read::Ended) => break,
                    Err(e) => return names(e, path),
                }
            }
            Ok(())
        }
        Err(e) => names(e, path),
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct("proptest-regressions/fuzz_loaders.txt"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn toml_armatures(m in prop::collection::vec(mutation(), 1..6)) {
        let path = write("fuzz_armature.toml", &mutate(&text(&armature("dog.toml")), &m));
        if let Err(e) = Armature::load(&path, None) {
            names(e, &path)?;
        }
    }

    #[test]
    fn gltf_json(m in prop::collection::vec(mutation(), 1..6)) {
        let path = write("fuzz.gltf", &mutate(&text(&fixture("gltf/no_mesh_no_ibm.gltf")), &m));
        if let Err(e) = Armature::load(&path, None) {
            names(e, &path)?;
        }
    }

    #[test]
    fn gltf_binary(m in prop::collection::vec(mutation(), 1..4)) {
        let path = write("fuzz.glb", &mutate(&text(&fixture("blender/biped.glb")), &m));
        if let Err(e) = Armature::load(&path, None) {
            names(e, &path)?;
        }
    }

    #[test]
    fn bvh_files(m in prop::collection::vec(mutation(), 1..6)) {
        let path = write("fuzz.bvh", &mutate(&bvh_seed(), &m));
        if let Err(e) = bvh::read(&path, bvh::Units::Auto) {
            names(e, &path)?;
        }
    }

    #[test]
    fn kinect_v2_csv(m in prop::collection::vec(mutation(), 1..6)) {
        let path = write("fuzz.csv", &mutate(&csv_seed(), &m));
        match kinect_csv::read(&path) {
            Ok(motion) => {
                for f in &motion.frames {
                    prop_assert!(f.joints.iter().all(|j| j.position.coords.iter().all(|v| v.is_finite())));
                }
            }
            Err(e) => names(e, &path)?,
        }
    }

    #[test]
    fn recordings(m in prop::collection::vec(mutation(), 1..6)) {
        let path = write("fuzz.jsonl", &mutate(&recording_seed(), &m));
        if let Err(e) = recording::read(&path) {
            names(e, &path)?;
        }
    }

    #[test]
    fn depth_recordings(m in prop::collection::vec(mutation(), 1..6)) {
        let path = write("fuzz.rdepth", &mutate(&rdepth_seed(), &m));
        read_depth(&path)?;
    }

    #[test]
    fn pcd_clouds(m in prop::collection::vec(mutation(), 1..6)) {
        let path = write("fuzz.pcd", &mutate(&pcd_seed(), &m));
        read_depth(&path)?;
    }

    #[test]
    fn png_depth(m in prop::collection::vec(mutation(), 1..4)) {
        let seed = write("seed.png", b"");
        rigmap::depth::png_seq::write(&seed, 4, 3, &[1000; 12]).unwrap();
        let path = write("fuzz.png", &mutate(&std::fs::read(&seed).unwrap(), &m));
        read_depth(&path)?;
    }

    #[test]
    fn fakenect_frames(m in prop::collection::vec(mutation(), 1..4)) {
        let dump = third_party("depth/fakenect_desk");
        let name = std::fs::read_to_string(dump.join("INDEX.txt")).unwrap();
        let first = name.lines().next().unwrap().to_string();
        let tmp = scratch("fuzz", "fakenect");
        let dir = tmp.path();
        std::fs::write(dir.join("INDEX.txt"), format!("{first}\n")).unwrap();
        let frame = mutate(&std::fs::read(dump.join(&first)).unwrap(), &m);
        std::fs::write(dir.join(&first), frame).unwrap();
        read_depth(dir)?;
    }

    #[test]
    fn configs(m in prop::collection::vec(mutation(), 1..6)) {
        let bytes = mutate(&text(&root().join("config/rigmap.toml")), &m);
        let Ok(text) = String::from_utf8(bytes) else { return Ok(()) };
        // Beside the shipped config, so its armature path still resolves. An error names the
        // config, or the file it names that could not be read.
        let path = root().join("config/fuzz_rigmap.toml");
        if let Err(e) = Config::from_str(&text, &path, &Overrides::default()) {
            let e = e.to_string();
            prop_assert!(e.contains("fuzz_rigmap.toml") || e.contains("/config/"), "{e:?}");
        }
    }
}

#[test]
fn the_seeds_themselves_load() {
    Armature::load(&armature("dog.toml"), None).unwrap();
    Armature::load(&fixture("gltf/no_mesh_no_ibm.gltf"), None).unwrap();
    Armature::load(&fixture("blender/biped.glb"), None).unwrap();
    let p = write("seed.bvh", &bvh_seed());
    assert_eq!(bvh::read(&p, bvh::Units::Auto).unwrap().frames.len(), 4);
    let p = write("seed.csv", &csv_seed());
    assert!(!kinect_csv::read(&p).unwrap().frames.is_empty());
    let p = write("seed.jsonl", &recording_seed());
    assert_eq!(recording::read(&p).unwrap().entries.len(), 4);
    let text = std::fs::read_to_string(root().join("config/rigmap.toml")).unwrap();
    Config::from_str(
        &text,
        &root().join("config/rigmap.toml"),
        &Overrides::default(),
    )
    .unwrap();
}
