//! Organized PCD point clouds (the Point Cloud Library's format) as one depth frame.
//!
//! An organized cloud is a depth image in disguise: `WIDTH`×`HEIGHT` points in pixel order,
//! NaN where the sensor saw nothing. rigmap reads its `z` (metres, as PCL's OpenNI grabber
//! writes them) into millimetres, from `DATA ascii`, `binary` or `binary_compressed` (LZF, one
//! field after another). The intrinsics are not in the file; they are fitted to the points
//! themselves (`x / z` is linear in the column, `y / z` in the row), so a cloud from any
//! camera unprojects back onto its own points. PCL's frame is the camera's optical frame (+X
//! the image's right, +Y down): rigmap's sensor space has the sensor's left and up, and the
//! image is as the camera saw it (not mirrored).

use std::path::{Path, PathBuf};

use super::paced::Frames;
use super::{DepthError, DepthFrame, DepthInfo, Intrinsics};

pub struct Cloud {
    info: DepthInfo,
    depth_mm: Vec<u16>,
    done: bool,
    path: PathBuf,
}

struct Field {
    name: String,
    size: usize,
    kind: char,
    count: usize,
}

/// A field's value as f64 (only float fields are read as coordinates).
fn float(bytes: &[u8], size: usize) -> f64 {
    match size {
        4 => f64::from(f32::from_le_bytes(bytes[..4].try_into().expect("4 bytes"))),
        8 => f64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")),
        _ => f64::NAN,
    }
}

/// Least squares of `r = a·k + b` over (k, r) pairs.
fn line_fit(pairs: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = pairs.len() as f64;
    if pairs.len() < 2 {
        return None;
    }
    let (sk, sr) = pairs
        .iter()
        .fold((0.0, 0.0), |(a, b), &(k, r)| (a + k, b + r));
    let (mk, mr) = (sk / n, sr / n);
    let (mut skk, mut skr) = (0.0, 0.0);
    for &(k, r) in pairs {
        skk += (k - mk) * (k - mk);
        skr += (k - mk) * (r - mr);
    }
    if skk <= 0.0 {
        return None;
    }
    let a = skr / skk;
    Some((a, mr - a * mk))
}

