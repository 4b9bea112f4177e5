//! `rd_world`: a 2D or 3D world behind one opaque handle, its contact-model parameters, balls, walls, bonds,
//! the cycle, and bulk state access for coupled hosts (joints are in `joint.rs`).

use std::ffi::c_char;

use super::{
    array_in, array_out, borrow, borrow_mut, c_str, check_length, copy_list, dispatch, embed,
    embed_rotation, free_handle, guard, new_handle, rd_status, struct_size, vector_in, vectors_in,
    vectors_out, versioned_in, write, FfiError, FfiResult, Versioned,
};
use crate::ball::{BallSpec, Balls, Fixity};
use crate::contact::linear::LinearParams;
use crate::contact::parallel_bond::{BondParams, BreakMode, Strength};
use crate::contact::smooth_joint::JointParams;
use crate::error::Result;
use crate::space::{Space, Vector, D2, D3};
use crate::wall::Wall;
use crate::world::{Settings, World};

/// A world of balls and walls, 2D or 3D as chosen by `rd_world_new`.
pub struct rd_world {
    pub(crate) inner: AnyWorld,
    /// The smooth-joint parameters of the joints added from now on (rd_world_set_smooth_joint).
    pub(crate) joint_params: Option<JointParams>,
}

impl rd_world {
    pub(crate) fn new(inner: AnyWorld) -> Self {
        rd_world {
            inner,
            joint_params: None,
        }
    }
}

pub(crate) enum AnyWorld {
    D2(World<D2>),
    D3(World<D3>),
}

/// The linear contact model (PFC "linear"): a normal spring without tension, a shear spring capped by Coulomb
/// friction, and normal and shear dashpots. Stiffnesses follow from the deformability method,
/// `k_n = E* A / L`, `k_s = k_n / kappa*` (A = 2R in 2D, pi R^2 in 3D, R the smaller radius; L = R1 + R2).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_linear_params {
    /// sizeof(rd_linear_params), set by rd_linear_params_default.
    pub struct_size: u32,
    /// Effective modulus E* [Pa].
    pub modulus: f64,
    /// Normal-to-shear stiffness ratio kappa*.
    pub stiffness_ratio: f64,
    /// Coefficient of friction mu.
    pub friction: f64,
    /// Critical damping ratio of the normal dashpot (0 = none).
    pub normal_damping: f64,
    /// Critical damping ratio of the shear dashpot (0 = none).
    pub shear_damping: f64,
}

impl Versioned for rd_linear_params {}

impl From<LinearParams> for rd_linear_params {
    fn from(p: LinearParams) -> Self {
        rd_linear_params {
            struct_size: struct_size::<Self>(),
            modulus: p.modulus,
            stiffness_ratio: p.stiffness_ratio,
            friction: p.friction,
            normal_damping: p.normal_damping,
            shear_damping: p.shear_damping,
        }
    }
}

impl From<&rd_linear_params> for LinearParams {
    fn from(p: &rd_linear_params) -> Self {
        LinearParams {
            modulus: p.modulus,
            stiffness_ratio: p.stiffness_ratio,
            friction: p.friction,
            normal_damping: p.normal_damping,
            shear_damping: p.shear_damping,
        }
    }
}

/// The linear parallel bond (Potyondy & Cundall 2004): an elastic beam of radius `lambda min(R1, R2)` that
/// breaks in tension at its tensile strength or in shear at `c + sigma tan(phi)`. Strengths are drawn per bond
/// from normal distributions (draws at or below zero are redrawn).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_bond_params {
    /// sizeof(rd_bond_params), set by rd_bond_params_default.
    pub struct_size: u32,
    /// Bond modulus Ebar [Pa].
    pub modulus: f64,
    /// Normal-to-shear stiffness ratio kappabar.
    pub stiffness_ratio: f64,
    /// Radius multiplier lambda.
    pub radius_multiplier: f64,
    /// Tensile strength: mean and standard deviation [Pa].
    pub tensile_mean: f64,
    pub tensile_std: f64,
    /// Cohesion: mean and standard deviation [Pa].
    pub cohesion_mean: f64,
    pub cohesion_std: f64,
    /// Friction angle phibar [rad], below pi/2.
    pub friction_angle_rad: f64,
}

impl Versioned for rd_bond_params {}

