//! The composite-rigid-body algorithm: the joint-space mass matrix M(q) (18×18, symmetric,
//! positive definite), the servo armature's block included.
//!
//! Rows and columns follow [`crate::tree::model`]'s `v`: the trunk's linear then angular DoFs
//! (body frame), then the 12 joints. Only the branch-induced nonzeros are computed (an entry
//! (i, j) with neither DoF an ancestor of the other is exactly 0).

use super::armature::ArmatureTerms;
use super::kinematics::Kinematics;
use super::model::{BASE_DOFS, GenMat, NB, NQ, NV, TreeModel, body_joint};
use super::spatial::{Motion, Vec3};
use crate::error::Result;

/// The mass matrix at the kinematic state `kin` (only its transforms are read).
pub fn mass_matrix(model: &TreeModel, kin: &Kinematics, arm: &ArmatureTerms) -> GenMat {
    let mut h = [[0.0; NV]; NV];
    mass_matrix_into(model, kin, arm, &mut h);
    h
}

/// [`mass_matrix`] into `h` (every entry written).
pub fn mass_matrix_into(model: &TreeModel, kin: &Kinematics, arm: &ArmatureTerms, h: &mut GenMat) {
    *h = [[0.0; NV]; NV];
    mass_matrix_pattern_into(model, kin, arm, h);
}

/// [`mass_matrix_into`] without clearing `h`: only the entries of M's branch-induced pattern
/// are written (each DoF with itself and its ancestors, in both triangles); the others, zero in
/// M, are left as they are. [`Ltdl`](super::ltdl::Ltdl) reads only that pattern.
pub fn mass_matrix_pattern_into(
    model: &TreeModel,
    kin: &Kinematics,
    arm: &ArmatureTerms,
    h: &mut GenMat,
) {
    let mut ic = model.inertia;
    for b in (1..NB).rev() {
        let up = ic[b].to_parent(&kin.x_parent[b]);
        ic[model.parent[b]] += up;
    }
    for b in 1..NB {
        let j = body_joint(b);
        let i = BASE_DOFS + j;
        let mut f = ic[b].mul_motion(&Motion::new(model.joint_axis[j], Vec3::zeros()));
        h[i][i] = model.joint_axis[j].dot(&f.n);
        let mut k = b;
        while model.parent[k] != 0 {
            f = kin.x_parent[k].inv_apply_force(&f);
            k = model.parent[k];
            let jk = body_joint(k);
            let m = model.joint_axis[jk].dot(&f.n);
            h[i][BASE_DOFS + jk] = m;
            h[BASE_DOFS + jk][i] = m;
        }
        f = kin.x_parent[k].inv_apply_force(&f);
        for d in 0..3 {
            h[i][d] = f.f[d];
            h[d][i] = f.f[d];
            h[i][3 + d] = f.n[d];
            h[3 + d][i] = f.n[d];
        }
    }
    for d in 0..6 {
        let mut s = Motion::ZERO;
        if d < 3 {
            s.v[d] = 1.0;
        } else {
            s.w[d - 3] = 1.0;
        }
        let f = ic[0].mul_motion(&s);
        // The lower triangle, mirrored so that the block is exactly symmetric.
        for e in d..6 {
            let x = if e < 3 { f.f[e] } else { f.n[e - 3] };
            h[e][d] = x;
            h[d][e] = x;
        }
    }
    arm.add_to_matrix(h);
}

/// The mass matrix at configuration `q`, armature included if the model has one.
pub fn mass_matrix_at(model: &TreeModel, q: &[f64; NQ]) -> Result<GenMat> {
    let v = [0.0; NV];
    let kin = Kinematics::new(model, q, &v);
    let arm = ArmatureTerms::new(model, q, &v)?;
    Ok(mass_matrix(model, &kin, &arm))
}
