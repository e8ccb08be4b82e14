//! Closed-loop simulation of a scenario (`tsfc simulate`): the nonlinear plant integrated by
//! fixed-step RK4 (with a step-doubling error estimate), continuous controllers acting
//! continuously, discrete controllers sampling at their own periods with zero-order hold,
//! the optional rotor chain, and online MPC with fallback (theory.md §2, §3, §7).
pub mod actuator;
pub mod certificate;
pub mod controller;
pub mod integrator;
pub mod metrics;
pub mod output;
pub mod plant;
pub mod requirements;
pub mod validate;

use crate::error::{Result, TsfcError};
use crate::lmi::SdpSolver;
use crate::spec::{Scenario, Spec};
use actuator::Rotors;
use controller::{Controller, Evaluation, OnlineStats};
use plant::Plant;
use serde::Serialize;
use std::time::Instant;

pub use integrator::{IntegrationInfo, rk4_step};

/// Event times closer than this are the same instant (periods are decimal fractions).
const TIME_EPS: f64 = 1e-9;
/// One run of a scenario: its time series and summary.
#[derive(Debug, Clone, Serialize)]
pub struct RunOutput {
    /// The run's label (`[[scenarios.NAME.runs]] label`).
    pub label: String,
    /// The designs it flies.
    pub designs: Vec<String>,
    /// Whether MPC designs solve online.
    pub online: bool,
    /// Solver of the online MPC steps (online runs only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub online_solver: Option<crate::spec::OnlineSolver>,
    /// Time-series column names (`t`, states, references, `cmd.<u>`, inputs, rotors, premises, memberships, flags).
    #[serde(skip)]
    pub columns: Vec<String>,
    /// One row per output time.
    #[serde(skip)]
    pub rows: Vec<Vec<f64>>,
    /// First time a plant state exceeded the divergence limit (or became non-finite).
    pub diverged_at: Option<f64>,
    /// What the integrator did.
    pub integration: IntegrationInfo,
    /// Per controller: samples, online MPC statistics.
    pub controllers: Vec<ControllerSummary>,
    /// Step responses, IAE, peaks, saturation and flags.
    pub metrics: metrics::RunMetrics,
    /// Per controller with a certified region: its entries and any box exit after one.
    pub certificate: Vec<certificate::CertificateTrace>,
    /// The scenario's requirements (and the command line's) checked on this run.
    pub requirements: Vec<requirements::RequirementCheck>,
    /// Wall time of the run (s).
    pub wall_time_s: f64,
}

/// One controller of a run.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerSummary {
    /// Its design.
    pub design: String,
    /// Its theorem.
    pub theorem: crate::spec::Theorem,
    /// Its period (s) (null: continuous).
    pub period: Option<f64>,
    /// Its rules.
    pub rules: usize,
    /// Whether it solves MPC online.
    pub online: bool,
    /// Samples taken (discrete controllers).
    pub samples: usize,
    /// Online MPC solves.
    pub mpc_solves: usize,
    /// Online steps that fell back to the last verified gains.
    pub mpc_fallbacks: usize,
    /// Online steps whose interior-point answer failed verification and were re-solved by
    /// Clarabel (a fallback is counted only when that also fails).
    pub mpc_retries: usize,
    /// Median online solve time (s).
    pub mpc_solve_time_median_s: Option<f64>,
    /// Longest online solve time (s).
    pub mpc_solve_time_max_s: Option<f64>,
    /// Median interior-point iterations per online solve.
    pub mpc_iterations_median: Option<u32>,
    /// Interior-point iterations of all online solves that were applied (machine-independent:
    /// compare solver changes with it, not with the times).
    pub mpc_iterations_total: u64,
}

/// Everything about one scenario.
#[derive(Debug, Clone, Serialize)]
pub struct SimReport {
    /// The spec file.
    pub spec: String,
    /// The scenario's name.
    pub scenario: String,
    /// Its description.
    pub description: Option<String>,
    /// The plant that was integrated.
    pub plant: String,
    /// Simulated time (s).
    pub duration: f64,
    /// The referenced signals.
    pub references: Vec<String>,
    /// The plant's states.
    pub states: Vec<String>,
    /// What every run must achieve (the scenario's, plus any added by the caller).
    pub requirements: crate::spec::Requirements,
    /// The clamps on the commanded inputs, `[lo, hi]` per input name (the scenario's
    /// `input_limits`, or its rotor chain's `limits`).
    pub input_limits: indexmap::IndexMap<String, [f64; 2]>,
    /// The reference steps (for re-checking requirements).
    #[serde(skip)]
    pub reference_steps: Vec<crate::spec::Reference>,
    /// One output per run.
    pub runs: Vec<RunOutput>,
}

