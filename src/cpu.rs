//! The hot loops, compiled twice: once for the baseline x86-64 that every build targets, and once for the
//! AVX-512 registers (x86-64-v4), which a run takes where its CPU has them. A contact's update keeps some 40
//! values live, more than the baseline's 16 vector registers hold, so they spill onto the stack; AVX-512 has
//! 32, and its instructions reach them even for scalar arithmetic. Both copies do the same IEEE operations on
//! the same values in the same order (Rust neither fuses nor reorders them), so they give the same bits, and a
//! result does not depend on the machine it ran on.

use std::sync::atomic::{AtomicBool, Ordering};

static WIDE_ALLOWED: AtomicBool = AtomicBool::new(true);

/// Whether the hot loops may take the AVX-512 copy where the CPU has it (the default); `false` keeps them on
/// the baseline copy, which is how a benchmark or a test compares the two in one process.
pub fn allow_wide_registers(allowed: bool) {
    WIDE_ALLOWED.store(allowed, Ordering::Relaxed);
}

/// Whether the hot loops run the AVX-512 copy.
pub fn wide_registers() -> bool {
    WIDE_ALLOWED.load(Ordering::Relaxed) && has_avx512()
}

#[cfg(target_arch = "x86_64")]
fn has_avx512() -> bool {
    std::is_x86_feature_detected!("avx512f")
        && std::is_x86_feature_detected!("avx512vl")
        && std::is_x86_feature_detected!("avx512dq")
        && std::is_x86_feature_detected!("avx512bw")
}

#[cfg(not(target_arch = "x86_64"))]
fn has_avx512() -> bool {
    false
}

/// Runs `f`, compiled for AVX-512 where [`wide_registers`] says so. Only what is inlined into `f` is compiled
/// into that copy: the closure and the loop it runs are `#[inline(always)]`, or the compiler may call the
/// baseline copy of either.
#[inline(always)]
pub fn hot<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if wide_registers() {
        // SAFETY: the CPU has every feature `avx512` is compiled for; `wide_registers` checked them.
        return unsafe { avx512(f) };
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw")]
unsafe fn avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}
