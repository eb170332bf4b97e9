//! Recording and replaying: what is recorded replays exactly, record → replay → record
//! round-trips, and BVH and Kinect v2 captures replay as live sources.

mod common;

use std::process::Command;
use std::time::Duration;

use common::*;
use rigmap::source::replay::{ReplaySettings, ReplaySource};
use rigmap::source::{Event, Source, SourceError, read_take, recording};

fn rigmap(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args(args)
        .output()
        .expect("run rigmap")
}

fn scratch(name: &str) -> tempfile::TempDir {
    common::scratch("rr", name)
}

/// Everything a source says until it finishes (or `limit` entries).
fn drain(s: &mut dyn Source, limit: usize) -> Vec<Event> {
    let mut out = Vec::new();
    while out.len() < limit {
        match s.next(Duration::from_secs(2)) {
            Ok(Some(e)) => out.push(e),
            Ok(None) => panic!("a replay at speed 0 never waits"),
            Err(SourceError::Finished(_)) => break,
            Err(e) => panic!("{e}"),
        }
    }
    out
}

#[test]
fn record_then_replay_reproduces_every_frame() {
    let tmp = scratch("demo");
    let dir = tmp.path();
    let first = dir.join("first.jsonl");
    let o = rigmap(&[
        "record",
        "--out",
        first.to_str().unwrap(),
        "--duration",
        "1.5",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let recorded = recording::read(&first).unwrap();
    let frames = recorded
        .entries
        .iter()
        .filter(|(_, e)| matches!(e, Event::Frame(_)))
        .count();
    assert!(
        (35..=50).contains(&frames),
        "{frames} frames in 1.5 s at 30 fps"
    );

    // Replay as fast as possible: the same events, bit for bit.
    let mut replay = ReplaySource::open(&ReplaySettings {
        file: first.clone(),
        speed: 0.0,
        looping: false,
        profile: None,
        tracker: None,
        half: false,
        follow: rigmap::source::follow::Follow::First,
        mirror: false,
    })
    .unwrap();
    let replayed = drain(&mut replay, 10_000);
    let expected: Vec<Event> = recorded.entries.iter().map(|(_, e)| e.clone()).collect();
    // The replay ends by losing its user.
    assert_eq!(&replayed[..expected.len()], &expected[..]);
    assert!(matches!(replayed.last(), Some(Event::UserLost(1))));

    // Record the replay: the second recording holds the same frames.
    let second = dir.join("second.jsonl");
    let o = rigmap(&[
        "record",
        "--out",
        second.to_str().unwrap(),
        "--source",
        &format!("replay:{}", first.display()),
        "--speed",
        "0",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let again = recording::read(&second).unwrap();
    let frames_of = |r: &recording::Recording| {
        r.entries
            .iter()
            .filter_map(|(_, e)| {
                if let Event::Frame(f) = e {
                    Some(f.clone())
                } else {
                    None
                }
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(frames_of(&again), frames_of(&recorded));
}

#[test]
fn replays_keep_their_own_rate_and_speed() {
    let file = third_party("kinect-v2/Ges01_wavehand.csv");
    for speed in [1.0, 4.0] {
        let mut r = ReplaySource::open(&ReplaySettings {
            file: file.clone(),
            speed,
            looping: false,
            profile: None,
            tracker: None,
            half: false,
            follow: rigmap::source::follow::Follow::First,
            mirror: false,
        })
        .unwrap();
        let start = std::time::Instant::now();
        let mut frames = 0;
        loop {
            match r.next(Duration::from_millis(500)) {
                Ok(Some(Event::Frame(_))) => frames += 1,
                Ok(_) => {}
                Err(SourceError::Finished(_)) => break,
                Err(e) => panic!("{e}"),
            }
        }
        let took = start.elapsed().as_secs_f64();
        // The capture lasts 5.17 s. Never faster than its clock; slower only by how late the
        // last frame is read (frames fall due by the clock from the start, so a loaded
        // machine's delays do not add up), far from the other speed's time.
        let expect = 5.167 / speed;
        assert!(
            took > 0.97 * expect - 0.05 && took < expect + 0.5,
            "speed {speed}: {took:.2} s, expected {expect:.2}"
        );
        // Its 155 frames, less those a reader late for them skips (more at 4 times the speed,
        // a frame every 8 ms).
        assert!(
            frames > 100 / speed as usize,
            "speed {speed}: {frames} frames"
        );
    }
}

#[test]
fn bvh_and_kinect_captures_replay_their_frames() {
    for file in [
        third_party("bvh/cmu_131_03_start_hop_stop.bvh"),
        third_party("kinect-v2/Ges04_comehere.csv"),
    ] {
        let motion = read_take(&file).unwrap();
        let mut r = ReplaySource::open(&ReplaySettings {
            file: file.clone(),
            speed: 0.0,
            looping: false,
            profile: None,
            tracker: None,
            half: false,
            follow: rigmap::source::follow::Follow::First,
            mirror: false,
        })
        .unwrap();
        assert_eq!(r.profile(), motion.profile);
        let events = drain(&mut r, 100_000);
        let frames: Vec<_> = events
            .into_iter()
            .filter_map(|e| {
                if let Event::Frame(f) = e {
                    Some(f)
                } else {
                    None
                }
            })
            .collect();
        assert_eq!(frames, motion.frames, "{}", file.display());
    }
}

#[test]
fn a_looping_replay_keeps_time_running_forward() {
    let mut r = ReplaySource::open(&ReplaySettings {
        file: third_party("kinect-v2/Ges01_wavehand.csv"),
        speed: 0.0,
        looping: true,
        profile: None,
        tracker: None,
        half: false,
        follow: rigmap::source::follow::Follow::First,
        mirror: false,
    })
    .unwrap();
    let mut last = f64::NEG_INFINITY;
    let mut frames = 0;
    for e in drain(&mut r, 700) {
        if let Event::Frame(f) = e {
            assert!(f.time_s > last, "{} after {last}", f.time_s);
            last = f.time_s;
            frames += 1;
        }
    }
    assert!(
        frames > 600 && last > 15.0,
        "{frames} frames, last t {last}"
    );
}
