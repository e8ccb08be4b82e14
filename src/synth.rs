//! `tsfc synth`: spec → model → SDP → solver → independent verification → results.
use crate::error::{Result, TsfcError};
use crate::linalg::{inverse_spd, to_rows};
use crate::lmi::{SdpSolver, SolverStatus};
use crate::model::{TsModel, controllability, sector};
use crate::results::*;
use crate::spec::{Decay, DesignSpec, Relaxation, Spec, TheoremSpec};
use crate::theorems::{Certificate, Condition, Lyapunov, condition, feng_mpc::FengMpc};
use crate::verify::infeasibility::InfeasibilityCheck;
use crate::verify::optimality::OptimalityBound;
use crate::verify::{Verification, verify};
use indexmap::IndexMap;
use rayon::prelude::*;

/// Builds the TS model of every subsystem (each once).
pub fn models(spec: &Spec) -> Result<Vec<TsModel>> {
    spec.subsystems.iter().map(|s| sector::build(s, &spec.file)).collect()
}

/// The designs selected by name (all when `names` is empty); unknown names are an error.
pub fn select<'a>(spec: &'a Spec, names: &[String]) -> Result<Vec<&'a DesignSpec>> {
    if spec.designs.is_empty() {
        return Err(TsfcError::Usage(format!(
            "{}: the spec has no [designs.*] section",
            spec.file.display()
        )));
    }
    if names.is_empty() {
        return Ok(spec.designs.iter().collect());
    }
    names
        .iter()
        .map(|n| {
            spec.designs.iter().find(|d| &d.name == n).ok_or_else(|| {
                let known: Vec<_> = spec.designs.iter().map(|d| d.name.as_str()).collect();
                TsfcError::Usage(format!("unknown design '{n}'; the spec defines: {}", known.join(", ")))
            })
        })
        .collect()
}

/// How much of each design's cross-loop record (`A_i − B_i K_j`, i ≠ j: r(r−1) loops) a
/// results file keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CrossLoops {
    /// The largest real part and modulus and the least stable loop (the default).
    #[default]
    Summary,
    /// Also every cross loop's poles.
    Full,
}

/// Settings of a `synth` run beyond the solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SynthOptions {
    /// Largest rule count of a designed subsystem (`--max-rules`; default
    /// [`crate::limits::MAX_DESIGN_RULES`]).
    pub max_rules: usize,
    /// What the results file keeps of the cross loops (`--cross-loops`).
    pub cross_loops: CrossLoops,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            max_rules: crate::limits::MAX_DESIGN_RULES,
            cross_loops: CrossLoops::default(),
        }
    }
}

/// Synthesizes and verifies the named designs (all when empty) with the default options.
pub fn run(spec: &Spec, names: &[String], solver: &dyn SdpSolver) -> Result<ResultsFile> {
    run_with(spec, names, solver, &SynthOptions::default())
}

/// Synthesizes and verifies the named designs (all when empty): the results file.
pub fn run_with(spec: &Spec, names: &[String], solver: &dyn SdpSolver, options: &SynthOptions) -> Result<ResultsFile> {
    let selected = select(spec, names)?;
    let models = models(spec)?;
    // One design per thread; the results (and the first error) in the spec's order.
    let mut designs = selected
        .par_iter()
        .map(|d| synthesize_capped(spec, d, &models[d.subsystem], solver, options.max_rules))
        .collect::<Vec<Result<_>>>()
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
    if options.cross_loops == CrossLoops::Summary {
        designs
            .iter_mut()
            .filter_map(|d| d.verification.as_mut())
            .for_each(Verification::summarize_cross_loops);
    }
    let mut results = ResultsFile {
        schema_version: SCHEMA_VERSION,
        tsfc_version: env!("CARGO_PKG_VERSION").to_string(),
        spec: spec_info(spec),
        designs,
    };
    add_regions(&mut results);
    Ok(results)
}

/// The spec as a results file records it: name, parameters, rotor chains.
pub fn spec_info(spec: &Spec) -> SpecInfo {
    SpecInfo {
        file: spec.file.display().to_string(),
        name: spec.name.clone(),
        parameters: spec.parameters.clone(),
        actuators: spec
            .actuators
            .iter()
            .map(|a| ActuatorInfo {
                name: a.name.clone(),
                speeds: a.speeds.clone(),
                inputs: a.inputs.iter().map(|&i| spec.inputs[i].clone()).collect(),
                mix: a.mix.clone(),
                lag: a.lag,
                gain: a.gain,
                precompensate: a.precompensate,
                limits: a
                    .limits
                    .iter()
                    .map(|&(i, lo, hi)| (spec.inputs[i].clone(), [lo, hi]))
                    .collect(),
            })
            .collect(),
    }
}

/// One solve + verification of a condition.
pub struct Attempt {
    /// The solver that produced it (a fallback's name when the fallback ran).
    pub solver: String,
    /// Its factorization.
    pub kkt: crate::lmi::Factorization,
    /// The solver's status.
    pub status: SolverStatus,
    /// Its iterations.
    pub iterations: u32,
    /// Its wall time (s).
    pub solve_time_s: f64,
    /// Its objective.
    pub objective: f64,
    /// Scalar variables of the SDP.
    pub variables: usize,
    /// LMIs of the SDP.
    pub lmis: usize,
    /// Pair conditions dropped for a common B.
    pub pairs_dropped: usize,
    /// The smaller SDP the solver ran, when twin rules shared their variables.
    pub tied: Option<TiedSdp>,
    /// The certificate read from the solution, if it exists.
    pub cert: Option<Certificate>,
    /// The independent re-check of it.
    pub verification: Option<Verification>,
    /// The check of the solver's certificate, when it claimed infeasibility.
    pub infeasibility: Option<InfeasibilityCheck>,
    /// How close a verified answer's objective is to the optimum, when the solver's dual
    /// point certified it.
    pub optimality: Option<OptimalityBound>,
    /// `‖x‖₂` of the solver's primal vector (all the SDP's scalars, the `|x|` of an
    /// infeasibility certificate's radius), when it read as a certificate.
    pub solution_norm: Option<f64>,
    /// Notes for the user (statuses, retries).
    pub notes: Vec<String>,
    /// τ of a decay-search probe's relaxed SDP (no `τ ≤ 1`; its required steps fit at the
    /// scale `1/√τ`), when that solve converged: a decay search interpolates the rate at
    /// which τ reaches 1 from it.
    pub relaxed_tau: Option<f64>,
}

impl Attempt {
    /// Whether the certificate verified.
    pub fn verified(&self) -> bool {
        self.verification.as_ref().is_some_and(|v| v.passed)
    }
}

/// One solve of a condition and the independent verification of its answer.
pub fn attempt(model: &TsModel, cond: &dyn Condition, solver: &dyn SdpSolver) -> Result<Attempt> {
    attempt_taking_claims(model, cond, solver, false, false).map(|(a, _)| a)
}

