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

/// Kinect for Xbox 360 parts: (vendor, product, what it is).
pub const KINECT_V1: [(u16, u16, &str); 3] = [
    (0x045e, 0x02ae, "Kinect v1 camera"),
    (0x045e, 0x02b0, "Kinect v1 motor (model 1414)"),
    (0x045e, 0x02ad, "Kinect v1 audio"),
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
}
