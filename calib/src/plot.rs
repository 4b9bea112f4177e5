//! A small hand-written SVG line plot: axes from zero to a round number, ticks at 1, 2 or 5 times a power of
//! ten, labels, several series (lines, dashed lines or markers), a legend; and a picture of a specimen at one
//! scale (ball outlines, a joint line, markers for bond breaks). Enough to look at a test's curves without a
//! plotting stack; everything about drawing lives in this one file.

use std::fmt::Write;

const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 440.0;
const LEFT: f64 = 72.0;
const RIGHT: f64 = 24.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 56.0;
const COLOURS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
];
/// About five intervals per axis keeps the tick labels apart.
const TICKS: f64 = 5.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    Line,
    /// A line for what was fitted or assumed rather than measured.
    Dashed,
    Markers,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    /// Index into the palette; `None` takes the series' position, so a fit can share its data's colour.
    pub colour: Option<usize>,
}

impl Series {
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Series {
            label: label.into(),
            points,
            style,
            colour: None,
        }
    }

    pub fn coloured(self, colour: usize) -> Self {
        Series {
            colour: Some(colour),
            ..self
        }
    }

    fn colour_at(&self, position: usize) -> &'static str {
        COLOURS[self.colour.unwrap_or(position) % COLOURS.len()]
    }
}

pub struct Chart<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub series: &'a [Series],
}

/// An axis over round numbers that takes in zero and all the data, with its tick interval.
struct Axis {
    lo: f64,
    hi: f64,
    step: f64,
    /// The step's power of ten, which fixes the decimals of the labels.
    exponent: i32,
}

impl Axis {
    fn fit(values: impl Iterator<Item = f64>) -> Axis {
        let (lo, hi) = values
            .filter(|v| v.is_finite())
            .fold((0.0f64, 0.0f64), |(l, h), v| (l.min(v), h.max(v)));
        // A little headroom keeps a peak off the frame.
        let span = if hi > lo { 1.03 * (hi - lo) } else { 1.0 };
        let (step, exponent) = round_step(span / TICKS);
        Axis {
            lo: (lo / step).floor() * step,
            hi: ((lo + span) / step).ceil() * step,
            step,
            exponent,
        }
    }

    /// Ticks as integer multiples of the step, so zero is exactly zero and never prints as "-0.0".
    fn ticks(&self) -> Vec<f64> {
        let first = (self.lo / self.step).round() as i64;
        let last = (self.hi / self.step).round() as i64;
        (first..=last).map(|k| k as f64 * self.step).collect()
    }

    fn label(&self, v: f64) -> String {
        let decimals = (-self.exponent).max(0) as usize;
        format!("{v:.decimals$}")
    }

    /// Where `v` falls between 0 (lo) and 1 (hi).
    fn fraction(&self, v: f64) -> f64 {
        (v - self.lo) / (self.hi - self.lo)
    }
}

