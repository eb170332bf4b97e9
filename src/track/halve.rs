//! `[source] tracker_resolution = "half"`: frames 640 columns wide or wider are tracked at half
//! their size.
//!
//! rigmap's trackers were tuned, trained and measured at 320×240, and a Kinect v1 gives
//! 640×480. [`Halved`] hands its tracker every other pixel of every other row, the depth a
//! sensor at half the resolution would measure there (no mixing of depths across an edge,
//! which would put points in the air between a hand and the wall behind it), with the
//! intrinsics halved to match: the points, and so the skeletons, are where they were. The
//! segmentation it gives back for pictures is the full frame's again, each label on its
//! pixel's 2×2 block where the sensor saw depth.
//!
//! On synthetic takes rendered at 640×480 it scores as the full frames do, in 40% of the time;
//! on the real desk recording, whose two people sit 0.9 and 1.4 m from the sensor cut off by
//! the desk, it halves the time and their bones are less steady. So it is the technician's
//! choice, for a small board that cannot keep up with full frames (see the README).

use super::{TrackedUser, Tracker};
use crate::depth::{DepthFrame, DepthInfo, Intrinsics};

/// Frames at least this many columns wide are halved.
pub const HALVED_FROM_COLUMNS: u16 = 640;

pub struct Halved {
    inner: Box<dyn Tracker>,
    /// The full frames' description, and the half frames' made from it.
    infos: Option<(DepthInfo, DepthInfo)>,
    half: DepthFrame,
    /// The last frame's segmentation at full size, and the people's labels.
    labels: Vec<u32>,
    people: heapless::Vec<u32, 16>,
    /// Whether the last frame was halved.
    halved: bool,
}

impl Halved {
    pub fn new(inner: Box<dyn Tracker>) -> Halved {
        Halved {
            inner,
            infos: None,
            half: DepthFrame::new(0, 0),
            labels: Vec::new(),
            people: heapless::Vec::new(),
            halved: false,
        }
    }
}

/// `tracker`, in a [`Halved`] where `half`.
pub fn halved_if(half: bool, tracker: Box<dyn Tracker>) -> Box<dyn Tracker> {
    if half {
        Box::new(Halved::new(tracker))
    } else {
        tracker
    }
}

/// What a sensor at half `info`'s resolution sampling its even columns and rows would be.
fn halved(info: &DepthInfo) -> DepthInfo {
    let i = info.intrinsics;
    DepthInfo {
        width: info.width / 2,
        height: info.height / 2,
        // Half-size pixel u is full-size pixel 2u: (u - cx/2) / (fx/2) = (2u - cx) / fx.
        intrinsics: Intrinsics {
            fx: i.fx / 2.0,
            fy: i.fy / 2.0,
            cx: i.cx / 2.0,
            cy: i.cy / 2.0,
        },
        ..info.clone()
    }
}

impl Tracker for Halved {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn track(&mut self, info: &DepthInfo, frame: &DepthFrame, users: &mut Vec<TrackedUser>) {
        self.halved = frame.width >= HALVED_FROM_COLUMNS && info.width == frame.width;
        if !self.halved {
            self.inner.track(info, frame, users);
            return;
        }
        if self.infos.as_ref().is_some_and(|(full, _)| full != info) {
            self.infos = None;
        }
        let (_, half_info) = self
            .infos
            .get_or_insert_with(|| (info.clone(), halved(info)));
        let (w, h) = (usize::from(frame.width), usize::from(frame.height));
        let (hw, hh) = (w / 2, h / 2);
        self.half.resize(half_info.width, half_info.height);
        self.half.time_s = frame.time_s;
        self.half.seq = frame.seq;
        for (v, row) in self.half.depth_mm.chunks_exact_mut(hw).enumerate() {
            let full = &frame.depth_mm[2 * v * w..2 * v * w + w];
            for (d, &f) in row.iter_mut().zip(full.iter().step_by(2)) {
                *d = f;
            }
        }
        self.inner.track(half_info, &self.half, users);
        self.labels.resize(w * h, 0);
        self.people.clear();
        let Some((labels, people)) = self.inner.labels() else {
            self.labels.fill(0);
            return;
        };
        self.people = people;
        // Row by row, each half-size label on its 2×2 block (an odd last column or row takes
        // the one before's).
        let rows = self
            .labels
            .chunks_exact_mut(w)
            .zip(frame.depth_mm.chunks_exact(w));
        for (v, (row, depth)) in rows.enumerate() {
            let hv = (v / 2).min(hh - 1);
            let Some(half_row) = labels.get(hv * hw..hv * hw + hw) else {
                row.fill(0);
                continue;
            };
            let mut pairs = row.chunks_exact_mut(2);
            for (pair, &l) in (&mut pairs).zip(half_row) {
                pair[0] = l;
                pair[1] = l;
            }
            if let (Some(last), Some(&l)) = (pairs.into_remainder().first_mut(), half_row.last()) {
                *last = l;
            }
            for (p, &d) in row.iter_mut().zip(depth) {
                *p = if d == 0 { 0 } else { *p };
            }
        }
    }

