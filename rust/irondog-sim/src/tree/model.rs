//! The kinematic tree of the robot, built from `irondog_core`'s [`RobotModel`]: 13 bodies (the
//! floating trunk, then per leg coxa, femur, tibia), 12 revolute joints, their frames, axes,
//! masses, centres of mass and inertias, the parent arrays and the branch-induced sparsity.
//!
//! # Layout
//! - Bodies: 0 is the trunk; joint `j` (`JOINT_NAMES` order) moves body `j + 1`, whose parent
//!   is the trunk for a coxa and body `j` otherwise.
//! - Configuration `q` ([`NQ`] = 19): trunk position in the world (m), trunk orientation as a
//!   unit quaternion (w, x, y, z) from trunk to world, then the 12 joint angles (rad).
//! - Velocity `v` ([`NV`] = 18): the trunk's body-frame spatial velocity, *linear first*: the
//!   velocity of the trunk origin in trunk coordinates (m/s), then the angular velocity in trunk
//!   coordinates (rad/s); then the 12 joint rates. This is Pinocchio's free-flyer convention.
//!   MuJoCo's free joint differs: its linear part is in world coordinates (qvel = (R·v_b, ω_b)).
//! - Generalized forces are the duals: force on the trunk in trunk coordinates (N), moment about
//!   the trunk origin (N·m), then the joint torques (N·m). Accelerations are d/dt of `v`.
//!
//! # Frames
//! The URDF's (`irondog_core::urdf`) and the rapier world's: at q = 0 every link frame is
//! parallel to the trunk's; the coxa frame sits at the hip, the femur frame at (0, side·L1, 0)
//! of the coxa, the tibia frame at (0, 0, −L2) of the femur; the axes, in the parent (= child)
//! frame, are coxa +x, femur (0, side, 0), tibia (0, −1, 0). A child's pose in its parent is
//! (Rot(axis, q), origin). Masses and inertias are the model's, scaled per link by
//! [`TreeParams::mass_scale`] (mass and inertia together), plus [`TreeParams::payload`] as a
//! point mass at the trunk origin, exactly as `RobotWorld` builds its bodies.
//!
//! # Sparsity
//! The DoF parent array λ ([`TreeModel::dof_parent`]) has the six trunk DoFs as a chain
//! (λ(i) = i − 1) and each joint DoF's parent is its body's parent joint, the last trunk DoF
//! for a coxa. H_ij ≠ 0 only if i is an ancestor of j or j of i; the LTDL factors keep that
//! pattern ([`crate::tree::ltdl`]).

use irondog_core::names::Leg;
use irondog_core::robot::RobotModel;
use irondog_core::sixbar::SixBar;
use std::sync::{Arc, Mutex};

use super::spatial::{Mat3, RigidInertia, Vec3};
use crate::actuation::KneeMap;
use crate::error::{Error, Result};
use crate::params::WorldParams;

/// Number of bodies: the trunk and 4 × (coxa, femur, tibia).
pub const NB: usize = 13;
/// Number of revolute joints.
pub const NJ: usize = 12;
/// Number of velocity DoFs: 6 (trunk) + 12.
pub const NV: usize = 18;
/// Number of configuration coordinates: 3 + 4 (quaternion) + 12.
pub const NQ: usize = 19;
/// The number of trunk velocity DoFs; joint `j` is velocity DoF `BASE_DOFS + j`.
pub const BASE_DOFS: usize = 6;

/// A generalized vector (velocity, acceleration or force) of the tree.
pub type GenVec = [f64; NV];
/// A joint-space matrix of the tree (row-major).
pub type GenMat = [[f64; NV]; NV];

/// What the tree is built with besides the robot model.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeParams {
    /// Mass (and inertia) scale of each link: `[trunk, FR coxa, FR femur, FR tibia, FL coxa,
    /// …, BL tibia]`, as [`WorldParams::mass_scale`]. Default all 1.
    pub mass_scale: [f64; NB],
    /// A point mass at the trunk origin (kg), as [`WorldParams::payload`]. Default 0.
    pub payload: f64,
    /// The servo rotor inertia J (kg·m²) reflected on each servo shaft, or `None` for none
    /// (the MuJoCo and Pinocchio comparisons). Default `None`; [`TreeParams::from_world`]
    /// takes the world's servo armature.
    pub armature: Option<f64>,
    /// Gravity (m/s², world frame). Default (0, 0, −9.81).
    pub gravity: [f64; 3],
}

