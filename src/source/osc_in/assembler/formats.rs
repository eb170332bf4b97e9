//! The three wire formats the OSC source reads, each a method of the [`Assembler`] that turns
//! one message into joints and users (see the module doc of `source::osc_in` for what each sends).

use heapless::Vec as HVec;
use rosc::{OscMessage, OscType};

use super::super::{MAX_USERS, OscStats};
use super::{Assembler, Assembly, float, int};
use crate::protocol::osceleton::{self, Coordinates, sensor_to_performer};
use crate::skeleton::frame::{INFERRED, NOT_TRACKED, TRACKED};
use crate::source::Event;

impl Assembler {
    /// OSCeleton: `/joint`, `/new_user`, `/new_skel`, `/lost_user`.
    pub(super) fn osceleton(
        &mut self,
        m: &OscMessage,
        now_s: f64,
        in_bundle: bool,
        touched: &mut HVec<u32, MAX_USERS>,
        out: &mut dyn FnMut(Event),
        coordinates: Coordinates,
    ) {
        let args = &m.args;
        match m.addr.as_str() {
            "/joint" => {
                let parsed = match args.as_slice() {
                    [OscType::String(name), id, x, y, z, ..] => int(id)
                        .zip(float(x))
                        .zip(float(y))
                        .zip(float(z))
                        .map(|(((id, x), y), z)| (name, id, x, y, z)),
                    _ => None,
                };
                let Some((name, id, x, y, z)) = parsed else {
                    return OscStats::add(&self.stats.bad_arguments);
                };
                let Some(joint) = self.joint_index(name) else {
                    if !osceleton::EXTRA_JOINTS.contains(&name.as_str()) {
                        OscStats::add(&self.stats.unknown);
                    }
                    return;
                };
                let p = osceleton::to_performer(x, y, z, coordinates);
                self.joint(
                    id,
                    joint,
                    p,
                    TRACKED,
                    now_s,
                    Assembly::of(in_bundle),
                    touched,
                    out,
                );
            }
            "/new_user" | "/new_skel" => match args.first().and_then(int) {
                Some(id) => {
                    self.user(id, now_s, out);
                }
                None => OscStats::add(&self.stats.bad_arguments),
            },
            "/lost_user" => match args.first().and_then(int) {
                Some(id) => self.lose(id, out),
                None => OscStats::add(&self.stats.bad_arguments),
            },
            _ => OscStats::add(&self.stats.unknown),
        }
    }

    /// NI mate: a message per joint, `/NI_mate_sync` ending the frame (bundles or not).
    pub(super) fn nimate(
        &mut self,
        m: &OscMessage,
        now_s: f64,
        touched: &mut HVec<u32, MAX_USERS>,
        out: &mut dyn FnMut(Event),
        metres_per_unit: f64,
    ) {
        let args = &m.args;
        match m.addr.as_str() {
            "/NI_mate_sync" => self.finish(1, now_s, out),
            addr => {
                let Some(joint) = self.joint_index(addr.trim_start_matches('/')) else {
                    return OscStats::add(&self.stats.unknown);
                };
                let xyz = match args.as_slice() {
                    [x, y, z, ..] => float(x).zip(float(y)).zip(float(z)),
                    _ => None,
                };
                let Some(((x, y), z)) = xyz else {
                    return OscStats::add(&self.stats.bad_arguments);
                };
                let p = sensor_to_performer(
                    x * metres_per_unit,
                    y * metres_per_unit,
                    z * metres_per_unit,
                );
                // NI mate's sync message ends its frames; until then joints accumulate.
                self.joint(
                    1,
                    joint,
                    p,
                    TRACKED,
                    now_s,
                    Assembly::UntilSync,
                    touched,
                    out,
                );
            }
        }
    }

    /// The Kinect v2's OSC senders: `/bodies/ID/joints/NAME x y z [state]`.
    pub(super) fn kinect_v2(
        &mut self,
        m: &OscMessage,
        now_s: f64,
        in_bundle: bool,
        touched: &mut HVec<u32, MAX_USERS>,
        out: &mut dyn FnMut(Event),
    ) {
        let args = &m.args;
        match m.addr.as_str() {
            addr if addr.starts_with("/bodies/") => {
                let mut parts = addr.split('/').skip(2);
                let (Some(id), Some("joints"), Some(name), None) =
                    (parts.next(), parts.next(), parts.next(), parts.next())
                else {
                    return OscStats::add(&self.stats.unknown);
                };
                // Body ids are 64-bit tracking ids; keep them as given, folded into u32.
                let Ok(id) = id.parse::<u64>() else {
                    return OscStats::add(&self.stats.bad_arguments);
                };
                let Some(joint) = self
                    .profile
                    .skeleton()
                    .joints
                    .iter()
                    .position(|j| j.name == name)
                else {
                    return OscStats::add(&self.stats.unknown);
                };
                let parsed = match args.as_slice() {
                    [x, y, z, rest @ ..] => float(x)
                        .zip(float(y))
                        .zip(float(z))
                        .map(|((x, y), z)| (x, y, z, rest.first())),
                    _ => None,
                };
                let Some((x, y, z, state)) = parsed else {
                    return OscStats::add(&self.stats.bad_arguments);
                };
                let confidence = match state {
                    Some(OscType::String(s)) if s == "Inferred" => INFERRED,
                    Some(OscType::String(s)) if s == "NotTracked" => NOT_TRACKED,
                    _ => TRACKED,
                };
                let id = (id ^ (id >> 32)) as u32;
                self.joint(
                    id as i64,
                    joint,
                    sensor_to_performer(x, y, z),
                    confidence,
                    now_s,
                    Assembly::of(in_bundle),
                    touched,
                    out,
                );
            }
            _ => OscStats::add(&self.stats.unknown),
        }
    }
}
