//! The trot task's settings (the `[task]` table) and its observation layout: the single
//! definition of what an observation holds, exported to Python with the reward terms of
//! [`crate::reward`] (re-exported here). The physics crate computes them; this module only
//! describes them.

pub use crate::config::task::{
    ActionConfig, CommandConfig, CommandRanges, RandomizationConfig, RewardConfig, RewardScales,
    SensorConfig, TaskConfig, TerminationConfig, TerrainConfig,
};
pub use crate::reward::{N_REWARD_TERMS, REWARD_TERMS};

/// One field of the observation vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObsField {
    /// The field's name.
    pub name: &'static str,
    /// How many consecutive floats it takes.
    pub size: usize,
    /// Its unit.
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
}

/// The observation layout, in order. Per-joint fields follow `JOINT_NAMES`, per-leg fields
/// `LEG_NAMES`.
pub const OBS_LAYOUT: [ObsField; 8] = [
    ObsField {
        name: "imu_roll_pitch",
        size: 2,
        unit: "rad",
        doc: "IMU roll and pitch (noisy, biased)",
    },
    ObsField {
        name: "imu_gyro",
        size: 3,
        unit: "rad/s",
        doc: "IMU angular velocity, trunk frame (noisy, biased)",
    },
    ObsField {
        name: "imu_accel",
        size: 3,
        unit: "m/s²",
        doc: "IMU specific force, trunk frame (reads +9.81 on z at rest; noisy, biased)",
    },
    ObsField {
        name: "servo_angle",
        size: 12,
        unit: "rad",
        doc: "servo encoder angles (the tibia servo's shaft, not the knee)",
    },
    ObsField {
        name: "servo_velocity",
        size: 12,
        unit: "rad/s",
        doc: "servo encoder velocities",
    },
    ObsField {
        name: "prev_action",
        size: 12,
        unit: "1",
        doc: "the previous action, in [-1, 1]",
    },
    ObsField {
        name: "gait_phase",
        size: 8,
        unit: "1",
        doc: "each leg's gait phase as (sin, cos) pairs, leg order",
    },
    ObsField {
        name: "command",
        size: 3,
        unit: "m/s, m/s, rad/s",
        doc: "the commanded vx, vy and yaw rate",
    },
];

/// The observation's length.
pub const OBS_SIZE: usize = {
    let mut n = 0;
    let mut i = 0;
    while i < OBS_LAYOUT.len() {
        n += OBS_LAYOUT[i].size;
        i += 1;
    }
    n
};

/// The offset of a field in the observation vector.
pub fn obs_offset(name: &str) -> Option<usize> {
    let mut off = 0;
    for f in OBS_LAYOUT {
        if f.name == name {
            return Some(off);
        }
        off += f.size;
    }
    None
}
