//! The Kinect v1 through libfreenect, and the zero-plane calibration that turns its raw
//! disparity into millimetres.
//!
//! libfreenect is loaded when a source opens (`libfreenect.so.0.5`, Debian's `libfreenect0.5`,
//! arm64 included), so a rigmap built anywhere drives a Kinect where the library is installed
//! and says what to install where it is not. Depth is asked for as raw 11-bit disparity and
//! turned into millimetres here, by libfreenect's own formula (`freenect_raw_to_mm` in its
//! `registration.c`) from the device's zero-plane calibration: that is the one depth format
//! libfreenect's replay library, fakenect, also plays. Run under Debian's `fakenect DUMP
//! COMMAND` wrapper, the same code reads a recorded dump through fakenect; its calibration then
//! comes from the dump's `device.json`.
//!
//! `read` runs libfreenect's event loop in the caller's thread, for at most the timeout; the
//! depth callback copies the frame into a buffer sized at open, so steady state allocates
//! nothing.

use std::ffi::{c_int, c_long, c_void};
use std::path::Path;
use std::time::{Duration, Instant};

use super::{DepthError, DepthFrame, DepthInfo, DepthSource, Intrinsics, Read};

/// libfreenect's raw value for "no depth".
pub const NO_DEPTH_RAW: u16 = 2047;
/// libfreenect's largest millimetre value (`FREENECT_DEPTH_MM_MAX_VALUE`).
pub const MAX_MM: f64 = 10_000.0;

/// The Kinect v1's zero-plane calibration, as its firmware reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZeroPlane {
    /// IR camera to IR projector, centimetres.
    pub emitter_distance_cm: f64,
    /// The zero plane's distance, millimetres.
    pub reference_distance_mm: f64,
    /// A pixel's size on the zero plane (at 1280 columns), millimetres.
    pub reference_pixel_size_mm: f64,
    pub const_shift: f64,
}

impl Default for ZeroPlane {
    /// libfreenect's defaults (`freenect_init_registration`), which every Kinect v1 is close to.
    fn default() -> ZeroPlane {
        ZeroPlane {
            emitter_distance_cm: 7.5,
            reference_distance_mm: 120.0,
            reference_pixel_size_mm: 0.1042,
            const_shift: 200.0,
        }
    }
}

#[derive(serde::Deserialize)]
struct DeviceJson {
    reg_info: RegInfoJson,
    const_shift: f64,
}

#[derive(serde::Deserialize)]
struct RegInfoJson {
    zero_plane_info: ZeroPlaneJson,
}

#[derive(serde::Deserialize)]
struct ZeroPlaneJson {
    dcmos_emitter_distance: f64,
    reference_distance: f64,
    reference_pixel_size: f64,
}

impl ZeroPlane {
    /// From the `device.json` libfreenect's `record` writes beside a dump.
    pub fn from_device_json(path: &Path) -> Result<ZeroPlane, DepthError> {
        let text = std::fs::read_to_string(path).map_err(DepthError::io(path))?;
        let d: DeviceJson = serde_json::from_str(&text)
            .map_err(|e| DepthError::format(path, format!("not libfreenect's device.json: {e}")))?;
        let z = d.reg_info.zero_plane_info;
        let plane = ZeroPlane {
            emitter_distance_cm: z.dcmos_emitter_distance,
            reference_distance_mm: z.reference_distance,
            reference_pixel_size_mm: z.reference_pixel_size,
            const_shift: d.const_shift,
        };
        let sane = plane.emitter_distance_cm > 0.0
            && plane.reference_distance_mm > 0.0
            && plane.reference_pixel_size_mm > 0.0
            && plane.const_shift.is_finite();
        if !sane {
            return Err(DepthError::format(
                path,
                format!("an impossible zero-plane calibration: {plane:?}"),
            ));
        }
        Ok(plane)
    }

