//! People in a depth frame: connected regions standing on the floor, with ids kept over time.
//!
//! Per frame: the pixels more than 8 cm above the floor (all pixels, when no floor is known;
//! those more than 8 cm above the table the sensor stands on, when it sees one) are joined
//! into 4-connected regions wherever neighbouring depths are continuous (within 4 cm + 4% of
//! the depth). A region is a person when it is person-sized: its top 0.9–2.4 m above the floor,
//! at least 0.4 m from top to bottom (with a floor or without), at most 1.3 m across, and at
//! least as many pixels as a person 5 m away would fill, and not flat: at least 3% of its points
//! stand clearly off the plane that fits it best (a piece of wall seen between people is flat
//! but for the sensor's noise; a person's head, arms and chest are not). A region wider than a
//! person (people side by side, touching) is cut between their heads (peaks of the outline with
//! a neck and chest under them, not a hand held out), where the column between them is mostly
//! empty and each part stands on the floor. Two people known apart in the last frame, one 60 cm
//! or more behind the other, whose pixels now form one region (a hand of the one behind meets
//! the edge of the one in front), are parted again halfway between them in depth. Two people
//! seen either side of someone nearer, within 30 cm of each other in depth and no wider
//! together than anyone, are one, the part between them hidden. Someone known who bends or
//! crouches lower than anyone stands (bent over towards the sensor, their chest and their legs
//! are apart in depth by more than any region joins) is kept: the regions that are no one where
//! their walk would have taken them and within their span across, joined, if they fill as many
//! pixels as anyone and reach 0.5 m above the floor. What stands on the floor at one end of a
//! region, lower than anyone and flat on top (a table someone touches), is taken off it. A
//! region bigger than anyone (someone against a wall is one surface with it; wider than 2.6 m,
//! higher than 2.4 m, or showing the sensor over 2 m² of surface, 70% of it on one plane) is
//! taken apart again from only the pixels clearly in front of the background (each pixel's
//! farthest depth so far, which learns what stands behind a person once they have moved) or
//! clearly off the region's own plane (fitted to its points near the plane of them all: the
//! wall's; or, where that leaves most of them off it, the plane most of them lie on), so that
//! someone before a wall from the first frame, before anything behind them was seen, parts from
//! it too. So is a region a quarter of whose points lie on the plane of one bigger than anyone:
//! a piece of the same wall, cut off by someone near the sensor who stands from the floor up
//! past the top of the view.
//!
//! Ids: a person whose span across holds tracks of the last frame, all but the oldest born
//! within the last [`PIECE_S`], is someone and their pieces joined again, and keeps the
//! oldest's id ([`rejoin_pieces`]). Else each person is matched to the nearest person of the
//! last frames (by floor position, within 0.5 m of where their walk would have taken them,
//! nearest pairs first); a person not seen is remembered for [`FORGET_S`], so someone hidden
//! for a moment comes back under their own id. Someone who walks behind a nearer person and
//! comes out on the other side is still themselves: one unmatched, appearing beside a nearer
//! person, takes the id of someone remembered who vanished beside that same person, if they
//! could have walked the distance between (at [`MAX_SPEED_MM_S`]) in the time: across, the
//! width the nearer person hides more, since the part of them in sight jumps from one side to
//! the other. Only one not matched in either way is new; someone new beside someone known
//! (often a piece of them, cut off by whoever passes in front) is reported only once seen in
//! [`CONFIRM_FRAMES`] frames in a row.

use nalgebra::{Point3, Vector3};

use super::EDGE_ROWS;
use super::floor::Plane;
use crate::depth::{DepthFrame, DepthInfo};

/// How long an unseen person keeps their id.
pub const FORGET_S: f64 = 1.0;
/// The fastest anyone walks across the floor, mm a second.
pub const MAX_SPEED_MM_S: f64 = 2500.0;
/// Someone new beside someone known is reported once seen in this many frames in a row (0.1 s
/// at 30 frames a second): a region that looks like someone for a frame or two next to them
/// (a piece of them cut off by whoever passes in front) is no one. Someone new anywhere else
/// is reported at once.
pub const CONFIRM_FRAMES: u32 = 3;
/// How much of each new measure of a person's walking speed is taken in.
const VELOCITY_GAIN: f64 = 0.3;
/// Someone unseen is predicted to have walked on at their speed for at most this long.
const PREDICT_S: f64 = 0.5;
/// A person hides another when at least this much nearer the sensor.
const NEARER_MM: f64 = 300.0;
/// Two people touch in the image when at most this far apart across it, at the farther one's
/// depth.
const BESIDE_MM: f64 = 300.0;
/// A track at most this old (s), born after another's, may be a piece of that someone
/// ([`rejoin_pieces`]). Of the script's 108 crossings, the id swaps went from 36 in 19 takes to
/// 16 in 11, and on its single takes from 16 to 5, with the joints unchanged.
const PIECE_S: f64 = 1.0;
/// A piece of someone is nearer or farther than they are by less than this (mm): someone
/// behind whose legs they hide is no piece of them ([`Segmenter::attach_pieces`]).
const APART_MM: f64 = 600.0;
/// Two people either side of someone nearer may be one within this much in depth (mm)
/// ([`Segmenter::join_across`]).
const ACROSS_DEPTH_MM: f64 = 300.0;
const ABOVE_FLOOR_MM: f64 = 80.0;
const MATCH_MM: f64 = 500.0;
const MAX_WIDTH_MM: f64 = 1300.0;
/// A region showing the sensor more surface than this (mm²), most of it on one plane (this
/// share of its points, [`Segmenter::most_points_plane`]), is a wall. Of the people found
/// over 220 takes of the sweep (8902 regions in single takes, 12819 in crossings), the most
/// was 0.57 m² (a jumping jack), and three touching side by side show under 2 m², rounded;
/// a piece of the back wall behind someone 1.5 m from the sensor, 3 m² and more.
const MAX_AREA_MM2: f64 = 2.0e6;
const MOSTLY_FLAT: f64 = 0.7;
/// A region with at least this share of its points on the plane of a region bigger than
/// anyone is a piece of that surface ([`Segmenter::pieces_of_surfaces`]).
const ON_SURFACE_SHARE: f64 = 0.25;
/// 1 / 2.1² < [`ON_SURFACE_SHARE`]: see [`Segmenter::pieces_of_surfaces`].
const REACH_SPREADS: f64 = 2.1;
/// Planes tried by [`Segmenter::most_points_plane`].
const PLANE_TRIES: usize = 40;

/// The most people a frame is said to hold, as many as a depth source follows
/// ([`crate::source::follow::MAX_USERS`]).
pub const MAX_PEOPLE: usize = crate::source::follow::MAX_USERS;

/// A person found in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Person {
    pub id: u32,
    /// Their label in [`Segmenter::labels`].
    pub label: u32,
    pub pixels: usize,
    /// The mean of their points, sensor mm.
    pub centroid: Point3<f64>,
    /// Their highest point above the floor (or their height, without one), mm.
    pub top_mm: f64,
    /// Their image rows and columns, inclusive.
    pub rows: (usize, usize),
    pub columns: (usize, usize),
}

#[derive(Debug, Clone)]
struct Track {
    id: u32,
    centroid: Point3<f64>,
    /// Across the floor, mm a second (sensor x and z), smoothed.
    velocity: nalgebra::Vector2<f64>,
    /// Their image columns when last seen.
    columns: (usize, usize),
    seen_s: f64,
    /// The frames they were seen in (up to [`CONFIRM_FRAMES`]).
    frames: u32,
    /// When first seen.
    born_s: f64,
    /// Whether seen standing above a known floor (their top at least [`MIN_TOP_MM`] up): only
    /// they are kept bent low ([`Segmenter::keep_low`]). A table found as someone while no
    /// floor was known (in the first frame of a take whose floor the fit missed: a performer
    /// 1.5 m away hid most of it) is not.
    stood: bool,
}

#[derive(Debug, Clone, Default)]
struct Region {
    pixels: usize,
    sum: nalgebra::Vector3<f64>,
    /// The sum of each point times itself (p pᵀ), for the spread of the points.
    moments: nalgebra::Matrix3<f64>,
    lo_h: f64,
    hi_h: f64,
    lo_x: f64,
    hi_x: f64,
    rows: (usize, usize),
    columns: (usize, usize),
    /// The region [`Segmenter::part_known`] parted this one from (0: none): the two are two
    /// people's, and no piece of each other.
    parted_from: u32,
}

impl Region {
    fn new() -> Region {
        Region {
            lo_h: f64::INFINITY,
            hi_h: f64::NEG_INFINITY,
            lo_x: f64::INFINITY,
            hi_x: f64::NEG_INFINITY,
            rows: (usize::MAX, 0),
            columns: (usize::MAX, 0),
            ..Region::default()
        }
    }

    /// The share of the region's points (its `label` in `labels`, image `w` wide) that stand
    /// clearly off the plane that fits them best, by more than the sensor's noise there: a
    /// wall's or a door's few, a person's head, arms and chest many, even seen close up.
    fn off_plane_share(&self, label: u32, labels: &[u32], points: &[Point3<f64>], w: usize) -> f64 {
        if self.pixels < 3 {
            return 0.0;
        }
        let plane = self.plane();
        let mut off = 0usize;
        for v in self.rows.0..=self.rows.1 {
            for u in self.columns.0..=self.columns.1 {
                let i = v * w + u;
                if labels[i] == label && plane.off(&points[i]) {
                    off += 1;
                }
            }
        }
        off as f64 / self.pixels as f64
    }

    /// The surface the region shows the sensor, mm²: each pixel stands for a patch `z / fx`
    /// wide and `z / fy` high at its depth `z`.
    fn area_mm2(&self, fx: f64, fy: f64) -> f64 {
        self.moments[(2, 2)] / (fx * fy)
    }

    /// The mean of the region's points.
    fn middle(&self) -> Point3<f64> {
        Point3::from(self.sum / self.pixels.max(1) as f64)
    }

    /// The plane that fits the region's points best: the least eigenvector of their second
    /// moments, through their mean.
    fn plane(&self) -> FittedPlane {
        let mean = self.middle().coords;
        let eigen = self.spread().symmetric_eigen();
        let k = eigen.eigenvalues.imin();
        FittedPlane {
            normal: eigen.eigenvectors.column(k).into_owned(),
            mean,
            margin: off_plane_margin(mean.z),
        }
    }

    /// The second moments of the region's points about their mean (their covariance).
    fn spread(&self) -> nalgebra::Matrix3<f64> {
        let n = self.pixels.max(1) as f64;
        let mean = self.middle().coords;
        self.moments / n - mean * mean.transpose()
    }

    fn add(&mut self, p: &Point3<f64>, height: f64, u: usize, v: usize) {
        self.pixels += 1;
        self.sum += p.coords;
        self.moments += p.coords * p.coords.transpose();
        self.lo_h = self.lo_h.min(height);
        self.hi_h = self.hi_h.max(height);
        self.lo_x = self.lo_x.min(p.x);
        self.hi_x = self.hi_x.max(p.x);
        self.rows = (self.rows.0.min(v), self.rows.1.max(v));
        self.columns = (self.columns.0.min(u), self.columns.1.max(u));
    }
}

#[derive(Default)]
pub struct Segmenter {
    /// Per pixel, its region (0: none).
    labels: Vec<u32>,
    points: Vec<Point3<f64>>,
    heights: Vec<f64>,
    stack: Vec<u32>,
    regions: Vec<Region>,
    tracks: Vec<Track>,
    next_id: u32,
    /// Per pixel, the farthest depth seen there (0: none yet).
    background: Vec<u16>,
    /// Per pixel, whether it may belong to a region this frame.
    open: Vec<bool>,
    /// Whether this frame's heights are above a known floor.
    floored: bool,
    /// With no floor known, the table the sensor stands on ([`Segmenter::stand_on`]).
    table: Option<Plane>,
    /// Per pixel, whose it was in the last frame: 1 + the index in `owners` of the person
    /// reported whose region held it (0: no one's), and its depth then
    /// ([`Segmenter::keep_continuing`]).
    owner: Vec<u8>,
    owner_depth: Vec<u16>,
    /// The ids of the people reported in the last frame, at most [`MAX_OWNERS`].
    owners: heapless::Vec<u32, MAX_OWNERS>,
    /// Regions far off too small to be someone by themselves, followed to see whether they
    /// walk ([`Segmenter::find_walkers`]).
    walkers: heapless::Vec<Walker, MAX_WALKERS>,
    /// Buffers kept from frame to frame, so steady state allocates nothing.
    scratch: Scratch,
}

#[derive(Default)]
struct Scratch {
    into: Vec<u32>,
    /// The regions [`Segmenter::join_stacked`] may join.
    eligible: Vec<usize>,
    top: Vec<Option<(f64, f64)>>,
    raw: Vec<f64>,
    smooth: Vec<f64>,
    cuts: Vec<usize>,
    parts: Vec<Region>,
    pairs: Vec<(f64, usize, usize)>,
    person_done: Vec<bool>,
    track_done: Vec<bool>,
    /// Per region, whether it is bigger than anyone.
    oversized: Vec<bool>,
    /// Per region, its plane, and its points near that plane.
    planes: Vec<FittedPlane>,
    near: Vec<Region>,
    /// The regions bigger than anyone, and per region how many of its points were looked at,
    /// how many of them lie on the plane of one of those, and the last such
    /// ([`Segmenter::pieces_of_surfaces`]).
    surfaces: Vec<usize>,
    on_surface: Vec<(u32, u32, u32)>,
    /// Per region, whether its points may reach the plane of one of those.
    may_reach: Vec<bool>,
    /// Points of one region ([`Segmenter::most_points_plane`]).
    sample: Vec<Point3<f64>>,
    /// Per region, whether it is someone.
    found: Vec<bool>,
    /// Per region, how often one person's pixels meet it; and whose meet it most, how often
    /// ([`Segmenter::attach_pieces`]).
    beside: Vec<u32>,
    piece_of: Vec<(u32, u32)>,
    /// Per region and owner of the last frame, how many of its pixels were theirs then, at
    /// the same depth ([`Segmenter::keep_continuing`]).
    continuing: Vec<u32>,
    /// Per region, 1 + the index in `owners` of the person whose it is (0: no one's), for
    /// [`Segmenter::remember_owners`].
    owner_of: Vec<u8>,
    /// Per region, whether it is shaped like someone, with the pixels of someone or of a
    /// walker far off ([`Segmenter::find_walkers`]).
    shaped: Vec<bool>,
}

/// A region followed by [`Segmenter::find_walkers`]: where it was first seen and last, when
/// last, and whether it has walked.
#[derive(Debug, Clone, Copy)]
struct Walker {
    /// On the floor ([`ground`]).
    first: nalgebra::Vector2<f64>,
    last: nalgebra::Vector2<f64>,
    last_s: f64,
    walking: bool,
}

const MAX_WALKERS: usize = 8;
/// Nearer than this (mm, a Kinect v1's rated range for skeletons), everyone shows enough
/// pixels.
const WALKER_MM: f64 = 4000.0;
/// A walker far off shows at least this share of a person's pixels 5 m away.
const WALKER_SHARE: f64 = 0.5;
/// From one frame to the next, a walker moves at most this far across the floor (mm), and a
/// region followed not seen for this long (s) is forgotten.
const WALKER_STEP_MM: f64 = 300.0;
const WALKER_LOST_S: f64 = 0.3;
/// A region followed is someone once this far (mm) across the floor from where first seen:
/// at a walk (1.2 m/s), in an eighth of a second.
const WALKER_MOVED_MM: f64 = 150.0;

