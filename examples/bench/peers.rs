//! The scenes shared with LAMMPS, LIGGGHTS and YADE (`../shared/bench/README.md`), read from the same packing
//! files the peers read, with the same stiffness, friction, timestep and skin.
//!
//! Our linear law takes its stiffness from the deformability method (`k_n = E* pi min(R)^2 / (R1 + R2)`), not a
//! constant: E* is chosen so that a pair of two mean-radius balls has the peers' k_n = 1e5 N/m, so the
//! smaller pairs are a little softer and the larger ones a little stiffer than the peers' (radii 0.8-1.2 mm,
//! so k_n spans 0.8e5 to 1.2e5 N/m). A ball-wall contact (`L = R`) is twice as stiff as a ball-ball one
//! of the same ball, where LAMMPS keeps 1e5. The parallel bond's modulus is chosen the same way.

use std::path::Path;

use rockdem::{
    BallSpec, BondParams, Fixity, LinearParams, Settings, Strength, Vec3, Wall, World, D3,
};

use super::{v3, Scene};

pub const DENSITY: f64 = 2650.0;
/// The peers' pair stiffness [N/m] and shear-to-normal ratio (k_s = 2/7 k_n).
const PEER_KN: f64 = 1e5;
const PEER_KAPPA: f64 = 3.5;
const PEER_FRICTION: f64 = 0.5;
const PEER_DT: f64 = 2e-6;
const PEER_SKIN: f64 = 2e-4;
/// S1's LAMMPS damping is `gamma_n = 57700 1/s` on the effective mass, a restitution of about 0.5 for the
/// mean pair: a critical damping ratio of `-ln e / sqrt(pi^2 + ln^2 e)`; the shear dashpot is half of it
/// (`gamma_t = gamma_n / 2`) on the softer shear spring: ratio `0.5 sqrt(7/2)` of the normal one's.
const S1_RESTITUTION: f64 = 0.5;
/// S1's box: walls at x, y = 0 and 50 mm and the floor z = 0, no lid.
const S1_BOX: f64 = 0.05;
const GRAVITY: f64 = -9.81;
/// S2: YADE JCFpm's bonds (every pair closer than 1.2 (R1 + R2)), strengths and local damping.
const S2_BOND_FACTOR: f64 = 1.2;
const S2_TENSILE: f64 = 0.3e6;
const S2_COHESION: f64 = 3e6;
const S2_LOCAL_DAMPING: f64 = 0.2;
const S2_STRAIN_RATE: f64 = 1.0;

/// One sphere of a packing file: centre, radius and (S2) its type.
struct Sphere {
    centre: Vec3,
    radius: f64,
    kind: u32,
}

/// The spheres of `path` (`x y z r` or `x y z r type` lines, `#` comments) and its comment lines.
fn read_packing(path: &Path, typed: bool) -> rockdem::Result<(Vec<Sphere>, Vec<String>)> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        rockdem::Error::invalid("input", format!("cannot read {}: {e}", path.display()))
    })?;
    let mut spheres = vec![];
    let mut comments = vec![];
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(c) = line.strip_prefix('#') {
            comments.push(c.to_string());
            continue;
        }
        let bad = |what: &str| {
            rockdem::Error::invalid(
                "input",
                format!("{} line {}: {what}", path.display(), n + 1),
            )
        };
        let fields: Vec<f64> = line
            .split_whitespace()
            .map(|f| {
                f.parse::<f64>()
                    .map_err(|_| bad(&format!("`{f}` is not a number")))
            })
            .collect::<rockdem::Result<_>>()?;
        let want = if typed { 5 } else { 4 };
        if fields.len() != want {
            return Err(bad(&format!(
                "expected {want} numbers, found {}",
                fields.len()
            )));
        }
        spheres.push(Sphere {
            centre: v3(fields[0], fields[1], fields[2]),
            radius: fields[3],
            kind: if typed { fields[4] as u32 } else { 1 },
        });
    }
    if spheres.len() < 2 {
        return Err(rockdem::Error::invalid(
            "input",
            format!("{} holds fewer than two spheres", path.display()),
        ));
    }
    Ok((spheres, comments))
}

/// The modulus that gives a pair of two balls of the mean radius the stiffness `kn`: `kn = E pi R / 2`.
fn modulus_for(kn: f64, spheres: &[Sphere]) -> f64 {
    let mean = spheres.iter().map(|s| s.radius).sum::<f64>() / spheres.len() as f64;
    2.0 * kn / (std::f64::consts::PI * mean)
}

