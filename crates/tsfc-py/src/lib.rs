//! The native part of the `tsfc` Python package (`tsfc._tsfc`): a thin layer over the
//! library facade (`tsfc::synthesize`, `tsfc::simulate`, ...). Every call releases the GIL
//! while tsfc works (so rayon's threads run and other Python threads go on), hands results
//! back as the same JSON the CLI writes (time series as raw little-endian f64 bytes), and turns
//! every `TsfcError` into one `NativeError` whose arguments carry the error's kind, file, key
//! and location; `python/tsfc` wraps these in numpy arrays, typed objects and exceptions.
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;
use tsfc::spec::Spec;
use tsfc::{AutoSolver, TsfcError};

pyo3::create_exception!(
    _tsfc,
    NativeError,
    PyException,
    "A tsfc error; args: (kind, message, file, key, line, column)."
);

/// The Python exception for a tsfc error: its kind ("spec", "results", "usage", ...), the
/// message the CLI would print, and the file, key and line/column where tsfc knows them.
fn to_py(e: TsfcError) -> PyErr {
    let message = e.to_string();
    let (kind, file, key, location) = match &e {
        TsfcError::Read { file, .. } => ("read", Some(file), None, None),
        TsfcError::Toml { file, message } => ("spec", Some(file), None, toml_location(message)),
        TsfcError::Spec {
            file, key, location, ..
        } => ("spec", Some(file), Some(key.clone()), *location),
        TsfcError::Results { file, .. } => ("results", Some(file), None, None),
        TsfcError::Write { file, .. } => ("write", Some(file), None, None),
        TsfcError::Usage(_) => ("usage", None, None, None),
        TsfcError::Refused(_) => ("refused", None, None, None),
        TsfcError::Integration { .. } => ("integration", None, None, None),
        TsfcError::Internal(_) => ("internal", None, None, None),
    };
    let file = file.map(|f| f.display().to_string());
    let (line, column) = location.unzip();
    NativeError::new_err((kind, message, file, key, line, column))
}

/// `(line, column)` from toml's message ("TOML parse error at line 3, column 5").
fn toml_location(message: &str) -> Option<(usize, usize)> {
    let rest = &message[message.find("line ")? + 5..];
    let (line, rest) = rest.split_once(", column ")?;
    let column: String = rest.chars().take_while(char::is_ascii_digit).collect();
    Some((line.trim().parse().ok()?, column.parse().ok()?))
}

fn json<T: serde::Serialize>(value: &T) -> PyResult<String> {
    tsfc::to_json(value).map_err(to_py)
}

/// One run's time series: its column names and its rows as row-major little-endian f64 bytes.
type RunSeries<'py> = (Vec<String>, Bound<'py, PyBytes>);

/// A parsed and validated spec, with its text (a feasibility map re-parses it per point).
#[pyclass(frozen, module = "tsfc._tsfc")]
struct NativeSpec {
    spec: Spec,
    src: String,
}

/// Reads, parses and validates a spec file.
#[pyfunction]
fn load(py: Python<'_>, path: PathBuf) -> PyResult<NativeSpec> {
    py.detach(|| {
        let src = tsfc::io::read_text(&path, "spec")?;
        let spec = tsfc::parse_spec(&path, &src)?;
        Ok(NativeSpec { spec, src })
    })
    .map_err(to_py)
}

/// Parses and validates spec text; `name` stands for the file in messages.
#[pyfunction]
fn loads(py: Python<'_>, text: String, name: PathBuf) -> PyResult<NativeSpec> {
    py.detach(|| {
        let spec = tsfc::parse_spec(&name, &text)?;
        Ok(NativeSpec { spec, src: text })
    })
    .map_err(to_py)
}

/// A spec given as JSON (a Python dict with the TOML spec's structure), written out as TOML
/// and parsed like any spec file, so every key is checked and named as in a file.
#[pyfunction]
fn loads_json(py: Python<'_>, text: String, name: PathBuf) -> PyResult<NativeSpec> {
    py.detach(|| {
        let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| TsfcError::Toml {
            file: name.clone(),
            message: format!("not a spec table: {e}"),
        })?;
        let src = toml::to_string(&value).map_err(|e| TsfcError::Toml {
            file: name.clone(),
            message: format!("not a spec table: {e}"),
        })?;
        let spec = tsfc::parse_spec(&name, &src)?;
        Ok(NativeSpec { spec, src })
    })
    .map_err(to_py)
}

