//! Brazilian test: a disc compressed across a diameter between two platens; the tensile strength is
//! `sigma_t = 2 F / (pi D t)` at the peak force (ISRM suggested method; t = 1 m in 2D).

use std::time::Instant;

use super::{
    compress, count_breaks, BreakCounts, CurvePoint, LoadingOptions, Platens, Progress, Quasistatic,
};
use crate::error::{Error, Result};
use crate::genesis::{Specimen, SpecimenShape};
use crate::space::Space;

#[derive(Clone, Debug, PartialEq)]
pub struct BrazilianResult {
    pub tensile_strength: f64,
    pub peak_force: f64,
    /// Platen force against the diametral strain (platen closure over the diameter).
    pub curve: Vec<CurvePoint>,
    pub breaks: BreakCounts,
    pub quasistatic: Quasistatic,
    pub balls: usize,
    pub contacts: usize,
    pub bonds: usize,
    pub steps: u64,
    pub wall_s: f64,
}

pub fn brazilian<S: Space>(
    specimen: &Specimen<S>,
    options: &LoadingOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<BrazilianResult> {
    let clock = Instant::now();
    let SpecimenShape::Disc {
        diameter,
        thickness,
    } = specimen.shape
    else {
        return Err(Error::invalid(
            "specimen.shape",
            "the Brazilian test needs a disc specimen",
        ));
    };
    let thickness = if S::DIM == 3 { thickness } else { 1.0 };
    let mut world = specimen.world.clone();
    // Loaded by one ball on each side, a disc between frictionless platens turns under the two contact forces
    // that are not quite in line; friction as rock has it on steel holds it.
    let friction = world.settings().linear.friction;
    let platens = Platens::add(&mut world, friction)?;
    let (bonds, breaks_before) = (world.bond_count(), world.breaks().len());
    let scale = 0.5 * std::f64::consts::PI * diameter * thickness;
    let (curve, quasistatic) = compress(
        &mut world,
        &platens,
        options,
        "brazilian",
        scale,
        |_, _| Ok(false),
        progress,
    )?;
    let peak_force = curve.iter().map(|p| p.force).fold(0.0, f64::max);
    let breaks = count_breaks(&world, breaks_before);
    if peak_force <= 0.0 || breaks.tension + breaks.shear == 0 {
        // A peak without a broken bond is the disc seating or sliding, not its strength.
        return Err(Error::invalid(
            "brazilian",
            "the disc reached the strain limit without a bond breaking",
        ));
    }
    Ok(BrazilianResult {
        tensile_strength: peak_force / scale,
        peak_force,
        curve,
        breaks,
        quasistatic,
        balls: world.balls().len(),
        contacts: world.contact_count(),
        bonds,
        steps: world.steps() - specimen.world.steps(),
        wall_s: clock.elapsed().as_secs_f64(),
    })
}
