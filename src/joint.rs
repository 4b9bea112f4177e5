//! Joints in a specimen and the rules that decide which contacts are smooth joints (physics.md, "Joints").
//! A joint is a plane, or a bounded patch of one (a disk in 3D, a segment in 2D), with its own smooth-joint
//! parameters. Two rules:
//! - `Regular` (PFC's): a contact is a smooth joint when the segment between the two centres crosses the joint,
//!   at installation and for every new contact during the run. Once the two sides have slid past each other,
//!   balls of one side can reach across the plane and form ordinary contacts: the joint interlocks.
//! - `Jsc` (Joint Sides Checking, Mehranpour & Kulatilake 2017 section 4): at installation every ball is marked
//!   by its side of each joint; afterwards every new contact between balls marked on opposite sides of a joint
//!   is a smooth joint with that joint's frame, wherever the centres are. The marks, not the plane, decide.
//!
//! Only new pairs go through a rule (as Rapier's `filter_contact_pair` hook): pairs already listed keep their
//! model, and a scene without joints never calls it.

use crate::contact::smooth_joint::{JointParams, SmoothJointState};
use crate::contact::PairContacts;
use crate::error::{finite, finite_vector, positive, Error, Result};
use crate::memory::{nested_held, Held};
use crate::rng::Rng;
use crate::space::{Space, Vector};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
#[repr(C)]
pub enum JointRule {
    /// The centre line crosses the joint (PFC).
    #[default]
    Regular = 0,
    /// Joint Sides Checking: the balls' side marks from installation.
    Jsc = 1,
}

/// A joint plane or patch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joint<S: Space> {
    pub point: S::V,
    /// Unit normal; "up" is the side it points into.
    pub normal: S::V,
    /// Radius of the patch around `point` (a disk in 3D, the half-length of a segment in 2D); `None` is a
    /// persistent plane.
    pub extent: Option<f64>,
    pub params: JointParams,
}

impl<S: Space> Joint<S> {
    pub fn new(
        point: S::V,
        normal: S::V,
        extent: Option<f64>,
        params: JointParams,
    ) -> Result<Self> {
        finite_vector("joint.point", point)?;
        finite_vector("joint.normal", normal)?;
        let len = normal.norm();
        if len < 1e-12 {
            return Err(Error::invalid("joint.normal", "the normal has zero length"));
        }
        if let Some(e) = extent {
            positive("joint.extent", e)?;
        }
        params.validate("joint")?;
        Ok(Joint {
            point,
            normal: normal * (1.0 / len),
            extent,
            params,
        })
    }

    /// A joint through `point` from its orientation as geologists give it [rad]: in 3D dip in [0, 90 deg] and
    /// dip direction in [0, 360 deg) clockwise from north (+y), z up, so the upward normal is
    /// `(sin dip sin dd, sin dip cos dd, cos dip)`; in 2D dip in [-90, 90 deg] with the normal
    /// `(sin dip, cos dip)` (the dip direction is ignored).
    pub fn from_dip(
        point: S::V,
        dip: f64,
        dip_direction: f64,
        extent: Option<f64>,
        params: JointParams,
    ) -> Result<Self> {
        use std::f64::consts::{FRAC_PI_2, TAU};
        let dip = finite("joint.dip", dip)?;
        let dd = finite("joint.dip_direction", dip_direction)?;
        let normal = if S::DIM == 2 {
            if !(-FRAC_PI_2..=FRAC_PI_2).contains(&dip) {
                return Err(Error::invalid(
                    "joint.dip",
                    format!("{} deg is outside [-90, 90] deg", dip.to_degrees()),
                ));
            }
            S::V::from_fn(|k| [dip.sin(), dip.cos()][k])
        } else {
            if !(0.0..=FRAC_PI_2).contains(&dip) {
                return Err(Error::invalid(
                    "joint.dip",
                    format!("{} deg is outside [0, 90] deg", dip.to_degrees()),
                ));
            }
            if !(0.0..TAU).contains(&dd) {
                return Err(Error::invalid(
                    "joint.dip_direction",
                    format!("{} deg is outside [0, 360) deg", dd.to_degrees()),
                ));
            }
            S::V::from_fn(|k| [dip.sin() * dd.sin(), dip.sin() * dd.cos(), dip.cos()][k])
        };
        Joint::new(point, normal, extent, params)
    }

