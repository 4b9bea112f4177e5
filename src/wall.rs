//! Planar walls: platens, vessel sides and shear-box halves. A wall pushes balls on the side its normal points
//! into, with the linear contact law, and either moves at a prescribed velocity or is servo-controlled to hold
//! a normal stress.

use crate::contact::linear::LinearParams;
use crate::error::{finite_vector, non_negative, positive, Error, Result};
use crate::space::{Space, Vector};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WallMotion {
    /// Moves at its `velocity`, whatever the balls do.
    Prescribed,
    /// Moves along its normal so that the compressive stress `force / area` approaches `target_stress`
    /// (PFC's servo: `v = G (sigma_target - sigma)`, `G = relaxation * area / (k_total dt)`), at most `max_speed`.
    /// The velocity's component in the wall plane stays prescribed, so a shear-box lid can servo and slide.
    Servo {
        target_stress: f64,
        area: f64,
        relaxation: f64,
        max_speed: f64,
    },
}

#[derive(Clone, Debug)]
pub struct Wall<S: Space> {
    pub point: S::V,
    /// Unit normal, pointing to the side where the balls are.
    pub normal: S::V,
    /// Radius of the patch around `point` that contacts balls (a disk in 3D, a segment in 2D); `None` is infinite.
    pub extent: Option<f64>,
    pub velocity: S::V,
    pub motion: WallMotion,
    pub contact: LinearParams,
    /// Force the balls exert on the wall, summed over its contacts in the last force pass.
    pub force: S::V,
    /// Sum of the normal stiffnesses of the wall's touching contacts, for the servo gain.
    pub stiffness: f64,
    /// Distance the wall has moved since the last neighbour-list build (drives the Verlet skin check).
    pub(crate) moved: f64,
}

impl<S: Space> Wall<S> {
    pub fn new(point: S::V, normal: S::V, contact: LinearParams) -> Result<Self> {
        finite_vector("wall.point", point)?;
        finite_vector("wall.normal", normal)?;
        let len = normal.norm();
        if len < 1e-12 {
            return Err(Error::invalid("wall.normal", "the normal has zero length"));
        }
        contact.validate("wall.contact")?;
        Ok(Wall {
            point,
            normal: normal * (1.0 / len),
            extent: None,
            velocity: S::V::zero(),
            motion: WallMotion::Prescribed,
            contact,
            force: S::V::zero(),
            stiffness: 0.0,
            moved: 0.0,
        })
    }

    pub fn with_extent(mut self, extent: f64) -> Result<Self> {
        self.extent = Some(positive("wall.extent", extent)?);
        Ok(self)
    }

    pub fn set_velocity(&mut self, v: S::V) -> Result<()> {
        self.velocity = finite_vector("wall.velocity", v)?;
        Ok(())
    }

    pub fn set_servo(&mut self, target_stress: f64, area: f64, max_speed: f64) -> Result<()> {
        non_negative("wall.servo.target_stress", target_stress)?;
        positive("wall.servo.area", area)?;
        positive("wall.servo.max_speed", max_speed)?;
        self.motion = WallMotion::Servo {
            target_stress,
            area,
            relaxation: 0.5,
            max_speed,
        };
        Ok(())
    }

    /// Compressive normal stress the balls put on the wall over `area`.
    pub fn normal_stress(&self, area: f64) -> f64 {
        -self.force.dot(self.normal) / area
    }

    /// Signed distance of a point from the wall plane, or `None` when the point lies beyond the patch.
    #[inline(always)]
    pub(crate) fn distance(&self, x: S::V) -> Option<f64> {
        self.distance_within(x, 0.0)
    }

    /// As [`Wall::distance`], for a patch grown by `margin`: the neighbour list must hold a ball that can slide
    /// onto the patch before the next rebuild.
    #[inline(always)]
    pub(crate) fn distance_within(&self, x: S::V, margin: f64) -> Option<f64> {
        let r = x - self.point;
        let s = r.dot(self.normal);
        if let Some(e) = self.extent {
            let tangential = r - self.normal * s;
            if tangential.norm2() > (e + margin) * (e + margin) {
                return None;
            }
        }
        Some(s)
    }

    pub(crate) fn advance(&mut self, dt: f64) {
        let step = self.velocity * dt;
        self.point += step;
        self.moved += step.norm();
    }

    pub(crate) fn servo(&mut self, dt: f64) {
        if let WallMotion::Servo {
            target_stress,
            area,
            relaxation,
            max_speed,
        } = self.motion
        {
            let stress = self.normal_stress(area);
            let tangential = self.velocity - self.normal * self.velocity.dot(self.normal);
            let speed = if self.stiffness > 0.0 {
                relaxation * area * (target_stress - stress) / (self.stiffness * dt)
            } else {
                max_speed
            };
            self.velocity = tangential + self.normal * speed.clamp(-max_speed, max_speed);
        }
    }
}
