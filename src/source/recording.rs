//! rigmap's recording format: a skeleton stream as it came from a source, replayed frame for
//! frame.
//!
//! # Format (version 1)
//!
//! JSON lines. The first line is a header:
//!
//! ```text
//! {"format": "rigmap-skeleton", "version": 1, "profile": "nite", "joints": ["head", ...],
//!  "source": "osc 127.0.0.1:7110"}
//! ```
//!
//! `joints` names the profile's joints in the order the frames list them (`source` is
//! informative). Every further line is a frame or an event:
//!
//! ```text
//! {"t": 0.0333, "user": 1, "joints": [[x, y, z, confidence], ...],
//!  "orientations": [[w, x, y, z] or null, ...]}
//! {"t": 1.25, "event": "user-found", "user": 1}
//! {"t": 9.5, "event": "user-lost", "user": 1}
//! {"t": 4.0, "event": "user-out-of-view", "user": 1}   (and "user-in-view" when seen again)
//! {"t": 12.0, "event": "device-lost", "detail": "..."}
//! ```
//!
//! `t` is seconds from the start of the recording; positions are performer space in metres;
//! `orientations` is left out when no joint has one. Numbers are written so they read back to
//! the same bits: a replay reproduces the recorded frames exactly. Readers reject other
//! versions, and unknown keys, by name.

use std::io::Write;
use std::path::Path;

use nalgebra::{Point3, Quaternion, UnitQuaternion};
use serde::{Deserialize, Serialize};

use super::{Event, Take, TakeError};
use crate::skeleton::Profile;
use crate::skeleton::frame::{JointSample, SkeletonFrame};

pub const FORMAT: &str = "rigmap-skeleton";
pub const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    format: String,
    version: u32,
    profile: String,
    joints: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    source: Option<String>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    t: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    user: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    joints: Option<Vec<(f64, f64, f64, f32)>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    orientations: Option<Vec<Option<[f64; 4]>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    event: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    detail: Option<String>,
}

/// A read recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub profile: Profile,
    /// Events in order; frames are `Event::Frame` with their own times, other events carry
    /// the time beside them.
    pub entries: Vec<(f64, Event)>,
    pub source: Option<String>,
    pub path: std::path::PathBuf,
}

impl Recording {
    /// The frames alone.
    pub fn take(self) -> Take {
        Take {
            profile: self.profile,
            frames: self
                .entries
                .into_iter()
                .filter_map(|(_, e)| {
                    if let Event::Frame(f) = e {
                        Some(f)
                    } else {
                        None
                    }
                })
                .collect(),
            path: self.path,
        }
    }
}

/// Writes a recording as it happens.
pub struct Writer<W: Write> {
    out: W,
    profile: Profile,
}

impl<W: Write> Writer<W> {
    pub fn new(mut out: W, profile: Profile, source: &str) -> std::io::Result<Writer<W>> {
        let header = Header {
            format: FORMAT.into(),
            version: VERSION,
            profile: profile.name().into(),
            joints: profile
                .skeleton()
                .joints
                .iter()
                .map(|j| j.name.to_string())
                .collect(),
            source: Some(source.into()),
        };
        writeln!(out, "{}", serde_json::to_string(&header)?)?;
        Ok(Writer { out, profile })
    }

