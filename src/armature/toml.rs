//! The TOML armature format, for hand-built puppets (a puppet's servos are its bones) and for
//! armatures exported by rigmap's Blender add-on. The same `[armature]` table may stand in a
//! file of its own under `config/armatures/` or inline in a config.
//!
//! ```toml
//! [armature]
//! name = "lamp"        # default: the file name
//! up = "z"             # "z": Blender's axes (Z up, facing −Y), the default; "y": glTF's
//!
//! [[armature.bone]]
//! name = "base"
//! head = [0.0, 0.0, 0.0]     # default: the parent's tail, or the origin
//! tail = [0.0, 0.0, 0.1]     # or: length = 0.1 and direction = [0, 0, 1]
//! roll_deg = 0.0             # Blender's roll
//! rotate = "z"               # free rotation axes (default "xyz"); or lock = "xy"; or dof = 1
//! limits_deg = { z = [-90.0, 90.0] }
//! translate = false
//! rotation_mode = "XYZ"      # Blender's: an Euler order for the output angles, or QUATERNION
//! ```
//!
//! Degrees of freedom: a bone with none of `rotate`, `lock`, `dof`, `limits_deg`, `translate`
//! is assumed to rotate freely about all three axes and not to translate (`inferred`). `dof =
//! n` frees the first n of X, Z, Y (bend, side bend, twist: the order in which joints usually
//! gain freedom). `limits_deg` limits the listed axes, which must be free.

use std::path::Path;

use nalgebra::{Point3, Vector3};
use serde::Deserialize;
use toml::Spanned;

use super::{
    Armature, ArmatureError, AxisMotion, BoneSpec, Location, Motion, blender_bone_frame,
    blender_to_armature,
};

/// The `[armature]` table as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawArmature {
    /// A `.toml`, `.gltf` or `.glb` file holding the armature, relative to the config.
    pub file: Option<Spanned<String>>,
    /// The glTF skin to use when the file has several (by name).
    pub skin: Option<String>,
    pub name: Option<String>,
    pub up: Option<Spanned<String>>,
    #[serde(default)]
    pub bone: Vec<RawBone>,
}

/// One `[[armature.bone]]` entry as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBone {
    pub name: Spanned<String>,
    pub parent: Option<String>,
    pub head: Option<[f64; 3]>,
    pub tail: Option<[f64; 3]>,
    pub length: Option<f64>,
    pub direction: Option<[f64; 3]>,
    pub roll_deg: Option<f64>,
    pub rotate: Option<String>,
    pub lock: Option<String>,
    pub dof: Option<u8>,
    /// Boxed: most bones have none, and a big file holds every bone as written for a while.
    pub limits_deg: Option<Box<RawPerAxis>>,
    pub translate: Option<bool>,
    /// Blender's rotation mode: `XYZ` ... `ZYX`, `QUATERNION`, `AXIS_ANGLE`.
    pub rotation_mode: Option<String>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
