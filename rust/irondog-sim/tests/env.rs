//! One robot episode: the baseline action, the reward terms, determinism, termination,
//! truncation, recovery from a corrupted state and the heading hold. Short rollouts (debug
//! builds).

use irondog_core::Error as CoreError;
use irondog_core::gait::Pattern;
use irondog_core::task::OBS_SIZE;
use irondog_core::{RobotConfig, RobotModel};
use irondog_sim::Physics;
use irondog_sim::env::N_REWARD_TERMS;
use irondog_sim::rng::Rng;
use irondog_sim::task::ActionMode;
use irondog_sim::terrain::TerrainKind;
use irondog_sim::{Env, EnvOptions, Error, Result, StepInfo};

fn env(mode: ActionMode, terrain: TerrainKind) -> Result<Env> {
    Env::new(
        &RobotModel::default(),
        EnvOptions {
            action_mode: mode,
            terrain,
            ..EnvOptions::default()
        },
    )
}

fn random_action(rng: &mut Rng, scale: f64) -> [f32; 12] {
    std::array::from_fn(|_| (scale * rng.range(-1.0, 1.0)) as f32)
}

struct Rollout {
    obs: Vec<u32>,
    rewards: Vec<u32>,
    state: Vec<u32>,
    infos: Vec<StepInfo>,
}

fn rollout(e: &mut Env, seed: u64, steps: usize) -> Result<Rollout> {
    e.reset(seed)?;
    let mut rng = Rng::new(seed ^ 0xA5A5);
    let mut out = Rollout {
        obs: e.observation().iter().map(|v| v.to_bits()).collect(),
        rewards: Vec::new(),
        state: Vec::new(),
        infos: Vec::new(),
    };
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; N_REWARD_TERMS];
    for _ in 0..steps {
        let a = random_action(&mut rng, 0.3);
        let info = e.step(&a, &mut obs, &mut terms)?;
        out.obs.extend(obs.iter().map(|v| v.to_bits()));
        out.rewards.push(info.reward.to_bits());
        out.rewards.extend(terms.iter().map(|v| v.to_bits()));
        out.infos.push(info);
    }
    if let Some(w) = e.world() {
        out.state = w.state_bits();
    }
    Ok(out)
}

#[test]
fn zero_residual_action_is_the_baseline_trot() -> Result<()> {
    for mode in [ActionMode::ResidualFoot, ActionMode::ResidualJoint] {
        let mut e = env(mode, TerrainKind::Flat)?;
        e.reset(3)?;
        let mut obs = [0.0f32; OBS_SIZE];
        let mut terms = [0.0f32; N_REWARD_TERMS];
        for _ in 0..10 {
            let (q, clamped) = e.targets_for(&[0.0; 12])?;
            assert_eq!(q, e.baseline_targets()?, "{mode:?} at step {}", e.steps());
            assert_eq!(clamped, 0);
            let info = e.step(&[0.0; 12], &mut obs, &mut terms)?;
            assert!(!info.terminated && !info.sim_unstable, "{info:?}");
        }
    }
    Ok(())
}

#[test]
fn reward_is_the_sum_of_its_terms_and_the_observation_is_finite() -> Result<()> {
    let mut e = env(ActionMode::ResidualFoot, TerrainKind::Flat)?;
    let r = rollout(&mut e, 11, 15)?;
    assert_eq!(r.obs.len(), 16 * OBS_SIZE);
    for (k, info) in r.infos.iter().enumerate() {
        let row = N_REWARD_TERMS + 1;
        let terms: Vec<f32> = r.rewards[row * k + 1..row * (k + 1)]
            .iter()
            .map(|b| f32::from_bits(*b))
            .collect();
        let sum: f32 = terms.iter().sum();
        assert_eq!(info.reward.to_bits(), sum.to_bits(), "step {k}");
        assert!(terms[N_REWARD_TERMS - 1] > 0.0, "alive while standing");
        assert!(!info.terminated && !info.truncated);
        assert!(info.roll.abs() < 0.3 && info.pitch.abs() < 0.3);
    }
    assert!(r.obs.iter().all(|b| f32::from_bits(*b).is_finite()));
    // The command sits at the end of the observation (default: vx = 0.2).
    let obs0: Vec<f32> = r.obs[..OBS_SIZE]
        .iter()
        .map(|b| f32::from_bits(*b))
        .collect();
    assert!((obs0[OBS_SIZE - 3] - 0.2).abs() < 1e-6);
    // The accelerometer reads about +g on z at rest.
    assert!((obs0[7] - 9.81).abs() < 0.5, "{}", obs0[7]);
    Ok(())
}

