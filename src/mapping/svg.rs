//! `rigmap map --svg FILE`: a picture of a mapping in the manner of the paper's Figures 3–5.
//! The human skeleton (front view, its rest pose) and the armature (its rest pose, seen from
//! the front or three-quarters when it is long front to back) side by side; each human bone
//! that drives something and the armature bones it drives share a colour; unmapped bones are
//! grey, spread bones dashed; every bone is labelled, and a legend lists the pairs.

use std::fmt::Write;

use nalgebra::Point3;

use super::Mapping;

const PANEL_W: f64 = 520.0;
const PANEL_H: f64 = 600.0;
const MARGIN: f64 = 40.0;
const GREY: &str = "#b8b8b8";

/// Well-separated colours (Tableau and d3 category orderings), none of them grey, which
/// marks unmapped bones.
const PALETTE: [&str; 20] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
    "#bcbd22", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#3182bd", "#e6550d",
    "#31a354", "#756bb1", "#ce6dbd", "#9c9ede",
];

/// Label boxes already placed, to keep names from overlapping.
#[derive(Default)]
struct Placed {
    boxes: Vec<(f64, f64, f64, f64)>,
}

impl Placed {
    /// Approximate box of a label at (x, y) with the given anchor.
    fn bbox(x: f64, y: f64, anchor: &str, text: &str) -> (f64, f64, f64, f64) {
        let w = 6.3 * text.chars().count() as f64;
        let x0 = match anchor {
            "start" => x,
            "end" => x - w,
            _ => x - w / 2.0,
        };
        (x0, y - 10.0, x0 + w, y + 2.0)
    }

    fn free(&self, b: (f64, f64, f64, f64)) -> bool {
        self.boxes
            .iter()
            .all(|o| b.2 < o.0 || b.0 > o.2 || b.3 < o.1 || b.1 > o.3)
    }
}

struct View {
    yaw: f64,
    scale: f64,
    offset: (f64, f64),
}

impl View {
    /// Fits the points into a panel at `x0`, viewing at `yaw` radians about the up axis.
    fn fit(points: &[Point3<f64>], yaw: f64, x0: f64) -> View {
        let mut v = View {
            yaw,
            scale: 1.0,
            offset: (0.0, 0.0),
        };
        let projected: Vec<(f64, f64)> = points.iter().map(|p| v.raw(p)).collect();
        let (mut lo_x, mut hi_x, mut lo_y, mut hi_y) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in &projected {
            lo_x = lo_x.min(x);
            hi_x = hi_x.max(x);
            lo_y = lo_y.min(y);
            hi_y = hi_y.max(y);
        }
        let w = (hi_x - lo_x).max(1e-6);
        let h = (hi_y - lo_y).max(1e-6);
        v.scale = ((PANEL_W - 2.0 * MARGIN) / w).min((PANEL_H - 2.0 * MARGIN - 40.0) / h);
        let cx = x0 + PANEL_W / 2.0 - (lo_x + hi_x) / 2.0 * v.scale;
        let cy = 40.0 + PANEL_H / 2.0 - (lo_y + hi_y) / 2.0 * v.scale;
        v.offset = (cx, cy);
        v
    }

    /// Screen coordinates before scaling: seen from the front (the character's left on the
    /// viewer's right), turned by `yaw`.
    fn raw(&self, p: &Point3<f64>) -> (f64, f64) {
        let (s, c) = self.yaw.sin_cos();
        (
            p.x * c + p.z * s,
            -p.y + 0.25 * (p.z * c - p.x * s) * self.yaw.signum(),
        )
    }