/// A range of degrees per axis, as `limits_deg` and `[retarget.bone] remap_deg` write them.
pub struct RawPerAxis {
    pub x: Option<[f64; 2]>,
    pub y: Option<[f64; 2]>,
    pub z: Option<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmatureFile {
    armature: RawArmature,
}

/// Files with more bones than this are parsed bone by bone (see [`parse_bones_apart`]).
const BONES_APART_ABOVE: usize = 1000;

/// Why a TOML text did not parse: the byte offset in the whole text where known, and TOML's
/// message.
#[derive(Debug, Clone)]
pub struct ParseFailure {
    pub offset: Option<usize>,
    pub message: String,
}

impl ParseFailure {
    fn of(e: &::toml::de::Error) -> ParseFailure {
        ParseFailure {
            offset: e.span().map(|s| s.start),
            message: e.message().trim().to_string(),
        }
    }
}

/// Parses a config or armature file. One with more than [`BONES_APART_ABOVE`] bones in a
/// plain run of `[[armature.bone]]` tables is parsed a bone at a time: TOML's parser holds the
/// whole document as a tree before it gives a bone back, about 1.8 KB for every bone, which
/// for 10⁶ bones is gigabytes; bone by bone it is one bone's tree at a time. The rest of the
/// document, without the bones' run (blanked byte for byte where tables follow it, so their
/// offsets and lines stay as written), is parsed as usual; `bones` then receives them. Anything unusual in the run (another table
/// header, a bone that does not parse alone) and the whole text is parsed as one, as for
/// small files, so its errors are TOML's own.
pub fn parse_bones_apart<T: serde::de::DeserializeOwned>(
    source: &str,
    bones: impl FnOnce(&mut T) -> Option<&mut Vec<RawBone>>,
) -> Result<T, ParseFailure> {
    let whole = || ::toml::from_str::<T>(source).map_err(|e| ParseFailure::of(&e));
    let is_bone = |l: &str| l.trim() == "[[armature.bone]]";
    if source
        .lines()
        .filter(|l| is_bone(l))
        .take(BONES_APART_ABOVE + 1)
        .count()
        <= BONES_APART_ABOVE
    {
        return whole();
    }
    // The run: from the first bone header to the first other table header after it.
    let mut starts = Vec::new();
    let mut end = source.len();
    let mut offset = 0;
    for line in source.split_inclusive('\n') {
        let t = line.trim();
        if is_bone(line) {
            starts.push(offset);
        } else if !starts.is_empty() && t.starts_with('[') {
            end = offset;
            break;
        }
        offset += line.len();
    }
    let mut parsed = Vec::with_capacity(starts.len());
    for (k, &start) in starts.iter().enumerate() {
        let stop = starts.get(k + 1).copied().unwrap_or(end);
        let header_len = source[start..].find('\n').map_or(stop - start, |n| n + 1);
        let body = &source[start + header_len..stop];
        let Ok(mut bone) = ::toml::from_str::<RawBone>(body) else {
            return whole();
        };
        let span = bone.name.span();
        let base = start + header_len;
        bone.name = Spanned::new(span.start + base..span.end + base, bone.name.into_inner());
        parsed.push(bone);
    }
    // Where tables follow the run, it is blanked byte for byte (so their offsets, and with them
    // the lines of their errors and spans, stay as written); where nothing follows, it is
    // simply left off, which spares the parser a document of blank lines.
    let rest = if end == source.len() {
        source[..starts[0]].to_string()
    } else {
        let mut rest = source.as_bytes().to_vec();
        for b in &mut rest[starts[0]..end] {
            if *b != b'\n' {
                *b = b' ';
            }
        }
        String::from_utf8(rest).map_err(|e| ParseFailure {
            offset: None,
            message: e.to_string(),
        })?
    };
    let mut value = ::toml::from_str::<T>(&rest).map_err(|e| ParseFailure::of(&e))?;
    match bones(&mut value) {
        Some(slot) if slot.is_empty() => *slot = parsed,
        // The rest named bones too (inline): the whole text, as written.
        _ => return whole(),
    }
    Ok(value)
}

/// A table that is a list (`[[armature.bone]]`, `[[output.osc]]`) written with single
/// brackets: TOML reads `[armature.bone]` as one table, and the error it gives ("invalid type:
/// map, expected a sequence") does not say what to write instead. The first such line of
/// `source` among `lists`, and what to say about it.
pub fn table_for_list(source: &str, lists: &[&str]) -> Option<(usize, String)> {
    source.lines().enumerate().find_map(|(n, l)| {
        let l = l.split('#').next().unwrap_or("").trim();
        let name = l.strip_prefix('[')?.strip_suffix(']')?.trim();
        (!name.starts_with('[') && lists.contains(&name)).then(|| {
            (
                n + 1,
                format!(
                    "[{name}] is a list of tables, one per entry: write [[{name}]] (double brackets)"
                ),
            )
        })
    })
}

/// 1-based line of a byte offset.
pub fn line_of(source: &str, offset: usize) -> usize {
    1 + source.as_bytes()[..offset.min(source.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// Line numbers for many offsets into one text: the newline positions, searched.
pub struct Lines {
    newlines: Vec<usize>,
}

impl Lines {
    pub fn new(source: &str) -> Lines {
        Lines {
            newlines: source
                .bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i)
                .collect(),
        }
    }

    /// 1-based line of a byte offset.
    pub fn line(&self, offset: usize) -> usize {
        1 + self.newlines.partition_point(|&nl| nl < offset)
    }
}

/// Loads an armature file (`[armature]` with inline bones).
pub fn load_file(path: &Path) -> Result<Armature, ArmatureError> {
    let source = std::fs::read_to_string(path).map_err(|source| ArmatureError::Io {
        path: path.into(),
        source,
    })?;
    if let Some((line, message)) = table_for_list(&source, &["armature.bone"]) {
        return Err(ArmatureError::Parse {
            at: Location::new(path, Some(line)),
            message,
        });
    }
    let file: ArmatureFile =
        parse_bones_apart(&source, |f: &mut ArmatureFile| Some(&mut f.armature.bone)).map_err(
            |e| ArmatureError::Parse {
                at: Location::new(path, e.offset.map(|o| line_of(&source, o))),
                message: e.message,
            },
        )?;
    if let Some(f) = &file.armature.file {
        return Err(ArmatureError::Parse {
            at: Location::new(path, Some(line_of(&source, f.span().start))),
            message:
                "armature.file: an armature file holds its bones itself; `file` belongs in a config"
                    .into(),
        });
    }
    let mut file = file;
    from_raw(&mut file.armature, &source, path)
}

/// Builds an armature from an inline `[armature]` table. `source` is the text it was parsed
/// from (for line numbers), `path` the file that holds it.
///
/// The bones are taken out of `raw` as they become specs, so that a big armature is never held
/// three times over (as written, as specs and as bones).
pub fn from_raw(
    raw: &mut RawArmature,
    source: &str,
    path: &Path,
) -> Result<Armature, ArmatureError> {
    let lines = Lines::new(source);
    let line = |s: &Spanned<String>| Some(lines.line(s.span().start));
    let blender_axes = match raw.up.as_ref().map(|u| u.get_ref().as_str()) {
        None | Some("z") => true,
        Some("y") => false,
        Some(other) => {
            return Err(ArmatureError::Parse {
                at: Location::new(path, raw.up.as_ref().and_then(line)),
                message: format!(
                    "armature.up = {other:?}: expected \"z\" (Blender's axes) or \"y\" (glTF's)"
                ),
            });
        }
    };
    let name = raw.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("armature")
            .to_string()
    });

    // Resolve heads and tails in the file's own axes. A head defaults to the parent's tail,
    // so resolve parents first; bones whose parent never resolves (missing, or a cycle) keep
    // the origin and are reported by `Armature::from_specs`.
    let n = raw.bone.len();
    let mut ends: Vec<Option<(Point3<f64>, Point3<f64>)>> = vec![None; n];
    let mut index = std::collections::HashMap::with_capacity(n);
    for (i, b) in raw.bone.iter().enumerate() {
        index.entry(b.name.get_ref().as_str()).or_insert(i);
    }
    let parent_of = |i: usize| {
        raw.bone[i]
            .parent
            .as_deref()
            .and_then(|p| index.get(p).copied())
    };
    let file_up = if blender_axes {
        Vector3::z()
    } else {
        Vector3::y()
    };
    // walked[i]: the start of the walk that last stepped on bone i, so a walk that comes back
    // to a bone of its own has found a cycle, in constant time per step.
    let mut walked = vec![usize::MAX; n];
    let mut pending = Vec::new();
    for start in 0..n {
        // Walk up to the first resolved ancestor (or a root, a missing parent, or a cycle),
        // then resolve back down. Each bone is resolved once, so all the walks are linear.
        pending.clear();
        let mut cur = Some(start);
        while let Some(i) = cur {
            if ends[i].is_some() || walked[i] == start {
                break;
            }
            walked[i] = start;
            pending.push(i);
            cur = parent_of(i);
        }
        for &i in pending.iter().rev() {
            let b = &raw.bone[i];
            let parent_end = parent_of(i).and_then(|j| ends[j]);
            ends[i] = Some(resolve_ends(b, parent_end, file_up, path, line(&b.name))?);
        }
    }

    let to_armature = if blender_axes {
        blender_to_armature()
    } else {
        nalgebra::UnitQuaternion::identity()
    };
    let mut specs = Vec::with_capacity(n);
    let bones = std::mem::take(&mut raw.bone);
    for (i, b) in bones.into_iter().enumerate() {
        let at = line(&b.name);
        let (head, tail) = match ends[i] {
            Some(e) => e,
            None => resolve_ends(&b, None, file_up, path, at)?,
        };
        // Roll is Blender's, so build the frame in Blender's axes.
        let dir_file = tail - head;
        let dir_blender = if blender_axes {
            dir_file
        } else {
            blender_to_armature().inverse() * dir_file
        };
        let roll_deg = b.roll_deg.unwrap_or(0.0);
        check_finite(&[roll_deg], "roll_deg", &b, path, at)?;
        let frame = blender_to_armature() * blender_bone_frame(&dir_blender, roll_deg.to_radians());
        let motion = motion(&b, path, at)?;
        let euler = rotation_mode(&b, path, at)?;
        specs.push(BoneSpec {
            name: b.name.into_inner(),
            parent: b.parent,
            head: to_armature * head,
            tail: to_armature * tail,
            rest: frame,
            motion,
            euler,
            line: at,
        });
    }
    Armature::from_specs(name, path, specs, Vec::new())
}

/// `rotation_mode`: Blender's name for it. An Euler order, or a quaternion or axis-angle mode
/// (no Euler order of its own).
fn rotation_mode(
    b: &RawBone,
    path: &Path,
    at: Option<usize>,
) -> Result<Option<crate::rotation::euler::EulerOrder>, ArmatureError> {
    match b.rotation_mode.as_deref() {
        None | Some("QUATERNION" | "AXIS_ANGLE") => Ok(None),
        Some(m) => crate::rotation::euler::EulerOrder::from_name(m).map(Some).ok_or_else(|| {
            invalid(b, path, at, "rotation_mode", format!("{m:?}"), "expected QUATERNION, AXIS_ANGLE or an Euler order (XYZ, XZY, YXZ, YZX, ZXY, ZYX)")
        }),
    }
}

fn invalid(
    b: &RawBone,
    path: &Path,
    at: Option<usize>,
    key: &str,
    value: String,
    reason: &str,
) -> ArmatureError {
    ArmatureError::InvalidBone(Box::new(super::InvalidBone {
        at: Location::new(path, at),
        bone: b.name.get_ref().clone(),
        key: key.into(),
        value,
        reason: reason.into(),
    }))
}

fn check_finite(
    values: &[f64],
    key: &str,
    b: &RawBone,
    path: &Path,
    at: Option<usize>,
) -> Result<(), ArmatureError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(invalid(
            b,
            path,
            at,
            key,
            format!("{values:?}"),
            "must be finite numbers",
        ))
    }
}

