//! The contact store. Contacts of one model live together in flat arrays (one list per model: linear
//! ball-ball, linear ball-wall, parallel bonds), so a scene without bonds stores and loops over none. Each
//! list is double-buffered: a force pass reads `cur` and writes `nxt`, and only a step that succeeds swaps
//! them, which is what keeps the state before a failed step readable.

pub mod linear;
pub mod parallel_bond;

use crate::space::{Space, Vector};

/// What a contact contributes to its two balls in one force pass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactOut<S: Space> {
    /// Force on side 2 (side 1 gets its negative).
    pub force: S::V,
    /// Where the force acts, for the moments about the ball centres.
    pub point: S::V,
    /// Pure couple on side 2 (side 1 gets its negative); only bonds carry one.
    pub couple: S::A,
    /// Translational stiffness, shear stiffness (whose lever arm adds rotational stiffness) and pure
    /// rotational stiffness this contact adds to each of its balls, for the critical timestep.
    pub kt: f64,
    pub ks: f64,
    pub kr: f64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Slot<St, S: Space> {
    pub state: St,
    pub out: ContactOut<S>,
}

/// For each ball, the contacts it takes part in, as `contact << 1 | side` with side 1 encoded as 0.
#[derive(Clone, Debug, Default)]
pub struct Adjacency {
    offsets: Vec<u32>,
    entries: Vec<u32>,
}

impl Adjacency {
    pub fn from_pairs(balls: usize, pairs: &[(u32, u32)]) -> Self {
        let mut offsets = vec![0u32; balls + 1];
        for &(i, j) in pairs {
            offsets[i as usize + 1] += 1;
            offsets[j as usize + 1] += 1;
        }
        for b in 1..offsets.len() {
            offsets[b] += offsets[b - 1];
        }
        let mut fill = offsets.clone();
        let mut entries = vec![0u32; 2 * pairs.len()];
        for (k, &(i, j)) in pairs.iter().enumerate() {
            let k = k as u32;
            entries[fill[i as usize] as usize] = k << 1;
            fill[i as usize] += 1;
            entries[fill[j as usize] as usize] = (k << 1) | 1;
            fill[j as usize] += 1;
        }
        Adjacency { offsets, entries }
    }

    #[inline(always)]
    pub fn of(&self, ball: usize) -> &[u32] {
        match (self.offsets.get(ball), self.offsets.get(ball + 1)) {
            (Some(&a), Some(&b)) => &self.entries[a as usize..b as usize],
            _ => &[],
        }
    }
}

/// Contacts between two balls of one model, sorted by `(i, j)` so history can be carried by merge.
#[derive(Clone, Debug, Default)]
pub struct PairContacts<St, S: Space> {
    pub pairs: Vec<(u32, u32)>,
    pub cur: Vec<Slot<St, S>>,
    pub nxt: Vec<Slot<St, S>>,
    pub adjacency: Adjacency,
}

impl<St: Copy + Default, S: Space> PairContacts<St, S> {
    /// A new list over `pairs` (sorted), keeping the state of every pair the old list also had.
    pub fn rebuilt(
        &self,
        balls: usize,
        pairs: Vec<(u32, u32)>,
        fresh: impl Fn(u32, u32) -> St,
    ) -> Self {
        let mut cur = Vec::with_capacity(pairs.len());
        let mut old = 0;
        for &p in &pairs {
            while old < self.pairs.len() && self.pairs[old] < p {
                old += 1;
            }
            if old < self.pairs.len() && self.pairs[old] == p {
                cur.push(self.cur[old]);
            } else {
                cur.push(Slot {
                    state: fresh(p.0, p.1),
                    out: ContactOut::default(),
                });
            }
        }
        let adjacency = Adjacency::from_pairs(balls, &pairs);
        PairContacts {
            nxt: cur.clone(),
            cur,
            pairs,
            adjacency,
        }
    }

    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    pub fn commit(&mut self) {
        std::mem::swap(&mut self.cur, &mut self.nxt);
    }
}

