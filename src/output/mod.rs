//! Everything that leaves the box: OSC ([`osc`]), serial servo controllers ([`servo`]), VMC
//! for avatars ([`vmc`]) and DMX over Art-Net and sACN for the stage ([`dmx`]), behind one
//! interface.
//!
//! Outputs are independent: each counts and reports its own failures and never stops the
//! others, so a dead serial port does not stop OSC and an unreachable OSC host does not stop
//! the servos. [`Output::send`] is called from the frame loop once per pose and must not block
//! or allocate; anything slow (a serial port) happens on the output's own thread.

pub mod dmx;
pub mod osc;
pub mod servo;
pub mod vmc;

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

/// One channel of a servo or DMX output as it stands, for the live view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelState<'a> {
    /// The controller's channel (DMX: the first slot, from 1).
    pub number: u16,
    pub bone: &'a str,
    pub axis: &'static str,
    /// The angle followed last, degrees (`None` when not following).
    pub angle_deg: Option<f64>,
    /// The value commanded, in `unit`, and the hard limits.
    pub value: f64,
    pub min: f64,
    pub max: f64,
    pub unit: &'static str,
    /// Held at a hard limit, or moving toward a target it has not reached (slew-limited).
    pub at_limit: bool,
    pub slewing: bool,
}

/// What every output does. What only one kind does (OSC's user events and status messages, a
/// servo output's easing to a stop and its hand-over on a reload) is [`AnyOutput`]'s.
pub trait Output: Send {
    fn name(&self) -> &str;
    /// One frame. Never blocks, never allocates in steady state.
    fn send(&mut self, frame: &OutputFrame<'_>);
    /// Its state and counters, for the status line, appended to `out` (which, reused, spares
    /// an allocation).
    fn status(&self, out: &mut String);
    /// Its channels, for the live view (outputs without channels have none).
    fn channels(&self, _each: &mut dyn FnMut(&ChannelState<'_>)) {}
}

/// One of the outputs a config opens.
pub enum AnyOutput {
    Osc(Box<osc::OscOutput>),
    Servo(servo::ServoOutput),
    Vmc(Box<vmc::VmcOutput>),
    Dmx(Box<dmx::DmxOutput>),
}

impl AnyOutput {
    fn output(&self) -> &dyn Output {
        match self {
            AnyOutput::Osc(o) => o.as_ref(),
            AnyOutput::Servo(s) => s,
            AnyOutput::Vmc(v) => v.as_ref(),
            AnyOutput::Dmx(d) => d.as_ref(),
        }
    }

    /// A source event (user found or lost): OSC sends `/new_user` and `/lost_user`.
    pub fn event(&mut self, event: &Event) {
        if let AnyOutput::Osc(o) = self {
            o.event(event);
        }
    }

    /// The service's state, once a second (OSC: `/rigmap/status` where asked for).
    pub fn service_status(&mut self, phase: &str, user: Option<u32>, fps: f64) {
        if let AnyOutput::Osc(o) = self {
            o.service_status(phase, user, fps);
        }
    }

    /// At neutral, for a stop that eases there first (OSC always is).
    pub fn settled(&self) -> bool {
        match self {
            AnyOutput::Osc(_) | AnyOutput::Vmc(_) => true,
            AnyOutput::Servo(s) => s.settled(),
            AnyOutput::Dmx(d) => d.settled(),
        }
    }

    /// Servo and DMX outputs: each channel's number (a DMX channel's key, its first slot and
    /// resolution: `DmxChannel::key`) and the pulse last commanded, for a reload to start from.
    pub fn channel_pulses(&self) -> Vec<(u16, servo::channel::Pulse)> {
        match self {
            AnyOutput::Servo(s) => s
                .channel_pulses()
                .into_iter()
                .map(|(c, p)| (u16::from(c), p))
                .collect(),
            AnyOutput::Dmx(d) => d.channel_values(),
            _ => Vec::new(),
        }
    }

    /// Let go for a reload: stop without the at-exit action (servos keep their pulses).
    pub fn close(&mut self) {
        match self {
            AnyOutput::Servo(s) => s.close(),
            AnyOutput::Dmx(d) => d.close(),
            _ => {}
        }
    }

    /// Leave things as configured for exit (servos: pulses off, home or hold) and stop.
    pub fn finish(&mut self) {
        match self {
            AnyOutput::Servo(s) => s.finish(),
            AnyOutput::Dmx(d) => d.finish(),
            _ => {}
        }
    }
}

impl Output for AnyOutput {
    fn name(&self) -> &str {
        self.output().name()
    }

    fn send(&mut self, frame: &OutputFrame<'_>) {
        match self {
            AnyOutput::Osc(o) => o.send(frame),
            AnyOutput::Servo(s) => s.send(frame),
            AnyOutput::Vmc(v) => v.send(frame),
            AnyOutput::Dmx(d) => d.send(frame),
        }
    }

    fn status(&self, out: &mut String) {
        self.output().status(out)
    }

    fn channels(&self, each: &mut dyn FnMut(&ChannelState<'_>)) {
        self.output().channels(each)
    }
}

/// Why an output could not open.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// No UDP socket for an OSC destination.
    #[error("{addr}: cannot open a UDP socket: {source}")]
    Bind {
        addr: std::net::SocketAddr,
        source: std::io::Error,
    },
    /// The socket would not take its destination or its non-blocking mode.
    #[error("{addr}: {source}")]
    Socket {
        addr: std::net::SocketAddr,
        source: std::io::Error,
    },
    /// A servo output's writer thread would not start.
    #[error("servo {name}: cannot start its writer: {source}")]
    Writer {
        name: String,
        source: std::io::Error,
    },
}

/// A UDP socket connected to `addr` (from any local port of its address family), allowed to
/// send to a broadcast address when `broadcast` (the caller's loader decides when that is
/// meant).
fn udp_to(addr: std::net::SocketAddr, broadcast: bool) -> Result<std::net::UdpSocket, OutputError> {
    let local: std::net::SocketAddr = if addr.is_ipv4() {
        "0.0.0.0:0"
    } else {
        "[::]:0"
    }
    .parse()
    .expect("address");
    let socket =
        std::net::UdpSocket::bind(local).map_err(|source| OutputError::Bind { addr, source })?;
    if broadcast && addr.is_ipv4() {
        let _ = socket.set_broadcast(true);
    }
    socket
        .connect(addr)
        .map_err(|source| OutputError::Socket { addr, source })?;
    Ok(socket)
}

/// An output as configured.
#[derive(Debug, Clone, PartialEq)]
pub enum OutputSettings {
    Osc(osc::OscOutputSettings),
    Servo(servo::ServoSettings),
    Vmc(vmc::VmcOutputSettings),
    Dmx(dmx::DmxSettings),
}

/// Opens every output. One that cannot open is an error naming it; `driven[i]` says whether
/// armature bone `i` has a human bone.
pub fn open(
    settings: &[OutputSettings],
    armature: &Armature,
    driven: &[bool],
) -> Result<Vec<AnyOutput>, OutputError> {
    let mut outputs = Vec::new();
    for s in settings {
        outputs.push(match s {
            OutputSettings::Osc(o) => {
                AnyOutput::Osc(Box::new(osc::OscOutput::open(o, armature, driven)?))
            }
            OutputSettings::Servo(s) => AnyOutput::Servo(servo::ServoOutput::open(s)?),
            OutputSettings::Vmc(v) => AnyOutput::Vmc(Box::new(vmc::VmcOutput::open(v, armature)?)),
            OutputSettings::Dmx(d) => AnyOutput::Dmx(Box::new(dmx::DmxOutput::open(d)?)),
        });
    }
    Ok(outputs)
}
