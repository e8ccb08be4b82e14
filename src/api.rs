//! The library facade: one function per thing a user does, each taking and returning plain
//! data. The `tsfc` binary is a thin layer over these (argument parsing, rendering, exit
//! codes), and a language binding can be too. Everything deeper stays reachable through the
//! modules, but these calls are the ones kept stable.
use crate::error::{Result, TsfcError};
use crate::lmi::SdpSolver;
use crate::map::{MapConfig, MapResult};
use crate::results::{ResultsFile, SCHEMA_VERSION};
use crate::sim::SimReport;
use crate::spec::Spec;
use crate::sweep::{SweepConfig, SweepResult};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use std::path::Path;

pub use crate::codegen::{CodegenOptions, Generated, GeneratedFile, Lang, Precision};
pub use crate::json::to_json;
pub use crate::lmi::auto::AutoSolver;
pub use crate::lmi::clarabel::ClarabelSolver;
pub use crate::model::PremiseBounds;
pub use crate::model::sector::memberships;
pub use crate::report::{
    ControllabilityReport, ModelReport, RulesReport, controllability_reports, model_reports, rules_reports,
};
pub use crate::sim::validate::{ValidateOptions, validate};
pub use crate::spec::{load as load_spec, parse as parse_spec};
pub use crate::synth::{CrossLoops, SynthOptions};

/// Synthesizes the named designs (all when `designs` is empty) and verifies each answer
/// independently of the solver; infeasible and unverified designs are verdicts in the result,
/// not errors.
pub fn synthesize(spec: &Spec, designs: &[String], solver: &dyn SdpSolver) -> Result<ResultsFile> {
    crate::synth::run(spec, designs, solver)
}

/// [`synthesize`] with a raised rule cap or the full cross-loop record.
pub fn synthesize_with(
    spec: &Spec,
    designs: &[String],
    solver: &dyn SdpSolver,
    options: &SynthOptions,
) -> Result<ResultsFile> {
    crate::synth::run_with(spec, designs, solver, options)
}

/// Every SDP the solver was given for one design, in order (a decay search solves several).
#[derive(Debug, Clone, serde::Serialize)]
pub struct DesignSdps {
    /// The design.
    pub design: String,
    /// The spec file.
    pub spec: String,
    /// The problems and tsfc's solves of them.
    pub solves: Vec<crate::lmi::export::SdpExport>,
}

/// The SDPs of the named designs (all when empty), each design synthesized on its own with a
/// solver that records what it is given: the input of the peer benchmark (`benches/peer/`).
pub fn design_sdps(
    spec: &Spec,
    designs: &[String],
    solver: &dyn SdpSolver,
    options: &SynthOptions,
) -> Result<Vec<DesignSdps>> {
    let names: Vec<String> = crate::synth::select(spec, designs)?
        .iter()
        .map(|d| d.name.clone())
        .collect();
    let recording = crate::lmi::export::Recording::new(solver);
    names
        .into_iter()
        .map(|design| {
            crate::synth::run_with(spec, std::slice::from_ref(&design), &recording, options)?;
            Ok(DesignSdps {
                design,
                spec: spec.file.display().to_string(),
                solves: recording.take(),
            })
        })
        .collect()
}

/// Simulates a scenario (the only one when `scenario` is `None`) with the runs named in
/// `runs` (all when empty); `solver` designs the gains the runs use.
pub fn simulate(
    spec: &Spec,
    scenario: Option<&str>,
    options: &SimulateOptions,
    solver: &dyn SdpSolver,
) -> Result<SimReport> {
    let mut scenario = crate::sim::find_scenario(spec, scenario)?.clone();
    for l in &options.runs {
        if !scenario.runs.iter().any(|r| &r.label == l) {
            let known: Vec<&str> = scenario.runs.iter().map(|r| r.label.as_str()).collect();
            return Err(TsfcError::Usage(format!(
                "scenario '{}' has no run '{l}' (runs: {})",
                scenario.name,
                known.join(", ")
            )));
        }
    }
    if !options.runs.is_empty() {
        scenario.runs.retain(|r| options.runs.contains(&r.label));
    }
    options.apply(&mut scenario.integration)?;
    check_work(spec, &scenario, options)?;
    crate::sim::simulate(spec, &scenario, solver)
}

