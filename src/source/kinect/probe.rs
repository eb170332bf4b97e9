//! `rigmap sensor`: the devices OpenNI2 lists. Reading their depth is
//! [`crate::depth::openni`]'s.

use crate::depth::DepthError;

fn status(what: &str, s: openni2::Status) -> String {
    match s {
        openni2::Status::Error(e) => format!("{what}: {}", e.trim()),
        other => format!("{what}: {other:?} {}", super::device::last_error())
            .trim_end()
            .to_string(),
    }
}

fn start() -> Result<(), DepthError> {
    crate::depth::openni::init().map_err(|e| DepthError::Driver {
        driver: "openni2",
        why: format!(
            "{}; {}",
            status("OpenNI2 could not start", e),
            super::drivers_hint()
        ),
    })
}

/// The devices OpenNI2 lists: (URI, vendor and name, USB vendor:product).
pub fn devices() -> Result<Vec<(String, String, String)>, DepthError> {
    start()?;
    let list = openni2::get_device_list()
        .into_iter()
        .map(|d| {
            (
                d.uri,
                format!("{} {}", d.vendor, d.name),
                format!("{:04x}:{:04x}", d.usb_vendor_id, d.usb_product_id),
            )
        })
        .collect();
    openni2::shutdown();
    Ok(list)
}
