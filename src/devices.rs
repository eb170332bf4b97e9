//! USB devices as Linux lists them in sysfs (`/sys/bus/usb/devices`), with no library: enough
//! to say whether a Kinect or a servo controller is plugged in, and which it is.

use std::path::{Path, PathBuf};

/// The sysfs directory Linux lists USB devices in.
pub const SYSFS_USB: &str = "/sys/bus/usb/devices";

/// One USB device.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UsbDevice {
    /// Its sysfs directory, e.g. `/sys/bus/usb/devices/1-1.2`.
    pub path: PathBuf,
    pub vendor: u16,
    pub product: u16,
    pub manufacturer: Option<String>,
    pub name: Option<String>,
    pub serial: Option<String>,
}

impl UsbDevice {
    /// `045e:02ae`-style id.
    pub fn id(&self) -> String {
        format!("{:04x}:{:04x}", self.vendor, self.product)
    }
}

fn attribute(dir: &Path, name: &str) -> Option<String> {
    let s = std::fs::read_to_string(dir.join(name)).ok()?;
    let s = s.trim();
    (!s.is_empty()).then(|| s.to_string())
}

fn hex(dir: &Path, name: &str) -> Option<u16> {
    u16::from_str_radix(&attribute(dir, name)?, 16).ok()
}

/// The USB devices under `root` (normally [`SYSFS_USB`]), in name order. Interfaces and
/// unreadable entries are skipped; a missing `root` is an empty list.
pub fn list(root: &Path) -> Vec<UsbDevice> {
    let Ok(entries) = std::fs::read_dir(root) else {
        return Vec::new();
    };
    let mut out: Vec<UsbDevice> = entries
        .filter_map(|e| {
            let path = e.ok()?.path();
            let vendor = hex(&path, "idVendor")?;
            let product = hex(&path, "idProduct")?;
            Some(UsbDevice {
                manufacturer: attribute(&path, "manufacturer"),
                name: attribute(&path, "product"),
                serial: attribute(&path, "serial"),
                path,
                vendor,
                product,
            })
        })
        .collect();
    out.sort_by(|a, b| a.path.cmp(&b.path));
    out
}

/// Microsoft's USB vendor id.
pub const MICROSOFT: u16 = 0x045e;
/// The Kinect v1's motor (model 1414), which drives its tilt and LED.
pub const KINECT_MOTOR: u16 = 0x02b0;

/// Kinect for Xbox 360 parts: (vendor, product, what it is).
pub const KINECT_V1: [(u16, u16, &str); 3] = [
    (MICROSOFT, 0x02ae, "Kinect v1 camera"),
    (MICROSOFT, KINECT_MOTOR, "Kinect v1 motor (model 1414)"),
    (MICROSOFT, 0x02ad, "Kinect v1 audio"),
];

/// The Kinect v1 parts among `devices`, each with what it is.
pub fn kinect_parts(devices: &[UsbDevice]) -> Vec<(&UsbDevice, &'static str)> {
    devices
        .iter()
        .filter_map(|d| {
            KINECT_V1
                .iter()
                .find(|(v, p, _)| *v == d.vendor && *p == d.product)
                .map(|(_, _, what)| (d, *what))
        })
        .collect()
}

/// The sysfs directory Linux lists serial ports in.
pub const SYSFS_TTY: &str = "/sys/class/tty";

