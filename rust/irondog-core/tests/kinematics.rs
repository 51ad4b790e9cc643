//! Leg FK/IK round trips, mirroring, reach errors, the paper's Eq. 40 sign, and body IK.

use irondog_core::kinematics::{
    BodyPose, leg_fk, leg_ik, leg_ik_unlimited, leg_jacobian, standing_feet,
};
use irondog_core::{Error, Leg, RobotModel};
use nalgebra::Vector3;
use proptest::prelude::*;

fn model() -> RobotModel {
    RobotModel::default()
}

/// In the leg plane, is the foot below the femur pivot (the working IK branch)?
fn on_branch(m: &RobotModel, q: [f64; 3], leg: Leg) -> bool {
    let c = &m.config;
    let f = leg.side() * q[1];
    let zs = -c.femur.length * f.cos() - c.tibia.length * (f - q[2]).cos();
    zs < -0.02
}

fn q_in_limits(m: &RobotModel, leg: Leg, u: [f64; 3]) -> [f64; 3] {
    let mut q = [0.0; 3];
    for j in 0..3 {
        let [lo, hi] = m.joint_limits(leg, j);
        q[j] = lo + u[j] * (hi - lo);
    }
    q
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn ik_of_fk_is_identity(li in 0usize..4, u0 in 0.0..1.0f64, u1 in 0.0..1.0f64, u2 in 0.0..1.0f64) {
        let m = model();
        let leg = Leg::ALL[li];
        let q = q_in_limits(&m, leg, [u0, u1, u2]);
        prop_assume!(on_branch(&m, q, leg));
        let p = leg_fk(&m, leg, q);
        let q2 = leg_ik(&m, leg, p).expect("FK of an in-limits pose is reachable");
        for j in 0..3 {
            prop_assert!((q[j] - q2[j]).abs() < 1e-9, "joint {j}: {q:?} vs {q2:?}");
        }
        let p2 = leg_fk(&m, leg, q2);
        prop_assert!((p - p2).norm() < 1e-9);
    }

    #[test]
    fn fk_of_ik_is_identity(li in 0usize..4, dx in -0.12..0.12f64, dy in -0.06..0.06f64, z in -0.27..-0.12f64) {
        let m = model();
        let leg = Leg::ALL[li];
        let hip = m.hip(leg);
        let p = Vector3::new(hip.x + dx, hip.y + leg.side() * m.config.legs.coxa_offset + dy, z);
        if let Ok(q) = leg_ik_unlimited(&m, leg, p) {
            prop_assert!((leg_fk(&m, leg, q) - p).norm() < 1e-9);
        }
    }
}

#[test]
fn standing_pose_matches_table5_geometry() {
    let m = model();
    let feet = standing_feet(&m);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    for leg in Leg::ALL {
        let hip = m.hip(leg);
        let p = feet[leg.index()];
        // femur 45° back, tibia 90° relative: x = (L3 − L2)/√2, z = −(L2 + L3)/√2.
        assert!((p.x - hip.x - (0.17 - 0.12) * s).abs() < 1e-12);
        assert!((p.z + (0.17 + 0.12) * s).abs() < 1e-12);
        assert!((p.y - hip.y - leg.side() * 0.05).abs() < 1e-12);
    }
}

#[test]
fn legs_are_mirror_images() {
    let m = model();
    let q = [0.2, 0.5, 1.2];
    let fl = leg_fk(&m, Leg::FL, q);
    // Mirrored joints: same coxa and tibia, negated femur on the right; the coxa turns about +x
    // on both sides, so a mirrored coxa pose is negated too.
    let fr = leg_fk(&m, Leg::FR, [-q[0], -q[1], q[2]]);
    assert!((fl - Vector3::new(fr.x, -fr.y, fr.z)).norm() < 1e-12);
    let bl = leg_fk(&m, Leg::BL, q);
    assert!((fl - Vector3::new(bl.x + 2.0 * m.config.legs.hip_x, bl.y, bl.z)).norm() < 1e-12);
}

