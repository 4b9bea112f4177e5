//! `World<S>` and its cycle. One step reads top to bottom as the six stages of `physics.md`:
//! timestep, law of motion, walls, contact detection, force-displacement, servo. Every stage writes into
//! scratch buffers; only a step that passes every check swaps them in, so after an error the world holds the
//! state from before the failed step.

use std::collections::HashSet;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::ball::{BallSpec, Balls, Fixity};
use crate::contact::linear::{Kinematics, LinearParams, LinearState};
use crate::contact::parallel_bond::{
    BondGeometry, BondKinematics, BondParams, BondState, BreakMode, Failure,
};
use crate::contact::{
    ball_removed, Adjacency, BallView, ContactOut, PairContacts, Slot, WallContacts,
};
use crate::error::{finite_vector, non_negative, positive, Error, Result};
use crate::grid::near_pairs;
use crate::rng::Rng;
use crate::space::{Space, Vector};
use crate::timestep::{ball_critical_dt, min_dt};
use crate::wall::{Wall, WallMotion};

/// Below this many items a parallel loop is not split further: rayon's overhead would exceed the work.
const GRAIN: usize = 512;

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
        positive("settings.safety", self.safety)?;
        if let Some(dt) = self.fixed_dt {
            positive("settings.fixed_dt", dt)?;
        }
        positive("settings.min_dt", self.min_dt)?;
        positive("settings.max_dt", self.max_dt)?;
        if let Some(skin) = self.skin {
            positive("settings.skin", skin)?;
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
}

/// A contact as a host reads it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactReport<S: Space> {
    pub balls: (u64, u64),
    /// Force on the second ball.
    pub force: S::V,
    pub point: S::V,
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

#[derive(Clone, Debug, Default)]
struct Bonds<S: Space> {
    contacts: PairContacts<BondState<S>, S>,
    geometry: Vec<BondGeometry>,
    intact: Vec<bool>,
    params: Option<BondParams>,
    rng: Option<Rng>,
}

/// The next step's ball state, written by the stages and swapped in on success.
#[derive(Clone, Debug, Default)]
struct Scratch<S: Space> {
    position: Vec<S::V>,
    velocity: Vec<S::V>,
    spin: Vec<S::A>,
    force: Vec<S::V>,
    moment: Vec<S::A>,
}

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
    walls: WallContacts<S>,
    reference: Vec<S::V>,
}

