//! The Watt six-bar: loop closure, inverse round trips, analytic derivatives, femur coupling, the
//! working range, an independent Newton solve of the loop equations, and error handling.

use irondog_core::sixbar::{SixBar, SixBarConfig};
use irondog_core::{Error, RobotConfig};
use nalgebra::{Matrix4, Vector4};

const DEG: f64 = std::f64::consts::PI / 180.0;

fn shipped() -> (RobotConfig, SixBar) {
    let cfg = RobotConfig::iron_dog_mini();
    let bar = SixBar::new(cfg.sixbar_geometry()).expect("the shipped six-bar works over its range");
    (cfg, bar)
}

/// Femur angles over the left-leg femur limits (rad).
fn femurs(cfg: &RobotConfig) -> Vec<f64> {
    let [lo, hi] = cfg.limits.femur;
    (0..=8)
        .map(|i| lo + (hi - lo) * f64::from(i) / 8.0)
        .chain([45.0 * DEG])
        .collect()
}

/// Knee angles across the working range, ends included (rad).
fn knees(bar: &SixBar, n: u32) -> Vec<f64> {
    let [lo, hi] = bar.knee_range();
    (0..=n)
        .map(|i| lo + (hi - lo) * f64::from(i) / f64::from(n))
        .collect()
}

/// Knee angles strictly inside the working range, for finite differences (rad).
fn inner_knees(bar: &SixBar, n: u32) -> Vec<f64> {
    let [lo, hi] = bar.knee_range();
    let (lo, hi) = (lo + 0.5 * DEG, hi - 0.5 * DEG);
    (0..=n)
        .map(|i| lo + (hi - lo) * f64::from(i) / f64::from(n))
        .collect()
}

#[test]
fn loop_closure_residual_over_the_range() {
    let (cfg, bar) = shipped();
    let mut worst: f64 = 0.0;
    for f in femurs(&cfg) {
        for k in knees(&bar, 60) {
            let s = bar.servo_from_knee(f, k).unwrap();
            worst = worst.max(bar.loop_residual(f, s).unwrap());
        }
    }
    assert!(worst <= 1e-9, "worst loop residual {worst:e} m");
}

#[test]
fn round_trips() {
    let (cfg, bar) = shipped();
    for f in femurs(&cfg) {
        for k in knees(&bar, 60) {
            let s = bar.servo_from_knee(f, k).unwrap();
            let k2 = bar.knee_from_servo(f, s).unwrap();
            assert!(
                (k2 - k).abs() <= 1e-9,
                "knee {k} -> servo {s} -> knee {k2} at femur {f}"
            );
        }
        let [slo, shi] = bar.servo_range(f).unwrap();
        for i in 0..=60 {
            let s = slo + (shi - slo) * f64::from(i) / 60.0;
            let k = bar.knee_from_servo(f, s).unwrap();
            let s2 = bar.servo_from_knee(f, k).unwrap();
            assert!(
                (s2 - s).abs() <= 1e-9,
                "servo {s} -> knee {k} -> servo {s2} at femur {f}"
            );
        }
    }
}

#[test]
fn analytic_partials_match_central_differences() {
    let (cfg, bar) = shipped();
    let h = 1e-5;
    for f in femurs(&cfg) {
        for k in inner_knees(&bar, 40) {
            let s = bar.servo_from_knee(f, k).unwrap();
            let ratio = bar.transmission_ratio(f, s).unwrap();
            let fd_s = (bar.knee_from_servo(f, s + h).unwrap()
                - bar.knee_from_servo(f, s - h).unwrap())
                / (2.0 * h);
            assert!(
                (ratio - fd_s).abs() <= 1e-6 * fd_s.abs(),
                "dk/ds {ratio} vs fd {fd_s} at knee {k}"
            );
            let partial = bar.knee_femur_partial(f, s).unwrap();
            let fd_f = (bar.knee_from_servo(f + h, s).unwrap()
                - bar.knee_from_servo(f - h, s).unwrap())
                / (2.0 * h);
            assert!(
                (partial - fd_f).abs() <= 1e-6 * fd_f.abs(),
                "dk/df {partial} vs fd {fd_f} at knee {k}"
            );
        }
    }
}

