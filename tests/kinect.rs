//! The Kinect source's OpenNI2 side with the real library: Debian's libOpenNI2 and its Dummy
//! driver, loaded from an isolated driver folder (a copy of libOpenNI2.so.0 whose
//! `OpenNI2/Drivers` holds only the Dummy driver), through `rigmap sensor` as a user runs it.
//! And the boot failure with no NiTE2. Built with `--features kinect` only.
#![cfg(feature = "kinect")]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;

/// The tests that load OpenNI2 into this process take turns: the library is one per process,
/// and one test's shutdown must not meet another's device or the Dummy's frame thread. Taking
/// turns, each starts OpenNI2 after another has shut it: before `rigmap::depth::openni::init`
/// kept it started, this binary died of a SIGSEGV in `oniInitialize` on every run (the device
/// test starting it after the recording test), and now and then when they overlapped.
static IN_PROCESS: Mutex<()> = Mutex::new(());

/// Debian's OpenNI2 redistributable directory (`OPENNI2_REDIST`, as for the build).
fn redist() -> PathBuf {
    let dir = std::env::var_os("OPENNI2_REDIST")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(format!("/usr/lib/{}-linux-gnu", std::env::consts::ARCH)));
    assert!(
        dir.join("libOpenNI2.so.0").is_file(),
        "no libOpenNI2.so.0 in {} (apt-get install libopenni2-dev)",
        dir.display()
    );
    dir
}

/// A library folder with libOpenNI2.so.0 and, in its drivers folder, only `drivers`.
fn isolated(name: &str, drivers: &[&str]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rigmap-openni2-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("OpenNI2/Drivers")).unwrap();
    std::fs::copy(
        redist().join("libOpenNI2.so.0"),
        dir.join("libOpenNI2.so.0"),
    )
    .unwrap();
    for d in drivers {
        let from = redist().join("OpenNI2/Drivers").join(d);
        assert!(
            from.is_file(),
            "{} is missing (apt-get install libopenni2-0)",
            from.display()
        );
        // OpenNI2 loads `lib*.so.0` from its drivers folder.
        std::fs::copy(&from, dir.join("OpenNI2/Drivers").join(format!("{d}.0"))).unwrap();
    }
    dir
}

