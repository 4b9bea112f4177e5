//! The scalars the contact laws are written over: `f64`, one contact at a time, and [`F64x8`], eight contacts
//! in the lanes of one AVX-512 register. A law written once over [`Real`] runs either way and gives each lane
//! the bits that `f64` gives its contact: the lanes do the same IEEE operations in the same order, and where
//! `f64` branches ([`Real::when`]) the lanes work out both sides and keep each lane's own.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, Neg, Not, Sub, SubAssign};

/// What reals and the vectors of them have in common: plain values that add, subtract and negate.
pub trait Linear:
    Copy
    + Debug
    + Default
    + PartialEq
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
{
}

/// A real number, or eight of them side by side.
pub trait Real: Linear + Mul<Output = Self> + Div<Output = Self> {
    /// The outcome of a comparison, lane by lane.
    type Mask: Copy
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + Not<Output = Self::Mask>;

    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    fn min(self, other: Self) -> Self;
    fn max(self, other: Self) -> Self;
    /// Whether every lane is finite.
    fn is_finite(self) -> bool;
    fn lt(self, other: Self) -> Self::Mask;
    fn le(self, other: Self) -> Self::Mask;
    fn gt(self, other: Self) -> Self::Mask;
    fn ge(self, other: Self) -> Self::Mask;
    fn eq(self, other: Self) -> Self::Mask;
    /// `a` where `m` holds, `b` where not.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// What `a` gives where `m` holds and `b` where not. `f64` runs one of them; lanes run both, without a
    /// branch, so both closures must be free of side effects.
    fn when<T: Blend<Self>>(m: Self::Mask, a: impl FnOnce() -> T, b: impl FnOnce() -> T) -> T;
    /// [`Real::when`], but lanes skip `a` where no lane needs it: for a long `a` that whole registers of
    /// contacts often do without.
    fn when_some<T: Blend<Self>>(m: Self::Mask, a: impl FnOnce() -> T, b: impl FnOnce() -> T) -> T;
}

/// A value made of reals, which a mask can pick lane by lane from two of them.
pub trait Blend<R: Real>: Sized {
    fn blend(m: R::Mask, a: Self, b: Self) -> Self;
}

impl<R: Real> Blend<R> for R {
    #[inline(always)]
    fn blend(m: R::Mask, a: Self, b: Self) -> Self {
        R::select(m, a, b)
    }
}

impl<R: Real, A: Blend<R>, B: Blend<R>> Blend<R> for (A, B) {
    #[inline(always)]
    fn blend(m: R::Mask, a: Self, b: Self) -> Self {
        (A::blend(m, a.0, b.0), B::blend(m, a.1, b.1))
    }
}

/// [`Blend`] field by field for a struct of blendable fields.
macro_rules! blend_fields {
    ([$($gen:tt)*] $name:ident<$x:ident> { $($field:ident),* }) => {
        impl<$($gen)*> $crate::lanes::Blend<$x::R> for $name<$x> {
            #[inline(always)]
            fn blend(m: <$x::R as $crate::lanes::Real>::Mask, a: Self, b: Self) -> Self {
                $name { $($field: $crate::lanes::Blend::blend(m, a.$field, b.$field)),* }
            }
        }
    };
}
pub(crate) use blend_fields;

impl Linear for f64 {}