    /// Millimetres for a raw disparity (libfreenect's `freenect_raw_to_mm`), 0 for none.
    pub fn raw_to_mm(&self, raw: u16) -> u16 {
        if raw >= NO_DEPTH_RAW {
            return 0;
        }
        const PARAMETER_COEFFICIENT: f64 = 4.0;
        const SHIFT_SCALE: f64 = 10.0;
        const CONST_OFFSET: f64 = 0.375;
        let fixed_ref_x = (f64::from(raw) - PARAMETER_COEFFICIENT * self.const_shift)
            / PARAMETER_COEFFICIENT
            - CONST_OFFSET;
        let metric = fixed_ref_x * self.reference_pixel_size_mm;
        let mm = SHIFT_SCALE
            * (metric * self.reference_distance_mm / (self.emitter_distance_cm - metric)
                + self.reference_distance_mm);
        if mm > 0.0 && mm < MAX_MM {
            mm as u16
        } else {
            0
        }
    }

    /// The raw disparity whose millimetres are nearest `mm` (for a synthetic sensor).
    pub fn mm_to_raw(&self, table: &[u16; 2048], mm: f64) -> u16 {
        // Depth rises with raw: search for the nearest.
        let valid = &table[..NO_DEPTH_RAW as usize];
        let first = valid.iter().position(|&d| d > 0).unwrap_or(0);
        let slice = &valid[first..];
        let k = slice.partition_point(|&d| f64::from(d) < mm);
        let below_is_nearer =
            k > 0 && (k == slice.len() || mm - f64::from(slice[k - 1]) < f64::from(slice[k]) - mm);
        let k = if below_is_nearer { k - 1 } else { k };
        (first + k) as u16
    }

    /// Millimetres for every raw value.
    pub fn table(&self) -> Box<[u16; 2048]> {
        let mut t = Box::new([0u16; 2048]);
        for (raw, mm) in t.iter_mut().enumerate() {
            *mm = self.raw_to_mm(raw as u16);
        }
        t
    }

    /// The depth camera's intrinsics at 640×480: the zero plane's distance over its pixel
    /// size, at half the sensor's 1280 columns.
    pub fn intrinsics(&self) -> Intrinsics {
        let f = self.reference_distance_mm / self.reference_pixel_size_mm / 2.0;
        Intrinsics {
            fx: f,
            fy: f,
            cx: 319.5,
            cy: 239.5,
        }
    }
}

// libfreenect's C API (libfreenect.h), the parts rigmap uses.
const FREENECT_DEVICE_CAMERA: c_int = 0x02;
const FREENECT_RESOLUTION_MEDIUM: c_int = 1;
const FREENECT_DEPTH_11BIT: c_int = 0;
const WIDTH: u16 = 640;
const HEIGHT: u16 = 480;
/// The Kinect's frame counter runs at 60 MHz.
const TICKS_PER_S: f64 = 60e6;

#[repr(C)]
#[derive(Clone, Copy)]
struct FrameMode {
    reserved: u32,
    resolution: c_int,
    format: i32,
    bytes: i32,
    width: i16,
    height: i16,
    data_bits_per_pixel: i8,
    padding_bits_per_pixel: i8,
    framerate: i8,
    is_valid: i8,
}

#[repr(C)]
struct Timeval {
    tv_sec: c_long,
    tv_usec: c_long,
}

#[repr(C)]
struct ZeroPlaneInfo {
    dcmos_emitter_dist: f32,
    dcmos_rcmos_dist: f32,
    reference_distance: f32,
    reference_pixel_size: f32,
}

/// `freenect_registration`, returned by value: 29 calibration words, the pad info, the zero
/// plane, the constant shift and three tables libfreenect allocates.
#[repr(C)]
struct Registration {
    reg_info: [i32; 29],
    reg_pad_info: [u16; 3],
    zero_plane_info: ZeroPlaneInfo,
    const_shift: f64,
    raw_to_mm_shift: *mut u16,
    depth_to_rgb_shift: *mut i32,
    registration_table: *mut c_void,
}

type DepthCallback = extern "C" fn(dev: *mut c_void, depth: *mut c_void, timestamp: u32);

