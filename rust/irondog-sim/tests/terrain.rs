//! The terrains' geometry: the rough heightfield's bounds, smoothness, seeding and flat start;
//! the slope; the tilt schedule.

use irondog_core::RobotConfig;
use irondog_sim::terrain::{
    Heightfield, START_FLAT, START_RAMP, TerrainKind, slope_height, tilt_at,
};

#[test]
fn rough_heightfield() {
    let cfg = RobotConfig::iron_dog_mini().task.terrain;
    let h = Heightfield::rough(&cfg, 42);
    assert_eq!(h.n, (cfg.rough_size / cfg.rough_cell).round() as usize + 1);
    let peak = h.heights.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    assert!(
        peak <= cfg.rough_amplitude + 1e-12 && peak > 0.5 * cfg.rough_amplitude,
        "{peak}"
    );
    assert_eq!(h, Heightfield::rough(&cfg, 42));
    assert_ne!(h, Heightfield::rough(&cfg, 43));
    // Flat at the start, rough away from it.
    for (x, y) in [(0.0_f64, 0.0), (0.2, 0.1), (-0.1, -0.2)] {
        assert!(x.hypot(y) < START_FLAT);
        assert_eq!(h.height_at(x, y), 0.0);
    }
    let far: f64 = (0..100)
        .map(|k| h.height_at(1.0 + 0.02 * f64::from(k), 0.7).abs())
        .sum();
    assert!(far > 0.0 && START_RAMP < 1.0);
    // Smooth: neighbouring cells differ by much less than the amplitude.
    let n = h.n;
    let step = (1..n).map(|i| (h.heights[i * n + n / 3] - h.heights[(i - 1) * n + n / 3]).abs());
    let max_step = step.fold(0.0_f64, f64::max);
    assert!(max_step < 0.5 * cfg.rough_amplitude, "{max_step}");
    assert_eq!(h.height_at(100.0, 0.0), 0.0);
}

#[test]
fn amplitude_up_to_three_centimetres() {
    let mut cfg = RobotConfig::iron_dog_mini().task.terrain;
    cfg.rough_amplitude = 0.03;
    let h = Heightfield::rough(&cfg, 1);
    let peak = h.heights.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    assert!((peak - 0.03).abs() < 1e-12);
}

#[test]
fn slope_and_tilt() {
    let cfg = RobotConfig::iron_dog_mini().task.terrain;
    assert!((slope_height(&cfg, 1.0) - cfg.slope_angle.tan()).abs() < 1e-15);
    assert_eq!(tilt_at(&cfg, 0.0), [0.0, 0.0]);
    let mut max = [0.0_f64; 2];
    for k in 0..4000 {
        let [r, p] = tilt_at(&cfg, 0.01 * f64::from(k));
        max = [max[0].max(r.abs()), max[1].max(p.abs())];
    }
    assert!(
        (max[0] - cfg.tilt_amplitude).abs() < 1e-3 && (max[1] - cfg.tilt_amplitude).abs() < 1e-3
    );
    assert!(
        TerrainKind::from_name("ice")
            .unwrap_err()
            .to_string()
            .contains("rough")
    );
    assert_eq!(TerrainKind::from_name("tilt").ok(), Some(TerrainKind::Tilt));
}
