//! Forward kinematics of the tree: each body's transform from its parent, world pose, spatial
//! velocity and velocity-product acceleration; foot points and velocities; the spatial momentum
//! and kinetic energy; the configuration rate q̇(q, v) of the quaternion base.
//!
//! Body quantities are in the body's own coordinates about its origin (see
//! [`crate::tree::spatial`]); world poses are (R, p) with R body-to-world. The trunk's spatial
//! velocity is read from `v` as [`crate::tree::model`] lays it out (linear first).

use super::model::{BASE_DOFS, NB, NJ, NQ, NV, TreeModel, body_joint};
use super::spatial::{Force, Mat3, Motion, RigidInertia, Transform, Vec3, rotation};

/// The kinematic state of every body at one (q, v).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// Transform from each body's parent to the body (`x_parent[0]`: world to trunk).
    pub x_parent: [Transform; NB],
    /// Each body's rotation, body to world.
    pub rot: [Mat3; NB],
    /// Each body's origin in the world (m).
    pub pos: [Vec3; NB],
    /// Each body's spatial velocity, in its coordinates.
    pub vel: [Motion; NB],
    /// Each body's velocity-product acceleration c = v × S·q̇ (zero for the trunk).
    pub bias_acc: [Motion; NB],
    /// The joint rates q̇ (rad/s).
    pub qd: [f64; NJ],
}

/// The trunk's rotation (trunk to world) from the unit quaternion (w, x, y, z) in `q[3..7]`,
/// normalised first.
pub fn trunk_rotation(q: &[f64; NQ]) -> Mat3 {
    let n = (q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]).sqrt();
    let (w, x, y, z) = (q[3] / n, q[4] / n, q[5] / n, q[6] / n);
    Mat3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// The trunk's spatial velocity (ω; v) from the generalized velocity (linear first).
pub fn trunk_velocity(v: &[f64; NV]) -> Motion {
    Motion::new(Vec3::new(v[3], v[4], v[5]), Vec3::new(v[0], v[1], v[2]))
}

/// The configuration rate q̇ for velocity `v`: ṗ = R·v_b (world), the quaternion rate
/// ½·quat ⊗ (0, ω_b), and the joint rates.
pub fn config_rate(q: &[f64; NQ], v: &[f64; NV]) -> [f64; NQ] {
    let r = trunk_rotation(q);
    let pd = r * Vec3::new(v[0], v[1], v[2]);
    let (w, x, y, z) = (q[3], q[4], q[5], q[6]);
    let (a, b, c) = (v[3], v[4], v[5]);
    let mut out = [0.0; NQ];
    out[0] = pd.x;
    out[1] = pd.y;
    out[2] = pd.z;
    out[3] = 0.5 * (-x * a - y * b - z * c);
    out[4] = 0.5 * (w * a + y * c - z * b);
    out[5] = 0.5 * (w * b + z * a - x * c);
    out[6] = 0.5 * (w * c + x * b - y * a);
    out[7..].copy_from_slice(&v[BASE_DOFS..]);
    out
}

/// Renormalise the trunk quaternion of `q` in place.
pub fn normalize_quaternion(q: &mut [f64; NQ]) {
    let n = (q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]).sqrt();
    for x in &mut q[3..7] {
        *x /= n;
    }
}

impl Kinematics {
    /// Forward kinematics at configuration `q` and velocity `v`.
    pub fn new(model: &TreeModel, q: &[f64; NQ], v: &[f64; NV]) -> Kinematics {
        let mut k = Kinematics {
            x_parent: [Transform::IDENTITY; NB],
            rot: [Mat3::identity(); NB],
            pos: [Vec3::zeros(); NB],
            vel: [Motion::ZERO; NB],
            bias_acc: [Motion::ZERO; NB],
            qd: [0.0; NJ],
        };
        k.update(model, q, v);
        k
    }

    /// Overwrite every field with the kinematics at `q` and `v`, as [`Kinematics::new`] would
    /// (in place: no 4 kB copy per refresh).
    pub fn update(&mut self, model: &TreeModel, q: &[f64; NQ], v: &[f64; NV]) {
        let k = self;
        let r0 = trunk_rotation(q);
        let p0 = Vec3::new(q[0], q[1], q[2]);
        k.x_parent[0] = Transform::from_pose(&r0, &p0);
        k.rot[0] = r0;
        k.pos[0] = p0;
        k.vel[0] = trunk_velocity(v);
        k.bias_acc[0] = Motion::ZERO;
        k.qd.copy_from_slice(&v[BASE_DOFS..]);
        for b in 1..NB {
            let j = body_joint(b);
            let p = model.parent[b];
            let axis = model.joint_axis[j];
            let rj = rotation(&axis, q[7 + j]);
            let origin = model.joint_origin[j];
            let x = Transform::from_pose(&rj, &origin);
            k.x_parent[b] = x;
            k.rot[b] = k.rot[p] * rj;
            k.pos[b] = k.pos[p] + k.rot[p] * origin;
            let vj = Motion::new(axis * k.qd[j], Vec3::zeros());
            let vb = x.apply_motion(&k.vel[p]) + vj;
            k.vel[b] = vb;
            k.bias_acc[b] = vb.cross_motion(&vj);
        }
    }

    /// Each leg's foot point (the foot sphere's centre) in the world (m), `LEG_NAMES` order.
    pub fn foot_positions(&self, model: &TreeModel) -> [Vec3; 4] {
        std::array::from_fn(|l| {
            let b = 3 * (l + 1);
            self.pos[b] + self.rot[b] * model.foot
        })
    }

    /// Each foot point's velocity in the world (m/s), `LEG_NAMES` order.
    pub fn foot_velocities(&self, model: &TreeModel) -> [Vec3; 4] {
        std::array::from_fn(|l| {
            let b = 3 * (l + 1);
            let v = self.vel[b];
            self.rot[b] * (v.v + v.w.cross(&model.foot))
        })
    }

    /// A force on body `b` (in its coordinates) expressed in world coordinates about the world
    /// origin.
    pub fn force_to_world(&self, b: usize, f: &Force) -> Force {
        let fw = self.rot[b] * f.f;
        Force::new(self.rot[b] * f.n + self.pos[b].cross(&fw), fw)
    }

    /// The tree's spatial momentum (angular about the world origin; linear), in the world.
    pub fn momentum(&self, model: &TreeModel) -> Force {
        let mut h = Force::ZERO;
        for b in 0..NB {
            h += self.force_to_world(b, &model.inertia[b].mul_motion(&self.vel[b]));
        }
        h
    }

    /// The rigid bodies' kinetic energy (J), without the servo rotors.
    pub fn kinetic_energy(&self, model: &TreeModel) -> f64 {
        (0..NB)
            .map(|b| model.inertia[b].kinetic_energy(&self.vel[b]))
            .sum()
    }

    /// The potential energy in gravity (J): −Σ m·g·c over the bodies.
    pub fn potential_energy(&self, model: &TreeModel) -> f64 {
        (0..NB)
            .map(|b| {
                let RigidInertia { mass, h, .. } = model.inertia[b];
                let c = self.pos[b] * mass + self.rot[b] * h;
                -model.gravity.dot(&c)
            })
            .sum()
    }
}
