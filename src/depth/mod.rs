//! Depth frames: what a depth sensor sees, in millimetres, from a live driver or a file.
//!
//! A [`DepthSource`] fills a caller's [`DepthFrame`] (so a reader that keeps its frame
//! allocates nothing per frame) and says what it is in a [`DepthInfo`]: the sensor's name, the
//! image size, the intrinsics that turn a pixel and its depth into a point. Trackers consume
//! depth sources; this module does not track anything.
//!
//! Sources: OpenNI2 devices and `.oni` recordings ([`openni`], feature `kinect`), libfreenect
//! and its fakenect replays ([`freenect`]), rigmap's own depth recordings ([`rdepth`]), fakenect
//! dumps read directly ([`fakenect`]), organized PCD point clouds ([`pcd`]) and 16-bit PNG
//! sequences ([`png_seq`]). [`open`] picks the reader by what a path is; [`paced`] plays files
//! at their own rate, once or looping.
//!
//! # Sensor space
//!
//! Millimetres from the sensor's optical centre, right-handed: +Z away from the sensor, +Y up,
//! +X the sensor's left (as the Kinect SDK and NiTE give joints, so a point becomes performer
//! space by half a revolution about +Y, `(x, y, z) → (−x, y, −z) / 1000`). A pixel's column
//! `u` grows to the image's right and its row `v` downward. In an image as the camera sees the
//! scene (libfreenect's, OpenNI2's with mirroring off, PCL's clouds), the image's right is the
//! sensor's right, −X; in a mirrored image it is +X. [`DepthInfo::point`] and
//! [`DepthInfo::pixel`] go between the two.

pub mod fakenect;
pub mod freenect;
#[cfg(feature = "kinect")]
pub mod openni;
pub mod paced;
pub mod pcd;
pub mod picture;
pub mod png_seq;
pub mod rdepth;

use std::path::{Path, PathBuf};
use std::time::Duration;

use nalgebra::Point3;

/// A pinhole camera: focal lengths and principal point, in pixels.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

/// The Kinect v1 depth camera's focal length at 640×480: its zero-plane distance over its
/// pixel size (120 mm / 0.1042 mm at 1280 columns, libfreenect's calibration).
pub const KINECT_V1_FOCAL_PX: f64 = 575.8;

impl Intrinsics {
    /// A Kinect v1's depth camera at `width`×`height` (640×480 or a scaled mode).
    pub fn kinect_v1(width: u16, height: u16) -> Intrinsics {
        let scale = f64::from(width) / 640.0;
        Intrinsics {
            fx: KINECT_V1_FOCAL_PX * scale,
            fy: KINECT_V1_FOCAL_PX * scale,
            cx: (f64::from(width) - 1.0) / 2.0,
            cy: (f64::from(height) - 1.0) / 2.0,
        }
    }

    /// From fields of view (radians), as OpenNI2 reports them.
    pub fn from_fov(width: u16, height: u16, horizontal: f64, vertical: f64) -> Intrinsics {
        Intrinsics {
            fx: f64::from(width) / 2.0 / (horizontal / 2.0).tan(),
            fy: f64::from(height) / 2.0 / (vertical / 2.0).tan(),
            cx: (f64::from(width) - 1.0) / 2.0,
            cy: (f64::from(height) - 1.0) / 2.0,
        }
    }

    /// The point (sensor space, mm) seen at pixel (`u`, `v`) with depth `z_mm`, in an image
    /// that is `mirrored` or not.
    pub fn unproject(&self, u: f64, v: f64, z_mm: f64, mirrored: bool) -> Point3<f64> {
        let right = (u - self.cx) * z_mm / self.fx;
        Point3::new(
            if mirrored { right } else { -right },
            (self.cy - v) * z_mm / self.fy,
            z_mm,
        )
    }

    /// The pixel (`u`, `v`) a point (sensor space, mm) falls on; `None` behind the sensor.
    pub fn project(&self, p: &Point3<f64>, mirrored: bool) -> Option<(f64, f64)> {
        let right = if mirrored { p.x } else { -p.x };
        (p.z > 0.0).then(|| {
            (
                self.cx + right * self.fx / p.z,
                self.cy - p.y * self.fy / p.z,
            )
        })
    }
}

/// What a depth source is.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DepthInfo {
    /// The sensor or file, for people: `"Microsoft Kinect (freenect)"`, `"take.rdepth"`.
    pub sensor: String,
    pub width: u16,
    pub height: u16,
    pub intrinsics: Intrinsics,
    /// The image is mirrored left to right (as a mirror shows the performer); pixels are
    /// unprojected as they are, so a mirrored source's +X is the performer's left.
    pub mirrored: bool,
    /// The nominal frame rate.
    pub rate_hz: f64,
}

impl DepthInfo {
    /// The point (sensor space, mm) seen at pixel (`u`, `v`) with depth `z_mm`.
    pub fn point(&self, u: f64, v: f64, z_mm: f64) -> Point3<f64> {
        self.intrinsics.unproject(u, v, z_mm, self.mirrored)
    }

