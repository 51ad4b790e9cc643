//! The servos in the `tree` stepper (`tree::servo_implicit`): the servo readings and the
//! explicit torques against the rapier world's, the implicit PD's equation of motion, a single joint's step response against the exact solution (O(dt), stable at 20 ms
//! where the explicit law blows up), the standing robot on flat ground at 5 and 10 ms, bit-
//! identical reruns and no heap allocation per step.

use irondog_core::RobotModel;
use irondog_sim::tree::contact::foot_contact_point;
use irondog_sim::tree::crba::mass_matrix;
use irondog_sim::tree::ltdl::Ltdl;
use irondog_sim::tree::model::GenVec;
use irondog_sim::tree::rnea::bias_forces;
use irondog_sim::tree::servo_implicit::{servo_state, targets_for_joints};
use irondog_sim::tree::{
    ArmatureTerms, ContactParams, Kinematics, NQ, NV, PdIntegration, Plane, TreeModel, TreeParams,
    TreeServos, TreeStepper,
};
use irondog_sim::{RobotWorld, ServoParams, WorldParams};

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

const IMPLICIT: PdIntegration = PdIntegration::Implicit;
const EXPLICIT: PdIntegration = PdIntegration::Explicit;

fn build(robot: &RobotModel, params: &TreeParams) -> TreeModel {
    match TreeModel::new(robot, params) {
        Ok(t) => t,
        Err(e) => panic!("the tree builds: {e}"),
    }
}

fn servo_params(robot: &RobotModel) -> ServoParams {
    ServoParams::from_config(&robot.config.servo)
}

/// Servos holding the joints of `q`.
fn servos(t: &TreeModel, p: ServoParams, mode: PdIntegration, q: &[f64; NQ]) -> TreeServos {
    let joints: [f64; 12] = std::array::from_fn(|j| q[7 + j]);
    let targets = match targets_for_joints(t, &joints) {
        Ok(x) => x,
        Err(e) => panic!("targets: {e}"),
    };
    match TreeServos::new(p, mode, &targets) {
        Ok(s) => s,
        Err(e) => panic!("servos: {e}"),
    }
}

fn stepper(t: TreeModel, robot: &RobotModel, dt: f64, q: &[f64; NQ]) -> TreeStepper {
    match TreeStepper::new(t, Plane::flat(), ContactParams::new(robot), dt, q) {
        Ok(s) => s,
        Err(e) => panic!("stepper: {e}"),
    }
}