    fn at(&self, p: &Point3<f64>) -> (f64, f64) {
        let (x, y) = self.raw(p);
        (
            self.offset.0 + x * self.scale,
            self.offset.1 + y * self.scale,
        )
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Draws the mapping. `title` names the armature.
pub fn to_svg(m: &Mapping, title: &str) -> String {
    let a = &m.armature;
    let h = &m.human;
    // A colour per driving human bone, in human order.
    let mut colour: Vec<Option<&str>> = vec![None; h.len()];
    let mut next = 0;
    for (j, c) in colour.iter_mut().enumerate() {
        if m.pairs.iter().any(|p| p.human_bone == j) {
            *c = Some(PALETTE[next % PALETTE.len()]);
            next += 1;
        }
    }
    let human_points: Vec<Point3<f64>> = h.head.iter().chain(h.tail.iter()).copied().collect();
    let human_view = View::fit(&human_points, 0.0, 0.0);
    let arm_points: Vec<Point3<f64>> = a.head.iter().chain(a.tail.iter()).copied().collect();
    let extent = |f: fn(&Point3<f64>) -> f64| {
        let lo = arm_points.iter().map(f).fold(f64::MAX, f64::min);
        let hi = arm_points.iter().map(f).fold(f64::MIN, f64::max);
        hi - lo
    };
    // Long front to back (a dog, a fish): three-quarters view; otherwise nearly frontal.
    let yaw = if extent(|p| p.z) > 0.8 * extent(|p| p.x) {
        0.9
    } else {
        0.25
    };
    let arm_view = View::fit(&arm_points, yaw, PANEL_W);

    let pairs_legend = m.pairs.len() + m.unmapped.len();
    let legend_rows = pairs_legend.div_ceil(3);
    let height = 40.0 + PANEL_H + 30.0 + 16.0 * legend_rows as f64 + 20.0;
    let width = 2.0 * PANEL_W;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif">"#
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        out,
        r#"<text x="{}" y="26" font-size="18" text-anchor="middle">{} — skeleton {}</text>"#,
        width / 2.0,
        escape(title),
        m.profile.name()
    );
    let _ = writeln!(
        out,
        r##"<text x="{}" y="{}" font-size="14" fill="#555" text-anchor="middle">performer ({})</text>"##,
        PANEL_W / 2.0,
        40.0 + PANEL_H - 10.0,
        m.profile.name()
    );
    let _ = writeln!(
        out,
        r##"<text x="{}" y="{}" font-size="14" fill="#555" text-anchor="middle">armature ({})</text>"##,
        PANEL_W * 1.5,
        40.0 + PANEL_H - 10.0,
        escape(title)
    );
    let _ = writeln!(
        out,
        r##"<line x1="{PANEL_W}" y1="40" x2="{PANEL_W}" y2="{}" stroke="#ddd"/>"##,
        40.0 + PANEL_H
    );

    let mut labels = String::new();
    let mut placed = Placed::default();
    // Human bones.
    for (j, c) in colour.iter().enumerate() {
        let c = c.unwrap_or(GREY);
        bone(
            &mut out,
            &mut labels,
            &mut placed,
            &human_view,
            &h.head[j],
            &h.tail[j],
            c,
            false,
            &h.names[j],
        );
    }
    // Armature bones.
    for i in 0..a.len() {
        let pair = m.pair_of(i);
        let c = pair.and_then(|p| colour[p.human_bone]).unwrap_or(GREY);
        let dashed = pair.is_some_and(|p| p.spread);
        bone(
            &mut out,
            &mut labels,
            &mut placed,
            &arm_view,
            &a.head[i],
            &a.tail[i],
            c,
            dashed,
            &a.names[i],
        );
    }
    out.push_str(&labels);

    // Legend: armature bone → human bone, in colour; unmapped last.
    let y0 = 40.0 + PANEL_H + 24.0;
    let col_w = width / 3.0;
    let mut k = 0;
    for p in &m.pairs {
        let (x, y) = (20.0 + col_w * (k % 3) as f64, y0 + 16.0 * (k / 3) as f64);
        let c = colour[p.human_bone].unwrap_or(GREY);
        let mark = if p.spread { " (spread)" } else { "" };
        let _ = writeln!(
            out,
            r#"<rect x="{x}" y="{}" width="10" height="10" fill="{c}"/><text x="{}" y="{y}" font-size="12">{} → {}{mark}</text>"#,
            y - 9.0,
            x + 14.0,
            escape(&a.names[p.armature_bone]),
            escape(&h.names[p.human_bone])
        );
        k += 1;
    }
    for (i, _) in &m.unmapped {
        let (x, y) = (20.0 + col_w * (k % 3) as f64, y0 + 16.0 * (k / 3) as f64);
        let _ = writeln!(
            out,
            r##"<rect x="{x}" y="{}" width="10" height="10" fill="{GREY}"/><text x="{}" y="{y}" font-size="12" fill="#666">{} (unmapped)</text>"##,
            y - 9.0,
            x + 14.0,
            escape(&a.names[*i])
        );
        k += 1;
    }
    out.push_str("</svg>\n");
    out
}

#[allow(clippy::too_many_arguments)]
fn bone(
    out: &mut String,
    labels: &mut String,
    placed: &mut Placed,
    view: &View,
    head: &Point3<f64>,
    tail: &Point3<f64>,
    colour: &str,
    dashed: bool,
    name: &str,
) {
    let (x1, y1) = view.at(head);
    let (x2, y2) = view.at(tail);
    let dash = if dashed {
        r#" stroke-dasharray="8 5""#
    } else {
        ""
    };
    let _ = writeln!(
        out,
        r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{colour}" stroke-width="7" stroke-linecap="round"{dash}/>"#
    );
    let _ = writeln!(
        out,
        r##"<circle cx="{x1:.1}" cy="{y1:.1}" r="4" fill="#333"/>"##
    );
    // Label beside the bone: try both sides at the middle, then nearer either end, and keep
    // the first place no other label holds.
    let (dx, dy) = (x2 - x1, y2 - y1);
    let len = (dx * dx + dy * dy).sqrt().max(1e-6);
    let (nx, ny) = (-dy / len, dx / len);
    let mut choice = None;
    'search: for t in [0.5, 0.3, 0.7, 0.15, 0.85] {
        for (side, gap) in [(1.0, 12.0), (-1.0, 12.0), (1.0, 24.0), (-1.0, 24.0)] {
            let (px, py) = (x1 + dx * t, y1 + dy * t);
            let (sx, sy) = (nx * side, ny * side);
            let (lx, ly) = (px + sx * gap, py + sy * gap + 4.0);
            let anchor = if sx.abs() < 0.3 {
                "middle"
            } else if sx > 0.0 {
                "start"
            } else {
                "end"
            };
            let b = Placed::bbox(lx, ly, anchor, name);
            if placed.free(b) {
                choice = Some((lx, ly, anchor, b));
                break 'search;
            }
        }
    }
    let (lx, ly, anchor, b) = choice.unwrap_or_else(|| {
        let (lx, ly) = (
            (x1 + x2) / 2.0 + nx * 12.0,
            (y1 + y2) / 2.0 + ny * 12.0 + 4.0,
        );
        (lx, ly, "middle", Placed::bbox(lx, ly, "middle", name))
    });
    placed.boxes.push(b);
    let _ = writeln!(
        labels,
        r##"<text x="{lx:.1}" y="{ly:.1}" font-size="11" text-anchor="{anchor}" stroke="white" stroke-width="3" paint-order="stroke" fill="#222">{}</text>"##,
        escape(name)
    );
}
