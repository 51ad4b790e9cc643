//! The gait patterns and the gait config (the `[gait]` table): timing and command limits per
//! pattern, and their value checks. The gait maths is in [`crate::gait`].

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, check_value};

/// A gait pattern: which legs swing together.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Pattern {
    /// Diagonal pairs: FR + BL swing, then FL + BR (Section 3.3, Fig. 11). Duty factor 0.5.
    Trot,
    /// Lateral pairs: FR + BR swing, then FL + BL. Duty factor 0.5.
    Pace,
    /// Walk, one leg at a time in the order FR, BL, FL, BR (a lateral-sequence walk: each hind
    /// lift-off is followed by the fore leg of the same side). Duty factor 0.75, so exactly one
    /// foot is in the air at any time and three support the trunk.
    Creep,
    /// Standing: no leg swings. Every foot holds its neutral point (the stance line's middle,
    /// [`crate::gait::Gait::neutral_feet`]), the phase is 0 for every leg at all times, the duty factor is 1
    /// and the command is ignored (any finite command is accepted; it gives no step). Its
    /// limits ([`STAND_LIMITS`]) are zero.
    Stand,
}

/// The timing and command limits of [`Pattern::Stand`]: no step, so no command range; the period
/// (1 s) only scales the constant phase.
pub const STAND_LIMITS: PatternConfig = PatternConfig {
    period: 1.0,
    max_vx: 0.0,
    max_vy: 0.0,
    max_yaw_rate: 0.0,
    default_vx: 0.0,
    default_vy: 0.0,
    default_yaw_rate: 0.0,
};

impl Pattern {
    /// All patterns.
    pub const ALL: [Pattern; 4] = [Pattern::Trot, Pattern::Pace, Pattern::Creep, Pattern::Stand];

    /// The patterns that step (all but [`Pattern::Stand`]).
    pub const WALKING: [Pattern; 3] = [Pattern::Trot, Pattern::Pace, Pattern::Creep];

    /// The valid names, as [`Pattern::from_name`] accepts them.
    pub const NAMES: [&'static str; 4] = ["trot", "pace", "creep", "stand"];

    /// The pattern of this name (`trot`, `pace`, `creep` or `stand`).
    pub fn from_name(name: &str) -> Result<Pattern> {
        Pattern::NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| Pattern::ALL[i])
            .ok_or_else(|| Error::InvalidArgument {
                arg: "pattern".to_string(),
                expected: "one of trot, pace, creep, stand".to_string(),
                got: format!("`{name}`"),
            })
    }

    /// The pattern's name.
    pub fn name(self) -> &'static str {
        Pattern::NAMES[self as usize]
    }

    /// The duty factor β: the fraction of the cycle each foot is on the ground.
    pub fn duty(self) -> f64 {
        match self {
            Pattern::Trot | Pattern::Pace => 0.5,
            Pattern::Creep => 0.75,
            Pattern::Stand => 1.0,
        }
    }

    /// Per-leg lift-off offsets (fraction of the cycle), in leg order FR, FL, BR, BL.
    pub fn offsets(self) -> [f64; 4] {
        match self {
            Pattern::Trot => [0.0, 0.5, 0.5, 0.0],
            Pattern::Pace => [0.0, 0.5, 0.0, 0.5],
            Pattern::Creep => [0.0, 0.5, 0.75, 0.25],
            Pattern::Stand => [0.0; 4],
        }
    }
}

