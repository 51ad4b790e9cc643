//! The open-loop trot replay of the validated-dt test (docs/architecture.md): the Bezier trot's joint
//! targets (no feedback), 5 s, must not fall. A measurement over formulations and dt; run with
//! `cargo test --release -p irondog-sim --test trot_replay -- --ignored --nocapture`.

use irondog_core::gait::{Command, Gait, Pattern};
use irondog_core::kinematics::leg_ik_unlimited;
use irondog_core::{Leg, RobotModel};
use irondog_sim::params::ServoIntegration;
use irondog_sim::{Formulation, Result, RobotWorld, WorldParams};

/// What a trot replay measured.
#[derive(Debug)]
struct Trot {
    fell: bool,
    distance: f64,
    max_roll_deg: f64,
    max_pitch_deg: f64,
    min_height: f64,
}

fn trot(model: &RobotModel, params: WorldParams, seconds: f64) -> Result<Trot> {
    let gait = Gait::from_model(model, "default")?;
    let cmd = Command::new(model.config.gait.trot.default_vx, 0.0, 0.0);
    let mut w = RobotWorld::new(model, params)?;
    let stand = w.servo_angles();
    for _ in 0..25 {
        w.command_servos(&stand)?;
        w.step_control()?;
    }
    let x0 = w.trunk_position()[0];
    let mut out = Trot {
        fell: false,
        distance: 0.0,
        max_roll_deg: 0.0,
        max_pitch_deg: 0.0,
        min_height: f64::INFINITY,
    };
    let n = (seconds / w.params().control_dt).round() as usize;
    for i in 0..n {
        let t = i as f64 * w.params().control_dt;
        let feet = gait.foot_targets(t, Pattern::Trot, &cmd)?;
        let mut q = [0.0; 12];
        for leg in Leg::ALL {
            let ql = leg_ik_unlimited(model, leg, feet[leg.index()])?;
            for j in 0..3 {
                let [lo, hi] = model.joint_limits(leg, j);
                q[3 * leg.index() + j] = ql[j].clamp(lo, hi);
            }
        }
        w.command_joints(&q)?;
        for _ in 0..w.substeps() {
            w.step_physics()?;
            let [qw, qx, qy, qz] = w.trunk_quaternion();
            let roll = (2.0 * (qw * qx + qy * qz)).atan2(1.0 - 2.0 * (qx * qx + qy * qy));
            let pitch = (2.0 * (qw * qy - qz * qx)).clamp(-1.0, 1.0).asin();
            out.max_roll_deg = out.max_roll_deg.max(roll.to_degrees().abs());
            out.max_pitch_deg = out.max_pitch_deg.max(pitch.to_degrees().abs());
            let z = w.trunk_position()[2];
            out.min_height = out.min_height.min(z);
            if z < 0.1 || roll.abs() > 1.047 || pitch.abs() > 1.047 {
                out.fell = true;
            }
        }
    }
    out.distance = w.trunk_position()[0] - x0;
    Ok(out)
}

#[test]
#[ignore = "a measurement, run in --release"]
fn trot_ladder() {
    let model = RobotModel::default();
    println!(
        "| formulation | dt (ms) | PGS | falls | distance (m) | max roll (°) | max pitch (°) | min height (m) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for f in [Formulation::Multibody, Formulation::Impulse] {
        for dt in [0.002, 0.004, 0.005] {
            for pgs in [1, 4, 8] {
                let mut p = WorldParams::new(&model);
                p.formulation = f;
                p.dt = dt;
                p.pgs_iterations = pgs;
                match trot(&model, p, 5.0) {
                    Ok(t) => println!(
                        "| {f:?} | {} | {pgs} | {} | {:.3} | {:.1} | {:.1} | {:.3} |",
                        dt * 1e3,
                        if t.fell { "yes" } else { "no" },
                        t.distance,
                        t.max_roll_deg,
                        t.max_pitch_deg,
                        t.min_height
                    ),
                    Err(e) => println!("| {f:?} | {} | {pgs} | error: {e} | | | | |", dt * 1e3),
                }
            }
        }
    }
}

#[test]
#[ignore = "a measurement, run in --release"]
fn trot_ladder_implicit_damping() {
    let model = RobotModel::default();
    println!(
        "| integration | dt (ms) | PGS | falls | distance (m) | max roll (°) | max pitch (°) | min height (m) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (dt, pgs) in [(0.02 / 3.0, 4), (0.02 / 3.0, 8), (0.01, 4), (0.01, 8)] {
        let mut p = WorldParams::new(&model);
        p.dt = dt;
        p.pgs_iterations = pgs;
        p.servo_integration = ServoIntegration::ImplicitDamping;
        match trot(&model, p, 5.0) {
            Ok(t) => println!(
                "| ImplicitDamping | {:.2} | {pgs} | {} | {:.3} | {:.1} | {:.1} | {:.3} |",
                dt * 1e3,
                if t.fell { "yes" } else { "no" },
                t.distance,
                t.max_roll_deg,
                t.max_pitch_deg,
                t.min_height
            ),
            Err(e) => println!(
                "| ImplicitDamping | {:.2} | {pgs} | error: {e} | | | | |",
                dt * 1e3
            ),
        }
    }
}
