//! The open tracker's stages on real and synthetic depth: the floor, and the people standing
//! on it with ids kept over time.

mod common;

use rigmap::depth::paced::Frames;
use rigmap::depth::rdepth::Reader;
use rigmap::depth::{DepthFrame, pcd};
use rigmap::source::follow::Follow;
use rigmap::track::floor::{Floor, Plane};
use rigmap::track::segment::Segmenter;

fn cloud() -> (rigmap::depth::DepthInfo, DepthFrame) {
    let mut c = pcd::Cloud::open(&common::third_party("depth/pcl_five_people.pcd")).unwrap();
    let mut f = DepthFrame::new(1, 1);
    assert!(c.next_frame(&mut f).unwrap());
    (c.info().clone(), f)
}

#[test]
fn the_floor_under_pcls_five_people_is_the_one_pcl_finds() {
    let (info, f) = cloud();
    let mut floor = Floor::default();
    let plane = floor.update(&info, &f).expect("a floor");
    // PCL's own test: (a, b, c, d) = (-0.0103586, 0.997011, 0.0765573, -1.26614) in its camera
    // frame (+X right, +Y down, metres). In sensor space (+X left, +Y up, millimetres), up:
    // normal (a, b, -c), offset -1000 d.
    let pcl = Plane {
        normal: nalgebra::Vector3::new(-0.0103586, 0.997011, -0.0765573).normalize(),
        offset_mm: 1266.14,
    };
    let angle = plane.angle_deg(&pcl);
    eprintln!(
        "floor {plane:?}: {angle:.2}° from PCL's, offset {:.0} mm against 1266",
        plane.offset_mm
    );
    assert!(angle < 2.0, "{angle}°");
    assert!((plane.offset_mm - pcl.offset_mm).abs() < 50.0, "{plane:?}");
}

#[test]
fn pcls_five_people_are_five_people() {
    let (info, f) = cloud();
    let mut floor = Floor::default();
    let plane = floor.update(&info, &f);
    let mut seg = Segmenter::default();
    let mut people = Vec::new();
    seg.segment(&info, &f, plane, 0.0, &mut people);
    for p in &people {
        eprintln!("{p:?}");
    }
    assert_eq!(people.len(), 5);
    let mut ids: Vec<u32> = people.iter().map(|p| p.id).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), 5);
}

#[test]
fn the_desk_a_real_kinect_stands_on_is_no_floor_and_the_two_seated_at_it_are_found() {
    // A real Kinect v1 on a desk, two people seated at it 0.6–1.2 m away, no floor in view.
    let mut dump =
        rigmap::depth::fakenect::Dump::open(&common::third_party("depth/fakenect_desk")).unwrap();
    let info = dump.info().clone();
    let (mut floor, mut seg, mut people) = (Floor::default(), Segmenter::default(), Vec::new());
    let mut tracker = rigmap::track::by_name("rigmap").unwrap();
    let mut users = Vec::new();
    let mut f = DepthFrame::new(1, 1);
    let mut frames = 0;
    while dump.next_frame(&mut f).unwrap() {
        frames += 1;
        // The desk is the lowest surface in view, and flat: it was taken for the floor, and
        // the two, their heads 0.5–0.6 m above it, were lower than anyone stands.
        let plane = floor.update(&info, &f);
        assert_eq!(plane, None, "frame {}", f.seq);
        let table = floor.table().expect("the desk");
        assert!(
            (30.0..200.0).contains(&table.offset_mm) && table.normal.y > 0.9,
            "{table:?}"
        );
        seg.stand_on(floor.table());
        seg.segment(&info, &f, plane, f.time_s, &mut people);
        tracker.track(&info, &f, &mut users);
    }
    assert_eq!(frames, 6);
    for p in &people {
        eprintln!("{p:?}");
    }
    // The two seated, each apart from the desk before them: the desk fills the lower third of
    // the view, and with it one of them reached row 456 of 480.
    let near: Vec<_> = people.iter().filter(|p| p.centroid.z < 1500.0).collect();
    assert_eq!(near.len(), 2, "{people:?}");
    for p in &near {
        assert!(p.rows.1 < 320, "{p:?}");
    }
    // The tracker finds them too, each with a skeleton.
    let torsos: Vec<f64> = users
        .iter()
        .filter_map(|u| u.sensor_joints().get("torso").map(|t| t[2]))
        .filter(|&z| z < 1500.0)
        .collect();
    assert_eq!(torsos.len(), 2, "{users:?}");
}

