//! `[[output.osc]]` and `[[output.servo]]`: as written, then validated into
//! [`OutputSettings`].
//!
//! Errors name the output and channel by position, the key and the value:
//! `rigmap.toml:42: output.servo[0].channel[3].limits_us = [2400, 900]: min must be below max`.

use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;
use std::time::Duration;

use serde::Deserialize;
use toml::Spanned;

use super::{Check, ConfigError};
use crate::armature::Armature;
use crate::output::OutputSettings;
use crate::output::osc::{OscOutputSettings, Param, Rotations, TrackingLost};
use crate::output::servo::channel::{ChannelSpec, Limits};
use crate::output::servo::port::{AtExit, PortSettings, PortSpec};
use crate::output::servo::protocol::{Controller, MaestroModel};
use crate::output::servo::{SAFE_SPEED_DEG_S, ServoSettings};
use crate::retarget::Axis;

/// `[output]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    #[serde(default)]
    pub osc: Vec<RawOsc>,
    #[serde(default)]
    pub servo: Vec<RawServo>,
}

/// `[[output.osc]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOsc {
    pub destinations: Option<Spanned<Vec<String>>>,
    pub rate_hz: Option<Spanned<f64>>,
    pub tracking_lost: Option<Spanned<String>>,
    pub rest_speed_deg_s: Option<Spanned<f64>>,
    pub address: Option<Spanned<String>>,
    pub rotation: Option<Spanned<String>>,
    pub bones: Option<Spanned<Vec<String>>>,
    pub passthrough: Option<Spanned<bool>>,
    pub passthrough_coordinates: Option<Spanned<String>>,
    pub max_packet_bytes: Option<Spanned<i64>>,
    #[serde(default)]
    pub param: Vec<RawParam>,
}

/// `[[output.osc.param]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawParam {
    pub address: Spanned<String>,
    pub bone: Spanned<String>,
    pub axis: Option<Spanned<String>>,
    pub angle_deg: Option<Spanned<[f64; 2]>>,
    pub range: Option<Spanned<[f64; 2]>>,
}

/// `[[output.servo]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawServo {
    pub name: Option<String>,
    pub controller: Spanned<String>,
    pub model: Option<Spanned<String>>,
    pub device: Option<Spanned<i64>>,
    pub port: Option<Spanned<String>>,
    pub usb: Option<Spanned<String>>,
    pub serial: Option<Spanned<String>>,
    pub interface: Option<Spanned<i64>>,
    pub baud: Option<Spanned<i64>>,
    pub rate_hz: Option<Spanned<f64>>,
    pub keepalive_ms: Option<Spanned<f64>>,
    pub errors_every_ms: Option<Spanned<f64>>,
    pub at_exit: Option<Spanned<String>>,
    pub safe_speed_deg_s: Option<Spanned<f64>>,
    pub handshake_ms: Option<Spanned<f64>>,
    #[serde(default)]
    pub channel: Vec<RawChannel>,
}

/// `[[output.servo.channel]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawChannel {
    pub channel: Spanned<i64>,
    pub bone: Spanned<String>,
    pub axis: Option<Spanned<String>>,
    pub angle_deg: Option<Spanned<[f64; 2]>>,
    pub pulse_us: Option<Spanned<[f64; 2]>>,
    pub neutral_us: Option<Spanned<f64>>,
    pub invert: Option<bool>,
    pub trim_us: Option<Spanned<f64>>,
    pub limits_us: Option<Spanned<[f64; 2]>>,
    pub speed_deg_s: Option<Spanned<Limit>>,
    pub accel_deg_s2: Option<Spanned<Limit>>,
    /// `"angle"` (the default) or `"kinetic"`: `angle_deg` is the performer's own range,
    /// learned by `rigmap range --write`.
    pub range: Option<Spanned<String>>,
}

/// A speed or acceleration limit as written: a number, or `"unlimited"`.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum Limit {
    Number(f64),
    Word(String),
}

/// The defaults a channel's ranges take: ±90° onto 1000–2000 µs, the range every hobby servo
/// takes without reaching a stop.
pub const DEFAULT_ANGLE_DEG: [f64; 2] = [-90.0, 90.0];
pub const DEFAULT_PULSE_US: [f64; 2] = [1000.0, 2000.0];

