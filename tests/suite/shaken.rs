//! The shaken scene two tests share: balls of random radii on a jittered lattice in a box of walls, under
//! gravity and shaken by small random velocities, with parallel bonds between near neighbours weak enough that
//! some break in tension and some in shear; optionally cut at mid-height by an MSJCM joint under Joint Sides
//! Checking. And the bitwise comparison of two worlds.

use rockdem::rng::Rng;
use rockdem::{
    BallSpec, BondBreak, BondParams, Joint, JointParams, JointRule, LinearParams, Space, Strength,
    Vector, World,
};

pub use crate::walled_box::R;
use crate::walled_box::{contact, sites, walled_box_with};
use rockdem::space::unit;

pub fn scene<S: Space>(per_axis: &[usize], threads: usize) -> World<S> {
    scene_with(per_axis, threads, contact())
}

/// [`scene`] with these linear contacts.
pub fn scene_with<S: Space>(per_axis: &[usize], threads: usize, contact: LinearParams) -> World<S> {
    let spacing = 2.02 * R;
    let mut w = walled_box_with::<S>(per_axis, spacing, threads, contact);
    let mut rng = Rng::new(2024);
    for site in sites(per_axis) {
        let x = S::V::from_fn(|k| (site[k] as f64 + 0.5) * spacing + rng.range(-0.005, 0.005) * R);
        let mut spec = BallSpec::new(x, rng.range(0.9, 1.04) * R, 2650.0);
        spec.velocity = S::V::from_fn(|_| rng.range(-0.3, 0.3));
        w.add_ball(spec).unwrap();
    }
    let bonds = BondParams {
        modulus: 1e8,
        stiffness_ratio: 1.5,
        radius_multiplier: 1.0,
        tensile: Strength {
            mean: 1.5e6,
            std: 7e5,
        },
        cohesion: Strength {
            mean: 1.5e6,
            std: 7e5,
        },
        friction_angle: 0.5,
    };
    w.set_bond_params(bonds, 7).unwrap();
    let installed = w.install_bonds(0.25 * R).unwrap();
    assert!(installed > w.balls().len() / 2, "only {installed} bonds");
    w
}

/// The scene cut at mid-height by an MSJCM joint with Table 2's B^J, stiffening from 32 kPa, below the
/// stresses of the shaking.
pub fn jointed_scene<S: Space>(per_axis: &[usize], threads: usize) -> World<S> {
    jointed_scene_with(per_axis, threads, contact())
}

/// [`jointed_scene`] with these linear contacts.
pub fn jointed_scene_with<S: Space>(
    per_axis: &[usize],
    threads: usize,
    contact: LinearParams,
) -> World<S> {
    let mut w = scene_with::<S>(per_axis, threads, contact);
    let d = S::DIM;
    let mid = unit::<S::V>(d - 1) * (0.5 * per_axis[d - 1] as f64 * 2.02 * R);
    w.set_joint_rule(JointRule::Jsc).unwrap();
    let params = JointParams::new(1e9, 31e3, 4e8, 0.5);
    w.add_joint(Joint::new(mid, unit::<S::V>(d - 1), None, params).unwrap())
        .unwrap();
    w
}

pub fn bits<S: Space>(v: &[S::V]) -> Vec<u64> {
    v.iter()
        .flat_map(|x| (0..S::V::LEN).map(move |k| x.get(k).to_bits()))
        .collect()
}

pub fn angular_bits<S: Space>(v: &[S::A]) -> Vec<u64> {
    v.iter()
        .flat_map(|x| (0..S::A::LEN).map(move |k| x.get(k).to_bits()))
        .collect()
}

pub fn break_bits<S: Space>(b: &BondBreak<S>) -> (u64, u64, Vec<u64>, u8, (u64, u64), u64, u64) {
    (
        b.step,
        b.time.to_bits(),
        bits::<S>(&[b.position]),
        b.mode as u8,
        b.balls,
        b.sigma.to_bits(),
        b.tau.to_bits(),
    )
}

pub fn assert_identical<S: Space>(one: &World<S>, two: &World<S>) {
    let (a, b) = (one.balls(), two.balls());
    assert_eq!(a.id, b.id);
    assert!(
        bits::<S>(&a.position) == bits::<S>(&b.position),
        "positions differ"
    );
    assert!(
        bits::<S>(&a.velocity) == bits::<S>(&b.velocity),
        "velocities differ"
    );
    assert!(
        angular_bits::<S>(&a.spin) == angular_bits::<S>(&b.spin),
        "spins differ"
    );
    assert!(
        bits::<S>(&a.force) == bits::<S>(&b.force),
        "contact forces differ"
    );
    assert_eq!(one.time().to_bits(), two.time().to_bits());
    assert_eq!(one.breaks().len(), two.breaks().len());
    for (x, y) in one.breaks().iter().zip(two.breaks()) {
        assert_eq!(break_bits(x), break_bits(y));
    }
    assert_eq!(one.contact_count(), two.contact_count());
    assert_eq!(one.bond_count(), two.bond_count());
    assert_eq!(one.joint_contact_count(), two.joint_contact_count());
}