impl From<&rd_bond_params> for BondParams {
    fn from(p: &rd_bond_params) -> Self {
        BondParams {
            modulus: p.modulus,
            stiffness_ratio: p.stiffness_ratio,
            radius_multiplier: p.radius_multiplier,
            tensile: Strength {
                mean: p.tensile_mean,
                std: p.tensile_std,
            },
            cohesion: Strength {
                mean: p.cohesion_mean,
                std: p.cohesion_std,
            },
            friction_angle: p.friction_angle_rad,
        }
    }
}

/// A touching ball-ball contact.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_contact {
    pub ball_a: u64,
    pub ball_b: u64,
    /// Force on ball_b [N] (ball_a gets its negative).
    pub force: [f64; 3],
    /// Contact point [m].
    pub point: [f64; 3],
}

/// An intact parallel bond and what it carries, in its own frame.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_bond_state {
    pub ball_a: u64,
    pub ball_b: u64,
    /// Normal force [N], compression positive.
    pub normal_force: f64,
    /// Shear force [N].
    pub shear_force: [f64; 3],
    /// Twisting moment about the bond axis [N m]; 0 in 2D.
    pub twist: f64,
    /// Bending moment [N m] (in 2D component 2, about z).
    pub bending: [f64; 3],
    /// Bond centre [m].
    pub point: [f64; 3],
}

/// How a bond failed; the `mode` of rd_bond_break.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub enum rd_break_mode {
    RD_BREAK_TENSION = 0,
    RD_BREAK_SHEAR = 1,
}

/// One entry of the bond-break log.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_bond_break {
    pub step: u64,
    /// Simulated time of the break [s].
    pub time: f64,
    /// Where the bond was [m].
    pub position: [f64; 3],
    /// An rd_break_mode.
    pub mode: u32,
    pub ball_a: u64,
    pub ball_b: u64,
    /// Bond stresses at failure [Pa], tension positive.
    pub sigma: f64,
    pub tau: f64,
}

fn new_world<S: Space>(threads: usize) -> Result<World<S>> {
    let mut w = World::new(Settings::default())?;
    w.set_threads(threads)?;
    Ok(w)
}

/// Creates an empty world in `dim` = 2 (disks of unit thickness in the xy plane) or 3 (spheres) dimensions,
/// with the default settings (no gravity, no damping, automatic timestep, rd_linear_params_default).
/// `threads` > 0 gives the world a thread pool of its own of that size; 0 runs it on a pool shared by the
/// process and sized to the machine. Results do not depend on the thread count.
#[no_mangle]
pub extern "C" fn rd_world_new(dim: u32, threads: usize, out: *mut *mut rd_world) -> rd_status {
    guard(|| {
        new_handle(out, || {
            let inner = match dim {
                2 => AnyWorld::D2(new_world(threads)?),
                3 => AnyWorld::D3(new_world(threads)?),
                d => return Err(FfiError::invalid(format!("dim is {d}; it must be 2 or 3"))),
            };
            Ok(rd_world::new(inner))
        })
    })
}

/// Frees a world; NULL is a no-op.
#[no_mangle]
pub extern "C" fn rd_world_free(world: *mut rd_world) {
    free_handle(world)
}

pub(crate) fn world_ref<'a>(w: *const rd_world) -> FfiResult<&'a AnyWorld> {
    Ok(&borrow(w, "world")?.inner)
}

fn world_mut<'a>(w: *mut rd_world) -> FfiResult<&'a mut AnyWorld> {
    Ok(&mut borrow_mut(w, "world")?.inner)
}

/// 2 or 3.
#[no_mangle]
pub extern "C" fn rd_world_dim(world: *const rd_world, out: *mut u32) -> rd_status {
    guard(|| {
        let dim = dispatch!(AnyWorld, world_ref(world)?, w => dim_of(w));
        write(out, "out", dim)
    })
}

fn dim_of<S: Space>(_: &World<S>) -> u32 {
    S::DIM as u32
}

/// Doubles per ball in spin and moment arrays: 1 in 2D (about z), 3 in 3D.
#[no_mangle]
pub extern "C" fn rd_world_spin_components(world: *const rd_world, out: *mut usize) -> rd_status {
    guard(|| {
        let n = dispatch!(AnyWorld, world_ref(world)?, w => spin_len(w));
        write(out, "out", n)
    })
}

fn spin_len<S: Space>(_: &World<S>) -> usize {
    S::A::LEN
}

// ---- contact models and settings ---------------------------------------------------------------------------

/// Fills `out` with the kernel's default linear parameters (E* = 1e8 Pa, kappa* = 1, mu = 0.5, no dashpots)
/// and its struct_size.
#[no_mangle]
pub extern "C" fn rd_linear_params_default(out: *mut rd_linear_params) -> rd_status {
    guard(|| write(out, "out", Settings::<D2>::default().linear.into()))
}

