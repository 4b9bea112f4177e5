//! Specimen genesis (Potyondy & Cundall 2004, section 3.1, and PFC's material-modeling practice): a vessel of
//! walls in the specimen's shape, radii drawn uniformly in `[R_min, m_r R_min]`, balls placed at half size and
//! expanded to the target porosity, frictionless settling, a small isotropic stress by scaling the radii,
//! floaters grown until held with that stress installed again after each round (so it is the stress the
//! specimen ends at), the few left removed, bonds between every pair closer than a gap tolerance, locked-in
//! bond forces reset, release. A target looser than the frictionless balls jam at is packed again with the
//! micro file's packing friction, where it gives one, lowered round by round until the porosity is reached
//! (YADE's compaction by friction decrease).
//! Everything is drawn from one seed, so a specimen is the same bit for bit for any thread count.

use std::collections::{BTreeSet, HashMap};
use std::time::Instant;

use crate::ball::BallSpec;
use crate::checkpoint::{persist, Persist, Reader};
use crate::contact::linear::LinearParams;
use crate::contact::parallel_bond::{BondParams, Strength};
use crate::error::{Error, Result};
use crate::micro::{MicroParams, Shape};
use crate::rng::Rng;
use crate::space::{Space, Vector};
use crate::wall::Wall;
use crate::world::{Settings, World};

/// Facets of the polygonal vessel that stands in for a circular one; 32 makes its area 0.3% above the circle's.
pub(crate) const FACETS: usize = 32;
/// Balls start at this fraction of their radius, loose enough to place without overlap.
const START_SIZE: f64 = 0.5;
const EXPANSION_STAGES: usize = 10;
const STEPS_PER_STAGE: u64 = 100;
/// Static equilibrium for settling: mean unbalanced force below this fraction of the mean contact force.
const EQUILIBRIUM: f64 = 1e-2;
const MAX_SETTLE_STEPS: u64 = 40_000;
/// A stress reading waits at most this many steps, past the first 200, for the balls to come to rest.
const MAX_READING_STEPS: u64 = 2_000;
/// Radius growth per round of a frictionless packing that has not yet carried load: grown 2% a round, it jams
/// past the stress; grown 0.5%, it came to jamming from below, where it kept giving way (see `Install::Jammed`),
/// and took a quarter more steps.
const LOOSE_GROWTH: f64 = 0.02;
/// The same with friction, which jams a packing at the first contacts it makes.
const FRICTIONAL_LOOSE_GROWTH: f64 = 0.001;
/// Where a packing that carried load let it go, it grows from twice the elastic strain up, doubling each round,
/// to at most this: a fixed 0.5% a round swung it between nothing and 20x the stress.
const REGAINING_GROWTH: f64 = 0.005;
/// The most the first installation may grow the radii it was drawn with: further, the sizes drawn from `D_min`
/// and `D_max` would no longer describe the specimen. 2D balls drawn for a porosity of 0.36 grow 1.13-fold to
/// jam; 3D ones shrink.
const MAX_INSTALL_GROWTH: f64 = 1.5;
/// A packing whose vessel carries less than this fraction of the isotropic stress carries no load.
const LOOSE_STRESS: f64 = 0.1;
/// A target looser than frictionless jamming is packed with the material's packing friction, lowered by
/// `FRICTION_DECREASE` a round until the porosity is reached or the friction is below `MIN_PACKING_FRICTION`.
/// Halving keeps each round's step in porosity within twice the tolerance: spheres in a 20 mm cylinder went
/// 0.490, 0.479, 0.473 at friction 0.5, 0.25, 0.125 (before their floaters were handled).
const FRICTION_DECREASE: f64 = 0.5;
const MIN_PACKING_FRICTION: f64 = 0.01;
/// Fewer contacts than this make a ball a floater (P&C 2004: three).
const FLOATER_CONTACTS: u32 = 3;
/// With friction, two contacts can hold a ball.
const FRICTIONAL_FLOATER_CONTACTS: u32 = 2;
/// A floater grows at most by this factor a step, for at most `FLOATER_GROWTH_ROUNDS` steps, and to no more than
/// this factor times the largest ball.
const FLOATER_GROWTH: f64 = 1.1;
const FLOATER_GROWTH_ROUNDS: usize = 30;
/// Rounds of floater growth, each followed by the isotropic stress installed again, until no more than this
/// fraction of the balls is loose: 2D packings of 500 balls, their floaters grown 0.3% a step, ended with
/// 0.6-1.5% loose after three or four rounds, seldom fewer after more.
const FLOATER_ROUNDS_AT_STRESS: usize = 4;
const FLOATERS_LEFT: f64 = 0.02;
/// At most this fraction of the balls, still loose after the rounds, is removed.
const FLOATERS_REMOVED: f64 = 0.05;
/// Rounds of growth, installation and removal after that, at most.
const FINAL_FLOATER_ROUNDS: usize = 8;

/// The specimen shapes; the axial (loading) direction is the last axis (z in 3D, y in 2D).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpecimenShape {
    /// 3D cylinder with its axis along z.
    Cylinder { diameter: f64, height: f64 },
    /// 3D prism (width along x, depth along y) or 2D rectangle (depth unused).
    Prism { width: f64, depth: f64, height: f64 },
    /// Brazilian disc: its faces normal to y in 3D (thickness along y); in 2D a circle.
    Disc { diameter: f64, thickness: f64 },
}

impl SpecimenShape {
    /// The shape a micro file's specimen describes, in `dim` dimensions (a cylinder becomes its axial section
    /// in 2D, a rectangle becomes a square prism in 3D).
    pub fn from_micro(micro: &MicroParams, dim: usize) -> Result<Self> {
        let s = &micro.specimen;
        let side = s
            .diameter
            .or(s.width)
            .ok_or_else(|| Error::invalid("specimen.diameter", "missing"))?;
        Ok(match (s.shape, dim) {
            (Shape::Cylinder, 3) => SpecimenShape::Cylinder {
                diameter: side,
                height: s.height,
            },
            (Shape::Prism, 3) | (Shape::Rectangle, 3) => SpecimenShape::Prism {
                width: side,
                depth: s.depth.unwrap_or(side),
                height: s.height,
            },
            (_, 2) => SpecimenShape::Prism {
                width: side,
                depth: 1.0,
                height: s.height,
            },
            (_, d) => return Err(Error::invalid("dim", format!("{d} is not 2 or 3"))),
        })
    }

