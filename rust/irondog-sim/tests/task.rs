//! The task maths: action modes, reward terms, termination, commands and the observation.

use irondog_core::gait::{Command, Gait, Pattern};
use irondog_core::reward::{N_REWARD_TERMS, REWARD_TABLE, REWARD_TERMS};
use irondog_core::task::{CommandRanges, OBS_SIZE, obs_offset};
use irondog_core::{Leg, RobotConfig, RobotModel};
use irondog_sim::rng::Rng;
use irondog_sim::task::{
    ActionMode, FeetAirTime, Readings, TaskState, baseline_targets, fallen, joint_targets,
    reward_terms, sample_command, write_observation,
};
use nalgebra::{UnitQuaternion, Vector3};

fn setup() -> (RobotModel, Gait) {
    let m = RobotModel::default();
    let g = Gait::from_model(&m, "default").expect("default gait");
    (m, g)
}

fn standing_state(height: f64) -> TaskState {
    TaskState {
        trunk_position: Vector3::new(0.0, 0.0, height),
        trunk_rotation: UnitQuaternion::identity(),
        trunk_linvel: Vector3::zeros(),
        trunk_angvel: Vector3::zeros(),
        servo_torque: [0.0; 12],
        servo_velocity: [0.0; 12],
        foot_contact: [true; 4],
        foot_velocity: [Vector3::zeros(); 4],
        ground_height: 0.0,
        link_contacts: 0,
        touchdown: [false; 4],
        air_time: [0.0; 4],
    }
}

#[test]
fn zero_residuals_are_the_baseline_trot() {
    let (m, g) = setup();
    let cfg = RobotConfig::iron_dog_mini().task.action;
    let cmd = Command::new(0.1, 0.0, 0.0);
    for step in 0..100 {
        let t = 0.02 * f64::from(step);
        let (base, clamped) = baseline_targets(&m, &g, Pattern::Trot, &cmd, t).expect("baseline");
        assert_eq!(clamped, 0, "the baseline trot never needs clamping");
        for mode in [ActionMode::ResidualFoot, ActionMode::ResidualJoint] {
            let (q, c) = joint_targets(&m, &g, Pattern::Trot, &cmd, t, mode, &[0.0; 12], &cfg)
                .expect("targets");
            assert_eq!(q, base, "{mode:?} at t = {t}");
            assert_eq!(c, 0);
        }
    }
}

#[test]
fn joint_mode_spans_the_limits_and_actions_are_clipped() {
    let (m, g) = setup();
    let cfg = RobotConfig::iron_dog_mini().task.action;
    let cmd = Command::ZERO;
    let (lo, _) = joint_targets(
        &m,
        &g,
        Pattern::Trot,
        &cmd,
        0.0,
        ActionMode::Joint,
        &[-5.0; 12],
        &cfg,
    )
    .expect("lo");
    let (hi, _) = joint_targets(
        &m,
        &g,
        Pattern::Trot,
        &cmd,
        0.0,
        ActionMode::Joint,
        &[1.0; 12],
        &cfg,
    )
    .expect("hi");
    for leg in Leg::ALL {
        for j in 0..3 {
            let [a, b] = m.joint_limits(leg, j);
            assert_eq!(lo[3 * leg.index() + j], a);
            assert_eq!(hi[3 * leg.index() + j], b);
        }
    }
    let mut bad = [0.0; 12];
    bad[4] = f64::NAN;
    let e = joint_targets(
        &m,
        &g,
        Pattern::Trot,
        &cmd,
        0.0,
        ActionMode::Joint,
        &bad,
        &cfg,
    )
    .unwrap_err();
    assert!(e.to_string().contains("action[4]"), "{e}");
    assert!(
        ActionMode::from_name("torque")
            .unwrap_err()
            .to_string()
            .contains("residual_foot")
    );
}

#[test]
fn a_large_foot_residual_is_clamped_not_an_error() {
    let (m, g) = setup();
    let mut cfg = RobotConfig::iron_dog_mini().task.action;
    cfg.foot_scale = 0.5;
    let (q, clamped) = joint_targets(
        &m,
        &g,
        Pattern::Trot,
        &Command::ZERO,
        0.3,
        ActionMode::ResidualFoot,
        &[-1.0; 12],
        &cfg,
    )
    .expect("clamped");
    assert!(clamped > 0);
    assert!(q.iter().all(|v| v.is_finite()));
}