fn pair(v: [f64; 2]) -> String {
    format!("[{}, {}]", v[0], v[1])
}

/// A number within `lo..=hi`, or the error naming it.
/// A channel's speed when the config names none, °/s. A hobby servo turns about 60° in 0.1 s
/// (600 °/s) at no load; a third of that leaves a loaded puppet's servo room to follow, and
/// still tracks a performer's quick gestures (an arm raised in half a second).
pub const DEFAULT_SPEED_DEG_S: f64 = 180.0;

/// A channel's acceleration when the config names none, °/s²: full default speed in a quarter of
/// a second, so no start or stop is a blow to the gears.
pub const DEFAULT_ACCEL_DEG_S2: f64 = 720.0;

/// `speed_deg_s` / `accel_deg_s2`: a number between 1 and `hi`, or `"unlimited"` (written out:
/// never the default), or `default` when not given.
fn limit(
    v: &Option<Spanned<Limit>>,
    default: Option<f64>,
    key: &str,
    hi: f64,
    check: &Check<'_>,
) -> Result<Option<f64>, ConfigError> {
    let Some(v) = v else {
        return Ok(default);
    };
    match v.get_ref() {
        Limit::Number(x) if x.is_finite() && (1.0..=hi).contains(x) => Ok(Some(*x)),
        Limit::Word(w) if w == "unlimited" => Ok(None),
        Limit::Number(x) => Err(check.invalid(
            v.span(),
            key,
            x.to_string(),
            format!("must be between 1 and {hi}, or \"unlimited\""),
        )),
        Limit::Word(w) => Err(check.invalid(
            v.span(),
            key,
            format!("{w:?}"),
            format!("expected a number between 1 and {hi}, or \"unlimited\""),
        )),
    }
}

fn axis(v: &Option<Spanned<String>>, key: &str, check: &Check<'_>) -> Result<Axis, ConfigError> {
    match v {
        None => Ok(Axis::X),
        Some(a) => Axis::from_name(a.get_ref()).ok_or_else(|| {
            check.invalid(
                a.span(),
                key,
                format!("{:?}", a.get_ref()),
                "expected \"x\", \"y\", \"z\" or \"twist\"".into(),
            )
        }),
    }
}

fn angle_range(
    v: &Option<Spanned<[f64; 2]>>,
    key: &str,
    check: &Check<'_>,
) -> Result<[f64; 2], ConfigError> {
    let Some(v) = v else {
        return Ok(DEFAULT_ANGLE_DEG);
    };
    let a = *v.get_ref();
    if !(a[0].is_finite() && a[1].is_finite())
        || a[0] == a[1]
        || a[0].abs() > 360.0
        || a[1].abs() > 360.0
    {
        return Err(check.invalid(
            v.span(),
            key,
            pair(a),
            "two different angles within ±360".into(),
        ));
    }
    Ok(a)
}

pub fn outputs(
    raw: &RawOutput,
    armature: &Armature,
    check: &Check<'_>,
) -> Result<Vec<OutputSettings>, ConfigError> {
    let mut out = Vec::new();
    for (k, o) in raw.osc.iter().enumerate() {
        out.push(OutputSettings::Osc(osc(
            o,
            &format!("output.osc[{k}]"),
            armature,
            check,
        )?));
    }
    for (k, s) in raw.servo.iter().enumerate() {
        out.push(OutputSettings::Servo(servo(s, k, armature, check)?));
    }
    Ok(out)
}

