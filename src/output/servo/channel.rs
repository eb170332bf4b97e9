//! One servo channel: an armature bone's angle about one axis turned into a pulse width, moved
//! no faster than the channel allows, and held inside its hard limits.
//!
//! The angle ([`Axis`]) is one of the bone's Euler angles `x`, `y`, `z` (in the bone's Euler
//! order, as `rigmap retarget` prints them), or its `twist`: the turn about the bone's own
//! axis from a swing–twist split, which stays meaningful when the bone also swings far. Of a
//! rotation's two Euler triples the channel follows the one nearest the frame before, so an
//! angle does not flip by half a turn when the middle angle passes 90°; then the angle is
//! unwrapped (it never jumps a whole turn). Then, in this order: `invert` negates the angle;
//! the angle is held to `angle_deg` and mapped linearly onto `pulse_us`; `trim_us` is added;
//! the slew limiter
//! moves the commanded pulse toward that target at no more than `speed_deg_s` and
//! `accel_deg_s2` (turned into µs by the channel's own scale); the hard limits `limits_us` clamp
//! the result. The clamp is the last step and the only way to make a [`Pulse`]: whatever comes
//! in (NaN, infinities, a filter's overshoot, a config whose ranges exceed the limits), no pulse
//! outside the limits can reach a controller.

use crate::retarget::{Axis, BonePose};
use crate::rotation::euler::nearest_triple;
use crate::safety::Intent;

/// The widest pulse any supported controller takes, µs (the Maestro's 14-bit target in
/// quarter-microseconds).
pub const MAX_PULSE_US: f64 = 4095.75;

/// A pulse width in quarter-microseconds, inside its channel's hard limits: made only by
/// [`Limits::clamp`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
pub struct Pulse(u16);

impl Pulse {
    pub fn quarter_us(self) -> u16 {
        self.0
    }

    /// Whole microseconds, rounded.
    pub fn us(self) -> u16 {
        ((u32::from(self.0) + 2) / 4) as u16
    }
}

/// A channel's hard pulse limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    min_qus: u16,
    max_qus: u16,
}

/// Why a pulse range is refused; the message leads with the range, `[min, max]: ...`.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LimitsError {
    #[error("[{}, {}]: limits must be numbers", .0.0, .0.1)]
    NotNumbers((f64, f64)),
    #[error("[{}, {}]: min must be below max", .0.0, .0.1)]
    Reversed((f64, f64)),
    #[error("[{}, {}]: pulses are 1 to {MAX_PULSE_US} µs", .0.0, .0.1)]
    OutOfRange((f64, f64)),
}

impl LimitsError {
    /// The reason alone, without the range.
    pub fn reason(&self) -> String {
        let full = self.to_string();
        full.split_once(": ")
            .map_or(full.clone(), |(_, r)| r.to_string())
    }
}

impl Limits {
    /// `[min_us, max_us]`: finite, min below max, within 1..=4095.75 µs.
    pub fn new(min_us: f64, max_us: f64) -> Result<Limits, LimitsError> {
        let range = (min_us, max_us);
        if !(min_us.is_finite() && max_us.is_finite()) {
            return Err(LimitsError::NotNumbers(range));
        }
        if min_us >= max_us {
            return Err(LimitsError::Reversed(range));
        }
        if min_us < 1.0 || max_us > MAX_PULSE_US {
            return Err(LimitsError::OutOfRange(range));
        }
        Ok(Limits {
            min_qus: (min_us * 4.0).ceil() as u16,
            max_qus: (max_us * 4.0).floor() as u16,
        })
    }

    /// Limits in units other than µs, for outputs that reuse the channel (a DMX channel's
    /// values: [`crate::output::dmx`]): `[min, max]` finite, min below max, within 0..=16383.75.
    pub fn of_units(min: f64, max: f64) -> Option<Limits> {
        (min.is_finite() && max.is_finite() && min < max && min >= 0.0 && max <= 16383.75).then(
            || Limits {
                min_qus: (min * 4.0).ceil() as u16,
                max_qus: (max * 4.0).floor() as u16,
            },
        )
    }

    pub fn min_us(&self) -> f64 {
        f64::from(self.min_qus) / 4.0
    }

    pub fn max_us(&self) -> f64 {
        f64::from(self.max_qus) / 4.0
    }

