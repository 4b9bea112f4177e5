//! Genesis and the virtual lab tests on small 2D specimens (seconds each): genesis reaches its porosity and
//! leaves no floater, the macro response moves the way bonded-particle theory says with each micro parameter,
//! the loading is quasi-static, and a seed fixes the result.

use rockdem::genesis::{bond, generate, pack, GenesisOptions, Material, Specimen, SpecimenShape};
use rockdem::lab::{brazilian, triaxial, triaxial_run, uniaxial, LoadingOptions, UniaxialResult};
use rockdem::micro::MicroParams;
use rockdem::{Vec2, Vector, D2};

use crate::common::{assert_fit_is_mohr_coulomb, doubled, table2};

/// A 2D rectangle, `width` wide and twice as high, at a porosity this packing protocol can reach in 2D.
fn specimen(m: &MicroParams, width: f64) -> Specimen<D2> {
    let mut m = m.clone();
    m.porosity = 0.18;
    m.specimen.diameter = Some(width);
    m.specimen.height = 2.0 * width;
    let shape = SpecimenShape::from_micro(&m, 2).unwrap();
    generate::<D2>(&Material::from_micro(&m), shape, &GenesisOptions::default()).unwrap()
}

fn ucs_of(m: &MicroParams) -> UniaxialResult {
    uniaxial(&specimen(m, 0.04), &LoadingOptions::default(), &mut |_| {}).unwrap()
}

/// [`specimen`] asks 0.18, about where this protocol jams in 2D; where exactly depends on the packing.
fn assert_porosity_at_jamming(s: &Specimen<D2>) {
    assert!(
        (s.report.porosity - 0.18).abs() < 0.025,
        "porosity {}",
        s.report.porosity
    );
}

#[test]
fn genesis_reaches_target_porosity_without_floaters() {
    let s = specimen(&table2(), 0.05);
    // Seeds 1-4 of this specimen end at 0.201, 0.182, 0.177 and 0.198; the tests below show what a target off
    // jamming gives.
    assert_porosity_at_jamming(&s);
    let b = s.world.balls();
    let counts = s.world.contacts_per_ball();
    let rmax = b.max_radius();
    let (lo, hi) = (0..b.len()).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), i| {
        (l.min(b.position[i].get(0)), h.max(b.position[i].get(0)))
    });
    let interior: Vec<usize> = (0..b.len())
        .filter(|&i| {
            let x = b.position[i];
            x.get(0) > lo + 3.0 * rmax
                && x.get(0) < hi - 3.0 * rmax
                && x.get(1).abs() < 0.05 - 3.0 * rmax
        })
        .collect();
    assert!(interior.len() > 50);
    // Inside the specimen nothing held a ball but its neighbours, so three contacts each are left.
    assert!(
        interior.iter().all(|&i| counts[i] >= 3),
        "an interior ball has fewer than 3 contacts"
    );
    assert!(counts.iter().all(|&c| c >= 1), "a ball is loose");
    assert!(
        s.report.coordination > 3.0,
        "coordination {}",
        s.report.coordination
    );
}

/// A 2D rectangle `width` wide and twice as high, packed at `porosity`.
fn packed_2d(porosity: f64, width: f64) -> rockdem::Result<Specimen<D2>> {
    let mut m = table2();
    m.porosity = porosity;
    m.specimen.diameter = Some(width);
    m.specimen.height = 2.0 * width;
    let shape = SpecimenShape::from_micro(&m, 2).unwrap();
    generate::<D2>(&Material::from_micro(&m), shape, &GenesisOptions::default())
}

