//! tsfc: Takagi–Sugeno fuzzy controller design by LMIs.
//!
//! A TOML plant spec becomes TS vertex models by sector nonlinearity, the design theorems
//! become semidefinite programs, and every answer is re-checked independently before a
//! design is called feasible. The math is in the repository's `docs/theory.md`, which the
//! code cites as "theory.md §N".
//!
//! # The facade
//!
//! The functions at the crate root ([`load_spec`], [`synthesize`], [`simulate`], [`sweep()`],
//! [`map()`], [`generate_code`], [`read_results`], [`verify_results`],
//! [`verify_results_against`] and the reports [`model_reports`],
//! [`rules_reports`], [`controllability_reports`]) are what the `tsfc` binary calls; they
//! take and return plain data.
//!
//! ```
//! # fn main() -> tsfc::Result<()> {
//! let spec = tsfc::load_spec(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/minimal_continuous.toml").as_ref())?;
//! let results = tsfc::synthesize(&spec, &[], &tsfc::ClarabelSolver::default())?;
//! let design = &results.designs[0];
//! assert_eq!(design.verdict, tsfc::results::Verdict::Feasible);
//! // One gain per rule, inputs × states, for u = −Σ h_i K_i x.
//! let k1 = design.rules[0].k.as_ref().expect("a verified design has gains");
//! assert_eq!((k1.len(), k1[0].len()), (1, 2));
//! // The same file `tsfc synth -o` writes, and C code from it.
//! let json = tsfc::to_json(&results)?;
//! assert!(json.contains("\"verdict\": \"feasible\""));
//! let options = tsfc::CodegenOptions {
//!     lang: tsfc::Lang::C,
//!     precision: tsfc::Precision::F64,
//!     feedforward: vec![],
//!     period: None,
//! };
//! let (generated, _rotors) = tsfc::generate_code(&results, &[], &options)?;
//! assert!(generated[0].files.iter().any(|f| f.name.ends_with(".c")));
//! # Ok(())
//! # }
//! ```
//!
//! # Layers
//!
//! [`limits`] (constants only) → [`expr`] → [`spec`] → [`model`] → [`lmi`] → [`certificate`] → [`theorems`] → [`verify`] →
//! [`results`] → [`synth`] → [`sim`], [`codegen`], [`mod@sweep`], [`mod@map`], [`provenance`] → [`api`]; no module
//! reaches upwards (`tests/architecture.rs` checks it).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

// The LAPACK shim must be referenced or the linker drops its symbols.
use tsfc_lapack as _;

pub mod api;
pub mod certificate;
pub mod codegen;
pub mod control_law;
pub mod error;
pub mod expr;
pub mod grid;
pub mod io;
pub mod json;
pub mod limits;
pub mod linalg;
pub mod lmi;
pub mod map;
pub mod model;
pub mod provenance;
pub mod region;
pub mod report;
pub mod results;
pub mod sim;
pub mod spec;
pub mod sweep;
pub mod synth;
pub mod theorems;
pub mod verify;

pub use api::*;
pub use error::{Result, TsfcError};
