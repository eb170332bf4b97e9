//! `rigmap map --json`: the mapping as one JSON document. Other tools (the Blender add-on,
//! scripts) read it, so these keys are stable:
//!
//! ```text
//! {
//!   "profile": "kinect-v1",
//!   "armature": "dog",
//!   "settings": {"iterations": 11, "similarity_weight": 0.5, ...every [mapping] weight},
//!   "mapping": [{"armature_bone", "human_bone", "human_group", "score", "spread", "pinned"}],
//!   "unmapped": [{"armature_bone", "reason", "detail"}],
//!   "armature_bones": [{"name", "parent", "side", "chain", "dof", "role"}],
//!   "human_bones": [{"name", "parent", "group"}],
//!   "matrices": {"similarity": M, "constraints": M, "chain": M, "hang": M, "names": M, "symmetry": M,
//!                "preferences": M, "final": M}
//! }
//! ```
//!
//! Each M is `{"rows": [armature bone names], "cols": [human bone names], "values": [[..]]}`
//! (rows × cols); forbidden pairs are `null` in `constraints` and `final`. `side` is `"L"`,
//! `"R"` or `null`; a group is one of `body`, `arm.L`, `arm.R`, `leg.L`, `leg.R`; `reason` is
//! one of `pinned`, `incompatible`, `no-positive-score`, `limb-taken`, `outscored`, `helper`,
//! `unsided`;
//! `role` is `helper` for a bone set aside as a helper (see [`super::helpers`]), else `body`.

use serde::Serialize;

use super::{Mapping, MappingSettings, Reason};
use crate::side::Side;
use crate::skeleton::Group;

#[derive(Serialize)]
struct Doc<'a> {
    profile: &'static str,
    armature: &'a str,
    settings: SettingsDoc,
    mapping: Vec<PairDoc<'a>>,
    unmapped: Vec<UnmappedDoc<'a>>,
    armature_bones: Vec<ArmatureBoneDoc<'a>>,
    human_bones: Vec<HumanBoneDoc<'a>>,
    matrices: MatricesDoc<'a>,
}

#[derive(Serialize)]
struct SettingsDoc {
    iterations: u32,
    similarity_weight: f64,
    dof_penalty: f64,
    chain_root_bonus: f64,
    chain_tip_bonus: f64,
    attach_weight: f64,
    chain_length_weight: f64,
    hang_weight: f64,
    name_weight: f64,
    preference_weight: f64,
    symmetry_same: f64,
    symmetry_opposite: f64,
    exclusive_limbs: bool,
    spread: bool,
    spread_trunk: bool,
}

impl From<&MappingSettings> for SettingsDoc {
    fn from(s: &MappingSettings) -> SettingsDoc {
        SettingsDoc {
            iterations: s.iterations,
            similarity_weight: s.similarity_weight,
            dof_penalty: s.dof_penalty,
            chain_root_bonus: s.chain_root_bonus,
            chain_tip_bonus: s.chain_tip_bonus,
            attach_weight: s.attach_weight,
            chain_length_weight: s.chain_length_weight,
            hang_weight: s.hang_weight,
            name_weight: s.name_weight,
            preference_weight: s.preference_weight,
            symmetry_same: s.symmetry_same,
            symmetry_opposite: s.symmetry_opposite,
            exclusive_limbs: s.exclusive_limbs,
            spread: s.spread,
            spread_trunk: s.spread_trunk,
        }
    }
}

#[derive(Serialize)]
struct PairDoc<'a> {
    armature_bone: &'a str,
    human_bone: &'a str,
    human_group: Group,
    score: f64,
    spread: bool,
    pinned: bool,
}

#[derive(Serialize)]
struct UnmappedDoc<'a> {
    armature_bone: &'a str,
    reason: &'static str,
    detail: String,
}

#[derive(Serialize)]
struct ArmatureBoneDoc<'a> {
    name: &'a str,
    parent: Option<&'a str>,
    side: Option<Side>,
    chain: &'a str,
    dof: u8,
    /// `"helper"` for a helper bone (an IK or pole target, a control, a root), else `"body"`.
    role: &'static str,
}

#[derive(Serialize)]
struct HumanBoneDoc<'a> {
    name: &'a str,
    parent: Option<&'a str>,
    group: Group,
}

#[derive(Serialize)]
#[serde(bound = "")]
struct MatrixDoc<'a, F: Fn(usize, usize) -> Option<f64>> {
    rows: &'a [String],
    cols: &'a [String],
    values: Values<F>,
}

/// A matrix's values, produced row by row while they are written: the document of a
/// 10⁶-bone armature holds 90 million of them, and none is kept.
struct Values<F> {
    rows: usize,
    cols: usize,
    at: F,
}

impl<F: Fn(usize, usize) -> Option<f64>> Serialize for Values<F> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq((0..self.rows).map(|i| Row { values: self, i }))
    }
}

struct Row<'a, F> {
    values: &'a Values<F>,
    i: usize,
}

impl<F: Fn(usize, usize) -> Option<f64>> Serialize for Row<'_, F> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let v = self.values;
        s.collect_seq((0..v.cols).map(|j| (v.at)(self.i, j)))
    }
}

type Cell<'a> = Box<dyn Fn(usize, usize) -> Option<f64> + 'a>;