/// Frictionless disks under the isotropic stress jam at one porosity (about 0.16-0.21 in 2D for this size range
/// and specimen): targets below it, far apart, end together above both, and the report says why.
#[test]
fn a_porosity_denser_than_jamming_ends_at_jamming_and_says_so() {
    let (a, b) = (
        packed_2d(0.06, 0.03).unwrap(),
        packed_2d(0.12, 0.03).unwrap(),
    );
    let (pa, pb) = (a.report.porosity, b.report.porosity);
    println!(
        "targets 0.06 and 0.12 end at {pa:.4} and {pb:.4}: {:?}",
        a.report.porosity_note()
    );
    assert!(pa > 0.15 && pb > 0.15, "porosities {pa}, {pb}");
    assert!((pa - pb).abs() < 0.03, "porosities {pa}, {pb}");
    for s in [&a, &b] {
        let note = s
            .report
            .porosity_note()
            .expect("a missed target is reported");
        assert!(note.contains("jam"), "{note}");
    }
}

/// The stress the vessel's faces carry when the bonds go in is the one asked for (within 10%), at the default
/// and at four times it, on three seeds: floaters grown into place must not press the packing harder.
#[test]
fn genesis_ends_at_the_isotropic_stress_it_was_asked_for() {
    for stress in [0.1e6, 0.4e6] {
        for seed in 1..=3 {
            let mut m = table2();
            m.porosity = 0.18;
            m.seed = seed;
            m.specimen.diameter = Some(0.03);
            m.specimen.height = 0.06;
            let shape = SpecimenShape::from_micro(&m, 2).unwrap();
            let options = GenesisOptions {
                isotropic_stress: stress,
                ..Default::default()
            };
            let packing = pack::<D2>(&Material::from_micro(&m), shape, &options).unwrap();
            let report = packing.report();
            println!(
                "asked {stress:.3e} Pa, seed {seed}: {:.4e} Pa, {} floaters grown, {} removed",
                report.isotropic_stress, report.floaters_grown, report.floaters_removed
            );
            assert!(
                (report.isotropic_stress / stress - 1.0).abs() < 0.1,
                "asked {stress} Pa, seed {seed}: the vessel reads {} Pa",
                report.isotropic_stress
            );
        }
    }
}

/// Balls sized for a porosity of 0.95 stay apart even after growing: refused, naming the field.
#[test]
fn a_porosity_that_leaves_most_balls_loose_is_refused() {
    let e = packed_2d(0.95, 0.03).err().expect("refused");
    println!("{e}");
    assert_eq!(e.field(), Some("micro.porosity"));
}

#[test]
fn same_seed_same_specimen_for_any_thread_count() {
    let m = table2();
    let mut shape_m = m.clone();
    shape_m.porosity = 0.18;
    shape_m.specimen.diameter = Some(0.03);
    shape_m.specimen.height = 0.06;
    let shape = SpecimenShape::from_micro(&shape_m, 2).unwrap();
    let material = Material::from_micro(&shape_m);
    let one = generate::<D2>(
        &material,
        shape,
        &GenesisOptions {
            threads: 1,
            ..Default::default()
        },
    )
    .unwrap();
    let two = generate::<D2>(
        &material,
        shape,
        &GenesisOptions {
            threads: 2,
            ..Default::default()
        },
    )
    .unwrap();
    let bits = |s: &Specimen<D2>| -> Vec<u64> {
        s.world
            .balls()
            .position
            .iter()
            .flat_map(|x| x.0.map(f64::to_bits))
            .collect()
    };
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(one.report.bonds, two.report.bonds);
}

