//! One robot episode ([`Env`]): reset from a seed (world, command, sensor biases,
//! randomization), then control steps of action → joint targets → physics → sensors →
//! observation, reward terms and termination. A numerical blow-up of the physics (a non-finite
//! or runaway state, or a panic inside the engine) ends the episode with `sim_unstable`; any
//! other error inside a step is returned ([`Error::StepFailed`]). It never panics.

use std::sync::Arc;

use irondog_core::RobotModel;
use irondog_core::gait::{Command, Gait, Pattern};
use irondog_core::kinematics;
use irondog_core::names::Leg;
use irondog_core::reward::earned;
use irondog_core::task::{CommandRanges, OBS_SIZE, TaskConfig};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::error::{Error, Result};
use crate::params::{Ground, WorldParams};
use crate::physics::{Physics, World};
use crate::randomize::{self, Episode};
use crate::rng::Rng;
use crate::sensors::Sensors;
use crate::task::{
    self, ActionMode, FeetAirTime, TaskState, fallen_at, heading_velocity, joint_targets,
    reward_terms_at, roll_pitch_yaw, sample_command, write_observation,
};
use crate::terrain::{Heightfield, TerrainKind, TerrainLevels};

pub use irondog_core::reward::N_REWARD_TERMS;

/// How an [`Env`] is set up.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvOptions {
    /// How actions become joint targets. Default [`ActionMode::ResidualFoot`].
    pub action_mode: ActionMode,
    /// The terrain. Default [`TerrainKind::Flat`].
    pub terrain: TerrainKind,
    /// The gait pattern of the baseline. Default [`Pattern::Trot`].
    pub pattern: Pattern,
    /// The gait preset (`"default"` or `"paper"`). Default `"default"`.
    pub gait_preset: String,
    /// The world's parameters before the episode's randomization (friction, masses, servo
    /// strength, latency and ground are set per episode; the physics and control steps come from
    /// `task.physics_dt` and `task.control_dt`); `None`: `WorldParams::new(model)`.
    pub world: Option<WorldParams>,
    /// Uniform noise bound on the initial joint angles (rad). Default 0.02.
    pub joint_noise: f64,
    /// The terrain curriculum's grounds, shared by the envs of a batch; `None`: the env builds
    /// its own when `task.terrain.curriculum` is on with the rough terrain. Default `None`.
    pub terrain_levels: Option<Arc<TerrainLevels>>,
}

impl Default for EnvOptions {
    fn default() -> Self {
        EnvOptions {
            action_mode: ActionMode::ResidualFoot,
            terrain: TerrainKind::Flat,
            pattern: Pattern::Trot,
            gait_preset: "default".to_string(),
            world: None,
            joint_noise: 0.02,
            terrain_levels: None,
        }
    }
}

/// What one control step reports besides the observation and reward terms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// The reward: the sum of the reward terms.
    pub reward: f32,
    /// The episode ended (a fall, or an unstable simulation).
    pub terminated: bool,
    /// The episode reached `max_episode_steps` without terminating.
    pub truncated: bool,
    /// The simulation blew up (NaN or exploded state); `terminated` is set too.
    pub sim_unstable: bool,
    /// Trunk forward velocity, world x (m/s).
    pub x_velocity: f64,
    /// Trunk x displacement since the reset (m).
    pub distance: f64,
    /// Trunk roll (rad), true state.
    pub roll: f64,
    /// Trunk pitch (rad), true state.
    pub pitch: f64,
    /// Legs whose targets were clamped to the workspace or joint limits this step.
    pub clamped: u32,
    /// The episode's terrain level ([`Env::terrain_level`]).
    pub terrain_level: u32,
}

