//! [`TreeWorld`]: the robot on the tree engine, behind the seam [`Physics`] that `Env` steps:
//! the stepper ([`TreeStepper`]) with its ground and the twelve servos ([`TreeServos`]), built
//! from the same [`WorldParams`] as the rapier world and read in the same conventions.
//!
//! # Conventions (those of `RobotWorld`)
//! - The world starts in the standing pose (Table 5) plus `joint_offset` (clamped to the joint
//!   limits), the lowest foot sphere `clearance` above the ground; on a slope the trunk is
//!   aligned with the incline, on rough ground raised so that no foot starts below it.
//! - Joint and servo readings are those at the start of the last physics step; servo and joint
//!   torques are those applied over it. Before the first step they are the initial state's.
//! - Velocities are world-frame: the trunk's linear velocity is that of its centre of mass.
//! - A foot touches the ground when its sphere's gap at the start of the last step is at most
//!   [`CONTACT_TOLERANCE`].
//! - A fixed trunk ([`WorldParams::fixed_trunk`]) stays at its spawn pose with zero velocity
//!   ([`TreeStepper::set_fixed_trunk`]); the legs move on it and the feet and leg links meet
//!   the ground, and pushes do nothing (the rapier world's fixed body ignores them).

use irondog_core::robot::RobotModel;
use nalgebra::{Rotation3, UnitQuaternion};

use super::contact::ContactParams;
use super::ground::TreeGround;
use super::kinematics::{Kinematics, trunk_rotation};
use super::model::{BASE_DOFS, GenVec, NB, NJ, NQ, NV, TreeModel, TreeParams};
use super::servo_implicit::{TreeServos, servo_state, targets_for_joints};
use super::spatial::Vec3;
use super::step::TreeStepper;
use crate::error::{Error, Result};
use crate::layout::RobotLayout;
use crate::params::{CONTACT_TOLERANCE, MAX_SPEED, MAX_SPIN, WorldParams};
use crate::physics::{Physics, check_finite};

/// The simulated robot on the tree engine.
#[derive(Debug, Clone)]
pub struct TreeWorld {
    model: RobotModel,
    params: WorldParams,
    substeps: usize,
    stepper: TreeStepper,
    servos: TreeServos,
    /// Extra joint torques added every step (tests: external loads).
    external: [f64; NJ],
    /// Joint angles and speeds at the start of the last step (rad, rad/s).
    q: [f64; NJ],
    qd: [f64; NJ],
    /// Servo shaft angles and speeds at the start of the last step, torques over it.
    servo_angle: [f64; NJ],
    servo_speed: [f64; NJ],
    servo_torque: [f64; NJ],
    /// Joint torques applied over the last step (N·m).
    joint_torque: [f64; NJ],
    steps: u64,
}

/// The quaternion (w, x, y, z) of a rotation by `angle` about y.
fn about_y(angle: f64) -> [f64; 4] {
    let (s, c) = (0.5 * angle).sin_cos();
    [c, 0.0, s, 0.0]
}

impl TreeWorld {
    /// Build the world in the standing pose with the lowest foot `params.clearance` above the
    /// ground (with `params.fixed_trunk`, the trunk fixed there). An error names a bad parameter.
    pub fn new(model: &RobotModel, params: WorldParams) -> Result<TreeWorld> {
        params.validate()?;
        let substeps = params.substeps()?;
        let ground = TreeGround::from_ground(&params.ground)?;
        let tree = TreeModel::new(model, &TreeParams::from_world(&params))?;
        // The layout both engines build from: the standing pose with the joint offsets, and the
        // spawn (on a slope the trunk turned by the spawn pitch, its height along the incline's
        // normal; elsewhere level, raised over rough ground).
        let layout = RobotLayout::new(model, &params);
        let (sp, cp) = layout.spawn_pitch.sin_cos();
        let mut q = [0.0; NQ];
        q[0] = layout.spawn_height * sp;
        q[2] = layout.spawn_height * cp;
        q[3..7].copy_from_slice(&about_y(layout.spawn_pitch));
        for (leg, l) in layout.legs.iter().enumerate() {
            q[7 + 3 * leg..10 + 3 * leg].copy_from_slice(&l.q);
        }
        let mut contact = ContactParams::new(model);
        contact.friction = params.friction;
        contact.foot_anchor = params.foot_anchor;
        let mut stepper = TreeStepper::new(tree, ground, contact, params.dt, &q)?;
        stepper.set_fixed_trunk(params.fixed_trunk);
        let start = servo_state(stepper.model(), &q, &[0.0; NV], None)?;
        let servos = TreeServos::new(params.servo.clone(), params.tree_pd, &start.angle)?
            .with_strength(&params.servo_strength)?;
        let mut joints = [0.0; NJ];
        joints.copy_from_slice(&q[7..]);
        Ok(TreeWorld {
            model: model.clone(),
            params,
            substeps,
            stepper,
            servos,
            external: [0.0; NJ],
            q: joints,
            qd: [0.0; NJ],
            servo_angle: start.angle,
            servo_speed: [0.0; NJ],
            servo_torque: [0.0; NJ],
            joint_torque: [0.0; NJ],
            steps: 0,
        })
    }