/// The smallest of 1, 2 and 5 times a power of ten that is at least `raw`, with that power. Negative powers
/// divide by an exact 10^k, so a step of 0.001 is the literal 0.001 and its ticks print cleanly.
fn round_step(raw: f64) -> (f64, i32) {
    let exponent = raw.log10().floor() as i32;
    let times_ten_to = |m: f64, e: i32| {
        if e < 0 {
            m / 10f64.powi(-e)
        } else {
            m * 10f64.powi(e)
        }
    };
    [(1.0, exponent), (2.0, exponent), (5.0, exponent)]
        .into_iter()
        .find(|&(m, e)| times_ten_to(m, e) >= raw * (1.0 - 1e-9))
        .map_or((times_ten_to(1.0, exponent + 1), exponent + 1), |(m, e)| {
            (times_ten_to(m, e), e)
        })
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The plotting rectangle and its axes, in pixels.
struct Frame {
    x_axis: Axis,
    y_axis: Axis,
    w: f64,
    h: f64,
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        LEFT + self.x_axis.fraction(x) * self.w
    }

    fn py(&self, y: f64) -> f64 {
        TOP + self.h - self.y_axis.fraction(y) * self.h
    }

    /// The SVG's opening, title, grid, tick labels, frame and axis labels for a picture `height` tall.
    fn open(&self, height: f64, title: &str, x_label: &str, y_label: &str) -> String {
        let (w, h) = (self.w, self.h);
        let mut out = String::new();
        let _ = write!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}" viewBox="0 0 {WIDTH} {height}" font-family="sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
<clipPath id="area"><rect x="{LEFT}" y="{TOP}" width="{w}" height="{h}"/></clipPath>
<text x="{}" y="24" text-anchor="middle" font-size="15">{}</text>
"#,
            LEFT + 0.5 * w,
            escape(title)
        );
        for x in self.x_axis.ticks() {
            let _ = writeln!(
                out,
                r##"<line x1="{0:.1}" y1="{TOP}" x2="{0:.1}" y2="{1}" stroke="#e4e4e4"/><text x="{0:.1}" y="{2}" text-anchor="middle">{3}</text>"##,
                self.px(x),
                TOP + h,
                TOP + h + 18.0,
                self.x_axis.label(x)
            );
        }
        for y in self.y_axis.ticks() {
            let _ = writeln!(
                out,
                r##"<line x1="{LEFT}" y1="{0:.1}" x2="{1}" y2="{0:.1}" stroke="#e4e4e4"/><text x="{2}" y="{3:.1}" text-anchor="end">{4}</text>"##,
                self.py(y),
                LEFT + w,
                LEFT - 6.0,
                self.py(y) + 4.0,
                self.y_axis.label(y)
            );
        }
        let _ = write!(
            out,
            r#"<rect x="{LEFT}" y="{TOP}" width="{w}" height="{h}" fill="none" stroke="black"/>
<text x="{}" y="{}" text-anchor="middle">{}</text>
<text transform="translate(18 {}) rotate(-90)" text-anchor="middle">{}</text>
"#,
            LEFT + 0.5 * w,
            TOP + h + BOTTOM - 14.0,
            escape(x_label),
            TOP + 0.5 * h,
            escape(y_label)
        );
        out
    }

    /// Where the legend box goes: the inner corner that covers the fewest points, bottom-right first (it stays
    /// empty for curves that rise from the origin, and a test stops once the stress has fallen to 70% of its
    /// peak), then top-left (a closure curve, rising ever faster), top-right, bottom-left.
    fn legend_corner(&self, series: &[Series]) -> (f64, f64) {
        let (w, h) = legend_size(series);
        let (left, right) = (LEFT + 10.0, LEFT + self.w - 10.0 - w);
        let (top, bottom) = (TOP + 10.0, TOP + self.h - 10.0 - h);
        let covered = |&(x, y): &(f64, f64)| {
            series
                .iter()
                .flat_map(|s| s.points.iter())
                .filter(|p| {
                    let (px, py) = (self.px(p.0), self.py(p.1));
                    (x..=x + w).contains(&px) && (y..=y + h).contains(&py)
                })
                .count()
        };
        let corners = [(right, bottom), (left, top), (right, top), (left, bottom)];
        // min_by_key keeps the first of equals, so the order above breaks ties.
        corners
            .into_iter()
            .min_by_key(covered)
            .unwrap_or((right, bottom))
    }

    /// Every series in its colour, non-finite points left out.
    fn series(&self, series: &[Series]) -> String {
        let mut out = String::new();
        for (k, s) in series.iter().enumerate() {
            let coords: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|&(x, y)| (self.px(x), self.py(y)))
                .collect();
            out.push_str(&draw(&coords, s.style, s.colour_at(k)));
        }
        out
    }
}

pub fn svg(chart: &Chart) -> String {
    let points = || chart.series.iter().flat_map(|s| s.points.iter());
    let frame = Frame {
        x_axis: Axis::fit(points().map(|p| p.0)),
        y_axis: Axis::fit(points().map(|p| p.1)),
        w: WIDTH - LEFT - RIGHT,
        h: HEIGHT - TOP - BOTTOM,
    };
    let mut out = frame.open(HEIGHT, chart.title, chart.x_label, chart.y_label);
    out.push_str(&frame.series(chart.series));
    let (x, y) = frame.legend_corner(chart.series);
    out.push_str(&legend(chart.series, x, y));
    out.push_str("</svg>\n");
    out
}

/// A specimen seen from the side at one scale in both directions (a circle stays round): ball outlines,
/// horizontal guide lines such as a joint, and marker series such as bond breaks, with the legend under the
/// frame where it covers nothing.
pub struct Picture<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    /// (x, y, radius) outlines.
    pub circles: &'a [(f64, f64, f64)],
    /// (y, name) of lines across the whole picture.
    pub guides: &'a [(f64, &'a str)],
    pub series: &'a [Series],
}

