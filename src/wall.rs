//! Planar walls: platens, vessel sides and shear-box halves. A wall pushes balls on the side its normal points
//! into, with the linear contact law, and either moves at a prescribed velocity or is servo-controlled to hold
//! a normal stress.

use rayon::prelude::*;

use crate::checkpoint::{persist, Persist, Reader};
use crate::contact::linear::{EffectiveMass, Kinematics, LinearLaw, LinearParams, WallState};
use crate::contact::{BallView, ContactOut, Stiffness, WallContacts, GRAIN};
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

/// Where on its plane a wall touches balls, measured from its `point`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Patch<V> {
    /// All of it.
    Plane,
    /// A disk (3D) or segment (2D) of this radius.
    Disk(f64),
    /// The plane within this half-width of `point` along each coordinate axis: a rectangle on an axis-aligned
    /// wall, as the halves of a shear box need.
    Box(V),
}

impl<V: Vector> Patch<V> {
    /// The point of the patch nearest to `tangential`, a point of the wall's plane measured from its `point`.
    fn nearest(&self, tangential: V) -> V {
        match *self {
            Patch::Plane => tangential,
            Patch::Disk(e) => tangential * (e / tangential.norm()).min(1.0),
            Patch::Box(half) => V::from_fn(|k| tangential.get(k).clamp(-half.get(k), half.get(k))),
        }
    }
}

