//! The paper's figure 6 on a small 2D specimen: a bonded rock cut by a saw-cut smooth joint (SJCM, no joint
//! bonds) sheared under 1 MPa. With the regular rule, balls that have slid past the joint plane meet as ordinary
//! contacts and interlock: the shear stress climbs above `mu^J sigma_n` once the shear displacement nears the
//! smallest ball diameter, and bonds break along the joint. With Joint Sides Checking every contact between the
//! two sides stays a smooth joint: the shear stress stays at `mu^J sigma_n` and hardly a bond breaks. Also an
//! asymmetric case (the joint a quarter of the way up), and the friction angle of an unbonded smooth joint.
//!
//! Full-size runs (100 x 50 mm, figure 6 proper): `cargo test --release --test suite
//! jsc_no_interlocking:: -- --ignored --nocapture`.

use rockdem::genesis::{generate, GenesisOptions, Material, Specimen, SpecimenShape};
use rockdem::lab::shear::{ShearPoint, ShearRun};
use rockdem::lab::{direct_shear, ShearOptions};
use rockdem::{BondParams, JointParams, JointRule, LinearParams, Strength, D2};

const SIGMA_N: f64 = 1e6;
const MU_J: f64 = 0.5;
const D_MIN: f64 = 1e-3;
/// The packings the small comparisons run on.
const SEEDS: [u64; 6] = [1, 2, 3, 4, 5, 6];

/// Figure 6's micro parameters: D 1-1.5 mm, bonds 5 +- 1 MPa, friction 0.5, E 1.2 GPa.
fn figure6_specimen(width: f64, height: f64, seed: u64) -> Specimen<D2> {
    specimen(width, height, seed, 5e6)
}

/// Figure 6's specimen with bonds of mean strength `bond` (std a fifth of it) in tension and shear.
fn specimen(width: f64, height: f64, seed: u64, bond: f64) -> Specimen<D2> {
    let strength = Strength {
        mean: bond,
        std: 0.2 * bond,
    };
    let material = Material {
        linear: LinearParams::new(1.2e9, 2.5, 0.5),
        packing_modulus: 1.2e9,
        bond: BondParams {
            modulus: 1.2e9,
            stiffness_ratio: 2.5,
            radius_multiplier: 1.0,
            tensile: strength,
            cohesion: strength,
            friction_angle: 0.0,
        },
        density: 2650.0,
        local_damping: 0.7,
        min_radius: 0.5 * D_MIN,
        max_radius: 0.75 * D_MIN,
        porosity: 0.16,
        packing_friction: 0.0,
        seed,
    };
    let shape = SpecimenShape::Prism {
        width,
        depth: 1.0,
        height,
    };
    let options = GenesisOptions {
        threads: 2,
        ..GenesisOptions::default()
    };
    generate::<D2>(&material, shape, &options).expect("genesis")
}

/// Figure 6's smooth joint: k_n 10 GPa/m, k_s 2 GPa/m, mu 0.5.
fn figure6_joint() -> JointParams {
    JointParams::new(10e9, 0.0, 2e9, MU_J)
}

fn shear(
    specimen: &Specimen<D2>,
    rule: JointRule,
    offset: f64,
    displacement: f64,
    velocity: f64,
) -> ShearRun {
    let options = ShearOptions {
        normal_stresses: vec![SIGMA_N],
        shear_displacement: displacement,
        shear_velocity: velocity,
        rule,
        joint_offset: offset,
        ..ShearOptions::default()
    };
    let mut result =
        direct_shear(specimen, &figure6_joint(), &options, &mut |_| {}).expect("shear");
    result.runs.remove(0)
}

/// Mean of a shear stress over a band of shear displacement.
fn mean_between(run: &ShearRun, from: f64, to: f64, stress: impl Fn(&ShearPoint) -> f64) -> f64 {
    let tau: Vec<f64> = run
        .curve
        .iter()
        .filter(|p| (from..to).contains(&p.shear_displacement))
        .map(stress)
        .collect();
    tau.iter().sum::<f64>() / tau.len() as f64
}