#[test]
fn knee_depends_on_the_femur() {
    let (_, bar) = shipped();
    let s = bar.servo_from_knee(45.0 * DEG, 90.0 * DEG).unwrap();
    let k40 = bar.knee_from_servo(40.0 * DEG, s).unwrap();
    let k50 = bar.knee_from_servo(50.0 * DEG, s).unwrap();
    assert!(
        (k40 - k50).abs() > 5.0 * DEG,
        "same servo, femur 40° and 50°: knees {k40}, {k50}"
    );

    // Holding the servo, a small femur change moves the knee by ∂k/∂f · Δf.
    let f = 45.0 * DEG;
    let df = 1e-3;
    let dk = bar.knee_from_servo(f + df, s).unwrap() - bar.knee_from_servo(f, s).unwrap();
    let predicted = bar.knee_femur_partial(f, s).unwrap() * df;
    assert!(
        (dk - predicted).abs() <= 1e-2 * predicted.abs(),
        "Δk {dk} vs ∂k/∂f·Δf {predicted}"
    );
}

#[test]
fn standing_pose_and_transmission_angles() {
    let (cfg, bar) = shipped();
    let [lo, hi] = bar.knee_range();
    assert!(
        lo <= 30.0 * DEG && hi >= 140.0 * DEG,
        "range [{lo}, {hi}] must contain [30°, 140°]"
    );
    assert!(
        lo <= cfg.limits.tibia[0] && cfg.limits.tibia[1] <= hi,
        "limits.tibia inside the range"
    );
    let s = bar.servo_from_knee(45.0 * DEG, 90.0 * DEG).unwrap();
    assert!((bar.knee_from_servo(45.0 * DEG, s).unwrap() - 90.0 * DEG).abs() < 1e-9);
    let [slo, shi] = bar.servo_range(45.0 * DEG).unwrap();
    assert!(
        slo < s && s < shi,
        "standing servo {s} inside [{slo}, {shi}]"
    );
    let sign = bar.transmission_ratio(45.0 * DEG, s).unwrap().signum();
    for f in femurs(&cfg) {
        for k in knees(&bar, 200) {
            let s = bar.servo_from_knee(f, k).unwrap();
            for t in bar.transmission_angles(f, s).unwrap() {
                assert!(
                    (30.0 * DEG..=150.0 * DEG).contains(&t),
                    "transmission angle {t} at knee {k}"
                );
            }
            let r = bar.transmission_ratio(f, s).unwrap();
            assert!(r.signum() == sign && r.abs() > 0.3, "ratio {r} at knee {k}");
        }
    }
    // Monotonic: the knee moves one way along a servo sweep.
    let [slo, shi] = bar.servo_range(45.0 * DEG).unwrap();
    let sweep: Vec<f64> = (0..=400)
        .map(|i| {
            bar.knee_from_servo(45.0 * DEG, slo + (shi - slo) * f64::from(i) / 400.0)
                .unwrap()
        })
        .collect();
    assert!(sweep.windows(2).all(|w| (w[1] - w[0]) * sign > 0.0));
}

/// The loop-closure equations written from scratch in the leg plane, with no use of the closed
/// form: unknowns x = (long rod angle, free linker P→B angle, short rod angle, knee); angles of a
/// direction from straight down, CCW: dir(t) = (sin t, −cos t).
struct Loops {
    femur: f64,
    servo: f64,
    cfg: RobotConfig,
}

fn dir(t: f64) -> [f64; 2] {
    [t.sin(), -t.cos()]
}

fn dir_dt(t: f64) -> [f64; 2] {
    [t.cos(), t.sin()]
}

