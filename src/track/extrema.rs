//! Geodesic extrema and the outline (after Plagemann et al. 2010 and Skeltrack): the head,
//! hands and feet are the points of a person's surface farthest from their middle, walking over
//! the surface; the neck, shoulders and hips are read from the person's outline.
//!
//! Per frame: the floor and the people on it ([`super::floor`], [`super::segment`]); per
//! person, Dijkstra over their pixels (8 neighbours, continuous depth, steps weighted by their
//! length in space; over every other pixel of every other row for a person of more than
//! `LATTICE_PIXELS`) from the pixel nearest their middle, then again from each extremity found,
//! up to seven, while the farthest point is at least 25 cm and a fifth of the person's height
//! away. Heights run from the floor under the person, where it is known. Of the extremities a
//! third of the height above the middle, the one nearest the body's axis is the head; those in
//! the lowest third are the feet (but for one at the bottom of the view, where a leg leaves
//! it); the rest are the hands. Left and right are told by side (the performer faces the
//! sensor), across the body as its turn has it.
//!
//! The body's turn is read from its torso seen from above: the line its visible surface makes
//! between the belly and the chest (a least-squares fit of the points there), steadied over
//! frames. Its normal, the way the body's back is turned, places what the outline cannot: the
//! foot behind the toes, and the hips either side of the middle where the legs do not part in
//! view (turned, or side on).
//!
//! The outline (`Silhouette`) is read row by row down from the crown along the body's axis:
//! the head's middle is its widest row, the neck the narrowest row below it, the shoulders where
//! the outline widens to half again the neck's width (inside its edge by an arm's half-width,
//! or at the chest's edge when the arms are raised), the hips where the legs part, each in the
//! middle of its leg. The hand (NiTE's is the wrist) is a share of the height in from the
//! fingertips (a straight distance, which noise does not lengthen); the foot (the ankle) lies
//! behind the middle of the foot's pixels near the toes, not behind the toes' tip alone (the
//! outer edge of a foot turned out); an elbow or a knee is the point of the limb's path where
//! it stands a forearm's length (a shank's) from the wrist (the ankle) and an upper arm's (a
//! thigh's) from the shoulder (the hip), in ordinary proportions (`Paths`). Each joint lies
//! behind the surface the sensor sees by a share of the height (`TORSO_BEHIND` and the rest),
//! as the body's thickness hides it. What is not found stands where ordinary proportions put
//! it, at half confidence: an outline hidden by the arms in proportion to the height, a limb
//! that is no extremity (a hand against the thigh or in front of the body) hanging below its
//! shoulder or hip. A joint found and then only guessed is held where it was, carried by the
//! torso, for `HOLD_S`.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::{Point3, Vector3};

use super::floor::{Floor, Plane};
use super::segment::{Person, Segmenter, continuous};
use super::{EDGE_ROWS, TrackedUser, Tracker, to_performer};
use crate::depth::{DepthFrame, DepthInfo};
use crate::skeleton::Profile;
use crate::skeleton::frame::{JointSample, MAX_JOINTS, SkeletonFrame};

/// Extremities looked for: the head, hands and feet, and two more, as a leg half hidden behind
/// the other or a shoulder seen edge-on can stand out farther than the head.
const EXTREMA: usize = 7;
const MIN_REACH_MM: f64 = 250.0;
/// An extremity stands at least this share of the person's height from their middle and
/// the extremities found before it (less is an elbow or a knee of a limb already found).
const MIN_REACH: f64 = 0.2;
const BEHIND_MM: f64 = 50.0;
/// The crown stands at least this share of the height above the middle (a shoulder's edge,
/// which may be an extremity, is lower).
const HEAD_ABOVE: f64 = 0.3;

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
    /// Each user's last skeleton, for [`Extrema::hold`].
    last: heapless::Vec<Memory, 8>,
    /// The users of this frame hidden in part behind something nearer, each with how far
    /// their held skeleton moved ([`Extrema::hidden_in_part`]).
    hidden: heapless::Vec<(u32, Vector3<f64>), 16>,
}

impl Extrema {
    /// The people of the last frame, and per pixel which (their `label`, 0 for nobody).
    pub fn people(&self) -> (&[Person], &[u32]) {
        (&self.people, self.segmenter.labels())
    }

    /// How user `id` is turned, as last seen: the angle in degrees, seen from above, from
    /// straight away from the sensor to the way their back is turned (positive towards the
    /// sensor's +x; within ±90°).
    pub fn turn_deg(&self, id: u32) -> Option<f32> {
        let m = self.last.iter().find(|m| m.user.id == id)?;
        Some(m.back.x.atan2(m.back.z).to_degrees() as f32)
    }

    /// Whether user `id` was hidden in part behind something nearer in the frame just tracked,
    /// their skeleton held as last seen and moved on as they were moving; if so, how far it
    /// moved in that frame (sensor mm).
    pub fn hidden(&self, id: u32) -> Option<Vector3<f64>> {
        self.hidden
            .iter()
            .find(|(k, _)| *k == id)
            .map(|(_, moved)| *moved)
    }
}

/// Fixed-point distances for the heap (micrometres).
fn key(d: f64) -> u64 {
    (d * 1000.0) as u64
}