impl Real for f64 {
    type Mask = bool;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        f64::min(self, other)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn le(self, other: Self) -> bool {
        self <= other
    }
    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn ge(self, other: Self) -> bool {
        self >= other
    }
    #[inline(always)]
    fn eq(self, other: Self) -> bool {
        self == other
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn when<T: Blend<Self>>(m: bool, a: impl FnOnce() -> T, b: impl FnOnce() -> T) -> T {
        if m {
            a()
        } else {
            b()
        }
    }
    #[inline(always)]
    fn when_some<T: Blend<Self>>(m: bool, a: impl FnOnce() -> T, b: impl FnOnce() -> T) -> T {
        Self::when(m, a, b)
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use wide::{field_mask, lane_of, load_rows, store_rows, LANES};
#[cfg(target_arch = "x86_64")]
#[doc(hidden)]
pub use wide::{F64x8, Rows};

#[cfg(target_arch = "x86_64")]
mod wide {
    use super::*;
    use std::arch::x86_64::*;

    /// Contacts a pass runs at once in the AVX-512 copy.
    pub(crate) const LANES: usize = 8;

    /// Eight `f64`s in one AVX-512 register.
    ///
    /// The kernel makes values of this type only inside the AVX-512 copy of the hot loops
    /// ([`crate::cpu::HotCopy`]), which runs only where the CPU has AVX-512 F, VL, DQ and BW: that is what
    /// makes the intrinsics below sound to call. It is public only because [`crate::space::Lanes`] names
    /// it, and hidden: a host has no use for it, and must not work with it where the CPU lacks AVX-512.
    #[doc(hidden)]
    #[derive(Clone, Copy)]
    #[repr(transparent)]
    pub struct F64x8(__m512d);

    impl F64x8 {
        #[inline(always)]
        pub(crate) fn lanes(self) -> [f64; 8] {
            // SAFETY: a register of eight f64 has the layout of the array.
            unsafe { std::mem::transmute(self.0) }
        }

        #[inline(always)]
        fn from_lanes(a: [f64; 8]) -> Self {
            // SAFETY: as in `lanes`.
            F64x8(unsafe { std::mem::transmute::<[f64; 8], __m512d>(a) })
        }
    }

    impl Debug for F64x8 {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            self.lanes().fmt(f)
        }
    }

    impl Default for F64x8 {
        #[inline(always)]
        fn default() -> Self {
            F64x8::from_lanes([0.0; 8])
        }
    }

    impl PartialEq for F64x8 {
        fn eq(&self, other: &Self) -> bool {
            self.lanes() == other.lanes()
        }
    }

    macro_rules! lane_op {
        ($($trait:ident $f:ident $intrinsic:ident),*) => {$(
            impl $trait for F64x8 {
                type Output = F64x8;
                #[inline(always)]
                fn $f(self, o: F64x8) -> F64x8 {
                    // SAFETY: see `F64x8`.
                    F64x8(unsafe { $intrinsic(self.0, o.0) })
                }
            }
        )*};
    }
    lane_op!(Add add _mm512_add_pd, Sub sub _mm512_sub_pd, Mul mul _mm512_mul_pd, Div div _mm512_div_pd);

    impl AddAssign for F64x8 {
        #[inline(always)]
        fn add_assign(&mut self, o: F64x8) {
            *self = *self + o;
        }
    }

    impl SubAssign for F64x8 {
        #[inline(always)]
        fn sub_assign(&mut self, o: F64x8) {
            *self = *self - o;
        }
    }

    impl Neg for F64x8 {
        type Output = F64x8;
        #[inline(always)]
        fn neg(self) -> F64x8 {
            // The sign bit flipped, as `-x` does to an f64 (`0 - x` would differ at zero).
            // SAFETY: see `F64x8`.
            F64x8(unsafe { _mm512_xor_pd(self.0, _mm512_set1_pd(-0.0)) })
        }
    }

    macro_rules! compare {
        ($($f:ident $predicate:ident),*) => {$(
            #[inline(always)]
            fn $f(self, o: Self) -> u8 {
                // SAFETY: see `F64x8`.
                unsafe { _mm512_cmp_pd_mask::<$predicate>(self.0, o.0) }
            }
        )*};
    }

    impl Linear for F64x8 {}

    impl Real for F64x8 {
        type Mask = u8;

        #[inline(always)]
        fn splat(x: f64) -> Self {
            // SAFETY: see `F64x8`.
            F64x8(unsafe { _mm512_set1_pd(x) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            // SAFETY: see `F64x8`.
            F64x8(unsafe { _mm512_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn abs(self) -> Self {
            // SAFETY: see `F64x8`.
            F64x8(unsafe { _mm512_abs_pd(self.0) })
        }
        /// As `f64::min` for numbers; the kernel takes the minimum of radii only.
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            Self::select(o.lt(self), o, self)
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            Self::select(o.gt(self), o, self)
        }
        #[inline(always)]
        fn is_finite(self) -> bool {
            self.lanes().iter().all(|x| x.is_finite())
        }
        compare!(lt _CMP_LT_OQ, le _CMP_LE_OQ, gt _CMP_GT_OQ, ge _CMP_GE_OQ, eq _CMP_EQ_OQ);
        #[inline(always)]
        fn select(m: u8, a: Self, b: Self) -> Self {
            // SAFETY: see `F64x8`.
            F64x8(unsafe { _mm512_mask_blend_pd(m, b.0, a.0) })
        }
        #[inline(always)]
        fn when<T: Blend<Self>>(m: u8, a: impl FnOnce() -> T, b: impl FnOnce() -> T) -> T {
            T::blend(m, a(), b())
        }
        #[inline(always)]
        fn when_some<T: Blend<Self>>(m: u8, a: impl FnOnce() -> T, b: impl FnOnce() -> T) -> T {
            if m == 0 {
                b()
            } else {
                T::blend(m, a(), b())
            }
        }
    }

    /// A record of `f64`s and its eight-lane twin, for moving eight records in and out of lanes.
    ///
    /// # Safety
    /// `Self` is `repr(C)` and made of `f64` alone; `Wide` is `repr(C)` with the same fields in the same
    /// order, each an [`F64x8`] where `Self` has an `f64`.
    pub unsafe trait Rows: Copy {
        type Wide: Copy;
    }

    // SAFETY: one f64, one lane register.
    unsafe impl Rows for f64 {
        type Wide = F64x8;
    }

    /// Fields a record may have: two registers' worth.
    const MAX_FIELDS: usize = 16;

    /// The `f64`s of a record, checked against its twin's registers.
    #[inline(always)]
    fn fields<T: Rows>() -> usize {
        let n = std::mem::size_of::<T>() / 8;
        assert!(n <= MAX_FIELDS && std::mem::size_of::<T::Wide>() == n * 64);
        n
    }

    /// The eight records `rows[at[l]]` (for the lanes `l` of `valid`; the others read nothing and hold zeros)
    /// in lanes: eight loads of a record each and a transpose, which moves them faster than lane-by-lane
    /// inserts would; a record of one `f64` is gathered (the three of a vector gathered gave S2 nothing over
    /// the transpose).
    #[inline(always)]
    pub(crate) fn load_rows<T: Rows>(rows: &[T], at: [usize; 8], valid: u8) -> T::Wide {
        let n = fields::<T>();
        let mut end = 0;
        for (l, &k) in at.iter().enumerate() {
            if valid & (1 << l) != 0 {
                end = end.max(k + 1);
            }
        }
        assert!(end <= rows.len());
        let base = rows.as_ptr().cast::<f64>();
        if n == 1 {
            let mut index = [0i64; 8];
            for (x, &k) in index.iter_mut().zip(&at) {
                *x = k as i64;
            }
            // SAFETY: see `F64x8`; an i64 vector has the layout of the array, and the gather reads only the
            // records of the lanes of `valid`, in bounds as checked above; `T::Wide` is one register.
            return unsafe {
                let index = std::mem::transmute::<[i64; 8], __m512i>(index);
                let column = _mm512_mask_i64gather_pd::<8>(_mm512_setzero_pd(), valid, index, base);
                std::mem::transmute_copy(&F64x8(column))
            };
        }
        let mut wide = std::mem::MaybeUninit::<T::Wide>::uninit();
        let fields = wide.as_mut_ptr().cast::<F64x8>();
        for c0 in (0..n).step_by(8) {
            let width = field_mask(n - c0);
            let row_mask = |l: usize| if valid & (1 << l) != 0 { width } else { 0 };
            let at = |l: usize| base.wrapping_add(at[l] * n + c0);
            let columns = if n - c0 <= 4 {
                // Four fields or fewer: half-width loads, which cross fewer cache lines, two rows to a
                // register.
                let mut pairs = [F64x8::default().0; 4];
                for (q, pair) in pairs.iter_mut().enumerate() {
                    // SAFETY: see `F64x8`; each masked load reads only the fields of record `at[l]`, in
                    // bounds as checked above, and nothing for a lane outside `valid`.
                    *pair = unsafe {
                        let low = _mm256_maskz_loadu_pd(row_mask(q), at(q));
                        let high = _mm256_maskz_loadu_pd(row_mask(q + 4), at(q + 4));
                        _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(low), high)
                    };
                }
                let q = transpose_pairs(interleave(pairs));
                [q[0], q[1], q[2], q[3], q[0], q[0], q[0], q[0]]
            } else {
                let mut loaded = [F64x8::default().0; 8];
                for (l, row) in loaded.iter_mut().enumerate() {
                    // SAFETY: see `F64x8`; the masked load reads only the fields of record `at[l]`, in
                    // bounds as checked above, and nothing for a lane outside `valid`.
                    *row = unsafe { _mm512_maskz_loadu_pd(row_mask(l), at(l)) };
                }
                transpose(loaded)
            };
            for (c, column) in columns.into_iter().enumerate().take(n - c0) {
                // SAFETY: `Rows` says `T::Wide` is `n` registers in field order, so this is field
                // `c0 + c`.
                unsafe { fields.add(c0 + c).write(F64x8(column)) };
            }
        }
        // SAFETY: the loop above wrote all `n` fields.
        unsafe { wide.assume_init() }
    }

    /// Writes lane `l` of `wide` to `rows[first + l]` for the lanes of `valid`.
    #[inline(always)]
    pub(crate) fn store_rows<T: Rows>(rows: &mut [T], first: usize, valid: u8, wide: T::Wide) {
        let n = fields::<T>();
        assert!(first + (8 - valid.leading_zeros() as usize) <= rows.len());
        let fields = (&wide as *const T::Wide).cast::<F64x8>();
        let base = rows.as_mut_ptr().cast::<f64>();
        for c0 in (0..n).step_by(8) {
            let width = field_mask(n - c0);
            let mut block = [F64x8::default().0; 8];
            for (c, column) in block.iter_mut().enumerate().take(n - c0) {
                // SAFETY: as in `load_rows`, `T::Wide` is `n` registers.
                *column = unsafe { fields.add(c0 + c).read().0 };
            }
            let row_mask = |l: usize| if valid & (1 << l) != 0 { width } else { 0 };
            let at = |l: usize| base.wrapping_add((first + l) * n + c0);
            if n - c0 <= 4 {
                let pairs = interleave(transpose_pairs([block[0], block[1], block[2], block[3]]));
                for (q, pair) in pairs.into_iter().enumerate() {
                    // SAFETY: see `F64x8`; each masked store writes only the fields of record `first + l`,
                    // in bounds as checked above, and nothing for a lane outside `valid`.
                    unsafe {
                        _mm256_mask_storeu_pd(at(q), row_mask(q), _mm512_castpd512_pd256(pair));
                        let high = _mm512_extractf64x4_pd::<1>(pair);
                        _mm256_mask_storeu_pd(at(q + 4), row_mask(q + 4), high);
                    }
                }
                continue;
            }
            for (l, row) in transpose(block).into_iter().enumerate() {
                // SAFETY: see `F64x8`; the masked store writes only the fields of record `first + l`, in
                // bounds as checked above, and nothing for a lane outside `valid`.
                unsafe { _mm512_mask_storeu_pd(at(l), row_mask(l), row) };
            }
        }
    }

    /// Lane `l` of `wide` as a record.
    #[inline(always)]
    pub(crate) fn lane_of<T: Rows>(wide: &T::Wide, l: usize) -> T {
        let n = fields::<T>();
        assert!(l < 8);
        let mut record = std::mem::MaybeUninit::<T>::uninit();
        let (from, to) = (
            (wide as *const T::Wide).cast::<f64>(),
            record.as_mut_ptr().cast::<f64>(),
        );
        for c in 0..n {
            // SAFETY: `Rows` says field `c` of `T` is the `f64` at `c`, and of `T::Wide` the register at `c`,
            // whose lane `l` is the `f64` at `8 c + l`.
            unsafe { to.add(c).write(from.add(8 * c + l).read()) };
        }
        // SAFETY: the loop wrote all `n` fields.
        unsafe { record.assume_init() }
    }

    /// The first `n` of eight fields or lanes (all eight for more).
    #[inline(always)]
    pub(crate) fn field_mask(n: usize) -> u8 {
        if n >= 8 {
            0xff
        } else {
            (1u8 << n) - 1
        }
    }

    /// Registers holding rows `q` and `q + 4` of up to four fields (in their low and high halves) to the
    /// first four columns, or back: two rows interleaved, then pairs of pairs ([`transpose_pairs`]); each
    /// step undoes itself, so the way back runs them in the other order.
    #[inline(always)]
    fn interleave(z: [__m512d; 4]) -> [__m512d; 4] {
        // SAFETY: see `F64x8`.
        unsafe {
            [
                _mm512_unpacklo_pd(z[0], z[1]),
                _mm512_unpackhi_pd(z[0], z[1]),
                _mm512_unpacklo_pd(z[2], z[3]),
                _mm512_unpackhi_pd(z[2], z[3]),
            ]
        }
    }

    /// The second step of [`interleave`]'s transpose: pairs from two registers, per 256-bit half.
    #[inline(always)]
    fn transpose_pairs(t: [__m512d; 4]) -> [__m512d; 4] {
        // SAFETY: see `F64x8`.
        unsafe {
            let lo = _mm512_set_epi64(13, 12, 5, 4, 9, 8, 1, 0);
            let hi = _mm512_set_epi64(15, 14, 7, 6, 11, 10, 3, 2);
            [
                _mm512_permutex2var_pd(t[0], lo, t[2]),
                _mm512_permutex2var_pd(t[1], lo, t[3]),
                _mm512_permutex2var_pd(t[0], hi, t[2]),
                _mm512_permutex2var_pd(t[1], hi, t[3]),
            ]
        }
    }

    /// Rows to columns of an 8 x 8 block: pairs of rows interleaved, then pairs of pairs, then halves.
    #[inline(always)]
    fn transpose(r: [__m512d; 8]) -> [__m512d; 8] {
        // Loops over arrays rather than `from_fn`, which is not always inlined (see `space::fixed_vector`).
        // SAFETY: see `F64x8`.
        unsafe {
            let mut t = r;
            for (q, t) in t.iter_mut().enumerate() {
                let (a, b) = (r[q & !1], r[q | 1]);
                *t = if q % 2 == 0 {
                    _mm512_unpacklo_pd(a, b)
                } else {
                    _mm512_unpackhi_pd(a, b)
                };
            }
            let (lo, hi) = (
                _mm512_set_epi64(13, 12, 5, 4, 9, 8, 1, 0),
                _mm512_set_epi64(15, 14, 7, 6, 11, 10, 3, 2),
            );
            let mut u = r;
            for (q, u) in u.iter_mut().enumerate() {
                let (g, e) = (q / 4 * 4, q % 4);
                let (a, b) = (t[g + e % 2], t[g + 2 + e % 2]);
                *u = _mm512_permutex2var_pd(a, if e < 2 { lo } else { hi }, b);
            }
            let (low, high) = (
                _mm512_set_epi64(11, 10, 9, 8, 3, 2, 1, 0),
                _mm512_set_epi64(15, 14, 13, 12, 7, 6, 5, 4),
            );
            let mut columns = r;
            for (c, column) in columns.iter_mut().enumerate() {
                let e = c % 4;
                *column = _mm512_permutex2var_pd(u[e], if c < 4 { low } else { high }, u[4 + e]);
            }
            columns
        }
    }
}