    /// The Brazilian disc cut from the same specimen: its diameter, half as thick (ISRM suggests t/D = 0.5).
    pub fn brazilian_disc(&self) -> Self {
        let diameter = match *self {
            SpecimenShape::Cylinder { diameter, .. } => diameter,
            SpecimenShape::Prism { width, .. } => width,
            disc @ SpecimenShape::Disc { .. } => return disc,
        };
        SpecimenShape::Disc {
            diameter,
            thickness: 0.5 * diameter,
        }
    }
}

/// A planar face of the vessel: point, inward normal, area.
#[derive(Clone, Copy, Debug)]
struct Face<S: Space> {
    point: S::V,
    normal: S::V,
    area: f64,
}

/// A convex vessel of planar faces centred on the origin.
#[derive(Clone, Debug)]
pub struct Vessel<S: Space> {
    faces: Vec<Face<S>>,
    shape: SpecimenShape,
}

fn axis<S: Space>(k: usize) -> S::V {
    crate::space::unit(k)
}

impl<S: Space> Vessel<S> {
    /// The mean stress, trace / DIM of the stress tensor, that normal stresses on the faces (in face order)
    /// put on what the vessel holds: each face's stress weighted by its area times its distance from the
    /// centre, the pyramid it spans (they sum to DIM times the volume). The plain mean over faces counted a
    /// cylinder's 32 side facets 16 times over its two caps; this gives `(2 sigma_r + sigma_z) / 3`.
    fn tensor_mean(&self, stresses: impl Iterator<Item = f64>) -> f64 {
        let (sum, weight) =
            self.faces
                .iter()
                .zip(stresses)
                .fold((0.0, 0.0), |(sum, weight), (f, stress)| {
                    let lever = -f.point.dot(f.normal) * f.area;
                    (sum + stress * lever, weight + lever)
                });
        sum / weight
    }

    pub fn new(shape: SpecimenShape) -> Result<Self> {
        let faces = match shape {
            SpecimenShape::Prism {
                width,
                depth,
                height,
            } => {
                let extent: Vec<f64> = if S::DIM == 2 {
                    vec![width, height]
                } else {
                    vec![width, depth, height]
                };
                Self::cuboid(&extent)
            }
            SpecimenShape::Cylinder { diameter, height } => {
                if S::DIM != 3 {
                    return Err(Error::invalid("specimen.shape", "a cylinder needs 3D"));
                }
                Self::round(diameter, height, 2)
            }
            SpecimenShape::Disc {
                diameter,
                thickness,
            } => Self::round(diameter, thickness, 1),
        };
        for f in &faces {
            crate::error::positive("specimen size", f.area)?;
        }
        Ok(Vessel { faces, shape })
    }

    fn cuboid(extent: &[f64]) -> Vec<Face<S>> {
        let mut faces = vec![];
        for k in 0..S::DIM {
            let area: f64 = (0..S::DIM).filter(|&c| c != k).map(|c| extent[c]).product();
            for sign in [1.0, -1.0] {
                faces.push(Face {
                    point: axis::<S>(k) * (sign * 0.5 * extent[k]),
                    normal: axis::<S>(k) * -sign,
                    area,
                });
            }
        }
        faces
    }

    /// A regular polygon of facets circumscribing the circle of `diameter` in the plane normal to `axis_k`
    /// (in 2D the polygon is the whole vessel), capped by two faces `length` apart in 3D.
    fn round(diameter: f64, length: f64, axis_k: usize) -> Vec<Face<S>> {
        let radius = 0.5 * diameter;
        let (a, b) = if S::DIM == 2 {
            (0, 1)
        } else {
            ((axis_k + 1) % 3, (axis_k + 2) % 3)
        };
        let side = 2.0 * radius * (std::f64::consts::PI / FACETS as f64).tan();
        let area = if S::DIM == 2 { side } else { side * length };
        let mut faces: Vec<Face<S>> = (0..FACETS)
            .map(|k| {
                let t = std::f64::consts::TAU * (k as f64 + 0.5) / FACETS as f64;
                let out = axis::<S>(a) * t.cos() + axis::<S>(b) * t.sin();
                Face {
                    point: out * radius,
                    normal: -out,
                    area,
                }
            })
            .collect();
        if S::DIM == 3 {
            let cap =
                FACETS as f64 * radius * radius * (std::f64::consts::PI / FACETS as f64).tan();
            for sign in [1.0, -1.0] {
                let n = axis::<S>(axis_k);
                faces.push(Face {
                    point: n * (sign * 0.5 * length),
                    normal: n * -sign,
                    area: cap,
                });
            }
        }
        faces
    }

    /// Distance of the origin from each face, as the walls now stand.
    fn distances(walls: &[Wall<S>]) -> Vec<f64> {
        walls.iter().map(|w| -w.point.dot(w.normal)).collect()
    }

    /// The vessel's volume (area in 2D) with its faces at distances `d` from the centre.
    fn volume(&self, d: &[f64]) -> f64 {
        match self.shape {
            SpecimenShape::Prism { .. } => (0..S::DIM).map(|k| d[2 * k] + d[2 * k + 1]).product(),
            SpecimenShape::Cylinder { .. } | SpecimenShape::Disc { .. } => {
                let r = d[..FACETS].iter().sum::<f64>() / FACETS as f64;
                let polygon = FACETS as f64 * r * r * (std::f64::consts::PI / FACETS as f64).tan();
                if S::DIM == 2 {
                    polygon
                } else {
                    polygon * (d[FACETS] + d[FACETS + 1])
                }
            }
        }
    }

    fn contains(&self, x: S::V, margin: f64) -> bool {
        self.faces
            .iter()
            .all(|f| (x - f.point).dot(f.normal) >= margin)
    }

    fn bounding_half_extent(&self) -> f64 {
        self.faces
            .iter()
            .map(|f| f.point.norm())
            .fold(0.0, f64::max)
            * (S::DIM as f64).sqrt()
    }
}

/// The micro parameters as the kernel uses them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    pub linear: LinearParams,
    /// The contact modulus genesis packs with (`linear.modulus` unless a micro file says otherwise); the
    /// specimen gets `linear` at release.
    pub packing_modulus: f64,
    pub bond: BondParams,
    pub density: f64,
    pub local_damping: f64,
    pub min_radius: f64,
    pub max_radius: f64,
    pub porosity: f64,
    /// The friction a porosity looser than jamming is packed with (0: frictionless only).
    pub packing_friction: f64,
    pub seed: u64,
}

