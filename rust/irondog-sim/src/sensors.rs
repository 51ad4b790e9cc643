//! The sensors read at the 20 ms control rate: an MPU6050-like IMU (roll, pitch, gyro,
//! accelerometer) and the servo encoders, each with white noise and a per-episode bias
//! (`[task.sensors]`).

use irondog_core::task::SensorConfig;
use nalgebra::Vector3;

use crate::rng::Rng;
use crate::task::{Readings, TaskState, roll_pitch_yaw};

/// Standard gravity (m/s²).
pub const GRAVITY: f64 = 9.80665;

/// One episode's sensor biases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensors {
    roll_pitch_bias: [f64; 2],
    gyro_bias: [f64; 3],
    accel_bias: [f64; 3],
}

fn bias<const N: usize>(rng: &mut Rng, bound: f64) -> [f64; N] {
    std::array::from_fn(|_| rng.range(-bound, bound))
}

impl Sensors {
    /// Draw the biases of a new episode.
    pub fn new_episode(cfg: &SensorConfig, rng: &mut Rng) -> Sensors {
        Sensors {
            roll_pitch_bias: bias(rng, cfg.roll_pitch_bias),
            gyro_bias: bias(rng, cfg.gyro_bias),
            accel_bias: bias(rng, cfg.accel_bias),
        }
    }

    /// Read every sensor. `accel_world` is the trunk's linear acceleration in the world frame
    /// (m/s²) over the last control step; the accelerometer reads the specific force
    /// `Rᵀ(a − g)` in the trunk frame (+9.81 on z at rest).
    pub fn read(
        &self,
        cfg: &SensorConfig,
        rng: &mut Rng,
        s: &TaskState,
        accel_world: &Vector3<f64>,
        servo_angle: &[f64; 12],
        servo_velocity: &[f64; 12],
    ) -> Readings {
        let rpy = roll_pitch_yaw(&s.trunk_rotation);
        self.read_at(cfg, rng, s, &rpy, accel_world, servo_angle, servo_velocity)
    }

    /// [`Sensors::read`] with the trunk's roll, pitch and yaw of `s` already computed.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn read_at(
        &self,
        cfg: &SensorConfig,
        rng: &mut Rng,
        s: &TaskState,
        rpy: &[f64; 3],
        accel_world: &Vector3<f64>,
        servo_angle: &[f64; 12],
        servo_velocity: &[f64; 12],
    ) -> Readings {
        let [roll, pitch, _] = *rpy;
        let inv = s.trunk_rotation.inverse();
        let gyro = inv * s.trunk_angvel;
        let force = inv * (accel_world + Vector3::new(0.0, 0.0, GRAVITY));
        // One standard normal per reading, in the order of `Readings`' fields: roll and pitch
        // (0, 1), gyro (2–4), accelerometer (5–7), servo angles (8–19), servo velocities (20–31).
        let z: [f64; 32] = rng.normals();
        let noisy = |v: f64, sd: f64, b: f64, k: usize| v + b + sd * z[k];
        Readings {
            roll_pitch: [
                noisy(roll, cfg.roll_pitch_noise, self.roll_pitch_bias[0], 0),
                noisy(pitch, cfg.roll_pitch_noise, self.roll_pitch_bias[1], 1),
            ],
            gyro: std::array::from_fn(|i| noisy(gyro[i], cfg.gyro_noise, self.gyro_bias[i], 2 + i)),
            accel: std::array::from_fn(|i| {
                noisy(force[i], cfg.accel_noise, self.accel_bias[i], 5 + i)
            }),
            servo_angle: std::array::from_fn(|i| {
                noisy(servo_angle[i], cfg.encoder_noise, 0.0, 8 + i)
            }),
            servo_velocity: std::array::from_fn(|i| {
                noisy(servo_velocity[i], cfg.encoder_velocity_noise, 0.0, 20 + i)
            }),
        }
    }
}
