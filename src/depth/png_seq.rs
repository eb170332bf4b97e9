//! 16-bit PNG depth images, one file or a folder of them, as depth frames.
//!
//! Each image is single-channel 16-bit grayscale, one depth per pixel, 0 for none. By default
//! the values are millimetres and the frames come at 30 Hz in file-name order. A folder laid
//! out as the TUM RGB-D benchmark's (a `depth.txt` of `timestamp file` lines beside the images)
//! is read as that benchmark defines it: its timestamps, and 5000 units per metre. The
//! intrinsics are the Kinect v1's, the camera these sequences mostly come from.

use std::io::BufReader;
use std::path::{Path, PathBuf};

use super::paced::Frames;
use super::{DepthError, DepthFrame, DepthInfo, Intrinsics};

/// TUM RGB-D's depth images hold 5000 units per metre.
const TUM_UNITS_PER_M: f64 = 5000.0;

pub struct Sequence {
    info: DepthInfo,
    frames: Vec<(PathBuf, f64)>,
    /// Millimetres per stored unit.
    mm_per_unit: f64,
    at: usize,
    buffer: Vec<u8>,
}

/// The `.png` files in `dir`, sorted by name.
pub fn frames_in(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("png"))
        })
        .collect();
    files.sort();
    Ok(files)
}

/// A 16-bit grayscale PNG's size and big-endian samples.
fn decode(path: &Path, buffer: &mut Vec<u8>) -> Result<(u16, u16), DepthError> {
    let file = std::fs::File::open(path).map_err(DepthError::io(path))?;
    let mut reader = png::Decoder::new(BufReader::new(file))
        .read_info()
        .map_err(|e| DepthError::format(path, format!("not a PNG image: {e}")))?;
    let info = reader.info();
    let (w, h) = (info.width, info.height);
    if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Sixteen {
        return Err(DepthError::format(
            path,
            format!(
                "a {:?} {:?}-bit image: depth images are single-channel 16-bit",
                info.color_type, info.bit_depth
            ),
        ));
    }
    if w == 0 || h == 0 || w > 4096 || h > 4096 {
        return Err(DepthError::format(path, format!("a {w}×{h} image")));
    }
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| DepthError::format(path, "an image too large to decode"))?;
    buffer.resize(size, 0);
    reader
        .next_frame(buffer)
        .map_err(|e| DepthError::format(path, format!("PNG data: {e}")))?;
    Ok((w as u16, h as u16))
}

impl Sequence {
    /// One PNG, or a folder of them.
    pub fn open(path: &Path) -> Result<Sequence, DepthError> {
        let (frames, mm_per_unit) = if path.is_dir() {
            let tum = path.join("depth.txt");
            if tum.is_file() {
                (tum_index(&tum, path)?, 1000.0 / TUM_UNITS_PER_M)
            } else {
                let files = frames_in(path).map_err(DepthError::io(path))?;
                let timed = files
                    .into_iter()
                    .enumerate()
                    .map(|(k, f)| (f, k as f64 / 30.0))
                    .collect();
                (timed, 1.0)
            }
        } else {
            (vec![(path.to_path_buf(), 0.0)], 1.0)
        };
        let Some((first, _)) = frames.first() else {
            return Err(DepthError::format(path, "holds no .png depth images"));
        };
        let mut buffer = Vec::new();
        let (width, height) = decode(first, &mut buffer)?;
        let rate_hz = super::paced::rate_of(frames.iter().map(|f| f.1));
        Ok(Sequence {
            info: DepthInfo {
                sensor: format!(
                    "PNG depth {}",
                    path.file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default()
                ),
                width,
                height,
                intrinsics: Intrinsics::kinect_v1(width, height),
                mirrored: false,
                rate_hz,
            },
            frames,
            mm_per_unit,
            at: 0,
            buffer,
        })
    }
}

