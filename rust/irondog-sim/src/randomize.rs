//! Per-episode domain randomization (`[task.randomization]`): one draw per episode from the
//! env's seeded generator, and the push schedule within the episode.

use irondog_core::task::RandomizationConfig;

use crate::rng::Rng;

/// One episode's draw.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// Ground friction coefficient.
    pub friction: f64,
    /// Mass scale of each link, one draw per link: `[trunk, FR coxa, FR femur, FR tibia,
    /// FL coxa, …, BL tibia]`, 13 values.
    pub mass_scale: [f64; 13],
    /// Trunk payload (kg).
    pub payload: f64,
    /// Stall-torque scale per servo, `JOINT_NAMES` order.
    pub servo_strength: [f64; 12],
    /// Command latency (control steps).
    pub latency: u32,
    /// Scale of the servos' proportional gain `servo.kp`, all 12.
    pub servo_kp: f64,
    /// Scale of the servos' derivative gain `servo.kd`, all 12.
    pub servo_kd: f64,
    /// Scale of the servos' armature `servo.armature`, all 12.
    pub servo_armature: f64,
    /// The servos' deadband (rad), all 12; `None`: `servo.deadband`.
    pub servo_deadband: Option<f64>,
}

impl Episode {
    /// Draw an episode; `nominal_latency` (`servo.latency`) is the latency when
    /// `latency` is unset. With the default config every value is nominal. The draws come in
    /// the order of the fields; an item that is off draws nothing, except the latency, which
    /// always draws once.
    pub fn draw(cfg: &RandomizationConfig, nominal_latency: u32, rng: &mut Rng) -> Episode {
        let friction = rng.range(cfg.friction[0], cfg.friction[1]);
        let mass_scale = std::array::from_fn(|_| 1.0 + rng.range(-cfg.link_mass, cfg.link_mass));
        let payload = rng.range(0.0, cfg.payload);
        let servo_strength =
            std::array::from_fn(|_| 1.0 + rng.range(-cfg.servo_strength, cfg.servo_strength));
        let [lo, hi] = cfg.latency_range(nominal_latency);
        let latency = lo + (rng.next_u64() % (u64::from(hi.saturating_sub(lo)) + 1)) as u32;
        let mut scale = |f: f64| 1.0 + rng.range(-f, f);
        let servo_kp = scale(cfg.servo_kp);
        let servo_kd = scale(cfg.servo_kd);
        let servo_armature = scale(cfg.servo_armature);
        let servo_deadband = cfg.servo_deadband.map(|[lo, hi]| rng.range(lo, hi));
        Episode {
            friction,
            mass_scale,
            payload,
            servo_strength,
            latency,
            servo_kp,
            servo_kd,
            servo_armature,
            servo_deadband,
        }
    }
}

/// The push to apply at one control step, if any: a horizontal velocity kick (m/s, world
/// frame). A push happens with probability `push_rate · dt` per step.
pub fn push(cfg: &RandomizationConfig, rng: &mut Rng, control_dt: f64) -> Option<[f64; 2]> {
    if cfg.push_rate <= 0.0 {
        return None;
    }
    if rng.uniform() >= cfg.push_rate * control_dt {
        return None;
    }
    let speed = rng.range(0.0, cfg.push_velocity);
    let angle = rng.range(0.0, std::f64::consts::TAU);
    Some([speed * angle.cos(), speed * angle.sin()])
}
