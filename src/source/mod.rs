//! Where performers come from: every source hands out [`SkeletonFrame`]s of one profile, in
//! performer space, and events about its users and its device, behind one [`Source`] trait.
//!
//! - [`demo`]: a built-in performer, so rigmap runs anywhere;
//! - [`replay`]: recordings ([`recording`], rigmap's own format), BVH motion capture
//!   ([`bvh`]) and Kinect v2 captures ([`kinect_csv`]), at their own rate;
//! - [`osc_in`]: OSCeleton, NI mate and KinectV2-OSC over the network;
//! - `kinect` (cargo feature `kinect`): a sensor through OpenNI2 and NiTE2.
//!
//! Take files can also be read whole ([`read_take`]), for tests and `rigmap retarget`.

pub mod bvh;
pub mod demo;
pub mod follow;
#[cfg(feature = "kinect")]
pub mod kinect;
pub mod kinect_csv;
pub mod mailbox;
pub mod osc_in;
pub mod recording;
pub mod replay;
pub mod tracked;

use std::path::{Path, PathBuf};
use std::time::Duration;

use follow::Follow;
use osc_in::OscSettings;
use replay::ReplaySettings;

use crate::skeleton::Profile;
use crate::skeleton::frame::SkeletonFrame;

/// A recorded performance: frames in time order, all of one profile.
#[derive(Debug, Clone)]
pub struct Take {
    pub profile: Profile,
    pub frames: Vec<SkeletonFrame>,
    /// Where it came from, for messages.
    pub path: PathBuf,
}

impl Take {
    /// The frames as the `to` profile's tracker would give them (see
    /// [`crate::skeleton::convert`]); an error naming the file where they do not convert.
    pub fn play_as(&mut self, to: Profile) -> Result<(), TakeError> {
        if to == self.profile {
            return Ok(());
        }
        let c = crate::skeleton::convert::Converter::new(self.profile, to).ok_or_else(|| {
            TakeError::Invalid {
                path: self.path.clone(),
                message: format!(
                    "its {} frames cannot be played as {to} frames",
                    self.profile
                ),
            }
        })?;
        for f in &mut self.frames {
            *f = c.convert(f);
        }
        self.profile = to;
        Ok(())
    }
}

#[derive(Debug, thiserror::Error)]
pub enum TakeError {
    #[error("{}: cannot read the motion: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}:{line}: {message}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    #[error("{}: unknown motion format (expected .bvh or a Kinect v2 .csv)", path.display())]
    UnsupportedFormat { path: PathBuf },
    /// Depth frames where skeletons were wanted.
    #[error(
        "{}: depth frames, not skeletons: they play as a performer through a tracker (`[source] \
         kind = \"replay\"`, or `--source replay:FILE` in `run` and `record`), and `rigmap sensor \
         --replay FILE` reads them",
        path.display()
    )]
    DepthNotSkeletons { path: PathBuf },
}

/// The error for a file no motion reader takes: depth files are told apart.
fn unsupported(path: &Path) -> TakeError {
    if crate::depth::FileForm::of(path).is_some() {
        TakeError::DepthNotSkeletons { path: path.into() }
    } else {
        TakeError::UnsupportedFormat { path: path.into() }
    }
}

/// Reads a motion file, choosing the reader by extension: `.bvh` (as kinect-v1 frames),
/// `.csv` (a Kinect v2 capture, kinect-v2 frames) or `.jsonl` (a rigmap recording).
pub fn read_take(path: &Path) -> Result<Take, TakeError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("bvh") => bvh::read(path, bvh::Units::Auto),
        Some("csv") => kinect_csv::read(path),
        Some("jsonl") => recording::read(path).map(|r| r.take()),
        _ => Err(unsupported(path)),
    }
}

/// The profile of a motion file's frames, without reading the frames: BVH is kinect-v1, a
/// Kinect v2 CSV kinect-v2, a recording what its header says.
pub fn take_profile(path: &Path) -> Result<Profile, TakeError> {
    // A depth file is tracked into nite frames.
    if crate::depth::FileForm::of(path).is_some() {
        return Ok(Profile::Nite);
    }
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("bvh") => Ok(Profile::KinectV1),
        Some("csv") => Ok(Profile::KinectV2),
        Some("jsonl") => recording::profile_of(path),
        _ => Err(unsupported(path)),
    }
}

