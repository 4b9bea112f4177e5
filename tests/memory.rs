//! Memory (issue 8). A scene holds the bytes of the models it uses only, and a step takes no memory from the
//! heap ("no allocation in the cycle"), so a host can step the kernel inside its own time loop at a steady cost.
//!
//! `World::memory` counts what each store holds: a linear-only scene holds no bond or joint bytes, a linear
//! contact at most half of the 320 bytes it took at the start of issue 8 (the pair, the adjacency entry, the
//! shear force and the second ball's share, the last two double-buffered), and bonds and a joint cost only
//! once they are there.
//!
//! Once the neighbour lists are built, steps that neither rebuild them nor break a bond allocate nothing, on one
//! thread and on two: the passes split their work without a list of blocks, the gather reads the lists from an
//! array, the walls' copy for undoing a failed step is kept from step to step. The scene has every kind of
//! contact a step works on: a block of touching balls on a floor between side walls, under gravity, bonded, cut
//! at mid-height by an MSJCM joint under Joint Sides Checking. Its bonds are far stronger than its weight can
//! load them and it settles by much less than the skin, so neither a break nor a rebuild excuses an allocation.
//! More balls than two grains of the parallel loops (512), so the loops really split.
//!
//! A test binary of its own: it counts every allocation of the process, which other tests running beside it
//! would spoil.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use rockdem::{
    BallSpec, BondParams, Joint, JointParams, JointRule, Settings, Space, Strength, Vec3, Vector,
    World, D2, D3,
};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

#[path = "suite/walled_box.rs"]
mod walled_box;
use rockdem::space::unit;
use walled_box::{contact, sites, walled_box_with, R};

/// Touching balls on a floor between side walls, under gravity, on linear contacts.
fn touching_block<S: Space>(per_axis: &[usize], threads: usize) -> World<S> {
    let mut w = walled_box_with::<S>(per_axis, 2.0 * R, threads, contact());
    for site in sites(per_axis) {
        let x = S::V::from_fn(|k| (2 * site[k] + 1) as f64 * R);
        w.add_ball(BallSpec::new(x, R, 2650.0)).unwrap();
    }
    w
}

/// Bonds the block and cuts it at mid-height by an MSJCM joint under Joint Sides Checking.
fn bond_and_cut<S: Space>(w: &mut World<S>, per_axis: &[usize]) {
    let d = S::DIM;
    let strong = Strength::exact(1e9);
    let bonds = BondParams {
        modulus: 1e8,
        stiffness_ratio: 1.5,
        radius_multiplier: 1.0,
        tensile: strong,
        cohesion: strong,
        friction_angle: 0.5,
    };
    w.set_bond_params(bonds, 7).unwrap();
    w.install_bonds(0.01 * R).unwrap();
    let mid = unit::<S::V>(d - 1) * (per_axis[d - 1] as f64 * R);
    w.set_joint_rule(JointRule::Jsc).unwrap();
    let joint = JointParams::new(1e9, 31e3, 4e8, 0.5);
    w.add_joint(Joint::new(mid, unit::<S::V>(d - 1), None, joint).unwrap())
        .unwrap();
}

/// The block with every kind of contact a step works on.
fn block<S: Space>(per_axis: &[usize], threads: usize) -> World<S> {
    let mut w = touching_block::<S>(per_axis, threads);
    bond_and_cut(&mut w, per_axis);
    w
}

/// A 6 x 6 x 6 block: linear contacts and walls only, then bonded and cut.
fn stores_hold_what_the_scene_uses() {
    let none = rockdem::memory::Store::default();
    // Two touching balls and nothing else: no wall store either.
    let mut pair = World::<D3>::new(Settings::default()).unwrap();
    for x in [0.0, 2.0 * R] {
        pair.add_ball(BallSpec::new(Vec3([x, 0.0, 0.0]), R, 2650.0))
            .unwrap();
    }
    pair.cycle(1).unwrap();
    let m = pair.memory();
    assert_eq!(
        (m.bonds, m.joint_contacts, m.joints, m.walls),
        (none, none, none, none),
        "{m:?}"
    );
    assert_eq!(m.linear.records, 1, "{m:?}");

    let per_axis = [6, 6, 6];
    let mut w = touching_block::<D3>(&per_axis, 1);
    w.cycle(1).unwrap();
    let m = w.memory();
    assert_eq!(
        (m.bonds, m.joint_contacts, m.joints),
        (none, none, none),
        "{m:?}"
    );
    assert!(m.walls.records > 0 && m.walls.bytes > 0, "{m:?}");
    let n = m.balls.records;
    // The adjacency's two offsets per ball are the list's per-ball share.
    let per_pair = (m.linear.bytes - 2 * 4 * (n + 1)) as f64 / m.linear.records as f64;
    assert!(m.linear.records >= 540, "{m:?}");
    assert!(per_pair <= 160.0, "{per_pair} bytes per linear contact");

    bond_and_cut(&mut w, &per_axis);
    w.cycle(1).unwrap();
    let m = w.memory();
    // The 540 touching pairs are bonded; the joint retires the 36 it cuts (their slots stay) and takes them.
    assert_eq!((m.bonds.records, m.joints.records), (540, 1), "{m:?}");
    assert_eq!(w.bond_count(), 504);
    assert!(m.joint_contacts.records >= 36, "{m:?}");
    assert!(m.bonds.bytes > 0 && m.joint_contacts.bytes > 0, "{m:?}");
    // A joint keeps a side mark and a rest position for every ball.
    assert!(m.joints.bytes >= n * (1 + 24), "{m:?}");
}

fn steps_allocate_nothing<S: Space>(per_axis: &[usize]) {
    for threads in [1, 2] {
        let mut w = block::<S>(per_axis, threads);
        w.cycle(50).unwrap();
        let n = w.balls().len();
        assert!(n > 2 * 512, "{n} balls do not split the parallel loops");
        let (bonds, joints, walls) = (
            w.bond_count(),
            w.joint_contact_count(),
            w.wall_contact_count(),
        );
        assert!(
            w.contact_count() > n && bonds > n && joints > 0 && walls > 0,
            "{}D: not every kind of contact is at work: {} ball contacts, {bonds} bonds, {joints} joint \
             contacts, {walls} wall contacts for {n} balls",
            S::DIM,
            w.contact_count()
        );
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        w.cycle(200).unwrap();
        let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
        assert!(w.breaks().is_empty(), "a bond broke: {:?}", w.breaks()[0]);
        assert_eq!(
            allocations,
            0,
            "{}D, {threads} thread(s): 200 steps allocated {allocations} times",
            S::DIM
        );
    }
}

/// One test for all: two tests would run side by side, each counting the other's allocations.
#[test]
fn stores_hold_what_the_scene_uses_and_steps_allocate_nothing_in_2d_and_3d() {
    stores_hold_what_the_scene_uses();
    steps_allocate_nothing::<D2>(&[40, 30]);
    steps_allocate_nothing::<D3>(&[12, 12, 10]);
}
