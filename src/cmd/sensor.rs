//! `rigmap sensor`: is the depth sensor there, and does it deliver?
//!
//! `rigmap sensor [--driver openni2|freenect] [--device DEV] [--replay FILE] [--frames N]
//! [--timeout-ms MS] [--snapshot FILE.png] [--nite PATH] [--tilt DEG] [--led COLOUR]`
//!
//! Says which Kinect v1 parts are on USB (from sysfs, in every build), then reads `--frames`
//! depth frames and reports them (size, rate, share of valid pixels, median depth):
//! - `--driver openni2` (the default; a build with the `kinect` feature): whether NiTE2 loads
//!   from `--nite` and finds its data folder, which devices OpenNI2 lists, then depth from the
//!   device (`--device URI`, or the first; an `.oni` path plays the recording);
//! - `--driver freenect`: depth from a Kinect v1 through libfreenect (`--device N`, 0 for the
//!   first); under Debian's `fakenect DUMP rigmap sensor --driver freenect`, from a dump;
//! - `--replay FILE`: depth from a file (a `.rdepth`, a fakenect folder, an `.oni`, a `.pcd`,
//!   PNG images), read as fast as it can be.
//!
//! `--snapshot` writes the last frame as a picture (near warm, far cool, no depth black), with
//! the people rigmap's tracker finds there, having followed every frame read (what it learns
//! over frames, the room behind the people and who is who, is in the picture).
//! `--tilt` and `--led` drive a model-1414 Kinect's motor. Exits non-zero when no depth frames
//! came.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use crate::depth::{self, DepthFrame, DepthSource, Driver, Playback, Read};
use crate::devices;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DriverArg {
    Openni2,
    Freenect,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The library that reads the sensor.
    #[arg(long, value_enum, default_value = "openni2")]
    pub driver: DriverArg,
    /// OpenNI2: the device URI (the first device by default; `Dummy` opens the Dummy driver's
    /// test device; an `.oni` path plays a recording). libfreenect: the Kinect's number.
    #[arg(long, value_name = "DEV")]
    pub device: Option<String>,
    /// Read a depth file instead of a sensor.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["device", "tilt", "led"])]
    pub replay: Option<PathBuf>,
    /// How many depth frames to read.
    #[arg(long, default_value_t = 30, value_name = "N")]
    pub frames: usize,
    /// How long to wait for each frame.
    #[arg(long, default_value_t = 2000, value_name = "MS")]
    pub timeout_ms: u64,
    /// Write the last depth frame as a picture.
    #[arg(long, value_name = "FILE.png")]
    pub snapshot: Option<PathBuf>,
    /// Where libNiTE2.so is, to check it loads.
    #[arg(long, default_value = "libNiTE2.so", value_name = "PATH")]
    pub nite: PathBuf,
    /// Tilt the Kinect v1 (model 1414) to this angle, −31..31 degrees.
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub tilt: Option<f64>,
    /// Set the Kinect v1's LED: off, green, red, yellow, blink-green, blink-red-yellow.
    #[arg(long, value_name = "COLOUR")]
    pub led: Option<String>,
}

/// What a depth source delivered.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthReport {
    pub frames: usize,
    pub width: u16,
    pub height: u16,
    /// Frames per second over the frames read.
    pub fps: f64,
    /// The share of pixels with a depth, over all frames.
    pub valid: f64,
    /// The median depth of the last frame's valid pixels, millimetres.
    pub median_mm: u16,
}

