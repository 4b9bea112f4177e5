//! A parallel bond (P&C 2004) between a fixed ball and a free one breaks where its strength says:
//! - pulled apart along the normal, in tension when `F / Abar = sigmabar_c`;
//! - pre-compressed by `sigma` and pushed sideways, in shear when `F_t / Abar = c + sigma tan(phibar)`,
//!
//! with `Rbar = lambda min(R1, R2)`, `Abar = pi Rbar^2` (3D) or `2 Rbar` (2D, unit thickness).
//! The load is ramped slowly under local damping 0.7, so the bond carries the applied force (quasi-static).

use rockdem::{
    BallSpec, BondParams, BreakMode, Fixity, LinearParams, Settings, Space, Strength, Vector,
    World, D2, D3,
};

const R1: f64 = 0.01;
const R2: f64 = 0.006;
const LAMBDA: f64 = 0.8;
const RHO: f64 = 2650.0;
const BOND_MODULUS: f64 = 1e9;
const CONTACT_MODULUS: f64 = 4e8;
/// Steps over which the load ramps to its predicted failure value (0.05% of it per step).
const RAMP: u64 = 2000;

/// Unit bond normal (from the fixed ball to the free one) and a unit tangent, off the axes.
fn frame<S: Space>() -> (S::V, S::V) {
    if S::DIM == 2 {
        let n = S::V::from_fn(|k| [0.6, 0.8][k]);
        let t = S::V::from_fn(|k| [-0.8, 0.6][k]);
        (n, t)
    } else {
        let n = S::V::from_fn(|k| [1.0, 2.0, 2.0][k] / 3.0);
        let t = S::V::from_fn(|k| [2.0, -1.0, 0.0][k] / 5f64.sqrt());
        (n, t)
    }
}

fn bond_area<S: Space>() -> f64 {
    let rbar = LAMBDA * R1.min(R2);
    if S::DIM == 2 {
        2.0 * rbar
    } else {
        std::f64::consts::PI * rbar * rbar
    }
}

/// The linear contact's area from the deformability method, `A = 2 r` (2D) or `pi r^2` (3D), `r = min(R1, R2)`.
fn contact_area<S: Space>() -> f64 {
    let r = R1.min(R2);
    if S::DIM == 2 {
        2.0 * r
    } else {
        std::f64::consts::PI * r * r
    }
}