/// A region's plane, and how far off it a point stands clearly off it (the sensor's noise at
/// the region's depth).
#[derive(Debug, Clone, Copy)]
struct FittedPlane {
    normal: Vector3<f64>,
    mean: Vector3<f64>,
    margin: f64,
}

impl FittedPlane {
    /// In place of the plane of a region that needs none.
    const NONE: FittedPlane = FittedPlane {
        normal: Vector3::new(0.0, 0.0, 1.0),
        mean: Vector3::new(0.0, 0.0, 0.0),
        margin: 0.0,
    };

    /// How far `p` is from the plane, mm.
    fn distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&(p.coords - self.mean)).abs()
    }

    fn off(&self, p: &Point3<f64>) -> bool {
        self.distance(p) > self.margin
    }
}

/// A point stands clearly off a plane when farther from it than this many times the sensor's
/// noise at its depth, and this many millimetres.
const OFF_PLANE_NOISES: f64 = 3.0;
const OFF_PLANE_MM: f64 = 20.0;
/// A region bigger than anyone is refitted to its points within this many margins of its
/// plane.
const NEAR_PLANES: f64 = 3.0;
/// A region with fewer of its points clearly off its plane than this is flat: no one.
const MIN_OFF_PLANE_SHARE: f64 = 0.03;

/// A Kinect's depth noise at depth `z` mm (one standard deviation, mm): about 1 mm at 1 m,
/// growing with the square of the depth (Khoshelham and Elberink 2012).
fn noise_mm(z: f64) -> f64 {
    1e-6 * z * z
}

/// How far off a plane, at depth `z` mm, a point stands clearly off it (mm).
fn off_plane_margin(z: f64) -> f64 {
    OFF_PLANE_NOISES * noise_mm(z) + OFF_PLANE_MM
}

/// At most this share of a region's rows may hold it in the column where it is cut in two.
const MAX_CUT_SHARE: f64 = 0.5;
/// Each part of a region cut in two reaches down to within this of the region's lowest point.
const MAX_FEET_MM: f64 = 300.0;
/// Furniture someone touches (see [`Segmenter::take_off_furniture`]): what stands on the
/// floor starts within `FLOOR_CONTACT_MM` of it, with up to `GAP_ROWS` rows missing; a table's
/// top is lower than anyone's, and flat.
const FLOOR_CONTACT_MM: f64 = 250.0;
const GAP_ROWS: usize = 2;
const FURNITURE_TOP_MM: f64 = 900.0;
/// Two pieces cut by the view's edge are one person where their spans across overlap by this
/// share of the narrower. At 1.5 m, CMU's bend-and-scoop broke into two people for up to a
/// third of a second, 7 id swaps over the 36 held-out takes of it; joined, 3 (half the
/// narrower: 6; a fifth: 3).
const PIECES_OVERLAP: f64 = 1.0 / 3.0;
/// A piece of someone the flood fill left apart ([`Segmenter::attach_pieces`]).
const PIECE_CONTACT: u32 = 3;
const PIECE_GAP_PIXELS: usize = 2;
const PIECE_DEPTH_MM: f64 = 450.0;
const PIECE_SHARE: f64 = 0.35;
const PIECE_REACH_MM: f64 = 1000.0;
/// The top of a person (above a known floor) is at least this high.
const MIN_TOP_MM: f64 = 900.0;
/// A person's pixels reach at least this far from top to bottom, with a floor known or not: a
/// piece of someone on its own (an arm hanging from someone bent double at 1.5 m, 18 cm from
/// top to bottom and a metre above the floor) is no one. Over the 936 takes of the sweep, the
/// single takes' frames with a user who is no one went from 0.046% to 0.015%, the crossings'
/// from 0.30% to 0.28%.
const MIN_EXTENT_MM: f64 = 400.0;
/// The people of the last frame whose pixels [`Segmenter::keep_continuing`] follows.
const MAX_OWNERS: usize = 8;
/// A pixel nearer or farther than this from its depth in the last frame is no longer the same
/// surface.
const CONTINUING_MM: f64 = 100.0;
/// The share of a region's pixels that must be someone's last frame, at the same depth, for
/// the region to be theirs still.
const CONTINUING_SHARE: f64 = 0.5;
/// The top of someone known, bent or crouched ([`Segmenter::keep_low`]), is at least this high.
const LOW_TOP_MM: f64 = 500.0;
const FURNITURE_MM: f64 = 400.0;
const FLAT_TOP_MM: f64 = 60.0;
/// A head's column holds the region in this share of the rows from its top down this far (the
/// head, the neck, the chest).
const HEAD_TORSO_MM: f64 = 500.0;
const HEAD_HELD: f64 = 0.8;

/// Whether depth `d` stands clearly in front of the background depth `b` there.
fn in_front(d: u16, b: u16) -> bool {
    let (d, b) = (f64::from(d), f64::from(b));
    d > 0.0 && d < b - (60.0 + 0.03 * b)
}

/// Whether two neighbouring depths lie on one surface.
pub(super) fn continuous(a: u16, b: u16) -> bool {
    let (a, b) = (f64::from(a), f64::from(b));
    (a - b).abs() <= 40.0 + 0.04 * a.min(b)
}

impl Segmenter {
    /// Per pixel, the region it belongs to (a person's `label`), 0 for none.
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// Per pixel, the point it shows (sensor space, mm) in the last frame; meaningless where
    /// the pixel has no depth.
    pub fn points(&self) -> &[Point3<f64>] {
        &self.points
    }

    /// With no floor in view, the table the sensor stands on (people seated at it, the sensor
    /// on it): what lies on it or under it is no one. The next frames are segmented above it,
    /// until a floor is known.
    pub fn stand_on(&mut self, table: Option<Plane>) {
        self.table = table;
    }

    /// Finds the people in `frame` (at `time_s`), standing on `floor`.
    pub fn segment(
        &mut self,
        info: &DepthInfo,
        frame: &DepthFrame,
        floor: Option<Plane>,
        time_s: f64,
        people: &mut Vec<Person>,
    ) {
        people.clear();
        let (w, h) = (usize::from(frame.width), usize::from(frame.height));
        let n = w * h;
        if self.labels.len() != n {
            self.labels = vec![0; n];
            self.points = vec![Point3::origin(); n];
            self.heights = vec![0.0; n];
            self.stack = Vec::with_capacity(n);
        }
        self.labels.fill(0);
        self.floored = floor.is_some();
        for (v, row) in frame.depth_mm.chunks_exact(w.max(1)).enumerate() {
            for (u, &d) in row.iter().enumerate() {
                let i = v * w + u;
                if d == 0 {
                    self.heights[i] = f64::NEG_INFINITY;
                    continue;
                }
                let p = info.point(u as f64, v as f64, f64::from(d));
                self.points[i] = p;
                self.heights[i] = floor.map_or(p.y, |f| f.height_mm(&p));
            }
        }
        // The background: each pixel's farthest depth so far (what stands behind whoever
        // passes in front of it).
        if self.background.len() != n {
            self.background = vec![0; n];
            self.open = vec![false; n];
        }
        for (b, &d) in self.background.iter_mut().zip(&frame.depth_mm) {
            *b = (*b).max(d);
        }
        let table = self.table.filter(|_| floor.is_none());
        for (i, open) in self.open.iter_mut().enumerate() {
            *open = match (floor, table) {
                (Some(_), _) => self.heights[i] > ABOVE_FLOOR_MM,
                (None, Some(t)) => {
                    self.heights[i] > f64::NEG_INFINITY
                        && t.height_mm(&self.points[i]) > ABOVE_FLOOR_MM
                }
                (None, None) => self.heights[i] > f64::NEG_INFINITY,
            };
        }
        self.regions.clear();
        self.regions.push(Region::new()); // label 0: none
        self.flood(frame);
        self.join_stacked(h);
        // People side by side, touching: cut wide regions between their heads.
        let regions = self.regions.len();
        for label in 1..regions {
            let r = &self.regions[label];
            // Only what could be people: a wall or a ceiling is left whole.
            if r.pixels >= 30
                && r.hi_x - r.lo_x > 600.0
                && r.hi_h <= 2400.0
                && !self.one_known(r, time_s, info.intrinsics.fx)
            {
                self.split(label as u32, w, info.intrinsics.fy);
            }
        }
        // A region bigger than anyone (a person against a wall, or touching the table, is one
        // with it; or a piece of the wall someone near the sensor cuts in two) is taken apart
        // again.
        let (fx, fy) = (info.intrinsics.fx, info.intrinsics.fy);
        let mut oversized = std::mem::take(&mut self.scratch.oversized);
        oversized.clear();
        for label in 0..self.regions.len() {
            let r = &self.regions[label];
            let big = r.pixels >= 30
                && (r.hi_x - r.lo_x > 2.0 * MAX_WIDTH_MM
                    || r.hi_h > 2400.0
                    || (r.area_mm2(fx, fy) > MAX_AREA_MM2
                        && self
                            .most_points_plane(label, w)
                            .is_some_and(|(_, on)| on >= MOSTLY_FLAT)));
            oversized.push(big);
        }
        self.scratch.oversized = oversized;
        let oversized = &self.scratch.oversized;
        if oversized.iter().any(|&o| o) {
            // Their pixels again, those that stand clearly in front of the background there
            // or clearly off the plane of the region (a wall, the larger part of it): someone
            // before a wall from the first frame, before anything behind them was seen, parts
            // from it too. The plane is refitted to the points near the plane of them all: the
            // wall's own, which someone before it does not pull forward.
            let planes = &mut self.scratch.planes;
            planes.clear();
            planes.extend(
                self.regions
                    .iter()
                    .zip(oversized.iter())
                    .map(|(r, &o)| if o { r.plane() } else { FittedPlane::NONE }),
            );
            let near = &mut self.scratch.near;
            near.clear();
            near.resize(self.regions.len(), Region::new());
            // (Every other pixel of every other row is plenty for a wall.)
            for (u, v) in (0..n / w)
                .step_by(2)
                .flat_map(|v| (0..w).step_by(2).map(move |u| (u, v)))
            {
                let i = v * w + u;
                let label = self.labels[i] as usize;
                let plane = &planes[label];
                let p = &self.points[i];
                if oversized[label] && plane.distance(p) <= NEAR_PLANES * plane.margin {
                    near[label].add(p, self.heights[i], u, v);
                }
            }
            for ((plane, near), _) in planes
                .iter_mut()
                .zip(near.iter())
                .zip(oversized.iter())
                .filter(|(_, o)| **o)
            {
                if near.pixels >= 3 {
                    *plane = near.plane();
                }
            }
            // Where that leaves most of the region off its plane (the plane of them all runs
            // along something else: a piece of wall narrower than the table before it is
            // deep), the plane most of its points lie on is looked for.
            for label in 1..self.regions.len() {
                let sampled = self.regions[label].pixels / 4;
                if self.scratch.oversized[label]
                    && (self.scratch.near[label].pixels as f64) < 0.5 * sampled as f64
                    && let Some((plane, on)) = self.most_points_plane(label, w)
                    && on >= 0.5
                {
                    self.scratch.planes[label] = plane;
                }
            }
            self.pieces_of_surfaces(w, fx, fy);
            let (oversized, planes) = (&self.scratch.oversized, &self.scratch.planes);
            for i in 0..n {
                let label = self.labels[i] as usize;
                if oversized[label] {
                    self.labels[i] = 0;
                    let front = in_front(frame.depth_mm[i], self.background[i]);
                    self.open[i] = self.open[i] && (front || planes[label].off(&self.points[i]));
                }
            }
            for (label, r) in self.regions.iter_mut().enumerate() {
                if oversized[label] {
                    r.pixels = 0;
                }
            }
            let before = self.regions.len();
            self.flood(frame);
            if self.regions.len() > before {
                self.join_stacked(h);
            }
        }
        // Someone touching a table: the table's top stands flat and low beside them.
        if floor.is_some() {
            let mut taken = false;
            for label in 1..self.regions.len() {
                let r = &self.regions[label];
                if r.pixels >= 30 && (900.0..=2400.0).contains(&r.hi_h) {
                    taken |= self.take_off_furniture(label as u32, w);
                }
            }
            if taken {
                self.flood(frame);
                self.join_stacked(h);
            }
        }
        self.part_known(w, time_s);
        // A person 5 m away, 1.7 m × 0.4 m, in pixels.
        let min_pixels = ((1700.0 * info.intrinsics.fy / 5000.0)
            * (400.0 * info.intrinsics.fx / 5000.0)
            * 0.3) as usize;
        let mut found = std::mem::take(&mut self.scratch.found);
        found.clear();
        let walker_pixels = (WALKER_SHARE * min_pixels as f64) as usize;
        let mut shaped = std::mem::take(&mut self.scratch.shaped);
        shaped.clear();
        for (label, r) in self.regions.iter().enumerate() {
            let tall = match floor {
                Some(_) => {
                    (MIN_TOP_MM..=2400.0).contains(&r.hi_h) && r.hi_h - r.lo_h >= MIN_EXTENT_MM
                }
                None => r.hi_h - r.lo_h >= MIN_EXTENT_MM,
            };
            // Shaped like someone, with the pixels of someone, or of a walker far off
            // ([`Segmenter::find_walkers`]).
            let enough =
                r.pixels >= min_pixels || (r.pixels >= walker_pixels && r.middle().z >= WALKER_MM);
            let like = label > 0
                && r.pixels >= 30
                && enough
                && tall
                && r.hi_x - r.lo_x <= 2.0 * MAX_WIDTH_MM
                && r.off_plane_share(label as u32, &self.labels, &self.points, w)
                    >= MIN_OFF_PLANE_SHARE;
            shaped.push(like);
            found.push(like && r.pixels >= min_pixels);
        }
        if floor.is_some() {
            self.find_walkers(&shaped, &mut found, time_s);
        }
        self.scratch.shaped = shaped;
        self.keep_continuing(frame, &found);
        self.attach_pieces(frame, &mut found);
        if floor.is_some() {
            self.keep_low(&mut found, min_pixels.max(30), time_s, info.intrinsics.fx);
        }
        self.join_across(&mut found, info.intrinsics.fx);
        for (label, r) in self.regions.iter().enumerate() {
            if !found[label] {
                continue;
            }
            people.push(Person {
                id: 0,
                label: label as u32,
                pixels: r.pixels,
                centroid: r.middle(),
                top_mm: if floor.is_some() {
                    r.hi_h
                } else {
                    r.hi_h - r.lo_h
                },
                rows: r.rows,
                columns: r.columns,
            });
        }
        self.scratch.found = found;
        self.identify(people, time_s, info.intrinsics.fx);
        let tracks = &self.tracks;
        people.retain(|p| {
            tracks
                .iter()
                .any(|t| t.id == p.id && t.frames >= CONFIRM_FRAMES)
        });
        // At most MAX_PEOPLE, the largest in view (a view of noise can hold dozens).
        while people.len() > MAX_PEOPLE {
            if let Some(smallest) = (0..people.len()).min_by_key(|&k| people[k].pixels) {
                people.remove(smallest);
            }
        }
        self.remember_owners(frame, people);
    }

