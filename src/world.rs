//! `World<S>` and its cycle. One step reads top to bottom as the six stages of `physics.md`:
//! timestep, law of motion, walls, contact detection, force-displacement, servo. Every stage writes into
//! scratch buffers; only a step that passes every check swaps them in, so after an error the world holds the
//! state from before the failed step.

use std::collections::HashSet;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::ball::{BallSpec, Balls, Fixity};
use crate::checkpoint::{Persist, Reader};
use crate::contact::linear::{LinearPairs, LinearParams, LinearState, TooDeep};
use crate::contact::parallel_bond::{
    BondEvent, BondFailure, BondPairs, BondParams, BondState, BondStatus, BondedPair, Bonds,
    BreakMode,
};
use crate::contact::smooth_joint::{entry_closures, JointEvent, JointPairs, SmoothJointState};
use crate::contact::{
    add_ball_stiffness, add_ball_wall_stiffness, add_stiffness, add_wall_stiffness, ball_removed,
    critical_dt, gather, pair_pass, BallStiffness, BallSums, BallView, PairContacts, PairModel,
    SecondOut, Walk, WallContacts, GRAIN,
};
use crate::cpu::HotCopy;
use crate::error::{finite_vector, non_negative, positive, Error, Result};
use crate::grid::{morton_order, near_pairs, pairs_by_ball};
use crate::joint::{Joint, JointRule, Joints};
use crate::memory::{held, Held, Memory, Store};
use crate::rng::Rng;
use crate::space::{Space, Vector};
use crate::timestep::ball_critical_dt;
use crate::wall::{sum_wall_forces, wall_pass, wall_stiffness, Wall, WallMotion};

#[derive(Clone, Debug)]
pub struct Settings<S: Space> {
    pub gravity: S::V,
    /// Local damping coefficient alpha (0.7 for quasi-static rock tests, 0 for dynamics).
    pub local_damping: f64,
    /// Fraction of the critical timestep used by the automatic timestep.
    pub safety: f64,
    /// A fixed timestep; each step checks it against the critical one.
    pub fixed_dt: Option<f64>,
    /// A timestep below this is an error: the scene has become too stiff to advance.
    pub min_dt: f64,
    /// Upper bound on the automatic timestep when nothing limits it (no contact anywhere).
    pub max_dt: f64,
    /// Verlet skin; `None` takes a quarter of the mean radius.
    pub skin: Option<f64>,
    /// Ball-ball linear contact parameters.
    pub linear: LinearParams,
    /// Density scaling to this target timestep [s], for quasi-static tests only (physics.md): a ball whose own
    /// critical timestep is shorter moves as if its mass and moment of inertia were large enough to make it
    /// the target (gravity still pulls on the true mass, and dashpots damp with it). `None` for dynamics.
    pub density_scaling: Option<f64>,
}

impl<S: Space> Default for Settings<S> {
    fn default() -> Self {
        Settings {
            gravity: S::V::zero(),
            local_damping: 0.0,
            safety: 0.8,
            fixed_dt: None,
            min_dt: 1e-13,
            max_dt: 1e-3,
            skin: None,
            linear: LinearParams::new(1e8, 1.0, 0.5),
            density_scaling: None,
        }
    }
}

impl<S: Space> Settings<S> {
    pub fn validate(&self) -> Result<()> {
        finite_vector("settings.gravity", self.gravity)?;
        let alpha = non_negative("settings.local_damping", self.local_damping)?;
        if alpha >= 1.0 {
            return Err(Error::invalid("settings.local_damping", "must be below 1"));
        }
        if positive("settings.safety", self.safety)? > 1.0 {
            return Err(Error::invalid(
                "settings.safety",
                format!(
                    "{} would step past the critical timestep; it must be at most 1",
                    self.safety
                ),
            ));
        }
        if let Some(dt) = self.fixed_dt {
            positive("settings.fixed_dt", dt)?;
        }
        positive("settings.min_dt", self.min_dt)?;
        positive("settings.max_dt", self.max_dt)?;
        if let Some(skin) = self.skin {
            positive("settings.skin", skin)?;
        }
        if let Some(dt) = self.density_scaling {
            positive("settings.density_scaling", dt)?;
        }
        self.linear.validate("settings.linear")
    }
}

/// One bond failure, as the log keeps it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondBreak<S: Space> {
    pub step: u64,
    pub time: f64,
    pub position: S::V,
    pub mode: BreakMode,
    pub balls: (u64, u64),
    /// Bond stresses at failure (tension positive).
    pub sigma: f64,
    pub tau: f64,
    /// A bonded smooth joint's bond, not a parallel bond.
    pub on_joint: bool,
}

/// A contact as a host reads it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactReport<S: Space> {
    pub balls: (u64, u64),
    /// Force on the second ball.
    pub force: S::V,
    pub point: S::V,
}

/// A smooth-joint contact as a host reads it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointContactReport<S: Space> {
    pub contact: ContactReport<S>,
    pub joint: usize,
    /// The joint's normal, oriented from the first ball's side to the second's.
    pub normal: S::V,
    /// The contact's joint area [m^2] (2D: per unit thickness).
    pub area: f64,
    /// Compression positive [Pa].
    pub normal_stress: f64,
    pub shear_force: S::V,
    /// Closure along the joint normal since the balls first touched, dilation included [m].
    pub closure: f64,
    /// The closure is known (from installation or the first touch); a pair whose balls do not touch carries
    /// nothing.
    pub engaged: bool,
    pub bonded: bool,
}

/// Wall-clock time spent in each stage of the cycle, summed over all steps.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    pub timestep: Duration,
    pub motion: Duration,
    pub walls: Duration,
    pub detection: Duration,
    pub forces: Duration,
    pub gather: Duration,
    pub servo: Duration,
}

/// The next step's ball state, written by the stages and swapped in on success.
#[derive(Clone, Debug, Default)]
struct Scratch<S: Space> {
    position: Vec<S::V>,
    velocity: Vec<S::V>,
    spin: Vec<S::A>,
    force: Vec<S::V>,
    moment: Vec<S::A>,
    /// The fixed stiffness plus the joints', when there are joints.
    stiffness: Vec<BallStiffness>,
    /// Density scaling's inertia factors, when this step works them out.
    scale: Vec<f64>,
}

held!([S: Space] Scratch<S> { position, velocity, spin, force, moment, stiffness, scale });

impl<S: Space> Scratch<S> {
    fn resize(&mut self, n: usize) {
        self.position.resize(n, S::V::zero());
        self.velocity.resize(n, S::V::zero());
        self.spin.resize(n, S::A::zero());
        self.force.resize(n, S::V::zero());
        self.moment.resize(n, S::A::zero());
    }
}

/// Neighbour lists built in this step, adopted only if the step succeeds.
struct Lists<S: Space> {
    linear: PairContacts<LinearState<S>, S>,
    joints: PairContacts<SmoothJointState<S>, S>,
    walls: WallContacts<S>,
    reference: Vec<S::V>,
    /// The bonds' status once the build has handed the broken bonds' contacts to the linear list; none if
    /// there were none to hand over.
    bond_status: Option<Vec<BondStatus>>,
}

pub struct World<S: Space> {
    balls: Balls<S>,
    walls: Vec<Wall<S>>,
    settings: Settings<S>,
    linear: PairContacts<LinearState<S>, S>,
    wall_contacts: WallContacts<S>,
    bonds: Bonds<S>,
    joints: Joints<S>,
    /// Positions at the last neighbour-list build.
    reference: Vec<S::V>,
    skin: f64,
    scratch: Scratch<S>,
    /// The walls as they were before the running step moved them, put back if it fails.
    walls_before: Vec<Wall<S>>,
    /// The fixed part of the contact stiffness; `None` once it has to be summed again.
    stiffness: Option<FixedStiffness>,
    /// Whether the stiffness's sums were mended after bonds broke, so that its critical timestep has to be
    /// worked out again.
    resummed: bool,
    critical_dt: f64,
    limiting_ball: usize,
    /// Density scaling's factor on each ball's inertia, empty without it.
    inertia_scale: Vec<f64>,
    dt: f64,
    max_speed: f64,
    time: f64,
    step: u64,
    stale: bool,
    breaks: Vec<BondBreak<S>>,
    times: StageTimes,
    threads: usize,
    /// Shared with the calls running in it, so a panic inside one cannot take the pool away from the world.
    pool: Option<Arc<rayon::ThreadPool>>,
    /// Which copy of the hot loops the steps run: a property of the machine, like the threads, which a clone
    /// keeps and a checkpoint does not save.
    hot: HotCopy,
    /// A unit test's way to make a step panic after the walls have moved, as a bug would.
    #[cfg(test)]
    panic_in_step: bool,
}

/// A copy of the world, state and history; the copy gets a thread pool of its own of the same size.
impl<S: Space> Clone for World<S> {
    fn clone(&self) -> Self {
        let mut w = World {
            balls: self.balls.clone(),
            walls: self.walls.clone(),
            settings: self.settings.clone(),
            linear: self.linear.clone(),
            wall_contacts: self.wall_contacts.clone(),
            bonds: self.bonds.clone(),
            joints: self.joints.clone(),
            reference: self.reference.clone(),
            skin: self.skin,
            scratch: self.scratch.clone(),
            walls_before: Vec::new(),
            stiffness: self.stiffness.clone(),
            resummed: self.resummed,
            critical_dt: self.critical_dt,
            limiting_ball: self.limiting_ball,
            inertia_scale: self.inertia_scale.clone(),
            dt: self.dt,
            max_speed: self.max_speed,
            time: self.time,
            step: self.step,
            stale: self.stale,
            breaks: self.breaks.clone(),
            times: self.times,
            threads: 0,
            pool: None,
            hot: self.hot,
            #[cfg(test)]
            panic_in_step: false,
        };
        // Building a pool of a size that worked before does not fail short of the OS refusing threads, and
        // then the copy still runs correctly on rayon's global pool.
        let _ = w.set_threads(self.threads);
        w
    }
}

