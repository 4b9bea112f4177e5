//! The targets file of `calibrate --targets`: the macro properties a lab measured (each optional, each with a
//! tolerance and a weight), the micro parameters the search may move (with bounds), the fixed inputs in the
//! micro file's own sections, and the fidelity tiers. Every error names the field, as the micro file's do.
//!
//! ```toml
//! [targets]
//! young_modulus = "1.07 GPa"                     # or { value = "1.07 GPa", tolerance = 0.05, weight = 1 }
//! [free.micro]
//! E_c = { min = "0.2 GPa", max = "10 GPa" }      # optionally start = "1.2 GPa"
//! [micro]                                        # the micro file's sections, less the free keys
//! [joint]
//! [specimen]
//! ```

use std::f64::consts::FRAC_PI_2;

use rockdem::micro::{closest_key, MicroParams, Shape, Specimen};
use rockdem::units::{quantity_from_toml, Dimension};

use crate::measure::DEFAULT_CONFINING;
use crate::Failure;

/// Default tolerance of a target: the relative error the issue asks every Table 1 target to reach.
pub const DEFAULT_TOLERANCE: f64 = 0.05;
const DEFAULT_SCATTER: f64 = 0.25;
/// Low enough that a weak rock (Table 1's 5.57 MPa UCS) does not break beside its joint: see table1.toml.
const DEFAULT_SHEAR_NORMAL: [f64; 3] = [0.2e6, 0.35e6, 0.5e6];
const DEFAULT_EVALUATIONS: usize = 24;
const DEFAULT_SPREAD_SEEDS: usize = 3;

const TOP_KEYS: &[&str] = &[
    "targets",
    "free",
    "micro",
    "joint",
    "specimen",
    "joint_specimen",
    "tests",
    "tiers",
    "calibration",
];
const TARGET_TABLE_KEYS: &[&str] = &["value", "tolerance", "weight"];
const FREE_TABLE_KEYS: &[&str] = &["min", "max", "start"];
const TESTS_KEYS: &[&str] = &["confining", "shear_normal_stresses", "closure_max_stress"];
const TIER_KEYS: &[&str] = &["dim", "scale", "strain_rate"];
const CALIBRATION_KEYS: &[&str] = &[
    "strength_scatter",
    "max_evaluations",
    "spread_seeds",
    "spread_tier",
];

/// Which lab test measures a target; one evaluation runs the tests its stage's targets need.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum TestKind {
    Ucs,
    Brazilian,
    Triaxial,
    Closure,
    Shear,
}

impl TestKind {
    pub fn name(self) -> &'static str {
        match self {
            TestKind::Ucs => "ucs",
            TestKind::Brazilian => "brazilian",
            TestKind::Triaxial => "triaxial",
            TestKind::Closure => "closure",
            TestKind::Shear => "shear",
        }
    }
}

/// The stages, in the order the physics decouples (calibration.md): each moves its own micro parameters
/// against its own targets.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum StageKind {
    IntactStiffness,
    IntactStrength,
    JointNormal,
    JointShear,
}

pub const STAGES: [StageKind; 4] = [
    StageKind::IntactStiffness,
    StageKind::IntactStrength,
    StageKind::JointNormal,
    StageKind::JointShear,
];

impl StageKind {
    pub fn name(self) -> &'static str {
        match self {
            StageKind::IntactStiffness => "intact stiffness",
            StageKind::IntactStrength => "intact strength",
            StageKind::JointNormal => "joint normal",
            StageKind::JointShear => "joint shear",
        }
    }
}

/// A macro property a lab measures.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum TargetKind {
    YoungModulus,
    PoissonRatio,
    Ucs,
    TensileStrength,
    FrictionAngle,
    Cohesion,
    #[serde(rename = "joint_closure_B")]
    JointClosureB,
    #[serde(rename = "joint_closure_A")]
    JointClosureA,
    JointShearStiffness,
    JointFrictionAngle,
}

pub const TARGET_KINDS: [TargetKind; 10] = [
    TargetKind::YoungModulus,
    TargetKind::PoissonRatio,
    TargetKind::Ucs,
    TargetKind::TensileStrength,
    TargetKind::FrictionAngle,
    TargetKind::Cohesion,
    TargetKind::JointClosureB,
    TargetKind::JointClosureA,
    TargetKind::JointShearStiffness,
    TargetKind::JointFrictionAngle,
];

