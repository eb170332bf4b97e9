//! Every config and armature file shipped under `config/` loads with the loader `rigmap`
//! uses, and the default config maps its armature.

mod common;

use common::root;
use rigmap::config::{Config, Overrides};

#[test]
fn shipped_configs_load() {
    let mut seen = 0;
    for dir in ["config", "config/armatures", "config/examples"] {
        for entry in std::fs::read_dir(root().join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                Config::load(&path, &Overrides::default()).unwrap_or_else(|e| panic!("{e}"));
                seen += 1;
            }
        }
    }
    assert!(seen >= 10, "{seen}");
}

#[test]
fn the_default_config_maps_the_lamp() {
    let c = Config::load(&root().join("config/rigmap.toml"), &Overrides::default()).unwrap();
    assert_eq!(c.armature.name, "lamp");
    assert_eq!(
        c.mapping,
        rigmap::mapping::MappingSettings::default(),
        "the file spells out the defaults"
    );
    assert_eq!(
        c.retarget,
        rigmap::retarget::RetargetSettings::default(),
        "the file spells out the defaults"
    );
    let m = rigmap::mapping::map(&c.armature, c.profile.skeleton(), &c.mapping, &c.choices);
    assert_eq!(m.pairs.len(), 5);
}
