//! A scene's very first step already limits the timestep by how far the fastest ball may travel: two balls
//! closing fast from outside each other's skin must meet in a resolved collision, not jump into each other.

use rockdem::{BallSpec, LinearParams, Settings, Vec3, World, D3};

const R: f64 = 0.01;

/// Two frictionless balls of radius `R` at rest, outside each other's skin.
fn two_balls_apart() -> (World<D3>, u64, u64) {
    let settings = Settings::<D3> {
        linear: LinearParams::new(1e8, 1.0, 0.0),
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    let mut ball = |x: f64| {
        w.add_ball(BallSpec::new(Vec3([x, 0.0, 0.0]), R, 2650.0))
            .unwrap()
    };
    let (a, b) = (ball(-0.0175), ball(0.0175));
    (w, a, b)
}

#[test]
fn fast_balls_collide_cleanly_from_the_first_step() {
    let (mut w, a, b) = two_balls_apart();
    w.set_velocity(a, Vec3([10.0, 0.0, 0.0])).unwrap();
    w.set_velocity(b, Vec3([-10.0, 0.0, 0.0])).unwrap();
    // Without the travel limit the first step would be max_dt = 1 ms: 1 cm per ball, an overlap of half a radius.
    w.cycle(1).unwrap();
    let x = &w.balls().position;
    assert!(
        x[1].0[0] - x[0].0[0] > 2.0 * R,
        "the first step jumped the balls into each other"
    );
    w.cycle_until(0.01).unwrap();
    let v = &w.balls().velocity;
    // Frictionless, undamped, head-on: equal balls swap velocities. At the automatic timestep a contact lasts
    // about three steps (pi sqrt(m / 2k) over 0.8 sqrt(m / k)), which leapfrog resolves to a few percent.
    assert!(
        (v[0].0[0] + 10.0).abs() < 0.5 && (v[1].0[0] - 10.0).abs() < 0.5,
        "velocities {v:?}"
    );
}

/// The same after the world has run: velocities set between steps (as a host or `rd_world_set_velocities`
/// does) count in the next step's travel limit, though nothing else about the scene changed.
#[test]
fn velocities_set_between_steps_limit_the_next_step() {
    let (mut w, a, b) = two_balls_apart();
    // At rest the step is max_dt (1 ms); the balls are set moving only afterwards.
    w.cycle(3).unwrap();
    w.set_velocity(a, Vec3([10.0, 0.0, 0.0])).unwrap();
    w.set_velocity(b, Vec3([-10.0, 0.0, 0.0])).unwrap();
    w.cycle(1).unwrap();
    let x = &w.balls().position;
    assert!(
        x[1].0[0] - x[0].0[0] > 2.0 * R,
        "the step after setting velocities jumped the balls into each other"
    );
}

/// A gravity of 1e300 m/s^2 is finite, so it is accepted; the first step flings the free ball 1e290 m, and
/// the neighbour search then finds the balls too far apart for double precision. That is a blow-up, reported
/// as unstable with the state before the step kept, not a refusal of the host's input (the C call fuzzer found
/// it returning an invalid argument).
#[test]
fn a_ball_flung_out_of_range_is_a_blow_up_not_bad_input() {
    let (mut w, a, _) = two_balls_apart();
    w.set_fixity(
        a,
        rockdem::Fixity {
            translation: true,
            rotation: false,
        },
    )
    .unwrap();
    let settings = Settings {
        gravity: Vec3([1e300, 1e300, 0.0]),
        ..w.settings().clone()
    };
    w.set_settings(settings).unwrap();
    let before = w.balls().position.clone();
    let e = w.cycle(1).expect_err("a blow-up");
    assert!(matches!(e, rockdem::Error::Unstable { .. }), "{e:?}");
    assert_eq!(w.steps(), 0);
    assert_eq!(w.balls().position, before);
}