/// One robot episode.
pub struct Env {
    model: RobotModel,
    cfg: TaskConfig,
    gait: Gait,
    /// The command ranges of the gait in use (`task.commands`, unset ranges filled in).
    ranges: CommandRanges,
    opts: EnvOptions,
    base: WorldParams,
    standing_height: f64,
    world: Option<World>,
    rng: Rng,
    /// The command of the next step: the sampled one with the heading hold's yaw rate.
    command: Command,
    /// The episode's sampled command.
    sampled: Command,
    /// The joint targets (rad) commanded at the last step; the start pose after a reset.
    targets: [f64; 12],
    /// The trunk's yaw at the reset (rad): the heading hold's start heading.
    yaw0: f64,
    sensors: Sensors,
    episode: Option<Episode>,
    steps: u32,
    prev_action: [f64; 12],
    prev_linvel: Vector3<f64>,
    x0: f64,
    obs: [f32; OBS_SIZE],
    unstable: bool,
    /// Why the last step failed (not a blow-up); the env refuses to step until a reset.
    failed: Option<String>,
    corrupt_next: bool,
    fail_next: bool,
    /// The curriculum's grounds: `Some` when `task.terrain.curriculum` is on and the terrain
    /// is rough.
    levels: Option<Arc<TerrainLevels>>,
    /// The terrain level; it survives resets.
    terrain_level: u32,
    /// The distance walked along the sampled command's direction this episode (m).
    progress: f64,
    air: FeetAirTime,
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl Env {
    /// An env for a robot model. Call [`Env::reset`] before stepping. Errors for an invalid
    /// config, a gait pattern whose limits do not fit the robot ([`Gait::check_pattern`]) or
    /// `task.commands` ranges outside the limits of the gait in use
    /// ([`irondog_core::RobotConfig::command_ranges`]).
    pub fn new(model: &RobotModel, opts: EnvOptions) -> Result<Env> {
        let cfg = model.config.task.clone();
        cfg.validate()?;
        let gait = Gait::from_model(model, &opts.gait_preset)?;
        gait.check_pattern(opts.pattern)?;
        let ranges = model.config.command_ranges(opts.pattern)?;
        if !(opts.joint_noise.is_finite() && (0.0..=0.2).contains(&opts.joint_noise)) {
            return Err(Error::InvalidParameter {
                name: "joint_noise".to_string(),
                message: format!("must be in [0, 0.2] rad, got {}", opts.joint_noise),
            });
        }
        let mut base = opts
            .world
            .clone()
            .unwrap_or_else(|| WorldParams::new(model));
        base.control_dt = cfg.control_dt;
        base.dt = cfg.physics_dt;
        base.validate()?;
        let feet = kinematics::standing_feet(model);
        let lowest = feet.iter().map(|f| f.z).fold(f64::INFINITY, f64::min);
        let standing_height = -lowest + model.config.legs.foot_radius;
        let mut rng = Rng::new(0);
        let sensors = Sensors::new_episode(&cfg.sensors, &mut rng);
        let t = &cfg.terrain;
        let levels = (t.curriculum && opts.terrain == TerrainKind::Rough).then(|| {
            opts.terrain_levels
                .clone()
                .filter(|l| l.levels() == t.curriculum_levels)
                .unwrap_or_else(|| Arc::new(TerrainLevels::new(t)))
        });
        let terrain_level = match (&levels, opts.terrain) {
            (Some(_), _) => t.curriculum_start,
            (None, TerrainKind::Rough) => t.curriculum_levels - 1,
            (None, _) => 0,
        };
        Ok(Env {
            model: model.clone(),
            cfg,
            gait,
            ranges,
            opts,
            base,
            standing_height,
            world: None,
            rng,
            command: Command::ZERO,
            sampled: Command::ZERO,
            targets: [0.0; 12],
            yaw0: 0.0,
            sensors,
            episode: None,
            steps: 0,
            prev_action: [0.0; 12],
            prev_linvel: Vector3::zeros(),
            x0: 0.0,
            obs: [0.0; OBS_SIZE],
            unstable: false,
            failed: None,
            corrupt_next: false,
            fail_next: false,
            levels,
            terrain_level,
            progress: 0.0,
            air: FeetAirTime::default(),
        })
    }

    /// Start an episode from `seed`: the command, the sensor biases, the randomization draw,
    /// the terrain (rough: a heightfield of a seed drawn here), the world in the standing pose
    /// with seeded joint noise, and the first observation ([`Env::observation`]).
    pub fn reset(&mut self, seed: u64) -> Result<()> {
        let level = self.next_terrain_level();
        let mut rng = Rng::new(seed);
        let command = sample_command(&self.ranges, &mut rng);
        let sensors = Sensors::new_episode(&self.cfg.sensors, &mut rng);
        // At most 10 (`ServoParams::validate`, through `WorldParams::validate` in `new`).
        let nominal_latency = u32::try_from(self.base.servo.latency_steps).unwrap_or(10);
        let episode = Episode::draw(&self.cfg.randomization, nominal_latency, &mut rng);
        let mut p = self.base.clone();
        p.friction = episode.friction;
        p.mass_scale = episode.mass_scale;
        p.payload = episode.payload;
        p.servo_strength = episode.servo_strength;
        p.servo.latency_steps = episode.latency as usize;
        p.servo.kp *= episode.servo_kp;
        p.servo.kd *= episode.servo_kd;
        p.servo.armature *= episode.servo_armature;
        if let Some(d) = episode.servo_deadband {
            p.servo.deadband = d;
        }
        p.ground = match (self.opts.terrain, &self.levels) {
            (TerrainKind::Flat, _) => Ground::Flat,
            (TerrainKind::Rough, Some(levels)) => match levels.ground(level, rng.next_u64()) {
                Some(h) => Ground::Rough(h),
                None => Ground::Flat,
            },
            (TerrainKind::Rough, None) => Ground::Rough(Arc::new(Heightfield::rough(
                &self.cfg.terrain,
                rng.next_u64(),
            ))),
            (TerrainKind::Slope, _) => Ground::Slope(self.cfg.terrain.clone()),
            (TerrainKind::Tilt, _) => Ground::Tilt(self.cfg.terrain.clone()),
        };
        let noise = self.opts.joint_noise;
        p.joint_offset = std::array::from_fn(|_| rng.range(-noise, noise));
        let world = World::new(&self.model, p)?;
        self.x0 = world.trunk_position()[0];
        self.targets = world.joint_positions();
        self.prev_linvel = v3(world.trunk_linvel());
        self.world = Some(world);
        self.rng = rng;
        self.command = command;
        self.sampled = command;
        self.sensors = sensors;
        self.episode = Some(episode);
        self.steps = 0;
        self.prev_action = [0.0; 12];
        self.unstable = false;
        self.failed = None;
        self.corrupt_next = false;
        self.fail_next = false;
        self.terrain_level = level;
        self.progress = 0.0;
        self.air = FeetAirTime::default();
        let state = self.state()?;
        let rpy = roll_pitch_yaw(&state.trunk_rotation);
        self.yaw0 = rpy[2];
        let mut obs = [0.0f32; OBS_SIZE];
        self.observe(&state, &rpy, &Vector3::zeros(), &mut obs)?;
        self.obs = obs;
        Ok(())
    }

    /// The terrain level of the episode: with the curriculum (`task.terrain.curriculum`, rough
    /// terrain) its level in [0, `curriculum_levels` − 1]; without it `curriculum_levels` − 1 on
    /// the rough terrain (its full `rough_amplitude`) and 0 on the others.
    pub fn terrain_level(&self) -> u32 {
        self.terrain_level
    }

    /// The distance walked along the episode's sampled command direction (m): the integral of
    /// the trunk's velocity in the heading frame projected on (vx, vy)/|(vx, vy)| of the
    /// command; 0 for a zero command.
    pub fn progress(&self) -> f64 {
        self.progress
    }

    /// The curriculum's level for the next episode: the current one moved by the episode that
    /// ended (unchanged without the curriculum, before any step, or for a command below
    /// 1 mm/s). The commanded distance is |(vx, vy)| of the sampled command times the full
    /// episode (`max_episode_steps · control_dt`), so an episode cut short by a fall counts
    /// what it did not walk.
    fn next_terrain_level(&self) -> u32 {
        let t = &self.cfg.terrain;
        if self.levels.is_none() || self.steps == 0 {
            return self.terrain_level;
        }
        let speed = self.sampled.vx.hypot(self.sampled.vy);
        let commanded = speed * f64::from(self.cfg.max_episode_steps) * self.cfg.control_dt;
        if speed < 1e-3 {
            self.terrain_level
        } else if self.progress > t.curriculum_up * commanded {
            (self.terrain_level + 1).min(t.curriculum_levels - 1)
        } else if self.progress < t.curriculum_down * commanded {
            self.terrain_level.saturating_sub(1)
        } else {
            self.terrain_level
        }
    }

    /// The robot model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The task settings.
    pub fn task_config(&self) -> &TaskConfig {
        &self.cfg
    }

    /// The command ranges the episodes sample from: `task.commands`, each unset range the
    /// gait's default command.
    pub fn command_ranges(&self) -> &CommandRanges {
        &self.ranges
    }

    /// The options.
    pub fn options(&self) -> &EnvOptions {
        &self.opts
    }

    /// The control step (s).
    pub fn dt(&self) -> f64 {
        self.cfg.control_dt
    }

    /// The physics step (s).
    pub fn physics_dt(&self) -> f64 {
        self.base.dt
    }

    /// The command of the next step (the one in the observation): the episode's sampled
    /// command, its yaw rate corrected by the heading hold (`task.commands.heading_stiffness`).
    pub fn command(&self) -> Command {
        self.command
    }

    /// The joint targets (rad, `JOINT_NAMES` order) commanded at the last step, after the
    /// workspace and joint-limit clamps (what the servos were sent, before their latency); the
    /// start pose after a reset.
    pub fn joint_targets(&self) -> [f64; 12] {
        self.targets
    }

    /// The episode's sampled command.
    pub fn sampled_command(&self) -> Command {
        self.sampled
    }

    /// The heading hold's target heading for the next step (rad): the yaw at the reset advanced
    /// by the sampled yaw rate.
    pub fn target_heading(&self) -> f64 {
        self.yaw0 + self.sampled.yaw_rate * self.time()
    }

    /// The next step's command from the trunk's yaw (rad): the sampled yaw rate plus
    /// k·(target heading − yaw), the error wrapped to [−π, π), within the gait's
    /// `max_yaw_rate`. With k = 0 it is the sampled command.
    fn heading_command(&self, yaw: f64) -> Command {
        let k = self.cfg.commands.heading_stiffness;
        if k == 0.0 {
            return self.sampled;
        }
        let error = wrap_angle(self.target_heading() - yaw);
        let limit = self.gait.limits(self.opts.pattern).max_yaw_rate;
        Command {
            yaw_rate: (self.sampled.yaw_rate + k * error).clamp(-limit, limit),
            ..self.sampled
        }
    }

    /// The episode's randomization draw (`None` before the first reset).
    pub fn episode(&self) -> Option<&Episode> {
        self.episode.as_ref()
    }

    /// Control steps since the reset.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// The gait time (s) of the next step.
    pub fn time(&self) -> f64 {
        f64::from(self.steps) * self.cfg.control_dt
    }

    /// The world (`None` before the first reset).
    pub fn world(&self) -> Option<&World> {
        self.world.as_ref()
    }

    /// The world, mutable (tests and perturbations).
    pub fn world_mut(&mut self) -> Option<&mut World> {
        self.world.as_mut()
    }

    /// The latest observation: the reset's, or the last step's.
    pub fn observation(&self) -> &[f32; OBS_SIZE] {
        &self.obs
    }

    /// Test hook: the next step's physics meets a NaN trunk velocity, a blow-up (it must end
    /// the episode with `sim_unstable`).
    #[doc(hidden)]
    pub fn corrupt_next_step(&mut self) {
        self.corrupt_next = true;
    }

    /// Test hook: the next step fails with an error that is not a blow-up, after the physics
    /// has run (it must be returned as [`Error::StepFailed`], not reported as `sim_unstable`).
    #[doc(hidden)]
    pub fn fail_next_step(&mut self) {
        self.fail_next = true;
    }

    /// The joint targets (rad) that `action` gives at the next step, and the clamped legs.
    pub fn targets_for(&self, action: &[f64; 12]) -> Result<([f64; 12], u32)> {
        joint_targets(
            &self.model,
            &self.gait,
            self.opts.pattern,
            &self.command,
            self.time(),
            self.opts.action_mode,
            action,
            &self.cfg.action,
        )
    }

    /// The baseline's joint targets (rad) at the next step.
    pub fn baseline_targets(&self) -> Result<[f64; 12]> {
        task::baseline_targets(
            &self.model,
            &self.gait,
            self.opts.pattern,
            &self.command,
            self.time(),
        )
        .map(|(q, _)| q)
    }

    /// The action that makes the baseline's joint targets at the next step in this env's
    /// action mode: zero in the residual modes, the baseline targets scaled to [−1, 1] by the
    /// joint limits in `joint` mode.
    pub fn baseline_action(&self) -> Result<[f32; 12]> {
        match self.opts.action_mode {
            ActionMode::ResidualFoot | ActionMode::ResidualJoint => Ok([0.0; 12]),
            ActionMode::Joint => {
                let q = self.baseline_targets()?;
                let mut a = [0.0f32; 12];
                for leg in Leg::ALL {
                    for j in 0..3 {
                        let i = 3 * leg.index() + j;
                        let [lo, hi] = self.model.joint_limits(leg, j);
                        a[i] = ((2.0 * (q[i] - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0)) as f32;
                    }
                }
                Ok(a)
            }
        }
    }

    /// What the task reads of the world now (the true state, before the sensors): the
    /// observation, reward and termination of a step are computed from it. Errors before the
    /// first reset.
    pub fn task_state(&self) -> Result<TaskState> {
        self.state()
    }

    fn state(&self) -> Result<TaskState> {
        let w = self.world.as_ref().ok_or_else(not_reset)?;
        let [qw, qx, qy, qz] = w.trunk_quaternion();
        let p = v3(w.trunk_position());
        let fv = w.foot_velocities();
        Ok(TaskState {
            trunk_position: p,
            trunk_rotation: UnitQuaternion::new_normalize(Quaternion::new(qw, qx, qy, qz)),
            trunk_linvel: v3(w.trunk_linvel()),
            trunk_angvel: v3(w.trunk_angvel()),
            servo_torque: w.servo_torques(),
            servo_velocity: w.servo_velocities(),
            foot_contact: w.foot_contacts(),
            foot_velocity: fv.map(v3),
            ground_height: w.ground_height(p.x, p.y),
            link_contacts: w.link_contacts(),
            touchdown: self.air.touchdown,
            air_time: self.air.air_time,
        })
    }

    /// Write the observation of `state` (whose trunk roll, pitch and yaw are `rpy`) into `out`.
    fn observe(
        &mut self,
        state: &TaskState,
        rpy: &[f64; 3],
        accel: &Vector3<f64>,
        out: &mut [f32],
    ) -> Result<()> {
        let w = self.world.as_ref().ok_or_else(not_reset)?;
        let readings = self.sensors.read_at(
            &self.cfg.sensors,
            &mut self.rng,
            state,
            rpy,
            accel,
            &w.servo_angles(),
            &w.servo_velocities(),
        );
        let phase = self.gait.phase(self.time(), self.opts.pattern)?;
        write_observation(out, &readings, &self.prev_action, &phase, &self.command)
    }

    /// One control step. `obs_out` (`OBS_SIZE` floats) receives the next observation and
    /// `reward_terms_out` the weighted reward terms (`REWARD_TERMS` order). Errors for bad
    /// arguments (a buffer of the wrong size, a non-finite action) or before the first reset,
    /// with nothing changed. A blow-up of the simulation (a non-finite or runaway state, or a
    /// panic inside the engine) is reported in the [`StepInfo`] (`sim_unstable`, zeroed
    /// outputs), and further steps report it again until the next reset. Any other error
    /// inside the step is a defect: it is returned as [`Error::StepFailed`] (outputs
    /// untouched), and further steps are refused until the next reset.
    pub fn step(
        &mut self,
        action: &[f32; 12],
        obs_out: &mut [f32],
        reward_terms_out: &mut [f32; N_REWARD_TERMS],
    ) -> Result<StepInfo> {
        if obs_out.len() != OBS_SIZE {
            return Err(Error::InvalidParameter {
                name: "observation buffer".to_string(),
                message: format!("expected {OBS_SIZE} floats, got {}", obs_out.len()),
            });
        }
        if self.world.is_none() {
            return Err(not_reset());
        }
        let a64 = action.map(f64::from);
        if let Some(i) = a64.iter().position(|a| !a.is_finite()) {
            return Err(Error::InvalidParameter {
                name: format!("action[{i}]"),
                message: format!("expected a finite number, got {}", a64[i]),
            });
        }
        if let Some(why) = &self.failed {
            return Err(Error::InvalidParameter {
                name: "env".to_string(),
                message: format!("a step of this episode failed ({why}); call reset first"),
            });
        }
        if self.unstable {
            return Ok(self.unstable_step(obs_out, reward_terms_out));
        }
        // A panic inside the physics engine is an unstable simulation too; the world is
        // rebuilt at the next reset and never stepped again before it.
        let step = self.steps;
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            self.step_inner(&a64, obs_out, reward_terms_out)
        }));
        match result {
            Ok(Ok(info)) => Ok(info),
            Ok(Err(Error::Unstable { .. })) | Err(_) => {
                self.unstable = true;
                Ok(self.unstable_step(obs_out, reward_terms_out))
            }
            Ok(Err(e)) => {
                self.failed = Some(e.to_string());
                Err(Error::StepFailed {
                    env: None,
                    step,
                    source: Box::new(e),
                })
            }
        }
    }

    fn unstable_step(
        &mut self,
        obs_out: &mut [f32],
        reward_terms_out: &mut [f32; N_REWARD_TERMS],
    ) -> StepInfo {
        obs_out.fill(0.0);
        self.obs.fill(0.0);
        reward_terms_out.fill(0.0);
        self.steps = self.steps.saturating_add(1);
        StepInfo {
            terminated: true,
            sim_unstable: true,
            terrain_level: self.terrain_level,
            ..StepInfo::default()
        }
    }

    fn step_inner(
        &mut self,
        action: &[f64; 12],
        obs_out: &mut [f32],
        reward_terms_out: &mut [f32; N_REWARD_TERMS],
    ) -> Result<StepInfo> {
        let a = action.map(|v| v.clamp(-1.0, 1.0));
        let (q, clamped) = self.targets_for(&a)?;
        let push = randomize::push(&self.cfg.randomization, &mut self.rng, self.cfg.control_dt);
        let w = self.world.as_mut().ok_or_else(not_reset)?;
        w.command_joints(&q)?;
        self.targets = q;
        if let Some(dv) = push {
            w.apply_push(dv)?;
        }
        if std::mem::take(&mut self.corrupt_next) {
            w.add_trunk_velocity([f64::NAN, 0.0, 0.0]);
        }
        w.step_control()?;
        self.air.update(w.foot_contacts(), self.cfg.control_dt);
        self.steps += 1;
        if std::mem::take(&mut self.fail_next) {
            return Err(Error::InvalidParameter {
                name: "fail_next_step".to_string(),
                message: "the error injected by the test hook".to_string(),
            });
        }
        let state = self.state()?;
        check_state(&state)?;
        let accel = (state.trunk_linvel - self.prev_linvel) / self.cfg.control_dt;
        self.prev_linvel = state.trunk_linvel;
        let rpy = roll_pitch_yaw(&state.trunk_rotation);
        self.progress += self.cfg.control_dt * along_command(&self.sampled, &state, rpy[2]);
        let terms = reward_terms_at(
            &self.cfg,
            &state,
            &rpy,
            &self.command,
            &a,
            &self.prev_action,
            self.standing_height,
        );
        self.prev_action = a;
        self.command = self.heading_command(rpy[2]);
        let mut obs = [0.0f32; OBS_SIZE];
        self.observe(&state, &rpy, &accel, &mut obs)?;
        if obs.iter().any(|v| !v.is_finite()) || terms.iter().any(|v| !v.is_finite()) {
            return Err(Error::Unstable {
                message: "a non-finite observation or reward".to_string(),
            });
        }
        let terminated = fallen_at(&self.cfg, &state, &rpy);
        let mut reward = 0.0f32;
        for (i, (out, t)) in reward_terms_out.iter_mut().zip(terms).enumerate() {
            // A term whose `when_terminated` is false (the alive bonus) is not earned by a fall.
            *out = if earned(i, terminated) { t as f32 } else { 0.0 };
            reward += *out;
        }
        obs_out.copy_from_slice(&obs);
        self.obs = obs;
        let [roll, pitch, _] = rpy;
        Ok(StepInfo {
            reward,
            terminated,
            truncated: !terminated && self.steps >= self.cfg.max_episode_steps,
            sim_unstable: false,
            x_velocity: state.trunk_linvel.x,
            distance: state.trunk_position.x - self.x0,
            roll,
            pitch,
            clamped,
            terrain_level: self.terrain_level,
        })
    }
}

