//! `calibrate`: `calibrate --targets FILE --out DIR` fits micro parameters to macro targets; `measure` runs
//! one virtual lab test on the specimen a micro-parameter file describes.
//!
//! Exit codes: 0 success, 2 bad input (command line or micro file), 1 a failure of the run itself.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use rockdem::lab::{ClosureOptions, LoadingOptions, ShearOptions};
use rockdem_calib::joints::{self, RuleChoice};
use rockdem_calib::measure::{self, Request, Test, DEFAULT_CONFINING};
use rockdem_calib::progress::ProgressLine;
use rockdem_calib::{calibrate, report, Failure};

#[derive(Parser)]
#[command(
    name = "calibrate",
    version,
    about = "Calibrate rockdem micro parameters against macro targets, or run one virtual lab test",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    calibrate: CalibrateArgs,
}

#[derive(Args)]
struct CalibrateArgs {
    /// Targets file (TOML): the macro targets, the free micro parameters with bounds, the fixed inputs.
    #[arg(long)]
    targets: Option<PathBuf>,
    /// Output folder: micro.toml, journal.jsonl, report.json, report.html. A folder with a journal from an
    /// earlier run with the same targets resumes it.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Stop searching once this much run time is recorded (the confirmation and seed spread still run).
    #[arg(long)]
    budget_minutes: Option<f64>,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Packing and strength seed [default: the targets file's micro.seed].
    #[arg(long)]
    seed: Option<u64>,
}

#[derive(Subcommand)]
enum Command {
    /// Build the specimen a micro-parameter file describes and run one lab test on it.
    Measure(MeasureArgs),
}

#[derive(Args)]
struct MeasureArgs {
    test: Test,
    /// Micro-parameter file (TOML, quantities with units).
    #[arg(long)]
    micro: PathBuf,
    /// 2 (disks) or 3 (spheres).
    #[arg(long, default_value_t = 3)]
    dim: usize,
    /// Triaxial confining stresses, e.g. "0.5 MPa,1 MPa,2 MPa" [default: 0.5, 1, 2 MPa].
    #[arg(long)]
    confining: Option<String>,
    /// Write the curves (CSV), plots (SVG) and result.json here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object (SI units) instead of a table.
    #[arg(long)]
    json: bool,
    /// Worker threads (0: all cores).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// UCS only: run again at half the strain rate to show the loading is quasi-static.
    #[arg(long)]
    rate_check: bool,
    /// Platen strain rate, e.g. "0.1 1/s" [default: the kernel's] (not shear).
    #[arg(long)]
    strain_rate: Option<String>,
    /// Closure and shear: the joint rule [default: the micro file's joint.rule]; both (shear only) shears the
    /// same specimen under jsc and regular.
    #[arg(long, value_enum)]
    joint_rule: Option<RuleChoice>,
    /// Shear: normal stresses, e.g. "0.5 MPa,1 MPa,2 MPa" [default: 1 MPa]; closure: the maximum stress
    /// [default: 2 MPa].
    #[arg(long)]
    normal_stress: Option<String>,
    /// Shear: the displacement at which a test stops, e.g. "3 mm" [default: the kernel's].
    #[arg(long)]
    shear_displacement: Option<String>,
    /// Shear: the velocity of the upper box, e.g. "0.1 m/s" [default: the kernel's].
    #[arg(long)]
    shear_velocity: Option<String>,
    /// Density scaling for the quasi-static loading: "off" (every ball with its true inertia) or the
    /// quantile of the balls' own critical timesteps below which a ball is made heavier, e.g. 0.5 [default:
    /// the kernel's, 0.9; off for triaxial and shear, where scaled inertia moves the walls' readings].
    #[arg(long)]
    density_scaling: Option<String>,
    /// Save VTK frames of the running test here (`.vtu`, with a `.pvd` series per test for ParaView).
    #[arg(long)]
    vtk: Option<PathBuf>,
    /// With --vtk: a frame every this many recorded points of the curve.
    #[arg(long, default_value_t = 20)]
    vtk_every: u64,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // Help and version are not errors; clap prints them and exits 0.
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            eprint!("calibrate: {e}");
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Some(Command::Measure(args)) => run_measure(&args),
        None => run_calibrate(&cli.calibrate),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("calibrate: error: {}", failure.message());
            ExitCode::from(failure.exit_code())
        }
    }
}

fn run_calibrate(args: &CalibrateArgs) -> Result<(), Failure> {
    let (Some(targets), Some(out)) = (&args.targets, &args.out) else {
        return Err(Failure::Input(
            "give --targets FILE and --out DIR (or a subcommand: calibrate measure --help)".into(),
        ));
    };
    let threads = match args.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        t => t,
    };
    let options = calibrate::Options {
        targets: targets.clone(),
        out: out.clone(),
        budget_minutes: args.budget_minutes,
        threads,
        seed: args.seed,
    };
    let mut progress = ProgressLine::stderr();
    let report = calibrate::calibrate(&options, &mut |line| progress.note(&line))?;
    progress.note(&format!(
        "wrote micro.toml, report.json, report.html to {}",
        out.display()
    ));
    write_stdout(&calibrate::output::table(&report))
}

