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

/// Labels' font size, in pixels.
pub const LABEL_SIZE: f64 = 11.0;
/// Half the drawn width of a bone, or the radius of its joint dot, whichever is more: no
/// label comes nearer a bone's centre line than this.
pub const BONE_RADIUS: f64 = 4.0;
/// The white halo around a label's letters, each side.
const HALO: f64 = 1.5;

/// DejaVu Sans advance widths of ASCII ' '..='~' in 1/2048 em. The picture asks for DejaVu
/// Sans first; Helvetica and Arial, its fallbacks, are narrower, so a box measured with these
/// holds the label in any of them. Other characters count as 1 em.
const ADVANCE: [u16; 95] = [
    651, 821, 942, 1716, 1303, 1946, 1597, 563, 799, 799, 1024, 1716, 651, 739, 651, 690, 1303,
    1303, 1303, 1303, 1303, 1303, 1303, 1303, 1303, 1303, 690, 690, 1716, 1716, 1716, 1087, 2048,
    1401, 1405, 1430, 1577, 1294, 1178, 1587, 1540, 604, 604, 1343, 1141, 1767, 1532, 1612, 1235,
    1612, 1423, 1300, 1251, 1499, 1401, 2025, 1403, 1251, 1403, 799, 690, 799, 1716, 1024, 1024,
    1255, 1300, 1126, 1300, 1260, 721, 1300, 1298, 569, 569, 1186, 569, 1995, 1298, 1253, 1300,
    1300, 842, 1067, 803, 1298, 1212, 1675, 1212, 1212, 1075, 1303, 690, 1303, 1716,
];

/// The width of `text` at `size` pixels. Each letter counts as its advance or that advance
/// rounded to whole pixels, whichever is more: renderers that hint their metrics (cairo) round
/// every advance, and a long name gains a pixel or two.
pub fn text_width(text: &str, size: f64) -> f64 {
    text.chars()
        .map(|c| {
            let units = match c {
                ' '..='~' => ADVANCE[c as usize - 32],
                _ => 2048,
            };
            let px = f64::from(units) * size / 2048.0;
            px.max(px.round())
        })
        .sum()
}

/// An axis-aligned box on the picture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Rect {
    pub fn intersects(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    fn contains(&self, (x, y): (f64, f64)) -> bool {
        (self.x0..=self.x1).contains(&x) && (self.y0..=self.y1).contains(&y)
    }

    fn inside(&self, o: &Rect) -> bool {
        self.x0 >= o.x0 && self.x1 <= o.x1 && self.y0 >= o.y0 && self.y1 <= o.y1
    }

    /// The shortest distance from the box to the segment a–b (0 when they meet).
    pub fn distance_to_segment(&self, a: (f64, f64), b: (f64, f64)) -> f64 {
        if self.contains(a) || self.contains(b) {
            return 0.0;
        }
        let corners = [
            (self.x0, self.y0),
            (self.x1, self.y0),
            (self.x1, self.y1),
            (self.x0, self.y1),
        ];
        let edges = (0..4).map(|k| (corners[k], corners[(k + 1) % 4]));
        let mut d = f64::MAX;
        for (p, q) in edges {
            if segments_cross(a, b, p, q) {
                return 0.0;
            }
            d = d
                .min(point_to_segment(p, a, b))
                .min(point_to_segment(a, p, q))
                .min(point_to_segment(b, p, q));
        }
        d
    }
}

fn point_to_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((a.0 + t * dx - p.0).powi(2) + (a.1 + t * dy - p.1).powi(2)).sqrt()
}

