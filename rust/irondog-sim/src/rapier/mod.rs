//! The rapier3d engine, one world per robot: the trunk and four legs (coxa, femur, tibia) with
//! the robot layout's masses and inertias ([`crate::layout`]), foot spheres and femur/tibia boxes
//! against the ground, and the servos acting through the six-bar, with the torques computed here
//! every physics step (this file: the world and its step). `build.rs` makes the world
//! ([`RobotWorld::new`]), `contacts.rs` owns the anchored foot friction and the ground queries,
//! `readings.rs` reads the state out.
//!
//! # Ground, contacts and build-time randomization
//! The ground is one collider ([`Ground`]): the halfspace z = 0, a rapier heightfield built from
//! a [`Heightfield`](crate::terrain::Heightfield) (turned +90° about x, since parry's heightfields
//! are y-up), an inclined halfspace, or a halfspace on a kinematic body whose rotation follows
//! [`tilt_at`] (set before every physics step, so contacts see the platform's velocity). The
//! robot starts as [`crate::layout`] places it. A foot is in contact when a narrow-phase
//! contact point of its sphere is within [`CONTACT_TOLERANCE`](crate::params::CONTACT_TOLERANCE).
//! rapier's friction is velocity-level and keeps no anchor, so a standing foot's small velocity
//! errors add up into creep (2–3 mm over the body-pose cases); each touching foot therefore gets
//! an anchor on the ground, and its friction constraint is asked for the tangential velocity
//! that brings it back over it ([`WorldParams::foot_anchor`],
//! [`FOOT_ANCHOR_GAIN`](crate::params::FOOT_ANCHOR_GAIN)), within the Coulomb limit: a foot at
//! the limit slides and its anchor follows. The mass scales, payload and servo strengths of
//! [`WorldParams`] are fixed when the world is built; a push ([`RobotWorld::apply_push`]) adds
//! to the floating root's generalized velocity. Before and after every physics step the trunk
//! state is checked ([`MAX_SPEED`], [`MAX_SPIN`]): rapier can panic on NaN, so a bad state is an
//! [`Error::Unstable`] before it reaches the solver.
//!
//! # Frames
//! Those of [`crate::layout`]: each body frame is its URDF link frame, and a joint's rapier
//! angle is the Table 5 / `JOINT_NAMES` angle q itself.
//!
//! # Formulations and dt, by measurement
//! See [`Formulation`](crate::params::Formulation); `tests/ladder.rs` (standing) and
//! `tests/trot_replay.rs` (the open-loop trot) measure them (before the anchored foot friction).
//! On rapier 0.36.1, 1 solver iteration, kp = 100 N·m/rad, kd = 0.5 N·m·s/rad, an armature of
//! 2·10⁻³ kg·m² per servo; "stands" is 5 s after a 0.5 s landing (release, on a loaded 2-core
//! machine, so ±10%):
//!
//! | formulation | dt | PGS | µs/step | ms per sim s | stands 5 s | trot 5 s |
//! |---|---|---|---|---|---|---|
//! | Multibody | 2 ms | 1–8 | 53–68 | 26–34 | yes | no fall |
//! | Multibody | 4 ms | 1–8 | 51–54 | 13 | yes | no fall |
//! | **Multibody** | **5 ms** | **1–8** | **51–57** | **10–11** | **yes** | **no fall** |
//! | Multibody | 6.7, 10 ms | 1–8 | 55–80 | 7–8 | no (servo loop unstable) | – |
//! | Split | 2 / 4 ms | 8 | 44 | 22 / 11 | yes | – |
//! | Split | 5 ms | 1–8 | 35–42 | 7–8 | no (coxa servo loop) | – |
//! | Split at a 0.05 kg hip body welded to the trunk (all joints multibody DoFs; tried, removed) | 2–5 ms | 1–8 | 42–63 | 10–27 | no (drift 3–15 mm) | – |
//! | Impulse | 2 ms | 4–8 | 16–20 | 8–10 | yes | no fall |
//! | Impulse | 4–5 ms | 1–8 | 16–33 | 4–7 | no | falls (PGS < 8) |
//! | Multibody, [`ServoIntegration::ImplicitDamping`](crate::params::ServoIntegration::ImplicitDamping) | 6.7 ms | 4 | 59 | 9 | yes | no fall (0.50 m, roll 7.4°, pitch 8.2°) |
//! | Multibody, [`ServoIntegration::ImplicitDamping`](crate::params::ServoIntegration::ImplicitDamping) | 10 ms | 4–8 | – | – | yes | no fall, but walks backward (−0.40 / −0.12 m, pitch 14 / 11°) |
//!
//! The default is the multibody at 5 ms with 4 internal PGS iterations: the fastest per
//! simulated second among the formulations that keep the servo physics honest. Impulse joints at
//! 2 ms are cheaper per simulated second (8 ms) but cannot carry an armature on a joint: it has to
//! be baked into link inertias, which puts 4 × 2·10⁻³ kg·m² of spurious roll inertia on the trunk
//! (its own is 1.8·10⁻³). About 70% of a multibody step is rapier's multibody maths
//! (`quadform`, `update_mass_matrix`, LU); our servo and six-bar code is about 3%.
//! The 5 ms limit is the explicit servo damping: kd·dt/J_eff approaches 2 above it. With the
//! damping integrated implicitly ([`ServoIntegration::ImplicitDamping`](crate::params::ServoIntegration::ImplicitDamping): rapier's multibody DoF
//! damping, which adds kd·dt to the mass matrix diagonal, while a servo is not saturated) the
//! robot stands to the same bar at 6.7 ms and 10 ms and trots at 6.7 ms (64 seeded 20 s
//! episodes of `tests/walking.rs`, no fall, pitch −13.1…5.2° against −8.8…4.7° at 5 ms); at
//! 10 ms the explicit spring (√(kp/J_eff)·dt near 2) spoils the trot. It is not the default:
//! the 5 ms explicit law is the one the servo tests pin, and the gain is 3 instead of 4 steps
//! per control step (docs/performance.md). Split fails earlier because its coxa armature is
//! baked into the coxa link, so the coxa's motion relative to the light trunk (roll inertia
//! 1.8·10⁻³ kg·m²) has an effective inertia below J.
//!
//! # Actuation (the six-bar and virtual work)
//! The coxa and femur servos turn their joints directly: servo angle = joint angle, and the servo
//! torque is the joint torque. The tibia servo sits on the coxa, coaxial with the femur joint, and
//! turns the knee through the Watt six-bar. In the six-bar's left-leg convention (femur angle
//! f = side·q_femur, knee k = q_tibia) every pivot but the hip rides on the femur, so the knee is a
//! function of σ = s + f only, k = g(σ), and the servo shaft angle relative to the coxa is
//! ```text
//! s(f, k) = g⁻¹(k) − f,   ∂s/∂k = 1/g'(σ) = 1/r,   ∂s/∂f = −1
//! ```
//! with r = ∂knee/∂servo = `SixBar::transmission_ratio`. (The brief's form
//! ∂s/∂f = −(∂k/∂f)/(∂k/∂s) gives the same −1, since ∂k/∂f = ∂k/∂s.) By virtual work,
//! τ_s·δs = τ_s·(δk/r − δf), so the servo torque τ_s appears in the joint coordinates as
//! ```text
//! τ_knee  = τ_s / r
//! τ_femur += −τ_s · side        (∂f/∂q_femur = side)
//! ```
//! and the servo speed is ṡ = q̇_knee / r − side·q̇_femur. A positive servo torque therefore
//! folds the knee (r > 0) and, as a reaction through the linkage, pushes the femur joint the
//! other way; the femur servo must hold it.
//!
//! Each joint torque is applied as an equal and opposite pair of body torques about the joint
//! axis on the child and the parent link, which is exactly a generalized force on that joint
//! alone. The torque limit is therefore exact at every physics step.
//!
//! # Armature
//! A servo's reflected rotor inertia J (kg·m², `servo.armature` of the config) has kinetic
//! energy ½·J·ṡ². For the coxa and femur servos ṡ = q̇ and J goes on that joint's diagonal
//! (rapier's multibody `armature`, MuJoCo's concept). For the tibia servo
//! ṡ = q̇_knee/r − side·q̇_femur, so J·a·aᵀ with a = (−side, 1/r) on the (femur, knee) block.
//! rapier's armature is diagonal, so we use a diagonal that dominates that block,
//! 1.707·diag(J, J/r²) ([`KNEE_BLOCK_SCALE`], updated every step with r): simply dropping the
//! off-diagonal made the servo mode lighter than its rotor. The femur DoF thus carries
//! J + 1.707·J and the knee 1.707·J/r². Formulations whose joint is not a multibody DoF put the
//! armature on the child link's inertia about the axis instead (see
//! [`Formulation`](crate::params::Formulation)).

