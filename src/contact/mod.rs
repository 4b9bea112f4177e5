//! The contact store and the contract every contact model keeps. Contacts of one model live together in flat
//! arrays (one list per model: linear ball-ball, linear ball-wall, parallel bonds, smooth joints), so a scene
//! without bonds or joints stores and loops over none. A bonded pair's linear contact lives in its bond's
//! slot, not in the linear list, so that one pass works out the pair's motion for both (a broken bond's
//! slot keeps it until the next list build hands it to the linear list). State and output are kept apart
//! and both are double-buffered: a force pass reads `cur` and writes `nxt`, and only a step that succeeds
//! swaps them, which is what keeps the state before a failed step readable.
//!
//! A ball-ball model implements [`PairModel`]: from the pair's motion and its old state it returns the new
//! state, what the contact puts on its balls ([`ContactOut`]) and an optional event (a bond break, a contact
//! gone wrong). [`pair_pass`] runs any model over its list; [`gather`] sums every list onto the balls.

pub mod linear;
pub mod parallel_bond;
pub mod smooth_joint;

use rayon::prelude::*;

use crate::ball::Balls;
use crate::cpu::HotCopy;
use crate::lanes::{blend_fields, Real};
#[cfg(target_arch = "x86_64")]
use crate::lanes::{field_mask, lane_of, load_rows, Rows, LANES};
use crate::memory::held;
use crate::space::{Arith, Space, Vector};
use crate::timestep::{ball_critical_dt, inertia_scale, min_dt};

/// Below this many items a parallel loop is not split further: rayon's overhead would exceed the work.
pub const GRAIN: usize = 512;
/// What a contact puts on its two balls in one force pass: the force on side 2 (side 1 gets its negative) and
/// the moment about each ball's centre, so the gather only adds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactOut<X: Arith> {
    pub force: X::V,
    pub moment1: X::A,
    pub moment2: X::A,
}

blend_fields!([X: Arith] ContactOut<X> { force, moment1, moment2 });

impl<X: Arith> ContactOut<X> {
    /// `force` on side 2 acting on the line of centres (unit `normal` from ball 1 to ball 2), `arms` from the
    /// two centres: both moments are `arm (f x n)`.
    #[inline(always)]
    pub fn on_centre_line(force: X::V, normal: X::V, arms: (X::R, X::R)) -> Self {
        let t = X::cross(force, normal);
        ContactOut {
            force,
            moment1: t * arms.0,
            moment2: t * arms.1,
        }
    }

    /// With a pure `couple` on side 2 (a bond's) besides the force.
    #[inline(always)]
    pub fn coupled(self, couple: X::A) -> Self {
        ContactOut {
            moment1: self.moment1 + -couple,
            moment2: self.moment2 + couple,
            ..self
        }
    }

    /// `force` on side 2 acting at `point`, between balls at `x1`, `x2`.
    #[inline(always)]
    pub fn at(force: X::V, point: X::V, x1: X::V, x2: X::V) -> Self {
        ContactOut {
            force,
            moment1: X::cross(point - x1, -force),
            moment2: X::cross(point - x2, force),
        }
    }

    /// What a ball-ball list keeps of it.
    #[inline(always)]
    pub fn second(&self) -> SecondOut<X> {
        SecondOut {
            force: self.force,
            moment: self.moment2,
        }
    }
}

/// What a ball-ball list keeps of a contact's output: its force and moment on the second ball. The first
/// ball's share is summed by the pass itself, which runs ball by ball over each ball's own contacts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct SecondOut<X: Arith> {
    pub force: X::V,
    pub moment: X::A,
}

// SAFETY: `repr(C)`, a vector and an angular quantity, which `Lanes` widens field by field.
#[cfg(target_arch = "x86_64")]
unsafe impl<S: Space> Rows for SecondOut<S> {
    type Wide = SecondOut<S::Wide>;
}

/// Stiffness a contact adds to each of its balls, for the critical timestep: translational, shear (whose
/// lever arm adds rotational stiffness) and pure rotational.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stiffness {
    pub kt: f64,
    pub ks: f64,
    pub kr: f64,
}

/// A ball's summed translational and rotational contact stiffness.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BallStiffness {
    pub kt: f64,
    pub kr: f64,
}

impl BallStiffness {
    #[inline(always)]
    fn add(&mut self, s: Stiffness, radius: f64) {
        self.kt += s.kt;
        self.kr += s.ks * (radius * radius) + s.kr;
    }
}

/// A committed array and the one the running step writes; `commit` makes the written one current.
#[derive(Clone, Debug, Default)]
pub struct Buffered<T> {
    pub cur: Vec<T>,
    pub nxt: Vec<T>,
}

held!([T] Buffered<T> { cur, nxt });

impl<T: Clone> Buffered<T> {
    fn new(cur: Vec<T>) -> Self {
        Buffered {
            nxt: cur.clone(),
            cur,
        }
    }

    pub fn push(&mut self, value: T) {
        self.cur.push(value.clone());
        self.nxt.push(value);
    }

    pub fn commit(&mut self) {
        std::mem::swap(&mut self.cur, &mut self.nxt);
    }

    /// The committed values the step may not have rewritten, copied into the step's array too.
    pub fn sync(&mut self) {
        self.nxt.clone_from(&self.cur);
    }

    fn picked(&self, old: &[usize]) -> Self {
        Buffered::new(old.iter().map(|&k| self.cur[k].clone()).collect())
    }
}

impl<T> Buffered<T> {
    /// Both arrays hold `n` values (a checkpoint's list is checked by it).
    fn holds(&self, n: usize) -> bool {
        self.cur.len() == n && self.nxt.len() == n
    }
}

