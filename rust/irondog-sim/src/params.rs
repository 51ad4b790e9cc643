//! The world's parameters, engine-neutral: [`WorldParams`] (with its checks and the number of
//! physics steps per control step), the [`Ground`], the joint [`Formulation`] and the
//! [`ServoIntegration`] choices, and the constants of contact, the anchored foot friction and
//! the stability check.
//!
//! Link mass scales (inertias scale with them), a trunk payload (a point mass at the trunk
//! centre) and per-servo stall-torque scales are [`WorldParams`] fields, fixed when a world is
//! built. Some fields only mean something to the rapier engine ([`crate::rapier`]); their docs
//! say so. Before and after every physics step an engine checks the trunk state (finite,
//! |v| < [`MAX_SPEED`], |ω| < [`MAX_SPIN`]) and reports a bad one as [`Error::Unstable`].

use std::sync::Arc;

use irondog_core::RobotModel;
use irondog_core::config::EngineKind;
use irondog_core::task::TerrainConfig;

use crate::error::{Error, Result};
use crate::servo::ServoParams;
use crate::terrain::Heightfield;
use crate::tree::PdIntegration;

/// The default gain β of the anchored foot friction ([`WorldParams::foot_anchor`]): the share
/// of a stance foot's offset from its anchor that its friction constraint is asked to undo per
/// physics step. Measured with the body-pose scenario (`python -m irondog.scenarios body_pose`):
/// without anchors the feet creep and slide 2.2–3.2 mm in the z and pitch cases; with β = 0.2
/// or 0.5 every foot stays within 1.28 / 1.20 mm, what MuJoCo gives the same robot and commands
/// (`python train/mujoco_reference.py --body-pose`: 1.20 mm).
pub const FOOT_ANCHOR_GAIN: f64 = 0.5;

/// A foot touches the ground when a contact point of its sphere is closer than this (m).
pub const CONTACT_TOLERANCE: f64 = 1.0e-3;

/// The trunk speed (m/s) beyond which the state counts as exploded.
pub const MAX_SPEED: f32 = 50.0;
/// The trunk angular speed (rad/s) beyond which the state counts as exploded.
pub const MAX_SPIN: f32 = 500.0;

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
    /// [`crate::terrain::tilt_at`], set every physics step.
    Tilt(TerrainConfig),
}

/// How the legs are jointed to the trunk (rapier only; see [`crate::rapier`] for the
/// measurements behind the default).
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
    /// The joint formulation (rapier only).
    pub formulation: Formulation,
    /// rapier `num_solver_iterations` (rapier only).
    pub solver_iterations: usize,
    /// rapier `num_internal_pgs_iterations` (rapier only).
    pub pgs_iterations: usize,
    /// rapier `length_unit` (m, rapier only): scales the allowed penetration (0.005·unit) and
    /// the contact prediction distance (0.02·unit). Default 0.1 for this 30 cm robot.
    pub length_unit: f64,
    /// Run friction in the position-bias pass too (stops stance feet creeping; rapier only).
    pub friction_in_bias_pass: bool,
    /// `static_contact_softness` natural frequency (Hz) and damping ratio; `None` keeps
    /// rapier's (rapier only).
    pub static_contact_softness: Option<(f64, f64)>,
    /// Foot, link and ground friction coefficient (averaged per pair). Default 1.0.
    pub friction: f64,
    /// The servos.
    pub servo: ServoParams,
    /// Fix the trunk in space at its spawn pose (both engines; legs-in-the-air tests): the legs
    /// move, the feet and leg links meet the ground, pushes do nothing. The trunk's box does
    /// not meet the ground: rapier ignores a fixed body against it, and the tree engine fails a
    /// step in which the ground would push on it. Default false.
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
    /// Anchored foot friction (both engines; the tree's in `tree::contact`): `Some(β)` gives
    /// each touching foot an anchor on the ground and asks the friction constraint for the
    /// tangential velocity −β·d/dt that brings the foot's contact point back over it (d its
    /// offset from the anchor), so that friction's velocity errors do not add up into creep; a
    /// foot whose friction is at the Coulomb limit slides and its anchor follows it. `None`:
    /// friction alone (no anchor).
    pub foot_anchor: Option<f64>,
    /// The engine that builds and steps the world. Default: the config's `physics.engine`.
    pub engine: EngineKind,
    /// How the tree engine integrates the servos' PD (`physics.tree.implicit_pd`); the rapier
    /// engine's is [`WorldParams::servo_integration`]. Default: implicit.
    pub tree_pd: PdIntegration,
}

/// How the servo law τ = kp·e − kd·ṡ is integrated over a physics step (see [`crate::rapier`]).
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
