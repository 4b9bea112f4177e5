//! A block on an inclined plane (physics.md, "Closed-form checks"): a ball whose rotation is fixed (so it
//! cannot roll and behaves as a block) rests on a planar wall tilted by `theta` under gravity. Coulomb friction
//! of the wall's contact gives the closed form
//!   tan(theta) > mu: it slides with `a = g (sin theta - mu cos theta)` along the slope;
//!   tan(theta) < mu: it sticks, held by the shear spring at `u = m g sin(theta) / k_s`.

use rockdem::{BallSpec, Fixity, LinearParams, Settings, Space, Vector, Wall, World, D2, D3};

const G: f64 = 9.81;
const R: f64 = 0.01;
const RHO: f64 = 2650.0;
const MODULUS: f64 = 1e8;

/// The slope geometry: wall normal, unit vector pointing down the slope, and "up" (against gravity).
struct Slope<S: Space> {
    normal: S::V,
    down: S::V,
    up: S::V,
}

fn slope<S: Space>(theta: f64) -> Slope<S> {
    let d = S::DIM;
    let up = S::V::from_fn(|k| if k == d - 1 { 1.0 } else { 0.0 });
    // In 3D the slope faces an azimuth off the axes, so no component is trivially zero.
    let azimuth: f64 = if d == 3 { 0.5 } else { 0.0 };
    let horizontal = S::V::from_fn(|k| match k {
        0 => azimuth.cos(),
        1 if d == 3 => azimuth.sin(),
        _ => 0.0,
    });
    Slope {
        normal: up * theta.cos() - horizontal * theta.sin(),
        down: -(horizontal * theta.cos() + up * theta.sin()),
        up,
    }
}

/// Ball-wall stiffnesses from the deformability method (physics.md): `L = R`, `A = 2 R` (2D) or `pi R^2` (3D).
fn wall_stiffness<S: Space>(kappa: f64) -> (f64, f64) {
    let area = if S::DIM == 2 {
        2.0 * R
    } else {
        std::f64::consts::PI * R * R
    };
    let kn = MODULUS * area / R;
    (kn, kn / kappa)
}

