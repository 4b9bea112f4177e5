//! The linear parallel bond (Potyondy & Cundall 2004): an elastic beam of radius `Rbar = lambda min(R1, R2)`
//! glued between two balls, in parallel with their linear contact. It carries force and moment, and breaks in
//! tension when `sigma = -F_n/A + |M_b| Rbar / I >= sigma_c`, or in shear when
//! `tau = |F_s|/A + |M_t| Rbar / J >= c + (F_n / A) tan(phi)`.
//!
//! A bonded pair's slot also runs the pair's linear contact, so the pass works out the pair's geometry and
//! motion once for both models (see [`Bonds`]).

#[cfg(target_arch = "x86_64")]
use super::linear::EffectiveMass;
use super::linear::{LinearPairs, LinearState, TooDeep};
#[cfg(target_arch = "x86_64")]
use super::Lanes;
use super::{
    BallView, Centres, ContactOut, ContactState, PairContacts, PairModel, PairMotion, SecondOut,
    Stiffness, Walk,
};
use crate::error::{non_negative, positive, Error, Result};
use crate::lanes::{blend_fields, Real};
#[cfg(target_arch = "x86_64")]
use crate::lanes::{load_rows, store_rows, F64x8, Rows, LANES};
use crate::memory::held;
use crate::rng::Rng;
use crate::space::{project_shear, Arith, Section, Space, Vector};

/// A normally distributed strength; draws at or below zero are redrawn (P&C 2004 section 3.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strength {
    pub mean: f64,
    pub std: f64,
}

impl Strength {
    pub fn exact(value: f64) -> Self {
        Strength {
            mean: value,
            std: 0.0,
        }
    }

    pub fn validate(&self, field: &str) -> Result<()> {
        positive(&format!("{field}.mean"), self.mean)?;
        non_negative(&format!("{field}.std"), self.std)?;
        Ok(())
    }

    pub fn draw(&self, rng: &mut Rng) -> f64 {
        if self.std == 0.0 {
            return self.mean;
        }
        loop {
            let x = self.mean + self.std * rng.normal();
            if x > 0.0 {
                return x;
            }
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondParams {
    /// Bond modulus Ebar [Pa].
    pub modulus: f64,
    /// Normal-to-shear stiffness ratio kappabar.
    pub stiffness_ratio: f64,
    /// Radius multiplier lambda.
    pub radius_multiplier: f64,
    pub tensile: Strength,
    pub cohesion: Strength,
    /// Friction angle phibar [rad].
    pub friction_angle: f64,
}

impl BondParams {
    pub fn validate(&self) -> Result<()> {
        positive("bond.modulus", self.modulus)?;
        positive("bond.stiffness_ratio", self.stiffness_ratio)?;
        positive("bond.radius_multiplier", self.radius_multiplier)?;
        self.tensile.validate("bond.tensile")?;
        self.cohesion.validate("bond.cohesion")?;
        let phi = non_negative("bond.friction_angle", self.friction_angle)?;
        if phi >= std::f64::consts::FRAC_PI_2 {
            return Err(Error::invalid(
                "bond.friction_angle",
                "must be below 90 degrees (it is in radians)",
            ));
        }
        Ok(())
    }

    /// The fixed properties of one bond between radii `r1`, `r2`, with its strengths drawn from `rng`.
    pub fn install(&self, r1: f64, r2: f64, rng: &mut Rng) -> BondGeometry {
        let rbar = self.radius_multiplier * r1.min(r2);
        let kn = self.modulus / (r1 + r2);
        BondGeometry {
            rbar,
            kn,
            ks: kn / self.stiffness_ratio,
            tensile: self.tensile.draw(rng),
            cohesion: self.cohesion.draw(rng),
            tan_friction: self.friction_angle.tan(),
        }
    }
}

/// What is fixed for a bond from its installation: radius, stiffnesses per unit area, strengths. The section
/// follows from the radius in a few multiplications, so a bond does not stream it through every step.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct BondGeometry<R = f64> {
    pub rbar: R,
    pub kn: R,
    pub ks: R,
    pub tensile: R,
    pub cohesion: R,
    pub tan_friction: R,
}

/// The bond's force and moment, carried from step to step in its contact plane, which turns with the line of
/// centres.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct BondState<X: Arith> {
    /// Normal force, compression positive.
    pub normal_force: X::R,
    pub shear_force: X::V,
    /// Twisting moment about the normal (always zero in 2D).
    pub twist: X::R,
    pub bending: X::A,
}

blend_fields!([X: Arith] BondState<X> { normal_force, shear_force, twist, bending });

/// Seen from the other ball, force and couple on "side 2" change sign; the normal force and the twist about
/// the (reversed) normal stay as they are.
impl<S: Space> super::Sided for BondState<S> {
    fn swapped(self) -> Self {
        BondState {
            normal_force: self.normal_force,
            shear_force: -self.shear_force,
            twist: self.twist,
            bending: -self.bending,
        }
    }
}

/// What a bond's slot carries from step to step: the bond's loads and the pair's linear contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct BondedPair<X: Arith> {
    pub bond: BondState<X>,
    pub contact: LinearState<X>,
}