/// CesiumMan waving, as the tracker's tests take them.
const WAVING: (&str, &str) = (
    "gltf/CesiumMan.glb",
    "bvh/animdrawings_fair1_wave_hello.bvh",
);
/// RiggedFigure hopping, as the second person of a take.
const HOPPING: (&str, &str) = ("gltf/RiggedFigure.glb", "bvh/cmu_131_03_start_hop_stop.bvh");

/// A synthetic take of CesiumMan waving, `frames` frames at 320×240, with RiggedFigure hopping
/// as a `second` person.
fn take(name: &str, second: bool, frames: usize) -> tempfile::TempPath {
    rendered(
        name,
        WAVING,
        second.then_some(HOPPING),
        (2.5, 0.0),
        Some(frames),
    )
}

/// rigmap's tracker on the take at `path`, as `rigmap track-eval` scores it.
fn score(path: &std::path::Path) -> rigmap::track::eval::Report {
    score_by("rigmap", path)
}

fn score_by(tracker: &str, path: &std::path::Path) -> rigmap::track::eval::Report {
    let mut tracker = rigmap::track::by_name(tracker).unwrap();
    let report = rigmap::track::eval::evaluate(
        path,
        tracker.as_mut(),
        &rigmap::track::eval::Pictures::default(),
    )
    .unwrap();
    eprintln!("{report:?}");
    report
}

#[test]
fn a_synthetic_performer_is_found_on_the_floor_and_keeps_one_id() {
    let path = take("one", false, 30);
    let mut r = Reader::open(&path).unwrap();
    let info = r.info().clone();
    let (mut floor, mut seg, mut people) = (Floor::default(), Segmenter::default(), Vec::new());
    let mut f = DepthFrame::new(1, 1);
    let mut ids = Vec::new();
    while r.next_frame(&mut f).unwrap() {
        let plane = floor.update(&info, &f).expect("the floor is in view");
        // The sensor stands 0.9 m above the floor, level: the far floor, seen coarsely, and
        // the foot of the wall do not tilt or lift it.
        assert!((plane.offset_mm - 900.0).abs() < 15.0, "{plane:?}");
        assert!(plane.normal.y.acos().to_degrees() < 0.5, "{plane:?}");
        seg.segment(&info, &f, Some(plane), f.time_s, &mut people);
        assert_eq!(people.len(), 1, "frame {}: {people:?}", f.seq);
        ids.push(people[0].id);
        // The person's pixels are the truth's: most of each is in the other.
        let truth = r.labels();
        let found = seg.labels();
        let mine = |i: usize| found[i] == people[0].label;
        let both = (0..truth.len())
            .filter(|&i| truth[i] == 1 && mine(i))
            .count();
        let theirs = truth.iter().filter(|&&l| l == 1).count();
        let ours = (0..truth.len()).filter(|&i| mine(i)).count();
        assert!(both as f64 > 0.9 * theirs as f64, "{both} of {theirs}");
        assert!(both as f64 > 0.9 * ours as f64, "{both} of {ours}");
    }
    assert!(ids.iter().all(|&i| i == ids[0]), "{ids:?}");
}

#[test]
fn two_synthetic_people_are_two_ids() {
    let path = take("two", true, 10);
    let mut r = Reader::open(&path).unwrap();
    let info = r.info().clone();
    let (mut floor, mut seg, mut people) = (Floor::default(), Segmenter::default(), Vec::new());
    let mut f = DepthFrame::new(1, 1);
    while r.next_frame(&mut f).unwrap() {
        let plane = floor.update(&info, &f);
        seg.segment(&info, &f, plane, f.time_s, &mut people);
        assert_eq!(people.len(), 2, "frame {}: {people:?}", f.seq);
        let mut ids: Vec<u32> = people.iter().map(|p| p.id).collect();
        ids.sort_unstable();
        assert_eq!(ids, [1, 2], "frame {}", f.seq);
    }
}

