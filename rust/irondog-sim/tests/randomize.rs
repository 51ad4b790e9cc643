//! Domain randomization: off by default, within its ranges when on, seeded.

use irondog_core::RobotConfig;
use irondog_sim::randomize::{Episode, push};
use irondog_sim::rng::Rng;

#[test]
fn defaults_are_nominal() {
    let cfg = RobotConfig::iron_dog_mini().task.randomization;
    let mut rng = Rng::new(5);
    for _ in 0..100 {
        let e = Episode::draw(&cfg, &mut rng);
        assert_eq!(e.friction, 1.0);
        assert!(e.mass_scale.iter().all(|s| *s == 1.0));
        assert_eq!(e.payload, 0.0);
        assert!(e.servo_strength.iter().all(|s| *s == 1.0));
        assert_eq!(e.latency, 1);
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
    cfg.latency = [0, 3];
    cfg.push_rate = 1.0;
    let draw = |seed| {
        let mut rng = Rng::new(seed);
        (0..500)
            .map(|_| (Episode::draw(&cfg, &mut rng), push(&cfg, &mut rng, 0.02)))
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
