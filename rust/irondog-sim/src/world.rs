//! One rapier3d world per robot: the trunk and four legs (coxa, femur, tibia) with the robot
//! model's masses and inertias, foot spheres and femur/tibia boxes against a halfspace ground, and
//! the servos acting through the six-bar, with the torques computed here every physics step.
//!
//! # Ground, contacts and build-time randomization
//! The ground is one collider ([`Ground`]): the halfspace z = 0, a rapier heightfield built from
//! a [`Heightfield`] (turned +90° about x, since parry's heightfields are y-up), an inclined
//! halfspace, or a halfspace on a kinematic body whose rotation follows [`tilt_at`] (set before
//! every physics step, so contacts see the platform's velocity). On a slope the robot starts
//! aligned with it (the trunk pitched nose-up by the slope angle, every foot just touching);
//! on rough ground it is raised so that no standing foot starts below it. A foot is in contact
//! when a narrow-phase contact point of its sphere is within [`CONTACT_TOLERANCE`]. rapier's
//! friction is velocity-level and keeps no anchor, so a standing foot's small velocity errors
//! add up into creep (2–3 mm over the body-pose cases); each touching foot therefore gets an
//! anchor on the ground, and its friction constraint is asked for the tangential velocity that
//! brings it back over it ([`WorldParams::foot_anchor`], [`FOOT_ANCHOR_GAIN`]), within the
//! Coulomb limit: a foot at the limit slides and its anchor follows. Link mass scales (inertias
//! scale with them), a trunk payload (a point mass at the trunk centre) and per-servo
//! stall-torque scales are [`WorldParams`] fields, fixed when the world is built; a push
//! ([`RobotWorld::apply_push`]) adds to the floating root's generalized velocity. Before and
//! after every physics step the trunk state is checked (finite, |v| < [`MAX_SPEED`],
//! |ω| < [`MAX_SPIN`]): rapier can panic on NaN, so a bad state is an [`Error::Unstable`]
//! before it reaches the solver.
//!
//! # Frames
//! World z is up, gravity −z, the ground is the plane z = 0. Each link's body frame is its URDF
//! link frame: the coxa frame at the hip, the femur frame at (0, side·L1, 0) of the coxa, the tibia
//! frame at (0, 0, −L2) of the femur; at q = 0 every link frame is parallel to the trunk's. The
//! joint axes (in the parent frame) are coxa +x, femur (0, side, 0), tibia (0, −1, 0), so a
//! joint's rapier angle is the Table 5 / `JOINT_NAMES` angle q itself.
//!
//! # Formulations and dt, by measurement
//! See [`Formulation`]; `tests/ladder.rs` (standing) and `tests/trot_replay.rs` (the open-loop
//! trot) measure them (before the anchored foot friction). On rapier 0.36.1, 1 solver
//! iteration, kp = 100 N·m/rad, kd = 0.5
//! N·m·s/rad, an armature of 2·10⁻³ kg·m² per servo; "stands" is 5 s after a 0.5 s landing
//! (release, on a loaded 2-core machine, so ±10%):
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
//! | Multibody, [`ServoIntegration::ImplicitDamping`] | 6.7 ms | 4 | 59 | 9 | yes | no fall (0.50 m, roll 7.4°, pitch 8.2°) |
//! | Multibody, [`ServoIntegration::ImplicitDamping`] | 10 ms | 4–8 | – | – | yes | no fall, but walks backward (−0.40 / −0.12 m, pitch 14 / 11°) |
//!
//! The default is the multibody at 5 ms with 4 internal PGS iterations: the fastest per
//! simulated second among the formulations that keep the servo physics honest. Impulse joints at
//! 2 ms are cheaper per simulated second (8 ms) but cannot carry an armature on a joint: it has to
//! be baked into link inertias, which puts 4 × 2·10⁻³ kg·m² of spurious roll inertia on the trunk
//! (its own is 1.8·10⁻³). About 70% of a multibody step is rapier's multibody maths
//! (`quadform`, `update_mass_matrix`, LU); our servo and six-bar code is about 3%.
//! The 5 ms limit is the explicit servo damping: kd·dt/J_eff approaches 2 above it. With the
//! damping integrated implicitly ([`ServoIntegration::ImplicitDamping`]: rapier's multibody DoF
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
//! armature on the child link's inertia
//! about the axis instead (see [`Formulation`]).

use irondog_core::RobotModel;
use irondog_core::kinematics;
use irondog_core::names::Leg;
use irondog_core::sixbar::SixBar;
use rapier3d::prelude::*;

use std::sync::Arc;

use irondog_core::task::TerrainConfig;
use rapier3d::parry::utils::Array2;

use crate::error::{Error, Result};
use crate::servo::{ServoBank, ServoParams};
use crate::terrain::{Heightfield, slope_height, tilt_at};
use crate::tree::PdIntegration;
use irondog_core::config::EngineKind;

