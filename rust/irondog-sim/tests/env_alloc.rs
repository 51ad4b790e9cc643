//! Heap allocations per control step on the tree engine: `Env::step` makes none (after the reset
//! and a few warm-up steps), in every action mode and with pushes on, and neither does
//! `BatchSim::step` on any thread.

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

use irondog_core::RobotModel;
use irondog_core::config::EngineKind;
use irondog_core::task::OBS_SIZE;
use irondog_sim::env::N_REWARD_TERMS;
use irondog_sim::rng::Rng;
use irondog_sim::task::ActionMode;
use irondog_sim::terrain::TerrainKind;
use irondog_sim::{BatchSim, Env, EnvOptions, Result};

/// The tests of this binary one at a time, so that the all-thread count sees one test's work.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn model(engine: EngineKind) -> RobotModel {
    let mut m = RobotModel::default();
    m.config.physics.engine = engine;
    m
}

/// The allocations per `Env::step` over `steps` steps of the baseline action plus small random
/// offsets, after a reset and 5 warm-up steps (the actions are computed outside the count).
fn env_allocations(m: &RobotModel, opts: EnvOptions, steps: usize) -> Result<f64> {
    let mut env = Env::new(m, opts)?;
    env.reset(3)?;
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; N_REWARD_TERMS];
    let mut rng = Rng::new(5);
    let mut action = |env: &Env| -> Result<[f32; 12]> {
        let base = env.baseline_action()?;
        Ok(std::array::from_fn(|i| {
            base[i] + rng.range(-0.05, 0.05) as f32
        }))
    };
    for _ in 0..5 {
        let a = action(&env)?;
        env.step(&a, &mut obs, &mut terms)?;
    }
    let mut count = 0;
    for _ in 0..steps {
        let a = action(&env)?;
        let before = counting_alloc::allocations();
        let info = env.step(&a, &mut obs, &mut terms)?;
        count += counting_alloc::allocations() - before;
        assert!(!info.terminated, "the episode ended: {info:?}");
    }
    Ok(count as f64 / steps as f64)
}

#[test]
fn an_env_step_on_the_tree_engine_allocates_nothing() -> Result<()> {
    let _alone = serial();
    let m = model(EngineKind::Tree);
    for mode in [
        ActionMode::ResidualFoot,
        ActionMode::ResidualJoint,
        ActionMode::Joint,
    ] {
        let terrains: &[TerrainKind] = if mode == ActionMode::ResidualFoot {
            &[TerrainKind::Flat, TerrainKind::Slope]
        } else {
            &[TerrainKind::Flat]
        };
        for &terrain in terrains {
            let opts = EnvOptions {
                action_mode: mode,
                terrain,
                ..EnvOptions::default()
            };
            let per_step = env_allocations(&m, opts, 10)?;
            assert_eq!(
                per_step, 0.0,
                "{mode:?} on {terrain:?}: allocations per step"
            );
        }
    }
    Ok(())
}

#[test]
fn pushes_allocate_nothing() -> Result<()> {
    let _alone = serial();
    let mut m = model(EngineKind::Tree);
    // A push every fifth step on average, small enough not to topple the robot.
    m.config.task.randomization.push_rate = 10.0;
    m.config.task.randomization.push_velocity = 0.05;
    assert_eq!(env_allocations(&m, EnvOptions::default(), 40)?, 0.0);
    Ok(())
}

/// `BatchSim::step` of 4 envs on 1 and on 2 threads, counted over every thread (rayon runs the
/// envs on its pool's workers): the envs, the batch's bookkeeping and rayon's scheduling of the
/// jobs allocate nothing. Rayon's one allocation is amortized: each `install` from outside the
/// pool pushes a job on the pool's injector queue (crossbeam-deque), which allocates a block of
/// 63 slots every 63 pushes; a fresh pool's 16 pushes here (the reset and 15 steps) stay in its
/// first block.
#[test]
fn a_batch_step_allocates_nothing_on_any_thread() -> Result<()> {
    let _alone = serial();
    let m = model(EngineKind::Tree);
    let n = 4;
    for threads in [1, 2] {
        let mut b = BatchSim::new(&m, EnvOptions::default(), n, threads)?;
        b.reset(0)?;
        let actions = vec![0.0f32; 12 * n];
        for _ in 0..5 {
            b.step(&actions)?;
        }
        let steps = 10;
        let before = counting_alloc::all_threads_allocations();
        for _ in 0..steps {
            b.step(&actions)?;
        }
        let per_step = (counting_alloc::all_threads_allocations() - before) as f64 / steps as f64;
        assert_eq!(
            per_step, 0.0,
            "{threads} threads: allocations per batch step"
        );
    }
    Ok(())
}
