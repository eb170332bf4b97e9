//! The OpenNI2 device, opened through openni2-sys, and the C++ `openni::Device` object NiTE
//! wants in its hands.
//!
//! `niteInitializeUserTrackerByDevice` takes a pointer to a C++ `openni::Device`, not a C
//! device handle. Its layout (x86-64, 1040 bytes, 8-aligned): `PlaybackControl*` at 0,
//! `OniDeviceHandle` at 8, `OniDeviceInfo` (772 bytes) at 16, ten `SensorInfo` slots of 24
//! bytes (`const OniSensorInfo*`, then the video-mode array's pointer, count and owner flag)
//! at 792, indexed by sensor type, and `bool isOwner` at 1032. rigmap fills the handle, the
//! device info and the sensor slots, leaves the playback control empty and ownership with
//! itself, and keeps the object pinned in a box for as long as the device is open.

use std::ffi::{CStr, CString, c_void};

use openni2_sys::*;

const CPP_DEVICE_SIZE: usize = 1040;
const HANDLE_AT: usize = 8;
const INFO_AT: usize = 16;
const SENSORS_AT: usize = 792;
const SENSOR_SLOT: usize = 24;
const OWNER_AT: usize = 1032;

#[repr(C, align(8))]
struct CppDevice([u8; CPP_DEVICE_SIZE]);

/// An open OpenNI2 device.
pub struct Device {
    handle: OniDeviceHandle,
    info: OniDeviceInfo,
    cpp: Box<CppDevice>,
}

// SAFETY: the handle is used from one thread at a time (the source's reader thread).
unsafe impl Send for Device {}

pub fn last_error() -> String {
    // SAFETY: OpenNI2 returns a static or thread-local C string.
    unsafe {
        let p = oniGetExtendedError();
        if p.is_null() {
            String::new()
        } else {
            CStr::from_ptr(p).to_string_lossy().trim().to_string()
        }
    }
}

fn c_str(chars: &[std::ffi::c_char]) -> String {
    let bytes: Vec<u8> = chars
        .iter()
        .take_while(|&&c| c != 0)
        .map(|&c| c as u8)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// Why OpenNI2 could not open a device; `why` is OpenNI2's own word.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    #[error("OpenNI2 could not open {uri:?}: {why}")]
    Uri { uri: String, why: String },
    #[error("OpenNI2 found no device: {why}")]
    NoDevice { why: String },
}

impl Device {
    /// Opens `uri`, or the first device OpenNI2 lists. OpenNI2 must be initialised.
    pub fn open(uri: Option<&str>) -> Result<Device, OpenError> {
        let uri_c = match uri {
            Some(u) => Some(CString::new(u).map_err(|_| OpenError::Uri {
                uri: u.into(),
                why: "the URI holds a NUL byte".into(),
            })?),
            None => None,
        };
        let mut handle: OniDeviceHandle = std::ptr::null_mut();
        // SAFETY: a null URI means "any device"; `handle` receives the opened device.
        let status = unsafe {
            oniDeviceOpen(
                uri_c.as_ref().map_or(std::ptr::null(), |c| c.as_ptr()),
                &mut handle,
            )
        };
        if status != ONI_STATUS_OK || handle.is_null() {
            let why = last_error();
            return Err(match uri {
                Some(u) => OpenError::Uri { uri: u.into(), why },
                None => OpenError::NoDevice { why },
            });
        }
        // SAFETY: zeroed OniDeviceInfo is a valid value (arrays and integers).
        let mut info: OniDeviceInfo = unsafe { std::mem::zeroed() };
        // SAFETY: `handle` is open; `info` is written by OpenNI2.
        unsafe { oniDeviceGetInfo(handle, &mut info) };
        let mut cpp = Box::new(CppDevice([0; CPP_DEVICE_SIZE]));
        let bytes = &mut cpp.0;
        bytes[HANDLE_AT..HANDLE_AT + 8].copy_from_slice(&(handle as usize).to_ne_bytes());
        // SAFETY: OniDeviceInfo is plain data of 772 bytes.
        let info_bytes = unsafe {
            std::slice::from_raw_parts(
                (&info as *const OniDeviceInfo).cast::<u8>(),
                std::mem::size_of::<OniDeviceInfo>(),
            )
        };
        bytes[INFO_AT..INFO_AT + info_bytes.len()].copy_from_slice(info_bytes);
        for sensor in [ONI_SENSOR_IR, ONI_SENSOR_COLOR, ONI_SENSOR_DEPTH] {
            // SAFETY: `handle` is open; the pointer stays valid while the device is.
            let p = unsafe { oniDeviceGetSensorInfo(handle, sensor) };
            if p.is_null() {
                continue;
            }
            let at = SENSORS_AT + SENSOR_SLOT * sensor as usize;
            // SAFETY: `p` points at OpenNI2's OniSensorInfo.
            let (modes, count) = unsafe {
                (
                    (*p).pSupportedVideoModes as usize,
                    (*p).numSupportedVideoModes,
                )
            };
            bytes[at..at + 8].copy_from_slice(&(p as usize).to_ne_bytes());
            bytes[at + 8..at + 16].copy_from_slice(&modes.to_ne_bytes());
            bytes[at + 16..at + 20].copy_from_slice(&count.to_ne_bytes());
        }
        bytes[OWNER_AT] = 0;
        Ok(Device { handle, info, cpp })
    }

    /// The OpenNI2 device handle.
    pub fn handle(&self) -> OniDeviceHandle {
        self.handle
    }

    pub fn uri(&self) -> String {
        c_str(&self.info.uri)
    }

    pub fn name(&self) -> String {
        format!("{} {}", c_str(&self.info.vendor), c_str(&self.info.name))
    }

    pub fn usb_id(&self) -> (u16, u16) {
        (self.info.usbVendorId, self.info.usbProductId)
    }

    /// The C++ `openni::Device` for NiTE.
    pub fn as_cpp(&mut self) -> *mut c_void {
        (&mut *self.cpp as *mut CppDevice).cast()
    }

    /// The C++ object's bytes, as NiTE reads them.
    pub fn cpp_bytes(&self) -> &[u8] {
        &self.cpp.0
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: the handle was opened by `open` and is closed once.
        unsafe { oniDeviceClose(self.handle) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpp_device_layout_holds_what_nite_reads() {
        assert_eq!(std::mem::size_of::<CppDevice>(), 1040);
        assert_eq!(std::mem::align_of::<CppDevice>(), 8);
        assert_eq!(std::mem::size_of::<OniDeviceInfo>(), 772);
        assert_eq!(INFO_AT + 772, 788);
        assert_eq!(SENSORS_AT % 8, 0);
        assert_eq!(SENSORS_AT + 10 * SENSOR_SLOT, OWNER_AT);
    }
}