impl Loops {
    fn residual(&self, x: &Vector4<f64>) -> Vector4<f64> {
        let c = &self.cfg.sixbar;
        let f = self.femur;
        let u = [-f.sin(), -f.cos()]; // thigh direction
        let n = [f.cos(), -f.sin()]; // thigh direction turned 90° CCW
        let p = [
            c.pivot_along * u[0] + c.pivot_offset * n[0],
            c.pivot_along * u[1] + c.pivot_offset * n[1],
        ];
        let k = [self.cfg.femur.length * u[0], self.cfg.femur.length * u[1]];
        let a = [
            c.servo_arm * dir(self.servo)[0],
            c.servo_arm * dir(self.servo)[1],
        ];
        let (t_ab, phi, t_cd, knee) = (x[0], x[1], x[2], x[3]);
        // Loop 1: F → A → B = F → P → B.
        let l1 = [
            a[0] + c.long_rod * dir(t_ab)[0] - p[0] - c.linker_pb * dir(phi)[0],
            a[1] + c.long_rod * dir(t_ab)[1] - p[1] - c.linker_pb * dir(phi)[1],
        ];
        // Loop 2: P → C → D = F → K → D; the tibia's absolute angle is knee − femur.
        let tl = knee - f + c.tibia_lever_angle;
        let pc = phi + c.linker_angle;
        let l2 = [
            p[0] + c.linker_pc * dir(pc)[0] + c.short_rod * dir(t_cd)[0]
                - k[0]
                - c.tibia_lever * dir(tl)[0],
            p[1] + c.linker_pc * dir(pc)[1] + c.short_rod * dir(t_cd)[1]
                - k[1]
                - c.tibia_lever * dir(tl)[1],
        ];
        Vector4::new(l1[0], l1[1], l2[0], l2[1])
    }

    fn jacobian(&self, x: &Vector4<f64>) -> Matrix4<f64> {
        let c = &self.cfg.sixbar;
        let (t_ab, phi, t_cd, knee) = (x[0], x[1], x[2], x[3]);
        let tl = knee - self.femur + c.tibia_lever_angle;
        let pc = phi + c.linker_angle;
        let mut j = Matrix4::zeros();
        for r in 0..2 {
            j[(r, 0)] = c.long_rod * dir_dt(t_ab)[r];
            j[(r, 1)] = -c.linker_pb * dir_dt(phi)[r];
            j[(r + 2, 1)] = c.linker_pc * dir_dt(pc)[r];
            j[(r + 2, 2)] = c.short_rod * dir_dt(t_cd)[r];
            j[(r + 2, 3)] = -c.tibia_lever * dir_dt(tl)[r];
        }
        j
    }

    /// Gauss–Newton: x ← x − (JᵀJ)⁻¹ Jᵀ r.
    fn solve(&self, mut x: Vector4<f64>) -> Vector4<f64> {
        for _ in 0..50 {
            let r = self.residual(&x);
            if r.norm() < 1e-14 {
                break;
            }
            let j = self.jacobian(&x);
            let step = (j.transpose() * j)
                .lu()
                .solve(&(j.transpose() * r))
                .expect("regular Jacobian");
            x -= step;
        }
        assert!(self.residual(&x).norm() < 1e-12, "Newton did not converge");
        x
    }
}

#[test]
fn independent_newton_solve_agrees() {
    let (cfg, bar) = shipped();
    for f in [-30.0 * DEG, 45.0 * DEG, 90.0 * DEG] {
        let s_stand = bar.servo_from_knee(f, 90.0 * DEG).unwrap();
        // The only use of the closed form: a starting guess at the standing pose, then perturbed.
        let q = bar.linkage_points(f, s_stand).unwrap();
        let ang = |from: [f64; 2], to: [f64; 2]| (to[0] - from[0]).atan2(-(to[1] - from[1]));
        let guess = Vector4::new(ang(q.a, q.b), ang(q.p, q.b), ang(q.c, q.d), 90.0 * DEG)
            + Vector4::new(0.1, -0.1, 0.1, -0.1);
        let [slo, shi] = bar.servo_range(f).unwrap();
        // Continuation from the standing pose to each end of the servo range.
        for end in [slo, shi] {
            let mut x = guess;
            for i in 0..=40 {
                let s = s_stand + (end - s_stand) * f64::from(i) / 40.0;
                let loops = Loops {
                    femur: f,
                    servo: s,
                    cfg: cfg.clone(),
                };
                x = loops.solve(x + Vector4::new(0.03, -0.03, 0.03, -0.03));
                let k = bar.knee_from_servo(f, s).unwrap();
                assert!(
                    (x[3] - k).abs() <= 1e-6,
                    "Newton knee {} vs closed form {k} at servo {s}",
                    x[3]
                );
            }
        }
    }
}

