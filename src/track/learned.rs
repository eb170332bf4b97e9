//! rigmap's tracker: the extrema tracker's people and skeletons ([`super::extrema`]), their
//! joints then put where the body-part forest's leaves vote for them ([`super::forest`]), where
//! the votes are dense enough (the hands and the torso halfway between the two; the feet stay
//! the extrema tracker's, their sides checked against the forest's knees), and every joint
//! steadied by a One Euro filter.

use std::sync::{Arc, OnceLock};

use nalgebra::Point3;

use super::extrema::Extrema;
use super::forest::{Body, Forest, PARTS, Proposal, Scratch, Window};
use super::{TrackedUser, Tracker, to_performer, to_sensor};
use crate::depth::{DepthFrame, DepthInfo};
use crate::retarget::filter::{OneEuro, OneEuroParams};
use crate::skeleton::Profile;
use crate::skeleton::frame::JointSample;

/// The model rigmap ships (`models/`), read once.
static MODEL: &[u8] = include_bytes!("../../models/forest-v3.rmf");

/// The forest rigmap ships.
pub fn shipped() -> Arc<Forest> {
    static FOREST: OnceLock<Arc<Forest>> = OnceLock::new();
    FOREST
        .get_or_init(|| {
            // The file is part of the build, and a test reads it: it cannot be broken here.
            Arc::new(Forest::from_bytes(MODEL).expect("the shipped forest reads"))
        })
        .clone()
}

/// A joint's votes at least this dense at their mode (each vote weighs its leaf's share, over
/// the trees, times its pixel's depth in metres squared) place it; below it, the extrema
/// tracker's joint stands.
const DENSE: f32 = 1.0;

/// About this many of a person's pixels are classified: every one of a person as small, every
/// `stride`th across and down of a larger one.
const CLASSIFIED: usize = 1000;

pub struct Learned {
    extrema: Extrema,
    forest: Arc<Forest>,
    /// The person being classified's depth alone (0 elsewhere).
    body: Vec<u16>,
    scratch: Scratch,
    /// Per nite joint, who places it.
    placing: [Placing; PARTS],
    /// The nite joints of the left leg's knee and foot, then the right's.
    legs: Legs,
    last: heapless::Vec<Placed, 8>,
}

impl Default for Learned {
    fn default() -> Learned {
        Learned::new(shipped())
    }
}

impl Learned {
    pub fn new(forest: Arc<Forest>) -> Learned {
        let mut placing = [Placing::Forest; PARTS];
        let names = Profile::Nite.skeleton().joints.iter().map(|j| j.name);
        for (p, name) in placing.iter_mut().zip(names) {
            if EXTREMA_KEEPS.contains(&name) {
                *p = Placing::Extrema;
            } else if AVERAGED.contains(&name) {
                *p = Placing::Averaged;
            }
        }
        let index = |name: &str| {
            let joints = &Profile::Nite.skeleton().joints;
            // The nite profile is rigmap's own table, and has both legs.
            joints
                .iter()
                .position(|j| j.name == name)
                .expect("a nite leg joint")
        };
        Learned {
            placing,
            legs: [
                (index("left_knee"), index("left_foot")),
                (index("right_knee"), index("right_foot")),
            ],
            last: heapless::Vec::new(),
            extrema: Extrema::default(),
            forest,
            body: Vec::new(),
            scratch: Scratch::default(),
        }
    }
}

impl Learned {
    /// The people of the last frame, and per pixel which (their `label`, 0 for nobody).
    pub fn people(&self) -> (&[super::segment::Person], &[u32]) {
        self.extrema.people()
    }
}

impl Tracker for Learned {
    fn name(&self) -> &str {
        "rigmap"
    }

    fn labels(&self) -> Option<(&[u32], heapless::Vec<u32, 16>)> {
        self.extrema.labels()
    }