impl Material {
    pub fn from_micro(m: &MicroParams) -> Self {
        Material {
            linear: LinearParams::new(m.e_c, m.k_r, m.mu),
            packing_modulus: m.genesis_modulus.unwrap_or(m.e_c),
            bond: BondParams {
                modulus: m.ebar_c,
                stiffness_ratio: m.kbar_r,
                radius_multiplier: m.lambda,
                tensile: Strength {
                    mean: m.bond_tensile_mean,
                    std: m.bond_tensile_std,
                },
                cohesion: Strength {
                    mean: m.bond_cohesion_mean,
                    std: m.bond_cohesion_std,
                },
                friction_angle: m.bond_friction_angle,
            },
            density: m.density,
            local_damping: m.local_damping,
            min_radius: 0.5 * m.d_min,
            max_radius: 0.5 * m.d_min * m.m_r,
            porosity: m.porosity,
            packing_friction: m.packing_friction,
            seed: m.seed,
        }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GenesisReport {
    pub balls: usize,
    pub porosity: f64,
    /// The porosity asked for: see [`GenesisReport::porosity_note`] for why the two can differ.
    pub target_porosity: f64,
    /// The contact friction the balls were packed with: 0 unless the target was looser than frictionless
    /// balls jam at and a packing friction was given.
    pub packing_friction: f64,
    /// Mean ball-ball contacts per ball before release.
    pub coordination: f64,
    /// Floaters that grew until held (not counting those removed after growing), and those removed because
    /// growing did not hold them.
    pub floaters_grown: usize,
    pub floaters_removed: usize,
    /// Mean stress on the vessel when the bonds were installed.
    pub isotropic_stress: f64,
    pub bonds: usize,
    pub steps: u64,
    pub wall_s: f64,
}

/// A porosity within this of its target counts as reached.
const POROSITY_TOLERANCE: f64 = 0.01;

impl GenesisReport {
    /// Why the porosity reached misses its target by more than 0.01, or `None` where it does not. Frictionless
    /// balls under the isotropic stress jam at one porosity for a given vessel and size range (lower with more
    /// balls across the specimen), so a denser target ends there. A looser one is packed with the packing
    /// friction, where one is given, which jams looser; beyond what that reaches, the packing cannot carry the
    /// stress, so its balls are grown until it does and it ends between the two.
    pub fn porosity_note(&self) -> Option<String> {
        let (reached, target) = (self.porosity, self.target_porosity);
        if reached > target + POROSITY_TOLERANCE {
            Some(format!(
                "porosity {reached:.3} where {target} was asked: the balls jam at about {reached:.3} in this \
                 vessel, so a denser target is not reached"
            ))
        } else if reached < target - POROSITY_TOLERANCE {
            let (friction, hint) = if self.packing_friction > 0.0 {
                (
                    format!(" even packed with friction {}", self.packing_friction),
                    "",
                )
            } else {
                (
                    String::new(),
                    "; micro.packing_friction (e.g. 1) packs looser",
                )
            };
            Some(format!(
                "porosity {reached:.3} where {target} was asked: at {target} the packing could not carry the \
                 isotropic stress{friction}, so its balls grew until it did{hint}"
            ))
        } else {
            None
        }
    }
}

/// How genesis is run; the defaults follow P&C 2004.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GenesisOptions {
    /// Isotropic stress installed before bonding (about 1% of the expected strength).
    pub isotropic_stress: f64,
    /// Pairs closer than this fraction of the mean radius are bonded.
    pub gap_tolerance: f64,
    pub threads: usize,
}

impl Default for GenesisOptions {
    fn default() -> Self {
        GenesisOptions {
            isotropic_stress: 0.1e6,
            gap_tolerance: 1e-6,
            threads: 0,
        }
    }
}

impl GenesisOptions {
    pub fn validate(&self) -> Result<()> {
        crate::error::positive("genesis.isotropic_stress", self.isotropic_stress)?;
        let tolerance = crate::error::non_negative("genesis.gap_tolerance", self.gap_tolerance)?;
        if tolerance > crate::world::MAX_BOND_GAP {
            return Err(Error::invalid(
                "genesis.gap_tolerance",
                format!(
                    "{tolerance} of the mean radius is wider than a bond may span ({})",
                    crate::world::MAX_BOND_GAP
                ),
            ));
        }
        Ok(())
    }
}

/// A bonded specimen, released from its vessel, with what genesis measured on the way.
pub struct Specimen<S: Space> {
    pub world: World<S>,
    pub report: GenesisReport,
    pub shape: SpecimenShape,
}

impl<S: Space> Specimen<S> {
    /// Writes the specimen (its world, report and shape) to `path`, for a calibration or a host that builds a
    /// specimen once and tests it many times (see [`World::save`]).
    pub fn save(&self, path: &std::path::Path) -> Result<()> {
        crate::checkpoint::save(self, S::DIM, path)
    }

    /// Reads a specimen [`Specimen::save`] wrote; its tests give the same bits as the saved one's.
    pub fn load(path: &std::path::Path) -> Result<Self> {
        crate::checkpoint::load(path, S::DIM)
    }
}

persist!([S: Space] Specimen<S> { world, report, shape });
persist!([] GenesisReport {
    balls, porosity, target_porosity, packing_friction, coordination, floaters_grown, floaters_removed,
    isotropic_stress, bonds, steps, wall_s
});

impl<S: Space> crate::checkpoint::Checkpoint for Specimen<S> {
    const MAGIC: &'static [u8; 8] = b"RDMSPECI";
    const WHAT: &'static str = "specimen";
}

impl Persist for SpecimenShape {
    fn put(&self, out: &mut Vec<u8>) {
        let (tag, sizes) = match *self {
            SpecimenShape::Cylinder { diameter, height } => (0u32, [diameter, height, 0.0]),
            SpecimenShape::Prism {
                width,
                depth,
                height,
            } => (1, [width, depth, height]),
            SpecimenShape::Disc {
                diameter,
                thickness,
            } => (2, [diameter, thickness, 0.0]),
        };
        tag.put(out);
        sizes.put(out);
    }

