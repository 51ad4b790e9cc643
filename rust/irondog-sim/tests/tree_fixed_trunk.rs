//! The fixed trunk on the tree engine (`WorldParams::fixed_trunk`,
//! `TreeStepper::set_fixed_trunk`): (a) the trunk's pose and velocity stay exactly fixed under
//! servo motion and pushes; (b) the joint accelerations are the dense solve of the 12×12 joint
//! block of M; (c) a leg swing tracks as on the rapier world's fixed trunk; (d) under a trunk
//! fixed low, the ground stops a foot pushed into it; (e) a fixed trunk's box pushed by the
//! ground is an error, the state unchanged; (f) reruns are bit-identical.
#![allow(
    clippy::needless_range_loop,
    reason = "matrix checks index rows and columns"
)]

use irondog_core::RobotModel;
use irondog_core::config::EngineKind;
use irondog_core::names::Leg;
use irondog_sim::rng::Rng;
use irondog_sim::tree::crba::mass_matrix;
use irondog_sim::tree::model::{BASE_DOFS, GenVec};
use irondog_sim::tree::rnea::bias_forces;
use irondog_sim::tree::{
    ArmatureTerms, ContactParams, Kinematics, NQ, NV, PdIntegration, Plane, TreeModel, TreeParams,
    TreeStepper,
};
use irondog_sim::{Error, Physics, Result, World, WorldParams};
use nalgebra::{SMatrix, SVector};

/// The FL leg's coxa, femur and knee, `JOINT_NAMES` order.
const FL_COXA: usize = 3;
const FL_FEMUR: usize = 4;
const FL_KNEE: usize = 5;

/// A fixed-trunk world on `engine`, the lowest foot `clearance` (m) above flat ground.
fn params(m: &RobotModel, engine: EngineKind, clearance: f64) -> WorldParams {
    let mut p = WorldParams::new(m);
    p.engine = engine;
    p.fixed_trunk = true;
    p.clearance = clearance;
    p
}

