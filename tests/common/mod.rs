//! Shared helpers for rigmap's integration tests: where the data lives, and mapping a file.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

pub mod board;
pub mod run;
pub mod web;

use rigmap::armature::Armature;
use rigmap::mapping::{self, Choices, Mapping, MappingSettings};
use rigmap::skeleton::{Group, Profile};

/// A program the tests talk to (oscsend, blender, ...), found on PATH. Where it is missing the
/// test says so and passes, unless `RIGMAP_REQUIRE_PEERS=1` (set by `.ci/run`), which makes a
/// missing peer a failure.
pub fn peer(tool: &str, install: &str) -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(tool))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        missing(&format!("{tool} is not installed ({install})"));
    }
    found
}

/// python3 with a module, or None (see [`peer`]).
pub fn python_with(module: &str, install: &str) -> Option<PathBuf> {
    let python = peer("python3", "apt-get install python3")?;
    let ok = std::process::Command::new(&python)
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        missing(&format!("python3 cannot import {module} ({install})"));
        return None;
    }
    Some(python)
}

pub fn missing(what: &str) {
    if std::env::var("RIGMAP_REQUIRE_PEERS").is_ok_and(|v| v == "1") {
        panic!("{what}, and RIGMAP_REQUIRE_PEERS=1");
    }
    eprintln!("{what}; skipping the tests that need it");
}

/// A port that was free a moment ago, for UDP and TCP, on every address.
///
/// It is taken below Linux's ephemeral range (32768–60999), so no socket bound to port 0 by this
/// process, a peer or a rigmap under test can be handed it before the peer meant to listen there
/// binds it; ports handed out here are never handed out twice by this process.
pub fn free_port() -> u16 {
    use std::sync::atomic::{AtomicU32, Ordering};
    const FIRST: u32 = 20_000;
    const COUNT: u32 = 12_000;
    static NEXT: AtomicU32 = AtomicU32::new(u32::MAX);
    let _ = NEXT.compare_exchange(
        u32::MAX,
        std::process::id().wrapping_mul(7919) % COUNT,
        Ordering::SeqCst,
        Ordering::SeqCst,
    );
    for _ in 0..COUNT {
        let port = (FIRST + NEXT.fetch_add(1, Ordering::SeqCst) % COUNT) as u16;
        let free = std::net::UdpSocket::bind(("0.0.0.0", port)).is_ok()
            && std::net::TcpListener::bind(("0.0.0.0", port)).is_ok();
        if free {
            return port;
        }
    }
    panic!("no free port between {FIRST} and {}", FIRST + COUNT)
}

/// An empty folder of this test's own under the temporary directory, removed with it when
/// the value is dropped.
pub fn scratch(prefix: &str, name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("rigmap-{prefix}-{name}-"))
        .tempdir()
        .unwrap()
}

/// A file of this test's own under the temporary directory, named `rigmap-{prefix}-{name}-…`
/// and ending in `suffix`, removed when the value is dropped.
pub fn scratch_file(prefix: &str, name: &str, suffix: &str) -> tempfile::TempPath {
    tempfile::Builder::new()
        .prefix(&format!("rigmap-{prefix}-{name}-"))
        .suffix(suffix)
        .tempfile()
        .unwrap()
        .into_temp_path()
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Third-party data the project carries (`tests/data`, see its README for provenance).
pub fn third_party(rel: &str) -> PathBuf {
    let p = root().join("tests/data").join(rel);
    assert!(p.exists(), "missing test data {}", p.display());
    p
}

pub fn fixture(rel: &str) -> PathBuf {
    root().join("tests/fixtures").join(rel)
}

pub fn armature(rel: &str) -> PathBuf {
    root().join("config/armatures").join(rel)
}

pub fn load(path: &Path) -> Armature {
    Armature::load(path, None).unwrap_or_else(|e| panic!("{e}"))
}

pub fn map_with(path: &Path, profile: Profile, settings: &MappingSettings) -> Mapping {
    mapping::map(
        &load(path),
        profile.skeleton(),
        settings,
        &Choices::default(),
    )
}

pub fn map(path: &Path) -> Mapping {
    map_with(path, Profile::KinectV1, &MappingSettings::default())
}

/// The human bone driving `bone`, or None.
pub fn human<'a>(m: &'a Mapping, bone: &str) -> Option<&'a str> {
    assert!(
        m.armature.names.iter().any(|n| n == bone),
        "no armature bone {bone}"
    );
    m.human_of(bone)
}

pub fn group_of(m: &Mapping, bone: &str) -> Option<Group> {
    let i = m.armature.index(bone);
    m.pair_of(i).and_then(|p| m.human.group[p.human_bone])
}

/// Asserts that `bones` (an armature chain, root end first) are all driven from `group`, in
/// chain order (each bone by a human bone no nearer the group's root than the previous one's).
pub fn assert_chain_on(m: &Mapping, bones: &[&str], group: Group) {
    let mut last = None;
    for b in bones {
        let i = m.armature.index(b);
        let p = m
            .pair_of(i)
            .unwrap_or_else(|| panic!("{b} is unmapped; mapping: {}", table(m)));
        assert_eq!(
            m.human.group[p.human_bone],
            Some(group),
            "{b} → {}; mapping: {}",
            m.human.names[p.human_bone],
            table(m)
        );
        if let Some(l) = last {
            assert!(
                p.human_bone >= l,
                "{b} breaks chain order; mapping: {}",
                table(m)
            );
        }
        last = Some(p.human_bone);
    }
}

pub fn table(m: &Mapping) -> String {
    rigmap::mapping::explain::table(m)
}

/// Every mapped sided bone is driven from its own side; no human bone drives two bones
/// except through spread.
pub fn assert_invariants(m: &Mapping) {
    let mut used = vec![0; m.human.len()];
    for p in &m.pairs {
        let a_side = m.armature.side[p.armature_bone];
        let h_side = m.human.side[p.human_bone];
        if let (Some(a), Some(h)) = (a_side, h_side) {
            assert_eq!(
                a, h,
                "{} → {}",
                m.armature.names[p.armature_bone], m.human.names[p.human_bone]
            );
        }
        assert!(p.score.is_finite() && p.score > 0.0, "{p:?}");
        assert!(
            !m.matrices.forbidden[(p.armature_bone, p.human_bone)],
            "{p:?}"
        );
        if !p.spread && !p.pinned {
            used[p.human_bone] += 1;
        }
    }
    assert!(
        used.iter().all(|&u| u <= 1),
        "a human bone drives two bones: {}",
        table(m)
    );
    for (i, _) in &m.unmapped {
        assert!(m.pair_of(*i).is_none());
    }
    assert_eq!(m.pairs.len() + m.unmapped.len(), m.armature.len());
}

/// An output's status, as the status line shows it.
pub fn status_line(o: &dyn rigmap::output::Output) -> String {
    let mut s = String::new();
    o.status(&mut s);
    s
}
