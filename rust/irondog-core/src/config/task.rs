//! The trot task's config (the `[task]` table); the reward terms its scales are named after are
//! in [`crate::reward`], the observation layout in [`crate::task`].

use serde::{Deserialize, Serialize};

use crate::error::{Result, check_positive, check_value};
use crate::reward::{N_REWARD_TERMS, REWARD_SCALE_KEYS, REWARD_TABLE};

/// The weight of each reward term (the `[task.reward.scales]` table): one number per entry of
/// [`REWARD_TABLE`], under the term's key (`tracking_lin_vel`, ..., `alive`); every key is
/// required and no other is allowed. Each key's unit, meaning and default are its entry's `doc`
/// and `default_scale` (docs/envs.md lists them); costs have negative scales.
#[derive(Debug, Clone, PartialEq)]
pub struct RewardScales([f64; N_REWARD_TERMS]);

impl RewardScales {
    /// The scales in [`REWARD_TABLE`] order.
    pub fn as_array(&self) -> [f64; N_REWARD_TERMS] {
        self.0
    }

    /// The scale under `key` (`task.reward.scales.<key>`), if there is such a term.
    pub fn get(&self, key: &str) -> Option<f64> {
        REWARD_SCALE_KEYS
            .iter()
            .position(|k| *k == key)
            .map(|i| self.0[i])
    }

    /// Every term's `default_scale`: the shipped config's scales.
    pub fn defaults() -> RewardScales {
        RewardScales(std::array::from_fn(|i| REWARD_TABLE[i].default_scale))
    }
}

impl Serialize for RewardScales {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(Some(N_REWARD_TERMS))?;
        for (key, v) in REWARD_SCALE_KEYS.iter().zip(&self.0) {
            map.serialize_entry(key, v)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for RewardScales {
    fn deserialize<D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        struct Scales;
        impl<'de> serde::de::Visitor<'de> for Scales {
            type Value = RewardScales;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(
                    f,
                    "a table of the reward scales {}",
                    REWARD_SCALE_KEYS.join(", ")
                )
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> std::result::Result<RewardScales, A::Error> {
                use serde::de::Error as _;
                let mut values: [Option<f64>; N_REWARD_TERMS] = [None; N_REWARD_TERMS];
                while let Some(key) = map.next_key::<String>()? {
                    let Some(i) = REWARD_SCALE_KEYS.iter().position(|k| *k == key) else {
                        return Err(A::Error::unknown_field(&key, &REWARD_SCALE_KEYS));
                    };
                    if values[i].is_some() {
                        return Err(A::Error::duplicate_field(REWARD_SCALE_KEYS[i]));
                    }
                    values[i] = Some(map.next_value()?);
                }
                let mut out = [0.0; N_REWARD_TERMS];
                for (i, v) in values.into_iter().enumerate() {
                    out[i] = v.ok_or_else(|| A::Error::missing_field(REWARD_SCALE_KEYS[i]))?;
                }
                Ok(RewardScales(out))
            }
        }
        deserializer.deserialize_map(Scales)
    }
}

/// The reward settings (the `[task.reward]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardConfig {
    /// Width σ of the linear-velocity tracking kernel (m/s). Default 0.1.
    pub tracking_sigma: f64,
    /// Width σ_ω of the yaw-rate tracking kernel (rad/s). Default 0.3.
    pub yaw_tracking_sigma: f64,
    /// `reward_feet_air_time`'s target air time (s): a touchdown earns its air time minus
    /// this. Default 0.25, the trot's swing (`gait.trot.period` 0.5 s × (1 − duty 0.5)).
    pub feet_air_time_target: f64,
    /// `reward_feet_air_time` is zero while the commanded speed |(vx, vy)| is below this
    /// (m/s). Default 0.02 (legged_gym's 0.1 m/s scaled to the trot's 0.05–0.2 m/s commands).
    pub feet_air_time_min_command: f64,
    /// The term weights.
    pub scales: RewardScales,
}

