//! DMX over Ethernet against maintained third-party decoders (`tests/peers/dmx_recv.py`: the
//! `sacn` package's E1.31 parser, stupidArtnet's Art-Net receiver), driven by the shipped
//! examples with a replayed performer: channel values inside their limits and moving, universes,
//! sequence numbers, the refresh rate, and what an e-stop and a shutdown send.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::run::{Rigmap, lines};
use common::*;
use serde_json::Value;

/// Runs `example` with a performer waving hello (a replayed clip) and its DMX output sent to a
/// local decoder, doing `script` (seconds after start, signal) meanwhile; the decoder's packets
/// over `listen_s` seconds from the first one.
fn received(
    example: &str,
    proto: &str,
    universe: u16,
    listen_s: f64,
    script: &[(f64, &str)],
) -> Option<Vec<Value>> {
    let module = if proto == "sacn" {
        "sacn"
    } else {
        "stupidArtnet"
    };
    let python = python_with(module, &format!("pip install {module}"))?;
    let port = free_port();
    let mut decoder = Command::new(&python)
        .arg(root().join("tests/peers/dmx_recv.py"))
        .args([
            proto,
            &port.to_string(),
            &listen_s.to_string(),
            &universe.to_string(),
        ])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let out = lines(decoder.stdout.take().unwrap());
    assert_eq!(out.recv_timeout(Duration::from_secs(10)).unwrap(), "ready");
    let config = root().join("config/examples").join(example);
    let mut rigmap = Rigmap::start(
        &[
            "run",
            "--config",
            config.to_str().unwrap(),
            "--source",
            &format!(
                "replay:{}",
                third_party("bvh/animdrawings_fair1_wave_hello.bvh").display()
            ),
            "--set",
            &format!("output.dmx.0.target=127.0.0.1:{port}"),
            "--set",
            "safety.estop=off",
        ],
        &[],
    );
    rigmap.wait_log("running", Duration::from_secs(20));
    let start = Instant::now();
    for (at, signal) in script {
        let wait = Duration::from_secs_f64(*at).saturating_sub(start.elapsed());
        std::thread::sleep(wait);
        rigmap.signal(signal);
    }
    if script.iter().any(|(_, s)| *s == "TERM") {
        rigmap.wait_exit(Duration::from_secs(15));
    }
    let report = out
        .recv_timeout(Duration::from_secs_f64(listen_s + 40.0))
        .unwrap();
    let _ = decoder.wait();
    if !script.iter().any(|(_, s)| *s == "TERM") {
        rigmap.signal("TERM");
        rigmap.wait_exit(Duration::from_secs(15));
    }
    let r: Value = serde_json::from_str(&report).unwrap();
    Some(r["packets"].as_array().unwrap().clone())
}

fn slots(p: &Value) -> Vec<u64> {
    p["data"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect()
}

/// Packets whose time is within `from..to` seconds of the first.
/// Packets a second over the first `n` packets, from the median time between two (a loaded
/// machine holding one packet up moves the median little).
fn rate(packets: &[Value], n: usize) -> f64 {
    let t: Vec<f64> = packets[..n.min(packets.len())]
        .iter()
        .map(|p| p["t"].as_f64().unwrap())
        .collect();
    let mut gaps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    gaps.sort_by(f64::total_cmp);
    1.0 / gaps[gaps.len() / 2]
}

#[test]
fn a_dmx_servo_decoder_gets_the_dog_over_sacn() {
    // E-stop (pulses off) at 2 s, released at 3 s, shut down at 4.5 s.
    let Some(packets) = received(
        "dmx-servos.toml",
        "sacn",
        1,
        10.0,
        &[(2.0, "USR1"), (3.0, "USR2"), (4.5, "TERM")],
    ) else {
        return;
    };
    assert!(packets.len() > 60, "{} packets", packets.len());
    for p in &packets {
        assert_eq!(p["universe"], 1);
        assert_eq!(p["priority"], 100);
        assert_eq!(p["source"], "rigmap dog");
        assert_eq!(p["start_code"], 0);
        assert_eq!(p["bytes"], 638);
        let v = slots(p);
        let head = v[0] * 256 + v[1];
        assert!((12000..=53000).contains(&head), "head {head}");
        for (k, x) in v.iter().enumerate().take(6).skip(2) {
            assert!((30..=225).contains(x), "channel {} at {x}", k + 1);
        }
        assert!((60..=195).contains(&v[6]), "tail at {}", v[6]);
        assert!(v[7..].iter().all(|&x| x == 0), "unused slots stay 0: {v:?}");
    }
    // One CID throughout, sequence numbers one apart (mod 256).
    for w in packets.windows(2) {
        assert_eq!(w[0]["cid"], w[1]["cid"]);
        let (a, b) = (
            w[0]["sequence"].as_u64().unwrap(),
            w[1]["sequence"].as_u64().unwrap(),
        );
        assert_eq!(b, (a + 1) % 256, "sequence {a} then {b}");
    }
    // A steady 30 a second while running.
    let n = rate(&packets, 40);
    assert!((27.0..=33.0).contains(&n), "{n:.1} packets a second");
    // The front legs follow the performer's arms as they wave.
    let moved = (2..6)
        .map(|ch| {
            let v: Vec<u64> = packets.iter().map(|p| slots(p)[ch]).collect();
            v.iter().max().unwrap() - v.iter().min().unwrap()
        })
        .max()
        .unwrap();
    assert!(moved >= 5, "the front legs moved {moved} at most");
    // The e-stop (pulses off): three packets marked stream-terminated, then silence, then
    // sending again on release; the shutdown ends the same way.
    let terminated: Vec<usize> = (0..packets.len())
        .filter(|&k| packets[k]["terminated"] == true)
        .collect();
    assert_eq!(terminated.len(), 6, "{terminated:?}");
    assert_eq!(
        terminated[..3],
        [terminated[0], terminated[0] + 1, terminated[0] + 2]
    );
    assert_eq!(*terminated.last().unwrap(), packets.len() - 1);
    let gap = packets[terminated[2] + 1]["t"].as_f64().unwrap()
        - packets[terminated[2]]["t"].as_f64().unwrap();
    // A second between the e-stop and its release, each signalled on time or a little late.
    assert!(gap > 0.5, "silent for {gap:.2} s under e-stop");
}

#[test]
fn a_lighting_console_gets_the_lamp_over_art_net() {
    let Some(packets) = received("artnet-console.toml", "artnet", 0, 3.0, &[]) else {
        return;
    };
    assert!(packets.len() > 60, "{} packets", packets.len());
    for p in &packets {
        assert_eq!(p["slots"], 512);
    }
    // A steady 40 a second.
    let n = rate(&packets, 60);
    assert!((36.0..=44.0).contains(&n), "{n:.1} packets a second");
    // The dimmer follows the shade, the 16-bit pan the base.
    let dimmer: Vec<u64> = packets.iter().map(|p| slots(p)[0]).collect();
    let pan: Vec<u64> = packets
        .iter()
        .map(|p| slots(p)[1] * 256 + slots(p)[2])
        .collect();
    let spread = |v: &[u64]| v.iter().max().unwrap() - v.iter().min().unwrap();
    assert!(
        spread(&dimmer) >= 5 || spread(&pan) >= 500,
        "{dimmer:?} {pan:?}"
    );
}