/// Ball-wall contacts, in ball order so each ball's run is contiguous.
#[derive(Clone, Debug, Default)]
pub struct WallContacts<S: Space> {
    pub ball: Vec<u32>,
    pub wall: Vec<u32>,
    pub cur: Vec<Slot<linear::LinearState<S>, S>>,
    pub nxt: Vec<Slot<linear::LinearState<S>, S>>,
    /// Start of each ball's run.
    pub offsets: Vec<u32>,
}

impl<S: Space> WallContacts<S> {
    /// A new list over `(ball, wall)` pairs (sorted), keeping the state of the pairs the old list had.
    pub fn rebuilt(&self, balls: usize, pairs: Vec<(u32, u32)>) -> Self {
        let mut cur = Vec::with_capacity(pairs.len());
        let mut old = 0;
        for &p in &pairs {
            while old < self.ball.len() && (self.ball[old], self.wall[old]) < p {
                old += 1;
            }
            if old < self.ball.len() && (self.ball[old], self.wall[old]) == p {
                cur.push(self.cur[old]);
            } else {
                let state = linear::LinearState {
                    gap: f64::INFINITY,
                    ..Default::default()
                };
                cur.push(Slot {
                    state,
                    out: ContactOut::default(),
                });
            }
        }
        let mut offsets = vec![0u32; balls + 1];
        for &(b, _) in &pairs {
            offsets[b as usize + 1] += 1;
        }
        for b in 1..offsets.len() {
            offsets[b] += offsets[b - 1];
        }
        WallContacts {
            ball: pairs.iter().map(|p| p.0).collect(),
            wall: pairs.iter().map(|p| p.1).collect(),
            nxt: cur.clone(),
            cur,
            offsets,
        }
    }

    pub fn of(&self, ball: usize) -> std::ops::Range<usize> {
        match (self.offsets.get(ball), self.offsets.get(ball + 1)) {
            (Some(&a), Some(&b)) => a as usize..b as usize,
            _ => 0..0,
        }
    }

    pub fn len(&self) -> usize {
        self.ball.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ball.is_empty()
    }

    pub fn commit(&mut self) {
        std::mem::swap(&mut self.cur, &mut self.nxt);
    }
}

/// The renumbering `Balls::remove` implies: ball `from` moved into slot `to`, whose ball is gone. Maps a ball
/// index to its new one, or `None` for the removed ball.
pub(crate) fn ball_removed(to: u32, from: u32) -> impl Fn(u32) -> Option<u32> {
    move |b| match b {
        b if b == to => None,
        b if b == from => Some(to),
        b => Some(b),
    }
}

/// Keeps the entries whose new key `map` gives, re-sorted by it when `sorted`; returns the old index of each.
fn remap_keys<K: Copy + Ord>(
    keys: &[K],
    map: impl Fn(K) -> Option<K>,
    sorted: bool,
) -> Vec<(usize, K)> {
    let mut kept: Vec<(usize, K)> = keys
        .iter()
        .enumerate()
        .filter_map(|(k, &p)| map(p).map(|q| (k, q)))
        .collect();
    if sorted {
        kept.sort_by_key(|e| e.1);
    }
    kept
}

/// Contact history that refers to its two sides: when renumbering swaps which ball is side 1, the history must
/// be seen from the other side.
pub trait Sided {
    fn swapped(self) -> Self;
}