/// The command ranges sampled per episode (the `[task.commands]` table), uniform in each range.
/// A range left unset is the gait's default command for that component (`[gait.<pattern>]`
/// `default_vx`, `default_vy`, `default_yaw_rate`; zero for `stand`), so every gait works
/// without settings; a range set outside the limits of the gait in use is a config error when
/// the env is built ([`crate::RobotConfig::command_ranges`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandConfig {
    /// Forward speed range [min, max] (m/s). Default unset: the gait's `default_vx` (trot 0.2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vx: Option<[f64; 2]>,
    /// Lateral speed range [min, max] (m/s). Default unset: the gait's `default_vy` (0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vy: Option<[f64; 2]>,
    /// Yaw rate range [min, max] (rad/s). Default unset: the gait's `default_yaw_rate` (0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_rate: Option<[f64; 2]>,
    /// Heading hold gain k (1/s). Each control step the yaw-rate command becomes the sampled
    /// yaw rate plus k times the heading error (the start heading advanced by the sampled yaw
    /// rate, minus the trunk's yaw), within the gait's `max_yaw_rate`: the heading command of
    /// legged_gym and Isaac Lab's velocity commands. 0 keeps the sampled yaw rate throughout.
    /// Default 1.0.
    pub heading_stiffness: f64,
}

/// The command ranges an env samples from: `[task.commands]` with its unset ranges filled in
/// from the gait in use, checked against that gait's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandRanges {
    /// Forward speed range [min, max] (m/s).
    pub vx: [f64; 2],
    /// Lateral speed range [min, max] (m/s).
    pub vy: [f64; 2],
    /// Yaw rate range [min, max] (rad/s).
    pub yaw_rate: [f64; 2],
}

/// How actions map to targets (the `[task.action]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionConfig {
    /// `residual_foot`: an action of ±1 moves a foot target by this much along each trunk axis
    /// (m). Default 0.03.
    pub foot_scale: f64,
    /// `residual_joint`: an action of ±1 moves a joint target by this much (rad). Default 0.3.
    pub joint_scale: f64,
}

/// When an episode ends (the `[task.termination]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerminationConfig {
    /// A fall: the trunk centre below this height above the ground (m). Default 0.10.
    pub min_height: f64,
    /// A fall: |roll| or |pitch| above this (rad). Default 1.0472 (60°).
    pub max_tilt: f64,
}

/// The IMU (an MPU6050) and servo-encoder models (the `[task.sensors]` table). Each channel has
/// white noise (a normal draw per control step) and a bias drawn once per episode, uniform in
/// ± the stated bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Roll/pitch noise, standard deviation (rad). Default 0.0035 (0.2°).
    pub roll_pitch_noise: f64,
    /// Roll/pitch bias bound (rad). Default 0.0209 (1.2°, the paper's standing reading, Fig. 22).
    pub roll_pitch_bias: f64,
    /// Gyro noise, standard deviation (rad/s). Default 0.01.
    pub gyro_noise: f64,
    /// Gyro bias bound (rad/s). Default 0.01.
    pub gyro_bias: f64,
    /// Accelerometer noise, standard deviation (m/s²). Default 0.05.
    pub accel_noise: f64,
    /// Accelerometer bias bound (m/s²). Default 0.1.
    pub accel_bias: f64,
    /// Servo encoder angle noise, standard deviation (rad). Default 0.002.
    pub encoder_noise: f64,
    /// Servo encoder speed noise, standard deviation (rad/s). Default 0.05.
    pub encoder_velocity_noise: f64,
}

