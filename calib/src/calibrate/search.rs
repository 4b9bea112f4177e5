//! One stage of the search: its free micro parameters against its targets, in normalised coordinates (log
//! where the bounds span a decade). A stage starts from the scaling relations, measures the cheap tier's bias
//! against the full one there, takes a Gauss-Newton step on the finite-difference sensitivity, lets NLopt's
//! BOBYQA finish in the cheap tier against the bias-corrected targets, and confirms in the full tier; a
//! confirmation that misses updates the bias and goes round again.

use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};

use faer::Mat;
use nlopt::{Algorithm, Nlopt, Target as Goal};
use rockdem::micro::MicroParams;
use serde::Serialize;

use super::evaluate::{Curve, Outcome, Point, Runner};
use super::targets::{FreeParam, StageKind, Target, TargetKind, Targets, TestKind};
use crate::Failure;

/// The cheap tier aims this much inside each tolerance, so the full tier's noise has room.
const EXPLORE_MARGIN: f64 = 0.4;
/// Rounds of (explore, confirm) before a stage gives up on a target.
const MAX_ROUNDS: usize = 3;
/// Finite-difference step in normalised coordinates.
const FD_STEP: f64 = 0.04;
/// A Gauss-Newton step moves no coordinate by more than this.
const MAX_STEP: f64 = 0.35;
/// Gauss-Newton steps on one sensitivity matrix before NLopt takes over.
const CHORD_STEPS: usize = 3;
/// BOBYQA's first step in normalised coordinates: the Gauss-Newton steps have brought it close.
const NLOPT_STEP: f64 = 0.04;
/// The objective of a failed test: far worse than any measured point.
const FAILED: f64 = 1e3;
/// A direction is undetermined when a change of the whole bound range along it moves the outputs by less
/// than this (relative), or by less than this fraction of the best-determined direction.
const UNDETERMINED_ABS: f64 = 0.02;
const UNDETERMINED_REL: f64 = 0.05;

/// One point of the error-against-time history: the best estimate so far of each target's relative error in
/// the full tier (cheap-tier values times the bias), after `spent_s` of recorded run time.
#[derive(Clone, Debug, Serialize)]
pub struct HistoryPoint {
    pub spent_s: f64,
    pub stage: StageKind,
    pub tier: &'static str,
    pub errors: BTreeMap<TargetKind, f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Sensitivity {
    pub params: Vec<String>,
    pub targets: Vec<TargetKind>,
    /// d(output / target) / d(normalised parameter), rows by target.
    pub matrix: Vec<Vec<f64>>,
    pub singular_values: Vec<f64>,
    /// Per parameter: whether the stage's targets pin it down.
    pub determined: Vec<bool>,
    /// Where it was taken (normalised) and the relative errors against the goals there.
    pub at: Vec<f64>,
    pub errors: Vec<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct RoundReport {
    pub bias: BTreeMap<TargetKind, f64>,
    pub explore: BTreeMap<TargetKind, f64>,
    pub confirm: BTreeMap<TargetKind, f64>,
    pub evaluations: usize,
    pub nlopt: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct StageReport {
    pub stage: StageKind,
    pub params: BTreeMap<String, f64>,
    pub rounds: Vec<RoundReport>,
    pub sensitivity: Option<Sensitivity>,
    pub evaluations: usize,
    pub spent_s: f64,
    pub reached: bool,
    /// Free parameters no target of the stage constrains: left at their start.
    pub unconstrained: Vec<String>,
    #[serde(skip)]
    pub curves: Vec<Curve>,
}

pub struct Search<'r> {
    pub runner: &'r Runner<'r>,
    pub budget_s: Option<f64>,
    pub history: Vec<HistoryPoint>,
    pub evaluations: usize,
    progress: &'r mut dyn FnMut(String),
    started_s: f64,
    clock: std::time::Instant,
}

/// What the NLopt objective keeps between calls.
struct Objective<'s, 'r> {
    search: &'s mut Search<'r>,
    stage: &'s Stage<'s>,
    goals: Vec<f64>,
    bias: Vec<f64>,
    best: Option<(f64, Vec<f64>)>,
    evaluations: usize,
    error: Option<Failure>,
    over_budget: bool,
    done: bool,
}

/// The fixed facts of a stage while it runs.
struct Stage<'s> {
    kind: StageKind,
    params: Vec<&'s FreeParam>,
    targets: Vec<&'s Target>,
    tests: Vec<TestKind>,
    base: MicroParams,
    all: &'s Targets,
    /// "2/4": where the stage stands among those with targets.
    position: String,
    /// The normalised start, whose values are `base`'s.
    start: Vec<f64>,
}

impl Stage<'_> {
    /// The micro set at `u`. A coordinate still at the stage's start keeps the start's value exactly: the
    /// round trip through normalised coordinates can move it by a rounding, which would make the start's
    /// recorded tests (the previous stage's confirmation) look like new points and run them again.
    fn micro(&self, u: &[f64]) -> MicroParams {
        let mut m = self.base.clone();
        for ((p, &x), &x0) in self.params.iter().zip(u).zip(&self.start) {
            if x != x0 {
                p.kind.set(&mut m, p.from_unit(x), &self.all.ties);
            }
        }
        m
    }

