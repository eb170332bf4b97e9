//! Depth through OpenNI2, without NiTE2: a live device's depth stream, or an OpenNI2
//! recording (`.oni`) played by OpenNI2's own file driver (`libOniFile.so`, in Debian's
//! libopenni2-0) as a device, so a recorded session runs through the same library path as a
//! sensor. Also [`record_oni`], OpenNI2's own Recorder, for making such files.
//!
//! A live stream is asked for 640×480 at 30 Hz in millimetres where the device offers it,
//! else 320×240, with mirroring off (frames as the camera sees them); a recording keeps the
//! mode it was made in. Intrinsics come from the stream's fields of view.

use std::ffi::{CString, c_int, c_void};
use std::path::Path;
use std::time::Duration;

use openni2_sys::*;

use super::{DepthError, DepthFrame, DepthInfo, DepthSource, Intrinsics, Playback, Read};
use crate::source::kinect::device::{Device, last_error};

fn driver_error(why: impl Into<String>) -> DepthError {
    DepthError::Driver {
        driver: "openni2",
        why: why.into(),
    }
}

/// Starts OpenNI2 for a caller, who shuts it down again when done (OpenNI2 counts
/// initialisations). The first start in a process takes one more, never given back, so OpenNI2
/// never comes to its last shutdown: Debian's libOpenNI2 (2.2) crashes in `oniInitialize` when
/// started again after that (it checks a thread of the run before that is gone), and a
/// service reopens its source after an unplugged sensor or a reload.
pub fn init() -> Result<(), openni2::Status> {
    static KEPT: std::sync::Mutex<bool> = std::sync::Mutex::new(false);
    let mut kept = KEPT.lock().unwrap_or_else(|e| e.into_inner());
    openni2::init()?;
    if !*kept {
        openni2::init()?;
        *kept = true;
    }
    Ok(())
}

/// OpenNI2, initialised for as long as this lives (OpenNI2 counts initialisations).
struct Library;

impl Library {
    fn start() -> Result<Library, DepthError> {
        init().map_err(|e| {
            driver_error(format!(
                "OpenNI2 could not start: {}; {}",
                match e {
                    openni2::Status::Error(m) => m.trim().to_string(),
                    other => format!("{other:?} {}", last_error()).trim_end().to_string(),
                },
                crate::source::kinect::drivers_hint()
            ))
        })?;
        Ok(Library)
    }
}

impl Drop for Library {
    fn drop(&mut self) {
        openni2::shutdown();
    }
}

/// A depth stream of an open device; destroyed before the device closes.
struct Stream(OniStreamHandle);

impl Drop for Stream {
    fn drop(&mut self) {
        // SAFETY: a stream created by oniDeviceCreateStream, destroyed once.
        unsafe {
            oniStreamStop(self.0);
        }
        // Debian's Dummy driver does not join its frame thread on stop.
        std::thread::sleep(Duration::from_millis(100));
        // SAFETY: as above.
        unsafe { oniStreamDestroy(self.0) };
    }
}

fn get_property<T: Copy>(stream: OniStreamHandle, id: c_int, init: T) -> Option<T> {
    let mut value = init;
    let mut size = std::mem::size_of::<T>() as c_int;
    // SAFETY: `value` is `size` bytes, of the property's type.
    let s = unsafe {
        oniStreamGetProperty(
            stream,
            id,
            (&mut value as *mut T).cast::<c_void>(),
            &mut size,
        )
    };
    (s == ONI_STATUS_OK).then_some(value)
}

fn set_property<T: Copy>(stream: OniStreamHandle, id: c_int, value: T) -> bool {
    // SAFETY: `value` is of the property's type.
    let s = unsafe {
        oniStreamSetProperty(
            stream,
            id,
            (&value as *const T).cast::<c_void>(),
            std::mem::size_of::<T>() as c_int,
        )
    };
    s == ONI_STATUS_OK
}

/// The depth modes the stream offers.
fn modes(stream: OniStreamHandle) -> Vec<OniVideoMode> {
    // SAFETY: OpenNI2's sensor info, valid while the stream is.
    let info = unsafe { oniStreamGetSensorInfo(stream) };
    if info.is_null() {
        return Vec::new();
    }
    // SAFETY: `numSupportedVideoModes` modes at `pSupportedVideoModes`.
    unsafe {
        let n = (*info).numSupportedVideoModes.max(0) as usize;
        if (*info).pSupportedVideoModes.is_null() {
            return Vec::new();
        }
        std::slice::from_raw_parts((*info).pSupportedVideoModes, n).to_vec()
    }
}

