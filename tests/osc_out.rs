//! OSC output decoded by independent implementations: liblo's `oscdump` and python-osc. The
//! lamp driven by the demo performer; the tests check addresses, type tags, values against the
//! poses rigmap computed, bundle time tags, parameters, OSCeleton passthrough, the packet size
//! limit, the rate limit, and that a destination with no listener is counted, not fatal.

mod common;

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use common::*;
use rigmap::config::{Config, Overrides};
use rigmap::output::{self, AnyOutput, Output, OutputFrame};
use rigmap::pipeline::Pipeline;
use rigmap::retarget::Pose;
use rigmap::safety::Intent;
use rigmap::source::Event;
use rigmap::source::demo::pose_at;

fn config(outputs: &str) -> Config {
    let text = format!("[armature]\nfile = \"armatures/lamp.toml\"\n\n{outputs}");
    Config::from_str(
        &text,
        &root().join("config/rigmap.toml"),
        &Overrides::default(),
    )
    .unwrap()
}

/// Drives the outputs with `frames` demo frames, `gap` apart; returns the poses sent.
fn drive(c: &Config, outputs: &mut [AnyOutput], frames: usize, gap: Duration) -> Vec<Pose> {
    let mut p = Pipeline::new(c);
    let mut poses = Vec::new();
    for o in outputs.iter_mut() {
        o.event(&Event::UserFound(1));
    }
    for k in 0..frames {
        let human = pose_at(4.0 + k as f64 / 30.0);
        let pose = p.retargeter.step(&human).clone();
        for o in outputs.iter_mut() {
            o.send(&OutputFrame {
                pose: &pose,
                human: Some(&human),
                dt_s: 1.0 / 30.0,
                intent: Intent::Follow,
                pulses_off: false,
            });
        }
        poses.push(pose);
        std::thread::sleep(gap);
    }
    for o in outputs.iter_mut() {
        o.event(&Event::UserLost(1));
    }
    poses
}

/// A receiver that is ready once it has printed what it got of a probe.
struct Receiver {
    child: Child,
    lines: std::sync::mpsc::Receiver<String>,
    port: u16,
}

/// An OSC message with no arguments, encoded.
fn lone_message(addr: &str) -> Vec<u8> {
    rosc::encoder::encode(&rosc::OscPacket::Message(rosc::OscMessage {
        addr: addr.into(),
        args: vec![],
    }))
    .unwrap()
}

impl Receiver {
    fn spawn(mut cmd: Command, ready: &str, port: u16) -> Receiver {
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut err = child.stderr.take().unwrap();
        let out = child.stdout.take().unwrap();
        let (tx, lines) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        let mut r = Receiver { child, lines, port };
        // Probe until the receiver shows it is listening.
        let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
        let msg = lone_message("/probe");
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            let exited = r.child.try_wait().unwrap();
            if exited.is_some() || Instant::now() > deadline {
                let _ = r.child.kill();
                let mut said = String::new();
                let _ = std::io::Read::read_to_string(&mut err, &mut said);
                panic!("the receiver never came up on port {port} ({exited:?}): {said}");
            }
            let _ = probe.send_to(&msg, ("127.0.0.1", port));
            if let Ok(l) = r.lines.recv_timeout(Duration::from_millis(100))
                && l.contains(ready)
            {
                break;
            }
        }
        // Drain probes still in flight.
        std::thread::sleep(Duration::from_millis(200));
        while r.lines.try_recv().is_ok() {}
        r
    }

    /// Every line the receiver printed for what was sent before: after `settle`, a last
    /// message is sent behind it and read back, however slow the receiver is.
    fn collect(mut self, settle: Duration) -> Vec<String> {
        std::thread::sleep(settle);
        let end = UdpSocket::bind("127.0.0.1:0").unwrap();
        let msg = lone_message("/end-of-test");
        let deadline = Instant::now() + Duration::from_secs(10);
        let mut lines = Vec::new();
        'read: while Instant::now() < deadline {
            let _ = end.send_to(&msg, ("127.0.0.1", self.port));
            while let Ok(l) = self.lines.recv_timeout(Duration::from_millis(200)) {
                if l.contains("/end-of-test") {
                    break 'read;
                }
                lines.push(l);
            }
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        lines.retain(|l| !l.contains("/probe"));
        lines
    }
}

