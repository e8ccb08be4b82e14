//! Command-line interface: clap types, output formatting and exit codes only; the library
//! does the work.
use crate::error::TsfcError;
use crate::lmi::SdpSolver;
use crate::lmi::clarabel::{ClarabelSolver, KktMethod};
use crate::model::controllability::{self, VertexControllability};
use crate::model::{CornerSide, TsModel};
use crate::results::{DesignResult, ResultsFile};
use crate::{io, spec, synth};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit codes (documented in README.md and `tsfc --help`).
pub mod exit {
    /// Everything requested is feasible / verified / controllable.
    pub const OK: u8 = 0;
    /// A negative engineering answer: a design infeasible or not verified, a vertex uncontrollable.
    pub const NEGATIVE: u8 = 1;
    /// Bad input (spec, arguments) or an internal failure.
    pub const BAD_INPUT: u8 = 2;
}

const AFTER_HELP: &str = "Exit codes:
  0  every requested design is feasible and independently verified (synth, codegen),
     every vertex is controllable (check-controllability), every simulated run stayed
     bounded (simulate), the TS models match inside their boxes (validate); sweep-ts,
     map, merge, model, rules done
  1  some design is infeasible, inconclusive or failed verification (also when simulate or
     codegen is asked to use it); or some vertex is uncontrollable; or a simulated run
     diverged; or validate found a mismatch; or (sweep-ts/merge --fail-on-unstable) some
     point is unstable or its simulation diverged
  2  bad input (malformed spec or results file, unknown key or name, wrong dimensions, ...)
     or an internal failure";

#[derive(Debug, Parser)]
#[command(name = "tsfc", version, about = "Takagi–Sugeno fuzzy controller design by LMIs", after_help = AFTER_HELP)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Synthesize and independently verify the spec's designs.
    Synth(SynthArgs),
    /// Rank and PBH controllability test of every vertex model.
    CheckControllability(ModelArgs),
    /// Show the TS vertex models, the exactness check and redundant premises.
    Model(ModelArgs),
    /// Find the sampling times (and actuator lags) that break a discrete design.
    SweepTs(SweepArgs),
    /// Combine partial results (sweep-ts or map --shard k/N) into the full table.
    Merge(MergeArgs),
    /// Feasibility maps of designs over one or two spec parameters.
    Map(MapArgs),
    /// Which premises each nonlinear entry depends on, redundant premises, fewest rules.
    Rules(ModelArgs),
    /// Simulate a scenario: the nonlinear plant in closed loop with the designs.
    Simulate(SimulateArgs),
    /// Compare the state-dependent model with its TS model under random inputs (Annex B).
    Validate(ValidateArgs),
    /// Generate embeddable controller code (Rust no_std or C99) from verified results.
    Codegen(CodegenArgs),
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum LangArg {
    Rust,
    C,
}

#[derive(Debug, clap::Args)]
pub struct CodegenArgs {
    /// Results JSON written by `tsfc synth -o`.
    pub results: PathBuf,
    /// Target language.
    #[arg(long, value_enum)]
    pub lang: LangArg,
    /// Only these designs (repeatable); default: all (every one must be verified).
    #[arg(long = "design", value_name = "NAME")]
    pub designs: Vec<String>,
    /// Output folder (files written atomically).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Single precision (float / f32) instead of double.
    #[arg(long)]
    pub float: bool,
    /// Constant feedforward for an input, NAME=VALUE (repeatable; default: the MPC design's, else 0).
    #[arg(long = "feedforward", value_name = "NAME=VALUE")]
    pub feedforward: Vec<String>,
    /// Host step [s] for the integral state of a continuous design with integral action.
    #[arg(long)]
    pub period: Option<f64>,
}

#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Plant spec (TOML).
    pub spec: PathBuf,
    /// Scenario to run (`[scenarios.NAME]`); optional when the spec has exactly one.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Only these runs of the scenario (repeatable, by label); default: all.
    #[arg(long = "run", value_name = "LABEL")]
    pub runs: Vec<String>,
    /// Output folder: time series CSV, metrics, summary.json, SVG plots (written atomically).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print summary.json to stdout instead of the metrics table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// Plant spec (TOML).
    pub spec: PathBuf,
    /// Only these subsystems (repeatable); default: all with a state-dependent model.
    #[arg(long = "subsystem", value_name = "NAME")]
    pub subsystems: Vec<String>,
    /// Simulated time [s] (number of steps for subsystems written in discrete form).
    #[arg(long, default_value_t = 2.0)]
    pub duration: f64,
    /// RK4 step [s].
    #[arg(long, default_value_t = 1e-3)]
    pub step: f64,
    /// Random inputs are uniform in +-AMP, redrawn every --hold seconds.
    #[arg(long, default_value_t = 0.01)]
    pub input_amp: f64,
    #[arg(long, default_value_t = 0.05)]
    pub hold: f64,
    /// Other signals the premises read: uniform within the premise's bounds, else +-AMP.
    #[arg(long, default_value_t = 0.5)]
    pub signal_amp: f64,
    /// Largest relative error accepted inside the premise bounds.
    #[arg(long, default_value_t = 1e-9)]
    pub tolerance: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Machine-readable JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, clap::Args)]