/// Bonds broken in a run, both modes.
fn broken(run: &ShearRun) -> usize {
    run.breaks.tension + run.breaks.shear
}

fn describe(name: &str, run: &ShearRun) {
    eprintln!(
        "{name}: peak {:.3} MPa, residual {:.3} MPa (the joint's own {:.3} MPa), breaks {} tension + {} shear ({} near the joint), {} steps",
        run.peak_shear / 1e6,
        run.residual_shear / 1e6,
        run.joint_residual_shear / 1e6,
        run.breaks.tension,
        run.breaks.shear,
        run.breaks_near_joint,
        run.steps
    );
}

/// What a run gave past D_min: the walls' and the joint's own shear stress (means), and the bonds it broke.
struct Sliding {
    walls: f64,
    joint: f64,
    breaks: usize,
}

fn past_d_min(run: &ShearRun, displacement: f64) -> Sliding {
    Sliding {
        walls: mean_between(run, D_MIN, displacement, |p| p.shear_stress),
        joint: mean_between(run, D_MIN, displacement, |p| p.joint_shear_stress),
        breaks: broken(run),
    }
}

/// The median: what a typical packing gives, which one packing's gouge does not move.
fn median(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    let h = v.len() / 2;
    if v.len().is_multiple_of(2) {
        0.5 * (v[h - 1] + v[h])
    } else {
        v[h]
    }
}

/// Regular interlocks (stress above mu sigma past D_min, carried by ordinary contacts, bonds broken), JSC
/// slides at mu sigma, on the packings of `seeds` in a `height` high box 40 mm long with the joint `offset`
/// off centre, sheared 2 D_min at 0.2 m/s. So few balls line a 40 mm joint that one asperity, or one ball
/// freed by broken bonds and lodged as gouge, moves one packing's figures by 10-20% (JSC's joint 0.398 MPa on
/// seed 1 off centre); what separates the rules is asserted on the medians over the packings, and each packing
/// only within 25%. Medians, because gouge in one packing is not the joint's law, and a mere rounding decides
/// where it forms: with another rounding of the linear law (a5e6d3e), seed 6 broke 19 bonds under JSC instead
/// of 4, its joint's own residual fell to 0.209 MPa, and the mean over the six packings to 0.466 MPa.
///
/// Past D_min, JSC's joint carries `mu^J sigma_n` less what gouge takes through ordinary contacts (a few
/// percent), and the walls about 10% more: they also carry the drag of local damping on the moving half,
/// which grows with the box's speed (at 0.05 m/s they read 4% above the joint, at 0.2 m/s 10%). The regular
/// rule's excess over JSC on the walls is in part dynamic too (1.7x at 0.2 m/s, 1.14x at 0.1, 1.11x at 0.05
/// m/s): what marks the interlocking at any speed is that the joint's own contacts carry a fifth or more less
/// than JSC's, the rest going through ordinary contacts across the plane, and the bonds it breaks.
fn compare(height: f64, offset: f64, seeds: &[u64]) {
    let displacement = 2.0 * D_MIN;
    let sliding = MU_J * SIGMA_N;
    let (mut jsc, mut regular) = (vec![], vec![]);
    for &seed in seeds {
        let specimen = figure6_specimen(0.04, height, seed);
        for (rule, runs) in [
            (JointRule::Jsc, &mut jsc),
            (JointRule::Regular, &mut regular),
        ] {
            let run = shear(&specimen, rule, offset, displacement, 0.2);
            describe(&format!("seed {seed}, {rule:?}"), &run);
            runs.push(past_d_min(&run, displacement));
        }
    }
    let walls = |runs: &[Sliding]| median(runs.iter().map(|r| r.walls));
    let joint = |runs: &[Sliding]| median(runs.iter().map(|r| r.joint));
    let breaks = |runs: &[Sliding]| runs.iter().map(|r| r.breaks).sum::<usize>();
    eprintln!(
        "medians past D_min over seeds {seeds:?}: jsc joint {:.3} MPa, walls {:.3} MPa, {} breaks; regular joint {:.3} MPa, walls {:.3} MPa, {} breaks",
        joint(&jsc) / 1e6,
        walls(&jsc) / 1e6,
        breaks(&jsc),
        joint(&regular) / 1e6,
        walls(&regular) / 1e6,
        breaks(&regular)
    );
    for (seed, run) in seeds.iter().zip(&jsc) {
        assert!(
            (run.joint / sliding - 1.0).abs() < 0.25 && (run.walls / sliding - 1.0).abs() < 0.25,
            "seed {seed}: jsc's joint {} Pa and walls {} Pa past D_min, against mu sigma = {sliding} Pa",
            run.joint,
            run.walls
        );
    }
    assert!(
        (joint(&jsc) / sliding - 1.0).abs() < 0.06,
        "jsc's joint past D_min: {} Pa against mu sigma = {sliding} Pa",
        joint(&jsc)
    );
    assert!(
        (walls(&jsc) / sliding - 1.0).abs() < 0.15,
        "jsc's walls past D_min: {} Pa against mu sigma = {sliding} Pa",
        walls(&jsc)
    );
    assert!(
        walls(&regular) > 1.2 * walls(&jsc),
        "regular past D_min: {} Pa, jsc {} Pa: no interlocking shown",
        walls(&regular),
        walls(&jsc)
    );
    assert!(
        joint(&regular) < 0.8 * joint(&jsc),
        "the regular rule's joint carries {} Pa of jsc's {} Pa: nothing goes round it",
        joint(&regular),
        joint(&jsc)
    );
    assert!(
        breaks(&regular) >= 4 * breaks(&jsc).max(1),
        "bonds broken: regular {}, jsc {}",
        breaks(&regular),
        breaks(&jsc)
    );
}

