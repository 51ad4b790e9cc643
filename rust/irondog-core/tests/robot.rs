//! The robot config: the shipped values, the Table 2 mass budget, validation and overrides.

use irondog_core::robot::{DEFAULT_CONFIG_TOML, TABLE2};
use irondog_core::{Error, RobotConfig, RobotModel};

#[test]
fn total_mass_is_table2_to_a_tenth_of_a_gram() {
    let m = RobotModel::default();
    assert!((m.total_mass() - 2.5722).abs() < 1e-4, "{}", m.total_mass());
    let table: f64 = TABLE2
        .iter()
        .map(|r| f64::from(r.count) * r.unit_mass)
        .sum();
    assert!((table - 2.5722).abs() < 1e-9, "{table}");
}

#[test]
fn link_masses_are_the_table2_rows_they_carry() {
    let m = RobotModel::default();
    let [trunk, coxa, femur, tibia] = m.link_masses();
    let sum = |link: &str| -> f64 {
        TABLE2
            .iter()
            .filter(|r| r.link == link)
            .map(|r| f64::from(r.count) * r.unit_mass)
            .sum()
    };
    assert!((sum("trunk") - trunk).abs() < 1e-9);
    assert!((sum("coxa") - 4.0 * coxa).abs() < 1e-9);
    assert!((sum("femur") - 4.0 * femur).abs() < 1e-9);
    assert!((sum("tibia") - 4.0 * tibia).abs() < 1e-9);
    // All three servos of a leg are at the hip: the coxa servo on the trunk, the other two on
    // the coxa; none on the femur or tibia.
    let servo_links: Vec<&str> = TABLE2
        .iter()
        .filter(|r| r.part.starts_with("Actuator"))
        .map(|r| r.link)
        .collect();
    assert_eq!(servo_links, ["trunk", "coxa"]);
}

#[test]
fn shipped_values_are_the_papers() {
    let c = RobotConfig::iron_dog_mini();
    assert_eq!(c.femur.length, 0.12);
    assert_eq!(c.tibia.length, 0.17);
    // 35 kg·cm in N·m.
    assert!((c.servo.stall_torque - 35.0 * 9.80665 * 0.01).abs() < 1e-4);
    // 0.13 s per 60°.
    assert!((c.servo.no_load_speed - std::f64::consts::FRAC_PI_3 / 0.13).abs() < 1e-3);
    assert_eq!(c.servo.mass, 0.080);
}

#[test]
fn inertias_are_positive_definite_and_obey_the_triangle_inequality() {
    let m = RobotModel::default();
    for inertia in [
        m.trunk_inertia(),
        m.coxa_inertia(),
        m.femur_inertia(),
        m.tibia_inertia(),
    ] {
        let d = inertia.diagonal();
        assert!(d.iter().all(|v| *v > 0.0));
        assert!(d[0] + d[1] >= d[2] && d[1] + d[2] >= d[0] && d[0] + d[2] >= d[1]);
    }
}

fn field_of(e: Error) -> String {
    match e {
        Error::InvalidValue { field, .. } => field,
        other => panic!("expected InvalidValue, got {other:?}"),
    }
}

#[test]
fn a_negative_mass_or_length_names_the_field() {
    let o = |k: &str, v: f64| vec![(k.to_string(), toml::Value::Float(v))];
    let e = RobotConfig::with_overrides(None, &o("femur.mass", -0.1)).unwrap_err();
    assert_eq!(field_of(e.clone()), "femur.mass");
    assert!(e.to_string().contains("-0.1"), "{e}");
    let e = RobotConfig::with_overrides(None, &o("tibia.length", 0.0)).unwrap_err();
    assert_eq!(field_of(e), "tibia.length");
}

#[test]
fn an_inverted_limit_names_the_field() {
    let v = toml::Value::Array(vec![toml::Value::Float(0.5), toml::Value::Float(-0.5)]);
    let e = RobotConfig::with_overrides(None, &[("limits.coxa".to_string(), v)]).unwrap_err();
    assert_eq!(field_of(e.clone()), "limits.coxa");
    assert!(e.to_string().contains("min < max"), "{e}");
}

#[test]
fn an_unknown_key_names_the_closest_valid_keys() {
    let e = RobotConfig::with_overrides(
        None,
        &[("femur.lenght".to_string(), toml::Value::Float(0.1))],
    )
    .unwrap_err();
    match &e {
        Error::UnknownKey { key, suggestions } => {
            assert_eq!(key, "femur.lenght");
            assert_eq!(suggestions[0], "femur.length");
        }
        other => panic!("expected UnknownKey, got {other:?}"),
    }
    // Unknown keys in a partial TOML document too.
    let e = RobotConfig::with_overrides(Some("[trunk]\nmas = 1.0\n"), &[]).unwrap_err();
    assert!(
        matches!(e, Error::UnknownKey { ref suggestions, .. } if suggestions[0] == "trunk.mass"),
        "{e}"
    );
    // And in a complete document, through serde's deny_unknown_fields.
    let text = format!("{DEFAULT_CONFIG_TOML}\n[extra]\nx = 1\n");
    let e = RobotConfig::from_toml_str(&text).unwrap_err();
    assert!(e.to_string().contains("extra"), "{e}");
}