/// `[source]`, validated. Without a `[source]` table, the demo performer.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum SourceSettings {
    #[default]
    Demo,
    Replay(ReplaySettings),
    Osc(OscSettings),
    Kinect(KinectSettings),
}

impl SourceSettings {
    /// `demo`, `replay`, `osc` or `kinect`, as `[source] kind` says.
    pub fn kind(&self) -> &'static str {
        match self {
            SourceSettings::Demo => "demo",
            SourceSettings::Replay(_) => "replay",
            SourceSettings::Osc(o) if o.format == osc_in::Format::Vmc => "vmc",
            SourceSettings::Osc(_) => "osc",
            SourceSettings::Kinect(_) => "kinect",
        }
    }

    /// The settings in the TOML's own words, for `rigmap check`:
    /// `kind = "osc", bind = "0.0.0.0:7110", format = "osceleton", ...`.
    pub fn describe(&self) -> String {
        match self {
            SourceSettings::Demo => "kind = \"demo\"".into(),
            SourceSettings::Replay(r) => format!(
                "kind = \"replay\", file = {:?}, speed = {}, loop = {}{}",
                r.file.display().to_string(),
                r.speed,
                r.looping,
                // A depth file's tracking, as a Kinect source's.
                if crate::depth::FileForm::of(&r.file).is_some() {
                    format!(
                        ", tracker = \"{}\", tracker_resolution = \"{}\", follow = {}, mirror = {}",
                        r.tracker.unwrap_or(Tracker::Rigmap).name(),
                        if r.half { "half" } else { "full" },
                        r.follow.as_toml(),
                        r.mirror
                    )
                } else {
                    String::new()
                }
            ),
            SourceSettings::Osc(o) => {
                let (format, extra) = match o.format {
                    osc_in::Format::OsCeleton { coordinates } => (
                        "osceleton",
                        format!(", coordinates = \"{}\"", coordinates.name()),
                    ),
                    osc_in::Format::NiMate { metres_per_unit } => {
                        ("nimate", format!(", scale = {metres_per_unit}"))
                    }
                    osc_in::Format::KinectV2 => ("kinectv2", String::new()),
                    osc_in::Format::Vmc => ("vmc", String::new()),
                };
                let kind = self.kind();
                let format = if kind == "vmc" {
                    String::new()
                } else {
                    format!(", format = \"{format}\"{extra}")
                };
                format!(
                    "kind = \"{kind}\", bind = \"{}\"{format}, follow = {}, mirror = {}, lost_after_ms = {}, allow = [{}]",
                    o.bind,
                    o.follow.as_toml(),
                    o.mirror,
                    (o.lost_after_s * 1000.0).round(),
                    o.allow
                        .as_ref()
                        .map_or_else(|| "the loopback".to_string(), |a| a.to_string())
                )
            }
            SourceSettings::Kinect(k) => format!(
                "kind = \"kinect\", driver = \"{}\", tracker = \"{}\"{}, device = {}, follow = {}, mirror = {}{}, orientations = {}",
                k.driver.name(),
                k.own_tracker().map_or("nite", Tracker::name),
                match (k.own_tracker(), k.half) {
                    (None, _) => format!(", nite = {:?}", k.nite.display().to_string()),
                    (Some(_), half) => format!(
                        ", tracker_resolution = \"{}\"",
                        if half { "half" } else { "full" }
                    ),
                },
                k.device
                    .as_ref()
                    .map_or("the first found".to_string(), |d| format!("{d:?}")),
                k.follow.as_toml(),
                k.mirror,
                k.tilt_deg
                    .map(|t| format!(", tilt_deg = {t}"))
                    .unwrap_or_default(),
                k.orientations
            ),
        }
    }

    /// The profile its frames have. A replay's comes from its file.
    pub fn profile(&self) -> Option<Profile> {
        match self {
            SourceSettings::Demo => Some(Profile::KinectV1),
            SourceSettings::Replay(_) => None,
            SourceSettings::Osc(o) => Some(o.format.profile()),
            SourceSettings::Kinect(_) => Some(Profile::Nite),
        }
    }
}

