//! Timing of whole virtual tests: genesis of the specimen a micro file describes (timed apart), then one
//! uniaxial compression or one direct shear at 1 MPa normal stress (the micro file's joint, JSC), each with
//! the default loading of `calibrate measure`. A calibration runs hundreds of these, so their wall time is
//! the figure that matters to it; the test's own results are printed beside it, so a speed-up that changed
//! the physics shows.

use std::path::Path;
use std::time::Instant;

use rockdem::genesis::{generate, GenesisOptions, Material, Specimen, SpecimenShape};
use rockdem::lab::{direct_shear, uniaxial, CurvePoint, LoadingOptions, ShearOptions};
use rockdem::micro::MicroParams;
use rockdem::{Error, Space, D2, D3};

use super::{num, stage_seconds, Args, SceneKind};

const SHEAR_NORMAL_STRESS: f64 = 1e6;

/// What the report shows of one test.
struct Timed {
    balls: usize,
    genesis_s: f64,
    genesis_steps: u64,
    /// Genesis's time in each stage of the steps of the packing it kept (a packing compacted by friction
    /// also threw rounds away); the rest of its wall time is outside the cycle (growing radii, counting
    /// floaters).
    genesis_stages: [(&'static str, f64); 7],
    tests: Vec<Test>,
}

/// One test of the specimen.
struct Test {
    label: String,
    seconds: f64,
    steps: u64,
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
    let scalings = args
        .density_scaling
        .iter()
        .map(|q| match q.as_str() {
            "off" => Ok(None),
            q => q.parse::<f64>().map(Some).map_err(|_| {
                Error::invalid("density_scaling", format!("{q:?} is not a quantile or off"))
            }),
        })
        .collect::<rockdem::Result<Vec<_>>>()?;
    let t = if args.dim == 2 {
        timed::<D2>(args.scene, &micro, threads, &scalings)?
    } else {
        timed::<D3>(args.scene, &micro, threads, &scalings)?
    };
    Ok(report(args, path, &t))
}

fn timed<S: Space>(
    scene: SceneKind,
    micro: &MicroParams,
    threads: usize,
    scalings: &[Option<f64>],
) -> rockdem::Result<Timed> {
    let shape = SpecimenShape::from_micro(micro, S::DIM)?;
    let options = GenesisOptions {
        threads,
        ..GenesisOptions::default()
    };
    let clock = Instant::now();
    let specimen: Specimen<S> = generate(&Material::from_micro(micro), shape, &options)?;
    let genesis_s = clock.elapsed().as_secs_f64();
    let tests = match scene {
        SceneKind::Ucs => scalings
            .iter()
            .map(|&density_scaling| {
                let clock = Instant::now();
                let loading = LoadingOptions {
                    density_scaling,
                    ..LoadingOptions::default()
                };
                let r = uniaxial(&specimen, &loading, &mut |_| {})?;
                Ok(Test {
                    label: density_scaling.map_or("true inertia".into(), |q| {
                        format!("density scaling to the {q} quantile")
                    }),
                    seconds: clock.elapsed().as_secs_f64(),
                    steps: r.steps,
                    results: vec![
                        ("young_modulus_pa", r.young_modulus),
                        ("poisson_ratio", r.poisson_ratio),
                        ("ucs_pa", r.ucs),
                        ("peak_strain", r.peak_strain),
                        ("steps_to_peak", steps_to_peak(&r.curve)),
                        ("mass_scaled_over_true", r.quasistatic.mass_scale),
                        ("kinetic_over_work", r.quasistatic.kinetic_over_work),
                    ],
                })
            })
            .collect::<rockdem::Result<Vec<_>>>()?,
        _ => {
            let clock = Instant::now();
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
            vec![Test {
                label: "direct shear".into(),
                seconds: clock.elapsed().as_secs_f64(),
                steps: r.steps,
                results: vec![
                    ("shear_stiffness_pa_m", run.shear_stiffness),
                    ("peak_shear_pa", run.peak_shear),
                    ("residual_shear_pa", run.residual_shear),
                ],
            }]
        }
    };
    Ok(Timed {
        balls: specimen.world.balls().len(),
        genesis_s,
        genesis_steps: specimen.report.steps,
        genesis_stages: stage_seconds(specimen.world.stage_times()),
        tests,
    })
}

fn steps_to_peak(curve: &[CurvePoint]) -> f64 {
    let peak = curve.iter().fold(
        CurvePoint::default(),
        |a, &p| if p.force > a.force { p } else { a },
    );
    peak.step as f64
}

fn report(args: &Args, micro: &Path, t: &Timed) -> String {
    let rate = |test: &Test| t.balls as f64 * test.steps as f64 / test.seconds;
    if args.json {
        let tests: Vec<String> = t
            .tests
            .iter()
            .map(|test| {
                let results: Vec<String> = test
                    .results
                    .iter()
                    .map(|(k, v)| format!("\"{k}\":{}", num(*v)))
                    .collect();
                format!(
                    "{{\"label\":\"{}\",\"test_seconds\":{},\"test_steps\":{},\"particle_steps_per_s\":{},{}}}",
                    test.label,
                    num(test.seconds),
                    test.steps,
                    num(rate(test)),
                    results.join(",")
                )
            })
            .collect();
        let stages: Vec<String> = t
            .genesis_stages
            .iter()
            .map(|(k, v)| format!("\"{k}\":{}", num(*v)))
            .collect();
        return format!(
            "{{\"scene\":\"{}\",\"dim\":{},\"threads\":{},\"hot_loops\":\"{}\",\"micro\":\"{}\",\"balls\":{},\"genesis_seconds\":{},\
             \"genesis_steps\":{},\"genesis_stage_seconds\":{{{}}},\"tests\":[{}]}}\n",
            args.scene.name(),
            args.dim,
            args.threads,
            crate::hot_copy(),
            micro.display(),
            t.balls,
            num(t.genesis_s),
            t.genesis_steps,
            stages.join(","),
            tests.join(",")
        );
    }
    let mut o = format!(
        "scene {} ({}D, {}), {} balls, {} threads, hot loops {}\ngenesis  {:.2} s, {} steps\n",
        args.scene.name(),
        args.dim,
        micro.display(),
        t.balls,
        args.threads,
        crate::hot_copy(),
        t.genesis_s,
        t.genesis_steps,
    );
    let stages: Vec<String> = t
        .genesis_stages
        .iter()
        .map(|(k, v)| format!("{k} {v:.2}"))
        .collect();
    o += &format!("  in its steps [s]: {}\n", stages.join(", "));
    for test in &t.tests {
        o += &format!(
            "test, {}: {:.2} s, {} steps, {:.4e} particle-steps/s\n",
            test.label,
            test.seconds,
            test.steps,
            rate(test)
        );
        for (k, v) in &test.results {
            o += &format!("  {k:<22} {v:.6e}\n");
        }
    }
    o
}