    fn labels(&self) -> Option<(&[u32], heapless::Vec<u32, 16>)> {
        if self.halved {
            Some((&self.labels, self.people.clone()))
        } else {
            self.inner.labels()
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::{Arc, Mutex};

    use nalgebra::Point3;

    use super::*;
    use crate::track::test_info;

    /// A Kinect v1 at 640×480.
    fn full_info() -> DepthInfo {
        DepthInfo {
            width: 640,
            height: 480,
            intrinsics: Intrinsics::kinect_v1(640, 480),
            ..test_info()
        }
    }

    /// Where the tracker behind was given the point `P`: the frame's width, and its depth and
    /// point at the pixel `P` falls on.
    type Saw = (u16, u16, Point3<f64>);
    const P: Point3<f64> = Point3::new(500.0, -250.0, 2000.0);

    /// Says what it was given, and labels 1 every pixel with depth.
    struct Seen {
        saw: Arc<Mutex<Vec<Saw>>>,
        labels: Vec<u32>,
    }

    impl Tracker for Seen {
        fn name(&self) -> &str {
            "seen"
        }
        fn track(&mut self, info: &DepthInfo, frame: &DepthFrame, _: &mut Vec<TrackedUser>) {
            let (u, v) = info.pixel(&P).unwrap();
            let d = frame.at(u.round() as usize, v.round() as usize);
            let p = info.point(u.round(), v.round(), f64::from(d));
            self.saw.lock().unwrap().push((frame.width, d, p));
            self.labels = frame.depth_mm.iter().map(|&d| u32::from(d > 0)).collect();
        }
        fn labels(&self) -> Option<(&[u32], heapless::Vec<u32, 16>)> {
            Some((&self.labels, heapless::Vec::from_slice(&[1]).unwrap()))
        }
    }

    fn halved_seen() -> (Halved, Arc<Mutex<Vec<Saw>>>) {
        let saw = Arc::new(Mutex::new(Vec::new()));
        let seen = Seen {
            saw: saw.clone(),
            labels: Vec::new(),
        };
        (Halved::new(Box::new(seen)), saw)
    }

    #[test]
    fn a_640_column_frame_is_tracked_at_half_size_with_its_points_where_they_were() {
        let info = full_info();
        let mut frame = DepthFrame::new(640, 480);
        // A 40×40 block at 2 m around where P falls, nothing elsewhere.
        let (u, v) = info.pixel(&P).unwrap();
        let (u, v) = (u.round() as usize, v.round() as usize);
        for v in v - 20..v + 20 {
            frame.depth_mm[v * 640 + u - 20..v * 640 + u + 20].fill(2000);
        }
        let (mut t, saw) = halved_seen();
        t.track(&info, &frame, &mut Vec::new());
        // The tracker behind saw 320 columns, and the block's point where it is.
        let (width, d, p) = saw.lock().unwrap()[0];
        assert_eq!((width, d), (320, 2000));
        assert!((p - P).norm() < 8.0, "{p} against {P}");
        // The segmentation is the full frame's again: the block's pixels and no others (but
        // an odd column or row at its edge, whose block's even pixel was outside it).
        let (labels, people) = t.labels().unwrap();
        assert_eq!(people.as_slice(), &[1]);
        assert_eq!(labels.len(), 640 * 480);
        assert!(
            labels
                .iter()
                .zip(&frame.depth_mm)
                .all(|(&l, &d)| l == 0 || d > 0)
        );
        let labelled = labels.iter().filter(|&&l| l == 1).count();
        assert!((39 * 39..=40 * 40).contains(&labelled), "{labelled}");
    }

    #[test]
    fn a_320_column_frame_is_tracked_as_it_is() {
        let mut frame = DepthFrame::new(320, 240);
        frame.depth_mm[1000] = 1500;
        let (mut t, saw) = halved_seen();
        t.track(&test_info(), &frame, &mut Vec::new());
        assert_eq!(saw.lock().unwrap()[0].0, 320);
        let (labels, _) = t.labels().unwrap();
        assert_eq!(labels.len(), 320 * 240);
        assert_eq!(labels.iter().sum::<u32>(), 1);
    }

    /// Labels each pixel of the frame it is given by its index, from 1.
    struct Numbered(Vec<u32>);

    impl Tracker for Numbered {
        fn name(&self) -> &str {
            "numbered"
        }
        fn track(&mut self, _: &DepthInfo, frame: &DepthFrame, _: &mut Vec<TrackedUser>) {
            self.0 = (1..=frame.depth_mm.len() as u32).collect();
        }
        fn labels(&self) -> Option<(&[u32], heapless::Vec<u32, 16>)> {
            Some((&self.0, heapless::Vec::new()))
        }
    }

    #[test]
    fn each_half_size_label_lands_on_its_block_and_an_odd_edge_takes_the_one_before() {
        let (w, h) = (641usize, 481usize);
        let info = DepthInfo {
            width: w as u16,
            height: h as u16,
            ..full_info()
        };
        let mut frame = DepthFrame::new(w as u16, h as u16);
        frame.depth_mm.fill(2000);
        // A few pixels without depth, an odd edge's among them.
        for i in [0, 7, 640, 641 * 300 + 3, w * h - 1] {
            frame.depth_mm[i] = 0;
        }
        let mut t = Halved::new(Box::new(Numbered(Vec::new())));
        t.track(&info, &frame, &mut Vec::new());
        let (hw, hh) = (w / 2, h / 2);
        let (labels, _) = t.labels().unwrap();
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                let block = (v / 2).min(hh - 1) * hw + (u / 2).min(hw - 1);
                let want = if frame.depth_mm[i] == 0 {
                    0
                } else {
                    block as u32 + 1
                };
                assert_eq!(labels[i], want, "pixel ({u}, {v})");
            }
        }
    }
}