    fn point(&self, u: &[f64], confirm: bool, purpose: &str) -> Point {
        Point {
            micro: self.micro(u),
            confirm,
            tests: self.tests.clone(),
            purpose: format!("{}: {purpose}", self.kind.name()),
        }
    }

    /// Relative errors of an outcome against goals (NaN where the outcome has no value).
    fn errors(&self, o: &Outcome, goals: &[f64]) -> Vec<f64> {
        self.targets
            .iter()
            .zip(goals)
            .map(|(t, g)| o.values.get(&t.kind).map_or(f64::NAN, |v| (v - g) / g))
            .collect()
    }

    fn objective(&self, errors: &[f64]) -> f64 {
        if errors.iter().any(|e| !e.is_finite()) {
            return FAILED;
        }
        let w: f64 = self.targets.iter().map(|t| t.weight).sum();
        self.targets
            .iter()
            .zip(errors)
            .map(|(t, e)| t.weight * (e / t.tolerance).powi(2))
            .sum::<f64>()
            / w
    }

    fn within(&self, errors: &[f64], margin: f64) -> bool {
        self.targets
            .iter()
            .zip(errors)
            .all(|(t, e)| e.abs() <= margin * t.tolerance)
    }

    fn values(&self, o: &Outcome) -> BTreeMap<TargetKind, f64> {
        self.targets
            .iter()
            .filter_map(|t| o.values.get(&t.kind).map(|v| (t.kind, *v)))
            .collect()
    }
}

impl<'r> Search<'r> {
    pub fn new(
        runner: &'r Runner<'r>,
        budget_s: Option<f64>,
        progress: &'r mut dyn FnMut(String),
    ) -> Self {
        let started_s = runner.spent_s();
        Search {
            runner,
            budget_s,
            history: vec![],
            evaluations: 0,
            progress,
            started_s,
            clock: std::time::Instant::now(),
        }
    }

    fn over_budget(&self) -> bool {
        self.budget_s
            .is_some_and(|b| self.runner.spent_s() - self.started_s >= b)
    }

    fn evaluate(&mut self, stage: &Stage, points: &[Point]) -> Result<Vec<Outcome>, Failure> {
        let outcomes = self.runner.evaluate(points)?;
        self.evaluations += points.len();
        let values = stage_best_line(stage, &outcomes);
        let best = self
            .history
            .iter()
            .filter(|h| h.stage == stage.kind)
            .map(|h| h.errors.values().fold(0.0, |m: f64, e| m.max(e.abs())))
            .fold(f64::INFINITY, f64::min);
        let best = match best.is_finite() {
            true => format!("best max error {:.1}%", 100.0 * best),
            false => "no error yet".into(),
        };
        let left = match self.budget_s {
            Some(b) => format!(
                ", {:.1} min of the budget left",
                (b - (self.runner.spent_s() - self.started_s)).max(0.0) / 60.0
            ),
            None => String::new(),
        };
        let elapsed = self.clock.elapsed().as_secs();
        (self.progress)(format!(
            "{} (stage {}) · evaluation {} · {values} · {best} · elapsed {}m{:02}s, \
             {:.0} s of run time recorded{left}",
            stage.kind.name(),
            stage.position,
            self.evaluations,
            elapsed / 60,
            elapsed % 60,
            self.runner.spent_s()
        ));
        Ok(outcomes)
    }