fn resolve_ends(
    b: &RawBone,
    parent: Option<(Point3<f64>, Point3<f64>)>,
    file_up: Vector3<f64>,
    path: &Path,
    at: Option<usize>,
) -> Result<(Point3<f64>, Point3<f64>), ArmatureError> {
    let head = match b.head {
        Some(h) => {
            check_finite(&h, "head", b, path, at)?;
            Point3::from(h)
        }
        None => parent.map(|(_, t)| t).unwrap_or_else(Point3::origin),
    };
    let tail = match (b.tail, b.length) {
        (Some(_), Some(_)) => {
            return Err(invalid(
                b,
                path,
                at,
                "length",
                format!("{}", b.length.unwrap_or(0.0)),
                "give either tail or length, not both",
            ));
        }
        (Some(t), None) => {
            if b.direction.is_some() {
                return Err(invalid(
                    b,
                    path,
                    at,
                    "direction",
                    format!("{:?}", b.direction.unwrap_or_default()),
                    "direction goes with length, not with tail",
                ));
            }
            check_finite(&t, "tail", b, path, at)?;
            Point3::from(t)
        }
        (None, Some(length)) => {
            if !(length.is_finite() && length > 0.0) {
                return Err(invalid(
                    b,
                    path,
                    at,
                    "length",
                    format!("{length}"),
                    "must be a positive number of metres",
                ));
            }
            let dir = match b.direction {
                Some(d) => {
                    check_finite(&d, "direction", b, path, at)?;
                    Vector3::from(d)
                }
                None => parent.map(|(h, t)| t - h).unwrap_or(file_up),
            };
            let norm = dir.norm();
            if norm < 1e-12 {
                return Err(invalid(
                    b,
                    path,
                    at,
                    "direction",
                    format!("{:?}", dir.as_slice()),
                    "must not be zero",
                ));
            }
            head + dir / norm * length
        }
        (None, None) => {
            return Err(invalid(
                b,
                path,
                at,
                "tail",
                "(missing)".into(),
                "a bone needs a tail, or a length (with a direction)",
            ));
        }
    };
    Ok((head, tail))
}

