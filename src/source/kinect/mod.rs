//! The Kinect, through OpenNI2 (the device) and NiTE2 (the skeleton). Cargo feature `kinect`.
//!
//! Opening checks, in order, and says exactly what is missing: NiTE2's library (proprietary,
//! loaded at run time from `[source] nite`) and its `NiTE2/` data folder in the working
//! directory; OpenNI2 itself; a device (a Kinect v1 on Linux reaches OpenNI2 through
//! libfreenect's OpenNI2 driver, which Debian does not package). Then a thread runs NiTE's user
//! tracker: a new user gets skeleton tracking started, a lost one is dropped, and each tracked
//! skeleton becomes a nite-profile frame, millimetres from the sensor turned into performer
//! space (`(x, y, z) → (−x, y, −z) / 1000`, `mirror` swapping left and right), NiTE's joint
//! confidences passed on and, with `orientations = true`, its joint orientations too. Only
//! the followed user's frames are delivered, and only the newest. When the device goes, the
//! source says [`Event::DeviceLost`] and fails its next read, and the service reopens it.

pub mod device;
pub mod nite;
pub mod probe;
pub mod usb;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3};

use super::follow::Follower;
use super::mailbox::Mailbox;
use super::{Event, KinectSettings, Source, SourceError};
use crate::skeleton::Profile;
use crate::skeleton::frame::{JointSample, SkeletonFrame};
use crate::worker::Worker;

fn open_error(message: String) -> SourceError {
    SourceError::Open {
        source_name: "kinect".into(),
        message,
    }
}

/// Where OpenNI2's drivers are, for messages.
pub fn drivers_hint() -> String {
    "a Kinect v1 on Linux needs libfreenect's OpenNI2 driver: build libfreenect with \
     -DBUILD_OPENNI2_DRIVER=ON and copy libFreenectDriver.so into OpenNI2's Drivers folder \
     (/usr/lib/<arch>/OpenNI2/Drivers on Debian); Orbbec and Asus/PrimeSense sensors need their \
     own OpenNI2 drivers; `lsusb` shows whether the sensor is on USB (a Kinect v1 is 045e:02ae)"
        .into()
}

pub struct KinectSource {
    name: String,
    motor: Option<usb::Motor>,
    mailbox: Arc<Mailbox>,
    /// The reading thread, stopped when the source is dropped.
    _worker: Worker,
}

/// A NiTE user's skeleton as a frame.
pub fn frame_of(
    user: &nite::NiteUserData,
    time_s: f64,
    mirror: bool,
    orientations: bool,
) -> SkeletonFrame {
    let profile = Profile::Nite;
    let joints = &profile.skeleton().joints;
    let mut f = SkeletonFrame::empty(profile, time_s, user.id as u32);
    // Half a revolution about +Y: sensor axes to performer axes.
    let turn = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI);
    for (k, j) in user.skeleton.joints.iter().enumerate() {
        let Some(i) = joints.iter().position(|x| x.name == nite::JOINTS[k]) else {
            continue;
        };
        let i = if mirror {
            profile.skeleton().mirror_of(i)
        } else {
            i
        };
        let p = j.position;
        let x = if mirror {
            f64::from(p.x)
        } else {
            -f64::from(p.x)
        };
        let orientation = (orientations && !mirror && j.orientation_confidence >= 0.5)
            .then(|| {
                let q = j.orientation;
                let q = Quaternion::new(
                    f64::from(q.w),
                    f64::from(q.x),
                    f64::from(q.y),
                    f64::from(q.z),
                );
                (q.norm() > 0.5).then(|| turn * UnitQuaternion::from_quaternion(q) * turn.inverse())
            })
            .flatten();
        f.joints[i] = JointSample {
            position: Point3::new(x, f64::from(p.y), -f64::from(p.z)) / 1000.0,
            orientation,
            confidence: j.position_confidence,
        };
    }
    f
}