/// The default gain β of the anchored foot friction ([`WorldParams::foot_anchor`]): the share
/// of a stance foot's offset from its anchor that its friction constraint is asked to undo per
/// physics step. Measured with the body-pose scenario (`python -m irondog.scenarios body_pose`):
/// without anchors the feet creep and slide 2.2–3.2 mm in the z and pitch cases; with β = 0.2
/// or 0.5 every foot stays within 1.28 / 1.20 mm, what MuJoCo gives the same robot and commands
/// (`python train/mujoco_reference.py --body-pose`: 1.20 mm).
pub const FOOT_ANCHOR_GAIN: f64 = 0.5;

/// A foot touches the ground when a contact point of its sphere is closer than this (m).
pub const CONTACT_TOLERANCE: f64 = 1.0e-3;

/// The ground the robot stands on.
#[derive(Debug, Clone, PartialEq)]
pub enum Ground {
    /// The plane z = 0 (a halfspace).
    Flat,
    /// A heightfield collider (the robot starts on its flat patch at the origin).
    Rough(Arc<Heightfield>),
    /// An inclined halfspace through the origin, uphill along +x by `slope_angle`.
    Slope(TerrainConfig),
    /// A kinematic platform (a halfspace through the origin) whose roll and pitch follow
    /// [`tilt_at`], set every physics step.
    Tilt(TerrainConfig),
}

/// How the legs are jointed to the trunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Formulation {
    /// One multibody of 18 DoF rooted at the floating trunk (all 12 joints reduced coordinates,
    /// armature exact on the diagonal).
    Multibody,
    /// Each leg its own multibody rooted at its (floating) coxa, the trunk a rigid body, joined
    /// to each coxa by an impulse revolute joint. The coxa armature goes on the coxa link's
    /// inertia about x.
    Split,
    /// Every joint an impulse joint. All armature goes on the child links' inertia about the
    /// axes.
    Impulse,
}

/// The world's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldParams {
    /// Physics step (s). Must divide `control_dt`.
    pub dt: f64,
    /// Control step (s): the servo command and latency period. Default 0.02 (50 Hz).
    pub control_dt: f64,
    /// The joint formulation.
    pub formulation: Formulation,
    /// rapier `num_solver_iterations`.
    pub solver_iterations: usize,
    /// rapier `num_internal_pgs_iterations`.
    pub pgs_iterations: usize,
    /// rapier `length_unit` (m): scales the allowed penetration (0.005·unit) and the contact
    /// prediction distance (0.02·unit). Default 0.1 for this 30 cm robot.
    pub length_unit: f64,
    /// Run friction in the position-bias pass too (stops stance feet creeping).
    pub friction_in_bias_pass: bool,
    /// `static_contact_softness` natural frequency (Hz) and damping ratio; `None` keeps rapier's.
    pub static_contact_softness: Option<(f64, f64)>,
    /// Foot, link and ground friction coefficient (averaged per pair). Default 1.0.
    pub friction: f64,
    /// The servos.
    pub servo: ServoParams,
    /// Fix the trunk in space (legs-in-the-air tests).
    pub fixed_trunk: bool,
    /// Lowest foot point above the ground at the start (m); 0 = just touching.
    pub clearance: f64,
    /// Gravity (m/s², world frame). Default (0, 0, −9.81).
    pub gravity: [f64; 3],
    /// Mass (and inertia) scale of each link: `[trunk, FR coxa, FR femur, FR tibia, FL coxa,
    /// …, BL tibia]`. Default all 1.
    pub mass_scale: [f64; 13],
    /// A point mass added at the trunk centre (kg). Default 0.
    pub payload: f64,
    /// Stall-torque scale of each servo, `JOINT_NAMES` order. Default all 1.
    pub servo_strength: [f64; 12],
    /// The ground. Default [`Ground::Flat`].
    pub ground: Ground,
    /// Offsets (rad, `JOINT_NAMES` order, each within ±0.2) added to the standing pose at the
    /// start; the servos hold the offset pose. Default all 0.
    pub joint_offset: [f64; 12],
    /// How the servo law is integrated. Default [`ServoIntegration::Explicit`].
    pub servo_integration: ServoIntegration,
    /// Anchored foot friction: `Some(β)` gives each touching foot an anchor on the ground and
    /// asks rapier's friction constraint for the tangential velocity −β·d/dt that brings the
    /// foot's contact point back over it (d its offset from the anchor), so that friction's
    /// velocity errors do not add up into creep; a foot whose friction is at the Coulomb limit
    /// slides and its anchor follows it. `None`: rapier's friction alone (it holds no anchor).
    pub foot_anchor: Option<f64>,
    /// The engine that builds and steps the world. Default: the config's `physics.engine`.
    pub engine: EngineKind,
    /// How the tree engine integrates the servos' PD (`physics.tree.implicit_pd`); the rapier
    /// engine's is [`WorldParams::servo_integration`]. Default: implicit.
    pub tree_pd: PdIntegration,
}

