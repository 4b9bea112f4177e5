//! Direct shear under constant normal stress (physics.md, "Virtual laboratory tests"): the specimen is cut by a
//! horizontal joint at mid-height and held in a shear box of walls, a lower box (bottom platen and two side
//! walls) that stays, an upper box (lid and two side walls) that moves along x at a constant velocity while the
//! lid's servo holds the normal stress. Shear stress (the upper box's force along x over the nominal joint area)
//! and the lid's normal displacement are recorded against the shear displacement; at several normal stresses
//! the residual strengths give the joint friction angle by least squares.

use std::time::Instant;

use super::{count_breaks, BreakCounts, Progress};
use crate::contact::linear::LinearParams;
use crate::contact::parallel_bond::BreakMode;
use crate::contact::smooth_joint::JointParams;
use crate::error::{non_negative, positive, Error, Result};
use crate::fit::linear_fit;
use crate::genesis::{Specimen, SpecimenShape};
use crate::joint::{Joint, JointRule};
use crate::space::{unit, Space, Vector};
use crate::wall::Wall;
use crate::world::World;

#[derive(Clone, Debug, PartialEq)]
pub struct ShearOptions {
    /// Normal stresses, one test each; three or more give the friction angle.
    pub normal_stresses: Vec<f64>,
    /// Shear displacement at which a test stops [m], at least: see `slip_multiple`.
    pub shear_displacement: f64,
    /// Velocity of the upper box [m/s].
    pub shear_velocity: f64,
    /// Steps between two recorded points.
    pub record_every: u64,
    pub rule: JointRule,
    /// Height of the joint (and of the split between the box halves) above the specimen's mid-height [m]:
    /// an asymmetric test.
    pub joint_offset: f64,
    /// Each run shears at least this many times `mu^J sigma_n / k_s^J` (see [`SLIP_MULTIPLE`], the default;
    /// 0 stops at `shear_displacement`).
    pub slip_multiple: f64,
    /// Density scaling, as [`super::LoadingOptions::density_scaling`]; `None` by default: the shear box drags
    /// its scaled upper half harder, and on 2D 40 x 20 mm boxes (seeds 1-6, joint off centre) the walls read
    /// 0.586 MPa past D_min at mu sigma = 0.5 MPa where the true inertia reads 0.541 (the joint's own 0.498
    /// against 0.482).
    pub density_scaling: Option<f64>,
}

impl Default for ShearOptions {
    fn default() -> Self {
        ShearOptions {
            normal_stresses: vec![1e6],
            shear_displacement: 3e-3,
            shear_velocity: 0.1,
            record_every: 100,
            rule: JointRule::Jsc,
            joint_offset: 0.0,
            slip_multiple: SLIP_MULTIPLE,
            density_scaling: None,
        }
    }
}

