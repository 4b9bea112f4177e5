//! Removing a ball renumbers the others (the last ball takes the freed slot); the contacts and bonds of the
//! remaining balls keep their history through it, so the world goes on as if the removed ball had never been
//! there.

use rockdem::{BallSpec, BondParams, LinearParams, Settings, Strength, Vec3, World, D3};

/// A bonded pair, ball `b` sheared past ball `a` for 50 steps, and maybe a bystander ball added first.
fn bonded_pair(with_bystander: bool) -> (World<D3>, Option<u64>, u64, u64) {
    let settings = Settings::<D3> {
        linear: LinearParams::new(1e8, 1.0, 10.0),
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    w.set_bond_params(
        BondParams {
            modulus: 1e8,
            stiffness_ratio: 1.0,
            radius_multiplier: 1.0,
            tensile: Strength::exact(1e12),
            cohesion: Strength::exact(1e12),
            friction_angle: 0.0,
        },
        1,
    )
    .unwrap();
    let bystander = with_bystander.then(|| {
        w.add_ball(BallSpec::new(Vec3([0.5, 0.5, 0.5]), 0.01, 2650.0))
            .unwrap()
    });
    let a = w
        .add_ball(BallSpec::new(Vec3([0.0, 0.0, 0.0]), 0.01, 2650.0))
        .unwrap();
    let b = w
        .add_ball(BallSpec::new(Vec3([0.0199, 0.0, 0.0]), 0.01, 2650.0))
        .unwrap();
    w.add_bond(a, b).unwrap();
    w.set_velocity(b, Vec3([0.0, 0.01, 0.0])).unwrap();
    w.cycle(50).unwrap();
    (w, bystander, a, b)
}

fn sheared_pair(with_bystander: bool) -> (World<D3>, u64, u64) {
    let (mut w, bystander, a, b) = bonded_pair(with_bystander);
    if let Some(id) = bystander {
        w.remove_ball(id).unwrap();
    }
    w.cycle(50).unwrap();
    (w, a, b)
}

#[test]
fn removing_a_ball_keeps_the_other_contacts_history() {
    let (with, _, b1) = sheared_pair(true);
    let (without, _, b2) = sheared_pair(false);
    assert_eq!(with.balls().len(), 2);
    // Reports give the force on the second ball of the pair; orient both on ball `b`.
    let oriented = |balls: (u64, u64), f: Vec3, b: u64| {
        if balls.1 == b {
            f
        } else {
            Vec3(f.0.map(|x| -x))
        }
    };
    let force = |w: &World<D3>, b: u64| {
        let c = w.contacts().next().expect("the pair stays in contact");
        oriented(c.balls, c.force, b)
    };
    let bond = |w: &World<D3>, b: u64| {
        let (c, state) = w.bonds().next().expect("the bond survives");
        oriented(c.balls, state.shear_force, b)
    };
    let (f1, f2) = (force(&with, b1), force(&without, b2));
    assert!(f1.0[1].abs() > 0.0, "the contact carries shear");
    for k in 0..3 {
        assert!(
            (f1.0[k] - f2.0[k]).abs() <= 1e-12 * f2.0[1].abs(),
            "contact force {f1:?} vs {f2:?}"
        );
    }
    let (s1, s2) = (bond(&with, b1), bond(&without, b2));
    assert!(s2.0[1].abs() > 0.0, "the bond carries shear");
    assert!(
        (s1.0[1] - s2.0[1]).abs() <= 1e-12 * s2.0[1].abs(),
        "bond shear {s1:?} vs {s2:?}"
    );
}

/// The removal moves the last ball into the freed slot, so the pair's balls swap order in the list. Before the
/// next step the report still gives the last step's force, on whichever ball is now second.
#[test]
fn the_reported_force_turns_with_the_pair_when_its_balls_swap_order() {
    let (mut w, bystander, a, b) = bonded_pair(true);
    let on_b = |w: &World<D3>| {
        let c = w.contacts().next().expect("the pair touches");
        assert_eq!((c.balls.0.min(c.balls.1), c.balls.0.max(c.balls.1)), (a, b));
        if c.balls.1 == b {
            c.force
        } else {
            Vec3(c.force.0.map(|x| -x))
        }
    };
    let before = on_b(&w);
    assert!(before.0[0] > 0.0, "b is pushed away from a: {before:?}");
    w.remove_ball(bystander.expect("a bystander")).unwrap();
    assert_eq!(on_b(&w), before);
}