fn oscdump(port: u16) -> Option<Receiver> {
    let tool = peer("oscdump", "apt-get install liblo-tools")?;
    let mut cmd = Command::new(tool);
    cmd.args(["-L", &port.to_string()]);
    Some(Receiver::spawn(cmd, "/probe", port))
}

fn python_osc(port: u16, seconds: f64) -> Option<Receiver> {
    let python = python_with("pythonosc", "pip install python-osc")?;
    let mut cmd = Command::new(python);
    cmd.arg(root().join("tests/peers/osc_recv.py"))
        .arg(port.to_string())
        .arg(seconds.to_string());
    Some(Receiver::spawn(cmd, "/probe", port))
}

/// NTP time tag `seconds.fraction` in hex, as oscdump prints it, in Unix seconds.
fn ntp_hex(s: &str) -> f64 {
    let (a, b) = s.split_once('.').unwrap();
    let secs = u32::from_str_radix(a, 16).unwrap() as f64;
    let frac = u32::from_str_radix(b, 16).unwrap() as f64 / 4_294_967_296.0;
    secs + frac - 2_208_988_800.0
}

/// An armature as rigmap's TOML armature format (names, parents, heads and tails).
fn armature_toml(a: &rigmap::armature::Armature) -> String {
    let mut s = format!("[armature]\nname = {:?}\nup = \"y\"\n", a.name);
    for b in &a.bones {
        s += &format!("\n[[armature.bone]]\nname = {:?}\n", b.name);
        if let Some(p) = b.parent {
            s += &format!("parent = {:?}\n", a.bones[p].name);
        }
        s += &format!(
            "head = [{}, {}, {}]\ntail = [{}, {}, {}]\n",
            b.head.x, b.head.y, b.head.z, b.tail.x, b.tail.y, b.tail.z
        );
    }
    s
}

fn now_unix() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

