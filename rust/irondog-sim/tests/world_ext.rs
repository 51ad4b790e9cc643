//! World extensions: foot contacts and velocities, pushes, mass and payload, servo strength
//! and the four grounds. Short rollouts (debug builds).

use std::sync::Arc;

use irondog_core::RobotModel;
use irondog_core::config::EngineKind;
use irondog_core::gait::{Command, Gait, Pattern};
use irondog_sim::Ground;
use irondog_sim::task::baseline_targets;
use irondog_sim::terrain::{Heightfield, slope_height};
use irondog_sim::{Physics, Result, RobotWorld, World, WorldParams};

fn settle(w: &mut RobotWorld, steps: usize) -> Result<()> {
    let t = w.servo_angles();
    for _ in 0..steps {
        w.command_servos(&t)?;
        w.step_control()?;
    }
    Ok(())
}

#[test]
fn contacts_while_standing_and_not_for_a_swing_foot() -> Result<()> {
    let m = RobotModel::default();
    let mut w = RobotWorld::new(&m, WorldParams::new(&m))?;
    settle(&mut w, 10)?;
    assert_eq!(w.foot_contacts(), [true; 4], "standing");
    for v in w.foot_velocities() {
        assert!(
            v.iter().all(|x| x.abs() < 0.05),
            "standing feet still: {v:?}"
        );
    }
    let gait = Gait::from_model(&m, "default")?;
    let cmd = Command::new(0.15, 0.0, 0.0);
    let swing = 1.0 - Pattern::Trot.duty();
    let (mut checked, mut in_air, mut high) = (0, 0, 0);
    for i in 0..25 {
        let t = 0.02 * f64::from(i);
        let (q, _) = baseline_targets(&m, &gait, Pattern::Trot, &cmd, t)?;
        w.command_joints(&q)?;
        w.step_control()?;
        // The latency delays the targets by one control step: the gait time acting now is t.
        let phase = gait.phase(t, Pattern::Trot)?;
        let contacts = w.foot_contacts();
        let r = m.config.legs.foot_radius;
        for (f, c) in w.foot_positions().iter().zip(contacts) {
            let gap = f[2] - r;
            if gap > 0.005 {
                high += 1;
                assert!(!c, "a foot {gap} m up has no contact");
            }
            if c {
                assert!(
                    gap < 0.003,
                    "a foot in contact is at most a few mm up: {gap}"
                );
            }
        }
        for l in 0..4 {
            let p = phase[l] / swing;
            if (0.35..0.65).contains(&p) {
                checked += 1;
                in_air += usize::from(!contacts[l]);
            }
        }
    }
    assert!(checked >= 8, "mid-swing samples: {checked}");
    assert!(high >= 8, "feet were seen in the air: {high}");
    assert!(
        4 * in_air >= 3 * checked,
        "mid-swing feet are off the ground: {in_air}/{checked}"
    );
    Ok(())
}

#[test]
fn no_contacts_in_the_air() -> Result<()> {
    let m = RobotModel::default();
    let mut p = WorldParams::new(&m);
    p.clearance = 0.05;
    let mut w = RobotWorld::new(&m, p)?;
    settle(&mut w, 1)?;
    assert_eq!(w.foot_contacts(), [false; 4]);
    let v = w.foot_velocities();
    assert!(v.iter().all(|f| f[2] < -0.1), "falling feet: {v:?}");
    Ok(())
}

#[test]
fn a_push_changes_the_trunk_velocity() -> Result<()> {
    let m = RobotModel::default();
    let mut w = RobotWorld::new(&m, WorldParams::new(&m))?;
    settle(&mut w, 5)?;
    let v0 = w.trunk_linvel();
    w.apply_push([0.3, -0.2])?;
    let v1 = w.trunk_linvel();
    assert!((v1[0] - v0[0] - 0.3).abs() < 1e-4, "{v0:?} -> {v1:?}");
    assert!((v1[1] - v0[1] + 0.2).abs() < 1e-4, "{v0:?} -> {v1:?}");
    let x0 = w.trunk_position()[0];
    w.step_physics()?;
    assert!(
        w.trunk_linvel()[0] > 0.1,
        "after a step: {:?}",
        w.trunk_linvel()
    );
    assert!(w.trunk_position()[0] > x0 + 0.0005, "the trunk moved");
    assert!(w.apply_push([f64::NAN, 0.0]).is_err());
    Ok(())
}

