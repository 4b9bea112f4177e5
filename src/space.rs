//! The two spaces the kernel runs in. Every other file is generic over [`Space`], so 2D disks and 3D spheres share
//! one source and no hot loop branches on the dimension.

use std::fmt::Debug;
use std::marker::PhantomData;

use crate::checkpoint::{persist, Persist, Reader};
#[cfg(target_arch = "x86_64")]
use crate::lanes::Rows;
use crate::lanes::{Blend, Linear, Real};
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A small fixed-size vector of reals: positions and forces, and also angular quantities (a scalar in 2D). Its
/// reals are `f64`s, or eight lanes of them where a law runs eight contacts at once ([`crate::lanes`]).
pub trait Vector<R: Real = f64>: Linear + Mul<R, Output = Self> + Blend<R> {
    const LEN: usize;
    fn get(&self, k: usize) -> R;
    fn from_fn(f: impl FnMut(usize) -> R) -> Self;
    fn dot(self, other: Self) -> R;

    #[inline(always)]
    fn zero() -> Self {
        Self::default()
    }
    #[inline(always)]
    fn norm2(self) -> R {
        self.dot(self)
    }
    #[inline(always)]
    fn norm(self) -> R {
        self.norm2().sqrt()
    }
    fn is_finite(self) -> bool {
        (0..Self::LEN).all(|k| self.get(k).is_finite())
    }
    fn zip_map(self, other: Self, mut f: impl FnMut(R, R) -> R) -> Self {
        Self::from_fn(|k| f(self.get(k), other.get(k)))
    }
    fn max_abs(self) -> R {
        (0..Self::LEN).fold(R::zero(), |m, k| m.max(self.get(k).abs()))
    }
}

/// A real is a vector of one: the angular quantities of 2D.
impl<R: Real> Vector<R> for R {
    const LEN: usize = 1;
    #[inline(always)]
    fn get(&self, _k: usize) -> R {
        *self
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> R) -> Self {
        f(0)
    }
    #[inline(always)]
    fn dot(self, other: Self) -> R {
        self * other
    }
}

// The components are spelled out rather than mapped over: an array's `map` and `from_fn` are not always inlined,
// and a lane register's operations must be, into the AVX-512 copy that runs them.
macro_rules! fixed_vector {
    ($name:ident, $n:literal, [$($k:literal),*]) => {
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        #[repr(C)]
        pub struct $name<R = f64>(pub [R; $n]);

        impl<R: Real> Vector<R> for $name<R> {
            const LEN: usize = $n;
            #[inline(always)]
            fn get(&self, k: usize) -> R {
                self.0[k]
            }
            #[inline(always)]
            fn from_fn(mut f: impl FnMut(usize) -> R) -> Self {
                $name([$(f($k)),*])
            }
            #[inline(always)]
            fn dot(self, o: Self) -> R {
                let mut s = R::zero();
                $(s += self.0[$k] * o.0[$k];)*
                s
            }
        }
        impl<R: Real> Linear for $name<R> {}
        impl<R: Real> Blend<R> for $name<R> {
            #[inline(always)]
            fn blend(m: R::Mask, a: Self, b: Self) -> Self {
                $name([$(R::select(m, a.0[$k], b.0[$k])),*])
            }
        }
        impl<R: Real> Add for $name<R> {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                $name([$(self.0[$k] + o.0[$k]),*])
            }
        }
        impl<R: Real> Sub for $name<R> {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                $name([$(self.0[$k] - o.0[$k]),*])
            }
        }
        impl<R: Real> Neg for $name<R> {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                $name([$(-self.0[$k]),*])
            }
        }
        impl<R: Real> Mul<R> for $name<R> {
            type Output = Self;
            #[inline(always)]
            fn mul(self, s: R) -> Self {
                $name([$(self.0[$k] * s),*])
            }
        }
        impl<R: Real> AddAssign for $name<R> {
            #[inline(always)]
            fn add_assign(&mut self, o: Self) {
                *self = *self + o;
            }
        }
        impl<R: Real> SubAssign for $name<R> {
            #[inline(always)]
            fn sub_assign(&mut self, o: Self) {
                *self = *self - o;
            }
        }
    };
}

fixed_vector!(Vec2, 2, [0, 1]);
fixed_vector!(Vec3, 3, [0, 1, 2]);

/// Geometric properties of a parallel bond's cross-section (P&C 2004, eq. 9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section<R = f64> {
    pub area: R,
    pub inertia: R,
    /// Polar moment; zero in 2D, where a bond carries no twist.
    pub polar: R,
}