#[test]
fn oscdump_reads_rotations_parameters_and_passthrough() {
    let port = free_port();
    let Some(rx) = oscdump(port) else { return };
    let c = config(&format!(
        "[[output.osc]]\ndestinations = [\"127.0.0.1:{port}\"]\nrotation = \"both\"\npassthrough = true\nrest_speed_deg_s = 3600\n\
         [[output.osc.param]]\naddress = \"/composition/layers/1/video/opacity\"\nbone = \"shade\"\naxis = \"x\"\nangle_deg = [-90.0, 90.0]\nrange = [0.0, 1.0]\n"
    ));
    let p = Pipeline::new(&c);
    let mut outputs = output::open(&c.outputs, &c.armature, &p.driven).unwrap();
    let start = now_unix();
    let poses = drive(&c, &mut outputs, 20, Duration::from_millis(20));
    let lines = rx.collect(Duration::from_millis(300));
    let end = now_unix();
    // oscdump: "<timetag> <address> <types> <values...>".
    let parsed: Vec<(f64, &str, &str, Vec<&str>)> = lines
        .iter()
        .map(|l| {
            let mut w = l.split_whitespace();
            let tag = w.next().unwrap();
            let tag = if tag.contains('.') { ntp_hex(tag) } else { 0.0 };
            (tag, w.next().unwrap(), w.next().unwrap_or(""), w.collect())
        })
        .collect();
    let last = poses.last().unwrap();
    for (i, b) in c.armature.bones.iter().enumerate() {
        let quat = format!("/rigmap/lamp/{}/quat", b.name);
        let euler = format!("/rigmap/lamp/{}/euler", b.name);
        let q: Vec<_> = parsed.iter().filter(|m| m.1 == quat).collect();
        let e: Vec<_> = parsed.iter().filter(|m| m.1 == euler).collect();
        assert_eq!(q.len(), 20, "{quat}: {lines:?}");
        assert_eq!(e.len(), 20, "{euler}");
        assert!(q.iter().all(|m| m.2 == "ffff") && e.iter().all(|m| m.2 == "fff"));
        let got: Vec<f64> = q[19].3.iter().map(|v| v.parse().unwrap()).collect();
        let want = last.bones[i].rotation.quaternion();
        // The same rotation: q, or −q where the output kept the previous frame's hemisphere.
        let same = |sign: f64| {
            got.iter()
                .zip([want.w, want.i, want.j, want.k])
                .all(|(g, w)| (g - sign * w).abs() < 2e-6)
        };
        assert!(same(1.0) || same(-1.0), "{quat}: {got:?} vs {want:?}");
        let got: Vec<f64> = e[19].3.iter().map(|v| v.parse().unwrap()).collect();
        for (g, w) in got.iter().zip(last.bones[i].euler_deg) {
            // The same angle, up to whole turns (unwrapped against the previous frame).
            let d = (g - w) / 360.0;
            let g = g - 360.0 * d.round();
            assert!(
                (g - w).abs() < 1e-4 * w.abs().max(1.0),
                "{euler}: {got:?} vs {:?}",
                last.bones[i].euler_deg
            );
        }
    }
    // Every message of a frame's bundle shares its time tag, taken while sending.
    for m in parsed.iter().filter(|m| m.1.starts_with("/rigmap/")) {
        assert!(
            m.0 >= start - 0.01 && m.0 <= end + 0.01,
            "time tag {} outside {start}..{end}",
            m.0
        );
    }
    // The parameter: the shade's x angle from ±90° onto 0..1.
    let shade = c.armature.bone_index("shade").unwrap();
    let opacity: Vec<f64> = parsed
        .iter()
        .filter(|m| m.1 == "/composition/layers/1/video/opacity")
        .map(|m| m.3[0].parse().unwrap())
        .collect();
    assert_eq!(opacity.len(), 20);
    let want = ((last.bones[shade].euler_deg[0] + 90.0) / 180.0).clamp(0.0, 1.0);
    assert!(
        (opacity[19] - want).abs() < 1e-5,
        "{} vs {want}",
        opacity[19]
    );
    // Passthrough: OSCeleton's /joint s i f f f for the fifteen joints, and the user events.
    let joints: Vec<_> = parsed.iter().filter(|m| m.1 == "/joint").collect();
    assert_eq!(joints.len(), 20 * 15);
    assert!(joints.iter().all(|m| m.2 == "sifff" && m.3[1] == "1"));
    let head = joints.iter().find(|m| m.3[0] == "\"head\"").unwrap();
    let y: f64 = head.3[3].parse().unwrap();
    // The demo's head is about 1.6 m up: OSCeleton's y = (1280 − 1600)/2560, about −0.13.
    assert!((-0.2..-0.05).contains(&y), "{head:?}");
    let events: Vec<_> = parsed
        .iter()
        .filter(|m| m.1.ends_with("_user") || m.1 == "/new_skel")
        .map(|m| (m.1, m.2, m.3[0]))
        .collect();
    assert_eq!(
        events,
        [
            ("/new_user", "i", "1"),
            ("/new_skel", "i", "1"),
            ("/lost_user", "i", "1")
        ]
    );
}

