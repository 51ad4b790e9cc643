//! The `tree` dynamics core at one random state, armature on: forward kinematics, the armature
//! terms, RNEA (bias forces), CRBA, the LᵀDL factorisation and solve (and the solve alone, which
//! the contact solve repeats per Jacobian row), ABA, the whole forward dynamics both ways (CRBA +
//! RNEA + LᵀDL against kinematics + ABA), and a dense 18×18 Cholesky of the same mass matrix for
//! reference.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use irondog_core::RobotModel;
use irondog_sim::tree::aba::forward_dynamics;
use irondog_sim::tree::crba::mass_matrix;
use irondog_sim::tree::rnea::bias_forces;
use irondog_sim::tree::{ArmatureTerms, Kinematics, Ltdl, NQ, NV, TreeModel, TreeParams};
use nalgebra::{SMatrix, SVector};

fn bench(c: &mut Criterion) {
    let robot = RobotModel::default();
    let params = TreeParams {
        armature: Some(irondog_sim::ServoParams::from_config(&robot.config.servo).armature),
        ..TreeParams::default()
    };
    let Ok(t) = TreeModel::new(&robot, &params) else {
        panic!("the tree builds");
    };
    // The standing pose, turned and moving.
    let mut q: [f64; NQ] = t.standing_q(&robot, 0.2);
    q[3..7].copy_from_slice(&[0.9, 0.1, -0.2, 0.3]);
    for (j, x) in q[7..].iter_mut().enumerate() {
        *x += 0.05 * (j as f64 - 6.0);
    }
    let v: [f64; NV] = std::array::from_fn(|i| 0.3 * ((i as f64) * 0.7).sin());
    let tau: [f64; NV] = std::array::from_fn(|i| if i < 6 { 0.0 } else { 0.2 });
    let kin = Kinematics::new(&t, &q, &v);
    let Ok(arm) = ArmatureTerms::new(&t, &q, &v) else {
        panic!("armature terms");
    };
    let m = mass_matrix(&t, &kin, &arm);
    let b = bias_forces(&t, &kin, &arm);
    let rhs: [f64; NV] = std::array::from_fn(|i| tau[i] - b[i]);

    let mut g = c.benchmark_group("tree");
    g.bench_function("kinematics", |bch| {
        bch.iter(|| Kinematics::new(&t, black_box(&q), black_box(&v)))
    });
    g.bench_function("armature_terms", |bch| {
        bch.iter(|| ArmatureTerms::new(&t, black_box(&q), black_box(&v)))
    });
    g.bench_function("rnea_bias", |bch| {
        bch.iter(|| bias_forces(&t, black_box(&kin), &arm))
    });
    g.bench_function("crba", |bch| {
        bch.iter(|| mass_matrix(&t, black_box(&kin), &arm))
    });
    g.bench_function("ltdl_factor_solve", |bch| {
        bch.iter(|| Ltdl::factor(black_box(&m), &t.dof_parent).map(|f| f.solve(&rhs)))
    });
    let Ok(factors) = Ltdl::factor(&m, &t.dof_parent) else {
        panic!("factor");
    };
    g.bench_function("ltdl_solve", |bch| {
        bch.iter(|| factors.solve(black_box(&rhs)))
    });
    g.bench_function("dense_cholesky_factor_solve", |bch| {
        let mn = SMatrix::<f64, 18, 18>::from_fn(|i, j| m[i][j]);
        let bn = SVector::<f64, 18>::from_column_slice(&rhs);
        bch.iter(|| black_box(mn).cholesky().map(|ch| ch.solve(&bn)))
    });
    g.bench_function("aba", |bch| {
        bch.iter(|| forward_dynamics(&t, black_box(&kin), &arm, black_box(&tau)))
    });
    g.bench_function("forward_dynamics_crba_rnea_ltdl", |bch| {
        bch.iter(|| {
            let kin = Kinematics::new(&t, black_box(&q), black_box(&v));
            let m = mass_matrix(&t, &kin, &arm);
            let b = bias_forces(&t, &kin, &arm);
            let rhs: [f64; NV] = std::array::from_fn(|i| tau[i] - b[i]);
            Ltdl::factor(&m, &t.dof_parent).map(|f| f.solve(&rhs))
        })
    });
    g.bench_function("forward_dynamics_aba", |bch| {
        bch.iter(|| {
            let kin = Kinematics::new(&t, black_box(&q), black_box(&v));
            forward_dynamics(&t, &kin, &arm, black_box(&tau))
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
