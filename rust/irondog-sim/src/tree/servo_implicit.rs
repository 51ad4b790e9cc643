//! The twelve servos in the tree stepper: the servo law of [`crate::servo`] (PD on the shaft,
//! torque–speed bounds, latency, deadband, strength) through the six-bar by virtual work, with
//! the PD integrated either explicitly or implicitly (as MuJoCo's `implicitfast`) while a servo
//! is not saturated.
//!
//! # Servo coordinates
//! Servo `i` (`JOINT_NAMES` order) has a shaft angle θ and a Jacobian aᵢ with θ̇ = aᵢᵀ·v: the
//! unit vector of its joint for a coxa or femur servo, and for the tibia servo
//! a = (−side, 1/r) on (femur, knee), r = ∂knee/∂servo, θ = `SixBar::servo_from_knee(side·q_femur,
//! knee)` ([`crate::tree::armature`], `RobotWorld::read_servos`), both read from the model's
//! tabulated six-bar ([`crate::actuation::KneeMap`], within 1e-12 of the closed forms). A shaft
//! torque τ is the generalized force a·τ (τ_femur −= side·τ, τ_knee += τ/r).
//!
//! # Explicit law
//! τ = clamp(kp·e − kd·θ̇, bounds(θ̇)) at the start-of-step state, e = θ* − θ shrunk by the
//! deadband ([`ServoBank::torque`]). Semi-implicit Euler then limits dt: kd·dt/J_eff < 2 and
//! ω_n·dt < 2.
//!
//! # Implicit PD (unsaturated servos)
//! The stepper solves M·(v⁺ − v) = dt·(f + Σ aᵢ·τᵢ⁺) + Jᵀ·λ and moves θ⁺ = θ + dt·θ̇⁺. Take the
//! damping at the end-of-step speed and the spring at the step's midpoint, with aᵢ frozen at the
//! start: θ̇⁺ = aᵀ·v⁺ and e(θ + ½·dt·θ̇⁺) = e − ½·κ·dt·θ̇⁺, where κ = de/d(−θ) is 1 outside the
//! deadband and 0 inside it. With k = κ·kp and c = kd + ½·k·dt:
//! ```text
//! τ⁺ = kp·e − kd·θ̇⁺ − ½·k·dt·θ̇⁺ = kp·e − c·aᵀ·(v + dt·v̇),   v̇ = (v⁺ − v)/dt
//! (M + Σ c·dt·a·aᵀ)·v̇ = f + Σ a·(kp·e − c·θ̇) + Jᵀ·λ/dt
//! ```
//! So [`TreeServos::load`] adds c·dt·a·aᵀ to the mass matrix (a diagonal entry for a coxa or
//! femur servo, the (femur, knee) block for a tibia servo: inside the tree's sparsity, no
//! fill-in) and the generalized force a·(kp·e − c·θ̇) to the right-hand side, both from the
//! current position error and speed. The contact solve uses the same modified matrix, so the
//! impulses see the servo's implicit stiffness.
//!
//! For one joint of inertia I, with h = ω·dt (ω² = kp/I) and no damping, a step maps (θ, θ̇) by
//! a matrix of determinant 1/(1 + h²/2) and trace (2 − h²/2)/(1 + h²/2): stable for every dt,
//! with an error O(dt). Taking the spring at the end of the step instead (backward Euler, the
//! damping kd + k·dt) is as stable but damps twice as much (determinant 1/(1 + h²)); at 10 ms,
//! kp·dt = 1 N·m·s/rad tripled the servo's damping and the seeded mean 5 s trot distance moved
//! −6.2% from its 1 ms value, against −3.4% with the midpoint spring (32 seeded episodes,
//! `tests/tree_env.rs`).
//!
//! A servo is integrated implicitly when its start-of-step torque kp·e − kd·θ̇ lies within its
//! torque–speed bounds ([`ServoBank::torque_split`]); otherwise it applies the explicit clamped
//! torque (the bound) and adds nothing to the matrix.
//!
//! # Saturation within the step
//! The torque an implicit servo applies over the step, τ⁺ = τ₀ − c·aᵀ·v⁺, is known only after
//! the solve, and can leave the bounds its start-of-step torque was within (a hard command
//! drives τ⁺ past stall). So after each solve the stepper asks [`TreeServos::force_saturated`]
//! which implicit servos' τ⁺ left their bounds (at the start-of-step speed, strength applied);
//! those are made explicit at the bound they crossed, the pre-step state is put back and the
//! step is solved again. The forced set only grows within a step, so at most twelve re-solves
//! end with every servo within its bounds; it is cleared at the next step
//! ([`TreeServos::clear_forced`]).

