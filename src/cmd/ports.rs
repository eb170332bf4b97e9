//! `rigmap ports`: the serial ports on this box, with their USB ids, their stable
//! `/dev/serial/by-id/` names and what controller they look like, so that nobody has to guess
//! `/dev/ttyACM0`.
//!
//! # Format
//!
//! `rigmap ports`
//!
//! One block per port: the device, its USB ids, serial number and interface, its
//! description; what it looks like (`controller = "maestro"`, ...); and the lines to put in
//! `[[output.servo]]`: `port = ` its by-id name where there is one (it survives replugging
//! and renumbering), else `usb = "VID:PID"` with its `serial`.

use std::path::Path;

use anyhow::Result;

use crate::devices;

#[derive(Debug, clap::Args, Default)]
pub struct Args {
    /// Where Linux lists serial ports (for tests).
    #[arg(long, hide = true, default_value = devices::SYSFS_TTY)]
    pub sysfs_tty: String,
    /// Where udev puts the stable names (for tests).
    #[arg(long, hide = true, default_value = "/dev/serial/by-id")]
    pub by_id: String,
}

pub fn run(args: &Args) -> Result<()> {
    let ports = devices::serial_ports(Path::new(&args.sysfs_tty), Path::new(&args.by_id));
    if ports.is_empty() {
        println!(
            "no serial ports on USB: plug the controller in (and check `dmesg | tail` for what the kernel saw)"
        );
        return Ok(());
    }
    for p in &ports {
        let mut line = p.dev.display().to_string();
        if let Some((v, pid)) = p.usb {
            line += &format!("  usb {v:04x}:{pid:04x}");
        }
        if let Some(s) = &p.serial {
            line += &format!(" serial {s}");
        }
        if let Some(i) = p.interface {
            line += &format!(" interface {i:02}");
        }
        println!("{line}");
        if let Some(d) = &p.description {
            println!("    {d}");
        }
        let guess = p
            .usb
            .and_then(|(v, pid)| devices::controller_guess(v, pid, p.interface));
        match (guess, p.usb) {
            (Some(g), _) => println!("    looks like: {g}"),
            (None, Some(_)) => println!("    looks like: a USB serial device rigmap does not know"),
            (None, None) => {
                println!("    looks like: the board's own UART (a controller wired to its pins)")
            }
        }
        match (&p.by_id, p.usb) {
            (Some(b), _) => println!("    port = {:?}", b.display().to_string()),
            (None, Some((v, pid))) => {
                let mut l = format!("    usb = \"{v:04x}:{pid:04x}\"");
                if let Some(s) = &p.serial {
                    l += &format!("  serial = {s:?}");
                }
                if let Some(i) = p.interface.filter(|&i| i > 0) {
                    l += &format!("  interface = {i}");
                }
                println!("{l}");
            }
            (None, None) => println!("    port = {:?}", p.dev.display().to_string()),
        }
    }
    Ok(())
}
