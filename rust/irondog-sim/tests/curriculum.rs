//! The terrain curriculum and the legged_gym terms on the engines: a level moves by the rule,
//! its ground has its amplitude, the levels are deterministic whatever the batch size or thread
//! count; the trot's touchdowns and a collapsed robot's link contacts reach the reward terms on
//! both engines. Short rollouts (debug builds).

use irondog_core::config::EngineKind;
use irondog_core::reward::REWARD_TABLE;
use irondog_core::task::OBS_SIZE;
use irondog_core::{RobotConfig, RobotModel};
use irondog_sim::batch::ACTION_SIZE;
use irondog_sim::env::N_REWARD_TERMS;
use irondog_sim::rng::Rng;
use irondog_sim::task::ActionMode;
use irondog_sim::terrain::{CURRICULUM_VARIANTS, TerrainKind, TerrainLevels};
use irondog_sim::{BatchSim, Env, EnvOptions, Physics, Result};
use toml::Value;

const STEPS: u32 = 40;

fn model_with(extra: &[(&str, Value)]) -> RobotModel {
    let mut o: Vec<(String, Value)> = vec![
        ("task.terrain.curriculum".into(), Value::Boolean(true)),
        ("task.terrain.curriculum_levels".into(), Value::Integer(4)),
        ("task.terrain.rough_amplitude".into(), Value::Float(0.03)),
        (
            "task.max_episode_steps".into(),
            Value::Integer(i64::from(STEPS)),
        ),
    ];
    o.extend(extra.iter().map(|(k, v)| (k.to_string(), v.clone())));
    RobotModel::new(RobotConfig::with_overrides(None, &o).expect("valid overrides"))
}

fn rough() -> EnvOptions {
    EnvOptions {
        terrain: TerrainKind::Rough,
        ..EnvOptions::default()
    }
}

/// The action of an env at a step: small seeded residuals (±1.5 mm of foot offset: larger ones
/// walk the trot backwards), the same in every batch.
fn action(seed: u64, step: u32) -> [f32; ACTION_SIZE] {
    let mut r = Rng::new(seed << 20 | u64::from(step));
    std::array::from_fn(|_| (0.05 * r.range(-1.0, 1.0)) as f32)
}

/// Run one episode of `e` to its end (a fall or the time limit).
fn run_episode(e: &mut Env, seed: u64) -> Result<()> {
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; N_REWARD_TERMS];
    for step in 0..STEPS {
        let info = e.step(&action(seed, step), &mut obs, &mut terms)?;
        assert_eq!(info.terrain_level, e.terrain_level());
        if info.terminated || info.truncated {
            break;
        }
    }
    Ok(())
}

/// The level the rule gives after the episode `e` just ran.
fn rule(e: &Env) -> u32 {
    let t = &e.task_config().terrain;
    let c = e.sampled_command();
    let commanded = c.vx.hypot(c.vy) * f64::from(STEPS) * e.dt();
    let level = e.terrain_level();
    if e.progress() > t.curriculum_up * commanded {
        (level + 1).min(t.curriculum_levels - 1)
    } else if e.progress() < t.curriculum_down * commanded {
        level.saturating_sub(1)
    } else {
        level
    }
}

/// Episodes of one env: (level, progress) of each, checking the rule at every reset.
fn levels_by_the_rule(model: &RobotModel, episodes: u64) -> Result<Vec<u32>> {
    let mut e = Env::new(model, rough())?;
    e.reset(0)?;
    assert_eq!(
        e.terrain_level(),
        model.config.task.terrain.curriculum_start
    );
    let mut levels = vec![e.terrain_level()];
    for k in 1..=episodes {
        run_episode(&mut e, k)?;
        let want = rule(&e);
        e.reset(k)?;
        assert_eq!(e.terrain_level(), want, "episode {k}");
        // A reset without a step in between keeps the level.
        e.reset(k)?;
        assert_eq!(e.terrain_level(), want, "episode {k}, reset twice");
        levels.push(e.terrain_level());
    }
    Ok(levels)
}

#[test]
fn an_env_walking_far_enough_climbs_to_the_last_level_and_stays() -> Result<()> {
    // Up above a tiny fraction of the commanded distance: the trot's 0.8 s walks farther.
    let m = model_with(&[
        ("task.terrain.curriculum_up", Value::Float(1e-6)),
        ("task.terrain.curriculum_down", Value::Float(0.0)),
    ]);
    let levels = levels_by_the_rule(&m, 5)?;
    assert_eq!(levels, [0, 1, 2, 3, 3, 3], "clamped at levels - 1");
    Ok(())
}