    /// The limits stretched to take in `us` (rounded to a quarter-µs, within what a `u16` of
    /// quarter-µs holds; a servo's pulses come from limits within 1..=4095.75 µs):
    /// for a servo a reload left outside its new, narrower limits, which eases in from where it
    /// is rather than jumping to the nearest limit.
    fn taking_in(&self, us: f64) -> Limits {
        if !us.is_finite() {
            return *self;
        }
        let q = (us * 4.0).round().clamp(0.0, f64::from(u16::MAX)) as u16;
        Limits {
            min_qus: self.min_qus.min(q),
            max_qus: self.max_qus.max(q),
        }
    }

    fn contains(&self, us: f64) -> bool {
        (self.min_us()..=self.max_us()).contains(&us)
    }

    /// The pulse nearest `us` inside the limits; NaN (which nothing upstream should let
    /// through) becomes the middle of the limits.
    pub fn clamp(&self, us: f64) -> Pulse {
        let q = us * 4.0;
        let q = if q.is_nan() {
            (f64::from(self.min_qus) + f64::from(self.max_qus)) / 2.0
        } else {
            q.round()
                .clamp(f64::from(self.min_qus), f64::from(self.max_qus))
        };
        Pulse(q as u16)
    }
}

/// A channel as configured and validated.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSpec {
    /// The controller's channel (Firmata: the pin).
    pub channel: u8,
    /// The armature bone, by index, and its name.
    pub bone: usize,
    pub bone_name: String,
    pub axis: Axis,
    /// `angle_deg[k]` maps onto `pulse_us[k]`.
    pub angle_deg: [f64; 2],
    pub pulse_us: [f64; 2],
    pub invert: bool,
    pub trim_us: f64,
    /// Where the channel rests: at start, on tracking loss, at shutdown.
    pub neutral_us: f64,
    pub limits: Limits,
    pub speed_deg_s: Option<f64>,
    pub accel_deg_s2: Option<f64>,
    /// `range = "kinetic"`: `angle_deg` is the performer's range for this angle, learned from
    /// a calibration pass or a recording (`rigmap range`), so the performer's whole motion
    /// uses the servo's whole travel.
    pub kinetic: bool,
}

impl ChannelSpec {
    /// µs of pulse per degree of angle (negative when the ranges run opposite ways).
    /// 0 for ranges that make no scale (the loader refuses them).
    pub fn us_per_deg(&self) -> f64 {
        let s = (self.pulse_us[1] - self.pulse_us[0]) / (self.angle_deg[1] - self.angle_deg[0]);
        if s.is_finite() { s } else { 0.0 }
    }

    /// The pulse (before limits) for an angle; neutral where the ranges make no sense (the
    /// loader refuses them, but nothing here may panic or pass NaN on).
    pub fn target_us(&self, angle_deg: f64) -> f64 {
        let a = if self.invert { -angle_deg } else { angle_deg };
        let (lo, hi) = (
            self.angle_deg[0].min(self.angle_deg[1]),
            self.angle_deg[0].max(self.angle_deg[1]),
        );
        let us = if lo.is_finite() && hi.is_finite() && lo < hi && a.is_finite() {
            self.pulse_us[0]
                + (a.clamp(lo, hi) - self.angle_deg[0]) * self.us_per_deg()
                + self.trim_us
        } else {
            f64::NAN
        };
        if us.is_finite() { us } else { self.neutral_us }
    }

    /// The pulse at angle 0, the default neutral.
    pub fn rest_us(&self) -> f64 {
        self.target_us(0.0)
    }
}

/// `x` held to `lo..=hi`, never panicking: NaN bounds are ignored, a NaN `x` becomes 0.
fn bound(x: f64, lo: f64, hi: f64) -> f64 {
    let x = if x.is_nan() { 0.0 } else { x };
    x.max(lo).min(hi)
}

