//! `calibrate measure` as a user meets it: a bad micro file or option exits 2 naming the field, without a
//! panic; a small 2D specimen runs in well under a second and its JSON, table and files hold what they should.

use std::path::{Path, PathBuf};
use std::process::Output;

use serde_json::Value;

mod common;
use common::{assert_refused, calibrate, read, scratch, stderr};

const TABLE2: &str = include_str!("../examples/table2.toml");

/// Table 2 with the first line starting with `old` replaced by `new` (removed when `new` is empty): the
/// first, so that `mu` is the ball friction of [micro] and not the joint's.
fn edited(text: &str, old: &str, new: &str) -> String {
    let Some(at) = text.lines().position(|l| l.starts_with(old)) else {
        panic!("no line starts with {old}");
    };
    text.lines()
        .enumerate()
        .filter_map(|(k, l)| match k == at {
            true => (!new.is_empty()).then(|| new.to_string()),
            false => Some(l.to_string()),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Table 2 on a 2D specimen small enough to run in a fraction of a second; 2D disks pack far denser than
/// 3D spheres, so the 3D porosity of Table 2 would leave every disk loose.
fn small_2d() -> String {
    let text = edited(TABLE2, "porosity", "porosity = 0.16");
    let text = edited(&text, "shape", "shape = \"rectangle\"");
    let text = edited(&text, "diameter", "width = \"20 mm\"");
    edited(&text, "height", "height = \"40 mm\"")
}

fn write_micro(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("micro.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn measure(test: &str, micro: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["measure", test, "--micro", micro.to_str().unwrap()];
    args.extend_from_slice(extra);
    calibrate(&args)
}

#[test]
fn a_bad_micro_file_is_refused_naming_the_field() {
    let dir = scratch("bad-micro");
    let cases = [
        (edited(TABLE2, "E_c", ""), "micro.E_c"),
        (
            edited(TABLE2, "mu", "mu = 0.55\nyoungs_modulus = \"1 GPa\""),
            "micro.youngs_modulus",
        ),
        (edited(TABLE2, "E_c", "E_c = \"1.2 mm\""), "micro.E_c"),
        (edited(TABLE2, "E_c", "E_c = nan"), "micro.E_c"),
        (
            edited(TABLE2, "Ebar_c", "Ebar_c = \"NaN GPa\""),
            "micro.Ebar_c",
        ),
    ];
    for (text, field) in cases {
        let micro = write_micro(&dir, &text);
        assert_refused(&measure("ucs", &micro, &["--dim", "2"]), field);
    }
}

#[test]
fn a_missing_micro_file_is_refused_naming_it() {
    let out = measure("ucs", Path::new("/nonexistent/micro.toml"), &[]);
    assert_refused(&out, "/nonexistent/micro.toml");
}

#[test]
fn bad_options_are_refused_naming_them() {
    let dir = scratch("bad-options");
    let micro = write_micro(&dir, &small_2d());
    assert_refused(&measure("ucs", &micro, &["--dim", "4"]), "dim");
    assert_refused(&measure("ucs", &micro, &["--dim", "two"]), "--dim");
    let bad_confining = ["--confining", "0.5 MPa,1 mm"];
    assert_refused(&measure("triaxial", &micro, &bad_confining), "confining");
    let one_stress = ["--confining", "1 MPa"];
    assert_refused(&measure("triaxial", &micro, &one_stress), "confining");
    let stray = ["--confining", "1 MPa,2 MPa"];
    assert_refused(&measure("ucs", &micro, &stray), "--confining");
    assert_refused(
        &measure("brazilian", &micro, &["--rate-check"]),
        "--rate-check",
    );
    let bad_rate = ["--strain-rate", "0.1 mm"];
    assert_refused(&measure("ucs", &micro, &bad_rate), "strain-rate");
    let frames = dir.join("frames");
    let no_frames = ["--vtk", frames.to_str().unwrap(), "--vtk-every", "0"];
    assert_refused(&measure("ucs", &micro, &no_frames), "vtk-every");
}

fn json_of(out: &Output) -> Value {
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(out));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn positive(v: &Value, key: &str) -> f64 {
    let x = v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number {key} in {v}"));
    assert!(x > 0.0, "{key} = {x}");
    x
}

#[test]
fn a_small_ucs_run_reports_the_macro_properties_and_writes_its_files() {
    let dir = scratch("ucs");
    let micro = write_micro(&dir, &small_2d());
    let files = dir.join("out");
    let frames = dir.join("frames");
    let args = [
        "--dim",
        "2",
        "--json",
        "--rate-check",
        "--out",
        files.to_str().unwrap(),
        "--vtk",
        frames.to_str().unwrap(),
        "--vtk-every",
        "5",
    ];
    let v = json_of(&measure("ucs", &micro, &args));
    assert_eq!(
        (v["test"].as_str(), v["dim"].as_u64()),
        (Some("ucs"), Some(2))
    );
    positive(&v, "young_modulus_pa");
    let (ucs, half) = (positive(&v, "ucs_pa"), positive(&v, "ucs_half_rate_pa"));
    let change = v["ucs_rate_change"].as_f64().unwrap();
    assert!(
        (change - (half - ucs) / ucs).abs() < 1e-12,
        "rate change {change} from UCS {ucs} Pa and {half} Pa at half the rate"
    );
    // Quasi-static loading: halving the rate moves the strength by a few percent, not more.
    assert!(
        change.abs() < 0.1,
        "the UCS moves {change} at half the rate"
    );
    for key in ["balls", "contacts", "bonds", "steps", "wall_s"] {
        positive(&v, key);
    }
    positive(&v["genesis"], "porosity");
    assert!(positive(&v, "steps") > positive(&v["genesis"], "steps"));

    let csv = read(&files, "ucs_curve.csv");
    assert!(csv.starts_with("step,axial_strain,axial_stress_pa,lateral_strain\n"));
    assert!(csv.lines().count() > 10);
    assert!(read(&files, "ucs_curve_half_rate.csv").lines().count() > 10);
    let svg = read(&files, "ucs_curve.svg");
    assert!(svg.starts_with("<svg") && svg.contains("<polyline"));
    let saved: Value = serde_json::from_str(&read(&files, "result.json")).unwrap();
    assert_eq!(saved["ucs_pa"], v["ucs_pa"]);

    // A frame every 5 recorded points (the curve's first point is the start, not a recorded one), listed in
    // the series with rising times.
    let records = csv.lines().count() - 2;
    let series = read(&frames, "ucs.pvd");
    let listed: Vec<(f64, &str)> = series
        .lines()
        .filter(|l| l.starts_with("<DataSet"))
        .map(|l| {
            let attribute = |name: &str| {
                l.split(&format!("{name}=\""))
                    .nth(1)
                    .unwrap()
                    .split('"')
                    .next()
                    .unwrap()
            };
            (attribute("timestep").parse().unwrap(), attribute("file"))
        })
        .collect();
    assert_eq!(
        listed.len(),
        records.div_ceil(5),
        "{records} points recorded"
    );
    assert!(
        listed.windows(2).all(|w| w[0].0 < w[1].0),
        "times do not rise"
    );
    // Each frame holds every ball (the platens' corners are points too).
    let balls = positive(&v, "balls") as usize;
    for (_, file) in &listed {
        let frame = read(&frames, file);
        let points: usize = frame
            .split("NumberOfPoints=\"")
            .nth(1)
            .and_then(|t| t.split('"').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or(0);
        assert!(
            points >= balls && frame.contains("Name=\"radius\""),
            "{file}"
        );
    }
    let half = read(&frames, "ucs_at_half_rate.pvd");
    assert!(half.contains("ucs_at_half_rate_00000.vtu"), "{half}");
}

/// The 3D path from the command line: Table 2's cylinder at 20 x 40 mm (about 300 balls) packed in its
/// 32-facet vessel and loaded; the strength is the largest stress of the written curve.
#[test]
fn a_small_3d_ucs_run_packs_the_cylinder_and_reads_its_curve() {
    let dir = scratch("ucs-3d");
    let text = edited(TABLE2, "diameter", "diameter = \"20 mm\"");
    let micro = write_micro(&dir, &edited(&text, "height", "height = \"40 mm\""));
    let files = dir.join("out");
    let args = ["--dim", "3", "--json", "--out", files.to_str().unwrap()];
    let v = json_of(&measure("ucs", &micro, &args));
    assert_eq!(v["dim"].as_u64(), Some(3));
    assert!(positive(&v, "balls") > 200.0);
    positive(&v, "young_modulus_pa");
    let nu = v["poisson_ratio"].as_f64().unwrap();
    assert!(nu > 0.0 && nu < 0.5, "Poisson's ratio {nu}");
    let porosity = positive(&v["genesis"], "porosity");
    assert!(porosity > 0.3 && porosity < 0.5, "porosity {porosity}");
    let peak = read(&files, "ucs_curve.csv")
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    let ucs = positive(&v, "ucs_pa");
    assert!(
        (peak / ucs - 1.0).abs() < 1e-9,
        "curve peak {peak} Pa, UCS {ucs} Pa"
    );
}

#[test]
fn without_json_the_table_gives_units() {
    let dir = scratch("table");
    let micro = write_micro(&dir, &small_2d());
    let out = measure("ucs", &micro, &["--dim", "2"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    for text in ["Young's modulus", "GPa", "UCS", "MPa", "genesis"] {
        assert!(table.contains(text), "{text} missing from:\n{table}");
    }
    assert!(stderr(&out).contains("genesis: done"));
}

#[test]
fn a_small_triaxial_run_fits_mohr_coulomb_and_writes_one_curve_per_confining_stress() {
    let dir = scratch("triaxial");
    let micro = write_micro(&dir, &small_2d());
    let files = dir.join("out");
    let args = [
        "--dim",
        "2",
        "--json",
        "--confining",
        "0.5 MPa, 1 MPa, 2e6",
        "--out",
        files.to_str().unwrap(),
    ];
    let v = json_of(&measure("triaxial", &micro, &args));
    assert!(v["friction_angle_deg"].is_f64() && v["cohesion_pa"].is_f64());
    let runs = v["runs"].as_array().unwrap();
    let confining: Vec<f64> = runs
        .iter()
        .map(|r| r["confining_pa"].as_f64().unwrap())
        .collect();
    assert_eq!(confining, [0.5e6, 1e6, 2e6]);
    for r in runs {
        positive(r, "peak_pa");
        positive(r, "steps");
        // The walls held each confining stress: on average to the peak, and at the peak.
        let s3 = r["confining_pa"].as_f64().unwrap();
        let mean = r["lateral_stress_mean_pa"].as_f64().unwrap();
        assert!((mean / s3 - 1.0).abs() < 0.005, "{s3} Pa held as {mean} Pa");
        let at_peak = r["lateral_stress_at_peak_pa"].as_array().unwrap();
        assert!(at_peak
            .iter()
            .all(|x| (x.as_f64().unwrap() / s3 - 1.0).abs() < 0.05));
    }
    for name in ["0.5MPa", "1MPa", "2MPa"] {
        assert!(read(&files, &format!("triaxial_curve_{name}.csv")).starts_with("step,"));
    }
    assert_eq!(read(&files, "triaxial_peaks.csv").lines().count(), 4);
    assert!(read(&files, "triaxial_curves.svg").starts_with("<svg"));
    assert!(read(&files, "triaxial_envelope.svg").contains("<circle"));
}

/// A Brazilian disc: the strength is `2 F / (pi D t)` of the curve's peak force.
#[test]
fn a_small_brazilian_run_reports_the_splitting_strength() {
    let dir = scratch("brazilian");
    let micro = write_micro(&dir, &edited(&small_2d(), "width", "width = \"40 mm\""));
    let files = dir.join("out");
    let args = ["--dim", "2", "--json", "--out", files.to_str().unwrap()];
    let out = measure("brazilian", &micro, &args);
    let v = json_of(&out);
    let (sigma_t, force) = (
        positive(&v, "tensile_strength_pa"),
        positive(&v, "peak_force_n"),
    );
    // The disc is the specimen's 40 mm width, 2D: per unit thickness.
    let closed_form = 2.0 * force / (std::f64::consts::PI * 0.04 * 1.0);
    assert!(
        (sigma_t / closed_form - 1.0).abs() < 1e-12,
        "tensile strength {sigma_t} Pa against 2 F / (pi D t) = {closed_form} Pa"
    );
    let csv = read(&files, "brazilian_curve.csv");
    assert!(csv.starts_with("step,diametral_strain,force_n\n"));
    let most = csv
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse::<f64>().unwrap())
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (most / force - 1.0).abs() < 1e-9,
        "the curve's largest force {most} N is not the reported peak {force} N"
    );
    assert!(read(&files, "brazilian_curve.svg").starts_with("<svg"));
}

/// Table 2 on a 2D rectangle 30 x 15 mm of 1.5 mm balls (about 110), cut by Table 2's joint with `b` as its
/// B (0 is the SJCM): a joint test on it takes seconds.
fn jointed_2d(b: &str) -> String {
    let text = edited(TABLE2, "D_min", "D_min = \"1.5 mm\"");
    let text = edited(&text, "porosity", "porosity = 0.16");
    let text = edited(&text, "shape", "shape = \"rectangle\"");
    let text = edited(&text, "diameter", "width = \"30 mm\"");
    let text = edited(&text, "height", "height = \"15 mm\"");
    edited(&text, "B =", &format!("B = \"{b}\""))
}

fn finite(v: &Value, key: &str) -> f64 {
    let x = v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number {key} in {v}"));
    assert!(x.is_finite(), "{key} = {x}");
    x
}

/// Every `<tag` is closed by `/>` or a matching `</tag>`, in order: enough XML to tell a plot that a viewer
/// would open from one cut short or mis-nested.
fn assert_balanced_svg(name: &str, text: &str) {
    assert!(text.starts_with("<svg"), "{name} does not start with <svg");
    let mut open: Vec<&str> = vec![];
    for piece in text.split('<').skip(1) {
        let tag = &piece[..piece
            .find('>')
            .unwrap_or_else(|| panic!("{name}: unclosed <"))];
        if let Some(closing) = tag.strip_prefix('/') {
            assert_eq!(
                open.pop(),
                Some(closing),
                "{name}: </{closing}> out of order"
            );
        } else if !tag.ends_with('/') {
            open.push(tag.split_whitespace().next().unwrap());
        }
    }
    assert!(open.is_empty(), "{name}: {open:?} left open");
}

#[test]
fn a_joint_test_needs_a_joint_and_only_its_own_options() {
    let dir = scratch("joint-refusals");
    let plain = {
        let table = jointed_2d("0 1/mm");
        let (head, tail) = table.split_at(table.find("[joint]").unwrap());
        format!("{head}{}", &tail[tail.find("[specimen]").unwrap()..])
    };
    let micro = write_micro(&dir, &plain);
    assert_refused(&measure("shear", &micro, &["--dim", "2"]), "joint");
    assert_refused(&measure("closure", &micro, &["--dim", "2"]), "joint");

    let micro = write_micro(&dir, &jointed_2d("0 1/mm"));
    let cases: [(&str, &[&str], &str); 8] = [
        ("ucs", &["--joint-rule", "jsc"], "--joint-rule"),
        ("triaxial", &["--normal-stress", "1 MPa"], "--normal-stress"),
        ("closure", &["--joint-rule", "both"], "--joint-rule both"),
        ("closure", &["--joint-rule", "regular"], "joint-rule"),
        (
            "closure",
            &["--shear-displacement", "1 mm"],
            "--shear-displacement",
        ),
        ("shear", &["--strain-rate", "0.1 1/s"], "--strain-rate"),
        ("shear", &["--normal-stress", "1 MPa,1e6"], "normal-stress"),
        ("shear", &["--shear-velocity", "1 mm"], "shear-velocity"),
    ];
    for (test, options, named) in cases {
        let mut args = vec!["--dim", "2"];
        args.extend_from_slice(options);
        assert_refused(&measure(test, &micro, &args), named);
    }
    // Table 2's specimen is a cylinder: refused before a 3D genesis is spent on it.
    let micro = write_micro(&dir, TABLE2);
    assert_refused(&measure("shear", &micro, &["--dim", "3"]), "specimen.shape");
}

/// `measure shear --dim 2 --json` with `options` on the SJCM joint of [`jointed_2d`], in scratch folder `name`.
fn sjcm_shear_json(name: &str, options: &[&str]) -> Value {
    let dir = scratch(name);
    let micro = write_micro(&dir, &jointed_2d("0 1/mm"));
    let mut args = vec!["--dim", "2", "--json"];
    args.extend_from_slice(options);
    json_of(&measure("shear", &micro, &args))
}

/// At a low normal stress the walls' stress starts with the wave the box sends off as it starts, which passes
/// half the peak before the joint is loaded (here the walls' secant reads about 150 GPa/m); the joint's own
/// stiffness comes from its contacts, whose k_s^J is Table 2's 1 GPa/m. Their strips (2 r_min wide) can
/// overlap along a 2D joint where a ball touches two across it, or leave gaps, so the bound is a factor of 2.
#[test]
fn the_joint_own_shear_stiffness_follows_its_contacts_at_a_low_normal_stress() {
    let v = sjcm_shear_json(
        "shear-stiffness",
        &[
            "--normal-stress",
            "0.2 MPa",
            "--shear-displacement",
            "0.5 mm",
        ],
    );
    let run = &v["runs"][0];
    let (own, walls) = (
        finite(run, "joint_shear_stiffness_pa_per_m"),
        finite(run, "shear_stiffness_pa_per_m"),
    );
    assert!(
        (0.5e9..2e9).contains(&own),
        "joint's own {own:e} Pa/m, walls' {walls:e} Pa/m"
    );
}

/// A smooth joint (SJCM, mu 0.5) sheared under 1 MPa slides at about mu sigma = 0.5 MPa. The bound is loose
/// (0.3 to 0.8 MPa) because the joint of about 25 ball pairs in a 30 mm box is no plane: pairs that slide up
/// or down each other add or take away some shear, the box's gap and lid leave edge effects, a bond or two
/// breaks, and the residual is a mean over only 0.1 mm of a 0.5 mm run.
#[test]
fn a_small_shear_run_slides_near_mu_sigma_and_reports_the_joint_keys() {
    let options = [
        "--joint-rule",
        "jsc",
        "--normal-stress",
        "1 MPa",
        "--shear-displacement",
        "0.5 mm",
    ];
    let v = sjcm_shear_json("shear", &options);
    assert_eq!(v["test"], "shear");
    assert_eq!(v["joint_rule"], "jsc");
    for key in ["shear_stiffness_pa_per_m", "peak_shear_pa"] {
        positive(&v, key);
    }
    let residual = finite(&v, "residual_shear_pa");
    assert!((0.3e6..0.8e6).contains(&residual), "residual {residual} Pa");
    for key in [
        "bond_breaks_tension",
        "bond_breaks_shear",
        "breaks_near_joint",
    ] {
        assert!(v[key].is_u64(), "{key} in {v}");
    }
    for key in [
        "joint_friction_angle_deg",
        "joint_cohesion_pa",
        "peak_friction_angle_deg",
    ] {
        assert!(v[key].is_null(), "{key} with one normal stress: {}", v[key]);
    }
    assert!(v.get("regular").is_none() && v.get("strain_rate_per_s").is_none());
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0]["normal_stress_pa"].as_f64(), Some(1e6));
    assert_eq!(runs[0]["residual_shear_pa"], v["residual_shear_pa"]);
}

/// The paper's figure 6: both rules on one specimen, in one table, one JSON and one plot.
#[test]
fn both_rules_shear_the_same_specimen_and_plot_together() {
    let dir = scratch("shear-both");
    let micro = write_micro(&dir, &jointed_2d("0 1/mm"));
    let files = dir.join("out");
    let args = [
        "--dim",
        "2",
        "--joint-rule",
        "both",
        "--normal-stress",
        "0.5 MPa,1 MPa",
        "--shear-displacement",
        "0.3 mm",
        "--out",
        files.to_str().unwrap(),
    ];
    let out = measure("shear", &micro, &args);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    for text in ["jsc rule:", "regular rule:", "GPa/m", "MPa", "deg"] {
        assert!(table.contains(text), "{text} missing from:\n{table}");
    }

    let v: Value = serde_json::from_str(&read(&files, "result.json")).unwrap();
    assert_eq!(
        (&v["joint_rule"], &v["regular"]["joint_rule"]),
        (&"jsc".into(), &"regular".into())
    );
    for rule in [&v, &v["regular"]] {
        finite(rule, "joint_friction_angle_deg");
        assert_eq!(rule["runs"].as_array().unwrap().len(), 2);
    }
    for name in ["shear_stress.svg", "normal_displacement.svg"] {
        let svg = read(&files, name);
        assert_balanced_svg(name, &svg);
        // Four curves and their legend samples.
        assert_eq!(svg.matches("<polyline").count(), 8, "{name}");
        assert!(svg.contains("regular 1 MPa") && svg.contains("jsc 0.5 MPa"));
    }
    for tag in ["jsc_0.5MPa", "jsc_1MPa", "regular_0.5MPa", "regular_1MPa"] {
        let csv = read(&files, &format!("shear_{tag}.csv"));
        assert!(csv.starts_with("step,shear_displacement_m,shear_stress_pa,"));
        assert!(csv.lines().count() > 10);
        let name = format!("cracks_{tag}.svg");
        let svg = read(&files, &name);
        assert_balanced_svg(&name, &svg);
        assert!(
            svg.matches("<circle").count() > 100,
            "{name}: ball outlines"
        );
        assert!(svg.contains("joint") && svg.contains("tension breaks"));
        assert!(read(&files, &format!("cracks_{tag}.csv")).starts_with("x_m,height_m,mode\n"));
    }
    assert_eq!(read(&files, "shear_runs.csv").lines().count(), 5);
}

/// An MSJCM joint (B 31/mm) closes exponentially: the fit of its contacts' closure finds B again, loosely
/// (within a factor of two) because a mean over 25 contacts that carry different stresses is not itself
/// exponential and the fit starts where kn_min still rules.
#[test]
fn a_small_closure_run_fits_the_exponential_law() {
    let dir = scratch("closure");
    let micro = write_micro(&dir, &jointed_2d("31 1/mm"));
    let files = dir.join("out");
    let args = [
        "--dim",
        "2",
        "--json",
        "--normal-stress",
        "1 MPa",
        "--out",
        files.to_str().unwrap(),
    ];
    let v = json_of(&measure("closure", &micro, &args));
    assert_eq!(v["test"], "closure");
    let b = positive(&v, "closure_b_per_m");
    assert!((15.5e3..62e3).contains(&b), "B {b} 1/m");
    positive(&v, "lab_closure_b_per_m");
    for key in [
        "closure_a_pa",
        "closure_r2",
        "closure_linear_r2",
        "lab_closure_a_pa",
        "lab_closure_r2",
        "lab_closure_linear_r2",
        "joint_contacts",
    ] {
        positive(&v, key);
    }
    assert_eq!(v["max_stress_pa"].as_f64(), Some(1e6));
    assert!(v["bond_breaks_tension"].is_u64() && v["bond_breaks_shear"].is_u64());
    let csv = read(&files, "closure_curve.csv");
    assert!(csv.starts_with("step,stress_pa,deformation_m,contact_closure_m,lab_closure_m\n"));
    assert!(read(&files, "closure_intact.csv").lines().count() > 10);
    for name in ["closure.svg", "closure_log.svg"] {
        let svg = read(&files, name);
        assert_balanced_svg(name, &svg);
        assert!(svg.contains("stroke-dasharray"), "{name}: the fitted law");
    }
}