#[test]
fn python_osc_reads_bundles_split_to_the_packet_limit_and_the_rate_limit() {
    let port = free_port();
    let Some(rx) = python_osc(port, 30.0) else {
        return;
    };
    // A 200-bone creature, its rotations over many datagrams of at most 600 bytes, at 10 Hz.
    let dir = std::env::temp_dir().join(format!("rigmap-oscout-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let creature = dir.join("creature.toml");
    std::fs::write(
        &creature,
        armature_toml(&rigmap::armature::synthetic::creature(200, 7)),
    )
    .unwrap();
    let text = format!(
        "[armature]\nfile = {:?}\n\n[[output.osc]]\ndestinations = [\"127.0.0.1:{port}\"]\nrate_hz = 10\nmax_packet_bytes = 600\naddress = \"/c/{{bone}}\"\n",
        creature.display().to_string()
    );
    let c = Config::from_str(&text, &dir.join("rigmap.toml"), &Overrides::default()).unwrap();
    let p = Pipeline::new(&c);
    let driven = p.driven.iter().filter(|d| **d).count();
    assert!(driven > 10);
    let mut outputs = output::open(&c.outputs, &c.armature, &p.driven).unwrap();
    let t0 = Instant::now();
    drive(&c, &mut outputs, 60, Duration::from_millis(16));
    let elapsed = t0.elapsed().as_secs_f64();
    let lines = rx.collect(Duration::from_millis(500));
    let packets: Vec<serde_json::Value> = lines
        .iter()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(
        packets
            .iter()
            .all(|p| p["bundle"] == true && p["size"].as_u64().unwrap() <= 600),
        "{lines:?}"
    );
    let messages: Vec<&serde_json::Value> = packets
        .iter()
        .flat_map(|p| p["messages"].as_array().unwrap())
        .collect();
    assert!(
        messages
            .iter()
            .all(|m| m["types"] == "ffff" && m["args"].as_array().unwrap().len() == 4)
    );
    let mut addresses: Vec<&str> = messages
        .iter()
        .map(|m| m["address"].as_str().unwrap())
        .collect();
    let sends = addresses.iter().filter(|a| **a == addresses[0]).count() as f64;
    addresses.sort();
    addresses.dedup();
    assert_eq!(
        addresses.len(),
        driven,
        "every driven bone, once per frame sent"
    );
    // 10 Hz over the run (the first frame goes at once): never more; fewer only where a
    // loaded machine held the frames up.
    let expected = elapsed * 10.0 + 1.0;
    assert!(
        sends <= expected + 2.0 && sends >= 0.5 * expected,
        "{sends} frames sent in {elapsed:.2} s at 10 Hz"
    );
    // Quaternions arrive as unit quaternions, time tags as real times.
    for m in &messages {
        let q: Vec<f64> = m["args"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((n - 1.0).abs() < 1e-5, "{m}");
        let t = m["time"].as_f64().unwrap();
        assert!((t - now_unix()).abs() < 60.0, "time tag {t}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_destination_without_a_listener_is_counted_and_the_others_still_get_every_frame() {
    let port = free_port();
    let dead = free_port();
    let Some(rx) = python_osc(port, 30.0) else {
        return;
    };
    let c = config(&format!(
        "[[output.osc]]\ndestinations = [\"127.0.0.1:{dead}\", \"127.0.0.1:{port}\"]\nrate_hz = 0\n"
    ));
    let p = Pipeline::new(&c);
    let mut outputs = output::open(&c.outputs, &c.armature, &p.driven).unwrap();
    drive(&c, &mut outputs, 30, Duration::from_millis(5));
    let status = status_line(&outputs[0]);
    let lines = rx.collect(Duration::from_millis(300));
    assert_eq!(lines.len(), 30, "{lines:?}");
    // Linux reports the ICMP "port unreachable" on the next send to that destination.
    let failed: u64 = status
        .split(&format!("127.0.0.1:{dead} "))
        .nth(1)
        .and_then(|s| s.split(" sent ").nth(1))
        .and_then(|s| s.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(failed >= 10, "{status}");
    assert!(
        status.contains("failed (connection refused: nothing listens at that port)"),
        "{status}"
    );
    assert!(
        status.contains(&format!("127.0.0.1:{port} 30 sent 0 failed")),
        "{status}"
    );
}

/// The quaternion angles of `bone` in python-osc's lines, degrees.
fn angles_of(lines: &[String], address: &str) -> Vec<f64> {
    lines
        .iter()
        .flat_map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            v["messages"].as_array().unwrap().clone()
        })
        .filter(|m| m["address"] == address)
        .map(|m| {
            2.0 * m["args"][0]
                .as_f64()
                .unwrap()
                .abs()
                .min(1.0)
                .acos()
                .to_degrees()
        })
        .collect()
}

#[test]
fn when_tracking_is_lost_the_rotations_hold_then_ease_to_rest_as_the_servos_do() {
    let port = free_port();
    let Some(rx) = python_osc(port, 30.0) else {
        return;
    };
    let c = config(&format!(
        "[[output.osc]]\ndestinations = [\"127.0.0.1:{port}\"]\naddress = \"/l/{{bone}}\"\nrest_speed_deg_s = 60\n\
         [[output.osc]]\ndestinations = [\"127.0.0.1:{port}\"]\naddress = \"/last/{{bone}}\"\ntracking_lost = \"last\"\n"
    ));
    let mut p = Pipeline::new(&c);
    let mut outputs = output::open(&c.outputs, &c.armature, &p.driven).unwrap();
    let human = pose_at(4.0);
    let pose = p.retargeter.step(&human).clone();
    let base = c.armature.bone_index("base").unwrap();
    let start = 2.0
        * pose.bones[base]
            .rotation
            .quaternion()
            .w
            .abs()
            .acos()
            .to_degrees();
    assert!(start > 30.0, "the demo pose turns the base by {start}°");
    // Following, then held (the safety layer's hold), then resting, 10 frames each, 0.1 s apart.
    for intent in [
        Intent::Follow,
        Intent::Follow,
        Intent::Hold,
        Intent::Neutral,
        Intent::Neutral,
        Intent::Neutral,
    ] {
        for _ in 0..10 {
            for o in outputs.iter_mut() {
                o.send(&OutputFrame {
                    pose: &pose,
                    human: None,
                    dt_s: 0.1,
                    intent,
                    pulses_off: false,
                });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let lines = rx.collect(Duration::from_millis(300));
    let eased = angles_of(&lines, "/l/base");
    assert_eq!(eased.len(), 60, "{lines:?}");
    assert!(
        start < 114.0,
        "{start}° is more than 19 frames of easing in"
    );
    // Following from the start eases in from rest at 6° a frame, never a jump ...
    for (k, a) in eased[..20].iter().enumerate() {
        let want = (6.0 * (k + 1) as f64).min(start);
        assert!((a - want).abs() < 1e-3, "easing in: {eased:?}");
    }
    // ... then holds.
    for a in &eased[19..30] {
        assert!((a - start).abs() < 1e-3, "following and holding: {eased:?}");
    }
    // 60 °/s at 0.1 s a frame: 6° a frame towards rest, never more, and at rest in the end.
    for w in eased[29..].windows(2) {
        assert!(
            w[0] - w[1] >= -1e-6 && w[0] - w[1] <= 6.0 + 1e-3,
            "{eased:?}"
        );
    }
    assert!(eased[59] < 1e-3, "at rest: {eased:?}");
    // tracking_lost = "last" neither eases in nor rests.
    let last = angles_of(&lines, "/last/base");
    assert!(last.iter().all(|a| (a - start).abs() < 1e-3), "{last:?}");
}

#[test]
fn quaternions_never_flip_sign_and_euler_angles_never_wrap_between_frames() {
    let port = free_port();
    let Some(rx) = python_osc(port, 30.0) else {
        return;
    };
    let c = config(&format!(
        "[[output.osc]]\ndestinations = [\"127.0.0.1:{port}\"]\nrotation = \"both\"\nrate_hz = 0\n"
    ));
    let mut outputs = output::open(&c.outputs, &c.armature, &Pipeline::new(&c).driven).unwrap();
    // 8 s of the demo performer at 30 frames a second, sent at 100 a second: the receiver's
    // socket holds a second or more of them, should python fall behind for a while.
    drive(&c, &mut outputs, 240, Duration::from_millis(10));
    let lines = rx.collect(Duration::from_millis(500));
    let mut by_address: std::collections::BTreeMap<String, Vec<Vec<f64>>> = Default::default();
    for l in &lines {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        for m in v["messages"].as_array().unwrap() {
            let args = m["args"]
                .as_array()
                .unwrap()
                .iter()
                .map(|a| a.as_f64().unwrap())
                .collect();
            by_address
                .entry(m["address"].as_str().unwrap().to_string())
                .or_default()
                .push(args);
        }
    }
    let (mut pairs, mut flips) = (0, 0);
    for (address, values) in &by_address {
        assert_eq!(values.len(), 240, "{address}");
        for w in values.windows(2) {
            if address.ends_with("/quat") {
                let dot: f64 = w[0].iter().zip(&w[1]).map(|(a, b)| a * b).sum();
                pairs += 1;
                flips += usize::from(dot < 0.0);
            } else {
                for (a, b) in w[0].iter().zip(&w[1]) {
                    assert!((a - b).abs() < 90.0, "{address}: {a} → {b}");
                }
            }
        }
    }
    assert!(pairs > 1000, "{pairs}");
    assert_eq!(
        flips, 0,
        "{flips} of {pairs} consecutive quaternions changed hemisphere"
    );
}
