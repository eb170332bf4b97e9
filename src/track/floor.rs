//! The floor: a plane fitted robustly to the depth frame, kept and re-estimated slowly.
//!
//! Per fit: points sampled from the lower 60% of the image (a level or downward-looking sensor
//! sees the floor there), RANSAC over planes whose normal is within 35° of up (a wall is not a
//! floor), each scored by its inliers (within 15 mm + 1% of the distance) minus ten times the
//! points clearly below it (nothing stands under the floor: this is what makes the floor win
//! over a table top or a bench); then least-squares refits, each point weighted by how well
//! the sensor sees the floor there (its depth noise and steps, which grow with the square of
//! the distance, seen at the grazing angle of the ray), the first on the inliers, the later
//! ones on the points within 2.5 of those spreads of the plane before (the foot of a wall or a
//! person's soles, a few centimetres up, do not lift or tilt it). The RNG has a fixed seed, so
//! a frame always gives the same floor.
//!
//! Over time ([`Floor::update`]): once found, the floor is fitted again every fourth frame; a
//! fit close to the current floor (within 5° and 10 cm) is blended in by a tenth; a different
//! one replaces it only after 15 fits in a row agree (the sensor was moved; while one is being
//! confirmed, every frame is fitted). Buffers are sized at the first frame.
//!
//! A plane less than [`MIN_DROP_MM`] below the sensor is no floor: the floor is the best plane
//! lower than that, and the best plane nearer the sensor, where it holds more points than the
//! floor and at least [`TABLE_SHARE`] of those sampled, is the table the sensor stands on (a
//! Kinect on a desk, people seated at it, no floor in view: [`Floor::table`]). It is fitted
//! again every fourth frame, and people are looked for above it; heights above it are not
//! heights above a floor.

use nalgebra::{Matrix3, Point3, Vector3};

use crate::depth::{DepthFrame, DepthInfo};

/// A plane `normal · p + offset_mm = 0`, normal pointing up; sensor space, millimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    pub normal: Vector3<f64>,
    pub offset_mm: f64,
}

impl Plane {
    /// How far `p` is above the plane (negative: below).
    pub fn height_mm(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&p.coords) + self.offset_mm
    }

    /// The angle between two planes' normals, degrees.
    pub fn angle_deg(&self, other: &Plane) -> f64 {
        self.normal
            .dot(&other.normal)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }
}

const ITERATIONS: usize = 300;
/// A floor holds at least this share of the points sampled (its score: those on it, less ten
/// for each clearly under it).
const FLOOR_SHARE: f64 = 0.05;
/// A table the sensor stands on fills much of the lower view: it holds at least this share (on
/// the real desk recording 22–26%; a performer's arms held out level at the sensor's height,
/// taken for it at 1.5 m, 8%).
const TABLE_SHARE: f64 = 0.15;
const MAX_TILT_DEG: f64 = 35.0;
const STEP: usize = 4;

fn tolerance_mm(p: &Point3<f64>) -> f64 {
    15.0 + 0.01 * p.z
}

/// The floor fitted to one frame, if a floor-like plane holds enough points, and the table the
/// sensor stands on, if one does (a plane less than [`MIN_DROP_MM`] below the sensor).
#[derive(Debug, Clone, Copy, Default)]
pub struct Fit {
    pub floor: Option<Plane>,
    pub table: Option<Plane>,
}

/// Fits the floor, and the table the sensor stands on, to one frame: the best plane of each
/// kind, each refitted.
pub fn fit(info: &DepthInfo, frame: &DepthFrame, points: &mut Vec<Point3<f64>>) -> Fit {
    let (w, h) = (usize::from(frame.width), usize::from(frame.height));
    points.clear();
    for v in (h * 2 / 5..h).step_by(STEP) {
        for u in (0..w).step_by(STEP) {
            let d = frame.depth_mm[v * w + u];
            if d > 0 {
                points.push(info.point(u as f64, v as f64, f64::from(d)));
            }
        }
    }
    if points.len() < 50 {
        return Fit::default();
    }
    let mut rng = fastrand::Rng::with_seed(0x5EED);
    let min_up = MAX_TILT_DEG.to_radians().cos();
    // The best floor, and the best table.
    let mut best: [Option<(i64, Plane)>; 2] = [None, None];
    for _ in 0..ITERATIONS {
        let (a, b, c) = (
            points[rng.usize(..points.len())],
            points[rng.usize(..points.len())],
            points[rng.usize(..points.len())],
        );
        let mut n = (b - a).cross(&(c - a));
        if n.norm() < 1e-6 {
            continue;
        }
        n.normalize_mut();
        if n.y < 0.0 {
            n = -n;
        }
        if n.y < min_up {
            continue;
        }
        let plane = Plane {
            normal: n,
            offset_mm: -n.dot(&a.coords),
        };
        let Some(kind) = kind(&plane) else { continue };
        let (mut inliers, mut below) = (0i64, 0i64);
        for p in points.iter() {
            let e = plane.height_mm(p);
            if e.abs() <= tolerance_mm(p) {
                inliers += 1;
            } else if e < -100.0 {
                below += 1;
            }
        }
        let score = inliers - 10 * below;
        if best[kind].is_none_or(|(s, _)| score > s) {
            best[kind] = Some((score, plane));
        }
    }
    let enough = [
        (points.len() as f64 * FLOOR_SHARE) as i64,
        (points.len() as f64 * TABLE_SHARE) as i64,
    ];
    // The floor where it holds as many points as the table or more (the points under a table
    // count against it: a floor in view makes it no table), else the table.
    let score = |kind: usize| best[kind].map_or(i64::MIN, |(s, _)| s);
    let wins = [score(0) >= score(1), score(1) > score(0)];
    let [floor, table] = [0, 1].map(|kind| {
        best[kind]
            .filter(|(score, _)| wins[kind] && *score >= enough[kind])
            .and_then(|(_, plane)| refit(&plane, points))
    });
    Fit {
        // A refit may move a plane across the line between the two kinds.
        floor: floor.filter(|p| kind(p) == Some(0)),
        table: table.filter(|p| kind(p) == Some(1)),
    }
}