#[test]
fn the_tracker_keeps_a_waving_performer_and_their_bones_steady() {
    // What `rigmap track-eval` reports on a recording without truth, on one whose truth says
    // the performer is in view throughout.
    let path = take("steady", false, 45);
    let mut tracker = rigmap::track::by_name("rigmap").unwrap();
    let s = rigmap::track::eval::steadiness(&path, tracker.as_mut(), Follow::First).unwrap();
    eprintln!("{s:?}");
    assert_eq!(s.frames, 45);
    assert_eq!(s.ids, 1, "{s:?}");
    assert_eq!((s.followed_frames, s.longest_run), (45, 45), "{s:?}");
    let bone = |name: &str| s.bones.iter().find(|b| b.0 == name).unwrap().clone();
    // The forest's elbows and knees are steadied by the frame before (the extrema tracker's
    // forearms were steady in 70–80% of the frames when its elbow was a share of the path).
    // The waving forearm's hand is halfway between the fingertips' reading and the forest's,
    // and its elbow the forest's votes': it kept its length within 10% in every one of these
    // frames (with the elbow its part's mode, as the release before had it, 89%).
    for (name, least) in [
        ("upper_arm.L", 0.9),
        ("upper_arm.R", 0.9),
        ("thigh.L", 0.9),
        ("thigh.R", 0.9),
        ("shin.L", 0.9),
        ("shin.R", 0.9),
        ("forearm.L", 0.9),
        ("forearm.R", 0.9),
    ] {
        let (_, median, steady) = bone(name);
        assert!((100.0..600.0).contains(&median), "{name}: {median} mm");
        assert!(steady >= least, "{name}: {:.0}% within 10%", 100.0 * steady);
    }
}

#[test]
fn a_performer_hidden_for_a_moment_goes_out_of_view_and_comes_back_under_their_id() {
    use rigmap::depth::rdepth::Writer;
    use rigmap::depth::{Playback, open_file};
    use rigmap::source::follow::Follow;
    use rigmap::source::tracked::TrackedSource;
    use rigmap::source::{Event, Source, SourceError};

    // The waving performer, their pixels blanked (as a passer-by's shadow would) for 10
    // frames, a third of a second.
    let path = take("hidden", false, 45);
    let hidden = common::scratch_file("track", "hidden-blanked", ".rdepth");
    let mut r = Reader::open(&path).unwrap();
    let info = r.info().clone();
    let mut w = Writer::create(&hidden, &info, true).unwrap();
    let mut f = DepthFrame::new(1, 1);
    while r.next_frame(&mut f).unwrap() {
        if (15..25).contains(&f.seq) {
            for (d, &l) in f.depth_mm.iter_mut().zip(r.labels()) {
                if l == 1 {
                    *d = 0;
                }
            }
        }
        w.write(&f, Some(r.labels()), r.truth()).unwrap();
    }
    w.finish().unwrap();

    let depth = open_file(
        &hidden,
        Playback {
            speed: 0.0,
            looping: false,
        },
    )
    .unwrap();
    let tracker = rigmap::track::by_name("rigmap").unwrap();
    let mut source = TrackedSource::new(depth, tracker, Follow::First, false);
    let (mut events, mut frames) = (Vec::new(), 0);
    loop {
        match source.next(std::time::Duration::from_secs(5)) {
            Ok(Some(Event::Frame(_))) => frames += 1,
            Ok(Some(e)) => events.push(e),
            Ok(None) => {}
            Err(SourceError::Finished(_)) => break,
            Err(e) => panic!("{e}"),
        }
    }
    assert_eq!(
        events,
        [
            Event::UserFound(1),
            Event::UserOutOfView(1),
            Event::UserInView(1),
            Event::UserLost(1)
        ],
        "{frames} frames"
    );
    assert_eq!(frames, 35);
}

