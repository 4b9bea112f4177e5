//! The automatic timestep keeps stiff, light, size-mixed packs stable; a fixed timestep above the critical one is
//! refused before it can blow up, and one just below it runs.
//!
//! The pack: large balls (radius 10 r) on a lattice squeezed between fixed walls, so their contacts start
//! loaded, and small balls (radius r, mass 1e-9 kg) rattling in the gaps, all with random velocities, for
//! E* in {1e6, 1e9, 1e12} Pa. The fixed timestep just below the critical one runs on a squeezed column of
//! alternating small and large balls, whose contacts (and so whose critical timestep) never change.
//!
//! Energy bound: walls are fixed and there is no gravity, so no work is done on the pack and its energy can only
//! stay or drop (friction and slip dissipate). The kinetic energy is measured from the velocities, which the
//! explicit scheme keeps half a step out of phase with the positions; for a mode of frequency omega the
//! half-step kinetic energy of a stable run can reach E / (1 - (omega dt / 2)^2) of the conserved energy E
//! (from the scheme's invariant `v^2 / 2 + omega^2 x_n x_{n+1} / 2`). The kernel's dt <= 0.8 sqrt(m / K) and
//! 0.8 sqrt(I / K_rot) keeps omega dt below about 1.6 for the stiffest mode even where shear couples rotation
//! and translation (two disks rolling on each other reach 1.39), which bounds that factor by 1 / (1 - 0.8^2)
//! = 2.8. So we assert KE <= 3 (KE_0 + PE_0), PE_0 the elastic energy of the initial overlaps. An instability
//! grows exponentially, by orders of magnitude over 10,000 steps, so the margin cannot hide one.

use rockdem::rng::Rng;
use rockdem::space::unit;
use rockdem::{BallSpec, Error, LinearParams, Settings, Space, Vector, Wall, World, D2, D3};

const RHO: f64 = 2650.0;
const SMALLEST_MASS: f64 = 1e-9;
const SIZE_RATIO: f64 = 10.0;
const STEPS: u64 = 10_000;
const ENERGY_BOUND: f64 = 3.0;
const FRICTION: f64 = 0.5;

/// Radius of the small balls: a ball of density RHO with mass SMALLEST_MASS.
fn small_radius<S: Space>() -> f64 {
    (SMALLEST_MASS / (RHO * S::ball_volume(1.0))).powf(1.0 / S::DIM as f64)
}

/// Normal stiffness by the deformability method: `E* A(min r) / L`, `L = R1 + R2`, or `L = R` against a wall.
fn kn<S: Space>(modulus: f64, r: f64, length: f64) -> f64 {
    let area = if S::DIM == 2 {
        2.0 * r
    } else {
        std::f64::consts::PI * r * r
    };
    modulus * area / length
}

struct Pack<S: Space> {
    balls: Vec<BallSpec<S>>,
    /// Fixed planar walls as (point, inward normal).
    walls: Vec<(S::V, S::V)>,
}

/// Random direction times `speed`.
fn random_velocity<S: Space>(rng: &mut Rng, speed: f64) -> S::V {
    let d = S::V::from_fn(|_| rng.normal());
    d * (speed / d.norm())
}

/// The rattling pack in a box of walls `x_k = 0`, `x_k = side`: `per_axis` large balls along each axis, each
/// overlapping its neighbours by `squeeze * R` and the walls by half that, moving at random; then `small` small
/// balls dropped at random into the gaps (at least 0.2 r from everything), moving at random too. Speeds are set
/// so that an impact overlaps by about 1% of the small radius or 0.5% of the large one, whatever the modulus:
/// `v = fraction * radius * omega`, `omega = sqrt(k_n / m_eff)` of two equal balls.
fn rattling_pack<S: Space>(modulus: f64, per_axis: usize, small: usize, seed: u64) -> Pack<S> {
    let r = small_radius::<S>();
    let big = SIZE_RATIO * r;
    let speed = |radius: f64, fraction: f64| {
        let m = RHO * S::ball_volume(radius);
        fraction * radius * (kn::<S>(modulus, radius, 2.0 * radius) / (0.5 * m)).sqrt()
    };
    let overlap = 1e-3 * big;
    let spacing = 2.0 * big - overlap;
    let side = per_axis as f64 * spacing;
    let mut rng = Rng::new(seed);
    let mut balls: Vec<BallSpec<S>> = vec![];
    for c in 0..per_axis.pow(S::DIM as u32) {
        let mut rest = c;
        let x = S::V::from_fn(|_| {
            let i = rest % per_axis;
            rest /= per_axis;
            0.5 * spacing + i as f64 * spacing
        });
        let mut spec = BallSpec::new(x, big, RHO);
        spec.velocity = random_velocity::<S>(&mut rng, speed(big, 0.005));
        balls.push(spec);
    }
    let margin = 0.2 * r;
    let mut placed = 0;
    for _ in 0..200_000 {
        if placed == small {
            break;
        }
        let x = S::V::from_fn(|_| rng.range(r + margin, side - r - margin));
        let free = balls
            .iter()
            .all(|b| (b.position - x).norm() >= b.radius + r + margin);
        if free {
            let mut spec = BallSpec::new(x, r, RHO);
            spec.velocity = random_velocity::<S>(&mut rng, speed(r, 0.01));
            balls.push(spec);
            placed += 1;
        }
    }
    assert_eq!(placed, small, "the gaps did not take {small} small balls");
    let mut walls = vec![];
    for k in 0..S::DIM {
        walls.push((S::V::zero(), unit::<S::V>(k)));
        walls.push((unit::<S::V>(k) * side, -unit::<S::V>(k)));
    }
    Pack { balls, walls }
}