/// A channel's moving state.
#[derive(Debug, Clone)]
pub struct Channel {
    pub spec: ChannelSpec,
    /// Commanded position and velocity, µs and µs/s.
    pos_us: f64,
    vel_us_s: f64,
    /// Easing from neutral after a (re)start: at the safe speed until the target is reached.
    soft: bool,
    pulse: Pulse,
    /// The last step's intent: following again after resting or holding eases in softly too.
    last_intent: Intent,
    /// Started outside the limits (a reload narrowed them): the position moves in at the safe
    /// speed, and the limits in force stretch to take in where it is, shrinking as it moves.
    entering: bool,
    /// The angle followed last, unwrapped (see [`Channel::unwrap`]); `None` when not following.
    last_angle_deg: Option<f64>,
    /// The bone's Euler triple chosen last (see [`Channel::euler`]).
    last_euler: Option<[f64; 3]>,
    /// The target of the last step (inside the limits), µs.
    target_us: f64,
}

impl Channel {
    /// At neutral, easing softly toward the first target.
    pub fn new(spec: ChannelSpec) -> Channel {
        let pulse = spec.limits.clamp(spec.neutral_us);
        let mut c = Channel {
            pos_us: f64::from(pulse.quarter_us()) / 4.0,
            vel_us_s: 0.0,
            soft: true,
            pulse,
            spec,
            last_intent: Intent::Follow,
            entering: false,
            last_angle_deg: None,
            last_euler: None,
            target_us: f64::from(pulse.quarter_us()) / 4.0,
        };
        c.restart();
        c
    }

    /// At `pulse`, easing softly toward the first target. A pulse outside the limits (a reload
    /// that narrowed them) is where the servo is: it eases in from there at the safe speed,
    /// never jumping to the nearest limit.
    pub fn starting_at(spec: ChannelSpec, pulse: Pulse) -> Channel {
        let mut c = Channel::new(spec);
        let us = f64::from(pulse.quarter_us()) / 4.0;
        c.pulse = c.spec.limits.taking_in(us).clamp(us);
        c.restart_here();
        c
    }

    /// At `resume` (a reload's hand-over, see [`Channel::starting_at`]) or else at neutral.
    pub fn resuming(spec: ChannelSpec, resume: Option<Pulse>) -> Channel {
        match resume {
            Some(pulse) => Channel::starting_at(spec, pulse),
            None => Channel::new(spec),
        }
    }

    /// Back at neutral (a controller that has just been (re)opened is assumed to have its
    /// servos parked there), easing softly toward the next target.
    pub fn restart(&mut self) {
        self.last_angle_deg = None;
        self.last_euler = None;
        self.pulse = self.spec.limits.clamp(self.spec.neutral_us);
        self.pos_us = f64::from(self.pulse.quarter_us()) / 4.0;
        self.vel_us_s = 0.0;
        self.soft = true;
        self.entering = false;
    }

    /// Resumes from the pulse last commanded (after pulses were off), easing softly.
    pub fn restart_here(&mut self) {
        self.pos_us = f64::from(self.pulse.quarter_us()) / 4.0;
        self.vel_us_s = 0.0;
        self.soft = true;
        self.entering = !self.spec.limits.contains(self.pos_us);
    }

    pub fn pulse(&self) -> Pulse {
        self.pulse
    }

    /// The angle followed last, before `invert` (`None` when not following).
    pub fn angle_deg(&self) -> Option<f64> {
        self.last_angle_deg
    }

    /// Held at a hard limit.
    pub fn at_limit(&self) -> bool {
        let l = &self.spec.limits;
        self.pulse == l.clamp(l.min_us()) || self.pulse == l.clamp(l.max_us())
    }

    /// Short of its target by more than half a µs (two quarter-µs steps): the slew limit (or
    /// the easing) holds it back.
    pub fn slewing(&self) -> bool {
        (f64::from(self.pulse.quarter_us()) / 4.0 - self.target_us).abs() > 0.5
    }

    /// The bone's angle made continuous in time. Euler angles and twists wrap at ±180°; a servo
    /// must not: a bone turning from 179° to −179° has moved 2°, not 358° (which, clamped to
    /// the angle range, slammed the servo from one end to the other in one frame). Each angle is
    /// taken as the turn nearest the previous one; when following starts, nearest the middle of
    /// `angle_deg`, so that the wrap point lies opposite the range (outside it, for any range
    /// narrower than a full turn).
    ///
    /// A bone that keeps turning (a pirouette) would carry the angle ever further past the
    /// range's end, and the servo would wait there until the performer turned all the way
    /// back. So once the angle is more than half a turn beyond the range, it is taken nearest
    /// the middle again: the servo goes back into its range, at its speed limit.
    fn unwrap(&mut self, raw_deg: f64) -> f64 {
        let [a0, a1] = self.spec.angle_deg;
        let middle = 0.5 * (a0 + a1);
        let nearest = |reference: f64| {
            let turns = ((reference - raw_deg) / 360.0).round();
            // Half a turn either way is a tie: the angle as given.
            if (raw_deg - reference).abs() <= 180.0 || !turns.is_finite() {
                raw_deg
            } else {
                raw_deg + 360.0 * turns
            }
        };
        let mut a = nearest(self.last_angle_deg.unwrap_or(middle));
        if (a - middle).abs() > 180.0 + 0.5 * (a1 - a0).abs() {
            a = nearest(middle);
        }
        self.last_angle_deg = Some(a);
        a
    }

