//! The joint tests of `calibrate measure` (Mehranpour & Kulatilake 2017, section 5): normal closure and direct
//! shear of a specimen cut by one horizontal joint at mid-height, the joint's parameters taken from the micro
//! file's `[joint]` section. Both are the kernel's ([`rockdem::lab::closure`], [`rockdem::lab::direct_shear`]);
//! this file checks the request before genesis, runs them with a progress line, and keeps what a report needs.

use rockdem::genesis::{Specimen, SpecimenShape};
use rockdem::lab::closure::ClosurePoint;
use rockdem::lab::shear::{Crack, ShearPoint, ShearRun};
use rockdem::lab::{closure, direct_shear, ClosureOptions, ShearOptions, ShearResult};
use rockdem::micro::{JointPlane, MicroParams};
use rockdem::units::Dimension;
use rockdem::{JointParams, JointRule, Space};
use serde::Serialize;

use crate::measure::{parse_positive, parse_stresses, Request, Test, TestOutput, TestRun};
use crate::progress::{describe, describe_shear, ProgressLine};
use crate::report::nominal_mpa;
use crate::Failure;

/// `--joint-rule`: one of the kernel's rules, or both on the same specimen (the paper's figure 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RuleChoice {
    /// PFC's: a contact is a smooth joint when the line between the centres crosses the joint.
    Regular,
    /// Joint Sides Checking: balls marked by their side at installation.
    Jsc,
    /// Shear only: jsc and regular on the same specimen.
    Both,
}

/// A comma list of the shear test's normal stresses ("0.5 MPa,1 MPa,2 MPa" or SI numbers), each positive
/// and none twice: a repeated one would only show up as a failed friction fit after every run.
pub fn parse_normal_stresses(text: &str) -> Result<Vec<f64>, Failure> {
    let stresses = parse_stresses("normal-stress", text, rockdem::error::positive)?;
    for (k, s) in stresses.iter().enumerate() {
        if stresses[..k].contains(s) {
            return Err(Failure::Input(format!(
                "normal-stress: {} is given twice",
                nominal_mpa(*s)
            )));
        }
    }
    Ok(stresses)
}

/// The closure test's one normal stress, the maximum it loads the joint to.
pub fn parse_max_stress(text: &str) -> Result<f64, Failure> {
    if text.contains(',') {
        return Err(Failure::Input(
            "normal-stress: the closure test takes one value, the maximum stress".into(),
        ));
    }
    parse_positive("normal-stress", text, Dimension::Pressure)
}

pub fn parse_shear_displacement(text: &str) -> Result<f64, Failure> {
    parse_positive("shear-displacement", text, Dimension::Length)
}

pub fn parse_shear_velocity(text: &str) -> Result<f64, Failure> {
    parse_positive("shear-velocity", text, Dimension::Velocity)
}

/// A kernel refusal that names the specimen or the joint is the user's input (exit 2), like the kernel's
/// refusal of a cylinder for direct shear; anything else is the run's failure.
fn joint_failure(e: rockdem::Error) -> Failure {
    match e.field() {
        Some(f) if f.starts_with("specimen") || f.starts_with("joint") => {
            Failure::Input(e.to_string())
        }
        _ => Failure::Run(e.to_string()),
    }
}

/// A closure or shear test, checked against the micro file before genesis.
#[derive(Clone, Debug, PartialEq)]
pub struct JointTest {
    test: Test,
    params: JointParams,
    /// The rules to shear under, in the order of the output (the top-level result first).
    rules: Vec<JointRule>,
    closure: ClosureOptions,
    shear: ShearOptions,
    /// The section's B, for comparing the fitted closure law with it.
    b: f64,
}

