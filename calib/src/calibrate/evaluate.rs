//! Evaluations: a batch of (micro set, tier) points in, the macro properties their lab tests measure out. The
//! stages see only this interface (calibration.md, "Evaluations as batches"); here every independent run of
//! a batch (a point, a confining stress, a normal stress) runs side by side on the calibration's threads, and
//! every finished test goes to the journal before anything else is done with it.
//!
//! Packings are cached: genesis up to the bonds depends only on the contact stiffness, density, sizes and
//! seed, so points that differ only in strengths, bond stiffness or the joint are bonded from one packing,
//! which gives the same specimen as a genesis from scratch.

use std::collections::{BTreeMap, HashMap};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use rockdem::checkpoint::fnv1a;
use rockdem::fit::{linear_fit, mohr_coulomb_from_peaks};
use rockdem::genesis::{bond, pack, GenesisOptions, Material, Packing, SpecimenShape};
use rockdem::lab::{
    brazilian, closure, direct_shear, triaxial_run, uniaxial, ClosureOptions, CurvePoint,
    LoadingOptions, ShearOptions,
};
use rockdem::micro::MicroParams;
use rockdem::{JointRule, Space, D2, D3};
use serde::{Deserialize, Serialize};

use super::journal::{Journal, Record};
use super::targets::{TargetKind, Targets, TestKind, Tier};
use crate::Failure;

/// At most this many packings are kept (a 3D one is some megabytes).
const CACHED_PACKINGS: usize = 6;
/// Recorded curves are thinned to about this many points for the journal and the report.
const CURVE_POINTS: usize = 120;

/// One point to evaluate: a micro set in a tier, for the tests `tests`.
#[derive(Clone, Debug)]
pub struct Point {
    pub micro: MicroParams,
    pub confirm: bool,
    pub tests: Vec<TestKind>,
    /// What asked for it, for the journal and the progress line ("intact strength, round 1").
    pub purpose: String,
}

/// A curve for the report: (x, y) in the units the plot shows.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// What one test measured at one point.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TestValues {
    pub values: BTreeMap<TargetKind, f64>,
    pub curves: Vec<Curve>,
    /// Why the test failed, if it did (a specimen that carried no load): the search sees a large error.
    pub error: Option<String>,
    pub wall_s: f64,
}

/// What a point measured: its tests' values together.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outcome {
    pub values: BTreeMap<TargetKind, f64>,
    pub error: Option<String>,
    /// Recorded run time of its tests (a replayed test counts what it cost when it ran).
    pub wall_s: f64,
    pub curves: Vec<Curve>,
}

enum AnyPacking {
    D2(Packing<D2>),
    D3(Packing<D3>),
}

type PackingResult = Result<Arc<AnyPacking>, String>;

/// One run of a test.
#[derive(Clone, Copy, Debug)]
enum Run {
    Ucs,
    Brazilian,
    Triaxial(f64),
    Closure,
    Shear(f64),
}

enum RunOut {
    Ucs(rockdem::lab::UniaxialResult),
    Brazilian(rockdem::lab::BrazilianResult),
    /// With the cross-section its stresses are over.
    Triaxial(rockdem::lab::TriaxialRun, f64),
    Closure(rockdem::lab::ClosureResult),
    Shear(rockdem::lab::shear::ShearRun),
}

/// `f` over `items` on up to `workers` plain threads, results in the items' order. A panic in `f` is
/// passed on to the caller when the threads are joined.
fn side_by_side<T: Sync, R: Send>(
    items: &[T],
    workers: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers.clamp(1, items.len().max(1)) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = items.get(k) else { break };
                let r = f(item);
                if let Ok(mut slot) = slots[k].lock() {
                    *slot = Some(r);
                }
            });
        }
    });
    slots
        .into_iter()
        .filter_map(|m| m.into_inner().ok().flatten())
        .collect()
}

/// How one test at one point runs.
struct Plan {
    micro: MicroParams,
    shape: SpecimenShape,
    material: Material,
    dim: usize,
    strain_rate: f64,
    confirm: bool,
    /// What its packing depends on, as the cache's key.
    packing: String,
}

impl Plan {
    fn pack(&self, threads: usize) -> Result<AnyPacking, String> {
        let options = GenesisOptions {
            threads,
            ..GenesisOptions::default()
        };
        let err = |e: rockdem::Error| e.to_string();
        Ok(match self.dim {
            2 => AnyPacking::D2(pack::<D2>(&self.material, self.shape, &options).map_err(err)?),
            _ => AnyPacking::D3(pack::<D3>(&self.material, self.shape, &options).map_err(err)?),
        })
    }
}