/// A serial port on a USB device, found by the device's ids: the `/dev` path of the tty in
/// `class_root` (normally [`SYSFS_TTY`]) whose USB device has `vendor:product` (and `serial`,
/// when given). A device with several ports (a Maestro has a command port and a TTL port) gives
/// the one on the lowest interface, or on `interface` when given.
pub fn find_tty(
    class_root: &Path,
    vendor: u16,
    product: u16,
    serial: Option<&str>,
    interface: Option<u8>,
) -> Option<PathBuf> {
    ttys(class_root)
        .into_iter()
        .filter(|p| {
            p.usb == Some((vendor, product))
                && serial.is_none_or(|s| p.serial.as_deref() == Some(s))
                && interface.is_none_or(|i| p.interface == Some(i))
        })
        .min_by_key(|p| (p.interface.unwrap_or(0), p.dev.clone()))
        .map(|p| p.dev)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn device(root: &Path, name: &str, vendor: &str, product: &str) {
        let d = root.join(name);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("idVendor"), format!("{vendor}\n")).unwrap();
        std::fs::write(d.join("idProduct"), format!("{product}\n")).unwrap();
    }

    #[test]
    fn sysfs_attributes_become_devices() {
        let root = std::env::temp_dir().join(format!("rigmap-usb-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        device(&root, "1-1", "045e", "02ae");
        device(&root, "1-2", "045e", "02b0");
        std::fs::write(root.join("1-2/serial"), "A00366A08741042A\n").unwrap();
        device(&root, "2-1", "1ffb", "0089");
        std::fs::create_dir_all(root.join("1-1:1.0")).unwrap(); // an interface: no ids
        device(&root, "3-1", "zz", "0001"); // unreadable id
        let all = list(&root);
        assert_eq!(
            all.iter().map(UsbDevice::id).collect::<Vec<_>>(),
            ["045e:02ae", "045e:02b0", "1ffb:0089"]
        );
        assert_eq!(all[1].serial.as_deref(), Some("A00366A08741042A"));
        let parts: Vec<&str> = kinect_parts(&all).into_iter().map(|(_, w)| w).collect();
        assert_eq!(parts, ["Kinect v1 camera", "Kinect v1 motor (model 1414)"]);
        assert!(list(&root.join("missing")).is_empty());
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn serial_ports_are_found_by_their_usb_device() {
        // The layout Linux gives a Maestro (two CDC ACM ports on interfaces 00 and 02) and an
        // FTDI adapter (a usb-serial port below its interface).
        let root = std::env::temp_dir().join(format!("rigmap-tty-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dev = root.join("devices/usb1");
        device(&dev, "1-1", "1ffb", "008a");
        std::fs::write(dev.join("1-1/serial"), "00123456\n").unwrap();
        device(&dev, "1-2", "0403", "6001");
        for (iface, n) in [("1-1:1.0", "00"), ("1-1:1.2", "02"), ("1-2:1.0", "00")] {
            let d = dev.join(&iface[..3]).join(iface);
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join("bInterfaceNumber"), format!("{n}\n")).unwrap();
        }
        std::fs::create_dir_all(dev.join("1-2/1-2:1.0/ttyUSB0")).unwrap();
        let class = root.join("class/tty");
        std::fs::create_dir_all(class.join("ttyACM1")).unwrap();
        std::fs::create_dir_all(class.join("ttyACM0")).unwrap();
        std::fs::create_dir_all(class.join("ttyUSB0")).unwrap();
        std::fs::create_dir_all(class.join("ttyS0")).unwrap();
        let link = |tty: &str, to: &Path| {
            std::os::unix::fs::symlink(to, class.join(tty).join("device")).unwrap()
        };
        link("ttyACM0", &dev.join("1-1/1-1:1.2"));
        link("ttyACM1", &dev.join("1-1/1-1:1.0"));
        link("ttyUSB0", &dev.join("1-2/1-2:1.0/ttyUSB0"));
        let find = |v, p, s, i| find_tty(&class, v, p, s, i);
        assert_eq!(
            find(0x1ffb, 0x008a, None, None),
            Some(PathBuf::from("/dev/ttyACM1")),
            "the command port"
        );
        assert_eq!(
            find(0x1ffb, 0x008a, None, Some(2)),
            Some(PathBuf::from("/dev/ttyACM0"))
        );
        assert_eq!(
            find(0x1ffb, 0x008a, Some("00123456"), None),
            Some(PathBuf::from("/dev/ttyACM1"))
        );
        assert_eq!(find(0x1ffb, 0x008a, Some("99999999"), None), None);
        assert_eq!(
            find(0x0403, 0x6001, None, None),
            Some(PathBuf::from("/dev/ttyUSB0"))
        );
        assert_eq!(find(0x2341, 0x0043, None, None), None);

        // The same tree as `rigmap ports` lists it, with a by-id name for the Maestro's
        // command port; ttyS0 (a legacy PC port) is left out.
        let by_id = root.join("by-id");
        std::fs::create_dir_all(&by_id).unwrap();
        std::os::unix::fs::symlink(
            "../../ttyACM1",
            by_id.join("usb-Pololu_Corporation_Pololu_Mini_Maestro_12-Channel_USB_Servo_Controller_00123456-if00"),
        )
        .unwrap();
        std::fs::write(dev.join("1-1/manufacturer"), "Pololu Corporation\n").unwrap();
        std::fs::write(
            dev.join("1-1/product"),
            "Pololu Mini Maestro 12-Channel USB Servo Controller\n",
        )
        .unwrap();
        std::fs::create_dir_all(class.join("ttyS0/x")).unwrap();
        std::os::unix::fs::symlink(class.join("ttyS0/x"), class.join("ttyS0/device")).unwrap();
        let ports = serial_ports(&class, &by_id);
        let devs: Vec<_> = ports.iter().map(|p| p.dev.display().to_string()).collect();
        assert_eq!(devs, ["/dev/ttyACM0", "/dev/ttyACM1", "/dev/ttyUSB0"]);
        let cmd = &ports[1];
        assert_eq!(
            (cmd.usb, cmd.interface, cmd.serial.as_deref()),
            (Some((0x1ffb, 0x008a)), Some(0), Some("00123456"))
        );
        assert!(cmd.by_id.as_ref().unwrap().ends_with("usb-Pololu_Corporation_Pololu_Mini_Maestro_12-Channel_USB_Servo_Controller_00123456-if00"));
        assert_eq!(
            cmd.description.as_deref(),
            Some("Pololu Corporation Pololu Mini Maestro 12-Channel USB Servo Controller")
        );
        assert_eq!(ports[0].interface, Some(2));
        assert!(
            controller_guess(0x1ffb, 0x008a, Some(0))
                .unwrap()
                .contains("controller = \"maestro\"")
        );
        assert!(
            controller_guess(0x1ffb, 0x008a, Some(2))
                .unwrap()
                .contains("TTL port")
        );
        assert!(
            controller_guess(0x0403, 0x6001, Some(0))
                .unwrap()
                .contains("ssc32")
        );
        assert!(
            controller_guess(0x2341, 0x0043, None)
                .unwrap()
                .contains("firmata")
        );
        assert_eq!(controller_guess(0x1234, 0x5678, None), None);
        std::fs::remove_dir_all(&root).unwrap();
    }
}

/// A serial port and what it is on USB, for `rigmap ports`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SerialPortInfo {
    /// `/dev/ttyACM0`.
    pub dev: PathBuf,
    /// The USB device it is on: (vendor, product), its serial number, manufacturer and name.
    pub usb: Option<(u16, u16)>,
    pub serial: Option<String>,
    pub description: Option<String>,
    /// The USB interface it is on (a Maestro's command port is 00, its TTL port 02).
    pub interface: Option<u8>,
    /// Its stable name under `/dev/serial/by-id/`, which survives replugging.
    pub by_id: Option<PathBuf>,
}

/// What a serial port's USB ids say it is, and the `controller` to write for it.
pub fn controller_guess(vendor: u16, product: u16, interface: Option<u8>) -> Option<String> {
    let maestro = match (vendor, product) {
        (0x1ffb, 0x0089) => Some("Micro Maestro 6"),
        (0x1ffb, 0x008a) => Some("Mini Maestro 12"),
        (0x1ffb, 0x008b) => Some("Mini Maestro 18"),
        (0x1ffb, 0x008c) => Some("Mini Maestro 24"),
        _ => None,
    };
    if let Some(m) = maestro {
        return Some(match interface {
            Some(2) => format!("Pololu {m}, its TTL port (use the command port, interface 00)"),
            _ => format!("Pololu {m}, command port: controller = \"maestro\""),
        });
    }
    Some(
        match (vendor, product) {
            (0x0403, 0x6001 | 0x6015) => {
                "FTDI serial adapter: a Lynxmotion SSC-32/SSC-32U (controller = \"ssc32\"), or an Arduino clone (\"firmata\")"
            }
            (0x2341 | 0x2a03, _) => "Arduino: StandardFirmata (controller = \"firmata\")",
            (0x1a86, 0x7523) | (0x10c4, 0xea60) => {
                "USB serial chip of Arduino clones: StandardFirmata (controller = \"firmata\")"
            }
            _ => return None,
        }
        .to_string(),
    )
}

/// The serial ports Linux lists in `class_root` (normally [`SYSFS_TTY`]) that are on USB, or
/// are a board's own UART (`ttyAMA*` on a Raspberry Pi, `ttyTHS*` on a Jetson), in name order,
/// each with its `/dev/serial/by-id/` name from `by_id_dir` where there is one. Legacy PC ports
/// (`ttyS*`, listed whether present or not) and virtual consoles are left out.
pub fn serial_ports(class_root: &Path, by_id_dir: &Path) -> Vec<SerialPortInfo> {
    let by_id: Vec<(PathBuf, String)> = std::fs::read_dir(by_id_dir)
        .map(|d| {
            d.flatten()
                .filter_map(|e| {
                    let target = std::fs::read_link(e.path()).ok()?;
                    let name = target.file_name()?.to_string_lossy().into_owned();
                    Some((e.path(), name))
                })
                .collect()
        })
        .unwrap_or_default();
    let mut out = ttys(class_root);
    for p in &mut out {
        let name = p.dev.file_name().map(|n| n.to_string_lossy().into_owned());
        p.by_id = by_id
            .iter()
            .find(|(_, t)| Some(t) == name.as_ref())
            .map(|(p, _)| p.clone());
    }
    out
}

/// The ttys of `class_root` on USB (with the ids of the device each is on, found by walking up
/// from its sysfs device to the first directory with `idVendor` and `idProduct`) and the
/// board UARTs, in name order, without by-id names.
fn ttys(class_root: &Path) -> Vec<SerialPortInfo> {
    let Ok(entries) = std::fs::read_dir(class_root) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Ok(mut dir) = std::fs::canonicalize(e.path().join("device")) else {
            continue;
        };
        let mut info = SerialPortInfo {
            dev: Path::new("/dev").join(&name),
            usb: None,
            serial: None,
            description: None,
            interface: None,
            by_id: None,
        };
        loop {
            if info.interface.is_none() {
                info.interface = attribute(&dir, "bInterfaceNumber")
                    .and_then(|s| u8::from_str_radix(&s, 16).ok());
            }
            if let (Some(v), Some(p)) = (hex(&dir, "idVendor"), hex(&dir, "idProduct")) {
                info.usb = Some((v, p));
                info.serial = attribute(&dir, "serial");
                info.description =
                    match (attribute(&dir, "manufacturer"), attribute(&dir, "product")) {
                        (Some(m), Some(p)) => Some(format!("{m} {p}")),
                        (m, p) => m.or(p),
                    };
                break;
            }
            if !dir.pop() {
                break;
            }
        }
        let board_uart = name.starts_with("ttyAMA") || name.starts_with("ttyTHS");
        if info.usb.is_some() || board_uart {
            out.push(info);
        }
    }
    out.sort_by(|a, b| a.dev.cmp(&b.dev));
    out
}