    fn take(r: &mut Reader) -> Result<Self> {
        let tag = u32::take(r)?;
        let [a, b, c] = <[f64; 3]>::take(r)?;
        match tag {
            0 => Ok(SpecimenShape::Cylinder {
                diameter: a,
                height: b,
            }),
            1 => Ok(SpecimenShape::Prism {
                width: a,
                depth: b,
                height: c,
            }),
            2 => Ok(SpecimenShape::Disc {
                diameter: a,
                thickness: b,
            }),
            t => Err(crate::checkpoint::unknown_tag("specimen shape", t)),
        }
    }
}

/// A packed assembly in its vessel, isotropic stress installed and floaters handled, before any bond: what
/// genesis makes of the packing inputs alone. Bonding it ([`bond`]) with another bond material gives the same
/// specimen as a genesis from scratch, so a calibration that varies only strengths packs once.
#[derive(Clone)]
pub struct Packing<S: Space> {
    world: World<S>,
    /// The material it was packed with; [`bond`] refuses one that would have packed differently.
    material: Material,
    options: GenesisOptions,
    shape: SpecimenShape,
    report: GenesisReport,
}

impl<S: Space> Packing<S> {
    pub fn report(&self) -> &GenesisReport {
        &self.report
    }
}

/// What genesis packs with: frictionless contacts (unless the porosity asks for a looser packing and a packing
/// friction is given) and damping of at least 0.7, so the micro friction, the bond and damping above 0.7 come
/// in only at bonding and release.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackingInputs {
    pub linear: LinearParams,
    pub density: f64,
    pub local_damping: f64,
    pub min_radius: f64,
    pub max_radius: f64,
    pub porosity: f64,
    pub packing_friction: f64,
    pub seed: u64,
}

impl Material {
    /// The contact genesis packs with: frictionless, at the packing modulus.
    fn packing_contact(&self) -> LinearParams {
        LinearParams {
            friction: 0.0,
            modulus: self.packing_modulus,
            ..self.linear
        }
    }

    pub fn packing_inputs(&self) -> PackingInputs {
        PackingInputs {
            linear: self.packing_contact(),
            density: self.density,
            local_damping: self.local_damping.max(0.7),
            min_radius: self.min_radius,
            max_radius: self.max_radius,
            porosity: self.porosity,
            packing_friction: self.packing_friction,
            seed: self.seed,
        }
    }
}

/// Genesis from scratch: [`pack`], then [`bond`].
pub fn generate<S: Space>(
    material: &Material,
    shape: SpecimenShape,
    options: &GenesisOptions,
) -> Result<Specimen<S>> {
    bond(&pack(material, shape, options)?, material)
}

/// Genesis up to the bonds: balls placed, grown, settled, brought to the isotropic stress, floaters handled.
pub fn pack<S: Space>(
    material: &Material,
    shape: SpecimenShape,
    options: &GenesisOptions,
) -> Result<Packing<S>> {
    let clock = Instant::now();
    options.validate()?;
    material.linear.validate("micro.contact")?;
    crate::error::positive("micro.genesis_modulus", material.packing_modulus)?;
    material.bond.validate()?;
    let vessel = Vessel::<S>::new(shape)?;
    let mut rng = Rng::new(material.seed);
    let radii = draw_radii::<S>(material, &vessel, &mut rng)?;
    let positions = place(&vessel, &radii, &mut rng)?;

    let frictionless = material.packing_contact();
    let settings = Settings::<S> {
        local_damping: material.local_damping.max(0.7),
        linear: frictionless,
        ..Default::default()
    };
    let mut world = World::new(settings)?;
    world.set_threads(options.threads)?;
    for (x, &r) in positions.iter().zip(&radii) {
        world.add_ball(BallSpec::new(*x, START_SIZE * r, material.density))?;
    }
    for f in &vessel.faces {
        world.add_wall(Wall::new(f.point, f.normal, frictionless)?);
    }
    // Placed at random, neighbours in space would lie far apart in memory; every test of the specimen runs
    // on this order.
    world.sort_balls();

    let (stress, modulus) = (options.isotropic_stress, material.packing_modulus);
    // Kept only where a packing friction may be needed: a looser packing starts again from here.
    let placed = (material.packing_friction > 0.0).then(|| world.clone());
    expand(&mut world, &radii)?;
    settle(&mut world)?;
    install_isotropic_stress(&mut world, &vessel, stress, modulus, Install::Jammed)?;
    let mut grown = BTreeSet::new();
    let removed = hold_floaters_at_stress(&mut world, &vessel, stress, modulus, &mut grown)?;
    let mut packed = Packed {
        world,
        friction: 0.0,
        grown,
        removed,
    };
    if let Some(placed) = placed {
        if porosity_of(&packed.world, &vessel) < material.porosity - POROSITY_TOLERANCE {
            packed = compact_with_friction(placed, &radii, &vessel, stress, modulus, material)?;
        }
    }
    let Packed {
        world,
        friction: packing_friction,
        grown,
        removed: floaters_removed,
    } = packed;
    let floaters_grown = grown.len();
    if 2 * floaters_removed > radii.len() {
        return Err(Error::invalid(
            "micro.porosity",
            format!(
                "{} leaves most balls without contacts; choose a denser packing",
                material.porosity
            ),
        ));
    }
    let isotropic_stress = mean_face_stress(&world, &vessel);

    let counts = world.contacts_per_ball();
    let ball_contacts =
        counts.iter().map(|&c| c as usize).sum::<usize>() - world.wall_contact_count();
    let coordination = ball_contacts as f64 / world.balls().len() as f64;
    let report = GenesisReport {
        balls: world.balls().len(),
        porosity: porosity_of(&world, &vessel),
        packing_friction,
        target_porosity: material.porosity,
        coordination,
        floaters_grown,
        floaters_removed,
        isotropic_stress,
        bonds: 0,
        steps: world.steps(),
        wall_s: clock.elapsed().as_secs_f64(),
    };
    Ok(Packing {
        world,
        material: *material,
        options: *options,
        shape,
        report,
    })
}

