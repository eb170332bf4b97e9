//! `rigmap run`: the service (see [`crate::service`]). Also what `rigmap` does with no
//! subcommand.
//!
//! # Format
//!
//! `rigmap run [--config FILE] [--source SPEC] [--armature FILE] [--skeleton PROFILE]
//! [--osc-out HOST:PORT]... [--set KEY=VALUE]...`
//!
//! Without `--config`: `$RIGMAP_CONFIG`, else `/etc/rigmap/rigmap.toml`, else the built-in
//! default. `--set` takes any dotted key of the config (`--set output.servo.0.port=/dev/ttyACM1`,
//! `--set safety.hold_ms=500`); `--osc-out` adds an OSC output with the default settings.

use std::path::PathBuf;

use anyhow::{Result, anyhow};

use crate::config::ConfigFrom;
use crate::config::{Overrides, parse_source};
use crate::service::{self, Signals};
use crate::skeleton::Profile;
use crate::source::SourceSettings;

#[derive(Debug, Default, clap::Args)]
pub struct Args {
    /// The config file (default: $RIGMAP_CONFIG, /etc/rigmap/rigmap.toml, the built-in one).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// demo, osc[:FORMAT][:[HOST:]PORT], vmc[:[HOST:]PORT], replay:FILE or kinect[:freenect] (instead of the config's [source]).
    #[arg(long, value_name = "SPEC", value_parser = parse_source)]
    pub source: Option<SourceSettings>,
    /// An armature file instead of the config's [armature].
    #[arg(long, value_name = "FILE")]
    pub armature: Option<PathBuf>,
    /// The skeleton profile: kinect-v1, nite or kinect-v2.
    #[arg(long, value_name = "PROFILE", value_parser = super::map::parse_profile)]
    pub skeleton: Option<Profile>,
    /// Send OSC (the default bone rotations) here too; repeatable.
    #[arg(long = "osc-out", value_name = "HOST:PORT")]
    pub osc_out: Vec<String>,
    /// Send VMC (the performer on rigmap's humanoid) here too, as for a VMC receiver such as
    /// VSeeFace; repeatable.
    #[arg(long = "vmc-out", value_name = "HOST:PORT")]
    pub vmc_out: Vec<String>,
    /// Set any config key, e.g. output.servo.0.port=/dev/ttyACM1; repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_set)]
    pub sets: Vec<(String, String)>,
}

pub fn parse_set(s: &str) -> Result<(String, String), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("{s:?}: expected KEY=VALUE"))?;
    if k.trim().is_empty() {
        return Err(format!("{s:?}: the key is empty"));
    }
    Ok((k.trim().to_string(), v.to_string()))
}

impl Args {
    pub fn overrides(&self) -> Overrides {
        Overrides {
            profile: self.skeleton,
            armature: self.armature.clone(),
            source: self.source.clone(),
            sets: self.sets.clone(),
            osc_out: self.osc_out.clone(),
            vmc_out: self.vmc_out.clone(),
        }
    }
}

pub fn run(args: &Args) -> Result<()> {
    let signals = Signals::register().map_err(|e| anyhow!("cannot handle signals: {e}"))?;
    let from = ConfigFrom::find(args.config.clone());
    service::run(&from, &args.overrides(), &signals).map_err(anyhow::Error::from)
}
