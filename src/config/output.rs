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
use crate::output::dmx::{DmxChannel, DmxSettings, Protocol};
use crate::output::osc::{OscOutputSettings, Param, Rotations, TrackingLost};
use crate::output::servo::channel::{ChannelSpec, Limits};
use crate::output::servo::port::{AtExit, PortSettings, PortSpec};
use crate::output::servo::protocol::{Controller, MaestroModel};
use crate::output::servo::{SAFE_SPEED_DEG_S, ServoSettings};
use crate::output::vmc::{Humanoid, VmcOutputSettings};
use crate::protocol;
use crate::protocol::dmx::SacnSource;
use crate::retarget::Axis;

/// `[output]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    #[serde(default)]
    pub osc: Vec<RawOsc>,
    #[serde(default)]
    pub servo: Vec<RawServo>,
    #[serde(default)]
    pub vmc: Vec<RawVmc>,
    #[serde(default)]
    pub dmx: Vec<RawDmx>,
}

/// `[[output.vmc]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawVmc {
    pub target: Option<Spanned<String>>,
    pub rate_hz: Option<Spanned<f64>>,
    pub humanoid: Option<Spanned<String>>,
    pub root_position: Option<bool>,
    pub tracking_lost: Option<Spanned<String>>,
    pub rest_speed_deg_s: Option<Spanned<f64>>,
    /// `[output.vmc.bones]`: armature bone = Unity bone name.
    pub bones: Option<Spanned<std::collections::BTreeMap<String, Spanned<String>>>>,
}

/// `[[output.dmx]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDmx {
    pub name: Option<String>,
    pub protocol: Spanned<String>,
    pub target: Option<Spanned<String>>,
    pub broadcast: Option<bool>,
    pub universe: Option<Spanned<i64>>,
    pub rate_hz: Option<Spanned<f64>>,
    pub priority: Option<Spanned<i64>>,
    pub source_name: Option<Spanned<String>>,
    pub safe_speed_deg_s: Option<Spanned<f64>>,
    #[serde(default)]
    pub channel: Vec<RawDmxChannel>,
}

/// `[[output.dmx.channel]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDmxChannel {
    pub channel: Spanned<i64>,
    pub bone: Spanned<String>,
    pub axis: Option<Spanned<String>>,
    pub resolution: Option<Spanned<i64>>,
    pub angle_deg: Option<Spanned<[f64; 2]>>,
    pub value: Option<Spanned<[f64; 2]>>,
    pub neutral: Option<Spanned<f64>>,
    pub invert: Option<bool>,
    pub trim: Option<Spanned<f64>>,
    pub limits: Option<Spanned<[f64; 2]>>,
    pub speed_deg_s: Option<Spanned<Limit>>,
    pub accel_deg_s2: Option<Spanned<Limit>>,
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
    for (k, v) in raw.vmc.iter().enumerate() {
        out.push(OutputSettings::Vmc(vmc(v, k, armature, check)?));
    }
    for (k, d) in raw.dmx.iter().enumerate() {
        out.push(OutputSettings::Dmx(dmx(d, k, armature, check)?));
    }
    Ok(out)
}

/// `HOST[:PORT]` (an IPv6 address in brackets when it has a port), `port` when none is given.
fn host_port(text: &str, port: u16) -> Option<SocketAddr> {
    if let Ok(a) = text.parse::<SocketAddr>() {
        return Some(a);
    }
    if let Ok(ip) = text.parse::<std::net::IpAddr>() {
        return Some(SocketAddr::new(ip, port));
    }
    let with_port = if text.contains(':') {
        text.to_string()
    } else {
        format!("{text}:{port}")
    };
    with_port.to_socket_addrs().ok().and_then(|mut a| a.next())
}

fn tracking_lost(
    v: &Option<Spanned<String>>,
    key: &str,
    check: &Check<'_>,
) -> Result<TrackingLost, ConfigError> {
    let Some(t) = v else {
        return Ok(TrackingLost::Rest);
    };
    match t.get_ref().as_str() {
        "rest" => Ok(TrackingLost::Rest),
        "hold" => Ok(TrackingLost::Hold),
        "last" => Ok(TrackingLost::Last),
        other => Err(check.invalid(
            t.span(),
            key,
            format!("{other:?}"),
            "expected \"rest\" (hold, then ease to the rest pose), \"hold\" or \"last\"".into(),
        )),
    }
}