#[test]
fn positive_coxa_turns_about_plus_x_on_every_leg() {
    let m = model();
    for leg in Leg::ALL {
        let q0 = m.standing_q(leg);
        let p0 = leg_fk(&m, leg, q0);
        let p1 = leg_fk(&m, leg, [0.01, q0[1], q0[2]]);
        let hip = m.hip(leg);
        // rotation about +x through the hip: d(p) = x̂ × (p − hip) · dθ
        let expected = Vector3::x().cross(&(p0 - hip)) * 0.01;
        assert!((p1 - p0 - expected).norm() < 1e-4, "{leg}");
    }
}

#[test]
fn jacobian_matches_finite_differences() {
    let m = model();
    for leg in Leg::ALL {
        let q = [0.1 * leg.side(), 0.6 * leg.side(), 1.4];
        let jac = leg_jacobian(&m, leg, q);
        for j in 0..3 {
            let h = 1e-6;
            let mut qp = q;
            let mut qm = q;
            qp[j] += h;
            qm[j] -= h;
            let fd = (leg_fk(&m, leg, qp) - leg_fk(&m, leg, qm)) / (2.0 * h);
            assert!((fd - jac.column(j)).norm() < 1e-8, "{leg} joint {j}");
        }
    }
}

#[test]
fn out_of_reach_is_an_unreachable_error_with_target_and_reach() {
    let m = model();
    let p = Vector3::new(0.12, -0.11, -0.40);
    match leg_ik(&m, Leg::FR, p) {
        Err(Error::Unreachable {
            leg,
            target,
            reason,
        }) => {
            assert_eq!(leg, "FR");
            assert_eq!(target, [0.12, -0.11, -0.40]);
            assert!(reason.contains("reach is 0.0500..0.2900 m"), "{reason}");
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
    // Inside the coxa offset cylinder.
    assert!(matches!(
        leg_ik(&m, Leg::FL, m.hip(Leg::FL)),
        Err(Error::Unreachable { .. })
    ));
    // Not finite.
    assert!(matches!(
        leg_ik(&m, Leg::FL, Vector3::new(f64::NAN, 0.0, -0.2)),
        Err(Error::Unreachable { .. })
    ));
}

#[test]
fn targets_needing_a_joint_out_of_range_are_unreachable() {
    let m = model();
    // Reachable geometrically but needs the coxa far beyond ±35°.
    let hip = m.hip(Leg::FL);
    let p = hip + Vector3::new(0.03, 0.2, -0.05);
    let q = leg_ik_unlimited(&m, Leg::FL, p).expect("geometrically reachable");
    assert!(q[0].abs() > 0.7);
    match leg_ik(&m, Leg::FL, p) {
        Err(Error::Unreachable { reason, .. }) => assert!(reason.contains("coxa"), "{reason}"),
        other => panic!("expected Unreachable, got {other:?}"),
    }
}

#[test]
fn paper_eq40_sign() {
    // Eq. 40 (via Eq. 34–35) uses +L1² in the squared distance; the geometry needs −L1².
    let m = model();
    let c = &m.config;
    let (l1, l2, l3) = (c.legs.coxa_offset, c.femur.length, c.tibia.length);
    let leg = Leg::FL;
    let q = [0.0, 0.5, 1.3];
    let p = leg_fk(&m, leg, q) - m.hip(leg);
    let r2 = p.norm_squared();
    let k_ours = ((r2 - l1 * l1 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)).acos();
    let k_paper =
        std::f64::consts::PI - ((l2 * l2 + l3 * l3 - r2 - l1 * l1) / (2.0 * l2 * l3)).acos();
    assert!((k_ours - q[2]).abs() < 1e-12);
    let mut qp = q;
    qp[2] = k_paper;
    let miss = (leg_fk(&m, leg, qp) - leg_fk(&m, leg, q)).norm();
    assert!(miss > 0.01, "the paper's sign misses by {miss} m");
}

/// The 12 body-pose scenarios of Fig. 18 (2–12 plus the natural stance), feet fixed.
fn fig18_poses() -> Vec<(&'static str, BodyPose)> {
    let t = |x: f64, y: f64, z: f64| BodyPose {
        translation: [x, y, z],
        rpy: [0.0; 3],
    };
    let r = |a: f64, b: f64, c: f64| BodyPose {
        translation: [0.0; 3],
        rpy: [a.to_radians(), b.to_radians(), c.to_radians()],
    };
    vec![
        ("1 stand", t(0.0, 0.0, 0.0)),
        ("2 +x", t(0.04, 0.0, 0.0)),
        ("3 -x", t(-0.04, 0.0, 0.0)),
        ("4 +y", t(0.0, 0.03, 0.0)),
        ("5 -y", t(0.0, -0.03, 0.0)),
        ("6 z", t(0.0, 0.0, -0.04)),
        ("6b +z", t(0.0, 0.0, 0.03)),
        ("7 +pitch", r(0.0, 12.0, 0.0)),
        ("8 -pitch", r(0.0, -12.0, 0.0)),
        ("9 +roll", r(12.0, 0.0, 0.0)),
        ("10 -roll", r(-12.0, 0.0, 0.0)),
        ("11 +yaw", r(0.0, 0.0, 12.0)),
        ("12 -yaw", r(0.0, 0.0, -12.0)),
    ]
}

#[test]
fn body_ik_keeps_the_feet_fixed_in_every_fig18_scenario() {
    let m = model();
    let feet = standing_feet(&m);
    for (name, pose) in fig18_poses() {
        let q = irondog_core::kinematics::body_ik(&m, &pose, &feet)
            .unwrap_or_else(|e| panic!("scenario {name}: {e}"));
        let r = pose.rotation();
        let t = Vector3::from(pose.translation);
        for leg in Leg::ALL {
            let p = r * leg_fk(&m, leg, q[leg.index()]) + t;
            assert!(
                (p - feet[leg.index()]).norm() < 1e-9,
                "scenario {name}, leg {leg}"
            );
        }
    }
}

#[test]
fn body_ik_moves_the_joints() {
    let m = model();
    let feet = standing_feet(&m);
    let still = irondog_core::kinematics::body_ik(&m, &BodyPose::default(), &feet).expect("stand");
    for leg in Leg::ALL {
        let q0 = m.standing_q(leg);
        for j in 0..3 {
            assert!((still[leg.index()][j] - q0[j]).abs() < 1e-9);
        }
    }
    let rolled = BodyPose {
        translation: [0.0; 3],
        rpy: [0.2, 0.0, 0.0],
    };
    let q = irondog_core::kinematics::body_ik(&m, &rolled, &feet).expect("roll");
    // A roll turns every coxa the same way (all coxa axes are +x).
    let signs: Vec<f64> = Leg::ALL.iter().map(|l| q[l.index()][0].signum()).collect();
    assert!(signs.iter().all(|s| *s == signs[0]), "{q:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn clamped_ik_is_in_limits_and_exact_when_reachable(
        li in 0usize..4, dx in -0.5..0.5f64, dy in -0.5..0.5f64, dz in -0.5..0.3f64,
    ) {
        let m = model();
        let leg = Leg::ALL[li];
        let p = m.hip(leg) + Vector3::new(dx, dy, dz);
        let (q, clamped) = irondog_core::kinematics::leg_ik_clamped(&m, leg, p);
        for (j, v) in q.iter().enumerate() {
            let [lo, hi] = m.joint_limits(leg, j);
            prop_assert!(v.is_finite() && *v >= lo && *v <= hi, "joint {j} = {v}");
        }
        match leg_ik(&m, leg, p) {
            Ok(q2) => { prop_assert!(!clamped); prop_assert_eq!(q, q2); }
            Err(_) => prop_assert!(clamped),
        }
    }
}

#[test]
fn clamped_ik_of_a_slightly_far_target_lands_near_it() {
    let m = model();
    let leg = Leg::FL;
    let feet = standing_feet(&m);
    let hip = m.hip(leg);
    // Straight down, 1 mm beyond full reach.
    let reach = (0.29f64.powi(2) + 0.05f64.powi(2)).sqrt();
    let p = hip + Vector3::new(0.0, 0.05, -(0.29 + 0.001));
    let (q, clamped) = irondog_core::kinematics::leg_ik_clamped(&m, leg, p);
    assert!(clamped);
    let got = leg_fk(&m, leg, q);
    assert!((got - p).norm() < 0.02, "{got:?} vs {p:?} (reach {reach})");
    let (q, clamped) =
        irondog_core::kinematics::leg_ik_clamped(&m, leg, Vector3::new(f64::NAN, 0.0, 0.0));
    assert!(clamped);
    assert!((leg_fk(&m, leg, q) - feet[leg.index()]).norm() < 1e-12);
}