impl KinectSource {
    pub fn open(settings: &KinectSettings) -> Result<KinectSource, SourceError> {
        let nite = nite::Nite::load(&settings.nite).map_err(|e| open_error(e.to_string()))?;
        if !nite::data_folder_present() {
            let cwd = std::env::current_dir()
                .map(|d| d.display().to_string())
                .unwrap_or_default();
            return Err(open_error(format!(
                "NiTE2's data folder NiTE2/ is not in the working directory ({cwd}): copy Redist/NiTE2 from the NiTE package \
                 there (under systemd, into the unit's WorkingDirectory)"
            )));
        }
        crate::depth::openni::init().map_err(|e| {
            open_error(format!(
                "OpenNI2 could not start ({e:?}): install libopenni2-0"
            ))
        })?;
        let mut dev = device::Device::open(settings.device.as_deref())
            .map_err(|e| open_error(format!("{e}; {}", drivers_hint())))?;
        // SAFETY: NiTE's C API, loaded above.
        let status = unsafe { (nite.initialize)() };
        if status != nite::NITE_STATUS_OK {
            return Err(open_error(format!(
                "NiTE2 could not start (status {status})"
            )));
        }
        let mut tracker: nite::NiteUserTrackerHandle = std::ptr::null_mut();
        // SAFETY: `dev` outlives the tracker: both live in the reader thread and the tracker
        // is shut down first.
        let status = unsafe { (nite.init_tracker_by_device)(dev.as_cpp(), &mut tracker) };
        if status != nite::NITE_STATUS_OK || tracker.is_null() {
            return Err(open_error(format!(
                "NiTE2 could not track users on {} (status {status})",
                dev.uri()
            )));
        }
        if let Some(t) = settings.tilt_deg {
            // The motor is a separate USB device; a missing one is not fatal for tracking.
            if let Err(e) = usb::Motor::open().and_then(|m| m.tilt(t)) {
                eprintln!("kinect: cannot tilt: {e}");
            }
        }
        let name = format!("kinect {} ({})", dev.name(), dev.uri());
        let mailbox = Arc::new(Mailbox::new());
        let settings = settings.clone();
        let worker = {
            let mailbox = mailbox.clone();
            let tracker = TrackerPtr(tracker);
            Worker::spawn("rigmap-kinect", move |stop| {
                mailbox.guard("kinect", || {
                    track(nite, dev, tracker, settings, &mailbox, stop)
                })
            })
            .map_err(|e| open_error(e.to_string()))?
        };
        Ok(KinectSource {
            name,
            motor: None,
            mailbox,
            _worker: worker,
        })
    }
}

struct TrackerPtr(nite::NiteUserTrackerHandle);
// SAFETY: the tracker is used by the reader thread only.
unsafe impl Send for TrackerPtr {}

fn track(
    nite: nite::Nite,
    dev: device::Device,
    tracker: TrackerPtr,
    settings: KinectSettings,
    mailbox: &Mailbox,
    stop: Arc<AtomicBool>,
) {
    let start = Instant::now();
    let mut follower = Follower::new(settings.follow, 1.0);
    let mut deliver_event = |e: Event| mailbox.deliver(e);
    while !stop.load(Ordering::Relaxed) {
        let mut frame: *mut nite::NiteUserTrackerFrame = std::ptr::null_mut();
        // SAFETY: the tracker is live; NiTE fills `frame` and we release it below.
        let status = unsafe { (nite.read_frame)(tracker.0, &mut frame) };
        if status != nite::NITE_STATUS_OK || frame.is_null() {
            mailbox.deliver(Event::DeviceLost(format!(
                "{}: NiTE stopped delivering frames (status {status})",
                dev.uri()
            )));
            mailbox.fail(format!("{} is gone", dev.uri()));
            break;
        }
        let now = start.elapsed().as_secs_f64();
        // SAFETY: NiTE's frame, valid until released.
        let f = unsafe { &*frame };
        let users: &[nite::NiteUserData] = if f.users.is_null() || f.user_count <= 0 {
            &[]
        } else {
            // SAFETY: `user_count` users at `users`.
            unsafe { std::slice::from_raw_parts(f.users, f.user_count as usize) }
        };
        for u in users {
            let id = u.id as u32;
            if u.state & nite::USER_NEW != 0 {
                // SAFETY: live tracker, a user id it reported.
                unsafe { (nite.start_skeleton)(tracker.0, u.id) };
            }
            if u.state & nite::USER_LOST != 0 {
                follower.lost(id, &mut deliver_event);
                continue;
            }
            if u.skeleton.state == nite::SKELETON_TRACKED {
                let frame = frame_of(
                    u,
                    f.timestamp as f64 * 1e-6,
                    settings.mirror,
                    settings.orientations,
                );
                let torso = frame.joint("torso").map(|j| j.position.x.abs());
                follower.seen(id, now, torso, &mut deliver_event);
                if follower.followed() == Some(id) {
                    deliver_event(Event::Frame(frame));
                }
            }
        }
        follower.tick(now, &mut deliver_event);
        // SAFETY: releasing the frame read above.
        unsafe { (nite.release_frame)(tracker.0, frame) };
    }
    // Shutdown: the tracker before NiTE, NiTE before the device, the device before OpenNI2.
    // SAFETY: each is live and shut down once.
    unsafe {
        (nite.shutdown_tracker)(tracker.0);
        (nite.shutdown)();
    }
    drop(dev);
    openni2::shutdown();
}

