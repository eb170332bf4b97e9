//! What a Kinect v1 makes of a scene: depth by z-buffer from the IR camera, then the sensor's
//! failings.
//!
//! - **Range**: nothing nearer than 0.5 m or farther than 4.5 m.
//! - **Shadows**: the IR projector sits 7.5 cm beside the camera; a point the projector cannot
//!   light (another surface is nearer to it along its ray) has no depth. Found by rendering the
//!   scene once more from the projector, as a shadow map.
//! - **Grazing surfaces**: where the surface turns nearly edge-on to the camera the speckle
//!   pattern is lost; pixels there drop out, more often the flatter the angle, as do a few
//!   pixels anywhere (dark spots, specular glints).
//! - **Disparity**: depth is measured as a disparity in steps of an eighth of a pixel, so it is
//!   quantised by libfreenect's own raw-to-millimetre table ([`ZeroPlane`]), and the noise
//!   is Gaussian in disparity ([`RAW_SIGMA`]): in depth it grows with the square of the
//!   distance (with the quantisation, about 1 mm at 1 m and 3 cm at 5 m; Khoshelham and
//!   Elberink measured 1.5 mm at 0.5 m and 4 cm at 5 m). At 1 m, 52% of neighbouring pixels on
//!   a smooth surface hold the same depth, against 55% in the real recording in `tests/data`.
//!
//! The camera's image is as the camera sees (not mirrored); see [`crate::depth`] for sensor
//! space.

use nalgebra::{Point3, Vector3};

use crate::depth::Intrinsics;
use crate::depth::freenect::ZeroPlane;

/// The projector's offset from the IR camera along sensor X, millimetres: on a Kinect v1 the
/// projector is on the camera's right as the camera looks out (sensor −X), so shadows fall on
/// the far surface left of near objects in the image (as in the real recording in
/// `tests/data/depth`: of the short runs of no depth between a near and a far surface, 60% lie
/// left of the near one).
pub const PROJECTOR_X_MM: f64 = -75.0;
pub const NEAR_MM: f64 = 500.0;
pub const FAR_MM: f64 = 4500.0;
/// Noise of the raw disparity, in raw steps (eighths of a pixel), chosen so that the plateaus
/// of equal depth up close are as common as in a real recording.
pub const RAW_SIGMA: f64 = 0.4;

/// An axis-aligned box in sensor space (a table, a chair), millimetres.
#[derive(Debug, Clone, Copy)]
pub struct Block {
    pub min: Point3<f64>,
    pub max: Point3<f64>,
}

/// The room around the performer, sensor space, millimetres.
#[derive(Debug, Clone)]
pub struct Room {
    /// The floor's height (negative: below the sensor).
    pub floor_y: f64,
    /// The wall behind the performer.
    pub back_z: f64,
    /// The side walls at ±`side_x`.
    pub side_x: f64,
    pub blocks: Vec<Block>,
}

/// What a ray from `origin` along `dir` (dir.z = 1) meets first: depth along z and the normal.
fn room_hit(room: &Room, origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
    let mut best: Option<(f64, Vector3<f64>)> = None;
    let mut take = |t: f64, n: Vector3<f64>| {
        if t > 1.0 && best.is_none_or(|(b, _)| t < b) {
            best = Some((t, n));
        }
    };
    if dir.y < 0.0 {
        take((room.floor_y - origin.y) / dir.y, Vector3::y());
    }
    take(room.back_z - origin.z, -Vector3::z());
    if dir.x > 0.0 {
        take((room.side_x - origin.x) / dir.x, -Vector3::x());
    } else if dir.x < 0.0 {
        take((-room.side_x - origin.x) / dir.x, Vector3::x());
    }
    for b in &room.blocks {
        // Slabs.
        let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
        let mut normal = Vector3::zeros();
        for axis in 0..3 {
            let (o, d) = (origin[axis], dir[axis]);
            if d.abs() < 1e-12 {
                if o < b.min[axis] || o > b.max[axis] {
                    t0 = f64::INFINITY;
                }
                continue;
            }
            let (mut a, mut c) = ((b.min[axis] - o) / d, (b.max[axis] - o) / d);
            if a > c {
                std::mem::swap(&mut a, &mut c);
            }
            if a > t0 {
                t0 = a;
                normal = Vector3::zeros();
                normal[axis] = -d.signum();
            }
            t1 = t1.min(c);
        }
        if t0 <= t1 && t0.is_finite() {
            take(t0, normal);
        }
    }
    best
}

