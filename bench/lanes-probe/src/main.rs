//! A probe, not the kernel: how much faster the update of a bonded pair (parallel bond plus the pair's linear
//! contact, 3D, the laws of `src/contact/parallel_bond.rs` and `src/contact/linear.rs` without dashpots, status or
//! events) runs eight bonds to an AVX-512 register than one at a time, and whether it keeps the bits.
//!
//! One generic source ([`bonded`]) runs on `f64` (branching where the kernel branches) and on [`L`], eight lanes
//! (both sides of each branch worked out and each lane's kept, but for the contact's law, skipped where no lane
//! touches). Three passes over the same bonds of a jittered cubic packing of about 10,000 balls, the carried
//! loads in their contact planes as a run leaves them, the passes' order alternating from round to round:
//! scalar; lanes whose inputs are fetched bond by bond from the kernel's layout (a bond's state and geometry
//! together); lanes over states and geometry stored eight bonds a block, one array a field. Each pass adds the
//! first ball's share to its sums in bond order, as the kernel's does, and writes the states and the second
//! ball's share. It prints how many contacts slide, whether the lanes give the scalar pass's states, outputs and
//! sums to the bit, and the nanoseconds a bond of each pass, five rounds.
//!
//! `RUSTFLAGS="-C target-feature=+avx512f,+avx512vl,+avx512dq,+avx512bw" cargo run --release` (docs/performance.md,
//! eleventh session).
use std::ops::{Add, Div, Mul, Neg, Sub};
use std::time::Instant;

pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    type M: Copy + std::ops::BitOr<Output = Self::M>;
    const BRANCHY: bool;
    fn c(x: f64) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    fn min(self, o: Self) -> Self;
    fn lt(self, o: Self) -> Self::M;
    fn le(self, o: Self) -> Self::M;
    fn eq(self, o: Self) -> Self::M;
    fn any(m: Self::M) -> bool;
    fn sel(m: Self::M, a: Self, b: Self) -> Self;
}
impl Real for f64 {
    type M = bool;
    const BRANCHY: bool = true;
    #[inline(always)]
    fn c(x: f64) -> Self {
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
    fn min(self, o: Self) -> Self {
        f64::min(self, o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn sel(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
}
use std::arch::x86_64::*;
#[derive(Clone, Copy)]
#[repr(C, align(64))]
pub union L {
    pub v: __m512d,
    pub a: [f64; 8],
}
impl Default for L {
    fn default() -> Self {
        L { a: [0.0; 8] }
    }
}
impl L {
    #[inline(always)]
    fn m(self) -> __m512d {
        unsafe { self.v }
    }
    #[inline(always)]
    fn w(v: __m512d) -> L {
        L { v }
    }
    #[inline(always)]
    fn from(a: [f64; 8]) -> L {
        L { a }
    }
    #[inline(always)]
    fn lane(self, l: usize) -> f64 {
        unsafe { self.a[l] }
    }
}
macro_rules! lane_op {
    ($($trait:ident $f:ident $intrinsic:ident),*) => {$(
        impl $trait for L {
            type Output = L;
            #[inline(always)]
            fn $f(self, o: L) -> L {
                L::w(unsafe { $intrinsic(self.m(), o.m()) })
            }
        }
    )*};
}
lane_op!(Add add _mm512_add_pd, Sub sub _mm512_sub_pd, Mul mul _mm512_mul_pd, Div div _mm512_div_pd);
impl Neg for L {
    type Output = L;
    #[inline(always)]
    fn neg(self) -> L {
        // The sign bit flipped, as `-x` does for an f64 (`0 - x` would differ at zero).
        L::w(unsafe { _mm512_xor_pd(self.m(), _mm512_set1_pd(-0.0)) })
    }
}
impl Real for L {
    type M = __mmask8;
    const BRANCHY: bool = false;
    #[inline(always)]
    fn c(x: f64) -> Self {
        L::w(unsafe { _mm512_set1_pd(x) })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        L::w(unsafe { _mm512_sqrt_pd(self.m()) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        L::w(unsafe { _mm512_abs_pd(self.m()) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Self::sel(o.lt(self), o, self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.m(), o.m()) }
    }
    #[inline(always)]
    fn le(self, o: Self) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.m(), o.m()) }
    }
    #[inline(always)]
    fn eq(self, o: Self) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(self.m(), o.m()) }
    }
    #[inline(always)]
    fn any(m: __mmask8) -> bool {
        m != 0
    }
    #[inline(always)]
    fn sel(m: __mmask8, a: L, b: L) -> L {
        L::w(unsafe { _mm512_mask_blend_pd(m, b.m(), a.m()) })
    }
}
#[derive(Clone, Copy)]
pub struct V<T>(T, T, T);
impl<T: Real> V<T> {
    #[inline(always)]
    fn z() -> Self {
        V(T::c(0.0), T::c(0.0), T::c(0.0))
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V(self.0 + o.0, self.1 + o.1, self.2 + o.2)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V(self.0 - o.0, self.1 - o.1, self.2 - o.2)
    }
    #[inline(always)]
    fn s(self, k: T) -> Self {
        V(self.0 * k, self.1 * k, self.2 * k)
    }
    #[inline(always)]
    fn dot(self, o: Self) -> T {
        self.0 * o.0 + self.1 * o.1 + self.2 * o.2
    }
    #[inline(always)]
    fn cross(self, o: Self) -> Self {
        V(
            self.1 * o.2 - self.2 * o.1,
            self.2 * o.0 - self.0 * o.2,
            self.0 * o.1 - self.1 * o.0,
        )
    }
    #[inline(always)]
    fn sel(m: T::M, a: Self, b: Self) -> Self {
        V(
            T::sel(m, a.0, b.0),
            T::sel(m, a.1, b.1),
            T::sel(m, a.2, b.2),
        )
    }
}
#[inline(always)]
fn project<T: Real>(fs: V<T>, n: V<T>, spin_dt: V<T>) -> V<T> {
    let turn = n.s(spin_dt.dot(n));
    let len2 = fs.dot(fs);
    let mut f = fs.add(turn.cross(fs));
    f = f.sub(n.s(f.dot(n)));
    let delta = f.dot(f) * (T::c(1.0) / len2) - T::c(1.0);
    if T::BRANCHY {
        if T::any(len2.eq(T::c(0.0))) {
            return fs;
        }
        if T::any(delta.abs().lt(T::c(1e-5))) {
            return f.s(T::c(1.0) + delta * (T::c(-0.5) + T::c(0.375) * delta));
        }
        if T::any(T::lt(T::c(-1.0), delta)) {
            return f.s(T::c(1.0) / (T::c(1.0) + delta).sqrt());
        }
        return f;
    }
    let series = f.s(T::c(1.0) + delta * (T::c(-0.5) + T::c(0.375) * delta));
    let root = f.s(T::c(1.0) / (T::c(1.0) + delta).sqrt());
    let small = delta.abs().lt(T::c(1e-5));
    let r = V::sel(small, series, V::sel(T::lt(T::c(-1.0), delta), root, f));
    V::sel(len2.eq(T::c(0.0)), fs, r)
}
pub struct In<T> {
    pi: V<T>,
    pj: V<T>,
    vi: V<T>,
    vj: V<T>,
    wi: V<T>,
    wj: V<T>,
    ri: T,
    rj: T,
    fn_: T,
    fs: V<T>,
    mt: T,
    mb: V<T>,
    cs: V<T>,
    rbar: T,
    kn: T,
    ks: T,
    ten: T,
    coh: T,
}
pub struct Out<T: Real> {
    fn_: T,
    fs: V<T>,
    mt: T,
    mb: V<T>,
    cs: V<T>,
    f: V<T>,
    m1: V<T>,
    m2: V<T>,
    failed: T::M,
}
const DT: f64 = 1e-6;
const EC: f64 = 1e8;
const PER_RATIO: f64 = 0.5;
const MU: f64 = 0.5;
const TANF: f64 = 0.5;
#[inline(always)]
fn bonded<T: Real>(x: &In<T>) -> Out<T> {
    let dt = T::c(DT);
    let d = x.pj.sub(x.pi);
    let dist = d.dot(d).sqrt();
    let n = d.s(T::c(1.0) / dist);
    let gap = dist - x.ri - x.rj;
    let (a1, a2) = (x.ri + T::c(0.5) * gap, x.rj + T::c(0.5) * gap);
    let spin = x.wj.s(a2).add(x.wi.s(a1));
    let vrel = x.vj.sub(x.vi).sub(spin.cross(n));
    let wrel = x.wj.sub(x.wi);
    let spin_dt = x.wi.add(x.wj).s(T::c(0.5)).s(dt);
    let vn = vrel.dot(n);
    let vs = vrel.sub(n.s(vn));
    // linear contact
    let touching = gap.lt(T::c(0.0));
    let (mut cs, mut fc) = (V::z(), V::z());
    if T::any(touching) {
        let r = x.ri.min(x.rj);
        let kn = T::c(EC * std::f64::consts::PI) * r * r / (x.ri + x.rj);
        let ks = kn * T::c(PER_RATIO);
        let overlap = -gap;
        let approach = -vn * dt;
        let fraction = T::sel(T::lt(overlap, approach), overlap / approach, T::c(1.0));
        let carried = project(x.cs, n, spin_dt);
        let el = kn * overlap;
        let mut sh = carried.sub(vs.s(ks * dt * fraction));
        let limit = T::c(MU) * el;
        let sliding = T::lt(limit * limit, sh.dot(sh));
        if !T::BRANCHY || T::any(sliding) {
            sh = V::sel(sliding, sh.s(limit / sh.dot(sh).sqrt()), sh);
        }
        cs = V::sel(touching, sh, V::z());
        fc = V::sel(touching, n.s(el).add(sh), V::z());
    }
    // bond
    let pi4 = T::c(std::f64::consts::PI);
    let area = pi4 * x.rbar * x.rbar;
    let inertia = pi4 * x.rbar * x.rbar * x.rbar * x.rbar * T::c(0.25);
    let polar = T::c(2.0) * inertia;
    let (per_area, bend_arm, twist_arm) = (T::c(1.0) / area, x.rbar / inertia, x.rbar / polar);
    let sh_old = project(x.fs, n, spin_dt);
    let mb_old = project(x.mb, n, spin_dt);
    let dn = vn * dt;
    let ds = vs.s(dt);
    let dth = wrel.s(dt);
    let tw = dth.dot(n);
    let dbend = dth.sub(n.s(tw));
    let fn_ = x.fn_ - x.kn * area * dn;
    let fs = sh_old.sub(ds.s(x.ks * area));
    let mt = x.mt - x.ks * polar * tw;
    let mb = mb_old.sub(dbend.s(x.kn * inertia));
    let tl = x.ten + fn_ * per_area;
    let bent = mb.dot(mb) * (bend_arm * bend_arm);
    let sl = x.coh + fn_ * (per_area * T::c(TANF)) - mt.abs() * twist_arm;
    let sheared = fs.dot(fs) * (per_area * per_area);
    let failed = T::le(tl, T::c(0.0))
        | T::le(tl * tl, bent)
        | T::le(sl, T::c(0.0))
        | T::le(sl * sl, sheared);
    let fb = n.s(fn_).add(fs);
    let couple = n.s(mt).add(mb);
    let f = fb.add(fc);
    let t = f.cross(n);
    Out {
        fn_,
        fs,
        mt,
        mb,
        cs,
        f,
        m1: t.s(a1).sub(couple),
        m2: t.s(a2).add(couple),
        failed,
    }
}
// data
struct Data {
    p: Vec<[f64; 3]>,
    v: Vec<[f64; 3]>,
    w: Vec<[f64; 3]>,
    r: Vec<f64>,
    pairs: Vec<(u32, u32)>,
    st: Vec<[f64; 11]>,
    geo: Vec<[f64; 5]>,
}
fn rnd(s: &mut u64) -> f64 {
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    (*s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}
/// The vector from ball `i`'s centre to ball `j`'s, and its length.
fn centres(p: &[[f64; 3]], i: usize, j: usize) -> ([f64; 3], f64) {
    let d: [f64; 3] = std::array::from_fn(|k| p[j][k] - p[i][k]);
    (d, d.iter().map(|x| x * x).sum::<f64>().sqrt())
}

/// The friction limit of the linear contact of balls `i`, `j` at distance `dist` (negative where apart).
fn friction_limit(r: &[f64], i: usize, j: usize, dist: f64) -> f64 {
    let rmin = r[i].min(r[j]);
    MU * EC * std::f64::consts::PI * rmin * rmin / (r[i] + r[j]) * (r[i] + r[j] - dist)
}

fn data() -> Data {
    let mut s = 88172645463325252u64;
    let (mut p, mut v, mut w, mut r) = (vec![], vec![], vec![], vec![]);
    let m = 22;
    for a in 0..m {
        for b in 0..m {
            for c in 0..21 {
                p.push([
                    a as f64 * 2.0e-3 + rnd(&mut s) * 4e-5,
                    b as f64 * 2.0e-3 + rnd(&mut s) * 4e-5,
                    c as f64 * 2.0e-3 + rnd(&mut s) * 4e-5,
                ]);
                v.push([rnd(&mut s) * 1e-3, rnd(&mut s) * 1e-3, rnd(&mut s) * 1e-3]);
                w.push([rnd(&mut s), rnd(&mut s), rnd(&mut s)]);
                r.push(1e-3 * (1.0 + 0.1 * rnd(&mut s)));
            }
        }
    }
    let mut pairs = vec![];
    let nb = p.len();
    for i in 0..nb {
        for j in i + 1..(i + 600).min(nb) {
            if centres(&p, i, j).1 < 1.2 * (r[i] + r[j]) {
                pairs.push((i as u32, j as u32));
            }
        }
    }
    // Whole blocks of eight, so that every pass runs the same bonds.
    pairs.truncate(pairs.len() / 8 * 8);
    // Loads as a run leaves them: the carried vectors in the contact plane (so that their carry takes the
    // series, as in the kernel), a touching contact's shear force at 0.3-1.1 of its friction limit (so
    // that an eighth of them slide), an apart one's none.
    let st = pairs
        .iter()
        .map(|&(i, j)| {
            let (i, j) = (i as usize, j as usize);
            let (d, dist) = centres(&p, i, j);
            let n = d.map(|x| x / dist);
            let mut in_plane = |scale: f64| {
                let f: [f64; 3] = std::array::from_fn(|_| rnd(&mut s) * scale);
                let fn_: f64 = (0..3).map(|k| f[k] * n[k]).sum();
                let f: [f64; 3] = std::array::from_fn(|k| f[k] - n[k] * fn_);
                (f, f.iter().map(|x| x * x).sum::<f64>().sqrt())
            };
            let (fs, _) = in_plane(1e-3);
            let (mb, _) = in_plane(1e-6);
            let (cs, len) = in_plane(1.0);
            let limit = friction_limit(&r, i, j, dist);
            let cs = if limit > 0.0 {
                let scale = limit * (0.7 + 0.8 * rnd(&mut s)) / len;
                cs.map(|x| x * scale)
            } else {
                [0.0; 3]
            };
            [
                rnd(&mut s) * 1e-3,
                fs[0],
                fs[1],
                fs[2],
                rnd(&mut s) * 1e-6,
                mb[0],
                mb[1],
                mb[2],
                cs[0],
                cs[1],
                cs[2],
            ]
        })
        .collect();
    let geo = pairs
        .iter()
        .map(|_| [0.5e-3, 1e11, 0.5e11, 1e9, 1e9])
        .collect();
    Data {
        p,
        v,
        w,
        r,
        pairs,
        st,
        geo,
    }
}
/// Each ball's force and moment sums, to which a pass adds the first ball's share of each bond.
#[derive(Clone, PartialEq)]
struct Sums {
    force: Vec<[f64; 3]>,
    moment: Vec<[f64; 3]>,
}

impl Sums {
    fn new(balls: usize) -> Self {
        Sums {
            force: vec![[0.0; 3]; balls],
            moment: vec![[0.0; 3]; balls],
        }
    }

    /// Ball `i`'s share of a bond whose force on ball 2 is `f` and whose moment on ball 1 is `m1`.
    #[inline(always)]
    fn add(&mut self, i: usize, f: [f64; 3], m1: [f64; 3]) {
        let (sf, sm) = (&mut self.force[i], &mut self.moment[i]);
        *sf = [sf[0] - f[0], sf[1] - f[1], sf[2] - f[2]];
        *sm = [sm[0] + m1[0], sm[1] + m1[1], sm[2] + m1[2]];
    }
}

/// Fields `k0..k0 + 8` of `rows`, one lane a row.
#[inline(always)]
fn lanes_of<const N: usize>(rows: &[[f64; N]], k0: usize) -> [L; N] {
    std::array::from_fn(|c| L::from(std::array::from_fn(|l| rows[k0 + l][c])))
}

#[inline(always)]
fn v1(a: &[f64; 3]) -> V<f64> {
    V(a[0], a[1], a[2])
}
#[inline(never)]
fn scalar_pass(d: &Data, nst: &mut [[f64; 11]], out: &mut [[f64; 6]], sums: &mut Sums) -> usize {
    let mut failed = 0;
    for (k, &(i, j)) in d.pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        let balls = [&d.p, &d.v, &d.w];
        let x = assemble(
            balls.map(|a| v1(&a[i])),
            balls.map(|a| v1(&a[j])),
            [d.r[i], d.r[j]],
            d.st[k],
            d.geo[k],
        );
        let o = bonded(&x);
        failed += o.failed as usize;
        (nst[k], out[k]) = fields(&o);
        sums.add(i, [o.f.0, o.f.1, o.f.2], [o.m1.0, o.m1.1, o.m1.2]);
    }
    failed
}
/// A bond's inputs: position, velocity and spin of ball 1 and of ball 2, their radii, the bond's state and
/// geometry.
#[inline(always)]
fn assemble<T: Real>(b1: [V<T>; 3], b2: [V<T>; 3], r: [T; 2], st: [T; 11], geo: [T; 5]) -> In<T> {
    In {
        pi: b1[0],
        pj: b2[0],
        vi: b1[1],
        vj: b2[1],
        wi: b1[2],
        wj: b2[2],
        ri: r[0],
        rj: r[1],
        fn_: st[0],
        fs: V(st[1], st[2], st[3]),
        mt: st[4],
        mb: V(st[5], st[6], st[7]),
        cs: V(st[8], st[9], st[10]),
        rbar: geo[0],
        kn: geo[1],
        ks: geo[2],
        ten: geo[3],
        coh: geo[4],
    }
}

/// The inputs of bonds `k0..k0 + 8` in lanes: the balls' values fetched one lane at a time, `st` and `geo`
/// the bonds' state and geometry fields.
#[inline(always)]
fn lane_input(d: &Data, k0: usize, st: [L; 11], geo: [L; 5]) -> ([usize; 8], In<L>) {
    let ii: [usize; 8] = std::array::from_fn(|l| d.pairs[k0 + l].0 as usize);
    let jj: [usize; 8] = std::array::from_fn(|l| d.pairs[k0 + l].1 as usize);
    let one = |a: &[f64], ix: &[usize; 8]| L::from(std::array::from_fn(|l| a[ix[l]]));
    let three = |a: &[[f64; 3]], ix: &[usize; 8]| {
        V(
            L::from(std::array::from_fn(|l| a[ix[l]][0])),
            L::from(std::array::from_fn(|l| a[ix[l]][1])),
            L::from(std::array::from_fn(|l| a[ix[l]][2])),
        )
    };
    let x = assemble(
        [three(&d.p, &ii), three(&d.v, &ii), three(&d.w, &ii)],
        [three(&d.p, &jj), three(&d.v, &jj), three(&d.w, &jj)],
        [one(&d.r, &ii), one(&d.r, &jj)],
        st,
        geo,
    );
    (ii, x)
}

/// The state and the second ball's share of an update, as the kernel stores them.
#[inline(always)]
fn fields<T: Real>(o: &Out<T>) -> ([T; 11], [T; 6]) {
    (
        [
            o.fn_, o.fs.0, o.fs.1, o.fs.2, o.mt, o.mb.0, o.mb.1, o.mb.2, o.cs.0, o.cs.1, o.cs.2,
        ],
        [o.f.0, o.f.1, o.f.2, o.m2.0, o.m2.1, o.m2.2],
    )
}

/// Adds lane by lane, in bond order, each first ball's share; returns how many lanes' bonds failed.
#[inline(always)]
fn add_first_shares(o: &Out<L>, ii: &[usize; 8], sums: &mut Sums) -> usize {
    for (l, &i) in ii.iter().enumerate() {
        let (f, m1) = (o.f, o.m1);
        sums.add(
            i,
            [f.0, f.1, f.2].map(|v| v.lane(l)),
            [m1.0, m1.1, m1.2].map(|v| v.lane(l)),
        );
    }
    o.failed.count_ones() as usize
}

/// Lanes over the kernel's layout: each lane's state and geometry fetched from its bond's record.
#[inline(never)]
fn lane_pass(d: &Data, nst: &mut [[f64; 11]], out: &mut [[f64; 6]], sums: &mut Sums) -> usize {
    let mut failed = 0;
    for k0 in (0..d.pairs.len()).step_by(8) {
        let (ii, x) = lane_input(d, k0, lanes_of(&d.st, k0), lanes_of(&d.geo, k0));
        let o = bonded(&x);
        let (state, share) = fields(&o);
        for l in 0..8 {
            nst[k0 + l] = state.map(|v| v.lane(l));
            out[k0 + l] = share.map(|v| v.lane(l));
        }
        failed += add_first_shares(&o, &ii, sums);
    }
    failed
}

/// Lanes over states and geometry stored eight bonds a block, one array a field.
#[inline(never)]
fn soa_pass(
    d: &Data,
    sst: &[[L; 11]],
    sgeo: &[[L; 5]],
    nst: &mut [[L; 11]],
    out: &mut [[L; 6]],
    sums: &mut Sums,
) -> usize {
    let mut failed = 0;
    for (b, (&st, &geo)) in sst.iter().zip(sgeo).enumerate() {
        let (ii, x) = lane_input(d, b * 8, st, geo);
        let o = bonded(&x);
        (nst[b], out[b]) = fields(&o);
        failed += add_first_shares(&o, &ii, sums);
    }
    failed
}
fn main() {
    let features = [
        is_x86_feature_detected!("avx512f"),
        is_x86_feature_detected!("avx512vl"),
        is_x86_feature_detected!("avx512dq"),
        is_x86_feature_detected!("avx512bw"),
    ];
    if features.contains(&false) {
        eprintln!("this CPU has no AVX-512; the probe measures nothing here");
        return;
    }
    let d = data();
    let nb = d.p.len();
    let np = d.pairs.len();
    let touching = d
        .pairs
        .iter()
        .filter(|&&(i, j)| {
            friction_limit(
                &d.r,
                i as usize,
                j as usize,
                centres(&d.p, i as usize, j as usize).1,
            ) > 0.0
        })
        .count();
    println!("balls {nb} bonds {np} touching {touching}");
    let (mut st, mut out, mut sums) = (vec![[0.0; 11]; np], vec![[0.0; 6]; np], Sums::new(nb));
    let (mut st2, mut out2, mut sums2) = (st.clone(), out.clone(), sums.clone());
    scalar_pass(&d, &mut st, &mut out, &mut sums);
    lane_pass(&d, &mut st2, &mut out2, &mut sums2);
    let sliding = (0..np)
        .filter(|&k| {
            let (i, j) = (d.pairs[k].0 as usize, d.pairs[k].1 as usize);
            let limit = friction_limit(&d.r, i, j, centres(&d.p, i, j).1);
            let len = (8..11).map(|c| st[k][c] * st[k][c]).sum::<f64>().sqrt();
            limit > 0.0 && (len - limit).abs() <= 1e-12 * limit
        })
        .count();
    println!("sliding after the first pass {sliding}");
    let same = st == st2 && out == out2;
    println!("states and outputs bitwise equal over {np} bonds: {same}");
    let blocks = np / 8;
    let sst: Vec<[L; 11]> = (0..blocks).map(|b| lanes_of(&d.st, b * 8)).collect();
    let sgeo: Vec<[L; 5]> = (0..blocks).map(|b| lanes_of(&d.geo, b * 8)).collect();
    let (mut nst3, mut out3, mut sums3) =
        (sst.clone(), vec![[L::default(); 6]; blocks], Sums::new(nb));
    soa_pass(&d, &sst, &sgeo, &mut nst3, &mut out3, &mut sums3);
    let same3 = (0..np).all(|k| {
        (0..11).all(|c| nst3[k / 8][c].lane(k % 8) == st[k][c])
            && (0..6).all(|c| out3[k / 8][c].lane(k % 8) == out[k][c])
    });
    println!(
        "blocked lanes' states and outputs bitwise equal: {same3}; lanes' first-ball sums equal: {}",
        sums == sums2 && sums == sums3
    );
    // Nanoseconds a bond of `reps` passes of `pass`, and how many bonds failed.
    let time = |pass: &mut dyn FnMut() -> usize| {
        let (reps, t) = (100, Instant::now());
        let failed: usize = (0..reps).map(|_| pass()).sum();
        (t.elapsed().as_secs_f64() / (reps * np) as f64 * 1e9, failed)
    };
    for round in 0..5 {
        // The order alternates from round to round, so that none of the three always runs first.
        let mut t = [(0.0, 0); 3];
        for pass in if round % 2 == 0 { [0, 1, 2] } else { [2, 1, 0] } {
            t[pass] = match pass {
                0 => time(&mut || scalar_pass(&d, &mut st, &mut out, &mut sums)),
                1 => time(&mut || lane_pass(&d, &mut st2, &mut out2, &mut sums2)),
                _ => time(&mut || soa_pass(&d, &sst, &sgeo, &mut nst3, &mut out3, &mut sums3)),
            };
        }
        let [(ts, f1), (tl, f2), (t3, f3)] = t;
        println!(
            "round {round}: ns a bond: scalar {ts:.1}, lanes {tl:.1}, blocked lanes {t3:.1}; scalar over lanes {:.2}, over blocked {:.2} (failed {f1} {f2} {f3})",
            ts / tl,
            ts / t3
        );
    }
}