#[test]
fn two_people_crossing_keep_their_ids_and_the_hidden_one_is_found_again_at_once() {
    // CesiumMan waves at 2.5 m; RiggedFigure walks across 0.8 m behind them (from the sensor's
    // left to its right in 3 s), hidden behind them halfway.
    let wave = (
        "gltf/CesiumMan.glb",
        "bvh/animdrawings_fair1_wave_hello.bvh",
    );
    let out = crossing("crossing", wave, "gltf/RiggedFigure.glb", 2.5);
    // Per true person, the ids the segmenter gave them, each frame they were found (a found
    // person is the true one most of whose pixels they hold).
    let mut r = Reader::open(&out).unwrap();
    let info = r.info().clone();
    let (mut floor, mut seg, mut people) = (Floor::default(), Segmenter::default(), Vec::new());
    let mut f = DepthFrame::new(1, 1);
    let mut ids: [Vec<u32>; 2] = [Vec::new(), Vec::new()];
    let mut crosser_pixels = Vec::new();
    let mut crosser_x = Vec::new();
    while r.next_frame(&mut f).unwrap() {
        let plane = floor.update(&info, &f);
        seg.segment(&info, &f, plane, f.time_s, &mut people);
        let truth = r.labels();
        crosser_pixels.push(truth.iter().filter(|&&l| l == 2).count());
        let t = r.truth().unwrap();
        crosser_x.push(t.users[1].joints["nite"]["torso"][0]);
        for p in &people {
            let mut counts = [0usize; 3];
            for (i, &l) in seg.labels().iter().enumerate() {
                if l == p.label && truth[i] <= 2 {
                    counts[usize::from(truth[i])] += 1;
                }
            }
            for who in 1..=2 {
                if 2 * counts[who] > p.pixels {
                    ids[who - 1].push(p.id);
                }
            }
        }
    }
    // The crosser did cross: from well on one side to well on the other, hidden on the way.
    assert!(
        crosser_x[0] > 1000.0 && crosser_x[89] < -1000.0,
        "{crosser_x:?}"
    );
    // Mostly hidden: under a third of their pixels in sight, for a few frames.
    let most = *crosser_pixels.iter().max().unwrap();
    let hidden = crosser_pixels.iter().filter(|&&n| 3 * n < most).count();
    assert!(hidden >= 3, "hidden in {hidden} frames: {crosser_pixels:?}");
    for (who, seen) in ids.iter().enumerate() {
        eprintln!("person {}: ids {seen:?}", who + 1);
        assert!(
            seen.len() >= 75,
            "person {} found in {} frames",
            who + 1,
            seen.len()
        );
        assert!(
            seen.iter().all(|&i| i == seen[0]),
            "person {}: {seen:?}",
            who + 1
        );
    }
    assert_ne!(ids[0][0], ids[1][0]);
    // And so the whole tracker, as `rigmap track-eval` scores it.
    let report = score(&out);
    assert_eq!(report.id_swaps, 0);
    assert_eq!(report.acquired_within_half_s, 1.0, "{report:?}");
    assert!(report.found_fraction > 0.9, "{report:?}");
    // Nothing but the two of them is taken for anyone.
    assert_eq!(report.phantom_fraction, 0.0, "{report:?}");
}

#[test]
fn someone_waving_close_to_the_sensor_hides_a_crosser_who_comes_out_as_themselves() {
    // RiggedFigure waves at 1.5 m, their arms out across most of the view; Godot's mannequin
    // walks across 0.8 m behind them. Seen beside one edge of them and then the other (and
    // in pieces either side for a while), the walker is one person and keeps their id.
    let wave = (
        "gltf/RiggedFigure.glb",
        "bvh/animdrawings_fair1_wave_hello.bvh",
    );
    let out = crossing("crossing-close", wave, "gltf/godot_mannequiny.glb", 1.5);
    let report = score(&out);
    assert_eq!(report.id_swaps, 0, "{report:?}");
    assert_eq!(report.acquired_within_half_s, 1.0, "{report:?}");
    assert!(report.found_fraction > 0.9, "{report:?}");
}