/// Which a plane may be: 0, the floor (at least [`MIN_DROP_MM`] below the sensor); 1, the table
/// the sensor stands on (nearer); `None` for a plane above the sensor, neither.
fn kind(plane: &Plane) -> Option<usize> {
    match plane.offset_mm {
        o if o >= MIN_DROP_MM => Some(0),
        o if o > 0.0 => Some(1),
        _ => None,
    }
}

/// How far the sensor's depth may put a point of `plane` off it: its noise and its steps along
/// the ray, which grow with the square of the distance (a Kinect v1's are about 4 cm at 4 m),
/// seen at the grazing angle the ray meets the floor (the sensor's height over the distance),
/// and a few millimetres of the floor itself.
fn spread_mm(plane: &Plane, p: &Point3<f64>) -> f64 {
    let along = 2.5e-6 * p.z * p.z;
    5.0 + along * plane.offset_mm.abs() / p.coords.norm().max(1.0)
}

/// Refits: the least-squares plane of `plane`'s inliers, each weighted by how well the sensor
/// sees it there (the inverse square of [`spread_mm`]: the far floor, seen coarsely, does not
/// tilt the near one); then again on the points within [`SPREADS`] of that plane, so the foot
/// of a wall or a person's soles, close to the floor, do not lift it.
fn refit(plane: &Plane, points: &[Point3<f64>]) -> Option<Plane> {
    let mut plane = *plane;
    for round in 0..REFITS {
        let near = |p: &Point3<f64>| {
            let e = plane.height_mm(p).abs();
            if round == 0 {
                e <= tolerance_mm(p)
            } else {
                e <= SPREADS * spread_mm(&plane, p)
            }
        };
        let (mut total, mut centre, mut count) = (0.0, Vector3::zeros(), 0usize);
        for p in points.iter().filter(|p| near(p)) {
            let weight = spread_mm(&plane, p).powi(-2);
            total += weight;
            centre += p.coords * weight;
            count += 1;
        }
        if count < 3 {
            return None;
        }
        centre /= total;
        let mut cov = Matrix3::zeros();
        for p in points.iter().filter(|p| near(p)) {
            let d = p.coords - centre;
            cov += d * d.transpose() * spread_mm(&plane, p).powi(-2);
        }
        let eigen = cov.symmetric_eigen();
        let k = eigen.eigenvalues.imin();
        let mut n: Vector3<f64> = eigen.eigenvectors.column(k).into_owned();
        if n.y < 0.0 {
            n = -n;
        }
        plane = Plane {
            normal: n,
            offset_mm: -n.dot(&centre),
        };
    }
    Some(plane)
}

/// Rounds of [`refit`], and the band of the later ones in spreads.
const REFITS: usize = 3;
const SPREADS: f64 = 2.5;

/// A plane fitted less than this far (mm) below the sensor is no floor: it is the table the
/// sensor stands on (a sensor set up to see people whole stands 0.6–1.8 m above the floor, the
/// synthetic one 0.9 m; on the real desk recording, 7–11 cm above the desk, no floor in view).
pub const MIN_DROP_MM: f64 = 300.0;

/// The floor as it is kept over time.
#[derive(Debug, Default)]
pub struct Floor {
    plane: Option<Plane>,
    /// With no floor in view, the table the sensor stands on, as last fitted.
    table: Option<Plane>,
    /// A different floor, and how many frames in a row have agreed on it.
    candidate: Option<(Plane, u32)>,
    points: Vec<Point3<f64>>,
    /// Frames since the last fit.
    since_fit: u32,
}

