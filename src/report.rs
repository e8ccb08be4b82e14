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
    /// The subsystem's name.
    pub subsystem: String,
    /// Design-model state names.
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Premises and their boxes.
    pub premises: Vec<PremiseBounds>,
    /// The exactness check against the state-dependent model.
    pub exactness: Exactness,
    /// Premises the vertex matrices do not depend on.
    pub redundant_premises: Vec<String>,
    /// Whether every rule has the same B.
    pub common_b: bool,
    /// Continuous or discrete time.
    pub time: TimeKind,
    /// The sampling period (s) in discrete time.
    pub period: Option<f64>,
    /// ZOH only: the blend of ZOH vertices against the ZOH of the blended model.
    pub zoh_blend_error: Option<f64>,
    /// Γ_i per rule when G is matched (null without G or when unmatched).
    pub compensation_gammas: Option<Vec<Rows>>,
    /// Largest relative residual of `B_i Γ_i = −G_i`.
    pub compensation_residual: Option<f64>,
    /// The first rule at which G is not matched by B (designs are then refused).
    pub compensation_unmatched_rule: Option<usize>,
    /// Every rule with its corner and vertex matrices.
    pub rules: Vec<RuleResult>,
}

impl ModelReport {
    /// The report of one TS model.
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
    /// The subsystem's name.
    pub subsystem: String,
    /// Its premises, in spec order.
    pub premises: Vec<String>,
    /// Each state-dependent entry and the premises it uses.
    pub entries: Vec<EntryDependence>,
    /// Premises no entry depends on.
    pub redundant_premises: Vec<String>,
    /// Rules of the model as written.
    pub rules: usize,
    /// Rules once the redundant premises are dropped.
    pub rules_after_reduction: usize,
}

/// Rank and PBH test of every vertex of one subsystem (`tsfc check-controllability`).
#[derive(Debug, Clone, Serialize)]
pub struct ControllabilityReport {
    /// The subsystem's name.
    pub subsystem: String,
    /// Design-model state names.
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Whether every vertex passed both tests.
    pub all_controllable: bool,
    /// Each vertex's rank and PBH results.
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