/// A synthetic take of `first` (a body and a clip in `tests/data`) at 320×240, `distance_m` from
/// the sensor, while `crosser` (a body) walks across 0.8 m behind them (CMU's walk), 90 frames,
/// in a scratch file named after `name`.
fn crossing(name: &str, first: (&str, &str), crosser: &str, distance_m: f64) -> tempfile::TempPath {
    use rigmap::synth::{Person, SynthSettings, synth};
    let out = common::scratch_file("track", name, ".rdepth");
    let settings = SynthSettings {
        person: Person {
            body: common::third_party(first.0),
            motion: common::third_party(first.1),
        },
        second: Some(Person {
            body: common::third_party(crosser),
            motion: common::third_party("bvh/cmu_131_01_start_walk_stop.bvh"),
        }),
        second_crosses: true,
        distance_m,
        width: 320,
        height: 240,
        max_frames: Some(90),
        ..SynthSettings::default()
    };
    synth(&settings, &out).unwrap();
    out
}

/// A synthetic take of `first` (a body and a clip in `tests/data`) at 320×240, `distance_m`
/// from the sensor and turned `yaw_deg`, with a `second` person, `frames` long (the whole clip
/// with `None`), in a scratch file named after `name`.
fn rendered(
    name: &str,
    first: (&str, &str),
    second: Option<(&str, &str)>,
    (distance_m, yaw_deg): (f64, f64),
    frames: Option<usize>,
) -> tempfile::TempPath {
    use rigmap::synth::{Person, SynthSettings, synth};
    let person = |(body, clip): (&str, &str)| Person {
        body: common::third_party(body),
        motion: common::third_party(clip),
    };
    let path = common::scratch_file("track", name, ".rdepth");
    let settings = SynthSettings {
        person: person(first),
        second: second.map(person),
        distance_m,
        yaw_deg,
        width: 320,
        height: 240,
        max_frames: frames,
        ..SynthSettings::default()
    };
    synth(&settings, &path).unwrap();
    path
}

#[test]
fn someone_hopping_beside_the_table_is_found_apart_from_it() {
    // Turned 45° towards the table, the whole hop (276 frames) takes CesiumMan against it: the
    // table and they were one region, found in 81% of the frames and a phantom in 19%.
    let hop = ("gltf/CesiumMan.glb", "bvh/cmu_131_03_start_hop_stop.bvh");
    let path = rendered("table", hop, None, (2.5, 45.0), None);
    let report = score(&path);
    assert!(report.found_fraction >= 0.9, "{report:?}");
    assert!(report.phantom_fraction <= 0.1, "{report:?}");
}

#[test]
fn a_walkers_feet_are_read_at_their_ankles_from_the_whole_foot_not_its_tip() {
    // RiggedFigure walking towards the sensor: placed from the toes' tip alone, the feet were
    // within 10 cm in 75% (left) and 48% (right) of the frames; now 87% and 62%.
    let walk = (
        "gltf/RiggedFigure.glb",
        "bvh/cmu_131_01_start_walk_stop.bvh",
    );
    let path = rendered("feet", walk, None, (2.5, 0.0), Some(60));
    let report = score(&path);
    let within = |joint: &str| report.joints[joint].within_10cm;
    let (left, right) = (within("left_foot"), within("right_foot"));
    assert!(left >= 0.55 && right >= 0.55, "{left} {right}");
    assert!(left + right >= 1.4, "{left} {right}");
}

#[test]
fn a_walker_turned_away_has_each_foot_on_its_own_side() {
    // The mannequin walking 2.5 m from the sensor, turned 45° to its right: a foot put forward
    // is on the other side of the other in X, so sides read along X alone crossed the legs
    // (left foot within 10 cm in 60% of the frames, left knee 57%); read across the body as its
    // turn has it, 77% and 77%. The sides are the extrema tracker's rule: it is scored alone.
    // rigmap's tracker keeps its feet, and places the knees, hips and upper body by the forest:
    // 61% of all joints within 10 cm to its 57%.
    let walk = (
        "gltf/godot_mannequiny.glb",
        "bvh/cmu_131_01_start_walk_stop.bvh",
    );
    let path = rendered("turned-walk", walk, None, (2.5, -45.0), Some(60));
    let report = score_by("extrema", &path);
    let within = |joint: &str| report.joints[joint].within_10cm;
    let (foot, knee) = (within("left_foot"), within("left_knee"));
    assert!(
        foot >= 0.7 && knee >= 0.7,
        "left foot {foot}, left knee {knee}"
    );
    let rigmap = score(&path);
    assert!(
        rigmap.joints["left_foot"].within_10cm >= 0.7,
        "{:?}",
        rigmap.joints["left_foot"]
    );
    assert!(
        rigmap.overall.within_10cm > report.overall.within_10cm,
        "rigmap {} against extrema {}",
        rigmap.overall.within_10cm,
        report.overall.within_10cm
    );
}

