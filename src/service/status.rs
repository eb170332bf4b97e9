//! The status: frames a second and latency (a frame's arrival to its poses sent), shown on a
//! terminal as a live line every 0.25 s, otherwise logged every `[service] status_every_s`.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use crate::report;

pub struct Status {
    pub every: Duration,
    tty: bool,
    next: Instant,
    window_start: Instant,
    window_frames: u32,
    fps: f64,
    latency_sum: Duration,
    latency_n: u32,
    latency_ms: f64,
}

impl Status {
    pub fn new(every: Duration) -> Status {
        let now = Instant::now();
        Status {
            every,
            tty: std::io::stderr().is_terminal(),
            next: now + Duration::from_secs(1),
            window_start: now,
            window_frames: 0,
            fps: 0.0,
            latency_sum: Duration::ZERO,
            latency_n: 0,
            latency_ms: 0.0,
        }
    }

    pub fn frame(&mut self, latency: Duration) {
        self.window_frames += 1;
        self.latency_sum += latency;
        self.latency_n += 1;
    }

    /// Frames a second over the last whole second.
    pub fn fps(&mut self, now: Instant) -> f64 {
        let span = now.duration_since(self.window_start);
        if span >= Duration::from_secs(1) {
            self.fps = f64::from(self.window_frames) / span.as_secs_f64();
            self.latency_ms = if self.latency_n == 0 {
                0.0
            } else {
                self.latency_sum.as_secs_f64() * 1000.0 / f64::from(self.latency_n)
            };
            self.window_start = now;
            self.window_frames = 0;
            self.latency_sum = Duration::ZERO;
            self.latency_n = 0;
        }
        self.fps
    }

    /// Mean latency over the last whole second, ms.
    pub fn latency_ms(&self) -> f64 {
        self.latency_ms
    }

    pub fn due(&self, now: Instant) -> bool {
        (self.tty || !self.every.is_zero()) && now >= self.next
    }

    pub fn show(&mut self, line: &str, now: Instant) {
        if self.tty {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r{line}\x1b[K");
            let _ = err.flush();
            report::status_line_shown(true);
            self.next = now + Duration::from_millis(250);
        } else {
            report::info(format_args!("{line}"));
            self.next = now + self.every;
        }
    }

    pub fn clear(&mut self) {
        if self.tty {
            let _ = write!(std::io::stderr().lock(), "\r\x1b[K");
            report::status_line_shown(false);
        }
    }
}
