//! The linear contact model (PFC "linear"): a normal spring without tension, a shear spring capped by Coulomb
//! friction, optional normal and shear dashpots. Stiffnesses come from the deformability method,
//! `k_n = E* A / L`, `k_s = k_n / kappa*`.

use super::{BallView, Centres, ContactOut, ContactState, PairModel, PairMotion, Stiffness};
use crate::error::{non_negative, positive, Result};
#[cfg(target_arch = "x86_64")]
use crate::lanes::Rows;
use crate::lanes::{blend_fields, Real};
use crate::space::{project_shear, Arith, Space, Vector};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearParams {
    /// Effective modulus E* [Pa].
    pub modulus: f64,
    /// Normal-to-shear stiffness ratio kappa*.
    pub stiffness_ratio: f64,
    pub friction: f64,
    /// Critical damping ratios of the dashpots (0 = none).
    pub normal_damping: f64,
    pub shear_damping: f64,
}

impl LinearParams {
    pub fn new(modulus: f64, stiffness_ratio: f64, friction: f64) -> Self {
        LinearParams {
            modulus,
            stiffness_ratio,
            friction,
            normal_damping: 0.0,
            shear_damping: 0.0,
        }
    }

    pub fn validate(&self, field: &str) -> Result<()> {
        positive(&format!("{field}.modulus"), self.modulus)?;
        positive(&format!("{field}.stiffness_ratio"), self.stiffness_ratio)?;
        non_negative(&format!("{field}.friction"), self.friction)?;
        non_negative(&format!("{field}.normal_damping"), self.normal_damping)?;
        non_negative(&format!("{field}.shear_damping"), self.shear_damping)?;
        Ok(())
    }

    /// The law for one contact: `r` the smaller radius, `length` = R1 + R2 (ball-ball) or R (ball-wall),
    /// `mass` the contact's effective mass.
    #[inline(always)]
    pub fn law<S: Space>(&self, r: f64, length: f64, mass: EffectiveMass) -> LinearLaw {
        self.factors().law::<S>(r, length, || mass)
    }

    /// What the law takes from the parameters alone, for a pass to work out once rather than per contact.
    pub fn factors(&self) -> LinearFactors {
        LinearFactors {
            params: *self,
            per_ratio: 1.0 / self.stiffness_ratio,
            // A wall contact works these out for itself: skip the root there when there is no dashpot.
            shear_dashpot: if self.shear_damping > 0.0 {
                self.shear_damping / self.stiffness_ratio.sqrt()
            } else {
                0.0
            },
        }
    }
}

/// A contact's effective mass as the fraction `num / den`: `m1 m2 / (m1 + m2)` between two balls, `m / 1`
/// between a ball and a wall. Kept apart so that the law divides once for the stiffness and the dashpot.
#[derive(Clone, Copy, Debug)]
pub struct EffectiveMass<R = f64> {
    pub num: R,
    pub den: R,
}

impl<R: Real> EffectiveMass<R> {
    #[inline(always)]
    pub fn between(m1: R, m2: R) -> Self {
        EffectiveMass {
            num: m1 * m2,
            den: m1 + m2,
        }
    }
}

impl EffectiveMass {
    /// Against a wall, which does not move with the ball.
    #[inline(always)]
    pub fn of_ball(m: f64) -> Self {
        EffectiveMass { num: m, den: 1.0 }
    }
}

/// [`LinearParams`] with the reciprocal of the stiffness ratio and the shear dashpot's share of the critical
/// damping, `beta_s / sqrt(kappa)`, so a contact's law multiplies where it would divide. Every law is worked
/// out through these, so a pass gives the same bits as a contact worked out alone.
#[derive(Clone, Copy, Debug)]
pub struct LinearFactors {
    params: LinearParams,
    per_ratio: f64,
    shear_dashpot: f64,
}

impl LinearFactors {
    /// Whether the law carries no shear force: without friction and a shear dashpot the shear spring is
    /// scaled to nothing each step.
    #[inline(always)]
    fn frictionless(&self) -> bool {
        self.params.friction == 0.0 && self.params.shear_damping == 0.0
    }

