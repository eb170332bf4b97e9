//! The user's choices in `[mapping]`: forbidden pairs, spread per chain, preferences, pins.

mod common;

use common::*;
use rigmap::config::{Config, Overrides};
use rigmap::mapping::Mapping;

fn dog_with(mapping: &str) -> Mapping {
    let text = format!(
        "[armature]\nfile = \"{}\"\n[mapping]\n{mapping}",
        armature("dog.toml").display()
    );
    let c = Config::from_str(
        &text,
        std::path::Path::new("dog-choices.toml"),
        &Overrides::default(),
    )
    .unwrap();
    rigmap::mapping::map(&c.armature, c.profile.skeleton(), &c.mapping, &c.choices)
}

#[test]
fn forbidden_pairs_are_never_chosen() {
    let m = dog_with("[mapping.forbid]\n\"front_leg.L\" = [\"upper_arm.L\"]\n");
    assert_invariants(&m);
    assert_ne!(human(&m, "front_leg.L"), Some("upper_arm.L"));
    // The rest of the leg still goes to the left arm.
    assert_eq!(
        group_of(&m, "front_leg.L.001"),
        Some(rigmap::skeleton::Group::ArmL)
    );
    let i = m.armature.index("front_leg.L");
    assert!(m.matrices.scores[(i, m.human.index("upper_arm.L"))].is_infinite());
}

#[test]
fn spread_per_chain() {
    // The dog's head continues its trunk; spread on that chain gives it the trunk's last
    // human bone, as a spread pair. The tail, a chain of its own with nothing mapped, stays.
    let m = dog_with("[mapping.spread_chain]\nhead = true\n");
    assert_invariants(&m);
    let head = m.pair_of(m.armature.index("head")).expect("head spread");
    assert!(head.spread);
    assert_eq!(m.human.names[head.human_bone], "neck");
    assert_eq!(human(&m, "tail"), None);
    // Spread on everywhere, then off again for the trunk.
    let m = dog_with("spread = true\n[mapping.spread_chain]\n\"spine.001\" = false\n");
    assert_eq!(human(&m, "head"), None);
}

#[test]
fn preferences_can_be_replaced() {
    // With the upper arms made worthless, the lamp leaves them.
    let text = format!(
        "[armature]\nfile = \"{}\"\n[mapping.preference]\n\"upper_arm.L\" = 0.0\n\"upper_arm.R\" = 0.0\n",
        armature("lamp.toml").display()
    );
    let c = Config::from_str(
        &text,
        std::path::Path::new("lamp.toml"),
        &Overrides::default(),
    )
    .unwrap();
    let m = rigmap::mapping::map(&c.armature, c.profile.skeleton(), &c.mapping, &c.choices);
    assert_invariants(&m);
    assert!(
        m.pairs
            .iter()
            .all(|p| !m.human.names[p.human_bone].starts_with("upper_arm")),
        "{}",
        table(&m)
    );
}

#[test]
fn pins_override_and_keep_their_human_bone() {
    let m = dog_with("[mapping.pin]\ntail = \"neck\"\n");
    assert_invariants(&m);
    let tail = m.pair_of(m.armature.index("tail")).unwrap();
    assert!(tail.pinned);
    assert_eq!(m.human.names[tail.human_bone], "neck");
    // No other bone takes the pinned human bone.
    assert_eq!(
        m.pairs
            .iter()
            .filter(|p| m.human.names[p.human_bone] == "neck")
            .count(),
        1
    );
}