/// Depth from an OpenNI2 device or recording.
pub struct OpenNiDepth {
    // Field order is drop order: the stream, then the device, then OpenNI2.
    stream: Stream,
    device: Device,
    _library: Library,
    info: DepthInfo,
    /// A recording's frame count (for its end), 0 for a live device.
    file_frames: u64,
    looping: bool,
    read: u64,
    first_us: Option<u64>,
}

// SAFETY: OpenNI2's handles are used from one thread at a time.
unsafe impl Send for OpenNiDepth {}

impl OpenNiDepth {
    /// Opens the device at `uri` (OpenNI2's first device when `None`).
    pub fn open(uri: Option<&str>) -> Result<OpenNiDepth, DepthError> {
        Self::open_with(uri, None)
    }

    /// Plays an OpenNI2 recording through OpenNI2's file driver.
    pub fn open_file(path: &Path, playback: Playback) -> Result<OpenNiDepth, DepthError> {
        if !path.is_file() {
            return Err(DepthError::Io {
                path: path.to_path_buf(),
                source: std::io::Error::from(std::io::ErrorKind::NotFound),
            });
        }
        let uri = path.to_string_lossy();
        Self::open_with(Some(&uri), Some(playback)).map_err(|e| match e {
            DepthError::Driver { why, .. } => DepthError::format(path, why),
            other => other,
        })
    }

    fn open_with(uri: Option<&str>, playback: Option<Playback>) -> Result<OpenNiDepth, DepthError> {
        let library = Library::start()?;
        let device = Device::open(uri).map_err(|e| {
            driver_error(match playback {
                Some(_) => format!(
                    "{e} (OpenNI2 plays .oni files through libOniFile.so in its Drivers folder)"
                ),
                None => format!("{e}; {}", crate::source::kinect::drivers_hint()),
            })
        })?;
        if let Some(p) = playback {
            // OpenNI2: 1.0 the recorded rate; -1 "manual", a frame each time one is read,
            // which is rigmap's "as fast as it can be read" (OpenNI2's own 0.0 plays faster
            // than a reader and keeps only the newest frame).
            let speed = if p.speed > 0.0 { p.speed as f32 } else { -1.0 };
            let repeat: OniBool = i32::from(p.looping);
            // SAFETY: a live device; the values are of the properties' types.
            unsafe {
                oniDeviceSetProperty(
                    device.handle(),
                    ONI_DEVICE_PROPERTY_PLAYBACK_SPEED,
                    (&speed as *const f32).cast(),
                    4,
                );
                oniDeviceSetProperty(
                    device.handle(),
                    ONI_DEVICE_PROPERTY_PLAYBACK_REPEAT_ENABLED,
                    (&repeat as *const OniBool).cast(),
                    4,
                );
            }
        }
        let mut handle: OniStreamHandle = std::ptr::null_mut();
        // SAFETY: a live device; `handle` receives the stream.
        let s = unsafe { oniDeviceCreateStream(device.handle(), ONI_SENSOR_DEPTH, &mut handle) };
        if s != ONI_STATUS_OK || handle.is_null() {
            return Err(driver_error(format!(
                "{}: no depth stream: {}",
                device.uri(),
                last_error()
            )));
        }
        let stream = Stream(handle);
        if playback.is_none() {
            let offered = modes(handle);
            let pick = |w: c_int| {
                offered.iter().copied().find(|m| {
                    m.resolutionX == w
                        && m.fps == 30
                        && (m.pixelFormat == ONI_PIXEL_FORMAT_DEPTH_1_MM
                            || m.pixelFormat == ONI_PIXEL_FORMAT_DEPTH_100_UM)
                })
            };
            if let Some(mode) = pick(640).or_else(|| pick(320)) {
                set_property(handle, ONI_STREAM_PROPERTY_VIDEO_MODE, mode);
            }
            set_property::<OniBool>(handle, ONI_STREAM_PROPERTY_MIRRORING, 0);
        }
        // SAFETY: a live stream.
        if unsafe { oniStreamStart(handle) } != ONI_STATUS_OK {
            return Err(driver_error(format!(
                "{}: the depth stream did not start: {}",
                device.uri(),
                last_error()
            )));
        }
        let mode = get_property(
            handle,
            ONI_STREAM_PROPERTY_VIDEO_MODE,
            OniVideoMode {
                pixelFormat: 0,
                resolutionX: 0,
                resolutionY: 0,
                fps: 0,
            },
        )
        .ok_or_else(|| driver_error(format!("{}: no depth video mode", device.uri())))?;
        let (w, h) = (mode.resolutionX as u16, mode.resolutionY as u16);
        let hfov = get_property(handle, ONI_STREAM_PROPERTY_HORIZONTAL_FOV, 0f32);
        let vfov = get_property(handle, ONI_STREAM_PROPERTY_VERTICAL_FOV, 0f32);
        let intrinsics = match (hfov, vfov) {
            (Some(hf), Some(vf)) if hf > 0.1 && vf > 0.1 && hf < 3.0 && vf < 3.0 => {
                Intrinsics::from_fov(w, h, f64::from(hf), f64::from(vf))
            }
            _ => Intrinsics::kinect_v1(w, h),
        };
        let mirrored = get_property::<OniBool>(handle, ONI_STREAM_PROPERTY_MIRRORING, 0)
            .is_some_and(|m| m != 0);
        let file_frames = if playback.is_some() {
            get_property::<c_int>(handle, ONI_STREAM_PROPERTY_NUMBER_OF_FRAMES, 0)
                .unwrap_or(0)
                .max(0) as u64
        } else {
            0
        };
        let info = DepthInfo {
            sensor: match playback {
                Some(_) => format!("OpenNI2 recording {}", device.uri()),
                None => format!("{} ({})", device.uri(), device.name().trim()),
            },
            width: w,
            height: h,
            intrinsics,
            mirrored,
            rate_hz: f64::from(mode.fps.max(1)),
        };
        Ok(OpenNiDepth {
            stream,
            device,
            _library: library,
            info,
            file_frames,
            looping: playback.is_some_and(|p| p.looping),
            read: 0,
            first_us: None,
        })
    }

