//! The hot loops' AVX-512 copy and their baseline copy give the same run, bit for bit (`rockdem::cpu`): the
//! shaken bonded scene with an MSJCM joint under Joint Sides Checking, so that every contact model and bond
//! breaks go through both. Where the CPU has no AVX-512 there is one copy only: the test checks that the other
//! is refused by name and prints (with `--nocapture`) that it compared nothing.

use rockdem::cpu::HotCopy;
use rockdem::{Space, World, D2, D3};

use crate::shaken::{assert_identical, jointed_scene};

const STEPS: u64 = 300;

fn run<S: Space>(per_axis: &[usize], copy: HotCopy) -> World<S> {
    let mut w = jointed_scene::<S>(per_axis, 2);
    w.set_hot_copy(copy).unwrap();
    w.cycle(STEPS).unwrap();
    w
}

fn identical_on_both_copies<S: Space>(per_axis: &[usize]) {
    if let Err(e) = HotCopy::Avx512.available() {
        assert!(e.to_string().contains("hot_copy"), "{e}");
        println!(
            "{}D: no AVX-512 copy on this CPU ({e}), nothing compared",
            S::DIM
        );
        return;
    }
    let wide = run::<S>(per_axis, HotCopy::Avx512);
    let baseline = run::<S>(per_axis, HotCopy::Baseline);
    assert!(
        wide.contact_count() > 0 && !wide.breaks().is_empty(),
        "the scene exercises no contact or break"
    );
    assert_identical(&wide, &baseline);
}

#[test]
fn avx512_and_baseline_copies_agree_bitwise_in_2d() {
    identical_on_both_copies::<D2>(&[80, 50]);
}

#[test]
fn avx512_and_baseline_copies_agree_bitwise_in_3d() {
    identical_on_both_copies::<D3>(&[15, 14, 13]);
}