    /// The stepper (its tree, state and contacts).
    pub fn stepper(&self) -> &TreeStepper {
        &self.stepper
    }

    fn kinematics(&self) -> &Kinematics {
        self.stepper.kinematics()
    }

    /// Check the state: finite, and the trunk within [`MAX_SPEED`] and [`MAX_SPIN`].
    fn check_state(&self) -> Result<()> {
        let (q, v) = (self.stepper.q(), self.stepper.v());
        let p = Vec3::new(q[0], q[1], q[2]);
        let lin = Vec3::new(v[0], v[1], v[2]);
        let ang = Vec3::new(v[3], v[4], v[5]);
        let joints_ok = v[BASE_DOFS..]
            .iter()
            .all(|x| x.is_finite() && x.abs() < 1.0e4);
        if q.iter().all(|x| x.is_finite())
            && p.norm() < 1.0e4
            && p.z.abs() < 100.0
            && lin.norm() < f64::from(MAX_SPEED)
            && ang.norm() < f64::from(MAX_SPIN)
            && joints_ok
        {
            Ok(())
        } else {
            Err(Error::Unstable {
                message: format!(
                    "trunk at {:?}, velocity {:?}, angular velocity {:?}",
                    [p.x, p.y, p.z],
                    [lin.x, lin.y, lin.z],
                    [ang.x, ang.y, ang.z]
                ),
            })
        }
    }
}

impl Physics for TreeWorld {
    fn model(&self) -> &RobotModel {
        &self.model
    }

    fn params(&self) -> &WorldParams {
        &self.params
    }

    fn substeps(&self) -> usize {
        self.substeps
    }

    fn time(&self) -> f64 {
        self.steps as f64 * self.params.dt
    }

    fn total_mass(&self) -> f64 {
        self.stepper.model().total_mass
    }

    fn servo_targets_for_joints(&self, q: &[f64; 12]) -> Result<[f64; 12]> {
        targets_for_joints(self.stepper.model(), q)
    }

    fn command_servos(&mut self, targets: &[f64; 12]) -> Result<()> {
        self.servos.command(targets)
    }

    fn command_joints(&mut self, q: &[f64; 12]) -> Result<()> {
        let t = self.servo_targets_for_joints(q)?;
        self.servos.command(&t)
    }

    fn set_external_joint_torques(&mut self, tau: &[f64; 12]) -> Result<()> {
        check_finite("external joint torques", tau)?;
        self.external = *tau;
        Ok(())
    }

    fn step_physics(&mut self) -> Result<()> {
        self.check_state()?;
        let mut tau: GenVec = [0.0; NV];
        tau[BASE_DOFS..].copy_from_slice(&self.external);
        self.q.copy_from_slice(&self.stepper.q()[7..]);
        self.qd.copy_from_slice(&self.stepper.v()[BASE_DOFS..]);
        self.stepper.step_with_servos(&tau, &mut self.servos)?;
        let st = *self.servos.state();
        self.servo_angle = st.angle;
        self.servo_speed = st.speed;
        self.servo_torque = self.servos.torques(self.stepper.v());
        let side = self.stepper.model().side;
        let mut joint = self.external;
        for leg in 0..4 {
            let i = 3 * leg;
            let t = &self.servo_torque[i..i + 3];
            joint[i] += t[0];
            joint[i + 1] += t[1] - side[leg] * t[2];
            joint[i + 2] += t[2] / st.ratio[leg];
        }
        self.joint_torque = joint;
        self.steps += 1;
        self.check_state()
    }