    /// Signed distance from the plane, positive on the up side.
    #[inline(always)]
    fn height(&self, x: S::V) -> f64 {
        (x - self.point).dot(self.normal)
    }

    /// Whether the foot of `x` on the plane lies on the patch.
    #[inline(always)]
    fn on_patch(&self, x: S::V) -> bool {
        self.extent.is_none_or(|e| {
            let r = x - self.point;
            (r - self.normal * r.dot(self.normal)).norm2() <= e * e
        })
    }

    /// The regular rule: does the segment from `a` to `b` cross the joint? The sign orients the joint normal
    /// from `a`'s side to `b`'s (+1 when `b` is up).
    fn crossing(&self, a: S::V, b: S::V) -> Option<f64> {
        let (ha, hb) = (self.height(a), self.height(b));
        if ha * hb >= 0.0 {
            return None;
        }
        let t = ha / (ha - hb);
        self.on_patch(a + (b - a) * t).then_some(hb.signum())
    }

    /// The side mark of a ball for Joint Sides Checking: +1 up, -1 down, 0 when it is off a bounded patch (its
    /// foot off the patch, or farther from the plane than its diameter).
    fn mark(&self, x: S::V, radius: f64) -> i8 {
        let h = self.height(x);
        if self.extent.is_some() && (!self.on_patch(x) || h.abs() > 2.0 * radius) {
            return 0;
        }
        if h >= 0.0 {
            1
        } else {
            -1
        }
    }
}

/// The joints of a scene, the rule, the balls' side marks and the smooth-joint contacts.
#[derive(Clone, Debug, Default)]
pub struct Joints<S: Space> {
    pub rule: JointRule,
    pub planes: Vec<Joint<S>>,
    /// Each joint's parameters, in joint order, as the force pass reads them.
    pub params: Vec<JointParams>,
    /// Side marks per joint and ball index; balls added after a joint are unmarked.
    marks: Vec<Vec<i8>>,
    /// Each ball's position at installation, by joint (see [`crate::contact::smooth_joint::JointPairs`]).
    pub rest_positions: Vec<Vec<S::V>>,
    /// By joint, the most closure a contact may start at, from the last step's contacts (see
    /// [`crate::contact::smooth_joint::entry_closures`]), and the scratch it is summed in.
    pub entry_closures: Vec<f64>,
    pub stress_sums: Vec<(f64, u32)>,
    pub contacts: PairContacts<SmoothJointState<S>, S>,
    /// Strength draws of bonded joints, by joint.
    rng: Vec<Rng>,
}

/// A pair the rule makes a smooth joint: which joint, and its normal oriented from ball 1's side to ball 2's.
pub struct Assignment<S: Space> {
    pub joint: u32,
    pub normal: S::V,
}

/// The planes and what they keep per ball; their contacts are a store of their own (see [`crate::memory`]).
impl<S: Space> Held for Joints<S> {
    fn held(&self) -> usize {
        self.planes.held()
            + self.params.held()
            + nested_held(&self.marks)
            + nested_held(&self.rest_positions)
            + self.entry_closures.held()
            + self.stress_sums.held()
            + self.rng.held()
    }
}

impl<S: Space> Joints<S> {
    pub fn is_empty(&self) -> bool {
        self.planes.is_empty()
    }

    /// Whether the joints (as a checkpoint gives them) agree in number and every contact names one of them.
    pub(crate) fn is_consistent(&self) -> bool {
        let k = self.planes.len();
        [
            self.params.len(),
            self.marks.len(),
            self.rest_positions.len(),
            self.entry_closures.len(),
            self.rng.len(),
        ]
        .iter()
        .all(|&len| len == k)
            && self
                .contacts
                .state
                .cur
                .iter()
                .chain(&self.contacts.state.nxt)
                .all(|s| (s.joint as usize) < k)
    }

    /// Joint `k`'s side marks by ball index: +1 up, -1 down, 0 for a ball added after the joint.
    pub fn marks(&self, k: usize) -> &[i8] {
        &self.marks[k]
    }