crate::checkpoint::persist!([S: Space] Settings<S> {
    gravity, local_damping, safety, fixed_dt, min_dt, max_dt, skin, linear, density_scaling
});
crate::checkpoint::persist!([S: Space] BondBreak<S> {
    step, time, position, mode, balls, sigma, tau, on_joint
});
crate::checkpoint::persist!([S: Space] Scratch<S> {
    position, velocity, spin, force, moment, stiffness, scale
});
crate::checkpoint::persist!([] FixedStiffness { sums, critical });

impl<S: Space> crate::checkpoint::Checkpoint for World<S> {
    const MAGIC: &'static [u8; 8] = b"RDMWORLD";
    const WHAT: &'static str = "world";
}

/// Everything the next step reads; the stage timers start again and the thread count is the loader's.
impl<S: Space> Persist for World<S> {
    fn put(&self, out: &mut Vec<u8>) {
        self.balls.put(out);
        self.walls.put(out);
        self.settings.put(out);
        self.linear.put(out);
        self.wall_contacts.put(out);
        self.bonds.put(out);
        self.joints.put(out);
        self.reference.put(out);
        self.skin.put(out);
        self.scratch.put(out);
        // Mended sums have the bits of sums added again from nothing, which is what a loaded world does.
        if self.resummed {
            None::<FixedStiffness>.put(out);
        } else {
            self.stiffness.put(out);
        }
        self.critical_dt.put(out);
        self.limiting_ball.put(out);
        self.inertia_scale.put(out);
        self.dt.put(out);
        self.max_speed.put(out);
        self.time.put(out);
        self.step.put(out);
        self.stale.put(out);
        self.breaks.put(out);
    }

    fn take(r: &mut Reader) -> Result<Self> {
        let world = World {
            balls: Persist::take(r)?,
            walls: Persist::take(r)?,
            settings: Persist::take(r)?,
            linear: Persist::take(r)?,
            wall_contacts: Persist::take(r)?,
            bonds: Persist::take(r)?,
            joints: Persist::take(r)?,
            reference: Persist::take(r)?,
            skin: Persist::take(r)?,
            scratch: Persist::take(r)?,
            walls_before: Vec::new(),
            stiffness: Persist::take(r)?,
            resummed: false,
            critical_dt: Persist::take(r)?,
            limiting_ball: Persist::take(r)?,
            inertia_scale: Persist::take(r)?,
            dt: Persist::take(r)?,
            max_speed: Persist::take(r)?,
            time: Persist::take(r)?,
            step: Persist::take(r)?,
            stale: Persist::take(r)?,
            breaks: Persist::take(r)?,
            times: StageTimes::default(),
            threads: 0,
            pool: None,
            hot: HotCopy::default_for_new_worlds(),
            #[cfg(test)]
            panic_in_step: false,
        };
        world.check_loaded()?;
        Ok(world)
    }
}

/// The widest gap a bond added by hand may span, as a fraction of the smaller radius: a parallel bond is a
/// cement between balls that touch; across a wider gap it would be a strut the model does not describe.
pub const MAX_BOND_GAP: f64 = 0.5;

impl<S: Space> World<S> {
    pub fn new(settings: Settings<S>) -> Result<Self> {
        settings.validate()?;
        Ok(World {
            balls: Balls::default(),
            walls: vec![],
            settings,
            linear: PairContacts::default(),
            wall_contacts: WallContacts::default(),
            bonds: Bonds::default(),
            joints: Joints::default(),
            reference: vec![],
            skin: 0.0,
            scratch: Scratch::default(),
            walls_before: Vec::new(),
            stiffness: None,
            resummed: false,
            critical_dt: f64::INFINITY,
            limiting_ball: 0,
            inertia_scale: vec![],
            dt: 0.0,
            max_speed: 0.0,
            time: 0.0,
            step: 0,
            stale: true,
            breaks: vec![],
            times: StageTimes::default(),
            threads: 0,
            pool: None,
            hot: HotCopy::default_for_new_worlds(),
            #[cfg(test)]
            panic_in_step: false,
        })
    }