impl TargetKind {
    pub fn key(self) -> &'static str {
        match self {
            TargetKind::YoungModulus => "young_modulus",
            TargetKind::PoissonRatio => "poisson_ratio",
            TargetKind::Ucs => "ucs",
            TargetKind::TensileStrength => "tensile_strength",
            TargetKind::FrictionAngle => "friction_angle",
            TargetKind::Cohesion => "cohesion",
            TargetKind::JointClosureB => "joint_closure_B",
            TargetKind::JointClosureA => "joint_closure_A",
            TargetKind::JointShearStiffness => "joint_shear_stiffness",
            TargetKind::JointFrictionAngle => "joint_friction_angle",
        }
    }

    pub fn dimension(self) -> Dimension {
        match self {
            TargetKind::YoungModulus
            | TargetKind::Ucs
            | TargetKind::TensileStrength
            | TargetKind::Cohesion
            | TargetKind::JointClosureA => Dimension::Pressure,
            TargetKind::PoissonRatio => Dimension::Dimensionless,
            TargetKind::FrictionAngle | TargetKind::JointFrictionAngle => Dimension::Angle,
            TargetKind::JointClosureB => Dimension::InverseLength,
            TargetKind::JointShearStiffness => Dimension::StiffnessPerArea,
        }
    }

    pub fn test(self) -> TestKind {
        match self {
            TargetKind::YoungModulus | TargetKind::PoissonRatio | TargetKind::Ucs => TestKind::Ucs,
            TargetKind::TensileStrength => TestKind::Brazilian,
            TargetKind::FrictionAngle | TargetKind::Cohesion => TestKind::Triaxial,
            TargetKind::JointClosureB | TargetKind::JointClosureA => TestKind::Closure,
            TargetKind::JointShearStiffness | TargetKind::JointFrictionAngle => TestKind::Shear,
        }
    }

    pub fn stage(self) -> StageKind {
        match self {
            TargetKind::YoungModulus | TargetKind::PoissonRatio => StageKind::IntactStiffness,
            TargetKind::Ucs
            | TargetKind::TensileStrength
            | TargetKind::FrictionAngle
            | TargetKind::Cohesion => StageKind::IntactStrength,
            TargetKind::JointClosureB | TargetKind::JointClosureA => StageKind::JointNormal,
            TargetKind::JointShearStiffness | TargetKind::JointFrictionAngle => {
                StageKind::JointShear
            }
        }
    }

    /// The value as a report shows it: MPa, GPa, degrees, 1/mm, GPa/m.
    pub fn shown(self, si: f64) -> String {
        match self {
            TargetKind::YoungModulus => format!("{:.3} GPa", si / 1e9),
            TargetKind::PoissonRatio => format!("{si:.3}"),
            TargetKind::Ucs
            | TargetKind::TensileStrength
            | TargetKind::Cohesion
            | TargetKind::JointClosureA => format!("{:.3} MPa", si / 1e6),
            TargetKind::FrictionAngle | TargetKind::JointFrictionAngle => {
                format!("{:.2} deg", si.to_degrees())
            }
            TargetKind::JointClosureB => format!("{:.2} 1/mm", si / 1e3),
            TargetKind::JointShearStiffness => format!("{:.3} GPa/m", si / 1e9),
        }
    }

    /// A physically meaningful target: moduli and strengths above zero, Poisson's ratio in (0, 0.5), angles
    /// in (0, 90) deg.
    fn check(self, field: &str, value: f64) -> Result<(), Failure> {
        let ok = match self {
            TargetKind::PoissonRatio => value > 0.0 && value < 0.5,
            TargetKind::FrictionAngle | TargetKind::JointFrictionAngle => {
                value > 0.0 && value < FRAC_PI_2
            }
            _ => value > 0.0 && value.is_finite(),
        };
        if ok {
            return Ok(());
        }
        let requirement = match self {
            TargetKind::PoissonRatio => "must lie in (0, 0.5)",
            TargetKind::FrictionAngle | TargetKind::JointFrictionAngle => {
                "must lie in (0 deg, 90 deg)"
            }
            _ => "must be > 0",
        };
        Err(input(format!(
            "{field}: {} {requirement}",
            self.shown(value)
        )))
    }
}

/// A micro parameter the search may move.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum ParamKind {
    ContactModulus,
    ContactStiffnessRatio,
    BondModulus,
    BondStiffnessRatio,
    BondTensile,
    BondCohesion,
    BondFriction,
    JointNormalStiffness,
    JointClosureRate,
    JointShearStiffness,
    JointFriction,
}

const PARAM_KINDS: [ParamKind; 11] = [
    ParamKind::ContactModulus,
    ParamKind::ContactStiffnessRatio,
    ParamKind::BondModulus,
    ParamKind::BondStiffnessRatio,
    ParamKind::BondTensile,
    ParamKind::BondCohesion,
    ParamKind::BondFriction,
    ParamKind::JointNormalStiffness,
    ParamKind::JointClosureRate,
    ParamKind::JointShearStiffness,
    ParamKind::JointFriction,
];

