//! The `rigmap` subcommands, one module each. `main.rs` parses the command line into these
//! argument structs and calls `run`; everything else happens here and below.

pub mod calibrate;
pub mod check;
pub mod doctor;
pub mod map;
pub mod ports;
pub mod range;
pub mod record;
pub mod retarget;
pub mod run;
pub mod sensor;
pub mod servo;
pub mod synth;
pub mod track_eval;
pub mod track_train;
