//! Balls as a structure of arrays: the hot loops touch a few fields of every ball, so each field is contiguous.

use std::collections::HashMap;

use crate::checkpoint::{persist, Persist, Reader};
use crate::contact::BallView;
use crate::error::{finite_vector, positive, Error, Result};
use crate::memory::held;
use crate::space::{Space, Vector};

/// Which degrees of freedom ignore forces: a fixed ball keeps the velocity it was given, so fixity with a
/// velocity set is also how a ball's motion is prescribed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Fixity {
    pub translation: bool,
    pub rotation: bool,
}

impl Fixity {
    pub const FREE: Fixity = Fixity {
        translation: false,
        rotation: false,
    };
    pub const ALL: Fixity = Fixity {
        translation: true,
        rotation: true,
    };
}

/// What a caller gives to create a ball.
#[derive(Clone, Copy, Debug)]
pub struct BallSpec<S: Space> {
    pub position: S::V,
    pub radius: f64,
    pub density: f64,
    pub velocity: S::V,
    pub spin: S::A,
}

impl<S: Space> BallSpec<S> {
    pub fn new(position: S::V, radius: f64, density: f64) -> Self {
        BallSpec {
            position,
            radius,
            density,
            velocity: S::V::zero(),
            spin: S::A::zero(),
        }
    }
}

/// Applies the macro `$apply` to the names of every per-ball array of [`Balls`], for the operations that
/// must move all of them together (removal, renumbering).
macro_rules! per_ball_arrays {
    ($apply:ident) => {
        $apply!(
            id,
            position,
            velocity,
            spin,
            force,
            moment,
            external_force,
            external_moment,
            radius,
            density,
            mass,
            inertia,
            fixity
        )
    };
}

/// A ball may stand at most this many of its radii from the origin: two balls that far apart span about
/// 1e12 neighbour cells, within what the cell grid indexes (1e15), and the contacts of balls so far out are
/// already past what double precision resolves.
const MAX_REACH_IN_RADII: f64 = 1e12;

/// `x` as a ball of `radius` may stand: finite and within reach of the origin. Refused here rather than at the
/// next step, whose grid could not hold it.
pub(crate) fn position_in_reach<V: Vector>(x: V, radius: f64) -> Result<V> {
    let x = finite_vector("ball.position", x)?;
    let reach = MAX_REACH_IN_RADII * radius;
    if x.max_abs() > reach {
        return Err(Error::invalid(
            "ball.position",
            format!(
                "{x:?} lies more than {MAX_REACH_IN_RADII:e} radii ({reach:e} m) from the origin: \
                 double precision cannot resolve its contacts there"
            ),
        ));
    }
    Ok(x)
}

#[derive(Clone, Debug, Default)]
pub struct Balls<S: Space> {
    pub id: Vec<u64>,
    pub position: Vec<S::V>,
    pub velocity: Vec<S::V>,
    pub spin: Vec<S::A>,
    /// Contact force and moment from the last force-displacement pass.
    pub force: Vec<S::V>,
    pub moment: Vec<S::A>,
    /// Applied by a host each step (coupling); kept until changed.
    pub external_force: Vec<S::V>,
    pub external_moment: Vec<S::A>,
    pub radius: Vec<f64>,
    pub density: Vec<f64>,
    pub mass: Vec<f64>,
    pub inertia: Vec<f64>,
    pub fixity: Vec<Fixity>,
    index: HashMap<u64, usize>,
    next_id: u64,
}

held!([S: Space] Balls<S> {
    id, position, velocity, spin, force, moment, external_force, external_moment, radius, density, mass,
    inertia, fixity, index
});

impl<S: Space> Balls<S> {
    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    pub fn index_of(&self, id: u64) -> Result<usize> {
        self.index
            .get(&id)
            .copied()
            .ok_or(Error::NotFound { what: "ball", id })
    }

    pub fn validate(spec: &BallSpec<S>) -> Result<()> {
        positive("ball.radius", spec.radius)?;
        position_in_reach(spec.position, spec.radius)?;
        finite_vector("ball.velocity", spec.velocity)?;
        finite_vector("ball.spin", spec.spin)?;
        positive("ball.density", spec.density)?;
        Ok(())
    }

    /// Adds a ball and returns its id, which stays valid until the ball is removed.
    pub fn add(&mut self, spec: BallSpec<S>) -> Result<u64> {
        Self::validate(&spec)?;
        let id = self.next_id;
        self.next_id += 1;
        let mass = spec.density * S::ball_volume(spec.radius);
        self.index.insert(id, self.id.len());
        self.id.push(id);
        self.position.push(spec.position);
        self.velocity.push(spec.velocity);
        self.spin.push(spec.spin);
        self.force.push(S::V::zero());
        self.moment.push(S::A::zero());
        self.external_force.push(S::V::zero());
        self.external_moment.push(S::A::zero());
        self.radius.push(spec.radius);
        self.density.push(spec.density);
        self.mass.push(mass);
        self.inertia.push(S::ball_inertia(mass, spec.radius));
        self.fixity.push(Fixity::FREE);
        Ok(id)
    }

