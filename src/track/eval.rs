//! Scores a tracker against a synthetic take's truth (`rigmap track-eval`).
//!
//! Per frame, each true person seen (at least [`MIN_PIXELS`] pixels of them in the label
//! plane where the sensor measured a depth: someone beyond its range is out of view) is
//! matched with the tracked user whose torso is nearest theirs, within 0.6 m, nearest
//! pairs first, each tracked user used once (so someone walking past in front of a person
//! hidden behind them is not taken for that person). Per nite joint of a matched person: the
//! distance from the truth, in millimetres. The measure of Shotton et al. (CVPR 2011): the fraction of true joints
//! estimated within 10 cm, counting every joint of a person seen but not found as a miss. Also
//! the mean and median error of the joints found, the fraction of (frame, person seen) pairs
//! found, identity swaps (a person's tracked id changing between two frames in which they were
//! found), frames with a phantom (a user who is no one), and the tracker's time per frame.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use nalgebra::Point3;

use super::{TrackedUser, Tracker, to_sensor};
use crate::depth::paced::Frames;
use crate::depth::picture::FAR_MM;
use crate::depth::rdepth::Reader;
use crate::depth::{DepthError, DepthFrame, DepthInfo};
use crate::skeleton::Profile;
use crate::source::follow::{Follow, Follower};
use crate::source::tracked::LOST_AFTER_S;

/// Fewer labelled pixels with a depth than this, and a person counts as out of view.
pub const MIN_PIXELS: usize = 500;
/// A tracked user farther than this from a person (torso to torso) is not them.
pub const MATCH_MM: f64 = 600.0;

#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    Depth(#[from] DepthError),
    #[error("{0}: a depth recording without ground truth (make one with `rigmap synth`)")]
    NoTruth(String),
}

/// Errors of one joint (or all), summed up.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Score {
    /// The share of true joints estimated within 10 cm; NaN (`null` in JSON) with none counted.
    pub within_10cm: f64,
    pub median_mm: f64,
    pub mean_mm: f64,
    /// The mean of estimate minus truth over the joints found, in the sensor's frame (x to its
    /// left, y up, z away from it), millimetres: the tracker's bias, where it has one.
    pub bias_mm: [f64; 3],
    /// True joints counted (found or not).
    pub count: usize,
    /// How much the estimate shakes: over the joints found in three frames in a row, the
    /// median distance between the estimate's change of speed and the truth's (the second
    /// difference of each, millimetres a frame a frame): 0 for a tracker that moves exactly as
    /// the person does, more for one that jitters or jumps.
    pub jitter_mm: f64,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Report {
    pub recording: String,
    pub tracker: String,
    pub frames: usize,
    pub overall: Score,
    pub joints: BTreeMap<String, Score>,
    /// The same, over only the true joints inside the sensor's view: their point falls inside
    /// the picture and within the sensor's range ([`FAR_MM`]). Shotton et al. do not count a
    /// joint invisible in the image against a tracker; here a joint hidden behind the body
    /// still counts, only one outside the picture (the feet and the head of someone 1.5 m
    /// away, below and above a Kinect's 45° view) does not.
    pub in_frame: Score,
    pub joints_in_frame: BTreeMap<String, Score>,
    pub found_fraction: f64,
    /// The share of frames in which the tracker reports someone who is no one: a user whose
    /// torso is farther than [`MATCH_MM`] from every true person's (a piece of wall, a table).
    pub phantom_fraction: f64,
    pub id_swaps: usize,
    /// Each time someone came into view (first, or again after being out of view or hidden),
    /// how long until the tracker found them, seconds (until they left, or the end, when it
    /// never did); the slowest, and the share found within half a second.
    pub acquisitions: usize,
    pub slowest_acquisition_s: f64,
    pub acquired_within_half_s: f64,
    pub ms_per_frame: f64,
}

#[derive(Default)]
struct Tally {
    errors: Vec<f64>,
    jitter: Vec<f64>,
    offset: nalgebra::Vector3<f64>,
    count: usize,
    within: usize,
}

