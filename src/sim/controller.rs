//! A designed controller in the loop (theory.md §3): premises from the measured signals,
//! clamped memberships, `u = −Σ h_i K_i [x − x_ref; ξ] + Σ h_i Γ_i w + u_ff`, integral action,
//! input bounds; or the online Feng MPC (theory.md §7) with a fallback to the last verified
//! gains.
use super::plant::Layout;
use crate::control_law::blend;
use crate::error::{Result, TsfcError};
use crate::expr::BoundExpr;
use crate::linalg::to_rows;
use crate::lmi::SdpSolver;
use crate::lmi::ipm::WarmStarted;
use crate::model::actuator;
use crate::model::sector::memberships;
use crate::model::{PremiseBounds, TsModel};
use crate::results::{DesignResult, Rows, Verdict};
use crate::spec::OnlineSolver;
use crate::spec::{Actuator, DesignSpec, Spec, TheoremSpec};
use crate::theorems::feng_mpc::{OnlineMpc, OnlineStep};
use crate::verify::online::OnlineVerifier;
use faer::Mat;
use faer::linalg::solvers::Solve;
use std::time::Instant;

/// One rule's plant rows `(A_i, B_i, c_i)` for the feedforward
/// ([`crate::model::VertexModel::plant_rows`]).
type VertexAbc = (Mat<f64>, Mat<f64>, Option<Vec<f64>>);

/// Online MPC statistics of one run.
#[derive(Debug, Clone, Default)]
pub struct OnlineStats {
    /// Online MPC solves.
    pub solves: usize,
    /// Online steps that fell back to the last verified gains.
    pub fallbacks: usize,
    /// Steps where the interior-point answer failed verification and Clarabel re-solved.
    pub retries: usize,
    /// Wall time of each online solve, with the checks of its answers (s).
    pub solve_times_s: Vec<f64>,
    /// Interior-point iterations of each online solve.
    pub iterations: Vec<u32>,
}

/// A design as the simulator runs it: the PDC law (or online MPC) bound to the plant's signals.
pub struct Controller {
    /// The design's name.
    pub design: String,
    /// Its theorem.
    pub theorem: crate::spec::Theorem,
    /// Its sampling period (null: continuous).
    pub period: Option<f64>,
    /// Its subsystem (for messages that name a premise's key).
    pub subsystem: String,
    /// Environment indices of the design model's plant states.
    states: Vec<usize>,
    /// Reference index (into the scenario's references) per design state.
    refs: Vec<Option<usize>>,
    /// Positions (in `states`) of the outputs with integral action.
    integral: Vec<usize>,
    /// Premise names, for the time series.
    pub premise_names: Vec<String>,
    premises: Vec<BoundExpr>,
    bounds: Vec<PremiseBounds>,
    /// `K_i` and `Γ_i` by rows (the form `control_law::blend` takes).
    gains: Vec<Rows>,
    gammas: Option<Vec<Rows>>,
    external: Vec<usize>,
    /// Spec input indices this controller drives.
    pub inputs: Vec<usize>,
    /// Their names.
    input_names: Vec<String>,
    /// Non-augmented vertex matrices for the feedforward.
    vertex_abc: Vec<VertexAbc>,
    /// The actuator in the design model (theory.md §11): the law runs its lag model on the
    /// command to estimate the actuator outputs `û_a` its gains multiply.
    actuator: Option<Actuator>,
    /// Where the law reads measured actuator outputs instead of its estimates (the plant's
    /// applied inputs in the environment; scenario `measured_actuator`), when it does.
    measured: Option<Vec<usize>>,
    ff_override: Vec<Option<f64>>,
    /// Bounds on the total input (an MPC's or a constrained design's `input_bounds`),
    /// enforced by clamping.
    input_bounds: Option<Vec<(f64, f64)>>,
    /// The online MPC and the independent check of its steps.
    online: Option<(OnlineMpc, OnlineVerifier)>,
    /// The warm-started interior-point solver of the online steps (`online_solver = "ipm"`);
    /// `None`: every step goes to the simulation's solver (Clarabel).
    online_solver: Option<WarmStarted>,
    /// A discrete controller's state `[û_a; ξ]`: actuator estimates (when the actuator is in
    /// the design model) and integral states. A continuous controller's lives in the
    /// integrator state.
    pub state: Vec<f64>,
    /// Online MPC statistics.
    pub stats: OnlineStats,
    /// The design's certified set (theory.md §9), when it has one; the run checks its
    /// initial state and every reference step against it.
    pub certified: Option<super::certificate::Certified>,
}