/// [`attempt`]; with `take_claims`, an infeasibility claim of a solver that has a fallback,
/// or its stop without an answer, is kept instead of re-solved by it; with `relax`, a
/// design whose required steps must fit is solved without its `τ ≤ 1` ([`solve_design`]).
/// Returns whether such a claim or stop decided the attempt.
fn attempt_taking_claims(
    model: &TsModel,
    cond: &dyn Condition,
    solver: &dyn SdpSolver,
    take_claims: bool,
    relax: bool,
) -> Result<(Attempt, bool)> {
    crate::linalg::sequential_kernels();
    let built = cond.build(model);
    let twins = model.first_twin();
    let ties = built.twin_ties(&twins);
    let tied = tied_sdp(&twins, &built, &ties);
    let take_claims = take_claims && solver.fallback().is_some();
    let solved = solve_design(&built, relax, |p| {
        solve_tied(p, &ties, |q| {
            crate::lmi::auto::solve_taking_claims(solver, q, take_claims)
        })
    })?;
    let reference_ran = solved.0.by_fallback();
    let stop_check = stopped_certificate(&built, &solved.0.solution, take_claims);
    let mut first = attempt_of(model, cond, (&built, tied), solved)?;
    if !first.verified() && first.infeasibility.is_none() {
        first.infeasibility = stop_check;
    }
    // A certified infeasibility claim is a proof: it needs no confirmation or re-solve.
    let certified = first.infeasibility.as_ref().is_some_and(InfeasibilityCheck::certified);
    let unconfirmed = first.status.claims_infeasible() || first.status.is_unanswered();
    let claimed = take_claims && !reference_ran && unconfirmed && !certified;
    // A converged answer that did not verify: the reference solver gets its own try.
    let attempt = match solver.fallback() {
        Some(reference) if !first.verified() && !reference_ran && !claimed && !certified => {
            let why = format!(
                "{}'s answer (status '{}') did not verify; re-solved by {}",
                solver.name(),
                first.status.as_str(),
                reference.name()
            );
            let solved = solve_design(&built, relax, |p| {
                solve_tied(p, &ties, |q| {
                    Ok(crate::lmi::auto::Solved {
                        solution: reference.solve(q)?,
                        by: reference,
                        note: Some(why),
                    })
                })
            })?;
            attempt_of(model, cond, (&built, tied), solved)?
        }
        _ => first,
    };
    Ok((attempt, claimed))
}

/// The check of a probe's stop without an answer as an infeasibility certificate, when it
/// certifies: the dual point it proposes, `Z ⪰ 0`, gives `‖x‖ ≥ ⟨−F_0, Z⟩ / ‖A* Z‖` for every
/// solution (theory.md §13), whatever the solver claimed. Used when the stop's primal point
/// does not verify: the probe's failing end is then proved and needs no confirmation. Why:
/// `attitude_fastest`'s failing end (λ = 0.0029) broke tsfc-ipm down after 15 iterations,
/// and its confirmation ran tsfc-ipm again and then Clarabel (0.45 s, a certificate of
/// radius 8.2e6); the stop's own dual point gives 4.7e7.
fn stopped_certificate(
    built: &crate::theorems::BuiltProblem,
    sol: &crate::lmi::SdpSolution,
    take_claims: bool,
) -> Option<InfeasibilityCheck> {
    let stopped = take_claims && sol.status.is_unanswered() && sol.dual.is_some();
    let check = stopped.then(|| crate::verify::infeasibility::check(&built.problem, sol))?;
    check.certified().then_some(check)
}

/// Solves a design SDP with `solve`: as built, or, with `relax` and a design whose required
/// steps must fit, without its `τ ≤ 1` and the answer lifted back onto the SDP as built
/// ([`ScaleBound`](crate::theorems::ellipsoid::ScaleBound)). Also returns the relaxed
/// answer's τ when it converged (above 1: the steps do not fit). Only a decay search's probes relax: they
/// converge on the rate where the SDP with `τ ≤ 1` is feasible or infeasible by a hair.
/// A design at a given rate keeps its own SDP: there the relaxed SDP gained nothing and
/// Clarabel's answer of it lost accuracy (`altitude_lag_pdlf_fly`: almost-solved, a vertex
/// condition violated by 1.8e-10 relative, against solved and verified with `τ ≤ 1`).
fn solve_design<'a>(
    built: &crate::theorems::BuiltProblem,
    relax: bool,
    solve: impl FnOnce(&crate::lmi::LmiProblem) -> Result<crate::lmi::auto::Solved<'a>>,
) -> Result<(crate::lmi::auto::Solved<'a>, Option<f64>)> {
    let Some(bound) = built.scale_bound.as_ref().filter(|_| relax) else {
        return Ok((solve(&built.problem)?, None));
    };
    let mut solved = solve(&bound.relaxed(&built.problem))?;
    let tau = bound.lift(&built.problem, &mut solved.solution);
    Ok((solved, tau))
}

/// Solves `p` with `solve`, tied ([`LmiProblem::tied`](crate::lmi::LmiProblem::tied)) when
/// `ties` tie anything, and the answer carried back onto `p`: every check after this one
/// (certificate, verification, optimality bound, Farkas certificate) is of `p` itself.
fn solve_tied<'a>(
    p: &crate::lmi::LmiProblem,
    ties: &[(crate::lmi::VarId, crate::lmi::VarId)],
    solve: impl FnOnce(&crate::lmi::LmiProblem) -> Result<crate::lmi::auto::Solved<'a>>,
) -> Result<crate::lmi::auto::Solved<'a>> {
    let Some(tied) = p.tied(ties) else {
        return solve(p);
    };
    let mut solved = solve(&tied.problem)?;
    solved.solution = tied.expand(solved.solution);
    Ok(solved)
}

