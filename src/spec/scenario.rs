//! Simulation parts of a spec: `[plants.*]` (explicit nonlinear ODE models, e.g. the full
//! rigid body of thesis Annex A), `[actuators.*]` (rotor chains, theory.md §2) and
//! `[scenarios.*]` (duration, initial state, reference steps, which designs drive the loop).
use super::raw::{SMatrix, SValue};
use super::{Ctx, DesignSpec, TimeDomain};
use crate::error::Result;
use crate::expr::Expr;
use indexmap::IndexMap;
use serde::Deserialize;
use std::collections::HashSet;
use toml::Spanned;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPlant {
    pub description: Option<String>,
    pub states: Vec<Spanned<String>>,
    /// Derived signals, evaluated in order before the dynamics (e.g. Euler rates from body rates).
    #[serde(default)]
    pub signals: IndexMap<String, Spanned<String>>,
    /// One derivative expression per state.
    pub dynamics: IndexMap<String, Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRotors {
    pub speeds: Vec<Spanned<String>>,
    pub inputs: Vec<Spanned<String>>,
    pub mix: SMatrix,
    pub lag: SValue,
    pub gain: Option<SValue>,
    pub precompensate: Option<bool>,
    #[serde(default)]
    pub limits: IndexMap<String, Spanned<Vec<SValue>>>,
    #[serde(default)]
    pub signals: IndexMap<String, Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    pub description: Option<String>,
    pub duration: SValue,
    pub plant: Spanned<toml::Value>,
    #[serde(default)]
    pub initial: IndexMap<String, SValue>,
    #[serde(default)]
    pub references: IndexMap<String, Spanned<Vec<Vec<SValue>>>>,
    pub actuator: Option<Spanned<String>>,
    #[serde(default)]
    pub external: IndexMap<String, SValue>,
    #[serde(default)]
    pub input_limits: IndexMap<String, Spanned<Vec<SValue>>>,
    #[serde(default)]
    pub feedforward: IndexMap<String, SValue>,
    pub step: Option<SValue>,
    pub output_step: Option<SValue>,
    pub divergence: Option<SValue>,
    pub integrator: Option<Spanned<String>>,
    pub rtol: Option<SValue>,
    pub atol: Option<SValue>,
    pub anti_windup: Option<bool>,
    pub measured_actuator: Option<bool>,
    #[serde(default)]
    pub tolerances: IndexMap<String, SValue>,
    pub settle: Option<bool>,
    pub max_saturation: Option<SValue>,
    pub runs: Spanned<Vec<RawRun>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRun {
    pub label: Spanned<String>,
    pub designs: Vec<Spanned<String>>,
    pub online: Option<bool>,
    pub online_solver: Option<Spanned<String>>,
    /// Run a discrete design's gains at another sampling period (thesis Remark 4.1).
    #[serde(default)]
    pub periods: IndexMap<String, SValue>,
}

/// An explicit nonlinear plant `xdot = f(x, u, w)` written as expressions.
#[derive(Debug, Clone)]
pub struct PlantModel {
    /// The plant's name.
    pub name: String,
    /// Its description.
    pub description: Option<String>,
    /// Its states.
    pub states: Vec<String>,
    /// Derived signals and their expressions.
    pub signals: Vec<(String, Expr)>,
    /// `ẋ_k` per state.
    pub dynamics: Vec<Expr>,
}

/// Rotor chain (theory.md §2): commanded inputs → rotor speeds by inverting `U = mix · Ω²`
/// (negative squares clamped at 0) → first-order motor lag `gain / (lag s + 1)` per rotor →
/// the inputs and external signals the plant sees.
#[derive(Debug, Clone)]
pub struct RotorChain {
    /// The chain's name.
    pub name: String,
    /// Rotor speed signal names.
    pub speeds: Vec<String>,
    /// Indices into `Spec::inputs`, one per row of `mix`.
    pub inputs: Vec<usize>,
    /// `U = mix · Ω²`, inputs × speeds.
    pub mix: Vec<Vec<f64>>,
    /// Motor time constant (s).
    pub lag: f64,
    /// Motor gain.
    pub gain: f64,
    /// Divide the commanded speeds by `gain` so that the steady state is the command.
    pub precompensate: bool,
    /// `(input index, lo, hi)` clamps on the commanded inputs (e.g. total thrust ≤ 10 N).
    pub limits: Vec<(usize, f64, f64)>,
    /// External signals computed from the actual speeds: `(index into Spec::external, expr)`.
    pub signals: Vec<(usize, Expr)>,
}

/// Which plant a scenario integrates.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantChoice {
    /// The state-dependent models of these subsystems (indices into `Spec::subsystems`).
    Subsystems(Vec<usize>),
    /// An explicit `[plants.*]` model (index into `Spec::plants`).
    Model(usize),
}

/// Reference steps of one signal.
#[derive(Debug, Clone)]
pub struct Reference {
    /// The signal.
    pub signal: String,
    /// `(time, value)` steps in increasing time; the reference is 0 before the first.
    pub steps: Vec<(f64, f64)>,
}

impl Reference {
    /// The reference at time `t` (0 before the first step).
    pub fn value(&self, t: f64) -> f64 {
        self.steps
            .iter()
            .take_while(|(ts, _)| *ts <= t)
            .last()
            .map_or(0.0, |s| s.1)
    }
}

/// The solver of the online MPC steps (`online_solver` of a run).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum OnlineSolver {
    /// tsfc's warm-started interior-point solver (`lmi::ipm`); a step whose answer fails
    /// verification is solved again from a cold start, then by Clarabel.
    #[default]
    Ipm,
    /// Clarabel for every step.
    Clarabel,
}