    /// Writes a frame or an event; `t` is the time for events (frames carry their own).
    pub fn write(&mut self, t: f64, event: &Event) -> std::io::Result<()> {
        let line = match event {
            Event::Frame(f) => {
                if f.profile != self.profile {
                    return Err(std::io::Error::other(format!(
                        "a {} frame in a {} recording",
                        f.profile, self.profile
                    )));
                }
                let orientations = f.joints.iter().any(|j| j.orientation.is_some()).then(|| {
                    f.joints
                        .iter()
                        .map(|j| j.orientation.map(|q| [q.w, q.i, q.j, q.k]))
                        .collect()
                });
                Line {
                    t: f.time_s,
                    user: Some(f.user),
                    joints: Some(
                        f.joints
                            .iter()
                            .map(|j| (j.position.x, j.position.y, j.position.z, j.confidence))
                            .collect(),
                    ),
                    orientations,
                    event: None,
                    detail: None,
                }
            }
            Event::UserFound(u)
            | Event::UserLost(u)
            | Event::UserOutOfView(u)
            | Event::UserInView(u) => Line {
                t,
                user: Some(*u),
                joints: None,
                orientations: None,
                event: Some(
                    match event {
                        Event::UserFound(_) => "user-found",
                        Event::UserLost(_) => "user-lost",
                        Event::UserOutOfView(_) => "user-out-of-view",
                        _ => "user-in-view",
                    }
                    .into(),
                ),
                detail: None,
            },
            Event::DeviceLost(d) => Line {
                t,
                user: None,
                joints: None,
                orientations: None,
                event: Some("device-lost".into()),
                detail: Some(d.clone()),
            },
        };
        writeln!(self.out, "{}", serde_json::to_string(&line)?)
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

pub fn read(path: &Path) -> Result<Recording, TakeError> {
    let text = std::fs::read_to_string(path).map_err(|source| TakeError::Io {
        path: path.into(),
        source,
    })?;
    parse(&text, path)
}

/// The profile a recording's header line (line `n`, from 0) names, the header checked.
fn check_header(first: &str, n: usize, path: &Path) -> Result<(Profile, Header), TakeError> {
    let err = |line: usize, message: String| TakeError::Parse {
        path: path.into(),
        line: line + 1,
        message,
    };
    let header: Header = serde_json::from_str(first)
        .map_err(|e| err(n, format!("not a rigmap recording header: {e}")))?;
    if header.format != FORMAT {
        return Err(err(
            n,
            format!("format {:?} is not {FORMAT:?}", header.format),
        ));
    }
    if header.version != VERSION {
        return Err(err(
            n,
            format!(
                "version {} (this rigmap reads version {VERSION})",
                header.version
            ),
        ));
    }
    let profile = Profile::from_name(&header.profile)
        .ok_or_else(|| err(n, format!("unknown profile {:?}", header.profile)))?;
    let expected: Vec<&str> = profile.skeleton().joints.iter().map(|j| j.name).collect();
    if header.joints != expected {
        return Err(err(
            n,
            format!(
                "joints {:?} are not the {profile} joints in order",
                header.joints
            ),
        ));
    }
    Ok((profile, header))
}

/// The profile of the recording at `path`, from its header alone.
pub fn profile_of(path: &Path) -> Result<Profile, TakeError> {
    use std::io::BufRead;
    let file = std::fs::File::open(path).map_err(|source| TakeError::Io {
        path: path.into(),
        source,
    })?;
    for (n, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|source| TakeError::Io {
            path: path.into(),
            source,
        })?;
        if !line.trim().is_empty() {
            return check_header(&line, n, path).map(|(p, _)| p);
        }
    }
    Err(TakeError::Invalid {
        path: path.into(),
        message: "empty: no header".into(),
    })
}

pub fn parse(text: &str, path: &Path) -> Result<Recording, TakeError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let err = |line: usize, message: String| TakeError::Parse {
        path: path.into(),
        line: line + 1,
        message,
    };
    let (n, first) = lines.next().ok_or_else(|| TakeError::Invalid {
        path: path.into(),
        message: "empty: no header".into(),
    })?;
    let (profile, header) = check_header(first, n, path)?;
    let expected = &profile.skeleton().joints;
    let mut entries = Vec::new();
    for (n, text) in lines {
        let line: Line = serde_json::from_str(text).map_err(|e| err(n, e.to_string()))?;
        if !line.t.is_finite() {
            return Err(err(n, format!("t = {}: not a time", line.t)));
        }
        let event = match (line.event.as_deref(), line.joints) {
            (None, Some(joints)) => {
                if joints.len() != expected.len() {
                    return Err(err(
                        n,
                        format!(
                            "{} joints, the profile has {}",
                            joints.len(),
                            expected.len()
                        ),
                    ));
                }
                let mut f = SkeletonFrame::empty(profile, line.t, line.user.unwrap_or(0));
                for (k, (x, y, z, c)) in joints.into_iter().enumerate() {
                    f.joints[k] = JointSample {
                        position: Point3::new(x, y, z),
                        orientation: None,
                        confidence: c,
                    };
                }
                if let Some(o) = line.orientations {
                    if o.len() != expected.len() {
                        return Err(err(
                            n,
                            format!(
                                "{} orientations, the profile has {} joints",
                                o.len(),
                                expected.len()
                            ),
                        ));
                    }
                    for (k, q) in o.into_iter().enumerate() {
                        f.joints[k].orientation = q.map(|[w, x, y, z]| {
                            UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z))
                        });
                    }
                }
                Event::Frame(f)
            }
            (Some("user-found"), None) => Event::UserFound(
                line.user
                    .ok_or_else(|| err(n, "user-found without a user".into()))?,
            ),
            (Some("user-lost"), None) => Event::UserLost(
                line.user
                    .ok_or_else(|| err(n, "user-lost without a user".into()))?,
            ),
            (Some("user-out-of-view"), None) => Event::UserOutOfView(
                line.user
                    .ok_or_else(|| err(n, "user-out-of-view without a user".into()))?,
            ),
            (Some("user-in-view"), None) => Event::UserInView(
                line.user
                    .ok_or_else(|| err(n, "user-in-view without a user".into()))?,
            ),
            (Some("device-lost"), None) => Event::DeviceLost(line.detail.unwrap_or_default()),
            (Some(other), _) => return Err(err(n, format!("unknown event {other:?}"))),
            (None, None) => {
                return Err(err(
                    n,
                    "a line is either a frame (joints) or an event".into(),
                ));
            }
        };
        entries.push((line.t, event));
    }
    Ok(Recording {
        profile,
        entries,
        source: header.source,
        path: path.into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_exactly() {
        let mut f = SkeletonFrame::rest(Profile::Nite);
        f.time_s = 1.0 / 3.0;
        f.user = 7;
        f.joints[2].position.x = 0.1 + 0.2; // not a short decimal
        f.joints[3].confidence = 0.37;
        f.joints[4].orientation = Some(UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3));
        let mut buf = Vec::new();
        let mut w = Writer::new(&mut buf, Profile::Nite, "test").unwrap();
        w.write(0.0, &Event::UserFound(7)).unwrap();
        w.write(0.0, &Event::Frame(f.clone())).unwrap();
        w.write(2.0, &Event::UserLost(7)).unwrap();
        w.write(3.0, &Event::DeviceLost("unplugged".into()))
            .unwrap();
        w.write(4.0, &Event::UserOutOfView(8)).unwrap();
        w.write(4.5, &Event::UserInView(8)).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let r = parse(&text, Path::new("r.jsonl")).unwrap();
        assert_eq!(r.profile, Profile::Nite);
        assert_eq!(r.entries.len(), 6);
        assert_eq!(r.entries[1].1, Event::Frame(f));
        assert_eq!(r.entries[2], (2.0, Event::UserLost(7)));
        assert_eq!(r.entries[3].1, Event::DeviceLost("unplugged".into()));
        assert_eq!(r.entries[4], (4.0, Event::UserOutOfView(8)));
        assert_eq!(r.entries[5], (4.5, Event::UserInView(8)));
    }

    #[test]
    fn errors_name_the_line() {
        let header = "{\"format\": \"rigmap-skeleton\", \"version\": 2, \"profile\": \"nite\", \"joints\": []}";
        let err = parse(header, Path::new("r.jsonl")).unwrap_err().to_string();
        assert_eq!(err, "r.jsonl:1: version 2 (this rigmap reads version 1)");
        let mut buf = Vec::new();
        Writer::new(&mut buf, Profile::Nite, "t").unwrap();
        let text = String::from_utf8(buf).unwrap()
            + "{\"t\": 0.1, \"user\": 1, \"joints\": [[0, 0, 0, 1]]}\n";
        let err = parse(&text, Path::new("r.jsonl")).unwrap_err().to_string();
        assert_eq!(err, "r.jsonl:2: 1 joints, the profile has 15");
        let err = parse("nonsense", Path::new("r.jsonl"))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("r.jsonl:1: not a rigmap recording header"),
            "{err}"
        );
    }
}
