//! `rigmap range`: a CMU clip teaches the lamp's kinetic channels the performer's range, the
//! config is rewritten with it (comments kept), and then the performer's motion reaches the
//! servos' whole travel where it reached part of it before.

mod common;

use std::process::Command;

use common::*;

fn range(config: &std::path::Path, write: bool) -> String {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rigmap"));
    c.args(["range", "--config", config.to_str().unwrap(), "--motion"])
        .arg(third_party("bvh/cmu_131_03_start_hop_stop.bvh"));
    if write {
        c.arg("--write");
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// The travel column of the table's row for `bone`, percent.
fn travel(table: &str, bone: &str) -> f64 {
    let row = table
        .lines()
        .find(|l| l.split_whitespace().nth(2) == Some(bone))
        .unwrap_or_else(|| panic!("no {bone} in\n{table}"));
    row.split_whitespace()
        .find_map(|w| w.strip_suffix('%').and_then(|v| v.parse().ok()))
        .unwrap_or_else(|| panic!("{row}"))
}

#[test]
fn a_learned_range_gives_the_performer_the_whole_travel() {
    let dir = std::env::temp_dir().join(format!("rigmap-range-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(root().join("config/examples/lamp-firmata.toml"))
        .unwrap()
        .replace(
            "file = \"lamp.toml\"",
            &format!("file = {:?}", armature("lamp.toml").display().to_string()),
        )
        .replace(
            "bone = \"lower_arm\"\n",
            "bone = \"lower_arm\"\nrange = \"kinetic\"   # learned\n",
        );
    let config = dir.join("lamp.toml");
    std::fs::write(&config, &text).unwrap();
    let before = range(&config, true);
    let used = travel(&before, "lower_arm");
    assert!(used < 90.0, "{before}");
    assert!(
        before.contains("wrote channel 5 (lower_arm): angle_deg = ["),
        "{before}"
    );
    let written = std::fs::read_to_string(&config).unwrap();
    assert!(
        written.contains("range = \"kinetic\"   # learned"),
        "comments kept"
    );
    assert!(
        written.starts_with("# The lamp on an Arduino Uno"),
        "{written}"
    );
    // Only the kinetic channel changed.
    assert_eq!(
        written.matches("angle_deg").count(),
        text.matches("angle_deg").count() + 1
    );
    let after = range(&config, false);
    assert!(travel(&after, "lower_arm") >= 95.0, "{after}");
    assert_eq!(travel(&after, "upper_arm"), travel(&before, "upper_arm"));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_bad_range_word_is_named() {
    let dir = std::env::temp_dir().join(format!("rigmap-range-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("c.toml");
    std::fs::write(
        &config,
        format!(
            "[armature]\nfile = {:?}\n[[output.servo]]\ncontroller = \"maestro\"\nport = \"/dev/null\"\n[[output.servo.channel]]\nchannel = 0\nbone = \"base\"\nrange = \"kinematic\"\n",
            armature("lamp.toml").display().to_string()
        ),
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args(["check", "--config", config.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains(
            "output.servo[0].channel[0].range = \"kinematic\": expected \"angle\" or \"kinetic\""
        ),
        "{err}"
    );
    std::fs::remove_dir_all(dir).ok();
}