/// The implicit step solves M·(v⁺ − v)/dt = −(C·v + g) + Σ aᵢ·τᵢ⁺ with the unmodified M and
/// each servo's torque τ⁺ = kp·(e − ½·dt·θ̇⁺) − kd·θ̇⁺ (θ̇⁺ = aᵀ·v⁺: the spring at the step's
/// midpoint, the damping at its end), in the air.
#[test]
fn the_implicit_step_applies_the_midpoint_spring_and_end_of_step_damping() {
    let robot = RobotModel::default();
    let t = build(&robot, &TreeParams::from_world(&WorldParams::new(&robot)));
    let mut q = t.standing_q(&robot, 1.0);
    q[3..7].copy_from_slice(&[0.95, 0.1, -0.2, 0.2]);
    let mut sv = servos(&t, servo_params(&robot), IMPLICIT, &q);
    for (j, x) in q[7..].iter_mut().enumerate() {
        *x += 0.002 * (j as f64 - 5.5);
    }
    let v: GenVec = std::array::from_fn(|i| 0.05 * ((i as f64) * 1.3).sin());
    let dt = 0.01;
    let mut s = stepper(t.clone(), &robot, dt, &q);
    if let Err(e) = s.set_state(&q, &v) {
        panic!("{e}");
    }
    let targets: [f64; 12] = std::array::from_fn(|j| sv.bank().active_targets()[j]);
    if let Err(e) = s.step_with_servos(&[0.0; NV], &mut sv) {
        panic!("step: {e}");
    }
    assert!(sv.implicit().iter().all(|x| *x), "{:?}", sv.implicit());
    let vp = *s.v();
    let kin = Kinematics::new(&t, &q, &v);
    let Ok(arm) = ArmatureTerms::new(&t, &q, &v) else {
        panic!("armature");
    };
    let m = mass_matrix(&t, &kin, &arm);
    let bias = bias_forces(&t, &kin, &arm);
    let Ok(st) = servo_state(&t, &q, &v, Some(&arm)) else {
        panic!("servo state");
    };
    let Ok(st_plus) = servo_state(&t, &q, &vp, Some(&arm)) else {
        panic!("servo state");
    };
    let p = servo_params(&robot);
    let tau: [f64; 12] = std::array::from_fn(|j| {
        let w = st_plus.speed[j];
        p.kp * (targets[j] - st.angle[j] - 0.5 * dt * w) - p.kd * w
    });
    let got = sv.torques(&vp);
    let terr = (0..12).map(|j| (got[j] - tau[j]).abs()).fold(0.0, f64::max);
    let mut resid = [0.0; NV];
    for i in 0..NV {
        resid[i] = (0..NV).map(|k| m[i][k] * (vp[k] - v[k]) / dt).sum::<f64>() + bias[i];
    }
    for leg in 0..4 {
        let (i, side, r) = (6 + 3 * leg, t.side[leg], st.ratio[leg]);
        let j = 3 * leg;
        resid[i] -= tau[j];
        resid[i + 1] -= tau[j + 1] - side * tau[j + 2];
        resid[i + 2] -= tau[j + 2] / r;
    }
    let worst = resid.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    let scale = tau.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    println!(
        "implicit step: equation of motion residual {worst:.1e} (torques up to {scale:.3} N·m), \
         reported torque error {terr:.1e}"
    );
    assert!(worst < 1e-10 * scale.max(1.0), "{resid:?}");
    assert!(terr < 1e-12, "{got:?} vs {tau:?}");
}

/// The one-joint rig: the FR coxa servo turns its link about +x; the trunk is 10⁶ times heavier
/// and the femur and tibia links 10⁹ times lighter, gravity is off and the feet are far from
/// the ground, so the coxa is one joint of constant inertia I (its link and the rotor).
fn one_joint(robot: &RobotModel) -> (TreeModel, [f64; NQ], f64) {
    let mut p = TreeParams::from_world(&WorldParams::new(robot));
    p.gravity = [0.0; 3];
    p.mass_scale[0] = 1e6;
    for leg in 0..4 {
        p.mass_scale[2 + 3 * leg] = 1e-9;
        p.mass_scale[3 + 3 * leg] = 1e-9;
    }
    let t = build(robot, &p);
    let q = t.standing_q(robot, 10.0);
    let kin = Kinematics::new(&t, &q, &[0.0; NV]);
    let Ok(arm) = ArmatureTerms::new(&t, &q, &[0.0; NV]) else {
        panic!("armature");
    };
    let Ok(f) = Ltdl::factor(&mass_matrix(&t, &kin, &arm), &t.dof_parent) else {
        panic!("factor");
    };
    let mut e = [0.0; NV];
    e[6] = 1.0;
    // The coxa's inertia with everything else free: 1/(M⁻¹)₆₆.
    let inertia = 1.0 / f.solve(&e)[6];
    (t, q, inertia)
}

/// θ(t) − θ* of I·θ̈ = −kp·(θ − θ*) − kd·θ̇ from θ − θ* = x0 at rest.
fn exact(inertia: f64, kp: f64, kd: f64, x0: f64, t: f64) -> f64 {
    let a = -kd / (2.0 * inertia);
    let disc = a * a - kp / inertia;
    if disc < 0.0 {
        let wd = (-disc).sqrt();
        x0 * (a * t).exp() * ((wd * t).cos() - a / wd * (wd * t).sin())
    } else {
        let (s1, s2) = (a + disc.sqrt(), a - disc.sqrt());
        x0 * (s2 * (s1 * t).exp() - s1 * (s2 * t).exp()) / (s2 - s1)
    }
}