#[derive(Clone, Debug)]
pub struct Wall<S: Space> {
    pub point: S::V,
    /// Unit normal, pointing to the side where the balls are.
    pub normal: S::V,
    /// The part of the plane that contacts balls.
    pub patch: Patch<S::V>,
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
            patch: Patch::Plane,
            velocity: S::V::zero(),
            motion: WallMotion::Prescribed,
            contact,
            force: S::V::zero(),
            stiffness: 0.0,
            moved: 0.0,
        })
    }

    pub fn with_extent(mut self, extent: f64) -> Result<Self> {
        self.patch = Patch::Disk(positive("wall.extent", extent)?);
        Ok(self)
    }

    /// Limits the wall to the box of these half-widths around its point (see [`Patch::Box`]).
    pub fn with_box(mut self, half_widths: S::V) -> Result<Self> {
        for k in 0..S::V::LEN {
            positive("wall.half_widths", half_widths.get(k))?;
        }
        self.patch = Patch::Box(half_widths);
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

    /// Where a ball centred at `x` meets the wall: the unit vector from the wall's nearest point to `x`, and
    /// the distance between them, signed along the normal on the patch's face. Beyond the patch, in front of
    /// the plane, the nearest point lies on the patch's edge, so a ball that slides onto the patch from the
    /// side meets its edge first: on the face alone it would find itself overlapping by up to its radius at
    /// once (a ball in a shear box's gap that did so put one-step spikes of 26-30 MPa into the box's shear
    /// stress on a 1 MPa joint). `None` beyond the patch behind the plane.
    #[inline(always)]
    pub(crate) fn reach(&self, x: S::V) -> Option<(S::V, f64)> {
        if let Some(s) = self.distance_within(x, 0.0) {
            return Some((self.normal, s));
        }
        let r = x - self.point;
        let s = r.dot(self.normal);
        if s <= 0.0 {
            return None;
        }
        let from_edge = r - self.patch.nearest(r - self.normal * s);
        let distance = from_edge.norm();
        Some((from_edge * (1.0 / distance), distance))
    }

    /// Signed distance of `x` from the wall plane where `x` lies within the patch grown by `margin`: the
    /// neighbour list must hold a ball that can slide onto the patch before the next rebuild.
    #[inline(always)]
    pub(crate) fn distance_within(&self, x: S::V, margin: f64) -> Option<f64> {
        let r = x - self.point;
        let s = r.dot(self.normal);
        let tangential = r - self.normal * s;
        let on_patch = match self.patch {
            Patch::Plane => true,
            Patch::Disk(e) => tangential.norm2() <= (e + margin) * (e + margin),
            Patch::Box(half) => {
                (0..S::V::LEN).all(|k| tangential.get(k).abs() <= half.get(k) + margin)
            }
        };
        on_patch.then_some(s)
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

/// Ball-wall contacts under each wall's linear law (the ball is side 1, the wall side 2); returns the first
/// contact overlapping by more than the ball's radius, with the overlap.
pub(crate) fn wall_pass<S: Space>(
    view: &BallView<S>,
    walls: &[Wall<S>],
    c: &mut WallContacts<S>,
    dt: f64,
) -> Option<(usize, f64)> {
    let (balls, wall_of, cur) = (&c.ball, &c.wall, &c.state.cur);
    c.state
        .nxt
        .par_iter_mut()
        .zip(c.out.nxt.par_iter_mut())
        .enumerate()
        .with_min_len(GRAIN)
        .filter_map(|(k, (state, out))| {
            let (b, w) = (balls[k] as usize, &walls[wall_of[k] as usize]);
            let (x, r) = (view.position[b], view.radius[b]);
            let (toward, gap) = match w.reach(x) {
                // A patch has edges and a back: a ball that was not touching its face and whose centre is
                // behind the plane came round the edge (a shear-box half sliding past the other's wall).
                Some((_, s)) if s <= 0.0 && cur[k].gap >= 0.0 && w.patch != Patch::Plane => {
                    (w.normal, f64::INFINITY)
                }
                Some((toward, s)) => (toward, s - r),
                None => (w.normal, f64::INFINITY),
            };
            let normal = -toward;
            let point = x + normal * (r + 0.5 * gap.min(r));
            let surface = view.velocity[b] + S::spin_cross(view.spin[b], point - x);
            let law = w
                .contact
                .law::<S>(r, r, EffectiveMass::of_ball(view.mass[b]));
            let kin = Kinematics::<S> {
                normal,
                gap,
                relative_velocity: w.velocity - surface,
                mean_spin: S::A::zero(),
            };
            // The stored gap only finds a ball come round an edge; the law takes a first touch's share of the
            // step from the approach, as for ball-ball contacts.
            let (shear_force, force) = law.update(cur[k].shear_force, &kin, dt);
            *state = WallState { shear_force, gap };
            *out = ContactOut::at(force, point, x, x);
            (-gap > r).then_some((k, -gap))
        })
        .min_by(|a, b| a.0.cmp(&b.0))
}

/// The linear law of ball-wall contact `k` (the ball's radius is its length).
#[inline(always)]
fn wall_law<S: Space>(
    walls: &[Wall<S>],
    c: &WallContacts<S>,
    k: usize,
    radius: &[f64],
    mass: &[f64],
) -> LinearLaw {
    let b = c.ball[k] as usize;
    let r = radius[b];
    walls[c.wall[k] as usize]
        .contact
        .law::<S>(r, r, EffectiveMass::of_ball(mass[b]))
}

/// The stiffness ball-wall contact `k` adds to its ball.
pub(crate) fn wall_stiffness<S: Space>(
    walls: &[Wall<S>],
    c: &WallContacts<S>,
    k: usize,
    radius: &[f64],
    mass: &[f64],
) -> Stiffness {
    let law = wall_law(walls, c, k, radius, mass);
    Stiffness {
        kt: law.stiffness(),
        ks: law.ks,
        kr: 0.0,
    }
}

/// The force balls put on each wall is the negative of what the wall puts on them, summed in contact order;
/// the normal stiffness of the touching contacts, for the servo.
pub(crate) fn sum_wall_forces<S: Space>(
    walls: &mut [Wall<S>],
    c: &WallContacts<S>,
    radius: &[f64],
    mass: &[f64],
) {
    for w in walls.iter_mut() {
        w.force = S::V::zero();
        w.stiffness = 0.0;
    }
    for k in 0..c.len() {
        let stiffness = (c.state.nxt[k].gap < 0.0).then(|| {
            let law = wall_law(walls, c, k, radius, mass);
            law.stiffness() - law.ks
        });
        let w = &mut walls[c.wall[k] as usize];
        w.force += c.out.nxt[k].force;
        if let Some(kn) = stiffness {
            w.stiffness += kn;
        }
    }
}

impl Persist for WallMotion {
    fn put(&self, out: &mut Vec<u8>) {
        match *self {
            WallMotion::Prescribed => 0u32.put(out),
            WallMotion::Servo {
                target_stress,
                area,
                relaxation,
                max_speed,
            } => {
                1u32.put(out);
                [target_stress, area, relaxation, max_speed].put(out);
            }
        }
    }

    fn take(r: &mut Reader) -> crate::error::Result<Self> {
        match u32::take(r)? {
            0 => Ok(WallMotion::Prescribed),
            1 => {
                let [target_stress, area, relaxation, max_speed] = Persist::take(r)?;
                Ok(WallMotion::Servo {
                    target_stress,
                    area,
                    relaxation,
                    max_speed,
                })
            }
            t => Err(crate::checkpoint::unknown_tag("wall motion", t)),
        }
    }
}

impl<V: Persist> Persist for Patch<V> {
    fn put(&self, out: &mut Vec<u8>) {
        match self {
            Patch::Plane => 0u32.put(out),
            Patch::Disk(radius) => {
                1u32.put(out);
                radius.put(out);
            }
            Patch::Box(half) => {
                2u32.put(out);
                half.put(out);
            }
        }
    }

    fn take(r: &mut Reader) -> crate::error::Result<Self> {
        match u32::take(r)? {
            0 => Ok(Patch::Plane),
            1 => Ok(Patch::Disk(Persist::take(r)?)),
            2 => Ok(Patch::Box(Persist::take(r)?)),
            t => Err(crate::checkpoint::unknown_tag("wall patch", t)),
        }
    }
}

persist!([S: Space] Wall<S> {
    point, normal, patch, velocity, motion, contact, force, stiffness, moved
});

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Vec2, D2};

    /// A ball of radius 1 a height 0.3 above a wall whose patch ends at x = 1, carried along x across the
    /// edge: beyond it the ball's distance is the one to the edge, `sqrt(0.3^2 + (x - 1)^2)`, and on the patch
    /// the height, so the gap closes continuously (it used to drop from infinite to -0.7 at the edge).
    #[test]
    fn a_ball_sliding_onto_a_patch_meets_its_edge_first() {
        let contact = LinearParams::new(1e9, 2.5, 0.5);
        let wall = Wall::<D2>::new(Vec2([0.0, 0.0]), Vec2([0.0, 1.0]), contact)
            .unwrap()
            .with_box(Vec2([1.0, 1.0]))
            .unwrap();
        let mut last: Option<f64> = None;
        for step in 0..=400 {
            let x = 2.5 - step as f64 * 0.005;
            let (toward, distance) = wall.reach(Vec2([x, 0.3])).expect("in front");
            let expected = if x <= 1.0 {
                0.3
            } else {
                (0.09 + (x - 1.0) * (x - 1.0)).sqrt()
            };
            assert!(
                (distance - expected).abs() < 1e-12,
                "at x = {x}: {distance}"
            );
            assert!((toward.norm() - 1.0).abs() < 1e-12);
            if let Some(previous) = last {
                assert!(
                    (distance - previous).abs() <= 0.005 + 1e-12,
                    "a jump at x = {x}"
                );
            }
            last = Some(distance);
        }
        assert_eq!(
            wall.reach(Vec2([1.5, -0.3])),
            None,
            "beyond the patch, behind the plane"
        );
        assert_eq!(wall.reach(Vec2([0.5, -0.3])).map(|r| r.1), Some(-0.3));
    }
}
