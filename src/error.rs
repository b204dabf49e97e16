//! The errors of the simulation library, as values the caller renders: the CLI prints
//! them, the Python bindings raise them. Each names the place to fix (the scenario key,
//! the file, the state and time) and what was wrong; none names a command-line flag.

use std::path::PathBuf;

use symdyn_runtime::{Method, SimError};

/// A bad value of one scenario key.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("key `{key}`: {message}")]
pub struct KeyError {
    /// The dotted key (`steer.angle_deg`, `params.k_s_f`).
    pub key: String,
    /// What is wrong and what it accepts.
    pub message: String,
}

impl KeyError {
    /// A bad `key`.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        KeyError {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// Why a scenario could not be loaded.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// Neither an embedded scenario nor a file.
    #[error(
        "unknown scenario `{name}`; embedded: {}, or give a .toml file{}",
        crate::scenario::names().join(", "),
        suggestion.as_ref().map(|c| format!(" (did you mean `{c}`?)")).unwrap_or_default()
    )]
    Unknown {
        /// The name given.
        name: String,
        /// The closest embedded name.
        suggestion: Option<String>,
    },
    /// The file could not be read.
    #[error("cannot read {path}: {message}")]
    Read {
        /// The path given.
        path: String,
        /// The system's reason.
        message: String,
    },
    /// Not TOML, or not the scenario schema (the message carries line and column).
    #[error("{origin}: {message}")]
    Syntax {
        /// The scenario's name or file.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// An override `key=value` could not be applied.
    #[error("--set {key}={value}: {message}")]
    Set {
        /// The key.
        key: String,
        /// The value.
        value: String,
        /// Why.
        message: String,
    },
    /// A value out of its range.
    #[error("{origin}: {error}")]
    Key {
        /// The scenario's name or file.
        origin: String,
        /// The key and what is wrong.
        error: KeyError,
    },
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The integrator stopped: the runtime's error names the state and time.
    #[error("scenario `{scenario}`: {method}: {source}")]
    Integration {
        /// The scenario.
        scenario: String,
        /// The method.
        method: Method,
        /// What the runtime reported.
        #[source]
        source: SimError,
    },
    /// More steps than the scenario allows.
    #[error(
        "scenario `{scenario}`: {method}: more than {max_steps} steps (key `max_steps`) by t = {t:.4} s"
    )]
    StepLimit {
        /// The scenario.
        scenario: String,
        /// The method.
        method: Method,
        /// The limit.
        max_steps: u64,
        /// Time reached.
        t: f64,
    },
    /// A name that the model does not have, or another bad argument of a model run.
    #[error("{0}")]
    Model(String),
    /// An output file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's reason.
        #[source]
        source: std::io::Error,
    },
}