/// Bonds a packing with `material`'s bonds and releases it from its vessel: the rest of genesis. The packing
/// stays as it was, for bonding again.
pub fn bond<S: Space>(packing: &Packing<S>, material: &Material) -> Result<Specimen<S>> {
    let clock = Instant::now();
    if packing.material.packing_inputs() != material.packing_inputs() {
        return Err(Error::invalid(
            "micro",
            "the packing was made with another contact stiffness, density, damping, size or seed",
        ));
    }
    material.bond.validate()?;
    let mut world = packing.world.clone();
    world.set_threads(packing.options.threads)?;
    world.set_bond_params(material.bond, material.seed ^ 0xB0D5)?;
    let mean_radius = world.balls().radius.iter().sum::<f64>() / world.balls().len() as f64;
    let bonds = world.install_bonds(packing.options.gap_tolerance * mean_radius)?;
    world.reset_contact_forces();
    release(&mut world, material)?;

    let report = GenesisReport {
        bonds,
        steps: world.steps(),
        wall_s: packing.report.wall_s + clock.elapsed().as_secs_f64(),
        ..packing.report
    };
    Ok(Specimen {
        world,
        report,
        shape: packing.shape,
    })
}

/// Radii uniform in `[R_min, R_max]`, as many as fill the vessel to the target porosity, then scaled together so
/// the solid volume is exactly `(1 - n) V`.
fn draw_radii<S: Space>(m: &Material, vessel: &Vessel<S>, rng: &mut Rng) -> Result<Vec<f64>> {
    if !(0.0..1.0).contains(&m.porosity) {
        return Err(Error::invalid("micro.porosity", "must lie in [0, 1)"));
    }
    crate::error::positive("micro.D_min", m.min_radius)?;
    if m.max_radius < m.min_radius {
        return Err(Error::invalid("micro.m_r", "D_max must not be below D_min"));
    }
    let d: Vec<f64> = vessel
        .faces
        .iter()
        .map(|f| -f.point.dot(f.normal))
        .collect();
    let target = (1.0 - m.porosity) * vessel.volume(&d);
    let mut radii = vec![];
    let mut solid = 0.0;
    while solid < target {
        let r = rng.range(m.min_radius, m.max_radius);
        solid += S::ball_volume(r);
        radii.push(r);
        if radii.len() > 5_000_000 {
            return Err(Error::invalid(
                "specimen",
                "more than 5 million balls: check D_min against the specimen size",
            ));
        }
    }
    let scale = (target / solid).powf(1.0 / S::DIM as f64);
    Ok(radii.into_iter().map(|r| r * scale).collect())
}

/// Random positions inside the vessel at which the balls, at `START_SIZE` of their radius, do not overlap.
fn place<S: Space>(vessel: &Vessel<S>, radii: &[f64], rng: &mut Rng) -> Result<Vec<S::V>> {
    let cell = 2.0 * START_SIZE * radii.iter().copied().fold(0.0, f64::max);
    let key = |x: S::V| cell_of::<S>(x, cell);
    let mut cells: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut placed: Vec<S::V> = Vec::with_capacity(radii.len());
    let half = vessel.bounding_half_extent();
    for (i, &r) in radii.iter().enumerate() {
        let r = START_SIZE * r;
        let mut attempts = 0;
        let x = loop {
            attempts += 1;
            if attempts > 10_000 {
                return Err(Error::invalid(
                    "micro.porosity",
                    "could not place the balls; the porosity is too low",
                ));
            }
            let x = S::V::from_fn(|_| rng.range(-half, half));
            if !vessel.contains(x, r) {
                continue;
            }
            let c = key(x);
            let clear = neighbour_cells::<S>(c).all(|n| {
                cells.get(&n).is_none_or(|list| {
                    list.iter()
                        .all(|&j| (placed[j] - x).norm() >= r + START_SIZE * radii[j])
                })
            });
            if clear {
                break x;
            }
        };
        cells.entry(key(x)).or_default().push(i);
        placed.push(x);
    }
    Ok(placed)
}

/// The grid cell of size `cell` that holds `x`.
fn cell_of<S: Space>(x: S::V, cell: f64) -> [i64; 3] {
    std::array::from_fn(|k| {
        if k < S::DIM {
            (x.get(k) / cell).floor() as i64
        } else {
            0
        }
    })
}

fn neighbour_cells<S: Space>(c: [i64; 3]) -> impl Iterator<Item = [i64; 3]> {
    let z = if S::DIM == 3 { -1..=1 } else { 0..=0 };
    z.flat_map(move |dz| {
        (-1..=1).flat_map(move |dy| (-1..=1).map(move |dx| [c[0] + dx, c[1] + dy, c[2] + dz]))
    })
}

/// Grows every ball from `START_SIZE` to its full radius in stages, cycling between them.
fn expand<S: Space>(world: &mut World<S>, radii: &[f64]) -> Result<()> {
    let ids = world.balls().id.clone();
    for stage in 1..=EXPANSION_STAGES {
        let f = START_SIZE + (1.0 - START_SIZE) * stage as f64 / EXPANSION_STAGES as f64;
        for (&id, &r) in ids.iter().zip(radii) {
            world.set_radius(id, f * r)?;
        }
        world.cycle(STEPS_PER_STAGE)?;
    }
    Ok(())
}

fn settle<S: Space>(world: &mut World<S>) -> Result<()> {
    let start = world.steps();
    while world.steps() - start < MAX_SETTLE_STEPS {
        world.cycle(200)?;
        if world.unbalanced_force_ratio() < EQUILIBRIUM {
            break;
        }
    }
    Ok(())
}

fn mean_face_stress<S: Space>(w: &World<S>, vessel: &Vessel<S>) -> f64 {
    let stresses = vessel
        .faces
        .iter()
        .zip(w.walls())
        .map(|(f, wall)| wall.normal_stress(f.area));
    vessel.tensor_mean(stresses)
}

/// How close to the isotropic stress an installation has to end.
#[derive(Clone, Copy, PartialEq)]
enum Install {
    /// Within 5% of it.
    Stress,
    /// At 95% of it or more where its first reading was below it: jammed, for the floater rounds to bring to the
    /// stress. From below, a frictionless packing this close to jamming keeps giving way: grown by a fraction of
    /// its elastic strain, it rearranges into a denser packing that carries less, and five 2D specimens of eight
    /// spent 40,000 steps there without reaching the stress. Jammed past it, after its floaters grew, it comes
    /// down to the stress in a few rounds. One that starts above the stress (a 3D packing expanded past
    /// jamming) is brought down to within 5%, as for `Stress`.
    Jammed,
}