/// Fills `out` with placeholder bond parameters (Ebar = 1e8 Pa, kappabar = 1, lambda = 1, tensile strength and
/// cohesion 1 MPa without scatter, phibar = 0) and its struct_size; set the strengths the material needs.
#[no_mangle]
pub extern "C" fn rd_bond_params_default(out: *mut rd_bond_params) -> rd_status {
    guard(|| {
        let p = rd_bond_params {
            struct_size: struct_size::<rd_bond_params>(),
            modulus: 1e8,
            stiffness_ratio: 1.0,
            radius_multiplier: 1.0,
            tensile_mean: 1e6,
            tensile_std: 0.0,
            cohesion_mean: 1e6,
            cohesion_std: 0.0,
            friction_angle_rad: 0.0,
        };
        write(out, "out", p)
    })
}

fn update_settings<S: Space>(
    w: &mut World<S>,
    change: impl FnOnce(&mut Settings<S>),
) -> FfiResult<()> {
    let mut s = w.settings().clone();
    change(&mut s);
    Ok(w.set_settings(s)?)
}

/// Sets the linear model of ball-ball contacts (walls carry their own, from rd_world_add_wall).
#[no_mangle]
pub extern "C" fn rd_world_set_linear(
    world: *mut rd_world,
    params: *const rd_linear_params,
) -> rd_status {
    guard(|| {
        let p = LinearParams::from(versioned_in(params, "params")?);
        dispatch!(AnyWorld, world_mut(world)?, w => update_settings(w, |s| s.linear = p))
    })
}

/// Sets the parallel-bond parameters and the seed of the strength draws, for bonds installed from now on.
#[no_mangle]
pub extern "C" fn rd_world_set_parallel_bond(
    world: *mut rd_world,
    params: *const rd_bond_params,
    seed: u64,
) -> rd_status {
    guard(|| {
        let p = BondParams::from(versioned_in(params, "params")?);
        Ok(dispatch!(AnyWorld, world_mut(world)?, w => w.set_bond_params(p, seed))?)
    })
}

/// Sets the local damping coefficient alpha in [0, 1): 0.7 for quasi-static rock tests, 0 for dynamics.
#[no_mangle]
pub extern "C" fn rd_world_set_damping(world: *mut rd_world, alpha: f64) -> rd_status {
    guard(|| {
        let w = world_mut(world)?;
        dispatch!(AnyWorld, w, w => update_settings(w, |s| s.local_damping = alpha))
    })
}

/// Sets gravity [m/s^2], `dim` doubles.
#[no_mangle]
pub extern "C" fn rd_world_set_gravity(
    world: *mut rd_world,
    gravity: *const f64,
    len: usize,
) -> rd_status {
    guard(|| dispatch!(AnyWorld, world_mut(world)?, w => set_gravity(w, gravity, len)))
}

fn set_gravity<S: Space>(w: &mut World<S>, gravity: *const f64, len: usize) -> FfiResult<()> {
    let g = vector_in(gravity, len, "gravity")?;
    update_settings(w, |s| s.gravity = g)
}

/// Sets a fixed timestep [s], which every step checks against the critical one (RD_UNSTABLE above it);
/// 0 restores the automatic timestep.
#[no_mangle]
pub extern "C" fn rd_world_set_fixed_timestep(world: *mut rd_world, dt: f64) -> rd_status {
    guard(|| {
        let fixed = (dt != 0.0).then_some(dt);
        dispatch!(AnyWorld, world_mut(world)?, w => update_settings(w, |s| s.fixed_dt = fixed))
    })
}

// ---- balls --------------------------------------------------------------------------------------------------

/// Adds `n` balls at rest: `positions` holds `n * dim` doubles (`positions_len` of them) [m], `radii` and
/// `densities` `n` each [m, kg/m^3], and `ids_out` receives the `n` new ids. All balls are checked before
/// any is added, so a bad one adds none; the message gives its index and field.
#[no_mangle]
pub extern "C" fn rd_world_add_balls(
    world: *mut rd_world,
    n: usize,
    positions: *const f64,
    positions_len: usize,
    radii: *const f64,
    densities: *const f64,
    ids_out: *mut u64,
) -> rd_status {
    guard(|| {
        let w = world_mut(world)?;
        let (radii, densities) = (
            array_in(radii, n, "radii")?,
            array_in(densities, n, "densities")?,
        );
        let ids = array_out(ids_out, n, "ids_out")?;
        dispatch!(AnyWorld, w, w => add_balls(w, positions, positions_len, radii, densities, ids))
    })
}

