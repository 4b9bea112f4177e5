//! Bad input is refused with an error naming the field at fault, and a refused call leaves the world as it was.

use rockdem::{BallSpec, Error, LinearParams, Settings, Space, Vector, Wall, World, D2, D3};

fn unit<S: Space>(k: usize) -> S::V {
    S::V::from_fn(|i| if i == k { 1.0 } else { 0.0 })
}

fn nan_in<S: Space>(k: usize) -> S::V {
    S::V::from_fn(|i| if i == k { f64::NAN } else { 0.5 })
}

/// The error a `Result` holds, with a message naming the case when it unexpectedly succeeded.
fn refused<T: std::fmt::Debug>(what: &str, r: rockdem::Result<T>) -> Error {
    match r {
        Ok(v) => panic!("{what}: accepted ({v:?})"),
        Err(e) => e,
    }
}

fn assert_field<T: std::fmt::Debug>(what: &str, r: rockdem::Result<T>, field: &str) {
    let e = refused(what, r);
    assert_eq!(e.field(), Some(field), "{what}: {e}");
    assert!(
        e.to_string().contains(field),
        "{what}: the message '{e}' does not name {field}"
    );
}

fn ball_specs_refused<S: Space>() {
    let mut w = World::<S>::new(Settings::default()).unwrap();
    let a = w
        .add_ball(BallSpec::new(unit::<S>(0) * 0.1, 0.01, 2650.0))
        .unwrap();
    let b = w
        .add_ball(BallSpec::new(unit::<S>(0) * -0.1, 0.02, 2000.0))
        .unwrap();
    w.set_velocity(b, unit::<S>(1) * 0.3).unwrap();
    let before = (
        w.balls().id.clone(),
        w.balls().position.clone(),
        w.balls().velocity.clone(),
        w.balls().radius.clone(),
        w.balls().mass.clone(),
    );

    let ok = BallSpec::<S>::new(S::V::zero(), 0.01, 2650.0);
    assert_field(
        "negative radius",
        w.add_ball(BallSpec {
            radius: -0.01,
            ..ok
        }),
        "ball.radius",
    );
    assert_field(
        "zero radius",
        w.add_ball(BallSpec { radius: 0.0, ..ok }),
        "ball.radius",
    );
    assert_field(
        "NaN radius",
        w.add_ball(BallSpec {
            radius: f64::NAN,
            ..ok
        }),
        "ball.radius",
    );
    for k in 0..S::DIM {
        assert_field(
            "NaN position",
            w.add_ball(BallSpec {
                position: nan_in::<S>(k),
                ..ok
            }),
            "ball.position",
        );
    }
    assert_field(
        "infinite position",
        w.add_ball(BallSpec {
            position: unit::<S>(0) * f64::INFINITY,
            ..ok
        }),
        "ball.position",
    );
    assert_field(
        "zero density",
        w.add_ball(BallSpec { density: 0.0, ..ok }),
        "ball.density",
    );
    assert_field(
        "negative density",
        w.add_ball(BallSpec {
            density: -1.0,
            ..ok
        }),
        "ball.density",
    );
    assert_field(
        "NaN velocity",
        w.add_ball(BallSpec {
            velocity: nan_in::<S>(0),
            ..ok
        }),
        "ball.velocity",
    );

    // Setters on an existing ball check their values too.
    assert_field(
        "NaN velocity set",
        w.set_velocity(a, nan_in::<S>(0)),
        "ball.velocity",
    );
    assert_field(
        "NaN position set",
        w.set_position(a, nan_in::<S>(0)),
        "ball.position",
    );
    assert_field("negative radius set", w.set_radius(a, -1.0), "ball.radius");

    // Unknown ids are NotFound, naming what was looked up.
    let e = refused("unknown id", w.set_velocity(999, S::V::zero()));
    assert_eq!(
        e,
        Error::NotFound {
            what: "ball",
            id: 999
        }
    );
    assert_eq!(e.field(), None);
    assert!(
        e.to_string().contains("ball") && e.to_string().contains("999"),
        "{e}"
    );
    assert!(matches!(
        w.remove_ball(999),
        Err(Error::NotFound {
            what: "ball",
            id: 999
        })
    ));
    assert!(matches!(
        w.wall_mut(7),
        Err(Error::NotFound {
            what: "wall",
            id: 7
        })
    ));

    // Nothing above changed the world's balls.
    let after = (
        w.balls().id.clone(),
        w.balls().position.clone(),
        w.balls().velocity.clone(),
        w.balls().radius.clone(),
        w.balls().mass.clone(),
    );
    assert_eq!(before, after);

    // And the world still works: the next ball is accepted, with a fresh id, and the world cycles.
    let c = w.add_ball(ok).unwrap();
    assert!(c != a && c != b);
    assert_eq!(w.balls().len(), 3);
    w.cycle(10).unwrap();
    for x in &w.balls().position {
        assert!(x.is_finite());
    }
}