pub struct World<S: Space> {
    balls: Balls<S>,
    walls: Vec<Wall<S>>,
    settings: Settings<S>,
    linear: PairContacts<LinearState<S>, S>,
    wall_contacts: WallContacts<S>,
    bonds: Bonds<S>,
    /// Positions at the last neighbour-list build.
    reference: Vec<S::V>,
    skin: f64,
    scratch: Scratch<S>,
    critical_dt: f64,
    limiting_ball: usize,
    dt: f64,
    max_speed: f64,
    time: f64,
    step: u64,
    stale: bool,
    breaks: Vec<BondBreak<S>>,
    times: StageTimes,
    threads: usize,
    pool: Option<rayon::ThreadPool>,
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
            reference: self.reference.clone(),
            skin: self.skin,
            scratch: self.scratch.clone(),
            critical_dt: self.critical_dt,
            limiting_ball: self.limiting_ball,
            dt: self.dt,
            max_speed: self.max_speed,
            time: self.time,
            step: self.step,
            stale: self.stale,
            breaks: self.breaks.clone(),
            times: self.times,
            threads: 0,
            pool: None,
        };
        // Building a pool of a size that worked before does not fail short of the OS refusing threads, and
        // then the copy still runs correctly on rayon's global pool.
        let _ = w.set_threads(self.threads);
        w
    }
}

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
            reference: vec![],
            skin: 0.0,
            scratch: Scratch::default(),
            critical_dt: f64::INFINITY,
            limiting_ball: 0,
            dt: 0.0,
            max_speed: 0.0,
            time: 0.0,
            step: 0,
            stale: true,
            breaks: vec![],
            times: StageTimes::default(),
            threads: 0,
            pool: None,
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
            Some(pool)
        };
        self.threads = threads;
        Ok(())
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
        let b = &mut self.bonds;
        let kept = b.contacts.remap(n, &map, false);
        b.geometry = kept.iter().map(|&k| b.geometry[k]).collect();
        b.intact = kept.iter().map(|&k| b.intact[k]).collect();
        self.reference.clear();
        self.stale = true;
        Ok(())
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
        Ok(())
    }

    pub fn set_spin(&mut self, id: u64, w: S::A) -> Result<()> {
        let i = self.balls.index_of(id)?;
        self.balls.spin[i] = finite_vector("ball.spin", w)?;
        Ok(())
    }

    pub fn set_position(&mut self, id: u64, x: S::V) -> Result<()> {
        let i = self.balls.index_of(id)?;
        self.balls.position[i] = finite_vector("ball.position", x)?;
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
        let candidates = near_pairs::<S>(&self.balls.position, &self.balls.radius, gap_tolerance);
        let existing: HashSet<(u32, u32)> = self.bonds.contacts.pairs.iter().copied().collect();
        let new: Vec<(u32, u32)> = candidates
            .into_iter()
            .filter(|p| !existing.contains(p))
            .collect();
        for &(i, j) in &new {
            self.bond_indices(i, j)?;
        }
        self.finish_bonds();
        Ok(new.len())
    }

    /// Bonds two given balls.
    pub fn add_bond(&mut self, a: u64, b: u64) -> Result<()> {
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
        let pair = (i.min(j), i.max(j));
        if self.bonds.contacts.pairs.contains(&pair) {
            return Err(Error::invalid(
                "bond.balls",
                format!("balls {a} and {b} are already bonded"),
            ));
        }
        self.bond_indices(pair.0, pair.1)?;
        self.finish_bonds();
        Ok(())
    }

    fn bond_indices(&mut self, i: u32, j: u32) -> Result<()> {
        let b = &mut self.bonds;
        let (Some(params), Some(rng)) = (b.params, b.rng.as_mut()) else {
            return Err(Error::invalid(
                "bond.params",
                "set the parallel-bond parameters before installing bonds",
            ));
        };
        let (ri, rj) = (self.balls.radius[i as usize], self.balls.radius[j as usize]);
        b.geometry.push(params.install::<S>(ri, rj, rng));
        let d = self.balls.position[j as usize] - self.balls.position[i as usize];
        let normal = d * (1.0 / d.norm().max(f64::MIN_POSITIVE));
        let slot = Slot {
            state: BondState {
                normal,
                ..Default::default()
            },
            out: ContactOut::default(),
        };
        b.contacts.pairs.push((i, j));
        b.contacts.cur.push(slot);
        b.contacts.nxt.push(slot);
        b.intact.push(true);
        Ok(())
    }

    fn finish_bonds(&mut self) {
        self.bonds.contacts.adjacency =
            Adjacency::from_pairs(self.balls.len(), &self.bonds.contacts.pairs);
        self.stale = true;
    }

    /// Zeroes the force and moment carried by every bond and the shear force of every linear contact, so a
    /// freshly bonded sample starts free of locked-in bond stress.
    pub fn reset_contact_forces(&mut self) {
        for s in self.bonds.contacts.cur.iter_mut() {
            s.state = BondState {
                normal: s.state.normal,
                ..Default::default()
            };
        }
        for s in self
            .linear
            .cur
            .iter_mut()
            .chain(self.wall_contacts.cur.iter_mut())
        {
            s.state.shear_force = S::V::zero();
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

    /// The critical timestep from the last force pass, and the id of the ball that sets it.
    pub fn critical_timestep(&self) -> (f64, Option<u64>) {
        (
            self.critical_dt,
            self.balls.id.get(self.limiting_ball).copied(),
        )
    }

    pub fn stage_times(&self) -> StageTimes {
        self.times
    }

    pub fn breaks(&self) -> &[BondBreak<S>] {
        &self.breaks
    }

    /// Ball-ball linear contacts that are touching.
    pub fn contacts(&self) -> impl Iterator<Item = ContactReport<S>> + '_ {
        self.linear
            .pairs
            .iter()
            .zip(&self.linear.cur)
            .filter(|(_, s)| s.state.gap < 0.0)
            .map(|(&(i, j), s)| ContactReport {
                balls: (self.balls.id[i as usize], self.balls.id[j as usize]),
                force: s.out.force,
                point: s.out.point,
            })
    }

    pub fn wall_contact_count(&self) -> usize {
        self.wall_contacts
            .cur
            .iter()
            .filter(|s| s.state.gap < 0.0)
            .count()
    }

    pub fn contact_count(&self) -> usize {
        self.linear.cur.iter().filter(|s| s.state.gap < 0.0).count()
    }

    /// Intact bonds with their force on the second ball.
    pub fn bonds(&self) -> impl Iterator<Item = (ContactReport<S>, BondState<S>)> + '_ {
        let b = &self.bonds;
        b.contacts
            .pairs
            .iter()
            .zip(&b.contacts.cur)
            .zip(&b.intact)
            .filter(|(_, &ok)| ok)
            .map(|((&(i, j), s), _)| {
                let report = ContactReport {
                    balls: (self.balls.id[i as usize], self.balls.id[j as usize]),
                    force: s.out.force,
                    point: s.out.point,
                };
                (report, s.state)
            })
    }

    pub fn bond_count(&self) -> usize {
        self.bonds.intact.iter().filter(|&&ok| ok).count()
    }

    pub fn kinetic_energy(&self) -> f64 {
        self.balls.kinetic_energy()
    }

    /// Touching contacts of each ball (ball-ball, intact bonds, walls), by ball index.
    pub fn contacts_per_ball(&self) -> Vec<u32> {
        let mut count = vec![0u32; self.balls.len()];
        let touching = self
            .linear
            .pairs
            .iter()
            .zip(&self.linear.cur)
            .filter(|(_, s)| s.state.gap < 0.0);
        let bonded: HashSet<(u32, u32)> =
            (self.bonds.contacts.pairs.iter().zip(&self.bonds.intact))
                .filter(|(_, &ok)| ok)
                .map(|(p, _)| *p)
                .collect();
        let linear_only = touching.map(|(p, _)| *p).filter(|p| !bonded.contains(p));
        for (i, j) in linear_only.chain(bonded.iter().copied()) {
            count[i as usize] += 1;
            count[j as usize] += 1;
        }
        for (b, s) in self.wall_contacts.ball.iter().zip(&self.wall_contacts.cur) {
            if s.state.gap < 0.0 {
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
        let forces = self
            .linear
            .cur
            .iter()
            .filter(|s| s.state.gap < 0.0)
            .map(|s| s.out.force.norm());
        let walls = self
            .wall_contacts
            .cur
            .iter()
            .filter(|s| s.state.gap < 0.0)
            .map(|s| s.out.force.norm());
        let bonds = self
            .bonds
            .contacts
            .cur
            .iter()
            .map(|s| s.out.force.norm())
            .filter(|&f| f > 0.0);
        let (sum, n) = forces
            .chain(walls)
            .chain(bonds)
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
        let pool = self.pool.take();
        let result = match &pool {
            Some(p) => p.install(|| f(self)),
            None => f(self),
        };
        self.pool = pool;
        result
    }

    /// Brings forces, contacts and the critical timestep in line with the current positions after the scene
    /// changed, without advancing time.
    fn refresh(&mut self) -> Result<()> {
        if self.settings.skin.is_none() && !self.balls.is_empty() {
            self.skin = 0.25 * self.balls.radius.iter().sum::<f64>() / self.balls.len() as f64;
        } else if let Some(skin) = self.settings.skin {
            self.skin = skin;
        }
        self.advance(0.0, true)?;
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
        self.advance(dt, false)?;
        self.time += dt;
        self.step += 1;
        self.dt = dt;
        Ok(())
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
                // the neighbour list does not hold yet.
                let travel =
                    0.25 * self.skin / self.max_speed.max(wall_speed).max(f64::MIN_POSITIVE);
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
        if let Some(i) = law_of_motion(&self.balls, &self.settings, dt, &mut self.scratch) {
            return Err(self.ball_fault(step, i, "position or velocity is no longer finite"));
        }
        self.times.motion += clock.elapsed();

        // 3. Walls.
        let clock = Instant::now();
        let walls_before = self.walls.clone();
        for w in &mut self.walls {
            w.advance(dt);
        }
        self.times.walls += clock.elapsed();

        // 4. Contact detection (Verlet skin).
        let clock = Instant::now();
        let (displacement, speed) = self.displacement_and_speed();
        let wall_moved = self.walls.iter().map(|w| w.moved).fold(0.0, f64::max);
        let rebuild = force_rebuild
            || self.reference.len() != n
            || 2.0 * displacement > self.skin
            || displacement + wall_moved > self.skin;
        let mut lists = rebuild.then(|| self.build_lists());
        self.times.detection += clock.elapsed();

        // 5. Force-displacement, then the per-ball sums.
        let clock = Instant::now();
        let view = BallView {
            position: &self.scratch.position,
            velocity: &self.scratch.velocity,
            spin: &self.scratch.spin,
            radius: &self.balls.radius,
            mass: &self.balls.mass,
        };
        let (linear, wall_contacts) = match lists.as_mut() {
            Some(l) => (&mut l.linear, &mut l.walls),
            None => (&mut self.linear, &mut self.wall_contacts),
        };
        let fault = linear_pass(&view, linear, &self.settings.linear, dt)
            .map(|k| {
                (
                    linear.pairs[k].0,
                    linear.pairs[k].1,
                    -linear.nxt[k].state.gap,
                )
            })
            .or_else(|| {
                wall_pass(&view, &self.walls, wall_contacts, dt).map(|k| {
                    (
                        wall_contacts.ball[k],
                        u32::MAX,
                        -wall_contacts.nxt[k].state.gap,
                    )
                })
            });
        if let Some((i, j, overlap)) = fault {
            self.walls = walls_before;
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
        let failures = bond_pass(&view, &mut self.bonds, dt);
        self.times.forces += clock.elapsed();

        let clock = Instant::now();
        let (critical, limiting, bad) = gather(
            &self.balls,
            linear,
            wall_contacts,
            &self.bonds,
            &mut self.scratch,
        );
        if let Some(i) = bad {
            self.walls = walls_before;
            return Err(self.ball_fault(step, i, "contact force is no longer finite"));
        }
        self.times.gather += clock.elapsed();

        // 6. Wall forces and servo control.
        let clock = Instant::now();
        sum_wall_forces(&mut self.walls, wall_contacts);
        // The servo gain divides by the timestep; before the first step there is none to use.
        let servo_dt = dt.max(self.dt);
        if servo_dt > 0.0 {
            for w in &mut self.walls {
                w.servo(servo_dt);
            }
        }
        self.times.servo += clock.elapsed();

        // Commit.
        for (k, failure, point) in failures {
            let (i, j) = self.bonds.contacts.pairs[k];
            self.bonds.intact[k] = false;
            self.breaks.push(BondBreak {
                step,
                time: self.time + dt,
                position: point,
                mode: failure.mode,
                balls: (self.balls.id[i as usize], self.balls.id[j as usize]),
                sigma: failure.sigma,
                tau: failure.tau,
            });
        }
        if let Some(l) = lists {
            self.linear = l.linear;
            self.wall_contacts = l.walls;
            self.reference = l.reference;
            for w in &mut self.walls {
                w.moved = 0.0;
            }
        }
        self.linear.commit();
        self.wall_contacts.commit();
        self.bonds.contacts.commit();
        let b = &mut self.balls;
        let s = &mut self.scratch;
        std::mem::swap(&mut b.position, &mut s.position);
        std::mem::swap(&mut b.velocity, &mut s.velocity);
        std::mem::swap(&mut b.spin, &mut s.spin);
        std::mem::swap(&mut b.force, &mut s.force);
        std::mem::swap(&mut b.moment, &mut s.moment);
        self.critical_dt = critical;
        self.limiting_ball = limiting;
        self.max_speed = speed;
        Ok(())
    }

    fn ball_fault(&self, step: u64, i: usize, what: &str) -> Error {
        Error::Unstable {
            step,
            what: format!("ball {}: {what}", self.balls.id[i]),
        }
    }

    /// Largest displacement since the last build and largest speed, over the scratch state.
    fn displacement_and_speed(&self) -> (f64, f64) {
        let s = &self.scratch;
        // Without a reference (balls added or removed) every ball counts as having moved too far.
        let fresh = self.reference.len() != s.position.len();
        (0..s.position.len())
            .into_par_iter()
            .with_min_len(GRAIN)
            .map(|i| {
                let moved = if fresh {
                    f64::INFINITY
                } else {
                    (s.position[i] - self.reference[i]).norm()
                };
                (moved, s.velocity[i].norm())
            })
            .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)))
    }

    fn build_lists(&self) -> Lists<S> {
        let x = &self.scratch.position;
        let r = &self.balls.radius;
        let n = x.len();
        let pairs = near_pairs::<S>(x, r, self.skin);
        let linear = self.linear.rebuilt(n, pairs, |_, _| LinearState {
            gap: f64::INFINITY,
            ..Default::default()
        });
        let mut wall_pairs = vec![];
        for i in 0..n {
            for (k, w) in self.walls.iter().enumerate() {
                if let Some(s) = w.distance_within(x[i], r[i] + self.skin) {
                    if s > -r[i] && s - r[i] < self.skin {
                        wall_pairs.push((i as u32, k as u32));
                    }
                }
            }
        }
        let walls = self.wall_contacts.rebuilt(n, wall_pairs);
        Lists {
            linear,
            walls,
            reference: x.clone(),
        }
    }
}

