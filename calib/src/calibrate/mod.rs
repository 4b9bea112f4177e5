//! `calibrate --targets FILE --out DIR`: micro parameters fitted to macro targets, stage by stage
//! ([`search`]), every test journalled as it finishes ([`journal`]) so a killed run resumes where it stopped,
//! and the evidence written to the output folder ([`output`]): `micro.toml`, `journal.jsonl`, `report.json`,
//! `report.html`.

pub mod evaluate;
pub mod journal;
pub mod output;
pub mod search;
pub mod targets;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rockdem::micro::MicroParams;
use serde::Serialize;

use evaluate::{Point, Runner};
use journal::Journal;
use search::{HistoryPoint, Search, StageReport};
use targets::{StageKind, TargetKind, Targets, TestKind, STAGES};

use crate::Failure;

/// Passes over the intact stages: the strength stage moves E a little (E is read at half the peak), so the
/// stiffness is fitted again when the confirmation shows E off its target.
const INTACT_PASSES: usize = 2;

#[derive(Clone, Debug)]
pub struct Options {
    pub targets: PathBuf,
    pub out: PathBuf,
    pub budget_minutes: Option<f64>,
    pub threads: usize,
    pub seed: Option<u64>,
}

/// One row of the result table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub target: TargetKind,
    pub value: f64,
    pub reached: Option<f64>,
    pub error: Option<f64>,
    pub tolerance: f64,
    pub within: bool,
    /// Evaluations and recorded run time of the stage that fitted it.
    pub evaluations: usize,
    pub stage_s: f64,
    /// Over the spread seeds: mean and sample standard deviation.
    pub seed_mean: Option<f64>,
    pub seed_std: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct TierCost {
    pub tier: String,
    pub test: TestKind,
    pub runs: usize,
    pub mean_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub targets_file: String,
    pub rows: Vec<Row>,
    pub micro: MicroParams,
    pub stages: Vec<StageReport>,
    pub history: Vec<HistoryPoint>,
    pub spread_seeds: Vec<u64>,
    pub spread_tier: String,
    pub spread: BTreeMap<TargetKind, Vec<f64>>,
    pub tier_costs: Vec<TierCost>,
    pub explore: targets::Tier,
    pub confirm: targets::Tier,
    /// Recorded run time of every test the result rests on, and the same over one full-tier UCS.
    pub spent_s: f64,
    pub full_ucs_s: Option<f64>,
    pub full_ucs_equivalents: Option<f64>,
    pub wall_s: f64,
    pub evaluations: usize,
    pub replayed_tests: usize,
    pub budget_spent: bool,
    /// Everything the final confirmation measured (the targets and what their tests give beside them).
    pub final_values: BTreeMap<TargetKind, f64>,
    #[serde(skip)]
    pub final_curves: Vec<evaluate::Curve>,
}