/// How a contact's state is kept between steps.
pub trait ContactState: Copy + Default + Send + Sync + Sided {
    /// The state with its locked-in shear (and bond) loads removed, so a freshly bonded sample starts free of
    /// them; what follows from the geometry alone (a linear contact's normal force) stays.
    fn relaxed(self) -> Self;
}

/// One ball-ball contact model, statically dispatched: [`pair_pass`] is generic over it, so the hot loop has
/// no virtual call. `k` is the contact's index in its list, for models keeping per-contact fixed data.
pub trait PairModel<S: Space>: Sync {
    type State: ContactState;
    /// What the pass reports besides forces.
    type Event: Send;
    /// Whether the stiffness changes with the state from step to step (the MSJCM stiffens as it closes). A
    /// static model's stiffness is summed once per neighbour-list build (and after a bond breaks), not in
    /// every step.
    const DYNAMIC_STIFFNESS: bool;
    /// What the pass works out for the next contact while this one is updated: a contact's update is one
    /// long chain of dependent operations, and the next one's first links (a root and a division, say) then
    /// overlap it instead of stalling at its start. `()` for a model that wants none.
    type Ahead: Copy + Default;
    fn ahead(&self, pair: (u32, u32), balls: &BallView<S>) -> Self::Ahead;
    fn update(
        &self,
        k: usize,
        pair: (usize, usize),
        balls: &BallView<S>,
        ahead: Self::Ahead,
        old: &Self::State,
        dt: f64,
    ) -> (Self::State, ContactOut<S>, Option<Self::Event>);
    /// The stiffness of contact `k` in `state`.
    fn stiffness(
        &self,
        k: usize,
        pair: (usize, usize),
        balls: &BallView<S>,
        state: &Self::State,
    ) -> Stiffness;

    /// Whether the AVX-512 copy runs the model eight contacts at once ([`PairModel::update_lanes`]).
    const LANES: bool = false;

    /// Updates the contacts of `lanes` at once, each in a lane of the AVX-512 registers, and gives each lane's
    /// share on its first ball; [`PairModel::update`] works out again, one at a time, the lanes it returns
    /// besides (those with an event, say). A model without a lane form returns them all.
    #[cfg(target_arch = "x86_64")]
    fn update_lanes(&self, lanes: Lanes<S, Self::State>) -> (SecondOut<S::Wide>, u8) {
        (SecondOut::default(), lanes.valid)
    }
}

/// Up to eight consecutive contacts of a list, as a pass hands them to [`PairModel::update_lanes`]: from
/// contact `first` on, those of the lanes of `valid` (the first few). The model writes their new states and
/// second-ball outputs into `state` and `out`, lane `l` at index `l`.
#[cfg(target_arch = "x86_64")]
pub struct Lanes<'a, S: Space, St> {
    pub first: usize,
    pub valid: u8,
    pub balls: &'a BallView<'a, S>,
    pub pairs: &'a [(u32, u32)],
    pub cur: &'a [St],
    pub dt: f64,
    pub state: &'a mut [St],
    pub out: &'a mut [SecondOut<S>],
}

#[cfg(target_arch = "x86_64")]
impl<S: Space, St> Lanes<'_, S, St> {
    /// The index of the first or (`second`) the second ball of each lane's pair (zero outside `valid`).
    #[inline(always)]
    pub fn balls_of(&self, second: bool) -> [usize; LANES] {
        std::array::from_fn(|l| {
            self.pairs
                .get(l)
                .map_or(0, |&(i, j)| if second { j } else { i } as usize)
        })
    }
}

/// How many contacts ahead a pass asks the cache for the second ball's values, in a scene of at least
/// [`PREFETCH_FROM_BALLS`]. The second ball of a contact lies anywhere in the ball arrays, and an update is too
/// long a chain of operations for the CPU to reach the next contacts' loads on its own, so without the hint
/// each contact of a large scene starts by waiting on them. Eight gave S1 and S2 more than four or sixteen
/// (docs/performance.md, eleventh session).
const PREFETCH_DISTANCE: usize = 8;

/// The smallest scene whose passes give the hints. Where the balls stay in cache the hints only cost: 10% of
/// the 2D genesis's force pass at 300 balls, about 15% of the 3D one's at 4,832. S2 (10,000 balls) and S1
/// (20,000) gain; between 4,832 and 10,000 the gate is not tuned, and it counts balls, not the bytes a pass
/// reads of them (fewer in 2D).
const PREFETCH_FROM_BALLS: usize = 8192;

/// Balls per parallel work item of a pass that runs ball by ball.
const BALL_BLOCK: usize = GRAIN;

/// Balls per block of the gather on more than one thread. It streams each list's contacts of a block's balls
/// and adds the shares whose second ball lies in the block, where its sums are in cache; a contact from an
/// earlier block it reads through the adjacency. The blocks follow from the ball count alone, so that a
/// list's adjacency does too (a checkpoint holds it). Larger blocks leave fewer contacts to the scattered
/// reads; a few dozen of them still spread the work over the threads.
pub(crate) fn gather_block(balls: usize) -> usize {
    (balls / 16).clamp(GRAIN, 32 * GRAIN)
}

