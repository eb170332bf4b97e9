//! `[source]`: as written, then validated into the source's settings; and the command line's
//! `--source`.

use std::net::SocketAddr;
use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use super::{Check, ConfigError};
use crate::depth::Driver;
use crate::protocol::osceleton::Coordinates;
use crate::skeleton::Profile;
use crate::skeleton::convert::Converter;
use crate::source::osc_in::{Follow, Format, OscSettings};
use crate::source::replay::ReplaySettings;
use crate::source::{KinectSettings, SourceSettings, Tracker};

/// `[source]` as written: `kind` and the keys of that kind.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSource {
    pub kind: Spanned<String>,
    // replay
    pub file: Option<Spanned<String>>,
    pub speed: Option<Spanned<f64>>,
    #[serde(rename = "loop")]
    pub looping: Option<Spanned<bool>>,
    // osc
    pub bind: Option<Spanned<String>>,
    pub format: Option<Spanned<String>>,
    pub coordinates: Option<Spanned<String>>,
    pub scale: Option<Spanned<f64>>,
    pub lost_after_ms: Option<Spanned<f64>>,
    pub allow: Option<Spanned<Vec<String>>>,
    // osc, kinect and a depth file's replay
    pub follow: Option<Spanned<toml::Value>>,
    pub mirror: Option<Spanned<bool>>,
    // kinect
    pub nite: Option<Spanned<String>>,
    pub driver: Option<Spanned<String>>,
    pub tracker: Option<Spanned<String>>,
    pub tracker_resolution: Option<Spanned<String>>,
    pub device: Option<Spanned<String>>,
    pub tilt_deg: Option<Spanned<f64>>,
    pub orientations: Option<Spanned<bool>>,
}

/// Parses `--source demo|osc[:FORMAT][:[HOST:]PORT]|vmc[:[HOST:]PORT]|replay:FILE|
/// kinect[:openni2|:freenect]`: `osc:0.0.0.0:7110`, `osc:nimate:7110`, `vmc:0.0.0.0:39539`.
pub fn parse_source(s: &str) -> Result<SourceSettings, String> {
    let (kind, rest) = s.split_once(':').map_or((s, None), |(k, r)| (k, Some(r)));
    match (kind, rest) {
        ("demo", None) => Ok(SourceSettings::Demo),
        ("kinect", None) => Ok(SourceSettings::Kinect(KinectSettings::default())),
        ("kinect", Some(driver)) => {
            let driver = match driver {
                "openni2" => Driver::OpenNi2,
                "freenect" => Driver::Freenect,
                other => {
                    return Err(format!(
                        "kinect:{other}: expected kinect:openni2 or kinect:freenect"
                    ));
                }
            };
            Ok(SourceSettings::Kinect(KinectSettings {
                driver,
                ..KinectSettings::default()
            }))
        }
        // From the command line a replay plays once at its own rate (`--speed`, `--loop`).
        ("replay", Some(file)) if !file.is_empty() => Ok(SourceSettings::Replay(ReplaySettings {
            file: file.into(),
            speed: 1.0,
            looping: false,
            profile: None,
            tracker: None,
            half: false,
            follow: Follow::First,
            mirror: false,
        })),
        ("osc", rest) => {
            let mut o = OscSettings::default();
            let mut rest = rest.unwrap_or("");
            let formats = [
                (
                    "osceleton",
                    Format::OsCeleton {
                        coordinates: Coordinates::Normalized,
                    },
                ),
                (
                    "nimate",
                    Format::NiMate {
                        metres_per_unit: 1.0,
                    },
                ),
                ("kinectv2", Format::KinectV2),
            ];
            let (first, after) = rest.split_once(':').unwrap_or((rest, ""));
            if let Some((_, f)) = formats.iter().find(|(n, _)| *n == first) {
                o.format = *f;
                rest = after;
            }
            o.bind = listen_address(rest, o.bind).map_err(|why| format!("{s}: {why}"))?;
            Ok(SourceSettings::Osc(o))
        }
        ("vmc", rest) => {
            let mut o = OscSettings {
                format: Format::Vmc,
                ..OscSettings::default()
            };
            o.bind.set_port(crate::protocol::vmc::DEFAULT_PORT);
            o.bind =
                listen_address(rest.unwrap_or(""), o.bind).map_err(|why| format!("{s}: {why}"))?;
            Ok(SourceSettings::Osc(o))
        }
        _ => Err(format!(
            "{s:?}: expected demo, osc[:FORMAT][:[HOST:]PORT], vmc[:[HOST:]PORT], replay:FILE, kinect or kinect:freenect"
        )),
    }
}