    fn track(&mut self, info: &DepthInfo, frame: &DepthFrame, users: &mut Vec<TrackedUser>) {
        self.extrema.track(info, frame, users);
        let n = frame.depth_mm.len();
        if self.body.len() != n {
            self.body = vec![0; n];
            self.scratch = Scratch::with_capacity(n);
        }
        let (people, labels) = self.extrema.people();
        let w = usize::from(frame.width);
        for user in users.iter_mut() {
            let Some(person) = people.iter().find(|p| p.id == user.id) else {
                continue;
            };
            if let Some(moved) = self.extrema.hidden(user.id) {
                hold_hidden(&mut self.last, user, moved);
                continue;
            }
            let (r0, r1) = person.rows;
            let (c0, c1) = person.columns;
            for v in r0..=r1 {
                for u in c0..=c1 {
                    let i = v * w + u;
                    self.body[i] = if labels[i] == person.label {
                        frame.depth_mm[i]
                    } else {
                        0
                    };
                }
            }
            let body = Body {
                depth: &self.body,
                window: Window::whole(w),
                width: w,
                height: usize::from(frame.height),
                fx: info.intrinsics.fx as f32,
                mirrored: info.mirrored,
                turn_deg: self.extrema.turn_deg(user.id).unwrap_or(0.0),
            };
            let stride = (person.pixels as f64 / CLASSIFIED as f64).sqrt().ceil() as usize;
            let point = |u: usize, v: usize, d: f64| info.point(u as f64, v as f64, d);
            let found = self.forest.joints(
                &body,
                person.rows,
                person.columns,
                stride,
                point,
                &mut self.scratch,
            );
            let k = self.last.iter().position(|m| m.id == user.id);
            let last = k.map(|k| &self.last[k]);
            let mut filters = last.map_or([OneEuro::new(STEADY); PARTS], |l| l.filters);
            feet_by_knees(user, &found, self.legs);
            let placed = place(user, &found, &self.placing, last, &mut filters);
            let memory = Placed {
                id: user.id,
                time_s: user.skeleton.time_s,
                joints: placed,
                filters,
            };
            match k {
                Some(k) => self.last[k] = memory,
                None => {
                    if self.last.is_full() {
                        self.last.remove(0);
                    }
                    let _ = self.last.push(memory);
                }
            }
            for v in r0..=r1 {
                self.body[v * w + c0..=v * w + c1].fill(0);
            }
        }
    }
}

/// Who places a joint.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Placing {
    /// The extrema tracker alone.
    Extrema,
    /// The forest, where its part is dense enough.
    Forest,
    /// Halfway between the two, where the forest's is dense enough and within
    /// [`AVERAGED_WITHIN_MM`] of the extrema tracker's; the forest's where it is dense enough
    /// and farther away; the extrema tracker's elsewhere.
    Averaged,
}

/// The joints the extrema tracker keeps: the feet, read behind the middle of the foot's pixels
/// near the floor. With a forest grown without the adventurer, on that body the forest's alone
/// put them within 10 cm in 31% of the frames against 54%; with this release's forest (its
/// varied takes), averaged with the extrema tracker's, 52% against 62% (on the validation
/// takes, of bodies the forest saw, averaged 57%, the extrema tracker's 54%).
const EXTREMA_KEEPS: [&str; 2] = ["left_foot", "right_foot"];

/// The joints the two trackers place halfway between them where they are near. Each alone errs
/// its own way (the crown and the fingertips walked to over the surface, a hand read a share of
/// the height in from them; the forest's votes, learned from four bodies' hands). With a forest
/// grown without the adventurer, on that body the hands went from 46% within 10 cm (the
/// forest's alone) to 51%, the head from 67% to 66%; on the validation takes the hands from 49%
/// to 55% and the head from 68% to 74%. Farther apart than [`AVERAGED_WITHIN_MM`], one of them
/// is lost, and the forest's stands: it is the one more often right (the extrema tracker's
/// there instead: the hands 48% on that body and 42% on the validation takes). The torso too:
/// the rigs disagree on where it is (15 cm apart), and a forest learns its training bodies'.
/// The extrema tracker's, the middle of the points, put the adventurer's within 10 cm in 76%
/// of the frames, the forest grown without it in 39%, halfway between them in 77%; on the
/// validation takes 43%, 77% and 63%. The head was averaged too, until the forest learned from
/// poses no clip has (`--vary`) and side-on bodies: this forest's own head is the nearer on
/// every set of single takes, with the filter 80.4% → 82.4% on the held-out takes, 63.3% →
/// 65.3% on the adventurer with the forest grown without it (before the filter, 58.9% →
/// 60.5% on the validation takes). Not on the crossings, whose crosser walks side on: 79.4%
/// → 77.5% over their eight sets.
const AVERAGED: [&str; 3] = ["left_hand", "right_hand", "torso"];
const AVERAGED_WITHIN_MM: f64 = 250.0;