/// P&C 2004's isotropic stress installation: the vessel stays put and all radii are scaled together until the
/// mean stress on its faces is the target. A wall servo would do the same job by moving the faces, but its
/// overshoot loosens the packing and changes the porosity the user asked for.
fn install_isotropic_stress<S: Space>(
    world: &mut World<S>,
    vessel: &Vessel<S>,
    stress: f64,
    modulus: f64,
    until: Install,
) -> Result<()> {
    let start = world.steps();
    let ids = world.balls().id.clone();
    let mut search = ScaleSearch::new(stress, modulus, is_frictional(world));
    let (mut scale, mut first_below) = (1.0, None);
    while world.steps() - start < MAX_SETTLE_STEPS {
        let now = static_face_stress(world, vessel, stress)?;
        let from_below = *first_below.get_or_insert(now < stress);
        let jammed = until == Install::Jammed && from_below && now > stress;
        if at_stress(now, stress) || jammed {
            break;
        }
        // A reading far past the modulus would ask the line through the last two for a scale below zero.
        let next = search.next(scale, now).clamp(0.5 * scale, 2.0 * scale);
        if until == Install::Jammed && next > MAX_INSTALL_GROWTH {
            let solid = (1.0 - porosity_of(world, vessel)) * (next / scale).powi(S::DIM as i32);
            return Err(Error::invalid(
                "micro.porosity",
                format!(
                    "the balls drawn for it would have to grow more than {MAX_INSTALL_GROWTH}-fold to carry \
                     the isotropic stress (to a porosity below {:.3}); choose a denser packing",
                    1.0 - solid
                ),
            ));
        }
        grow(world, &ids, next / scale)?;
        scale = next;
    }
    Ok(())
}

/// Whether the faces' `now` is within 5% of the isotropic `stress`.
fn at_stress(now: f64, stress: f64) -> bool {
    (now / stress - 1.0).abs() < 0.05
}

/// Where the next radius scale of an installation comes from: the last scales (relative to the radii it started
/// with) read below and above the target, and the last scale and stress read.
struct ScaleSearch {
    stress: f64,
    modulus: f64,
    /// The growth of a packing that has never carried load.
    loose_growth: f64,
    below: Option<f64>,
    above: Option<f64>,
    last: Option<(f64, f64)>,
    /// Readings in a row that carried nothing since one did (None while none has).
    idle: Option<i32>,
}

impl ScaleSearch {
    fn new(stress: f64, modulus: f64, frictional: bool) -> Self {
        let loose_growth = if frictional {
            FRICTIONAL_LOOSE_GROWTH
        } else {
            LOOSE_GROWTH
        };
        ScaleSearch {
            stress,
            modulus,
            loose_growth,
            below: None,
            above: None,
            last: None,
            idle: None,
        }
    }

    /// The scale to try after `scale` carried `now`.
    /// - A packing that carries load steps to the stress along the line through its last two readings, or,
    ///   without one, by half the growth that would close the gap if each contact's stress were E* times its
    ///   overlap over the ball radius.
    /// - One that has never carried load grows by the loose growth; one that carried some and let it go grows
    ///   by `REGAINING_GROWTH`'s doubling.
    /// - Once the stress lies between two scales, a step out of them, or into a packing that carries nothing,
    ///   takes their middle: such a packing gives up all its load at a shrink a few times its elastic strain.
    fn next(&mut self, scale: f64, now: f64) -> f64 {
        let (stress, strain) = (self.stress, self.stress / self.modulus);
        if now < stress {
            self.below = Some(scale);
        } else {
            self.above = Some(scale);
        }
        // Scales a tenth of the stress's strain apart with no answer between them: the packing rearranged, and
        // the one above no longer carries what it did.
        if let (Some(lo), Some(hi)) = (self.below, self.above) {
            if hi - lo < 0.1 * strain * lo {
                self.above = None;
            }
        }
        let carries = |s: f64| s >= LOOSE_STRESS * stress;
        let last = self.last.replace((scale, now));
        self.idle = match self.idle {
            _ if carries(now) => Some(0),
            None => None,
            Some(k) => Some(k + 1),
        };
        let full = scale * (stress - now) / self.modulus;
        let step = match last {
            Some((s0, r0)) if carries(now) && carries(r0) && now != r0 && scale != s0 => {
                let slope = (now - r0) / (scale - s0);
                // Read in a packing that rearranges, the line can point anywhere: its step is kept between
                // one and four times the growth that closes the gap.
                if slope > 0.0 {
                    scale
                        + ((stress - now) / slope).clamp(full.min(4.0 * full), full.max(4.0 * full))
                } else {
                    scale + 0.5 * full
                }
            }
            _ => scale + 0.5 * full,
        };
        let loose = match self.idle {
            None => self.loose_growth,
            Some(k) => (strain * 2f64.powi(k)).min(REGAINING_GROWTH.min(self.loose_growth)),
        };
        match (self.below, self.above) {
            (Some(lo), Some(hi)) if !carries(now) || step <= lo || step >= hi => 0.5 * (lo + hi),
            (_, None) if !carries(now) => scale * (1.0 + loose),
            _ => step,
        }
    }
}

/// The stress the faces carry once the balls have come to rest after their radii changed. Read while they
/// still move, it holds the growth's own pulse: a 2D packing short of jamming read half the stress 200 steps
/// after each growth, and nothing once left alone for 600. Rest is an unbalanced force below `EQUILIBRIUM`,
/// faces that carry next to nothing, or `MAX_READING_STEPS`.
fn static_face_stress<S: Space>(
    world: &mut World<S>,
    vessel: &Vessel<S>,
    stress: f64,
) -> Result<f64> {
    world.cycle(200)?;
    let start = world.steps();
    loop {
        let now = mean_face_stress(world, vessel);
        if world.unbalanced_force_ratio() < EQUILIBRIUM
            || now < 0.01 * stress
            || world.steps() - start >= MAX_READING_STEPS
        {
            return Ok(now);
        }
        world.cycle(100)?;
    }
}

/// Whether the balls are being packed with friction (see `compact_with_friction`).
fn is_frictional<S: Space>(world: &World<S>) -> bool {
    world.settings().linear.friction > 0.0
}