/// The vectors of a space and the products between them, over the reals `R` of one contact or of eight side
/// by side: what the contact laws are written over ([`Space`] is its `f64` form).
pub trait Arith: Copy + Debug + Default + PartialEq + Send + Sync + 'static {
    type R: Real;
    type V: Vector<Self::R>;
    type A: Vector<Self::R>;

    /// `a x b`: a moment from a lever arm and a force.
    fn cross(a: Self::V, b: Self::V) -> Self::A;
    /// `w x r`: the velocity of a point at `r` on a body spinning at `w`.
    fn spin_cross(w: Self::A, r: Self::V) -> Self::V;
    /// The component of an angular quantity about the axis `n` (the twist); always zero in 2D.
    fn twist_scalar(w: Self::A, n: Self::V) -> Self::R;
    /// The angular quantity `t n` about the axis `n`; always zero in 2D.
    fn about_axis(t: Self::R, n: Self::V) -> Self::A;
    /// The part of an angular quantity about the axis `n`.
    #[inline(always)]
    fn twist(w: Self::A, n: Self::V) -> Self::A {
        Self::about_axis(Self::twist_scalar(w, n), n)
    }
    /// An angular quantity in the contact plane (a bond's bending moment) carried into the plane of normal `n`
    /// as [`project_shear`] carries a force; a 2D one, about the axis out of the plane, stays as it is.
    fn project_angular(a: Self::A, n: Self::V, spin_dt: Self::A) -> Self::A;
    /// Contact area used by the deformability method: `2 r t` in 2D (t = 1), `pi r^2` in 3D.
    fn contact_area(r: Self::R) -> Self::R;
    fn bond_section(rbar: Self::R) -> Section<Self::R>;
}

/// 2D (disks of unit thickness, scalar rotation about z) or 3D (spheres, vector rotation). Only [`D2`] and
/// [`D3`] are spaces: the lanes' records ([`Lanes`]) rest on their layouts.
pub trait Space: Arith<R = f64, V: Persist, A: Persist> + Lanes + sealed::Sealed {
    const DIM: usize;

    fn ball_volume(radius: f64) -> f64;
    fn ball_inertia(mass: f64, radius: f64) -> f64;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for super::D2 {}
    impl Sealed for super::D3 {}
}

/// The same space over eight contacts at once, in the AVX-512 copy of the hot loops: its vectors are the
/// space's with a lane register for each `f64`.
#[cfg(target_arch = "x86_64")]
pub trait Lanes:
    Arith<
    R = f64,
    V: Rows<Wide: Vector<crate::lanes::F64x8>>,
    A: Rows<Wide: Vector<crate::lanes::F64x8>>,
>
{
    #[doc(hidden)]
    type Wide: Arith<
        R = crate::lanes::F64x8,
        V = <<Self as Arith>::V as Rows>::Wide,
        A = <<Self as Arith>::A as Rows>::Wide,
    >;
}

/// Nothing where there are no AVX-512 lanes.
#[cfg(not(target_arch = "x86_64"))]
pub trait Lanes {}

/// The plane, over reals `R`; [`D2`] is the kernel's.
pub struct Dim2<R>(PhantomData<R>);
/// Space, over reals `R`; [`D3`] is the kernel's.
pub struct Dim3<R>(PhantomData<R>);
pub type D2 = Dim2<f64>;
pub type D3 = Dim3<f64>;

macro_rules! marker {
    ($($name:ident),*) => {$(
        impl<R> Clone for $name<R> {
            fn clone(&self) -> Self {
                *self
            }
        }
        impl<R> Copy for $name<R> {}
        impl<R> Default for $name<R> {
            fn default() -> Self {
                $name(PhantomData)
            }
        }
        impl<R> PartialEq for $name<R> {
            fn eq(&self, _: &Self) -> bool {
                true
            }
        }
        impl<R> Eq for $name<R> {}
        impl<R> Debug for $name<R> {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(stringify!($name))
            }
        }
    )*};
}
marker!(Dim2, Dim3);

impl<R: Real> Arith for Dim2<R> {
    type R = R;
    type V = Vec2<R>;
    type A = R;

    #[inline(always)]
    fn cross(a: Vec2<R>, b: Vec2<R>) -> R {
        a.0[0] * b.0[1] - a.0[1] * b.0[0]
    }
    #[inline(always)]
    fn spin_cross(w: R, r: Vec2<R>) -> Vec2<R> {
        Vec2([-w * r.0[1], w * r.0[0]])
    }
    #[inline(always)]
    fn twist_scalar(_w: R, _n: Vec2<R>) -> R {
        R::zero()
    }
    #[inline(always)]
    fn about_axis(_t: R, _n: Vec2<R>) -> R {
        R::zero()
    }
    #[inline(always)]
    fn project_angular(a: R, _n: Vec2<R>, _spin_dt: R) -> R {
        a
    }
    #[inline(always)]
    fn contact_area(r: R) -> R {
        R::splat(2.0) * r
    }
    #[inline(always)]
    fn bond_section(rbar: R) -> Section<R> {
        Section {
            area: R::splat(2.0) * rbar,
            inertia: R::splat(2.0) * (rbar * rbar * rbar) / R::splat(3.0),
            polar: R::zero(),
        }
    }
}

