//! The Kinect source's OpenNI2 side with the real library: Debian's libOpenNI2 and its Dummy
//! driver, loaded from an isolated driver folder (a copy of libOpenNI2.so.0 whose
//! `OpenNI2/Drivers` holds only the Dummy driver), through `rigmap sensor` as a user runs it.
//! And the boot failure with no NiTE2. Built with `--features kinect` only.
#![cfg(feature = "kinect")]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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
    openni2::init().unwrap();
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
