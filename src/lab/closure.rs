//! Joint normal closure (physics.md, "Virtual laboratory tests"): the specimen cut by a horizontal joint at
//! mid-height, compressed between frictionless platens to a maximum stress. The closure is read two ways:
//! - from the joint's contacts, the mean closure of those that carry load, weighted by their normal force
//!   (what the model integrates);
//! - as the lab measures it, the deformation of the jointed specimen minus that of the same specimen intact at
//!   equal stress (so the rock's own deformation cancels).
//!
//! Each is fitted with `sigma = A exp(B D_j)` by least squares on `ln sigma` over the loaded range; a linear
//! fit `sigma = k D_j + c` is given beside it, since the SJCM's closure is linear and the MSJCM's exponential.

use std::time::Instant;

use super::{
    compress, count_breaks, cross_section, BreakCounts, LoadingOptions, Platens, Progress,
};
use crate::contact::smooth_joint::JointParams;
use crate::error::{positive, Error, Result};
use crate::fit::{exp_fit, linear_fit};
use crate::genesis::Specimen;
use crate::joint::{Joint, JointRule};
use crate::space::{unit, Space, Vector};
use crate::world::World;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosureOptions {
    /// The test stops once the axial stress reaches this [Pa].
    pub max_stress: f64,
    /// The fits use the points above this fraction of the maximum stress.
    pub fit_from: f64,
    pub loading: LoadingOptions,
}

impl Default for ClosureOptions {
    fn default() -> Self {
        ClosureOptions {
            max_stress: 2e6,
            fit_from: 0.1,
            loading: LoadingOptions::default(),
        }
    }
}