/// `[source] kind = "kinect"`: OpenNI2 for the sensor, NiTE2 for the skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct KinectSettings {
    /// Where `libNiTE2.so` is; NiTE also needs its `NiTE2/` data folder beside the working
    /// directory.
    pub nite: PathBuf,
    /// Which library reads the sensor's depth.
    pub driver: crate::depth::Driver,
    /// Which tracker turns depth into skeletons; `None` for the driver's own choice (NiTE2 on
    /// OpenNI2, rigmap's extrema tracker on libfreenect).
    pub tracker: Option<Tracker>,
    /// OpenNI2: a device URI or an `.oni` recording; libfreenect: the Kinect's number.
    /// `None` for the first device found.
    pub device: Option<String>,
    pub follow: Follow,
    pub mirror: bool,
    /// Kinect v1 motor tilt, −31..31 degrees; `None` leaves it.
    pub tilt_deg: Option<f64>,
    /// Pass NiTE's joint orientations on (positions only, by default).
    pub orientations: bool,
    /// rigmap's tracker works on frames 640 columns wide or wider at half their size
    /// (`tracker_resolution = "half"`, [`crate::track::halve`]).
    pub half: bool,
}

impl Default for KinectSettings {
    fn default() -> KinectSettings {
        KinectSettings {
            nite: PathBuf::from("libNiTE2.so"),
            driver: crate::depth::Driver::OpenNi2,
            tracker: None,
            device: None,
            follow: Follow::First,
            mirror: false,
            tilt_deg: None,
            orientations: false,
            half: false,
        }
    }
}

impl KinectSettings {
    /// The rigmap tracker this source runs: the one named, rigmap's own by default; `None`
    /// for NiTE2.
    pub fn own_tracker(&self) -> Option<Tracker> {
        let t = self.tracker.unwrap_or(Tracker::Rigmap);
        (t != Tracker::Nite).then_some(t)
    }
}

/// What turns a depth sensor's frames into skeletons.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tracker {
    /// NiTE2 (proprietary, where the user has it), on an OpenNI2 device.
    Nite,
    /// rigmap's own tracker, the default (today the geodesic-extrema one), on any depth source.
    Rigmap,
    /// rigmap's geodesic-extrema tracker ([`crate::track::extrema`]), on any depth source.
    Extrema,
    /// The trivial tracker ([`crate::track::baseline`]), on any depth source.
    Baseline,
}

impl Tracker {
    pub fn name(self) -> &'static str {
        match self {
            Tracker::Nite => "nite",
            Tracker::Rigmap => "rigmap",
            Tracker::Extrema => "extrema",
            Tracker::Baseline => "baseline",
        }
    }

    /// One of rigmap's own trackers, tracking frames 640 columns wide or wider at half their
    /// size where `half` ([`crate::track::halve`]); `None` for NiTE2, which is not one.
    pub fn open(self, half: bool) -> Option<Box<dyn crate::track::Tracker>> {
        match self {
            Tracker::Nite => None,
            other => crate::track::by_name(other.name()),
        }
        .map(|t| crate::track::halve::halved_if(half, t))
    }
}

/// NiTE2 finds its data in a `NiTE2/` folder in the working directory.
pub fn kinect_data_folder_present() -> bool {
    Path::new("NiTE2").is_dir()
}

