//! `[retarget]` and `[retarget.bone.NAME]`: as written, then validated into the retargeter's
//! settings and the per-bone options.

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

use super::{Check, ConfigError};
use crate::armature::Armature;
use crate::armature::AxisMotion;
use crate::armature::toml::RawPerAxis;
use crate::retarget::filter::OneEuroParams;
use crate::retarget::options::{BoneOptions, parse_axes};
use crate::retarget::{self, Mode};
use crate::rotation::euler::EulerOrder;

/// `[retarget]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRetarget {
    pub mode: Option<Spanned<String>>,
    pub calibrate: Option<bool>,
    pub confidence_min: Option<Spanned<f64>>,
    pub hold_ms: Option<Spanned<f64>>,
    pub straight_deg: Option<Spanned<f64>>,
    pub euler: Option<Spanned<String>>,
    #[serde(default)]
    pub filter: RawFilter,
    #[serde(default)]
    pub bone: BTreeMap<String, Spanned<RawBoneOptions>>,
}

/// `[retarget.filter]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFilter {
    pub positions: Option<bool>,
    pub rotations: Option<bool>,
    pub min_cutoff_hz: Option<Spanned<f64>>,
    pub beta: Option<Spanned<f64>>,
    pub d_cutoff_hz: Option<Spanned<f64>>,
}

/// `[retarget.bone."NAME"]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBoneOptions {
    pub axes: Option<String>,
    pub scale: Option<f64>,
    pub offset_deg: Option<[f64; 3]>,
    pub remap_deg: Option<RawPerAxis>,
    pub clamp: Option<bool>,
    pub euler: Option<String>,
}

pub(super) fn retarget_settings(
    raw: &RawRetarget,
    armature: &Armature,
    check: &Check<'_>,
) -> Result<(retarget::RetargetSettings, Vec<(usize, BoneOptions)>), ConfigError> {
    let mut s = retarget::RetargetSettings::default();
    if let Some(m) = &raw.mode {
        s.mode = Mode::from_name(m.get_ref()).ok_or_else(|| {
            check.invalid(
                m.span(),
                "retarget.mode",
                format!("{:?}", m.get_ref()),
                "expected \"transfer\" or \"match\"".into(),
            )
        })?;
    }
    if let Some(c) = raw.calibrate {
        s.calibrate = c;
    }
    if let Some(c) = check.within_opt(&raw.confidence_min, "retarget.confidence_min", 0.0..=1.0)? {
        s.tracker.confidence_min = c as f32;
    }
    if let Some(h) = check.within_opt(&raw.hold_ms, "retarget.hold_ms", 0.0..=600_000.0)? {
        s.tracker.hold_s = h / 1000.0;
    }
    if let Some(d) = check.within_opt(&raw.straight_deg, "retarget.straight_deg", 0.0..=90.0)? {
        s.tracker.straight_deg = d;
    }
    let order = |e: &str, span: std::ops::Range<usize>, key: &str| {
        EulerOrder::from_name(e).ok_or_else(|| {
            check.invalid(
                span,
                key,
                format!("{e:?}"),
                "expected one of XYZ, XZY, YXZ, YZX, ZXY, ZYX".into(),
            )
        })
    };
    if let Some(e) = &raw.euler {
        s.euler = order(e.get_ref(), e.span(), "retarget.euler")?;
    }
    let f = &raw.filter;
    let mut params = OneEuroParams::default();
    if let Some(v) = check.within_opt(
        &f.min_cutoff_hz,
        "retarget.filter.min_cutoff_hz",
        0.001..=1000.0,
    )? {
        params.min_cutoff_hz = v;
    }
    if let Some(v) = check.within_opt(&f.beta, "retarget.filter.beta", 0.0..=1000.0)? {
        params.beta = v;
    }
    if let Some(v) = check.within_opt(
        &f.d_cutoff_hz,
        "retarget.filter.d_cutoff_hz",
        0.001..=1000.0,
    )? {
        params.d_cutoff_hz = v;
    }
    s.tracker.filter = f.positions.unwrap_or(true).then_some(params);
    s.rotation_filter = f.rotations.unwrap_or(false).then_some(params);

    let mut options = Vec::new();
    for (name, raw) in &raw.bone {
        let span = raw.span();
        let key = |k: &str| format!("retarget.bone.{name}.{k}");
        let i = check.armature_bone(
            armature,
            name,
            span.clone(),
            &format!("retarget.bone.{name}"),
        )?;
        let r = raw.get_ref();
        let mut o = BoneOptions {
            euler: armature.bones[i].euler.unwrap_or(s.euler),
            ..BoneOptions::default()
        };
        if let Some(a) = &r.axes {
            o.axes = parse_axes(a).map_err(|e| {
                check.invalid(span.clone(), &key("axes"), format!("{a:?}"), e.to_string())
            })?;
        }
        if let Some(x) = r.scale {
            if !(x.is_finite() && x.abs() <= 100.0) {
                return Err(check.invalid(
                    span.clone(),
                    &key("scale"),
                    x.to_string(),
                    "must be a number between -100 and 100".into(),
                ));
            }
            o.scale = x;
        }
        if let Some(off) = r.offset_deg {
            if !off.iter().all(|v| v.is_finite() && v.abs() <= 360.0) {
                return Err(check.invalid(
                    span.clone(),
                    &key("offset_deg"),
                    format!("{off:?}"),
                    "must be three angles within ±360 degrees".into(),
                ));
            }
            o.offset_deg = off;
        }
        if let Some(c) = r.clamp {
            o.clamp = c;
        }
        if let Some(e) = &r.euler {
            o.euler = order(e, span.clone(), &key("euler"))?;
        }
        if let Some(remap) = &r.remap_deg {
            let motion = armature.bones[i].motion;
            for (k, (axis, v)) in [("x", remap.x), ("y", remap.y), ("z", remap.z)]
                .into_iter()
                .enumerate()
            {
                let Some([a, b]) = v else { continue };
                let key = key(&format!("remap_deg.{axis}"));
                let value = format!("[{a}, {b}]");
                if !(a.is_finite() && b.is_finite()) || (a - b).abs() < 1e-9 {
                    return Err(check.invalid(
                        span.clone(),
                        &key,
                        value,
                        "needs two different finite angles".into(),
                    ));
                }
                if !matches!(motion.rotation[k], AxisMotion::Limited { .. }) {
                    return Err(check.invalid(
                        span.clone(),
                        &key,
                        value,
                        format!("bone {name:?} has no limits_deg.{axis} to map onto"),
                    ));
                }
                o.remap_deg[k] = Some((a, b));
            }
        }
        options.push((i, o));
    }
    Ok((s, options))
}
