//! `rigmap doctor`: checks what the box needs, each problem with its fix.
//!
//! # Format
//!
//! `rigmap doctor [run's options]`
//!
//! In order: the config (the loader `rigmap run` uses); for a Kinect source, with `driver =
//! "openni2"` OpenNI2's library and drivers and NiTE2's library and data folder, with `driver =
//! "freenect"` libfreenect's library, and for both the Kinect on USB and the permission to open
//! it; for each servo output, its serial port, and the permission to open it (by group, without
//! opening it: opening resets an Arduino); the UDP ports rigmap listens on, free. Prints one
//! line per check, `ok` or `PROBLEM` with what to do, and exits non-zero if any failed.

use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

use crate::config::ConfigFrom;
use crate::devices;
use crate::output::OutputSettings;
use crate::source::SourceSettings;

struct Report {
    problems: usize,
}

impl Report {
    fn ok(&mut self, what: &str) {
        println!("ok       {what}");
    }

    fn problem(&mut self, what: &str, fix: &str) {
        self.problems += 1;
        println!("PROBLEM  {what}\n         fix: {fix}");
    }

    fn check(&mut self, good: bool, what: &str, fix: &str) {
        if good {
            self.ok(what)
        } else {
            self.problem(what, fix)
        }
    }
}

/// The groups of this process, from /proc/self/status.
fn groups() -> Vec<u32> {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let mut gids: Vec<u32> = status
        .lines()
        .find_map(|l| l.strip_prefix("Groups:"))
        .map(|g| {
            g.split_whitespace()
                .filter_map(|x| x.parse().ok())
                .collect()
        })
        .unwrap_or_default();
    if let Some(gid) = status
        .lines()
        .find_map(|l| l.strip_prefix("Gid:"))
        .and_then(|g| g.split_whitespace().next()?.parse().ok())
    {
        gids.push(gid);
    }
    gids
}