use super::armature::ArmatureTerms;
use super::model::{BASE_DOFS, GenMat, GenVec, NJ, NQ, TreeModel};
use crate::error::{Error, Result};
use crate::servo::{ServoBank, ServoParams};

/// How the servos' PD law is integrated over a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PdIntegration {
    /// The clamped torque at the start-of-step state, held over the step.
    Explicit,
    /// The PD implicit while a servo is not saturated (see the module doc).
    Implicit,
}

/// The servo shaft angles, speeds and each leg's transmission ratio at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoState {
    /// Shaft angles θ (rad), `JOINT_NAMES` order.
    pub angle: [f64; NJ],
    /// Shaft speeds θ̇ = aᵀ·v (rad/s).
    pub speed: [f64; NJ],
    /// Per leg, r = ∂knee/∂servo.
    pub ratio: [f64; 4],
}

/// The servo state at (q, v). `known`, the armature terms at the same q, gives each leg's r
/// and σ(k); otherwise they are read from the model's knee map. The knee is clamped into the
/// six-bar's range, as `RobotWorld` reads it. An `Unstable` error if a leg angle is not
/// finite.
pub fn servo_state(
    model: &TreeModel,
    q: &[f64; NQ],
    v: &GenVec,
    known: Option<&ArmatureTerms>,
) -> Result<ServoState> {
    let [lo, hi] = model.knee_map.knee_range();
    let mut out = ServoState {
        angle: [0.0; NJ],
        speed: [0.0; NJ],
        ratio: [1.0; 4],
    };
    for leg in 0..4 {
        let i = 3 * leg;
        let s = model.side[leg];
        let (qf, k) = (q[7 + i + 1], q[7 + i + 2]);
        if !(qf.is_finite() && k.is_finite()) {
            return Err(Error::Unstable {
                message: format!("leg {leg}'s femur or knee angle is not finite ({qf}, {k})"),
            });
        }
        let (sigma, r) = match known {
            Some(arm) => (arm.sigma[leg], arm.ratio[leg]),
            None => {
                let p = model.knee_map.eval(k.clamp(lo, hi));
                (p.sigma, p.ratio())
            }
        };
        let servo = sigma - s * qf;
        let w = &v[BASE_DOFS + i..BASE_DOFS + i + 3];
        out.angle[i] = q[7 + i];
        out.angle[i + 1] = qf;
        out.angle[i + 2] = servo;
        out.speed[i] = w[0];
        out.speed[i + 1] = w[1];
        out.speed[i + 2] = w[2] / r - s * w[1];
        out.ratio[leg] = r;
    }
    Ok(out)
}

/// The servo targets (rad) that hold the joint angles `joints` (`JOINT_NAMES` order): the
/// coxa and femur angles themselves, and the tibia servo's angle for each knee, from the same
/// knee map as the readings. A knee outside the six-bar's range (its 1e-9 rad slack included)
/// or a non-finite angle is the six-bar's range error.
pub fn targets_for_joints(model: &TreeModel, joints: &[f64; NJ]) -> Result<[f64; NJ]> {
    let [lo, hi] = model.knee_map.knee_range();
    let mut t = *joints;
    for leg in 0..4 {
        let i = 3 * leg;
        let (f, k) = (model.side[leg] * joints[i + 1], joints[i + 2]);
        t[i + 2] = if f.is_finite() && (lo - KNEE_SLACK..=hi + KNEE_SLACK).contains(&k) {
            model.knee_map.servo_from_knee(f, k)
        } else {
            // Outside the range: the six-bar's own error, which names the knee and the range.
            model.sixbar.servo_from_knee(f, k)?
        };
    }
    Ok(t)
}