/// Reads up to `frames` frames (fewer when a file ends), waiting at most `timeout` for each.
pub fn measure(
    source: &mut dyn DepthSource,
    frames: usize,
    timeout: Duration,
    snapshot: Option<&Path>,
) -> Result<DepthReport> {
    let info = source.info().clone();
    let mut frame = DepthFrame::new(info.width, info.height);
    let mut report = DepthReport {
        frames: 0,
        width: info.width,
        height: info.height,
        fps: 0.0,
        valid: 0.0,
        median_mm: 0,
    };
    let (mut valid, mut total) = (0usize, 0usize);
    let mut first: Option<Instant> = None;
    let mut waited = Instant::now();
    let mut follow = snapshot.map(|_| Following::default());
    while report.frames < frames {
        match source.read(&mut frame, timeout.min(Duration::from_millis(200)))? {
            Read::Frame => {}
            Read::Waiting if waited.elapsed() < timeout => continue,
            Read::Waiting => anyhow::bail!(
                "{}: no depth frame within {} ms (after {} frames)",
                info.sensor,
                timeout.as_millis(),
                report.frames
            ),
            Read::Ended => break,
        }
        waited = Instant::now();
        first.get_or_insert_with(Instant::now);
        report.frames += 1;
        if let Some(f) = follow.as_mut() {
            f.track(&info, &frame);
        }
        (report.width, report.height) = (frame.width, frame.height);
        total += frame.depth_mm.len();
        valid += frame.depth_mm.iter().filter(|&&d| d > 0).count();
    }
    anyhow::ensure!(report.frames > 0, "{}: no depth frames", info.sensor);
    if let Some(t) = first
        && report.frames > 1
    {
        report.fps = (report.frames - 1) as f64 / t.elapsed().as_secs_f64().max(1e-9);
    }
    report.valid = valid as f64 / total.max(1) as f64;
    let mut depths: Vec<u16> = frame.depth_mm.iter().copied().filter(|&d| d > 0).collect();
    if !depths.is_empty() {
        let mid = depths.len() / 2;
        report.median_mm = *depths.select_nth_unstable(mid).1;
    }
    if let (Some(p), Some(f)) = (snapshot, follow.as_ref()) {
        write_snapshot(p, &info, &frame, f, None)?;
    }
    Ok(report)
}

/// rigmap's tracker following the frames read, for a snapshot.
#[derive(Default)]
struct Following {
    tracker: crate::track::learned::Learned,
    users: Vec<crate::track::TrackedUser>,
}

impl Following {
    fn track(&mut self, info: &depth::DepthInfo, frame: &DepthFrame) {
        use crate::track::Tracker;
        self.tracker.track(info, frame, &mut self.users);
    }
}

/// The frame as a picture with the people rigmap's tracker (`follow`, which has tracked it)
/// finds in it: each one's pixels tinted, their skeleton in red, and `truth` (a synthetic
/// take's true skeletons) in white.
fn write_snapshot(
    png: &Path,
    info: &depth::DepthInfo,
    frame: &DepthFrame,
    follow: &Following,
    truth: Option<&depth::rdepth::Truth>,
) -> Result<()> {
    use crate::skeleton::Profile;
    let users = &follow.users;
    let (people, labels) = follow.tracker.people();
    // One tint per person, in the order found.
    let tints: Vec<u8> = labels
        .iter()
        .map(|&l| {
            people
                .iter()
                .position(|p| p.label == l && l != 0)
                .map_or(0, |k| (k + 1).min(255) as u8)
        })
        .collect();
    let mut rgb = depth::picture::rgb(frame, Some(&tints));
    for user in truth.iter().flat_map(|t| &t.users) {
        if let Some(joints) = user.joints.get(Profile::Nite.name()) {
            depth::picture::skeleton(&mut rgb, info, Profile::Nite, joints, [255, 255, 255]);
        }
    }
    for u in users {
        let joints = u.sensor_joints();
        depth::picture::skeleton(&mut rgb, info, Profile::Nite, &joints, [255, 0, 0]);
    }
    depth::picture::write_rgb(png, info.width, info.height, &rgb)?;
    println!("snapshot: {} ({})", tracked(users), png.display());
    Ok(())
}

/// Who is tracked, for people: `"2 people tracked: user 1 at 1.80 m, user 2 at 2.62 m"`
/// (each user's torso's distance from the sensor).
fn tracked(users: &[crate::track::TrackedUser]) -> String {
    let mut line = match users.len() {
        1 => "1 person tracked".to_string(),
        n => format!("{n} people tracked"),
    };
    for (k, u) in users.iter().enumerate() {
        line += if k == 0 { ": " } else { ", " };
        line += &format!("user {}", u.id);
        if let Some(torso) = u.sensor_joints().get("torso") {
            line += &format!(" at {:.2} m", torso[2] / 1000.0);
        }
    }
    line
}

fn print_report(sensor: &str, r: &DepthReport) {
    println!(
        "depth: {}: {} frames {}x{} at {:.1} fps, {:.0}% valid pixels, median {} mm",
        sensor.trim(),
        r.frames,
        r.width,
        r.height,
        r.fps,
        100.0 * r.valid,
        r.median_mm
    );
}

