//! Stick-figure pictures of retrieval results (paper Fig. 8) and of one
//! motion's key-frame sequence (paper Fig. 4), as hand-written SVG.
//!
//! Input is the world position of the 16 canonical joints per frame
//! ([`motion_model::CANON_JOINTS`] order, Y up, file units — what
//! `mocap_parse::canonical_positions` returns) and the key-frame indices to
//! draw. Choices the paper leaves open, made so a picture reads at a glance:
//!
//! * **Camera.** A side view per motion, fixed for the whole motion: the
//!   camera looks along the hips' left–right axis (`LHip − RHip`, on the
//!   ground plane) *at the first drawn key-frame*, so the body faces right
//!   on the page and later turns of the body stay visible as turns
//!   ([`View::FirstKeyframe`], the default). [`View::PerFigure`] re-aims
//!   the camera at every figure instead (every figure seen exactly from its
//!   side; turning is hidden). When the hips give no horizontal axis (a
//!   degenerate pose) the previous heading, else +X, is used.
//! * **Place.** Each figure stands in its own slot: the root's horizontal
//!   travel is removed, its height is kept, so jumps and lying down show.
//!   The ground line of a motion is the lowest joint over *all* its frames.
//! * **Scale.** Consistent within a picture and independent of the
//!   skeleton's size and units: every motion is scaled so that its body
//!   size — the median over frames of the Head–Neck–Chest–Root–Hip–Knee–Ankle
//!   chain length, which does not change with the pose — is
//!   [`RenderOptions::body_frac`] of the figure height.
//! * **Colours.** Left limbs blue, right limbs red, the centre body (pelvis,
//!   spine, neck, head) neutral grey; far (left) limbs are drawn first, as
//!   the camera stands on the body's right.
//! * **Too many key-frames.** A results row shows at most
//!   [`RenderOptions::max_figures`] figures, evenly spread over the
//!   key-frames (first and last always included) and says "k of n"; a
//!   strip wraps onto more lines instead and shows every key-frame.
//!   Key-frame indices beyond the frames, or frames holding a non-finite
//!   position, are skipped and counted in the row's caption.
//!
//! Output is deterministic: coordinates with `{:.1}`, no timestamps, titles
//! XML-escaped. Each row (each wrapped line of a strip) is one
//! `<g class="row">`.
//!
//! ```
//! use retrieve::render::{results_svg, FigureRow, RenderOptions};
//! let pose = [[0.0, 1.0, 0.0]; 16];
//! let row = FigureRow { title: "query: walk".into(), frames: vec![pose; 3], keyframes: vec![0, 2] };
//! let svg = results_svg(&[row], &RenderOptions::default());
//! assert!(svg.starts_with("<svg") && svg.matches("<g class=\"row\"").count() == 1);
//! ```

use motion_model::CANON_JOINTS;
use std::fmt::Write as _;

/// A pose: world positions of the 16 canonical joints, Y up.
pub type Pose = [[f64; 3]; 16];

/// One motion to draw: a caption, its frames, the frames to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureRow {
    /// Caption above the row (label, distance, id: the caller composes it).
    pub title: String,
    pub frames: Vec<Pose>,
    /// 0-based frame indices, in the order to draw them.
    pub keyframes: Vec<usize>,
}

/// Where the camera stands (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum View {
    /// Side view fixed per motion at the first drawn key-frame's heading.
    #[default]
    FirstKeyframe,
    /// Side view re-aimed at each figure's own heading.
    PerFigure,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Figures per row (a strip wraps after this many).
    pub max_figures: usize,
    /// Width of one figure's slot, px.
    pub figure_width: f64,
    /// Height of one figure's slot, px (ground line at its bottom).
    pub figure_height: f64,
    /// Body size as a share of `figure_height`; the rest is headroom for
    /// jumps and raised arms.
    pub body_frac: f64,
    /// Stroke width of the bones, px.
    pub stroke: f64,
    pub view: View,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            max_figures: 10,
            figure_width: 70.0,
            figure_height: 120.0,
            body_frac: 0.72,
            stroke: 2.5,
            view: View::FirstKeyframe,
        }
    }
}

