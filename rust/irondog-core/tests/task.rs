//! The task's observation layout and config validation.

use irondog_core::task::{OBS_LAYOUT, OBS_SIZE, obs_offset};
use irondog_core::{Error, RobotConfig};

#[test]
fn observation_layout() {
    assert_eq!(OBS_SIZE, 2 + 3 + 3 + 12 + 12 + 12 + 8 + 3);
    assert_eq!(obs_offset("imu_roll_pitch"), Some(0));
    assert_eq!(obs_offset("servo_angle"), Some(8));
    assert_eq!(obs_offset("command"), Some(OBS_SIZE - 3));
    assert_eq!(obs_offset("nope"), None);
    let mut names: Vec<&str> = OBS_LAYOUT.iter().map(|f| f.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), OBS_LAYOUT.len());
}

#[test]
fn task_overrides_and_errors_name_the_field() {
    let o = |k: &str, v: f64| vec![(k.to_string(), toml::Value::Float(v))];
    let c =
        RobotConfig::with_overrides(None, &o("task.reward.scales.energy", -2e-3)).expect("valid");
    assert_eq!(c.task.reward.scales.get("energy"), Some(-2e-3));
    for key in [
        "task.control_dt",
        "task.termination.min_height",
        "task.action.foot_scale",
    ] {
        match RobotConfig::with_overrides(None, &o(key, 0.0)) {
            Err(Error::InvalidValue { field, .. }) => assert_eq!(field, key),
            other => panic!("{key}: expected InvalidValue, got {other:?}"),
        }
    }
    match RobotConfig::with_overrides(None, &o("task.commands.heading_stiffness", -1.0)) {
        Err(Error::InvalidValue { field, message }) => {
            assert_eq!(field, "task.commands.heading_stiffness");
            assert!(
                message.contains(">= 0") && message.contains("got -1"),
                "{message}"
            );
        }
        other => panic!("expected InvalidValue, got {other:?}"),
    }
    let v = toml::Value::Array(vec![toml::Value::Float(0.2), toml::Value::Float(0.1)]);
    match RobotConfig::with_overrides(None, &[("task.commands.vx".to_string(), v)]) {
        Err(Error::InvalidValue { field, .. }) => assert_eq!(field, "task.commands.vx"),
        other => panic!("expected InvalidValue, got {other:?}"),
    }
}

#[test]
fn physics_dt_must_divide_the_control_step() {
    let o = |k: &str, v: f64| vec![(k.to_string(), toml::Value::Float(v))];
    let c = RobotConfig::with_overrides(None, &o("task.physics_dt", 0.004)).expect("0.02 / 0.004");
    assert_eq!(c.task.physics_dt, 0.004);
    for bad in [0.0, -0.005, 0.003, 0.03] {
        match RobotConfig::with_overrides(None, &o("task.physics_dt", bad)) {
            Err(Error::InvalidValue { field, .. }) => assert_eq!(field, "task.physics_dt"),
            other => panic!("physics_dt {bad}: expected InvalidValue, got {other:?}"),
        }
    }
}