#[test]
fn someone_whose_head_the_view_cuts_off_is_sized_as_an_adult() {
    // The mannequin (1.8 m) waving 1.5 m from the sensor, which sees up to 1.49 m above the
    // floor there: the top of the view cuts through their head. Sized by what the view shows
    // of them, 60% of their joints were within 10 cm; sized as an adult, 68%.
    let near = ("gltf/godot_mannequiny.glb", WAVING.1);
    let path = rendered("near", near, None, (1.5, 0.0), Some(60));
    let report = score(&path);
    let within = report.overall.within_10cm;
    assert!(within >= 0.64, "{within}");
}

#[test]
fn someone_whose_feet_are_below_the_view_stands_on_the_floor() {
    // CesiumMan waving 1.5 m from the sensor, which sees down to 0.21 m above the floor there:
    // the bottom of the view cuts off the shins. Hung below the hips, the feet were within
    // 10 cm in 20% (left) and 18% (right) of the frames; stood on the floor under where the legs
    // leave the view, 87% and 77%.
    let path = rendered("cut-feet", WAVING, None, (1.5, 0.0), Some(60));
    let report = score(&path);
    let within = |joint: &str| report.joints[joint].within_10cm;
    let (left, right) = (within("left_foot"), within("right_foot"));
    assert!(left >= 0.6 && right >= 0.6, "{left} {right}");
}

