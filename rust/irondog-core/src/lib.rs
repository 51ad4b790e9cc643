//! Iron Dog Mini in pure maths: the typed config, the robot model, the Watt six-bar, leg and
//! body kinematics, the 14-point Bezier gait and URDF export. No physics engine and no Python
//! here.
#![warn(missing_docs)]

pub mod config;
pub mod error;
pub mod gait;
pub mod kinematics;
pub mod names;
pub mod reward;
pub mod robot;
pub mod sixbar;
pub mod task;
pub mod urdf;

pub use error::{Error, Result};
pub use names::{JOINT_NAMES, LEG_NAMES, Leg};
pub use robot::{RobotConfig, RobotModel};