/// Refuses a scenario whose recorded rows or integration intervals exceed the caps before
/// anything runs (docs/spec.md "Limits"), naming the key, the estimate and the flag.
fn check_work(spec: &Spec, sc: &crate::spec::Scenario, options: &SimulateOptions) -> Result<()> {
    let key = format!("scenarios.{}", sc.name);
    let max_rows = options.max_rows.unwrap_or(crate::limits::MAX_ROWS);
    let max_steps = options.max_steps.unwrap_or(crate::limits::MAX_STEPS);
    let rows = sc.duration / sc.output_step;
    if rows > max_rows {
        return Err(TsfcError::Usage(format!(
            "{key}.output_step: {} s / {} s = {rows:.3e} recorded rows per run, beyond the cap of {max_rows:e}; raise it with --max-rows",
            sc.duration, sc.output_step
        )));
    }
    // Every sample of a discrete controller starts an interval of at least one step.
    let shortest_period = sc
        .runs
        .iter()
        .flat_map(|r| r.designs.iter())
        .filter_map(|&d| match spec.subsystems[spec.designs[d].subsystem].time {
            crate::spec::TimeDomain::Discrete { period, .. } => Some(period),
            crate::spec::TimeDomain::Continuous => None,
        })
        .chain(sc.runs.iter().flat_map(|r| r.periods.iter().map(|p| p.1)))
        .fold(f64::INFINITY, f64::min);
    let (what, step) = if sc.integration.method == crate::spec::IntegratorChoice::Rk4 {
        ("step", sc.step.min(shortest_period))
    } else {
        ("output_step", sc.output_step.min(shortest_period))
    };
    let steps = sc.duration / step;
    if steps > max_steps {
        return Err(TsfcError::Usage(format!(
            "{key}.{what}: {} s at steps of at most {step} s is at least {steps:.3e} integration steps per run, beyond the cap of {max_steps:e}; raise it with --max-steps",
            sc.duration
        )));
    }
    Ok(())
}

/// What a caller may choose for a simulation besides the spec's scenario.
#[derive(Debug, Clone, Default)]
pub struct SimulateOptions {
    /// Only these runs (by label); empty: all.
    pub runs: Vec<String>,
    /// Another integrator than the scenario's.
    pub integrator: Option<crate::spec::IntegratorChoice>,
    /// Another relative tolerance.
    pub rtol: Option<f64>,
    /// Another absolute tolerance.
    pub atol: Option<f64>,
    /// Cap on recorded rows per run (default [`crate::limits::MAX_ROWS`]).
    pub max_rows: Option<f64>,
    /// Cap on integration steps per run (default [`crate::limits::MAX_STEPS`]).
    pub max_steps: Option<f64>,
}

impl SimulateOptions {
    fn apply(&self, integration: &mut crate::spec::Integration) -> Result<()> {
        if let Some(m) = self.integrator {
            integration.method = m;
        }
        for (flag, value, target) in [
            ("--rtol", self.rtol, &mut integration.rtol),
            ("--atol", self.atol, &mut integration.atol),
        ] {
            if let Some(v) = value {
                if !(crate::spec::MIN_TOLERANCE..=crate::spec::MAX_TOLERANCE).contains(&v) {
                    return Err(TsfcError::Usage(format!(
                        "{flag}: expected a tolerance in [{:e}, {:e}], got {v:e}",
                        crate::spec::MIN_TOLERANCE,
                        crate::spec::MAX_TOLERANCE
                    )));
                }
                *target = v;
            }
        }
        Ok(())
    }
}

/// What a sampling-time sweep is asked to do, before it is checked against the spec.
#[derive(Debug, Clone)]
pub struct SweepRequest {
    /// The design (a discrete one).
    pub design: String,
    /// Design periods T_d (s).
    pub design_periods: Vec<f64>,
    /// Actual periods T_a (s); `None`: the subsystem's own period.
    pub actual_periods: Option<Vec<f64>>,
    /// How the true plant is sampled at T_a.
    pub evaluation: crate::spec::Discretization,
    /// Put the subsystem's declared actuator lag in the loop.
    pub actuator: bool,
    /// Also simulate this scenario at every point.
    pub simulate: Option<String>,
}

