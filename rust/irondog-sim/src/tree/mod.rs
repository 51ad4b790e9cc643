//! `tree`: the project's own reduced-coordinate dynamics of the robot (a floating trunk with
//! four revolute legs), in f64 with fixed sizes: the spatial algebra, the tree, forward
//! kinematics, RNEA, CRBA, the sparse LᵀDL factorisation and ABA, with the servo armature; a
//! semi-implicit Euler stepper with the contacts of the feet and the link boxes on every ground
//! of the rapier world (planes, the tilting platform, the heightfield), the joint limits, and the
//! servos (their PD explicit or implicit), the contact solve's exact finish, and `TreeWorld`, the
//! engine behind `Env` (`crate::physics::World::Tree`).
//!
//! `docs/tree_engine.md` says what is built, tested and measured, and what remains.
#![allow(
    clippy::needless_range_loop,
    reason = "the algorithms index bodies, joints and DoFs as Featherstone writes them"
)]

pub mod aba;
mod active_set;
pub mod armature;
pub mod contact;
pub mod crba;
pub mod ground;
pub mod kinematics;
pub mod ltdl;
pub mod model;
pub mod rnea;
pub mod servo_implicit;
pub mod spatial;
pub mod step;
pub mod world;

pub use armature::ArmatureTerms;
pub use contact::{ContactParams, Contacts, FootContacts, LinkBox, Plane};
pub use ground::TreeGround;
pub use kinematics::Kinematics;
pub use ltdl::Ltdl;
pub use model::{NQ, NV, TreeModel, TreeParams};
pub use servo_implicit::{PdIntegration, TreeServos};
pub use step::TreeStepper;
pub use world::TreeWorld;