#[derive(Serialize)]
struct MatricesDoc<'a> {
    similarity: MatrixDoc<'a, Cell<'a>>,
    constraints: MatrixDoc<'a, Cell<'a>>,
    chain: MatrixDoc<'a, Cell<'a>>,
    hang: MatrixDoc<'a, Cell<'a>>,
    names: MatrixDoc<'a, Cell<'a>>,
    symmetry: MatrixDoc<'a, Cell<'a>>,
    preferences: MatrixDoc<'a, Cell<'a>>,
    #[serde(rename = "final")]
    scores: MatrixDoc<'a, Cell<'a>>,
}

/// Short machine-readable name of a reason, and a sentence for people.
pub fn reason_text(mapping: &Mapping, reason: &Reason) -> (&'static str, String) {
    let a = &mapping.armature.names;
    let h = &mapping.human.names;
    match reason {
        Reason::Pinned => ("pinned", "left unmapped by [mapping.pin]".into()),
        Reason::Incompatible => (
            "incompatible",
            "its motion matches no human bone (rigid or translation only), or every candidate is forbidden".into(),
        ),
        Reason::NoPositiveScore => ("no-positive-score", "no human bone scores above zero for it".into()),
        Reason::LimbTaken { group, owner } => (
            "limb-taken",
            format!(
                "it was placed on {} in the first pass, but that limb drives the chain starting at {:?}, and no free limb was left (exclusive_limbs)",
                group.name(),
                a[*owner]
            ),
        ),
        Reason::Helper(why) => (
            "helper",
            format!("a helper bone, set aside: {why}; name it in [mapping] include to map it"),
        ),
        Reason::Unsided { trunk } => (
            "unsided",
            format!(
                "it has no side, and on a body with sided limbs it takes only the human's trunk bones, which drive {}; exclusive_limbs = false maps it anyway",
                match trunk {
                    Some(k) => format!("the trunk from {:?}", a[*k]),
                    None => "nothing it can take".into(),
                }
            ),
        ),
        Reason::Outscored { best, holder } => (
            "outscored",
            match holder {
                Some(k) => format!("its best candidate {:?} drives {:?}, which scores higher there", h[*best], a[*k]),
                None => format!("its best candidate {:?} was not available in the second pass", h[*best]),
            },
        ),
    }
}

fn matrix<'a>(
    m: &'a Mapping,
    values: impl Fn(usize, usize) -> f64 + 'a,
    forbidden: bool,
) -> MatrixDoc<'a, Cell<'a>> {
    let f = &m.matrices.forbidden;
    MatrixDoc {
        rows: &m.armature.names,
        cols: &m.human.names,
        values: Values {
            rows: m.armature.len(),
            cols: m.human.len(),
            at: Box::new(move |i, j| (!(forbidden && f[(i, j)])).then(|| round(values(i, j)))),
        },
    }
}

/// A step kept in f32 as the decimal that reads back to it (0.1, not 0.10000000149).
fn shortest(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(f64::from(v))
}

/// Twelve significant digits are plenty and keep the document small.
fn round(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let digits = 12 - v.abs().log10().ceil() as i32;
    let f = 10f64.powi(digits.clamp(0, 300));
    (v * f).round() / f
}

/// Writes the JSON document for a mapping, indented, as it is produced (nothing of the size
/// of the matrices is held in memory).
pub fn write_json(
    m: &Mapping,
    armature_name: &str,
    out: impl std::io::Write,
) -> serde_json::Result<()> {
    let a = &m.armature;
    let h = &m.human;
    let matrices = &m.matrices;
    let doc = Doc {
        profile: m.profile.name(),
        armature: armature_name,
        settings: (&m.settings).into(),
        mapping: m
            .pairs
            .iter()
            .map(|p| PairDoc {
                armature_bone: &a.names[p.armature_bone],
                human_bone: &h.names[p.human_bone],
                human_group: h.group[p.human_bone].expect("human bones have groups"),
                score: round(p.score),
                spread: p.spread,
                pinned: p.pinned,
            })
            .collect(),
        unmapped: m
            .unmapped
            .iter()
            .map(|(i, r)| {
                let (reason, detail) = reason_text(m, r);
                UnmappedDoc {
                    armature_bone: &a.names[*i],
                    reason,
                    detail,
                }
            })
            .collect(),
        armature_bones: (0..a.len())
            .map(|i| ArmatureBoneDoc {
                name: &a.names[i],
                parent: a.graph.parent[i].map(|p| a.names[p].as_str()),
                side: a.side[i],
                chain: &a.names[a.chains.chain(i).bones[0]],
                dof: a.dof[i],
                role: if a.helper[i].is_some() {
                    "helper"
                } else {
                    "body"
                },
            })
            .collect(),
        human_bones: (0..h.len())
            .map(|j| HumanBoneDoc {
                name: &h.names[j],
                parent: h.graph.parent[j].map(|p| h.names[p].as_str()),
                group: h.group[j].expect("human bones have groups"),
            })
            .collect(),
        matrices: MatricesDoc {
            similarity: matrix(m, |i, j| shortest(matrices.similarity[(i, j)]), false),
            constraints: matrix(m, |i, j| m.constraint(i, j), true),
            chain: matrix(m, |i, j| m.chain_term(i, j), false),
            hang: matrix(m, |i, j| m.hang_term(i, j), false),
            names: matrix(m, |i, j| m.name_term(i, j), false),
            symmetry: matrix(m, |i, j| matrices.symmetry[(i, j)], false),
            preferences: matrix(m, |i, j| matrices.preferences[(i, j)], false),
            scores: matrix(m, |i, j| matrices.scores[(i, j)], true),
        },
    };
    serde_json::to_writer_pretty(out, &doc)
}
