//! Domain randomization: off by default, within its ranges when on, seeded.

use irondog_core::RobotConfig;
use irondog_sim::Physics;
use irondog_sim::randomize::{Episode, push};
use irondog_sim::rng::Rng;

#[test]
fn defaults_are_nominal() {
    let cfg = RobotConfig::iron_dog_mini().task.randomization;
    let mut rng = Rng::new(5);
    for _ in 0..100 {
        let e = Episode::draw(&cfg, 1, &mut rng);
        assert_eq!(e.friction, 1.0);
        assert!(e.mass_scale.iter().all(|s| *s == 1.0));
        assert_eq!(e.payload, 0.0);
        assert!(e.servo_strength.iter().all(|s| *s == 1.0));
        assert_eq!(e.latency, 1);
        assert_eq!((e.servo_kp, e.servo_kd, e.servo_armature), (1.0, 1.0, 1.0));
        assert_eq!(e.servo_deadband, None);
        assert_eq!(push(&cfg, &mut rng, 0.02), None);
    }
}

#[test]
fn ranges_and_seeding() {
    let mut cfg = RobotConfig::iron_dog_mini().task.randomization;
    cfg.friction = [0.5, 1.2];
    cfg.link_mass = 0.1;
    cfg.payload = 1.0;
    cfg.servo_strength = 0.2;
    cfg.latency = Some([0, 3]);
    cfg.servo_kp = 0.3;
    cfg.servo_kd = 0.2;
    cfg.servo_armature = 0.5;
    cfg.servo_deadband = Some([0.001, 0.004]);
    cfg.push_rate = 1.0;
    let draw = |seed| {
        let mut rng = Rng::new(seed);
        (0..500)
            .map(|_| (Episode::draw(&cfg, 1, &mut rng), push(&cfg, &mut rng, 0.02)))
            .collect::<Vec<_>>()
    };
    let a = draw(9);
    assert_eq!(a, draw(9));
    let mut latencies = [0usize; 4];
    let mut pushes = 0;
    for (e, p) in &a {
        assert!((0.5..=1.2).contains(&e.friction));
        assert!(e.mass_scale.iter().all(|s| (0.9..=1.1).contains(s)));
        assert!((0.0..=1.0).contains(&e.payload));
        assert!(e.servo_strength.iter().all(|s| (0.8..=1.2).contains(s)));
        assert!((0.7..=1.3).contains(&e.servo_kp), "{}", e.servo_kp);
        assert!((0.8..=1.2).contains(&e.servo_kd), "{}", e.servo_kd);
        assert!(
            (0.5..=1.5).contains(&e.servo_armature),
            "{}",
            e.servo_armature
        );
        let d = e.servo_deadband.expect("drawn");
        assert!((0.001..=0.004).contains(&d), "{d}");
        latencies[e.latency as usize] += 1;
        if let Some(v) = p {
            pushes += 1;
            assert!(v[0].hypot(v[1]) <= cfg.push_velocity + 1e-12);
        }
    }
    assert!(latencies.iter().all(|n| *n > 50), "{latencies:?}");
    // 500 steps of 20 ms at 1 push/s: about 10.
    assert!((3..=20).contains(&pushes), "{pushes}");
}

#[test]
fn invalid_settings_name_the_field() {
    let o = |k: &str, v: toml::Value| vec![(k.to_string(), v)];
    let e = RobotConfig::with_overrides(
        None,
        &o("task.randomization.link_mass", toml::Value::Float(-0.1)),
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("task.randomization.link_mass"),
        "{e}"
    );
    let lat = toml::Value::Array(vec![toml::Value::Integer(3), toml::Value::Integer(1)]);
    let e = RobotConfig::with_overrides(None, &o("task.randomization.latency", lat)).unwrap_err();
    assert!(e.to_string().contains("task.randomization.latency"), "{e}");
}

/// The `[servo]` calibration reaches the world, and the randomization scales it per episode:
/// nominal with the defaults, within its fractions when on, the same for a seed.
#[test]
fn servo_calibration_and_its_randomization_reach_the_world() -> irondog_sim::Result<()> {
    use irondog_core::RobotModel;
    use irondog_sim::{Env, EnvOptions};
    let servo = |env: &Env| {
        let p = &env.world().expect("reset").params().servo;
        (p.kp, p.kd, p.armature, p.latency_steps, p.deadband)
    };
    let mut e = Env::new(&RobotModel::default(), EnvOptions::default())?;
    e.reset(4)?;
    assert_eq!(servo(&e), (100.0, 0.5, 2.0e-3, 1, 0.0));
    let o = |k: &str, v: toml::Value| (k.to_string(), v);
    let cfg = RobotConfig::with_overrides(
        None,
        &[
            o("servo.kp", toml::Value::Float(80.0)),
            o("servo.latency", toml::Value::Integer(2)),
            o("servo.deadband", toml::Value::Float(0.002)),
            o("task.randomization.servo_kp", toml::Value::Float(0.2)),
            o("task.randomization.servo_kd", toml::Value::Float(0.1)),
            o("task.randomization.servo_armature", toml::Value::Float(0.5)),
            o(
                "task.randomization.servo_deadband",
                toml::Value::Array(vec![toml::Value::Float(0.001), toml::Value::Float(0.003)]),
            ),
        ],
    )?;
    let mut e = Env::new(&RobotModel::new(cfg), EnvOptions::default())?;
    let mut seen = Vec::new();
    for seed in 0..20 {
        e.reset(seed)?;
        let (kp, kd, arm, latency, deadband) = servo(&e);
        assert!((64.0..=96.0).contains(&kp), "{kp}");
        assert!((0.45..=0.55).contains(&kd), "{kd}");
        assert!((1.0e-3..=3.0e-3).contains(&arm), "{arm}");
        assert_eq!(latency, 2, "no latency range: servo.latency");
        assert!((0.001..=0.003).contains(&deadband), "{deadband}");
        seen.push(kp);
    }
    e.reset(3)?;
    assert_eq!(servo(&e).0, seen[3], "seeded");
    assert!(seen.iter().any(|k| (k - seen[0]).abs() > 1.0), "{seen:?}");
    Ok(())
}
