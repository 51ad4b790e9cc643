//! (a) Standing 5 s in the Table 5 pose on flat ground.

mod common;

use irondog_core::RobotModel;
use irondog_sim::world::ServoIntegration;
use irondog_sim::{Result, RobotWorld, WorldParams};

#[test]
fn stands_five_seconds() -> Result<()> {
    let model = RobotModel::default();
    // The world is built with the feet just touching; the servos then catch the weight (a
    // landing sag of ≈ 5.7 mm at kp = 100 N·m/rad). The standing test starts after 0.5 s.
    let s = common::stand(&model, WorldParams::new(&model), 0.5, 5.0)?;
    println!("standing: {s:?}");
    assert!(
        s.max_penetration < 2e-3,
        "feet penetrate {:.3} mm",
        s.max_penetration * 1e3
    );
    assert!(
        s.max_height_change < 5e-3,
        "trunk height changes {:.3} mm",
        s.max_height_change * 1e3
    );
    assert!(
        s.max_drift < 2e-3,
        "trunk drifts {:.3} mm",
        s.max_drift * 1e3
    );
    assert!(
        s.max_foot_slip < 2e-3,
        "feet slip {:.3} mm",
        s.max_foot_slip * 1e3
    );
    Ok(())
}

/// The same bar at a 6.7 ms physics step (3 per control step), where the explicit servo damping
/// is unstable, with the damping integrated implicitly.
#[test]
fn stands_five_seconds_at_6_7_ms_with_implicit_damping() -> Result<()> {
    let model = RobotModel::default();
    let mut p = WorldParams::new(&model);
    p.dt = p.control_dt / 3.0;
    p.servo_integration = ServoIntegration::ImplicitDamping;
    let s = common::stand(&model, p, 0.5, 5.0)?;
    println!("standing at 6.7 ms, implicit damping: {s:?}");
    assert!(s.max_penetration < 2e-3, "{s:?}");
    assert!(s.max_height_change < 5e-3, "{s:?}");
    assert!(s.max_drift < 2e-3, "{s:?}");
    assert!(s.max_foot_slip < 2e-3, "{s:?}");
    assert!(s.max_torque <= model.config.servo.stall_torque, "{s:?}");
    Ok(())
}

#[test]
fn built_with_feet_touching() -> Result<()> {
    let model = RobotModel::default();
    let w = RobotWorld::new(&model, WorldParams::new(&model))?;
    let r = model.config.legs.foot_radius;
    for f in w.foot_positions() {
        assert!((f[2] - r).abs() < 1e-5, "foot centre at {} m", f[2]);
    }
    let q = w.joint_positions();
    for (i, leg) in irondog_core::Leg::ALL.iter().enumerate() {
        let s = model.standing_q(*leg);
        for j in 0..3 {
            assert!(
                (q[3 * i + j] - s[j]).abs() < 1e-5,
                "joint {} at {}",
                3 * i + j,
                q[3 * i + j]
            );
        }
    }
    Ok(())
}
