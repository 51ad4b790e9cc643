//! The tabulated six-bar (`actuation::KneeMap`) against the six-bar's closed forms
//! (`irondog_core::sixbar::SixBar`): the servo angle, the ratio and the slope of 1/r at 10 000
//! random knees and the range ends, the slope as the interpolant's derivative, dσ/dk = 1/r, and
//! the behaviour at and beyond the range ends.

use irondog_core::RobotModel;
use irondog_core::sixbar::SixBar;
use irondog_sim::actuation::KneeMap;
use irondog_sim::rng::Rng;

fn sixbar() -> SixBar {
    match SixBar::new(RobotModel::default().config.sixbar_geometry()) {
        Ok(s) => s,
        Err(e) => panic!("the six-bar builds: {e}"),
    }
}

fn map(sb: &SixBar) -> KneeMap {
    match KneeMap::new(sb) {
        Ok(m) => m,
        Err(e) => panic!("the knee map builds: {e}"),
    }
}

/// The six-bar's exact servo angle (femur 0) and ratio at `knee`.
fn exact(sb: &SixBar, knee: f64) -> (f64, f64) {
    let s = match sb.servo_from_knee(0.0, knee) {
        Ok(s) => s,
        Err(e) => panic!("servo_from_knee({knee}): {e}"),
    };
    match sb.transmission_ratio(0.0, s) {
        Ok(r) => (s, r),
        Err(e) => panic!("transmission_ratio at knee {knee}: {e}"),
    }
}

#[test]
fn the_map_equals_the_six_bar_over_the_knee_range() {
    let sb = sixbar();
    let m = map(&sb);
    let [lo, hi] = sb.knee_range();
    assert_eq!(m.knee_range(), [lo, hi]);
    let mut rng = Rng::new(12);
    let mut knees: Vec<f64> = (0..10_000)
        .map(|_| lo + (hi - lo) * rng.uniform())
        .collect();
    knees.extend([lo, hi, lo + 1e-12, hi - 1e-12]);
    let (mut e_servo, mut e_ratio, mut e_slope) = (0.0_f64, 0.0_f64, 0.0_f64);
    // The slope against a central difference of the exact 1/r (step 1e-5, truncation ~1e-11).
    let step = 1e-5;
    for &k in &knees {
        let p = m.eval(k);
        let (s, r) = exact(&sb, k);
        let f = 0.3 * (k - 1.0);
        e_servo = e_servo.max((m.servo_from_knee(f, k) - (s - f)).abs());
        e_ratio = e_ratio.max((p.ratio() - r).abs() / r.abs());
        let (a, b) = ((k - step).max(lo), (k + step).min(hi));
        let fd = (1.0 / exact(&sb, b).1 - 1.0 / exact(&sb, a).1) / (b - a);
        let bar = if a == k - step && b == k + step {
            1e-8
        } else {
            // One-sided at the ends: first order, error ~ step·|u''|/2.
            1e-4
        };
        let e = (p.inv_ratio_slope - fd).abs();
        assert!(e < bar, "knee {k}: slope {} vs {fd}", p.inv_ratio_slope);
        if bar < 1e-6 {
            e_slope = e_slope.max(e);
        }
    }
    println!(
        "{} segments; over {} knees: servo angle {e_servo:.1e} rad, ratio {e_ratio:.1e} \
         (relative), (1/r)' vs central difference {e_slope:.1e}",
        m.segments(),
        knees.len()
    );
    assert!(e_servo < 1e-12, "servo angle error {e_servo}");
    assert!(e_ratio < 1e-12, "ratio error {e_ratio}");
}

/// The slope is the derivative of the 1/r interpolant and 1/r the derivative of σ: central
/// differences of the map itself (step 1e-6) agree to their truncation and rounding errors, and
/// the map is continuous across the segment boundaries.
#[test]
fn the_slope_and_the_ratio_are_the_interpolants_derivatives() {
    let sb = sixbar();
    let m = map(&sb);
    let [lo, hi] = sb.knee_range();
    let h = 1e-6;
    let mut rng = Rng::new(3);
    let (mut e_u, mut e_s) = (0.0_f64, 0.0_f64);
    for _ in 0..10_000 {
        let k = lo + h + (hi - lo - 2.0 * h) * rng.uniform();
        let (a, b) = (m.eval(k - h), m.eval(k + h));
        let p = m.eval(k);
        e_u = e_u.max(((b.inv_ratio - a.inv_ratio) / (2.0 * h) - p.inv_ratio_slope).abs());
        e_s = e_s.max(((b.sigma - a.sigma) / (2.0 * h) - p.inv_ratio).abs());
    }
    let n = m.segments();
    let (mut jump_u, mut jump_s) = (0.0_f64, 0.0_f64);
    for i in 1..n {
        let k = lo + (hi - lo) * i as f64 / n as f64;
        let (a, b) = (m.eval(k - 1e-13), m.eval(k + 1e-13));
        jump_u = jump_u.max((b.inv_ratio - a.inv_ratio).abs());
        jump_s = jump_s.max((b.sigma - a.sigma).abs());
    }
    println!(
        "central differences of the map (step {h:.0e}): d(1/r)/dk {e_u:.1e}, dσ/dk − 1/r \
         {e_s:.1e}; jumps at the {} segment boundaries: 1/r {jump_u:.1e}, σ {jump_s:.1e} rad",
        n - 1
    );
    assert!(e_u < 1e-8, "{e_u}");
    assert!(e_s < 1e-8, "{e_s}");
    assert!(jump_u < 1e-12 && jump_s < 1e-12, "{jump_u} {jump_s}");
}

/// Within the six-bar's 1e-9 rad slack beyond the range the map extrapolates the end segments
/// (the six-bar's closed forms accept those knees too); a non-finite knee gives a non-finite
/// reading, not a panic.
#[test]
fn the_range_ends_extrapolate_and_nan_propagates() {
    let sb = sixbar();
    let m = map(&sb);
    let [lo, hi] = sb.knee_range();
    for k in [lo - 1e-9, hi + 1e-9] {
        let (s, r) = exact(&sb, k);
        let p = m.eval(k);
        assert!((p.sigma - s).abs() < 1e-12, "knee {k}");
        assert!((p.ratio() - r).abs() < 1e-12 * r.abs(), "knee {k}");
    }
    for k in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let p = m.eval(k);
        assert!(!p.sigma.is_finite(), "knee {k}: {p:?}");
    }
}