#[test]
fn overrides_apply_and_a_partial_file_merges() {
    let c = RobotConfig::with_overrides(
        Some("[trunk]\nmass = 1.5\n"),
        &[("femur.mass".to_string(), toml::Value::Float(0.09))],
    )
    .expect("valid overrides");
    assert_eq!(c.trunk.mass, 1.5);
    assert_eq!(c.femur.mass, 0.09);
    assert_eq!(c.tibia.mass, RobotConfig::iron_dog_mini().tibia.mass);
}

#[test]
fn a_wrong_type_is_a_parse_error_naming_the_key() {
    let e = RobotConfig::with_overrides(
        None,
        &[("femur.mass".to_string(), toml::Value::String("x".into()))],
    )
    .unwrap_err();
    assert!(matches!(e, Error::ConfigParse { .. }), "{e:?}");
    assert!(e.to_string().contains("mass"), "{e}");
}

#[test]
fn the_knee_limits_must_fit_the_six_bar() {
    let v = toml::Value::Array(vec![toml::Value::Float(0.1), toml::Value::Float(2.0)]);
    let e = RobotConfig::with_overrides(None, &[("limits.tibia".to_string(), v)]).unwrap_err();
    assert_eq!(field_of(e.clone()), "limits.tibia");
    assert!(e.to_string().contains("sixbar.knee_range"), "{e}");
}

fn suggestions_for(key: &str) -> Vec<String> {
    match RobotConfig::with_overrides(None, &[(key.to_string(), toml::Value::Float(1.0))]) {
        Err(Error::UnknownKey { suggestions, .. }) => suggestions,
        other => panic!("{key}: expected UnknownKey, got {other:?}"),
    }
}

#[test]
fn suggestions_look_under_the_same_table_first() {
    // A table name: its own keys, not the nearest short key elsewhere (`coxa.mass`).
    let s = suggestions_for("task");
    assert!(s.iter().all(|k| k.starts_with("task.")), "{s:?}");
    let s = suggestions_for("task.comands.vx");
    assert_eq!(s[0], "task.commands.vx", "{s:?}");
    assert!(s.iter().all(|k| k.starts_with("task.")), "{s:?}");
    let s = suggestions_for("servo.kpp");
    assert_eq!(s[0], "servo.kp", "{s:?}");
    // No shared table: the closest keys anywhere.
    assert_eq!(suggestions_for("femr.mass")[0], "femur.mass");
}

#[test]
fn optional_keys_are_unset_in_the_shipped_file_and_can_be_set() {
    let c = RobotConfig::iron_dog_mini();
    assert_eq!(
        (
            c.task.commands.vx,
            c.task.commands.vy,
            c.task.commands.yaw_rate
        ),
        (None, None, None)
    );
    assert_eq!(c.task.randomization.latency, None);
    let keys = RobotConfig::valid_keys();
    for k in irondog_core::robot::OPTIONAL_KEYS {
        assert!(keys.iter().any(|x| x == k), "{k}");
    }
    let r = toml::Value::Array(vec![toml::Value::Float(0.05), toml::Value::Float(0.1)]);
    let c = RobotConfig::with_overrides(None, &[("task.commands.vx".to_string(), r)]).unwrap();
    assert_eq!(c.task.commands.vx, Some([0.05, 0.1]));
    let c = RobotConfig::with_overrides(
        Some("[task.commands]\nyaw_rate = [-0.1, 0.1]\n[task.randomization]\nlatency = [0, 2]\n"),
        &[],
    )
    .unwrap();
    assert_eq!(c.task.commands.yaw_rate, Some([-0.1, 0.1]));
    assert_eq!(c.task.randomization.latency, Some([0, 2]));
    // The config round-trips through its TOML, set or unset.
    let text = toml::to_string(&c).unwrap();
    assert_eq!(RobotConfig::from_toml_str(&text).unwrap(), c);
    let text = toml::to_string(&RobotConfig::iron_dog_mini()).unwrap();
    assert_eq!(
        RobotConfig::from_toml_str(&text).unwrap(),
        RobotConfig::iron_dog_mini()
    );
}