    /// Runs the world's parallel stages in a pool of its own with `threads` threads (0 = rayon's global pool),
    /// so a host's own threads are left alone.
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        self.pool = if threads == 0 {
            None
        } else {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| Error::invalid("threads", e.to_string()))?;
            Some(Arc::new(pool))
        };
        self.threads = threads;
        Ok(())
    }

    /// Runs the steps' hot loops in `copy`, refused where the CPU cannot run it (see [`crate::cpu`]); a new
    /// world runs [`HotCopy::default_for_new_worlds`].
    pub fn set_hot_copy(&mut self, copy: HotCopy) -> Result<()> {
        self.hot = copy.available()?;
        Ok(())
    }

    /// The copy of the hot loops this world's steps run.
    pub fn hot_copy(&self) -> HotCopy {
        self.hot
    }

    // ---- scene building -------------------------------------------------------------------------------

    pub fn settings(&self) -> &Settings<S> {
        &self.settings
    }

    pub fn set_settings(&mut self, settings: Settings<S>) -> Result<()> {
        settings.validate()?;
        self.settings = settings;
        self.stale = true;
        Ok(())
    }

    pub fn add_ball(&mut self, spec: BallSpec<S>) -> Result<u64> {
        self.stale = true;
        self.balls.add(spec)
    }

    /// Removes a ball with its contacts and bonds; the other balls keep their ids and contact history.
    pub fn remove_ball(&mut self, id: u64) -> Result<()> {
        let to = self.balls.index_of(id)? as u32;
        let from = self.balls.len() as u32 - 1;
        self.balls.remove(id)?;
        let (n, map) = (self.balls.len(), ball_removed(to, from));
        self.linear.remap(n, &map, true);
        self.wall_contacts.remap(n, |(b, w)| Some((map(b)?, w)));
        self.bonds.remap(n, &map, true);
        self.joints.remove_ball(n, to, &map);
        self.reference.clear();
        self.stale = true;
        Ok(())
    }

    /// Renumbers the balls along a space-filling (Morton) curve through their positions, so that balls near
    /// each other in space are near each other in memory: the force pass then finds a pair's two balls in
    /// cache rather than in main memory, which for a packing in random order is several times faster. Ids,
    /// contacts and their history are kept; only the ball order (of [`World::balls`] and of the C arrays)
    /// changes, and with it the order in which a ball's contact forces are summed (rounding).
    pub fn sort_balls(&mut self) {
        let n = self.balls.len();
        let order = morton_order::<S>(&self.balls.position);
        let mut new_index = vec![0u32; n];
        for (new, &old) in order.iter().enumerate() {
            new_index[old as usize] = new as u32;
        }
        let map = |b: u32| new_index.get(b as usize).copied();
        self.balls.permute(&order);
        self.linear.remap(n, map, true);
        self.wall_contacts.remap(n, |(b, w)| Some((map(b)?, w)));
        self.bonds.remap(n, map, true);
        self.joints.permute(&order, map);
        if self.reference.len() == n {
            self.reference = order.iter().map(|&k| self.reference[k as usize]).collect();
        }
        self.limiting_ball = map(self.limiting_ball as u32).map_or(0, |b| b as usize);
        self.stiffness = None;
    }

    pub fn add_wall(&mut self, wall: Wall<S>) -> usize {
        self.walls.push(wall);
        self.stale = true;
        self.walls.len() - 1
    }

    /// Removes a wall and its contacts; the walls after it move down one index.
    pub fn remove_wall(&mut self, k: usize) -> Result<()> {
        if k >= self.walls.len() {
            return Err(Error::NotFound {
                what: "wall",
                id: k as u64,
            });
        }
        self.walls.remove(k);
        let k = k as u32;
        let shift = |(b, w): (u32, u32)| (w != k).then_some((b, if w > k { w - 1 } else { w }));
        self.wall_contacts.remap(self.balls.len(), shift);
        self.stale = true;
        Ok(())
    }

    pub fn walls(&self) -> &[Wall<S>] {
        &self.walls
    }

    /// Moves a wall at a prescribed velocity from now on. A change of motion, unlike one of geometry, leaves
    /// the neighbour lists valid, so this is cheap enough to call between any two steps.
    pub fn set_wall_velocity(&mut self, k: usize, velocity: S::V) -> Result<()> {
        let w = self.wall_at(k)?;
        w.set_velocity(velocity)?;
        w.motion = WallMotion::Prescribed;
        Ok(())
    }

    /// Servo-controls a wall to `target_stress` over `area` from now on (see [`WallMotion::Servo`]); as cheap
    /// as [`World::set_wall_velocity`].
    pub fn set_wall_servo(
        &mut self,
        k: usize,
        target_stress: f64,
        area: f64,
        max_speed: f64,
    ) -> Result<()> {
        self.wall_at(k)?.set_servo(target_stress, area, max_speed)
    }

    fn wall_at(&mut self, k: usize) -> Result<&mut Wall<S>> {
        self.walls.get_mut(k).ok_or(Error::NotFound {
            what: "wall",
            id: k as u64,
        })
    }

    /// Any change to a wall; its geometry may change, so the neighbour lists are rebuilt before the next step.
    pub fn wall_mut(&mut self, k: usize) -> Result<&mut Wall<S>> {
        self.stale = true;
        self.walls.get_mut(k).ok_or(Error::NotFound {
            what: "wall",
            id: k as u64,
        })
    }

    pub fn balls(&self) -> &Balls<S> {
        &self.balls
    }

    pub fn set_velocity(&mut self, id: u64, v: S::V) -> Result<()> {
        let i = self.balls.index_of(id)?;
        self.balls.velocity[i] = finite_vector("ball.velocity", v)?;
        // The next step's travel limit must know this speed, or the ball may jump past a contact the
        // neighbour list does not hold yet.
        self.max_speed = self.max_speed.max(v.norm());
        Ok(())
    }

    pub fn set_spin(&mut self, id: u64, w: S::A) -> Result<()> {
        let i = self.balls.index_of(id)?;
        self.balls.spin[i] = finite_vector("ball.spin", w)?;
        Ok(())
    }

    pub fn set_position(&mut self, id: u64, x: S::V) -> Result<()> {
        let i = self.balls.index_of(id)?;
        self.balls.position[i] = crate::ball::position_in_reach(x, self.balls.radius[i])?;
        self.stale = true;
        Ok(())
    }

    pub fn set_radius(&mut self, id: u64, radius: f64) -> Result<()> {
        let i = self.balls.index_of(id)?;
        self.balls.set_radius(i, radius)?;
        self.stale = true;
        Ok(())
    }

    pub fn set_fixity(&mut self, id: u64, fixity: Fixity) -> Result<()> {
        let i = self.balls.index_of(id)?;
        self.balls.fixity[i] = fixity;
        self.stale = true;
        Ok(())
    }

    /// External forces by ball index, for a host that applies its own field each step (coupling).
    pub fn external_forces_mut(&mut self) -> &mut [S::V] {
        &mut self.balls.external_force
    }

    pub fn set_external_force(&mut self, id: u64, f: S::V) -> Result<()> {
        let i = self.balls.index_of(id)?;
        self.balls.external_force[i] = finite_vector("ball.external_force", f)?;
        Ok(())
    }

    pub fn set_external_moment(&mut self, id: u64, m: S::A) -> Result<()> {
        let i = self.balls.index_of(id)?;
        self.balls.external_moment[i] = finite_vector("ball.external_moment", m)?;
        Ok(())
    }

    /// Parallel-bond properties and the seed of the strength draws, for bonds installed from now on.
    pub fn set_bond_params(&mut self, params: BondParams, seed: u64) -> Result<()> {
        params.validate()?;
        self.bonds.params = Some(params);
        self.bonds.rng = Some(Rng::new(seed));
        Ok(())
    }

    /// Bonds every pair of balls whose gap is below `gap_tolerance` and that is not bonded yet; returns how
    /// many bonds were installed.
    pub fn install_bonds(&mut self, gap_tolerance: f64) -> Result<usize> {
        non_negative("gap_tolerance", gap_tolerance)?;
        let candidates = near_pairs::<S>(&self.balls.position, &self.balls.radius, gap_tolerance)?;
        let existing: HashSet<(u32, u32)> = self.bonds.contacts.pairs.iter().copied().collect();
        let x = &self.balls.position;
        // A pair across a joint is the joint's: a bonded joint glues it, a parallel bond may not.
        let new: Vec<(u32, u32)> = candidates
            .into_iter()
            .filter(|p| !existing.contains(p))
            .filter(|&(i, j)| self.joints.assign(i as usize, j as usize, x).is_none())
            .collect();
        for &p in &new {
            self.bonds.install(p, &self.balls.radius)?;
        }
        self.finish_bonds();
        Ok(new.len())
    }

    /// Bonds two given balls.
    pub fn add_bond(&mut self, a: u64, b: u64) -> Result<()> {
        self.add_bonds(&[(a, b)])
    }

    /// Bonds each listed pair of balls (by id); nothing is installed unless every pair is valid. A pair may
    /// overlap or stand apart by up to `MAX_BOND_GAP` of the smaller radius.
    pub fn add_bonds(&mut self, pairs: &[(u64, u64)]) -> Result<()> {
        let mut existing: HashSet<(u32, u32)> = self.bonds.contacts.pairs.iter().copied().collect();
        let mut new = Vec::with_capacity(pairs.len());
        for &(a, b) in pairs {
            let (i, j) = (
                self.balls.index_of(a)? as u32,
                self.balls.index_of(b)? as u32,
            );
            if i == j {
                return Err(Error::invalid(
                    "bond.balls",
                    "a ball cannot be bonded to itself",
                ));
            }
            let (x, r) = (&self.balls.position, &self.balls.radius);
            let gap = (x[j as usize] - x[i as usize]).norm() - r[i as usize] - r[j as usize];
            let limit = MAX_BOND_GAP * r[i as usize].min(r[j as usize]);
            if gap > limit {
                return Err(Error::invalid(
                    "bond.balls",
                    format!(
                        "balls {a} and {b} are {gap:e} m apart, more than {MAX_BOND_GAP} of the smaller radius \
                         ({limit:e} m): a bond joins balls that touch or nearly touch"
                    ),
                ));
            }
            let pair = (i.min(j), i.max(j));
            if !existing.insert(pair) {
                return Err(Error::invalid(
                    "bond.balls",
                    format!("balls {a} and {b} are already bonded"),
                ));
            }
            // As in `install_bonds`: a pair across a joint is the joint's, and a bond's slot would take its
            // contact.
            let joint = &self.joints.contacts.pairs;
            if joint.binary_search(&pair).is_ok()
                || self.joints.assign(i as usize, j as usize, x).is_some()
            {
                return Err(Error::invalid(
                    "bond.balls",
                    format!(
                        "balls {a} and {b} lie across a joint: a bonded smooth joint glues them, a parallel \
                         bond may not"
                    ),
                ));
            }
            new.push(pair);
        }
        for p in new {
            self.bonds.install(p, &self.balls.radius)?;
        }
        self.finish_bonds();
        Ok(())
    }

    fn finish_bonds(&mut self) {
        // The passes run ball by ball over a list sorted by pair.
        let n = self.balls.len();
        self.bonds.remap(n, Some, true);
        let rest = self.bonds.take_contacts(&self.linear);
        self.linear = self.linear.rebuilt(n, rest, |_, _| LinearState::default());
        self.stale = true;
    }

    /// Zeroes the force and moment carried by every bond and the shear force of every linear contact, so a
    /// freshly bonded sample starts free of locked-in bond stress.
    pub fn reset_contact_forces(&mut self) {
        self.bonds.contacts.relax();
        self.linear.relax();
        self.joints.contacts.relax();
        for s in self.wall_contacts.state.cur.iter_mut() {
            *s = s.relaxed();
        }
        self.stale = true;
    }

    // ---- reading the state ----------------------------------------------------------------------------

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn steps(&self) -> u64 {
        self.step
    }

    /// The timestep of the last step.
    pub fn timestep(&self) -> f64 {
        self.dt
    }

    /// Each ball's own critical timestep, from its true inertia and the stiffness of the last force pass (by
    /// ball index; infinite for a ball nothing holds): what a density-scaling target is chosen from.
    pub fn ball_critical_timesteps(&self) -> Vec<f64> {
        // Mended sums count as none, as they do in a checkpoint (see `resum_stiffness`).
        let sums = match &self.stiffness {
            _ if !self.joints.contacts.is_empty() => &self.scratch.stiffness,
            Some(f) if !self.resummed => &f.sums,
            _ => return vec![f64::INFINITY; self.balls.len()],
        };
        let b = &self.balls;
        (0..sums.len().min(b.len()))
            .map(|i| ball_critical_dt(b.mass[i], b.inertia[i], sums[i].kt, sums[i].kr, b.fixity[i]))
            .collect()
    }

    /// Density scaling to the `quantile` (in [0, 1]) of the balls' own critical timesteps, so that the balls
    /// below it, the lightest or most-connected, no longer set the timestep; `None` turns it off. Nothing
    /// holds any ball yet: nothing to scale, and it stays off.
    pub fn scale_density_to_quantile(&mut self, quantile: Option<f64>) -> Result<()> {
        let target = match quantile {
            Some(q) => {
                let q = crate::error::quantile("density_scaling", q)?;
                // A scene changed since its last step (a joint cut, walls added) has no stiffness sums yet.
                if self.stale || self.stiffness.is_none() || self.resummed {
                    self.in_pool(|w| w.refresh())?;
                }
                let mut dts: Vec<f64> = self
                    .ball_critical_timesteps()
                    .into_iter()
                    .filter(|dt| dt.is_finite())
                    .collect();
                dts.sort_by(f64::total_cmp);
                let k = ((dts.len().max(1) - 1) as f64 * q).round() as usize;
                dts.get(k).copied()
            }
            None => None,
        };
        self.set_settings(Settings {
            density_scaling: target,
            ..self.settings.clone()
        })
    }

    /// The critical timestep from the last force pass, and the id of the ball that sets it.
    pub fn critical_timestep(&self) -> (f64, Option<u64>) {
        (
            self.critical_dt,
            self.balls.id.get(self.limiting_ball).copied(),
        )
    }

    /// The heap the world holds, store by store (see [`crate::memory`]).
    pub fn memory(&self) -> Memory {
        let store = |records, bytes| Store { records, bytes };
        let fixed = self.stiffness.as_ref().map_or(0, |f| f.sums.held());
        Memory {
            balls: store(
                self.balls.len(),
                self.balls.held()
                    + self.scratch.held()
                    + fixed
                    + self.reference.held()
                    + self.inertia_scale.held(),
            ),
            linear: store(self.linear.len(), self.linear.held()),
            bonds: store(
                self.bonds.contacts.len(),
                self.bonds.held() + self.breaks.held(),
            ),
            joint_contacts: store(self.joints.contacts.len(), self.joints.contacts.held()),
            joints: store(self.joints.planes.len(), self.joints.held()),
            walls: store(
                self.wall_contacts.len(),
                self.wall_contacts.held() + self.walls.held() + self.walls_before.held(),
            ),
        }
    }

    pub fn stage_times(&self) -> StageTimes {
        self.times
    }

    pub fn breaks(&self) -> &[BondBreak<S>] {
        &self.breaks
    }

    /// Ball-ball linear contacts that are touching (those of the linear list that carry a force, and those of
    /// bonded pairs whose balls overlap), in pair order. A bonded pair's contact force is worked out again from
    /// the committed state, so after a ball is moved by hand between steps it is the force of the new position,
    /// where a listed contact's is still the last step's.
    pub fn contacts(&self) -> impl Iterator<Item = ContactReport<S>> + '_ {
        let l = &self.linear;
        let listed = (0..l.len())
            .filter(|&k| carries(&l.out.cur[k]))
            .map(|k| (l.pairs[k], l.out.cur[k].force));
        let bonded = self.bonded_contact_forces();
        let mut all: Vec<_> = listed.chain(bonded).collect();
        all.sort_unstable_by_key(|c| c.0);
        all.into_iter().map(|(pair, f)| self.report(pair, f))
    }

    /// Each bond slot's pair with the forces on its second ball of its linear contact (while touching) and of
    /// its bond (while intact), in the committed state.
    #[allow(clippy::type_complexity)]
    fn bond_forces(&self) -> impl Iterator<Item = ((u32, u32), (Option<S::V>, Option<S::V>))> + '_ {
        self.bond_slots(|model, k, pair, balls, state| model.forces(k, pair, balls, state))
    }

    /// What `what` gives for each bond slot (its model, index, pair and committed state), with the slot's
    /// pair, in slot order.
    fn bond_slots<'a, T>(
        &'a self,
        what: impl Fn(&BondPairs, usize, (usize, usize), &BallView<S>, &BondedPair<S>) -> T + 'a,
    ) -> impl Iterator<Item = ((u32, u32), T)> + 'a {
        let contact = LinearPairs::new(&self.settings.linear);
        let c = &self.bonds.contacts;
        (0..c.len()).map(move |k| {
            let model = self.committed_bonds(&contact);
            let (i, j) = c.pairs[k];
            let pair = (i as usize, j as usize);
            let found = what(&model, k, pair, &self.balls.view(), &c.state.cur[k]);
            (c.pairs[k], found)
        })
    }

    /// The bond model over the committed bonds, whose pairs' contacts run `contact`.
    fn committed_bonds<'a>(&'a self, contact: &'a LinearPairs) -> BondPairs<'a> {
        BondPairs {
            geometry: &self.bonds.geometry,
            status: &self.bonds.status,
            contact,
        }
    }

    /// The bonded pairs' linear contact forces on ball 2 while their balls touch (their bonds' forces, a few
    /// products once the pair's motion is known, are dropped).
    fn bonded_contact_forces(&self) -> impl Iterator<Item = ((u32, u32), S::V)> + '_ {
        self.bond_forces()
            .filter_map(|(pair, (contact, _))| contact.map(|f| (pair, f)))
    }

    fn report(&self, (i, j): (u32, u32), force: S::V) -> ContactReport<S> {
        let b = &self.balls;
        let (i, j) = (i as usize, j as usize);
        let c = b.view().centres(i, j);
        let (_, arms) = c.gap_and_arms(b.radius[i], b.radius[j]);
        ContactReport {
            balls: (b.id[i], b.id[j]),
            force,
            // Every model's force acts halfway across the gap on the line of centres.
            point: c.point(b.position[i], arms.0),
        }
    }

    pub fn wall_contact_count(&self) -> usize {
        self.wall_contacts
            .state
            .cur
            .iter()
            .filter(|s| s.gap < 0.0)
            .count()
    }

    pub fn contact_count(&self) -> usize {
        let listed = self.linear.out.cur.iter().filter(|o| carries(o)).count();
        listed + self.bonded_contact_forces().count()
    }

    /// Intact bonds with their force on the second ball.
    pub fn bonds(&self) -> impl Iterator<Item = (ContactReport<S>, BondState<S>)> + '_ {
        self.bond_slots(|model, k, pair, balls, state| {
            model
                .bond_force(k, &state.bond, || balls.centres(pair.0, pair.1).normal)
                .map(|f| (f, state.bond))
        })
        .filter_map(|(pair, found)| found.map(|(f, bond)| (self.report(pair, f), bond)))
    }

    pub fn bond_count(&self) -> usize {
        self.bonds.intact_count()
    }

    // ---- joints ---------------------------------------------------------------------------------------

    /// Chooses the rule that decides which contacts are smooth joints; only before the first joint, since
    /// the rule has already decided the contacts of an installed joint.
    pub fn set_joint_rule(&mut self, rule: JointRule) -> Result<()> {
        if !self.joints.is_empty() {
            return Err(Error::invalid(
                "joint.rule",
                "set the rule before adding the first joint",
            ));
        }
        self.joints.rule = rule;
        Ok(())
    }

    pub fn joint_rule(&self) -> JointRule {
        self.joints.rule
    }

    pub fn joints(&self) -> &[Joint<S>] {
        &self.joints.planes
    }

    /// Installs a joint: marks the balls by side (for JSC) and turns every listed contact and intact bond that
    /// the rule gives the joint into a smooth joint, starting free of stress; bonds it replaces are retired
    /// without a break (a bonded joint glues their pairs instead). Returns the joint's index. A joint that
    /// misses the specimen is refused and nothing changes.
    pub fn add_joint(&mut self, joint: Joint<S>) -> Result<usize> {
        if self.stale {
            self.in_pool(|w| w.refresh())?;
        }
        let (x, r) = (&self.balls.position, &self.balls.radius);
        let k = self.joints.add(joint, x, r)? as usize;
        let bonded: std::collections::HashMap<(u32, u32), usize> = (0..self.bonds.contacts.len())
            .filter(|&b| self.bonds.runs_contact(b))
            .map(|b| (self.bonds.contacts.pairs[b], b))
            .collect();
        let mut candidates: Vec<(u32, u32)> = self.linear.pairs.clone();
        candidates.extend(bonded.keys().copied());
        candidates.sort_unstable();
        candidates.dedup();
        let mut taken = vec![];
        for p in candidates {
            let (i, j) = (p.0 as usize, p.1 as usize);
            let Some(a) = self.joints.assign_to(k, i, j, x) else {
                continue;
            };
            let bond = bonded.get(&p).copied();
            let glued = bond.is_some_and(|b| self.bonds.is_intact(b));
            taken.push((p, self.joints.contact(&a, glued)));
            if let Some(b) = bond {
                self.bonds.retire(b);
            }
        }
        let n = self.balls.len();
        let taken_pairs: HashSet<(u32, u32)> = taken.iter().map(|t| t.0).collect();
        let rest = self
            .linear
            .pairs
            .iter()
            .copied()
            .filter(|p| !taken_pairs.contains(p))
            .collect();
        self.linear = self.linear.rebuilt(n, rest, |_, _| LinearState::default());
        let old = &self.joints.contacts;
        taken.extend((0..old.len()).map(|c| (old.pairs[c], old.state.cur[c])));
        taken.sort_by_key(|t| t.0);
        self.joints.contacts = PairContacts::from_sorted(n, taken);
        self.stale = true;
        Ok(k)
    }

    /// Smooth-joint contacts, touching or not.
    pub fn joint_contacts(&self) -> impl Iterator<Item = JointContactReport<S>> + '_ {
        let c = &self.joints.contacts;
        (0..c.len()).map(move |k| {
            let s = &c.state.cur[k];
            let (i, j) = c.pairs[k];
            let p = &self.joints.params[s.joint as usize];
            let r = self.balls.radius[i as usize].min(self.balls.radius[j as usize]);
            let area = S::bond_section(p.radius_multiplier * r).area;
            JointContactReport {
                contact: self.report(c.pairs[k], c.out.cur[k].force),
                joint: s.joint as usize,
                normal: s.normal,
                area,
                normal_stress: s.normal_force / area,
                shear_force: s.shear_force,
                closure: s.closure,
                engaged: s.engaged,
                bonded: s.bonded,
            }
        })
    }

    /// Joint `k`'s side marks by ball index (JSC's up +1 and down -1; 0 for a ball added after the joint).
    pub fn side_marks(&self, k: usize) -> &[i8] {
        self.joints.marks(k)
    }

    /// The world as checkpoint bytes (see [`crate::checkpoint`]): loading them gives a world whose steps are
    /// the same, bit for bit, as this one's.
    pub fn checkpoint(&self) -> Vec<u8> {
        crate::checkpoint::encode(self, S::DIM)
    }

    /// A world from checkpoint bytes, refused (the field `checkpoint` named) when they come from another
    /// format version or dimension, are truncated or damaged, or describe an inconsistent state. It runs on
    /// rayon's global pool until [`World::set_threads`] says otherwise; results do not depend on it.
    pub fn from_checkpoint(bytes: &[u8]) -> Result<Self> {
        crate::checkpoint::decode(bytes, S::DIM)
    }

    /// Writes [`World::checkpoint`] to `path` (through a temporary file renamed over it, so a crash mid-write
    /// leaves an older file at `path` whole).
    pub fn save(&self, path: &std::path::Path) -> Result<()> {
        crate::checkpoint::save(self, S::DIM, path)
    }

    /// Reads a world [`World::save`] wrote.
    pub fn load(path: &std::path::Path) -> Result<Self> {
        crate::checkpoint::load(path, S::DIM)
    }

    /// What a loaded state must satisfy for a step not to index out of bounds: every list as long as its
    /// pairs, every pair, wall and joint index in range, every adjacency what its pairs give.
    fn check_loaded(&self) -> Result<()> {
        let n = self.balls.len();
        let inconsistent =
            |what: &str| Error::invalid("checkpoint", format!("inconsistent state: {what}"));
        // A value out of range is the file's fault here, not the caller's, so it is named as the checkpoint.
        self.settings
            .validate()
            .map_err(|e| inconsistent(&e.to_string()))?;
        for (name, ok) in [
            ("linear contacts", self.linear.is_consistent(n)),
            ("bonds", self.bonds.contacts.is_consistent(n)),
            ("joint contacts", self.joints.contacts.is_consistent(n)),
            (
                "wall contacts",
                self.wall_contacts.is_consistent(n, self.walls.len()),
            ),
        ] {
            if !ok {
                return Err(inconsistent(name));
            }
        }
        let bonds = self.bonds.contacts.len();
        if self.bonds.geometry.len() != bonds || self.bonds.status.len() != bonds {
            return Err(inconsistent("bond geometry"));
        }
        if !self.joints.is_consistent() {
            return Err(inconsistent("joints"));
        }
        if self.reference.len() != n && !self.stale {
            return Err(inconsistent("neighbour-list reference positions"));
        }
        Ok(())
    }

    /// Saves the world as a VTK frame (`.vtu`) for ParaView: see [`crate::vtk`].
    pub fn write_vtk(&self, path: &std::path::Path) -> Result<()> {
        crate::vtk::write(self, path)
    }

    pub fn joint_contact_count(&self) -> usize {
        self.joints.contacts.len()
    }

    /// Kinetic energy of the balls as they move: with density scaling, of their scaled inertia.
    pub fn kinetic_energy(&self) -> f64 {
        self.balls.kinetic_energy(&self.inertia_scale)
    }

    /// Density scaling's effect: the scaled over the true mass of all balls (1 without it).
    pub fn inertial_mass_ratio(&self) -> f64 {
        let m = &self.balls.mass;
        let scale = |i: usize| self.inertia_scale.get(i).copied().unwrap_or(1.0);
        let scaled: f64 = (0..m.len()).map(|i| m[i] * scale(i)).sum();
        scaled / m.iter().sum::<f64>().max(f64::MIN_POSITIVE)
    }

    /// Touching contacts of each ball (ball-ball, intact bonds, loaded smooth joints, walls), by ball index.
    pub fn contacts_per_ball(&self) -> Vec<u32> {
        let mut count = vec![0u32; self.balls.len()];
        // A bonded pair counts once, touching or not; its slot runs its linear contact.
        let bonded = self
            .bond_forces()
            .filter(|(_, (contact, bond))| contact.is_some() || bond.is_some())
            .map(|f| f.0);
        let l = &self.linear;
        let linear = (0..l.len())
            .filter(|&k| carries(&l.out.cur[k]))
            .map(|k| l.pairs[k]);
        let j = &self.joints.contacts;
        let joints = (0..j.len())
            .filter(|&k| j.state.cur[k].normal_force != 0.0)
            .map(|k| j.pairs[k]);
        for (a, b) in linear.chain(bonded).chain(joints) {
            count[a as usize] += 1;
            count[b as usize] += 1;
        }
        for (b, s) in self
            .wall_contacts
            .ball
            .iter()
            .zip(&self.wall_contacts.state.cur)
        {
            if s.gap < 0.0 {
                count[*b as usize] += 1;
            }
        }
        count
    }

    /// Mean out-of-balance force over the free balls divided by the mean contact force: the usual measure of
    /// how close an assembly is to static equilibrium (0 when it is there).
    pub fn unbalanced_force_ratio(&self) -> f64 {
        let b = &self.balls;
        let free: Vec<usize> = (0..b.len()).filter(|&i| !b.fixity[i].translation).collect();
        let unbalanced: f64 = free
            .iter()
            .map(|&i| (b.force[i] + b.external_force[i] + self.settings.gravity * b.mass[i]).norm())
            .sum::<f64>()
            / free.len().max(1) as f64;
        // A contact touches while it carries a force; a bonded pair's linear contact and bond count apart.
        let pairs = [&self.linear.out.cur, &self.joints.contacts.out.cur];
        let bonded = self
            .bond_forces()
            .flat_map(|(_, (contact, bond))| contact.into_iter().chain(bond));
        let (sum, n) = pairs
            .into_iter()
            .flatten()
            .map(|o| o.force)
            .chain(bonded)
            .chain(self.wall_contacts.out.cur.iter().map(|o| o.force))
            .map(|f| f.norm())
            .filter(|&f| f > 0.0)
            .fold((0.0, 0usize), |(s, n), f| (s + f, n + 1));
        if n == 0 || sum == 0.0 {
            return if unbalanced == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
        }
        unbalanced / (sum / n as f64)
    }

    // ---- the cycle ------------------------------------------------------------------------------------

    /// Advances `steps` steps; on error the world holds the state from before the failed step.
    pub fn cycle(&mut self, steps: u64) -> Result<()> {
        self.in_pool(|w| (0..steps).try_for_each(|_| w.step_once()))
    }

    /// Advances until the simulated time reaches `time`.
    pub fn cycle_until(&mut self, time: f64) -> Result<()> {
        crate::error::finite("time", time)?;
        self.in_pool(|w| {
            while w.time < time {
                w.step_once()?;
            }
            Ok(())
        })
    }

    fn in_pool<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R {
        match self.pool.clone() {
            Some(p) => p.install(|| f(self)),
            None => f(self),
        }
    }

    /// Brings forces, contacts and the critical timestep in line with the current positions after the scene
    /// changed, without advancing time.
    fn refresh(&mut self) -> Result<()> {
        if self.settings.skin.is_none() && !self.balls.is_empty() {
            self.skin = 0.25 * self.balls.radius.iter().sum::<f64>() / self.balls.len() as f64;
        } else if let Some(skin) = self.settings.skin {
            self.skin = skin;
        }
        self.advance_or_restore(0.0, true)?;
        self.stale = false;
        Ok(())
    }

    fn step_once(&mut self) -> Result<()> {
        if self.stale {
            self.refresh()?;
        }
        let clock = Instant::now();
        let dt = self.next_timestep()?;
        self.times.timestep += clock.elapsed();
        self.advance_or_restore(dt, false)?;
        self.time += dt;
        self.step += 1;
        self.dt = dt;
        Ok(())
    }

    /// How much the dashpots shrink the critical timestep. A dashpot acting on the half-step velocity is stable
    /// only while `w dt < 2 (sqrt(1 + zeta^2) - zeta)`, so the undamped estimate is scaled by
    /// `sqrt(1 + zeta^2) - zeta` for the strongest damping in the scene (exactly 1 without dashpots). A sticking
    /// contact's shear dashpot also damps the coupled slide-and-roll mode, whose damping ratio is
    /// `sqrt(1 + m R^2 / I)` times the shear one (3.5 under the root for a sphere, 3 for a disk): at the
    /// undamped estimate that mode went unstable from a shear damping ratio of about 0.5.
    fn dashpot_factor(&self) -> f64 {
        let roll = (1.0 + 1.0 / S::ball_inertia(1.0, 1.0)).sqrt();
        let zeta = std::iter::once(&self.settings.linear)
            .chain(self.walls.iter().map(|w| &w.contact))
            .map(|p| p.normal_damping.max(roll * p.shear_damping))
            .fold(0.0, f64::max);
        (1.0 + zeta * zeta).sqrt() - zeta
    }

    /// A step (or a refresh) that fails, by an error or by a panic a host catches (the C ABI does), leaves the
    /// world as it was: the walls, which move first, go back, and the balls are only committed at its end.
    fn advance_or_restore(&mut self, dt: f64, force_rebuild: bool) -> Result<()> {
        // Into a copy kept from step to step, so a step allocates nothing here.
        self.walls_before.clone_from(&self.walls);
        match catch_unwind(AssertUnwindSafe(|| self.advance(dt, force_rebuild))) {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => {
                std::mem::swap(&mut self.walls, &mut self.walls_before);
                Err(e)
            }
            Err(panic) => {
                std::mem::swap(&mut self.walls, &mut self.walls_before);
                resume_unwind(panic)
            }
        }
    }

    /// Stage 1: the timestep, from the stiffnesses of the last force pass.
    fn next_timestep(&self) -> Result<f64> {
        let step = self.step + 1;
        let critical = self.critical_dt;
        let dt = match self.settings.fixed_dt {
            Some(dt) if dt > critical => {
                let ball = self
                    .balls
                    .id
                    .get(self.limiting_ball)
                    .copied()
                    .unwrap_or_default();
                return Err(Error::Unstable {
                    step,
                    what: format!("fixed timestep {dt:e} s exceeds the critical timestep {critical:e} s set by ball {ball}"),
                });
            }
            Some(dt) => dt,
            None => {
                let wall_speed = self
                    .walls
                    .iter()
                    .map(|w| w.velocity.norm())
                    .fold(0.0, f64::max);
                // No ball may cross more than a quarter of the skin in one step, or it could reach a contact
                // the neighbour list does not hold yet; without balls there is nothing to reach (and no skin).
                let travel = if self.balls.is_empty() {
                    f64::INFINITY
                } else {
                    0.25 * self.skin / self.max_speed.max(wall_speed).max(f64::MIN_POSITIVE)
                };
                (self.settings.safety * critical)
                    .min(self.settings.max_dt)
                    .min(travel)
            }
        };
        if dt < self.settings.min_dt {
            let ball = self
                .balls
                .id
                .get(self.limiting_ball)
                .copied()
                .unwrap_or_default();
            return Err(Error::Unstable {
                step,
                what: format!(
                    "timestep {dt:e} s is below the floor {:e} s (set by ball {ball})",
                    self.settings.min_dt
                ),
            });
        }
        Ok(dt)
    }

    /// Stages 2 to 6 with timestep `dt` (0 for a refresh), committing only on success.
    fn advance(&mut self, dt: f64, force_rebuild: bool) -> Result<()> {
        let step = self.step + 1;
        let n = self.balls.len();
        self.scratch.resize(n);

        // 2. Law of motion.
        let clock = Instant::now();
        let scale = &self.inertia_scale[..if self.inertia_scale.len() == n { n } else { 0 }];
        let motion = law_of_motion(
            &self.balls,
            scale,
            &self.reference,
            &self.settings,
            dt,
            &mut self.scratch,
            self.hot,
        );
        if let Some(i) = motion.fault {
            return Err(self.ball_fault(step, i, "position or velocity is no longer finite"));
        }
        self.times.motion += clock.elapsed();

        // 3. Walls.
        let clock = Instant::now();
        for w in &mut self.walls {
            w.advance(dt);
        }
        self.times.walls += clock.elapsed();
        #[cfg(test)]
        assert!(!self.panic_in_step, "a panic injected by a test");

        // 4. Contact detection (Verlet skin).
        let clock = Instant::now();
        let (displacement, speed) = (motion.moved, motion.speed);
        let wall_moved = self.walls.iter().map(|w| w.moved).fold(0.0, f64::max);
        let rebuild = force_rebuild
            || self.reference.len() != n
            || 2.0 * displacement > self.skin
            || displacement + wall_moved > self.skin;
        let mut lists = rebuild
            .then(|| self.build_lists())
            .transpose()
            .map_err(|e| match e {
                // Balls placed too far apart are the host's input; balls a step has spread that far flew off.
                Error::InvalidArgument { reason, .. } if dt > 0.0 => {
                    Error::Unstable { step, what: reason }
                }
                e => e,
            })?;
        self.times.detection += clock.elapsed();

        // 5. Force-displacement, every model over its list, then the per-ball sums.
        let clock = Instant::now();
        let view = BallView {
            position: &self.scratch.position,
            velocity: &self.scratch.velocity,
            spin: &self.scratch.spin,
            radius: &self.balls.radius,
            mass: &self.balls.mass,
        };
        // A build's hand-over applies from this step on, and is kept only if the step commits.
        let handed_status = lists.as_mut().and_then(|l| l.bond_status.take());
        let (linear, joint_contacts, wall_contacts) = match lists.as_mut() {
            Some(l) => (&mut l.linear, &mut l.joints, &mut l.walls),
            None => (
                &mut self.linear,
                &mut self.joints.contacts,
                &mut self.wall_contacts,
            ),
        };
        let bond_status = handed_status.as_deref().unwrap_or(&self.bonds.status);
        let linear_model = LinearPairs::new(&self.settings.linear);
        let mut sums = BallSums {
            force: &mut self.scratch.force,
            moment: &mut self.scratch.moment,
        };
        let bond_model = BondPairs {
            geometry: &self.bonds.geometry,
            status: bond_status,
            contact: &linear_model,
        };
        let linear_deep = pair_pass(&view, linear, &linear_model, dt, &mut sums, self.hot)
            .first()
            .map(|&(k, TooDeep { overlap })| (linear.pairs[k], overlap));
        let bond_events = pair_pass(
            &view,
            &mut self.bonds.contacts,
            &bond_model,
            dt,
            &mut sums,
            self.hot,
        );
        let (mut failures, mut bond_deep) = (vec![], None);
        for (k, event) in bond_events {
            match event {
                BondEvent::Broke(f) => failures.push((k, f)),
                BondEvent::TooDeep(TooDeep { overlap }) => {
                    bond_deep = bond_deep.or(Some((self.bonds.contacts.pairs[k], overlap)))
                }
            }
        }
        let wall_deep = wall_pass(&view, &self.walls, wall_contacts, dt)
            .map(|(k, overlap)| ((wall_contacts.ball[k], u32::MAX), overlap));
        // A step that went too deep anywhere is refused; a ball-ball contact is named before a wall.
        if let Some(((i, j), overlap)) = linear_deep.or(bond_deep).or(wall_deep) {
            let what = if j == u32::MAX {
                format!(
                    "ball {} overlaps a wall by {overlap:e} m, more than its radius",
                    self.balls.id[i as usize]
                )
            } else {
                format!(
                    "contact between balls {} and {}: overlap {overlap:e} m exceeds the smaller radius",
                    self.balls.id[i as usize], self.balls.id[j as usize]
                )
            };
            return Err(Error::Unstable { step, what });
        }
        let joint_model = JointPairs {
            params: &self.joints.params,
            rest_positions: &self.joints.rest_positions,
            entry_closures: &self.joints.entry_closures,
        };
        let joint_events = pair_pass(&view, joint_contacts, &joint_model, dt, &mut sums, self.hot);
        let mut joint_breaks = Vec::new();
        for (k, event) in joint_events {
            match event {
                JointEvent::Broke(b) => joint_breaks.push((joint_contacts.pairs[k], b)),
                JointEvent::Overflow { closure } => {
                    let (i, j) = joint_contacts.pairs[k];
                    let what = format!(
                        "smooth joint between balls {} and {}: the closure {closure:e} m takes the \
                         exponential normal law beyond floating point",
                        self.balls.id[i as usize], self.balls.id[j as usize]
                    );
                    return Err(Error::Unstable { step, what });
                }
            }
        }
        self.times.forces += clock.elapsed();

        let clock = Instant::now();
        let outputs = [
            linear.outputs(),
            self.bonds.contacts.outputs(),
            joint_contacts.outputs(),
        ];
        if let Some(i) = gather(&outputs, wall_contacts, sums) {
            return Err(self.ball_fault(step, i, "contact force is no longer finite"));
        }
        // The critical timestep. The stiffness of linear contacts, intact bonds and walls is fixed from one
        // list build to the next, so it is summed only then, and mended for the balls of a bond that broke; a
        // joint's changes as it closes, so it is added in every step.
        let scaling = self.settings.density_scaling;
        let fresh = match &self.stiffness {
            Some(f) if !rebuild && self.resummed => Some(FixedStiffness::of_sums(
                f.sums.clone(),
                (&self.balls, scaling, &mut self.scratch.scale),
            )),
            Some(_) if !rebuild => None,
            _ => Some(fixed_stiffness(
                &view,
                &linear_model,
                linear,
                &bond_model,
                &self.bonds.contacts,
                (&self.walls, wall_contacts),
                (&self.balls, scaling, &mut self.scratch.scale),
            )),
        };
        let fixed = fresh.as_ref().or(self.stiffness.as_ref());
        // Density scaling's factors follow the stiffness, so they change where it is summed again.
        let rescaled = fresh.is_some() || !joint_contacts.is_empty();
        let critical = match fixed {
            Some(f) if joint_contacts.is_empty() => f.critical,
            Some(f) => {
                // Reused from step to step: a jointed scene allocates nothing here.
                let sums = &mut self.scratch.stiffness;
                sums.clone_from(&f.sums);
                let states = &joint_contacts.state.nxt;
                add_stiffness(sums, joint_contacts, states, &joint_model, &view);
                critical_dt(&self.balls, sums, scaling, &mut self.scratch.scale)
            }
            None => (f64::INFINITY, 0),
        };
        if !joint_contacts.is_empty() {
            entry_closures(
                &self.joints.params,
                (&joint_contacts.pairs, &joint_contacts.state.nxt),
                view.radius,
                &mut self.joints.stress_sums,
                &mut self.joints.entry_closures,
            );
        }
        self.times.gather += clock.elapsed();

        // 6. Wall forces and servo control.
        let clock = Instant::now();
        sum_wall_forces(
            &mut self.walls,
            wall_contacts,
            &self.balls.radius,
            &self.balls.mass,
        );
        // The servo gain divides by the timestep; before the first step there is none to use.
        let servo_dt = dt.max(self.dt);
        if servo_dt > 0.0 {
            for w in &mut self.walls {
                w.servo(servo_dt);
            }
        }
        self.times.servo += clock.elapsed();

        // Commit.
        let time = self.time + dt;
        if fresh.is_some() {
            self.stiffness = fresh;
            self.resummed = false;
        }
        let mut broke = Vec::new();
        if let Some(status) = handed_status {
            self.bonds.status = status;
        }
        for (k, BondFailure { failure, point }) in failures {
            let pair = self.bonds.contacts.pairs[k];
            broke.extend([pair.0 as usize, pair.1 as usize]);
            self.bonds.status[k] = BondStatus::Broken;
            self.log_break(step, time, pair, failure, point, false);
        }
        for (pair, BondFailure { failure, point }) in joint_breaks {
            self.log_break(step, time, pair, failure, point, true);
        }
        if let Some(l) = lists {
            self.linear = l.linear;
            self.joints.contacts = l.joints;
            self.wall_contacts = l.walls;
            self.reference = l.reference;
            for w in &mut self.walls {
                w.moved = 0.0;
            }
        }
        self.linear.commit();
        self.joints.contacts.commit();
        self.wall_contacts.commit();
        self.bonds.contacts.commit();
        let b = &mut self.balls;
        let s = &mut self.scratch;
        std::mem::swap(&mut b.position, &mut s.position);
        std::mem::swap(&mut b.velocity, &mut s.velocity);
        std::mem::swap(&mut b.spin, &mut s.spin);
        std::mem::swap(&mut b.force, &mut s.force);
        std::mem::swap(&mut b.moment, &mut s.moment);
        if rescaled {
            std::mem::swap(&mut self.inertia_scale, &mut s.scale);
        }
        self.critical_dt = critical.0 * self.dashpot_factor();
        self.limiting_ball = critical.1;
        self.max_speed = speed;
        self.resum_stiffness(&broke);
        Ok(())
    }

    /// Sums the fixed stiffness of `balls` again from the committed state, after bonds of theirs broke: a
    /// bonded test breaks bonds in most steps past its peak, and summing every ball again each time doubled
    /// the stage that does it in S2's 10,000 steps. The critical timestep follows in the next step, as it did
    /// from the whole sum. Until then the sums count as none, as they did when a break dropped them: a
    /// checkpoint stores none, and what reads them between steps reads none.
    fn resum_stiffness(&mut self, balls: &[usize]) {
        // Taken out while the models borrow the world: a panic on the way leaves none, to be summed again.
        let Some(mut fixed) = self.stiffness.take_if(|_| !balls.is_empty()) else {
            return;
        };
        let view = self.balls.view();
        let linear_model = LinearPairs::new(&self.settings.linear);
        let bond_model = self.committed_bonds(&linear_model);
        let (linear, bonds, walls) = (&self.linear, &self.bonds.contacts, &self.wall_contacts);
        for &i in balls {
            let mut sum = BallStiffness::default();
            add_ball_stiffness(&mut sum, i, linear, &linear.state.cur, &linear_model, &view);
            add_ball_stiffness(&mut sum, i, bonds, &bonds.state.cur, &bond_model, &view);
            add_ball_wall_stiffness(&mut sum, i, walls, view.radius, |k| {
                wall_stiffness(&self.walls, walls, k, view.radius, view.mass)
            });
            fixed.sums[i] = sum;
        }
        self.stiffness = Some(fixed);
        self.resummed = true;
    }

    fn log_break(
        &mut self,
        step: u64,
        time: f64,
        (i, j): (u32, u32),
        failure: crate::contact::parallel_bond::Failure,
        position: S::V,
        on_joint: bool,
    ) {
        self.breaks.push(BondBreak {
            step,
            time,
            position,
            mode: failure.mode,
            balls: (self.balls.id[i as usize], self.balls.id[j as usize]),
            sigma: failure.sigma,
            tau: failure.tau,
            on_joint,
        });
    }

    fn ball_fault(&self, step: u64, i: usize, what: &str) -> Error {
        Error::Unstable {
            step,
            what: format!("ball {}: {what}", self.balls.id[i]),
        }
    }

    fn build_lists(&self) -> Result<Lists<S>> {
        let x = &self.scratch.position;
        let r = &self.balls.radius;
        let n = x.len();
        let pairs = near_pairs::<S>(x, r, self.skin)?;
        let (pairs, handed, bond_status) = self.bonds.hand_over(pairs);
        let (linear_pairs, joint_pairs) = self.split_by_model(pairs, &handed);
        let linear = self.linear.rebuilt(n, linear_pairs, |i, j| {
            handed
                .binary_search_by_key(&(i, j), |h| h.0)
                .map_or_else(|_| LinearState::default(), |h| handed[h].1)
        });
        // A step writes every output before anything reads it, so the joints need only their states.
        let joints = PairContacts::from_sorted(n, joint_pairs);
        // A scene without walls does not visit its balls for them.
        let wall_pairs = if self.walls.is_empty() {
            Vec::new()
        } else {
            pairs_by_ball(n, |i, found| {
                for (k, w) in self.walls.iter().enumerate() {
                    if let Some(s) = w.distance_within(x[i], r[i] + self.skin) {
                        if s > -r[i] && s - r[i] < self.skin {
                            found.push((i as u32, k as u32));
                        }
                    }
                }
            })
        };
        let walls = self.wall_contacts.rebuilt(n, wall_pairs);
        Ok(Lists {
            linear,
            joints,
            walls,
            reference: x.clone(),
            bond_status,
        })
    }

    /// Stage 4's model assignment: a listed pair keeps its model (a contact a broken bond's slot `handed` over
    /// is a listed linear one); only a new pair goes through the joint rule (with its new state), and a scene
    /// without joints skips it.
    #[allow(clippy::type_complexity)]
    fn split_by_model(
        &self,
        pairs: Vec<(u32, u32)>,
        handed: &[((u32, u32), LinearState<S>)],
    ) -> (Vec<(u32, u32)>, Vec<((u32, u32), SmoothJointState<S>)>) {
        if self.joints.is_empty() {
            return (pairs, vec![]);
        }
        let x = &self.scratch.position;
        let (old_linear, old_joint) = (&self.linear.pairs, &self.joints.contacts.pairs);
        let mut listed = Walk::over(old_linear.len());
        let mut handed_over = Walk::over(handed.len());
        let mut jointed = Walk::over(old_joint.len());
        let (mut linear, mut joint) = (vec![], vec![]);
        for p in pairs {
            if listed.find(p, |k| old_linear[k]).is_some()
                || handed_over.find(p, |k| handed[k].0).is_some()
            {
                linear.push(p);
            } else if let Some(k) = jointed.find(p, |k| old_joint[k]) {
                joint.push((p, self.joints.contacts.state.cur[k]));
            } else if let Some(s) = self.joints.assign(p.0 as usize, p.1 as usize, x) {
                joint.push((p, SmoothJointState::new(s.joint, s.normal, false)));
            } else {
                linear.push(p);
            }
        }
        (linear, joint)
    }
}

