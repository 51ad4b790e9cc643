//! The tree engine behind `Env` (`physics.engine = "tree"`): the episode runs on it, standing
//! and the baseline trot hold, the rollout is bit-deterministic, a corrupted state is
//! `sim_unstable`, and the two engines agree on what they both read at the start.

use irondog_core::RobotModel;
use irondog_core::config::EngineKind;
use irondog_core::task::OBS_SIZE;
use irondog_sim::env::N_REWARD_TERMS;
use irondog_sim::rng::Rng;
use irondog_sim::{BatchSim, Env, EnvOptions, Physics, Result};

fn model(engine: EngineKind) -> RobotModel {
    let mut m = RobotModel::default();
    m.config.physics.engine = engine;
    m
}

/// Run `steps` control steps of the zero action (the baseline) from `seed`; returns the env
/// and whether it terminated.
fn run(m: &RobotModel, opts: EnvOptions, seed: u64, steps: usize) -> Result<(Env, bool)> {
    let mut env = Env::new(m, opts)?;
    env.reset(seed)?;
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; N_REWARD_TERMS];
    for _ in 0..steps {
        let info = env.step(&[0.0; 12], &mut obs, &mut terms)?;
        if info.terminated {
            return Ok((env, true));
        }
    }
    Ok((env, false))
}

#[test]
fn the_config_key_chooses_the_engine() -> Result<()> {
    for engine in [EngineKind::Tree, EngineKind::Rapier] {
        let mut env = Env::new(&model(engine), EnvOptions::default())?;
        env.reset(1)?;
        assert_eq!(env.world().map(|w| w.engine()), Some(engine));
    }
    Ok(())
}

/// Env 0's observations and full state after `steps` random-action steps of a batch of `n`
/// envs on `threads` threads, from seed 7.
fn batch_rollout(n: usize, threads: usize, steps: usize) -> Result<(Vec<u32>, Vec<u32>)> {
    let m = model(EngineKind::Tree);
    let mut b = BatchSim::new(&m, EnvOptions::default(), n, threads)?;
    b.reset(7)?;
    let mut rng = Rng::new(11);
    let mut obs = Vec::new();
    for _ in 0..steps {
        // The same action sequence for env 0 whatever n: env i's actions come from their own
        // draws.
        let mut actions = vec![0.0f32; 12 * n];
        for a in actions.iter_mut().take(12) {
            *a = rng.range(-0.3, 0.3) as f32;
        }
        b.step(&actions)?;
        obs.extend(b.observations()[..OBS_SIZE].iter().map(|v| v.to_bits()));
    }
    let state = b
        .env(0)
        .and_then(|e| e.world())
        .map(|w| w.state_bits())
        .unwrap_or_default();
    Ok((obs, state))
}

#[test]
fn the_rollout_is_bit_identical_whatever_the_batch_size_and_threads() -> Result<()> {
    let one = batch_rollout(1, 1, 60)?;
    assert!(!one.1.is_empty());
    assert_eq!(one, batch_rollout(3, 2, 60)?, "3 envs on 2 threads");
    assert_eq!(one, batch_rollout(2, 1, 60)?, "2 envs on 1 thread");
    Ok(())
}

#[test]
fn a_corrupted_state_is_sim_unstable_and_a_reset_recovers() -> Result<()> {
    let mut e = Env::new(&model(EngineKind::Tree), EnvOptions::default())?;
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; N_REWARD_TERMS];
    for dv in [[1.0e9, 0.0, 0.0], [f64::NAN, 0.0, 0.0]] {
        e.reset(1)?;
        e.step(&[0.0; 12], &mut obs, &mut terms)?;
        if let Some(w) = e.world_mut() {
            w.add_trunk_velocity(dv);
        }
        let info = e.step(&[0.0; 12], &mut obs, &mut terms)?;
        assert!(info.sim_unstable && info.terminated, "{dv:?}: {info:?}");
    }
    e.reset(1)?;
    let info = e.step(&[0.0; 12], &mut obs, &mut terms)?;
    assert!(!info.sim_unstable && !info.terminated, "{info:?}");
    Ok(())
}