impl Default for TreeParams {
    fn default() -> Self {
        TreeParams {
            mass_scale: [1.0; NB],
            payload: 0.0,
            armature: None,
            gravity: [0.0, 0.0, -9.81],
        }
    }
}

impl TreeParams {
    /// The same masses, payload, armature and gravity as a rapier world built with `p`.
    pub fn from_world(p: &WorldParams) -> TreeParams {
        TreeParams {
            mass_scale: p.mass_scale,
            payload: p.payload,
            armature: Some(p.servo.armature),
            gravity: p.gravity,
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |name: &str, message: String| {
            Err(Error::InvalidParameter {
                name: name.to_string(),
                message,
            })
        };
        if let Some(m) = self
            .mass_scale
            .iter()
            .find(|m| !(m.is_finite() && **m > 0.0))
        {
            return bad("mass_scale", format!("must be > 0, got {m}"));
        }
        if !(self.payload.is_finite() && self.payload >= 0.0) {
            return bad("payload", format!("must be >= 0, got {}", self.payload));
        }
        if let Some(j) = self.armature
            && !(j.is_finite() && j >= 0.0)
        {
            return bad("armature", format!("must be >= 0, got {j}"));
        }
        if self.gravity.iter().any(|g| !g.is_finite()) {
            return bad("gravity", format!("must be finite, got {:?}", self.gravity));
        }
        Ok(())
    }
}

/// The robot's kinematic tree with its constant data.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeModel {
    /// Parent body of each body (`parent[0]`, the trunk's, is 0 and unused).
    pub parent: [usize; NB],
    /// Each joint's child-frame origin in its parent frame (m).
    pub joint_origin: [Vec3; NJ],
    /// Each joint's unit axis, in the parent frame (equal in the child frame).
    pub joint_axis: [Vec3; NJ],
    /// Each body's spatial inertia about its own frame origin, in its frame.
    pub inertia: [RigidInertia; NB],
    /// The DoF parent array λ: `None` for the first trunk DoF.
    pub dof_parent: [Option<usize>; NV],
    /// Each leg's foot point (the foot sphere's centre) in its tibia frame (m).
    pub foot: Vec3,
    /// +1 for left legs, −1 for right legs, in `LEG_NAMES` order.
    pub side: [f64; 4],
    /// Gravity (m/s², world frame).
    pub gravity: Vec3,
    /// Servo rotor inertia J (kg·m²), if any (see [`crate::tree::armature`]).
    pub armature: Option<f64>,
    /// The six-bar (its closed forms: the range errors).
    pub sixbar: SixBar,
    /// The six-bar tabulated over the knee range, for the tibia servo's angle, ratio and the
    /// slope of 1/r in a step; one map per geometry, shared by every model of it
    /// ([`shared_knee_map`]).
    pub knee_map: Arc<KneeMap>,
    /// Total mass (kg).
    pub total_mass: f64,
}

/// How many six-bar geometries' knee maps [`shared_knee_map`] keeps.
const KNEE_MAPS: usize = 8;

/// The knee map of `sixbar`, built once per geometry and shared: an env rebuilds its model at
/// every reset, and a map costs ~700 six-bar evaluations and ~6–12 kB. The last
/// `KNEE_MAPS` geometries are kept; a map is a pure function of its six-bar, so a shared one
/// is bit-identical to a fresh one.
pub fn shared_knee_map(sixbar: &SixBar) -> Result<Arc<KneeMap>> {
    static MAPS: Mutex<Vec<(SixBar, Arc<KneeMap>)>> = Mutex::new(Vec::new());
    // A poisoned lock only means another thread panicked while holding it; the list is whole.
    let mut maps = MAPS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, m)) = maps.iter().find(|(s, _)| s == sixbar) {
        return Ok(Arc::clone(m));
    }
    let m = Arc::new(KneeMap::new(sixbar)?);
    if maps.len() == KNEE_MAPS {
        maps.remove(0);
    }
    maps.push((sixbar.clone(), Arc::clone(&m)));
    Ok(m)
}

/// The body moved by joint `j`.
pub const fn joint_body(j: usize) -> usize {
    j + 1
}

/// The joint that moves body `b` (b ≥ 1).
pub const fn body_joint(b: usize) -> usize {
    b - 1
}

fn diag(m: &nalgebra::Matrix3<f64>) -> Mat3 {
    Mat3::from_diagonal(&m.diagonal())
}

