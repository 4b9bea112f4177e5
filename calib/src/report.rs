//! What a measurement is turned into: a table for a person (MPa, GPa, deg), JSON for a program, and in an
//! output directory the curves as CSV with SVG plots beside them.

use std::path::{Path, PathBuf};

use rockdem::lab::CurvePoint;

use crate::measure::{BrazilianOutput, Output, TestOutput, TriaxialOutput, UcsOutput};
use crate::plot::{self, Chart, Series, Style};
use crate::Failure;

pub fn mpa(pa: f64) -> String {
    format!("{:.2} MPa", pa / 1e6)
}

/// A stress the user gave, as round as they wrote it ("0.5 MPa", not "0.50 MPa").
pub fn nominal_mpa(pa: f64) -> String {
    format!("{} MPa", pa / 1e6)
}

fn row(label: &str, value: String) -> String {
    format!("  {label:<22}{value}\n")
}

pub fn table(out: &Output) -> String {
    let mut text = format!(
        "{} test, {}D specimen: {} balls, {} bonds, {} contacts\n",
        out.test, out.dim, out.balls, out.bonds, out.contacts
    );
    text.push_str(&match &out.result {
        TestOutput::Ucs(u) => ucs_rows(u),
        TestOutput::Triaxial(t) => triaxial_rows(t),
        TestOutput::Brazilian(b) => brazilian_rows(b),
    });
    let g = &out.genesis;
    text.push_str(&row(
        "genesis",
        format!(
            "porosity {:.3}, coordination {:.2}, floaters {} grown / {} removed, isotropic stress {}, \
             {} steps, {:.1} s",
            g.porosity,
            g.coordination,
            g.floaters_grown,
            g.floaters_removed,
            mpa(g.isotropic_stress_pa),
            g.steps,
            g.wall_s
        ),
    ));
    text.push_str(&row("strain rate", format!("{} /s", out.strain_rate_per_s)));
    text.push_str(&row(
        "total",
        format!("{} steps, {:.1} s", out.steps, out.wall_s),
    ));
    text
}

fn breaks(tension: usize, shear: usize) -> String {
    format!("{tension} tension, {shear} shear")
}

fn ucs_rows(u: &UcsOutput) -> String {
    let mut text = row(
        "Young's modulus",
        format!("{:.3} GPa", u.young_modulus_pa / 1e9),
    );
    text += &row("Poisson's ratio", format!("{:.3}", u.poisson_ratio));
    text += &row("UCS", mpa(u.ucs_pa));
    text += &row("peak strain", format!("{:.3} %", 100.0 * u.peak_strain));
    text += &row("bond breaks", breaks(u.breaks_tension, u.breaks_shear));
    if let (Some(half), Some(change)) = (u.ucs_half_rate_pa, u.ucs_rate_change) {
        text += &row(
            "UCS at half rate",
            format!("{} ({:+.2} %)", mpa(half), 100.0 * change),
        );
    }
    text
}

fn triaxial_rows(t: &TriaxialOutput) -> String {
    let mut text = row("friction angle", format!("{:.1} deg", t.friction_angle_deg));
    text += &row("cohesion", mpa(t.cohesion_pa));
    text += &row("fit R^2", format!("{:.4}", t.fit_r2));
    text += &format!(
        "  {:<12}{:<12}{:<26}{}\n",
        "confining", "peak", "bond breaks", "steps"
    );
    for r in &t.runs {
        text += &format!(
            "  {:<12}{:<12}{:<26}{}\n",
            nominal_mpa(r.confining_pa),
            mpa(r.peak_pa),
            breaks(r.breaks_tension, r.breaks_shear),
            r.steps
        );
    }
    text
}

fn brazilian_rows(b: &BrazilianOutput) -> String {
    let mut text = row("tensile strength", mpa(b.tensile_strength_pa));
    text += &row("peak force", format!("{:.3} kN", b.peak_force_n / 1e3));
    text += &row("bond breaks", breaks(b.breaks_tension, b.breaks_shear));
    text
}

pub fn json(out: &Output) -> Result<String, Failure> {
    serde_json::to_string_pretty(out).map_err(|e| Failure::Run(format!("cannot write JSON: {e}")))
}

/// Writes the curves (CSV), their plots (SVG) and `result.json` into `dir`; returns the paths written.
pub fn write_files(dir: &Path, out: &Output) -> Result<Vec<PathBuf>, Failure> {
    let mut files: Vec<(String, String)> = match &out.result {
        TestOutput::Ucs(u) => ucs_files(u, out.strain_rate_per_s),
        TestOutput::Triaxial(t) => triaxial_files(t),
        TestOutput::Brazilian(b) => brazilian_files(b),
    };
    files.push(("result.json".into(), json(out)? + "\n"));
    files
        .into_iter()
        .map(|(name, text)| {
            let path = dir.join(name);
            std::fs::write(&path, text)
                .map_err(|e| Failure::Run(format!("cannot write {}: {e}", path.display())))?;
            Ok(path)
        })
        .collect()
}

fn stress_csv(curve: &[CurvePoint], area: f64) -> String {
    let mut text = String::from("step,axial_strain,axial_stress_pa,lateral_strain\n");
    for p in curve {
        text += &format!(
            "{},{},{},{}\n",
            p.step,
            p.axial_strain,
            p.force / area,
            p.lateral_strain
        );
    }
    text
}