/// Where the forest put a joint (sensor mm), if its votes are [`DENSE`] enough there.
fn dense(found: Option<Proposal>) -> Option<Point3<f64>> {
    found.filter(|f| f.density >= DENSE).map(|f| f.p.cast())
}

/// A leg's knee and foot (nite joints).
type Legs = [(usize, usize); 2];

/// The feet swap sides where together they lie this much nearer the other side's knees.
const FEET_CROSSED_MM: f64 = 50.0;

/// The extrema tracker tells its feet apart by side, across the turn the torso shows, so a
/// leg crossed over the other (a pirouette's) or a back turned to the sensor swaps them; the
/// forest's knees follow the legs. Where both knees' votes are dense enough and the two feet
/// lie nearer the other side's knees than their own, by [`FEET_CROSSED_MM`] in all, the feet
/// change sides. Before the filter, on the validation takes this took the feet from 40.5%
/// within 10 cm to 41.9%, on the body never seen (the forest grown without it) from 63.9% to
/// 65.1%, on the held-out takes from 63.7% to 63.9% (0, 10 and 20 cm: 41.6%, 41.8%, 41.0%).
fn feet_by_knees(user: &mut TrackedUser, found: &[Option<Proposal>; PARTS], legs: Legs) {
    let [(left_knee, left), (right_knee, right)] = legs;
    let (Some(left_knee), Some(right_knee)) = (dense(found[left_knee]), dense(found[right_knee]))
    else {
        return;
    };
    let joints = &mut user.skeleton.joints;
    let (Some(l), Some(r)) = (joints.get(left), joints.get(right)) else {
        return;
    };
    if l.confidence <= 0.0 || r.confidence <= 0.0 {
        return;
    }
    let (l, r) = (to_sensor(&l.position), to_sensor(&r.position));
    let own = (l - left_knee).norm() + (r - right_knee).norm();
    let crossed = (l - right_knee).norm() + (r - left_knee).norm();
    if crossed + FEET_CROSSED_MM < own {
        joints.swap(left, right);
    }
}

/// A user hidden in part behind something nearer ([`Extrema::hidden`]): what shows of them
/// is not them whole, and the forest would place their joints on it. The joints placed
/// when they were last seen are held instead, moved on as the extrema tracker moved its
/// own, at its confidence; and the filters start again when they are seen.
fn hold_hidden(last: &mut [Placed], user: &mut TrackedUser, moved: nalgebra::Vector3<f64>) {
    let Some(last) = last.iter_mut().find(|m| m.id == user.id) else {
        return;
    };
    for (j, placed) in user.skeleton.joints.iter_mut().zip(last.joints.iter_mut()) {
        let Some(p) = placed.as_mut() else { continue };
        *p += moved;
        if j.confidence > 0.0 {
            j.position = to_performer(p);
        }
    }
    last.time_s = user.skeleton.time_s;
    for f in last.filters.iter_mut() {
        f.reset();
    }
}

/// Where a user's joints were placed in the last frame they were seen, and each joint's filter.
struct Placed {
    id: u32,
    time_s: f64,
    joints: [Option<Point3<f64>>; PARTS],
    filters: [OneEuro<3>; PARTS],
}

/// Every joint passes through a One Euro filter (Casiez et al., CHI 2012), the retargeter's
/// own with its default settings (a 1 Hz cutoff at rest, rising by 10 Hz per m/s of speed;
/// positions here are millimetres): each frame's modes and extremities waver by a few
/// centimetres (the pixels that vote change), which shakes the bones between them, and a
/// joint moving fast must not lag. The release before moved a joint half the way to where it
/// was found: as steady at rest, but a hand moving at 2 m/s lagged 7 cm behind.
const STEADY: OneEuroParams = OneEuroParams {
    min_cutoff_hz: 1.0,
    beta: 0.01,
    d_cutoff_hz: 1.0,
};
/// The last frame's joints are this recent at most, or the filters start again.
const STEADY_S: f64 = 0.1;
/// A joint found this much farther than the last frame's is taken as found (a limb moved
/// fast, or it was lost there): its filter starts again from it.
const STEADY_JUMP_MM: f64 = 150.0;

