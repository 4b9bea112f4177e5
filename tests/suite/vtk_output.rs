//! The VTK frame a world writes is read back by a real reader (meshio, from PyPI): the point and cell counts,
//! the radius array, the bonds, the break, the wall, the joint and the JSC side marks are the world's. Where
//! python3 cannot import meshio the test says so and passes, unless `ROCKDEM_REQUIRE_MESHIO=1` (set by
//! `.ci/run`, which installs it) makes that a failure.

use std::process::Command;

use rockdem::{
    BallSpec, BondParams, Joint, JointParams, JointRule, LinearParams, Settings, Strength, Vec3,
    Vector, Wall, World, D3,
};

const R: f64 = 1e-3;

fn up() -> Vec3 {
    Vec3::from_fn(|k| if k == 2 { 1.0 } else { 0.0 })
}

/// Four touching balls in a column, bonded; a joint between the second and the third; the top bond pulled
/// apart.
fn column() -> World<D3> {
    let settings = Settings::<D3> {
        local_damping: 0.7,
        linear: LinearParams::new(1e8, 2.0, 0.5),
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    let bond = BondParams {
        modulus: 1e8,
        stiffness_ratio: 2.0,
        radius_multiplier: 1.0,
        tensile: Strength::exact(1e5),
        cohesion: Strength::exact(1e9),
        friction_angle: 0.0,
    };
    w.set_bond_params(bond, 1).unwrap();
    let ids: Vec<u64> = (0..4)
        .map(|k| {
            w.add_ball(BallSpec::new(up() * (2.0 * R * k as f64), R, 2650.0))
                .unwrap()
        })
        .collect();
    assert_eq!(w.install_bonds(1e-6).unwrap(), 3);
    w.add_wall(Wall::new(up() * -R, up(), LinearParams::new(1e8, 2.0, 0.0)).unwrap());
    w.set_joint_rule(JointRule::Jsc).unwrap();
    let joint = Joint::new(
        up() * (3.0 * R),
        up(),
        None,
        JointParams::new(4e9, 0.0, 1e9, 0.5),
    );
    w.add_joint(joint.unwrap()).unwrap();
    assert_eq!(w.bond_count(), 2);
    w.set_external_force(ids[3], up() * 10.0).unwrap();
    while w.breaks().is_empty() {
        w.cycle(1).unwrap();
        assert!(w.steps() < 10_000, "the top bond held");
    }
    w
}

fn meshio_available() -> bool {
    let found = Command::new("python3")
        .args(["-c", "import meshio"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !found && std::env::var_os("ROCKDEM_REQUIRE_MESHIO").is_some_and(|v| v == "1") {
        panic!("ROCKDEM_REQUIRE_MESHIO=1 but python3 cannot import meshio");
    }
    found
}

#[test]
fn a_vtk_frame_reads_back_as_the_world() {
    if !meshio_available() {
        eprintln!(
            "meshio not found (python3 -m pip install meshio): the VTK frame was not read back"
        );
        return;
    }
    let w = column();
    let dir = std::env::temp_dir().join(format!("rockdem-vtk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("frame.vtu");
    w.write_vtk(&path).unwrap();
    let script = r#"
import sys, meshio
m = meshio.read(sys.argv[1])
kinds = [int(k) for block in m.cell_data["kind"] for k in block.ravel()]
sides = [int(s) for s in m.point_data["joint_0_side"].ravel()[:4]]
print(len(m.points), sum(len(b.data) for b in m.cells), kinds.count(0), kinds.count(1), kinds.count(2),
      kinds.count(3), kinds.count(4), " ".join(repr(float(r)) for r in m.point_data["radius"].ravel()[:4]),
      " ".join(map(str, sides)))
"#;
    let out = Command::new("python3")
        .args(["-c", script, path.to_str().unwrap()])
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "meshio: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    println!("meshio read: {text}");
    let v: Vec<&str> = text.split_whitespace().collect();
    let count = |k: usize| v[k].parse::<usize>().unwrap();
    // Points: 4 balls, 1 break, the wall's and the joint's 4 corners each.
    assert_eq!(count(0), 4 + 1 + 4 + 4);
    assert_eq!(count(1), 4 + 1 + 1 + 1 + 1);
    assert_eq!(
        (count(2), count(3), count(4)),
        (4, w.bond_count(), w.breaks().len())
    );
    assert_eq!((count(5), count(6)), (1, 1));
    for (k, r) in v[7..11].iter().enumerate() {
        assert_eq!(r.parse::<f64>().unwrap(), w.balls().radius[k]);
    }
    assert_eq!(v[11..15], ["-1", "-1", "1", "1"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
