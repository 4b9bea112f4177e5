//! `calibrate --targets` as a user meets it: bad targets files exit 2 naming the field before anything runs;
//! a synthetic target set made by known micro parameters (a small 2D specimen, measured with `calibrate
//! measure`) is recovered within its tolerances; a calibration killed by a real signal and started again ends
//! with the same result as an uninterrupted one, bit for bit.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

mod common;
use common::{assert_refused, calibrate, read, scratch, stderr};

/// What the truth and the targets file share: the fixed inputs of [micro] and [joint], the specimen.
const FIXED_MICRO: &str = r#"D_min = "2.7 mm"
m_r = 1.66
k_r = 2.5
mu = 0.55
friction_angle = "0 deg"
density = "2650 kg/m^3"
porosity = 0.36
seed = 3
"#;
const FIXED_JOINT: &str = r#"kn_min = "4 GPa/m"
ks = "1 GPa/m"
mu = 0.5
"#;
/// The joint's closure is loaded to this stress, well below the strength of the 75-ball specimen (1.4 MPa by
/// UCS at the truth): the search fits the UCS with strengths the target leaves undetermined, and a specimen
/// weakened that way must still carry the closure.
const CLOSURE_STRESS: &str = "0.5 MPa";
const SPECIMEN: &str = r#"[specimen]
shape = "cylinder"
diameter = "25 mm"
height = "50 mm"
"#;

/// The truth: micro parameters the calibration does not know, on a small 2D specimen.
fn truth() -> String {
    format!(
        r#"[micro]
{FIXED_MICRO}E_c = "1.6 GPa"
Ebar_c = "1.6 GPa"
kbar_r = 2.5
tensile_strength_mean = "3 MPa"
tensile_strength_std = "0.75 MPa"
cohesion_mean = "3 MPa"
cohesion_std = "0.75 MPa"

[joint]
{FIXED_JOINT}B = "25 1/mm"

{SPECIMEN}"#
    )
}

/// The same fixed inputs with the targets measured on the truth and the free parameters started away from it.
fn targets_file(e: f64, ucs: f64, b: f64) -> String {
    format!(
        r#"
[targets]
young_modulus = "{e} Pa"
ucs = "{ucs} Pa"
joint_closure_B = "{b} 1/m"

[free.micro]
E_c = {{ min = "0.2 GPa", max = "10 GPa", start = "0.8 GPa" }}
tensile_strength_mean = {{ min = "0.5 MPa", max = "50 MPa", start = "5 MPa" }}
cohesion_mean = {{ min = "0.5 MPa", max = "50 MPa", start = "5 MPa" }}

[free.joint]
B = {{ min = "5 1/mm", max = "100 1/mm", start = "15 1/mm" }}

[micro]
{FIXED_MICRO}
[joint]
{FIXED_JOINT}
{SPECIMEN}
[tests]
closure_max_stress = "{CLOSURE_STRESS}"

[tiers.explore]
dim = 2
[tiers.confirm]
dim = 2

[calibration]
max_evaluations = 6
spread_seeds = 2
"#
    )
}