impl ParamKind {
    /// The section of the micro file the parameter lives in.
    pub fn section(self) -> &'static str {
        match self {
            ParamKind::JointNormalStiffness
            | ParamKind::JointClosureRate
            | ParamKind::JointShearStiffness
            | ParamKind::JointFriction => "joint",
            _ => "micro",
        }
    }

    /// Its key in that section, as in the micro file.
    pub fn key(self) -> &'static str {
        match self {
            ParamKind::ContactModulus => "E_c",
            ParamKind::ContactStiffnessRatio => "k_r",
            ParamKind::BondModulus => "Ebar_c",
            ParamKind::BondStiffnessRatio => "kbar_r",
            ParamKind::BondTensile => "tensile_strength_mean",
            ParamKind::BondCohesion => "cohesion_mean",
            ParamKind::BondFriction => "friction_angle",
            ParamKind::JointNormalStiffness => "kn_min",
            ParamKind::JointClosureRate => "B",
            ParamKind::JointShearStiffness => "ks",
            ParamKind::JointFriction => "mu",
        }
    }

    pub fn field(self) -> String {
        format!("{}.{}", self.section(), self.key())
    }

    pub fn dimension(self) -> Dimension {
        match self {
            ParamKind::ContactModulus
            | ParamKind::BondModulus
            | ParamKind::BondTensile
            | ParamKind::BondCohesion => Dimension::Pressure,
            ParamKind::ContactStiffnessRatio
            | ParamKind::BondStiffnessRatio
            | ParamKind::JointFriction => Dimension::Dimensionless,
            ParamKind::BondFriction => Dimension::Angle,
            ParamKind::JointNormalStiffness | ParamKind::JointShearStiffness => {
                Dimension::StiffnessPerArea
            }
            ParamKind::JointClosureRate => Dimension::InverseLength,
        }
    }

    pub fn stage(self) -> StageKind {
        match self {
            ParamKind::ContactModulus
            | ParamKind::ContactStiffnessRatio
            | ParamKind::BondModulus
            | ParamKind::BondStiffnessRatio => StageKind::IntactStiffness,
            ParamKind::BondTensile | ParamKind::BondCohesion | ParamKind::BondFriction => {
                StageKind::IntactStrength
            }
            ParamKind::JointNormalStiffness | ParamKind::JointClosureRate => StageKind::JointNormal,
            ParamKind::JointShearStiffness | ParamKind::JointFriction => StageKind::JointShear,
        }
    }

    /// The value as the report shows it.
    pub fn shown(self, si: f64) -> String {
        match self.dimension() {
            Dimension::Pressure if si >= 1e8 => format!("{:.4} GPa", si / 1e9),
            Dimension::Pressure => format!("{:.4} MPa", si / 1e6),
            Dimension::Angle => format!("{:.2} deg", si.to_degrees()),
            Dimension::StiffnessPerArea => format!("{:.4} GPa/m", si / 1e9),
            Dimension::InverseLength => format!("{:.3} 1/mm", si / 1e3),
            _ => format!("{si:.4}"),
        }
    }

    /// The parameter's value in a micro set (joint parameters are 0 without a joint section; a targets file
    /// that frees them has one).
    pub fn get(self, m: &MicroParams) -> f64 {
        let joint = |f: fn(&rockdem::micro::JointSection) -> f64| m.joint.as_ref().map_or(0.0, f);
        match self {
            ParamKind::ContactModulus => m.e_c,
            ParamKind::ContactStiffnessRatio => m.k_r,
            ParamKind::BondModulus => m.ebar_c,
            ParamKind::BondStiffnessRatio => m.kbar_r,
            ParamKind::BondTensile => m.bond_tensile_mean,
            ParamKind::BondCohesion => m.bond_cohesion_mean,
            ParamKind::BondFriction => m.bond_friction_angle,
            ParamKind::JointNormalStiffness => joint(|j| j.kn_min),
            ParamKind::JointClosureRate => joint(|j| j.b),
            ParamKind::JointShearStiffness => joint(|j| j.ks),
            ParamKind::JointFriction => joint(|j| j.mu),
        }
    }

    /// Sets the parameter and what is tied to it: the bond's modulus and ratio follow the contact's unless
    /// free themselves, a strength's scatter follows its mean.
    pub fn set(self, m: &mut MicroParams, value: f64, ties: &Ties) {
        match self {
            ParamKind::ContactModulus => {
                m.e_c = value;
                if ties.bond_modulus {
                    m.ebar_c = value;
                }
            }
            ParamKind::ContactStiffnessRatio => {
                m.k_r = value;
                if ties.bond_ratio {
                    m.kbar_r = value;
                }
            }
            ParamKind::BondModulus => m.ebar_c = value,
            ParamKind::BondStiffnessRatio => m.kbar_r = value,
            ParamKind::BondTensile => {
                m.bond_tensile_mean = value;
                m.bond_tensile_std = ties.strength_scatter * value;
            }
            ParamKind::BondCohesion => {
                m.bond_cohesion_mean = value;
                m.bond_cohesion_std = ties.strength_scatter * value;
            }
            ParamKind::BondFriction => m.bond_friction_angle = value,
            _ => {
                if let Some(j) = m.joint.as_mut() {
                    match self {
                        ParamKind::JointNormalStiffness => j.kn_min = value,
                        ParamKind::JointClosureRate => j.b = value,
                        ParamKind::JointShearStiffness => j.ks = value,
                        _ => j.mu = value,
                    }
                }
            }
        }
    }
}

