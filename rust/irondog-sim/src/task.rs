//! The trot task's maths on one robot's state: actions to joint targets in the three action
//! modes, the observation vector, the reward terms, termination and command sampling. No physics
//! here: the world supplies a [`TaskState`]; the layout and settings are `irondog_core::task`.

use irondog_core::RobotModel;
use irondog_core::gait::{Command, Gait, Pattern};
use irondog_core::kinematics::leg_ik_clamped;
use irondog_core::names::Leg;
use irondog_core::reward::{N_REWARD_TERMS, RewardInputs, weighted_terms};
use irondog_core::task::{ActionConfig, CommandRanges, OBS_SIZE, TaskConfig};
use nalgebra::{UnitQuaternion, Vector3};

use crate::error::{Error, Result};
use crate::rng::Rng;

/// How an action (12 numbers in [−1, 1]) becomes joint targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionMode {
    /// Foot offsets (m, ± `task.action.foot_scale`, trunk axes x, y, z per leg) added to the
    /// Bezier trot's foot targets before IK. Zero is the baseline trot.
    ResidualFoot,
    /// Joint offsets (rad, ± `task.action.joint_scale`) added to the baseline trot's joint
    /// targets. Zero is the baseline trot.
    ResidualJoint,
    /// Absolute joint targets: −1 and +1 are each joint's limits.
    Joint,
}

impl ActionMode {
    /// The mode names, as the environments accept them.
    pub const NAMES: [&'static str; 3] = ["residual_foot", "residual_joint", "joint"];

    /// The mode of a name.
    pub fn from_name(name: &str) -> Result<ActionMode> {
        match name {
            "residual_foot" => Ok(ActionMode::ResidualFoot),
            "residual_joint" => Ok(ActionMode::ResidualJoint),
            "joint" => Ok(ActionMode::Joint),
            _ => Err(Error::InvalidParameter {
                name: "action_mode".to_string(),
                message: format!("expected one of {:?}, got {name:?}", Self::NAMES),
            }),
        }
    }
}

/// What the task needs to know of one robot's physical state.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskState {
    /// Trunk centre in the world (m).
    pub trunk_position: Vector3<f64>,
    /// Trunk orientation.
    pub trunk_rotation: UnitQuaternion<f64>,
    /// Trunk linear velocity, world frame (m/s).
    pub trunk_linvel: Vector3<f64>,
    /// Trunk angular velocity, world frame (rad/s).
    pub trunk_angvel: Vector3<f64>,
    /// Servo shaft torques (N·m), `JOINT_NAMES` order.
    pub servo_torque: [f64; 12],
    /// Servo shaft speeds (rad/s), `JOINT_NAMES` order.
    pub servo_velocity: [f64; 12],
    /// Which feet touch the ground, leg order.
    pub foot_contact: [bool; 4],
    /// Foot point velocities, world frame (m/s), leg order.
    pub foot_velocity: [Vector3<f64>; 4],
    /// The ground height under the trunk centre (m).
    pub ground_height: f64,
    /// How many links other than the feet (trunk, femurs, tibias) touch the ground.
    pub link_contacts: u32,
    /// Which feet touched down this control step (in contact, and not at the previous one).
    pub touchdown: [bool; 4],
    /// Each foot's air time (s): the control steps since its last contact, this one included,
    /// times the control step; the swing's duration on a touchdown step ([`FeetAirTime`]).
    pub air_time: [f64; 4],
}

/// Each foot's air time, legged_gym's `feet_air_time` bookkeeping at the control rate. A foot
/// counts as in contact on a step if it touches now or touched at the previous step
/// (legged_gym's `contact_filt`, so that a one-step bounce at a landing is not a new swing).
/// Every step a foot's air time grows by the control step; a foot in (filtered) contact whose
/// air time was above zero has touched down (the step's [`TaskState::touchdown`], its air time
/// the swing's); a foot in contact then restarts at zero. Zero at a reset, so a foot standing
/// from the start never counts as a touchdown.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FeetAirTime {
    /// The time since each foot's last (filtered) contact step (s), zero while in contact.
    pub since_contact: [f64; 4],
    /// Whether each foot touched at the previous step (unfiltered).
    pub last_contact: [bool; 4],
    /// The last update's touchdowns.
    pub touchdown: [bool; 4],
    /// The last update's air times (s), before the feet in contact restart.
    pub air_time: [f64; 4],
}

