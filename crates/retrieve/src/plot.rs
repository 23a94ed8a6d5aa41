//! Precision–recall plot (paper Fig. 7) as hand-written SVG: recall on x,
//! precision on y, both 0..1 with ticks and a grid every 0.1, one coloured
//! polyline with point markers per curve, a legend on the right.
//!
//! Points are drawn in the order given (the 11-point interpolated curve is
//! already ordered by recall). Values outside 0..1 are clamped onto the
//! frame, non-finite points are dropped, so the plot never breaks on odd
//! input. Coordinates use `{:.1}`: same curves, same bytes.
//!
//! ```
//! let curves = vec![("elastic".to_string(), vec![(0.0, 1.0), (0.5, 0.8), (1.0, 0.4)])];
//! let svg = retrieve::plot::pr_svg(&curves, "Fig. 7");
//! assert_eq!(svg.matches("<polyline").count(), 1);
//! ```

use crate::render::xml_escape;
use std::fmt::Write as _;

/// Distinct colours (Tableau 10 order), reused cyclically past ten curves.
pub const PALETTE: [&str; 10] =
    ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];

/// Plot frame in px: the axes box is [LEFT, LEFT+SIZE] × [TOP, TOP+SIZE].
pub const LEFT: f64 = 60.0;
pub const TOP: f64 = 40.0;
pub const SIZE: f64 = 360.0;
const LEGEND_W: f64 = 170.0;

fn x_of(recall: f64) -> f64 {
    LEFT + recall.clamp(0.0, 1.0) * SIZE
}
fn y_of(precision: f64) -> f64 {
    TOP + (1.0 - precision.clamp(0.0, 1.0)) * SIZE
}

/// The precision–recall plot of `curves` (name, [(recall, precision)]).
pub fn pr_svg(curves: &[(String, Vec<(f64, f64)>)], title: &str) -> String {
    let mut s = String::new();
    header(&mut s, title);
    grid(&mut s);
    axes(&mut s);
    for (i, (name, pts)) in curves.iter().enumerate() {
        curve(&mut s, PALETTE[i % PALETTE.len()], name, pts);
    }
    legend(&mut s, curves);
    s.push_str("</svg>\n");
    s
}

/// The opening `<svg>`, the white background and the title.
fn header(s: &mut String, title: &str) {
    let width = LEFT + SIZE + 20.0 + LEGEND_W;
    let height = TOP + SIZE + 50.0;
    let _ = writeln!(
        s,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.1}" height="{height:.1}" viewBox="0 0 {width:.1} {height:.1}" font-family="sans-serif" font-size="12">"##
    );
    let _ = writeln!(s, r##"<rect x="0" y="0" width="{width:.1}" height="{height:.1}" fill="#ffffff"/>"##);
    let _ = writeln!(
        s,
        r##"<text class="title" x="{:.1}" y="24.0" text-anchor="middle" font-size="14" font-weight="bold">{}</text>"##,
        LEFT + SIZE / 2.0,
        xml_escape(title)
    );
}