#[test]
fn command_ranges_default_per_gait_and_refuse_ranges_beyond_its_limits() {
    use irondog_core::gait::Pattern;
    let c = RobotConfig::iron_dog_mini();
    for (p, vx) in [
        (Pattern::Trot, 0.2),
        (Pattern::Pace, 0.15),
        (Pattern::Creep, 0.05),
        (Pattern::Stand, 0.0),
    ] {
        let r = c.command_ranges(p).unwrap();
        assert_eq!(
            (r.vx, r.vy, r.yaw_rate),
            ([vx, vx], [0.0; 2], [0.0; 2]),
            "{p}"
        );
    }
    let with = |key: &str, lo: f64, hi: f64| {
        let v = toml::Value::Array(vec![toml::Value::Float(lo), toml::Value::Float(hi)]);
        RobotConfig::with_overrides(None, &[(format!("task.commands.{key}"), v)]).unwrap()
    };
    let e = with("vx", 0.05, 0.2)
        .command_ranges(Pattern::Pace)
        .unwrap_err();
    assert_eq!(field_of(e.clone()), "task.commands.vx");
    assert!(
        e.to_string()
            .contains("`task.commands.vx` [0.05, 0.2] exceeds `gait.pace.max_vx` 0.15"),
        "{e}"
    );
    // The same range fits the trot.
    assert_eq!(
        with("vx", 0.05, 0.2)
            .command_ranges(Pattern::Trot)
            .unwrap()
            .vx,
        [0.05, 0.2]
    );
    let e = with("vy", -0.2, 0.0)
        .command_ranges(Pattern::Trot)
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("`task.commands.vy` [-0.2, 0] exceeds `gait.trot.max_vy` 0.1"),
        "{e}"
    );
    let e = with("yaw_rate", 0.0, 0.2)
        .command_ranges(Pattern::Creep)
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("`task.commands.yaw_rate` [0, 0.2] exceeds `gait.creep.max_yaw_rate` 0.13"),
        "{e}"
    );
    let e = with("vx", 0.0, 0.1)
        .command_ranges(Pattern::Stand)
        .unwrap_err();
    assert!(e.to_string().contains("stand"), "{e}");
    assert!(with("vx", 0.0, 0.0).command_ranges(Pattern::Stand).is_ok());
    // A default command beyond its own gait's limit is refused with the config.
    let e = RobotConfig::with_overrides(
        None,
        &[("gait.creep.default_vx".to_string(), toml::Value::Float(0.1))],
    )
    .unwrap_err();
    assert_eq!(field_of(e), "gait.creep.default_vx");
}

#[test]
fn servo_calibration_keys_are_in_the_config() {
    let s = RobotConfig::iron_dog_mini().servo;
    assert_eq!(
        (s.kp, s.kd, s.armature, s.latency, s.deadband),
        (100.0, 0.5, 2.0e-3, 1, 0.0)
    );
    let c = RobotConfig::with_overrides(
        None,
        &[
            ("servo.kp".to_string(), toml::Value::Float(60.0)),
            ("servo.latency".to_string(), toml::Value::Integer(2)),
        ],
    )
    .unwrap();
    assert_eq!((c.servo.kp, c.servo.latency), (60.0, 2));
    for (key, v) in [
        ("servo.kp", toml::Value::Float(-1.0)),
        ("servo.kd", toml::Value::Float(f64::NAN)),
        ("servo.armature", toml::Value::Float(-1e-3)),
        ("servo.deadband", toml::Value::Float(-0.1)),
        ("servo.latency", toml::Value::Integer(11)),
        ("task.randomization.servo_kp", toml::Value::Float(1.0)),
        (
            "task.randomization.servo_deadband",
            toml::Value::Array(vec![toml::Value::Float(0.01), toml::Value::Float(0.0)]),
        ),
    ] {
        let e = RobotConfig::with_overrides(None, &[(key.to_string(), v)]).unwrap_err();
        assert_eq!(field_of(e), key);
    }
}

#[test]
fn the_tree_contact_keys_are_in_the_config_and_checked() {
    let t = RobotConfig::iron_dog_mini().physics.tree;
    assert_eq!(
        (t.contact_stiffness, t.contact_damping_ratio),
        (10000.0, 1.0)
    );
    let rigid = RobotConfig::with_overrides(
        None,
        &[(
            "physics.tree.contact_stiffness".to_string(),
            toml::Value::Float(f64::INFINITY),
        )],
    )
    .unwrap();
    assert_eq!(rigid.physics.tree.contact_stiffness, f64::INFINITY);
    for (key, v) in [
        ("physics.tree.contact_stiffness", 0.0),
        ("physics.tree.contact_stiffness", -5.0),
        ("physics.tree.contact_stiffness", f64::NAN),
        ("physics.tree.contact_damping_ratio", -0.1),
        ("physics.tree.contact_damping_ratio", f64::INFINITY),
    ] {
        let e = RobotConfig::with_overrides(None, &[(key.to_string(), toml::Value::Float(v))])
            .unwrap_err();
        assert_eq!(field_of(e), key);
    }
}
