//! The servo and six-bar actuation: (b) static knee load, (c) 60° no-load move time,
//! (d) the torque limit, (e) determinism. The fixed-trunk tests (b) and (c) run on both engines.

use irondog_core::config::EngineKind;
use irondog_core::sixbar::SixBar;
use irondog_core::{Leg, RobotModel};
use irondog_sim::{Physics, Result, RobotWorld, World, WorldParams};

const ENGINES: [EngineKind; 2] = [EngineKind::Rapier, EngineKind::Tree];

/// The robot on `engine` with its trunk fixed and its feet 10 cm above the ground.
fn air(model: &RobotModel, engine: EngineKind) -> WorldParams {
    let mut p = WorldParams::new(model);
    p.engine = engine;
    p.fixed_trunk = true;
    p.clearance = 0.1;
    p
}

/// (b) The transmission function itself: by virtual work τ_knee = τ_servo · ∂servo/∂knee, and
/// ∂servo/∂knee (finite differences of the exact inverse) is 1 / `transmission_ratio`.
#[test]
fn transmission_is_virtual_work() -> Result<()> {
    let model = RobotModel::default();
    let w = RobotWorld::new(&model, air(&model, EngineKind::Rapier))?;
    let sb = w.sixbar();
    let h = 1e-6;
    for f in [-0.5, 0.0, 0.785, 1.2] {
        for k in [0.5, 1.0, 1.571, 2.2] {
            let s = sb.servo_from_knee(f, k)?;
            let ds_dk = (sb.servo_from_knee(f, k + h)? - sb.servo_from_knee(f, k - h)?) / (2.0 * h);
            let ds_df = (sb.servo_from_knee(f + h, k)? - sb.servo_from_knee(f - h, k)?) / (2.0 * h);
            let r = sb.transmission_ratio(f, s)?;
            assert!(
                (ds_dk * r - 1.0).abs() < 1e-5,
                "f {f} k {k}: ds/dk {ds_dk} r {r}"
            );
            assert!((ds_df + 1.0).abs() < 1e-5, "f {f} k {k}: ds/df {ds_df}");
        }
    }
    Ok(())
}

/// (b) Physics: a known external knee load on a leg in the air (no gravity) is held by the tibia
/// servo with τ_servo = −load · r, and the femur servo holds the six-bar's reaction
/// τ_femur_servo = side · τ_servo (∂servo/∂femur = −1), on both engines.
#[test]
fn static_knee_load() -> Result<()> {
    let model = RobotModel::default();
    let sb = SixBar::new(model.config.sixbar_geometry())?;
    for (engine, load) in ENGINES.into_iter().flat_map(|e| [(e, 0.5), (e, -0.8)]) {
        let mut p = air(&model, engine);
        p.gravity = [0.0; 3];
        let mut w = World::new(&model, p)?;
        let targets = w.servo_angles();
        let mut ext = [0.0; 12];
        for leg in Leg::ALL {
            ext[3 * leg.index() + 2] = load;
        }
        w.set_external_joint_torques(&ext)?;
        for _ in 0..50 {
            w.command_servos(&targets)?;
            w.step_control()?;
        }
        let q = w.joint_positions();
        let ts = w.servo_torques();
        for leg in Leg::ALL {
            let i = 3 * leg.index();
            let f = leg.side() * q[i + 1];
            let s = sb.servo_from_knee(f, q[i + 2])?;
            let r = sb.transmission_ratio(f, s)?;
            let want = -load * r;
            println!(
                "{engine:?} {leg} load {load}: servo {:.5} want {want:.5} (r {r:.4}); femur servo {:.5}",
                ts[i + 2],
                ts[i + 1]
            );
            assert!(
                (ts[i + 2] - want).abs() < 0.02 * want.abs(),
                "{engine:?} {leg}: {} vs {want}",
                ts[i + 2]
            );
            let fw = leg.side() * ts[i + 2];
            assert!(
                (ts[i + 1] - fw).abs() < 0.02 * fw.abs(),
                "{engine:?} {leg} femur: {} vs {fw}",
                ts[i + 1]
            );
        }
    }
    Ok(())
}