/// The joints the forest finds densely enough, in place of the extrema tracker's or averaged
/// with them ([`Placing`]), each then steadied by its filter; where each was placed (sensor
/// mm).
fn place(
    user: &mut TrackedUser,
    found: &[Option<Proposal>; PARTS],
    placing: &[Placing; PARTS],
    last: Option<&Placed>,
    filters: &mut [OneEuro<3>; PARTS],
) -> [Option<Point3<f64>>; PARTS] {
    let mut placed = [None; PARTS];
    let recent = last.filter(|l| user.skeleton.time_s - l.time_s <= STEADY_S);
    let dt = recent.map_or(0.0, |l| user.skeleton.time_s - l.time_s);
    let joints = user.skeleton.joints.iter_mut().zip(found).zip(placing);
    for (k, ((j, f), &placing)) in joints.enumerate() {
        let theirs = to_sensor(&j.position);
        let forest = dense(*f).filter(|_| placing != Placing::Extrema);
        let (mut p, confidence) = match forest {
            None if j.confidence > 0.0 => (theirs, j.confidence),
            None => continue,
            Some(p) => {
                if placing == Placing::Averaged
                    && j.confidence > 0.0
                    && (p - theirs).norm() < AVERAGED_WITHIN_MM
                {
                    (theirs + (p - theirs) * 0.5, j.confidence)
                } else {
                    (p, j.confidence.max(0.8))
                }
            }
        };
        let before = recent.and_then(|l| l.joints[k]);
        if !before.is_some_and(|b| (p - b).norm() < STEADY_JUMP_MM) {
            filters[k].reset();
        }
        p = filters[k].filter_point(p, dt);
        placed[k] = Some(p);
        *j = JointSample {
            confidence,
            ..JointSample::tracked(to_performer(&p))
        };
    }
    placed
}

#[cfg(test)]
mod tests {
    use super::*;
    use sha2::Digest;

    /// The elbow's positions (sensor mm) as `place` gives them, frame by frame at 30 a
    /// second, for the forest finding it at `found(k)` in frame `k`.
    fn placed_elbow(found: impl Fn(usize) -> Point3<f32>) -> Vec<Point3<f64>> {
        let placing = [Placing::Forest; PARTS];
        let mut filters = [OneEuro::new(STEADY); PARTS];
        let mut last: Option<Placed> = None;
        let mut out = Vec::new();
        for k in 0..40 {
            let t = k as f64 / 30.0;
            let mut user = TrackedUser {
                id: 1,
                skeleton: crate::skeleton::frame::SkeletonFrame::empty(Profile::Nite, t, 1),
            };
            let mut proposals = [None; PARTS];
            proposals[ELBOW] = Some(Proposal {
                p: found(k),
                density: 2.0,
            });
            let joints = place(&mut user, &proposals, &placing, last.as_ref(), &mut filters);
            out.push(joints[ELBOW].unwrap());
            last = Some(Placed {
                id: 1,
                time_s: t,
                joints,
                filters,
            });
        }
        out
    }

    const ELBOW: usize = 4;

