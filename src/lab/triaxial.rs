//! Triaxial (3D) or biaxial (2D) compression: lateral walls servo-held at the confining stress, platens at a
//! constant strain rate. The peaks at three or more confining stresses give the Mohr-Coulomb friction angle
//! and cohesion by least squares.

use std::time::Instant;

use super::{
    check_fit_stresses, compress, count_breaks, cross_section, frictionless, lateral_normals,
    touching_wall, BreakCounts, CurvePoint, LoadingOptions, Platens, Progress, Quasistatic,
};
use crate::error::{non_negative, Error, Result};
use crate::fit::mohr_coulomb_from_peaks;
use crate::genesis::{Specimen, SpecimenShape, FACETS};
use crate::space::{Space, Vector};
use crate::world::World;

/// Hydrostatic loading is held when every wall is within this fraction of the confining stress.
const HYDROSTATIC_TOLERANCE: f64 = 0.02;
const MAX_HYDROSTATIC_STEPS: u64 = 40_000;

#[derive(Clone, Debug, PartialEq)]
pub struct TriaxialRun {
    pub confining: f64,
    /// Peak axial stress sigma_1.
    pub peak: f64,
    pub curve: Vec<CurvePoint>,
    /// How well the servo held the confinement, from the start of axial loading to the peak.
    pub lateral_stress: LateralStress,
    pub breaks: BreakCounts,
    pub quasistatic: Quasistatic,
    pub steps: u64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TriaxialResult {
    pub runs: Vec<TriaxialRun>,
    pub friction_angle: f64,
    pub cohesion: f64,
    /// Coefficient of determination of the fit of sigma_1 against sigma_3.
    pub r2: f64,
    pub area: f64,
    pub balls: usize,
    pub bonds: usize,
    pub steps: u64,
    pub wall_s: f64,
}

/// The stress the lateral walls carried, each over its own face, at the recorded points of a run up to its peak.
#[derive(Clone, Debug, PartialEq)]
pub struct LateralStress {
    /// Over all walls and points.
    pub mean: f64,
    /// The lowest and the highest any wall carried at any point: bond breaks before the peak kick the walls.
    pub min: f64,
    pub max: f64,
    /// The lowest and the highest at the peak itself, where sigma_3 enters the fit.
    pub at_peak: (f64, f64),
    /// Each wall's normal force at the peak [N], walls in the order of their inward normals: +x, -x, +y, -y
    /// for a prism (2D: +x, -x), the facets counter-clockwise from the x axis for a cylinder.
    pub forces_at_peak: Vec<f64>,
}

impl LateralStress {
    /// From each point's wall `(stress, force)`, up to and including point `peak`.
    fn up_to(records: &[Vec<(f64, f64)>], peak: usize) -> Self {
        let records = &records[..=peak.min(records.len() - 1)];
        let points: Vec<Vec<f64>> = records
            .iter()
            .map(|r| r.iter().map(|w| w.0).collect())
            .collect();
        let range = |v: &mut dyn Iterator<Item = f64>| {
            v.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            })
        };
        let all = || points.iter().flatten().copied();
        let count = points.iter().map(Vec::len).sum::<usize>().max(1);
        let (min, max) = range(&mut all());
        LateralStress {
            mean: all().sum::<f64>() / count as f64,
            min,
            max,
            at_peak: range(&mut points.last().into_iter().flatten().copied()),
            forces_at_peak: records
                .last()
                .map_or(vec![], |r| r.iter().map(|w| w.1).collect()),
        }
    }
}

/// One confining wall and the width of the face it loads (its area is the width times the current height).
struct LateralWall {
    wall: usize,
    width: f64,
}

