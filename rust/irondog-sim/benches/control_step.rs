//! One control step of an `Env` on the tree engine, and its pieces: the physics alone (the same
//! control periods of substeps, on a copy of the env's world), the baseline's joint targets (gait, leg IK) and the six-bar inverse
//! that turns them into servo targets (the tree's knee map and the exact closed form the
//! rapier engine uses), the task state read from the world, the sensors, and the observation
//! and reward. The whole step on the rapier engine is there for reference.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use irondog_core::RobotModel;
use irondog_core::config::EngineKind;
use irondog_core::gait::{Command, Gait, Pattern};
use irondog_core::kinematics::leg_ik_clamped;
use irondog_core::names::Leg;
use irondog_core::sixbar::SixBar;
use irondog_core::task::OBS_SIZE;
use irondog_sim::env::N_REWARD_TERMS;
use irondog_sim::rng::Rng;
use irondog_sim::sensors::Sensors;
use irondog_sim::task::{self, Readings};
use irondog_sim::{Env, EnvOptions, Physics};
use nalgebra::Vector3;

fn model(engine: EngineKind) -> RobotModel {
    let mut m = RobotModel::default();
    m.config.physics.engine = engine;
    m
}

fn env(m: &RobotModel) -> Env {
    let Ok(mut env) = Env::new(m, EnvOptions::default()) else {
        panic!("env build failed");
    };
    if env.reset(1).is_err() {
        panic!("env reset failed");
    }
    env
}

/// `iters` env steps of the baseline, timed without the resets that start a new episode when
/// one ends.
fn time_steps(env: &mut Env, iters: u64, seed: &mut u64) -> Duration {
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; N_REWARD_TERMS];
    let zero = [0.0f32; 12];
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        let start = Instant::now();
        let info = env.step(black_box(&zero), &mut obs, &mut terms);
        total += start.elapsed();
        match info {
            Ok(i) if !(i.terminated || i.truncated) => {}
            Ok(_) => {
                *seed += 1;
                if env.reset(*seed).is_err() {
                    panic!("env reset failed");
                }
            }
            Err(e) => panic!("env step failed: {e}"),
        }
    }
    total
}

fn bench(c: &mut Criterion) {
    let tree = model(EngineKind::Tree);
    let rapier = model(EngineKind::Rapier);
    let mut g = c.benchmark_group("control_step");

    for (name, m) in [("env_step_tree", &tree), ("env_step_rapier", &rapier)] {
        let mut e = env(m);
        let mut seed = 1;
        g.bench_function(name, |b| {
            b.iter_custom(|iters| time_steps(&mut e, iters, &mut seed))
        });
    }

    // The physics of the same steps alone: before each env step, a copy of its world is
    // commanded the baseline's targets and stepped a control period.
    let mut e = env(&tree);
    let mut seed = 1;
    g.bench_function("physics_tree", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let Some(mut w) = e.world().and_then(|w| w.as_tree()).cloned() else {
                    panic!("no tree world");
                };
                let Ok(q) = e.baseline_targets() else {
                    panic!("baseline targets");
                };
                let start = Instant::now();
                if w.command_joints(&q)
                    .and_then(|()| w.step_control())
                    .is_err()
                {
                    panic!("step failed");
                }
                total += start.elapsed();
                black_box(&w);
                time_steps(&mut e, 1, &mut seed);
            }
            total
        })
    });

    // Targets: gait + leg IK, then the six-bar inverse.
    let e = env(&tree);
    let zero = [0.0f64; 12];
    g.bench_function("baseline_joint_targets", |b| {
        b.iter(|| e.targets_for(black_box(&zero)))
    });
    let Ok(gait) = Gait::from_model(&tree, "default") else {
        panic!("gait");
    };
    let cmd = Command::new(0.2, 0.0, 0.0);
    let t = 0.37;
    g.bench_function("gait_foot_targets", |b| {
        b.iter(|| gait.foot_targets(black_box(t), Pattern::Trot, &cmd))
    });
    let Ok(feet) = gait.foot_targets(t, Pattern::Trot, &cmd) else {
        panic!("feet");
    };
    g.bench_function("leg_ik_clamped_x4", |b| {
        b.iter(|| Leg::ALL.map(|leg| leg_ik_clamped(&tree, leg, black_box(feet[leg.index()]))))
    });
    let Ok(q) = e.baseline_targets() else {
        panic!("baseline targets");
    };
    let Some(w) = e.world() else {
        panic!("no world");
    };
    g.bench_function("servo_targets_tree", |b| {
        b.iter(|| w.servo_targets_for_joints(black_box(&q)))
    });
    let Ok(sixbar) = SixBar::new(tree.config.sixbar_geometry()) else {
        panic!("sixbar");
    };
    g.bench_function("sixbar_inverse_exact_x4", |b| {
        b.iter(|| {
            Leg::ALL.map(|leg| {
                let i = 3 * leg.index();
                sixbar.servo_from_knee(leg.side() * black_box(q[i + 1]), black_box(q[i + 2]))
            })
        })
    });

    // The task's side of the step: the state read, the sensors, the observation and reward.
    g.bench_function("task_state_tree", |b| b.iter(|| e.task_state()));
    g.bench_function("foot_velocities_tree", |b| b.iter(|| w.foot_velocities()));
    let Ok(state) = e.task_state() else {
        panic!("task state");
    };
    let cfg = tree.config.task.clone();
    let mut rng = Rng::new(3);
    let sensors = Sensors::new_episode(&cfg.sensors, &mut rng);
    let accel = Vector3::new(0.1, -0.2, 0.3);
    let angles = w.servo_angles();
    let speeds = w.servo_velocities();
    g.bench_function("sensors", |b| {
        b.iter(|| {
            sensors.read(
                &cfg.sensors,
                &mut rng,
                black_box(&state),
                &accel,
                &angles,
                &speeds,
            )
        })
    });
    let readings: Readings = sensors.read(&cfg.sensors, &mut rng, &state, &accel, &angles, &speeds);
    let action = [0.01f64; 12];
    let prev = [0.02f64; 12];
    let mut obs = [0.0f32; OBS_SIZE];
    g.bench_function("observation_reward", |b| {
        b.iter(|| {
            let terms = task::reward_terms(&cfg, black_box(&state), &cmd, &action, &prev, 0.2);
            let fell = task::fallen(&cfg, &state);
            let Ok(phase) = gait.phase(black_box(t), Pattern::Trot) else {
                panic!("phase");
            };
            let written = task::write_observation(&mut obs, &readings, &prev, &phase, &cmd);
            (terms, fell, written)
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