/// A seed fixes the result to the bit; another seed gives another packing of the same rock, whose UCS lies
/// within this small specimen's seed-to-seed scatter. That is wide: seeds 1-12 gave 3.71-5.66 MPa (mean 4.60
/// MPa, standard deviation 12%), and built with another rounding of the linear law (a5e6d3e) 2.87-5.66 MPa,
/// seed 1 moving from 4.47 to 4.04 MPa and seed 7 from 4.30 to 5.38. On so few balls the failure is chaotic:
/// a rounding moves it as much as a seed. With a 12% scatter the log-ratio of two seeds' UCS has a standard
/// deviation of about 0.17; the bound, a factor 1.7 (ln 1.7 = 0.53), is three of them. E scatters less
/// (1.17-1.41 GPa over both sets, 4%) and is asserted within 20%.
#[test]
fn same_seed_same_ucs_other_seed_slightly_different() {
    let m = table2();
    let (a, b) = (ucs_of(&m), ucs_of(&m));
    assert_eq!(a.ucs.to_bits(), b.ucs.to_bits());
    assert_eq!(a.young_modulus.to_bits(), b.young_modulus.to_bits());
    let other = ucs_of(&MicroParams { seed: 7, ..m });
    assert_ne!(a.ucs, other.ucs);
    assert!(
        (other.ucs / a.ucs).ln().abs() < 1.7f64.ln(),
        "UCS {} vs {}",
        other.ucs,
        a.ucs
    );
    assert!(
        (other.young_modulus / a.young_modulus - 1.0).abs() < 0.2,
        "E {} vs {}",
        other.young_modulus,
        a.young_modulus
    );
}

/// The UCS test on a 40 mm specimen whose genesis installs `isotropic_stress`.
fn ucs_with_genesis_stress(m: &MicroParams, isotropic_stress: f64) -> UniaxialResult {
    let mut m = m.clone();
    m.porosity = 0.18;
    m.specimen.diameter = Some(0.04);
    m.specimen.height = 0.08;
    let shape = SpecimenShape::from_micro(&m, 2).unwrap();
    let options = GenesisOptions {
        isotropic_stress,
        ..GenesisOptions::default()
    };
    let s = generate::<D2>(&Material::from_micro(&m), shape, &options).unwrap();
    uniaxial(&s, &LoadingOptions::default(), &mut |_| {}).unwrap()
}

/// Every stiffness is a modulus times a length (the deformability method: `k = E A / L`). Scaling all moduli
/// (contact, bond, packing), the strengths, genesis's isotropic stress and the density by 2 doubles every force
/// and every mass: the accelerations, the timestep and so the whole history from genesis to failure stay as
/// they were, with every force doubled. So E and the UCS double and Poisson's ratio stays, to rounding: a
/// hidden stress or stiffness constant anywhere in genesis or the test would break it. Raising the stiffness
/// ratio softens shear, so E falls and Poisson's ratio rises (P&C 2004, section 3.3).
#[test]
fn young_modulus_doubles_with_the_moduli_and_falls_with_stiffness_ratio() {
    let m = MicroParams {
        genesis_modulus: Some(table2().e_c),
        ..table2()
    };
    let stress = GenesisOptions::default().isotropic_stress;
    let base = ucs_with_genesis_stress(&m, stress);
    let stiffer = ucs_with_genesis_stress(&doubled(&m), 2.0 * stress);
    let softer_shear = ucs_with_genesis_stress(
        &MicroParams {
            k_r: 2.0 * m.k_r,
            kbar_r: 2.0 * m.kbar_r,
            ..m.clone()
        },
        stress,
    );
    println!(
        "all scaled by 2: E {:.4e} -> {:.4e} Pa (x{:.4}), nu {:.4} -> {:.4}, UCS {:.4e} -> {:.4e} Pa (x{:.4})",
        base.young_modulus,
        stiffer.young_modulus,
        stiffer.young_modulus / base.young_modulus,
        base.poisson_ratio,
        stiffer.poisson_ratio,
        base.ucs,
        stiffer.ucs,
        stiffer.ucs / base.ucs
    );
    assert!(
        (stiffer.young_modulus / base.young_modulus / 2.0 - 1.0).abs() < 1e-9,
        "{} vs {}",
        stiffer.young_modulus,
        base.young_modulus
    );
    assert!((stiffer.poisson_ratio - base.poisson_ratio).abs() < 1e-9);
    assert!(
        (stiffer.ucs / base.ucs / 2.0 - 1.0).abs() < 1e-9,
        "{} vs {}",
        stiffer.ucs,
        base.ucs
    );
    assert!(
        softer_shear.young_modulus < base.young_modulus,
        "{} vs {}",
        softer_shear.young_modulus,
        base.young_modulus
    );
    assert!(
        softer_shear.poisson_ratio > base.poisson_ratio,
        "{} vs {}",
        softer_shear.poisson_ratio,
        base.poisson_ratio
    );
}