#[pymethods]
impl NativeSpec {
    /// The spec's TOML text.
    #[getter]
    fn source(&self) -> &str {
        &self.src
    }

    /// Names, signals, subsystems, designs, plants and scenarios, as JSON.
    fn info(&self) -> PyResult<String> {
        json(&spec_info(&self.spec))
    }

    /// The TS model of every subsystem (or the one named), as `tsfc model --json` gives it.
    #[pyo3(signature = (subsystem=None))]
    fn models(&self, py: Python<'_>, subsystem: Option<String>) -> PyResult<String> {
        let reports = py.detach(|| tsfc::model_reports(&self.spec, subsystem.as_deref()));
        json(&reports.map_err(to_py)?)
    }

    /// Vertex controllability (`tsfc check-controllability --json`).
    #[pyo3(signature = (subsystem=None))]
    fn controllability(&self, py: Python<'_>, subsystem: Option<String>) -> PyResult<String> {
        let reports = py.detach(|| tsfc::controllability_reports(&self.spec, subsystem.as_deref()));
        json(&reports.map_err(to_py)?)
    }

    /// Synthesizes and verifies the named designs (all when empty): the results file's JSON.
    /// `full_cross_loops` keeps every cross loop's poles; `max_rules` raises the rule cap.
    #[pyo3(signature = (designs, full_cross_loops=false, max_rules=None))]
    fn synth(
        &self,
        py: Python<'_>,
        designs: Vec<String>,
        full_cross_loops: bool,
        max_rules: Option<usize>,
    ) -> PyResult<String> {
        let options = tsfc::SynthOptions {
            max_rules: max_rules.unwrap_or(tsfc::limits::MAX_DESIGN_RULES),
            cross_loops: if full_cross_loops {
                tsfc::CrossLoops::Full
            } else {
                tsfc::CrossLoops::Summary
            },
        };
        let results = py.detach(|| tsfc::synthesize_with(&self.spec, &designs, &AutoSolver::default(), &options));
        json(&results.map_err(to_py)?)
    }

    /// Simulates a scenario: the report's JSON, and per run its column names and its rows as
    /// row-major little-endian f64 bytes.
    #[pyo3(signature = (scenario, runs, integrator=None, rtol=None, atol=None, max_rows=None, max_steps=None))]
    #[allow(clippy::too_many_arguments)] // Python keyword arguments, one per option
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        scenario: Option<String>,
        runs: Vec<String>,
        integrator: Option<String>,
        rtol: Option<f64>,
        atol: Option<f64>,
        max_rows: Option<f64>,
        max_steps: Option<f64>,
    ) -> PyResult<(String, Vec<RunSeries<'py>>)> {
        let integrator = integrator
            .map(|s| s.parse::<tsfc::spec::IntegratorChoice>().map_err(TsfcError::Usage))
            .transpose()
            .map_err(to_py)?;
        let options = tsfc::SimulateOptions {
            runs,
            integrator,
            rtol,
            atol,
            max_rows,
            max_steps,
        };
        let solver = AutoSolver::for_verdicts();
        let report = py
            .detach(|| tsfc::simulate(&self.spec, scenario.as_deref(), &options, &solver))
            .map_err(to_py)?;
        let series = report
            .runs
            .iter()
            .map(|r| {
                let bytes: Vec<u8> = r.rows.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
                (r.columns.clone(), PyBytes::new(py, &bytes))
            })
            .collect();
        Ok((json(&report)?, series))
    }

    /// The sampling-time sweep of one discrete design: the sweep result's JSON.
    #[pyo3(signature = (design, design_periods, actual_periods=None, evaluation="zoh", actuator=false, simulate=None))]
    #[allow(clippy::too_many_arguments)] // Python keyword arguments, one per option
    fn sweep(
        &self,
        py: Python<'_>,
        design: String,
        design_periods: Vec<f64>,
        actual_periods: Option<Vec<f64>>,
        evaluation: &str,
        actuator: bool,
        simulate: Option<String>,
    ) -> PyResult<String> {
        let evaluation = match evaluation {
            "zoh" => tsfc::spec::Discretization::Zoh,
            "euler" => tsfc::spec::Discretization::Euler,
            other => {
                return Err(to_py(TsfcError::Usage(format!(
                    "evaluation: '{other}' is not a discretization (expected \"zoh\" or \"euler\")"
                ))));
            }
        };
        let request = tsfc::SweepRequest {
            design,
            design_periods,
            actual_periods,
            evaluation,
            actuator,
            simulate,
        };
        let solver = AutoSolver::for_verdicts();
        let result = py.detach(|| {
            let config = tsfc::sweep_config(&self.spec, &request)?;
            tsfc::sweep(&self.spec, &config, None, &solver, &|| {})
        });
        json(&result.map_err(to_py)?)
    }

    /// The feasibility map of designs (all when empty) over one or two parameters.
    fn map(&self, py: Python<'_>, axes: Vec<(String, Vec<f64>)>, designs: Vec<String>) -> PyResult<String> {
        let designs = if designs.is_empty() {
            self.spec.designs.iter().map(|d| d.name.clone()).collect()
        } else {
            designs
        };
        let config = tsfc::map::MapConfig {
            axes: axes
                .into_iter()
                .map(|(param, values)| tsfc::map::Axis { param, values })
                .collect(),
            designs,
        };
        let solver = AutoSolver::for_verdicts();
        let result = py.detach(|| tsfc::map(&self.spec.file, &self.src, &config, None, &solver, &|| {}));
        json(&result.map_err(to_py)?)
    }

    /// The TS models against the state-dependent models (and a `[plants.*]` ODE when named).
    #[pyo3(signature = (subsystems, plant=None, duration=None, seed=None, tolerance=None))]
    fn validate(
        &self,
        py: Python<'_>,
        subsystems: Vec<String>,
        plant: Option<String>,
        duration: Option<f64>,
        seed: Option<u64>,
        tolerance: Option<f64>,
    ) -> PyResult<String> {
        let mut options = tsfc::ValidateOptions {
            plant,
            ..Default::default()
        };
        options.duration = duration.unwrap_or(options.duration);
        options.seed = seed.unwrap_or(options.seed);
        options.tolerance = tolerance.unwrap_or(options.tolerance);
        let report = py.detach(|| tsfc::validate(&self.spec, &subsystems, &options));
        json(&report.map_err(to_py)?)
    }
}