fn measured(dir: &Path, test: &str, extra: &[&str], keys: &[&str]) -> Vec<f64> {
    let micro = dir.join("truth.toml");
    std::fs::write(&micro, truth()).unwrap();
    let out = calibrate(
        &vec![
            "measure",
            test,
            "--micro",
            micro.to_str().unwrap(),
            "--dim",
            "2",
            "--json",
        ]
        .into_iter()
        .chain(extra.iter().copied())
        .collect::<Vec<_>>(),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    keys.iter()
        .map(|k| v[k].as_f64().unwrap_or_else(|| panic!("no {k} in {v}")))
        .collect()
}

fn synthetic_targets(dir: &Path) -> std::path::PathBuf {
    let ucs = measured(dir, "ucs", &[], &["young_modulus_pa", "ucs_pa"]);
    let closure = measured(
        dir,
        "closure",
        &["--normal-stress", CLOSURE_STRESS],
        &["lab_closure_b_per_m"],
    );
    let path = dir.join("targets.toml");
    std::fs::write(&path, targets_file(ucs[0], ucs[1], closure[0])).unwrap();
    path
}

fn run_to_end(targets: &Path, out: &Path) -> std::process::Output {
    let out = calibrate(&[
        "--targets",
        targets.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    out
}

fn journal_lines(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("journal.jsonl")).map_or(0, |t| t.lines().count())
}

#[test]
fn a_synthetic_target_set_is_recovered_and_a_killed_run_resumes_to_the_same_result() {
    let dir = scratch("synthetic");
    let targets = synthetic_targets(&dir);
    let whole = dir.join("whole");
    run_to_end(&targets, &whole);

    let report: Value = serde_json::from_str(&read(&whole, "report.json")).unwrap();
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for row in rows {
        let error = row["error"].as_f64().unwrap();
        assert!(error.abs() <= 0.05, "{row}");
        assert_eq!(row["within"], Value::Bool(true), "{row}");
    }
    // One target (UCS) for two strengths: the sensitivity says one of them is not determined.
    let strength = report["stages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["stage"] == "intact_strength")
        .unwrap();
    let determined = strength["sensitivity"]["determined"].as_array().unwrap();
    assert_eq!(
        determined
            .iter()
            .filter(|d| **d == Value::Bool(false))
            .count(),
        1,
        "{strength}"
    );
    // The calibrated set is a micro file `calibrate measure` reads, and it measures what the report says.
    let micro = read(&whole, "micro.toml");
    let out = calibrate(&[
        "measure",
        "ucs",
        "--micro",
        whole.join("micro.toml").to_str().unwrap(),
        "--dim",
        "2",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let measured: Value = serde_json::from_slice(&out.stdout).unwrap();
    for (row, key) in rows.iter().zip(["young_modulus_pa", "ucs_pa"]) {
        let (reached, again) = (
            row["reached"].as_f64().unwrap(),
            measured[key].as_f64().unwrap(),
        );
        assert!(
            (reached - again).abs() <= 1e-12 * reached,
            "{key}: {reached} vs {again}"
        );
    }
    let html = read(&whole, "report.html");
    assert!(
        html.contains("<svg") && html.contains("young_modulus"),
        "{html}"
    );

    // Killed by SIGKILL once a few tests are journalled, then started again with the same arguments.
    let killed = dir.join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_calibrate"))
        .args(["--targets", targets.to_str().unwrap()])
        .args(["--out", killed.to_str().unwrap(), "--threads", "2"])
        .stderr(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let clock = Instant::now();
    while journal_lines(&killed) < 6 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before the kill"
        );
        assert!(clock.elapsed() < Duration::from_secs(600));
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = journal_lines(&killed);
    let resumed = run_to_end(&targets, &killed);
    assert!(
        stderr(&resumed).contains("replaying"),
        "{}",
        stderr(&resumed)
    );
    let again: Value = serde_json::from_str(&read(&killed, "report.json")).unwrap();
    assert!(again["replayed_tests"].as_u64().unwrap() >= before as u64 - 1);
    assert_eq!(read(&killed, "micro.toml"), micro);
    // Every row alike but the stage's run time: the test the kill interrupted ran again.
    let without_time = |r: &Value| -> Vec<Value> {
        let mut rows = r["rows"].as_array().unwrap().clone();
        for row in &mut rows {
            row.as_object_mut().unwrap().remove("stage_s");
        }
        rows
    };
    assert_eq!(without_time(&again), without_time(&report));
    // The journal of the resumed run holds the same tests as the uninterrupted one, in the same order.
    let keys = |d: &Path| -> Vec<String> {
        read(d, "journal.jsonl")
            .lines()
            .map(|l| serde_json::from_str::<Value>(l).unwrap()["key"].to_string())
            .collect()
    };
    assert_eq!(keys(&killed), keys(&whole));
}

fn write(dir: &Path, text: &str) -> std::path::PathBuf {
    let path = dir.join("targets.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// `targets_file` with the first line starting with `old` replaced by `new`.
fn edited(old: &str, new: &str) -> String {
    let text = targets_file(1e9, 4e6, 28e3);
    let at = text
        .lines()
        .position(|l| l.starts_with(old))
        .unwrap_or_else(|| panic!("no line starts with {old}"));
    text.lines()
        .enumerate()
        .map(|(k, l)| if k == at { new } else { l })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn bad_targets_are_refused_naming_the_field() {
    let dir = scratch("bad-targets");
    let out_dir = dir.join("out");
    let cases = [
        (edited("ucs", "usc = \"4 MPa\""), "targets.usc"),
        (edited("ucs", "ucs = 4"), "targets.ucs"),
        (edited("ucs", "ucs = \"4 mm\""), "targets.ucs"),
        (
            edited("young_modulus", "young_modulus = \"-1 GPa\""),
            "targets.young_modulus",
        ),
        (
            edited("ucs", "friction_angle = \"95 deg\""),
            "targets.friction_angle",
        ),
        (
            edited("ucs", "friction_angle = \"90 deg\""),
            "targets.friction_angle",
        ),
        (
            edited(
                "E_c",
                "E_c = { min = \"0.2 GPa\", max = \"10 GPa\", start = \"20 GPa\" }",
            ),
            "free.micro.E_c.start",
        ),
        (
            edited("E_c", "E_c = { min = \"2 GPa\", max = \"1 GPa\" }"),
            "free.micro.E_c",
        ),
        (edited("k_r", "k_r = 2.5\nE_c = \"1 GPa\""), "micro.E_c"),
        (edited("density", "density = \"2650 mm\""), "micro.density"),
        (edited("D_min", ""), "micro.D_min"),
        (
            edited("ucs", "ucs = { value = \"4 MPa\", tolerance = 2 }"),
            "targets.ucs.tolerance",
        ),
        (edited("dim = 2", "dim = 4"), "tiers.explore.dim"),
    ];
    for (text, field) in cases {
        let targets = write(&dir, &text);
        let out = calibrate(&[
            "--targets",
            targets.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ]);
        assert_refused(&out, field);
        assert!(
            !out_dir.join("journal.jsonl").exists(),
            "{field}: a run started"
        );
    }
    let good = write(&dir, &targets_file(1e9, 4e6, 28e3));
    assert_refused(&calibrate(&["--targets", good.to_str().unwrap()]), "--out");
    // An output folder that cannot be made (a file stands in its way) is refused before any run.
    let blocker = dir.join("file");
    std::fs::write(&blocker, "").unwrap();
    let under = blocker.join("out");
    let out = calibrate(&[
        "--targets",
        good.to_str().unwrap(),
        "--out",
        under.to_str().unwrap(),
    ]);
    assert_refused(&out, "out");
}

#[test]
fn the_calibrate_program_links_nlopt_which_the_kernel_library_does_not() {
    // The kernel side of this is tests/c_abi_examples.rs; this side shows that check is not vacuous.
    let nm = Command::new("nm")
        .arg(env!("CARGO_BIN_EXE_calibrate"))
        .output()
        .unwrap();
    let symbols = String::from_utf8_lossy(&nm.stdout);
    assert!(symbols.contains("nlopt_optimize"), "no NLopt in calibrate");
}