/// The certificate of one solve and its independent verification; `tau`: the relaxed
/// answer's τ, and above 1 its lifted dual point is checked as a Farkas certificate;
/// `tied`: the size of the SDP with the twin rules' variables shared, when it ran.
fn attempt_of(
    model: &TsModel,
    cond: &dyn Condition,
    (built, tied): (&crate::theorems::BuiltProblem, Option<TiedSdp>),
    (solved, tau): (crate::lmi::auto::Solved<'_>, Option<f64>),
) -> Result<Attempt> {
    let exceeded = tau.is_some_and(|t| t > 1.0);
    let sol = solved.solution;
    let mut notes: Vec<String> = solved.note.into_iter().collect();
    if exceeded {
        notes.push(format!(
            "the required steps do not fit: tau = {:.6e} > 1 (theory.md §10); the dual point, with the multiplier of tau <= 1, is checked as a Farkas certificate",
            sol.objective
        ));
    }
    // A candidate exists unless the solver certified infeasibility; verify it whatever the
    // status said (a verified candidate is a proof; "solved" alone is not).
    let mut cert = None;
    if !sol.status.claims_infeasible() && !sol.x.is_empty() && sol.x.iter().all(|v| v.is_finite()) {
        cert = cond.certificate(built, &sol.x);
        if cert.is_none() {
            notes.push(
                "the solver's Lyapunov matrix is not positive definite (or the slack is singular): no gains".into(),
            );
        }
    }
    let verification = cert
        .as_ref()
        .map(|c| verify(&crate::theorems::claim(model, cond, c), Some(&cond.required(model, c))))
        .transpose()?;
    let infeasibility =
        (sol.status.claims_infeasible() || exceeded).then(|| crate::verify::infeasibility::check(&built.problem, &sol));
    let solution_norm = cert.is_some().then(|| sol.x.iter().map(|v| v * v).sum::<f64>().sqrt());
    let mut att = Attempt {
        solver: solved.by.name().to_string(),
        kkt: solved.by.factorization(),
        status: sol.status,
        iterations: sol.iterations,
        solve_time_s: sol.solve_time_s,
        objective: sol.objective,
        variables: built.problem.n_scalars(),
        lmis: built.lmis,
        pairs_dropped: built.pairs_dropped,
        tied,
        cert,
        verification,
        infeasibility,
        optimality: None,
        solution_norm,
        notes,
        relaxed_tau: tau.filter(|t| t.is_finite() && *t > 0.0),
    };
    if att.verified() {
        att.optimality = crate::verify::optimality::bound(&built.problem, &sol);
    }
    Ok(att)
}

/// The size of the SDP with twin rules' variables shared (`twins`: each rule's first twin),
/// when they share any. Tied once more here, for its size, once per attempt (the solve
/// ties the problem it is given, which a decay probe relaxes first).
fn tied_sdp(
    twins: &[usize],
    built: &crate::theorems::BuiltProblem,
    ties: &[(crate::lmi::VarId, crate::lmi::VarId)],
) -> Option<TiedSdp> {
    let tied = built.problem.tied(ties)?;
    Some(TiedSdp {
        rules: twins.iter().enumerate().filter(|&(i, &j)| i == j).count(),
        variables: tied.problem.n_scalars(),
        lmis: tied.n_constraints(),
    })
}

/// How a bisection solves its probes. Why: most probes of a decay search fail, and on the
/// default solver each failing probe ran tsfc-ipm to its infeasibility claim and then
/// Clarabel for the verdict (`attitude_fly`: 14 solves, 1.42 s; 0.59 s with tsfc-ipm
/// alone; a claim whose Farkas certificate checks is now kept without Clarabel, theory.md
/// §13). With `fast`, a probe takes the fast path's infeasibility claim, or its stop
/// without an answer, as failing, and everything else (a verified answer, an answer that
/// did not verify) is decided as by [`attempt`]; the bracket's failing end, when such a
/// claim or stop decided it and its dual point does not check as a certificate
/// ([`stopped_certificate`]), is confirmed by the full solver before it is reported, and if
/// the confirmation contradicts it the search runs again without `fast`. Why the stops:
/// near λ = 0 `attitude_fastest`'s SDP has solutions only of norm 1e8 and more, tsfc-ipm
/// breaks down on the infeasible probes, and Clarabel took 0.5–0.9 s on each of two to
/// claim their infeasibility (7 iterations); only the one at the failing end is needed.
struct Probe<'a> {
    solver: &'a dyn SdpSolver,
    fast: bool,
}

impl Probe<'_> {
    /// The attempt, and whether a fast infeasibility claim (unconfirmed) decided it.
    fn run(&self, model: &TsModel, t: &TheoremSpec) -> Result<(Attempt, bool)> {
        attempt_taking_claims(model, condition(t, model).as_ref(), self.solver, self.fast, true)
    }

    /// The full solver's attempt at `t`, to confirm a fast claim.
    fn confirm(&self, model: &TsModel, t: &TheoremSpec) -> Result<Attempt> {
        attempt_taking_claims(model, condition(t, model).as_ref(), self.solver, false, true).map(|(a, _)| a)
    }
}

/// `search` with fast probes, and again with full ones when its failing end did not stand
/// the full solver's check (see [`Probe`]).
fn confirmed_search(solver: &dyn SdpSolver, search: impl Fn(&Probe) -> Result<Found>) -> Result<Found> {
    let found = search(&Probe { solver, fast: true })?;
    if found.confirmed {
        Ok(found)
    } else {
        search(&Probe { solver, fast: false })
    }
}

/// The theorem spec of Theorem 4 with another λ.
fn with_lambda(t: &TheoremSpec, lambda: f64) -> TheoremSpec {
    let mut t = t.clone();
    if let TheoremSpec::KlugPdlf { decay, .. } = &mut t {
        *decay = Decay::Lambda(lambda);
    }
    t
}

/// What a decay search found: the attempt at the verified end, the rate there, the bracket,
/// the solve count, and whether the bracket's failing end stood the full solver's check.
struct Found {
    best: Attempt,
    rate: f64,
    bracket: [f64; 2],
    solves: usize,
    confirmed: bool,
    /// The check of the failing end's infeasibility claim, when its solve made one.
    failing_end: Option<InfeasibilityCheck>,
}

impl Found {
    /// The search ended at its first end, which failed on the full solver: the design's
    /// verdict, at `rate`.
    fn verdict(best: Attempt, rate: f64, solves: usize) -> Found {
        let (bracket, confirmed) = ([rate, rate], true);
        Found {
            best,
            rate,
            bracket,
            solves,
            confirmed,
            failing_end: None,
        }
    }
}

/// Bisection on λ for Theorem 4: the smallest verified-feasible λ in (0, 1] (feasibility is
/// monotone in λ).
fn decay_search(model: &TsModel, t: &TheoremSpec, solver: &dyn SdpSolver) -> Result<Found> {
    confirmed_search(solver, |p| lambda_bisection(model, t, p))
}

fn lambda_bisection(model: &TsModel, t: &TheoremSpec, probe: &Probe) -> Result<Found> {
    // λ = 1 is the design's verdict when it fails: the full solver decides it.
    let best = attempt(model, condition(&with_lambda(t, 1.0), model).as_ref(), probe.solver)?;
    let solves = 1;
    if !best.verified() {
        return Ok(Found::verdict(best, 1.0, solves));
    }
    let ends = Ends {
        ok: 1.0,
        fail: 0.0,
        fail_claimed: false,
        fail_check: None,
        best,
        solves,
        fail_tau: None,
    };
    bisect(
        model,
        probe,
        &|l| with_lambda(t, l),
        ends,
        (&|ok, fail| ok - fail <= 1e-3, 0.5e-3),
        40,
    )
}