#[test]
fn ucs_grows_with_bond_strength() {
    let m = table2();
    let base = ucs_of(&m);
    let strong = ucs_of(&MicroParams {
        bond_tensile_mean: 2.0 * m.bond_tensile_mean,
        bond_tensile_std: 2.0 * m.bond_tensile_std,
        bond_cohesion_mean: 2.0 * m.bond_cohesion_mean,
        bond_cohesion_std: 2.0 * m.bond_cohesion_std,
        ..m
    });
    assert!(
        strong.ucs > 1.5 * base.ucs,
        "{} vs {}",
        strong.ucs,
        base.ucs
    );
}

/// Quasi-static loading: halving the strain rate moves the UCS by less than 2% by the median of three seeds, and
/// no seed's by 5%. A rate effect would move every specimen; a single specimen's failure path can branch at
/// either rate (seed 1 of this specimen read 3.7% apart while seeds 2-8 stayed within 0.5%).
#[test]
fn halving_the_strain_rate_changes_ucs_by_less_than_two_percent() {
    let fast = LoadingOptions::default();
    let slow = LoadingOptions {
        strain_rate: 0.5 * fast.strain_rate,
        ..fast
    };
    let mut changes: Vec<f64> = (1..=3)
        .map(|seed| {
            let s = specimen(&MicroParams { seed, ..table2() }, 0.04);
            let a = uniaxial(&s, &fast, &mut |_| {}).unwrap();
            let b = uniaxial(&s, &slow, &mut |_| {}).unwrap();
            println!(
                "seed {seed}: UCS {} at rate {}, {} at half",
                a.ucs, fast.strain_rate, b.ucs
            );
            assert!(b.steps > a.steps);
            (a.ucs / b.ucs - 1.0).abs()
        })
        .collect();
    changes.sort_by(f64::total_cmp);
    assert!(changes[1] < 0.02, "changes {changes:?}");
    assert!(changes[2] < 0.05, "changes {changes:?}");
}

/// The lab's density scaling against the true inertia, on the same specimen: the same E (within 1%) and UCS
/// (within 2%, the quasi-static bound above) in fewer steps, with the kinetic energy a small share of the
/// platens' work on the way to the peak.
#[test]
fn density_scaling_keeps_e_and_ucs_in_fewer_steps() {
    let s = specimen(&table2(), 0.04);
    let scaled = LoadingOptions::default();
    assert!(scaled.density_scaling.is_some(), "the lab's default");
    let true_inertia = LoadingOptions {
        density_scaling: None,
        ..scaled
    };
    let a = uniaxial(&s, &scaled, &mut |_| {}).unwrap();
    let b = uniaxial(&s, &true_inertia, &mut |_| {}).unwrap();
    println!(
        "scaled: E {:.5e} Pa, UCS {:.5e} Pa, {} steps, inertial mass x{:.3}, kinetic/work {:.3e}; true inertia: \
         E {:.5e} Pa, UCS {:.5e} Pa, {} steps, kinetic/work {:.3e}",
        a.young_modulus,
        a.ucs,
        a.steps,
        a.quasistatic.mass_scale,
        a.quasistatic.kinetic_over_work,
        b.young_modulus,
        b.ucs,
        b.steps,
        b.quasistatic.kinetic_over_work
    );
    assert!((a.young_modulus / b.young_modulus - 1.0).abs() < 0.01);
    assert!((a.ucs / b.ucs - 1.0).abs() < 0.02);
    assert!(1.2 * (a.steps as f64) < b.steps as f64);
    assert!(a.quasistatic.mass_scale > 1.0);
    assert_eq!(b.quasistatic.mass_scale, 1.0);
    for r in [&a, &b] {
        assert!(r.quasistatic.kinetic_over_work < 0.05);
    }
}