    /// The committed state as a force pass reads it.
    pub fn view(&self) -> BallView<'_, S> {
        BallView {
            position: &self.position,
            velocity: &self.velocity,
            spin: &self.spin,
            radius: &self.radius,
            mass: &self.mass,
        }
    }

    /// Puts the balls in the order `order` gives (new index to old index); ids stay.
    pub(crate) fn permute(&mut self, order: &[u32]) {
        fn pick<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            *v = order.iter().map(|&k| v[k as usize]).collect();
        }
        macro_rules! pick_all {
            ($($f:ident),*) => { $( pick(&mut self.$f, order); )* };
        }
        per_ball_arrays!(pick_all);
        self.index = self.id.iter().enumerate().map(|(i, &id)| (id, i)).collect();
    }

    /// Removes a ball; the last ball takes its slot, so indices (not ids) of one other ball change.
    pub fn remove(&mut self, id: u64) -> Result<()> {
        let i = self.index_of(id)?;
        self.index.remove(&id);
        macro_rules! swap_out {
            ($($f:ident),*) => { $( self.$f.swap_remove(i); )* };
        }
        per_ball_arrays!(swap_out);
        if i < self.id.len() {
            self.index.insert(self.id[i], i);
        }
        Ok(())
    }

    /// Changes a radius keeping the density (radius expansion in genesis).
    pub fn set_radius(&mut self, i: usize, radius: f64) -> Result<()> {
        positive("ball.radius", radius)?;
        self.radius[i] = radius;
        self.mass[i] = self.density[i] * S::ball_volume(radius);
        self.inertia[i] = S::ball_inertia(self.mass[i], radius);
        Ok(())
    }

    pub fn max_radius(&self) -> f64 {
        self.radius.iter().copied().fold(0.0, f64::max)
    }

    /// Kinetic energy with each ball's inertia multiplied by its factor in `scale` (1 where it has none).
    pub fn kinetic_energy(&self, scale: &[f64]) -> f64 {
        (0..self.len())
            .map(|i| {
                let f = scale.get(i).copied().unwrap_or(1.0);
                0.5 * f * self.mass[i] * self.velocity[i].norm2()
                    + 0.5 * f * self.inertia[i] * self.spin[i].norm2()
            })
            .sum()
    }
}

persist!([] Fixity { translation, rotation });

/// Every column; the id index is rebuilt from the ids.
impl<S: Space> Persist for Balls<S> {
    fn put(&self, out: &mut Vec<u8>) {
        self.id.put(out);
        self.position.put(out);
        self.velocity.put(out);
        self.spin.put(out);
        self.force.put(out);
        self.moment.put(out);
        self.external_force.put(out);
        self.external_moment.put(out);
        self.radius.put(out);
        self.density.put(out);
        self.mass.put(out);
        self.inertia.put(out);
        self.fixity.put(out);
        self.next_id.put(out);
    }

    fn take(r: &mut Reader) -> Result<Self> {
        let mut balls = Balls {
            id: Persist::take(r)?,
            position: Persist::take(r)?,
            velocity: Persist::take(r)?,
            spin: Persist::take(r)?,
            force: Persist::take(r)?,
            moment: Persist::take(r)?,
            external_force: Persist::take(r)?,
            external_moment: Persist::take(r)?,
            radius: Persist::take(r)?,
            density: Persist::take(r)?,
            mass: Persist::take(r)?,
            inertia: Persist::take(r)?,
            fixity: Persist::take(r)?,
            index: HashMap::new(),
            next_id: Persist::take(r)?,
        };
        let n = balls.id.len();
        let columns = [
            balls.position.len(),
            balls.velocity.len(),
            balls.spin.len(),
            balls.force.len(),
            balls.moment.len(),
            balls.external_force.len(),
            balls.external_moment.len(),
            balls.radius.len(),
            balls.density.len(),
            balls.mass.len(),
            balls.inertia.len(),
            balls.fixity.len(),
        ];
        if columns.iter().any(|&c| c != n) {
            return Err(Error::invalid(
                "checkpoint",
                "the ball columns differ in length",
            ));
        }
        balls.index = balls
            .id
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, i))
            .collect();
        if balls.index.len() != n || balls.id.iter().any(|&id| id >= balls.next_id) {
            return Err(Error::invalid("checkpoint", "the ball ids are not unique"));
        }
        Ok(balls)
    }
}