fn segments_cross(a: (f64, f64), b: (f64, f64), c: (f64, f64), d: (f64, f64)) -> bool {
    let cross = |o: (f64, f64), p: (f64, f64), q: (f64, f64)| {
        (p.0 - o.0) * (q.1 - o.1) - (p.1 - o.1) * (q.0 - o.0)
    };
    let (d1, d2) = (cross(c, d, a), cross(c, d, b));
    let (d3, d4) = (cross(a, b, c), cross(a, b, d));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// A bone as drawn.
#[derive(Debug, Clone)]
pub struct Stroke {
    pub from: (f64, f64),
    pub to: (f64, f64),
    pub colour: &'static str,
    pub dashed: bool,
}

/// A bone's name as placed: its baseline point, anchor, the box its letters and halo cover,
/// and a leader line to its bone when it sits away from it.
#[derive(Debug, Clone)]
pub struct Label {
    pub text: String,
    pub x: f64,
    pub y: f64,
    pub anchor: &'static str,
    pub rect: Rect,
    pub leader: Option<((f64, f64), (f64, f64))>,
    /// Which of [`Layout::panels`] it is in.
    pub panel: usize,
}

impl Label {
    fn at(text: &str, x: f64, y: f64, anchor: &'static str) -> Label {
        let w = text_width(text, LABEL_SIZE);
        let x0 = match anchor {
            "start" => x,
            "end" => x - w,
            _ => x - w / 2.0,
        };
        Label {
            text: text.to_string(),
            x,
            y,
            anchor,
            rect: Rect {
                x0: x0 - HALO,
                y0: y - 0.8 * LABEL_SIZE - HALO,
                x1: x0 + w + HALO,
                y1: y + 0.26 * LABEL_SIZE + HALO,
            },
            leader: None,
            panel: 0,
        }
    }
}

/// The picture's geometry, before it is written out: what the tests check.
#[derive(Debug, Clone)]
pub struct Layout {
    pub width: f64,
    pub height: f64,
    /// The human bones, then the armature's.
    pub bones: Vec<Stroke>,
    /// One per bone that found room, in `bones` order (`labelled[k]` names the bone).
    pub labels: Vec<Label>,
    pub labelled: Vec<usize>,
    /// The region each bone's label must stay in: its panel, below the title and above the
    /// panel's caption.
    pub panels: Vec<Rect>,
}

/// Bones and placed labels by grid cell, so a label is tested against its neighbours only.
struct Grid {
    cell: f64,
    cols: usize,
    rows: usize,
    bones: Vec<Vec<usize>>,
    labels: Vec<Vec<usize>>,
}

impl Grid {
    fn new(width: f64, height: f64) -> Grid {
        let cell = 24.0;
        let cols = (width / cell).ceil() as usize + 1;
        let rows = (height / cell).ceil() as usize + 1;
        Grid {
            cell,
            cols,
            rows,
            bones: vec![Vec::new(); cols * rows],
            labels: vec![Vec::new(); cols * rows],
        }
    }

    /// The cells a box (grown by `pad`) touches.
    fn cells(&self, r: &Rect, pad: f64) -> impl Iterator<Item = usize> + use<> {
        let clamp = |v: f64, n: usize| ((v / self.cell).floor().max(0.0) as usize).min(n - 1);
        let (c0, c1) = (clamp(r.x0 - pad, self.cols), clamp(r.x1 + pad, self.cols));
        let (r0, r1) = (clamp(r.y0 - pad, self.rows), clamp(r.y1 + pad, self.rows));
        let cols = self.cols;
        (r0..=r1).flat_map(move |row| (c0..=c1).map(move |c| row * cols + c))
    }

    fn add_bone(&mut self, k: usize, s: &Stroke) {
        let r = segment_box(s.from, s.to);
        for c in self.cells(&r, BONE_RADIUS).collect::<Vec<_>>() {
            self.bones[c].push(k);
        }
    }

    fn add_label(&mut self, k: usize, r: &Rect) {
        for c in self.cells(r, 0.0).collect::<Vec<_>>() {
            self.labels[c].push(k);
        }
    }
}

fn segment_box(a: (f64, f64), b: (f64, f64)) -> Rect {
    Rect {
        x0: a.0.min(b.0),
        y0: a.1.min(b.1),
        x1: a.0.max(b.0),
        y1: a.1.max(b.1),
    }
}

/// Whether `label` may go where it is: inside `panel`, clear of every bone by more than
/// [`BONE_RADIUS`], of every placed label, and with its leader line (if any) crossing no
/// placed label.
fn fits(label: &Label, panel: &Rect, grid: &Grid, bones: &[Stroke], placed: &[Label]) -> bool {
    if !label.rect.inside(panel) {
        return false;
    }
    let clear_of_bones = grid.cells(&label.rect, BONE_RADIUS).all(|c| {
        grid.bones[c].iter().all(|&k| {
            label.rect.distance_to_segment(bones[k].from, bones[k].to) > BONE_RADIUS + 0.5
        })
    });
    let clear_of_labels = grid.cells(&label.rect, 1.0).all(|c| {
        grid.labels[c]
            .iter()
            .all(|&k| !grown(&label.rect, 1.0).intersects(&placed[k].rect))
    });
    let leader_clear = label.leader.is_none_or(|(a, b)| {
        grid.cells(&segment_box(a, b), 0.0).all(|c| {
            grid.labels[c]
                .iter()
                .all(|&k| placed[k].rect.distance_to_segment(a, b) > 0.5)
        })
    });
    clear_of_bones && clear_of_labels && leader_clear
}

fn grown(r: &Rect, by: f64) -> Rect {
    Rect {
        x0: r.x0 - by,
        y0: r.y0 - by,
        x1: r.x1 + by,
        y1: r.y1 + by,
    }
}

/// Places a name for the bone a–b: beside it first (both sides, at the middle and then
/// nearer either end, at three distances), then farther out with a leader line, in sixteen
/// directions at growing distances. `None` when the panel has no room left.
fn place(
    text: &str,
    a: (f64, f64),
    b: (f64, f64),
    panel: &Rect,
    grid: &Grid,
    bones: &[Stroke],
    placed: &[Label],
) -> Option<Label> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = (dx * dx + dy * dy).sqrt();
    let (nx, ny) = if len > 1e-6 {
        (-dy / len, dx / len)
    } else {
        (1.0, 0.0)
    };
    // A label whose box's nearest edge is `gap` from (px, py) in direction (ux, uy).
    let toward = |px: f64, py: f64, ux: f64, uy: f64, gap: f64| {
        let anchor = if ux > 0.35 {
            "start"
        } else if ux < -0.35 {
            "end"
        } else {
            "middle"
        };
        let (x, y) = (px + ux * gap, py + uy * gap);
        // Baseline so that the box's near edge sits at y: above the point, below, or centred.
        let y = if uy < -0.35 {
            y - 0.26 * LABEL_SIZE - HALO
        } else if uy > 0.35 {
            y + 0.8 * LABEL_SIZE + HALO
        } else {
            y + 0.27 * LABEL_SIZE
        };
        Label::at(text, x, y, anchor)
    };
    for t in [0.5, 0.3, 0.7, 0.15, 0.85] {
        let (px, py) = (a.0 + dx * t, a.1 + dy * t);
        for gap in [BONE_RADIUS + 3.0, BONE_RADIUS + 10.0, BONE_RADIUS + 20.0] {
            for side in [1.0, -1.0] {
                let label = toward(px, py, nx * side, ny * side, gap);
                if fits(&label, panel, grid, bones, placed) {
                    return Some(label);
                }
            }
        }
    }
    let mid = (a.0 + dx / 2.0, a.1 + dy / 2.0);
    for gap in [36.0, 52.0, 70.0, 92.0, 120.0, 155.0, 200.0] {
        for k in 0..16 {
            let angle = std::f64::consts::TAU * f64::from(k) / 16.0;
            let (ux, uy) = (angle.cos(), angle.sin());
            let mut label = toward(mid.0, mid.1, ux, uy, gap);
            let r = label.rect;
            let end = (mid.0.clamp(r.x0, r.x1), mid.1.clamp(r.y0, r.y1));
            // The leader starts at the bone's edge, not on its centre line.
            let d = ((end.0 - mid.0).powi(2) + (end.1 - mid.1).powi(2))
                .sqrt()
                .max(1e-6);
            let start = (
                mid.0 + (end.0 - mid.0) / d * BONE_RADIUS,
                mid.1 + (end.1 - mid.1) / d * BONE_RADIUS,
            );
            label.leader = Some((start, end));
            if fits(&label, panel, grid, bones, placed) {
                return Some(label);
            }
        }
    }
    None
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

/// The picture's geometry: both skeletons' bones on the screen and a place for each name.
pub fn layout(m: &Mapping) -> Layout {
    let a = &m.armature;
    let h = &m.human;
    let colour = colours(m);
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
    let legend_rows = (m.pairs.len() + m.unmapped.len()).div_ceil(3);
    let height = 40.0 + PANEL_H + 30.0 + 16.0 * legend_rows as f64 + 20.0;
    let width = 2.0 * PANEL_W;

    let mut bones = Vec::with_capacity(h.len() + a.len());
    let mut names: Vec<&str> = Vec::with_capacity(h.len() + a.len());
    let mut panel_of = Vec::with_capacity(h.len() + a.len());
    for (j, c) in colour.iter().enumerate() {
        bones.push(Stroke {
            from: human_view.at(&h.head[j]),
            to: human_view.at(&h.tail[j]),
            colour: c.unwrap_or(GREY),
            dashed: false,
        });
        names.push(&h.names[j]);
        panel_of.push(0);
    }
    for i in 0..a.len() {
        let pair = m.pair_of(i);
        bones.push(Stroke {
            from: arm_view.at(&a.head[i]),
            to: arm_view.at(&a.tail[i]),
            colour: pair.and_then(|p| colour[p.human_bone]).unwrap_or(GREY),
            dashed: pair.is_some_and(|p| p.spread),
        });
        names.push(&a.names[i]);
        panel_of.push(1);
    }
    // Below the title, above the captions ("performer (...)", "armature (...)").
    let panels: Vec<Rect> = (0..2)
        .map(|k| Rect {
            x0: PANEL_W * f64::from(k) + 4.0,
            y0: 40.0,
            x1: PANEL_W * f64::from(k + 1) - 4.0,
            y1: 40.0 + PANEL_H - 26.0,
        })
        .collect();
    let mut grid = Grid::new(width, height);
    for (k, s) in bones.iter().enumerate() {
        grid.add_bone(k, s);
    }
    let mut labels = Vec::new();
    let mut labelled = Vec::new();
    for (k, s) in bones.iter().enumerate() {
        let panel = &panels[panel_of[k]];
        if let Some(mut label) = place(names[k], s.from, s.to, panel, &grid, &bones, &labels) {
            label.panel = panel_of[k];
            grid.add_label(labels.len(), &label.rect);
            labels.push(label);
            labelled.push(k);
        }
    }
    Layout {
        width,
        height,
        bones,
        labels,
        labelled,
        panels,
    }
}

/// A colour per driving human bone, in human order.
fn colours(m: &Mapping) -> Vec<Option<&'static str>> {
    let mut colour = vec![None; m.human.len()];
    let mut next = 0;
    for (j, c) in colour.iter_mut().enumerate() {
        if m.pairs.iter().any(|p| p.human_bone == j) {
            *c = Some(PALETTE[next % PALETTE.len()]);
            next += 1;
        }
    }
    colour
}

