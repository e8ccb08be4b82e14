//! The `tsfc` binary: arguments (clap), rendering and exit codes over the library facade.
#![forbid(unsafe_code)]

mod args;
mod commands;
mod render;

use clap::Parser;
use std::process::ExitCode;
use tsfc::TsfcError;

// Keep the LAPACK shim's symbols in the final link (Clarabel's SDP cones call them).
use tsfc_lapack as _;

/// Exit codes (README "Exit codes" and `tsfc --help`).
pub mod exit {
    /// Everything requested is feasible / verified / controllable.
    pub const OK: u8 = 0;
    /// A negative engineering answer: a design infeasible or not verified, a vertex uncontrollable.
    pub const NEGATIVE: u8 = 1;
    /// Bad input (spec, arguments) or an internal failure.
    pub const BAD_INPUT: u8 = 2;
    /// The ODE integrator failed (a numerical failure, not a verdict on the loop).
    pub const INTEGRATOR: u8 = 3;
}

/// Runs the CLI; never panics outward (a panic is reported as an internal error, exit 2).
fn main() -> ExitCode {
    let cli = args::Cli::parse();
    // A panic is a tsfc bug: report it in one line (with its location) instead of Rust's
    // default message, and exit 2 like any other internal failure.
    std::panic::set_hook(Box::new(|info| {
        let loc = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        eprintln!("error: internal failure{loc}: {msg}");
    }));
    match std::panic::catch_unwind(|| commands::run(cli)) {
        Ok(Ok(code)) => ExitCode::from(code),
        Ok(Err(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(match e {
                TsfcError::Refused(_) => exit::NEGATIVE,
                TsfcError::Integration { .. } => exit::INTEGRATOR,
                _ => exit::BAD_INPUT,
            })
        }
        Err(_) => {
            eprintln!("this is a bug in tsfc; please report it together with the spec");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}