/// Opens the source the settings name.
pub fn open(settings: &SourceSettings) -> Result<Box<dyn Source>, SourceError> {
    let depth_error = |name: &str| {
        let name = name.to_string();
        move |e: crate::depth::DepthError| SourceError::Open {
            source_name: name,
            message: e.to_string(),
        }
    };
    Ok(match settings {
        SourceSettings::Demo => Box::new(demo::DemoSource::new()),
        SourceSettings::Replay(r) if crate::depth::FileForm::of(&r.file).is_some() => {
            let playback = crate::depth::Playback {
                speed: r.speed,
                looping: r.looping,
            };
            let depth =
                crate::depth::open_file(&r.file, playback).map_err(depth_error("replay"))?;
            let tracker = r.tracker.unwrap_or(Tracker::Rigmap);
            let Some(t) = tracker.open(r.half) else {
                return Err(SourceError::Open {
                    source_name: "replay".into(),
                    message: "NiTE2 tracks OpenNI2 devices only: a depth file takes tracker = \"rigmap\", \"extrema\" or \"baseline\"".into(),
                });
            };
            Box::new(tracked::TrackedSource::new(depth, t, r.follow, r.mirror))
        }
        SourceSettings::Replay(r) => Box::new(replay::ReplaySource::open(r)?),
        SourceSettings::Osc(o) => Box::new(osc_in::OscSource::open(o.clone())?),
        SourceSettings::Kinect(k) if k.own_tracker().is_some() => {
            let t = k
                .own_tracker()
                .and_then(|t| t.open(k.half))
                .expect("one of rigmap's");
            let depth =
                crate::depth::open_sensor(k.driver, k.device.as_deref(), Default::default())
                    .map_err(depth_error("kinect"))?;
            Box::new(tracked::TrackedSource::new(depth, t, k.follow, k.mirror))
        }
        SourceSettings::Kinect(k) => open_kinect(k)?,
    })
}

#[cfg(feature = "kinect")]
fn open_kinect(k: &KinectSettings) -> Result<Box<dyn Source>, SourceError> {
    Ok(Box::new(kinect::KinectSource::open(k)?))
}

#[cfg(not(feature = "kinect"))]
fn open_kinect(_: &KinectSettings) -> Result<Box<dyn Source>, SourceError> {
    Err(SourceError::Open {
        source_name: "kinect".into(),
        message: "this rigmap was built without the `kinect` feature: install libopenni2-dev and \
                  build with `OPENNI2_REDIST=/usr/lib/$(uname -m)-linux-gnu cargo build --release --features kinect`"
            .into(),
    })
}

/// What a source says. Frames travel by value, not boxed, so that handing one on never
/// allocates.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The followed performer's skeleton.
    Frame(SkeletonFrame),
    /// A performer is now followed.
    UserFound(u32),
    /// The followed performer is gone.
    UserLost(u32),
    /// The followed performer is still kept but has not been seen for a moment (hidden behind
    /// something, or stepped out of view), as NiTE2's "out of view"; frames stop until they
    /// are seen again, or lost.
    UserOutOfView(u32),
    /// The followed performer, out of view, is seen again, under the same id.
    UserInView(u32),
    /// The device went away (unplugged); the source will not deliver until reopened.
    DeviceLost(String),
}

#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    #[error("{source_name}: {message}")]
    Open {
        source_name: String,
        message: String,
    },
    #[error(transparent)]
    Take(#[from] TakeError),
    /// The source has nothing more to give (a replay played to its end).
    #[error("{0}: finished")]
    Finished(String),
}

/// A performer source. `next` waits up to `timeout` for something to say and returns `None`
/// when nothing came; sources keep only the newest frame, so a slow reader is never behind.
pub trait Source: Send {
    /// The skeleton profile of its frames.
    fn profile(&self) -> Profile;
    /// For logs and status lines: `demo`, `osc 127.0.0.1:7110`, ...
    fn name(&self) -> String;
    fn next(&mut self, timeout: Duration) -> Result<Option<Event>, SourceError>;
    /// A depth source's last frame and its users, for the live view (see
    /// [`tracked::DepthView`]); `false` for sources of skeletons.
    fn depth_view(&self, _view: &mut tracked::DepthView) -> bool {
        false
    }
    /// Show the service's state on the device, where it has a display (the Kinect's LED).
    fn indicate(&mut self, _state: Indicator) {}
}

/// What a device's indicator shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Indicator {
    /// Running, no performer tracked.
    Searching,
    Tracking,
    /// The source failed.
    Error,
}
