//! The `tree` stepper and foot contacts: the exponential-map integration, the contact Jacobian
//! against the foot velocities, the robot held by a stiff joint PD settling on flat ground,
//! friction on a slope (holds at μ = 1, slides at μ = 0.05), no impulse above the ground,
//! bit-identical reruns, no heap allocation per step, and the stepper's kept kinematics
//! following every change of the state.

use irondog_core::RobotModel;
use irondog_sim::WorldParams;
use irondog_sim::rng::Rng;
use irondog_sim::tree::contact::{foot_contact_point, point_jacobian_row};
use irondog_sim::tree::model::GenVec;
use irondog_sim::tree::spatial::{Vec3, rotation};
use irondog_sim::tree::step::integrate;
use irondog_sim::tree::{
    ContactParams, Kinematics, NQ, NV, Plane, TreeModel, TreeParams, TreeStepper,
};

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

/// The step (s).
const DT: f64 = 1e-3;
/// The test's joint PD: stiffness (N·m/rad) and damping (N·m·s/rad).
const KP: f64 = 100.0;
const KD: f64 = 1.0;

/// The robot model, the tree with the world's masses and armature, and the standing joints.
fn robot() -> (RobotModel, TreeModel) {
    let robot = RobotModel::default();
    let params = TreeParams::from_world(&WorldParams::new(&robot));
    let Ok(t) = TreeModel::new(&robot, &params) else {
        panic!("the tree builds");
    };
    (robot, t)
}

/// The standing pose with the trunk's z axis along the plane's normal (tilted about y), placed
/// so that the lowest foot sphere is `clearance` (m) above `plane`.
fn spawn(robot: &RobotModel, t: &TreeModel, plane: &Plane, clearance: f64) -> [f64; NQ] {
    let mut q = t.standing_q(robot, 0.0);
    // The rotation about y that takes z to the normal: angle atan2(n_x, n_z).
    let half = 0.5 * plane.normal.x.atan2(plane.normal.z);
    q[3] = half.cos();
    q[5] = half.sin();
    q[0] = plane.point.x;
    q[1] = plane.point.y;
    q[2] = plane.point.z;
    let kin = Kinematics::new(t, &q, &[0.0; NV]);
    let r = robot.config.legs.foot_radius;
    let lowest = (0..4)
        .map(|l| foot_contact_point(t, &kin, plane, r, l).1)
        .fold(f64::INFINITY, f64::min);
    for (x, n) in q.iter_mut().zip(plane.normal.iter()) {
        *x += n * (clearance - lowest);
    }
    q
}

/// τ = kp·(q* − q) − kd·q̇ on the joints, zero on the trunk.
fn pd(stand: &[f64; NQ], q: &[f64; NQ], v: &GenVec) -> GenVec {
    let mut tau = [0.0; NV];
    for j in 0..12 {
        tau[6 + j] = KP * (stand[7 + j] - q[7 + j]) - KD * v[6 + j];
    }
    tau
}

fn stepper(plane: Plane, friction: f64, clearance: f64) -> (RobotModel, TreeStepper, [f64; NQ]) {
    let (robot, t) = robot();
    let q = spawn(&robot, &t, &plane, clearance);
    let params = ContactParams {
        friction,
        ..ContactParams::new(&robot)
    };
    let Ok(s) = TreeStepper::new(t, plane, params, DT, &q) else {
        panic!("the stepper builds");
    };
    (robot, s, q)
}

fn step_pd(s: &mut TreeStepper, stand: &[f64; NQ]) {
    let tau = pd(stand, s.q(), s.v());
    if let Err(e) = s.step(&tau) {
        panic!("step failed: {e}");
    }
}

fn foot_centres(s: &TreeStepper) -> [Vec3; 4] {
    s.kinematics().foot_positions(s.model())
}

/// The deepest penetration of a foot sphere at `kin` (m, ≥ 0).
fn penetration(s: &TreeStepper, kin: &Kinematics, radius: f64) -> f64 {
    let plane = s.contact_solver().plane();
    (0..4)
        .map(|l| -foot_contact_point(s.model(), kin, plane, radius, l).1)
        .fold(0.0, f64::max)
}

