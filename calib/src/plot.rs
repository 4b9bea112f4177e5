//! A small hand-written SVG line plot: axes from zero to a round number, ticks at 1, 2 or 5 times a power of
//! ten, labels, several series (lines or markers), a legend. Enough to look at a test's curves without a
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
    Markers,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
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

pub fn svg(chart: &Chart) -> String {
    let points = || chart.series.iter().flat_map(|s| s.points.iter());
    let x_axis = Axis::fit(points().map(|p| p.0));
    let y_axis = Axis::fit(points().map(|p| p.1));
    let (w, h) = (WIDTH - LEFT - RIGHT, HEIGHT - TOP - BOTTOM);
    let px = |x: f64| LEFT + x_axis.fraction(x) * w;
    let py = |y: f64| TOP + h - y_axis.fraction(y) * h;

    let mut out = String::new();
    let _ = write!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
<clipPath id="area"><rect x="{LEFT}" y="{TOP}" width="{w}" height="{h}"/></clipPath>
<text x="{}" y="24" text-anchor="middle" font-size="15">{}</text>
"#,
        LEFT + 0.5 * w,
        escape(chart.title)
    );
    for x in x_axis.ticks() {
        let _ = writeln!(
            out,
            r##"<line x1="{0:.1}" y1="{TOP}" x2="{0:.1}" y2="{1}" stroke="#e4e4e4"/><text x="{0:.1}" y="{2}" text-anchor="middle">{3}</text>"##,
            px(x),
            TOP + h,
            TOP + h + 18.0,
            x_axis.label(x)
        );
    }
    for y in y_axis.ticks() {
        let _ = writeln!(
            out,
            r##"<line x1="{LEFT}" y1="{0:.1}" x2="{1}" y2="{0:.1}" stroke="#e4e4e4"/><text x="{2}" y="{3:.1}" text-anchor="end">{4}</text>"##,
            py(y),
            LEFT + w,
            LEFT - 6.0,
            py(y) + 4.0,
            y_axis.label(y)
        );
    }
    let _ = write!(
        out,
        r#"<rect x="{LEFT}" y="{TOP}" width="{w}" height="{h}" fill="none" stroke="black"/>
<text x="{}" y="{}" text-anchor="middle">{}</text>
<text transform="translate(18 {}) rotate(-90)" text-anchor="middle">{}</text>
"#,
        LEFT + 0.5 * w,
        HEIGHT - 14.0,
        escape(chart.x_label),
        TOP + 0.5 * h,
        escape(chart.y_label)
    );
    for (k, s) in chart.series.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let finite = s
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite());
        let coords: Vec<(f64, f64)> = finite.map(|&(x, y)| (px(x), py(y))).collect();
        out.push_str(&draw(&coords, s.style, colour));
    }
    out.push_str(&legend(chart.series));
    out.push_str("</svg>\n");
    out
}

fn draw(coords: &[(f64, f64)], style: Style, colour: &str) -> String {
    match style {
        Style::Line => {
            let path: Vec<String> = coords
                .iter()
                .map(|(x, y)| format!("{x:.1},{y:.1}"))
                .collect();
            format!(
                r#"<polyline clip-path="url(#area)" fill="none" stroke="{colour}" stroke-width="1.6" points="{}"/>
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

/// In the bottom-right corner, which stays empty for the curves drawn here: they rise from the origin, and a
/// test stops once the stress has fallen to 70% of its peak.
fn legend(series: &[Series]) -> String {
    let longest = series.iter().map(|s| s.label.chars().count()).max();
    let Some(longest) = longest else {
        return String::new();
    };
    let width = 36.0 + 7.0 * longest as f64;
    let height = 8.0 + 18.0 * series.len() as f64;
    let (x, y) = (
        WIDTH - RIGHT - 10.0 - width,
        HEIGHT - BOTTOM - 10.0 - height,
    );
    let mut out = format!(
        r##"<rect x="{x}" y="{y}" width="{width}" height="{height}" fill="white" fill-opacity="0.85" stroke="#999"/>
"##
    );
    for (k, s) in series.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let row = y + 17.0 + 18.0 * k as f64;
        let sample = match s.style {
            Style::Line => vec![(x + 6.0, row - 4.0), (x + 26.0, row - 4.0)],
            Style::Markers => vec![(x + 16.0, row - 4.0)],
        };
        out.push_str(&draw(&sample, s.style, colour));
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
            Series {
                label: "a & b".into(),
                points: vec![(0.0, 0.0), (1.0, 2.0), (2.0, f64::NAN)],
                style: Style::Line,
            },
            Series {
                label: "peaks".into(),
                points: vec![(1.0, 1.0)],
                style: Style::Markers,
            },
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
}
