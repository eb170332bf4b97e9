//! libfreenect's recorded dumps (what `fakenect-record` writes), read directly: no library.
//!
//! A dump is a folder: `INDEX.txt` lists its files in recorded order; depth frames are
//! `d-<unix time>-<Kinect timestamp>.pgm`, a PGM header (`P5 640 480 65535`) and then 640×480
//! raw 11-bit disparities in the recording machine's byte order (little-endian on every
//! machine rigmap runs on, whatever PGM's own rule), 2047 where there is no depth;
//! `device.json` holds the sensor's zero-plane calibration, which turns them into millimetres
//! ([`ZeroPlane`]). Without a `device.json`, libfreenect's default calibration is used. RGB and
//! accelerometer files are skipped. Frames are timed by the unix time in their names.

use std::path::{Path, PathBuf};

use super::freenect::ZeroPlane;
use super::paced::Frames;
use super::{DepthError, DepthFrame, DepthInfo};

pub struct Dump {
    dir: PathBuf,
    /// Depth frames: (file, unix time).
    frames: Vec<(PathBuf, f64)>,
    at: usize,
    table: Box<[u16; 2048]>,
    info: DepthInfo,
    bytes: Vec<u8>,
}

/// The unix time in a fakenect file name, `d-1513096835.219278-2320228015.pgm`.
fn time_of(name: &str) -> Option<f64> {
    name.strip_prefix("d-")?.split('-').next()?.parse().ok()
}

impl Dump {
    pub fn open(dir: &Path) -> Result<Dump, DepthError> {
        let index = dir.join("INDEX.txt");
        let text = std::fs::read_to_string(&index).map_err(DepthError::io(&index))?;
        let mut frames = Vec::new();
        for (k, line) in text.lines().enumerate() {
            let name = line.trim();
            if !name.starts_with("d-") {
                continue;
            }
            let t = time_of(name).ok_or_else(|| {
                DepthError::format(
                    &index,
                    format!(
                        "line {}: {name:?} is not d-<unix time>-<timestamp>.pgm",
                        k + 1
                    ),
                )
            })?;
            frames.push((dir.join(name), t));
        }
        if frames.is_empty() {
            return Err(DepthError::format(
                &index,
                "lists no depth frames (d-*.pgm)",
            ));
        }
        let device = dir.join("device.json");
        let plane = if device.exists() {
            ZeroPlane::from_device_json(&device)?
        } else {
            ZeroPlane::default()
        };
        let rate_hz = super::paced::rate_of(frames.iter().map(|f| f.1));
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| dir.display().to_string());
        Ok(Dump {
            dir: dir.to_path_buf(),
            frames,
            at: 0,
            table: plane.table(),
            info: DepthInfo {
                sensor: format!("fakenect dump {name}"),
                width: 640,
                height: 480,
                intrinsics: plane.intrinsics(),
                mirrored: false,
                rate_hz,
            },
            bytes: Vec::with_capacity(640 * 480 * 2 + 64),
        })
    }

    /// The number of depth frames in the dump.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The dump's folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

/// The header of a binary PGM: width, height, maxval, and where the pixels start.
pub fn pgm_header(bytes: &[u8]) -> Option<(usize, usize, u32, usize)> {
    let mut fields = Vec::with_capacity(4);
    let mut i = 0;
    while fields.len() < 4 {
        while i < bytes.len() && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        if bytes.get(i) == Some(&b'#') {
            while i < bytes.len() && bytes[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        let start = i;
        while i < bytes.len() && !bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        if start == i {
            return None;
        }
        fields.push(std::str::from_utf8(&bytes[start..i]).ok()?);
    }
    if fields[0] != "P5" {
        return None;
    }
    // One whitespace byte ends the header.
    Some((
        fields[1].parse().ok()?,
        fields[2].parse().ok()?,
        fields[3].parse().ok()?,
        i + 1,
    ))
}

impl Frames for Dump {
    fn info(&self) -> &DepthInfo {
        &self.info
    }

    fn next_frame(&mut self, frame: &mut DepthFrame) -> Result<bool, DepthError> {
        let Some((path, t)) = self.frames.get(self.at) else {
            return Ok(false);
        };
        use std::io::Read as _;
        self.bytes.clear();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_end(&mut self.bytes))
            .map_err(DepthError::io(path))?;
        let (w, h, max, start) = pgm_header(&self.bytes)
            .ok_or_else(|| DepthError::format(path, "not a binary PGM (P5) depth frame"))?;
        if (w, h) != (640, 480) || max < 2047 {
            return Err(DepthError::format(
                path,
                format!("a {w}×{h} frame of maxval {max}: fakenect depth is 640×480, 16-bit"),
            ));
        }
        let body = &self.bytes[start.min(self.bytes.len())..];
        if body.len() < w * h * 2 {
            return Err(DepthError::format(
                path,
                format!("{} bytes of pixels, expected {}", body.len(), w * h * 2),
            ));
        }
        frame.resize(640, 480);
        for (mm, px) in frame.depth_mm.iter_mut().zip(body.chunks_exact(2)) {
            let raw = u16::from_le_bytes([px[0], px[1]]);
            *mm = self.table[usize::from(raw.min(2047))];
        }
        frame.time_s = *t;
        frame.seq = self.at as u64;
        self.at += 1;
        Ok(true)
    }

    fn rewind(&mut self) -> Result<(), DepthError> {
        self.at = 0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pgm_header_is_read_with_comments() {
        assert_eq!(
            pgm_header(b"P5 640 480 65535\n\x01\x02"),
            Some((640, 480, 65535, 17))
        );
        assert_eq!(
            pgm_header(b"P5\n# made by hand\n4 2\n2047\nxx"),
            Some((4, 2, 2047, 27))
        );
        assert_eq!(pgm_header(b"P6 1 1 255\n"), None);
        assert_eq!(pgm_header(b"P5 1"), None);
    }

    #[test]
    fn times_come_from_file_names() {
        assert_eq!(
            time_of("d-1513096835.219278-2320228015.pgm"),
            Some(1513096835.219278)
        );
        assert_eq!(time_of("a-1513096835.2-1.dump"), None);
    }
}