/// A bisection's state: the verified end and its attempt, the failing end (either may be
/// the larger rate), whether an unconfirmed fast claim decided it and the check of its
/// infeasibility claim, the solves so far, and the ends' relaxed τ where their probes
/// gave one ([`Attempt::relaxed_tau`]).
struct Ends {
    ok: f64,
    fail: f64,
    fail_claimed: bool,
    fail_check: Option<InfeasibilityCheck>,
    best: Attempt,
    solves: usize,
    fail_tau: Option<f64>,
}

impl Ends {
    /// The relaxed τ of a failing probe, when it shows that the steps do not fit (τ > 1).
    fn failing_tau(a: &Attempt) -> Option<f64> {
        a.relaxed_tau.filter(|t| *t > 1.0)
    }
}

/// The next rate of a bisection, by the ITP method (Oliveira and Takahashi 2021:
/// interpolate, truncate, project). Why: a constrained design's decay search whose required
/// steps must fit has, at every probe that converged, τ(rate), monotone in the rate, and the
/// fastest rate is where τ reaches 1 (theory.md §10). Bisection ignores those values and
/// took 11 probes from `attitude_fly`'s bracket [1, 4] to 0.1 %. ITP steps toward the root
/// of ln τ interpolated between the ends (regula falsi), truncated toward the midpoint by
/// `κ₁ w²` so that both ends move, and projected into a shrinking interval around the
/// midpoint so that it never needs more than one probe more than bisection to reach the
/// tolerance `2ε`. Without both ends' τ it takes the midpoint.
struct Itp {
    eps: f64,
    kappa1: f64,
    n_max: f64,
    step: f64,
}

impl Itp {
    /// ITP from the bracket `(ok, fail)` to a bracket of width `2 eps` (κ₂ = 2, n₀ = 1).
    fn new(ok: f64, fail: f64, eps: f64) -> Itp {
        let w0 = (fail - ok).abs();
        let n_half = (w0 / (2.0 * eps)).log2().ceil().max(0.0);
        Itp {
            eps,
            kappa1: 0.2 / w0,
            n_max: n_half + 1.0,
            step: 0.0,
        }
    }

    /// The next probe strictly between `ok` and `fail`, with their relaxed τ when known
    /// (τ ≤ 1 at `ok`, τ > 1 at `fail`).
    fn next(&mut self, (ok, ok_tau): (f64, Option<f64>), (fail, fail_tau): (f64, Option<f64>)) -> f64 {
        let w = fail - ok;
        let half = 0.5 * (ok + fail); // bisection's midpoint, to the bit
        let radius = (self.eps * 2f64.powf(self.n_max - self.step) - 0.5 * w.abs()).max(0.0);
        self.step += 1.0;
        let (Some(ya), Some(yb)) = (ok_tau.map(|t| t.ln().min(0.0)), fail_tau.map(f64::ln)) else {
            return half;
        };
        if !(ya.is_finite() && yb.is_finite() && yb > ya) {
            return half;
        }
        let falsi = ok + w * (-ya / (yb - ya));
        let sigma = (half - falsi).signum();
        let delta = self.kappa1 * w * w;
        let truncated = if delta <= (half - falsi).abs() {
            falsi + sigma * delta
        } else {
            half
        };
        if (truncated - half).abs() <= radius {
            truncated
        } else {
            half - sigma * radius
        }
    }
}

/// Bisects (by [`Itp`], to half-width `eps`) until `close(ok, fail)` or `max_solves`, then
/// confirms a claimed failing end (see [`Probe`]); `at` is the theorem spec at a rate.
/// `close` must hold once `|ok − fail| ≤ 2 eps`.
fn bisect(
    model: &TsModel,
    probe: &Probe,
    at: &dyn Fn(f64) -> TheoremSpec,
    mut e: Ends,
    (close, eps): (&dyn Fn(f64, f64) -> bool, f64),
    max_solves: usize,
) -> Result<Found> {
    let mut itp = Itp::new(e.ok, e.fail, eps);
    while !close(e.ok, e.fail) && e.solves < max_solves {
        let mid = itp.next((e.ok, e.best.relaxed_tau), (e.fail, e.fail_tau));
        let (a, claimed) = probe.run(model, &at(mid))?;
        e.solves += 1;
        if a.verified() {
            (e.ok, e.best) = (mid, a);
        } else {
            e.fail_tau = Ends::failing_tau(&a);
            (e.fail, e.fail_claimed, e.fail_check) = (mid, claimed, a.infeasibility);
        }
    }
    let mut confirmed = true;
    if e.fail_claimed {
        let full = probe.confirm(model, &at(e.fail))?;
        confirmed = !full.verified();
        e.fail_check = full.infeasibility;
    }
    Ok(Found {
        best: e.best,
        rate: e.ok,
        bracket: [e.ok.min(e.fail), e.ok.max(e.fail)],
        solves: e.solves + usize::from(e.fail_claimed),
        confirmed,
        failing_end: e.fail_check,
    })
}

fn rows_of(m: &faer::Mat<f64>) -> Rows {
    to_rows(m.as_ref())
}

/// Synthesizes one design on its model and verifies the answer: the design's entry in the
/// results file (infeasible and unverified designs are verdicts, not errors).
pub fn synthesize(spec: &Spec, design: &DesignSpec, model: &TsModel, solver: &dyn SdpSolver) -> Result<DesignResult> {
    synthesize_capped(spec, design, model, solver, crate::limits::MAX_DESIGN_RULES)
}