fn rigmap_with(lib: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args(args)
        .env("LD_LIBRARY_PATH", lib)
        .output()
        .expect("run rigmap")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn the_dummy_device_delivers_depth_frames_and_shuts_down_cleanly() {
    let lib = isolated("dummy", &["libDummyDevice.so"]);
    let o = rigmap_with(
        &lib,
        &[
            "sensor",
            "--device",
            "Dummy",
            "--frames",
            "45",
            "--nite",
            "/nonexistent/libNiTE2.so",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let depth = out
        .lines()
        .find(|l| l.starts_with("depth: "))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(depth.starts_with("depth: Dummy "), "{depth}");
    assert!(depth.contains(": 45 frames 320x240 at "), "{depth}");
    // The Dummy driver paces itself at 30 fps.
    let fps: f64 = depth
        .split(" at ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((20.0..40.0).contains(&fps), "{depth}");
    // The Dummy device is opened by URI; OpenNI2 does not list it.
    assert!(out.contains("openni2: no devices listed"), "{out}");
    assert!(
        out.contains("nite: cannot load NiTE2 from /nonexistent/libNiTE2.so"),
        "{out}"
    );
    // A clean shutdown: no crash, nothing on stderr.
    assert!(err.is_empty(), "{err}");
    std::fs::remove_dir_all(&lib).unwrap();
}

#[test]
fn no_driver_means_no_device_and_says_what_to_install() {
    // An empty drivers folder: OpenNI2 itself refuses to start.
    let lib = isolated("none", &[]);
    let o = rigmap_with(&lib, &["sensor", "--frames", "3"]);
    let (out, err) = text(&o);
    assert!(!o.status.success(), "{out}");
    assert!(
        err.contains("OpenNI2 could not start: Found no files matching"),
        "{err}"
    );
    assert!(
        err.contains("libfreenect") && err.contains("045e:02ae"),
        "{err}"
    );
    std::fs::remove_dir_all(&lib).unwrap();
    // A driver for other hardware (the PrimeSense one) and no sensor: nothing listed.
    let lib = isolated("ps1080", &["libPS1080.so"]);
    let o = rigmap_with(&lib, &["sensor", "--frames", "3"]);
    let (out, err) = text(&o);
    assert!(!o.status.success(), "{out}");
    assert!(out.contains("openni2: no devices listed"), "{out}");
    assert!(
        err.contains(
            "OpenNI2 lists no device; a Kinect v1 on Linux needs libfreenect's OpenNI2 driver"
        ),
        "{err}"
    );
    let o = rigmap_with(&lib, &["sensor", "--device", "Dummy", "--frames", "3"]);
    let (out, err) = text(&o);
    assert!(!o.status.success(), "{out}");
    assert!(err.contains("OpenNI2 could not open \"Dummy\""), "{err}");
    std::fs::remove_dir_all(&lib).unwrap();
}

#[test]
fn the_device_object_nite_receives_holds_the_open_device() {
    use rigmap::source::kinect::device::Device;
    // In this process: the system's libOpenNI2 and its drivers folder, which has the Dummy driver.
    let _turn = IN_PROCESS.lock().unwrap_or_else(|e| e.into_inner());
    rigmap::depth::openni::init().unwrap();
    let dev = Device::open(Some("Dummy")).unwrap();
    let bytes = dev.cpp_bytes();
    assert_eq!(bytes.len(), 1040);
    // PlaybackControl* empty, the handle at 8, the device info (URI first) at 16.
    assert_eq!(&bytes[0..8], &[0; 8]);
    assert_eq!(
        usize::from_ne_bytes(bytes[8..16].try_into().unwrap()),
        dev.handle() as usize
    );
    assert_eq!(&bytes[16..22], b"Dummy\0");
    assert_eq!(dev.uri(), "Dummy");
    // The depth sensor's slot (type 3) points at OpenNI2's sensor info with its video modes.
    let slot = 792 + 24 * 3;
    let info = usize::from_ne_bytes(bytes[slot..slot + 8].try_into().unwrap());
    let modes = i32::from_ne_bytes(bytes[slot + 16..slot + 20].try_into().unwrap());
    assert_ne!(info, 0);
    assert!(modes >= 1, "{modes} depth modes");
    // isOwner false: rigmap closes the device, not NiTE.
    assert_eq!(bytes[1032], 0);
    drop(dev);
    openni2::shutdown();
}

#[test]
fn a_kinect_config_without_nite_fails_at_start_saying_what_is_missing() {
    let lib = isolated("nonite", &["libDummyDevice.so"]);
    let dir = lib.join("config");
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("rigmap.toml");
    std::fs::write(
        &config,
        format!(
            "[armature]\nfile = {:?}\n\n[source]\nkind = \"kinect\"\nnite = \"/opt/NiTE-2.2/Redist/libNiTE2.so\"\ndevice = \"Dummy\"\n",
            common::armature("lamp.toml").display().to_string()
        ),
    )
    .unwrap();
    // `rigmap run` fails at boot, before any output opens, saying what is missing.
    let o = rigmap_with(&lib, &["run", "--config", config.to_str().unwrap()]);
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(
        err.contains("kinect: cannot load NiTE2 from /opt/NiTE-2.2/Redist/libNiTE2.so"),
        "{err}"
    );
    assert!(!err.contains("running"), "{err}");
    let out = lib.join("rec.jsonl");
    let o = rigmap_with(
        &lib,
        &[
            "record",
            "--config",
            config.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--duration",
            "1",
        ],
    );
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(
        err.contains("cannot load NiTE2 from /opt/NiTE-2.2/Redist/libNiTE2.so"),
        "{err}"
    );
    assert!(err.contains("Redist/NiTE2 data folder"), "{err}");
    std::fs::remove_dir_all(&lib).unwrap();
}

#[test]
fn a_depth_sensor_opened_again_in_the_same_process_delivers_again() {
    use rigmap::depth::openni::OpenNiDepth;
    use rigmap::depth::{DepthFrame, DepthSource, Read};
    // In this process: what the service does when it reopens a source (a sensor unplugged and
    // plugged in again, a reload): each opening closed before the next, a sensor and a
    // recording in turn, and each delivers.
    let _turn = IN_PROCESS.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::env::temp_dir().join(format!("rigmap-reopen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let oni = dir.join("dummy.oni");
    rigmap::depth::openni::record_oni("Dummy", &oni, 5).unwrap();
    let recorded = std::fs::read(&oni).unwrap();
    std::fs::write(&oni, with_cropping(&recorded, 320, 240)).unwrap();
    for opening in 1..=4 {
        let mut depth = if opening % 2 == 0 {
            OpenNiDepth::open_file(
                &oni,
                rigmap::depth::Playback {
                    speed: 0.0,
                    looping: false,
                },
            )
        } else {
            OpenNiDepth::open(Some("Dummy"))
        }
        .unwrap_or_else(|e| panic!("opening {opening}: {e}"));
        let mut f = DepthFrame::new(1, 1);
        let mut frames = 0;
        // The sensor's first frames; the recording played to its end.
        loop {
            match depth
                .read(&mut f, std::time::Duration::from_secs(2))
                .unwrap()
            {
                Read::Frame => frames += 1,
                Read::Ended if opening % 2 == 0 => break,
                other => panic!("opening {opening}: {other:?} after {frames} frames"),
            }
            if opening % 2 == 1 && frames == 3 {
                break;
            }
        }
        assert!(frames >= 3, "opening {opening}: {frames} frames");
        assert!(f.depth_mm.iter().any(|&d| d > 0), "opening {opening}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_oni_recording_from_openni2s_own_recorder_plays_through_its_file_driver() {
    use rigmap::depth::openni::{OpenNiDepth, record_oni};
    use rigmap::depth::{DepthFrame, DepthSource, Playback, Read};
    let _turn = IN_PROCESS.lock().unwrap_or_else(|e| e.into_inner());
    // In this process: the system's libOpenNI2, whose drivers folder has the Dummy device and
    // the file driver (libOniFile.so).
    let dir = std::env::temp_dir().join(format!("rigmap-oni-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let oni = dir.join("dummy.oni");
    let live = record_oni("Dummy", &oni, 20).unwrap();
    assert_eq!(live.len(), 20);
    // OpenNI2's file player drops every frame of a stream whose recording has no cropping
    // property (PlayerStream::OnNewDataCallback returns when getting it fails), and the Dummy
    // driver implements none, so its recordings play nothing. The record a sensor with
    // cropping gets from the Recorder is added, as such a sensor's recording holds it.
    let recorded = std::fs::read(&oni).unwrap();
    std::fs::write(&oni, with_cropping(&recorded, 320, 240)).unwrap();
    let fast = Playback {
        speed: 0.0,
        looping: false,
    };
    let mut played = OpenNiDepth::open_file(&oni, fast).unwrap();
    let info = played.info().clone();
    assert_eq!((info.width, info.height), (320, 240));
    assert!(
        info.sensor.starts_with("OpenNI2 recording"),
        "{}",
        info.sensor
    );
    let mut frames = Vec::new();
    let mut f = DepthFrame::new(1, 1);
    loop {
        match played
            .read(&mut f, std::time::Duration::from_secs(2))
            .unwrap()
        {
            Read::Frame => frames.push(f.clone()),
            Read::Waiting => panic!("the recording stalled after {} frames", frames.len()),
            Read::Ended => break,
        }
    }
    drop(played);
    // The Recorder writes every frame the stream made while it ran: the ones read, give or
    // take one at either end, and more where the reader was kept waiting (a loaded machine),
    // as the stream runs on at 30 a second meanwhile.
    assert!(frames.len() >= 19, "{} frames", frames.len());
    let found = live
        .iter()
        .filter(|l| frames.iter().any(|p| p.depth_mm == l.depth_mm))
        .count();
    assert!(
        found >= 18,
        "{found} of 20 live frames are in the recording"
    );
    assert!(
        frames.iter().all(|p| p.depth_mm.iter().any(|&d| d > 0)),
        "every frame has the Dummy's depth"
    );
    // The same file through `rigmap sensor`, as a user runs it, in an isolated drivers folder.
    let lib = isolated("onifile", &["libOniFile.so"]);
    let o = rigmap_with(
        &lib,
        &[
            "sensor",
            "--device",
            oni.to_str().unwrap(),
            "--frames",
            "100",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(out.contains("depth: OpenNI2 recording "), "{out}");
    assert!(out.contains(" frames 320x240 at "), "{out}");
    // And into a depth recording of rigmap's own.
    let take = dir.join("dummy.rdepth");
    let spec = format!("replay:{}", oni.display());
    let o = rigmap_with(
        &lib,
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
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        err.contains(&format!("recorded {} depth frames 320x240", frames.len())),
        "{err}"
    );
    std::fs::remove_dir_all(&lib).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An ONI file's record header: magic "NIR\0", type, node id, fields size (with the header),
/// payload size, and the position of the record this one undoes.
const RECORD_HEADER: usize = 28;
const NODE_ADDED: u32 = 0x0D;
const NODE_STATE_READY: u32 = 0x09;
const NEW_DATA: u32 = 0x0A;
const SEEK_TABLE: u32 = 0x0E;
const GENERAL_PROPERTY: u32 = 0x06;
const END: u32 = 0x0B;

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

/// `oni` with an `xnCropping` property record (cropping off, the full `width`×`height`)
/// before its depth node's state-ready record, every file position after it moved on: the
/// node's seek-table position, the undo positions of its frames, its seek table's entries.
fn with_cropping(oni: &[u8], width: u16, height: u16) -> Vec<u8> {
    assert_eq!(&oni[..4], b"NI10");
    let mut record = Vec::new();
    let name = b"xnCropping\0";
    let mut cropping = Vec::new();
    cropping.extend_from_slice(&0u32.to_le_bytes());
    for v in [0u16, 0, width, height] {
        cropping.extend_from_slice(&v.to_le_bytes());
    }
    let fields = RECORD_HEADER + 4 + name.len() + 4 + cropping.len();
    for v in [0x0052_494E, GENERAL_PROPERTY, 1, fields as u32, 0] {
        record.extend_from_slice(&u32::to_le_bytes(v));
    }
    record.extend_from_slice(&0u64.to_le_bytes());
    record.extend_from_slice(&(name.len() as u32).to_le_bytes());
    record.extend_from_slice(name);
    record.extend_from_slice(&(cropping.len() as u32).to_le_bytes());
    record.extend_from_slice(&cropping);
    let shift = record.len() as u64;
    // Walk the records: find the insertion point, and every position to move.
    let mut out = oni.to_vec();
    let mut at = 24;
    let mut insert_at = None;
    let mut node_added = None;
    while at + RECORD_HEADER <= oni.len() {
        assert_eq!(u32_at(oni, at), 0x0052_494E, "a record at {at}");
        let kind = u32_at(oni, at + 4);
        let fields = u32_at(oni, at + 12) as usize;
        let payload = u32_at(oni, at + 16) as usize;
        match kind {
            NODE_ADDED => node_added = Some(at + fields - 8),
            NODE_STATE_READY if insert_at.is_none() => insert_at = Some(at),
            _ => {}
        }
        if let Some(p) = insert_at {
            let undo = u64_at(oni, at + 20);
            if undo as usize >= p {
                out[at + 20..at + 28].copy_from_slice(&(undo + shift).to_le_bytes());
            }
            if kind == SEEK_TABLE {
                // Entries of (u64 timestamp, u32 configuration, u64 position).
                for e in (at + fields..at + fields + payload).step_by(20) {
                    let pos = u64_at(oni, e + 12);
                    if pos as usize >= p {
                        out[e + 12..e + 20].copy_from_slice(&(pos + shift).to_le_bytes());
                    }
                }
            }
        }
        assert!(
            kind != NEW_DATA || insert_at.is_some(),
            "frames before the node is ready"
        );
        at += fields + payload;
        if kind == END {
            break;
        }
    }
    let (p, seek) = (insert_at.unwrap(), node_added.unwrap());
    let table = u64_at(oni, seek);
    out[seek..seek + 8].copy_from_slice(&(table + shift).to_le_bytes());
    out.splice(p..p, record);
    out
}
