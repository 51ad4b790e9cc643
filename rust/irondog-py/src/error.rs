//! The binding's error type and its single conversion to a Python exception.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use thiserror::Error as ThisError;

/// Everything a binding call can fail with.
#[derive(Debug, ThisError)]
pub enum Error {
    /// An error of the core crate.
    #[error(transparent)]
    Core(#[from] irondog_core::Error),
    /// An error of the simulation crate.
    #[error(transparent)]
    Sim(#[from] irondog_sim::Error),
    /// An argument that does not fit: name, expected, got.
    #[error("{arg}: expected {expected}, got {got}")]
    Argument {
        /// The argument's name.
        arg: String,
        /// What was expected.
        expected: String,
        /// What was given.
        got: String,
    },
    /// A setting that the machine or the config cannot honour: name, expected, got (raised as
    /// `ConfigError`).
    #[error("{arg}: expected {expected}, got {got}")]
    Config {
        /// The setting's name.
        arg: String,
        /// What was expected.
        expected: String,
        /// What was given.
        got: String,
    },
    /// One element of a vectorized call failed.
    #[error("{arg}[{index}]: {source}")]
    Element {
        /// The argument's name.
        arg: &'static str,
        /// The row that failed.
        index: usize,
        /// Why.
        source: irondog_core::Error,
    },
    /// A Python error raised while converting arguments.
    #[error(transparent)]
    Python(#[from] PyErr),
}

/// The result type of binding calls.
pub type Result<T> = std::result::Result<T, Error>;

/// The Python class (from `irondog.errors`) for a core error.
fn class_name(e: &irondog_core::Error) -> &'static str {
    use irondog_core::Error as E;
    match e {
        E::ConfigParse { .. } | E::UnknownKey { .. } | E::InvalidValue { .. } => "ConfigError",
        E::Unreachable { .. } | E::SixBarRange { .. } => "UnreachableError",
        E::InvalidArgument { .. } => "ArgumentError",
    }
}

fn raise(class: &str, message: String) -> PyErr {
    Python::attach(|py| {
        match py.import("irondog.errors").and_then(|m| m.getattr(class)) {
            Ok(cls) => PyErr::from_value(match cls.call1((message.clone(),)) {
                Ok(obj) => obj,
                Err(e) => return e,
            }),
            // `irondog._native` imported without its package: fall back to the builtin bases.
            Err(_) if class == "IronDogError" => PyRuntimeError::new_err(message),
            Err(_) => PyValueError::new_err(message),
        }
    })
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        match e {
            Error::Python(err) => err,
            Error::Core(ref core) => raise(class_name(core), e.to_string()),
            Error::Element { ref source, .. } => raise(class_name(source), e.to_string()),
            Error::Argument { .. } => raise("ArgumentError", e.to_string()),
            Error::Config { .. } => raise("ConfigError", e.to_string()),
            Error::Sim(irondog_sim::Error::Core(ref core)) => {
                raise(class_name(core), e.to_string())
            }
            Error::Sim(irondog_sim::Error::InvalidParameter { .. }) => {
                raise("ArgumentError", e.to_string())
            }
            Error::Sim(
                irondog_sim::Error::Unstable { .. } | irondog_sim::Error::StepFailed { .. },
            ) => raise("IronDogError", e.to_string()),
        }
    }
}