pub struct MapArgs {
    /// Plant spec (TOML).
    pub spec: PathBuf,
    /// A parameter axis NAME=START:END:STEP (or NAME=value,value,...); give one or two.
    #[arg(long = "param", value_name = "NAME=GRID", required = true)]
    pub params: Vec<String>,
    /// Designs to map (repeatable); default: all.
    #[arg(long = "design", value_name = "NAME")]
    pub designs: Vec<String>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run only slice k of N of the grid and write a partial result.
    #[arg(long, value_name = "k/N")]
    pub shard: Option<String>,
    /// Output folder for map.json, map.csv and map.svg (written atomically).
    #[arg(short, long, value_name = "DIR")]
    pub output: Option<PathBuf>,
}

#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Plant spec (TOML).
    pub spec: PathBuf,
    /// The discrete design to judge.
    #[arg(long)]
    pub design: String,
    /// Design periods T_d: START:END:STEP (inclusive), a value, or a comma list [s].
    #[arg(long, value_name = "GRID")]
    pub design_periods: String,
    /// Actual periods T_a the gains run at (same forms); default: the spec's period.
    #[arg(long, value_name = "GRID")]
    pub actual_periods: Option<String>,
    /// How the true plant is sampled at T_a.
    #[arg(long, value_enum, default_value_t = Eval::Zoh)]
    pub eval: Eval,
    /// Put the spec's actuator lag (subsystems.X.actuator) in the loop.
    #[arg(long)]
    pub actuator: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run only slice k of N of the grid (deterministic) and write a partial result.
    #[arg(long, value_name = "k/N")]
    pub shard: Option<String>,
    /// Output folder for sweep.json, sweep.csv and sweep.svg (written atomically).
    #[arg(short, long, value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// Exit 1 if any grid point is unstable (for CI); with --simulate also if a simulation diverged.
    #[arg(long)]
    pub fail_on_unstable: bool,
    /// Also simulate this scenario ([scenarios.NAME]) on the nonlinear plant at every point:
    /// the design's gains from T_d sampled at T_a, in the first run that uses the design.
    #[arg(long, value_name = "SCENARIO")]
    pub simulate: Option<String>,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Eval {
    Zoh,
    Euler,
}

#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// Partial results (sweep-shard-*.json).
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// Output folder for sweep.json, sweep.csv and sweep.svg.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Exit 1 if any grid point is unstable.
    #[arg(long)]
    pub fail_on_unstable: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Kkt {
    Faer,
    Qdldl,
}

#[derive(Debug, clap::Args)]
pub struct SynthArgs {
    /// Plant spec (TOML).
    pub spec: PathBuf,
    /// Write the results JSON here (atomically).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Only these designs (repeatable); default: all.
    #[arg(long = "design", value_name = "NAME")]
    pub designs: Vec<String>,
    /// Sparse KKT factorization inside Clarabel.
    #[arg(long, value_enum, default_value_t = Kkt::Faer)]
    pub kkt: Kkt,
    /// Print the results JSON to stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Show Clarabel's iteration log (on stdout).
    #[arg(long)]
    pub solver_log: bool,
}

