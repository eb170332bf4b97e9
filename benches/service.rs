//! End to end, the real binary on loopback: OSCeleton bundles in, the lamp's OSC bundle out.
//! Criterion measures the mean latency (a bundle sent → the output datagram received); this
//! bench also prints its p50/p99 over 2000 frames, the output rate under a sustained input of
//! 1000 and 5000 bundles a second (and whether output stops with the input: no backlog), and
//! the service's resident memory.

use std::net::UdpSocket;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};

const JOINTS: [&str; 15] = [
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

/// A T-pose in OSCeleton's millimetres, the left hand moved by `k`.
fn bundle(k: u32) -> Vec<u8> {
    let t: [(f32, f32); 15] = [
        (0.0, 650.0),
        (0.0, 450.0),
        (0.0, 150.0),
        (-180.0, 420.0),
        (-460.0, 420.0),
        (-740.0, 420.0),
        (180.0, 420.0),
        (460.0, 420.0),
        (740.0, 420.0),
        (-100.0, -80.0),
        (-100.0, -500.0),
        (-100.0, -920.0),
        (100.0, -80.0),
        (100.0, -500.0),
        (100.0, -920.0),
    ];
    let content = JOINTS
        .iter()
        .zip(t)
        .enumerate()
        .map(|(j, (name, (x, y)))| {
            let dy = if j == 5 { (k % 200) as f32 } else { 0.0 };
            OscPacket::Message(OscMessage {
                addr: "/joint".into(),
                args: vec![
                    OscType::String((*name).into()),
                    OscType::Int(1),
                    OscType::Float(x),
                    OscType::Float(y + dy),
                    OscType::Float(2500.0),
                ],
            })
        })
        .collect();
    rosc::encoder::encode(&OscPacket::Bundle(OscBundle {
        timetag: OscTime {
            seconds: 0,
            fractional: 1,
        },
        content,
    }))
    .unwrap()
}

fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

struct Service {
    child: Child,
}

impl Drop for Service {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn drain(rx: &UdpSocket, buf: &mut [u8]) -> usize {
    rx.set_nonblocking(true).unwrap();
    let mut n = 0;
    while rx.recv(buf).is_ok() {
        n += 1;
    }
    rx.set_nonblocking(false).unwrap();
    n
}

fn bench(c: &mut Criterion) {
    let (input, output) = (free_port(), free_port());
    let rx = UdpSocket::bind(("127.0.0.1", output)).unwrap();
    rx.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    tx.connect(("127.0.0.1", input)).unwrap();
    let dir = std::env::temp_dir().join(format!("rigmap-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("rigmap.toml");
    std::fs::write(
        &config,
        format!(
            "[armature]\nfile = {:?}\n[source]\nkind = \"osc\"\nbind = \"127.0.0.1:{input}\"\ncoordinates = \"millimetres\"\n\
             [service]\nidle_hz = 1\nstatus_every_s = 0\n[[output.osc]]\ndestinations = [\"127.0.0.1:{output}\"]\nrate_hz = 0\n",
            concat!(env!("CARGO_MANIFEST_DIR"), "/config/armatures/lamp.toml")
        ),
    )
    .unwrap();
    let service = Service {
        child: Command::new(env!("CARGO_BIN_EXE_rigmap"))
            .args(["run", "--config", config.to_str().unwrap()])
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    };
    let mut buf = [0u8; 4096];
    // Up once the first idle tick arrives.
    let deadline = Instant::now() + Duration::from_secs(20);
    while rx.recv(&mut buf).is_err() {
        assert!(Instant::now() < deadline, "rigmap did not start");
    }
    let frames: Vec<Vec<u8>> = (0..200).map(bundle).collect();
    let mut k = 0usize;
    let mut one = |buf: &mut [u8]| -> Duration {
        drain(&rx, buf);
        k += 1;
        let t = Instant::now();
        tx.send(&frames[k % frames.len()]).unwrap();
        let _ = rx.recv(buf);
        t.elapsed()
    };
    for _ in 0..200 {
        one(&mut buf);
    }
    let mut samples: Vec<Duration> = (0..2000)
        .map(|_| {
            let d = one(&mut buf);
            std::thread::sleep(Duration::from_micros(500));
            d
        })
        .collect();
    samples.sort();
    let pct = |p: f64| samples[((samples.len() - 1) as f64 * p) as usize].as_secs_f64() * 1e6;
    eprintln!(
        "end to end, OSC in → OSC out over loopback: p50 {:.0} µs, p90 {:.0} µs, p99 {:.0} µs, max {:.0} µs",
        pct(0.5),
        pct(0.9),
        pct(0.99),
        pct(1.0)
    );
    let mut group = c.benchmark_group("end_to_end");
    group.bench_function("osc_in_to_osc_out", |b| {
        b.iter_custom(|iters| (0..iters).map(|_| one(&mut buf)).sum())
    });
    group.finish();

    for rate in [1000u32, 5000] {
        drain(&rx, &mut buf);
        let seconds = 3.0;
        let start = Instant::now();
        let n = (f64::from(rate) * seconds) as usize;
        let mut received = 0;
        rx.set_nonblocking(true).unwrap();
        for i in 0..n {
            tx.send(&frames[i % frames.len()]).unwrap();
            while rx.recv(&mut buf).is_ok() {
                received += 1;
            }
            let due = start + Duration::from_secs_f64(i as f64 / f64::from(rate));
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        let took = start.elapsed().as_secs_f64();
        // After the input stops: only what was in flight, then nothing (no backlog).
        std::thread::sleep(Duration::from_millis(20));
        let tail = drain(&rx, &mut buf);
        std::thread::sleep(Duration::from_millis(300));
        let late = drain(&rx, &mut buf);
        eprintln!(
            "sustained {rate} bundles/s for {took:.1} s: {:.0} output frames/s, {tail} in flight at the end, {late} after 20 ms",
            f64::from(received) / took
        );
    }
    eprintln!(
        "resident memory of rigmap run: {:.1} MiB",
        rss_kib(service.child.id()) as f64 / 1024.0
    );
    drop(service);
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