struct Api {
    _lib: libloading::Library,
    init: unsafe extern "C" fn(*mut *mut c_void, *mut c_void) -> c_int,
    shutdown: unsafe extern "C" fn(*mut c_void) -> c_int,
    select_subdevices: unsafe extern "C" fn(*mut c_void, c_int),
    num_devices: unsafe extern "C" fn(*mut c_void) -> c_int,
    open_device: unsafe extern "C" fn(*mut c_void, *mut *mut c_void, c_int) -> c_int,
    close_device: unsafe extern "C" fn(*mut c_void) -> c_int,
    find_depth_mode: unsafe extern "C" fn(c_int, c_int) -> FrameMode,
    set_depth_mode: unsafe extern "C" fn(*mut c_void, FrameMode) -> c_int,
    set_depth_callback: unsafe extern "C" fn(*mut c_void, DepthCallback),
    set_user: unsafe extern "C" fn(*mut c_void, *mut c_void),
    get_user: unsafe extern "C" fn(*mut c_void) -> *mut c_void,
    start_depth: unsafe extern "C" fn(*mut c_void) -> c_int,
    stop_depth: unsafe extern "C" fn(*mut c_void) -> c_int,
    process_events_timeout: unsafe extern "C" fn(*mut c_void, *mut Timeval) -> c_int,
    /// Absent from fakenect.
    copy_registration: Option<unsafe extern "C" fn(*mut c_void) -> Registration>,
    destroy_registration: Option<unsafe extern "C" fn(*mut Registration) -> c_int>,
}

/// The library's soname, as Debian's libfreenect0.5 installs it.
pub const LIBRARY: &str = "libfreenect.so.0.5";

fn driver_error(why: impl Into<String>) -> DepthError {
    DepthError::Driver {
        driver: "freenect",
        why: why.into(),
    }
}

impl Api {
    fn load() -> Result<Api, DepthError> {
        // SAFETY: loading libfreenect runs no initialisers with preconditions.
        let lib = unsafe { libloading::Library::new(LIBRARY) }.map_err(|e| {
            driver_error(format!(
                "cannot load {LIBRARY} ({e}): install libfreenect0.5 (apt-get install libfreenect0.5)"
            ))
        })?;
        macro_rules! sym {
            ($name:literal) => {
                // SAFETY: the symbol's type is libfreenect.h's.
                *unsafe { lib.get($name) }.map_err(|e| {
                    driver_error(format!(
                        "{LIBRARY} lacks {}: {e}",
                        String::from_utf8_lossy(&$name[..$name.len() - 1])
                    ))
                })?
            };
        }
        macro_rules! optional {
            ($name:literal) => {
                // SAFETY: as above.
                unsafe { lib.get($name) }.ok().map(|s| *s)
            };
        }
        Ok(Api {
            init: sym!(b"freenect_init\0"),
            shutdown: sym!(b"freenect_shutdown\0"),
            select_subdevices: sym!(b"freenect_select_subdevices\0"),
            num_devices: sym!(b"freenect_num_devices\0"),
            open_device: sym!(b"freenect_open_device\0"),
            close_device: sym!(b"freenect_close_device\0"),
            find_depth_mode: sym!(b"freenect_find_depth_mode\0"),
            set_depth_mode: sym!(b"freenect_set_depth_mode\0"),
            set_depth_callback: sym!(b"freenect_set_depth_callback\0"),
            set_user: sym!(b"freenect_set_user\0"),
            get_user: sym!(b"freenect_get_user\0"),
            start_depth: sym!(b"freenect_start_depth\0"),
            stop_depth: sym!(b"freenect_stop_depth\0"),
            process_events_timeout: sym!(b"freenect_process_events_timeout\0"),
            copy_registration: optional!(b"freenect_copy_registration\0"),
            destroy_registration: optional!(b"freenect_destroy_registration\0"),
            _lib: lib,
        })
    }
}

/// What the depth callback writes into. It lives on the heap, reached only through the raw
/// pointer libfreenect holds as the device's user data (the callback writes through it while
/// `read` runs), and is freed when the source is dropped.
struct Inbox {
    raw: Vec<u16>,
    fresh: bool,
    timestamp: u32,
    frames: u64,
}