fn walls_refused<S: Space>() {
    let contact = LinearParams::new(1e8, 1.0, 0.5);
    assert_field(
        "zero wall normal",
        Wall::<S>::new(S::V::zero(), S::V::zero(), contact),
        "wall.normal",
    );
    assert_field(
        "NaN wall normal",
        Wall::<S>::new(S::V::zero(), nan_in::<S>(0), contact),
        "wall.normal",
    );
    for k in 0..S::DIM {
        assert_field(
            "NaN wall point",
            Wall::<S>::new(nan_in::<S>(k), unit::<S>(1), contact),
            "wall.point",
        );
    }
    let bad = LinearParams::new(1e8, 1.0, -0.1);
    assert_field(
        "negative wall friction",
        Wall::<S>::new(S::V::zero(), unit::<S>(1), bad),
        "wall.contact.friction",
    );
    let bad = LinearParams::new(0.0, 1.0, 0.5);
    assert_field(
        "zero wall modulus",
        Wall::<S>::new(S::V::zero(), unit::<S>(1), bad),
        "wall.contact.modulus",
    );
}

/// A world, or why it was refused (a `World` has no `Debug` to print).
fn world<S: Space>(settings: Settings<S>) -> rockdem::Result<()> {
    World::new(settings).map(|_| ())
}

fn settings_refused<S: Space>() {
    let linear = LinearParams::new(1e8, 1.0, -0.5);
    assert_field(
        "negative friction",
        world::<S>(Settings {
            linear,
            ..Default::default()
        }),
        "settings.linear.friction",
    );
    let mut linear = LinearParams::new(1e8, 1.0, 0.5);
    linear.normal_damping = -0.1;
    assert_field(
        "negative dashpot",
        world::<S>(Settings {
            linear,
            ..Default::default()
        }),
        "settings.linear.normal_damping",
    );
    assert_field(
        "negative stiffness ratio",
        world::<S>(Settings {
            linear: LinearParams::new(1e8, -1.0, 0.5),
            ..Default::default()
        }),
        "settings.linear.stiffness_ratio",
    );
    for alpha in [-0.1, 1.0, f64::NAN] {
        assert_field(
            "bad local damping",
            world::<S>(Settings {
                local_damping: alpha,
                ..Default::default()
            }),
            "settings.local_damping",
        );
    }
    assert_field(
        "zero fixed timestep",
        world::<S>(Settings {
            fixed_dt: Some(0.0),
            ..Default::default()
        }),
        "settings.fixed_dt",
    );
    for safety in [0.0, 1.5, f64::INFINITY] {
        assert_field(
            &format!("safety factor {safety}"),
            world::<S>(Settings {
                safety,
                ..Default::default()
            }),
            "settings.safety",
        );
    }
    assert_field(
        "NaN gravity",
        world::<S>(Settings {
            gravity: nan_in::<S>(0),
            ..Default::default()
        }),
        "settings.gravity",
    );

    // A refused settings change keeps the old settings.
    let mut w = World::<S>::new(Settings::default()).unwrap();
    assert_field(
        "bad settings change",
        w.set_settings(Settings {
            local_damping: -0.5,
            ..Default::default()
        }),
        "settings.local_damping",
    );
    assert_eq!(w.settings().local_damping, 0.0);
}

