//! The reward terms: [`REWARD_TABLE`] declares each one once (its name, its
//! `[task.reward.scales]` key, what it measures, its default scale and its function), and
//! everything else (the scales table, the term order, the terms' count, the info keys in Python)
//! is derived from it. The physics crate fills a [`RewardInputs`] per control step.

use crate::config::task::RewardConfig;
use crate::gait::Command;

/// What the reward terms read, for one control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardInputs {
    /// The trunk's (x, y) velocity in the heading frame: the world frame turned by −yaw, as the
    /// command is given (m/s).
    pub lin_vel: [f64; 2],
    /// The trunk's angular velocity about the world z axis (rad/s).
    pub yaw_rate: f64,
    /// The command of the step.
    pub command: Command,
    /// The trunk's roll (rad).
    pub roll: f64,
    /// The trunk's pitch (rad).
    pub pitch: f64,
    /// Trunk height above the ground minus the standing pose's (m).
    pub height_error: f64,
    /// Servo torques (N·m).
    pub servo_torque: [f64; 12],
    /// Servo shaft speeds (rad/s).
    pub servo_velocity: [f64; 12],
    /// The step's action (1).
    pub action: [f64; 12],
    /// The previous step's action (1).
    pub prev_action: [f64; 12],
    /// Whether each foot touches the ground (FR, FL, BR, BL).
    pub foot_contact: [bool; 4],
    /// Each foot's (x, y) velocity, world frame (m/s).
    pub foot_velocity: [[f64; 2]; 4],
    /// Whether each foot touched down this step: in contact after some time in the air (the
    /// physics crate's `FeetAirTime`, legged_gym's `first_contact`).
    pub touchdown: [bool; 4],
    /// Each foot's air time (s): the control steps since its last contact, this step included,
    /// times the control step (legged_gym's `feet_air_time` at its first contact).
    pub air_time: [f64; 4],
    /// The links other than the feet (trunk, femurs, tibias) touching the ground this step.
    pub link_contacts: u32,
}

/// One reward term. Its contribution per control step is `scale · value`, the scale read from
/// `task.reward.scales.<key>`; `reward_*` terms have scales ≥ 0, `cost_*` terms ≤ 0.
#[derive(Debug, Clone, Copy)]
pub struct RewardTerm {
    /// The term's name, `reward_<key>` or `cost_<key>`; logged as `info["reward/<name>"]`.
    pub name: &'static str,
    /// Its scale's key in the `[task.reward.scales]` table.
    pub key: &'static str,
    /// What the value is, with its unit.
    pub doc: &'static str,
    /// The shipped config's scale (the value's unit inverted, to reward per step).
    pub default_scale: f64,
    /// Whether a step that ends the episode (a fall) earns it; false zeroes it on that step.
    pub when_terminated: bool,
    /// The unweighted value.
    pub value: fn(&RewardInputs, &RewardConfig) -> f64,
}

