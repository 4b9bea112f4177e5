//! A parallel bond (P&C 2004) between a fixed ball and a free one breaks where its strength says:
//! - pulled apart along the normal, in tension when `F / Abar = sigmabar_c`;
//! - pre-compressed by `sigma` and pushed sideways, in shear when `F_t / Abar = c + sigma tan(phibar)`;
//! - bent by a pure couple, in tension when `C Rbar / Ibar = sigmabar_c`; twisted (3D), in shear when
//!   `C Rbar / Jbar = c`;
//!
//! and it bends and twists by the closed-form angles on the way, and draws its strengths from the asked
//! distribution. Sections and stiffnesses are computed here by hand, not taken from the library:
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

/// The bond section's second moment of area, by hand: a strip `2 Rbar` deep of unit thickness, `(2 Rbar)^3 / 12`
/// (2D), or a disc, `pi Rbar^4 / 4` (3D); its polar moment is twice the disc's.
fn bond_inertia<S: Space>() -> f64 {
    let rbar = LAMBDA * R1.min(R2);
    if S::DIM == 2 {
        (2.0 * rbar).powi(3) / 12.0
    } else {
        std::f64::consts::PI * rbar.powi(4) / 4.0
    }
}

/// An axis of bending: perpendicular to the bond normal (the 2D out-of-plane axis, or the binormal in 3D).
fn bending_axis<S: Space>() -> S::A {
    let (n, t) = frame::<S>();
    S::cross(n, t)
}

/// A pure couple on the free ball bends the bond; nothing pulls or shears it. Once the free ball (free to roll
/// about the contact point) is in equilibrium, the bond's moment is the couple, so it breaks in tension when
/// `C Rbar / I = sigmabar_c` with no normal force at all: the bending term of sigma alone.
fn bending<S: Space>() {
    let sigma_c = 5e6;
    let (mut w, a, b) = bonded_pair::<S>(sigma_c, 1e9, 0.5, false);
    let rbar = LAMBDA * R1.min(R2);
    let c_fail = sigma_c * bond_inertia::<S>() / rbar;
    let c = ramp_couple_until_break(&mut w, b, c_fail, bending_axis::<S>());
    let ratio = c / c_fail;
    let brk = w.breaks()[0];
    println!(
        "{}D bending: broke at C = {c:.6e} N m, closed form C Rbar / I = sigmabar_c at {c_fail:.6e}, \
         ratio {ratio:.6}, logged sigma {:.6e}",
        S::DIM,
        brk.sigma
    );
    assert!(
        (ratio - 1.0).abs() < 0.01,
        "{}D: bending break at {c} N m vs {c_fail}",
        S::DIM
    );
    assert_eq!(brk.mode, BreakMode::Tension);
    assert_eq!(brk.balls, (a, b));
    assert!((brk.sigma / sigma_c - 1.0).abs() < 0.01);
}

#[test]
fn bond_breaks_in_bending_at_the_closed_form_moment_in_2d() {
    bending::<D2>();
}

#[test]
fn bond_breaks_in_bending_at_the_closed_form_moment_in_3d() {
    bending::<D3>();
}

/// A couple about the bond's own axis twists it: it breaks in shear when `C Rbar / J = c`, `J = pi Rbar^4 / 2`,
/// with no shear force and no normal force (so the strength is the cohesion alone).
#[test]
fn bond_breaks_in_twist_at_the_closed_form_moment_in_3d() {
    let cohesion = 2e6;
    let (mut w, a, b) = bonded_pair::<D3>(1e9, cohesion, 0.5, false);
    let (n, _) = frame::<D3>();
    let rbar = LAMBDA * R1.min(R2);
    let polar = 2.0 * bond_inertia::<D3>();
    let c_fail = cohesion * polar / rbar;
    let f = ramp_couple_until_break(&mut w, b, c_fail, n);
    let brk = w.breaks()[0];
    println!(
        "3D twist: broke at C = {f:.6e} N m, closed form C Rbar / J = c at {c_fail:.6e}, ratio {:.6}, \
         logged tau {:.6e}",
        f / c_fail,
        brk.tau
    );
    assert!(
        (f / c_fail - 1.0).abs() < 0.01,
        "twist break at {f} vs {c_fail}"
    );
    assert_eq!(brk.mode, BreakMode::Shear);
    assert_eq!(brk.balls, (a, b));
    assert!((brk.tau / cohesion - 1.0).abs() < 0.01);
}

/// Ramps a couple of magnitude `c_fail k / RAMP` about `axis` in step `k` on ball `b` until the bond breaks;
/// returns the couple of the step that broke it.
fn ramp_couple_until_break<S: Space>(w: &mut World<S>, b: u64, c_fail: f64, axis: S::A) -> f64 {
    for k in 1..=2 * RAMP {
        let c = c_fail * k as f64 / RAMP as f64;
        w.set_external_moment(b, axis * c).unwrap();
        w.cycle(1).unwrap();
        if !w.breaks().is_empty() {
            return c;
        }
    }
    panic!("{}D: the bond held twice its predicted moment", S::DIM);
}

/// Holds a constant couple `axis * c` on ball `b` until it has settled, and returns the ball's rotation (its spin
/// summed over the steps, as the position update sums the velocity).
fn settled_rotation<S: Space>(w: &mut World<S>, b: u64, axis: S::A, c: f64) -> S::A {
    w.set_external_moment(b, axis * c).unwrap();
    let i = w.balls().index_of(b).unwrap();
    let mut theta = S::A::zero();
    for _ in 0..4 * RAMP {
        w.cycle(1).unwrap();
        theta += w.balls().spin[i] * w.timestep();
    }
    assert!(w.breaks().is_empty());
    theta
}