/// The tallest picture drawn; a slender specimen gets narrower instead.
const MAX_PICTURE_HEIGHT: f64 = 640.0;

pub fn picture(p: &Picture) -> String {
    let circles = p.circles.iter().filter(|c| c.2.is_finite());
    let xs = circles
        .clone()
        .flat_map(|&(x, _, r)| [x - r, x + r])
        .chain(p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)));
    let ys = circles
        .flat_map(|&(_, y, r)| [y - r, y + r])
        .chain(p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1)))
        .chain(p.guides.iter().map(|g| g.0));
    let (x_axis, y_axis) = (Axis::fit(xs), Axis::fit(ys));
    let scale = ((WIDTH - LEFT - RIGHT) / (x_axis.hi - x_axis.lo))
        .min(MAX_PICTURE_HEIGHT / (y_axis.hi - y_axis.lo));
    let frame = Frame {
        w: scale * (x_axis.hi - x_axis.lo),
        h: scale * (y_axis.hi - y_axis.lo),
        x_axis,
        y_axis,
    };
    let (legend_w, legend_h) = legend_size(p.series);
    let height = (TOP + frame.h + BOTTOM + legend_h + 10.0).ceil();
    let mut out = frame.open(height, p.title, p.x_label, p.y_label);
    for &(x, y, r) in p.circles {
        if x.is_finite() && y.is_finite() && r.is_finite() {
            let _ = writeln!(
                out,
                r##"<circle clip-path="url(#area)" cx="{:.1}" cy="{:.1}" r="{:.2}" fill="none" stroke="#9a9a9a" stroke-width="0.7"/>"##,
                frame.px(x),
                frame.py(y),
                r * scale
            );
        }
    }
    for &(y, name) in p.guides {
        let _ = writeln!(
            out,
            r##"<line x1="{LEFT}" y1="{0:.1}" x2="{1:.1}" y2="{0:.1}" stroke="black" stroke-width="1.4" stroke-dasharray="8 4"/><text x="{2:.1}" y="{3:.1}" text-anchor="end">{4}</text>"##,
            frame.py(y),
            LEFT + frame.w,
            LEFT + frame.w - 4.0,
            frame.py(y) - 4.0,
            escape(name)
        );
    }
    out.push_str(&frame.series(p.series));
    let legend_x = (LEFT + frame.w - legend_w).max(LEFT);
    out.push_str(&legend(p.series, legend_x, TOP + frame.h + BOTTOM));
    out.push_str("</svg>\n");
    out
}

fn draw(coords: &[(f64, f64)], style: Style, colour: &str) -> String {
    match style {
        Style::Line | Style::Dashed => {
            let path: Vec<String> = coords
                .iter()
                .map(|(x, y)| format!("{x:.1},{y:.1}"))
                .collect();
            let dash = match style {
                Style::Dashed => r#" stroke-dasharray="6 4""#,
                _ => "",
            };
            format!(
                r#"<polyline clip-path="url(#area)" fill="none" stroke="{colour}" stroke-width="1.6"{dash} points="{}"/>
"#,
                path.join(" ")
            )
        }
        Style::Markers => coords
            .iter()
            .map(|(x, y)| {
                format!(
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="4" fill="{colour}"/>
"#
                )
            })
            .collect(),
    }
}

/// Width and height of the legend box of `series` (zero without any).
fn legend_size(series: &[Series]) -> (f64, f64) {
    match series.iter().map(|s| s.label.chars().count()).max() {
        Some(longest) => (
            36.0 + 7.0 * longest as f64,
            8.0 + 18.0 * series.len() as f64,
        ),
        None => (0.0, 0.0),
    }
}

