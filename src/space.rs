//! The two spaces the kernel runs in. Every other file is generic over [`Space`], so 2D disks and 3D spheres share
//! one source and no hot loop branches on the dimension.

use std::fmt::Debug;

use crate::checkpoint::{persist, Persist, Reader};
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A small fixed-size vector of reals: positions and forces, and also angular quantities (a scalar in 2D).
pub trait Vector:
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
    + Mul<f64, Output = Self>
    + AddAssign
    + SubAssign
    + Persist
{
    const LEN: usize;
    fn get(&self, k: usize) -> f64;
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    fn dot(self, other: Self) -> f64;

    fn zero() -> Self {
        Self::default()
    }
    fn norm2(self) -> f64 {
        self.dot(self)
    }
    fn norm(self) -> f64 {
        self.norm2().sqrt()
    }
    fn is_finite(self) -> bool {
        (0..Self::LEN).all(|k| self.get(k).is_finite())
    }
    fn zip_map(self, other: Self, mut f: impl FnMut(f64, f64) -> f64) -> Self {
        Self::from_fn(|k| f(self.get(k), other.get(k)))
    }
    fn max_abs(self) -> f64 {
        (0..Self::LEN).fold(0.0, |m, k| m.max(self.get(k).abs()))
    }
}

impl Vector for f64 {
    const LEN: usize = 1;
    fn get(&self, _k: usize) -> f64 {
        *self
    }
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    fn dot(self, other: Self) -> f64 {
        self * other
    }
}

macro_rules! fixed_vector {
    ($name:ident, $n:literal) => {
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        #[repr(C)]
        pub struct $name(pub [f64; $n]);

        impl Vector for $name {
            const LEN: usize = $n;
            #[inline(always)]
            fn get(&self, k: usize) -> f64 {
                self.0[k]
            }
            #[inline(always)]
            fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
                $name(std::array::from_fn(f))
            }
            #[inline(always)]
            fn dot(self, o: Self) -> f64 {
                let mut s = 0.0;
                for k in 0..$n {
                    s += self.0[k] * o.0[k];
                }
                s
            }
        }
        impl Add for $name {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                $name(std::array::from_fn(|k| self.0[k] + o.0[k]))
            }
        }
        impl Sub for $name {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                $name(std::array::from_fn(|k| self.0[k] - o.0[k]))
            }
        }
        impl Neg for $name {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                $name(self.0.map(|x| -x))
            }
        }
        impl Mul<f64> for $name {
            type Output = Self;
            #[inline(always)]
            fn mul(self, s: f64) -> Self {
                $name(self.0.map(|x| x * s))
            }
        }
        impl AddAssign for $name {
            #[inline(always)]
            fn add_assign(&mut self, o: Self) {
                *self = *self + o;
            }
        }
        impl SubAssign for $name {
            #[inline(always)]
            fn sub_assign(&mut self, o: Self) {
                *self = *self - o;
            }
        }
    };
}

fixed_vector!(Vec2, 2);
fixed_vector!(Vec3, 3);

/// Geometric properties of a parallel bond's cross-section (P&C 2004, eq. 9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    pub area: f64,
    pub inertia: f64,
    /// Polar moment; zero in 2D, where a bond carries no twist.
    pub polar: f64,
}

/// 2D (disks of unit thickness, scalar rotation about z) or 3D (spheres, vector rotation).
pub trait Space: Copy + Debug + Default + Send + Sync + 'static {
    type V: Vector;
    type A: Vector;
    const DIM: usize;

    /// `a x b`: a moment from a lever arm and a force.
    fn cross(a: Self::V, b: Self::V) -> Self::A;
    /// `w x r`: the velocity of a point at `r` on a body spinning at `w`.
    fn spin_cross(w: Self::A, r: Self::V) -> Self::V;
    /// The component of an angular quantity about the axis `n` (the twist); always zero in 2D.
    fn twist_scalar(w: Self::A, n: Self::V) -> f64;
    /// The angular quantity `t n` about the axis `n`; always zero in 2D.
    fn about_axis(t: f64, n: Self::V) -> Self::A;
    /// The part of an angular quantity about the axis `n`.
    #[inline(always)]
    fn twist(w: Self::A, n: Self::V) -> Self::A {
        Self::about_axis(Self::twist_scalar(w, n), n)
    }
    /// An angular quantity in the contact plane (a bond's bending moment) carried into the plane of normal `n`
    /// as [`project_shear`] carries a force; a 2D one, about the axis out of the plane, stays as it is.
    fn project_angular(a: Self::A, n: Self::V, spin_dt: Self::A) -> Self::A;

    fn ball_volume(radius: f64) -> f64;
    fn ball_inertia(mass: f64, radius: f64) -> f64;
    /// Contact area used by the deformability method: `2 r t` in 2D (t = 1), `pi r^2` in 3D.
    fn contact_area(r: f64) -> f64;
    fn bond_section(rbar: f64) -> Section;
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct D2;
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct D3;

