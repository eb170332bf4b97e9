//! The real `rigmap` binary under test: start it, read its log, signal it; pseudo-terminals
//! standing for a Maestro, decoded per Pololu's protocol.

use std::io::{BufRead, BufReader, Read};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};

/// Lines as they come, from a child's pipe.
pub fn lines(pipe: impl Read + Send + 'static) -> Receiver<String> {
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for l in BufReader::new(pipe).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    rx
}

pub struct Rigmap {
    pub child: Child,
    pub log: Receiver<String>,
    pub seen: Vec<String>,
    /// Files the service reads while it runs (its config), removed once it has stopped.
    pub files: Vec<tempfile::TempPath>,
}

impl Rigmap {
    pub fn start(args: &[&str], env: &[(&str, &str)]) -> Rigmap {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_rigmap"));
        cmd.args(args)
            .env_remove("RIGMAP_CONFIG")
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        for (k, v) in env {
            cmd.env(k, v);
        }
        let mut child = cmd.spawn().unwrap();
        let log = lines(child.stderr.take().unwrap());
        Rigmap {
            child,
            log,
            seen: Vec::new(),
            files: Vec::new(),
        }
    }

    /// Waits for a log line containing `text`.
    pub fn wait_log(&mut self, text: &str, timeout: Duration) -> String {
        if let Some(l) = self.seen.iter().find(|l| l.contains(text)) {
            return l.clone();
        }
        self.wait_new_log(text, timeout)
    }

    /// Waits for a log line containing `text` among those not read yet (the next time it
    /// logs a line it logged before).
    pub fn wait_new_log(&mut self, text: &str, timeout: Duration) -> String {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if let Ok(l) = self.log.recv_timeout(Duration::from_millis(50)) {
                self.seen.push(l.clone());
                if l.contains(text) {
                    return l;
                }
            }
            if let Ok(Some(status)) = self.child.try_wait() {
                // What it logged before it exited may still be in the pipe.
                let read = self.seen.len();
                self.drain();
                if let Some(l) = self.seen[read..].iter().find(|l| l.contains(text)) {
                    return l.clone();
                }
                panic!(
                    "rigmap exited ({status}) before logging {text:?}:\n{}",
                    self.seen.join("\n")
                );
            }
        }
        panic!("no {text:?} in rigmap's log:\n{}", self.seen.join("\n"));
    }

    /// After it exited: every line left in the pipe, to its end.
    fn drain(&mut self) {
        while let Ok(l) = self.log.recv_timeout(Duration::from_secs(2)) {
            self.seen.push(l);
        }
    }

    /// Everything it has logged so far.
    pub fn log_so_far(&mut self) -> String {
        while let Ok(l) = self.log.try_recv() {
            self.seen.push(l);
        }
        self.seen.join("\n")
    }

    pub fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .arg(format!("-{sig}"))
            .arg(self.child.id().to_string())
            .status()
            .unwrap();
        assert!(ok.success());
    }

    pub fn wait_exit(&mut self, timeout: Duration) -> std::process::ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                self.drain();
                return s;
            }
            assert!(
                Instant::now() < deadline,
                "rigmap did not exit:\n{}",
                self.seen.join("\n")
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Rigmap {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A pseudo-terminal for a servo controller: the master is the board's side. Neither end is
/// inherited by the rigmap the test starts, so that closing them here makes the port vanish
/// for it, as unplugging a controller does.
pub fn pty() -> (TTYPort, TTYPort, String) {
    use std::os::fd::AsRawFd;
    let (mut master, slave) = TTYPort::pair().unwrap();
    for fd in [master.as_raw_fd(), slave.as_raw_fd()] {
        // SAFETY: fcntl on a descriptor this process owns, setting only FD_CLOEXEC.
        assert_eq!(
            unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) },
            0
        );
    }
    master.set_timeout(Duration::from_millis(20)).unwrap();
    let name = slave.name().unwrap();
    (master, slave, name)
}

/// Reads the controller's side for `d`; decodes Maestro compact Set Targets (84 ch lo hi),
/// skipping Set Speed (87 ch lo hi) and Set Acceleration (89 ch lo hi).
pub fn targets_for(board: &mut TTYPort, d: Duration) -> Vec<(u8, u16)> {
    targets_until(board, |_| false, d)
}

