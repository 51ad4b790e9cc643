//! Reading the rapier world's state out: joint and servo readings (from the multibody where a
//! joint is a multibody DoF), body velocities, the trunk's state, foot positions and
//! velocities, link poses, the accessors and the raw state bits for determinism checks.

use irondog_core::RobotModel;
use irondog_core::names::Leg;
use irondog_core::sixbar::SixBar;
use rapier3d::prelude::*;

use super::{ArmatureSlot, RobotWorld};
use crate::error::{Error, Result};
use crate::params::WorldParams;

impl RobotWorld {
    /// The robot model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The six-bar.
    pub fn sixbar(&self) -> &SixBar {
        &self.sixbar
    }

    /// The parameters.
    pub fn params(&self) -> &WorldParams {
        &self.params
    }

    /// Physics steps per control step.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.params.dt
    }

    /// The angular velocity of a body. rapier copies a multibody's generalized velocities into
    /// its links' rigid bodies one step late (measured: a link's `angvel()` at the start of step n
    /// is the multibody velocity after step n − 1), which as a one-step delay in the servo's
    /// damping made the servo loop unstable at 4 ms; multibody links are therefore read from the
    /// multibody itself (body Jacobian × generalized velocity).
    pub(super) fn angvel(&self, h: RigidBodyHandle) -> Vector {
        self.body_velocity(h).1
    }

    /// The linear (of the centre of mass) and angular velocity of a body, world frame; see
    /// [`RobotWorld::angvel`] for why multibody links are read from the multibody.
    pub(super) fn body_velocity(&self, h: RigidBodyHandle) -> (Vector, Vector) {
        if let Some(id) = self.multibody_joints.rigid_body_link(h)
            && let Some(mb) = self.multibody_joints.get_multibody(id.multibody)
        {
            let j = mb.body_jacobian(id.id);
            let v = mb.generalized_velocity();
            if j.ncols() == v.len() && j.nrows() == 6 {
                // J·v without allocating.
                let mut t = [0.0f32; 6];
                for (k, vk) in v.iter().enumerate() {
                    for (r, tr) in t.iter_mut().enumerate() {
                        *tr += j[(r, k)] * vk;
                    }
                }
                return (Vector::new(t[0], t[1], t[2]), Vector::new(t[3], t[4], t[5]));
            }
        }
        let b = &self.bodies[h];
        (b.linvel(), b.angvel())
    }

    pub(super) fn read_joints(&mut self) {
        for i in 0..12 {
            let j = self.joints[i];
            let (p, c) = (&self.bodies[j.parent], &self.bodies[j.child]);
            let rel = p.rotation().inverse() * *c.rotation();
            let v = Vector::new(rel.x, rel.y, rel.z);
            let mut a = 2.0 * f64::from(v.dot(j.axis)).atan2(f64::from(rel.w));
            if a > std::f64::consts::PI {
                a -= std::f64::consts::TAU;
            } else if a < -std::f64::consts::PI {
                a += std::f64::consts::TAU;
            }
            self.q[i] = a;
            let axis_w = *p.rotation() * j.axis;
            self.qd[i] = match self.armature[i] {
                ArmatureSlot::Dof { multibody, dof } => self
                    .multibody_joints
                    .get(multibody)
                    .map(|(mb, _)| f64::from(mb.generalized_velocity()[dof]))
                    .unwrap_or(0.0),
                ArmatureSlot::Baked => {
                    f64::from((self.angvel(j.child) - self.angvel(j.parent)).dot(axis_w))
                }
            };
        }
    }

    /// Servo shaft angles and speeds from the joint state; returns the knee ratios r per leg.
    pub(super) fn read_servos(&mut self) -> Result<[f64; 4]> {
        let mut ratios = [0.0; 4];
        let [klo, khi] = self.sixbar.knee_range();
        for leg in Leg::ALL {
            let i = 3 * leg.index();
            let s = leg.side();
            self.servo_angle[i] = self.q[i];
            self.servo_speed[i] = self.qd[i];
            self.servo_angle[i + 1] = self.q[i + 1];
            self.servo_speed[i + 1] = self.qd[i + 1];
            let f = s * self.q[i + 1];
            if !(f.is_finite() && self.q[i + 2].is_finite()) {
                return Err(Error::Unstable {
                    message: format!("{leg} joint angles are not finite"),
                });
            }
            // The knee may pass its limit slightly (soft limit constraints); the linkage is
            // evaluated at the limit then.
            let k = self.q[i + 2].clamp(klo, khi);
            let servo = self
                .sixbar
                .servo_from_knee(f, k)
                .map_err(|e| Error::Unstable {
                    message: e.to_string(),
                })?;
            let r = self
                .sixbar
                .transmission_ratio(f, servo)
                .map_err(|e| Error::Unstable {
                    message: e.to_string(),
                })?;
            ratios[leg.index()] = r;
            self.servo_angle[i + 2] = servo;
            self.servo_speed[i + 2] = self.qd[i + 2] / r - s * self.qd[i + 1];
        }
        Ok(ratios)
    }

    /// Velocities of the foot sphere centres (m/s, world frame), leg order.
    pub fn foot_velocities(&self) -> [[f64; 3]; 4] {
        self.feet.map(|h| {
            let Some(parent) = self.colliders[h].parent() else {
                return [0.0; 3];
            };
            let (v, w) = self.body_velocity(parent);
            let com = self.bodies[parent].center_of_mass();
            let r = self.colliders[h].translation() - com;
            let u = v + w.cross(r);
            [u.x, u.y, u.z].map(f64::from)
        })
    }

    /// The robot's total mass (kg): every link as built (mass scales and payload included).
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }

    /// Joint angles (rad, `JOINT_NAMES` order) at the start of the last physics step.
    pub fn joint_positions(&self) -> [f64; 12] {
        self.q
    }

    /// Joint angles (rad) of the current state.
    pub fn current_joint_positions(&mut self) -> [f64; 12] {
        self.read_joints();
        self.q
    }

    /// Joint speeds (rad/s) at the start of the last physics step.
    pub fn joint_velocities(&self) -> [f64; 12] {
        self.qd
    }

    /// Servo shaft angles (rad) at the start of the last physics step, in the encoder
    /// convention of docs/kinematics.md: the joint angle for the coxa and femur servos (not
    /// mirrored on the right legs), the six-bar arm angle for the tibia servos.
    pub fn servo_angles(&self) -> [f64; 12] {
        self.servo_angle
    }

    /// Servo shaft speeds (rad/s) at the start of the last physics step.
    pub fn servo_velocities(&self) -> [f64; 12] {
        self.servo_speed
    }

    /// Servo shaft torques (N·m) of the last physics step.
    pub fn servo_torques(&self) -> [f64; 12] {
        self.servo_torque
    }

    /// Joint torques (N·m) applied in the last physics step (servos through the six-bar plus
    /// external torques).
    pub fn joint_torques(&self) -> [f64; 12] {
        self.joint_torque
    }

    /// Trunk centre position (m).
    pub fn trunk_position(&self) -> [f64; 3] {
        let p = self.bodies[self.trunk].translation();
        [p.x, p.y, p.z].map(f64::from)
    }

    /// Trunk linear velocity (m/s, world frame, of its centre).
    pub fn trunk_linvel(&self) -> [f64; 3] {
        let v = self.body_velocity(self.trunk).0;
        [v.x, v.y, v.z].map(f64::from)
    }

    /// Trunk angular velocity (rad/s, world frame).
    pub fn trunk_angvel(&self) -> [f64; 3] {
        let w = self.body_velocity(self.trunk).1;
        [w.x, w.y, w.z].map(f64::from)
    }

    /// Trunk orientation as a quaternion (w, x, y, z).
    pub fn trunk_quaternion(&self) -> [f64; 4] {
        let r = self.bodies[self.trunk].rotation();
        [r.w, r.x, r.y, r.z].map(f64::from)
    }

    /// Foot sphere centres (m), in leg order.
    pub fn foot_positions(&self) -> [[f64; 3]; 4] {
        self.feet.map(|h| {
            let p = self.colliders[h].translation();
            [p.x, p.y, p.z].map(f64::from)
        })
    }

    /// World poses of the 13 links, `[x, y, z, qw, qx, qy, qz]` (m): the trunk, then
    /// coxa, femur and tibia of each leg in leg order (rendering and analysis).
    pub fn link_poses(&self) -> [[f64; 7]; 13] {
        let pose = |h: RigidBodyHandle| {
            let b = &self.bodies[h];
            let (t, r) = (b.translation(), b.rotation());
            [t.x, t.y, t.z, r.w, r.x, r.y, r.z].map(f64::from)
        };
        let mut out = [[0.0; 7]; 13];
        out[0] = pose(self.trunk);
        for (k, j) in self.joints.iter().enumerate() {
            out[k + 1] = pose(j.child);
        }
        out
    }

    /// How deep each foot sphere is in the ground (m), 0 if above.
    pub fn foot_penetrations(&self) -> [f64; 4] {
        let r = self.model.config.legs.foot_radius;
        self.foot_positions().map(|p| (r - p[2]).max(0.0))
    }

    /// The full state, as raw bits, for determinism checks: every body's pose and velocity and
    /// every multibody's generalized velocities.
    pub fn state_bits(&self) -> Vec<u32> {
        let mut out = Vec::new();
        for (_, b) in self.bodies.iter() {
            let p = b.position();
            let (v, w) = (b.linvel(), b.angvel());
            let (t, r) = (p.translation, p.rotation);
            for x in [
                t.x, t.y, t.z, r.x, r.y, r.z, r.w, v.x, v.y, v.z, w.x, w.y, w.z,
            ] {
                out.push(x.to_bits());
            }
        }
        for mb in self.multibody_joints.multibodies() {
            out.extend(mb.generalized_velocity().iter().map(|x| x.to_bits()));
        }
        out
    }
}