    /// See [`LinearParams::law`]; `mass` is asked for only where there are dashpots.
    #[inline(always)]
    pub fn law<X: Arith>(
        &self,
        r: X::R,
        length: X::R,
        mass: impl FnOnce() -> EffectiveMass<X::R>,
    ) -> LinearLaw<X::R> {
        let p = &self.params;
        let c = X::R::splat;
        let stiffness = c(p.modulus) * X::contact_area(r);
        // Most rock tests run without dashpots; skip the square root in the hot loop then. Both dashpots
        // share it, `sqrt(m k_s) = sqrt(m k_n) / sqrt(kappa)`, and `k_n = E A / L` and `m k_n` share one
        // division.
        let (kn, cn, cs) = if p.normal_damping > 0.0 || p.shear_damping > 0.0 {
            let mass = mass();
            let per = c(1.0) / (length * mass.den);
            let critical = c(2.0) * (stiffness * mass.num * per).sqrt();
            (
                stiffness * mass.den * per,
                c(p.normal_damping) * critical,
                c(self.shear_dashpot) * critical,
            )
        } else {
            (stiffness / length, c(0.0), c(0.0))
        };
        let ks = kn * c(self.per_ratio);
        LinearLaw {
            kn,
            ks,
            friction: c(p.friction),
            cn,
            cs,
        }
    }
}

/// History a ball-ball linear contact keeps from step to step: its shear force alone. The contact plane it
/// was in is not kept, as the force is carried into the new plane by projection (see [`LinearLaw::update`]),
/// and neither is the last gap, as the part of a step spent touching follows from the approach speed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct LinearState<X: Arith> {
    pub shear_force: X::V,
}

blend_fields!([X: Arith] LinearState<X> { shear_force });

// SAFETY: `repr(C)`, one vector, which `Lanes` widens field by field.
#[cfg(target_arch = "x86_64")]
unsafe impl<S: Space> Rows for LinearState<S> {
    type Wide = LinearState<S::Wide>;
}

impl<S: Space> ContactState for LinearState<S> {
    fn relaxed(self) -> Self {
        LinearState::default()
    }
}

impl<S: Space> super::Sided for LinearState<S> {
    fn swapped(self) -> Self {
        LinearState {
            shear_force: -self.shear_force,
        }
    }
}

/// History of a ball-wall contact: the shear force, and the gap of the last step, which tells a ball that
/// came round a wall patch's edge from one touching its face (see [`crate::wall`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallState<S: Space> {
    pub shear_force: S::V,
    /// Negative while touching.
    pub gap: f64,
}

/// Not touching yet.
impl<S: Space> Default for WallState<S> {
    fn default() -> Self {
        WallState {
            shear_force: S::V::zero(),
            gap: f64::INFINITY,
        }
    }
}

impl<S: Space> WallState<S> {
    /// The state without its shear force, as [`ContactState::relaxed`].
    pub fn relaxed(self) -> Self {
        WallState {
            shear_force: S::V::zero(),
            ..self
        }
    }
}

/// The motion of side 2 relative to side 1 at the contact point.
#[derive(Clone, Copy, Debug)]
pub struct Kinematics<X: Arith> {
    pub normal: X::V,
    pub gap: X::R,
    pub relative_velocity: X::V,
    pub mean_spin: X::A,
}

#[derive(Clone, Copy, Debug)]
pub struct LinearLaw<R = f64> {
    pub kn: R,
    pub ks: R,
    pub friction: R,
    pub cn: R,
    pub cs: R,
}

impl<R: Real> LinearLaw<R> {
    /// One force-displacement update from the last step's shear force `shear`; returns the new shear force
    /// and the force on side 2 (side 1 gets its negative).
    #[inline(always)]
    pub fn update<X: Arith<R = R>>(&self, shear: X::V, k: &Kinematics<X>, dt: R) -> (X::V, X::V) {
        R::when(
            k.gap.ge(R::zero()),
            #[inline(always)]
            || (X::V::zero(), X::V::zero()),
            #[inline(always)]
            || self.touching(shear, k, dt),
        )
    }

