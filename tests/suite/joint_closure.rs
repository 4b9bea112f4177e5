//! Joint normal closure on the paper's specimen (Table 2 micro parameters, 2D axial section of the 50 x 100 mm
//! cylinder) cut by a horizontal joint at mid-height: the SJCM (constant k_n^J) closes linearly, the MSJCM
//! (`k_n^J = max(k_n_min^J, B^J sigma)`) exponentially, and the fitted B of `sigma = A exp(B D)` from the joint
//! contacts' closure, and from the lab's measure (jointed minus intact shortening), is B^J within 10% (the
//! paper: B^J = 31.0 /mm gave 28.9 /mm in PFC3D). The 2D joint has about 20 contacts and the lab's measure
//! also carries the rock's own cracking near the platens, so one specimen's lab B moves by 10-15% with the
//! packing: the lab B is the mean over three seeds. Run with `--nocapture` for the figures.

use std::path::Path;

use rockdem::genesis::{generate, GenesisOptions, Material, Specimen, SpecimenShape};
use rockdem::lab::{closure, ClosureOptions, ClosureResult};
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

#[test]
fn sjcm_closes_linearly_msjcm_exponentially_with_b_from_the_joint() {
    let specimen = table2_specimen(1);
    let sjcm = run(&specimen, 0.0);
    let msjcm = run(&specimen, 31.0e3);
    assert!(
        sjcm.contact_fit.linear_r2 > 0.99 && sjcm.contact_fit.linear_r2 > sjcm.contact_fit.r2,
        "SJCM closure should be linear: {:?}",
        sjcm.contact_fit
    );
    let f = msjcm.contact_fit;
    assert!(
        f.r2 > 0.98 && f.r2 > f.linear_r2,
        "MSJCM closure should be exponential: {f:?}"
    );
    let mut lab = msjcm.lab_fit;
    let others: f64 = [2, 3]
        .iter()
        .map(|&seed| run(&table2_specimen(seed), 31.0e3).lab_fit.b)
        .sum();
    lab.b = (lab.b + others) / 3.0;
    for (name, f) in [("contacts", f), ("lab (mean of 3 seeds)", lab)] {
        assert!(
            (f.b / 31.0e3 - 1.0).abs() < 0.1,
            "fitted B ({name}) {} /mm against B^J 31 /mm",
            f.b / 1e3
        );
    }
}