#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    /// Plant spec (TOML).
    pub spec: PathBuf,
    /// Only this subsystem.
    #[arg(long)]
    pub subsystem: Option<String>,
    /// Machine-readable JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs the CLI; never panics outward (a panic is reported as an internal error, exit 2).
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    // A panic is a tsfc bug: report it in one line (with its location) instead of Rust's
    // default message, and exit 2 like any other internal failure.
    std::panic::set_hook(Box::new(|info| {
        let loc = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        eprintln!("error: internal failure{loc}: {msg}");
    }));
    let outcome = std::panic::catch_unwind(|| run(cli));
    match outcome {
        Ok(Ok(code)) => ExitCode::from(code),
        Ok(Err(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(match e {
                TsfcError::Refused(_) => exit::NEGATIVE,
                _ => exit::BAD_INPUT,
            })
        }
        Err(_) => {
            eprintln!("this is a bug in tsfc; please report it together with the spec");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}

fn run(cli: Cli) -> Result<u8, TsfcError> {
    match cli.command {
        Command::Synth(a) => synth_cmd(a),
        Command::CheckControllability(a) => controllability_cmd(a),
        Command::Model(a) => model_cmd(a),
        Command::SweepTs(a) => sweep_cmd(a),
        Command::Merge(a) => merge_cmd(a),
        Command::Map(a) => map_cmd(a),
        Command::Rules(a) => rules_cmd(a),
        Command::Simulate(a) => simulate_cmd(a),
        Command::Validate(a) => validate_cmd(a),
        Command::Codegen(a) => codegen_cmd(a),
    }
}

fn codegen_cmd(a: CodegenArgs) -> Result<u8, TsfcError> {
    use crate::codegen::{self, CodegenOptions, Lang, Precision};
    let results: ResultsFile = read_json(&a.results, "a tsfc results file")?;
    if results.schema_version != crate::results::SCHEMA_VERSION {
        return Err(TsfcError::Results {
            file: a.results.clone(),
            message: format!(
                "schema version {} (this tsfc reads {})",
                results.schema_version,
                crate::results::SCHEMA_VERSION
            ),
        });
    }
    let mut feedforward = Vec::new();
    for f in &a.feedforward {
        let (n, v) = f
            .split_once('=')
            .ok_or_else(|| TsfcError::Usage(format!("--feedforward {f}: expected NAME=VALUE")))?;
        let v: f64 = v
            .trim()
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite())
            .ok_or_else(|| TsfcError::Usage(format!("--feedforward {f}: '{v}' is not a finite number")))?;
        feedforward.push((n.trim().to_string(), v));
    }
    if let Some(p) = a.period
        && !(p.is_finite() && p > 0.0)
    {
        return Err(TsfcError::Usage(format!("--period must be positive, got {p}")));
    }
    let opts = CodegenOptions {
        lang: match a.lang {
            LangArg::Rust => Lang::Rust,
            LangArg::C => Lang::C,
        },
        precision: if a.float { Precision::F32 } else { Precision::F64 },
        feedforward,
        period: a.period,
    };
    let (designs, rotors) = codegen::generate(&results, &a.designs, &opts)?;
    std::fs::create_dir_all(&a.output).map_err(|source| TsfcError::Write {
        file: a.output.clone(),
        source,
    })?;
    for g in &designs {
        for f in &g.files {
            io::write_atomic(&a.output.join(&f.name), f.text.as_bytes())?;
        }
        println!(
            "{}: {} — {} flops per control step, {} bytes of constant data{}",
            g.design,
            g.files.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", "),
            g.flops,
            g.const_bytes,
            if g.math_functions.is_empty() {
                String::new()
            } else {
                format!("; math functions: {}", g.math_functions.join(", "))
            }
        );
    }
    for f in &rotors {
        io::write_atomic(&a.output.join(&f.name), f.text.as_bytes())?;
    }
    if !rotors.is_empty() {
        println!(
            "rotor allocation: {}",
            rotors.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", ")
        );
    }
    println!("written to {}", a.output.display());
    Ok(exit::OK)
}

fn simulate_cmd(a: SimulateArgs) -> Result<u8, TsfcError> {
    use crate::sim;
    let spec = spec::load(&a.spec)?;
    let mut scenario = sim::find_scenario(&spec, a.scenario.as_deref())?.clone();
    if !a.runs.is_empty() {
        for l in &a.runs {
            if !scenario.runs.iter().any(|r| &r.label == l) {
                let known: Vec<&str> = scenario.runs.iter().map(|r| r.label.as_str()).collect();
                return Err(TsfcError::Usage(format!(
                    "scenario '{}' has no run '{l}' (runs: {})",
                    scenario.name,
                    known.join(", ")
                )));
            }
        }
        scenario.runs.retain(|r| a.runs.contains(&r.label));
    }
    let solver = ClarabelSolver::default();
    let report = sim::simulate(&spec, &scenario, &solver, "faer")?;
    if let Some(dir) = &a.out {
        let files = sim::output::write_all(&report, dir)?;
        if !a.json {
            println!("{} files written to {}", files.len(), dir.display());
        }
    }
    if a.json {
        print!("{}", json_string(&report)?);
    } else {
        print!("{}", sim::output::metrics_table(&report));
        for run in &report.runs {
            println!(
                "{}: {} RK4 steps ({:.1e} to {} s), max local error estimate {:.1e}, wall {:.3} s",
                run.label,
                run.integration.steps,
                run.integration.min_step,
                run.integration.max_step,
                run.integration.max_local_error,
                run.wall_time_s
            );
            if run.integration.max_local_error > 1e-6 {
                println!(
                    "  warning: the integration error estimate is large even at the smallest step: the closed loop is too stiff or not smooth for this step; results are unreliable (reduce the scenario's step)"
                );
            }
        }
    }
    Ok(if report.runs.iter().any(|r| r.diverged_at.is_some()) {
        exit::NEGATIVE
    } else {
        exit::OK
    })
}

fn validate_cmd(a: ValidateArgs) -> Result<u8, TsfcError> {
    use crate::sim::validate;
    let spec = spec::load(&a.spec)?;
    for (name, v) in [("--duration", a.duration), ("--step", a.step), ("--hold", a.hold)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(TsfcError::Usage(format!("{name} must be a positive number, got {v}")));
        }
    }
    for (name, v) in [
        ("--input-amp", a.input_amp),
        ("--signal-amp", a.signal_amp),
        ("--tolerance", a.tolerance),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(TsfcError::Usage(format!(
                "{name} must be a non-negative number, got {v}"
            )));
        }
    }
    let opts = validate::ValidateOptions {
        duration: a.duration,
        step: a.step,
        input_amp: a.input_amp,
        hold: a.hold,
        signal_amp: a.signal_amp,
        tolerance: a.tolerance,
        seed: a.seed,
    };
    let report = validate::validate(&spec, &a.subsystems, &opts)?;
    if a.json {
        print!("{}", json_string(&report)?);
    } else {
        print!("{}", validate::table(&report));
    }
    Ok(if report.subsystems.iter().all(|v| v.passed) {
        exit::OK
    } else {
        exit::NEGATIVE
    })
}