fn axes(
    spec: &str,
    key: &str,
    b: &RawBone,
    path: &Path,
    at: Option<usize>,
) -> Result<[bool; 3], ArmatureError> {
    let mut set = [false; 3];
    for c in spec.chars() {
        let i = match c.to_ascii_lowercase() {
            'x' => 0,
            'y' => 1,
            'z' => 2,
            _ => {
                return Err(invalid(
                    b,
                    path,
                    at,
                    key,
                    format!("{spec:?}"),
                    "expected a combination of the axes x, y and z, such as \"xz\"",
                ));
            }
        };
        if set[i] {
            return Err(invalid(
                b,
                path,
                at,
                key,
                format!("{spec:?}"),
                "names an axis twice",
            ));
        }
        set[i] = true;
    }
    Ok(set)
}

fn motion(b: &RawBone, path: &Path, at: Option<usize>) -> Result<Motion, ArmatureError> {
    let given = [b.rotate.is_some(), b.lock.is_some(), b.dof.is_some()];
    if given.iter().filter(|&&g| g).count() > 1 {
        return Err(invalid(
            b,
            path,
            at,
            "rotate",
            format!("{:?}", b.rotate.clone().unwrap_or_default()),
            "give only one of rotate, lock and dof",
        ));
    }
    let mut free = [true; 3];
    if let Some(r) = &b.rotate {
        free = axes(r, "rotate", b, path, at)?;
    }
    if let Some(l) = &b.lock {
        let locked = axes(l, "lock", b, path, at)?;
        free = [!locked[0], !locked[1], !locked[2]];
    }
    if let Some(dof) = b.dof {
        if dof > 3 {
            return Err(invalid(
                b,
                path,
                at,
                "dof",
                dof.to_string(),
                "a bone has at most 3 rotational degrees of freedom",
            ));
        }
        // X, Z, Y: bend, side bend, twist.
        free = [dof >= 1, dof >= 3, dof >= 2];
    }
    let mut rotation = free.map(|f| {
        if f {
            AxisMotion::Free
        } else {
            AxisMotion::Locked
        }
    });
    if let Some(limits) = &b.limits_deg {
        for (i, (axis, lim)) in [("x", limits.x), ("y", limits.y), ("z", limits.z)]
            .into_iter()
            .enumerate()
        {
            let Some([min_deg, max_deg]) = lim else {
                continue;
            };
            let key = format!("limits_deg.{axis}");
            let value = format!("[{min_deg}, {max_deg}]");
            if !free[i] {
                return Err(invalid(
                    b,
                    path,
                    at,
                    &key,
                    value,
                    "limits an axis that is locked",
                ));
            }
            if !(min_deg.is_finite() && max_deg.is_finite()) {
                return Err(invalid(
                    b,
                    path,
                    at,
                    &key,
                    value,
                    "must be finite numbers of degrees",
                ));
            }
            if min_deg >= max_deg {
                return Err(invalid(b, path, at, &key, value, "min must be below max"));
            }
            if min_deg < -180.0 || max_deg > 180.0 {
                return Err(invalid(
                    b,
                    path,
                    at,
                    &key,
                    value,
                    "limits must lie within -180..180 degrees",
                ));
            }
            rotation[i] = AxisMotion::Limited { min_deg, max_deg };
        }
    }
    let translate = b.translate.unwrap_or(false);
    let inferred = !(given.iter().any(|&g| g) || b.limits_deg.is_some() || b.translate.is_some());
    Ok(Motion {
        rotation,
        translate,
        inferred,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Big files are parsed a bone at a time; what comes of it, and the line numbers in its
    /// errors, are as for a file parsed whole.
    #[test]
    fn big_files_parse_bone_by_bone_with_the_same_result_and_lines() {
        use crate::armature::synthetic::{Shape, toml_file};
        let dir = std::env::temp_dir().join(format!("rigmap-bones-apart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let n = BONES_APART_ABOVE + 500;
        let text = format!(
            "# a comment first\n{}\n[other]\nx = 1\n",
            toml_file(n, Shape::Chain)
        );
        // The [other] table after the bones is not part of the run; the armature file refuses it
        // by name, as it would when parsed whole.
        let path = dir.join("big.toml");
        std::fs::write(&path, &text).unwrap();
        let e = load_file(&path).unwrap_err().to_string();
        assert!(e.contains("unknown field `other`"), "{e}");
        let text = format!("# a comment first\n{}", toml_file(n, Shape::Chain));
        std::fs::write(&path, &text).unwrap();
        let apart = load_file(&path).unwrap();
        let whole = parse(&text).unwrap();
        assert_eq!(apart.bones.len(), n);
        for (a, w) in apart.bones.iter().zip(&whole.bones) {
            assert_eq!(
                (&a.name, a.parent, a.head, a.tail, a.line),
                (&w.name, w.parent, w.head, w.tail, w.line)
            );
        }
        // A value wrong for rigmap (found after parsing) names its bone's own line ...
        let bad = text.replacen(
            "name = \"b700\"\nparent = \"b699\"\nlength = 0.01",
            "name = \"b700\"\nparent = \"b699\"\nlength = -1.0",
            1,
        );
        std::fs::write(&path, &bad).unwrap();
        let line = 1 + bad[..bad.find("name = \"b700\"").unwrap()]
            .matches('\n')
            .count();
        let e = load_file(&path).unwrap_err().to_string();
        assert!(
            e.contains(&format!("big.toml:{line}: bone \"b700\"")),
            "{e} (line {line})"
        );
        // ... and so does TOML's own error, from the whole text.
        let bad = text.replacen(
            "name = \"b900\"\nparent = \"b899\"\nlength = 0.01",
            "name = \"b900\"\nparent = \"b899\"\nlength = [",
            1,
        );
        std::fs::write(&path, &bad).unwrap();
        let e = load_file(&path).unwrap_err().to_string();
        let whole = parse(&bad).unwrap_err().to_string();
        assert_eq!(
            e.strip_prefix(&path.display().to_string()),
            whole.strip_prefix("a.toml"),
            "{e} vs {whole}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    fn parse(text: &str) -> Result<Armature, ArmatureError> {
        let file: ArmatureFile = ::toml::from_str(text).map_err(|e| ArmatureError::Parse {
            at: Location::new(
                Path::new("a.toml"),
                e.span().map(|s| line_of(text, s.start)),
            ),
            message: e.message().trim().to_string(),
        })?;
        let mut file = file;
        from_raw(&mut file.armature, text, Path::new("a.toml"))
    }

    #[test]
    fn heads_default_to_parent_tails_and_axes_convert() {
        let a = parse(
            r#"
[armature]
name = "stick"
[[armature.bone]]
name = "root"
tail = [0.0, 0.0, 1.0]
[[armature.bone]]
name = "tip"
parent = "root"
length = 0.5
"#,
        )
        .unwrap();
        assert_eq!(a.name, "stick");
        let tip = &a.bones[1];
        // Blender (0, 0, 1.5) is armature (0, 1.5, 0): Z up becomes Y up.
        assert_relative_eq!(tip.head, Point3::new(0.0, 1.0, 0.0), epsilon = 1e-12);
        assert_relative_eq!(tip.tail, Point3::new(0.0, 1.5, 0.0), epsilon = 1e-12);
        assert_relative_eq!(tip.rest * Vector3::y(), Vector3::y(), epsilon = 1e-12);
        assert!(tip.motion.inferred);
        assert_eq!(tip.motion.rotation_dof(), 3);
    }

    #[test]
    fn children_may_come_before_parents() {
        let a = parse(
            r#"
[armature]
[[armature.bone]]
name = "b"
parent = "a"
length = 1.0
[[armature.bone]]
name = "a"
tail = [1.0, 0.0, 0.0]
"#,
        )
        .unwrap();
        assert_eq!(a.bones[0].name, "a");
        assert_relative_eq!(a.bones[1].tail, Point3::new(2.0, 0.0, 0.0), epsilon = 1e-12);
    }

    #[test]
    fn rotation_modes_are_blenders() {
        let text = "[armature]\n[[armature.bone]]\nname = \"a\"\ntail = [0, 0, 1]\nrotation_mode = \"YZX\"\n[[armature.bone]]\nname = \"b\"\nparent = \"a\"\nlength = 1.0\nrotation_mode = \"QUATERNION\"\n";
        let a = parse(text).unwrap();
        assert_eq!(
            a.bones[0].euler,
            Some(crate::rotation::euler::EulerOrder::Yzx)
        );
        assert_eq!(a.bones[1].euler, None);
        let err = parse(&text.replace("\"YZX\"", "\"ZZZ\""))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(
                "rotation_mode = \"ZZZ\": expected QUATERNION, AXIS_ANGLE or an Euler order"
            ),
            "{err}"
        );
    }

    #[test]
    fn motion_from_rotate_lock_dof_and_limits() {
        let a = parse(
            r#"
[armature]
up = "y"
[[armature.bone]]
name = "hinge"
tail = [0.0, 1.0, 0.0]
rotate = "x"
limits_deg = { x = [-10.0, 120.0] }
[[armature.bone]]
name = "no_twist"
parent = "hinge"
length = 1.0
lock = "y"
[[armature.bone]]
name = "two"
parent = "no_twist"
length = 1.0
dof = 2
[[armature.bone]]
name = "slider"
parent = "two"
length = 1.0
dof = 0
translate = true
"#,
        )
        .unwrap();
        let m = |i: usize| a.bones[i].motion;
        assert_eq!(
            m(0).rotation[0],
            AxisMotion::Limited {
                min_deg: -10.0,
                max_deg: 120.0
            }
        );
        assert_eq!(m(0).rotation_dof(), 1);
        assert!(!m(0).inferred);
        assert_eq!(
            m(1).rotation,
            [AxisMotion::Free, AxisMotion::Locked, AxisMotion::Free]
        );
        // dof = 2 frees bend (X) and side bend (Z), not twist (Y).
        assert_eq!(
            m(2).rotation,
            [AxisMotion::Free, AxisMotion::Locked, AxisMotion::Free]
        );
        assert_eq!(m(3).kind(), super::super::MotionKind::TranslatesOnly);
    }

    #[test]
    fn errors_name_file_line_bone_and_value() {
        let err = parse(
            "[armature]\n[[armature.bone]]\nname = \"a\"\ntail = [0.0, 1.0, 0.0]\nlimits_deg = { x = [90.0, -30.0] }\n",
        )
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "a.toml:3: bone \"a\": limits_deg.x = [90, -30]: min must be below max"
        );

        let err = parse("[armature]\n[[armature.bone]]\nname = \"a\"\n").unwrap_err();
        assert!(
            err.to_string().starts_with("a.toml:3: bone \"a\": tail"),
            "{err}"
        );

        let err = parse(
            "[armature]\n[[armature.bone]]\nname = \"a\"\ntail = [0, 1, 0]\nrotate = \"xw\"\n",
        )
        .unwrap_err();
        assert!(err.to_string().contains("rotate = \"xw\""), "{err}");

        let err =
            parse("[armature]\n[[armature.bone]]\nname = \"a\"\ntial = [0, 1, 0]\n").unwrap_err();
        assert!(err.to_string().starts_with("a.toml:4:"), "{err}");
        assert!(err.to_string().contains("tial"), "{err}");

        let err =
            parse("[armature]\nup = \"x\"\n[[armature.bone]]\nname = \"a\"\ntail = [0, 1, 0]\n")
                .unwrap_err();
        assert!(
            err.to_string().starts_with("a.toml:2: armature.up = \"x\""),
            "{err}"
        );

        let err = parse("[armature]\n[[armature.bone]]\nname = \"a\"\ntail = [0, 1, 0]\ndof = 2\nlock = \"x\"\n").unwrap_err();
        assert!(err.to_string().contains("only one of"), "{err}");

        let err =
            parse("[armature]\n[[armature.bone]]\nname = \"a\"\nlength = -1.0\n").unwrap_err();
        assert!(err.to_string().contains("positive"), "{err}");
    }

    #[test]
    fn line_numbers() {
        let lines = Lines::new("a\nb\nc");
        for (offset, line) in [(0, 1), (1, 1), (2, 2), (4, 3), (99, 3)] {
            assert_eq!(line_of("a\nb\nc", offset), line);
            assert_eq!(lines.line(offset), line);
        }
    }
}
