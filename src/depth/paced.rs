//! Plays a depth file as a live sensor: each frame falls due by its own timestamp (times the
//! playback speed), the file starts again at its end when looping, and time keeps running
//! forward across loops.
//!
//! Frames are delivered in order, none skipped: a tracker wants every image. A reader that
//! falls more than [`MAX_LAG`] behind is not rushed through the backlog; the clock is set to
//! the frame it is at.

use std::time::{Duration, Instant};

use super::{DepthError, DepthFrame, DepthInfo, DepthSource, Playback, Read};

/// How far behind the recording's clock a reader may fall before the clock waits for it.
pub const MAX_LAG: Duration = Duration::from_millis(500);

/// The frame rate of frames at `times` (seconds), 30 Hz for a single frame, within 1–120 Hz.
pub fn rate_of(times: impl ExactSizeIterator<Item = f64> + Clone) -> f64 {
    let n = times.len();
    let mut all = times;
    match (all.next(), all.last()) {
        (Some(first), Some(last)) if n > 1 => {
            ((n - 1) as f64 / (last - first).max(1e-3)).clamp(1.0, 120.0)
        }
        _ => 30.0,
    }
}

/// A depth file, read frame by frame in its own order.
pub trait Frames: Send {
    fn info(&self) -> &DepthInfo;

    /// Reads the next frame into `frame`, `time_s` on the file's own clock; `false` at the
    /// end of the file.
    fn next_frame(&mut self, frame: &mut DepthFrame) -> Result<bool, DepthError>;

    /// Goes back to the first frame.
    fn rewind(&mut self) -> Result<(), DepthError>;
}

pub struct Paced<F> {
    frames: F,
    playback: Playback,
    /// The next frame, read ahead so its time is known before it is due.
    ahead: DepthFrame,
    have_ahead: bool,
    /// Wall time of the file's `first_s` in the current pass, shifted by lag.
    zero: Option<Instant>,
    first_s: Option<f64>,
    /// Added to the file's times from the second pass on.
    offset_s: f64,
    last_s: f64,
    seq: u64,
    ended: bool,
}

impl<F: Frames> Paced<F> {
    pub fn new(frames: F, playback: Playback) -> Paced<F> {
        let info = frames.info();
        let ahead = DepthFrame::new(info.width, info.height);
        Paced {
            frames,
            playback,
            ahead,
            have_ahead: false,
            zero: None,
            first_s: None,
            offset_s: 0.0,
            last_s: 0.0,
            seq: 0,
            ended: false,
        }
    }

    /// The file underneath.
    pub fn frames(&self) -> &F {
        &self.frames
    }

    /// Reads ahead; at the end of a pass, rewinds when looping. `false`: the end.
    fn fill_ahead(&mut self) -> Result<bool, DepthError> {
        if self.frames.next_frame(&mut self.ahead)? {
            return Ok(true);
        }
        if !self.playback.looping || self.seq == 0 {
            return Ok(false);
        }
        self.frames.rewind()?;
        let period = 1.0 / self.frames.info().rate_hz.max(1e-3);
        let first = self.first_s.unwrap_or(0.0);
        self.offset_s += self.last_s - first + period;
        self.frames.next_frame(&mut self.ahead)
    }
}

impl<F: Frames> DepthSource for Paced<F> {
    fn info(&self) -> &DepthInfo {
        self.frames.info()
    }