impl Extrema {
    /// Dijkstra over the person's pixels (those `step` apart across and down from the
    /// sources) from `sources`, lowering `distance` where shorter; with `record`, the shortest
    /// paths' predecessors too.
    fn spread(
        &mut self,
        frame: &DepthFrame,
        label: u32,
        sources: &[usize],
        record: bool,
        step: usize,
    ) {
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
            let step = step as i64;
            for dv in [-step, 0, step] {
                for du in [-step, 0, step] {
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
        self.hidden.clear();
        let n = frame.depth_mm.len();
        if self.distance.len() != n {
            self.distance = vec![f64::INFINITY; n];
            self.previous = vec![0; n];
        }
        let plane = self.floor.update(info, frame);
        self.segmenter.stand_on(self.floor.table());
        let mut people = std::mem::take(&mut self.people);
        self.segmenter
            .segment(info, frame, plane, frame.time_s, &mut people);
        let w = usize::from(frame.width);
        // Each user's turn this frame, their height where seen whole and how much of them
        // shows, for the next; those hidden in part are held instead.
        let mut seen: heapless::Vec<Seen, 16> = heapless::Vec::new();
        for person in &people {
            if let Some((user, moved)) = self.hidden_in_part(info, frame, plane, person) {
                let _ = self.hidden.push((user.id, moved));
                users.push(user);
                continue;
            }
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
            // A large person (near the sensor, or at 640×480) is walked on every other pixel
            // of every other row: the same extremities at a quarter of the work.
            let step = if person.pixels > LATTICE_PIXELS { 2 } else { 1 };
            let mut start = None;
            let mut best = f64::INFINITY;
            for v in (r0..=r1).step_by(step) {
                for u in (c0..=c1).step_by(step) {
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
            self.spread(frame, label, &[start], true, step);
            // Each extremity: the farthest pixel from the middle and the extremities so far.
            let mut extrema: heapless::Vec<usize, EXTREMA> = heapless::Vec::new();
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
                let least = MIN_REACH_MM.max(MIN_REACH * person.top_mm);
                let Some(far) = far.filter(|_| reach >= least) else {
                    break;
                };
                let _ = extrema.push(far);
                self.spread(frame, label, &[far], false, step);
            }
            let (mut user, back, height) = self.pose(info, frame, plane, person, start, &extrema);
            self.hold(&mut user);
            let _ = seen.push(Seen {
                id: user.id,
                back,
                height,
                // How much of the picture they fill, at 1 m, where the sides and the top of
                // the view cut nothing off.
                area: inside(person, w).then(|| at_one_metre(person)),
            });
            users.push(user);
        }
        self.people = people;
        // Remember this frame's users (the oldest make room for the new), and when each of
        // their joints was last found.
        for u in users.iter() {
            let k = match self.last.iter().position(|m| m.user.id == u.id) {
                Some(k) => k,
                None => {
                    if self.last.is_full() {
                        self.last.remove(0);
                    }
                    let _ = self.last.push(Memory {
                        user: u.clone(),
                        found_s: [f64::NEG_INFINITY; MAX_JOINTS],
                        back: Vector3::z(),
                        height_mm: None,
                        whole_s: u.skeleton.time_s,
                        velocity: Vector3::zeros(),
                        area: None,
                    });
                    self.last.len() - 1
                }
            };
            let m = &mut self.last[k];
            // From their skeleton of the last frame, before it is replaced.
            let (velocity, last_s) = (
                moving(&m.user.skeleton, &u.skeleton, m.velocity),
                m.user.skeleton.time_s,
            );
            m.user.clone_from(u);
            if let Some(seen) = seen.iter().find(|s| s.id == u.id) {
                m.whole_s = u.skeleton.time_s;
                m.velocity = velocity;
                m.back = seen.back;
                if let Some(a) = seen.area {
                    let dt = (u.skeleton.time_s - last_s).clamp(0.0, 1.0);
                    let kept = m.area.map_or(a, |k| k * (1.0 - AREA_FADE_S * dt));
                    m.area = Some(a.max(kept));
                }
                if let Some(h) = seen.height {
                    m.height_mm = Some(m.height_mm.map_or(h, |k| k + HEIGHT_GAIN * (h - k)));
                }
            }
            for (found_s, j) in m.found_s.iter_mut().zip(&u.skeleton.joints) {
                if j.confidence > HELD {
                    *found_s = u.skeleton.time_s;
                }
            }
        }
    }
}

/// A user's last skeleton (with what was held), when each joint was last found, which way
/// their back was turned, how tall they stood in the frames that showed them whole, when they
/// were last seen not hidden in part, and how fast their torso was moving across then (sensor
/// mm a second).
struct Memory {
    user: TrackedUser,
    found_s: [f64; MAX_JOINTS],
    back: Vector3<f64>,
    height_mm: Option<f64>,
    whole_s: f64,
    velocity: Vector3<f64>,
    /// The most of them a frame has shown, fading ([`AREA_FADE_S`]): their pixels at 1 m
    /// (pixels times depth in metres squared).
    area: Option<f64>,
}

/// What a frame showed of a user not hidden in part: which way their back was turned, their
/// height where seen whole, and their pixels at 1 m where the view's edges cut none off.
struct Seen {
    id: u32,
    back: Vector3<f64>,
    height: Option<f64>,
    area: Option<f64>,
}

/// Whether a person is clear of the sides and the top of a view `w` pixels wide.
fn inside(person: &Person, w: usize) -> bool {
    person.rows.0 >= EDGE_ROWS && person.columns.0 >= EDGE_ROWS && person.columns.1 + EDGE_ROWS < w
}

/// How much of the picture a person fills, as if at 1 m: their pixels times their depth in
/// metres squared.
fn at_one_metre(person: &Person) -> f64 {
    person.pixels as f64 * (person.centroid.z / 1000.0).powi(2)
}

/// The most a user has shown of themselves (their pixels at 1 m) fades by this share a second:
/// nothing in front of them shows more of them, so the most is kept, and a body turning side on
/// shows less of itself for good reason.
const AREA_FADE_S: f64 = 0.2;

/// The share of a frame's own speed that goes into the speed kept.
const VELOCITY_GAIN: f64 = 0.3;
/// Faster than this (mm a second across the floor) is no one walking or dancing: a torso
/// that jumped between two pieces of a body.
const VELOCITY_MAX_MM_S: f64 = 3000.0;

/// How fast a torso moves across the floor (sensor x and z, mm a second), from one frame's
/// skeleton to the next, smoothed into `kept`.
fn moving(before: &SkeletonFrame, now: &SkeletonFrame, kept: Vector3<f64>) -> Vector3<f64> {
    let torso = joint("torso");
    let dt = now.time_s - before.time_s;
    let (Some(a), Some(b)) = (before.joints.get(torso), now.joints.get(torso)) else {
        return kept;
    };
    if !(dt > 0.0 && dt <= 0.2) || a.confidence <= 0.0 || b.confidence <= 0.0 {
        return Vector3::zeros();
    }
    let mut v = (super::to_sensor(&b.position) - super::to_sensor(&a.position)) / dt;
    v.y = 0.0;
    if v.norm() > VELOCITY_MAX_MM_S {
        return kept;
    }
    kept + (v - kept) * VELOCITY_GAIN
}

/// Someone is hidden in part where this many of their pixels border one at least
/// [`NEARER_MM`] nearer (someone or something in front of them).
const HIDDEN_EDGE_PIXELS: usize = 10;
const NEARER_MM: u16 = 250;
/// Beside someone nearer, a structured-light sensor measures nothing over the shadow their
/// edge casts from its projector, this share of the focal length wide at most (a baseline of
/// 7.5 cm, depths 1.5 m and 3.5 m: 3% of it); the nearer one is looked for across it.
const SHADOW_SHARE: f64 = 0.03;
/// ... and what shows of them is under this share of the most they have shown (their pixels
/// at 1 m, [`AREA_FADE_S`]; turned side on, a body shows about two thirds of itself facing the
/// sensor).
const HIDDEN_SHARE: f64 = 0.6;
/// For this long after they were last seen not hidden, their skeleton is held; then what is
/// seen of them stands again.
const HIDDEN_S: f64 = 1.0;
/// The confidence of every joint of a skeleton held so.
const HIDDEN_CONFIDENCE: f32 = 0.3;

/// A head the top of the view cuts this wide (mm) is cut off: a crown just touching the top is
/// narrower there (a head 16 cm across cut 1.5 cm below its crown is 10 cm wide at the cut).
const CUT_CROWN_MM: f64 = 100.0;

/// The share of a frame's height, seen whole, that goes into the height kept.
const HEIGHT_GAIN: f64 = 0.1;

/// The height taken for someone the top of the view cuts off who has not been seen whole: an
/// adult's (the mean of men's and women's, about 1.75 m and 1.62 m), mm. What is seen of them
/// is the least it can be.
const ADULT_MM: f64 = 1700.0;

/// The share of a frame's own reading of the turn that goes into the turn kept (the rest is
/// the last frame's): the reading wavers with the arms crossing the torso's band.
const TURN_GAIN: f64 = 0.3;

/// How long a joint found in one frame is held, moving with the torso, through frames where it
/// is not (a hand passing in front of the body, a frame of noise), and at what confidence.
const HOLD_S: f64 = 0.3;
const HELD: f32 = 0.5;

impl Extrema {
    /// A person walking behind another shows only their legs below the other's arm, or their
    /// head above a shoulder, for a few frames, and a skeleton read from that puts the torso at
    /// the knees. Where someone seen within [`HIDDEN_S`] now shows too little of themselves
    /// ([`HIDDEN_SHARE`]) beside something nearer ([`Extrema::behind_something`]), their
    /// last skeleton is held, moved on at the speed their torso had, each joint at
    /// [`HIDDEN_CONFIDENCE`]; and how far it moved (sensor mm).
    fn hidden_in_part(
        &self,
        info: &DepthInfo,
        frame: &DepthFrame,
        floor: Option<Plane>,
        person: &Person,
    ) -> Option<(TrackedUser, Vector3<f64>)> {
        floor?;
        let m = self.last.iter().find(|m| m.user.id == person.id)?;
        let area = m.area?;
        let now = frame.time_s;
        let dt = now - m.user.skeleton.time_s;
        let fresh = (0.0..=HIDDEN_S).contains(&(now - m.whole_s)) && dt > 0.0;
        if !fresh {
            return None;
        }
        if at_one_metre(person) >= HIDDEN_SHARE * area
            || !self.behind_something(info, frame, person)
        {
            return None;
        }
        let moved = m.velocity * dt;
        let mut user = m.user.clone();
        user.skeleton.time_s = now;
        for j in user
            .skeleton
            .joints
            .iter_mut()
            .filter(|j| j.confidence > 0.0)
        {
            j.position = to_performer(&(super::to_sensor(&j.position) + moved));
            j.confidence = j.confidence.min(HIDDEN_CONFIDENCE);
        }
        Some((user, moved))
    }

    /// Whether at least [`HIDDEN_EDGE_PIXELS`] of a person's pixels border one [`NEARER_MM`]
    /// nearer.
    fn behind_something(&self, info: &DepthInfo, frame: &DepthFrame, person: &Person) -> bool {
        let (w, h) = (usize::from(frame.width), usize::from(frame.height));
        let labels = self.segmenter.labels();
        let depth = &frame.depth_mm;
        let (r0, r1) = person.rows;
        let (c0, c1) = person.columns;
        let gap = (info.intrinsics.fx * SHADOW_SHARE).ceil() as usize;
        let nearer = |k: usize, d: u16| {
            labels[k] != person.label && depth[k] > 0 && depth[k].saturating_add(NEARER_MM) < d
        };
        // Across: the first pixel measured past the shadow, if within `gap`.
        let across = |v: usize, u: usize, d: u16, step: isize| {
            (1..=gap as isize)
                .map(|k| u as isize + step * k)
                .take_while(|&x| x >= 0 && (x as usize) < w)
                .map(|x| v * w + x as usize)
                .find(|&k| depth[k] > 0)
                .is_some_and(|k| nearer(k, d))
        };
        let mut edge = 0;
        for v in r0..=r1 {
            for u in c0..=c1 {
                let i = v * w + u;
                if labels[i] != person.label {
                    continue;
                }
                let d = depth[i];
                let beside = |k: usize| labels[k] != person.label;
                if (u > 0 && beside(i - 1) && across(v, u, d, -1))
                    || (u + 1 < w && beside(i + 1) && across(v, u, d, 1))
                    || (v > 0 && nearer(i - w, d))
                    || (v + 1 < h && nearer(i + w, d))
                {
                    edge += 1;
                    if edge >= HIDDEN_EDGE_PIXELS {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Where a joint was found recently and is only guessed now, it stays where it was found,
    /// carried along by the torso, for up to [`HOLD_S`]: a limb the extremities lose for a few
    /// frames does not jump to its resting guess and back.
    fn hold(&self, user: &mut TrackedUser) {
        let Some(m) = self.last.iter().find(|m| m.user.id == user.id) else {
            return;
        };
        let now = user.skeleton.time_s;
        let torso = joint("torso");
        let moved = user.skeleton.joints[torso].position - m.user.skeleton.joints[torso].position;
        let last = m.user.skeleton.joints.iter().zip(&m.found_s);
        for (j, (before, &found_s)) in user.skeleton.joints.iter_mut().zip(last) {
            if j.confidence < HELD && before.confidence >= HELD && now - found_s <= HOLD_S {
                j.position = before.position + moved;
                j.confidence = HELD;
            }
        }
    }
}

impl Extrema {
    /// The skeleton of one person from their extremities and their silhouette, the way their
    /// back is turned, and their height where the view shows them whole (mm).
    fn pose(
        &self,
        info: &DepthInfo,
        frame: &DepthFrame,
        floor: Option<Plane>,
        person: &Person,
        start: usize,
        extrema: &[usize],
    ) -> (TrackedUser, Vector3<f64>, Option<f64>) {
        let w = usize::from(frame.width);
        let labels = self.segmenter.labels();
        let paths = Paths {
            previous: &self.previous,
            info,
            frame,
            start,
        };
        let at = |i: usize, behind: f64| paths.at(i, behind);
        let middle = at(start, BEHIND_MM);
        let mut points: heapless::Vec<(usize, Point3<f64>), EXTREMA> = heapless::Vec::new();
        for &i in extrema.iter().take(EXTREMA) {
            let _ = points.push((i, at(i, BEHIND_MM)));
        }
        // Heights from the person's lowest to highest extent: the person's top is their
        // highest point; their soles are on the floor under them (where it is known: their
        // feet may be below the view, and the last few centimetres above the floor are never
        // theirs), or at the bottom of their pixels.
        let top_y = points.iter().map(|(_, p)| p.y).fold(middle.y, f64::max);
        let mut bottom = info.point(
            ((person.columns.0 + person.columns.1) / 2) as f64,
            person.rows.1 as f64,
            middle.z,
        );
        if let Some(f) = floor {
            bottom.y = (middle - f.normal * f.height_mm(&middle)).y;
        }
        // A leg that runs out of the bottom of the view ends at the view's edge, not in a foot.
        let h = usize::from(frame.height);
        let cut = |i: usize| i / w + EDGE_ROWS >= h;
        let first_height = (top_y - bottom.y).max(500.0);
        let mut used = [false; EXTREMA];
        // The head: of the extremities well above the middle, the one nearest the body's axis
        // (a hand raised to wave is higher, but off to the side).
        let head = points
            .iter()
            .enumerate()
            .filter(|(_, (_, p))| {
                (p.x - middle.x).abs() < 0.25 * first_height
                    && p.y > middle.y + HEAD_ABOVE * first_height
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
        // The top of the head, not of a hand raised above it.
        let top_y = head.map_or(top_y, |k| points[k].1.y);
        let seen_height = (top_y - bottom.y).max(500.0);
        // Near the sensor the view cuts off the head: the height is what the person stood when
        // seen whole, or an adult's, and no less than what is seen.
        let top_cut = person.rows.0 < EDGE_ROWS && {
            // Across the top row, wider than a crown just touching it.
            let u = head.map_or((person.columns.0 + person.columns.1) / 2, |k| {
                points[k].0 % w
            });
            let mm_per_px = middle.z / info.intrinsics.fx;
            span(labels, w, person.label, person.rows.0, u, person.columns)
                .is_some_and(|(a, b)| (b - a + 1) as f64 * mm_per_px >= CUT_CROWN_MM)
        };
        // What the frames before kept of this user: their height, their turn.
        let memory = self.last.iter().find(|m| m.user.id == person.id);
        let kept = memory.and_then(|m| m.height_mm);
        let height = if top_cut {
            seen_height.max(kept.unwrap_or(ADULT_MM))
        } else {
            seen_height
        };
        let top_y = if top_cut { bottom.y + height } else { top_y };
        let low = bottom.y + height / 3.0;
        let mut feet: heapless::Vec<usize, EXTREMA> = heapless::Vec::new();
        for k in 0..points.len() {
            if !used[k] && points[k].1.y < low && feet.len() < 2 {
                used[k] = true;
                // Its foot is below the view, on the floor where the floor is known; without
                // one, the leg is read as hanging.
                if !cut(points[k].0) || floor.is_some() {
                    let _ = feet.push(k);
                }
            }
        }
        let mut hands: heapless::Vec<usize, EXTREMA> = heapless::Vec::new();
        for (k, _) in used
            .iter()
            .enumerate()
            .take(points.len())
            .filter(|(_, u)| !**u)
        {
            if hands.len() < 2 {
                let _ = hands.push(k);
            }
        }
        let figure = Figure {
            labels,
            frame,
            info,
            person,
        };
        let back = backwards(figure, self.segmenter.points(), &middle, bottom.y, height);
        // Steadied by the turn of the frames before.
        let back = memory.map_or(back, |m| {
            (m.back * (1.0 - TURN_GAIN) + back * TURN_GAIN).normalize()
        });
        // The performer faces the sensor, turned as their torso shows: their left is the
        // sensor's right (−X) turned with them. Of two hands or feet, the left is the one
        // farther that way from the middle: a foot put forward in a stance turned 45° can be
        // on the other side of the other in X alone.
        let left_dir = Vector3::new(-back.z, 0.0, back.x);
        let leftness = |k: usize| (points[k].1 - middle).dot(&left_dir);
        let by_side = |ks: &[usize]| -> (Option<usize>, Option<usize>) {
            match ks {
                [] => (None, None),
                [k] if leftness(*k) > 0.0 => (Some(*k), None),
                [k] => (None, Some(*k)),
                [a, b, ..] if leftness(*a) >= leftness(*b) => (Some(*a), Some(*b)),
                [a, b, ..] => (Some(*b), Some(*a)),
            }
        };
        let (left_hand, right_hand) = by_side(&hands);
        let (left_foot, right_foot) = by_side(&feet);
        // Proportions from the top, for what the silhouette does not show.
        let top = Point3::new(middle.x, top_y, middle.z);
        let place = |across: f64, down: f64| {
            Point3::new(top.x - across * height, top.y - down * height, middle.z)
        };
        let found = |k: Option<usize>| k.map(|k| points[k].0);
        let body = found(head)
            .and_then(|crown| Silhouette::measure(figure, crown, start, height, bottom.y));
        let inward = |i: usize, mm: f64, behind: f64| paths.inward(i, mm, behind);
        let head_radius = HEAD_RADIUS * height;
        let mut s = SkeletonFrame::empty(Profile::Nite, frame.time_s, person.id);
        let mut set = |name: &str, p: Point3<f64>, confidence: f32| {
            s.joints[joint(name)] = JointSample {
                confidence,
                ..JointSample::tracked(to_performer(&p))
            };
        };
        set("torso", at(start, TORSO_BEHIND * height), 0.8);
        let crown = found(head);
        match &body {
            Some(b) => set("head", b.head, 0.8),
            None => set(
                "head",
                crown.map_or(place(0.0, 0.07), |i| inward(i, head_radius, head_radius)),
                if crown.is_some() { 0.8 } else { 0.4 },
            ),
        }
        let (neck, shoulders, upper) = match body.as_ref().and_then(|b| b.upper) {
            Some((neck, shoulders)) => (neck, shoulders, 0.7),
            None => (
                place(0.0, 0.17),
                [place(0.11, 0.19), place(-0.11, 0.19)],
                0.5,
            ),
        };
        set("neck", neck, upper);
        set("left_shoulder", shoulders[0], upper);
        set("right_shoulder", shoulders[1], upper);
        let (hips, lower) = match body.as_ref().and_then(|b| b.hips) {
            Some(hips) => (hips, 0.7),
            // The legs do not part in view (a body turned, or side on): either side of the
            // middle, across the body as it is turned.
            None => {
                let mut pelvis = at(start, HIP_BEHIND * height);
                pelvis.y = bottom.y + HIP_UP * height;
                let left = left_dir * (HIP_HALF * height);
                ([pelvis + left, pelvis - left], 0.5)
            }
        };
        set("left_hip", hips[0], lower);
        set("right_hip", hips[1], lower);
        for (hand, elbow, k, shoulder) in [
            ("left_hand", "left_elbow", found(left_hand), shoulders[0]),
            ("right_hand", "right_elbow", found(right_hand), shoulders[1]),
        ] {
            match k {
                Some(i) => {
                    let wrist = inward(i, HAND_IN * height, HAND_BEHIND * height);
                    set(hand, wrist, 0.8);
                    let arm = (FOREARM * height, UPPER_ARM * height);
                    let behind = LIMB_BEHIND * height;
                    set(elbow, paths.bend(i, (&wrist, &shoulder), arm, behind), 0.6);
                }
                // Not an extremity: most often the arm hangs by the body, the hand in front
                // of the thigh.
                None => {
                    let down =
                        |share: f64| shoulder - nalgebra::Vector3::new(0.0, share * height, 0.0);
                    set(hand, down(HANG_HAND), 0.4);
                    set(elbow, down(HANG_ELBOW), 0.4);
                }
            }
        }
        // A knee is read along its leg, from the foot to the hip, as far behind the surface as
        // any limb's joint.
        let (behind, leg) = (LIMB_BEHIND * height, (SHANK * height, THIGH * height));
        for (foot, knee, k, hip) in [
            ("left_foot", "left_knee", found(left_foot), hips[0]),
            ("right_foot", "right_knee", found(right_foot), hips[1]),
        ] {
            match k {
                // Below the view: on the floor, under where the leg leaves it.
                Some(i) if cut(i) => {
                    let mut p = at(i, behind);
                    p.y = bottom.y + FOOT_CUT_UP * height;
                    set(foot, p, 0.5);
                    set(knee, paths.bend(i, (&p, &hip), leg, behind), 0.5);
                }
                Some(i) => {
                    let other = [left_foot, right_foot]
                        .into_iter()
                        .flatten()
                        .map(|k| points[k].0)
                        .find(|&k| k != i);
                    let reach = FOOT_REACH * height;
                    let top = bottom.y + FOOT_TOP * height;
                    let p = foot_seen(figure, self.segmenter.points(), (i, other), reach, top)
                        .map(|seen| seen + back * (FOOT_DEEP * height))
                        .unwrap_or_else(|| {
                            // Behind the toes, towards the body's back.
                            let toes = inward(i, FOOT_IN * height, 0.0);
                            let mut p = toes + back * (FOOT_BEHIND * height);
                            p.y = (bottom.y + FOOT_UP * height).min(p.y);
                            p
                        });
                    set(foot, p, 0.8);
                    set(knee, paths.bend(i, (&p, &hip), leg, behind), 0.6);
                }
                None => {
                    let down = |share: f64| hip - nalgebra::Vector3::new(0.0, share * height, 0.0);
                    set(foot, down(HANG_FOOT), 0.4);
                    set(knee, down(HANG_KNEE), 0.4);
                }
            }
        }
        let user = TrackedUser {
            id: person.id,
            skeleton: s,
        };
        // Seen whole: nothing of them at the top of the view, their soles on the floor or in
        // view.
        let whole =
            person.rows.0 >= EDGE_ROWS && (floor.is_some() || person.rows.1 + EDGE_ROWS < h);
        (user, back, whole.then_some(seen_height))
    }
}

/// The shortest paths over a person's surface back to their middle, as the last Dijkstra from
/// the middle left them, walked from an extremity.
struct Paths<'a> {
    previous: &'a [u32],
    info: &'a DepthInfo,
    frame: &'a DepthFrame,
    /// The middle's pixel, where every path ends.
    start: usize,
}

impl Paths<'_> {
    /// The point seen at pixel `k`, `behind` mm behind the surface.
    fn at(&self, k: usize, behind: f64) -> Point3<f64> {
        let w = usize::from(self.frame.width);
        self.info.point(
            (k % w) as f64,
            (k / w) as f64,
            f64::from(self.frame.depth_mm[k]) + behind,
        )
    }

    /// The path from `i` back to the middle, `i` first: each pixel, its surface point, and the
    /// length walked from `i` to it.
    fn walk(&self, i: usize) -> impl Iterator<Item = (usize, Point3<f64>, f64)> + '_ {
        let mut next = Some(i);
        let (mut steps, mut walked, mut last) = (0usize, 0.0, self.at(i, 0.0));
        std::iter::from_fn(move || {
            let k = next?;
            let before = self.previous[k] as usize;
            steps += 1;
            next =
                (before != k && k != self.start && steps < self.previous.len()).then_some(before);
            let p = self.at(k, 0.0);
            walked += (p - last).norm();
            last = p;
            Some((k, p, walked))
        })
    }

    /// The joint midway down a limb (an elbow, a knee): of the path from the limb's tip `i` to
    /// where it passes nearest the limb's root (the shoulder, the hip), the point whose distances
    /// from the limb's `end` (the wrist, the ankle) and `root` are nearest the lengths `(lower,
    /// upper)` of the limb's two segments; `behind` mm behind the surface.
    fn bend(
        &self,
        i: usize,
        (end, root): (&Point3<f64>, &Point3<f64>),
        (lower, upper): (f64, f64),
        behind: f64,
    ) -> Point3<f64> {
        // In one walk: the best point so far, kept each time the path comes nearer the root.
        let tip = self.at(i, behind);
        let (mut so_far, mut nearest) = ((f64::INFINITY, tip), (f64::INFINITY, tip));
        for (k, _, _) in self.walk(i) {
            let p = self.at(k, behind);
            let from_root = (p - root).norm();
            let cost = ((p - end).norm() - lower).powi(2) + (from_root - upper).powi(2);
            if cost < so_far.0 {
                so_far = (cost, p);
            }
            if from_root < nearest.0 {
                nearest = (from_root, so_far.1);
            }
        }
        nearest.1
    }

    /// The first point of the path from `i` at least `mm` from the surface point at `i` (a
    /// straight distance, which the sensor's noise does not lengthen), `behind` mm behind the
    /// surface.
    fn inward(&self, i: usize, mm: f64, behind: f64) -> Point3<f64> {
        let tip = self.at(i, 0.0);
        let mut last = i;
        for (k, p, _) in self.walk(i) {
            last = k;
            if (p - tip).norm() >= mm {
                break;
            }
        }
        self.at(last, behind)
    }
}

/// The band of the torso whose visible surface gives the body's turn, as shares of the height
/// above the soles (the belly to the chest, below the arms of a body at rest), and how far to
/// either side of the middle, as a share of the height (wider is an arm).
const TURN_BAND: (f64, f64) = (0.5, 0.7);
const TURN_HALF_WIDTH: f64 = 0.13;

/// The middle of what the sensor sees of the foot whose tip is at pixel `tip` (the other
/// foot's at `other`): the mean of the person's points within `reach` mm of the tip, no higher
/// than `top` (sensor y), nearer this tip than the other. `None` where fewer than
/// [`FOOT_PIXELS`] are seen.
fn foot_seen(
    figure: Figure<'_>,
    points: &[Point3<f64>],
    (tip, other): (usize, Option<usize>),
    reach: f64,
    top: f64,
) -> Option<Point3<f64>> {
    let Figure {
        labels,
        frame,
        info,
        person,
    } = figure;
    let w = usize::from(frame.width);
    let (centre, other) = (points[tip], other.map(|k| points[k]));
    let r = (info.intrinsics.fx * reach / centre.z.max(1.0)).ceil() as usize;
    let (u, v) = (tip % w, tip / w);
    let rows = v.saturating_sub(r).max(person.rows.0)..=(v + r).min(person.rows.1);
    let columns = u.saturating_sub(r).max(person.columns.0)..=(u + r).min(person.columns.1);
    let (mut sum, mut n) = (Vector3::zeros(), 0usize);
    for y in rows {
        for x in columns.clone() {
            let i = y * w + x;
            if labels[i] != person.label || frame.depth_mm[i] == 0 {
                continue;
            }
            let p = points[i];
            let d = (p - centre).norm();
            if p.y > top || d > reach || other.is_some_and(|o| (p - o).norm() < d) {
                continue;
            }
            sum += p.coords;
            n += 1;
        }
    }
    (n >= FOOT_PIXELS).then(|| Point3::from(sum / n as f64))
}

/// The direction, across the floor, from the front of the body to its back (sensor space,
/// unit): the normal of the line the torso's visible surface makes seen from above, fitted to
/// its points between [`TURN_BAND`]'s heights, the one of the two that points away from the
/// sensor (the performer faces it). Straight away from the sensor when the torso shows too
/// little to tell.
fn backwards(
    figure: Figure<'_>,
    points: &[Point3<f64>],
    middle: &Point3<f64>,
    sole_y: f64,
    height: f64,
) -> Vector3<f64> {
    let Figure {
        labels,
        frame,
        person,
        ..
    } = figure;
    let w = usize::from(frame.width);
    let (lo, hi) = (sole_y + TURN_BAND.0 * height, sole_y + TURN_BAND.1 * height);
    let half = TURN_HALF_WIDTH * height;
    let (mut n, mut sx, mut sz, mut sxx, mut sxz, mut szz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for v in person.rows.0..=person.rows.1 {
        for u in person.columns.0..=person.columns.1 {
            let i = v * w + u;
            if labels[i] != person.label {
                continue;
            }
            let p = points[i];
            if p.y < lo || p.y > hi || (p.x - middle.x).abs() > half {
                continue;
            }
            n += 1.0;
            (sx, sz) = (sx + p.x, sz + p.z);
            (sxx, sxz, szz) = (sxx + p.x * p.x, sxz + p.x * p.z, szz + p.z * p.z);
        }
    }
    let away = Vector3::new(0.0, 0.0, 1.0);
    if n < 20.0 {
        return away;
    }
    let (mx, mz) = (sx / n, sz / n);
    let (cxx, cxz, czz) = (sxx / n - mx * mx, sxz / n - mx * mz, szz / n - mz * mz);
    // The major axis of the points seen from above runs across the body.
    let angle = 0.5 * (2.0 * cxz).atan2(cxx - czz);
    let across = Vector3::new(angle.cos(), 0.0, angle.sin());
    let back = Vector3::new(-across.z, 0.0, across.x);
    if back.z < 0.0 { -back } else { back }
}

/// Sizes of the body as shares of its height (crown to soles), for a body of ordinary
/// proportions: the head's radius where the outline cannot be read; how far the middle of the
/// hand is from the fingertips and of the foot from the toes; and how far behind the surface
/// the sensor sees lie the torso's joints (neck, torso), the hips (deep in the pelvis), the
/// limbs' (shoulders, elbows, knees), the hand's and the foot's.
const HEAD_RADIUS: f64 = 0.06;
/// The forearm's and the upper arm's lengths (wrist to elbow, elbow to shoulder), as
/// anthropometry gives them (Drillis and Contini's segment lengths, 1966: 0.146 and 0.186 of
/// the height). The elbow is where the arm's surface stands these from the wrist and the
/// shoulder, the knee likewise: a bent limb's shortest path cuts the inside of the bend, so a
/// share of the path's length falls short of the joint.
const FOREARM: f64 = 0.146;
const UPPER_ARM: f64 = 0.186;
/// The shank's and the thigh's (ankle to knee, knee to hip): 0.246 and 0.245 in the same table.
/// The shank is taken a little longer, as the foot joint rigmap places lies lower than most rigs'
/// ankles (chosen on the tuned and the development takes: knees within 10 cm 76% and 49% at
/// 0.246, 74% and 52% at 0.26).
const SHANK: f64 = 0.26;
const THIGH: f64 = 0.245;
/// A person of more pixels than this (one standing 2.5 m from a sensor at 320×240 fills about
/// 4700) has their surface walked on every other pixel of every other row.
const LATTICE_PIXELS: usize = 8000;
/// Where a limb that is no extremity hangs below its shoulder or hip, in shares of the height:
/// the elbow and the hand of an arm by the body, the knee and the foot of a leg.
const HANG_ELBOW: f64 = 0.19;
const HANG_HAND: f64 = 0.33;
const HANG_KNEE: f64 = 0.25;
const HANG_FOOT: f64 = 0.44;
const HAND_IN: f64 = 0.1;
const FOOT_IN: f64 = 0.04;
const TORSO_BEHIND: f64 = 0.065;
const HIP_BEHIND: f64 = 0.055;
const LIMB_BEHIND: f64 = 0.03;
const HAND_BEHIND: f64 = 0.02;
/// The foot lies this share of the height behind the toes, towards the body's back (the toes
/// point the way the body faces), and no higher than `FOOT_UP` above the soles.
const FOOT_BEHIND: f64 = 0.1;
const FOOT_UP: f64 = 0.07;
/// The foot's pixels are those within `FOOT_REACH` of its tip and no higher than `FOOT_TOP`
/// above the soles (nearer its own tip than the other foot's). The foot joint (NiTE's is the
/// ankle) lies `FOOT_DEEP` behind the middle of what the sensor sees of them, towards the
/// body's back: the heel is hidden behind the toes and the instep. Where fewer than
/// `FOOT_PIXELS` are seen, the joint is placed from the toes alone (`FOOT_BEHIND`, `FOOT_UP`).
const FOOT_REACH: f64 = 0.15;
const FOOT_TOP: f64 = 0.07;
const FOOT_DEEP: f64 = 0.04;
const FOOT_PIXELS: usize = 6;
/// A foot below the view stands on the floor under the leg's last pixels, its joint this share
/// of the height above the soles (NiTE's foot is the ankle). Near the sensor (1.5 m) the view
/// cuts the legs off above the ankles; hung below the hip instead, the feet of CMU's
/// bend-and-scoop were within 10 cm in 48% of the frames, stood on the floor 54% (3% and 7%
/// of the height above it: 52%, 55%).
const FOOT_CUT_UP: f64 = 0.05;
/// Where the legs do not part in view, the hips stand this share of the height either side of
/// the middle, across the body as it is turned, and `HIP_UP` above the soles; where they part,
/// `ABOVE_CROTCH` above the crotch. The bodies rigmap is scored on put the hip joints between
/// 0.45 and 0.53 of the height (their rigs disagree); these are the middle, as anatomy has it
/// (the hip joint's centre about half the height up).
const HIP_HALF: f64 = 0.06;
const HIP_UP: f64 = 0.49;
const ABOVE_CROTCH: f64 = 0.03;

/// What a person's outline shows of their head, neck, shoulders and hips, read row by row
/// down from the crown: the head is widest at its middle, the neck narrowest below it, the
/// shoulders where the outline widens again, the hips above the gap between the legs.
struct Silhouette {
    head: Point3<f64>,
    /// The neck and the shoulders (left, right), where the outline widens below the neck.
    upper: Option<(Point3<f64>, [Point3<f64>; 2])>,
    /// The hips (left, right), where the legs part.
    hips: Option<[Point3<f64>; 2]>,
}

/// The narrowest a head is, as a share of the height (a tuft of hair or a hat's crown is
/// narrower).
const MIN_HEAD: f64 = 0.07;

/// Where the legs part, as shares of the height above the soles.
const CROTCH: (f64, f64) = (0.36, 0.56);

/// Columns of gap a row of the outline may have and still be one row (sensor dropouts).
const GAP: usize = 1;

/// The row `v` of `label`'s outline through column `u` (or the nearest of theirs within a few
/// columns): its first and last columns.
fn span(
    labels: &[u32],
    w: usize,
    label: u32,
    v: usize,
    u: usize,
    columns: (usize, usize),
) -> Option<(usize, usize)> {
    let (c0, c1) = columns;
    let row = &labels[v * w..(v + 1) * w];
    let seed = (0..=4usize).find_map(|d| {
        [u.checked_sub(d), Some(u + d)]
            .into_iter()
            .flatten()
            .find(|&c| c >= c0 && c <= c1 && row[c] == label)
    })?;
    let (mut left, mut right) = (seed, seed);
    let (mut c, mut misses) = (seed, 0);
    while c > c0 && misses <= GAP {
        c -= 1;
        if row[c] == label {
            (left, misses) = (c, 0);
        } else {
            misses += 1;
        }
    }
    (c, misses) = (seed, 0);
    while c < c1 && misses <= GAP {
        c += 1;
        if row[c] == label {
            (right, misses) = (c, 0);
        } else {
            misses += 1;
        }
    }
    Some((left, right))
}

/// One person as the frame shows them: the segmentation's labels, the depth, the sensor.
#[derive(Clone, Copy)]
struct Figure<'a> {
    labels: &'a [u32],
    frame: &'a DepthFrame,
    info: &'a DepthInfo,
    person: &'a Person,
}

impl Silhouette {
    /// Reads the outline of `figure` down from its `crown` pixel, its `middle` pixel the
    /// centre of its points, `height` mm tall with soles at `sole_y`.
    fn measure(
        figure: Figure<'_>,
        crown: usize,
        middle: usize,
        height: f64,
        sole_y: f64,
    ) -> Option<Silhouette> {
        let Figure {
            labels,
            frame,
            info,
            person,
        } = figure;
        let w = usize::from(frame.width);
        let label = person.label;
        let (uc, vc) = (crown % w, crown / w);
        let (um, vm) = (middle % w, middle / w);
        if vm <= vc + 8 {
            return None;
        }
        let z = f64::from(frame.depth_mm[middle]);
        let mm_per_px = z / info.intrinsics.fx;
        // The body's axis from the crown down to the middle, and on down.
        let axis = |v: usize| -> usize {
            let t = (v.min(vm) - vc) as f64 / (vm - vc) as f64;
            (uc as f64 + t * (um as f64 - uc as f64)).round() as usize
        };
        let width = |v: usize| {
            span(labels, w, label, v, axis(v), person.columns).map(|(a, b)| (a, b, b - a + 1))
        };
        // The head's widest row: going down from the crown, the widest before the outline
        // narrows into the neck (arms out at the shoulders are wider, but below the neck).
        let upper_half = vc + (vm - vc) / 2;
        let mut head_row_w: Option<(usize, usize)> = None;
        for v in vc..=upper_half {
            let Some((_, _, n)) = width(v) else { continue };
            match head_row_w {
                Some((_, m)) if 20 * n < 17 * m && m as f64 * mm_per_px >= MIN_HEAD * height => {
                    break;
                }
                Some((_, m)) if n <= m => {}
                _ => head_row_w = Some((v, n)),
            }
        }
        let (head_row, head_w) = head_row_w?;
        let head_radius_mm = (0.5 * head_w as f64 * mm_per_px).clamp(0.03 * height, 0.08 * height);
        let r_px = (head_w / 2).max(1);
        let point = |u: f64, v: usize, behind: f64| -> Point3<f64> {
            let i = v * w + (u.round().max(0.0) as usize).min(w - 1);
            let d = f64::from(frame.depth_mm[i]);
            // Where the sensor has nothing there, the middle's depth.
            let d = if d > 0.0 && labels[i] == label { d } else { z };
            info.point(u, v as f64, d + behind)
        };
        let (h0, h1, _) = width(head_row)?;
        let head = point(0.5 * (h0 + h1) as f64, head_row, head_radius_mm);
        // The performer faces the sensor: their left is the sensor's right, −X, which is the
        // image's right unless the image is mirrored.
        let left_is_right = info.point(1.0, 0.0, 1000.0).x < info.point(0.0, 0.0, 1000.0).x;
        let sides =
            |lo: Point3<f64>, hi: Point3<f64>| if left_is_right { [hi, lo] } else { [lo, hi] };
        // The neck: the narrowest row below the head's widest; the shoulders: where the
        // outline is half again as wide as the neck.
        let mut neck = None;
        let mut shoulder_row = None;
        for v in head_row + head_w / 4..vm {
            let Some((_, _, n)) = width(v) else { continue };
            let narrowest = neck.map_or(usize::MAX, |(_, m)| m);
            if n < narrowest && 5 * n < 4 * head_w {
                neck = Some((v, n));
            } else if neck.is_some() && 2 * n >= 3 * narrowest {
                shoulder_row = Some(v);
                break;
            }
        }
        let upper = neck
            .zip(shoulder_row)
            .and_then(|((neck_row, neck_w), shoulder_row)| {
                let (n0, n1, _) = width(neck_row)?;
                let neck_u = 0.5 * (n0 + n1) as f64;
                // The shoulders a little below the outline's shoulder line, inside it by an
                // arm's half-width: of the rows there and a head lower (where raised arms have
                // left the chest), the narrower.
                let below = (shoulder_row + r_px / 2).min(vm);
                let chest = (shoulder_row + 2 * r_px).min(vm);
                let arm = 0.5 * neck_w as f64;
                let (s0, s1, _) = width(below)?;
                let (c0, c1, _) = width(chest)?;
                let lo = (neck_u - s0 as f64 - arm).min(neck_u - c0 as f64);
                let hi = (s1 as f64 - neck_u - arm).min(c1 as f64 - neck_u);
                let neck = point(neck_u, shoulder_row, TORSO_BEHIND * height);
                let shoulders = sides(
                    point(neck_u - lo.max(0.0), below, LIMB_BEHIND * height),
                    point(neck_u + hi.max(0.0), below, LIMB_BEHIND * height),
                );
                Some((neck, shoulders))
            });
        // The hips: at the first row below the middle where the legs part, each in
        // the middle of its leg.
        let h = usize::from(frame.height);
        let last = person.rows.1.min(h - 1);
        let hips = (vm..last)
            .find(|&v| {
                let row = &labels[v * w..(v + 1) * w];
                !(um.saturating_sub(1)..=(um + 1).min(w - 1)).any(|c| row[c] == label)
            })
            .filter(|&crotch| {
                // Where the legs part is between a third and a little over half the height up
                // (lower, the legs overlap in view down to the knees or below).
                let up = info.point(um as f64, crotch as f64, z).y - sole_y;
                (CROTCH.0 * height..=CROTCH.1 * height).contains(&up)
            })
            .and_then(|crotch| {
                let hip_row = crotch.max(vm);
                let leg = (crotch + 2).min(last);
                let row = &labels[leg * w..(leg + 1) * w];
                let (c0, c1) = person.columns;
                let a = (c0..um).rev().find(|&c| row[c] == label)?;
                let b = (um..=c1).find(|&c| row[c] == label)?;
                let a = span(labels, w, label, leg, a, (c0, um))?;
                let b = span(labels, w, label, leg, b, (um, c1))?;
                let hip = |u: f64| {
                    let mut p = point(u, hip_row, HIP_BEHIND * height);
                    p.y += ABOVE_CROTCH * height;
                    p
                };
                Some(sides(
                    hip(0.5 * (a.0 + a.1) as f64),
                    hip(0.5 * (b.0 + b.1) as f64),
                ))
            });
        Some(Silhouette { head, upper, hips })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::track::test_info as info;

    #[test]
    fn a_bent_arms_elbow_is_the_point_of_its_path_its_lengths_put_nearest() {
        // An arm bent at a right angle, 2 m away, as the shortest path over its surface runs:
        // from the fingertips along the forearm, across the inside of the bend (a diagonal
        // cutting the corner by 8 pixels each way), up the upper arm to the shoulder.
        let info = info();
        let mut frame = DepthFrame::new(320, 240);
        let w = 320;
        let mut path = Vec::new();
        for u in (100..=140).rev() {
            path.push(150 * w + u); // the fingertips at u = 140, the forearm leftwards
        }
        let corner_cut = 8;
        path.truncate(path.len() - corner_cut);
        for k in 1..=corner_cut {
            path.push((150 - k) * w + 100 + corner_cut - k);
        }
        for v in (110..150 - corner_cut).rev() {
            path.push(v * w + 100); // the upper arm, up to the shoulder at v = 110
        }
        for &i in &path {
            frame.depth_mm[i] = 2000;
        }
        let mut previous = vec![0u32; w * 240];
        for pair in path.windows(2) {
            previous[pair[0]] = pair[1] as u32;
        }
        let start = *path.last().unwrap();
        previous[start] = start as u32;
        let paths = Paths {
            previous: &previous,
            info: &info,
            frame: &frame,
            start,
        };
        let at = |u: usize, v: usize| info.point(u as f64, v as f64, 2000.0);
        let (wrist, shoulder, elbow) = (at(130, 150), at(100, 110), at(100, 150));
        let lengths = ((elbow - wrist).norm(), (elbow - shoulder).norm());
        let found = paths.bend(path[0], (&wrist, &shoulder), lengths, 0.0);
        // No point of the path is nearer the elbow than the middle of the cut, 4 pixels in
        // from the corner each way; the bend is there, within a pixel (7 mm at 2 m).
        let nearest = (at(104, 146) - elbow).norm();
        assert!(
            (found - elbow).norm() < nearest + 8.0,
            "{found} for {elbow}"
        );
        // A longer forearm and a shorter upper arm put it up the upper arm.
        let px = elbow.z / info.intrinsics.fx;
        let longer = (lengths.0 + 10.0 * px, lengths.1 - 10.0 * px);
        let up = paths.bend(path[0], (&wrist, &shoulder), longer, 0.0);
        let (u, v) = info.pixel(&up).unwrap();
        assert!(u.round() == 100.0 && (130.0..142.0).contains(&v), "{u} {v}");
    }
}
