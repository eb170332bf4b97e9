//! The deploy recipe, as the README gives it (`tools/install.sh`), run into a scratch root:
//! every shipped example, copied over the installed `/etc/rigmap/rigmap.toml` as the README
//! says to, loads with `rigmap check`, and so does each example where it was installed.

mod common;

use std::process::Command;

use common::*;

#[test]
fn the_install_recipe_gives_a_layout_every_example_loads_in() {
    let scratch = std::env::temp_dir().join(format!("rigmap-install-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    let o = Command::new(root().join("tools/install.sh"))
        .arg(&scratch)
        .env("BIN", env!("CARGO_BIN_EXE_rigmap"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let etc = scratch.join("etc/rigmap");
    for f in [
        "usr/local/bin/rigmap",
        "etc/rigmap/rigmap.toml",
        "etc/rigmap/armatures/lamp.toml",
        "etc/udev/rules.d/99-rigmap.rules",
        "etc/systemd/system/rigmap.service",
    ] {
        assert!(scratch.join(f).is_file(), "{f} not installed");
    }
    let check = |config: &std::path::Path| {
        let o = Command::new(scratch.join("usr/local/bin/rigmap"))
            .args(["check", "--config", config.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{}: {}",
            config.display(),
            String::from_utf8_lossy(&o.stderr)
        );
    };
    check(&etc.join("rigmap.toml"));
    let mut examples: Vec<_> = std::fs::read_dir(etc.join("examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    examples.sort();
    assert!(examples.len() >= 5, "{examples:?}");
    for example in &examples {
        check(example);
        // "Edit /etc/rigmap/rigmap.toml (start from the examples)": copied over it.
        std::fs::copy(example, etc.join("rigmap.toml")).unwrap();
        check(&etc.join("rigmap.toml"));
    }
    // A second run keeps the edited config.
    std::fs::write(etc.join("rigmap.toml"), "# mine\n").unwrap();
    let o = Command::new(root().join("tools/install.sh"))
        .arg(&scratch)
        .env("BIN", env!("CARGO_BIN_EXE_rigmap"))
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(
        std::fs::read_to_string(etc.join("rigmap.toml")).unwrap(),
        "# mine\n"
    );
    std::fs::remove_dir_all(&scratch).unwrap();
}