    fn note_history(&mut self, stage: &Stage, o: &Outcome, bias: &[f64], confirm: bool) {
        let Some(errors) = point_errors(&stage.targets, &o.values, bias, confirm) else {
            return;
        };
        self.history.push(HistoryPoint {
            spent_s: self.runner.spent_s(),
            stage: stage.kind,
            tier: if confirm { "confirm" } else { "explore" },
            errors,
        });
    }

    /// Runs one stage from `micro` and leaves the stage's result in it.
    pub fn stage(
        &mut self,
        kind: StageKind,
        micro: &mut MicroParams,
    ) -> Result<Option<StageReport>, Failure> {
        let all = self.runner.targets;
        let targets = all.stage_targets(kind);
        if targets.is_empty() {
            return Ok(None);
        }
        let mut tests: Vec<TestKind> = targets.iter().map(|t| t.kind.test()).collect();
        tests.sort();
        tests.dedup();
        let params = all.stage_params(kind);
        let start = params_at(&params, micro);
        let stage = Stage {
            kind,
            params,
            targets,
            tests,
            base: micro.clone(),
            all,
            position: stage_position(all, kind),
            start,
        };
        let spent0 = self.runner.spent_s();
        let evals0 = self.evaluations;
        let n = stage.params.len();
        let true_goals: Vec<f64> = stage.targets.iter().map(|t| t.value).collect();
        let mut u = stage.start.clone();
        let same_tier = all.explore == all.confirm;
        let mut rounds = vec![];
        let mut bias = vec![1.0; stage.targets.len()];
        let mut reached = false;
        let mut curves = vec![];
        let mut sensitivity = None;
        if n == 0 {
            // Nothing to move: the stage only measures, in the full tier.
            let o = self.evaluate(&stage, &[stage.point(&u, true, "measure")])?;
            let errors = stage.errors(&o[0], &true_goals);
            self.note_history(&stage, &o[0], &bias, true);
            reached = stage.within(&errors, 1.0);
            rounds.push(RoundReport {
                bias: BTreeMap::new(),
                explore: BTreeMap::new(),
                confirm: stage.values(&o[0]),
                evaluations: 1,
                nlopt: "no free parameter".into(),
            });
            curves = o[0].curves.clone();
        } else {
            if !same_tier {
                let o = self.evaluate(
                    &stage,
                    &[
                        stage.point(&u, false, "start"),
                        stage.point(&u, true, "tier bias at the start"),
                    ],
                )?;
                bias = tier_bias(&stage, &o[0], &o[1]);
                self.note_history(&stage, &o[1], &bias, true);
            }
            for round in 0..MAX_ROUNDS {
                let goals: Vec<f64> = true_goals.iter().zip(&bias).map(|(t, b)| t / b).collect();
                let evals_round = self.evaluations;
                let sens = self.sensitivity(&stage, &u, &goals, "sensitivity")?;
                let (found, mut status) = self.chord(&stage, &sens, &goals, &bias)?;
                u = found.0;
                if !found.1 {
                    let (best, nlopt) = self.nlopt(&stage, &u, &goals, &bias)?;
                    u = best;
                    status = format!("{status}; {nlopt}");
                }
                let explore = self.evaluate(&stage, &[stage.point(&u, false, "best")])?;
                let explore = explore.into_iter().next().unwrap_or_default();
                let confirm = if same_tier {
                    explore.clone()
                } else {
                    let c = self.evaluate(&stage, &[stage.point(&u, true, "confirm")])?;
                    c.into_iter().next().unwrap_or_default()
                };
                self.note_history(&stage, &confirm, &bias, true);
                let errors = stage.errors(&confirm, &true_goals);
                reached = stage.within(&errors, 1.0);
                rounds.push(RoundReport {
                    bias: stage
                        .targets
                        .iter()
                        .map(|t| t.kind)
                        .zip(bias.iter().copied())
                        .collect(),
                    explore: stage.values(&explore),
                    confirm: stage.values(&confirm),
                    evaluations: self.evaluations - evals_round,
                    nlopt: status,
                });
                curves = confirm.curves.clone();
                if reached || same_tier || self.over_budget() || round + 1 == MAX_ROUNDS {
                    break;
                }
                bias = tier_bias(&stage, &explore, &confirm);
            }
            // The sensitivity where the stage ended, for the identifiability report.
            let goals: Vec<f64> = true_goals.iter().zip(&bias).map(|(t, b)| t / b).collect();
            sensitivity = Some(self.sensitivity(&stage, &u, &goals, "final sensitivity")?);
        }
        *micro = stage.micro(&u);
        let undetermined: Vec<String> = match &sensitivity {
            Some(s) => s
                .params
                .iter()
                .zip(&s.determined)
                .filter(|(_, d)| !**d)
                .map(|(p, _)| p.clone())
                .collect(),
            None => vec![],
        };
        Ok(Some(StageReport {
            stage: kind,
            params: stage
                .params
                .iter()
                .map(|p| (p.kind.field(), p.kind.get(micro)))
                .collect(),
            rounds,
            sensitivity,
            evaluations: self.evaluations - evals0,
            spent_s: self.runner.spent_s() - spent0,
            reached,
            unconstrained: undetermined,
            curves,
        }))
    }