/// Reads, checks and runs a calibration; `note` receives progress lines.
pub fn calibrate(options: &Options, note: &mut dyn FnMut(String)) -> Result<Report, Failure> {
    let clock = std::time::Instant::now();
    let text = std::fs::read_to_string(&options.targets).map_err(|e| {
        Failure::Input(format!(
            "targets: cannot read {}: {e}",
            options.targets.display()
        ))
    })?;
    let mut targets = targets::parse(&text)?;
    if let Some(seed) = options.seed {
        targets.base.seed = seed;
    }
    if let Some(m) = options.budget_minutes {
        if !(m > 0.0 && m.is_finite()) {
            return Err(Failure::Input(format!(
                "budget-minutes: {m} must be a positive number"
            )));
        }
    }
    prepare_out(&options.out)?;
    let journal = Journal::open(&options.out, note)?;
    let runner = Runner::new(&targets, options.threads, journal);
    let replayable = runner.journal_stats().1;
    if replayable > 0 {
        note(format!(
            "journal: {replayable} tests recorded by an earlier run; replaying them"
        ));
    }
    let mut micro = targets.base.clone();
    let budget_s = options.budget_minutes.map(|m| 60.0 * m);
    let (stages, history, evaluations, budget_spent) = {
        let mut search = Search::new(&runner, budget_s, note);
        let mut stages = vec![];
        for _ in 0..INTACT_PASSES {
            for stage in [StageKind::IntactStiffness, StageKind::IntactStrength] {
                if let Some(r) = search.stage(stage, &mut micro)? {
                    stages.push(r);
                }
            }
            if stiffness_holds(&runner, &micro)? {
                break;
            }
        }
        for stage in STAGES
            .into_iter()
            .filter(|s| matches!(s, StageKind::JointNormal | StageKind::JointShear))
        {
            if let Some(r) = search.stage(stage, &mut micro)? {
                stages.push(r);
            }
        }
        let spent = search.budget_s.is_some_and(|b| runner.spent_s() >= b);
        (stages, search.history, search.evaluations, spent)
    };

    // Every target in the full tier at the calibrated set (mostly recorded already by the stages).
    let tests = all_tests(&targets);
    let confirm = runner.evaluate(&[Point {
        micro: micro.clone(),
        confirm: true,
        tests: tests.clone(),
        purpose: "final confirmation".into(),
    }])?;
    let confirm = confirm.into_iter().next().unwrap_or_default();
    let spread_seeds: Vec<u64> = (0..targets.spread_seeds as u64)
        .map(|k| micro.seed.wrapping_add(k))
        .collect();
    let spread_points: Vec<Point> = spread_seeds
        .iter()
        .map(|&seed| Point {
            micro: MicroParams {
                seed,
                ..micro.clone()
            },
            confirm: targets.spread_confirm,
            tests: tests.clone(),
            purpose: format!("seed spread {seed}"),
        })
        .collect();
    note(format!(
        "seed spread: {} seeds in the {} tier",
        spread_seeds.len(),
        runner.tier(targets.spread_confirm).name
    ));
    let spread_outcomes = runner.evaluate(&spread_points)?;
    let mut spread: BTreeMap<TargetKind, Vec<f64>> = BTreeMap::new();
    for o in &spread_outcomes {
        for t in &targets.targets {
            if let Some(v) = o.values.get(&t.kind) {
                spread.entry(t.kind).or_default().push(*v);
            }
        }
    }
    let rows = targets
        .targets
        .iter()
        .map(|t| {
            let reached = confirm.values.get(&t.kind).copied();
            let error = reached.map(|v| (v - t.value) / t.value);
            let fitted = stages.iter().filter(|s| s.stage == t.kind.stage());
            let (seed_mean, seed_std) = mean_std(spread.get(&t.kind).map_or(&[][..], |v| v));
            Row {
                target: t.kind,
                value: t.value,
                reached,
                error,
                tolerance: t.tolerance,
                within: error.is_some_and(|e| e.abs() <= t.tolerance),
                evaluations: fitted.clone().map(|s| s.evaluations).sum(),
                stage_s: fitted.map(|s| s.spent_s).sum(),
                seed_mean,
                seed_std,
            }
        })
        .collect();
    let records = runner.records();
    let tier_costs = tier_costs(&records);
    let full_ucs_s = tier_costs
        .iter()
        .find(|c| c.tier == "confirm" && c.test == TestKind::Ucs)
        .map(|c| c.mean_s);
    let spent_s = runner.spent_s();
    let report = Report {
        targets_file: options.targets.display().to_string(),
        rows,
        micro,
        stages,
        history,
        spread_seeds,
        spread_tier: runner.tier(targets.spread_confirm).name.to_string(),
        spread,
        tier_costs,
        explore: targets.explore.clone(),
        confirm: targets.confirm.clone(),
        spent_s,
        full_ucs_s,
        full_ucs_equivalents: full_ucs_s.map(|u| spent_s / u),
        wall_s: clock.elapsed().as_secs_f64(),
        evaluations,
        replayed_tests: runner.journal_stats().0,
        budget_spent,
        final_values: confirm.values,
        final_curves: confirm.curves,
    };
    output::write(&options.out, &report, &targets)?;
    Ok(report)
}

/// Whether E and Poisson's ratio still meet their targets in the full tier after the strength stage (the
/// UCS test there measured them too, so this is usually a journal lookup).
fn stiffness_holds(runner: &Runner, micro: &MicroParams) -> Result<bool, Failure> {
    let targets = runner.targets.stage_targets(StageKind::IntactStiffness);
    if targets.is_empty()
        || runner
            .targets
            .stage_params(StageKind::IntactStiffness)
            .is_empty()
    {
        return Ok(true);
    }
    let o = runner.evaluate(&[Point {
        micro: micro.clone(),
        confirm: true,
        tests: vec![TestKind::Ucs],
        purpose: "intact stiffness: check after strength".into(),
    }])?;
    Ok(targets.iter().all(|t| {
        o[0].values
            .get(&t.kind)
            .is_some_and(|v| ((v - t.value) / t.value).abs() <= t.tolerance)
    }))
}

fn all_tests(targets: &Targets) -> Vec<TestKind> {
    let mut tests: Vec<TestKind> = targets.targets.iter().map(|t| t.kind.test()).collect();
    tests.sort();
    tests.dedup();
    tests
}

fn mean_std(values: &[f64]) -> (Option<f64>, Option<f64>) {
    if values.is_empty() {
        return (None, None);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let std = (values.len() > 1)
        .then(|| (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt());
    (Some(mean), std)
}

fn tier_costs(records: &[journal::Record]) -> Vec<TierCost> {
    let mut sums: BTreeMap<(String, TestKind), (usize, f64)> = BTreeMap::new();
    for r in records {
        let e = sums.entry((r.tier.clone(), r.test)).or_default();
        e.0 += 1;
        e.1 += r.result.wall_s;
    }
    sums.into_iter()
        .map(|((tier, test), (runs, total))| TierCost {
            tier,
            test,
            runs,
            mean_s: total / runs as f64,
        })
        .collect()
}

/// The output folder must exist and take files before minutes of runs are spent.
fn prepare_out(dir: &Path) -> Result<(), Failure> {
    let refuse =
        |e: std::io::Error| Failure::Input(format!("out: cannot write to {}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(refuse)?;
    let probe = dir.join(".write-test");
    std::fs::write(&probe, b"").map_err(refuse)?;
    std::fs::remove_file(&probe).map_err(refuse)
}