/// As [`targets_for`], ending early once `done`, given the bytes so far, says so (between two
/// whole commands).
pub fn targets_until(
    board: &mut TTYPort,
    mut done: impl FnMut(&[u8]) -> bool,
    timeout: Duration,
) -> Vec<(u8, u16)> {
    let deadline = Instant::now() + timeout;
    let mut bytes = Vec::new();
    let mut buf = [0u8; 512];
    while Instant::now() < deadline && !(bytes.len() % 4 == 0 && done(&bytes)) {
        if let Ok(n) = board.read(&mut buf) {
            bytes.extend_from_slice(&buf[..n]);
        }
    }
    assert_eq!(bytes.len() % 4, 0, "{bytes:02x?}");
    bytes
        .chunks(4)
        .filter(|c| c[0] != 0x87 && c[0] != 0x89)
        .map(|c| {
            assert_eq!(c[0], 0x84, "{bytes:02x?}");
            (c[1], u16::from(c[2]) | u16::from(c[3]) << 7)
        })
        .collect()
}

/// The first targets, however late they come (within `timeout`), and those of the next
/// 200 ms.
pub fn first_targets(board: &mut TTYPort, timeout: Duration) -> Vec<(u8, u16)> {
    let mut t = targets_until(board, |b| !b.is_empty(), timeout);
    t.extend(targets_for(board, Duration::from_millis(200)));
    t
}

/// NiTE's T-pose in performer space (metres: +x the performer's left, +y up, +z facing).
const T_POSE: [(&str, [f64; 3]); 15] = [
    ("head", [0.0, 1.65, 0.0]),
    ("neck", [0.0, 1.45, 0.0]),
    ("torso", [0.0, 1.15, 0.0]),
    ("l_shoulder", [0.18, 1.42, 0.0]),
    ("l_elbow", [0.46, 1.42, 0.0]),
    ("l_hand", [0.74, 1.42, 0.0]),
    ("r_shoulder", [-0.18, 1.42, 0.0]),
    ("r_elbow", [-0.46, 1.42, 0.0]),
    ("r_hand", [-0.74, 1.42, 0.0]),
    ("l_hip", [0.10, 0.92, 0.0]),
    ("l_knee", [0.10, 0.50, 0.0]),
    ("l_foot", [0.10, 0.08, 0.0]),
    ("r_hip", [-0.10, 0.92, 0.0]),
    ("r_knee", [-0.10, 0.50, 0.0]),
    ("r_foot", [-0.10, 0.08, 0.0]),
];

/// One OSCeleton bundle in real-world millimetres (`-xr`, `coordinates = "millimetres"`): the
/// T-pose with the left arm raised by `left_arm_deg`, seen by a sensor 2.5 m in front, as
/// `tests/peers/osc_send.py arm` sends it.
pub fn arm_bundle(user: i32, left_arm_deg: f64) -> Vec<u8> {
    use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};
    let a = left_arm_deg.to_radians();
    let content = T_POSE
        .iter()
        .map(|&(name, p)| {
            let [x, y, z] = match name {
                "l_elbow" => [0.18 + 0.28 * a.cos(), 1.42 + 0.28 * a.sin(), 0.0],
                "l_hand" => [0.18 + 0.56 * a.cos(), 1.42 + 0.56 * a.sin(), 0.0],
                _ => p,
            };
            OscPacket::Message(OscMessage {
                addr: "/joint".into(),
                args: vec![
                    OscType::String(name.into()),
                    OscType::Int(user),
                    OscType::Float((-1000.0 * x) as f32),
                    OscType::Float((1000.0 * y - 1000.0) as f32),
                    OscType::Float((2500.0 - 1000.0 * z) as f32),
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

/// `levels` nested `#bundle`s, each the whole rest of the datagram, written by hand as an
/// attacker would (no encoder would recurse that deep either).
pub fn nested_bundles(levels: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(levels * 20);
    for level in 0..levels {
        out.extend_from_slice(b"#bundle\0");
        out.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0, 1]);
        if level + 1 < levels {
            let rest = (levels - level - 1) * 20 - 4;
            out.extend_from_slice(&(rest as i32).to_be_bytes());
        }
    }
    out
}

/// Reads the controller's side until `pattern` arrives; how long it took, or None by
/// `timeout`. Bytes before it are dropped.
pub fn time_until(board: &mut TTYPort, pattern: &[u8], timeout: Duration) -> Option<Duration> {
    let start = Instant::now();
    let mut bytes = Vec::new();
    let mut buf = [0u8; 512];
    while start.elapsed() < timeout {
        if let Ok(n) = board.read(&mut buf) {
            bytes.extend_from_slice(&buf[..n]);
            if bytes.windows(pattern.len()).any(|w| w == pattern) {
                return Some(start.elapsed());
            }
        }
    }
    None
}