struct Response {
    /// The largest |θ − θ_exact| over the run (rad).
    error: f64,
    /// The largest |θ − θ*| over the last 0.1 s (rad).
    tail: f64,
    /// The largest |θ − θ*| over the run (rad).
    peak: f64,
    /// Whether every step integrated the coxa implicitly.
    all_implicit: bool,
    /// The step error, if the state blew up.
    failed: Option<String>,
}

/// The coxa's response to a 0.01 rad target step over `seconds` at `dt`.
fn respond(p: ServoParams, mode: PdIntegration, dt: f64, seconds: f64) -> Response {
    let robot = RobotModel::default();
    let (t, q, inertia) = one_joint(&robot);
    let (kp, kd) = (p.kp, p.kd);
    let mut sv = servos(&t, p, mode, &q);
    let mut targets: [f64; 12] = std::array::from_fn(|j| sv.bank().active_targets()[j]);
    let step = 0.01;
    targets[0] += step;
    sv.reset(&targets);
    let mut s = stepper(t, &robot, dt, &q);
    let n = (seconds / dt).round() as usize;
    let mut out = Response {
        error: 0.0,
        tail: 0.0,
        peak: 0.0,
        all_implicit: true,
        failed: None,
    };
    for i in 1..=n {
        if let Err(e) = s.step_with_servos(&[0.0; NV], &mut sv) {
            out.failed = Some(format!("step {i}: {e}"));
            break;
        }
        out.all_implicit &= sv.implicit()[0];
        let x = s.q()[7] - targets[0];
        out.error = out
            .error
            .max((x - exact(inertia, kp, kd, -step, i as f64 * dt)).abs());
        out.peak = out.peak.max(x.abs());
        if (i as f64) * dt > seconds - 0.1 {
            out.tail = out.tail.max(x.abs());
        }
    }
    out
}

/// (a) A single joint's PD step response: the implicit scheme matches the exact solution of
/// the linear system within O(dt), and at 20 ms it still settles while the explicit law blows
/// up (with the servo's torque bounds it is thrown into a large swing; with the bounds lifted
/// it diverges).
#[test]
fn a_single_joint_step_response_is_first_order_and_stable_at_20_ms() {
    let robot = RobotModel::default();
    let (_, _, inertia) = one_joint(&robot);
    let p = servo_params(&robot);
    let wn = (p.kp / inertia).sqrt();
    println!(
        "one joint: I = {inertia:.4e} kg·m², ω_n = {wn:.1} rad/s, ζ = {:.3}",
        p.kd / (2.0 * (p.kp * inertia).sqrt())
    );
    let mut errors = Vec::new();
    for dt in [1e-3, 5e-4, 2.5e-4] {
        let imp = respond(p.clone(), IMPLICIT, dt, 0.3);
        let exp = respond(p.clone(), EXPLICIT, dt, 0.3);
        println!(
            "dt {:.2} ms: max |θ − exact| implicit {:.3e} rad, explicit {:.3e} rad (step 0.01 rad)",
            dt * 1e3,
            imp.error,
            exp.error
        );
        assert!(imp.failed.is_none() && imp.all_implicit, "{:?}", imp.failed);
        errors.push(imp.error);
    }
    for w in errors.windows(2) {
        let ratio = w[1] / w[0];
        assert!(
            (0.4..0.6).contains(&ratio),
            "error ratio {ratio} for dt halved"
        );
    }
    assert!(errors[0] < 0.1 * 0.01, "{errors:?}");

    let mut unbounded = p.clone();
    unbounded.stall_torque = 1e9;
    unbounded.no_load_speed = 1e9;
    for (name, params) in [("servo bounds", p.clone()), ("no bounds", unbounded)] {
        let imp = respond(params.clone(), IMPLICIT, 0.02, 1.0);
        let exp = respond(params, EXPLICIT, 0.02, 1.0);
        println!(
            "dt 20 ms, {name}: implicit peak {:.3e} rad, last 0.1 s {:.3e} rad; explicit peak \
             {:.3e} rad, last 0.1 s {:.3e} rad, {}",
            imp.peak,
            imp.tail,
            exp.peak,
            exp.tail,
            exp.failed.as_deref().unwrap_or("no step error")
        );
        assert!(imp.failed.is_none(), "{:?}", imp.failed);
        assert!(
            imp.peak <= 0.01 + 1e-12 && imp.tail < 1e-4,
            "implicit at 20 ms"
        );
        assert!(
            exp.failed.is_some() || exp.peak > 10.0 * 0.01,
            "the explicit law does not blow up at 20 ms"
        );
    }
}