impl SimReport {
    /// Adds requirements (e.g. from the command line) and re-checks every run against the
    /// merged set.
    pub fn require(&mut self, extra: &crate::spec::Requirements) {
        self.requirements.merge(extra);
        for r in &mut self.runs {
            r.requirements = requirements::check(
                &self.requirements,
                &r.columns,
                &r.rows,
                &r.metrics,
                &self.reference_steps,
                self.duration,
            );
        }
    }

    /// Whether every run met every requirement.
    pub fn requirements_met(&self) -> bool {
        self.runs.iter().all(|r| r.requirements.iter().all(|c| c.passed))
    }
}

fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    Some(s[s.len() / 2])
}

struct Loop<'a> {
    plant: &'a Plant,
    rotors: Option<Rotors>,
    ctrls: Vec<Controller>,
    /// Offset in the integrator state of each continuous controller's state `[û_a; ξ]`.
    cont_xi: Vec<Option<usize>>,
    n_x: usize,
    /// Commanded inputs (all spec inputs); discrete controllers' entries are held.
    held: Vec<f64>,
    ext_const: Vec<f64>,
    input_limits: Vec<(usize, f64, f64)>,
    refs: Vec<f64>,
    env: Vec<f64>,
    solver: &'a dyn SdpSolver,
    anti_windup: bool,
}

/// The flags and intermediate values of one evaluation of the loop (for the time series).
struct Snapshot {
    cmd: Vec<f64>,
    speeds_cmd: Vec<f64>,
    evals: Vec<Option<Evaluation>>,
    saturated: bool,
    /// Rotors whose commanded squared speed was negative (unrealizable) and clamped to 0.
    clamped_rotors: usize,
}

