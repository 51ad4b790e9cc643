//! The seam between a robot episode and its physics: the calls `Env` makes on its world
//! ([`Physics`]), and [`World`], the engine chosen by [`WorldParams::engine`] behind them (enum
//! dispatch: pyo3 classes cannot be generic).
//!
//! Both engines follow one set of conventions: SI units, the world frame z up, joint angles in
//! `JOINT_NAMES` order with the Table 5 zero and sign, readings at the start of the last physics
//! step and torques over it, quaternions (w, x, y, z).

use irondog_core::RobotModel;
use irondog_core::config::EngineKind;

use crate::error::{Error, Result};
use crate::params::WorldParams;
use crate::rapier::RobotWorld;
use crate::tree::world::TreeWorld;

/// An `InvalidParameter` error naming `name` unless every value is finite: the check of every
/// engine's external inputs (pushes, external torques).
pub(crate) fn check_finite(name: &str, values: &[f64]) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: name.to_string(),
            message: format!("must be finite, got {values:?}"),
        })
    }
}

/// What an episode asks of the robot's physics, whatever the engine.
pub trait Physics {
    /// The robot model.
    fn model(&self) -> &RobotModel;
    /// The parameters the world was built with.
    fn params(&self) -> &WorldParams;
    /// Physics steps per control step.
    fn substeps(&self) -> usize;
    /// Simulated time (s).
    fn time(&self) -> f64;
    /// The robot's total mass as built (kg): mass scales and payload included.
    fn total_mass(&self) -> f64;
    /// The servo targets (rad) that hold the joint angles `q`: the tibia entries go through
    /// the six-bar inverse.
    fn servo_targets_for_joints(&self, q: &[f64; 12]) -> Result<[f64; 12]>;
    /// Command servo-angle targets (rad) at a control step; they act after the latency.
    fn command_servos(&mut self, targets: &[f64; 12]) -> Result<()>;
    /// Command joint-angle targets (rad) at a control step.
    fn command_joints(&mut self, q: &[f64; 12]) -> Result<()>;
    /// Extra joint torques (N·m) applied every physics step from now on.
    fn set_external_joint_torques(&mut self, tau: &[f64; 12]) -> Result<()>;
    /// One physics step. An `Unstable` error for a blow-up.
    fn step_physics(&mut self) -> Result<()>;
    /// One control step: [`Physics::substeps`] physics steps.
    fn step_control(&mut self) -> Result<()> {
        for _ in 0..self.substeps() {
            self.step_physics()?;
        }
        Ok(())
    }
    /// Add a horizontal velocity kick (m/s, world frame) to the trunk.
    fn apply_push(&mut self, dv: [f64; 2]) -> Result<()>;
    /// Add to the trunk's linear velocity, unchecked (tests: corrupting the state on purpose).
    #[doc(hidden)]
    fn add_trunk_velocity(&mut self, dv: [f64; 3]);
    /// Which feet touch the ground, leg order.
    fn foot_contacts(&self) -> [bool; 4];
    /// How many links other than the feet (the trunk, femurs and tibias) touch the ground.
    fn link_contacts(&self) -> u32;
    /// Velocities of the foot sphere centres (m/s, world frame), leg order.
    fn foot_velocities(&self) -> [[f64; 3]; 4];
    /// Foot sphere centres (m), leg order.
    fn foot_positions(&self) -> [[f64; 3]; 4];
    /// How deep each foot sphere is below z = 0 (m), 0 if above.
    fn foot_penetrations(&self) -> [f64; 4] {
        let r = self.model().config.legs.foot_radius;
        self.foot_positions().map(|p| (r - p[2]).max(0.0))
    }
    /// The ground's height (m) under the world point (x, y), now.
    fn ground_height(&self, x: f64, y: f64) -> f64;
    /// Joint angles (rad) at the start of the last physics step.
    fn joint_positions(&self) -> [f64; 12];
    /// Joint speeds (rad/s) at the start of the last physics step.
    fn joint_velocities(&self) -> [f64; 12];
    /// Servo shaft angles (rad) at the start of the last physics step (the encoder convention
    /// of docs/kinematics.md).
    fn servo_angles(&self) -> [f64; 12];
    /// Servo shaft speeds (rad/s) at the start of the last physics step.
    fn servo_velocities(&self) -> [f64; 12];
    /// Servo shaft torques (N·m) of the last physics step.
    fn servo_torques(&self) -> [f64; 12];
    /// Joint torques (N·m) applied in the last physics step, external torques included.
    fn joint_torques(&self) -> [f64; 12];
    /// Trunk centre position (m).
    fn trunk_position(&self) -> [f64; 3];
    /// Trunk linear velocity (m/s, world frame, of its centre of mass).
    fn trunk_linvel(&self) -> [f64; 3];
    /// Trunk angular velocity (rad/s, world frame).
    fn trunk_angvel(&self) -> [f64; 3];
    /// Trunk orientation, trunk to world, as a quaternion (w, x, y, z).
    fn trunk_quaternion(&self) -> [f64; 4];
    /// World poses of the 13 links `[x, y, z, qw, qx, qy, qz]`: the trunk, then coxa, femur
    /// and tibia of each leg in leg order.
    fn link_poses(&self) -> [[f64; 7]; 13];
    /// The full state as raw bits, for determinism checks.
    fn state_bits(&self) -> Vec<u32>;
}