/// Runs `model` over every contact of `list`, ball by ball: each ball's own contacts (it is side 1) are
/// updated together, their share of force and moment added to the ball's `sums` on the spot, the second
/// ball's share written for the gather, each block in the `hot` copy. Returns the events in contact order (so
/// what is done with them does not depend on the thread count).
pub fn pair_pass<S: Space, M: PairModel<S>>(
    balls: &BallView<S>,
    list: &mut PairContacts<M::State, S>,
    model: &M,
    dt: f64,
    sums: &mut BallSums<S>,
    hot: HotCopy,
) -> Vec<(usize, M::Event)> {
    if list.is_empty() {
        return Vec::new();
    }
    let pass = Pass {
        balls,
        model,
        dt,
        hot,
        prefetch: balls.radius.len() >= PREFETCH_FROM_BALLS,
        pairs: &list.pairs,
        cur: &list.state.cur,
        adjacency: &list.adjacency,
    };
    let n = sums.force.len();
    let block = PassBlock {
        first: 0,
        state: &mut list.state.nxt,
        out: &mut list.out.nxt,
        force: sums.force,
        moment: sums.moment,
    };
    pass.run(block, n.div_ceil(BALL_BLOCK))
}

/// What every block of a pass reads.
struct Pass<'a, S: Space, M: PairModel<S>> {
    balls: &'a BallView<'a, S>,
    model: &'a M,
    dt: f64,
    hot: HotCopy,
    prefetch: bool,
    pairs: &'a [(u32, u32)],
    cur: &'a [M::State],
    adjacency: &'a Adjacency,
}

/// A run of balls from `first` and what a pass writes for them: their own contacts' states and outputs (one
/// run of the sorted list) and their sums.
struct PassBlock<'b, S: Space, St> {
    first: usize,
    state: &'b mut [St],
    out: &'b mut [SecondOut<S>],
    force: &'b mut [S::V],
    moment: &'b mut [S::A],
}

impl<S: Space, M: PairModel<S>> Pass<'_, S, M> {
    /// Halves the balls at a block boundary (and their contacts where that ball's run starts) until one block
    /// is left, so the parallel split allocates nothing; the events come back in contact order.
    fn run(&self, b: PassBlock<S, M::State>, blocks: usize) -> Vec<(usize, M::Event)> {
        if blocks <= 1 {
            return self.hot.run(
                #[inline(always)]
                || {
                    #[cfg(target_arch = "x86_64")]
                    if M::LANES && self.hot == HotCopy::Avx512 {
                        return self.lane_block(b);
                    }
                    self.block(b)
                },
            );
        }
        let half = blocks / 2;
        let split = b.first + half * BALL_BLOCK;
        let (contacts, width) = (
            self.adjacency.owned_from(split) - self.adjacency.owned_from(b.first),
            split - b.first,
        );
        let (s1, s2) = b.state.split_at_mut(contacts);
        let (o1, o2) = b.out.split_at_mut(contacts);
        let (f1, f2) = b.force.split_at_mut(width);
        let (m1, m2) = b.moment.split_at_mut(width);
        let low = PassBlock {
            first: b.first,
            state: s1,
            out: o1,
            force: f1,
            moment: m1,
        };
        let high = PassBlock {
            first: split,
            state: s2,
            out: o2,
            force: f2,
            moment: m2,
        };
        let (mut events, later) =
            rayon::join(|| self.run(low, half), || self.run(high, blocks - half));
        events.extend(later);
        events
    }

    #[inline(always)]
    fn block(&self, b: PassBlock<S, M::State>) -> Vec<(usize, M::Event)> {
        let start = self.adjacency.owned_from(b.first);
        // Past the block's last contact this works out the next block's first, unused; past the list, none.
        let ahead_of = |k: usize| {
            self.pairs
                .get(k)
                .map_or_else(M::Ahead::default, |&p| self.model.ahead(p, self.balls))
        };
        let mut next = ahead_of(start);
        let mut events = Vec::new();
        for (d, (f, m)) in b.force.iter_mut().zip(b.moment.iter_mut()).enumerate() {
            let i = b.first + d;
            for k in self.adjacency.owned(i) {
                let pair = (i, self.pairs[k].1 as usize);
                if self.prefetch {
                    if let Some(&(_, j)) = self.pairs.get(k + PREFETCH_DISTANCE) {
                        self.balls.prefetch(j as usize);
                    }
                }
                let ahead = std::mem::replace(&mut next, ahead_of(k + 1));
                let (s, o, event) =
                    self.model
                        .update(k, pair, self.balls, ahead, &self.cur[k], self.dt);
                b.state[k - start] = s;
                b.out[k - start] = o.second();
                *f -= o.force;
                *m += o.moment1;
                if let Some(e) = event {
                    events.push((k, e));
                }
            }
        }
        events
    }

    /// [`Pass::block`] eight contacts at a time, in lanes. Each ball's sums still add its contacts' shares in
    /// contact order, and each lane gives its contact the bits `block` would, so the sums are the same too.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn lane_block(&self, b: PassBlock<S, M::State>) -> Vec<(usize, M::Event)> {
        let start = self.adjacency.owned_from(b.first);
        let end = start + b.state.len();
        let mut events = Vec::new();
        for first in (start..end).step_by(LANES) {
            let n = (end - first).min(LANES);
            let (from, to) = (first - start, first - start + n);
            let valid = field_mask(n);
            let lanes = Lanes {
                first,
                valid,
                balls: self.balls,
                pairs: &self.pairs[first..first + n],
                cur: &self.cur[first..first + n],
                dt: self.dt,
                state: &mut b.state[from..to],
                out: &mut b.out[from..to],
            };
            // SAFETY: this is the AVX-512 copy.
            let (shares, again) = unsafe {
                crate::cpu::avx512_apart(
                    #[inline(always)]
                    || self.model.update_lanes(lanes),
                )
            };
            for l in 0..n {
                let k = first + l;
                let pair = (self.pairs[k].0 as usize, self.pairs[k].1 as usize);
                let share = if again & (1 << l) == 0 {
                    lane_of::<SecondOut<S>>(&shares, l)
                } else {
                    let ahead = self.model.ahead(self.pairs[k], self.balls);
                    let (s, o, event) =
                        self.model
                            .update(k, pair, self.balls, ahead, &self.cur[k], self.dt);
                    b.state[k - start] = s;
                    b.out[k - start] = o.second();
                    if let Some(e) = event {
                        events.push((k, e));
                    }
                    SecondOut {
                        force: o.force,
                        moment: o.moment1,
                    }
                };
                let d = pair.0 - b.first;
                b.force[d] -= share.force;
                b.moment[d] += share.moment;
            }
        }
        events
    }
}

