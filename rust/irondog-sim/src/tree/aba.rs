//! The articulated-body algorithm: forward dynamics q̈ = M(q)⁻¹·(τ − C(q, v)·v − g(q)) in O(n),
//! with a floating trunk and the servo armature, its (femur, knee) block included exactly.
//!
//! Featherstone's ABA (RBDA §7.3, floating base §9.4), gravity as the trunk's fictitious
//! acceleration ([`crate::tree::rnea::gravity_acceleration`]). The armature's diagonal adds to
//! each joint's D. The tibia servo's off-diagonal term m = −side·J/r couples the knee with its
//! parent joint, the femur; eliminating the knee first (q̈_k = (u_k − U_kᵀ·a′_k − m·q̈_f)/D_k)
//! leaves, on the femur body, an extra force g·q̈_f with g = −X_kᵀ·U_k·m/D_k, and in the femur's
//! joint equation the extra terms gᵀ·a_f and (m·(u_k − U_kᵀ·c_k) − m²·q̈_f)/D_k. The femur then
//! takes the usual step with U_f = I_f·S_f + g, D_f = S_fᵀ·I_f·S_f + 2·S_fᵀ·g + J_f − m²/D_k and
//! u_f = τ_f − S_fᵀ·p_f − m·(u_k − U_kᵀ·c_k)/D_k; its articulated inertia I_f − U_f·U_fᵀ/D_f
//! stays symmetric. The velocity-product armature force is subtracted from τ, and the trunk's
//! generalized force enters as a spatial force on the trunk.

use super::armature::ArmatureTerms;
use super::kinematics::Kinematics;
use super::model::{BASE_DOFS, GenVec, NB, NJ, NQ, NV, TreeModel, body_joint};
use super::rnea::gravity_acceleration;
use super::spatial::{ArticulatedInertia, Force, Motion, Vec3};
use crate::error::{Error, Result};

/// Forward dynamics at the kinematic state `kin` under the generalized force `tau`.
pub fn forward_dynamics(
    model: &TreeModel,
    kin: &Kinematics,
    arm: &ArmatureTerms,
    tau: &GenVec,
) -> Result<GenVec> {
    let mut ia = [ArticulatedInertia::default(); NB];
    let mut pa = [Force::ZERO; NB];
    for b in 0..NB {
        let inertia = &model.inertia[b];
        let v = kin.vel[b];
        ia[b] = inertia.to_articulated();
        pa[b] = v.cross_force(&inertia.mul_motion(&v));
    }
    // The trunk's generalized force is a spatial force on it (resultant first in `tau`).
    pa[0] -= Force::new(
        Vec3::new(tau[3], tau[4], tau[5]),
        Vec3::new(tau[0], tau[1], tau[2]),
    );
    let mut u_col = [Force::ZERO; NB];
    let mut d = [0.0; NJ];
    let mut u = [0.0; NJ];
    // The knee's coupling passed to its femur: (g, m·(u_k − U_kᵀ·c_k)/D_k, m²/D_k).
    let mut coupling = [(Force::ZERO, 0.0, 0.0); NB];
    for b in (1..NB).rev() {
        let j = body_joint(b);
        let axis = model.joint_axis[j];
        let (g, e, mm) = coupling[b];
        let uc = Force::new(ia[b].a * axis, ia[b].b.tr_mul(&axis)) + g;
        let dj = axis.dot(&uc.n) + axis.dot(&g.n) + arm.diag[j] - mm;
        let uj = tau[BASE_DOFS + j] - arm.bias[j] - axis.dot(&pa[b].n) - e;
        u_col[b] = uc;
        d[j] = dj;
        u[j] = uj;
        let x = &kin.x_parent[b];
        let c = kin.bias_acc[b];
        let ia_b = ia[b].sub_rank_one(&uc, dj);
        let pa_b = pa[b] + ia_b.mul_motion(&c) + uc * (uj / dj);
        let p = model.parent[b];
        ia[p] += ia_b.to_parent(x);
        pa[p] += x.inv_apply_force(&pa_b);
        if j % 3 == 2 {
            let m = arm.femur_knee[j / 3];
            let gp = x.inv_apply_force(&uc) * (-m / dj);
            coupling[p] = (gp, m * (uj - c.dot(&uc)) / dj, m * m / dj);
        }
    }
    let chol = ia[0]
        .to_matrix()
        .cholesky()
        .ok_or_else(|| Error::Unstable {
            message: "the trunk's articulated inertia is not positive definite".to_string(),
        })?;
    let a0 = Motion::from_vector(&chol.solve(&(-pa[0].to_vector())));
    let mut acc = [Motion::ZERO; NB];
    acc[0] = a0;
    let mut qdd = [0.0; NV];
    for b in 1..NB {
        let j = body_joint(b);
        let a_pre = kin.x_parent[b].apply_motion(&acc[model.parent[b]]) + kin.bias_acc[b];
        let mut x = (u[j] - a_pre.dot(&u_col[b])) / d[j];
        if j % 3 == 2 {
            x -= arm.femur_knee[j / 3] * qdd[BASE_DOFS + j - 1] / d[j];
        }
        qdd[BASE_DOFS + j] = x;
        acc[b] = a_pre + Motion::new(model.joint_axis[j] * x, Vec3::zeros());
    }
    let a_true = a0 - gravity_acceleration(model, kin);
    qdd[..3].copy_from_slice(a_true.v.as_slice());
    qdd[3..6].copy_from_slice(a_true.w.as_slice());
    Ok(qdd)
}

/// Forward dynamics at (q, v) under `tau`, kinematics and armature terms included.
pub fn forward_dynamics_at(
    model: &TreeModel,
    q: &[f64; NQ],
    v: &GenVec,
    tau: &GenVec,
) -> Result<GenVec> {
    let kin = Kinematics::new(model, q, v);
    let arm = ArmatureTerms::new(model, q, v)?;
    forward_dynamics(model, &kin, &arm, tau)
}
