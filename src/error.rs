//! Typed library errors. The `tsfc` binary maps them to exit codes (README "Exit codes").
use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum TsfcError {
    /// An input file could not be read; `what` names its kind ("spec", "results file", ...).
    #[error("{}: cannot read the {what}: {source}", file.display())]
    Read {
        file: PathBuf,
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax or shape error (toml's message carries line and column).
    #[error("{}: {message}", file.display())]
    Toml { file: PathBuf, message: String },
    /// A semantic problem with the spec, located by its key path (and line:column when known).
    #[error("{}{}: {key}: {message}", file.display(), location.map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default())]
    Spec {
        file: PathBuf,
        key: String,
        location: Option<(usize, usize)>,
        message: String,
    },
    /// A results file (input to a later stage) is not what tsfc wrote.
    #[error("{}: {message}", file.display())]
    Results { file: PathBuf, message: String },
    /// Writing an output failed (nothing partial is left behind).
    #[error("{}: cannot write: {source}", file.display())]
    Write {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A request that names something the spec does not have (e.g. `--design foo`).
    #[error("{0}")]
    Usage(String),
    /// A negative engineering answer that stops the command (e.g. simulating a design that
    /// is not verified feasible): exit 1, like an infeasible synth.
    #[error("{0}")]
    Refused(String),
    /// A failure inside tsfc or a library it uses (a bug, or a numerical breakdown).
    #[error("internal error: {0}")]
    Internal(String),
}

pub type Result<T, E = TsfcError> = std::result::Result<T, E>;