/// For each ball, the contacts it is side 1 of (a run of the list, which is sorted by pair) and the
/// contacts it is side 2 of whose side 1 lies in an earlier gather block ([`gather_block`]); those within a
/// block are found by reading the block's own.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Adjacency {
    /// Contacts `owned[i]..owned[i + 1]` have ball `i` as side 1.
    owned: Vec<u32>,
    /// `foreign[offsets[i]..offsets[i + 1]]`: the contacts from earlier blocks with ball `i` as side 2, in
    /// list order.
    offsets: Vec<u32>,
    foreign: Vec<u32>,
}

held!([] Adjacency { owned, offsets, foreign });

impl Adjacency {
    /// The adjacency of `pairs`, which must be sorted by their first ball; none for no pairs, so a scene
    /// pays nothing per ball for a model it does not use.
    pub fn from_pairs(balls: usize, pairs: &[(u32, u32)]) -> Self {
        if pairs.is_empty() {
            return Adjacency::default();
        }
        debug_assert!(
            pairs.windows(2).all(|w| w[0].0 <= w[1].0),
            "pairs not sorted"
        );
        let width = gather_block(balls);
        let across = |i: u32, j: u32| i as usize / width != j as usize / width;
        let mut owned = vec![0u32; balls + 1];
        let mut offsets = vec![0u32; balls + 1];
        for &(i, j) in pairs {
            owned[i as usize + 1] += 1;
            if across(i, j) {
                offsets[j as usize + 1] += 1;
            }
        }
        for b in 1..=balls {
            owned[b] += owned[b - 1];
            offsets[b] += offsets[b - 1];
        }
        let mut fill = offsets.clone();
        let mut foreign = vec![0u32; offsets[balls] as usize];
        for (k, &(i, j)) in pairs.iter().enumerate() {
            if across(i, j) {
                foreign[fill[j as usize] as usize] = k as u32;
                fill[j as usize] += 1;
            }
        }
        Adjacency {
            owned,
            offsets,
            foreign,
        }
    }

    /// The contacts whose side 1 lies in `balls` (a run of the list).
    fn owned_by(&self, balls: std::ops::Range<usize>) -> std::ops::Range<usize> {
        self.owned_from(balls.start)..self.owned_from(balls.end)
    }

    /// Where the contacts of balls `ball..` start (the list's length past the last ball).
    fn owned_from(&self, ball: usize) -> usize {
        let last = self.owned.len().saturating_sub(1);
        self.owned.get(ball.min(last)).map_or(0, |&k| k as usize)
    }

    #[inline(always)]
    pub fn owned(&self, ball: usize) -> std::ops::Range<usize> {
        match (self.owned.get(ball), self.owned.get(ball + 1)) {
            (Some(&a), Some(&b)) => a as usize..b as usize,
            _ => 0..0,
        }
    }

    #[inline(always)]
    pub fn foreign(&self, ball: usize) -> &[u32] {
        match (self.offsets.get(ball), self.offsets.get(ball + 1)) {
            (Some(&a), Some(&b)) => &self.foreign[a as usize..b as usize],
            _ => &[],
        }
    }
}

/// Contacts between two balls of one model, sorted by `(i, j)` so history can be carried by merge.
#[derive(Clone, Debug, Default)]
pub struct PairContacts<St, S: Space> {
    pub pairs: Vec<(u32, u32)>,
    pub state: Buffered<St>,
    pub out: Buffered<SecondOut<S>>,
    pub adjacency: Adjacency,
}

held!([St, S: Space] PairContacts<St, S> { pairs, state, out, adjacency });

impl<St, S: Space> PairContacts<St, S> {
    /// Whether a list (as a checkpoint gives it) can run over `balls` balls: sorted pairs `i < j` in range,
    /// every column as long, the adjacency the pairs give (none for an empty list).
    pub(crate) fn is_consistent(&self, balls: usize) -> bool {
        let n = self.pairs.len();
        let ordered = self
            .pairs
            .iter()
            .all(|&(i, j)| i < j && (j as usize) < balls);
        ordered
            && self.pairs.windows(2).all(|w| w[0] < w[1])
            && self.state.holds(n)
            && self.out.holds(n)
            && self.adjacency == Adjacency::from_pairs(balls, &self.pairs)
    }
}

/// Finds keys, asked in ascending order, in a list of `len` entries sorted by the same key, in one walk over
/// it: how a rebuilt list finds the old one's history, and a listed pair its model.
pub(crate) struct Walk {
    len: usize,
    at: usize,
}

impl Walk {
    pub(crate) fn over(len: usize) -> Self {
        Walk { len, at: 0 }
    }

    /// The entry whose key (`key_at` of its index) is `key`, if the list has one.
    #[inline(always)]
    pub(crate) fn find<K: Ord>(&mut self, key: K, key_at: impl Fn(usize) -> K) -> Option<usize> {
        while self.at < self.len && key_at(self.at) < key {
            self.at += 1;
        }
        (self.at < self.len && key_at(self.at) == key).then_some(self.at)
    }
}