/// How `simulate` and `validate` integrate a scenario (`integrator` key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum IntegratorChoice {
    /// `tsit45`, unless the closed loop at the start is stiff for it: then `esdirk34`
    /// (the test and the method that ran are in the run's `integration` record).
    #[default]
    Auto,
    /// Classical Runge–Kutta at the scenario's `step`, halved per interval while a
    /// step-doubling estimate exceeds `rtol` (tsfc's integrator before 0.4; kept for
    /// comparison).
    Rk4,
    /// Tsitouras 5(4), explicit, error-controlled (diffsol).
    Tsit45,
    /// ESDIRK 3(4), L-stable implicit, error-controlled (diffsol): for stiff loops.
    Esdirk34,
}

impl std::str::FromStr for IntegratorChoice {
    type Err = String;
    /// The spec's and the command line's names (`auto`, `rk4`, `tsit45`, `esdirk34`).
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "auto" => Ok(IntegratorChoice::Auto),
            "rk4" => Ok(IntegratorChoice::Rk4),
            "tsit45" => Ok(IntegratorChoice::Tsit45),
            "esdirk34" => Ok(IntegratorChoice::Esdirk34),
            other => Err(format!(
                "unknown integrator '{other}' (expected \"auto\", \"rk4\", \"tsit45\" or \"esdirk34\")"
            )),
        }
    }
}

/// Integrator settings of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Integration {
    /// The method.
    pub method: IntegratorChoice,
    /// Relative tolerance of the local error.
    pub rtol: f64,
    /// Absolute tolerance of the local error.
    pub atol: f64,
}

/// Integrator tolerances must lie in this range (below it, rounding dominates the local
/// error; above it, the error control controls nothing).
pub const MIN_TOLERANCE: f64 = 1e-14;
/// The loosest integrator tolerance accepted.
pub const MAX_TOLERANCE: f64 = 0.1;

impl Default for Integration {
    fn default() -> Self {
        Integration {
            method: IntegratorChoice::Auto,
            rtol: 1e-6,
            atol: 1e-9,
        }
    }
}

/// One run of a scenario.
#[derive(Debug, Clone)]
pub struct Run {
    /// Its label.
    pub label: String,
    /// Indices into `Spec::designs`.
    pub designs: Vec<usize>,
    /// Feng MPC designs solve one SDP per sample (theory.md §7 online) instead of fixed gains.
    pub online: bool,
    /// Which solver the online steps use.
    pub online_solver: OnlineSolver,
    /// `(position in designs, period)`: the design's gains sampled at this period instead of
    /// its own (gains computed for one period, run at another: thesis Remark 4.1).
    pub periods: Vec<(usize, f64)>,
}

/// A `[scenarios.NAME]` table.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Its name.
    pub name: String,
    /// Its description.
    pub description: Option<String>,
    /// Simulated time (s).
    pub duration: f64,
    /// The plant.
    pub plant: PlantChoice,
    /// Initial values of plant states.
    pub initial: Vec<(String, f64)>,
    /// Reference steps.
    pub references: Vec<Reference>,
    /// Index into `Spec::actuators`.
    pub actuator: Option<usize>,
    /// Constant external signals `(index into Spec::external, value)` not produced by the actuator.
    pub external: Vec<(usize, f64)>,
    /// Clamps on the plant inputs when there is no actuator chain: `(input index, lo, hi)`.
    pub input_limits: Vec<(usize, f64, f64)>,
    /// Constant feedforward per input, replacing the equilibrium feedforward.
    pub feedforward: Vec<(usize, f64)>,
    /// Integration step of `rk4`, and the first step tried by the adaptive methods, s.
    pub step: f64,
    /// The integrator and its tolerances.
    pub integration: Integration,
    /// Interval of the recorded time series, s.
    pub output_step: f64,
    /// A run is declared diverged when any plant state exceeds this in magnitude.
    pub divergence: f64,
    /// Conditional integration: integral states hold while their controller's inputs are
    /// saturated (input limits, rotor clamps, MPC input bounds).
    pub anti_windup: bool,
    /// Controllers whose design model contains the actuator (theory.md §11) read its outputs
    /// measured on the plant (the rotor chain's applied inputs) instead of estimating them.
    pub measured_actuator: bool,
    /// What every run must achieve for `simulate` to exit 0.
    pub requirements: super::Requirements,
    /// The runs.
    pub runs: Vec<Run>,
}

