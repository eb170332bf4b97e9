//! rigmap: a headless motion-retargeting appliance.
//!
//! A small Linux box reads one TOML file, loads a character armature, computes which bone of
//! the tracked human skeleton drives which bone of the armature (the graph-similarity scorer of
//! Sanna et al., INTETAIN 2013), and then drives the character from a performer. This library
//! holds everything; the `rigmap` binary only parses arguments and calls into it.
//!
//! `docs/ARCHITECTURE.md` maps the crate: the data path from source to output in module names,
//! what each module owns, and the layers its dependencies keep to, from the foundations
//! ([`side`], [`tree`], [`rotation`], [`protocol`], [`safety`], ...) through the models
//! ([`skeleton`], [`armature`]), the scorer ([`mapping`]), the motion ([`retarget`]), input and
//! output ([`source`], [`output`]), the configuration ([`config`]) and its assembly
//! ([`pipeline`]), to the service ([`service`]) and the subcommands ([`cmd`]).

pub mod allow;
pub mod armature;
pub mod auth;
pub mod backoff;
pub mod cmd;
pub mod config;
pub mod depth;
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
pub mod synth;
pub mod track;
pub mod tree;
pub mod worker;
