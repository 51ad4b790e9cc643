//! The `tree` dynamics core: spatial algebra identities, frames against the leg kinematics and
//! the rapier world (link poses, total mass with mass scales and payload), the
//! mass matrix (symmetric, positive definite, sparse, consistent with RNEA), ABA against the
//! CRBA + LᵀDL solve and a dense Cholesky solve, RNEA inverting ABA, no heap allocation, and
//! momentum and energy conservation without gravity.
#![allow(
    clippy::needless_range_loop,
    reason = "matrix checks index rows and columns"
)]

use irondog_core::RobotModel;
use irondog_core::kinematics::leg_fk;
use irondog_core::names::Leg;
use irondog_sim::rng::Rng;
use irondog_sim::tree::aba::{forward_dynamics, forward_dynamics_at};
use irondog_sim::tree::crba::{mass_matrix, mass_matrix_at};
use irondog_sim::tree::kinematics::{config_rate, normalize_quaternion};
use irondog_sim::tree::model::GenMat;
use irondog_sim::tree::rnea::{bias_forces, inverse_dynamics, inverse_dynamics_at};
use irondog_sim::tree::spatial::{
    ArticulatedInertia, Force, Mat3, Motion, RigidInertia, Transform, Vec3, rotation,
};
use irondog_sim::tree::{ArmatureTerms, Kinematics, Ltdl, NQ, NV, TreeModel, TreeParams};
use irondog_sim::{RobotWorld, WorldParams};
use nalgebra::{SMatrix, SVector, Vector6};

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

type M18 = SMatrix<f64, 18, 18>;
type V18 = SVector<f64, 18>;

fn tree(armature: Option<f64>, gravity: [f64; 3]) -> (RobotModel, TreeModel) {
    let robot = RobotModel::default();
    let params = TreeParams {
        armature,
        gravity,
        ..TreeParams::default()
    };
    let Ok(t) = TreeModel::new(&robot, &params) else {
        panic!("the tree builds");
    };
    (robot, t)
}

const G: [f64; 3] = [0.0, 0.0, -9.81];
const J: f64 = 2.0e-3;

/// A random configuration (joints within their limits) and velocity.
fn random_state(robot: &RobotModel, rng: &mut Rng) -> ([f64; NQ], [f64; NV]) {
    let mut q = [0.0; NQ];
    for x in &mut q[..3] {
        *x = rng.range(-1.0, 1.0);
    }
    for x in &mut q[3..7] {
        *x = rng.normal();
    }
    normalize_quaternion(&mut q);
    for leg in Leg::ALL {
        for k in 0..3 {
            let [lo, hi] = robot.joint_limits(leg, k);
            q[7 + 3 * leg.index() + k] = rng.range(lo, hi);
        }
    }
    let mut v = [0.0; NV];
    for (i, x) in v.iter_mut().enumerate() {
        let scale = match i {
            0..3 => 1.0,
            3..6 => 2.0,
            _ => 5.0,
        };
        *x = scale * rng.normal();
    }
    (q, v)
}

fn to_na(m: &GenMat) -> M18 {
    M18::from_fn(|i, j| m[i][j])
}

