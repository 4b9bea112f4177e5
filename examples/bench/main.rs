//! Kernel throughput benchmark.
//!
//! Two 3D scenes exercise the two contact models at scale:
//! - `granular`: polydisperse spheres dropped from a loose lattice into a five-walled box and settled under
//!   gravity (not timed; soft contacts first, then stiffened to the scene's modulus), then timed at rest:
//!   linear contacts with friction and ball-wall contacts.
//! - `bonded`: an FCC block of equal touching spheres, parallel-bonded, squeezed between two platens at a
//!   constant strain rate: bonds plus the linear contacts that close under load.
//!
//! Run: `cargo run --release --example bench -- --scene granular --balls 20000 --steps 2000 --threads 1`.
//!
//! Figures reported:
//! - particle-steps/s = balls * steps / wall seconds;
//! - contact-steps/s  = (contacts + bonds) * steps / wall seconds, where `contacts` counts the touching
//!   ball-ball linear contacts (`World::contact_count`) and `bonds` the intact parallel bonds
//!   (`World::bond_count`), both read at the end of the timed run. Ball-wall contacts and Verlet-list pairs
//!   that are not touching are not counted, although the kernel evaluates them too.

mod lab;
mod peers;

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Parser, ValueEnum};
use rockdem::memory::Memory;
use rockdem::rng::Rng;
use rockdem::{
    BallSpec, BondParams, Joint, JointParams, JointRule, LinearParams, Settings, StageTimes,
    Strength, Vec3, Wall, World, D3,
};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum SceneKind {
    Granular,
    Bonded,
    /// The peers' S1: a settled granular packing read from `--input`.
    S1,
    /// The peers' S2: a bonded cylinder read from `--input`, loaded by its end layers.
    S2,
    /// A virtual uniaxial compression test of the specimen `--micro` describes.
    Ucs,
    /// A virtual direct shear test of the specimen `--micro` describes, cut by its joint.
    Shear,
}

impl SceneKind {
    fn name(self) -> &'static str {
        match self {
            SceneKind::Granular => "granular",
            SceneKind::Bonded => "bonded",
            SceneKind::S1 => "s1",
            SceneKind::S2 => "s2",
            SceneKind::Ucs => "ucs",
            SceneKind::Shear => "shear",
        }
    }
}

#[derive(Parser, Debug)]
#[command(about = "Throughput benchmark of the rockdem kernel (3D)")]
struct Args {
    /// Which scene to build and time.
    #[arg(long, value_enum)]
    scene: SceneKind,
    /// Number of balls (the bonded block rounds it to whole lattice layers).
    #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u64).range(2..=50_000_000))]
    balls: u64,
    /// Number of timed steps.
    #[arg(long, default_value_t = 2_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Threads of the world's pool.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1024))]
    threads: u64,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    json: bool,
    /// Seed of the radius, jitter and bond-strength draws.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Granular scene: most steps of the soft first settling stage.
    #[arg(long, default_value_t = 40_000)]
    settle_max_steps: u64,
    /// S1 and S2: the packing file (`../shared/bench/peers/common/s1_settled.txt`, `s2_cyl_typed.txt`).
    #[arg(long)]
    input: Option<PathBuf>,
    /// Untimed steps before the timed ones (default: 2000 for S1, whose contact history the peers rebuild
    /// first, else 1, which builds the neighbour lists).
    #[arg(long)]
    warmup: Option<u64>,
    /// Renumber the balls along a space-filling curve before running (World::sort_balls).
    #[arg(long)]
    sort: bool,
    /// Ucs and shear: the micro-parameter file of the specimen.
    #[arg(long)]
    micro: Option<PathBuf>,
    /// Ucs and shear: dimension of the specimen.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(2..=3))]
    dim: u64,
    /// Ucs: density scaling's quantile (LoadingOptions::density_scaling), or `off`; several, comma-separated,
    /// test the same specimen once each, so their results and times compare.
    #[arg(long, value_delimiter = ',', default_value = "off")]
    density_scaling: Vec<String>,
    /// Bonded scene: cut the block by this many horizontal MSJCM joints under Joint Sides Checking, evenly
    /// spaced between lattice layers, before the bonds go in (a pair across a joint is the joint's).
    #[arg(long, default_value_t = 0)]
    joints: usize,
    /// Run the hot loops' baseline copy where the CPU has AVX-512 (rockdem::cpu; no effect elsewhere).
    #[arg(long)]
    baseline: bool,
}

// ---- scene parameters -------------------------------------------------------------------------------------

const DENSITY: f64 = 2650.0;