    /// The plane most of the points of region `label` lie on (RANSAC over every fourth pixel
    /// of every fourth row, fixed seed, then refitted to the points on it), and the share of
    /// its points that do; `None` when it has too few.
    fn most_points_plane(&mut self, label: usize, w: usize) -> Option<(FittedPlane, f64)> {
        let r = &self.regions[label];
        let margin = off_plane_margin(r.middle().z);
        let sample = &mut self.scratch.sample;
        sample.clear();
        for v in (r.rows.0..=r.rows.1).step_by(4) {
            for u in (r.columns.0..=r.columns.1).step_by(4) {
                let i = v * w + u;
                if self.labels[i] as usize == label {
                    sample.push(self.points[i]);
                }
            }
        }
        if sample.len() < 10 {
            return None;
        }
        let mut rng = fastrand::Rng::with_seed(0x3A11);
        let mut best = (0usize, FittedPlane::NONE);
        for _ in 0..PLANE_TRIES {
            let (a, b, c) = (
                sample[rng.usize(..sample.len())],
                sample[rng.usize(..sample.len())],
                sample[rng.usize(..sample.len())],
            );
            let normal = (b - a).cross(&(c - a));
            if normal.norm() < 1e-6 {
                continue;
            }
            let plane = FittedPlane {
                normal: normal.normalize(),
                mean: a.coords,
                margin,
            };
            let on = sample.iter().filter(|p| !plane.off(p)).count();
            if on > best.0 {
                best = (on, plane);
            }
        }
        if best.0 < 3 {
            return None;
        }
        let mut on = Region::new();
        for p in sample.iter().filter(|p| !best.1.off(p)) {
            on.add(p, 0.0, 0, 0);
        }
        Some((on.plane(), best.0 as f64 / sample.len() as f64))
    }

    /// Pieces of a surface bigger than anyone (a wall that someone near the sensor cuts in
    /// two, a piece of it behind the table): a region not bigger than anyone with at least
    /// [`ON_SURFACE_SHARE`] of its points on the plane of one that is and shows more surface
    /// than anyone ([`MAX_AREA_MM2`]; in
    /// [`Scratch::oversized`], its plane in [`Scratch::planes`]) is marked bigger than anyone
    /// too, with that plane, and is taken apart the same way. Someone apart from a wall has
    /// none of their points on its plane; someone touching it is one region with it. (Every
    /// other pixel of every other row, as for the planes.)
    fn pieces_of_surfaces(&mut self, w: usize, fx: f64, fy: f64) {
        let s = &mut self.scratch;
        s.surfaces.clear();
        // Only those that show more surface than anyone: the plane of a sliver (a corner of
        // wall at the top of the view, higher than anyone) is not known well enough to run
        // on through the room.
        s.surfaces.extend(
            s.oversized
                .iter()
                .zip(&self.regions)
                .enumerate()
                .filter(|(_, (o, r))| **o && r.area_mm2(fx, fy) > MAX_AREA_MM2)
                .map(|(label, _)| label),
        );
        // Only regions whose points may reach a surface's plane are looked at: by Chebyshev's
        // inequality, under a quarter of a region's points stand more than 2.1 of their
        // spreads (along the plane's normal) from their mean.
        s.may_reach.clear();
        s.may_reach
            .extend(self.regions.iter().enumerate().map(|(label, r)| {
                label > 0
                    && !s.oversized[label]
                    && r.pixels >= 30
                    && s.surfaces.iter().any(|&k| {
                        let plane = &s.planes[k];
                        let spread = plane
                            .normal
                            .dot(&(r.spread() * plane.normal))
                            .max(0.0)
                            .sqrt();
                        plane.distance(&r.middle()) - plane.margin <= REACH_SPREADS * spread
                    })
            }));
        if s.surfaces.is_empty() || !s.may_reach.iter().any(|&m| m) {
            return;
        }
        s.on_surface.clear();
        s.on_surface.resize(self.regions.len(), (0, 0, 0));
        for (u, v) in (0..self.labels.len() / w)
            .step_by(2)
            .flat_map(|v| (0..w).step_by(2).map(move |u| (u, v)))
        {
            let i = v * w + u;
            let label = self.labels[i] as usize;
            if !s.may_reach[label] {
                continue;
            }
            let p = &self.points[i];
            let (seen, on, of) = &mut s.on_surface[label];
            *seen += 1;
            if let Some(&k) = s.surfaces.iter().find(|&&k| !s.planes[k].off(p)) {
                *on += 1;
                *of = k as u32;
            }
        }
        for (label, &(seen, on, of)) in s.on_surface.iter().enumerate() {
            if seen >= 3 && f64::from(on) >= ON_SURFACE_SHARE * f64::from(seen) {
                s.oversized[label] = true;
                s.planes[label] = s.planes[of as usize];
            }
        }
    }

    /// Remembers, per pixel, which of the people reported this frame it belonged to, and its
    /// depth ([`Segmenter::keep_continuing`] reads them in the next frame).
    fn remember_owners(&mut self, frame: &DepthFrame, people: &[Person]) {
        let n = self.labels.len();
        if self.owner.len() != n {
            self.owner = vec![0; n];
            self.owner_depth = vec![0; n];
        }
        self.owners.clear();
        let owner_of = &mut self.scratch.owner_of;
        owner_of.clear();
        owner_of.resize(self.regions.len(), 0);
        for (k, p) in people.iter().take(MAX_OWNERS).enumerate() {
            // Fewer than MAX_OWNERS taken: there is room.
            let _ = self.owners.push(p.id);
            if let Some(o) = owner_of.get_mut(p.label as usize).filter(|_| p.label != 0) {
                *o = k as u8 + 1;
            }
        }
        for ((owner, depth), (&label, &d)) in self
            .owner
            .iter_mut()
            .zip(self.owner_depth.iter_mut())
            .zip(self.labels.iter().zip(&frame.depth_mm))
        {
            *owner = owner_of.get(label as usize).copied().unwrap_or(0);
            *depth = d;
        }
    }

    /// Someone walking across the back of the room, beyond the sensor's rated range for
    /// skeletons and turned side on, shows few pixels: a Kinect v1 loses their legs (too thin
    /// at that depth for its correlation window) and what is left is under the pixels of a
    /// person 5 m away. A region shaped like someone (`shaped`, with at least [`WALKER_SHARE`]
    /// of those pixels) at least [`WALKER_MM`] away is followed from frame to frame
    /// (nearest, within [`WALKER_STEP_MM`] of where it was); once it has walked
    /// [`WALKER_MOVED_MM`] across the floor from where it was first seen, it is someone, as
    /// long as it is followed. Nothing standing there (a coat stand, a lamp) walks.
    fn find_walkers(&mut self, shaped: &[bool], found: &mut [bool], time_s: f64) {
        self.walkers
            .retain(|w| (0.0..=WALKER_LOST_S).contains(&(time_s - w.last_s)));
        for (label, r) in self.regions.iter().enumerate() {
            let middle = r.middle();
            if !shaped[label] || found[label] || middle.z < WALKER_MM {
                continue;
            }
            let at = ground(&middle);
            let across = |w: &Walker| (w.last - at).norm();
            let near = self
                .walkers
                .iter_mut()
                .filter(|w| w.last_s < time_s && across(w) <= WALKER_STEP_MM)
                .min_by(|a, b| across(a).total_cmp(&across(b)));
            match near {
                Some(w) => {
                    w.last = at;
                    w.last_s = time_s;
                    w.walking |= (w.first - at).norm() >= WALKER_MOVED_MM;
                    found[label] = w.walking;
                }
                None => {
                    // Room for a few: more than that far off at once is no show.
                    let _ = self.walkers.push(Walker {
                        first: at,
                        last: at,
                        last_s: time_s,
                        walking: false,
                    });
                }
            }
        }
    }

    /// Joins to someone reported in the last frame the regions that are no one by themselves
    /// but most of whose pixels ([`CONTINUING_SHARE`]) were theirs then, at the same depth
    /// (within [`CONTINUING_MM`]), and lie across within their region now: of the regions that
    /// are someone and whose pixels of a frame ago are mostly theirs, the one holding the most
    /// of them. Bent towards the sensor, a person's legs stand 40–55 cm behind their chest, too
    /// far for one surface, and, standing on the floor, no piece of them
    /// ([`Segmenter::attach_pieces`]); they were lost, and the skeleton with them, though they
    /// had been the person's a moment before, as they bent. Someone who walks in front of a
    /// person shows other depths there; a wall or a table they touch is no more theirs than
    /// it was.
    fn keep_continuing(&mut self, frame: &DepthFrame, found: &[bool]) {
        let n = self.regions.len();
        let owners = self.owners.len();
        if owners == 0 || self.owner.len() != self.labels.len() {
            return;
        }
        let continuing = &mut self.scratch.continuing;
        continuing.clear();
        continuing.resize(n * owners, 0);
        for (i, (&label, &d)) in self.labels.iter().zip(&frame.depth_mm).enumerate() {
            let o = self.owner[i];
            if label == 0 || o == 0 {
                continue;
            }
            if (f64::from(d) - f64::from(self.owner_depth[i])).abs() <= CONTINUING_MM {
                continuing[label as usize * owners + usize::from(o) - 1] += 1;
            }
        }
        let mut into = std::mem::take(&mut self.scratch.into);
        into.clear();
        into.extend(0..n as u32);
        for o in 0..owners {
            // Their region now: of the regions that are someone and mostly theirs (at least
            // half of the pixels anyone's a frame ago were theirs), the one that holds the most
            // of their pixels. Not someone else's that a few of theirs ran on into.
            let theirs = |k: usize| continuing[k * owners + o];
            let mostly = |k: usize| {
                let all: u32 = continuing[k * owners..(k + 1) * owners].iter().sum();
                2 * theirs(k) >= all
            };
            let Some(home) = (1..n)
                .filter(|&k| found[k] && theirs(k) > 0 && mostly(k))
                .max_by_key(|&k| theirs(k))
            else {
                continue;
            };
            let h = &self.regions[home];
            for k in 1..n {
                let r = &self.regions[k];
                if found[k] || into[k] != k as u32 || r.pixels < 30 {
                    continue;
                }
                let overlap = r.hi_x.min(h.hi_x) - r.lo_x.max(h.lo_x);
                if f64::from(continuing[k * owners + o]) >= CONTINUING_SHARE * r.pixels as f64
                    && overlap >= 0.5 * (r.hi_x - r.lo_x)
                {
                    into[k] = home as u32;
                }
            }
        }
        self.merge(&mut into);
        self.scratch.into = into;
    }

    /// Takes off region `label` what stands on the floor at one end of it, lower than anyone
    /// and flat on top: a table or a box that someone touches, one surface with them. Per
    /// column, the region's pixels from the floor up (allowing [`GAP_ROWS`] missing) end at
    /// its height there; where, from the region's left or right end, that is under
    /// [`FURNITURE_TOP_MM`] over at least [`FURNITURE_MM`] across, within
    /// [`FLAT_TOP_MM`] (a leg stretched out to the side slopes down instead), those
    /// pixels are no longer open, and what is left of the region is joined into regions
    /// again.
    fn take_off_furniture(&mut self, label: u32, w: usize) -> bool {
        let r = self.regions[label as usize].clone();
        let (c0, c1) = r.columns;
        let (r0, r1) = r.rows;
        let (labels, heights, points) = (&self.labels, &self.heights, &self.points);
        // The pixels of column `u` standing on the floor, bottom up.
        let standing = |u: usize| {
            let mut started = false;
            let mut gap = 0;
            (r0..=r1)
                .rev()
                .map_while(move |v| {
                    let i = v * w + u;
                    if labels[i] == label {
                        if !started && heights[i] > FLOOR_CONTACT_MM {
                            return None;
                        }
                        started = true;
                        gap = 0;
                        Some(Some(i))
                    } else if started {
                        gap += 1;
                        (gap <= GAP_ROWS).then_some(None)
                    } else {
                        Some(None)
                    }
                })
                .flatten()
        };
        // Per column, the height and x of the top of what stands on the floor there.
        let top = &mut self.scratch.top;
        top.clear();
        top.extend((c0..=c1).map(|u| standing(u).last().map(|i| (heights[i], points[i].x))));
        let low = |t: &Option<(f64, f64)>| t.is_some_and(|(h, _)| h < FURNITURE_TOP_MM);
        let left = top.iter().take_while(|t| low(t)).count();
        let right = top.iter().rev().take_while(|t| low(t)).count();
        let flat = |run: &[Option<(f64, f64)>]| {
            let (Some(Some(a)), Some(Some(b))) = (run.first(), run.last()) else {
                return false;
            };
            // Its edges aside (the corner, the sensor's shadow).
            let inner = &run[run.len() / 8..run.len() - run.len() / 8];
            let (lo, hi) = inner
                .iter()
                .flatten()
                .fold((f64::MAX, f64::MIN), |(lo, hi), t| {
                    (lo.min(t.0), hi.max(t.0))
                });
            (a.1 - b.1).abs() >= FURNITURE_MM && hi - lo <= FLAT_TOP_MM
        };
        let n = top.len();
        let columns = if left < n && flat(&top[..left]) {
            c0..c0 + left
        } else if right < n && flat(&top[n - right..]) {
            c1 + 1 - right..c1 + 1
        } else {
            return false;
        };
        for u in columns {
            for i in standing(u) {
                self.open[i] = false;
            }
        }
        for v in r0..=r1 {
            for u in c0..=c1 {
                let i = v * w + u;
                if self.labels[i] == label {
                    self.labels[i] = 0;
                }
            }
        }
        self.regions[label as usize] = Region::new();
        true
    }

