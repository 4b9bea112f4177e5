//! Smooth joints behind `rd_world`: the smooth-joint parameters, the rule that decides which contacts are smooth
//! joints, joint planes and patches, and the smooth-joint contacts. The enums cross the ABI as `uint32_t` (as
//! `rd_bond_break.mode` does), so a number C passes that names no variant is an error, not undefined behaviour.

use super::world::{rd_world, world_ref, AnyWorld};
use super::{
    borrow_mut, copy_list, dispatch, embed, guard, rd_status, struct_size, vector_in, versioned_in,
    write, FfiError, FfiResult, Versioned,
};
use crate::contact::parallel_bond::Strength;
use crate::contact::smooth_joint::{ClosureUpdate, JointBond, JointParams};
use crate::error::Error;
use crate::joint::{Joint, JointRule};
use crate::space::{Space, Vector};
use crate::world::World;

/// Which contacts a joint makes smooth joints; the argument of rd_world_set_joint_rule.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub enum rd_joint_rule {
    /// PFC's: a contact whose centre line crosses the joint, at installation and for every new contact.
    RD_JOINT_REGULAR = 0,
    /// Joint Sides Checking (Mehranpour & Kulatilake 2017): balls are marked by side when the joint is added,
    /// and every new contact between balls marked on opposite sides is a smooth joint.
    RD_JOINT_JSC = 1,
}

/// How the joint normal stress follows the closure; the `update` of rd_joint_params.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub enum rd_closure_update {
    /// The closed form of the MSJCM law: no timestep error.
    RD_CLOSURE_EXACT = 0,
    /// `sigma += max(kn_min, B sigma) du` with the stress at the step's start (PFC-like).
    RD_CLOSURE_FORWARD = 1,
}

/// The smooth joint (SJCM) and the modified smooth joint of Mehranpour & Kulatilake (2017, eq. 3; MSJCM): it
/// acts in the joint's fixed frame between two balls on opposite sides of a joint, on an area of a disk (3D)
/// or strip (2D) of radius `lambda min(R1, R2)`, with normal stiffness per unit area `max(kn_min, B sigma_n)`
/// (B = 0: the SJCM) and Coulomb friction `mu`. A bonded joint also carries tension and shear until its
/// strengths, drawn per contact from normal distributions, are reached, and is unbonded after.
#[repr(C)]
#[allow(non_snake_case)] // B is the paper's B^J.
#[derive(Clone, Copy, Debug)]
pub struct rd_joint_params {
    /// sizeof(rd_joint_params), set by rd_joint_params_default.
    pub struct_size: u32,
    /// Minimum normal stiffness per unit area k_n^J [Pa/m].
    pub kn_min: f64,
    /// Stiffening rate B^J [1/m]; 0 gives the SJCM's constant normal stiffness.
    pub B: f64,
    /// Shear stiffness per unit area k_s^J [Pa/m].
    pub ks: f64,
    /// Friction coefficient mu^J.
    pub mu: f64,
    /// Dilation angle psi [rad], below pi/2.
    pub dilation_rad: f64,
    /// Radius multiplier lambda of the joint area.
    pub lambda: f64,
    /// A bonded joint: its contacts that replace intact parallel bonds are glued with the strengths below
    /// (ignored when false).
    pub bonded: bool,
    /// Tensile strength: mean and standard deviation [Pa].
    pub tensile_mean: f64,
    pub tensile_std: f64,
    /// Cohesion: mean and standard deviation [Pa].
    pub cohesion_mean: f64,
    pub cohesion_std: f64,
    /// Friction angle of the bond's shear strength [rad], below pi/2.
    pub friction_angle_rad: f64,
    /// Seed of the per-contact strength draws.
    pub seed: u64,
    /// An rd_closure_update.
    pub update: u32,
}

impl Versioned for rd_joint_params {}

