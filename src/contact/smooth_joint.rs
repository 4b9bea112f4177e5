//! The smooth joint (PFC's "smoothjoint", Mas Ivars et al. 2011) and the modified smooth joint of Mehranpour &
//! Kulatilake (2017, eq. 3; MSJCM). A smooth joint acts between two balls on opposite sides of a joint plane
//! and works in the joint's fixed frame, not along the line between the centres: the balls slide past each
//! other along the joint instead of riding over one another. Normal stiffness per unit area
//! `k_n^J = max(k_n_min^J, B^J sigma_n^J)`; `B^J = 0` is the SJCM's constant stiffness.
//!
//! The normal law `d sigma / d u = max(k_min, B sigma)` has the exact solution (physics.md)
//! `sigma = k_min u` for `u <= 1/B` and `sigma = (k_min / B) exp(B u - 1)` beyond, so the exact update reads the
//! stress off the closure `u` and has no timestep error. The forward update `sigma += k(sigma) du` with the
//! stiffness of the step's start is kept ([`ClosureUpdate::Forward`]) to show the error it makes.

use super::parallel_bond::{BondFailure, BreakMode, Failure, Strength};
use super::{BallView, ContactOut, ContactState, PairModel, Stiffness};
use crate::error::{non_negative, positive, Error, Result};
use crate::rng::Rng;
use crate::space::{Space, Vector};

/// How the normal stress follows the closure from one step to the next.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
#[repr(C)]
pub enum ClosureUpdate {
    /// The closed-form solution of the MSJCM law: no timestep error.
    #[default]
    Exact = 0,
    /// `sigma += max(k_min, B sigma) du` with the stress at the step's start (PFC-like).
    Forward = 1,
}

/// Strengths of a bonded joint (tension, then Coulomb shear); once broken it behaves as unbonded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointBond {
    pub tensile: Strength,
    pub cohesion: Strength,
    /// Friction angle of the bond's shear strength [rad].
    pub friction_angle: f64,
    /// Seed of the per-contact strength draws.
    pub seed: u64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointParams {
    /// Normal stiffness per unit area k_n^J, the minimum of the MSJCM [Pa/m].
    pub normal_stiffness: f64,
    /// B^J of the MSJCM [1/m]; 0 gives the SJCM's constant normal stiffness.
    pub closure_rate: f64,
    /// Shear stiffness per unit area k_s^J [Pa/m].
    pub shear_stiffness: f64,
    /// Friction coefficient mu^J.
    pub friction: f64,
    /// Dilation angle psi [rad].
    pub dilation: f64,
    /// Radius multiplier lambda: the joint's area is that of a disk (3D) or strip (2D) of `lambda min(R1, R2)`.
    pub radius_multiplier: f64,
    pub bond: Option<JointBond>,
    pub update: ClosureUpdate,
}

impl JointParams {
    /// An unbonded MSJCM joint without dilation.
    pub fn new(
        normal_stiffness: f64,
        closure_rate: f64,
        shear_stiffness: f64,
        friction: f64,
    ) -> Self {
        JointParams {
            normal_stiffness,
            closure_rate,
            shear_stiffness,
            friction,
            dilation: 0.0,
            radius_multiplier: 1.0,
            bond: None,
            update: ClosureUpdate::Exact,
        }
    }

    pub fn validate(&self, field: &str) -> Result<()> {
        positive(&format!("{field}.kn_min"), self.normal_stiffness)?;
        non_negative(&format!("{field}.B"), self.closure_rate)?;
        positive(&format!("{field}.ks"), self.shear_stiffness)?;
        non_negative(&format!("{field}.mu"), self.friction)?;
        let psi = non_negative(&format!("{field}.dilation"), self.dilation)?;
        if psi >= std::f64::consts::FRAC_PI_2 {
            return Err(Error::invalid(
                format!("{field}.dilation"),
                "must be below 90 degrees (it is in radians)",
            ));
        }
        positive(&format!("{field}.lambda"), self.radius_multiplier)?;
        if let Some(b) = &self.bond {
            b.tensile.validate(&format!("{field}.bond.tensile"))?;
            b.cohesion.validate(&format!("{field}.bond.cohesion"))?;
            let phi = non_negative(&format!("{field}.bond.friction_angle"), b.friction_angle)?;
            if phi >= std::f64::consts::FRAC_PI_2 {
                return Err(Error::invalid(
                    format!("{field}.bond.friction_angle"),
                    "must be below 90 degrees (it is in radians)",
                ));
            }
        }
        Ok(())
    }

