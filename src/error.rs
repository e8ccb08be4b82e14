//! Typed library errors. The `tsfc` binary maps them to exit codes (README "Exit codes").
use std::path::PathBuf;
use thiserror::Error;

/// Every way a tsfc call can fail; each names the file, key or flag it is about. A negative
/// engineering answer (infeasible, not verified) is a verdict in the result, not an error,
/// except [`TsfcError::Refused`].
#[derive(Debug, Error)]
pub enum TsfcError {
    /// An input file could not be read; `what` names its kind ("spec", "results file", ...).
    #[error("{}: cannot read the {what}: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// Its kind.
        what: &'static str,
        /// Why it could not be read.
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax or shape error (toml's message carries line and column).
    #[error("{}: {message}", file.display())]
    Toml {
        /// The spec file.
        file: PathBuf,
        /// toml's message.
        message: String,
    },
    /// A semantic problem with the spec, located by its key path (and line:column when known).
    #[error("{}{}: {key}: {message}", file.display(), location.map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default())]
    Spec {
        /// The spec file.
        file: PathBuf,
        /// The key path (`subsystems.attitude.A (row 2, column 4)`).
        key: String,
        /// `(line, column)` in the file, when known.
        location: Option<(usize, usize)>,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A results file (input to a later stage) is not what tsfc wrote.
    #[error("{}: {message}", file.display())]
    Results {
        /// The file.
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Writing an output failed (nothing partial is left behind).
    #[error("{}: cannot write: {source}", file.display())]
    Write {
        /// The output file or folder.
        file: PathBuf,
        /// Why it could not be written.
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
    /// The ODE integrator could not cross an interval (its step collapsed, Newton failed):
    /// a numerical failure, not a verdict on the loop (exit 3).
    #[error(
        "the {method} integrator failed at t = {time:.6} s: {message} (try a looser rtol, or integrator = \"esdirk34\" for a stiff loop)"
    )]
    Integration {
        /// The method.
        method: String,
        /// Start of the interval it could not cross (s).
        time: f64,
        /// The integrator's message.
        message: String,
    },
    /// A failure inside tsfc or a library it uses (a bug, or a numerical breakdown).
    #[error("internal error: {0}")]
    Internal(String),
}

/// The result of every fallible tsfc call.
pub type Result<T, E = TsfcError> = std::result::Result<T, E>;