pub fn triaxial<S: Space>(
    specimen: &Specimen<S>,
    confining: &[f64],
    options: &LoadingOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<TriaxialResult> {
    let clock = Instant::now();
    check_fit_stresses("confining", confining)?;
    options.validate()?;
    let runs = confining
        .iter()
        .map(|&s3| triaxial_run(specimen, s3, options, progress))
        .collect::<Result<Vec<_>>>()?;
    let peaks: Vec<f64> = runs.iter().map(|r| r.peak).collect();
    let fit = mohr_coulomb_from_peaks(confining, &peaks)?;
    Ok(TriaxialResult {
        friction_angle: fit.friction_angle,
        cohesion: fit.cohesion,
        r2: fit.r2,
        area: cross_section(specimen.shape, S::DIM),
        balls: specimen.world.balls().len(),
        bonds: specimen.world.bond_count(),
        steps: runs.iter().map(|r| r.steps).sum(),
        runs,
        wall_s: clock.elapsed().as_secs_f64(),
    })
}

/// One confining stress of the test, on a copy of the specimen: a host that runs several side by side fits
/// their peaks with [`crate::fit::mohr_coulomb_from_peaks`].
pub fn triaxial_run<S: Space>(
    specimen: &Specimen<S>,
    confining: f64,
    options: &LoadingOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<TriaxialRun> {
    let confining = non_negative("confining", confining)?;
    options.validate()?;
    let mut world = specimen.world.clone();
    let contact = frictionless(&world);
    let area = cross_section(specimen.shape, S::DIM);
    let mut platens = Platens::add(&mut world, 0.0)?;
    let speed = 5.0 * options.strain_rate * platens.height;
    let mut walls = vec![];
    for n in lateral_normals::<S>(specimen.shape) {
        let wall = touching_wall(&world, n, contact)?;
        let width = face_width::<S>(specimen.shape, n, wall.point.norm());
        walls.push(LateralWall {
            wall: world.add_wall(wall),
            width,
        });
    }
    let start = world.steps();
    let breaks_before = world.breaks().len();
    hydrostatic(&mut world, &platens, &walls, confining, area, speed)?;
    // Axial strain counts from the confined specimen, as a triaxial cell's deviatoric stage does.
    platens.height = platens.separation(&world);
    // Read before each servo update: the stress the walls carried over the step block just run.
    let mut lateral = vec![wall_loads(&world, &walls, platens.separation(&world))];
    let keep_confined = |w: &mut World<S>, _strain: f64| -> Result<bool> {
        let height = platens.separation(w);
        lateral.push(wall_loads(w, &walls, height));
        for c in &walls {
            w.set_wall_servo(c.wall, confining, c.width * height, speed)?;
        }
        Ok(false)
    };
    let (curve, quasistatic) = compress(
        &mut world,
        &platens,
        options,
        "triaxial",
        area,
        keep_confined,
        progress,
    )?;
    let peak_at = (0..curve.len())
        .max_by(|&a, &b| curve[a].force.total_cmp(&curve[b].force))
        .unwrap_or(0);
    let peak = curve[peak_at].force.max(0.0) / area;
    let lateral_stress = LateralStress::up_to(&lateral, peak_at);
    Ok(TriaxialRun {
        confining,
        peak,
        curve,
        lateral_stress,
        breaks: count_breaks(&world, breaks_before),
        quasistatic,
        steps: world.steps() - start,
    })
}

/// The stress each confining wall carries now over its face at specimen height `height`, and its normal force.
fn wall_loads<S: Space>(world: &World<S>, walls: &[LateralWall], height: f64) -> Vec<(f64, f64)> {
    walls
        .iter()
        .map(|c| {
            let wall = &world.walls()[c.wall];
            (
                wall.normal_stress(c.width * height),
                -wall.force.dot(wall.normal),
            )
        })
        .collect()
}

/// Width of the lateral face with inward normal `normal`: a facet of the polygon that stands in for the
/// cylinder, at distance `distance` from the axis; the other side of a prism; unit thickness in 2D.
fn face_width<S: Space>(shape: SpecimenShape, normal: S::V, distance: f64) -> f64 {
    match shape {
        SpecimenShape::Cylinder { .. } => {
            2.0 * distance * (std::f64::consts::PI / FACETS as f64).tan()
        }
        // A face normal to x spans the depth, one normal to y the width.
        SpecimenShape::Prism { width, depth, .. } if S::DIM == 3 => {
            if normal.get(0).abs() > 0.5 {
                depth
            } else {
                width
            }
        }
        _ => 1.0,
    }
}

/// Servo platens and lateral walls to the confining stress until all hold it.
fn hydrostatic<S: Space>(
    world: &mut World<S>,
    platens: &Platens,
    walls: &[LateralWall],
    confining: f64,
    area: f64,
    speed: f64,
) -> Result<()> {
    if confining == 0.0 {
        return Ok(());
    }
    for k in [platens.bottom, platens.top] {
        world.set_wall_servo(k, confining, area, speed)?;
    }
    let start = world.steps();
    loop {
        let height = platens.separation(world);
        for c in walls {
            world.set_wall_servo(c.wall, confining, c.width * height, speed)?;
        }
        world.cycle(100)?;
        let mut stresses = [platens.bottom, platens.top]
            .map(|k| world.walls()[k].normal_stress(area))
            .to_vec();
        stresses.extend(
            walls
                .iter()
                .map(|c| world.walls()[c.wall].normal_stress(c.width * height)),
        );
        let worst = stresses
            .iter()
            .copied()
            .max_by(|a, b| {
                (a / confining - 1.0)
                    .abs()
                    .total_cmp(&(b / confining - 1.0).abs())
            })
            .unwrap_or(confining);
        if (worst / confining - 1.0).abs() < HYDROSTATIC_TOLERANCE {
            break;
        }
        let steps = world.steps() - start;
        if steps >= MAX_HYDROSTATIC_STEPS {
            return Err(Error::invalid(
                "confining",
                format!(
                    "the hydrostatic stage did not reach {confining:e} Pa in {steps} steps: a wall still carries \
                     {worst:e} Pa (a softer specimen, a smaller confining stress or a faster servo reaches it)"
                ),
            ));
        }
    }
    for k in [platens.bottom, platens.top] {
        world.set_wall_velocity(k, S::V::zero())?;
    }
    Ok(())
}