extern "C" fn on_depth(dev: *mut c_void, depth: *mut c_void, timestamp: u32) {
    // A panic must not unwind into C.
    let _ = std::panic::catch_unwind(|| {
        // SAFETY: the user pointer is the source's boxed Inbox, set before depth started and
        // alive until the device is closed; the callback runs inside `read`, on its thread.
        let inbox = unsafe {
            let api_user = USER_OF.with(|u| u.get());
            let Some(get_user) = api_user else { return };
            &mut *get_user(dev).cast::<Inbox>()
        };
        if depth.is_null() {
            return;
        }
        let n = inbox.raw.len();
        // SAFETY: in 11-bit mode libfreenect hands over 640×480 16-bit pixels, in the machine's
        // byte order; read as bytes, for fakenect's buffer is not aligned (it points just past
        // a PGM header of 17 bytes).
        let bytes = unsafe { std::slice::from_raw_parts(depth.cast::<u8>(), 2 * n) };
        for (raw, px) in inbox.raw.iter_mut().zip(bytes.chunks_exact(2)) {
            *raw = u16::from_ne_bytes([px[0], px[1]]);
        }
        inbox.fresh = true;
        inbox.timestamp = timestamp;
        inbox.frames += 1;
    });
}

thread_local! {
    /// `freenect_get_user`, for the callback (a C function pointer carries no context of its
    /// own but the device's user pointer).
    static USER_OF: std::cell::Cell<Option<unsafe extern "C" fn(*mut c_void) -> *mut c_void>> =
        const { std::cell::Cell::new(None) };
}

/// A Kinect v1 streaming depth through libfreenect (or a dump through fakenect).
pub struct FreenectDepth {
    api: Api,
    ctx: *mut c_void,
    dev: *mut c_void,
    inbox: *mut Inbox,
    /// The library is fakenect, playing a dump.
    fakenect: bool,
    table: Box<[u16; 2048]>,
    info: DepthInfo,
    prev_tick: Option<u32>,
    /// Counter ticks since the first frame.
    ticks: u64,
    last_frame: Instant,
    seq: u64,
}

// SAFETY: the context and device are used by one thread at a time (whoever holds the source);
// libfreenect keeps no thread affinity.
unsafe impl Send for FreenectDepth {}

impl FreenectDepth {
    /// Opens the Kinect with libfreenect's `index` (0 for the first).
    pub fn open(index: u32) -> Result<FreenectDepth, DepthError> {
        let api = Api::load()?;
        let mut ctx: *mut c_void = std::ptr::null_mut();
        // SAFETY: libfreenect's init with its own USB context.
        if unsafe { (api.init)(&mut ctx, std::ptr::null_mut()) } < 0 || ctx.is_null() {
            return Err(driver_error(
                "libfreenect could not start (freenect_init failed; is libusb working?)",
            ));
        }
        let fakenect = api.copy_registration.is_none();
        // From here on, dropping `source` shuts libfreenect down.
        let mut source = FreenectDepth {
            api,
            ctx,
            dev: std::ptr::null_mut(),
            fakenect,
            inbox: Box::into_raw(Box::new(Inbox {
                raw: vec![NO_DEPTH_RAW; usize::from(WIDTH) * usize::from(HEIGHT)],
                fresh: false,
                timestamp: 0,
                frames: 0,
            })),
            table: ZeroPlane::default().table(),
            info: DepthInfo {
                sensor: String::new(),
                width: WIDTH,
                height: HEIGHT,
                intrinsics: ZeroPlane::default().intrinsics(),
                mirrored: false,
                rate_hz: 30.0,
            },
            prev_tick: None,
            ticks: 0,
            last_frame: Instant::now(),
            seq: 0,
        };
        let api = &source.api;
        // SAFETY: a live context.
        unsafe { (api.select_subdevices)(ctx, FREENECT_DEVICE_CAMERA) };
        // SAFETY: as above.
        let count = unsafe { (api.num_devices)(ctx) };
        if count <= index as c_int {
            return Err(driver_error(format!(
                "libfreenect sees {} Kinect{} (asked for number {index}); `lsusb` shows whether a \
                 Kinect v1 (045e:02ae) is on USB, and the udev rules whether rigmap may open it",
                count.max(0),
                if count == 1 { "" } else { "s" }
            )));
        }
        let mut dev: *mut c_void = std::ptr::null_mut();
        // SAFETY: a live context and a device index it counted.
        if unsafe { (api.open_device)(ctx, &mut dev, index as c_int) } < 0 || dev.is_null() {
            return Err(driver_error(format!(
                "libfreenect could not open Kinect number {index} (in use by another program, or \
                 not permitted: see the udev rules)"
            )));
        }
        source.dev = dev;
        let plane = if fakenect {
            match std::env::var_os("FAKENECT_PATH") {
                Some(dir) => ZeroPlane::from_device_json(&Path::new(&dir).join("device.json"))
                    .unwrap_or_default(),
                None => ZeroPlane::default(),
            }
        } else {
            source.device_zero_plane().unwrap_or_default()
        };
        source.table = plane.table();
        source.info.intrinsics = plane.intrinsics();
        source.info.sensor = match std::env::var("FAKENECT_PATH") {
            Ok(dir) if fakenect => format!("fakenect replay of {dir}"),
            _ => format!("Kinect v1 number {index} (libfreenect)"),
        };
        let api = &source.api;
        // SAFETY: live device; FrameMode is libfreenect's by-value struct.
        let mode =
            unsafe { (api.find_depth_mode)(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT) };
        if mode.is_valid == 0 || mode.width != WIDTH as i16 || mode.height != HEIGHT as i16 {
            return Err(driver_error("libfreenect has no 640×480 11-bit depth mode"));
        }
        // SAFETY: live device, a mode libfreenect found.
        if unsafe { (api.set_depth_mode)(dev, mode) } < 0 {
            return Err(driver_error("libfreenect refused the 640×480 depth mode"));
        }
        // SAFETY: the inbox outlives the device (closed in Drop before the inbox is freed).
        unsafe {
            (api.set_user)(dev, source.inbox.cast());
            (api.set_depth_callback)(dev, on_depth);
        }
        // SAFETY: as above.
        if unsafe { (api.start_depth)(dev) } < 0 {
            return Err(driver_error("libfreenect could not start the depth stream"));
        }
        source.last_frame = Instant::now();
        Ok(source)
    }