/// The kernel's parameters, checked once here (field names `joint.kn_min`, as the micro file's).
pub(crate) fn joint_params(p: &rd_joint_params) -> FfiResult<JointParams> {
    use rd_closure_update::{RD_CLOSURE_EXACT, RD_CLOSURE_FORWARD};
    let update = [
        (RD_CLOSURE_EXACT, ClosureUpdate::Exact),
        (RD_CLOSURE_FORWARD, ClosureUpdate::Forward),
    ]
    .into_iter()
    .find_map(|(c, u)| (c as u32 == p.update).then_some(u))
    .ok_or_else(|| {
        Error::invalid(
            "joint.update",
            format!(
                "{} is neither RD_CLOSURE_EXACT (0) nor RD_CLOSURE_FORWARD (1)",
                p.update
            ),
        )
    })?;
    let bond = p.bonded.then_some(JointBond {
        tensile: Strength {
            mean: p.tensile_mean,
            std: p.tensile_std,
        },
        cohesion: Strength {
            mean: p.cohesion_mean,
            std: p.cohesion_std,
        },
        friction_angle: p.friction_angle_rad,
        seed: p.seed,
    });
    let params = JointParams {
        normal_stiffness: p.kn_min,
        closure_rate: p.B,
        shear_stiffness: p.ks,
        friction: p.mu,
        dilation: p.dilation_rad,
        radius_multiplier: p.lambda,
        bond,
        update,
    };
    params.validate("joint")?;
    Ok(params)
}

/// A smooth-joint contact, touching or not.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_joint_contact {
    /// The two balls; `force` is the one on ball_b.
    pub ball_a: u64,
    pub ball_b: u64,
    /// The joint's index, as rd_world_add_joint returned it.
    pub joint: usize,
    /// Normal stress on the joint [Pa], compression positive.
    pub normal_stress: f64,
    /// Magnitude of the shear force [N].
    pub shear_force: f64,
    /// Closure along the joint normal since the balls first touched, dilation included [m].
    pub closure: f64,
    /// The contact's joint area [m^2] (2D: per unit thickness).
    pub area: f64,
    /// The balls have touched since the pair was listed; until then the contact carries nothing.
    pub engaged: bool,
    /// Still bonded (a bonded joint's contact before its bond broke).
    pub bonded: bool,
    /// Force on ball_b [N] (ball_a gets its negative).
    pub force: [f64; 3],
    /// Contact point [m].
    pub point: [f64; 3],
}

/// Fills `out` with placeholder joint parameters and its struct_size: Table 2 of Mehranpour & Kulatilake
/// (2017) without stiffening (kn_min = 4e9 Pa/m, B = 0, ks = 1e9 Pa/m, mu = 0.5), no dilation, lambda = 1, the
/// exact closure update, unbonded (for `bonded`: strengths 1 MPa without scatter, friction angle 0, seed 0).
#[no_mangle]
pub extern "C" fn rd_joint_params_default(out: *mut rd_joint_params) -> rd_status {
    guard(|| {
        let p = rd_joint_params {
            struct_size: struct_size::<rd_joint_params>(),
            kn_min: 4e9,
            B: 0.0,
            ks: 1e9,
            mu: 0.5,
            dilation_rad: 0.0,
            lambda: 1.0,
            bonded: false,
            tensile_mean: 1e6,
            tensile_std: 0.0,
            cohesion_mean: 1e6,
            cohesion_std: 0.0,
            friction_angle_rad: 0.0,
            seed: 0,
            update: rd_closure_update::RD_CLOSURE_EXACT as u32,
        };
        write(out, "out", p)
    })
}

/// Sets the smooth-joint parameters of the joints added from now on (joints already added keep theirs). A
/// value out of range is RD_INVALID_ARGUMENT naming its field (`joint.kn_min`).
#[no_mangle]
pub extern "C" fn rd_world_set_smooth_joint(
    world: *mut rd_world,
    params: *const rd_joint_params,
) -> rd_status {
    guard(|| {
        let p = joint_params(versioned_in(params, "params")?)?;
        borrow_mut(world, "world")?.joint_params = Some(p);
        Ok(())
    })
}

/// Chooses the rule, an rd_joint_rule, that decides which contacts are smooth joints (RD_JOINT_REGULAR until
/// set); only before the first joint is added, since the rule has already decided the contacts of a joint.
#[no_mangle]
pub extern "C" fn rd_world_set_joint_rule(world: *mut rd_world, rule: u32) -> rd_status {
    guard(|| {
        let rule = joint_rule(rule, "joint.rule")?;
        let w = &mut borrow_mut(world, "world")?.inner;
        Ok(dispatch!(AnyWorld, w, w => w.set_joint_rule(rule))?)
    })
}