    /// The stress at closure `u` by the exact law (tension, `u < 0`, on the minimum stiffness).
    #[inline(always)]
    pub fn stress(&self, u: f64) -> f64 {
        closure_stress(u, self.normal_stiffness, self.closure_rate)
    }

    /// The contact area between balls of radii `r1` and `r2`.
    #[inline(always)]
    pub fn area<S: Space>(&self, r1: f64, r2: f64) -> f64 {
        S::bond_section(self.radius_multiplier * r1.min(r2)).area
    }

    /// Tangent normal stiffness per unit area at stress `sigma`.
    #[inline(always)]
    pub fn tangent(&self, sigma: f64) -> f64 {
        self.normal_stiffness.max(self.closure_rate * sigma)
    }
}

/// The exact MSJCM law `sigma(u)`: linear up to `u = 1/B`, exponential beyond, slope continuous at `1/B`.
#[inline(always)]
pub fn closure_stress(u: f64, k_min: f64, b: f64) -> f64 {
    if b * u <= 1.0 {
        k_min * u
    } else {
        k_min / b * (b * u - 1.0).exp()
    }
}

/// The inverse of [`closure_stress`]: the closure that carries `sigma`.
pub fn stress_closure(sigma: f64, k_min: f64, b: f64) -> f64 {
    if b * sigma <= k_min {
        sigma / k_min
    } else {
        (1.0 + (b * sigma / k_min).ln()) / b
    }
}

/// A smooth joint's history. Its normal is the joint's, oriented from side 1 to side 2, and stays fixed in
/// space. The closure `u` is how far the two sides of the joint have approached along that normal since the
/// joint was installed (dilation included): a contact present at installation starts at 0, one that forms
/// later starts, when its balls first touch, at the approach of its two balls since installation, and with
/// the shear force of their slip since installation within the friction limit (so a pair that meets while the
/// sides slide carries the joint's stress and slides with it, and sliding does not compact the joint). A
/// contact carries load while its balls touch (or while bonded).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SmoothJointState<S: Space> {
    pub normal: S::V,
    pub shear_force: S::V,
    /// Compression positive.
    pub normal_force: f64,
    pub closure: f64,
    /// Centre-line gap of the last step (infinite before the first).
    pub gap: f64,
    /// Drawn strengths of a bonded joint [Pa].
    pub tensile: f64,
    pub cohesion: f64,
    pub joint: u32,
    /// The closure is known: from installation, or from the first touch.
    pub engaged: bool,
    pub bonded: bool,
}

impl<S: Space> SmoothJointState<S> {
    /// A contact of joint `joint`: `engaged` for one present at installation (closure 0 then), not for one
    /// that forms later.
    pub fn new(joint: u32, normal: S::V, engaged: bool) -> Self {
        SmoothJointState {
            normal,
            gap: f64::INFINITY,
            joint,
            engaged,
            ..Default::default()
        }
    }

    /// Glues the contact with strengths drawn from `bond`.
    pub fn bonded(self, bond: &JointBond, rng: &mut Rng) -> Self {
        SmoothJointState {
            bonded: true,
            engaged: true,
            tensile: bond.tensile.draw(rng),
            cohesion: bond.cohesion.draw(rng),
            ..self
        }
    }
}

impl<S: Space> ContactState for SmoothJointState<S> {
    fn relaxed(self) -> Self {
        SmoothJointState {
            shear_force: S::V::zero(),
            ..self
        }
    }
}

impl<S: Space> super::Sided for SmoothJointState<S> {
    fn swapped(self) -> Self {
        SmoothJointState {
            normal: -self.normal,
            shear_force: -self.shear_force,
            ..self
        }
    }
}