/// Every reward term, in the order of [`REWARD_TERMS`], of `BatchSim.reward_terms`' columns
/// and of the info keys. A new term is one entry here and its scale in the shipped config.
pub const REWARD_TABLE: &[RewardTerm] = &[
    RewardTerm {
        name: "reward_tracking_lin_vel",
        key: "tracking_lin_vel",
        doc: "exp(−|v_xy,cmd − v_xy|² / σ²), v in the heading frame, σ = \
              task.reward.tracking_sigma (1)",
        default_scale: 1.0,
        when_terminated: true,
        value: |i, r| {
            let err = (i.command.vx - i.lin_vel[0]).powi(2) + (i.command.vy - i.lin_vel[1]).powi(2);
            (-err / (r.tracking_sigma * r.tracking_sigma)).exp()
        },
    },
    RewardTerm {
        name: "reward_tracking_yaw_rate",
        key: "tracking_yaw_rate",
        doc: "exp(−(ω_cmd − ω_z)² / σ_ω²), σ_ω = task.reward.yaw_tracking_sigma (1)",
        default_scale: 0.5,
        when_terminated: true,
        value: |i, r| {
            let err = (i.command.yaw_rate - i.yaw_rate).powi(2);
            (-err / (r.yaw_tracking_sigma * r.yaw_tracking_sigma)).exp()
        },
    },
    RewardTerm {
        name: "cost_orientation",
        key: "orientation",
        doc: "(roll² + pitch²) of the trunk (rad²)",
        default_scale: -1.0,
        when_terminated: true,
        value: |i, _| i.roll * i.roll + i.pitch * i.pitch,
    },
    RewardTerm {
        name: "cost_height",
        key: "height",
        doc: "(trunk height above the ground − the standing height)² (m²)",
        default_scale: -50.0,
        when_terminated: true,
        value: |i, _| i.height_error * i.height_error,
    },
    RewardTerm {
        name: "cost_energy",
        key: "energy",
        doc: "Σ|τ·ω| over the 12 servos (W)",
        default_scale: -1e-3,
        when_terminated: true,
        value: |i, _| {
            i.servo_torque
                .iter()
                .zip(&i.servo_velocity)
                .map(|(t, w)| (t * w).abs())
                .sum()
        },
    },
    RewardTerm {
        name: "cost_action_rate",
        key: "action_rate",
        doc: "|a − a_prev|² over the 12 action components (1)",
        default_scale: -0.01,
        when_terminated: true,
        value: |i, _| {
            i.action
                .iter()
                .zip(&i.prev_action)
                .map(|(a, b)| (a - b).powi(2))
                .sum()
        },
    },
    RewardTerm {
        name: "cost_foot_slip",
        key: "foot_slip",
        doc: "Σ over the feet in contact of |v_foot,xy|² ((m/s)²)",
        default_scale: -1.0,
        when_terminated: true,
        value: |i, _| {
            (0..4)
                .filter(|&l| i.foot_contact[l])
                .map(|l| i.foot_velocity[l][0].powi(2) + i.foot_velocity[l][1].powi(2))
                .sum()
        },
    },
    RewardTerm {
        name: "reward_feet_air_time",
        key: "feet_air_time",
        doc: "Σ over the feet that touched down this step of (air time − \
              task.reward.feet_air_time_target), 0 while |(vx, vy)_cmd| < \
              task.reward.feet_air_time_min_command (s)",
        default_scale: 0.0,
        when_terminated: true,
        value: |i, r| {
            if i.command.vx.hypot(i.command.vy) < r.feet_air_time_min_command {
                return 0.0;
            }
            (0..4)
                .filter(|&l| i.touchdown[l])
                .map(|l| i.air_time[l] - r.feet_air_time_target)
                .sum()
        },
    },
    RewardTerm {
        name: "cost_collision",
        key: "collision",
        doc: "the number of links other than the feet (trunk, femurs, tibias) touching the \
              ground (1)",
        default_scale: 0.0,
        when_terminated: true,
        value: |i, _| f64::from(i.link_contacts),
    },
    RewardTerm {
        name: "reward_alive",
        key: "alive",
        doc: "1 per control step (1)",
        default_scale: 0.2,
        when_terminated: false,
        value: |_, _| 1.0,
    },
];

/// The number of reward terms.
pub const N_REWARD_TERMS: usize = REWARD_TABLE.len();

/// The terms' names, in [`REWARD_TABLE`] order: `reward_*` add, `cost_*` subtract (their
/// scales are negative). Each is logged as `info["reward/<term>"]`; the reward is their sum.
pub const REWARD_TERMS: [&str; N_REWARD_TERMS] = {
    let mut names = [""; N_REWARD_TERMS];
    let mut i = 0;
    while i < N_REWARD_TERMS {
        names[i] = REWARD_TABLE[i].name;
        i += 1;
    }
    names
};

/// The terms' scale keys in `[task.reward.scales]`, in [`REWARD_TABLE`] order.
pub const REWARD_SCALE_KEYS: [&str; N_REWARD_TERMS] = {
    let mut keys = [""; N_REWARD_TERMS];
    let mut i = 0;
    while i < N_REWARD_TERMS {
        keys[i] = REWARD_TABLE[i].key;
        i += 1;
    }
    keys
};

/// The weighted terms of one control step, in [`REWARD_TABLE`] order, before
/// [`RewardTerm::when_terminated`] is applied ([`earned`]).
pub fn weighted_terms(inputs: &RewardInputs, cfg: &RewardConfig) -> [f64; N_REWARD_TERMS] {
    let scales = cfg.scales.as_array();
    std::array::from_fn(|i| scales[i] * (REWARD_TABLE[i].value)(inputs, cfg))
}

/// Whether term `i` counts on a step: every term does, except on a terminating step those
/// whose [`RewardTerm::when_terminated`] is false.
pub fn earned(i: usize, terminated: bool) -> bool {
    !terminated || REWARD_TABLE.get(i).is_some_and(|t| t.when_terminated)
}
