//! The TOML shape of a spec, exactly as written (serde, `deny_unknown_fields`), with spans so
//! that validation errors can point at a line and column. `spec::load` turns it into the
//! typed, validated [`super::Spec`].
use indexmap::IndexMap;
use serde::Deserialize;
use serde::de::{self, Visitor};
use toml::Spanned;

/// A number or an expression string (`"(Iyy - Izz)/Ixx"`).
#[derive(Debug, Clone)]
pub enum RawValue {
    Num(f64),
    Text(String),
}

impl<'de> Deserialize<'de> for RawValue {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = RawValue;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or an expression string")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawValue, E> {
                Ok(RawValue::Num(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawValue, E> {
                Ok(RawValue::Num(v as f64))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawValue, E> {
                Ok(RawValue::Num(v))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawValue, E> {
                Ok(RawValue::Text(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

pub type SValue = Spanned<RawValue>;
pub type SMatrix = Spanned<Vec<Vec<SValue>>>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSpec {
    pub spec: Option<RawMeta>,
    #[serde(default)]
    pub parameters: IndexMap<String, SValue>,
    pub signals: RawSignals,
    pub subsystems: IndexMap<String, RawSubsystem>,
    #[serde(default)]
    pub designs: IndexMap<String, RawDesign>,
    #[serde(default)]
    pub plants: IndexMap<String, super::scenario::RawPlant>,
    #[serde(default)]
    pub actuators: IndexMap<String, super::scenario::RawRotors>,
    #[serde(default)]
    pub scenarios: IndexMap<String, super::scenario::RawScenario>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMeta {
    pub name: Option<String>,
    pub description: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSignals {
    pub states: Vec<Spanned<String>>,
    #[serde(default)]
    pub inputs: Vec<Spanned<String>>,
    #[serde(default)]
    pub external: Vec<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSubsystem {
    pub time: Option<Spanned<String>>,
    pub period: Option<SValue>,
    pub discretization: Option<Spanned<String>>,
    pub states: Vec<Spanned<String>>,
    pub inputs: Vec<Spanned<String>>,
    #[serde(default)]
    pub external: Vec<Spanned<String>>,
    #[serde(default)]
    pub premises: Vec<RawPremise>,
    #[serde(rename = "A")]
    pub a: Option<SMatrix>,
    #[serde(rename = "B")]
    pub b: Option<SMatrix>,
    /// Explicit vertex models (instead of A, B with premises), e.g. benchmark examples.
    pub vertices: Option<Spanned<Vec<RawVertex>>>,
    #[serde(rename = "G")]
    pub g: Option<SMatrix>,
    pub c: Option<Spanned<Vec<SValue>>>,
    pub integral: Option<RawIntegral>,
    pub actuator: Option<RawActuator>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawVertex {
    #[serde(rename = "A")]
    pub a: SMatrix,
    #[serde(rename = "B")]
    pub b: SMatrix,
}

/// First-order actuator on every input of the subsystem: `u_act' = (gain u − u_act) / lag`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawActuator {
    pub lag: SValue,
    pub gain: Option<SValue>,
    /// Augment the design model with the actuator outputs (theory.md §11).
    pub in_design: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPremise {
    pub name: Spanned<String>,
    pub expr: Option<Spanned<String>>,
    pub bounds: Spanned<Vec<SValue>>,
    /// A state box whose image keeps the premise inside its bounds (proved on load).
    #[serde(rename = "box")]
    pub state_box: Option<Spanned<IndexMap<String, Vec<SValue>>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawIntegral {
    pub outputs: Vec<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDesign {
    pub subsystem: Spanned<String>,
    pub theorem: Spanned<String>,
    pub center: Option<SValue>,
    pub radius: Option<SValue>,
    pub lambda: Option<SValue>,
    pub alpha: Option<SValue>,
    pub decay_search: Option<Spanned<bool>>,
    pub common_q: Option<Spanned<bool>>,
    pub relaxation: Option<Spanned<String>>,
    pub x0: Option<Spanned<Vec<SValue>>>,
    #[serde(rename = "Q")]
    pub q: Option<Spanned<toml::Value>>,
    #[serde(rename = "R")]
    pub r: Option<Spanned<toml::Value>>,
    pub input_bounds: Option<Spanned<Vec<Vec<SValue>>>>,
    pub feedforward: Option<Spanned<Vec<SValue>>>,
    pub output_bounds: Option<Spanned<IndexMap<String, SValue>>>,
    #[serde(rename = "box")]
    pub in_box: Option<Spanned<bool>>,
    pub steps: Option<Spanned<IndexMap<String, SValue>>>,
    pub maximize_step: Option<Spanned<String>>,
}

impl RawDesign {
    /// The theorem settings present in the file, with their spans.
    pub fn present(&self) -> Vec<(&'static str, std::ops::Range<usize>)> {
        let mut v = Vec::new();
        macro_rules! check {
            ($($f:ident => $name:literal),*) => {$(
                if let Some(x) = &self.$f { v.push(($name, x.span())); }
            )*};
        }
        check!(center => "center", radius => "radius", lambda => "lambda", alpha => "alpha",
            decay_search => "decay_search", common_q => "common_q", relaxation => "relaxation",
            x0 => "x0", q => "Q", r => "R", input_bounds => "input_bounds",
            feedforward => "feedforward", output_bounds => "output_bounds", in_box => "box",
            steps => "steps", maximize_step => "maximize_step");
        v
    }
}