/// The kernel's rule for an rd_joint_rule that C passed as a number; an unknown one is refused naming `field`.
pub(crate) fn joint_rule(rule: u32, field: &str) -> FfiResult<JointRule> {
    use rd_joint_rule::{RD_JOINT_JSC, RD_JOINT_REGULAR};
    let known = [
        (RD_JOINT_REGULAR, JointRule::Regular),
        (RD_JOINT_JSC, JointRule::Jsc),
    ];
    known
        .into_iter()
        .find_map(|(c, r)| (c as u32 == rule).then_some(r))
        .ok_or_else(|| {
            Error::invalid(
                field,
                format!("{rule} is neither RD_JOINT_REGULAR (0) nor RD_JOINT_JSC (1)"),
            )
            .into()
        })
}

/// Adds a joint through `point` (`len` = `dim` doubles) [m] with the parameters of the last
/// rd_world_set_smooth_joint, oriented as geologists give it [rad]: in 3D dip in [0, pi/2] and dip direction
/// in [0, 2 pi) clockwise from north (+y), z up, so the upward normal is
/// `(sin dip sin dd, sin dip cos dd, cos dip)`; in 2D dip in [-pi/2, pi/2] with the normal `(sin dip, cos dip)`
/// and the dip direction ignored. `extent` > 0 bounds it to a patch of that radius around `point` (a disk in
/// 3D, a segment of that half-length in 2D); `extent` <= 0 is a persistent plane. The balls are marked by side
/// (for RD_JOINT_JSC), and the contacts and intact bonds the rule gives the joint become smooth joints free of
/// stress (bonds they replace are retired without a break). A joint with balls on one side only is refused.
/// `*index_out` receives the joint's index.
#[no_mangle]
pub extern "C" fn rd_world_add_joint(
    world: *mut rd_world,
    point: *const f64,
    len: usize,
    dip: f64,
    dip_direction: f64,
    extent: f64,
    index_out: *mut usize,
) -> rd_status {
    guard(|| {
        // Checked before the joint goes in, so a NULL out-parameter changes nothing.
        if index_out.is_null() {
            return Err(FfiError::null("index_out"));
        }
        let w = borrow_mut(world, "world")?;
        let params = w.joint_params.ok_or_else(|| {
            Error::invalid(
                "joint.params",
                "set the smooth-joint parameters (rd_world_set_smooth_joint) before adding a joint",
            )
        })?;
        // NaN is neither a patch nor a plane: the kernel refuses it as joint.extent.
        let extent = (extent > 0.0 || extent.is_nan()).then_some(extent);
        let index = dispatch!(AnyWorld, &mut w.inner, w => {
            add_joint(w, point, len, dip, dip_direction, extent, params)?
        });
        write(index_out, "index_out", index)
    })
}

fn add_joint<S: Space>(
    w: &mut World<S>,
    point: *const f64,
    len: usize,
    dip: f64,
    dip_direction: f64,
    extent: Option<f64>,
    params: JointParams,
) -> FfiResult<usize> {
    let point = vector_in(point, len, "point")?;
    let joint = Joint::<S>::from_dip(point, dip, dip_direction, extent, params)?;
    Ok(w.add_joint(joint)?)
}

/// Smooth-joint contacts, touching or not.
#[no_mangle]
pub extern "C" fn rd_world_joint_contact_count(
    world: *const rd_world,
    out: *mut usize,
) -> rd_status {
    guard(|| {
        let n = dispatch!(AnyWorld, world_ref(world)?, w => w.joint_contact_count());
        write(out, "out", n)
    })
}

/// Copies the smooth-joint contacts, touching or not (see the preamble for `capacity` and `count`).
#[no_mangle]
pub extern "C" fn rd_world_get_joint_contacts(
    world: *const rd_world,
    out: *mut rd_joint_contact,
    capacity: usize,
    count: *mut usize,
) -> rd_status {
    guard(|| {
        dispatch!(AnyWorld, world_ref(world)?, w => {
            let n = w.joint_contact_count();
            copy_list(n, joint_contacts(w), out, capacity, count, "joint_contacts")
        })
    })
}

fn joint_contacts<S: Space>(w: &World<S>) -> impl Iterator<Item = rd_joint_contact> + '_ {
    w.joint_contacts().map(|c| rd_joint_contact {
        ball_a: c.contact.balls.0,
        ball_b: c.contact.balls.1,
        joint: c.joint,
        normal_stress: c.normal_stress,
        shear_force: c.shear_force.norm(),
        closure: c.closure,
        area: c.area,
        engaged: c.engaged,
        bonded: c.bonded,
        force: embed(c.contact.force, 0),
        point: embed(c.contact.point, 0),
    })
}