/// Where a network source listens, from the command line: `PORT`, `HOST:PORT`, `HOST`, or
/// nothing (the default).
fn listen_address(text: &str, default: SocketAddr) -> Result<SocketAddr, String> {
    if text.is_empty() {
        return Ok(default);
    }
    if let Ok(port) = text.parse::<u16>() {
        return Ok(SocketAddr::new(default.ip(), port));
    }
    if let Ok(a) = text.parse::<SocketAddr>() {
        return Ok(a);
    }
    if let Ok(ip) = text.trim_matches(['[', ']']).parse::<std::net::IpAddr>() {
        return Ok(SocketAddr::new(ip, default.port()));
    }
    Err(format!(
        "{text:?} is not a port or an address: expected such as 7110, 0.0.0.0:7110 or [::]:7110"
    ))
}

pub(super) fn source_settings(
    raw: &RawSource,
    base: &Path,
    check: &Check<'_>,
) -> Result<SourceSettings, ConfigError> {
    let kind = raw.kind.get_ref().as_str();
    // Keys of other kinds are mistakes worth naming.
    let allowed: &[&str] = match kind {
        "demo" => &[],
        "replay" => &[
            "file",
            "speed",
            "loop",
            "tracker",
            "tracker_resolution",
            "follow",
            "mirror",
        ],
        "osc" => &[
            "bind",
            "format",
            "coordinates",
            "scale",
            "lost_after_ms",
            "allow",
            "follow",
            "mirror",
        ],
        "vmc" => &["bind", "lost_after_ms", "allow", "mirror"],
        "kinect" => &[
            "nite",
            "driver",
            "tracker",
            "tracker_resolution",
            "device",
            "follow",
            "mirror",
            "tilt_deg",
            "orientations",
        ],
        other => {
            return Err(check.invalid(
                raw.kind.span(),
                "source.kind",
                format!("{other:?}"),
                "expected \"demo\", \"replay\", \"osc\", \"vmc\" or \"kinect\"".into(),
            ));
        }
    };
    let given: [(&str, Option<std::ops::Range<usize>>); 18] = [
        ("allow", raw.allow.as_ref().map(|v| v.span())),
        ("file", raw.file.as_ref().map(|v| v.span())),
        ("speed", raw.speed.as_ref().map(|v| v.span())),
        ("loop", raw.looping.as_ref().map(|v| v.span())),
        ("bind", raw.bind.as_ref().map(|v| v.span())),
        ("format", raw.format.as_ref().map(|v| v.span())),
        ("coordinates", raw.coordinates.as_ref().map(|v| v.span())),
        ("scale", raw.scale.as_ref().map(|v| v.span())),
        (
            "lost_after_ms",
            raw.lost_after_ms.as_ref().map(|v| v.span()),
        ),
        ("follow", raw.follow.as_ref().map(|v| v.span())),
        ("mirror", raw.mirror.as_ref().map(|v| v.span())),
        ("nite", raw.nite.as_ref().map(|v| v.span())),
        ("driver", raw.driver.as_ref().map(|v| v.span())),
        ("tracker", raw.tracker.as_ref().map(|v| v.span())),
        (
            "tracker_resolution",
            raw.tracker_resolution.as_ref().map(|v| v.span()),
        ),
        ("device", raw.device.as_ref().map(|v| v.span())),
        ("tilt_deg", raw.tilt_deg.as_ref().map(|v| v.span())),
        ("orientations", raw.orientations.as_ref().map(|v| v.span())),
    ];
    for (key, span) in &given {
        if let Some(span) = span.clone()
            && !allowed.contains(key)
        {
            return Err(check.invalid(
                span,
                &format!("source.{key}"),
                "…".into(),
                format!("is not a setting of a {kind} source"),
            ));
        }
    }
    let follow = |v: &Option<Spanned<toml::Value>>| -> Result<Follow, ConfigError> {
        match v {
            None => Ok(Follow::First),
            Some(v) => match v.get_ref() {
                toml::Value::String(s) if s == "first" => Ok(Follow::First),
                toml::Value::String(s) if s == "nearest" => Ok(Follow::Nearest),
                toml::Value::Integer(i) if (0..=i64::from(u32::MAX)).contains(i) => {
                    Ok(Follow::User(*i as u32))
                }
                other => Err(check.invalid(
                    v.span(),
                    "source.follow",
                    other.to_string(),
                    "expected \"first\", \"nearest\" or a user id".into(),
                )),
            },
        }
    };
    let half = match &raw.tracker_resolution {
        Some(r) => check.one_of(
            r,
            "source.tracker_resolution",
            &[("full", false), ("half", true)],
        )?,
        None => false,
    };
    Ok(match kind {
        "demo" => SourceSettings::Demo,
        "replay" => {
            let file = raw.file.as_ref().ok_or_else(|| {
                check.invalid(
                    raw.kind.span(),
                    "source.file",
                    "(missing)".into(),
                    "a replay needs the file to play".into(),
                )
            })?;
            let file = base.join(file.get_ref());
            // What tracks depth frames into people means nothing to a file of skeletons.
            if crate::depth::FileForm::of(&file).is_none() {
                const DEPTH_ONLY: [&str; 4] = ["tracker", "tracker_resolution", "follow", "mirror"];
                if let Some((key, Some(span))) = given
                    .iter()
                    .find(|(key, span)| DEPTH_ONLY.contains(key) && span.is_some())
                {
                    return Err(check.invalid(
                        span.clone(),
                        &format!("source.{key}"),
                        "…".into(),
                        format!(
                            "{} is not depth frames (a fakenect folder, PNGs, .rdepth, .pcd, \
                             .oni): this is for the depth files rigmap tracks",
                            file.display()
                        ),
                    ));
                }
            }
            SourceSettings::Replay(ReplaySettings {
                file,
                speed: check
                    .within_opt(&raw.speed, "source.speed", 0.0..=100.0)?
                    .unwrap_or(1.0),
                looping: raw.looping.as_ref().is_none_or(|l| *l.get_ref()),
                profile: None,
                tracker: match &raw.tracker {
                    Some(t) => Some(check.one_of(
                        t,
                        "source.tracker",
                        &[
                            ("rigmap", Tracker::Rigmap),
                            ("extrema", Tracker::Extrema),
                            ("baseline", Tracker::Baseline),
                        ],
                    )?),
                    None => None,
                },
                half,
                follow: follow(&raw.follow)?,
                mirror: raw.mirror.as_ref().is_some_and(|m| *m.get_ref()),
            })
        }
        "osc" | "vmc" => {
            let mut o = OscSettings::default();
            if kind == "vmc" {
                o.bind.set_port(crate::protocol::vmc::DEFAULT_PORT);
            }
            if let Some(b) = &raw.bind {
                o.bind = b.get_ref().parse().map_err(|_| {
                    check.invalid(
                        b.span(),
                        "source.bind",
                        format!("{:?}", b.get_ref()),
                        "expected an address and port such as \"0.0.0.0:7110\"".into(),
                    )
                })?;
            }
            let coordinates = coordinates(raw.coordinates.as_ref(), "source.coordinates", check)?
                .unwrap_or_default();
            let scale = check
                .within_opt(&raw.scale, "source.scale", 1e-6..=1e6)?
                .unwrap_or(1.0);
            o.format = match raw
                .format
                .as_ref()
                .map(|f| (f.get_ref().as_str(), f.span()))
            {
                _ if kind == "vmc" => Format::Vmc,
                None | Some(("osceleton", _)) => Format::OsCeleton { coordinates },
                Some(("nimate", _)) => Format::NiMate {
                    metres_per_unit: scale,
                },
                Some(("kinectv2", _)) => Format::KinectV2,
                Some((other, span)) => {
                    return Err(check.invalid(
                        span,
                        "source.format",
                        format!("{other:?}"),
                        "expected \"osceleton\", \"nimate\" or \"kinectv2\"".into(),
                    ));
                }
            };
            o.follow = follow(&raw.follow)?;
            o.mirror = raw.mirror.as_ref().is_some_and(|m| *m.get_ref());
            if let Some(ms) =
                check.within_opt(&raw.lost_after_ms, "source.lost_after_ms", 1.0..=600_000.0)?
            {
                o.lost_after_s = ms / 1000.0;
            }
            if let Some(a) = &raw.allow {
                o.allow = Some(crate::allow::Allow::parse(a.get_ref()).map_err(
                    |crate::allow::NotAnAddress(bad)| {
                        check.invalid(
                        a.span(),
                        "source.allow",
                        format!("{bad:?}"),
                        "expected hosts or networks, such as [\"192.168.1.20\", \"10.0.0.0/24\"]"
                            .into(),
                    )
                    },
                )?);
            }
            SourceSettings::Osc(o)
        }
        _ => {
            let mut k = KinectSettings::default();
            if let Some(n) = &raw.nite {
                k.nite = base.join(n.get_ref());
            }
            if let Some(d) = &raw.driver {
                k.driver = check.one_of(
                    d,
                    "source.driver",
                    &[("openni2", Driver::OpenNi2), ("freenect", Driver::Freenect)],
                )?;
            }
            if let Some(t) = &raw.tracker {
                k.tracker = Some(check.one_of(
                    t,
                    "source.tracker",
                    &[
                        ("rigmap", Tracker::Rigmap),
                        ("nite", Tracker::Nite),
                        ("extrema", Tracker::Extrema),
                        ("baseline", Tracker::Baseline),
                    ],
                )?);
            } else if raw.nite.is_some() && k.driver == Driver::OpenNi2 {
                // A config that says where NiTE2 is means NiTE2.
                k.tracker = Some(Tracker::Nite);
            }
            k.device = raw.device.as_ref().map(|d| d.get_ref().clone());
            if let (Driver::Freenect, Some(d)) = (k.driver, &raw.device)
                && d.get_ref().parse::<u32>().is_err()
            {
                return Err(check.invalid(
                    d.span(),
                    "source.device",
                    format!("{:?}", d.get_ref()),
                    "libfreenect numbers its Kinects: expected \"0\" for the first".into(),
                ));
            }
            if let (Driver::Freenect, Some(Tracker::Nite), Some(t)) =
                (k.driver, k.tracker, &raw.tracker)
            {
                return Err(check.invalid(
                    t.span(),
                    "source.tracker",
                    "\"nite\"".into(),
                    "NiTE2 tracks only OpenNI2 devices: use driver = \"openni2\" with NiTE2".into(),
                ));
            }
            k.follow = follow(&raw.follow)?;
            k.mirror = raw.mirror.as_ref().is_some_and(|m| *m.get_ref());
            k.tilt_deg = check.within_opt(&raw.tilt_deg, "source.tilt_deg", -31.0..=31.0)?;
            k.orientations = raw.orientations.as_ref().is_some_and(|o| *o.get_ref());
            if let (None, Some(r)) = (k.own_tracker(), &raw.tracker_resolution) {
                return Err(check.invalid(
                    r.span(),
                    "source.tracker_resolution",
                    format!("{:?}", r.get_ref()),
                    "NiTE2 tracks at the sensor's resolution: this is for rigmap's trackers".into(),
                ));
            }
            k.half = half;
            SourceSettings::Kinect(k)
        }
    })
}

/// Builds the error for a bad value: (span, key, value, reason).
/// OSCeleton's coordinates as a config writes them (`key` names them in the error).
pub(super) fn coordinates(
    raw: Option<&Spanned<String>>,
    key: &str,
    check: &Check<'_>,
) -> Result<Option<Coordinates>, ConfigError> {
    raw.map(|c| {
        Coordinates::from_name(c.get_ref()).ok_or_else(|| {
            check.invalid(
                c.span(),
                key,
                format!("{:?}", c.get_ref()),
                Coordinates::EXPECTED.into(),
            )
        })
    })
    .transpose()
}

/// A replay whose file has `from` frames can be played as `to` frames.
pub(super) fn plays_as(performer: &SourceSettings, from: Profile, to: Profile) -> bool {
    matches!(performer, SourceSettings::Replay(_)) && Converter::new(from, to).is_some()
}