fn run_measure(args: &MeasureArgs) -> Result<(), Failure> {
    let request = request(args)?;
    // Made before the run so that a bad directory fails in a second, not after minutes of simulation.
    for (name, dir) in [("out", &args.out), ("vtk", &args.vtk)] {
        if let Some(dir) = dir {
            std::fs::create_dir_all(dir).map_err(|e| {
                Failure::Input(format!("{name}: cannot create {}: {e}", dir.display()))
            })?;
        }
    }
    if args.vtk_every == 0 {
        return Err(Failure::Input("vtk-every: must be at least 1".into()));
    }
    let mut progress = ProgressLine::stderr();
    if let Some(dir) = &args.vtk {
        progress = progress.with_frames(dir.clone(), args.vtk_every);
    }
    let output = measure::measure(&request, &mut progress)?;
    if let Some(dir) = &args.out {
        let written = report::write_files(dir, &output)?;
        progress.note(&format!(
            "wrote {} files to {}",
            written.len(),
            dir.display()
        ));
    }
    let text = if args.json {
        report::json(&output)? + "\n"
    } else {
        report::table(&output)
    };
    write_stdout(&text)
}

/// The request the command line asks for; options that do not apply to the test are refused rather than
/// silently ignored, because the user evidently expects them to matter.
fn request(args: &MeasureArgs) -> Result<Request, Failure> {
    let confining = match (&args.confining, args.test) {
        (Some(text), Test::Triaxial) => measure::parse_confining(text)?,
        (Some(_), _) => return Err(not_applicable("--confining", "triaxial")),
        (None, _) => DEFAULT_CONFINING.to_vec(),
    };
    if args.rate_check && args.test != Test::Ucs {
        return Err(not_applicable("--rate-check", "ucs"));
    }
    let joint_test = args.test.is_joint_test();
    for (given, option) in [
        (args.joint_rule.is_some(), "--joint-rule"),
        (args.normal_stress.is_some(), "--normal-stress"),
    ] {
        if given && !joint_test {
            return Err(Failure::Input(format!(
                "{option} applies to the closure and shear tests only"
            )));
        }
    }
    for (given, option) in [
        (
            args.joint_rule == Some(RuleChoice::Both),
            "--joint-rule both",
        ),
        (args.shear_displacement.is_some(), "--shear-displacement"),
        (args.shear_velocity.is_some(), "--shear-velocity"),
    ] {
        if given && args.test != Test::Shear {
            return Err(not_applicable(option, "shear"));
        }
    }
    if args.strain_rate.is_some() && args.test == Test::Shear {
        return Err(Failure::Input(
            "--strain-rate does not apply to the shear test (its box moves at --shear-velocity)"
                .into(),
        ));
    }
    let defaults = match args.test {
        Test::Triaxial => LoadingOptions::triaxial(),
        _ => LoadingOptions::default(),
    };
    let strain_rate = match &args.strain_rate {
        Some(text) => measure::parse_strain_rate(text)?,
        None => defaults.strain_rate,
    };
    let density_scaling = args
        .density_scaling
        .as_deref()
        .map(measure::parse_density_scaling)
        .transpose()?;
    let loading = LoadingOptions {
        strain_rate,
        density_scaling: density_scaling.unwrap_or(defaults.density_scaling),
        ..defaults
    };
    let mut closure = ClosureOptions {
        loading,
        ..ClosureOptions::default()
    };
    let shear_defaults = ShearOptions::default();
    let mut shear = ShearOptions {
        density_scaling: density_scaling.unwrap_or(shear_defaults.density_scaling),
        ..shear_defaults
    };
    match (&args.normal_stress, args.test) {
        (Some(text), Test::Shear) => shear.normal_stresses = joints::parse_normal_stresses(text)?,
        (Some(text), _) => closure.max_stress = joints::parse_max_stress(text)?,
        (None, _) => {}
    }
    if let Some(text) = &args.shear_displacement {
        shear.shear_displacement = joints::parse_shear_displacement(text)?;
    }
    if let Some(text) = &args.shear_velocity {
        shear.shear_velocity = joints::parse_shear_velocity(text)?;
    }
    Ok(Request {
        test: args.test,
        micro: args.micro.clone(),
        dim: args.dim,
        confining,
        loading,
        threads: args.threads,
        rate_check: args.rate_check,
        joint_rule: args.joint_rule,
        closure,
        shear,
    })
}

fn not_applicable(option: &str, test: &str) -> Failure {
    Failure::Input(format!("{option} applies to the {test} test only"))
}

/// A closed pipe (`calibrate ... | head`) is reported, not a panic as `println!` would make it.
fn write_stdout(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| Failure::Run(format!("cannot write to stdout: {e}")))
}