/// One view (the camera, or the projector) of the scene: depth, label and surface normal
/// cosine per pixel.
pub struct View {
    pub width: usize,
    pub height: usize,
    pub intrinsics: Intrinsics,
    /// The view's origin in sensor space.
    pub origin: Point3<f64>,
    /// The room alone, computed once.
    room_z: Vec<f64>,
    room_cos: Vec<f32>,
    pub z: Vec<f64>,
    pub label: Vec<u8>,
    pub cos: Vec<f32>,
}

impl View {
    pub fn new(
        width: usize,
        height: usize,
        intrinsics: Intrinsics,
        origin: Point3<f64>,
        room: &Room,
    ) -> View {
        let n = width * height;
        let (mut room_z, mut room_cos) = (vec![f64::INFINITY; n], vec![1f32; n]);
        for v in 0..height {
            for u in 0..width {
                let d = intrinsics.unproject(u as f64, v as f64, 1.0, false).coords;
                if let Some((t, normal)) = room_hit(room, &origin, &d) {
                    room_z[v * width + u] = t;
                    room_cos[v * width + u] = (normal.dot(&d).abs() / d.norm()) as f32;
                }
            }
        }
        View {
            width,
            height,
            intrinsics,
            origin,
            z: room_z.clone(),
            label: vec![0; n],
            cos: room_cos.clone(),
            room_z,
            room_cos,
        }
    }

    /// Back to the room alone.
    pub fn clear(&mut self) {
        self.z.copy_from_slice(&self.room_z);
        self.cos.copy_from_slice(&self.room_cos);
        self.label.fill(0);
    }

    /// Rasterises triangles (sensor-space vertices, mm) with label `user`.
    pub fn draw(&mut self, vertices: &[Point3<f64>], triangles: &[[u32; 3]], user: u8) {
        let (w, h) = (self.width as f64, self.height as f64);
        for t in triangles {
            let p = [
                vertices[t[0] as usize] - self.origin.coords,
                vertices[t[1] as usize] - self.origin.coords,
                vertices[t[2] as usize] - self.origin.coords,
            ];
            if p.iter().any(|q| q.z < 100.0) {
                continue;
            }
            let s: [(f64, f64); 3] = std::array::from_fn(|k| {
                self.intrinsics
                    .project(&Point3::from(p[k].coords), false)
                    .expect("in front")
            });
            let area =
                (s[1].0 - s[0].0) * (s[2].1 - s[0].1) - (s[2].0 - s[0].0) * (s[1].1 - s[0].1);
            if area.abs() < 1e-12 {
                continue;
            }
            let normal = (p[1] - p[0]).cross(&(p[2] - p[0]));
            let centre = (p[0].coords + p[1].coords + p[2].coords) / 3.0;
            let cos =
                (normal.dot(&centre).abs() / (normal.norm() * centre.norm()).max(1e-12)) as f32;
            let (lo_u, hi_u) = (
                s.iter()
                    .map(|q| q.0)
                    .fold(f64::INFINITY, f64::min)
                    .floor()
                    .max(0.0),
                s.iter()
                    .map(|q| q.0)
                    .fold(f64::NEG_INFINITY, f64::max)
                    .ceil()
                    .min(w - 1.0),
            );
            let (lo_v, hi_v) = (
                s.iter()
                    .map(|q| q.1)
                    .fold(f64::INFINITY, f64::min)
                    .floor()
                    .max(0.0),
                s.iter()
                    .map(|q| q.1)
                    .fold(f64::NEG_INFINITY, f64::max)
                    .ceil()
                    .min(h - 1.0),
            );
            if lo_u > hi_u || lo_v > hi_v {
                continue;
            }
            let inv_z = [1.0 / p[0].z, 1.0 / p[1].z, 1.0 / p[2].z];
            for v in lo_v as usize..=hi_v as usize {
                for u in lo_u as usize..=hi_u as usize {
                    let (x, y) = (u as f64, v as f64);
                    let b0 = ((s[1].0 - x) * (s[2].1 - y) - (s[2].0 - x) * (s[1].1 - y)) / area;
                    let b1 = ((s[2].0 - x) * (s[0].1 - y) - (s[0].0 - x) * (s[2].1 - y)) / area;
                    let b2 = 1.0 - b0 - b1;
                    if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
                        continue;
                    }
                    let z = 1.0 / (b0 * inv_z[0] + b1 * inv_z[1] + b2 * inv_z[2]);
                    let i = v * self.width + u;
                    if z < self.z[i] {
                        self.z[i] = z;
                        self.label[i] = user;
                        self.cos[i] = cos;
                    }
                }
            }
        }
    }

    /// The depth this view sees along the ray to sensor-space point `p`, and the point's own
    /// depth from this view; `None` outside the view.
    pub fn depth_towards(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        let q = Point3::from(p.coords - self.origin.coords);
        let (u, v) = self.intrinsics.project(&q, false)?;
        let (u, v) = (u.round(), v.round());
        if u < 0.0 || v < 0.0 || u >= self.width as f64 || v >= self.height as f64 {
            return None;
        }
        Some((self.z[v as usize * self.width + u as usize], q.z))
    }
}