    /// The finite-difference sensitivity at `u` in the cheap tier: the point and one step along each
    /// coordinate (backwards at the upper bound), all in one batch.
    fn sensitivity(
        &mut self,
        stage: &Stage,
        u: &[f64],
        goals: &[f64],
        purpose: &str,
    ) -> Result<Sensitivity, Failure> {
        let mut points = vec![stage.point(u, false, purpose)];
        let steps: Vec<f64> = u
            .iter()
            .map(|&x| {
                if x + FD_STEP <= 1.0 {
                    FD_STEP
                } else {
                    -FD_STEP
                }
            })
            .collect();
        for j in 0..u.len() {
            let mut v = u.to_vec();
            v[j] += steps[j];
            points.push(stage.point(&v, false, purpose));
        }
        let outcomes = self.evaluate(stage, &points)?;
        let base = stage.errors(&outcomes[0], goals);
        let matrix: Vec<Vec<f64>> = (0..stage.targets.len())
            .map(|i| {
                (0..u.len())
                    .map(|j| (stage.errors(&outcomes[j + 1], goals)[i] - base[i]) / steps[j])
                    .collect()
            })
            .collect();
        let (singular_values, determined) = identifiability(&matrix, u.len());
        Ok(Sensitivity {
            params: stage.params.iter().map(|p| p.kind.field()).collect(),
            targets: stage.targets.iter().map(|t| t.kind).collect(),
            matrix,
            singular_values,
            determined,
            at: u.to_vec(),
            errors: base,
        })
    }

    /// Gauss-Newton steps on the one sensitivity matrix (the chord method), from the point it was taken at:
    /// near-linear responses (E on E_c, UCS on the strengths) need one or two. Returns the best point seen,
    /// whether it is inside the margin, and what happened.
    fn chord(
        &mut self,
        stage: &Stage,
        sens: &Sensitivity,
        goals: &[f64],
        bias: &[f64],
    ) -> Result<((Vec<f64>, bool), String), Failure> {
        let mut best = (sens.at.clone(), stage.objective(&sens.errors));
        let mut errors = sens.errors.clone();
        let mut u = sens.at.clone();
        for step in 0..=CHORD_STEPS {
            if stage.within(&errors, EXPLORE_MARGIN) {
                return Ok((
                    (u, true),
                    format!("inside the margin after {step} Gauss-Newton steps"),
                ));
            }
            if step == CHORD_STEPS {
                break;
            }
            let Some(next) = gauss_newton(sens, &u, &errors) else {
                break;
            };
            if next == u {
                break;
            }
            u = next;
            let o = self.evaluate(stage, &[stage.point(&u, false, "Gauss-Newton step")])?;
            let o = o.into_iter().next().unwrap_or_default();
            self.note_history(stage, &o, bias, false);
            errors = stage.errors(&o, goals);
            let f = stage.objective(&errors);
            if f < best.1 {
                best = (u.clone(), f);
            }
        }
        Ok((
            (best.0, false),
            format!("{CHORD_STEPS} Gauss-Newton steps left it outside the margin"),
        ))
    }