    /// The zero plane the device reports (libfreenect reads it from the firmware at open).
    fn device_zero_plane(&self) -> Option<ZeroPlane> {
        let copy = self.api.copy_registration?;
        let destroy = self.api.destroy_registration?;
        // SAFETY: a live device; the registration's tables are freed by destroy.
        let mut reg = unsafe { copy(self.dev) };
        let z = &reg.zero_plane_info;
        let plane = ZeroPlane {
            emitter_distance_cm: f64::from(z.dcmos_emitter_dist),
            reference_distance_mm: f64::from(z.reference_distance),
            reference_pixel_size_mm: f64::from(z.reference_pixel_size),
            const_shift: reg.const_shift,
        };
        // SAFETY: the registration copied above, destroyed once.
        unsafe { destroy(&mut reg) };
        (plane.emitter_distance_cm > 0.0 && plane.reference_pixel_size_mm > 0.0).then_some(plane)
    }

    /// Frames delivered so far.
    pub fn frames(&self) -> u64 {
        // SAFETY: the inbox is live; the callback writes only inside `read`.
        unsafe { (*self.inbox).frames }
    }
}

/// How long without a frame before the Kinect counts as gone.
const LOST_AFTER: Duration = Duration::from_secs(3);

impl DepthSource for FreenectDepth {
    fn info(&self) -> &DepthInfo {
        &self.info
    }

