//! The 14-point Bezier swing, the stance phase, gait schedules and command mapping.

use serde::{Deserialize, Serialize};

use crate::error::Result;

/// The gait settings (the `[gait]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitConfig {}

impl GaitConfig {
    /// Check every value.
    pub fn validate(&self) -> Result<()> {
        Ok(())
    }
}
