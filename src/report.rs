//! Reports on a spec's TS models that need no solver: the vertex models (`tsfc model`), which
//! premises each entry depends on (`tsfc rules`) and vertex controllability (`tsfc
//! check-controllability`). Owned, serializable data: the CLI renders it as text or JSON, and
//! a binding hands it to its own language.
use crate::error::{Result, TsfcError};
use crate::linalg::to_rows;
use crate::model::controllability::{self, VertexControllability};
use crate::model::sector::{self, EntryDependence, Exactness};
use crate::model::{PremiseBounds, TsModel};
use crate::results::{Rows, RuleResult, TimeKind};
use crate::spec::Spec;
use serde::Serialize;

/// The TS model of one subsystem as `tsfc model` reports it.
#[derive(Debug, Clone, Serialize)]
pub struct ModelReport {
    pub subsystem: String,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub premises: Vec<PremiseBounds>,
    pub exactness: Exactness,
    pub redundant_premises: Vec<String>,
    pub common_b: bool,
    pub time: TimeKind,
    pub period: Option<f64>,
    pub zoh_blend_error: Option<f64>,
    /// Γ_i per rule when G is matched (null without G or when unmatched).
    pub compensation_gammas: Option<Vec<Rows>>,
    pub compensation_residual: Option<f64>,
    /// The first rule at which G is not matched by B (designs are then refused).
    pub compensation_unmatched_rule: Option<usize>,
    pub rules: Vec<RuleResult>,
}

impl ModelReport {
    pub fn new(m: &TsModel) -> Self {
        let comp = m.compensation.as_ref();
        ModelReport {
            subsystem: m.subsystem.clone(),
            states: m.states.clone(),
            inputs: m.inputs.clone(),
            premises: m.premises.clone(),
            exactness: m.exactness.clone(),
            redundant_premises: m.redundant_premises.clone(),
            common_b: m.common_b(),
            time: TimeKind::of(&m.time),
            period: m.time.period(),
            zoh_blend_error: m.zoh_blend_error,
            compensation_gammas: comp
                .and_then(|c| c.gammas.as_ref())
                .map(|g| g.iter().map(|x| to_rows(x.as_ref())).collect()),
            compensation_residual: comp.map(|c| c.max_residual),
            compensation_unmatched_rule: comp.and_then(|c| c.unmatched_rule),
            rules: m.rules.iter().map(|r| RuleResult::from_vertex(r, None)).collect(),
        }
    }
}

/// Which premises the state-dependent entries of one subsystem use (`tsfc rules`).
#[derive(Debug, Clone, Serialize)]
pub struct RulesReport {
    pub subsystem: String,
    pub premises: Vec<String>,
    pub entries: Vec<EntryDependence>,
    pub redundant_premises: Vec<String>,
    pub rules: usize,
    pub rules_after_reduction: usize,
}

/// Rank and PBH test of every vertex of one subsystem (`tsfc check-controllability`).
#[derive(Debug, Clone, Serialize)]
pub struct ControllabilityReport {
    pub subsystem: String,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub all_controllable: bool,
    pub vertices: Vec<VertexControllability>,
}

/// The TS model of every subsystem, or of the one named.
pub fn models(spec: &Spec, subsystem: Option<&str>) -> Result<Vec<TsModel>> {
    let models = crate::synth::models(spec)?;
    let Some(name) = subsystem else {
        return Ok(models);
    };
    let known: Vec<String> = models.iter().map(|m| m.subsystem.clone()).collect();
    let picked: Vec<TsModel> = models.into_iter().filter(|m| m.subsystem == name).collect();
    if picked.is_empty() {
        return Err(TsfcError::Usage(format!(
            "unknown subsystem '{name}'; the spec defines: {}",
            known.join(", ")
        )));
    }
    Ok(picked)
}

/// `tsfc model`: the vertex models of every subsystem (or the one named).
pub fn model_reports(spec: &Spec, subsystem: Option<&str>) -> Result<Vec<ModelReport>> {
    Ok(models(spec, subsystem)?.iter().map(ModelReport::new).collect())
}

/// `tsfc rules`: entry dependences and redundant premises of every subsystem (or the one named).
pub fn rules_reports(spec: &Spec, subsystem: Option<&str>) -> Result<Vec<RulesReport>> {
    let mut reports = Vec::new();
    for sub in spec.subsystems.iter().filter(|s| subsystem.is_none_or(|n| n == s.name)) {
        let model = sector::build(sub, &spec.file)?;
        let used = sub.premises.len() - model.redundant_premises.len();
        reports.push(RulesReport {
            subsystem: sub.name.clone(),
            premises: sub.premises.iter().map(|p| p.name.clone()).collect(),
            entries: sector::entry_dependence(sub),
            redundant_premises: model.redundant_premises.clone(),
            rules: model.rules.len(),
            rules_after_reduction: if sub.vertices.is_some() {
                model.rules.len()
            } else {
                1 << used
            },
        });
    }
    if let Some(name) = subsystem
        && reports.is_empty()
    {
        return Err(TsfcError::Usage(format!("unknown subsystem '{name}'")));
    }
    Ok(reports)
}

/// `tsfc check-controllability`: every vertex of every subsystem (or the one named).
pub fn controllability_reports(spec: &Spec, subsystem: Option<&str>) -> Result<Vec<ControllabilityReport>> {
    models(spec, subsystem)?
        .iter()
        .map(|m| {
            let vertices = controllability::check_model(m)?;
            Ok(ControllabilityReport {
                subsystem: m.subsystem.clone(),
                states: m.states.clone(),
                inputs: m.inputs.clone(),
                all_controllable: vertices.iter().all(|v| v.controllable),
                vertices,
            })
        })
        .collect()
}
