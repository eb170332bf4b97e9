//! Geodesic extrema (after Plagemann et al. 2010 and Skeltrack): the head, hands and feet are
//! the points of a person's surface farthest from their middle, walking over the surface.
//!
//! Per frame: the floor and the people on it ([`super::floor`], [`super::segment`]); per
//! person, Dijkstra over their pixels (8 neighbours, continuous depth, steps weighted by their
//! length in space) from the pixel nearest their middle, then again from each extremity found,
//! up to five, while the farthest point is at least 25 cm away. Of the extremities well above
//! the middle, the one nearest the body's axis is the head; those in the lowest third are the feet; the rest are the hands,
//! left and right by side (the performer faces the sensor). An elbow is 45% of the way back
//! from its hand to the middle along the shortest path, a knee half way from its foot. The
//! neck, shoulders and hips stand in fixed proportions of the person's height. Joints lie 5 cm
//! behind the surface point they were found at. What is not found (a hand held in front of the
//! body is no extremity) stands where the proportions put it, at half confidence.
//!
//! This is the simplest tracker that reads a pose from depth: the baseline the model-based
//! tracker is measured against.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::Point3;

use super::floor::Floor;
use super::segment::{Person, Segmenter, continuous};
use super::{TrackedUser, Tracker, to_performer};
use crate::depth::{DepthFrame, DepthInfo};
use crate::skeleton::Profile;
use crate::skeleton::frame::{JointSample, SkeletonFrame};

const EXTREMA: usize = 5;
const MIN_REACH_MM: f64 = 250.0;
const BEHIND_MM: f64 = 50.0;
/// From an extremity to the middle of its part: the head's centre below the crown, the palm's
/// behind the fingertips, the foot's behind the toes.
const HEAD_IN_MM: f64 = 110.0;
const HAND_IN_MM: f64 = 80.0;
const FOOT_IN_MM: f64 = 70.0;

#[derive(Default)]
pub struct Extrema {
    floor: Floor,
    segmenter: Segmenter,
    people: Vec<Person>,
    /// Per pixel: geodesic distance from the middle (and the extrema found), and the pixel
    /// before it on the shortest path from the middle.
    distance: Vec<f64>,
    previous: Vec<u32>,
    heap: BinaryHeap<Reverse<(u64, u32)>>,
}

impl Extrema {
    /// The people of the last frame, and per pixel which (their `label`, 0 for nobody).
    pub fn people(&self) -> (&[Person], &[u32]) {
        (&self.people, self.segmenter.labels())
    }
}

/// Fixed-point distances for the heap (micrometres).
fn key(d: f64) -> u64 {
    (d * 1000.0) as u64
}

impl Extrema {
    /// Dijkstra over the person's pixels from `sources`, lowering `distance` where shorter;
    /// with `record`, the shortest paths' predecessors too.
    fn spread(&mut self, frame: &DepthFrame, label: u32, sources: &[usize], record: bool) {
        let (w, h) = (usize::from(frame.width), usize::from(frame.height));
        // The segmenter has unprojected every pixel of this frame already.
        let (labels, points) = (self.segmenter.labels(), self.segmenter.points());
        self.heap.clear();
        for &s in sources {
            self.distance[s] = 0.0;
            if record {
                self.previous[s] = s as u32;
            }
            self.heap.push(Reverse((0, s as u32)));
        }
        while let Some(Reverse((k, i))) = self.heap.pop() {
            let i = i as usize;
            if k > key(self.distance[i]) {
                continue;
            }
            let (u, v) = (i % w, i / w);
            let d = frame.depth_mm[i];
            let p = points[i];
            for dv in -1i64..=1 {
                for du in -1i64..=1 {
                    if du == 0 && dv == 0 {
                        continue;
                    }
                    let (x, y) = (u as i64 + du, v as i64 + dv);
                    if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                        continue;
                    }
                    let j = y as usize * w + x as usize;
                    let dj = frame.depth_mm[j];
                    if labels[j] != label || dj == 0 || !continuous(d, dj) {
                        continue;
                    }
                    let nd = self.distance[i] + (points[j] - p).norm();
                    if nd < self.distance[j] {
                        self.distance[j] = nd;
                        if record {
                            self.previous[j] = i as u32;
                        }
                        self.heap.push(Reverse((key(nd), j as u32)));
                    }
                }
            }
        }
    }
}