/// The pass's view of the joints, by joint index: parameters and each ball's position at installation (NaN
/// for a ball added since), from which a new contact's closure and slip follow.
pub struct JointPairs<'a, S: Space> {
    pub params: &'a [JointParams],
    pub rest_positions: &'a [Vec<S::V>],
    /// By joint, the most closure a contact may start or touch again at (see [`entry_closures`]).
    pub entry_closures: &'a [f64],
}

/// A contact that starts (or touches again) carries at most this many times its joint's mean contact stress
/// (its closure at most that stress's plus its own closing in the step). The approach since installation it
/// starts from is the joint's closure only for balls that moved with their block; a ball that came loose (broken bonds at the box's edges) has none, and under the MSJCM's exponential
/// law a few tenths of a millimetre of it is a stress of 1e10 Pa, whose energy flung balls apart at a km/s
/// (the 3D shear box of the Table 1 calibration blew up so). `e^2` keeps a contact from starting more than two
/// e-folds of the law above the mean, far above where the force chains of a packing end.
pub const ENTRY_STRESS_FACTOR: f64 = std::f64::consts::E * std::f64::consts::E;

/// The entry closures of [`JointPairs`], by joint, from the mean stress of each joint's touching contacts:
/// the closure of [`ENTRY_STRESS_FACTOR`] times that mean (0 while no contact touches). `sums` is scratch.
pub fn entry_closures<S: Space>(
    params: &[JointParams],
    contacts: (&[(u32, u32)], &[SmoothJointState<S>]),
    radius: &[f64],
    sums: &mut Vec<(f64, u32)>,
    out: &mut [f64],
) {
    sums.clear();
    sums.resize(params.len(), (0.0, 0));
    for (&(i, j), c) in contacts.0.iter().zip(contacts.1) {
        if c.normal_force > 0.0 {
            let p = &params[c.joint as usize];
            let sum = &mut sums[c.joint as usize];
            sum.0 += c.normal_force / p.area::<S>(radius[i as usize], radius[j as usize]);
            sum.1 += 1;
        }
    }
    for ((p, &(sum, n)), closure) in params.iter().zip(sums.iter()).zip(out) {
        let mean = sum / f64::from(n.max(1));
        *closure = stress_closure(
            ENTRY_STRESS_FACTOR * mean,
            p.normal_stiffness,
            p.closure_rate,
        );
    }
}

impl<S: Space> JointPairs<'_, S> {
    /// How far balls `i` and `j` have approached along the oriented normal `n` since installation, and how far
    /// `j` has slid past `i` along the joint; nothing for a ball added since.
    fn since_installation(
        &self,
        joint: usize,
        (i, j): (usize, usize),
        n: S::V,
        balls: &BallView<S>,
    ) -> (f64, S::V) {
        let rest = &self.rest_positions[joint];
        let then = match (rest.get(i), rest.get(j)) {
            (Some(&xi), Some(&xj)) => xj - xi,
            _ => return (0.0, S::V::zero()),
        };
        let moved = balls.position[j] - balls.position[i] - then;
        let u = -moved.dot(n);
        if u.is_finite() {
            (u, moved + n * u)
        } else {
            (0.0, S::V::zero())
        }
    }
}

pub enum JointEvent<S: Space> {
    Broke(BondFailure<S>),
    /// The closure is so large that the exponential law overflows.
    Overflow {
        closure: f64,
    },
}

/// One step of the normal law: the new closure and stress from the old ones and the closing increment.
#[inline(always)]
fn normal_step(p: &JointParams, bonded: bool, u0: f64, sigma0: f64, du: f64) -> (f64, f64) {
    let u = u0 + du;
    let sigma = match p.update {
        ClosureUpdate::Exact => p.stress(u),
        // Unbonded, only the closing beyond contact (u > 0) loads the joint.
        ClosureUpdate::Forward if bonded => sigma0 + p.tangent(sigma0) * du,
        ClosureUpdate::Forward => sigma0 + p.tangent(sigma0) * (u.max(0.0) - u0.max(0.0)),
    };
    match (bonded, u <= 0.0) {
        (true, _) => (u, sigma),
        (false, true) => (u, 0.0),
        // The forward update can undershoot zero while still closed; an unbonded joint pulls nothing.
        (false, false) => (u, sigma.max(0.0)),
    }
}

