//! (a) Standing 5 s in the Table 5 pose on flat ground.

mod common;

use irondog_core::RobotModel;
use irondog_core::config::EngineKind;
use irondog_sim::params::ServoIntegration;
use irondog_sim::{Ground, Result, RobotWorld, WorldParams};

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

/// The same bar on the tree engine at its default (implicit) servo PD, at 5 ms and at 10 ms.
#[test]
fn the_tree_engine_stands_five_seconds() -> Result<()> {
    let model = RobotModel::default();
    for dt in [0.005, 0.01] {
        let mut p = WorldParams::new(&model);
        p.engine = EngineKind::Tree;
        p.dt = dt;
        let s = common::stand(&model, p, 0.5, 5.0)?;
        println!("tree engine standing at {} ms: {s:?}", dt * 1e3);
        assert!(s.max_penetration < 2e-3, "{s:?}");
        assert!(s.max_height_change < 5e-3, "{s:?}");
        assert!(s.max_drift < 2e-3, "{s:?}");
        assert!(s.max_foot_slip < 2e-3, "{s:?}");
        assert!(s.max_torque <= model.config.servo.stall_torque, "{s:?}");
    }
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

/// The horizontal travel (m) of each foot centre over `seconds` of holding the start pose,
/// after a 0.5 s landing.
fn foot_travel(model: &RobotModel, p: WorldParams, seconds: f64) -> Result<[f64; 4]> {
    let mut w = RobotWorld::new(model, p)?;
    let hold = w.servo_angles();
    let control_dt = w.params().control_dt;
    let steps = |s: f64| (s / control_dt).round() as usize;
    for _ in 0..steps(0.5) {
        w.command_servos(&hold)?;
        w.step_control()?;
    }
    let start = w.foot_positions();
    for _ in 0..steps(seconds) {
        w.command_servos(&hold)?;
        w.step_control()?;
    }
    let end = w.foot_positions();
    Ok(std::array::from_fn(|i| {
        (end[i][0] - start[i][0]).hypot(end[i][1] - start[i][1])
    }))
}

/// The anchored foot friction (the default) holds standing feet where they landed (rapier's
/// friction alone, printed beside it, lets them creep).
#[test]
fn anchored_feet_do_not_creep() -> Result<()> {
    let model = RobotModel::default();
    let p = WorldParams::new(&model);
    assert!(p.foot_anchor.is_some(), "anchored by default");
    let anchored = foot_travel(&model, p.clone(), 10.0)?;
    let free = foot_travel(
        &model,
        WorldParams {
            foot_anchor: None,
            ..p
        },
        10.0,
    )?;
    let mm = |v: [f64; 4]| v.map(|d| d * 1e3);
    println!(
        "foot travel over 10 s (mm): anchored {:?}, rapier's friction alone {:?}",
        mm(anchored),
        mm(free)
    );
    // Under 2 µm/s: what is left is the legs settling (the foot centres roll with the tibias).
    let worst = anchored.iter().copied().fold(0.0, f64::max);
    assert!(worst < 0.02e-3, "anchored feet creep {:.4} mm", worst * 1e3);
    Ok(())
}

/// The anchors never hold beyond the Coulomb limit: on a 5° slope (tan 5° = 0.087) with a
/// friction coefficient of 0.05 the standing robot slides downhill.
#[test]
fn anchored_feet_slide_beyond_the_friction_limit() -> Result<()> {
    let model = RobotModel::default();
    let mut terrain = model.config.task.terrain.clone();
    terrain.slope_angle = 5f64.to_radians();
    let travel = |friction: f64| {
        foot_travel(
            &model,
            WorldParams {
                friction,
                ground: Ground::Slope(terrain.clone()),
                ..WorldParams::new(&model)
            },
            2.0,
        )
    };
    let slippery = travel(0.05)?;
    let grippy = travel(1.0)?;
    println!("foot travel over 2 s on a 5° slope (m): μ 0.05 {slippery:?}, μ 1 {grippy:?}");
    assert!(slippery.iter().all(|d| *d > 0.05), "{slippery:?}");
    assert!(grippy.iter().all(|d| *d < 1e-3), "{grippy:?}");
    Ok(())
}
