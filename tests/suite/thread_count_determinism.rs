//! The same scene gives the same run, bit for bit, on one thread and on two (style.md, physics.md "Everything
//! is seeded"): every force sum is taken per ball in a fixed contact order and every reduction is
//! order-independent, so splitting the loops differently must not change a single bit.
//!
//! The scene: a few thousand balls of random radii on a jittered lattice in a box of walls, under gravity and
//! shaken by small random velocities, with parallel bonds between near neighbours whose strengths are low enough
//! that some break. More balls than two grains of the parallel loops (512), so the loops really split, and the
//! gather on more than one thread reads the shares of contacts across its blocks (512 balls at this size)
//! through the adjacency and streams the rest. The same
//! scene once more with an MSJCM joint across its middle under Joint Sides Checking: smooth-joint contacts
//! forming and parting as the balls are shaken, and each joint's mean contact stress summed every step.

use rockdem::{BreakMode, Space, World, D2, D3};

use crate::shaken::{assert_identical, jointed_scene, scene};

const STEPS: u64 = 1000;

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