impl JointTest {
    pub fn new(
        req: &Request,
        micro: &MicroParams,
        shape: SpecimenShape,
        progress: &mut ProgressLine,
    ) -> Result<Self, Failure> {
        let name = req.test.name();
        let section = micro.joint.as_ref().ok_or_else(|| {
            Failure::Input(format!(
                "joint: the micro file has no [joint] section, which the {name} test needs \
                 (kn_min, ks, mu and optionally B; see calib/examples/table2.toml)"
            ))
        })?;
        // 2D makes every shape a rectangle; a 3D cylinder would cost a genesis before the kernel refused it.
        if req.test == Test::Shear && !matches!(shape, SpecimenShape::Prism { .. }) {
            return Err(Failure::Input(
                "specimen.shape: direct shear needs a prism (3D) or rectangle (2D); \
                 the micro file gives a cylinder"
                    .into(),
            ));
        }
        if section.planes != [JointPlane::horizontal()] {
            progress.note(&format!(
                "note: the {name} test cuts the specimen with one horizontal joint at mid-height; \
                 the file's [[joint.planes]] are not used"
            ));
        }
        let rules = match (req.test, req.joint_rule) {
            (Test::Shear, Some(RuleChoice::Both)) => vec![JointRule::Jsc, JointRule::Regular],
            (Test::Shear, Some(RuleChoice::Regular)) => vec![JointRule::Regular],
            (Test::Shear, Some(RuleChoice::Jsc)) => vec![JointRule::Jsc],
            (Test::Shear, None) => vec![section.rule],
            // The kernel's closure test installs its joint with the JSC rule and has no option for it.
            (_, Some(RuleChoice::Regular | RuleChoice::Both)) => {
                return Err(Failure::Input(
                    "joint-rule: the closure test installs its joint with the jsc rule only".into(),
                ))
            }
            (_, _) => {
                if section.rule != JointRule::Jsc {
                    progress.note(
                        "note: the closure test installs its joint with the jsc rule \
                         (the file's joint.rule is regular)",
                    );
                }
                vec![JointRule::Jsc]
            }
        };
        Ok(JointTest {
            test: req.test,
            params: section.params(micro.seed),
            rules,
            closure: req.closure,
            shear: req.shear.clone(),
            b: section.b,
        })
    }

    pub fn run<S: Space>(
        &self,
        specimen: &Specimen<S>,
        progress: &mut ProgressLine,
    ) -> Result<TestRun, Failure> {
        match self.test {
            Test::Shear => self.shear_runs(specimen, progress),
            _ => self.closure_run(specimen, progress),
        }
    }

    fn closure_run<S: Space>(
        &self,
        specimen: &Specimen<S>,
        progress: &mut ProgressLine,
    ) -> Result<TestRun, Failure> {
        let mut phase = "";
        let result = closure(specimen, &self.params, &self.closure, &mut |p| {
            if p.test != phase {
                progress.finish();
                phase = p.test;
            }
            progress.point(p.test, &p, describe);
        })
        .map_err(joint_failure)?;
        progress.finish();
        let (c, l) = (result.contact_fit, result.lab_fit);
        let output = ClosureOutput {
            joint_rule: JointRule::Jsc,
            joint_b_per_m: self.b,
            closure_b_per_m: c.b,
            closure_a_pa: c.a,
            closure_r2: c.r2,
            closure_linear_stiffness_pa_per_m: c.linear_stiffness,
            closure_linear_r2: c.linear_r2,
            lab_closure_b_per_m: l.b,
            lab_closure_a_pa: l.a,
            lab_closure_r2: l.r2,
            lab_closure_linear_stiffness_pa_per_m: l.linear_stiffness,
            lab_closure_linear_r2: l.linear_r2,
            fit_points: c.points,
            fit_from_pa: self.closure.fit_from * self.closure.max_stress,
            max_stress_pa: self.closure.max_stress,
            joint_contacts: result.joint_contacts,
            bond_breaks_tension: result.breaks.tension,
            bond_breaks_shear: result.breaks.shear,
            curve: result.curve,
            intact: result.intact,
        };
        Ok((TestOutput::Closure(output), result.steps))
    }

    fn shear_runs<S: Space>(
        &self,
        specimen: &Specimen<S>,
        progress: &mut ProgressLine,
    ) -> Result<TestRun, Failure> {
        let mut outputs = vec![];
        let mut steps = 0;
        for &rule in &self.rules {
            let options = ShearOptions {
                rule,
                ..self.shear.clone()
            };
            let result = shear_one_rule(specimen, &self.params, &options, progress)?;
            steps += result.steps;
            outputs.push(ShearRuleOutput::from(&result));
        }
        let mut outputs = outputs.into_iter();
        let first = outputs
            .next()
            .ok_or_else(|| Failure::Run("no rule".into()))?;
        let output = ShearOutput {
            result: first,
            regular: outputs.next(),
            shear_displacement_m: self.shear.shear_displacement,
            shear_velocity_m_per_s: self.shear.shear_velocity,
        };
        Ok((TestOutput::Shear(output), steps))
    }
}

