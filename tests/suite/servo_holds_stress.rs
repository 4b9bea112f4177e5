//! A servo-controlled wall holds the stress asked for. Columns of touching balls stand between a fixed floor and
//! a servo lid: each column is a chain of linear springs in series, ball-wall `k_w = E A(r) / r` at both ends and
//! ball-ball `k_b = E A(r) / (2r)` between (the deformability method, `A = 2r` in 2D with unit thickness, `pi r^2`
//! in 3D, computed here by hand). Under a stress `sigma` over the footprint `A_f` each of `n` columns carries
//! `F = sigma A_f / n`, so the settled lid has come down by `F (2 / k_w + (m - 1) / k_b)` for `m` balls per column.
//! That is a reading of the geometry, not of the wall's own force sum.

use rockdem::{BallSpec, LinearParams, Settings, Space, Vector, Wall, World, D2, D3};

const R: f64 = 1e-3;
const MODULUS: f64 = 1e8;
const ROWS: usize = 3;
const COLUMNS: usize = 3;
const STRESS: f64 = 1e6;

fn axis<S: Space>(k: usize) -> S::V {
    S::V::from_fn(|c| if c == k { 1.0 } else { 0.0 })
}

/// Column positions across the footprint: a row of `COLUMNS` in 2D, a `COLUMNS x COLUMNS` square in 3D.
fn column_bases<S: Space>() -> Vec<S::V> {
    let across = |i: usize| (2 * i + 1) as f64 * R;
    if S::DIM == 2 {
        (0..COLUMNS).map(|i| axis::<S>(0) * across(i)).collect()
    } else {
        (0..COLUMNS * COLUMNS)
            .map(|k| axis::<S>(0) * across(k % COLUMNS) + axis::<S>(2) * across(k / COLUMNS))
            .collect()
    }
}

fn servo_lid<S: Space>() {
    let pi = std::f64::consts::PI;
    let contact_area = if S::DIM == 2 { 2.0 * R } else { pi * R * R };
    let (k_wall, k_ball) = (
        MODULUS * contact_area / R,
        MODULUS * contact_area / (2.0 * R),
    );
    let side = COLUMNS as f64 * 2.0 * R;
    let footprint = if S::DIM == 2 { side } else { side * side };
    let bases = column_bases::<S>();
    let force = STRESS * footprint / bases.len() as f64;
    let closing = force * (2.0 / k_wall + (ROWS - 1) as f64 / k_ball);

    let contact = LinearParams::new(MODULUS, 2.5, 0.5);
    let settings = Settings::<S> {
        local_damping: 0.7,
        linear: contact,
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    let up = axis::<S>(1);
    for base in &bases {
        for row in 0..ROWS {
            let x = *base + up * ((2 * row + 1) as f64 * R);
            w.add_ball(BallSpec::new(x, R, 2650.0)).unwrap();
        }
    }
    let height = 2.0 * R * ROWS as f64;
    w.add_wall(Wall::new(S::V::zero(), up, contact).unwrap());
    let lid = w.add_wall(Wall::new(up * height, -up, contact).unwrap());
    w.set_wall_servo(lid, STRESS, footprint, 0.1).unwrap();
    w.cycle(30_000).unwrap();

    let came_down = height - w.walls()[lid].point.dot(up);
    let held = w.walls()[lid].normal_stress(footprint);
    println!(
        "{}D: lid came down {came_down:.6e} m, closed form {closing:.6e} m (ratio {:.5}); it carries {held:.6e} Pa \
         of {STRESS:e}",
        S::DIM,
        came_down / closing
    );
    assert!(
        (came_down / closing - 1.0).abs() < 0.01,
        "{}D: the lid came down {came_down} m, the springs say {closing} m",
        S::DIM
    );
    assert!(
        (held / STRESS - 1.0).abs() < 0.01,
        "{}D: the lid carries {held} Pa",
        S::DIM
    );
}

#[test]
fn servo_lid_holds_its_stress_on_columns_of_springs_in_2d() {
    servo_lid::<D2>();
}

#[test]
fn servo_lid_holds_its_stress_on_columns_of_springs_in_3d() {
    servo_lid::<D3>();
}
