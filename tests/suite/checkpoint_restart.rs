//! Checkpoint and restart (issue 10): `N` steps equal `k` steps, a save to disk, a load and `N - k` more, bit
//! for bit, in 2D and 3D, on the shaken scene of bonded balls in a box, its lid held by a servo, cut by an
//! MSJCM joint under Joint Sides Checking, so that bonds break before and after the save and the joint's
//! contacts carry their history across it. A file from another format version or dimension, a truncated or
//! damaged one, and one that is no checkpoint at all are refused, naming the field `checkpoint`.

use rockdem::{LinearParams, Space, Vector, Wall, World, D2, D3};

use crate::shaken::{assert_identical, jointed_scene, R};
use rockdem::checkpoint::fnv1a;
use rockdem::space::unit;

const STEPS: u64 = 600;
const SAVE_AT: u64 = 250;

/// The jointed shaken scene with a lid held at 20 kPa by a servo, so the walls' motion and the servo's state
/// are part of what a checkpoint keeps.
fn scene<S: Space>(per_axis: &[usize]) -> World<S> {
    let mut w = jointed_scene::<S>(per_axis, 2);
    let d = S::DIM;
    let top = per_axis[d - 1] as f64 * 2.02 * R + 0.2 * R;
    let lid = Wall::new(
        unit::<S::V>(d - 1) * top,
        -unit::<S::V>(d - 1),
        LinearParams::new(1e8, 1.5, 0.5),
    )
    .unwrap();
    let k = w.add_wall(lid);
    let area: f64 = per_axis[..d - 1]
        .iter()
        .map(|&c| c as f64 * 2.02 * R)
        .product();
    w.set_wall_servo(k, 2e4, area, 0.5).unwrap();
    w
}