/// Granular scene: radii uniform in [R_MIN, R_MAX], soft enough for a large timestep, stiff enough that
/// overlaps under the pile's weight stay far below a radius.
const R_MIN: f64 = 0.8e-3;
const R_MAX: f64 = 1.2e-3;
const GRANULAR_MODULUS: f64 = 1e8;
const GRANULAR_KAPPA: f64 = 1.0;
const GRANULAR_FRICTION: f64 = 0.5;
const GRAVITY: f64 = -9.81;
/// Lattice pitch of the granular pile, a little more than the largest diameter.
const CELL: f64 = 2.04 * R_MAX;
/// Lattice layers of the granular pile at the start.
const LAYERS: usize = 6;

/// Settling runs under gravity with the scene's friction and damping, but starts soft: under local damping
/// 0.7 a ball falls at 0.3 g and a loose pile creeps down for 1e5 to 1e6 steps at the scene's stiffness,
/// while at E* = 1e5 Pa the timestep is 30 times longer and the pile comes to rest in about 2e4 steps. The
/// modulus then steps up tenfold at a time to the scene's, each stage letting the pile relax again; the
/// overlaps shrink tenfold at each stage, so the released elastic energy stays far below `m g r`.
const SETTLE_MODULI: [f64; 4] = [1e5, 1e6, 1e7, GRANULAR_MODULUS];
/// Steps each stiffening stage runs at least and at most (the soft first stage is capped by
/// --settle-max-steps instead).
const STIFFEN_MIN_STEPS: u64 = 1_000;
const STIFFEN_MAX_STEPS: u64 = 5_000;
/// A stage ends when the mean kinetic energy per ball is below KE_TOL times `m g r` of a mean ball (a speed
/// of about 1.4 mm/s) and falling; "falling" keeps the first chunk, when the balls have only begun to drop
/// from rest, from counting as settled.
const KE_TOL: f64 = 1e-4;
const SETTLE_CHUNK: u64 = 500;

/// Bonded scene (Potyondy & Cundall 2004 style): Ebar = E*, equal kappa, lambda = 1, frictionless platens.
const BOND_RADIUS: f64 = 1e-3;
const BOND_MODULUS: f64 = 1e9;
const BOND_KAPPA: f64 = 2.5;
const BOND_TENSILE: f64 = 5e6;
const BOND_COHESION: f64 = 5e6;
const BOND_STD_FRACTION: f64 = 0.25;
const BONDED_FRICTION: f64 = 0.5;
const STRAIN_RATE: f64 = 0.05;
/// The block is about twice as tall as it is wide, like a laboratory UCS specimen.
const ASPECT: f64 = 2.0;
/// Touching lattice neighbours have a gap of zero up to rounding; this catches them and nothing else (the
/// next FCC neighbour shell is 0.83 radii away).
const BOND_GAP_TOLERANCE: f64 = 1e-6 * BOND_RADIUS;
const LOCAL_DAMPING: f64 = 0.7;

/// How many stress samples the bonded scene takes over the timed run.
const TRACE_POINTS: u64 = 10;

// ---- scenes -----------------------------------------------------------------------------------------------

/// A built scene: the world plus what the report needs to describe it.
struct Scene {
    world: World<D3>,
    /// Parameters shown in the report, as (name, value) pairs.
    params: Vec<(&'static str, f64)>,
    platens: Option<Platens>,
}

/// The bonded scene's loading platens and the block geometry that turns their force into stress and strain.
struct Platens {
    bottom: usize,
    top: usize,
    area: f64,
    height0: f64,
}

impl Platens {
    fn height(&self, w: &World<D3>) -> f64 {
        w.walls()[self.top].point.0[2] - w.walls()[self.bottom].point.0[2]
    }

    fn strain(&self, w: &World<D3>) -> f64 {
        (self.height0 - self.height(w)) / self.height0
    }

    fn top_stress(&self, w: &World<D3>) -> f64 {
        w.walls()[self.top].normal_stress(self.area)
    }