fn add_balls<S: Space>(
    w: &mut World<S>,
    positions: *const f64,
    positions_len: usize,
    radii: &[f64],
    densities: &[f64],
    ids: &mut [std::mem::MaybeUninit<u64>],
) -> FfiResult<()> {
    check_length(positions_len, radii.len() * S::DIM, "positions")?;
    let x = array_in(positions, positions_len, "positions")?;
    let specs: Vec<BallSpec<S>> = (0..radii.len())
        .map(|i| {
            let position = S::V::from_fn(|k| x[i * S::DIM + k]);
            BallSpec::new(position, radii[i], densities[i])
        })
        .collect();
    for (i, spec) in specs.iter().enumerate() {
        Balls::validate(spec).map_err(|e| FfiError::from(e).context(&format!("balls[{i}]")))?;
    }
    for (spec, id) in specs.into_iter().zip(ids) {
        id.write(w.add_ball(spec)?);
    }
    Ok(())
}

/// Removes a ball with its contacts and bonds; the last ball moves into its slot in the per-ball arrays.
#[no_mangle]
pub extern "C" fn rd_world_remove_ball(world: *mut rd_world, id: u64) -> rd_status {
    guard(|| Ok(dispatch!(AnyWorld, world_mut(world)?, w => w.remove_ball(id))?))
}

/// Renumbers the balls along a space-filling curve through their positions, so neighbours in space are
/// neighbours in memory and a step runs faster; ids, contacts and their history stay. Read rd_world_get_ids
/// again afterwards: the ball order of every per-ball array changes.
#[no_mangle]
pub extern "C" fn rd_world_sort_balls(world: *mut rd_world) -> rd_status {
    guard(|| {
        dispatch!(AnyWorld, world_mut(world)?, w => w.sort_balls());
        Ok(())
    })
}

/// Fixes a ball's translation and/or rotation: a fixed degree of freedom keeps the velocity or spin it was
/// given, which is how a ball's motion is prescribed.
#[no_mangle]
pub extern "C" fn rd_world_set_fixity(
    world: *mut rd_world,
    id: u64,
    fix_translation: bool,
    fix_rotation: bool,
) -> rd_status {
    guard(|| {
        let f = Fixity {
            translation: fix_translation,
            rotation: fix_rotation,
        };
        Ok(dispatch!(AnyWorld, world_mut(world)?, w => w.set_fixity(id, f))?)
    })
}

/// Balls in the world: the length, in balls, of every per-ball array.
#[no_mangle]
pub extern "C" fn rd_world_ball_count(world: *const rd_world, out: *mut usize) -> rd_status {
    guard(|| {
        let n = dispatch!(AnyWorld, world_ref(world)?, w => w.balls().len());
        write(out, "out", n)
    })
}

/// Ball ids in ball order, `len` = ball count.
#[no_mangle]
pub extern "C" fn rd_world_get_ids(world: *const rd_world, out: *mut u64, len: usize) -> rd_status {
    guard(|| {
        dispatch!(AnyWorld, world_ref(world)?, w => {
            let ids = &w.balls().id;
            check_length(len, ids.len(), "ids")?;
            for (slot, &id) in array_out(out, len, "ids")?.iter_mut().zip(ids) {
                slot.write(id);
            }
            Ok(())
        })
    })
}

/// Positions [m], `dim` per ball.
#[no_mangle]
pub extern "C" fn rd_world_get_positions(
    world: *const rd_world,
    out: *mut f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_ref(world)?;
        dispatch!(AnyWorld, w, w => vectors_out(&w.balls().position, out, len, "positions"))
    })
}

/// Velocities [m/s], `dim` per ball.
#[no_mangle]
pub extern "C" fn rd_world_get_velocities(
    world: *const rd_world,
    out: *mut f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_ref(world)?;
        dispatch!(AnyWorld, w, w => vectors_out(&w.balls().velocity, out, len, "velocities"))
    })
}

/// Spins [rad/s], rd_world_spin_components per ball.
#[no_mangle]
pub extern "C" fn rd_world_get_spins(
    world: *const rd_world,
    out: *mut f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_ref(world)?;
        dispatch!(AnyWorld, w, w => vectors_out(&w.balls().spin, out, len, "spins"))
    })
}