/// The terrains' shapes (the `[task.terrain]` table). Which terrain an env uses is its
/// `terrain` argument (`flat`, `rough`, `slope` or `tilt`); these are their dimensions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerrainConfig {
    /// `rough`: the largest height of the seeded heightfield above or below zero (m). Default
    /// 0.02; at most 0.05.
    pub rough_amplitude: f64,
    /// `rough`: the spacing of the random control heights (m); the surface between them is
    /// smooth (bicubic). Default 0.15.
    pub rough_wavelength: f64,
    /// `rough`: the heightfield's cell size (m). Default 0.03.
    pub rough_cell: f64,
    /// `rough`: the side of the square heightfield, centred on the start (m). Default 8.0.
    pub rough_size: f64,
    /// `slope`: the ground's incline about the y axis, uphill along +x (rad). Default 0.0873 (5°).
    pub slope_angle: f64,
    /// `tilt`: the platform's largest roll and pitch (rad). Default 0.2618 (15°, the balance
    /// scenario of Figs. 19–20).
    pub tilt_amplitude: f64,
    /// `tilt`: the period of the roll and pitch schedule (s). Default 8.0.
    pub tilt_period: f64,
    /// `rough`: the terrain curriculum (legged_gym's terrain levels) instead of a fresh
    /// heightfield of `rough_amplitude` per episode. Level l's ground is one of a few seeded
    /// heightfields of amplitude `rough_amplitude · l / (curriculum_levels − 1)` (level 0 flat),
    /// built once per batch; at each reset an env moves up a level if it walked farther along its command
    /// than `curriculum_up` times the commanded distance of the episode that ended, down a level
    /// if less than `curriculum_down` times it. Default false.
    pub curriculum: bool,
    /// The curriculum's number of levels (1). Default 10; from 2 to 100.
    pub curriculum_levels: u32,
    /// The level every env starts at (1). Default 0 (flat); below `curriculum_levels`.
    pub curriculum_start: u32,
    /// Up a level when the distance walked along the command is above this fraction of the
    /// commanded distance (|v_cmd| times the full episode, `max_episode_steps · control_dt`)
    /// (1). Default 0.8.
    pub curriculum_up: f64,
    /// Down a level when it is below this fraction (1). Default 0.5; at most `curriculum_up`.
    pub curriculum_down: f64,
}

/// Per-episode domain randomization (the `[task.randomization]` table), seeded per env. The
/// defaults switch every item off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomizationConfig {
    /// Ground friction coefficient range [min, max] (1). Default [1.0, 1.0].
    pub friction: [f64; 2],
    /// Each link's mass is scaled by 1 + u, u uniform in ± this (fraction). Default 0.
    pub link_mass: f64,
    /// A trunk payload uniform in [0, this] (kg). Default 0.
    pub payload: f64,
    /// Each servo's stall torque is scaled by 1 + u, u uniform in ± this (fraction). Default 0.
    pub servo_strength: f64,
    /// The servos' proportional gain `servo.kp` is scaled by 1 + u, u uniform in ± this, one
    /// draw per episode for all 12 (fraction). Default 0.
    pub servo_kp: f64,
    /// The servos' derivative gain `servo.kd` is scaled by 1 + u, u uniform in ± this, one draw
    /// per episode for all 12 (fraction). Default 0.
    pub servo_kd: f64,
    /// The servos' armature `servo.armature` is scaled by 1 + u, u uniform in ± this, one draw
    /// per episode for all 12 (fraction). Default 0.
    pub servo_armature: f64,
    /// Command latency range [min, max] in control steps, uniform over the whole numbers in
    /// it. Default unset: `servo.latency` every episode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latency: Option<[u32; 2]>,
    /// The servos' deadband range [min, max] (rad), one uniform draw per episode shared by all
    /// 12. Default unset: `servo.deadband` every episode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo_deadband: Option<[f64; 2]>,
    /// Pushes: the expected number per second (1/s), at uniformly random control steps.
    /// Default 0.
    pub push_rate: f64,
    /// Pushes: the largest horizontal trunk velocity kick, uniform in magnitude and direction
    /// (m/s). Default 0.3.
    pub push_velocity: f64,
}