impl TreeModel {
    /// Build the tree of `model` with `params`.
    pub fn new(model: &RobotModel, params: &TreeParams) -> Result<TreeModel> {
        params.validate()?;
        let c = &model.config;
        let sixbar = SixBar::new(c)?;
        let knee_map = shared_knee_map(&sixbar)?;
        let mut parent = [0usize; NB];
        let mut joint_origin = [Vec3::zeros(); NJ];
        let mut joint_axis = [Vec3::zeros(); NJ];
        let mut inertia = [RigidInertia::default(); NB];
        let ms = &params.mass_scale;
        // The trunk: centre of mass at its origin; the payload adds mass only (a point mass at
        // the origin has no rotational inertia there), as in `RobotWorld`.
        inertia[0] = RigidInertia::from_com(
            c.trunk.mass * ms[0] + params.payload,
            &Vec3::zeros(),
            &(diag(&model.trunk_inertia()) * ms[0]),
        );
        let (l1, l2, l3) = (c.legs.coxa_offset, c.femur.length, c.tibia.length);
        let mut side = [0.0; 4];
        for leg in Leg::ALL {
            let s = leg.side();
            side[leg.index()] = s;
            let j0 = 3 * leg.index();
            let b0 = joint_body(j0);
            parent[b0] = 0;
            parent[b0 + 1] = b0;
            parent[b0 + 2] = b0 + 1;
            joint_origin[j0] = model.hip(leg);
            joint_origin[j0 + 1] = Vec3::new(0.0, s * l1, 0.0);
            joint_origin[j0 + 2] = Vec3::new(0.0, 0.0, -l2);
            joint_axis[j0] = Vec3::x();
            joint_axis[j0 + 1] = Vec3::new(0.0, s, 0.0);
            joint_axis[j0 + 2] = Vec3::new(0.0, -1.0, 0.0);
            let coxa_com = model.coxa_com_local();
            inertia[b0] = RigidInertia::from_com(
                c.coxa.mass * ms[b0],
                &Vec3::new(coxa_com.x, s * coxa_com.y, coxa_com.z),
                &(diag(&model.coxa_inertia()) * ms[b0]),
            );
            inertia[b0 + 1] = RigidInertia::from_com(
                c.femur.mass * ms[b0 + 1],
                &Vec3::new(0.0, 0.0, -l2 / 2.0),
                &(diag(&model.femur_inertia()) * ms[b0 + 1]),
            );
            inertia[b0 + 2] = RigidInertia::from_com(
                c.tibia.mass * ms[b0 + 2],
                &Vec3::new(0.0, 0.0, -l3 / 2.0),
                &(diag(&model.tibia_inertia()) * ms[b0 + 2]),
            );
        }
        let mut dof_parent = [None; NV];
        for (i, p) in dof_parent.iter_mut().enumerate().take(BASE_DOFS).skip(1) {
            *p = Some(i - 1);
        }
        for j in 0..NJ {
            let pb = parent[joint_body(j)];
            dof_parent[BASE_DOFS + j] = Some(if pb == 0 {
                BASE_DOFS - 1
            } else {
                BASE_DOFS + body_joint(pb)
            });
        }
        let total_mass = inertia.iter().map(|i| i.mass).sum();
        Ok(TreeModel {
            parent,
            joint_origin,
            joint_axis,
            inertia,
            dof_parent,
            foot: Vec3::new(0.0, 0.0, -l3),
            side,
            gravity: Vec3::from(params.gravity),
            armature: params.armature,
            sixbar,
            knee_map,
            total_mass,
        })
    }

    /// Whether DoF `a` is DoF `b` or one of its ancestors.
    pub fn supports(&self, a: usize, b: usize) -> bool {
        let mut k = Some(b);
        while let Some(i) = k {
            if i == a {
                return true;
            }
            k = self.dof_parent[i];
        }
        false
    }

    /// The structural nonzeros of the mass matrix: (i, j) with i an ancestor of j or j of i.
    pub fn sparsity(&self) -> [[bool; NV]; NV] {
        let mut s = [[false; NV]; NV];
        for (i, row) in s.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = self.supports(i, j) || self.supports(j, i);
            }
        }
        s
    }

    /// The standing configuration of Table 5 with the trunk at `height` (m), level.
    pub fn standing_q(&self, model: &RobotModel, height: f64) -> [f64; NQ] {
        let mut q = [0.0; NQ];
        q[2] = height;
        q[3] = 1.0;
        for leg in Leg::ALL {
            let s = model.standing_q(leg);
            q[7 + 3 * leg.index()..10 + 3 * leg.index()].copy_from_slice(&s);
        }
        q
    }
}