impl Ctx<'_> {
    fn expr_in(&self, key: &str, s: &Spanned<String>, known: &dyn Fn(&str) -> bool, what: &str) -> Result<Expr> {
        let e = Expr::parse(s.get_ref()).map_err(|m| {
            self.err(
                key,
                Some(s.span()),
                format!("cannot parse expression '{}': {m}", s.get_ref()),
            )
        })?;
        if let Some(n) = e.names().iter().find(|n| !known(n)) {
            return Err(self.err(
                key,
                Some(s.span()),
                format!("unknown name '{n}' in '{}'; expected {what}", s.get_ref()),
            ));
        }
        Ok(e)
    }

    pub(super) fn plant(
        &self,
        name: &str,
        rp: &RawPlant,
        params: &IndexMap<String, f64>,
        inputs: &[String],
        external: &[String],
    ) -> Result<PlantModel> {
        let key = format!("plants.{name}");
        let mut seen = HashSet::new();
        let mut states = Vec::new();
        for (i, s) in rp.states.iter().enumerate() {
            let k = format!("{key}.states[{i}]");
            self.check_identifier(&k, s.span(), s.get_ref())?;
            if params.contains_key(s.get_ref()) || inputs.contains(s.get_ref()) || external.contains(s.get_ref()) {
                return Err(self.err(
                    &k,
                    Some(s.span()),
                    format!("'{}' is already a parameter, input or external signal", s.get_ref()),
                ));
            }
            if !seen.insert(s.get_ref().clone()) {
                return Err(self.err(&k, Some(s.span()), format!("'{}' is listed twice", s.get_ref())));
            }
            states.push(s.get_ref().clone());
        }
        if states.is_empty() {
            return Err(self.err(format!("{key}.states"), None, "at least one state is required"));
        }
        let mut signals: Vec<(String, Expr)> = Vec::new();
        for (sname, text) in &rp.signals {
            let k = format!("{key}.signals.{sname}");
            self.check_identifier(&k, text.span(), sname)?;
            if seen.contains(sname) || params.contains_key(sname) || inputs.contains(sname) || external.contains(sname)
            {
                return Err(self.err(&k, Some(text.span()), format!("'{sname}' is already defined")));
            }
            // Not inputs: controllers read these signals to compute the inputs.
            let known = |n: &str| {
                params.contains_key(n)
                    || states.iter().any(|s| s == n)
                    || signals.iter().any(|(s, _)| s == n)
                    || external.iter().any(|s| s == n)
            };
            let e = self.expr_in(
                &k,
                text,
                &known,
                "a parameter, a plant state, an earlier signal or an external signal",
            )?;
            seen.insert(sname.clone());
            signals.push((sname.clone(), e));
        }
        let mut dynamics = Vec::new();
        for s in &states {
            let k = format!("{key}.dynamics.{s}");
            let text = rp
                .dynamics
                .get(s)
                .ok_or_else(|| self.err(&k, None, format!("missing: every state needs its derivative (d{s}/dt)")))?;
            let known = |n: &str| {
                params.contains_key(n)
                    || seen.contains(n)
                    || inputs.iter().any(|s| s == n)
                    || external.iter().any(|s| s == n)
            };
            dynamics.push(self.expr_in(
                &k,
                text,
                &known,
                "a parameter, a plant state or signal, an input or an external signal",
            )?);
        }
        if let Some((extra, v)) = rp.dynamics.iter().find(|(k, _)| !states.contains(k)) {
            return Err(self.err(
                format!("{key}.dynamics.{extra}"),
                Some(v.span()),
                format!("'{extra}' is not a state of this plant ({})", states.join(", ")),
            ));
        }
        Ok(PlantModel {
            name: name.to_string(),
            description: rp.description.clone(),
            states,
            signals,
            dynamics,
        })
    }

    fn interval(&self, key: &str, v: &Spanned<Vec<SValue>>, params: &IndexMap<String, f64>) -> Result<(f64, f64)> {
        if v.get_ref().len() != 2 {
            return Err(self.err(
                key,
                Some(v.span()),
                format!("expected [lo, hi], got {} values", v.get_ref().len()),
            ));
        }
        let lo = self.number(&format!("{key}[0]"), &v.get_ref()[0], params)?;
        let hi = self.number(&format!("{key}[1]"), &v.get_ref()[1], params)?;
        if lo >= hi {
            return Err(self.err(key, Some(v.span()), format!("expected lo < hi, got [{lo}, {hi}]")));
        }
        Ok((lo, hi))
    }

    fn input_index(&self, key: &str, name: &str, span: std::ops::Range<usize>, inputs: &[String]) -> Result<usize> {
        inputs.iter().position(|s| s == name).ok_or_else(|| {
            self.err(
                key,
                Some(span),
                format!(
                    "unknown input '{name}'; expected one of signals.inputs: {}",
                    inputs.join(", ")
                ),
            )
        })
    }

    // Length: the rotor chain's keys checked in file order, one error message each.
    pub(super) fn rotors(
        &self,
        name: &str,
        rr: &RawRotors,
        params: &IndexMap<String, f64>,
        inputs: &[String],
        external: &[String],
    ) -> Result<RotorChain> {
        let key = format!("actuators.{name}");
        let mut speeds = Vec::new();
        for (i, s) in rr.speeds.iter().enumerate() {
            let k = format!("{key}.speeds[{i}]");
            self.check_identifier(&k, s.span(), s.get_ref())?;
            if speeds.contains(s.get_ref()) {
                return Err(self.err(&k, Some(s.span()), format!("'{}' is listed twice", s.get_ref())));
            }
            speeds.push(s.get_ref().clone());
        }
        let mut ins = Vec::new();
        for (i, s) in rr.inputs.iter().enumerate() {
            let idx = self.input_index(&format!("{key}.inputs[{i}]"), s.get_ref(), s.span(), inputs)?;
            if ins.contains(&idx) {
                return Err(self.err(format!("{key}.inputs[{i}]"), Some(s.span()), "listed twice"));
            }
            ins.push(idx);
        }
        let n = speeds.len();
        if n == 0 || ins.len() != n {
            return Err(self.err(
                format!("{key}.inputs"),
                None,
                format!(
                    "expected as many inputs as rotor speeds ({n}) so that the mix can be inverted, got {}",
                    ins.len()
                ),
            ));
        }
        let rows = rr.mix.get_ref();
        if rows.len() != n || rows.iter().any(|r| r.len() != n) {
            return Err(self.err(
                format!("{key}.mix"),
                Some(rr.mix.span()),
                format!("expected a {n}x{n} matrix (inputs x squared speeds)"),
            ));
        }
        let mix = rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r.iter()
                    .enumerate()
                    .map(|(j, v)| self.number(&format!("{key}.mix (row {}, column {})", i + 1, j + 1), v, params))
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        let m = faer::Mat::from_fn(n, n, |i, j| mix[i][j]);
        let sv = m
            .singular_values()
            .map_err(|_| self.err(format!("{key}.mix"), Some(rr.mix.span()), "SVD failed"))?;
        let (smax, smin) = (sv[0], sv[n - 1]);
        if smin.is_nan() || smin <= 1e-12 * smax {
            return Err(self.err(format!("{key}.mix"), Some(rr.mix.span()), format!("the mix matrix is singular (condition number {:.1e}); rotor speeds cannot be computed from the inputs", smax / smin)));
        }
        let lag = self.positive(&format!("{key}.lag"), &rr.lag, params, "the lag (time constant, s)")?;
        let gain = match &rr.gain {
            Some(g) => self.positive(&format!("{key}.gain"), g, params, "the gain")?,
            None => 1.0,
        };
        let mut limits = Vec::new();
        for (iname, v) in &rr.limits {
            let k = format!("{key}.limits.{iname}");
            let idx = self.input_index(&k, iname, v.span(), inputs)?;
            let (lo, hi) = self.interval(&k, v, params)?;
            limits.push((idx, lo, hi));
        }
        let mut signals = Vec::new();
        for (ename, text) in &rr.signals {
            let k = format!("{key}.signals.{ename}");
            let idx = external.iter().position(|s| s == ename).ok_or_else(|| {
                self.err(
                    &k,
                    Some(text.span()),
                    format!(
                        "'{ename}' is not an external signal (signals.external: {})",
                        external.join(", ")
                    ),
                )
            })?;
            let known = |n: &str| params.contains_key(n) || speeds.iter().any(|s| s == n);
            signals.push((idx, self.expr_in(&k, text, &known, "a parameter or a rotor speed")?));
        }
        Ok(RotorChain {
            name: name.to_string(),
            speeds,
            inputs: ins,
            mix,
            lag,
            gain,
            precompensate: rr.precompensate.unwrap_or(false),
            limits,
            signals,
        })
    }

    pub(super) fn scenario(&self, name: &str, rs: &RawScenario, env: &ScenarioEnv<'_>) -> Result<Scenario> {
        let sc = ScenarioParser {
            ctx: self,
            key: format!("scenarios.{name}"),
            env,
        };
        let duration = sc.positive(&format!("{}.duration", sc.key), &rs.duration, "the duration")?;
        let plant = sc.plant(rs)?;
        let (plant_states, plant_signals) = sc.plant_signals(&plant);
        let actuator = sc.actuator(rs)?;
        let (step, output_step, divergence) = sc.steps(rs, duration)?;
        Ok(Scenario {
            name: name.to_string(),
            description: rs.description.clone(),
            duration,
            plant,
            initial: sc.initial(rs, &plant_states)?,
            references: sc.references(rs, &plant_states, &plant_signals)?,
            actuator,
            external: sc.external(rs, actuator)?,
            input_limits: sc.input_limits(rs)?,
            feedforward: sc.feedforward(rs)?,
            step,
            integration: sc.integration(rs)?,
            output_step,
            divergence,
            anti_windup: rs.anti_windup.unwrap_or(false),
            measured_actuator: sc.measured_actuator(rs, actuator)?,
            requirements: sc.requirements(rs, &plant_states, &plant_signals)?,
            runs: sc.runs(rs)?,
        })
    }
}