/// Biaxial runs at three confining stresses: the lateral walls hold each confining stress up to the peak (within
/// 0.5% on average; within 5% at the peak itself, where the bonds breaking around it kick the walls for a
/// moment), the peaks rise, and friction angle, cohesion and R^2 are the Mohr-Coulomb line through the peaks.
#[test]
fn biaxial_walls_hold_the_confinement_and_the_fit_is_the_mohr_coulomb_line() {
    let s = specimen(&table2(), 0.04);
    let confining = [0.5e6, 1e6, 2e6];
    let r = triaxial(&s, &confining, &LoadingOptions::triaxial(), &mut |_| {}).unwrap();
    for run in &r.runs {
        let l = &run.lateral_stress;
        println!(
            "confining {:.2e} Pa, peak {:.4e} Pa: lateral walls carried {:.5e} Pa on average up to the peak, \
             {:.4e} to {:.4e} Pa at the peak, {:.4e} to {:.4e} Pa at any point",
            run.confining, run.peak, l.mean, l.at_peak.0, l.at_peak.1, l.min, l.max
        );
        assert!(
            (l.mean / run.confining - 1.0).abs() < 0.005,
            "confinement {} Pa held as {} Pa on average",
            run.confining,
            l.mean
        );
        assert!(
            l.at_peak.0 > 0.95 * run.confining && l.at_peak.1 < 1.05 * run.confining,
            "confinement {} Pa held as {:?} at the peak",
            run.confining,
            l.at_peak
        );
    }
    let peaks: Vec<f64> = r.runs.iter().map(|x| x.peak).collect();
    assert!(peaks.windows(2).all(|w| w[1] > w[0]), "peaks {peaks:?}");
    assert_fit_is_mohr_coulomb(&r);
    let phi = r.friction_angle.to_degrees();
    assert!(phi > 5.0 && phi < 60.0, "friction angle {phi}");
    assert!(r.cohesion > 0.0);
}

/// The triaxial's loading stops at `TRIAXIAL_STOP` (0.9) of its peak, where the other tests go on to 0.7: at
/// each confining stress the peak is the same to the bit (stopping later cannot change the history before the
/// peak), the run takes fewer steps, and it ends below 0.9 of its peak force.
#[test]
fn the_triaxial_stops_soon_after_its_peak_with_the_peak_unchanged() {
    let s = specimen(&table2(), 0.04);
    let soon = LoadingOptions::triaxial();
    assert_eq!(soon.stop_fraction, rockdem::lab::TRIAXIAL_STOP);
    let late = LoadingOptions {
        stop_fraction: 0.7,
        ..soon
    };
    for confining in [0.5e6, 2e6] {
        let a = triaxial_run(&s, confining, &soon, &mut |_| {}).unwrap();
        let b = triaxial_run(&s, confining, &late, &mut |_| {}).unwrap();
        let peak = a
            .curve
            .iter()
            .copied()
            .fold(a.curve[0], |p, q| if q.force > p.force { q } else { p });
        let last = *a.curve.last().unwrap();
        println!(
            "confining {confining:.1e} Pa: peak {:.6e} / {:.6e} Pa, {} / {} steps; ends at {:.3} of the peak force",
            a.peak,
            b.peak,
            a.steps,
            b.steps,
            last.force / peak.force
        );
        assert_eq!(a.peak.to_bits(), b.peak.to_bits());
        assert!(a.steps < b.steps);
        // Stopped where the stress fell below 0.9 of the peak, or where the strain passed twice the peak's.
        assert!(
            last.force < 0.9 * peak.force || last.axial_strain > 2.0 * peak.axial_strain,
            "ends at {} N of a {} N peak",
            last.force,
            peak.force
        );
    }
}

