//! Plant models: sector-nonlinearity TS vertices, exactness and redundancy
//! checks (theory.md §1), integral augmentation (§3) and controllability.
#[allow(missing_docs)] // not yet documented item by item; the lint is allowed here until it is
pub mod controllability;
pub mod discretize;
#[allow(missing_docs)] // not yet documented item by item; the lint is allowed here until it is
pub mod sector;

pub use sector::{Compensation, Corner, CornerSide, PremiseBounds, TsModel, VertexModel};
