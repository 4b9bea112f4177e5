//! Bad joint input is refused naming the field, and the world is left as it was.

use rockdem::space::unit;
use rockdem::{
    BallSpec, BondParams, Joint, JointParams, JointRule, Settings, Strength, Vec2, Vec3, World, D2,
    D3,
};

fn params() -> JointParams {
    JointParams::new(4e9, 31e3, 1e9, 0.5)
}

fn field_of(e: rockdem::Error) -> String {
    e.field().unwrap_or("none").to_string()
}

#[test]
fn dip_outside_its_range_is_refused() {
    let p = Vec3::default();
    for (dip, dd, field) in [
        (95.0, 0.0, "joint.dip"),
        (-5.0, 0.0, "joint.dip"),
        (30.0, 360.0, "joint.dip_direction"),
    ] {
        let e = Joint::<D3>::from_dip(p, f64::to_radians(dip), f64::to_radians(dd), None, params())
            .unwrap_err();
        assert_eq!(field_of(e), field);
    }
    let e = Joint::<D2>::from_dip(Vec2::default(), 100f64.to_radians(), 0.0, None, params())
        .unwrap_err();
    assert_eq!(field_of(e), "joint.dip");
    let e = Joint::<D2>::from_dip(Vec2::default(), f64::NAN, 0.0, None, params()).unwrap_err();
    assert_eq!(field_of(e), "joint.dip");
}

#[test]
fn zero_normal_and_bad_parameters_are_refused() {
    let e = Joint::<D2>::new(Vec2::default(), Vec2::default(), None, params()).unwrap_err();
    assert_eq!(field_of(e), "joint.normal");
    let up = unit::<Vec2>(1);
    for (p, field) in [
        (
            JointParams {
                normal_stiffness: 0.0,
                ..params()
            },
            "joint.kn_min",
        ),
        (
            JointParams {
                normal_stiffness: -1.0,
                ..params()
            },
            "joint.kn_min",
        ),
        (
            JointParams {
                closure_rate: -1.0,
                ..params()
            },
            "joint.B",
        ),
        (
            JointParams {
                shear_stiffness: f64::NAN,
                ..params()
            },
            "joint.ks",
        ),
        (
            JointParams {
                friction: -0.1,
                ..params()
            },
            "joint.mu",
        ),
        (
            JointParams {
                dilation: 2.0,
                ..params()
            },
            "joint.dilation",
        ),
    ] {
        let e = Joint::<D2>::new(Vec2::default(), up, None, p).unwrap_err();
        assert_eq!(field_of(e), field);
    }
    let e = Joint::<D2>::new(Vec2::default(), up, Some(0.0), params()).unwrap_err();
    assert_eq!(field_of(e), "joint.extent");
}

/// A joint above all balls, or a patch far to the side, has balls on one side only: refused, and the balls'
/// contacts stay as they were. Once a joint cuts the column, a parallel bond across it is refused too (the
/// pair is the joint's), and one beside it takes its pair's contact without changing what touches.
#[test]
fn joint_that_misses_the_specimen_is_refused_and_changes_nothing() {
    let mut w = World::<D2>::new(Settings::default()).unwrap();
    let ids: Vec<u64> = (0..4)
        .map(|k| {
            w.add_ball(BallSpec::new(Vec2([0.0, 1.9e-3 * k as f64]), 1e-3, 2650.0))
                .unwrap()
        })
        .collect();
    w.cycle(1).unwrap();
    let contacts = w.contact_count();
    assert_eq!(contacts, 3);
    let up = unit::<Vec2>(1);
    let above = Joint::<D2>::new(Vec2([0.0, 1.0]), up, None, params()).unwrap();
    assert_eq!(field_of(w.add_joint(above).unwrap_err()), "joint.point");
    let aside = Joint::<D2>::new(Vec2([0.5, 2.85e-3]), up, Some(1e-3), params()).unwrap();
    assert_eq!(field_of(w.add_joint(aside).unwrap_err()), "joint.point");
    assert!(w.joints().is_empty());
    assert_eq!(w.contact_count(), contacts);
    assert_eq!(w.joint_contact_count(), 0);
    // The rule can still be chosen, and a joint that cuts the column is taken.
    w.set_joint_rule(JointRule::Jsc).unwrap();
    let cut = Joint::<D2>::new(Vec2([0.0, 2.85e-3]), up, None, params()).unwrap();
    w.add_joint(cut).unwrap();
    assert_eq!(w.joint_contact_count(), 1);
    assert_eq!(w.contact_count(), contacts - 1);
    assert_eq!(
        field_of(w.set_joint_rule(JointRule::Regular).unwrap_err()),
        "joint.rule"
    );
    let bond = BondParams {
        modulus: 1e9,
        stiffness_ratio: 2.0,
        radius_multiplier: 1.0,
        tensile: Strength::exact(1e6),
        cohesion: Strength::exact(1e6),
        friction_angle: 0.0,
    };
    w.set_bond_params(bond, 1).unwrap();
    assert_eq!(
        field_of(w.add_bond(ids[1], ids[2]).unwrap_err()),
        "bond.balls"
    );
    assert_eq!(w.bond_count(), 0);
    w.add_bond(ids[0], ids[1]).unwrap();
    assert_eq!(w.bond_count(), 1);
    assert_eq!(w.joint_contact_count(), 1);
    assert_eq!(w.contact_count(), contacts - 1);
}