/// A column along x between two walls, small and large balls alternating (small at both ends), squeezed by a
/// common force so that it starts in equilibrium, then shaken by random axial velocities. Nothing moves off the
/// axis, so the contacts and neighbour lists never change and neither does the critical timestep.
fn squeezed_column<S: Space>(modulus: f64, large: usize, seed: u64) -> Pack<S> {
    let r = small_radius::<S>();
    let big = SIZE_RATIO * r;
    let x = unit::<S::V>(0);
    // The force that presses a small ball 0.5% of r into a wall.
    let force = kn::<S>(modulus, r, r) * 5e-3 * r;
    let omega = (kn::<S>(modulus, r, r) / SMALLEST_MASS).sqrt();
    let mut rng = Rng::new(seed);
    let mut balls: Vec<BallSpec<S>> = vec![];
    let mut at = r - force / kn::<S>(modulus, r, r);
    for k in 0..2 * large + 1 {
        let radius = if k % 2 == 0 { r } else { big };
        if k > 0 {
            let prev = balls[k - 1].radius;
            at += prev + radius - force / kn::<S>(modulus, r, prev + radius);
        }
        let mut spec = BallSpec::new(x * at, radius, RHO);
        // Axial shaking: a small ball's swing of 0.2% of r.
        spec.velocity = x * (rng.range(-1.0, 1.0) * 2e-3 * r * omega);
        balls.push(spec);
    }
    let end = at + r - force / kn::<S>(modulus, r, r);
    let walls = vec![(S::V::zero(), x), (x * end, -x)];
    Pack { balls, walls }
}

/// Elastic energy `1/2 k_n delta^2` of the initial overlaps (shear springs start unloaded).
fn initial_elastic_energy<S: Space>(p: &Pack<S>, modulus: f64) -> f64 {
    let mut e = 0.0;
    for (i, a) in p.balls.iter().enumerate() {
        for b in &p.balls[i + 1..] {
            let delta = a.radius + b.radius - (b.position - a.position).norm();
            if delta > 0.0 {
                let k = kn::<S>(modulus, a.radius.min(b.radius), a.radius + b.radius);
                e += 0.5 * k * delta * delta;
            }
        }
        for &(point, normal) in &p.walls {
            let delta = a.radius - (a.position - point).dot(normal);
            if delta > 0.0 {
                e += 0.5 * kn::<S>(modulus, a.radius, a.radius) * delta * delta;
            }
        }
    }
    e
}