fn json_string<T: serde::Serialize>(v: &T) -> Result<String, TsfcError> {
    serde_json::to_string_pretty(v)
        .map(|s| s + "\n")
        .map_err(|e| TsfcError::Internal(format!("JSON encoding failed: {e}")))
}

fn synth_cmd(a: SynthArgs) -> Result<u8, TsfcError> {
    let spec = spec::load(&a.spec)?;
    let (kkt, kkt_name) = match a.kkt {
        Kkt::Faer => (KktMethod::Faer, "faer"),
        Kkt::Qdldl => (KktMethod::Qdldl, "qdldl"),
    };
    let solver = ClarabelSolver {
        kkt,
        verbose: a.solver_log,
        ..Default::default()
    };
    let results = synth::run(&spec, &a.designs, &solver as &dyn SdpSolver, kkt_name)?;
    let text = json_string(&results)?;
    if let Some(out) = &a.output {
        io::write_atomic(out, text.as_bytes())?;
    }
    if a.json {
        print!("{text}");
    } else {
        print_synth_summary(&results);
        match &a.output {
            Some(out) => println!("results written to {}", out.display()),
            None => println!("(no results file: pass -o FILE to write the JSON)"),
        }
    }
    Ok(if results.designs.iter().all(|d| d.feasible) {
        exit::OK
    } else {
        exit::NEGATIVE
    })
}

fn sweep_cmd(a: SweepArgs) -> Result<u8, TsfcError> {
    use crate::sweep;
    use std::io::IsTerminal;
    let spec = spec::load(&a.spec)?;
    let usage = |m: String| TsfcError::Usage(m);
    let design_periods = sweep::parse_grid(&a.design_periods).map_err(|m| usage(format!("--design-periods: {m}")))?;
    let design = crate::synth::select(&spec, std::slice::from_ref(&a.design))?[0];
    let sub = &spec.subsystems[design.subsystem];
    let actual_periods = match &a.actual_periods {
        Some(g) => sweep::parse_grid(g).map_err(|m| usage(format!("--actual-periods: {m}")))?,
        None => vec![sub.time.period().ok_or_else(|| {
            usage(format!(
                "design '{}' is continuous-time; sweep-ts judges discrete designs",
                a.design
            ))
        })?],
    };
    let actuator = if a.actuator {
        let act = sub.actuator.ok_or_else(|| {
            usage(format!(
                "--actuator: subsystems.{} declares no actuator (add actuator = {{ lag = ..., gain = ... }})",
                sub.name
            ))
        })?;
        Some(sweep::ActuatorInfo {
            lag: act.lag,
            gain: act.gain,
        })
    } else {
        None
    };
    let shard = a
        .shard
        .as_deref()
        .map(crate::grid::parse_shard)
        .transpose()
        .map_err(|m| usage(format!("--shard: {m}")))?;
    let cfg = sweep::SweepConfig {
        design: a.design.clone(),
        design_periods,
        actual_periods,
        evaluation: match a.eval {
            Eval::Zoh => "zoh".into(),
            Eval::Euler => "euler".into(),
        },
        actuator,
        simulate: a.simulate.clone(),
    };
    let total = cfg.design_periods.len() * cfg.actual_periods.len();
    let todo = shard.map_or(total, |(k, n)| (0..total).filter(|i| i % n == k - 1).count());
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(todo as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let tick = || bar.inc(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .map_err(|e| TsfcError::Internal(format!("thread pool: {e}")))?;
    let result = pool.install(|| sweep::run(&spec, &cfg, shard, &tick))?;
    bar.finish_and_clear();
    write_sweep(&result, a.output.as_deref())?;
    Ok(sweep_exit(&result, a.fail_on_unstable))
}

#[derive(serde::Serialize)]
struct RulesReport {
    subsystem: String,
    premises: Vec<String>,
    entries: Vec<crate::model::sector::EntryDependence>,
    redundant_premises: Vec<String>,
    rules: usize,
    rules_after_reduction: usize,
}

fn rules_cmd(a: ModelArgs) -> Result<u8, TsfcError> {
    let spec = spec::load(&a.spec)?;
    let mut reports = Vec::new();
    for sub in &spec.subsystems {
        if a.subsystem.as_ref().is_some_and(|n| n != &sub.name) {
            continue;
        }
        let model = crate::model::sector::build(sub, &spec.file)?;
        let used = sub.premises.len() - model.redundant_premises.len();
        reports.push(RulesReport {
            subsystem: sub.name.clone(),
            premises: sub.premises.iter().map(|p| p.name.clone()).collect(),
            entries: crate::model::sector::entry_dependence(sub),
            redundant_premises: model.redundant_premises.clone(),
            rules: model.rules.len(),
            rules_after_reduction: if sub.vertices.is_some() {
                model.rules.len()
            } else {
                1 << used
            },
        });
    }
    if let Some(name) = &a.subsystem
        && reports.is_empty()
    {
        return Err(TsfcError::Usage(format!("unknown subsystem '{name}'")));
    }
    if a.json {
        print!("{}", json_string(&reports)?);
        return Ok(exit::OK);
    }
    for r in &reports {
        println!(
            "subsystem {}: premises [{}], {} rules",
            r.subsystem,
            r.premises.join(", "),
            r.rules
        );
        for e in &r.entries {
            println!("  {:<48} {:<28} depends on {}", e.key, e.expr, e.premises.join(", "));
        }
        if r.entries.is_empty() {
            println!("  no state-dependent entries");
        }
        println!(
            "  redundant premises: {}; rules after dropping them: {}",
            if r.redundant_premises.is_empty() {
                "none".into()
            } else {
                r.redundant_premises.join(", ")
            },
            r.rules_after_reduction
        );
    }
    Ok(exit::OK)
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, TsfcError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| TsfcError::Internal(format!("thread pool: {e}")))
}

fn progress(todo: usize) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(todo as u64)
    } else {
        indicatif::ProgressBar::hidden()
    }
}