impl Loop<'_> {
    fn rot_range(&self) -> std::ops::Range<usize> {
        self.n_x..self.n_x + self.rotors.as_ref().map_or(0, |r| r.len())
    }

    /// States, actuator outputs, external and derived signals from the integrator state.
    fn fill_env(&mut self, y: &[f64]) {
        let l = &self.plant.layout;
        let (inp, ext) = (l.n_states + l.n_derived, l.n_states + l.n_derived + l.inputs);
        self.env[..self.n_x].copy_from_slice(&y[..self.n_x]);
        self.env[ext..].copy_from_slice(&self.ext_const);
        if let Some(r) = &self.rotors {
            let rr = self.rot_range();
            let (a, b) = self.env.split_at_mut(ext);
            r.outputs(&y[rr], &mut a[inp..], b);
        }
        self.plant.derive(&mut self.env);
    }

    /// Commands of the continuous controllers at the current environment, merged with the
    /// held discrete commands.
    fn commands(&mut self, y: &[f64], keep: bool) -> (Vec<f64>, Vec<Option<Evaluation>>) {
        let mut cmd = self.held.clone();
        let mut evals = Vec::new();
        for (c, off) in self.ctrls.iter_mut().zip(&self.cont_xi) {
            if c.period.is_some() {
                evals.push(None);
                continue;
            }
            let xi = off.map_or(&[][..], |o| &y[o..o + c.n_state()]);
            let e = c.evaluate(&self.env, &self.refs, xi, self.solver);
            for (k, &i) in c.inputs.iter().enumerate() {
                cmd[i] = e.u[k];
            }
            evals.push(keep.then_some(e));
        }
        (cmd, evals)
    }

    /// Whether any of `inputs` is saturated by the input limits or the rotor chain for `cmd`.
    fn saturated(&self, cmd: &[f64], inputs: &[usize]) -> bool {
        let rotor_cmd = self.rotors.as_ref().map(|r| r.command(cmd));
        self.saturated_by(rotor_cmd.as_ref(), cmd, inputs)
    }

    /// As [`Loop::saturated`], with the rotor command already computed.
    fn saturated_by(&self, rotor_cmd: Option<&actuator::Command>, cmd: &[f64], inputs: &[usize]) -> bool {
        match (&self.rotors, rotor_cmd) {
            (Some(r), Some(c)) => inputs.iter().any(|&i| r.saturates(c, i)),
            _ => self
                .input_limits
                .iter()
                .any(|&(i, lo, hi)| inputs.contains(&i) && !(lo..=hi).contains(&cmd[i])),
        }
    }

    /// Without a rotor chain the plant sees the commands clipped to the input limits;
    /// returns whether any was clipped.
    fn apply_limited(&mut self, cmd: &[f64]) -> bool {
        let l = &self.plant.layout;
        let inp = l.n_states + l.n_derived;
        self.env[inp..inp + cmd.len()].copy_from_slice(cmd);
        let mut clipped = false;
        for &(i, lo, hi) in &self.input_limits {
            let v = self.env[inp + i];
            clipped |= v < lo || v > hi;
            self.env[inp + i] = v.clamp(lo, hi);
        }
        clipped
    }

    fn rhs(&mut self, y: &[f64], dy: &mut [f64]) {
        self.fill_env(y);
        let (cmd, _) = self.commands(y, false);
        let rotor_cmd = self.rotors.as_ref().map(|r| r.command(&cmd));
        if let (Some(r), Some(c)) = (&self.rotors, &rotor_cmd) {
            let rr = self.rot_range();
            r.deriv(&c.speeds, &y[rr.clone()], &mut dy[rr]);
        } else {
            self.apply_limited(&cmd);
        }
        self.plant.deriv(&self.env, &mut dy[..self.n_x]);
        for (c, off) in self.ctrls.iter().zip(&self.cont_xi) {
            if let Some(o) = *off {
                let hold = self.anti_windup && self.saturated_by(rotor_cmd.as_ref(), &cmd, &c.inputs);
                let u: Vec<f64> = c.inputs.iter().map(|&i| cmd[i]).collect();
                let range = o..o + c.n_state();
                c.state_derivative(&self.env, &self.refs, &y[range.clone()], &u, hold, &mut dy[range]);
            }
        }
    }

    fn snapshot(&mut self, y: &[f64]) -> Snapshot {
        self.fill_env(y);
        let (cmd, evals) = self.commands(y, true);
        let (speeds_cmd, saturated, clamped_rotors) = match &self.rotors {
            Some(r) => {
                let c = r.command(&cmd);
                let saturated = c.limited() || c.clamped_rotors > 0;
                (c.speeds, saturated, c.clamped_rotors)
            }
            None => (Vec::new(), self.apply_limited(&cmd), 0),
        };
        Snapshot {
            cmd,
            speeds_cmd,
            evals,
            saturated,
            clamped_rotors,
        }
    }
}

