//! Depth frames from real files and the real libfreenect: a Kinect v1 recording (six frames of
//! OpenISS's fakenect dump of two people at a desk), read directly and through libfreenect's
//! own replay library, fakenect; PCL's organized cloud of five people; rigmap's own depth
//! recordings, written by `rigmap record --depth` and cut off as a crash would.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use rigmap::depth::paced::Frames;
use rigmap::depth::{DepthFrame, fakenect, pcd, rdepth};

fn rigmap(args: &[&str], env: &[(&str, &Path)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rigmap"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run rigmap")
}

fn scratch(name: &str) -> tempfile::TempDir {
    common::scratch("depth", name)
}

fn all_frames(f: &mut dyn Frames) -> Vec<DepthFrame> {
    let mut out = Vec::new();
    let mut frame = DepthFrame::new(1, 1);
    while f.next_frame(&mut frame).unwrap() {
        out.push(frame.clone());
    }
    out
}

/// libfreenect's replay library, as Debian's libfreenect0.5 installs it.
fn fakenect_library() -> Option<PathBuf> {
    let dir = PathBuf::from(format!(
        "/usr/lib/{}-linux-gnu/fakenect",
        std::env::consts::ARCH
    ));
    if dir.join("libfreenect.so.0.5").is_file() {
        Some(dir)
    } else {
        common::missing("libfreenect's fakenect is not installed (apt-get install libfreenect0.5)");
        None
    }
}

#[test]
fn a_real_kinect_dump_reads_as_millimetres() {
    let mut dump = fakenect::Dump::open(&common::third_party("depth/fakenect_desk")).unwrap();
    assert_eq!(dump.len(), 6);
    let info = dump.info().clone();
    assert_eq!((info.width, info.height), (640, 480));
    assert!(
        (info.intrinsics.fx - 575.8).abs() < 0.5,
        "{:?}",
        info.intrinsics
    );
    let frames = all_frames(&mut dump);
    assert_eq!(frames.len(), 6);
    for (k, f) in frames.iter().enumerate() {
        let valid: Vec<u16> = f.depth_mm.iter().copied().filter(|&d| d > 0).collect();
        let share = valid.len() as f64 / f.depth_mm.len() as f64;
        // The desk and the two people fill most of the view; the rest is too near or shadowed.
        assert!((0.55..0.75).contains(&share), "frame {k}: {share}");
        let mut sorted = valid.clone();
        sorted.sort_unstable();
        let median = sorted[sorted.len() / 2];
        // The people sit 0.6–1.2 m from the sensor.
        assert!(
            (700..1100).contains(&median),
            "frame {k}: median {median} mm"
        );
        assert!(
            sorted[0] >= 450,
            "nothing nearer than the Kinect can see: {}",
            sorted[0]
        );
    }
    // About 30 frames a second, by the times in the file names.
    let span = frames[5].time_s - frames[0].time_s;
    assert!((0.14..0.20).contains(&span), "{span}");
}

#[test]
fn libfreenects_own_replay_gives_the_same_millimetres() {
    let Some(lib) = fakenect_library() else {
        return;
    };
    let tmp = scratch("fakenect");
    let dir = tmp.path();
    let dump = common::third_party("depth/fakenect_desk");
    let take = dir.join("desk.rdepth");
    // Exactly what Debian's `fakenect DUMP COMMAND` wrapper sets.
    let o = rigmap(
        &[
            "record",
            "--depth",
            "--source",
            "kinect:freenect",
            "--out",
            take.to_str().unwrap(),
        ],
        &[("LD_LIBRARY_PATH", &lib), ("FAKENECT_PATH", &dump)],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("recorded 6 depth frames 640x480 from fakenect replay of"),
        "{err}"
    );
    let mut through_library = rdepth::Reader::open(&take).unwrap();
    assert!(
        through_library
            .info()
            .sensor
            .starts_with("fakenect replay of")
    );
    let a = all_frames(&mut through_library);
    let b = all_frames(&mut fakenect::Dump::open(&dump).unwrap());
    assert_eq!(a.len(), b.len());
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!(x.depth_mm == y.depth_mm, "frame {k} differs");
    }
    // The Kinect's own clock (60 MHz ticks) against the file names' unix times.
    let own = a[5].time_s - a[0].time_s;
    let named = b[5].time_s - b[0].time_s;
    assert!((own - named).abs() < 0.03, "{own} vs {named}");
    // `rigmap sensor` through the same library.
    let o = rigmap(
        &["sensor", "--driver", "freenect", "--frames", "4"],
        &[("LD_LIBRARY_PATH", &lib), ("FAKENECT_PATH", &dump)],
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains(": 4 frames 640x480 at "), "{out}");
    // And into a performer: rigmap's own tracker on libfreenect's depth, nothing else needed.
    let skeletons = dir.join("desk.jsonl");
    let o = rigmap(
        &[
            "record",
            "--source",
            "kinect:freenect",
            "--out",
            skeletons.to_str().unwrap(),
        ],
        &[("LD_LIBRARY_PATH", &lib), ("FAKENECT_PATH", &dump)],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("fakenect replay of") && err.contains("tracked by rigmap"),
        "{err}"
    );
}

#[test]
fn no_kinect_on_libfreenect_is_said_plainly() {
    let Some(_) = fakenect_library() else {
        return;
    };
    // The real libfreenect, on a machine with no Kinect.
    let o = rigmap(&["sensor", "--driver", "freenect", "--frames", "2"], &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("freenect: libfreenect sees 0 Kinects") && err.contains("045e:02ae"),
        "{err}"
    );
}