fn map_cmd(a: MapArgs) -> Result<u8, TsfcError> {
    use crate::map;
    let src = std::fs::read_to_string(&a.spec).map_err(|source| TsfcError::Read {
        file: a.spec.clone(),
        source,
    })?;
    let axes = a
        .params
        .iter()
        .map(|p| map::parse_axis(p).map_err(|m| TsfcError::Usage(format!("--param {m}"))))
        .collect::<Result<Vec<_>, _>>()?;
    let designs = if a.designs.is_empty() {
        spec::parse(&a.spec, &src)?
            .designs
            .iter()
            .map(|d| d.name.clone())
            .collect()
    } else {
        a.designs.clone()
    };
    let shard = a
        .shard
        .as_deref()
        .map(crate::grid::parse_shard)
        .transpose()
        .map_err(|m| TsfcError::Usage(format!("--shard: {m}")))?;
    let cfg = map::MapConfig { axes, designs };
    let total: usize = cfg.axes.iter().map(|x| x.values.len()).product();
    let bar = progress((0..total).filter(|i| crate::grid::in_shard(*i, shard)).count());
    let tick = || bar.inc(1);
    let result = thread_pool(a.threads)?.install(|| map::run(&a.spec, &src, &cfg, shard, &tick))?;
    bar.finish_and_clear();
    write_map(&result, a.output.as_deref())?;
    Ok(exit::OK)
}

fn write_map(r: &crate::map::MapResult, dir: Option<&std::path::Path>) -> Result<(), TsfcError> {
    use crate::map;
    print!("{}", map::text(r));
    let errors = r.points.iter().filter(|p| p.error.is_some()).count();
    if errors > 0 {
        println!(
            "{errors} points where the spec is invalid ('!'), e.g.: {}",
            r.points.iter().find_map(|p| p.error.as_deref()).unwrap_or("")
        );
    }
    match dir {
        Some(dir) => write_grid_outputs(dir, "map", r.shard, json_string(r)?, map::csv(r), || map::svg(r)),
        None => Ok(()),
    }
}

