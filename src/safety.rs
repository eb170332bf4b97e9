//! The safety layer: what the servos may do this frame, decided in one place, before any
//! output.
//!
//! - **Start**: every channel is at neutral from the moment its port opens; until a performer
//!   is tracked the intent stays *neutral*.
//! - **Following**: a tracked frame arrived within `lost_after`; channels follow the pose,
//!   easing in at the safe speed whenever they start following again.
//! - **Tracking lost** (no frame for `lost_after`, or the source says the user is gone): *hold*
//!   for `hold`, then ease to *neutral* and stay there until a performer is back.
//! - **E-stop** (an OSC control message from an allowed address, or SIGUSR1; released by a
//!   signed control message or SIGUSR2, see `service::control`): motion stops, servos *hold*
//!   their pulse (`estop = "hold"`) or their pulses stop (`estop = "off"`), until released.
//! - **Stop** (SIGTERM, SIGINT): ease to neutral, for at most `stop_within`, then each output's
//!   `at_exit` (pulses off, by default). Under e-stop nothing moves: the exit comes at once.

use std::time::{Duration, Instant};

/// What the channels should do this frame: the safety layer's decision, which every output
/// carries out its own way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Intent {
    /// Follow the pose.
    Follow,
    /// Ease to neutral at the safe speed.
    Neutral,
    /// Stay where they are.
    Hold,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstopMode {
    Hold,
    Off,
}

impl EstopMode {
    /// As the TOML writes it.
    pub fn name(self) -> &'static str {
        match self {
            EstopMode::Hold => "hold",
            EstopMode::Off => "off",
        }
    }
}

/// `[safety]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetySettings {
    pub lost_after: Duration,
    pub hold: Duration,
    pub stop_within: Duration,
    pub estop: EstopMode,
}

impl Default for SafetySettings {
    fn default() -> SafetySettings {
        SafetySettings {
            lost_after: Duration::from_millis(500),
            hold: Duration::from_secs(2),
            stop_within: Duration::from_secs(5),
            estop: EstopMode::Hold,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// No performer yet: neutral.
    Waiting,
    Following,
    /// Tracking lost: holding until `hold` has passed.
    Holding,
    /// Lost for longer than `hold`: at neutral.
    Resting,
    /// Shutting down: easing to neutral.
    Stopping,
}

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::Waiting => "waiting",
            Phase::Following => "following",
            Phase::Holding => "holding",
            Phase::Resting => "resting",
            Phase::Stopping => "stopping",
        }
    }
}

#[derive(Debug, Clone)]
pub struct Safety {
    pub settings: SafetySettings,
    phase: Phase,
    /// When the current phase began.
    since: Instant,
    last_frame: Option<Instant>,
    estop: bool,
}

impl Safety {
    pub fn new(settings: SafetySettings, now: Instant) -> Safety {
        Safety {
            settings,
            phase: Phase::Waiting,
            since: now,
            last_frame: None,
            estop: false,
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    pub fn estopped(&self) -> bool {
        self.estop
    }

    fn enter(&mut self, phase: Phase, now: Instant) {
        if self.phase != phase {
            self.phase = phase;
            self.since = now;
        }
    }

    /// A tracked frame arrived.
    pub fn frame(&mut self, now: Instant) {
        self.last_frame = Some(now);
        if self.phase != Phase::Stopping {
            self.enter(Phase::Following, now);
        }
    }

    /// The performer is gone (the source said so).
    pub fn lost(&mut self, now: Instant) {
        if self.phase == Phase::Following {
            self.enter(Phase::Holding, now);
        }
    }

    pub fn set_estop(&mut self, on: bool) {
        self.estop = on;
    }

    pub fn stop(&mut self, now: Instant) {
        self.enter(Phase::Stopping, now);
    }

    /// Whether stopping is over: the outputs are at neutral, the time is up, or e-stop holds.
    pub fn stop_done(&self, now: Instant, settled: bool) -> bool {
        self.phase == Phase::Stopping
            && (settled
                || self.estop
                || now.duration_since(self.since) >= self.settings.stop_within)
    }

    /// This frame's intent, and whether pulses are off.
    pub fn tick(&mut self, now: Instant) -> (Intent, bool) {
        if self.phase == Phase::Following
            && self
                .last_frame
                .is_none_or(|t| now.duration_since(t) >= self.settings.lost_after)
        {
            // Held from the last frame on.
            let from = self
                .last_frame
                .map_or(now, |t| t + self.settings.lost_after);
            self.phase = Phase::Holding;
            self.since = from.min(now);
        }
        if self.phase == Phase::Holding && now.duration_since(self.since) >= self.settings.hold {
            self.enter(Phase::Resting, now);
        }
        if self.estop {
            return (Intent::Hold, self.settings.estop == EstopMode::Off);
        }
        match self.phase {
            Phase::Following => (Intent::Follow, false),
            Phase::Holding => (Intent::Hold, false),
            Phase::Waiting | Phase::Resting | Phase::Stopping => (Intent::Neutral, false),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loss_holds_then_rests_and_a_performer_brings_it_back() {
        let t0 = Instant::now();
        let ms = |m| t0 + Duration::from_millis(m);
        let mut s = Safety::new(SafetySettings::default(), t0);
        assert_eq!(s.tick(ms(0)), (Intent::Neutral, false));
        s.frame(ms(10));
        assert_eq!(s.tick(ms(20)), (Intent::Follow, false));
        assert_eq!(s.tick(ms(400)), (Intent::Follow, false));
        // 500 ms without a frame: hold, timed from the last frame.
        assert_eq!(s.tick(ms(510)), (Intent::Hold, false));
        assert_eq!(s.phase(), Phase::Holding);
        assert_eq!(s.tick(ms(2400)), (Intent::Hold, false));
        // 2 s of holding: rest at neutral.
        assert_eq!(s.tick(ms(2510)), (Intent::Neutral, false));
        assert_eq!(s.phase(), Phase::Resting);
        s.frame(ms(3000));
        assert_eq!(s.tick(ms(3000)), (Intent::Follow, false));
        // The source says the user left: hold at once.
        s.lost(ms(3100));
        assert_eq!(s.tick(ms(3100)), (Intent::Hold, false));
    }

    #[test]
    fn estop_stops_motion_until_released_and_stopping_eases_to_neutral() {
        let t0 = Instant::now();
        let ms = |m| t0 + Duration::from_millis(m);
        let mut s = Safety::new(
            SafetySettings {
                estop: EstopMode::Off,
                ..SafetySettings::default()
            },
            t0,
        );
        s.frame(ms(0));
        s.set_estop(true);
        assert_eq!(s.tick(ms(10)), (Intent::Hold, true));
        s.frame(ms(20));
        assert_eq!(
            s.tick(ms(20)),
            (Intent::Hold, true),
            "frames do not release it"
        );
        s.set_estop(false);
        assert_eq!(s.tick(ms(30)), (Intent::Follow, false));
        s.stop(ms(40));
        s.frame(ms(50));
        assert_eq!(s.tick(ms(50)), (Intent::Neutral, false));
        assert!(!s.stop_done(ms(100), false));
        assert!(s.stop_done(ms(100), true), "settled at neutral");
        assert!(s.stop_done(ms(5040), false), "the time is up");
        s.set_estop(true);
        assert!(s.stop_done(ms(60), false), "under e-stop, no easing");
    }
}
