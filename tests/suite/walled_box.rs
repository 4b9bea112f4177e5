//! The box the shaken scene (`shaken.rs`) and the memory test (`tests/memory.rs`) fill with balls: linear
//! contacts under gravity, a floor and side walls `spacing` times each axis's lattice count apart, the top open.

use rockdem::space::unit;
use rockdem::{LinearParams, Settings, Space, Vector, Wall, World};

pub const R: f64 = 0.01;

/// The linear contacts of the box: between its balls and with its walls.
pub fn contact() -> LinearParams {
    LinearParams::new(1e8, 1.5, 0.5)
}

/// The box with these linear contacts (see [`contact`]).
pub fn walled_box_with<S: Space>(
    per_axis: &[usize],
    spacing: f64,
    threads: usize,
    contact: LinearParams,
) -> World<S> {
    let d = S::DIM;
    let settings = Settings::<S> {
        gravity: unit::<S::V>(d - 1) * -9.81,
        linear: contact,
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    w.set_threads(threads).unwrap();
    for (k, &count) in per_axis.iter().enumerate() {
        w.add_wall(Wall::new(S::V::zero(), unit::<S::V>(k), contact).unwrap());
        if k != d - 1 {
            let side = count as f64 * spacing;
            w.add_wall(Wall::new(unit::<S::V>(k) * side, -unit::<S::V>(k), contact).unwrap());
        }
    }
    w
}

/// The lattice indices of every site of a `per_axis` lattice, the first axis fastest.
pub fn sites(per_axis: &[usize]) -> impl Iterator<Item = Vec<usize>> + '_ {
    let count: usize = per_axis.iter().product();
    (0..count).map(move |c| {
        let mut rest = c;
        per_axis
            .iter()
            .map(|&n| {
                let i = rest % n;
                rest /= n;
                i
            })
            .collect()
    })
}