    fn read(&mut self, frame: &mut DepthFrame, timeout: Duration) -> Result<Read, DepthError> {
        if self.ended {
            return Ok(Read::Ended);
        }
        if !self.have_ahead {
            if !self.fill_ahead()? {
                self.ended = true;
                return Ok(Read::Ended);
            }
            self.have_ahead = true;
        }
        let own_s = self.ahead.time_s;
        let first = *self.first_s.get_or_insert(own_s);
        let t = own_s - first + self.offset_s;
        if self.playback.speed > 0.0 {
            let now = Instant::now();
            let zero = *self.zero.get_or_insert(now);
            // A file's times are its own: any f64 may come of them, and a day is as far as a
            // frame may be due.
            let after = Duration::try_from_secs_f64((t / self.playback.speed).max(0.0))
                .unwrap_or(Duration::MAX)
                .min(Duration::from_secs(86_400));
            let due = zero + after;
            if due > now {
                let wait = due - now;
                if wait > timeout {
                    std::thread::sleep(timeout);
                    return Ok(Read::Waiting);
                }
                std::thread::sleep(wait);
            } else if now - due > MAX_LAG {
                self.zero = Some(zero + (now - due));
            }
        }
        frame.resize(self.ahead.width, self.ahead.height);
        frame.depth_mm.copy_from_slice(&self.ahead.depth_mm);
        frame.time_s = t;
        frame.seq = self.seq;
        self.seq += 1;
        self.last_s = own_s;
        self.have_ahead = false;
        Ok(Read::Frame)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::depth::Intrinsics;

    /// Frames whose every pixel holds the frame's number, at 50 Hz.
    pub struct Counting {
        info: DepthInfo,
        at: usize,
        count: usize,
    }

    impl Counting {
        pub fn new(count: usize) -> Counting {
            Counting {
                info: DepthInfo {
                    sensor: "counting".into(),
                    width: 4,
                    height: 3,
                    intrinsics: Intrinsics::kinect_v1(4, 3),
                    mirrored: false,
                    rate_hz: 50.0,
                },
                at: 0,
                count,
            }
        }
    }

    impl Frames for Counting {
        fn info(&self) -> &DepthInfo {
            &self.info
        }
        fn next_frame(&mut self, frame: &mut DepthFrame) -> Result<bool, DepthError> {
            if self.at == self.count {
                return Ok(false);
            }
            frame.resize(4, 3);
            frame.depth_mm.fill(self.at as u16 + 1);
            frame.time_s = 10.0 + self.at as f64 * 0.02;
            self.at += 1;
            Ok(true)
        }
        fn rewind(&mut self) -> Result<(), DepthError> {
            self.at = 0;
            Ok(())
        }
    }

    #[test]
    fn a_rate_comes_from_the_times() {
        assert!((rate_of([5.0, 5.1, 5.2].into_iter()) - 10.0).abs() < 1e-9);
        assert_eq!(rate_of([5.0].into_iter()), 30.0);
        assert_eq!(rate_of([1.0, 1.0].into_iter()), 120.0, "a burst is capped");
    }

    #[test]
    fn frames_come_at_their_own_rate_then_the_end() {
        let mut p = Paced::new(Counting::new(5), Playback::default());
        let mut f = DepthFrame::new(1, 1);
        let start = Instant::now();
        let mut got = Vec::new();
        loop {
            match p.read(&mut f, Duration::from_millis(100)).unwrap() {
                Read::Frame => got.push((f.depth_mm[0], f.time_s, f.seq)),
                Read::Waiting => {}
                Read::Ended => break,
            }
        }
        let took = start.elapsed();
        assert_eq!(got.len(), 5);
        assert_eq!(got[4].0, 5);
        assert!(
            (got[4].1 - 0.08).abs() < 1e-9,
            "time from the first frame: {got:?}"
        );
        assert_eq!(got[4].2, 4);
        assert!(took >= Duration::from_millis(75), "{took:?}");
        assert_eq!(p.read(&mut f, Duration::ZERO).unwrap(), Read::Ended);
    }

    #[test]
    fn looping_runs_time_forward_and_speed_zero_does_not_wait() {
        let mut p = Paced::new(
            Counting::new(3),
            Playback {
                speed: 0.0,
                looping: true,
            },
        );
        let mut f = DepthFrame::new(4, 3);
        let start = Instant::now();
        let mut times = Vec::new();
        let mut values = Vec::new();
        for _ in 0..7 {
            assert_eq!(p.read(&mut f, Duration::ZERO).unwrap(), Read::Frame);
            times.push(f.time_s);
            values.push(f.depth_mm[0]);
        }
        // Paced, the seven would take 120 ms.
        assert!(start.elapsed() < Duration::from_millis(100));
        assert_eq!(values, [1, 2, 3, 1, 2, 3, 1]);
        assert!(
            times.windows(2).all(|w| (w[1] - w[0] - 0.02).abs() < 1e-9),
            "{times:?}"
        );
    }

    #[test]
    fn a_short_timeout_waits_and_says_so() {
        let mut p = Paced::new(
            Counting::new(2),
            Playback {
                speed: 0.1,
                looping: false,
            },
        );
        let mut f = DepthFrame::new(4, 3);
        assert_eq!(p.read(&mut f, Duration::ZERO).unwrap(), Read::Frame);
        // The second frame is due 0.2 s later at a tenth of the speed.
        assert_eq!(
            p.read(&mut f, Duration::from_millis(5)).unwrap(),
            Read::Waiting
        );
        assert_eq!(f.depth_mm[0], 1, "the caller's frame is left as it was");
    }
}