/// The nite joints, by index in the profile.
fn joint(name: &str) -> usize {
    Profile::Nite
        .skeleton()
        .joints
        .iter()
        .position(|j| j.name == name)
        .expect("a nite joint")
}

impl Tracker for Extrema {
    fn name(&self) -> &str {
        "extrema"
    }

    fn labels(&self) -> Option<(&[u32], heapless::Vec<u32, 16>)> {
        let (people, labels) = self.people();
        Some((labels, people.iter().map(|p| p.label).take(16).collect()))
    }

    fn track(&mut self, info: &DepthInfo, frame: &DepthFrame, users: &mut Vec<TrackedUser>) {
        users.clear();
        let n = frame.depth_mm.len();
        if self.distance.len() != n {
            self.distance = vec![f64::INFINITY; n];
            self.previous = vec![0; n];
        }
        let plane = self.floor.update(info, frame);
        let mut people = std::mem::take(&mut self.people);
        self.segmenter
            .segment(info, frame, plane, frame.time_s, &mut people);
        let w = usize::from(frame.width);
        for person in &people {
            let label = person.label;
            // Reset this person's pixels only.
            let (r0, r1) = person.rows;
            let (c0, c1) = person.columns;
            for v in r0..=r1 {
                for u in c0..=c1 {
                    self.distance[v * w + u] = f64::INFINITY;
                }
            }
            // The pixel of theirs nearest their middle.
            let Some(middle) = info.pixel(&person.centroid) else {
                continue;
            };
            let mut start = None;
            let mut best = f64::INFINITY;
            for v in r0..=r1 {
                for u in c0..=c1 {
                    let i = v * w + u;
                    if self.segmenter.labels()[i] == label {
                        let d = (u as f64 - middle.0).powi(2) + (v as f64 - middle.1).powi(2);
                        if d < best {
                            best = d;
                            start = Some(i);
                        }
                    }
                }
            }
            let Some(start) = start else { continue };
            self.spread(frame, label, &[start], true);
            // Each extremity: the farthest pixel from the middle and the extremities so far.
            let mut extrema: Vec<usize> = Vec::with_capacity(EXTREMA);
            for _ in 0..EXTREMA {
                let mut far = None;
                let mut reach = 0.0;
                for v in r0..=r1 {
                    for u in c0..=c1 {
                        let i = v * w + u;
                        let d = self.distance[i];
                        if self.segmenter.labels()[i] == label && d.is_finite() && d > reach {
                            (far, reach) = (Some(i), d);
                        }
                    }
                }
                let Some(far) = far.filter(|_| reach >= MIN_REACH_MM) else {
                    break;
                };
                extrema.push(far);
                self.spread(frame, label, &[far], false);
            }
            users.push(self.pose(info, frame, person, start, &extrema));
        }
        self.people = people;
    }
}

