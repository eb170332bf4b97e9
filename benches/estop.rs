//! E-stop latency of `rigmap run`, the real binary: SIGUSR1 sent → the Maestro's pulses-off
//! command (`84 00 00 00`) read on a pseudo-terminal, with the demo performer moving the
//! servo. Measured in steady state (Criterion's mean, and p50/p99/max printed) and while the
//! service reloads 10,000-bone armatures back to back (two files in turn, so each reload maps
//! again), with the reload times the service logs.

use std::io::{BufRead, BufReader, Read};
use std::os::fd::AsRawFd;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use rigmap::armature::synthetic::{Shape, gltf_file};
use serialport::{SerialPort, TTYPort};

struct Service {
    child: Child,
    log: Receiver<String>,
}

impl Drop for Service {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Sends a signal straight from this process (no `kill` process started in between, which
/// would add milliseconds to every measurement).
fn signal(child: &Child, sig: libc::c_int) {
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, sig) }, 0);
}

fn config(rig: &Path, pts: &str) -> String {
    format!(
        "[armature]\nfile = {rig:?}\n\n[[output.servo]]\ncontroller = \"maestro\"\nport = {pts:?}\nerrors_every_ms = 0\nkeepalive_ms = 100\n\
         [[output.servo.channel]]\nchannel = 0\nbone = \"b0\"\naxis = \"x\"\n\n\
         [service]\nstatus_every_s = 0\n\n[safety]\nestop = \"off\"\n"
    )
}

/// Waits for `84 00 00 00` on the board; the time it took.
fn until_off(board: &mut TTYPort, since: Instant) -> Duration {
    let mut bytes = Vec::new();
    let mut buf = [0u8; 256];
    loop {
        if let Ok(n) = board.read(&mut buf) {
            bytes.extend_from_slice(&buf[..n]);
            if bytes.windows(4).any(|w| w == [0x84, 0, 0, 0]) {
                return since.elapsed();
            }
        }
        assert!(
            since.elapsed() < Duration::from_secs(5),
            "the e-stop never cut the pulses"
        );
    }
}

/// One e-stop: engage, time the cut, release, and let the writer resume.
fn one(service: &Service, board: &mut TTYPort) -> Duration {
    let mut buf = [0u8; 256];
    while board.read(&mut buf).is_ok_and(|n| n > 0) {}
    let t = Instant::now();
    signal(&service.child, libc::SIGUSR1);
    let d = until_off(board, t);
    signal(&service.child, libc::SIGUSR2);
    // Past a loop tick (at most 1/30 s), so the release is taken before the next engage.
    std::thread::sleep(Duration::from_millis(60));
    d
}

fn stats(v: &mut [Duration]) -> String {
    v.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1000.0;
    let at = |q: f64| ms(v[((v.len() - 1) as f64 * q).round() as usize]);
    format!(
        "p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms over {}",
        at(0.5),
        at(0.99),
        ms(v[v.len() - 1]),
        v.len()
    )
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("rigmap-bench-estop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mut board, slave) = TTYPort::pair().unwrap();
    for fd in [board.as_raw_fd(), slave.as_raw_fd()] {
        // SAFETY: fcntl on a descriptor this process owns, setting only FD_CLOEXEC.
        unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) };
    }
    board.set_timeout(Duration::from_millis(1)).unwrap();
    let pts = slave.name().unwrap();
    let rigs: Vec<_> = [
        (50, Shape::Chain, "small"),
        (10_000, Shape::Chain, "chain"),
        (10_000, Shape::Flat, "flat"),
    ]
    .iter()
    .map(|&(n, shape, name)| {
        let p = dir.join(format!("{name}.gltf"));
        std::fs::write(&p, gltf_file(n, shape)).unwrap();
        p
    })
    .collect();
    let path = dir.join("rigmap.toml");
    std::fs::write(&path, config(&rigs[0], &pts)).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args(["run", "--config", path.to_str().unwrap()])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, log) = std::sync::mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for l in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(l);
        }
    });
    let service = Service { child, log };
    let deadline = Instant::now() + Duration::from_secs(20);
    while !service
        .log
        .recv_timeout(Duration::from_millis(100))
        .is_ok_and(|l| l.contains("running"))
    {
        assert!(Instant::now() < deadline, "rigmap did not start");
    }
    std::thread::sleep(Duration::from_millis(500));

    let mut steady: Vec<Duration> = (0..100).map(|_| one(&service, &mut board)).collect();
    eprintln!("e-stop, steady state: {}", stats(&mut steady));
    let mut group = c.benchmark_group("estop");
    group.sample_size(20);
    group.bench_function("steady", |b| {
        b.iter_custom(|iters| (0..iters).map(|_| one(&service, &mut board)).sum())
    });
    group.finish();

    // Reloads of 10,000 bones back to back, e-stops all the while.
    let mut during = Vec::new();
    let mut reload_ms = Vec::new();
    for k in 0..30 {
        std::fs::write(&path, config(&rigs[1 + k % 2], &pts)).unwrap();
        signal(&service.child, libc::SIGHUP);
        let t = Instant::now();
        loop {
            during.push(one(&service, &mut board));
            let applied = service.log.try_iter().find(|l| l.contains("applied"));
            if let Some(l) = applied {
                if let Some(ms) = l
                    .split("prepared in ")
                    .nth(1)
                    .and_then(|s| s.split(' ').next())
                {
                    reload_ms.push(ms.parse::<f64>().unwrap_or(f64::NAN));
                }
                break;
            }
            assert!(
                t.elapsed() < Duration::from_secs(60),
                "a reload never finished"
            );
        }
    }
    eprintln!(
        "e-stop, during reloads of 10,000-bone armatures: {}",
        stats(&mut during)
    );
    reload_ms.sort_by(f64::total_cmp);
    eprintln!(
        "reload of a 10,000-bone glTF (read, validate, map, plan): median {:.0} ms, max {:.0} ms",
        reload_ms[reload_ms.len() / 2],
        reload_ms[reload_ms.len() - 1]
    );
    drop(service);
    drop(slave);
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
