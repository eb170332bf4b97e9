//! Every shipped example, driven as a puppeteer would try it: `rigmap run --config EXAMPLE
//! --source replay:CLIP`, with the profile the example's own source gives (a Kinect's or
//! OSCeleton's NiTE frames: the clip is played as NiTE would see it), its servo controllers on
//! pseudo-terminals that answer like the boards. Over the clips, every wired channel moves (at
//! least 5% of its span), no channel changes by more than a quarter of its span between two
//! frames, and no pulse leaves its limits. Every OSC output is sent to the test instead: no
//! quaternion flips sign between two frames, no Euler angle jumps, something moves.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use common::board::{self, Kind};
use common::run::{Rigmap, pty};
use common::*;
use rigmap::config::{Config, Overrides};
use rigmap::output::OutputSettings;

/// The CMU clips the project carries: walking, and hopping with the arms swinging.
const CLIPS: [&str; 2] = [
    "bvh/cmu_131_01_start_walk_stop.bvh",
    "bvh/cmu_131_03_start_hop_stop.bvh",
];

fn examples() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("config/examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

struct Wired {
    output: usize,
    kind: Kind,
    channels: Vec<Channel>,
}

/// One servo channel of an example, as the checks read it (µs).
struct Channel {
    channel: u8,
    bone: String,
    span: f64,
    limits: (f64, f64),
    /// The largest change allowed between two targets.
    step: f64,
}

/// The example's servo outputs as rigmap reads them, its number of OSC outputs, and the
/// profile its own source gives.
fn wired(example: &Path) -> (Vec<Wired>, usize, rigmap::skeleton::Profile) {
    let c = Config::load(example, &Overrides::default()).unwrap_or_else(|e| panic!("{e}"));
    let osc = c
        .outputs
        .iter()
        .filter(|o| matches!(o, OutputSettings::Osc(_)))
        .count();
    let servos = c
        .outputs
        .iter()
        .filter_map(|o| match o {
            OutputSettings::Servo(s) => Some(s),
            _ => None,
        })
        .enumerate()
        .map(|(output, s)| Wired {
            output,
            kind: Kind::of(s.port.controller.name()),
            channels: s
                .port
                .channels
                .iter()
                .map(|ch| {
                    let span = (ch.pulse_us[1] - ch.pulse_us[0]).abs();
                    let limits = (ch.limits.min_us(), ch.limits.max_us());
                    // A quarter of the span; or, where a frame came late (a loaded machine),
                    // what the channel travels in the quarter second a step is capped at (half
                    // the span at most, on the examples' fastest channel). Both short of the
                    // end-to-end slam of an angle that wraps.
                    let quarter_s = ch
                        .speed_deg_s
                        .map_or(0.0, |v| 0.25 * v * ch.us_per_deg().abs());
                    let step = (span / 4.0).max(quarter_s);
                    Channel {
                        channel: ch.channel,
                        bone: ch.bone_name.clone(),
                        span,
                        limits,
                        step,
                    }
                })
                .collect(),
        })
        .collect();
    (servos, osc, c.profile)
}

/// OSC messages received: (address, float arguments).
type Messages = Vec<(String, Vec<f32>)>;

fn listen(socket: std::net::UdpSocket, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<Messages> {
    fn flatten(p: rosc::OscPacket, out: &mut Messages) {
        match p {
            rosc::OscPacket::Message(m) => {
                let floats = m
                    .args
                    .iter()
                    .filter_map(|a| match a {
                        rosc::OscType::Float(f) => Some(*f),
                        _ => None,
                    })
                    .collect();
                out.push((m.addr, floats));
            }
            rosc::OscPacket::Bundle(b) => {
                for p in b.content {
                    flatten(p, out);
                }
            }
        }
    }
    socket
        .set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    std::thread::spawn(move || {
        let mut out = Vec::new();
        let mut buf = [0u8; 65536];
        while !stop.load(Ordering::Relaxed) {
            if let Ok(n) = socket.recv(&mut buf) {
                let (_, p) = rosc::decoder::decode_udp(&buf[..n]).expect("rigmap sends valid OSC");
                flatten(p, &mut out);
            }
        }
        out
    })
}

/// Runs `example` on `clip`; per servo output, the targets its board received, and the OSC
/// messages of its `osc` OSC outputs.
fn drive(
    example: &Path,
    clip: &Path,
    servos: &[Wired],
    osc: usize,
    profile: &str,
) -> (Vec<Vec<(u8, f64)>>, Messages) {
    let seconds = rigmap::source::read_take(clip)
        .unwrap()
        .frames
        .last()
        .unwrap()
        .time_s;
    let mut ports = Vec::new();
    let mut sets = Vec::new();
    for w in servos {
        let (master, slave, name) = pty();
        let stop = Arc::new(AtomicBool::new(false));
        ports.push((board::record(master, w.kind, stop.clone()), stop, slave));
        sets.push(format!("output.servo.{}.port={name}", w.output));
    }
    let socket = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let to = socket.local_addr().unwrap();
    for k in 0..osc {
        sets.push(format!("output.osc.{k}.destinations=[\"{to}\"]"));
    }
    let stop_osc = Arc::new(AtomicBool::new(false));
    let osc_in = listen(socket, stop_osc.clone());
    let source = format!("replay:{}", clip.display());
    let mut args = vec![
        "run",
        "--config",
        example.to_str().unwrap(),
        "--source",
        &source,
        "--skeleton",
        profile,
    ];
    for s in &sets {
        args.extend(["--set", s]);
    }
    let mut r = Rigmap::start(&args, &[]);
    r.wait_log("running", Duration::from_secs(10));
    std::thread::sleep(Duration::from_secs_f64(seconds + 1.0));
    r.signal("TERM");
    assert!(
        r.wait_exit(Duration::from_secs(20)).success(),
        "{}",
        r.seen.join("\n")
    );
    let targets = ports
        .into_iter()
        .map(|(h, stop, _slave)| {
            stop.store(true, Ordering::Relaxed);
            h.join().unwrap()
        })
        .collect();
    stop_osc.store(true, Ordering::Relaxed);
    (targets, osc_in.join().unwrap())
}

/// Per address, in order: no quaternion (`.../quat`, w x y z) with a negative dot product
/// with the one before, no Euler angle (`.../euler`) changing by more than 90° between two
/// messages away from gimbal lock. Returns the number of quaternion pairs compared and the largest change of any
/// value sent.
fn check_osc(name: &str, clip: &Path, messages: &Messages) -> (usize, f32) {
    let mut by_address: std::collections::BTreeMap<&str, Vec<&Vec<f32>>> = Default::default();
    for (a, v) in messages {
        by_address.entry(a).or_default().push(v);
    }
    let (mut pairs, mut moved) = (0, 0.0f32);
    for (a, values) in &by_address {
        if a.starts_with("/rigmap/status") {
            continue;
        }
        for w in values.windows(2) {
            if a.ends_with("/quat") {
                let dot: f32 = w[0].iter().zip(w[1]).map(|(p, q)| p * q).sum();
                assert!(
                    dot >= 0.0,
                    "{name} on {}: {a} flipped sign: {:?} then {:?}",
                    clip.display(),
                    w[0],
                    w[1]
                );
                pairs += 1;
            }
            // Near gimbal lock (the middle angle of the examples' XYZ order within 15° of
            // ±90°) the outer two angles are ill-conditioned: any Euler output turns them fast
            // there, however continuous the rotation.
            let locked = |e: &[f32]| {
                e.get(1)
                    .is_some_and(|y| (y.abs() % 180.0 - 90.0).abs() < 15.0)
            };
            if a.ends_with("/euler") && !locked(w[0]) && !locked(w[1]) {
                for (p, q) in w[0].iter().zip(w[1]) {
                    assert!(
                        (q - p).abs() <= 90.0,
                        "{name} on {}: {a} jumped {p} → {q}",
                        clip.display()
                    );
                }
            }
        }
        if !a.starts_with("/joint") {
            for k in 0..values.first().map_or(0, |v| v.len()) {
                let (lo, hi) = values
                    .iter()
                    .filter_map(|v| v.get(k))
                    .fold((f32::MAX, f32::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
                moved = moved.max(hi - lo);
            }
        }
    }
    (pairs, moved)
}

fn check(example: &Path) {
    let (servos, osc, profile) = wired(example);
    let name = example.file_name().unwrap().to_string_lossy().to_string();
    // RIGMAP_EXAMPLE_CLIPS=DIR drives the examples with every .bvh and .csv there as well
    // (the README's numbers: `../shared/data/bvh`).
    let mut clips: Vec<PathBuf> = CLIPS.iter().map(|c| third_party(c)).collect();
    if let Some(dir) = std::env::var_os("RIGMAP_EXAMPLE_CLIPS") {
        let mut more: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "bvh" || e == "csv"))
            .filter(|p| !clips.iter().any(|c| c.file_name() == p.file_name()))
            .collect();
        more.sort();
        clips.extend(more);
    }
    let mut seen: Vec<Vec<Vec<f64>>> = servos
        .iter()
        .map(|w| vec![Vec::new(); w.channels.len()])
        .collect();
    for clip in &clips {
        let (got, messages) = drive(example, clip, &servos, osc, profile.name());
        if osc > 0 {
            assert!(
                !messages.is_empty(),
                "{name} on {}: no OSC received",
                clip.display()
            );
            let (pairs, moved) = check_osc(&name, clip, &messages);
            eprintln!(
                "{name} on {}: {pairs} quaternion pairs, none flipped; the largest change {moved:.2}",
                clip.display()
            );
            assert!(
                moved > 0.1,
                "{name} on {}: nothing sent over OSC moves",
                clip.display()
            );
        }
        for (w, (targets, seen)) in servos.iter().zip(got.iter().zip(&mut seen)) {
            for (k, c) in w.channels.iter().enumerate() {
                let (ch, bone, span, (lo, hi), step) =
                    (&c.channel, &c.bone, c.span, c.limits, c.step);
                let pulses: Vec<f64> = targets
                    .iter()
                    .filter(|(n, us)| n == ch && *us > 0.0)
                    .map(|t| t.1)
                    .collect();
                assert!(
                    !pulses.is_empty(),
                    "{name}: channel {ch} ({bone}) got no target"
                );
                for p in &pulses {
                    assert!(
                        (lo - 0.25..=hi + 0.25).contains(p),
                        "{name} on {}: channel {ch} ({bone}) at {p} µs, limits {lo}..{hi}",
                        clip.display()
                    );
                }
                let jump = pulses
                    .windows(2)
                    .map(|w| (w[1] - w[0]).abs())
                    .fold(0.0, f64::max);
                eprintln!(
                    "{name} on {}: channel {ch} ({bone}) largest change in one frame {:.1}% of its span (at most {:.1}%)",
                    clip.file_name().unwrap().to_string_lossy(),
                    100.0 * jump / span,
                    100.0 * step / span
                );
                assert!(
                    jump <= step,
                    "{name} on {}: channel {ch} ({bone}) jumped {jump} µs in one frame (span {span}, at most {step})",
                    clip.display()
                );
                seen[k].extend(pulses);
            }
        }
    }
    for (w, seen) in servos.iter().zip(&seen) {
        for (c, pulses) in w.channels.iter().zip(seen) {
            let (ch, bone, span) = (c.channel, &c.bone, c.span);
            let lo = pulses.iter().copied().fold(f64::MAX, f64::min);
            let hi = pulses.iter().copied().fold(f64::MIN, f64::max);
            eprintln!(
                "{name}: channel {ch} ({bone}) moved {:.0} µs of {span:.0}",
                hi - lo
            );
            assert!(
                hi - lo >= 0.05 * span,
                "{name}: channel {ch} ({bone}) moved {:.1} µs over the clips, under 5% of its span {span}",
                hi - lo
            );
        }
    }
}

macro_rules! example_tests {
    ($($test:ident: $file:literal,)*) => {
        $(
            #[test]
            fn $test() {
                check(&root().join("config/examples").join($file));
            }
        )*

        #[test]
        fn every_example_has_a_test() {
            // VMC and DMX outputs are checked against their own peers.
            let elsewhere = [
                "vseeface.toml",     // tests/vmc.rs
                "dmx-servos.toml",   // tests/dmx.rs
                "artnet-console.toml", // tests/dmx.rs
            ];
            let tested: Vec<&str> = [$($file),*].into_iter().chain(elsewhere).collect();
            for e in examples() {
                let f = e.file_name().unwrap().to_string_lossy().to_string();
                assert!(tested.contains(&f.as_str()), "{f} has no test in tests/examples.rs");
            }
        }
    };
}

example_tests! {
    dog_kinect: "dog-kinect.toml",
    dog_ssc32: "dog-ssc32.toml",
    lamp_firmata: "lamp-firmata.toml",
    lamp_maestro: "lamp-maestro.toml",
    osceleton_relay: "osceleton-relay.toml",
    resolume: "resolume.toml",
    touchdesigner: "touchdesigner.toml",
}