    #[inline(always)]
    fn touching<X: Arith<R = R>>(&self, shear: X::V, k: &Kinematics<X>, dt: R) -> (X::V, X::V) {
        let n = k.normal;
        let overlap = -k.gap;
        let vn = k.relative_velocity.dot(n);
        let vs = k.relative_velocity - n * vn;
        // Only the part of the step spent in contact loads the shear spring: the balls approached by
        // `-vn dt` in the step, so they touched for `overlap` of it when that is less.
        let approach = -vn * dt;
        let fraction = R::when(
            approach.gt(overlap),
            #[inline(always)]
            || overlap / approach,
            #[inline(always)]
            || R::splat(1.0),
        );
        let carried = project_shear::<X>(shear, n, k.mean_spin * dt);
        let elastic_normal = self.kn * overlap;
        let shear = carried - vs * (self.ks * dt * fraction);
        let limit = self.friction * elastic_normal;
        // Squared, so a sticking contact (most of them) takes no root.
        let sliding = shear.norm2().gt(limit * limit);
        let shear = R::when(
            sliding,
            #[inline(always)]
            || shear * (limit / shear.norm()),
            #[inline(always)]
            || shear,
        );
        (shear, self.force(n, vn, vs, elastic_normal, shear, sliding))
    }

    #[inline(always)]
    fn force<V: Vector<R>>(
        &self,
        n: V,
        vn: R,
        vs: V,
        elastic_normal: R,
        shear: V,
        sliding: R::Mask,
    ) -> V {
        // The full normal dashpot (PFC's mode 0): while the balls separate the total normal force may pull, which
        // is what makes the contact the damped linear oscillator whose restitution has a closed form.
        let force = n * (elastic_normal - self.cn * vn) + shear;
        R::when(
            sliding,
            #[inline(always)]
            || force,
            #[inline(always)]
            || force - vs * self.cs,
        )
    }
}

impl LinearLaw {
    /// The force on side 2 of a touching contact whose shear force after its last step is `shear`, in the
    /// motion `k` of that step: what the step applied, to rounding. The step scaled a sliding contact's shear
    /// force to the friction limit, so its length is the limit to rounding.
    pub fn applied<S: Space>(&self, shear: S::V, k: &Kinematics<S>) -> S::V {
        let n = k.normal;
        let vn = k.relative_velocity.dot(n);
        let vs = k.relative_velocity - n * vn;
        let elastic_normal = self.kn * -k.gap;
        let limit = self.friction * elastic_normal;
        let sliding = shear.norm2() >= limit * limit * (1.0 - 1e-12);
        self.force(n, vn, vs, elastic_normal, shear, sliding)
    }

    /// Translational stiffness this contact adds to each of its balls, for the critical timestep.
    #[inline(always)]
    pub fn stiffness(&self) -> f64 {
        self.kn + self.ks
    }
}

/// Linear contacts between balls.
pub struct LinearPairs {
    factors: LinearFactors,
}

/// A ball-ball contact whose overlap exceeds the smaller radius: the step has gone wrong.
pub struct TooDeep {
    pub overlap: f64,
}

impl TooDeep {
    /// The contact of balls of radii `ri`, `rj` at `gap`, if it has gone too deep.
    #[inline(always)]
    fn past(gap: f64, ri: f64, rj: f64) -> Option<Self> {
        too_deep(gap, ri, rj).then_some(TooDeep { overlap: -gap })
    }
}

/// Whether the contact of balls of radii `ri`, `rj` at `gap` has gone too deep.
#[inline(always)]
fn too_deep<R: Real>(gap: R, ri: R, rj: R) -> R::Mask {
    (-gap).gt(ri.min(rj))
}

impl LinearPairs {
    pub fn new(params: &LinearParams) -> Self {
        LinearPairs {
            factors: params.factors(),
        }
    }

    #[inline(always)]
    fn law<S: Space>(&self, (i, j): (usize, usize), balls: &BallView<S>) -> LinearLaw {
        let radii = (balls.radius[i], balls.radius[j]);
        self.pair_law::<S>(radii, || balls.effective_mass(i, j))
    }

    /// The law between balls of radii `ri`, `rj`, over any reals; `mass` is asked for only with dashpots.
    #[inline(always)]
    fn pair_law<X: Arith>(
        &self,
        (ri, rj): (X::R, X::R),
        mass: impl FnOnce() -> EffectiveMass<X::R>,
    ) -> LinearLaw<X::R> {
        self.factors.law::<X>(ri.min(rj), ri + rj, mass)
    }