/// Radii [m], one per ball.
#[no_mangle]
pub extern "C" fn rd_world_get_radii(
    world: *const rd_world,
    out: *mut f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_ref(world)?;
        dispatch!(AnyWorld, w, w => vectors_out(&w.balls().radius, out, len, "radii"))
    })
}

/// Masses [kg], one per ball (2D: per unit thickness).
#[no_mangle]
pub extern "C" fn rd_world_get_masses(
    world: *const rd_world,
    out: *mut f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_ref(world)?;
        dispatch!(AnyWorld, w, w => vectors_out(&w.balls().mass, out, len, "masses"))
    })
}

/// The contact force on each ball from the last step [N], `dim` per ball (external forces and gravity not
/// included): what a coupled host feeds back to its own model.
#[no_mangle]
pub extern "C" fn rd_world_get_contact_forces(
    world: *const rd_world,
    out: *mut f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_ref(world)?;
        dispatch!(AnyWorld, w, w => vectors_out(&w.balls().force, out, len, "contact_forces"))
    })
}

/// Checks every value, then sets them ball by ball, so a bad value changes nothing.
fn set_each<S: Space, V: Vector>(
    w: &mut World<S>,
    data: *const f64,
    len: usize,
    name: &str,
    set: fn(&mut World<S>, u64, V) -> Result<()>,
) -> FfiResult<()> {
    let values: Vec<V> = vectors_in(data, len, w.balls().len(), name)?;
    let ids = w.balls().id.clone();
    for (id, v) in ids.into_iter().zip(values) {
        set(w, id, v)?;
    }
    Ok(())
}

/// Moves every ball [m], `dim` per ball.
#[no_mangle]
pub extern "C" fn rd_world_set_positions(
    world: *mut rd_world,
    data: *const f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_mut(world)?;
        dispatch!(AnyWorld, w, w => set_each(w, data, len, "positions", World::set_position))
    })
}

/// Sets every velocity [m/s], `dim` per ball.
#[no_mangle]
pub extern "C" fn rd_world_set_velocities(
    world: *mut rd_world,
    data: *const f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_mut(world)?;
        dispatch!(AnyWorld, w, w => set_each(w, data, len, "velocities", World::set_velocity))
    })
}

/// Sets every spin [rad/s], rd_world_spin_components per ball.
#[no_mangle]
pub extern "C" fn rd_world_set_spins(
    world: *mut rd_world,
    data: *const f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_mut(world)?;
        dispatch!(AnyWorld, w, w => set_each(w, data, len, "spins", World::set_spin))
    })
}

/// Sets the external force on every ball [N], `dim` per ball; it acts in every step until set again (a
/// coupled host sets it before each rd_world_cycle).
#[no_mangle]
pub extern "C" fn rd_world_set_external_forces(
    world: *mut rd_world,
    data: *const f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_mut(world)?;
        dispatch!(AnyWorld, w, w => {
            set_each(w, data, len, "external_forces", World::set_external_force)
        })
    })
}

/// Sets the external moment on every ball [N m], rd_world_spin_components per ball; kept until set again.
#[no_mangle]
pub extern "C" fn rd_world_set_external_moments(
    world: *mut rd_world,
    data: *const f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_mut(world)?;
        dispatch!(AnyWorld, w, w => {
            set_each(w, data, len, "external_moments", World::set_external_moment)
        })
    })
}

// ---- walls --------------------------------------------------------------------------------------------------

/// Adds an infinite planar wall through `point` with `normal` pointing to the side where the balls are (both
/// `len` = `dim` doubles; the normal need not be unit), contacting balls with `params`. `*index_out` receives
/// its index; removing a wall moves the walls after it down by one.
#[no_mangle]
pub extern "C" fn rd_world_add_wall(
    world: *mut rd_world,
    point: *const f64,
    normal: *const f64,
    len: usize,
    params: *const rd_linear_params,
    index_out: *mut usize,
) -> rd_status {
    guard(|| {
        let contact = LinearParams::from(versioned_in(params, "params")?);
        let w = world_mut(world)?;
        let index = dispatch!(AnyWorld, w, w => add_wall(w, point, normal, len, contact)?);
        write(index_out, "index_out", index)
    })
}

fn add_wall<S: Space>(
    w: &mut World<S>,
    point: *const f64,
    normal: *const f64,
    len: usize,
    contact: LinearParams,
) -> FfiResult<usize> {
    let wall = Wall::new(
        vector_in(point, len, "point")?,
        vector_in(normal, len, "normal")?,
        contact,
    )?;
    Ok(w.add_wall(wall))
}