#[test]
fn the_orientation_is_integrated_by_the_exponential_map() {
    let mut q = [0.0; NQ];
    let axis = Vec3::new(1.0, -2.0, 0.5).normalize();
    // Start rotated, then turn 1.3 rad about the body-frame axis in one step of 0.5 s.
    let start = rotation(&Vec3::new(0.0, 1.0, 1.0).normalize(), 0.7);
    let quat = nalgebra::UnitQuaternion::from_matrix(&start);
    q[3] = quat.w;
    q[4] = quat.i;
    q[5] = quat.j;
    q[6] = quat.k;
    let mut v = [0.0; NV];
    v[0] = 0.3;
    v[3] = axis.x * 2.6;
    v[4] = axis.y * 2.6;
    v[5] = axis.z * 2.6;
    let out = integrate(&q, &v, 0.5);
    let expected = start * rotation(&axis, 1.3);
    let got = irondog_sim::tree::kinematics::trunk_rotation(&out);
    let err = (got - expected).abs().max();
    // The trunk origin moves by the start-of-step world velocity R·v_b.
    let p = start * Vec3::new(0.15, 0.0, 0.0);
    let perr = (Vec3::new(out[0], out[1], out[2]) - p).norm();
    println!("exponential map: rotation error {err:.1e}, position error {perr:.1e}");
    assert!(err < 1e-14 && perr < 1e-15, "{err} {perr}");
}

#[test]
fn the_contact_jacobian_gives_the_contact_point_velocity() {
    let (robot, t) = robot();
    let mut rng = Rng::new(3);
    let plane = Plane::slope(0.3);
    let (t1, t2) = plane.tangents();
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let mut q = t.standing_q(&robot, 0.2);
        for x in &mut q[3..7] {
            *x = rng.normal();
        }
        for x in &mut q[7..] {
            *x += rng.range(-0.3, 0.3);
        }
        let v: GenVec = std::array::from_fn(|_| rng.normal());
        let kin = Kinematics::new(&t, &q, &v);
        for leg in 0..4 {
            let (p, _) = foot_contact_point(&t, &kin, &plane, 0.01, leg);
            // The velocity of the tibia's material point at p.
            let b = 3 * (leg + 1);
            let local = kin.rot[b].tr_mul(&(p - kin.pos[b]));
            let vb = kin.vel[b];
            let pd = kin.rot[b] * (vb.v + vb.w.cross(&local));
            for d in [plane.normal, t1, t2] {
                let row = point_jacobian_row(&t, &kin, leg, &p, &d);
                let jv: f64 = row.iter().zip(&v).map(|(a, b)| a * b).sum();
                worst = worst.max((jv - d.dot(&pd)).abs());
            }
        }
    }
    println!("contact Jacobian: worst |J·v − n·ṗ| {worst:.1e} m/s");
    assert!(worst < 1e-12, "{worst}");
}

/// (a) Dropped 5 mm onto flat ground, held by the PD: 2 s at 1 ms. The soft feet overshoot
/// their resting depth in the landing; the bars (as the standing check's) are from 0.5 s on.
#[test]
fn the_held_robot_dropped_on_flat_ground_settles() {
    let (robot, mut s, stand) = stepper(Plane::flat(), 1.0, 5e-3);
    let r = robot.config.legs.foot_radius;
    let steps = |t: f64| (t / DT).round() as usize;
    let (mut max_pen, mut landing_pen) = (0.0_f64, 0.0_f64);
    let mut start = [Vec3::zeros(); 4];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut max_slip: f64 = 0.0;
    let (mut iterations, mut sweeps, mut capped) = (0, 0, 0);
    let mut capped_span = (usize::MAX, 0);
    for i in 0..steps(2.0) {
        step_pd(&mut s, &stand);
        iterations = iterations.max(s.contacts().iterations);
        sweeps += s.contacts().iterations;
        if s.contacts().iterations >= s.contact_solver().params().max_iterations {
            capped += 1;
            capped_span = (capped_span.0.min(i), capped_span.1.max(i));
        }
        let kin = s.kinematics();
        let pen = penetration(&s, kin, r);
        if i + 1 > steps(0.5) {
            max_pen = max_pen.max(pen);
        } else {
            landing_pen = landing_pen.max(pen);
        }
        let now = kin.foot_positions(s.model());
        if i + 1 == steps(0.5) {
            start = now;
        }
        if i + 1 > steps(0.5) {
            for l in 0..4 {
                max_slip = max_slip.max((now[l].xy() - start[l].xy()).norm());
            }
        }
        if i + 1 > steps(1.0) {
            lo = lo.min(s.q()[2]);
            hi = hi.max(s.q()[2]);
        }
    }
    let c = s.contacts();
    let normal: f64 = c.impulse.iter().map(|i| i[0]).sum::<f64>() / DT;
    let weight = s.model().total_mass * 9.81;
    println!(
        "flat drop: trunk height {:.4} m, range over the last 1 s {:.4} mm, penetration max {:.4} mm after 0.5 s \
         ({:.4} mm in the landing), \
         foot slip after 0.5 s max {:.4} mm, normal force {normal:.3} N (weight {weight:.3} N), \
         sweeps per step: mean {:.1}, most {iterations}, {capped} steps at the cap (steps {} to {})",
        s.q()[2],
        (hi - lo) * 1e3,
        max_pen * 1e3,
        landing_pen * 1e3,
        max_slip * 1e3,
        sweeps as f64 / steps(2.0) as f64,
        capped_span.0,
        capped_span.1
    );
    assert!(c.active.iter().all(|a| *a), "{c:?}");
    assert!(hi - lo < 1e-3, "height range {} mm", (hi - lo) * 1e3);
    assert!(max_pen < 2e-3, "penetration {} mm", max_pen * 1e3);
    assert!(max_slip < 2e-3, "slip {} mm", max_slip * 1e3);
    assert!(
        (normal - weight).abs() < 1e-3 * weight,
        "{normal} vs {weight}"
    );
}