#[test]
fn the_same_seed_gives_a_bit_identical_rollout() -> Result<()> {
    let mut a = env(ActionMode::ResidualFoot, TerrainKind::Flat)?;
    let mut b = env(ActionMode::ResidualFoot, TerrainKind::Flat)?;
    let ra = rollout(&mut a, 5, 12)?;
    // b first runs another episode: a reset leaves no trace of the previous one.
    rollout(&mut b, 9, 4)?;
    let rb = rollout(&mut b, 5, 12)?;
    assert_eq!(ra.obs, rb.obs);
    assert_eq!(ra.rewards, rb.rewards);
    assert_eq!(ra.state, rb.state);
    let rc = rollout(&mut b, 6, 12)?;
    assert_ne!(ra.obs, rc.obs, "another seed, another episode");
    Ok(())
}

#[test]
fn a_corrupted_state_ends_the_episode_as_unstable() -> Result<()> {
    let mut e = env(ActionMode::ResidualFoot, TerrainKind::Flat)?;
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; N_REWARD_TERMS];
    // A NaN inside the physics step.
    e.reset(1)?;
    e.step(&[0.0; 12], &mut obs, &mut terms)?;
    e.corrupt_next_step();
    let info = e.step(&[0.0; 12], &mut obs, &mut terms)?;
    assert!(info.sim_unstable && info.terminated, "{info:?}");
    assert!(obs.iter().all(|v| *v == 0.0) && terms.iter().all(|v| *v == 0.0));
    let again = e.step(&[0.0; 12], &mut obs, &mut terms)?;
    assert!(again.sim_unstable, "stays unstable until the reset");
    // An exploded trunk velocity.
    e.reset(1)?;
    if let Some(w) = e.world_mut() {
        w.add_trunk_velocity([1.0e9, 0.0, 0.0]);
    }
    let info = e.step(&[0.0; 12], &mut obs, &mut terms)?;
    assert!(info.sim_unstable && info.terminated, "{info:?}");
    // A NaN velocity.
    e.reset(1)?;
    if let Some(w) = e.world_mut() {
        w.add_trunk_velocity([f64::NAN, 0.0, 0.0]);
    }
    let info = e.step(&[0.0; 12], &mut obs, &mut terms)?;
    assert!(info.sim_unstable && info.terminated, "{info:?}");
    // A reset recovers.
    e.reset(1)?;
    let info = e.step(&[0.0; 12], &mut obs, &mut terms)?;
    assert!(!info.sim_unstable && !info.terminated, "{info:?}");
    Ok(())
}

/// `sim_unstable` is a blow-up and nothing else: an error inside a step that is not one is
/// returned (`StepFailed`, carrying its message), and the env refuses to step until a reset.
#[test]
fn a_non_physics_error_in_a_step_is_returned_not_reported_unstable() -> Result<()> {
    for mode in [
        ActionMode::ResidualFoot,
        ActionMode::ResidualJoint,
        ActionMode::Joint,
    ] {
        let mut e = env(mode, TerrainKind::Flat)?;
        let mut obs = [0.0f32; OBS_SIZE];
        let mut terms = [0.0f32; N_REWARD_TERMS];
        e.reset(1)?;
        e.step(&[0.0; 12], &mut obs, &mut terms)?;
        e.fail_next_step();
        match e.step(&[0.0; 12], &mut obs, &mut terms) {
            Err(Error::StepFailed { env, step, source }) => {
                assert_eq!((env, step), (None, 1), "{mode:?}");
                assert!(source.to_string().contains("injected"), "{source}");
            }
            other => panic!("{mode:?}: expected StepFailed, got {other:?}"),
        }
        let again = e.step(&[0.0; 12], &mut obs, &mut terms).unwrap_err();
        assert!(again.to_string().contains("reset"), "{again}");
        e.reset(1)?;
        let info = e.step(&[0.0; 12], &mut obs, &mut terms)?;
        assert!(!info.sim_unstable && !info.terminated, "{info:?}");
    }
    Ok(())
}

