//! OSCeleton's joint messages (`/joint s name, i user, f x, f y, f z`): which joints it names,
//! and its coordinates. OSCeleton sends OpenNI's real-world millimetres (X to the sensor's
//! left, Y up, Z away from it) normalised as `(1280 − X)/2560`, `(1280 − Y)/2560`, `Z/1280`, or
//! with `-xr` the millimetres themselves. rigmap's performer space is the same point in metres
//! as the performer sees it, facing the sensor: (−X, Y, −Z) / 1000.

use nalgebra::Point3;

/// OSCeleton's joint names and the nite profile's joints they are, in OSCeleton's order.
pub const JOINTS: [(&str, &str); 15] = [
    ("head", "head"),
    ("neck", "neck"),
    ("torso", "torso"),
    ("l_shoulder", "left_shoulder"),
    ("l_elbow", "left_elbow"),
    ("l_hand", "left_hand"),
    ("r_shoulder", "right_shoulder"),
    ("r_elbow", "right_elbow"),
    ("r_hand", "right_hand"),
    ("l_hip", "left_hip"),
    ("l_knee", "left_knee"),
    ("l_foot", "left_foot"),
    ("r_hip", "right_hip"),
    ("r_knee", "right_knee"),
    ("r_foot", "right_foot"),
];

/// OSCeleton joints the NiTE skeleton does not have: accepted and ignored.
pub const EXTRA_JOINTS: [&str; 9] = [
    "l_collar",
    "r_collar",
    "l_wrist",
    "r_wrist",
    "l_fingertip",
    "r_fingertip",
    "waist",
    "l_ankle",
    "r_ankle",
];

/// How a `/joint` message's three numbers are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Coordinates {
    /// OSCeleton's default: `(1280 − X)/2560`, `(1280 − Y)/2560`, `Z/1280`.
    #[default]
    Normalized,
    /// OpenNI's real-world millimetres (OSCeleton's `-xr`).
    Millimetres,
}

impl Coordinates {
    /// As a config writes it: `normalized` (or `normalised`), `millimetres` (or
    /// `millimeters`).
    pub fn from_name(name: &str) -> Option<Coordinates> {
        match name {
            "normalized" | "normalised" => Some(Coordinates::Normalized),
            "millimetres" | "millimeters" => Some(Coordinates::Millimetres),
            _ => None,
        }
    }

    /// As a config writes it.
    pub fn name(self) -> &'static str {
        match self {
            Coordinates::Normalized => "normalized",
            Coordinates::Millimetres => "millimetres",
        }
    }

    /// What [`Coordinates::from_name`] accepts, for error messages.
    pub const EXPECTED: &'static str = "expected \"normalized\" or \"millimetres\"";
}

/// A `/joint` message's numbers as a point in performer space (metres).
pub fn to_performer(x: f64, y: f64, z: f64, coordinates: Coordinates) -> Point3<f64> {
    let (xm, ym, zm) = match coordinates {
        Coordinates::Millimetres => (x, y, z),
        Coordinates::Normalized => (1280.0 - 2560.0 * x, 1280.0 - 2560.0 * y, 1280.0 * z),
    };
    sensor_to_performer(xm / 1000.0, ym / 1000.0, zm / 1000.0)
}

/// A point in performer space as a `/joint` message's numbers: [`to_performer`] reversed.
pub fn from_performer(p: &Point3<f64>, coordinates: Coordinates) -> [f64; 3] {
    let s = performer_to_sensor(p) * 1000.0;
    let (x, y, z) = (s.x, s.y, s.z);
    match coordinates {
        Coordinates::Millimetres => [x, y, z],
        Coordinates::Normalized => [(1280.0 - x) / 2560.0, (1280.0 - y) / 2560.0, z / 1280.0],
    }
}

/// A sensor's real-world point (metres, +X the sensor's left, +Z away) in performer space.
pub fn sensor_to_performer(x: f64, y: f64, z: f64) -> Point3<f64> {
    Point3::new(-x, y, -z)
}

/// A point in performer space as the sensor's real-world point (metres): half a revolution
/// about +Y, its own inverse.
pub fn performer_to_sensor(p: &Point3<f64>) -> Point3<f64> {
    sensor_to_performer(p.x, p.y, p.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinates_go_there_and_back() {
        // OSCeleton's (1280 − X)/2560 etc. for X = 300 mm, Y = 500 mm, Z = 2000 mm.
        let wire = [
            (1280.0 - 300.0) / 2560.0,
            (1280.0 - 500.0) / 2560.0,
            2000.0 / 1280.0,
        ];
        let p = to_performer(wire[0], wire[1], wire[2], Coordinates::Normalized);
        assert!((p - Point3::new(-0.3, 0.5, -2.0)).norm() < 1e-12, "{p}");
        let back = from_performer(&p, Coordinates::Normalized);
        for (a, b) in back.iter().zip(wire) {
            assert!((a - b).abs() < 1e-12);
        }
        let mm = from_performer(&p, Coordinates::Millimetres);
        assert!((mm[0] - 300.0).abs() < 1e-9 && (mm[2] - 2000.0).abs() < 1e-9);
        assert_eq!(
            Coordinates::from_name("millimeters"),
            Some(Coordinates::Millimetres)
        );
        assert_eq!(Coordinates::from_name("metres"), None);
    }
}