/// A synthetic recording's snapshot: its `frames`-th frame (or its last) with the tracker's
/// people and skeletons, and the true skeletons beside them.
fn truth_snapshot(file: &Path, frames: usize, png: &Path) -> Result<()> {
    use crate::depth::paced::Frames;
    let mut r = depth::rdepth::Reader::open(file)?;
    if !r.has_truth() {
        return Ok(());
    }
    let info = r.info().clone();
    // The reader keeps the last frame it read (and its truth) when the file ends.
    let mut frame = DepthFrame::new(info.width, info.height);
    let mut follow = Following::default();
    let mut read = 0;
    while read < frames.max(1) && r.next_frame(&mut frame)? {
        follow.track(&info, &frame);
        read += 1;
    }
    if read == 0 {
        return Ok(());
    }
    write_snapshot(png, &info, &frame, &follow, r.truth())
}

/// Reads depth from `source` and reports it.
fn read_and_report(source: &mut dyn DepthSource, args: &Args) -> Result<()> {
    let sensor = source.info().sensor.clone();
    let timeout = Duration::from_millis(args.timeout_ms);
    let r =
        measure(source, args.frames, timeout, args.snapshot.as_deref()).context("reading depth")?;
    print_report(&sensor, &r);
    Ok(())
}

pub fn run(args: &Args) -> Result<()> {
    let devices = devices::list(std::path::Path::new(devices::SYSFS_USB));
    let parts = devices::kinect_parts(&devices);
    if parts.is_empty() {
        println!(
            "usb: no Kinect v1 (045e:02ae camera, 045e:02b0 motor) among {} USB devices",
            devices.len()
        );
    }
    for (d, what) in parts {
        println!("usb: {what} {} at {}", d.id(), d.path.display());
    }
    if let Some(file) = &args.replay {
        let playback = Playback {
            speed: 0.0,
            looping: false,
        };
        let mut source = depth::open_file(file, playback)?;
        read_and_report(source.as_mut(), args)?;
        if let Some(png) = &args.snapshot
            && depth::FileForm::of(file) == Some(depth::FileForm::Rdepth)
        {
            truth_snapshot(file, args.frames, png)?;
        }
        return Ok(());
    }
    match args.driver {
        DriverArg::Freenect => {
            let mut source = depth::open_sensor(
                Driver::Freenect,
                args.device.as_deref(),
                Playback::default(),
            )?;
            read_and_report(source.as_mut(), args)
        }
        DriverArg::Openni2 => sensor(args),
    }
}

#[cfg(not(feature = "kinect"))]
fn sensor(args: &Args) -> Result<()> {
    let _ = args;
    anyhow::bail!(
        "this rigmap was built without the `kinect` feature (OpenNI2): install libopenni2-dev and \
         build with `OPENNI2_REDIST=/usr/lib/$(uname -m)-linux-gnu cargo build --release --features \
         kinect`, or read a Kinect v1 through libfreenect with --driver freenect"
    )
}

#[cfg(feature = "kinect")]
fn sensor(args: &Args) -> Result<()> {
    use crate::source::kinect::{nite, probe, usb as motor};

    match nite::Nite::load(&args.nite) {
        Ok(_) if nite::data_folder_present() => println!(
            "nite: {} loads, NiTE2/ data folder present",
            args.nite.display()
        ),
        Ok(_) => println!(
            "nite: {} loads, but the NiTE2/ data folder is not in the working directory",
            args.nite.display()
        ),
        Err(e) => println!("nite: {e}"),
    }
    if args.tilt.is_some() || args.led.is_some() {
        let m = motor::Motor::open().map_err(anyhow::Error::msg)?;
        if let Some(t) = args.tilt {
            m.tilt(t).map_err(anyhow::Error::msg)?;
            println!("motor: tilted to {t}°");
        }
        if let Some(l) = &args.led {
            let led = motor::Led::parse(l).map_err(anyhow::Error::msg)?;
            m.set_led(led).map_err(anyhow::Error::msg)?;
            println!("motor: LED {l}");
        }
    }
    let listed = probe::devices().map_err(anyhow::Error::msg)?;
    if listed.is_empty() {
        println!("openni2: no devices listed");
    }
    for (uri, name, id) in &listed {
        println!("openni2: {uri} {name} ({id})");
    }
    if listed.is_empty() && args.device.is_none() {
        anyhow::bail!(
            "OpenNI2 lists no device; {}",
            crate::source::kinect::drivers_hint()
        );
    }
    let mut source =
        depth::open_sensor(Driver::OpenNi2, args.device.as_deref(), Playback::default())
            .context("reading depth")?;
    read_and_report(source.as_mut(), args)
}