/// Stress in MPa against strain in percent, the way stress-strain curves are read.
fn stress_series(label: String, curve: &[CurvePoint], area: f64) -> Series {
    Series::new(
        label,
        curve
            .iter()
            .map(|p| (100.0 * p.axial_strain, p.force / area / 1e6))
            .collect(),
        Style::Line,
    )
}

fn stress_chart(title: &str, series: &[Series]) -> String {
    plot::svg(&Chart {
        title,
        x_label: "axial strain (%)",
        y_label: "axial stress (MPa)",
        series,
    })
}

fn ucs_files(u: &UcsOutput, rate: f64) -> Vec<(String, String)> {
    let mut series = vec![stress_series(
        format!("strain rate {rate} /s"),
        &u.curve,
        u.area,
    )];
    let mut files = vec![("ucs_curve.csv".to_string(), stress_csv(&u.curve, u.area))];
    if let Some(half) = &u.half_rate_curve {
        series.push(stress_series(
            format!("strain rate {} /s", 0.5 * rate),
            half,
            u.area,
        ));
        files.push(("ucs_curve_half_rate.csv".into(), stress_csv(half, u.area)));
    }
    let title = format!("Uniaxial compression: UCS {}", mpa(u.ucs_pa));
    files.push(("ucs_curve.svg".into(), stress_chart(&title, &series)));
    files
}

/// sigma_1 = a + b sigma_3 of the fitted Mohr-Coulomb envelope, in the form the peaks are plotted in.
fn envelope(friction_angle_deg: f64, cohesion: f64) -> (f64, f64) {
    let sin = friction_angle_deg.to_radians().sin();
    let cos = friction_angle_deg.to_radians().cos();
    (
        2.0 * cohesion * cos / (1.0 - sin),
        (1.0 + sin) / (1.0 - sin),
    )
}

fn triaxial_files(t: &TriaxialOutput) -> Vec<(String, String)> {
    let mut files = vec![];
    let mut peaks = String::from("confining_pa,peak_pa,breaks_tension,breaks_shear,steps\n");
    let mut curves = vec![];
    for r in &t.runs {
        let label = nominal_mpa(r.confining_pa);
        let name = format!("triaxial_curve_{}.csv", label.replace(' ', ""));
        files.push((name, stress_csv(&r.curve, t.area)));
        curves.push(stress_series(
            format!("confining {label}"),
            &r.curve,
            t.area,
        ));
        peaks += &format!(
            "{},{},{},{},{}\n",
            r.confining_pa, r.peak_pa, r.breaks_tension, r.breaks_shear, r.steps
        );
    }
    files.push(("triaxial_peaks.csv".into(), peaks));
    files.push((
        "triaxial_curves.svg".into(),
        stress_chart("Triaxial compression", &curves),
    ));
    let (a, b) = envelope(t.friction_angle_deg, t.cohesion_pa);
    let top = t.runs.iter().map(|r| r.confining_pa).fold(0.0, f64::max);
    let fit = Series::new(
        format!(
            "fit: phi {:.1} deg, c {}, R^2 {:.3}",
            t.friction_angle_deg,
            mpa(t.cohesion_pa),
            t.fit_r2
        ),
        [0.0, top]
            .iter()
            .map(|&s3| (s3 / 1e6, (a + b * s3) / 1e6))
            .collect(),
        Style::Line,
    );
    let measured = Series::new(
        "peaks",
        t.runs
            .iter()
            .map(|r| (r.confining_pa / 1e6, r.peak_pa / 1e6))
            .collect(),
        Style::Markers,
    );
    let chart = Chart {
        title: "Mohr-Coulomb envelope",
        x_label: "confining stress sigma_3 (MPa)",
        y_label: "peak axial stress sigma_1 (MPa)",
        series: &[measured, fit],
    };
    files.push(("triaxial_envelope.svg".into(), plot::svg(&chart)));
    files
}

fn brazilian_files(b: &BrazilianOutput) -> Vec<(String, String)> {
    let mut csv = String::from("step,diametral_strain,force_n\n");
    for p in &b.curve {
        csv += &format!("{},{},{}\n", p.step, p.axial_strain, p.force);
    }
    let series = [Series::new(
        format!("tensile strength {}", mpa(b.tensile_strength_pa)),
        b.curve
            .iter()
            .map(|p| (100.0 * p.axial_strain, p.force / 1e3))
            .collect(),
        Style::Line,
    )];
    let chart = Chart {
        title: "Brazilian test",
        x_label: "diametral strain (%)",
        y_label: "platen force (kN)",
        series: &series,
    };
    vec![
        ("brazilian_curve.csv".into(), csv),
        ("brazilian_curve.svg".into(), plot::svg(&chart)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_of_zero_friction_is_flat_at_twice_the_cohesion() {
        assert_eq!(envelope(0.0, 1e6), (2e6, 1.0));
        let (a, b) = envelope(30.0, 1e6);
        assert!((b - 3.0).abs() < 1e-12 && (a - 2e6 * 3f64.sqrt()).abs() < 1e-6);
    }
}