    fn bottom_stress(&self, w: &World<D3>) -> f64 {
        w.walls()[self.bottom].normal_stress(self.area)
    }
}

fn v3(x: f64, y: f64, z: f64) -> Vec3 {
    Vec3([x, y, z])
}

fn granular_scene(balls: usize, seed: u64) -> rockdem::Result<Scene> {
    let linear = LinearParams::new(GRANULAR_MODULUS, GRANULAR_KAPPA, GRANULAR_FRICTION);
    let settings = Settings::<D3> {
        gravity: v3(0.0, 0.0, GRAVITY),
        local_damping: LOCAL_DAMPING,
        linear,
        ..Default::default()
    };
    let mut world = World::new(settings)?;
    // Few layers and a wide box: the pile's settling time grows with the height its top layer falls.
    let side = ((balls as f64 / LAYERS as f64).sqrt().ceil() as usize).max(2);
    let mut rng = Rng::new(seed);
    for (x, r) in loose_lattice(balls, side, &mut rng) {
        world.add_ball(BallSpec::new(x, r, DENSITY))?;
    }
    let width = side as f64 * CELL;
    let walls = [
        (v3(0.0, 0.0, 0.0), v3(0.0, 0.0, 1.0)),
        (v3(0.0, 0.0, 0.0), v3(1.0, 0.0, 0.0)),
        (v3(width, 0.0, 0.0), v3(-1.0, 0.0, 0.0)),
        (v3(0.0, 0.0, 0.0), v3(0.0, 1.0, 0.0)),
        (v3(0.0, width, 0.0), v3(0.0, -1.0, 0.0)),
    ];
    for (point, normal) in walls {
        world.add_wall(Wall::new(point, normal, linear)?);
    }
    Ok(Scene {
        world,
        params: vec![
            ("radius_min_m", R_MIN),
            ("radius_max_m", R_MAX),
            ("density_kg_m3", DENSITY),
            ("contact_modulus_pa", GRANULAR_MODULUS),
            ("kappa", GRANULAR_KAPPA),
            ("contact_friction", GRANULAR_FRICTION),
            ("local_damping", LOCAL_DAMPING),
            ("gravity_z_m_s2", GRAVITY),
            ("box_width_m", width),
            ("lattice_cell_m", CELL),
        ],
        platens: None,
    })
}

/// Start positions and radii of the granular pile: a cubic lattice of pitch CELL, `side` sites a row and
/// LAYERS layers deep (the top layer partly filled), each ball jittered inside its own cell so that none
/// touches a neighbour or a wall.
fn loose_lattice(balls: usize, side: usize, rng: &mut Rng) -> Vec<(Vec3, f64)> {
    (0..balls)
        .map(|k| {
            let (i, j, layer) = (k % side, (k / side) % side, k / (side * side));
            let r = rng.range(R_MIN, R_MAX);
            let room = 0.5 * CELL - r;
            let mut centre = |c: usize| (c as f64 + 0.5) * CELL + rng.range(-room, room);
            (v3(centre(i), centre(j), centre(layer)), r)
        })
        .collect()
}

/// FCC sites `(i, j, k) * h` with `i + j + k` even and `h = sqrt(2) r`: each ball touches its 12 neighbours.
fn fcc_sites(nx: usize, ny: usize, nz: usize) -> impl Iterator<Item = (usize, usize, usize)> {
    (0..nz).flat_map(move |k| {
        (0..ny).flat_map(move |j| {
            (0..nx)
                .filter(move |i| (i + j + k) % 2 == 0)
                .map(move |i| (i, j, k))
        })
    })
}

/// Lattice dimensions whose block is about ASPECT times taller than wide and holds about `balls` sites.
fn fcc_dims(balls: usize) -> (usize, usize) {
    // Sites per half-cell box are about one half, so nx^2 * nz / 2 = balls with nz = ASPECT nx.
    let nx = ((2.0 * balls as f64 / ASPECT).cbrt().round() as usize).max(2);
    let nz = ((2.0 * balls as f64 / (nx * nx) as f64).round() as usize).max(2);
    (nx, nz)
}

/// Bonded scene's joints: as stiff per unit area as its bonds, the paper's closure rate B^J = 28.9 1/mm.
const JOINT_CLOSURE_RATE: f64 = 28.9e3;
const JOINT_FRICTION: f64 = 0.5;

/// `count` horizontal joints halfway between lattice layers, evenly spaced through the block's `nz` layers.
fn cut_joints(world: &mut World<D3>, count: usize, nz: usize, h: f64) -> rockdem::Result<()> {
    if count >= nz {
        return Err(rockdem::Error::invalid(
            "joints",
            format!("{count} joints do not fit between the block's {nz} layers"),
        ));
    }
    let stiffness = BOND_MODULUS / (2.0 * BOND_RADIUS);
    let params = JointParams::new(
        stiffness,
        JOINT_CLOSURE_RATE,
        stiffness / BOND_KAPPA,
        JOINT_FRICTION,
    );
    world.set_joint_rule(JointRule::Jsc)?;
    for m in 1..=count {
        let layer = m * nz / (count + 1);
        let z = (layer as f64 - 0.5) * h;
        world.add_joint(Joint::new(
            v3(0.0, 0.0, z),
            v3(0.0, 0.0, 1.0),
            None,
            params,
        )?)?;
    }
    Ok(())
}

fn bonded_scene(balls: usize, joints: usize, seed: u64) -> rockdem::Result<Scene> {
    let r = BOND_RADIUS;
    let linear = LinearParams::new(BOND_MODULUS, BOND_KAPPA, BONDED_FRICTION);
    let settings = Settings::<D3> {
        local_damping: LOCAL_DAMPING,
        linear,
        ..Default::default()
    };
    let mut world = World::new(settings)?;
    let (nx, nz) = fcc_dims(balls);
    let h = std::f64::consts::SQRT_2 * r;
    for (i, j, k) in fcc_sites(nx, nx, nz) {
        let x = v3(i as f64 * h, j as f64 * h, k as f64 * h);
        world.add_ball(BallSpec::new(x, r, DENSITY))?;
    }
    cut_joints(&mut world, joints, nz, h)?;
    let strength = |mean: f64| Strength {
        mean,
        std: BOND_STD_FRACTION * mean,
    };
    let bond = BondParams {
        modulus: BOND_MODULUS,
        stiffness_ratio: BOND_KAPPA,
        radius_multiplier: 1.0,
        tensile: strength(BOND_TENSILE),
        cohesion: strength(BOND_COHESION),
        friction_angle: 0.0,
    };
    world.set_bond_params(bond, seed)?;
    world.install_bonds(BOND_GAP_TOLERANCE)?;

    // Platens touch the outermost layers (gap zero) and close at the strain rate, each at half the speed.
    let top_z = (nz - 1) as f64 * h + r;
    let height0 = top_z + r;
    let speed = 0.5 * STRAIN_RATE * height0;
    let platen = LinearParams::new(BOND_MODULUS, BOND_KAPPA, 0.0);
    let mut bottom = Wall::new(v3(0.0, 0.0, -r), v3(0.0, 0.0, 1.0), platen)?;
    bottom.set_velocity(v3(0.0, 0.0, speed))?;
    let mut top = Wall::new(v3(0.0, 0.0, top_z), v3(0.0, 0.0, -1.0), platen)?;
    top.set_velocity(v3(0.0, 0.0, -speed))?;
    let bottom = world.add_wall(bottom);
    let top = world.add_wall(top);
    let width = (nx - 1) as f64 * h + 2.0 * r;
    Ok(Scene {
        world,
        params: vec![
            ("radius_m", r),
            ("density_kg_m3", DENSITY),
            ("contact_modulus_pa", BOND_MODULUS),
            ("bond_modulus_pa", BOND_MODULUS),
            ("kappa", BOND_KAPPA),
            ("bond_radius_multiplier", 1.0),
            ("tensile_mean_pa", BOND_TENSILE),
            ("cohesion_mean_pa", BOND_COHESION),
            ("strength_std_fraction", BOND_STD_FRACTION),
            ("bond_friction_angle_rad", 0.0),
            ("contact_friction", BONDED_FRICTION),
            ("platen_friction", 0.0),
            ("local_damping", LOCAL_DAMPING),
            ("strain_rate_1_s", STRAIN_RATE),
            ("platen_speed_m_s", speed),
            ("block_width_m", width),
            ("block_height_m", height0),
            ("joints", joints as f64),
        ],
        platens: Some(Platens {
            bottom,
            top,
            area: width * width,
            height0,
        }),
    })
}

// ---- settling ---------------------------------------------------------------------------------------------

struct Settling {
    /// (modulus, steps) of each stage.
    stages: Vec<(f64, u64)>,
    ke_per_ball: f64,
    force_ratio: f64,
    /// Whether the last stage met the kinetic-energy test rather than its step cap.
    converged: bool,
    seconds: f64,
}

impl Settling {
    fn steps(&self) -> u64 {
        self.stages.iter().map(|s| s.1).sum()
    }
}

/// Mean |contact force + weight| over the mean weight: zero in static equilibrium, one in free fall.
fn unbalanced_force_ratio(w: &World<D3>) -> f64 {
    let b = w.balls();
    let g = w.settings().gravity;
    let (mut unbalanced, mut weight) = (0.0, 0.0);
    for i in 0..b.len() {
        let f = b.force[i] + b.external_force[i] + g * b.mass[i];
        unbalanced += norm(f);
        weight += b.mass[i] * norm(g);
    }
    if weight > 0.0 {
        unbalanced / weight
    } else {
        0.0
    }
}

fn norm(v: Vec3) -> f64 {
    v.0.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Sets E* of the ball-ball contacts and of every wall.
fn set_contact_modulus(w: &mut World<D3>, modulus: f64) -> rockdem::Result<()> {
    let mut settings = w.settings().clone();
    settings.linear.modulus = modulus;
    w.set_settings(settings)?;
    for k in 0..w.walls().len() {
        w.wall_mut(k)?.contact.modulus = modulus;
    }
    Ok(())
}

/// Cycles in chunks until the kinetic energy per ball is below `ke_limit` and falling, or `max_steps` have
/// run; returns the steps run and whether the energy test was met.
fn relax(
    w: &mut World<D3>,
    ke_limit: f64,
    min_steps: u64,
    max_steps: u64,
) -> rockdem::Result<(u64, bool)> {
    let n = w.balls().len().max(1) as f64;
    let mut steps = 0;
    let mut previous = f64::INFINITY;
    loop {
        let ke = w.kinetic_energy() / n;
        let settled = steps >= min_steps.max(1) && ke < ke_limit && ke < previous;
        if settled || steps >= max_steps {
            return Ok((steps, settled));
        }
        previous = ke;
        let chunk = SETTLE_CHUNK.min(max_steps - steps);
        w.cycle(chunk)?;
        steps += chunk;
    }
}

/// Settles the pile through the SETTLE_MODULI stages and leaves it at the scene's modulus.
fn settle(w: &mut World<D3>, soft_max_steps: u64) -> rockdem::Result<Settling> {
    let b = w.balls();
    let n = b.len().max(1) as f64;
    let mean_mass = b.mass.iter().sum::<f64>() / n;
    let mean_radius = b.radius.iter().sum::<f64>() / n;
    let ke_limit = KE_TOL * mean_mass * GRAVITY.abs() * mean_radius;
    let clock = Instant::now();
    let mut stages = vec![];
    let mut converged = false;
    for (k, &modulus) in SETTLE_MODULI.iter().enumerate() {
        set_contact_modulus(w, modulus)?;
        let (min, max) = if k == 0 {
            (0, soft_max_steps)
        } else {
            (STIFFEN_MIN_STEPS, STIFFEN_MAX_STEPS)
        };
        let (steps, met) = relax(w, ke_limit, min, max)?;
        stages.push((modulus, steps));
        converged = met;
    }
    Ok(Settling {
        stages,
        ke_per_ball: w.kinetic_energy() / n,
        force_ratio: unbalanced_force_ratio(w),
        converged,
        seconds: clock.elapsed().as_secs_f64(),
    })
}

// ---- the timed run ----------------------------------------------------------------------------------------

/// One stress sample of the bonded scene.
struct Sample {
    step: u64,
    strain: f64,
    stress: f64,
}

struct Measurement {
    seconds: f64,
    stages: StageTimes,
    samples: Vec<Sample>,
    /// Change of `thread_times` over the timed run, where the platform reports it.
    cpu: Option<ThreadTimes>,
}

/// Seconds this process's threads spent on a core and runnable but waiting for one, summed over threads.
/// The wait is what other processes on a shared machine cost the run, so a reader can tell a slow kernel
/// from a busy machine.
#[derive(Clone, Copy, Debug)]
struct ThreadTimes {
    running: f64,
    waiting: f64,
}

/// Sums the first two fields (nanoseconds on a core, nanoseconds waiting in the run queue) of every thread's
/// `/proc/self/task/*/schedstat`; `None` where that file does not exist (not Linux, or no schedstats).
fn thread_times() -> Option<ThreadTimes> {
    let mut t = ThreadTimes {
        running: 0.0,
        waiting: 0.0,
    };
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let text = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        let mut fields = text.split_whitespace().map(|f| f.parse::<f64>().ok());
        t.running += fields.next()?? * 1e-9;
        t.waiting += fields.next()?? * 1e-9;
    }
    Some(t)
}

/// `VmHWM` of `/proc/self/status` in bytes: the most memory the process has held resident.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

fn stage_delta(after: StageTimes, before: StageTimes) -> StageTimes {
    StageTimes {
        timestep: after.timestep.saturating_sub(before.timestep),
        motion: after.motion.saturating_sub(before.motion),
        walls: after.walls.saturating_sub(before.walls),
        detection: after.detection.saturating_sub(before.detection),
        forces: after.forces.saturating_sub(before.forces),
        gather: after.gather.saturating_sub(before.gather),
        servo: after.servo.saturating_sub(before.servo),
    }
}

/// Times `steps` steps. The bonded scene runs them in TRACE_POINTS chunks to sample the platen stress; reading
/// two walls between chunks costs nothing next to a chunk.
fn run_timed(scene: &mut Scene, steps: u64) -> rockdem::Result<Measurement> {
    let w = &mut scene.world;
    let chunks = if scene.platens.is_some() {
        TRACE_POINTS.min(steps)
    } else {
        1
    };
    let before = w.stage_times();
    let cpu_before = thread_times();
    let mut samples = vec![];
    let mut seconds = 0.0;
    let mut done = 0;
    for c in 0..chunks {
        let target = steps * (c + 1) / chunks;
        let clock = Instant::now();
        w.cycle(target - done)?;
        seconds += clock.elapsed().as_secs_f64();
        done = target;
        if let Some(p) = &scene.platens {
            samples.push(Sample {
                step: done,
                strain: p.strain(w),
                stress: p.top_stress(w),
            });
        }
    }
    let cpu = match (cpu_before, thread_times()) {
        (Some(a), Some(b)) => Some(ThreadTimes {
            running: b.running - a.running,
            waiting: b.waiting - a.waiting,
        }),
        _ => None,
    };
    Ok(Measurement {
        seconds,
        stages: stage_delta(w.stage_times(), before),
        samples,
        cpu,
    })
}

// ---- report -----------------------------------------------------------------------------------------------

struct Report {
    scene: SceneKind,
    threads: u64,
    balls: usize,
    contacts: usize,
    bonds: usize,
    joint_contacts: usize,
    breaks: usize,
    steps: u64,
    seconds: f64,
    timestep: f64,
    critical_timestep: f64,
    stages: [(&'static str, f64); 7],
    params: Vec<(&'static str, f64)>,
    settling: Option<Settling>,
    samples: Vec<Sample>,
    cpu: Option<ThreadTimes>,
    /// Top and bottom platen stress at the end, bonded scene only.
    platen_stress: Option<(f64, f64)>,
    /// The process's peak resident memory, where the platform reports it.
    peak_rss: Option<u64>,
    /// What the world holds, store by store, at the end.
    memory: Memory,
    /// A hash of the balls' positions, velocities and spins at the end, bit for bit: two builds that claim
    /// the same results must print the same.
    digest: u64,
}

/// FNV-1a over the bits of every ball's position, velocity and spin, in ball order.
fn state_digest(w: &World<D3>) -> u64 {
    let b = w.balls();
    let bytes: Vec<u8> = (0..b.len())
        .flat_map(|i| {
            let (x, v, s) = (b.position[i], b.velocity[i], b.spin[i]);
            (0..3).flat_map(move |k| [x.0[k], v.0[k], s.0[k]])
        })
        .flat_map(|x: f64| x.to_bits().to_le_bytes())
        .collect();
    rockdem::checkpoint::fnv1a(&bytes)
}

/// The seven stages of the cycle in seconds, in their order.
fn stage_seconds(s: StageTimes) -> [(&'static str, f64); 7] {
    let secs = |d: Duration| d.as_secs_f64();
    [
        ("timestep", secs(s.timestep)),
        ("motion", secs(s.motion)),
        ("walls", secs(s.walls)),
        ("detection", secs(s.detection)),
        ("forces", secs(s.forces)),
        ("gather", secs(s.gather)),
        ("servo", secs(s.servo)),
    ]
}

impl Report {
    fn new(scene: &Scene, args: &Args, m: Measurement, settling: Option<Settling>) -> Self {
        let w = &scene.world;
        Report {
            scene: args.scene,
            threads: args.threads,
            balls: w.balls().len(),
            contacts: w.contact_count(),
            bonds: w.bond_count(),
            joint_contacts: w.joint_contact_count(),
            breaks: w.breaks().len(),
            steps: args.steps,
            seconds: m.seconds,
            timestep: w.timestep(),
            critical_timestep: w.critical_timestep().0,
            stages: stage_seconds(m.stages),
            params: scene.params.clone(),
            settling,
            samples: m.samples,
            cpu: m.cpu,
            platen_stress: scene
                .platens
                .as_ref()
                .map(|p| (p.top_stress(w), p.bottom_stress(w))),
            peak_rss: peak_rss(),
            memory: w.memory(),
            digest: state_digest(w),
        }
    }

    fn particle_rate(&self) -> f64 {
        self.balls as f64 * self.steps as f64 / self.seconds
    }

    fn contact_rate(&self) -> f64 {
        (self.contacts + self.bonds) as f64 * self.steps as f64 / self.seconds
    }

    /// Wall time outside the seven stages (the loop itself, stage clocks, the bonded scene's sampling).
    fn unaccounted(&self) -> f64 {
        self.seconds - self.stages.iter().map(|s| s.1).sum::<f64>()
    }

    /// The seven stages and the unaccounted rest, which add up to the wall time.
    fn stage_rows(&self) -> Vec<(&'static str, f64)> {
        let mut rows = self.stages.to_vec();
        rows.push(("unaccounted", self.unaccounted()));
        rows
    }

    fn percent(&self, t: f64) -> f64 {
        100.0 * t / self.seconds
    }

    fn text(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(o, "scene              {}", self.scene.name());
        for (name, value) in &self.params {
            let _ = writeln!(o, "  {name:<24} {value:.4e}");
        }
        if let Some(s) = &self.settling {
            let state = if s.converged {
                "at rest"
            } else {
                "step cap reached"
            };
            let ramp: Vec<String> = s
                .stages
                .iter()
                .map(|(e, n)| format!("{n} at E* {e:.0e} Pa"))
                .collect();
            let _ = writeln!(
                o,
                "settling           {} steps in {:.1} s, not timed ({}; {state}): KE/ball {:.3e} J, unbalanced force ratio {:.3e}",
                s.steps(),
                s.seconds,
                ramp.join(", "),
                s.ke_per_ball,
                s.force_ratio
            );
        }
        let _ = writeln!(o, "threads            {}", self.threads);
        let _ = writeln!(o, "hot loops          {}", hot_copy());
        let _ = writeln!(o, "balls              {}", self.balls);
        let _ = writeln!(
            o,
            "contacts           {}  (touching ball-ball, at the end)",
            self.contacts
        );
        let _ = writeln!(
            o,
            "bonds              {}  (intact, at the end; {} broke)",
            self.bonds, self.breaks
        );
        if self.joint_contacts > 0 {
            let _ = writeln!(
                o,
                "joint contacts     {}  (listed smooth-joint pairs, touching or within the skin, at the end)",
                self.joint_contacts
            );
        }
        let _ = writeln!(o, "steps              {}", self.steps);
        let _ = writeln!(o, "wall seconds       {:.3}", self.seconds);
        let _ = writeln!(
            o,
            "particle-steps/s   {:.4e}  (balls * steps / s)",
            self.particle_rate()
        );
        let _ = writeln!(
            o,
            "contact-steps/s    {:.4e}  ((contacts + bonds) * steps / s)",
            self.contact_rate()
        );
        let _ = writeln!(
            o,
            "timestep           {:.4e} s  (critical {:.4e} s)",
            self.timestep, self.critical_timestep
        );
        if let Some(c) = self.cpu {
            let _ = writeln!(
                o,
                "thread time        {:.3} s on a core, {:.3} s runnable but waiting for one (other load)",
                c.running, c.waiting
            );
        }
        if let Some(b) = self.peak_rss {
            let _ = writeln!(
                o,
                "peak memory        {:.1} MiB resident",
                b as f64 / 1048576.0
            );
        }
        let _ = writeln!(o, "state digest       {:016x}", self.digest);
        let _ = writeln!(
            o,
            "memory held        {:.1} MiB: records x bytes each",
            self.memory.bytes() as f64 / 1048576.0
        );
        for (name, s) in self.memory.stores() {
            let _ = writeln!(o, "  {name:<16} {:>10} x {:.1}", s.records, s.per_record());
        }
        let _ = writeln!(o, "stage times        seconds      % of wall");
        for (name, t) in self
            .stages
            .iter()
            .chain([&("unaccounted", self.unaccounted())])
        {
            let _ = writeln!(o, "  {name:<16} {t:>10.4} {:>10.1}", self.percent(*t));
        }
        if !self.samples.is_empty() {
            let _ = writeln!(
                o,
                "platen trace       step     strain        top stress [Pa]  secant modulus [Pa]"
            );
            for s in &self.samples {
                let _ = writeln!(
                    o,
                    "  {:>20} {:>12.4e} {:>16.4e} {:>16.4e}",
                    s.step,
                    s.strain,
                    s.stress,
                    s.stress / s.strain
                );
            }
        }
        if let Some((top, bottom)) = self.platen_stress {
            let _ = writeln!(
                o,
                "platen stress      top {top:.4e} Pa, bottom {bottom:.4e} Pa (end)"
            );
        }
        o
    }

    fn json(&self) -> String {
        let mut o = String::from("{");
        let _ = write!(o, "\"scene\":\"{}\"", self.scene.name());
        let _ = write!(o, ",\"threads\":{}", self.threads);
        let _ = write!(o, ",\"hot_loops\":\"{}\"", hot_copy());
        let _ = write!(o, ",\"balls\":{}", self.balls);
        let _ = write!(o, ",\"contacts\":{}", self.contacts);
        let _ = write!(o, ",\"bonds\":{}", self.bonds);
        let _ = write!(o, ",\"joint_contacts\":{}", self.joint_contacts);
        let _ = write!(o, ",\"broken_bonds\":{}", self.breaks);
        let _ = write!(o, ",\"steps\":{}", self.steps);
        let _ = write!(o, ",\"wall_seconds\":{}", num(self.seconds));
        let _ = write!(o, ",\"particle_steps_per_s\":{}", num(self.particle_rate()));
        let _ = write!(o, ",\"contact_steps_per_s\":{}", num(self.contact_rate()));
        let _ = write!(o, ",\"timestep_s\":{}", num(self.timestep));
        let _ = write!(
            o,
            ",\"critical_timestep_s\":{}",
            num(self.critical_timestep)
        );
        if let Some(c) = self.cpu {
            let _ = write!(
                o,
                ",\"thread_running_s\":{},\"thread_waiting_s\":{}",
                num(c.running),
                num(c.waiting)
            );
        }
        if let Some(b) = self.peak_rss {
            let _ = write!(o, ",\"peak_rss_bytes\":{b}");
        }
        let _ = write!(o, ",\"state_digest\":\"{:016x}\"", self.digest);
        o.push_str(",\"memory\":{");
        for (k, (name, s)) in self.memory.stores().into_iter().enumerate() {
            let sep = if k == 0 { "" } else { "," };
            let _ = write!(
                o,
                "{sep}\"{name}\":{{\"records\":{},\"bytes\":{}}}",
                s.records, s.bytes
            );
        }
        o.push('}');
        o.push_str(",\"stages\":{");
        for (k, (name, t)) in self.stage_rows().into_iter().enumerate() {
            let sep = if k == 0 { "" } else { "," };
            let _ = write!(
                o,
                "{sep}\"{name}\":{{\"seconds\":{},\"percent\":{}}}",
                num(t),
                num(self.percent(t))
            );
        }
        o.push_str("},\"params\":{");
        for (k, (name, value)) in self.params.iter().enumerate() {
            let sep = if k == 0 { "" } else { "," };
            let _ = write!(o, "{sep}\"{name}\":{}", num(*value));
        }
        o.push('}');
        if let Some(s) = &self.settling {
            let stages: Vec<String> = s
                .stages
                .iter()
                .map(|(e, n)| format!("{{\"modulus_pa\":{},\"steps\":{n}}}", num(*e)))
                .collect();
            let _ = write!(
                o,
                ",\"settling\":{{\"steps\":{},\"seconds\":{},\"converged\":{},\"ke_per_ball_j\":{},\"force_ratio\":{},\"stages\":[{}]}}",
                s.steps(),
                num(s.seconds),
                s.converged,
                num(s.ke_per_ball),
                num(s.force_ratio),
                stages.join(",")
            );
        }
        if !self.samples.is_empty() {
            o.push_str(",\"platen_trace\":[");
            for (k, s) in self.samples.iter().enumerate() {
                let sep = if k == 0 { "" } else { "," };
                let _ = write!(
                    o,
                    "{sep}{{\"step\":{},\"strain\":{},\"top_stress_pa\":{}}}",
                    s.step,
                    num(s.strain),
                    num(s.stress)
                );
            }
            o.push(']');
        }
        if let Some((top, bottom)) = self.platen_stress {
            let _ = write!(
                o,
                ",\"top_platen_stress_pa\":{},\"bottom_platen_stress_pa\":{}",
                num(top),
                num(bottom)
            );
        }
        o.push('}');
        o
    }
}

/// A JSON number; JSON has no NaN or infinity, so those become null.
fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:e}")
    } else {
        "null".into()
    }
}

/// Which copy of the kernel's hot loops the bench's worlds run (`rockdem::cpu`; all are made after `main`
/// sets it).
fn hot_copy() -> &'static str {
    rockdem::cpu::HotCopy::default_for_new_worlds().name()
}

// ---- main -------------------------------------------------------------------------------------------------

fn run(args: &Args) -> rockdem::Result<Report> {
    let balls = usize::try_from(args.balls)
        .map_err(|_| rockdem::Error::invalid("balls", "too many for this platform"))?;
    let threads = usize::try_from(args.threads)
        .map_err(|_| rockdem::Error::invalid("threads", "too many for this platform"))?;
    let input = || {
        args.input
            .as_deref()
            .ok_or_else(|| rockdem::Error::invalid("input", "this scene reads --input FILE"))
    };
    if args.joints > 0 && args.scene != SceneKind::Bonded {
        return Err(rockdem::Error::invalid(
            "joints",
            "only the bonded scene is cut by joints",
        ));
    }
    let mut scene = match args.scene {
        SceneKind::Granular => granular_scene(balls, args.seed)?,
        SceneKind::Bonded => bonded_scene(balls, args.joints, args.seed)?,
        SceneKind::S1 => peers::s1_scene(input()?)?,
        SceneKind::S2 => peers::s2_scene(input()?, args.seed)?,
        SceneKind::Ucs | SceneKind::Shear => {
            return Err(rockdem::Error::invalid(
                "scene",
                "a virtual test has no world scene",
            ))
        }
    };
    scene.world.set_threads(threads)?;
    if args.sort {
        scene.world.sort_balls();
    }
    let settling = match args.scene {
        SceneKind::Granular => Some(settle(&mut scene.world, args.settle_max_steps)?),
        // Untimed steps build the neighbour lists (and for S1 the contact history, as the peers do).
        _ => {
            let default = if args.scene == SceneKind::S1 { 2000 } else { 1 };
            scene.world.cycle(args.warmup.unwrap_or(default).max(1))?;
            None
        }
    };
    let measurement = run_timed(&mut scene, args.steps)?;
    Ok(Report::new(&scene, args, measurement, settling))
}

fn main() -> ExitCode {
    let args = Args::parse();
    rockdem::cpu::allow_wide_registers(!args.baseline);
    let report = match args.scene {
        SceneKind::Ucs | SceneKind::Shear => lab::run(&args),
        _ => run(&args).map(|r| if args.json { r.json() + "\n" } else { r.text() }),
    };
    match report {
        Ok(text) => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("bench: {e}");
            ExitCode::FAILURE
        }
    }
}