/// The world of one episode, on the engine its parameters chose.
pub enum World {
    /// rapier3d's multibody (the reference engine).
    Rapier(Box<RobotWorld>),
    /// irondog's own reduced-coordinate engine.
    Tree(Box<TreeWorld>),
}

impl World {
    /// Build the world of `params.engine`.
    pub fn new(model: &RobotModel, params: WorldParams) -> Result<World> {
        Ok(match params.engine {
            EngineKind::Rapier => World::Rapier(Box::new(RobotWorld::new(model, params)?)),
            EngineKind::Tree => World::Tree(Box::new(TreeWorld::new(model, params)?)),
        })
    }

    /// The engine.
    pub fn engine(&self) -> EngineKind {
        match self {
            World::Rapier(_) => EngineKind::Rapier,
            World::Tree(_) => EngineKind::Tree,
        }
    }

    /// The rapier world, if this is one.
    pub fn as_rapier(&self) -> Option<&RobotWorld> {
        match self {
            World::Rapier(w) => Some(w),
            World::Tree(_) => None,
        }
    }

    /// The tree world, if this is one.
    pub fn as_tree(&self) -> Option<&TreeWorld> {
        match self {
            World::Tree(w) => Some(w),
            World::Rapier(_) => None,
        }
    }
}

/// Forward each call to the engine.
macro_rules! dispatch {
    ($self:ident, $w:ident => $e:expr) => {
        match $self {
            World::Rapier($w) => $e,
            World::Tree($w) => $e,
        }
    };
}

impl Physics for World {
    fn model(&self) -> &RobotModel {
        dispatch!(self, w => Physics::model(w.as_ref()))
    }
    fn params(&self) -> &WorldParams {
        dispatch!(self, w => Physics::params(w.as_ref()))
    }
    fn substeps(&self) -> usize {
        dispatch!(self, w => Physics::substeps(w.as_ref()))
    }
    fn time(&self) -> f64 {
        dispatch!(self, w => Physics::time(w.as_ref()))
    }
    fn total_mass(&self) -> f64 {
        dispatch!(self, w => Physics::total_mass(w.as_ref()))
    }
    fn servo_targets_for_joints(&self, q: &[f64; 12]) -> Result<[f64; 12]> {
        dispatch!(self, w => Physics::servo_targets_for_joints(w.as_ref(), q))
    }
    fn command_servos(&mut self, targets: &[f64; 12]) -> Result<()> {
        dispatch!(self, w => Physics::command_servos(w.as_mut(), targets))
    }
    fn command_joints(&mut self, q: &[f64; 12]) -> Result<()> {
        dispatch!(self, w => Physics::command_joints(w.as_mut(), q))
    }
    fn set_external_joint_torques(&mut self, tau: &[f64; 12]) -> Result<()> {
        dispatch!(self, w => Physics::set_external_joint_torques(w.as_mut(), tau))
    }
    fn step_physics(&mut self) -> Result<()> {
        dispatch!(self, w => Physics::step_physics(w.as_mut()))
    }
    fn step_control(&mut self) -> Result<()> {
        dispatch!(self, w => Physics::step_control(w.as_mut()))
    }
    fn apply_push(&mut self, dv: [f64; 2]) -> Result<()> {
        dispatch!(self, w => Physics::apply_push(w.as_mut(), dv))
    }
    fn add_trunk_velocity(&mut self, dv: [f64; 3]) {
        dispatch!(self, w => Physics::add_trunk_velocity(w.as_mut(), dv))
    }
    fn foot_contacts(&self) -> [bool; 4] {
        dispatch!(self, w => Physics::foot_contacts(w.as_ref()))
    }
    fn link_contacts(&self) -> u32 {
        dispatch!(self, w => Physics::link_contacts(w.as_ref()))
    }
    fn foot_velocities(&self) -> [[f64; 3]; 4] {
        dispatch!(self, w => Physics::foot_velocities(w.as_ref()))
    }
    fn foot_positions(&self) -> [[f64; 3]; 4] {
        dispatch!(self, w => Physics::foot_positions(w.as_ref()))
    }
    fn ground_height(&self, x: f64, y: f64) -> f64 {
        dispatch!(self, w => Physics::ground_height(w.as_ref(), x, y))
    }
    fn joint_positions(&self) -> [f64; 12] {
        dispatch!(self, w => Physics::joint_positions(w.as_ref()))
    }
    fn joint_velocities(&self) -> [f64; 12] {
        dispatch!(self, w => Physics::joint_velocities(w.as_ref()))
    }
    fn servo_angles(&self) -> [f64; 12] {
        dispatch!(self, w => Physics::servo_angles(w.as_ref()))
    }
    fn servo_velocities(&self) -> [f64; 12] {
        dispatch!(self, w => Physics::servo_velocities(w.as_ref()))
    }
    fn servo_torques(&self) -> [f64; 12] {
        dispatch!(self, w => Physics::servo_torques(w.as_ref()))
    }
    fn joint_torques(&self) -> [f64; 12] {
        dispatch!(self, w => Physics::joint_torques(w.as_ref()))
    }
    fn trunk_position(&self) -> [f64; 3] {
        dispatch!(self, w => Physics::trunk_position(w.as_ref()))
    }
    fn trunk_linvel(&self) -> [f64; 3] {
        dispatch!(self, w => Physics::trunk_linvel(w.as_ref()))
    }
    fn trunk_angvel(&self) -> [f64; 3] {
        dispatch!(self, w => Physics::trunk_angvel(w.as_ref()))
    }
    fn trunk_quaternion(&self) -> [f64; 4] {
        dispatch!(self, w => Physics::trunk_quaternion(w.as_ref()))
    }
    fn link_poses(&self) -> [[f64; 7]; 13] {
        dispatch!(self, w => Physics::link_poses(w.as_ref()))
    }
    fn state_bits(&self) -> Vec<u32> {
        dispatch!(self, w => Physics::state_bits(w.as_ref()))
    }
}