impl Lanes for D2 {
    #[cfg(target_arch = "x86_64")]
    type Wide = Dim2<crate::lanes::F64x8>;
}

impl Space for D2 {
    const DIM: usize = 2;

    fn ball_volume(radius: f64) -> f64 {
        std::f64::consts::PI * radius * radius
    }
    fn ball_inertia(mass: f64, radius: f64) -> f64 {
        0.5 * mass * radius * radius
    }
}

impl<R: Real> Arith for Dim3<R> {
    type R = R;
    type V = Vec3<R>;
    type A = Vec3<R>;

    #[inline(always)]
    fn cross(a: Vec3<R>, b: Vec3<R>) -> Vec3<R> {
        let (a, b) = (a.0, b.0);
        Vec3([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    #[inline(always)]
    fn spin_cross(w: Vec3<R>, r: Vec3<R>) -> Vec3<R> {
        Self::cross(w, r)
    }
    #[inline(always)]
    fn twist_scalar(w: Vec3<R>, n: Vec3<R>) -> R {
        w.dot(n)
    }
    #[inline(always)]
    fn about_axis(t: R, n: Vec3<R>) -> Vec3<R> {
        n * t
    }
    #[inline(always)]
    fn project_angular(a: Vec3<R>, n: Vec3<R>, spin_dt: Vec3<R>) -> Vec3<R> {
        project_shear::<Self>(a, n, spin_dt)
    }
    #[inline(always)]
    fn contact_area(r: R) -> R {
        R::splat(std::f64::consts::PI) * r * r
    }
    #[inline(always)]
    fn bond_section(rbar: R) -> Section<R> {
        let r2 = rbar * rbar;
        let inertia = R::splat(std::f64::consts::PI) * (r2 * r2) / R::splat(4.0);
        Section {
            area: R::splat(std::f64::consts::PI) * rbar * rbar,
            inertia,
            polar: R::splat(2.0) * inertia,
        }
    }
}

impl Lanes for D3 {
    #[cfg(target_arch = "x86_64")]
    type Wide = Dim3<crate::lanes::F64x8>;
}

impl Space for D3 {
    const DIM: usize = 3;

    fn ball_volume(radius: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
    }
    fn ball_inertia(mass: f64, radius: f64) -> f64 {
        0.4 * mass * radius * radius
    }
}

/// The unit vector along axis `k`.
pub fn unit<V: Vector>(k: usize) -> V {
    V::from_fn(|c| if c == k { 1.0 } else { 0.0 })
}

/// Carries a stored shear vector into the contact plane of normal `n` after the plane and its contact turned
/// by the small rotation `turn` in the step, then restores its length (PFC's "rotate with the contact plane";
/// the projection keeps it in the plane, the rescale keeps rounding from shrinking it). The kernel turns by
/// the rigid spin alone ([`project_shear`]); the tests below also turn by the old normal's turn onto `n`, to
/// check the projection against that rotation.
#[inline(always)]
fn carry_shear<X: Arith>(fs: X::V, n: X::V, turn: X::A) -> X::V {
    let len2 = fs.norm2();
    let one = X::R::splat(1.0);
    X::R::when(
        len2.eq(X::R::zero()),
        #[inline(always)]
        || fs,
        #[inline(always)]
        || {
            let mut f = fs + X::spin_cross(turn, fs);
            f -= n * f.dot(n);
            // The turn in one step is tiny, so the squared length changes by a tiny `delta`; then the rescale
            // `(1 + delta)^(-1/2)` is its series to second order (the third-order term, 5/16 delta^3, is at
            // most 3.2e-16 of the length). That keeps the division and the root, which every sticking contact
            // would wait on, off the chain after the carry.
            let delta = f.norm2() * (one / len2) - one;
            X::R::when(
                delta.abs().lt(X::R::splat(1e-5)),
                #[inline(always)]
                || f * (one + delta * (X::R::splat(-0.5) + X::R::splat(0.375) * delta)),
                #[inline(always)]
                || {
                    X::R::when(
                        delta.gt(-one),
                        #[inline(always)]
                        || f * (one / (one + delta).sqrt()),
                        #[inline(always)]
                        || f,
                    )
                },
            )
        },
    )
}

/// Carries a stored shear vector into the contact plane of normal `n` without the old normal: turned by the
/// rigid spin `spin_dt` about `n`, projected into the new plane and its length restored (LAMMPS's granular
/// history). That turns it with the plane to first order in the plane's turn in one step, which is what the
/// rotation by `n_old x n` does too; in 2D the two agree exactly.
#[inline(always)]
pub fn project_shear<X: Arith>(fs: X::V, n: X::V, spin_dt: X::A) -> X::V {
    carry_shear::<X>(fs, n, X::twist(spin_dt, n))
}

macro_rules! persist_vector {
    ($($name:ident),*) => {$(
        impl Persist for $name {
            fn put(&self, out: &mut Vec<u8>) {
                self.0.put(out);
            }
            fn take(r: &mut Reader) -> crate::error::Result<Self> {
                Ok($name(Persist::take(r)?))
            }
        }
    )*};
}

persist_vector!(Vec2, Vec3);

// SAFETY: `repr(C)` arrays of f64 and of lane registers.
#[cfg(target_arch = "x86_64")]
unsafe impl Rows for Vec2 {
    type Wide = Vec2<crate::lanes::F64x8>;
}
#[cfg(target_arch = "x86_64")]
unsafe impl Rows for Vec3 {
    type Wide = Vec3<crate::lanes::F64x8>;
}
persist!([] Section { area, inertia, polar });

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn carry_shear_follows_a_rotated_plane_in_2d() {
        let n_old = Vec2([1.0, 0.0]);
        let a: f64 = 0.01;
        let n = Vec2([a.cos(), a.sin()]);
        let f = carry_shear::<D2>(Vec2([0.0, 2.0]), n, D2::cross(n_old, n));
        assert!((f.norm() - 2.0).abs() < 1e-12);
        assert!(f.dot(n).abs() < 1e-12);
        assert!(f.0[1] > 0.0);
    }

    /// The carry restores the length to rounding on both sides of `|delta| = 1e-5`, where its rescale turns
    /// from the series to the root: a force of 2 carried into planes turned by `a` from it keeps its length
    /// within four units in the last place and lies in the plane.
    #[test]
    fn carried_shear_keeps_its_length_either_side_of_the_series() {
        let f = Vec2([0.0, 2.0]);
        // Projected into the plane of normal (cos a, sin a), the squared length changes by `-sin(a)^2`.
        for a in [1e-4f64, 3.1e-3, 3.2e-3, 1e-2, 0.3] {
            let n = Vec2([a.cos(), a.sin()]);
            let carried = project_shear::<D2>(f, n, 0.0);
            let error = (carried.norm() - 2.0).abs();
            assert!(
                error <= 4.0 * f64::EPSILON * 2.0,
                "length off by {error:e} at a = {a}"
            );
            assert!(carried.dot(n).abs() < 4.0 * f64::EPSILON * 2.0);
        }
    }

    /// The projection that linear contacts use turns a shear force with its plane as the rotation does: the
    /// same direction in 2D, and in 3D the same to first order in the turn, differing at second order (here
    /// 1e-3 rad of a plane turning about an axis oblique to the force: 4.3e-7 of the force).
    #[test]
    fn projected_shear_turns_with_its_plane_as_the_rotation_does() {
        let a: f64 = 1e-3;
        let (n_old, n) = (Vec2([1.0, 0.0]), Vec2([a.cos(), a.sin()]));
        let f = Vec2([0.0, 2.0]);
        let (rotated, projected) = (
            carry_shear::<D2>(f, n, D2::cross(n_old, n)),
            project_shear::<D2>(f, n, 0.0),
        );
        assert!((rotated - projected).norm() < 1e-15 * 2.0);
        let n_old = Vec3([0.0, 0.0, 1.0]);
        // The plane turns by `a` about an axis at 60 degrees to the force (along x).
        let axis = Vec3([0.5, 0.75f64.sqrt(), 0.0]);
        let n = n_old * a.cos() + D3::cross(axis, n_old) * a.sin();
        let f = Vec3([3.0, 0.0, 0.0]);
        let (rotated, projected) = (
            carry_shear::<D3>(f, n, D3::cross(n_old, n)),
            project_shear::<D3>(f, n, Vec3::zero()),
        );
        assert!((projected.norm() - 3.0).abs() < 1e-12 && projected.dot(n).abs() < 1e-12);
        let gap = (rotated - projected).norm() / 3.0;
        assert!(
            gap < a * a,
            "the two differ by {gap:e} of the force for a turn of {a}"
        );
        // Without the turn the force would leave its plane by `a` of itself: the carry is not a no-op.
        assert!((f - projected).norm() / 3.0 > 0.1 * a);
    }
}