#[test]
fn payload_and_mass_scales_change_the_total_mass() -> Result<()> {
    let m = RobotModel::default();
    let base = RobotWorld::new(&m, WorldParams::new(&m))?.total_mass();
    let c = &m.config;
    let expected = c.trunk.mass + 4.0 * (c.coxa.mass + c.femur.mass + c.tibia.mass);
    assert!((base - expected).abs() < 1e-4, "{base} vs {expected}");
    let mut p = WorldParams::new(&m);
    p.payload = 0.5;
    let with_payload = RobotWorld::new(&m, p.clone())?.total_mass();
    assert!((with_payload - base - 0.5).abs() < 1e-4, "{with_payload}");
    p.payload = 0.0;
    p.mass_scale = [1.1; 13];
    let scaled = RobotWorld::new(&m, p.clone())?.total_mass();
    assert!((scaled - 1.1 * base).abs() < 1e-4, "{scaled}");
    p.mass_scale[0] = 0.0;
    assert!(RobotWorld::new(&m, p).is_err());
    Ok(())
}

/// On both engines (the trunk fixed in the air).
#[test]
fn servo_strength_scales_the_torque_limit() -> Result<()> {
    let m = RobotModel::default();
    for engine in [EngineKind::Rapier, EngineKind::Tree] {
        let mut p = WorldParams::new(&m);
        p.engine = engine;
        p.fixed_trunk = true;
        p.clearance = 0.1;
        p.servo_strength[0] = 0.5;
        let stall = p.servo.stall_torque;
        let mut w = World::new(&m, p)?;
        let mut t = w.servo_angles();
        t[0] += 0.5;
        t[3] += 0.5;
        // Latency 1: the second command puts the targets in effect.
        w.command_servos(&t)?;
        w.step_physics()?;
        w.command_servos(&t)?;
        w.step_physics()?;
        let tau = w.servo_torques();
        assert!(tau[0].abs() <= 0.5 * stall + 1e-9, "{engine:?}: {}", tau[0]);
        assert!(tau[0].abs() > 0.3 * stall, "{engine:?}: {}", tau[0]);
        assert!(
            tau[3].abs() > 0.9 * stall,
            "{engine:?}: the unscaled servo: {}",
            tau[3]
        );
    }
    Ok(())
}

#[test]
fn rough_terrain_stands_on_the_flat_start_patch() -> Result<()> {
    let m = RobotModel::default();
    let cfg = &m.config.task.terrain;
    let h = Arc::new(Heightfield::rough(cfg, 7));
    let mut p = WorldParams::new(&m);
    p.ground = Ground::Rough(h.clone());
    let mut w = RobotWorld::new(&m, p)?;
    // The collider matches the heightfield (orientation and scale), off the flat patch too.
    let mut worst = 0.0_f64;
    for (x, y) in [(0.0, 0.0), (0.7, 0.3), (-0.9, 0.6), (0.4, -1.1), (1.5, 1.2)] {
        let cast = w.cast_ground_height(x, y).expect("the ray hits");
        worst = worst.max((cast - h.height_at(x, y)).abs());
        assert!((w.ground_height(x, y) - h.height_at(x, y)).abs() < 1e-12);
    }
    assert!(worst < 2e-3, "ray vs heightfield: {worst} m");
    assert!(
        h.height_at(1.5, 1.2).abs() > 1e-4,
        "rough away from the start"
    );
    let z0 = w.trunk_position()[2];
    settle(&mut w, 15)?;
    assert_eq!(w.foot_contacts(), [true; 4]);
    assert!((w.trunk_position()[2] - z0).abs() < 0.01, "stands");
    Ok(())
}