/// Per ball, the stiffness of the contacts whose stiffness is fixed between list builds (linear, bonded pairs'
/// contacts and intact bonds, walls: every listed pair counts, touching or not, see `timestep.rs`), and the
/// critical timestep it sets.
#[derive(Clone, Debug)]
struct FixedStiffness {
    sums: Vec<BallStiffness>,
    critical: (f64, usize),
}

/// Whether a ball-ball contact carries a force in the committed step, which is how a linear contact, which
/// keeps no gap, tells that its balls touch.
fn carries<S: Space>(out: &SecondOut<S>) -> bool {
    out.force.norm2() > 0.0
}

fn fixed_stiffness<S: Space, L: PairModel<S>, B: PairModel<S>>(
    view: &BallView<S>,
    linear_model: &L,
    linear: &PairContacts<L::State, S>,
    bond_model: &B,
    bonds: &PairContacts<B::State, S>,
    (walls, wall_contacts): (&[Wall<S>], &WallContacts<S>),
    (balls, scaling, scale): (&Balls<S>, Option<f64>, &mut Vec<f64>),
) -> FixedStiffness {
    let mut sums = vec![BallStiffness::default(); view.radius.len()];
    add_stiffness(&mut sums, linear, &linear.state.cur, linear_model, view);
    add_stiffness(&mut sums, bonds, &bonds.state.cur, bond_model, view);
    add_wall_stiffness(&mut sums, wall_contacts, view.radius, |k| {
        wall_stiffness(walls, wall_contacts, k, view.radius, view.mass)
    });
    FixedStiffness::of_sums(sums, (balls, scaling, scale))
}