impl<St: ContactState, S: Space> PairContacts<St, S> {
    /// A new list over `pairs` (sorted), keeping the state of every pair the old list also had.
    pub fn rebuilt(
        &self,
        balls: usize,
        pairs: Vec<(u32, u32)>,
        fresh: impl Fn(u32, u32) -> St,
    ) -> Self {
        let mut state = Vec::with_capacity(pairs.len());
        let mut out = Vec::with_capacity(pairs.len());
        let mut old = Walk::over(self.pairs.len());
        for &p in &pairs {
            if let Some(k) = old.find(p, |k| self.pairs[k]) {
                state.push(self.state.cur[k]);
                out.push(self.out.cur[k]);
            } else {
                state.push(fresh(p.0, p.1));
                out.push(SecondOut::default());
            }
        }
        let adjacency = Adjacency::from_pairs(balls, &pairs);
        PairContacts {
            state: Buffered::new(state),
            out: Buffered::new(out),
            pairs,
            adjacency,
        }
    }

    /// A list of the given contacts, sorted by pair, each with its state.
    pub fn from_sorted(balls: usize, contacts: Vec<((u32, u32), St)>) -> Self {
        let (pairs, state): (Vec<_>, Vec<_>) = contacts.into_iter().unzip();
        PairContacts {
            out: Buffered::new(vec![SecondOut::default(); pairs.len()]),
            state: Buffered::new(state),
            adjacency: Adjacency::from_pairs(balls, &pairs),
            pairs,
        }
    }

    /// Appends a contact; put the list in order with [`PairContacts::remap`] once all are added.
    pub fn push(&mut self, pair: (u32, u32), state: St) {
        self.pairs.push(pair);
        self.state.push(state);
        self.out.push(SecondOut::default());
    }

    /// What the gather reads of this list in the running step.
    pub fn outputs(&self) -> Outputs<'_, S> {
        Outputs {
            pairs: &self.pairs,
            adjacency: &self.adjacency,
            out: &self.out.nxt,
        }
    }

    /// Removes the locked-in loads of every contact (see [`ContactState::relaxed`]).
    pub fn relax(&mut self) {
        for s in self.state.cur.iter_mut() {
            *s = s.relaxed();
        }
    }

    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    pub fn commit(&mut self) {
        self.state.commit();
        self.out.commit();
    }
}

/// Ball-wall contacts, in ball order so each ball's run is contiguous.
#[derive(Clone, Debug, Default)]
pub struct WallContacts<S: Space> {
    pub ball: Vec<u32>,
    pub wall: Vec<u32>,
    pub state: Buffered<linear::WallState<S>>,
    pub out: Buffered<ContactOut<S>>,
    /// Start of each ball's run.
    pub offsets: Vec<u32>,
}

held!([S: Space] WallContacts<S> { ball, wall, state, out, offsets });

impl<S: Space> WallContacts<S> {
    /// A new list over `(ball, wall)` pairs (sorted), keeping the state of the pairs the old list had.
    pub fn rebuilt(&self, balls: usize, pairs: Vec<(u32, u32)>) -> Self {
        let mut state = Vec::with_capacity(pairs.len());
        let mut out = Vec::with_capacity(pairs.len());
        let mut old = Walk::over(self.ball.len());
        for &p in &pairs {
            if let Some(k) = old.find(p, |k| (self.ball[k], self.wall[k])) {
                state.push(self.state.cur[k]);
                out.push(self.out.cur[k]);
            } else {
                state.push(linear::WallState::default());
                out.push(ContactOut::default());
            }
        }
        // None without contacts, as for a ball-ball list.
        let mut offsets = vec![0u32; if pairs.is_empty() { 0 } else { balls + 1 }];
        for &(b, _) in &pairs {
            offsets[b as usize + 1] += 1;
        }
        for b in 1..offsets.len() {
            offsets[b] += offsets[b - 1];
        }
        WallContacts {
            ball: pairs.iter().map(|p| p.0).collect(),
            wall: pairs.iter().map(|p| p.1).collect(),
            state: Buffered::new(state),
            out: Buffered::new(out),
            offsets,
        }
    }

    /// The `(ball, wall)` pair of each contact, in list order.
    fn pairs(&self) -> Vec<(u32, u32)> {
        self.ball
            .iter()
            .copied()
            .zip(self.wall.iter().copied())
            .collect()
    }

