//! The TOML configuration, in two stages: [`RawConfig`] mirrors the file as written (unknown
//! keys are errors, every key has a default), and [`Config`] is the validated, typed result
//! that the commands use. `rigmap map` and `rigmap check` run exactly this loader.
//!
//! One file per table, each with its table as written and its reader: [`source`],
//! [`mapping`], [`retarget`], [`output`], [`service`] (with `[safety]` and the command line's
//! `--set`); `[skeleton]` and `[armature]` are read here. Every reader checks its values through
//! one [`Check`] (numbers within a range, one of some names, bones of the armature or of the
//! human skeleton), so each kind of error is worded once.
//!
//! ```toml
//! [skeleton]
//! profile = "kinect-v1"                   # kinect-v1 | nite | kinect-v2
//!
//! [armature]
//! file = "armatures/dog.toml"             # .toml, .gltf or .glb, relative to this file
//! # skin = "Armature"                     # glTF: which skin, when there are several
//! # ...or the armature inline: name, up, [[armature.bone]] (see armature::toml)
//!
//! [mapping]
//! iterations = 11                         # and every weight of mapping::MappingSettings
//! exclusive_limbs = true
//! spread = false
//! spread_trunk = true                     # the trunk's gaps and a head past a neck share
//! include = ["IKFoot.L"]                  # helper bones to map anyway (see mapping::helpers)
//! [mapping.pin]                           # forced pairs; "" leaves a bone unmapped
//! "tail" = "neck"
//! [mapping.forbid]                        # pairs the scorer may not choose
//! "head" = ["neck"]
//! [mapping.spread_chain]                  # spread on or off for the chain holding a bone
//! "tail" = true
//! [mapping.preference]                    # replace a human bone's preference
//! "shoulder.L" = 0.0
//! ```
//!
//! Errors name the file, the line and the offending value:
//! `dog.toml:12: mapping.pin.tail = "nek": not a bone of the kinect-v1 skeleton (...)`.

mod check;
pub mod mapping;
pub mod output;
pub mod retarget;
pub mod service;
pub mod source;

pub use check::Check;
pub use mapping::RawMapping;
pub use retarget::{RawBoneOptions, RawFilter, RawRetarget};
pub use source::{RawSource, parse_source};

pub use service::ServiceSettings;

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::armature::toml::{RawArmature, line_of};
use crate::armature::{self, Armature, ArmatureError, Location};
use crate::mapping::{Choices, MappingSettings, Pin};
use crate::retarget::options::BoneOptions;
use crate::skeleton::Profile;
use crate::skeleton::convert::Converter;
use crate::source::SourceSettings;

/// The config file as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    #[serde(default)]
    pub skeleton: RawSkeleton,
    pub armature: Option<RawArmature>,
    #[serde(default)]
    pub mapping: RawMapping,
    #[serde(default)]
    pub retarget: RawRetarget,
    pub source: Option<RawSource>,
    #[serde(default)]
    pub output: output::RawOutput,
    #[serde(default)]
    pub service: service::RawService,
    #[serde(default)]
    pub safety: service::RawSafety,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSkeleton {
    pub profile: Option<Spanned<String>>,
}

/// A validated configuration.
#[derive(Debug, Clone)]
pub struct Config {
    /// The file it was read from.
    pub path: PathBuf,
    pub profile: Profile,
    pub armature: Armature,
    /// `[mapping]`: the scorer's weights and switches, and the user's choices.
    pub mapping: MappingSettings,
    pub choices: Choices,
    pub retarget: crate::retarget::RetargetSettings,
    /// Per-bone options by armature bone index.
    pub bone_options: Vec<(usize, BoneOptions)>,
    pub source: SourceSettings,
    /// Every `[[output.osc]]`, then every `[[output.servo]]`.
    pub outputs: Vec<crate::output::OutputSettings>,
    pub service: ServiceSettings,
    pub safety: crate::safety::SafetySettings,
}

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{}: cannot read the config: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{at}: {message}")]
    Parse { at: Location, message: String },
    #[error("{0}")]
    Invalid(Box<InvalidValue>),
    #[error("{}: no [armature] table (name an armature file, or give its bones inline)", path.display())]
    NoArmature { path: PathBuf },
    #[error(transparent)]
    Armature(#[from] ArmatureError),
    /// A replay's file, read for its profile.
    #[error(transparent)]
    Take(#[from] crate::source::TakeError),
}

/// A key whose value is wrong: where, which key, the value, and why.
#[derive(Debug, thiserror::Error)]
#[error("{at}: {key} = {value}: {reason}")]
pub struct InvalidValue {
    pub at: Location,
    pub key: String,
    pub value: String,
    pub reason: String,
}

/// Command-line overrides, applied before validation.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    pub profile: Option<Profile>,
    /// An armature file replacing the config's `[armature]`.
    pub armature: Option<PathBuf>,
    /// A source replacing the config's `[source]`.
    pub source: Option<SourceSettings>,
    /// `--set KEY=VALUE`: any dotted key, applied to the TOML before it is read.
    pub sets: Vec<(String, String)>,
    /// `--osc-out HOST:PORT`: an `[[output.osc]]` more for each.
    pub osc_out: Vec<String>,
    /// `--vmc-out HOST:PORT`: an `[[output.vmc]]` more for each.
    pub vmc_out: Vec<String>,
}