/// The soft contact's law (`ContactParams::stiffness`): settled on flat ground, each foot stands
/// F/k deep under its normal force F; with k = ∞ (rigid) it stands on the surface.
#[test]
fn a_soft_foot_at_rest_stands_its_load_over_the_stiffness_deep() {
    for stiffness in [6000.0, 30000.0, f64::INFINITY] {
        let (robot, t) = robot();
        let q = spawn(&robot, &t, &Plane::flat(), 1e-3);
        let params = ContactParams {
            stiffness,
            ..ContactParams::new(&robot)
        };
        let Ok(mut s) = TreeStepper::new(t, Plane::flat(), params, DT, &q) else {
            panic!("the stepper builds");
        };
        for _ in 0..2000 {
            step_pd(&mut s, &q);
        }
        let c = *s.contacts();
        let kin = s.kinematics();
        let r = robot.config.legs.foot_radius;
        for leg in 0..4 {
            let depth = -foot_contact_point(s.model(), kin, &Plane::flat(), r, leg).1;
            let force = c.impulse[leg][0] / DT;
            let expected = force / stiffness;
            println!(
                "k {stiffness} N/m, leg {leg}: normal force {force:.3} N, depth {:.4} mm (F/k {:.4} mm)",
                depth * 1e3,
                expected * 1e3
            );
            assert!(force > 2.0, "leg {leg} carries {force} N");
            assert!(
                (depth - expected).abs() < 1e-3 * expected.max(1e-6),
                "leg {leg}: depth {depth} m against F/k = {expected} m"
            );
        }
    }
}

/// The feet's largest travel (m) over `seconds` after a 0.2 s landing on a 5° slope, and the
/// trunk's mean acceleration along the slope over that time (m/s², uphill positive).
fn slope_travel(friction: f64, seconds: f64) -> (f64, f64) {
    let plane = Plane::slope(5f64.to_radians());
    let (_, mut s, stand) = stepper(plane, friction, 1e-3);
    let steps = |t: f64| (t / DT).round() as usize;
    for _ in 0..steps(0.2) {
        step_pd(&mut s, &stand);
    }
    let start = foot_centres(&s);
    // The trunk is tilted with the slope: its body x axis points uphill.
    let v0 = s.v()[0];
    for _ in 0..steps(seconds) {
        step_pd(&mut s, &stand);
    }
    let end = foot_centres(&s);
    let travel = (0..4)
        .map(|l| (end[l] - start[l]).norm())
        .fold(0.0, f64::max);
    (travel, (s.v()[0] - v0) / seconds)
}

