//! Plant models: sector-nonlinearity TS vertices, exactness and redundancy
//! checks (theory.md §1), integral augmentation (§3), the actuator in the design model (§11)
//! and controllability.
pub mod actuator;
pub mod controllability;
pub mod discretize;
pub mod sector;

pub use sector::{Compensation, Corner, CornerSide, PremiseBounds, TsModel, VertexModel};