/// Synthesizes the run's designs and simulates the scenario; runs are independent and run in
/// parallel on the current rayon pool (output in the scenario's order). `solver` solves the
/// offline designs and the online MPC steps.
pub fn simulate(spec: &Spec, scenario: &Scenario, solver: &dyn SdpSolver) -> Result<SimReport> {
    crate::linalg::sequential_kernels();
    use rayon::prelude::*;
    let plant = Plant::new(spec, &scenario.plant)?;
    let models = crate::synth::models(spec)?;
    let ref_names: Vec<String> = scenario.references.iter().map(|r| r.signal.clone()).collect();
    let info = crate::synth::spec_info(spec);
    let runs = scenario
        .runs
        .par_iter()
        .map(|run| {
            let mut ctrls = Vec::new();
            for (pos, &d) in run.designs.iter().enumerate() {
                let design = &spec.designs[d];
                let model = &models[design.subsystem];
                let result = crate::synth::synthesize(spec, design, model, solver)?;
                let mut c = Controller::new(
                    spec,
                    design,
                    model,
                    &result,
                    &plant.layout,
                    &ref_names,
                    &scenario.feedforward,
                    run.online.then_some(run.online_solver),
                )?;
                c.certified = certified_set(&result, &info)?;
                if scenario.measured_actuator {
                    let l = &plant.layout;
                    c.measure_actuator(l.n_states + l.n_derived);
                }
                if let Some(&(_, p)) = run.periods.iter().find(|(k, _)| *k == pos) {
                    c.period = Some(p);
                }
                ctrls.push(c);
            }
            run_loop(spec, scenario, &plant, run, ctrls, solver)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(SimReport {
        spec: spec.file.display().to_string(),
        scenario: scenario.name.clone(),
        description: scenario.description.clone(),
        plant: plant.name.clone(),
        duration: scenario.duration,
        references: ref_names,
        states: plant.layout.names[..plant.n_states()].to_vec(),
        requirements: scenario.requirements.clone(),
        input_limits: input_limits(spec, scenario),
        reference_steps: scenario.references.clone(),
        runs,
    })
}

/// The scenario's input clamps by input name.
fn input_limits(spec: &Spec, scenario: &Scenario) -> indexmap::IndexMap<String, [f64; 2]> {
    let limits = match scenario.actuator {
        Some(a) => &spec.actuators[a].limits,
        None => &scenario.input_limits,
    };
    limits
        .iter()
        .map(|&(i, lo, hi)| (spec.inputs[i].clone(), [lo, hi]))
        .collect()
}

/// A verified design's certified set and whether it is conditional on assumptions (`None`
/// for a design that is not verified). The design was just synthesized and verified, so a
/// region or set that cannot be formed is a tsfc error, not a run without its check.
fn certified_set(
    result: &crate::results::DesignResult,
    info: &crate::results::SpecInfo,
) -> Result<Option<certificate::Certified>> {
    let internal = |e: String| TsfcError::Internal(format!("design {}: certified set: {e}", result.name));
    let Some(region) = crate::results::region_of(result, info).map_err(internal)? else {
        return Ok(None);
    };
    let claim = crate::results::claim_of(result).map_err(internal)?;
    let set = crate::region::CertifiedSet::new(&claim, &region).map_err(internal)?;
    Ok(Some(certificate::Certified {
        set,
        conditional: !region.assumptions.is_empty(),
    }))
}

/// The time series as it is recorded: each group of columns is named by the code that
/// fills it, so names and values cannot drift apart. Names are taken from the first row.
struct Series {
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
    row: Vec<f64>,
}

impl Series {
    fn new() -> Self {
        Series {
            columns: Vec::new(),
            rows: Vec::new(),
            row: Vec::new(),
        }
    }

    /// Appends one group of columns: `names` (called on the first row only) and its values.
    fn group<I: IntoIterator<Item = String>>(
        &mut self,
        names: impl FnOnce() -> I,
        values: impl IntoIterator<Item = f64>,
    ) {
        let before = self.row.len();
        self.row.extend(values);
        if self.rows.is_empty() {
            let names: Vec<String> = names().into_iter().collect();
            assert_eq!(
                names.len(),
                self.row.len() - before,
                "a column group's names and values differ in length"
            );
            self.columns.extend(names);
        }
    }

    fn end_row(&mut self) {
        assert_eq!(self.row.len(), self.columns.len(), "every row fills every column");
        self.rows.push(std::mem::take(&mut self.row));
    }
}

/// What one row of the time series records besides the loop's own state.
struct RowInput<'a> {
    t: f64,
    y: &'a [f64],
    snap: Snapshot,
    last_eval: &'a [Option<Evaluation>],
    fallback_now: bool,
}

/// Discrete controllers: when a sample is due, when the last one ran.
struct Sampling {
    next: Vec<Option<(usize, f64)>>,
    count: Vec<usize>,
    last_eval: Vec<Option<Evaluation>>,
}

impl<'a> Loop<'a> {
    /// The loop and its initial integrator state: plant states, rotor speeds, then the
    /// integral states of the continuous controllers.
    fn new(
        spec: &Spec,
        scenario: &Scenario,
        plant: &'a Plant,
        ctrls: Vec<Controller>,
        solver: &'a dyn SdpSolver,
    ) -> Result<(Self, Vec<f64>)> {
        let layout = &plant.layout;
        let rotors = scenario
            .actuator
            .map(|a| Rotors::new(spec, &spec.actuators[a]))
            .transpose()?;
        let n_x = plant.n_states();
        let mut off = n_x + rotors.as_ref().map_or(0, |r| r.len());
        let mut cont_xi = Vec::new();
        for c in &ctrls {
            let continuous_state = c.period.is_none() && c.n_state() > 0;
            cont_xi.push(continuous_state.then_some(off));
            if continuous_state {
                off += c.n_state();
            }
        }
        let mut y = vec![0.0; off];
        for (name, v) in &scenario.initial {
            let i = layout.index(name).expect("validated: a plant state");
            y[i] = *v;
        }
        let mut ext_const = vec![0.0; layout.external];
        for &(i, v) in &scenario.external {
            ext_const[i] = v;
        }
        let lp = Loop {
            plant,
            rotors,
            ctrls,
            cont_xi,
            n_x,
            held: vec![0.0; layout.inputs],
            ext_const,
            input_limits: scenario.input_limits.clone(),
            refs: vec![0.0; scenario.references.len()],
            env: vec![0.0; layout.len()],
            solver,
            anti_windup: scenario.anti_windup,
        };
        Ok((lp, y))
    }

    /// V of every certified controller's design-model error at time t (the start or a
    /// reference step, with the new references already set).
    fn log_entries(&mut self, t: f64, y: &[f64], log: &mut certificate::EntryLog) {
        self.fill_env(y);
        for (k, (c, off)) in self.ctrls.iter().zip(&self.cont_xi).enumerate() {
            let Some(cert) = &c.certified else { continue };
            let xi: Vec<f64> = match off {
                Some(o) => y[*o..*o + c.n_state()].to_vec(),
                None => c.state.clone(),
            };
            let e = c.error_state(&self.env, &self.refs, &xi);
            log.entries[k].push(certificate::CertifiedEntry {
                t,
                v: cert.set.value(&e),
                inside: cert.set.contains(&e),
            });
        }
    }

    /// Rotors start at the steady state of the command that holds the zero reference (hover
    /// before the first step); repeated passes settle the Ω_r the premises read.
    fn settle_rotors(&mut self, y: &mut [f64]) {
        if self.rotors.is_none() {
            return;
        }
        for _ in 0..3 {
            self.fill_env(y);
            for ci in 0..self.ctrls.len() {
                if self.ctrls[ci].period.is_some() {
                    let e = self.ctrls[ci].evaluate_fixed(&self.env, &self.refs);
                    for (k, &i) in self.ctrls[ci].inputs.iter().enumerate() {
                        self.held[i] = e.u[k];
                    }
                }
            }
            let (cmd, _) = self.commands(y, false);
            let r = self.rotors.as_ref().expect("checked");
            let s = r.steady(&r.command(&cmd).speeds);
            let rr = self.rot_range();
            y[rr].copy_from_slice(&s);
        }
    }

    /// Sets the actuator estimates of the controllers whose design model contains the
    /// actuator: at the reference equilibrium (`settled = false`, while the rotors settle),
    /// then at the steady state of the initial command, where the rotors start.
    fn init_estimates(&mut self, y: &mut [f64], settled: bool) {
        self.fill_env(y);
        for (c, off) in self.ctrls.iter_mut().zip(&self.cont_xi) {
            let range = off.map(|o| o..o + c.n_state());
            let mut state = range.clone().map_or_else(|| c.state.clone(), |r| y[r].to_vec());
            if settled {
                c.start_estimates(&self.env, &self.refs, &mut state);
            } else {
                c.reference_estimates(&self.env, &self.refs, &mut state);
            }
            match range {
                Some(r) => y[r].copy_from_slice(&state),
                None => c.state = state,
            }
        }
    }

    /// A premise that is not a number at the current state is an error naming it (not a
    /// divergence): the spec's expression is undefined where the run went (theory.md §12).
    /// Only at a finite state: a state that overflowed makes every premise NaN, and that is
    /// a divergence.
    fn check_premises(&mut self, spec: &Spec, t: f64, y: &[f64]) -> Result<()> {
        if y[..self.n_x].iter().any(|v| !v.is_finite()) {
            return Ok(());
        }
        self.fill_env(y);
        for c in &self.ctrls {
            if let Some((j, text)) = c.nonfinite_premise(&self.env) {
                let l = &self.plant.layout;
                let at: Vec<String> = (0..l.n_states)
                    .map(|i| format!("{} = {:.6}", l.names[i], self.env[i]))
                    .collect();
                return Err(TsfcError::Spec {
                    file: spec.file.clone(),
                    key: format!("subsystems.{}.premises.{}", c.subsystem, c.premise_names[j]),
                    location: None,
                    message: format!(
                        "premise '{}' = {text} of design '{}' is not a number at t = {t} s ({}): the expression is undefined where the run went; write a removable singularity such as sin(x)/x as sinc(x)",
                        c.premise_names[j],
                        c.design,
                        at.join(", ")
                    ),
                });
            }
        }
        Ok(())
    }

    /// Discrete controllers due at `t` sample, compute and hold (ZOH); then their ξ advances
    /// (unless anti-windup holds it). Returns whether an online MPC step fell back.
    fn sample_due(&mut self, t: f64, y: &[f64], sampling: &mut Sampling) -> bool {
        let due: Vec<bool> = sampling
            .next
            .iter()
            .map(|n| n.is_some_and(|(k, p)| (k as f64 * p - t).abs() < TIME_EPS))
            .collect();
        if !due.contains(&true) {
            return false;
        }
        self.fill_env(y);
        let mut fallback = false;
        for (ci, e) in self.evaluate_due(&due) {
            for (kk, &i) in self.ctrls[ci].inputs.iter().enumerate() {
                self.held[i] = e.u[kk];
            }
            fallback |= e.fallback;
            let hold = self.anti_windup && (e.clamped || self.saturated(&self.held, &self.ctrls[ci].inputs));
            self.ctrls[ci].advance(&self.env, &self.refs, &e.u, hold);
            sampling.last_eval[ci] = Some(e);
            sampling.count[ci] += 1;
            sampling.next[ci] = sampling.next[ci].map(|(k, p)| (k + 1, p));
        }
        fallback
    }

    /// The commands of the due controllers, in order, all at the current environment: a
    /// controller's evaluation reads only the environment, the references and its own state.
    /// Two or more online MPC steps run in parallel (independent CPU-bound solves, each with
    /// its own problem, solver state and statistics), so the run is the same either way.
    fn evaluate_due(&mut self, due: &[bool]) -> Vec<(usize, Evaluation)> {
        use rayon::prelude::*;
        let (env, refs, solver) = (&self.env, &self.refs, self.solver);
        let eval = |(ci, c): (usize, &mut Controller)| {
            let xi = c.state.clone();
            (ci, c.evaluate(env, refs, &xi, solver))
        };
        let online = self.ctrls.iter().zip(due).filter(|(c, d)| **d && c.is_online()).count();
        if online >= 2 {
            self.ctrls
                .par_iter_mut()
                .enumerate()
                .filter(|(ci, _)| due[*ci])
                .map(eval)
                .collect()
        } else {
            self.ctrls
                .iter_mut()
                .enumerate()
                .filter(|(ci, _)| due[*ci])
                .map(eval)
                .collect()
        }
    }

    /// One row of the time series: time, plant states and derived signals, references,
    /// commanded and applied inputs, rotor speeds, external signals, each controller's
    /// premises, memberships and outside flag, then the loop's flags.
    fn record(&self, spec: &Spec, scenario: &Scenario, s: &mut Series, r: RowInput<'_>) {
        let layout = &self.plant.layout;
        let nd = layout.n_states + layout.n_derived;
        s.group(|| ["t".to_string()], [r.t]);
        s.group(|| layout.names[..nd].to_vec(), self.env[..nd].iter().copied());
        s.group(
            || scenario.references.iter().map(|x| format!("ref.{}", x.signal)),
            self.refs.iter().copied(),
        );
        s.group(
            || spec.inputs.iter().map(|u| format!("cmd.{u}")),
            r.snap.cmd.iter().copied(),
        );
        s.group(|| spec.inputs.clone(), self.env[nd..nd + layout.inputs].iter().copied());
        if let Some(rot) = &self.rotors {
            s.group(
                || rot.names.iter().map(|n| format!("{n}_cmd")),
                r.snap.speeds_cmd.iter().copied(),
            );
            s.group(|| rot.names.clone(), r.y[self.rot_range()].iter().copied());
        }
        s.group(|| spec.external.clone(), self.env[nd + layout.inputs..].iter().copied());
        let mut saturated = r.snap.saturated;
        for (ci, c) in self.ctrls.iter().enumerate() {
            let names = || {
                let d = &c.design;
                let premises = c.premise_names.iter().map(move |p| format!("{d}.{p}"));
                let weights = (1..=c.n_rules()).map(move |i| format!("{d}.h{i}"));
                let estimates = c.estimate_names().into_iter().map(move |a| format!("{d}.{a}"));
                premises.chain(weights).chain([format!("{d}.outside")]).chain(estimates)
            };
            match r.snap.evals[ci].as_ref().or(r.last_eval[ci].as_ref()) {
                Some(e) => {
                    let values = e
                        .premises
                        .iter()
                        .chain(&e.h)
                        .copied()
                        .chain([f64::from(u8::from(e.outside))])
                        .chain(e.estimates.iter().copied());
                    s.group(names, values);
                    saturated |= e.clamped;
                }
                None => s.group(
                    names,
                    std::iter::repeat_n(
                        f64::NAN,
                        c.premise_names.len() + c.n_rules() + 1 + c.estimate_names().len(),
                    ),
                ),
            }
        }
        s.group(
            || ["saturated", "rotors_clamped", "mpc_fallback"].map(String::from),
            [
                f64::from(u8::from(saturated)),
                r.snap.clamped_rotors as f64,
                f64::from(u8::from(r.fallback_now)),
            ],
        );
        s.end_row();
    }
}

/// The next event after `t`: a discrete sample, a reference step, an output time or the end.
fn next_event(t: f64, duration: f64, next_output: f64, sampling: &Sampling, ref_times: &[f64]) -> f64 {
    let mut t_next = duration.min(next_output);
    for (k, p) in sampling.next.iter().flatten() {
        t_next = t_next.min(*k as f64 * p);
    }
    for &rt in ref_times {
        if rt > t + TIME_EPS {
            t_next = t_next.min(rt);
        }
    }
    t_next
}

/// Simulates one run with given controllers (the library entry for tests and tools that
/// bring their own controllers or solver).
pub fn run_loop(
    spec: &Spec,
    scenario: &Scenario,
    plant: &Plant,
    run: &crate::spec::Run,
    ctrls: Vec<Controller>,
    solver: &dyn SdpSolver,
) -> Result<RunOutput> {
    let wall = Instant::now();
    let (mut lp, mut y) = Loop::new(spec, scenario, plant, ctrls, solver)?;
    lp.init_estimates(&mut y, false);
    lp.settle_rotors(&mut y);
    lp.init_estimates(&mut y, true);
    let lp = std::cell::RefCell::new(lp);
    let f = |y: &[f64], dy: &mut [f64]| lp.borrow_mut().rhs(y, dy);
    let y0 = y.clone();
    let (trace, integration) = integrator::with_integrator(&f, &y0, &scenario.integration, scenario.step, |adv| {
        let trace = events(spec, scenario, &lp, &mut y, adv);
        (trace, adv.info())
    })
    .map_err(integration_error)?;
    let trace = trace?;
    let lp = lp.into_inner();
    let controllers = lp
        .ctrls
        .iter()
        .zip(&trace.sampling.count)
        .map(|(c, &s)| summary(c, s))
        .collect();
    let Trace {
        series,
        log,
        diverged_at,
        ..
    } = trace;
    let certificate = certificate::traces(log, &lp.ctrls, &series.columns, &series.rows);
    let metrics = metrics::compute(
        &series.columns,
        &series.rows,
        scenario,
        &lp.ctrls,
        lp.rotors.as_ref().map(|r| r.names.as_slice()),
    );
    Ok(RunOutput {
        requirements: requirements::of_scenario(scenario, &series.columns, &series.rows, &metrics),
        label: run.label.clone(),
        designs: lp.ctrls.iter().map(|c| c.design.clone()).collect(),
        online: run.online,
        online_solver: run.online.then_some(run.online_solver),
        columns: series.columns,
        rows: series.rows,
        diverged_at,
        integration,
        controllers,
        metrics,
        certificate,
        wall_time_s: wall.elapsed().as_secs_f64(),
    })
}

/// The integrator's own failure: an error naming the method and the time, not a divergence.
fn integration_error(f: integrator::Failure) -> TsfcError {
    TsfcError::Integration {
        method: f.method.name().to_string(),
        time: f.t,
        message: f.message,
    }
}

/// What a run recorded between its events.
struct Trace {
    series: Series,
    log: certificate::EntryLog,
    sampling: Sampling,
    diverged_at: Option<f64>,
}

/// Runs the loop from event to event (samples, reference steps, output times), recording at
/// output times and integrating in between; stops at the end or at a divergence.
// Length: one pass over the event sequence; each event's work is a call.
fn events(
    spec: &Spec,
    scenario: &Scenario,
    lp: &std::cell::RefCell<Loop<'_>>,
    y: &mut [f64],
    adv: &mut dyn integrator::Advance,
) -> Result<Trace> {
    let duration = scenario.duration;
    let (n_ctrls, n_x) = {
        let lp = lp.borrow();
        (lp.ctrls.len(), lp.n_x)
    };
    let mut sampling = Sampling {
        next: lp.borrow().ctrls.iter().map(|c| c.period.map(|p| (0, p))).collect(),
        count: vec![0; n_ctrls],
        last_eval: vec![None; n_ctrls],
    };
    let ref_times: Vec<f64> = scenario
        .references
        .iter()
        .flat_map(|r| r.steps.iter().map(|s| s.0))
        .filter(|&t| t > 0.0 && t < duration)
        .collect();
    let mut series = Series::new();
    let (mut k_out, mut t, mut diverged_at) = (0usize, 0.0, None);
    let mut log = certificate::EntryLog {
        entries: vec![Vec::new(); n_ctrls],
    };
    loop {
        {
            let mut lp = lp.borrow_mut();
            for (r, v) in scenario.references.iter().zip(lp.refs.iter_mut()) {
                *v = r.value(t + TIME_EPS);
            }
            if t == 0.0 || ref_times.iter().any(|&s| (s - t).abs() < TIME_EPS) {
                lp.log_entries(t, y, &mut log);
            }
            lp.check_premises(spec, t, y)?;
            let fallback_now = lp.sample_due(t, y, &mut sampling);
            if (k_out as f64 * scenario.output_step - t).abs() < TIME_EPS || t >= duration - TIME_EPS {
                let snap = lp.snapshot(y);
                let row = RowInput {
                    t,
                    y,
                    snap,
                    last_eval: &sampling.last_eval,
                    fallback_now,
                };
                lp.record(spec, scenario, &mut series, row);
                k_out += 1;
            }
        }
        if t >= duration - TIME_EPS || diverged_at.is_some() {
            break;
        }
        let t_next = next_event(t, duration, k_out as f64 * scenario.output_step, &sampling, &ref_times);
        if let Err(failure) = adv.advance(y, t, t_next) {
            // `y` holds the last state the integrator reached: past the divergence limit the
            // loop diverged; within it, the integrator failed on its own.
            if y[..n_x].iter().any(|v| !v.is_finite() || v.abs() > scenario.divergence) {
                diverged_at = Some(failure.t);
                break;
            }
            return Err(integration_error(failure));
        }
        t = t_next;
        if y[..n_x].iter().any(|v| !v.is_finite() || v.abs() > scenario.divergence) {
            diverged_at = Some(t);
        }
    }
    Ok(Trace {
        series,
        log,
        sampling,
        diverged_at,
    })
}

fn summary(c: &Controller, samples: usize) -> ControllerSummary {
    let OnlineStats {
        solves,
        fallbacks,
        retries,
        solve_times_s,
        iterations,
    } = &c.stats;
    let mut it: Vec<u32> = iterations.clone();
    it.sort_unstable();
    ControllerSummary {
        design: c.design.clone(),
        theorem: c.theorem,
        period: c.period,
        rules: c.n_rules(),
        online: c.is_online(),
        samples,
        mpc_solves: *solves,
        mpc_fallbacks: *fallbacks,
        mpc_retries: *retries,
        mpc_solve_time_median_s: median(solve_times_s),
        mpc_solve_time_max_s: solve_times_s.iter().copied().reduce(f64::max),
        mpc_iterations_median: it.get(it.len() / 2).copied(),
        mpc_iterations_total: it.iter().map(|&k| u64::from(k)).sum(),
    }
}

/// The scenario named `name`, or a usage error listing the known ones.
pub fn find_scenario<'a>(spec: &'a Spec, name: Option<&str>) -> Result<&'a Scenario> {
    let known: Vec<&str> = spec.scenarios.iter().map(|s| s.name.as_str()).collect();
    match name {
        Some(n) => spec.scenarios.iter().find(|s| s.name == n).ok_or_else(|| {
            TsfcError::Usage(format!(
                "{}: no scenario '{n}' (scenarios: {})",
                spec.file.display(),
                if known.is_empty() {
                    "none".into()
                } else {
                    known.join(", ")
                }
            ))
        }),
        None if spec.scenarios.len() == 1 => Ok(&spec.scenarios[0]),
        None => Err(TsfcError::Usage(format!(
            "{}: choose a scenario with --scenario ({})",
            spec.file.display(),
            if known.is_empty() {
                "the spec defines none".into()
            } else {
                known.join(", ")
            }
        ))),
    }
}