mod build;
mod contacts;
mod readings;

use irondog_core::RobotModel;
use irondog_core::names::Leg;
use irondog_core::sixbar::SixBar;
use rapier3d::prelude::*;

use crate::error::{Error, Result};
use crate::params::{Ground, MAX_SPEED, MAX_SPIN, WorldParams};
use crate::physics::check_finite;
use crate::servo::ServoBank;
use crate::terrain::tilt_at;
use contacts::{FootHooks, tilt_rotation};

/// The tibia servo's rotor block J·a·aᵀ (a = (−side, 1/r) on femur, knee) as a diagonal that
/// dominates it: diag(J·(1 + t/|r|), J·(1/r² + 1/(|r|·t))) ≥ J·a·aᵀ for any t > 0 (the difference
/// is PSD); t = √2·|r| scales both diagonal entries by the same 1 + 1/√2 ≈ 1.707. A plain diagonal
/// (dropping the off-diagonal) makes the servo mode lighter than the rotor (aᵀM⁻¹a up to 1.5/J)
/// and the explicit servo loop unstable at 4 ms in stance; the dominant diagonal keeps the servo
/// mode at least as heavy as the true rotor.
pub const KNEE_BLOCK_SCALE: f64 = 1.0 + std::f64::consts::FRAC_1_SQRT_2;

