//! The Kinect v1's motor over USB (libusb1-sys): its LED, rigmap's only display on a headless
//! box, and its tilt.
//!
//! Both are vendor control transfers to the motor device, USB 045e:02b0, which the Kinect for
//! Xbox 360 model 1414 has. Later models (1473, Kinect for Windows) put the motor behind the
//! audio device's firmware; rigmap does not drive those. LED: `bmRequestType 0x40, bRequest
//! 0x06, wValue` = 0 off, 1 green, 2 red, 3 yellow, 4 blinking green, 6 blinking red/yellow.
//! Tilt: `bRequest 0x31, wValue` = degrees × 2, −31..31 degrees.

use std::ptr;

use libusb1_sys::*;

use crate::devices::{KINECT_MOTOR, MICROSOFT};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Led {
    Off = 0,
    Green = 1,
    Red = 2,
    Yellow = 3,
    BlinkGreen = 4,
    BlinkRedYellow = 6,
}

/// A control transfer's setup: (bmRequestType, bRequest, wValue, wIndex).
pub type Setup = (u8, u8, u16, u16);

/// Why the motor or its LED could not be driven.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotorError {
    #[error("LED {0:?}: expected off, green, red, yellow, blink-green or blink-red-yellow")]
    Led(String),
    #[error("tilt {0}°: the Kinect tilts -31..31 degrees")]
    Tilt(f64),
    #[error("libusb could not start")]
    Libusb,
    #[error(
        "no Kinect motor on USB ({MICROSOFT:04x}:{KINECT_MOTOR:04x}): is a Kinect for Xbox 360 (model 1414) plugged in, \
         with its own power supply, and may this user open it (the udev rule in systemd/)? Models 1473 and Kinect for \
         Windows have no motor device rigmap can drive"
    )]
    NoMotor,
    #[error("the Kinect motor refused a control transfer (libusb error {0})")]
    Refused(i32),
}

impl Led {
    /// `off`, `green`, `red`, `yellow`, `blink-green` or `blink-red-yellow`.
    pub fn parse(s: &str) -> Result<Led, MotorError> {
        Ok(match s {
            "off" => Led::Off,
            "green" => Led::Green,
            "red" => Led::Red,
            "yellow" => Led::Yellow,
            "blink-green" => Led::BlinkGreen,
            "blink-red-yellow" => Led::BlinkRedYellow,
            _ => return Err(MotorError::Led(s.into())),
        })
    }
}

pub fn led_setup(led: Led) -> Setup {
    (0x40, 0x06, led as u16, 0)
}

pub fn tilt_setup(degrees: f64) -> Result<Setup, MotorError> {
    if !(degrees.is_finite() && (-31.0..=31.0).contains(&degrees)) {
        return Err(MotorError::Tilt(degrees));
    }
    let value = (degrees * 2.0).round() as i16;
    Ok((0x40, 0x31, value as u16, 0))
}

/// The motor device, open.
pub struct Motor {
    ctx: *mut libusb_context,
    handle: *mut libusb_device_handle,
}

// SAFETY: libusb handles may move between threads; rigmap uses one at a time.
unsafe impl Send for Motor {}

impl Motor {
    /// Finds and opens the Kinect's motor.
    pub fn open() -> Result<Motor, MotorError> {
        let mut ctx = ptr::null_mut();
        // SAFETY: libusb initialises a context into `ctx`.
        if unsafe { libusb_init(&mut ctx) } != 0 {
            return Err(MotorError::Libusb);
        }
        // SAFETY: `ctx` is live; the helper opens the first device with this id.
        let handle = unsafe { libusb_open_device_with_vid_pid(ctx, MICROSOFT, KINECT_MOTOR) };
        if handle.is_null() {
            // SAFETY: the context is ours to close.
            unsafe { libusb_exit(ctx) };
            return Err(MotorError::NoMotor);
        }
        Ok(Motor { ctx, handle })
    }

    fn send(&self, (request_type, request, value, index): Setup) -> Result<(), MotorError> {
        // SAFETY: an open handle, no data stage.
        let r = unsafe {
            libusb_control_transfer(
                self.handle,
                request_type,
                request,
                value,
                index,
                ptr::null_mut(),
                0,
                1000,
            )
        };
        if r < 0 {
            Err(MotorError::Refused(r))
        } else {
            Ok(())
        }
    }

    pub fn set_led(&self, led: Led) -> Result<(), MotorError> {
        self.send(led_setup(led))
    }

    pub fn tilt(&self, degrees: f64) -> Result<(), MotorError> {
        self.send(tilt_setup(degrees)?)
    }
}

impl Drop for Motor {
    fn drop(&mut self) {
        // SAFETY: opened in `open`, closed once.
        unsafe {
            libusb_close(self.handle);
            libusb_exit(self.ctx);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_transfers_are_the_motors() {
        assert_eq!(led_setup(Led::Off), (0x40, 0x06, 0, 0));
        assert_eq!(led_setup(Led::Green), (0x40, 0x06, 1, 0));
        assert_eq!(led_setup(Led::BlinkRedYellow), (0x40, 0x06, 6, 0));
        assert_eq!(tilt_setup(15.0), Ok((0x40, 0x31, 30, 0)));
        assert_eq!(tilt_setup(-10.0), Ok((0x40, 0x31, 0xffec, 0)));
        assert!(tilt_setup(40.0).is_err());
        assert!(tilt_setup(f64::NAN).is_err());
        assert_eq!(Led::parse("blink-green"), Ok(Led::BlinkGreen));
        assert!(
            Led::parse("purple")
                .unwrap_err()
                .to_string()
                .contains("purple")
        );
    }

    #[test]
    fn no_kinect_is_a_clear_message() {
        // No Kinect is plugged into a CI machine.
        if let Err(e) = Motor::open() {
            let e = e.to_string();
            assert!(e.contains("045e:02b0") || e.contains("libusb"), "{e}");
        }
    }
}
