//! Leg and joint names and their order: the single definition exported to Python.

use std::fmt;

/// The legs, in the paper's names and in the canonical order.
pub const LEG_NAMES: [&str; 4] = ["FR", "FL", "BR", "BL"];

/// The 12 joints in the canonical order: leg by leg (`LEG_NAMES`), coxa, femur, tibia.
pub const JOINT_NAMES: [&str; 12] = [
    "FR_coxa", "FR_femur", "FR_tibia", "FL_coxa", "FL_femur", "FL_tibia", "BR_coxa", "BR_femur",
    "BR_tibia", "BL_coxa", "BL_femur", "BL_tibia",
];

/// The per-leg joint names, in order.
pub const LEG_JOINT_NAMES: [&str; 3] = ["coxa", "femur", "tibia"];

/// One of the four legs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Leg {
    /// Front right.
    FR = 0,
    /// Front left.
    FL = 1,
    /// Back (rear) right.
    BR = 2,
    /// Back (rear) left.
    BL = 3,
}

impl Leg {
    /// All legs in the canonical order.
    pub const ALL: [Leg; 4] = [Leg::FR, Leg::FL, Leg::BR, Leg::BL];

    /// The leg's index in the canonical order.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The leg's name.
    pub fn name(self) -> &'static str {
        LEG_NAMES[self.index()]
    }

    /// `+1` for left legs, `-1` for right legs (the sign of the hip's y).
    pub fn side(self) -> f64 {
        match self {
            Leg::FL | Leg::BL => 1.0,
            Leg::FR | Leg::BR => -1.0,
        }
    }

    /// `+1` for front legs, `-1` for back legs (the sign of the hip's x).
    pub fn front(self) -> f64 {
        match self {
            Leg::FR | Leg::FL => 1.0,
            Leg::BR | Leg::BL => -1.0,
        }
    }

    /// The leg with this name, if any.
    pub fn from_name(name: &str) -> Option<Leg> {
        LEG_NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| Leg::ALL[i])
    }

    /// The leg at this canonical index, if any.
    pub fn from_index(i: usize) -> Option<Leg> {
        Leg::ALL.get(i).copied()
    }
}

impl fmt::Display for Leg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