const LEFT: &str = "#1f6fd1";
const RIGHT: &str = "#d62728";
const CENTRE: &str = "#555555";
const MARGIN: f64 = 12.0;
const TITLE_H: f64 = 20.0;
const CAPTION_H: f64 = 16.0;
const LEGEND_H: f64 = 22.0;

/// Which side of the body a joint belongs to, from its canonical name.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Side {
    Left,
    Right,
    Centre,
}

fn side(joint: usize) -> Side {
    let name = CANON_JOINTS[joint].name;
    if name.starts_with('L') {
        Side::Left
    } else if name.starts_with('R') && name != "Root" {
        Side::Right
    } else {
        Side::Centre
    }
}

/// Bones as (parent, child) joint indices, each coloured by its child's side.
fn bones() -> Vec<(usize, usize)> {
    CANON_JOINTS
        .iter()
        .enumerate()
        .filter_map(|(c, j)| j.parent.map(|p| (motion_model::canon::joint_index(p).expect("canonical parent"), c)))
        .collect()
}

fn idx(name: &str) -> usize {
    motion_model::canon::joint_index(name).expect("canonical joint")
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn finite(p: &Pose) -> bool {
    p.iter().all(|j| j.iter().all(|v| v.is_finite()))
}

/// Pose-independent body size: the median over frames of the head-to-ankle
/// chain through the left leg. Falls back to 1 for degenerate input so the
/// picture is still drawn.
fn body_size(frames: &[Pose]) -> f64 {
    let chain = ["Head", "Neck", "Chest", "Root", "LHip", "LKnee", "LAnkle"].map(idx);
    let mut lens: Vec<f64> = frames
        .iter()
        .filter(|p| finite(p))
        .map(|p| chain.windows(2).map(|w| dist(&p[w[0]], &p[w[1]])).sum::<f64>())
        .filter(|l| *l > 0.0 && l.is_finite())
        .collect();
    if lens.is_empty() {
        return 1.0;
    }
    lens.sort_by(f64::total_cmp);
    lens[lens.len() / 2]
}

/// Unit forward direction (x, z) on the ground plane: left × up, where left
/// is the hips' axis. None when the hips are vertical or coincide.
fn heading(p: &Pose) -> Option<(f64, f64)> {
    let (l, r) = (p[idx("LHip")], p[idx("RHip")]);
    let (lx, lz) = (l[0] - r[0], l[2] - r[2]);
    let n = (lx * lx + lz * lz).sqrt();
    // Relative to the hip width, so the test is the same in any unit: an
    // axis pointing almost straight up (a cartwheel) gives no heading.
    let width = dist(&l, &r);
    if width.is_nan() || width == 0.0 || n <= 1e-3 * width {
        return None;
    }
    // left × up with up = +Y: (lx, 0, lz) × (0, 1, 0) = (-lz, 0, lx).
    Some((-lz / n, lx / n))
}

/// Picks at most `max` entries evenly from `n`, first and last included.
fn spread(n: usize, max: usize) -> Vec<usize> {
    if n <= max || max == 0 {
        return (0..n).collect();
    }
    if max == 1 {
        return vec![0];
    }
    let mut out: Vec<usize> = (0..max).map(|k| (k * (n - 1) + (max - 1) / 2) / (max - 1)).collect();
    out.dedup();
    out
}

/// A motion prepared for drawing: the frames to draw and how to map them.
struct Prepared {
    scale: f64,
    figures: Vec<(usize, Pose)>,
    skipped: usize,
}

fn prepare(row: &FigureRow, keys: &[usize], opts: &RenderOptions) -> Prepared {
    let ground =
        row.frames.iter().filter(|p| finite(p)).flat_map(|p| p.iter().map(|j| j[1])).fold(f64::INFINITY, f64::min);
    let ground = if ground.is_finite() { ground } else { 0.0 };
    let scale = opts.figure_height * opts.body_frac / body_size(&row.frames);
    let mut skipped = 0;
    let mut figures = Vec::new();
    let mut fixed: Option<(f64, f64)> = None;
    let mut last = (1.0, 0.0);
    for &k in keys {
        let Some(p) = row.frames.get(k).filter(|p| finite(p)) else {
            skipped += 1;
            continue;
        };
        let h = match opts.view {
            View::FirstKeyframe => *fixed.get_or_insert_with(|| heading(p).unwrap_or(last)),
            View::PerFigure => heading(p).unwrap_or(last),
        };
        last = h;
        let root = p[idx("Root")];
        let mut out = [[0.0; 3]; 16];
        for (j, q) in p.iter().enumerate() {
            let (dx, dz) = (q[0] - root[0], q[2] - root[2]);
            // Screen x: along the heading; depth: along the hips' axis.
            out[j] = [dx * h.0 + dz * h.1, q[1] - ground, dx * h.1 - dz * h.0];
        }
        figures.push((k, out));
    }
    Prepared { scale, figures, skipped }
}

/// Escapes text for XML content and attribute values.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            // XML 1.0 forbids most control characters even when escaped.
            c if (c as u32) < 0x20 && c != '\t' && c != '\n' && c != '\r' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

fn draw_figure(svg: &mut String, pose: &Pose, cx: f64, base: f64, scale: f64, frame: usize, opts: &RenderOptions) {
    let bones = bones();
    let at = |j: usize| (cx + pose[j][0] * scale, base - pose[j][1] * scale);
    let _ = writeln!(svg, r##"<g class="figure" data-frame="{frame}">"##);
    for want in [Side::Left, Side::Centre, Side::Right] {
        let colour = match want {
            Side::Left => LEFT,
            Side::Right => RIGHT,
            Side::Centre => CENTRE,
        };
        for &(p, c) in bones.iter().filter(|(_, c)| side(*c) == want) {
            let (x1, y1) = at(p);
            let (x2, y2) = at(c);
            let _ = writeln!(svg, r##"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{colour}"/>"##);
        }
    }
    let (hx, hy) = at(idx("Head"));
    let r = (opts.figure_height * 0.045).max(2.0);
    let _ = writeln!(svg, r##"<circle cx="{hx:.1}" cy="{hy:.1}" r="{r:.1}" fill="{CENTRE}"/>"##);
    let _ = writeln!(
        svg,
        r##"<text class="frame" x="{cx:.1}" y="{:.1}" text-anchor="middle">{frame}</text>"##,
        base + 12.0
    );
    let _ = writeln!(svg, "</g>");
}

/// Draws one line of figures; returns its height.
fn draw_row(
    svg: &mut String,
    title: Option<&str>,
    prep: &Prepared,
    figs: &[usize],
    y0: f64,
    opts: &RenderOptions,
    caption: &str,
) -> f64 {
    let _ = writeln!(svg, r##"<g class="row">"##);
    let mut y = y0;
    if let Some(t) = title {
        let _ = writeln!(svg, r##"<text class="title" x="{MARGIN:.1}" y="{:.1}">{}</text>"##, y + 14.0, xml_escape(t));
        y += TITLE_H;
    }
    let base = y + opts.figure_height;
    let width = opts.figure_width * figs.len().max(1) as f64;
    let _ = writeln!(
        svg,
        r##"<line class="ground" x1="{MARGIN:.1}" y1="{base:.1}" x2="{:.1}" y2="{base:.1}" stroke="#999999" stroke-width="1"/>"##,
        MARGIN + width
    );
    if figs.is_empty() {
        let _ = writeln!(
            svg,
            r##"<text class="note" x="{:.1}" y="{:.1}">(no key-frames to draw)</text>"##,
            MARGIN + 4.0,
            base - 8.0
        );
    }
    for (slot, &f) in figs.iter().enumerate() {
        let (frame, pose) = &prep.figures[f];
        let cx = MARGIN + opts.figure_width * (slot as f64 + 0.5);
        draw_figure(svg, pose, cx, base, prep.scale, *frame, opts);
    }
    y = base + CAPTION_H;
    if !caption.is_empty() {
        let _ = writeln!(
            svg,
            r##"<text class="note" x="{:.1}" y="{:.1}">{}</text>"##,
            MARGIN,
            y + 10.0,
            xml_escape(caption)
        );
        y += CAPTION_H;
    }
    let _ = writeln!(svg, "</g>");
    y - y0
}

fn header(width: f64, height: f64, opts: &RenderOptions) -> String {
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.1}" height="{height:.1}" viewBox="0 0 {width:.1} {height:.1}" font-family="sans-serif" font-size="12">"##
    );
    let _ = writeln!(svg, r##"<rect x="0" y="0" width="{width:.1}" height="{height:.1}" fill="#ffffff"/>"##);
    let _ = writeln!(
        svg,
        r##"<style>line{{stroke-linecap:round}} .figure line{{stroke-width:{:.1}px}} .frame,.note{{font-size:10px;fill:#666666}} .title{{font-weight:bold}}</style>"##,
        opts.stroke
    );
    svg
}

fn legend(svg: &mut String) {
    let y = MARGIN + 8.0;
    let _ = writeln!(svg, r##"<g class="legend">"##);
    for (k, (name, colour)) in
        [("left limbs", LEFT), ("right limbs", RIGHT), ("centre body", CENTRE)].iter().enumerate()
    {
        let x = MARGIN + 110.0 * k as f64;
        let _ = writeln!(
            svg,
            r##"<line x1="{x:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{colour}" stroke-width="3"/>"##,
            x + 18.0
        );
        let _ = writeln!(svg, r##"<text x="{:.1}" y="{:.1}">{name}</text>"##, x + 24.0, y + 4.0);
    }
    let _ = writeln!(svg, "</g>");
}

fn row_height(opts: &RenderOptions, title: bool, caption: bool) -> f64 {
    (if title { TITLE_H } else { 0.0 }) + opts.figure_height + CAPTION_H + if caption { CAPTION_H } else { 0.0 }
}

fn finish(svg: String) -> String {
    svg + "</svg>\n"
}

fn caption(shown: usize, total: usize, skipped: usize) -> String {
    let mut parts = Vec::new();
    if shown < total {
        parts.push(format!("{shown} of {total} key-frames shown"));
    }
    if skipped > 0 {
        parts.push(format!("{skipped} key-frame(s) skipped: out of range or not finite"));
    }
    parts.join("; ")
}

/// Paper Fig. 8: one row per motion (the query first, then the results in
/// rank order), stick figures at its key-frames, its title above.
pub fn results_svg(rows: &[FigureRow], opts: &RenderOptions) -> String {
    let max = opts.max_figures.max(1);
    let prepared: Vec<(Prepared, Vec<usize>, String)> = rows
        .iter()
        .map(|row| {
            let prep = prepare(row, &row.keyframes, opts);
            let figs = spread(prep.figures.len(), max);
            let cap = caption(figs.len(), prep.figures.len(), prep.skipped);
            (prep, figs, cap)
        })
        .collect();
    let width = 2.0 * MARGIN + opts.figure_width * max as f64;
    let width = width.max(2.0 * MARGIN + 330.0);
    let height = MARGIN
        + LEGEND_H
        + prepared.iter().map(|(_, _, c)| row_height(opts, true, !c.is_empty())).sum::<f64>()
        + MARGIN;
    let mut svg = header(width, height, opts);
    legend(&mut svg);
    let mut y = MARGIN + LEGEND_H;
    for (row, (prep, figs, cap)) in rows.iter().zip(&prepared) {
        y += draw_row(&mut svg, Some(&row.title), prep, figs, y, opts, cap);
    }
    finish(svg)
}

/// Paper Fig. 4: one motion's key-frame sequence, every key-frame drawn,
/// wrapped onto as many lines (`<g class="row">` each) as
/// [`RenderOptions::max_figures`] requires.
pub fn strip_svg(row: &FigureRow, opts: &RenderOptions) -> String {
    let max = opts.max_figures.max(1);
    let prep = prepare(row, &row.keyframes, opts);
    let n = prep.figures.len();
    let lines: Vec<Vec<usize>> =
        if n == 0 { vec![vec![]] } else { (0..n).collect::<Vec<_>>().chunks(max).map(<[usize]>::to_vec).collect() };
    let cap = caption(n, n, prep.skipped);
    let width = (2.0 * MARGIN + opts.figure_width * max.min(n.max(1)) as f64).max(2.0 * MARGIN + 330.0);
    let height = MARGIN
        + LEGEND_H
        + lines
            .iter()
            .enumerate()
            .map(|(i, _)| row_height(opts, i == 0, i + 1 == lines.len() && !cap.is_empty()))
            .sum::<f64>()
        + MARGIN;
    let mut svg = header(width, height, opts);
    legend(&mut svg);
    let mut y = MARGIN + LEGEND_H;
    for (i, figs) in lines.iter().enumerate() {
        let title = (i == 0).then_some(row.title.as_str());
        let c = if i + 1 == lines.len() { cap.as_str() } else { "" };
        y += draw_row(&mut svg, title, &prep, figs, y, opts, c);
    }
    finish(svg)
}

/// The XML check of this crate's tests: the document must parse as XML
/// (roxmltree: balanced tags, quoted attributes, known entities, one root).
/// Returns the element names in document order.
#[cfg(test)]
pub(crate) mod xmlcheck {
    pub fn elements(s: &str) -> Result<Vec<String>, String> {
        let doc = roxmltree::Document::parse(s).map_err(|e| e.to_string())?;
        Ok(doc.descendants().filter(|n| n.is_element()).map(|n| n.tag_name().name().to_string()).collect())
    }

    #[test]
    fn the_checker_rejects_broken_documents() {
        assert!(elements("<svg><g></g></svg>").is_ok());
        assert!(elements("<svg><g></svg>").is_err());
        assert!(elements("<svg><text>a & b</text></svg>").is_err());
        assert!(elements("<svg><line x=1/></svg>").is_err());
        assert!(elements("<svg/><svg/>").is_err());
        assert!(elements("<svg><text>a &amp; b</text></svg>").is_ok());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A standing figure facing +Z (its left is +X), in metres, feet on y=0,
    /// shifted by `at` on the ground.
    pub(crate) fn standing(at: [f64; 3], scale: f64) -> Pose {
        let mut p = [[0.0; 3]; 16];
        let set = |p: &mut Pose, n: &str, v: [f64; 3]| {
            p[idx(n)] = [at[0] + v[0] * scale, at[1] + v[1] * scale, at[2] + v[2] * scale]
        };
        set(&mut p, "Root", [0.0, 1.0, 0.0]);
        set(&mut p, "LHip", [0.1, 1.0, 0.0]);
        set(&mut p, "RHip", [-0.1, 1.0, 0.0]);
        set(&mut p, "Chest", [0.0, 1.3, 0.0]);
        set(&mut p, "LKnee", [0.1, 0.5, 0.05]);
        set(&mut p, "RKnee", [-0.1, 0.5, 0.05]);
        set(&mut p, "Neck", [0.0, 1.5, 0.0]);
        set(&mut p, "LShoulder", [0.2, 1.45, 0.0]);
        set(&mut p, "RShoulder", [-0.2, 1.45, 0.0]);
        set(&mut p, "LAnkle", [0.1, 0.0, 0.0]);
        set(&mut p, "RAnkle", [-0.1, 0.0, 0.0]);
        set(&mut p, "Head", [0.0, 1.7, 0.0]);
        set(&mut p, "LElbow", [0.25, 1.15, 0.0]);
        set(&mut p, "RElbow", [-0.25, 1.15, 0.0]);
        // The right wrist reaches forward so the view's direction is testable.
        set(&mut p, "LWrist", [0.25, 0.9, 0.0]);
        set(&mut p, "RWrist", [-0.25, 1.15, 0.3]);
        p
    }

    /// Rotates a pose about +Y by `a` radians around the origin.
    fn turned(p: &Pose, a: f64) -> Pose {
        let (s, c) = a.sin_cos();
        p.map(|q| [c * q[0] + s * q[2], q[1], -s * q[0] + c * q[2]])
    }

    fn attr(tag: &str, name: &str) -> f64 {
        let k = tag.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        tag[k..k + tag[k..].find('"').unwrap()].parse().unwrap()
    }

    /// The <line> tags of the n-th figure.
    fn figure_lines(svg: &str, n: usize) -> Vec<String> {
        let fig = svg.split("<g class=\"figure\"").nth(n + 1).unwrap();
        let fig = &fig[..fig.find("</g>").unwrap()];
        fig.lines().filter(|l| l.starts_with("<line")).map(str::to_string).collect()
    }

    fn row(title: &str, frames: Vec<Pose>) -> FigureRow {
        let n = frames.len();
        FigureRow { title: title.into(), frames, keyframes: (0..n).collect() }
    }

    #[test]
    fn one_row_group_per_motion_and_well_formed() {
        let p = standing([0.0; 3], 1.0);
        let rows = vec![row("query & <walk>", vec![p; 3]), row("2. run d=0.5", vec![p; 2]), row("3. none", vec![])];
        let svg = results_svg(&rows, &RenderOptions::default());
        let names = xmlcheck::elements(&svg).unwrap();
        assert_eq!(names[0], "svg");
        assert_eq!(svg.matches("<g class=\"row\">").count(), 3);
        assert_eq!(svg.matches("<g class=\"figure\"").count(), 5);
        // 15 bones per figure, plus the legend's three swatches and a ground per row.
        assert_eq!(svg.matches("<line").count(), 5 * 15 + 3 + 3);
        assert!(svg.contains("query &amp; &lt;walk&gt;"));
        assert!(svg.contains("(no key-frames to draw)"));
    }

    #[test]
    fn bytes_are_deterministic_and_fixed_format() {
        let p = standing([0.3, 0.0, -2.0], 1.0);
        let rows = vec![row("a", vec![p, turned(&p, 0.3)])];
        let a = results_svg(&rows, &RenderOptions::default());
        let b = results_svg(&rows.clone(), &RenderOptions::default());
        assert_eq!(a, b);
        // Every number in a coordinate attribute has exactly one decimal.
        for l in figure_lines(&a, 0) {
            for name in ["x1", "y1", "x2", "y2"] {
                let k = l.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
                let v = &l[k..k + l[k..].find('"').unwrap()];
                assert_eq!(v.split('.').nth(1).map(str::len), Some(1), "{v}");
            }
        }
    }

    #[test]
    fn scale_is_body_size_normalised() {
        // The same pose in metres and in centimetres draws identically.
        let m = standing([0.0; 3], 1.0);
        let cm = standing([0.0; 3], 100.0);
        let a = results_svg(&[row("x", vec![m])], &RenderOptions::default());
        let b = results_svg(&[row("x", vec![cm])], &RenderOptions::default());
        assert_eq!(a, b);
        // Body size (head→ankle chain) maps to body_frac × figure height.
        let o = RenderOptions::default();
        let head = svg_head(&a);
        let ground = o.figure_height + MARGIN + LEGEND_H + TITLE_H;
        let chain = body_size(&[m]);
        let expect = 1.7 / chain * o.figure_height * o.body_frac;
        assert!((ground - head - expect).abs() < 0.11, "head at {head}, ground {ground}, expect {expect}");
    }

    fn svg_head(svg: &str) -> f64 {
        let c = svg.lines().find(|l| l.starts_with("<circle")).unwrap();
        attr(c, "cy")
    }

    #[test]
    fn side_view_faces_right_whatever_the_heading() {
        // The right wrist reaches forward: it must be drawn right of the
        // root in every heading, and the picture must not depend on where
        // on the ground or in which direction the motion was captured.
        let p = standing([0.0; 3], 1.0);
        let base = results_svg(&[row("x", vec![p])], &RenderOptions::default());
        for a in [0.0, 1.0, 2.5, -2.0, 3.1] {
            let q = turned(&standing([4.0, 0.0, -7.0], 1.0), a);
            let svg = results_svg(&[row("x", vec![q])], &RenderOptions::default());
            assert_eq!(svg, base, "heading {a}");
        }
        // RWrist's bone is the last right bone: (RElbow, RWrist).
        let lines = figure_lines(&base, 0);
        let wrist = lines.last().unwrap();
        let cx = MARGIN + RenderOptions::default().figure_width * 0.5;
        assert!(attr(wrist, "x2") > cx + 5.0, "{wrist}");
        assert!(wrist.contains(RIGHT));
    }

    #[test]
    fn first_keyframe_camera_shows_turns_per_figure_hides_them() {
        let p = standing([0.0; 3], 1.0);
        let frames = vec![p, turned(&p, std::f64::consts::FRAC_PI_2)];
        let fixed = results_svg(&[row("x", frames.clone())], &RenderOptions::default());
        let l0 = figure_lines(&fixed, 0);
        let l1 = figure_lines(&fixed, 1);
        // Shifted by one slot, the two figures differ under a fixed camera…
        let shift = |l: &String| attr(l, "x2");
        assert!((shift(l1.last().unwrap()) - shift(l0.last().unwrap()) - 70.0).abs() > 1.0);
        let per = results_svg(&[row("x", frames)], &RenderOptions { view: View::PerFigure, ..Default::default() });
        let m0 = figure_lines(&per, 0);
        let m1 = figure_lines(&per, 1);
        // …and are the same figure one slot apart when re-aimed per figure.
        for (a, b) in m0.iter().zip(&m1) {
            assert!((attr(b, "x2") - attr(a, "x2") - 70.0).abs() < 0.11);
            assert!((attr(b, "y2") - attr(a, "y2")).abs() < 0.11);
        }
    }

    #[test]
    fn left_right_and_centre_colours() {
        let svg = results_svg(&[row("x", vec![standing([0.0; 3], 1.0)])], &RenderOptions::default());
        let lines = figure_lines(&svg, 0);
        let count = |c: &str| lines.iter().filter(|l| l.contains(c)).count();
        // Left: hip, knee, ankle, shoulder, elbow, wrist bones; same right.
        assert_eq!((count(LEFT), count(RIGHT), count(CENTRE)), (6, 6, 3));
        // Far (left) side drawn first, near (right) last.
        assert!(lines[0].contains(LEFT) && lines[14].contains(RIGHT));
    }

    #[test]
    fn jumps_keep_their_height_and_travel_is_removed() {
        let p = standing([0.0; 3], 1.0);
        let up = standing([0.0, 0.5, 3.0], 1.0);
        let svg = results_svg(&[row("x", vec![p, up])], &RenderOptions::default());
        let (a, b) = (figure_lines(&svg, 0), figure_lines(&svg, 1));
        let o = RenderOptions::default();
        let lift = 0.5 * o.figure_height * o.body_frac / body_size(&[p]);
        for (l0, l1) in a.iter().zip(&b) {
            assert!((attr(l0, "y1") - attr(l1, "y1") - lift).abs() < 0.11);
            assert!((attr(l1, "x1") - attr(l0, "x1") - o.figure_width).abs() < 0.11);
        }
    }

    #[test]
    fn long_rows_are_thinned_strips_are_wrapped() {
        let p = standing([0.0; 3], 1.0);
        let r = FigureRow { title: "t".into(), frames: vec![p; 30], keyframes: (0..30).collect() };
        let o = RenderOptions { max_figures: 7, ..Default::default() };
        let res = results_svg(std::slice::from_ref(&r), &o);
        assert_eq!(res.matches("<g class=\"figure\"").count(), 7);
        assert!(res.contains("data-frame=\"0\"") && res.contains("data-frame=\"29\""));
        assert!(res.contains("7 of 30 key-frames shown"));
        let strip = strip_svg(&r, &o);
        xmlcheck::elements(&strip).unwrap();
        assert_eq!(strip.matches("<g class=\"figure\"").count(), 30);
        assert_eq!(strip.matches("<g class=\"row\">").count(), 5);
        assert_eq!(strip.matches("class=\"title\"").count(), 1);
    }

    #[test]
    fn hips_without_a_horizontal_axis_keep_the_previous_heading() {
        let p = standing([0.0; 3], 1.0);
        let mut up = p;
        up[idx("LHip")] = [0.0, 1.1, 0.0];
        up[idx("RHip")] = [0.0, 0.9, 0.0];
        assert_eq!(heading(&up), None);
        assert_eq!(heading(&p), Some((0.0, 1.0)));
        // Re-aimed per figure, the degenerate figure is seen as the one
        // before it was: the wrist still reaches to the right.
        let o = RenderOptions { view: View::PerFigure, ..Default::default() };
        let svg = results_svg(&[row("x", vec![p, up])], &o);
        let wrist = figure_lines(&svg, 1).last().unwrap().clone();
        assert!(attr(&wrist, "x2") > MARGIN + o.figure_width * 1.5 + 5.0, "{wrist}");
    }

    #[test]
    fn spread_picks_evenly_with_both_ends() {
        assert_eq!(spread(5, 10), vec![0, 1, 2, 3, 4]);
        assert_eq!(spread(10, 4), vec![0, 3, 6, 9]);
        assert_eq!(spread(11, 3), vec![0, 5, 10]);
        assert_eq!(spread(7, 1), vec![0]);
        for n in 1..40 {
            for m in 2..12 {
                let s = spread(n, m);
                assert_eq!(s.len(), n.min(m), "{n} {m}");
                assert!(s.windows(2).all(|w| w[0] < w[1]));
                assert_eq!((s[0], *s.last().unwrap()), (0, n - 1));
            }
        }
    }

    #[test]
    fn bad_keyframes_and_non_finite_poses_are_skipped_not_panicked() {
        let p = standing([0.0; 3], 1.0);
        let mut bad = p;
        bad[3][1] = f64::NAN;
        let r = FigureRow { title: "t".into(), frames: vec![p, bad], keyframes: vec![0, 1, 9] };
        let svg = results_svg(std::slice::from_ref(&r), &RenderOptions::default());
        xmlcheck::elements(&svg).unwrap();
        assert_eq!(svg.matches("<g class=\"figure\"").count(), 1);
        assert!(svg.contains("2 key-frame(s) skipped"));
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
        let all_bad = FigureRow { title: "t".into(), frames: vec![bad], keyframes: vec![0] };
        xmlcheck::elements(&strip_svg(&all_bad, &RenderOptions::default())).unwrap();
    }

    /// Real clips: the side view faces the walking direction (a forward
    /// walk travels towards +x on the page, a backward walk towards −x), and
    /// skeletons in centimetres (Bandai-Namco), ASF units (CMU) and HDM05's
    /// scaled ASF stand the same height on the page.
    #[test]
    #[ignore = "needs MOCAP_DATA"]
    fn real_clips_face_their_walk_and_share_one_scale() {
        let dir = motion_model::testdata::need_data();
        let load = |rel: &str| {
            mocap_parse::canonical_positions(&dir.join(rel), &mocap_parse::ParseOptions::default())
                .unwrap_or_else(|e| panic!("{rel}: {e}"))
                .frames
        };
        // Travel of the root over the clip, along the first frame's heading.
        let travel = |frames: &[Pose]| {
            let h = heading(&frames[0]).unwrap();
            let (a, b) = (frames[0][idx("Root")], frames[frames.len() - 1][idx("Root")]);
            (b[0] - a[0]) * h.0 + (b[2] - a[2]) * h.1
        };
        let walk = load("bandai-namco-1/dataset-1_walk_normal_001.bvh");
        let back = load("bandai-namco-1/dataset-1_walk-back_normal_001.bvh");
        let cmu = load("cmu-asf-amc/02_01.amc");
        assert!(travel(&walk) > 0.0, "a forward walk goes right on the page");
        assert!(travel(&back) < 0.0, "a backward walk goes left on the page");
        assert!(travel(&cmu) > 0.0, "CMU 02_01 walks forward");
        // Standing height on the page: ground to head, first frame.
        let o = RenderOptions::default();
        let height = |frames: &[Pose]| {
            let p = prepare(&FigureRow { title: String::new(), frames: frames.to_vec(), keyframes: vec![0] }, &[0], &o);
            p.figures[0].1[idx("Head")][1] * p.scale
        };
        let hdm = load("hdm05-train/HDM_bd_depositFloorR_001_120.amc");
        let hs = [height(&walk), height(&cmu), height(&hdm)];
        let (lo, hi) = (hs.iter().copied().fold(f64::INFINITY, f64::min), hs.iter().copied().fold(0.0, f64::max));
        eprintln!("standing heights on the page: {hs:?}");
        assert!(hi / lo < 1.15, "standing heights on the page differ: {hs:?}");
        assert!(lo > 0.5 * o.figure_height && hi < o.figure_height, "{hs:?}");
    }
}
