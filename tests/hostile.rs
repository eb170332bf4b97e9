//! What a hostile sender or a tired technician does to `rigmap run`, the real binary: each
//! case here once killed or froze the service, and each is kept as a regression test.

mod common;

use std::net::UdpSocket;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use common::run::*;
use common::*;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rigmap-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn lamp_servo_config(input: u16, pts: &str, extra: &str) -> String {
    format!(
        "[armature]\nfile = {:?}\n\n[source]\nkind = \"osc\"\nbind = \"127.0.0.1:{input}\"\ncoordinates = \"millimetres\"\n\n\
         [retarget.filter]\npositions = false\n\n\
         [[output.servo]]\ncontroller = \"maestro\"\nport = {pts:?}\nerrors_every_ms = 0\nkeepalive_ms = 60000\nsafe_speed_deg_s = 180\n\
         [[output.servo.channel]]\nchannel = 0\nbone = \"base\"\naxis = \"z\"\nangle_deg = [-90.0, 90.0]\npulse_us = [1000.0, 2000.0]\n\
         {extra}",
        root().join("config/armatures/lamp.toml").display()
    )
}

/// Sends `frames` arm-up frames at 50 Hz from `from`.
fn perform(from: &UdpSocket, to: u16, frames: usize, left_arm_deg: f64) {
    let bundle = arm_bundle(1, left_arm_deg);
    for _ in 0..frames {
        from.send_to(&bundle, ("127.0.0.1", to)).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_datagram_of_nested_bundles_is_dropped_and_the_show_goes_on() {
    let input = free_port();
    let (mut board, _slave, pts) = pty();
    let dir = tmp("nested");
    let config = dir.join("rigmap.toml");
    std::fs::write(&config, lamp_servo_config(input, &pts, "")).unwrap();
    let mut r = Rigmap::start(&["run", "--config", config.to_str().unwrap()], &[]);
    r.wait_log("running", Duration::from_secs(10));
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    perform(&sock, input, 10, 0.0);
    r.wait_log("following", Duration::from_secs(2));
    // 2,300 nested bundles in 46 KB: this once overflowed the receiving thread's stack and
    // aborted the process with the servos under power.
    let hostile = nested_bundles(2300);
    assert!(hostile.len() > 40_000 && hostile.len() < 65_507);
    for _ in 0..20 {
        sock.send_to(&hostile, ("127.0.0.1", input)).unwrap();
    }
    std::thread::sleep(Duration::from_millis(200));
    assert!(r.child.try_wait().unwrap().is_none(), "rigmap died");
    // Still following: raising the arm still moves the base.
    let _ = targets_for(&mut board, Duration::from_millis(50));
    let t = Instant::now();
    perform(&sock, input, 60, 60.0);
    let moved = targets_for(&mut board, Duration::from_millis(300));
    assert!(
        moved
            .iter()
            .any(|&(_, q)| (f64::from(q) / 4.0 - 1500.0).abs() > 250.0),
        "{moved:?} after {:?}",
        t.elapsed()
    );
    r.signal("TERM");
    assert!(r.wait_exit(Duration::from_secs(10)).success());
    std::fs::remove_dir_all(&dir).unwrap();
}