/// The trot task (the `[task]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    /// Control step (s): 50 Hz, the paper's 20 ms sensor period. Default 0.02.
    pub control_dt: f64,
    /// Physics step (s); `control_dt` must be a whole number of them. Default 0.005, the
    /// largest step at which the default servo law stands and trots (docs/performance.md).
    pub physics_dt: f64,
    /// Episode length limit in control steps (truncation). Default 1000 (20 s).
    pub max_episode_steps: u32,
    /// Commands.
    pub commands: CommandConfig,
    /// Action scaling.
    pub action: ActionConfig,
    /// Termination.
    pub termination: TerminationConfig,
    /// Reward.
    pub reward: RewardConfig,
    /// Sensor noise and bias.
    pub sensors: SensorConfig,
    /// Terrain dimensions.
    pub terrain: TerrainConfig,
    /// Domain randomization.
    pub randomization: RandomizationConfig,
}

fn ordered(field: &str, r: [f64; 2]) -> Result<()> {
    check_value(
        field,
        r[0],
        r[1].is_finite() && r[0] <= r[1],
        "[min, max] with min <= max",
    )
}

impl RandomizationConfig {
    /// The latency range [min, max] (control steps): `latency`, or `[nominal, nominal]` when
    /// it is unset (`nominal` is `servo.latency`).
    pub fn latency_range(&self, nominal: u32) -> [u32; 2] {
        self.latency.unwrap_or([nominal, nominal])
    }
}

