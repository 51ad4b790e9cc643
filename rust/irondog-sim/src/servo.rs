//! The hobby-servo actuator model: PD position control on the servo shaft, the stall torque
//! derated linearly to zero at the no-load speed, an armature (reflected rotor inertia), a command
//! latency in control steps and an optional deadband.
//!
//! # The torque law
//! With the shaft angle `θ`, its speed `ω` and the (delayed) target `θ*`:
//! ```text
//! e   = θ* − θ, shrunk by the deadband: e ← sign(e)·max(|e| − deadband, 0)
//! τ   = kp·e − kd·ω
//! τ  ∈ [max(−τs, −τs·(1 + ω/ω0)),  min(τs, τs·(1 − ω/ω0))]
//! ```
//! The bounds are those of a DC motor at full forward or reverse voltage (τ = τs·(u − ω/ω0),
//! u ∈ [−1, 1]), additionally capped at the stall torque τs (the drive's current limit). Driving
//! torque therefore falls linearly to zero at the no-load speed ω0, braking torque is at most τs,
//! and |τ| ≤ τs always.
//!
//! # The armature
//! A 35 kg·cm coreless hobby servo (DS3235 class) has a coreless rotor of about 0.5 g·cm²
//! (5·10⁻⁸ kg·m²; 0.4–0.9 g·cm² for 12–16 mm coreless motors) behind a gearbox of about 200:1
//! (a motor no-load speed of ≈ 15 000 rpm = 1571 rad/s over the 8.06 rad/s output no-load speed
//! gives 195:1). Reflected to the output: J = J_rotor · N² = 5·10⁻⁸ · 200² = 2.0·10⁻³ kg·m²
//! (`servo.armature`). With the stall torque this gives a mechanical time constant
//! J·ω0/τs ≈ 4.7 ms, the few-ms figure typical of such servos.
//!
//! Every parameter comes from the `[servo]` table of the robot config (`kp`, `kd`, `armature`,
//! `latency`, `deadband`, with their units and defaults there); the episode's randomization
//! scales them (`[task.randomization]`).

use std::collections::VecDeque;

use irondog_core::robot::ServoConfig;

use crate::error::{Error, Result};

/// The servo parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoParams {
    /// Stall torque τs (N·m). Default: `servo.stall_torque` (3.4323).
    pub stall_torque: f64,
    /// No-load speed ω0 (rad/s). Default: `servo.no_load_speed` (8.0554).
    pub no_load_speed: f64,
    /// Proportional gain (N·m/rad). Default: `servo.kp` (100: full stall torque at ≈ 2.0° of
    /// error, a stiff digital servo).
    pub kp: f64,
    /// Derivative gain (N·m·s/rad). Default: `servo.kd` (0.5, ζ ≈ 0.56 on the armature alone).
    /// Explicit, so kd·dt/J_eff must stay well below 2: this bounds the physics dt at about 5 ms.
    pub kd: f64,
    /// Reflected rotor inertia on the shaft (kg·m²). Default: `servo.armature` (2.0e-3, see the
    /// module doc).
    pub armature: f64,
    /// Command latency in control steps: a target set at control step n acts from step
    /// n + latency. Default: `servo.latency` (1).
    pub latency_steps: usize,
    /// Deadband (rad): errors smaller than this give no proportional torque, and larger ones
    /// are reduced by it. Default: `servo.deadband` (0, off).
    pub deadband: f64,
}

impl ServoParams {
    /// The servo of a config's `[servo]` table.
    pub fn from_config(c: &ServoConfig) -> ServoParams {
        ServoParams {
            stall_torque: c.stall_torque,
            no_load_speed: c.no_load_speed,
            kp: c.kp,
            kd: c.kd,
            armature: c.armature,
            latency_steps: c.latency as usize,
            deadband: c.deadband,
        }
    }