    /// The pixel a point (sensor space, mm) falls on; `None` behind the sensor.
    pub fn pixel(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        self.intrinsics.project(p, self.mirrored)
    }
}

/// One depth image: millimetres per pixel, row by row from the top left, 0 where the sensor
/// saw nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthFrame {
    pub width: u16,
    pub height: u16,
    /// Seconds since the source's first frame (a recording's own clock).
    pub time_s: f64,
    /// Counts frames from 0 in the order the source delivered them.
    pub seq: u64,
    pub depth_mm: Vec<u16>,
}

impl DepthFrame {
    /// A frame of `width`×`height` pixels with no depth.
    pub fn new(width: u16, height: u16) -> DepthFrame {
        DepthFrame {
            width,
            height,
            time_s: 0.0,
            seq: 0,
            depth_mm: vec![0; usize::from(width) * usize::from(height)],
        }
    }

    /// Makes the frame `width`×`height`, reusing its buffer when it is already that size.
    pub fn resize(&mut self, width: u16, height: u16) {
        self.width = width;
        self.height = height;
        self.depth_mm
            .resize(usize::from(width) * usize::from(height), 0);
    }

    /// The depth at column `u`, row `v`; 0 outside the image.
    pub fn at(&self, u: usize, v: usize) -> u16 {
        if u < usize::from(self.width) && v < usize::from(self.height) {
            self.depth_mm[v * usize::from(self.width) + u]
        } else {
            0
        }
    }

    /// The share of pixels with a depth.
    pub fn valid_fraction(&self) -> f64 {
        if self.depth_mm.is_empty() {
            return 0.0;
        }
        self.depth_mm.iter().filter(|&&d| d > 0).count() as f64 / self.depth_mm.len() as f64
    }
}

/// What [`DepthSource::read`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Read {
    /// The frame holds a new image.
    Frame,
    /// No frame came within the timeout; try again.
    Waiting,
    /// A file played to its end (and does not loop).
    Ended,
}

/// Why depth could not be had.
#[derive(Debug, thiserror::Error)]
pub enum DepthError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A file that is not what its form says: `why` names the field or byte.
    #[error("{}: {why}", path.display())]
    Format { path: PathBuf, why: String },
    /// A driver library that is missing, or refused.
    #[error("{driver}: {why}")]
    Driver { driver: &'static str, why: String },
    /// A sensor that stopped delivering (unplugged).
    #[error("{sensor}: {why}")]
    Lost { sensor: String, why: String },
}

impl DepthError {
    pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DepthError + '_ {
        move |source| DepthError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn format(path: &Path, why: impl Into<String>) -> DepthError {
        DepthError::Format {
            path: path.to_path_buf(),
            why: why.into(),
        }
    }
}

/// A live sensor or a file that delivers depth frames.
pub trait DepthSource: Send {
    fn info(&self) -> &DepthInfo;

    /// Waits at most `timeout` for the next frame and writes it into `frame` (resized to the
    /// source's size).
    fn read(&mut self, frame: &mut DepthFrame, timeout: Duration) -> Result<Read, DepthError>;
}

/// Which library reads a live sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Driver {
    #[default]
    OpenNi2,
    Freenect,
}

impl Driver {
    pub fn name(self) -> &'static str {
        match self {
            Driver::OpenNi2 => "openni2",
            Driver::Freenect => "freenect",
        }
    }
}

/// How a depth file is played.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Playback {
    /// 1.0 at the recorded rate; 0 as fast as it can be read.
    pub speed: f64,
    pub looping: bool,
}

impl Default for Playback {
    fn default() -> Playback {
        Playback {
            speed: 1.0,
            looping: false,
        }
    }
}

/// The forms of depth file rigmap reads, told by what the path is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileForm {
    /// rigmap's own recording (`.rdepth`).
    Rdepth,
    /// A folder libfreenect's `record` wrote (it holds `INDEX.txt`).
    Fakenect,
    /// An organized PCD point cloud: one frame.
    Pcd,
    /// A folder of 16-bit PNG images, or one PNG.
    Png,
    /// An OpenNI2 recording, played through OpenNI2's file driver.
    Oni,
}

impl FileForm {
    /// The form of `path`, by its extension or, for a folder, by what it holds.
    pub fn of(path: &Path) -> Option<FileForm> {
        if path.is_dir() {
            if path.join("INDEX.txt").is_file() {
                return Some(FileForm::Fakenect);
            }
            return png_seq::frames_in(path)
                .ok()
                .filter(|f| !f.is_empty())
                .map(|_| FileForm::Png);
        }
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "rdepth" => Some(FileForm::Rdepth),
            "pcd" => Some(FileForm::Pcd),
            "png" => Some(FileForm::Png),
            "oni" => Some(FileForm::Oni),
            _ => None,
        }
    }
}