blend_fields!([X: Arith] BondedPair<X> { bond, contact });

// SAFETY: `repr(C)` records of f64, vectors and angular quantities, which `Lanes` widens field by field.
#[cfg(target_arch = "x86_64")]
unsafe impl<S: Space> Rows for BondedPair<S> {
    type Wide = BondedPair<S::Wide>;
}
// SAFETY: `repr(C)`, six f64 against six lane registers.
#[cfg(target_arch = "x86_64")]
unsafe impl Rows for BondGeometry {
    type Wide = BondGeometry<F64x8>;
}

impl<S: Space> ContactState for BondedPair<S> {
    fn relaxed(self) -> Self {
        BondedPair::default()
    }
}

impl<S: Space> super::Sided for BondedPair<S> {
    fn swapped(self) -> Self {
        BondedPair {
            bond: super::Sided::swapped(self.bond),
            contact: super::Sided::swapped(self.contact),
        }
    }
}

/// What a bond's slot runs. A slot is never taken out of the list, so that bond indices do not move.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BondStatus {
    /// The bond and the pair's linear contact.
    Intact,
    /// The pair's linear contact alone, from the step the bond broke until the next neighbour-list build hands
    /// the contact with its history to the linear list.
    Broken,
    /// Nothing: the pair's contact is the linear list's, or a joint's that replaced the bond.
    Idle,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C)]
pub enum BreakMode {
    Tension = 0,
    Shear = 1,
}

/// The stresses at the moment a bond failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Failure {
    pub mode: BreakMode,
    /// Tension positive.
    pub sigma: f64,
    pub tau: f64,
}

/// The motion of ball 2 relative to ball 1 at the bond's contact point.
#[derive(Clone, Copy, Debug)]
pub struct BondKinematics<X: Arith> {
    pub normal: X::V,
    pub relative_velocity: X::V,
    pub relative_spin: X::A,
    pub mean_spin: X::A,
}

/// Result of one update: the new state, its force on ball 2 and pure couple on ball 2 (ball 1 gets the
/// negatives), and whether the bond fails in it, lane by lane (then none of them holds).
pub struct BondUpdate<X: Arith> {
    pub state: BondState<X>,
    pub force: X::V,
    pub couple: X::A,
    pub fails: <X::R as Real>::Mask,
}

/// `1 / A`, `Rbar / I` and `Rbar / J` of a bond: what turns its loads into the stresses on its rim.
struct Arms<R> {
    per_area: R,
    bend: R,
    twist: R,
}