/// A floor once found is fitted again every this many frames (every frame while a different
/// one is being confirmed): it moves only when the sensor does.
const FIT_EVERY: u32 = 4;

impl Floor {
    /// The floor now, if one has been seen.
    pub fn plane(&self) -> Option<Plane> {
        self.plane
    }

    /// With no floor found, the table the sensor stands on, if it sees one: a plane fitted
    /// less than [`MIN_DROP_MM`] below it.
    pub fn table(&self) -> Option<Plane> {
        self.table.filter(|_| self.plane.is_none())
    }

    /// Fits this frame (or, for a floor or a table already found, every [`FIT_EVERY`]th) and
    /// folds the fit in.
    pub fn update(&mut self, info: &DepthInfo, frame: &DepthFrame) -> Option<Plane> {
        self.since_fit += 1;
        if (self.plane.is_some() || self.table.is_some())
            && self.candidate.is_none()
            && self.since_fit < FIT_EVERY
        {
            return self.plane;
        }
        self.since_fit = 0;
        let fit = fit(info, frame, &mut self.points);
        self.table = fit.table;
        let Some(fitted) = fit.floor else {
            return self.plane;
        };
        let close = |a: &Plane, b: &Plane| {
            a.angle_deg(b) <= 5.0 && (a.offset_mm - b.offset_mm).abs() <= 100.0
        };
        match self.plane {
            None => self.plane = Some(fitted),
            Some(current) if close(&current, &fitted) => {
                let n = (current.normal * 0.9 + fitted.normal * 0.1).normalize();
                self.plane = Some(Plane {
                    normal: n,
                    offset_mm: current.offset_mm * 0.9 + fitted.offset_mm * 0.1,
                });
                self.candidate = None;
            }
            Some(_) => {
                let count = match self.candidate {
                    Some((c, k)) if close(&c, &fitted) => k + 1,
                    _ => 1,
                };
                self.candidate = Some((fitted, count));
                if count >= 15 {
                    self.plane = Some(fitted);
                    self.candidate = None;
                }
            }
        }
        self.plane
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A room seen from a sensor `desk_mm` above a desk that stands before it over the columns
    /// `desk_columns` (from 0.5 m out to 1.5 m), the floor 0.9 m below the sensor, a wall 4 m
    /// away.
    fn room(desk_mm: f64, desk_columns: std::ops::Range<usize>) -> (DepthInfo, DepthFrame) {
        let info = crate::track::test_info();
        let (w, h) = (usize::from(info.width), usize::from(info.height));
        let (fy, cy) = (info.intrinsics.fy, info.intrinsics.cy);
        let mut f = DepthFrame::new(info.width, info.height);
        for v in 0..h {
            // Where the pixel's ray meets a level plane `below` mm under the sensor.
            let meets = |below: f64| (v as f64 > cy).then(|| below * fy / (v as f64 - cy));
            for u in 0..w {
                let desk = meets(desk_mm)
                    .filter(|_| desk_columns.contains(&u))
                    .filter(|&z| z <= 1500.0);
                let z = match desk {
                    Some(z) if z < 500.0 => 0.0,
                    Some(z) => z,
                    None => meets(900.0).map_or(4000.0, |z| z.min(4000.0)),
                };
                f.depth_mm[v * w + u] = z as u16;
            }
        }
        (info, f)
    }

    #[test]
    fn a_desk_just_under_the_sensor_is_the_table_it_stands_on_and_no_floor() {
        let (info, f) = room(80.0, 0..320);
        let fit = fit(&info, &f, &mut Vec::new());
        assert_eq!(fit.floor, None, "{fit:?}");
        let table = fit.table.expect("the desk");
        assert!((table.offset_mm - 80.0).abs() < 5.0, "{table:?}");
        assert!(table.normal.y > 0.999, "{table:?}");
        let mut floor = Floor::default();
        assert_eq!(floor.update(&info, &f), None);
        assert_eq!(floor.table(), fit.table);
    }

    #[test]
    fn with_the_floor_in_view_beside_the_desk_the_floor_is_the_floor_and_there_is_no_table() {
        // The floor's points lie 82 cm under the desk's plane, and count against it.
        let (info, f) = room(80.0, 0..100);
        let fit = fit(&info, &f, &mut Vec::new());
        let floor = fit.floor.expect("the floor");
        assert!((floor.offset_mm - 900.0).abs() < 10.0, "{floor:?}");
        assert_eq!(fit.table, None, "{fit:?}");
        let mut kept = Floor::default();
        assert_eq!(kept.update(&info, &f), fit.floor);
        assert_eq!(kept.table(), None);
    }
}