#[test]
fn an_env_walking_too_little_goes_down_to_level_zero_and_stays() -> Result<()> {
    let m = model_with(&[
        ("task.terrain.curriculum_start", Value::Integer(3)),
        ("task.terrain.curriculum_up", Value::Float(50.0)),
        ("task.terrain.curriculum_down", Value::Float(50.0)),
    ]);
    let levels = levels_by_the_rule(&m, 5)?;
    assert_eq!(levels, [3, 2, 1, 0, 0, 0], "clamped at 0");
    Ok(())
}

#[test]
fn the_default_rule_holds_episode_by_episode() -> Result<()> {
    let m = model_with(&[("task.terrain.curriculum_start", Value::Integer(2))]);
    levels_by_the_rule(&m, 4)?;
    Ok(())
}

#[test]
fn each_level_has_its_amplitude_and_level_zero_is_flat() -> Result<()> {
    let m = model_with(&[]);
    let t = &m.config.task.terrain;
    let levels = TerrainLevels::new(t);
    assert_eq!(levels.levels(), 4);
    assert!(levels.ground(0, 0).is_none(), "level 0 is flat");
    assert!(levels.ground(4, 0).is_none());
    for l in 1..4u32 {
        let amp = t.rough_amplitude * f64::from(l) / 3.0;
        let mut seen = Vec::new();
        for pick in 0..CURRICULUM_VARIANTS as u64 {
            let h = levels.ground(l, pick).expect("a ground");
            let peak = h.heights.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            assert!(
                (peak - amp).abs() < 1e-12,
                "level {l}: peak {peak}, want {amp}"
            );
            seen.push(h);
        }
        assert_ne!(seen[0], seen[1], "the variants differ");
        assert_eq!(
            levels.ground(l, 0),
            levels.ground(l, CURRICULUM_VARIANTS as u64)
        );
    }
    // The env's world stands on its level's ground.
    let mut e = Env::new(&m, rough())?;
    e.reset(3)?;
    let w = e.world().expect("reset");
    assert_eq!(w.ground_height(1.0, 0.7), 0.0, "level 0");
    let start3 = model_with(&[("task.terrain.curriculum_start", Value::Integer(3))]);
    let mut e = Env::new(&start3, rough())?;
    e.reset(3)?;
    let w = e.world().expect("reset");
    let peak = (0..200)
        .map(|k| w.ground_height(-2.0 + 0.02 * f64::from(k), 0.7).abs())
        .fold(0.0_f64, f64::max);
    assert!(
        peak > 0.3 * t.rough_amplitude && peak <= t.rough_amplitude + 1e-9,
        "{peak}"
    );
    // Without the curriculum the rough terrain is at its full amplitude: the last level.
    let off = RobotModel::default();
    let e = Env::new(&off, rough())?;
    assert_eq!(
        e.terrain_level(),
        off.config.task.terrain.curriculum_levels - 1
    );
    assert_eq!(Env::new(&off, EnvOptions::default())?.terrain_level(), 0);
    Ok(())
}

/// Env `first + i`'s terrain levels over `episodes` auto-resets (env j's k-th episode seeded
/// 1000·k + j), in a batch of `n` on `threads` threads.
fn batch_levels(n: usize, threads: usize, first: usize, steps: u32) -> Result<Vec<Vec<u32>>> {
    let m = model_with(&[
        ("task.terrain.curriculum_up", Value::Float(0.3)),
        ("task.terrain.curriculum_down", Value::Float(0.1)),
    ]);
    let mut b = BatchSim::new(&m, rough(), n, threads)?;
    let seeds: Vec<u64> = (0..n).map(|i| (first + i) as u64).collect();
    let idx: Vec<usize> = (0..n).collect();
    b.reset_subset(&idx, &seeds)?;
    let mut episode = vec![0u64; n];
    let mut out: Vec<Vec<u32>> = b.terrain_levels().into_iter().map(|l| vec![l]).collect();
    let mut t = vec![0u32; n];
    for _ in 0..steps {
        let actions: Vec<f32> = (0..n)
            .flat_map(|i| action(1000 * episode[i] + (first + i) as u64, t[i]))
            .collect();
        b.step(&actions)?;
        let (mut done, mut next) = (Vec::new(), Vec::new());
        for i in 0..n {
            t[i] += 1;
            if b.terminated()[i] != 0 || b.truncated()[i] != 0 {
                episode[i] += 1;
                t[i] = 0;
                done.push(i);
                next.push(1000 * episode[i] + (first + i) as u64);
            }
        }
        b.reset_subset(&done, &next)?;
        for &i in &done {
            out[i].push(b.terrain_levels()[i]);
        }
    }
    Ok(out)
}

