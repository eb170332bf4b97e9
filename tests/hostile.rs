//! What a hostile sender or a tired technician does to `rigmap run`, the real binary: each
//! case here once killed or froze the service, and each is kept as a regression test.

mod common;

use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use common::run::*;
use common::*;

fn scratch(name: &str) -> tempfile::TempDir {
    common::scratch("hostile", name)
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
    let tmp = scratch("nested");
    let dir = tmp.path();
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
}

/// A servo on channel 0 bound to `b0` of a synthetic glTF chain, OSC out to `out`, pulses off
/// under e-stop; an OSC source no one sends to, so the servo rests at neutral.
fn chain_config(
    dir: &std::path::Path,
    bones: usize,
    pts: &str,
    out: u16,
    limits: [f64; 2],
) -> String {
    let rig = dir.join(format!("chain{bones}.gltf"));
    if !rig.exists() {
        std::fs::write(
            &rig,
            rigmap::armature::synthetic::gltf_file(
                bones,
                rigmap::armature::synthetic::Shape::Chain,
            ),
        )
        .unwrap();
    }
    format!(
        "[armature]\nfile = {rig:?}\n\n[source]\nkind = \"osc\"\nbind = \"127.0.0.1:0\"\n\n[[output.osc]]\ndestinations = [\"127.0.0.1:{out}\"]\n\n\
         [[output.servo]]\ncontroller = \"maestro\"\nport = {pts:?}\nerrors_every_ms = 0\nkeepalive_ms = 100\nsafe_speed_deg_s = 90\n\
         [[output.servo.channel]]\nchannel = 0\nbone = \"b0\"\naxis = \"x\"\nangle_deg = [-90.0, 90.0]\npulse_us = [1000.0, 2000.0]\nlimits_us = [{}, {}]\nneutral_us = {}\n\n\
         [safety]\nestop = \"off\"\n",
        limits[0],
        limits[1],
        0.5 * (limits[0] + limits[1])
    )
}

#[test]
fn a_reload_of_a_huge_armature_never_stalls_the_frame_loop_or_the_e_stop() {
    let (mut board, _slave, pts) = pty();
    let out = UdpSocket::bind("127.0.0.1:0").unwrap();
    out.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let port = out.local_addr().unwrap().port();
    let tmp = scratch("huge-reload");
    let dir = tmp.path();
    let config = dir.join("rigmap.toml");
    std::fs::write(&config, chain_config(dir, 50, &pts, port, [1000.0, 2000.0])).unwrap();
    let mut r = Rigmap::start(&["run", "--config", config.to_str().unwrap()], &[]);
    r.wait_log("running", Duration::from_secs(20));
    // Seconds of loading and mapping, all on the reload's worker: 40,000 bones in a debug build,
    // ten times as many in an optimised one, which loads them about ten times faster.
    let huge = if cfg!(debug_assertions) {
        40_000
    } else {
        400_000
    };
    std::fs::write(
        &config,
        chain_config(dir, huge, &pts, port, [1000.0, 2000.0]),
    )
    .unwrap();
    while out.recv(&mut [0u8; 65_536]).is_ok() {}
    r.signal("HUP");
    let t = Instant::now();
    let mut last = Instant::now();
    let mut worst = Duration::ZERO;
    let mut buf = vec![0u8; 65_536];
    // The reload takes seconds: a frame loop that waited for it would stall the whole time. A
    // loaded machine holds it up now and then for less.
    while t.elapsed() < Duration::from_millis(1500) {
        if out.recv(&mut buf).is_ok() {
            worst = worst.max(last.elapsed());
            last = Instant::now();
        }
    }
    assert!(
        r.seen.iter().all(|l| !l.contains("applied"))
            && !r.log.try_iter().any(|l| l.contains("applied")),
        "the reload finished too soon to test anything"
    );
    assert!(
        worst < Duration::from_millis(500),
        "OSC output stalled for {worst:?} during the reload"
    );
    // The e-stop, during the reload: pulses off (84 00 00 00) at once.
    let _ = targets_for(&mut board, Duration::from_millis(30));
    r.signal("USR1");
    let cut = time_until(
        &mut board,
        &[0x84, 0x00, 0x00, 0x00],
        Duration::from_secs(2),
    );
    let cut = cut.expect("the e-stop never cut the pulses");
    assert!(
        cut < Duration::from_millis(500),
        "e-stop took {cut:?} during a reload"
    );
    assert!(
        !r.log.try_iter().any(|l| l.contains("applied")),
        "the reload finished before the e-stop cut the pulses"
    );
    let applied = r.wait_log("applied", Duration::from_secs(120));
    assert!(applied.contains("prepared in"), "{applied}");
    r.signal("TERM");
    assert!(r.wait_exit(Duration::from_secs(10)).success());
}