/// How the servo law τ = kp·e − kd·ṡ is integrated over a physics step (see the module doc).
/// The implicit form uses rapier's multibody DoF damping, which rapier integrates at the
/// end-of-step speed (it adds damping·dt to the mass matrix diagonal); it applies only to legs
/// whose three joints are multibody DoFs, and only while a servo is not saturated (a saturated
/// servo's torque is its bound, applied explicitly). The tibia servo's damping block on
/// (femur, knee) is split: its diagonal implicit, its off-diagonal terms explicit. The reported
/// servo torque is kp·e − kd·ṡ at the start-of-step speed, within the bounds; the applied damping
/// uses the end-of-step speed, so the applied torque can differ from it by kd·Δṡ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServoIntegration {
    /// Both terms from the start-of-step state (kd·dt/J_eff must stay below 2: dt ≤ 5 ms).
    Explicit,
    /// The damping −kd·ṡ at the end-of-step speed, the spring explicit (ω·dt = √(kp/J_eff)·dt
    /// must stay below 2). Stands and trots without a fall at 6.7 ms; at 10 ms it stands, but
    /// the trot walks backward, pitching up to 14°.
    ImplicitDamping,
}

impl WorldParams {
    /// The defaults for a robot model (the formulation and dt chosen by measurement).
    pub fn new(model: &RobotModel) -> WorldParams {
        WorldParams {
            dt: 0.005,
            control_dt: 0.02,
            formulation: Formulation::Multibody,
            solver_iterations: 1,
            pgs_iterations: 4,
            length_unit: 0.1,
            friction_in_bias_pass: true,
            static_contact_softness: Some((200.0, 1.0)),
            friction: 1.0,
            servo: ServoParams::from_config(&model.config.servo),
            fixed_trunk: false,
            clearance: 0.0,
            gravity: [0.0, 0.0, -9.81],
            mass_scale: [1.0; 13],
            payload: 0.0,
            servo_strength: [1.0; 12],
            ground: Ground::Flat,
            joint_offset: [0.0; 12],
            servo_integration: ServoIntegration::Explicit,
            foot_anchor: Some(FOOT_ANCHOR_GAIN),
            engine: model.config.physics.engine,
            tree_pd: if model.config.physics.tree.implicit_pd {
                PdIntegration::Implicit
            } else {
                PdIntegration::Explicit
            },
        }
    }

    /// The number of physics steps per control step.
    pub fn substeps(&self) -> Result<usize> {
        let n = self.control_dt / self.dt;
        let r = n.round();
        if !(self.dt.is_finite() && self.dt > 0.0 && r >= 1.0 && (n - r).abs() < 1e-6) {
            return Err(Error::InvalidParameter {
                name: "dt".to_string(),
                message: format!(
                    "must be > 0 and divide control_dt = {} s, got {}",
                    self.control_dt, self.dt
                ),
            });
        }
        Ok(r as usize)
    }

    /// Check every value.
    pub fn validate(&self) -> Result<()> {
        self.substeps()?;
        self.servo.validate()?;
        let bad = |name: &str, message: String| {
            Err(Error::InvalidParameter {
                name: name.to_string(),
                message,
            })
        };
        if self.solver_iterations == 0 {
            return bad("solver_iterations", "must be >= 1".to_string());
        }
        if self.pgs_iterations == 0 {
            return bad("pgs_iterations", "must be >= 1".to_string());
        }
        if !(self.length_unit.is_finite() && self.length_unit > 0.0) {
            return bad(
                "length_unit",
                format!("must be > 0, got {}", self.length_unit),
            );
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return bad("friction", format!("must be >= 0, got {}", self.friction));
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return bad("clearance", format!("must be >= 0, got {}", self.clearance));
        }
        if self.gravity.iter().any(|g| !g.is_finite()) {
            return bad("gravity", format!("must be finite, got {:?}", self.gravity));
        }
        if let Some(m) = self
            .mass_scale
            .iter()
            .find(|m| !(m.is_finite() && **m > 0.0))
        {
            return bad("mass_scale", format!("must be > 0, got {m}"));
        }
        if let Some(o) = self
            .joint_offset
            .iter()
            .find(|o| !(o.is_finite() && o.abs() <= 0.2))
        {
            return bad("joint_offset", format!("must be within ±0.2 rad, got {o}"));
        }
        if !(self.payload.is_finite() && self.payload >= 0.0) {
            return bad("payload", format!("must be >= 0, got {}", self.payload));
        }
        if let Some(m) = self
            .servo_strength
            .iter()
            .find(|m| !(m.is_finite() && **m > 0.0))
        {
            return bad("servo_strength", format!("must be > 0, got {m}"));
        }
        if let Ground::Rough(h) = &self.ground
            && (h.n < 2 || h.heights.len() != h.n * h.n || h.heights.iter().any(|v| !v.is_finite()))
        {
            return bad(
                "ground",
                "a heightfield needs n >= 2 and n² finite heights".to_string(),
            );
        }
        if let Some((f, z)) = self.static_contact_softness
            && !(f.is_finite() && f > 0.0 && z.is_finite() && z >= 0.0)
        {
            return bad(
                "static_contact_softness",
                format!("must be (> 0, >= 0), got ({f}, {z})"),
            );
        }
        Ok(())
    }
}