/// Opens a depth file of any form rigmap reads, played as `playback` says.
pub fn open_file(path: &Path, playback: Playback) -> Result<Box<dyn DepthSource>, DepthError> {
    let form = FileForm::of(path).ok_or_else(|| {
        if !path.exists() {
            DepthError::Io {
                path: path.to_path_buf(),
                source: std::io::Error::from(std::io::ErrorKind::NotFound),
            }
        } else {
            DepthError::format(
                path,
                "not a depth file rigmap reads: expected a .rdepth recording, a fakenect folder \
                 (with INDEX.txt), a .pcd point cloud, a .png or a folder of 16-bit PNGs, or an \
                 .oni recording",
            )
        }
    })?;
    Ok(match form {
        FileForm::Rdepth => Box::new(paced::Paced::new(rdepth::Reader::open(path)?, playback)),
        FileForm::Fakenect => Box::new(paced::Paced::new(fakenect::Dump::open(path)?, playback)),
        FileForm::Pcd => Box::new(paced::Paced::new(pcd::Cloud::open(path)?, playback)),
        FileForm::Png => Box::new(paced::Paced::new(png_seq::Sequence::open(path)?, playback)),
        FileForm::Oni => open_oni(path, playback)?,
    })
}

/// Opens the depth sensor (or the `.oni` recording) the settings name, with their driver.
pub fn open_sensor(
    driver: Driver,
    device: Option<&str>,
    playback: Playback,
) -> Result<Box<dyn DepthSource>, DepthError> {
    match driver {
        Driver::Freenect => {
            let index = match device {
                None => 0,
                Some(d) => d.parse().map_err(|_| DepthError::Driver {
                    driver: "freenect",
                    why: format!("device {d:?}: libfreenect numbers its Kinects (0 for the first)"),
                })?,
            };
            Ok(Box::new(freenect::FreenectDepth::open(index)?))
        }
        Driver::OpenNi2 => match device {
            Some(d) if d.to_ascii_lowercase().ends_with(".oni") => open_oni(Path::new(d), playback),
            _ => open_openni(device),
        },
    }
}

#[cfg(feature = "kinect")]
fn open_openni(device: Option<&str>) -> Result<Box<dyn DepthSource>, DepthError> {
    Ok(Box::new(openni::OpenNiDepth::open(device)?))
}

#[cfg(not(feature = "kinect"))]
fn open_openni(_: Option<&str>) -> Result<Box<dyn DepthSource>, DepthError> {
    Err(DepthError::Driver {
        driver: "openni2",
        why: "this rigmap was built without the `kinect` feature (OpenNI2): install \
              libopenni2-dev and build with `--features kinect`, or use driver = \"freenect\""
            .into(),
    })
}

#[cfg(feature = "kinect")]
fn open_oni(path: &Path, playback: Playback) -> Result<Box<dyn DepthSource>, DepthError> {
    Ok(Box::new(openni::OpenNiDepth::open_file(path, playback)?))
}

#[cfg(not(feature = "kinect"))]
fn open_oni(path: &Path, _: Playback) -> Result<Box<dyn DepthSource>, DepthError> {
    Err(DepthError::format(
        path,
        "an OpenNI2 recording plays through OpenNI2: this rigmap was built without the `kinect` \
         feature",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pixel_unprojects_and_projects_back() {
        let k = Intrinsics::kinect_v1(640, 480);
        // Left of the image's centre, as the camera sees it: the sensor's right, −X.
        let p = k.unproject(100.0, 400.0, 2500.0, false);
        assert!(
            p.x > 0.0 && p.y < 0.0,
            "the sensor's left and below the centre: {p}"
        );
        let (u, v) = k.project(&p, false).unwrap();
        assert!((u - 100.0).abs() < 1e-9 && (v - 400.0).abs() < 1e-9);
        let m = k.unproject(100.0, 400.0, 2500.0, true);
        assert_eq!((m.x, m.y), (-p.x, p.y), "a mirror exchanges left and right");
        assert!(k.project(&Point3::new(0.0, 0.0, -1.0), false).is_none());
        // The Kinect v1 sees about 58° across.
        let fov = 2.0 * (320.0 / k.fx).atan();
        assert!(
            (fov.to_degrees() - 58.1).abs() < 0.5,
            "{}",
            fov.to_degrees()
        );
        let q = Intrinsics::kinect_v1(320, 240);
        assert!((q.fx - 287.9).abs() < 1e-9);
    }

    #[test]
    fn fields_of_view_give_the_same_camera() {
        let k = Intrinsics::kinect_v1(640, 480);
        let h = 2.0 * (320.0 / k.fx).atan();
        let v = 2.0 * (240.0 / k.fy).atan();
        let f = Intrinsics::from_fov(640, 480, h, v);
        assert!((f.fx - k.fx).abs() < 1e-9 && (f.fy - k.fy).abs() < 1e-9);
    }
}
