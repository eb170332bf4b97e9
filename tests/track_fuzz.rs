//! Whatever a depth sensor or a damaged recording hands the trackers, they keep going: every
//! tracker rigmap has (and rigmap's behind `tracker_resolution = "half"`), given sequences of
//! frames of many sizes (one pixel to 320×240, and strips wide enough to be halved; the size
//! changing on the way),
//! filled with anything 16 bits hold (walls, floors, blocks, noise, single wild pixels, no depth
//! at all), with a clock that stalls, jumps ahead or runs back (a replay starting over). None
//! may panic; every skeleton they give has finite joints with confidences in 0..=1 under ids
//! unique in the frame, and the segmentation they draw covers the frame they were given.
//! `RIGMAP_FUZZ_CASES` scales the cases as for the loaders' harness (`tests/fuzz_loaders.rs`).

use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use rigmap::depth::{DepthFrame, DepthInfo, Intrinsics};
use rigmap::track::{TrackedUser, Tracker};

/// A tracker runs far slower than a loader (and unoptimised, as `cargo test` builds it, a
/// hundred times slower again): a hundredth of the loaders' cases, at least 16. Optimised,
/// `RIGMAP_FUZZ_CASES=400000 cargo test --release --test track_fuzz` tries 4000 in half a minute.
fn cases() -> u32 {
    let loaders: u32 = std::env::var("RIGMAP_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256);
    (loaders / 100).max(16)
}

/// What fills a frame before the blocks and pixels go on.
#[derive(Debug, Clone)]
enum Fill {
    /// One depth everywhere (0: nothing seen).
    Flat(u16),
    /// A floor seen from above it: far at the top row, near at the bottom.
    Floor { near: u16, far: u16 },
    /// Independent noise between two depths.
    Noise { seed: u64, lo: u16, hi: u16 },
}

#[derive(Debug, Clone)]
struct Scene {
    size: (u16, u16),
    fill: Fill,
    /// (left, top, width, height) as shares of the frame, and the depth.
    blocks: Vec<((f64, f64, f64, f64), u16)>,
    /// (pixel as a share of the frame, depth).
    pixels: Vec<(f64, u16)>,
    /// Seconds from the frame before.
    step_s: f64,
}

fn size() -> impl Strategy<Value = (u16, u16)> {
    prop_oneof![
        1 => Just((1, 1)),
        1 => Just((2, 3)),
        1 => Just((7, 5)),
        3 => Just((40, 30)),
        3 => Just((80, 60)),
        1 => Just((160, 120)),
        1 => Just((320, 240)),
        // Wide enough to be halved, low enough to be quick, even and odd.
        1 => Just((640, 6)),
        1 => Just((641, 5)),
    ]
}

fn depth() -> impl Strategy<Value = u16> {
    prop_oneof![Just(0u16), Just(u16::MAX), 400u16..8000, any::<u16>(),]
}

fn fill() -> impl Strategy<Value = Fill> {
    prop_oneof![
        depth().prop_map(Fill::Flat),
        (depth(), depth()).prop_map(|(near, far)| Fill::Floor { near, far }),
        (any::<u64>(), depth(), depth()).prop_map(|(seed, lo, hi)| Fill::Noise { seed, lo, hi }),
    ]
}

fn scene(size: (u16, u16)) -> impl Strategy<Value = Scene> {
    let share = 0.0..1.0f64;
    (
        prop_oneof![4 => Just(size), 1 => self::size()],
        fill(),
        prop::collection::vec(
            (
                (share.clone(), share.clone(), share.clone(), share.clone()),
                depth(),
            ),
            0..6,
        ),
        prop::collection::vec((share, depth()), 0..40),
        prop_oneof![
            8 => Just(1.0 / 30.0),
            1 => Just(0.0),
            1 => Just(-3.0),
            1 => Just(7.5),
            1 => -1e3..1e3f64,
        ],
    )
        .prop_map(|(size, fill, blocks, pixels, step_s)| Scene {
            size,
            fill,
            blocks,
            pixels,
            step_s,
        })
}

fn scenes() -> impl Strategy<Value = Vec<Scene>> {
    size().prop_flat_map(|s| prop::collection::vec(scene(s), 1..6))
}

fn render(scene: &Scene, time_s: f64, seq: u64) -> (DepthInfo, DepthFrame) {
    let (w, h) = scene.size;
    let info = DepthInfo {
        sensor: "fuzz".into(),
        width: w,
        height: h,
        intrinsics: Intrinsics::kinect_v1(w, h),
        mirrored: false,
        rate_hz: 30.0,
    };
    let mut frame = DepthFrame::new(w, h);
    frame.time_s = time_s;
    frame.seq = seq;
    let (w, h) = (usize::from(w), usize::from(h));
    match scene.fill {
        Fill::Flat(d) => frame.depth_mm.fill(d),
        Fill::Floor { near, far } => {
            for (v, row) in frame.depth_mm.chunks_exact_mut(w).enumerate() {
                let t = v as f64 / h.max(2).saturating_sub(1) as f64;
                row.fill((f64::from(far) + t * (f64::from(near) - f64::from(far))) as u16);
            }
        }
        Fill::Noise { seed, lo, hi } => {
            let (lo, hi) = (lo.min(hi), lo.max(hi));
            let mut x = seed | 1;
            for d in &mut frame.depth_mm {
                // xorshift: the noise is the case's, reproducible.
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                *d = lo + (x % (u64::from(hi - lo) + 1)) as u16;
            }
        }
    }
    for &((l, t, bw, bh), d) in &scene.blocks {
        let (u0, v0) = ((l * w as f64) as usize, (t * h as f64) as usize);
        let (u1, v1) = (
            (u0 + (bw * w as f64) as usize + 1).min(w),
            (v0 + (bh * h as f64) as usize + 1).min(h),
        );
        for v in v0..v1 {
            frame.depth_mm[v * w + u0..v * w + u1].fill(d);
        }
    }
    for &(at, d) in &scene.pixels {
        let i = ((at * (w * h) as f64) as usize).min(w * h - 1);
        frame.depth_mm[i] = d;
    }
    (info, frame)
}

fn trackers() -> Vec<Box<dyn Tracker>> {
    let mut all: Vec<Box<dyn Tracker>> = rigmap::track::NAMES
        .iter()
        .map(|n| rigmap::track::by_name(n).unwrap())
        .collect();
    all.push(Box::new(rigmap::track::halve::Halved::new(
        rigmap::track::by_name("rigmap").unwrap(),
    )));
    all
}

fn check(
    tracker: &dyn Tracker,
    frame: &DepthFrame,
    users: &[TrackedUser],
) -> Result<(), TestCaseError> {
    let name = tracker.name();
    prop_assert!(users.len() <= 16, "{name}: {} users", users.len());
    for (k, u) in users.iter().enumerate() {
        prop_assert!(
            users[..k].iter().all(|o| o.id != u.id),
            "{name}: id {} twice",
            u.id
        );
        prop_assert_eq!(u.skeleton.joints.len(), 15, "{}: user {}", name, u.id);
        for j in &u.skeleton.joints {
            prop_assert!(
                j.position.coords.iter().all(|c| c.is_finite()),
                "{name}: user {}: a joint at {:?}",
                u.id,
                j.position
            );
            prop_assert!(
                (0.0..=1.0).contains(&j.confidence),
                "{name}: user {}: confidence {}",
                u.id,
                j.confidence
            );
        }
    }
    if let Some((labels, _)) = tracker.labels() {
        prop_assert_eq!(
            labels.len(),
            frame.depth_mm.len(),
            "{}: the segmentation of a {}x{} frame",
            name,
            frame.width,
            frame.height
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct("proptest-regressions/track_fuzz.txt"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn trackers_keep_going_on_any_frames(scenes in scenes()) {
        let mut trackers = trackers();
        let mut users = Vec::new();
        let mut time_s = 0.0;
        for (seq, scene) in scenes.iter().enumerate() {
            time_s += scene.step_s;
            let (info, frame) = render(scene, time_s, seq as u64);
            for tracker in &mut trackers {
                tracker.track(&info, &frame, &mut users);
                check(tracker.as_ref(), &frame, &users)?;
            }
        }
    }
}

/// The frames the harness draws from are what they say: a floor is near at the bottom and far
/// at the top, blocks land where they are put, and noise stays within its depths.
#[test]
fn the_scenes_are_drawn_as_described() {
    let scene = Scene {
        size: (40, 30),
        fill: Fill::Floor {
            near: 1000,
            far: 5000,
        },
        blocks: vec![((0.5, 0.5, 0.1, 0.1), 2000)],
        pixels: vec![(0.0, 7)],
        step_s: 0.0,
    };
    let (info, frame) = render(&scene, 1.5, 3);
    assert_eq!((info.width, frame.width, frame.height), (40, 40, 30));
    assert_eq!((frame.time_s, frame.seq), (1.5, 3));
    assert_eq!(frame.depth_mm[0], 7);
    assert_eq!(frame.depth_mm[1], 5000);
    assert_eq!(frame.depth_mm[29 * 40], 1000);
    assert_eq!(frame.depth_mm[15 * 40 + 20], 2000);
    let noise = Scene {
        fill: Fill::Noise {
            seed: 9,
            lo: 3000,
            hi: 3100,
        },
        blocks: vec![],
        pixels: vec![],
        ..scene
    };
    let (_, frame) = render(&noise, 0.0, 0);
    assert!(frame.depth_mm.iter().all(|d| (3000..=3100).contains(d)));
    assert!(frame.depth_mm.iter().any(|&d| d != frame.depth_mm[0]));
}