    /// The contact of balls `i`, `j` in motion `m` (touching or not) from the last step's shear force `shear`:
    /// its new state, its force on ball 2, and whether it has gone too deep. Also what a bonded pair's slot
    /// runs for the pair's linear contact (see [`super::parallel_bond::Bonds`]).
    #[inline(always)]
    pub fn contact<S: Space>(
        &self,
        (i, j): (usize, usize),
        balls: &BallView<S>,
        m: &PairMotion<S>,
        shear: S::V,
        dt: f64,
    ) -> (LinearState<S>, S::V, Option<TooDeep>) {
        let radii = (balls.radius[i], balls.radius[j]);
        let mass = || balls.effective_mass(i, j);
        let (state, force, deep) = self.contact_law::<S>(radii, mass, m, shear, dt);
        (state, force, deep.then(|| TooDeep { overlap: -m.gap }))
    }

    /// [`LinearPairs::contact`] of balls of radii `ri`, `rj` and effective mass `mass` (asked for only with
    /// dashpots), over any reals: whether it has gone too deep, lane by lane.
    #[inline(always)]
    pub fn contact_law<X: Arith>(
        &self,
        (ri, rj): (X::R, X::R),
        mass: impl FnOnce() -> EffectiveMass<X::R>,
        m: &PairMotion<X>,
        shear: X::V,
        dt: X::R,
    ) -> (LinearState<X>, X::V, <X::R as Real>::Mask) {
        // Written as "not apart" rather than "touching", so that a gap that is not a number goes the way
        // `LinearLaw::update` sends it.
        let (shear_force, force) = X::R::when_some(
            !m.gap.ge(X::R::zero()),
            #[inline(always)]
            || {
                let law = self.pair_law::<X>((ri, rj), mass);
                law.update(shear, &m.kinematics(), dt)
            },
            #[inline(always)]
            || (X::V::zero(), X::V::zero()),
        );
        (LinearState { shear_force }, force, too_deep(m.gap, ri, rj))
    }

    /// The force on ball 2 of the contact of balls `pair` in motion `m`, while they touch, from the shear force
    /// `shear` its last step left (see [`LinearLaw::applied`]).
    pub fn applied<S: Space>(
        &self,
        pair: (usize, usize),
        balls: &BallView<S>,
        m: &PairMotion<S>,
        shear: S::V,
    ) -> Option<S::V> {
        (m.gap < 0.0).then(|| self.law(pair, balls).applied(shear, &m.kinematics()))
    }

    /// A touching contact's update under a frictionless law without shear dashpot: the normal spring and
    /// dashpot alone, on the line of centres `c`. The full law would work out a shear force and then scale
    /// it to a limit of zero, at the cost of a root and a division; this gives its bits, but for the normal
    /// dashpot's approach speed, which leaves out the spins' part (rounding across the line of centres).
    /// Genesis packs with such contacts.
    #[inline(always)]
    fn normal_only<S: Space>(
        &self,
        (i, j): (usize, usize),
        balls: &BallView<S>,
        c: Centres<S>,
    ) -> (LinearState<S>, ContactOut<S>, Option<TooDeep>) {
        let (ri, rj) = (balls.radius[i], balls.radius[j]);
        let (gap, arms) = c.gap_and_arms(ri, rj);
        // The caller's test on squared lengths lets through a pair whose root rounds to no overlap.
        if gap >= 0.0 {
            return (LinearState::default(), ContactOut::default(), None);
        }
        let vn = (balls.velocity[j] - balls.velocity[i]).dot(c.normal);
        let law = self.law((i, j), balls);
        let force = c.normal * (law.kn * -gap - law.cn * vn);
        (
            LinearState::default(),
            ContactOut::on_centre_line(force, c.normal, arms),
            TooDeep::past(gap, ri, rj),
        )
    }

    /// The stiffness of the contact of balls `pair`.
    pub fn pair_stiffness<S: Space>(&self, pair: (usize, usize), balls: &BallView<S>) -> Stiffness {
        let law = self.law(pair, balls);
        Stiffness {
            kt: law.stiffness(),
            ks: law.ks,
            kr: 0.0,
        }
    }
}

impl<S: Space> PairModel<S> for LinearPairs {
    type State = LinearState<S>;
    type Event = TooDeep;
    const DYNAMIC_STIFFNESS: bool = false;
    // A third of the listed pairs are apart and take no root: working one out ahead would cost them one.
    type Ahead = ();

