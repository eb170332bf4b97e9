//! The trivial tracker, a floor for the real ones to beat: the nearest large blob is the user,
//! and a skeleton of fixed proportions is stood in its outline.
//!
//! Per frame: a histogram of the depths in the middle of the image; its nearest peak holding
//! at least 2% of those pixels is the user's depth; the largest 4-connected region of pixels
//! within ±40 cm of it is the user; a nite skeleton is scaled to the region's height (head at
//! 0.07 of it below the top, hands hanging at the sides, feet at the bottom), centred on the
//! region, at its median depth plus 5 cm (joints lie inside the body). No pose is read from the
//! depth at all: its score says how much a tracker gains by reading one. One user at most,
//! always id 1. Buffers are sized at the first frame; later frames allocate nothing.

use nalgebra::Point3;

use super::{TrackedUser, Tracker, to_performer};
use crate::depth::{DepthFrame, DepthInfo};
use crate::skeleton::Profile;
use crate::skeleton::frame::{JointSample, SkeletonFrame};

/// Joints of the nite profile as (name, across, down): `across` in body heights from the
/// middle (+ the performer's left), `down` in body heights from the top.
const PROPORTIONS: [(&str, f64, f64); 15] = [
    ("head", 0.0, 0.07),
    ("neck", 0.0, 0.17),
    ("torso", 0.0, 0.36),
    ("left_shoulder", 0.11, 0.19),
    ("left_elbow", 0.15, 0.35),
    ("left_hand", 0.16, 0.52),
    ("right_shoulder", -0.11, 0.19),
    ("right_elbow", -0.15, 0.35),
    ("right_hand", -0.16, 0.52),
    ("left_hip", 0.06, 0.50),
    ("left_knee", 0.06, 0.73),
    ("left_foot", 0.06, 0.95),
    ("right_hip", -0.06, 0.50),
    ("right_knee", -0.06, 0.73),
    ("right_foot", -0.06, 0.95),
];

const BIN_MM: usize = 50;
const SLAB_MM: i32 = 400;

#[derive(Default)]
pub struct Baseline {
    histogram: Vec<u32>,
    region: Vec<u32>,
    stack: Vec<u32>,
    /// The region's depths, for its median.
    depths: Vec<u16>,
}

impl Tracker for Baseline {
    fn name(&self) -> &str {
        "baseline"
    }

    fn track(&mut self, info: &DepthInfo, frame: &DepthFrame, users: &mut Vec<TrackedUser>) {
        users.clear();
        let (w, h) = (usize::from(frame.width), usize::from(frame.height));
        let n = w * h;
        if self.region.len() != n {
            self.region = vec![0; n];
            self.stack = Vec::with_capacity(n);
            self.depths = Vec::with_capacity(n);
            self.histogram = vec![0; 10_000 / BIN_MM + 1];
        }
        // The user's depth: the nearest strong peak in the middle of the image.
        self.histogram.fill(0);
        let mut counted = 0u32;
        let last = self.histogram.len() - 1;
        for v in h / 5..h * 4 / 5 {
            for u in w / 5..w * 4 / 5 {
                let d = usize::from(frame.depth_mm[v * w + u]);
                if d > 0 {
                    self.histogram[(d / BIN_MM).min(last)] += 1;
                    counted += 1;
                }
            }
        }
        let strong = (counted / 50).max(50);
        let Some(peak) = self.histogram.iter().position(|&c| c >= strong) else {
            return;
        };
        let centre = (peak * BIN_MM + BIN_MM / 2) as i32;
        // The largest 4-connected region in the slab around it.
        self.region.fill(0);
        let in_slab = |d: u16| d > 0 && (i32::from(d) - centre).abs() <= SLAB_MM;
        let (mut best, mut best_size, mut label) = (0u32, 0usize, 0u32);
        for start in 0..n {
            if self.region[start] != 0 || !in_slab(frame.depth_mm[start]) {
                continue;
            }
            label += 1;
            let mut size = 0;
            self.stack.clear();
            self.stack.push(start as u32);
            self.region[start] = label;
            while let Some(i) = self.stack.pop() {
                let i = i as usize;
                size += 1;
                let (u, v) = (i % w, i / w);
                let mut visit = |j: usize| {
                    if self.region[j] == 0 && in_slab(frame.depth_mm[j]) {
                        self.region[j] = label;
                        self.stack.push(j as u32);
                    }
                };
                if u > 0 {
                    visit(i - 1);
                }
                if u + 1 < w {
                    visit(i + 1);
                }
                if v > 0 {
                    visit(i - w);
                }
                if v + 1 < h {
                    visit(i + w);
                }
            }
            if size > best_size {
                (best, best_size) = (label, size);
            }
        }
        if best_size < n / 200 {
            return;
        }
        // Its outline in sensor space: the top and bottom rows, and the middle and depth of its
        // upper half (the floor at the user's feet joins the region in a band as wide as the
        // image, so the lower half would pull the middle towards the image's).
        let (mut top, mut bottom) = (h, 0);
        for (i, &r) in self.region.iter().enumerate() {
            if r == best {
                top = top.min(i / w);
                bottom = bottom.max(i / w);
            }
        }
        let half = top + (bottom - top) / 2;
        self.depths.clear();
        let mut sum_u = 0usize;
        for v in top..=half {
            for u in 0..w {
                let i = v * w + u;
                if self.region[i] == best {
                    sum_u += u;
                    self.depths.push(frame.depth_mm[i]);
                }
            }
        }
        let upper = self.depths.len().max(1);
        let u = sum_u as f64 / upper as f64;
        let mid = self.depths.len() / 2;
        let z = f64::from(*self.depths.select_nth_unstable(mid).1) + 50.0;
        let top_p = info.point(u, top as f64, z);
        let bottom_p = info.point(u, bottom as f64, z);
        let height = (top_p.y - bottom_p.y).max(1.0);
        let mut skeleton = SkeletonFrame::empty(Profile::Nite, frame.time_s, 1);
        let joints = &Profile::Nite.skeleton().joints;
        for (name, across, down) in PROPORTIONS {
            let Some(k) = joints.iter().position(|j| j.name == name) else {
                continue;
            };
            // The performer faces the sensor: their left is the sensor's right (−X).
            let p = Point3::new(top_p.x - across * height, top_p.y - down * height, z);
            skeleton.joints[k] = JointSample {
                confidence: 0.5,
                ..JointSample::tracked(to_performer(&p))
            };
        }
        users.push(TrackedUser { id: 1, skeleton });
    }
}
