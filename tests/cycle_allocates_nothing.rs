//! A step takes no memory from the heap (issue 8: "no allocation in the cycle"), so a host can step the kernel
//! inside its own time loop at a steady cost. Once the neighbour lists are built, steps that neither rebuild
//! them nor break a bond allocate nothing, on one thread and on two: the passes split their work without a
//! list of blocks, the gather reads the lists from an array, the walls' copy for undoing a failed step is
//! kept from step to step.
//!
//! The scene has every kind of contact a step works on: a block of touching balls on a floor between side
//! walls, under gravity, bonded, cut at mid-height by an MSJCM joint under Joint Sides Checking. Its bonds
//! are far stronger than its weight can load them and it settles by much less than the skin, so neither a
//! break nor a rebuild excuses an allocation. More balls than two grains of the parallel loops (512), so the
//! loops really split.
//!
//! A test binary of its own: it counts every allocation of the process, which other tests running beside it
//! would spoil.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use rockdem::{
    BallSpec, BondParams, Joint, JointParams, JointRule, LinearParams, Settings, Space, Strength,
    Vector, Wall, World, D2, D3,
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

const R: f64 = 0.01;

fn unit<S: Space>(k: usize) -> S::V {
    S::V::from_fn(|i| if i == k { 1.0 } else { 0.0 })
}

fn block<S: Space>(per_axis: &[usize], threads: usize) -> World<S> {
    let d = S::DIM;
    let contact = LinearParams::new(1e8, 1.5, 0.5);
    let settings = Settings::<S> {
        gravity: unit::<S>(d - 1) * -9.81,
        linear: contact,
        ..Default::default()
    };
    let mut w = World::new(settings).unwrap();
    w.set_threads(threads).unwrap();
    for (k, &count) in per_axis.iter().enumerate() {
        w.add_wall(Wall::new(S::V::zero(), unit::<S>(k), contact).unwrap());
        if k != d - 1 {
            let side = count as f64 * 2.0 * R;
            w.add_wall(Wall::new(unit::<S>(k) * side, -unit::<S>(k), contact).unwrap());
        }
    }
    let count: usize = per_axis.iter().product();
    for c in 0..count {
        let mut rest = c;
        let x = S::V::from_fn(|k| {
            let i = rest % per_axis[k];
            rest /= per_axis[k];
            (2 * i + 1) as f64 * R
        });
        w.add_ball(BallSpec::new(x, R, 2650.0)).unwrap();
    }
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
    let mid = unit::<S>(d - 1) * (per_axis[d - 1] as f64 * R);
    w.set_joint_rule(JointRule::Jsc).unwrap();
    let joint = JointParams::new(1e9, 31e3, 4e8, 0.5);
    w.add_joint(Joint::new(mid, unit::<S>(d - 1), None, joint).unwrap())
        .unwrap();
    w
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

/// One test for both dimensions: two tests would run side by side, each counting the other's allocations.
#[test]
fn steps_allocate_nothing_in_2d_and_3d() {
    steps_allocate_nothing::<D2>(&[40, 30]);
    steps_allocate_nothing::<D3>(&[12, 12, 10]);
}