/// Stage 2: `v += dt F/m` with local damping `F_i - alpha |F_i| sign(v_i)`, then `x += dt v`. Returns the first
/// ball whose new state is not finite.
fn law_of_motion<S: Space>(
    b: &Balls<S>,
    s: &Settings<S>,
    dt: f64,
    out: &mut Scratch<S>,
) -> Option<usize> {
    let alpha = s.local_damping;
    let damp = |f: f64, v: f64| f - alpha * f.abs() * v.signum() * f64::from(v != 0.0);
    out.position
        .par_iter_mut()
        .zip(out.velocity.par_iter_mut())
        .zip(out.spin.par_iter_mut())
        .enumerate()
        .with_min_len(GRAIN)
        .filter_map(|(i, ((x, v), w))| {
            *v = if b.fixity[i].translation {
                b.velocity[i]
            } else {
                let f = b.force[i] + b.external_force[i] + s.gravity * b.mass[i];
                b.velocity[i] + f.zip_map(b.velocity[i], damp) * (dt / b.mass[i])
            };
            *w = if b.fixity[i].rotation {
                b.spin[i]
            } else {
                let m = b.moment[i] + b.external_moment[i];
                b.spin[i] + m.zip_map(b.spin[i], damp) * (dt / b.inertia[i])
            };
            *x = b.position[i] + *v * dt;
            (!(x.is_finite() && v.is_finite() && w.is_finite())).then_some(i)
        })
        .min()
}