    #[test]
    fn a_joint_is_steady_at_rest_and_follows_a_fast_limb_closely() {
        assert_eq!(Profile::Nite.skeleton().joints[ELBOW].name, "left_elbow");
        // At rest, the votes wavering 5 mm to either side frame by frame: held within 1 mm.
        let still = placed_elbow(|k| {
            let side = if k % 2 == 0 { 5.0 } else { -5.0 };
            Point3::new(side, 1200.0, 2500.0)
        });
        for p in &still[20..] {
            assert!(p.x.abs() < 1.0, "{p:?}");
        }
        // Moving at 2 m/s across: found 15 mm behind where it is (the half-way step of the
        // release before lagged 67 mm, a whole frame's travel).
        let step = 2000.0 / 30.0;
        let moving = placed_elbow(|k| Point3::new(k as f32 * step as f32, 1200.0, 2500.0));
        for (k, p) in moving.iter().enumerate().skip(20) {
            let lag = k as f64 * step - p.x;
            assert!((0.0..25.0).contains(&lag), "frame {k}: {lag} mm behind");
        }
        // A jump farther than a limb moves in a frame is taken as found.
        let jump = placed_elbow(|k| Point3::new(if k < 20 { 0.0 } else { 400.0 }, 1200.0, 2500.0));
        assert!((jump[20].x - 400.0).abs() < 1e-3, "{:?}", jump[20]);
    }

    #[test]
    fn feet_read_on_the_wrong_sides_follow_their_knees() {
        let learned = Learned::default();
        let [(left_knee, left_foot), (right_knee, right_foot)] = learned.legs;
        // Sensor mm: x to the sensor's left, so the performer's left leg (facing it) at -x.
        let (left_x, right_x) = (-100.0, 100.0);
        let feet = |l: f64, r: f64| {
            let mut user = TrackedUser {
                id: 1,
                skeleton: crate::skeleton::frame::SkeletonFrame::empty(Profile::Nite, 0.0, 1),
            };
            user.skeleton.joints[left_foot] =
                JointSample::tracked(to_performer(&Point3::new(l, 100.0, 2500.0)));
            user.skeleton.joints[right_foot] =
                JointSample::tracked(to_performer(&Point3::new(r, 100.0, 2500.0)));
            user
        };
        let knees = |l: f32, r: f32| {
            let mut found = [None; PARTS];
            found[left_knee] = Some(Proposal {
                p: Point3::new(l, 500.0, 2500.0),
                density: 2.0,
            });
            found[right_knee] = Some(Proposal {
                p: Point3::new(r, 500.0, 2500.0),
                density: 2.0,
            });
            found
        };
        let x = |user: &TrackedUser, k: usize| to_sensor(&user.skeleton.joints[k].position).x;
        // The legs crossed (a pirouette's passé, the knees read apart by the forest), the
        // extrema tracker's feet by side: they change sides.
        let mut crossed = feet(left_x, right_x);
        feet_by_knees(
            &mut crossed,
            &knees(right_x as f32, left_x as f32),
            learned.legs,
        );
        assert!((x(&crossed, left_foot) - right_x).abs() < 1e-6);
        assert!((x(&crossed, right_foot) - left_x).abs() < 1e-6);
        // Under their own knees, or a little over to the other side (1 cm past the middle
        // each, nearer the other knees by about 1 cm in all: under 5), they stay.
        for (l, r) in [(left_x, right_x), (10.0, -10.0)] {
            let mut stay = feet(l, r);
            feet_by_knees(
                &mut stay,
                &knees(left_x as f32, right_x as f32),
                learned.legs,
            );
            assert!((x(&stay, left_foot) - l).abs() < 1e-6);
        }
        // A knee whose votes are too thin says nothing.
        let mut thin = knees(right_x as f32, left_x as f32);
        thin[left_knee] = thin[left_knee].map(|p| Proposal { density: 0.5, ..p });
        let mut kept = feet(left_x, right_x);
        feet_by_knees(&mut kept, &thin, learned.legs);
        assert!((x(&kept, left_foot) - left_x).abs() < 1e-6);
    }

    #[test]
    fn the_shipped_forest_is_the_one_its_checksum_names_and_reads() {
        let sum = include_str!("../../models/forest-v3.rmf.sha256");
        let want = sum.split_whitespace().next().unwrap();
        assert_eq!(hex::encode(sha2::Sha256::digest(MODEL)), want);
        let forest = shipped();
        assert_eq!(forest.trees(), 3);
        assert!(forest.votes(), "its leaves vote for joints");
        // Every part's offset puts its joint behind the surface, by less than a body's depth.
        for (k, o) in forest.offset_mm.iter().flatten().enumerate() {
            assert!(o[2] > 0.0 && o[2] < 200.0, "part {k}: {o:?}");
        }
    }
}