    /// Check every value.
    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, v: f64, strict: bool| {
            if v.is_finite() && (v > 0.0 || (!strict && v == 0.0)) {
                Ok(())
            } else {
                Err(Error::InvalidParameter {
                    name: format!("servo.{name}"),
                    message: format!(
                        "must be a finite number {} 0, got {v}",
                        if strict { ">" } else { ">=" }
                    ),
                })
            }
        };
        check("stall_torque", self.stall_torque, true)?;
        check("no_load_speed", self.no_load_speed, true)?;
        check("kp", self.kp, false)?;
        check("kd", self.kd, false)?;
        check("armature", self.armature, false)?;
        check("deadband", self.deadband, false)?;
        if self.latency_steps > 10 {
            return Err(Error::InvalidParameter {
                name: "servo.latency_steps".to_string(),
                message: format!(
                    "must be at most 10 control steps, got {}",
                    self.latency_steps
                ),
            });
        }
        Ok(())
    }

    /// The torque bounds [lo, hi] (N·m) at shaft speed `omega` (rad/s): see the module doc.
    pub fn torque_bounds(&self, omega: f64) -> [f64; 2] {
        let (ts, w0) = (self.stall_torque, self.no_load_speed);
        let hi = (ts * (1.0 - omega / w0)).clamp(-ts, ts);
        let lo = (-ts * (1.0 + omega / w0)).clamp(-ts, ts);
        [lo, hi]
    }

    /// The shaft torque (N·m) for a target, the shaft angle (rad) and speed (rad/s).
    pub fn torque(&self, target: f64, angle: f64, omega: f64) -> f64 {
        self.torque_scaled(target, angle, omega, 1.0)
    }

    /// The proportional torque kp·e (N·m), the deadband applied to the error e.
    pub fn proportional(&self, target: f64, angle: f64) -> f64 {
        let mut e = target - angle;
        if self.deadband > 0.0 {
            e = e.signum() * (e.abs() - self.deadband).max(0.0);
        }
        self.kp * e
    }

    /// [`ServoParams::torque`] with the stall torque scaled by `strength`.
    pub fn torque_scaled(&self, target: f64, angle: f64, omega: f64, strength: f64) -> f64 {
        let tau = self.proportional(target, angle) - self.kd * omega;
        // lo <= hi always (both within [−τs, τs]; beyond 2·ω0 both are the braking −τs·sign ω).
        let [lo, hi] = self.torque_bounds(omega).map(|b| b * strength);
        if tau.is_nan() { 0.0 } else { tau.clamp(lo, hi) }
    }
}

/// A bank of `n` servos sharing one set of parameters, with the latency line of their targets.
#[derive(Debug, Clone)]
pub struct ServoBank {
    params: ServoParams,
    /// Targets waiting to act, oldest first; the front is the one in effect.
    queue: VecDeque<Vec<f64>>,
    /// The targets in effect (rad).
    active: Vec<f64>,
    /// Stall-torque scale per servo.
    strength: Vec<f64>,
}