/// A JSON file parsed as `T`; a parse error says the file is not `what`.
fn read_json<T: serde::de::DeserializeOwned>(path: &std::path::Path, what: &str) -> Result<T, TsfcError> {
    let text = std::fs::read_to_string(path).map_err(|source| TsfcError::Read {
        file: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| not_json_of(path, what, e))
}

fn not_json_of(path: &std::path::Path, what: &str, e: serde_json::Error) -> TsfcError {
    TsfcError::Results {
        file: path.to_path_buf(),
        message: format!("not {what}: {e}"),
    }
}

fn merge_cmd(a: MergeArgs) -> Result<u8, TsfcError> {
    let values = a
        .parts
        .iter()
        .map(|p| read_json::<serde_json::Value>(p, "JSON"))
        .collect::<Result<Vec<_>, _>>()?;
    // Typed from the values already read: each file is read once.
    fn typed<T: serde::de::DeserializeOwned>(
        values: Vec<serde_json::Value>,
        paths: &[PathBuf],
        what: &str,
    ) -> Result<Vec<T>, TsfcError> {
        values
            .into_iter()
            .zip(paths)
            .map(|(v, p)| serde_json::from_value(v).map_err(|e| not_json_of(p, what, e)))
            .collect()
    }
    if values.iter().all(|v| v["config"].get("axes").is_some()) {
        let parts: Vec<crate::map::MapResult> = typed(values, &a.parts, "a tsfc map result")?;
        let merged = crate::map::MapResult::merge(parts)?;
        write_map(&merged, Some(&a.output))?;
        return Ok(exit::OK);
    }
    let parts: Vec<crate::sweep::SweepResult> = typed(values, &a.parts, "a tsfc sweep result")?;
    let merged = crate::sweep::SweepResult::merge(parts)?;
    write_sweep(&merged, Some(&a.output))?;
    Ok(sweep_exit(&merged, a.fail_on_unstable))
}

fn write_sweep(r: &crate::sweep::SweepResult, dir: Option<&std::path::Path>) -> Result<(), TsfcError> {
    use crate::sweep;
    print!("{}", sweep::table(r));
    let count = |v: sweep::PointVerdict| r.points.iter().filter(|p| p.verdict == v).count();
    println!(
        "{} points: {} stable (certified), {} unstable, {} inconclusive, {} without a verified design{}",
        r.points.len(),
        count(sweep::PointVerdict::Stable),
        count(sweep::PointVerdict::Unstable),
        count(sweep::PointVerdict::Inconclusive),
        count(sweep::PointVerdict::NoDesign),
        r.shard
            .map(|[k, n]| format!(" (shard {k}/{n} of {} grid points)", r.grid_points))
            .unwrap_or_default()
    );
    match dir {
        Some(dir) => write_grid_outputs(dir, "sweep", r.shard, json_string(r)?, sweep::csv(r), || sweep::svg(r)),
        None => Ok(()),
    }
}

/// Writes `<kind>.json/.csv/.svg` (or `<kind>-shard-k-of-N.json/.csv` for a partial result,
/// which gets no plot) into `dir`, each atomically.
fn write_grid_outputs(
    dir: &std::path::Path,
    kind: &str,
    shard: Option<[usize; 2]>,
    json: String,
    csv: String,
    svg: impl FnOnce() -> Result<String, TsfcError>,
) -> Result<(), TsfcError> {
    std::fs::create_dir_all(dir).map_err(|source| TsfcError::Write {
        file: dir.to_path_buf(),
        source,
    })?;
    let stem = match shard {
        Some([k, n]) => format!("{kind}-shard-{k}-of-{n}"),
        None => kind.to_string(),
    };
    io::write_atomic(&dir.join(format!("{stem}.json")), json.as_bytes())?;
    io::write_atomic(&dir.join(format!("{stem}.csv")), csv.as_bytes())?;
    if shard.is_none() {
        io::write_atomic(&dir.join(format!("{kind}.svg")), svg()?.as_bytes())?;
    }
    println!("written to {}", dir.display());
    Ok(())
}

fn sweep_exit(r: &crate::sweep::SweepResult, fail_on_unstable: bool) -> u8 {
    let unstable = r.points.iter().any(|p| {
        p.verdict == crate::sweep::PointVerdict::Unstable
            || p.simulation.as_ref().is_some_and(|s| s.diverged_at.is_some())
    });
    if fail_on_unstable && unstable {
        exit::NEGATIVE
    } else {
        exit::OK
    }
}

fn print_synth_summary(r: &ResultsFile) {
    println!("spec {} ({})", r.spec.file, r.spec.name);
    for d in &r.designs {
        print_design(d);
    }
    let ok = r.designs.iter().filter(|d| d.feasible).count();
    println!("{ok}/{} designs feasible and verified", r.designs.len());
}

fn print_design(d: &DesignResult) {
    let mut settings: Vec<String> = d.settings.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    if let Some(r) = &d.relaxation {
        settings.push(format!("relaxation = {r}"));
    }
    println!();
    println!(
        "design {}: {}{} on {} ({} states, {} inputs, {} rules, {}{})",
        d.name,
        d.theorem,
        if settings.is_empty() {
            String::new()
        } else {
            format!(" [{}]", settings.join(", "))
        },
        d.subsystem,
        d.states.len(),
        d.inputs.len(),
        d.model.rules,
        d.time,
        match (d.period, &d.discretization) {
            (Some(t), Some(m)) => format!(", T = {t} s, {m}"),
            _ => String::new(),
        }
    );
    let m = &d.model;
    println!(
        "  model: exact to {:.1e} (relative) at {} random points; redundant premises: {}{}{}",
        m.exactness_max_rel_error,
        m.exactness_points,
        if m.redundant_premises.is_empty() {
            "none".to_string()
        } else {
            m.redundant_premises.join(", ")
        },
        if m.integral_outputs.is_empty() {
            String::new()
        } else {
            format!("; integral action on {}", m.integral_outputs.join(", "))
        },
        m.zoh_blend_error
            .map(|e| format!("; ZOH blend error {e:.1e}"))
            .unwrap_or_default()
    );
    if let Some(c) = &d.compensation {
        println!(
            "  compensation: {} matched by B (residual {:.1e}): {}",
            c.external.join(", "),
            c.max_residual,
            c.law
        );
    }
    let s = &d.solver;
    println!(
        "  solver: {} {} after {} iterations in {:.1} ms ({} LMIs, {} variables{})",
        s.name,
        s.status,
        s.iterations,
        s.solve_time_s * 1e3,
        s.lmis,
        s.variables,
        if s.pairs_dropped > 0 {
            format!(
                "; {} pair conditions implied by the common B and dropped",
                s.pairs_dropped
            )
        } else {
            String::new()
        }
    );
    if let Some(dc) = &d.decay {
        println!(
            "  decay: lambda = {:.4} (local poles in |z| < {:.4}, i.e. Re s < -{:.3}){}",
            dc.lambda,
            dc.radius,
            dc.alpha,
            match (dc.search_bracket, dc.search_solves) {
                (Some(b), Some(n)) => format!(
                    "; smallest feasible lambda in ({:.4}, {:.4}] after {n} solves",
                    b[0], b[1]
                ),
                _ => String::new(),
            }
        );
    }
    if let Some(mp) = &d.mpc {
        println!(
            "  mpc: gamma = {:.4e}, worst-case cost bound x0' P x0 = {:.4e}{}",
            mp.gamma,
            mp.cost_bound,
            mp.input_bound_imposed
                .as_ref()
                .map(|b| format!("; feedback bound |du| <= {b:?}"))
                .unwrap_or_default()
        );
    }
    match &d.verification {
        Some(v) => {
            println!(
                "  verification: {} — {} matrices rebuilt with faer; worst margin {:.3e} (relative {:.2e}) at \"{}\"",
                if v.passed { "passed" } else { "FAILED" },
                v.lmis_checked,
                v.worst_margin,
                v.worst_relative_margin,
                v.worst_label
            );
            if d.period.is_some() {
                println!(
                    "  poles: local loops spectral radius {:.4}; cross loops {:.4}",
                    v.max_local_radius, v.max_cross_radius
                );
            } else {
                println!(
                    "  poles: local loops max Re = {:.4}; cross loops max Re = {:.4}",
                    v.max_local_real, v.max_cross_real
                );
            }
            if let Some(rg) = &v.region {
                println!(
                    "  region ({}-plane disk, center {}, radius {:.4}): local poles {} (max |p - c|/r = {:.3}); cross poles {}",
                    rg.plane,
                    rg.center,
                    rg.radius,
                    if rg.local_poles_inside { "inside" } else { "OUTSIDE" },
                    rg.max_distance_ratio,
                    if rg.cross_poles_inside {
                        "inside"
                    } else {
                        "not all inside (not required)"
                    }
                );
            }
            for b in v.bounds.iter().filter(|b| !b.passed) {
                println!("  bound FAILED: {} = {:.4} > {:.4}", b.label, b.peak, b.bound);
            }
            if let Some(worst) = v
                .bounds
                .iter()
                .max_by(|a, b| (a.peak / a.bound).total_cmp(&(b.peak / b.bound)))
            {
                println!(
                    "  bounds: {} checked; tightest {} = {:.4} of {:.4}",
                    v.bounds.len(),
                    worst.label,
                    worst.peak,
                    worst.bound
                );
            }
        }
        None => println!("  verification: no candidate to verify"),
    }
    if let Some(l) = &d.lyapunov {
        println!("  certificate: {}", l.keys().cloned().collect::<Vec<_>>().join(", "));
    }
    for w in &d.warnings {
        println!("  warning: {w}");
    }
    println!("  verdict: {}", d.verdict.as_str().to_uppercase());
}

fn load_models(a: &ModelArgs) -> Result<Vec<TsModel>, TsfcError> {
    let spec = spec::load(&a.spec)?;
    let models = synth::models(&spec)?;
    match &a.subsystem {
        None => Ok(models),
        Some(name) => {
            let known: Vec<String> = models.iter().map(|m| m.subsystem.clone()).collect();
            let picked: Vec<TsModel> = models.into_iter().filter(|m| &m.subsystem == name).collect();
            if picked.is_empty() {
                return Err(TsfcError::Usage(format!(
                    "unknown subsystem '{name}'; the spec defines: {}",
                    known.join(", ")
                )));
            }
            Ok(picked)
        }
    }
}

fn corner_text(m: &TsModel, rule: usize) -> String {
    let r = &m.rules[rule - 1];
    if r.corner.is_empty() {
        return "(no premises)".into();
    }
    r.corner
        .iter()
        .map(|c| format!("{}={}", c.premise, if c.side == CornerSide::Hi { "hi" } else { "lo" }))
        .collect::<Vec<_>>()
        .join(" ")
}

#[derive(serde::Serialize)]
struct SubsystemControllability<'a> {
    subsystem: &'a str,
    states: &'a [String],
    inputs: &'a [String],
    all_controllable: bool,
    vertices: Vec<VertexControllability>,
}