impl ClosureOptions {
    pub fn validate(&self) -> Result<()> {
        positive("max_stress", self.max_stress)?;
        if !(0.0..1.0).contains(&self.fit_from) {
            return Err(Error::invalid("fit_from", "must lie in [0, 1)"));
        }
        self.loading.validate()
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClosurePoint {
    pub step: u64,
    pub stress: f64,
    /// Shortening of the jointed specimen.
    pub deformation: f64,
    /// Mean closure of the joint's loaded contacts, weighted by their normal force.
    pub contact_closure: f64,
    /// Jointed minus intact shortening at this stress.
    pub lab_closure: f64,
}

/// `sigma = a exp(b D)` with the R^2 of `ln sigma` against D, and the R^2 of a straight line through the same
/// points.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClosureFit {
    pub a: f64,
    pub b: f64,
    pub r2: f64,
    pub linear_stiffness: f64,
    pub linear_r2: f64,
    pub points: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ClosureResult {
    pub curve: Vec<ClosurePoint>,
    /// The intact specimen's (stress, shortening).
    pub intact: Vec<(f64, f64)>,
    pub contact_fit: ClosureFit,
    pub lab_fit: ClosureFit,
    pub area: f64,
    pub joint_contacts: usize,
    pub breaks: BreakCounts,
    pub balls: usize,
    pub steps: u64,
    pub wall_s: f64,
}

/// Runs the jointed and the intact specimen (copies; the specimen stays as it was).
pub fn closure<S: Space>(
    specimen: &Specimen<S>,
    joint: &JointParams,
    options: &ClosureOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<ClosureResult> {
    let clock = Instant::now();
    options.validate()?;
    let area = cross_section(specimen.shape, S::DIM);
    let mut jointed = specimen.world.clone();
    let axis = unit::<S::V>(S::DIM - 1);
    let centre = centre(&jointed);
    jointed.set_joint_rule(JointRule::Jsc)?;
    jointed.add_joint(Joint::new(centre, axis, None, *joint)?)?;
    let joint_contacts = jointed.joint_contact_count();
    let breaks_before = jointed.breaks().len();
    let (curve, steps) = load(&mut jointed, area, options, "closure (jointed)", progress)?;
    let breaks = count_breaks(&jointed, breaks_before);
    let mut intact_world = specimen.world.clone();
    let (intact_curve, intact_steps) = load(
        &mut intact_world,
        area,
        options,
        "closure (intact)",
        progress,
    )?;
    let intact: Vec<(f64, f64)> = intact_curve
        .iter()
        .map(|p| (p.stress, p.deformation))
        .collect();
    let curve: Vec<ClosurePoint> = curve
        .into_iter()
        .map(|p| ClosurePoint {
            lab_closure: p.deformation - shortening_at(&intact, p.stress),
            ..p
        })
        .collect();
    let loaded: Vec<&ClosurePoint> = curve
        .iter()
        .filter(|p| p.stress >= options.fit_from * options.max_stress)
        .collect();
    let fit = |d: &dyn Fn(&ClosurePoint) -> f64| -> Result<ClosureFit> {
        let x: Vec<f64> = loaded.iter().map(|p| d(p)).collect();
        let y: Vec<f64> = loaded.iter().map(|p| p.stress).collect();
        let (a, b, r2) = exp_fit(&x, &y)?;
        let line = linear_fit("closure", &x, "stress", &y)?;
        Ok(ClosureFit {
            a,
            b,
            r2,
            linear_stiffness: line.slope,
            linear_r2: line.r2,
            points: x.len(),
        })
    };
    Ok(ClosureResult {
        contact_fit: fit(&|p| p.contact_closure)?,
        lab_fit: fit(&|p| p.lab_closure)?,
        curve,
        intact,
        area,
        joint_contacts,
        breaks,
        balls: specimen.world.balls().len(),
        steps: steps + intact_steps,
        wall_s: clock.elapsed().as_secs_f64(),
    })
}

/// The centre of the balls' extent.
fn centre<S: Space>(world: &World<S>) -> S::V {
    let b = world.balls();
    S::V::from_fn(|k| {
        let (lo, hi) = (0..b.len()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), i| {
            let x = b.position[i].get(k);
            (lo.min(x - b.radius[i]), hi.max(x + b.radius[i]))
        });
        0.5 * (lo + hi)
    })
}

/// Compresses to the maximum stress, recording stress, shortening and the joint's mean contact closure.
fn load<S: Space>(
    world: &mut World<S>,
    area: f64,
    options: &ClosureOptions,
    test: &'static str,
    progress: &mut dyn FnMut(Progress),
) -> Result<(Vec<ClosurePoint>, u64)> {
    let start = world.steps();
    let platens = Platens::add(world, 0.0)?;
    let mut points = vec![];
    let mut record = |w: &mut World<S>, _strain: f64| -> Result<bool> {
        let stress = platens.force(w) / area;
        points.push(ClosurePoint {
            step: w.steps() - start,
            stress,
            deformation: platens.height - platens.separation(w),
            contact_closure: mean_closure(w),
            lab_closure: 0.0,
        });
        Ok(stress >= options.max_stress)
    };
    compress(
        world,
        &platens,
        &options.loading,
        test,
        area,
        &mut record,
        progress,
    )?;
    if points.last().is_none_or(|p| p.stress < options.max_stress) {
        return Err(Error::invalid(
            "max_stress",
            format!(
                "the specimen did not carry {:e} Pa (it failed or reached the strain limit first)",
                options.max_stress
            ),
        ));
    }
    Ok((points, world.steps() - start))
}

/// Mean closure of the joint contacts that carry load, each weighted by its normal force (0 without any). A
/// plain mean drops each time a contact engages, at zero closure, so on a joint of a few dozen contacts it
/// steps and the fit's R^2 falls (an SJCM's linear R^2 0.977 on one 2D Table 2 packing); weighted, a contact
/// enters with its force, from nothing, and the mean is the closure where the load goes through.
fn mean_closure<S: Space>(world: &World<S>) -> f64 {
    let (moment, force) = world
        .joint_contacts()
        .filter(|c| c.normal_stress > 0.0)
        .fold((0.0, 0.0), |(m, f), c| {
            let weight = c.normal_stress * c.area;
            (m + weight * c.closure, f + weight)
        });
    if force > 0.0 {
        moment / force
    } else {
        0.0
    }
}

/// The intact specimen's shortening at `stress`, interpolated on its rising branch.
fn shortening_at(intact: &[(f64, f64)], stress: f64) -> f64 {
    match intact.iter().position(|p| p.0 >= stress) {
        Some(0) | None if intact.is_empty() => 0.0,
        Some(0) => intact[0].1,
        Some(k) => {
            let (a, b) = (intact[k - 1], intact[k]);
            a.1 + (stress - a.0) / (b.0 - a.0) * (b.1 - a.1)
        }
        None => intact[intact.len() - 1].1,
    }
}