/// The slack (rad) `SixBar::servo_from_knee` allows beyond the knee range.
const KNEE_SLACK: f64 = 1e-9;

/// The twelve servos of the tree: their law and latency line ([`ServoBank`]), the
/// integration, and the terms of the last step.
#[derive(Debug, Clone)]
pub struct TreeServos {
    bank: ServoBank,
    integration: PdIntegration,
    state: ServoState,
    side: [f64; 4],
    /// Per servo, the torque's constant part τ₀ (N·m): the applied torque is τ₀ − c·aᵀ·v⁺
    /// (τ₀ = kp·e if implicit, the clamped torque if explicit).
    tau0: [f64; NJ],
    /// Per servo, its generalized force's magnitude in the right-hand side, τ₀ − c·θ̇ (N·m).
    force: [f64; NJ],
    /// Per servo, the implicit damping c = kd + ½·k·dt (N·m·s/rad); 0 if explicit.
    damping: [f64; NJ],
    /// Per servo, the bound (N·m) it is held at, explicit, in this step's next solve: set when
    /// its implicit τ⁺ left its bounds (see the module doc).
    forced: [Option<f64>; NJ],
}

impl TreeServos {
    /// Servos with `params`, integrated by `integration`, whose targets (the latency line
    /// included) start at `targets` (rad). An error names a bad parameter or target.
    pub fn new(
        params: ServoParams,
        integration: PdIntegration,
        targets: &[f64; NJ],
    ) -> Result<TreeServos> {
        Ok(TreeServos {
            bank: ServoBank::new(params, targets)?,
            integration,
            state: ServoState {
                angle: [0.0; NJ],
                speed: [0.0; NJ],
                ratio: [1.0; 4],
            },
            side: [1.0; 4],
            tau0: [0.0; NJ],
            force: [0.0; NJ],
            damping: [0.0; NJ],
            forced: [None; NJ],
        })
    }

    /// Scale each servo's stall torque (`JOINT_NAMES` order); an error if not all > 0.
    pub fn with_strength(mut self, strength: &[f64; NJ]) -> Result<TreeServos> {
        self.bank = self.bank.with_strength(strength)?;
        Ok(self)
    }

    /// The servo law and its latency line.
    pub fn bank(&self) -> &ServoBank {
        &self.bank
    }

    /// The integration.
    pub fn integration(&self) -> PdIntegration {
        self.integration
    }

    /// Command targets (rad) at a control step (they act after the latency).
    pub fn command(&mut self, targets: &[f64; NJ]) -> Result<()> {
        self.bank.command(targets)
    }

    /// Reset every target, the latency line included.
    pub fn reset(&mut self, targets: &[f64; NJ]) {
        self.bank.reset(targets);
    }

    /// The servo state read at the start of the last step.
    pub fn state(&self) -> &ServoState {
        &self.state
    }

    /// Whether each servo was integrated implicitly in the last step.
    pub fn implicit(&self) -> [bool; NJ] {
        self.damping.map(|c| c > 0.0)
    }

    /// Whether each servo was forced explicit at a bound in the last step because its implicit
    /// torque left the bounds (see the module doc).
    pub fn forced(&self) -> [bool; NJ] {
        self.forced.map(|f| f.is_some())
    }

    /// Forget the forced set (the stepper calls it before a step's first solve).
    pub fn clear_forced(&mut self) {
        self.forced = [None; NJ];
    }

    /// After a solve to the end-of-step velocity `v`: hold every implicit servo whose torque
    /// τ⁺ = τ₀ − c·aᵀ·v lies outside its bounds at the start-of-step speed at the bound it
    /// crossed, explicit, in the next [`TreeServos::load`]. Returns how many servos were
    /// added (0: the step stands).
    pub fn force_saturated(&mut self, v: &GenVec) -> usize {
        let tau = self.torques(v);
        let mut added = 0;
        for (j, &t) in tau.iter().enumerate() {
            if self.damping[j] == 0.0 {
                continue;
            }
            let [lo, hi] = self
                .bank
                .torque_bounds(j, self.state.speed[j])
                .unwrap_or([0.0; 2]);
            if !(lo..=hi).contains(&t) {
                // A NaN τ⁺ (a blown-up solve) is held at 0, as the explicit law does.
                self.forced[j] = Some(if t.is_nan() { 0.0 } else { t.clamp(lo, hi) });
                added += 1;
            }
        }
        added
    }