fn max_abs(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn norm_inf(a: &[f64]) -> f64 {
    a.iter().map(|x| x.abs()).fold(0.0, f64::max)
}

#[test]
fn spatial_algebra_matches_its_6x6_matrices() {
    let mut rng = Rng::new(1);
    for _ in 0..20 {
        let v3 = |rng: &mut Rng| Vec3::new(rng.normal(), rng.normal(), rng.normal());
        let axis = v3(&mut rng).normalize();
        let x = Transform {
            rot: rotation(&axis, rng.range(-3.0, 3.0)),
            trans: v3(&mut rng),
        };
        let m = Motion::new(v3(&mut rng), v3(&mut rng));
        let f = Force::new(v3(&mut rng), v3(&mut rng));
        let xm = x.to_matrix();
        let close = |a: Vector6<f64>, b: Vector6<f64>| assert!((a - b).amax() < 1e-12, "{a} {b}");
        close(x.apply_motion(&m).to_vector(), xm * m.to_vector());
        close(
            x.inv_apply_motion(&x.apply_motion(&m)).to_vector(),
            m.to_vector(),
        );
        // Forces transform with X* = X⁻ᵀ, and Xᵀ maps B-forces back to A.
        let xf = xm.try_inverse().map(|i| i.transpose());
        let Some(xf) = xf else {
            panic!("a transform is invertible");
        };
        close(x.apply_force(&f).to_vector(), xf * f.to_vector());
        close(
            x.inv_apply_force(&f).to_vector(),
            xm.transpose() * f.to_vector(),
        );
        // Power is invariant.
        let p = x.apply_motion(&m).dot(&x.apply_force(&f));
        assert!((p - m.dot(&f)).abs() < 1e-12);
        // Composition and inverse.
        let y = Transform {
            rot: rotation(&v3(&mut rng).normalize(), 1.0),
            trans: v3(&mut rng),
        };
        assert!((y.compose(&x).to_matrix() - y.to_matrix() * xm).amax() < 1e-12);
        assert!((x.inverse().to_matrix() * xm - nalgebra::Matrix6::identity()).amax() < 1e-12);
        // Cross products: (m×)·m2 and (m×*)·f against [m×] and −[m×]ᵀ.
        let m2 = Motion::new(v3(&mut rng), v3(&mut rng));
        let mut cx = nalgebra::Matrix6::zeros();
        let (sw, sv) = (
            irondog_sim::tree::spatial::skew(&m.w),
            irondog_sim::tree::spatial::skew(&m.v),
        );
        cx.fixed_view_mut::<3, 3>(0, 0).copy_from(&sw);
        cx.fixed_view_mut::<3, 3>(3, 3).copy_from(&sw);
        cx.fixed_view_mut::<3, 3>(3, 0).copy_from(&sv);
        close(m.cross_motion(&m2).to_vector(), cx * m2.to_vector());
        close(
            m.cross_force(&f).to_vector(),
            -cx.transpose() * f.to_vector(),
        );
        // Inertias: Xᵀ·I·X for rigid and articulated forms.
        let i_com = Mat3::from_diagonal(&Vec3::new(0.3, 0.2, 0.1));
        let ri = RigidInertia::from_com(1.7, &v3(&mut rng), &i_com);
        let expect = xm.transpose() * ri.to_matrix() * xm;
        assert!((ri.to_parent(&x).to_matrix() - expect).amax() < 1e-12);
        let ai = ArticulatedInertia {
            a: ri.i + Mat3::identity(),
            b: ri.to_articulated().b + Mat3::from_fn(|i, j| (i + j) as f64 * 0.1),
            c: Mat3::identity() * 2.0,
        };
        let expect = xm.transpose() * ai.to_matrix() * xm;
        assert!((ai.to_parent(&x).to_matrix() - expect).amax() < 1e-12);
        close(
            ri.mul_motion(&m).to_vector(),
            ri.to_matrix() * m.to_vector(),
        );
    }
}

#[test]
fn foot_points_match_the_leg_kinematics_and_the_urdf_frames() {
    let (robot, t) = tree(None, G);
    let mut rng = Rng::new(2);
    for _ in 0..50 {
        let (mut q, v) = random_state(&robot, &mut rng);
        q[..7].copy_from_slice(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        let kin = Kinematics::new(&t, &q, &v);
        let feet = kin.foot_positions(&t);
        for leg in Leg::ALL {
            let i = 7 + 3 * leg.index();
            let p = leg_fk(&robot, leg, [q[i], q[i + 1], q[i + 2]]);
            assert!((feet[leg.index()] - p).amax() < 1e-12, "{leg}");
        }
    }
}

#[test]
fn link_poses_and_masses_match_the_rapier_world() {
    let robot = RobotModel::default();
    let mut wp = WorldParams::new(&robot);
    for (i, m) in wp.mass_scale.iter_mut().enumerate() {
        *m = 0.8 + 0.03 * i as f64;
    }
    wp.payload = 0.3;
    wp.joint_offset[4] = 0.1;
    let Ok(mut world) = RobotWorld::new(&robot, wp.clone()) else {
        panic!("the world builds");
    };
    let Ok(t) = TreeModel::new(&robot, &TreeParams::from_world(&wp)) else {
        panic!("the tree builds");
    };
    assert!((t.total_mass - world.total_mass()).abs() < 1e-12);
    let mut q = [0.0; NQ];
    q[..3].copy_from_slice(&world.trunk_position());
    q[3..7].copy_from_slice(&world.trunk_quaternion());
    q[7..].copy_from_slice(&world.current_joint_positions());
    let kin = Kinematics::new(&t, &q, &[0.0; NV]);
    // rapier holds poses in f32.
    for (b, pose) in world.link_poses().iter().enumerate() {
        let p = Vec3::new(pose[0], pose[1], pose[2]);
        assert!(
            (kin.pos[b] - p).amax() < 1e-5,
            "body {b}: {} vs {p}",
            kin.pos[b]
        );
        let quat = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            pose[3], pose[4], pose[5], pose[6],
        ));
        let r = quat.to_rotation_matrix().into_inner();
        assert!((kin.rot[b] - r).amax() < 1e-5, "body {b}");
    }
}