#[test]
fn jsc_slides_where_the_regular_rule_interlocks() {
    compare(0.02, 0.0, &SEEDS);
}

#[test]
fn jsc_slides_where_the_regular_rule_interlocks_off_centre() {
    compare(0.024, -0.25 * 0.024, &SEEDS);
}

/// Figure 6 as the issue reads it, at full size (100 x 50 mm, 3 mm of shear at 0.05 m/s): the regular rule's
/// stress rises well above mu sigma as the displacement nears D_min (its peak at least 1.3 mu sigma, between
/// 0.5 and 2 D_min) and it breaks many more bonds near the joint; under JSC the joint's own residual and the
/// walls' stress from D_min on stay within 10% of mu sigma. At the small tests' 0.2 m/s the walls read 12%
/// above mu sigma, carrying local damping's drag on the moving half (0.562 MPa on the walls past D_min, 0.470
/// MPa on the joint's own contacts); at 0.05 m/s that drag is a quarter. (At full size the regular rule's
/// interlock does not last: once the bonds along the joint have broken it falls back, so the small tests'
/// comparison of the means past D_min does not apply here.)
#[test]
#[ignore = "figure 6 at full size: about 15 minutes"]
fn figure6_full_size() {
    let specimen = figure6_specimen(0.1, 0.05, 1);
    let displacement = 3e-3;
    let regular = shear(&specimen, JointRule::Regular, 0.0, displacement, 0.05);
    let jsc = shear(&specimen, JointRule::Jsc, 0.0, displacement, 0.05);
    describe("regular", &regular);
    describe("jsc", &jsc);
    let sliding = MU_J * SIGMA_N;
    let peak = regular
        .curve
        .iter()
        .max_by(|a, b| a.shear_stress.total_cmp(&b.shear_stress))
        .unwrap();
    assert!(
        peak.shear_stress > 1.3 * sliding,
        "regular peaks at {} Pa",
        peak.shear_stress
    );
    assert!(
        (0.5 * D_MIN..2.0 * D_MIN).contains(&peak.shear_displacement),
        "regular peaks at {} m",
        peak.shear_displacement
    );
    assert!(
        regular.breaks_near_joint >= 4 * jsc.breaks_near_joint.max(1),
        "bonds broken near the joint: regular {}, jsc {}",
        regular.breaks_near_joint,
        jsc.breaks_near_joint
    );
    assert!(
        (jsc.joint_residual_shear / sliding - 1.0).abs() < 0.1,
        "jsc's joint: residual {} Pa against mu sigma = {sliding} Pa",
        jsc.joint_residual_shear
    );
    let walls = mean_between(&jsc, D_MIN, displacement, |p| p.shear_stress);
    eprintln!(
        "jsc's walls past D_min: {:.3} MPa; regular's peak {:.3} MPa at {:.2} mm",
        walls / 1e6,
        peak.shear_stress / 1e6,
        peak.shear_displacement * 1e3
    );
    assert!(
        (walls / sliding - 1.0).abs() < 0.1,
        "jsc's walls past D_min: {walls} Pa against mu sigma = {sliding} Pa"
    );
}