fn shear_one_rule<S: Space>(
    specimen: &Specimen<S>,
    params: &JointParams,
    options: &ShearOptions,
    progress: &mut ProgressLine,
) -> Result<ShearResult, Failure> {
    let rule = rule_name(options.rule);
    // As in the triaxial test: each run counts its steps from zero, so a step count that goes down means the
    // next normal stress has started.
    let (mut run, mut last_step) = (0, 0);
    let result = direct_shear(specimen, params, options, &mut |p| {
        if p.step < last_step {
            progress.finish();
            run += 1;
        }
        last_step = p.step;
        let label = options
            .normal_stresses
            .get(run)
            .map_or(format!("shear {rule}"), |&s| {
                format!("shear {rule} {}", nominal_mpa(s))
            });
        progress.point(&label, &p, describe_shear);
    })
    .map_err(joint_failure)?;
    progress.finish();
    Ok(result)
}

pub fn rule_name(rule: JointRule) -> &'static str {
    match rule {
        JointRule::Regular => "regular",
        JointRule::Jsc => "jsc",
    }
}

/// The closure test: the closure law `sigma = A exp(B D)` fitted to the closure read from the joint's contacts
/// and to the lab's (jointed minus intact shortening), with a straight line beside each.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClosureOutput {
    pub joint_rule: JointRule,
    /// The micro file's B, which the contacts' fit should find above kn_min / B.
    pub joint_b_per_m: f64,
    pub closure_b_per_m: f64,
    pub closure_a_pa: f64,
    pub closure_r2: f64,
    pub closure_linear_stiffness_pa_per_m: f64,
    pub closure_linear_r2: f64,
    pub lab_closure_b_per_m: f64,
    pub lab_closure_a_pa: f64,
    pub lab_closure_r2: f64,
    pub lab_closure_linear_stiffness_pa_per_m: f64,
    pub lab_closure_linear_r2: f64,
    /// The fits use the `fit_points` recorded points at or above `fit_from_pa`.
    pub fit_points: usize,
    pub fit_from_pa: f64,
    pub max_stress_pa: f64,
    pub joint_contacts: usize,
    pub bond_breaks_tension: usize,
    pub bond_breaks_shear: usize,
    #[serde(skip)]
    pub curve: Vec<ClosurePoint>,
    /// The intact specimen's (stress, shortening).
    #[serde(skip)]
    pub intact: Vec<(f64, f64)>,
}

/// The shear test: the requested rule's result at the top level; with `--joint-rule both` that is jsc, and
/// the regular rule's result on the same specimen is under `regular`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShearOutput {
    #[serde(flatten)]
    pub result: ShearRuleOutput,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub regular: Option<ShearRuleOutput>,
    pub shear_displacement_m: f64,
    pub shear_velocity_m_per_s: f64,
}

impl ShearOutput {
    /// Every rule's result, the top-level one first.
    pub fn rules(&self) -> impl Iterator<Item = &ShearRuleOutput> {
        std::iter::once(&self.result).chain(&self.regular)
    }
}

/// One rule's shear tests. The single values are the first normal stress's; the fits over the normal stresses
/// (residual and peak strengths) are `None` (null) with one normal stress.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShearRuleOutput {
    pub joint_rule: JointRule,
    pub shear_stiffness_pa_per_m: f64,
    pub peak_shear_pa: f64,
    pub residual_shear_pa: f64,
    pub joint_friction_angle_deg: Option<f64>,
    pub joint_cohesion_pa: Option<f64>,
    pub joint_fit_r2: Option<f64>,
    pub peak_friction_angle_deg: Option<f64>,
    /// From the joint contacts' own residual shear stress, free of the local-damping drag on the walls.
    pub joint_contact_friction_angle_deg: Option<f64>,
    pub bond_breaks_tension: usize,
    pub bond_breaks_shear: usize,
    pub breaks_near_joint: usize,
    pub joint_contacts: usize,
    pub steps: u64,
    pub runs: Vec<ShearRunOutput>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShearRunOutput {
    pub normal_stress_pa: f64,
    /// How far the run sheared: the asked displacement, or `SLIP_MULTIPLE` mu^J sigma_n / k_s^J where that is
    /// longer (see [`rockdem::lab::shear::run_displacement`]).
    pub shear_displacement_m: f64,
    pub shear_stiffness_pa_per_m: f64,
    pub peak_shear_pa: f64,
    pub residual_shear_pa: f64,
    /// The joint contacts' own residual shear stress.
    pub joint_residual_shear_pa: f64,
    /// The initial slope of the joint contacts' own shear stress (see
    /// [`rockdem::lab::shear::ShearRun::joint_shear_stiffness`]).
    pub joint_shear_stiffness_pa_per_m: f64,
    pub bond_breaks_tension: usize,
    pub bond_breaks_shear: usize,
    /// Bond breaks within one largest ball diameter of the joint.
    pub breaks_near_joint: usize,
    pub joint_contacts: usize,
    pub steps: u64,
    #[serde(skip)]
    pub curve: Vec<ShearPoint>,
    #[serde(skip)]
    pub cracks: Vec<Crack>,
    /// Ball centres (x, height above the joint) and radii at the end.
    #[serde(skip)]
    pub balls: Vec<(f64, f64, f64)>,
}

