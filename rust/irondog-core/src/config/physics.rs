//! The `[physics]` table: which engine steps the robot, and each engine's own settings.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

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
}

/// The physics engine and its settings (`[physics]`). The physics step is `task.physics_dt`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsConfig {
    /// The engine: `"tree"` or `"rapier"`. Default `"rapier"`.
    pub engine: EngineKind,
    /// The tree engine's settings.
    pub tree: TreePhysicsConfig,
}
