//! Physics of Iron Dog Mini: one rapier3d world per robot ([`rapier`]) built from the
//! engine-neutral parameters ([`params`]), robot layout ([`layout`]) and ground geometry
//! ([`ground`]), the servo model ([`servo`]) acting through the six-bar, one robot episode
//! ([`env`](mod@env)), many episodes stepped in parallel ([`batch`]), and the crate's error type
//! ([`error`]).
#![warn(missing_docs)]

pub mod actuation;
pub mod batch;
pub mod env;
pub mod error;
pub mod ground;
pub mod layout;
pub mod params;
pub mod physics;
pub mod randomize;
pub mod rapier;
pub mod rng;
pub mod sensors;
pub mod servo;
pub mod task;
pub mod terrain;
pub mod tree;

pub use batch::BatchSim;
pub use env::{Env, EnvOptions, StepInfo};
pub use error::{Error, Result};
pub use params::{Formulation, Ground, WorldParams};
pub use physics::{Physics, World};
pub use rapier::RobotWorld;
pub use servo::{ServoBank, ServoParams};