impl<S: Space> PairModel<S> for JointPairs<'_, S> {
    type State = SmoothJointState<S>;
    type Event = JointEvent<S>;
    const DYNAMIC_STIFFNESS: bool = true;
    // A scene's joint contacts are few beside its bonds and linear contacts.
    type Ahead = ();

    fn ahead(&self, _pair: (u32, u32), _balls: &BallView<S>) {}

    #[inline(always)]
    fn update(
        &self,
        _k: usize,
        (i, j): (usize, usize),
        balls: &BallView<S>,
        _ahead: (),
        old: &SmoothJointState<S>,
        dt: f64,
    ) -> (SmoothJointState<S>, ContactOut<S>, Option<JointEvent<S>>) {
        let p = &self.params[old.joint as usize];
        let (ri, rj) = (balls.radius[i], balls.radius[j]);
        let area = p.area::<S>(ri, rj);
        let d = balls.position[j] - balls.position[i];
        let dist = d.norm();
        let gap = dist - ri - rj;
        let along = if dist > 0.0 {
            d * (1.0 / dist)
        } else {
            old.normal
        };
        let point = balls.position[i] + along * (ri + 0.5 * gap);
        let n = old.normal;
        let (xi, xj) = (balls.position[i], balls.position[j]);
        let idle = |_: SmoothJointState<S>| ContactOut::default();
        // Centre motion only: the joint is the interface between two blocks, and a ball spinning about its
        // centre does not move it (physics.md; as YADE's JCFpm).
        let rel = (balls.velocity[j] - balls.velocity[i]) * dt;
        let du_n = -rel.dot(n);
        let du_s = rel - n * rel.dot(n);
        let touching = gap < 0.0 || old.bonded;
        if !touching {
            // Apart, the contact carries nothing but keeps its shear force: balls at the edge of touching
            // flicker in and out, and losing the shear at each flicker would lower the joint's friction.
            let state = SmoothJointState {
                gap,
                closure: old.closure + du_n * f64::from(u8::from(old.engaged)),
                normal_force: 0.0,
                ..*old
            };
            return (state, idle(state), None);
        }
        if !old.engaged || old.gap >= 0.0 {
            // The balls (re)start touching: the stress is the law's at the closure. A new contact takes up the
            // joint's state where it forms, as an interface rather than a fresh pair would: the shear of the
            // slip since installation, within the friction limit (starting at none, a contact that forms while
            // the joint slides sticks until it has slid mu sigma / k_s itself, longer than contacts live at a
            // few MPa, and the joint's friction angle came out below atan(mu^J)); one that touches again takes
            // up its kept shear force.
            let (u, kept) = if old.engaged {
                (old.closure + du_n, old.shear_force)
            } else {
                let (u, slip) = self.since_installation(old.joint as usize, (i, j), n, balls);
                (u, slip * -(p.shear_stiffness * area))
            };
            let u = u.min(self.entry_closures[old.joint as usize] + du_n.max(0.0));
            let sigma = if u > 0.0 { p.stress(u) } else { 0.0 };
            if !sigma.is_finite() {
                return (*old, idle(*old), Some(JointEvent::Overflow { closure: u }));
            }
            let (limit, magnitude) = (p.friction * sigma * area, kept.norm());
            let shear = if magnitude > limit {
                kept * (limit / magnitude)
            } else {
                kept
            };
            let state = SmoothJointState {
                gap,
                closure: u,
                normal_force: sigma * area,
                shear_force: shear,
                engaged: true,
                ..*old
            };
            let out = ContactOut::at(n * state.normal_force + shear, point, xi, xj);
            return (state, out, None);
        }
        let sigma0 = old.normal_force / area;
        let (mut u, mut sigma) = normal_step(p, old.bonded, old.closure, sigma0, du_n);
        if !sigma.is_finite() {
            return (*old, idle(*old), Some(JointEvent::Overflow { closure: u }));
        }
        let ks_area = p.shear_stiffness * area;
        let mut shear = old.shear_force - du_s * ks_area;
        let mut state = SmoothJointState { gap, ..*old };
        let mut event = None;
        if old.bonded {
            let tau = shear.norm() / area;
            let tan_phi = p.bond.map_or(0.0, |b| b.friction_angle.tan());
            let mode = if -sigma >= old.tensile {
                Some(BreakMode::Tension)
            } else if tau >= old.cohesion + sigma * tan_phi {
                Some(BreakMode::Shear)
            } else {
                None
            };
            if let Some(mode) = mode {
                let failure = Failure {
                    mode,
                    sigma: -sigma,
                    tau,
                };
                event = Some(JointEvent::Broke(BondFailure { failure, point }));
                state.bonded = false;
                if u <= 0.0 {
                    sigma = 0.0;
                }
            }
        }
        if !state.bonded {
            if u <= 0.0 {
                shear = S::V::zero();
            } else {
                let limit = p.friction * sigma * area;
                let trial = shear.norm();
                if trial > limit {
                    shear = shear * (limit / trial);
                    // Sliding up the joint's asperities: the slip adds closure tan(psi) per unit of slip.
                    let dilation = p.dilation.tan() * (trial - limit) / ks_area;
                    (u, sigma) = normal_step(p, false, u, sigma, dilation);
                }
            }
        }
        state.closure = u;
        state.normal_force = sigma * area;
        state.shear_force = shear;
        let out = ContactOut::at(n * state.normal_force + shear, point, xi, xj);
        (state, out, event)
    }

    /// The tangent normal stiffness at the contact's stress plus the shear stiffness, times the area.
    fn stiffness(
        &self,
        _k: usize,
        (i, j): (usize, usize),
        balls: &BallView<S>,
        state: &SmoothJointState<S>,
    ) -> Stiffness {
        let p = &self.params[state.joint as usize];
        let area = p.area::<S>(balls.radius[i], balls.radius[j]);
        let sigma = state.normal_force / area;
        Stiffness {
            kt: (p.tangent(sigma.max(0.0)) + p.shear_stiffness) * area,
            ..Stiffness::default()
        }
    }
}

