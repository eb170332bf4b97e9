//! The human-readable views of a mapping: the table `rigmap map` prints, and the account of one
//! bone that `rigmap map --explain BONE` prints (its score, step by step, and the runner-up).

use std::fmt::Write;

use super::Mapping;
use super::json::reason_text;

/// Each step's contribution to a pair's final score.
pub struct Breakdown {
    pub similarity: f64,
    pub constraints: f64,
    pub chain: f64,
    pub hang: f64,
    pub names: f64,
    pub symmetry: f64,
    pub preference: f64,
    /// The pair's final score.
    pub total: f64,
    pub forbidden: bool,
}

pub fn breakdown(m: &Mapping, i: usize, j: usize) -> Breakdown {
    let x = &m.matrices;
    Breakdown {
        similarity: f64::from(x.similarity[(i, j)]),
        constraints: m.constraint(i, j),
        chain: m.chain_term(i, j),
        hang: m.hang_term(i, j),
        names: m.name_term(i, j),
        symmetry: x.symmetry[(i, j)],
        preference: x.preferences[(i, j)],
        total: x.scores[(i, j)],
        forbidden: x.forbidden[(i, j)],
    }
}

impl Breakdown {
    /// `(similarity 0.500 + constraints -0.067 + chain 1.900 + names 0.500) × symmetry 2 +
    /// preference 2.000`
    pub fn formula(&self) -> String {
        if self.forbidden {
            return "forbidden".into();
        }
        format!(
            "(similarity {:.3} + constraints {:.3} + chain {:.3} + hang {:.3} + names {:.3}) × symmetry {} + preference {:.3}",
            // + 0.0 prints -0.0 as 0.000
            self.similarity + 0.0,
            self.constraints + 0.0,
            self.chain + 0.0,
            self.hang + 0.0,
            self.names + 0.0,
            self.symmetry,
            self.preference + 0.0
        )
    }
}

/// The mapping table.
pub fn table(m: &Mapping) -> String {
    let a = &m.armature;
    let h = &m.human;
    let wa = a
        .names
        .iter()
        .map(|s| s.len())
        .max()
        .unwrap_or(0)
        .max("armature bone".len());
    let wh = h
        .names
        .iter()
        .map(|s| s.len())
        .max()
        .unwrap_or(0)
        .max("human bone".len())
        + 9;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<wa$}  {:<wh$}  {:<5}  {:>6}  {:>6}  {:>6}  {:>6}  {:>6}  {:>6}  {:>3}  {:>6}",
        "armature bone",
        "human bone",
        "group",
        "score",
        "simil.",
        "constr",
        "chain",
        "hang",
        "names",
        "sym",
        "pref"
    );
    for i in 0..a.len() {
        let Some(p) = m.pair_of(i) else { continue };
        let j = p.human_bone;
        let b = breakdown(m, i, j);
        let mut human = h.names[j].clone();
        if p.spread {
            human.push_str(" (spread)");
        } else if p.pinned {
            human.push_str(" (pinned)");
        }
        let _ = writeln!(
            out,
            "{:<wa$}  {:<wh$}  {:<5}  {:>6.3}  {:>6.3}  {:>6.3}  {:>6.3}  {:>6.3}  {:>6.3}  {:>3}  {:>6.3}",
            a.names[i],
            human,
            h.group[j].map_or("", |g| g.name()),
            p.score + 0.0,
            b.similarity + 0.0,
            b.constraints + 0.0, // + 0.0 turns -0.0 into 0.0
            b.chain + 0.0,
            b.hang + 0.0,
            b.names + 0.0,
            b.symmetry,
            b.preference + 0.0
        );
    }
    if !m.unmapped.is_empty() {
        let _ = writeln!(out, "\nunmapped:");
        for (i, r) in &m.unmapped {
            let (_, why) = reason_text(m, r);
            let _ = writeln!(out, "  {:<wa$}  {why}", a.names[*i]);
        }
    }
    out
}

/// Why armature bone `i` went where it went, and what the runner-up was.
pub fn explain(m: &Mapping, i: usize) -> String {
    let a = &m.armature;
    let h = &m.human;
    let scores = &m.matrices.scores;
    let mut out = String::new();
    let chain = a.chains.chain(i);
    let _ = writeln!(
        out,
        "{}: side {}{}, {} rotational degrees of freedom, chain {:?} (bone {} of {}{})",
        a.names[i],
        a.side[i].map_or("none", |s| s.letter()),
        match a.side[i] {
            Some(s) if a.side_overruled[i] => format!(
                " (its name says {}, but it lies on the {} with its mirror twin across: where it lies wins)",
                s.mirror().letter(),
                s.letter()
            ),
            _ => String::new(),
        },
        a.dof[i],
        a.names[chain.bones[0]],
        chain.bones.iter().position(|&b| b == i).unwrap_or(0) + 1,
        chain.bones.len(),
        match chain.trunk_pos {
            Some(t) => format!(", joins the trunk at {t:.2}"),
            None => ", the trunk".into(),
        }
    );
    let mut order: Vec<usize> = (0..h.len()).collect();
    order.sort_by(|&p, &q| scores[(i, q)].total_cmp(&scores[(i, p)]));
    let holder = |j: usize| {
        m.pairs
            .iter()
            .find(|p| p.human_bone == j && p.armature_bone != i)
    };
    match m.pair_of(i) {
        Some(p) => {
            let j = p.human_bone;
            let how = if p.pinned {
                " (pinned in [mapping.pin])"
            } else if p.spread {
                " (spread: shares the human bone of its neighbour in the chain)"
            } else {
                ""
            };
            let _ = writeln!(
                out,
                "  → {} ({}), final score {:.3}{how}\n    = {}",
                h.names[j],
                h.group[j].map_or("", |g| g.name()),
                scores[(i, j)],
                breakdown(m, i, j).formula()
            );
            if let Some(&r) = order
                .iter()
                .find(|&&r| r != j && !m.matrices.forbidden[(i, r)])
            {
                let why = match holder(r) {
                    Some(o) => format!(
                        "it drives {:?}, where it scores {:.3}",
                        a.names[o.armature_bone], o.score
                    ),
                    None if scores[(i, r)] < scores[(i, j)] => "it scores lower".into(),
                    None => "taking it would lower the total of the whole assignment".into(),
                };
                let _ = writeln!(
                    out,
                    "  runner-up: {} ({}), final score {:.3}; not chosen because {why}\n    = {}",
                    h.names[r],
                    h.group[r].map_or("", |g| g.name()),
                    scores[(i, r)],
                    breakdown(m, i, r).formula()
                );
            }
        }
        None => {
            let reason = m.unmapped.iter().find(|(k, _)| *k == i).map(|(_, r)| r);
            if let Some(r) = reason {
                let _ = writeln!(out, "  unmapped: {}", reason_text(m, r).1);
            }
        }
    }
    let _ = writeln!(out, "  candidates, best first:");
    for &j in order.iter().take(6) {
        let taken = match holder(j) {
            Some(o) => format!("  [drives {}]", a.names[o.armature_bone]),
            None => String::new(),
        };
        let _ = writeln!(
            out,
            "    {:<14} {:>8.3}  {}{taken}",
            h.names[j],
            scores[(i, j)],
            breakdown(m, i, j).formula()
        );
    }
    out
}