    /// The angle this channel follows for `b`, continuous from the last one asked for (the
    /// Euler triple nearest the frame before, unwrapped), before `invert`; `None` for a bone
    /// whose angle is not a number.
    pub fn follow_angle(&mut self, b: &BonePose) -> Option<f64> {
        let a = match self.spec.axis {
            Axis::X => self.euler(b)[0],
            Axis::Y => self.euler(b)[1],
            Axis::Z => self.euler(b)[2],
            Axis::Twist => Axis::Twist.angle_deg(b),
        };
        a.is_finite().then(|| self.unwrap(a))
    }

    /// The bone's Euler triple, of its two (see [`nearest_triple`]), nearest the one chosen
    /// the frame before: where the bone's middle angle passes 90°, the other two angles go on
    /// turning instead of flipping by half a turn. Both solutions are taken as they are when
    /// following starts.
    fn euler(&mut self, b: &BonePose) -> [f64; 3] {
        let given = b.euler_deg;
        let chosen = match self.last_euler {
            Some(last) if given.iter().all(|a| a.is_finite()) => {
                nearest_triple(given, b.euler_order, &last)
            }
            _ => given,
        };
        self.last_euler = Some(chosen);
        chosen
    }

    /// One frame: `bone` (None when the bone is not driven), `dt_s` since the last step, at
    /// most `safe_speed_deg_s` when easing. Returns the pulse to command.
    pub fn step(
        &mut self,
        bone: Option<&BonePose>,
        intent: Intent,
        dt_s: f64,
        safe_speed_deg_s: f64,
    ) -> Pulse {
        let dt = if dt_s.is_finite() {
            dt_s.clamp(0.0, 0.25)
        } else {
            0.0
        };
        if intent == Intent::Follow && self.last_intent != Intent::Follow {
            self.soft = true;
        }
        if intent != Intent::Follow {
            // Following again starts the angle afresh (nearest the middle of the range).
            self.last_angle_deg = None;
            self.last_euler = None;
        }
        self.last_intent = intent;
        let neutral = self.spec.neutral_us;
        let target = match (intent, bone) {
            (Intent::Hold, _) => {
                self.vel_us_s = 0.0;
                return self.pulse;
            }
            (Intent::Neutral, _) => neutral,
            (Intent::Follow, Some(b)) => match self.follow_angle(b) {
                Some(a) => self.spec.target_us(a),
                None => self.pos_us,
            },
            (Intent::Follow, None) => neutral,
        };
        // The target inside the limits, so that the commanded position never leaves them.
        let (lo, hi) = (self.spec.limits.min_us(), self.spec.limits.max_us());
        let target = if target.is_finite() {
            target.clamp(lo, hi)
        } else {
            self.pos_us
        };
        self.target_us = target;
        let scale = self.spec.us_per_deg().abs();
        let mut speed = self.spec.speed_deg_s.map_or(f64::INFINITY, |s| s * scale);
        if self.soft || self.entering || intent == Intent::Neutral {
            speed = speed.min(safe_speed_deg_s * scale);
        }
        let accel = self.spec.accel_deg_s2.map_or(f64::INFINITY, |a| a * scale);
        self.slew(target, dt, speed, accel);
        if !self.pos_us.is_finite() {
            self.pos_us = target;
        }
        if self.soft && (self.pos_us - target).abs() < 0.5 {
            self.soft = false;
        }
        let limits = if self.entering {
            // The target is inside the limits, so the position only ever moves in.
            self.entering = !self.spec.limits.contains(self.pos_us);
            self.spec.limits.taking_in(self.pos_us)
        } else {
            self.spec.limits
        };
        self.pulse = limits.clamp(self.pos_us);
        self.pulse
    }