/// TUM's `depth.txt`: `timestamp depth/file.png` per line, `#` comments.
fn tum_index(index: &Path, dir: &Path) -> Result<Vec<(PathBuf, f64)>, DepthError> {
    let text = std::fs::read_to_string(index).map_err(DepthError::io(index))?;
    let mut frames = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut words = line.split_whitespace();
        let (Some(t), Some(file)) = (words.next(), words.next()) else {
            return Err(DepthError::format(
                index,
                format!("line {}: expected `timestamp file`", k + 1),
            ));
        };
        let t: f64 = t.parse().map_err(|_| {
            DepthError::format(index, format!("line {}: {t:?} is not a timestamp", k + 1))
        })?;
        frames.push((dir.join(file), t));
    }
    Ok(frames)
}

impl Frames for Sequence {
    fn info(&self) -> &DepthInfo {
        &self.info
    }

    fn next_frame(&mut self, frame: &mut DepthFrame) -> Result<bool, DepthError> {
        let Some((path, t)) = self.frames.get(self.at) else {
            return Ok(false);
        };
        let (w, h) = decode(path, &mut self.buffer)?;
        if (w, h) != (self.info.width, self.info.height) {
            return Err(DepthError::format(
                path,
                format!(
                    "a {w}×{h} image in a {}×{} sequence",
                    self.info.width, self.info.height
                ),
            ));
        }
        frame.resize(w, h);
        let scale = self.mm_per_unit;
        for (mm, px) in frame.depth_mm.iter_mut().zip(self.buffer.chunks_exact(2)) {
            let v = u16::from_be_bytes([px[0], px[1]]);
            *mm = if scale == 1.0 {
                v
            } else {
                (f64::from(v) * scale).round().min(f64::from(u16::MAX)) as u16
            };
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

/// Writes `depth` (millimetres) as a 16-bit grayscale PNG.
pub fn write(path: &Path, width: u16, height: u16, depth: &[u16]) -> Result<(), DepthError> {
    let file = std::fs::File::create(path).map_err(DepthError::io(path))?;
    let mut e = png::Encoder::new(
        std::io::BufWriter::new(file),
        u32::from(width),
        u32::from(height),
    );
    e.set_color(png::ColorType::Grayscale);
    e.set_depth(png::BitDepth::Sixteen);
    let bytes: Vec<u8> = depth.iter().flat_map(|d| d.to_be_bytes()).collect();
    let io = |e: png::EncodingError| DepthError::format(path, format!("writing PNG: {e}"));
    e.write_header()
        .map_err(io)?
        .write_image_data(&bytes)
        .map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_of_pngs_plays_in_name_order_and_tum_scales() {
        let tmp = tempfile::Builder::new()
            .prefix("rigmap-png-")
            .tempdir()
            .unwrap();
        let dir = tmp.path();
        for k in [2u16, 0, 1] {
            let depth: Vec<u16> = (0..12).map(|i| 1000 + 100 * k + i).collect();
            write(&dir.join(format!("{k:03}.png")), 4, 3, &depth).unwrap();
        }
        let mut s = Sequence::open(dir).unwrap();
        assert_eq!((s.info().width, s.info().height), (4, 3));
        let mut f = DepthFrame::new(1, 1);
        let mut firsts = Vec::new();
        while s.next_frame(&mut f).unwrap() {
            firsts.push((f.depth_mm[0], f.time_s));
        }
        assert_eq!(
            firsts.iter().map(|x| x.0).collect::<Vec<_>>(),
            [1000, 1100, 1200]
        );
        assert!((firsts[2].1 - 2.0 / 30.0).abs() < 1e-9);
        std::fs::write(
            dir.join("depth.txt"),
            "# depth maps\n# file: x\n100.5 001.png\n100.6 002.png\n",
        )
        .unwrap();
        let mut s = Sequence::open(dir).unwrap();
        assert!(s.next_frame(&mut f).unwrap());
        // 1100 units of a fifth of a millimetre.
        assert_eq!(f.depth_mm[0], 220);
        assert_eq!(f.time_s, 100.5);
        let rgb = dir.join("rgb.png");
        let file = std::fs::File::create(&rgb).unwrap();
        let mut e = png::Encoder::new(file, 1, 1);
        e.set_color(png::ColorType::Rgb);
        e.write_header()
            .unwrap()
            .write_image_data(&[1, 2, 3])
            .unwrap();
        let err = Sequence::open(&rgb).err().unwrap().to_string();
        assert!(err.contains("single-channel 16-bit"), "{err}");
    }
}