impl ServoBank {
    /// `n` servos whose targets start at `initial` (rad), with the latency line filled with them.
    pub fn new(params: ServoParams, initial: &[f64]) -> Result<ServoBank> {
        params.validate()?;
        if initial.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "initial servo targets".to_string(),
                message: "must be finite".to_string(),
            });
        }
        let queue = (0..params.latency_steps)
            .map(|_| initial.to_vec())
            .collect();
        Ok(ServoBank {
            params,
            queue,
            active: initial.to_vec(),
            strength: vec![1.0; initial.len()],
        })
    }

    /// Scale each servo's stall torque (the torque bounds; the no-load speed stays).
    pub fn with_strength(mut self, strength: &[f64]) -> Result<ServoBank> {
        if strength.len() != self.active.len()
            || strength.iter().any(|s| !(s.is_finite() && *s > 0.0))
        {
            return Err(Error::InvalidParameter {
                name: "servo strength".to_string(),
                message: format!(
                    "expected {} finite values > 0, got {strength:?}",
                    self.active.len()
                ),
            });
        }
        self.strength.copy_from_slice(strength);
        Ok(self)
    }

    /// The parameters.
    pub fn params(&self) -> &ServoParams {
        &self.params
    }

    /// The number of servos.
    pub fn len(&self) -> usize {
        self.active.len()
    }

    /// Whether the bank is empty.
    pub fn is_empty(&self) -> bool {
        self.active.is_empty()
    }

    /// Command new targets (rad) at a control step. With latency L they act from L control steps
    /// later; call once per control step.
    pub fn command(&mut self, targets: &[f64]) -> Result<()> {
        if targets.len() != self.active.len() {
            return Err(Error::InvalidParameter {
                name: "servo targets".to_string(),
                message: format!(
                    "expected {} values, got {}",
                    self.active.len(),
                    targets.len()
                ),
            });
        }
        if targets.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "servo targets".to_string(),
                message: "must be finite".to_string(),
            });
        }
        if self.params.latency_steps == 0 {
            self.active.copy_from_slice(targets);
        } else if let Some(mut next) = self.queue.pop_front() {
            // Reuse the retired buffer: no allocation per command.
            std::mem::swap(&mut self.active, &mut next);
            next.copy_from_slice(targets);
            self.queue.push_back(next);
        }
        Ok(())
    }

    /// The targets in effect (rad).
    pub fn active_targets(&self) -> &[f64] {
        &self.active
    }

    /// Reset every target, the latency line included, to `targets` (rad).
    pub fn reset(&mut self, targets: &[f64]) {
        for q in self.queue.iter_mut() {
            q.copy_from_slice(targets);
        }
        self.active.copy_from_slice(targets);
    }

    /// Servo `i`'s torque split for an implicit damping term of coefficient `kd` (N·m·s/rad):
    /// `(kp·e, true)` when the whole torque kp·e − kd·ω lies within the speed-derated bounds
    /// (the caller then applies the damping −kd·ω implicitly, at the end-of-step speed), or
    /// `(τ, false)` with the clamped torque τ when it saturates (no damping term then: the
    /// torque is the bound). `None` if there is no servo `i`.
    pub fn torque_split(&self, i: usize, angle: f64, omega: f64, kd: f64) -> Option<(f64, bool)> {
        let t = *self.active.get(i)?;
        let k = self.strength.get(i).copied().unwrap_or(1.0);
        let p = &self.params;
        let kp_e = p.proportional(t, angle);
        let tau = kp_e - kd * omega;
        let [lo, hi] = p.torque_bounds(omega).map(|b| b * k);
        if tau.is_nan() {
            Some((0.0, false))
        } else if (lo..=hi).contains(&tau) {
            Some((kp_e, true))
        } else {
            Some((tau.clamp(lo, hi), false))
        }
    }

    /// Servo `i`'s torque bounds [lo, hi] (N·m) at shaft speed `omega` (rad/s), its strength
    /// applied; `None` if there is no servo `i`.
    pub fn torque_bounds(&self, i: usize, omega: f64) -> Option<[f64; 2]> {
        let k = *self.strength.get(i)?;
        Some(self.params.torque_bounds(omega).map(|b| b * k))
    }

    /// The torque (N·m) of servo `i` at its shaft angle and speed; `None` if there is no
    /// servo `i`.
    pub fn torque(&self, i: usize, angle: f64, omega: f64) -> Option<f64> {
        let t = *self.active.get(i)?;
        let k = self.strength.get(i).copied().unwrap_or(1.0);
        Some(self.params.torque_scaled(t, angle, omega, k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> ServoParams {
        ServoParams::from_config(&irondog_core::RobotConfig::iron_dog_mini().servo)
    }

    #[test]
    fn bounds_derate_linearly() {
        let p = params();
        let [lo, hi] = p.torque_bounds(0.0);
        assert_eq!((lo, hi), (-p.stall_torque, p.stall_torque));
        let [_, hi] = p.torque_bounds(0.5 * p.no_load_speed);
        assert!((hi - 0.5 * p.stall_torque).abs() < 1e-12);
        let [_, hi] = p.torque_bounds(p.no_load_speed);
        assert!(hi.abs() < 1e-12);
        let [lo, _] = p.torque_bounds(-0.25 * p.no_load_speed);
        assert!((lo + 0.75 * p.stall_torque).abs() < 1e-12);
    }

    #[test]
    fn latency_delays_by_control_steps() -> Result<()> {
        let mut p = params();
        p.latency_steps = 2;
        let mut b = ServoBank::new(p, &[0.0])?;
        b.command(&[1.0])?;
        assert_eq!(b.active_targets(), &[0.0]);
        b.command(&[2.0])?;
        assert_eq!(b.active_targets(), &[0.0]);
        b.command(&[3.0])?;
        assert_eq!(b.active_targets(), &[1.0]);
        Ok(())
    }

    #[test]
    fn torque_split_leaves_damping_implicit_only_within_the_bounds() -> Result<()> {
        let p = params();
        let b = ServoBank::new(p.clone(), &[0.01])?;
        // Within the bounds: the proportional part, the damping left to the integrator.
        assert_eq!(b.torque_split(0, 0.0, 0.5, p.kd), Some((p.kp * 0.01, true)));
        // Saturated: the clamped torque, exactly what `torque` gives, and no damping term.
        let b = ServoBank::new(p.clone(), &[0.5])?;
        let (t, implicit) = b.torque_split(0, 0.0, 1.0, p.kd).ok_or(Error::Unstable {
            message: "no servo 0".to_string(),
        })?;
        assert!(!implicit);
        assert_eq!(Some(t), b.torque(0, 0.0, 1.0));
        assert!((t - p.stall_torque * (1.0 - 1.0 / p.no_load_speed)).abs() < 1e-12);
        assert_eq!(b.torque_split(1, 0.0, 0.0, p.kd), None);
        Ok(())
    }

    #[test]
    fn deadband_removes_small_errors() {
        let mut p = params();
        p.deadband = 0.01;
        assert_eq!(p.torque(0.005, 0.0, 0.0), 0.0);
        assert!((p.torque(0.02, 0.0, 0.0) - p.kp * 0.01).abs() < 1e-12);
    }
}
