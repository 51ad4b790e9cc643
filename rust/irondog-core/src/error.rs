//! The one error type of `irondog-core`.

use thiserror::Error as ThisError;

/// A result whose error is [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// Everything that can go wrong in `irondog-core`.
#[derive(Debug, Clone, PartialEq, ThisError)]
pub enum Error {
    /// A config file or override could not be parsed (TOML syntax, wrong type, unknown key).
    #[error("config: {message}")]
    ConfigParse {
        /// What the parser said, including the offending key where it knows it.
        message: String,
    },
    /// A config key that does not exist, with the closest valid names.
    #[error("config: unknown key `{key}`; closest valid keys: {}", suggestions.join(", "))]
    UnknownKey {
        /// The dotted key as given.
        key: String,
        /// Valid dotted keys closest to it, best first.
        suggestions: Vec<String>,
    },
    /// A config value that parses but is not allowed.
    #[error("config: `{field}` {message}")]
    InvalidValue {
        /// The dotted name of the field.
        field: String,
        /// What is wrong, with the value given.
        message: String,
    },
    /// A foot target that the leg cannot reach.
    #[error(
        "unreachable: {leg} foot target ({:.4}, {:.4}, {:.4}) m: {reason}",
        target[0], target[1], target[2]
    )]
    Unreachable {
        /// The leg name (`FR`, `FL`, `BR`, `BL`).
        leg: String,
        /// The target, in the trunk frame (m).
        target: [f64; 3],
        /// Why, with the reach that was exceeded.
        reason: String,
    },
    /// A six-bar configuration outside its working range.
    #[error("six-bar: {message}")]
    SixBarRange {
        /// What is out of range, with the value and the range.
        message: String,
    },
    /// A function argument of the wrong shape or value.
    #[error("{arg}: expected {expected}, got {got}")]
    InvalidArgument {
        /// The argument's name.
        arg: String,
        /// What was expected.
        expected: String,
        /// What was given.
        got: String,
    },
}

/// `Ok` if `v` is finite and `ok`; else an [`Error::InvalidValue`] on `field` saying that it
/// must be `what`, with the value given.
pub(crate) fn check_value(field: &str, v: f64, ok: bool, what: &str) -> Result<()> {
    if v.is_finite() && ok {
        Ok(())
    } else {
        Err(Error::InvalidValue {
            field: field.to_string(),
            message: format!("must be {what}, got {v}"),
        })
    }
}

/// `Ok` if `v` is a finite number > 0 (see [`check_value`]).
pub(crate) fn check_positive(field: &str, v: f64) -> Result<()> {
    check_value(field, v, v > 0.0, "a finite number > 0")
}