impl ShearOptions {
    pub fn validate(&self) -> Result<()> {
        if self.normal_stresses.is_empty() {
            return Err(Error::invalid(
                "normal_stress",
                "give at least one normal stress",
            ));
        }
        for &s in &self.normal_stresses {
            positive("normal_stress", s)?;
        }
        positive("shear_displacement", self.shear_displacement)?;
        positive("shear_velocity", self.shear_velocity)?;
        positive("record_every", self.record_every as f64)?;
        crate::error::finite("joint_offset", self.joint_offset)?;
        non_negative("slip_multiple", self.slip_multiple)?;
        super::check_density_scaling("density_scaling", self.density_scaling)
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShearPoint {
    pub step: u64,
    pub shear_displacement: f64,
    pub shear_stress: f64,
    /// The lid's rise since shearing began (dilation positive).
    pub normal_displacement: f64,
    /// The normal stress the lid carries.
    pub normal_stress: f64,
    /// The joint's own stresses: its contacts' forces on the upper side, over the nominal area (the shear
    /// stress as resistance to the upper box's motion).
    pub joint_normal_stress: f64,
    pub joint_shear_stress: f64,
}

/// One bond failure, where and how, for a picture of the cracks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crack {
    /// Position in the shear plane (x, and height above the joint).
    pub x: f64,
    pub height: f64,
    pub mode: BreakMode,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ShearRun {
    pub normal_stress: f64,
    /// How far the run sheared: see [`run_displacement`].
    pub shear_displacement: f64,
    pub curve: Vec<ShearPoint>,
    /// Initial slope of shear stress against shear displacement (secant to half the peak) [Pa/m].
    pub shear_stiffness: f64,
    /// The same slope of the joint's own shear stress. The walls' starts with the wave the box sends through
    /// its half as it sets off (about density x wave speed x box speed, 0.08 MPa in the 3D Table 1 box at
    /// 0.1 m/s), which at a low normal stress passes half the peak before the joint is loaded at all (a
    /// secant of 33 GPa/m for k_s^J = 0.59 GPa/m at 0.2 MPa); the joint's own stress rises from zero.
    pub joint_shear_stiffness: f64,
    pub peak_shear: f64,
    /// Mean shear stress over the last fifth of the shear displacement.
    pub residual_shear: f64,
    /// The same mean of the joint's own shear stress. The walls' measure also carries the drag of local
    /// damping on the moving upper half (it damps absolute, not relative, velocity) and so reads higher the
    /// faster the box moves; the joint's own does not.
    pub joint_residual_shear: f64,
    pub breaks: BreakCounts,
    /// Bond breaks within one largest ball diameter of the joint.
    pub breaks_near_joint: usize,
    pub cracks: Vec<Crack>,
    /// Ball centres (x, height above the joint) and radii at the end, for pictures.
    pub balls: Vec<(f64, f64, f64)>,
    pub joint_contacts: usize,
    pub steps: u64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ShearResult {
    pub runs: Vec<ShearRun>,
    /// From the residual strengths against the normal stress (`None` for a single normal stress).
    pub friction_angle: Option<f64>,
    pub cohesion: Option<f64>,
    pub r2: Option<f64>,
    /// From the peak strengths.
    pub peak_friction_angle: Option<f64>,
    /// From the joint's own residual shear stresses against the normal stress.
    pub joint_friction_angle: Option<f64>,
    pub area: f64,
    pub rule: JointRule,
    pub balls: usize,
    pub steps: u64,
    pub wall_s: f64,
}

/// By default a run shears at least this many times `mu^J sigma_n / k_s^J`, the displacement at which a
/// joint's contact at the nominal normal stress and the joint's own shear stiffness starts to slide, so that
/// the last fifth the residual is the mean of lies past the elastic rise. The joint's measured shear stiffness is lower than
/// k_s^J (its contacts do not cover its area): 0.5-0.7 GPa/m from k_s^J = 0.78 GPa/m in 3D, as little as 0.3
/// in 2D, and a 3 mm test at 3 MPa ended still rising (residual 0.37 sigma_n for mu^J = 0.51).
pub const SLIP_MULTIPLE: f64 = 4.0;

/// How far a run at `normal_stress` shears: the asked displacement, or `slip_multiple` times the slip
/// displacement of the joint's contacts where that is longer.
pub fn run_displacement(joint: &JointParams, normal_stress: f64, options: &ShearOptions) -> f64 {
    let slip = joint.friction * normal_stress / joint.shear_stiffness;
    options.shear_displacement.max(options.slip_multiple * slip)
}

/// The normal stress counts as reached when within this fraction, and the lid gets this many steps for it.
const CONSOLIDATION_TOLERANCE: f64 = 0.01;
const MAX_CONSOLIDATION_STEPS: u64 = 60_000;
/// The box reaches full speed after this many times a wave takes to cross the specimen's height.
const RAMP_CROSSINGS: f64 = 4.0;

/// Runs the test on copies of the specimen, one per normal stress, with the joint `joint` at mid-height.
pub fn direct_shear<S: Space>(
    specimen: &Specimen<S>,
    joint: &JointParams,
    options: &ShearOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<ShearResult> {
    let clock = Instant::now();
    options.validate()?;
    joint.validate("joint")?;
    let runs = options
        .normal_stresses
        .iter()
        .map(|&s| shear_run(specimen, joint, s, options, progress))
        .collect::<Result<Vec<_>>>()?;
    let sigma: Vec<f64> = runs.iter().map(|r| r.normal_stress).collect();
    let fit = |tau: Vec<f64>| {
        (sigma.len() >= 2)
            .then(|| linear_fit("normal stress", &sigma, "shear strength", &tau))
            .transpose()
    };
    let residual = fit(runs.iter().map(|r| r.residual_shear).collect())?;
    let peak = fit(runs.iter().map(|r| r.peak_shear).collect())?;
    let own = fit(runs.iter().map(|r| r.joint_residual_shear).collect())?;
    Ok(ShearResult {
        friction_angle: residual.map(|l| l.slope.atan()),
        cohesion: residual.map(|l| l.intercept),
        r2: residual.map(|l| l.r2),
        peak_friction_angle: peak.map(|l| l.slope.atan()),
        joint_friction_angle: own.map(|l| l.slope.atan()),
        area: joint_area::<S>(specimen.shape)?,
        rule: options.rule,
        balls: specimen.world.balls().len(),
        steps: runs.iter().map(|r| r.steps).sum(),
        runs,
        wall_s: clock.elapsed().as_secs_f64(),
    })
}

/// The nominal joint area: length times depth (2D: per unit thickness).
fn joint_area<S: Space>(shape: SpecimenShape) -> Result<f64> {
    match shape {
        SpecimenShape::Prism { width, depth, .. } => {
            Ok(width * if S::DIM == 3 { depth } else { 1.0 })
        }
        _ => Err(Error::invalid(
            "specimen.shape",
            "direct shear needs a prism (3D) or rectangle (2D)",
        )),
    }
}

/// The balls' bounding box, surfaces included.
fn bounds<S: Space>(world: &World<S>) -> (S::V, S::V) {
    let b = world.balls();
    let lo = S::V::from_fn(|k| {
        (0..b.len())
            .map(|i| b.position[i].get(k) - b.radius[i])
            .fold(f64::INFINITY, f64::min)
    });
    let hi = S::V::from_fn(|k| {
        (0..b.len())
            .map(|i| b.position[i].get(k) + b.radius[i])
            .fold(f64::NEG_INFINITY, f64::max)
    });
    (lo, hi)
}

/// The walls of the box, by role.
struct ShearBox {
    lid: usize,
    upper: [usize; 2],
}

impl ShearBox {
    /// A lower and an upper box around the specimen, split at the joint's height `mid` with a gap of `gap`
    /// between their side walls. Side walls are frictionless; platen and lid grip with the balls' friction.
    fn add<S: Space>(world: &mut World<S>, mid: f64, gap: f64, lid_friction: f64) -> Result<Self> {
        let (lo, hi) = bounds(world);
        let axis = S::DIM - 1;
        let (x, z) = (unit::<S::V>(0), unit::<S::V>(axis));
        let smooth = LinearParams {
            friction: 0.0,
            ..world.settings().linear
        };
        let grip = LinearParams {
            friction: lid_friction,
            ..smooth
        };
        let (size, centre) = (hi - lo, (hi + lo) * 0.5);
        let pad = 0.1 * size.get(axis);
        world.add_wall(Wall::new(lo, z, grip)?);
        let lid = world.add_wall(Wall::new(hi, -z, grip)?);
        // Side walls: each half's height; across the depth (3D) the whole specimen and more.
        let mut side = |from: f64, to: f64, at: S::V, normal: S::V| -> Result<usize> {
            let half = S::V::from_fn(|k| {
                if k == axis {
                    0.5 * (to - from)
                } else {
                    size.get(k)
                }
            });
            let point = at + z * (0.5 * (from + to) - at.get(axis));
            Ok(world.add_wall(Wall::new(point, normal, smooth)?.with_box(half)?))
        };
        let (left, right) = (
            centre - x * (0.5 * size.get(0)),
            centre + x * (0.5 * size.get(0)),
        );
        let (bottom, top) = (lo.get(axis) - pad, hi.get(axis) + pad);
        side(bottom, mid - 0.5 * gap, left, x)?;
        side(bottom, mid - 0.5 * gap, right, -x)?;
        let upper = [
            side(mid + 0.5 * gap, top, left, x)?,
            side(mid + 0.5 * gap, top, right, -x)?,
        ];
        if S::DIM == 3 {
            let y = unit::<S::V>(1);
            world.add_wall(Wall::new(lo, y, smooth)?);
            world.add_wall(Wall::new(hi, -y, smooth)?);
        }
        Ok(ShearBox { lid, upper })
    }

    /// The force along x the upper box puts on the specimen.
    fn shear_force<S: Space>(&self, world: &World<S>) -> f64 {
        let w = world.walls();
        -[self.lid, self.upper[0], self.upper[1]]
            .iter()
            .map(|&k| w[k].force.get(0))
            .sum::<f64>()
    }
}

fn shear_run<S: Space>(
    specimen: &Specimen<S>,
    joint: &JointParams,
    normal_stress: f64,
    options: &ShearOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<ShearRun> {
    let mut world = specimen.world.clone();
    let area = joint_area::<S>(specimen.shape)?;
    let axis = S::DIM - 1;
    let z = unit::<S::V>(axis);
    let (lo, hi) = bounds(&world);
    let mid = 0.5 * (lo.get(axis) + hi.get(axis)) + options.joint_offset;
    if (mid - lo.get(axis)).min(hi.get(axis) - mid) < 0.1 * (hi.get(axis) - lo.get(axis)) {
        return Err(Error::invalid(
            "joint_offset",
            "puts the joint within a tenth of the specimen's height from its top or bottom",
        ));
    }
    let b = world.balls();
    let max_diameter = 2.0 * b.radius.iter().copied().fold(0.0, f64::max);
    let mean_diameter = 2.0 * b.radius.iter().sum::<f64>() / b.len().max(1) as f64;
    world.set_joint_rule(options.rule)?;
    let point = (lo + hi) * 0.5 + z * options.joint_offset;
    world.add_joint(Joint::new(point, z, None, *joint)?)?;
    let joint_contacts = world.joint_contact_count();
    let friction = world.settings().linear.friction;
    let shear_box = ShearBox::add(&mut world, mid, mean_diameter, friction)?;
    let (start, breaks_before) = (world.steps(), world.breaks().len());
    let speed = 20.0 * options.shear_velocity;
    world.scale_density_to_quantile(options.density_scaling)?;
    consolidate(&mut world, shear_box.lid, normal_stress, area, speed)?;

    let (t0, lid0) = (world.time(), world.walls()[shear_box.lid].point.get(axis));
    let x0 = world.walls()[shear_box.upper[0]].point.get(0);
    let ramp = RAMP_CROSSINGS * super::wave_crossing_time(&world, hi.get(axis) - lo.get(axis));
    let shear_start = world.steps();
    let total = run_displacement(joint, normal_stress, options);
    let mut curve = vec![];
    let mut peak: f64 = 0.0;
    loop {
        // The box starts gently: full speed after a few wave crossings, or it hits the specimen like a blow.
        let ramped = ((world.time() - t0) / ramp)
            .clamp(0.0, 1.0)
            .max(super::RAMP_START);
        let velocity = unit::<S::V>(0) * (ramped * options.shear_velocity);
        for &k in &shear_box.upper {
            world.set_wall_velocity(k, velocity)?;
        }
        world.set_wall_velocity(shear_box.lid, velocity)?;
        world.set_wall_servo(shear_box.lid, normal_stress, area, speed)?;
        let steps = if ramped < 1.0 {
            options.record_every.min(super::RAMP_STEPS)
        } else {
            options.record_every
        };
        world.cycle(steps)?;
        let displacement = world.walls()[shear_box.upper[0]].point.get(0) - x0;
        let lid = &world.walls()[shear_box.lid];
        let point = ShearPoint {
            step: world.steps() - shear_start,
            shear_displacement: displacement,
            shear_stress: shear_box.shear_force(&world) / area,
            normal_displacement: lid.point.get(axis) - lid0,
            normal_stress: lid.normal_stress(area),
            joint_normal_stress: 0.0,
            joint_shear_stress: 0.0,
        };
        let (joint_normal_stress, joint_shear_stress) = joint_stresses(&world, area);
        let point = ShearPoint {
            joint_normal_stress,
            joint_shear_stress,
            ..point
        };
        peak = peak.max(point.shear_stress);
        curve.push(point);
        progress(Progress {
            test: "direct shear",
            step: point.step,
            strain: displacement,
            stress: point.shear_stress,
            peak,
            world: &world,
        });
        if displacement >= total {
            break;
        }
    }
    let cracks: Vec<Crack> = world.breaks()[breaks_before..]
        .iter()
        .map(|b| Crack {
            x: b.position.get(0),
            height: b.position.get(axis) - mid,
            mode: b.mode,
        })
        .collect();
    let b = world.balls();
    Ok(ShearRun {
        normal_stress,
        shear_displacement: total,
        shear_stiffness: initial_slope(&curve, |p| p.shear_stress),
        joint_shear_stiffness: initial_slope(&curve, |p| p.joint_shear_stress),
        peak_shear: peak,
        residual_shear: residual(&curve, total, |p| p.shear_stress),
        joint_residual_shear: residual(&curve, total, |p| p.joint_shear_stress),
        breaks: count_breaks(&world, breaks_before),
        breaks_near_joint: cracks
            .iter()
            .filter(|c| c.height.abs() < max_diameter)
            .count(),
        cracks,
        balls: (0..b.len())
            .map(|i| {
                (
                    b.position[i].get(0),
                    b.position[i].get(axis) - mid,
                    b.radius[i],
                )
            })
            .collect(),
        joint_contacts,
        curve,
        steps: world.steps() - start,
    })
}

/// Servo the lid to the normal stress until it holds it; a stress not reached in time is an error.
fn consolidate<S: Space>(
    world: &mut World<S>,
    lid: usize,
    stress: f64,
    area: f64,
    speed: f64,
) -> Result<()> {
    world.set_wall_servo(lid, stress, area, speed)?;
    let start = world.steps();
    let mut held = 0;
    while held < 3 {
        if world.steps() - start > MAX_CONSOLIDATION_STEPS {
            let reached = world.walls()[lid].normal_stress(area);
            return Err(Error::invalid(
                "normal_stress",
                format!("the lid reached {reached:e} Pa of {stress:e} Pa in {MAX_CONSOLIDATION_STEPS} steps"),
            ));
        }
        world.cycle(200)?;
        let reached = world.walls()[lid].normal_stress(area);
        held = if (reached / stress - 1.0).abs() < CONSOLIDATION_TOLERANCE {
            held + 1
        } else {
            0
        };
    }
    Ok(())
}

/// Secant slope of a stress from the start to where it first reaches half its peak.
fn initial_slope(curve: &[ShearPoint], stress: impl Fn(&ShearPoint) -> f64) -> f64 {
    let peak = curve.iter().map(&stress).fold(0.0, f64::max);
    curve
        .iter()
        .find(|p| stress(p) >= 0.5 * peak && p.shear_displacement > 0.0)
        .map_or(0.0, |p| stress(p) / p.shear_displacement)
}

/// Mean of a stress over the last fifth of the displacement.
fn residual(curve: &[ShearPoint], total: f64, stress: impl Fn(&ShearPoint) -> f64) -> f64 {
    let tail: Vec<f64> = curve
        .iter()
        .filter(|p| p.shear_displacement >= 0.8 * total)
        .map(stress)
        .collect();
    tail.iter().sum::<f64>() / tail.len().max(1) as f64
}

/// The forces of the joint's contacts on the balls of its upper side, along and against the shear direction,
/// over `area`.
fn joint_stresses<S: Space>(world: &World<S>, area: f64) -> (f64, f64) {
    let (x, z) = (unit::<S::V>(0), unit::<S::V>(S::DIM - 1));
    let (normal, shear) = world.joint_contacts().fold((0.0, 0.0), |(n, s), c| {
        // The report's force acts on the second ball; turn it onto the upper one.
        let on_upper = c.contact.force * c.normal.dot(z).signum();
        (n + on_upper.dot(z), s - on_upper.dot(x))
    });
    (normal / area, shear / area)
}
