//! The critical timestep from the current contact stiffnesses (PFC's estimate): a ball of mass `m` held by
//! springs of summed stiffness `K` is stable for `dt < sqrt(m / K)` (half the exact limit `2 sqrt(m/K)` of a
//! single spring, leaving room for contacts acting together); the rotational analogue uses `I` and the
//! rotational stiffness. Dashpots shrink it further (`World::dashpot_factor`): a damped step is stable only
//! while `w dt < 2 (sqrt(1 + zeta^2) - zeta)`.
//!
//! Density scaling (quasi-static tests only, physics.md) gives each ball whose own critical timestep is below
//! a target the inertia, mass and moment of inertia alike, that makes it the target: the timestep is then set
//! by the target, not by the lightest, most-connected ball. Each ball's factor follows its stiffness, so it is
//! worked out whenever the stiffness sums are.
//!
//! `K` sums the stiffness of every pair in the neighbour list, touching or only within the Verlet skin, and of
//! every bonded pair whose bond's slot runs its contact, even when stretched past the skin: a contact that
//! closes during the next step is then already paid for, which the explicit scheme needs since the step is
//! fixed before the contact exists. The estimate is conservative by the share of open pairs.

use crate::ball::Fixity;

#[inline(always)]
pub fn ball_critical_dt(mass: f64, inertia: f64, kt: f64, kr: f64, fixity: Fixity) -> f64 {
    let translational = if fixity.translation || kt <= 0.0 {
        f64::INFINITY
    } else {
        (mass / kt).sqrt()
    };
    let rotational = if fixity.rotation || kr <= 0.0 {
        f64::INFINITY
    } else {
        (inertia / kr).sqrt()
    };
    translational.min(rotational)
}

/// The smaller of two `(dt, ball)` candidates, ties to the lower index, so the limiting ball does not depend on
/// how a parallel reduction was split.
#[inline(always)]
pub fn min_dt(a: (f64, usize), b: (f64, usize)) -> (f64, usize) {
    if a.0 < b.0 || (a.0 == b.0 && a.1 < b.1) {
        a
    } else {
        b
    }
}

/// The factor a ball's inertia is multiplied by so that its critical timestep `dt` reaches `target` (1 where it
/// already does, or where nothing holds the ball).
#[inline(always)]
pub fn inertia_scale(dt: f64, target: f64) -> f64 {
    if dt >= target {
        1.0
    } else {
        (target / dt).powi(2)
    }
}
