//! A bonded pair's linear contact runs beside its bond, and keeps its shear history through the bond's break,
//! through the list build that hands the contact to the linear list, and through a checkpoint taken between
//! the two. Both balls are held (position and spin prescribed), the second spinning at `OMEGA` about an axis
//! normal to the line of centres: the surfaces slide past each other at `OMEGA arm` with the centres still,
//! so each model's shear force follows from the slip `s(t) = OMEGA arm t` in closed form:
//! - the contact's: `k_s s` up to the friction limit `mu k_n delta` (`k_n = E A / L` with `A = pi r^2` in 3D
//!   and `2 r` in 2D, `r` the smaller radius, `L = R1 + R2`; `k_s = k_n / kappa`), and its normal force
//!   `k_n delta` all along;
//! - the bond's: `kbar_s Abar s`, until `kbar_s s` reaches the cohesion and it breaks in shear.
//!
//! And a joint cut between the balls after the break, before the hand-over, takes the pair from the slot.

use rockdem::{
    BallSpec, BondParams, BreakMode, Fixity, Joint, JointParams, JointRule, LinearParams, Settings,
    Space, Strength, Vector, World, D2, D3,
};

const R1: f64 = 0.01;
const R2: f64 = 0.008;
const OVERLAP: f64 = 1e-5;
const RHO: f64 = 2650.0;
const E_C: f64 = 1e8;
const KAPPA: f64 = 2.0;
const MU: f64 = 0.5;
const E_BAR: f64 = 1e9;
const KAPPA_BAR: f64 = 2.0;
const LAMBDA: f64 = 0.8;
const COHESION: f64 = 1e5;
const OMEGA: f64 = 1.0;
const DT: f64 = 1e-6;

/// The contact's normal stiffness by the deformability method.
fn kn<S: Space>() -> f64 {
    let r = R1.min(R2);
    let area = if S::DIM == 2 {
        2.0 * r
    } else {
        std::f64::consts::PI * r * r
    };
    E_C * area / (R1 + R2)
}

/// The slip of the second ball's surface past the first's after `steps` steps.
fn slip(steps: u64) -> f64 {
    let arm = R2 - 0.5 * OVERLAP;
    OMEGA * arm * DT * steps as f64
}

/// The normal from ball 1 to ball 2, the direction of the shear forces on ball 2, and the spin that slides
/// the surfaces the other way.
fn frame<S: Space>() -> (S::V, S::V, S::A) {
    let n = S::V::from_fn(|k| [0.6, 0.8, 0.0][k]);
    let t = S::V::from_fn(|k| [-0.8, 0.6, 0.0][k]);
    // Ball 2's surface point at `-arm n` moves at `w x (-arm n)`; with `w = OMEGA (t x n)` that is
    // `OMEGA arm t`, the slip of ball 2 relative to ball 1, which the shear springs resist along `-t`.
    (n, -t, S::cross(t, n) * OMEGA)
}