impl FixedStiffness {
    /// The sums and the critical timestep they set (with density scaling to `scaling`, `scale` receives the
    /// inertia factors).
    fn of_sums<S: Space>(
        sums: Vec<BallStiffness>,
        (balls, scaling, scale): (&Balls<S>, Option<f64>, &mut Vec<f64>),
    ) -> Self {
        FixedStiffness {
            critical: critical_dt(balls, &sums, scaling, scale),
            sums,
        }
    }
}

/// What stage 2 finds on its way over the balls, so that no other pass reads them again before the forces:
/// how far the farthest ball now is from where the neighbour lists were built (infinite without a
/// reference for every ball), the highest speed, and the first ball whose new state is not finite.
struct Motion {
    moved: f64,
    speed: f64,
    fault: Option<usize>,
}

/// Stage 2: `v += dt F/m` with local damping `F_i - alpha |F_i| sign(v_i)`, then `x += dt v`; the step's force
/// and moment sums start from zero here, where each ball's are in cache anyway. Runs in blocks of balls, each a
/// plain loop over the block's slices, so that no array is bounds-checked ball by ball. With the divisions
/// and the sign of [`BallStep`], this halved the stage against one ball at a time through rayon's iterator.
/// Each block runs in the `hot` copy.
fn law_of_motion<S: Space>(
    b: &Balls<S>,
    scale: &[f64],
    reference: &[S::V],
    s: &Settings<S>,
    dt: f64,
    out: &mut Scratch<S>,
    hot: HotCopy,
) -> Motion {
    let step = BallStep {
        b,
        scale,
        reference: (reference.len() == b.len()).then_some(reference),
        alpha: s.local_damping,
        gravity: s.gravity,
        dt,
    };
    let reach = out
        .position
        .par_chunks_mut(GRAIN)
        .zip(out.velocity.par_chunks_mut(GRAIN))
        .zip(out.spin.par_chunks_mut(GRAIN))
        .zip(out.force.par_chunks_mut(GRAIN))
        .zip(out.moment.par_chunks_mut(GRAIN))
        .enumerate()
        .map(|(c, ((((x, v), w), f), m))| {
            hot.run(
                #[inline(always)]
                || step.block(c * GRAIN, x, v, w, f, m),
            )
        })
        .reduce(|| Reach::NONE, Reach::max);
    Motion {
        moved: reach.moved2.sqrt(),
        speed: reach.speed2.sqrt(),
        fault: reach.fault,
    }
}