fn uid() -> Option<u32> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("Uid:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

fn group_name(gid: u32) -> String {
    std::fs::read_to_string("/etc/group")
        .ok()
        .and_then(|g| {
            g.lines().find_map(|l| {
                let mut f = l.split(':');
                let name = f.next()?;
                f.next();
                (f.next()?.parse::<u32>().ok()? == gid).then(|| name.to_string())
            })
        })
        .unwrap_or_else(|| gid.to_string())
}

/// Whether this process may read and write `path`, by its mode bits, and if not, why.
fn may_open(path: &Path) -> Result<(), String> {
    let m = std::fs::metadata(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mode = m.mode();
    let uid = uid();
    if uid == Some(0) {
        return Ok(());
    }
    if uid == Some(m.uid()) && mode & 0o600 == 0o600 {
        return Ok(());
    }
    if groups().contains(&m.gid()) && mode & 0o060 == 0o060 {
        return Ok(());
    }
    if mode & 0o006 == 0o006 {
        return Ok(());
    }
    Err(group_name(m.gid()))
}

fn udp_free(addr: std::net::SocketAddr) -> Result<(), String> {
    std::net::UdpSocket::bind(addr)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

pub fn run(args: &super::run::Args) -> Result<()> {
    let mut r = Report { problems: 0 };
    let from = ConfigFrom::find(args.config.clone());
    let config = match from.load(&args.overrides()) {
        Ok(c) => {
            r.ok(&format!("config {}", from.describe()));
            Some(c)
        }
        Err(e) => {
            r.problem(
                &format!("config: {e}"),
                "correct the key named above; `rigmap check` shows the whole config",
            );
            None
        }
    };
    let arch = format!("/usr/lib/{}-linux-gnu", std::env::consts::ARCH);
    let kinect = config.as_ref().and_then(|c| match &c.source {
        SourceSettings::Kinect(k) => Some(k.clone()),
        _ => None,
    });
    let openni = kinect
        .as_ref()
        .is_some_and(|k| k.driver == crate::depth::Driver::OpenNi2);
    if openni {
        // Checked first: without it nothing else below matters.
        r.check(
            cfg!(feature = "kinect"),
            if cfg!(feature = "kinect") {
                "this rigmap is built with the kinect feature"
            } else {
                "this rigmap is built without the kinect feature, so a kinect source cannot open"
            },
            "build it with the feature: OPENNI2_REDIST=/usr/lib/$(uname -m)-linux-gnu cargo build --release --features kinect (needs libopenni2-dev); see the README, Kinect",
        );
    }
    if kinect.is_some() && !openni {
        // libfreenect is loaded at run time, by the name its Debian package installs.
        // SAFETY: loading libfreenect runs no initialisers with preconditions.
        let loads = unsafe { libloading::Library::new(crate::depth::freenect::LIBRARY) };
        r.check(
            loads.is_ok(),
            &format!(
                "libfreenect ({}){}",
                crate::depth::freenect::LIBRARY,
                loads
                    .as_ref()
                    .err()
                    .map(|e| format!(": {e}"))
                    .unwrap_or_default()
            ),
            "sudo apt-get install libfreenect0.5",
        );
    }
    if let Some(k) = kinect.as_ref().filter(|_| openni) {
        let lib = PathBuf::from(&arch).join("libOpenNI2.so.0");
        r.check(
            lib.is_file(),
            &format!("OpenNI2 library {}", lib.display()),
            "sudo apt-get install libopenni2-0",
        );
        let drivers = PathBuf::from(&arch).join("OpenNI2/Drivers");
        let mut names: Vec<String> = std::fs::read_dir(&drivers)
            .map(|d| {
                d.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        names.sort();
        r.check(
            names.iter().any(|n| n.starts_with("libFreenectDriver")),
            &format!("libfreenect's OpenNI2 driver in {} (found: {})", drivers.display(), if names.is_empty() { "nothing".into() } else { names.join(", ") }),
            "build libfreenect with -DBUILD_OPENNI2_DRIVER=ON and copy libFreenectDriver.so* there (a Kinect v1 needs it; other sensors bring their own driver)",
        );
        r.check(
            k.nite.is_file() || !k.nite.to_string_lossy().contains('/'),
            &format!("NiTE2 library {}", k.nite.display()),
            "unpack NiTE-Linux-x64-2.2 and point [source] nite at its Redist/libNiTE2.so",
        );
        r.check(
            crate::source::kinect_data_folder_present(),
            "NiTE2 data folder NiTE2/ in the working directory",
            "copy NiTE's Redist/NiTE2 folder into rigmap's working directory (the unit's WorkingDirectory)",
        );
    }
    if kinect.is_some() {
        let devices = devices::list(Path::new(devices::SYSFS_USB));
        let parts = devices::kinect_parts(&devices);
        match parts.iter().find(|(d, _)| d.product == 0x02ae) {
            None => r.problem("Kinect v1 camera (045e:02ae) on USB", "plug the Kinect in, with its own power supply (a Kinect v1 needs 12 V from its adapter)"),
            Some((d, _)) => {
                r.ok(&format!("Kinect v1 camera on USB at {}", d.path.display()));
                let node = std::fs::read_to_string(d.path.join("busnum"))
                    .ok()
                    .zip(std::fs::read_to_string(d.path.join("devnum")).ok())
                    .map(|(b, n)| PathBuf::from(format!("/dev/bus/usb/{:03}/{:03}", b.trim().parse::<u32>().unwrap_or(0), n.trim().parse::<u32>().unwrap_or(0))));
                if let Some(node) = node {
                    match may_open(&node) {
                        Ok(()) => r.ok(&format!("may open {}", node.display())),
                        Err(g) => r.problem(&format!("may not open {} (group {g})", node.display()), "install systemd/99-rigmap.rules into /etc/udev/rules.d and add the user to plugdev"),
                    }
                }
            }
        }
    }
    if let Some(c) = &config {
        for o in &c.outputs {
            if let OutputSettings::Servo(s) = o {
                let name = &s.port.name;
                match s.port.port.resolve() {
                    Err(e) => r.problem(&format!("servo {name}: {e}"), "plug the controller in; `ls -l /dev/serial/by-id/` lists serial ports by device"),
                    Ok(path) if !path.exists() => {
                        r.problem(&format!("servo {name}: {} does not exist", path.display()), "plug the controller in, or correct port (see /dev/serial/by-id/)")
                    }
                    Ok(path) => match may_open(&path) {
                        Ok(()) => r.ok(&format!("servo {name}: may open {}", path.display())),
                        Err(g) => r.problem(
                            &format!("servo {name}: may not open {} (group {g})", path.display()),
                            &format!("sudo usermod -aG {g} $USER (then log in again), or run rigmap as the rigmap service user"),
                        ),
                    },
                }
            }
        }
        if let SourceSettings::Osc(o) = &c.source {
            match udp_free(o.bind) {
                Ok(()) => r.ok(&format!("OSC input port {} free", o.bind)),
                Err(e) => r.problem(
                    &format!("OSC input port {}: {e}", o.bind),
                    "another program holds it (a rigmap already running? `ss -ulpn` shows who)",
                ),
            }
        }
        if let Some(addr) = c.service.control {
            match udp_free(addr) {
                Ok(()) => r.ok(&format!("control port {addr} free")),
                Err(e) => r.problem(
                    &format!("control port {addr}: {e}"),
                    "another program holds it (a rigmap already running? `ss -ulpn` shows who)",
                ),
            }
        }
    }
    if r.problems > 0 {
        bail!(
            "{} problem{} found",
            r.problems,
            if r.problems == 1 { "" } else { "s" }
        );
    }
    println!("all good");
    Ok(())
}
