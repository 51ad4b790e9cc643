//! The recursive Newton–Euler algorithm: inverse dynamics τ = M(q)·q̈ + C(q, v)·v + g(q), and
//! the bias forces C(q, v)·v + g(q) (q̈ = 0), with the servo armature's terms.
//!
//! Gravity enters as a fictitious upward acceleration of the trunk (Featherstone): the trunk's
//! acceleration is q̈_trunk − (0; Rᵀ·g), so every body feels −g without a per-body force. The
//! trunk's generalized force is the spatial force on it in trunk coordinates, resultant first,
//! as [`crate::tree::model`] lays out `v`.

use super::armature::ArmatureTerms;
use super::kinematics::Kinematics;
use super::model::{BASE_DOFS, GenVec, NB, NQ, NV, TreeModel, body_joint};
use super::spatial::{Force, Motion, Vec3};
use crate::error::Result;

/// The trunk's fictitious acceleration (0; −Rᵀ·g) that stands for gravity, in trunk coordinates.
pub fn gravity_acceleration(model: &TreeModel, kin: &Kinematics) -> Motion {
    Motion::new(Vec3::zeros(), -kin.rot[0].tr_mul(&model.gravity))
}

/// Inverse dynamics at the kinematic state `kin`: the generalized force that gives the
/// acceleration `qdd`.
pub fn inverse_dynamics(
    model: &TreeModel,
    kin: &Kinematics,
    arm: &ArmatureTerms,
    qdd: &GenVec,
) -> GenVec {
    let mut acc = [Motion::ZERO; NB];
    let mut force = [Force::ZERO; NB];
    acc[0] = Motion::new(
        Vec3::new(qdd[3], qdd[4], qdd[5]),
        Vec3::new(qdd[0], qdd[1], qdd[2]),
    ) + gravity_acceleration(model, kin);
    for b in 0..NB {
        if b > 0 {
            let j = body_joint(b);
            let sa = Motion::new(model.joint_axis[j] * qdd[BASE_DOFS + j], Vec3::zeros());
            acc[b] = kin.x_parent[b].apply_motion(&acc[model.parent[b]]) + sa + kin.bias_acc[b];
        }
        let inertia = &model.inertia[b];
        let v = kin.vel[b];
        force[b] = inertia.mul_motion(&acc[b]) + v.cross_force(&inertia.mul_motion(&v));
    }
    let mut tau = [0.0; NV];
    for b in (1..NB).rev() {
        let j = body_joint(b);
        tau[BASE_DOFS + j] = model.joint_axis[j].dot(&force[b].n);
        let up = kin.x_parent[b].inv_apply_force(&force[b]);
        force[model.parent[b]] += up;
    }
    let f0 = force[0];
    tau[..3].copy_from_slice(f0.f.as_slice());
    tau[3..6].copy_from_slice(f0.n.as_slice());
    let rotor = arm.force(qdd);
    for (t, r) in tau[BASE_DOFS..].iter_mut().zip(rotor) {
        *t += r;
    }
    tau
}

/// The bias forces C(q, v)·v + g(q) at `kin`: inverse dynamics at zero acceleration.
pub fn bias_forces(model: &TreeModel, kin: &Kinematics, arm: &ArmatureTerms) -> GenVec {
    inverse_dynamics(model, kin, arm, &[0.0; NV])
}

/// Inverse dynamics at (q, v, q̈), kinematics and armature terms included.
pub fn inverse_dynamics_at(
    model: &TreeModel,
    q: &[f64; NQ],
    v: &GenVec,
    qdd: &GenVec,
) -> Result<GenVec> {
    let kin = Kinematics::new(model, q, v);
    let arm = ArmatureTerms::new(model, q, v)?;
    Ok(inverse_dynamics(model, &kin, &arm, qdd))
}
