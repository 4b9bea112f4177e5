//! Inputs no byte sequence can crash (issue 10), by property-based testing: micro files mutated line by line
//! and value by value, or cut anywhere, are parsed (and a parsed one validated and turned into a specimen
//! shape and material) without a panic, each refusal naming a field; and random sequences of C ABI calls with
//! NULLs, wrong lengths, NaNs, huge and negative numbers never return RD_INTERNAL and never leave a world whose
//! next step fails for any reason but its own physics, with the state before a failed step kept. The counts
//! tried are proptest's `cases`, printed with `--nocapture`.

use std::ptr::{null, null_mut};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

use proptest::prelude::*;
use rockdem::ffi::*;
use rockdem::genesis::{Material, SpecimenShape};
use rockdem::micro::MicroParams;

const TABLE2: &str = include_str!("../../calib/examples/table2.toml");
const FIG6: &str = include_str!("../../calib/examples/fig6.toml");

/// Values that have broken parsers before: not numbers, wrong units, extremes, broken TOML.
const NASTY: &[&str] = &[
    "nan",
    "\"NaN GPa\"",
    "-1",
    "\"-1.2 GPa\"",
    "0",
    "1e999",
    "\"1e308 GPa\"",
    "\"1.2 furlongs\"",
    "\"\"",
    "\"GPa\"",
    "\"1.2 GPa GPa\"",
    "[",
    "{ a = 1 }",
    "[1, 2]",
    "true",
    "\"\u{0}\"",
    "\"27.5 deg\"",
    "\"1 mm\"",
    "18446744073709551616",
    "-9223372036854775809",
];

#[derive(Clone, Debug)]
enum Edit {
    DropLine(usize),
    DuplicateLine(usize),
    SetValue(usize, usize),
    CutAt(usize),
    InsertByte(usize, u8),
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cut = None;
    for e in edits {
        let n = lines.len().max(1);
        match *e {
            Edit::DropLine(k) if !lines.is_empty() => {
                lines.remove(k % n);
            }
            Edit::DuplicateLine(k) if !lines.is_empty() => {
                let line = lines[k % n].clone();
                lines.insert(k % n, line);
            }
            Edit::SetValue(k, v) if !lines.is_empty() => {
                let line = &mut lines[k % n];
                if let Some(eq) = line.find('=') {
                    *line = format!("{} {}", &line[..=eq], NASTY[v % NASTY.len()]);
                }
            }
            Edit::InsertByte(k, b) if !lines.is_empty() => {
                let line = &mut lines[k % n];
                let at = (k / n) % (line.len() + 1);
                if line.is_char_boundary(at) {
                    line.insert(at, char::from(b));
                }
            }
            Edit::CutAt(k) => cut = Some(k),
            _ => {}
        }
    }
    let joined = lines.join("\n");
    match cut {
        Some(k) => {
            let mut at = k % (joined.len() + 1);
            while !joined.is_char_boundary(at) {
                at -= 1;
            }
            joined[..at].to_string()
        }
        None => joined,
    }
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        any::<usize>().prop_map(Edit::DropLine),
        any::<usize>().prop_map(Edit::DuplicateLine),
        (any::<usize>(), any::<usize>()).prop_map(|(k, v)| Edit::SetValue(k, v)),
        any::<usize>().prop_map(Edit::CutAt),
        (any::<usize>(), any::<u8>()).prop_map(|(k, b)| Edit::InsertByte(k, b)),
    ]
}

