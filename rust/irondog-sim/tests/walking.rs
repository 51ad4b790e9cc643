//! The baseline must walk: with zero residual, flat ground and the default command (0.2 m/s
//! straight ahead, the start heading held by `task.commands.heading_stiffness`), seeded 20 s
//! episodes (the initial joint angles randomized by `EnvOptions::default().joint_noise`) end
//! without a fall, walk at least 0.1 m/s along the commanded direction and turn less than 15°.
//! The full run also prints the open-loop trot's figures (the heading hold off).
//! The default suite runs 8 episodes of 3 s and checks that none falls; the full bar (64
//! episodes, no falls, the speed and the heading) runs with
//! `cargo test --release -p irondog-sim --test walking -- --ignored --nocapture`, which also
//! prints the roll and pitch ranges beside the paper's real robot and its standing pose.

use irondog_core::RobotModel;
use irondog_core::config::EngineKind;
use irondog_core::task::OBS_SIZE;
use irondog_sim::Physics;
use irondog_sim::env::N_REWARD_TERMS;
use irondog_sim::rng::Rng;
use irondog_sim::{Env, EnvOptions, Result, World, WorldParams};

/// The paper's real-robot trot (Fig. 22): roll and pitch ranges (°).
const PAPER_TROT_ROLL: [f64; 2] = [-5.0, 16.0];
const PAPER_TROT_PITCH: [f64; 2] = [-11.0, 9.0];
/// The paper's standing reading (°): roll 0.5, pitch −1.2.
const PAPER_STANDING: [f64; 2] = [0.5, -1.2];

/// Seconds at the start of an episode left out of the roll and pitch ranges: the landing and
/// the first step out of the standing pose.
const TRANSIENT: f64 = 1.0;

/// What one episode measured.
#[derive(Debug, Clone, Copy)]
struct Episode {
    seed: u64,
    fell: bool,
    steps: u32,
    /// Mean speed along the commanded direction (m/s): the trunk's displacement along the
    /// command's direction at the start, over the episode's duration.
    speed: f64,
    /// Mean of the trunk velocity along the command's direction in the current heading (m/s):
    /// the command is a trunk-frame velocity.
    heading_speed: f64,
    /// Largest |yaw − yaw at the start| over the episode (°).
    heading_drift: f64,
    /// Roll and pitch ranges (°) after [`TRANSIENT`].
    roll: [f64; 2],
    pitch: [f64; 2],
}