/// A bond joins two balls that touch or nearly touch; one across a gap wider than half the smaller radius is
/// refused, and so is every bond of the call.
fn distant_bond_refused<S: Space>() {
    let mut w = World::<S>::new(Settings::default()).unwrap();
    let strength = rockdem::Strength::exact(1e6);
    let params = rockdem::BondParams {
        modulus: 1e8,
        stiffness_ratio: 1.0,
        radius_multiplier: 1.0,
        tensile: strength,
        cohesion: strength,
        friction_angle: 0.0,
    };
    w.set_bond_params(params, 1).unwrap();
    let mut ball = |x: f64, r: f64| {
        w.add_ball(BallSpec::new(unit::<S>(0) * x, r, 2650.0))
            .unwrap()
    };
    let (a, b, c) = (ball(0.0, 0.01), ball(0.0195, 0.01), ball(0.0452, 0.01));
    // b-c: a gap of 0.0057 m beyond half of 0.01.
    assert_field("distant pair", w.add_bonds(&[(a, b), (b, c)]), "bond.balls");
    assert_eq!(w.bond_count(), 0, "a refused call installs nothing");
    w.add_bonds(&[(a, b)]).unwrap();
    assert_eq!(w.bond_count(), 1);
}

#[test]
fn distant_bonds_are_refused_in_2d() {
    distant_bond_refused::<D2>();
}

#[test]
fn distant_bonds_are_refused_in_3d() {
    distant_bond_refused::<D3>();
}

#[test]
fn bad_balls_are_refused_in_2d() {
    ball_specs_refused::<D2>();
}

#[test]
fn bad_balls_are_refused_in_3d() {
    ball_specs_refused::<D3>();
}

#[test]
fn bad_walls_are_refused_in_2d() {
    walls_refused::<D2>();
}

#[test]
fn bad_walls_are_refused_in_3d() {
    walls_refused::<D3>();
}

#[test]
fn bad_settings_are_refused_in_2d() {
    settings_refused::<D2>();
}

#[test]
fn bad_settings_are_refused_in_3d() {
    settings_refused::<D3>();
}

/// Genesis options are checked before any ball is placed: an isotropic stress of zero used to give a NaN
/// growth factor and a silent loop to the step cap.
#[test]
fn bad_genesis_options_are_refused() {
    use rockdem::genesis::{pack, GenesisOptions, Material, SpecimenShape};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/examples/table2.toml");
    let micro = rockdem::micro::MicroParams::from_path(&path).unwrap();
    let material = Material::from_micro(&micro);
    let shape = SpecimenShape::from_micro(&micro, 2).unwrap();
    for (options, field) in [
        (
            GenesisOptions {
                isotropic_stress: 0.0,
                ..Default::default()
            },
            "genesis.isotropic_stress",
        ),
        (
            GenesisOptions {
                isotropic_stress: f64::NAN,
                ..Default::default()
            },
            "genesis.isotropic_stress",
        ),
        (
            GenesisOptions {
                gap_tolerance: -1e-6,
                ..Default::default()
            },
            "genesis.gap_tolerance",
        ),
        (
            GenesisOptions {
                gap_tolerance: 2.0,
                ..Default::default()
            },
            "genesis.gap_tolerance",
        ),
    ] {
        assert_field(
            field,
            pack::<D2>(&material, shape, &options).map(|_| ()),
            field,
        );
    }
}

/// Balls finite but absurdly far apart: the neighbour grid refuses the extent, naming the positions, and the
/// world keeps its state (the cell count used to overflow and panic).
fn huge_extent_refused<S: Space>() {
    let mut w = World::<S>::new(Settings::default()).unwrap();
    for x in [-1e200, 0.0, 1e200] {
        w.add_ball(BallSpec::new(unit::<S>(0) * x, 0.01, 2650.0))
            .unwrap();
    }
    assert_field("balls 1e200 m apart", w.cycle(1), "ball.position");
    assert_eq!(w.steps(), 0);
    assert_eq!(w.balls().position[2], unit::<S>(0) * 1e200);
}

#[test]
fn a_huge_extent_is_refused_in_2d() {
    huge_extent_refused::<D2>();
}

#[test]
fn a_huge_extent_is_refused_in_3d() {
    huge_extent_refused::<D3>();
}