/// An unbonded smooth joint between two bonded blocks (JSC) at three normal stresses: once sliding, the joint's
/// shear stress is `mu^J sigma_n` (the lid's) within 2%, and the least-squares line through the residual
/// strengths gives the friction angle `atan(mu^J)` within a degree, with figure 6's stiffnesses. Contacts that
/// form while the joint slides take up its slip (within the friction limit): started without shear, they stuck
/// until each had slid `mu^J sigma / k_s^J` itself, and tau / sigma came out 0.487 at 0.25 MPa. The joint's own
/// stresses are used because the walls' measure carries the drag of local damping on the moving half (about
/// 10% at this speed; see `ShearRun::joint_residual_shear`).
///
/// The blocks' bonds are ten times figure 6's, and none may break: with figure 6's 5 MPa, at 1 MPa a few bonds
/// along the joint break, and a ball freed so keeps its side's mark. Against its own side it then has ordinary
/// frictional contacts, so it lodges in the other block, and the passing side's balls press it into the joint:
/// its joint contacts close while they slide, their shear lags their rising normal force, and the joint's own
/// tau / sigma at 1 MPa read 0.43-0.49 on seeds 1-6 of a trial genesis (issue 11). That is gouge, not the
/// joint's law: with these bonds it was 0.5000 on seeds 1-4.
#[test]
fn smooth_joint_friction_angle_is_atan_mu() {
    let specimen = specimen(0.04, 0.02, 3, 50e6);
    let options = ShearOptions {
        normal_stresses: vec![0.25e6, 0.5e6, 1e6],
        shear_displacement: 2.0 * D_MIN,
        shear_velocity: 0.2,
        rule: JointRule::Jsc,
        ..ShearOptions::default()
    };
    let result = direct_shear(&specimen, &figure6_joint(), &options, &mut |_| {}).expect("shear");
    for run in &result.runs {
        assert_eq!(
            broken(run),
            0,
            "the blocks broke at {} Pa",
            run.normal_stress
        );
        let sliding =
            |stress: fn(&ShearPoint) -> f64| mean_between(run, D_MIN, f64::INFINITY, stress);
        let (tau, sigma) = (
            sliding(|p| p.joint_shear_stress),
            sliding(|p| p.joint_normal_stress),
        );
        let walls = sliding(|p| p.shear_stress);
        eprintln!(
            "sigma_n {:.1} MPa: joint tau {:.4} MPa, joint sigma {:.4} MPa, tau / sigma {:.4}; walls' tau / sigma_n {:.4}",
            run.normal_stress / 1e6,
            tau / 1e6,
            sigma / 1e6,
            tau / sigma,
            walls / run.normal_stress
        );
        assert!(
            (tau / sigma / MU_J - 1.0).abs() < 0.02,
            "sliding at tau / sigma = {}",
            tau / sigma
        );
        assert!(
            (sigma / run.normal_stress - 1.0).abs() < 0.05,
            "the joint carries {sigma} Pa under the lid's {} Pa",
            run.normal_stress
        );
    }
    let phi = result
        .joint_friction_angle
        .expect("three normal stresses")
        .to_degrees();
    eprintln!(
        "friction angle {phi:.2} deg, atan(mu) {:.2} deg",
        MU_J.atan().to_degrees()
    );
    assert!(
        (phi - MU_J.atan().to_degrees()).abs() < 1.0,
        "friction angle {phi} deg"
    );
}