pub struct Runner<'a> {
    pub targets: &'a Targets,
    threads: usize,
    journal: Mutex<Journal>,
    packings: Mutex<Vec<(String, Arc<AnyPacking>)>>,
}

impl<'a> Runner<'a> {
    pub fn new(targets: &'a Targets, threads: usize, journal: Journal) -> Self {
        Runner {
            targets,
            threads: threads.max(1),
            journal: Mutex::new(journal),
            packings: Mutex::new(vec![]),
        }
    }

    pub fn tier(&self, confirm: bool) -> &Tier {
        if confirm {
            &self.targets.confirm
        } else {
            &self.targets.explore
        }
    }

    /// Run time recorded so far (replayed tests count what they cost when they ran).
    pub fn spent_s(&self) -> f64 {
        self.journal.lock().map_or(0.0, |j| j.spent_s())
    }

    pub fn journal_stats(&self) -> (usize, usize) {
        self.journal
            .lock()
            .map_or((0, 0), |j| (j.replayed(), j.len()))
    }

    pub fn records(&self) -> Vec<Record> {
        self.journal
            .lock()
            .map_or_else(|_| vec![], |j| j.records().to_vec())
    }

    /// Evaluates a batch; the outcomes come back in the batch's order. The packings the batch needs are
    /// made first, each once and side by side, then every test runs side by side on its own copy.
    pub fn evaluate(&self, points: &[Point]) -> Result<Vec<Outcome>, Failure> {
        let mut missing = vec![];
        for (k, p) in points.iter().enumerate() {
            for &t in &p.tests {
                let key = self.key(p, t);
                if self.lookup(&key).is_none() && !missing.iter().any(|(_, _, k2)| *k2 == key) {
                    missing.push((k, t, key));
                }
            }
        }
        let plans: Vec<Result<Plan, String>> = missing
            .iter()
            .map(|(k, t, _)| self.plan(&points[*k], *t))
            .collect();
        let packings = self.packings_for(&plans);
        // Every run of every missing test is one job; jobs run side by side on as many plain threads as
        // the calibration has, each world with its own pool (no pool nested in another's worker).
        let jobs: Vec<(usize, Run)> = missing
            .iter()
            .enumerate()
            .flat_map(|(m, (_, t, _))| self.runs_of(*t).into_iter().map(move |r| (m, r)))
            .collect();
        let confirm_jobs = jobs
            .iter()
            .filter(|(m, _)| points[missing[*m].0].confirm)
            .count();
        let share = |n: usize| (self.threads / n.max(1)).max(1);
        let (explore_threads, confirm_threads) = (share(jobs.len()), share(confirm_jobs));
        let outs: Vec<(Result<RunOut, String>, f64)> =
            side_by_side(&jobs, self.threads, |(m, run)| {
                let clock = Instant::now();
                // Speed only: results do not depend on it. A full-tier run takes the cores it does not share
                // with other full-tier runs: beside it run only cheap ones, done long before it is.
                let threads = match points[missing[*m].0].confirm {
                    true => confirm_threads,
                    false => explore_threads,
                };
                let out = plans[*m].as_ref().map_err(Clone::clone).and_then(|plan| {
                    let packing = packings
                        .get(&plan.packing)
                        .ok_or("no packing")?
                        .as_ref()
                        .map_err(Clone::clone)?;
                    match packing.as_ref() {
                        AnyPacking::D2(p) => self.run_one::<D2>(plan, p, *run, threads),
                        AnyPacking::D3(p) => self.run_one::<D3>(plan, p, *run, threads),
                    }
                });
                (out, clock.elapsed().as_secs_f64())
            });
        let mut per_test: Vec<(Vec<RunOut>, Option<String>, f64)> =
            missing.iter().map(|_| (vec![], None, 0.0)).collect();
        for ((m, _), (out, wall)) in jobs.iter().zip(outs) {
            let entry = &mut per_test[*m];
            entry.2 += wall;
            match out {
                Ok(o) => entry.0.push(o),
                Err(e) => {
                    entry.1.get_or_insert(e);
                }
            }
        }
        let results: Vec<TestValues> = per_test
            .into_iter()
            .map(|(outs, error, wall)| {
                let combined = match error {
                    Some(e) => Err(e),
                    None => self.combine(outs),
                };
                let mut values = combined.unwrap_or_else(|e| TestValues {
                    error: Some(e),
                    ..TestValues::default()
                });
                // The test's cost: its runs' times added, as if run one after another.
                values.wall_s = wall;
                values
            })
            .collect();
        // Appended in the batch's order, not the order the runs finished in, so the journal is the same
        // whatever the thread count.
        for ((k, t, key), values) in missing.into_iter().zip(results) {
            self.record(&points[k], t, key, values)?;
        }
        Ok(points.iter().map(|p| self.outcome(p)).collect())
    }