/// The sweep configuration of a request: the design must exist and be discrete, and
/// `actuator` needs the subsystem's declared lag; every error names the flag it is about.
pub fn sweep_config(spec: &Spec, request: &SweepRequest) -> Result<SweepConfig> {
    let design = crate::synth::select(spec, std::slice::from_ref(&request.design))?[0];
    let sub = &spec.subsystems[design.subsystem];
    let actual_periods = match &request.actual_periods {
        Some(p) => p.clone(),
        None => vec![sub.time.period().ok_or_else(|| {
            TsfcError::Usage(format!(
                "design '{}' is continuous-time; sweep-ts judges discrete designs",
                request.design
            ))
        })?],
    };
    let actuator = match request.actuator {
        false => None,
        true => {
            let act = sub.actuator.ok_or_else(|| {
                TsfcError::Usage(format!(
                    "--actuator: subsystems.{} declares no actuator (add actuator = {{ lag = ..., gain = ... }})",
                    sub.name
                ))
            })?;
            Some(crate::sweep::ActuatorInfo {
                lag: act.lag,
                gain: act.gain,
            })
        }
    };
    Ok(SweepConfig {
        design: request.design.clone(),
        design_periods: request.design_periods.clone(),
        actual_periods,
        evaluation: request.evaluation,
        actuator,
        simulate: request.simulate.clone(),
    })
}

/// The sampling-time sweep of one discrete design (`shard = (k, N)`: slice k of N only),
/// in parallel on the current rayon pool; `tick` is called once per finished point.
pub fn sweep(
    spec: &Spec,
    config: &SweepConfig,
    shard: Option<(usize, usize)>,
    solver: &dyn SdpSolver,
    tick: &(dyn Fn() + Sync),
) -> Result<SweepResult> {
    crate::sweep::run(spec, config, shard, solver, tick)
}

/// The feasibility map of designs over one or two spec parameters; `path` and `src` are the
/// spec file and its text (each grid point re-parses it with the parameters overridden).
pub fn map(
    path: &Path,
    src: &str,
    config: &MapConfig,
    shard: Option<(usize, usize)>,
    solver: &dyn SdpSolver,
    tick: &(dyn Fn() + Sync),
) -> Result<MapResult> {
    crate::map::run(path, src, config, shard, solver, tick)
}

/// Embeddable controller code for the named designs of a results file (all when empty),
/// plus the rotor allocation of each rotor chain. Unverified designs are refused.
pub fn generate_code(
    results: &ResultsFile,
    designs: &[String],
    options: &CodegenOptions,
) -> Result<(Vec<Generated>, Vec<GeneratedFile>)> {
    crate::codegen::generate(results, designs, options)
}

/// A results file written by `tsfc synth`, with its schema version, every matrix's shape
/// and every number checked ([`crate::results::check`]).
pub fn read_results(path: &Path) -> Result<ResultsFile> {
    parse_results(path, &crate::io::read_text(path, "results file")?)
}

/// Results file text, checked as [`read_results`] checks a file (`path` is used in messages).
pub fn parse_results(path: &Path, text: &str) -> Result<ResultsFile> {
    let results: ResultsFile = parse_json(path, text, "results file")?;
    if results.schema_version != SCHEMA_VERSION {
        return Err(TsfcError::Results {
            file: path.to_path_buf(),
            message: format!(
                "results file of schema version {} (this tsfc reads {SCHEMA_VERSION})",
                results.schema_version
            ),
        });
    }
    crate::results::check(&results).map_err(|message| TsfcError::Results {
        file: path.to_path_buf(),
        message: format!("results file: {message}"),
    })?;
    Ok(results)
}

/// Re-verifies, from its own matrices and independently of how it was produced, every design
/// of a results file that claims to be verified; the others are listed as not claimed.
pub fn verify_results(results: &ResultsFile) -> Result<Vec<crate::results::DesignCheck>> {
    crate::results::reverify_all(results)
}

/// Each design of `results` compared with what `spec` states: its plant with the TS model
/// the spec builds, and the settings its certificate is re-checked with (`alpha`, limits,
/// weights) with the spec's design, in the file's design order ([`crate::provenance`]).
pub fn compare_with_spec(results: &ResultsFile, spec: &crate::spec::Spec) -> Result<Vec<crate::results::SpecMatch>> {
    crate::provenance::compare(results, spec)
}

/// `codegen --spec`: the designs named (all when none is) must have the plant and settings
/// `spec` states, or [`TsfcError::Refused`] names the first that does not and what differs.
pub fn require_spec_match(results: &ResultsFile, names: &[String], spec: &crate::spec::Spec) -> Result<()> {
    let matches = compare_with_spec(results, spec)?;
    let selected = results.designs.iter().zip(&matches);
    let mut selected = selected.filter(|(d, _)| names.is_empty() || names.contains(&d.name));
    match selected.find(|(_, m)| !m.passed) {
        Some((d, m)) => Err(TsfcError::Refused(format!(
            "design {}: the results file's plant or settings are not those {} states, refusing to generate code: {}",
            d.name,
            m.spec,
            m.differences.join("; ")
        ))),
        None => Ok(()),
    }
}