/// A joint: its parent and child bodies and its axis in the parent frame.
#[derive(Debug, Clone, Copy)]
struct JointInfo {
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    axis: Vector,
}

/// Where a joint's armature goes: a multibody DoF, or nowhere adjustable (baked into a link).
#[derive(Debug, Clone, Copy)]
enum ArmatureSlot {
    Dof {
        multibody: MultibodyJointHandle,
        dof: usize,
    },
    Baked,
}

/// The simulated robot: one rapier world.
pub struct RobotWorld {
    model: RobotModel,
    sixbar: SixBar,
    params: WorldParams,
    substeps: usize,
    gravity: Vector,
    integration: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    trunk: RigidBodyHandle,
    ground: RigidBodyHandle,
    ground_collider: ColliderHandle,
    total_mass: f64,
    joints: [JointInfo; 12],
    armature: [ArmatureSlot; 12],
    /// Per leg: its servo damping goes through rapier's implicit DoF damping (see
    /// [`ServoIntegration`](crate::params::ServoIntegration)); fixed when the world is built.
    implicit_legs: [bool; 4],
    feet: [ColliderHandle; 4],
    /// Per foot, while it touches: the material point of its sphere that touched down (in the
    /// tibia's frame) and where on the ground it touched (in the ground body's frame, which the
    /// tilt platform carries); both reset when the foot slides at the Coulomb limit.
    anchors: [Option<(Vector, Vector)>; 4],
    /// The anchored friction's hooks: the tangential velocity each foot asks for this step.
    hooks: FootHooks,
    servos: ServoBank,
    /// Joint angles and speeds of the last physics step (rad, rad/s).
    q: [f64; 12],
    qd: [f64; 12],
    /// Servo shaft angles, speeds and torques of the last physics step.
    servo_angle: [f64; 12],
    servo_speed: [f64; 12],
    servo_torque: [f64; 12],
    /// Joint torques applied in the last physics step (N·m).
    joint_torque: [f64; 12],
    /// Extra joint torques added every step (tests: external loads).
    external_torque: [f64; 12],
    steps: u64,
}