impl Space for D2 {
    type V = Vec2;
    type A = f64;
    const DIM: usize = 2;

    #[inline(always)]
    fn cross(a: Vec2, b: Vec2) -> f64 {
        a.0[0] * b.0[1] - a.0[1] * b.0[0]
    }
    #[inline(always)]
    fn spin_cross(w: f64, r: Vec2) -> Vec2 {
        Vec2([-w * r.0[1], w * r.0[0]])
    }
    #[inline(always)]
    fn twist_scalar(_w: f64, _n: Vec2) -> f64 {
        0.0
    }
    #[inline(always)]
    fn about_axis(_t: f64, _n: Vec2) -> f64 {
        0.0
    }
    #[inline(always)]
    fn project_angular(a: f64, _n: Vec2, _spin_dt: f64) -> f64 {
        a
    }
    fn ball_volume(radius: f64) -> f64 {
        std::f64::consts::PI * radius * radius
    }
    fn ball_inertia(mass: f64, radius: f64) -> f64 {
        0.5 * mass * radius * radius
    }
    #[inline(always)]
    fn contact_area(r: f64) -> f64 {
        2.0 * r
    }
    fn bond_section(rbar: f64) -> Section {
        Section {
            area: 2.0 * rbar,
            inertia: 2.0 * rbar.powi(3) / 3.0,
            polar: 0.0,
        }
    }
}

impl Space for D3 {
    type V = Vec3;
    type A = Vec3;
    const DIM: usize = 3;

    #[inline(always)]
    fn cross(a: Vec3, b: Vec3) -> Vec3 {
        let (a, b) = (a.0, b.0);
        Vec3([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    #[inline(always)]
    fn spin_cross(w: Vec3, r: Vec3) -> Vec3 {
        Self::cross(w, r)
    }
    #[inline(always)]
    fn twist_scalar(w: Vec3, n: Vec3) -> f64 {
        w.dot(n)
    }
    #[inline(always)]
    fn about_axis(t: f64, n: Vec3) -> Vec3 {
        n * t
    }
    #[inline(always)]
    fn project_angular(a: Vec3, n: Vec3, spin_dt: Vec3) -> Vec3 {
        project_shear::<D3>(a, n, spin_dt)
    }
    fn ball_volume(radius: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
    }
    fn ball_inertia(mass: f64, radius: f64) -> f64 {
        0.4 * mass * radius * radius
    }
    #[inline(always)]
    fn contact_area(r: f64) -> f64 {
        std::f64::consts::PI * r * r
    }
    fn bond_section(rbar: f64) -> Section {
        let inertia = std::f64::consts::PI * rbar.powi(4) / 4.0;
        Section {
            area: std::f64::consts::PI * rbar * rbar,
            inertia,
            polar: 2.0 * inertia,
        }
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
fn carry_shear<S: Space>(fs: S::V, n: S::V, turn: S::A) -> S::V {
    let len2 = fs.norm2();
    if len2 == 0.0 {
        return fs;
    }
    let mut f = fs + S::spin_cross(turn, fs);
    f -= n * f.dot(n);
    // The turn in one step is tiny, so the squared length changes by a tiny `delta`; then the rescale
    // `(1 + delta)^(-1/2)` is its series to second order (the third-order term, 5/16 delta^3, is at most
    // 3.2e-16 of the length). That keeps the division and the root, which every sticking contact would wait
    // on, off the chain after the carry.
    let delta = f.norm2() * (1.0 / len2) - 1.0;
    if delta.abs() < 1e-5 {
        f * (1.0 + delta * (-0.5 + 0.375 * delta))
    } else if delta > -1.0 {
        f * (1.0 + delta).sqrt().recip()
    } else {
        f
    }
}

/// Carries a stored shear vector into the contact plane of normal `n` without the old normal: turned by the
/// rigid spin `spin_dt` about `n`, projected into the new plane and its length restored (LAMMPS's granular
/// history). That turns it with the plane to first order in the plane's turn in one step, which is what the
/// rotation by `n_old x n` does too; in 2D the two agree exactly.
#[inline(always)]
pub fn project_shear<S: Space>(fs: S::V, n: S::V, spin_dt: S::A) -> S::V {
    carry_shear::<S>(fs, n, S::twist(spin_dt, n))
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