fn controllability_cmd(a: ModelArgs) -> Result<u8, TsfcError> {
    let models = load_models(&a)?;
    let mut report = Vec::new();
    for m in &models {
        let vertices = controllability::check_model(m)?;
        report.push(SubsystemControllability {
            subsystem: &m.subsystem,
            states: &m.states,
            inputs: &m.inputs,
            all_controllable: vertices.iter().all(|v| v.controllable),
            vertices,
        });
    }
    if a.json {
        print!("{}", json_string(&report)?);
    } else {
        for (s, m) in report.iter().zip(&models) {
            println!(
                "subsystem {} (design model: {} states [{}], {} inputs, {} rules)",
                s.subsystem,
                s.states.len(),
                s.states.join(", "),
                s.inputs.len(),
                m.rules.len()
            );
            println!(
                "  {:<5} {:<34} {:>6} {:>11} {:>11} {:>11}  uncontrollable eigenvalues (PBH)",
                "rule", "corner", "rank", "sigma_min", "sigma_max", "rank tol"
            );
            for v in &s.vertices {
                let eig = if v.uncontrollable_eigenvalues.is_empty() {
                    "-".to_string()
                } else {
                    v.uncontrollable_eigenvalues
                        .iter()
                        .map(|e| format!("{:.4}{:+.4}i", e[0], e[1]))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                println!(
                    "  {:<5} {:<34} {:>6} {:>11.3e} {:>11.3e} {:>11.3e}  {}",
                    v.rule,
                    corner_text(m, v.rule),
                    format!("{}/{}", v.rank, v.states),
                    v.sigma_min,
                    v.sigma_max,
                    v.rank_tolerance,
                    eig
                );
            }
            println!(
                "  {}",
                if s.all_controllable {
                    "all vertices controllable"
                } else {
                    "SOME VERTICES UNCONTROLLABLE"
                }
            );
            println!(
                "  (PBH: an eigenvalue is uncontrollable when the smallest singular value of [A - lambda I, B] is at most 1e-9 (1 + max|A|, |B|))"
            );
        }
    }
    Ok(if report.iter().all(|s| s.all_controllable) {
        exit::OK
    } else {
        exit::NEGATIVE
    })
}

#[derive(serde::Serialize)]
struct ModelReport<'a> {
    subsystem: &'a str,
    states: &'a [String],
    inputs: &'a [String],
    premises: &'a [crate::model::PremiseBounds],
    exactness: &'a crate::model::sector::Exactness,
    redundant_premises: &'a [String],
    common_b: bool,
    time: &'static str,
    period: Option<f64>,
    zoh_blend_error: Option<f64>,
    /// Γ_i per rule when G is matched (null without G or when unmatched).
    compensation_gammas: Option<Vec<crate::results::Rows>>,
    compensation_residual: Option<f64>,
    rules: Vec<crate::results::RuleResult>,
}

