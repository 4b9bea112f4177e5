//! The linear parallel bond (Potyondy & Cundall 2004): an elastic beam of radius `Rbar = lambda min(R1, R2)`
//! glued between two balls, in parallel with their linear contact. It carries force and moment, and breaks in
//! tension when `sigma = -F_n/A + |M_b| Rbar / I >= sigma_c`, or in shear when
//! `tau = |F_s|/A + |M_t| Rbar / J >= c + (F_n / A) tan(phi)`.

use super::{
    BallView, Centres, ContactOut, ContactState, PairContacts, PairModel, SecondOut, Stiffness,
};
use crate::error::{non_negative, positive, Error, Result};
use crate::memory::held;
use crate::rng::Rng;
use crate::space::{project_shear, Section, Space, Vector};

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
pub struct BondGeometry {
    pub rbar: f64,
    pub kn: f64,
    pub ks: f64,
    pub tensile: f64,
    pub cohesion: f64,
    pub tan_friction: f64,
}

/// The bond's force and moment, carried from step to step in its contact plane, which turns with the line of
/// centres.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondState<S: Space> {
    /// Normal force, compression positive.
    pub normal_force: f64,
    pub shear_force: S::V,
    /// Twisting moment about the normal (always zero in 2D).
    pub twist: f64,
    pub bending: S::A,
}

impl<S: Space> ContactState for BondState<S> {
    fn relaxed(self) -> Self {
        BondState::default()
    }
}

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
pub struct BondKinematics<S: Space> {
    pub normal: S::V,
    pub relative_velocity: S::V,
    pub relative_spin: S::A,
    pub mean_spin: S::A,
}

/// Result of one update: force on ball 2, pure couple on ball 2 (ball 1 gets the negatives), and a failure.
pub struct BondUpdate<S: Space> {
    pub state: BondState<S>,
    pub force: S::V,
    pub couple: S::A,
    pub failure: Option<Failure>,
}

impl BondGeometry {
    /// One incremental update (P&C 2004 eq. 10-12), then the strength check.
    #[inline(always)]
    pub fn update<S: Space>(
        &self,
        old: &BondState<S>,
        k: &BondKinematics<S>,
        dt: f64,
    ) -> BondUpdate<S> {
        let n = k.normal;
        let s = self.section::<S>();
        // Reciprocals of the section, taken while the pair's motion is still being worked out, so that the
        // strength check that ends each bond's chain of dependent operations multiplies instead of dividing.
        let (per_area, bend_arm, twist_arm) =
            (1.0 / s.area, self.rbar / s.inertia, self.twist_arm(s));
        // The carried loads turn with the bond's frame: projected into its new plane, which turns them with the
        // normal to first order in the step's turn (as a linear contact's shear force), and turned by the
        // balls' mean spin about the normal.
        let spin_dt = k.mean_spin * dt;
        let shear_old = project_shear::<S>(old.shear_force, n, spin_dt);
        let bending_old = S::project_angular(old.bending, n, spin_dt);

        let dn = k.relative_velocity.dot(n) * dt;
        let ds = (k.relative_velocity - n * k.relative_velocity.dot(n)) * dt;
        let dtheta = k.relative_spin * dt;
        let dtheta_twist = S::twist_scalar(dtheta, n);
        let dtheta_bend = dtheta - S::about_axis(dtheta_twist, n);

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

        // `sigma >= tensile` and `tau >= cohesion + F_n / A tan(phi)` on squared lengths, so a bond in service
        // takes no root; the stresses themselves are worked out only for a bond that fails.
        let tension_left = self.tensile + normal_force * per_area;
        let bent = bending.norm2() * (bend_arm * bend_arm);
        let shear_left =
            self.cohesion + normal_force * (per_area * self.tan_friction) - twist.abs() * twist_arm;
        let sheared = shear_force.norm2() * (per_area * per_area);
        let tension = tension_left <= 0.0 || bent >= tension_left * tension_left;
        if tension || shear_left <= 0.0 || sheared >= shear_left * shear_left {
            let sigma = -normal_force * per_area + bending.norm() * bend_arm;
            let tau = shear_force.norm() * per_area + twist.abs() * twist_arm;
            let mode = if tension {
                BreakMode::Tension
            } else {
                BreakMode::Shear
            };
            return BondUpdate {
                state: BondState::default(),
                force: S::V::zero(),
                couple: S::A::zero(),
                failure: Some(Failure { mode, sigma, tau }),
            };
        }
        BondUpdate {
            state,
            force: n * normal_force + shear_force,
            couple: S::about_axis(twist, n) + bending,
            failure: None,
        }
    }