    /// The device's URI.
    pub fn uri(&self) -> String {
        self.device.uri()
    }
}

impl DepthSource for OpenNiDepth {
    fn info(&self) -> &DepthInfo {
        &self.info
    }

    fn read(&mut self, frame: &mut DepthFrame, timeout: Duration) -> Result<Read, DepthError> {
        if self.file_frames > 0 && !self.looping && self.read >= self.file_frames {
            return Ok(Read::Ended);
        }
        let mut handle = self.stream.0;
        let mut ready: c_int = 0;
        let wait_ms = timeout.as_millis().min(i32::MAX as u128) as c_int;
        // SAFETY: one live stream handle; OpenNI2 writes the ready index.
        let s = unsafe { oniWaitForAnyStream(&mut handle, 1, &mut ready, wait_ms) };
        if s == ONI_STATUS_TIME_OUT {
            return Ok(Read::Waiting);
        }
        if s != ONI_STATUS_OK {
            return Err(DepthError::Lost {
                sensor: self.info.sensor.clone(),
                why: format!("waiting for a depth frame: {}", last_error()),
            });
        }
        let mut f: *mut OniFrame = std::ptr::null_mut();
        // SAFETY: a live, started stream; the frame is released below.
        let s = unsafe { oniStreamReadFrame(self.stream.0, &mut f) };
        if s != ONI_STATUS_OK || f.is_null() {
            return Err(DepthError::Lost {
                sensor: self.info.sensor.clone(),
                why: format!("reading a depth frame: {}", last_error()),
            });
        }
        // SAFETY: OpenNI2's frame, valid until released.
        let of = unsafe { &*f };
        let (w, h) = (of.width.max(0) as usize, of.height.max(0) as usize);
        let stride = (of.stride.max(0) as usize / 2).max(w);
        let scale_um = of.videoMode.pixelFormat == ONI_PIXEL_FORMAT_DEPTH_100_UM;
        let ok = w > 0 && h > 0 && !of.data.is_null() && of.dataSize as usize >= stride * h * 2;
        if ok {
            // SAFETY: `dataSize` bytes of 16-bit depth at `data`.
            let px = unsafe { std::slice::from_raw_parts(of.data.cast::<u16>(), stride * h) };
            frame.resize(w as u16, h as u16);
            for v in 0..h {
                let row = &px[v * stride..v * stride + w];
                let out = &mut frame.depth_mm[v * w..(v + 1) * w];
                if scale_um {
                    for (o, &d) in out.iter_mut().zip(row) {
                        *o = d / 10;
                    }
                } else {
                    out.copy_from_slice(row);
                }
            }
            let first = *self.first_us.get_or_insert(of.timestamp);
            frame.time_s = of.timestamp.saturating_sub(first) as f64 * 1e-6;
            frame.seq = self.read;
            self.read += 1;
        }
        // SAFETY: the frame read above, released once.
        unsafe { oniFrameRelease(f) };
        if !ok {
            return Err(DepthError::Lost {
                sensor: self.info.sensor.clone(),
                why: "a depth frame without its pixels".into(),
            });
        }
        Ok(Read::Frame)
    }
}