/// Where `[armature] file` is: a path with a directory in it is relative to the config (as
/// written); a bare file name (`"lamp.toml"`) is looked for beside the config, then in an
/// `armatures/` folder beside it, then in `../armatures/`. So an example from
/// `config/examples/` loads where it stands and also once copied to `/etc/rigmap/rigmap.toml`
/// (whose armatures are in `/etc/rigmap/armatures/`). Not found: the first place, whose error
/// names it.
fn find_armature(base: &Path, file: &str) -> PathBuf {
    let given = base.join(file);
    if given.exists() || Path::new(file).components().count() > 1 {
        return given;
    }
    [
        base.join("armatures").join(file),
        base.join("../armatures").join(file),
    ]
    .into_iter()
    .find(|p| p.exists())
    .unwrap_or(given)
}

/// `output.servo[0].port` and `output.servo.0.port` are the same key.
fn same_key(reported: &str, set: &str) -> bool {
    let normal = |k: &str| k.replace('[', ".").replace(']', "");
    normal(reported) == normal(set)
}

/// Rewrites an error about a value that `--set` put in, to name the `--set`.
fn blame_set(e: ConfigError, edited: &str, sets: &[(String, String)]) -> ConfigError {
    let as_set =
        |key: &str, value: &str| Location::new(Path::new(&format!("--set {key}={value}")), None);
    match e {
        ConfigError::Invalid(mut v) => {
            if let Some((k, val)) = sets.iter().rev().find(|(k, _)| same_key(&v.key, k)) {
                v.at = as_set(k, val);
            }
            ConfigError::Invalid(v)
        }
        ConfigError::Parse { at, message } => {
            let line = at
                .line
                .and_then(|n| edited.lines().nth(n - 1))
                .unwrap_or("");
            let set = sets.iter().rev().find(|(k, val)| {
                let last = k.rsplit('.').next().unwrap_or(k);
                line.trim_start().starts_with(last) && line.contains(val.as_str())
            });
            match set {
                Some((k, val)) => ConfigError::Parse {
                    at: as_set(k, val),
                    message,
                },
                None => ConfigError::Parse { at, message },
            }
        }
        other => other,
    }
}