/// [`synthesize`] with a rule cap other than the default.
fn synthesize_capped(
    spec: &Spec,
    design: &DesignSpec,
    model: &TsModel,
    solver: &dyn SdpSolver,
    max_rules: usize,
) -> Result<DesignResult> {
    refuse_unusable(spec, design, model, max_rules)?;
    let period = model.time.period();
    let (theorem, alpha_search) = alpha_search(&design.theorem, model, solver)?;
    let cond = condition(&theorem, model);
    let (att, decay, search) = match alpha_search {
        Some((a, s)) => (a, None, Some(s)),
        None => {
            let (a, d) = solve(design, model, cond.as_ref(), solver)?;
            (a, d, None)
        }
    };
    let ctrl = controllability::check_model(model)?;
    let uncontrollable_rules: Vec<usize> = ctrl.iter().filter(|c| !c.controllable).map(|c| c.rule).collect();
    let verified = att.verified();
    let cert = att.cert.as_ref().filter(|_| verified);
    let compensation = compensation_info(model);
    let mut warnings = att.notes.clone();
    warnings.extend(model_warnings(model, &uncontrollable_rules));
    warnings.extend(answer_warnings(design, &att, period));
    warnings.extend(cap_warning(&theorem, model, cert));
    if compensation.as_ref().is_some_and(|c| !c.exact_for_blend) {
        warnings
            .push("B differs between rules: the blended compensation cancels G exactly only at the vertices".into());
    }
    let (settings, relaxation, mpc) = theorem_info(&theorem, cert);
    let constraints = constraints_info(&theorem, model, &att, search.as_ref());
    let mut control_law = CONTROL_LAW.to_string();
    if compensation.is_some() {
        control_law.push_str(" + sum_i h_i Gamma_i w");
    }
    Ok(DesignResult {
        name: design.name.clone(),
        subsystem: spec.subsystems[design.subsystem].name.clone(),
        theorem: cond.id(),
        settings,
        time: TimeKind::of(&model.time),
        period,
        states: model.states.clone(),
        inputs: model.inputs.clone(),
        control_law,
        premises: premise_info(spec, design, model),
        rules: model
            .rules
            .iter()
            .enumerate()
            .map(|(i, r)| RuleResult::from_vertex(r, cert.map(|c| rows_of(&c.gains[i]))))
            .collect(),
        model: ModelInfo {
            rules: model.rules.len(),
            exactness_max_rel_error: model.exactness.max_rel_error,
            exactness_points: model.exactness.points,
            redundant_premises: model.redundant_premises.clone(),
            integral_outputs: model.integral_outputs.clone(),
            common_b: model.common_b(),
            uncontrollable_rules,
            zoh_blend_error: model.zoh_blend_error,
            equilibrium_input: model.equilibrium_input(),
            actuator: model.actuator.map(|a| crate::results::LagInfo {
                lag: a.lag,
                gain: a.gain,
            }),
        },
        lyapunov: cert.map(lyapunov_matrices),
        relaxation,
        discretization: DiscretizationInfo::of(&model.time),
        compensation,
        decay: decay.map(|d| d.info(period)),
        mpc,
        constraints,
        feasible: verified,
        verdict: verdict(&att),
        verification: att.verification,
        infeasibility: att.infeasibility,
        optimality: att.optimality,
        certified_region: None,
        solver: SolverInfo {
            name: att.solver.clone(),
            status: att.status,
            iterations: att.iterations,
            solve_time_s: att.solve_time_s,
            objective: att.objective,
            variables: att.variables,
            lmis: att.lmis,
            pairs_dropped: att.pairs_dropped,
            tied: att.tied,
            kkt: att.kkt,
        },
        warnings,
    })
}

/// The premises with their bounds and declared boxes, as the results file records them.
fn premise_info(spec: &Spec, design: &DesignSpec, model: &TsModel) -> Vec<PremiseInfo> {
    model
        .premises
        .iter()
        .map(|p| PremiseInfo {
            name: p.name.clone(),
            expr: p.expr.clone(),
            bounds: [p.lo, p.hi],
            state_box: spec.subsystems[design.subsystem]
                .premises
                .iter()
                .find(|sp| sp.name == p.name)
                .and_then(|sp| sp.state_box.clone()),
        })
        .collect()
}

/// Designs that cannot be posed: a measured external input that B cannot cancel (theory.md
/// §2; refused rather than ignored) and MPC weights that are not positive.
fn refuse_unusable(spec: &Spec, design: &DesignSpec, model: &TsModel, cap: usize) -> Result<()> {
    let sub = &spec.subsystems[design.subsystem];
    let rules = model.rules.len();
    if rules > cap {
        return Err(TsfcError::Spec {
            file: spec.file.clone(),
            key: format!("designs.{}", design.name),
            location: None,
            message: format!(
                "subsystems.{} has {rules} rules: the design conditions pair every two rules, {} LMIs, beyond the cap of {cap} rules ({} pair LMIs; `synth --max-rules` raises it); fewer premises make fewer rules (`tsfc rules` shows the redundant ones)",
                sub.name,
                rules * (rules + 1) / 2,
                cap * (cap + 1) / 2
            ),
        });
    }
    if let Some(c) = &model.compensation
        && let Some(rule) = c.unmatched_rule
    {
        return Err(TsfcError::Spec {
            file: spec.file.clone(),
            key: format!("subsystems.{}.G", sub.name),
            location: None,
            message: format!(
                "the external input term is not matched by the input at rule {rule} (no Γ with B Γ = −G; relative residual {:.2e} > {:.0e}): it cannot be cancelled, so design '{}' is refused",
                c.max_residual, c.tolerance, design.name
            ),
        });
    }
    refuse_offset_feedforward(spec, design, model)?;
    if let TheoremSpec::FengMpc(m) = &design.theorem
        && let Err(msg) = FengMpc::new(m).weights_ok()
    {
        return Err(TsfcError::Spec {
            file: spec.file.clone(),
            key: format!("designs.{}", design.name),
            location: None,
            message: msg,
        });
    }
    Ok(())
}

/// A feedforward that holds the plant at `x = 0` in no blend of the rules, in a design
/// without integral action: the law would hold its reference off, and the certificate (about
/// `x → 0` of the model without its constant term) would not cover the plant it runs on.
fn refuse_offset_feedforward(spec: &Spec, design: &DesignSpec, model: &TsModel) -> Result<()> {
    let m = model.inputs.len();
    let ff = match &design.theorem {
        TheoremSpec::FengMpc(mpc) => mpc.feedforward.clone(),
        t => {
            let mut ff = vec![0.0; m];
            for b in t.constraints().map_or(&[][..], |c| &c.input_bounds) {
                ff[b.input] = b.feedforward;
            }
            ff
        }
    };
    if !model.integral_outputs.is_empty() || ff.len() != m || ff.iter().all(|&v| v == 0.0) {
        return Ok(());
    }
    let Some(row) = model.feedforward_offset(&ff) else {
        return Ok(());
    };
    let needed = model
        .equilibrium_input()
        .map_or("0: the model has no constant term".to_string(), |e| {
            format!("by rule {e:?}")
        });
    Err(TsfcError::Spec {
        file: spec.file.clone(),
        key: format!("designs.{}.feedforward", design.name),
        location: None,
        message: format!(
            "{ff:?} holds the plant at x = 0 in no blend of the rules (row {} of B_i u_ff + c_i has one sign in every rule), and the design has no integral action: the law would hold its reference off; give the input that holds x = 0 ({needed}) or add integral action",
            model.states[row]
        ),
    })
}

/// The theorem spec with another decay rate (Theorems 1 and 3).
fn with_alpha(t: &TheoremSpec, a: f64) -> TheoremSpec {
    let mut t = t.clone();
    if let TheoremSpec::TanakaWang { alpha, .. } | TheoremSpec::DRegion { alpha, .. } = &mut t {
        *alpha = a;
    }
    t
}