impl Tally {
    fn score(&mut self) -> Score {
        let n = self.errors.len();
        Score {
            within_10cm: if self.count == 0 {
                f64::NAN
            } else {
                self.within as f64 / self.count as f64
            },
            median_mm: median(&mut self.errors).unwrap_or(f64::NAN),
            mean_mm: if n == 0 {
                f64::NAN
            } else {
                self.errors.iter().sum::<f64>() / n as f64
            },
            bias_mm: if n == 0 {
                [f64::NAN; 3]
            } else {
                (self.offset / n as f64).into()
            },
            count: self.count,
            jitter_mm: median(&mut self.jitter).unwrap_or(f64::NAN),
        }
    }
}

/// Pictures of the frames a tracker did worst on.
#[derive(Debug, Clone, Default)]
pub struct Pictures<'a> {
    /// The worst frame, truth (white) and estimate (red) drawn over each other.
    pub worst: Option<&'a Path>,
    /// The `count` worst frames, each as `worst-RANK-frame-N.png` in this folder: truth (white)
    /// on the left, the estimate (red) on the right, over the same depth.
    pub dir: Option<&'a Path>,
    pub count: usize,
}

impl Pictures<'_> {
    fn wanted(&self) -> usize {
        match (self.worst, self.dir) {
            (None, None) => 0,
            (_, Some(_)) => self.count.max(1),
            (Some(_), None) => 1,
        }
    }
}

/// A frame a tracker did badly on, kept for its picture.
struct Worst {
    seq: usize,
    mean_mm: f64,
    frame: DepthFrame,
    labels: Vec<u8>,
    /// The tracker's own segmentation (its k-th person as k), where it has one.
    tracked: Option<Vec<u8>>,
    truth: Vec<BTreeMap<String, [f64; 3]>>,
    estimate: Vec<BTreeMap<String, [f64; 3]>>,
}

/// A true person's nite joints, if they are in view (`pixels`: each label's pixel count).
fn in_sight<'a>(
    person: &'a crate::depth::rdepth::TruthUser,
    pixels: &[usize; 256],
) -> Option<&'a BTreeMap<String, [f64; 3]>> {
    (pixels[usize::from(person.id)] >= MIN_PIXELS)
        .then(|| person.joints.get(Profile::Nite.name()))
        .flatten()
}

/// Whether a true joint (sensor space, mm) lies inside the sensor's view: its pixel inside the
/// picture and its depth within the sensor's range.
fn in_frame(info: &DepthInfo, p: &Point3<f64>) -> bool {
    p.z <= FAR_MM
        && info.pixel(p).is_some_and(|(u, v)| {
            (0.0..f64::from(info.width)).contains(&u) && (0.0..f64::from(info.height)).contains(&v)
        })
}

/// A frame's error, for the worst frames, where someone in view was not found.
const MISSED_MM: f64 = 1e9;

