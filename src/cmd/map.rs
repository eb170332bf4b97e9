//! `rigmap map`: compute the mapping for an armature and show it.
//!
//! # Format
//!
//! `rigmap map [--skeleton PROFILE] [--json] [--svg FILE] [--explain BONE] [--write CONFIG]
//! <armature file or config>`
//!
//! - the argument is a config (`config/rigmap.toml`), an armature file on its own
//!   (`config/armatures/dog.toml`) or a glTF file (`.gltf`, `.glb`);
//! - prints the mapping table (or, with `--json`, the JSON document of [`crate::mapping::json`]);
//! - `--explain BONE` tells why a bone went where it went, and what the runner-up was;
//! - `--svg FILE` draws both skeletons with each mapped pair in one colour;
//! - `--write CONFIG` pins the result in `[mapping.pin]` of CONFIG, keeping its comments and
//!   layout (CONFIG is created when it does not exist).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::config::{Config, Overrides};
use crate::mapping::{self, Mapping, explain, json, svg};
use crate::skeleton::Profile;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The armature file (.toml, .gltf, .glb) or a rigmap config.
    pub input: PathBuf,
    /// Human skeleton profile: kinect-v1, nite or kinect-v2 (default: the config's, else kinect-v1).
    #[arg(long, value_parser = parse_profile)]
    pub skeleton: Option<Profile>,
    /// Print the mapping as one JSON document instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Draw the mapping as an SVG picture into FILE.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// Explain why this armature bone went where it went.
    #[arg(long, value_name = "BONE")]
    pub explain: Option<String>,
    /// Pin the result into the [mapping.pin] table of CONFIG (created if missing).
    #[arg(long, value_name = "CONFIG")]
    pub write: Option<PathBuf>,
}

pub fn parse_profile(s: &str) -> Result<Profile, String> {
    Profile::from_name(s).ok_or_else(|| {
        format!(
            "unknown skeleton profile {s:?} (expected {})",
            Profile::ALL.map(|p| p.name()).join(", ")
        )
    })
}

pub fn run(args: &Args) -> Result<()> {
    let config = Config::load(
        &args.input,
        &Overrides {
            profile: args.skeleton,
            ..Overrides::default()
        },
    )?;
    for note in &config.armature.notes {
        eprintln!("note: {note}");
    }
    let m = mapping::map(
        &config.armature,
        config.profile.skeleton(),
        &config.mapping,
        &config.choices,
    );
    let explained = match &args.explain {
        Some(bone) => {
            let i = config.armature.bone_index(bone).with_context(|| {
                format!(
                    "--explain {bone:?}: no such bone in {} (bones: {})",
                    config.armature.path.display(),
                    m.armature.names.join(", ")
                )
            })?;
            Some(explain::explain(&m, i))
        }
        None => None,
    };
    if args.json {
        let mut out = std::io::BufWriter::new(std::io::stdout().lock());
        // As an io::Error, so that a closed pipe ends quietly like other Unix tools.
        json::write_json(&m, &config.armature.name, &mut out).map_err(std::io::Error::from)?;
        writeln!(out)?;
        out.flush()?;
        if let Some(e) = explained {
            eprint!("{e}");
        }
    } else {
        println!(
            "{} → {} ({} bones, {} mapped)",
            config.profile,
            config.armature.name,
            m.armature.len(),
            m.pairs.len()
        );
        print!("{}", explain::table(&m));
        if let Some(e) = explained {
            print!("\n{e}");
        }
    }
    if let Some(file) = &args.svg {
        std::fs::write(file, svg::to_svg(&m, &config.armature.name))
            .with_context(|| format!("cannot write {}", file.display()))?;
        eprintln!("wrote {}", file.display());
    }
    if let Some(target) = &args.write {
        let n = write_pins(&config, &m, target)?;
        eprintln!("pinned {n} bones in {}", target.display());
    }
    Ok(())
}

/// Writes the mapping into `[mapping.pin]` of `target`, keeping the rest of the file as it is.
/// Returns how many bones were pinned.
pub fn write_pins(config: &Config, m: &Mapping, target: &Path) -> Result<usize> {
    let text = match std::fs::read_to_string(target) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => new_config(config, target)?,
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", target.display())),
    };
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .with_context(|| format!("{}: not valid TOML", target.display()))?;
    let mapping = doc
        .entry("mapping")
        .or_insert_with(|| toml_edit::Item::Table(toml_edit::Table::new()))
        .as_table_mut()
        .with_context(|| format!("{}: `mapping` is not a table", target.display()))?;
    let pin = mapping
        .entry("pin")
        .or_insert_with(|| {
            let mut t = toml_edit::Table::new();
            t.decor_mut().set_prefix(
                "\n# Pinned by `rigmap map --write`: these pairs override the scorer. Edit freely;\n# \"\" leaves a bone unmapped.\n",
            );
            toml_edit::Item::Table(t)
        })
        .as_table_mut()
        .with_context(|| format!("{}: `mapping.pin` is not a table", target.display()))?;
    pin.clear();
    for (i, name) in m.armature.names.iter().enumerate() {
        let human = m
            .pair_of(i)
            .map_or("", |p| m.human.names[p.human_bone].as_str());
        pin.insert(name, toml_edit::value(human));
    }
    // Check that the result loads with the same armature before replacing anything.
    let out = doc.to_string();
    let check = Config::from_str(&out, target, &Overrides::default())
        .with_context(|| format!("the pinned config {} would not load", target.display()))?;
    if check.armature.bones.len() != config.armature.bones.len() {
        bail!(
            "{} names a different armature than {}",
            target.display(),
            config.path.display()
        );
    }
    std::fs::write(target, out).with_context(|| format!("cannot write {}", target.display()))?;
    Ok(m.armature.names.len())
}

/// A new config for `target` that names the armature file.
fn new_config(config: &Config, target: &Path) -> Result<String> {
    // `[armature] file` accepts an armature file, or a glTF; a config whose bones are inline
    // in it is an armature file too, since the loader reads only its [armature] table.
    let arm = &config.armature.path;
    let base = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let rel = pathdiff::diff_paths(abs(arm), abs(base)).unwrap_or_else(|| abs(arm));
    Ok(format!(
        "# rigmap config written by `rigmap map --write`.\n\n[skeleton]\nprofile = \"{}\"\n\n[armature]\nfile = {}\n",
        config.profile,
        toml_edit::value(rel.to_string_lossy().as_ref())
            .to_string()
            .trim()
    ))
}
