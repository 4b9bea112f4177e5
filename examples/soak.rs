//! Soak run (issue 10): a bonded specimen cycled for a million steps under cyclic loading below its strength,
//! its resident memory sampled as it goes, which must stay flat, and its kinetic energy, which must stay
//! bounded. The specimen is the micro file's (Table 2 by default) at a small size, loaded between two
//! platens whose gap closes and opens sinusoidally by `--strain` of the height, out of phase with the samples.
//!
//! Run: `cargo run --release --example soak -- --steps 1000000 --threads 2`. It prints one line per sample and
//! a verdict, and exits 1 when memory grew or the energy ran away.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use rockdem::genesis::{generate, GenesisOptions, Material, SpecimenShape};
use rockdem::micro::MicroParams;
use rockdem::{Space, Vector, Wall, World, D2, D3};

#[derive(Parser, Debug)]
#[command(
    about = "A million steps of a bonded specimen under cyclic loading: memory flat, energy bounded"
)]
struct Args {
    /// Micro-parameter file of the specimen.
    #[arg(long, default_value = "calib/examples/table2.toml")]
    micro: PathBuf,
    /// 2 or 3.
    #[arg(long, default_value_t = 3)]
    dim: usize,
    /// Specimen diameter (width in 2D) [mm]; the height is twice that.
    #[arg(long, default_value_t = 30.0)]
    diameter_mm: f64,
    #[arg(long, default_value_t = 1_000_000)]
    steps: u64,
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Samples of memory and energy over the run.
    #[arg(long, default_value_t = 20)]
    samples: u64,
    /// Amplitude of the platens' cyclic strain (a tenth of the strain at which Table 2 fails).
    #[arg(long, default_value_t = 2e-4)]
    strain: f64,
    /// Steps per loading cycle.
    #[arg(long, default_value_t = 30_000)]
    period: u64,
}

/// `VmRSS` of `/proc/self/status` in bytes: the memory resident now.
fn resident() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

struct Sample {
    step: u64,
    rss: u64,
    kinetic: f64,
    contacts: usize,
    bonds: usize,
}

fn soak<S: Space>(args: &Args) -> rockdem::Result<Vec<Sample>> {
    let mut micro = MicroParams::from_path(&args.micro)?;
    micro.specimen.diameter = Some(args.diameter_mm * 1e-3);
    micro.specimen.width = None;
    micro.specimen.height = 2.0 * args.diameter_mm * 1e-3;
    let shape = SpecimenShape::from_micro(&micro, S::DIM)?;
    let options = GenesisOptions {
        threads: args.threads,
        ..GenesisOptions::default()
    };
    let material = Material::from_micro(&micro);
    let mut world: World<S> = generate(&material, shape, &options)?.world;
    let axis = S::DIM - 1;
    let up = S::V::from_fn(|k| if k == axis { 1.0 } else { 0.0 });
    let b = world.balls();
    let top = (0..b.len())
        .map(|i| b.position[i].get(axis) + b.radius[i])
        .fold(f64::NEG_INFINITY, f64::max);
    let bottom = (0..b.len())
        .map(|i| b.position[i].get(axis) - b.radius[i])
        .fold(f64::INFINITY, f64::min);
    let height = top - bottom;
    world.add_wall(Wall::new(up * bottom, up, material.linear)?);
    let lid = world.add_wall(Wall::new(up * top, -up, material.linear)?);
    let samples = args.samples.max(1);
    let every = (args.steps / samples).max(1);
    let chunk = 100.min(every);
    let mut out = vec![];
    let omega = std::f64::consts::TAU / args.period as f64;
    // Genesis's steps are not the soak's.
    let start = world.steps();
    for sample in 1..=samples {
        while let Some(left) = (sample * every)
            .checked_sub(world.steps() - start)
            .filter(|&l| l > 0)
        {
            // At step n the lid stands at top - strain height (1 - cos(omega n)) / 2.
            let n = (world.steps() - start) as f64;
            let dt = world.timestep().max(f64::MIN_POSITIVE);
            let speed = -0.5 * args.strain * height * omega * (omega * n).sin() / dt;
            world.set_wall_velocity(lid, up * speed)?;
            world.cycle(chunk.min(left))?;
        }
        let s = Sample {
            step: world.steps() - start,
            rss: resident().unwrap_or(0),
            kinetic: world.kinetic_energy(),
            contacts: world.contact_count(),
            bonds: world.bond_count(),
        };
        println!(
            "step {:>9}  rss {:>8.2} MiB  kinetic {:.3e} J  contacts {:>6}  bonds {:>6}  breaks {}",
            s.step,
            s.rss as f64 / (1 << 20) as f64,
            s.kinetic,
            s.contacts,
            s.bonds,
            world.breaks().len()
        );
        out.push(s);
    }
    Ok(out)
}

fn main() -> ExitCode {
    let args = Args::parse();
    let clock = Instant::now();
    let run = match args.dim {
        2 => soak::<D2>(&args),
        3 => soak::<D3>(&args),
        d => {
            eprintln!("soak: dim {d}: 2 or 3");
            return ExitCode::from(2);
        }
    };
    let samples = match run {
        Ok(s) if s.len() >= 4 => s,
        Ok(_) => {
            eprintln!("soak: too few samples for a verdict; raise --steps or --samples");
            return ExitCode::from(2);
        }
        Err(e) => {
            eprintln!("soak: {e}");
            return ExitCode::FAILURE;
        }
    };
    // Memory: the second sample (lists and buffers grown to size) against the largest after it.
    let settled = samples[1].rss;
    let most = samples[1..].iter().map(|s| s.rss).max().unwrap_or(settled);
    let growth = most as f64 / settled.max(1) as f64 - 1.0;
    // Energy: the second half of the run may not hold more kinetic energy than the first at its largest.
    let half = samples.len() / 2;
    let peak = |s: &[Sample]| s.iter().map(|x| x.kinetic).fold(0.0, f64::max);
    let (first, second) = (peak(&samples[..half]), peak(&samples[half..]));
    let finite = samples.iter().all(|s| s.kinetic.is_finite());
    let memory_flat = growth < 0.02;
    let energy_bounded = finite && second <= 1.5 * first;
    println!(
        "{} steps in {:.0} s: resident memory {:+.2}% after the first sample (bound 2%), kinetic energy at \
         most {first:.3e} J in the first half, {second:.3e} J in the second (bound 1.5x): {}",
        samples.last().map_or(0, |s| s.step),
        clock.elapsed().as_secs_f64(),
        100.0 * growth,
        if memory_flat && energy_bounded {
            "flat and bounded"
        } else {
            "FAILED"
        }
    );
    if memory_flat && energy_bounded {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
