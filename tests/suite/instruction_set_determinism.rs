//! The hot loops' AVX-512 copy and their baseline copy give the same run, bit for bit (`rockdem::cpu`): the
//! shaken bonded scene with an MSJCM joint under Joint Sides Checking, so that every contact model and bond
//! breaks go through both, and the AVX-512 copy's bonds in lanes (`rockdem::lanes`) with broken and idle
//! slots among them; once more with dashpots, which the lanes work out from the balls' masses. Where the CPU
//! has no AVX-512 there is one copy only: the test checks that the other is refused by name and prints (with
//! `--nocapture`) that it compared nothing.

use rockdem::cpu::HotCopy;
use rockdem::{LinearParams, Space, World, D2, D3};

use crate::shaken::{assert_identical, jointed_scene_with};
use crate::walled_box::contact;

const STEPS: u64 = 300;

fn run<S: Space>(per_axis: &[usize], contact: LinearParams, copy: HotCopy) -> World<S> {
    let mut w = jointed_scene_with::<S>(per_axis, 2, contact);
    w.set_hot_copy(copy).unwrap();
    w.cycle(STEPS).unwrap();
    w
}

fn damped() -> LinearParams {
    LinearParams {
        normal_damping: 0.2,
        shear_damping: 0.2,
        ..contact()
    }
}

fn identical_on_both_copies<S: Space>(per_axis: &[usize], contact: LinearParams) {
    if let Err(e) = HotCopy::Avx512.available() {
        assert!(e.to_string().contains("hot_copy"), "{e}");
        println!(
            "{}D: no AVX-512 copy on this CPU ({e}), nothing compared",
            S::DIM
        );
        return;
    }
    let wide = run::<S>(per_axis, contact, HotCopy::Avx512);
    let baseline = run::<S>(per_axis, contact, HotCopy::Baseline);
    assert!(
        wide.contact_count() > 0 && !wide.breaks().is_empty(),
        "the scene exercises no contact or break"
    );
    assert_identical(&wide, &baseline);
}

#[test]
fn avx512_and_baseline_copies_agree_bitwise_in_2d() {
    identical_on_both_copies::<D2>(&[80, 50], contact());
}

#[test]
fn avx512_and_baseline_copies_agree_bitwise_in_3d() {
    identical_on_both_copies::<D3>(&[15, 14, 13], contact());
}

#[test]
fn avx512_and_baseline_copies_agree_bitwise_with_dashpots() {
    identical_on_both_copies::<D2>(&[80, 50], damped());
    identical_on_both_copies::<D3>(&[15, 14, 13], damped());
}