#[test]
fn slope_ground_height_matches_slope_height() -> Result<()> {
    let m = RobotModel::default();
    let cfg = m.config.task.terrain.clone();
    let mut p = WorldParams::new(&m);
    p.ground = Ground::Slope(cfg.clone());
    let mut w = RobotWorld::new(&m, p)?;
    for (x, y) in [(0.0, 0.0), (0.5, 0.2), (-1.0, -0.4), (2.0, 1.0)] {
        let cast = w.cast_ground_height(x, y).expect("the ray hits");
        assert!((cast - slope_height(&cfg, x)).abs() < 1e-4, "{x}: {cast}");
        assert!((w.ground_height(x, y) - slope_height(&cfg, x)).abs() < 1e-12);
    }
    // The robot starts aligned with the incline: pitched nose-up by the slope angle, every
    // foot sphere just touching the plane (its centre one radius above it along the normal).
    let (sn, cs) = cfg.slope_angle.sin_cos();
    let r = m.config.legs.foot_radius;
    for f in w.foot_positions() {
        let d = -sn * f[0] + cs * f[2];
        assert!((d - r).abs() < 1e-5, "foot centre {d} m from the slope");
    }
    let [qw, qx, qy, qz] = w.trunk_quaternion();
    let pitch = (2.0 * (qw * qy - qz * qx)).asin();
    assert!((pitch + cfg.slope_angle).abs() < 1e-6, "pitch {pitch}");
    // It then stands on it: after the landing (0.5 s), all four feet in contact and the trunk
    // still within 5 mm over the next second.
    let hold = w.servo_angles();
    let run = |w: &mut RobotWorld, steps: usize| -> Result<()> {
        for _ in 0..steps {
            w.command_servos(&hold)?;
            w.step_control()?;
        }
        Ok(())
    };
    run(&mut w, 25)?;
    assert_eq!(w.foot_contacts(), [true; 4]);
    let p0 = w.trunk_position();
    run(&mut w, 50)?;
    assert_eq!(w.foot_contacts(), [true; 4]);
    let p1 = w.trunk_position();
    let moved = (0..3).map(|k| (p1[k] - p0[k]).powi(2)).sum::<f64>().sqrt();
    assert!(moved < 5e-3, "moved {moved} m, from {p0:?} to {p1:?}");
    Ok(())
}

#[test]
fn tilt_platform_follows_the_schedule() -> Result<()> {
    let m = RobotModel::default();
    let mut cfg = m.config.task.terrain.clone();
    cfg.tilt_period = 0.4;
    let mut p = WorldParams::new(&m);
    p.ground = Ground::Tilt(cfg.clone());
    let mut w = RobotWorld::new(&m, p)?;
    settle(&mut w, 10)?;
    let [roll, pitch] = irondog_sim::terrain::tilt_at(&cfg, w.time());
    assert!(roll.abs() + pitch.abs() > 0.05, "tilted by now");
    for (x, y) in [(0.3, 0.0), (0.0, 0.3), (0.2, -0.4)] {
        let cast = w.cast_ground_height(x, y).expect("the ray hits");
        assert!((cast - w.ground_height(x, y)).abs() < 1e-4);
    }
    // Small-angle check of the plane: z ≈ −pitch·x... sign by the rotation Ry(pitch)·Rx(roll).
    let z = w.ground_height(0.3, 0.0);
    assert!((z + 0.3 * pitch.tan()).abs() < 1e-3, "{z} vs pitch {pitch}");
    // One control step on, rolled and pitched: the platform's f32 rotation is the
    // engine-neutral Ry(pitch)·Rx(roll).
    settle(&mut w, 1)?;
    let [roll, pitch] = irondog_sim::terrain::tilt_at(&cfg, w.time());
    assert!(roll.abs() > 0.05 && pitch.abs() > 0.05, "{roll}, {pitch}");
    let r = irondog_sim::ground::tilt_rotation([roll, pitch]);
    let q = w.ground_quaternion();
    let e = [q[0] - r.w, q[1] - r.i, q[2] - r.j, q[3] - r.k];
    assert!(e.iter().all(|d| d.abs() < 1e-6), "{q:?} vs {r:?}");
    Ok(())
}
