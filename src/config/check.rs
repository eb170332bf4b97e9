//! The checking context every table's reader shares: where the config came from (to name the
//! line of an offending value), and the checks values go through, each with one wording:
//! `c.toml:12: mapping.pin.tail = "nek": not a bone of the kinect-v1 skeleton (...)`.

use std::ops::{Range, RangeInclusive};
use std::path::Path;

use toml::Spanned;

use super::{ConfigError, InvalidValue};
use crate::armature::toml::line_of;
use crate::armature::{Armature, Location};
use crate::skeleton::HumanSkeleton;

/// The config being read: its path and its text.
pub struct Check<'a> {
    path: &'a Path,
    text: &'a str,
}

impl<'a> Check<'a> {
    pub fn new(path: &'a Path, text: &'a str) -> Check<'a> {
        Check { path, text }
    }

    /// The file and line of a span of the text.
    pub fn at(&self, span: Range<usize>) -> Location {
        Location::new(self.path, Some(line_of(self.text, span.start)))
    }

    /// `key = value` at `span` is refused, and why.
    pub fn invalid(
        &self,
        span: Range<usize>,
        key: &str,
        value: String,
        reason: String,
    ) -> ConfigError {
        ConfigError::Invalid(Box::new(InvalidValue {
            at: self.at(span),
            key: key.into(),
            value,
            reason,
        }))
    }

    /// A number within `range`.
    pub fn within(
        &self,
        v: &Spanned<f64>,
        key: &str,
        range: RangeInclusive<f64>,
    ) -> Result<f64, ConfigError> {
        let x = *v.get_ref();
        if x.is_finite() && range.contains(&x) {
            Ok(x)
        } else {
            Err(self.invalid(
                v.span(),
                key,
                x.to_string(),
                format!("must be between {} and {}", range.start(), range.end()),
            ))
        }
    }

    /// [`Check::within`] for a key that may be absent.
    pub fn within_opt(
        &self,
        v: &Option<Spanned<f64>>,
        key: &str,
        range: RangeInclusive<f64>,
    ) -> Result<Option<f64>, ConfigError> {
        v.as_ref().map(|v| self.within(v, key, range)).transpose()
    }

    /// One of the names a key takes, as its value.
    pub fn one_of<T: Copy>(
        &self,
        v: &Spanned<String>,
        key: &str,
        choices: &[(&str, T)],
    ) -> Result<T, ConfigError> {
        choices
            .iter()
            .find(|(name, _)| name == v.get_ref())
            .map(|&(_, t)| t)
            .ok_or_else(|| {
                let names: Vec<String> = choices.iter().map(|(n, _)| format!("{n:?}")).collect();
                let expected = match names.split_last() {
                    Some((last, [])) => last.clone(),
                    Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
                    None => String::new(),
                };
                self.invalid(
                    v.span(),
                    key,
                    format!("{:?}", v.get_ref()),
                    format!("expected {expected}"),
                )
            })
    }

    /// A bone of the armature, by name.
    pub fn armature_bone(
        &self,
        armature: &Armature,
        name: &str,
        span: Range<usize>,
        key: &str,
    ) -> Result<usize, ConfigError> {
        armature.bone_index(name).ok_or_else(|| {
            self.invalid(
                span,
                key,
                format!("{name:?}"),
                format!("not a bone of the armature {:?}", armature.name),
            )
        })
    }

    /// A bone of the human skeleton, by name.
    pub fn human_bone(
        &self,
        skeleton: &HumanSkeleton,
        name: &str,
        span: Range<usize>,
        key: &str,
    ) -> Result<usize, ConfigError> {
        skeleton.bone_index(name).ok_or_else(|| {
            self.invalid(
                span,
                key,
                format!("{name:?}"),
                format!(
                    "not a bone of the {} skeleton ({})",
                    skeleton.profile,
                    skeleton.bone_names().collect::<Vec<_>>().join(", ")
                ),
            )
        })
    }
}
