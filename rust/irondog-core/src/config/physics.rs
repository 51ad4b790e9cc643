//! The `[physics]` table: which engine steps the robot, and each engine's own settings.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, check_value};

/// The physics engine behind the envs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EngineKind {
    /// irondog's own reduced-coordinate engine for this robot (`irondog_sim::tree`).
    Tree,
    /// rapier3d's multibody: the reference engine, and the one for general scenes.
    Rapier,
}

impl EngineKind {
    /// The valid names, as [`EngineKind::from_name`] accepts them.
    pub const NAMES: [&'static str; 2] = ["tree", "rapier"];

    /// The engine of a name (`"tree"` or `"rapier"`); a config error otherwise.
    pub fn from_name(name: &str) -> Result<EngineKind> {
        match name {
            "tree" => Ok(EngineKind::Tree),
            "rapier" => Ok(EngineKind::Rapier),
            _ => Err(Error::InvalidValue {
                field: "physics.engine".to_string(),
                message: format!("expected one of {:?}, got {name:?}", Self::NAMES),
            }),
        }
    }

    /// The engine's name.
    pub fn name(self) -> &'static str {
        match self {
            EngineKind::Tree => "tree",
            EngineKind::Rapier => "rapier",
        }
    }
}

impl fmt::Display for EngineKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The tree engine's own settings (`[physics.tree]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreePhysicsConfig {
    /// Integrate each servo's PD implicitly while it is not saturated (its terms enter the mass
    /// matrix, as MuJoCo's `implicitfast`); `false` applies the explicit law. Default true.
    pub implicit_pd: bool,
    /// The normal stiffness of every contact with the ground, feet and link corners (N/m): an
    /// implicit spring–damper in the contact solve, as MuJoCo's soft contacts; `inf` makes the
    /// contacts rigid. Default 10000 (the shipped config says why).
    pub contact_stiffness: f64,
    /// The damping ratio of that spring on each contact's effective mass 1/(J·M⁻¹·Jᵀ)ₙₙ;
    /// default 1 (critical).
    pub contact_damping_ratio: f64,
}

impl TreePhysicsConfig {
    /// An error naming the first field out of its range.
    pub fn validate(&self) -> Result<()> {
        let k = self.contact_stiffness;
        if k.is_nan() || k <= 0.0 {
            return Err(Error::InvalidValue {
                field: "physics.tree.contact_stiffness".to_string(),
                message: format!("must be a number > 0 (N/m) or inf (rigid), got {k}"),
            });
        }
        check_value(
            "physics.tree.contact_damping_ratio",
            self.contact_damping_ratio,
            self.contact_damping_ratio >= 0.0,
            "a finite number >= 0",
        )
    }
}

/// The physics engine and its settings (`[physics]`). The physics step is `task.physics_dt`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsConfig {
    /// The engine: `"tree"` or `"rapier"`. Default `"tree"` (`"rapier"` before 2026-12-17).
    pub engine: EngineKind,
    /// The tree engine's settings.
    pub tree: TreePhysicsConfig,
}
