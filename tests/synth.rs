//! `rigmap synth` and `rigmap track-eval` as a user runs them, on the Khronos bodies and CMU
//! clips carried in `tests/data`: the truth lies inside the rendered people, takes are
//! reproducible from their seed, two people are told apart, the sensor's failings look like a
//! real Kinect v1's (the fakenect recording in `tests/data/depth`), and track-eval prints the
//! keys scripts read.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use rigmap::depth::paced::Frames;
use rigmap::depth::rdepth::Reader;
use rigmap::depth::{DepthFrame, fakenect};

fn rigmap(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args(args)
        .output()
        .expect("run rigmap")
}

fn scratch(name: &str) -> tempfile::TempDir {
    common::scratch("synth", name)
}

fn synth(out: &Path, extra: &[&str]) {
    synth_with("bvh/cmu_131_01_start_walk_stop.bvh", out, extra);
}

fn synth_with(clip: &str, out: &Path, extra: &[&str]) {
    let body = common::third_party("gltf/CesiumMan.glb");
    let motion = common::third_party(clip);
    let mut args = vec![
        "synth",
        "--body",
        body.to_str().unwrap(),
        "--motion",
        motion.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = rigmap(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn the_truth_lies_inside_the_people_the_sensor_sees() {
    let tmp = scratch("inside");
    let dir = tmp.path();
    let take = dir.join("walk.rdepth");
    synth(
        &take,
        &[
            "--frames",
            "40",
            "--resolution",
            "320x240",
            "--distance",
            "2.0",
        ],
    );
    let mut r = Reader::open(&take).unwrap();
    assert!(r.has_truth());
    let info = r.info().clone();
    assert_eq!((info.width, info.height), (320, 240));
    let mut f = DepthFrame::new(1, 1);
    let (mut frames, mut joints, mut inside) = (0, 0, 0);
    while r.next_frame(&mut f).unwrap() {
        frames += 1;
        let labels = r.labels().to_vec();
        assert_eq!(labels.len(), 320 * 240);
        let truth = r.truth().unwrap().clone();
        assert_eq!(truth.users.len(), 1);
        let person = &truth.users[0];
        assert_eq!(person.joints["nite"].len(), 15, "every nite joint");
        assert_eq!(
            person.joints["kinect-v1"].len(),
            20,
            "every kinect-v1 joint"
        );
        for p in person.joints["nite"].values() {
            let (u, v) = info
                .pixel(&nalgebra::Point3::new(p[0], p[1], p[2]))
                .unwrap();
            joints += 1;
            // Within two pixels of the person's own pixels.
            let near = (-2i64..=2).any(|du| {
                (-2i64..=2).any(|dv| {
                    let (x, y) = (u.round() as i64 + du, v.round() as i64 + dv);
                    (0..320).contains(&x)
                        && (0..240).contains(&y)
                        && labels[(y * 320 + x) as usize] == 1
                })
            });
            inside += usize::from(near);
        }
        // The person is seen with depth, nearer than the wall behind.
        let person_depths: Vec<u16> = f
            .depth_mm
            .iter()
            .zip(&labels)
            .filter(|&(&d, &l)| l == 1 && d > 0)
            .map(|(&d, _)| d)
            .collect();
        assert!(person_depths.len() > 300, "{}", person_depths.len());
    }
    assert_eq!(frames, 40);
    eprintln!("{inside} of {joints} true joints inside their person's silhouette");
    assert!(
        inside as f64 >= 0.98 * joints as f64,
        "{inside} of {joints} joints inside the silhouette"
    );
}

#[test]
fn a_take_cut_short_is_centred_on_its_distance() {
    // CMU's hop starts far back: centred over the whole clip, its first 60 frames stood the
    // performer 5.2 m away, beyond the sensor's range.
    let tmp = scratch("short");
    let dir = tmp.path();
    let take = dir.join("hop.rdepth");
    let args = [
        "--frames",
        "60",
        "--resolution",
        "320x240",
        "--distance",
        "3.5",
    ];
    synth_with("bvh/cmu_131_03_start_hop_stop.bvh", &take, &args);
    let mut r = Reader::open(&take).unwrap();
    let mut f = DepthFrame::new(1, 1);
    let (mut frames, mut z_sum) = (0, 0.0);
    while r.next_frame(&mut f).unwrap() {
        frames += 1;
        let seen = f
            .depth_mm
            .iter()
            .zip(r.labels())
            .filter(|&(&d, &l)| l == 1 && d > 0)
            .count();
        assert!(
            seen > 300,
            "frame {frames}: {seen} pixels of the performer seen"
        );
        z_sum += r.truth().unwrap().users[0].joints["nite"]["torso"][2];
    }
    assert_eq!(frames, 60);
    let z = z_sum / f64::from(frames);
    assert!(
        (z - 3500.0).abs() < 500.0,
        "the torso {z:.0} mm away on average"
    );
}

#[test]
fn a_seed_makes_the_same_take_and_two_people_are_told_apart() {
    let tmp = scratch("seed");
    let dir = tmp.path();
    let (a, b, c) = (
        dir.join("a.rdepth"),
        dir.join("b.rdepth"),
        dir.join("c.rdepth"),
    );
    let small = ["--frames", "5", "--resolution", "320x240"];
    synth(&a, &[&small[..], &["--seed", "7"]].concat());
    synth(&b, &[&small[..], &["--seed", "7"]].concat());
    synth(&c, &[&small[..], &["--seed", "8"]].concat());
    assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap());
    assert!(std::fs::read(&a).unwrap() != std::fs::read(&c).unwrap());
    let two = dir.join("two.rdepth");
    let second = common::third_party("gltf/RiggedFigure.glb");
    let hop = common::third_party("bvh/cmu_131_03_start_hop_stop.bvh");
    synth(
        &two,
        &[
            &small[..],
            &[
                "--second-body",
                second.to_str().unwrap(),
                "--second-motion",
                hop.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    let mut r = Reader::open(&two).unwrap();
    let mut f = DepthFrame::new(1, 1);
    assert!(r.next_frame(&mut f).unwrap());
    let ids: Vec<u8> = r.truth().unwrap().users.iter().map(|u| u.id).collect();
    assert_eq!(ids, [1, 2]);
    for id in [1u8, 2] {
        let n = r.labels().iter().filter(|&&l| l == id).count();
        assert!(n > 200, "person {id}: {n} pixels");
    }
}

#[test]
fn a_varied_take_poses_the_body_anew_and_a_wild_amplitude_is_refused() {
    let tmp = scratch("vary");
    let dir = tmp.path();
    let (plain, varied) = (dir.join("plain.rdepth"), dir.join("varied.rdepth"));
    let small = ["--frames", "30", "--resolution", "320x240", "--seed", "3"];
    synth(&plain, &small);
    synth(&varied, &[&small[..], &["--vary", "30"]].concat());
    let hands = |path: &Path| {
        let mut r = Reader::open(path).unwrap();
        let mut f = DepthFrame::new(1, 1);
        let mut out = Vec::new();
        while r.next_frame(&mut f).unwrap() {
            let hand = r.truth().unwrap().users[0].joints["nite"]["left_hand"];
            out.push(nalgebra::Vector3::from(hand));
        }
        out
    };
    let (a, b) = (hands(&plain), hands(&varied));
    assert_eq!(a.len(), b.len());
    // The arms swing up to 30° at the shoulder and the elbow: the hand moves by centimetres.
    let farthest = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max);
    assert!(farthest > 50.0, "the hand moved {farthest} mm at most");
    let body = common::third_party("gltf/CesiumMan.glb");
    let motion = common::third_party("bvh/cmu_131_01_start_walk_stop.bvh");
    let o = rigmap(&[
        "synth",
        "--body",
        body.to_str().unwrap(),
        "--motion",
        motion.to_str().unwrap(),
        "--vary",
        "120",
        "--out",
        dir.join("wild.rdepth").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--vary 120: expected 0 to 90 degrees"),
        "{err}"
    );
}

/// How a depth image looks up close: of the horizontally adjacent pixel pairs on smooth
/// surfaces 0.6–1.3 m away (depths within 30 mm), the share with exactly equal depths (the
/// disparity's quantisation makes plateaus), the median step between unequal ones, and of the
/// runs of no depth (3–40 pixels) between a near and a far surface (30 cm apart or more), the
/// share left of the near one (the projector's shadow side).
fn texture(frames: &[DepthFrame]) -> (f64, f64, f64) {
    let (mut equal, mut pairs) = (0usize, 0usize);
    let mut steps = Vec::new();
    let (mut left, mut runs) = (0usize, 0usize);
    for f in frames {
        let w = usize::from(f.width);
        for v in 0..usize::from(f.height) {
            let row = &f.depth_mm[v * w..(v + 1) * w];
            for u in 1..w {
                let (a, b) = (row[u - 1], row[u]);
                if (600..1300).contains(&a) && (600..1300).contains(&b) && a.abs_diff(b) < 30 {
                    pairs += 1;
                    if a == b {
                        equal += 1;
                    } else {
                        steps.push(a.abs_diff(b));
                    }
                }
            }
            let mut u = 1;
            while u < w {
                if row[u] != 0 {
                    u += 1;
                    continue;
                }
                let start = u;
                while u < w && row[u] == 0 {
                    u += 1;
                }
                if u < w && (3..=40).contains(&(u - start)) {
                    let (before, after) = (row[start - 1], row[u]);
                    if before > 0 && after > 0 && before.abs_diff(after) > 300 {
                        runs += 1;
                        left += usize::from(after < before);
                    }
                }
            }
        }
    }
    steps.sort_unstable();
    (
        equal as f64 / pairs.max(1) as f64,
        f64::from(steps.get(steps.len() / 2).copied().unwrap_or(0)),
        left as f64 / runs.max(1) as f64,
    )
}

#[test]
fn the_synthetic_sensor_fails_as_a_real_kinect_does() {
    let mut dump = fakenect::Dump::open(&common::third_party("depth/fakenect_desk")).unwrap();
    let mut real = Vec::new();
    let mut f = DepthFrame::new(1, 1);
    while dump.next_frame(&mut f).unwrap() {
        real.push(f.clone());
    }
    let tmp = scratch("texture");
    let dir = tmp.path();
    let take = dir.join("near.rdepth");
    // Up close, as the real recording's people are, standing still.
    synth_with(
        "bvh/animdrawings_fair1_wave_hello.bvh",
        &take,
        &["--frames", "6", "--distance", "1.0"],
    );
    let mut r = Reader::open(&take).unwrap();
    let mut synthetic = Vec::new();
    while r.next_frame(&mut f).unwrap() {
        synthetic.push(f.clone());
    }
    let (real_equal, real_step, real_left) = texture(&real);
    let (synth_equal, synth_step, synth_left) = texture(&synthetic);
    eprintln!(
        "equal neighbours: real {real_equal:.3}, synthetic {synth_equal:.3}; median step: real {real_step} mm, synthetic {synth_step} mm; shadows left of near surfaces: real {real_left:.2}, synthetic {synth_left:.2}"
    );
    assert!(
        (synth_equal - real_equal).abs() < 0.15,
        "{synth_equal} vs {real_equal}"
    );
    assert!(
        (synth_step - real_step).abs() <= 2.0,
        "{synth_step} vs {real_step}"
    );
    // Real runs of no depth have other causes too (the desk nearer than the sensor sees):
    // the shadow side shows as a majority, not a rule.
    assert!(
        real_left > 0.55 && synth_left > 0.55,
        "{real_left} {synth_left}"
    );
}

#[test]
fn track_eval_scores_the_baseline_with_the_keys_scripts_read() {
    let tmp = scratch("eval");
    let dir = tmp.path();
    let take = dir.join("walk.rdepth");
    synth(&take, &["--frames", "20", "--resolution", "320x240"]);
    let png = dir.join("worst.png");
    let o = rigmap(&[
        "track-eval",
        take.to_str().unwrap(),
        "--tracker",
        "baseline",
        "--json",
        "--worst-png",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["frames"], 20);
    assert_eq!(doc["tracker"], "baseline");
    for key in ["within_10cm", "median_mm", "mean_mm", "jitter_mm"] {
        assert!(doc["overall"][key].is_number(), "overall.{key}: {doc}");
    }
    let joints = doc["joints"].as_object().unwrap();
    assert_eq!(joints.len(), 15);
    assert!(joints["left_hand"]["within_10cm"].is_number());
    let found = doc["found_fraction"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&found));
    // The person fills the view's middle: even the trivial tracker finds them.
    assert!(found > 0.9, "{found}");
    assert_eq!(doc["id_swaps"], 0);
    assert!(doc["ms_per_frame"].as_f64().unwrap() > 0.0);
    // Its pose is a guess: far from the truth.
    let median = doc["overall"]["median_mm"].as_f64().unwrap();
    assert!(median > 50.0, "{median}");
    assert!(png.is_file());
    // A recording without truth is refused, saying why.
    let plain = dir.join("plain.rdepth");
    let spec = format!(
        "replay:{}",
        common::third_party("depth/fakenect_desk").display()
    );
    let o = rigmap(&[
        "record",
        "--depth",
        "--source",
        &spec,
        "--speed",
        "0",
        "--out",
        plain.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    // Without truth (a real sensor's recording), track-eval measures steadiness instead.
    let o = rigmap(&["track-eval", plain.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("(no truth: steadiness): 6 frames"), "{out}");
    assert!(
        out.contains("followed (follow = first): user 1, seen in 6 frames"),
        "{out}"
    );
    let o = rigmap(&["track-eval", plain.to_str().unwrap(), "--follow", "7"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("follow = 7: nobody was followed"), "{out}");
    let o = rigmap(&["track-eval", plain.to_str().unwrap(), "--follow", "last"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("\"last\": expected first, nearest or a user id"),
        "{err}"
    );
    let o = rigmap(&["track-eval", take.to_str().unwrap(), "--tracker", "nite2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--tracker \"nite2\": expected one of rigmap, extrema, baseline"),
        "{err}"
    );
    let o = rigmap(&["track-eval", take.to_str().unwrap(), "--tracker", "nite"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("NiTE2 cannot read"),
        "{err}"
    );
    // rigmap's own tracker by default; the worst frames side by side in a folder.
    let pictures = dir.join("worst");
    let o = rigmap(&[
        "track-eval",
        take.to_str().unwrap(),
        "--json",
        "--png",
        pictures.to_str().unwrap(),
        "--worst",
        "3",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["tracker"], "rigmap");
    let mut files: Vec<_> = std::fs::read_dir(&pictures)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 3, "{files:?}");
    let name = files[0].file_name().unwrap().to_string_lossy().to_string();
    assert!(name.starts_with("worst-1-frame-"), "{name}");
    let reader = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&files[0]).unwrap(),
    ))
    .read_info()
    .unwrap();
    assert_eq!((reader.info().width, reader.info().height), (640, 240));
}

#[test]
fn the_extrema_tracker_reads_a_pose_the_baseline_does_not() {
    let tmp = scratch("extrema");
    let dir = tmp.path();
    let take = dir.join("wave.rdepth");
    synth_with(
        "bvh/animdrawings_fair1_wave_hello.bvh",
        &take,
        &["--frames", "20", "--resolution", "320x240"],
    );
    let score = |tracker: &str| -> serde_json::Value {
        let o = rigmap(&[
            "track-eval",
            take.to_str().unwrap(),
            "--tracker",
            tracker,
            "--json",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let (baseline, extrema) = (score("baseline"), score("extrema"));
    let within = |d: &serde_json::Value| d["overall"]["within_10cm"].as_f64().unwrap();
    eprintln!(
        "within 10 cm: baseline {:.2}, extrema {:.2}",
        within(&baseline),
        within(&extrema)
    );
    assert!(within(&extrema) > within(&baseline) + 0.1);
    assert_eq!(extrema["found_fraction"], 1.0);
    assert_eq!(extrema["id_swaps"], 0);
    // In view from the first frame, found in it.
    assert_eq!(extrema["acquisitions"], 1, "{extrema}");
    assert_eq!(extrema["slowest_acquisition_s"], 0.0, "{extrema}");
    assert_eq!(extrema["acquired_within_half_s"], 1.0, "{extrema}");
    // The waving hand, out to the side, is found as an extremity.
    let hand = |d: &serde_json::Value, j: &str| d["joints"][j]["median_mm"].as_f64().unwrap();
    let best_hand = hand(&extrema, "left_hand").min(hand(&extrema, "right_hand"));
    assert!(best_hand < 200.0, "{extrema}");
}

#[test]
fn a_depth_recording_replays_as_a_tracked_performer() {
    let tmp = scratch("tracked");
    let dir = tmp.path();
    let take = dir.join("wave.rdepth");
    synth_with(
        "bvh/animdrawings_fair1_wave_hello.bvh",
        &take,
        &["--frames", "15", "--resolution", "320x240"],
    );
    // The depth replay is a source like any other: record what it gives.
    let out = dir.join("wave.jsonl");
    let spec = format!("replay:{}", take.display());
    let o = rigmap(&[
        "record",
        "--source",
        &spec,
        "--speed",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("tracked by rigmap"), "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines[0]["profile"], "nite");
    let frames = lines
        .iter()
        .filter(|l| l.get("joints").is_some() && l.get("t").is_some())
        .count();
    assert_eq!(frames, 15, "{text}");
    assert!(
        lines
            .iter()
            .any(|l| l["event"] == "user-found" && l["user"] == 1)
    );
    assert!(
        lines.iter().any(|l| l["event"] == "user-lost"),
        "the end of the file loses the user"
    );
    // A tracker that is not one of rigmap's is refused by name.
    let config = dir.join("c.toml");
    std::fs::write(
        &config,
        format!(
            "[source]\nkind = \"replay\"\nfile = \"{}\"\ntracker = \"nite\"\n",
            take.display()
        ),
    )
    .unwrap();
    let o = rigmap(&["check", "--config", config.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("source.tracker = \"nite\": expected \"rigmap\", \"extrema\" or \"baseline\""),
        "{err}"
    );
}

#[test]
fn track_train_grows_the_same_model_twice_keeps_its_trees_and_refuses_a_take_without_truth() {
    let tmp = scratch("train");
    let dir = tmp.path();
    let take = dir.join("walk.rdepth");
    synth(
        &take,
        &["--resolution", "320x240", "--frames", "8", "--seed", "2"],
    );
    let grow = |out: &Path| {
        let o = rigmap(&[
            "track-train",
            take.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--trees",
            "1",
            "--depth",
            "6",
            "--every",
            "2",
            "--pixels",
            "100",
            "--features",
            "20",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    let (a, b) = (dir.join("a.rmf"), dir.join("b.rmf"));
    let said = grow(&a);
    grow(&b);
    let bytes = std::fs::read(&a).unwrap();
    assert_eq!(
        bytes,
        std::fs::read(&b).unwrap(),
        "the same seed grows the same"
    );
    let forest = rigmap::track::forest::Forest::from_bytes(&bytes).unwrap();
    assert_eq!(forest.trees(), 1);
    assert!(forest.votes(), "its leaves vote for joints");
    use sha2::Digest;
    let digest = hex::encode(sha2::Sha256::digest(&bytes));
    assert!(said.contains(&digest), "{said}");
    // Its trees kept and the rest measured again on the same take: the same model.
    let again = dir.join("again.rmf");
    let o = rigmap(&[
        "track-train",
        take.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
        "--every",
        "2",
        "--trees-from",
        a.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(&again).unwrap(),
        bytes,
        "--trees-from measures the same"
    );
    // A recording without truth: refused, naming it.
    let plain = dir.join("plain.rdepth");
    let info = Reader::open(&take).unwrap().info().clone();
    let w = rigmap::depth::rdepth::Writer::create(&plain, &info, false).unwrap();
    w.finish().unwrap();
    let o = rigmap(&[
        "track-train",
        plain.to_str().unwrap(),
        "--out",
        dir.join("c.rmf").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("plain.rdepth: no truth in it"), "{err}");
}
