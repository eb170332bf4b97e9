//! The systemd unit as systemd itself reads it: `systemd-analyze verify` finds nothing wrong,
//! and `systemd-analyze security` scores its exposure at 2.0 or lower.

mod common;

use std::process::Command;

use common::*;

#[test]
fn the_unit_verifies_and_is_hardened() {
    let Some(tool) = peer("systemd-analyze", "apt-get install systemd") else {
        return;
    };
    let unit = root().join("systemd/rigmap.service");
    // verify wants the binary the unit runs: this build's, in a copy of the unit.
    let dir = std::env::temp_dir().join(format!("rigmap-systemd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let copy = dir.join("rigmap.service");
    let text = std::fs::read_to_string(&unit).unwrap();
    assert!(text.contains("ExecStart=/usr/local/bin/rigmap run --config /etc/rigmap/rigmap.toml"));
    std::fs::write(
        &copy,
        text.replace("/usr/local/bin/rigmap", env!("CARGO_BIN_EXE_rigmap")),
    )
    .unwrap();
    let o = Command::new(&tool)
        .arg("verify")
        .arg(&copy)
        .output()
        .unwrap();
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        o.status.success() && said.trim().is_empty(),
        "systemd-analyze verify: {said}"
    );
    let o = Command::new(&tool)
        .args(["security", "--offline=yes"])
        .arg(&unit)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    let level: f64 = out
        .lines()
        .find_map(|l| {
            l.split("Overall exposure level for rigmap.service: ")
                .nth(1)
        })
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{out}"));
    assert!(level <= 2.0, "exposure {level}:\n{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}
