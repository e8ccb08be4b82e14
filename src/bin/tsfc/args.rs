//! The command line: clap types only. Every flag has help; `-o/--output` names an output
//! file or folder everywhere; `--json` prints the command's result as JSON on stdout.
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

const AFTER_HELP: &str = "Exit codes:
  0  every requested design is feasible and independently verified (synth, codegen; verify:
     every design the results file claims verified still verifies from its own matrices),
     every vertex is controllable (check-controllability), every simulated run stayed
     bounded and met its gates (simulate: tolerances, settling, saturation time), the TS
     models match inside their boxes (validate); sweep-ts, map, merge, model, rules,
     completions, man done
  1  some design is infeasible, inconclusive or failed verification (also when simulate or
     codegen is asked to use it; verify: a claimed design fails, or none is claimed); or
     some vertex is uncontrollable; or a simulated run diverged, contradicted its
     certificate or missed a tolerance, settling or saturation gate; or validate found a
     mismatch or compared nothing; or (sweep-ts/merge --fail-on-unstable) some point is
     unstable or its simulation diverged
  2  bad input (malformed spec or results file, unknown key or name, wrong dimensions,
     numbers beyond 1e15, work beyond --max-rows/--max-steps, ...) or an internal failure
  3  simulate: the ODE integrator itself failed (not a verdict on the loop)";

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
    /// Re-verify a results file independently, from its own matrices.
    Verify(VerifyArgs),
    /// Print a shell completion script on stdout.
    Completions(CompletionsArgs),
    /// Print the man page (roff) on stdout.
    Man,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum IntegratorArg {
    Auto,
    Rk4,
    Tsit45,
    Esdirk34,
}

impl From<IntegratorArg> for tsfc::spec::IntegratorChoice {
    fn from(a: IntegratorArg) -> Self {
        match a {
            IntegratorArg::Auto => Self::Auto,
            IntegratorArg::Rk4 => Self::Rk4,
            IntegratorArg::Tsit45 => Self::Tsit45,
            IntegratorArg::Esdirk34 => Self::Esdirk34,
        }
    }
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
    /// Host step (s) for the integral state of a continuous design with integral action.
    #[arg(long)]
    pub period: Option<f64>,
    /// Refuse a design whose plant or settings are not those this spec states (`verify --spec`).
    #[arg(long, value_name = "SPEC")]
    pub spec: Option<PathBuf>,
    /// Print what was generated (files, flops, constant bytes) as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, clap::Args)]
pub struct VerifyArgs {
    /// Results JSON written by `tsfc synth -o` (on this machine or another, or edited by hand).
    pub results: PathBuf,
    /// Also compare each design's plant (parameters, premises, every rule's corner and
    /// vertex matrices) with the TS model this spec builds, and the settings its certificate
    /// is re-checked with (alpha, input bounds, box, steps, MPC weights, lambda) with the
    /// spec's design; exit 1 when one differs. Without it the certificates are checked
    /// against the file's own plant and settings only.
    #[arg(long, value_name = "SPEC")]
    pub spec: Option<PathBuf>,
    /// Print every design's re-check as JSON on stdout.
    #[arg(long)]
    pub json: bool,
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
    #[arg(short, long, visible_alias = "out", value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// Print summary.json to stdout instead of the metrics table.
    #[arg(long)]
    pub json: bool,
    /// Integrator, instead of the scenario's `integrator` (auto: tsit45, or esdirk34 for a
    /// loop that is stiff at the start).
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// Relative tolerance of the adaptive integrators, instead of the scenario's `rtol`.
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of the adaptive integrators, instead of the scenario's `atol`.
    #[arg(long)]
    pub atol: Option<f64>,
    /// Refuse a run that would record more rows than this (duration / output_step).
    #[arg(long, value_name = "N", default_value_t = tsfc::limits::MAX_ROWS)]
    pub max_rows: f64,
    /// Refuse a run that needs more integration steps than this (duration / step for rk4,
    /// duration / min(output_step, sampling period) otherwise).
    #[arg(long, value_name = "N", default_value_t = tsfc::limits::MAX_STEPS)]
    pub max_steps: f64,
    /// Require |OUTPUT - ref| <= TOL at the end of every reference segment (repeatable; adds
    /// to the scenario's `tolerances`); a run that misses it exits 1.
    #[arg(long = "tolerance", value_name = "OUTPUT=TOL", value_parser = parse_tolerance)]
    pub tolerances: Vec<(String, f64)>,
    /// Require every reference step to settle to 2 % before the next step (exit 1 otherwise).
    #[arg(long)]
    pub settle: bool,
    /// Allowed saturation time per run, s (exit 1 when a run saturates longer).
    #[arg(long, value_name = "SECONDS")]
    pub max_saturation: Option<f64>,
    /// Also plot these recorded signals (comma-separated time-series columns: states, inputs,
    /// cmd.U, ...) in signals.svg, one panel each (needs -o).
    #[arg(long, value_name = "NAME,...", value_delimiter = ',')]
    pub signals: Vec<String>,
    /// Worker threads: one run each, and the online MPC steps due at the same sample
    /// (default: all cores); the results do not depend on it.
    #[arg(long, value_parser = parse_threads)]
    pub threads: Option<usize>,
}

/// A thread count from 1 to [`tsfc::limits::MAX_THREADS`].
fn parse_threads(s: &str) -> Result<usize, String> {
    let max = tsfc::limits::MAX_THREADS;
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(format!("expected a thread count from 1 to {max}, got '{s}'")),
    }
}

