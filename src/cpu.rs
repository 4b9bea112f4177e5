//! The hot loops, compiled twice: once for the baseline x86-64 that every build targets, and once for AVX-512
//! (F, VL, DQ and BW), which a world takes where its CPU has it. A contact's update keeps some 40 values live,
//! more than the baseline's 16 vector registers hold, so they spill onto the stack; AVX-512 has 32, and its
//! instructions reach them for scalar arithmetic too (an AVX2 build, with 16, gained nothing). The AVX-512 copy
//! also runs the bond pass eight bonds to a register ([`crate::lanes`]). Both copies do the same IEEE
//! operations on the same values in the same order (Rust neither fuses nor reorders them), so on one machine
//! they give the same bits; only what the C library's `exp` and `tan` (in the smooth joints)
//! return may differ from one CPU to another, and they are the same symbol in both copies. Also here: the hint
//! that asks the cache for a value ahead of its scattered read, which changes no result.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::{Error, Result};

static WIDE_BY_DEFAULT: AtomicBool = AtomicBool::new(true);

/// Whether worlds made from now on take the AVX-512 copy where the CPU has it (the default); `false` puts them
/// on the baseline copy, as a benchmark does to compare the two in one process on worlds it does not make
/// itself (a virtual test's). Does nothing where there is no AVX-512 copy.
pub fn allow_wide_registers(allowed: bool) {
    WIDE_BY_DEFAULT.store(allowed, Ordering::Relaxed);
}

/// Which copy of the hot loops a world runs ([`crate::World::set_hot_copy`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HotCopy {
    Baseline,
    Avx512,
}

impl HotCopy {
    /// What a new world runs: AVX-512 where the CPU has it, unless [`allow_wide_registers`] said no.
    pub fn default_for_new_worlds() -> Self {
        if WIDE_BY_DEFAULT.load(Ordering::Relaxed) && has_avx512() {
            HotCopy::Avx512
        } else {
            HotCopy::Baseline
        }
    }

    /// This copy, refused where the CPU cannot run it.
    pub fn available(self) -> Result<Self> {
        if self == HotCopy::Avx512 && !has_avx512() {
            return Err(Error::invalid(
                "hot_copy",
                "this CPU has no AVX-512 (F, VL, DQ and BW)",
            ));
        }
        Ok(self)
    }

    /// As a report prints it.
    pub fn name(self) -> &'static str {
        match self {
            HotCopy::Baseline => "baseline",
            HotCopy::Avx512 => "avx512",
        }
    }

    /// Runs `f` in this copy (in the baseline one where the CPU has no AVX-512). Only what is inlined into `f`
    /// is compiled into the AVX-512 copy, so the closure and the loop it runs are `#[inline(always)]`, or the
    /// compiler may call their baseline code instead.
    #[inline(always)]
    pub(crate) fn run<R>(self, f: impl FnOnce() -> R) -> R {
        #[cfg(target_arch = "x86_64")]
        if self == HotCopy::Avx512 && has_avx512() {
            // SAFETY: the CPU has every feature `avx512` is compiled for, as `has_avx512` just found.
            return unsafe { avx512(f) };
        }
        f()
    }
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

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw")]
unsafe fn avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// Runs `f` in a function of its own in the AVX-512 copy, so that its registers are allocated apart from the
/// code around it.
///
/// # Safety
/// The CPU has AVX-512 F, VL, DQ and BW: the caller runs in the AVX-512 copy.
#[cfg(target_arch = "x86_64")]
#[inline(never)]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw")]
pub(crate) unsafe fn avx512_apart<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// Asks the cache for the line that holds the start of `values[i]` (nothing where there is no prefetch
/// instruction). Past the end, it asks for an address that holds none of them, which does no harm: a prefetch
/// reads nothing into the program and never faults.
#[inline(always)]
pub(crate) fn prefetch<T>(values: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `_mm_prefetch` needs SSE, which every x86-64 has; the address is only computed (wrapping, so
    // never undefined) and handed to the hint, which does not read it.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            values.as_ptr().wrapping_add(i).cast(),
        )
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (values, i);
}
