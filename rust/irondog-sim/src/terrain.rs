//! The terrains' shapes: `flat`, `rough` (a seeded, smooth heightfield), `slope` (an incline)
//! and `tilt` (a platform whose roll and pitch follow a schedule). This module makes the
//! geometry; the world turns it into colliders.

use std::sync::Arc;

use irondog_core::task::TerrainConfig;

use crate::error::{Error, Result};
use crate::rng::Rng;

/// Which terrain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TerrainKind {
    /// A level plane at z = 0.
    Flat,
    /// A seeded smooth heightfield of ± `rough_amplitude`, flat where the robot starts.
    Rough,
    /// A plane inclined by `slope_angle` about y, uphill along +x, through the origin.
    Slope,
    /// A level platform that rolls and pitches on a schedule ([`tilt_at`]).
    Tilt,
}

impl TerrainKind {
    /// The terrain names, as the environments accept them.
    pub const NAMES: [&'static str; 4] = ["flat", "rough", "slope", "tilt"];

    /// The terrain of a name.
    pub fn from_name(name: &str) -> Result<TerrainKind> {
        match name {
            "flat" => Ok(TerrainKind::Flat),
            "rough" => Ok(TerrainKind::Rough),
            "slope" => Ok(TerrainKind::Slope),
            "tilt" => Ok(TerrainKind::Tilt),
            _ => Err(Error::InvalidParameter {
                name: "terrain".to_string(),
                message: format!("expected one of {:?}, got {name:?}", Self::NAMES),
            }),
        }
    }
}

/// Inside this radius (m) of the start the rough terrain is flat, so the robot spawns standing;
/// the roughness ramps in smoothly out to [`START_RAMP`].
pub const START_FLAT: f64 = 0.25;
/// Outer radius (m) of the ramp from the flat start to the full roughness.
pub const START_RAMP: f64 = 0.5;

/// A square grid of heights.
#[derive(Debug, Clone, PartialEq)]
pub struct Heightfield {
    /// Points per side.
    pub n: usize,
    /// Cell size (m).
    pub cell: f64,
    /// Heights (m), row-major: `heights[i * n + j]` is at
    /// `x = −half + i·cell`, `y = −half + j·cell`, half = (n − 1)·cell / 2.
    pub heights: Vec<f64>,
}

fn catmull_rom(p: [f64; 4], t: f64) -> f64 {
    let t2 = t * t;
    let t3 = t2 * t;
    0.5 * (2.0 * p[1]
        + (-p[0] + p[2]) * t
        + (2.0 * p[0] - 5.0 * p[1] + 4.0 * p[2] - p[3]) * t2
        + (-p[0] + 3.0 * p[1] - 3.0 * p[2] + p[3]) * t3)
}

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl Heightfield {
    /// The rough terrain for `seed`: random control heights every `rough_wavelength`,
    /// interpolated bicubically (Catmull–Rom), scaled so that the largest |height| is
    /// `rough_amplitude`, and flattened around the start ([`START_FLAT`], [`START_RAMP`]).
    pub fn rough(cfg: &TerrainConfig, seed: u64) -> Heightfield {
        let mut rng = Rng::new(seed ^ 0x7E22_A1A5_0000_0000);
        let n = (cfg.rough_size / cfg.rough_cell).round() as usize + 1;
        let half = 0.5 * (n - 1) as f64 * cfg.rough_cell;
        let m = (cfg.rough_size / cfg.rough_wavelength).ceil() as usize + 4;
        let ctrl: Vec<f64> = (0..m * m).map(|_| rng.range(-1.0, 1.0)).collect();
        let c = |i: isize, j: isize| {
            let i = i.clamp(0, m as isize - 1) as usize;
            let j = j.clamp(0, m as isize - 1) as usize;
            ctrl[i * m + j]
        };
        let mut heights = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f64 * cfg.rough_cell, j as f64 * cfg.rough_cell);
                let (u, v) = (
                    x / cfg.rough_wavelength + 1.0,
                    y / cfg.rough_wavelength + 1.0,
                );
                let (iu, iv) = (u.floor() as isize, v.floor() as isize);
                let (fu, fv) = (u - u.floor(), v - v.floor());
                let rows: [f64; 4] = std::array::from_fn(|a| {
                    let ii = iu - 1 + a as isize;
                    catmull_rom(std::array::from_fn(|b| c(ii, iv - 1 + b as isize)), fv)
                });
                heights[i * n + j] = catmull_rom(rows, fu);
            }
        }
        let peak = heights.iter().fold(0.0_f64, |a, h| a.max(h.abs()));
        let scale = if peak > 0.0 {
            cfg.rough_amplitude / peak
        } else {
            0.0
        };
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (
                    i as f64 * cfg.rough_cell - half,
                    j as f64 * cfg.rough_cell - half,
                );
                let ramp = smoothstep(START_FLAT, START_RAMP, x.hypot(y));
                heights[i * n + j] *= scale * ramp;
            }
        }
        Heightfield {
            n,
            cell: cfg.rough_cell,
            heights,
        }
    }

    /// Half the side (m).
    pub fn half_size(&self) -> f64 {
        0.5 * (self.n - 1) as f64 * self.cell
    }

    /// The height at (x, y) (m), bilinear between grid points; 0 outside the grid.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        let half = self.half_size();
        let (u, v) = ((x + half) / self.cell, (y + half) / self.cell);
        let last = (self.n - 1) as f64;
        if !(0.0..=last).contains(&u) || !(0.0..=last).contains(&v) {
            return 0.0;
        }
        let (i, j) = (
            (u.floor() as usize).min(self.n - 2),
            (v.floor() as usize).min(self.n - 2),
        );
        let (fu, fv) = (u - i as f64, v - j as f64);
        let h = |a: usize, b: usize| self.heights[a * self.n + b];
        (1.0 - fu) * ((1.0 - fv) * h(i, j) + fv * h(i, j + 1))
            + fu * ((1.0 - fv) * h(i + 1, j) + fv * h(i + 1, j + 1))
    }
}

