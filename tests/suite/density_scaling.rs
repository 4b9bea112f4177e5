//! Density scaling against the undamped oscillator: a ball resting on a wall under gravity, released from
//! first touch, bounces about its static overlap `m g / k` with period `2 pi sqrt(m / k)`. Scaled to a target
//! timestep `T`, it moves with the inertia `f m`, `f = (T / dt)^2` where `dt` is its own critical timestep, so
//! its period grows by `sqrt(f)` while gravity, on the true mass, leaves the static overlap where it was; the
//! timestep is then `safety T`. Everything is computed by hand from the radius, density and modulus.

use rockdem::{BallSpec, LinearParams, Settings, Space, Vector, Wall, World, D2, D3};

const RADIUS: f64 = 0.01;
const DENSITY: f64 = 2650.0;
const MODULUS: f64 = 1e8;
const G: f64 = 9.81;

fn axial<S: Space>() -> S::V {
    S::V::from_fn(|k| if k == S::DIM - 1 { 1.0 } else { 0.0 })
}

/// By hand: mass and moment of inertia of a unit-thickness disk or a sphere, the wall's normal stiffness
/// (deformability method, `E A / L` with `L = R`: a ball-wall contact is the half of a pair), and the ball's own
/// critical timestep (PFC's estimate over the normal plus shear stiffness, and its rotational analogue with
/// `k_s R^2`; `k_s = k_n` here).
struct ByHand {
    mass: f64,
    kn: f64,
    dt: f64,
}

fn by_hand<S: Space>() -> ByHand {
    let pi = std::f64::consts::PI;
    let (mass, inertia, area) = if S::DIM == 2 {
        let m = DENSITY * pi * RADIUS * RADIUS;
        (m, 0.5 * m * RADIUS * RADIUS, 2.0 * RADIUS)
    } else {
        let m = DENSITY * 4.0 / 3.0 * pi * RADIUS.powi(3);
        (m, 0.4 * m * RADIUS * RADIUS, pi * RADIUS * RADIUS)
    };
    let kn = MODULUS * area / RADIUS;
    let ks = kn;
    let dt = (mass / (kn + ks))
        .sqrt()
        .min((inertia / (ks * RADIUS * RADIUS)).sqrt());
    ByHand { mass, kn, dt }
}

struct Bounce {
    period: f64,
    mean_overlap: f64,
    timestep: f64,
    critical: f64,
    mass_ratio: f64,
}

/// The ball released at first touch; its period from the times the overlap peaks, over several bounces, at
/// a twentieth of its own critical timestep (at the automatic one a period takes a dozen steps, which puts
/// the integrator's and the sampling's error at 1-2%), or at the automatic timestep with `auto`.
fn bounce<S: Space>(target: Option<f64>, dt_own: f64, auto: bool) -> Bounce {
    let settings = Settings::<S> {
        gravity: axial::<S>() * -G,
        linear: LinearParams::new(MODULUS, 1.0, 0.5),
        density_scaling: target,
        fixed_dt: (!auto).then_some(dt_own / 20.0),
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    let contact = w.settings().linear;
    w.add_wall(Wall::new(S::V::zero(), axial::<S>(), contact).unwrap());
    w.add_ball(BallSpec::new(axial::<S>() * RADIUS, RADIUS, DENSITY))
        .unwrap();
    let overlap = |w: &World<S>| RADIUS - w.balls().position[0].get(S::DIM - 1);
    let slowed = target.map_or(1.0, |t| (t / dt_own).max(1.0));
    let period_estimate =
        2.0 * std::f64::consts::PI * slowed * (by_hand::<S>().mass / by_hand::<S>().kn).sqrt();
    let (mut last, mut rising, mut peaks) = (0.0, false, Vec::new());
    let mut samples = Vec::new();
    while w.time() < 6.0 * period_estimate {
        w.cycle(1).unwrap();
        let now = overlap(&w);
        if rising && now < last {
            peaks.push((w.time(), samples.len()));
        }
        rising = now > last;
        last = now;
        samples.push(now);
    }
    let ((first, a), (end, b)) = (peaks[0], peaks[peaks.len() - 1]);
    let bounces = (peaks.len() - 1) as f64;
    let mean_overlap = samples[a..b].iter().sum::<f64>() / (b - a) as f64;
    Bounce {
        period: (end - first) / bounces,
        mean_overlap,
        timestep: w.timestep(),
        critical: w.critical_timestep().0,
        mass_ratio: w.inertial_mass_ratio(),
    }
}

fn scaled_inertia_sets_the_period_and_the_true_mass_the_overlap<S: Space>() {
    let h = by_hand::<S>();
    let static_overlap = h.mass * G / h.kn;
    let true_period = 2.0 * std::f64::consts::PI * (h.mass / h.kn).sqrt();
    let free = bounce::<S>(None, h.dt, false);
    let target = 5.0 * h.dt;
    let scaled = bounce::<S>(Some(target), h.dt, false);
    let f: f64 = 25.0;
    println!(
        "{}D: period {:.6e} s true ({:.6e} by hand), {:.6e} s scaled ({:.6e}); mean overlap {:.5e} / {:.5e} m \
         ({static_overlap:.5e}); critical dt {:.6e} / {:.6e} s (target {target:.6e}); mass ratio {}",
        S::DIM,
        free.period,
        true_period,
        scaled.period,
        f.sqrt() * true_period,
        free.mean_overlap,
        scaled.mean_overlap,
        free.critical,
        scaled.critical,
        scaled.mass_ratio,
    );
    assert!((free.period / true_period - 1.0).abs() < 0.002);
    assert!((scaled.period / (f.sqrt() * true_period) - 1.0).abs() < 0.002);
    for b in [&free, &scaled] {
        assert!((b.mean_overlap / static_overlap - 1.0).abs() < 0.002);
    }
    assert!((free.critical / h.dt - 1.0).abs() < 1e-9);
    assert!((scaled.critical / target - 1.0).abs() < 1e-9);
    assert!((scaled.mass_ratio / f - 1.0).abs() < 1e-9);
    assert_eq!(free.mass_ratio, 1.0);
    let automatic = bounce::<S>(Some(target), h.dt, true);
    let safety = Settings::<S>::default().safety;
    assert!((automatic.timestep / (safety * target) - 1.0).abs() < 1e-9);
}

#[test]
fn scaled_inertia_sets_the_period_and_the_true_mass_the_overlap_2d() {
    scaled_inertia_sets_the_period_and_the_true_mass_the_overlap::<D2>();
}

#[test]
fn scaled_inertia_sets_the_period_and_the_true_mass_the_overlap_3d() {
    scaled_inertia_sets_the_period_and_the_true_mass_the_overlap::<D3>();
}

/// A ball whose own timestep is already longer than the target keeps its true inertia.
#[test]
fn a_target_below_the_balls_own_timestep_changes_nothing() {
    let h = by_hand::<D3>();
    let b = bounce::<D3>(Some(0.5 * h.dt), h.dt, false);
    assert_eq!(b.mass_ratio, 1.0);
    assert!((b.critical / h.dt - 1.0).abs() < 1e-9);
}