/// Linear ball-ball contacts; returns the first contact whose overlap exceeds the smaller radius.
fn linear_pass<S: Space>(
    view: &BallView<S>,
    c: &mut PairContacts<LinearState<S>, S>,
    params: &LinearParams,
    dt: f64,
) -> Option<usize> {
    let (pairs, cur) = (&c.pairs, &c.cur);
    c.nxt
        .par_iter_mut()
        .enumerate()
        .with_min_len(GRAIN)
        .filter_map(|(k, slot)| {
            let (i, j) = (pairs[k].0 as usize, pairs[k].1 as usize);
            let m = view.pair(i, j);
            let r = view.radius[i].min(view.radius[j]);
            let law = params.law::<S>(
                r,
                view.radius[i] + view.radius[j],
                view.effective_mass(i, j),
            );
            let kin = Kinematics {
                normal: m.normal,
                gap: m.gap,
                relative_velocity: m.relative_velocity,
                mean_spin: m.mean_spin,
            };
            let (state, force) = law.update(&cur[k].state, &kin, dt);
            let out = ContactOut {
                force,
                point: m.point,
                couple: S::A::zero(),
                kt: law.stiffness(),
                ks: law.ks,
                kr: 0.0,
            };
            *slot = Slot { state, out };
            (-m.gap > r).then_some(k)
        })
        .min()
}