impl Cloud {
    pub fn open(path: &Path) -> Result<Cloud, DepthError> {
        let bytes = std::fs::read(path).map_err(DepthError::io(path))?;
        let bad = |why: String| DepthError::format(path, why);
        let mut fields: Vec<Field> = Vec::new();
        let (mut width, mut height, mut points) = (0usize, 0usize, None);
        let mut data = None;
        let mut at = 0;
        let (mut sizes, mut kinds, mut counts) = (Vec::new(), Vec::new(), Vec::new());
        while at < bytes.len() {
            let end = bytes[at..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(bytes.len(), |k| at + k);
            let line = String::from_utf8_lossy(&bytes[at..end]).trim().to_string();
            at = end + 1;
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut words = line.split_whitespace();
            let key = words.next().unwrap_or_default().to_ascii_uppercase();
            let rest: Vec<&str> = words.collect();
            let numbers = |what: &str| -> Result<Vec<usize>, DepthError> {
                rest.iter()
                    .map(|w| w.parse::<usize>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| bad(format!("{what} {}: expected whole numbers", rest.join(" "))))
            };
            match key.as_str() {
                "VERSION" | "VIEWPOINT" => {}
                "FIELDS" => {
                    fields = rest
                        .iter()
                        .map(|n| Field {
                            name: n.to_string(),
                            size: 4,
                            kind: 'F',
                            count: 1,
                        })
                        .collect()
                }
                "SIZE" => sizes = numbers("SIZE")?,
                "TYPE" => {
                    kinds = rest
                        .iter()
                        .map(|t| t.chars().next().unwrap_or('?'))
                        .collect()
                }
                "COUNT" => counts = numbers("COUNT")?,
                "WIDTH" => width = numbers("WIDTH")?.first().copied().unwrap_or(0),
                "HEIGHT" => height = numbers("HEIGHT")?.first().copied().unwrap_or(0),
                "POINTS" => points = numbers("POINTS")?.first().copied(),
                "DATA" => {
                    data = Some(
                        rest.first()
                            .map(|s| s.to_ascii_lowercase())
                            .unwrap_or_default(),
                    );
                    break;
                }
                other => return Err(bad(format!("unknown header line {other:?}"))),
            }
        }
        let data = data.ok_or_else(|| bad("no DATA line: not a PCD file".into()))?;
        for (k, f) in fields.iter_mut().enumerate() {
            f.size = sizes.get(k).copied().unwrap_or(4);
            f.kind = kinds.get(k).copied().unwrap_or('F');
            f.count = counts.get(k).copied().unwrap_or(1);
        }
        let n = width * height;
        if height <= 1
            || width == 0
            || n > 4096 * 4096
            || width > usize::from(u16::MAX)
            || height > usize::from(u16::MAX)
        {
            return Err(bad(format!(
                "WIDTH {width} HEIGHT {height}: only organized clouds (an image of points, HEIGHT > 1) are depth frames"
            )));
        }
        if points.is_some_and(|p| p != n) {
            return Err(bad(format!(
                "POINTS {} is not WIDTH × HEIGHT = {n}",
                points.unwrap_or(0)
            )));
        }
        let index = |name: &str| fields.iter().position(|f| f.name == name);
        let (Some(ix), Some(iy), Some(iz)) = (index("x"), index("y"), index("z")) else {
            return Err(bad("FIELDS lacks x, y or z".into()));
        };
        for &i in &[ix, iy, iz] {
            if fields[i].kind != 'F' || !(fields[i].size == 4 || fields[i].size == 8) {
                return Err(bad(format!(
                    "field {} is not a 4- or 8-byte float",
                    fields[i].name
                )));
            }
        }
        let body = &bytes[at.min(bytes.len())..];
        let mut xyz = vec![[f64::NAN; 3]; n];
        // A point of more than 1 KiB is no depth camera's (and would overflow the sizes below).
        if fields.iter().any(|f| f.size > 8 || f.count > 128) || fields.len() > 64 {
            return Err(bad(
                "SIZE or COUNT beyond any point cloud's (8 bytes, 128 values a field)".into(),
            ));
        }
        let point_size: usize = fields.iter().map(|f| f.size * f.count).sum();
        match data.as_str() {
            "ascii" => {
                let text = String::from_utf8_lossy(body);
                let columns: Vec<usize> = fields.iter().map(|f| f.count).collect();
                let start_of = |i: usize| columns[..i].iter().sum::<usize>();
                for (k, line) in text
                    .lines()
                    .filter(|l| !l.trim().is_empty())
                    .take(n)
                    .enumerate()
                {
                    let words: Vec<&str> = line.split_whitespace().collect();
                    for (axis, &i) in [ix, iy, iz].iter().enumerate() {
                        xyz[k][axis] = words
                            .get(start_of(i))
                            .and_then(|w| w.parse::<f64>().ok())
                            .unwrap_or(f64::NAN);
                    }
                }
            }
            "binary" => {
                if body.len() < n * point_size {
                    return Err(bad(format!(
                        "{} bytes of points, expected {}",
                        body.len(),
                        n * point_size
                    )));
                }
                let offset = |i: usize| fields[..i].iter().map(|f| f.size * f.count).sum::<usize>();
                for (k, p) in body.chunks_exact(point_size).take(n).enumerate() {
                    for (axis, &i) in [ix, iy, iz].iter().enumerate() {
                        xyz[k][axis] = float(&p[offset(i)..], fields[i].size);
                    }
                }
            }
            "binary_compressed" => {
                if body.len() < 8 {
                    return Err(bad("binary_compressed data without its sizes".into()));
                }
                let packed = u32::from_le_bytes(body[..4].try_into().expect("4 bytes")) as usize;
                let unpacked = u32::from_le_bytes(body[4..8].try_into().expect("4 bytes")) as usize;
                if unpacked != n * point_size || body.len() < 8 + packed {
                    return Err(bad(format!(
                        "binary_compressed sizes {packed} → {unpacked} do not fit {n} points of {point_size} bytes"
                    )));
                }
                let raw = lzf::decompress(&body[8..8 + packed], unpacked)
                    .map_err(|e| bad(format!("LZF data: {e:?}")))?;
                if raw.len() != unpacked {
                    return Err(bad(format!(
                        "LZF gave {} bytes, expected {unpacked}",
                        raw.len()
                    )));
                }
                // One field after another: every point's x, then every point's y, ...
                let start =
                    |i: usize| n * fields[..i].iter().map(|f| f.size * f.count).sum::<usize>();
                for (axis, &i) in [ix, iy, iz].iter().enumerate() {
                    let s = fields[i].size * fields[i].count;
                    let plane = &raw[start(i)..start(i) + n * s];
                    for (k, v) in plane.chunks_exact(s).enumerate() {
                        xyz[k][axis] = float(v, fields[i].size);
                    }
                }
            }
            other => {
                return Err(bad(format!(
                    "DATA {other}: expected ascii, binary or binary_compressed"
                )));
            }
        }
        let mut depth_mm = vec![0u16; n];
        let (mut us, mut vs) = (Vec::new(), Vec::new());
        // A sample of the points is plenty for a fit of two numbers.
        let step = (n / 20_000).max(1);
        for (k, p) in xyz.iter().enumerate() {
            let [x, y, z] = *p;
            if !(z.is_finite() && x.is_finite() && y.is_finite()) || z <= 0.0 {
                continue;
            }
            let mm = (z * 1000.0).round();
            if mm < 1.0 || mm > f64::from(u16::MAX) {
                continue;
            }
            depth_mm[k] = mm as u16;
            let (u, v) = ((k % width) as f64, (k / width) as f64);
            if k % step == 0 {
                us.push((u, x / z));
                vs.push((v, y / z));
            }
        }
        let (w, h) = (width as u16, height as u16);
        let intrinsics = match (line_fit(&us), line_fit(&vs)) {
            (Some((ax, bx)), Some((ay, by))) if ax > 0.0 && ay > 0.0 => Intrinsics {
                fx: 1.0 / ax,
                fy: 1.0 / ay,
                cx: -bx / ax,
                cy: -by / ay,
            },
            _ => Intrinsics::kinect_v1(w, h),
        };
        Ok(Cloud {
            info: DepthInfo {
                sensor: format!(
                    "point cloud {}",
                    path.file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default()
                ),
                width: w,
                height: h,
                intrinsics,
                mirrored: false,
                rate_hz: 30.0,
            },
            depth_mm,
            done: false,
            path: path.to_path_buf(),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Frames for Cloud {
    fn info(&self) -> &DepthInfo {
        &self.info
    }

    fn next_frame(&mut self, frame: &mut DepthFrame) -> Result<bool, DepthError> {
        if self.done {
            return Ok(false);
        }
        frame.resize(self.info.width, self.info.height);
        frame.depth_mm.copy_from_slice(&self.depth_mm);
        frame.time_s = 0.0;
        frame.seq = 0;
        self.done = true;
        Ok(true)
    }

    fn rewind(&mut self) -> Result<(), DepthError> {
        self.done = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An ascii organized cloud of a 4×3 camera with fx = 2, cx = 1.5, fy = 2, cy = 1.
    fn ascii() -> String {
        let mut s = String::from(
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4\nHEIGHT 3\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 12\nDATA ascii\n",
        );
        for v in 0..3 {
            for u in 0..4 {
                if (u, v) == (3, 2) {
                    s.push_str("nan nan nan\n");
                    continue;
                }
                let z = 2.0 + 0.1 * u as f64;
                let x = (u as f64 - 1.5) * z / 2.0;
                let y = (v as f64 - 1.0) * z / 2.0;
                s.push_str(&format!("{x} {y} {z}\n"));
            }
        }
        s
    }

    #[test]
    fn an_ascii_cloud_gives_its_depths_and_its_camera() {
        let tmp = tempfile::Builder::new()
            .prefix("rigmap-pcd-")
            .tempdir()
            .unwrap();
        let dir = tmp.path();
        let path = dir.join("tiny.pcd");
        std::fs::write(&path, ascii()).unwrap();
        let mut c = Cloud::open(&path).unwrap();
        let mut f = DepthFrame::new(1, 1);
        assert!(c.next_frame(&mut f).unwrap());
        assert_eq!((f.width, f.height), (4, 3));
        assert_eq!(f.depth_mm[..4], [2000, 2100, 2200, 2300]);
        assert_eq!(f.depth_mm[11], 0, "NaN is no depth");
        let k = c.info().intrinsics;
        assert!(
            (k.fx - 2.0).abs() < 1e-6 && (k.cx - 1.5).abs() < 1e-6,
            "{k:?}"
        );
        assert!(!c.next_frame(&mut f).unwrap());
        std::fs::write(
            &path,
            "VERSION 0.7\nFIELDS x y z\nWIDTH 12\nHEIGHT 1\nDATA ascii\n",
        )
        .unwrap();
        let e = Cloud::open(&path).err().unwrap().to_string();
        assert!(e.contains("only organized clouds"), "{e}");
    }
}