/// A rotation-fixed ball placed at its static normal overlap on the tilted wall.
fn scene<S: Space>(theta: f64, contact: LinearParams) -> (World<S>, u64, Slope<S>) {
    let s = slope::<S>(theta);
    let settings = Settings::<S> {
        gravity: s.up * -G,
        local_damping: 0.0,
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    w.add_wall(Wall::new(S::V::zero(), s.normal, contact).unwrap());
    let (kn, _) = wall_stiffness::<S>(contact.stiffness_ratio);
    let mass = RHO * S::ball_volume(R);
    let overlap = mass * G * theta.cos() / kn;
    let id = w
        .add_ball(BallSpec::new(s.normal * (R - overlap), R, RHO))
        .unwrap();
    w.set_fixity(
        id,
        Fixity {
            translation: false,
            rotation: true,
        },
    )
    .unwrap();
    (w, id, s)
}

fn sliding<S: Space>(theta_deg: f64, mu: f64) {
    let theta = theta_deg.to_radians();
    assert!(theta.tan() > mu);
    let (mut w, _, s) = scene::<S>(theta, LinearParams::new(MODULUS, 1.5, mu));
    // Let the shear spring load up to the friction limit (a few steps: dt is a fraction of the contact period).
    w.cycle(200).unwrap();
    let (t0, v0) = (w.time(), w.balls().velocity[0].dot(s.down));
    w.cycle(5000).unwrap();
    let (t1, v1) = (w.time(), w.balls().velocity[0].dot(s.down));
    let measured = (v1 - v0) / (t1 - t0);
    let theory = G * (theta.sin() - mu * theta.cos());
    let ratio = measured / theory;
    println!(
        "{}D theta {theta_deg} mu {mu}: a = {measured:.9} m/s^2, theory {theory:.9}, ratio - 1 = {:e}",
        S::DIM,
        ratio - 1.0
    );
    assert!(
        (ratio - 1.0).abs() < 0.01,
        "{}D: acceleration {measured} vs g (sin - mu cos) = {theory}",
        S::DIM
    );
    // It slid on the plane, neither lifting off nor sinking in.
    let normal_speed = w.balls().velocity[0].dot(s.normal);
    assert!(
        normal_speed.abs() < 1e-6 * v1,
        "normal speed {normal_speed}"
    );
}

/// `damping` is the critical damping ratio of the contact's dashpots.
fn sticking<S: Space>(theta_deg: f64, mu: f64, damping: f64) {
    let theta = theta_deg.to_radians();
    assert!(theta.tan() < mu);
    let mut contact = LinearParams::new(MODULUS, 1.5, mu);
    contact.normal_damping = damping;
    contact.shear_damping = damping;
    let (mut w, _, s) = scene::<S>(theta, contact);
    let x0 = w.balls().position[0];
    let (_, ks) = wall_stiffness::<S>(contact.stiffness_ratio);
    let mass = RHO * S::ball_volume(R);
    // Static shear-spring stretch.
    let u_static = mass * G * theta.sin() / ks;
    w.cycle(1).unwrap();
    let bound = if damping == 0.0 {
        // An undamped spring loaded suddenly swings to twice its static stretch. The explicit scheme starts
        // the velocity half a step out of phase, which adds a little: its exact discrete solution with
        // `h = omega dt`, `cos(phi) = 1 - h^2 / 2` is `x_n = u (1 - cos(n phi) + h^2 / (2 sin phi) sin(n phi))`,
        // whose peak is `u (1 + sqrt(1 + (h^2 / (2 sin phi))^2))`.
        let h = (ks / mass).sqrt() * w.timestep();
        let phi = (1.0 - 0.5 * h * h).acos();
        let b = 0.5 * h * h / phi.sin();
        u_static * (1.0 + (1.0 + b * b).sqrt())
    } else {
        // Critically damped dashpots: no overshoot.
        u_static
    } * (1.0 + 1e-3);
    let mut peak = 0.0f64;
    for _ in 0..100 {
        w.cycle(100).unwrap();
        let u = (w.balls().position[0] - x0).dot(s.down);
        peak = peak.max(u.abs());
    }
    let u = (w.balls().position[0] - x0).dot(s.down);
    println!(
        "{}D theta {theta_deg} mu {mu} damping {damping}: peak slip {peak:e} m, final {u:e} m, \
         static stretch {u_static:e} m, bound {bound:e} m ({} steps)",
        S::DIM,
        w.steps()
    );
    assert!(
        peak <= bound,
        "{}D: the ball slid {peak:e} m, more than the elastic bound {bound:e} m",
        S::DIM
    );
    if damping > 0.0 {
        // Damped to rest at the static stretch of the shear spring.
        assert!(
            (u / u_static - 1.0).abs() < 0.01,
            "{}D: rest displacement {u:e} vs m g sin / k_s = {u_static:e}",
            S::DIM
        );
    }
}

#[test]
fn block_slides_with_coulomb_acceleration_in_2d() {
    sliding::<D2>(30.0, 0.3);
    sliding::<D2>(40.0, 0.7);
}

#[test]
fn block_slides_with_coulomb_acceleration_in_3d() {
    sliding::<D3>(30.0, 0.3);
    sliding::<D3>(40.0, 0.7);
}

#[test]
fn block_sticks_below_the_friction_angle_in_2d() {
    // Undamped: the suddenly applied gravity swings the shear force to 2 m g sin(theta), which must stay below
    // mu m g cos(theta), so tan(theta) < mu / 2 here.
    sticking::<D2>(10.0, 0.5, 0.0);
    // Critically damped dashpots remove the swing, so the block holds just below the friction angle.
    sticking::<D2>(24.0, 0.5, 1.0);
}

#[test]
fn block_sticks_below_the_friction_angle_in_3d() {
    sticking::<D3>(10.0, 0.5, 0.0);
    sticking::<D3>(24.0, 0.5, 1.0);
}