/// What follows a free parameter.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Ties {
    /// `Ebar_c` is set with `E_c`.
    pub bond_modulus: bool,
    /// `kbar_r` is set with `k_r`.
    pub bond_ratio: bool,
    /// Standard deviation over mean of a free bond strength.
    pub strength_scatter: f64,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Target {
    pub kind: TargetKind,
    /// SI (angles in rad).
    pub value: f64,
    /// Relative error that counts as reached.
    pub tolerance: f64,
    pub weight: f64,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FreeParam {
    pub kind: ParamKind,
    pub min: f64,
    pub max: f64,
    /// Searched in log coordinates: the bounds span a decade or more.
    pub log: bool,
    /// Where the user asked the search to start; else the scaling relations choose.
    pub start: Option<f64>,
}

impl FreeParam {
    /// Normalised coordinate in [0, 1] of a value.
    pub fn to_unit(&self, value: f64) -> f64 {
        if self.log {
            (value / self.min).ln() / (self.max / self.min).ln()
        } else {
            (value - self.min) / (self.max - self.min)
        }
    }

    pub fn from_unit(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if self.log {
            self.min * (self.max / self.min).powf(u)
        } else {
            self.min + u * (self.max - self.min)
        }
    }
}

/// A fidelity tier: the dimension, a factor on the specimen's size (balls keep theirs) and the loading rate.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Tier {
    pub name: &'static str,
    pub dim: usize,
    pub scale: f64,
    pub strain_rate: f64,
}

/// Two tiers are the same when they run the same tests; the name is only what the report calls them.
impl PartialEq for Tier {
    fn eq(&self, other: &Tier) -> bool {
        self.spec() == other.spec()
    }
}

impl Tier {
    /// What decides a test's result, for the journal's keys.
    pub fn spec(&self) -> (usize, f64, f64) {
        (self.dim, self.scale, self.strain_rate)
    }
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TestSettings {
    pub confining: Vec<f64>,
    pub shear_normal_stresses: Vec<f64>,
    pub closure_max_stress: f64,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Targets {
    pub targets: Vec<Target>,
    pub free: Vec<FreeParam>,
    pub ties: Ties,
    /// The fixed inputs and the start of every free parameter, as one micro set.
    pub base: MicroParams,
    /// The shear test's box specimen (the intact tests and the closure use `base.specimen`).
    pub joint_specimen: Option<Specimen>,
    pub tests: TestSettings,
    /// Explore, then confirm.
    pub explore: Tier,
    pub confirm: Tier,
    /// NLopt evaluations per stage and round.
    pub max_evaluations: usize,
    pub spread_seeds: usize,
    /// Which tier the seed spread runs in.
    pub spread_confirm: bool,
}

impl Targets {
    pub fn target(&self, kind: TargetKind) -> Option<&Target> {
        self.targets.iter().find(|t| t.kind == kind)
    }

    pub fn stage_targets(&self, stage: StageKind) -> Vec<&Target> {
        self.targets
            .iter()
            .filter(|t| t.kind.stage() == stage)
            .collect()
    }

    pub fn stage_params(&self, stage: StageKind) -> Vec<&FreeParam> {
        self.free
            .iter()
            .filter(|p| p.kind.stage() == stage)
            .collect()
    }
}

fn input(message: String) -> Failure {
    Failure::Input(message)
}

fn table<'a>(value: &'a toml::Value, field: &str) -> Result<&'a toml::Table, Failure> {
    value.as_table().ok_or_else(|| {
        input(format!(
            "{field}: expected a table, found {}",
            value.type_str()
        ))
    })
}

fn reject_unknown(t: &toml::Table, section: &str, known: &[&str]) -> Result<(), Failure> {
    for key in t.keys() {
        if !known.contains(&key.as_str()) {
            let field = if section.is_empty() {
                key.clone()
            } else {
                format!("{section}.{key}")
            };
            let hint = closest_key(key, known)
                .map(|k| format!(" (did you mean {k}?)"))
                .unwrap_or_default();
            return Err(input(format!(
                "{field}: unknown key{hint}; known: {}",
                known.join(", ")
            )));
        }
    }
    Ok(())
}