#[test]
fn levels_do_not_depend_on_the_batch_size_or_threads() -> Result<()> {
    let steps = 3 * STEPS + 5;
    let three_two = batch_levels(3, 2, 0, steps)?;
    let three_one = batch_levels(3, 1, 0, steps)?;
    assert_eq!(three_two, three_one, "1 vs 2 threads");
    for i in [0, 2] {
        let single = batch_levels(1, 1, i, steps)?;
        assert_eq!(single[0], three_two[i], "env {i}: N = 1 vs N = 3");
    }
    assert!(three_two.iter().all(|l| l.len() >= 4), "{three_two:?}");
    assert!(
        three_two.iter().flatten().any(|&l| l > 0),
        "some env climbed: {three_two:?}"
    );
    Ok(())
}

fn term(key: &str) -> usize {
    REWARD_TABLE
        .iter()
        .position(|t| t.key == key)
        .expect("a term")
}

fn engine(e: EngineKind) -> Value {
    Value::String(
        match e {
            EngineKind::Tree => "tree",
            EngineKind::Rapier => "rapier",
        }
        .to_string(),
    )
}

#[test]
fn the_trots_touchdowns_earn_feet_air_time_on_both_engines() -> Result<()> {
    for kind in [EngineKind::Tree, EngineKind::Rapier] {
        let m = model_with(&[
            ("physics.engine", engine(kind)),
            ("task.reward.scales.feet_air_time", Value::Float(1.0)),
            ("task.reward.feet_air_time_target", Value::Float(0.0)),
        ]);
        let mut e = Env::new(&m, EnvOptions::default())?;
        e.reset(1)?;
        let (fa, mut obs, mut terms) = (
            term("feet_air_time"),
            [0.0f32; OBS_SIZE],
            [0.0f32; N_REWARD_TERMS],
        );
        let mut earned = Vec::new();
        for _ in 0..STEPS {
            let info = e.step(&[0.0; 12], &mut obs, &mut terms)?;
            assert!(!info.terminated, "{kind:?}");
            if terms[fa] > 0.0 {
                earned.push(terms[fa]);
            }
        }
        // Over 0.8 s the trot's feet swing, for up to its 0.25 s swing (shorter from the
        // standing start); with a zero target a touchdown earns its air time.
        assert!(earned.len() >= 4, "{kind:?}: {earned:?}");
        assert!(
            earned.iter().filter(|&&v| v >= 0.15).count() >= 2,
            "{kind:?}: {earned:?}"
        );
        assert!(earned.iter().all(|&v| v <= 1.1), "{kind:?}: {earned:?}");
    }
    Ok(())
}

#[test]
fn a_collapsed_robot_counts_its_links_on_the_ground_on_both_engines() -> Result<()> {
    for kind in [EngineKind::Tree, EngineKind::Rapier] {
        let m = model_with(&[
            ("physics.engine", engine(kind)),
            ("task.reward.scales.collision", Value::Float(-1.0)),
            ("task.termination.min_height", Value::Float(0.001)),
            ("task.termination.max_tilt", Value::Float(1.5)),
        ]);
        let opts = EnvOptions {
            action_mode: ActionMode::Joint,
            ..EnvOptions::default()
        };
        let mut e = Env::new(&m, opts)?;
        e.reset(1)?;
        let (co, mut obs, mut terms) = (
            term("collision"),
            [0.0f32; OBS_SIZE],
            [0.0f32; N_REWARD_TERMS],
        );
        let mut standing = true;
        let mut most = 0.0f32;
        for step in 0..STEPS {
            // Standing first (the baseline's targets), then every joint at its lower limit.
            let a = if step < 5 {
                e.baseline_action()?
            } else {
                [-1.0; 12]
            };
            e.step(&a, &mut obs, &mut terms)?;
            if step < 5 {
                standing &= terms[co] == 0.0;
            }
            most = most.min(terms[co]);
            let n = e.world().map(|w| w.link_contacts()).unwrap_or(0);
            assert_eq!(terms[co], -(n as f32), "{kind:?}");
        }
        assert!(standing, "{kind:?}: no link touches while standing");
        assert!(
            most <= -1.0,
            "{kind:?}: the collapsed robot's links touch ({most})"
        );
    }
    Ok(())
}