    fn ahead(&self, _pair: (u32, u32), _balls: &BallView<S>) {}

    #[inline(always)]
    fn update(
        &self,
        _k: usize,
        (i, j): (usize, usize),
        balls: &BallView<S>,
        _ahead: (),
        old: &LinearState<S>,
        dt: f64,
    ) -> (LinearState<S>, ContactOut<S>, Option<TooDeep>) {
        let d = balls.position[j] - balls.position[i];
        let reach = balls.radius[i] + balls.radius[j];
        let dist2 = d.norm2();
        if dist2 >= reach * reach {
            // Apart (a neighbour-list pair within the skin, often a third of the list): no force, and no root.
            // The same pairs as `dist >= reach`, but for one at exactly `reach`, whose law gives no force.
            return (LinearState::default(), ContactOut::default(), None);
        }
        let centres = Centres::along(d, dist2);
        if self.factors.frictionless() {
            return self.normal_only((i, j), balls, centres);
        }
        let m = balls.motion(i, j, centres);
        let (state, force, deep) = self.contact((i, j), balls, &m, old.shear_force, dt);
        (
            state,
            ContactOut::on_centre_line(force, m.normal, m.arms),
            deep,
        )
    }

    fn stiffness(
        &self,
        _k: usize,
        pair: (usize, usize),
        balls: &BallView<S>,
        _state: &LinearState<S>,
    ) -> Stiffness {
        self.pair_stiffness(pair, balls)
    }
}