    /// BOBYQA from `u` in the cheap tier against `goals`; the best point it evaluated, whatever NLopt's
    /// return says (its roundoff-limited return is a result, and a stop on the budget keeps the best).
    fn nlopt(
        &mut self,
        stage: &Stage,
        u: &[f64],
        goals: &[f64],
        bias: &[f64],
    ) -> Result<(Vec<f64>, String), Failure> {
        let n = u.len();
        let data = Objective {
            search: self,
            stage,
            goals: goals.to_vec(),
            bias: bias.to_vec(),
            best: None,
            evaluations: 0,
            error: None,
            over_budget: false,
            done: false,
        };
        let objective = |x: &[f64], _grad: Option<&mut [f64]>, d: &mut Objective| -> f64 {
            // A panic must not unwind into NLopt's C: it is caught, kept, and the search stopped.
            match catch_unwind(AssertUnwindSafe(|| d.value(x))) {
                Ok(v) => v,
                Err(_) => {
                    d.error = Some(Failure::Run("an evaluation panicked".into()));
                    FAILED
                }
            }
        };
        let mut opt = Nlopt::new(Algorithm::Bobyqa, n, objective, Goal::Minimize, data);
        let settings = [
            opt.set_lower_bounds(&vec![0.0; n]),
            opt.set_upper_bounds(&vec![1.0; n]),
            opt.set_initial_step1(NLOPT_STEP),
            opt.set_xtol_abs1(2e-3),
            opt.set_maxeval(stage.all.max_evaluations as u32),
            // The objective returns 0 once every target is inside its margin, and -1 to stop.
            opt.set_stopval(0.0),
        ];
        if let Some(Err(e)) = settings.into_iter().find(|r| r.is_err()) {
            return Err(Failure::Run(format!("nlopt: {e:?}")));
        }
        let mut x = u.to_vec();
        let status = match opt.optimize(&mut x) {
            Ok((s, _)) => format!("{s:?}"),
            Err((e, _)) => format!("{e:?}"),
        };
        let data = opt.recover_user_data();
        if let Some(e) = data.error {
            return Err(e);
        }
        let status = if data.over_budget {
            "budget spent".to_string()
        } else {
            status
        };
        let best = data.best.map_or(x, |(_, b)| b);
        Ok((
            best,
            format!("BOBYQA: {status} after {} evaluations", data.evaluations),
        ))
    }
}

impl Objective<'_, '_> {
    fn value(&mut self, x: &[f64]) -> f64 {
        // Once done (inside the margin, out of budget, failed), NLopt is only run down: BOBYQA looks at its
        // whole first interpolation set before it heeds the stop value, and those calls must cost nothing.
        if self.done || self.error.is_some() {
            return FAILED;
        }
        if self.search.over_budget() {
            self.over_budget = true;
            self.done = true;
            return -1.0;
        }
        let point = self.stage.point(x, false, "search");
        let outcome = match self.search.evaluate(self.stage, &[point]) {
            Ok(o) => o.into_iter().next().unwrap_or_default(),
            Err(e) => {
                self.error = Some(e);
                return FAILED;
            }
        };
        self.evaluations += 1;
        self.search
            .note_history(self.stage, &outcome, &self.bias, false);
        let errors = self.stage.errors(&outcome, &self.goals);
        let f = self.stage.objective(&errors);
        if self.best.as_ref().is_none_or(|(b, _)| f < *b) {
            self.best = Some((f, x.to_vec()));
        }
        if self.stage.within(&errors, EXPLORE_MARGIN) {
            self.done = true;
            0.0
        } else {
            f
        }
    }
}

/// The full tier's value over the cheap tier's, target by target (1 where either is missing).
fn tier_bias(stage: &Stage, explore: &Outcome, confirm: &Outcome) -> Vec<f64> {
    stage
        .targets
        .iter()
        .map(
            |t| match (explore.values.get(&t.kind), confirm.values.get(&t.kind)) {
                (Some(e), Some(c)) if *e != 0.0 && (c / e).is_finite() && c / e > 0.0 => c / e,
                _ => 1.0,
            },
        )
        .collect()
}