/// What a scenario may refer to: the spec's signals, subsystems, designs, plants and
/// actuators, all validated already.
pub(super) struct ScenarioEnv<'a> {
    pub params: &'a IndexMap<String, f64>,
    pub inputs: &'a [String],
    pub external: &'a [String],
    pub subsystems: &'a [super::Subsystem],
    pub designs: &'a [DesignSpec],
    pub plants: &'a [PlantModel],
    pub actuators: &'a [RotorChain],
}

/// One `[scenarios.NAME]` table being validated, section by section.
struct ScenarioParser<'a> {
    ctx: &'a Ctx<'a>,
    key: String,
    env: &'a ScenarioEnv<'a>,
}

impl<'a> std::ops::Deref for ScenarioParser<'a> {
    type Target = ScenarioEnv<'a>;
    fn deref(&self) -> &ScenarioEnv<'a> {
        self.env
    }
}

impl ScenarioParser<'_> {
    fn positive(&self, key: &str, v: &SValue, what: &str) -> Result<f64> {
        self.ctx.positive(key, v, self.params, what)
    }

    /// `plant`: a `[plants.*]` name, or the subsystems whose models make up the plant (each
    /// state modeled exactly once).
    fn plant(&self, rs: &RawScenario) -> Result<PlantChoice> {
        let pk = format!("{}.plant", self.key);
        Ok(match rs.plant.get_ref() {
            toml::Value::String(s) => {
                let idx = self.plants.iter().position(|p| &p.name == s).ok_or_else(|| {
                    let known: Vec<&str> = self.plants.iter().map(|p| p.name.as_str()).collect();
                    self.ctx.err(
                        &pk,
                        Some(rs.plant.span()),
                        format!(
                            "unknown plant '{s}'; expected a [plants.*] name ({}) or a list of subsystems",
                            if known.is_empty() {
                                "none defined".into()
                            } else {
                                known.join(", ")
                            }
                        ),
                    )
                })?;
                PlantChoice::Model(idx)
            }
            toml::Value::Array(items) => {
                let mut idx = Vec::new();
                let mut covered: Vec<&str> = Vec::new();
                for it in items {
                    let s = it.as_str().ok_or_else(|| {
                        self.ctx
                            .err(&pk, Some(rs.plant.span()), "expected subsystem names (strings)")
                    })?;
                    let i = self.subsystems.iter().position(|x| x.name == s).ok_or_else(|| {
                        self.ctx
                            .err(&pk, Some(rs.plant.span()), format!("unknown subsystem '{s}'"))
                    })?;
                    let sub = &self.subsystems[i];
                    if sub.vertices.is_some() {
                        return Err(self.ctx.err(&pk, Some(rs.plant.span()), format!("subsystem '{s}' is given by explicit vertices: it has no state-dependent model to simulate")));
                    }
                    if let TimeDomain::Discrete { method: None, .. } = sub.time {
                        return Err(self.ctx.err(&pk, Some(rs.plant.span()), format!("subsystem '{s}' is written in discrete form: the plant must be continuous (use a continuous subsystem, or one with a discretization)")));
                    }
                    for st in &sub.states {
                        if covered.contains(&st.as_str()) {
                            return Err(self.ctx.err(
                                &pk,
                                Some(rs.plant.span()),
                                format!("state '{st}' is in two plant subsystems; each state needs exactly one model"),
                            ));
                        }
                        covered.push(st);
                    }
                    idx.push(i);
                }
                if idx.is_empty() {
                    return Err(self
                        .ctx
                        .err(&pk, Some(rs.plant.span()), "expected at least one subsystem"));
                }
                PlantChoice::Subsystems(idx)
            }
            _ => {
                return Err(self.ctx.err(
                    &pk,
                    Some(rs.plant.span()),
                    "expected a plant name or a list of subsystem names",
                ));
            }
        })
    }

    /// The plant's states and its derived signals (for references and initial values).
    fn plant_signals(&self, plant: &PlantChoice) -> (Vec<String>, Vec<String>) {
        match plant {
            PlantChoice::Model(i) => (
                self.plants[*i].states.clone(),
                self.plants[*i].signals.iter().map(|s| s.0.clone()).collect(),
            ),
            PlantChoice::Subsystems(v) => (
                v.iter().flat_map(|&i| self.subsystems[i].states.clone()).collect(),
                Vec::new(),
            ),
        }
    }

    fn initial(&self, rs: &RawScenario, plant_states: &[String]) -> Result<Vec<(String, f64)>> {
        let mut initial = Vec::new();
        for (s, v) in &rs.initial {
            let k = format!("{}.initial.{s}", self.key);
            if !plant_states.contains(s) {
                return Err(self.ctx.err(
                    &k,
                    Some(v.span()),
                    format!("'{s}' is not a state of the plant ({})", plant_states.join(", ")),
                ));
            }
            initial.push((s.clone(), self.ctx.number(&k, v, self.params)?));
        }
        Ok(initial)
    }

    /// Reference steps `[[time, value], ...]` per plant state or signal, times increasing.
    fn references(
        &self,
        rs: &RawScenario,
        plant_states: &[String],
        plant_signals: &[String],
    ) -> Result<Vec<Reference>> {
        let mut references = Vec::new();
        for (s, v) in &rs.references {
            let k = format!("{}.references.{s}", self.key);
            self.recorded_signal(&k, s, v.span(), plant_states, plant_signals)?;
            let mut steps = Vec::new();
            for (i, pair) in v.get_ref().iter().enumerate() {
                if pair.len() != 2 {
                    return Err(self
                        .ctx
                        .err(&k, Some(v.span()), format!("step {}: expected [time, value]", i + 1)));
                }
                let t = self.ctx.number(&format!("{k}[{i}][0]"), &pair[0], self.params)?;
                let val = self.ctx.number(&format!("{k}[{i}][1]"), &pair[1], self.params)?;
                if t < 0.0 || steps.last().is_some_and(|(tp, _): &(f64, f64)| t <= *tp) {
                    return Err(self.ctx.err(
                        &k,
                        Some(v.span()),
                        format!("step {}: times must be >= 0 and increasing", i + 1),
                    ));
                }
                steps.push((t, val));
            }
            references.push(Reference {
                signal: s.clone(),
                steps,
            });
        }
        Ok(references)
    }

    /// `s` is a plant state or a derived signal of the plant (what a run records).
    fn recorded_signal(
        &self,
        key: &str,
        s: &str,
        span: std::ops::Range<usize>,
        plant_states: &[String],
        plant_signals: &[String],
    ) -> Result<()> {
        if plant_states.iter().any(|p| p == s) || plant_signals.iter().any(|p| p == s) {
            return Ok(());
        }
        Err(self
            .ctx
            .err(key, Some(span), format!("'{s}' is not a plant state or signal")))
    }

    /// `tolerances = { y = tol }`, `settle = true`, `max_saturation = seconds`.
    fn requirements(
        &self,
        rs: &RawScenario,
        plant_states: &[String],
        plant_signals: &[String],
    ) -> Result<super::Requirements> {
        let mut tolerances = Vec::new();
        for (s, v) in &rs.tolerances {
            let k = format!("{}.tolerances.{s}", self.key);
            self.recorded_signal(&k, s, v.span(), plant_states, plant_signals)?;
            tolerances.push((s.clone(), self.positive(&k, v, "a tracking tolerance")?));
        }
        let max_saturation = match &rs.max_saturation {
            Some(v) => {
                let k = format!("{}.max_saturation", self.key);
                let x = self.ctx.number(&k, v, self.params)?;
                if x < 0.0 {
                    return Err(self
                        .ctx
                        .err(&k, Some(v.span()), format!("expected a time >= 0 (s), got {x}")));
                }
                Some(x)
            }
            None => None,
        };
        Ok(super::Requirements {
            tolerances,
            settle: rs.settle.unwrap_or(false),
            max_saturation,
        })
    }

    fn actuator(&self, rs: &RawScenario) -> Result<Option<usize>> {
        Ok(match &rs.actuator {
            None => None,
            Some(a) => Some(
                self.actuators
                    .iter()
                    .position(|x| &x.name == a.get_ref())
                    .ok_or_else(|| {
                        self.ctx.err(
                            format!("{}.actuator", self.key),
                            Some(a.span()),
                            format!("unknown actuator '{}'; expected an [actuators.*] name", a.get_ref()),
                        )
                    })?,
            ),
        })
    }

    /// `measured_actuator = true` needs an actuator chain whose outputs can be measured:
    /// without one the applied input is the clipped command itself (no lag to measure).
    fn measured_actuator(&self, rs: &RawScenario, actuator: Option<usize>) -> Result<bool> {
        let measured = rs.measured_actuator.unwrap_or(false);
        if measured && actuator.is_none() {
            return Err(self.ctx.err(
                format!("{}.measured_actuator", self.key),
                None,
                "measured_actuator = true needs the scenario's `actuator` (a rotor chain whose applied inputs are measured); without one the plant has no actuator output to measure".to_string(),
            ));
        }
        Ok(measured)
    }

    /// Constant external signals, except those the actuator computes.
    fn external(&self, rs: &RawScenario, actuator: Option<usize>) -> Result<Vec<(usize, f64)>> {
        let mut ext = Vec::new();
        for (s, v) in &rs.external {
            let k = format!("{}.external.{s}", self.key);
            let idx = self.external.iter().position(|e| e == s).ok_or_else(|| {
                self.ctx
                    .err(&k, Some(v.span()), format!("'{s}' is not an external signal"))
            })?;
            if let Some(a) = actuator
                && self.actuators[a].signals.iter().any(|(i, _)| *i == idx)
            {
                return Err(self.ctx.err(
                    &k,
                    Some(v.span()),
                    format!("'{s}' is computed by actuator '{}'", self.actuators[a].name),
                ));
            }
            ext.push((idx, self.ctx.number(&k, v, self.params)?));
        }
        Ok(ext)
    }

    fn input_limits(&self, rs: &RawScenario) -> Result<Vec<(usize, f64, f64)>> {
        let mut input_limits = Vec::new();
        for (s, v) in &rs.input_limits {
            let k = format!("{}.input_limits.{s}", self.key);
            let idx = self.ctx.input_index(&k, s, v.span(), self.inputs)?;
            let (lo, hi) = self.ctx.interval(&k, v, self.params)?;
            input_limits.push((idx, lo, hi));
        }
        Ok(input_limits)
    }

    fn feedforward(&self, rs: &RawScenario) -> Result<Vec<(usize, f64)>> {
        let mut feedforward = Vec::new();
        for (s, v) in &rs.feedforward {
            let k = format!("{}.feedforward.{s}", self.key);
            let idx = self.ctx.input_index(&k, s, v.span(), self.inputs)?;
            feedforward.push((idx, self.ctx.number(&k, v, self.params)?));
        }
        Ok(feedforward)
    }

    /// Integration step, output step and divergence limit (defaults 1e-3, 0.01, 1e3).
    fn steps(&self, rs: &RawScenario, duration: f64) -> Result<(f64, f64, f64)> {
        let step = match &rs.step {
            Some(v) => self.positive(&format!("{}.step", self.key), v, "the step")?,
            None => 1e-3,
        };
        let output_step = match &rs.output_step {
            Some(v) => self.positive(&format!("{}.output_step", self.key), v, "the output step")?,
            None => 0.01,
        };
        let divergence = match &rs.divergence {
            Some(v) => self.positive(&format!("{}.divergence", self.key), v, "the divergence limit")?,
            None => 1e3,
        };
        if step > duration || output_step > duration {
            return Err(self.ctx.err(
                format!("{}.step", self.key),
                None,
                "the integration and output steps must not exceed the duration",
            ));
        }
        Ok((step, output_step, divergence))
    }

    /// `integrator`, `rtol`, `atol` (defaults auto, 1e-6, 1e-9).
    fn integration(&self, rs: &RawScenario) -> Result<Integration> {
        let method = match &rs.integrator {
            None => IntegratorChoice::default(),
            Some(v) => v
                .get_ref()
                .parse()
                .map_err(|m| self.ctx.err(format!("{}.integrator", self.key), Some(v.span()), m))?,
        };
        let tolerance = |v: &Option<SValue>, name: &str, default: f64| -> Result<f64> {
            let Some(v) = v else { return Ok(default) };
            let key = format!("{}.{name}", self.key);
            let x = self.positive(&key, v, "the tolerance")?;
            if !(MIN_TOLERANCE..=MAX_TOLERANCE).contains(&x) {
                return Err(self.ctx.err(
                    key,
                    Some(v.span()),
                    format!("{x:e} is outside [{MIN_TOLERANCE:e}, {MAX_TOLERANCE:e}]: tighter than the arithmetic can meet, or too loose to mean anything"),
                ));
            }
            Ok(x)
        };
        let default = Integration::default();
        Ok(Integration {
            method,
            rtol: tolerance(&rs.rtol, "rtol", default.rtol)?,
            atol: tolerance(&rs.atol, "atol", default.atol)?,
        })
    }

    /// The runs: a unique label, designs that drive disjoint inputs, period overrides for
    /// discrete designs, and the online MPC solver.
    // Length: each run's keys are checked in file order, one error message each.
    fn runs(&self, rs: &RawScenario) -> Result<Vec<Run>> {
        let mut runs = Vec::new();
        let mut labels = HashSet::new();
        for (r, rr) in rs.runs.get_ref().iter().enumerate() {
            let rk = format!("{}.runs[{r}]", self.key);
            if !labels.insert(rr.label.get_ref().clone()) {
                return Err(self.ctx.err(
                    format!("{rk}.label"),
                    Some(rr.label.span()),
                    format!("label '{}' is used twice", rr.label.get_ref()),
                ));
            }
            let mut ds = Vec::new();
            let mut driven: Vec<(&str, &str)> = Vec::new();
            for (i, d) in rr.designs.iter().enumerate() {
                let dk = format!("{rk}.designs[{i}]");
                let di = self
                    .designs
                    .iter()
                    .position(|x| &x.name == d.get_ref())
                    .ok_or_else(|| {
                        let known: Vec<&str> = self.designs.iter().map(|x| x.name.as_str()).collect();
                        self.ctx.err(
                            &dk,
                            Some(d.span()),
                            format!(
                                "unknown design '{}'; expected one of: {}",
                                d.get_ref(),
                                known.join(", ")
                            ),
                        )
                    })?;
                let sub = &self.subsystems[self.designs[di].subsystem];
                if sub.vertices.is_some() {
                    return Err(self.ctx.err(&dk, Some(d.span()), format!("design '{}' is on explicit vertices (no premises to evaluate): it cannot drive a simulation", d.get_ref())));
                }
                for u in &sub.inputs {
                    if let Some((_, other)) = driven.iter().find(|(x, _)| *x == u.as_str()) {
                        return Err(self.ctx.err(
                            &dk,
                            Some(d.span()),
                            format!("input '{u}' is already driven by design '{other}'"),
                        ));
                    }
                    driven.push((u, &self.designs[di].name));
                }
                ds.push(di);
            }
            if ds.is_empty() {
                return Err(self.ctx.err(
                    format!("{rk}.designs"),
                    Some(rr.label.span()),
                    "expected at least one design",
                ));
            }
            let mut periods = Vec::new();
            for (dname, v) in &rr.periods {
                let pk = format!("{rk}.periods.{dname}");
                let Some(pos) = ds.iter().position(|&d| self.designs[d].name == *dname) else {
                    return Err(self.ctx.err(
                        &pk,
                        Some(v.span()),
                        format!("'{dname}' is not one of this run's designs"),
                    ));
                };
                if self.subsystems[self.designs[ds[pos]].subsystem].time.period().is_none() {
                    return Err(self.ctx.err(
                        &pk,
                        Some(v.span()),
                        format!("design '{dname}' is continuous: it has no sampling period to change"),
                    ));
                }
                periods.push((pos, self.positive(&pk, v, "the period")?));
            }
            let online = rr.online.unwrap_or(false);
            let online_solver = match &rr.online_solver {
                None => OnlineSolver::default(),
                Some(v) => {
                    let sk = format!("{rk}.online_solver");
                    if !online {
                        return Err(self.ctx.err(&sk, Some(v.span()), "is only used with online = true"));
                    }
                    match v.get_ref().as_str() {
                        "ipm" => OnlineSolver::Ipm,
                        "clarabel" => OnlineSolver::Clarabel,
                        other => {
                            return Err(self.ctx.err(
                                &sk,
                                Some(v.span()),
                                format!("unknown solver '{other}' (expected \"ipm\" or \"clarabel\")"),
                            ));
                        }
                    }
                }
            };
            runs.push(Run {
                label: rr.label.get_ref().clone(),
                designs: ds,
                online,
                online_solver,
                periods,
            });
        }
        if runs.is_empty() {
            return Err(self.ctx.err(
                format!("{}.runs", self.key),
                Some(rs.runs.span()),
                "expected at least one run ([[scenarios.NAME.runs]] with label and designs)",
            ));
        }
        Ok(runs)
    }
}
