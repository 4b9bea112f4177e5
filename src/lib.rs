//! rockdem: an embeddable discrete-element kernel for jointed rock.
//!
//! Rigid disks (2D) or spheres (3D) advance by explicit time stepping under PFC-style contact models: linear
//! contacts with Coulomb friction, parallel bonds that break in tension or shear, and smooth joints (SJCM and the
//! stress-stiffening MSJCM) assigned by the regular rule or by Joint Sides Checking ([`joint`]). One generic kernel,
//! [`World<S>`](world::World), serves both dimensions through the [`Space`](space::Space) trait. The physics
//! follows Potyondy & Cundall (2004) and the Itasca PFC manuals; `shared/design/physics.md` states the laws.

/// Bumped whenever a change alters what a test computes beyond rounding (a contact law, a lab procedure), so
/// that a calibration journal written before it is not replayed as current. 2: smooth-joint contacts that form
/// during a run take up the joint's slip and are capped in stress; shear runs go past the elastic rise. 3:
/// genesis installs its isotropic stress again after each round of floater growth, so every specimen
/// changes; a ball meets a bounded wall's edge (shear boxes); the closure's contact closure is force-weighted.
/// 4: the lab tests load with density scaling (`lab::DENSITY_SCALING`). 5: linear contacts keep only their shear
/// force (the first touch's share of a step and the turn of the contact plane follow from the motion). 6: the
/// calibration reads a shear test's joint stiffness and residuals from the joint's own stresses. 7: where
/// growth alone does not hold the neighbours of removed floaters, genesis installs the stress again before
/// they grow, so a packing whose removals used to cascade changes. 8: a bonded pair's linear contact runs in its
/// bond's slot, which changes the rounding of every bonded test (within 0.4% on the 3D UCS of table2, but a
/// small specimen's failure is chaotic enough for a rounding to move it as far as a seed does). 9: genesis reads
/// the isotropic stress at rest, grows a loose packing 2% a round and sizes each floater's growth to its nearest
/// untouched neighbour, so every specimen changes.
pub const RESULTS_REVISION: u32 = 9;

pub mod ball;
pub mod checkpoint;
pub mod contact;
pub mod cpu;
pub mod error;
pub mod ffi;
pub mod fit;
pub mod genesis;
pub mod grid;
pub mod joint;
pub mod lab;
pub mod lanes;
pub mod memory;
pub mod micro;
pub mod rng;
pub mod space;
pub mod timestep;
pub mod units;
pub mod vtk;
pub mod wall;
pub mod world;

pub use ball::{BallSpec, Balls, Fixity};
pub use contact::linear::LinearParams;
pub use contact::parallel_bond::{BondParams, BreakMode, Strength};
pub use contact::smooth_joint::{ClosureUpdate, JointBond, JointParams};
pub use error::{Error, Result};
pub use joint::{Joint, JointRule};
pub use space::{Space, Vec2, Vec3, Vector, D2, D3};
pub use wall::{Patch, Wall, WallMotion};
pub use world::{BondBreak, ContactReport, JointContactReport, Settings, StageTimes, World};