impl fmt::Display for Pattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The timing and command limits of one pattern (`[gait.trot]`, `[gait.pace]`, `[gait.creep]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatternConfig {
    /// Cycle period (s): one swing plus one stance of each leg. Default 0.5 trot, 0.35 pace,
    /// 2.0 creep (Fig. 12a's 0.5 s swing kept by the creep only; the trot and the pace are
    /// shortened by measurement in physics, docs/gait.md).
    pub period: f64,
    /// Largest |vx| accepted (m/s). Default 0.2 trot, 0.15 pace, 0.05 creep.
    pub max_vx: f64,
    /// Largest |vy| accepted (m/s). Default 0.1 trot, 0.075 pace, 0.025 creep.
    pub max_vy: f64,
    /// Largest |yaw_rate| accepted (rad/s). Default 0.5 trot, 0.4 pace, 0.13 creep.
    pub max_yaw_rate: f64,
    /// The forward speed commanded when `task.commands.vx` is unset (m/s), within `max_vx`.
    /// Default 0.2 trot, 0.15 pace, 0.05 creep (each walks at it: docs/scenarios.md).
    pub default_vx: f64,
    /// The lateral speed commanded when `task.commands.vy` is unset (m/s), within `max_vy`.
    /// Default 0.
    pub default_vy: f64,
    /// The yaw rate commanded when `task.commands.yaw_rate` is unset (rad/s), within
    /// `max_yaw_rate`. Default 0.
    pub default_yaw_rate: f64,
}

/// The gait settings (the `[gait]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitConfig {
    /// Swing apex above the stance line (m), `default` preset. Default 0.03.
    pub clearance: f64,
    /// Largest horizontal step per leg, |S| (m); every pattern's command limits must keep every
    /// leg's step within it. Default 0.12.
    pub max_step: f64,
    /// Shift of the stance line along the trunk's z (m), both presets; negative lowers the feet
    /// (raises the trunk). Default 0.0 (the standing feet of Table 5).
    pub stance_z_offset: f64,
    /// Shift of the stance line along the trunk's x (m), `default` preset; negative moves the
    /// feet back. Default −0.05 (1.5 cm behind the hips; Table 5's standing feet are 0.0354 m
    /// ahead of them).
    pub stance_x_offset: f64,
    /// Trot timing and command limits.
    pub trot: PatternConfig,
    /// Pace timing and command limits.
    pub pace: PatternConfig,
    /// Creep timing and command limits.
    pub creep: PatternConfig,
}

impl PatternConfig {
    fn validate(&self, name: &str) -> Result<()> {
        check_value(
            &format!("gait.{name}.period"),
            self.period,
            self.period > 0.0,
            "a finite number > 0 (s)",
        )?;
        for (key, v) in [
            ("max_vx", self.max_vx),
            ("max_vy", self.max_vy),
            ("max_yaw_rate", self.max_yaw_rate),
        ] {
            check_value(
                &format!("gait.{name}.{key}"),
                v,
                v >= 0.0,
                "a finite number >= 0",
            )?;
        }
        for (key, v, max_key, max) in [
            ("default_vx", self.default_vx, "max_vx", self.max_vx),
            ("default_vy", self.default_vy, "max_vy", self.max_vy),
            (
                "default_yaw_rate",
                self.default_yaw_rate,
                "max_yaw_rate",
                self.max_yaw_rate,
            ),
        ] {
            check_value(
                &format!("gait.{name}.{key}"),
                v,
                v.abs() <= max,
                &format!("within ± gait.{name}.{max_key} = {max}"),
            )?;
        }
        Ok(())
    }
}

impl GaitConfig {
    /// The shipped `[gait]` table.
    pub fn iron_dog_mini() -> GaitConfig {
        super::RobotConfig::iron_dog_mini().gait
    }

    /// The settings of one pattern.
    pub fn pattern(&self, pattern: Pattern) -> &PatternConfig {
        match pattern {
            Pattern::Trot => &self.trot,
            Pattern::Pace => &self.pace,
            Pattern::Creep => &self.creep,
            Pattern::Stand => &STAND_LIMITS,
        }
    }

    /// Check every value (finite, periods and lengths > 0, limits >= 0). That the limits fit
    /// `max_step` depends on the robot and is checked by [`crate::gait::Gait::new`].
    pub fn validate(&self) -> Result<()> {
        check_value(
            "gait.clearance",
            self.clearance,
            self.clearance > 0.0,
            "a finite number > 0 (m)",
        )?;
        check_value(
            "gait.max_step",
            self.max_step,
            self.max_step > 0.0,
            "a finite number > 0 (m)",
        )?;
        check_value(
            "gait.stance_z_offset",
            self.stance_z_offset,
            true,
            "a finite number (m)",
        )?;
        check_value(
            "gait.stance_x_offset",
            self.stance_x_offset,
            self.stance_x_offset.abs() <= 0.1,
            "a number in [-0.1, 0.1] (m)",
        )?;
        for p in Pattern::ALL {
            self.pattern(p).validate(p.name())?;
        }
        Ok(())
    }
}
