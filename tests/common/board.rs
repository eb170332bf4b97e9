//! A servo controller on the board side of a pseudo-terminal: reads what rigmap writes,
//! answers as the real board would (a Firmata version report, a Maestro's error bytes), and
//! decodes the targets, in order, as (channel, µs); 0 µs is pulses off.

use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use serialport::TTYPort;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Maestro,
    Ssc32,
    Firmata,
}

impl Kind {
    pub fn of(controller: &str) -> Kind {
        match controller {
            "ssc32" => Kind::Ssc32,
            "firmata" => Kind::Firmata,
            _ => Kind::Maestro,
        }
    }
}

/// Records until `stop` is set, then returns the decoded targets.
pub fn record(board: TTYPort, kind: Kind, stop: Arc<AtomicBool>) -> JoinHandle<Vec<(u8, f64)>> {
    let timed = record_timed(board, kind, stop);
    std::thread::spawn(move || {
        let t = timed.join().unwrap();
        t.into_iter().map(|(ch, us, _)| (ch, us)).collect()
    })
}

/// As [`record`], with the time each target arrived.
pub fn record_timed(
    board: TTYPort,
    kind: Kind,
    stop: Arc<AtomicBool>,
) -> JoinHandle<Vec<(u8, f64, Instant)>> {
    let (shared, recorder) = record_shared(board, kind, stop);
    std::thread::spawn(move || {
        recorder.join().unwrap();
        std::mem::take(&mut *shared.lock().unwrap())
    })
}

/// Targets as they arrive: (channel, µs, when).
pub type Shared = Arc<Mutex<Vec<(u8, f64, Instant)>>>;

/// As [`record_timed`], the targets readable while it records.
pub fn record_shared(
    mut board: TTYPort,
    kind: Kind,
    stop: Arc<AtomicBool>,
) -> (Shared, JoinHandle<()>) {
    let timed = Arc::new(Mutex::new(Vec::new()));
    let shared = timed.clone();
    let recorder = std::thread::spawn(move || {
        let mut bytes = Vec::new();
        let mut targets = Vec::new();
        let mut buf = [0u8; 4096];
        let mut at = 0;
        while !stop.load(Ordering::Relaxed) {
            if let Ok(n) = board.read(&mut buf) {
                bytes.extend_from_slice(&buf[..n]);
            }
            let now = Instant::now();
            let (used, answer) = decode(kind, &bytes[at..], &mut targets);
            at += used;
            timed
                .lock()
                .unwrap()
                .extend(targets.drain(..).map(|(ch, us)| (ch, us, now)));
            if !answer.is_empty() {
                let _ = board.write_all(&answer);
            }
        }
    });
    (shared, recorder)
}

/// Decodes whole commands from `b`; returns the bytes used and what the board answers.
fn decode(kind: Kind, b: &[u8], targets: &mut Vec<(u8, f64)>) -> (usize, Vec<u8>) {
    let mut k = 0;
    let mut answer = Vec::new();
    let u14 = |lo: u8, hi: u8| u16::from(lo) | u16::from(hi) << 7;
    loop {
        let rest = &b[k..];
        let used = match kind {
            Kind::Maestro => {
                // The Pololu protocol's 0xAA, device, command & 0x7F: the compact command.
                let (skip, cmd) = match rest {
                    [0xAA, _, c, ..] => (2, c | 0x80),
                    [c, ..] => (0, *c),
                    [] => break,
                };
                let r = &rest[skip..];
                match (cmd, r) {
                    (0x84, [_, ch, lo, hi, ..]) => {
                        targets.push((*ch, f64::from(u14(*lo, *hi)) / 4.0));
                        skip + 4
                    }
                    (0x87 | 0x89, [_, _, _, _, ..]) => skip + 4,
                    (0x9F, [_, n, ch, data @ ..]) if data.len() >= 2 * usize::from(*n) => {
                        for i in 0..*n {
                            let q = u14(data[2 * usize::from(i)], data[2 * usize::from(i) + 1]);
                            targets.push((ch + i, f64::from(q) / 4.0));
                        }
                        skip + 3 + 2 * usize::from(*n)
                    }
                    (0xA2, [_, ..]) => skip + 1,
                    (0xA1, [_, ..]) => {
                        answer.extend_from_slice(&[0, 0]);
                        skip + 1
                    }
                    (0x84 | 0x87 | 0x89 | 0x9F, _) => break,
                    _ => panic!("not a Maestro command: {rest:02x?}"),
                }
            }
            Kind::Ssc32 => {
                let Some(end) = rest.iter().position(|&c| c == b'\r') else {
                    break;
                };
                let line = std::str::from_utf8(&rest[..end]).expect("SSC-32 commands are ASCII");
                let moves = line.split('T').next().unwrap_or("");
                for m in moves.split('#').filter(|m| !m.is_empty()) {
                    let (ch, us) = m.split_once('P').unwrap_or_else(|| panic!("{line:?}"));
                    targets.push((ch.parse().unwrap(), us.parse().unwrap()));
                }
                end + 1
            }
            Kind::Firmata => match rest {
                [0xF9, ..] => {
                    // REPORT_VERSION 2.5, then the firmware report, as StandardFirmata.
                    answer.extend_from_slice(&[
                        0xF9, 0x02, 0x05, 0xF0, 0x79, 0x02, 0x05, b'S', 0, b'F', 0, 0xF7,
                    ]);
                    1
                }
                [c @ 0xE0..=0xEF, lo, hi, ..] => {
                    targets.push((c & 0x0F, f64::from(u14(*lo, *hi))));
                    3
                }
                [0xF4, pin, mode, ..] => {
                    if *mode != 0x04 {
                        targets.push((*pin, 0.0));
                    }
                    3
                }
                [0xF0, ..] => {
                    let Some(end) = rest.iter().position(|&c| c == 0xF7) else {
                        break;
                    };
                    if let [0xF0, 0x6F, pin, lo, hi, 0xF7] = rest[..=end] {
                        targets.push((pin, f64::from(u14(lo, hi))));
                    }
                    end + 1
                }
                [] | [0xE0..=0xEF, ..] | [0xF4, ..] => break,
                _ => panic!("not a Firmata message: {rest:02x?}"),
            },
        };
        k += used;
    }
    (k, answer)
}