/// (b) On a 5° slope (tan 5° = 0.087) the robot holds at μ = 1 and slides at μ = 0.05, at
/// Coulomb's acceleration g·(sin 5° − μ·cos 5°) = 0.367 m/s².
#[test]
fn friction_holds_on_a_slope_and_slides_beyond_its_limit() {
    let (grippy, _) = slope_travel(1.0, 0.5);
    let (slippery, acc) = slope_travel(0.05, 0.5);
    let (sn, cs) = 5f64.to_radians().sin_cos();
    let expected = 9.81 * (sn - 0.05 * cs);
    println!(
        "5° slope, feet travel over 0.5 s: μ 1 {:.4} mm, μ 0.05 {:.1} mm; sliding acceleration \
         {:.4} m/s² (Coulomb: {expected:.4})",
        grippy * 1e3,
        slippery * 1e3,
        -acc
    );
    assert!(grippy < 1e-3, "{grippy}");
    assert!(slippery > 0.04, "{slippery}");
    assert!(
        (-acc - expected).abs() < 0.02 * expected,
        "{acc} vs {expected}"
    );
}

/// (c) No impulse while the feet are above the ground: in free fall from 5 cm, the trunk falls
/// at g exactly; 1 mm above at rest (within the margin) the contacts are active but push not.
#[test]
fn no_impulse_above_the_ground() {
    let (_, mut s, stand) = stepper(Plane::flat(), 1.0, 0.05);
    let n = 50;
    for _ in 0..n {
        step_pd(&mut s, &stand);
        let c = s.contacts();
        assert!(c.active.iter().all(|a| !a), "{c:?}");
        assert!(c.impulse.iter().flatten().all(|x| *x == 0.0), "{c:?}");
    }
    let vz = s.v()[2];
    let err = (vz + 9.81 * DT * n as f64).abs();
    println!("free fall: trunk vz {vz:.6} m/s after {n} steps, error {err:.1e}");
    assert!(err < 1e-9, "{err}");

    let (_, mut s, stand) = stepper(Plane::flat(), 1.0, 1e-3);
    step_pd(&mut s, &stand);
    let c = *s.contacts();
    println!("1 mm above: {c:?}");
    assert!(c.active.iter().all(|a| *a), "{c:?}");
    assert!(c.impulse.iter().flatten().all(|x| *x == 0.0), "{c:?}");
}

fn run(seconds: f64) -> ([f64; NQ], GenVec) {
    let (_, mut s, stand) = stepper(Plane::slope(0.05), 0.5, 2e-3);
    for _ in 0..(seconds / DT).round() as usize {
        step_pd(&mut s, &stand);
    }
    (*s.q(), *s.v())
}

/// (d) Two runs with contacts are bit-identical.
#[test]
fn runs_are_bit_identical() {
    let (qa, va) = run(0.3);
    let (qb, vb) = run(0.3);
    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&qa), bits(&qb));
    assert_eq!(bits(&va), bits(&vb));
}

/// The kinematics the stepper keeps are those of its state after a step, a pushed velocity, a
/// new state and a fixed trunk.
#[test]
fn the_kept_kinematics_follow_every_change_of_the_state() {
    let (_, mut s, stand) = stepper(Plane::flat(), 0.5, 2e-3);
    let fresh = |s: &TreeStepper| Kinematics::new(s.model(), s.q(), s.v());
    let check = |s: &TreeStepper, after: &str| {
        assert!(
            *s.kinematics() == fresh(s),
            "the kinematics are stale after {after}"
        );
    };
    check(&s, "the build");
    for _ in 0..20 {
        step_pd(&mut s, &stand);
    }
    check(&s, "steps");
    let mut dv = [0.0; NV];
    dv[0] = 0.3;
    dv[5] = -0.7;
    dv[9] = 2.0;
    s.add_velocity_unchecked(&dv);
    check(&s, "a pushed velocity");
    let (mut q, v) = (*s.q(), *s.v());
    q[2] += 0.01;
    q[8] -= 0.2;
    if let Err(e) = s.set_state(&q, &v) {
        panic!("set_state failed: {e}");
    }
    check(&s, "set_state");
    s.set_fixed_trunk(true);
    check(&s, "fixing the trunk");
}

/// (e) A step with four feet in contact allocates nothing.
#[test]
fn a_step_does_not_allocate() {
    let (_, mut s, stand) = stepper(Plane::flat(), 1.0, 0.0);
    for _ in 0..20 {
        step_pd(&mut s, &stand);
    }
    let before = counting_alloc::allocations();
    for _ in 0..100 {
        let tau = pd(&stand, s.q(), s.v());
        if s.step(&tau).is_err() {
            panic!("step failed");
        }
    }
    let after = counting_alloc::allocations();
    assert!(s.contacts().active.iter().all(|a| *a));
    assert_eq!(after - before, 0, "heap allocations in 100 steps");
}

