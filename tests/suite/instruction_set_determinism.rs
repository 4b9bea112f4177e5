//! The hot loops' AVX-512 copy and their baseline copy give the same run, bit for bit (`rockdem::cpu`): the
//! shaken bonded scene with an MSJCM joint under Joint Sides Checking, so that every contact model and bond
//! breaks go through both. On a CPU without AVX-512 both runs take the baseline copy and the test says so.

use rockdem::{Space, World, D2, D3};

use crate::shaken::{assert_identical, jointed_scene};

const STEPS: u64 = 300;

fn run<S: Space>(per_axis: &[usize], wide: bool) -> World<S> {
    rockdem::cpu::allow_wide_registers(wide);
    let mut w = jointed_scene::<S>(per_axis, 2);
    let run = w.cycle(STEPS);
    rockdem::cpu::allow_wide_registers(true);
    run.unwrap();
    w
}

fn identical_on_both_copies<S: Space>(per_axis: &[usize]) {
    let wide = run::<S>(per_axis, true);
    let baseline = run::<S>(per_axis, false);
    assert!(
        wide.contact_count() > 0 && !wide.breaks().is_empty(),
        "the scene exercises no contact or break"
    );
    assert_identical(&wide, &baseline);
}

/// One test for both dimensions: the switch is the process's, so two such tests side by side would switch it
/// under each other (the other tests only ever run one copy or the other, which give the same bits).
#[test]
fn avx512_and_baseline_copies_agree_bitwise() {
    println!(
        "AVX-512 copy {}",
        if rockdem::cpu::wide_registers() {
            "taken"
        } else {
            "not available: both runs take the baseline"
        }
    );
    identical_on_both_copies::<D2>(&[80, 50]);
    identical_on_both_copies::<D3>(&[15, 14, 13]);
}