/// Grid lines every 0.1 inside the frame.
fn grid(s: &mut String) {
    let _ = writeln!(s, r##"<g class="grid" stroke="#e0e0e0" stroke-width="1">"##);
    for k in 1..10 {
        let v = k as f64 / 10.0;
        let _ =
            writeln!(s, r##"<line x1="{:.1}" y1="{TOP:.1}" x2="{:.1}" y2="{:.1}"/>"##, x_of(v), x_of(v), TOP + SIZE);
        let _ =
            writeln!(s, r##"<line x1="{LEFT:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}"/>"##, y_of(v), LEFT + SIZE, y_of(v));
    }
    let _ = writeln!(s, "</g>");
}

/// The frame, its ticks and labels every 0.1, and the axis titles.
fn axes(s: &mut String) {
    let _ = writeln!(s, r##"<g class="axes">"##);
    let _ = writeln!(
        s,
        r##"<rect x="{LEFT:.1}" y="{TOP:.1}" width="{SIZE:.1}" height="{SIZE:.1}" fill="none" stroke="#333333" stroke-width="1"/>"##
    );
    for k in 0..=10 {
        let v = k as f64 / 10.0;
        let (x, y) = (x_of(v), y_of(v));
        let _ = writeln!(
            s,
            r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#333333"/>"##,
            TOP + SIZE,
            TOP + SIZE + 5.0
        );
        let _ = writeln!(s, r##"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{v:.1}</text>"##, TOP + SIZE + 18.0);
        let _ =
            writeln!(s, r##"<line x1="{:.1}" y1="{y:.1}" x2="{LEFT:.1}" y2="{y:.1}" stroke="#333333"/>"##, LEFT - 5.0);
        let _ = writeln!(s, r##"<text x="{:.1}" y="{:.1}" text-anchor="end">{v:.1}</text>"##, LEFT - 8.0, y + 4.0);
    }
    let _ = writeln!(
        s,
        r##"<text x="{:.1}" y="{:.1}" text-anchor="middle">recall</text>"##,
        LEFT + SIZE / 2.0,
        TOP + SIZE + 38.0
    );
    let _ = writeln!(
        s,
        r##"<text x="18.0" y="{:.1}" text-anchor="middle" transform="rotate(-90 18.0 {:.1})">precision</text>"##,
        TOP + SIZE / 2.0,
        TOP + SIZE / 2.0
    );
    let _ = writeln!(s, "</g>");
}

/// One curve: its polyline and point markers, non-finite points dropped.
fn curve(s: &mut String, colour: &str, name: &str, pts: &[(f64, f64)]) {
    let pts: Vec<(f64, f64)> =
        pts.iter().filter(|(r, p)| r.is_finite() && p.is_finite()).map(|&(r, p)| (x_of(r), y_of(p))).collect();
    let _ = writeln!(s, r##"<g class="curve" data-name="{}">"##, xml_escape(name));
    let list: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
    let _ = writeln!(s, r##"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"/>"##, list.join(" "));
    for (x, y) in &pts {
        let _ = writeln!(s, r##"<circle cx="{x:.1}" cy="{y:.1}" r="2.5" fill="{colour}"/>"##);
    }
    let _ = writeln!(s, "</g>");
}

/// A line of each curve's colour with its name, right of the frame.
fn legend(s: &mut String, curves: &[(String, Vec<(f64, f64)>)]) {
    let lx = LEFT + SIZE + 20.0;
    let _ = writeln!(s, r##"<g class="legend">"##);
    for (i, (name, _)) in curves.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let y = TOP + 10.0 + 20.0 * i as f64;
        let _ = writeln!(
            s,
            r##"<line x1="{lx:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{colour}" stroke-width="3"/>"##,
            lx + 22.0
        );
        let _ = writeln!(s, r##"<text x="{:.1}" y="{:.1}">{}</text>"##, lx + 28.0, y + 4.0, xml_escape(name));
    }
    let _ = writeln!(s, "</g>");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::xmlcheck;

    fn points(svg: &str) -> Vec<Vec<(f64, f64)>> {
        svg.lines()
            .filter(|l| l.starts_with("<polyline"))
            .map(|l| {
                let k = l.find("points=\"").unwrap() + 8;
                let list = &l[k..k + l[k..].find('"').unwrap()];
                list.split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect()
            })
            .collect()
    }

    fn eleven(f: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
        (0..=10).map(|k| k as f64 / 10.0).map(|r| (r, f(r))).collect()
    }

    #[test]
    fn one_polyline_per_curve_inside_the_axes() {
        let curves = vec![
            ("elastic".to_string(), eleven(|r| 1.0 - 0.4 * r)),
            ("NC".to_string(), eleven(|r| 0.8 - 0.5 * r)),
            ("NN <&>".to_string(), eleven(|r| 0.7 - 0.6 * r * r)),
            ("odd".to_string(), vec![(-0.5, 1.5), (f64::NAN, 0.3), (2.0, -1.0)]),
        ];
        let svg = pr_svg(&curves, "PR & co");
        xmlcheck::elements(&svg).unwrap();
        let pts = points(&svg);
        assert_eq!(pts.len(), 4);
        assert_eq!(pts.iter().map(Vec::len).collect::<Vec<_>>(), vec![11, 11, 11, 2]);
        for (x, y) in pts.iter().flatten() {
            assert!((LEFT..=LEFT + SIZE).contains(x) && (TOP..=TOP + SIZE).contains(y), "{x},{y}");
        }
        // (0, 1) is the top-left corner, (1, 0.6) on the right edge.
        assert_eq!(pts[0][0], (LEFT, TOP));
        assert_eq!(pts[0][10], (LEFT + SIZE, TOP + 0.4 * SIZE));
        assert!(svg.contains("NN &lt;&amp;&gt;") && svg.contains("PR &amp; co"));
        // Four distinct colours, each in the legend too.
        for c in &PALETTE[..4] {
            assert!(svg.matches(c).count() >= 2, "{c}");
        }
    }

    #[test]
    fn axes_have_eleven_ticks_each_and_a_grid() {
        let svg = pr_svg(&[], "empty");
        xmlcheck::elements(&svg).unwrap();
        assert_eq!(svg.matches(">0.5</text>").count(), 2);
        assert_eq!(svg.matches("text-anchor=\"end\">").count(), 11);
        let grid = svg.split("<g class=\"grid\"").nth(1).unwrap();
        let grid = &grid[..grid.find("</g>").unwrap()];
        assert_eq!(grid.matches("<line").count(), 18);
        assert_eq!(pr_svg(&[], "empty"), svg);
    }
}