#[derive(Debug, Default)]
struct Standing {
    /// The largest trunk height change after the settling (m).
    height: f64,
    /// The largest horizontal foot displacement after the settling (m).
    slip: f64,
    /// The deepest foot penetration (m).
    penetration: f64,
    /// The largest |servo torque| (N·m).
    torque: f64,
    /// The share of servo steps integrated implicitly.
    implicit: f64,
}

/// The Table 5 pose, level, with the lowest foot sphere touching the flat ground.
fn touching(robot: &RobotModel, t: &TreeModel) -> [f64; NQ] {
    let mut q = t.standing_q(robot, 0.0);
    let r = robot.config.legs.foot_radius;
    let kin = Kinematics::new(t, &q, &[0.0; NV]);
    let lowest = (0..4)
        .map(|l| foot_contact_point(t, &kin, &Plane::flat(), r, l).1)
        .fold(f64::INFINITY, f64::min);
    q[2] -= lowest;
    q
}

/// The robot with the world's masses and armature, spawned with the feet touching flat ground
/// and the servos holding the Table 5 pose, settled for 0.5 s and then stood for 5 s.
fn stand(mode: PdIntegration, dt: f64) -> Result<Standing, String> {
    let robot = RobotModel::default();
    let t = build(&robot, &TreeParams::from_world(&WorldParams::new(&robot)));
    let q = touching(&robot, &t);
    let plane = Plane::flat();
    let r = robot.config.legs.foot_radius;
    let mut sv = servos(&t, servo_params(&robot), mode, &q);
    let mut s = stepper(t, &robot, dt, &q);
    let steps = |x: f64| (x / dt).round() as usize;
    let mut out = Standing::default();
    let (mut z0, mut feet0) = (0.0, [[0.0; 2]; 4]);
    let mut implicit = 0;
    for i in 1..=steps(5.5) {
        s.step_with_servos(&[0.0; NV], &mut sv)
            .map_err(|e| format!("step {i}: {e}"))?;
        let kin = s.kinematics();
        let feet = kin.foot_positions(s.model());
        for l in 0..4 {
            let gap = foot_contact_point(s.model(), kin, &plane, r, l).1;
            out.penetration = out.penetration.max(-gap);
        }
        if i == steps(0.5) {
            z0 = s.q()[2];
            feet0 = feet.map(|f| [f.x, f.y]);
        }
        if i > steps(0.5) {
            out.height = out.height.max((s.q()[2] - z0).abs());
            for l in 0..4 {
                let d = (feet[l].x - feet0[l][0]).hypot(feet[l].y - feet0[l][1]);
                out.slip = out.slip.max(d);
            }
            implicit += sv.implicit().iter().filter(|x| **x).count();
        }
        let tau = sv.torques(s.v());
        out.torque = tau.iter().fold(out.torque, |a, x| a.max(x.abs()));
    }
    out.implicit = implicit as f64 / (12 * (steps(5.5) - steps(0.5))) as f64;
    Ok(out)
}