/// Sliding diagonally at μ = 0.2, each foot's friction impulse lies on the Coulomb disc's edge
/// and opposes its slip velocity (maximal dissipation).
#[test]
fn sliding_friction_opposes_the_slip_on_the_disc_edge() {
    let (robot, mut s, stand) = stepper(Plane::flat(), 0.2, 0.0);
    let r = robot.config.legs.foot_radius;
    for _ in 0..50 {
        step_pd(&mut s, &stand);
    }
    let mut v = *s.v();
    v[0] += 0.4;
    v[1] += 0.25;
    let q = *s.q();
    if s.set_state(&q, &v).is_err() {
        panic!("set_state");
    }
    step_pd(&mut s, &stand);
    let c = *s.contacts();
    // The contact velocities J(q)·v⁺ of the solve (at the start-of-step configuration).
    let kin = Kinematics::new(s.model(), &q, s.v());
    let plane = Plane::flat();
    let (t1, t2) = plane.tangents();
    let (mut worst_edge, mut worst_angle): (f64, f64) = (0.0, 0.0);
    for leg in 0..4 {
        assert!(c.active[leg], "{c:?}");
        let (p, _) = foot_contact_point(s.model(), &kin, &plane, r, leg);
        let slip = [t1, t2].map(|d| {
            let row = point_jacobian_row(s.model(), &kin, leg, &p, &d);
            row.iter().zip(s.v()).map(|(a, b)| a * b).sum::<f64>()
        });
        let [ln, la, lb] = c.impulse[leg];
        let edge = (la.hypot(lb) - 0.2 * ln).abs() / (0.2 * ln);
        let cos = -(la * slip[0] + lb * slip[1]) / (la.hypot(lb) * slip[0].hypot(slip[1]));
        worst_edge = worst_edge.max(edge);
        worst_angle = worst_angle.max(cos.clamp(-1.0, 1.0).acos());
        println!(
            "leg {leg}: slip ({:.4}, {:.4}) m/s, impulse n {ln:.3e} t ({la:.3e}, {lb:.3e}) N·s",
            slip[0], slip[1]
        );
    }
    println!(
        "sliding: |λt|/(μ·λn) − 1 worst {worst_edge:.1e}, angle(−λt, slip) worst {worst_angle:.1e} rad"
    );
    assert!(worst_edge < 1e-9, "{worst_edge}");
    assert!(worst_angle < 1e-6, "{worst_angle}");
}

/// Bad parameters and states are errors that name the argument, and leave the state as it was.
#[test]
fn bad_input_is_an_error_naming_it() {
    let (robot, t) = robot();
    let q = t.standing_q(&robot, 0.3);
    let params = ContactParams::new(&robot);
    let message = |r: irondog_sim::Result<TreeStepper>| match r {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    let e = message(TreeStepper::new(t.clone(), Plane::flat(), params, 0.0, &q));
    assert!(e.contains("dt") && e.contains("got 0"), "{e}");
    let bad = ContactParams {
        friction: -1.0,
        ..params
    };
    let e = message(TreeStepper::new(t.clone(), Plane::flat(), bad, DT, &q));
    assert!(e.contains("friction") && e.contains("got -1"), "{e}");
    for (bad, name) in [
        (
            ContactParams {
                stiffness: 0.0,
                ..params
            },
            "stiffness",
        ),
        (
            ContactParams {
                damping_ratio: -1.0,
                ..params
            },
            "damping_ratio",
        ),
    ] {
        let e = message(TreeStepper::new(t.clone(), Plane::flat(), bad, DT, &q));
        assert!(e.contains(name) && e.contains("expected"), "{e}");
    }
    let e = match Plane::new(Vec3::zeros(), Vec3::zeros()) {
        Ok(_) => panic!("accepted a zero normal"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("plane") && e.contains("normal"), "{e}");
    let Ok(mut s) = TreeStepper::new(t, Plane::flat(), params, DT, &q) else {
        panic!("the stepper builds");
    };
    let mut nan = q;
    nan[9] = f64::NAN;
    let e = match s.set_state(&nan, &[0.0; NV]) {
        Ok(()) => panic!("accepted NaN"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("q[9]"), "{e}");
    assert_eq!(s.q(), &q);
}
