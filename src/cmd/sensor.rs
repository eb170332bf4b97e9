//! `rigmap sensor`: is the Kinect there, and does it deliver?
//!
//! `rigmap sensor [--device URI] [--frames N] [--timeout-ms MS] [--nite PATH] [--tilt DEG]
//! [--led COLOUR]`
//!
//! Says which Kinect v1 parts are on USB (from sysfs, in every build), then, in a build with
//! the `kinect` feature: whether NiTE2 loads from `--nite` and finds its data folder, which
//! devices OpenNI2 lists, and whether the device (`--device`, or the first) delivers `--frames`
//! depth frames (size, rate, share of valid pixels, median depth). `--tilt` and `--led` drive
//! a model-1414 Kinect's motor. Exits non-zero when no depth frames came.

use std::path::PathBuf;

use anyhow::Result;

use crate::devices;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The OpenNI2 device URI to open (OpenNI2's first device by default; `Dummy` opens the
    /// Dummy driver's test device).
    #[arg(long, value_name = "URI")]
    pub device: Option<String>,
    /// How many depth frames to read.
    #[arg(long, default_value_t = 30, value_name = "N")]
    pub frames: usize,
    /// How long to wait for each frame.
    #[arg(long, default_value_t = 2000, value_name = "MS")]
    pub timeout_ms: u64,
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
    sensor(args)
}

#[cfg(not(feature = "kinect"))]
fn sensor(args: &Args) -> Result<()> {
    let _ = args;
    anyhow::bail!(
        "this rigmap was built without the `kinect` feature: install libopenni2-dev and build with \
         `OPENNI2_REDIST=/usr/lib/$(uname -m)-linux-gnu cargo build --release --features kinect`"
    )
}

#[cfg(feature = "kinect")]
fn sensor(args: &Args) -> Result<()> {
    use crate::source::kinect::{nite, probe, usb as motor};
    use anyhow::Context;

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
    let timeout = std::time::Duration::from_millis(args.timeout_ms);
    let r = probe::read_depth(args.device.as_deref(), args.frames, timeout)
        .map_err(anyhow::Error::msg)
        .context("reading depth")?;
    println!(
        "depth: {} ({}): {} frames {}x{} at {:.1} fps, {:.0}% valid pixels, median {} mm",
        r.uri,
        r.name.trim(),
        r.frames,
        r.width,
        r.height,
        r.fps,
        100.0 * r.valid,
        r.median_mm
    );
    Ok(())
}
