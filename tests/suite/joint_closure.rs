//! Joint normal closure on the paper's specimen (Table 2 micro parameters, 2D axial section of the 50 x 100 mm
//! cylinder) cut by a horizontal joint at mid-height: the SJCM (constant k_n^J) closes linearly, the MSJCM
//! (`k_n^J = max(k_n_min^J, B^J sigma)`) exponentially, and the fitted B of `sigma = A exp(B D)` from the joint
//! contacts' closure, and from the lab's measure (jointed minus intact shortening), is B^J within 10% (the
//! paper: B^J = 31.0 /mm gave 28.9 /mm in PFC3D). The 2D joint has about 20 contacts and the lab's measure
//! also carries the rock's own cracking near the platens, so one specimen's lab B moves by 10-15% with the
//! packing: B is the mean over three seeds. Run with `--nocapture` for the figures.

use std::path::Path;

use rockdem::genesis::{generate, GenesisOptions, Material, Specimen, SpecimenShape};
use rockdem::lab::{closure, ClosureOptions, ClosureResult, LoadingOptions};
use rockdem::micro::MicroParams;
use rockdem::{JointParams, D2};

fn table2_specimen(seed: u64) -> Specimen<D2> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/examples/table2.toml");
    let mut micro = MicroParams::from_path(&path).expect("table2.toml");
    micro.seed = seed;
    let shape = SpecimenShape::from_micro(&micro, 2).expect("shape");
    let options = GenesisOptions {
        threads: 2,
        ..GenesisOptions::default()
    };
    generate::<D2>(&Material::from_micro(&micro), shape, &options).expect("genesis")
}

fn run(specimen: &Specimen<D2>, b: f64) -> ClosureResult {
    let joint = JointParams::new(4.0e9, b, 1.0e9, 0.5);
    let r = closure(specimen, &joint, &ClosureOptions::default(), &mut |_| {}).expect("closure");
    for (name, f) in [("contacts", r.contact_fit), ("lab", r.lab_fit)] {
        eprintln!(
            "B^J {:.1} /mm, {name}: A {:.4e} Pa, B {:.2} /mm, R2 {:.4} (linear R2 {:.4}), {} points",
            b / 1e3,
            f.a,
            f.b / 1e3,
            f.r2,
            f.linear_r2,
            f.points
        );
    }
    eprintln!(
        "{} joint contacts, breaks {:?}, {} steps, {:.1} s",
        r.joint_contacts, r.breaks, r.steps, r.wall_s
    );
    r
}

/// On the packings of three seeds. Each packing's SJCM closure is straighter than exponential and its MSJCM
/// closure more exponential than straight; B, from the contacts and from the lab's measure, is B^J within 10%
/// on the mean over the three. With about 20 contacts on the joint, contacts that engage as it closes bend a
/// packing's SJCM line (linear R^2 0.975 on one packing tried) and move its B by 10-15%.
#[test]
fn sjcm_closes_linearly_msjcm_exponentially_with_b_from_the_joint() {
    let seeds = [1, 2, 3];
    let (mut contacts_b, mut lab_b) = (0.0, 0.0);
    for seed in seeds {
        let specimen = table2_specimen(seed);
        let sjcm = run(&specimen, 0.0).contact_fit;
        assert!(
            sjcm.linear_r2 > 0.97 && sjcm.linear_r2 > sjcm.r2,
            "seed {seed}: SJCM closure should be linear: {sjcm:?}"
        );
        let msjcm = run(&specimen, 31.0e3);
        let f = msjcm.contact_fit;
        assert!(
            f.r2 > 0.98 && f.r2 > f.linear_r2,
            "seed {seed}: MSJCM closure should be exponential: {f:?}"
        );
        contacts_b += f.b / seeds.len() as f64;
        lab_b += msjcm.lab_fit.b / seeds.len() as f64;
    }
    for (name, b) in [("contacts", contacts_b), ("lab", lab_b)] {
        eprintln!("mean B over seeds {seeds:?} ({name}): {:.2} /mm", b / 1e3);
        assert!(
            (b / 31.0e3 - 1.0).abs() < 0.1,
            "fitted B ({name}, mean of 3 seeds) {} /mm against B^J 31 /mm",
            b / 1e3
        );
    }
}

/// The closure test loads with the lab's density scaling: fewer steps than with the true inertia and the same B
/// on the same packing. (Cutting the joint leaves the specimen without stiffness sums until its next step, and
/// density scaling, which picks its target from them, used to stay off there.)
#[test]
fn closure_loads_with_density_scaling_to_the_same_b() {
    let s = table2_specimen(1);
    let joint = JointParams::new(4.0e9, 31e3, 1.0e9, 0.5);
    let scaled = closure(&s, &joint, &ClosureOptions::default(), &mut |_| {}).expect("closure");
    let defaults = ClosureOptions::default();
    let unscaled = ClosureOptions {
        loading: LoadingOptions {
            density_scaling: None,
            ..defaults.loading
        },
        ..defaults
    };
    let true_inertia = closure(&s, &joint, &unscaled, &mut |_| {}).expect("closure");
    let (a, b) = (scaled.contact_fit.b, true_inertia.contact_fit.b);
    eprintln!(
        "scaled: B {:.3} /mm in {} steps; true inertia: B {:.3} /mm in {} steps",
        a / 1e3,
        scaled.steps,
        b / 1e3,
        true_inertia.steps
    );
    assert!(1.2 * (scaled.steps as f64) < true_inertia.steps as f64);
    assert!((a / b - 1.0).abs() < 0.02);
}
