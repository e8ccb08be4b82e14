//! tsfc: Takagi–Sugeno fuzzy controller design by LMIs.
//!
//! Pipeline: [`spec`] (TOML → typed, validated spec) → [`model`] (sector-nonlinearity vertex
//! models, exactness, controllability) → [`theorems`] (each LMI condition builds an
//! [`lmi::LmiProblem`]) → [`lmi::clarabel`] (the solver adapter) → [`verify`] (independent
//! re-check with faer) → [`results`] (JSON). [`synth`] ties the stages together.
#![forbid(unsafe_code)]

// The LAPACK shim must be referenced or the linker drops its symbols.
use tsfc_lapack as _;

pub mod certificate;
pub mod cli;
pub mod codegen;
pub mod control_law;
pub mod error;
pub mod expr;
pub mod grid;
pub mod io;
pub mod linalg;
pub mod lmi;
pub mod map;
pub mod model;
pub mod results;
pub mod sim;
pub mod spec;
pub mod sweep;
pub mod synth;
pub mod theorems;
pub mod verify;

pub use error::{Result, TsfcError};