/// `OUTPUT=TOL` with a finite TOL > 0.
fn parse_tolerance(s: &str) -> Result<(String, f64), String> {
    let (name, v) = s
        .split_once('=')
        .ok_or_else(|| format!("expected OUTPUT=TOL, got '{s}'"))?;
    let tol: f64 = v.trim().parse().map_err(|_| format!("'{v}' is not a number"))?;
    if !(tol.is_finite() && tol > 0.0) {
        return Err(format!("the tolerance must be a finite number > 0, got {tol}"));
    }
    Ok((name.trim().to_string(), tol))
}

#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// Plant spec (TOML).
    pub spec: PathBuf,
    /// Only these subsystems (repeatable); default: all with a state-dependent model.
    #[arg(long = "subsystem", value_name = "NAME")]
    pub subsystems: Vec<String>,
    /// Simulated time (s) (number of steps for subsystems written in discrete form).
    #[arg(long, default_value_t = 2.0)]
    pub duration: f64,
    /// RK4 step (s).
    #[arg(long, default_value_t = 1e-3)]
    pub step: f64,
    /// Random inputs are uniform in +-AMP, redrawn every --hold seconds.
    #[arg(long, default_value_t = 0.01)]
    pub input_amp: f64,
    /// How long each random input value is held (s).
    #[arg(long, default_value_t = 0.05)]
    pub hold: f64,
    /// Other signals the premises read: uniform within the premise's bounds, else +-AMP.
    #[arg(long, default_value_t = 0.5)]
    pub signal_amp: f64,
    /// Largest relative error accepted inside the premise bounds.
    #[arg(long, default_value_t = 1e-9)]
    pub tolerance: f64,
    /// Refuse a comparison that needs more RK4 steps than this (duration / step).
    #[arg(long, value_name = "N", default_value_t = tsfc::limits::MAX_STEPS)]
    pub max_steps: f64,
    /// A subsystem compared for less time than this inside its premise bounds fails (s;
    /// steps for subsystems written in discrete form).
    #[arg(long, default_value_t = 0.2)]
    pub min_time: f64,
    /// Also compare each TS model with this `[plants.*]` ODE (its modeling error is reported).
    #[arg(long, value_name = "NAME")]
    pub plant: Option<String>,
    /// Seed of the random inputs and signals (the same seed gives the same run).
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
    #[command(flatten)]
    pub grid: GridArgs,
    /// Print the map result as JSON on stdout instead of the text map.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Plant spec (TOML).
    pub spec: PathBuf,
    /// The discrete design to judge.
    #[arg(long)]
    pub design: String,
    /// Design periods T_d: START:END:STEP (inclusive), a value, or a comma list (s).
    #[arg(long, value_name = "GRID")]
    pub design_periods: String,
    /// Actual periods T_a the gains run at (same forms); default: the spec's period.
    #[arg(long, value_name = "GRID")]
    pub actual_periods: Option<String>,
    /// How the true plant is sampled at T_a.
    #[arg(long, value_enum, default_value_t = EvalArg::Zoh)]
    pub eval: EvalArg,
    /// Put the spec's actuator lag (subsystems.X.actuator) in the loop.
    #[arg(long)]
    pub actuator: bool,
    #[command(flatten)]
    pub grid: GridArgs,
    /// Exit 1 if any grid point is unstable (for CI); with --simulate also if a simulation diverged.
    #[arg(long)]
    pub fail_on_unstable: bool,
    /// Also simulate this scenario ([scenarios.NAME]) on the nonlinear plant at every point:
    /// the design's gains from T_d sampled at T_a, in the first run that uses the design.
    #[arg(long, value_name = "SCENARIO")]
    pub simulate: Option<String>,
    /// Print the sweep result as JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum EvalArg {
    Zoh,
    Euler,
}

