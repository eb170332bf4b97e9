//! `[mapping]`: as written, then validated into the scorer's settings.

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

use super::{Check, ConfigError};
use crate::mapping::MappingSettings;

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMapping {
    pub iterations: Option<Spanned<i64>>,
    pub similarity_weight: Option<Spanned<f64>>,
    pub dof_penalty: Option<Spanned<f64>>,
    pub chain_root_bonus: Option<Spanned<f64>>,
    pub chain_tip_bonus: Option<Spanned<f64>>,
    pub attach_weight: Option<Spanned<f64>>,
    pub chain_length_weight: Option<Spanned<f64>>,
    pub hang_weight: Option<Spanned<f64>>,
    pub name_weight: Option<Spanned<f64>>,
    pub preference_weight: Option<Spanned<f64>>,
    pub symmetry_same: Option<Spanned<f64>>,
    pub symmetry_opposite: Option<Spanned<f64>>,
    pub exclusive_limbs: Option<bool>,
    pub spread: Option<bool>,
    pub spread_trunk: Option<bool>,
    #[serde(default)]
    pub pin: BTreeMap<String, Spanned<String>>,
    #[serde(default)]
    pub forbid: BTreeMap<String, Spanned<Vec<String>>>,
    #[serde(default)]
    pub spread_chain: BTreeMap<String, Spanned<bool>>,
    #[serde(default)]
    pub preference: BTreeMap<String, Spanned<f64>>,
    /// Helper bones to map anyway.
    #[serde(default)]
    pub include: Vec<Spanned<String>>,
}

pub(super) fn mapping_settings(
    raw: &RawMapping,
    check: &Check<'_>,
) -> Result<MappingSettings, ConfigError> {
    let mut s = MappingSettings::default();
    if let Some(it) = &raw.iterations {
        let v = *it.get_ref();
        if !(1..=10_000).contains(&v) {
            return Err(check.invalid(
                it.span(),
                "mapping.iterations",
                v.to_string(),
                "must be between 1 and 10000".into(),
            ));
        }
        s.iterations = v as u32;
    }
    let weights: [(&str, &Option<Spanned<f64>>, &mut f64); 11] = [
        (
            "similarity_weight",
            &raw.similarity_weight,
            &mut s.similarity_weight,
        ),
        ("dof_penalty", &raw.dof_penalty, &mut s.dof_penalty),
        (
            "chain_root_bonus",
            &raw.chain_root_bonus,
            &mut s.chain_root_bonus,
        ),
        (
            "chain_tip_bonus",
            &raw.chain_tip_bonus,
            &mut s.chain_tip_bonus,
        ),
        ("attach_weight", &raw.attach_weight, &mut s.attach_weight),
        (
            "chain_length_weight",
            &raw.chain_length_weight,
            &mut s.chain_length_weight,
        ),
        ("hang_weight", &raw.hang_weight, &mut s.hang_weight),
        ("name_weight", &raw.name_weight, &mut s.name_weight),
        (
            "preference_weight",
            &raw.preference_weight,
            &mut s.preference_weight,
        ),
        ("symmetry_same", &raw.symmetry_same, &mut s.symmetry_same),
        (
            "symmetry_opposite",
            &raw.symmetry_opposite,
            &mut s.symmetry_opposite,
        ),
    ];
    for (key, value, slot) in weights {
        if let Some(v) = value {
            let x = *v.get_ref();
            // Weights beyond 1000 would only push the integer assignment towards overflow.
            if !(x.is_finite() && (0.0..=1000.0).contains(&x)) {
                return Err(check.invalid(
                    v.span(),
                    &format!("mapping.{key}"),
                    x.to_string(),
                    "must be a number between 0 and 1000".into(),
                ));
            }
            *slot = x;
        }
    }
    if let Some(v) = raw.exclusive_limbs {
        s.exclusive_limbs = v;
    }
    if let Some(v) = raw.spread {
        s.spread = v;
    }
    if let Some(v) = raw.spread_trunk {
        s.spread_trunk = v;
    }
    Ok(s)
}
