//! Uniaxial compression: frictionless platens close at a constant strain rate on an unconfined specimen.
//! E is the secant modulus at 50% of the peak, Poisson's ratio the lateral over the axial strain there, UCS
//! the peak stress (physics.md, "Virtual laboratory tests").

use std::time::Instant;

use super::{
    at_fraction_of_peak, compress, count_breaks, cross_section, BreakCounts, CurvePoint,
    LoadingOptions, Platens, Progress, Quasistatic,
};
use crate::error::{Error, Result};
use crate::genesis::Specimen;
use crate::space::Space;

#[derive(Clone, Debug, PartialEq)]
pub struct UniaxialResult {
    pub young_modulus: f64,
    pub poisson_ratio: f64,
    pub ucs: f64,
    pub peak_strain: f64,
    /// Axial stress-strain curve (stress = mean platen force over the nominal cross-section).
    pub curve: Vec<CurvePoint>,
    pub area: f64,
    pub breaks: BreakCounts,
    pub quasistatic: Quasistatic,
    pub balls: usize,
    pub contacts: usize,
    pub bonds: usize,
    pub steps: u64,
    pub wall_s: f64,
}

/// Runs the test on a copy of the specimen, which stays as it was for further tests.
pub fn uniaxial<S: Space>(
    specimen: &Specimen<S>,
    options: &LoadingOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<UniaxialResult> {
    let clock = Instant::now();
    let mut world = specimen.world.clone();
    let area = cross_section(specimen.shape, S::DIM);
    let platens = Platens::add(&mut world, 0.0)?;
    let (bonds, breaks_before) = (world.bond_count(), world.breaks().len());
    let (curve, quasistatic) = compress(
        &mut world,
        &platens,
        options,
        "uniaxial",
        area,
        |_, _| Ok(false),
        progress,
    )?;
    let (strain50, force50, lateral50) = at_fraction_of_peak(&curve, 0.5)
        .ok_or_else(|| Error::invalid("uniaxial", "the specimen carried no load"))?;
    let peak =
        curve.iter().copied().fold(
            CurvePoint::default(),
            |a, p| if p.force > a.force { p } else { a },
        );
    Ok(UniaxialResult {
        young_modulus: force50 / area / strain50,
        poisson_ratio: -lateral50 / strain50,
        ucs: peak.force / area,
        peak_strain: peak.axial_strain,
        curve,
        area,
        breaks: count_breaks(&world, breaks_before),
        quasistatic,
        balls: world.balls().len(),
        contacts: world.contact_count(),
        bonds,
        steps: world.steps() - specimen.world.steps(),
        wall_s: clock.elapsed().as_secs_f64(),
    })
}