fn is_range_error(r: irondog_core::Result<f64>, arg: &str) -> bool {
    match r {
        Err(Error::SixBarRange { message }) => message.contains(arg),
        _ => false,
    }
}

#[test]
fn out_of_range_and_nan_are_errors() {
    let (_, bar) = shipped();
    let [lo, hi] = bar.knee_range();
    let f = 45.0 * DEG;
    assert!(is_range_error(bar.servo_from_knee(f, hi + 0.05), "knee"));
    assert!(is_range_error(bar.servo_from_knee(f, lo - 0.05), "knee"));
    assert!(is_range_error(bar.servo_from_knee(f, f64::NAN), "knee"));
    assert!(is_range_error(
        bar.servo_from_knee(f, f64::INFINITY),
        "knee"
    ));
    assert!(is_range_error(
        bar.servo_from_knee(f64::NAN, 90.0 * DEG),
        "femur"
    ));
    let [slo, shi] = bar.servo_range(f).unwrap();
    assert!(is_range_error(bar.knee_from_servo(f, shi + 0.05), "servo"));
    assert!(is_range_error(bar.knee_from_servo(f, slo - 0.05), "servo"));
    assert!(is_range_error(bar.knee_from_servo(f, f64::NAN), "servo"));
    assert!(is_range_error(bar.knee_from_servo(f64::NAN, 0.0), "femur"));
    assert!(is_range_error(bar.transmission_ratio(f, f64::NAN), "servo"));
    assert!(is_range_error(
        bar.knee_femur_partial(f, shi + 0.05),
        "servo"
    ));
    assert!(is_range_error(
        bar.loop_residual(f, f64::NEG_INFINITY),
        "servo"
    ));
    assert!(matches!(
        bar.transmission_angles(f, f64::NAN),
        Err(Error::SixBarRange { .. })
    ));
    assert!(matches!(
        bar.linkage_points(f, f64::NAN),
        Err(Error::SixBarRange { .. })
    ));
    // The message gives the value in degrees and the range.
    let Err(Error::SixBarRange { message }) = bar.servo_from_knee(f, 170.0 * DEG) else {
        panic!("expected a range error");
    };
    assert!(
        message.contains("170.000°") && message.contains("working range"),
        "{message}"
    );
    // Sweep well past both ends: errors or finite values, never NaN.
    for i in -200..=200 {
        let x = f64::from(i) * 2.0 * DEG;
        if let Ok(k) = bar.knee_from_servo(f, x) {
            assert!(k.is_finite() && (lo - 1e-9..=hi + 1e-9).contains(&k));
        }
        if let Ok(s) = bar.servo_from_knee(f, x) {
            assert!(s.is_finite());
        }
    }
}

#[test]
fn validate_names_the_field() {
    let cfg = RobotConfig::iron_dog_mini();
    let mut sb: SixBarConfig = cfg.sixbar.clone();
    assert!(sb.validate().is_ok());
    sb.servo_arm = -0.024;
    match sb.validate() {
        Err(Error::InvalidValue { field, .. }) => assert_eq!(field, "sixbar.servo_arm"),
        other => panic!("expected InvalidValue, got {other:?}"),
    }
    let mut sb = cfg.sixbar.clone();
    sb.tibia_lever = f64::NAN;
    assert!(
        matches!(sb.validate(), Err(Error::InvalidValue { field, .. }) if field == "sixbar.tibia_lever")
    );
    let mut sb = cfg.sixbar.clone();
    sb.branch_loop2 = 0;
    assert!(
        matches!(sb.validate(), Err(Error::InvalidValue { field, .. }) if field == "sixbar.branch_loop2")
    );
    // Through the config path, and a geometry that cannot work over the range.
    let bad = RobotConfig::with_overrides(
        None,
        &[("sixbar.long_rod".to_string(), toml::Value::Float(-0.045))],
    );
    assert!(matches!(bad, Err(Error::InvalidValue { field, .. }) if field == "sixbar.long_rod"));
    let mut broken = cfg.clone();
    broken.sixbar.short_rod = 0.2;
    assert!(
        matches!(SixBar::new(broken.sixbar_geometry()), Err(Error::InvalidValue { field, .. }) if field == "sixbar.knee_range")
    );
}
