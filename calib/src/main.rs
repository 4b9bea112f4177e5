//! `calibrate`: virtual lab tests on rockdem specimens. `measure` runs one test on the specimen a
//! micro-parameter file describes; calibration itself is to come as a further subcommand.
//!
//! Exit codes: 0 success, 2 bad input (command line or micro file), 1 a failure of the run itself.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use rockdem::lab::LoadingOptions;
use rockdem_calib::measure::{self, Request, Test, DEFAULT_CONFINING};
use rockdem_calib::progress::ProgressLine;
use rockdem_calib::{report, Failure};

#[derive(Parser)]
#[command(
    name = "calibrate",
    version,
    about = "Virtual lab tests on rockdem specimens"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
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
    /// Platen strain rate, e.g. "0.1 1/s" [default: the kernel's].
    #[arg(long)]
    strain_rate: Option<String>,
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
        Command::Measure(args) => run_measure(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("calibrate: error: {}", failure.message());
            ExitCode::from(failure.exit_code())
        }
    }
}

fn run_measure(args: &MeasureArgs) -> Result<(), Failure> {
    let request = request(args)?;
    // Made before the run so that a bad directory fails in a second, not after minutes of simulation.
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .map_err(|e| Failure::Input(format!("out: cannot create {}: {e}", dir.display())))?;
    }
    let mut progress = ProgressLine::stderr();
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
    let defaults = LoadingOptions::default();
    let strain_rate = match &args.strain_rate {
        Some(text) => measure::parse_strain_rate(text)?,
        None => defaults.strain_rate,
    };
    Ok(Request {
        test: args.test,
        micro: args.micro.clone(),
        dim: args.dim,
        confining,
        loading: LoadingOptions {
            strain_rate,
            ..defaults
        },
        threads: args.threads,
        rate_check: args.rate_check,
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
