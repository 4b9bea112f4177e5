//! Bad input is refused with an error naming the field at fault, and a refused call leaves the world as it was.

use rockdem::space::unit;
use rockdem::{
    BallSpec, Error, LinearParams, Settings, Space, Vec2, Vec3, Vector, Wall, World, D2, D3,
};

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
        .add_ball(BallSpec::new(unit::<S::V>(0) * 0.1, 0.01, 2650.0))
        .unwrap();
    let b = w
        .add_ball(BallSpec::new(unit::<S::V>(0) * -0.1, 0.02, 2000.0))
        .unwrap();
    w.set_velocity(b, unit::<S::V>(1) * 0.3).unwrap();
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
            position: unit::<S::V>(0) * f64::INFINITY,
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
            Wall::<S>::new(nan_in::<S>(k), unit::<S::V>(1), contact),
            "wall.point",
        );
    }
    let bad = LinearParams::new(1e8, 1.0, -0.1);
    assert_field(
        "negative wall friction",
        Wall::<S>::new(S::V::zero(), unit::<S::V>(1), bad),
        "wall.contact.friction",
    );
    let bad = LinearParams::new(0.0, 1.0, 0.5);
    assert_field(
        "zero wall modulus",
        Wall::<S>::new(S::V::zero(), unit::<S::V>(1), bad),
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
        w.add_ball(BallSpec::new(unit::<S::V>(0) * x, r, 2650.0))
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

/// A ball finite but absurdly far out (more than 1e12 radii from the origin) is refused when added or moved
/// there, naming its position, and the world keeps its state. (The neighbour grid's cell count used to overflow
/// and panic; then the grid refused such a scene, but only at the next step, after the ball was in: the C ABI
/// fuzzing found the world left failing every step.)
fn huge_extent_refused<S: Space>() {
    let mut w = World::<S>::new(Settings::default()).unwrap();
    let id = w
        .add_ball(BallSpec::new(S::V::zero(), 0.01, 2650.0))
        .unwrap();
    for x in [-1e200, 1e200, 1.1e10] {
        let far = w.add_ball(BallSpec::new(unit::<S::V>(0) * x, 0.01, 2650.0));
        assert_field("a ball 1e200 m out", far, "ball.position");
        assert_field(
            "a ball moved 1e200 m out",
            w.set_position(id, unit::<S::V>(0) * x),
            "ball.position",
        );
    }
    assert_eq!(w.balls().len(), 1);
    assert_eq!(w.balls().position[0], S::V::zero());
    // 1e12 radii out is still in reach, and steps.
    w.add_ball(BallSpec::new(unit::<S::V>(0) * 0.9e10, 0.01, 2650.0))
        .unwrap();
    w.cycle(1).unwrap();
}

#[test]
fn a_huge_extent_is_refused_in_2d() {
    huge_extent_refused::<D2>();
}

#[test]
fn a_huge_extent_is_refused_in_3d() {
    huge_extent_refused::<D3>();
}

/// Each bond parameter out of range is refused by `set_bond_params` naming it, and the world keeps the bond
/// parameters it had: a bond can still be installed afterwards.
#[test]
fn bad_bond_params_are_refused_naming_the_field() {
    use rockdem::{BondParams, Strength};
    let good = BondParams {
        modulus: 1e8,
        stiffness_ratio: 2.5,
        radius_multiplier: 1.0,
        tensile: Strength::exact(1e6),
        cohesion: Strength::exact(2e6),
        friction_angle: 0.3,
    };
    let cases: [(&str, BondParams, &str); 10] = [
        (
            "zero modulus",
            BondParams {
                modulus: 0.0,
                ..good
            },
            "bond.modulus",
        ),
        (
            "NaN modulus",
            BondParams {
                modulus: f64::NAN,
                ..good
            },
            "bond.modulus",
        ),
        (
            "negative stiffness ratio",
            BondParams {
                stiffness_ratio: -1.0,
                ..good
            },
            "bond.stiffness_ratio",
        ),
        (
            "zero radius multiplier",
            BondParams {
                radius_multiplier: 0.0,
                ..good
            },
            "bond.radius_multiplier",
        ),
        (
            "zero tensile mean",
            BondParams {
                tensile: Strength::exact(0.0),
                ..good
            },
            "bond.tensile.mean",
        ),
        (
            "negative tensile std",
            BondParams {
                tensile: Strength {
                    mean: 1e6,
                    std: -1.0,
                },
                ..good
            },
            "bond.tensile.std",
        ),
        (
            "infinite cohesion",
            BondParams {
                cohesion: Strength::exact(f64::INFINITY),
                ..good
            },
            "bond.cohesion.mean",
        ),
        (
            "negative friction angle",
            BondParams {
                friction_angle: -0.1,
                ..good
            },
            "bond.friction_angle",
        ),
        (
            "friction angle of 90 deg",
            BondParams {
                friction_angle: std::f64::consts::FRAC_PI_2,
                ..good
            },
            "bond.friction_angle",
        ),
        (
            "friction angle in degrees",
            BondParams {
                friction_angle: 30.0,
                ..good
            },
            "bond.friction_angle",
        ),
    ];
    let mut w = World::<D2>::new(Settings::default()).unwrap();
    w.set_bond_params(good, 1).unwrap();
    for (what, params, field) in cases {
        assert_field(what, w.set_bond_params(params, 1), field);
    }
    let a = w
        .add_ball(BallSpec::new(unit::<Vec2>(0) * 0.0, 0.01, 2650.0))
        .unwrap();
    let b = w
        .add_ball(BallSpec::new(unit::<Vec2>(0) * 0.02, 0.01, 2650.0))
        .unwrap();
    w.add_bond(a, b).unwrap();
    assert_eq!(
        w.bond_count(),
        1,
        "the refused calls left no bond parameters to bond with"
    );
}

/// The loading options of the compression tests, each refused naming its field.
#[test]
fn bad_loading_options_are_refused_naming_the_field() {
    use rockdem::lab::LoadingOptions;
    let good = LoadingOptions::default();
    good.validate().unwrap();
    for (what, options, field) in [
        (
            "zero strain rate",
            LoadingOptions {
                strain_rate: 0.0,
                ..good
            },
            "loading.strain_rate",
        ),
        (
            "NaN strain rate",
            LoadingOptions {
                strain_rate: f64::NAN,
                ..good
            },
            "loading.strain_rate",
        ),
        (
            "negative max strain",
            LoadingOptions {
                max_strain: -0.01,
                ..good
            },
            "loading.max_strain",
        ),
        (
            "no steps between points",
            LoadingOptions {
                record_every: 0,
                ..good
            },
            "loading.record_every",
        ),
        (
            "stop fraction 1",
            LoadingOptions {
                stop_fraction: 1.0,
                ..good
            },
            "loading.stop_fraction",
        ),
        (
            "negative stop fraction",
            LoadingOptions {
                stop_fraction: -0.1,
                ..good
            },
            "loading.stop_fraction",
        ),
        (
            "NaN stop fraction",
            LoadingOptions {
                stop_fraction: f64::NAN,
                ..good
            },
            "loading.stop_fraction",
        ),
        (
            "density scaling beyond the last quantile",
            LoadingOptions {
                density_scaling: Some(1.5),
                ..good
            },
            "loading.density_scaling",
        ),
        (
            "NaN density scaling",
            LoadingOptions {
                density_scaling: Some(f64::NAN),
                ..good
            },
            "loading.density_scaling",
        ),
    ] {
        assert_field(what, options.validate(), field);
    }
}

/// A servo asked for a negative stress, a zero area or no speed is refused naming the field, and the wall
/// keeps the motion it had.
#[test]
fn bad_servo_settings_are_refused_naming_the_field() {
    let mut w = World::<D3>::new(Settings::default()).unwrap();
    let contact = LinearParams::new(1e8, 1.0, 0.5);
    let k = w.add_wall(Wall::new(Vec3::zero(), unit::<Vec3>(2), contact).unwrap());
    let v = unit::<Vec3>(2) * -0.01;
    w.set_wall_velocity(k, v).unwrap();
    for (what, (stress, area, speed), field) in [
        (
            "negative target stress",
            (-1e5, 1e-2, 0.1),
            "wall.servo.target_stress",
        ),
        (
            "NaN target stress",
            (f64::NAN, 1e-2, 0.1),
            "wall.servo.target_stress",
        ),
        ("zero area", (1e5, 0.0, 0.1), "wall.servo.area"),
        (
            "infinite area",
            (1e5, f64::INFINITY, 0.1),
            "wall.servo.area",
        ),
        ("zero speed", (1e5, 1e-2, 0.0), "wall.servo.max_speed"),
    ] {
        assert_field(what, w.set_wall_servo(k, stress, area, speed), field);
    }
    // Still driven, not servo-controlled: a step moves it by its velocity.
    let before = w.walls()[k].point;
    w.cycle(1).unwrap();
    let moved = w.walls()[k].point - before;
    assert!(
        (moved.get(2) / (v.get(2) * w.time()) - 1.0).abs() < 1e-12,
        "the wall moved {moved:?}"
    );
}
