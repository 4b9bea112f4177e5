//! The automatic timestep with dashpots at their worst (issue 10, item 1). A dashpot acting on the half-step
//! velocity is stable only while `w dt < 2 (sqrt(1 + zeta^2) - zeta)`, and a sticking contact whose balls roll
//! freely vibrates in a coupled slide-and-roll mode stiffer than the shear spring alone (`w^2 = 3.5 k_s / m`
//! for a sphere on a wall, `7 k_s / m` for two spheres), damped more strongly too. So the worst case is one
//! contact per ball, free rotation, friction high enough to stick, both dashpots at up to critical damping.
//! Each case is pressed together, set sliding, and run at the automatic timestep: the vibration must die away,
//! not grow, and the balls end rolling at the closed-form speed.

use rockdem::{BallSpec, LinearParams, Settings, Space, Vector, Wall, World, D2, D3};

const R: f64 = 0.01;
const DENSITY: f64 = 2650.0;
const PRESS: f64 = 10.0;
const STEPS: u64 = 4_000;
const V0: f64 = 0.01;

fn contact(kappa: f64, zeta: f64) -> LinearParams {
    LinearParams {
        modulus: 1e8,
        stiffness_ratio: kappa,
        // High enough that the contact sticks, so the shear spring and its dashpot stay in play.
        friction: 100.0,
        normal_damping: zeta,
        shear_damping: zeta,
    }
}

fn unit<S: Space>(k: usize) -> S::V {
    S::V::from_fn(|i| if i == k { 1.0 } else { 0.0 })
}

/// A ball pressed onto a floor wall and set sliding along it; or two balls pressed together, sliding past
/// each other and spinning so that the pair has no angular momentum (with some, the pair would turn as a
/// whole and the fixed pressing forces would do work on it).
fn scene<S: Space>(params: LinearParams, on_wall: bool) -> World<S> {
    let settings = Settings::<S> {
        linear: params,
        ..Default::default()
    };
    let mut w = World::<S>::new(settings).unwrap();
    let (up, along) = (unit::<S>(1), unit::<S>(0));
    let a = w
        .add_ball(BallSpec::new(up * (R * 0.9999), R, DENSITY))
        .unwrap();
    w.set_external_force(a, up * -PRESS).unwrap();
    w.set_velocity(a, along * V0).unwrap();
    if on_wall {
        w.add_wall(Wall::new(S::V::zero(), up, params).unwrap());
    } else {
        let b = w
            .add_ball(BallSpec::new(up * (-R * 0.9999), R, DENSITY))
            .unwrap();
        w.set_external_force(b, up * PRESS).unwrap();
        w.set_velocity(b, along * -V0).unwrap();
        // Each ball's spin m v R / I about +z cancels the pair's orbital angular momentum -2 m v R.
        let spin = V0 / (R * inertia_factor::<S>());
        let about_z = S::A::from_fn(|k| if k + 1 == S::A::LEN { spin } else { 0.0 });
        w.set_spin(a, about_z).unwrap();
        w.set_spin(b, about_z).unwrap();
    }
    w
}

/// `I / (m R^2)` of a solid ball: 2/5 for a sphere, 1/2 for a disk.
fn inertia_factor<S: Space>() -> f64 {
    S::ball_inertia(1.0, 1.0)
}

/// The pressing forces of the pair, along the line of centres: fixed in direction, they would tip the pair over
/// (two balls squeezed by parallel forces stand like an inverted pendulum).
fn press<S: Space>(w: &mut World<S>) {
    let x = &w.balls().position;
    let n = (x[0] - x[1]) * (1.0 / (x[0] - x[1]).norm());
    w.set_external_force(0, n * -PRESS).unwrap();
    w.set_external_force(1, n * PRESS).unwrap();
}

/// Runs a case; returns ball a's sliding velocity once the contact has settled, and the largest kinetic
/// energy over the last quarter of the run against the one at the start.
fn run<S: Space>(kappa: f64, zeta: f64, on_wall: bool) -> (f64, f64, f64) {
    let mut w = scene::<S>(contact(kappa, zeta), on_wall);
    let start = w.kinetic_energy();
    let case = format!("{}D, kappa {kappa}, zeta {zeta}, wall {on_wall}", S::DIM);
    let mut late = 0.0f64;
    for step in 0..STEPS {
        if !on_wall {
            press(&mut w);
        }
        w.cycle(1).unwrap_or_else(|e| panic!("{case}: {e}"));
        if step >= 3 * STEPS / 4 {
            late = late.max(w.kinetic_energy());
        }
    }
    (w.balls().velocity[0].get(0), start, late)
}

fn every_case<S: Space>() {
    for on_wall in [true, false] {
        for kappa in [1.0, 2.5] {
            for zeta in [0.22, 0.5, 1.0] {
                let (v, start, late) = run::<S>(kappa, zeta, on_wall);
                let case = format!(
                    "{}D, kappa {kappa}, zeta {zeta}, {}",
                    S::DIM,
                    if on_wall { "ball-wall" } else { "ball-ball" }
                );
                // A growing mode would have multiplied the energy by orders of magnitude in these steps.
                assert!(
                    late.is_finite() && late < start,
                    "{case}: kinetic energy {start:e} J at the start, up to {late:e} J late"
                );
                if on_wall {
                    // Friction stops the slip at the contact point, and the ball rolls on at
                    // v0 / (1 + I / (m R^2)): 5/7 of its sliding speed for a sphere, 2/3 for a disk.
                    let rolling = V0 / (1.0 + inertia_factor::<S>());
                    assert!(
                        (v / rolling - 1.0).abs() < 0.01,
                        "{case}: rolls at {v} m/s, not {rolling}"
                    );
                } else {
                    // No slip and no angular momentum leave the pair at rest.
                    assert!(
                        late < 1e-4 * start,
                        "{case}: {late:e} J left of {start:e} J"
                    );
                }
            }
        }
    }
}

#[test]
fn dashpots_up_to_critical_are_stable_at_the_automatic_timestep_in_2d() {
    every_case::<D2>();
}

#[test]
fn dashpots_up_to_critical_are_stable_at_the_automatic_timestep_in_3d() {
    every_case::<D3>();
}