    /// The packing of every plan, from the cache or made now (distinct ones side by side).
    fn packings_for(&self, plans: &[Result<Plan, String>]) -> HashMap<String, PackingResult> {
        let mut wanted: Vec<&Plan> = vec![];
        for plan in plans.iter().flatten() {
            if !wanted.iter().any(|w| w.packing == plan.packing) {
                wanted.push(plan);
            }
        }
        let cached: Vec<Option<Arc<AnyPacking>>> = {
            let cache = self.packings.lock().map_or_else(|_| vec![], |c| c.clone());
            wanted
                .iter()
                .map(|w| {
                    cache
                        .iter()
                        .find(|(k, _)| *k == w.packing)
                        .map(|(_, p)| p.clone())
                })
                .collect()
        };
        let to_make = |confirm: bool| {
            wanted
                .iter()
                .zip(&cached)
                .filter(|(w, c)| c.is_none() && w.confirm == confirm)
                .count()
        };
        let share = |n: usize| (self.threads / n.max(1)).max(1);
        let (explore_threads, confirm_threads) =
            (share(to_make(false) + to_make(true)), share(to_make(true)));
        let pairs: Vec<(&&Plan, &Option<Arc<AnyPacking>>)> = wanted.iter().zip(&cached).collect();
        let made: Vec<PackingResult> = side_by_side(&pairs, self.threads, |(w, c)| match c {
            Some(p) => Ok(p.clone()),
            None => w
                .pack(if w.confirm {
                    confirm_threads
                } else {
                    explore_threads
                })
                .map(Arc::new),
        });
        if let Ok(mut cache) = self.packings.lock() {
            for (w, m) in wanted.iter().zip(&made) {
                if let Ok(p) = m {
                    if !cache.iter().any(|(k, _)| *k == w.packing) {
                        if cache.len() >= CACHED_PACKINGS {
                            cache.remove(0);
                        }
                        cache.push((w.packing.clone(), p.clone()));
                    }
                }
            }
        }
        wanted.iter().map(|w| w.packing.clone()).zip(made).collect()
    }

    fn outcome(&self, p: &Point) -> Outcome {
        let mut out = Outcome::default();
        for &t in &p.tests {
            if let Some(v) = self.lookup(&self.key(p, t)) {
                out.values.extend(v.values.iter().map(|(k, x)| (*k, *x)));
                out.wall_s += v.wall_s;
                out.curves.extend(v.curves.iter().cloned());
                if out.error.is_none() {
                    out.error = v.error.clone();
                }
            }
        }
        out
    }

    fn lookup(&self, key: &str) -> Option<TestValues> {
        self.journal.lock().ok()?.get(key).cloned()
    }

    fn record(&self, p: &Point, t: TestKind, key: String, v: TestValues) -> Result<(), Failure> {
        let params = self
            .targets
            .free
            .iter()
            .map(|f| (f.kind.field(), f.kind.get(&p.micro)))
            .collect();
        let record = Record {
            key,
            purpose: p.purpose.clone(),
            tier: self.tier(p.confirm).name.to_string(),
            test: t,
            seed: p.micro.seed,
            params,
            result: v,
        };
        self.journal
            .lock()
            .map_err(|_| Failure::Run("journal: poisoned lock".into()))?
            .append(record)
    }

    /// The journal key of one test at one point: a hash of everything that decides its result.
    fn key(&self, p: &Point, t: TestKind) -> String {
        // The intact tests do not see the joint, so a joint stage finds them recorded.
        let micro = match t {
            TestKind::Ucs | TestKind::Brazilian | TestKind::Triaxial => MicroParams {
                joint: None,
                ..p.micro.clone()
            },
            TestKind::Closure | TestKind::Shear => p.micro.clone(),
        };
        let text = format!(
            "v1|r{}|{:?}|{}|{:?}|{:?}|{}",
            rockdem::RESULTS_REVISION,
            self.tier(p.confirm).spec(),
            t.name(),
            self.targets.tests,
            self.targets.joint_specimen,
            micro.to_toml_string()
        );
        format!("{:016x}", fnv1a(text.as_bytes()))
    }