impl FeetAirTime {
    /// One control step of `dt` (s) that ended with the feet `contact`.
    pub fn update(&mut self, contact: [bool; 4], dt: f64) {
        for (l, &c) in contact.iter().enumerate() {
            let filtered = c || self.last_contact[l];
            self.last_contact[l] = c;
            self.touchdown[l] = filtered && self.since_contact[l] > 0.0;
            self.since_contact[l] += dt;
            self.air_time[l] = self.since_contact[l];
            if filtered {
                self.since_contact[l] = 0.0;
            }
        }
    }
}

/// Roll, pitch and yaw (rad) of an orientation, `R = Rz(yaw)·Ry(pitch)·Rx(roll)`.
pub fn roll_pitch_yaw(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let (r, p, y) = q.euler_angles();
    [r, p, y]
}

/// The baseline trot's joint targets at time `t` (s): the gait's foot targets through the
/// clamped IK. Also returns how many legs had to be clamped.
pub fn baseline_targets(
    model: &RobotModel,
    gait: &Gait,
    pattern: Pattern,
    cmd: &Command,
    t: f64,
) -> Result<([f64; 12], u32)> {
    let feet = gait.foot_targets(t, pattern, cmd)?;
    let mut q = [0.0; 12];
    let mut clamped = 0;
    for leg in Leg::ALL {
        let (ql, c) = leg_ik_clamped(model, leg, feet[leg.index()]);
        q[3 * leg.index()..3 * leg.index() + 3].copy_from_slice(&ql);
        clamped += u32::from(c);
    }
    Ok((q, clamped))
}

/// Joint targets (rad, `JOINT_NAMES` order) for an action in `mode` at gait time `t` (s), and
/// the number of legs whose targets were clamped to the workspace or the joint limits. The
/// action is clipped to [−1, 1]; a non-finite action is an error.
#[allow(clippy::too_many_arguments)]
pub fn joint_targets(
    model: &RobotModel,
    gait: &Gait,
    pattern: Pattern,
    cmd: &Command,
    t: f64,
    mode: ActionMode,
    action: &[f64; 12],
    cfg: &ActionConfig,
) -> Result<([f64; 12], u32)> {
    if let Some(i) = action.iter().position(|a| !a.is_finite()) {
        return Err(Error::InvalidParameter {
            name: format!("action[{i}]"),
            message: format!("expected a finite number, got {}", action[i]),
        });
    }
    let a = action.map(|v| v.clamp(-1.0, 1.0));
    match mode {
        ActionMode::ResidualFoot => {
            let feet = gait.foot_targets(t, pattern, cmd)?;
            let mut q = [0.0; 12];
            let mut clamped = 0;
            for leg in Leg::ALL {
                let i = 3 * leg.index();
                let p = feet[leg.index()] + cfg.foot_scale * Vector3::new(a[i], a[i + 1], a[i + 2]);
                let (ql, c) = leg_ik_clamped(model, leg, p);
                q[i..i + 3].copy_from_slice(&ql);
                clamped += u32::from(c);
            }
            Ok((q, clamped))
        }
        ActionMode::ResidualJoint => {
            let (mut q, mut clamped) = baseline_targets(model, gait, pattern, cmd, t)?;
            for leg in Leg::ALL {
                let mut hit = false;
                for j in 0..3 {
                    let i = 3 * leg.index() + j;
                    let [lo, hi] = model.joint_limits(leg, j);
                    let v = q[i] + cfg.joint_scale * a[i];
                    q[i] = v.clamp(lo, hi);
                    hit |= q[i] != v;
                }
                clamped += u32::from(hit);
            }
            Ok((q, clamped))
        }
        ActionMode::Joint => {
            let mut q = [0.0; 12];
            for leg in Leg::ALL {
                for j in 0..3 {
                    let i = 3 * leg.index() + j;
                    let [lo, hi] = model.joint_limits(leg, j);
                    q[i] = lo + 0.5 * (a[i] + 1.0) * (hi - lo);
                }
            }
            Ok((q, 0))
        }
    }
}

/// The reward terms of one control step, weighted, in `REWARD_TERMS` order (before the
/// terminating step's rule, [`irondog_core::reward::earned`]); the reward is their sum.
/// `standing_height` is the trunk height of the standing pose above the ground (m).
pub fn reward_terms(
    cfg: &TaskConfig,
    s: &TaskState,
    cmd: &Command,
    action: &[f64; 12],
    prev_action: &[f64; 12],
    standing_height: f64,
) -> [f64; N_REWARD_TERMS] {
    let rpy = roll_pitch_yaw(&s.trunk_rotation);
    reward_terms_at(cfg, s, &rpy, cmd, action, prev_action, standing_height)
}

