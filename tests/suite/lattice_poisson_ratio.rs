//! Poisson's ratio of a bonded triangular lattice against its closed form. Equal disks on a triangular lattice,
//! each bonded to its six neighbours by springs of normal stiffness `k_n` and shear stiffness `k_s`, deform
//! affinely without turning (every disk's neighbours sit symmetrically about it), and the lattice is isotropic
//! with `nu = (k_n - k_s) / (3 k_n + k_s) = (kappa - 1) / (3 kappa + 1)` for `kappa = k_n / k_s` (e.g.
//! Griffiths & Mustoe 2001; `nu = 1/3` for central springs alone). The disks sit a little apart so that only
//! the parallel bonds act; a servo platen compresses the lattice between frictionless walls, and the strain is
//! fitted to the displacements of the disks in the middle, away from the zigzag free sides.

use rockdem::{
    BallSpec, BondParams, LinearParams, Settings, Strength, Vec2, Vector, Wall, World, D2,
};

const R: f64 = 1e-3;
const GAP: f64 = 1e-3 * R;
const COLUMNS: usize = 16;
const ROWS: usize = 20;

fn lattice_poisson_ratio(kappa: f64) -> f64 {
    let contact = LinearParams::new(1e9, 2.5, 0.0);
    let settings = Settings::<D2> {
        local_damping: 0.7,
        linear: contact,
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    let bond = BondParams {
        modulus: 1e9,
        stiffness_ratio: kappa,
        radius_multiplier: 1.0,
        tensile: Strength::exact(1e12),
        cohesion: Strength::exact(1e12),
        friction_angle: 0.0,
    };
    w.set_bond_params(bond, 1).unwrap();
    let a = 2.0 * R + GAP;
    let row_height = a * 3f64.sqrt() / 2.0;
    for row in 0..ROWS {
        let shift = if row % 2 == 1 { 0.5 * a } else { 0.0 };
        for col in 0..COLUMNS {
            let x = Vec2([col as f64 * a + shift, R + row as f64 * row_height]);
            w.add_ball(BallSpec::new(x, R, 2650.0)).unwrap();
        }
    }
    w.install_bonds(2.0 * GAP).unwrap();
    let up = Vec2([0.0, 1.0]);
    let top = 2.0 * R + (ROWS - 1) as f64 * row_height;
    let frictionless = LinearParams::new(1e9, 2.5, 0.0);
    w.add_wall(Wall::new(Vec2([0.0, 0.0]), up, frictionless).unwrap());
    let lid = w.add_wall(Wall::new(up * top, -up, frictionless).unwrap());
    let before = w.balls().position.clone();
    let width = COLUMNS as f64 * a;
    w.set_wall_servo(lid, 1e5, width, 0.05).unwrap();
    w.cycle(12_000).unwrap();
    assert!(w.breaks().is_empty());

    // Least-squares fit of the displacement u = G x + c over the middle disks: G's diagonal is the strain.
    let after = &w.balls().position;
    let middle = |x: Vec2| {
        (x.get(0) - width / 2.0).abs() < width / 4.0 && (x.get(1) - top / 2.0).abs() < top / 4.0
    };
    let points = |k: usize| -> Vec<(f64, f64)> {
        before
            .iter()
            .zip(after)
            .filter(|(x, _)| middle(**x))
            .map(|(x, y)| (x.get(k), y.get(k) - x.get(k)))
            .collect()
    };
    let n = points(0).len();
    let strain = [slope(&points(0)), slope(&points(1))];
    let nu = -strain[0] / strain[1];
    println!(
        "kappa {kappa}: {n} middle disks, strains {:.4e} {:.4e}, nu {nu:.5}",
        strain[0], strain[1]
    );
    nu
}

/// The least-squares slope of `(x, y)` points.
fn slope(points: &[(f64, f64)]) -> f64 {
    let m = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / m, b + p.1 / m));
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

#[test]
fn bonded_triangular_lattice_has_the_closed_form_poisson_ratio() {
    for kappa in [1.0, 2.5, 10.0] {
        let nu = lattice_poisson_ratio(kappa);
        let closed_form = (kappa - 1.0) / (3.0 * kappa + 1.0);
        println!("kappa {kappa}: nu {nu:.5}, closed form {closed_form:.5}");
        assert!(
            (nu - closed_form).abs() < 0.01,
            "kappa {kappa}: nu {nu} vs {closed_form}"
        );
    }
}