/// Removes a wall and its contacts; the walls after it move down one index.
#[no_mangle]
pub extern "C" fn rd_world_remove_wall(world: *mut rd_world, index: usize) -> rd_status {
    guard(|| Ok(dispatch!(AnyWorld, world_mut(world)?, w => w.remove_wall(index))?))
}

/// Walls in the world (valid indices are 0 to count - 1).
#[no_mangle]
pub extern "C" fn rd_world_wall_count(world: *const rd_world, out: *mut usize) -> rd_status {
    guard(|| {
        let n = dispatch!(AnyWorld, world_ref(world)?, w => w.walls().len());
        write(out, "out", n)
    })
}

/// Moves a wall at a prescribed velocity [m/s], `dim` doubles (this ends a servo).
#[no_mangle]
pub extern "C" fn rd_world_set_wall_velocity(
    world: *mut rd_world,
    index: usize,
    velocity: *const f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_mut(world)?;
        dispatch!(AnyWorld, w, w => set_wall_velocity(w, index, velocity, len))
    })
}

fn set_wall_velocity<S: Space>(
    w: &mut World<S>,
    index: usize,
    velocity: *const f64,
    len: usize,
) -> FfiResult<()> {
    let v = vector_in(velocity, len, "velocity")?;
    Ok(w.set_wall_velocity(index, v)?)
}

/// Servo-controls a wall along its normal to hold the compressive stress `target_stress` [Pa] over `area`
/// [m^2] (2D: m per unit thickness), moving at most `max_speed` [m/s].
#[no_mangle]
pub extern "C" fn rd_world_set_wall_servo(
    world: *mut rd_world,
    index: usize,
    target_stress: f64,
    area: f64,
    max_speed: f64,
) -> rd_status {
    guard(|| {
        Ok(dispatch!(AnyWorld, world_mut(world)?, w => {
            w.set_wall_servo(index, target_stress, area, max_speed)
        })?)
    })
}

/// The force the balls exert on a wall in the last step [N], `dim` doubles.
#[no_mangle]
pub extern "C" fn rd_world_get_wall_force(
    world: *const rd_world,
    index: usize,
    out: *mut f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_ref(world)?;
        dispatch!(AnyWorld, w, w => vectors_out(&[wall(w, index)?.force], out, len, "out"))
    })
}

/// The wall's current reference point [m], `dim` doubles (it moves with the wall).
#[no_mangle]
pub extern "C" fn rd_world_get_wall_point(
    world: *const rd_world,
    index: usize,
    out: *mut f64,
    len: usize,
) -> rd_status {
    guard(|| {
        let w = world_ref(world)?;
        dispatch!(AnyWorld, w, w => vectors_out(&[wall(w, index)?.point], out, len, "out"))
    })
}

fn wall<S: Space>(w: &World<S>, index: usize) -> FfiResult<&Wall<S>> {
    w.walls().get(index).ok_or_else(|| {
        crate::Error::NotFound {
            what: "wall",
            id: index as u64,
        }
        .into()
    })
}

// ---- bonds --------------------------------------------------------------------------------------------------

/// Bonds every pair of balls closer than `gap_tolerance` [m] that is not bonded yet, with the parameters of
/// rd_world_set_parallel_bond; `*installed` receives how many bonds were added.
#[no_mangle]
pub extern "C" fn rd_world_install_bonds(
    world: *mut rd_world,
    gap_tolerance: f64,
    installed: *mut usize,
) -> rd_status {
    guard(|| {
        let w = world_mut(world)?;
        let n = dispatch!(AnyWorld, w, w => w.install_bonds(gap_tolerance)?);
        write(installed, "installed", n)
    })
}

/// Bonds two given balls, which must touch or stand apart by at most half the smaller radius.
#[no_mangle]
pub extern "C" fn rd_world_add_bond(world: *mut rd_world, ball_a: u64, ball_b: u64) -> rd_status {
    guard(|| Ok(dispatch!(AnyWorld, world_mut(world)?, w => w.add_bond(ball_a, ball_b))?))
}

// ---- the cycle ----------------------------------------------------------------------------------------------

/// Advances `steps` steps. On a failure the steps before the failing one stay taken (rd_world_steps tells how
/// many) and the world holds the state from before the failed step.
#[no_mangle]
pub extern "C" fn rd_world_cycle(world: *mut rd_world, steps: u64) -> rd_status {
    guard(|| Ok(dispatch!(AnyWorld, world_mut(world)?, w => w.cycle(steps))?))
}

