//! Physics of Iron Dog Mini: one rapier3d world per robot ([`world`]), the servo model
//! ([`servo`]) acting through the six-bar, one robot episode ([`env`](mod@env)), many episodes stepped
//! in parallel ([`batch`]), and the crate's error type ([`error`]).
#![warn(missing_docs)]

pub mod actuation;
pub mod batch;
pub mod env;
pub mod error;
pub mod physics;
pub mod randomize;
pub mod rng;
pub mod sensors;
pub mod servo;
pub mod task;
pub mod terrain;
pub mod tree;
pub mod world;

pub use batch::BatchSim;
pub use env::{Env, EnvOptions, StepInfo};
pub use error::{Error, Result};
pub use physics::{Physics, World};
pub use servo::{ServoBank, ServoParams};
pub use world::{Formulation, Ground, RobotWorld, WorldParams};