/// Records `frames` depth frames of the device at `uri` into `out` with OpenNI2's own
/// Recorder; the frames as they were read while recording.
pub fn record_oni(uri: &str, out: &Path, frames: usize) -> Result<Vec<DepthFrame>, DepthError> {
    let library = Library::start()?;
    let device = Device::open(Some(uri)).map_err(|e| driver_error(e.to_string()))?;
    let mut handle: OniStreamHandle = std::ptr::null_mut();
    // SAFETY: a live device.
    if unsafe { oniDeviceCreateStream(device.handle(), ONI_SENSOR_DEPTH, &mut handle) }
        != ONI_STATUS_OK
    {
        return Err(driver_error(format!(
            "{uri}: no depth stream: {}",
            last_error()
        )));
    }
    let stream = Stream(handle);
    let name = CString::new(out.to_string_lossy().as_bytes())
        .map_err(|_| DepthError::format(out, "a path with a NUL byte"))?;
    let mut recorder: OniRecorderHandle = std::ptr::null_mut();
    // SAFETY: OpenNI2 creates the recorder, destroyed below.
    if unsafe { oniCreateRecorder(name.as_ptr(), &mut recorder) } != ONI_STATUS_OK {
        return Err(DepthError::format(
            out,
            format!("OpenNI2 cannot record here: {}", last_error()),
        ));
    }
    let mut result = Ok(Vec::new());
    // SAFETY: live recorder and stream.
    unsafe {
        if oniRecorderAttachStream(recorder, handle, 0) != ONI_STATUS_OK
            || oniStreamStart(handle) != ONI_STATUS_OK
            || oniRecorderStart(recorder) != ONI_STATUS_OK
        {
            result = Err(driver_error(format!("recording {uri}: {}", last_error())));
        }
    }
    if result.is_ok() {
        let mut read = Vec::new();
        while read.len() < frames {
            let mut h = handle;
            let mut ready = 0;
            // SAFETY: a live stream.
            if unsafe { oniWaitForAnyStream(&mut h, 1, &mut ready, 2000) } != ONI_STATUS_OK {
                break;
            }
            let mut f: *mut OniFrame = std::ptr::null_mut();
            // SAFETY: as above; the frame is copied, then released (the recorder has its own).
            if unsafe { oniStreamReadFrame(handle, &mut f) } == ONI_STATUS_OK && !f.is_null() {
                let of = unsafe { &*f };
                let (w, h) = (of.width.max(0) as usize, of.height.max(0) as usize);
                if of.dataSize as usize >= w * h * 2 && !of.data.is_null() {
                    let mut frame = DepthFrame::new(w as u16, h as u16);
                    // SAFETY: `w × h` 16-bit pixels at `data` (the Dummy's stride is its width).
                    let px = unsafe { std::slice::from_raw_parts(of.data.cast::<u16>(), w * h) };
                    frame.depth_mm.copy_from_slice(px);
                    frame.seq = read.len() as u64;
                    read.push(frame);
                }
                unsafe { oniFrameRelease(f) };
            }
        }
        result = Ok(read);
    }
    // SAFETY: the recorder created above, stopped and destroyed once, before the stream.
    unsafe {
        oniRecorderStop(recorder);
        oniRecorderDestroy(&mut recorder);
    }
    drop(stream);
    drop(device);
    drop(library);
    result
}
