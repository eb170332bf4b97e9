//! The scorer's structural invariants, property-tested on generated rigs: trunks of two to
//! seven bones, upright (a biped's) or lying along +Z (a quadruped's, a fish's), with up to
//! three mirror-symmetric pairs of limbs at distinct places along the trunk, hanging down or
//! reaching sideways, an optional tail off the root, and sides in the bone names (`.L`/`.R`,
//! `Left`/`Right` prefixes) or in none of them (geometry decides). On every such rig:
//!
//! - a mirror-symmetric rig gets a mirror-symmetric mapping (each limb bone and its twin);
//! - a chain never splits across human groups;
//! - the trunk maps onto the trunk (limbless bodies included, a snake's single chain lying
//!   along the ground too), from its root;
//! - the pair of limbs nearest the trunk's root end goes to the legs and the farthest to the
//!   arms, where the rig has pairs at more than one place that all hang down or all reach
//!   sideways; and a body whose only limbs hang from the trunk's root end stands on the legs.
//!
//! `RIGMAP_FUZZ_CASES` sets the number of rigs (256 by default); failures are kept by proptest
//! in `proptest-regressions/` and replayed first.

use std::path::Path;

use nalgebra::{Point3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use rigmap::armature::{Armature, BoneSpec, Motion};
use rigmap::mapping::{Choices, Mapping, MappingSettings, map};
use rigmap::skeleton::{Group, Profile};

fn cases() -> u32 {
    std::env::var("RIGMAP_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256)
}

#[derive(Debug, Clone, Copy)]
enum Naming {
    Suffix,
    Prefix,
    Unsided,
}

#[derive(Debug, Clone)]
struct Limb {
    /// The trunk bone it hangs from.
    at: usize,
    bones: usize,
    hangs: bool,
}

#[derive(Debug, Clone)]
struct Rig {
    trunk: usize,
    upright: bool,
    limbs: Vec<Limb>,
    tail: usize,
    naming: Naming,
    scale: f64,
}

fn rig() -> impl Strategy<Value = Rig> {
    (
        2usize..=7,
        any::<bool>(),
        0usize..=4,
        0usize..3,
        0.2f64..5.0,
    )
        .prop_flat_map(|(trunk, upright, tail, naming, scale)| {
            let places =
                proptest::sample::subsequence((0..trunk).collect::<Vec<_>>(), 0..=3.min(trunk));
            (
                Just((trunk, upright, tail, naming, scale)),
                places,
                proptest::collection::vec((1usize..=5, any::<bool>()), 3),
            )
        })
        .prop_map(
            |((trunk, upright, tail, naming, scale), places, shapes)| Rig {
                trunk,
                upright,
                limbs: places
                    .into_iter()
                    .zip(shapes)
                    .map(|(at, (bones, hangs))| Limb { at, bones, hangs })
                    .collect(),
                tail,
                naming: [Naming::Suffix, Naming::Prefix, Naming::Unsided][naming],
                scale,
            },
        )
}

/// A limb bone's name on one side (`x` > 0: the character's left).
fn limb_name(naming: Naming, p: usize, b: usize, left: bool) -> String {
    let base = format!("limb{p}seg{b}");
    match (naming, left) {
        (Naming::Suffix, true) => format!("{base}.L"),
        (Naming::Suffix, false) => format!("{base}.R"),
        (Naming::Prefix, true) => format!("Left_{base}"),
        (Naming::Prefix, false) => format!("Right_{base}"),
        (Naming::Unsided, true) => format!("{base}a"),
        (Naming::Unsided, false) => format!("{base}b"),
    }
}

fn spec(name: &str, parent: Option<&str>, head: Point3<f64>, tail: Point3<f64>) -> BoneSpec {
    BoneSpec {
        name: name.into(),
        parent: parent.map(Into::into),
        head,
        tail,
        rest: UnitQuaternion::identity(),
        motion: Motion::free(),
        euler: None,
        line: None,
    }
}

fn build(r: &Rig) -> Armature {
    let s = r.scale;
    let seg = 0.15 * s;
    let (base, along) = if r.upright {
        (Point3::new(0.0, 1.0 * s, 0.0), Vector3::y() * seg)
    } else {
        (Point3::new(0.0, 1.0 * s, -0.4 * s), Vector3::z() * seg)
    };
    let trunk = |k: usize| format!("trunk{k}");
    let mut specs = Vec::new();
    for k in 0..r.trunk {
        let parent = k.checked_sub(1).map(trunk);
        specs.push(spec(
            &trunk(k),
            parent.as_deref(),
            base + along * k as f64,
            base + along * (k + 1) as f64,
        ));
    }
    for (p, limb) in r.limbs.iter().enumerate() {
        for left in [true, false] {
            let x = if left { 1.0 } else { -1.0 };
            let start = base + along * (limb.at as f64 + 0.5) + Vector3::x() * (x * 0.1 * s);
            let step = if limb.hangs {
                Vector3::new(x * 0.02 * s, -0.2 * s, 0.0)
            } else {
                Vector3::new(x * 0.2 * s, 0.0, 0.0)
            };
            for b in 0..limb.bones {
                let parent = match b {
                    0 => trunk(limb.at),
                    _ => limb_name(r.naming, p, b - 1, left),
                };
                specs.push(spec(
                    &limb_name(r.naming, p, b, left),
                    Some(&parent),
                    start + step * b as f64,
                    start + step * (b + 1) as f64,
                ));
            }
        }
    }
    let back = -along.normalize() * (0.12 * s) + Vector3::y() * (0.02 * s);
    for t in 0..r.tail {
        let parent = match t {
            0 => trunk(0),
            _ => format!("tail{}", t - 1),
        };
        specs.push(spec(
            &format!("tail{t}"),
            Some(&parent),
            base + back * t as f64,
            base + back * (t + 1) as f64,
        ));
    }
    Armature::from_specs(
        "generated".into(),
        Path::new("generated.toml"),
        specs,
        vec![],
    )
    .expect("a generated rig is valid")
}

/// The name of each armature bone's mirror twin (itself for the trunk and tail).
fn twin(r: &Rig, name: &str) -> String {
    for (p, limb) in r.limbs.iter().enumerate() {
        for b in 0..limb.bones {
            let (l, rt) = (
                limb_name(r.naming, p, b, true),
                limb_name(r.naming, p, b, false),
            );
            if name == l {
                return rt;
            }
            if name == rt {
                return l;
            }
        }
    }
    name.into()
}

fn mirror_human(name: &str) -> String {
    if let Some(b) = name.strip_suffix(".L") {
        format!("{b}.R")
    } else if let Some(b) = name.strip_suffix(".R") {
        format!("{b}.L")
    } else {
        name.into()
    }
}

fn group_of(m: &Mapping, i: usize) -> Option<Group> {
    m.pair_of(i).and_then(|p| m.human.group[p.human_bone])
}

fn check(r: &Rig) -> Result<(), TestCaseError> {
    if r.limbs.is_empty() && r.tail == 0 && (r.upright || r.trunk < 3) {
        // One chain standing up is the paper's lamp: no trunk to tell from a limb, and onto
        // the arms (tests/paper.rs). Lying along the ground, it is a snake's trunk.
        return Ok(());
    }
    let arm = build(r);
    let m = map(
        &arm,
        Profile::KinectV1.skeleton(),
        &MappingSettings::default(),
        &Choices::default(),
    );
    let a = &m.armature;
    let name_of = |i: usize| a.names[i].as_str();
    let index = |n: &str| a.names.iter().position(|x| x == n).expect("a bone");

    // Mirror symmetry: every limb bone and its twin map as mirror images (a bone without a
    // twin, a tail, has nothing to mirror).
    for i in 0..a.len() {
        let t = index(&twin(r, name_of(i)));
        if t == i {
            continue;
        }
        let mine = m.human_of(name_of(i)).map(mirror_human);
        let theirs = m.human_of(name_of(t)).map(str::to_string);
        prop_assert_eq!(
            mine,
            theirs,
            "{} and its twin {} are not mapped as mirror images",
            name_of(i),
            name_of(t)
        );
    }

    // No chain splits across groups (a trunk's tip, often a head, aside).
    for c in &a.chains.chains {
        let bones = match c.attach {
            None => &c.bones[..c.bones.len() - 1],
            Some(_) => &c.bones[..],
        };
        let mut groups: Vec<Group> = bones.iter().filter_map(|&i| group_of(&m, i)).collect();
        groups.dedup();
        prop_assert!(
            groups.len() <= 1,
            "chain {:?} splits over {:?}",
            c.bones.iter().map(|&i| name_of(i)).collect::<Vec<_>>(),
            groups
        );
    }

    // The trunk onto the trunk, from its root: the rig's root drives from `spine`, and every
    // trunk bone mapped (its tip aside) is on the body.
    let trunk = &a.chains.chains[a.chains.chain_of[index("trunk0")]];
    prop_assert_eq!(trunk.bones[0], index("trunk0"));
    prop_assert_eq!(m.human_of("trunk0"), Some("spine"));
    for &i in &trunk.bones[..trunk.bones.len() - 1] {
        if let Some(g) = group_of(&m, i) {
            prop_assert_eq!(g, Group::Body, "trunk bone {} off the body", name_of(i));
        }
    }

    // Limbs at more than one place: the nearest the root end are legs, the farthest arms.
    // A limb is a pair of chains reaching at least a quarter as far as the longest chain
    // (shorter ones are ears and brows); pairs near that line are left out of the check.
    let reach = |bones: usize, step: f64| bones as f64 * step;
    let longest = r
        .limbs
        .iter()
        .map(|l| reach(l.bones, 0.2))
        .chain([reach(r.trunk, 0.15), reach(r.tail, 0.122)])
        .fold(0.0, f64::max);
    let relative: Vec<f64> = r
        .limbs
        .iter()
        .map(|l| reach(l.bones, 0.2) / longest)
        .collect();
    let clear = relative.iter().all(|&x| !(0.2..0.3).contains(&x));
    let hanging = r.limbs.iter().filter(|l| l.hangs).count();
    let alike = hanging == 0 || hanging == r.limbs.len();
    if alike && r.limbs.len() >= 2 && clear && relative.iter().filter(|&&x| x >= 0.3).count() >= 2 {
        let limbs: Vec<usize> = (0..r.limbs.len()).filter(|&p| relative[p] >= 0.3).collect();
        let (low, high) = limbs.iter().map(|&p| (p, &r.limbs[p])).fold(
            (limbs[0], limbs[0]),
            |(lo, hi), (p, l)| {
                (
                    if l.at < r.limbs[lo].at { p } else { lo },
                    if l.at > r.limbs[hi].at { p } else { hi },
                )
            },
        );
        for (p, want) in [
            (low, [Group::LegL, Group::LegR]),
            (high, [Group::ArmL, Group::ArmR]),
        ] {
            for (left, g) in [(true, want[0]), (false, want[1])] {
                for b in 0..r.limbs[p].bones {
                    let i = index(&limb_name(r.naming, p, b, left));
                    if let Some(got) = group_of(&m, i) {
                        prop_assert_eq!(got, g, "{} on the wrong limb", name_of(i));
                    }
                }
            }
        }
    }
    // A body whose only limbs hang from the trunk's root end (a two-legged robot) stands on
    // the legs, not the arms.
    if let [only] = &r.limbs[..]
        && only.hangs
        && only.at == 0
    {
        for (left, g) in [(true, Group::LegL), (false, Group::LegR)] {
            for b in 0..only.bones {
                let i = index(&limb_name(r.naming, 0, b, left));
                if let Some(got) = group_of(&m, i) {
                    prop_assert_eq!(got, g, "{} hangs like a leg", name_of(i));
                }
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn generated_rigs_keep_the_structural_invariants(r in rig()) {
        check(&r)?;
    }
}
