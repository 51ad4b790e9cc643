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
}

impl Episode {
    /// Draw an episode. With the default config every value is nominal.
    pub fn draw(cfg: &RandomizationConfig, rng: &mut Rng) -> Episode {
        let friction = rng.range(cfg.friction[0], cfg.friction[1]);
        let mass_scale = std::array::from_fn(|_| 1.0 + rng.range(-cfg.link_mass, cfg.link_mass));
        let payload = rng.range(0.0, cfg.payload);
        let servo_strength =
            std::array::from_fn(|_| 1.0 + rng.range(-cfg.servo_strength, cfg.servo_strength));
        let span = cfg.latency[1] - cfg.latency[0];
        let latency = cfg.latency[0] + (rng.next_u64() % (u64::from(span) + 1)) as u32;
        Episode {
            friction,
            mass_scale,
            payload,
            servo_strength,
            latency,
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