/// Advances until the simulated time reaches `time` [s].
#[no_mangle]
pub extern "C" fn rd_world_cycle_until(world: *mut rd_world, time: f64) -> rd_status {
    guard(|| Ok(dispatch!(AnyWorld, world_mut(world)?, w => w.cycle_until(time))?))
}

/// Saves the world as a VTK frame (`.vtu`: balls, intact bonds, breaks, walls and joint planes) that ParaView
/// opens. RD_IO when the file cannot be written; the world is unchanged either way.
#[no_mangle]
pub extern "C" fn rd_world_write_vtk(world: *const rd_world, path: *const c_char) -> rd_status {
    guard(|| {
        let path = std::path::Path::new(c_str(path, "path")?);
        dispatch!(AnyWorld, world_ref(world)?, w => w.write_vtk(path))
            .map_err(|e| FfiError::new(rd_status::RD_IO, e.to_string()))
    })
}

/// Saves the world to a checkpoint file at `path`: balls, walls, every contact with its history, bonds with
/// their drawn strengths, joints with their side marks, the break log, time and step. rd_world_load of it
/// continues bit for bit as this world would. RD_IO when the file cannot be written; the world is unchanged
/// either way.
#[no_mangle]
pub extern "C" fn rd_world_save(world: *const rd_world, path: *const c_char) -> rd_status {
    guard(|| {
        let path = std::path::Path::new(c_str(path, "path")?);
        dispatch!(AnyWorld, world_ref(world)?, w => w.save(path)).map_err(io_error)
    })
}

/// A file that could not be written or read: RD_IO.
pub(crate) fn io_error(e: crate::Error) -> FfiError {
    FfiError::new(rd_status::RD_IO, e.to_string())
}

/// The bytes of the checkpoint file at `path`.
pub(crate) fn checkpoint_bytes(path: *const c_char) -> FfiResult<Vec<u8>> {
    crate::checkpoint::read_file(std::path::Path::new(c_str(path, "path")?)).map_err(io_error)
}

/// Creates a world from a checkpoint rd_world_save wrote, of the dimension the file names, with `threads` as
/// in rd_world_new. RD_IO when the file cannot be read; RD_INVALID_ARGUMENT naming `checkpoint` when it is
/// no checkpoint, from another format version, truncated or damaged. `*out` is NULL on failure. The
/// parameters rd_world_set_smooth_joint set for joints added later are not in the file: set them again.
#[no_mangle]
pub extern "C" fn rd_world_load(
    path: *const c_char,
    threads: usize,
    out: *mut *mut rd_world,
) -> rd_status {
    guard(|| {
        new_handle(out, || {
            let bytes = checkpoint_bytes(path)?;
            // The header's mark is the same for both dimensions; it names the dimension.
            let inner = match crate::checkpoint::dimension::<World<D2>>(&bytes)? {
                2 => AnyWorld::D2(loaded(&bytes, threads)?),
                _ => AnyWorld::D3(loaded(&bytes, threads)?),
            };
            Ok(rd_world::new(inner))
        })
    })
}

fn loaded<S: Space>(bytes: &[u8], threads: usize) -> Result<World<S>> {
    let mut w = World::from_checkpoint(bytes)?;
    w.set_threads(threads)?;
    Ok(w)
}

/// Simulated time [s].
#[no_mangle]
pub extern "C" fn rd_world_time(world: *const rd_world, out: *mut f64) -> rd_status {
    guard(|| {
        let t = dispatch!(AnyWorld, world_ref(world)?, w => w.time());
        write(out, "out", t)
    })
}

/// Steps taken.
#[no_mangle]
pub extern "C" fn rd_world_steps(world: *const rd_world, out: *mut u64) -> rd_status {
    guard(|| {
        let n = dispatch!(AnyWorld, world_ref(world)?, w => w.steps());
        write(out, "out", n)
    })
}

/// The timestep of the last step [s] (0 before the first).
#[no_mangle]
pub extern "C" fn rd_world_timestep(world: *const rd_world, out: *mut f64) -> rd_status {
    guard(|| {
        let dt = dispatch!(AnyWorld, world_ref(world)?, w => w.timestep());
        write(out, "out", dt)
    })
}

/// The critical timestep from the last force pass [s] (infinite while nothing touches).
#[no_mangle]
pub extern "C" fn rd_world_critical_timestep(world: *const rd_world, out: *mut f64) -> rd_status {
    guard(|| {
        let dt = dispatch!(AnyWorld, world_ref(world)?, w => w.critical_timestep().0);
        write(out, "out", dt)
    })
}