impl Extrema {
    /// The skeleton of one person from their extremities.
    fn pose(
        &self,
        info: &DepthInfo,
        frame: &DepthFrame,
        person: &Person,
        start: usize,
        extrema: &[usize],
    ) -> TrackedUser {
        let w = usize::from(frame.width);
        let at = |i: usize| {
            info.point(
                (i % w) as f64,
                (i / w) as f64,
                f64::from(frame.depth_mm[i]) + BEHIND_MM,
            )
        };
        let middle = at(start);
        let points: Vec<(usize, Point3<f64>)> = extrema.iter().map(|&i| (i, at(i))).collect();
        // Heights from the person's lowest to highest extent: the person's top is their
        // highest point; the feet are near the bottom of their pixels.
        let top_y = points.iter().map(|(_, p)| p.y).fold(middle.y, f64::max);
        let bottom = info.point(
            ((person.columns.0 + person.columns.1) / 2) as f64,
            person.rows.1 as f64,
            middle.z,
        );
        let height = (top_y - bottom.y).max(500.0);
        let mut used = vec![false; points.len()];
        // The head: of the extremities well above the middle, the one nearest the body's axis
        // (a hand raised to wave is higher, but off to the side).
        let head = points
            .iter()
            .enumerate()
            .filter(|(_, (_, p))| {
                (p.x - middle.x).abs() < 0.25 * height && p.y > middle.y + 0.2 * height
            })
            .min_by(|a, b| {
                (a.1.1.x - middle.x)
                    .abs()
                    .total_cmp(&(b.1.1.x - middle.x).abs())
            })
            .map(|(k, _)| k);
        if let Some(k) = head {
            used[k] = true;
        }
        let low = bottom.y + height / 3.0;
        let mut feet: Vec<usize> = (0..points.len())
            .filter(|&k| !used[k] && points[k].1.y < low)
            .collect();
        feet.truncate(2);
        for &k in &feet {
            used[k] = true;
        }
        let mut hands: Vec<usize> = (0..points.len()).filter(|&k| !used[k]).collect();
        hands.truncate(2);
        // The performer faces the sensor: their left is the sensor's right, −X.
        let by_side = |mut ks: Vec<usize>| -> (Option<usize>, Option<usize>) {
            ks.sort_by(|&a, &b| points[a].1.x.total_cmp(&points[b].1.x));
            match ks.as_slice() {
                [] => (None, None),
                [k] if points[*k].1.x < middle.x => (Some(*k), None),
                [k] => (None, Some(*k)),
                [l, r, ..] => (Some(*l), Some(*r)),
            }
        };
        let (left_hand, right_hand) = by_side(hands);
        let (left_foot, right_foot) = by_side(feet);
        // Proportions from the top, for what is not found.
        let top = Point3::new(middle.x, top_y, middle.z);
        let place = |across: f64, down: f64| {
            Point3::new(top.x - across * height, top.y - down * height, middle.z)
        };
        // Along the shortest path from an extremity back to the middle, `share` of the way, or
        // (with `share` over 1) that many millimetres.
        let along = |i: usize, share: f64| -> Point3<f64> {
            let mut path = vec![i];
            let mut k = i;
            while self.previous[k] as usize != k && k != start && path.len() < 100_000 {
                k = self.previous[k] as usize;
                path.push(k);
            }
            let steps: Vec<f64> = path
                .windows(2)
                .map(|s| (at(s[1]) - at(s[0])).norm())
                .collect();
            let total: f64 = steps.iter().sum();
            let goal = if share > 1.0 {
                share.min(total)
            } else {
                share * total
            };
            let mut walked = 0.0;
            for (k, step) in steps.iter().enumerate() {
                if walked >= goal {
                    return at(path[k]);
                }
                walked += step;
            }
            at(*path.last().expect("the path starts at i"))
        };
        let mut s = SkeletonFrame::empty(Profile::Nite, frame.time_s, person.id);
        let mut set = |name: &str, p: Point3<f64>, confidence: f32| {
            s.joints[joint(name)] = JointSample {
                confidence,
                ..JointSample::tracked(to_performer(&p))
            };
        };
        let found = |k: Option<usize>| k.map(|k| points[k].0);
        // An extremity is the surface's farthest point (the crown, a fingertip, a toe); the
        // joint is the middle of the part, some way back along the path.
        set(
            "head",
            found(head).map_or(place(0.0, 0.07), |i| along(i, HEAD_IN_MM)),
            if head.is_some() { 0.8 } else { 0.4 },
        );
        set("neck", place(0.0, 0.17), 0.5);
        set("torso", middle, 0.8);
        set("left_shoulder", place(0.11, 0.19), 0.5);
        set("right_shoulder", place(-0.11, 0.19), 0.5);
        set("left_hip", place(0.06, 0.5), 0.5);
        set("right_hip", place(-0.06, 0.5), 0.5);
        for (hand, elbow, k, across) in [
            ("left_hand", "left_elbow", found(left_hand), 0.16),
            ("right_hand", "right_elbow", found(right_hand), -0.16),
        ] {
            match k {
                Some(i) => {
                    set(hand, along(i, HAND_IN_MM), 0.8);
                    set(elbow, along(i, 0.45), 0.6);
                }
                None => {
                    set(hand, place(across, 0.52), 0.4);
                    set(elbow, place(across * 0.95, 0.35), 0.4);
                }
            }
        }
        for (foot, knee, k, across) in [
            ("left_foot", "left_knee", found(left_foot), 0.06),
            ("right_foot", "right_knee", found(right_foot), -0.06),
        ] {
            match k {
                Some(i) => {
                    set(foot, along(i, FOOT_IN_MM), 0.8);
                    set(knee, along(i, 0.5), 0.6);
                }
                None => {
                    set(foot, place(across, 0.95), 0.4);
                    set(knee, place(across, 0.73), 0.4);
                }
            }
        }
        TrackedUser {
            id: person.id,
            skeleton: s,
        }
    }
}