fn world<S: Space>() -> (World<S>, u64) {
    let (n, _, spin) = frame::<S>();
    let settings = Settings::<S> {
        fixed_dt: Some(DT),
        linear: LinearParams::new(E_C, KAPPA, MU),
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    let a = w.add_ball(BallSpec::new(S::V::zero(), R1, RHO)).unwrap();
    let b = w
        .add_ball(BallSpec::new(n * (R1 + R2 - OVERLAP), R2, RHO))
        .unwrap();
    for id in [a, b] {
        w.set_fixity(id, Fixity::ALL).unwrap();
    }
    w.set_spin(b, spin).unwrap();
    let bond = BondParams {
        modulus: E_BAR,
        stiffness_ratio: KAPPA_BAR,
        radius_multiplier: LAMBDA,
        // Bending stays below a tenth of this: the bond breaks in shear.
        tensile: Strength::exact(100.0 * COHESION),
        cohesion: Strength::exact(COHESION),
        friction_angle: 0.0,
    };
    w.set_bond_params(bond, 1).unwrap();
    w.add_bond(a, b).unwrap();
    (w, b)
}

/// The pair's contact force on ball 2, split into its normal component and its shear force.
fn contact<S: Space>(w: &World<S>) -> (f64, S::V) {
    let (n, _, _) = frame::<S>();
    let reports: Vec<_> = w.contacts().collect();
    assert_eq!(reports.len(), 1, "one touching contact");
    let f = reports[0].force;
    (f.dot(n), f - n * f.dot(n))
}

/// The contact's forces after `steps` steps against the closed form; `sliding` once past the friction limit.
fn assert_contact<S: Space>(w: &World<S>, steps: u64, what: &str) {
    let (_, t, _) = frame::<S>();
    let (normal, shear) = contact(w);
    let fn_ = kn::<S>() * OVERLAP;
    let expected = (kn::<S>() / KAPPA * slip(steps)).min(MU * fn_);
    assert!(
        (normal / fn_ - 1.0).abs() < 1e-9,
        "{}D {what}: normal force {normal} N, k_n delta = {fn_} N",
        S::DIM
    );
    assert!(
        (shear - t * expected).norm() < 1e-9 * expected,
        "{}D {what}: shear force {shear:?} N, expected {expected} N along {t:?}",
        S::DIM
    );
}

fn history_kept<S: Space>() {
    let (mut w, _) = world::<S>();
    let area = if S::DIM == 2 {
        2.0 * LAMBDA * R2
    } else {
        std::f64::consts::PI * (LAMBDA * R2).powi(2)
    };
    let ks_bar = E_BAR / (R1 + R2) / KAPPA_BAR;
    let (_, t, _) = frame::<S>();

    // Bonded: both models carry their shear; the pair is the bond's, not the linear list's.
    w.cycle(200).unwrap();
    assert_contact(&w, 200, "bonded");
    let (_, bond) = w.bonds().next().expect("the bond holds");
    let expected = ks_bar * area * slip(200);
    assert!(
        (bond.shear_force - t * expected).norm() < 1e-9 * expected,
        "{}D: bond shear {:?} N, kbar_s Abar s = {expected} N",
        S::DIM,
        bond.shear_force
    );
    assert_eq!(w.memory().linear.records, 0, "the slot runs the contact");

    // The bond breaks in shear where kbar_s s reaches the cohesion.
    let breaks_at = (COHESION / ks_bar / slip(1)).ceil() as u64;
    w.cycle(breaks_at - 200).unwrap();
    let brk = w.breaks().first().expect("the bond broke");
    assert_eq!(brk.mode, BreakMode::Shear);
    assert_eq!(brk.step, breaks_at, "{}D: tau {} Pa", S::DIM, brk.tau);
    assert_eq!(w.bond_count(), 0);
    assert_contact(&w, breaks_at, "as the bond broke");

    // The broken bond's slot runs the contact until a list build; a checkpoint taken now resumes it.
    w.cycle(100).unwrap();
    let mut steps = breaks_at + 100;
    assert_contact(&w, steps, "broken, before a list build");
    let mut resumed = World::<S>::from_checkpoint(&w.checkpoint()).unwrap();

    // A ball added out of reach makes the next step build the lists: the contact moves to the linear list.
    for world in [&mut w, &mut resumed] {
        world
            .add_ball(BallSpec::new(
                S::V::from_fn(|k| 0.1 * (k + 1) as f64),
                R1,
                RHO,
            ))
            .unwrap();
        world.cycle(200).unwrap();
    }
    steps += 200;
    assert_eq!(w.memory().linear.records, 1, "handed to the linear list");
    assert_contact(&w, steps, "handed over");

    // On to sliding at the friction limit.
    let slides_at = (MU * KAPPA * OVERLAP / slip(1)).ceil() as u64;
    for world in [&mut w, &mut resumed] {
        world.cycle(slides_at + 100 - steps).unwrap();
    }
    assert_contact(&w, slides_at + 100, "sliding");
    let bits = |w: &World<S>| {
        let (normal, shear) = contact(w);
        (normal.to_bits(), (shear.norm()).to_bits())
    };
    assert_eq!(bits(&w), bits(&resumed), "the checkpoint resumed otherwise");
}

/// A joint cut through the pair after its bond broke, before a list build handed the contact over, takes the
/// pair from the broken bond's slot: one smooth-joint contact, unglued, and no linear contact beside it.
fn joint_takes_a_broken_pair<S: Space>() {
    let (mut w, _) = world::<S>();
    let ks_bar = E_BAR / (R1 + R2) / KAPPA_BAR;
    w.cycle((COHESION / ks_bar / slip(1)).ceil() as u64 + 10)
        .unwrap();
    assert_eq!((w.bond_count(), w.contacts().count()), (0, 1));
    let (n, _, _) = frame::<S>();
    let params = JointParams::new(1e10, 0.0, 2e9, 0.5);
    w.set_joint_rule(JointRule::Jsc).unwrap();
    w.add_joint(Joint::new(n * (R1 - 0.5 * OVERLAP), n, None, params).unwrap())
        .unwrap();
    w.cycle(10).unwrap();
    let joints: Vec<_> = w.joint_contacts().collect();
    assert_eq!(joints.len(), 1, "{}D: the joint took the pair", S::DIM);
    assert!(!joints[0].bonded, "a broken bond glues nothing");
    assert_eq!(
        w.contacts().count(),
        0,
        "{}D: no linear contact beside it",
        S::DIM
    );
    assert_eq!(w.memory().linear.records, 0);
}

#[test]
fn a_joint_takes_a_broken_bonds_pair_2d() {
    joint_takes_a_broken_pair::<D2>();
}

#[test]
fn a_joint_takes_a_broken_bonds_pair_3d() {
    joint_takes_a_broken_pair::<D3>();
}

#[test]
fn bonded_contact_keeps_its_history_2d() {
    history_kept::<D2>();
}

#[test]
fn bonded_contact_keeps_its_history_3d() {
    history_kept::<D3>();
}