/// A confining stress the servo cannot reach within the hydrostatic stage's step cap is refused, naming the
/// field, instead of loading a specimen that is not confined as asked.
#[test]
fn an_unreached_confining_stress_is_refused() {
    let s = specimen(&table2(), 0.03);
    let e = triaxial_run(&s, 2e9, &LoadingOptions::default(), &mut |_| {}).unwrap_err();
    println!("{e}");
    assert_eq!(e.field(), Some("confining"));
    assert!(e.to_string().contains("did not reach"), "{e}");
}

#[test]
fn brazilian_disc_splits_in_tension_below_the_ucs() {
    let s = specimen(&table2(), 0.04);
    let u = uniaxial(&s, &LoadingOptions::default(), &mut |_| {}).unwrap();
    let mut m = table2();
    m.porosity = 0.18;
    m.specimen.diameter = Some(0.04);
    let disc = SpecimenShape::from_micro(&m, 2).unwrap().brazilian_disc();
    let d = generate::<D2>(&Material::from_micro(&m), disc, &GenesisOptions::default()).unwrap();
    let b = brazilian(&d, &LoadingOptions::default(), &mut |_| {}).unwrap();
    // Bonded-particle models put UCS at 3 to 10 times the Brazilian strength (P&C 2004 report about 4 for their
    // granite); real rock has 10 to 20. Either way the disc splits in tension.
    let ratio = u.ucs / b.tensile_strength;
    assert!(
        ratio > 3.0 && ratio < 30.0,
        "UCS {} over tensile strength {}",
        u.ucs,
        b.tensile_strength
    );
    assert!(b.breaks.tension > b.breaks.shear, "breaks {:?}", b.breaks);
}

#[test]
fn a_packing_bonded_with_other_strengths_is_the_specimen_genesis_makes_with_them() {
    // A calibration that varies strengths packs once: that is only honest if bonding the packing gives the
    // very specimen a genesis from scratch gives.
    let mut m = table2();
    m.porosity = 0.18;
    m.specimen.diameter = Some(0.03);
    m.specimen.height = 0.06;
    let shape = SpecimenShape::from_micro(&m, 2).unwrap();
    let options = GenesisOptions::default();
    let packing = pack::<D2>(&Material::from_micro(&m), shape, &options).unwrap();
    let mut strong = m.clone();
    strong.bond_tensile_mean *= 2.0;
    strong.bond_cohesion_mean *= 1.5;
    strong.ebar_c *= 0.8;
    strong.mu = 0.3;
    let material = Material::from_micro(&strong);
    let reused = bond(&packing, &material).unwrap();
    let fresh = generate::<D2>(&material, shape, &options).unwrap();
    assert_eq!(reused.world.balls().position, fresh.world.balls().position);
    assert_eq!(reused.world.bond_count(), fresh.world.bond_count());
    let loading = LoadingOptions::default();
    let (a, b) = (
        uniaxial(&reused, &loading, &mut |_| {}).unwrap(),
        uniaxial(&fresh, &loading, &mut |_| {}).unwrap(),
    );
    assert_eq!(a.ucs.to_bits(), b.ucs.to_bits());
    assert_eq!(a.young_modulus.to_bits(), b.young_modulus.to_bits());
    // A contact modulus packs differently, and the packing says so instead of bonding wrongly.
    let mut stiffer = m.clone();
    stiffer.e_c *= 1.1;
    let e = bond(&packing, &Material::from_micro(&stiffer))
        .err()
        .unwrap();
    assert!(e.to_string().contains("packing"), "{e}");
}