/// A quantity with its unit: a bare number is refused unless dimensionless, since a lab value written "5.57"
/// for a UCS means MPa to its writer and Pa to the parser.
fn quantity(field: &str, value: &toml::Value, dim: Dimension) -> Result<f64, Failure> {
    if dim != Dimension::Dimensionless && !value.is_str() {
        return Err(input(format!(
            "{field}: needs a unit (accepted: {})",
            dim.accepted_units()
        )));
    }
    quantity_from_toml(field, value, dim).map_err(|e| input(e.to_string()))
}

fn number(field: &str, value: &toml::Value) -> Result<f64, Failure> {
    match value {
        toml::Value::Float(f) => Ok(*f),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(input(format!(
            "{field}: expected a number, found {}",
            other.type_str()
        ))),
    }
}

fn fraction_in(field: &str, value: f64, lo_open: f64, hi_open: f64) -> Result<f64, Failure> {
    if value > lo_open && value < hi_open {
        Ok(value)
    } else {
        Err(input(format!(
            "{field}: {value} must lie in ({lo_open}, {hi_open})"
        )))
    }
}

/// Parses and checks a targets file; nothing is run before the whole file is known to be usable.
pub fn parse(text: &str) -> Result<Targets, Failure> {
    let root: toml::Table =
        toml::from_str(text).map_err(|e| input(format!("targets file: {}", e.message().trim())))?;
    reject_unknown(&root, "", TOP_KEYS)?;
    let targets = parse_targets(&root)?;
    let free = parse_free(&root)?;
    let calibration = optional_table(&root, "calibration")?;
    reject_unknown(calibration, "calibration", CALIBRATION_KEYS)?;
    let strength_scatter = match calibration.get("strength_scatter") {
        Some(v) => {
            let s = number("calibration.strength_scatter", v)?;
            fraction_in("calibration.strength_scatter", s, -f64::MIN_POSITIVE, 1.0)?
        }
        None => DEFAULT_SCATTER,
    };
    let frees = |k: ParamKind| free.iter().any(|p| p.kind == k);
    let ties = Ties {
        bond_modulus: !frees(ParamKind::BondModulus) && !has_key(&root, "micro", "Ebar_c"),
        bond_ratio: !frees(ParamKind::BondStiffnessRatio) && !has_key(&root, "micro", "kbar_r"),
        strength_scatter,
    };
    let base = base_micro(&root, &free, &targets, &ties)?;
    let joint_specimen = parse_joint_specimen(&root)?;
    let needs = |t: TestKind| targets.iter().any(|x| x.kind.test() == t);
    if (needs(TestKind::Closure) || needs(TestKind::Shear)) && base.joint.is_none() {
        return Err(input(
            "joint: the joint targets need a [joint] section (its fixed keys, e.g. mu and ks, or \
             their [free.joint] bounds)"
                .into(),
        ));
    }
    if needs(TestKind::Shear) && joint_specimen.is_none() {
        return Err(input(
            "joint_specimen: the joint shear targets need a [joint_specimen] box (shape = \"prism\", \
             width, depth, height)"
                .into(),
        ));
    }
    let max_evaluations = match calibration.get("max_evaluations") {
        Some(v) => positive_count("calibration.max_evaluations", v)?,
        None => DEFAULT_EVALUATIONS,
    };
    let spread_seeds = match calibration.get("spread_seeds") {
        Some(v) => positive_count("calibration.spread_seeds", v)?,
        None => DEFAULT_SPREAD_SEEDS,
    };
    let spread_confirm = match calibration.get("spread_tier").map(|v| v.as_str()) {
        None | Some(Some("explore")) => false,
        Some(Some("confirm")) => true,
        Some(_) => {
            return Err(input(
                "calibration.spread_tier: must be \"explore\" or \"confirm\"".into(),
            ))
        }
    };
    let (explore, confirm) = parse_tiers(&root)?;
    Ok(Targets {
        targets,
        free,
        ties,
        base,
        joint_specimen,
        tests: parse_tests(&root)?,
        explore,
        confirm,
        max_evaluations,
        spread_seeds,
        spread_confirm,
    })
}

fn positive_count(field: &str, v: &toml::Value) -> Result<usize, Failure> {
    match v.as_integer() {
        Some(i) if i >= 1 => Ok(i as usize),
        _ => Err(input(format!("{field}: must be an integer >= 1"))),
    }
}

fn optional_table<'a>(root: &'a toml::Table, name: &str) -> Result<&'a toml::Table, Failure> {
    static EMPTY: std::sync::OnceLock<toml::Table> = std::sync::OnceLock::new();
    match root.get(name) {
        Some(v) => table(v, name),
        None => Ok(EMPTY.get_or_init(toml::Table::new)),
    }
}

fn has_key(root: &toml::Table, section: &str, key: &str) -> bool {
    root.get(section)
        .and_then(|s| s.as_table())
        .is_some_and(|t| t.contains_key(key))
}