/// [`verify_results`], with each design's plant and settings compared with what `spec`
/// states ([`compare_with_spec`]) in its `spec_match`. A design is proved for the spec's
/// plant and requirements only when both its re-check (`passed`) and `spec_match.passed`
/// hold: where they differ, the certificate is about the file's plant and settings.
pub fn verify_results_against(
    results: &ResultsFile,
    spec: &crate::spec::Spec,
) -> Result<Vec<crate::results::DesignCheck>> {
    let mut checks = verify_results(results)?;
    for (c, m) in checks.iter_mut().zip(compare_with_spec(results, spec)?) {
        c.spec_match = Some(m);
    }
    Ok(checks)
}

/// A partial result of `sweep-ts --shard` or `map --shard`.
#[derive(Debug, Clone)]
pub enum GridPart {
    /// Partial results of `sweep-ts --shard`.
    Sweep(SweepResult),
    /// Partial results of `map --shard`.
    Map(MapResult),
}

/// Reads partial results and tells sweep from map parts by their configuration type.
pub fn read_grid_part(path: &Path) -> Result<GridPart> {
    let value: serde_json::Value = read_json(path, "partial result")?;
    // Deserialized from the parsed value by reference: each kind is tried without a copy.
    let es = match SweepResult::deserialize(&value) {
        Ok(s) => return checked_part(path, GridPart::Sweep(s)),
        Err(e) => e,
    };
    match MapResult::deserialize(&value) {
        Ok(m) => checked_part(path, GridPart::Map(m)),
        Err(em) => Err(TsfcError::Results {
            file: path.to_path_buf(),
            message: format!("not a tsfc sweep or map result (as a sweep result: {es}; as a map result: {em})"),
        }),
    }
}

/// A grid part whose size, shard and points agree with its configuration (the grid is the
/// product of the axes; a map point has one value per axis and one cell per design).
fn checked_part(path: &Path, part: GridPart) -> Result<GridPart> {
    let checked = match &part {
        GridPart::Sweep(s) => {
            let size = s.config.design_periods.len() * s.config.actual_periods.len();
            s.check(size, |_| Ok(()))
        }
        GridPart::Map(m) => {
            let size = m.config.axes.iter().map(|a| a.values.len()).product();
            let (axes, designs) = (m.config.axes.len(), m.config.designs.len());
            m.check(size, |p| {
                if p.values.len() != axes {
                    Err(format!("{} values, expected one per axis ({axes})", p.values.len()))
                } else if p.cells.len() != designs {
                    Err(format!("{} cells, expected one per design ({designs})", p.cells.len()))
                } else {
                    Ok(())
                }
            })
        }
    };
    checked.map_err(|m| TsfcError::Results {
        file: path.to_path_buf(),
        message: format!("partial result: {m}"),
    })?;
    Ok(part)
}

/// Merges the partial results of one sharded run; all parts must be of one kind.
pub fn merge_parts(parts: Vec<GridPart>) -> Result<GridPart> {
    let (mut sweeps, mut maps) = (Vec::new(), Vec::new());
    for p in parts {
        match p {
            GridPart::Sweep(s) => sweeps.push(s),
            GridPart::Map(m) => maps.push(m),
        }
    }
    match (sweeps.is_empty(), maps.is_empty()) {
        (false, true) => Ok(GridPart::Sweep(SweepResult::merge(sweeps)?)),
        (true, false) => Ok(GridPart::Map(MapResult::merge(maps)?)),
        (true, true) => Err(TsfcError::Usage("merge needs at least one partial result".into())),
        (false, false) => Err(TsfcError::Usage(format!(
            "cannot merge {} sweep-ts parts with {} map parts",
            sweeps.len(),
            maps.len()
        ))),
    }
}

/// A JSON file parsed as `T`; `what` names the kind of file in every error.
fn read_json<T: DeserializeOwned>(path: &Path, what: &'static str) -> Result<T> {
    parse_json(path, &crate::io::read_text(path, what)?, what)
}

/// JSON text parsed as `T`; errors name `path`, the kind of file and the offending value.
fn parse_json<T: DeserializeOwned>(path: &Path, text: &str, what: &'static str) -> Result<T> {
    // The path of the offending value ("designs[0].rules[0].K[0][0]") names the matrix.
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| TsfcError::Results {
        file: path.to_path_buf(),
        message: format!("not a tsfc {what}: at {}: {}", e.path(), e.inner()),
    })
}