impl Config {
    /// Loads a config, or an armature file on its own (a `.toml` holding only `[armature]`,
    /// or a `.gltf`/`.glb`), with defaults for everything else.
    pub fn load(path: &Path, overrides: &Overrides) -> Result<Config, ConfigError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if matches!(ext.as_deref(), Some("gltf" | "glb")) {
            return Config::from_raw(
                RawConfig::default(),
                "",
                path,
                &Overrides {
                    armature: Some(overrides.armature.clone().unwrap_or_else(|| path.into())),
                    ..overrides.clone()
                },
            );
        }
        let source = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.into(),
            source,
        })?;
        Config::from_str(&source, path, overrides)
    }

    /// The built-in default: `config/rigmap.toml` with the lamp of `config/armatures/lamp.toml`
    /// inline (its `[armature] file` replaced by the armature itself), so that a binary with no
    /// files beside it runs the demo performer, the lamp and OSC to 127.0.0.1:9000.
    pub fn builtin(overrides: &Overrides) -> Result<Config, ConfigError> {
        Config::from_str(&builtin_text(), Path::new(BUILTIN_PATH), overrides)
    }

    /// Parses and validates config text; `path` names it in errors and anchors relative paths.
    pub fn from_str(text: &str, path: &Path, overrides: &Overrides) -> Result<Config, ConfigError> {
        let edited;
        let text = if overrides.sets.is_empty()
            && overrides.osc_out.is_empty()
            && overrides.vmc_out.is_empty()
        {
            text
        } else {
            edited = service::apply(
                text,
                &overrides.sets,
                &overrides.osc_out,
                &overrides.vmc_out,
            )
            .map_err(|e| ConfigError::Parse {
                at: Location::new(path, None),
                message: e.to_string(),
            })?;
            edited.as_str()
        };
        const LISTS: [&str; 5] = [
            "output.osc",
            "output.osc.param",
            "output.servo",
            "output.servo.channel",
            "armature.bone",
        ];
        if let Some((line, message)) = armature::toml::table_for_list(text, &LISTS) {
            return Err(ConfigError::Parse {
                at: Location::new(path, Some(line)),
                message,
            });
        }
        let parsed = armature::toml::parse_bones_apart(text, |c: &mut RawConfig| {
            c.armature.as_mut().map(|a| &mut a.bone)
        })
        .map_err(|e| ConfigError::Parse {
            at: Location::new(path, e.offset.map(|o| line_of(text, o))),
            message: e.message,
        })
        .and_then(|raw| Config::from_raw(raw, text, path, overrides));
        // A value that came from --set is reported as the --set it came from: the user never
        // saw the line of the edited text it landed on.
        parsed.map_err(|e| blame_set(e, text, &overrides.sets))
    }

    fn from_raw(
        mut raw: RawConfig,
        text: &str,
        path: &Path,
        overrides: &Overrides,
    ) -> Result<Config, ConfigError> {
        let check = Check::new(path, text);
        let check = &check;

        let base = path.parent().unwrap_or(Path::new("."));
        let mut source = match (&overrides.source, &raw.source) {
            (Some(s), _) => s.clone(),
            (None, None) => SourceSettings::Demo,
            (None, Some(raw)) => source::source_settings(raw, base, check)?,
        };
        // A source fixes its profile (a replay's is its file's); [skeleton] may only agree.
        let source_profile = match &source {
            SourceSettings::Replay(r) => Some(crate::source::take_profile(&r.file)?),
            s => s.profile(),
        };
        let profile = match (&overrides.profile, &raw.skeleton.profile) {
            (Some(p), _) => *p,
            (None, None) => source_profile.unwrap_or(Profile::KinectV1),
            (None, Some(name)) => {
                let named = Profile::from_name(name.get_ref()).ok_or_else(|| {
                    check.invalid(
                        name.span(),
                        "skeleton.profile",
                        format!("{:?}", name.get_ref()),
                        format!("expected one of {}", profile_names()),
                    )
                })?;
                if let Some(sp) = source_profile
                    && sp != named
                    && !source::plays_as(&source, sp, named)
                {
                    return Err(check.invalid(
                        name.span(),
                        "skeleton.profile",
                        format!("{:?}", name.get_ref()),
                        format!("the source ({}) delivers {sp} frames", source.kind()),
                    ));
                }
                named
            }
        };
        // A replay of another profile's file plays as the profile named, where it converts.
        if let (SourceSettings::Replay(r), Some(sp)) = (&mut source, source_profile)
            && sp != profile
        {
            if Converter::new(sp, profile).is_none() {
                return Err(crate::source::TakeError::Invalid {
                    path: r.file.clone(),
                    message: format!("its {sp} frames cannot be played as {profile} frames"),
                }
                .into());
            }
            r.profile = Some(profile);
        }

        let armature = match (&overrides.armature, &mut raw.armature) {
            (Some(file), a) => Armature::load(file, a.as_ref().and_then(|a| a.skin.as_deref()))?,
            (None, None) => return Err(ConfigError::NoArmature { path: path.into() }),
            (None, Some(a)) => match &a.file {
                Some(file) => {
                    if !a.bone.is_empty() {
                        return Err(check.invalid(
                            file.span(),
                            "armature.file",
                            format!("{:?}", file.get_ref()),
                            "give the armature either as a file or as inline bones, not both"
                                .into(),
                        ));
                    }
                    let base = path.parent().unwrap_or(Path::new("."));
                    Armature::load(&find_armature(base, file.get_ref()), a.skin.as_deref())?
                }
                None => armature::toml::from_raw(a, text, path)?,
            },
        };

        let mapping = mapping::mapping_settings(&raw.mapping, check)?;
        let skeleton = profile.skeleton();
        let human =
            |s: &Spanned<String>, key: &str| check.human_bone(skeleton, s.get_ref(), s.span(), key);
        let bone = |name: &str, span: std::ops::Range<usize>, key: &str| {
            check.armature_bone(&armature, name, span, key)
        };
        let mut choices = Choices::default();
        for (name, target) in &raw.mapping.pin {
            let key = format!("mapping.pin.{name}");
            let i = bone(name, target.span(), &key)?;
            let pin = if target.get_ref().is_empty() {
                Pin::Unmapped
            } else {
                Pin::To(human(target, &key)?)
            };
            choices.pins.push((i, pin));
        }
        for (name, targets) in &raw.mapping.forbid {
            let key = format!("mapping.forbid.{name}");
            let i = bone(name, targets.span(), &key)?;
            for t in targets.get_ref() {
                let j = skeleton.bone_index(t).ok_or_else(|| {
                    check.invalid(
                        targets.span(),
                        &key,
                        format!("{t:?}"),
                        format!("not a bone of the {profile} skeleton"),
                    )
                })?;
                choices.forbid.push((i, j));
            }
        }
        for name in &raw.mapping.include {
            let i = bone(name.get_ref(), name.span(), "mapping.include")?;
            choices.include.push(i);
        }
        for (name, on) in &raw.mapping.spread_chain {
            let i = bone(name, on.span(), &format!("mapping.spread_chain.{name}"))?;
            choices.spread_chains.push((i, *on.get_ref()));
        }
        for (name, value) in &raw.mapping.preference {
            let key = format!("mapping.preference.{name}");
            let j = human(&Spanned::new(value.span(), name.clone()), &key)?;
            let v = *value.get_ref();
            if !(v.is_finite() && v >= 0.0) {
                return Err(check.invalid(
                    value.span(),
                    &key,
                    v.to_string(),
                    "must be a number ≥ 0".into(),
                ));
            }
            choices.preference.push((j, v));
        }
        let (retarget, bone_options) =
            retarget::retarget_settings(&raw.retarget, &armature, check)?;
        let outputs = output::outputs(&raw.output, &armature, check)?;
        let service_settings = service::service(&raw.service, path, check)?;
        let safety = service::safety(&raw.safety, check)?;
        // Frames over OSC are taken from the loopback and from the hosts trusted with control,
        // unless `[source] allow` says otherwise.
        if let SourceSettings::Osc(o) = &mut source
            && o.allow.is_none()
        {
            o.allow = Some(crate::allow::Allow::loopback().and(&service_settings.allow));
        }
        Ok(Config {
            path: path.into(),
            profile,
            armature,
            mapping,
            choices,
            retarget,
            bone_options,
            source,
            outputs,
            service: service_settings,
            safety,
        })
    }
}