/// The bond's normal stiffness per unit area by hand, `kn = Ebar / (R1 + R2)`; the shear one is
/// `kn / kappabar` (kappabar 2 in `bonded_pair`).
const BOND_KN: f64 = BOND_MODULUS / (R1 + R2);

/// The moment a small couple `c` bends the bond by: `theta = c / (kn I)`, ball 2 rolling about the contact point.
fn bending_stiffness<S: Space>() {
    let (mut w, _, b) = bonded_pair::<S>(1e9, 1e9, 0.5, false);
    let c = 1e-2;
    let axis = bending_axis::<S>();
    let theta = settled_rotation(&mut w, b, axis, c);
    let predicted = c / (BOND_KN * bond_inertia::<S>());
    let ratio = theta.dot(axis) / predicted;
    println!(
        "{}D bending: rotation {:.6e} rad, c / (kn I) = {predicted:.6e}, ratio {ratio:.6}",
        S::DIM,
        theta.dot(axis)
    );
    assert!(
        (ratio - 1.0).abs() < 0.01,
        "{}D: bent by {ratio} of c / (kn I)",
        S::DIM
    );
}

#[test]
fn bond_bends_by_the_closed_form_angle_in_2d() {
    bending_stiffness::<D2>();
}

#[test]
fn bond_bends_by_the_closed_form_angle_in_3d() {
    bending_stiffness::<D3>();
}

/// A small couple `c` about the bond's axis twists it by `theta = c / (ks J)`, `ks = kn / 2`, `J = pi Rbar^4 / 2`.
#[test]
fn bond_twists_by_the_closed_form_angle_in_3d() {
    let (mut w, _, b) = bonded_pair::<D3>(1e9, 1e9, 0.5, false);
    let (n, _) = frame::<D3>();
    let c = 1e-2;
    let theta = settled_rotation(&mut w, b, n, c);
    let predicted = c / (BOND_KN / 2.0 * 2.0 * bond_inertia::<D3>());
    let ratio = theta.dot(n) / predicted;
    println!(
        "3D twist: rotation {:.6e} rad, c / (ks J) = {predicted:.6e}, ratio {ratio:.6}",
        theta.dot(n)
    );
    assert!(
        (ratio - 1.0).abs() < 0.01,
        "3D: twisted by {ratio} of c / (ks J)"
    );
    // Nothing but the twist: the rotation stays on the bond's axis.
    assert!((theta - n * theta.dot(n)).norm() < 1e-6 * theta.norm());
}

/// Mean and standard deviation of a normal distribution `(mean, std)` cut at zero (draws at or below zero
/// redrawn), by Simpson's rule over its density: independent of the library's sampler.
fn truncated_normal_moments(mean: f64, std: f64) -> (f64, f64) {
    let density = |x: f64| (-0.5 * ((x - mean) / std).powi(2)).exp();
    let (hi, n) = (mean + 12.0 * std, 20_000);
    let h = hi / n as f64;
    let mut m = [0.0; 3];
    for k in 0..=n {
        let x = k as f64 * h;
        let weight = if k == 0 || k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        for (p, mp) in m.iter_mut().enumerate() {
            *mp += weight * x.powi(p as i32) * density(x);
        }
    }
    let mu = m[1] / m[0];
    (mu, (m[2] / m[0] - mu * mu).sqrt())
}

/// The strengths each bond draws at installation: mean and spread as asked where zero is far below the mean,
/// and those of the normal distribution cut at zero where it is not (P&C 2004: draws at or below zero are
/// redrawn, not clamped, which would pile them at zero, nor flipped).
#[test]
fn bond_strengths_are_drawn_from_the_asked_distribution() {
    let params = BondParams {
        modulus: BOND_MODULUS,
        stiffness_ratio: 2.0,
        radius_multiplier: LAMBDA,
        tensile: Strength {
            mean: 5e6,
            std: 1e6,
        },
        cohesion: Strength {
            mean: 1e6,
            std: 1e6,
        },
        friction_angle: 0.0,
    };
    let mut rng = rockdem::rng::Rng::new(11);
    let n = 40_000;
    let draws: Vec<_> = (0..n).map(|_| params.install(R1, R2, &mut rng)).collect();
    let moments = |values: Vec<f64>| {
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        (
            mean,
            var.sqrt(),
            values.iter().cloned().fold(f64::INFINITY, f64::min),
        )
    };
    let tensile = moments(draws.iter().map(|g| g.tensile).collect());
    let cohesion = moments(draws.iter().map(|g| g.cohesion).collect());
    let cut = truncated_normal_moments(1e6, 1e6);
    println!(
        "tensile: mean {:.4e} std {:.4e} (asked 5e6, 1e6); cohesion: mean {:.4e} std {:.4e} min {:.3e} \
         (normal(1e6, 1e6) cut at zero: {:.4e}, {:.4e})",
        tensile.0, tensile.1, cohesion.0, cohesion.1, cohesion.2, cut.0, cut.1
    );
    // 40,000 draws: the standard error of the mean is 0.5% of std, of the std about 0.4%.
    assert!((tensile.0 / 5e6 - 1.0).abs() < 0.005);
    assert!((tensile.1 / 1e6 - 1.0).abs() < 0.02);
    assert!(cohesion.2 > 0.0);
    assert!((cohesion.0 / cut.0 - 1.0).abs() < 0.01);
    assert!((cohesion.1 / cut.1 - 1.0).abs() < 0.02);
}