/// (b) Standing on flat ground with the implicit PD at 5 and 10 ms: the trunk height within
/// 5 mm and the feet slipping under 2 mm over 5 s after a 0.5 s settling.
#[test]
fn the_robot_stands_with_the_implicit_pd_at_5_and_10_ms() {
    let stall = robot_stall();
    for dt in [5e-3, 10e-3] {
        for mode in [EXPLICIT, IMPLICIT] {
            let s = stand(mode, dt);
            println!("standing, {mode:?} PD, dt {:.0} ms: {s:?}", dt * 1e3);
            if mode == IMPLICIT {
                let Ok(s) = s else {
                    panic!("implicit at {dt}: {s:?}");
                };
                assert!(s.height < 5e-3, "height {} mm", s.height * 1e3);
                assert!(s.slip < 2e-3, "slip {} mm", s.slip * 1e3);
                assert!(
                    s.penetration < 2e-3,
                    "penetration {} mm",
                    s.penetration * 1e3
                );
                assert!(s.torque <= stall, "{}", s.torque);
            }
        }
    }
}

fn robot_stall() -> f64 {
    RobotModel::default().config.servo.stall_torque
}

fn run(mode: PdIntegration, n: usize) -> ([f64; NQ], GenVec) {
    let robot = RobotModel::default();
    let t = build(&robot, &TreeParams::from_world(&WorldParams::new(&robot)));
    let q = touching(&robot, &t);
    let mut sv = servos(&t, servo_params(&robot), mode, &q);
    let mut s = stepper(t, &robot, 5e-3, &q);
    for _ in 0..n {
        if let Err(e) = s.step_with_servos(&[0.0; NV], &mut sv) {
            panic!("{e}");
        }
    }
    (*s.q(), *s.v())
}

/// (c) Two runs give bit-identical states, and a step with the servos and four contacts
/// allocates nothing.
#[test]
fn servo_steps_are_deterministic_and_do_not_allocate() {
    for mode in [EXPLICIT, IMPLICIT] {
        let a = run(mode, 200);
        let b = run(mode, 200);
        assert!(
            a.0.iter()
                .zip(&b.0)
                .all(|(x, y)| x.to_bits() == y.to_bits())
                && a.1
                    .iter()
                    .zip(&b.1)
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
            "{mode:?}: {a:?} vs {b:?}"
        );
    }
    let robot = RobotModel::default();
    let t = build(&robot, &TreeParams::from_world(&WorldParams::new(&robot)));
    let q = touching(&robot, &t);
    let mut sv = servos(&t, servo_params(&robot), IMPLICIT, &q);
    let mut s = stepper(t, &robot, 5e-3, &q);
    for _ in 0..100 {
        if let Err(e) = s.step_with_servos(&[0.0; NV], &mut sv) {
            panic!("{e}");
        }
    }
    let targets: [f64; 12] = std::array::from_fn(|j| sv.bank().active_targets()[j]);
    let before = counting_alloc::allocations();
    for _ in 0..10 {
        if sv.command(&targets).is_err() || s.step_with_servos(&[0.0; NV], &mut sv).is_err() {
            panic!("step failed");
        }
    }
    let after = counting_alloc::allocations();
    assert!(s.contacts().active.iter().all(|a| *a), "{:?}", s.contacts());
    assert_eq!(after - before, 0, "allocations in 10 steps");
}