    /// How a test at a point runs: the micro set with its specimen, the shape, the packing's key.
    fn plan(&self, p: &Point, t: TestKind) -> Result<Plan, String> {
        let tier = self.tier(p.confirm);
        let micro = self.specimen_micro(&p.micro, t, tier.scale)?;
        let shape = SpecimenShape::from_micro(&micro, tier.dim).map_err(|e| e.to_string())?;
        let shape = match t {
            TestKind::Brazilian => shape.brazilian_disc(),
            _ => shape,
        };
        let material = Material::from_micro(&micro);
        Ok(Plan {
            packing: format!("{}|{shape:?}|{:?}", tier.dim, material.packing_inputs()),
            micro,
            shape,
            material,
            dim: tier.dim,
            strain_rate: tier.strain_rate,
            confirm: p.confirm,
        })
    }

    /// The runs a test is made of: one, or one per confining or normal stress.
    fn runs_of(&self, t: TestKind) -> Vec<Run> {
        let tests = &self.targets.tests;
        match t {
            TestKind::Ucs => vec![Run::Ucs],
            TestKind::Brazilian => vec![Run::Brazilian],
            TestKind::Closure => vec![Run::Closure],
            TestKind::Triaxial => tests.confining.iter().map(|&s| Run::Triaxial(s)).collect(),
            TestKind::Shear => tests
                .shear_normal_stresses
                .iter()
                .map(|&s| Run::Shear(s))
                .collect(),
        }
    }

    /// One run on its own copy of the specimen, bonded from the packing.
    fn run_one<S: Space>(
        &self,
        plan: &Plan,
        packing: &Packing<S>,
        run: Run,
        threads: usize,
    ) -> Result<RunOut, String> {
        let err = |e: rockdem::Error| e.to_string();
        let mut specimen = bond(packing, &plan.material).map_err(err)?;
        specimen.world.set_threads(threads).map_err(err)?;
        // The stop `calibrate measure` uses: stopping at 0.8 of the peak took a dip before the peak for failure
        // on some packings, and the micro.toml written then measured another E and UCS than had been reached.
        let loading = LoadingOptions {
            strain_rate: plan.strain_rate,
            ..LoadingOptions::default()
        };
        let joint = || joint_params(&plan.micro);
        Ok(match run {
            Run::Ucs => RunOut::Ucs(uniaxial(&specimen, &loading, &mut |_| {}).map_err(err)?),
            Run::Brazilian => {
                RunOut::Brazilian(brazilian(&specimen, &loading, &mut |_| {}).map_err(err)?)
            }
            Run::Triaxial(s3) => RunOut::Triaxial(
                triaxial_run(
                    &specimen,
                    s3,
                    &LoadingOptions {
                        strain_rate: plan.strain_rate,
                        ..LoadingOptions::triaxial()
                    },
                    &mut |_| {},
                )
                .map_err(err)?,
                rockdem::lab::cross_section(plan.shape, S::DIM),
            ),
            Run::Closure => {
                let options = ClosureOptions {
                    max_stress: self.targets.tests.closure_max_stress,
                    loading,
                    ..ClosureOptions::default()
                };
                RunOut::Closure(closure(&specimen, &joint()?, &options, &mut |_| {}).map_err(err)?)
            }
            Run::Shear(sigma) => {
                let options = ShearOptions {
                    normal_stresses: vec![sigma],
                    rule: JointRule::Jsc,
                    ..ShearOptions::default()
                };
                let r = direct_shear(&specimen, &joint()?, &options, &mut |_| {}).map_err(err)?;
                RunOut::Shear(r.runs.into_iter().next().ok_or("shear: no run")?)
            }
        })
    }

