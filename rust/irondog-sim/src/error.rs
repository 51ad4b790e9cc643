//! The one error type of `irondog-sim`.

use thiserror::Error as ThisError;

/// A result whose error is [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// Everything that can go wrong in `irondog-sim`.
#[derive(Debug, Clone, PartialEq, ThisError)]
pub enum Error {
    /// An error of the robot model, kinematics or six-bar.
    #[error(transparent)]
    Core(#[from] irondog_core::Error),
    /// A simulation parameter that is not allowed.
    #[error("invalid parameter `{name}`: {message}")]
    InvalidParameter {
        /// The parameter's name.
        name: String,
        /// What is wrong, with the value given.
        message: String,
    },
    /// The simulated state left the physically meaningful region (NaN, an exploded or
    /// disassembled linkage).
    #[error("the simulation became unstable: {message}")]
    Unstable {
        /// What was found.
        message: String,
    },
    /// A control step failed for a reason other than a blow-up of the physics: a defect, never
    /// reported as `sim_unstable`. The env must be reset before it steps again.
    #[error(
        "{}control step {step} failed (not a physics blow-up): {source}",
        env.map(|i| format!("env {i}: ")).unwrap_or_default()
    )]
    StepFailed {
        /// The env's index in its batch (`None` for a lone [`crate::Env`]).
        env: Option<usize>,
        /// The control step that failed (0 is the first after the reset).
        step: u32,
        /// The error.
        source: Box<Error>,
    },
}
