//! A cantilever of bonded balls under a tip load deflects as its closed form says. The bonds are beam
//! segments: bond j carries the bending moment `M_j = P a (N - j + 1/2)` about its contact point and the shear
//! force `P`, so it turns by `M_j / (kbar_n Ibar)` and shears by `P / (kbar_s Abar)`; the tip deflection is the sum
//! of `P / (kbar_s Abar) + (a/2)(theta_{j-1} + theta_j)` over the bonds (`a` the ball spacing). For comparison,
//! a continuous Timoshenko beam of the same length would give `P L^3 / (3 E I)` plus a shear term; the sum is
//! the exact static answer for the discrete model, so that is the one checked.

use rockdem::{
    BallSpec, BondParams, Fixity, LinearParams, Settings, Space, Strength, Vector, World, D2, D3,
};

const R: f64 = 1e-3;
const GAP: f64 = 1e-3 * R;
const BALLS: usize = 11;
const LOAD: f64 = 1e-5;
const MODULUS: f64 = 1e9;
const KAPPA: f64 = 2.5;

fn axis<S: Space>(k: usize) -> S::V {
    S::V::from_fn(|c| if c == k { 1.0 } else { 0.0 })
}

fn closed_form<S: Space>() -> f64 {
    // The bond's section by hand (lambda 1, so Rbar = R): a strip 2R deep of unit thickness (2D) or a disc of
    // radius R (3D).
    let (area, inertia) = if S::DIM == 2 {
        (2.0 * R, (2.0 * R).powi(3) / 12.0)
    } else {
        let pi = std::f64::consts::PI;
        (pi * R * R, pi * R.powi(4) / 4.0)
    };
    let kn = MODULUS / (2.0 * R);
    let ks = kn / KAPPA;
    let a = 2.0 * R + GAP;
    let bonds = BALLS - 1;
    let (mut theta, mut tip) = (0.0, 0.0);
    for j in 1..=bonds {
        let moment = LOAD * a * ((bonds - j) as f64 + 0.5);
        let previous = theta;
        theta += moment / (kn * inertia);
        tip += LOAD / (ks * area) + 0.5 * a * (previous + theta);
    }
    tip
}

fn simulated<S: Space>() -> f64 {
    let settings = Settings::<S> {
        local_damping: 0.7,
        linear: LinearParams::new(MODULUS, KAPPA, 0.5),
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    let bond = BondParams {
        modulus: MODULUS,
        stiffness_ratio: KAPPA,
        radius_multiplier: 1.0,
        tensile: Strength::exact(1e12),
        cohesion: Strength::exact(1e12),
        friction_angle: 0.0,
    };
    w.set_bond_params(bond, 1).unwrap();
    let ids: Vec<u64> = (0..BALLS)
        .map(|i| {
            w.add_ball(BallSpec::new(
                axis::<S>(0) * (i as f64 * (2.0 * R + GAP)),
                R,
                2650.0,
            ))
            .unwrap()
        })
        .collect();
    assert_eq!(w.install_bonds(2.0 * GAP).unwrap(), BALLS - 1);
    w.set_fixity(ids[0], Fixity::ALL).unwrap();
    let tip = *ids.last().unwrap();
    w.set_external_force(tip, axis::<S>(1) * LOAD).unwrap();
    let deflection = |w: &World<S>| w.balls().position[w.balls().index_of(tip).unwrap()].get(1);
    let mut last = 0.0;
    for _ in 0..400 {
        w.cycle(1000).unwrap();
        let now = deflection(&w);
        if (now - last).abs() < 1e-7 * now.abs() {
            break;
        }
        last = now;
    }
    assert_eq!(
        w.contact_count(),
        0,
        "the linear contacts must stay open so only the bonds bend"
    );
    deflection(&w)
}

fn check<S: Space>() {
    let expected = closed_form::<S>();
    let got = simulated::<S>();
    assert!(
        (got / expected - 1.0).abs() < 0.02,
        "tip deflection {got:e} m, closed form {expected:e} m"
    );
}

#[test]
fn cantilever_tip_deflection_matches_closed_form_in_2d() {
    check::<D2>();
}

#[test]
fn cantilever_tip_deflection_matches_closed_form_in_3d() {
    check::<D3>();
}