    /// Moves toward `target` at no more than `speed` (µs/s), changing speed by no more than
    /// `accel` (µs/s²), and stopping on the target rather than past it.
    fn slew(&mut self, target: f64, dt: f64, speed: f64, accel: f64) {
        let err = target - self.pos_us;
        if speed.is_infinite() && accel.is_infinite() {
            self.pos_us = target;
            self.vel_us_s = 0.0;
            return;
        }
        if dt <= 0.0 {
            return;
        }
        // The fastest velocity that can still stop on the target, capped at `speed`. (`bound`,
        // not `clamp`: absurd configs may make these bounds NaN, which must not panic.)
        let mut want = bound(err / dt, -speed, speed);
        if accel.is_finite() {
            let stop = (2.0 * accel).sqrt() * err.abs().sqrt();
            want = bound(want, -stop, stop);
            self.vel_us_s += bound(want - self.vel_us_s, -accel * dt, accel * dt);
        } else {
            self.vel_us_s = want;
        }
        if !self.vel_us_s.is_finite() {
            self.vel_us_s = 0.0;
        }
        let step = self.vel_us_s * dt;
        if (err >= 0.0 && step >= err) || (err <= 0.0 && step <= err) {
            self.pos_us = target;
            self.vel_us_s = 0.0;
        } else {
            self.pos_us += step;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, UnitQuaternion, Vector3};
    use proptest::prelude::*;

    fn bone(euler_deg: [f64; 3], rotation: UnitQuaternion<f64>) -> BonePose {
        BonePose {
            rotation,
            euler_deg,
            euler_order: Default::default(),
            head: Point3::origin(),
            tail: Point3::origin(),
            driven: true,
            tracked: true,
        }
    }

    fn spec() -> ChannelSpec {
        ChannelSpec {
            channel: 0,
            bone: 0,
            bone_name: "shade".into(),
            axis: Axis::X,
            angle_deg: [-90.0, 90.0],
            pulse_us: [1000.0, 2000.0],
            invert: false,
            trim_us: 0.0,
            neutral_us: 1500.0,
            limits: Limits::new(1100.0, 1900.0).unwrap(),
            speed_deg_s: None,
            accel_deg_s2: None,
            kinetic: false,
        }
    }

    #[test]
    fn the_euler_triple_nearest_the_last_frame_is_followed() {
        use crate::rotation::euler::{EulerOrder, to_euler_deg};
        // Tilted 30° about X, then turned about Y through 90°: the usual triple keeps y
        // within ±90° and flips x and z by half a turn there; x stays 30° in truth.
        let mut c = Channel::new(spec());
        c.soft = false;
        let mut xs = Vec::new();
        for k in 0..=60 {
            let theta = (60.0 + k as f64).to_radians();
            let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), theta)
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 30f64.to_radians());
            let e = to_euler_deg(&q, EulerOrder::Xyz);
            if k == 60 {
                assert!(
                    (e[0].abs() - 150.0).abs() < 1e-6,
                    "the usual triple flips: {e:?}"
                );
            }
            let p = c.step(Some(&bone(e, q)), Intent::Follow, 0.02, 30.0);
            xs.push(f64::from(p.quarter_us()) / 4.0);
        }
        // 30° on a 1000 µs / 180° channel: 1666.7 µs, in every frame.
        assert!(xs.iter().all(|&us| (us - 1666.7).abs() < 1.0), "{xs:?}");
    }

    #[test]
    fn the_other_solution_is_the_same_rotation() {
        use crate::rotation::euler::{EulerOrder, from_euler_deg, other_solution, to_euler_deg};
        let q = UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0);
        for order in EulerOrder::ALL {
            let e = to_euler_deg(&q, order);
            let o = other_solution(e, order);
            let back = from_euler_deg(o, order);
            assert!(back.angle_to(&q) < 1e-9, "{order:?}: {e:?} / {o:?}");
            assert!((o[0] - e[0]).abs() > 1.0, "{order:?}: a different triple");
        }
    }

    #[test]
    fn angles_map_onto_pulses_inside_the_limits() {
        let s = spec();
        assert_eq!(s.target_us(0.0), 1500.0);
        assert_eq!(s.target_us(45.0), 1750.0);
        assert_eq!(s.target_us(500.0), 2000.0, "held to the angle range");
        let mut c = Channel::new(s.clone());
        c.soft = false;
        let p = c.step(
            Some(&bone([45.0, 0.0, 0.0], UnitQuaternion::identity())),
            Intent::Follow,
            0.02,
            30.0,
        );
        assert_eq!(p.quarter_us(), 7000);
        let p = c.step(
            Some(&bone([89.0, 0.0, 0.0], UnitQuaternion::identity())),
            Intent::Follow,
            0.02,
            30.0,
        );
        assert_eq!(p.us(), 1900, "the hard limit");
        let inverted = ChannelSpec {
            invert: true,
            trim_us: 20.0,
            ..s
        };
        assert_eq!(inverted.target_us(45.0), 1270.0);
    }

    #[test]
    fn twist_is_the_turn_about_the_bone() {
        let twist = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 40f64.to_radians());
        let swing = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 70f64.to_radians());
        let b = bone([0.0; 3], swing * twist);
        assert!((Axis::Twist.angle_deg(&b) - 40.0).abs() < 1e-9);
        let b = bone(
            [0.0; 3],
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -170f64.to_radians()),
        );
        assert!((Axis::Twist.angle_deg(&b) + 170.0).abs() < 1e-9);
    }

    #[test]
    fn an_angle_that_wraps_at_180_moves_the_servo_a_little_not_end_to_end() {
        // angle_deg -180..180 over 1000..2000 µs, no speed limit: each step is the target.
        let s = ChannelSpec {
            angle_deg: [-180.0, 180.0],
            limits: Limits::new(900.0, 2100.0).unwrap(),
            ..spec()
        };
        let mut c = Channel::new(s);
        c.soft = false;
        let mut pulses = Vec::new();
        // A bone turning steadily from 170° through 180° to -170° (= 190°).
        for k in 0..21 {
            let raw = 170.0 + k as f64;
            let wrapped = if raw > 180.0 { raw - 360.0 } else { raw };
            let p = c.step(
                Some(&bone([wrapped, 0.0, 0.0], UnitQuaternion::identity())),
                Intent::Follow,
                0.02,
                30.0,
            );
            pulses.push(p.us());
        }
        for w in pulses.windows(2) {
            assert!(w[0].abs_diff(w[1]) <= 3, "a slam: {pulses:?}");
        }
        // Past the range's end it holds there (clamped at 180°: 2000 µs), never the other end.
        assert_eq!(*pulses.last().unwrap(), 2000, "{pulses:?}");
        // A range of ±90°: the wrap point is opposite its middle, at ±180°, outside it.
        let mut c = Channel::new(spec());
        c.soft = false;
        for raw in [100.0, 150.0, -170.0, -100.0, -60.0] {
            let p = c.step(
                Some(&bone([raw, 0.0, 0.0], UnitQuaternion::identity())),
                Intent::Follow,
                0.02,
                30.0,
            );
            // 100°..-100° through 180° stay clamped at the +90° end until the bone comes back.
            if raw != -60.0 {
                assert_eq!(
                    p.us(),
                    1900,
                    "{raw}: held at the hard limit, not slammed across"
                );
            }
        }
    }

    #[test]
    fn a_bone_that_keeps_turning_brings_its_servo_back_into_range() {
        // ±90° over 1000..2000 µs; a pirouette: the twist goes round twice.
        let mut c = Channel::new(spec());
        c.soft = false;
        let mut pulses = Vec::new();
        for k in 0..=144 {
            let turned = 5.0 * k as f64; // 0..720°
            let wrapped = (turned + 180.0).rem_euclid(360.0) - 180.0;
            let p = c.step(
                Some(&bone([wrapped, 0.0, 0.0], UnitQuaternion::identity())),
                Intent::Follow,
                0.02,
                30.0,
            );
            pulses.push((turned, p.us()));
        }
        // Held at the +90° end (the hard limit, 1900 µs) from 90° to 270°, ...
        for &(t, us) in &pulses {
            if (100.0..=265.0).contains(&t) {
                assert_eq!(us, 1900, "at {t}°: {pulses:?}");
            }
        }
        // ... back in range after a whole turn, following as before: 360° + 45° is 45°.
        let at = |deg: f64| pulses.iter().find(|(t, _)| *t == deg).unwrap().1;
        assert_eq!(at(405.0), at(45.0), "{pulses:?}");
        assert_eq!(at(720.0), at(0.0), "{pulses:?}");
    }

    #[test]
    fn narrowed_limits_ease_in_from_where_the_servo_is() {
        // A reload narrowed 1100..1900 to 1400..1600 while the servo stood at 1850 µs.
        let old = Limits::new(1100.0, 1900.0).unwrap();
        let narrow = ChannelSpec {
            limits: Limits::new(1400.0, 1600.0).unwrap(),
            ..spec()
        };
        let mut c = Channel::starting_at(narrow, old.clamp(1850.0));
        assert_eq!(c.pulse().us(), 1850, "no jump at the start");
        let b = bone([90.0, 0.0, 0.0], UnitQuaternion::identity());
        // 30 °/s at 1000/180 µs per degree: 3.33 µs per 20 ms frame, inwards only.
        let mut last = c.pulse();
        for _ in 0..200 {
            let p = c.step(Some(&b), Intent::Follow, 0.02, 30.0);
            assert!(p <= last, "{p:?} after {last:?}: only inwards");
            assert!(
                last.quarter_us() - p.quarter_us() <= 14,
                "{p:?} after {last:?}"
            );
            last = p;
        }
        assert_eq!(
            last.us(),
            1600,
            "inside the new limits, at the nearest one to the target"
        );
        // Inside now: the new limits hold as hard limits again.
        for _ in 0..10 {
            assert!(c.step(Some(&b), Intent::Follow, 0.02, 30.0).us() <= 1600);
        }
    }

    #[test]
    fn a_restart_eases_from_neutral_at_the_safe_speed() {
        let s = ChannelSpec {
            speed_deg_s: Some(360.0),
            ..spec()
        };
        let mut c = Channel::new(s);
        let b = bone([90.0, 0.0, 0.0], UnitQuaternion::identity());
        // 30 °/s at 1000/180 µs per degree: 166.7 µs/s, 3.33 µs per 20 ms frame.
        let p = c.step(Some(&b), Intent::Follow, 0.02, 30.0);
        assert!(
            (f64::from(p.quarter_us()) / 4.0 - 1503.33).abs() < 0.3,
            "{p:?}"
        );
        for _ in 0..200 {
            c.step(Some(&b), Intent::Follow, 0.02, 30.0);
        }
        assert_eq!(c.pulse().us(), 1900);
        // Target reached: the channel's own speed now, 2000 µs/s, 40 µs a frame.
        let down = bone([-90.0, 0.0, 0.0], UnitQuaternion::identity());
        let p = c.step(Some(&down), Intent::Follow, 0.02, 30.0);
        assert_eq!(p.us(), 1860);
        // Neutral: at the safe speed again.
        let p = c.step(Some(&down), Intent::Neutral, 0.02, 30.0);
        assert!(
            (f64::from(p.quarter_us()) / 4.0 - 1856.67).abs() < 0.3,
            "{p:?}"
        );
        let held = c.step(Some(&down), Intent::Hold, 0.02, 30.0);
        assert_eq!(held, p);
    }

    #[test]
    fn acceleration_ramps_the_speed() {
        let s = ChannelSpec {
            speed_deg_s: Some(1000.0),
            accel_deg_s2: Some(900.0),
            ..spec()
        };
        let mut c = Channel::new(s);
        c.soft = false;
        let b = bone([90.0, 0.0, 0.0], UnitQuaternion::identity());
        // 900 °/s² = 5000 µs/s²: after one 10 ms step, 50 µs/s, so 0.5 µs of travel.
        let p1 = c.step(Some(&b), Intent::Follow, 0.01, 30.0);
        let p2 = c.step(Some(&b), Intent::Follow, 0.01, 30.0);
        assert_eq!(p1.quarter_us(), 6002);
        assert_eq!(p2.quarter_us(), 6006);
    }

    #[test]
    fn limits_are_validated() {
        let e = Limits::new(2000.0, 1000.0).unwrap_err();
        assert_eq!(e.to_string(), "[2000, 1000]: min must be below max");
        assert_eq!(e.reason(), "min must be below max");
        assert!(Limits::new(0.0, 1000.0).is_err());
        assert!(Limits::new(500.0, 5000.0).is_err());
        assert!(Limits::new(f64::NAN, 1000.0).is_err());
        let l = Limits::new(999.9, 2000.1).unwrap();
        assert_eq!((l.min_us(), l.max_us()), (1000.0, 2000.0));
        assert_eq!(l.clamp(f64::NAN).us(), 1500);
        assert_eq!(l.clamp(f64::INFINITY).us(), 2000);
        assert_eq!(l.clamp(f64::NEG_INFINITY).us(), 1000);
    }

    fn any_f64() -> impl Strategy<Value = f64> {
        prop_oneof![
            -1e6f64..1e6,
            -400.0f64..400.0,
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(f64::MAX),
        ]
    }

    fn any_spec() -> impl Strategy<Value = ChannelSpec> {
        (
            (1.0f64..4000.0, 1.0f64..4000.0),
            (any_f64(), any_f64(), any_f64(), any_f64()),
            (any_f64(), any_f64(), any::<bool>()),
            (
                proptest::option::of(0.1f64..5000.0),
                proptest::option::of(0.1f64..1e5),
            ),
            0usize..4,
        )
            .prop_filter_map(
                "limits",
                |((a, b), (a0, a1, p0, p1), (trim, neutral, invert), (speed, accel), axis)| {
                    let limits = Limits::new(a.min(b), a.max(b).max(a.min(b) + 1.0)).ok()?;
                    Some(ChannelSpec {
                        channel: 0,
                        bone: 0,
                        bone_name: "b".into(),
                        axis: [Axis::X, Axis::Y, Axis::Z, Axis::Twist][axis],
                        angle_deg: [a0, a1],
                        pulse_us: [p0, p1],
                        invert,
                        trim_us: trim,
                        neutral_us: neutral,
                        limits,
                        speed_deg_s: speed,
                        accel_deg_s2: accel,
                        kinetic: false,
                    })
                },
            )
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

        /// Whatever the config, the input and the timing, every pulse is inside the limits.
        #[test]
        fn no_pulse_leaves_the_limits(
            spec in any_spec(),
            frames in proptest::collection::vec(
                ((any_f64(), any_f64(), any_f64()), (any_f64(), any_f64()), any_f64(), 0usize..3, any::<bool>()),
                1..40,
            ),
        ) {
            let limits = spec.limits;
            let mut c = Channel::new(spec);
            prop_assert!(c.pulse() >= limits.clamp(0.0) && c.pulse() <= limits.clamp(f64::MAX));
            for ((x, y, z), (w, j), dt, intent, driven) in frames {
                let q = nalgebra::Quaternion::new(w, 0.0, j, 0.0);
                let rotation = if q.norm().is_finite() && q.norm() > 1e-9 {
                    UnitQuaternion::from_quaternion(q)
                } else {
                    UnitQuaternion::identity()
                };
                let b = bone([x, y, z], rotation);
                let intent = [Intent::Follow, Intent::Neutral, Intent::Hold][intent];
                let p = c.step(driven.then_some(&b), intent, dt, 30.0);
                prop_assert!(p.quarter_us() >= limits.clamp(0.0).quarter_us(), "{p:?} below {limits:?}");
                prop_assert!(p.quarter_us() <= limits.clamp(f64::MAX).quarter_us(), "{p:?} above {limits:?}");
            }
        }

        /// With a speed limit, no step moves further than the speed allows.
        #[test]
        fn speed_is_respected(
            speed in 1.0f64..720.0,
            angles in proptest::collection::vec(-180.0f64..180.0, 1..60),
            dt in 0.001f64..0.1,
        ) {
            let s = ChannelSpec { speed_deg_s: Some(speed), limits: Limits::new(500.0, 2500.0).unwrap(), ..spec() };
            let per_step_us = speed * s.us_per_deg().abs() * dt;
            let mut c = Channel::new(s);
            let mut last = f64::from(c.pulse().quarter_us()) / 4.0;
            for a in angles {
                let p = c.step(Some(&bone([a, 0.0, 0.0], UnitQuaternion::identity())), Intent::Follow, dt, 30.0);
                let now = f64::from(p.quarter_us()) / 4.0;
                prop_assert!((now - last).abs() <= per_step_us + 0.25, "{last} → {now}, at most {per_step_us}");
                last = now;
            }
        }
    }
}