// ---- contacts, bonds, breaks --------------------------------------------------------------------------------

/// Touching ball-ball contacts.
#[no_mangle]
pub extern "C" fn rd_world_contact_count(world: *const rd_world, out: *mut usize) -> rd_status {
    guard(|| {
        let n = dispatch!(AnyWorld, world_ref(world)?, w => w.contact_count());
        write(out, "out", n)
    })
}

/// Copies the touching ball-ball contacts (see the preamble for `capacity` and `count`).
#[no_mangle]
pub extern "C" fn rd_world_get_contacts(
    world: *const rd_world,
    out: *mut rd_contact,
    capacity: usize,
    count: *mut usize,
) -> rd_status {
    guard(|| {
        let w = world_ref(world)?;
        // Collected once: a bonded pair's contact force is worked out again from its state, so counting
        // first and copying after would work it out twice.
        let list: Vec<rd_contact> = dispatch!(AnyWorld, w, w => contacts(w).collect());
        copy_list(
            list.len(),
            list.into_iter(),
            out,
            capacity,
            count,
            "contacts",
        )
    })
}

fn contacts<S: Space>(w: &World<S>) -> impl Iterator<Item = rd_contact> + '_ {
    w.contacts().map(|c| rd_contact {
        ball_a: c.balls.0,
        ball_b: c.balls.1,
        force: embed(c.force, 0),
        point: embed(c.point, 0),
    })
}

/// Intact parallel bonds.
#[no_mangle]
pub extern "C" fn rd_world_bond_count(world: *const rd_world, out: *mut usize) -> rd_status {
    guard(|| {
        let n = dispatch!(AnyWorld, world_ref(world)?, w => w.bond_count());
        write(out, "out", n)
    })
}

/// Copies the intact bonds (see the preamble for `capacity` and `count`).
#[no_mangle]
pub extern "C" fn rd_world_get_bonds(
    world: *const rd_world,
    out: *mut rd_bond_state,
    capacity: usize,
    count: *mut usize,
) -> rd_status {
    guard(|| {
        let w = world_ref(world)?;
        dispatch!(AnyWorld, w, w => {
            copy_list(w.bond_count(), bonds(w), out, capacity, count, "bonds")
        })
    })
}

fn bonds<S: Space>(w: &World<S>) -> impl Iterator<Item = rd_bond_state> + '_ {
    w.bonds().map(|(c, s)| rd_bond_state {
        ball_a: c.balls.0,
        ball_b: c.balls.1,
        normal_force: s.normal_force,
        shear_force: embed(s.shear_force, 0),
        twist: s.twist,
        bending: embed_rotation(s.bending),
        point: embed(c.point, 0),
    })
}

/// Entries in the bond-break log since the world was created.
#[no_mangle]
pub extern "C" fn rd_world_break_count(world: *const rd_world, out: *mut usize) -> rd_status {
    guard(|| {
        let n = dispatch!(AnyWorld, world_ref(world)?, w => w.breaks().len());
        write(out, "out", n)
    })
}

/// Copies the break log from entry `first` on, oldest first, so a host can read just the breaks since its
/// last call (`count` = entries from `first`; see the preamble for `capacity`). `first` may equal the log's
/// length (no new break); beyond it is RD_INVALID_ARGUMENT, since no call of rd_world_break_count can have
/// given it.
#[no_mangle]
pub extern "C" fn rd_world_get_breaks(
    world: *const rd_world,
    first: usize,
    out: *mut rd_bond_break,
    capacity: usize,
    count: *mut usize,
) -> rd_status {
    guard(|| {
        dispatch!(AnyWorld, world_ref(world)?, w => {
            let log = w.breaks().get(first..).ok_or_else(|| {
                FfiError::invalid(format!(
                    "first: {first} is beyond the break log's {} entries",
                    w.breaks().len()
                ))
            })?;
            copy_list(log.len(), log.iter().map(bond_break), out, capacity, count, "breaks")
        })
    })
}

fn bond_break<S: Space>(b: &crate::world::BondBreak<S>) -> rd_bond_break {
    let mode = match b.mode {
        BreakMode::Tension => rd_break_mode::RD_BREAK_TENSION,
        BreakMode::Shear => rd_break_mode::RD_BREAK_SHEAR,
    };
    rd_bond_break {
        step: b.step,
        time: b.time,
        position: embed(b.position, 0),
        mode: mode as u32,
        ball_a: b.balls.0,
        ball_b: b.balls.1,
        sigma: b.sigma,
        tau: b.tau,
    }
}
