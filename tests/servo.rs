//! Servo outputs on pseudo-terminals: the test holds the controller's end of the line and
//! decodes the exact bytes of each protocol, written out here from the controllers' manuals
//! (Pololu's Maestro user's guide, Lynxmotion's SSC-32 manual, the Firmata protocol), not taken
//! from rigmap's encoder. Also: a port that vanishes and comes back, the Maestro's error
//! replies, the Firmata handshake, and the wire budget.

mod common;

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use nalgebra::{Point3, UnitQuaternion};
use rigmap::armature::Armature;
use rigmap::config::{Config, Overrides};
use rigmap::output::servo::{Budget, ServoOutput, ServoSettings};
use rigmap::output::{Output, OutputFrame, OutputSettings};
use rigmap::retarget::{BonePose, Pose};
use rigmap::safety::Intent;
use serialport::{SerialPort, TTYPort};

use common::*;

fn pty() -> (TTYPort, TTYPort, PathBuf) {
    let (mut master, slave) = TTYPort::pair().expect("a pseudo-terminal");
    master.set_timeout(Duration::from_millis(20)).unwrap();
    let path = PathBuf::from(slave.name().unwrap());
    (master, slave, path)
}

/// The protocol tests compare the bytes of targets reached at once, so their channels that name
/// no speed or acceleration say `"unlimited"` (the finite defaults have tests of their own).
fn unlimited(config: &str) -> String {
    let mut blocks = config.split("[[output.servo.channel]]");
    let mut out = blocks.next().unwrap_or_default().to_string();
    for b in blocks {
        out.push_str("[[output.servo.channel]]");
        if !b.contains("speed_deg_s") {
            out.push_str("\nspeed_deg_s = \"unlimited\"");
        }
        if !b.contains("accel_deg_s2") {
            out.push_str("\naccel_deg_s2 = \"unlimited\"");
        }
        out.push_str(b);
    }
    out
}

fn settings(servo: &str) -> (Config, ServoSettings) {
    let servo = unlimited(servo);
    let text = format!("[armature]\nfile = \"armatures/lamp.toml\"\n\n{servo}");
    let c = Config::from_str(
        &text,
        &root().join("config/rigmap.toml"),
        &Overrides::default(),
    )
    .unwrap();
    let s = match &c.outputs[0] {
        OutputSettings::Servo(s) => s.clone(),
        other => panic!("{other:?}"),
    };
    (c, s)
}

/// The lamp posed with these Euler x angles, by bone name.
fn pose(arm: &Armature, x_deg: &[(&str, f64)]) -> Pose {
    Pose {
        time_s: 0.0,
        user: 1,
        bones: arm
            .bones
            .iter()
            .map(|b| BonePose {
                rotation: UnitQuaternion::identity(),
                euler_deg: [
                    x_deg
                        .iter()
                        .find(|(n, _)| *n == b.name)
                        .map_or(0.0, |(_, a)| *a),
                    0.0,
                    0.0,
                ],
                euler_order: Default::default(),
                head: Point3::origin(),
                tail: Point3::origin(),
                driven: true,
                tracked: true,
            })
            .collect(),
    }
}

fn send(out: &mut ServoOutput, pose: &Pose, dt_s: f64) {
    out.send(&OutputFrame {
        pose,
        human: None,
        dt_s,
        intent: Intent::Follow,
        pulses_off: false,
    });
}

/// Reads until `n` bytes came or `timeout` passed.
fn read_n(port: &mut TTYPort, n: usize, timeout: Duration) -> Vec<u8> {
    let deadline = Instant::now() + timeout;
    let mut got = Vec::new();
    let mut buf = [0u8; 256];
    while got.len() < n && Instant::now() < deadline {
        match port.read(&mut buf) {
            Ok(k) => got.extend_from_slice(&buf[..k]),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            // The other end not open yet.
            Err(_) => std::thread::sleep(Duration::from_millis(10)),
        }
    }
    got
}

/// Everything that comes within `quiet` of silence.
fn read_all(port: &mut TTYPort, quiet: Duration) -> Vec<u8> {
    let mut got = Vec::new();
    loop {
        let more = read_n(port, 1, quiet);
        if more.is_empty() {
            return got;
        }
        got.extend(more);
    }
}