/// Two touching balls, the first fixed, bonded; the second's rotation fixed when asked.
fn bonded_pair<S: Space>(
    tensile: f64,
    cohesion: f64,
    friction_angle: f64,
    spin_fixed: bool,
) -> (World<S>, u64, u64) {
    let (n, _) = frame::<S>();
    // Frictionless linear contact: in shear it carries nothing, so the whole tangential load is the bond's.
    let settings = Settings::<S> {
        local_damping: 0.7,
        linear: LinearParams::new(CONTACT_MODULUS, 1.0, 0.0),
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    let a = w.add_ball(BallSpec::new(S::V::zero(), R1, RHO)).unwrap();
    let b = w.add_ball(BallSpec::new(n * (R1 + R2), R2, RHO)).unwrap();
    w.set_fixity(a, Fixity::ALL).unwrap();
    w.set_fixity(
        b,
        Fixity {
            translation: false,
            rotation: spin_fixed,
        },
    )
    .unwrap();
    let params = BondParams {
        modulus: BOND_MODULUS,
        stiffness_ratio: 2.0,
        radius_multiplier: LAMBDA,
        tensile: Strength::exact(tensile),
        cohesion: Strength::exact(cohesion),
        friction_angle,
    };
    w.set_bond_params(params, 1).unwrap();
    w.add_bond(a, b).unwrap();
    assert_eq!(w.bond_count(), 1);
    (w, a, b)
}

/// Ramps a load of magnitude `f_fail * k / RAMP` in step `k` on ball `b`, as the force `load(world, f)`, until the
/// bond breaks; returns the ramped magnitude in the step that broke it.
fn ramp_until_break<S: Space>(
    w: &mut World<S>,
    b: u64,
    f_fail: f64,
    load: impl Fn(&World<S>, f64) -> S::V,
) -> f64 {
    for k in 1..=2 * RAMP {
        let f = f_fail * k as f64 / RAMP as f64;
        let force = load(w, f);
        w.set_external_force(b, force).unwrap();
        w.cycle(1).unwrap();
        if !w.breaks().is_empty() {
            return f;
        }
    }
    panic!(
        "{}D: the bond held up to twice its predicted strength",
        S::DIM
    );
}

/// The current bond normal and the unit tangent closest to `t`: the pushed ball moves sideways and the normal
/// turns with it (by about 4e-3 rad here), so a load meant to be tangential and normal follows that frame.
/// A fixed-direction side load would put `F_t sin(angle)` of tension on the bond, lowering its shear strength.
fn current_frame<S: Space>(w: &World<S>, t: S::V) -> (S::V, S::V) {
    let x = &w.balls().position;
    let d = x[1] - x[0];
    let n = d * (1.0 / d.norm());
    let t = t - n * t.dot(n);
    (n, t * (1.0 / t.norm()))
}

fn tension<S: Space>() {
    let sigma_c = 5e6;
    let (mut w, a, b) = bonded_pair::<S>(sigma_c, 1e9, 0.5, false);
    let (n, _) = frame::<S>();
    let area = bond_area::<S>();
    let f = ramp_until_break(&mut w, b, sigma_c * area, |_, f| n * f);
    let ratio = f / area / sigma_c;
    let brk = w.breaks()[0];
    println!(
        "{}D tension: broke at F/Abar = {:.6e} Pa, sigmabar_c = {sigma_c:e}, ratio {ratio:.6}, \
         logged sigma {:.6e}, step {}",
        S::DIM,
        f / area,
        brk.sigma,
        brk.step
    );
    assert!(
        (ratio - 1.0).abs() < 0.01,
        "{}D: tension break at F/Abar = {} vs {sigma_c}",
        S::DIM,
        f / area
    );
    assert_eq!(w.breaks().len(), 1);
    assert_eq!(brk.mode, BreakMode::Tension);
    assert_eq!(brk.balls, (a, b));
    assert!(brk.sigma >= sigma_c && (brk.sigma / sigma_c - 1.0).abs() < 0.01);
    // The break is logged where the bond was: on the segment between the centres, at the first ball's surface.
    let along = brk.position.dot(n);
    assert!(
        (brk.position - n * along).norm() < 1e-9 && (along / R1 - 1.0).abs() < 0.01,
        "break position {:?}",
        brk.position
    );
    assert_eq!(w.bond_count(), 0);
}

/// `sigma` is the compressive normal stress the bond carries before the shear ramp.
fn shear<S: Space>(sigma: f64) {
    let (cohesion, phi) = (2e6, 30f64.to_radians());
    // The pulled ball's rotation is fixed. The bond's shear force acts at the contact point, off the ball's
    // centre, so a free ball would spin; the relative rotation would load the bond in bending, and the bending
    // stress |M_b| Rbar / Ibar would enter sigma and break the bond in tension before it fails in shear. With
    // the spin held, the fixity takes that moment, dtheta = 0, and the bond carries pure shear and axial force.
    let (mut w, a, b) = bonded_pair::<S>(1e9, cohesion, phi, true);
    let (n, t) = frame::<S>();
    let area = bond_area::<S>();
    // In compression the linear contact and the bond act in parallel over the same length L = R1 + R2, so the
    // bond's share of the normal force is Ebar Abar / (Ebar Abar + E* A).
    let bond_share =
        BOND_MODULUS * area / (BOND_MODULUS * area + CONTACT_MODULUS * contact_area::<S>());
    let f_normal = sigma * area / bond_share;
    for k in 1..=RAMP / 2 {
        w.set_external_force(b, -n * (f_normal * k as f64 / (RAMP / 2) as f64))
            .unwrap();
        w.cycle(1).unwrap();
    }
    w.cycle(RAMP / 2).unwrap();
    assert!(w.breaks().is_empty());
    let (_, state) = w.bonds().next().unwrap();
    let carried = state.normal_force / area;
    assert!(
        (carried - sigma).abs() <= 1e-3 * sigma.max(1.0),
        "{}D: the bond carries {carried} Pa of the {sigma} Pa preload",
        S::DIM
    );

    let tau_c = cohesion + sigma * phi.tan();
    let f = ramp_until_break(&mut w, b, tau_c * area, |w, f| {
        let (n, t) = current_frame(w, t);
        t * f - n * f_normal
    });
    let ratio = f / area / tau_c;
    let brk = w.breaks()[0];
    println!(
        "{}D shear at sigma {sigma:e}: broke at F_t/Abar = {:.6e} Pa, c + sigma tan(phi) = {tau_c:.6e}, \
         ratio {ratio:.6}, logged tau {:.6e}, sigma {:.6e}",
        S::DIM,
        f / area,
        brk.tau,
        brk.sigma
    );
    assert!(
        (ratio - 1.0).abs() < 0.01,
        "{}D: shear break at F_t/Abar = {} vs {tau_c}",
        S::DIM,
        f / area
    );
    assert_eq!(w.breaks().len(), 1);
    assert_eq!(brk.mode, BreakMode::Shear);
    assert_eq!(brk.balls, (a, b));
    // The logged stresses meet the strength they broke (the bond's own normal stress, compression positive, is
    // -sigma), and agree with the closed form.
    assert!(brk.tau >= (cohesion - brk.sigma * phi.tan()) * (1.0 - 1e-12));
    assert!((brk.tau / tau_c - 1.0).abs() < 0.01);
    assert!((-brk.sigma - sigma).abs() < 1e-3 * sigma.max(cohesion));
    assert_eq!(w.bond_count(), 0);
}

#[test]
fn bond_breaks_in_tension_at_its_tensile_strength_in_2d() {
    tension::<D2>();
}

#[test]
fn bond_breaks_in_tension_at_its_tensile_strength_in_3d() {
    tension::<D3>();
}

#[test]
fn bond_breaks_in_shear_at_the_coulomb_strength_in_2d() {
    shear::<D2>(0.0);
    shear::<D2>(4e6);
}

#[test]
fn bond_breaks_in_shear_at_the_coulomb_strength_in_3d() {
    shear::<D3>(0.0);
    shear::<D3>(4e6);
}