/// For a constrained Theorem 1/3 design with `decay_search = true`: the largest verified
/// decay rate α by bisection (feasibility is monotone: `2α'X ⪯ 2αX` for α' ≤ α), the theorem
/// spec at that α and the attempt there. Otherwise the theorem spec unchanged and `None`.
fn alpha_search(
    t: &TheoremSpec,
    model: &TsModel,
    solver: &dyn SdpSolver,
) -> Result<(TheoremSpec, Option<(Attempt, AlphaSearch)>)> {
    // Theorem 4's `decay_search` is its λ search, never set in its constraints.
    let searching = t.constraints().is_some_and(|c| c.decay_search);
    if !searching {
        return Ok((t.clone(), None));
    }
    let found = confirmed_search(solver, |p| alpha_bisection(model, t, p))?;
    let search = AlphaSearch {
        alpha: found.rate,
        bracket: found.bracket,
        solves: found.solves,
        failing_end: found.failing_end,
        verified_norm: found.best.solution_norm.filter(|_| found.best.verified()),
    };
    Ok((with_alpha(t, found.rate), Some((found.best, search))))
}

/// Grows the bracket from α = 1, then bisects to 0.1 % of the rate (steered by the probes'
/// relaxed τ, [`Itp`]). α = 0 is solved only
/// when α = 1 fails (feasibility is monotone, so a verified α = 1 makes it unnecessary), by
/// the full solver: it is the design's verdict when it fails too.
fn alpha_bisection(model: &TsModel, t: &TheoremSpec, probe: &Probe) -> Result<Found> {
    let run = |a: f64| probe.run(model, &with_alpha(t, a));
    let (first, first_claimed) = run(1.0)?;
    let mut solves = 1;
    let (mut lo, mut hi, mut best, hi_claimed, hi_check, hi_tau);
    if first.verified() {
        (lo, hi, best) = (1.0, 4.0, first);
        loop {
            let (a, claimed) = run(hi)?;
            solves += 1;
            if !a.verified() || hi >= 1e6 || solves >= 60 {
                hi_claimed = claimed && !a.verified();
                let failed = !a.verified();
                hi_tau = Ends::failing_tau(&a).filter(|_| failed);
                hi_check = a.infeasibility.filter(|_| failed);
                break;
            }
            (lo, best) = (hi, a);
            hi *= 4.0;
        }
    } else {
        best = attempt(model, condition(&with_alpha(t, 0.0), model).as_ref(), probe.solver)?;
        solves += 1;
        if !best.verified() {
            return Ok(Found::verdict(best, 0.0, solves));
        }
        hi_tau = Ends::failing_tau(&first);
        (lo, hi, hi_claimed, hi_check) = (0.0, 1.0, first_claimed, first.infeasibility);
    }
    let ends = Ends {
        ok: lo,
        fail: hi,
        fail_claimed: hi_claimed,
        fail_check: hi_check,
        best,
        solves,
        fail_tau: hi_tau,
    };
    // 2 eps = 0.1 % of the verified end, a lower bound of the failing one: `close` then holds
    let eps = 0.5e-3 * lo.max(1e-3);
    bisect(
        model,
        probe,
        &|a| with_alpha(t, a),
        ends,
        (&|ok, fail| fail - ok <= 1e-3 * fail, eps),
        60,
    )
}

/// What a constrained Theorem 1/3 design recorded: its limits by name and the objective's
/// value.
fn constraints_info(
    t: &TheoremSpec,
    model: &TsModel,
    att: &Attempt,
    search: Option<&AlphaSearch>,
) -> Option<ConstraintsInfo> {
    let limits = constraint_limits(t, model)?;
    Some(ConstraintsInfo {
        tau: att.verified().then_some(att.objective),
        decay_search: search.cloned(),
        ..limits
    })
}

/// A constrained design's limits by name as its spec states them (faces of redundant
/// premises left out, as the design leaves them out), without the run's answers (`tau`,
/// `decay_search`); `None` for an unconstrained design. `tsfc verify --spec` compares them.
pub(crate) fn constraint_limits(t: &TheoremSpec, model: &TsModel) -> Option<ConstraintsInfo> {
    let c = t.constraints()?;
    if c.is_empty() {
        return None;
    }
    Some(ConstraintsInfo {
        input_bounds: c
            .input_bounds
            .iter()
            .map(|b| InputBoundInfo {
                input: model.inputs[b.input].clone(),
                bounds: [b.lo, b.hi],
                feedforward: b.feedforward,
            })
            .collect(),
        faces: c
            .faces
            .iter()
            .filter(|f| !model.redundant_premises.contains(&f.premise))
            .map(|f| FaceInfo {
                premise: f.premise.clone(),
                state: model.states[f.state].clone(),
                bounds: [f.lo, f.hi],
            })
            .collect(),
        steps: c
            .steps
            .iter()
            .map(|(_, name, size)| StepInfo {
                state: name.clone(),
                size: *size,
            })
            .collect(),
        maximize_step: c.maximize_step.as_ref().map(|(_, n)| n.clone()),
        tau: None,
        decay_search: None,
    })
}

/// Theorem 4's decay: λ, and the bisection's bracket, solves and failing end's check when
/// `decay_search = true`.
struct DecayFound {
    lambda: f64,
    bracket: Option<[f64; 2]>,
    solves: Option<usize>,
    failing_end: Option<InfeasibilityCheck>,
    verified_norm: Option<f64>,
}

impl DecayFound {
    /// The results file's record of it, at the design's `period`.
    fn info(self, period: Option<f64>) -> DecayInfo {
        DecayInfo {
            lambda: self.lambda,
            radius: self.lambda.sqrt(),
            alpha: period.map_or(f64::NAN, |t| -self.lambda.ln() / (2.0 * t)),
            search_bracket: self.bracket,
            search_solves: self.solves,
            search_failing_end: self.failing_end,
            search_verified_norm: self.verified_norm,
        }
    }
}

/// One solve and verification, or Theorem 4's decay search; the decay for Theorem 4.
fn solve(
    design: &DesignSpec,
    model: &TsModel,
    cond: &dyn Condition,
    solver: &dyn SdpSolver,
) -> Result<(Attempt, Option<DecayFound>)> {
    let TheoremSpec::KlugPdlf { decay, .. } = &design.theorem else {
        return Ok((attempt(model, cond, solver)?, None));
    };
    if let Decay::Search = decay {
        let found = decay_search(model, &design.theorem, solver)?;
        let decay = DecayFound {
            lambda: found.rate,
            bracket: Some(found.bracket),
            solves: Some(found.solves),
            failing_end: found.failing_end,
            verified_norm: found.best.solution_norm.filter(|_| found.best.verified()),
        };
        return Ok((found.best, Some(decay)));
    }
    let att = attempt(model, cond, solver)?;
    let lambda = att
        .cert
        .as_ref()
        .and_then(|c| match c.lyapunov {
            Lyapunov::Pdlf { lambda, .. } => Some(lambda),
            _ => None,
        })
        .unwrap_or_else(|| lambda_of(&design.theorem, model.time.period()));
    let decay = DecayFound {
        lambda,
        bracket: None,
        solves: None,
        failing_end: None,
        verified_norm: None,
    };
    Ok((att, Some(decay)))
}