    #[inline(always)]
    pub fn section<S: Space>(&self) -> Section {
        S::bond_section(self.rbar)
    }

    /// `Rbar / J`, zero in 2D, where a bond has no polar moment and carries no twist.
    #[inline(always)]
    fn twist_arm(&self, s: Section) -> f64 {
        if s.polar > 0.0 {
            self.rbar / s.polar
        } else {
            0.0
        }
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

/// The parallel bonds of a scene: installed once, kept while intact (a broken bond's slot stays, idle, so bond
/// indices do not move), with the parameters and the seeded draws for bonds installed from now on.
#[derive(Clone, Debug, Default)]
pub struct Bonds<S: Space> {
    pub contacts: PairContacts<BondState<S>, S>,
    pub geometry: Vec<BondGeometry>,
    pub intact: Vec<bool>,
    pub params: Option<BondParams>,
    pub rng: Option<Rng>,
}

held!([S: Space] Bonds<S> { contacts, geometry, intact });

impl<S: Space> Bonds<S> {
    /// Bonds balls `i < j`; call [`PairContacts::index`] on the contacts once all are added.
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
            .push((i as u32, j as u32), BondState::default());
        self.intact.push(true);
        Ok(())
    }

    /// Keeps the bonds `map` gives a new pair (see [`PairContacts::remap`]).
    pub(crate) fn remap(&mut self, balls: usize, map: impl Fn(u32) -> Option<u32>, sorted: bool) {
        let kept = self.contacts.remap(balls, map, sorted);
        self.geometry = kept.iter().map(|&k| self.geometry[k]).collect();
        self.intact = kept.iter().map(|&k| self.intact[k]).collect();
    }

    /// Takes bond `k` out of service without a break (a joint replaced it).
    pub(crate) fn retire(&mut self, k: usize) {
        self.intact[k] = false;
        self.contacts.state.cur[k] = BondState::default();
        self.contacts.out.cur[k] = SecondOut::default();
        self.contacts.state.sync();
        self.contacts.out.sync();
    }

    pub fn intact_count(&self) -> usize {
        self.intact.iter().filter(|&&ok| ok).count()
    }
}

/// The pass's view of the bonds.
pub struct BondPairs<'a> {
    pub geometry: &'a [BondGeometry],
    pub intact: &'a [bool],
}

/// A bond that failed in this pass, where.
pub struct BondFailure<S: Space> {
    pub failure: Failure,
    pub point: S::V,
}

impl<S: Space> PairModel<S> for BondPairs<'_> {
    type State = BondState<S>;
    type Event = BondFailure<S>;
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
        old: &BondState<S>,
        dt: f64,
    ) -> (BondState<S>, ContactOut<S>, Option<BondFailure<S>>) {
        if !self.intact[k] {
            return (BondState::default(), ContactOut::default(), None);
        }
        let m = balls.motion(i, j, centres);
        let kin = BondKinematics {
            normal: m.normal,
            relative_velocity: m.relative_velocity,
            relative_spin: m.relative_spin,
            mean_spin: m.mean_spin,
        };
        let g = &self.geometry[k];
        let u = g.update(old, &kin, dt);
        let out = ContactOut::on_centre_line(u.force, m.normal, m.arms).coupled(u.couple);
        let event = u.failure.map(|failure| BondFailure {
            failure,
            point: m.point,
        });
        (u.state, out, event)
    }

    fn stiffness(
        &self,
        k: usize,
        _pair: (usize, usize),
        _balls: &BallView<S>,
        _state: &BondState<S>,
    ) -> Stiffness {
        if !self.intact[k] {
            return Stiffness::default();
        }
        self.geometry[k].stiffness::<S>()
    }
}

use crate::checkpoint::{persist, persist_tag};

persist!([] Strength { mean, std });
persist!([] BondParams {
    modulus, stiffness_ratio, radius_multiplier, tensile, cohesion, friction_angle
});
persist!([] BondGeometry { rbar, kn, ks, tensile, cohesion, tan_friction });
persist!([S: Space] BondState<S> { normal_force, shear_force, twist, bending });
persist_tag!(BreakMode { Tension = 0, Shear = 1 });
persist!([S: Space] Bonds<S> { contacts, geometry, intact, params, rng });