fn field(e: &Error) -> String {
    match e {
        Error::Core(CoreError::InvalidValue { field, .. }) => field.clone(),
        other => panic!("expected a config error, got {other:?}"),
    }
}

/// Every gait builds and steps with the shipped config (its own default command); a command
/// range outside the limits of the gait in use is refused when the env is built.
#[test]
fn each_gait_uses_its_default_command_and_refuses_ranges_beyond_its_limits() -> Result<()> {
    let m = RobotModel::default();
    for (pattern, vx) in [
        (Pattern::Trot, 0.2),
        (Pattern::Pace, 0.15),
        (Pattern::Creep, 0.05),
        (Pattern::Stand, 0.0),
    ] {
        let opts = EnvOptions {
            pattern,
            ..EnvOptions::default()
        };
        let mut e = Env::new(&m, opts.clone())?;
        assert_eq!(e.command_ranges().vx, [vx, vx], "{pattern}");
        e.reset(0)?;
        assert_eq!(e.command().vx, vx);
        let mut obs = [0.0f32; OBS_SIZE];
        let mut terms = [0.0f32; N_REWARD_TERMS];
        for _ in 0..5 {
            let info = e.step(&[0.0; 12], &mut obs, &mut terms)?;
            assert!(
                !info.sim_unstable && !info.terminated,
                "{pattern}: {info:?}"
            );
        }
        // Beyond the limits: a config error naming both keys, at construction.
        let over = toml::Value::Array(vec![toml::Value::Float(0.05), toml::Value::Float(0.3)]);
        let bad = model_with(&[("task.commands.vx", over)]);
        let err = Env::new(&bad, opts).err().expect("refused");
        assert_eq!(field(&err), "task.commands.vx");
        let text = err.to_string();
        assert!(text.contains("[0.05, 0.3]"), "{text}");
        if pattern != Pattern::Stand {
            assert!(text.contains(&format!("gait.{pattern}.max_vx")), "{text}");
        } else {
            assert!(text.contains("stand"), "{text}");
        }
    }
    Ok(())
}

#[test]
fn bad_arguments_are_errors() -> Result<()> {
    let mut e = env(ActionMode::Joint, TerrainKind::Flat)?;
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; N_REWARD_TERMS];
    assert!(
        e.step(&[0.0; 12], &mut obs, &mut terms).is_err(),
        "before reset"
    );
    e.reset(0)?;
    assert!(e.step(&[0.0; 12], &mut obs[..10], &mut terms).is_err());
    let mut a = [0.0f32; 12];
    a[4] = f32::NAN;
    assert!(e.step(&a, &mut obs, &mut terms).is_err());
    Ok(())
}

#[test]
fn truncation_and_falls() -> Result<()> {
    let mut cfg = RobotConfig::iron_dog_mini();
    cfg.task.max_episode_steps = 3;
    let m = RobotModel::new(cfg);
    let mut e = Env::new(&m, EnvOptions::default())?;
    e.reset(2)?;
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; N_REWARD_TERMS];
    let infos: Vec<StepInfo> = (0..3)
        .map(|_| e.step(&[0.0; 12], &mut obs, &mut terms))
        .collect::<Result<_>>()?;
    assert_eq!(
        infos.iter().map(|i| i.truncated).collect::<Vec<_>>(),
        [false, false, true]
    );
    // Joint mode, every joint at its lower limit: the robot collapses.
    let mut e = env(ActionMode::Joint, TerrainKind::Flat)?;
    e.reset(2)?;
    let mut fell = false;
    for _ in 0..50 {
        let info = e.step(
            &[
                -1.0, 1.0, 1.0, -1.0, -1.0, 1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 1.0,
            ],
            &mut obs,
            &mut terms,
        )?;
        assert!(!info.sim_unstable);
        if info.terminated {
            fell = true;
            let alive = irondog_core::reward::REWARD_TERMS
                .iter()
                .position(|t| *t == "reward_alive")
                .expect("the alive bonus");
            assert_eq!(terms[alive], 0.0, "no alive bonus for the fall");
            break;
        }
    }
    assert!(fell, "the robot fell");
    Ok(())
}