crate::checkpoint::persist!([] LinearParams {
    modulus, stiffness_ratio, friction, normal_damping, shear_damping
});
crate::checkpoint::persist!([S: Space] LinearState<S> { shear_force });
crate::checkpoint::persist!([S: Space] WallState<S> { shear_force, gap });

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ball::{BallSpec, Balls};
    use crate::space::{Vec3, D3};

    const DT: f64 = 1e-3;

    fn law() -> LinearLaw {
        LinearLaw {
            kn: 1e6,
            ks: 5e3,
            friction: 10.0,
            cn: 0.0,
            cs: 0.0,
        }
    }

    /// Balls 1 um into each other, sliding at 0.1 m/s along x, approaching at `vn` (negative closes).
    fn touching(vn: f64) -> Kinematics<D3> {
        Kinematics {
            normal: Vec3([0.0, 0.0, 1.0]),
            gap: -1e-6,
            relative_velocity: Vec3([0.1, 0.0, vn]),
            mean_spin: Vec3::zero(),
        }
    }

    /// A contact's first step loads the shear spring for the share of the step spent touching: balls that
    /// closed by 1e-5 m in the step and overlap by 1e-6 touched for a tenth of it.
    #[test]
    fn a_first_touch_loads_the_shear_spring_for_its_share_of_the_step() {
        let (shear, force) = law().update(Vec3::zero(), &touching(-0.01), DT);
        let full = 0.1 * 5e3 * DT;
        assert!((shear.0[0] + 0.1 * full).abs() < 1e-12 * full, "{shear:?}");
        assert!(
            (force.0[2] - 1.0).abs() < 1e-12,
            "normal force kn overlap: {force:?}"
        );
        // Closing by less than the overlap, the balls touched all step; separating, they touched before it.
        for vn in [-1e-4, 0.01] {
            let (shear, _) = law().update(Vec3::zero(), &touching(vn), DT);
            assert!(
                (shear.0[0] + full).abs() < 1e-12 * full,
                "vn {vn}: {shear:?}"
            );
        }
    }

    /// The kept shear force carries on and grows by the step's increment; apart, the contact forgets it.
    #[test]
    fn the_shear_force_carries_over_and_is_dropped_apart() {
        let kept = Vec3([-3.0, 0.0, 0.0]);
        let (shear, _) = law().update(kept, &touching(0.0), DT);
        assert!((shear.0[0] + 3.0 + 0.1 * 5e3 * DT).abs() < 1e-12);
        let apart = Kinematics {
            gap: 1e-9,
            ..touching(0.0)
        };
        assert_eq!(law().update(kept, &apart, DT), (Vec3::zero(), Vec3::zero()));
    }

    /// Two balls of rock density at `position` with `radius`, moving as `motion` gives (velocity, spin).
    fn two_balls(position: [Vec3; 2], radius: [f64; 2], motion: [(Vec3, Vec3); 2]) -> Balls<D3> {
        let mut balls = Balls::default();
        for k in 0..2 {
            balls
                .add(BallSpec::new(position[k], radius[k], 2650.0))
                .unwrap();
            (balls.velocity[k], balls.spin[k]) = motion[k];
        }
        balls
    }

    /// A pair whose squared distance lies just below the squared sum of the radii but whose root rounds to no
    /// overlap (a gap of +2e-19 m here) passes the pass's first test; frictionless, it must still get no
    /// force, as the full law gives it none.
    #[test]
    fn a_frictionless_pair_at_the_touching_edge_gets_no_pull() {
        let edge = Vec3([
            -0.001925513340263528,
            0.0003250094153003608,
            -0.0009556078588360444,
        ]);
        let still = (Vec3::zero(), Vec3::zero());
        let two = two_balls(
            [Vec3::zero(), edge],
            [0.0007287622212704527, 0.0014452706955539224],
            [still; 2],
        );
        let (balls, radius) = (two.view(), &two.radius);
        let d = two.position[1] - two.position[0];
        let reach = radius[0] + radius[1];
        assert!(d.norm2() < reach * reach, "the case left the edge");
        assert!(balls.centres(0, 1).gap_and_arms(radius[0], radius[1]).0 >= 0.0);
        let pairs = LinearPairs::new(&LinearParams::new(1e8, 2.0, 0.0));
        let (_, out, _) = pairs.update(0, (0, 1), &balls, (), &LinearState::default(), DT);
        assert_eq!(out, ContactOut::default());
    }

    /// Without friction the full law scales its shear force to nothing: the pass's normal-only update gives
    /// its force and moments to the bit without a normal dashpot and to rounding with one, `k_n delta - c_n v_n`
    /// on the line of centres, and keeps no shear force, whatever the balls' spins and sliding; 3D.
    #[test]
    fn a_frictionless_contact_pushes_along_the_line_of_centres_alone() {
        let two = two_balls(
            [Vec3::zero(), Vec3([0.0013, 0.0011, 0.0012])],
            [0.0011, 0.0010],
            [
                (Vec3([0.02, -0.01, 0.03]), Vec3([3.0, -1.0, 2.0])),
                (Vec3([-0.04, 0.05, 0.01]), Vec3([-2.0, 4.0, 1.0])),
            ],
        );
        let (balls, radius) = (two.view(), &two.radius);
        let d = two.position[1] - two.position[0];
        let dist = d.norm();
        let (n, overlap) = (d * (1.0 / dist), 0.0021 - dist);
        let vn = (two.velocity[1] - two.velocity[0]).dot(n);
        for normal_damping in [0.0, 0.3] {
            let params = LinearParams {
                normal_damping,
                ..LinearParams::new(1e8, 2.0, 0.0)
            };
            let pairs = LinearPairs::new(&params);
            let kept = LinearState {
                shear_force: Vec3([0.5, -0.2, 0.1]),
            };
            let (state, out, deep) = pairs.update(0, (0, 1), &balls, (), &kept, DT);
            let law = params.law::<D3>(0.0010, 0.0021, balls.effective_mass(0, 1));
            let expected = n * (law.kn * overlap - law.cn * vn);
            assert!(
                (out.force - expected).norm() < 1e-12 * expected.norm(),
                "damping {normal_damping}: {:?} against {expected:?}",
                out.force
            );
            let m = balls.pair(0, 1);
            let (_, force, _) = pairs.contact((0, 1), &balls, &m, kept.shear_force, DT);
            let full = ContactOut::<D3>::on_centre_line(force, m.normal, m.arms);
            if normal_damping == 0.0 {
                assert_eq!(out, full);
            } else {
                assert!(
                    (out.force - full.force).norm() < 1e-12 * expected.norm(),
                    "{full:?}"
                );
            }
            assert!(
                out.moment1.norm() < 1e-12 * expected.norm() * radius[0],
                "{out:?}"
            );
            assert_eq!(state, LinearState::default());
            assert!(deep.is_none());
        }
    }
}