fn parse_targets(root: &toml::Table) -> Result<Vec<Target>, Failure> {
    let section = root
        .get("targets")
        .ok_or_else(|| input("targets: the file needs a [targets] table".into()))?;
    let section = table(section, "targets")?;
    let keys: Vec<&str> = TARGET_KINDS.iter().map(|k| k.key()).collect();
    reject_unknown(section, "targets", &keys)?;
    let mut targets = vec![];
    for kind in TARGET_KINDS {
        let Some(value) = section.get(kind.key()) else {
            continue;
        };
        let field = format!("targets.{}", kind.key());
        let (value, tolerance, weight) = match value {
            toml::Value::Table(t) => {
                reject_unknown(t, &field, TARGET_TABLE_KEYS)?;
                let v = t
                    .get("value")
                    .ok_or_else(|| input(format!("{field}.value: missing")))?;
                let tol = match t.get("tolerance") {
                    Some(x) => fraction_in(
                        &format!("{field}.tolerance"),
                        number(&format!("{field}.tolerance"), x)?,
                        0.0,
                        1.0,
                    )?,
                    None => DEFAULT_TOLERANCE,
                };
                let w = match t.get("weight") {
                    Some(x) => {
                        let w = number(&format!("{field}.weight"), x)?;
                        fraction_in(&format!("{field}.weight"), w, 0.0, f64::INFINITY)?
                    }
                    None => 1.0,
                };
                (
                    quantity(&format!("{field}.value"), v, kind.dimension())?,
                    tol,
                    w,
                )
            }
            other => (
                quantity(&field, other, kind.dimension())?,
                DEFAULT_TOLERANCE,
                1.0,
            ),
        };
        kind.check(&field, value)?;
        targets.push(Target {
            kind,
            value,
            tolerance,
            weight,
        });
    }
    if targets.is_empty() {
        return Err(input("targets: no target given".into()));
    }
    Ok(targets)
}

fn parse_free(root: &toml::Table) -> Result<Vec<FreeParam>, Failure> {
    let free = optional_table(root, "free")?;
    reject_unknown(free, "free", &["micro", "joint"])?;
    let mut params = vec![];
    for (section, value) in free {
        let section_table = table(value, &format!("free.{section}"))?;
        let known: Vec<&str> = PARAM_KINDS
            .iter()
            .filter(|k| k.section() == section)
            .map(|k| k.key())
            .collect();
        reject_unknown(section_table, &format!("free.{section}"), &known)?;
        for kind in PARAM_KINDS.iter().filter(|k| k.section() == section) {
            let Some(spec) = section_table.get(kind.key()) else {
                continue;
            };
            if has_key(root, section, kind.key()) {
                return Err(input(format!(
                    "{}: is free ([free.{section}]); give its start there as start = ..., not a fixed \
                     value in [{section}]",
                    kind.field()
                )));
            }
            params.push(parse_bounds(*kind, spec)?);
        }
    }
    params.sort_by_key(|p| p.kind);
    Ok(params)
}

fn parse_bounds(kind: ParamKind, spec: &toml::Value) -> Result<FreeParam, Failure> {
    let field = format!("free.{}", kind.field());
    let t = table(spec, &field)?;
    reject_unknown(t, &field, FREE_TABLE_KEYS)?;
    let get = |key: &str| -> Result<Option<f64>, Failure> {
        t.get(key)
            .map(|v| quantity(&format!("{field}.{key}"), v, kind.dimension()))
            .transpose()
    };
    let min = get("min")?.ok_or_else(|| input(format!("{field}.min: missing")))?;
    let max = get("max")?.ok_or_else(|| input(format!("{field}.max: missing")))?;
    let start = get("start")?;
    if !(min >= 0.0 && max > min && max.is_finite()) {
        return Err(input(format!(
            "{field}: the bounds must satisfy 0 <= min < max (min {}, max {})",
            kind.shown(min),
            kind.shown(max)
        )));
    }
    if kind == ParamKind::BondFriction && max >= FRAC_PI_2 {
        return Err(input(format!("{field}.max: must be below 90 deg")));
    }
    if let Some(s) = start {
        if !(min..=max).contains(&s) {
            return Err(input(format!(
                "{field}.start: {} lies outside the bounds [{}, {}]",
                kind.shown(s),
                kind.shown(min),
                kind.shown(max)
            )));
        }
    }
    Ok(FreeParam {
        kind,
        min,
        max,
        log: min > 0.0 && max / min >= 10.0,
        start,
    })
}

