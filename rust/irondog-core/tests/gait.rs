//! The Bezier swing, the paper curve's span and reachability, the stance, the schedules, the
//! command mapping and limits, and reachability of every target of the default preset.

use irondog_core::gait::{
    Command, Gait, GaitConfig, N_POINTS, PAPER_POINTS, PAPER_STEP, Pattern, Preset, TABLE3_MM,
    bezier, bezier_extrema, bezier_nd, bezier3,
};
use irondog_core::kinematics::{leg_ik, standing_feet};
use irondog_core::{Error, Leg, RobotConfig, RobotModel};
use nalgebra::Vector3;

fn model() -> RobotModel {
    RobotModel::default()
}

fn gait(preset: &str) -> Gait {
    Gait::from_model(&model(), preset).expect("the shipped gait builds")
}

/// The direct Bernstein sum of Eq. 42–44 with integer binomials.
fn direct(points: &[[f64; 2]], t: f64) -> [f64; 2] {
    let n = points.len() - 1;
    let mut out = [0.0; 2];
    for (k, p) in points.iter().enumerate() {
        let mut c: u64 = 1;
        for j in 0..k as u64 {
            c = c * (n as u64 - j) / (j + 1);
        }
        let b = c as f64 * t.powi(k as i32) * (1.0 - t).powi((n - k) as i32);
        out[0] += b * p[0];
        out[1] += b * p[1];
    }
    out
}

fn arg_of(e: &Error) -> &str {
    match e {
        Error::InvalidArgument { arg, .. } => arg,
        other => panic!("expected InvalidArgument, got {other:?}"),
    }
}