fn verdict(att: &Attempt) -> Verdict {
    if att.verified() {
        Verdict::Feasible
    } else if att.infeasibility.as_ref().is_some_and(InfeasibilityCheck::certified) {
        Verdict::Infeasible
    } else if att.status.is_converged() {
        Verdict::NotVerified
    } else {
        Verdict::Inconclusive
    }
}

/// What the model itself warns of: uncontrollable vertices, redundant premises, an
/// approximate ZOH blend.
fn model_warnings(model: &TsModel, uncontrollable_rules: &[usize]) -> Vec<String> {
    let mut warnings = Vec::new();
    if !uncontrollable_rules.is_empty() {
        warnings.push(format!(
            "rules {uncontrollable_rules:?} are not controllable (see `tsfc check-controllability`)"
        ));
    }
    if !model.redundant_premises.is_empty() {
        warnings.push(format!(
            "premises {:?} are redundant: the vertex matrices do not depend on them, so the model has duplicate rules (the SDPs share their variables; without those premises the law and the generated code have fewer rules)",
            model.redundant_premises
        ));
    }
    if let Some(e) = model.zoh_blend_error
        && e > 1e-6
    {
        warnings.push(format!(
            "ZOH vertices blend to the ZOH of the blended model only approximately (max relative error {e:.2e})"
        ));
    }
    warnings
}

/// What the answer warns of: a status short of `solved`, unstable cross loops, poles at the
/// edge of the certified disk, a disk that reaches the right half-plane.
fn answer_warnings(design: &DesignSpec, att: &Attempt, period: Option<f64>) -> Vec<String> {
    let mut warnings = Vec::new();
    let verified = att.verified();
    if verified && att.status != SolverStatus::Solved {
        warnings.push(format!(
            "solver status was '{}'; the design is accepted only because independent verification passed",
            att.status.as_str()
        ));
    }
    if let Some(v) = &att.verification {
        let unstable_cross = if period.is_some() {
            v.max_cross_radius >= 1.0
        } else {
            v.max_cross_real >= 0.0
        };
        if verified && unstable_cross {
            warnings.push(format!(
                "some cross loops A_i - B_i K_j (i != j) are unstable on their own ({}); they are not certified individually (the blended loop is)",
                if period.is_some() { format!("spectral radius up to {:.4}", v.max_cross_radius) } else { format!("real part up to {:.4}", v.max_cross_real) }
            ));
        }
        if let Some(r) = &v.region
            && verified
            && !r.local_poles_inside
        {
            warnings.push(
                "a local pole lies outside the certified disk although the LMIs verified (numerical edge case)".into(),
            );
        }
    }
    if let TheoremSpec::DRegion { center, radius, .. } = design.theorem
        && center + radius >= 0.0
    {
        warnings.push(format!(
            "the disk (center {center}, radius {radius}) reaches the right half-plane; stability still comes from the Theorem 1 conditions"
        ));
    }
    warnings
}

/// A constrained design whose certified shape reaches the SDP's size cap
/// ([`crate::theorems::ellipsoid::size_cap`]): its largest step or scale was set by that cap,
/// not by the design's limits, which leave the ellipsoid unbounded in some direction.
fn cap_warning(theorem: &TheoremSpec, model: &TsModel, cert: Option<&Certificate>) -> Option<String> {
    use crate::theorems::ellipsoid;
    let e = ellipsoid::design_of(theorem.constraints()?, model)?;
    let shapes: Vec<&faer::Mat<f64>> = match &cert?.lyapunov {
        Lyapunov::Quadratic { x } => vec![x],
        Lyapunov::Pdlf { q, .. } => q.iter().collect(),
        Lyapunov::Mpc { .. } => return None,
    };
    let cap = ellipsoid::size_cap(&e);
    let largest = shapes
        .iter()
        .filter_map(|s| crate::linalg::sym_eigenvalues(s.as_ref()).ok())
        .flatten()
        .fold(0.0, f64::max);
    (largest >= 0.99 * cap).then(|| {
        format!(
            "the ellipsoid reaches the SDP's size cap (largest eigenvalue of the shape {largest:.4e}, cap {cap:.4e} = 1e6 times the data's squared length scale): the design's limits leave it unbounded in some direction, so the certified step or scale was set by tsfc's cap, not by the limits (larger ones may be certifiable; a decay rate, decay_search, or limits on more states bound it)"
        )
    })
}

/// The certificate's matrices by name, with `P = X⁻¹` for a quadratic certificate.
fn lyapunov_matrices(c: &Certificate) -> IndexMap<String, Rows> {
    let mut m: IndexMap<String, Rows> = c.named_matrices().into_iter().map(|(n, v)| (n, rows_of(v))).collect();
    if let Lyapunov::Quadratic { x } = &c.lyapunov
        && let Some(p) = inverse_spd(x.as_ref())
    {
        m.insert("P".into(), rows_of(&p));
    }
    m
}

/// The measured-input compensation Γ_i (theory.md §2), when the model has G.
pub(crate) fn compensation_info(model: &TsModel) -> Option<CompensationInfo> {
    let c = model.compensation.as_ref()?;
    let gs = c.gammas.as_ref()?;
    Some(CompensationInfo {
        external: model.external.clone(),
        law: crate::results::COMPENSATION_LAW.into(),
        max_residual: c.max_residual,
        rules: gs
            .iter()
            .enumerate()
            .map(|(i, g)| GammaRule {
                index: i + 1,
                gamma: rows_of(g),
                g: model.rules[i].g.as_ref().map(rows_of),
            })
            .collect(),
        exact_for_blend: model.common_b(),
    })
}

/// The theorem's settings, relaxation and (for MPC) its quantities.
pub(crate) fn theorem_info(
    theorem: &TheoremSpec,
    cert: Option<&Certificate>,
) -> (IndexMap<String, f64>, Option<Relaxation>, Option<MpcInfo>) {
    let mut settings = IndexMap::new();
    match theorem {
        TheoremSpec::TanakaWang { relaxation, alpha, .. } => {
            if *alpha > 0.0 {
                settings.insert("alpha".to_string(), *alpha);
            }
            (settings, Some(*relaxation), None)
        }
        TheoremSpec::DRegion {
            center, radius, alpha, ..
        } => {
            settings.insert("center".to_string(), *center);
            settings.insert("radius".to_string(), *radius);
            if *alpha > 0.0 {
                settings.insert("alpha".to_string(), *alpha);
            }
            (settings, None, None)
        }
        TheoremSpec::KlugPdlf {
            decay,
            common_q,
            relaxation,
            ..
        } => {
            settings.insert("common_q".to_string(), f64::from(u8::from(*common_q)));
            if let Decay::Alpha(a) = decay {
                settings.insert("alpha".to_string(), *a);
            }
            (settings, Some(*relaxation), None)
        }
        TheoremSpec::FengMpc(m) => (settings, None, Some(mpc_info(m, cert))),
    }
}

