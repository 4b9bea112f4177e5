//! The same scene gives the same run, bit for bit, on one thread and on two (style.md, physics.md "Everything
//! is seeded"): every force sum is taken per ball in a fixed contact order and every reduction is
//! order-independent, so splitting the loops differently must not change a single bit.
//!
//! The scene: a few thousand balls of random radii on a jittered lattice in a box of walls, under gravity and
//! shaken by small random velocities, with parallel bonds between near neighbours whose strengths are low enough
//! that some break. More balls than two grains of the parallel loops (512), so the loops really split. The same
//! scene once more with an MSJCM joint across its middle under Joint Sides Checking: smooth-joint contacts
//! forming and parting as the balls are shaken, and each joint's mean contact stress summed every step.

use rockdem::rng::Rng;
use rockdem::{
    BallSpec, BondBreak, BondParams, BreakMode, Joint, JointParams, JointRule, LinearParams,
    Settings, Space, Strength, Vector, Wall, World, D2, D3,
};

const R: f64 = 0.01;
const STEPS: u64 = 1000;

fn unit<S: Space>(k: usize) -> S::V {
    S::V::from_fn(|i| if i == k { 1.0 } else { 0.0 })
}

fn scene<S: Space>(per_axis: &[usize], threads: usize) -> World<S> {
    let d = S::DIM;
    let contact = LinearParams::new(1e8, 1.5, 0.5);
    let settings = Settings::<S> {
        gravity: unit::<S>(d - 1) * -9.81,
        linear: contact,
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    w.set_threads(threads).unwrap();
    let spacing = 2.02 * R;
    // A floor and side walls; the top is open.
    for (k, &count) in per_axis.iter().enumerate() {
        w.add_wall(Wall::new(S::V::zero(), unit::<S>(k), contact).unwrap());
        if k != d - 1 {
            let side = count as f64 * spacing;
            w.add_wall(Wall::new(unit::<S>(k) * side, -unit::<S>(k), contact).unwrap());
        }
    }
    let mut rng = Rng::new(2024);
    let count: usize = per_axis.iter().product();
    for c in 0..count {
        let mut rest = c;
        let x = S::V::from_fn(|k| {
            let i = rest % per_axis[k];
            rest /= per_axis[k];
            (i as f64 + 0.5) * spacing + rng.range(-0.005, 0.005) * R
        });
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
    assert!(installed > count / 2, "only {installed} bonds");
    w
}

/// The scene cut at mid-height by an MSJCM joint with Table 2's B^J, stiffening from 32 kPa, below the
/// stresses of the shaking.
fn jointed_scene<S: Space>(per_axis: &[usize], threads: usize) -> World<S> {
    let mut w = scene::<S>(per_axis, threads);
    let d = S::DIM;
    let mid = unit::<S>(d - 1) * (0.5 * per_axis[d - 1] as f64 * 2.02 * R);
    w.set_joint_rule(JointRule::Jsc).unwrap();
    let params = JointParams::new(1e9, 31e3, 4e8, 0.5);
    w.add_joint(Joint::new(mid, unit::<S>(d - 1), None, params).unwrap())
        .unwrap();
    w
}

fn bits<S: Space>(v: &[S::V]) -> Vec<u64> {
    v.iter()
        .flat_map(|x| (0..S::V::LEN).map(move |k| x.get(k).to_bits()))
        .collect()
}

fn angular_bits<S: Space>(v: &[S::A]) -> Vec<u64> {
    v.iter()
        .flat_map(|x| (0..S::A::LEN).map(move |k| x.get(k).to_bits()))
        .collect()
}

fn break_bits<S: Space>(b: &BondBreak<S>) -> (u64, u64, Vec<u64>, u8, (u64, u64), u64, u64) {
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

fn identical_on_one_two_and_four_threads<S: Space>(
    per_axis: &[usize],
    scene: fn(&[usize], usize) -> World<S>,
) {
    let mut one = scene(per_axis, 1);
    let mut two = scene(per_axis, 2);
    let mut four = scene(per_axis, 4);
    let joints_at_start = one.joint_contact_count();
    let n = one.balls().len();
    assert!(n > 2 * 512, "{n} balls do not split the parallel loops");
    let bonds = one.bond_count();
    let clock = std::time::Instant::now();
    let mut touching = 0;
    // Renumbered half way, with contacts, bonds and their history in place: the order the balls end in and
    // every sum taken after it must not depend on the thread count either.
    for chunk in 0..10 {
        if chunk == 5 {
            one.sort_balls();
        }
        one.cycle(STEPS / 10).unwrap();
        touching = touching.max(one.contact_count());
    }
    let t1 = clock.elapsed();
    let clock = std::time::Instant::now();
    two.cycle(STEPS / 2).unwrap();
    two.sort_balls();
    two.cycle(STEPS - STEPS / 2).unwrap();
    let t2 = clock.elapsed();
    four.cycle(STEPS / 2).unwrap();
    four.sort_balls();
    four.cycle(STEPS - STEPS / 2).unwrap();
    println!(
        "{}D: {n} balls, {bonds} bonds, {} broke, up to {touching} contacts touching; {STEPS} steps \
         ({:.2e} s) in {t1:.2?} (1 thread), {t2:.2?} (2 threads)",
        S::DIM,
        one.breaks().len(),
        one.time()
    );
    let tension = one
        .breaks()
        .iter()
        .filter(|b| b.mode == BreakMode::Tension)
        .count();
    println!(
        "  {tension} in tension, {} in shear",
        one.breaks().len() - tension
    );
    assert!(
        tension > 0 && tension < one.breaks().len(),
        "both failure modes should occur"
    );
    assert!(
        !one.breaks().is_empty() && one.breaks().len() < bonds,
        "{} of {bonds} bonds broke: the scene does not exercise breaking",
        one.breaks().len()
    );
    if joints_at_start > 0 {
        println!(
            "  {joints_at_start} smooth-joint contacts at installation, {} at the end",
            one.joint_contact_count()
        );
        assert_ne!(
            one.joint_contact_count(),
            joints_at_start,
            "no smooth-joint contact formed or parted"
        );
    }
    assert_identical(&one, &two);
    assert_identical(&one, &four);
}

fn assert_identical<S: Space>(one: &World<S>, two: &World<S>) {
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

#[test]
fn one_two_and_four_threads_agree_bitwise_in_2d() {
    identical_on_one_two_and_four_threads::<D2>(&[80, 50], scene);
}

#[test]
fn one_two_and_four_threads_agree_bitwise_in_3d() {
    identical_on_one_two_and_four_threads::<D3>(&[15, 14, 13], scene);
}

#[test]
fn one_two_and_four_threads_agree_bitwise_across_a_joint_in_2d() {
    identical_on_one_two_and_four_threads::<D2>(&[80, 50], jointed_scene);
}

#[test]
fn one_two_and_four_threads_agree_bitwise_across_a_joint_in_3d() {
    identical_on_one_two_and_four_threads::<D3>(&[15, 14, 13], jointed_scene);
}