/// The legend box with its top-left corner at (x, y).
fn legend(series: &[Series], x: f64, y: f64) -> String {
    if series.is_empty() {
        return String::new();
    }
    let (width, height) = legend_size(series);
    let mut out = format!(
        r##"<rect x="{x}" y="{y}" width="{width}" height="{height}" fill="white" fill-opacity="0.85" stroke="#999"/>
"##
    );
    for (k, s) in series.iter().enumerate() {
        let row = y + 17.0 + 18.0 * k as f64;
        let sample = match s.style {
            Style::Line | Style::Dashed => vec![(x + 6.0, row - 4.0), (x + 26.0, row - 4.0)],
            Style::Markers => vec![(x + 16.0, row - 4.0)],
        };
        out.push_str(&draw(&sample, s.style, s.colour_at(k)));
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{row}">{}</text>"#,
            x + 32.0,
            escape(&s.label)
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_data() {
        let axis = Axis::fit([0.3, 5.57].into_iter());
        assert_eq!((axis.lo, axis.hi, axis.step), (0.0, 6.0, 2.0));
        assert_eq!(axis.ticks(), vec![0.0, 2.0, 4.0, 6.0]);
        let axis = Axis::fit([0.0042].into_iter());
        assert_eq!(axis.step, 0.001);
        assert_eq!(axis.label(0.003), "0.003");
    }

    #[test]
    fn every_series_is_drawn_and_named() {
        let series = [
            Series::new(
                "a & b",
                vec![(0.0, 0.0), (1.0, 2.0), (2.0, f64::NAN)],
                Style::Line,
            ),
            Series::new("peaks", vec![(1.0, 1.0)], Style::Markers),
        ];
        let chart = Chart {
            title: "t",
            x_label: "x",
            y_label: "y",
            series: &series,
        };
        let text = svg(&chart);
        assert!(text.contains("a &amp; b") && text.contains("peaks"));
        assert_eq!(
            text.matches("<polyline").count(),
            2,
            "curve and its legend sample"
        );
        assert!(!text.contains("NaN"));
    }

    #[test]
    fn the_legend_avoids_the_data() {
        let line = |y: f64| -> Vec<Series> {
            let points = (0..=50).map(|k| (1.5 * f64::from(k) / 50.0, y)).collect();
            vec![Series::new("data", points, Style::Line)]
        };
        // Both axes run from 0 to 1.5 (1 with headroom, rounded to a tick).
        let frame = Frame {
            x_axis: Axis::fit([0.0, 1.0].into_iter()),
            y_axis: Axis::fit([0.0, 1.0].into_iter()),
            w: WIDTH - LEFT - RIGHT,
            h: HEIGHT - TOP - BOTTOM,
        };
        // Data along the bottom (a closure curve's slow start): the legend goes top-left.
        assert_eq!(frame.legend_corner(&line(0.08)), (LEFT + 10.0, TOP + 10.0));
        // Data along the top (a curve that rises and levels off): bottom-right, the first choice.
        let (x, y) = frame.legend_corner(&line(1.45));
        assert!(
            x > LEFT + 0.5 * frame.w && y > TOP + 0.5 * frame.h,
            "{x} {y}"
        );
    }

    #[test]
    fn a_picture_keeps_circles_round_and_names_its_layers() {
        let circles = [(-15.0, -7.5, 1.0), (15.0, 7.5, 1.0), (0.0, 0.0, f64::NAN)];
        let series = [
            Series::new("tension breaks (1)", vec![(1.0, 0.5)], Style::Markers).coloured(0),
            Series::new("shear breaks (0)", vec![], Style::Markers).coloured(1),
        ];
        let text = picture(&Picture {
            title: "cracks",
            x_label: "x (mm)",
            y_label: "height (mm)",
            circles: &circles,
            guides: &[(0.0, "joint")],
            series: &series,
        });
        assert!(text.starts_with("<svg") && text.ends_with("</svg>\n"));
        assert!(text.contains(">joint</text>") && text.contains("stroke-dasharray"));
        assert!(text.contains("tension breaks (1)") && text.contains("shear breaks (0)"));
        assert!(!text.contains("NaN"));
        // Two outlines, one break, two legend samples.
        assert_eq!(text.matches("<circle").count(), 5);
        // One scale: the frame is as much wider than tall as its axes' spans.
        let frame = |key: &str| -> f64 {
            let at = text.find(r#"fill="none" stroke="black""#).unwrap();
            let start = text[..at].rfind("<rect").unwrap();
            let tag = &text[start..at];
            let from = tag.find(&format!(" {key}=\"")).unwrap() + key.len() + 3;
            tag[from..].split('"').next().unwrap().parse().unwrap()
        };
        let ratio = frame("width") / frame("height");
        assert!((ratio - 40.0 / 20.0).abs() < 1e-9, "{ratio}");
    }
}