impl<R: Real> BondGeometry<R> {
    /// One incremental update (P&C 2004 eq. 10-12), then the strength check.
    #[inline(always)]
    pub fn update<X: Arith<R = R>>(
        &self,
        old: &BondState<X>,
        k: &BondKinematics<X>,
        dt: R,
    ) -> BondUpdate<X> {
        let n = k.normal;
        let s = self.section::<X>();
        // Reciprocals of the section, taken while the pair's motion is still being worked out, so that the
        // strength check that ends each bond's chain of dependent operations multiplies instead of dividing.
        let arms = self.arms(s);
        // The carried loads turn with the bond's frame: projected into its new plane, which turns them with the
        // normal to first order in the step's turn (as a linear contact's shear force), and turned by the
        // balls' mean spin about the normal.
        let spin_dt = k.mean_spin * dt;
        let shear_old = project_shear::<X>(old.shear_force, n, spin_dt);
        let bending_old = X::project_angular(old.bending, n, spin_dt);

        let dn = k.relative_velocity.dot(n) * dt;
        let ds = (k.relative_velocity - n * k.relative_velocity.dot(n)) * dt;
        let dtheta = k.relative_spin * dt;
        let dtheta_twist = X::twist_scalar(dtheta, n);
        let dtheta_bend = dtheta - X::about_axis(dtheta_twist, n);

        let normal_force = old.normal_force - self.kn * s.area * dn;
        let shear_force = shear_old - ds * (self.ks * s.area);
        let twist = old.twist - self.ks * s.polar * dtheta_twist;
        let bending = bending_old - dtheta_bend * (self.kn * s.inertia);
        let state = BondState {
            normal_force,
            shear_force,
            twist,
            bending,
        };
        BondUpdate {
            fails: self.breaks(&state, &arms).1,
            force: n * normal_force + shear_force,
            couple: X::about_axis(twist, n) + bending,
            state,
        }
    }

    /// Whether a bond in `state` breaks in tension, and whether it breaks at all: `sigma >= tensile` and
    /// `tau >= cohesion + F_n / A tan(phi)` on squared lengths, so a bond in service takes no root; the
    /// stresses themselves are worked out only for a bond that fails ([`BondGeometry::failure`]).
    #[inline(always)]
    fn breaks<X: Arith<R = R>>(&self, state: &BondState<X>, arms: &Arms<R>) -> (R::Mask, R::Mask) {
        let zero = R::zero();
        let tension_left = self.tensile + state.normal_force * arms.per_area;
        let bent = state.bending.norm2() * (arms.bend * arms.bend);
        let shear_left = self.cohesion + state.normal_force * (arms.per_area * self.tan_friction)
            - state.twist.abs() * arms.twist;
        let sheared = state.shear_force.norm2() * (arms.per_area * arms.per_area);
        let tension = tension_left.le(zero) | bent.ge(tension_left * tension_left);
        let fails = tension | shear_left.le(zero) | sheared.ge(shear_left * shear_left);
        (tension, fails)
    }

    #[inline(always)]
    pub fn section<X: Arith<R = R>>(&self) -> Section<R> {
        X::bond_section(self.rbar)
    }

    /// The arms of section `s`; `Rbar / J` is zero in 2D, where a bond has no polar moment and carries no
    /// twist.
    #[inline(always)]
    fn arms(&self, s: Section<R>) -> Arms<R> {
        Arms {
            per_area: R::splat(1.0) / s.area,
            bend: self.rbar / s.inertia,
            twist: R::when(
                s.polar.gt(R::zero()),
                #[inline(always)]
                || self.rbar / s.polar,
                R::zero,
            ),
        }
    }
}

impl BondGeometry {
    /// How and at what stresses a bond fails in `state`, the state its update left (which
    /// [`BondUpdate::fails`] says it cannot hold).
    fn failure<S: Space>(&self, state: &BondState<S>) -> Failure {
        let arms = self.arms(self.section::<S>());
        let sigma = -state.normal_force * arms.per_area + state.bending.norm() * arms.bend;
        let tau = state.shear_force.norm() * arms.per_area + state.twist.abs() * arms.twist;
        let mode = if self.breaks(state, &arms).0 {
            BreakMode::Tension
        } else {
            BreakMode::Shear
        };
        Failure { mode, sigma, tau }
    }

    /// The translational, shear and purely rotational stiffness the bond adds to each ball, for the critical
    /// timestep.
    pub fn stiffness<S: Space>(&self) -> Stiffness {
        let s = self.section::<S>();
        Stiffness {
            kt: self.kn * s.area + self.ks * s.area,
            ks: self.ks * s.area,
            kr: self.kn * s.inertia + self.ks * s.polar,
        }
    }
}

/// The parallel bonds of a scene: installed once, with the parameters and the seeded draws for bonds installed
/// from now on. A bonded pair's slot runs the pair's linear contact too, so the linear list leaves the pair out
/// while its slot is not [`BondStatus::Idle`]; a broken bond's slot goes on running the contact until the next
/// list build hands it over ([`Bonds::hand_over`]).
#[derive(Clone, Debug, Default)]
pub struct Bonds<S: Space> {
    pub contacts: PairContacts<BondedPair<S>, S>,
    pub geometry: Vec<BondGeometry>,
    pub status: Vec<BondStatus>,
    pub params: Option<BondParams>,
    pub rng: Option<Rng>,
}