fn vmc(
    raw: &RawVmc,
    k: usize,
    armature: &Armature,
    check: &Check<'_>,
) -> Result<VmcOutputSettings, ConfigError> {
    let at = format!("output.vmc[{k}]");
    let key = |name: &str| format!("{at}.{name}");
    let mut s = VmcOutputSettings::default();
    if let Some(t) = &raw.target {
        s.target = host_port(t.get_ref(), protocol::vmc::DEFAULT_PORT).ok_or_else(|| {
            check.invalid(
                t.span(),
                &key("target"),
                format!("{:?}", t.get_ref()),
                "expected host:port, such as \"127.0.0.1:39539\" (the port defaults to 39539)"
                    .into(),
            )
        })?;
    }
    if let Some(r) = &raw.rate_hz {
        s.rate_hz = check.within(r, &key("rate_hz"), 1.0..=240.0)?;
    }
    s.root_position = raw.root_position.unwrap_or(false);
    s.tracking_lost = tracking_lost(&raw.tracking_lost, &key("tracking_lost"), check)?;
    if let Some(r) = &raw.rest_speed_deg_s {
        s.rest_speed_deg_s = check.within(r, &key("rest_speed_deg_s"), 1.0..=3600.0)?;
    }
    let humanoid = raw.humanoid.as_ref();
    match humanoid.map(|h| h.get_ref().as_str()) {
        None | Some("embedded") => {
            if let Some(b) = &raw.bones {
                return Err(check.invalid(
                    b.span(),
                    &key("bones"),
                    "…".into(),
                    "names the armature's bones: it goes with humanoid = \"armature\"".into(),
                ));
            }
        }
        Some("armature") => {
            let mut names: Vec<(usize, &'static str)> = Vec::new();
            match &raw.bones {
                Some(table) => {
                    for (bone, unity) in table.get_ref() {
                        let i = check.armature_bone(
                            armature,
                            bone,
                            unity.span(),
                            &format!("{at}.bones.{bone:?}"),
                        )?;
                        let Some(name) = protocol::vmc::BONE_NAMES
                            .iter()
                            .find(|n| **n == unity.get_ref().as_str())
                        else {
                            return Err(check.invalid(
                                unity.span(),
                                &format!("{at}.bones.{bone:?}"),
                                format!("{:?}", unity.get_ref()),
                                "not one of Unity's humanoid bones (Hips, Spine, Chest, UpperChest, Neck, Head, LeftUpperArm, LeftLowerArm, LeftHand, LeftUpperLeg, ...)".into(),
                            ));
                        };
                        if let Some((j, _)) = names.iter().find(|(_, n)| n == name) {
                            return Err(check.invalid(
                                unity.span(),
                                &format!("{at}.bones.{bone:?}"),
                                format!("{name:?}"),
                                format!("is given to {:?} already", armature.bones[*j].name),
                            ));
                        }
                        names.push((i, name));
                    }
                }
                None => {
                    for (i, b) in armature.bones.iter().enumerate() {
                        if let Some(name) = protocol::vmc::BONE_NAMES.iter().find(|n| **n == b.name)
                        {
                            names.push((i, name));
                        }
                    }
                }
            }
            if !names.iter().any(|(_, n)| *n == "Hips") {
                let span = raw
                    .bones
                    .as_ref()
                    .map(|b| b.span())
                    .or(humanoid.map(|h| h.span()))
                    .unwrap_or(0..0);
                return Err(check.invalid(
                    span,
                    &key("bones"),
                    format!("{} bones", names.len()),
                    "a humanoid needs a bone sent as \"Hips\": name the armature's bones in [output.vmc.bones] (\"pelvis\" = \"Hips\", ...), or use humanoid = \"embedded\"".into(),
                ));
            }
            // Parents first, as the armature has them.
            names.sort_by_key(|(i, _)| *i);
            s.humanoid = Humanoid::Armature(names);
        }
        Some(other) => {
            let h = humanoid.expect("matched");
            return Err(check.invalid(
                h.span(),
                &key("humanoid"),
                format!("{other:?}"),
                "expected \"embedded\" (rigmap's humanoid) or \"armature\" (the configured one)"
                    .into(),
            ));
        }
    }
    Ok(s)
}

fn dmx(
    raw: &RawDmx,
    k: usize,
    armature: &Armature,
    check: &Check<'_>,
) -> Result<DmxSettings, ConfigError> {
    let at = format!("output.dmx[{k}]");
    let key = |name: &str| format!("{at}.{name}");
    let p = &raw.protocol;
    let sacn = match p.get_ref().as_str() {
        "artnet" => false,
        "sacn" => true,
        other => {
            return Err(check.invalid(
                p.span(),
                &key("protocol"),
                format!("{other:?}"),
                "expected \"artnet\" or \"sacn\"".into(),
            ));
        }
    };
    let universe = match &raw.universe {
        None if sacn => 1,
        None => 0,
        Some(u) => {
            let v = *u.get_ref();
            let ok = if sacn {
                (1..=63999).contains(&v)
            } else {
                (0..=i64::from(protocol::dmx::ARTNET_MAX_UNIVERSE)).contains(&v)
            };
            if !ok {
                return Err(check.invalid(
                    u.span(),
                    &key("universe"),
                    v.to_string(),
                    if sacn {
                        "an sACN universe is 1 to 63999".into()
                    } else {
                        "an Art-Net Port-Address is 0 to 32767 (net × 256 + sub-net × 16 + universe)"
                            .into()
                    },
                ));
            }
            v as u16
        }
    };
    let port = if sacn {
        protocol::dmx::SACN_PORT
    } else {
        protocol::dmx::ARTNET_PORT
    };
    let broadcast = raw.broadcast.unwrap_or(false);
    let target = match &raw.target {
        None => {
            return Err(check.invalid(
                p.span(),
                &key("target"),
                "(missing)".into(),
                if sacn {
                    "give the receiver's address, such as target = \"192.168.1.60\", or target = \"multicast\"".into()
                } else {
                    "give the node's address, such as target = \"192.168.1.60\" (a broadcast address needs broadcast = true)".into()
                },
            ));
        }
        Some(t) if t.get_ref() == "multicast" => {
            if !sacn {
                return Err(check.invalid(
                    t.span(),
                    &key("target"),
                    "\"multicast\"".into(),
                    "Art-Net has no multicast: give the node's address, or a broadcast address with broadcast = true".into(),
                ));
            }
            SocketAddr::from((protocol::dmx::sacn_multicast(universe), port))
        }
        Some(t) => {
            let addr = host_port(t.get_ref(), port).ok_or_else(|| {
                check.invalid(
                    t.span(),
                    &key("target"),
                    format!("{:?}", t.get_ref()),
                    format!(
                        "expected an address, such as \"192.168.1.60\" (port {port} unless given)"
                    ),
                )
            })?;
            let is_broadcast = match addr.ip() {
                std::net::IpAddr::V4(v4) => v4.is_broadcast() || v4.octets()[3] == 255,
                std::net::IpAddr::V6(_) => false,
            };
            if is_broadcast && !broadcast {
                return Err(check.invalid(
                    t.span(),
                    &key("target"),
                    format!("{:?}", t.get_ref()),
                    "a broadcast address reaches every device on the network: say broadcast = true to mean it".into(),
                ));
            }
            addr
        }
    };
    let rate_hz = raw
        .rate_hz
        .as_ref()
        .map(|r| check.within(r, &key("rate_hz"), 1.0..=44.0))
        .transpose()?
        .unwrap_or(30.0);
    let name = raw.name.clone().unwrap_or_else(|| k.to_string());
    let protocol = if sacn {
        let priority = match &raw.priority {
            None => 100,
            Some(v) if (0..=200).contains(v.get_ref()) => *v.get_ref() as u8,
            Some(v) => {
                return Err(check.invalid(
                    v.span(),
                    &key("priority"),
                    v.get_ref().to_string(),
                    "an sACN priority is 0 to 200".into(),
                ));
            }
        };
        let source_name = raw
            .source_name
            .as_ref()
            .map_or_else(|| format!("rigmap {name}"), |n| n.get_ref().clone());
        Protocol::Sacn(SacnSource {
            cid: crate::output::dmx::cid_for(&name, universe),
            name: source_name,
            priority,
        })
    } else {
        for (what, span) in [
            ("priority", raw.priority.as_ref().map(|v| v.span())),
            ("source_name", raw.source_name.as_ref().map(|v| v.span())),
        ] {
            if let Some(span) = span {
                return Err(check.invalid(
                    span,
                    &key(what),
                    "…".into(),
                    "is an sACN setting; this output is Art-Net".into(),
                ));
            }
        }
        Protocol::ArtNet
    };
    let safe_speed_deg_s = raw
        .safe_speed_deg_s
        .as_ref()
        .map(|r| check.within(r, &key("safe_speed_deg_s"), 1.0..=360.0))
        .transpose()?
        .unwrap_or(SAFE_SPEED_DEG_S);
    let mut channels: Vec<DmxChannel> = Vec::new();
    for (j, ch) in raw.channel.iter().enumerate() {
        let key = |name: &str| format!("{at}.channel[{j}].{name}");
        let fine = match &ch.resolution {
            None => false,
            Some(r) if *r.get_ref() == 8 => false,
            Some(r) if *r.get_ref() == 16 => true,
            Some(r) => {
                return Err(check.invalid(
                    r.span(),
                    &key("resolution"),
                    r.get_ref().to_string(),
                    "expected 8 (one slot) or 16 (a coarse and a fine slot)".into(),
                ));
            }
        };
        let top = if fine { 65535.0 } else { 255.0 };
        let n = *ch.channel.get_ref();
        let last = if fine { 511 } else { 512 };
        if !(1..=last).contains(&n) {
            return Err(check.invalid(
                ch.channel.span(),
                &key("channel"),
                n.to_string(),
                if fine {
                    "a 16-bit channel takes slots channel and channel + 1: 1 to 511".into()
                } else {
                    "DMX channels are 1 to 512".into()
                },
            ));
        }
        let slot = (n - 1) as u16;
        let used = |c: &DmxChannel| {
            let a = c.slot..=c.slot + u16::from(c.fine);
            a.contains(&slot) || (fine && a.contains(&(slot + 1)))
        };
        if let Some(other) = channels.iter().find(|c| used(c)) {
            return Err(check.invalid(
                ch.channel.span(),
                &key("channel"),
                n.to_string(),
                format!("overlaps the channel at {}", other.slot + 1),
            ));
        }
        let values =
            |v: &Option<Spanned<[f64; 2]>>, name: &str| -> Result<Option<[f64; 2]>, ConfigError> {
                let Some(v) = v else { return Ok(None) };
                let x = *v.get_ref();
                if !(x[0].is_finite() && x[1].is_finite())
                    || x.iter().any(|a| !(0.0..=top).contains(a))
                    || x[0] == x[1]
                {
                    return Err(check.invalid(
                        v.span(),
                        &key(name),
                        pair(x),
                        format!("two different values within 0 to {top}"),
                    ));
                }
                Ok(Some(x))
            };
        let value = values(&ch.value, "value")?.unwrap_or([0.0, top]);
        let limits = match values(&ch.limits, "limits")? {
            Some(l) if l[0] > l[1] => {
                let span = ch.limits.as_ref().map_or(0..0, |l| l.span());
                return Err(check.invalid(
                    span,
                    &key("limits"),
                    pair(l),
                    "min must be below max".into(),
                ));
            }
            Some(l) => l,
            None => [value[0].min(value[1]), value[0].max(value[1])],
        };
        let unit = DmxChannel::unit(fine);
        let trim = ch
            .trim
            .as_ref()
            .map(|t| check.within(t, &key("trim"), -top / 2.0..=top / 2.0))
            .transpose()?
            .unwrap_or(0.0);
        let mut spec = ChannelSpec {
            channel: 0,
            kinetic: false,
            bone: check.armature_bone(armature, ch.bone.get_ref(), ch.bone.span(), &key("bone"))?,
            bone_name: ch.bone.get_ref().clone(),
            axis: axis(&ch.axis, &key("axis"), check)?,
            angle_deg: angle_range(&ch.angle_deg, &key("angle_deg"), check)?,
            pulse_us: [value[0] * unit, value[1] * unit],
            invert: ch.invert.unwrap_or(false),
            trim_us: trim * unit,
            neutral_us: 0.0,
            limits: Limits::of_units(limits[0] * unit, limits[1] * unit)
                .expect("limits checked above"),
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
        spec.neutral_us = match &ch.neutral {
            None => spec.rest_us().clamp(limits[0] * unit, limits[1] * unit),
            Some(v) => {
                let x = *v.get_ref();
                if !(x.is_finite() && (limits[0]..=limits[1]).contains(&x)) {
                    return Err(check.invalid(
                        v.span(),
                        &key("neutral"),
                        x.to_string(),
                        format!("must be within limits [{}, {}]", limits[0], limits[1]),
                    ));
                }
                x * unit
            }
        };
        channels.push(DmxChannel { slot, fine, spec });
    }
    channels.sort_by_key(|c| c.slot);
    Ok(DmxSettings {
        name,
        protocol,
        target,
        universe,
        rate_hz,
        channels,
        safe_speed_deg_s,
    })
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
