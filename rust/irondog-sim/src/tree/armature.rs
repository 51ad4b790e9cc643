//! The servo rotors' reflected inertia (armature) in the tree's joint space: J on the coxa and
//! femur diagonals, and the tibia servo's exact rank-one (femur, knee) block J·a·aᵀ with its
//! velocity-product term, by virtual work through the six-bar.
//!
//! # Derivation
//! The tree's tibia coordinate is the URDF knee angle k = q_tibia (tibia relative to femur),
//! not the tibia servo's angle. In the six-bar's left-leg convention (f = side·q_femur) every
//! pivot but the hip rides on the femur, so k = g(σ) with σ = s + f, s the servo shaft angle
//! relative to the coxa (`irondog_core::sixbar`). Hence s = g⁻¹(k) − f and
//! ```text
//! ṡ = q̇_knee / r − side·q̇_femur = aᵀ·q̇,   a = (−side, 1/r) on (femur, knee),
//! ```
//! with r = g'(σ) = ∂knee/∂servo (`SixBar::transmission_ratio`), a function of k alone.
//! By virtual work, a servo torque τ_s does work τ_s·δs = τ_s·aᵀ·δq: it is the generalized force
//! a·τ_s (τ_femur −= side·τ_s, τ_knee += τ_s/r), as in `RobotWorld`. The rotor's kinetic energy
//! ½·J·ṡ² (MuJoCo's armature convention: the spin relative to the housing, which the coxa
//! carries) is ½·q̇ᵀ·(J·a·aᵀ)·q̇: the exact block. `RobotWorld` can only hold a diagonal and uses
//! 1.707·diag(J, J/r²), which dominates it (`KNEE_BLOCK_SCALE`); here the block is exact. For the
//! coxa and femur servos ṡ = q̇ and J goes on the diagonal; the femur diagonal so carries 2·J.
//!
//! Because a depends on q (through r(k)), Lagrange's equations add a velocity-product force.
//! With T = ½·J·(aᵀq̇)², d/dt ∂T/∂q̇ − ∂T/∂q = J·a·s̈ + J·ṡ·(ȧ − ∂(aᵀq̇)/∂q), and both ȧ and
//! ∂(aᵀq̇)/∂q are (0, (1/r)'·k̇) on (femur, knee), so they cancel: the rotor's generalized force is
//! J·a·s̈ = J·a·aᵀ·q̈ + J·a·(1/r)'·k̇². The ratio and (1/r)'(k) come from the model's tabulated
//! six-bar ([`crate::actuation::KneeMap`]): (1/r)' is the exact derivative of the 1/r
//! interpolant. Outside the six-bar's knee range the ratio is that at the nearest end (as
//! `RobotWorld` reads it) and (1/r)' is 0.

use super::model::{BASE_DOFS, NJ, NQ, NV, TreeModel};
use crate::error::{Error, Result};

/// The armature's joint-space terms at one (q, v).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmatureTerms {
    /// Added to each joint's diagonal (kg·m²): coxa J, femur 2·J, knee J/r².
    pub diag: [f64; NJ],
    /// Per leg, the (femur, knee) off-diagonal J·a_femur·a_knee = −side·J/r (kg·m²).
    pub femur_knee: [f64; 4],
    /// The velocity-product force J·a·(1/r)'·k̇² on each joint (N·m).
    pub bias: [f64; NJ],
    /// Per leg, the transmission ratio r = ∂knee/∂servo.
    pub ratio: [f64; 4],
    /// Per leg, the six-bar's σ(k) (rad: the servo angle relative to the femur,
    /// [`KneePoint::sigma`]) at the knee clamped into its range; 0 in [`ArmatureTerms::NONE`],
    /// which evaluates nothing.
    ///
    /// [`KneePoint::sigma`]: crate::actuation::KneePoint::sigma
    pub sigma: [f64; 4],
}

impl ArmatureTerms {
    /// No armature.
    pub const NONE: ArmatureTerms = ArmatureTerms {
        diag: [0.0; NJ],
        femur_knee: [0.0; 4],
        bias: [0.0; NJ],
        ratio: [1.0; 4],
        sigma: [0.0; 4],
    };

    /// The terms of `model`'s armature at (q, v); [`ArmatureTerms::NONE`] if it has none. An
    /// `Unstable` error if a knee angle is not finite.
    pub fn new(model: &TreeModel, q: &[f64; NQ], v: &[f64; NV]) -> Result<ArmatureTerms> {
        let Some(j) = model.armature else {
            return Ok(ArmatureTerms::NONE);
        };
        let mut t = ArmatureTerms::NONE;
        for leg in 0..4 {
            let i = 3 * leg;
            let s = model.side[leg];
            let k = q[7 + i + 2];
            if !k.is_finite() {
                return Err(Error::Unstable {
                    message: format!("joint {} angle is {k}", i + 2),
                });
            }
            let [lo, hi] = model.knee_map.knee_range();
            let p = model.knee_map.eval(k.clamp(lo, hi));
            let r = p.ratio();
            let slope = if (lo..=hi).contains(&k) {
                p.inv_ratio_slope
            } else {
                0.0
            };
            let kd = v[BASE_DOFS + i + 2];
            t.ratio[leg] = r;
            t.sigma[leg] = p.sigma;
            t.diag[i] = j;
            t.diag[i + 1] = 2.0 * j;
            t.diag[i + 2] = j / (r * r);
            t.femur_knee[leg] = -s * j / r;
            let f = j * slope * kd * kd;
            t.bias[i + 1] = -s * f;
            t.bias[i + 2] = f / r;
        }
        Ok(t)
    }

    /// Add the terms to a joint-space matrix (joint `j` is DoF `BASE_DOFS + j`).
    pub fn add_to_matrix(&self, h: &mut [[f64; NV]; NV]) {
        for j in 0..NJ {
            h[BASE_DOFS + j][BASE_DOFS + j] += self.diag[j];
        }
        for (leg, m) in self.femur_knee.iter().enumerate() {
            let (f, k) = (BASE_DOFS + 3 * leg + 1, BASE_DOFS + 3 * leg + 2);
            h[f][k] += m;
            h[k][f] += m;
        }
    }

    /// The armature's generalized force J·a·aᵀ·q̈ + bias for joint accelerations `qdd`.
    pub fn force(&self, qdd: &[f64; NV]) -> [f64; NJ] {
        let mut out = self.bias;
        for j in 0..NJ {
            out[j] += self.diag[j] * qdd[BASE_DOFS + j];
        }
        for (leg, m) in self.femur_knee.iter().enumerate() {
            let (f, k) = (3 * leg + 1, 3 * leg + 2);
            out[f] += m * qdd[BASE_DOFS + k];
            out[k] += m * qdd[BASE_DOFS + f];
        }
        out
    }

    /// The rotors' kinetic energy ½·q̇ᵀ·(armature)·q̇ (J).
    pub fn kinetic_energy(&self, v: &[f64; NV]) -> f64 {
        let f = self.force(v);
        let own: f64 = (0..NJ)
            .map(|j| (f[j] - self.bias[j]) * v[BASE_DOFS + j])
            .sum();
        0.5 * own
    }
}
