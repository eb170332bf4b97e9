//! The `rigmap` command line: parses arguments and calls into the library.

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "rigmap",
    version,
    about = "Maps a tracked human skeleton onto any character armature and drives it"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Compute which human bone drives which armature bone, and show why.
    Map(rigmap::cmd::map::Args),
    /// Drive an armature with a motion file (BVH, Kinect v2 CSV) and print the poses.
    Retarget(rigmap::cmd::retarget::Args),
    /// Record what a source sees, for replay.
    Record(rigmap::cmd::record::Args),
    /// Check the Kinect: USB, NiTE2, OpenNI2's devices, depth frames; tilt it, set its LED.
    Sensor(rigmap::cmd::sensor::Args),
    /// Move one servo channel slowly, inside its limits, to calibrate a puppet.
    Servo(rigmap::cmd::servo::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Map(args) => rigmap::cmd::map::run(args),
        Command::Retarget(args) => rigmap::cmd::retarget::run(args),
        Command::Record(args) => rigmap::cmd::record::run(args),
        Command::Sensor(args) => rigmap::cmd::sensor::run(args),
        Command::Servo(args) => rigmap::cmd::servo::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rigmap: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