fn model_cmd(a: ModelArgs) -> Result<u8, TsfcError> {
    let models = load_models(&a)?;
    let reports: Vec<ModelReport> = models
        .iter()
        .map(|m| ModelReport {
            subsystem: &m.subsystem,
            states: &m.states,
            inputs: &m.inputs,
            premises: &m.premises,
            exactness: &m.exactness,
            redundant_premises: &m.redundant_premises,
            common_b: m.common_b(),
            time: m.time.as_str(),
            period: m.time.period(),
            zoh_blend_error: m.zoh_blend_error,
            compensation_gammas: m
                .compensation
                .as_ref()
                .and_then(|c| c.gammas.as_ref())
                .map(|g| g.iter().map(|x| crate::linalg::to_rows(x.as_ref())).collect()),
            compensation_residual: m.compensation.as_ref().map(|c| c.max_residual),
            rules: m
                .rules
                .iter()
                .map(|r| crate::results::RuleResult {
                    index: r.index,
                    corner: r.corner.iter().map(|c| (c.premise.clone(), c.value)).collect(),
                    corner_side: r
                        .corner
                        .iter()
                        .map(|c| (c.premise.clone(), format!("{:?}", c.side).to_lowercase()))
                        .collect(),
                    a: crate::linalg::to_rows(r.a.as_ref()),
                    b: crate::linalg::to_rows(r.b.as_ref()),
                    k: None,
                })
                .collect(),
        })
        .collect();
    if a.json {
        print!("{}", json_string(&reports)?);
        return Ok(exit::OK);
    }
    for (r, m) in reports.iter().zip(&models) {
        println!(
            "subsystem {}: {} states, {} inputs, {} rules",
            r.subsystem,
            r.states.len(),
            r.inputs.len(),
            m.rules.len()
        );
        for p in r.premises {
            println!("  premise {} = {} in [{}, {}]", p.name, p.expr, p.lo, p.hi);
        }
        println!(
            "  exactness: max relative error {:.1e} at {} random points (tolerance {:.0e})",
            r.exactness.max_rel_error, r.exactness.points, r.exactness.tolerance
        );
        println!(
            "  redundant premises: {}",
            if r.redundant_premises.is_empty() {
                "none".into()
            } else {
                r.redundant_premises.join(", ")
            }
        );
        println!(
            "  common B: {}",
            if r.common_b {
                "yes (pair conditions are implied)"
            } else {
                "no"
            }
        );
        match r.period {
            Some(t) => println!(
                "  time: discrete, T = {t} s{}",
                r.zoh_blend_error
                    .map(|e| format!(", ZOH blend error {e:.1e}"))
                    .unwrap_or_default()
            ),
            None => println!("  time: continuous"),
        }
        if let Some(c) = &m.compensation {
            match c.unmatched_rule {
                None => println!(
                    "  external input: matched by B (Gamma per rule in --json; residual {:.1e})",
                    c.max_residual
                ),
                Some(rule) => println!(
                    "  external input: NOT matched by B at rule {rule} (residual {:.1e}): designs will be refused",
                    c.max_residual
                ),
            }
        }
        for rule in &m.rules {
            println!("  rule {} [{}]", rule.index, corner_text(m, rule.index));
            for (name, mat) in [("A", &rule.a), ("B", &rule.b)] {
                for i in 0..mat.nrows() {
                    let row: Vec<String> = (0..mat.ncols()).map(|j| format!("{:>10.4}", mat[(i, j)])).collect();
                    println!(
                        "    {}{}",
                        if i == 0 { format!("{name} = ") } else { "    ".into() },
                        row.join(" ")
                    );
                }
            }
        }
    }
    Ok(exit::OK)
}