/// An f64 vector in rapier's f32.
fn v3(v: nalgebra::Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// A rotation by `angle` (rad) about a unit `axis`, in rapier's f32.
fn rot(axis: Vector, angle: f64) -> Rotation {
    Rotation::from_axis_angle(axis, angle as f32)
}

impl RobotWorld {
    /// Command servo-angle targets (rad, `JOINT_NAMES` order; the tibia entries are tibia servo
    /// shaft angles) at a control step. They act after the configured latency.
    pub fn command_servos(&mut self, targets: &[f64; 12]) -> Result<()> {
        self.servos.command(targets)
    }

    /// The servo targets (rad) that hold the joint angles `q` (`JOINT_NAMES` order): the tibia
    /// entries go through the six-bar inverse.
    pub fn servo_targets_for_joints(&self, q: &[f64; 12]) -> Result<[f64; 12]> {
        let mut out = *q;
        for leg in Leg::ALL {
            let i = 3 * leg.index();
            out[i + 2] = self
                .sixbar
                .servo_from_knee(leg.side() * q[i + 1], q[i + 2])?;
        }
        Ok(out)
    }

    /// Command joint-angle targets (rad, `JOINT_NAMES` order) at a control step.
    pub fn command_joints(&mut self, q: &[f64; 12]) -> Result<()> {
        let t = self.servo_targets_for_joints(q)?;
        self.servos.command(&t)
    }

    /// Extra joint torques (N·m, `JOINT_NAMES` order) applied every physics step from now on,
    /// on top of the servos: external loads for tests and perturbations.
    pub fn set_external_joint_torques(&mut self, tau: &[f64; 12]) -> Result<()> {
        check_finite("external joint torques", tau)?;
        self.external_torque = *tau;
        Ok(())
    }

    /// Run one control step: `substeps` physics steps.
    pub fn step_control(&mut self) -> Result<()> {
        for _ in 0..self.substeps {
            self.step_physics()?;
        }
        Ok(())
    }

    /// Check the state before a step: rapier can panic on NaN or absurd velocities.
    fn check_state(&self) -> Result<()> {
        let (v, w) = self.body_velocity(self.trunk);
        let p = self.bodies[self.trunk].translation();
        let mb_ok = self.multibody_joints.multibodies().all(|mb| {
            mb.generalized_velocity()
                .iter()
                .all(|x| x.is_finite() && x.abs() < 1.0e4)
        });
        if p.is_finite()
            && p.length() < 1.0e4
            && v.is_finite()
            && w.is_finite()
            && v.length() < MAX_SPEED
            && w.length() < MAX_SPIN
            && mb_ok
        {
            Ok(())
        } else {
            Err(Error::Unstable {
                message: format!("trunk at {p:?}, velocity {v:?}, angular velocity {w:?}"),
            })
        }
    }

    /// One physics step: servo torques from the current state, then the rapier step.
    pub fn step_physics(&mut self) -> Result<()> {
        self.check_state()?;
        self.read_joints();
        let ratios = self.read_servos()?;
        let mut tau = self.external_torque;
        let kd = self.params.servo.kd;
        for leg in Leg::ALL {
            let i = 3 * leg.index();
            let s = leg.side();
            let r = ratios[leg.index()];
            let implicit = self.implicit_legs[leg.index()];
            // The torque applied explicitly by each servo, and whether its damping is implicit.
            let mut explicit = [0.0; 3];
            let mut damped = [false; 3];
            for k in 0..3 {
                let (a, w) = (self.servo_angle[i + k], self.servo_speed[i + k]);
                let split = if implicit {
                    self.servos.torque_split(i + k, a, w, kd)
                } else {
                    self.servos.torque(i + k, a, w).map(|t| (t, false))
                };
                let (t, d) = split.unwrap_or((0.0, false));
                explicit[k] = t;
                damped[k] = d;
                self.servo_torque[i + k] = if d { t - kd * w } else { t };
            }
            tau[i] += explicit[0];
            tau[i + 1] += explicit[1] - s * explicit[2];
            tau[i + 2] += explicit[2] / r;
            if implicit {
                // Diagonal damping per DoF; the tibia servo's off-diagonal terms stay explicit.
                let mut damp = [0.0; 3];
                if damped[0] {
                    damp[0] = kd;
                }
                if damped[1] {
                    damp[1] += kd;
                }
                if damped[2] {
                    damp[1] += kd;
                    damp[2] = kd / (r * r);
                    tau[i + 1] += kd * s * self.qd[i + 2] / r;
                    tau[i + 2] += kd * s * self.qd[i + 1] / r;
                }
                for (k, d) in damp.iter().enumerate() {
                    if let ArmatureSlot::Dof { multibody, dof } = self.armature[i + k]
                        && let Some((mb, _)) = self.multibody_joints.get_mut(multibody)
                    {
                        mb.damping_mut()[dof] = *d as f32;
                    }
                }
            }
            // Armature of the knee follows the ratio.
            if let ArmatureSlot::Dof { multibody, dof } = self.armature[i + 2]
                && let Some((mb, _)) = self.multibody_joints.get_mut(multibody)
            {
                let arm = self.params.servo.armature;
                mb.armature_mut()[dof] = (KNEE_BLOCK_SCALE * arm / (r * r)) as f32;
            }
        }
        if self.steps == 0 {
            self.set_static_armature();
        }
        self.joint_torque = tau;
        for (_, b) in self.bodies.iter_mut() {
            b.reset_torques(false);
        }
        for (j, t) in self.joints.iter().zip(tau.iter()) {
            let axis_w = *self.bodies[j.parent].rotation() * j.axis * (*t as f32);
            self.bodies[j.child].add_torque(axis_w, false);
            self.bodies[j.parent].add_torque(-axis_w, false);
        }
        if let Some(beta) = self.params.foot_anchor {
            self.update_foot_anchors(beta as f32);
        }
        if let Ground::Tilt(cfg) = &self.params.ground {
            let t_next = (self.steps + 1) as f64 * self.params.dt;
            let r = tilt_rotation(tilt_at(cfg, t_next));
            self.bodies[self.ground].set_next_kinematic_rotation(r);
        }
        self.pipeline.step(
            self.gravity,
            &self.integration,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &self.hooks,
            &(),
        );
        self.steps += 1;
        let p = self.bodies[self.trunk].translation();
        if !(p.is_finite() && p.z.abs() < 100.0) {
            return Err(Error::Unstable {
                message: format!("trunk at {p:?}"),
            });
        }
        self.check_state()
    }

    /// Add a horizontal velocity kick (m/s, world frame) to the trunk: to the floating root's
    /// generalized velocity (a multibody) or the trunk body's velocity.
    pub fn apply_push(&mut self, dv: [f64; 2]) -> Result<()> {
        check_finite("push", &dv)?;
        self.add_trunk_velocity([dv[0], dv[1], 0.0]);
        Ok(())
    }

    /// Add to the trunk's linear velocity, unchecked (tests: corrupting the state on purpose).
    #[doc(hidden)]
    pub fn add_trunk_velocity(&mut self, dv: [f64; 3]) {
        let d = Vector::new(dv[0] as f32, dv[1] as f32, dv[2] as f32);
        if let Some(id) = self.multibody_joints.rigid_body_link(self.trunk).copied()
            && let Some(mb) = self.multibody_joints.get_multibody_mut(id.multibody)
            && id.id == 0
        {
            let mut v = mb.generalized_velocity_mut();
            if v.len() >= 6 {
                v[0] += d.x;
                v[1] += d.y;
                v[2] += d.z;
            }
        }
        let b = &mut self.bodies[self.trunk];
        let v = b.linvel() + d;
        b.set_linvel(v, true);
    }

    /// Coxa J and femur J + (1 + 1/√2)·J (femur servo + the tibia servo's rotor, see the module doc).
    fn set_static_armature(&mut self) {
        let arm = self.params.servo.armature;
        for leg in 0..4 {
            for (k, a) in [(0, arm), (1, arm + KNEE_BLOCK_SCALE * arm)] {
                if let ArmatureSlot::Dof { multibody, dof } = self.armature[3 * leg + k]
                    && let Some((mb, _)) = self.multibody_joints.get_mut(multibody)
                {
                    mb.armature_mut()[dof] = a as f32;
                }
            }
        }
    }
}
