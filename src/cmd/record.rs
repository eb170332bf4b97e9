//! `rigmap record`: write down what a source sees.
//!
//! # Format
//!
//! `rigmap record --out FILE [--duration S] [--config FILE] [--source SPEC] [--speed S] [--loop]`
//!
//! Records the source the config names (`[source]`), or `--source demo|osc[:PORT]|
//! replay:FILE|kinect`, or the demo performer, into FILE in rigmap's recording format
//! ([`crate::source::recording`]): every frame and every event, for `--duration` seconds, or
//! until the source ends (a replay without loop), or until interrupted. Replay the file with
//! `--source replay:FILE`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use crate::config::{Config, Overrides, parse_source};
use crate::source::recording::Writer;
use crate::source::{self, Event, SourceError, SourceSettings};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The recording to write.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Stop after this many seconds.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// A rigmap config whose [source] to record.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// demo, osc, osc:PORT, replay:FILE or kinect (instead of the config's).
    #[arg(long, value_name = "SPEC", value_parser = parse_source)]
    pub source: Option<SourceSettings>,
    /// Replays: play at this multiple of the recorded rate; 0 as fast as possible.
    #[arg(long, value_name = "S")]
    pub speed: Option<f64>,
    /// Replays: start again at the end.
    #[arg(long = "loop")]
    pub looping: bool,
}

pub fn run(args: &Args) -> Result<()> {
    let mut settings = match (&args.source, &args.config) {
        (Some(s), _) => s.clone(),
        (None, Some(c)) => Config::load(c, &Overrides::default())?.source,
        (None, None) => SourceSettings::Demo,
    };
    if let SourceSettings::Replay(r) = &mut settings {
        if let Some(s) = args.speed {
            anyhow::ensure!(
                s.is_finite() && s >= 0.0,
                "--speed {s}: expected 0 (as fast as possible) or more"
            );
            r.speed = s;
        }
        r.looping |= args.looping;
    }
    let mut source = source::open(&settings)?;
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let mut w = Writer::new(
        std::io::BufWriter::new(file),
        source.profile(),
        &source.name(),
    )?;
    let start = Instant::now();
    let limit = args.duration.map(Duration::from_secs_f64);
    let (mut frames, mut events, mut last_t) = (0usize, 0usize, 0.0);
    loop {
        let remaining = match limit {
            Some(l) => match l.checked_sub(start.elapsed()) {
                Some(r) => r,
                None => break,
            },
            None => Duration::from_millis(200),
        };
        match source.next(remaining.min(Duration::from_millis(200))) {
            Ok(Some(e)) => {
                if let Event::Frame(f) = &e {
                    frames += 1;
                    last_t = f.time_s;
                } else {
                    events += 1;
                }
                w.write(last_t, &e).context("writing the recording")?;
                w.flush()?;
            }
            Ok(None) => {}
            Err(SourceError::Finished(_)) => break,
            Err(e) => return Err(e.into()),
        }
    }
    w.flush()?;
    eprintln!(
        "recorded {frames} frames and {events} events from {} in {:.1} s to {}",
        source.name(),
        start.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}