fn osc(
    raw: &RawOsc,
    at: &str,
    armature: &Armature,
    check: &Check<'_>,
) -> Result<OscOutputSettings, ConfigError> {
    let mut s = OscOutputSettings::default();
    if let Some(d) = &raw.destinations {
        let mut destinations = Vec::new();
        for text in d.get_ref() {
            let addr: Option<SocketAddr> = text.to_socket_addrs().ok().and_then(|mut a| a.next());
            let addr = addr.ok_or_else(|| {
                check.invalid(
                    d.span(),
                    &format!("{at}.destinations"),
                    format!("{text:?}"),
                    "expected host:port, such as \"127.0.0.1:9000\" or \"192.168.1.255:7000\""
                        .into(),
                )
            })?;
            destinations.push(addr);
        }
        if destinations.is_empty() || destinations.len() > 16 {
            return Err(check.invalid(
                d.span(),
                &format!("{at}.destinations"),
                format!("{} addresses", destinations.len()),
                "give 1 to 16".into(),
            ));
        }
        s.destinations = destinations;
    }
    if let Some(r) = &raw.rate_hz {
        // 0: every frame, however fast it comes (written out, never the default).
        s.rate_hz = Some(if *r.get_ref() == 0.0 {
            f64::INFINITY
        } else {
            check.within(r, &format!("{at}.rate_hz"), 1.0..=1000.0)?
        });
    }
    if let Some(t) = &raw.tracking_lost {
        s.tracking_lost = match t.get_ref().as_str() {
            "rest" => TrackingLost::Rest,
            "hold" => TrackingLost::Hold,
            "last" => TrackingLost::Last,
            other => {
                return Err(check.invalid(
                    t.span(),
                    &format!("{at}.tracking_lost"),
                    format!("{other:?}"),
                    "expected \"rest\" (hold, then ease to the rest pose), \"hold\" or \"last\""
                        .into(),
                ));
            }
        };
    }
    if let Some(r) = &raw.rest_speed_deg_s {
        s.rest_speed_deg_s = check.within(r, &format!("{at}.rest_speed_deg_s"), 1.0..=3600.0)?;
    }
    if let Some(r) = &raw.rotation {
        s.rotations = match r.get_ref().as_str() {
            "quaternion" => Rotations {
                quaternion: true,
                euler: false,
            },
            "euler" => Rotations {
                quaternion: false,
                euler: true,
            },
            "both" => Rotations {
                quaternion: true,
                euler: true,
            },
            "none" => Rotations {
                quaternion: false,
                euler: false,
            },
            other => {
                return Err(check.invalid(
                    r.span(),
                    &format!("{at}.rotation"),
                    format!("{other:?}"),
                    "expected \"quaternion\", \"euler\", \"both\" or \"none\"".into(),
                ));
            }
        };
    }
    if let Some(a) = &raw.address {
        s.address = a.get_ref().clone();
    }
    let address_span = raw
        .address
        .as_ref()
        .map(|a| a.span())
        .or(raw.rotation.as_ref().map(|r| r.span()))
        .unwrap_or(0..0);
    let address_error = |why: &str| {
        check.invalid(
            address_span.clone(),
            &format!("{at}.address"),
            format!("{:?}", s.address),
            why.into(),
        )
    };
    if !s.address.starts_with('/') {
        return Err(address_error("an OSC address starts with /"));
    }
    if s.rotations.quaternion && s.rotations.euler && !s.address.contains("{kind}") {
        return Err(address_error(
            "sending both rotations needs {kind} in the address, to tell them apart",
        ));
    }
    if let Some(b) = &raw.bones {
        let mut bones = Vec::new();
        for name in b.get_ref() {
            let i = check.armature_bone(armature, name, b.span(), &format!("{at}.bones"))?;
            bones.push(i);
        }
        s.bones = Some(bones);
    }
    let several = s.bones.as_ref().is_none_or(|b| b.len() > 1);
    if (s.rotations.quaternion || s.rotations.euler) && several && !s.address.contains("{bone}") {
        return Err(address_error("with several bones the address needs {bone}"));
    }
    if raw.passthrough.as_ref().is_some_and(|p| *p.get_ref()) {
        let key = format!("{at}.passthrough_coordinates");
        s.passthrough = Some(
            super::source::coordinates(raw.passthrough_coordinates.as_ref(), &key, check)?
                .unwrap_or_default(),
        );
    }
    if let Some(m) = &raw.max_packet_bytes {
        let v = *m.get_ref();
        if !(512..=65507).contains(&v) {
            return Err(check.invalid(
                m.span(),
                &format!("{at}.max_packet_bytes"),
                v.to_string(),
                "must be between 512 and 65507".into(),
            ));
        }
        s.max_packet_bytes = v as usize;
    }
    for (k, p) in raw.param.iter().enumerate() {
        let key = |name: &str| format!("{at}.param[{k}].{name}");
        if !p.address.get_ref().starts_with('/') {
            return Err(check.invalid(
                p.address.span(),
                &key("address"),
                format!("{:?}", p.address.get_ref()),
                "an OSC address starts with /".into(),
            ));
        }
        let range = match &p.range {
            None => [0.0, 1.0],
            Some(r) => {
                let v = *r.get_ref();
                if !(v[0].is_finite() && v[1].is_finite()) {
                    return Err(check.invalid(
                        r.span(),
                        &key("range"),
                        pair(v),
                        "must be numbers".into(),
                    ));
                }
                v
            }
        };
        s.params.push(Param {
            address: p.address.get_ref().clone(),
            bone: check.armature_bone(armature, p.bone.get_ref(), p.bone.span(), &key("bone"))?,
            axis: axis(&p.axis, &key("axis"), check)?,
            angle_deg: angle_range(&p.angle_deg, &key("angle_deg"), check)?,
            range,
        });
    }
    Ok(s)
}