held!([S: Space] Bonds<S> { contacts, geometry, status });

impl<S: Space> Bonds<S> {
    /// Bonds balls `i < j`; put the list in order with [`Bonds::remap`] once all are added.
    pub fn install(&mut self, (i, j): (u32, u32), radius: &[f64]) -> Result<()> {
        let (Some(params), Some(rng)) = (self.params, self.rng.as_mut()) else {
            return Err(Error::invalid(
                "bond.params",
                "set the parallel-bond parameters before installing bonds",
            ));
        };
        let (i, j) = (i as usize, j as usize);
        self.geometry
            .push(params.install(radius[i], radius[j], rng));
        self.contacts
            .push((i as u32, j as u32), BondedPair::default());
        self.status.push(BondStatus::Intact);
        Ok(())
    }

    /// Keeps the bonds `map` gives a new pair (see [`PairContacts::remap`]).
    pub(crate) fn remap(&mut self, balls: usize, map: impl Fn(u32) -> Option<u32>, sorted: bool) {
        let kept = self.contacts.remap(balls, map, sorted);
        self.geometry = kept.iter().map(|&k| self.geometry[k]).collect();
        self.status = kept.iter().map(|&k| self.status[k]).collect();
    }

    /// Takes slot `k` out of service without a break (a joint replaced the bond, or took the pair).
    pub(crate) fn retire(&mut self, k: usize) {
        self.status[k] = BondStatus::Idle;
        self.contacts.state.cur[k] = BondedPair::default();
        self.contacts.out.cur[k] = SecondOut::default();
        self.contacts.state.sync();
        self.contacts.out.sync();
    }

    pub fn is_intact(&self, k: usize) -> bool {
        self.status[k] == BondStatus::Intact
    }

    pub fn intact_count(&self) -> usize {
        self.status
            .iter()
            .filter(|&&s| s == BondStatus::Intact)
            .count()
    }

    /// The slots of bonds just installed take over their pairs' contacts from `linear`, with their history;
    /// returns the pairs `linear` keeps.
    pub(crate) fn take_contacts(
        &mut self,
        linear: &PairContacts<LinearState<S>, S>,
    ) -> Vec<(u32, u32)> {
        let c = &mut self.contacts;
        let (mut bonded, mut rest) = (Walk::over(c.len()), vec![]);
        for (l, &p) in linear.pairs.iter().enumerate() {
            match bonded.find(p, |k| c.pairs[k]) {
                Some(k) if self.status[k] != BondStatus::Idle => {
                    c.state.cur[k].contact = linear.state.cur[l]
                }
                _ => rest.push(p),
            }
        }
        c.state.sync();
        rest
    }

    /// Whether slot `k` runs the contact of its pair (the linear list leaves the pair out).
    pub fn runs_contact(&self, k: usize) -> bool {
        self.status[k] != BondStatus::Idle
    }

    /// `pairs` (sorted) without those whose contact an intact bond's slot runs, and the linear contacts of the
    /// broken bonds, sorted, which a list build hands to the linear list with their history: their slots are
    /// idle in `status` from then on (which the build keeps until its step commits). None of this without
    /// bonds, or without broken ones.
    #[allow(clippy::type_complexity)]
    pub(crate) fn hand_over(
        &self,
        pairs: Vec<(u32, u32)>,
    ) -> (
        Vec<(u32, u32)>,
        Vec<((u32, u32), LinearState<S>)>,
        Option<Vec<BondStatus>>,
    ) {
        if self.contacts.is_empty() {
            return (pairs, vec![], None);
        }
        let c = &self.contacts;
        let broken: Vec<usize> = (0..c.len())
            .filter(|&k| self.status[k] == BondStatus::Broken)
            .collect();
        let mut bonded = Walk::over(c.len());
        let kept = pairs
            .into_iter()
            .filter(|&p| {
                !bonded
                    .find(p, |k| c.pairs[k])
                    .is_some_and(|k| self.is_intact(k))
            })
            .collect();
        if broken.is_empty() {
            return (kept, vec![], None);
        }
        let handed = broken
            .iter()
            .map(|&k| (c.pairs[k], c.state.cur[k].contact))
            .collect();
        let mut status = self.status.clone();
        for k in broken {
            status[k] = BondStatus::Idle;
        }
        (kept, handed, Some(status))
    }
}

