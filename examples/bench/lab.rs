//! Timing of whole virtual tests: genesis of the specimen a micro file describes (timed apart), then one
//! uniaxial compression or one direct shear at 1 MPa normal stress (the micro file's joint, JSC), each with
//! the default loading of `calibrate measure`. A calibration runs hundreds of these, so their wall time is
//! the figure that matters to it; the test's own results are printed beside it, so a speed-up that changed
//! the physics shows.

use std::path::Path;
use std::time::Instant;

use rockdem::genesis::{generate, GenesisOptions, Material, Specimen, SpecimenShape};
use rockdem::lab::{direct_shear, uniaxial, LoadingOptions, ShearOptions};
use rockdem::micro::MicroParams;
use rockdem::{Error, Space, D2, D3};

use super::{num, Args, SceneKind};

const SHEAR_NORMAL_STRESS: f64 = 1e6;

/// What the report shows of one test.
struct Timed {
    balls: usize,
    genesis_s: f64,
    genesis_steps: u64,
    test_s: f64,
    test_steps: u64,
    results: Vec<(&'static str, f64)>,
}

pub fn run(args: &Args) -> rockdem::Result<String> {
    let path = args
        .micro
        .as_deref()
        .ok_or_else(|| Error::invalid("micro", "a virtual test reads --micro FILE"))?;
    let micro = MicroParams::from_path(path).map_err(|e| Error::invalid("micro", e.to_string()))?;
    let threads = usize::try_from(args.threads)
        .map_err(|_| Error::invalid("threads", "too many for this platform"))?;
    let t = if args.dim == 2 {
        timed::<D2>(args.scene, &micro, threads)?
    } else {
        timed::<D3>(args.scene, &micro, threads)?
    };
    Ok(report(args, path, &t))
}

fn timed<S: Space>(
    scene: SceneKind,
    micro: &MicroParams,
    threads: usize,
) -> rockdem::Result<Timed> {
    let shape = SpecimenShape::from_micro(micro, S::DIM)?;
    let options = GenesisOptions {
        threads,
        ..GenesisOptions::default()
    };
    let clock = Instant::now();
    let specimen: Specimen<S> = generate(&Material::from_micro(micro), shape, &options)?;
    let genesis_s = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    let (test_steps, results) = match scene {
        SceneKind::Ucs => {
            let r = uniaxial(&specimen, &LoadingOptions::default(), &mut |_| {})?;
            let results = vec![
                ("young_modulus_pa", r.young_modulus),
                ("poisson_ratio", r.poisson_ratio),
                ("ucs_pa", r.ucs),
                ("peak_strain", r.peak_strain),
            ];
            (r.steps, results)
        }
        _ => {
            let joint = micro.joint.as_ref().ok_or_else(|| {
                Error::invalid("micro.joint", "a shear test needs a [joint] section")
            })?;
            let options = ShearOptions {
                normal_stresses: vec![SHEAR_NORMAL_STRESS],
                ..ShearOptions::default()
            };
            let r = direct_shear(&specimen, &joint.params(micro.seed), &options, &mut |_| {})?;
            let run = r
                .runs
                .first()
                .ok_or_else(|| Error::invalid("shear", "no run"))?;
            let results = vec![
                ("shear_stiffness_pa_m", run.shear_stiffness),
                ("peak_shear_pa", run.peak_shear),
                ("residual_shear_pa", run.residual_shear),
            ];
            (r.steps, results)
        }
    };
    Ok(Timed {
        balls: specimen.world.balls().len(),
        genesis_s,
        genesis_steps: specimen.report.steps,
        test_s: clock.elapsed().as_secs_f64(),
        test_steps,
        results,
    })
}

fn report(args: &Args, micro: &Path, t: &Timed) -> String {
    let rate = t.balls as f64 * t.test_steps as f64 / t.test_s;
    if args.json {
        let results: Vec<String> = t
            .results
            .iter()
            .map(|(k, v)| format!("\"{k}\":{}", num(*v)))
            .collect();
        return format!(
            "{{\"scene\":\"{}\",\"dim\":{},\"threads\":{},\"micro\":\"{}\",\"balls\":{},\"genesis_seconds\":{},\
             \"genesis_steps\":{},\"test_seconds\":{},\"test_steps\":{},\"particle_steps_per_s\":{},{}}}\n",
            args.scene.name(),
            args.dim,
            args.threads,
            micro.display(),
            t.balls,
            num(t.genesis_s),
            t.genesis_steps,
            num(t.test_s),
            t.test_steps,
            num(rate),
            results.join(",")
        );
    }
    let mut o = format!(
        "scene {} ({}D, {}), {} balls, {} threads\ngenesis  {:.2} s, {} steps\ntest     {:.2} s, {} steps, \
         {:.4e} particle-steps/s\n",
        args.scene.name(),
        args.dim,
        micro.display(),
        t.balls,
        args.threads,
        t.genesis_s,
        t.genesis_steps,
        t.test_s,
        t.test_steps,
        rate
    );
    for (k, v) in &t.results {
        o += &format!("  {k:<22} {v:.6e}\n");
    }
    o
}