fn porosity_of<S: Space>(world: &World<S>, vessel: &Vessel<S>) -> f64 {
    let solid: f64 = world
        .balls()
        .radius
        .iter()
        .map(|&r| S::ball_volume(r))
        .sum();
    1.0 - solid / vessel.volume(&Vessel::distances(world.walls()))
}

/// A packing at the isotropic stress with its floaters handled, and the friction it was packed with.
struct Packed<S: Space> {
    world: World<S>,
    friction: f64,
    grown: BTreeSet<u64>,
    removed: usize,
}

/// Packs again from the placed balls for a target looser than frictionless balls jam at, the way YADE's
/// compaction by friction decrease does (Chareyre et al. 2002): grown with the material's packing friction,
/// the balls jam looser; each round then halves the friction and installs the stress again, so the packing
/// creeps denser, until a round ends within a quarter of the tolerance of the target. Each round's floaters are
/// handled on a copy, since growing and removing them moves the porosity by 0.01-0.03 either way (a frictional
/// packing has more rattlers); of the copies, the one closest to the target is the packing. Its friction stays
/// for the bonding: frictionless, the packing would collapse to jamming.
fn compact_with_friction<S: Space>(
    mut world: World<S>,
    radii: &[f64],
    vessel: &Vessel<S>,
    stress: f64,
    modulus: f64,
    material: &Material,
) -> Result<Packed<S>> {
    let target = material.porosity;
    let mut friction = material.packing_friction;
    set_packing_friction(&mut world, friction)?;
    expand(&mut world, radii)?;
    let mut best: Option<Packed<S>> = None;
    loop {
        settle(&mut world)?;
        install_isotropic_stress(&mut world, vessel, stress, modulus, Install::Jammed)?;
        let (mut copy, mut grown) = (world.clone(), BTreeSet::new());
        let removed = hold_floaters_at_stress(&mut copy, vessel, stress, modulus, &mut grown)?;
        let porosity = porosity_of(&copy, vessel);
        let done =
            porosity <= target + 0.25 * POROSITY_TOLERANCE || friction < MIN_PACKING_FRICTION;
        let miss = (porosity - target).abs();
        if best
            .as_ref()
            .is_none_or(|b| miss < (porosity_of(&b.world, vessel) - target).abs())
        {
            best = Some(Packed {
                world: copy,
                friction,
                grown,
                removed,
            });
        }
        if done {
            return Ok(best.expect("set on the first round"));
        }
        friction *= FRICTION_DECREASE;
        set_packing_friction(&mut world, friction)?;
    }
}

fn set_packing_friction<S: Space>(world: &mut World<S>, friction: f64) -> Result<()> {
    let mut settings = world.settings().clone();
    settings.linear.friction = friction;
    world.set_settings(settings)
}

/// Scales the radii of the balls `ids` by `factor`.
fn grow<S: Space>(world: &mut World<S>, ids: &[u64], factor: f64) -> Result<()> {
    for &id in ids {
        let r = world.balls().radius[world.balls().index_of(id)?];
        world.set_radius(id, r * factor)?;
    }
    Ok(())
}

/// The isotropic stress installed and every ball held by at least three contacts (two with friction). Frictionless
/// balls at so small a stress sit at their jamming point, where some are rattlers (4% of them in 2D): PFC grows
/// such floaters until they are held, but that presses the whole packing harder than the stress asked (1 to 3
/// times with each growth sized to the next neighbour, 3 to 5 times grown 0.3% a step). So the stress is installed
/// again after each growth round, by scaling every radius, which frees some of the floaters again, fewer each
/// round; after at most `FLOATER_ROUNDS_AT_STRESS` rounds, or once no more than `FLOATERS_LEFT` of the balls are
/// loose, the rest (up to `FLOATERS_REMOVED` of them) are removed. The rounds after that end with every ball held
/// at the stress, or after `FINAL_FLOATER_ROUNDS` with what they reached.
/// Returns how many grew and stayed, and how many went (those still loose after growing).
fn hold_floaters_at_stress<S: Space>(
    world: &mut World<S>,
    vessel: &Vessel<S>,
    stress: f64,
    modulus: f64,
    grown: &mut BTreeSet<u64>,
) -> Result<usize> {
    let strain = stress / modulus;
    let share = |w: &World<S>, loose: &[u64]| loose.len() as f64 / w.balls().len() as f64;
    // Most balls loose: the packing is too loose to hold and growth would not save it; the caller refuses it
    // once they are gone.
    let too_loose = |w: &World<S>, loose: &[u64]| share(w, loose) > 0.5;
    let mut loose = floaters(world);
    // The first round always runs: the installation before it stops once the packing is jammed.
    for round in 0..FLOATER_ROUNDS_AT_STRESS {
        if too_loose(world, &loose) || (round > 0 && share(world, &loose) <= FLOATERS_LEFT) {
            break;
        }
        grow_floaters(world, grown, strain)?;
        install_isotropic_stress(world, vessel, stress, modulus, Install::Stress)?;
        loose = floaters(world);
    }
    if too_loose(world, &loose) {
        return remove_balls(world, loose, grown);
    }
    // Removing more would leave holes (a specimen a few balls across can have 7% loose after every round):
    // those grow until held instead.
    let mut removed = 0;
    if share(world, &loose) <= FLOATERS_REMOVED {
        removed += remove_balls(world, loose, grown)?;
    }
    // A ball removed can leave a neighbour it held loose: that one grows rather than going too, or the
    // removals cascade through a small specimen (76 balls went down to 71 and no longer carried a joint test).
    // Taking balls out of a frictionless packing at so small a stress can also unjam it around the hole:
    // where growing alone does not hold the neighbours, the stress goes back in before they grow again, or
    // they go too, and theirs after them (seed 2 of the 2D 40 x 80 mm specimen lost a third of its balls).
    // Growing floaters presses the packing harder (two floaters of a 140-ball 2D specimen, grown 0.3% a
    // step, took it to 2.5x the stress), so the rounds end at the stress: installed again after the growth,
    // with what that frees grown once more and the rest removed.
    let pressed_right = |w: &World<S>| at_stress(mean_face_stress(w, vessel), stress);
    for _ in 0..FINAL_FLOATER_ROUNDS {
        grow_floaters(world, grown, strain)?;
        if floaters(world).is_empty() && pressed_right(world) {
            break;
        }
        install_isotropic_stress(world, vessel, stress, modulus, Install::Stress)?;
        if floaters(world).is_empty() {
            break;
        }
        grow_floaters(world, grown, strain)?;
        let loose = floaters(world);
        if loose.is_empty() && pressed_right(world) {
            break;
        }
        removed += remove_balls(world, loose, grown)?;
    }
    Ok(removed)
}