#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// Partial results (sweep-shard-*.json or map-shard-*.json).
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// Output folder for the merged JSON, CSV and SVG.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Exit 1 if any grid point is unstable.
    #[arg(long)]
    pub fail_on_unstable: bool,
    /// Print the merged result as JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum KktArg {
    Faer,
    Qdldl,
}

/// Which SDP solver designs use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SolverArg {
    // tsfc's dense interior-point method, Clarabel when it does not converge, claims
    // infeasibility or its answer does not verify (plain comments: variant docs would turn
    // clap's help into the long layout)
    Auto,
    // Clarabel only
    Clarabel,
    // tsfc's dense interior-point method only
    Ipm,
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
    /// SDP solver: auto (tsfc-ipm, Clarabel as fallback), clarabel or ipm.
    #[arg(long, value_enum, default_value_t = SolverArg::Auto)]
    pub solver: SolverArg,
    /// Sparse KKT factorization inside Clarabel.
    #[arg(long, value_enum, default_value_t = KktArg::Faer)]
    pub kkt: KktArg,
    /// Print the results JSON to stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Show Clarabel's iteration log (on stderr) where Clarabel runs (--solver clarabel, or a fallback).
    #[arg(long)]
    pub solver_log: bool,
    /// Also write every SDP solved, per design (DESIGN.sdp.json), into this folder, for the
    /// peer benchmark (each design is solved once more on its own for it).
    #[arg(long, value_name = "DIR")]
    pub export_sdp: Option<PathBuf>,
    /// Largest rule count of a designed subsystem (the pair conditions grow with its square).
    #[arg(long, value_name = "N", default_value_t = tsfc::limits::MAX_DESIGN_RULES)]
    pub max_rules: usize,
    /// What the results file keeps of the cross loops A_i - B_i K_j (i != j): their largest
    /// real part and modulus and the least stable loop, or also every loop's poles.
    #[arg(long, value_enum, default_value_t = CrossLoopsArg::Summary)]
    pub cross_loops: CrossLoopsArg,
    /// Worker threads, one design each, and the iterations of a large design (default: all
    /// cores); the results do not depend on it.
    #[arg(long, value_parser = parse_threads)]
    pub threads: Option<usize>,
}

/// `--cross-loops`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum CrossLoopsArg {
    Summary,
    Full,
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

#[derive(Debug, clap::Args)]
pub struct CompletionsArgs {
    /// The shell to complete for.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

/// How a grid run (sweep-ts, map) is spread and where it writes.
#[derive(Debug, clap::Args)]
pub struct GridArgs {
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = parse_threads)]
    pub threads: Option<usize>,
    /// Run only slice k of N of the grid (deterministic) and write a partial result.
    #[arg(long, value_name = "k/N")]
    pub shard: Option<String>,
    /// Output folder for the JSON, CSV and SVG (`sweep.*` or `map.*`; written atomically).
    #[arg(short, long, value_name = "DIR")]
    pub output: Option<PathBuf>,
}