    /// Whether a list (as a checkpoint gives it) can run over `balls` balls and `walls` walls.
    pub(crate) fn is_consistent(&self, balls: usize, walls: usize) -> bool {
        let n = self.ball.len();
        let pairs = self.pairs();
        let in_range = pairs
            .iter()
            .all(|&(b, w)| (b as usize) < balls && (w as usize) < walls);
        in_range
            && self.wall.len() == n
            && pairs.windows(2).all(|w| w[0] < w[1])
            && self.state.holds(n)
            && self.out.holds(n)
            && (n == 0 && self.offsets.is_empty()
                || self.offsets == self.rebuilt(balls, pairs).offsets)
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
        self.state.commit();
        self.out.commit();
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

impl<St: ContactState, S: Space> PairContacts<St, S> {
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
        let mut flipped = vec![false; kept.len()];
        for (e, flip) in kept.iter_mut().zip(flipped.iter_mut()) {
            if e.1 .0 > e.1 .1 {
                e.1 = (e.1 .1, e.1 .0);
                *flip = true;
            }
        }
        let mut order: Vec<usize> = (0..kept.len()).collect();
        if sorted {
            order.sort_by_key(|&k| kept[k].1);
        }
        self.pairs = order.iter().map(|&k| kept[k].1).collect();
        let old: Vec<usize> = order.iter().map(|&k| kept[k].0).collect();
        self.state = self.state.picked(&old);
        self.out = self.out.picked(&old);
        let committed = self.state.cur.iter_mut().zip(self.out.cur.iter_mut());
        for (&k, (s, o)) in order.iter().zip(committed) {
            if flipped[k] {
                *s = s.swapped();
                // The force on the new second ball, for reports until the next pass; its moment is not
                // known here, and the gather reads only what that pass writes.
                o.force = -o.force;
            }
        }
        self.state.sync();
        self.out.sync();
        self.adjacency = Adjacency::from_pairs(balls, &self.pairs);
        old
    }
}

impl<S: Space> WallContacts<S> {
    /// Keeps the contacts `map` gives a new `(ball, wall)` (and their history), in that order.
    pub(crate) fn remap(&mut self, balls: usize, map: impl Fn((u32, u32)) -> Option<(u32, u32)>) {
        let kept = remap_keys(&self.pairs(), map, true);
        let pairs: Vec<(u32, u32)> = kept.iter().map(|e| e.1).collect();
        let renamed = WallContacts {
            ball: pairs.iter().map(|p| p.0).collect(),
            wall: pairs.iter().map(|p| p.1).collect(),
            state: self
                .state
                .picked(&kept.iter().map(|e| e.0).collect::<Vec<_>>()),
            out: self
                .out
                .picked(&kept.iter().map(|e| e.0).collect::<Vec<_>>()),
            ..WallContacts::default()
        };
        *self = renamed.rebuilt(balls, pairs);
    }
}

/// The geometry and relative motion of a ball pair: normal from ball 1 to ball 2, gap, contact point halfway
/// across the gap (or overlap), velocity of ball 2's surface point relative to ball 1's there.
#[derive(Clone, Copy, Debug)]
pub struct PairMotion<X: Arith> {
    pub normal: X::V,
    pub gap: X::R,
    pub point: X::V,
    /// Distances from ball 1's and ball 2's centre to the point.
    pub arms: (X::R, X::R),
    pub relative_velocity: X::V,
    pub relative_spin: X::A,
    pub mean_spin: X::A,
}

impl<X: Arith> PairMotion<X> {
    /// The motion of `b2` against `b1`, whose line of centres is `c`.
    #[inline(always)]
    pub fn between(b1: &Ball<X>, b2: &Ball<X>, c: Centres<X>) -> Self {
        let normal = c.normal;
        let (gap, arms) = c.gap_and_arms(b1.radius, b2.radius);
        // The point is `arms.0 n` from ball 1's centre and `-arms.1 n` from ball 2's, so the two surface
        // velocities `v + w x r` differ by one cross product.
        let spin = b2.spin * arms.1 + b1.spin * arms.0;
        PairMotion {
            normal,
            gap,
            point: c.point(b1.position, arms.0),
            arms,
            relative_velocity: b2.velocity - b1.velocity - X::spin_cross(spin, normal),
            relative_spin: b2.spin - b1.spin,
            mean_spin: (b1.spin + b2.spin) * X::R::splat(0.5),
        }
    }

    /// What a parallel bond reads of the motion.
    #[inline(always)]
    pub fn bond_kinematics(&self) -> parallel_bond::BondKinematics<X> {
        parallel_bond::BondKinematics {
            normal: self.normal,
            relative_velocity: self.relative_velocity,
            relative_spin: self.relative_spin,
            mean_spin: self.mean_spin,
        }
    }

    /// What the linear law reads of the motion.
    #[inline(always)]
    pub fn kinematics(&self) -> linear::Kinematics<X> {
        linear::Kinematics {
            normal: self.normal,
            gap: self.gap,
            relative_velocity: self.relative_velocity,
            mean_spin: self.mean_spin,
        }
    }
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

/// What a pair's motion reads of one ball.
#[derive(Clone, Copy, Debug)]
pub struct Ball<X: Arith> {
    pub position: X::V,
    pub velocity: X::V,
    pub spin: X::A,
    pub radius: X::R,
}

/// The line of centres of a pair: its length and its direction from ball 1 to ball 2.
#[derive(Clone, Copy, Debug, Default)]
pub struct Centres<X: Arith> {
    pub dist: X::R,
    pub normal: X::V,
}

impl<X: Arith> Centres<X> {
    /// From ball 1's centre to ball 2's.
    #[inline(always)]
    pub fn between(x1: X::V, x2: X::V) -> Self {
        let d = x2 - x1;
        Centres::along(d, d.norm2())
    }

    /// From the centre-to-centre vector `d` and its squared length.
    #[inline(always)]
    pub fn along(d: X::V, dist2: X::R) -> Self {
        let dist = dist2.sqrt();
        // Coincident centres have no normal; any unit vector will do, the overlap check rejects the pair.
        let normal = X::R::when(
            dist.gt(X::R::zero()),
            #[inline(always)]
            || d * (X::R::splat(1.0) / dist),
            #[inline(always)]
            || {
                X::V::from_fn(
                    #[inline(always)]
                    |k| X::R::splat(if k == 0 { 1.0 } else { 0.0 }),
                )
            },
        );
        Centres { dist, normal }
    }

    /// The gap between balls of radii `ri` and `rj` on this line, and the arms from their centres to the
    /// contact point, which sits mid-gap.
    #[inline(always)]
    pub fn gap_and_arms(&self, ri: X::R, rj: X::R) -> (X::R, (X::R, X::R)) {
        let gap = self.dist - ri - rj;
        let half = X::R::splat(0.5);
        (gap, (ri + half * gap, rj + half * gap))
    }