/// Normalised coordinates of a micro set's values of `params`.
fn params_at(params: &[&FreeParam], micro: &MicroParams) -> Vec<f64> {
    params
        .iter()
        .map(|p| p.to_unit(p.kind.get(micro)))
        .collect()
}

fn stage_position(all: &Targets, kind: StageKind) -> String {
    let with: Vec<StageKind> = super::targets::STAGES
        .into_iter()
        .filter(|s| !all.stage_targets(*s).is_empty())
        .collect();
    let at = with.iter().position(|s| *s == kind).map_or(0, |k| k + 1);
    format!("{at}/{}", with.len())
}

fn stage_best_line(stage: &Stage, outcomes: &[Outcome]) -> String {
    let Some(o) = outcomes.first() else {
        return String::new();
    };
    stage
        .targets
        .iter()
        .filter_map(|t| {
            o.values
                .get(&t.kind)
                .map(|v| format!("{} {}", t.kind.key(), t.kind.shown(*v)))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The least-squares step on the sensitivity (rows scaled by each target's tolerance and weight), with the
/// directions the targets do not determine left out and every coordinate's move capped.
fn gauss_newton(s: &Sensitivity, u: &[f64], base: &[f64]) -> Option<Vec<f64>> {
    let (m, n) = (s.targets.len(), u.len());
    if base.iter().any(|e| !e.is_finite()) || s.matrix[..m].iter().flatten().any(|x| !x.is_finite())
    {
        return None;
    }
    let a = Mat::<f64>::from_fn(m, n, |i, j| s.matrix[i][j]);
    let svd = a.thin_svd().ok()?;
    let (uu, sv, vv) = (svd.U(), svd.S().column_vector(), svd.V());
    let smax = (0..sv.nrows()).map(|k| sv[k]).fold(0.0, f64::max);
    let mut step = vec![0.0; n];
    for k in 0..sv.nrows() {
        if sv[k] <= UNDETERMINED_ABS.max(UNDETERMINED_REL * smax) {
            continue;
        }
        let c: f64 = (0..m).map(|i| uu[(i, k)] * -base[i]).sum::<f64>() / sv[k];
        for (j, x) in step.iter_mut().enumerate() {
            *x += c * vv[(j, k)];
        }
    }
    Some(
        u.iter()
            .zip(&step)
            .map(|(x, d)| (x + d.clamp(-MAX_STEP, MAX_STEP)).clamp(0.0, 1.0))
            .collect(),
    )
}

/// Singular values of the sensitivity, and per parameter whether it is determined: its weight in the
/// directions the targets barely see stays under a half.
fn identifiability(matrix: &[Vec<f64>], n: usize) -> (Vec<f64>, Vec<bool>) {
    let m = matrix.len();
    if m == 0 || matrix.iter().flatten().any(|x| !x.is_finite()) {
        return (vec![], vec![false; n]);
    }
    let a = Mat::<f64>::from_fn(m, n, |i, j| matrix[i][j]);
    let Ok(svd) = a.svd() else {
        return (vec![], vec![false; n]);
    };
    let (sv, vv) = (svd.S().column_vector(), svd.V());
    let values: Vec<f64> = (0..sv.nrows()).map(|k| sv[k]).collect();
    let smax = values.iter().copied().fold(0.0, f64::max);
    let weak = |k: usize| {
        values
            .get(k)
            .is_none_or(|&s| s <= UNDETERMINED_ABS.max(UNDETERMINED_REL * smax))
    };
    let determined = (0..n)
        .map(|j| {
            (0..n)
                .filter(|&k| weak(k))
                .map(|k| vv[(j, k)].powi(2))
                .sum::<f64>()
                < 0.5
        })
        .collect();
    (values, determined)
}

/// The relative error of each target at one evaluation (an explore value corrected by its tier's bias), or
/// nothing when a target went unmeasured: a failed test's empty set of errors would read as a perfect point.
fn point_errors(
    targets: &[&Target],
    values: &BTreeMap<TargetKind, f64>,
    bias: &[f64],
    confirm: bool,
) -> Option<BTreeMap<TargetKind, f64>> {
    targets
        .iter()
        .zip(bias)
        .map(|(t, b)| {
            let scale = if confirm { 1.0 } else { *b };
            let v = values.get(&t.kind)?;
            Some((t.kind, (v * scale - t.value) / t.value))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_with_an_unmeasured_target_has_no_errors() {
        let target = |kind, value| Target {
            kind,
            value,
            tolerance: 0.05,
            weight: 1.0,
        };
        let (e, ucs) = (
            target(TargetKind::YoungModulus, 1e9),
            target(TargetKind::Ucs, 5e6),
        );
        let targets = [&e, &ucs];
        let mut values = BTreeMap::from([(TargetKind::YoungModulus, 1.1e9)]);
        assert_eq!(point_errors(&targets, &values, &[1.0, 1.0], true), None);
        assert_eq!(
            point_errors(&targets, &BTreeMap::new(), &[1.0, 1.0], true),
            None
        );
        values.insert(TargetKind::Ucs, 4e6);
        let errors = point_errors(&targets, &values, &[2.0, 1.0], false).unwrap();
        // Explore values are scaled by the tier's bias; confirmed ones are not.
        assert!((errors[&TargetKind::YoungModulus] - 1.2).abs() < 1e-12);
        assert!((errors[&TargetKind::Ucs] + 0.2).abs() < 1e-12);
        let confirmed = point_errors(&targets, &values, &[2.0, 1.0], true).unwrap();
        assert!((confirmed[&TargetKind::YoungModulus] - 0.1).abs() < 1e-12);
    }

    fn sensitivity(matrix: Vec<Vec<f64>>, at: Vec<f64>, errors: Vec<f64>) -> Sensitivity {
        let n = at.len();
        let (singular_values, determined) = identifiability(&matrix, n);
        Sensitivity {
            params: (0..n).map(|j| format!("p{j}")).collect(),
            targets: vec![TargetKind::YoungModulus; matrix.len()],
            matrix,
            singular_values,
            determined,
            at,
            errors,
        }
    }

    #[test]
    fn a_linear_response_is_solved_by_one_gauss_newton_step() {
        // errors(u) = J (u - u*): from u = (0.5, 0.5) the step must land on u* = (0.6, 0.45).
        let j = vec![vec![2.0, 0.5], vec![-0.3, 1.0]];
        let (u, target) = (vec![0.5, 0.5], [0.6, 0.45]);
        let errors: Vec<f64> = j
            .iter()
            .map(|row| row[0] * (u[0] - target[0]) + row[1] * (u[1] - target[1]))
            .collect();
        let s = sensitivity(j, u.clone(), errors.clone());
        let next = gauss_newton(&s, &u, &errors).unwrap();
        for (x, t) in next.iter().zip(target) {
            assert!((x - t).abs() < 1e-12, "{next:?}");
        }
    }

    #[test]
    fn a_step_is_capped_and_kept_inside_the_bounds() {
        let s = sensitivity(vec![vec![1.0]], vec![0.9], vec![-2.0]);
        assert_eq!(gauss_newton(&s, &[0.9], &[-2.0]).unwrap(), vec![1.0]);
        assert_eq!(
            gauss_newton(&s, &[0.5], &[2.0]).unwrap(),
            vec![0.5 - MAX_STEP]
        );
    }

    #[test]
    fn one_target_for_two_parameters_leaves_one_undetermined() {
        // UCS from tensile strength and cohesion: only their combination is seen.
        let (values, determined) = identifiability(&[vec![2.7, 0.6]], 2);
        assert_eq!(values.len(), 1);
        assert_eq!(determined, vec![true, false]);
        // A parameter the outputs barely see is undetermined however many targets there are.
        let (_, determined) = identifiability(&[vec![1.0, 0.0], vec![0.0, 1e-4]], 2);
        assert_eq!(determined, vec![true, false]);
        let (_, determined) = identifiability(&[vec![1.0, 0.2], vec![0.1, 0.8]], 2);
        assert_eq!(determined, vec![true, true]);
    }
}
