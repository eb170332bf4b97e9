//! Kinect v2 captures in the CSV of Microsoft's LabanotationSuite KinectReader, as kinect-v2
//! frames.
//!
//! # Format
//!
//! One line per frame (CRLF, a trailing comma): a timestamp in 100 ns ticks, then 25 groups of
//! `x, y, z, state` in metres in Kinect camera space (origin at the IR sensor, +X to the
//! sensor's left, +Y up, +Z away from the sensor), state 0 not tracked, 1 inferred, 2
//! tracked, in the Kinect SDK's JointType order ([`CSV_ORDER`]). Camera space turns into
//! performer space by half a revolution about +Y, `(x, y, z) → (−x, y, −z)`: the performer
//! faces the sensor, so their facing direction is −Z of the camera and their left its −X.
//! States become confidences 0, 0.5 and 1; times start at 0.

use std::path::Path;

use nalgebra::Point3;

use super::{Take, TakeError};
use crate::skeleton::Profile;
use crate::skeleton::frame::{INFERRED, JointSample, NOT_TRACKED, SkeletonFrame, TRACKED};

/// The Kinect SDK's JointType order, as the CSV lists joints.
pub const CSV_ORDER: [&str; 25] = [
    "SpineBase",
    "SpineMid",
    "Neck",
    "Head",
    "ShoulderLeft",
    "ElbowLeft",
    "WristLeft",
    "HandLeft",
    "ShoulderRight",
    "ElbowRight",
    "WristRight",
    "HandRight",
    "HipLeft",
    "KneeLeft",
    "AnkleLeft",
    "FootLeft",
    "HipRight",
    "KneeRight",
    "AnkleRight",
    "FootRight",
    "SpineShoulder",
    "HandTipLeft",
    "ThumbLeft",
    "HandTipRight",
    "ThumbRight",
];

/// Camera space (metres) to performer space.
pub fn camera_to_performer(x: f64, y: f64, z: f64) -> Point3<f64> {
    Point3::new(-x, y, -z)
}

pub fn read(path: &Path) -> Result<Take, TakeError> {
    let text = std::fs::read_to_string(path).map_err(|source| TakeError::Io {
        path: path.into(),
        source,
    })?;
    parse(&text, path)
}

pub fn parse(text: &str, path: &Path) -> Result<Take, TakeError> {
    let skeleton = Profile::KinectV2.skeleton();
    let index: Vec<usize> = CSV_ORDER
        .iter()
        .map(|name| {
            skeleton
                .joints
                .iter()
                .position(|j| j.name == *name)
                .expect("kinect-v2 joint")
        })
        .collect();
    let mut frames = Vec::new();
    let mut first_tick = None;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let err = |message: String| TakeError::Parse {
            path: path.into(),
            line: n + 1,
            message,
        };
        let fields: Vec<&str> = line
            .trim_end_matches(',')
            .split(',')
            .map(str::trim)
            .collect();
        if fields.len() != 1 + 4 * CSV_ORDER.len() {
            return Err(err(format!(
                "expected a timestamp and 25 joints of x, y, z, state ({} fields), found {}",
                1 + 4 * CSV_ORDER.len(),
                fields.len()
            )));
        }
        let tick: i64 = fields[0].parse().map_err(|_| {
            err(format!(
                "timestamp {:?} is not a number of ticks",
                fields[0]
            ))
        })?;
        let t0 = *first_tick.get_or_insert(tick);
        let mut frame =
            SkeletonFrame::empty(Profile::KinectV2, tick.saturating_sub(t0) as f64 * 1e-7, 1);
        for (k, &joint) in index.iter().enumerate() {
            let f = &fields[1 + 4 * k..5 + 4 * k];
            let num = |s: &str, what: &str| -> Result<f64, TakeError> {
                s.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| err(format!("{} {what}: {s:?} is not a number", CSV_ORDER[k])))
            };
            let (x, y, z) = (num(f[0], "x")?, num(f[1], "y")?, num(f[2], "z")?);
            let confidence = match f[3] {
                "2" => TRACKED,
                "1" => INFERRED,
                "0" => NOT_TRACKED,
                s => {
                    return Err(err(format!(
                        "{} state: {s:?} is not 0, 1 or 2",
                        CSV_ORDER[k]
                    )));
                }
            };
            frame.joints[joint] = JointSample {
                position: camera_to_performer(x, y, z),
                orientation: None,
                confidence,
            };
        }
        frames.push(frame);
    }
    if frames.is_empty() {
        return Err(TakeError::Invalid {
            path: path.into(),
            message: "no frames".into(),
        });
    }
    Ok(Take {
        profile: Profile::KinectV2,
        frames,
        path: path.into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_space_turns_half_way_round() {
        // A performer facing the sensor: their left hand is on the sensor's right (-X of the
        // camera), and should be +X in performer space.
        let p = camera_to_performer(-0.3, 1.0, 2.0);
        assert_eq!(p, Point3::new(0.3, 1.0, -2.0));
    }

    /// Found by the loaders' fuzz harness: `nan` and `inf` parse as floats, and ticks far apart
    /// overflowed the subtraction.
    #[test]
    fn non_finite_numbers_are_errors_and_ticks_never_overflow() {
        let line = |tick: &str, x: &str| {
            let mut fields = vec![tick.to_string()];
            for _ in 0..25 {
                fields.extend([x.into(), "0.2".into(), "2.0".into(), "2".into()]);
            }
            fields.join(",")
        };
        for bad in ["nan", "inf", "-inf", "1e999"] {
            let err = parse(&line("100", bad), Path::new("k.csv")).unwrap_err();
            assert!(err.to_string().contains("is not a number"), "{err}");
        }
        let text = format!(
            "{}\n{}\n",
            line("9223372036854775807", "0.1"),
            line("-9223372036854775808", "0.1")
        );
        let m = parse(&text, Path::new("k.csv")).unwrap();
        assert!(m.frames.iter().all(|f| f.time_s.is_finite()));
    }

    #[test]
    fn errors_name_the_line() {
        let err = parse("1,2,3\r\n", Path::new("k.csv"))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("k.csv:1: expected a timestamp and 25 joints"),
            "{err}"
        );
        let mut fields = vec!["100".to_string()];
        for _ in 0..25 {
            fields.extend(["0.1".into(), "0.2".into(), "2.0".into(), "2".into()]);
        }
        fields[6] = "x".into(); // SpineMid y
        let line = fields.join(",") + ",\r\n";
        let err = parse(&line, Path::new("k.csv")).unwrap_err().to_string();
        assert_eq!(err, "k.csv:1: SpineMid y: \"x\" is not a number");
    }
}