#[test]
fn foot_velocities_are_the_derivative_of_the_foot_points() {
    let (robot, t) = tree(None, G);
    let mut rng = Rng::new(3);
    let h = 1e-6;
    for _ in 0..20 {
        let (q, v) = random_state(&robot, &mut rng);
        let qd = config_rate(&q, &v);
        let step = |s: f64| {
            let mut qq = q;
            for (x, d) in qq.iter_mut().zip(qd) {
                *x += s * d;
            }
            Kinematics::new(&t, &qq, &v).foot_positions(&t)
        };
        let (a, b) = (step(h), step(-h));
        let vel = Kinematics::new(&t, &q, &v).foot_velocities(&t);
        for l in 0..4 {
            let fd = (a[l] - b[l]) / (2.0 * h);
            assert!((fd - vel[l]).amax() < 1e-6, "{fd} {}", vel[l]);
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_sparse() {
    for armature in [None, Some(J)] {
        let (robot, t) = tree(armature, G);
        let sparsity = t.sparsity();
        let mut rng = Rng::new(4);
        let mut worst_asym: f64 = 0.0;
        let mut min_eig = f64::INFINITY;
        for _ in 0..100 {
            let (q, _) = random_state(&robot, &mut rng);
            let Ok(m) = mass_matrix_at(&t, &q) else {
                panic!("mass matrix");
            };
            let mn = to_na(&m);
            worst_asym = worst_asym.max((mn - mn.transpose()).amax());
            let eig = mn.symmetric_eigenvalues().min();
            min_eig = min_eig.min(eig);
            assert!(mn.cholesky().is_some());
            for i in 0..NV {
                for j in 0..NV {
                    if !sparsity[i][j] {
                        assert_eq!(m[i][j], 0.0, "({i}, {j}) outside the branch pattern");
                    }
                }
            }
            for i in 0..3 {
                assert!((m[i][i] - t.total_mass).abs() < 1e-12);
            }
        }
        assert_eq!(worst_asym, 0.0);
        assert!(min_eig > 0.0, "{armature:?}: smallest eigenvalue {min_eig}");
    }
}

#[test]
fn mass_matrix_columns_are_rnea_differences() {
    let (robot, t) = tree(Some(J), G);
    let mut rng = Rng::new(5);
    for _ in 0..20 {
        let (q, v) = random_state(&robot, &mut rng);
        let kin = Kinematics::new(&t, &q, &v);
        let Ok(arm) = ArmatureTerms::new(&t, &q, &v) else {
            panic!("armature");
        };
        let m = mass_matrix(&t, &kin, &arm);
        let b = bias_forces(&t, &kin, &arm);
        for c in 0..NV {
            let mut e = [0.0; NV];
            e[c] = 1.0;
            let tau = inverse_dynamics(&t, &kin, &arm, &e);
            for r in 0..NV {
                let col = tau[r] - b[r];
                assert!(
                    (col - m[r][c]).abs() < 1e-12,
                    "({r}, {c}): {col} vs {}",
                    m[r][c]
                );
            }
        }
    }
}

#[test]
fn ltdl_reproduces_the_mass_matrix() {
    let (robot, t) = tree(Some(J), G);
    // The tree's λ is the one the solve has its unrolled path for (tested against ABA and a
    // dense Cholesky in `aba_equals_the_ltdl_and_dense_solves`).
    assert_eq!(t.dof_parent, irondog_sim::tree::ltdl::FLOATING_LEGS);
    let mut rng = Rng::new(6);
    for _ in 0..20 {
        let (q, _) = random_state(&robot, &mut rng);
        let Ok(m) = mass_matrix_at(&t, &q) else {
            panic!("mass matrix");
        };
        let Ok(f) = Ltdl::factor(&m, &t.dof_parent) else {
            panic!("factor");
        };
        let l = M18::from_fn(|i, j| match i.cmp(&j) {
            std::cmp::Ordering::Equal => 1.0,
            std::cmp::Ordering::Greater => f.l[i][j],
            std::cmp::Ordering::Less => 0.0,
        });
        let d = M18::from_fn(|i, j| if i == j { f.l[i][i] } else { 0.0 });
        let rebuilt = l.transpose() * d * l;
        assert!((rebuilt - to_na(&m)).amax() < 1e-13);
        // L keeps the branch pattern (no fill-in).
        let s = t.sparsity();
        for i in 0..NV {
            for j in 0..i {
                if !s[i][j] {
                    assert_eq!(f.l[i][j], 0.0);
                }
            }
        }
    }
}

/// The two halves of a solve (`Ltdl::half_solve`, `Ltdl::finish`), the contact solve's
/// Delassus path: finish(half_solve(b)) = M⁻¹·b, and half_solve(b)ᵀ·D⁻¹·half_solve(c) =
/// bᵀ·M⁻¹·c, on the fast path (the tree's λ) and the general one (a chain), with a leg's
/// right-hand side keeping the other legs' entries zero.
#[test]
fn the_half_solves_give_the_inverse_and_the_delassus_entries() {
    let (robot, t) = tree(Some(J), G);
    let chain: [Option<usize>; NV] = std::array::from_fn(|i| i.checked_sub(1));
    let mut rng = Rng::new(11);
    for _ in 0..10 {
        let (q, _) = random_state(&robot, &mut rng);
        let Ok(m) = mass_matrix_at(&t, &q) else {
            panic!("mass matrix");
        };
        let Some(inv) = to_na(&m).try_inverse() else {
            panic!("M is invertible");
        };
        for parent in [t.dof_parent, chain] {
            // A dense M is a valid (chain) λ; the tree's M fits its own λ.
            let Ok(f) = Ltdl::factor(&m, &parent) else {
                panic!("factor");
            };
            // b on the trunk and leg 2 only, c on the trunk and leg 0 only.
            let mut b = [0.0; NV];
            let mut c = [0.0; NV];
            for k in 0..6 {
                b[k] = 2.0 * rng.uniform() - 1.0;
                c[k] = 2.0 * rng.uniform() - 1.0;
            }
            for k in 0..3 {
                b[12 + k] = 2.0 * rng.uniform() - 1.0;
                c[6 + k] = 2.0 * rng.uniform() - 1.0;
            }
            let (yb, yc) = (f.half_solve(&b), f.half_solve(&c));
            if parent == t.dof_parent {
                for k in [6, 7, 8, 9, 10, 11, 15, 16, 17] {
                    assert_eq!(yb[k], 0.0, "entry {k}");
                }
            }
            let x = f.finish(&yb);
            let full = f.solve(&b);
            let dense = inv * nalgebra::SVector::<f64, NV>::from_column_slice(&b);
            for k in 0..NV {
                assert!((x[k] - dense[k]).abs() < 1e-9 * dense.amax(), "x[{k}]");
                assert!(
                    (x[k] - full[k]).abs()
                        < 1e-12 * full.iter().fold(0.0_f64, |a, v| a.max(v.abs()))
                );
            }
            let inner: f64 = (0..NV).map(|k| yb[k] * f.inverse_d()[k] * yc[k]).sum();
            let cv = nalgebra::SVector::<f64, NV>::from_column_slice(&c);
            let bv = nalgebra::SVector::<f64, NV>::from_column_slice(&b);
            let expected = bv.dot(&(inv * cv));
            assert!(
                (inner - expected).abs() < 1e-9 * expected.abs().max(1e-3),
                "{inner} vs {expected}"
            );
        }
    }
}

#[test]
fn aba_equals_the_ltdl_and_dense_solves() {
    for armature in [None, Some(J)] {
        let (robot, t) = tree(armature, G);
        let mut rng = Rng::new(7);
        let (mut worst_ltdl, mut worst_dense): (f64, f64) = (0.0, 0.0);
        for _ in 0..100 {
            let (q, v) = random_state(&robot, &mut rng);
            let mut tau = [0.0; NV];
            for x in &mut tau {
                *x = rng.normal();
            }
            let kin = Kinematics::new(&t, &q, &v);
            let Ok(arm) = ArmatureTerms::new(&t, &q, &v) else {
                panic!("armature");
            };
            let Ok(aba) = forward_dynamics(&t, &kin, &arm, &tau) else {
                panic!("aba");
            };
            let m = mass_matrix(&t, &kin, &arm);
            let b = bias_forces(&t, &kin, &arm);
            let rhs: [f64; NV] = std::array::from_fn(|i| tau[i] - b[i]);
            let Ok(f) = Ltdl::factor(&m, &t.dof_parent) else {
                panic!("factor");
            };
            let x = f.solve(&rhs);
            let Some(chol) = to_na(&m).cholesky() else {
                panic!("cholesky");
            };
            let dense = chol.solve(&V18::from_column_slice(&rhs));
            let scale = norm_inf(&aba).max(1.0);
            worst_ltdl = worst_ltdl.max(max_abs(&aba, &x) / scale);
            worst_dense = worst_dense.max(max_abs(&aba, dense.as_slice()) / scale);
        }
        println!(
            "armature {armature:?}: ABA vs LTDL {worst_ltdl:.2e}, vs dense Cholesky {worst_dense:.2e}"
        );
        assert!(worst_ltdl < 1e-10, "{worst_ltdl}");
        assert!(worst_dense < 1e-10, "{worst_dense}");
    }
}

#[test]
fn rnea_inverts_aba() {
    for armature in [None, Some(J)] {
        let (robot, t) = tree(armature, G);
        let mut rng = Rng::new(8);
        let mut worst: f64 = 0.0;
        for _ in 0..100 {
            let (q, v) = random_state(&robot, &mut rng);
            let tau: [f64; NV] = std::array::from_fn(|_| rng.normal());
            let Ok(qdd) = forward_dynamics_at(&t, &q, &v, &tau) else {
                panic!("aba");
            };
            let Ok(back) = inverse_dynamics_at(&t, &q, &v, &qdd) else {
                panic!("rnea");
            };
            worst = worst.max(max_abs(&back, &tau));
        }
        println!("armature {armature:?}: |RNEA(q, v, ABA(q, v, tau)) - tau| <= {worst:.2e}");
        assert!(worst < 1e-10, "{worst}");
    }
}

#[test]
fn the_dynamics_do_not_allocate() {
    let (robot, t) = tree(Some(J), G);
    let mut rng = Rng::new(9);
    let (q, v) = random_state(&robot, &mut rng);
    let tau = [0.1; NV];
    let before = counting_alloc::allocations();
    let mut sink = 0.0;
    for _ in 0..10 {
        let kin = Kinematics::new(&t, &q, &v);
        let Ok(arm) = ArmatureTerms::new(&t, &q, &v) else {
            panic!("armature");
        };
        let m = mass_matrix(&t, &kin, &arm);
        let b = bias_forces(&t, &kin, &arm);
        let Ok(f) = Ltdl::factor(&m, &t.dof_parent) else {
            panic!("factor");
        };
        let x = f.solve(&b);
        let Ok(a) = forward_dynamics(&t, &kin, &arm, &tau) else {
            panic!("aba");
        };
        let r = inverse_dynamics(&t, &kin, &arm, &a);
        sink += x[0] + r[0] + kin.foot_positions(&t)[0].x + kin.momentum(&t).f.x;
    }
    let after = counting_alloc::allocations();
    assert!(sink.is_finite());
    assert_eq!(after - before, 0, "heap allocations in the dynamics");
}

/// RK4 on (q, v) with the quaternion renormalised after each step, from a random state whose
/// velocity is scaled by `speed`; returns the largest momentum error (relative to the momentum's
/// scale) and energy drift (relative).
fn conservation(armature: Option<f64>, seconds: f64, dt: f64, speed: f64) -> (f64, f64) {
    let (robot, t) = tree(armature, [0.0; 3]);
    let mut rng = Rng::new(10);
    let (mut q, mut v) = random_state(&robot, &mut rng);
    if armature.is_some() {
        // The rotor block follows the six-bar's ratio, which is defined over the knee range
        // only: start at the standing pose (knees at 90°), slowly enough for the knees to stay
        // within the range.
        let stand = t.standing_q(&robot, 0.2);
        q[7..].copy_from_slice(&stand[7..]);
    }
    for x in &mut v {
        *x *= speed;
    }
    let energy = |q: &[f64; NQ], v: &[f64; NV]| {
        let kin = Kinematics::new(&t, q, v);
        let Ok(arm) = ArmatureTerms::new(&t, q, v) else {
            panic!("armature");
        };
        (
            kin.kinetic_energy(&t) + arm.kinetic_energy(v),
            kin.momentum(&t),
        )
    };
    let deriv = |q: &[f64; NQ], v: &[f64; NV]| {
        let Ok(a) = forward_dynamics_at(&t, q, v, &[0.0; NV]) else {
            panic!("aba");
        };
        (config_rate(q, v), a)
    };
    let (e0, h0) = energy(&q, &v);
    let scale = h0.n.norm().max(h0.f.norm());
    let (mut worst_h, mut worst_e): (f64, f64) = (0.0, 0.0);
    let n = (seconds / dt).round() as usize;
    let axpy = |q: &[f64; NQ], v: &[f64; NV], s: f64, dq: &[f64; NQ], dv: &[f64; NV]| {
        let qq: [f64; NQ] = std::array::from_fn(|i| q[i] + s * dq[i]);
        let vv: [f64; NV] = std::array::from_fn(|i| v[i] + s * dv[i]);
        (qq, vv)
    };
    for _ in 0..n {
        let (k1q, k1v) = deriv(&q, &v);
        let (q2, v2) = axpy(&q, &v, 0.5 * dt, &k1q, &k1v);
        let (k2q, k2v) = deriv(&q2, &v2);
        let (q3, v3) = axpy(&q, &v, 0.5 * dt, &k2q, &k2v);
        let (k3q, k3v) = deriv(&q3, &v3);
        let (q4, v4) = axpy(&q, &v, dt, &k3q, &k3v);
        let (k4q, k4v) = deriv(&q4, &v4);
        for i in 0..NQ {
            q[i] += dt / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
        }
        for i in 0..NV {
            v[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
        normalize_quaternion(&mut q);
        let (e, h) = energy(&q, &v);
        worst_e = worst_e.max((e - e0).abs() / e0);
        worst_h = worst_h.max((h.n - h0.n).norm().max((h.f - h0.f).norm()) / scale);
    }
    if armature.is_some() {
        let [lo, hi] = t.sixbar.knee_range();
        for leg in 0..4 {
            let k = q[7 + 3 * leg + 2];
            assert!(
                (lo..=hi).contains(&k),
                "the knee left the six-bar range: {k}"
            );
        }
    }
    (worst_h, worst_e)
}

#[test]
fn momentum_and_energy_are_conserved_over_a_short_run() {
    // Fast enough for the armature's velocity-product force to matter: without it the armature
    // run drifts 2e-2 in energy.
    for (armature, seconds) in [(None, 0.5), (Some(J), 0.2)] {
        let (h, e) = conservation(armature, seconds, 1e-3, 0.2);
        println!(
            "armature {armature:?}, {seconds} s at 1 ms (RK4): momentum {h:.2e}, energy {e:.2e}"
        );
        assert!(h < 1e-9, "momentum error {h}");
        assert!(e < 1e-5, "energy drift {e}");
    }
}

/// The 10 s run (minutes unoptimised): `cargo test --release -p irondog-sim --test
/// tree_dynamics -- --ignored --nocapture`. The armature run is slow so that its knees stay
/// within the six-bar's range for 10 s.
#[test]
#[ignore = "long: 10 s of simulated time; run with --ignored"]
fn momentum_and_energy_are_conserved_over_ten_seconds() {
    for (armature, speed) in [(None, 0.2), (Some(J), 0.005)] {
        let (h, e) = conservation(armature, 10.0, 1e-3, speed);
        println!("armature {armature:?}, 10 s at 1 ms (RK4): momentum {h:.2e}, energy {e:.2e}");
        assert!(h < 1e-9, "momentum error {h}");
        assert!(e < 1e-5, "energy drift {e}");
    }
}
