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
}
