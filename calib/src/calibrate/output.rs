//! The output folder: `micro.toml` (readable by `calibrate measure`), `report.json` and `report.html` with
//! its SVG plots (each target's error against run time, the final curves, the sensitivity table, the table of
//! targets reached).

use std::fmt::Write;
use std::path::Path;

use super::targets::{TargetKind, Targets};
use super::Report;
use crate::plot::{self, Chart, Series, Style};
use crate::Failure;

pub fn write(dir: &Path, report: &Report, targets: &Targets) -> Result<(), Failure> {
    let json = serde_json::to_string_pretty(report)
        .map_err(|e| Failure::Run(format!("report.json: {e}")))?;
    for (name, text) in [
        ("micro.toml", micro_file(report)),
        ("report.json", json + "\n"),
        ("report.html", html(report, targets)),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text)
            .map_err(|e| Failure::Run(format!("cannot write {}: {e}", path.display())))?;
    }
    Ok(())
}

fn micro_file(report: &Report) -> String {
    format!(
        "# Calibrated by `calibrate --targets {}`; see report.html beside this file.\n{}",
        report.targets_file,
        report.micro.to_toml_string()
    )
}

/// The result table as text, for the terminal.
pub fn table(report: &Report) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<24} {:>14} {:>14} {:>8} {:>6} {:>6} {:>8}  seeds mean ± std",
        "target", "value", "reached", "error", "tol", "evals", "time"
    );
    for r in &report.rows {
        let reached = r.reached.map_or("-".into(), |v| r.target.shown(v));
        let error = r
            .error
            .map_or("-".into(), |e| format!("{:+.1}%", 100.0 * e));
        let spread = match (r.seed_mean, r.seed_std) {
            (Some(m), Some(s)) => format!("{} ± {:.1}%", r.target.shown(m), 100.0 * s / m.abs()),
            (Some(m), None) => r.target.shown(m),
            _ => "-".into(),
        };
        let _ = writeln!(
            out,
            "{:<24} {:>14} {:>14} {:>8} {:>5.0}% {:>6} {:>7.0}s  {}{}",
            r.target.key(),
            r.target.shown(r.value),
            reached,
            error,
            100.0 * r.tolerance,
            r.evaluations,
            r.stage_s,
            spread,
            if r.within { "" } else { "  (not reached)" }
        );
    }
    let _ = writeln!(
        out,
        "run time {:.0} s recorded ({:.0} s wall this run, {} tests replayed){}",
        report.spent_s,
        report.wall_s,
        report.replayed_tests,
        report
            .full_ucs_equivalents
            .map_or(String::new(), |e| format!(
                ", {e:.1} full-size UCS equivalents"
            ))
    );
    out
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn html(report: &Report, targets: &Targets) -> String {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>rockdem calibration</title>\
         <style>body{font-family:sans-serif;max-width:1000px;margin:auto}table{border-collapse:collapse}\
         td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}th{background:#eee}\
         .miss{color:#b00}</style></head><body>\n",
    );
    let _ = writeln!(
        h,
        "<h1>Calibration against {}</h1>",
        escape(&report.targets_file)
    );
    let _ = writeln!(
        h,
        "<p>Explore tier: {}D, size x{}, strain rate {} /s. Confirm tier: {}D, size x{}, strain rate {} /s. \
         Recorded run time {:.0} s{}; {} evaluations.</p>",
        report.explore.dim,
        report.explore.scale,
        report.explore.strain_rate,
        report.confirm.dim,
        report.confirm.scale,
        report.confirm.strain_rate,
        report.spent_s,
        report
            .full_ucs_equivalents
            .map_or(String::new(), |e| format!(
                " ({e:.1} times one full-tier UCS test)"
            )),
        report.evaluations
    );
    h +=
        "<h2>Targets</h2>\n<table><tr><th>target</th><th>value</th><th>reached (confirm tier)</th>\
          <th>error</th><th>tolerance</th><th>evaluations</th><th>stage time (s)</th>\
          <th>seed mean</th><th>seed std</th></tr>\n";
    for r in &report.rows {
        let class = if r.within { "" } else { " class=\"miss\"" };
        let _ = writeln!(
            h,
            "<tr{class}><td style=\"text-align:left\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.0}%</td>\
             <td>{}</td><td>{:.0}</td><td>{}</td><td>{}</td></tr>",
            r.target.key(),
            r.target.shown(r.value),
            r.reached.map_or("-".into(), |v| r.target.shown(v)),
            r.error.map_or("-".into(), |e| format!("{:+.1}%", 100.0 * e)),
            100.0 * r.tolerance,
            r.evaluations,
            r.stage_s,
            r.seed_mean.map_or("-".into(), |v| r.target.shown(v)),
            r.seed_std
                .zip(r.seed_mean)
                .map_or("-".into(), |(s, m)| format!("{:.1}%", 100.0 * s / m.abs())),
        );
    }
    h += "</table>\n";
    let _ = writeln!(
        h,
        "<p>Seed spread over seeds {:?} in the {} tier.</p>",
        report.spread_seeds, report.spread_tier
    );
    h += "<h2>Calibrated micro parameters</h2>\n<table><tr><th>parameter</th><th>value</th></tr>\n";
    for p in &targets.free {
        let _ = writeln!(
            h,
            "<tr><td style=\"text-align:left\">{}</td><td>{}</td></tr>",
            p.kind.field(),
            p.kind.shown(p.kind.get(&report.micro))
        );
    }
    h += "</table>\n<h2>Error against run time</h2>\n";
    h += &error_plot(report, targets);
    h += "<h2>Stages</h2>\n";
    for s in &report.stages {
        let _ = writeln!(
            h,
            "<h3>{}</h3><p>{} evaluations, {:.0} s recorded run time, {}.</p>",
            s.stage.name(),
            s.evaluations,
            s.spent_s,
            if s.reached {
                "every target reached"
            } else {
                "<span class=\"miss\">not every target reached</span>"
            }
        );
        for (k, r) in s.rounds.iter().enumerate() {
            let _ = writeln!(
                h,
                "<p>Round {}: {}; bias (confirm/explore) {}; confirm {}.</p>",
                k + 1,
                escape(&r.nlopt),
                r.bias
                    .iter()
                    .map(|(t, b)| format!("{} {b:.3}", t.key()))
                    .collect::<Vec<_>>()
                    .join(", "),
                r.confirm
                    .iter()
                    .map(|(t, v)| format!("{} {}", t.key(), t.shown(*v)))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        if let Some(sens) = &s.sensitivity {
            h += "<table><tr><th>d(output/target)/d(parameter, normalised)</th>";
            for p in &sens.params {
                let _ = write!(h, "<th>{}</th>", escape(p));
            }
            h += "</tr>\n";
            for (t, row) in sens.targets.iter().zip(&sens.matrix) {
                let _ = write!(h, "<tr><td style=\"text-align:left\">{}</td>", t.key());
                for x in row {
                    let _ = write!(h, "<td>{x:.3}</td>");
                }
                h += "</tr>\n";
            }
            h += "<tr><td style=\"text-align:left\">determined by the targets</td>";
            for d in &sens.determined {
                let _ = write!(h, "<td>{}</td>", if *d { "yes" } else { "no" });
            }
            let _ = writeln!(
                h,
                "</tr></table><p>Singular values: {}.</p>",
                sens.singular_values
                    .iter()
                    .map(|v| format!("{v:.3}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    h += "<h2>Final curves (confirm tier)</h2>\n";
    h += &curve_plots(report, targets);
    h += "<h2>Cost of a test by tier</h2>\n<table><tr><th>tier</th><th>test</th><th>runs</th>\
          <th>mean time (s)</th></tr>\n";
    for c in &report.tier_costs {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.1}</td></tr>",
            c.tier,
            c.test.name(),
            c.runs,
            c.mean_s
        );
    }
    h += "</table>\n</body></html>\n";
    h
}

/// Each target's estimated full-tier error (percent, absolute) against the cumulative run time.
fn error_plot(report: &Report, targets: &Targets) -> String {
    let series: Vec<Series> = targets
        .targets
        .iter()
        .map(|t| {
            let points = report
                .history
                .iter()
                .filter_map(|p| {
                    p.errors
                        .get(&t.kind)
                        .map(|e| (p.spent_s / 60.0, 100.0 * e.abs()))
                })
                .map(|(x, y)| (x, y.min(100.0)))
                .collect();
            Series::new(t.kind.key(), points, Style::Markers)
        })
        .collect();
    plot::svg(&Chart {
        title: "estimated error of each target (explore points corrected by the tier bias)",
        x_label: "recorded run time (min)",
        y_label: "|error| (%), capped at 100",
        series: &series,
    })
}

fn curve_plots(report: &Report, targets: &Targets) -> String {
    let groups: [(&str, &str, &str, &[&str]); 3] = [
        (
            "compression",
            "axial strain (%)",
            "axial stress (MPa)",
            &["uniaxial", "triaxial"],
        ),
        (
            "joint closure",
            "closure (mm)",
            "normal stress (MPa)",
            &["closure"],
        ),
        (
            "direct shear",
            "shear displacement (mm)",
            "shear stress (MPa)",
            &["shear"],
        ),
    ];
    let mut out = String::new();
    for (title, x, y, prefixes) in groups {
        let mut series: Vec<Series> = report
            .final_curves
            .iter()
            .filter(|c| prefixes.iter().any(|p| c.label.starts_with(p)))
            .map(|c| Series::new(c.label.clone(), c.points.clone(), Style::Line))
            .collect();
        if title == "joint closure" {
            series.extend(target_closure(report, targets));
        }
        if series.is_empty() {
            continue;
        }
        out += &plot::svg(&Chart {
            title,
            x_label: x,
            y_label: y,
            series: &series,
        });
        out.push('\n');
    }
    if report
        .rows
        .iter()
        .any(|r| r.target == TargetKind::JointClosureB)
    {
        out += "<p>The closure is the jointed specimen's shortening minus the intact one's at the same \
                stress, as a lab reads it.</p>\n";
    }
    out
}

/// The target closure law `sigma = A exp(B D)` over the loaded range, with the target's B and the target's A
/// (the reached one where the targets give none), beside the measured curve.
fn target_closure(report: &Report, targets: &Targets) -> Option<Series> {
    let b = targets.target(TargetKind::JointClosureB)?.value;
    let a = targets
        .target(TargetKind::JointClosureA)
        .map(|t| t.value)
        .or_else(|| report.final_values.get(&TargetKind::JointClosureA).copied())?;
    let max = targets.tests.closure_max_stress;
    let points = (1..=40)
        .map(|k| max * k as f64 / 40.0)
        .filter(|&s| s >= a)
        .map(|s| (1e3 * (s / a).ln() / b, s / 1e6))
        .collect();
    Some(Series::new("target law", points, Style::Dashed))
}