/// A ball on the side of the specimen, knocked outwards, breaks its bonds in the first steps of the test, while
/// the platens are still speeding up (a weak bond left near its strength by the release does the same). That is
/// not failure: the test goes on to the specimen's peak (it used to stop at its tenth step with a UCS of
/// nothing).
#[test]
fn a_bond_broken_while_the_platens_speed_up_is_not_failure() {
    let intact = specimen(&table2(), 0.03);
    let mut knocked = Specimen {
        world: intact.world.clone(),
        report: intact.report,
        shape: intact.shape,
    };
    let b = knocked.world.balls();
    let side = (0..b.len())
        .max_by(|&i, &j| b.position[i].get(0).total_cmp(&b.position[j].get(0)))
        .unwrap();
    let id = b.id[side];
    knocked.world.set_velocity(id, Vec2([10.0, 0.0])).unwrap();
    let mut early = knocked.world.clone();
    early.cycle(100).unwrap();
    assert!(
        !early.breaks().is_empty(),
        "the knocked ball broke no bond in 100 steps: this test checks nothing"
    );
    let loading = LoadingOptions::default();
    let r = uniaxial(&knocked, &loading, &mut |_| {}).unwrap();
    let reference = uniaxial(&intact, &loading, &mut |_| {}).unwrap();
    // One surface ball fewer: the same rock within the scatter of a small specimen.
    assert!(
        (r.ucs / reference.ucs - 1.0).abs() < 0.15,
        "UCS {} against {} unknocked",
        r.ucs,
        reference.ucs
    );
    assert!(r.peak_strain > 0.5 * reference.peak_strain);
}

/// The triaxial test checks its whole input before the first run: a confining stress that is negative or
/// repeated, fewer than three of them (two always fit a line exactly), or bad loading options, each refused
/// naming the field, with no step run (the progress callback never called).
#[test]
fn triaxial_input_is_checked_before_any_run() {
    let s = specimen(&table2(), 0.015);
    let ok = LoadingOptions::default();
    let slow = LoadingOptions {
        strain_rate: 0.0,
        ..ok
    };
    for (confining, options, field) in [
        (&[1e6, 2e6][..], ok, "confining"),
        (&[1e6, 2e6, 1e6][..], ok, "confining"),
        (&[1e6, -1.0, 2e6][..], ok, "confining[1]"),
        (&[1e6, f64::NAN, 2e6][..], ok, "confining[1]"),
        (&[0.5e6, 1e6, 2e6][..], slow, "loading.strain_rate"),
    ] {
        let mut calls = 0;
        let e = match triaxial(&s, confining, &options, &mut |_| calls += 1) {
            Ok(_) => panic!("{confining:?} accepted"),
            Err(e) => e,
        };
        assert_eq!(e.field(), Some(field), "{confining:?}: {e}");
        assert_eq!(
            calls, 0,
            "{confining:?}: refused only after {calls} progress reports"
        );
    }
}

/// Removing the last few floaters at the isotropic stress unjams the frictionless packing around them; their
/// neighbours, loose then, used to be removed in turn. Seed 2 of this specimen lost 87 of its 256 balls that
/// way and ended at a porosity of 0.45 with its bottom third nearly empty (12, 8 and 7 balls in the lowest
/// eighths against about 30 elsewhere), and read E 0.27 GPa against 1.18-1.37 GPa for seeds 1 and 3-10. Where
/// growing alone does not hold the neighbours, the stress is now installed again before they grow: 9 balls go,
/// the porosity is 0.195, E 1.29 GPa.
#[test]
fn removing_floaters_does_not_cascade_into_a_hole() {
    let s = specimen(
        &MicroParams {
            seed: 2,
            ..table2()
        },
        0.04,
    );
    assert_porosity_at_jamming(&s);
    let b = s.world.balls();
    let mut quarters = [0usize; 4];
    for x in &b.position {
        // The specimen is 80 mm high about its centre.
        let k = ((x.get(1) + 0.04) / 0.02).clamp(0.0, 3.0) as usize;
        quarters[k] += 1;
    }
    for (k, &n) in quarters.iter().enumerate() {
        let share = n as f64 / b.len() as f64;
        assert!(
            (0.2..0.3).contains(&share),
            "quarter {k} of the height holds {n} of {} balls: {quarters:?}",
            b.len()
        );
    }
}