fn field_of(e: &Error) -> &str {
    match e {
        Error::InvalidValue { field, .. } => field,
        other => panic!("expected InvalidValue, got {other:?}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Bezier

#[test]
fn bezier_matches_the_direct_binomial_formula_at_degree_13() {
    for i in 0..=1000 {
        let t = i as f64 / 1000.0;
        let b = bezier(&PAPER_POINTS, t).unwrap();
        let d = direct(&PAPER_POINTS, t);
        assert!(
            (b[0] - d[0]).abs() < 1e-13 && (b[1] - d[1]).abs() < 1e-13,
            "t {t}: {b:?} vs {d:?}"
        );
    }
}

#[test]
fn bezier_interpolates_its_end_points_exactly() {
    assert_eq!(bezier(&PAPER_POINTS, 0.0).unwrap(), PAPER_POINTS[0]);
    assert_eq!(
        bezier(&PAPER_POINTS, 1.0).unwrap(),
        PAPER_POINTS[N_POINTS - 1]
    );
    let p3 = [[0.0, 1.0, 2.0], [3.0, -1.0, 5.0], [4.0, 4.0, -4.0]];
    assert_eq!(bezier3(&p3, 0.0).unwrap(), p3[0]);
    assert_eq!(bezier3(&p3, 1.0).unwrap(), p3[2]);
    // Degree 2 in 3-D: (1−t)² P0 + 2t(1−t) P1 + t² P2.
    let t: f64 = 0.3;
    let b = bezier3(&p3, t).unwrap();
    for d in 0..3 {
        let e = (1.0 - t).powi(2) * p3[0][d] + 2.0 * t * (1.0 - t) * p3[1][d] + t * t * p3[2][d];
        assert!((b[d] - e).abs() < 1e-14);
    }
    // One point: a constant.
    assert_eq!(bezier(&[[1.5, -2.0]], 0.7).unwrap(), [1.5, -2.0]);
}

#[test]
fn bezier_stays_in_the_convex_hull_of_its_points() {
    for dir in 0..64 {
        let a = std::f64::consts::TAU * dir as f64 / 64.0;
        let (c, s) = (a.cos(), a.sin());
        let support = PAPER_POINTS
            .iter()
            .map(|p| c * p[0] + s * p[1])
            .fold(f64::MIN, f64::max);
        for i in 0..=500 {
            let b = bezier(&PAPER_POINTS, i as f64 / 500.0).unwrap();
            assert!(c * b[0] + s * b[1] <= support + 1e-15);
        }
    }
}

#[test]
fn bezier_of_many_points_has_linear_precision_and_no_overflow() {
    // Points k/n on a line give B(t) = t exactly, at any degree (n! overflows f64 at n = 171).
    for n in [13usize, 40, 200, 1000] {
        let pts: Vec<[f64; 1]> = (0..=n).map(|k| [k as f64 / n as f64]).collect();
        for i in 0..=20 {
            let t = i as f64 / 20.0;
            let b = bezier_nd(&pts, t).unwrap()[0];
            assert!(b.is_finite() && (b - t).abs() < 1e-12, "n {n} t {t}: {b}");
        }
        // (k/n)² gives t² + t(1 − t)/n.
        let sq: Vec<[f64; 1]> = (0..=n).map(|k| [(k as f64 / n as f64).powi(2)]).collect();
        let t = 0.37;
        let b = bezier_nd(&sq, t).unwrap()[0];
        assert!((b - (t * t + t * (1.0 - t) / n as f64)).abs() < 1e-12);
    }
}

#[test]
fn bezier_rejects_bad_arguments() {
    assert_eq!(arg_of(&bezier(&[], 0.5).unwrap_err()), "points");
    assert_eq!(arg_of(&bezier(&PAPER_POINTS, f64::NAN).unwrap_err()), "t");
    assert_eq!(arg_of(&bezier(&PAPER_POINTS, 1.5).unwrap_err()), "t");
    assert_eq!(arg_of(&bezier(&PAPER_POINTS, -1e-9).unwrap_err()), "t");
    assert_eq!(
        arg_of(&bezier(&[[0.0, 0.0], [f64::INFINITY, 1.0]], 0.5).unwrap_err()),
        "points"
    );
    assert_eq!(
        arg_of(&bezier_extrema(&PAPER_POINTS, 2).unwrap_err()),
        "axis"
    );
}

// ---------------------------------------------------------------------------------------------
// The paper's curve

#[test]
fn table3_is_converted_to_metres_once() {
    for (m, mm) in PAPER_POINTS.iter().zip(TABLE3_MM.iter()) {
        assert!((m[0] * 1000.0 - mm[0]).abs() < 1e-9 && (m[1] * 1000.0 - mm[1]).abs() < 1e-9);
    }
    assert!((PAPER_STEP - 0.19).abs() < 1e-15);
}

/// The span of the curve itself (not of its control points), pinned. a is backward-positive.
#[test]
fn paper_curve_span_is_pinned() {
    let (a_min, a_max) = bezier_extrema(&PAPER_POINTS, 0).unwrap();
    let (d_min, d_max) = bezier_extrema(&PAPER_POINTS, 1).unwrap();
    // Horizontal: −122.7 mm (ahead of the hip; t = 0.826) to +128.8 mm (behind; t = 0.197).
    assert!((a_min.value - -0.122_689).abs() < 1e-6, "{a_min:?}");
    assert!((a_min.t - 0.8256).abs() < 1e-3);
    assert!((a_max.value - 0.128_817).abs() < 1e-6, "{a_max:?}");
    assert!((a_max.t - 0.1972).abs() < 1e-3);
    // The control points reach −151.5 … +150 mm; the curve only 251.5 mm of that 301.5.
    assert!((a_max.value - a_min.value - 0.251_507).abs() < 1e-6);
    // Step (lift-off to touchdown): 190 mm forward.
    let p0 = bezier(&PAPER_POINTS, 0.0).unwrap();
    let p1 = bezier(&PAPER_POINTS, 1.0).unwrap();
    assert!((p0[0] - p1[0] - 0.19).abs() < 1e-15);
    // Vertical: −260 mm (touchdown) to −153.1 mm (apex, t = 0.499, a = +2.9 mm).
    assert!(
        (d_min.value - -0.26).abs() < 1e-12 && d_min.t == 1.0,
        "{d_min:?}"
    );
    assert!((d_max.value - -0.153_085).abs() < 1e-6, "{d_max:?}");
    assert!((d_max.t - 0.4992).abs() < 1e-3);
    let a_apex = bezier(&PAPER_POINTS, d_max.t).unwrap()[0];
    assert!((a_apex - 0.002_888).abs() < 1e-5, "{a_apex}");
    // Clearance: 99.3 mm above lift-off, 106.9 mm above touchdown, 103.4 mm above the line
    // through both (the stance line).
    assert!((d_max.value - p0[1] - 0.099_315).abs() < 1e-6);
    assert!((d_max.value - p1[1] - 0.106_915).abs() < 1e-6);
}

fn paper_point_under_hip(m: &RobotModel, leg: Leg, t: f64, dx: f64, dz: f64) -> Vector3<f64> {
    let [a, d] = bezier(&PAPER_POINTS, t).unwrap();
    m.hip(leg) + Vector3::new(-a + dx, leg.side() * m.config.legs.coxa_offset, d + dz)
}

/// Verdict: the paper's curve, with (a, d) measured from the hip in the leg plane, is reachable
/// by every leg at every point, within the joint limits, but near full extension (the reach is
/// 0.2857 m at the 20° knee limit; the curve goes to 0.2751 m).
#[test]
fn paper_curve_is_reachable_under_the_hip() {
    let m = model();
    let (mut k_min, mut k_max) = (f64::MAX, f64::MIN);
    for leg in Leg::ALL {
        for i in 0..=2000 {
            let t = i as f64 / 2000.0;
            let p = paper_point_under_hip(&m, leg, t, 0.0, 0.0);
            let q = leg_ik(&m, leg, p).unwrap_or_else(|e| panic!("{leg} t {t}: {e}"));
            k_min = k_min.min(q[2]);
            k_max = k_max.max(q[2]);
        }
    }
    assert!(
        (k_min.to_degrees() - 37.43).abs() < 0.05,
        "{}",
        k_min.to_degrees()
    );
    assert!(
        (k_max.to_degrees() - 119.13).abs() < 0.05,
        "{}",
        k_max.to_degrees()
    );
    // The margins are small: the whole curve moved 30 mm forward or 35 mm back (knee straighter
    // than its 20° limit), 12 mm down (likewise) or 22 mm up (femur past 100°) leaves the reach.
    // So at this robot's standing depth (feet 0.2051 m below the hips, 51 mm higher than the
    // curve's stance) the paper's curve cannot be used as it is.
    let fits = |dx: f64, dz: f64| {
        Leg::ALL.iter().all(|&leg| {
            (0..=2000).all(|i| {
                leg_ik(
                    &m,
                    leg,
                    paper_point_under_hip(&m, leg, i as f64 / 2000.0, dx, dz),
                )
                .is_ok()
            })
        })
    };
    assert!(fits(0.028, 0.0) && fits(-0.033, 0.0) && fits(0.0, 0.021) && fits(0.0, -0.011));
    assert!(!fits(0.030, 0.0) && !fits(-0.035, 0.0) && !fits(0.0, 0.022) && !fits(0.0, -0.012));
    assert!(!fits(0.0, 0.0511));
}

#[test]
fn paper_preset_reproduces_table3_at_its_own_step() {
    let m = model();
    let g = gait("paper");
    assert_eq!(g.preset(), Preset::Paper);
    for leg in Leg::ALL {
        for i in 0..=400 {
            let tau = i as f64 / 400.0;
            let phase = 0.5 * tau * (1.0 - 1e-15);
            let p = g.leg_target(leg, phase, 0.5, [PAPER_STEP, 0.0]).unwrap();
            let e = paper_point_under_hip(&m, leg, phase / 0.5, 0.0, 0.0);
            assert!((p - e).norm() < 1e-12, "{leg} τ {tau}: {p:?} vs {e:?}");
        }
    }
    // And its targets are reachable for the whole command range.
    g.verify_reachable(&m, 200).unwrap();
}

// ---------------------------------------------------------------------------------------------
// The default preset

#[test]
fn default_shape_is_table3_on_the_standing_feet_with_the_configured_clearance() {
    let m = model();
    let g = gait("default");
    let cfg = GaitConfig::iron_dog_mini();
    let shape = g.shape();
    assert_eq!(shape[0][1], 0.0);
    assert!(shape[N_POINTS - 1][1].abs() < 1e-15);
    assert!((shape[0][0] + 0.5).abs() < 1e-15 && (shape[N_POINTS - 1][0] - 0.5).abs() < 1e-15);
    let (w_min, w_max) = bezier_extrema(shape, 1).unwrap();
    assert!(
        w_min.value > -1e-12,
        "the swing dips below the stance line: {w_min:?}"
    );
    assert!((w_max.value - cfg.clearance).abs() < 1e-12);
    let (u_min, u_max) = bezier_extrema(shape, 0).unwrap();
    assert!((u_min.value - -0.651_671).abs() < 1e-5 && (u_max.value - 0.672_049).abs() < 1e-5);
    // The stance line goes through the standing feet, moved by `stance_x_offset`.
    let feet = standing_feet(&m);
    let dx = nalgebra::Vector3::new(cfg.stance_x_offset, 0.0, 0.0);
    for leg in Leg::ALL {
        assert!((g.neutral_feet()[leg.index()] - feet[leg.index()] - dx).norm() < 1e-15);
        let f = feet[leg.index()] - m.hip(leg);
        assert!(
            (f.x - 0.035_355).abs() < 1e-5 && (f.z - -0.205_061).abs() < 1e-5,
            "{f:?}"
        );
    }
}

fn grid(lim: &irondog_core::gait::PatternConfig) -> Vec<Command> {
    let levels = [-1.0, -0.5, 0.0, 0.5, 1.0];
    let mut out = Vec::new();
    for a in levels {
        for b in levels {
            for c in levels {
                out.push(Command::new(
                    a * lim.max_vx,
                    b * lim.max_vy,
                    c * lim.max_yaw_rate,
                ));
            }
        }
    }
    out
}

#[test]
fn every_default_target_is_reachable_over_the_command_range() {
    let m = model();
    let g = gait("default");
    g.verify_reachable(&m, 400).unwrap();
    for p in Pattern::WALKING {
        let period = g.period(p);
        for cmd in grid(g.limits(p)) {
            for i in 0..400 {
                let t = period * i as f64 / 400.0;
                let feet = g.foot_targets(t, p, &cmd).unwrap();
                for leg in Leg::ALL {
                    leg_ik(&m, leg, feet[leg.index()])
                        .unwrap_or_else(|e| panic!("{p} {cmd:?} t {t} {leg}: {e}"));
                }
            }
        }
    }
}

#[test]
fn peak_joint_speeds_at_the_corners_are_within_the_servo_no_load_speed() {
    let m = model();
    let g = gait("default");
    let mut peak = [0.0f64; 3];
    for p in Pattern::WALKING {
        let lim = g.limits(p);
        let period = g.period(p);
        for corner in 0..8 {
            let s = |b: usize| if corner & (1 << b) == 0 { 1.0 } else { -1.0 };
            let cmd = Command::new(
                s(0) * lim.max_vx,
                s(1) * lim.max_vy,
                s(2) * lim.max_yaw_rate,
            );
            let dt = 1e-3;
            let n = (period / dt).round() as usize;
            let q_at = |t: f64| {
                let f = g.foot_targets(t, p, &cmd).unwrap();
                Leg::ALL.map(|leg| leg_ik(&m, leg, f[leg.index()]).unwrap())
            };
            let mut prev = q_at(0.0);
            for i in 1..=n {
                let q = q_at(i as f64 * dt);
                for l in 0..4 {
                    for j in 0..3 {
                        peak[j] = peak[j].max((q[l][j] - prev[l][j]).abs() / dt);
                    }
                }
                prev = q;
            }
        }
    }
    eprintln!(
        "peak joint speeds (rad/s): coxa {:.2}, femur {:.2}, tibia {:.2}",
        peak[0], peak[1], peak[2]
    );
    let w = m.config.servo.no_load_speed;
    assert!(peak.iter().all(|v| *v < w), "{peak:?} vs {w}");
}

// ---------------------------------------------------------------------------------------------
// Stance, continuity, stepping in place

#[test]
fn the_stance_moves_the_foot_back_linearly_at_the_commanded_ground_speed() {
    let g = gait("default");
    for p in Pattern::WALKING {
        let lim = g.limits(p).clone();
        let cmd = Command::new(0.8 * lim.max_vx, -0.6 * lim.max_vy, 0.7 * lim.max_yaw_rate);
        let period = g.period(p);
        let swing = 1.0 - p.duty();
        for leg in Leg::ALL {
            let off = p.offsets()[leg.index()];
            let r = g.neutral_feet()[leg.index()];
            let v = Vector3::new(
                cmd.vx - cmd.yaw_rate * r.y,
                cmd.vy + cmd.yaw_rate * r.x,
                0.0,
            );
            let start = (off + swing) * period;
            let at = |s: f64| {
                g.foot_targets(start + s * p.duty() * period, p, &cmd)
                    .unwrap()[leg.index()]
            };
            let (a, b) = (at(0.1), at(0.9));
            let vel = (b - a) / (0.8 * p.duty() * period);
            assert!((vel + v).norm() < 1e-9, "{p} {leg}: {vel:?} vs −{v:?}");
            // Straight: the midpoint is on the chord.
            assert!((at(0.5) - 0.5 * (a + b)).norm() < 1e-12);
            assert!(!g.in_swing(start + 0.5 * p.duty() * period, p).unwrap()[leg.index()]);
        }
        // The step is v_foot · T_stance.
        let steps = g.step_vectors(p, &cmd).unwrap();
        let r = g.neutral_feet()[0];
        let t_st = g.stance_duration(p);
        assert!((steps[0][0] - (cmd.vx - cmd.yaw_rate * r.y) * t_st).abs() < 1e-15);
        assert!((steps[0][1] - (cmd.vy + cmd.yaw_rate * r.x) * t_st).abs() < 1e-15);
    }
}

#[test]
fn the_foot_path_is_continuous_at_lift_off_and_touchdown() {
    for preset in ["default", "paper"] {
        let g = gait(preset);
        for p in Pattern::WALKING {
            let lim = g.limits(p).clone();
            let period = g.period(p);
            for cmd in [
                Command::ZERO,
                Command::new(lim.max_vx, lim.max_vy, -lim.max_yaw_rate),
            ] {
                for leg in Leg::ALL {
                    let off = p.offsets()[leg.index()];
                    for boundary in [off, off + 1.0 - p.duty(), off + 1.0, off + 2.0 - p.duty()] {
                        let tb = boundary * period;
                        let eps = 1e-12 * period.max(tb.abs());
                        let a = g.foot_targets(tb - eps, p, &cmd).unwrap()[leg.index()];
                        let b = g.foot_targets(tb + eps, p, &cmd).unwrap()[leg.index()];
                        assert!(
                            (a - b).norm() < 1e-9,
                            "{preset} {p} {leg} t {tb}: {a:?} vs {b:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn zero_command_steps_in_place_with_no_net_displacement() {
    let g = gait("default");
    let clearance = GaitConfig::iron_dog_mini().clearance;
    for p in Pattern::WALKING {
        let period = g.period(p);
        let mut z_max = [f64::MIN; 4];
        for i in 0..1000 {
            let t = period * i as f64 / 1000.0 + 0.1234;
            let f = g.foot_targets(t, p, &Command::ZERO).unwrap();
            let f_next = g.foot_targets(t + period, p, &Command::ZERO).unwrap();
            for leg in Leg::ALL {
                let (n, x) = (g.neutral_feet()[leg.index()], f[leg.index()]);
                assert_eq!((x.x, x.y), (n.x, n.y), "{p} {leg}");
                assert!(x.z >= n.z - 1e-12);
                assert!((f_next[leg.index()] - x).norm() < 1e-9);
                z_max[leg.index()] = z_max[leg.index()].max(x.z - n.z);
            }
        }
        assert!(
            z_max.iter().all(|z| (z - clearance).abs() < 1e-4),
            "{z_max:?}"
        );
    }
}

#[test]
fn a_moving_command_repeats_each_cycle_in_the_trunk_frame() {
    let g = gait("default");
    let cmd = Command::new(0.1, 0.05, 0.3);
    for i in 0..100 {
        let t = i as f64 * 0.0371;
        let a = g.foot_targets(t, Pattern::Trot, &cmd).unwrap();
        let b = g
            .foot_targets(t + 3.0 * g.period(Pattern::Trot), Pattern::Trot, &cmd)
            .unwrap();
        for l in 0..4 {
            assert!((a[l] - b[l]).norm() < 1e-9);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Schedules

#[test]
fn trot_swings_fr_with_bl_then_fl_with_br() {
    let g = gait("default");
    let p = Pattern::Trot;
    let t = g.period(p);
    assert_eq!(p.duty(), 0.5);
    assert_eq!(p.offsets(), [0.0, 0.5, 0.5, 0.0]);
    assert_eq!(g.phase(0.0, p).unwrap(), [0.0, 0.5, 0.5, 0.0]);
    assert_eq!(g.in_swing(0.25 * t, p).unwrap(), [true, false, false, true]);
    assert_eq!(g.in_swing(0.75 * t, p).unwrap(), [false, true, true, false]);
    let ph = g.phase(0.3 * t, p).unwrap();
    assert!((ph[0] - 0.3).abs() < 1e-12 && (ph[1] - 0.8).abs() < 1e-12);
    assert_eq!(
        g.in_swing(-0.25 * t, p).unwrap(),
        [false, true, true, false]
    );
}

#[test]
fn pace_swings_the_lateral_pairs() {
    let g = gait("default");
    let p = Pattern::Pace;
    let t = g.period(p);
    assert_eq!(p.duty(), 0.5);
    assert_eq!(g.in_swing(0.25 * t, p).unwrap(), [true, false, true, false]);
    assert_eq!(g.in_swing(0.75 * t, p).unwrap(), [false, true, false, true]);
}

#[test]
fn creep_swings_one_leg_at_a_time_in_the_order_fr_bl_fl_br() {
    let g = gait("default");
    let p = Pattern::Creep;
    let t = g.period(p);
    assert_eq!(p.duty(), 0.75);
    let order = [Leg::FR, Leg::BL, Leg::FL, Leg::BR];
    for i in 0..400 {
        let s = (i as f64 + 0.5) / 400.0;
        let sw = g.in_swing(s * t, p).unwrap();
        assert_eq!(sw.iter().filter(|b| **b).count(), 1, "t {s}");
        assert!(sw[order[(s * 4.0) as usize].index()]);
    }
}

#[test]
fn phases_are_in_the_unit_interval_for_any_finite_time() {
    let g = gait("default");
    for p in Pattern::ALL {
        for t in [0.0, -1e-300, -1e-17, 1e-17, 7.3, -7.3, 1e9, -1e9, 1e300] {
            for ph in g.phase(t, p).unwrap() {
                assert!((0.0..1.0).contains(&ph), "{p} t {t}: {ph}");
            }
            for f in g.foot_targets(t, p, &Command::ZERO).unwrap() {
                assert!(f.iter().all(|c| c.is_finite()));
            }
        }
    }
}

#[test]
fn pattern_and_preset_names() {
    for p in Pattern::ALL {
        assert_eq!(Pattern::from_name(p.name()).unwrap(), p);
    }
    let e = Pattern::from_name("gallop").unwrap_err();
    assert_eq!(arg_of(&e), "pattern");
    let msg = e.to_string();
    assert!(
        msg.contains("trot")
            && msg.contains("pace")
            && msg.contains("creep")
            && msg.contains("gallop")
    );
    assert_eq!(Preset::from_name("paper").unwrap().name(), "paper");
    let e = Gait::from_model(&model(), "fast").unwrap_err();
    assert_eq!(arg_of(&e), "preset");
    assert!(e.to_string().contains("default, paper"));
}

// ---------------------------------------------------------------------------------------------
// Commands and config

#[test]
fn commands_outside_the_limits_or_not_finite_are_errors() {
    let g = gait("default");
    let trot = g.limits(Pattern::Trot).clone();
    assert_eq!(
        (trot.max_vx, trot.max_vy, trot.max_yaw_rate),
        (0.2, 0.1, 0.5)
    );
    let creep = g.limits(Pattern::Creep).clone();
    assert_eq!(
        (creep.max_vx, creep.max_vy, creep.max_yaw_rate),
        (0.05, 0.025, 0.13)
    );
    let at = |p, c: Command| g.foot_targets(0.1, p, &c);
    assert!(at(Pattern::Trot, Command::new(0.2, -0.1, 0.5)).is_ok());
    let e = at(Pattern::Trot, Command::new(0.21, 0.0, 0.0)).unwrap_err();
    assert_eq!(arg_of(&e), "cmd.vx");
    assert!(
        e.to_string().contains("0.2") && e.to_string().contains("gait.trot.max_vx"),
        "{e}"
    );
    assert_eq!(
        arg_of(&at(Pattern::Trot, Command::new(0.0, -0.11, 0.0)).unwrap_err()),
        "cmd.vy"
    );
    assert_eq!(
        arg_of(&at(Pattern::Pace, Command::new(0.0, 0.0, 0.41)).unwrap_err()),
        "cmd.yaw_rate"
    );
    assert_eq!(
        arg_of(&at(Pattern::Creep, Command::new(0.1, 0.0, 0.0)).unwrap_err()),
        "cmd.vx"
    );
    assert_eq!(
        arg_of(&at(Pattern::Trot, Command::new(f64::NAN, 0.0, 0.0)).unwrap_err()),
        "cmd.vx"
    );
    assert_eq!(
        arg_of(&at(Pattern::Trot, Command::new(0.0, 0.0, f64::NEG_INFINITY)).unwrap_err()),
        "cmd.yaw_rate"
    );
    assert_eq!(
        arg_of(
            &g.foot_targets(f64::NAN, Pattern::Trot, &Command::ZERO)
                .unwrap_err()
        ),
        "t"
    );
    assert_eq!(
        arg_of(&g.phase(f64::INFINITY, Pattern::Trot).unwrap_err()),
        "t"
    );
    let c = g
        .clamp_command(Pattern::Trot, &Command::new(1.0, -1.0, 0.1))
        .unwrap();
    assert_eq!(c, Command::new(0.2, -0.1, 0.1));
    assert!(
        g.clamp_command(Pattern::Trot, &Command::new(f64::NAN, 0.0, 0.0))
            .is_err()
    );
    // Explicit leg targets check their arguments too.
    assert_eq!(
        arg_of(&g.leg_target(Leg::FR, 1.0, 0.5, [0.0, 0.0]).unwrap_err()),
        "phase"
    );
    assert_eq!(
        arg_of(&g.leg_target(Leg::FR, 0.2, 1.0, [0.0, 0.0]).unwrap_err()),
        "duty"
    );
    assert_eq!(
        arg_of(
            &g.leg_target(Leg::FR, 0.2, 0.5, [f64::NAN, 0.0])
                .unwrap_err()
        ),
        "step"
    );
}

#[test]
fn the_corner_steps_fit_max_step() {
    let g = gait("default");
    for p in Pattern::WALKING {
        let lim = g.limits(p).clone();
        let cmd = Command::new(lim.max_vx, lim.max_vy, lim.max_yaw_rate);
        let s = g.step_vectors(p, &cmd).unwrap();
        let longest = s.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max);
        assert!(longest <= g.max_step(), "{p}: {longest}");
        // The creep's limits are set by max_step; the trot's and the pace's short swings are
        // bound by the servo speed first (peak_joint_speeds_at_the_corners_...).
        if p == Pattern::Creep {
            assert!(longest > 0.9 * g.max_step(), "{p}: {longest}");
        }
    }
}

#[test]
fn config_validation_names_the_field() {
    let base = GaitConfig::iron_dog_mini();
    assert!(base.validate().is_ok());
    let mut c = base.clone();
    c.trot.period = 0.0;
    assert_eq!(field_of(&c.validate().unwrap_err()), "gait.trot.period");
    let mut c = base.clone();
    c.clearance = f64::NAN;
    assert_eq!(field_of(&c.validate().unwrap_err()), "gait.clearance");
    let mut c = base.clone();
    c.creep.max_vy = -0.1;
    assert_eq!(field_of(&c.validate().unwrap_err()), "gait.creep.max_vy");
    let mut c = base.clone();
    c.max_step = 0.0;
    assert_eq!(field_of(&c.validate().unwrap_err()), "gait.max_step");
    // Limits whose corner step exceeds max_step are refused when that pattern is used, and
    // only then: the others stay usable.
    let mut c = base.clone();
    c.trot.max_vx = 0.6;
    let g = Gait::new(&model(), &c, "default").unwrap();
    let e = g.check_pattern(Pattern::Trot).unwrap_err();
    assert_eq!(field_of(&e), "gait.trot");
    assert!(e.to_string().contains("gait.max_step"), "{e}");
    let e = g
        .foot_targets(0.1, Pattern::Trot, &Command::ZERO)
        .unwrap_err();
    assert_eq!(field_of(&e), "gait.trot");
    for p in [Pattern::Pace, Pattern::Creep, Pattern::Stand] {
        assert!(g.check_pattern(p).is_ok(), "{p}");
        assert!(g.foot_targets(0.1, p, &Command::ZERO).is_ok(), "{p}");
    }
}

/// A geometry change that makes one pattern's limits too wide blames that pattern when it is
/// used, and does not stop the others: a wider coxa offset moves the feet outward, so the yaw
/// rate's contribution to the creep's long-stance step grows past max_step first.
#[test]
fn a_geometry_change_blames_only_the_pattern_that_no_longer_fits() {
    let cfg = RobotConfig::with_overrides(
        None,
        &[("legs.coxa_offset".to_string(), toml::Value::Float(0.1))],
    )
    .unwrap();
    let m = RobotModel::new(cfg);
    let g = Gait::from_model(&m, "default").unwrap();
    assert!(g.check_pattern(Pattern::Trot).is_ok());
    assert!(g.check_pattern(Pattern::Pace).is_ok());
    let e = g.check_pattern(Pattern::Creep).unwrap_err();
    assert_eq!(field_of(&e), "gait.creep");
    let text = e.to_string();
    assert!(
        text.contains("creep command limits") && text.contains("gait.creep.max_vx"),
        "{text}"
    );
}

#[test]
fn gait_keys_are_in_the_config_and_overridable() {
    let keys = RobotConfig::valid_keys();
    for k in [
        "gait.clearance",
        "gait.max_step",
        "gait.stance_z_offset",
        "gait.trot.period",
        "gait.creep.max_yaw_rate",
    ] {
        assert!(keys.iter().any(|x| x == k), "{k}");
    }
    let cfg = RobotConfig::with_overrides(
        None,
        &[("gait.trot.period".to_string(), toml::Value::Float(0.6))],
    )
    .unwrap();
    assert_eq!(cfg.gait.trot.period, 0.6);
    let e = RobotConfig::with_overrides(
        None,
        &[("gait.trot.periodd".to_string(), toml::Value::Float(0.8))],
    )
    .unwrap_err();
    assert!(matches!(e, Error::UnknownKey { .. }));
    let m = RobotModel::new(cfg);
    let g = Gait::from_model(&m, "default").unwrap();
    assert_eq!(g.period(Pattern::Trot), 0.6);
    assert_eq!(g.swing_duration(Pattern::Trot), 0.3);
}

#[test]
fn an_unreachable_config_fails_verification() {
    let m = model();
    let mut c = GaitConfig::iron_dog_mini();
    c.clearance = 0.15;
    let g = Gait::new(&m, &c, "default").unwrap();
    assert!(matches!(
        g.verify_reachable(&m, 50).unwrap_err(),
        Error::Unreachable { .. }
    ));
    assert!(matches!(
        g.verify_reachable(&m, 1).unwrap_err(),
        Error::InvalidArgument { .. }
    ));
}

#[test]
fn stand_holds_the_neutral_feet_with_a_constant_phase() {
    for preset in ["default", "paper"] {
        let g = gait(preset);
        let p = Pattern::Stand;
        assert_eq!(Pattern::from_name("stand").unwrap(), p);
        assert_eq!(p.name(), "stand");
        assert_eq!(p.duty(), 1.0);
        assert_eq!(g.swing_duration(p), 0.0);
        let touchdown = g.shape()[N_POINTS - 1][1];
        // Any finite command is accepted and ignored; the command limits are zero.
        let lim = g.limits(p).clone();
        assert_eq!((lim.max_vx, lim.max_vy, lim.max_yaw_rate), (0.0, 0.0, 0.0));
        let cmds = [Command::ZERO, Command::new(0.15, -0.1, 0.5)];
        for cmd in cmds {
            assert_eq!(g.step_vectors(p, &cmd).unwrap(), [[0.0; 2]; 4]);
            assert_eq!(g.clamp_command(p, &cmd).unwrap(), Command::ZERO);
            for t in [0.0, 0.37, 12.5, -3.0, 1e9] {
                assert_eq!(g.phase(t, p).unwrap(), [0.0; 4]);
                assert_eq!(g.in_swing(t, p).unwrap(), [false; 4]);
                let feet = g.foot_targets(t, p, &cmd).unwrap();
                for leg in Leg::ALL {
                    let n = g.neutral_feet()[leg.index()];
                    let want = n + Vector3::new(0.0, 0.0, touchdown);
                    assert!((feet[leg.index()] - want).norm() < 1e-15, "{preset} {leg}");
                }
            }
        }
        let e = g
            .foot_targets(0.0, p, &Command::new(f64::NAN, 0.0, 0.0))
            .unwrap_err();
        assert_eq!(arg_of(&e), "cmd.vx");
    }
    // The default preset stands on the stance line through the standing feet shifted by
    // stance_x_offset, within the joint limits.
    let m = model();
    let g = gait("default");
    let feet = g.foot_targets(0.0, Pattern::Stand, &Command::ZERO).unwrap();
    let cfg = GaitConfig::iron_dog_mini();
    for leg in Leg::ALL {
        let want = standing_feet(&m)[leg.index()]
            + Vector3::new(cfg.stance_x_offset, 0.0, cfg.stance_z_offset);
        assert!((feet[leg.index()] - want).norm() < 1e-12, "{leg}");
        leg_ik(&m, leg, feet[leg.index()]).unwrap();
    }
}