fn mpc_info(m: &crate::spec::MpcSpec, cert: Option<&Certificate>) -> MpcInfo {
    let scalars = cert.and_then(|c| match c.lyapunov {
        Lyapunov::Mpc { gamma, cost_bound, .. } => Some((gamma, cost_bound)),
        _ => None,
    });
    MpcInfo {
        gamma: scalars.map_or(f64::NAN, |s| s.0),
        x0: m.x0.clone(),
        cost_bound: scalars.map_or(f64::NAN, |s| s.1),
        q: m.q.clone(),
        r: m.r.clone(),
        y: cert
            .and_then(|c| {
                let x = c.x()?;
                Some(c.gains.iter().map(|k| rows_of(&(k * x * faer::Scale(-1.0)))).collect())
            })
            .unwrap_or_default(),
        input_bound_imposed: FengMpc::new(m).u_max.clone(),
        input_bounds: m
            .input_bounds
            .as_ref()
            .map(|b| b.iter().map(|&(lo, hi)| [lo, hi]).collect()),
        feedforward: m.feedforward.clone(),
        output_bounds: m.output_bounds.iter().map(|(_, n, b)| (n.clone(), *b)).collect(),
    }
}

/// Theorem 4's λ as the spec fixes it (1 for the other theorems and for `decay_search`).
pub(crate) fn lambda_of(t: &TheoremSpec, period: Option<f64>) -> f64 {
    match t {
        TheoremSpec::KlugPdlf {
            decay: Decay::Lambda(l),
            ..
        } => *l,
        TheoremSpec::KlugPdlf {
            decay: Decay::Alpha(a), ..
        } => (-2.0 * a * period.unwrap_or(0.0)).exp(),
        _ => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::Itp;

    /// Probes of [`Itp`] from the bracket `(ok, fail)` until it is `2 eps` wide, on the
    /// monotone `ln_tau` (≤ 0: the rate verifies), with τ given to it or not; returns the
    /// probes and the final bracket.
    fn search(ok: f64, fail: f64, eps: f64, ln_tau: impl Fn(f64) -> f64, values: bool) -> (usize, f64, f64) {
        let (mut ok, mut fail) = (ok, fail);
        let tau = |r: f64| values.then(|| ln_tau(r).exp());
        let (mut ok_tau, mut fail_tau) = (tau(ok), tau(fail));
        let mut itp = Itp::new(ok, fail, eps);
        let mut probes = 0;
        // (with room for the round-off of a width of exactly 2 eps)
        while (fail - ok).abs() > 2.0 * eps * (1.0 + 1e-12) {
            let r = itp.next((ok, ok_tau), (fail, fail_tau));
            assert!((r - ok) * (fail - r) > 0.0, "probe {r} outside ({ok}, {fail})");
            probes += 1;
            if ln_tau(r) <= 0.0 {
                (ok, ok_tau) = (r, tau(r));
            } else {
                (fail, fail_tau) = (r, tau(r));
            }
            assert!(probes <= 100, "no convergence");
        }
        (probes, ok, fail)
    }

    /// Bisection's probe count for the same bracket and width.
    fn bisection(ok: f64, fail: f64, eps: f64) -> usize {
        ((fail - ok).abs() / (2.0 * eps)).log2().ceil() as usize
    }

    #[test]
    fn without_values_it_is_bisection() {
        let ln_tau = |a: f64| a - 2.3;
        let (probes, ok, fail) = search(1.0, 4.0, 1e-3, ln_tau, false);
        assert_eq!(probes, bisection(1.0, 4.0, 1e-3));
        assert!(ok <= 2.3 && 2.3 < fail, "[{ok}, {fail}]");
        assert_eq!(Itp::new(1.0, 4.0, 1e-3).next((1.0, Some(0.5)), (4.0, None)), 2.5);
        // the midpoint as bisection computed it, to the bit (here `ok + (fail - ok) / 2`
        // differs in the last bit)
        let (ok, fail) = (0.40309273233720366, 3.3897349477489307);
        assert_eq!(
            Itp::new(ok, fail, 1e-3).next((ok, None), (fail, None)).to_bits(),
            (0.5 * (ok + fail)).to_bits()
        );
    }

    /// τ(α) smooth and monotone (the scalar plant's `τ = (s(1 + α)/ū)²` with its root at 3,
    /// and a rate that decreases toward its fail end, as λ does): about half the probes.
    #[test]
    fn on_smooth_values_it_needs_about_half_the_probes_of_bisection() {
        let scalar = |a: f64| 2.0 * ((0.5 * (1.0 + a)) / 2.0f64).ln();
        let (probes, ok, fail) = search(1.0, 4.0, 1e-3, scalar, true);
        assert!(probes <= 6, "{probes} probes against {}", bisection(1.0, 4.0, 1e-3));
        assert!(ok <= 3.0 && 3.0 < fail, "[{ok}, {fail}]");
        let falling = |l: f64| 3.0 * (0.37 - l);
        let (probes, ok, fail) = search(1.0, 0.0, 5e-4, falling, true);
        assert!(probes <= 6, "{probes} probes against {}", bisection(1.0, 0.0, 5e-4));
        assert!(fail < 0.37 && 0.37 <= ok, "[{fail}, {ok}]");
    }

    /// Values that mislead the interpolation (a jump next to an end, a flat stretch): never
    /// more than one probe beyond bisection (the projection of ITP), and the root bracketed.
    #[test]
    fn on_misleading_values_it_needs_at_most_one_probe_more_than_bisection() {
        let jump_late = |a: f64| if a < 3.999 { -1e-9 } else { 30.0 };
        let jump_early = |a: f64| if a < 1.001 { -30.0 } else { 1e-9 };
        let flat = |a: f64| (a - 2.0f64).powi(3);
        let steep = |a: f64| 1e6 * (a - 3.5) * (a - 3.5f64).abs();
        let cases: [(f64, &dyn Fn(f64) -> f64); 4] =
            [(3.999, &jump_late), (1.001, &jump_early), (2.0, &flat), (3.5, &steep)];
        for (root, ln_tau) in cases {
            let (probes, ok, fail) = search(1.0, 4.0, 1e-3, ln_tau, true);
            assert!(probes <= bisection(1.0, 4.0, 1e-3) + 1, "root {root}: {probes} probes");
            assert!(ok <= root && root <= fail, "root {root}: [{ok}, {fail}]");
        }
    }
}