fn wait_for(what: &str, timeout: Duration, mut f: impl FnMut() -> bool) {
    let deadline = Instant::now() + timeout;
    while !f() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

const CHANNELS: &str = "
[[output.servo.channel]]
channel = 0
bone = \"base\"
speed_deg_s = 90.0
accel_deg_s2 = 900.0

[[output.servo.channel]]
channel = 1
bone = \"lower_arm\"

[[output.servo.channel]]
channel = 2
bone = \"upper_arm\"
invert = true

[[output.servo.channel]]
channel = 5
bone = \"shade\"
pulse_us = [600.0, 2400.0]
limits_us = [800.0, 2200.0]
neutral_us = 1400.0
";

#[test]
fn maestro_compact_protocol_start_targets_runs_and_exit() {
    let (mut board, _slave, path) = pty();
    let (c, s) = settings(&format!(
        "[[output.servo]]\ncontroller = \"maestro\"\nmodel = \"mini-maestro-12\"\nport = {:?}\nsafe_speed_deg_s = 360.0\nkeepalive_ms = 60000\nerrors_every_ms = 0\nat_exit = \"off\"\n{CHANNELS}",
        path.display().to_string()
    ));
    let mut out = ServoOutput::open(&s).unwrap();
    // Set Speed 0x87 ch lo hi: 90 °/s at 1000 µs per 180° is 500 µs/s, in units of 0.25 µs per
    // 10 ms (25 µs/s): 20. Set Acceleration 0x89: 900 °/s² = 5000 µs/s² in units of
    // 0.25 µs/10 ms/80 ms (312.5 µs/s²): 16. Then neutral: Set Multiple Targets 0x9F count
    // first (lo hi)... for channels 0–2 at 1500 µs (6000 quarter-µs: 70 2E), and Set Target
    // 0x84 for channel 5 at 1400 µs (5600: 60 2B).
    let start = [
        0x87, 0x00, 0x14, 0x00, 0x89, 0x00, 0x10, 0x00, 0x9F, 0x03, 0x00, 0x70, 0x2E, 0x70, 0x2E,
        0x70, 0x2E, 0x84, 0x05, 0x60, 0x2B,
    ];
    assert_eq!(
        read_n(&mut board, start.len(), Duration::from_secs(5)),
        start
    );
    wait_for(
        "the writer to report the port open",
        Duration::from_secs(2),
        || out.writer().status().connected.load(Ordering::Relaxed),
    );

    // One frame, 0.25 s after the last: base to 45° (speed 500 µs/s: 1625 µs), lower arm
    // −30° (1333.33 µs), upper arm 30° inverted (the same), shade 90° (2400 µs, held to its
    // 2200 µs limit, eased at 360 °/s · 1800/180 µs per degree, 900 µs in 0.25 s: there).
    let arm = &c.armature;
    let p = pose(
        arm,
        &[
            ("base", 45.0),
            ("lower_arm", -30.0),
            ("upper_arm", 30.0),
            ("shade", 90.0),
        ],
    );
    send(&mut out, &p, 0.25);
    // 1625 µs = 6500 (64 32), 1333.33 µs = 5333 (55 29), 2200 µs = 8800 (60 44).
    let frame = [
        0x9F, 0x03, 0x00, 0x64, 0x32, 0x55, 0x29, 0x55, 0x29, 0x84, 0x05, 0x60, 0x44,
    ];
    assert_eq!(
        read_n(&mut board, frame.len(), Duration::from_secs(2)),
        frame
    );
    // The next frame: only channel 0 changed (1750 µs = 7000: 58 36): one Set Target.
    send(&mut out, &p, 0.25);
    let frame = [0x84, 0x00, 0x58, 0x36];
    assert_eq!(
        read_n(&mut board, frame.len(), Duration::from_secs(2)),
        frame
    );
    // Unchanged: nothing is sent.
    send(&mut out, &p, 0.25);
    assert_eq!(
        read_all(&mut board, Duration::from_millis(200)),
        Vec::<u8>::new()
    );
    // Exit with pulses off: target 0 on every channel.
    out.finish();
    let off = [
        0x84, 0x00, 0x00, 0x00, 0x84, 0x01, 0x00, 0x00, 0x84, 0x02, 0x00, 0x00, 0x84, 0x05, 0x00,
        0x00,
    ];
    assert_eq!(read_all(&mut board, Duration::from_millis(300)), off);
}

#[test]
fn maestro_pololu_protocol_errors_and_go_home() {
    let (mut board, _slave, path) = pty();
    let (c, s) = settings(&format!(
        "[[output.servo]]\ncontroller = \"maestro\"\nmodel = \"micro-maestro-6\"\ndevice = 12\nport = {:?}\nerrors_every_ms = 150\nkeepalive_ms = 60000\nat_exit = \"home\"\n\
         [[output.servo.channel]]\nchannel = 0\nbone = \"base\"\n[[output.servo.channel]]\nchannel = 1\nbone = \"neck\"\n",
        path.display().to_string()
    ));
    let mut out = ServoOutput::open(&s).unwrap();
    // The Pololu protocol: 0xAA, device 12, the command with its top bit cleared (Set Target
    // 0x84 → 0x04), the data. A Micro Maestro has no Set Multiple Targets.
    let start = [
        0xAA, 0x0C, 0x04, 0x00, 0x70, 0x2E, 0xAA, 0x0C, 0x04, 0x01, 0x70, 0x2E,
    ];
    assert_eq!(
        read_n(&mut board, start.len(), Duration::from_secs(5)),
        start
    );
    // Get Errors (0xA1 → 0x21); answer "serial signal error" (bit 0), low byte first. The
    // answer is written before the question is read: it waits in the port's input, as the
    // board's would, however late this thread comes to read.
    board.write_all(&[0x01, 0x00]).unwrap();
    assert_eq!(
        read_n(&mut board, 3, Duration::from_secs(2)),
        [0xAA, 0x0C, 0x21]
    );
    wait_for("the error to be counted", Duration::from_secs(2), || {
        out.writer()
            .status()
            .controller_errors
            .load(Ordering::Relaxed)
            == 1
    });
    // A frame between polls: base 90° at the safe 30 °/s from neutral, 0.1 s: 1500 + 16.67 µs.
    let p = pose(&c.armature, &[("base", 90.0)]);
    send(&mut out, &p, 0.1);
    let got = read_n(&mut board, 6, Duration::from_secs(2));
    // 1516.67 µs = 6067 quarter-µs: lo 0x33, hi 0x2F.
    let got = if got.starts_with(&[0xAA, 0x0C, 0x21]) {
        [
            &got[3..],
            &read_n(&mut board, 3, Duration::from_secs(1))[..],
        ]
        .concat()
    } else {
        got
    };
    assert_eq!(got, [0xAA, 0x0C, 0x04, 0x00, 0x33, 0x2F]);
    out.finish();
    // Go Home (0xA2 → 0x22), after whatever polls were due.
    let tail = read_all(&mut board, Duration::from_millis(300));
    assert!(tail.ends_with(&[0xAA, 0x0C, 0x22]), "{tail:02x?}");
    assert!(
        tail[..tail.len() - 3]
            .chunks(3)
            .all(|c| c == [0xAA, 0x0C, 0x21]),
        "{tail:02x?}"
    );
}

#[test]
fn ssc32_group_moves_and_the_first_move() {
    let (mut board, _slave, path) = pty();
    let (c, s) = settings(&format!(
        "[[output.servo]]\ncontroller = \"ssc32\"\nport = {:?}\nsafe_speed_deg_s = 360.0\nkeepalive_ms = 60000\n\
         [[output.servo.channel]]\nchannel = 0\nbone = \"base\"\n[[output.servo.channel]]\nchannel = 31\nbone = \"shade\"\nlimits_us = [500.0, 2500.0]\n",
        path.display().to_string()
    ));
    let mut out = ServoOutput::open(&s).unwrap();
    // The first move after power-up ignores T: neutral, with no T.
    let start = b"#0P1500#31P1500\r";
    assert_eq!(
        read_n(&mut board, start.len(), Duration::from_secs(5)),
        start
    );
    wait_for("the port open", Duration::from_secs(2), || {
        out.writer().status().connected.load(Ordering::Relaxed)
    });
    let p = pose(&c.armature, &[("base", 45.0), ("shade", -90.0)]);
    send(&mut out, &p, 0.25);
    // A group move: both servos, then T (the time since the last frame, 10–100 ms), then CR.
    let got = String::from_utf8(read_all(&mut board, Duration::from_millis(200))).unwrap();
    let (moves, t) = got
        .trim_end_matches('\r')
        .split_once('T')
        .unwrap_or_else(|| panic!("{got:?}"));
    assert_eq!(moves, "#0P1750#31P1000");
    let t: u32 = t.parse().unwrap();
    assert!((10..=100).contains(&t), "{got:?}");
    assert!(got.ends_with('\r'));
    out.finish();
    // Pulses off: #<ch>P0 for each.
    assert_eq!(
        read_all(&mut board, Duration::from_millis(300)),
        b"#0P0#31P0\r"
    );
}

/// Plays a StandardFirmata board: answers the version request, then records.
fn firmata_board(mut board: TTYPort, answer: bool) -> std::thread::JoinHandle<Vec<u8>> {
    std::thread::spawn(move || {
        let first = read_n(&mut board, 1, Duration::from_secs(5));
        assert_eq!(first, [0xF9], "the version request first");
        if answer {
            // REPORT_VERSION 2.5, then the firmware report a real board sends.
            board
                .write_all(&[
                    0xF9, 0x02, 0x05, 0xF0, 0x79, 0x02, 0x05, b'S', 0, b'F', 0, 0xF7,
                ])
                .unwrap();
        }
        read_all(&mut board, Duration::from_millis(600))
    })
}

#[test]
fn firmata_handshake_servo_config_and_extended_analog() {
    let (board, _slave, path) = pty();
    let (c, s) = settings(&format!(
        "[[output.servo]]\ncontroller = \"firmata\"\nport = {:?}\nsafe_speed_deg_s = 360.0\nkeepalive_ms = 60000\n\
         [[output.servo.channel]]\nchannel = 3\nbone = \"base\"\n[[output.servo.channel]]\nchannel = 20\nbone = \"shade\"\n",
        path.display().to_string()
    ));
    let recorder = firmata_board(board, true);
    let mut out = ServoOutput::open(&s).unwrap();
    wait_for("the handshake", Duration::from_secs(5), || {
        out.writer().status().connected.load(Ordering::Relaxed)
    });
    let p = pose(&c.armature, &[("base", 45.0)]);
    send(&mut out, &p, 0.25);
    std::thread::sleep(Duration::from_millis(200));
    out.finish();
    let got = recorder.join().unwrap();
    // SERVO_CONFIG F0 70 pin min(lsb msb) max(lsb msb) F7: 1000 µs = 68 07, 2000 µs = 50 0F;
    // SET_PIN_MODE F4 pin 04 (servo).
    let config = [
        0xF0, 0x70, 0x03, 0x68, 0x07, 0x50, 0x0F, 0xF7, 0xF4, 0x03, 0x04, //
        0xF0, 0x70, 0x14, 0x68, 0x07, 0x50, 0x0F, 0xF7, 0xF4, 0x14, 0x04,
    ];
    // Neutral, 1500 µs = 5C 0B: ANALOG_MESSAGE E0|3 for pin 3, EXTENDED_ANALOG F0 6F for pin 20.
    let neutral = [0xE3, 0x5C, 0x0B, 0xF0, 0x6F, 0x14, 0x5C, 0x0B, 0xF7];
    // Pin 3 to 1750 µs (56 0D); then pulses off at exit: SET_PIN_MODE output (01).
    let frame = [0xE3, 0x56, 0x0D];
    let off = [0xF4, 0x03, 0x01, 0xF4, 0x14, 0x01];
    assert_eq!(
        got,
        [&config[..], &neutral, &frame, &off].concat(),
        "{got:02x?}"
    );
}

#[test]
fn firmata_without_an_answer_writes_nothing_but_version_requests() {
    let (board, _slave, path) = pty();
    let (c, s) = settings(&format!(
        "[[output.servo]]\ncontroller = \"firmata\"\nport = {:?}\nhandshake_ms = 300\n[[output.servo.channel]]\nchannel = 3\nbone = \"base\"\n",
        path.display().to_string()
    ));
    let recorder = firmata_board(board, false);
    let mut out = ServoOutput::open(&s).unwrap();
    for _ in 0..20 {
        send(&mut out, &pose(&c.armature, &[("base", 45.0)]), 0.05);
        std::thread::sleep(Duration::from_millis(25));
    }
    let status = status_line(&out);
    out.finish();
    let got = recorder.join().unwrap();
    assert!(got.iter().all(|&b| b == 0xF9), "{got:02x?}");
    assert!(
        status.contains("not connected")
            && status.contains("no Firmata version report within 300 ms"),
        "{status}"
    );
}

/// A Maestro on a pseudo-terminal behind a link (as `/dev/serial/by-id/...` is), one channel
/// on the lamp's base, opened and at neutral: what the reopening tests start from.
struct Linked {
    dir: PathBuf,
    at: PathBuf,
    board: TTYPort,
    slave: TTYPort,
    config: Config,
    out: ServoOutput,
}

fn linked_maestro(name: &str, settings_toml: &str) -> Linked {
    let dir = std::env::temp_dir().join(format!("rigmap-servo-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let at = dir.join("maestro");
    let (mut board, slave, path) = pty();
    link(&path, &at);
    let (config, s) = settings(&format!(
        "[[output.servo]]\ncontroller = \"maestro\"\nport = {:?}\nerrors_every_ms = 0\n{settings_toml}\
         [[output.servo.channel]]\nchannel = 0\nbone = \"base\"\n",
        at.display().to_string()
    ));
    let out = ServoOutput::open(&s).unwrap();
    assert_eq!(
        read_n(&mut board, 4, Duration::from_secs(5)),
        [0x84, 0x00, 0x70, 0x2E]
    );
    wait_for("open", Duration::from_secs(2), || {
        out.writer().status().connected.load(Ordering::Relaxed)
    });
    Linked {
        dir,
        at,
        board,
        slave,
        config,
        out,
    }
}

fn link(to: &Path, at: &Path) {
    let tmp = at.with_extension("new");
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(to, &tmp).unwrap();
    std::fs::rename(&tmp, at).unwrap();
}

#[test]
fn a_vanished_port_is_reopened_and_the_puppet_eases_back_from_neutral() {
    let Linked {
        dir,
        at,
        mut board,
        slave,
        config: c,
        mut out,
    } = linked_maestro("vanished", "keepalive_ms = 60000\n");
    // Ease up to 90° (2000 µs) at the safe speed, then follow.
    let up = pose(&c.armature, &[("base", 90.0)]);
    for _ in 0..80 {
        send(&mut out, &up, 0.25);
    }
    wait_for("2000 µs", Duration::from_secs(2), || {
        out.pulses()[0].us() == 2000
    });
    let _ = read_all(&mut board, Duration::from_millis(100));
    // Unplugged.
    drop(board);
    drop(slave);
    let t = Instant::now();
    for _ in 0..100 {
        send(&mut out, &up, 0.02);
    }
    assert!(
        t.elapsed() < Duration::from_secs(1),
        "sending never waits for the port"
    );
    wait_for("the writer to notice", Duration::from_secs(3), || {
        !out.writer().status().connected.load(Ordering::Relaxed)
    });
    // Plugged in again, at a new pts behind the same link (as /dev/serial/by-id/... does).
    let (mut board, _slave, path) = pty();
    link(&path, &at);
    assert_eq!(
        read_n(&mut board, 4, Duration::from_secs(8)),
        [0x84, 0x00, 0x70, 0x2E],
        "neutral first"
    );
    wait_for("reopened", Duration::from_secs(2), || {
        out.writer().status().epoch.load(Ordering::Relaxed) == 2
    });
    // The frame loop sees the reopening and eases from neutral at the safe speed: 30 °/s ·
    // 1000/180 µs per ° · 0.1 s = 16.67 µs (1516.67 µs = 6067: 33 2F), not straight to 2000.
    send(&mut out, &up, 0.1);
    let got = read_n(&mut board, 4, Duration::from_secs(2));
    assert_eq!(got, [0x84, 0x00, 0x33, 0x2F], "{got:02x?}");
    assert!(status_line(&out).contains("connected"));
    out.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_wire_budget_is_the_bytes_of_a_full_frame_at_the_baud_rate() {
    let mut channels = String::new();
    for ch in 0..32 {
        channels += &format!("[[output.servo.channel]]\nchannel = {ch}\nbone = \"base\"\n");
    }
    let (_, s) = settings(&format!(
        "[[output.servo]]\ncontroller = \"ssc32\"\nport = \"/dev/null\"\nbaud = 9600\nrate_hz = 50\n{channels}"
    ));
    let b = Budget::of(&s.port);
    // "#<ch>P2000" is 7 bytes for channels 0–9, 8 for 10–31, then "T20\r": 250 bytes, 10 bits a
    // byte at 9600 baud: 260 ms, far beyond 20 ms.
    assert_eq!(b.bytes, 10 * 7 + 22 * 8 + 4);
    assert!((b.wire_ms - 250.0 * 10.0 / 9.6).abs() < 1e-9);
    assert!(!b.fits());
    let (_, s) = settings(&format!(
        "[[output.servo]]\ncontroller = \"maestro\"\nmodel = \"mini-maestro-24\"\nport = \"/dev/null\"\nbaud = 115200\n{}",
        channels
            .split("[[output.servo.channel]]")
            .take(25)
            .collect::<Vec<_>>()
            .join("[[output.servo.channel]]")
    ));
    // 24 channels in one Set Multiple Targets: 3 + 48 bytes, 4.4 ms at 115200.
    let b = Budget::of(&s.port);
    assert_eq!(b.bytes, 51);
    assert!(b.fits());
}

#[test]
fn servo_config_errors_name_the_channel_key_and_value() {
    let err = |servo: &str| {
        let text = format!("[armature]\nfile = \"armatures/lamp.toml\"\n\n{servo}");
        Config::from_str(
            &text,
            &root().join("config/rigmap.toml"),
            &Overrides::default(),
        )
        .unwrap_err()
        .to_string()
    };
    let head = "[[output.servo]]\ncontroller = \"ssc32\"\nport = \"/dev/ttyUSB0\"\n[[output.servo.channel]]\nchannel = 0\nbone = \"base\"\n";
    let e = err(&format!(
        "{head}[[output.servo.channel]]\nchannel = 3\nbone = \"base\"\nlimits_us = [2400.0, 900.0]\n"
    ));
    assert!(e.ends_with("rigmap.toml:13: output.servo[0].channel[1].limits_us = [2400, 900]: min must be below max"), "{e}");
    let e = err(&format!(
        "{head}[[output.servo.channel]]\nchannel = 3\nbone = \"base\"\nlimits_us = [400.0, 2000.0]\n"
    ));
    assert!(
        e.contains("limits_us = [400, 2000]: ssc32 takes 500 to 2500 µs"),
        "{e}"
    );
    let e = err(&format!(
        "{head}[[output.servo.channel]]\nchannel = 0\nbone = \"neck\"\n"
    ));
    assert!(
        e.contains("output.servo[0].channel[1].channel = 0: is given twice"),
        "{e}"
    );
    let e = err(&format!(
        "{head}[[output.servo.channel]]\nchannel = 32\nbone = \"neck\"\n"
    ));
    assert!(
        e.contains("channel = 32: ssc32 has channels 0 to 31"),
        "{e}"
    );
    let e = err(&format!(
        "{head}[[output.servo.channel]]\nchannel = 1\nbone = \"tail\"\n"
    ));
    assert!(
        e.contains("bone = \"tail\": not a bone of the armature \"lamp\""),
        "{e}"
    );
    let e = err(&format!(
        "{head}[[output.servo.channel]]\nchannel = 1\nbone = \"neck\"\nneutral_us = 2100.0\n"
    ));
    assert!(
        e.contains("neutral_us = 2100: must be within limits_us [1000, 2000]"),
        "{e}"
    );
    let e = err(
        "[[output.servo]]\ncontroller = \"ssc32\"\nport = \"/dev/ttyUSB0\"\nat_exit = \"home\"\n",
    );
    assert!(
        e.contains("at_exit = \"home\": only a Maestro has a home"),
        "{e}"
    );
    let e = err("[[output.servo]]\ncontroller = \"pca9685\"\nport = \"/dev/i2c-1\"\n");
    assert!(
        e.contains("controller = \"pca9685\": expected \"maestro\", \"ssc32\" or \"firmata\""),
        "{e}"
    );
    let e = err("[[output.servo]]\ncontroller = \"maestro\"\n");
    assert!(e.contains("output.servo[0].port = (missing)"), "{e}");
    let e = err(
        "[[output.servo]]\ncontroller = \"firmata\"\nport = \"/dev/ttyACM0\"\n[[output.servo.channel]]\nchannel = 9\nbone = \"base\"\nlimits_us = [500.0, 2400.0]\n",
    );
    assert!(
        e.contains("limits_us = [500, 2400]: firmata takes 544 to 4095 µs"),
        "{e}"
    );
    let e = err("[[output.osc]]\ndestinations = [\"nowhere\"]\n");
    assert!(
        e.contains("output.osc[0].destinations = \"nowhere\": expected host:port"),
        "{e}"
    );
    let e = err("[[output.osc]]\nrotation = \"both\"\naddress = \"/lamp/{bone}\"\n");
    assert!(e.contains("needs {kind} in the address"), "{e}");
}

/// Maestro compact Set Target commands in a byte stream: (channel, quarter-µs).
fn set_targets(bytes: &[u8]) -> Vec<(u8, u16)> {
    bytes
        .chunks(4)
        .map(|c| {
            assert_eq!(c[0], 0x84, "{bytes:02x?}");
            (c[1], u16::from(c[2]) | u16::from(c[3]) << 7)
        })
        .collect()
}

#[test]
fn rigmap_servo_moves_one_channel_slowly_and_stops_at_its_limit() {
    let (mut board, _slave, path) = pty();
    let dir = std::env::temp_dir().join(format!("rigmap-servo-cmd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("rigmap.toml");
    std::fs::write(
        &config,
        unlimited(&format!(
            "[armature]\nfile = {:?}\n\n[[output.servo]]\nname = \"lamp\"\ncontroller = \"maestro\"\nport = {:?}\nerrors_every_ms = 0\nat_exit = \"off\"\n\
             [[output.servo.channel]]\nchannel = 0\nbone = \"base\"\n[[output.servo.channel]]\nchannel = 1\nbone = \"neck\"\nlimits_us = [1100.0, 1900.0]\n",
            root().join("config/armatures/lamp.toml").display().to_string(),
            path.display().to_string()
        )),
    )
    .unwrap();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args([
            "servo",
            "--config",
            config.to_str().unwrap(),
            "--output",
            "lamp",
            "--channel",
            "1",
            "--pulse",
            "2500",
        ])
        .args(["--speed-deg-s", "90", "--hold", "0.2"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let bytes = read_all(&mut board, Duration::from_millis(1500));
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("2500.0 µs is beyond the limits; stopping at 1900 µs"),
        "{stdout}"
    );
    assert!(stdout.contains("at 1900 µs"), "{stdout}");
    let t = set_targets(&bytes);
    // Channel 1 alone, at neutral first (channel 0 is never told anything: it stays where it
    // is), then moving, never past 1900 µs, by at most 90 °/s · 1000/180 µs per ° = 500 µs/s,
    // at the default 50 Hz (10 µs a step), then pulses off. A step is the travel since the last
    // one: a loaded machine that holds the loop up makes a longer step, never more than a
    // quarter of a second's (125 µs), and the 400 µs still take many steps.
    assert!(t.iter().all(|(ch, _)| *ch == 1), "{t:?}");
    assert_eq!(t[0], (1, 6000));
    let running: Vec<(u8, u16)> = t[1..]
        .iter()
        .copied()
        .take_while(|(_, q)| *q != 0)
        .collect();
    let moves: Vec<u16> = running
        .iter()
        .filter(|(ch, _)| *ch == 1)
        .map(|(_, q)| *q)
        .collect();
    assert_eq!(*moves.last().unwrap(), 7600);
    assert!(moves.len() >= 10, "{moves:?}");
    let mut last = 6000;
    for q in &moves {
        assert!(
            *q >= last && *q <= 7600 && *q - last <= 4 * 125,
            "{moves:?}"
        );
        last = *q;
    }
    assert_eq!(t.last(), Some(&(1, 0)), "pulses off for channel 1 alone");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_keepalive_after_reopening_repeats_neutral_not_the_pose_from_before() {
    let Linked {
        dir,
        at,
        board,
        slave,
        config: c,
        mut out,
    } = linked_maestro("keepalive", "keepalive_ms = 300\nsafe_speed_deg_s = 360\n");
    let up = pose(&c.armature, &[("base", 90.0)]);
    for _ in 0..10 {
        send(&mut out, &up, 0.25);
    }
    wait_for("2000 µs", Duration::from_secs(2), || {
        out.pulses()[0].us() == 2000
    });
    std::thread::sleep(Duration::from_millis(100));
    drop(board);
    drop(slave);
    wait_for("the writer to notice", Duration::from_secs(3), || {
        !out.writer().status().connected.load(Ordering::Relaxed)
    });
    let (mut board, _slave, path) = pty();
    link(&path, &at);
    // Reopened at neutral; no frame comes; the keep-alives repeat neutral.
    let got = read_n(&mut board, 12, Duration::from_secs(8));
    assert_eq!(got, [0x84, 0x00, 0x70, 0x2E].repeat(3), "{got:02x?}");
    out.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A channel that names neither speed nor acceleration gets finite ones, and a Maestro is told
/// them at start, in its own units: Set Speed in 0.25 µs per 10 ms, Set Acceleration in
/// 0.25 µs per 10 ms per 80 ms (Pololu's Maestro guide, "Channel settings").
#[test]
fn a_channel_without_speed_or_acceleration_never_slams() {
    let text = "[[output.servo]]\ncontroller = \"maestro\"\nport = \"/dev/null\"\n\
                [[output.servo.channel]]\nchannel = 0\nbone = \"base\"\n";
    let c = Config::from_str(
        &format!("[armature]\nfile = \"armatures/lamp.toml\"\n\n{text}"),
        &root().join("config/rigmap.toml"),
        &Overrides::default(),
    )
    .unwrap();
    let OutputSettings::Servo(s) = &c.outputs[0] else {
        panic!()
    };
    let ch = &s.port.channels[0];
    assert_eq!(ch.speed_deg_s, Some(180.0));
    assert_eq!(ch.accel_deg_s2, Some(720.0));
    // 180 °/s over 1000 µs per 180°: 1000 µs/s = 10 µs per 10 ms = 40 units.
    let mut out = Vec::new();
    s.port.controller.start(&s.port.channels, &mut out);
    assert_eq!(&out[..4], [0x87, 0x00, 40, 0x00], "{out:02x?}");
    // 720 °/s² = 4000 µs/s² = 12.8 units of 312.5 µs/s².
    assert_eq!(&out[4..8], [0x89, 0x00, 13, 0x00], "{out:02x?}");
    // "unlimited", written out, is the only way to none.
    let c = Config::from_str(
        &format!(
            "[armature]\nfile = \"armatures/lamp.toml\"\n\n{}",
            unlimited(text)
        ),
        &root().join("config/rigmap.toml"),
        &Overrides::default(),
    )
    .unwrap();
    let OutputSettings::Servo(s) = &c.outputs[0] else {
        panic!()
    };
    assert_eq!(s.port.channels[0].speed_deg_s, None);
    let bad = Config::from_str(
        &format!("[armature]\nfile = \"armatures/lamp.toml\"\n\n{text}speed_deg_s = \"fast\"\n"),
        &root().join("config/rigmap.toml"),
        &Overrides::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        bad.contains(
            "speed_deg_s = \"fast\": expected a number between 1 and 5000, or \"unlimited\""
        ),
        "{bad}"
    );
}