/// What a Python `Spec` shows without building a model.
fn spec_info(spec: &Spec) -> serde_json::Value {
    use serde_json::json;
    let subsystems: Vec<_> = spec
        .subsystems
        .iter()
        .map(|s| {
            json!({
                "name": s.name,
                "states": s.states,
                "inputs": s.inputs,
                "external": s.external,
                "premises": s.premises.iter().map(|p| json!({
                    "name": p.name, "expr": p.expr.text(), "bounds": [p.lo, p.hi],
                })).collect::<Vec<_>>(),
                "time": tsfc::results::TimeKind::of(&s.time),
                "period": s.time.period(),
            })
        })
        .collect();
    let designs: Vec<_> = spec
        .designs
        .iter()
        .map(|d| {
            json!({
                "name": d.name,
                "subsystem": spec.subsystems[d.subsystem].name,
                "theorem": d.theorem.id(),
            })
        })
        .collect();
    let scenarios: Vec<_> = spec
        .scenarios
        .iter()
        .map(|s| {
            json!({
                "name": s.name,
                "description": s.description,
                "duration": s.duration,
                "runs": s.runs.iter().map(|r| r.label.clone()).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "file": spec.file.display().to_string(),
        "name": spec.name,
        "description": spec.description,
        "parameters": spec.parameters,
        "states": spec.states,
        "inputs": spec.inputs,
        "external": spec.external,
        "subsystems": subsystems,
        "designs": designs,
        "plants": spec.plants.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
        "scenarios": scenarios,
    })
}

/// Rule weights `h_i(z)` for each row of premise values, each premise clamped to its
/// `(lo, hi)` (theory.md §1, the same function simulate and codegen use).
#[pyfunction]
fn memberships(bounds: Vec<(f64, f64)>, z: Vec<Vec<f64>>) -> PyResult<Vec<Vec<f64>>> {
    let premises: Vec<tsfc::PremiseBounds> = bounds
        .iter()
        .enumerate()
        .map(|(j, &(lo, hi))| tsfc::PremiseBounds {
            name: format!("z{}", j + 1),
            expr: String::new(),
            lo,
            hi,
        })
        .collect();
    if let Some(row) = z.iter().find(|row| row.len() != premises.len()) {
        return Err(to_py(TsfcError::Usage(format!(
            "z: {} premise values in a row, expected {} (one per premise)",
            row.len(),
            premises.len()
        ))));
    }
    Ok(z.iter().map(|row| tsfc::memberships(&premises, row)).collect())
}

/// Checks results file text as `tsfc verify` and `codegen` read it (schema version, shapes,
/// numbers); raises the `results` error naming the offending value.
#[pyfunction]
fn check_results(py: Python<'_>, text: String, name: PathBuf) -> PyResult<()> {
    py.detach(|| tsfc::parse_results(&name, &text).map(|_| ()))
        .map_err(to_py)
}

/// Re-verifies every design of a results file (its JSON text) from its own matrices, its
/// certified region included; with a spec, also compares each design's plant and settings
/// with those the spec states (`spec_match`, as `tsfc verify --spec`).
#[pyfunction]
#[pyo3(signature = (text, name, spec=None))]
fn verify(py: Python<'_>, text: String, name: PathBuf, spec: Option<PyRef<'_, NativeSpec>>) -> PyResult<String> {
    let spec = spec.as_ref().map(|s| &s.spec);
    let checks = py.detach(|| {
        let results = tsfc::parse_results(&name, &text)?;
        match spec {
            Some(spec) => tsfc::verify_results_against(&results, spec),
            None => tsfc::verify_results(&results),
        }
    });
    json(&checks.map_err(to_py)?)
}

/// Generated controller files for the verified designs of a results file (its JSON text).
#[pyfunction]
#[pyo3(signature = (text, name, designs, lang="c", period=None, spec=None))]
fn codegen(
    py: Python<'_>,
    text: String,
    name: PathBuf,
    designs: Vec<String>,
    lang: &str,
    period: Option<f64>,
    spec: Option<PyRef<'_, NativeSpec>>,
) -> PyResult<Vec<(String, String)>> {
    let lang = match lang {
        "c" => tsfc::Lang::C,
        "rust" => tsfc::Lang::Rust,
        other => {
            return Err(to_py(TsfcError::Usage(format!(
                "lang: '{other}' is not a language tsfc generates (expected \"c\" or \"rust\")"
            ))));
        }
    };
    let options = tsfc::CodegenOptions {
        lang,
        precision: tsfc::Precision::F64,
        feedforward: Vec::new(),
        period,
    };
    let spec = spec.as_ref().map(|s| &s.spec);
    let generated = py.detach(|| {
        let results = tsfc::parse_results(&name, &text)?;
        if let Some(spec) = spec {
            tsfc::require_spec_match(&results, &designs, spec)?;
        }
        tsfc::generate_code(&results, &designs, &options)
    });
    let (designs, shared) = generated.map_err(to_py)?;
    Ok(designs
        .into_iter()
        .flat_map(|g| g.files)
        .chain(shared)
        .map(|f| (f.name, f.text))
        .collect())
}

/// The tsfc version the package was built from.
#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[pymodule]
fn _tsfc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("NativeError", m.py().get_type::<NativeError>())?;
    m.add_class::<NativeSpec>()?;
    for f in [
        wrap_pyfunction!(load, m)?,
        wrap_pyfunction!(loads, m)?,
        wrap_pyfunction!(loads_json, m)?,
        wrap_pyfunction!(memberships, m)?,
        wrap_pyfunction!(check_results, m)?,
        wrap_pyfunction!(verify, m)?,
        wrap_pyfunction!(codegen, m)?,
        wrap_pyfunction!(version, m)?,
    ] {
        m.add_function(f)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_location_reads_line_and_column() {
        assert_eq!(
            toml_location("TOML parse error at line 3, column 5\n  |\n3 | x ="),
            Some((3, 5))
        );
        assert_eq!(toml_location("no location here"), None);
    }

    #[test]
    fn spec_info_names_designs_and_their_subsystems() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/minimal_continuous.toml");
        let spec = tsfc::load_spec(&path).unwrap();
        let info = spec_info(&spec);
        assert_eq!(info["designs"][0]["name"], "tw");
        assert_eq!(info["designs"][0]["subsystem"], "oscillator");
        assert_eq!(info["designs"][0]["theorem"], "tanaka-wang");
        assert_eq!(info["subsystems"][0]["premises"][0]["bounds"][1], 4.0);
    }
}