impl<St: Copy + Sided, S: Space> PairContacts<St, S> {
    /// Keeps the contacts `map` gives a new pair (and their history), in `(i, j)` order when `sorted`; returns
    /// the old index of every kept contact, for the data kept beside the list.
    pub(crate) fn remap(
        &mut self,
        balls: usize,
        map: impl Fn(u32) -> Option<u32>,
        sorted: bool,
    ) -> Vec<usize> {
        let pair = |(i, j): (u32, u32)| Some((map(i)?, map(j)?));
        let mut kept = remap_keys(&self.pairs, pair, false);
        let mut cur: Vec<Slot<St, S>> = kept.iter().map(|e| self.cur[e.0]).collect();
        for (e, slot) in kept.iter_mut().zip(cur.iter_mut()) {
            if e.1 .0 > e.1 .1 {
                e.1 = (e.1 .1, e.1 .0);
                slot.state = slot.state.swapped();
            }
        }
        let mut order: Vec<usize> = (0..kept.len()).collect();
        if sorted {
            order.sort_by_key(|&k| kept[k].1);
        }
        self.pairs = order.iter().map(|&k| kept[k].1).collect();
        self.cur = order.iter().map(|&k| cur[k]).collect();
        self.nxt = self.cur.clone();
        self.adjacency = Adjacency::from_pairs(balls, &self.pairs);
        order.into_iter().map(|k| kept[k].0).collect()
    }
}

impl<S: Space> WallContacts<S> {
    /// Keeps the contacts `map` gives a new `(ball, wall)` (and their history), in that order.
    pub(crate) fn remap(&mut self, balls: usize, map: impl Fn((u32, u32)) -> Option<(u32, u32)>) {
        let keys: Vec<(u32, u32)> = self
            .ball
            .iter()
            .copied()
            .zip(self.wall.iter().copied())
            .collect();
        let kept = remap_keys(&keys, map, true);
        let pairs: Vec<(u32, u32)> = kept.iter().map(|e| e.1).collect();
        let renamed = WallContacts {
            ball: pairs.iter().map(|p| p.0).collect(),
            wall: pairs.iter().map(|p| p.1).collect(),
            cur: kept.iter().map(|e| self.cur[e.0]).collect(),
            ..WallContacts::default()
        };
        *self = renamed.rebuilt(balls, pairs);
    }
}

/// The geometry and relative motion of a ball pair: normal from ball 1 to ball 2, gap, contact point halfway
/// across the gap (or overlap), velocity of ball 2's surface point relative to ball 1's there.
#[derive(Clone, Copy, Debug)]
pub struct PairMotion<S: Space> {
    pub normal: S::V,
    pub gap: f64,
    pub point: S::V,
    pub relative_velocity: S::V,
    pub relative_spin: S::A,
    pub mean_spin: S::A,
}

/// The ball arrays a force pass reads.
#[derive(Clone, Copy)]
pub struct BallView<'a, S: Space> {
    pub position: &'a [S::V],
    pub velocity: &'a [S::V],
    pub spin: &'a [S::A],
    pub radius: &'a [f64],
    pub mass: &'a [f64],
}

impl<S: Space> BallView<'_, S> {
    #[inline(always)]
    pub fn pair(&self, i: usize, j: usize) -> PairMotion<S> {
        let d = self.position[j] - self.position[i];
        let dist = d.norm();
        let (ri, rj) = (self.radius[i], self.radius[j]);
        // Coincident centres have no normal; any unit vector will do, the overlap check rejects the pair.
        let normal = if dist > 0.0 {
            d * (1.0 / dist)
        } else {
            S::V::from_fn(|k| if k == 0 { 1.0 } else { 0.0 })
        };
        let gap = dist - ri - rj;
        let point = self.position[i] + normal * (ri + 0.5 * gap);
        let surface =
            |b: usize| self.velocity[b] + S::spin_cross(self.spin[b], point - self.position[b]);
        PairMotion {
            normal,
            gap,
            point,
            relative_velocity: surface(j) - surface(i),
            relative_spin: self.spin[j] - self.spin[i],
            mean_spin: (self.spin[i] + self.spin[j]) * 0.5,
        }
    }

    #[inline(always)]
    pub fn effective_mass(&self, i: usize, j: usize) -> f64 {
        self.mass[i] * self.mass[j] / (self.mass[i] + self.mass[j])
    }
}