#[test]
fn every_terrain_runs() -> Result<()> {
    for t in [TerrainKind::Rough, TerrainKind::Slope, TerrainKind::Tilt] {
        let mut e = env(ActionMode::ResidualFoot, t)?;
        let r = rollout(&mut e, 4, 5)?;
        for info in &r.infos {
            assert!(!info.terminated && !info.sim_unstable, "{t:?}: {info:?}");
        }
    }
    Ok(())
}

fn yaw(q: [f64; 4]) -> f64 {
    let [w, x, y, z] = q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

fn model_with(overrides: &[(&str, toml::Value)]) -> RobotModel {
    let o: Vec<(String, toml::Value)> = overrides
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    RobotModel::new(RobotConfig::with_overrides(None, &o).expect("valid overrides"))
}

/// The heading hold: each step's command (the one in the observation) is the sampled yaw rate
/// plus k·(target heading − yaw), wrapped and within the gait's max_yaw_rate, where the target
/// is the start heading advanced by the sampled yaw rate; with k = 0 it is the sampled command.
#[test]
fn the_heading_hold_steers_the_yaw_rate_command() -> Result<()> {
    let range = toml::Value::Array(vec![toml::Value::Float(-0.3), toml::Value::Float(0.3)]);
    for k in [0.0, 1.5] {
        let model = model_with(&[
            ("task.commands.yaw_rate", range.clone()),
            ("task.commands.heading_stiffness", toml::Value::Float(k)),
        ]);
        let limit = model.config.gait.trot.max_yaw_rate;
        let mut e = Env::new(&model, EnvOptions::default())?;
        e.reset(3)?;
        let sampled = e.sampled_command();
        assert_eq!(
            e.command(),
            sampled,
            "the reset's command is the sampled one"
        );
        assert!(sampled.yaw_rate != 0.0);
        let yaw0 = yaw(e.world().expect("reset").trunk_quaternion());
        let mut obs = [0.0f32; OBS_SIZE];
        let mut terms = [0.0f32; N_REWARD_TERMS];
        let mut largest_correction: f64 = 0.0;
        for step in 1..=60u32 {
            e.step(&[0.0; 12], &mut obs, &mut terms)?;
            let c = e.command();
            assert_eq!((c.vx, c.vy), (sampled.vx, sampled.vy));
            assert_eq!(obs[OBS_SIZE - 1], c.yaw_rate as f32, "the observed command");
            let target = yaw0 + sampled.yaw_rate * f64::from(step) * model.config.task.control_dt;
            assert!((e.target_heading() - target).abs() < 1e-12);
            let error = {
                let d = target - yaw(e.world().expect("reset").trunk_quaternion());
                (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
            };
            let want = (sampled.yaw_rate + k * error).clamp(-limit, limit);
            // The env normalizes rapier's f32 quaternion first.
            assert!(
                (c.yaw_rate - want).abs() < 1e-5,
                "step {step}: {} vs {want}",
                c.yaw_rate
            );
            largest_correction = largest_correction.max((c.yaw_rate - sampled.yaw_rate).abs());
        }
        if k == 0.0 {
            assert_eq!(largest_correction, 0.0);
        } else {
            assert!(
                largest_correction > 1e-3,
                "the hold acted: {largest_correction}"
            );
        }
    }
    Ok(())
}