/// The servo angles, speeds, explicit torques and their generalized forces equal the rapier
/// world's at the start of its last physics step (0.1 s after its spawn, moving).
#[test]
fn explicit_servos_match_the_rapier_world() {
    let robot = RobotModel::default();
    let wp = WorldParams::new(&robot);
    let Ok(mut w) = RobotWorld::new(&robot, wp.clone()) else {
        panic!("the world builds");
    };
    let targets = w.servo_angles();
    for _ in 0..20 {
        if let Err(e) = w.step_physics() {
            panic!("{e}");
        }
    }
    let t = build(&robot, &TreeParams::from_world(&wp));
    let mut q = t.standing_q(&robot, 0.2);
    q[7..].copy_from_slice(&w.joint_positions());
    let mut v = [0.0; NV];
    v[6..].copy_from_slice(&w.joint_velocities());
    let Ok(mut sv) = TreeServos::new(servo_params(&robot), EXPLICIT, &targets) else {
        panic!("servos");
    };
    let Ok(arm) = ArmatureTerms::new(&t, &q, &v) else {
        panic!("armature");
    };
    let (mut h, mut rhs) = ([[0.0; NV]; NV], [0.0; NV]);
    if let Err(e) = sv.load(&t, &q, &v, &arm, wp.dt, &mut h, &mut rhs) {
        panic!("{e}");
    }
    let worst = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
    };
    let st = sv.state();
    let e = [
        worst(&st.angle, &w.servo_angles()),
        worst(&st.speed, &w.servo_velocities()),
        worst(&sv.torques(&v), &w.servo_torques()),
        worst(&rhs[6..], &w.joint_torques()),
    ];
    let speed = w
        .servo_velocities()
        .iter()
        .fold(0.0_f64, |m, x| m.max(x.abs()));
    println!(
        "against the rapier world (servo speeds up to {speed:.3} rad/s): angle {:.1e} rad, \
         speed {:.1e} rad/s, torque {:.1e} N·m, joint torque {:.1e} N·m",
        e[0], e[1], e[2], e[3]
    );
    assert!(speed > 0.01, "the world is at rest");
    assert!(e.iter().all(|x| *x < 1e-9), "{e:?}");
    assert!(
        h.iter().flatten().all(|x| *x == 0.0),
        "the explicit law adds to M"
    );
}

/// The drop (m) and the command's swing (rad) of the saturation test.
const DROP: f64 = 0.05;
const AMP: f64 = 0.3;

/// (d) Servos driven hard into saturation (the robot dropped 5 cm onto flat ground, its
/// commands flipping ±0.3 rad about the standing pose every 0.2 s, half strength on the
/// front-left leg) never apply or report a torque beyond their
/// bounds at the start-of-step speed, with the implicit PD at 5 and 10 ms: an implicit servo
/// whose τ⁺ leaves them is re-solved explicit at the bound. The re-solve path is exercised.
#[test]
fn a_saturated_implicit_servo_never_exceeds_its_bounds() {
    let robot = RobotModel::default();
    for dt in [5e-3, 10e-3] {
        let t = build(&robot, &TreeParams::from_world(&WorldParams::new(&robot)));
        let mut q = touching(&robot, &t);
        q[2] += DROP;
        let mut strength = [1.0; 12];
        strength[..3].copy_from_slice(&[0.5; 3]);
        let mut sv = match servos(&t, servo_params(&robot), IMPLICIT, &q).with_strength(&strength) {
            Ok(s) => s,
            Err(e) => panic!("strength: {e}"),
        };
        let mut s = stepper(t, &robot, dt, &q);
        let (mut forced, mut worst) = (0, 0.0_f64);
        for i in 0..(1.0 / dt).round() as usize {
            // Every 0.2 s the command flips by ±0.8 rad about the standing targets.
            let sign = if ((i as f64 * dt / 0.2) as usize).is_multiple_of(2) {
                1.0
            } else {
                -1.0
            };
            let base = servos(s.model(), servo_params(&robot), IMPLICIT, &q);
            let cmd: [f64; 12] =
                std::array::from_fn(|j| base.bank().active_targets()[j] + sign * AMP);
            if let Err(e) = sv.command(&cmd) {
                panic!("{e}");
            }
            if let Err(e) = s.step_with_servos(&[0.0; NV], &mut sv) {
                panic!("dt {dt} step {i}: {e}");
            }
            forced += sv.forced().iter().filter(|f| **f).count();
            let tau = sv.torques(s.v());
            for (j, &x) in tau.iter().enumerate() {
                let Some([lo, hi]) = sv.bank().torque_bounds(j, sv.state().speed[j]) else {
                    panic!("servo {j}");
                };
                assert!(
                    (lo..=hi).contains(&x),
                    "dt {dt} step {i} servo {j}: {x} outside [{lo}, {hi}]"
                );
                worst = worst.max(x.abs() / (strength[j] * robot_stall()));
            }
        }
        println!(
            "dt {:.0} ms: {forced} servo-steps forced, |τ|/stall ≤ {worst}",
            dt * 1e3
        );
        assert!(forced > 0, "the re-solve never ran at {dt}");
    }
}