/// The largest squared displacement and squared speed over some balls (squared lengths: the root of the
/// largest is the largest root, to the bit), and the first of them gone non-finite.
#[derive(Clone, Copy)]
struct Reach {
    moved2: f64,
    speed2: f64,
    fault: Option<usize>,
}

impl Reach {
    const NONE: Reach = Reach {
        moved2: 0.0,
        speed2: 0.0,
        fault: None,
    };

    /// Over both sets of balls; the order does not matter, so neither does the thread count.
    #[inline(always)]
    fn max(self, o: Reach) -> Reach {
        Reach {
            moved2: self.moved2.max(o.moved2),
            speed2: self.speed2.max(o.speed2),
            fault: match (self.fault, o.fault) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            },
        }
    }
}

/// What the law of motion reads for every ball.
struct BallStep<'a, S: Space> {
    b: &'a Balls<S>,
    scale: &'a [f64],
    reference: Option<&'a [S::V]>,
    alpha: f64,
    gravity: S::V,
    dt: f64,
}

impl<S: Space> BallStep<'_, S> {
    /// Balls `first..` (at most `GRAIN`) into the block's slices of the step's arrays. The factors `dt / m`
    /// and `dt / I` are divided out for the whole block first, where the divisions go side by side instead of
    /// each holding up its ball's update.
    #[inline(always)]
    fn block(
        &self,
        first: usize,
        x: &mut [S::V],
        v: &mut [S::V],
        w: &mut [S::A],
        f: &mut [S::V],
        m: &mut [S::A],
    ) -> Reach {
        let (b, dt) = (self.b, self.dt);
        let balls = first..first + x.len();
        let (mut per_mass, mut per_inertia) = ([0.0; GRAIN], [0.0; GRAIN]);
        self.dt_over(first, &b.mass[balls.clone()], &mut per_mass);
        self.dt_over(first, &b.inertia[balls.clone()], &mut per_inertia);
        f.fill(S::V::zero());
        m.fill(S::A::zero());
        let (x0, v0, w0) = (
            &b.position[balls.clone()],
            &b.velocity[balls.clone()],
            &b.spin[balls.clone()],
        );
        let (force, moment) = (&b.force[balls.clone()], &b.moment[balls.clone()]);
        let (external_force, external_moment) = (
            &b.external_force[balls.clone()],
            &b.external_moment[balls.clone()],
        );
        let (mass, fixity) = (&b.mass[balls.clone()], &b.fixity[balls.clone()]);
        let reference = self.reference.map(|r| &r[balls]);
        let mut reach = Reach::NONE;
        for d in 0..x.len() {
            v[d] = if fixity[d].translation {
                v0[d]
            } else {
                let f = force[d] + external_force[d] + self.gravity * mass[d];
                v0[d] + self.damped(f, v0[d]) * per_mass[d]
            };
            w[d] = if fixity[d].rotation {
                w0[d]
            } else {
                let m = moment[d] + external_moment[d];
                w0[d] + self.damped(m, w0[d]) * per_inertia[d]
            };
            x[d] = x0[d] + v[d] * dt;
            let finite = x[d].is_finite() && v[d].is_finite() && w[d].is_finite();
            reach = reach.max(Reach {
                moved2: reference.map_or(f64::INFINITY, |r| (x[d] - r[d]).norm2()),
                speed2: v[d].norm2(),
                fault: (!finite).then_some(first + d),
            });
        }
        reach
    }

    /// `dt / (inertia * scale)` of each ball of a block from ball `first`, for its mass or its moment of
    /// inertia, a scale of 1 without density scaling.
    #[inline(always)]
    fn dt_over(&self, first: usize, inertia: &[f64], out: &mut [f64; GRAIN]) {
        let dt = self.dt;
        match self.scale.get(first..first + inertia.len()) {
            Some(scale) => {
                for ((o, &i), &s) in out.iter_mut().zip(inertia).zip(scale) {
                    *o = dt / (i * s);
                }
            }
            None => {
                for (o, &i) in out.iter_mut().zip(inertia) {
                    *o = dt / i;
                }
            }
        }
    }

    /// Local damping of force `f` on a ball moving at `v`, component by component:
    /// `f - alpha |f| sign(v)`, nothing where a component of `v` is zero.
    #[inline(always)]
    fn damped<V: Vector>(&self, f: V, v: V) -> V {
        let alpha = self.alpha;
        if alpha == 0.0 {
            return f;
        }
        // `sign(v)` as 1 or -1, and `v` itself where it is a zero (or NaN): the same bits as
        // `signum(v) * (v != 0)` in about half the instructions.
        let sign = |v: f64| if v.abs() > 0.0 { 1.0f64.copysign(v) } else { v };
        f.zip_map(v, |f, v| f - alpha * f.abs() * sign(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::{Vec3, D3};

    /// A world of walls only steps at the largest timestep, its walls moving: it used to stop with "timestep
    /// 0 s is below the floor", the travel limit taken over a skin of no balls.
    #[test]
    fn a_world_without_balls_steps_its_walls() {
        let mut w = World::<D3>::new(Settings::default()).unwrap();
        let wall = Wall::new(Vec3([0.0; 3]), Vec3([0.0, 0.0, 1.0]), w.settings().linear).unwrap();
        let k = w.add_wall(wall);
        w.set_wall_velocity(k, Vec3([0.0, 0.0, 0.5])).unwrap();
        w.cycle(4).unwrap();
        assert_eq!(w.time(), 4.0 * w.settings().max_dt);
        assert!((w.walls()[k].point.0[2] - 0.5 * w.time()).abs() < 1e-15);
    }

    /// A step that panics (a bug, which the C ABI catches) undoes itself like a failed one: the wall that had
    /// moved goes back, and the world keeps its own thread pool (it used to be left on rayon's global one).
    #[test]
    fn a_panicking_step_leaves_the_world_as_it_was() {
        let mut w = World::<D3>::new(Settings::default()).unwrap();
        w.set_threads(2).unwrap();
        w.add_ball(BallSpec::new(Vec3([0.0, 0.0, 0.0]), 0.01, 2650.0))
            .unwrap();
        let wall = Wall::new(
            Vec3([0.0, 0.0, -0.02]),
            Vec3([0.0, 0.0, 1.0]),
            w.settings().linear,
        )
        .unwrap();
        let k = w.add_wall(wall);
        w.set_wall_velocity(k, Vec3([0.0, 0.0, 1.0])).unwrap();
        w.cycle(3).unwrap();
        let (wall_at, steps) = (w.walls()[k].point, w.steps());
        w.panic_in_step = true;
        let caught = catch_unwind(AssertUnwindSafe(|| w.cycle(1)));
        assert!(caught.is_err(), "the injected panic did not happen");
        assert_eq!(
            w.walls()[k].point,
            wall_at,
            "the wall stayed where the failed step moved it"
        );
        assert_eq!(w.steps(), steps);
        assert!(w.pool.is_some(), "the world lost its thread pool");
        w.panic_in_step = false;
        w.cycle(1).unwrap();
        assert!(w.walls()[k].point.get(2) > wall_at.get(2));
    }

    /// Weakly bonded balls on a jittered lattice over a floor, under gravity and shaken, so that bonds break
    /// in many steps between list builds.
    fn breaking_block<S: Space>(per_axis: usize) -> World<S> {
        let r = 1e-3;
        let up = crate::space::unit::<S::V>(S::DIM - 1);
        let mut w = World::<S>::new(Settings {
            gravity: up * -9.81,
            ..Settings::default()
        })
        .unwrap();
        let mut rng = crate::rng::Rng::new(5);
        let sites = (0..per_axis.pow(S::DIM as u32))
            .map(|n| S::V::from_fn(|k| ((n / per_axis.pow(k as u32)) % per_axis) as f64 + 0.5));
        for site in sites {
            let x = site * (2.02 * r) + S::V::from_fn(|_| rng.range(-0.005, 0.005) * r);
            let mut spec = BallSpec::new(x, rng.range(0.9, 1.04) * r, 2650.0);
            spec.velocity = S::V::from_fn(|_| rng.range(-0.5, 0.5));
            w.add_ball(spec).unwrap();
        }
        w.add_wall(Wall::new(S::V::zero(), up, w.settings().linear).unwrap());
        let strength = crate::Strength {
            mean: 1e6,
            std: 5e5,
        };
        let bonds = BondParams {
            modulus: 1e8,
            stiffness_ratio: 1.5,
            radius_multiplier: 1.0,
            tensile: strength,
            cohesion: strength,
            friction_angle: 0.5,
        };
        w.set_bond_params(bonds, 3).unwrap();
        assert!(w.install_bonds(0.25 * r).unwrap() > w.balls().len());
        w
    }

    /// After bonds break, the stiffness sums of their balls are summed again alone; every ball's sum has the
    /// bits that summing them all again from the committed state gives, walls and linear contacts included.
    fn mended_sums_have_the_bits_of_new_ones<S: Space>(per_axis: usize) {
        let mut w = breaking_block::<S>(per_axis);
        // The twin drops its sums where bonds broke, as the kernel did before it mended them.
        let mut twin = w.clone();
        let mut mended = 0;
        for _ in 0..3000 {
            w.cycle(1).unwrap();
            twin.cycle(1).unwrap();
            assert_eq!(w.critical_dt.to_bits(), twin.critical_dt.to_bits());
            assert!(w.balls.position == twin.balls.position);
            if !w.resummed {
                continue;
            }
            twin.stiffness = None;
            twin.resummed = false;
            mended += 1;
            let view = w.balls.view();
            let linear_model = LinearPairs::new(&w.settings.linear);
            let bond_model = w.committed_bonds(&linear_model);
            let again = fixed_stiffness(
                &view,
                &linear_model,
                &w.linear,
                &bond_model,
                &w.bonds.contacts,
                (&w.walls, &w.wall_contacts),
                (&w.balls, None, &mut Vec::new()),
            );
            let bits = |s: &[BallStiffness]| -> Vec<(u64, u64)> {
                s.iter().map(|b| (b.kt.to_bits(), b.kr.to_bits())).collect()
            };
            let mended_sums = &w.stiffness.as_ref().expect("mended sums").sums;
            assert!(bits(mended_sums) == bits(&again.sums), "step {}", w.steps());
        }
        // Past one gather block, some balls are side 2 of contacts from an earlier block.
        assert!(w.balls.len() > crate::contact::gather_block(w.balls.len()));
        assert!(!w.linear.is_empty() && !w.wall_contacts.is_empty());
        assert!(mended > 20, "bonds broke in {mended} steps only");
    }

    #[test]
    fn mended_stiffness_sums_have_the_bits_of_new_ones_2d() {
        mended_sums_have_the_bits_of_new_ones::<crate::D2>(24);
    }

    #[test]
    fn mended_stiffness_sums_have_the_bits_of_new_ones_3d() {
        mended_sums_have_the_bits_of_new_ones::<D3>(9);
    }
}