/// The tibia servo's rotor block J·a·aᵀ (a = (−side, 1/r) on femur, knee) as a diagonal that
/// dominates it: diag(J·(1 + t/|r|), J·(1/r² + 1/(|r|·t))) ≥ J·a·aᵀ for any t > 0 (the difference
/// is PSD); t = √2·|r| scales both diagonal entries by the same 1 + 1/√2 ≈ 1.707. A plain diagonal
/// (dropping the off-diagonal) makes the servo mode lighter than the rotor (aᵀM⁻¹a up to 1.5/J)
/// and the explicit servo loop unstable at 4 ms in stance; the dominant diagonal keeps the servo
/// mode at least as heavy as the true rotor.
pub const KNEE_BLOCK_SCALE: f64 = 1.0 + std::f64::consts::FRAC_1_SQRT_2;

/// The trunk speed (m/s) beyond which the state counts as exploded.
pub const MAX_SPEED: f32 = 50.0;
/// The trunk angular speed (rad/s) beyond which the state counts as exploded.
pub const MAX_SPIN: f32 = 500.0;

/// Collision group of the robot's colliders.
const ROBOT_GROUP: Group = Group::GROUP_1;
/// Collision group of the ground.
const GROUND_GROUP: Group = Group::GROUP_2;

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
    /// [`ServoIntegration`]); fixed when the world is built.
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

/// The physics hooks of the anchored foot friction: each foot's solver contacts get the
/// tangential velocity (foot relative to the ground, world frame) of [`FootHooks::target`].
#[derive(Debug, Clone)]
struct FootHooks {
    feet: [ColliderHandle; 4],
    target: [Vector; 4],
}

impl PhysicsHooks for FootHooks {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let (leg, sign) = match self.feet.iter().position(|h| *h == context.collider1) {
            Some(i) => (i, 1.0),
            None => match self.feet.iter().position(|h| *h == context.collider2) {
                Some(i) => (i, -1.0),
                None => return,
            },
        };
        // rapier's tangent velocity is the second collider's surface velocity relative to the
        // first's; the target is the foot's relative to the ground.
        let v = self.target[leg] * -sign;
        if let Some(m) = context.rigid_mut() {
            for c in m.solver_contacts.iter_mut() {
                c.tangent_velocity = v;
            }
        }
    }
}