    /// The contact point `arm1` along this line from ball 1's centre `x1`.
    #[inline(always)]
    pub fn point(&self, x1: X::V, arm1: X::R) -> X::V {
        x1 + self.normal * arm1
    }
}

impl<S: Space> BallView<'_, S> {
    #[inline(always)]
    pub fn centres(&self, i: usize, j: usize) -> Centres<S> {
        Centres::between(self.position[i], self.position[j])
    }

    #[inline(always)]
    pub fn pair(&self, i: usize, j: usize) -> PairMotion<S> {
        self.motion(i, j, self.centres(i, j))
    }

    /// [`BallView::pair`] with the line of centres already known.
    #[inline(always)]
    pub fn motion(&self, i: usize, j: usize, c: Centres<S>) -> PairMotion<S> {
        PairMotion::between(&self.ball(i), &self.ball(j), c)
    }

    #[inline(always)]
    pub fn ball(&self, i: usize) -> Ball<S> {
        Ball {
            position: self.position[i],
            velocity: self.velocity[i],
            spin: self.spin[i],
            radius: self.radius[i],
        }
    }

    /// [`BallView::ball`] of the balls `at[l]` in lanes, for the lanes `l` of `valid`.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(crate) fn balls_in_lanes(&self, at: [usize; LANES], valid: u8) -> Ball<S::Wide> {
        Ball {
            position: load_rows(self.position, at, valid),
            velocity: load_rows(self.velocity, at, valid),
            spin: load_rows(self.spin, at, valid),
            radius: load_rows(self.radius, at, valid),
        }
    }

    /// Asks the cache for what every pair model reads of ball `i` (the mass only the dashpots read).
    #[inline(always)]
    pub fn prefetch(&self, i: usize) {
        crate::cpu::prefetch(self.position, i);
        crate::cpu::prefetch(self.velocity, i);
        crate::cpu::prefetch(self.spin, i);
        crate::cpu::prefetch(self.radius, i);
    }

    #[inline(always)]
    pub fn effective_mass(&self, i: usize, j: usize) -> linear::EffectiveMass {
        linear::EffectiveMass::between(self.mass[i], self.mass[j])
    }
}

/// The outputs of one ball-ball list as the gather reads them.
#[derive(Clone, Copy)]
pub struct Outputs<'a, S: Space> {
    pairs: &'a [(u32, u32)],
    adjacency: &'a Adjacency,
    out: &'a [SecondOut<S>],
}

/// Per-ball sums the gather writes.
pub struct BallSums<'a, S: Space> {
    pub force: &'a mut [S::V],
    pub moment: &'a mut [S::A],
}

/// Adds to each ball's sums (which hold what the passes gave it as side 1) what its contacts as side 2 of
/// every ball-ball list (in the order given) and then its wall contacts put on it. Returns the first ball
/// whose force or moment is not finite.
///
/// On one thread the lists are read straight through, each share added to its ball, so the outputs stream
/// from memory and only the sums, a few bytes a ball, are read back at random. On more, the balls go in
/// blocks ([`gather_block`]), one thread to a block: for each list, each ball of the block first reads its
/// shares from earlier blocks through the adjacency, then the block's own contacts are read straight through
/// and the shares whose second ball is in the block added, so no two threads add to one ball and most
/// outputs still stream. Either way a ball adds its shares list by list in contact order (a list is sorted by
/// side 1, so earlier blocks' contacts come first): the sums have the same bits for any thread count.
pub fn gather<S: Space>(
    lists: &[Outputs<S>],
    walls: &WallContacts<S>,
    sums: BallSums<S>,
) -> Option<usize> {
    let streamed = rayon::current_num_threads() == 1;
    let width = if streamed {
        sums.force.len().max(1)
    } else {
        gather_block(sums.force.len())
    };
    sums.force
        .par_chunks_mut(width)
        .zip(sums.moment.par_chunks_mut(width))
        .enumerate()
        .filter_map(|(block, (force, moment))| {
            let first = block * width;
            for list in lists {
                add_shares(list, first, !streamed, force, moment);
            }
            let mut fault = None;
            for (d, (f, m)) in force.iter_mut().zip(moment.iter_mut()).enumerate() {
                for k in walls.of(first + d) {
                    let o = &walls.out.nxt[k];
                    *f -= o.force;
                    *m += o.moment1;
                }
                if fault.is_none() && !(f.is_finite() && m.is_finite()) {
                    fault = Some(first + d);
                }
            }
            fault
        })
        .min()
}

/// Adds to the sums of the balls from `first` on what `list` puts on them as side 2: the shares from earlier
/// gather blocks through the adjacency when `foreign` (not when the balls are all of them), then, in list
/// order, those of the balls' own contacts.
fn add_shares<S: Space>(
    list: &Outputs<S>,
    first: usize,
    foreign: bool,
    force: &mut [S::V],
    moment: &mut [S::A],
) {
    let a = list.adjacency;
    let balls = first..first + force.len();
    if foreign {
        for (d, (f, m)) in force.iter_mut().zip(moment.iter_mut()).enumerate() {
            for &k in a.foreign(first + d) {
                let o = &list.out[k as usize];
                *f += o.force;
                *m += o.moment;
            }
        }
    }
    let own = a.owned_by(balls.clone());
    for (&(_, j), o) in list.pairs[own.clone()].iter().zip(&list.out[own]) {
        let d = j as usize - first;
        if let (Some(f), Some(m)) = (force.get_mut(d), moment.get_mut(d)) {
            *f += o.force;
            *m += o.moment;
        }
    }
}