#[test]
fn a_reload_that_narrows_the_limits_eases_in_at_the_slew_limit() {
    let (mut board, _slave, pts) = pty();
    let out = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = out.local_addr().unwrap().port();
    let tmp = scratch("narrow");
    let dir = tmp.path();
    let config = dir.join("rigmap.toml");
    // Neutral at 1800 µs ...
    let wide = chain_config(dir, 20, &pts, port, [1600.0, 2000.0]);
    std::fs::write(&config, &wide).unwrap();
    let mut r = Rigmap::start(&["run", "--config", config.to_str().unwrap()], &[]);
    r.wait_log("running", Duration::from_secs(20));
    let before = first_targets(&mut board, Duration::from_secs(5));
    assert_eq!(before.last().map(|t| t.1), Some(7200), "{before:?}");
    // ... then limits of 1300..1500 µs: the servo stands 300 µs outside them.
    std::fs::write(&config, chain_config(dir, 20, &pts, port, [1300.0, 1500.0])).unwrap();
    r.signal("HUP");
    let stop = Arc::new(AtomicBool::new(false));
    let recorder = common::board::record_timed(board, common::board::Kind::Maestro, stop.clone());
    r.wait_log("applied", Duration::from_secs(5));
    std::thread::sleep(Duration::from_millis(3000));
    stop.store(true, Ordering::Relaxed);
    let moves = recorder.join().unwrap();
    let q: Vec<f64> = moves.iter().map(|t| t.1).collect();
    assert_eq!(q.last(), Some(&1400.0), "at the new neutral: {q:?}");
    // 90 °/s over 1000 µs per 180°: 500 µs/s. A frame steps by the time since the last one,
    // at most a quarter of a second's travel (125 µs) however long the service was held up.
    for w in q.windows(2) {
        assert!(
            (w[0] - w[1]).abs() <= 125.5,
            "a jump of {} µs: {q:?}",
            (w[0] - w[1]).abs()
        );
    }
    // And over the whole move, no faster than the limit: 400 µs in no less than 0.8 s (less
    // a frame or two the board may read late).
    let left = moves.iter().find(|t| t.1 < 1800.0).expect("it moved").2;
    let there = moves.iter().find(|t| t.1 == 1400.0).unwrap().2;
    assert!(
        there - left >= Duration::from_millis(700),
        "1800 → 1400 µs in {:?}: {q:?}",
        there - left
    );
    r.signal("TERM");
    assert!(r.wait_exit(Duration::from_secs(10)).success());
}

#[test]
fn frames_from_hosts_outside_the_allow_list_never_drive_the_puppet() {
    let input = free_port();
    let (mut board, _slave, pts) = pty();
    let tmp = scratch("allow");
    let dir = tmp.path();
    let config = dir.join("rigmap.toml");
    let text = lamp_servo_config(input, &pts, "").replace(
        "coordinates = \"millimetres\"\n",
        "coordinates = \"millimetres\"\nallow = [\"127.0.0.1\"]\n",
    );
    std::fs::write(&config, text).unwrap();
    let mut r = Rigmap::start(&["run", "--config", config.to_str().unwrap()], &[]);
    r.wait_log("running", Duration::from_secs(10));
    let _ = targets_for(&mut board, Duration::from_millis(200));
    // A stranger (127.0.0.2 stands for another host) raises the arm: nothing moves.
    let stranger = UdpSocket::bind("127.0.0.2:0").unwrap();
    perform(&stranger, input, 40, 60.0);
    r.wait_log("ignored frames from 127.0.0.2", Duration::from_secs(2));
    assert!(
        !r.seen.iter().any(|l| l.contains("following")),
        "{:?}",
        r.seen
    );
    assert!(
        targets_for(&mut board, Duration::from_millis(300))
            .iter()
            .all(|&(_, q)| q == 6000),
        "a stranger moved the servo"
    );
    // The performer on an allowed host is followed; the stranger cannot take over by losing
    // the followed user and sending frames as another.
    let performer = UdpSocket::bind("127.0.0.1:0").unwrap();
    perform(&performer, input, 30, 0.0);
    r.wait_log("following", Duration::from_secs(2));
    let lost = rosc::encoder::encode(&rosc::OscPacket::Message(rosc::OscMessage {
        addr: "/lost_user".into(),
        args: vec![rosc::OscType::Int(1)],
    }))
    .unwrap();
    stranger.send_to(&lost, ("127.0.0.1", input)).unwrap();
    let takeover = arm_bundle(99, 60.0);
    for _ in 0..30 {
        stranger.send_to(&takeover, ("127.0.0.1", input)).unwrap();
        performer
            .send_to(&arm_bundle(1, 0.0), ("127.0.0.1", input))
            .unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let seen = targets_for(&mut board, Duration::from_millis(200));
    assert!(
        seen.iter()
            .all(|&(_, q)| (f64::from(q) / 4.0 - 1500.0).abs() < 30.0),
        "the stranger's user moved the base: {seen:?}"
    );
    assert!(
        !r.seen.iter().any(|l| l.contains("user 99")),
        "{:?}",
        r.seen
    );
    r.signal("TERM");
    assert!(r.wait_exit(Duration::from_secs(10)).success());
}
