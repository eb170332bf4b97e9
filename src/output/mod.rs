//! Everything that leaves the box: OSC ([`osc`]) and serial servo controllers ([`servo`]),
//! behind one interface.
//!
//! Outputs are independent: each counts and reports its own failures and never stops the
//! others, so a dead serial port does not stop OSC and an unreachable OSC host does not stop
//! the servos. [`Output::send`] is called from the frame loop once per pose and must not block
//! or allocate; anything slow (a serial port) happens on the output's own thread.

pub mod osc;
pub mod servo;

use crate::armature::Armature;
use crate::retarget::Pose;
use crate::safety::Intent;
use crate::skeleton::frame::SkeletonFrame;
use crate::source::Event;

/// One frame for the outputs.
#[derive(Debug, Clone, Copy)]
pub struct OutputFrame<'a> {
    pub pose: &'a Pose,
    /// The performer's frame the pose came from (for OSCeleton passthrough).
    pub human: Option<&'a SkeletonFrame>,
    /// Seconds since the previous frame.
    pub dt_s: f64,
    /// What servos should do: follow the pose, ease to neutral, or hold.
    pub intent: Intent,
    /// Servo pulses off (e-stop, shutdown).
    pub pulses_off: bool,
}

pub trait Output: Send {
    fn name(&self) -> &str;
    /// One frame. Never blocks, never allocates in steady state.
    fn send(&mut self, frame: &OutputFrame<'_>);
    /// A source event (user found or lost).
    fn event(&mut self, _event: &Event) {}
    /// Its state and counters, for the status line, appended to `out` (which, reused, spares
    /// an allocation).
    fn status(&self, out: &mut String);
    /// [`Output::status`] as a new string.
    fn status_line(&self) -> String {
        let mut s = String::new();
        self.status(&mut s);
        s
    }
    /// At neutral, for a stop that eases there first.
    fn settled(&self) -> bool {
        true
    }
    /// The service's state, once a second (OSC: `/rigmap/status` where asked for).
    fn service_status(&mut self, _phase: &str, _user: Option<u32>, _fps: f64) {}
    /// Servo outputs: each channel's number and the pulse last commanded (for a reload to
    /// start from).
    fn pulses(&self) -> Vec<(u8, servo::channel::Pulse)> {
        Vec::new()
    }
    /// Let go for a reload: stop without the at-exit action (servos keep their pulses).
    fn close(&mut self) {
        self.finish();
    }
    /// Leave things as configured for exit (servos: pulses off, home or hold) and stop.
    fn finish(&mut self) {}
}

/// An output as configured.
#[derive(Debug, Clone, PartialEq)]
pub enum OutputSettings {
    Osc(osc::OscOutputSettings),
    Servo(servo::ServoSettings),
}

/// Opens every output. One that cannot open is an error naming it; `driven[i]` says whether
/// armature bone `i` has a human bone.
pub fn open(
    settings: &[OutputSettings],
    armature: &Armature,
    driven: &[bool],
) -> Result<Vec<Box<dyn Output>>, String> {
    let mut outputs: Vec<Box<dyn Output>> = Vec::new();
    for s in settings {
        outputs.push(match s {
            OutputSettings::Osc(o) => Box::new(osc::OscOutput::open(o, armature, driven)?),
            OutputSettings::Servo(s) => Box::new(servo::ServoOutput::open(s)?),
        });
    }
    Ok(outputs)
}