/// Adds the stiffness of every contact of `list` (in `states`) to its balls' sums, each ball its own contacts
/// and then, in list order, those it is side 2 of, block by block as the gather goes.
pub fn add_stiffness<S: Space, M: PairModel<S>>(
    sums: &mut [BallStiffness],
    list: &PairContacts<M::State, S>,
    states: &[M::State],
    model: &M,
    balls: &BallView<S>,
) {
    let a = &list.adjacency;
    let width = gather_block(sums.len());
    let of = |k: usize| contact_stiffness(list, states, model, balls, k);
    sums.par_chunks_mut(width)
        .enumerate()
        .for_each(|(block, sums)| {
            let first = block * width;
            for (d, sum) in sums.iter_mut().enumerate() {
                add_owned_and_foreign(sum, first + d, a, balls.radius, of);
            }
            for k in a.owned_by(first..first + sums.len()) {
                let j = list.pairs[k].1 as usize;
                if let Some(sum) = sums.get_mut(j - first) {
                    sum.add(of(k), balls.radius[j]);
                }
            }
        });
}

/// Ball `i`'s share of [`add_stiffness`], added to `sum` in the order that adds it: the ball's own contacts,
/// then those it is side 2 of in list order (from earlier blocks, then from its own). A sum mended this way
/// has the bits of one added again with all the others.
pub fn add_ball_stiffness<S: Space, M: PairModel<S>>(
    sum: &mut BallStiffness,
    i: usize,
    list: &PairContacts<M::State, S>,
    states: &[M::State],
    model: &M,
    balls: &BallView<S>,
) {
    let (a, n) = (&list.adjacency, balls.radius.len());
    let of = |k: usize| contact_stiffness(list, states, model, balls, k);
    add_owned_and_foreign(sum, i, a, balls.radius, of);
    let width = gather_block(n);
    let first = i / width * width;
    for k in a.owned_by(first..(first + width).min(n)) {
        if list.pairs[k].1 as usize == i {
            sum.add(of(k), balls.radius[i]);
        }
    }
}

/// Ball `i`'s own contacts' stiffness, then that of those it is side 2 of from earlier gather blocks, added
/// to `sum`.
#[inline(always)]
fn add_owned_and_foreign(
    sum: &mut BallStiffness,
    i: usize,
    a: &Adjacency,
    radius: &[f64],
    of: impl Fn(usize) -> Stiffness,
) {
    for k in a.owned(i) {
        sum.add(of(k), radius[i]);
    }
    for &k in a.foreign(i) {
        sum.add(of(k as usize), radius[i]);
    }
}

#[inline(always)]
fn contact_stiffness<S: Space, M: PairModel<S>>(
    list: &PairContacts<M::State, S>,
    states: &[M::State],
    model: &M,
    balls: &BallView<S>,
    k: usize,
) -> Stiffness {
    let pair = (list.pairs[k].0 as usize, list.pairs[k].1 as usize);
    model.stiffness(k, pair, balls, &states[k])
}

/// Adds each ball's wall contacts' stiffness (`stiffness(k)` of contact `k`) to its sum.
pub fn add_wall_stiffness<S: Space>(
    sums: &mut [BallStiffness],
    walls: &WallContacts<S>,
    radius: &[f64],
    stiffness: impl Fn(usize) -> Stiffness + Sync,
) {
    sums.par_iter_mut()
        .enumerate()
        .with_min_len(GRAIN)
        .for_each(|(i, sum)| add_ball_wall_stiffness(sum, i, walls, radius, &stiffness));
}

/// Ball `i`'s share of [`add_wall_stiffness`], added to `sum`.
pub fn add_ball_wall_stiffness<S: Space>(
    sum: &mut BallStiffness,
    i: usize,
    walls: &WallContacts<S>,
    radius: &[f64],
    stiffness: impl Fn(usize) -> Stiffness,
) {
    for k in walls.of(i) {
        sum.add(stiffness(k), radius[i]);
    }
}

/// The critical timestep of the balls with these stiffness sums, and the ball that sets it. With density
/// scaling to `target`, `scale` receives each ball's inertia factor and the timestep is the scaled one;
/// without, `scale` is left empty.
pub fn critical_dt<S: Space>(
    b: &Balls<S>,
    sums: &[BallStiffness],
    scaling: Option<f64>,
    scale: &mut Vec<f64>,
) -> (f64, usize) {
    let own = |i: usize, s: &BallStiffness| {
        ball_critical_dt(b.mass[i], b.inertia[i], s.kt, s.kr, b.fixity[i])
    };
    let Some(target) = scaling else {
        scale.clear();
        return sums
            .par_iter()
            .enumerate()
            .with_min_len(GRAIN)
            .map(|(i, s)| (own(i, s), i))
            .reduce(|| (f64::INFINITY, usize::MAX), min_dt);
    };
    scale.resize(sums.len(), 1.0);
    sums.par_iter()
        .zip(scale.par_iter_mut())
        .enumerate()
        .with_min_len(GRAIN)
        .map(|(i, (s, f))| {
            let dt = own(i, s);
            *f = inertia_scale(dt, target);
            (dt * f.sqrt(), i)
        })
        .reduce(|| (f64::INFINITY, usize::MAX), min_dt)
}

use crate::checkpoint::{persist, Persist};

persist!([S: Space] ContactOut<S> { force, moment1, moment2 });
persist!([S: Space] SecondOut<S> { force, moment });
persist!([] BallStiffness { kt, kr });
persist!([T: Persist] Buffered<T> { cur, nxt });
persist!([] Adjacency { owned, offsets, foreign });
persist!([St: Persist, S: Space] PairContacts<St, S> { pairs, state, out, adjacency });
persist!([S: Space] WallContacts<S> { ball, wall, state, out, offsets });