/// Draws the mapping. `title` names the armature.
pub fn to_svg(m: &Mapping, title: &str) -> String {
    let a = &m.armature;
    let h = &m.human;
    let colour = colours(m);
    let lay = layout(m);
    let (width, height) = (lay.width, lay.height);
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
    for s in &lay.bones {
        let ((x1, y1), (x2, y2)) = (s.from, s.to);
        let dash = if s.dashed {
            r#" stroke-dasharray="8 5""#
        } else {
            ""
        };
        let _ = writeln!(
            out,
            r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{}" stroke-width="7" stroke-linecap="round"{dash}/>"#,
            s.colour
        );
        let _ = writeln!(
            out,
            r##"<circle cx="{x1:.1}" cy="{y1:.1}" r="4" fill="#333"/>"##
        );
    }
    for l in &lay.labels {
        if let Some(((x1, y1), (x2, y2))) = l.leader {
            let _ = writeln!(
                out,
                r##"<polyline points="{x1:.1},{y1:.1} {x2:.1},{y2:.1}" stroke="#888" stroke-width="0.8" fill="none"/>"##
            );
        }
    }
    // Each name twice: a white outline, then the letters over it. Renderers that ignore
    // paint-order (cairosvg) draw an outlined text's stroke over its fill; two texts need
    // nothing beyond SVG 1.1.
    for (halo, fill) in [(true, "white"), (false, "#222")] {
        let stroke = if halo {
            r#" stroke="white" stroke-width="3" stroke-linejoin="round""#
        } else {
            ""
        };
        let class = if halo { "halo" } else { "label" };
        for l in &lay.labels {
            let _ = writeln!(
                out,
                r#"<text class="{class}" x="{:.1}" y="{:.1}" font-size="{LABEL_SIZE}" text-anchor="{}" fill="{fill}"{stroke}>{}</text>"#,
                l.x,
                l.y,
                l.anchor,
                escape(&l.text)
            );
        }
    }
    let unlabelled = lay.bones.len() - lay.labels.len();
    if unlabelled > 0 {
        let _ = writeln!(
            out,
            r##"<text x="{}" y="{}" font-size="12" fill="#666" text-anchor="middle">{unlabelled} {} no room for a name: the legend lists them all</text>"##,
            width / 2.0,
            40.0 + PANEL_H + 8.0,
            if unlabelled == 1 {
                "bone had"
            } else {
                "bones had"
            }
        );
    }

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
    for (i, reason) in &m.unmapped {
        let (x, y) = (20.0 + col_w * (k % 3) as f64, y0 + 16.0 * (k / 3) as f64);
        let what = match reason {
            super::Reason::Helper(_) => "helper",
            _ => "unmapped",
        };
        let _ = writeln!(
            out,
            r##"<rect x="{x}" y="{}" width="10" height="10" fill="{GREY}"/><text x="{}" y="{y}" font-size="12" fill="#666">{} ({what})</text>"##,
            y - 9.0,
            x + 14.0,
            escape(&a.names[*i])
        );
        k += 1;
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_to_segment_distances() {
        let r = Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 10.0,
            y1: 4.0,
        };
        // Beside, above a corner, crossing without an end inside, and one end inside.
        assert!((r.distance_to_segment((12.0, -5.0), (12.0, 9.0)) - 2.0).abs() < 1e-9);
        assert!((r.distance_to_segment((13.0, 8.0), (20.0, 8.0)) - 5.0).abs() < 1e-9);
        assert_eq!(r.distance_to_segment((-5.0, 2.0), (15.0, 2.0)), 0.0);
        assert_eq!(r.distance_to_segment((5.0, 2.0), (50.0, 50.0)), 0.0);
    }

    #[test]
    fn widths_follow_the_font() {
        // DejaVu Sans at 11 px: "Skeleton_arm_joint_L__4_" is 139.6 px wide, rounded per letter
        // a little more; an unknown letter counts a whole em.
        let w = text_width("Skeleton_arm_joint_L__4_", 11.0);
        assert!((139.6..146.0).contains(&w), "{w}");
        assert_eq!(text_width("é", 10.0), 10.0);
        assert!(text_width("iiii", 11.0) < text_width("MMMM", 11.0) / 2.0);
    }
}
