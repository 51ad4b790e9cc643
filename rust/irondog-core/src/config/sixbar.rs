//! The six-bar geometry config (the `[sixbar]` table), its value checks, and the geometry
//! [`crate::sixbar::SixBar::new`] reads: that table plus the femur and tibia lengths.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, check_positive};

/// The six-bar geometry (the `[sixbar]` table). Lengths are pivot-to-pivot; angles are CCW
/// (the positive knee sense, see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SixBarConfig {
    /// Servo arm length |FA| (m), hip axis to the long rod's pin. Default 0.024 (Table 2).
    pub servo_arm: f64,
    /// Long rod end length |AB| (m). Default 0.045 (Table 2).
    pub long_rod: f64,
    /// Short rod end length |CD| (m). Default 0.012 (Table 2).
    pub short_rod: f64,
    /// Free-linker side |PB| (m), its femur pivot to the long rod's pin. Default 0.0632 (the
    /// 6.32 cm plate dimension of Table 2).
    pub linker_pb: f64,
    /// Free-linker side |PC| (m), its femur pivot to the short rod's pin. Default 0.046 (the
    /// 4.60 cm plate dimension of Table 2).
    pub linker_pc: f64,
    /// Free-linker corner angle BPC (rad), from the P→B side to the P→C side, CCW positive.
    /// |BPC| ≤ 90° keeps all three pivots inside the 6.32 × 4.60 cm plate. Default −1.5708
    /// (−90°: the pivots at three corners of the rectangular plate, P at the right-angle corner).
    pub linker_angle: f64,
    /// Free-linker pivot P along the femur (m), from the hip towards the knee. Default 0.092.
    pub pivot_along: f64,
    /// Free-linker pivot P across the femur (m), positive on the side the femur direction turned
    /// 90° CCW points to (the front when the femur hangs straight down). Default −0.0207.
    pub pivot_offset: f64,
    /// Tibia lever |KD| (m), knee to the short rod's pin on the tibia. Default 0.0148.
    pub tibia_lever: f64,
    /// Tibia lever angle (rad): the direction K→D is the tibia direction (knee to foot) turned by
    /// this angle, CCW positive. Default −0.7959 (−45.6°).
    pub tibia_lever_angle: f64,
    /// Servo-arm zero (rad): the arm angle s (from straight down, CCW) at the servo's centre of
    /// travel. Chosen at the middle of the arm angles the knee range needs over the femur limits,
    /// so the servo's travel is used symmetrically. Servo models use it; the six-bar maths uses s
    /// itself. Default −1.2130 (−69.5°).
    pub servo_zero: f64,
    /// Knee working range [min, max] (rad), in the Table 5 knee convention. Default
    /// [0.3491, 2.5307] (20° to 145°).
    pub knee_range: [f64; 2],
    /// Loop 1 assembly branch, +1 or −1: the side of the line from the long rod's pin B to the
    /// hip F on which the servo-arm pin A lies (+1 to the left, i.e. CCW of it). Default 1.
    pub branch_loop1: i32,
    /// Loop 2 assembly branch, +1 or −1: the side of the line from the tibia pin D to the plate
    /// pivot P on which the plate pin C lies (+1 to the left, i.e. CCW of it). Default −1.
    pub branch_loop2: i32,
}

fn angle(field: &str, v: f64, max: f64) -> Result<()> {
    if v.is_finite() && v.abs() <= max {
        Ok(())
    } else {
        Err(Error::InvalidValue {
            field: field.to_string(),
            message: format!(
                "must be a finite angle within ±{max:.4} rad (±{:.1}°), got {v}",
                max.to_degrees()
            ),
        })
    }
}

fn branch(field: &str, v: i32) -> Result<()> {
    if v == 1 || v == -1 {
        Ok(())
    } else {
        Err(Error::InvalidValue {
            field: field.to_string(),
            message: format!("must be 1 or -1, got {v}"),
        })
    }
}

impl SixBarConfig {
    /// Check every value: lengths finite and positive, angles finite and in range, the knee range
    /// ordered within [0, π], branches ±1. Whether the linkage works over the range is checked by
    /// [`crate::sixbar::SixBar::new`], which also needs the femur and tibia lengths.
    pub fn validate(&self) -> Result<()> {
        check_positive("sixbar.servo_arm", self.servo_arm)?;
        check_positive("sixbar.long_rod", self.long_rod)?;
        check_positive("sixbar.short_rod", self.short_rod)?;
        check_positive("sixbar.linker_pb", self.linker_pb)?;
        check_positive("sixbar.linker_pc", self.linker_pc)?;
        angle("sixbar.linker_angle", self.linker_angle, PI)?;
        check_positive("sixbar.pivot_along", self.pivot_along)?;
        if !self.pivot_offset.is_finite() {
            return Err(Error::InvalidValue {
                field: "sixbar.pivot_offset".to_string(),
                message: format!("must be a finite offset (m), got {}", self.pivot_offset),
            });
        }
        check_positive("sixbar.tibia_lever", self.tibia_lever)?;
        angle("sixbar.tibia_lever_angle", self.tibia_lever_angle, PI)?;
        angle("sixbar.servo_zero", self.servo_zero, PI)?;
        let [lo, hi] = self.knee_range;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi && hi <= PI) {
            return Err(Error::InvalidValue {
                field: "sixbar.knee_range".to_string(),
                message: format!(
                    "must be [min, max] (rad) with 0 <= min < max <= π, got [{lo}, {hi}]"
                ),
            });
        }
        branch("sixbar.branch_loop1", self.branch_loop1)?;
        branch("sixbar.branch_loop2", self.branch_loop2)?;
        Ok(())
    }
}

/// What [`crate::sixbar::SixBar::new`] reads: the `[sixbar]` table and the lengths of the two
/// links the linkage rides on.
#[derive(Debug, Clone, PartialEq)]
pub struct SixBarGeometry {
    /// The `[sixbar]` table.
    pub sixbar: SixBarConfig,
    /// Femur length L2, hip to knee (m): `femur.length`.
    pub femur_length: f64,
    /// Tibia length L3, knee to foot (m): `tibia.length`.
    pub tibia_length: f64,
}

impl From<&super::RobotConfig> for SixBarGeometry {
    fn from(config: &super::RobotConfig) -> SixBarGeometry {
        SixBarGeometry {
            sixbar: config.sixbar.clone(),
            femur_length: config.femur.length,
            tibia_length: config.tibia.length,
        }
    }
}