/// The pass's view of the bonded pairs: the bonds, and the pairs' linear contacts.
pub struct BondPairs<'a> {
    pub geometry: &'a [BondGeometry],
    pub status: &'a [BondStatus],
    pub contact: &'a LinearPairs,
}

/// A bond that failed in this pass, where.
pub struct BondFailure<S: Space> {
    pub failure: Failure,
    pub point: S::V,
}

/// What a bonded pair's update reports: its bond failed, or its linear contact went too deep.
pub enum BondEvent<S: Space> {
    Broke(BondFailure<S>),
    TooDeep(TooDeep),
}

impl BondPairs<'_> {
    /// The pair's linear contact and its bond, from the last step's `old`.
    #[inline(always)]
    fn run<S: Space>(
        &self,
        k: usize,
        pair: (usize, usize),
        balls: &BallView<S>,
        m: &PairMotion<S>,
        old: &BondedPair<S>,
        dt: f64,
    ) -> (BondedPair<S>, ContactOut<S>, Option<BondEvent<S>>) {
        let (contact, contact_force, deep) =
            self.contact
                .contact(pair, balls, m, old.contact.shear_force, dt);
        let deep = deep.map(BondEvent::TooDeep);
        if self.status[k] == BondStatus::Broken {
            let out = ContactOut::on_centre_line(contact_force, m.normal, m.arms);
            let state = BondedPair {
                bond: BondState::default(),
                contact,
            };
            return (state, out, deep);
        }
        let geometry = &self.geometry[k];
        let u = geometry.update(&old.bond, &m.bond_kinematics(), dt);
        let (bond, force, couple, broke) = if u.fails {
            let failure = geometry.failure(&u.state);
            let point = m.point;
            let broke = BondEvent::Broke(BondFailure { failure, point });
            (
                BondState::default(),
                S::V::zero(),
                S::A::zero(),
                Some(broke),
            )
        } else {
            (u.state, u.force, u.couple, None)
        };
        let out =
            ContactOut::on_centre_line(force + contact_force, m.normal, m.arms).coupled(couple);
        (BondedPair { bond, contact }, out, deep.or(broke))
    }

    /// The forces on ball 2 of slot `k`'s linear contact (while its balls touch) and bond (while intact) in the
    /// committed state `state`, worked out again from it (the slot's output holds only their sum).
    pub fn forces<S: Space>(
        &self,
        k: usize,
        (i, j): (usize, usize),
        balls: &BallView<S>,
        state: &BondedPair<S>,
    ) -> (Option<S::V>, Option<S::V>) {
        if self.status[k] == BondStatus::Idle {
            return (None, None);
        }
        let m = balls.pair(i, j);
        let contact = self
            .contact
            .applied((i, j), balls, &m, state.contact.shear_force);
        (contact, self.bond_force(k, &state.bond, || m.normal))
    }

    /// The force on ball 2 of slot `k`'s bond while intact, from its committed state `bond` on the line of
    /// centres whose direction `normal` gives (worked out only for an intact bond).
    pub fn bond_force<S: Space>(
        &self,
        k: usize,
        bond: &BondState<S>,
        normal: impl FnOnce() -> S::V,
    ) -> Option<S::V> {
        (self.status[k] == BondStatus::Intact)
            .then(|| normal() * bond.normal_force + bond.shear_force)
    }
}