#[test]
fn rewards_for_a_perfect_stand_and_a_tilted_one() {
    let c = RobotConfig::iron_dog_mini().task;
    let s = standing_state(0.2);
    let a = [0.0; 12];
    let terms = reward_terms(&c, &s, &Command::ZERO, &a, &a, 0.2);
    let sc = c.reward.scales.as_array();
    let alive = REWARD_TERMS.len() - 1;
    assert_eq!(REWARD_TERMS[alive], "reward_alive");
    let want: [f64; N_REWARD_TERMS] =
        std::array::from_fn(|i| if i < 2 || i == alive { sc[i] } else { 0.0 });
    assert_eq!(terms, want);
    let mut tilted = standing_state(0.18);
    tilted.trunk_rotation = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
    tilted.trunk_linvel = Vector3::new(0.1, 0.0, 0.0);
    tilted.servo_torque[0] = 2.0;
    tilted.servo_velocity[0] = -3.0;
    tilted.foot_velocity[2] = Vector3::new(0.01, 0.02, 0.5);
    let mut a2 = [0.0; 12];
    a2[3] = 0.5;
    let t = reward_terms(&c, &tilted, &Command::new(0.1, 0.0, 0.0), &a2, &a, 0.2);
    // heading-frame velocity: 0.1 m/s rotated by −yaw
    let (sy, cy) = 0.3f64.sin_cos();
    let err = (0.1 - cy * 0.1).powi(2) + (sy * 0.1).powi(2);
    assert!((t[0] - sc[0] * (-err / 0.01).exp()).abs() < 1e-12);
    assert!((t[2] - sc[2] * (0.01 + 0.04)).abs() < 1e-12);
    assert!((t[3] - sc[3] * 0.02f64.powi(2)).abs() < 1e-12);
    assert!((t[4] - sc[4] * 6.0).abs() < 1e-12);
    assert!((t[5] - sc[5] * 0.25).abs() < 1e-12);
    assert!((t[6] - sc[6] * (0.0001 + 0.0004)).abs() < 1e-12);
}

#[test]
fn falls() {
    let c = RobotConfig::iron_dog_mini().task;
    assert!(!fallen(&c, &standing_state(0.2)));
    assert!(fallen(&c, &standing_state(0.05)));
    let mut s = standing_state(0.2);
    s.trunk_rotation = UnitQuaternion::from_euler_angles(1.1, 0.0, 0.0);
    assert!(fallen(&c, &s));
    s.trunk_rotation = UnitQuaternion::from_euler_angles(0.0, -1.1, 0.0);
    assert!(fallen(&c, &s));
}

#[test]
fn commands_are_seeded_and_in_range() {
    let cfg = CommandRanges {
        vx: [-0.1, 0.15],
        vy: [0.0, 0.0],
        yaw_rate: [-0.3, 0.3],
    };
    let draw = |seed| {
        let mut rng = Rng::new(seed);
        (0..100)
            .map(|_| sample_command(&cfg, &mut rng))
            .collect::<Vec<_>>()
    };
    let a = draw(7);
    assert_eq!(a, draw(7));
    assert_ne!(a, draw(8));
    for c in &a {
        assert!((-0.1..=0.15).contains(&c.vx) && c.vy == 0.0 && (-0.3..=0.3).contains(&c.yaw_rate));
    }
}

#[test]
fn rng_moments() {
    let mut rng = Rng::new(1);
    let n = 200_000;
    let (mut s, mut s2, mut u) = (0.0, 0.0, 0.0);
    for _ in 0..n {
        let x = rng.normal();
        s += x;
        s2 += x * x;
        u += rng.uniform();
    }
    let n = f64::from(n);
    assert!((s / n).abs() < 0.01 && (s2 / n - 1.0).abs() < 0.02 && (u / n - 0.5).abs() < 0.01);
}

