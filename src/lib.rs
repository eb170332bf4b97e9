//! rigmap: a headless motion-retargeting appliance.
//!
//! A small Linux box reads one TOML file, loads a character armature, computes which bone of
//! the tracked human skeleton drives which bone of the armature (the graph-similarity scorer of
//! Sanna et al., INTETAIN 2013), and then drives the character from a performer. This library
//! holds everything; the `rigmap` binary only parses arguments and calls into it.
//!
//! - [`skeleton`]: human skeleton profiles (kinect-v1, nite, kinect-v2).
//! - [`armature`]: the character armature and its loaders (TOML, glTF).
//! - [`mapping`]: the scorer, step by step, and the assignment.
//! - [`config`]: the TOML schema, in two stages (as written, then validated).
//! - [`cmd`]: the subcommands.

pub mod allow;
pub mod armature;
pub mod auth;
pub mod backoff;
pub mod cmd;
pub mod config;
pub mod devices;
pub mod guard;
pub mod mapping;
pub mod output;
pub mod pipeline;
pub mod protocol;
pub mod report;
pub mod retarget;
pub mod rotation;
pub mod safety;
pub mod service;
pub mod side;
pub mod skeleton;
pub mod source;
pub mod tree;