/// The Kinect v1: its camera and projector views and its depth measurement.
pub struct Kinect {
    pub camera: View,
    pub projector: View,
    pub plane: ZeroPlane,
    table: Box<[u16; 2048]>,
    rng: fastrand::Rng,
}

/// A standard normal sample (Box–Muller).
fn gaussian(rng: &mut fastrand::Rng) -> f64 {
    let u1 = rng.f64().max(1e-300);
    let u2 = rng.f64();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl Kinect {
    pub fn new(width: u16, height: u16, room: &Room, seed: u64) -> Kinect {
        let plane = ZeroPlane::default();
        let scale = f64::from(width) / 640.0;
        let mut intrinsics = plane.intrinsics();
        intrinsics.fx *= scale;
        intrinsics.fy *= scale;
        intrinsics.cx = (f64::from(width) - 1.0) / 2.0;
        intrinsics.cy = (f64::from(height) - 1.0) / 2.0;
        let (w, h) = (usize::from(width), usize::from(height));
        Kinect {
            camera: View::new(w, h, intrinsics, Point3::origin(), room),
            projector: View::new(
                w,
                h,
                intrinsics,
                Point3::new(PROJECTOR_X_MM, 0.0, 0.0),
                room,
            ),
            table: plane.table(),
            plane,
            rng: fastrand::Rng::with_seed(seed),
        }
    }

    pub fn clear(&mut self) {
        self.camera.clear();
        self.projector.clear();
    }

    /// The continuous raw disparity for a depth (the inverse of libfreenect's formula).
    pub fn raw_of(&self, mm: f64) -> f64 {
        let z = &self.plane;
        let metric = z.emitter_distance_cm * (1.0 - 10.0 * z.reference_distance_mm / mm);
        4.0 * (metric / z.reference_pixel_size_mm + 0.375) + 4.0 * z.const_shift
    }

    /// The depth image the sensor gives of what has been drawn, into `depth_mm` and, per
    /// pixel, the user seen there (0 for none) into `labels`.
    pub fn measure(&mut self, depth_mm: &mut [u16], labels: &mut [u8]) {
        let n = self.camera.width * self.camera.height;
        for i in 0..n {
            depth_mm[i] = 0;
            labels[i] = self.camera.label[i];
            let z = self.camera.z[i];
            if !(NEAR_MM..=FAR_MM).contains(&z) {
                continue;
            }
            let (u, v) = (
                (i % self.camera.width) as f64,
                (i / self.camera.width) as f64,
            );
            let p = self.camera.intrinsics.unproject(u, v, z, false);
            // In the projector's shadow?
            match self.projector.depth_towards(&p) {
                Some((lit, own)) if own > lit + 15.0 + 0.01 * own => continue,
                None => continue,
                _ => {}
            }
            let cos = f64::from(self.camera.cos[i]);
            let drop = if cos < 0.12 {
                1.0
            } else if cos < 0.3 {
                (0.3 - cos) / 0.18 * 0.8
            } else {
                0.003
            };
            if self.rng.f64() < drop {
                continue;
            }
            let raw = (self.raw_of(z) + RAW_SIGMA * gaussian(&mut self.rng)).round();
            if !(0.0..2047.0).contains(&raw) {
                continue;
            }
            depth_mm[i] = self.table[raw as usize];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn room() -> Room {
        Room {
            floor_y: -900.0,
            back_z: 4000.0,
            side_x: 2500.0,
            blocks: vec![],
        }
    }

    #[test]
    fn the_raw_disparity_inverts_libfreenects_table() {
        let k = Kinect::new(64, 48, &room(), 1);
        // The table truncates to whole millimetres: half a millimetre is a third of a raw step
        // at 1.2 m, less farther away.
        for raw in [800u16, 900, 1000] {
            let mm = f64::from(k.plane.raw_to_mm(raw));
            assert!((k.raw_of(mm + 0.5) - f64::from(raw)).abs() < 0.35, "{raw}");
        }
    }

    #[test]
    fn a_wall_is_measured_with_noise_growing_with_distance() {
        // A flat wall, facing the sensor, at 1 m and at 4 m.
        for (at, want_sd) in [(1000.0, 3.0), (4000.0, 60.0)] {
            let r = Room {
                back_z: at,
                ..room()
            };
            let mut k = Kinect::new(160, 120, &r, 7);
            k.clear();
            let mut d = vec![0u16; 160 * 120];
            let mut l = vec![0u8; 160 * 120];
            k.measure(&mut d, &mut l);
            // The wall fills the middle of the image.
            let mid: Vec<f64> = (40..80)
                .flat_map(|v| (60..100).map(move |u| v * 160 + u))
                .map(|i| f64::from(d[i]))
                .filter(|&x| x > 0.0)
                .collect();
            assert!(mid.len() > 1500, "{}", mid.len());
            let mean = mid.iter().sum::<f64>() / mid.len() as f64;
            let sd =
                (mid.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / mid.len() as f64).sqrt();
            assert!((mean - at).abs() < 0.02 * at, "{at}: mean {mean}");
            assert!(sd < want_sd && sd > want_sd / 10.0, "{at}: sd {sd}");
        }
    }

    #[test]
    fn a_box_casts_a_shadow_on_the_projectors_far_side() {
        // A box 1.5 m away in front of a wall 3 m away.
        let r = Room {
            back_z: 3000.0,
            blocks: vec![Block {
                min: Point3::new(-200.0, -200.0, 1500.0),
                max: Point3::new(200.0, 200.0, 1700.0),
            }],
            ..room()
        };
        let mut k = Kinect::new(320, 240, &r, 3);
        k.clear();
        let mut d = vec![0u16; 320 * 240];
        let mut l = vec![0u8; 320 * 240];
        k.measure(&mut d, &mut l);
        let row: Vec<u16> = (0..320).map(|u| d[120 * 320 + u]).collect();
        // The box spans the middle columns; beside it a run of no depth on one side only.
        let first = row.iter().position(|&x| (1400..1800).contains(&x)).unwrap();
        let last = row
            .iter()
            .rposition(|&x| (1400..1800).contains(&x))
            .unwrap();
        let before = row[..first].iter().rev().take_while(|&&x| x == 0).count();
        let after = row[last + 1..].iter().take_while(|&&x| x == 0).count();
        // The projector on the camera's right leaves the wall unlit left of the box. The
        // shadow's width on the wall at 3 m behind a box at 1.5 m: 75 mm × (3 − 1.5) / 1.5 =
        // 75 mm, 7 pixels at 287.9 px per metre-at-3-m... 75 × 287.9 / 3000 = 7.2 pixels.
        assert!((5..=9).contains(&before), "{before} {after}");
        assert!(after <= 1, "{before} {after}");
    }
}
