//! Armature loading errors. Each names the file, the line where the format has lines, the bone
//! and the offending value.

use std::fmt;
use std::path::{Path, PathBuf};

/// A place in a file: `path` or `path:line`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    pub path: PathBuf,
    pub line: Option<usize>,
}

impl Location {
    pub fn new(path: &Path, line: Option<usize>) -> Location {
        Location {
            path: path.into(),
            line,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{line}", self.path.display()),
            None => write!(f, "{}", self.path.display()),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ArmatureError {
    #[error("{}: cannot read the armature: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{at}: {message}")]
    Parse { at: Location, message: String },
    #[error(
        "{}: unsupported armature format (expected .toml, .gltf or .glb)",
        path.display()
    )]
    UnsupportedFormat { path: PathBuf },
    #[error("{}: the armature has no bones", path.display())]
    Empty { path: PathBuf },
    #[error("{at}: bone {name:?} is defined twice (first at {first})")]
    DuplicateBone {
        at: Location,
        name: String,
        first: Location,
    },
    #[error("{at}: bone {bone:?}: parent {parent:?} is not a bone of this armature")]
    MissingParent {
        at: Location,
        bone: String,
        parent: String,
    },
    #[error("{}: the parents of bones {} form a cycle", path.display(), quoted(bones))]
    Cycle { path: PathBuf, bones: Vec<String> },
    #[error("{0}")]
    InvalidBone(Box<InvalidBone>),
    #[error("{}: the glTF file has no skin, so no armature (export it with its armature)", path.display())]
    NoSkin { path: PathBuf },
    #[error("{}: no skin named {name:?}; the file has {}", path.display(), quoted(available))]
    SkinNotFound {
        path: PathBuf,
        name: String,
        available: Vec<String>,
    },
}

/// A bone whose value is wrong: where, which bone, which key, the value, and why.
#[derive(Debug, thiserror::Error)]
#[error("{at}: bone {bone:?}: {key} = {value}: {reason}")]
pub struct InvalidBone {
    pub at: Location,
    pub bone: String,
    pub key: String,
    pub value: String,
    pub reason: String,
}

fn quoted(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("{n:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}
