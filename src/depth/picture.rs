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

/// Marks a point with a cross of `colour`, `size` pixels from its centre.
pub fn cross(
    rgb: &mut [u8],
    width: u16,
    height: u16,
    (u, v): (f64, f64),
    size: i32,
    colour: [u8; 3],
) {
    let (w, h) = (i32::from(width), i32::from(height));
    let (cu, cv) = (u.round() as i32, v.round() as i32);
    for d in -size..=size {
        for (x, y) in [
            (cu + d, cv),
            (cu, cv + d),
            (cu + d, cv + 1),
            (cu + 1, cv + d),
        ] {
            if (0..w).contains(&x) && (0..h).contains(&y) {
                let i = 3 * (y * w + x) as usize;
                rgb[i..i + 3].copy_from_slice(&colour);
            }
        }
    }
}

/// Draws a line of `colour` from `a` to `b`.
pub fn line(
    rgb: &mut [u8],
    width: u16,
    height: u16,
    a: (f64, f64),
    b: (f64, f64),
    colour: [u8; 3],
) {
    let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).clamp(1, 4096);
    for k in 0..=steps {
        let t = k as f64 / steps as f64;
        let (u, v) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        let (x, y) = (u.round() as i64, v.round() as i64);
        if x >= 0 && y >= 0 && x < i64::from(width) && y < i64::from(height) {
            let i = 3 * (y as usize * usize::from(width) + x as usize);
            rgb[i..i + 3].copy_from_slice(&colour);
        }
    }
}

/// Draws a skeleton (joints of `profile` in sensor millimetres, by name) over a picture.
pub fn skeleton(
    rgb: &mut [u8],
    info: &super::DepthInfo,
    profile: crate::skeleton::Profile,
    joints: &std::collections::BTreeMap<String, [f64; 3]>,
    colour: [u8; 3],
) {
    let sk = profile.skeleton();
    let at = |name: &str| {
        joints
            .get(name)
            .and_then(|p| info.pixel(&nalgebra::Point3::new(p[0], p[1], p[2])))
    };
    for b in &sk.bones {
        if let (Some(a), Some(z)) = (at(sk.joints[b.head].name), at(sk.joints[b.tail].name)) {
            line(rgb, info.width, info.height, a, z, colour);
        }
    }
    for j in &sk.joints {
        if let Some(p) = at(j.name) {
            cross(rgb, info.width, info.height, p, 3, colour);
        }
    }
}

/// Writes the frame's picture as a PNG.
pub fn write_png(path: &Path, frame: &DepthFrame, labels: Option<&[u8]>) -> Result<(), DepthError> {
    write_rgb(path, frame.width, frame.height, &rgb(frame, labels))
}

/// RGB bytes as a PNG, in memory.
pub fn encode_rgb(width: u16, height: u16, rgb: &[u8]) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut e = png::Encoder::new(&mut out, u32::from(width), u32::from(height));
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    e.set_compression(png::Compression::Fast);
    e.write_header()?.write_image_data(rgb)?;
    Ok(out)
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
