//! `rigmap record`: write down what a source sees.
//!
//! # Format
//!
//! `rigmap record --out FILE [--duration S] [--config FILE] [--source SPEC] [--speed S] [--loop]
//! [--depth]`
//!
//! Records the source the config names (`[source]`), or `--source demo|osc[:PORT]|
//! replay:FILE|kinect[:freenect]`, or the demo performer, into FILE in rigmap's recording format
//! ([`crate::source::recording`]): every frame and every event, for `--duration` seconds, or
//! until the source ends (a replay without loop), or until interrupted. Replay the file with
//! `--source replay:FILE`.
//!
//! With `--depth`, records depth frames instead, into a depth recording
//! ([`crate::depth::rdepth`]): from a Kinect (`kinect` through OpenNI2, `kinect:freenect`
//! through libfreenect, the config's `[source] driver` and `device`), or from any depth file
//! rigmap reads (`replay:FILE`: a fakenect dump, an `.oni`, a PCD cloud, PNG images, another
//! `.rdepth`). Every frame is flushed as it is written, so an interrupted recording keeps
//! every frame but the one being written.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use crate::config::{Config, Overrides, parse_source};
use crate::depth::{self, DepthFrame, DepthSource, Playback, Read, rdepth};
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
    /// demo, osc[:FORMAT][:[HOST:]PORT], vmc[:[HOST:]PORT], replay:FILE, kinect or kinect:freenect (instead of the config's).
    #[arg(long, value_name = "SPEC", value_parser = parse_source)]
    pub source: Option<SourceSettings>,
    /// Replays: play at this multiple of the recorded rate; 0 as fast as possible.
    #[arg(long, value_name = "S")]
    pub speed: Option<f64>,
    /// Replays: start again at the end.
    #[arg(long = "loop")]
    pub looping: bool,
    /// Record depth frames (a .rdepth depth recording) rather than skeletons.
    #[arg(long)]
    pub depth: bool,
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
    if args.depth {
        return record_depth(args, &settings);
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

fn record_depth(args: &Args, settings: &SourceSettings) -> Result<()> {
    let playback = |speed: f64, looping: bool| Playback { speed, looping };
    let mut source: Box<dyn DepthSource> = match settings {
        SourceSettings::Kinect(k) => {
            depth::open_sensor(k.driver, k.device.as_deref(), playback(1.0, false))?
        }
        SourceSettings::Replay(r) => depth::open_file(&r.file, playback(r.speed, r.looping))?,
        other => anyhow::bail!(
            "--depth records a depth source (kinect, kinect:freenect, or replay:FILE of a depth \
             file), not {}",
            other.describe()
        ),
    };
    let info = source.info().clone();
    let mut w = rdepth::Writer::create(&args.out, &info, false)?;
    let mut frame = DepthFrame::new(info.width, info.height);
    let start = Instant::now();
    let limit = args.duration.map(Duration::from_secs_f64);
    let mut first_s = None;
    let mut last_s = 0.0;
    loop {
        if limit.is_some_and(|l| start.elapsed() >= l) {
            break;
        }
        match source.read(&mut frame, Duration::from_millis(200))? {
            Read::Frame => {
                let t0 = *first_s.get_or_insert(frame.time_s);
                last_s = frame.time_s - t0;
                frame.time_s = last_s;
                w.write(&frame, None, None)?;
            }
            Read::Waiting => {}
            Read::Ended => break,
        }
    }
    let frames = w.frames();
    let bytes = w.finish()?;
    let per_minute = if frames > 1 && last_s > 0.0 {
        format!(", {:.0} MB per minute", bytes as f64 / 1e6 * 60.0 / last_s)
    } else {
        String::new()
    };
    eprintln!(
        "recorded {frames} depth frames {}x{} from {} in {:.1} s to {} ({:.1} MB{per_minute})",
        info.width,
        info.height,
        info.sensor,
        start.elapsed().as_secs_f64(),
        args.out.display(),
        bytes as f64 / 1e6
    );
    Ok(())
}