/// The start of a free parameter from the targets by the scaling relations of calibration.md (the user's
/// start wins; a relation's value outside the bounds is clamped into them).
fn scaling_start(p: &FreeParam, targets: &[Target]) -> f64 {
    if let Some(s) = p.start {
        return s;
    }
    let t = |k: TargetKind| targets.iter().find(|x| x.kind == k).map(|x| x.value);
    let relation = match p.kind {
        // E close to proportional to E_c, near one with lambda 1.
        ParamKind::ContactModulus | ParamKind::BondModulus => t(TargetKind::YoungModulus),
        // UCS close to the bond strengths (Table 2: 3.9 MPa bonds, about 4 MPa UCS).
        ParamKind::BondTensile | ParamKind::BondCohesion => t(TargetKind::Ucs)
            .or(t(TargetKind::TensileStrength).map(|s| 2.0 * s))
            .or(t(TargetKind::Cohesion).map(|c| 2.0 * c)),
        // The fitted B follows B^J, and A B is where the stiffening law meets the minimum stiffness.
        ParamKind::JointClosureRate => t(TargetKind::JointClosureB),
        ParamKind::JointNormalStiffness => t(TargetKind::JointClosureA)
            .zip(t(TargetKind::JointClosureB))
            .map(|(a, b)| a * b),
        ParamKind::JointShearStiffness => t(TargetKind::JointShearStiffness),
        // A planar smooth joint's friction angle is close to atan(mu^J).
        ParamKind::JointFriction => t(TargetKind::JointFrictionAngle).map(f64::tan),
        ParamKind::ContactStiffnessRatio | ParamKind::BondStiffnessRatio => Some(2.5),
        ParamKind::BondFriction => None,
    };
    match relation {
        Some(v) => v.clamp(p.min, p.max),
        None => p.from_unit(0.5),
    }
}

/// The micro set the search starts from: the file's fixed sections with every free parameter at its start
/// and the tied ones after it, checked by the micro file's own gate.
fn base_micro(
    root: &toml::Table,
    free: &[FreeParam],
    targets: &[Target],
    ties: &Ties,
) -> Result<MicroParams, Failure> {
    let mut micro_root = toml::Table::new();
    for name in ["micro", "joint", "specimen"] {
        if let Some(v) = root.get(name) {
            micro_root.insert(name.to_string(), v.clone());
        }
    }
    let section = |r: &mut toml::Table, name: &str| -> Result<toml::Table, Failure> {
        match r.remove(name) {
            Some(toml::Value::Table(t)) => Ok(t),
            Some(other) => Err(input(format!(
                "{name}: expected a table, found {}",
                other.type_str()
            ))),
            None => Ok(toml::Table::new()),
        }
    };
    let mut micro = section(&mut micro_root, "micro")?;
    let joint_given =
        micro_root.contains_key("joint") || free.iter().any(|p| p.kind.section() == "joint");
    let mut joint = section(&mut micro_root, "joint")?;
    // Provisional values so the gate can parse; the real ones are set in code below, exactly.
    let placeholder = |p: &FreeParam| -> toml::Value {
        match p.kind.dimension() {
            Dimension::Angle => toml::Value::String(format!("{} rad", p.min)),
            _ => toml::Value::Float(p.max),
        }
    };
    for p in free {
        let t = if p.kind.section() == "joint" {
            &mut joint
        } else {
            &mut micro
        };
        t.insert(p.kind.key().to_string(), placeholder(p));
    }
    for (tied, key, from) in [
        (ties.bond_modulus, "Ebar_c", "E_c"),
        (ties.bond_ratio, "kbar_r", "k_r"),
    ] {
        if tied {
            if let Some(v) = micro.get(from).cloned() {
                micro.insert(key.to_string(), v);
            }
        }
    }
    for (mean, std) in [
        ("tensile_strength_mean", "tensile_strength_std"),
        ("cohesion_mean", "cohesion_std"),
    ] {
        let free_mean = free
            .iter()
            .any(|p| p.kind.section() == "micro" && p.kind.key() == mean);
        if free_mean {
            if micro.contains_key(std) {
                return Err(input(format!(
                    "micro.{std}: follows the free {mean} as calibration.strength_scatter times it; \
                     remove it"
                )));
            }
            micro.insert(std.to_string(), toml::Value::Float(0.0));
        }
    }
    micro_root.insert("micro".into(), toml::Value::Table(micro));
    if joint_given {
        micro_root.insert("joint".into(), toml::Value::Table(joint));
    }
    let text = toml::to_string(&micro_root)
        .map_err(|e| Failure::Run(format!("targets: cannot rebuild the micro set: {e}")))?;
    let mut base = MicroParams::from_toml_str(&text).map_err(|e| input(e.to_string()))?;
    for p in free {
        p.kind.set(&mut base, scaling_start(p, targets), ties);
    }
    // One packing for every contact modulus the search tries: made at the start's, given each one tried.
    // Genesis at each modulus would make a new packing each time, and the response to E_c would carry the
    // scatter of packings (some 10% on a 2D specimen) instead of following E_c smoothly.
    if base.genesis_modulus.is_none() && free.iter().any(|p| p.kind == ParamKind::ContactModulus) {
        base.genesis_modulus = Some(base.e_c);
    }
    base.validate().map_err(|e| input(e.to_string()))?;
    Ok(base)
}

