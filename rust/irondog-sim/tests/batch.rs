//! The batch: env i's rollout does not depend on N or the thread count, flags are per env, and
//! bad arguments are errors. Short rollouts (debug builds).

use irondog_core::RobotModel;
use irondog_core::task::OBS_SIZE;
use irondog_sim::Physics;
use irondog_sim::batch::ACTION_SIZE;
use irondog_sim::env::N_REWARD_TERMS;
use irondog_sim::rng::Rng;
use irondog_sim::{BatchSim, EnvOptions, Error, Result};

/// The action of env `i` (global index) at `step`: the same in every batch.
fn action(i: usize, step: usize) -> [f32; ACTION_SIZE] {
    let mut r = Rng::new((i as u64) << 32 | step as u64);
    std::array::from_fn(|_| (0.3 * r.range(-1.0, 1.0)) as f32)
}

/// Per env (offset `first` in the global numbering): observation and reward bits over a
/// rollout, and the final physics state bits.
fn rollout(
    n: usize,
    threads: usize,
    seed: u64,
    first: usize,
    steps: usize,
) -> Result<Vec<(Vec<u32>, Vec<u32>)>> {
    let m = RobotModel::default();
    let mut b = BatchSim::new(&m, EnvOptions::default(), n, threads)?;
    b.reset(seed)?;
    let mut out: Vec<(Vec<u32>, Vec<u32>)> = (0..n)
        .map(|i| {
            (
                b.observations()[i * OBS_SIZE..(i + 1) * OBS_SIZE]
                    .iter()
                    .map(|v| v.to_bits())
                    .collect(),
                Vec::new(),
            )
        })
        .collect();
    let mut actions = vec![0.0f32; n * ACTION_SIZE];
    for s in 0..steps {
        for i in 0..n {
            actions[i * ACTION_SIZE..(i + 1) * ACTION_SIZE].copy_from_slice(&action(first + i, s));
        }
        b.step(&actions)?;
        for (i, o) in out.iter_mut().enumerate() {
            o.0.extend(
                b.observations()[i * OBS_SIZE..(i + 1) * OBS_SIZE]
                    .iter()
                    .map(|v| v.to_bits()),
            );
            o.1.push(b.rewards()[i].to_bits());
            o.1.extend(
                b.reward_terms()[i * N_REWARD_TERMS..(i + 1) * N_REWARD_TERMS]
                    .iter()
                    .map(|v| v.to_bits()),
            );
            o.1.push(u32::from(b.terminated()[i]));
        }
    }
    for (i, o) in out.iter_mut().enumerate() {
        if let Some(w) = b.env(i).and_then(|e| e.world()) {
            o.1.extend(w.state_bits());
        }
    }
    Ok(out)
}

#[test]
fn env_rollouts_do_not_depend_on_n_or_threads() -> Result<()> {
    let steps = 8;
    let four_two = rollout(4, 2, 100, 0, steps)?;
    let four_one = rollout(4, 1, 100, 0, steps)?;
    assert_eq!(four_two, four_one, "1 vs 2 threads");
    for i in [0, 3] {
        let single = rollout(1, 1, 100 + i as u64, i, steps)?;
        assert_eq!(single[0], four_two[i], "env {i}: N = 1 vs N = 4");
    }
    assert_ne!(four_two[0].0, four_two[1].0, "envs differ");
    Ok(())
}

#[test]
fn a_nan_in_one_env_terminates_that_env_alone() -> Result<()> {
    let m = RobotModel::default();
    let mut b = BatchSim::new(&m, EnvOptions::default(), 3, 2)?;
    let mut clean = BatchSim::new(&m, EnvOptions::default(), 3, 2)?;
    b.reset(7)?;
    clean.reset(7)?;
    let actions = vec![0.0f32; 3 * ACTION_SIZE];
    b.step(&actions)?;
    clean.step(&actions)?;
    if let Some(w) = b.env_mut(1).and_then(|e| e.world_mut()) {
        w.add_trunk_velocity([f64::NAN, 0.0, 0.0]);
    }
    b.step(&actions)?;
    clean.step(&actions)?;
    assert_eq!(b.sim_unstable(), [0, 1, 0]);
    assert_eq!(b.terminated(), [0, 1, 0]);
    assert_eq!(clean.sim_unstable(), [0, 0, 0]);
    for i in [0, 2] {
        let r = i * OBS_SIZE..(i + 1) * OBS_SIZE;
        assert_eq!(
            b.observations()[r.clone()],
            clean.observations()[r],
            "env {i}"
        );
    }
    // Resetting env 1 alone recovers it and leaves the others running.
    b.reset_subset(&[1], &[8])?;
    clean.reset_subset(&[1], &[8])?;
    b.step(&actions)?;
    clean.step(&actions)?;
    assert_eq!(b.sim_unstable(), [0, 0, 0]);
    assert_eq!(b.observations(), clean.observations());
    assert_eq!(b.env(0).map(|e| e.steps()), Some(3));
    assert_eq!(b.env(1).map(|e| e.steps()), Some(1));
    Ok(())
}