#[test]
fn a_walker_mostly_hidden_behind_someone_is_held_whole_not_read_from_what_shows() {
    // CesiumMan waves at 1.8 m; Godot's mannequin walks across 0.8 m behind them. For a few
    // frames only their legs show beside CesiumMan's, or their head and an arm: a skeleton
    // read from those put their torso at their knees, 50–70 cm from it.
    let out = crossing("crossing-hidden", WAVING, "gltf/godot_mannequiny.glb", 1.8);
    let mut r = Reader::open(&out).unwrap();
    let info = r.info().clone();
    let mut tracker = rigmap::track::by_name("rigmap").unwrap();
    let (mut f, mut users) = (DepthFrame::new(1, 1), Vec::new());
    // Per frame: how much of the walker shows, and of every user reported, the farthest from
    // anyone's true torso (sensor mm).
    let mut shows = Vec::new();
    let mut off = Vec::new();
    while r.next_frame(&mut f).unwrap() {
        tracker.track(&info, &f, &mut users);
        shows.push(r.labels().iter().filter(|&&l| l == 2).count());
        let truth = r.truth().unwrap();
        let torsos: Vec<nalgebra::Point3<f64>> = truth
            .users
            .iter()
            .map(|u| nalgebra::Point3::from(u.joints["nite"]["torso"]))
            .collect();
        let farthest = users
            .iter()
            .filter_map(|u| u.sensor_joints().get("torso").copied())
            .map(|s| {
                let s = nalgebra::Point3::from(s);
                torsos
                    .iter()
                    .map(|t| (s - t).norm())
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max);
        off.push(farthest);
    }
    let most = *shows.iter().max().unwrap();
    let hidden: Vec<usize> = (0..shows.len()).filter(|&k| 3 * shows[k] < most).collect();
    assert!(hidden.len() >= 5, "{shows:?}");
    let worst = hidden.iter().map(|&k| off[k]).fold(0.0, f64::max);
    eprintln!("hidden in frames {hidden:?}: torsos off by {worst:.0} mm at most");
    assert!(
        worst < 400.0,
        "{:?}",
        hidden.iter().map(|&k| off[k] as i64).collect::<Vec<_>>()
    );
    // `rigmap sensor --snapshot` shows who the tracker follows after the frames read, as the
    // tracker above has them: ids kept since each came into view, not those a tracker seeing
    // the last frame alone would give.
    let who = |users: &[rigmap::track::TrackedUser]| {
        users
            .iter()
            .map(|u| match u.sensor_joints().get("torso") {
                Some(t) => format!("user {} at {:.2} m", u.id, t[2] / 1000.0),
                None => format!("user {}", u.id),
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let followed = who(&users);
    let mut alone = Vec::new();
    rigmap::track::by_name("rigmap")
        .unwrap()
        .track(&info, &f, &mut alone);
    assert_ne!(who(&alone), followed, "the last frame alone tells the same");
    let png = common::scratch_file("track", "snapshot", ".png");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args(["sensor", "--replay"])
        .arg(&out)
        .args(["--frames", "1000", "--snapshot"])
        .arg(&png)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}");
    let last = stdout
        .lines()
        .rfind(|l| l.starts_with("snapshot:"))
        .unwrap();
    let count = match users.len() {
        1 => "1 person".to_string(),
        n => format!("{n} people"),
    };
    assert!(
        last.starts_with(&format!("snapshot: {count} tracked: {followed} (")),
        "{last} / {followed}"
    );
}

#[test]
fn steadiness_reports_everyone_seen_and_follows_whom_the_service_would() {
    // The real desk: the two seated and still things behind them, all seen in every frame.
    let dir = common::third_party("depth/fakenect_desk");
    let report = |follow| {
        let mut tracker = rigmap::track::by_name("rigmap").unwrap();
        rigmap::track::eval::steadiness(&dir, tracker.as_mut(), follow).unwrap()
    };
    // Whom the service delivers frames of, most often, replaying the recording with a
    // config's `follow`.
    let delivered = |follow: Follow| {
        let text = format!(
            "[armature]\nname = \"stick\"\n[[armature.bone]]\nname = \"a\"\ntail = [0.0, 0.0, 1.0]\n\
             [source]\nkind = \"replay\"\nfile = {:?}\nspeed = 0\nloop = false\nfollow = {}\n",
            dir.display().to_string(),
            follow.as_toml()
        );
        let config = rigmap::config::Config::from_str(
            &text,
            std::path::Path::new("desk.toml"),
            &Default::default(),
        )
        .unwrap();
        let mut source = rigmap::source::open(&config.source).unwrap();
        let mut count = std::collections::BTreeMap::<u32, usize>::new();
        use rigmap::source::Event;
        while let Ok(e) = source.next(std::time::Duration::from_secs(1)) {
            if let Some(Event::Frame(f)) = e {
                *count.entry(f.user).or_default() += 1;
            }
        }
        count.into_iter().max_by_key(|&(_, n)| n).map(|(id, _)| id)
    };
    let first = report(Follow::First);
    assert_eq!(first.frames, 6);
    assert!(first.users.len() >= 3, "{first:?}");
    assert_eq!(first.ids, first.users.len());
    // Someone is followed in every frame anyone is seen, one at a time.
    let followed: usize = first.users.iter().map(|u| u.followed_frames).sum();
    assert_eq!(followed, first.frames_with_users, "{first:?}");
    for u in &first.users {
        assert!(
            u.followed_frames <= u.frames && u.longest_run <= u.frames,
            "{u:?}"
        );
        assert!(!u.bones.is_empty(), "{u:?}");
    }
    for follow in [Follow::First, Follow::Nearest] {
        let r = report(follow);
        assert_eq!(r.follow, follow.to_string());
        assert_eq!(r.followed, delivered(follow), "follow = {follow}: {r:?}");
    }
    // Pinned to either seated person (within 1.5 m), that one is reported, bones and all.
    let seated: Vec<_> = first.users.iter().filter(|u| u.distance_m < 1.5).collect();
    assert_eq!(seated.len(), 2, "{first:?}");
    for u in seated {
        let r = report(Follow::User(u.id));
        assert_eq!(r.followed, Some(u.id), "{r:?}");
        assert_eq!(delivered(Follow::User(u.id)), Some(u.id));
        assert_eq!((r.followed_frames, r.longest_run), (6, 6), "{r:?}");
        assert_eq!(r.bones, u.bones, "{r:?}");
    }
}