/// What the built-in config is called in messages.
pub const BUILTIN_PATH: &str = "rigmap.toml (built in)";

/// The built-in config's text.
pub fn builtin_text() -> String {
    const CONFIG: &str = include_str!("../../config/rigmap.toml");
    const LAMP: &str = include_str!("../../config/armatures/lamp.toml");
    let text =
        CONFIG
            .replacen("[armature]\n", "", 1)
            .replacen("file = \"armatures/lamp.toml\"\n", "", 1);
    format!("{text}\n{LAMP}")
}

fn profile_names() -> String {
    Profile::ALL
        .iter()
        .map(|p| format!("{:?}", p.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Where the config comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigFrom {
    File(PathBuf),
    /// `config/rigmap.toml` as built into the binary: the demo performer, the lamp, OSC to
    /// 127.0.0.1:9000.
    Builtin,
}

impl ConfigFrom {
    /// `--config`, else `$RIGMAP_CONFIG`, else `/etc/rigmap/rigmap.toml` if it exists, else
    /// the built-in default.
    pub fn find(given: Option<PathBuf>) -> ConfigFrom {
        if let Some(p) = given {
            return ConfigFrom::File(p);
        }
        if let Some(p) = std::env::var_os("RIGMAP_CONFIG").filter(|p| !p.is_empty()) {
            return ConfigFrom::File(p.into());
        }
        let etc = PathBuf::from("/etc/rigmap/rigmap.toml");
        if etc.is_file() {
            ConfigFrom::File(etc)
        } else {
            ConfigFrom::Builtin
        }
    }

    pub fn load(&self, overrides: &Overrides) -> Result<Config, ConfigError> {
        match self {
            ConfigFrom::File(p) => Config::load(p, overrides),
            ConfigFrom::Builtin => Config::builtin(overrides),
        }
    }

    pub fn describe(&self) -> String {
        match self {
            ConfigFrom::File(p) => p.display().to_string(),
            ConfigFrom::Builtin => "the built-in default config".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::retarget::Mode;
    use crate::rotation::euler::EulerOrder;
    use crate::source::osc_in::{Follow, Format};

    /// The error a config text makes, as the technician reads it.
    fn error(text: &str) -> String {
        load(text).unwrap_err().to_string()
    }

    fn load(text: &str) -> Result<Config, ConfigError> {
        Config::from_str(text, Path::new("c.toml"), &Overrides::default())
    }

    const LAMP: &str = r#"
[armature]
name = "stick"
[[armature.bone]]
name = "a"
tail = [0.0, 0.0, 1.0]
[[armature.bone]]
name = "b"
parent = "a"
length = 1.0
"#;

    #[test]
    fn vmc_and_dmx_outputs_are_read_and_their_mistakes_named() {
        use crate::output::OutputSettings;
        let c = load(&format!(
            "{LAMP}[[output.vmc]]\ntarget = \"10.0.0.5\"\n\
             [[output.dmx]]\nprotocol = \"sacn\"\ntarget = \"multicast\"\nuniverse = 258\n\
             [[output.dmx.channel]]\nchannel = 10\nbone = \"b\"\nresolution = 16\n"
        ))
        .unwrap();
        let OutputSettings::Vmc(v) = &c.outputs[0] else {
            panic!("{:?}", c.outputs)
        };
        assert_eq!(v.target.to_string(), "10.0.0.5:39539");
        let OutputSettings::Dmx(d) = &c.outputs[1] else {
            panic!("{:?}", c.outputs)
        };
        assert_eq!(d.target.to_string(), "239.255.1.2:5568");
        assert_eq!((d.channels[0].slot, d.channels[0].fine), (9, true));
        // 16-bit: 0..65535 onto quarter-"µs", neutral in the middle.
        assert_eq!(d.channels[0].spec.limits.max_us(), 65535.0 / 4.0);
        let dmx = |rest: &str| {
            error(&format!(
                "{LAMP}[[output.dmx]]\nprotocol = \"artnet\"\ntarget = \"10.0.0.9\"\n{rest}"
            ))
        };
        for (rest, says) in [
            (
                "universe = 40000\n",
                "output.dmx[0].universe = 40000: an Art-Net Port-Address is 0 to 32767",
            ),
            (
                "priority = 100\n",
                "output.dmx[0].priority = …: is an sACN setting",
            ),
            (
                "[[output.dmx.channel]]\nchannel = 1\nbone = \"a\"\nresolution = 16\n[[output.dmx.channel]]\nchannel = 2\nbone = \"b\"\n",
                "output.dmx[0].channel[1].channel = 2: overlaps the channel at 1",
            ),
            (
                "[[output.dmx.channel]]\nchannel = 513\nbone = \"a\"\n",
                "DMX channels are 1 to 512",
            ),
            (
                "[[output.dmx.channel]]\nchannel = 1\nbone = \"a\"\nvalue = [0, 300]\n",
                "output.dmx[0].channel[0].value = [0, 300]: two different values within 0 to 255",
            ),
            (
                "[[output.dmx.channel]]\nchannel = 1\nbone = \"a\"\nneutral = 260\n",
                "must be within limits [0, 255]",
            ),
        ] {
            let e = dmx(rest);
            assert!(e.contains(says), "{rest}: {e}");
        }
        let e = error(&format!(
            "{LAMP}[[output.dmx]]\nprotocol = \"artnet\"\ntarget = \"192.168.1.255\"\n"
        ));
        assert!(e.contains("say broadcast = true to mean it"), "{e}");
        let e = error(&format!(
            "{LAMP}[[output.dmx]]\nprotocol = \"artnet\"\ntarget = \"multicast\"\n"
        ));
        assert!(e.contains("Art-Net has no multicast"), "{e}");
        let e = error(&format!("{LAMP}[[output.vmc]]\nhumanoid = \"armature\"\n"));
        assert!(
            e.contains("a humanoid needs a bone sent as \"Hips\""),
            "{e}"
        );
        let e = error(&format!(
            "{LAMP}[[output.vmc]]\nhumanoid = \"armature\"\n[output.vmc.bones]\na = \"Hip\"\n"
        ));
        assert!(e.contains("not one of Unity's humanoid bones"), "{e}");
    }

    #[test]
    fn network_sources_on_the_command_line() {
        use crate::source::SourceSettings;
        let osc = |s: &str| match source::parse_source(s) {
            Ok(SourceSettings::Osc(o)) => (o.bind.to_string(), o.format),
            other => panic!("{s}: {other:?}"),
        };
        assert_eq!(osc("osc").0, "127.0.0.1:7110");
        assert_eq!(osc("osc:7111").0, "127.0.0.1:7111");
        assert_eq!(osc("osc:0.0.0.0:7111").0, "0.0.0.0:7111");
        assert_eq!(osc("osc:[::]:7111").0, "[::]:7111");
        assert_eq!(
            osc("osc:kinectv2:0.0.0.0:7111"),
            ("0.0.0.0:7111".into(), Format::KinectV2)
        );
        assert_eq!(osc("osc:nimate").0, "127.0.0.1:7110");
        assert_eq!(osc("vmc"), ("127.0.0.1:39539".into(), Format::Vmc));
        assert_eq!(osc("vmc:0.0.0.0:39540").0, "0.0.0.0:39540");
        assert_eq!(osc("vmc:0.0.0.0").0, "0.0.0.0:39539");
        let e = source::parse_source("osc:somewhere:x").unwrap_err();
        assert!(e.contains("not a port or an address"), "{e}");
    }

    #[test]
    fn defaults() {
        let c = load(LAMP).unwrap();
        assert_eq!(c.profile, Profile::KinectV1);
        assert_eq!(c.mapping, MappingSettings::default());
        assert_eq!(c.armature.bones.len(), 2);
    }

    #[test]
    fn mapping_choices_resolve() {
        let c = load(&format!(
            "{LAMP}\n[mapping]\niterations = 12\nexclusive_limbs = false\n[mapping.pin]\na = \"neck\"\nb = \"\"\n[mapping.forbid]\na = [\"spine\", \"hand.L\"]\n[mapping.preference]\n\"shoulder.L\" = 0.0\n"
        ))
        .unwrap();
        let s = Profile::KinectV1.skeleton();
        assert_eq!(c.mapping.iterations, 12);
        assert!(!c.mapping.exclusive_limbs);
        assert_eq!(
            c.choices.pins,
            vec![
                (0, Pin::To(s.bone_index("neck").unwrap())),
                (1, Pin::Unmapped)
            ]
        );
        assert_eq!(c.choices.forbid.len(), 2);
        assert_eq!(
            c.choices.preference,
            vec![(s.bone_index("shoulder.L").unwrap(), 0.0)]
        );
    }

    #[test]
    fn errors_name_line_key_and_value() {
        let err = error(&format!("{LAMP}\n[mapping.pin]\na = \"nek\"\n"));
        assert!(
            err.starts_with(
                "c.toml:13: mapping.pin.a = \"nek\": not a bone of the kinect-v1 skeleton"
            ),
            "{err}"
        );

        let err = error(&format!("{LAMP}\n[mapping.pin]\nzz = \"neck\"\n"));
        assert!(
            err.contains("mapping.pin.zz = \"zz\": not a bone of the armature \"stick\""),
            "{err}"
        );

        let err = error(&format!("[skeleton]\nprofile = \"kinect\"\n{LAMP}"));
        assert!(
            err.starts_with("c.toml:2: skeleton.profile = \"kinect\": expected one of"),
            "{err}"
        );

        let err = error(&format!("{LAMP}\n[mapping]\ndof_penalty = -1.0\n"));
        assert!(
            err.starts_with("c.toml:13: mapping.dof_penalty = -1"),
            "{err}"
        );

        let err = error(&format!("{LAMP}\n[mapping]\niterations = 0\n"));
        assert!(err.contains("mapping.iterations = 0"), "{err}");

        let err = error(&format!("{LAMP}\n[mapping]\nweights = 1\n"));
        assert!(
            err.starts_with("c.toml:13:") && err.contains("weights"),
            "{err}"
        );

        let err = error("[mapping]\n");
        assert!(err.contains("no [armature] table"), "{err}");

        let err = error("[armature\n");
        assert!(err.starts_with("c.toml:1:"), "{err}");
    }

    #[test]
    fn retarget_settings_and_bone_options() {
        let c = load(&format!(
            "{LAMP}\n[retarget]\nmode = \"match\"\ncalibrate = true\nhold_ms = 250\neuler = \"ZXY\"\n[retarget.filter]\npositions = false\nrotations = true\nbeta = 4.0\n[retarget.bone.b]\naxes = \"x,-z,y\"\nscale = 0.5\noffset_deg = [10.0, 0.0, 0.0]\n"
        ))
        .unwrap();
        assert_eq!(c.retarget.mode, Mode::Match);
        assert!(c.retarget.calibrate);
        assert_eq!(c.retarget.tracker.hold_s, 0.25);
        assert_eq!(c.retarget.tracker.filter, None);
        assert_eq!(c.retarget.rotation_filter.map(|f| f.beta), Some(4.0));
        let (i, o) = &c.bone_options[0];
        assert_eq!(*i, 1);
        assert_eq!(o.scale, 0.5);
        assert_eq!(o.euler, EulerOrder::Zxy);
        assert_eq!(o.offset_deg, [10.0, 0.0, 0.0]);

        let err = error(&format!("{LAMP}\n[retarget.bone.b]\naxes = \"x,x,y\"\n"));
        assert!(
            err.contains("retarget.bone.b.axes = \"x,x,y\": axis x is used twice"),
            "{err}"
        );
        let err = error(&format!(
            "{LAMP}\n[retarget.bone.b]\nremap_deg = {{ x = [0.0, 90.0] }}\n"
        ));
        assert!(
            err.contains("retarget.bone.b.remap_deg.x = [0, 90]: bone \"b\" has no limits_deg.x"),
            "{err}"
        );
        let err = error(&format!("{LAMP}\n[retarget.bone.nope]\nscale = 2.0\n"));
        assert!(
            err.contains("retarget.bone.nope = \"nope\": not a bone"),
            "{err}"
        );
        let err = error(&format!("{LAMP}\n[retarget]\nconfidence_min = 2\n"));
        assert!(
            err.contains("retarget.confidence_min = 2: must be between 0 and 1"),
            "{err}"
        );
    }

    #[test]
    fn sources_of_every_kind() {
        assert_eq!(load(LAMP).unwrap().source, SourceSettings::Demo);
        let c = load(&format!(
            "{LAMP}\n[source]\nkind = \"replay\"\nfile = \"show.csv\"\nspeed = 0.5\nloop = false\n"
        ))
        .unwrap();
        assert_eq!(
            c.profile,
            Profile::KinectV2,
            "a replay has its file's profile"
        );
        let SourceSettings::Replay(r) = c.source else {
            panic!("{:?}", c.source)
        };
        assert_eq!(
            (r.file, r.speed, r.looping, r.profile),
            (PathBuf::from("show.csv"), 0.5, false, None)
        );
        // Named another profile, a replay plays as that profile's frames where they convert.
        let c = load(&format!(
            "[skeleton]\nprofile = \"nite\"\n{LAMP}\n[source]\nkind = \"replay\"\nfile = \"clip.bvh\"\n"
        ))
        .unwrap();
        assert_eq!(c.profile, Profile::Nite);
        let SourceSettings::Replay(r) = c.source else {
            panic!("{:?}", c.source)
        };
        assert_eq!(r.profile, Some(Profile::Nite));
        let c = load(&format!(
            "{LAMP}\n[source]\nkind = \"osc\"\nbind = \"0.0.0.0:9001\"\nformat = \"nimate\"\nscale = 0.01\nfollow = 2\nmirror = true\nlost_after_ms = 500\n"
        ))
        .unwrap();
        let SourceSettings::Osc(o) = c.source else {
            panic!("{:?}", c.source)
        };
        assert_eq!(o.bind, "0.0.0.0:9001".parse().unwrap());
        assert_eq!(
            o.format,
            Format::NiMate {
                metres_per_unit: 0.01
            }
        );
        assert_eq!(
            (o.follow, o.mirror, o.lost_after_s),
            (Follow::User(2), true, 0.5)
        );
        let c = load(&format!(
            "{LAMP}\n[source]\nkind = \"kinect\"\nnite = \"NiTE2/libNiTE2.so\"\ndevice = \"Dummy\"\nfollow = \"nearest\"\ntilt_deg = -10\norientations = true\n"
        ))
        .unwrap();
        assert_eq!(
            c.profile,
            Profile::Nite,
            "a kinect source implies the nite profile"
        );
        let SourceSettings::Kinect(k) = c.source else {
            panic!("{:?}", c.source)
        };
        assert_eq!(k.nite, PathBuf::from("NiTE2/libNiTE2.so"));
        assert_eq!(k.device.as_deref(), Some("Dummy"));
        assert_eq!(
            (k.follow, k.tilt_deg, k.orientations, k.mirror),
            (Follow::Nearest, Some(-10.0), true, false)
        );
        // A config that says where NiTE2 is, naming no tracker, means NiTE2.
        assert_eq!(
            (k.driver, k.tracker),
            (
                crate::depth::Driver::OpenNi2,
                Some(crate::source::Tracker::Nite)
            )
        );
        let c = load(&format!(
            "{LAMP}\n[source]\nkind = \"kinect\"\ndriver = \"freenect\"\ndevice = \"1\"\n"
        ))
        .unwrap();
        let SourceSettings::Kinect(k) = c.source else {
            panic!("{:?}", c.source)
        };
        assert_eq!(k.driver, crate::depth::Driver::Freenect);
        assert_eq!(k.device.as_deref(), Some("1"));
        assert!(!k.half, "full frames unless the config says half");
        let c = load(&format!(
            "{LAMP}\n[source]\nkind = \"kinect\"\ndriver = \"freenect\"\ntracker_resolution = \"half\"\n"
        ))
        .unwrap();
        let SourceSettings::Kinect(k) = c.source else {
            panic!("{:?}", c.source)
        };
        assert!(k.half);
        // A depth file's replay is tracked as a sensor is: whom to follow, mirrored or not.
        let c = load(&format!(
            "{LAMP}\n[source]\nkind = \"replay\"\nfile = \"desk.rdepth\"\nfollow = \"nearest\"\nmirror = true\n"
        ))
        .unwrap();
        let SourceSettings::Replay(r) = &c.source else {
            panic!("{:?}", c.source)
        };
        assert_eq!((r.follow, r.mirror, r.half), (Follow::Nearest, true, false));
        assert!(
            c.source.describe().ends_with(
                "tracker = \"rigmap\", tracker_resolution = \"full\", follow = \"nearest\", mirror = true"
            ),
            "{}",
            c.source.describe()
        );

        for (source, expect) in [
            (
                "kind = \"kinekt\"",
                "c.toml:13: source.kind = \"kinekt\": expected \"demo\"",
            ),
            ("kind = \"demo\"\nfile = \"x\"", "c.toml:14: source.file"),
            (
                "kind = \"replay\"",
                "source.file = (missing): a replay needs the file",
            ),
            (
                "kind = \"osc\"\nnite = \"x\"",
                "source.nite = …: is not a setting of a osc source",
            ),
            (
                "kind = \"osc\"\nbind = \"7110\"",
                "source.bind = \"7110\": expected an address and port",
            ),
            (
                "kind = \"osc\"\nformat = \"tuio\"",
                "source.format = \"tuio\"",
            ),
            (
                "kind = \"osc\"\nfollow = \"last\"",
                "source.follow = \"last\"",
            ),
            (
                "kind = \"kinect\"\ntilt_deg = 45.0",
                "source.tilt_deg = 45: must be between -31 and 31",
            ),
            (
                "kind = \"kinect\"\ndriver = \"libusb\"",
                "c.toml:14: source.driver = \"libusb\": expected \"openni2\" or \"freenect\"",
            ),
            (
                "kind = \"kinect\"\ndriver = \"freenect\"\ndevice = \"freenect://0\"",
                "source.device = \"freenect://0\": libfreenect numbers its Kinects",
            ),
            (
                "kind = \"kinect\"\ndriver = \"freenect\"\ntracker = \"nite\"",
                "source.tracker = \"nite\": NiTE2 tracks only OpenNI2 devices",
            ),
            (
                "kind = \"osc\"\ndriver = \"freenect\"",
                "source.driver = …: is not a setting of a osc source",
            ),
            (
                "kind = \"kinect\"\ntracker_resolution = \"quarter\"",
                "source.tracker_resolution = \"quarter\": expected \"full\" or \"half\"",
            ),
            (
                "kind = \"kinect\"\ntracker = \"nite\"\ntracker_resolution = \"half\"",
                "source.tracker_resolution = \"half\": NiTE2 tracks at the sensor's resolution",
            ),
            (
                "kind = \"osc\"\ntracker_resolution = \"half\"",
                "source.tracker_resolution = …: is not a setting of a osc source",
            ),
            (
                "kind = \"replay\"\nfile = \"clip.bvh\"\nfollow = \"nearest\"",
                "c.toml:15: source.follow = …: clip.bvh is not depth frames",
            ),
            (
                "kind = \"replay\"\nfile = \"show.csv\"\ntracker_resolution = \"half\"",
                "source.tracker_resolution = …: show.csv is not depth frames",
            ),
            (
                "kind = \"replay\"\nfile = \"take.rdepth\"\nfollow = \"last\"",
                "source.follow = \"last\": expected \"first\", \"nearest\" or a user id",
            ),
            (
                "kind = \"replay\"\nfile = \"gone.jsonl\"",
                "gone.jsonl: cannot read the motion",
            ),
            (
                "kind = \"replay\"\nfile = \"x.mp4\"",
                "x.mp4: unknown motion format",
            ),
        ] {
            let err = error(&format!("{LAMP}\n[source]\n{source}\n"));
            assert!(err.contains(expect), "{source}: {err}");
        }
        let err = error(&format!(
            "[skeleton]\nprofile = \"kinect-v1\"\n{LAMP}\n[source]\nkind = \"kinect\"\n"
        ));
        assert!(
            err.starts_with("c.toml:2: skeleton.profile = \"kinect-v1\": the source (kinect) delivers nite frames"),
            "{err}"
        );
    }

    #[test]
    fn armature_file_and_inline_bones_conflict() {
        let err = error(
            "[armature]\nfile = \"x.toml\"\n[[armature.bone]]\nname = \"a\"\ntail = [0, 1, 0]\n",
        );
        assert!(err.starts_with("c.toml:2: armature.file"), "{err}");
    }

    #[test]
    fn missing_armature_file_is_named() {
        let err = error("[armature]\nfile = \"nowhere.glb\"\n");
        assert!(err.starts_with("nowhere.glb: cannot read"), "{err}");
    }
}
