//! JSON conventions shared by every file tsfc writes.
use crate::error::{Result, TsfcError};

/// `f64` fields that are NaN when there is nothing to report (no solver objective, no
/// certificate): JSON has no NaN, so they are written as `null` and read back as NaN.
pub mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    /// NaN as `null`, any other value as a number.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_nan() {
            s.serialize_none()
        } else {
            s.serialize_f64(*v)
        }
    }

    /// `null` as NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// Pretty JSON with a final newline, as every tsfc output file is written.
pub fn to_json<T: serde::Serialize>(value: &T) -> Result<String> {
    serde_json::to_string_pretty(value)
        .map(|s| s + "\n")
        .map_err(|e| TsfcError::Internal(format!("JSON encoding failed: {e}")))
}