/// Ball-wall contacts (the ball is side 1, the wall side 2); returns the first contact overlapping by more than
/// the ball's radius.
fn wall_pass<S: Space>(
    view: &BallView<S>,
    walls: &[Wall<S>],
    c: &mut WallContacts<S>,
    dt: f64,
) -> Option<usize> {
    let (balls, wall_of, cur) = (&c.ball, &c.wall, &c.cur);
    c.nxt
        .par_iter_mut()
        .enumerate()
        .with_min_len(GRAIN)
        .filter_map(|(k, slot)| {
            let (b, w) = (balls[k] as usize, &walls[wall_of[k] as usize]);
            let (x, r) = (view.position[b], view.radius[b]);
            let normal = -w.normal;
            let gap = w.distance(x).map_or(f64::INFINITY, |s| s - r);
            let point = x + normal * (r + 0.5 * gap.min(r));
            let surface = view.velocity[b] + S::spin_cross(view.spin[b], point - x);
            let law = w.contact.law::<S>(r, r, view.mass[b]);
            let kin = Kinematics {
                normal,
                gap,
                relative_velocity: w.velocity - surface,
                mean_spin: S::A::zero(),
            };
            let (state, force) = law.update(&cur[k].state, &kin, dt);
            let out = ContactOut {
                force,
                point,
                couple: S::A::zero(),
                kt: law.stiffness(),
                ks: law.ks,
                kr: 0.0,
            };
            *slot = Slot { state, out };
            (-gap > r).then_some(k)
        })
        .min()
}