fn remove_balls<S: Space>(
    world: &mut World<S>,
    ids: Vec<u64>,
    grown: &mut BTreeSet<u64>,
) -> Result<usize> {
    for id in &ids {
        world.remove_ball(*id)?;
        grown.remove(id);
    }
    Ok(ids.len())
}

/// Balls with fewer than `FLOATER_CONTACTS` contacts, or with friction fewer than `FRICTIONAL_FLOATER_CONTACTS`.
fn floaters<S: Space>(w: &World<S>) -> Vec<u64> {
    let counts = w.contacts_per_ball();
    let held = if is_frictional(w) {
        FRICTIONAL_FLOATER_CONTACTS
    } else {
        FLOATER_CONTACTS
    };
    (0..counts.len())
        .filter(|&i| counts[i] < held)
        .map(|i| w.balls().id[i])
        .collect()
}

/// Floaters grow until they are held, as PFC's floater elimination does (growing keeps the porosity near its
/// target where removing them would not); adds those that grew to `grown`. Each step sizes the floaters at once
/// to press the nearest neighbour each does not touch by `strain`, the isotropic stress's elastic strain, and
/// lets them settle: grown 0.3% a step instead, floaters overshot their neighbours by up to 25 times that
/// strain, and the few of a round pressed a 300-ball 2D packing to 3-5 times the stress. The contacts a floater
/// has deepen by its whole growth (frictionless, it slides off them towards the new one), and two floaters
/// facing each other both close the gap between them; sized in turn, each against the radii of those before
/// it, 32 2D specimens took a quarter more steps and lost twice the balls.
fn grow_floaters<S: Space>(
    world: &mut World<S>,
    grown: &mut BTreeSet<u64>,
    strain: f64,
) -> Result<()> {
    // No floater grows past `FLOATER_GROWTH` times the largest ball: the sizes stay near those drawn.
    let largest = FLOATER_GROWTH * world.balls().max_radius();
    for _ in 0..FLOATER_GROWTH_ROUNDS {
        let loose = floaters(world);
        if loose.is_empty() {
            break;
        }
        for (&id, r) in loose
            .iter()
            .zip(touching_radii(world, &loose, largest, strain)?)
        {
            world.set_radius(id, r)?;
        }
        grown.extend(loose);
        world.cycle(100)?;
    }
    Ok(())
}

/// The radius at which each ball of `ids` presses the nearest neighbour (ball or face) it does not touch by
/// `strain`: at most `FLOATER_GROWTH` times its radius and `largest` (which no ball exceeds, so the result never
/// falls below the radius).
fn touching_radii<S: Space>(
    w: &World<S>,
    ids: &[u64],
    largest: f64,
    strain: f64,
) -> Result<Vec<f64>> {
    let b = w.balls();
    // Two balls no larger than `largest` that can touch have their centres within one cell.
    let cell = 2.0 * largest;
    let mut cells: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (j, &x) in b.position.iter().enumerate() {
        cells.entry(cell_of::<S>(x, cell)).or_default().push(j);
    }
    ids.iter()
        .map(|&id| {
            let i = b.index_of(id)?;
            let (x, r) = (b.position[i], b.radius[i]);
            let near_balls = neighbour_cells::<S>(cell_of::<S>(x, cell))
                .filter_map(|c| cells.get(&c))
                .flatten()
                .filter(|&&j| j != i)
                .map(|&j| (b.position[j] - x).norm() - b.radius[j]);
            let near_faces = w.walls().iter().filter_map(|f| f.distance_within(x, 0.0));
            let next = near_balls
                .chain(near_faces)
                .filter(|&d| d >= r)
                .fold(f64::INFINITY, f64::min);
            let most = (FLOATER_GROWTH * r).min(largest);
            Ok((next * (1.0 + strain)).min(most))
        })
        .collect()
}

/// Removes the vessel, restores friction, and lets the bonded sample relax.
fn release<S: Space>(world: &mut World<S>, m: &Material) -> Result<()> {
    while !world.walls().is_empty() {
        world.remove_wall(world.walls().len() - 1)?;
    }
    let settings = Settings {
        linear: m.linear,
        local_damping: m.local_damping,
        density_scaling: None,
        ..world.settings().clone()
    };
    world.set_settings(settings)?;
    world.cycle(200)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{D2, D3};

    /// Axial faces at `sigma_z`, the others at `sigma_r`: the mean stress the vessel reads.
    fn mean_of<S: Space>(shape: SpecimenShape, sigma_r: f64, sigma_z: f64) -> f64 {
        let vessel = Vessel::<S>::new(shape).unwrap();
        let axial = axis::<S>(S::DIM - 1);
        let stresses: Vec<f64> = vessel
            .faces
            .iter()
            .map(|f| {
                if f.normal.dot(axial).abs() > 0.5 {
                    sigma_z
                } else {
                    sigma_r
                }
            })
            .collect();
        vessel.tensor_mean(stresses.into_iter())
    }

    #[test]
    fn the_vessels_mean_stress_is_the_tensors_whatever_the_facet_count() {
        let cylinder = SpecimenShape::Cylinder {
            diameter: 0.05,
            height: 0.1,
        };
        let mean = mean_of::<D3>(cylinder, 1.0, 4.0);
        assert!(
            (mean - 2.0).abs() < 1e-12,
            "cylinder: {mean}, (2 sigma_r + sigma_z) / 3 = 2"
        );
        let prism = SpecimenShape::Prism {
            width: 0.05,
            depth: 0.03,
            height: 0.1,
        };
        let mean = mean_of::<D3>(prism, 1.0, 4.0);
        assert!((mean - 2.0).abs() < 1e-12, "prism: {mean}");
        let rectangle = SpecimenShape::Prism {
            width: 0.05,
            depth: 1.0,
            height: 0.1,
        };
        let mean = mean_of::<D2>(rectangle, 1.0, 4.0);
        assert!(
            (mean - 2.5).abs() < 1e-12,
            "rectangle: {mean}, (sigma_x + sigma_y) / 2 = 2.5"
        );
    }
}