/// `Rng::normals`' pairs: each entry standard normal, and the two values of a pair (ρ·cos θ,
/// ρ·sin θ) uncorrelated, as are x² and y² (independence, not just zero correlation); the odd
/// last entry too.
#[test]
fn rng_normals_moments() {
    let mut rng = Rng::new(2);
    let n = 100_000;
    let (mut s, mut s2, mut xy, mut x2y2, mut last, mut last2) =
        ([0.0; 2], [0.0; 2], 0.0, 0.0, 0.0, 0.0);
    for _ in 0..n {
        let z: [f64; 3] = rng.normals();
        for k in 0..2 {
            s[k] += z[k];
            s2[k] += z[k] * z[k];
        }
        xy += z[0] * z[1];
        x2y2 += z[0] * z[0] * z[1] * z[1];
        last += z[2];
        last2 += z[2] * z[2];
    }
    let n = f64::from(n);
    for k in 0..2 {
        assert!((s[k] / n).abs() < 0.015, "entry {k}: mean {}", s[k] / n);
        assert!(
            (s2[k] / n - 1.0).abs() < 0.03,
            "entry {k}: variance {}",
            s2[k] / n
        );
    }
    // E[x·y] = 0 and E[x²·y²] = E[x²]·E[y²] = 1 for independent standard normals.
    assert!((xy / n).abs() < 0.015, "E[xy] {}", xy / n);
    assert!((x2y2 / n - 1.0).abs() < 0.05, "E[x²y²] {}", x2y2 / n);
    assert!((last / n).abs() < 0.015 && (last2 / n - 1.0).abs() < 0.03);
}

#[test]
fn observation_follows_the_layout() {
    let mut out = vec![0.0f32; OBS_SIZE];
    let mut r = Readings {
        roll_pitch: [0.1, 0.2],
        gyro: [1.0, 2.0, 3.0],
        accel: [0.0, 0.0, 9.81],
        servo_angle: [0.0; 12],
        servo_velocity: [0.0; 12],
    };
    r.servo_angle[5] = 0.5;
    r.servo_velocity[11] = -2.0;
    let mut prev = [0.0; 12];
    prev[0] = 0.25;
    let cmd = Command::new(0.1, 0.02, -0.3);
    write_observation(&mut out, &r, &prev, &[0.25, 0.0, 0.5, 0.75], &cmd).expect("write");
    let at = |name: &str| obs_offset(name).expect("field");
    assert_eq!(out[at("imu_roll_pitch") + 1], 0.2);
    assert_eq!(out[at("imu_accel") + 2], 9.81);
    assert_eq!(out[at("servo_angle") + 5], 0.5);
    assert_eq!(out[at("servo_velocity") + 11], -2.0);
    assert_eq!(out[at("prev_action")], 0.25);
    let ph = at("gait_phase");
    assert!((out[ph] - 1.0).abs() < 1e-6 && out[ph + 1].abs() < 1e-6); // leg 0: phase 0.25
    assert!((out[ph + 5] + 1.0).abs() < 1e-6); // leg 2: cos(π)
    assert_eq!(&out[at("command")..], &[0.1f32, 0.02, -0.3]);
    assert!(write_observation(&mut out[1..], &r, &prev, &[0.0; 4], &cmd).is_err());
}