impl<S: Space> PairModel<S> for BondPairs<'_> {
    type State = BondedPair<S>;
    type Event = BondEvent<S>;
    const DYNAMIC_STIFFNESS: bool = false;
    /// The root and the division that start every bond's update.
    type Ahead = Centres<S>;

    #[inline(always)]
    fn ahead(&self, (i, j): (u32, u32), balls: &BallView<S>) -> Centres<S> {
        balls.centres(i as usize, j as usize)
    }

    #[inline(always)]
    fn update(
        &self,
        k: usize,
        (i, j): (usize, usize),
        balls: &BallView<S>,
        centres: Centres<S>,
        old: &BondedPair<S>,
        dt: f64,
    ) -> (BondedPair<S>, ContactOut<S>, Option<BondEvent<S>>) {
        if self.status[k] == BondStatus::Idle {
            return (BondedPair::default(), ContactOut::default(), None);
        }
        let m = balls.motion(i, j, centres);
        self.run(k, (i, j), balls, &m, old, dt)
    }

    const LANES: bool = true;

    /// Both models of eight slots in lanes. A lane whose slot is idle comes out empty, as in `update`; one
    /// whose bond is broken, fails now or whose contact has gone too deep is worked out again on its own,
    /// for its events (rare, and the lanes do not run a broken bond's slot).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn update_lanes(&self, x: Lanes<S, BondedPair<S>>) -> (SecondOut<S::Wide>, u8) {
        let rows: [usize; LANES] = std::array::from_fn(|l| l);
        let (i, j) = (x.balls_of(false), x.balls_of(true));
        let (b1, b2) = (
            x.balls.balls_in_lanes(i, x.valid),
            x.balls.balls_in_lanes(j, x.valid),
        );
        let old: BondedPair<S::Wide> = load_rows(x.cur, rows, x.valid);
        let geometry: BondGeometry<F64x8> = load_rows(&self.geometry[x.first..], rows, x.valid);
        let status = |of: BondStatus| {
            (0..x.pairs.len()).fold(0u8, |m, l| {
                m | u8::from(self.status[x.first + l] == of) << l
            })
        };
        let (broken, idle) = (status(BondStatus::Broken), status(BondStatus::Idle));

        let dt = F64x8::splat(x.dt);
        let m = PairMotion::between(&b1, &b2, Centres::between(b1.position, b2.position));
        // Only the dashpots ask for it.
        let mass = || {
            let mass = |at| load_rows(x.balls.mass, at, x.valid);
            EffectiveMass::between(mass(i), mass(j))
        };
        let (contact, contact_force, deep) = self.contact.contact_law::<S::Wide>(
            (b1.radius, b2.radius),
            mass,
            &m,
            old.contact.shear_force,
            dt,
        );
        let u = geometry.update(&old.bond, &m.bond_kinematics(), dt);
        let out =
            ContactOut::on_centre_line(u.force + contact_force, m.normal, m.arms).coupled(u.couple);
        let state = BondedPair {
            bond: u.state,
            contact,
        };
        let (state, out) = F64x8::when(
            idle,
            Default::default,
            #[inline(always)]
            || (state, out),
        );
        store_rows(x.state, 0, x.valid, state);
        store_rows(x.out, 0, x.valid, out.second());
        let share = SecondOut {
            force: out.force,
            moment: out.moment1,
        };
        (share, x.valid & !idle & (broken | u.fails | deep))
    }

    /// The linear contact's stiffness while the slot runs it (as the linear list counts every listed pair,
    /// touching or not), and the bond's while intact.
    fn stiffness(
        &self,
        k: usize,
        pair: (usize, usize),
        balls: &BallView<S>,
        _state: &BondedPair<S>,
    ) -> Stiffness {
        match self.status[k] {
            BondStatus::Idle => Stiffness::default(),
            BondStatus::Broken => self.contact.pair_stiffness(pair, balls),
            BondStatus::Intact => {
                let (c, b) = (
                    self.contact.pair_stiffness(pair, balls),
                    self.geometry[k].stiffness::<S>(),
                );
                Stiffness {
                    kt: c.kt + b.kt,
                    ks: c.ks + b.ks,
                    kr: c.kr + b.kr,
                }
            }
        }
    }
}

use crate::checkpoint::{persist, persist_tag};

persist!([] Strength { mean, std });
persist!([] BondParams {
    modulus, stiffness_ratio, radius_multiplier, tensile, cohesion, friction_angle
});
persist!([] BondGeometry { rbar, kn, ks, tensile, cohesion, tan_friction });
persist!([S: Space] BondState<S> { normal_force, shear_force, twist, bending });
persist!([S: Space] BondedPair<S> { bond, contact });
persist_tag!(BreakMode { Tension = 0, Shear = 1 });
persist_tag!(BondStatus { Intact = 0, Broken = 1, Idle = 2 });
persist!([S: Space] Bonds<S> { contacts, geometry, status, params, rng });