fn world<S: Space>(p: &Pack<S>, modulus: f64, friction: f64, fixed_dt: Option<f64>) -> World<S> {
    let contact = LinearParams::new(modulus, 1.0, friction);
    let settings = Settings::<S> {
        linear: contact,
        fixed_dt,
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    for &(point, normal) in &p.walls {
        w.add_wall(Wall::new(point, normal, contact).unwrap());
    }
    for &b in &p.balls {
        w.add_ball(b).unwrap();
    }
    w
}

fn scene<S: Space>(modulus: f64) -> Pack<S> {
    if S::DIM == 2 {
        rattling_pack::<S>(modulus, 3, 30, 11)
    } else {
        rattling_pack::<S>(modulus, 2, 40, 12)
    }
}

/// Runs `STEPS` steps, checking every one; returns the peak kinetic energy over `KE_0 + PE_0`.
fn run_bounded<S: Space>(w: &mut World<S>, p: &Pack<S>, modulus: f64, label: &str) -> f64 {
    let e0 = w.kinetic_energy() + initial_elastic_energy(p, modulus);
    assert!(e0 > 0.0);
    let mut peak = 0.0f64;
    for _ in 0..STEPS {
        if let Err(e) = w.cycle(1) {
            panic!("{label}: {e}");
        }
        peak = peak.max(w.kinetic_energy());
    }
    for x in &w.balls().position {
        assert!(x.is_finite(), "{label}: a position is {x:?}");
    }
    assert!(
        peak <= ENERGY_BOUND * e0,
        "{label}: kinetic energy grew to {peak:e} J from {e0:e} J"
    );
    peak / e0
}

fn stable_with_automatic_timestep<S: Space>(modulus: f64, friction: f64) {
    let p = scene::<S>(modulus);
    let mut w = world(&p, modulus, friction, None);
    let lightest = w.balls().mass.iter().copied().fold(f64::INFINITY, f64::min);
    assert!((lightest / SMALLEST_MASS - 1.0).abs() < 1e-9);
    let label = format!("{}D E* {modulus:e} mu {friction}", S::DIM);
    let ke0 = w.kinetic_energy();
    let e0 = ke0 + initial_elastic_energy(&p, modulus);
    let peak = run_bounded(&mut w, &p, modulus, &label);
    println!(
        "{label}: {} balls, {} contacts at the end, KE0 / (KE0 + PE0) = {:.4}, peak KE / (KE0 + PE0) = {peak:.4}, \
         final {:.4}, {} s simulated",
        w.balls().len(),
        w.contact_count(),
        ke0 / e0,
        w.kinetic_energy() / e0,
        w.time()
    );
    // Every ball is still inside the box.
    for x in &w.balls().position {
        for &(point, normal) in &p.walls {
            assert!((*x - point).dot(normal) > 0.0);
        }
    }
}

fn twice_critical_refused<S: Space>(modulus: f64) {
    let p = scene::<S>(modulus);
    let mut auto = world(&p, modulus, FRICTION, None);
    auto.cycle(1).unwrap();
    let (critical, _) = auto.critical_timestep();
    assert!(critical.is_finite() && critical > 0.0);

    let mut w = world(&p, modulus, FRICTION, Some(2.0 * critical));
    let before = p.balls.iter().map(|b| b.position).collect::<Vec<_>>();
    let e = w.cycle(STEPS).unwrap_err();
    let Error::Unstable { step, ref what } = e else {
        panic!("expected Unstable, got {e}");
    };
    assert_eq!(step, 1);
    let (_, limiting) = w.critical_timestep();
    let ball = limiting.expect("a ball sets the critical timestep");
    assert!(
        what.contains(&format!("ball {ball}")),
        "the message '{e}' does not name ball {ball}"
    );
    println!("{}D E* {modulus:e} at 2x critical: {e}", S::DIM);
    // The failed step left the state as it was.
    assert_eq!(w.steps(), 0);
    assert_eq!(w.balls().position, before);
    for x in &w.balls().position {
        assert!(x.is_finite());
    }

    // The same in mid-run: switched to twice the critical timestep after 100 automatic steps, the world
    // refuses the next step and keeps the state it had.
    auto.cycle(99).unwrap();
    let (critical, _) = auto.critical_timestep();
    let (x, v) = (auto.balls().position.clone(), auto.balls().velocity.clone());
    let mut settings = auto.settings().clone();
    settings.fixed_dt = Some(2.0 * critical);
    auto.set_settings(settings).unwrap();
    let e = auto.cycle(1).unwrap_err();
    assert!(matches!(e, Error::Unstable { step: 101, .. }), "{e}");
    assert_eq!(auto.steps(), 100);
    assert_eq!(auto.balls().position, x);
    assert_eq!(auto.balls().velocity, v);
}

fn just_below_critical_runs<S: Space>(modulus: f64) {
    let p = squeezed_column::<S>(modulus, 5, 21);
    let mut auto = world(&p, modulus, FRICTION, None);
    auto.cycle(1).unwrap();
    let (critical, _) = auto.critical_timestep();
    let fixed = 0.95 * critical;
    let mut w = world(&p, modulus, FRICTION, Some(fixed));
    let label = format!("{}D E* {modulus:e} column at 0.95x critical", S::DIM);
    let peak = run_bounded(&mut w, &p, modulus, &label);
    println!(
        "{label}: {} balls, {} ball contacts, peak KE / (KE0 + PE0) = {peak:.4}",
        w.balls().len(),
        w.contact_count()
    );
    assert_eq!(w.timestep(), fixed);
    assert_eq!(w.critical_timestep().0, critical);
    assert_eq!(w.contact_count(), p.balls.len() - 1, "the column opened");
}

#[test]
fn packs_are_stable_with_the_automatic_timestep_in_2d() {
    for modulus in [1e6, 1e9, 1e12] {
        // Frictionless, the pack keeps its energy (KE and contact energy trade); with friction, sliding
        // dissipates most of it within a few thousand steps.
        stable_with_automatic_timestep::<D2>(modulus, 0.0);
        stable_with_automatic_timestep::<D2>(modulus, FRICTION);
    }
}

#[test]
fn packs_are_stable_with_the_automatic_timestep_in_3d() {
    for modulus in [1e6, 1e9, 1e12] {
        stable_with_automatic_timestep::<D3>(modulus, 0.0);
        stable_with_automatic_timestep::<D3>(modulus, FRICTION);
    }
}

#[test]
fn twice_the_critical_timestep_is_refused_in_2d() {
    for modulus in [1e6, 1e9, 1e12] {
        twice_critical_refused::<D2>(modulus);
    }
}

#[test]
fn twice_the_critical_timestep_is_refused_in_3d() {
    for modulus in [1e6, 1e9, 1e12] {
        twice_critical_refused::<D3>(modulus);
    }
}

#[test]
fn just_below_the_critical_timestep_runs_in_2d() {
    for modulus in [1e6, 1e9, 1e12] {
        just_below_critical_runs::<D2>(modulus);
    }
}

#[test]
fn just_below_the_critical_timestep_runs_in_3d() {
    for modulus in [1e6, 1e9, 1e12] {
        just_below_critical_runs::<D3>(modulus);
    }
}