#[test]
fn both_engines_start_from_the_same_state() -> Result<()> {
    let worlds = [EngineKind::Tree, EngineKind::Rapier].map(|k| {
        let mut e = Env::new(&model(k), EnvOptions::default())?;
        e.reset(5)?;
        Ok::<_, irondog_sim::Error>(e)
    });
    let [tree, rapier] = worlds;
    let (tree, rapier) = (tree?, rapier?);
    let (t, r) = (tree.world().expect("reset"), rapier.world().expect("reset"));
    let close = |a: &[f64], b: &[f64], tol: f64, what: &str| {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < tol, "{what}: {a:?} vs {b:?}");
        }
    };
    close(
        &t.trunk_position(),
        &r.trunk_position(),
        1e-5,
        "trunk position",
    );
    close(
        &t.trunk_quaternion(),
        &r.trunk_quaternion(),
        1e-6,
        "trunk quaternion",
    );
    close(&t.joint_positions(), &r.joint_positions(), 1e-5, "joints");
    close(&t.servo_angles(), &r.servo_angles(), 1e-5, "servo angles");
    close(
        &t.foot_positions().concat(),
        &r.foot_positions().concat(),
        1e-5,
        "feet",
    );
    close(
        &t.link_poses().concat(),
        &r.link_poses().concat(),
        1e-5,
        "link poses",
    );
    assert!((t.total_mass() - r.total_mass()).abs() < 1e-9);
    // rapier keeps its state in f32.
    let obs = |e: &Env| {
        e.observation()
            .iter()
            .map(|v| f64::from(*v))
            .collect::<Vec<_>>()
    };
    close(&obs(&tree), &obs(&rapier), 1e-5, "the first observation");
    Ok(())
}

/// The mean distance (m) along x of [`EPISODES`] seeded 5 s episodes of the baseline trot
/// (joint noise on, the default command) with physics step `dt`, and how many fell.
/// Seeded episodes per mean: 8 leave a ±5% scatter between neighbouring dts (the tree at 5 ms:
/// +4.3% of 1 ms in one build, +6.9% in the next), 32 resolve the 5% bar.
const EPISODES: u64 = 32;

fn seeded_distance(engine: EngineKind, dt: f64) -> Result<(f64, usize)> {
    let mut m = model(engine);
    m.config.task.physics_dt = dt;
    let (mut total, mut falls) = (0.0, 0);
    for seed in 0..EPISODES {
        let (env, fell) = run(&m, EnvOptions::default(), seed, 250)?;
        let w = env.world().expect("reset");
        total += w.trunk_position()[0];
        falls += usize::from(fell);
    }
    Ok((total / EPISODES as f64, falls))
}

/// Results converge in dt: each engine's seeded mean 5 s distance at its default physics step
/// (`task.physics_dt`) is within 5% of its value at 1 ms; the other steps are printed.
/// `cargo test --release -p irondog-sim --test tree_env -- --ignored --nocapture`.
#[test]
#[ignore = "32 episodes per rung and engine; run in --release"]
fn the_seeded_mean_distance_converges_in_dt() -> Result<()> {
    let default_dt = RobotModel::default().config.task.physics_dt;
    for engine in [EngineKind::Tree, EngineKind::Rapier] {
        let ladder: &[f64] = match engine {
            EngineKind::Tree => &[0.001, 0.002, 0.004, 0.005, 0.01, 0.02],
            EngineKind::Rapier => &[0.001, 0.002, 0.004, 0.005],
        };
        let mut reference = None;
        for &dt in ladder {
            let (d, falls) = seeded_distance(engine, dt)?;
            let r = *reference.get_or_insert(d);
            println!(
                "{engine} at {:.1} ms: mean 5 s distance {d:.4} m ({:+.1}% of 1 ms), {falls} falls",
                dt * 1e3,
                100.0 * (d / r - 1.0)
            );
            if (dt - default_dt).abs() < 1e-12 {
                assert!(
                    falls == 0 && (d / r - 1.0).abs() < 0.05,
                    "{engine} at {dt} s"
                );
            }
        }
    }
    Ok(())
}

#[test]
fn the_baseline_trots_on_every_terrain_on_the_tree_engine() -> Result<()> {
    use irondog_sim::terrain::TerrainKind;
    let m = model(EngineKind::Tree);
    for terrain in [
        TerrainKind::Flat,
        TerrainKind::Rough,
        TerrainKind::Slope,
        TerrainKind::Tilt,
    ] {
        let opts = EnvOptions {
            terrain,
            ..EnvOptions::default()
        };
        let (env, fell) = run(&m, opts, 2, 100)?;
        let w = env.world().expect("reset");
        let p = w.trunk_position();
        let below = p[2] - w.ground_height(p[0], p[1]);
        println!(
            "{terrain:?}: fell {fell}, x {:.3} m, trunk {below:.3} m above the ground",
            p[0]
        );
        assert!(!fell, "{terrain:?}");
        assert!(
            below > 0.15,
            "{terrain:?}: trunk {below} m above the ground"
        );
    }
    Ok(())
}
