//! Wire formats rigmap both reads and writes, kept apart from sockets and threads so that the
//! OSC source and the OSC output speak them the same way: OSC datagrams decoded within bounds
//! ([`osc`]), and OSCeleton's joints and coordinates ([`osceleton`]).

pub mod dmx;
pub mod osc;
pub mod osceleton;
pub mod vmc;