    /// Each servo's shaft torque (N·m) over the last step, for the end-of-step velocity `v`
    /// (the stepper's v after the step): τ₀ − c·aᵀ·v for an implicit servo, the clamped
    /// torque for an explicit one.
    pub fn torques(&self, v: &GenVec) -> [f64; NJ] {
        let mut out = self.tau0;
        for leg in 0..4 {
            let i = 3 * leg;
            let w = &v[BASE_DOFS + i..BASE_DOFS + i + 3];
            let speed = [
                w[0],
                w[1],
                w[2] / self.state.ratio[leg] - self.side[leg] * w[1],
            ];
            for k in 0..3 {
                out[i + k] -= self.damping[i + k] * speed[k];
            }
        }
        out
    }

    /// Add the servos' terms of a step of `dt` at (q, v) to the mass matrix `h` and the
    /// right-hand side `rhs` (generalized forces): the explicit clamped torques, or for an
    /// unsaturated servo under [`PdIntegration::Implicit`] the implicit PD of the module doc
    /// (a servo forced by [`TreeServos::force_saturated`] applies its bound, explicit).
    /// `arm` supplies the knee ratios when the model has armature. An `Unstable` error if the
    /// six-bar cannot be evaluated; `h` and `rhs` are then unchanged.
    #[allow(
        clippy::too_many_arguments,
        reason = "the stepper's state, its matrices and the step, passed as they are"
    )]
    pub fn load(
        &mut self,
        model: &TreeModel,
        q: &[f64; NQ],
        v: &GenVec,
        arm: &ArmatureTerms,
        dt: f64,
        h: &mut GenMat,
        rhs: &mut GenVec,
    ) -> Result<()> {
        let known = model.armature.map(|_| arm);
        let st = servo_state(model, q, v, known)?;
        self.state = st;
        self.side = model.side;
        let p = self.bank.params();
        let (kp, kd, deadband) = (p.kp, p.kd, p.deadband);
        let targets = self.bank.active_targets();
        for j in 0..NJ {
            let (th, w) = (st.angle[j], st.speed[j]);
            let (tau0, c) = match (self.integration, self.forced[j]) {
                (_, Some(bound)) => (bound, 0.0),
                (PdIntegration::Explicit, None) => (self.bank.torque(j, th, w).unwrap_or(0.0), 0.0),
                (PdIntegration::Implicit, None) => match self.bank.torque_split(j, th, w, kd) {
                    Some((kp_e, true)) => {
                        let e = targets[j] - th;
                        let k = if deadband == 0.0 || e.abs() > deadband {
                            kp
                        } else {
                            0.0
                        };
                        (kp_e, kd + 0.5 * k * dt)
                    }
                    Some((t, false)) => (t, 0.0),
                    None => (0.0, 0.0),
                },
            };
            self.tau0[j] = tau0;
            self.force[j] = tau0 - c * w;
            self.damping[j] = c;
        }
        for leg in 0..4 {
            let i = 3 * leg;
            let (c, f, k) = (BASE_DOFS + i, BASE_DOFS + i + 1, BASE_DOFS + i + 2);
            let s = model.side[leg];
            let r = st.ratio[leg];
            let t = &self.force[i..i + 3];
            rhs[c] += t[0];
            rhs[f] += t[1] - s * t[2];
            rhs[k] += t[2] / r;
            // c·dt·a·aᵀ = (kd·dt + ½·k·dt²)·a·aᵀ per servo.
            let d = &self.damping[i..i + 3];
            h[c][c] += dt * d[0];
            h[f][f] += dt * (d[1] + d[2]);
            h[f][k] -= dt * d[2] * s / r;
            h[k][f] -= dt * d[2] * s / r;
            h[k][k] += dt * d[2] / (r * r);
        }
        Ok(())
    }
}