use crate::checkpoint::{persist, persist_tag};

persist_tag!(ClosureUpdate { Exact = 0, Forward = 1 });
persist!([] JointBond { tensile, cohesion, friction_angle, seed });
persist!([] JointParams {
    normal_stiffness, closure_rate, shear_stiffness, friction, dilation, radius_multiplier, bond, update
});
persist!([S: Space] SmoothJointState<S> {
    normal, shear_force, normal_force, closure, gap, tensile, cohesion, joint, engaged, bonded
});

#[cfg(test)]
mod tests {
    use super::*;

    const K: f64 = 4.0e9;
    const B: f64 = 31.0e3;

    #[test]
    fn exact_law_is_linear_then_exponential_with_a_continuous_slope() {
        let u1 = 1.0 / B;
        assert_eq!(closure_stress(0.5 * u1, K, B), 0.5 * K * u1);
        let below = closure_stress(u1 * (1.0 - 1e-9), K, B);
        let above = closure_stress(u1 * (1.0 + 1e-9), K, B);
        assert!((above - below) / (2e-9 * u1) / K - 1.0 < 1e-5);
        // Beyond 1/B the law solves d sigma / du = B sigma.
        let (u, h) = (3.0 * u1, 1e-9);
        let slope = (closure_stress(u + h, K, B) - closure_stress(u - h, K, B)) / (2.0 * h);
        assert!((slope / (B * closure_stress(u, K, B)) - 1.0).abs() < 1e-6);
        assert_eq!(closure_stress(1e-6, K, 0.0), K * 1e-6);
    }

    #[test]
    fn closure_inverts_the_stress() {
        for sigma in [1e3, 1e5, K / B, 1e6, 5e7] {
            let u = stress_closure(sigma, K, B);
            assert!((closure_stress(u, K, B) / sigma - 1.0).abs() < 1e-12);
        }
    }
}