fn servo(
    raw: &RawServo,
    k: usize,
    armature: &Armature,
    check: &Check<'_>,
) -> Result<ServoSettings, ConfigError> {
    let at = format!("output.servo[{k}]");
    let key = |name: &str| format!("{at}.{name}");
    let c = &raw.controller;
    let controller = match c.get_ref().as_str() {
        "maestro" => {
            let model = match &raw.model {
                None => MaestroModel::Micro6,
                Some(m) => MaestroModel::from_name(m.get_ref()).ok_or_else(|| {
                    check.invalid(
                        m.span(),
                        &key("model"),
                        format!("{:?}", m.get_ref()),
                        "expected \"micro-maestro-6\", \"mini-maestro-12\", \"mini-maestro-18\" or \"mini-maestro-24\"".into(),
                    )
                })?,
            };
            let device = match &raw.device {
                None => None,
                Some(d) if (0..=127).contains(d.get_ref()) => Some(*d.get_ref() as u8),
                Some(d) => {
                    return Err(check.invalid(
                        d.span(),
                        &key("device"),
                        d.get_ref().to_string(),
                        "a Pololu device number is 0 to 127".into(),
                    ));
                }
            };
            Controller::Maestro { model, device }
        }
        "ssc32" => Controller::Ssc32,
        "firmata" => Controller::Firmata,
        other => {
            return Err(check.invalid(
                c.span(),
                &key("controller"),
                format!("{other:?}"),
                "expected \"maestro\", \"ssc32\" or \"firmata\"".into(),
            ));
        }
    };
    if !matches!(controller, Controller::Maestro { .. }) {
        for (name, span) in [
            ("model", raw.model.as_ref().map(|m| m.span())),
            ("device", raw.device.as_ref().map(|d| d.span())),
        ] {
            if let Some(span) = span {
                return Err(check.invalid(
                    span,
                    &key(name),
                    "…".into(),
                    format!("is a Maestro setting; this is {}", controller.name()),
                ));
            }
        }
    }
    let port = match (&raw.port, &raw.usb) {
        (Some(p), None) => PortSpec::Path(PathBuf::from(p.get_ref())),
        (None, Some(u)) => {
            let ids = u.get_ref().split_once(':').and_then(|(v, p)| {
                Some((
                    u16::from_str_radix(v, 16).ok()?,
                    u16::from_str_radix(p, 16).ok()?,
                ))
            });
            let Some((vendor, product)) = ids else {
                return Err(check.invalid(
                    u.span(),
                    &key("usb"),
                    format!("{:?}", u.get_ref()),
                    "expected vendor:product in hex, such as \"1ffb:0089\"".into(),
                ));
            };
            let interface = match &raw.interface {
                None => None,
                Some(i) if (0..=255).contains(i.get_ref()) => Some(*i.get_ref() as u8),
                Some(i) => {
                    return Err(check.invalid(
                        i.span(),
                        &key("interface"),
                        i.get_ref().to_string(),
                        "a USB interface number is 0 to 255".into(),
                    ));
                }
            };
            PortSpec::Usb {
                vendor,
                product,
                serial: raw.serial.as_ref().map(|s| s.get_ref().clone()),
                interface,
            }
        }
        (Some(p), Some(_)) => {
            return Err(check.invalid(
                p.span(),
                &key("port"),
                format!("{:?}", p.get_ref()),
                "give the port either as a path (port) or by USB id (usb), not both".into(),
            ));
        }
        (None, None) => {
            return Err(check.invalid(
                c.span(),
                &key("port"),
                "(missing)".into(),
                "a servo controller needs port = \"/dev/ttyACM0\" (or /dev/serial/by-id/...) or usb = \"vendor:product\"".into(),
            ));
        }
    };
    if let (PortSpec::Path(_), Some(s)) = (
        &port,
        raw.serial
            .as_ref()
            .map(|s| s.span())
            .or(raw.interface.as_ref().map(|i| i.span())),
    ) {
        return Err(check.invalid(
            s,
            &key("serial"),
            "…".into(),
            "serial and interface go with usb, not with a port path".into(),
        ));
    }
    let baud = match &raw.baud {
        None => controller.default_baud(),
        Some(b) if (300..=4_000_000).contains(b.get_ref()) => *b.get_ref() as u32,
        Some(b) => {
            return Err(check.invalid(
                b.span(),
                &key("baud"),
                b.get_ref().to_string(),
                "must be between 300 and 4000000".into(),
            ));
        }
    };
    let rate_hz = raw
        .rate_hz
        .as_ref()
        .map(|r| check.within(r, &key("rate_hz"), 1.0..=500.0))
        .transpose()?
        .unwrap_or(50.0);
    let keepalive_ms = raw
        .keepalive_ms
        .as_ref()
        .map(|r| check.within(r, &key("keepalive_ms"), 10.0..=60_000.0))
        .transpose()?
        .unwrap_or(1000.0);
    let errors_every = match &raw.errors_every_ms {
        _ if !matches!(controller, Controller::Maestro { .. }) => {
            if let Some(e) = &raw.errors_every_ms {
                return Err(check.invalid(
                    e.span(),
                    &key("errors_every_ms"),
                    "…".into(),
                    "only a Maestro reports errors".into(),
                ));
            }
            None
        }
        None => Some(Duration::from_secs(1)),
        Some(e) => match check.within(e, &key("errors_every_ms"), 0.0..=600_000.0)? {
            0.0 => None,
            ms => Some(Duration::from_secs_f64(ms / 1000.0)),
        },
    };
    let at_exit = match &raw.at_exit {
        None => AtExit::Off,
        Some(a) => match (a.get_ref().as_str(), controller) {
            ("off", _) => AtExit::Off,
            ("hold", _) => AtExit::Hold,
            ("home", Controller::Maestro { .. }) => AtExit::Home,
            ("home", _) => {
                return Err(check.invalid(
                    a.span(),
                    &key("at_exit"),
                    "\"home\"".into(),
                    "only a Maestro has a home".into(),
                ));
            }
            (other, _) => {
                return Err(check.invalid(
                    a.span(),
                    &key("at_exit"),
                    format!("{other:?}"),
                    "expected \"off\", \"home\" or \"hold\"".into(),
                ));
            }
        },
    };
    let safe_speed_deg_s = raw
        .safe_speed_deg_s
        .as_ref()
        .map(|r| check.within(r, &key("safe_speed_deg_s"), 1.0..=360.0))
        .transpose()?
        .unwrap_or(SAFE_SPEED_DEG_S);
    let handshake_ms = raw
        .handshake_ms
        .as_ref()
        .map(|r| check.within(r, &key("handshake_ms"), 100.0..=60_000.0))
        .transpose()?
        .unwrap_or(5000.0);

    let (min_us, max_us) = controller.pulse_range_us();
    let mut channels: Vec<ChannelSpec> = Vec::new();
    for (j, ch) in raw.channel.iter().enumerate() {
        let key = |name: &str| format!("{at}.channel[{j}].{name}");
        let n = *ch.channel.get_ref();
        if !(0..i64::from(controller.channels())).contains(&n) {
            return Err(check.invalid(
                ch.channel.span(),
                &key("channel"),
                n.to_string(),
                format!(
                    "{} has channels 0 to {}",
                    controller.name(),
                    controller.channels() - 1
                ),
            ));
        }
        if channels.iter().any(|c| i64::from(c.channel) == n) {
            return Err(check.invalid(
                ch.channel.span(),
                &key("channel"),
                n.to_string(),
                "is given twice".into(),
            ));
        }
        let pulse_us = match &ch.pulse_us {
            None => DEFAULT_PULSE_US,
            Some(p) => {
                let v = *p.get_ref();
                if !(v[0].is_finite() && v[1].is_finite())
                    || v[0] == v[1]
                    || v.iter().any(|x| !(min_us..=max_us).contains(x))
                {
                    return Err(check.invalid(
                        p.span(),
                        &key("pulse_us"),
                        pair(v),
                        format!("two different pulses within {min_us} to {max_us} µs"),
                    ));
                }
                v
            }
        };
        let limits = match &ch.limits_us {
            None => Limits::new(pulse_us[0].min(pulse_us[1]), pulse_us[0].max(pulse_us[1]))
                .map_err(|e| {
                    check.invalid(
                        ch.channel.span(),
                        &key("limits_us"),
                        pair(pulse_us),
                        e.to_string(),
                    )
                })?,
            Some(l) => {
                let v = *l.get_ref();
                if v[0] < v[1] && (v[0] < min_us || v[1] > max_us) {
                    return Err(check.invalid(
                        l.span(),
                        &key("limits_us"),
                        pair(v),
                        format!("{} takes {min_us} to {max_us} µs", controller.name()),
                    ));
                }
                Limits::new(v[0], v[1])
                    .map_err(|e| check.invalid(l.span(), &key("limits_us"), pair(v), e.reason()))?
            }
        };
        let trim_us = ch
            .trim_us
            .as_ref()
            .map(|t| check.within(t, &key("trim_us"), -500.0..=500.0))
            .transpose()?
            .unwrap_or(0.0);
        let kinetic = match &ch.range {
            None => false,
            Some(r) => match r.get_ref().as_str() {
                "angle" => false,
                "kinetic" => true,
                other => {
                    return Err(check.invalid(
                        r.span(),
                        &key("range"),
                        format!("{other:?}"),
                        "expected \"angle\" or \"kinetic\"".into(),
                    ));
                }
            },
        };
        let mut spec = ChannelSpec {
            channel: n as u8,
            kinetic,
            bone: check.armature_bone(armature, ch.bone.get_ref(), ch.bone.span(), &key("bone"))?,
            bone_name: ch.bone.get_ref().clone(),
            axis: axis(&ch.axis, &key("axis"), check)?,
            angle_deg: angle_range(&ch.angle_deg, &key("angle_deg"), check)?,
            pulse_us,
            invert: ch.invert.unwrap_or(false),
            trim_us,
            neutral_us: 0.0,
            limits,
            speed_deg_s: limit(
                &ch.speed_deg_s,
                Some(DEFAULT_SPEED_DEG_S),
                &key("speed_deg_s"),
                5000.0,
                check,
            )?,
            accel_deg_s2: limit(
                &ch.accel_deg_s2,
                Some(DEFAULT_ACCEL_DEG_S2),
                &key("accel_deg_s2"),
                100_000.0,
                check,
            )?,
        };
        spec.neutral_us = match &ch.neutral_us {
            None => spec.rest_us().clamp(limits.min_us(), limits.max_us()),
            Some(v) => {
                let x = *v.get_ref();
                if !(x.is_finite() && (limits.min_us()..=limits.max_us()).contains(&x)) {
                    return Err(check.invalid(
                        v.span(),
                        &key("neutral_us"),
                        x.to_string(),
                        format!(
                            "must be within limits_us [{}, {}]",
                            limits.min_us(),
                            limits.max_us()
                        ),
                    ));
                }
                x
            }
        };
        channels.push(spec);
    }
    channels.sort_by_key(|c| c.channel);
    Ok(ServoSettings {
        port: PortSettings {
            name: raw.name.clone().unwrap_or_else(|| k.to_string()),
            controller,
            port,
            baud,
            channels,
            rate_hz,
            keepalive: Duration::from_secs_f64(keepalive_ms / 1000.0),
            errors_every,
            at_exit,
            handshake_timeout: Duration::from_secs_f64(handshake_ms / 1000.0),
        },
        safe_speed_deg_s,
    })
}