#[test]
fn sensors_read_the_state_with_noise_and_bias() {
    use irondog_sim::sensors::{GRAVITY, Sensors};
    let cfg = RobotConfig::iron_dog_mini().task.sensors;
    let mut s = standing_state(0.2);
    s.trunk_rotation = UnitQuaternion::from_euler_angles(0.1, -0.05, 0.7);
    s.trunk_angvel = Vector3::new(0.0, 0.0, 0.5);
    let q = [0.3; 12];
    // Noise-free: exact.
    let mut quiet = cfg.clone();
    for v in [
        &mut quiet.roll_pitch_noise,
        &mut quiet.roll_pitch_bias,
        &mut quiet.gyro_noise,
        &mut quiet.gyro_bias,
        &mut quiet.accel_noise,
        &mut quiet.accel_bias,
        &mut quiet.encoder_noise,
        &mut quiet.encoder_velocity_noise,
    ] {
        *v = 0.0;
    }
    let mut rng = Rng::new(3);
    let sens = Sensors::new_episode(&quiet, &mut rng);
    let r = sens.read(&quiet, &mut rng, &s, &Vector3::zeros(), &q, &q);
    assert!((r.roll_pitch[0] - 0.1).abs() < 1e-12 && (r.roll_pitch[1] + 0.05).abs() < 1e-12);
    let f = Vector3::from(r.accel);
    assert!((f.norm() - GRAVITY).abs() < 1e-9);
    let g = s.trunk_rotation * Vector3::from(r.gyro);
    assert!((g - s.trunk_angvel).norm() < 1e-12);
    assert_eq!(r.servo_angle, q);
    // Noisy: the spread matches the config, the same seed gives the same readings.
    let read_many = |seed: u64| {
        let mut rng = Rng::new(seed);
        let sens = Sensors::new_episode(&cfg, &mut rng);
        (0..2000)
            .map(|_| sens.read(&cfg, &mut rng, &s, &Vector3::zeros(), &q, &q))
            .collect::<Vec<_>>()
    };
    let a = read_many(11);
    assert_eq!(a, read_many(11));
    let xs: Vec<f64> = a.iter().map(|r| r.servo_angle[0] - 0.3).collect();
    let sd = (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt();
    assert!(
        (sd - cfg.encoder_noise).abs() < 0.1 * cfg.encoder_noise,
        "{sd}"
    );
    let mean_roll = a.iter().map(|r| r.roll_pitch[0]).sum::<f64>() / a.len() as f64 - 0.1;
    assert!(
        mean_roll.abs() <= cfg.roll_pitch_bias + 1e-3,
        "bias {mean_roll}"
    );
}

#[test]
fn feet_air_time_counts_a_swing_from_its_last_contact_to_its_touchdown() {
    let dt = 0.02;
    let mut air = FeetAirTime::default();
    // FR stands throughout; FL starts in the air and lands at the fourth step; BR lifts off
    // after the first step, is in the air for 12 steps and lands; BL never lands.
    let mut fl_touch = None;
    let mut br_touch = None;
    for step in 0..14 {
        let contact = [true, step >= 3, step == 0 || step >= 13, false];
        air.update(contact, dt);
        assert!(
            !air.touchdown[0],
            "a foot standing from the reset never touches down"
        );
        assert!(!air.touchdown[3]);
        if air.touchdown[1] {
            fl_touch = Some((step, air.air_time[1]));
        }
        if air.touchdown[2] {
            br_touch = Some((step, air.air_time[2]));
        }
    }
    let (s, t) = fl_touch.expect("FL touched down");
    assert_eq!(s, 3);
    assert!((t - 4.0 * dt).abs() < 1e-12, "{t}");
    let (s, t) = br_touch.expect("BR touched down");
    assert_eq!(s, 13);
    // 12 steps without contact; the first counts as contact (legged_gym's filter of the last
    // step's contact), the touchdown step counts as air: 12 steps.
    assert!((t - 12.0 * dt).abs() < 1e-12, "{t}");
    assert!((air.since_contact[3] - 14.0 * dt).abs() < 1e-12);
    assert_eq!(air.since_contact[2], 0.0);
    // A one-step bounce at a landing is not a swing: the filter holds the contact over it.
    let mut air = FeetAirTime::default();
    for contact in [true, false, true, true] {
        air.update([contact; 4], dt);
        assert_eq!(air.touchdown, [false; 4]);
    }
}

#[test]
fn the_state_feeds_the_air_time_and_collision_terms() {
    let o = |key: &str, v: f64| (key.to_string(), toml::Value::Float(v));
    let c = RobotConfig::with_overrides(
        None,
        &[
            o("task.reward.scales.feet_air_time", 2.0),
            o("task.reward.scales.collision", -0.5),
        ],
    )
    .expect("overrides")
    .task;
    let k = |key: &str| {
        REWARD_TABLE
            .iter()
            .position(|t| t.key == key)
            .expect("a term")
    };
    let (fa, co) = (k("feet_air_time"), k("collision"));
    let mut s = standing_state(0.2);
    s.link_contacts = 2;
    s.touchdown = [false, true, true, false];
    s.air_time = [0.0, 0.3, 0.2, 0.1];
    let a = [0.0; 12];
    let t = reward_terms(&c, &s, &Command::new(0.1, 0.0, 0.0), &a, &a, 0.2);
    assert!(
        (t[fa] - 2.0 * ((0.3 - 0.25) + (0.2 - 0.25))).abs() < 1e-12,
        "{}",
        t[fa]
    );
    assert_eq!(t[co], -1.0);
    let t = reward_terms(&c, &s, &Command::new(0.0, 0.0, 0.3), &a, &a, 0.2);
    assert_eq!(t[fa], 0.0, "a turn on the spot is not a move");
}