    /// Adds joint `joint` with its side marks; refuses a joint with no ball on one side.
    pub(crate) fn add(
        &mut self,
        joint: Joint<S>,
        position: &[S::V],
        radius: &[f64],
    ) -> Result<u32> {
        let marks: Vec<i8> = position
            .iter()
            .zip(radius)
            .map(|(&x, &r)| joint.mark(x, r))
            .collect();
        let (up, down) = (marks.contains(&1), marks.contains(&-1));
        if !(up && down) {
            return Err(Error::invalid(
                "joint.point",
                "the joint misses the specimen: it has balls on one side only, or none near it",
            ));
        }
        let seed = joint.params.bond.map_or(0, |b| b.seed);
        self.rng.push(Rng::new(
            seed ^ (self.planes.len() as u64).wrapping_mul(0x9E37),
        ));
        self.planes.push(joint);
        self.params.push(joint.params);
        self.marks.push(marks);
        self.rest_positions.push(position.to_vec());
        self.entry_closures.push(0.0);
        Ok(self.planes.len() as u32 - 1)
    }

    /// The rule for a new pair of balls `i < j`: the first joint (in joint order) it belongs to.
    #[inline]
    pub fn assign(&self, i: usize, j: usize, position: &[S::V]) -> Option<Assignment<S>> {
        (0..self.planes.len()).find_map(|k| self.assign_to(k, i, j, position))
    }

    /// The rule for one joint.
    #[inline]
    pub fn assign_to(
        &self,
        k: usize,
        i: usize,
        j: usize,
        position: &[S::V],
    ) -> Option<Assignment<S>> {
        let joint = &self.planes[k];
        let sign = match self.rule {
            JointRule::Regular => joint.crossing(position[i], position[j])?,
            JointRule::Jsc => {
                let mark = |b: usize| self.marks(k).get(b).copied().unwrap_or(0);
                let (a, b) = (mark(i), mark(j));
                if a * b >= 0 {
                    return None;
                }
                f64::from(b)
            }
        };
        Some(Assignment {
            joint: k as u32,
            normal: joint.normal * sign,
        })
    }

    /// The state of a contact taken over at installation (closure 0); a bonded joint glues the contacts it
    /// takes over from intact bonds.
    pub(crate) fn contact(&mut self, a: &Assignment<S>, glued: bool) -> SmoothJointState<S> {
        let state = SmoothJointState::new(a.joint, a.normal, true);
        let k = a.joint as usize;
        match (&self.planes[k].params.bond, glued) {
            (Some(bond), true) => state.bonded(bond, &mut self.rng[k]),
            _ => state,
        }
    }

    /// Follows `Balls::remove`: ball `to` is gone and the last ball took its slot.
    /// Follows the balls into the order `order` gives (new index to old index); `map` is its inverse.
    pub(crate) fn permute(&mut self, order: &[u32], map: impl Fn(u32) -> Option<u32>) {
        let balls = order.len();
        for m in &mut self.marks {
            m.resize(balls, 0);
            *m = order.iter().map(|&k| m[k as usize]).collect();
        }
        for x in &mut self.rest_positions {
            x.resize(balls, unknown());
            *x = order.iter().map(|&k| x[k as usize]).collect();
        }
        self.contacts.remap(balls, map, true);
    }

    pub(crate) fn remove_ball(&mut self, balls: usize, to: u32, map: impl Fn(u32) -> Option<u32>) {
        for m in &mut self.marks {
            m.resize(balls + 1, 0);
            m.swap_remove(to as usize);
        }
        for x in &mut self.rest_positions {
            x.resize(balls + 1, unknown());
            x.swap_remove(to as usize);
        }
        self.contacts.remap(balls, map, true);
    }
}

/// The rest position of a ball added after the joint.
fn unknown<V: Vector>() -> V {
    V::from_fn(|_| f64::NAN)
}

use crate::checkpoint::{persist, persist_tag};

persist_tag!(JointRule { Regular = 0, Jsc = 1 });
persist!([S: Space] Joint<S> { point, normal, extent, params });
persist!([S: Space] Joints<S> {
    rule, planes, params, marks, rest_positions, entry_closures, stress_sums, contacts, rng
});