impl TaskConfig {
    /// Check every value.
    pub fn validate(&self) -> Result<()> {
        check_positive("task.control_dt", self.control_dt)?;
        check_positive("task.physics_dt", self.physics_dt)?;
        let substeps = self.control_dt / self.physics_dt;
        check_value(
            "task.physics_dt",
            self.physics_dt,
            (substeps - substeps.round()).abs() < 1e-9 && substeps.round() >= 1.0,
            &format!(
                "a step that divides task.control_dt = {} s into a whole number of steps",
                self.control_dt
            ),
        )?;
        check_value(
            "task.max_episode_steps",
            f64::from(self.max_episode_steps),
            self.max_episode_steps >= 1,
            "at least 1",
        )?;
        for (key, r) in [
            ("vx", self.commands.vx),
            ("vy", self.commands.vy),
            ("yaw_rate", self.commands.yaw_rate),
        ] {
            if let Some(r) = r {
                ordered(&format!("task.commands.{key}"), r)?;
            }
        }
        check_value(
            "task.commands.heading_stiffness",
            self.commands.heading_stiffness,
            self.commands.heading_stiffness >= 0.0,
            "a finite number >= 0 (1/s)",
        )?;
        check_positive("task.action.foot_scale", self.action.foot_scale)?;
        check_positive("task.action.joint_scale", self.action.joint_scale)?;
        check_positive("task.termination.min_height", self.termination.min_height)?;
        check_positive("task.termination.max_tilt", self.termination.max_tilt)?;
        check_positive("task.reward.tracking_sigma", self.reward.tracking_sigma)?;
        check_positive(
            "task.reward.yaw_tracking_sigma",
            self.reward.yaw_tracking_sigma,
        )?;
        check_value(
            "task.reward.feet_air_time_target",
            self.reward.feet_air_time_target,
            self.reward.feet_air_time_target >= 0.0,
            "a finite number >= 0 (s)",
        )?;
        check_value(
            "task.reward.feet_air_time_min_command",
            self.reward.feet_air_time_min_command,
            self.reward.feet_air_time_min_command >= 0.0,
            "a finite number >= 0 (m/s)",
        )?;
        let sn = &self.sensors;
        for (key, v) in [
            ("roll_pitch_noise", sn.roll_pitch_noise),
            ("roll_pitch_bias", sn.roll_pitch_bias),
            ("gyro_noise", sn.gyro_noise),
            ("gyro_bias", sn.gyro_bias),
            ("accel_noise", sn.accel_noise),
            ("accel_bias", sn.accel_bias),
            ("encoder_noise", sn.encoder_noise),
            ("encoder_velocity_noise", sn.encoder_velocity_noise),
        ] {
            check_value(
                &format!("task.sensors.{key}"),
                v,
                v >= 0.0,
                "a finite number >= 0",
            )?;
        }
        let t = &self.terrain;
        check_value(
            "task.terrain.rough_amplitude",
            t.rough_amplitude,
            (0.0..=0.05).contains(&t.rough_amplitude),
            "a number in [0, 0.05] (m)",
        )?;
        check_positive("task.terrain.rough_wavelength", t.rough_wavelength)?;
        check_positive("task.terrain.rough_cell", t.rough_cell)?;
        check_value(
            "task.terrain.rough_size",
            t.rough_size,
            t.rough_size >= 4.0 * t.rough_wavelength && t.rough_size / t.rough_cell <= 2048.0,
            "at least 4 wavelengths and at most 2048 cells across (m)",
        )?;
        check_value(
            "task.terrain.slope_angle",
            t.slope_angle,
            t.slope_angle.abs() < 0.5,
            "a number in (-0.5, 0.5) (rad)",
        )?;
        check_value(
            "task.terrain.tilt_amplitude",
            t.tilt_amplitude,
            (0.0..0.5).contains(&t.tilt_amplitude),
            "a number in [0, 0.5) (rad)",
        )?;
        check_positive("task.terrain.tilt_period", t.tilt_period)?;
        check_value(
            "task.terrain.curriculum_levels",
            f64::from(t.curriculum_levels),
            (2..=100).contains(&t.curriculum_levels),
            "a whole number in [2, 100]",
        )?;
        check_value(
            "task.terrain.curriculum_start",
            f64::from(t.curriculum_start),
            t.curriculum_start < t.curriculum_levels,
            &format!(
                "a level below task.terrain.curriculum_levels = {}",
                t.curriculum_levels
            ),
        )?;
        check_value(
            "task.terrain.curriculum_up",
            t.curriculum_up,
            t.curriculum_up > 0.0,
            "a finite number > 0 (fraction)",
        )?;
        check_value(
            "task.terrain.curriculum_down",
            t.curriculum_down,
            (0.0..=t.curriculum_up).contains(&t.curriculum_down),
            &format!(
                "a number in [0, task.terrain.curriculum_up = {}] (fraction)",
                t.curriculum_up
            ),
        )?;
        let r = &self.randomization;
        check_value(
            "task.randomization.friction",
            r.friction[0],
            r.friction[0] > 0.0 && r.friction[1].is_finite() && r.friction[0] <= r.friction[1],
            "[min, max] with 0 < min <= max",
        )?;
        for (key, v, hi) in [
            ("link_mass", r.link_mass, 0.9),
            ("servo_strength", r.servo_strength, 0.9),
            ("servo_kp", r.servo_kp, 0.9),
            ("servo_kd", r.servo_kd, 0.9),
            ("servo_armature", r.servo_armature, 0.9),
            ("payload", r.payload, 20.0),
            ("push_rate", r.push_rate, 10.0),
            ("push_velocity", r.push_velocity, 5.0),
        ] {
            check_value(
                &format!("task.randomization.{key}"),
                v,
                (0.0..=hi).contains(&v),
                &format!("a number in [0, {hi}]"),
            )?;
        }
        if let Some(d) = r.servo_deadband {
            check_value(
                "task.randomization.servo_deadband",
                d[0],
                d[0] >= 0.0 && d[1].is_finite() && d[0] <= d[1] && d[1] <= 0.1,
                "[min, max] (rad) with 0 <= min <= max <= 0.1",
            )?;
        }
        if let Some(lat) = r.latency {
            check_value(
                "task.randomization.latency",
                f64::from(lat[0]),
                lat[0] <= lat[1] && lat[1] <= 10,
                "[min, max] control steps with min <= max <= 10",
            )?;
        }
        for (key, v) in REWARD_SCALE_KEYS.iter().zip(self.reward.scales.as_array()) {
            check_value(
                &format!("task.reward.scales.{key}"),
                v,
                true,
                "a finite number",
            )?;
        }
        Ok(())
    }
}
