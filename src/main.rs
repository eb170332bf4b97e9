//! The `rigmap` command line: parses arguments and calls into the library.

use clap::{CommandFactory, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "rigmap",
    version,
    about = "Maps a tracked human skeleton onto any character armature and drives it"
)]
struct Cli {
    /// Without a subcommand: `run`.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run the service: source → mapping → outputs, until stopped (the default).
    Run(rigmap::cmd::run::Args),
    /// Load the config as `run` would, and show what it makes.
    Check(rigmap::cmd::run::Args),
    /// Check what the box needs (libraries, devices, permissions, ports), with fixes.
    Doctor(rigmap::cmd::run::Args),
    /// Compute which human bone drives which armature bone, and show why.
    Map(rigmap::cmd::map::Args),
    /// Drive an armature with a motion file (BVH, Kinect v2 CSV) and print the poses.
    Retarget(rigmap::cmd::retarget::Args),
    /// Record what a source sees, for replay.
    Record(rigmap::cmd::record::Args),
    /// Check the depth sensor (OpenNI2 or libfreenect) or a depth file: frames, rate, a snapshot.
    Sensor(rigmap::cmd::sensor::Args),
    /// Render a synthetic Kinect v1 recording of a body posed by a clip, with ground truth.
    Synth(rigmap::cmd::synth::Args),
    /// Score a tracker on a synthetic take: joints within 10 cm, errors, users found, id swaps.
    TrackEval(rigmap::cmd::track_eval::Args),
    /// Grow the tracker's body-part forest from synthetic takes.
    TrackTrain(rigmap::cmd::track_train::Args),
    /// Move one servo channel slowly, inside its limits, to calibrate a puppet.
    Servo(rigmap::cmd::servo::Args),
    /// Learn the performer's range of motion per servo channel from a recording (range = "kinetic").
    Range(rigmap::cmd::range::Args),
    /// List the serial ports, their USB ids and by-id names, and what controller they look like.
    Ports(rigmap::cmd::ports::Args),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    Completions {
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff), generated from these definitions.
    Manpage,
}

fn broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    // A command's output piped into `head` and cut short ends it quietly, as it does any Unix
    // tool. The service keeps SIGPIPE ignored: a reader of its output going away must not stop
    // a show.
    if !matches!(cli.command, None | Some(Command::Run(_))) {
        // SAFETY: restores the default disposition of one signal before any thread starts.
        unsafe {
            libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        }
    }
    let result = match &cli.command {
        None => rigmap::cmd::run::run(&rigmap::cmd::run::Args::default()),
        Some(Command::Run(args)) => rigmap::cmd::run::run(args),
        Some(Command::Check(args)) => rigmap::cmd::check::run(args),
        Some(Command::Doctor(args)) => rigmap::cmd::doctor::run(args),
        Some(Command::Map(args)) => rigmap::cmd::map::run(args),
        Some(Command::Retarget(args)) => rigmap::cmd::retarget::run(args),
        Some(Command::Record(args)) => rigmap::cmd::record::run(args),
        Some(Command::Sensor(args)) => rigmap::cmd::sensor::run(args),
        Some(Command::Servo(args)) => rigmap::cmd::servo::run(args),
        Some(Command::Synth(args)) => rigmap::cmd::synth::run(args),
        Some(Command::TrackEval(args)) => rigmap::cmd::track_eval::run(args),
        Some(Command::TrackTrain(args)) => rigmap::cmd::track_train::run(args),
        Some(Command::Range(args)) => rigmap::cmd::range::run(args),
        Some(Command::Ports(args)) => rigmap::cmd::ports::run(args),
        Some(Command::Completions { shell }) => {
            clap_complete::generate(
                *shell,
                &mut Cli::command(),
                "rigmap",
                &mut std::io::stdout(),
            );
            Ok(())
        }
        Some(Command::Manpage) => clap_mangen::Man::new(Cli::command())
            .render(&mut std::io::stdout())
            .map_err(Into::into),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // The reader went away (`rigmap retarget --jsonl | head`): stop quietly, as Unix tools
        // do.
        Err(e) if broken_pipe(&e) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rigmap: {}", rigmap::report::one_line(e.as_ref()));
            std::process::ExitCode::FAILURE
        }
    }
}
