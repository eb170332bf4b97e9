//! OSC input with real senders: liblo's `oscsend` (loose messages) and python-osc (bundles,
//! several users, a user lost mid-stream, NI mate's format, a flood).

mod common;

use std::process::Command;
use std::time::{Duration, Instant};

use common::*;
use rigmap::source::osc_in::{Format, OscSettings, OscSource, OscStats};
use rigmap::source::{Event, Source};

fn open(format: Format) -> OscSource {
    OscSource::open(OscSettings {
        bind: "127.0.0.1:0".parse().unwrap(),
        format,
        ..OscSettings::default()
    })
    .unwrap()
}

fn collect(s: &mut OscSource, quiet_for: Duration) -> Vec<Event> {
    let mut out = Vec::new();
    while let Ok(Some(e)) = s.next(quiet_for) {
        out.push(e);
    }
    out
}

#[test]
fn oscsend_loose_messages_make_frames() {
    let Some(oscsend) = peer("oscsend", "apt-get install liblo-tools") else {
        return;
    };
    let mut s = open(Format::OsCeleton {
        coordinates: rigmap::protocol::osceleton::Coordinates::Normalized,
    });
    let port = s.local_addr().port().to_string();
    let send = |args: &[&str]| {
        let o = Command::new(&oscsend)
            .args(["127.0.0.1", &port])
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    send(&["/new_skel", "i", "4"]);
    let joints = [
        "head",
        "neck",
        "torso",
        "l_shoulder",
        "l_elbow",
        "l_hand",
        "r_shoulder",
        "r_elbow",
        "r_hand",
        "l_hip",
        "l_knee",
        "l_foot",
        "r_hip",
        "r_knee",
        "r_foot",
    ];
    for (k, j) in joints.iter().enumerate() {
        let y = format!("{}", 0.3 + 0.02 * k as f64);
        send(&["/joint", "sifff", j, "4", "0.5", &y, "1.5625"]);
    }
    let events = collect(&mut s, Duration::from_millis(500));
    assert_eq!(events.first(), Some(&Event::UserFound(4)), "{events:?}");
    let frames: Vec<_> = events
        .iter()
        .filter_map(|e| {
            if let Event::Frame(f) = e {
                Some(f)
            } else {
                None
            }
        })
        .collect();
    assert_eq!(frames.len(), 1, "all fifteen joints make one frame");
    let f = frames[0];
    assert_eq!(f.user, 4);
    // x = 0.5 is OpenNI's X = 0 mm; z = 1.5625 is 2000 mm; y = 0.3 is 512 mm.
    let head = f.joint("head").unwrap().position;
    assert!(
        (head.x).abs() < 1e-4 && (head.z + 2.0).abs() < 1e-4 && (head.y - 0.512).abs() < 1e-4,
        "{head:?}"
    );
    assert!(f.joints.iter().all(|j| j.confidence == 1.0));
}

#[test]
fn python_osc_bundles_several_users_and_one_lost() {
    let Some(python) = python_with("pythonosc", "pip install python-osc") else {
        return;
    };
    let mut s = open(Format::OsCeleton {
        coordinates: rigmap::protocol::osceleton::Coordinates::Normalized,
    });
    let script = root().join("tests/peers/osc_send.py");
    // Read while it sends, as the frame loop would.
    let mut sender = Command::new(&python)
        .arg(&script)
        .arg(s.local_addr().port().to_string())
        .arg("users")
        .spawn()
        .unwrap();
    let mut events = Vec::new();
    while sender.try_wait().unwrap().is_none() {
        if let Ok(Some(e)) = s.next(Duration::from_millis(5)) {
            events.push(e);
        }
    }
    assert!(sender.wait().unwrap().success());
    events.extend(collect(&mut s, Duration::from_millis(300)));
    // User 1 is followed first; user 2 takes over when 1 is lost.
    let lost = events
        .iter()
        .position(|e| *e == Event::UserLost(1))
        .expect("user 1 lost");
    assert_eq!(events[0], Event::UserFound(1));
    assert_eq!(events[lost + 1], Event::UserFound(2));
    let users = |es: &[Event]| {
        es.iter()
            .filter_map(|e| {
                if let Event::Frame(f) = e {
                    Some(f.user)
                } else {
                    None
                }
            })
            .collect::<Vec<_>>()
    };
    let before = users(&events[..lost]);
    let after = users(&events[lost..]);
    assert!(
        !before.is_empty() && before.iter().all(|&u| u == 1),
        "{before:?}"
    );
    assert!(
        !after.is_empty() && after.iter().all(|&u| u == 2),
        "{after:?}"
    );
    // The newest frame wins: the reader did not see a backlog of stale ones (at most one
    // frame per read), and it ends on the last one sent.
    let Some(Event::Frame(last)) = events.iter().rev().find(|e| matches!(e, Event::Frame(_)))
    else {
        panic!()
    };
    let x = last.joint("torso").unwrap().position.x;
    assert!(
        (x - -(1280.0 - 2560.0 * 0.719) / 1000.0).abs() < 1e-3,
        "{x}"
    );
}

#[test]
fn python_osc_nimate_frames() {
    let Some(python) = python_with("pythonosc", "pip install python-osc") else {
        return;
    };
    let mut s = open(Format::NiMate {
        metres_per_unit: 1.0,
    });
    let script = root().join("tests/peers/osc_send.py");
    let o = Command::new(&python)
        .arg(&script)
        .arg(s.local_addr().port().to_string())
        .arg("nimate")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let events = collect(&mut s, Duration::from_millis(300));
    let frames: Vec<_> = events
        .iter()
        .filter_map(|e| {
            if let Event::Frame(f) = e {
                Some(f)
            } else {
                None
            }
        })
        .collect();
    assert!(!frames.is_empty());
    let f = frames.last().unwrap();
    let hand = f.joint("left_hand").unwrap();
    assert!(
        (hand.position.x + 0.4).abs() < 1e-6 && (hand.position.y - 1.29).abs() < 1e-6,
        "{:?}",
        hand.position
    );
    assert_eq!(
        f.joint("left_knee").unwrap().confidence,
        0.0,
        "not sent, so not tracked"
    );
}

fn rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

/// The packets the kernel dropped at the IPv4 UDP socket bound to `port` (its receive buffer
/// full): the last column of `/proc/net/udp`.
fn udp_drops(port: u16) -> Option<u64> {
    let table = std::fs::read_to_string("/proc/net/udp").ok()?;
    let local = format!(":{port:04X}");
    table.lines().skip(1).find_map(|l| {
        let fields: Vec<&str> = l.split_whitespace().collect();
        (fields.get(1)?.ends_with(&local)).then(|| fields.last()?.parse().ok())?
    })
}

#[test]
fn a_flood_of_ten_thousand_packets_a_second_neither_grows_nor_lags() {
    let Some(python) = python_with("pythonosc", "pip install python-osc") else {
        return;
    };
    let mut s = open(Format::OsCeleton {
        coordinates: rigmap::protocol::osceleton::Coordinates::Normalized,
    });
    let script = root().join("tests/peers/osc_send.py");
    let mut sender = Command::new(&python)
        .arg(&script)
        .arg(s.local_addr().port().to_string())
        .args(["flood", "10000", "3"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Read like a 60 Hz frame loop while the flood runs.
    let start = Instant::now();
    let mut rss = Vec::new();
    let mut frames = 0;
    let mut newest = None;
    while start.elapsed() < Duration::from_secs(8) {
        if let Ok(Some(Event::Frame(f))) = s.next(Duration::from_millis(16)) {
            frames += 1;
            newest = Some(f);
        }
        if frames % 30 == 0 {
            rss.push(rss_kib());
        }
        if let Ok(Some(_)) = sender.try_wait() {
            break;
        }
        std::thread::sleep(Duration::from_millis(16));
    }
    let out = sender.wait_with_output().unwrap();
    let report = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{report}");
    let last: u32 = report.trim().rsplit(' ').next().unwrap().parse().unwrap();
    // After the flood the reader gets the newest frame, not a backlog: the last one sent.
    let deadline = Instant::now() + Duration::from_millis(500);
    while Instant::now() < deadline {
        if let Ok(Some(Event::Frame(f))) = s.next(Duration::from_millis(50)) {
            newest = Some(f);
        }
    }
    let st = s.stats();
    let z = -newest
        .unwrap_or_else(|| panic!("no frame after the flood: {report}; packets {} frames {} malformed {} bad {} unknown {}; read {frames}", OscStats::get(&st.packets), OscStats::get(&st.frames), OscStats::get(&st.malformed), OscStats::get(&st.bad_arguments), OscStats::get(&st.unknown)))
        .joint("torso")
        .unwrap()
        .position
        .z;
    let counter = ((z / 1.28 - 1.0) * 1000.0).round() as u32;
    assert_eq!(counter, last, "{report}");
    let received = OscStats::get(&s.stats().packets);
    eprintln!(
        "{report}; received {received} packets, read {frames} frames; RSS {:?} KiB",
        (rss.first(), rss.last())
    );
    // What the reader did not take, the kernel dropped at the socket for want of room: nothing
    // sent went missing inside rigmap. How much it takes depends on how loaded the machine is
    // (a third with four busy loops on two cores, two thirds in CI); its speed is measured by
    // `cargo bench --bench osc_in`. Here it only has to keep a sixth, to show it is not wedged.
    let dropped = udp_drops(s.local_addr().port()).expect("the socket in /proc/net/udp");
    eprintln!("the kernel dropped {dropped} at the socket");
    assert!(
        received + dropped >= 29_700,
        "{received} received and {dropped} dropped of 30 000 sent"
    );
    assert!(received > 5_000, "{received} packets received of 30 000");
    // Memory: no growth beyond noise over the flood.
    let (lo, hi) = (*rss.iter().min().unwrap(), *rss.iter().max().unwrap());
    assert!(
        hi - lo < 4_096,
        "resident memory grew from {lo} to {hi} KiB"
    );
}