/// The rapier world's inherent methods are its [`Physics`].
impl Physics for RobotWorld {
    fn model(&self) -> &RobotModel {
        RobotWorld::model(self)
    }
    fn params(&self) -> &WorldParams {
        RobotWorld::params(self)
    }
    fn substeps(&self) -> usize {
        RobotWorld::substeps(self)
    }
    fn time(&self) -> f64 {
        RobotWorld::time(self)
    }
    fn total_mass(&self) -> f64 {
        RobotWorld::total_mass(self)
    }
    fn servo_targets_for_joints(&self, q: &[f64; 12]) -> Result<[f64; 12]> {
        RobotWorld::servo_targets_for_joints(self, q)
    }
    fn command_servos(&mut self, targets: &[f64; 12]) -> Result<()> {
        RobotWorld::command_servos(self, targets)
    }
    fn command_joints(&mut self, q: &[f64; 12]) -> Result<()> {
        RobotWorld::command_joints(self, q)
    }
    fn set_external_joint_torques(&mut self, tau: &[f64; 12]) -> Result<()> {
        RobotWorld::set_external_joint_torques(self, tau)
    }
    fn step_physics(&mut self) -> Result<()> {
        RobotWorld::step_physics(self)
    }
    fn step_control(&mut self) -> Result<()> {
        RobotWorld::step_control(self)
    }
    fn apply_push(&mut self, dv: [f64; 2]) -> Result<()> {
        RobotWorld::apply_push(self, dv)
    }
    fn add_trunk_velocity(&mut self, dv: [f64; 3]) {
        RobotWorld::add_trunk_velocity(self, dv)
    }
    fn foot_contacts(&self) -> [bool; 4] {
        RobotWorld::foot_contacts(self)
    }
    fn link_contacts(&self) -> u32 {
        RobotWorld::link_contacts(self)
    }
    fn foot_velocities(&self) -> [[f64; 3]; 4] {
        RobotWorld::foot_velocities(self)
    }
    fn foot_positions(&self) -> [[f64; 3]; 4] {
        RobotWorld::foot_positions(self)
    }
    fn foot_penetrations(&self) -> [f64; 4] {
        RobotWorld::foot_penetrations(self)
    }
    fn ground_height(&self, x: f64, y: f64) -> f64 {
        RobotWorld::ground_height(self, x, y)
    }
    fn joint_positions(&self) -> [f64; 12] {
        RobotWorld::joint_positions(self)
    }
    fn joint_velocities(&self) -> [f64; 12] {
        RobotWorld::joint_velocities(self)
    }
    fn servo_angles(&self) -> [f64; 12] {
        RobotWorld::servo_angles(self)
    }
    fn servo_velocities(&self) -> [f64; 12] {
        RobotWorld::servo_velocities(self)
    }
    fn servo_torques(&self) -> [f64; 12] {
        RobotWorld::servo_torques(self)
    }
    fn joint_torques(&self) -> [f64; 12] {
        RobotWorld::joint_torques(self)
    }
    fn trunk_position(&self) -> [f64; 3] {
        RobotWorld::trunk_position(self)
    }
    fn trunk_linvel(&self) -> [f64; 3] {
        RobotWorld::trunk_linvel(self)
    }
    fn trunk_angvel(&self) -> [f64; 3] {
        RobotWorld::trunk_angvel(self)
    }
    fn trunk_quaternion(&self) -> [f64; 4] {
        RobotWorld::trunk_quaternion(self)
    }
    fn link_poses(&self) -> [[f64; 7]; 13] {
        RobotWorld::link_poses(self)
    }
    fn state_bits(&self) -> Vec<u32> {
        RobotWorld::state_bits(self)
    }
}