    /// Joins to each person (`found`, per region) the pieces of them the flood fill left
    /// apart: with the body turned side on, the far arm held out past it lies 20–40 cm behind
    /// the body's edge, too far for one surface, and is a region of its own, dropped, or taken
    /// for someone new beside them. A region is such a piece when the person's pixels meet it
    /// at least [`PIECE_CONTACT`] times (a pixel of it next to one of theirs, or across up to
    /// [`PIECE_GAP_PIXELS`] pixels without depth: the sensor's shadow at the edge) within
    /// [`PIECE_DEPTH_MM`] of it in depth, it holds at most [`PIECE_SHARE`] of the person's
    /// pixels, its middle is within [`PIECE_REACH_MM`] of theirs (and under [`APART_MM`]
    /// nearer or farther), and it is no one itself or stands off the floor (someone walking
    /// behind is farther back, and stands; whose legs the person hides stands off the floor,
    /// but 60 cm or more behind). A piece beside two people joins the one it touches most.
    fn attach_pieces(&mut self, frame: &DepthFrame, found: &mut [bool]) {
        let n = self.regions.len();
        if !found.iter().any(|&f| f) {
            return;
        }
        let (w, h) = (usize::from(frame.width), usize::from(frame.height));
        let mut beside = std::mem::take(&mut self.scratch.beside);
        let mut piece_of = std::mem::take(&mut self.scratch.piece_of);
        piece_of.clear();
        piece_of.resize(n, (0, 0));
        for person in (1..n).filter(|&k| found[k]) {
            beside.clear();
            beside.resize(n, 0);
            let r = &self.regions[person];
            let (r0, r1) = r.rows;
            let (c0, c1) = r.columns;
            let label = person as u32;
            for v in r0..=r1 {
                for u in c0..=c1 {
                    let i = v * w + u;
                    if self.labels[i] != label {
                        continue;
                    }
                    let d = frame.depth_mm[i];
                    // Left, right, up and down, across the pixels without depth.
                    for (du, dv) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                        for step in 1..=PIECE_GAP_PIXELS as isize + 1 {
                            let (x, y) = (u as isize + du * step, v as isize + dv * step);
                            if x < 0 || y < 0 || x >= w as isize || y >= h as isize {
                                break;
                            }
                            let j = y as usize * w + x as usize;
                            let other = self.labels[j];
                            if other == 0 && frame.depth_mm[j] == 0 {
                                continue;
                            }
                            if other != 0
                                && other != label
                                && self.regions[other as usize].parted_from != label
                                && r.parted_from != other
                                && f64::from(d.abs_diff(frame.depth_mm[j])) <= PIECE_DEPTH_MM
                            {
                                beside[other as usize] += 1;
                            }
                            break;
                        }
                    }
                }
            }
            for (k, &count) in beside.iter().enumerate() {
                if count > piece_of[k].1 {
                    piece_of[k] = (label, count);
                }
            }
        }
        let mut into = std::mem::take(&mut self.scratch.into);
        into.clear();
        into.extend(0..n as u32);
        for (k, &(person, count)) in piece_of.iter().enumerate().skip(1) {
            if person == 0 || count < PIECE_CONTACT {
                continue;
            }
            let (piece, whole) = (&self.regions[k], &self.regions[person as usize]);
            let (a, b) = (piece.middle(), whole.middle());
            let standing = !self.floored || piece.lo_h <= FLOOR_CONTACT_MM;
            if piece.pixels as f64 <= PIECE_SHARE * whole.pixels as f64
                && (a - b).norm() <= PIECE_REACH_MM
                && (a.z - b.z).abs() < APART_MM
                && !(found[k] && standing)
            {
                into[k] = person;
                found[k] = false;
            }
        }
        self.merge(&mut into);
        self.scratch.into = into;
        self.scratch.beside = beside;
        self.scratch.piece_of = piece_of;
    }

    /// Parts again two people known apart in the last frame whose pixels now form one region,
    /// one more than [`PIECE_DEPTH_MM`] behind the other (farther apart than a piece of
    /// someone lies from them): where a hand of the one behind meets the edge of the one in
    /// front, turned away from the sensor, the depth runs on from one to the other, and an arm
    /// of the one in front, held out behind them, can run on into the one behind. A person of
    /// the last frame is in the region where their span across then overlaps the region's:
    /// their middle can lie outside it, when the region is the one behind with the arm of the
    /// one in front. The region's pixels farther than halfway between the nearest and the
    /// farthest of them (by where their walk would have taken them) become a region of their
    /// own. `w` is the frame's width.
    fn part_known(&mut self, w: usize, time_s: f64) {
        let last_s = last_seen(&self.tracks, time_s);
        for label in 1..self.regions.len() {
            let r = &self.regions[label];
            if r.pixels < 30 {
                continue;
            }
            let (mut near, mut far) = (f64::INFINITY, f64::NEG_INFINITY);
            for t in &self.tracks {
                let at = t.predicted(time_s);
                if t.seen_s == last_s
                    && t.frames >= CONFIRM_FRAMES
                    && touches(r.columns, t.columns, 0.0)
                {
                    near = near.min(at.y);
                    far = far.max(at.y);
                }
            }
            if far - near <= PIECE_DEPTH_MM {
                continue;
            }
            let cut = 0.5 * (near + far);
            let (rows, columns) = (r.rows, r.columns);
            let pixels = |v: usize| (columns.0..=columns.1).map(move |u| (u, v, v * w + u));
            let behind = (rows.0..=rows.1)
                .flat_map(pixels)
                .filter(|&(_, _, i)| self.labels[i] == label as u32 && self.points[i].z > cut)
                .count();
            if behind == 0 || behind == r.pixels {
                continue;
            }
            let back = self.regions.len() as u32;
            let (mut front_part, mut back_part) = (Region::new(), Region::new());
            for (u, v, i) in (rows.0..=rows.1).flat_map(pixels) {
                if self.labels[i] != label as u32 {
                    continue;
                }
                if self.points[i].z > cut {
                    self.labels[i] = back;
                    back_part.add(&self.points[i], self.heights[i], u, v);
                } else {
                    front_part.add(&self.points[i], self.heights[i], u, v);
                }
            }
            front_part.parted_from = back;
            back_part.parted_from = label as u32;
            self.regions[label] = front_part;
            self.regions.push(back_part);
        }
    }

    /// Joins two people seen either side of someone nearer (by [`NEARER_MM`] or more, whose
    /// span across touches both of theirs) who could be one person, the part between hidden:
    /// their depths within [`ACROSS_DEPTH_MM`], and no wider together than anyone
    /// ([`MAX_WIDTH_MM`]). Someone walking behind another is seen so, one part shrinking as
    /// the other grows. `fx` is the sensor's focal length in pixels.
    fn join_across(&mut self, found: &mut [bool], fx: f64) {
        let n = self.regions.len();
        let mut into = std::mem::take(&mut self.scratch.into);
        into.clear();
        into.extend(0..n as u32);
        let z = |r: &Region| r.middle().z;
        let touch = |a: &Region, b: &Region| touches(a.columns, b.columns, BESIDE_MM * fx / z(a));
        for a in 1..n {
            for b in a + 1..n {
                if !found[a] || !found[b] || into[a] != a as u32 || into[b] != b as u32 {
                    continue;
                }
                let (ra, rb) = (&self.regions[a], &self.regions[b]);
                let (left, right) = if ra.columns.0 <= rb.columns.0 {
                    (ra, rb)
                } else {
                    (rb, ra)
                };
                let hidden_between = (1..n).any(|o| {
                    let ro = &self.regions[o];
                    found[o]
                        && z(ro) < z(ra).min(z(rb)) - NEARER_MM
                        && touch(left, ro)
                        && touch(right, ro)
                        && left.columns.1 < ro.columns.1
                        && right.columns.0 > ro.columns.0
                });
                if hidden_between
                    && (z(ra) - z(rb)).abs() < ACROSS_DEPTH_MM
                    && ra.hi_x.max(rb.hi_x) - ra.lo_x.min(rb.lo_x) <= MAX_WIDTH_MM
                {
                    into[b] = a as u32;
                    found[b] = false;
                }
            }
        }
        self.merge(&mut into);
        self.scratch.into = into;
    }

    /// Keeps someone known who bends or crouches lower than anyone stands
    /// ([`MIN_TOP_MM`]): a person of the last frame whom no one found now stands near is the
    /// regions that are no one, where their walk would have taken them (within [`MATCH_MM`])
    /// and within their span across, joined, if they fill as many pixels as anyone and reach
    /// [`LOW_TOP_MM`] above the floor. Bent over towards the sensor, the chest and the legs
    /// are apart in depth by more than any region joins. `fx` is the sensor's focal length in
    /// pixels.
    fn keep_low(&mut self, found: &mut [bool], min_pixels: usize, time_s: f64, fx: f64) {
        let last_s = last_seen(&self.tracks, time_s);
        let n = self.regions.len();
        let mut into = std::mem::take(&mut self.scratch.into);
        into.clear();
        into.extend(0..n as u32);
        for t in &self.tracks {
            if t.seen_s != last_s || t.frames < CONFIRM_FRAMES || !t.stood {
                continue;
            }
            let near = |r: &Region| (ground(&r.middle()) - t.predicted(time_s)).norm() <= MATCH_MM;
            if (1..n).any(|k| found[k] && near(&self.regions[k])) {
                continue;
            }
            let margin = (BESIDE_MM * fx / t.centroid.z.max(1.0)) as usize;
            let within = |r: &Region| {
                r.columns.0 + margin >= t.columns.0 && r.columns.1 <= t.columns.1 + margin
            };
            let mut root = None;
            let (mut pixels, mut top) = (0, f64::NEG_INFINITY);
            for k in 1..n {
                let r = &self.regions[k];
                if found[k] || into[k] != k as u32 || r.pixels < 30 || r.hi_h > 2400.0 {
                    continue;
                }
                if !near(r) || !within(r) {
                    continue;
                }
                pixels += r.pixels;
                top = top.max(r.hi_h);
                match root {
                    None => root = Some(k),
                    Some(a) => into[k] = a as u32,
                }
            }
            if let Some(a) = root {
                if pixels >= min_pixels && top >= LOW_TOP_MM {
                    found[a] = true;
                } else {
                    for (k, to) in into.iter_mut().enumerate() {
                        if *to == a as u32 {
                            *to = k as u32;
                        }
                    }
                }
            }
        }
        self.merge(&mut into);
        self.scratch.into = into;
    }

    /// Joins the open pixels not yet in a region into new 4-connected regions, wherever
    /// neighbouring depths are continuous.
    fn flood(&mut self, frame: &DepthFrame) {
        let (w, h) = (usize::from(frame.width), usize::from(frame.height));
        // The stack holds pixels as (row << 16) | column: no division per pixel to find them.
        let at = |u: usize, v: usize| ((v << 16) | u) as u32;
        for start in 0..w * h {
            if self.labels[start] != 0 || !self.open[start] {
                continue;
            }
            let label = self.regions.len() as u32;
            let mut region = Region::new();
            self.stack.clear();
            self.stack.push(at(start % w, start / w));
            self.labels[start] = label;
            while let Some(packed) = self.stack.pop() {
                let (u, v) = ((packed & 0xffff) as usize, (packed >> 16) as usize);
                let i = v * w + u;
                region.add(&self.points[i], self.heights[i], u, v);
                let d = frame.depth_mm[i];
                let mut reach = |j: usize, u: usize, v: usize| {
                    if self.labels[j] == 0 && self.open[j] && continuous(d, frame.depth_mm[j]) {
                        self.labels[j] = label;
                        self.stack.push(at(u, v));
                    }
                };
                if u > 0 {
                    reach(i - 1, u - 1, v);
                }
                if u + 1 < w {
                    reach(i + 1, u + 1, v);
                }
                if v > 0 {
                    reach(i - w, u, v - 1);
                }
                if v + 1 < h {
                    reach(i + w, u, v + 1);
                }
            }
            self.regions.push(region);
        }
    }

    /// Joins regions one above the other that are one person cut in two (an arm across them,
    /// a thin waist seen edge-on): their spans across overlap by half the narrower (by
    /// anything, where neither could be a person alone), their depths are within 30 cm, and
    /// the gap between them is under 25 cm. The lower joins the upper; its pixels are
    /// relabelled. Pieces of someone who fills the view, each cut by its top or bottom edge,
    /// are joined side by side: their spans across overlap by [`PIECES_OVERLAP`] of the
    /// narrower, their depths within 30 cm. `rows` is the frame's height.
    fn join_stacked(&mut self, rows: usize) {
        let n = self.regions.len();
        let mut into = std::mem::take(&mut self.scratch.into);
        into.clear();
        into.extend(0..n as u32);
        // Near the sensor, someone fills the view and breaks into pieces side by side, a limb
        // before the body: each cut by the top or the bottom of the view.
        let cut = |r: &Region| r.rows.0 < EDGE_ROWS || r.rows.1 + EDGE_ROWS >= rows;
        // Only regions of some size below the ceiling (most are a few pixels of noise).
        let mut eligible = std::mem::take(&mut self.scratch.eligible);
        eligible.clear();
        eligible.extend(
            (1..n).filter(|&k| self.regions[k].pixels >= 30 && self.regions[k].hi_h <= 2400.0),
        );
        for &a in &eligible {
            for &b in &eligible {
                if a == b || into[b] != b as u32 || into[a] != a as u32 {
                    continue;
                }
                let (ra, rb) = (&self.regions[a], &self.regions[b]);
                let overlap = ra.hi_x.min(rb.hi_x) - ra.lo_x.max(rb.lo_x);
                let narrower = (ra.hi_x - ra.lo_x).min(rb.hi_x - rb.lo_x).max(1.0);
                let (za, zb) = (ra.middle().z, rb.middle().z);
                if a < b
                    && cut(ra)
                    && cut(rb)
                    && overlap >= PIECES_OVERLAP * narrower
                    && (za - zb).abs() < 300.0
                {
                    into[b] = a as u32;
                    continue;
                }
                // `a` above `b` (they may interleave a little where they meet).
                if ra.hi_h <= rb.hi_h || ra.lo_h <= rb.lo_h {
                    continue;
                }
                // Neither a person alone: the upper off the floor, the lower shorter than anyone
                // (someone bent low over their legs, seen turned, cut at the hips).
                let halves = self.floored
                    && ra.lo_h > FLOOR_CONTACT_MM
                    && rb.hi_h < MIN_TOP_MM
                    && overlap > 0.0;
                if (overlap >= 0.5 * narrower || halves)
                    && (za - zb).abs() < 300.0
                    && ra.lo_h - rb.hi_h < 250.0
                {
                    into[b] = a as u32;
                }
            }
        }
        self.merge(&mut into);
        self.scratch.into = into;
        self.scratch.eligible = eligible;
    }

    /// Merges each region `b` into `into[b]` (following chains to their last), relabelling
    /// its pixels.
    fn merge(&mut self, into: &mut [u32]) {
        let n = into.len();
        if into.iter().enumerate().all(|(k, &t)| k as u32 == t) {
            return;
        }
        // Joined into one that was itself joined into another: into the last of the chain.
        for b in 1..n {
            let mut root = into[b];
            while into[root as usize] != root {
                root = into[root as usize];
            }
            into[b] = root;
        }
        for l in self.labels.iter_mut() {
            *l = into[*l as usize];
        }
        for (b, &a) in into.iter().enumerate().skip(1) {
            let a = a as usize;
            if a != b {
                let rb = std::mem::replace(&mut self.regions[b], Region::new());
                let ra = &mut self.regions[a];
                ra.pixels += rb.pixels;
                ra.sum += rb.sum;
                ra.moments += rb.moments;
                ra.lo_h = ra.lo_h.min(rb.lo_h);
                ra.hi_h = ra.hi_h.max(rb.hi_h);
                ra.lo_x = ra.lo_x.min(rb.lo_x);
                ra.hi_x = ra.hi_x.max(rb.hi_x);
                ra.rows = (ra.rows.0.min(rb.rows.0), ra.rows.1.max(rb.rows.1));
                ra.columns = (
                    ra.columns.0.min(rb.columns.0),
                    ra.columns.1.max(rb.columns.1),
                );
            }
        }
    }

    /// Whether region `r` is one person known in the last frame, alone, and no wider than they
    /// were then, give or take [`BESIDE_MM`] at either side (an arm moving), nor than anyone
    /// ([`MAX_WIDTH_MM`]): someone bent with an arm lifted beside the head shows two peaks
    /// over two legs, and was cut in two. Someone new who steps in beside them makes the
    /// region wider than they were. `fx` is the focal length in pixels.
    fn one_known(&self, r: &Region, time_s: f64, fx: f64) -> bool {
        let last_s = last_seen(&self.tracks, time_s);
        let mut inside = self.tracks.iter().filter(|t| {
            t.seen_s == last_s
                && t.frames >= CONFIRM_FRAMES
                && (r.lo_x..=r.hi_x).contains(&t.predicted(time_s).x)
        });
        let (Some(t), None) = (inside.next(), inside.next()) else {
            return false;
        };
        let margin = (BESIDE_MM * fx / t.centroid.z.max(1.0)) as usize;
        r.hi_x - r.lo_x <= MAX_WIDTH_MM
            && r.columns.0 + margin >= t.columns.0
            && r.columns.1 <= t.columns.1 + margin
    }

    /// Cuts region `label` at the lowest point of its outline between two heads: columns whose
    /// highest point stands at least 15 cm above the outline between them, 25 cm or more
    /// apart (shoulder to shoulder, heads are 35–50 cm apart), where the column between them
    /// holds the region in under half its rows (a hand raised beside the head is no second
    /// person: the column between them runs down through the body), and each part stands: it
    /// reaches down to the region's feet and is at least 90 cm tall. The part right of each cut
    /// becomes a region of its own.
    fn split(&mut self, label: u32, w: usize, fy: f64) {
        let r = self.regions[label as usize].clone();
        let (c0, c1) = r.columns;
        let (r0, r1) = r.rows;
        // Per column, the region's highest point: its height and its x.
        let Scratch {
            top,
            raw,
            smooth,
            cuts,
            parts,
            ..
        } = &mut self.scratch;
        top.clear();
        top.resize(c1 - c0 + 1, None);
        for u in c0..=c1 {
            for v in r0..=r1 {
                let i = v * w + u;
                if self.labels[i] == label {
                    top[u - c0] = Some((self.heights[i], self.points[i].x));
                    break;
                }
            }
        }
        // Smoothed over 5 columns; a missing column is as low as the region's lowest.
        raw.clear();
        raw.extend(top.iter().map(|t| t.map_or(r.lo_h, |t| t.0)));
        smooth.clear();
        smooth.extend((0..raw.len()).map(|k| {
            let (a, b) = (k.saturating_sub(2), (k + 2).min(raw.len() - 1));
            raw[a..=b].iter().sum::<f64>() / (b - a + 1) as f64
        }));
        let x_of = |k: usize| top[k].map(|t| t.1);
        // A head has a neck and shoulders under it: the region fills the column below its top
        // for `HEAD_TORSO_MM`. A hand held out, or raised at an angle, has its arm going off
        // to the side instead.
        let labels = &self.labels;
        let points = &self.points;
        let headlike = |k: usize| {
            let u = c0 + k;
            let Some(top_v) = (r0..=r1).find(|&v| labels[v * w + u] == label) else {
                return false;
            };
            let z = points[top_v * w + u].z.max(1.0);
            let rows = ((HEAD_TORSO_MM * fy / z).round() as usize).max(1);
            let end = (top_v + rows).min(r1 + 1);
            let held = (top_v..end)
                .filter(|&v| {
                    (u.saturating_sub(1)..=(u + 1).min(c1)).any(|c| labels[v * w + c] == label)
                })
                .count();
            held as f64 >= HEAD_HELD * rows as f64
        };
        // Heads: local maxima, then the cut between each pair that stands out from it.
        cuts.clear();
        let mut last_peak: Option<usize> = None;
        for k in 1..smooth.len().saturating_sub(1) {
            if !(smooth[k] >= smooth[k - 1] && smooth[k] > smooth[k + 1]) {
                continue;
            }
            if let Some(p) = last_peak {
                let (valley, depth) = (p..=k)
                    .map(|j| (j, smooth[j]))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("a range");
                let apart = match (x_of(p), x_of(k)) {
                    (Some(a), Some(b)) => (a - b).abs(),
                    _ => 0.0,
                };
                // Between two people the outline's column holds little of them (where they
                // touch, shoulder to shoulder); between a head and a raised hand it runs down
                // through the shoulder, the torso and on.
                let cut = c0 + valley;
                let held = (r0..=r1)
                    .filter(|&v| self.labels[v * w + cut] == label)
                    .count();
                let apart_below = (held as f64) < MAX_CUT_SHARE * (r1 - r0 + 1) as f64;
                if smooth[p].min(smooth[k]) - depth >= 150.0
                    && apart >= 250.0
                    && apart_below
                    && headlike(p)
                    && headlike(k)
                {
                    cuts.push(c0 + valley);
                    last_peak = Some(k);
                    continue;
                }
                if smooth[k] <= smooth[p] {
                    continue;
                }
            }
            last_peak = Some(k);
        }
        if cuts.is_empty() {
            return;
        }
        // The parts, columns from each cut on: each must be a person standing on the floor
        // (a raised arm cut off at the shoulder stands on nothing).
        parts.clear();
        parts.extend((0..=cuts.len()).map(|_| Region::new()));
        for v in r0..=r1 {
            for u in c0..=c1 {
                let i = v * w + u;
                if self.labels[i] == label {
                    let part = cuts.iter().filter(|&&c| u >= c).count();
                    parts[part].add(&self.points[i], self.heights[i], u, v);
                }
            }
        }
        let standing = |p: &Region| p.lo_h <= r.lo_h + MAX_FEET_MM && p.hi_h - p.lo_h >= 900.0;
        if !parts.iter().all(standing) {
            return;
        }
        let first_new = self.regions.len() as u32;
        for v in r0..=r1 {
            for u in c0..=c1 {
                let i = v * w + u;
                if self.labels[i] == label {
                    let part = cuts.iter().filter(|&&c| u >= c).count();
                    if part > 0 {
                        self.labels[i] = first_new + part as u32 - 1;
                    }
                }
            }
        }
        self.regions[label as usize] = parts[0].clone();
        self.regions.extend(parts.drain(1..));
    }

    /// Gives each person the id of the nearest person remembered (where their walk would have
    /// taken them, or where they were last seen, whichever is nearer: someone bending moves
    /// their middle as fast as a walk, and stays; and someone reported before someone not yet
    /// reported, who may be a piece of them), of someone who went behind the nearer person
    /// they appear beside, or a new one. `fx` is the focal length in pixels.
    fn identify(&mut self, people: &mut [Person], time_s: f64, fx: f64) {
        self.tracks.retain(|t| time_s - t.seen_s <= FORGET_S);
        let Scratch {
            pairs,
            person_done,
            track_done,
            ..
        } = &mut self.scratch;
        pairs.clear();
        for (k, person) in people.iter().enumerate() {
            for (t, track) in self.tracks.iter().enumerate() {
                let at = ground(&person.centroid);
                let d = (at - track.predicted(time_s))
                    .norm()
                    .min((at - ground(&track.centroid)).norm());
                if d <= MATCH_MM {
                    pairs.push((d, k, t));
                }
            }
        }
        // Someone reported before someone not yet reported (a piece of them, it may be), then
        // the nearest first.
        let tracks = &self.tracks;
        let unconfirmed = |t: usize| tracks[t].frames < CONFIRM_FRAMES;
        pairs.sort_by(|a, b| {
            unconfirmed(a.2)
                .cmp(&unconfirmed(b.2))
                .then(a.0.total_cmp(&b.0))
        });
        person_done.clear();
        person_done.resize(people.len(), false);
        track_done.clear();
        track_done.resize(self.tracks.len(), false);
        rejoin_pieces(
            &mut self.tracks,
            people,
            person_done,
            track_done,
            time_s,
            fx,
        );
        for &(_, k, t) in pairs.iter() {
            if person_done[k] || track_done[t] {
                continue;
            }
            person_done[k] = true;
            track_done[t] = true;
            people[k].id = self.tracks[t].id;
            self.tracks[t].seen(&people[k], time_s);
        }
        // Out from behind someone nearer: whoever went behind them, if they could have walked
        // here in the time.
        for k in 0..people.len() {
            if person_done[k] {
                continue;
            }
            let person = &people[k];
            // How wide (mm, at depth `z`) the widest person nearer than both hides what is
            // behind them, if any touches both `columns` and this person's.
            let behind = |columns: (usize, usize), z: f64| {
                people
                    .iter()
                    .enumerate()
                    .filter(|&(o, p)| {
                        o != k
                            && p.centroid.z < z - NEARER_MM
                            && p.centroid.z < person.centroid.z - NEARER_MM
                            && touches(columns, p.columns, BESIDE_MM * fx / z)
                            && touches(
                                person.columns,
                                p.columns,
                                BESIDE_MM * fx / person.centroid.z,
                            )
                    })
                    .map(|(_, p)| (p.columns.1 - p.columns.0) as f64 * z / fx)
                    .reduce(f64::max)
            };
            // Seen at one side of whoever hid them and now at the other, they may have walked
            // only the rest of the way across: the part of them in sight was all that moved.
            // Nearer or farther, no more than they could walk, and what is seen of them can
            // stand [`ACROSS_DEPTH_MM`] off their middle: the legs of someone bent towards the
            // sensor, 35 cm behind their chest, are no one who walked behind them 1 m farther
            // back a fifth of a second before.
            let came_back = self
                .tracks
                .iter()
                .enumerate()
                .filter(|&(t, track)| !track_done[t] && track.seen_s < time_s)
                .filter(|(_, track)| {
                    let Some(hidden) = behind(track.columns, track.centroid.z) else {
                        return false;
                    };
                    let walking = MAX_SPEED_MM_S * (time_s - track.seen_s);
                    let d = ground(&person.centroid) - ground(&track.centroid);
                    d.y.abs() <= ACROSS_DEPTH_MM + walking
                        && d.norm() <= MATCH_MM + walking + hidden
                })
                .min_by(|a, b| {
                    let d = |t: &Track| (ground(&person.centroid) - ground(&t.centroid)).norm();
                    d(a.1).total_cmp(&d(b.1))
                })
                .map(|(t, _)| t);
            if let Some(t) = came_back {
                person_done[k] = true;
                track_done[t] = true;
                people[k].id = self.tracks[t].id;
                self.tracks[t].seen(&people[k], time_s);
                // Their speed behind the other is unknown: start it again.
                self.tracks[t].velocity = nalgebra::Vector2::zeros();
            }
        }
        for k in 0..people.len() {
            if !person_done[k] {
                // Beside someone known, a new region may be a piece of them: it waits.
                let person = &people[k];
                let beside_known = people.iter().enumerate().any(|(o, p)| {
                    person_done[o]
                        && touches(
                            person.columns,
                            p.columns,
                            BESIDE_MM * fx / person.centroid.z,
                        )
                });
                let person = &mut people[k];
                self.next_id += 1;
                person.id = self.next_id;
                self.tracks.push(Track {
                    id: person.id,
                    centroid: person.centroid,
                    velocity: nalgebra::Vector2::zeros(),
                    columns: person.columns,
                    seen_s: time_s,
                    frames: if beside_known { 1 } else { CONFIRM_FRAMES },
                    born_s: time_s,
                    stood: false,
                });
            }
        }
        if self.floored {
            for p in people.iter().filter(|p| p.top_mm >= MIN_TOP_MM) {
                if let Some(t) = self.tracks.iter_mut().find(|t| t.id == p.id) {
                    t.stood = true;
                }
            }
        }
        // Someone not yet reported who was not seen in this frame starts again.
        self.tracks
            .retain(|t| t.frames >= CONFIRM_FRAMES || t.seen_s == time_s);
    }
}