fn yaw(q: [f64; 4]) -> f64 {
    let [w, x, y, z] = q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

fn roll_pitch(q: [f64; 4]) -> [f64; 2] {
    let [w, x, y, z] = q;
    [
        (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y)),
        (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin(),
    ]
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

fn episode(env: &mut Env, seed: u64, max_steps: u32) -> Result<Episode> {
    env.reset(seed)?;
    let (p0, q0) = {
        let w = env.world().ok_or_else(|| irondog_sim::Error::Unstable {
            message: "no world after reset".to_string(),
        })?;
        (w.trunk_position(), w.trunk_quaternion())
    };
    let yaw0 = yaw(q0);
    let cmd = env.command();
    let heading = cmd.vy.atan2(cmd.vx) + yaw0;
    let (dir_x, dir_y) = (heading.cos(), heading.sin());
    let dt = env.dt();
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; N_REWARD_TERMS];
    let action = env.baseline_action()?;
    let mut out = Episode {
        seed,
        fell: false,
        steps: 0,
        speed: 0.0,
        heading_speed: 0.0,
        heading_drift: 0.0,
        roll: [f64::INFINITY, f64::NEG_INFINITY],
        pitch: [f64::INFINITY, f64::NEG_INFINITY],
    };
    let mut p = p0;
    for step in 0..max_steps {
        let info = env.step(&action, &mut obs, &mut terms)?;
        out.steps = step + 1;
        let w = env.world().ok_or_else(|| irondog_sim::Error::Unstable {
            message: "no world".to_string(),
        })?;
        let q = w.trunk_quaternion();
        p = w.trunk_position();
        let v = w.trunk_linvel();
        let h = yaw(q) + cmd.vy.atan2(cmd.vx);
        out.heading_speed += v[0] * h.cos() + v[1] * h.sin();
        out.heading_drift = out
            .heading_drift
            .max(wrap(yaw(q) - yaw0).to_degrees().abs());
        if f64::from(step + 1) * dt > TRANSIENT {
            let [r, pi] = roll_pitch(q).map(f64::to_degrees);
            out.roll = [out.roll[0].min(r), out.roll[1].max(r)];
            out.pitch = [out.pitch[0].min(pi), out.pitch[1].max(pi)];
        }
        if info.terminated {
            out.fell = true;
            break;
        }
        if info.truncated || step + 1 == max_steps {
            break;
        }
    }
    let travelled = (p[0] - p0[0]) * dir_x + (p[1] - p0[1]) * dir_y;
    out.speed = travelled / (f64::from(out.steps) * dt);
    out.heading_speed /= f64::from(out.steps);
    Ok(out)
}

/// Run `n` episodes (seeds 0..n) of `model`'s zero-residual trot on flat ground at the default
/// command, each `seconds` long (at most the episode limit), print what they measured, and
/// check that none falls or ends early.
fn walk(model: &RobotModel, n: u64, seconds: f64) -> Result<Vec<Episode>> {
    let (episodes, max_steps) = walk_model(model, n, seconds)?;
    for e in &episodes {
        assert!(
            !e.fell,
            "seed {} fell after {} steps: {e:?}",
            e.seed, e.steps
        );
        assert_eq!(e.steps, max_steps, "seed {} ended early", e.seed);
    }
    Ok(episodes)
}

/// Run and report `n` episodes of `model`; return them with the steps each should last.
fn walk_model(model: &RobotModel, n: u64, seconds: f64) -> Result<(Vec<Episode>, u32)> {
    let opts = EnvOptions::default();
    assert!(opts.joint_noise > 0.0, "the initial joint noise is on");
    let mut env = Env::new(model, opts)?;
    let cmd_vx = env.command_ranges().vx;
    assert!(cmd_vx[0] > 0.0, "the default command walks forward");
    let limit = model.config.task.max_episode_steps;
    let max_steps = ((seconds / model.config.task.control_dt).round() as u32).min(limit);
    let episodes = (0..n)
        .map(|seed| episode(&mut env, seed, max_steps))
        .collect::<Result<Vec<_>>>()?;
    if std::env::var_os("IRONDOG_WALK_VERBOSE").is_some() {
        for e in &episodes {
            println!("{e:?}");
        }
    }
    report(&episodes);
    Ok((episodes, max_steps))
}

/// The rest of the bar: mean forward speed at least 0.1 m/s along the commanded direction,
/// and every episode's heading within 15° of its start.
fn check_speed_and_heading(episodes: &[Episode]) {
    let mean = episodes.iter().map(|e| e.speed).sum::<f64>() / episodes.len() as f64;
    assert!(mean >= 0.1, "mean forward speed {mean:.4} m/s < 0.1");
    for e in episodes {
        assert!(
            e.heading_drift < 15.0,
            "seed {}: heading drifts {:.1}°",
            e.seed,
            e.heading_drift
        );
    }
}

fn report(episodes: &[Episode]) {
    let n = episodes.len() as f64;
    let mean = |f: &dyn Fn(&Episode) -> f64| episodes.iter().map(f).sum::<f64>() / n;
    let lo = |f: &dyn Fn(&Episode) -> f64| episodes.iter().map(f).fold(f64::INFINITY, f64::min);
    let hi = |f: &dyn Fn(&Episode) -> f64| episodes.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
    println!(
        "episodes: {}, falls: {}",
        episodes.len(),
        episodes.iter().filter(|e| e.fell).count()
    );
    println!(
        "forward speed (m/s): mean {:.4}, min {:.4}, max {:.4}",
        mean(&|e| e.speed),
        lo(&|e| e.speed),
        hi(&|e| e.speed)
    );
    println!(
        "speed along the current heading (m/s): mean {:.4}, min {:.4}",
        mean(&|e| e.heading_speed),
        lo(&|e| e.heading_speed)
    );
    println!(
        "heading drift (°): mean {:.2}, max {:.2}",
        mean(&|e| e.heading_drift),
        hi(&|e| e.heading_drift)
    );
    println!(
        "roll (°) after {TRANSIENT} s: {:.1} .. {:.1} over all episodes (mean range {:.1} .. {:.1}); paper trot {:?}",
        lo(&|e| e.roll[0]),
        hi(&|e| e.roll[1]),
        mean(&|e| e.roll[0]),
        mean(&|e| e.roll[1]),
        PAPER_TROT_ROLL
    );
    println!(
        "pitch (°) after {TRANSIENT} s: {:.1} .. {:.1} over all episodes (mean range {:.1} .. {:.1}); paper trot {:?}",
        lo(&|e| e.pitch[0]),
        hi(&|e| e.pitch[1]),
        mean(&|e| e.pitch[0]),
        mean(&|e| e.pitch[1]),
        PAPER_TROT_PITCH
    );
}

/// The standing pose's roll and pitch (°) after 2 s of holding the start targets, for joint
/// offsets drawn like an env's reset (uniform in ± `noise`); seed 0 is the noise-free pose.
fn standing_attitude(model: &RobotModel, noise: f64, seeds: u64) -> Result<Vec<[f64; 2]>> {
    (0..seeds)
        .map(|seed| {
            let mut p = WorldParams::new(model);
            if seed > 0 {
                let mut rng = Rng::new(seed);
                p.joint_offset = std::array::from_fn(|_| rng.range(-noise, noise));
            }
            let mut w = World::new(model, p)?;
            let hold = w.servo_angles();
            for _ in 0..100 {
                w.command_servos(&hold)?;
                w.step_control()?;
            }
            Ok(roll_pitch(w.trunk_quaternion()).map(f64::to_degrees))
        })
        .collect()
}

/// The robot on `engine`.
fn on(engine: EngineKind) -> RobotModel {
    let mut m = RobotModel::default();
    m.config.physics.engine = engine;
    m
}

/// The default suite (a debug build): 8 episodes of 3 s, no falls (the speed and heading
/// figures are printed), on each engine.
#[test]
fn baseline_walks_eight_episodes_without_falling() -> Result<()> {
    walk(&on(EngineKind::Rapier), 8, 3.0)?;
    Ok(())
}

#[test]
fn baseline_walks_eight_episodes_without_falling_on_the_tree_engine() -> Result<()> {
    walk(&on(EngineKind::Tree), 8, 3.0)?;
    Ok(())
}

/// The full bar on `engine`: 64 episodes of 20 s, the standing attitude and the open-loop trot.
fn full_bar(engine: EngineKind) -> Result<()> {
    let model = on(engine);
    println!("engine: {engine}");
    let episodes = walk(&model, 64, 20.0)?;
    let s = standing_attitude(&model, EnvOptions::default().joint_noise, 9)?;
    let (r, p): (Vec<f64>, Vec<f64>) = s.iter().map(|a| (a[0], a[1])).unzip();
    let range = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    println!(
        "standing 2 s (°): noise-free roll {:.2}, pitch {:.2}; with joint noise roll {:.2?}, pitch {:.2?}; paper standing roll {}, pitch {}",
        r[0],
        p[0],
        range(&r[1..]),
        range(&p[1..]),
        PAPER_STANDING[0],
        PAPER_STANDING[1]
    );
    check_speed_and_heading(&episodes);
    println!("the open-loop trot (task.commands.heading_stiffness = 0), reported only:");
    let mut cfg = model.config.clone();
    cfg.task.commands.heading_stiffness = 0.0;
    walk_model(&RobotModel::new(cfg), 64, 20.0)?;
    Ok(())
}

#[test]
#[ignore = "the full 64-episode bar, run in --release"]
fn baseline_walks_sixty_four_episodes() -> Result<()> {
    full_bar(EngineKind::Rapier)
}

#[test]
#[ignore = "the full 64-episode bar, run in --release"]
fn baseline_walks_sixty_four_episodes_on_the_tree_engine() -> Result<()> {
    full_bar(EngineKind::Tree)
}