/// Parallel bonds; returns the bonds that failed in this pass, in bond order.
fn bond_pass<S: Space>(
    view: &BallView<S>,
    bonds: &mut Bonds<S>,
    dt: f64,
) -> Vec<(usize, Failure, S::V)> {
    let c = &mut bonds.contacts;
    let (pairs, cur, geometry, intact) = (&c.pairs, &c.cur, &bonds.geometry, &bonds.intact);
    c.nxt
        .par_iter_mut()
        .enumerate()
        .with_min_len(GRAIN)
        .filter_map(|(k, slot)| {
            if !intact[k] {
                *slot = Slot::default();
                return None;
            }
            let (i, j) = (pairs[k].0 as usize, pairs[k].1 as usize);
            let m = view.pair(i, j);
            let kin = BondKinematics {
                normal: m.normal,
                relative_velocity: m.relative_velocity,
                relative_spin: m.relative_spin,
                mean_spin: m.mean_spin,
            };
            let g = &geometry[k];
            let u = g.update(&cur[k].state, &kin, dt);
            let (kt, kr) = g.stiffness();
            let out = ContactOut {
                force: u.force,
                point: m.point,
                couple: u.couple,
                kt,
                ks: g.ks * g.section.area,
                kr,
            };
            *slot = Slot {
                state: u.state,
                out,
            };
            u.failure.map(|f| (k, f, m.point))
        })
        .collect()
}

/// Sums every contact's force and moment onto its balls, each ball reading its own contacts in a fixed order
/// (no shared accumulation, so the sums do not depend on the thread count). Also returns the critical timestep,
/// the ball that sets it, and the first ball whose force is not finite.
fn gather<S: Space>(
    b: &Balls<S>,
    linear: &PairContacts<LinearState<S>, S>,
    walls: &WallContacts<S>,
    bonds: &Bonds<S>,
    out: &mut Scratch<S>,
) -> (f64, usize, Option<usize>) {
    let x = &out.position;
    let (dt, limiting, bad) = out
        .force
        .par_iter_mut()
        .zip(out.moment.par_iter_mut())
        .enumerate()
        .with_min_len(GRAIN)
        .map(|(i, (force, moment))| {
            let (mut f, mut m, mut kt, mut kr) = (S::V::zero(), S::A::zero(), 0.0, 0.0);
            let r2 = b.radius[i] * b.radius[i];
            let mut add = |o: &ContactOut<S>, side2: bool| {
                let (fo, co) = if side2 {
                    (o.force, o.couple)
                } else {
                    (-o.force, -o.couple)
                };
                f += fo;
                m += S::cross(o.point - x[i], fo) + co;
                kt += o.kt;
                kr += o.ks * r2 + o.kr;
            };
            for &e in linear.adjacency.of(i) {
                add(&linear.nxt[(e >> 1) as usize].out, e & 1 == 1);
            }
            for &e in bonds.contacts.adjacency.of(i) {
                add(&bonds.contacts.nxt[(e >> 1) as usize].out, e & 1 == 1);
            }
            for k in walls.of(i) {
                add(&walls.nxt[k].out, false);
            }
            *force = f;
            *moment = m;
            let dt = ball_critical_dt(b.mass[i], b.inertia[i], kt, kr, b.fixity[i]);
            (
                dt,
                i,
                if f.is_finite() && m.is_finite() {
                    usize::MAX
                } else {
                    i
                },
            )
        })
        .reduce(
            || (f64::INFINITY, usize::MAX, usize::MAX),
            |a, c| {
                let (dt, i) = min_dt((a.0, a.1), (c.0, c.1));
                (dt, i, a.2.min(c.2))
            },
        );
    (dt, limiting, (bad != usize::MAX).then_some(bad))
}

/// The force balls put on each wall is the negative of what the wall puts on them, summed in contact order.
fn sum_wall_forces<S: Space>(walls: &mut [Wall<S>], c: &WallContacts<S>) {
    for w in walls.iter_mut() {
        w.force = S::V::zero();
        w.stiffness = 0.0;
    }
    for k in 0..c.len() {
        let w = &mut walls[c.wall[k] as usize];
        let slot = &c.nxt[k];
        w.force += slot.out.force;
        if slot.state.gap < 0.0 {
            w.stiffness += slot.out.kt - slot.out.ks;
        }
    }
}
