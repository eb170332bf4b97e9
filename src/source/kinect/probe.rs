//! `rigmap sensor`: what OpenNI2 sees, and whether a device delivers depth frames.
//!
//! Lists the devices OpenNI2 enumerates, opens one (by URI, or the first), reads depth frames
//! with a timeout, and shuts down in the order OpenNI2's drivers need: stop the stream, give the
//! driver's thread time to end (Debian's Dummy driver does not join it), destroy the stream,
//! close the device, shut OpenNI2 down.

use std::time::{Duration, Instant};

use openni2::{Device, OniDepthPixel, SensorType};
use openni2_sys::{ONI_STATUS_OK, OniStreamHandle, oniWaitForAnyStream};

/// What a depth stream delivered.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthReport {
    pub uri: String,
    pub name: String,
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

fn status(what: &str, s: openni2::Status) -> String {
    match s {
        openni2::Status::Error(e) => format!("{what}: {}", e.trim()),
        other => format!("{what}: {other:?} {}", super::device::last_error())
            .trim_end()
            .to_string(),
    }
}

fn start() -> Result<(), String> {
    openni2::init().map_err(|e| {
        format!(
            "{}; {}",
            status("OpenNI2 could not start", e),
            super::drivers_hint()
        )
    })
}

/// The devices OpenNI2 lists: (URI, vendor and name, USB vendor:product).
pub fn devices() -> Result<Vec<(String, String, String)>, String> {
    start()?;
    let list = openni2::get_device_list()
        .into_iter()
        .map(|d| {
            (
                d.uri,
                format!("{} {}", d.vendor, d.name),
                format!("{:04x}:{:04x}", d.usb_vendor_id, d.usb_product_id),
            )
        })
        .collect();
    openni2::shutdown();
    Ok(list)
}

/// Opens `uri` (or the first device), reads `frames` depth frames, waiting at most `timeout`
/// for each, and shuts down cleanly.
pub fn read_depth(
    uri: Option<&str>,
    frames: usize,
    timeout: Duration,
) -> Result<DepthReport, String> {
    start()?;
    let report = read_depth_initialised(uri, frames, timeout);
    openni2::shutdown();
    report
}

fn read_depth_initialised(
    uri: Option<&str>,
    frames: usize,
    timeout: Duration,
) -> Result<DepthReport, String> {
    let device = match uri {
        Some(u) => {
            Device::open_uri(u).map_err(|e| status(&format!("OpenNI2 could not open {u:?}"), e))?
        }
        None => Device::open_default().map_err(|e| status("OpenNI2 found no device", e))?,
    };
    let info = device.info().map_err(|e| status("device info", e))?;
    let stream = device
        .create_stream(SensorType::DEPTH)
        .map_err(|e| status(&format!("{}: no depth stream", info.uri), e))?;
    stream
        .start()
        .map_err(|e| status(&format!("{}: depth stream did not start", info.uri), e))?;
    let mut report = DepthReport {
        uri: info.uri.clone(),
        name: format!("{} {}", info.vendor, info.name),
        frames: 0,
        width: 0,
        height: 0,
        fps: 0.0,
        valid: 0.0,
        median_mm: 0,
    };
    let (mut valid, mut total) = (0usize, 0usize);
    let mut first: Option<Instant> = None;
    let mut last_depths: Vec<u16> = Vec::new();
    let mut failure = None;
    while report.frames < frames {
        let mut handle: OniStreamHandle = stream.handle();
        let mut ready = 0;
        let wait_ms = timeout.as_millis().min(i32::MAX as u128) as i32;
        // SAFETY: one live stream handle; OpenNI2 writes the ready index.
        let s = unsafe { oniWaitForAnyStream(&mut handle, 1, &mut ready, wait_ms) };
        if s != ONI_STATUS_OK {
            failure = Some(format!(
                "{}: no depth frame within {} ms (after {} frames)",
                info.uri, wait_ms, report.frames
            ));
            break;
        }
        let frame = match stream.read_frame::<OniDepthPixel>() {
            Ok(f) => f,
            Err(e) => {
                failure = Some(status(&format!("{}: reading a depth frame", info.uri), e));
                break;
            }
        };
        first.get_or_insert_with(Instant::now);
        report.frames += 1;
        (report.width, report.height) = frame.dimensions();
        let pixels = frame.pixels();
        total += pixels.len();
        valid += pixels.iter().filter(|&&d| d > 0).count();
        last_depths.clear();
        last_depths.extend(pixels.iter().copied().filter(|&d| d > 0));
    }
    if let Some(t) = first
        && report.frames > 1
    {
        report.fps = (report.frames - 1) as f64 / t.elapsed().as_secs_f64().max(1e-9);
    }
    report.valid = if total == 0 {
        0.0
    } else {
        valid as f64 / total as f64
    };
    if !last_depths.is_empty() {
        let mid = last_depths.len() / 2;
        report.median_mm = *last_depths.select_nth_unstable(mid).1;
    }
    stream.stop();
    // The driver's frame thread may still be running after stop().
    std::thread::sleep(Duration::from_millis(100));
    drop(stream);
    drop(device);
    match failure {
        Some(f) => Err(f),
        None => Ok(report),
    }
}