fn v3(v: nalgebra::Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

fn rot(axis: Vector, angle: f64) -> Rotation {
    Rotation::from_axis_angle(axis, angle as f32)
}

fn diag(m: &nalgebra::Matrix3<f64>) -> Vector {
    Vector::new(m[(0, 0)] as f32, m[(1, 1)] as f32, m[(2, 2)] as f32)
}

/// The tilt platform's rotation for a (roll, pitch): `Ry(pitch)·Rx(roll)`.
fn tilt_rotation(rp: [f64; 2]) -> Rotation {
    rot(Vector::Y, rp[1]) * rot(Vector::X, rp[0])
}

/// The ground's height (m) under (x, y); `tilt` is the platform's current rotation
/// (`None`: level).
fn ground_height_at(ground: &Ground, tilt: Option<Rotation>, x: f64, y: f64) -> f64 {
    match ground {
        Ground::Flat => 0.0,
        Ground::Rough(h) => h.height_at(x, y),
        Ground::Slope(cfg) => slope_height(cfg, x),
        Ground::Tilt(_) => {
            let Some(r) = tilt else { return 0.0 };
            let n = r * Vector::Z;
            let (nx, ny, nz) = (f64::from(n.x), f64::from(n.y), f64::from(n.z));
            if nz.abs() < 1e-9 {
                0.0
            } else {
                -(nx * x + ny * y) / nz
            }
        }
    }
}

impl RobotWorld {
    /// Build the world in the standing pose (Table 5) with the lowest foot `params.clearance`
    /// above the ground.
    pub fn new(model: &RobotModel, params: WorldParams) -> Result<RobotWorld> {
        params.validate()?;
        let substeps = params.substeps()?;
        let sixbar = SixBar::new(model.config.sixbar_geometry())?;
        let c = &model.config;
        let q0: [[f64; 3]; 4] = Leg::ALL.map(|leg| {
            let mut q = model.standing_q(leg);
            for (j, v) in q.iter_mut().enumerate() {
                let [lo, hi] = model.joint_limits(leg, j);
                *v = (*v + params.joint_offset[3 * leg.index() + j]).clamp(lo, hi);
            }
            q
        });

        let mut integration = IntegrationParameters {
            dt: params.dt as f32,
            num_solver_iterations: params.solver_iterations,
            num_internal_pgs_iterations: params.pgs_iterations,
            length_unit: params.length_unit as f32,
            friction_in_bias_pass: params.friction_in_bias_pass,
            max_ccd_substeps: 0,
            ..IntegrationParameters::default()
        };
        if let Some((f, z)) = params.static_contact_softness {
            integration.static_contact_softness = SpringCoefficients::new(f as f32, z as f32);
        }

        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut impulse_joints = ImpulseJointSet::new();
        let mut multibody_joints = MultibodyJointSet::new();

        // Height: the lowest foot sphere just touches z = 0 (plus the clearance).
        let feet = Leg::ALL.map(|leg| kinematics::leg_fk(model, leg, q0[leg.index()]));
        let lowest = feet.iter().map(|f| f.z).fold(f64::INFINITY, f64::min);
        let height = -lowest + c.legs.foot_radius + params.clearance;
        // On a slope the trunk starts aligned with the incline (its z along the slope's normal,
        // its nose uphill) at `height` above the plane through the origin; on rough ground the
        // robot is raised so that no standing foot starts below it.
        let trunk_pose = match &params.ground {
            Ground::Slope(cfg) => {
                let r = rot(Vector::Y, -cfg.slope_angle);
                Pose::from_parts(r * Vector::new(0.0, 0.0, height as f32), r)
            }
            ground => {
                let lift = feet
                    .iter()
                    .map(|f| ground_height_at(ground, None, f.x, f.y))
                    .fold(0.0_f64, f64::max);
                Pose::from_translation(Vector::new(0.0, 0.0, (height + lift) as f32))
            }
        };

        let robot_groups =
            InteractionGroups::new(ROBOT_GROUP, GROUND_GROUP, InteractionTestMode::And);
        let ground_groups =
            InteractionGroups::new(GROUND_GROUP, ROBOT_GROUP, InteractionTestMode::And);
        let mu = params.friction as f32;
        let body = |fixed: bool, pose: Pose, com: Vector, mass: f64, inertia: Vector| {
            let builder = if fixed {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            };
            builder
                .pose(pose)
                .additional_mass_properties(MassProperties::new(com, mass as f32, inertia))
                .can_sleep(false)
                .ccd_enabled(false)
                .build()
        };
        let shape = |b: ColliderBuilder, at: Vector| {
            b.translation(at)
                .density(0.0)
                .friction(mu)
                .collision_groups(robot_groups)
                .build()
        };

        // Ground.
        let ground_body = match params.ground {
            Ground::Tilt(_) => RigidBodyBuilder::kinematic_position_based(),
            _ => RigidBodyBuilder::fixed(),
        };
        let ground = bodies.insert(ground_body.build());
        let ground_shape = match &params.ground {
            Ground::Flat | Ground::Tilt(_) => {
                ColliderBuilder::halfspace(rapier3d::na::Unit::new_unchecked(Vector::Z))
            }
            Ground::Slope(cfg) => {
                let (s, c) = cfg.slope_angle.sin_cos();
                ColliderBuilder::halfspace(rapier3d::na::Unit::new_unchecked(Vector::new(
                    -s as f32, 0.0, c as f32,
                )))
            }
            Ground::Rough(h) => {
                // parry's heightfield is y-up with rows along z and columns along x; turned
                // +90° about x, local z is world −y. Row r is world y = half − r·cell.
                let n = h.n;
                let mut data = vec![0.0f32; n * n];
                for col in 0..n {
                    for row in 0..n {
                        data[row + col * n] = h.heights[col * n + (n - 1 - row)] as f32;
                    }
                }
                let side = ((n - 1) as f64 * h.cell) as f32;
                ColliderBuilder::heightfield(Array2::new(n, n, data), Vector::new(side, 1.0, side))
                    .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
            }
        };
        let ground_collider = colliders.insert_with_parent(
            ground_shape
                .friction(mu)
                .collision_groups(ground_groups)
                .build(),
            ground,
            &mut bodies,
        );

        // Trunk.
        let trunk = bodies.insert(body(
            params.fixed_trunk,
            trunk_pose,
            Vector::ZERO,
            c.trunk.mass * params.mass_scale[0] + params.payload,
            diag(&model.trunk_inertia()) * params.mass_scale[0] as f32,
        ));
        let t = &c.trunk;
        colliders.insert_with_parent(
            shape(
                ColliderBuilder::cuboid(
                    (t.length / 2.0) as f32,
                    (t.width / 2.0) as f32,
                    (t.height / 2.0) as f32,
                ),
                Vector::ZERO,
            ),
            trunk,
            &mut bodies,
        );

        let arm = params.servo.armature;
        let (l1, l2, l3) = (c.legs.coxa_offset, c.femur.length, c.tibia.length);
        let r_foot = c.legs.foot_radius;
        let mut joints = Vec::with_capacity(12);
        let mut armature = Vec::with_capacity(12);
        let mut feet_h = Vec::with_capacity(4);
        let mut mb_init: Vec<(MultibodyJointHandle, RigidBodyHandle, f64)> = Vec::new();
        for leg in Leg::ALL {
            let s = leg.side();
            let q = q0[leg.index()];
            let axes = [
                Vector::X,
                Vector::new(0.0, s as f32, 0.0),
                Vector::new(0.0, -1.0, 0.0),
            ];
            let anchors = [
                v3(model.hip(leg)),
                Vector::new(0.0, (s * l1) as f32, 0.0),
                Vector::new(0.0, 0.0, -l2 as f32),
            ];
            // Link poses in the standing pose.
            let coxa_pose = trunk_pose * Pose::from_parts(anchors[0], rot(axes[0], q[0]));
            let femur_pose = coxa_pose * Pose::from_parts(anchors[1], rot(axes[1], q[1]));
            let tibia_pose = femur_pose * Pose::from_parts(anchors[2], rot(axes[2], q[2]));

            // Inertias; armature baked into links where the joint is not a multibody DoF.
            let ms = |k: usize| params.mass_scale[1 + 3 * leg.index() + k];
            let mut coxa_i = diag(&model.coxa_inertia()) * ms(0) as f32;
            let mut femur_i = diag(&model.femur_inertia()) * ms(1) as f32;
            let mut tibia_i = diag(&model.tibia_inertia()) * ms(2) as f32;
            let knee_arm = {
                let sv = sixbar.servo_from_knee(s * q[1], q[2])?;
                let r = sixbar.transmission_ratio(s * q[1], sv)?;
                arm / (r * r)
            };
            match params.formulation {
                Formulation::Multibody => {}
                Formulation::Split => coxa_i.x += arm as f32,
                Formulation::Impulse => {
                    coxa_i.x += arm as f32;
                    femur_i.y += (2.0 * arm) as f32;
                    tibia_i.y += knee_arm as f32;
                }
            }
            let coxa_com = model.coxa_com_local();
            let coxa_com = Vector::new(
                coxa_com.x as f32,
                (s * coxa_com.y) as f32,
                coxa_com.z as f32,
            );
            let coxa = bodies.insert(body(
                false,
                coxa_pose,
                coxa_com,
                c.coxa.mass * ms(0),
                coxa_i,
            ));
            let femur = bodies.insert(body(
                false,
                femur_pose,
                Vector::new(0.0, 0.0, (-l2 / 2.0) as f32),
                c.femur.mass * ms(1),
                femur_i,
            ));
            let tibia = bodies.insert(body(
                false,
                tibia_pose,
                Vector::new(0.0, 0.0, (-l3 / 2.0) as f32),
                c.tibia.mass * ms(2),
                tibia_i,
            ));

            // Colliders: femur and tibia boxes, the foot sphere. The tibia box stops one foot
            // diameter short of the tip so that only the sphere touches there.
            // A bar hanging down its body's −z from the joint: width, thickness, length (m).
            let bar = |w: f64, t: f64, l: f64| {
                shape(
                    ColliderBuilder::cuboid((w / 2.0) as f32, (t / 2.0) as f32, (l / 2.0) as f32),
                    Vector::new(0.0, 0.0, (-l / 2.0) as f32),
                )
            };
            colliders.insert_with_parent(
                bar(c.femur.width, c.femur.thickness, l2),
                femur,
                &mut bodies,
            );
            colliders.insert_with_parent(
                bar(c.tibia.width, c.tibia.thickness, l3 - 2.0 * r_foot),
                tibia,
                &mut bodies,
            );
            let mut foot = shape(
                ColliderBuilder::ball(r_foot as f32),
                Vector::new(0.0, 0.0, -l3 as f32),
            );
            if params.foot_anchor.is_some() {
                foot.set_active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS);
            }
            feet_h.push(colliders.insert_with_parent(foot, tibia, &mut bodies));

            // Joints.
            let limits = [0, 1, 2].map(|j| model.joint_limits(leg, j));
            let links = [(trunk, coxa), (coxa, femur), (femur, tibia)];
            for j in 0..3 {
                let (p, ch) = links[j];
                let joint = RevoluteJointBuilder::new(axes[j])
                    .local_anchor1(anchors[j])
                    .local_anchor2(Vector::ZERO)
                    .limits([limits[j][0] as f32, limits[j][1] as f32])
                    .contacts_enabled(false)
                    .build();
                let as_multibody = match params.formulation {
                    Formulation::Multibody => true,
                    Formulation::Split => j > 0,
                    Formulation::Impulse => false,
                };
                let slot = if as_multibody {
                    let h = multibody_joints.insert(p, ch, joint, true).ok_or_else(|| {
                        Error::InvalidParameter {
                            name: "formulation".to_string(),
                            message: "rapier refused a multibody joint".to_string(),
                        }
                    })?;
                    mb_init.push((h, ch, q[j]));
                    ArmatureSlot::Dof {
                        multibody: h,
                        dof: 0,
                    }
                } else {
                    impulse_joints.insert(p, ch, joint, true);
                    ArmatureSlot::Baked
                };
                joints.push(JointInfo {
                    parent: p,
                    child: ch,
                    axis: axes[j],
                });
                armature.push(slot);
            }
        }

        // Multibody coordinates: rapier starts every joint at 0; set them to the standing pose
        // and resolve each joint's DoF index.
        if !mb_init.is_empty() {
            // Group by multibody: apply the displacement vector of each.
            let mut done: Vec<RigidBodyHandle> = Vec::new();
            for &(h, _, _) in &mb_init {
                let Some((mb, _)) = multibody_joints.get_mut(h) else {
                    continue;
                };
                let root = mb.root().rigid_body_handle();
                if done.contains(&root) {
                    continue;
                }
                done.push(root);
                let mut disp = vec![0.0f32; mb.ndofs()];
                for &(_, child, q) in &mb_init {
                    if let Some(link) = mb.links().find(|l| l.rigid_body_handle() == child) {
                        disp[link.assembly_id()] = q as f32;
                    }
                }
                mb.apply_displacements(&disp);
                mb.forward_kinematics(&bodies, true);
                mb.update_rigid_bodies(&mut bodies, true);
            }
            // No default joint damping (rapier puts 0.1 N·m·s/rad on every angular DoF, the
            // floating root's included): the servo's kd is the only joint damping.
            for &(h, _, _) in &mb_init {
                if let Some((mb, _)) = multibody_joints.get_mut(h) {
                    mb.damping_mut().fill(0.0);
                }
            }
            for slot in armature.iter_mut() {
                if let ArmatureSlot::Dof { multibody, dof } = slot
                    && let Some((mb, link_id)) = multibody_joints.get(*multibody)
                    && let Some(link) = mb.link(link_id)
                {
                    *dof = link.assembly_id();
                }
            }
        }

        let joints: [JointInfo; 12] = joints.try_into().map_err(|_| Error::InvalidParameter {
            name: "joints".to_string(),
            message: "expected 12".to_string(),
        })?;
        let armature: [ArmatureSlot; 12] =
            armature.try_into().map_err(|_| Error::InvalidParameter {
                name: "joints".to_string(),
                message: "expected 12".to_string(),
            })?;
        let feet: [ColliderHandle; 4] = feet_h.try_into().map_err(|_| Error::InvalidParameter {
            name: "feet".to_string(),
            message: "expected 4".to_string(),
        })?;

        let total_mass = c.trunk.mass * params.mass_scale[0]
            + params.payload
            + (0..4)
                .map(|l| {
                    let ms = &params.mass_scale[1 + 3 * l..4 + 3 * l];
                    c.coxa.mass * ms[0] + c.femur.mass * ms[1] + c.tibia.mass * ms[2]
                })
                .sum::<f64>();
        let gravity = Vector::new(
            params.gravity[0] as f32,
            params.gravity[1] as f32,
            params.gravity[2] as f32,
        );
        // Legs whose servo damping rapier integrates implicitly: all three joints multibody DoFs.
        let implicit_legs = Leg::ALL.map(|leg| {
            let i = 3 * leg.index();
            params.servo_integration != ServoIntegration::Explicit
                && armature[i..i + 3]
                    .iter()
                    .all(|a| matches!(a, ArmatureSlot::Dof { .. }))
        });
        let mut world = RobotWorld {
            model: model.clone(),
            sixbar,
            servos: ServoBank::new(params.servo.clone(), &[0.0; 12])?
                .with_strength(&params.servo_strength)?,
            params,
            substeps,
            gravity,
            integration,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            // 14 colliders: the BVH's incremental re-optimization (run every step, since every
            // leaf moves) buys nothing at this size; the refit still runs.
            broad_phase: BroadPhaseBvh::with_optimization_strategy(
                rapier3d::geometry::BvhOptimizationStrategy::None,
            ),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints,
            multibody_joints,
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            trunk,
            ground,
            ground_collider,
            total_mass,
            joints,
            armature,
            implicit_legs,
            feet,
            anchors: [None; 4],
            hooks: FootHooks {
                feet,
                target: [Vector::ZERO; 4],
            },
            q: [0.0; 12],
            qd: [0.0; 12],
            servo_angle: [0.0; 12],
            servo_speed: [0.0; 12],
            servo_torque: [0.0; 12],
            joint_torque: [0.0; 12],
            external_torque: [0.0; 12],
            steps: 0,
        };
        world.read_joints();
        world.read_servos()?;
        let targets = world.servo_angle;
        world.servos.reset(&targets);
        Ok(world)
    }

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
        if tau.iter().any(|t| !t.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "external joint torques".to_string(),
                message: format!("must be finite, got {tau:?}"),
            });
        }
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

    /// The angular velocity of a body. rapier copies a multibody's generalized velocities into
    /// its links' rigid bodies one step late (measured: a link's `angvel()` at the start of step n
    /// is the multibody velocity after step n − 1), which as a one-step delay in the servo's
    /// damping made the servo loop unstable at 4 ms; multibody links are therefore read from the
    /// multibody itself (body Jacobian × generalized velocity).
    fn angvel(&self, h: RigidBodyHandle) -> Vector {
        self.body_velocity(h).1
    }

    /// The linear (of the centre of mass) and angular velocity of a body, world frame; see
    /// [`RobotWorld::angvel`] for why multibody links are read from the multibody.
    fn body_velocity(&self, h: RigidBodyHandle) -> (Vector, Vector) {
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

    fn read_joints(&mut self) {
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
    fn read_servos(&mut self) -> Result<[f64; 4]> {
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

    /// The anchored foot friction of [`WorldParams::foot_anchor`]: for each foot touching the
    /// ground after the last step, d is the tangential offset of the sphere's material point
    /// that touched down from the ground point where it did, and its friction constraint is
    /// asked for the tangential velocity −β·d/dt. A rolling sphere's material point stays at
    /// its ground point (to r·(θ − sin θ) ≈ r·θ³/6 after rolling θ), so rolling is left free;
    /// the offset is measured on positions because rapier's position correction moves bodies
    /// without leaving it in their velocities. A foot whose friction impulse reached μ times its
    /// normal impulse is sliding: its anchor moves with it.
    fn update_foot_anchors(&mut self, beta: f32) {
        let dt = self.params.dt as f32;
        let mu = self.params.friction as f32;
        let r = self.model.config.legs.foot_radius as f32;
        let tol = CONTACT_TOLERANCE as f32;
        let ground = *self.bodies[self.ground].position();
        for leg in 0..4 {
            let h = self.feet[leg];
            let mut normal_impulse = 0.0f32;
            let mut tangent_impulse = 0.0f32;
            let mut normal = Vector::ZERO;
            for pair in self.narrow_phase.contact_pairs_with(h) {
                for m in pair.manifolds() {
                    let n = if m.data.normal.z < 0.0 {
                        -m.data.normal
                    } else {
                        m.data.normal
                    };
                    for p in m.points.iter().filter(|p| p.dist <= tol) {
                        let ni = p.data.impulse.abs();
                        normal_impulse += ni;
                        tangent_impulse += p.data.tangent_impulse.norm();
                        normal += n * ni;
                    }
                }
            }
            self.hooks.target[leg] = Vector::ZERO;
            let Some(parent) = self.colliders[h].parent() else {
                continue;
            };
            if normal_impulse <= 0.0 || normal.length() <= 0.0 {
                self.anchors[leg] = None;
                continue;
            }
            let n = normal.normalize();
            let pc = self.colliders[h].translation() - n * r;
            let tibia = *self.bodies[parent].position();
            let fresh = || {
                (
                    tibia.inverse_transform_point(pc),
                    ground.inverse_transform_point(pc),
                )
            };
            if tangent_impulse >= 0.98 * mu * normal_impulse {
                self.anchors[leg] = Some(fresh());
                continue;
            }
            let (material, at) = *self.anchors[leg].get_or_insert_with(fresh);
            let mut d = tibia.transform_point(material) - ground.transform_point(at);
            d -= n * d.dot(n);
            self.hooks.target[leg] = -d * (beta / dt);
        }
    }

    /// Add a horizontal velocity kick (m/s, world frame) to the trunk: to the floating root's
    /// generalized velocity (a multibody) or the trunk body's velocity.
    pub fn apply_push(&mut self, dv: [f64; 2]) -> Result<()> {
        if dv.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "push".to_string(),
                message: format!("must be finite, got {dv:?}"),
            });
        }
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

    /// Which feet touch the ground, leg order: a contact point of the foot sphere within
    /// [`CONTACT_TOLERANCE`] of the ground, from the narrow phase of the last physics step.
    pub fn foot_contacts(&self) -> [bool; 4] {
        let tol = CONTACT_TOLERANCE as f32;
        self.feet.map(|h| {
            self.narrow_phase.contact_pairs_with(h).any(|pair| {
                pair.manifolds()
                    .iter()
                    .any(|m| m.points.iter().any(|p| p.dist <= tol))
            })
        })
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

    /// The ground's height (m) under the world point (x, y), for the current tilt.
    pub fn ground_height(&self, x: f64, y: f64) -> f64 {
        let tilt = matches!(self.params.ground, Ground::Tilt(_))
            .then(|| *self.bodies[self.ground].rotation());
        ground_height_at(&self.params.ground, tilt, x, y)
    }

    /// The ground collider's height (m) under (x, y), by a ray cast down from 10 m against
    /// the collider itself (a check of [`RobotWorld::ground_height`]); `None` if it misses.
    pub fn cast_ground_height(&self, x: f64, y: f64) -> Option<f64> {
        use rapier3d::parry::query::Ray;
        let c = &self.colliders[self.ground_collider];
        let top = 10.0_f32;
        let ray = Ray::new(Vector::new(x as f32, y as f32, top), -Vector::Z);
        let toi = c.shape().cast_ray(c.position(), &ray, 2.0 * top, true)?;
        Some(f64::from(top - toi))
    }

    /// The ground platform's rotation as a quaternion (w, x, y, z) (identity but for tilt).
    pub fn ground_quaternion(&self) -> [f64; 4] {
        let r = self.bodies[self.ground].rotation();
        [r.w, r.x, r.y, r.z].map(f64::from)
    }

    /// The robot's total mass (kg): every link as built (mass scales and payload included).
    pub fn total_mass(&self) -> f64 {
        self.total_mass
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