/// A step that fails inside one env for a reason other than a blow-up is an error naming that
/// env; every other env is stepped as if nothing happened, and no env is flagged unstable.
#[test]
fn a_failed_step_in_one_env_is_an_error_naming_it() -> Result<()> {
    let m = RobotModel::default();
    let mut b = BatchSim::new(&m, EnvOptions::default(), 3, 2)?;
    let mut clean = BatchSim::new(&m, EnvOptions::default(), 3, 2)?;
    b.reset(7)?;
    clean.reset(7)?;
    let actions = vec![0.0f32; 3 * ACTION_SIZE];
    b.step(&actions)?;
    clean.step(&actions)?;
    if let Some(e) = b.env_mut(1) {
        e.fail_next_step();
    }
    match b.step(&actions) {
        Err(Error::StepFailed { env, step, source }) => {
            assert_eq!((env, step), (Some(1), 1));
            assert!(source.to_string().contains("injected"), "{source}");
        }
        other => panic!("expected StepFailed, got {other:?}"),
    }
    clean.step(&actions)?;
    assert_eq!(b.sim_unstable(), [0, 0, 0]);
    assert_eq!(b.terminated(), [0, 0, 0]);
    for i in [0, 2] {
        let r = i * OBS_SIZE..(i + 1) * OBS_SIZE;
        assert_eq!(
            b.observations()[r.clone()],
            clean.observations()[r],
            "env {i}"
        );
        assert_eq!(b.env(i).map(|e| e.steps()), Some(2));
    }
    // Env 1 refuses to step until it is reset; the message names it.
    let e = b.step(&actions).unwrap_err();
    assert!(
        e.to_string().contains("env 1") && e.to_string().contains("reset"),
        "{e}"
    );
    b.reset_subset(&[1], &[8])?;
    b.step(&actions)?;
    assert_eq!(b.sim_unstable(), [0, 0, 0]);
    Ok(())
}

#[test]
fn bad_arguments_are_errors() -> Result<()> {
    let m = RobotModel::default();
    assert!(BatchSim::new(&m, EnvOptions::default(), 0, 1).is_err());
    let mut b = BatchSim::new(&m, EnvOptions::default(), 2, 0)?;
    assert!(b.num_threads() >= 1);
    assert!(b.step(&[0.0; 24]).is_err(), "before reset");
    b.reset(0)?;
    assert!(b.step(&[0.0; 12]).is_err());
    let mut a = [0.0f32; 24];
    a[13] = f32::INFINITY;
    assert!(b.step(&a).is_err());
    assert!(b.reset_subset(&[0, 0], &[1, 2]).is_err());
    assert!(b.reset_subset(&[2], &[1]).is_err());
    assert!(b.reset_subset(&[1], &[]).is_err());
    b.step(&[0.0; 24])?;
    assert_eq!(b.rewards().len(), 2);
    assert_eq!(b.observations().len(), 2 * OBS_SIZE);
    Ok(())
}

#[test]
#[ignore = "a measurement, run in --release"]
fn batch_throughput() -> Result<()> {
    let m = RobotModel::default();
    for (n, threads) in [(1, 1), (16, 1), (16, 2)] {
        let mut b = BatchSim::new(&m, EnvOptions::default(), n, threads)?;
        let t0 = std::time::Instant::now();
        b.reset(0)?;
        let reset = t0.elapsed().as_secs_f64();
        let steps = 200;
        let mut actions = vec![0.0f32; n * ACTION_SIZE];
        let t0 = std::time::Instant::now();
        for s in 0..steps {
            for i in 0..n {
                actions[i * ACTION_SIZE..(i + 1) * ACTION_SIZE].copy_from_slice(&action(i, s));
            }
            b.step(&actions)?;
        }
        let dt = t0.elapsed().as_secs_f64();
        println!(
            "N = {n}, {threads} threads: {:.0} env steps/s, reset {:.2} ms",
            (n * steps) as f64 / dt,
            reset * 1e3
        );
    }
    for t in ["rough", "slope", "tilt"] {
        let opts = EnvOptions {
            terrain: irondog_sim::terrain::TerrainKind::from_name(t)?,
            ..EnvOptions::default()
        };
        let mut e = irondog_sim::Env::new(&m, opts)?;
        let t0 = std::time::Instant::now();
        e.reset(1)?;
        println!("{t}: reset {:.2} ms", t0.elapsed().as_secs_f64() * 1e3);
    }
    Ok(())
}

#[test]
#[ignore = "a measurement, run in --release"]
fn world_vs_env_cost() -> Result<()> {
    let m = RobotModel::default();
    let mut w = irondog_sim::RobotWorld::new(&m, irondog_sim::WorldParams::new(&m))?;
    let t = w.servo_angles();
    let t0 = std::time::Instant::now();
    for _ in 0..200 {
        w.command_servos(&t)?;
        w.step_control()?;
    }
    println!(
        "world: {:.1} µs per control step",
        t0.elapsed().as_secs_f64() / 200.0 * 1e6
    );
    let mut e = irondog_sim::Env::new(&m, EnvOptions::default())?;
    e.reset(0)?;
    let (mut o, mut r) = ([0.0f32; OBS_SIZE], [0.0f32; N_REWARD_TERMS]);
    let t0 = std::time::Instant::now();
    for _ in 0..200 {
        e.step(&[0.0; 12], &mut o, &mut r)?;
    }
    println!(
        "env: {:.1} µs per control step",
        t0.elapsed().as_secs_f64() / 200.0 * 1e6
    );
    Ok(())
}