fn parse_joint_specimen(root: &toml::Table) -> Result<Option<Specimen>, Failure> {
    let Some(value) = root.get("joint_specimen") else {
        return Ok(None);
    };
    let t = table(value, "joint_specimen")?;
    reject_unknown(t, "joint_specimen", &["shape", "width", "depth", "height"])?;
    let shape =
        match t.get("shape").and_then(|s| s.as_str()) {
            Some("prism") => Shape::Prism,
            Some("rectangle") => Shape::Rectangle,
            _ => return Err(input(
                "joint_specimen.shape: must be \"prism\" (3D) or \"rectangle\" (2D): the shear box"
                    .into(),
            )),
        };
    let length = |key: &str| -> Result<Option<f64>, Failure> {
        t.get(key)
            .map(|v| {
                let x = quantity(&format!("joint_specimen.{key}"), v, Dimension::Length)?;
                fraction_in(&format!("joint_specimen.{key}"), x, 0.0, f64::INFINITY)
            })
            .transpose()
    };
    let need = |key: &str| -> Result<f64, Failure> {
        length(key)?.ok_or_else(|| input(format!("joint_specimen.{key}: missing")))
    };
    Ok(Some(Specimen {
        shape,
        diameter: None,
        width: Some(need("width")?),
        depth: length("depth")?,
        height: need("height")?,
    }))
}

fn parse_tests(root: &toml::Table) -> Result<TestSettings, Failure> {
    let t = optional_table(root, "tests")?;
    reject_unknown(t, "tests", TESTS_KEYS)?;
    let stresses = |key: &str, default: &[f64]| -> Result<Vec<f64>, Failure> {
        let field = format!("tests.{key}");
        match t.get(key) {
            Some(toml::Value::String(s)) => {
                crate::measure::parse_stresses(&field, s, rockdem::error::positive)
            }
            Some(other) => Err(input(format!(
                "{field}: expected a string such as \"0.5 MPa, 1 MPa, 2 MPa\", found {}",
                other.type_str()
            ))),
            None => Ok(default.to_vec()),
        }
    };
    let confining = stresses("confining", &DEFAULT_CONFINING)?;
    let shear_normal_stresses = stresses("shear_normal_stresses", &DEFAULT_SHEAR_NORMAL)?;
    for (field, list) in [
        ("tests.confining", &confining),
        ("tests.shear_normal_stresses", &shear_normal_stresses),
    ] {
        rockdem::lab::check_fit_stresses(field, list).map_err(|e| input(e.to_string()))?;
    }
    let closure_max_stress = match t.get("closure_max_stress") {
        Some(v) => {
            let s = quantity("tests.closure_max_stress", v, Dimension::Pressure)?;
            fraction_in("tests.closure_max_stress", s, 0.0, f64::INFINITY)?
        }
        None => rockdem::lab::ClosureOptions::default().max_stress,
    };
    Ok(TestSettings {
        confining,
        shear_normal_stresses,
        closure_max_stress,
    })
}

fn parse_tiers(root: &toml::Table) -> Result<(Tier, Tier), Failure> {
    let tiers = optional_table(root, "tiers")?;
    reject_unknown(tiers, "tiers", &["explore", "confirm"])?;
    let rate = rockdem::lab::LoadingOptions::default().strain_rate;
    let tier = |name: &'static str, dim: usize| -> Result<Tier, Failure> {
        let mut tier = Tier {
            name,
            dim,
            scale: 1.0,
            strain_rate: rate,
        };
        let Some(v) = tiers.get(name) else {
            return Ok(tier);
        };
        let field = format!("tiers.{name}");
        let t = table(v, &field)?;
        reject_unknown(t, &field, TIER_KEYS)?;
        if let Some(d) = t.get("dim") {
            tier.dim = match d.as_integer() {
                Some(2) => 2,
                Some(3) => 3,
                _ => return Err(input(format!("{field}.dim: must be 2 or 3"))),
            };
        }
        if let Some(s) = t.get("scale") {
            let s = number(&format!("{field}.scale"), s)?;
            tier.scale = fraction_in(&format!("{field}.scale"), s, 0.0, 10.0)?;
        }
        if let Some(r) = t.get("strain_rate") {
            let r = quantity(&format!("{field}.strain_rate"), r, Dimension::StrainRate)?;
            tier.strain_rate = fraction_in(&format!("{field}.strain_rate"), r, 0.0, f64::INFINITY)?;
        }
        Ok(tier)
    };
    Ok((tier("explore", 2)?, tier("confirm", 3)?))
}