/// Heightfields per curriculum level: the level's one is drawn from these at each reset.
pub const CURRICULUM_VARIANTS: usize = 4;

/// The terrain curriculum's grounds ([`TerrainConfig::curriculum`]): for each level l above 0,
/// [`CURRICULUM_VARIANTS`] seeded heightfields of amplitude `rough_amplitude · l / (levels −
/// 1)`, built once and shared by every env of a batch; level 0 is flat. Their seeds are fixed
/// (level and variant), so every env sees the same grounds.
#[derive(Debug, Clone, PartialEq)]
pub struct TerrainLevels {
    levels: u32,
    fields: Vec<Arc<Heightfield>>,
}

impl TerrainLevels {
    /// The grounds of `cfg`'s `curriculum_levels` levels.
    pub fn new(cfg: &TerrainConfig) -> TerrainLevels {
        let levels = cfg.curriculum_levels.max(2);
        let mut fields = Vec::with_capacity((levels as usize - 1) * CURRICULUM_VARIANTS);
        for l in 1..levels {
            let level_cfg = TerrainConfig {
                rough_amplitude: cfg.rough_amplitude * f64::from(l) / f64::from(levels - 1),
                ..cfg.clone()
            };
            for v in 0..CURRICULUM_VARIANTS {
                let seed = 0xC022_1C00_0000_0000 ^ (u64::from(l) << 8) ^ v as u64;
                fields.push(Arc::new(Heightfield::rough(&level_cfg, seed)));
            }
        }
        TerrainLevels { levels, fields }
    }

    /// The number of levels.
    pub fn levels(&self) -> u32 {
        self.levels
    }

    /// Level `level`'s heightfield for a draw `pick` (any number; `pick % CURRICULUM_VARIANTS`
    /// chooses the variant); `None` for level 0 (flat) or past the last level.
    pub fn ground(&self, level: u32, pick: u64) -> Option<Arc<Heightfield>> {
        if level == 0 || level >= self.levels {
            return None;
        }
        let i = (level as usize - 1) * CURRICULUM_VARIANTS
            + (pick % CURRICULUM_VARIANTS as u64) as usize;
        self.fields.get(i).cloned()
    }
}

/// The slope's height at x (m): uphill along +x through the origin.
pub fn slope_height(cfg: &TerrainConfig, x: f64) -> f64 {
    x * cfg.slope_angle.tan()
}

/// The tilt platform's (roll, pitch) at time t (s): `A·sin(2πt/T)` and `A·sin(2πt/T − π/2)`,
/// so that it rolls and pitches in turn, each up to ± `tilt_amplitude`, starting level in roll
/// and at −A in pitch eased in over the first quarter period.
pub fn tilt_at(cfg: &TerrainConfig, t: f64) -> [f64; 2] {
    let w = std::f64::consts::TAU * t / cfg.tilt_period;
    let ease = smoothstep(0.0, 0.25 * cfg.tilt_period, t);
    [
        ease * cfg.tilt_amplitude * w.sin(),
        ease * cfg.tilt_amplitude * (w - std::f64::consts::FRAC_PI_2).sin(),
    ]
}
