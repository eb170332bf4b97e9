//! Depth frames as pictures people can read: near is warm, far is cool, no depth is black.
//!
//! The colour runs over a fixed 0.5–4.5 m (the Kinect v1's working range), so two pictures of
//! one scene compare at a glance; a label plane (a synthetic take's users, or a tracker's)
//! tints each user's pixels with a colour of its own.

use std::path::Path;

use super::{DepthError, DepthFrame};

pub const NEAR_MM: f64 = 500.0;
pub const FAR_MM: f64 = 4500.0;

/// Colours for users 1, 2, ...: distinct, and readable over the depth ramp.
const USERS: [[u8; 3]; 6] = [
    [255, 60, 200],
    [60, 255, 90],
    [255, 255, 60],
    [60, 200, 255],
    [255, 140, 0],
    [180, 120, 255],
];

/// A depth's colour: red at `NEAR_MM`, through yellow and green, to blue at `FAR_MM`.
pub fn ramp(mm: u16) -> [u8; 3] {
    if mm == 0 {
        return [0, 0, 0];
    }
    let t = ((f64::from(mm) - NEAR_MM) / (FAR_MM - NEAR_MM)).clamp(0.0, 1.0);
    // Hue from 0° (red) to 240° (blue), full saturation, a little darker far away.
    let h = t * 4.0;
    let (r, g, b) = match h as u32 {
        0 => (1.0, h, 0.0),
        1 => (2.0 - h, 1.0, 0.0),
        2 => (0.0, 1.0, h - 2.0),
        _ => (0.0, (4.0 - h).max(0.0), 1.0),
    };
    let v = 1.0 - 0.4 * t;
    [
        (r * v * 255.0) as u8,
        (g * v * 255.0) as u8,
        (b * v * 255.0) as u8,
    ]
}

/// The frame as RGB bytes, users of `labels` (one byte per pixel, 0 for nobody) tinted.
pub fn rgb(frame: &DepthFrame, labels: Option<&[u8]>) -> Vec<u8> {
    let mut out = Vec::with_capacity(frame.depth_mm.len() * 3);
    for (i, &d) in frame.depth_mm.iter().enumerate() {
        let mut c = ramp(d);
        if let Some(user) = labels.and_then(|l| l.get(i)).filter(|&&u| u > 0) {
            let tint = USERS[usize::from(user - 1) % USERS.len()];
            for k in 0..3 {
                c[k] = ((u16::from(c[k]) + 2 * u16::from(tint[k])) / 3) as u8;
            }
        }
        out.extend_from_slice(&c);
    }
    out
}

/// Writes the frame's picture as a PNG.
pub fn write_png(path: &Path, frame: &DepthFrame, labels: Option<&[u8]>) -> Result<(), DepthError> {
    write_rgb(path, frame.width, frame.height, &rgb(frame, labels))
}

/// Writes RGB bytes as a PNG.
pub fn write_rgb(path: &Path, width: u16, height: u16, rgb: &[u8]) -> Result<(), DepthError> {
    let file = std::fs::File::create(path).map_err(DepthError::io(path))?;
    let mut e = png::Encoder::new(
        std::io::BufWriter::new(file),
        u32::from(width),
        u32::from(height),
    );
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    let io = |e: png::EncodingError| DepthError::format(path, format!("writing PNG: {e}"));
    e.write_header()
        .map_err(io)?
        .write_image_data(rgb)
        .map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_is_red_far_is_blue_none_is_black() {
        assert_eq!(ramp(0), [0, 0, 0]);
        assert_eq!(ramp(500), [255, 0, 0]);
        let far = ramp(4500);
        assert!(far[2] > 140 && far[0] == 0 && far[1] == 0, "{far:?}");
        let mid = ramp(2500);
        assert!(mid[1] > 150 && mid[0] < 10, "{mid:?}");
    }
}
