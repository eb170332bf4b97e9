//! Depth frames: reading each replay form, writing and reading rigmap's own recordings, the
//! hand-off of a frame to its reader, libfreenect's raw-to-millimetre conversion, the baseline
//! tracker and rigmap's own (320x240 and 640x480, and the halving alone), and rendering synthetic frames. All on the data in `tests/data`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use rigmap::depth::paced::Frames;
use rigmap::depth::rdepth::{Reader, Writer};
use rigmap::depth::{DepthFrame, Playback, fakenect, open_file, pcd, png_seq};
use rigmap::synth::{Person, SynthSettings, synth};
use rigmap::track::Tracker;
use rigmap::track::baseline::Baseline;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("rigmap-bench-depth-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Labels every pixel of the frames it is given 1, and finds no one.
struct Labelled(Vec<u32>);

impl Tracker for Labelled {
    fn name(&self) -> &str {
        "labelled"
    }
    fn track(
        &mut self,
        _: &rigmap::depth::DepthInfo,
        frame: &DepthFrame,
        users: &mut Vec<rigmap::track::TrackedUser>,
    ) {
        users.clear();
        self.0.resize(frame.depth_mm.len(), 1);
    }
    fn labels(&self) -> Option<(&[u32], heapless::Vec<u32, 16>)> {
        Some((&self.0, heapless::Vec::new()))
    }
}

fn bench(c: &mut Criterion) {
    let dir = scratch();
    let desk = data("depth/fakenect_desk");
    let mut dump = fakenect::Dump::open(&desk).unwrap();
    let mut frames = Vec::new();
    let mut f = DepthFrame::new(1, 1);
    while dump.next_frame(&mut f).unwrap() {
        frames.push(f.clone());
    }
    let info = dump.info().clone();

    c.bench_function("fakenect dump: read a 640x480 frame", |b| {
        b.iter(|| {
            if !dump.next_frame(&mut f).unwrap() {
                dump.rewind().unwrap();
            }
        })
    });

    let take = dir.join("desk.rdepth");
    c.bench_function("rdepth: write a 640x480 frame (zstd 1)", |b| {
        let mut w = Writer::create(&take, &info, false).unwrap();
        let mut k = 0;
        b.iter(|| {
            w.write(&frames[k % frames.len()], None, None).unwrap();
            k += 1;
        })
    });
    let mut w = Writer::create(&take, &info, false).unwrap();
    for fr in &frames {
        w.write(fr, None, None).unwrap();
    }
    let bytes = w.finish().unwrap();
    eprintln!(
        "rdepth: {} real frames in {bytes} bytes, {:.0} KB a frame, {:.0} MB a minute at 30 Hz (raw: 1106 MB)",
        frames.len(),
        bytes as f64 / frames.len() as f64 / 1e3,
        bytes as f64 / frames.len() as f64 * 1800.0 / 1e6
    );
    let mut reader = Reader::open(&take).unwrap();
    c.bench_function("rdepth: read a 640x480 frame", |b| {
        b.iter(|| {
            if !reader.next_frame(&mut f).unwrap() {
                reader.rewind().unwrap();
            }
        })
    });

    let mut cloud = pcd::Cloud::open(&data("depth/pcl_five_people.pcd")).unwrap();
    c.bench_function(
        "pcd: open PCL's five people (binary_compressed) and read it",
        |b| {
            b.iter(|| {
                cloud = pcd::Cloud::open(&data("depth/pcl_five_people.pcd")).unwrap();
                cloud.next_frame(&mut f).unwrap();
            })
        },
    );

    let pngs = dir.join("png");
    std::fs::create_dir_all(&pngs).unwrap();
    for (k, fr) in frames.iter().enumerate() {
        png_seq::write(
            &pngs.join(format!("{k:04}.png")),
            fr.width,
            fr.height,
            &fr.depth_mm,
        )
        .unwrap();
    }
    let mut seq = png_seq::Sequence::open(&pngs).unwrap();
    c.bench_function("png: read a 640x480 16-bit frame", |b| {
        b.iter(|| {
            if !seq.next_frame(&mut f).unwrap() {
                seq.rewind().unwrap();
            }
        })
    });

    // The hand-off: a replay's frame copied into its reader's buffer (the path every file
    // form takes to a tracker), at speed 0 so no waiting is measured.
    let mut source = open_file(
        &take,
        Playback {
            speed: 0.0,
            looping: true,
        },
    )
    .unwrap();
    c.bench_function("hand-off: a replayed 640x480 frame to its reader", |b| {
        b.iter(|| source.read(&mut f, Duration::ZERO).unwrap())
    });

    let plane = rigmap::depth::freenect::ZeroPlane::default();
    let table = plane.table();
    let raw: Vec<u16> = frames[0]
        .depth_mm
        .iter()
        .map(|&mm| plane.mm_to_raw(&table, f64::from(mm)))
        .collect();
    let mut out = vec![0u16; raw.len()];
    c.bench_function("freenect: raw disparity to millimetres, 640x480", |b| {
        b.iter(|| {
            for (o, &r) in out.iter_mut().zip(&raw) {
                *o = table[usize::from(r & 0x7FF)];
            }
        })
    });

    let mut baseline = Baseline::default();
    let mut users = Vec::new();
    c.bench_function("baseline tracker: a 640x480 frame", |b| {
        b.iter(|| baseline.track(&info, &frames[0], &mut users))
    });

    // rigmap's tracker, depth frame to skeletons, on a synthetic performer waving at 2.5 m.
    for (width, height) in [(320u16, 240u16), (640, 480)] {
        let take = dir.join(format!("wave-{width}.rdepth"));
        let settings = SynthSettings {
            person: Person {
                body: data("gltf/CesiumMan.glb"),
                motion: data("bvh/animdrawings_fair1_wave_hello.bvh"),
            },
            width,
            height,
            max_frames: Some(30),
            ..SynthSettings::default()
        };
        synth(&settings, &take).unwrap();
        let mut reader = Reader::open(&take).unwrap();
        let info = reader.info().clone();
        let mut frames = Vec::new();
        let mut f = DepthFrame::new(width, height);
        while reader.next_frame(&mut f).unwrap() {
            frames.push(f.clone());
        }
        let mut tracker = rigmap::track::by_name("rigmap").unwrap();
        let mut k = 0;
        c.bench_function(&format!("rigmap tracker: a {width}x{height} frame"), |b| {
            b.iter(|| {
                tracker.track(&info, &frames[k % frames.len()], &mut users);
                k += 1;
            })
        });
        if width >= rigmap::track::halve::HALVED_FROM_COLUMNS {
            // The halving's own work: the half frame taken, and the segmentation given back
            // at full size (behind it, a tracker that labels every pixel and finds no one).
            let mut halving = rigmap::track::halve::Halved::new(Box::new(Labelled(Vec::new())));
            c.bench_function(
                &format!("tracker_resolution = half, the halving alone: a {width}x{height} frame"),
                |b| b.iter(|| halving.track(&info, &frames[0], &mut users)),
            );
            let mut tracker =
                rigmap::track::halve::Halved::new(rigmap::track::by_name("rigmap").unwrap());
            let mut k = 0;
            let name =
                format!("rigmap tracker, tracker_resolution = half: a {width}x{height} frame");
            c.bench_function(&name, |b| {
                b.iter(|| {
                    tracker.track(&info, &frames[k % frames.len()], &mut users);
                    k += 1;
                })
            });
        }
    }

    let settings = SynthSettings {
        person: Person {
            body: data("gltf/CesiumMan.glb"),
            motion: data("bvh/cmu_131_01_start_walk_stop.bvh"),
        },
        max_frames: Some(30),
        ..SynthSettings::default()
    };
    let out_take = dir.join("synth.rdepth");
    let mut group = c.benchmark_group("synth");
    group.sample_size(10);
    group.bench_function("30 frames of CesiumMan walking, 640x480, written", |b| {
        b.iter(|| synth(&settings, &out_take).unwrap())
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
