//! Shared helpers of the integration tests.
#![allow(dead_code)]

use irondog_core::RobotModel;
use irondog_sim::{Physics, Result, World, WorldParams};

/// What a standing run measured.
#[derive(Debug, Clone, Copy)]
pub struct Standing {
    /// Deepest foot penetration over the run (m).
    pub max_penetration: f64,
    /// Largest |trunk z − start z| over the run (m).
    pub max_height_change: f64,
    /// Trunk z change at the end (m).
    pub final_height_change: f64,
    /// Largest horizontal trunk displacement over the run (m).
    pub max_drift: f64,
    /// Largest horizontal displacement of a foot (m).
    pub max_foot_slip: f64,
    /// Largest |servo torque| (N·m).
    pub max_torque: f64,
    /// Wall time per physics step (µs).
    pub us_per_step: f64,
}

/// Build the robot in the Table 5 pose with the feet touching, hold the initial servo targets
/// for `settle` s (the servos catch the weight: a landing transient of a few mm), then measure
/// `seconds` of standing, on the engine `params.engine` chooses.
pub fn stand(
    model: &RobotModel,
    params: WorldParams,
    settle: f64,
    seconds: f64,
) -> Result<Standing> {
    let mut w = World::new(model, params)?;
    let targets = w.servo_angles();
    let n_settle = (settle / w.params().control_dt).round() as usize;
    for _ in 0..n_settle {
        w.command_servos(&targets)?;
        w.step_control()?;
    }
    let p0 = w.trunk_position();
    let f0 = w.foot_positions();
    let mut out = Standing {
        max_penetration: 0.0,
        max_height_change: 0.0,
        final_height_change: 0.0,
        max_drift: 0.0,
        max_foot_slip: 0.0,
        max_torque: 0.0,
        us_per_step: 0.0,
    };
    let n = (seconds / w.params().control_dt).round() as usize;
    let start = std::time::Instant::now();
    for _ in 0..n {
        w.command_servos(&targets)?;
        for _ in 0..w.substeps() {
            w.step_physics()?;
            let p = w.trunk_position();
            out.max_penetration = w
                .foot_penetrations()
                .iter()
                .fold(out.max_penetration, |a, b| a.max(*b));
            out.max_height_change = out.max_height_change.max((p[2] - p0[2]).abs());
            out.final_height_change = p[2] - p0[2];
            out.max_drift = out.max_drift.max((p[0] - p0[0]).hypot(p[1] - p0[1]));
            for (f, g) in w.foot_positions().iter().zip(f0.iter()) {
                out.max_foot_slip = out.max_foot_slip.max((f[0] - g[0]).hypot(f[1] - g[1]));
            }
            out.max_torque = w
                .servo_torques()
                .iter()
                .fold(out.max_torque, |a, b| a.max(b.abs()));
        }
    }
    let steps = n * w.substeps();
    out.us_per_step = start.elapsed().as_secs_f64() * 1e6 / steps as f64;
    Ok(out)
}
