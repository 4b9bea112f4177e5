//! rockdem: an embeddable discrete-element kernel for jointed rock.
//!
//! Rigid disks (2D) or spheres (3D) advance by explicit time stepping under PFC-style contact models: linear
//! contacts with Coulomb friction and parallel bonds that break in tension or shear. One generic kernel,
//! [`World<S>`](world::World), serves both dimensions through the [`Space`](space::Space) trait. The physics
//! follows Potyondy & Cundall (2004) and the Itasca PFC manuals; `shared/design/physics.md` states the laws.

pub mod ball;
pub mod contact;
pub mod error;
pub mod ffi;
pub mod fit;
pub mod genesis;
pub mod grid;
pub mod lab;
pub mod micro;
pub mod rng;
pub mod space;
pub mod timestep;
pub mod units;
pub mod wall;
pub mod world;

pub use ball::{BallSpec, Balls, Fixity};
pub use contact::linear::LinearParams;
pub use contact::parallel_bond::{BondParams, BreakMode, Strength};
pub use error::{Error, Result};
pub use space::{Space, Vec2, Vec3, Vector, D2, D3};
pub use wall::{Wall, WallMotion};
pub use world::{BondBreak, ContactReport, Settings, StageTimes, World};
