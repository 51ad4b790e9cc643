//! The Watt six-bar that drives the tibia from the hip-mounted tibia servo.

use serde::{Deserialize, Serialize};

use crate::error::Result;

/// The six-bar geometry (the `[sixbar]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SixBarConfig {}

impl SixBarConfig {
    /// Check every value.
    pub fn validate(&self) -> Result<()> {
        Ok(())
    }
}