fn restart_is_bitwise<S: Space>(per_axis: &[usize]) {
    // One directory per test: the 2D and 3D tests run at once and each removes its own.
    let dir = std::env::temp_dir().join(format!(
        "rockdem-checkpoint-{}-{}d",
        std::process::id(),
        S::DIM
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("shaken.rdc");

    let mut straight = scene::<S>(per_axis);
    straight.cycle(STEPS).unwrap();

    let mut first = scene::<S>(per_axis);
    first.cycle(SAVE_AT).unwrap();
    let broken_before = first.breaks().len();
    let joints_before = first.joint_contact_count();
    first.save(&path).unwrap();
    drop(first);
    let mut resumed = World::<S>::load(&path).unwrap();
    resumed.set_threads(1).unwrap();
    resumed.cycle(STEPS - SAVE_AT).unwrap();

    let broken = straight.breaks().len();
    println!(
        "{}D: {} balls, {} bonds; {broken_before} broken at the save (step {SAVE_AT}), {broken} by step \
         {STEPS}; {joints_before} joint contacts at the save, {} at the end; checkpoint {} bytes",
        S::DIM,
        straight.balls().len(),
        straight.bond_count() + broken,
        straight.joint_contact_count(),
        std::fs::metadata(&path).unwrap().len()
    );
    assert!(
        broken_before > 0 && broken > broken_before,
        "bonds should break before and after the save: {broken_before}, then {broken}"
    );
    assert_identical(&straight, &resumed);
    assert_eq!(straight.steps(), resumed.steps());
    let wall_bits = |w: &World<S>| -> Vec<u64> {
        w.walls()
            .iter()
            .flat_map(|wall| (0..S::V::LEN).map(move |k| wall.point.get(k).to_bits()))
            .collect()
    };
    assert_eq!(wall_bits(&straight), wall_bits(&resumed), "walls differ");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn restart_from_a_checkpoint_continues_bit_for_bit_in_2d() {
    restart_is_bitwise::<D2>(&[40, 25]);
}

#[test]
fn restart_from_a_checkpoint_continues_bit_for_bit_in_3d() {
    restart_is_bitwise::<D3>(&[9, 8, 8]);
}

fn refused<S: Space>(bytes: &[u8]) -> String {
    let e = World::<S>::from_checkpoint(bytes).err().expect("refused");
    assert_eq!(e.field(), Some("checkpoint"), "{e}");
    e.to_string()
}

#[test]
fn a_foreign_truncated_or_damaged_checkpoint_is_refused() {
    let mut w = scene::<D2>(&[12, 8]);
    w.cycle(50).unwrap();
    let bytes = w.checkpoint();
    assert!(World::<D2>::from_checkpoint(&bytes).is_ok());

    let wrong_dim = refused::<D3>(&bytes);
    assert!(wrong_dim.contains("2D"), "{wrong_dim}");
    let mut other_version = bytes.clone();
    other_version[8] ^= 0x40;
    let version = refused::<D2>(&other_version);
    assert!(version.contains("format"), "{version}");
    let truncated = refused::<D2>(&bytes[..bytes.len() - 1]);
    assert!(truncated.contains("truncated"), "{truncated}");
    let mut flipped = bytes.clone();
    let middle = bytes.len() / 2;
    flipped[middle] ^= 1;
    let damaged = refused::<D2>(&flipped);
    assert!(damaged.contains("checksum"), "{damaged}");
    let stranger = refused::<D2>(b"#!/bin/sh\necho not a checkpoint\n");
    assert!(stranger.contains("not a rockdem checkpoint"), "{stranger}");
    assert!(refused::<D2>(&bytes[..10]).contains("not a rockdem checkpoint"));
    // Every prefix is refused, none panics.
    for cut in (0..bytes.len()).step_by(97) {
        refused::<D2>(&bytes[..cut]);
    }

    let missing = World::<D2>::load(std::path::Path::new("/nonexistent/dir/world.rdc"))
        .err()
        .expect("refused");
    assert_eq!(missing.field(), Some("path"), "{missing}");
}

/// A payload whose checksum matches but whose settings are out of range (local damping 1.5) is refused as the
/// checkpoint's fault, naming `checkpoint`, not a settings field the caller never passed.
#[test]
fn a_checkpoint_with_settings_out_of_range_is_refused_as_the_files_fault() {
    let mut w = scene::<D2>(&[12, 8]);
    let marked = 0.123_456_789;
    let settings = rockdem::Settings {
        local_damping: marked,
        ..w.settings().clone()
    };
    w.set_settings(settings).unwrap();
    let mut bytes = w.checkpoint();
    let mark = marked.to_le_bytes();
    let at = bytes
        .windows(8)
        .position(|b| b == mark)
        .expect("the damping is in the file");
    bytes[at..at + 8].copy_from_slice(&1.5f64.to_le_bytes());
    let sum = fnv1a(&bytes[32..]);
    bytes[24..32].copy_from_slice(&sum.to_le_bytes());
    let message = refused::<D2>(&bytes);
    assert!(message.contains("local_damping"), "{message}");
}

/// Payloads with a few bytes changed and the checksum made to match: each is refused or loads into a world
/// whose next steps return (an error at worst); none panics. Counted and printed.
#[test]
fn mutated_checkpoints_never_panic() {
    use rockdem::rng::Rng;
    let mut w = scene::<D2>(&[12, 8]);
    w.cycle(50).unwrap();
    let bytes = w.checkpoint();
    let header = 32;
    let mut rng = Rng::new(10);
    let (mut refused, mut loaded, mut stepped) = (0, 0, 0);
    let tries = 3000;
    for _ in 0..tries {
        let mut m = bytes.clone();
        for _ in 0..1 + rng.next_u64() % 4 {
            let at = header + (rng.next_u64() % (m.len() - header) as u64) as usize;
            m[at] = rng.next_u64() as u8;
        }
        let sum = fnv1a(&m[header..]);
        m[24..32].copy_from_slice(&sum.to_le_bytes());
        let outcome = std::panic::catch_unwind(|| match World::<D2>::from_checkpoint(&m) {
            Err(e) => {
                assert_eq!(e.field(), Some("checkpoint"), "{e}");
                (1, 0, 0)
            }
            Ok(mut world) => (0, 1, world.cycle(3).is_ok() as u32),
        });
        let (r, l, s) = outcome.expect("a mutated checkpoint panicked");
        refused += r;
        loaded += l;
        stepped += s;
    }
    println!("{tries} mutated checkpoints: {refused} refused, {loaded} loaded, {stepped} of them stepped");
    assert_eq!(refused + loaded, tries);
}

/// A specimen saved and loaded back tests as the one it was saved from, bit for bit (a calibration builds a
/// specimen once); a specimen's file is not a world's.
#[test]
fn a_saved_specimen_tests_like_the_one_it_was_saved_from() {
    use rockdem::genesis::{generate, GenesisOptions, Material, Specimen, SpecimenShape};
    use rockdem::lab::{uniaxial, LoadingOptions};
    use rockdem::micro::MicroParams;
    let table2 =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/examples/table2.toml");
    let mut m = MicroParams::from_path(&table2).unwrap();
    m.porosity = 0.18;
    m.specimen.diameter = Some(0.02);
    m.specimen.height = 0.04;
    let shape = SpecimenShape::from_micro(&m, 2).unwrap();
    let made =
        generate::<D2>(&Material::from_micro(&m), shape, &GenesisOptions::default()).unwrap();
    let dir = std::env::temp_dir().join(format!("rockdem-specimen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("specimen.rds");
    made.save(&path).unwrap();
    let loaded = Specimen::<D2>::load(&path).unwrap();
    assert_eq!(loaded.report, made.report);
    assert_eq!(loaded.shape, made.shape);
    let test = |s: &Specimen<D2>| uniaxial(s, &LoadingOptions::default(), &mut |_| {}).unwrap();
    let (a, b) = (test(&made), test(&loaded));
    println!(
        "{} balls: UCS {:.4e} Pa and E {:.4e} Pa from both",
        made.report.balls, a.ucs, a.young_modulus
    );
    assert_eq!(a.ucs.to_bits(), b.ucs.to_bits());
    assert_eq!(a.young_modulus.to_bits(), b.young_modulus.to_bits());
    assert_eq!(a.curve.len(), b.curve.len());
    let as_world = World::<D2>::load(&path).err().expect("refused");
    assert!(
        as_world
            .to_string()
            .contains("a specimen checkpoint, loaded as a world"),
        "{as_world}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