    fn apply_push(&mut self, dv: [f64; 2]) -> Result<()> {
        check_finite("push", &dv)?;
        self.add_trunk_velocity([dv[0], dv[1], 0.0]);
        Ok(())
    }

    fn add_trunk_velocity(&mut self, dv: [f64; 3]) {
        if self.stepper.fixed_trunk() {
            return;
        }
        let d = trunk_rotation(self.stepper.q()).transpose() * Vec3::new(dv[0], dv[1], dv[2]);
        let mut add = [0.0; NV];
        add[..3].copy_from_slice(d.as_slice());
        self.stepper.add_velocity_unchecked(&add);
    }

    fn foot_contacts(&self) -> [bool; 4] {
        if self.steps == 0 {
            // No step yet: the feet's gaps at the start.
            let r = self.model.config.legs.foot_radius;
            let ground = self.stepper.ground();
            return self
                .kinematics()
                .foot_positions(self.stepper.model())
                .map(|c| {
                    ground
                        .sphere(&c, r, CONTACT_TOLERANCE)
                        .is_some_and(|g| g.gap <= CONTACT_TOLERANCE)
                });
        }
        self.stepper.contacts().gap.map(|g| g <= CONTACT_TOLERANCE)
    }

    fn link_contacts(&self) -> u32 {
        self.stepper
            .contacts()
            .link_contact
            .iter()
            .map(|&c| u32::from(c))
            .sum()
    }

    fn foot_velocities(&self) -> [[f64; 3]; 4] {
        self.kinematics()
            .foot_velocities(self.stepper.model())
            .map(|u| [u.x, u.y, u.z])
    }

    fn foot_positions(&self) -> [[f64; 3]; 4] {
        self.kinematics()
            .foot_positions(self.stepper.model())
            .map(|p| [p.x, p.y, p.z])
    }

    fn ground_height(&self, x: f64, y: f64) -> f64 {
        self.stepper.ground().height_at(x, y)
    }

    fn joint_positions(&self) -> [f64; 12] {
        self.q
    }

    fn joint_velocities(&self) -> [f64; 12] {
        self.qd
    }

    fn servo_angles(&self) -> [f64; 12] {
        self.servo_angle
    }

    fn servo_velocities(&self) -> [f64; 12] {
        self.servo_speed
    }

    fn servo_torques(&self) -> [f64; 12] {
        self.servo_torque
    }

    fn joint_torques(&self) -> [f64; 12] {
        self.joint_torque
    }

    fn trunk_position(&self) -> [f64; 3] {
        let q = self.stepper.q();
        [q[0], q[1], q[2]]
    }

    fn trunk_linvel(&self) -> [f64; 3] {
        let (q, v) = (self.stepper.q(), self.stepper.v());
        let trunk = &self.stepper.model().inertia[0];
        let com = trunk.h / trunk.mass;
        let w = Vec3::new(v[3], v[4], v[5]);
        let u = trunk_rotation(q) * (Vec3::new(v[0], v[1], v[2]) + w.cross(&com));
        [u.x, u.y, u.z]
    }

    fn trunk_angvel(&self) -> [f64; 3] {
        let (q, v) = (self.stepper.q(), self.stepper.v());
        let w = trunk_rotation(q) * Vec3::new(v[3], v[4], v[5]);
        [w.x, w.y, w.z]
    }

    fn trunk_quaternion(&self) -> [f64; 4] {
        let q = self.stepper.q();
        [q[3], q[4], q[5], q[6]]
    }

    fn link_poses(&self) -> [[f64; 7]; 13] {
        let kin = self.kinematics();
        let mut out = [[0.0; 7]; NB];
        for (b, o) in out.iter_mut().enumerate() {
            let p = kin.pos[b];
            let r =
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(kin.rot[b]));
            *o = [p.x, p.y, p.z, r.w, r.i, r.j, r.k];
        }
        out
    }

    fn state_bits(&self) -> Vec<u32> {
        self.stepper
            .q()
            .iter()
            .chain(self.stepper.v())
            .flat_map(|x| {
                let b = x.to_bits();
                [(b >> 32) as u32, b as u32]
            })
            .collect()
    }
}
