//! Two-ball normal impact against the closed form of the damped linear oscillator.

use rockdem::space::unit;
use rockdem::{BallSpec, LinearParams, Settings, Space, Vector, World, D2, D3};

/// Approach speed of each ball [m/s].
const V0: f64 = 0.5;

struct Impact {
    duration: f64,
    restitution: f64,
    energy_drift: f64,
    peak_overlap: f64,
    omega0: f64,
}

/// Two equal balls approach at `v0` each; returns what the contact did.
fn impact<S: Space>(zeta: f64) -> Impact {
    let (r, rho, v0, modulus) = (0.01, 2650.0, V0, 1e8);
    let mut linear = LinearParams::new(modulus, 1.0, 0.0);
    linear.normal_damping = zeta;
    // By hand, not from the library: the deformability method's k_n = E A / L with L = 2r and A = 2r (2D, unit
    // thickness) or pi r^2 (3D); a disk of unit thickness or a sphere of density rho.
    let pi = std::f64::consts::PI;
    let (area, volume) = if S::DIM == 2 {
        (2.0 * r, pi * r * r)
    } else {
        (pi * r * r, 4.0 / 3.0 * pi * r.powi(3))
    };
    let kn = modulus * area / (2.0 * r);
    let mass = rho * volume;
    let omega0 = (kn / (0.5 * mass)).sqrt();
    let settings = Settings::<S> {
        linear,
        fixed_dt: Some(1e-3 / omega0),
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    let gap = 1e-4;
    let x = unit::<S::V>(0);
    let a = w.add_ball(BallSpec::new(x * -(r + gap), r, rho)).unwrap();
    let b = w.add_ball(BallSpec::new(x * (r + gap), r, rho)).unwrap();
    w.set_velocity(a, x * v0).unwrap();
    w.set_velocity(b, x * -v0).unwrap();
    let e0 = w.kinetic_energy();
    let (mut start, mut end, mut peak) = (None, None, 0.0f64);
    while end.is_none() {
        w.cycle(1).unwrap();
        let p = w.balls().position.clone();
        let overlap = 2.0 * r - (p[1] - p[0]).norm();
        peak = peak.max(overlap);
        if overlap > 0.0 && start.is_none() {
            // Free flight at v0 each until the surfaces meet: the exact moment of first touch.
            start = Some(gap / v0);
        }
        if overlap <= 0.0 && start.is_some() {
            end = Some(w.time());
        }
        assert!(w.time() < 1.0, "the impact never ended");
    }
    // Contact ends between the last two steps; the separation speed gives the sub-step correction.
    let v = w.balls().velocity.clone();
    let rel = (v[1] - v[0]).dot(x);
    let p = w.balls().position.clone();
    let over = (p[1] - p[0]).norm() - 2.0 * r;
    let end = end.unwrap() - over / rel;
    Impact {
        duration: end - start.unwrap(),
        restitution: rel / (2.0 * v0),
        energy_drift: (w.kinetic_energy() - e0).abs() / e0,
        peak_overlap: peak,
        omega0,
    }
}

fn check<S: Space>() {
    for zeta in [0.05, 0.2, 0.5] {
        let got = impact::<S>(zeta);
        let root = (1.0 - zeta * zeta).sqrt();
        let duration = std::f64::consts::PI / (got.omega0 * root);
        let restitution = (-std::f64::consts::PI * zeta / root).exp();
        assert!(
            (got.duration / duration - 1.0).abs() < 0.01,
            "zeta {zeta}: duration {} vs {duration}",
            got.duration
        );
        assert!(
            (got.restitution / restitution - 1.0).abs() < 0.01,
            "zeta {zeta}: restitution {} vs {restitution}",
            got.restitution
        );
    }
    let undamped = impact::<S>(0.0);
    assert!(
        undamped.energy_drift < 1e-6,
        "energy drift {}",
        undamped.energy_drift
    );
    // Relative approach speed 2 v0 on the effective mass: peak overlap 2 v0 / w0.
    let peak = 2.0 * V0 / undamped.omega0;
    assert!(
        (undamped.peak_overlap / peak - 1.0).abs() < 0.01,
        "peak overlap {} vs {peak}",
        undamped.peak_overlap
    );
}

#[test]
fn impact_matches_damped_oscillator_in_2d() {
    check::<D2>();
}

#[test]
fn impact_matches_damped_oscillator_in_3d() {
    check::<D3>();
}