/// The trunk's speed (m/s) along the command's (vx, vy) direction in the heading frame (the
/// world turned by −`yaw`); 0 for a zero (vx, vy).
fn along_command(cmd: &Command, s: &TaskState, yaw: f64) -> f64 {
    let speed = cmd.vx.hypot(cmd.vy);
    if speed == 0.0 {
        return 0.0;
    }
    let [vx, vy] = heading_velocity(s, yaw);
    (vx * cmd.vx + vy * cmd.vy) / speed
}

/// An angle wrapped to [−π, π).
fn wrap_angle(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

fn not_reset() -> Error {
    Error::InvalidParameter {
        name: "env".to_string(),
        message: "call reset before step".to_string(),
    }
}

/// Every value finite and within the physically meaningful region.
fn check_state(s: &TaskState) -> Result<()> {
    let finite = s.trunk_position.iter().all(|v| v.is_finite())
        && s.trunk_rotation.coords.iter().all(|v| v.is_finite())
        && s.trunk_linvel.iter().all(|v| v.is_finite())
        && s.trunk_angvel.iter().all(|v| v.is_finite())
        && s.servo_torque.iter().all(|v| v.is_finite())
        && s.servo_velocity.iter().all(|v| v.is_finite())
        && s.foot_velocity
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
        && s.ground_height.is_finite();
    let bounded = s.trunk_position.norm() < 1.0e4
        && s.trunk_linvel.norm() < f64::from(crate::params::MAX_SPEED)
        && s.trunk_angvel.norm() < f64::from(crate::params::MAX_SPIN);
    if finite && bounded {
        Ok(())
    } else {
        Err(Error::Unstable {
            message: format!(
                "trunk at {:?}, velocity {:?}",
                s.trunk_position, s.trunk_linvel
            ),
        })
    }
}