/// The trunk's (x, y) velocity in the heading frame (the world turned by −`yaw`), as the
/// command is given (m/s).
pub(crate) fn heading_velocity(s: &TaskState, yaw: f64) -> [f64; 2] {
    let (sy, cy) = yaw.sin_cos();
    let v = s.trunk_linvel;
    [cy * v.x + sy * v.y, -sy * v.x + cy * v.y]
}

/// [`reward_terms`] with the trunk's roll, pitch and yaw of `s` already computed.
pub(crate) fn reward_terms_at(
    cfg: &TaskConfig,
    s: &TaskState,
    rpy: &[f64; 3],
    cmd: &Command,
    action: &[f64; 12],
    prev_action: &[f64; 12],
    standing_height: f64,
) -> [f64; N_REWARD_TERMS] {
    let [roll, pitch, yaw] = *rpy;
    let inputs = RewardInputs {
        lin_vel: heading_velocity(s, yaw),
        yaw_rate: s.trunk_angvel.z,
        command: *cmd,
        roll,
        pitch,
        height_error: s.trunk_position.z - s.ground_height - standing_height,
        servo_torque: s.servo_torque,
        servo_velocity: s.servo_velocity,
        action: *action,
        prev_action: *prev_action,
        foot_contact: s.foot_contact,
        foot_velocity: s.foot_velocity.map(|f| [f.x, f.y]),
        touchdown: s.touchdown,
        air_time: s.air_time,
        link_contacts: s.link_contacts,
    };
    weighted_terms(&inputs, &cfg.reward)
}

/// Whether the robot has fallen: trunk below `min_height` above the ground, or |roll| or
/// |pitch| above `max_tilt`.
pub fn fallen(cfg: &TaskConfig, s: &TaskState) -> bool {
    fallen_at(cfg, s, &roll_pitch_yaw(&s.trunk_rotation))
}

/// [`fallen`] with the trunk's roll, pitch and yaw of `s` already computed.
pub(crate) fn fallen_at(cfg: &TaskConfig, s: &TaskState, rpy: &[f64; 3]) -> bool {
    let [roll, pitch, _] = *rpy;
    let t = &cfg.termination;
    s.trunk_position.z - s.ground_height < t.min_height
        || roll.abs() > t.max_tilt
        || pitch.abs() > t.max_tilt
}

/// A command drawn uniformly from the ranges (an empty range draws nothing).
pub fn sample_command(cfg: &CommandRanges, rng: &mut Rng) -> Command {
    Command::new(
        rng.range(cfg.vx[0], cfg.vx[1]),
        rng.range(cfg.vy[0], cfg.vy[1]),
        rng.range(cfg.yaw_rate[0], cfg.yaw_rate[1]),
    )
}

/// The sensor readings that go into an observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Readings {
    /// IMU roll and pitch (rad).
    pub roll_pitch: [f64; 2],
    /// IMU angular velocity, trunk frame (rad/s).
    pub gyro: [f64; 3],
    /// IMU specific force, trunk frame (m/s²).
    pub accel: [f64; 3],
    /// Servo encoder angles (rad).
    pub servo_angle: [f64; 12],
    /// Servo encoder speeds (rad/s).
    pub servo_velocity: [f64; 12],
}

/// Write one observation (`OBS_LAYOUT` order) into `out` (`OBS_SIZE` floats).
pub fn write_observation(
    out: &mut [f32],
    r: &Readings,
    prev_action: &[f64; 12],
    phase: &[f64; 4],
    cmd: &Command,
) -> Result<()> {
    if out.len() != OBS_SIZE {
        return Err(Error::InvalidParameter {
            name: "observation buffer".to_string(),
            message: format!("expected {OBS_SIZE} floats, got {}", out.len()),
        });
    }
    let mut i = 0;
    let mut put = |v: f64| {
        out[i] = v as f32;
        i += 1;
    };
    r.roll_pitch.iter().for_each(|v| put(*v));
    r.gyro.iter().for_each(|v| put(*v));
    r.accel.iter().for_each(|v| put(*v));
    r.servo_angle.iter().for_each(|v| put(*v));
    r.servo_velocity.iter().for_each(|v| put(*v));
    prev_action.iter().for_each(|v| put(*v));
    for p in phase {
        put((std::f64::consts::TAU * p).sin());
        put((std::f64::consts::TAU * p).cos());
    }
    put(cmd.vx);
    put(cmd.vy);
    put(cmd.yaw_rate);
    Ok(())
}