impl From<&ShearRun> for ShearRunOutput {
    fn from(r: &ShearRun) -> Self {
        ShearRunOutput {
            normal_stress_pa: r.normal_stress,
            shear_displacement_m: r.shear_displacement,
            shear_stiffness_pa_per_m: r.shear_stiffness,
            peak_shear_pa: r.peak_shear,
            residual_shear_pa: r.residual_shear,
            joint_residual_shear_pa: r.joint_residual_shear,
            joint_shear_stiffness_pa_per_m: r.joint_shear_stiffness,
            bond_breaks_tension: r.breaks.tension,
            bond_breaks_shear: r.breaks.shear,
            breaks_near_joint: r.breaks_near_joint,
            joint_contacts: r.joint_contacts,
            steps: r.steps,
            curve: r.curve.clone(),
            cracks: r.cracks.clone(),
            balls: r.balls.clone(),
        }
    }
}

impl From<&ShearResult> for ShearRuleOutput {
    fn from(r: &ShearResult) -> Self {
        let runs: Vec<ShearRunOutput> = r.runs.iter().map(ShearRunOutput::from).collect();
        let first = &runs[0];
        ShearRuleOutput {
            joint_rule: r.rule,
            shear_stiffness_pa_per_m: first.shear_stiffness_pa_per_m,
            peak_shear_pa: first.peak_shear_pa,
            residual_shear_pa: first.residual_shear_pa,
            joint_friction_angle_deg: r.friction_angle.map(f64::to_degrees),
            joint_cohesion_pa: r.cohesion,
            joint_fit_r2: r.r2,
            peak_friction_angle_deg: r.peak_friction_angle.map(f64::to_degrees),
            joint_contact_friction_angle_deg: r.joint_friction_angle.map(f64::to_degrees),
            bond_breaks_tension: first.bond_breaks_tension,
            bond_breaks_shear: first.bond_breaks_shear,
            breaks_near_joint: first.breaks_near_joint,
            joint_contacts: first.joint_contacts,
            steps: r.steps,
            runs,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_stresses_read_units_and_refuse_repeats() {
        assert_eq!(
            parse_normal_stresses("0.5 MPa,1 MPa, 2e6").unwrap(),
            vec![0.5e6, 1e6, 2e6]
        );
        assert_eq!(parse_normal_stresses("1 MPa").unwrap(), vec![1e6]);
        for bad in ["1 MPa,1e6", "0 MPa", "1 mm", "1 MPa,,2 MPa", "NaN"] {
            let e = parse_normal_stresses(bad).unwrap_err();
            assert!(
                e.message().contains("normal-stress"),
                "{bad}: {}",
                e.message()
            );
        }
    }

    #[test]
    fn closure_takes_one_stress_and_shear_a_length_and_a_velocity() {
        assert_eq!(parse_max_stress("5 MPa").unwrap(), 5e6);
        assert!(parse_max_stress("1 MPa,2 MPa").is_err());
        assert_eq!(parse_shear_displacement("0.5 mm").unwrap(), 0.5e-3);
        assert!(parse_shear_displacement("0.5 MPa").is_err());
        assert_eq!(parse_shear_velocity("50 mm/s").unwrap(), 0.05);
        assert!(parse_shear_velocity("-1 m/s").is_err());
    }

    #[test]
    fn kernel_refusals_of_the_specimen_or_joint_are_input() {
        let shape = rockdem::Error::invalid("specimen.shape", "needs a prism");
        assert_eq!(joint_failure(shape).exit_code(), 2);
        let run = rockdem::Error::invalid("normal_stress", "the lid reached 0.5 MPa");
        assert_eq!(joint_failure(run).exit_code(), 1);
    }
}