fn damping_ratio(restitution: f64) -> f64 {
    let l = restitution.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// Our critical-timestep estimate (`sqrt(m / K)` over every bond and listed pair, half the exact single-spring
/// limit, shrunk further for the dashpots) puts some balls under the peers' 2e-6 s (S2's most-bonded; S1's
/// since the estimate accounts for the dashpots: 1.8e-6 s), which a fixed step may not exceed. Both scenes run
/// at the automatic step instead, at most the peers'. A step does the same work whatever its length, so the
/// throughput compares; the report gives the step taken.
fn peer_settings(linear: LinearParams, gravity: f64, local_damping: f64) -> Settings<D3> {
    Settings::<D3> {
        gravity: v3(0.0, 0.0, gravity),
        local_damping,
        max_dt: PEER_DT,
        skin: Some(PEER_SKIN),
        linear,
        ..Default::default()
    }
}

/// S1: the settled granular packing in its five-walled box under gravity.
pub fn s1_scene(path: &Path) -> rockdem::Result<Scene> {
    let (spheres, _) = read_packing(path, false)?;
    let modulus = modulus_for(PEER_KN, &spheres);
    let beta = damping_ratio(S1_RESTITUTION);
    let linear = LinearParams {
        normal_damping: beta,
        shear_damping: 0.5 * PEER_KAPPA.sqrt() * beta,
        ..LinearParams::new(modulus, PEER_KAPPA, PEER_FRICTION)
    };
    let mut world = World::new(peer_settings(linear, GRAVITY, 0.0))?;
    for s in &spheres {
        world.add_ball(BallSpec::new(s.centre, s.radius, DENSITY))?;
    }
    let walls = [
        (v3(0.0, 0.0, 0.0), v3(0.0, 0.0, 1.0)),
        (v3(0.0, 0.0, 0.0), v3(1.0, 0.0, 0.0)),
        (v3(S1_BOX, 0.0, 0.0), v3(-1.0, 0.0, 0.0)),
        (v3(0.0, 0.0, 0.0), v3(0.0, 1.0, 0.0)),
        (v3(0.0, S1_BOX, 0.0), v3(0.0, -1.0, 0.0)),
    ];
    for (point, normal) in walls {
        world.add_wall(Wall::new(point, normal, linear)?);
    }
    Ok(Scene {
        world,
        params: vec![
            ("pair_kn_mean_n_m", PEER_KN),
            ("contact_modulus_pa", modulus),
            ("kappa", PEER_KAPPA),
            ("contact_friction", PEER_FRICTION),
            ("normal_damping_ratio", linear.normal_damping),
            ("shear_damping_ratio", linear.shear_damping),
            ("peer_timestep_s", PEER_DT),
            ("skin_m", PEER_SKIN),
            ("gravity_z_m_s2", GRAVITY),
        ],
        platens: None,
    })
}

/// S2: the bonded cylinder, its bottom and top layers (types 2 and 3) driven towards each other as platens.
pub fn s2_scene(path: &Path, seed: u64) -> rockdem::Result<Scene> {
    let (spheres, comments) = read_packing(path, true)?;
    let length = comments
        .iter()
        .find_map(|c| c.split("L0 =").nth(1))
        .and_then(|v| v.trim().parse::<f64>().ok())
        .ok_or_else(|| {
            rockdem::Error::invalid("input", "the S2 header gives no `L0 = <length>`")
        })?;
    let modulus = modulus_for(PEER_KN, &spheres);
    let linear = LinearParams::new(modulus, PEER_KAPPA, PEER_FRICTION);
    let mut world = World::new(peer_settings(linear, 0.0, S2_LOCAL_DAMPING))?;
    let speed = 0.5 * S2_STRAIN_RATE * length;
    let mut ids = Vec::with_capacity(spheres.len());
    for s in &spheres {
        let id = world.add_ball(BallSpec::new(s.centre, s.radius, DENSITY))?;
        let v = match s.kind {
            2 => speed,
            3 => -speed,
            _ => 0.0,
        };
        if v != 0.0 {
            world.set_fixity(id, Fixity::ALL)?;
            world.set_velocity(id, v3(0.0, 0.0, v))?;
        }
        ids.push(id);
    }
    let bond = BondParams {
        modulus,
        stiffness_ratio: PEER_KAPPA,
        radius_multiplier: 1.0,
        tensile: Strength::exact(S2_TENSILE),
        cohesion: Strength::exact(S2_COHESION),
        friction_angle: PEER_FRICTION.atan(),
    };
    world.set_bond_params(bond, seed)?;
    world.add_bonds(&bonded_pairs(&spheres, &ids))?;
    Ok(Scene {
        world,
        params: vec![
            ("pair_kn_mean_n_m", PEER_KN),
            ("contact_modulus_pa", modulus),
            ("bond_modulus_pa", modulus),
            ("kappa", PEER_KAPPA),
            ("tensile_pa", S2_TENSILE),
            ("cohesion_pa", S2_COHESION),
            ("contact_friction", PEER_FRICTION),
            ("local_damping", S2_LOCAL_DAMPING),
            ("strain_rate_1_s", S2_STRAIN_RATE),
            ("platen_speed_m_s", speed),
            ("skin_m", PEER_SKIN),
        ],
        platens: None,
    })
}

/// Every pair closer than S2_BOND_FACTOR (R1 + R2), found on a grid of cells as wide as the longest bond.
fn bonded_pairs(spheres: &[Sphere], ids: &[u64]) -> Vec<(u64, u64)> {
    let max_r = spheres.iter().map(|s| s.radius).fold(0.0, f64::max);
    let cell = 2.0 * S2_BOND_FACTOR * max_r;
    let key = |x: &Vec3| x.0.map(|c| (c / cell).floor() as i64);
    let mut cells: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    for (k, s) in spheres.iter().enumerate() {
        cells.entry(key(&s.centre)).or_default().push(k);
    }
    let mut pairs = vec![];
    for (a, s) in spheres.iter().enumerate() {
        let c = key(&s.centre);
        for d in 0..27 {
            let n = [c[0] + d % 3 - 1, c[1] + (d / 3) % 3 - 1, c[2] + d / 9 - 1];
            for &b in cells.get(&n).into_iter().flatten() {
                let t = &spheres[b];
                let dist = (0..3)
                    .map(|k| (t.centre.0[k] - s.centre.0[k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                if b > a && dist < S2_BOND_FACTOR * (s.radius + t.radius) {
                    pairs.push((ids[a], ids[b]));
                }
            }
        }
    }
    pairs
}