impl Source for KinectSource {
    /// The LED: blinking green while searching, green while tracking, blinking red and yellow
    /// on an error. A Kinect without a motor device (not a model 1414) shows nothing.
    fn indicate(&mut self, state: crate::source::Indicator) {
        use crate::source::Indicator;
        let led = match state {
            Indicator::Searching => usb::Led::BlinkGreen,
            Indicator::Tracking => usb::Led::Green,
            Indicator::Error => usb::Led::BlinkRedYellow,
        };
        if self.motor.is_none() {
            self.motor = usb::Motor::open().ok();
        }
        if let Some(m) = &self.motor
            && m.set_led(led).is_err()
        {
            self.motor = None;
        }
    }

    fn profile(&self) -> Profile {
        Profile::Nite
    }

    fn name(&self) -> String {
        self.name.clone()
    }

    fn next(&mut self, timeout: Duration) -> Result<Option<Event>, SourceError> {
        self.mailbox
            .next(timeout)
            .map_err(|stopped| open_error(stopped.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nite::{NiteSkeletonJoint, NiteUserData, NiteVector3};

    fn user() -> NiteUserData {
        let mut u = NiteUserData {
            id: 3,
            ..NiteUserData::default()
        };
        for (k, j) in u.skeleton.joints.iter_mut().enumerate() {
            *j = NiteSkeletonJoint {
                joint_type: k as i32,
                position: NiteVector3 {
                    x: 100.0 * k as f32,
                    y: 1000.0,
                    z: 2500.0,
                },
                position_confidence: 0.9,
                ..NiteSkeletonJoint::default()
            };
        }
        u.skeleton.state = nite::SKELETON_TRACKED;
        u
    }

    #[test]
    fn millimetres_from_the_sensor_become_performer_space() {
        let f = frame_of(&user(), 1.5, false, false);
        assert_eq!(f.profile, Profile::Nite);
        assert_eq!(f.user, 3);
        // NiTE's joint 6 is the left hand, 600 mm along the sensor's X.
        let hand = f.joint("left_hand").unwrap();
        assert!((hand.position - Point3::new(-0.6, 1.0, -2.5)).norm() < 1e-6);
        assert_eq!(hand.confidence, 0.9);
        assert!(hand.orientation.is_none());
        let mirrored = frame_of(&user(), 1.5, true, false);
        let hand = mirrored.joint("right_hand").unwrap();
        assert!((hand.position - Point3::new(0.6, 1.0, -2.5)).norm() < 1e-6);
    }

    #[test]
    fn a_missing_nite_is_reported_before_any_device_is_touched() {
        let settings = KinectSettings {
            nite: "/nonexistent/NiTE2/libNiTE2.so".into(),
            ..KinectSettings::default()
        };
        let err = KinectSource::open(&settings).err().unwrap().to_string();
        assert!(
            err.starts_with("kinect: cannot load NiTE2 from /nonexistent/NiTE2/libNiTE2.so"),
            "{err}"
        );
    }
}