/// Someone whose piece was followed apart for a moment (a part coming out from behind
/// someone nearer before the rest, an arm the flood fill parted) and has joined them again: of
/// the tracks seen in the last frame that lie within their span across and within
/// [`MATCH_MM`] of them, they keep the oldest's id, and the ones born after it and within the
/// last [`PIECE_S`] end. Else the nearest would win, and the piece's id could take the whole
/// person over. Marks who is given an id, and which tracks are done.
fn rejoin_pieces(
    tracks: &mut [Track],
    people: &mut [Person],
    person_done: &mut [bool],
    track_done: &mut [bool],
    time_s: f64,
    fx: f64,
) {
    let last_s = last_seen(tracks, time_s);
    for (k, person) in people.iter_mut().enumerate() {
        let (c0, c1) = person.columns;
        let margin = (BESIDE_MM * fx / person.centroid.z.max(1.0)) as usize;
        let at = ground(&person.centroid);
        let within = |t: &Track| {
            t.seen_s == last_s
                && t.columns.0 + margin >= c0
                && t.columns.1 <= c1 + margin
                && (at - t.predicted(time_s)).norm() <= MATCH_MM
        };
        let Some(oldest) = (0..tracks.len())
            .filter(|&t| !track_done[t] && within(&tracks[t]))
            .min_by_key(|&t| tracks[t].id)
        else {
            continue;
        };
        let born = tracks[oldest].born_s;
        let mut pieces = 0;
        for (t, track) in tracks.iter_mut().enumerate() {
            if t != oldest
                && !track_done[t]
                && within(track)
                && track.born_s > born
                && time_s - track.born_s <= PIECE_S
            {
                track_done[t] = true;
                // Forgotten at the next frame.
                track.seen_s = f64::NEG_INFINITY;
                pieces += 1;
            }
        }
        if pieces > 0 {
            person_done[k] = true;
            track_done[oldest] = true;
            person.id = tracks[oldest].id;
            tracks[oldest].seen(person, time_s);
        }
    }
}