/// The time (s) for servo `idx` of FL to get within 1.2° (2%) of a step from the FL (femur, knee)
/// pose `from` to `to` (the world on `engine` first settles at `from` for 0.3 s), and the
/// largest |torque|.
fn move_time(
    model: &RobotModel,
    engine: EngineKind,
    from: [f64; 2],
    to: [f64; 2],
    idx: usize,
) -> Result<(f64, f64)> {
    let mut p = air(model, engine);
    p.gravity = [0.0; 3];
    p.servo.latency_steps = 0;
    p.control_dt = p.dt;
    let mut w = World::new(model, p)?;
    let mut q = w.joint_positions();
    let i = 3 * Leg::FL.index();
    q[i + 1] = from[0];
    q[i + 2] = from[1];
    let first = w.servo_targets_for_joints(&q)?;
    for _ in 0..60 {
        w.command_servos(&first)?;
        w.step_physics()?;
    }
    let start = w.servo_angles()[i + idx];
    q[i + 1] = to[0];
    q[i + 2] = to[1];
    let targets = w.servo_targets_for_joints(&q)?;
    let goal = targets[i + idx];
    let t0 = w.time();
    let mut max_tau: f64 = 0.0;
    let mut t_reach = f64::NAN;
    for _ in 0..200 {
        w.command_servos(&targets)?;
        w.step_physics()?;
        max_tau = w
            .servo_torques()
            .iter()
            .fold(max_tau, |a, b| a.max(b.abs()));
        let s = w.servo_angles()[i + idx];
        if t_reach.is_nan() && (s - goal).abs() < 0.02 * (goal - start).abs() {
            // `servo_angles` is the state at the start of the step just taken.
            t_reach = w.time() - w.params().dt - t0;
        }
    }
    println!(
        "{engine:?} servo {idx}: {:.2}° → {:.2}° in {t_reach:.4} s",
        start.to_degrees(),
        goal.to_degrees()
    );
    Ok((t_reach, max_tau))
}

/// (c) A 60° no-load move takes the spec's 0.13 s ± 20%, and (d) the torque stays in its limit,
/// on both engines.
#[test]
fn sixty_degree_move_time() -> Result<()> {
    let model = RobotModel::default();
    let third = std::f64::consts::PI / 3.0;
    let spec = third / model.config.servo.no_load_speed;
    let (f45, k90) = (std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_2);
    let sb = SixBar::new(model.config.sixbar_geometry())?;
    for engine in ENGINES {
        // The femur servo: femur +45° → −15°, knee held at 90° (the tibia servo follows by −60°).
        let (t_femur, tau1) = move_time(&model, engine, [f45, k90], [f45 - third, k90], 1)?;
        // The tibia servo alone: 60° of servo travel centred in its range, femur at 45°.
        let [lo, hi] = sb.servo_range(f45)?;
        let mid = 0.5 * (lo + hi);
        let (ka, kb) = (
            sb.knee_from_servo(f45, mid - third / 2.0)?,
            sb.knee_from_servo(f45, mid + third / 2.0)?,
        );
        let (t_tibia, tau2) = move_time(&model, engine, [f45, ka], [f45, kb], 2)?;
        println!(
            "{engine:?}: spec {spec:.4} s; femur servo {t_femur:.4} s, tibia servo {t_tibia:.4} s; \
             max torque {:.4}",
            tau1.max(tau2)
        );
        for t in [t_femur, t_tibia] {
            assert!(
                (t - spec).abs() < 0.2 * spec,
                "{engine:?}: move took {t} s, spec {spec} s"
            );
        }
        let stall = model.config.servo.stall_torque;
        assert!(tau1.max(tau2) <= stall + 1e-12, "{engine:?}");
    }
    Ok(())
}

/// A small deterministic generator (no dependency): xorshift64*.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Random joint targets around the standing pose, on the ground, for `seconds`; returns the
/// largest |servo torque| seen and the final state bits.
fn random_run(model: &RobotModel, seed: u64, seconds: f64) -> Result<(f64, Vec<u32>)> {
    let mut w = RobotWorld::new(model, WorldParams::new(model))?;
    let stand = w.joint_positions();
    let mut rng = Rng(seed);
    let mut max_tau: f64 = 0.0;
    let n = (seconds / w.params().control_dt).round() as usize;
    for _ in 0..n {
        let mut q = stand;
        for (i, v) in q.iter_mut().enumerate() {
            let amp = if i % 3 == 0 { 0.3 } else { 0.6 };
            *v += amp * (2.0 * rng.uniform() - 1.0);
        }
        for leg in Leg::ALL {
            for j in 0..3 {
                let [lo, hi] = model.joint_limits(leg, j);
                let k = 3 * leg.index() + j;
                q[k] = q[k].clamp(lo + 0.05, hi - 0.05);
            }
        }
        w.command_joints(&q)?;
        for _ in 0..w.substeps() {
            w.step_physics()?;
            max_tau = w
                .servo_torques()
                .iter()
                .fold(max_tau, |a, b| a.max(b.abs()));
        }
    }
    Ok((max_tau, w.state_bits()))
}

/// (d) The servo torque never exceeds the stall torque, even under violent random commands.
#[test]
fn torque_never_exceeds_limit() -> Result<()> {
    let model = RobotModel::default();
    let (max_tau, _) = random_run(&model, 7, 2.0)?;
    let stall = model.config.servo.stall_torque;
    println!("max |servo torque| {max_tau:.6} N·m, stall {stall}");
    assert!(max_tau <= stall + 1e-12, "{max_tau} > {stall}");
    // The limit is reached (the test exercises it).
    assert!(max_tau > 0.99 * stall);
    Ok(())
}

/// (e) Two identical runs are bit-identical.
#[test]
fn deterministic() -> Result<()> {
    let model = RobotModel::default();
    let (_, a) = random_run(&model, 11, 1.0)?;
    let (_, b) = random_run(&model, 11, 1.0)?;
    assert_eq!(a, b);
    Ok(())
}
