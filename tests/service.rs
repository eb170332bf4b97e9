//! `rigmap run` end to end, the real binary: OSC skeletons from python-osc in, servo bytes on a
//! pseudo-terminal and OSC bundles at a python-osc or oscdump receiver out; tracking loss;
//! SIGTERM; SIGHUP with a broken and a good config; e-stop from strangers and from allowed
//! addresses; systemd's notify protocol on a socket the test listens on; the built-in default.

mod common;

use std::net::UdpSocket;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use common::run::*;
use common::*;

fn scratch(name: &str) -> tempfile::TempDir {
    common::scratch("service", name)
}

fn lamp() -> String {
    root()
        .join("config/armatures/lamp.toml")
        .display()
        .to_string()
}

/// python-osc's receiver (tests/peers/osc_recv.py), ready once it printed "ready".
fn python_receiver(port: u16, seconds: f64) -> Option<(Child, Receiver<String>)> {
    let python = python_with("pythonosc", "pip install python-osc")?;
    let mut child = Command::new(python)
        .arg(root().join("tests/peers/osc_recv.py"))
        .args([port.to_string(), seconds.to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let rx = lines(child.stdout.take().unwrap());
    assert_eq!(rx.recv_timeout(Duration::from_secs(10)).unwrap(), "ready");
    Some((child, rx))
}

/// (address, args) of every message received so far.
/// Messages as they come, until `enough` says so (or 10 s have passed).
fn messages_until(
    rx: &Receiver<String>,
    enough: impl Fn(&[(String, Vec<serde_json::Value>)]) -> bool,
) -> Vec<(String, Vec<serde_json::Value>)> {
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut m = Vec::new();
    while Instant::now() < deadline && !enough(&m) {
        std::thread::sleep(Duration::from_millis(20));
        m.extend(messages(rx));
    }
    m
}

fn messages(rx: &Receiver<String>) -> Vec<(String, Vec<serde_json::Value>)> {
    rx.try_iter()
        .flat_map(|l| {
            let v: serde_json::Value = serde_json::from_str(&l).unwrap();
            v["messages"]
                .as_array()
                .unwrap()
                .iter()
                .map(|m| {
                    (
                        m["address"].as_str().unwrap().to_string(),
                        m["args"].as_array().unwrap().clone(),
                    )
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

fn sender(port: u16, args: &[&str]) -> Option<Child> {
    let python = python_with("pythonosc", "pip install python-osc")?;
    Some(
        Command::new(python)
            .arg(root().join("tests/peers/osc_send.py"))
            .arg(port.to_string())
            .args(args)
            .stdout(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

/// A quaternion's angle, degrees.
fn angle_deg(q: &[serde_json::Value]) -> f64 {
    2.0 * q[0].as_f64().unwrap().abs().min(1.0).acos().to_degrees()
}

#[test]
fn osc_in_drives_servos_and_osc_out_then_holds_eases_to_neutral_and_stops_cleanly() {
    let (input, out) = (free_port(), free_port());
    let Some((mut recv, osc)) = python_receiver(out, 60.0) else {
        return;
    };
    let (mut board, _slave, pts) = pty();
    let tmp = scratch("follow");
    let dir = tmp.path();
    let config = dir.join("rigmap.toml");
    std::fs::write(
        &config,
        format!(
            "[armature]\nfile = {:?}\n\n[source]\nkind = \"osc\"\nbind = \"127.0.0.1:{input}\"\ncoordinates = \"millimetres\"\n\n\
             [retarget.filter]\npositions = false\n\n\
             [[output.osc]]\ndestinations = [\"127.0.0.1:{out}\"]\naddress = \"/lamp/{{bone}}\"\n\n\
             [[output.servo]]\ncontroller = \"maestro\"\nport = {pts:?}\nerrors_every_ms = 0\nkeepalive_ms = 60000\nsafe_speed_deg_s = 90\n\
             [[output.servo.channel]]\nchannel = 0\nbone = \"base\"\naxis = \"z\"\nangle_deg = [-90.0, 90.0]\npulse_us = [1000.0, 2000.0]\n\n\
             [safety]\nlost_after_ms = 300\nhold_ms = 800\nstop_ms = 3000\n",
            lamp()
        ),
    )
    .unwrap();
    let mut r = Rigmap::start(&["run", "--config", config.to_str().unwrap()], &[]);
    r.wait_log("running", Duration::from_secs(10));
    // Neutral first, and only that: 1500 µs = 6000 quarter-µs.
    assert_eq!(
        first_targets(&mut board, Duration::from_secs(5)),
        [(0, 6000)]
    );
    // The performer in a T-pose for a second, then the left arm (which drives the base) up 60°.
    let Some(mut s) = sender(input, &["arm", "1.0", "0", "60"]) else {
        return;
    };
    // Until the sender has sent its last, however long python took to start.
    let mut moving = targets_until(
        &mut board,
        |_| s.try_wait().unwrap().is_some(),
        Duration::from_secs(10),
    );
    moving.extend(targets_for(&mut board, Duration::from_millis(100)));
    assert!(s.wait().unwrap().success());
    r.wait_log("following", Duration::from_secs(1));
    let sent: Vec<u16> = moving.iter().map(|(_, q)| *q).collect();
    // T-pose: the base at rest. Arm up 60°: the base turns by 60° about its z: 1500 ± 333 µs.
    let last = *sent.last().unwrap();
    assert!((f64::from(last) / 4.0 - 1500.0).abs() > 300.0, "{sent:?}");
    assert!((f64::from(last) / 4.0 - 1500.0).abs() < 370.0, "{sent:?}");
    // It eased there at the safe speed (90 °/s: 500 µs/s, 2000 quarter-µs/s), never jumping: a
    // step is the travel since the last, at most a quarter of a second's (500 quarter-µs) however
    // long a loaded machine holds the loop up, where the move is 1333.
    for w in sent.windows(2) {
        assert!(w[0].abs_diff(w[1]) <= 500, "a jump: {sent:?}");
    }
    assert!(sent.len() >= 8, "in a few steps: {sent:?}");
    let m = messages(&osc);
    let base: Vec<f64> = m
        .iter()
        .filter(|(a, _)| a == "/lamp/base")
        .map(|(_, q)| angle_deg(q))
        .collect();
    assert!(base.len() > 30, "{} base messages", base.len());
    assert!(base.iter().take(10).all(|a| *a < 5.0), "{base:?}");
    assert!((base.last().unwrap() - 60.0).abs() < 5.0, "{base:?}");

    // The performer is gone: hold for 0.3 + 0.8 s, then ease to neutral.
    let t = Instant::now();
    let after = targets_for(&mut board, Duration::from_millis(2500));
    r.wait_log("holding", Duration::from_secs(1));
    r.wait_log("resting", Duration::from_secs(1));
    assert!(!after.is_empty(), "it eased to neutral");
    assert_eq!(after.last().unwrap().1, 6000, "{after:?}");
    for w in after.windows(2) {
        assert!(w[0].1.abs_diff(w[1].1) <= 500, "a jump: {after:?}");
    }
    assert!(t.elapsed() >= Duration::from_millis(1100));

    // SIGTERM: already at neutral, so pulses off at once, then exit 0.
    r.signal("TERM");
    let status = r.wait_exit(Duration::from_secs(5));
    assert!(status.success(), "{status}");
    assert_eq!(
        targets_for(&mut board, Duration::from_millis(200)),
        [(0, 0)]
    );
    r.wait_log("stopped", Duration::from_secs(1));
    let _ = recv.kill();
}

fn demo_config(dir: &Path, out: u16, address: &str, extra: &str) -> PathBuf {
    let config = dir.join("rigmap.toml");
    std::fs::write(
        &config,
        format!("[armature]\nfile = {:?}\n\n[[output.osc]]\ndestinations = [\"127.0.0.1:{out}\"]\naddress = \"{address}\"\n{extra}", lamp()),
    )
    .unwrap();
    config
}

#[test]
fn sighup_keeps_the_running_config_when_the_new_one_is_broken_and_applies_a_good_one() {
    let out = free_port();
    let Some((mut recv, osc)) = python_receiver(out, 60.0) else {
        return;
    };
    let tmp = scratch("reload");
    let dir = tmp.path();
    let config = demo_config(dir, out, "/a/{bone}", "");
    let mut r = Rigmap::start(&["run", "--config", config.to_str().unwrap()], &[]);
    r.wait_log("running", Duration::from_secs(10));
    let sent =
        |m: &[(String, Vec<serde_json::Value>)], address: &str| m.iter().any(|(a, _)| a == address);
    assert!(sent(
        &messages_until(&osc, |m| sent(m, "/a/base")),
        "/a/base"
    ));

    // A broken config: the error is logged with its line, the old one keeps running.
    std::fs::write(&config, format!("[armature]\nfile = {:?}\n\n[[output.osc]]\ndestinations = [\"127.0.0.1:{out}\"]\nrotation = \"sideways\"\n", lamp())).unwrap();
    r.signal("HUP");
    let e = r.wait_log("reload:", Duration::from_secs(5));
    assert!(
        e.contains("rigmap.toml:6: output.osc[0].rotation = \"sideways\"")
            && e.contains("still running"),
        "{e}"
    );
    let _ = messages(&osc);
    assert!(
        sent(&messages_until(&osc, |m| sent(m, "/a/base")), "/a/base"),
        "still sending after the broken reload"
    );

    // A good one: applied at a frame boundary, without remapping (same armature and mapping).
    demo_config(dir, out, "/b/{bone}", "");
    r.signal("HUP");
    r.wait_log("applied", Duration::from_secs(5));
    assert!(
        !r.seen.iter().any(|l| l.contains("mapped again")),
        "{:?}",
        r.seen
    );
    // From the first frame with the new addresses on, none with the old.
    let mut m = messages_until(&osc, |m| sent(m, "/b/base"));
    std::thread::sleep(Duration::from_millis(400));
    m.extend(messages(&osc));
    let first = m.iter().position(|(a, _)| a == "/b/base");
    assert!(
        first.is_some_and(|k| !sent(&m[k..], "/a/base")),
        "{:?}",
        &m[..m.len().min(5)]
    );
    r.signal("TERM");
    assert!(r.wait_exit(Duration::from_secs(10)).success());
    let _ = recv.kill();
}

fn estop(from: &str, to: u16, on: i32) {
    let s = UdpSocket::bind((from, 0)).unwrap();
    let m = rosc::encoder::encode(&rosc::OscPacket::Message(rosc::OscMessage {
        addr: "/rigmap/estop".into(),
        args: vec![rosc::OscType::Int(on)],
    }))
    .unwrap();
    s.send_to(&m, ("127.0.0.1", to)).unwrap();
}

/// A control message from python-osc (tests/peers/osc_control.py), signed with `secret` when
/// given, at `stamp_ms` when given; returns the stamp used.
fn python_control(
    to: u16,
    command: &str,
    secret: Option<&str>,
    stamp_ms: Option<&str>,
) -> Option<String> {
    let python = python_with("pythonosc", "pip install python-osc")?;
    let out = Command::new(python)
        .arg(root().join("tests/peers/osc_control.py"))
        .args(["127.0.0.1", &to.to_string(), command])
        .args(secret)
        .args(stamp_ms)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(String::from_utf8(out.stdout).unwrap().trim().to_string())
}

#[test]
fn estop_from_a_stranger_is_ignored_engaging_is_open_to_allowed_hosts_and_releasing_needs_the_secret()
 {
    let control = free_port();
    let (mut board, _slave, pts) = pty();
    let tmp = scratch("estop");
    let dir = tmp.path();
    let secret = "correct horse battery staple";
    let config = demo_config(
        dir,
        free_port(),
        "/x/{bone}",
        &format!(
            "[service]\ncontrol = \"127.0.0.1:{control}\"\nallow = [\"127.0.0.1\"]\nsecret = {secret:?}\n\n\
             [[output.servo]]\ncontroller = \"maestro\"\nport = {pts:?}\nerrors_every_ms = 0\nkeepalive_ms = 60000\n\
             [[output.servo.channel]]\nchannel = 0\nbone = \"shade\"\naxis = \"x\"\nspeed_deg_s = 360\n\
             [[output.servo.channel]]\nchannel = 1\nbone = \"shade\"\naxis = \"y\"\nspeed_deg_s = 360\n\
             [[output.servo.channel]]\nchannel = 2\nbone = \"shade\"\naxis = \"z\"\nspeed_deg_s = 360\n"
        ),
    );
    let mut r = Rigmap::start(&["run", "--config", config.to_str().unwrap()], &[]);
    r.wait_log("following", Duration::from_secs(10));
    // The demo performer waves: the servo moves.
    std::thread::sleep(Duration::from_millis(1500));
    assert!(targets_for(&mut board, Duration::from_millis(500)).len() > 5);
    // From 127.0.0.2, not allowed: ignored.
    estop("127.0.0.2", control, 1);
    r.wait_log(
        "from 127.0.0.2: the host is not in [service] allow",
        Duration::from_secs(2),
    );
    assert!(
        targets_for(&mut board, Duration::from_millis(500)).len() > 5,
        "still moving"
    );
    // From 127.0.0.1, unsigned: motion stops (servos hold their pulse).
    estop("127.0.0.1", control, 1);
    r.wait_log(
        "e-stop (control message): motion stopped",
        Duration::from_secs(2),
    );
    // What the servo's writer had in hand before the stop may still come.
    let _ = targets_for(&mut board, Duration::from_millis(300));
    assert_eq!(
        targets_for(&mut board, Duration::from_millis(800)),
        [],
        "no motion under e-stop"
    );
    // An unsigned release is refused: still stopped.
    estop("127.0.0.1", control, 0);
    r.wait_log(
        "unauthenticated release was refused",
        Duration::from_secs(2),
    );
    assert_eq!(targets_for(&mut board, Duration::from_millis(500)), []);
    // A release signed by python-osc with the wrong secret is refused too ...
    let Some(_) = python_control(control, "release", Some("not the secret at all"), None) else {
        return;
    };
    r.wait_log("its MAC is wrong", Duration::from_secs(2));
    assert_eq!(targets_for(&mut board, Duration::from_millis(500)), []);
    // ... and with the secret it releases: moving again, easing in.
    let stamp = python_control(control, "release", Some(secret), None).unwrap();
    r.wait_log("e-stop released", Duration::from_secs(2));
    assert!(
        !targets_for(&mut board, Duration::from_millis(800)).is_empty(),
        "moving again"
    );
    // The same signed release, replayed after another stop: refused.
    estop("127.0.0.1", control, 1);
    r.wait_new_log("e-stop (control message)", Duration::from_secs(5));
    python_control(control, "release", Some(secret), Some(&stamp)).unwrap();
    r.wait_log("a replay", Duration::from_secs(2));
    let _ = targets_for(&mut board, Duration::from_millis(300));
    assert_eq!(targets_for(&mut board, Duration::from_millis(500)), []);
    python_control(control, "release", Some(secret), None).unwrap();
    r.wait_new_log("e-stop released", Duration::from_secs(5));
    assert!(!targets_for(&mut board, Duration::from_millis(800)).is_empty());
    // SIGUSR1 engages at the box: a signed release from the network cannot undo it ...
    r.signal("USR1");
    r.wait_new_log("e-stop (signal)", Duration::from_secs(5));
    let _ = targets_for(&mut board, Duration::from_millis(300));
    python_control(control, "release", Some(secret), None).unwrap();
    r.wait_log("released only there", Duration::from_secs(2));
    assert_eq!(targets_for(&mut board, Duration::from_millis(600)), []);
    // ... SIGUSR2 does.
    r.signal("USR2");
    assert!(!targets_for(&mut board, Duration::from_millis(800)).is_empty());
    // SIGTERM eases to neutral, then pulses off.
    r.signal("TERM");
    assert!(r.wait_exit(Duration::from_secs(10)).success());
    let t = targets_for(&mut board, Duration::from_millis(300));
    assert_eq!(
        t[t.len() - 3..],
        [(0, 0), (1, 0), (2, 0)],
        "pulses off last: {t:?}"
    );
}

#[test]
fn systemd_hears_ready_watchdog_status_and_stopping() {
    let tmp = scratch("notify");
    let dir = tmp.path();
    let socket_path = dir.join("notify.sock");
    let socket = UnixDatagram::bind(&socket_path).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let config = demo_config(dir, free_port(), "/x/{bone}", "");
    let mut r = Rigmap::start(
        &["run", "--config", config.to_str().unwrap()],
        &[
            ("NOTIFY_SOCKET", socket_path.to_str().unwrap()),
            ("WATCHDOG_USEC", "400000"),
        ],
    );
    let mut got: Vec<String> = Vec::new();
    let mut buf = [0u8; 1024];
    let deadline = Instant::now() + Duration::from_secs(10);
    let following = |got: &[String]| {
        got.iter()
            .any(|m| m.starts_with("STATUS=") && m.contains("following"))
    };
    while Instant::now() < deadline
        && !(got.iter().filter(|m| *m == "WATCHDOG=1").count() >= 3 && following(&got))
    {
        if let Ok(n) = socket.recv(&mut buf) {
            got.push(String::from_utf8_lossy(&buf[..n]).into_owned());
        }
    }
    assert_eq!(
        got.iter()
            .find(|m| !m.starts_with("STATUS="))
            .map(String::as_str),
        Some("READY=1"),
        "READY first: {got:?}"
    );
    assert!(
        got.iter().filter(|m| *m == "WATCHDOG=1").count() >= 3,
        "{got:?}"
    );
    let status = got
        .iter()
        .find(|m| m.starts_with("STATUS=") && m.contains("following"))
        .unwrap_or_else(|| panic!("{got:?}"));
    assert!(
        status.starts_with("STATUS=demo | 1 | following |") && status.contains("fps"),
        "{status}"
    );
    r.signal("TERM");
    let mut stopping = false;
    let deadline = Instant::now() + Duration::from_secs(5);
    while Instant::now() < deadline && !stopping {
        if let Ok(n) = socket.recv(&mut buf) {
            stopping = &buf[..n] == b"STOPPING=1";
        }
    }
    assert!(stopping);
    assert!(r.wait_exit(Duration::from_secs(10)).success());
}

#[test]
fn the_built_in_default_runs_the_demo_to_osc_and_set_changes_any_key() {
    let port = free_port();
    let Some((mut recv, osc)) = python_receiver(port, 60.0) else {
        return;
    };
    // No --config, no $RIGMAP_CONFIG, no /etc/rigmap: the built-in default, its OSC destination
    // changed with --set.
    if Path::new("/etc/rigmap/rigmap.toml").exists() {
        eprintln!("/etc/rigmap/rigmap.toml exists here; testing with --config instead");
        return;
    }
    let dest = format!("output.osc.0.destinations=[\"127.0.0.1:{port}\"]");
    let mut r = Rigmap::start(
        &[
            "run",
            "--set",
            &dest,
            "--set",
            "retarget.mode=match",
            "--set",
            "service.status_osc=true",
        ],
        &[],
    );
    r.wait_log(
        "starting with the built-in default config",
        Duration::from_secs(5),
    );
    r.wait_log(
        "lamp (5 bones, 5 driven, match mode)",
        Duration::from_secs(5),
    );
    r.wait_log("following", Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(700));
    let m = messages(&osc);
    for bone in ["base", "lower_arm", "upper_arm", "neck", "shade"] {
        let address = format!("/rigmap/lamp/{bone}/quat");
        assert!(
            m.iter().any(|(a, q)| *a == address && q.len() == 4),
            "{address}"
        );
    }
    std::thread::sleep(Duration::from_millis(1200));
    let m = messages(&osc);
    let status = m
        .iter()
        .find(|(a, _)| a == "/rigmap/status")
        .unwrap_or_else(|| panic!("no /rigmap/status"));
    assert_eq!(status.1[0], "following");
    assert_eq!(status.1[1], 1);
    // Frames a second, counted over the last second: at the performer's 30 in one of them at
    // least, however loaded the machine.
    let fps: Vec<f64> = m
        .iter()
        .filter(|(a, _)| a == "/rigmap/status")
        .filter_map(|(_, q)| q[2].as_f64())
        .collect();
    assert!(fps.iter().any(|f| *f > 20.0), "{fps:?}");
    r.signal("INT");
    assert!(r.wait_exit(Duration::from_secs(10)).success());
    // A bad --set is an error naming it.
    let mut bad = Rigmap::start(&["run", "--set", "output.osc.7.rate_hz=10"], &[]);
    assert!(!bad.wait_exit(Duration::from_secs(5)).success());
    assert!(
        bad.seen
            .iter()
            .any(|l| l.contains("--set output.osc.7.rate_hz=10: output.osc has 1 tables")),
        "{:?}",
        bad.seen
    );
    let _ = recv.kill();
}

#[test]
fn check_prints_the_mapping_channels_and_budget_and_names_errors() {
    let o = Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args([
            "check",
            "--config",
            root()
                .join("config/examples/lamp-maestro.toml")
                .to_str()
                .unwrap(),
        ])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("lamp-maestro.toml: valid"), "{out}");
    assert!(
        out.contains(
            "output servo lamp (maestro on usb 1ffb:008a, 115200 baud, 50 Hz, at_exit = \"off\"): frame"
        ),
        "{out}"
    );
    assert!(out.contains("channel   0: base axis twist -90..90° → 1000..2000 µs, trim 0, neutral 1500 µs, limits 1050..1950 µs, ≤ 120 °/s, ≤ 600 °/s²"), "{out}");
    assert!(
        out.contains("channel   2: upper_arm axis x inverted"),
        "{out}"
    );
    // In the TOML's own words, not Rust's.
    assert!(out.contains("safety: lost_after_ms = 500, hold_ms = 2000, then neutral; stop_ms = 5000; estop = \"hold\""), "{out}");
    assert!(
        !out.contains("Settings {") && !out.contains("Some("),
        "{out}"
    );
    let tmp = scratch("check");
    let dir = tmp.path();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        format!("[armature]\nfile = {:?}\n[safety]\nhold_ms = -5\n", lamp()),
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args(["check", "--config", bad.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("bad.toml:4: safety.hold_ms = -5: must be between 0 and 600000"),
        "{err}"
    );
}

#[test]
fn doctor_says_what_is_wrong_and_how_to_fix_it() {
    let doctor = |config: &Path| {
        let o = Command::new(env!("CARGO_BIN_EXE_rigmap"))
            .args(["doctor", "--config", config.to_str().unwrap()])
            .output()
            .unwrap();
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
        )
    };
    // A Maestro by USB id that is not plugged in, an OSC port already taken.
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let tmp = scratch("doctor");
    let dir = tmp.path();
    let config = dir.join("rigmap.toml");
    std::fs::write(
        &config,
        format!(
            "[armature]\nfile = {:?}\n[source]\nkind = \"osc\"\nbind = \"{}\"\n\
             [[output.servo]]\nname = \"lamp\"\ncontroller = \"maestro\"\nusb = \"1ffb:008a\"\nserial = \"NOSUCH\"\n",
            lamp(),
            taken.local_addr().unwrap()
        ),
    )
    .unwrap();
    let (ok, out) = doctor(&config);
    assert!(!ok, "{out}");
    assert!(out.contains("ok       config"), "{out}");
    assert!(
        out.contains("PROBLEM  servo lamp: no serial port on USB 1ffb:008a with serial NOSUCH"),
        "{out}"
    );
    assert!(
        out.contains(&format!(
            "PROBLEM  OSC input port {}",
            taken.local_addr().unwrap()
        )),
        "{out}"
    );
    assert!(out.contains("fix: another program holds it"), "{out}");
    // A controller on a pseudo-terminal this user may open, a free port: all good.
    let (_board, _slave, pts) = pty();
    std::fs::write(
        &config,
        format!(
            "[armature]\nfile = {:?}\n[source]\nkind = \"osc\"\nbind = \"127.0.0.1:{}\"\n\
             [[output.servo]]\nname = \"lamp\"\ncontroller = \"maestro\"\nport = {pts:?}\n",
            lamp(),
            free_port()
        ),
    )
    .unwrap();
    let (ok, out) = doctor(&config);
    assert!(ok, "{out}");
    assert!(
        out.contains(&format!("ok       servo lamp: may open {pts}"))
            && out.ends_with("all good\n"),
        "{out}"
    );
    // A Kinect config: the first thing said is whether this build can open a Kinect at all.
    std::fs::write(
        &config,
        format!(
            "[armature]\nfile = {:?}\n[source]\nkind = \"kinect\"\n",
            lamp()
        ),
    )
    .unwrap();
    let (ok, out) = doctor(&config);
    assert!(!ok, "{out}");
    let first_check = out.lines().nth(1).unwrap_or_default();
    if cfg!(feature = "kinect") {
        assert_eq!(
            first_check, "ok       this rigmap is built with the kinect feature",
            "{out}"
        );
    } else {
        assert!(
            first_check.starts_with("PROBLEM  this rigmap is built without the kinect feature")
                && out.contains("--features kinect"),
            "{out}"
        );
    }
}

#[test]
fn a_reload_that_changes_a_servo_output_takes_over_its_pulses_instead_of_jumping_to_neutral() {
    let (mut board, _slave, pts) = pty();
    let tmp = scratch("reload-servo");
    let dir = tmp.path();
    let servo = |speed: u32| {
        format!(
            "[[output.servo]]\ncontroller = \"maestro\"\nport = {pts:?}\nerrors_every_ms = 0\nkeepalive_ms = 60000\nsafe_speed_deg_s = 360\n\
             [[output.servo.channel]]\nchannel = 0\nbone = \"shade\"\naxis = \"x\"\nspeed_deg_s = {speed}\n\
             [[output.servo.channel]]\nchannel = 1\nbone = \"shade\"\naxis = \"z\"\nspeed_deg_s = {speed}\n"
        )
    };
    let config = demo_config(dir, free_port(), "/x/{bone}", &servo(300));
    let mut r = Rigmap::start(&["run", "--config", config.to_str().unwrap()], &[]);
    r.wait_log("following", Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(1500));
    let before = targets_for(&mut board, Duration::from_millis(300));
    let last = |t: &[(u8, u16)], ch: u8| t.iter().rev().find(|(c, _)| *c == ch).map(|(_, q)| *q);
    let (a0, a1) = (last(&before, 0).unwrap(), last(&before, 1));
    assert!(
        a0 != 6000 || a1 != Some(6000),
        "the demo moves the shade: {before:?}"
    );
    // Another speed: the servo output is replaced, its port reopened.
    demo_config(dir, free_port(), "/x/{bone}", &servo(200));
    r.signal("HUP");
    r.wait_log("applied", Duration::from_secs(5));
    let after = targets_for(&mut board, Duration::from_millis(800));
    // The new output's first targets are the pulses the old one left, not neutral.
    let first0 = after
        .iter()
        .find(|(c, _)| *c == 0)
        .map(|(_, q)| *q)
        .unwrap();
    assert!(
        first0.abs_diff(a0) < 1000,
        "took over at {first0} from {a0}: {after:?}"
    );
    r.wait_log(
        "2 channels at the pulses taken over",
        Duration::from_secs(2),
    );
    r.signal("TERM");
    assert!(r.wait_exit(Duration::from_secs(10)).success());
}