/// When the last frame before `time_s` was (the latest time a track was seen before it).
fn last_seen(tracks: &[Track], time_s: f64) -> f64 {
    tracks
        .iter()
        .map(|t| t.seen_s)
        .filter(|&s| s < time_s)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// A point's place on the floor: its sensor x and z.
fn ground(p: &Point3<f64>) -> nalgebra::Vector2<f64> {
    nalgebra::Vector2::new(p.x, p.z)
}

/// Whether two column spans overlap or lie within `gap` columns of each other.
fn touches(a: (usize, usize), b: (usize, usize), gap: f64) -> bool {
    let apart = b.0.saturating_sub(a.1).max(a.0.saturating_sub(b.1));
    apart as f64 <= gap
}

impl Track {
    /// Where on the floor they would be at `time_s`, walking on as they were.
    fn predicted(&self, time_s: f64) -> nalgebra::Vector2<f64> {
        ground(&self.centroid) + self.velocity * (time_s - self.seen_s).clamp(0.0, PREDICT_S)
    }

    /// They are `person` at `time_s`: their speed from where they were.
    fn seen(&mut self, person: &Person, time_s: f64) {
        let dt = time_s - self.seen_s;
        if dt > 0.0 {
            let mut v = (ground(&person.centroid) - ground(&self.centroid)) / dt;
            if v.norm() > MAX_SPEED_MM_S {
                v *= MAX_SPEED_MM_S / v.norm();
            }
            self.velocity += (v - self.velocity) * VELOCITY_GAIN;
        }
        self.centroid = person.centroid;
        self.columns = person.columns;
        self.seen_s = time_s;
        self.frames = (self.frames + 1).min(CONFIRM_FRAMES);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::track::test_info as info;

    /// Someone (rounded: 20 cm deeper at their sides than in their middle) or a flat board,
    /// `depth` mm away, 40 by 200 pixels, from column `left`.
    fn stand(f: &mut DepthFrame, left: usize, depth: u16, rounded: bool) {
        for v in 20..220 {
            for u in left..left + 40 {
                let off = u.abs_diff(left + 20) as u16;
                f.depth_mm[v * 320 + u] = depth + if rounded { off * off / 2 } else { 0 };
            }
        }
    }

    /// A wall at 4 m, and with `person`, someone 1 m in front of it, 40 by 200 pixels, whose
    /// hand (a ramp of depth) rests on the wall: one surface with it.
    fn frame(person: bool, time_s: f64) -> DepthFrame {
        let mut f = DepthFrame::new(320, 240);
        f.time_s = time_s;
        f.depth_mm.fill(4000);
        if person {
            stand(&mut f, 140, 3000, true);
            // The arm: from the body to the wall in steps the flood fill joins.
            for v in 60..70 {
                for (k, u) in (180..220).enumerate() {
                    f.depth_mm[v * 320 + u] = 3200 + 20 * k as u16;
                }
            }
        }
        f
    }

    #[test]
    fn someone_against_the_wall_is_taken_apart_from_it_by_the_background() {
        let info = info();
        let mut seg = Segmenter::default();
        let mut people = Vec::new();
        // The empty room first: the wall is the background.
        seg.segment(&info, &frame(false, 0.0), None, 0.0, &mut people);
        assert!(people.is_empty(), "{people:?}");
        seg.segment(&info, &frame(true, 0.1), None, 0.1, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        let p = &people[0];
        assert!((2950.0..3150.0).contains(&p.centroid.z), "{p:?}");
        assert_eq!(p.rows, (20, 219), "{p:?}");
        // Without a background behind them (the first frame already shows them), the wall's
        // plane takes them apart from it: they are found, their hand cut where it is within
        // the sensor's noise of the wall.
        let mut fresh = Segmenter::default();
        fresh.segment(&info, &frame(true, 0.0), None, 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        let p = &people[0];
        assert_eq!(p.rows, (20, 219), "{p:?}");
        assert!(
            p.columns.0 == 140 && (200..220).contains(&p.columns.1),
            "{p:?}"
        );
    }

    #[test]
    fn someone_before_a_wall_from_the_first_frame_is_found() {
        // Rounded, their sides 20 cm deeper than their middle at 3 m, 15 cm before a wall:
        // near enough that their outline is one surface with it, far enough for the depth to
        // step by more than the sensor's noise.
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(3350);
        stand(&mut f, 140, 3000, true);
        let mut people = Vec::new();
        Segmenter::default().segment(&info(), &f, None, 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        assert_eq!(people[0].columns, (140, 179), "{people:?}");
        assert_eq!(people[0].rows, (20, 219), "{people:?}");
    }

    #[test]
    fn a_flat_board_the_size_of_someone_is_no_one() {
        let info = info();
        let mut seg = Segmenter::default();
        let mut people = Vec::new();
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        stand(&mut f, 60, 3000, false);
        stand(&mut f, 200, 3000, true);
        seg.segment(&info, &f, None, 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        assert_eq!(people[0].columns, (200, 239), "{people:?}");
    }

    /// Someone with a head, `depth` mm away, from column `left`: a head 16 pixels wide from
    /// row 20, shoulders sloping down from row 50 beside it to 40 wide, and 30 wide from row
    /// 100 down to row 219.
    fn someone(f: &mut DepthFrame, left: usize, depth: u16) {
        for v in 20..220 {
            let (a, b) = if v < 100 { (0, 40) } else { (5, 35) };
            for u in left + a..left + b {
                let top = match u.abs_diff(left + 20) {
                    ..8 => 20,
                    side => 42 + side,
                };
                if v < top {
                    continue;
                }
                let off = u.abs_diff(left + 20) as u16;
                f.depth_mm[v * 320 + u] = depth + off * off / 2;
            }
        }
    }

    /// Puts `depth` mm in the pixels of `rows` and `columns`.
    fn fill(
        f: &mut DepthFrame,
        rows: std::ops::Range<usize>,
        columns: std::ops::Range<usize>,
        depth: u16,
    ) {
        for v in rows {
            f.depth_mm[v * 320 + columns.start..v * 320 + columns.end].fill(depth);
        }
    }

    #[test]
    fn an_arm_held_out_over_a_striding_leg_is_no_second_person_and_two_side_by_side_are() {
        let info = info();
        let mut people = Vec::new();
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        someone(&mut f, 140, 2500);
        // The arm out at the shoulder, the hand raised at its end; the leg striding out under
        // it down to the floor (at the depth of the body's side, where they join it).
        fill(&mut f, 60..70, 180..240, 2690);
        fill(&mut f, 35..60, 230..240, 2690);
        fill(&mut f, 140..150, 180..225, 2690);
        fill(&mut f, 150..220, 215..235, 2690);
        Segmenter::default().segment(&info, &f, None, 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        assert_eq!(people[0].columns, (140, 239), "{people:?}");

        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        someone(&mut f, 120, 2500);
        someone(&mut f, 160, 2500);
        Segmenter::default().segment(&info, &f, None, 0.0, &mut people);
        assert_eq!(people.len(), 2, "{people:?}");
    }

    #[test]
    fn the_far_arm_held_out_past_a_body_turned_side_on_is_theirs_and_someone_behind_is_not() {
        let info = info();
        let mut people = Vec::new();
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        someone(&mut f, 140, 2500);
        // The far arm, 35 cm behind the body's edge (2.68 m there): too far for one surface,
        // and too small for anyone.
        fill(&mut f, 60..70, 180..240, 3030);
        let mut segmenter = Segmenter::default();
        segmenter.segment(&info, &f, None, 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        assert_eq!(people[0].columns, (140, 239), "{people:?}");
        let arm = segmenter.labels()[65 * 320 + 230];
        assert_eq!(arm, people[0].label);

        // Someone 80 cm behind, beside them, and a piece of them: no one's arm.
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        someone(&mut f, 140, 2500);
        someone(&mut f, 180, 3300);
        fill(&mut f, 60..70, 100..140, 3300);
        let mut segmenter = Segmenter::default();
        segmenter.segment(&info, &f, None, 0.0, &mut people);
        assert_eq!(people.len(), 2, "{people:?}");
        let near = people.iter().find(|p| p.columns.0 <= 140).unwrap();
        assert_eq!(near.columns.0, 140, "{people:?}");
        assert_ne!(segmenter.labels()[65 * 320 + 120], near.label);
    }

    #[test]
    fn someone_new_beside_someone_known_is_reported_from_their_third_frame_and_a_blip_never() {
        let info = info();
        let (mut alone, mut two) = (DepthFrame::new(320, 240), DepthFrame::new(320, 240));
        alone.depth_mm.fill(0);
        stand(&mut alone, 100, 3000, true);
        two.depth_mm.copy_from_slice(&alone.depth_mm);
        stand(&mut two, 150, 3000, true);
        let mut seg = Segmenter::default();
        let mut people = Vec::new();
        let mut ids = Vec::new();
        // Alone in the room: found in the first frame. Then a region beside them for two
        // frames (a blip), gone, and back from the sixth frame on.
        for (k, frame) in [&alone, &two, &two, &alone, &two, &two, &two, &two]
            .into_iter()
            .enumerate()
        {
            seg.segment(&info, frame, None, k as f64 / 30.0, &mut people);
            ids.push(people.iter().map(|p| p.id).collect::<Vec<_>>());
        }
        let first = ids[0].clone();
        assert_eq!(first.len(), 1, "{ids:?}");
        for k in 1..6 {
            assert_eq!(ids[k], first, "frame {k}: {ids:?}");
        }
        assert_eq!(ids[6].len(), 2, "{ids:?}");
        assert_eq!(ids[7], ids[6]);
        // The second, hidden for a moment, is back at once.
        seg.segment(&info, &alone, None, 8.0 / 30.0, &mut people);
        seg.segment(&info, &two, None, 9.0 / 30.0, &mut people);
        assert_eq!(people.iter().map(|p| p.id).collect::<Vec<_>>(), ids[6]);
    }

    #[test]
    fn a_piece_followed_apart_for_a_moment_that_joins_someone_again_leaves_them_their_id() {
        let info = info();
        let mut alone = DepthFrame::new(320, 240);
        alone.depth_mm.fill(0);
        stand(&mut alone, 100, 3000, true);
        // A piece beside them, wider than they are (the rest of someone coming out from
        // behind a post), then the two one surface.
        let mut apart = DepthFrame::new(320, 240);
        apart.depth_mm.copy_from_slice(&alone.depth_mm);
        for left in [150, 190] {
            stand(&mut apart, left, 3000, true);
        }
        let mut joined = DepthFrame::new(320, 240);
        joined.depth_mm.copy_from_slice(&apart.depth_mm);
        fill(&mut joined, 20..220, 140..150, 3200);
        let mut seg = Segmenter::default();
        let mut people = Vec::new();
        let mut ids = Vec::new();
        let frames = [
            &alone, &alone, &apart, &apart, &apart, &apart, &joined, &joined,
        ];
        for (k, frame) in frames.into_iter().enumerate() {
            seg.segment(&info, frame, None, k as f64 / 30.0, &mut people);
            ids.push(people.iter().map(|p| p.id).collect::<Vec<_>>());
        }
        let first = ids[0].clone();
        assert_eq!(first.len(), 1, "{ids:?}");
        assert_eq!(ids[5].len(), 2, "the piece is reported apart: {ids:?}");
        assert_eq!(ids[6], first, "joined, they keep their id: {ids:?}");
        assert_eq!(ids[7], first, "{ids:?}");
    }

    /// The floor 0.9 m below a level sensor.
    fn floor() -> Plane {
        Plane {
            normal: Vector3::new(0.0, 1.0, 0.0),
            offset_mm: 900.0,
        }
    }

    /// A body's rounding, for [`block`]: 17 cm deeper at its sides than in its middle column
    /// `mid` (counted from its first).
    fn round(mid: f64) -> impl Fn(usize) -> f64 {
        move |k| (k as f64 - mid).powi(2) * 170.0 / (mid * mid)
    }

    /// The index of the pixel showing the point `across` (sensor x, mm), `up` above the floor and
    /// `depth` mm away.
    fn pixel_of(across: f64, up: f64, depth: f64) -> usize {
        let (u, v) = info()
            .pixel(&Point3::new(across, up - 900.0, depth))
            .expect("in front of the sensor");
        v.round() as usize * 320 + u.round() as usize
    }

    /// Fills the pixels showing what stands between `across` (sensor x, mm) and from `up.0` to
    /// `up.1` above the floor, `depth` mm away (what the view shows of it), at each column
    /// `column(k)` mm deeper, `k` counted from its first column.
    fn block(
        f: &mut DepthFrame,
        across: (f64, f64),
        up: (f64, f64),
        depth: f64,
        column: impl Fn(usize) -> f64,
    ) {
        let info = info();
        let corner = |x: f64, h: f64| {
            let p = Point3::new(x, h - 900.0, depth);
            let (u, v) = info.pixel(&p).expect("in front of the sensor");
            // (Clipped to the view.)
            ((u.round() as usize).min(320), (v.round() as usize).min(240))
        };
        let (a, b) = (corner(across.0, up.1), corner(across.1, up.0));
        let (u0, u1) = (a.0.min(b.0), a.0.max(b.0));
        for v in a.1..b.1 {
            for u in u0..u1 {
                f.depth_mm[v * 320 + u] = (depth + column(u - u0)) as u16;
            }
        }
    }

    /// Someone 3 m away, and someone 80 cm behind them whose legs they hide, beside them
    /// (their middle 45 cm across from the nearer one's edge), and with `hand` a hand of the
    /// one behind reaching towards the nearer one's edge at 1.1 m up: from `hand` mm deep
    /// beside the edge, 50 mm deeper each column until it meets the one behind.
    fn behind_beside(hand: Option<u16>) -> DepthFrame {
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        // Each rounded: 17 cm deeper at their sides than in their middle.
        block(&mut f, (250.0, 700.0), (700.0, 1700.0), 3800.0, round(17.0));
        block(&mut f, (-250.0, 250.0), (0.0, 1750.0), 3000.0, round(24.0));
        if let Some(hand) = hand {
            let row = |h: f64| {
                info()
                    .pixel(&Point3::new(0.0, h - 900.0, 3000.0))
                    .unwrap()
                    .1
            };
            let (r0, r1) = (row(1180.0).round() as usize, row(1100.0).round() as usize);
            let line = &f.depth_mm[r0 * 320..(r0 + 1) * 320];
            // The nearer one's edge, the one behind beyond it (one way or the other across).
            let near = |u: usize| (1..3400).contains(&line[u]);
            let edge = (1..319).find(|&u| near(u) && line[u + 1] > 3700);
            let (edge, step) = match edge {
                Some(u) => (u as isize, 1),
                None => {
                    let u = (1..319).find(|&u| near(u) && line[u - 1] > 3700).unwrap();
                    (u as isize, -1)
                }
            };
            for v in r0..r1 {
                for k in 1.. {
                    let d = hand + 50 * (k - 1) as u16;
                    let i = v * 320 + (edge + step * k) as usize;
                    if d + 100 >= f.depth_mm[i] {
                        break;
                    }
                    f.depth_mm[i] = d;
                }
            }
        }
        f
    }

    /// Each person's id, and whether they are nearer than 3.3 m, in id order.
    fn near_or_far(people: &[Person]) -> Vec<(u32, bool)> {
        let mut ids: Vec<(u32, bool)> = people
            .iter()
            .map(|p| (p.id, p.centroid.z < 3300.0))
            .collect();
        ids.sort();
        ids
    }

    #[test]
    fn someone_far_off_too_few_pixels_to_be_anyone_is_someone_once_they_walk_and_a_lamp_never() {
        let info = info();
        let mut seg = Segmenter::default();
        let mut people = Vec::new();
        let mut first = None;
        // 4.5 m away, 16 cm wide (side on), their legs lost below 50 cm: under the pixels of
        // someone 5 m away; one walks at 1.2 m/s, the other stands.
        for k in 0..12 {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            let x = -600.0 + 40.0 * k as f64;
            block(&mut f, (x, x + 160.0), (500.0, 1450.0), 4500.0, round(5.0));
            block(&mut f, (800.0, 960.0), (500.0, 1450.0), 4500.0, round(5.0));
            seg.segment(&info, &f, Some(floor()), k as f64 / 30.0, &mut people);
            let r = &seg.regions[seg.labels[pixel_of(x + 80.0, 1000.0, 4500.0)] as usize];
            assert!(r.pixels < 676 && r.pixels > 400, "{}", r.pixels);
            assert!(
                people.iter().all(|p| p.centroid.x < 700.0),
                "{k}: {people:?}"
            );
            if first.is_none() && !people.is_empty() {
                first = Some(k);
            }
            if let Some(k0) = first {
                assert_eq!(people.len(), 1, "{k} (found at {k0}): {people:?}");
            }
        }
        // Once they have walked 15 cm.
        assert_eq!(first, Some(4));
        // Seen standing still from the first frame, no one.
        let mut seg = Segmenter::default();
        for k in 0..12 {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            block(
                &mut f,
                (-600.0, -440.0),
                (500.0, 1450.0),
                4500.0,
                round(5.0),
            );
            seg.segment(&info, &f, Some(floor()), k as f64 / 30.0, &mut people);
            assert!(people.is_empty(), "{k}: {people:?}");
        }
    }

    #[test]
    fn someone_behind_whose_legs_are_hidden_is_no_piece_of_the_one_before_them() {
        let info = info();
        let mut people = Vec::new();
        // Their hand meets the nearer one's edge 40 cm deeper than it: a piece's contact.
        let f = behind_beside(Some(3400));
        let mut seg = Segmenter::default();
        for k in 0..4 {
            seg.segment(&info, &f, Some(floor()), k as f64 / 30.0, &mut people);
        }
        assert_eq!(people.len(), 2, "{people:?}");
        let near = people.iter().find(|p| p.centroid.z < 3300.0).unwrap();
        assert!(near.centroid.z < 3100.0, "{people:?}");
    }

    #[test]
    fn two_known_apart_whom_one_surface_joins_are_parted_again_and_keep_their_ids() {
        let info = info();
        let mut people = Vec::new();
        let mut seg = Segmenter::default();
        let apart = behind_beside(None);
        // Then the hand of the one behind runs on in depth from the nearer one's edge.
        let joined = behind_beside(Some(3100));
        let mut ids = Vec::new();
        for (k, f) in [&apart, &apart, &apart, &apart, &joined, &joined]
            .into_iter()
            .enumerate()
        {
            seg.segment(&info, f, Some(floor()), k as f64 / 30.0, &mut people);
            ids.push(near_or_far(&people));
        }
        assert_eq!(ids[3].len(), 2, "{ids:?}");
        assert_eq!(ids[4], ids[3], "{ids:?}");
        assert_eq!(ids[5], ids[3], "{ids:?}");
        // One surface: the flood fill alone joins them.
        let mut fresh = Segmenter::default();
        fresh.segment(&info, &joined, Some(floor()), 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
    }

    #[test]
    fn someone_seen_beside_one_edge_of_a_wide_person_and_then_the_other_is_still_themselves() {
        let info = info();
        let mut people = Vec::new();
        let mut seg = Segmenter::default();
        // Someone holding their arms out, 1.2 m across at 2.5 m, and behind them, 3.3 m away,
        // the part of someone walking across that they do not hide: beside their right edge,
        // then hidden, then beside their left, 1.9 m across from where they were a tenth of a
        // second before.
        let scene = |behind: Option<(f64, f64)>| {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            if let Some(across) = behind {
                block(&mut f, across, (0.0, 1700.0), 3300.0, round(17.0));
            }
            block(&mut f, (-600.0, 600.0), (0.0, 1750.0), 2500.0, round(68.0));
            f
        };
        let right = scene(Some((700.0, 1100.0)));
        let hidden = scene(None);
        let left = scene(Some((-1100.0, -700.0)));
        let frames = [
            &right, &right, &right, &right, &hidden, &hidden, &left, &left, &left,
        ];
        let mut ids = Vec::new();
        for (k, f) in frames.into_iter().enumerate() {
            seg.segment(&info, f, Some(floor()), k as f64 / 30.0, &mut people);
            let far = people.iter().find(|p| p.centroid.z > 3000.0).map(|p| p.id);
            ids.push((people.len(), far));
        }
        assert_eq!(ids[3].0, 2, "{ids:?}");
        let them = ids[3].1;
        assert!(them.is_some(), "{ids:?}");
        assert_eq!(ids[6], (2, them), "back at once, as themselves: {ids:?}");
        assert_eq!(ids[8], (2, them), "{ids:?}");
    }

    #[test]
    fn the_legs_of_someone_bent_towards_the_sensor_are_no_one_come_out_from_behind_them() {
        let info = info();
        let mut people = Vec::new();
        let mut seg = Segmenter::default();
        // Someone 2.5 m away, and someone walking behind them 3.5 m away, beside them, then
        // hidden; then the one in front bends towards the sensor: their chest stays 2.5 m
        // away, and their legs, 35 cm behind it, are seen apart from it.
        let scene = |walker: bool, bent: bool| {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            if walker {
                block(&mut f, (350.0, 750.0), (0.0, 1700.0), 3500.0, round(17.0));
            }
            if bent {
                block(&mut f, (-200.0, 200.0), (0.0, 950.0), 2850.0, round(17.0));
                block(
                    &mut f,
                    (-250.0, 250.0),
                    (1000.0, 1750.0),
                    2500.0,
                    round(24.0),
                );
            } else {
                block(&mut f, (-250.0, 250.0), (0.0, 1750.0), 2500.0, round(24.0));
            }
            f
        };
        let (beside, hidden, bent) = (scene(true, false), scene(false, false), scene(false, true));
        let frames = [&beside, &beside, &beside, &beside, &hidden, &hidden, &bent];
        let mut ids = Vec::new();
        for (k, f) in frames.into_iter().enumerate() {
            seg.segment(&info, f, Some(floor()), k as f64 / 30.0, &mut people);
            ids.push(
                people
                    .iter()
                    .map(|p| (p.id, p.centroid.z as u32 / 100))
                    .collect::<Vec<_>>(),
            );
        }
        assert_eq!(ids[3].len(), 2, "{ids:?}");
        let walker = ids[3].iter().find(|(_, z)| *z >= 30).unwrap().0;
        assert!(ids[6].iter().all(|&(id, _)| id != walker), "{ids:?}");
        // Someone out from behind them at the walker's depth is the walker.
        let mut seg = Segmenter::default();
        let frames = [
            &beside, &beside, &beside, &beside, &hidden, &hidden, &beside,
        ];
        for (k, f) in frames.into_iter().enumerate() {
            seg.segment(&info, f, Some(floor()), k as f64 / 30.0, &mut people);
        }
        let back = people.iter().find(|p| p.centroid.z > 3000.0).map(|p| p.id);
        assert_eq!(back, Some(walker), "{people:?}");
    }

    #[test]
    fn someone_lost_for_a_moment_is_themselves_again_where_they_were_last_seen() {
        let info = info();
        let mut people = Vec::new();
        let mut seg = Segmenter::default();
        // Someone 2.5 m away whose middle moves 10 cm a frame for three frames (bending, say:
        // no walk), who is then lost for 0.4 s and found 20 cm from where they were last. Their
        // speed would have taken them 70 cm on.
        let at = |x: Option<f64>| {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            if let Some(x) = x {
                block(
                    &mut f,
                    (x - 250.0, x + 250.0),
                    (0.0, 1750.0),
                    2500.0,
                    round(24.0),
                );
            }
            f
        };
        let mut frames = vec![at(Some(0.0)); 4];
        frames.extend([100.0, 200.0, 300.0].map(|x| at(Some(x))));
        frames.extend((0..12).map(|_| at(None)));
        frames.push(at(Some(100.0)));
        let mut ids = Vec::new();
        for (k, f) in frames.iter().enumerate() {
            seg.segment(&info, f, Some(floor()), k as f64 / 30.0, &mut people);
            ids.push(people.iter().map(|p| p.id).collect::<Vec<_>>());
        }
        assert_eq!(ids[6].len(), 1, "{ids:?}");
        assert_eq!(ids.last(), Some(&ids[6]), "{ids:?}");
    }

    #[test]
    fn a_piece_not_yet_reported_does_not_take_the_place_of_the_one_it_was_cut_from() {
        let info = info();
        let mut people = Vec::new();
        let mut seg = Segmenter::default();
        // Someone 2.5 m away, an arm out, then seen in two parts (jumping, the legs kicked
        // towards the sensor: a part 30 cm nearer beside the rest), then only as the nearer
        // part, a little wider: nearer the piece's place than theirs, within reach of both, and
        // narrower than they were (no piece joining them again).
        // (Each part's middle column, for its rounding.)
        let scene = |parts: &[((f64, f64), f64, f64)]| {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            for &(across, depth, mid) in parts {
                block(&mut f, across, (0.0, 1750.0), depth, round(mid));
            }
            f
        };
        let whole = scene(&[((-450.0, 250.0), 2500.0, 40.0)]);
        let two = scene(&[((-450.0, 0.0), 2500.0, 26.0), ((50.0, 250.0), 2200.0, 13.0)]);
        let near = scene(&[((0.0, 250.0), 2200.0, 16.0)]);
        let frames = [&whole, &whole, &whole, &whole, &two, &near, &near, &near];
        let mut ids = Vec::new();
        for (k, f) in frames.into_iter().enumerate() {
            seg.segment(&info, f, Some(floor()), k as f64 / 30.0, &mut people);
            ids.push(people.iter().map(|p| p.id).collect::<Vec<_>>());
        }
        assert_eq!(ids[3].len(), 1, "{ids:?}");
        assert_eq!(ids[4], ids[3], "the piece waits: {ids:?}");
        assert!(ids[5..].iter().all(|frame| *frame == ids[3]), "{ids:?}");
    }

    #[test]
    fn someone_seen_either_side_of_whoever_hides_them_is_one_person_and_two_apart_are_two() {
        let info = info();
        let mut people = Vec::new();
        // Rounded: `side` mm deeper at their sides than in their middle column.
        let round =
            |mid: f64, side: f64| move |k: usize| (k as f64 - mid).powi(2) * side / (mid * mid);
        // Someone 2.5 m away, 50 cm across, hides the middle of whoever stands behind them:
        // `left` and `right` mm away, each side of them 27 cm of them in sight.
        let scene = |left: f64, right: f64| {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            // Each side 30 cm across, rounded about its middle.
            for (across, depth) in [((-600.0, -300.0), left), ((300.0, 600.0), right)] {
                let mid = 150.0 * info.intrinsics.fx / depth;
                block(&mut f, across, (0.0, 1700.0), depth, round(mid, 250.0));
            }
            let front = round(28.0, 170.0);
            block(&mut f, (-250.0, 250.0), (0.0, 1750.0), 2500.0, front);
            f
        };
        let mut seg = Segmenter::default();
        let one = scene(3300.0, 3300.0);
        for k in 0..4 {
            seg.segment(&info, &one, Some(floor()), k as f64 / 30.0, &mut people);
        }
        assert_eq!(people.len(), 2, "{people:?}");
        let near = people.iter().find(|p| p.centroid.z < 3000.0).unwrap();
        let far = people.iter().find(|p| p.centroid.z > 3000.0).unwrap();
        assert!(
            far.columns.0 < near.columns.0 && far.columns.1 > near.columns.1,
            "{people:?}"
        );
        // 40 cm apart in depth, they are two.
        let mut seg = Segmenter::default();
        let two = scene(3300.0, 3700.0);
        for k in 0..4 {
            seg.segment(&info, &two, Some(floor()), k as f64 / 30.0, &mut people);
        }
        assert_eq!(people.len(), 3, "{people:?}");
    }

    #[test]
    fn an_arm_of_the_one_in_front_that_runs_on_into_the_one_behind_is_parted_from_them() {
        let info = info();
        let mut people = Vec::new();
        // Someone 3 m away holding an arm out behind them, 1.0-1.2 m up, in front of someone
        // 50 cm farther, beside them: first the arm joins the body at their edge, then it is
        // seen apart from it (two columns without depth, the sensor's shadow) and runs on in
        // depth into the one
        // behind (1 cm deeper a column). The middle of the one in front lies outside what the
        // arm and the one behind span across, and the two are under 60 cm apart.
        let scene = |reaching: bool| {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            block(&mut f, (300.0, 700.0), (0.0, 1700.0), 3500.0, round(17.0));
            block(&mut f, (-250.0, 250.0), (0.0, 1750.0), 3000.0, round(24.0));
            if reaching {
                // (Columns count from the arm's far end, 65 cm across.)
                let deeper = |k: usize| 10.0 * 32usize.saturating_sub(k) as f64;
                block(&mut f, (270.0, 650.0), (1000.0, 1200.0), 3200.0, deeper);
                // Between the arm and the body's edge, the sensor's shadow.
                let at = |x: f64, h: f64, z: f64| {
                    let (u, v) = info.pixel(&Point3::new(x, h - 900.0, z)).unwrap();
                    (u.round() as usize, v.round() as usize)
                };
                let (top, bottom) = (at(0.0, 1200.0, 3200.0).1, at(0.0, 1000.0, 3200.0).1);
                let edge = at(250.0, 0.0, 3000.0).0;
                fill(&mut f, top..bottom, edge - 2..edge, 0);
            } else {
                block(&mut f, (250.0, 600.0), (1000.0, 1200.0), 3150.0, |_| 0.0);
            }
            f
        };
        let (held, reaching) = (scene(false), scene(true));
        let mut seg = Segmenter::default();
        let mut ids = Vec::new();
        for (k, f) in [&held, &held, &held, &held, &reaching, &reaching]
            .into_iter()
            .enumerate()
        {
            seg.segment(&info, f, Some(floor()), k as f64 / 30.0, &mut people);
            ids.push(near_or_far(&people));
            if k >= 4 {
                // No pixel of the one behind is nearer than halfway to the one in front.
                let behind = people.iter().find(|p| p.centroid.z > 3300.0).unwrap();
                let nearest = (0..f.depth_mm.len())
                    .filter(|&i| seg.labels()[i] == behind.label)
                    .map(|i| f.depth_mm[i])
                    .min();
                assert!(nearest > Some(3250), "{nearest:?} {people:?}");
            }
        }
        assert_eq!(ids[3].len(), 2, "{ids:?}");
        assert_eq!(ids[4], ids[3], "{ids:?}");
        assert_eq!(ids[5], ids[3], "{ids:?}");
        // One surface: the flood fill alone joins the arm to the one behind.
        let mut fresh = Segmenter::default();
        fresh.segment(&info, &reaching, Some(floor()), 0.0, &mut people);
        let behind = people.iter().find(|p| p.centroid.z > 3300.0).unwrap();
        assert!(
            (0..reaching.depth_mm.len())
                .any(|i| fresh.labels()[i] == behind.label && reaching.depth_mm[i] < 3250),
            "{people:?}"
        );
    }

    #[test]
    fn someone_known_alone_whose_outline_shows_two_heads_is_not_cut_and_a_newcomer_is() {
        let info = info();
        let mut people = Vec::new();
        // Someone with an arm out at the shoulder, 70 cm across at 2.5 m, then bent with the
        // hand raised beside the head: the outline shows two peaks over two legs, as two
        // people side by side would.
        let scene = |raised: bool| {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            someone(&mut f, 120, 2500);
            someone(&mut f, 160, 2500);
            if !raised {
                fill(&mut f, 20..50, 160..200, 0);
            }
            f
        };
        let (out, raised) = (scene(false), scene(true));
        let mut seg = Segmenter::default();
        let mut ids = Vec::new();
        // (A part cut off beside someone known would be reported from its third frame.)
        let frames = [&out, &out, &out, &out, &raised, &raised, &raised, &raised];
        for (k, f) in frames.into_iter().enumerate() {
            seg.segment(&info, f, None, k as f64 / 30.0, &mut people);
            ids.push(people.iter().map(|p| p.id).collect::<Vec<_>>());
        }
        assert_eq!(ids[3].len(), 1, "{ids:?}");
        assert!(ids[4..].iter().all(|frame| *frame == ids[3]), "{ids:?}");
        // Seen so from the first frame, they are two.
        Segmenter::default().segment(&info, &raised, None, 0.0, &mut people);
        assert_eq!(people.len(), 2, "{people:?}");
        // Someone known alone, then someone stepping in beside them: wider than the one known
        // was, so cut, and the newcomer reported from their third frame.
        let mut alone = DepthFrame::new(320, 240);
        alone.depth_mm.fill(0);
        someone(&mut alone, 120, 2500);
        let mut seg = Segmenter::default();
        for (k, f) in [&alone, &alone, &alone, &alone, &raised, &raised, &raised]
            .into_iter()
            .enumerate()
        {
            seg.segment(&info, f, None, k as f64 / 30.0, &mut people);
        }
        assert_eq!(people.len(), 2, "{people:?}");
    }

    #[test]
    fn a_piece_of_someone_floating_a_metre_up_is_no_one_by_itself() {
        // 18 cm from top to bottom, from 1 m up, 60 cm across, round: as high as anyone's top,
        // with the pixels of someone 5 m away, but no one stands there.
        let mut piece = DepthFrame::new(320, 240);
        block(
            &mut piece,
            (-300.0, 300.0),
            (1000.0, 1180.0),
            2500.0,
            round(30.0),
        );
        let mut people = Vec::new();
        Segmenter::default().segment(&info(), &piece, Some(floor()), 0.0, &mut people);
        assert!(people.is_empty(), "{people:?}");
        // Someone standing there is someone.
        block(
            &mut piece,
            (-250.0, 250.0),
            (0.0, 1000.0),
            2500.0,
            round(25.0),
        );
        Segmenter::default().segment(&info(), &piece, Some(floor()), 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
    }

    #[test]
    fn a_barrel_found_before_the_floor_was_known_is_no_one_bent_low_once_it_is() {
        let info = info();
        let mut people = Vec::new();
        // A barrel 75 cm high and 60 cm across, 2.5 m away: with no floor known, tall enough
        // for someone (0.4 m from top to bottom), and round, not flat.
        let mut barrel = DepthFrame::new(320, 240);
        block(
            &mut barrel,
            (-300.0, 300.0),
            (0.0, 750.0),
            2500.0,
            round(30.0),
        );
        let mut seg = Segmenter::default();
        seg.segment(&info, &barrel, None, 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        // Then the floor is found: lower than anyone stands, and never seen standing.
        for k in 1..4 {
            seg.segment(&info, &barrel, Some(floor()), k as f64 / 30.0, &mut people);
            assert!(people.is_empty(), "frame {k}: {people:?}");
        }
    }

    #[test]
    fn someone_known_who_bends_low_towards_the_sensor_is_still_themselves() {
        let info = info();
        let mut people = Vec::new();
        let round = |k: usize| (k as f64 - 20.0).powi(2) * 0.4;
        let mut standing = DepthFrame::new(320, 240);
        standing.depth_mm.fill(0);
        block(&mut standing, (-250.0, 250.0), (0.0, 1750.0), 3000.0, round);
        // Bent over towards the sensor: the legs up to the hips, 75 cm, and the back and head
        // 55 cm nearer, from 45 to 85 cm up. Lower than anyone, and apart in depth.
        let mut bent = DepthFrame::new(320, 240);
        bent.depth_mm.fill(0);
        block(&mut bent, (-150.0, 150.0), (0.0, 750.0), 3000.0, round);
        block(&mut bent, (-250.0, 250.0), (450.0, 850.0), 2450.0, round);
        let mut seg = Segmenter::default();
        let mut ids = Vec::new();
        let frames = [
            &standing, &standing, &standing, &standing, &bent, &bent, &bent,
        ];
        for (k, f) in frames.into_iter().enumerate() {
            seg.segment(&info, f, Some(floor()), k as f64 / 30.0, &mut people);
            ids.push(people.iter().map(|p| p.id).collect::<Vec<_>>());
        }
        assert_eq!(ids[3].len(), 1, "{ids:?}");
        for bent in &ids[4..] {
            assert_eq!(bent, &ids[3], "{ids:?}");
        }
        assert!(people[0].top_mm < 900.0, "{people:?}");
        // Seen so from the first frame, they are no one: nothing is known of them.
        Segmenter::default().segment(&info, &bent, Some(floor()), 0.0, &mut people);
        assert!(people.is_empty(), "{people:?}");
    }

    #[test]
    fn pixels_of_someone_behind_that_ran_on_into_the_one_in_front_do_not_make_the_front_theirs() {
        let info = info();
        let mut people = Vec::new();
        // Someone 2.5 m away, their head above their shoulders; behind them, at 3.3 m, someone
        // else, beside them at first and then all but hidden (the side nearer the front one
        // kept where it was): what shows of them is above the front one's shoulder, beside the
        // head.
        // (Their rounding stays with them: each column as deep as it was.)
        let column = |x: f64| {
            info.pixel(&Point3::new(x, -900.0, 3300.0))
                .unwrap()
                .0
                .round()
        };
        let scene = |behind: (f64, f64)| {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            let first = column(behind.0).min(column(behind.1)) - column(900.0).min(column(100.0));
            let rounded = round(34.0);
            block(&mut f, behind, (0.0, 1750.0), 3300.0, |k| {
                rounded((k as f64 + first) as usize)
            });
            block(&mut f, (-250.0, 250.0), (0.0, 1400.0), 2500.0, round(20.0));
            block(&mut f, (-100.0, 100.0), (1400.0, 1750.0), 2500.0, |_| 0.0);
            f
        };
        let mut seg = Segmenter::default();
        let beside = scene((100.0, 900.0));
        for k in 0..6 {
            seg.segment(&info, &beside, Some(floor()), k as f64 / 30.0, &mut people);
        }
        assert_eq!(people.len(), 2, "{people:?}");
        let front_pixel = pixel_of(0.0, 700.0, 2500.0);
        let front = people
            .iter()
            .find(|p| p.label == seg.labels()[front_pixel])
            .cloned()
            .expect("the one in front");
        let behind = people.iter().find(|p| p.id != front.id).unwrap().id;
        // A few of the front one's pixels went to the one behind in that frame, at the front
        // one's depth, as an edge's pixels can.
        let as_behind = seg.owners.iter().position(|&id| id == behind).unwrap() as u8 + 1;
        for (owner, _) in seg
            .owner
            .iter_mut()
            .zip(&seg.labels)
            .filter(|(_, label)| **label == front.label)
            .take(200)
        {
            *owner = as_behind;
        }
        let hidden = scene((100.0, 240.0));
        seg.segment(&info, &hidden, Some(floor()), 6.0 / 30.0, &mut people);
        let i = pixel_of(190.0, 1600.0, 3300.0);
        assert!(
            (3300..3500).contains(&hidden.depth_mm[i]),
            "the one behind shows there: {}",
            hidden.depth_mm[i]
        );
        let front_now = people
            .iter()
            .find(|p| p.id == front.id)
            .expect("the front one");
        // What shows of the one behind was theirs, at that depth, but the front one's region is
        // mostly the front one's: it is not the one behind's to join it to (were it, what shows
        // of them would go to the front one).
        assert_ne!(seg.labels()[i], front_now.label, "{people:?}");
    }

    #[test]
    fn someone_bending_towards_the_sensor_keeps_their_legs_and_a_box_behind_them_stays_apart() {
        let info = info();
        let mut people = Vec::new();
        let round = |k: usize| (k as f64 - 20.0).powi(2) * 0.4;
        // Up to the hips, the legs 3 m away; the trunk and head above, from 0.8 m to 1.5 m,
        // bending towards the sensor: 8 cm nearer each frame, to 45 cm nearer. Tall enough for
        // someone alone, off the floor; the legs lower than anyone.
        let pose = |nearer: f64| {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            block(&mut f, (-150.0, 150.0), (0.0, 800.0), 3000.0, round);
            block(
                &mut f,
                (-250.0, 250.0),
                (800.0, 1500.0),
                3000.0 - nearer,
                round,
            );
            f
        };
        let feet = info
            .pixel(&Point3::new(0.0, 100.0 - 900.0, 3000.0))
            .unwrap()
            .1;
        let frames: Vec<DepthFrame> = [0.0, 0.0, 0.0, 0.0, 80.0, 160.0, 240.0, 320.0, 400.0, 450.0]
            .into_iter()
            .map(pose)
            .collect();
        let mut seg = Segmenter::default();
        let mut ids = Vec::new();
        for (k, f) in frames.iter().enumerate() {
            seg.segment(&info, f, Some(floor()), k as f64 / 30.0, &mut people);
            ids.push(people.iter().map(|p| p.id).collect::<Vec<_>>());
            if k >= 3 {
                assert_eq!(people.len(), 1, "frame {k}: {people:?}");
                // Down to their feet: the legs, more than 30 cm behind the trunk from the
                // eighth frame on (too far for the halves of someone to be joined), are theirs.
                let p = &people[0];
                assert!(
                    p.rows.1 as f64 >= feet,
                    "frame {k}: {p:?}, feet at row {feet}"
                );
                assert_eq!(ids[k], ids[3], "{ids:?}");
            }
        }
        // Seen so from the first frame, nothing says the legs were theirs: the trunk alone.
        Segmenter::default().segment(&info, &frames[9], Some(floor()), 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        assert!((people[0].rows.1 as f64) < feet - 10.0, "{people:?}");
        // A box 60 cm behind someone, seen between their legs from the first frame, was never
        // theirs: it stays apart.
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        block(&mut f, (-60.0, 60.0), (0.0, 500.0), 3100.0, |_| 0.0);
        block(&mut f, (-250.0, -80.0), (0.0, 800.0), 2500.0, |_| 0.0);
        block(&mut f, (80.0, 250.0), (0.0, 800.0), 2500.0, |_| 0.0);
        block(&mut f, (-250.0, 250.0), (800.0, 1750.0), 2500.0, round);
        let mut seg = Segmenter::default();
        for k in 0..6 {
            seg.segment(&info, &f, Some(floor()), k as f64 / 30.0, &mut people);
        }
        assert_eq!(people.len(), 1, "{people:?}");
        let i = pixel_of(0.0, 250.0, 3100.0);
        assert_eq!(f.depth_mm[i], 3100, "the box is seen there");
        assert_ne!(seg.labels()[i], people[0].label, "{people:?}");
    }

    #[test]
    fn someone_bent_low_over_their_legs_is_one_person_with_them() {
        let info = info();
        let mut people = Vec::new();
        // Seen turned, crouched: the legs 3 m away up to 0.75 m, the back and head bent out over
        // them 20 cm farther, from 0.55 m to 1.2 m, overlapping them across by 12 cm (under half
        // the legs' width). Neither is anyone alone: the upper stands off the floor, the legs
        // are lower than anyone.
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        block(&mut f, (-100.0, 150.0), (0.0, 750.0), 3000.0, |_| 0.0);
        block(&mut f, (-450.0, 20.0), (550.0, 1200.0), 3200.0, |_| 0.0);
        let mut seg = Segmenter::default();
        seg.segment(&info, &f, Some(floor()), 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        let p = &people[0];
        // Down to their feet (what stands under 8 cm above the floor is never anyone's).
        let feet = info
            .pixel(&Point3::new(0.0, 100.0 - 900.0, 3000.0))
            .unwrap()
            .1;
        assert!(p.rows.1 as f64 >= feet, "{p:?}, the feet at row {feet}");
        assert!(p.top_mm > 1150.0, "{p:?}");
        // Side by side on the floor, two people are not joined by it.
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        let body = |k: usize| (k.abs_diff(19) * k.abs_diff(19) / 4) as f64;
        block(&mut f, (-700.0, -300.0), (0.0, 1750.0), 3000.0, body);
        block(&mut f, (300.0, 700.0), (0.0, 1700.0), 3000.0, body);
        Segmenter::default().segment(&info, &f, Some(floor()), 0.0, &mut people);
        assert_eq!(people.len(), 2, "{people:?}");
    }

    #[test]
    fn someone_filling_the_view_in_pieces_is_one_person_and_two_side_by_side_are_two() {
        let info = info();
        let mut people = Vec::new();
        // 1.25 m from the sensor, the view cuts off the legs and the crown: the body from 0.3
        // m to 1.5 m above the floor, and an arm held before it, 25 cm nearer, from 1 m down
        // past the bottom of the view. They overlap across by 17 cm (under half the arm's
        // 42 cm): two pieces, each a person's size, and two people without the rule.
        let body = |k: usize| (k.abs_diff(70) * k.abs_diff(70) / 32) as f64;
        let arm = |k: usize| (k.abs_diff(40) * k.abs_diff(40) / 32) as f64;
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        block(&mut f, (-450.0, 150.0), (0.0, 2000.0), 1250.0, body);
        block(&mut f, (0.0, 400.0), (0.0, 1000.0), 1000.0, arm);
        let mut seg = Segmenter::default();
        seg.segment(&info, &f, Some(floor()), 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        // Two people side by side at 1.25 m, the view cutting them both, do not overlap.
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        block(&mut f, (-600.0, -100.0), (0.0, 2000.0), 1300.0, body);
        block(&mut f, (100.0, 600.0), (0.0, 2000.0), 1250.0, body);
        Segmenter::default().segment(&info, &f, Some(floor()), 0.0, &mut people);
        assert_eq!(people.len(), 2, "{people:?}");
    }

    #[test]
    fn a_table_someone_touches_is_taken_off_them_and_a_leg_stretched_out_is_not() {
        let info = info();
        let mut people = Vec::new();
        // Someone 40 cm wide and 1.75 m tall, rounded, 3 m away; beside them, touching, a table
        // 0.75 m high and 80 cm across, as deep as their side.
        let body = |k: usize| (k.abs_diff(19) * k.abs_diff(19) / 4) as f64;
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        block(&mut f, (-200.0, 200.0), (0.0, 1750.0), 3000.0, body);
        let edge = 3000.0 + body(0);
        block(&mut f, (200.0, 1000.0), (0.0, 750.0), edge, |_| 0.0);
        Segmenter::default().segment(&info, &f, Some(floor()), 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        let alone = {
            let mut f = DepthFrame::new(320, 240);
            f.depth_mm.fill(0);
            block(&mut f, (-200.0, 200.0), (0.0, 1750.0), 3000.0, body);
            let mut alone = Vec::new();
            Segmenter::default().segment(&info, &f, Some(floor()), 0.0, &mut alone);
            alone
        };
        assert_eq!(alone.len(), 1, "{alone:?}");
        let (p, q) = (&people[0], &alone[0]);
        assert!(p.columns.0.abs_diff(q.columns.0) <= 1, "{p:?} {q:?}");
        assert!(p.columns.1.abs_diff(q.columns.1) <= 1, "{p:?} {q:?}");
        assert!(p.pixels.abs_diff(q.pixels) * 50 < q.pixels, "{p:?} {q:?}");

        // A leg stretched out to the side instead: its top slopes from the hip to the floor.
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        block(&mut f, (-200.0, 200.0), (0.0, 1750.0), 3000.0, body);
        for k in 0..8 {
            let x = 200.0 + 60.0 * k as f64;
            let top = 900.0 - 110.0 * k as f64;
            block(&mut f, (x, x + 60.0), (0.0, top), edge, |_| 0.0);
        }
        Segmenter::default().segment(&info, &f, Some(floor()), 0.0, &mut people);
        assert_eq!(people.len(), 1, "{people:?}");
        assert!(people[0].columns.0 + 5 < q.columns.0, "{people:?} {q:?}");
    }

    /// A back wall 3 m away filling the view, a radiator 10 cm before it (15 to 75 cm up) on
    /// either side, and someone 1.5 m from the sensor, 50 cm wide, from the floor past the top
    /// of the view, cutting the wall in two: a piece 1.9 m wide on one side, 40 cm on the
    /// other. Neither is flat (the radiator stands off it), nor wider or higher than anyone.
    fn wall_cut_in_two(time_s: f64) -> DepthFrame {
        let mut f = DepthFrame::new(320, 240);
        f.time_s = time_s;
        f.depth_mm.fill(0);
        block(&mut f, (-3000.0, 3000.0), (0.0, 3000.0), 3000.0, |_| 0.0);
        block(&mut f, (-1200.0, -300.0), (150.0, 750.0), 2900.0, |_| 0.0);
        block(&mut f, (1350.0, 3000.0), (150.0, 750.0), 2900.0, |_| 0.0);
        block(&mut f, (150.0, 650.0), (0.0, 1750.0), 1500.0, round(47.0));
        f
    }

    #[test]
    fn a_wall_someone_near_the_sensor_cuts_in_two_is_no_one_and_they_are_found() {
        let info = info();
        let mut seg = Segmenter::default();
        let mut people = Vec::new();
        // The wider piece shows more surface than anyone; the narrower one less, but most of
        // it lies on the wider one's plane. Without either rule, that piece is someone.
        for k in 0..6 {
            let t = f64::from(k) / 30.0;
            seg.segment(&info, &wall_cut_in_two(t), Some(floor()), t, &mut people);
            assert_eq!(people.len(), 1, "frame {k}: {people:?}");
            let p = &people[0];
            assert!((1450.0..1650.0).contains(&p.centroid.z), "frame {k}: {p:?}");
            assert!(p.columns.1 - p.columns.0 < 110, "frame {k}: {p:?}");
        }
    }

    #[test]
    fn the_plane_of_a_wall_with_a_door_open_before_it_is_the_walls() {
        let info = info();
        // A strip of wall 3 m away, 50 cm wide, 1.5 m high; at its edge a door stands open
        // towards the sensor, 1 m deep: from the wall's depth to 2 m away. One surface, whose
        // points' plane runs along neither.
        let mut f = DepthFrame::new(320, 240);
        f.depth_mm.fill(0);
        block(&mut f, (300.0, 800.0), (0.0, 1500.0), 3000.0, |_| 0.0);
        block(&mut f, (533.0, 700.0), (0.0, 1500.0), 2000.0, |k| {
            42.0 * k as f64
        });
        let mut seg = Segmenter::default();
        let mut people = Vec::new();
        seg.segment(&info, &f, Some(floor()), 0.0, &mut people);
        let label = seg.labels[pixel_of(550.0, 1000.0, 3000.0)] as usize;
        assert!(label > 0);
        let door = pixel_of(650.0, 1000.0, 2000.0);
        assert_eq!(seg.labels[door] as usize, label, "one surface");
        let all = seg.regions[label].plane();
        assert!(all.normal.z.abs() < 0.95, "{all:?}");
        let (wall, on) = seg.most_points_plane(label, 320).expect("a plane");
        assert!(on > 0.5, "{on}");
        assert!(wall.normal.z.abs() > 0.999, "{wall:?}");
        assert!(
            wall.distance(&Point3::new(550.0, 100.0, 3000.0)) < 5.0,
            "{wall:?}"
        );
    }
}