#[test]
fn pcls_five_people_become_a_depth_frame_with_its_camera() {
    let path = common::third_party("depth/pcl_five_people.pcd");
    let mut cloud = pcd::Cloud::open(&path).unwrap();
    let k = cloud.info().intrinsics;
    // The cloud was made with fx = fy = 525, cx = 319.5, cy = 239.5; the fit finds them.
    assert!(
        (k.fx - 525.0).abs() < 1.0 && (k.fy - 525.0).abs() < 1.0,
        "{k:?}"
    );
    assert!(
        (k.cx - 319.5).abs() < 1.0 && (k.cy - 239.5).abs() < 1.0,
        "{k:?}"
    );
    let frames = all_frames(&mut cloud);
    assert_eq!(frames.len(), 1);
    let f = &frames[0];
    assert_eq!((f.width, f.height), (640, 480));
    let valid = f.valid_fraction();
    assert!((0.7..0.85).contains(&valid), "{valid}");
    // Row 240 crosses all five people, 1.8–3 m away, in front of the wall behind them.
    let row: Vec<u16> = (0..640).map(|u| f.at(u, 240)).collect();
    let people = row.iter().filter(|&&d| (1700..3100).contains(&d)).count();
    assert!(people > 300, "{people} of 640 pixels on the people");
    // `rigmap sensor --snapshot` draws the people rigmap's tracker finds in it: all five.
    let tmp = scratch("snapshot");
    let dir = tmp.path();
    let png = dir.join("people.png");
    let o = rigmap(
        &[
            "sensor",
            "--replay",
            path.to_str().unwrap(),
            "--snapshot",
            png.to_str().unwrap(),
        ],
        &[],
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("snapshot: 5 people tracked"), "{out}");
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    // A point of the cloud unprojects back onto itself.
    let info = cloud.info();
    let p = info.point(320.0, 240.0, f64::from(f.at(320, 240)));
    let (u, v) = info.pixel(&p).unwrap();
    assert!((u - 320.0).abs() < 1e-6 && (v - 240.0).abs() < 1e-6);
}

#[test]
fn a_depth_recording_replays_what_was_recorded_even_when_cut_off() {
    let tmp = scratch("record");
    let dir = tmp.path();
    let take = dir.join("desk.rdepth");
    let dump = common::third_party("depth/fakenect_desk");
    let spec = format!("replay:{}", dump.display());
    let o = rigmap(
        &[
            "record",
            "--depth",
            "--source",
            &spec,
            "--speed",
            "0",
            "--out",
            take.to_str().unwrap(),
        ],
        &[],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("recorded 6 depth frames"), "{err}");
    let size = std::fs::metadata(&take).unwrap().len();
    // 6 raw frames are 3.7 MB; real depth compresses several times over.
    assert!(size < 1_500_000, "{size} bytes");
    let mut r = rdepth::Reader::open(&take).unwrap();
    assert_eq!(r.info().sensor, "fakenect dump fakenect_desk");
    let a = all_frames(&mut r);
    let b = all_frames(&mut fakenect::Dump::open(&dump).unwrap());
    assert_eq!(a.len(), 6);
    for (x, y) in a.iter().zip(&b) {
        assert!(x.depth_mm == y.depth_mm);
        assert!((x.time_s - (y.time_s - b[0].time_s)).abs() < 1e-5);
    }
    // Cut off in the middle of the last frame, as a crash leaves it.
    let bytes = std::fs::read(&take).unwrap();
    let cut = dir.join("cut.rdepth");
    std::fs::write(&cut, &bytes[..bytes.len() - 1000]).unwrap();
    let o = rigmap(
        &[
            "sensor",
            "--replay",
            cut.to_str().unwrap(),
            "--frames",
            "10",
        ],
        &[],
    );
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{out}{err}");
    assert!(
        out.contains("depth: fakenect dump fakenect_desk: 5 frames"),
        "{out}"
    );
    assert!(err.contains("ends after frame 5"), "{err}");
}

#[test]
fn what_is_not_a_depth_file_is_named() {
    let tmp = scratch("bad");
    let dir = tmp.path();
    let bad = dir.join("notes.txt");
    std::fs::write(&bad, "hello").unwrap();
    let o = rigmap(&["sensor", "--replay", bad.to_str().unwrap()], &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("notes.txt: not a depth file rigmap reads"),
        "{err}"
    );
    // A depth file where skeletons are wanted says what it is.
    let cloud = common::third_party("depth/pcl_five_people.pcd");
    let o = rigmap(
        &[
            "retarget",
            "--motion",
            cloud.to_str().unwrap(),
            "--armature",
            common::armature("dog.toml").to_str().unwrap(),
        ],
        &[],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("pcl_five_people.pcd: depth frames, not skeletons"),
        "{err}"
    );
    let pcd = dir.join("broken.pcd");
    std::fs::write(
        &pcd,
        "VERSION 0.7\nFIELDS x y z\nWIDTH 640\nHEIGHT 480\nDATA binary\n\x00\x01",
    )
    .unwrap();
    let o = rigmap(&["sensor", "--replay", pcd.to_str().unwrap()], &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("broken.pcd: 2 bytes of points, expected 3686400"),
        "{err}"
    );
}