/// What one evaluation produced (for the time series).
#[derive(Debug, Clone, Default)]
pub struct Evaluation {
    /// The commanded inputs.
    pub u: Vec<f64>,
    /// The premise values.
    pub premises: Vec<f64>,
    /// The rule weights.
    pub h: Vec<f64>,
    /// Whether a premise was outside its box.
    pub outside: bool,
    /// Whether an input bound clamped the command.
    pub clamped: bool,
    /// Whether an online step fell back to the last verified gains.
    pub fallback: bool,
    /// The actuator outputs `û_a` the law used, estimated or measured (empty unless the
    /// actuator is in the design model).
    pub estimates: Vec<f64>,
}

impl Controller {
    // Length: the controller binds a design to the plant's signal layout (states, references,
    // premises, feedforward, online MPC) in one pass over the same index maps.
    /// Binds a synthesized design to the plant's signal layout.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        spec: &Spec,
        design: &DesignSpec,
        model: &TsModel,
        result: &DesignResult,
        layout: &Layout,
        references: &[String],
        ff_override: &[(usize, f64)],
        online: Option<OnlineSolver>,
    ) -> Result<Self> {
        if result.verdict != Verdict::Feasible {
            return Err(TsfcError::Refused(format!(
                "design '{}' is {} (not verified feasible): refusing to simulate it",
                design.name,
                result.verdict.as_str()
            )));
        }
        let sub = &spec.subsystems[design.subsystem];
        let find = |n: &str| {
            layout.index(n).ok_or_else(|| {
                TsfcError::Usage(format!(
                    "design '{}' reads '{n}', which the plant does not provide (signals: {})",
                    design.name,
                    layout.names.join(", ")
                ))
            })
        };
        let states = sub.states.iter().map(|s| find(s)).collect::<Result<Vec<_>>>()?;
        let refs = sub
            .states
            .iter()
            .map(|s| references.iter().position(|r| r == s))
            .collect();
        let premises = sub
            .premises
            .iter()
            .map(|p| layout.bind(spec, &p.expr, &format!("design '{}' premise '{}'", design.name, p.name)))
            .collect::<Result<Vec<_>>>()?;
        let gains = result
            .rules
            .iter()
            .map(|r| r.k.clone())
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| TsfcError::Internal(format!("design '{}' is feasible but has no gains", design.name)))?;
        let gammas = result
            .compensation
            .as_ref()
            .map(|c| c.rules.iter().map(|g| g.gamma.clone()).collect());
        let external = sub.external.iter().map(|s| find(s)).collect::<Result<Vec<_>>>()?;
        let inputs: Vec<usize> = sub
            .inputs
            .iter()
            .map(|u| spec.inputs.iter().position(|x| x == u).expect("spec validated inputs"))
            .collect();
        let n = sub.states.len();
        let m = sub.inputs.len();
        let actuator = model.actuator;
        let vertex_abc = model.rules.iter().map(|r| r.plant_rows(n, m, actuator)).collect();
        let mut ff = vec![None; m];
        let mut input_bounds = None;
        let mut online_mpc = None;
        if let TheoremSpec::FengMpc(mpc) = &design.theorem {
            // The design's bound assumes its own feedforward (theory.md §7), so it is used.
            if mpc.feedforward.iter().any(|&v| v != 0.0) {
                ff = mpc.feedforward.iter().map(|&v| Some(v)).collect();
            }
            input_bounds = mpc.input_bounds.clone();
            if online.is_some() {
                let problem = OnlineMpc::new(model, mpc)?;
                let checker = OnlineVerifier::of(&problem);
                online_mpc = Some((problem, checker));
            }
        }
        if let Some(c) = design.theorem.constraints()
            && !c.input_bounds.is_empty()
        {
            // A constrained design's bounds clamp its command, as in the generated code.
            let mut b = vec![(f64::NEG_INFINITY, f64::INFINITY); m];
            for ib in &c.input_bounds {
                b[ib.input] = (ib.lo, ib.hi);
            }
            input_bounds = Some(b);
        }
        for &(i, v) in ff_override {
            if let Some(k) = inputs.iter().position(|&x| x == i) {
                ff[k] = Some(v);
            }
        }
        Ok(Controller {
            certified: None,
            design: design.name.clone(),
            subsystem: sub.name.clone(),
            theorem: design.theorem.id(),
            period: model.time.period(),
            states,
            refs,
            integral: sub.integral.clone(),
            premise_names: sub.premises.iter().map(|p| p.name.clone()).collect(),
            premises,
            bounds: model.premises.clone(),
            gains,
            gammas,
            external,
            inputs,
            input_names: sub.inputs.clone(),
            vertex_abc,
            actuator,
            measured: None,
            ff_override: ff,
            input_bounds,
            online: online_mpc,
            state: vec![0.0; actuator.map_or(0, |_| m) + sub.integral.len()],
            stats: OnlineStats::default(),
            online_solver: (online == Some(OnlineSolver::Ipm)).then(WarmStarted::default),
        })
    }

    /// The law reads the actuator outputs measured on the plant (its applied inputs, which
    /// start at `input_offset` in the environment) instead of its lag-model estimates
    /// (theory.md §11); nothing changes for a design without the actuator in its model.
    pub fn measure_actuator(&mut self, input_offset: usize) {
        if self.actuator.is_some() {
            self.measured = Some(self.inputs.iter().map(|&i| input_offset + i).collect());
        }
    }

    /// The actuator outputs the law uses: measured where the scenario measures them, else
    /// the estimates at the head of the controller state.
    fn actuator_values(&self, env: &[f64], state: &[f64]) -> Vec<f64> {
        match &self.measured {
            Some(idx) => idx.iter().map(|&i| env[i]).collect(),
            None => state[..self.n_actuator()].to_vec(),
        }
    }

    /// Number of controller states `[û_a; ξ]`.
    pub fn n_state(&self) -> usize {
        self.n_actuator() + self.integral.len()
    }

    /// Names of the actuator estimates in the time series (`act_<u>`, empty unless the
    /// actuator is in the design model).
    pub fn estimate_names(&self) -> Vec<String> {
        match self.actuator {
            None => Vec::new(),
            Some(_) => self.input_names.iter().map(|u| actuator::state_name(u)).collect(),
        }
    }

    /// Number of actuator estimates (0 unless the actuator is in the design model).
    fn n_actuator(&self) -> usize {
        self.actuator.map_or(0, |_| self.inputs.len())
    }

    /// The design model's state `[x − x_ref; û_a − u_a,ref; ξ]` (the error the certificate
    /// is about) from the controller state `[û_a; ξ]`.
    pub fn error_state(&self, env: &[f64], refs: &[f64], state: &[f64]) -> Vec<f64> {
        let ff = match self.actuator {
            None => Vec::new(),
            Some(_) => self.feedforward_at(env, refs),
        };
        self.error_with(env, refs, state, &ff)
    }

    /// The command feedforward at the current signals and references.
    fn feedforward_at(&self, env: &[f64], refs: &[f64]) -> Vec<f64> {
        let z: Vec<f64> = self.premises.iter().map(|p| p.eval(env)).collect();
        self.feedforward(&memberships(&self.bounds, &z), &self.references(refs))
    }

    /// As [`Controller::error_state`], with the command feedforward already computed: at the
    /// equilibrium the actuator outputs `u_a,ref = g u_ff` (theory.md §11).
    fn error_with(&self, env: &[f64], refs: &[f64], state: &[f64], ff: &[f64]) -> Vec<f64> {
        let mut x: Vec<f64> = self
            .states
            .iter()
            .zip(&self.refs)
            .map(|(&i, r)| env[i] - r.map_or(0.0, |k| refs[k]))
            .collect();
        let na = self.n_actuator();
        if let Some(act) = self.actuator {
            let ua = self.actuator_values(env, state);
            x.extend((0..na).map(|k| ua[k] - actuator::steady_output(act, ff[k])));
        }
        x.extend_from_slice(&state[na..]);
        x
    }

    /// The reference of each design-model plant state (0 where none is given).
    fn references(&self, refs: &[f64]) -> Vec<f64> {
        self.refs.iter().map(|r| r.map_or(0.0, |k| refs[k])).collect()
    }

    /// Number of rules.
    pub fn n_rules(&self) -> usize {
        self.gains.len()
    }

    /// `y − r` for each integral output (the integrator's input).
    fn integral_input(&self, env: &[f64], refs: &[f64]) -> Vec<f64> {
        self.integral
            .iter()
            .map(|&k| env[self.states[k]] - self.refs[k].map_or(0.0, |r| refs[r]))
            .collect()
    }

    /// A continuous controller's state derivative: the lag model on its command `u` for the
    /// actuator estimates, `y − r` for ξ (0 while `hold`, the anti-windup).
    pub fn state_derivative(&self, env: &[f64], refs: &[f64], state: &[f64], u: &[f64], hold: bool, out: &mut [f64]) {
        let na = self.n_actuator();
        if let Some(act) = self.actuator {
            for k in 0..na {
                out[k] = actuator::derivative(act, state[k], u[k]);
            }
        }
        let d = self.integral_input(env, refs);
        for (o, v) in out[na..].iter_mut().zip(d) {
            *o = if hold { 0.0 } else { v };
        }
    }

    /// A discrete controller's update after a sample with command `u` held: the exact
    /// sampled lag for `û_a`, `ξ(k+1) = ξ(k) + T (y(k) − r)` (theory.md §3) unless `hold`.
    pub fn advance(&mut self, env: &[f64], refs: &[f64], u: &[f64], hold: bool) {
        let Some(t) = self.period else { return };
        let na = self.n_actuator();
        if let Some(act) = self.actuator {
            for (est, &uk) in self.state[..na].iter_mut().zip(u) {
                *est = actuator::sampled_step(act, t, *est, uk);
            }
        }
        if !hold {
            let d = self.integral_input(env, refs);
            for (x, d) in self.state[na..].iter_mut().zip(d) {
                *x += t * d;
            }
        }
    }

    /// Actuator estimates at the equilibrium of the current references, `û_a = g u_ff`.
    pub fn reference_estimates(&self, env: &[f64], refs: &[f64], state: &mut [f64]) {
        let Some(act) = self.actuator else { return };
        for (k, f) in self.feedforward_at(env, refs).iter().enumerate() {
            state[k] = actuator::steady_output(act, *f);
        }
    }

    /// Actuator estimates at the start: the steady state `g u_c` of the initial command (the
    /// command with `û_a = u_a,ref`), where the simulated rotors start too. `state` is the
    /// controller state to set (the integrator's block or [`Controller::state`]).
    pub fn start_estimates(&mut self, env: &[f64], refs: &[f64], state: &mut [f64]) {
        let Some(act) = self.actuator else { return };
        self.reference_estimates(env, refs, state);
        let e = self.evaluate_with(env, refs, state, None);
        for (k, u) in e.u.iter().enumerate() {
            state[k] = actuator::steady_output(act, *u);
        }
    }

    /// The equilibrium input `u_ff = −B(h)⁺ ((A(h) − δI) x_ref + c(h))` from the TS vertices
    /// (δ = 1 in discrete time), e.g. `m g / (cos φ cos θ)` for the altitude; a constant
    /// override (the MPC design's or the scenario's) replaces it per input.
    fn feedforward(&self, h: &[f64], xref: &[f64]) -> Vec<f64> {
        let m = self.inputs.len();
        let n = xref.len();
        let mut out = vec![0.0; m];
        // Residual r = Σ h_i ((A_i − δI) x_ref + c_i); zero (the usual case for angle
        // references) means no feedforward is needed, which is checked before any solve.
        let delta = if self.period.is_some() { 1.0 } else { 0.0 };
        let mut r = vec![0.0; n];
        for (w, (a, _, c)) in h.iter().zip(&self.vertex_abc) {
            if *w == 0.0 {
                continue;
            }
            for (i, ri) in r.iter_mut().enumerate() {
                let mut v = c.as_ref().map_or(0.0, |c| c[i]);
                for (j, xr) in xref.iter().enumerate() {
                    if *xr != 0.0 {
                        v += a[(i, j)] * xr;
                    }
                }
                *ri += w * v;
            }
        }
        for (i, xr) in xref.iter().enumerate() {
            r[i] -= delta * xr;
        }
        if r.iter().any(|v| *v != 0.0) {
            // Least squares u = −(B'B)⁻¹ B' r with B = Σ h_i B_i (m is small).
            let mut b = Mat::<f64>::zeros(n, m);
            for (w, (_, bi, _)) in h.iter().zip(&self.vertex_abc) {
                if *w != 0.0 {
                    b += bi * faer::Scale(*w);
                }
            }
            let rm = Mat::from_fn(n, 1, |i, _| r[i]);
            let btb = b.transpose() * &b;
            let sol = btb.partial_piv_lu().solve(b.transpose() * &rm);
            if (0..m).all(|k| sol[(k, 0)].is_finite()) {
                for (k, o) in out.iter_mut().enumerate() {
                    *o = -sol[(k, 0)];
                }
            }
        }
        for (o, v) in out.iter_mut().zip(&self.ff_override) {
            if let Some(v) = v {
                *o = *v;
            }
        }
        out
    }

    /// The first premise that is not a number at `env` (index, value): a point where the
    /// spec's premise expression is undefined (e.g. `sin(x)/x` at 0; theory.md §12).
    pub fn nonfinite_premise(&self, env: &[f64]) -> Option<(usize, &str)> {
        self.premises
            .iter()
            .position(|p| p.eval(env).is_nan())
            .map(|j| (j, self.premises[j].text()))
    }

    /// Whether the design solves MPC online.
    pub fn is_online(&self) -> bool {
        self.online.is_some()
    }

    /// The law with the current gains (no online solve), e.g. to initialize the actuators.
    pub fn evaluate_fixed(&mut self, env: &[f64], refs: &[f64]) -> Evaluation {
        let state = self.state.clone();
        self.evaluate_with(env, refs, &state, None)
    }

    /// The command at the current environment, references and controller state `[û_a; ξ]`.
    pub fn evaluate(&mut self, env: &[f64], refs: &[f64], state: &[f64], solver: &dyn SdpSolver) -> Evaluation {
        self.evaluate_with(env, refs, state, Some(solver))
    }

    /// One online MPC step that passed its independent check (theory.md §7), or `None`:
    /// the warm-started interior-point solver first; if a warm-started answer fails the
    /// check, once more from a cold start, then the simulation's solver. Each answer is
    /// checked once; the recorded time includes the checks.
    fn verified_step(&mut self, x: &[f64], h: &[f64], solver: &dyn SdpSolver) -> Option<OnlineStep> {
        let (mpc, checker) = self.online.as_ref()?;
        let passed = |s: Result<OnlineStep>| s.ok().filter(|s| checker.check_step(h, s).passed);
        let start = Instant::now();
        let step = match &self.online_solver {
            None => passed(mpc.step(x, h, solver)),
            Some(fast) => {
                let mut step = passed(mpc.step(x, h, fast));
                if step.is_none() && fast.answered_warm() {
                    fast.forget();
                    step = passed(mpc.step(x, h, fast));
                }
                if step.is_none() {
                    fast.forget();
                    self.stats.retries += 1;
                    step = passed(mpc.step(x, h, solver));
                }
                step
            }
        };
        self.stats.solves += 1;
        self.stats.solve_times_s.push(start.elapsed().as_secs_f64());
        step
    }

    fn evaluate_with(
        &mut self,
        env: &[f64],
        refs: &[f64],
        state: &[f64],
        solver: Option<&dyn SdpSolver>,
    ) -> Evaluation {
        let z: Vec<f64> = self.premises.iter().map(|p| p.eval(env)).collect();
        let outside = z.iter().zip(&self.bounds).any(|(v, b)| !(b.lo..=b.hi).contains(v));
        let h = memberships(&self.bounds, &z);
        let xref = self.references(refs);
        let ff = self.feedforward(&h, &xref);
        let x = self.error_with(env, refs, state, &ff);
        let m = self.inputs.len();
        let mut u = vec![0.0; m];
        let mut fallback = false;
        let mut fixed = true;
        if let Some(solver) = solver.filter(|_| self.online.is_some()) {
            match self.verified_step(&x, &h, solver) {
                Some(s) => {
                    self.stats.iterations.push(s.iterations);
                    u.copy_from_slice(&s.u);
                    if !s.gains.is_empty() {
                        self.gains = s.gains.iter().map(|k| to_rows(k.as_ref())).collect();
                    }
                    fixed = false;
                }
                None => {
                    self.stats.fallbacks += 1;
                    fallback = true;
                }
            }
        }
        if fixed {
            blend(&h, &self.gains, &x, -1.0, &mut u);
        }
        if let Some(gs) = &self.gammas {
            let w: Vec<f64> = self.external.iter().map(|&i| env[i]).collect();
            blend(&h, gs, &w, 1.0, &mut u);
        }
        let mut clamped = false;
        for (k, ur) in u.iter_mut().enumerate() {
            *ur += ff[k];
            if let Some(b) = &self.input_bounds {
                let (lo, hi) = b[k];
                if *ur < lo || *ur > hi {
                    clamped = true;
                    *ur = ur.clamp(lo, hi);
                }
            }
        }
        Evaluation {
            u,
            premises: z,
            h,
            outside,
            clamped,
            fallback,
            estimates: self.actuator_values(env, state),
        }
    }
}
