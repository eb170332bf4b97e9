//! `rigmap servo --calibrate` through a pseudo-terminal, keys scripted as a technician types
//! them, with a Maestro on a second pseudo-terminal: only the calibrated channel moves, never
//! faster than the calibration speed, held at its limits until `b`; the marks are written
//! into the config with its comments kept.

mod common;

use std::io::{Read, Write};
use std::os::fd::{AsRawFd, FromRawFd};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use common::board::{self, Kind};
use common::run::pty;
use common::*;
use rigmap::config::{Config, Overrides};
use rigmap::output::OutputSettings;

const UP: &str = "\x1b[A";
const DOWN: &str = "\x1b[B";
const RIGHT: &str = "\x1b[C";

fn stdio(fd: i32) -> Stdio {
    // SAFETY: dup of a descriptor this process owns; the Stdio owns the copy.
    unsafe { Stdio::from_raw_fd(libc::dup(fd)) }
}

#[test]
fn calibrating_jogs_one_channel_and_writes_its_marks_back() {
    let dir = std::env::temp_dir().join(format!("rigmap-calibrate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (board_side, _board_slave, port) = pty();
    let config = dir.join("lamp.toml");
    let text = format!(
        "# The lamp, being calibrated.\n[armature]\nfile = {:?}\n\n[[output.servo]]\nname = \"lamp\"\ncontroller = \"maestro\"\nport = {port:?}\n\n\
         [[output.servo.channel]]\nchannel = 1\nbone = \"lower_arm\"   # the hinge\nangle_deg = [-60.0, 60.0]\npulse_us = [1100.0, 1900.0]\nlimits_us = [1200.0, 1800.0]\n\n\
         [[output.servo.channel]]\nchannel = 2\nbone = \"upper_arm\"\n",
        armature("lamp.toml").display().to_string()
    );
    std::fs::write(&config, &text).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let (recorded, recorder) = board::record_shared(board_side, Kind::Maestro, stop.clone());

    let (term, term_slave, _) = pty();
    let mut keyboard = term.try_clone_native().unwrap();
    let fd = term_slave.as_raw_fd();
    let mut child = Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args([
            "servo",
            "--config",
            config.to_str().unwrap(),
            "--channel",
            "1",
        ])
        .args(["--calibrate", "--speed-deg-s", "90"])
        .stdin(stdio(fd))
        .stdout(stdio(fd))
        .stderr(stdio(fd))
        .spawn()
        .unwrap();
    drop(term_slave);
    // What the terminal shows, read as it comes so that rigmap never blocks writing it.
    let reading = Arc::new(AtomicBool::new(true));
    let screen = {
        let (mut term, reading) = (term, reading.clone());
        std::thread::spawn(move || {
            let mut all = Vec::new();
            let mut buf = [0u8; 1024];
            while reading.load(Ordering::Relaxed) {
                if let Ok(n) = term.read(&mut buf) {
                    all.extend_from_slice(&buf[..n]);
                }
            }
            String::from_utf8_lossy(&all).to_string()
        })
    };
    // 90°/s on 800 µs per 120°: 600 µs/s. Each jog waits for the servo to get there (the
    // marks are of where it stands), however slowly a loaded machine gets it there.
    let at = |us: f64| {
        let deadline = Instant::now() + Duration::from_secs(10);
        while recorded.lock().unwrap().last().map(|t| t.1) != Some(us) {
            assert!(Instant::now() < deadline, "never at {us} µs");
            std::thread::sleep(Duration::from_millis(10));
        }
    };
    let mut press = |keys: &str, settle_s: f64| {
        keyboard.write_all(keys.as_bytes()).unwrap();
        std::thread::sleep(Duration::from_secs_f64(settle_s));
    };
    at(1500.0);
    press("", 0.2);
    press(&UP.repeat(4), 0.0);
    at(1700.0);
    press("]", 0.1);
    press(&UP.repeat(6), 0.6); // held at the limit, 1800
    at(1800.0);
    press("b", 0.1);
    press(&UP.repeat(2), 0.0);
    at(1900.0); // past the old limit
    press("]", 0.1);
    press(&DOWN.repeat(12), 0.0);
    at(1300.0);
    press("[", 0.1);
    press(&UP.repeat(4), 0.0);
    at(1500.0);
    press(&RIGHT.repeat(4), 0.0);
    at(1520.0);
    press("n", 0.1);
    press("i", 0.1);
    press("w", 0.5);
    press("q", 0.5);
    let exit = (0..100).find_map(|_| {
        std::thread::sleep(Duration::from_millis(50));
        child.try_wait().unwrap()
    });
    reading.store(false, Ordering::Relaxed);
    let shown = screen.join().unwrap();
    let status = exit.unwrap_or_else(|| {
        let _ = child.kill();
        panic!("rigmap servo --calibrate did not leave on q:\n{shown}")
    });
    assert!(status.success(), "{shown}");
    std::thread::sleep(Duration::from_millis(300));
    stop.store(true, Ordering::Relaxed);
    recorder.join().unwrap();
    let timed = std::mem::take(&mut *recorded.lock().unwrap());
    let targets: Vec<(u8, f64)> = timed.iter().map(|t| (t.0, t.1)).collect();

    // Only channel 1; up to 1800 and held there until `b`, then to 1900 at most.
    assert!(targets.iter().all(|(ch, _)| *ch == 1), "{targets:?}");
    let pulses: Vec<f64> = targets.iter().map(|t| t.1).filter(|&us| us > 0.0).collect();
    assert_eq!(
        pulses.first(),
        Some(&1500.0),
        "starts at neutral: {pulses:?}"
    );
    // Six steps up from 1700 stop at the limit (they would reach 2000); after `b`, two more
    // from there reach 1900, no farther.
    let past = pulses
        .iter()
        .position(|&us| us > 1800.0)
        .expect("past the limit after b");
    assert_eq!(pulses[past - 1], 1800.0, "stopped at the limit: {pulses:?}");
    assert!(pulses.iter().all(|&us| us <= 1900.0), "{pulses:?}");
    // 600 µs/s: between any two targets, at most 600 µs/s times the time between them (as
    // they arrived, with 60 ms of slack for the reader: two targets it read at once),
    // however the frames were spaced.
    let moving: Vec<_> = timed.iter().filter(|t| t.1 > 0.0).collect();
    for w in moving.windows(2) {
        let dt = w[1].2.duration_since(w[0].2).as_secs_f64();
        let step = (w[1].1 - w[0].1).abs();
        assert!(step <= 600.0 * (dt + 0.06) + 1.0, "{step} µs in {dt:.3} s");
    }

    let written = std::fs::read_to_string(&config).unwrap();
    assert!(
        written.starts_with("# The lamp, being calibrated."),
        "{written}"
    );
    assert!(
        written.contains("bone = \"lower_arm\"   # the hinge"),
        "{written}"
    );
    let c = Config::load(&config, &Overrides::default()).unwrap();
    let OutputSettings::Servo(s) = &c.outputs[0] else {
        panic!("{:?}", c.outputs)
    };
    let ch = &s.port.channels[0];
    assert_eq!(ch.channel, 1);
    assert_eq!((ch.limits.min_us(), ch.limits.max_us()), (1300.0, 1900.0));
    assert_eq!((ch.neutral_us, ch.trim_us, ch.invert), (1520.0, 20.0, true));
    let other = &s.port.channels[1];
    assert_eq!(
        (other.channel, other.invert, other.trim_us),
        (2, false, 0.0)
    );
    assert!(shown.contains("wrote limits_us = [1300, 1900]"), "{shown}");
    std::fs::remove_dir_all(dir).ok();
}