    /// A test's values from its runs.
    fn combine(&self, outs: Vec<RunOut>) -> Result<TestValues, String> {
        let mut values = TestValues::default();
        let (v, curves) = (&mut values.values, &mut values.curves);
        let mut peaks = vec![];
        let mut shear = vec![];
        for out in outs {
            match out {
                RunOut::Ucs(r) => {
                    v.insert(TargetKind::YoungModulus, r.young_modulus);
                    v.insert(TargetKind::PoissonRatio, r.poisson_ratio);
                    v.insert(TargetKind::Ucs, r.ucs);
                    curves.push(stress_strain("uniaxial", &r.curve, r.area));
                }
                RunOut::Brazilian(r) => {
                    v.insert(TargetKind::TensileStrength, r.tensile_strength);
                }
                RunOut::Triaxial(r, area) => {
                    let label = format!("triaxial {} MPa", r.confining / 1e6);
                    curves.push(stress_strain(&label, &r.curve, area));
                    peaks.push(r.peak);
                }
                RunOut::Closure(r) => {
                    v.insert(TargetKind::JointClosureB, r.lab_fit.b);
                    v.insert(TargetKind::JointClosureA, r.lab_fit.a);
                    curves.push(Curve {
                        label: "closure (lab)".into(),
                        points: thin(
                            r.curve
                                .iter()
                                .map(|c| (1e3 * c.lab_closure, c.stress / 1e6))
                                .collect(),
                        ),
                    });
                }
                RunOut::Shear(r) => {
                    curves.push(Curve {
                        label: format!("shear {} MPa", r.normal_stress / 1e6),
                        points: thin(
                            r.curve
                                .iter()
                                .map(|c| (1e3 * c.shear_displacement, c.shear_stress / 1e6))
                                .collect(),
                        ),
                    });
                    shear.push(r);
                }
            }
        }
        if !peaks.is_empty() {
            let fit = mohr_coulomb_from_peaks(&self.targets.tests.confining, &peaks)
                .map_err(|e| e.to_string())?;
            v.insert(TargetKind::FrictionAngle, fit.friction_angle);
            v.insert(TargetKind::Cohesion, fit.cohesion);
        }
        if let Some(first) = shear.first() {
            // The joint's own stresses, as a quasi-static lab's load cell reads them: the walls' also carry
            // the wave the box sends off as it starts and the drag of local damping on the moving half
            // (see `rockdem::lab::shear::ShearRun`).
            let sigma: Vec<f64> = shear.iter().map(|r| r.normal_stress).collect();
            let residual: Vec<f64> = shear.iter().map(|r| r.joint_residual_shear).collect();
            let line = linear_fit("normal stress", &sigma, "shear strength", &residual)
                .map_err(|e| e.to_string())?;
            v.insert(TargetKind::JointFrictionAngle, line.slope.atan());
            v.insert(TargetKind::JointShearStiffness, first.joint_shear_stiffness);
        }
        if let Some((k, x)) = values.values.iter().find(|(_, x)| !x.is_finite()) {
            return Err(format!("{} came out as {x}", k.key()));
        }
        Ok(values)
    }

    /// The micro set with the specimen the test runs on (the shear box for shear), scaled by the tier.
    fn specimen_micro(
        &self,
        micro: &MicroParams,
        t: TestKind,
        scale: f64,
    ) -> Result<MicroParams, String> {
        let mut m = micro.clone();
        if t == TestKind::Shear {
            m.specimen = self
                .targets
                .joint_specimen
                .clone()
                .ok_or("joint_specimen: missing")?;
        }
        let s = &mut m.specimen;
        s.height *= scale;
        for x in [&mut s.diameter, &mut s.width, &mut s.depth]
            .into_iter()
            .flatten()
        {
            *x *= scale;
        }
        Ok(m)
    }
}

fn joint_params(micro: &MicroParams) -> Result<rockdem::JointParams, String> {
    micro
        .joint
        .as_ref()
        .map(|j| j.params(micro.seed))
        .ok_or_else(|| "joint: no [joint] section".to_string())
}

/// Stress (MPa) against axial strain (%).
fn stress_strain(label: &str, curve: &[CurvePoint], area: f64) -> Curve {
    Curve {
        label: label.to_string(),
        points: thin(
            curve
                .iter()
                .map(|p| (100.0 * p.axial_strain, p.force / area / 1e6))
                .collect(),
        ),
    }
}

fn thin(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let every = points.len().div_ceil(CURVE_POINTS).max(1);
    let last = points.last().copied();
    let mut out: Vec<(f64, f64)> = points.into_iter().step_by(every).collect();
    if let Some(l) = last {
        if out.last() != Some(&l) {
            out.push(l);
        }
    }
    out
}