fn tree_state(w: &World) -> ([f64; NQ], GenVec) {
    let Some(t) = w.as_tree() else {
        panic!("a tree world");
    };
    (*t.stepper().q(), *t.stepper().v())
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// (a) Over 2 s of every servo swinging (and a push), the trunk's pose stays bit-identical to
/// the spawn and its velocity exactly zero, at every physics step; the legs move.
#[test]
fn the_fixed_trunk_keeps_its_pose_and_zero_velocity_under_servo_motion() -> Result<()> {
    let m = RobotModel::default();
    let mut w = World::new(&m, params(&m, EngineKind::Tree, 0.1))?;
    let (q0, v0) = tree_state(&w);
    assert!(v0[..BASE_DOFS].iter().all(|x| *x == 0.0));
    let (pos0, quat0) = (w.trunk_position(), w.trunk_quaternion());
    let stand = w.joint_positions();
    let dt = w.params().control_dt;
    let mut moved: f64 = 0.0;
    for k in 0..(2.0 / dt).round() as usize {
        let t = k as f64 * dt;
        let mut q = stand;
        for (j, x) in q.iter_mut().enumerate() {
            let amp = if j % 3 == 0 { 0.15 } else { 0.3 };
            *x += amp * (2.0 * std::f64::consts::PI * 1.5 * t + j as f64).sin();
        }
        if k == 50 {
            w.apply_push([0.5, -0.3])?;
        }
        w.command_joints(&q)?;
        for _ in 0..w.substeps() {
            w.step_physics()?;
            let (q, v) = tree_state(&w);
            assert_eq!(
                bits(&q[..7]),
                bits(&q0[..7]),
                "the trunk's pose at {} s",
                w.time()
            );
            assert!(
                v[..BASE_DOFS].iter().all(|x| *x == 0.0),
                "the trunk's velocity at {} s: {:?}",
                w.time(),
                &v[..BASE_DOFS]
            );
        }
        assert_eq!(bits(&w.trunk_position()), bits(&pos0));
        assert_eq!(bits(&w.trunk_quaternion()), bits(&quat0));
        assert_eq!(w.trunk_linvel(), [0.0; 3]);
        assert_eq!(w.trunk_angvel(), [0.0; 3]);
        for (a, b) in w.joint_positions().iter().zip(&stand) {
            moved = moved.max((a - b).abs());
        }
    }
    println!("the legs swung up to {moved:.3} rad about the standing pose; the trunk stayed put");
    assert!(moved > 0.25, "the legs barely moved: {moved}");
    Ok(())
}

/// (b) From rest and from random joint rates (the trunk at rest), one step under known joint
/// torques (and a trunk wrench, which a fixed trunk ignores) gives the joint accelerations
/// a = M_jj⁻¹·(τ_j − b_j) of the 12×12 joint block of M (armature included) and the joint
/// rows of the bias, to 1e-9 relative; the same step with the trunk free differs by far more.
#[test]
fn the_joint_accelerations_are_the_joint_blocks_dense_solve() -> Result<()> {
    let robot = RobotModel::default();
    let t = TreeModel::new(&robot, &TreeParams::from_world(&WorldParams::new(&robot)))?;
    let q = t.standing_q(&robot, 1.0);
    let dt = 1e-3;
    let mut rng = Rng::new(3);
    for moving in [false, true] {
        let mut v = [0.0; NV];
        if moving {
            for x in &mut v[BASE_DOFS..] {
                *x = rng.range(-2.0, 2.0);
            }
        }
        let mut tau = [0.0; NV];
        for x in &mut tau[..BASE_DOFS] {
            *x = rng.range(-20.0, 20.0);
        }
        for x in &mut tau[BASE_DOFS..] {
            *x = rng.range(-1.0, 1.0);
        }
        let kin = Kinematics::new(&t, &q, &v);
        let arm = ArmatureTerms::new(&t, &q, &v)?;
        let h = mass_matrix(&t, &kin, &arm);
        let b = bias_forces(&t, &kin, &arm);
        let mjj = SMatrix::<f64, 12, 12>::from_fn(|i, j| h[BASE_DOFS + i][BASE_DOFS + j]);
        let rhs = SVector::<f64, 12>::from_fn(|i, _| tau[BASE_DOFS + i] - b[BASE_DOFS + i]);
        let Some(chol) = mjj.cholesky() else {
            panic!("the joint block is positive definite");
        };
        let want = chol.solve(&rhs);
        let scale = want.amax();
        let accel = |fixed: bool| -> Result<[f64; 12]> {
            let mut s =
                TreeStepper::new(t.clone(), Plane::flat(), ContactParams::new(&robot), dt, &q)?;
            s.set_fixed_trunk(fixed);
            s.set_state(&q, &v)?;
            let c = s.step(&tau)?;
            assert!(
                !c.active.iter().any(|a| *a) && !c.limit_active.iter().any(|a| *a),
                "no contact or limit in the step: {c:?}"
            );
            Ok(std::array::from_fn(|j| {
                (s.v()[BASE_DOFS + j] - v[BASE_DOFS + j]) / dt
            }))
        };
        let worst = |a: &[f64; 12]| (0..12).fold(0.0_f64, |e, j| e.max((a[j] - want[j]).abs()));
        let fixed = worst(&accel(true)?) / scale;
        let free = worst(&accel(false)?) / scale;
        println!(
            "{}: joint accelerations up to {scale:.1} rad/s²; fixed trunk vs the joint block's \
             solve {fixed:.1e} relative, a free trunk {free:.2}",
            if moving { "moving" } else { "from rest" }
        );
        assert!(fixed < 1e-9, "{fixed}");
        assert!(
            free > 1e-2,
            "the free trunk's accelerations should differ: {free}"
        );
    }
    Ok(())
}

/// The joint angles after each control step of `seconds` of the FL femur and knee following
/// q_stand + amp·sin(2π·hz·t), the other joints held.
fn swing(w: &mut World, seconds: f64, amp: f64, hz: f64) -> Result<Vec<[f64; 12]>> {
    let stand = w.joint_positions();
    let dt = w.params().control_dt;
    let mut out = Vec::new();
    for k in 0..(seconds / dt).round() as usize {
        let s = (2.0 * std::f64::consts::PI * hz * k as f64 * dt).sin();
        let mut q = stand;
        q[FL_FEMUR] += amp * s;
        q[FL_KNEE] += amp * s;
        w.command_joints(&q)?;
        w.step_control()?;
        out.push(w.joint_positions());
    }
    Ok(out)
}

/// The largest |Δq| (rad) between two trajectories: on the FL femur and knee (swinging), the
/// FL coxa (held, shaken by the swing) and the other legs' joints (held).
fn gap(a: &[[f64; 12]], b: &[[f64; 12]]) -> [f64; 3] {
    let mut out = [0.0_f64; 3];
    for (x, y) in a.iter().zip(b) {
        for j in 0..12 {
            let k = match j {
                FL_FEMUR | FL_KNEE => 0,
                FL_COXA => 1,
                _ => 2,
            };
            out[k] = out[k].max((x[j] - y[j]).abs());
        }
    }
    out
}

/// (c) A 0.3 rad, 2 Hz swing of the FL femur and knee for 1 s on both engines' fixed trunks.
/// - The same system on both (no servo armature, so the mass matrices are the same, the
///   explicit servo law, steps of 0.4 and 0.2 ms, which the unarmatured legs need): the joint
///   trajectories differ by 1.5e-5 and 6.7e-6 rad (measured; 3.3e-6 at 0.1 ms, 2.2e-5 at 0.5
///   ms), first order in dt: two first-order integrators of one system, with rapier's f32
///   rounding below that. Bars: under 4e-5 rad, and halving the step divides the difference by
///   1.6 to 2.8.
/// - As shipped (the servo armature, a 5 ms step): the FL knee differs by 1.9e-2 rad with the
///   tree's explicit law and 2.6e-2 with its implicit PD (measured), the same 1.6e-2 at a 0.1 ms
///   step: the difference is the tibia servo's armature, which rapier can only carry as the
///   diagonal 1.707·diag(J, J/r²) in place of the exact block J·a·aᵀ (`rapier` module doc).
///   Bar 0.04 rad (13% of the swing) on the swinging joints; on the held ones 5e-3 rad on the
///   FL coxa, which the swing shakes (measured 7.9e-4 explicit, 2.3e-3 implicit), and 1e-3 rad
///   on the other legs (measured 5.2e-5 and 2.3e-4).
#[test]
fn a_leg_swing_tracks_as_on_the_rapier_fixed_trunk() -> Result<()> {
    let m = RobotModel::default();
    let (amp, hz) = (0.3, 2.0);
    // The same system on both engines.
    let same = |engine: EngineKind, dt: f64| {
        let mut p = params(&m, engine, 0.1);
        p.servo.armature = 0.0;
        p.dt = dt;
        p.tree_pd = PdIntegration::Explicit;
        p
    };
    let mut worst = [0.0; 2];
    for (k, dt) in [4e-4, 2e-4].into_iter().enumerate() {
        let a = swing(
            &mut World::new(&m, same(EngineKind::Rapier, dt))?,
            1.0,
            amp,
            hz,
        )?;
        let b = swing(
            &mut World::new(&m, same(EngineKind::Tree, dt))?,
            1.0,
            amp,
            hz,
        )?;
        let span = a
            .iter()
            .fold(0.0_f64, |s, x| s.max((x[FL_KNEE] - a[0][FL_KNEE]).abs()));
        let e = gap(&a, &b);
        println!(
            "no armature, {:.1} ms, explicit: swing {span:.3} rad; tree vs rapier {:.1e} rad on \
             the swinging joints, {:.1e} on the FL coxa, {:.1e} on the other legs",
            1e3 * dt,
            e[0],
            e[1],
            e[2]
        );
        assert!(span > 0.25, "the leg swung {span} rad");
        assert!(e.iter().all(|x| *x < 4e-5), "{dt} s: {e:?}");
        worst[k] = e[0];
    }
    let order = worst[0] / worst[1];
    println!("halving the step divides the difference by {order:.2}");
    assert!((1.6..2.8).contains(&order), "{worst:?}");
    // As shipped.
    let rapier = swing(
        &mut World::new(&m, params(&m, EngineKind::Rapier, 0.1))?,
        1.0,
        amp,
        hz,
    )?;
    for pd in [PdIntegration::Explicit, PdIntegration::Implicit] {
        let mut p = params(&m, EngineKind::Tree, 0.1);
        p.tree_pd = pd;
        let tree = swing(&mut World::new(&m, p)?, 1.0, amp, hz)?;
        let e = gap(&rapier, &tree);
        println!(
            "as shipped (5 ms), tree {pd:?}: tree vs rapier {:.1e} rad on the swinging joints, \
             {:.1e} on the FL coxa, {:.1e} on the other legs",
            e[0], e[1], e[2]
        );
        assert!(e[0] < 0.04 && e[1] < 5e-3 && e[2] < 1e-3, "{pd:?}: {e:?}");
    }
    Ok(())
}

/// The FL knee command that lowers the FL foot (rad, added to the standing pose).
const PUSH: f64 = -0.3;

/// Command the FL knee `PUSH` from the standing pose for 1 s; returns the FL foot centre's
/// lowest height (m), the deepest penetration of any foot at any physics step (m) and whether
/// the FL foot touched at the end.
fn push_down(w: &mut World) -> Result<(f64, f64, bool)> {
    let mut q = w.joint_positions();
    q[FL_KNEE] += PUSH;
    let (mut low, mut deep) = (f64::INFINITY, 0.0_f64);
    for _ in 0..50 {
        w.command_joints(&q)?;
        for _ in 0..w.substeps() {
            w.step_physics()?;
            low = low.min(w.foot_positions()[Leg::FL.index()][2]);
            deep = w.foot_penetrations().iter().fold(deep, |d, p| d.max(*p));
        }
    }
    Ok((low, deep, w.foot_contacts()[Leg::FL.index()]))
}

/// (d) The FL knee driven 0.3 rad to lower its foot: in the air it lowers it by about 3 cm;
/// with the trunk fixed so that the feet just touch the ground, the ground stops it (rapier
/// within 2 mm; the tree's soft contact F/k deep, F the foot's load) and the trunk stays put.
#[test]
fn under_a_low_fixed_trunk_the_ground_stops_a_foot() -> Result<()> {
    let m = RobotModel::default();
    let r = m.config.legs.foot_radius;
    let mut air = World::new(&m, params(&m, EngineKind::Tree, 0.1))?;
    let start = air.foot_positions()[Leg::FL.index()][2];
    let (low, _, _) = push_down(&mut air)?;
    let drop = start - low;
    for engine in [EngineKind::Tree, EngineKind::Rapier] {
        let mut w = World::new(&m, params(&m, engine, 0.0))?;
        let (pos0, quat0) = (w.trunk_position(), w.trunk_quaternion());
        let start = w.foot_positions()[Leg::FL.index()][2];
        let (_, deep, touching) = push_down(&mut w)?;
        println!(
            "{engine:?}: in the air the command lowers the FL foot by {:.1} mm; on the ground \
             (its sphere {:.2} mm above at the start) it penetrates {:.1e} m at most",
            1e3 * drop,
            1e3 * (start - r),
            deep
        );
        assert!(drop > 0.02, "the command lowers the foot {drop} m");
        assert!(touching, "{engine:?}: the FL foot touches");
        assert_eq!(bits(&w.trunk_position()), bits(&pos0), "{engine:?}");
        assert_eq!(bits(&w.trunk_quaternion()), bits(&quat0), "{engine:?}");
        if let Some(t) = w.as_tree() {
            let v = t.stepper().v();
            assert!(v[..BASE_DOFS].iter().all(|x| *x == 0.0));
            // The foot pushes on the ground: the servo's load, not a foot come to rest on it.
            let force = t.stepper().contacts().impulse[Leg::FL.index()][0] / w.params().dt;
            // The soft contact stops it F/k deep (tree::contact, "Soft contacts").
            let k = t.stepper().contact_solver().params().stiffness;
            let depth = w.foot_penetrations()[Leg::FL.index()];
            println!(
                "Tree: the FL foot pushes on the ground with {force:.2} N, {:.3} mm deep (F/k {:.3} mm)",
                1e3 * depth,
                1e3 * force / k
            );
            assert!(force > 1.0, "{force} N");
            assert!((depth - force / k).abs() < 0.05 * force / k, "{depth} m");
            assert!(deep < 1.2 * force / k, "{engine:?}: penetration {deep} m");
        } else {
            assert!(deep < 0.002, "{engine:?}: penetration {deep} m");
        }
    }
    Ok(())
}

/// (e) A trunk fixed upside down with its box 1.5 cm in the ground (the legs up in the air):
/// the step that would push on it fails with an error naming `fixed_trunk`, and the state
/// stays as it was.
#[test]
fn a_fixed_trunk_in_the_ground_is_an_error_and_the_state_is_unchanged() -> Result<()> {
    let robot = RobotModel::default();
    let t = TreeModel::new(&robot, &TreeParams::from_world(&WorldParams::new(&robot)))?;
    let mut q = t.standing_q(&robot, robot.config.trunk.height / 2.0 - 0.015);
    q[3..7].copy_from_slice(&[0.0, 1.0, 0.0, 0.0]);
    let mut s = TreeStepper::new(t, Plane::flat(), ContactParams::new(&robot), 0.005, &q)?;
    s.set_fixed_trunk(true);
    let (q0, v0, t0) = (*s.q(), *s.v(), s.time());
    match s.step(&[0.0; NV]) {
        Err(Error::InvalidParameter { name, message }) => {
            println!("{name}: {message}");
            assert_eq!(name, "fixed_trunk");
        }
        other => panic!("expected an error naming fixed_trunk, got {other:?}"),
    }
    assert_eq!(bits(s.q()), bits(&q0));
    assert_eq!(bits(s.v()), bits(&v0));
    assert_eq!(s.time(), t0);
    // A fixed trunk only takes a zero trunk velocity.
    let mut v = [0.0; NV];
    v[2] = 0.1;
    assert!(matches!(
        s.set_state(&q, &v),
        Err(Error::InvalidParameter { name, .. }) if name == "v"
    ));
    assert_eq!(bits(s.v()), bits(&v0));
    Ok(())
}

/// Random joint targets about the standing pose for 1 s on a fixed trunk whose feet touch the
/// ground (the pattern of `tests/servo.rs`' `random_run`); the final state bits.
fn random_run(m: &RobotModel, seed: u64) -> Result<Vec<u32>> {
    let mut w = World::new(m, params(m, EngineKind::Tree, 0.0))?;
    let stand = w.joint_positions();
    let mut rng = Rng::new(seed);
    for _ in 0..50 {
        let mut q = stand;
        for (i, x) in q.iter_mut().enumerate() {
            let amp = if i % 3 == 0 { 0.3 } else { 0.6 };
            let [lo, hi] = m.joint_limits(Leg::ALL[i / 3], i % 3);
            *x = (*x + amp * rng.range(-1.0, 1.0)).clamp(lo + 0.05, hi - 0.05);
        }
        w.command_joints(&q)?;
        w.step_control()?;
    }
    Ok(w.state_bits())
}

/// (f) The same seed gives bit-identical fixed-trunk rollouts; another seed does not.
#[test]
fn fixed_trunk_rollouts_are_bit_identical() -> Result<()> {
    let m = RobotModel::default();
    let a = random_run(&m, 11)?;
    assert_eq!(a, random_run(&m, 11)?);
    assert_ne!(a, random_run(&m, 12)?);
    Ok(())
}
