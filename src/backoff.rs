//! Retrying with a growing delay, for whatever can fail and come back: a source that lost its
//! device, a serial port unplugged, a writer thread restarted after a bug. The first retry
//! waits `first`, each failure doubles the wait up to `cap`, and a success starts over.

use std::time::{Duration, Instant};

#[derive(Debug, Clone)]
pub struct Backoff {
    first: Duration,
    cap: Duration,
    delay: Duration,
    retry_at: Instant,
}

impl Backoff {
    /// Due at once, `now`.
    pub fn new(first: Duration, cap: Duration, now: Instant) -> Backoff {
        Backoff {
            first,
            cap,
            delay: first,
            retry_at: now,
        }
    }

    /// Time to try again.
    pub fn due(&self, now: Instant) -> bool {
        now >= self.retry_at
    }

    /// How long until then (zero when due).
    pub fn wait(&self, now: Instant) -> Duration {
        self.retry_at.saturating_duration_since(now)
    }

    /// The wait the next failure schedules.
    pub fn delay(&self) -> Duration {
        self.delay
    }

    /// A try failed: the next one after the current delay, which then doubles (up to the cap).
    pub fn failed(&mut self, now: Instant) {
        self.retry_at = now + self.delay;
        self.delay = (self.delay * 2).min(self.cap);
    }

    /// Something that worked was lost: try again after the current delay (the first, since
    /// it last worked), without growing it.
    pub fn lost(&mut self, now: Instant) {
        self.retry_at = now + self.delay;
    }

    /// A try worked: the next failure waits the first delay again.
    pub fn succeeded(&mut self) {
        self.delay = self.first;
    }

    /// Try again at once.
    pub fn now(&mut self, now: Instant) {
        self.retry_at = now;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubles_to_the_cap_and_starts_over() {
        let t = Instant::now();
        let ms = Duration::from_millis;
        let mut b = Backoff::new(ms(250), ms(1000), t);
        assert!(b.due(t));
        let mut waits = Vec::new();
        for _ in 0..5 {
            b.failed(t);
            waits.push(b.wait(t));
        }
        assert_eq!(waits, [ms(250), ms(500), ms(1000), ms(1000), ms(1000)]);
        assert!(!b.due(t + ms(999)) && b.due(t + ms(1000)));
        b.succeeded();
        b.lost(t);
        assert_eq!(b.wait(t), ms(250), "a loss after a success retries soon");
        b.lost(t);
        assert_eq!(b.delay(), ms(250), "and does not grow the delay");
        b.now(t);
        assert!(b.due(t));
    }
}