    fn read(&mut self, frame: &mut DepthFrame, timeout: Duration) -> Result<Read, DepthError> {
        let deadline = Instant::now() + timeout;
        USER_OF.with(|u| u.set(Some(self.api.get_user)));
        let inbox = self.inbox;
        // SAFETY (for every access to `inbox` here): it is live, and the callback writes it
        // only inside process_events, on this thread.
        unsafe { (*inbox).fresh = false };
        // The callback sets `fresh` inside process_events, through the pointer libfreenect
        // holds, so the flag is read anew after every call.
        loop {
            if unsafe { (*inbox).fresh } {
                break;
            }
            let left = deadline.saturating_duration_since(Instant::now());
            let mut tv = Timeval {
                tv_sec: left.as_secs() as c_long,
                tv_usec: left.subsec_micros() as c_long,
            };
            // SAFETY: a live context; callbacks run here, on this thread.
            let status = unsafe { (self.api.process_events_timeout)(self.ctx, &mut tv) };
            if status < 0 && self.fakenect {
                // fakenect's way of saying its dump has no more frames.
                return Ok(Read::Ended);
            }
            if status < 0 {
                return Err(DepthError::Lost {
                    sensor: self.info.sensor.clone(),
                    why: format!("libfreenect's event loop failed ({status}): unplugged?"),
                });
            }
            if Instant::now() >= deadline {
                break;
            }
        }
        // SAFETY: as above; no callback runs from here on.
        let inbox = unsafe { &*inbox };
        if !inbox.fresh {
            if self.last_frame.elapsed() > LOST_AFTER {
                return Err(DepthError::Lost {
                    sensor: self.info.sensor.clone(),
                    why: format!("no depth frame for {} s", LOST_AFTER.as_secs()),
                });
            }
            return Ok(Read::Waiting);
        }
        self.last_frame = Instant::now();
        // The 32-bit counter wraps every 72 s; the time since the first frame keeps counting.
        let tick = inbox.timestamp;
        if let Some(prev) = self.prev_tick {
            self.ticks += u64::from(tick.wrapping_sub(prev));
        }
        self.prev_tick = Some(tick);
        frame.resize(WIDTH, HEIGHT);
        for (mm, &raw) in frame.depth_mm.iter_mut().zip(&inbox.raw) {
            *mm = self.table[usize::from(raw & 0x7FF)];
        }
        frame.time_s = self.ticks as f64 / TICKS_PER_S;
        frame.seq = self.seq;
        self.seq += 1;
        Ok(Read::Frame)
    }
}

impl Drop for FreenectDepth {
    fn drop(&mut self) {
        // Stop the stream, close the device, then the context: libfreenect's order.
        // SAFETY: each handle is live here and released once.
        unsafe {
            if !self.dev.is_null() {
                (self.api.stop_depth)(self.dev);
                (self.api.close_device)(self.dev);
            }
            (self.api.shutdown)(self.ctx);
            drop(Box::from_raw(self.inbox));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_disparity_becomes_millimetres_as_libfreenect_computes_them() {
        let z = ZeroPlane::default();
        // Worked by hand from freenect_raw_to_mm: raw 800 sits 0.375 steps short of the zero
        // plane's shift: 10 × (−0.0391 × 120 / (7.5 + 0.0391) + 120) = 1193.8 mm.
        assert_eq!(z.raw_to_mm(800), 1193);
        assert_eq!(z.raw_to_mm(NO_DEPTH_RAW), 0);
        assert_eq!(z.raw_to_mm(2046), 0, "beyond 10 m is no depth");
        let t = z.table();
        let valid: Vec<u16> = t.iter().copied().filter(|&d| d > 0).collect();
        assert!(
            valid.windows(2).all(|w| w[0] <= w[1]),
            "depth grows with raw"
        );
        // The Kinect's working range, 0.5 to 4.5 m, maps onto raw values from 500 to 1010.
        assert_eq!(t[500], 586);
        assert_eq!(t[1000], 3864);
        // Nearest raw for a depth: a step of the quantisation is 3 mm at 1 m, 46 mm at 4 m.
        for (mm, step) in [(600.0, 2.0), (1000.0, 3.0), (2500.0, 20.0), (4000.0, 46.0)] {
            let raw = z.mm_to_raw(&t, mm);
            let err = (f64::from(t[raw as usize]) - mm).abs();
            assert!(
                err <= step / 2.0 + 1.0,
                "{mm} mm: raw {raw} gives {}",
                t[raw as usize]
            );
        }
    }

    #[test]
    fn the_focal_length_comes_from_the_zero_plane() {
        let k = ZeroPlane::default().intrinsics();
        assert!((k.fx - 575.8).abs() < 0.1, "{}", k.fx);
    }

    #[test]
    fn the_registration_struct_has_libfreenects_layout() {
        // 29 words (116 bytes), 3 halfwords (to 122), 4 floats from 124 (to 140), a double
        // from 144, three pointers: 176 bytes on 64-bit Linux.
        assert_eq!(std::mem::size_of::<Registration>(), 176);
        assert_eq!(std::mem::size_of::<FrameMode>(), 24);
    }
}