/// Runs `tracker` over every frame of the recording at `path`, and draws the frames it did
/// worst on as `pictures` asks (the depth, each person tinted, the true skeletons in white and
/// the tracker's in red; frames where someone in view was not found first).
pub fn evaluate(
    path: &Path,
    tracker: &mut dyn Tracker,
    pictures: &Pictures<'_>,
) -> Result<Report, EvalError> {
    let keep = pictures.wanted();
    let mut reader = Reader::open(path)?;
    if !reader.has_truth() {
        return Err(EvalError::NoTruth(path.display().to_string()));
    }
    let info = reader.info().clone();
    let nite = Profile::Nite.skeleton();
    let torso = nite
        .joints
        .iter()
        .position(|j| j.name == "torso")
        .unwrap_or(0);
    let mut frame = DepthFrame::new(info.width, info.height);
    let mut users: Vec<TrackedUser> = Vec::with_capacity(8);
    let mut per_joint: Vec<Tally> = nite.joints.iter().map(|_| Tally::default()).collect();
    let mut overall = Tally::default();
    let mut per_joint_in: Vec<Tally> = nite.joints.iter().map(|_| Tally::default()).collect();
    let mut overall_in = Tally::default();
    let (mut seen, mut found, mut swaps, mut frames) = (0usize, 0usize, 0usize, 0usize);
    let (mut phantom_frames, mut truth_frames) = (0usize, 0usize);
    let mut last_id: BTreeMap<u8, u32> = BTreeMap::new();
    // Who is in view, who has come into view and is not yet found (since when), and how long
    // each such wait lasted.
    let mut in_view: std::collections::BTreeSet<u8> = std::collections::BTreeSet::new();
    let mut waiting: BTreeMap<u8, f64> = BTreeMap::new();
    let mut delays: Vec<f64> = Vec::new();
    let mut end_s = 0.0;
    let mut tracking_s = 0.0;
    let mut pixels = [0usize; 256];
    // Per (person, joint): the frame, estimate and truth of the last two frames it was found in.
    type Found = Option<(usize, Point3<f64>, Point3<f64>)>;
    let mut moves: BTreeMap<(u8, usize), [Found; 2]> = BTreeMap::new();
    let mut worst: Vec<Worst> = Vec::new();
    while reader.next_frame(&mut frame)? {
        frames += 1;
        let start = Instant::now();
        tracker.track(&info, &frame, &mut users);
        tracking_s += start.elapsed().as_secs_f64();
        // A person's pixels the sensor measured: one beyond its range, or in its shadow, is
        // not in view however much of the picture they fill.
        pixels.fill(0);
        for (&l, &d) in reader.labels().iter().zip(&frame.depth_mm) {
            if d > 0 {
                pixels[usize::from(l)] += 1;
            }
        }
        end_s = frame.time_s;
        let Some(truth) = reader.truth() else {
            continue;
        };
        let point = |p: &[f64; 3]| Point3::new(p[0], p[1], p[2]);
        // Each person in view with the tracked user nearest them, nearest pairs first.
        let in_sight = |person| in_sight(person, &pixels);
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (i, person) in truth.users.iter().enumerate() {
            let Some(t) = in_sight(person).and_then(|j| j.get(nite.joints[torso].name)) else {
                continue;
            };
            for (k, u) in users.iter().enumerate() {
                let s = u.skeleton.joints[torso];
                let d = (to_sensor(&s.position) - point(t)).norm();
                if s.confidence > 0.0 && d <= MATCH_MM {
                    pairs.push((d, i, k));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Someone no one is near, in view or not.
        let phantom = users.iter().any(|u| {
            let s = to_sensor(&u.skeleton.joints[torso].position);
            !truth.users.iter().any(|person| {
                person
                    .joints
                    .get(Profile::Nite.name())
                    .and_then(|j| j.get(nite.joints[torso].name))
                    .is_some_and(|t| (s - point(t)).norm() <= MATCH_MM)
            })
        });
        phantom_frames += usize::from(phantom);
        truth_frames += 1;
        let mut match_of: Vec<Option<usize>> = vec![None; truth.users.len()];
        let mut taken = vec![false; users.len()];
        for &(_, i, k) in &pairs {
            if match_of[i].is_none() && !taken[k] {
                match_of[i] = Some(k);
                taken[k] = true;
            }
        }
        let (mut frame_sum, mut frame_count) = (0.0, 0usize);
        // A person in view whom the tracker did not find makes the frame worse than any error.
        let mut missed = false;
        let now = frame.time_s;
        for (i, person) in truth.users.iter().enumerate() {
            if pixels[usize::from(person.id)] < MIN_PIXELS {
                // Out of view: a wait for them that never ended counts in full.
                if let Some(since) = waiting.remove(&person.id) {
                    delays.push(now - since);
                }
                in_view.remove(&person.id);
                continue;
            }
            if in_view.insert(person.id) {
                waiting.insert(person.id, now);
            }
            let Some(joints) = in_sight(person) else {
                continue;
            };
            seen += 1;
            let matched = match_of[i].map(|k| &users[k]);
            missed |= matched.is_none();
            if let Some(u) = matched {
                found += 1;
                if let Some(since) = waiting.remove(&person.id) {
                    delays.push(now - since);
                }
                if let Some(&before) = last_id.get(&person.id)
                    && before != u.id
                {
                    swaps += 1;
                }
                last_id.insert(person.id, u.id);
            }
            for (j, joint) in nite.joints.iter().enumerate() {
                let Some(t) = joints.get(joint.name) else {
                    continue;
                };
                // Every joint in the first two, those in view in the other two as well.
                let inside = in_frame(&info, &point(t));
                let mut tallies = [
                    (&mut per_joint[j], true),
                    (&mut overall, true),
                    (&mut per_joint_in[j], inside),
                    (&mut overall_in, inside),
                ];
                for (tally, _) in tallies.iter_mut().filter(|t| t.1) {
                    tally.count += 1;
                }
                let Some(u) = matched else { continue };
                let s = u.skeleton.joints[j];
                if s.confidence <= 0.0 {
                    continue;
                }
                let (estimate, true_at) = (to_sensor(&s.position), point(t));
                let offset = estimate - true_at;
                let e = offset.norm();
                frame_sum += e;
                frame_count += 1;
                let seq = frames - 1;
                let this = (seq, estimate, true_at);
                let shake = match moves.get(&(person.id, j)) {
                    Some(&[Some(a), Some(b)]) if a.0 + 2 == seq && b.0 + 1 == seq => {
                        let second = |x: Point3<f64>, y: Point3<f64>, z: Point3<f64>| {
                            z.coords - 2.0 * y.coords + x.coords
                        };
                        Some((second(a.1, b.1, this.1) - second(a.2, b.2, this.2)).norm())
                    }
                    _ => None,
                };
                let m = moves.entry((person.id, j)).or_default();
                *m = [m[1], Some(this)];
                for (tally, _) in tallies.iter_mut().filter(|t| t.1) {
                    tally.jitter.extend(shake);
                    tally.errors.push(e);
                    tally.offset += offset;
                    if e <= 100.0 {
                        tally.within += 1;
                    }
                }
            }
        }
        let mean = if missed {
            MISSED_MM
        } else {
            frame_sum / frame_count.max(1) as f64
        };
        let beats = worst.len() < keep || worst.last().is_some_and(|w| mean > w.mean_mm);
        if keep > 0 && (frame_count > 0 || missed) && beats {
            if worst.len() == keep {
                worst.pop();
            }
            let at = worst.partition_point(|w| w.mean_mm >= mean);
            worst.insert(
                at,
                Worst {
                    seq: frames - 1,
                    mean_mm: mean,
                    frame: frame.clone(),
                    labels: reader.labels().to_vec(),
                    tracked: tracker.labels().map(|(regions, people)| {
                        regions
                            .iter()
                            .map(|r| {
                                people
                                    .iter()
                                    .position(|p| p == r)
                                    .map_or(0, |k| k as u8 + 1)
                            })
                            .collect()
                    }),
                    truth: truth
                        .users
                        .iter()
                        .filter_map(|u| u.joints.get(Profile::Nite.name()).cloned())
                        .collect(),
                    estimate: users.iter().map(TrackedUser::sensor_joints).collect(),
                },
            );
        }
    }
    // Still waiting at the end: a failure if it has lasted longer than half a second (a wait
    // the take cut short says nothing).
    delays.extend(
        waiting
            .values()
            .map(|since| end_s - since)
            .filter(|&d| d > 0.5),
    );
    use crate::depth::picture;
    let draw = |w: &Worst, truth: bool, estimate: bool| {
        // The truth's people tinted under the truth, the tracker's own under its estimate.
        let labels = match (&w.tracked, truth) {
            (Some(t), false) => &t[..],
            _ => &w.labels[..],
        };
        let mut rgb = picture::rgb(&w.frame, (!labels.is_empty()).then_some(labels));
        for t in w.truth.iter().filter(|_| truth) {
            picture::skeleton(&mut rgb, &info, Profile::Nite, t, [255, 255, 255]);
        }
        for e in w.estimate.iter().filter(|_| estimate) {
            picture::skeleton(&mut rgb, &info, Profile::Nite, e, [255, 0, 0]);
        }
        rgb
    };
    if let (Some(png), Some(w)) = (pictures.worst, worst.first()) {
        picture::write_rgb(png, info.width, info.height, &draw(w, true, true))?;
    }
    if let Some(dir) = pictures.dir {
        std::fs::create_dir_all(dir).map_err(crate::depth::DepthError::io(dir))?;
        let row = 3 * usize::from(info.width);
        for (rank, w) in worst.iter().enumerate() {
            let (left, right) = (draw(w, true, false), draw(w, false, true));
            let mut both = Vec::with_capacity(2 * left.len());
            for (l, r) in left.chunks(row).zip(right.chunks(row)) {
                both.extend_from_slice(l);
                both.extend_from_slice(r);
            }
            let file = dir.join(format!("worst-{}-frame-{}.png", rank + 1, w.seq));
            picture::write_rgb(&file, 2 * info.width, info.height, &both)?;
        }
    }
    Ok(Report {
        recording: path.display().to_string(),
        tracker: tracker.name().to_string(),
        frames,
        overall: overall.score(),
        joints: nite
            .joints
            .iter()
            .zip(per_joint.iter_mut())
            .map(|(j, t)| (j.name.to_string(), t.score()))
            .collect(),
        in_frame: overall_in.score(),
        joints_in_frame: nite
            .joints
            .iter()
            .zip(per_joint_in.iter_mut())
            .map(|(j, t)| (j.name.to_string(), t.score()))
            .collect(),
        found_fraction: if seen == 0 {
            0.0
        } else {
            found as f64 / seen as f64
        },
        phantom_fraction: if truth_frames == 0 {
            0.0
        } else {
            phantom_frames as f64 / truth_frames as f64
        },
        id_swaps: swaps,
        acquisitions: delays.len(),
        slowest_acquisition_s: delays.iter().copied().fold(0.0, f64::max),
        acquired_within_half_s: if delays.is_empty() {
            1.0
        } else {
            delays.iter().filter(|&&d| d <= 0.5).count() as f64 / delays.len() as f64
        },
        ms_per_frame: if frames == 0 {
            0.0
        } else {
            1000.0 * tracking_s / frames as f64
        },
    })
}

/// How steady a tracker's skeletons are on a recording without truth (a real sensor's): every
/// user it saw, and the one the service would follow ([`Follow`], as `[source] follow` says,
/// chosen frame by frame by the service's own rule); per nite bone, its median length and the
/// share of the user's frames in which it stays within 10% of it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Steadiness {
    pub recording: String,
    pub tracker: String,
    pub frames: usize,
    /// Frames in which the tracker saw anyone.
    pub frames_with_users: usize,
    /// Distinct ids the tracker gave.
    pub ids: usize,
    /// The rule that chose who is followed: `"first"`, `"nearest"` or a user id.
    pub follow: String,
    /// The user followed in most frames: their id, the frames they were seen in, the longest
    /// run of frames in a row, and their bones (as in [`UserSteadiness`]).
    pub followed: Option<u32>,
    pub followed_frames: usize,
    pub longest_run: usize,
    pub bones: Vec<(String, f64, f64)>,
    /// Every user seen, by id.
    pub users: Vec<UserSteadiness>,
    pub ms_per_frame: f64,
}

/// One user of a [`Steadiness`] report.
#[derive(Debug, Clone, serde::Serialize)]
pub struct UserSteadiness {
    pub id: u32,
    /// The frames they were seen in, and the most in a row.
    pub frames: usize,
    pub longest_run: usize,
    /// The frames in which they were the one followed.
    pub followed_frames: usize,
    /// The median distance of their torso from the sensor, metres.
    pub distance_m: f64,
    /// Per bone: (name, median length mm, share of frames within 10% of it).
    pub bones: Vec<(String, f64, f64)>,
}

/// Runs `tracker` over every frame of the depth file at `path` (any form rigmap reads) and
/// measures how steady its skeletons are ([`Steadiness`]), following whom `follow` says.
pub fn steadiness(
    path: &Path,
    tracker: &mut dyn Tracker,
    follow: Follow,
) -> Result<Steadiness, EvalError> {
    use crate::depth::{Playback, Read, open_file};
    let mut source = open_file(
        path,
        Playback {
            speed: 0.0,
            looping: false,
        },
    )?;
    let info = source.info().clone();
    let mut frame = DepthFrame::new(info.width, info.height);
    let mut users: Vec<TrackedUser> = Vec::with_capacity(8);
    let mut follower = Follower::new(follow, LOST_AFTER_S);
    let nite = Profile::Nite.skeleton();
    let torso = nite.joints.iter().position(|j| j.name == "torso");
    let mut each: BTreeMap<u32, Seen> = BTreeMap::new();
    let (mut frames, mut frames_with_users) = (0, 0);
    let mut tracking_s = 0.0;
    loop {
        match source.read(&mut frame, std::time::Duration::from_secs(5))? {
            Read::Frame => {}
            Read::Waiting => continue,
            Read::Ended => break,
        }
        let start = Instant::now();
        tracker.track(&info, &frame, &mut users);
        tracking_s += start.elapsed().as_secs_f64();
        // Who is followed, as the service's depth source chooses ([`crate::source::tracked`]).
        let now = frame.time_s;
        for u in &users {
            let off_axis = torso.map(|t| u.skeleton.joints[t].position.x.abs());
            follower.seen(u.id, now, off_axis, &mut |_| {});
        }
        follower.tick(now, &mut |_| {});
        frames += 1;
        frames_with_users += usize::from(!users.is_empty());
        for u in &users {
            let s = each
                .entry(u.id)
                .or_insert_with(|| Seen::new(nite.bones.len()));
            // A run goes on from the frame before, or starts again.
            s.run = if s.last_frame + 1 == frames {
                s.run + 1
            } else {
                1
            };
            s.last_frame = frames;
            s.frames += 1;
            s.longest_run = s.longest_run.max(s.run);
            s.followed_frames += usize::from(follower.followed() == Some(u.id));
            if let Some(t) = torso.map(|t| &u.skeleton.joints[t])
                && t.confidence > 0.0
            {
                s.distances_m.push(to_sensor(&t.position).z / 1000.0);
            }
            for (k, bone) in nite.bones.iter().enumerate() {
                let (a, b) = (u.skeleton.joints[bone.head], u.skeleton.joints[bone.tail]);
                if a.confidence > 0.0 && b.confidence > 0.0 {
                    s.lengths[k].push(1000.0 * (a.position - b.position).norm());
                }
            }
        }
    }
    let users: Vec<UserSteadiness> = each
        .into_iter()
        .map(|(id, mut s)| UserSteadiness {
            id,
            frames: s.frames,
            longest_run: s.longest_run,
            followed_frames: s.followed_frames,
            distance_m: median(&mut s.distances_m).unwrap_or(f64::NAN),
            bones: nite
                .bones
                .iter()
                .zip(&mut s.lengths)
                .filter_map(|(bone, l)| {
                    let m = median(l)?;
                    let steady = l.iter().filter(|&&x| (x - m).abs() <= 0.1 * m).count();
                    Some((bone.name.to_string(), m, steady as f64 / l.len() as f64))
                })
                .collect(),
        })
        .collect();
    // The user followed in most frames (of two as often, the one seen in more).
    let followed = users
        .iter()
        .filter(|u| u.followed_frames > 0)
        .max_by_key(|u| (u.followed_frames, u.frames));
    Ok(Steadiness {
        recording: path.display().to_string(),
        tracker: tracker.name().to_string(),
        frames,
        frames_with_users,
        ids: users.len(),
        follow: follow.to_string(),
        followed: followed.map(|u| u.id),
        followed_frames: followed.map_or(0, |u| u.frames),
        longest_run: followed.map_or(0, |u| u.longest_run),
        bones: followed.map_or_else(Vec::new, |u| u.bones.clone()),
        ms_per_frame: if frames == 0 {
            0.0
        } else {
            1000.0 * tracking_s / frames as f64
        },
        users,
    })
}

/// What [`steadiness`] gathers of one user.
struct Seen {
    frames: usize,
    /// The frames in a row up to the last they were seen in (counting from 1).
    run: usize,
    last_frame: usize,
    longest_run: usize,
    followed_frames: usize,
    distances_m: Vec<f64>,
    /// Per nite bone, its length in each frame both its joints were placed.
    lengths: Vec<Vec<f64>>,
}

impl Seen {
    fn new(bones: usize) -> Seen {
        Seen {
            frames: 0,
            run: 0,
            last_frame: 0,
            longest_run: 0,
            followed_frames: 0,
            distances_m: Vec::new(),
            lengths: vec![Vec::new(); bones],
        }
    }
}

/// The median of `values` (sorting them), if there are any.
fn median(values: &mut [f64]) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::depth::DepthInfo;
    use crate::depth::rdepth::{Truth, TruthUser, Writer};
    use crate::skeleton::frame::{JointSample, SkeletonFrame};

    /// Every joint of the one person, at time `t`: 2 m away, walking across at 1 m/s.
    fn joints_at(t: f64) -> Vec<(&'static str, Point3<f64>)> {
        Profile::Nite
            .skeleton()
            .joints
            .iter()
            .enumerate()
            .map(|(k, j)| (j.name, Point3::new(1000.0 * t, 40.0 * k as f64, 2000.0)))
            .collect()
    }

    /// Reports the person where they are, each joint `shake_mm` off across, to one side then
    /// the other, frame by frame.
    struct Shaking {
        shake_mm: f64,
        frames: usize,
    }

    impl Tracker for Shaking {
        fn name(&self) -> &str {
            "shaking"
        }

        fn track(&mut self, _: &DepthInfo, frame: &DepthFrame, users: &mut Vec<TrackedUser>) {
            let side = if self.frames.is_multiple_of(2) {
                1.0
            } else {
                -1.0
            };
            self.frames += 1;
            let mut s = SkeletonFrame::empty(Profile::Nite, frame.time_s, 1);
            for (k, (_, p)) in joints_at(frame.time_s).into_iter().enumerate() {
                let p = p + nalgebra::Vector3::new(side * self.shake_mm, 0.0, 0.0);
                s.joints[k] = JointSample::tracked(crate::track::to_performer(&p));
            }
            users.clear();
            users.push(TrackedUser { id: 1, skeleton: s });
        }
    }

    /// Writes a take of ten frames of the one person filling the picture, their true joints
    /// `truth(t)` at time `t`.
    fn take(path: &Path, truth: impl Fn(f64) -> Vec<(&'static str, Point3<f64>)>) {
        let info = crate::track::test_info();
        let mut w = Writer::create(path, &info, true).unwrap();
        // The person fills the frame, in view throughout.
        let labels = vec![1u8; 320 * 240];
        for k in 0..10u64 {
            let mut frame = DepthFrame::new(320, 240);
            frame.depth_mm.fill(2000);
            frame.seq = k;
            frame.time_s = k as f64 / 30.0;
            let joints = truth(frame.time_s)
                .into_iter()
                .map(|(n, p)| (n.to_string(), [p.x, p.y, p.z]))
                .collect();
            let truth = Truth {
                users: vec![TruthUser {
                    id: 1,
                    joints: BTreeMap::from([("nite".to_string(), joints)]),
                }],
            };
            w.write(&frame, Some(&labels), Some(&truth)).unwrap();
        }
        w.finish().unwrap();
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("rigmap-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn jitter_is_how_much_the_estimate_shakes_about_the_truths_own_motion() {
        let dir = scratch("jitter");
        let path = dir.join("walk.rdepth");
        take(&path, joints_at);
        let score = |shake_mm| {
            let mut t = Shaking {
                shake_mm,
                frames: 0,
            };
            evaluate(&path, &mut t, &Pictures::default()).unwrap()
        };
        // Moving exactly as the person does, however fast: no jitter (the truth is stored to
        // a thousandth of a millimetre).
        let still = score(0.0);
        assert!(still.overall.jitter_mm < 0.01, "{:?}", still.overall);
        assert_eq!(still.overall.within_10cm, 1.0);
        // 10 mm to one side, then the other: each second difference is 40 mm off the truth's.
        let shaking = score(10.0);
        assert!(
            (shaking.overall.jitter_mm - 40.0).abs() < 0.01,
            "{:?}",
            shaking.overall
        );
        assert!((shaking.joints["left_hand"].jitter_mm - 40.0).abs() < 0.01);
        assert_eq!(shaking.overall.within_10cm, 1.0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn joints_outside_the_picture_count_in_every_joint_but_not_in_those_in_view() {
        let dir = scratch("in-frame");
        let path = dir.join("close.rdepth");
        // The true feet 2 m below the sensor at 2 m away, under the picture's bottom edge (a
        // 45° view reaches 0.83 m down there); the tracker puts them where it puts the rest.
        take(&path, |t| {
            let mut joints = joints_at(t);
            for (name, p) in &mut joints {
                if name.ends_with("_foot") {
                    p.y = -2000.0;
                }
            }
            joints
        });
        let mut tracker = Shaking {
            shake_mm: 0.0,
            frames: 0,
        };
        let r = evaluate(&path, &mut tracker, &Pictures::default()).unwrap();
        assert_eq!(r.overall.count, 15 * 10);
        assert_eq!(r.in_frame.count, 13 * 10);
        assert!(
            (r.overall.within_10cm - 13.0 / 15.0).abs() < 1e-9,
            "{:?}",
            r.overall
        );
        assert_eq!(r.in_frame.within_10cm, 1.0);
        assert_eq!(r.joints["left_foot"].within_10cm, 0.0);
        assert_eq!(r.joints_in_frame["left_foot"].count, 0);
        assert!(r.joints_in_frame["left_foot"].within_10cm.is_nan());
        assert_eq!(r.joints_in_frame["left_hand"], r.joints["left_hand"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