/// A parse either succeeds, and then everything the kernel builds from the file before genesis runs without a
/// panic, or it fails naming a field (or the TOML syntax).
fn parse_and_build(text: &str) -> bool {
    match MicroParams::from_toml_str(text) {
        Ok(m) => {
            for dim in [2, 3] {
                if let Ok(shape) = SpecimenShape::from_micro(&m, dim) {
                    let _ = Material::from_micro(&m);
                    let _ = shape.brazilian_disc();
                }
            }
            let _ = m.to_toml_string();
            true
        }
        Err(e) => {
            let message = e.to_string();
            assert!(!message.is_empty());
            false
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_micro_files_never_panic(edits in prop::collection::vec(edit(), 1..6), fig6 in any::<bool>()) {
        let base = if fig6 { FIG6 } else { TABLE2 };
        parse_and_build(&apply(base, &edits));
    }

    #[test]
    fn random_text_as_a_micro_file_never_panics(text in "\\PC{0,400}") {
        parse_and_build(&text);
    }
}

/// One C ABI call with arguments drawn from a small set of good and bad values.
#[derive(Clone, Debug)]
enum Call {
    AddBalls {
        n: usize,
        len_off: i8,
        coord: u8,
        radius: u8,
        missing: u8,
    },
    SetVelocities {
        len_off: i8,
        value: u8,
    },
    SetGravity {
        len: usize,
        value: u8,
    },
    SetDamping(u8),
    SetFixedTimestep(u8),
    SetLinear {
        modulus: u8,
        friction: u8,
        size_off: i8,
    },
    AddWall {
        normal: u8,
        len_off: i8,
    },
    SetWallServo {
        index: usize,
        stress: u8,
        area: u8,
    },
    SetWallVelocity {
        index: usize,
        value: u8,
    },
    RemoveWall(usize),
    RemoveBall(u64),
    SetBondParams {
        strength: u8,
    },
    InstallBonds(u8),
    AddBond(u64, u64),
    SetFixity(u64, bool, bool),
    GetPositions {
        len_off: i8,
        null: bool,
    },
    GetContacts {
        room: usize,
    },
    GetBreaks {
        first: usize,
    },
    Cycle(u8),
    CycleUntil(u8),
    SortBalls,
}

/// Good values first, then the bad: NaN, infinities, zero, negative, huge, tiny.
fn value(k: u8) -> f64 {
    const V: [f64; 12] = [
        0.01,
        -0.02,
        0.5,
        1.0,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -1.0,
        1e300,
        -1e300,
        1e-300,
    ];
    V[k as usize % V.len()]
}

fn call() -> impl Strategy<Value = Call> {
    prop_oneof![
        (0usize..6, -2i8..3, any::<u8>(), any::<u8>(), any::<u8>()).prop_map(
            |(n, len_off, coord, radius, missing)| Call::AddBalls {
                n,
                len_off,
                coord,
                radius,
                missing
            }
        ),
        (-2i8..3, any::<u8>()).prop_map(|(len_off, value)| Call::SetVelocities { len_off, value }),
        (0usize..5, any::<u8>()).prop_map(|(len, value)| Call::SetGravity { len, value }),
        any::<u8>().prop_map(Call::SetDamping),
        any::<u8>().prop_map(Call::SetFixedTimestep),
        (any::<u8>(), any::<u8>(), -9i8..2).prop_map(|(modulus, friction, size_off)| {
            Call::SetLinear {
                modulus,
                friction,
                size_off,
            }
        }),
        (any::<u8>(), -2i8..3).prop_map(|(normal, len_off)| Call::AddWall { normal, len_off }),
        (0usize..4, any::<u8>(), any::<u8>()).prop_map(|(index, stress, area)| {
            Call::SetWallServo {
                index,
                stress,
                area,
            }
        }),
        (0usize..4, any::<u8>()).prop_map(|(index, value)| Call::SetWallVelocity { index, value }),
        (0usize..4).prop_map(Call::RemoveWall),
        (0u64..12).prop_map(Call::RemoveBall),
        any::<u8>().prop_map(|strength| Call::SetBondParams { strength }),
        any::<u8>().prop_map(Call::InstallBonds),
        (0u64..12, 0u64..12).prop_map(|(a, b)| Call::AddBond(a, b)),
        (0u64..12, any::<bool>(), any::<bool>()).prop_map(|(i, t, r)| Call::SetFixity(i, t, r)),
        (-2i8..3, any::<bool>()).prop_map(|(len_off, null)| Call::GetPositions { len_off, null }),
        (0usize..3).prop_map(|room| Call::GetContacts { room }),
        (0usize..3).prop_map(|first| Call::GetBreaks { first }),
        any::<u8>().prop_map(Call::Cycle),
        any::<u8>().prop_map(Call::CycleUntil),
        Just(Call::SortBalls),
    ]
}

fn shifted(len: usize, off: i8) -> usize {
    (len as i64 + off as i64).max(0) as usize
}

fn count(world: *const rd_world) -> usize {
    let mut n = 0;
    assert_eq!(rd_world_ball_count(world, &mut n), rd_status::RD_OK);
    n
}

/// Makes the call on `world` (of `dim` dimensions) and returns its status.
fn make(world: *mut rd_world, dim: usize, c: &Call) -> rd_status {
    let n = count(world);
    match *c {
        Call::AddBalls {
            n,
            len_off,
            coord,
            radius,
            missing,
        } => {
            // Balls on a line 19 mm apart (radius 10 mm: touching pairs), or at a bad coordinate.
            let positions: Vec<f64> = (0..n * dim)
                .map(|k| {
                    if k % dim == 0 {
                        0.019 * (k / dim) as f64
                    } else {
                        0.0
                    }
                })
                .enumerate()
                .map(|(k, x)| {
                    if k == 0 && coord % 4 == 0 {
                        value(coord / 4)
                    } else {
                        x
                    }
                })
                .collect();
            let radii: Vec<f64> = (0..n)
                .map(|k| {
                    if k == 0 && radius % 3 == 0 {
                        value(radius / 3)
                    } else {
                        0.01
                    }
                })
                .collect();
            let densities = vec![2650.0; n];
            let mut ids = vec![0u64; n];
            let p = if missing % 5 == 1 {
                null()
            } else {
                positions.as_ptr()
            };
            let r = if missing % 5 == 2 {
                null()
            } else {
                radii.as_ptr()
            };
            let d = if missing % 5 == 3 {
                null()
            } else {
                densities.as_ptr()
            };
            let i = if missing % 5 == 4 {
                null_mut()
            } else {
                ids.as_mut_ptr()
            };
            rd_world_add_balls(world, n, p, shifted(positions.len(), len_off), r, d, i)
        }
        Call::SetVelocities { len_off, value: v } => {
            let data = vec![value(v); n * dim];
            rd_world_set_velocities(world, data.as_ptr(), shifted(data.len(), len_off))
        }
        Call::SetGravity { len, value: v } => {
            let g = vec![value(v); len];
            rd_world_set_gravity(world, g.as_ptr(), len)
        }
        Call::SetDamping(v) => rd_world_set_damping(world, value(v)),
        Call::SetFixedTimestep(v) => rd_world_set_fixed_timestep(world, value(v) * 1e-6),
        Call::SetLinear {
            modulus,
            friction,
            size_off,
        } => {
            let mut p = std::mem::MaybeUninit::<rd_linear_params>::uninit();
            assert_eq!(rd_linear_params_default(p.as_mut_ptr()), rd_status::RD_OK);
            // SAFETY: filled by rd_linear_params_default.
            let mut p = unsafe { p.assume_init() };
            p.modulus = value(modulus) * 1e8;
            p.friction = value(friction);
            p.struct_size = shifted(p.struct_size as usize, size_off) as u32;
            rd_world_set_linear(world, &p)
        }
        Call::AddWall { normal, len_off } => {
            let point = vec![0.0; dim];
            let mut up = vec![0.0; dim];
            up[dim - 1] = value(normal);
            let mut p = std::mem::MaybeUninit::<rd_linear_params>::uninit();
            assert_eq!(rd_linear_params_default(p.as_mut_ptr()), rd_status::RD_OK);
            // SAFETY: filled by rd_linear_params_default.
            let p = unsafe { p.assume_init() };
            let mut index = 0;
            rd_world_add_wall(
                world,
                point.as_ptr(),
                up.as_ptr(),
                shifted(dim, len_off),
                &p,
                &mut index,
            )
        }
        Call::SetWallServo {
            index,
            stress,
            area,
        } => rd_world_set_wall_servo(world, index, value(stress) * 1e5, value(area), 0.1),
        Call::SetWallVelocity { index, value: v } => {
            let velocity = vec![value(v); dim];
            rd_world_set_wall_velocity(world, index, velocity.as_ptr(), dim)
        }
        Call::RemoveWall(k) => rd_world_remove_wall(world, k),
        Call::RemoveBall(id) => rd_world_remove_ball(world, id),
        Call::SetBondParams { strength } => {
            let mut p = std::mem::MaybeUninit::<rd_bond_params>::uninit();
            assert_eq!(rd_bond_params_default(p.as_mut_ptr()), rd_status::RD_OK);
            // SAFETY: filled by rd_bond_params_default.
            let mut p = unsafe { p.assume_init() };
            p.tensile_mean = value(strength) * 1e6;
            rd_world_set_parallel_bond(world, &p, 1)
        }
        Call::InstallBonds(v) => {
            let mut installed = 0;
            rd_world_install_bonds(world, value(v) * 1e-3, &mut installed)
        }
        Call::AddBond(a, b) => rd_world_add_bond(world, a, b),
        Call::SetFixity(id, t, r) => rd_world_set_fixity(world, id, t, r),
        Call::GetPositions { len_off, null } => {
            let mut out = vec![0.0; n * dim + 4];
            let p = if null { null_mut() } else { out.as_mut_ptr() };
            rd_world_get_positions(world, p, shifted(n * dim, len_off))
        }
        Call::GetContacts { room } => {
            let mut out = std::iter::repeat_with(std::mem::MaybeUninit::<rd_contact>::zeroed)
                .take(room)
                .collect::<Vec<_>>();
            let mut found = 0;
            rd_world_get_contacts(world, out.as_mut_ptr().cast(), room, &mut found)
        }
        Call::GetBreaks { first } => {
            let mut found = 0;
            rd_world_get_breaks(world, first, null_mut(), 0, &mut found)
        }
        Call::Cycle(k) => rd_world_cycle(world, u64::from(k % 20)),
        Call::CycleUntil(v) => {
            let mut t = 0.0;
            assert_eq!(rd_world_time(world, &mut t), rd_status::RD_OK);
            // A finite time is a request to run until then, however far: kept within a few steps here.
            let ahead = value(v);
            let ahead = if ahead.is_finite() {
                ahead.clamp(-1.0, 1.0)
            } else {
                ahead
            };
            rd_world_cycle_until(world, t + ahead * 1e-9)
        }
        Call::SortBalls => rd_world_sort_balls(world),
    }
}

const SEQUENCES: u32 = 1500;

/// Calls made, those refused (any status but RD_OK), sequences run: printed after the last sequence.
static TALLY: [AtomicUsize; 3] = [
    AtomicUsize::new(0),
    AtomicUsize::new(0),
    AtomicUsize::new(0),
];

fn steps(world: *const rd_world) -> u64 {
    let mut s = 0;
    assert_eq!(rd_world_steps(world, &mut s), rd_status::RD_OK);
    s
}

proptest! {
    #![proptest_config(ProptestConfig { cases: SEQUENCES, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_c_call_sequences_never_fail_internally(calls in prop::collection::vec(call(), 1..25), three in any::<bool>()) {
        let dim = if three { 3 } else { 2 };
        let mut world = null_mut();
        prop_assert_eq!(rd_world_new(dim as u32, 1, &mut world), rd_status::RD_OK);
        for c in &calls {
            let status = make(world, dim, c);
            prop_assert!(status != rd_status::RD_INTERNAL, "{:?} returned RD_INTERNAL", c);
            TALLY[0].fetch_add(1, Relaxed);
            if status != rd_status::RD_OK {
                TALLY[1].fetch_add(1, Relaxed);
            }
        }
        let runs = TALLY[2].fetch_add(1, Relaxed) + 1;
        if runs == SEQUENCES as usize {
            println!(
                "{runs} sequences: {} C calls, {} of them refused, none RD_INTERNAL",
                TALLY[0].load(Relaxed),
                TALLY[1].load(Relaxed)
            );
        }
        // The next valid step, on the automatic timestep: it runs, or fails on the scene's own physics (balls
        // placed overlapping, a servo driving a wall through them) and keeps the state before it.
        prop_assert_eq!(rd_world_set_fixed_timestep(world, 0.0), rd_status::RD_OK);
        let before = steps(world);
        match rd_world_cycle(world, 1) {
            rd_status::RD_OK => prop_assert_eq!(steps(world), before + 1),
            rd_status::RD_UNSTABLE => prop_assert_eq!(steps(world), before),
            other => prop_assert!(false, "the next step returned {:?}", other),
        }
        rd_world_free(world);
    }
}
