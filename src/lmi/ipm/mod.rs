//! A small dense primal–dual interior-point solver for tsfc's LMI problems.
//!
//! Why: Clarabel factors a sparse KKT system in which every PSD cone brings a dense
//! `d × d` block (`d = n(n+1)/2`), so a problem with a few 21×21 LMIs and ~100 scalars
//! costs ~4 ms per iteration (the online MPC step of theory.md §7). Eliminating the cones
//! first leaves the classical Schur-complement system `M Δy = r` in the scalars only
//! (100×100 here), which is assembled from the sparse LMI coefficients in a fraction of that.
//! This solver runs first in the default solver ([`crate::lmi::auto::AutoSolver`], offline
//! designs) and in the online MPC step (one SDP per sample); everything it returns is
//! verified independently like any other solver's answer, and callers fall back to Clarabel
//! when the verification fails.
//!
//! Problem (tsfc's LMI form, the "dual" standard form):
//!   minimize c'y  subject to  S_b = F_b0 + Σ_k y_k F_bk ⪰ 0  for every block b,
//! with Lagrange dual
//!   maximize −Σ_b ⟨F_b0, Z_b⟩  subject to  Σ_b ⟨F_bk, Z_b⟩ = c_k,  Z_b ⪰ 0.
//! Method: infeasible-start path following with the HKM search direction and Mehrotra's
//! predictor–corrector (Helmberg–Rendl–Vanderbei–Wolkowicz 1996; Kojima–Shindoh–Hara 1997;
//! the variant SDPT3 uses). `M_kj = Σ_b ⟨F_bk, S_b⁻¹ F_bj Z_b⟩` is symmetric positive
//! definite for an interior iterate.
mod arrow;
mod dense;
mod dual;
mod par;

use super::{Factorization, LmiProblem, SdpSolution, SdpSolver, SolverStatus};
use crate::error::Result;
use arrow::{Arrows, Coef};
use dense::{
    SchurFactor, add_transpose, axpy, cholesky_inverse_factor, dot, identity, inverse_from_factor, matmul, max_step,
    symmetrize,
};
use par::Plan;
use std::sync::Mutex;
use std::time::Instant;

/// Settings of the interior-point solver.
#[derive(Debug, Clone)]
pub struct InteriorPointSolver {
    /// Iteration limit.
    pub max_iter: u32,
    /// Relative duality gap `⟨S, Z⟩ / (1 + |c'y| + |dual objective|)` at which it stops.
    pub tol_gap: f64,
    /// Relative primal and dual residuals at which it stops.
    pub tol_feas: f64,
    /// Gap and primal residual (10× this for the dual residual) below which a run that
    /// cannot make further progress ends `AlmostSolved` instead of with an error.
    pub tol_reduced: f64,
    /// Relative size of `Σ⟨F_k, Z⟩` against the dual objective below which `Z` is taken as a
    /// certificate that the LMIs have no solution.
    pub tol_infeasible: f64,
    /// Also propose a dual point ([`SdpSolution::dual`]) for a certified lower bound on the
    /// optimum ([`crate::lmi::dual::lower_bound`]). Costs about one more iteration.
    pub propose_dual: bool,
}

impl Default for InteriorPointSolver {
    fn default() -> Self {
        InteriorPointSolver {
            max_iter: 100,
            tol_gap: 1e-8,
            tol_feas: 1e-8,
            tol_reduced: 1e-6,
            tol_infeasible: 1e-8,
            propose_dual: false,
        }
    }
}

/// Largest Frobenius norm of a block's data after [`Block::capped`]. Measured over the 34
/// designs of the shipped specs (iterations of tsfc-ipm): 541 without the cap; with it at
/// 1e3 / 1e4 / 3e4 / 1e5 / 3e5 / 1e6: 521 / 512 / 510 / 503 / 509 / 526. At 1e5 no design
/// takes more iterations than without it and eight take 4–7 fewer.
const BLOCK_DATA_CAP: f64 = 1e5;

/// One LMI: size, constant term, and the nonzero coefficients of the scalars it involves
/// (`vars[l]`'s is the l-th of `arrows.coefs()`), all of them in a few contiguous arrays. Why: the
/// coefficients are streamed several times per iteration; on a 64-rule model (2,082 blocks,
/// 92,875 coefficients, 1.3 M nonzeros) one small allocation per coefficient made
/// `Σ d_k F_k` wait on a cache miss per coefficient (16 % of the run in `perf`). Indices take
/// 16 bits and places in the block 32 (F_0 alone of a block with 2¹⁶ rows would take 34 GB).
struct Block {
    n: usize,
    /// The factor [`Block::capped`] scaled the constraint's data by (1 when it did not).
    scale: f64,
    f0: Vec<f64>,
    vars: Vec<usize>,
    arrows: Arrows,
}

impl Block {
    fn from_constraint(expr: &super::AffineMat) -> Block {
        let n = expr.rows();
        let sym = |m: faer::MatRef<'_, f64>, p: usize, q: usize| 0.5 * (m[(p, q)] + m[(q, p)]);
        let c0 = expr.constant_part();
        let f0 = (0..n * n).map(|i| sym(c0.as_ref(), i % n, i / n)).collect();
        let mut b = Block {
            n,
            scale: 1.0,
            f0,
            vars: Vec::new(),
            arrows: Arrows::new(n),
        };
        let mut degree = vec![0u32; n];
        let mut lower: Vec<(u16, u16, f64)> = Vec::new();
        for (k, m) in expr.terms() {
            lower.extend((0..n).flat_map(|q| (q..n).map(move |p| (p, q))).filter_map(|(p, q)| {
                let v = sym(m, p, q);
                (v != 0.0).then_some((p as u16, q as u16, v))
            }));
            if !lower.is_empty() {
                b.arrows.push(&mut lower, &mut degree);
                b.vars.push(k);
            }
        }
        // the Schur assembly writes M_kj for k ≤ j into column j, and the ranges of `par`
        // find a block's scalars by bisection: both need increasing scalars
        debug_assert!(b.vars.windows(2).all(|p| p[0] < p[1]));
        b.arrows.shrink_to_fit();
        b.vars.shrink_to_fit();
        b
    }

    /// `(k, F_k)` for every scalar of the block.
    fn coefs(&self) -> impl Iterator<Item = (usize, Coef<'_>)> + '_ {
        self.vars.iter().copied().zip(self.arrows.coefs())
    }

    /// The block scaled down so that no data matrix (F_0 or a coefficient) has a Frobenius
    /// norm above [`BLOCK_DATA_CAP`]. The LMI's solution set is unchanged, and so is the HKM
    /// direction from corresponding points (S_b scales with the block, Z_b inversely); only
    /// the default start and the primal residual's weight change. Why: the start takes S_b
    /// from the block's data, so a block with a large constant (the ellipsoid's size cap
    /// `S ≤ 2.5e7 I` of theory.md §10) starts with `⟨S_b, Z_b⟩` millions of times the
    /// others', the target μ is set by that block alone, and the first iterations take
    /// steps of 1e-4 (attitude_pdlf_fly: 27 iterations, almost-solved; 21 and solved).
    fn capped(mut self) -> Block {
        let top = self
            .coefs()
            .map(|(_, e)| e.norm())
            .fold(norm2(&self.f0).sqrt(), f64::max);
        if top > BLOCK_DATA_CAP && top.is_finite() {
            let k = BLOCK_DATA_CAP / top;
            self.f0.iter_mut().for_each(|v| *v *= k);
            self.arrows.scale(k);
            self.scale = k;
        }
        self
    }

    /// `Σ_k d_k F_k` (linear part only), column-major.
    fn linear(&self, d: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut out = vec![0.0; n * n];
        for (k, e) in self.coefs() {
            let dk = d[k];
            if dk != 0.0 {
                e.add_half(dk, &mut out);
            }
        }
        add_transpose(&mut out, n);
        out
    }

    /// `⟨F_k, G⟩` for every scalar of the block, added into `out` (the sums over blocks are
    /// [`Plan::map_with_adjoint`]'s); `g_sym` is scratch space.
    fn adjoint_into(&self, g: &[f64], out: &mut [f64], g_sym: &mut Vec<f64>) {
        self.each_inner_product(g, g_sym, |k, v| out[k] += v);
    }

    /// `⟨F_k, G⟩` for every scalar of the block, in order (`g_sym` is scratch space).
    fn inner_products(&self, g: &[f64], g_sym: &mut Vec<f64>) -> Vec<f64> {
        let mut dots = Vec::with_capacity(self.vars.len());
        self.each_inner_product(g, g_sym, |_, v| dots.push(v));
        dots
    }

    /// `f(k, ⟨F_k, G⟩)` for every scalar `k` of the block, in order, from `G + G'` where
    /// that pays ([`arrow::Arrows::sym_pays`]).
    fn each_inner_product(&self, g: &[f64], g_sym: &mut Vec<f64>, mut f: impl FnMut(usize, f64)) {
        if self.vars.is_empty() {
            return;
        }
        if self.arrows.sym_pays(self.vars.len() - 1) {
            arrow::sym_sum(g, self.n, g_sym);
            self.coefs().for_each(|(k, e)| f(k, e.dot_sym(g_sym)));
        } else {
            self.coefs().for_each(|(k, e)| f(k, e.dot(g)));
        }
    }

    /// The places in `vars` of the block's scalars in `cols` (`vars` is increasing).
    fn local(&self, cols: &std::ops::Range<usize>) -> std::ops::Range<usize> {
        self.vars.partition_point(|&k| k < cols.start)..self.vars.partition_point(|&k| k < cols.end)
    }
}

fn norm2(a: &[f64]) -> f64 {
    dot(a, a)
}

/// Per-block quantities of one iteration.
struct Factored {
    /// Inverse Cholesky factors of S and Z (step lengths), and S⁻¹.
    s_linv: Vec<f64>,
    z_linv: Vec<f64>,
    s_inv: Vec<f64>,
}

/// A primal–dual point of the solver, kept to warm-start a problem of the same shape.
#[derive(Debug, Clone)]
pub struct Iterate {
    y: Vec<f64>,
    s: Vec<Vec<f64>>,
    z: Vec<Vec<f64>>,
}

impl Iterate {
    fn fits(&self, blocks: &[&Block], nvar: usize) -> bool {
        self.y.len() == nvar
            && self.s.len() == blocks.len()
            && blocks.iter().zip(&self.s).all(|(b, s)| s.len() == b.n * b.n)
    }
}

/// What one run of the method produced.
struct Run {
    status: SolverStatus,
    y: Vec<f64>,
    iterations: u32,
    /// The first iterate whose relative gap fell below [`WARM_GAP`] (a well-centred point
    /// that a slightly different problem can start from).
    saved: Option<Iterate>,
    /// Z of the last iterate when it is the certificate of an infeasibility claim.
    farkas: Option<Vec<Vec<f64>>>,
}

/// Relative gap of the iterate saved for warm starts: early enough on the central path to
/// absorb the change of the online problem from one sample to the next.
const WARM_GAP: f64 = 1e-1;

/// A saved iterate moved into the interior, `S + δI`, `Z + δI` with `δ = 0.1 √μ`: the new
/// problem's residuals need room to be absorbed before Z reaches its boundary. Measured on
/// the quad's hybrid scenario (201 attitude steps): 7.7 iterations per step on average,
/// against 8.6 without the shift and 18 from the default point.
fn recentred(it: &Iterate, blocks: &[&Block]) -> Iterate {
    let mut it = it.clone();
    let total: usize = blocks.iter().map(|b| b.n).sum();
    let mu = it.s.iter().zip(&it.z).map(|(a, b)| dot(a, b)).sum::<f64>() / total as f64;
    let delta = 0.1 * mu.max(0.0).sqrt();
    for (b, (sb, zb)) in blocks.iter().zip(it.s.iter_mut().zip(it.z.iter_mut())) {
        for i in 0..b.n {
            sb[i + i * b.n] += delta;
            zb[i + i * b.n] += delta;
        }
    }
    it
}

/// The solver's blocks of some constraints.
fn blocks_of(constraints: &[super::LmiConstraint]) -> Vec<Block> {
    constraints
        .iter()
        .map(|c| Block::from_constraint(&c.expr).capped())
        .collect()
}

impl SdpSolver for InteriorPointSolver {
    fn name(&self) -> &str {
        "tsfc-ipm"
    }
    fn factorization(&self) -> Factorization {
        Factorization::DenseSchur
    }

    fn solve(&self, problem: &LmiProblem) -> Result<SdpSolution> {
        Ok(self.solve_from(problem, None).0)
    }
}

impl InteriorPointSolver {
    /// Solves from `start` when it has the problem's shape (else from the default point),
    /// returning the solution and the iterate to warm-start the next, similar problem.
    pub fn solve_from(&self, problem: &LmiProblem, start: Option<&Iterate>) -> (SdpSolution, Option<Iterate>) {
        self.solve_with(problem, start, None)
    }

    /// [`InteriorPointSolver::solve_from`], with the blocks of the problem's shared
    /// constraints given when they were built before ([`blocks_of`]).
    fn solve_with(
        &self,
        problem: &LmiProblem,
        start: Option<&Iterate>,
        shared: Option<&[Block]>,
    ) -> (SdpSolution, Option<Iterate>) {
        let t0 = Instant::now();
        let built;
        let shared = match shared {
            Some(b) => b,
            None => {
                built = blocks_of(problem.shared_constraints());
                &built
            }
        };
        let own = blocks_of(problem.own_constraints());
        let blocks: Vec<&Block> = shared.iter().chain(&own).collect();
        let c = problem.objective();
        let start = start.filter(|it| it.fits(&blocks, problem.n_scalars()));
        let mut duals = Vec::new();
        let run = self.run(&blocks, &c, problem.n_scalars(), start, &mut duals);
        // no objective value without a primal point (as Clarabel reports it)
        let objective = if run.status.claims_infeasible() {
            f64::NAN
        } else {
            dot(&c, &run.y)
        };
        // A run that stopped without an answer proposes its dual point too: its primal point
        // may still verify (every answer is checked whatever the status), and the checker
        // judges the bound the dual point gives.
        let proposes = run.status.is_converged() || run.status.is_unanswered();
        let dual = match &run.farkas {
            Some(z) => Some(dual::in_problem_scaling(&blocks, z)),
            None => (self.propose_dual && proposes)
                .then(|| dual::proposed(&blocks, problem.n_scalars(), &duals))
                .flatten(),
        };
        (
            SdpSolution {
                status: run.status,
                x: run.y,
                objective,
                iterations: run.iterations,
                solve_time_s: t0.elapsed().as_secs_f64(),
                dual,
            },
            run.saved,
        )
    }

    /// The method's iterations; keeps the last dual iterates in `duals` when
    /// [`InteriorPointSolver::propose_dual`] is set.
    fn run(
        &self,
        blocks: &[&Block],
        c: &[f64],
        nvar: usize,
        start: Option<&Iterate>,
        duals: &mut Vec<dual::Candidate>,
    ) -> Run {
        let total: usize = blocks.iter().map(|b| b.n).sum();
        let done = |status, y, iterations, saved| Run {
            status,
            y,
            iterations,
            saved,
            farkas: None,
        };
        if total == 0 {
            return done(SolverStatus::Solved, vec![0.0; nvar], 0, None);
        }
        let scales = data_scales(blocks, c);
        let plan = Plan::new(blocks, nvar);
        let Iterate { mut y, mut s, mut z } = match start {
            Some(it) => recentred(it, blocks),
            None => {
                let mut it = default_start(blocks, c, nvar);
                rebalance_start(&plan, blocks, c, &mut it, scales);
                it
            }
        };
        let mut saved: Option<Iterate> = None;
        let mut best: Option<(f64, Vec<f64>, f64)> = None;
        // (iteration, value) of the last halving of the dual residual
        let mut pinf_progress = (0u32, f64::INFINITY);
        // the blocks that limited the last primal and dual steps (tried first next time)
        let mut limiting = [0usize; 2];
        for iter in 0..self.max_iter {
            let ms = Measures::at(&plan, blocks, c, &y, &s, &z, scales);
            if self.propose_dual && ms.relgap < WARM_GAP {
                dual::keep(duals, &z, &ms.rp, ms.dobj);
            }
            if saved.is_none() && ms.relgap < WARM_GAP && ms.pinf < WARM_GAP && ms.dinf < WARM_GAP {
                saved = Some(Iterate {
                    y: y.clone(),
                    s: s.clone(),
                    z: z.clone(),
                });
            }
            if ms.relgap < self.tol_gap && ms.pinf < self.tol_feas && ms.dinf < self.tol_feas {
                return done(SolverStatus::Solved, y, iter, saved);
            }
            // The best iterate within the reduced tolerances: a run that breaks down or
            // stalls later returns it as almost solved.
            // An iterate whose dual residual jumped is not one (see `early_end`): it is
            // compared with the best before it. When the best could be the iterate itself, the
            // residual kept climbing for several iterations (1e-7 to 4e-6 over three, on one
            // hybrid step). Stopping at the jump took the hybrid run's online iterations from
            // 1,459 + 883 to 1,425 + 876 and the 34 shipped designs from 513 to 512, with γ
            // still within 1e-6 of its certified bound (theory §13). A factor 2 or 3 instead
            // of 10 saved 1–2 % more.
            let jumped = best.as_ref().is_some_and(|b| ms.pinf > 10.0 * b.2.max(self.tol_feas));
            let merit = ms.relgap.max(ms.pinf / 10.0).max(ms.dinf);
            if !jumped && merit < self.tol_reduced && best.as_ref().is_none_or(|b| merit < b.0) {
                best = Some((merit, y.clone(), ms.pinf));
            }
            let stop = |status: SolverStatus, y: Vec<f64>, saved: Option<Iterate>| match best.clone() {
                Some((_, yb, _)) => done(SolverStatus::AlmostSolved, yb, iter, saved),
                None => done(status, y, iter, None),
            };
            if ms.pinf < 0.5 * pinf_progress.1 {
                pinf_progress = (iter, ms.pinf);
            }
            if let Some(status) = self.early_end(&ms, jumped, best.is_some(), iter, pinf_progress.0) {
                return match status {
                    SolverStatus::InsufficientProgress => stop(status, y, saved),
                    SolverStatus::PrimalInfeasible => Run {
                        farkas: Some(z),
                        ..done(status, y, iter, None)
                    },
                    _ => done(status, y, iter, None),
                };
            }
            let enough = ENOUGH * (self.tol_feas * (1.0 + scales.0)).max(ENOUGH_REL * norm2(&ms.rp).sqrt());
            let Some(newton) = Newton::new(&plan, blocks, c, (&s, &z), &ms.rd, nvar, (&ms.rp, enough)) else {
                return stop(SolverStatus::NumericalError, y, saved);
            };
            let ((dy, ds, dz), ap, ad) = newton.predictor_corrector(&s, &z, (ms.gap, ms.mu), &mut limiting);
            if ap < 1e-10 && ad < 1e-10 {
                return stop(SolverStatus::InsufficientProgress, y, saved);
            }
            axpy(&mut y, ap, &dy);
            for i in 0..blocks.len() {
                axpy(&mut s[i], ap, &ds[i]);
                axpy(&mut z[i], ad, &dz[i]);
            }
        }
        match best {
            Some((_, yb, _)) => done(SolverStatus::AlmostSolved, yb, self.max_iter, None),
            None => done(SolverStatus::MaxIterations, y, self.max_iter, None),
        }
    }

    /// Reasons to stop before the next step: progress stalled (with a best iterate to return),
    /// a certificate of infeasibility, or non-finite objectives.
    fn early_end(
        &self,
        ms: &Measures,
        jumped: bool,
        have_best: bool,
        iter: u32,
        last_pinf_halving: u32,
    ) -> Option<SolverStatus> {
        // Near the optimum the HKM update of Z loses accuracy (S⁻¹ grows like 1/μ): once
        // the dual residual jumps above 10× the best iterate's, or stops shrinking while the
        // gap and y's residual are converged, more iterations do not help.
        if jumped {
            return Some(SolverStatus::InsufficientProgress);
        }
        if have_best && ms.relgap < self.tol_gap && ms.dinf < self.tol_feas && iter >= last_pinf_halving + 3 {
            return Some(SolverStatus::InsufficientProgress);
        }
        // Z ⪰ 0 with Σ⟨F_k, Z⟩ ≈ 0 and ⟨F_0, Z⟩ < 0 proves that no y has F(y) ⪰ 0.
        if ms.dobj > 0.0 && norm2(&ms.az).sqrt() < self.tol_infeasible * ms.dobj {
            return Some(SolverStatus::PrimalInfeasible);
        }
        if !ms.pobj.is_finite() || !ms.dobj.is_finite() {
            return Some(SolverStatus::NumericalError);
        }
        None
    }
}

/// Residuals and progress measures at an iterate.
struct Measures {
    /// Primal residuals `F(y) − S` per block.
    rd: Vec<Vec<f64>>,
    /// `Σ_b ⟨F_bk, Z_b⟩` per scalar.
    az: Vec<f64>,
    /// The dual residual `c − A* Z` per scalar.
    rp: Vec<f64>,
    gap: f64,
    mu: f64,
    pobj: f64,
    dobj: f64,
    /// Relative residual of the dual equality `A* Z = c`.
    pinf: f64,
    /// Relative primal residual.
    dinf: f64,
    relgap: f64,
}

impl Measures {
    fn at(
        plan: &Plan,
        blocks: &[&Block],
        c: &[f64],
        y: &[f64],
        s: &[Vec<f64>],
        z: &[Vec<f64>],
        (c_norm, f0_norm): (f64, f64),
    ) -> Self {
        let total: usize = blocks.iter().map(|b| b.n).sum();
        let mut az = vec![0.0; y.len()];
        let residual = |i: usize| {
            let mut r = blocks[i].linear(y);
            axpy(&mut r, 1.0, &blocks[i].f0);
            axpy(&mut r, -1.0, &s[i]);
            (r, z[i].as_slice())
        };
        let each = plan.map_with_adjoint(blocks, residual, |t| t.1, &mut az);
        let rd: Vec<Vec<f64>> = each.into_iter().map(|(r, _)| r).collect();
        let rp: Vec<f64> = c.iter().zip(&az).map(|(ck, a)| ck - a).collect();
        let gap: f64 = s.iter().zip(z).map(|(a, b)| dot(a, b)).sum();
        let pobj = dot(c, y);
        let dobj = -blocks.iter().zip(z).map(|(b, zb)| dot(&b.f0, zb)).sum::<f64>();
        let pinf = norm2(&rp).sqrt() / (1.0 + c_norm);
        let dinf = rd.iter().map(|r| norm2(r)).sum::<f64>().sqrt() / (1.0 + f0_norm);
        Measures {
            rd,
            az,
            rp,
            gap,
            mu: gap / total as f64,
            pobj,
            dobj,
            pinf,
            dinf,
            relgap: gap / (1.0 + pobj.abs() + dobj.abs()),
        }
    }
}

/// The Cholesky factor of a Schur-type matrix (upper triangle of `m`, n × n); `None` when it
/// cannot be factored. Variables in no LMI would make it singular: they are pinned (a zero
/// step). Near the optimum M is ill-conditioned and round-off can make it numerically
/// indefinite: it is then factored with a tiny diagonal shift, and each solve is refined
/// against the unshifted matrix.
fn pinned_factor(mut m: Vec<f64>, nvar: usize) -> Option<SchurFactor> {
    for k in 0..nvar {
        if m[k + k * nvar] == 0.0 {
            m[k + k * nvar] = 1.0;
        }
    }
    let mut m = SchurFactor::new(m, nvar);
    (m.factor(0.0) || m.factor(1e-13 * m.top())).then_some(m)
}

/// Corrections of a direction's Δy against its ΔZ at most (see `Newton::corrected`).
const CONSISTENCY_STEPS: usize = 2;
/// A mismatch `A* ΔZ − (c − A* Z)` that is small enough: [`ENOUGH`] times the larger of the
/// dual residual's stopping tolerance and [`ENOUGH_REL`] times the residual itself (a step
/// leaves `(1 − α)` of it, so a mismatch far below it changes nothing).
const ENOUGH: f64 = 0.1;
const ENOUGH_REL: f64 = 0.1;

/// A search direction `(Δy, ΔS, ΔZ)`.
type Direction = (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>);

/// A direction's ΔS and ΔZ per block, and the `S⁻¹ ΔS` they were formed with.
#[derive(Default)]
struct Slacks {
    ds: Vec<Vec<f64>>,
    dz: Vec<Vec<f64>>,
    s_inv_ds: Vec<Vec<f64>>,
}

/// The Newton system of one iteration: each block's factors, the Schur complement
/// `M_kj = Σ_b ⟨F_bk, S_b⁻¹ F_bj Z_b⟩` and its Cholesky factor.
struct Newton<'a> {
    plan: &'a Plan,
    blocks: &'a [&'a Block],
    c: &'a [f64],
    rd: &'a [Vec<f64>],
    z: &'a [Vec<f64>],
    fac: Vec<Factored>,
    /// M and its Cholesky factor (of M plus a tiny diagonal shift when M is numerically
    /// indefinite).
    m: SchurFactor,
    /// `S⁻¹ Rd Z` per block (the base right-hand side).
    s_rd_z: Vec<Vec<f64>>,
    /// The dual residual `c − A* Z` that a full step removes, and the mismatch that is
    /// small enough ([`ENOUGH`]).
    rp: &'a [f64],
    enough: f64,
}

impl<'a> Newton<'a> {
    /// `None` when a block or M cannot be factored.
    fn new(
        plan: &'a Plan,
        blocks: &'a [&'a Block],
        c: &'a [f64],
        (s, z): (&[Vec<f64>], &'a [Vec<f64>]),
        rd: &'a [Vec<f64>],
        nvar: usize,
        (rp, enough): (&'a [f64], f64),
    ) -> Option<Self> {
        let fac = plan.try_map(blocks.len(), |i| {
            let n = blocks[i].n;
            let s_linv = cholesky_inverse_factor(&s[i], n)?;
            let z_linv = cholesky_inverse_factor(&z[i], n)?;
            let s_inv = inverse_from_factor(&s_linv, n);
            Some(Factored { s_linv, z_linv, s_inv })
        })?;
        let mut m = vec![0.0; nvar * nvar];
        let s_inv: Vec<&[f64]> = fac.iter().map(|f| f.s_inv.as_slice()).collect();
        plan.schur_into(blocks, &s_inv, z, &mut m, nvar);
        let m = pinned_factor(m, nvar)?;
        let s_rd_z = plan.map(blocks.len(), |i| {
            matmul(&matmul(&fac[i].s_inv, &rd[i], blocks[i].n), &z[i], blocks[i].n)
        });
        Some(Newton {
            plan,
            blocks,
            c,
            rd,
            z,
            fac,
            m,
            s_rd_z,
            rp,
            enough,
        })
    }

    /// The right-hand side `Σ⟨F_k, −S⁻¹ Rd Z + σμ S⁻¹ − corr⟩ − c_k` of the HKM direction for
    /// the centring target `σμ` and an optional second-order correction.
    fn rhs(&self, sigma_mu: f64, corr: Option<&[Vec<f64>]>) -> Vec<f64> {
        let (blocks, fac) = (self.blocks, &self.fac);
        let mut rhs: Vec<f64> = self.c.iter().map(|v| -v).collect();
        let g = self.plan.map(blocks.len(), |i| {
            let mut g = self.s_rd_z[i].iter().map(|v| -v).collect::<Vec<f64>>();
            axpy(&mut g, sigma_mu, &fac[i].s_inv);
            if let Some(cr) = corr {
                axpy(&mut g, -1.0, &cr[i]);
            }
            g
        });
        self.plan.adjoint_into(blocks, &g, &mut rhs);
        rhs
    }

    /// The affine-scaling (predictor) direction's ΔS and ΔZ, with `S⁻¹ ΔS` per block (the
    /// corrector's second-order term starts from it). Only the corrected direction (the step
    /// taken) is made consistent ([`Newton::corrected`]); the predictor sets σ and the
    /// second-order term, which need less. On the hybrid run (online MPC, 201 attitude steps
    /// of 8 iterations at the median) doing both took the attitude step's median from 4.8 to
    /// 5.1 ms; the corrected direction alone, to 4.9 ms.
    fn affine(&self) -> Slacks {
        let dy = self.m.solve_refined(&self.rhs(0.0, None), None);
        self.slacks(&dy, 0.0, None)
    }

    /// The corrected HKM direction (the step taken) for the centring target `σμ` and the
    /// second-order term `corr`, with `A* ΔZ` brought close to the dual residual
    /// `c − A* Z` as measured (the next iteration's dual residual is `(1 − α)` times this one
    /// plus that mismatch). Why: `M Δy = rhs` holds to the accuracy of M's factor, but ΔZ is
    /// formed from the blocks, and once M is ill-conditioned the two part by up to 1e-6
    /// (minimal_discrete's PDLF design, the 64-rule model) while the residual left to remove
    /// is 1e-8. From the refined solve, while the mismatch is above [`ENOUGH`]: conjugate
    /// gradients when M's factor is shifted, then corrections `Δy += M⁻¹ (A* ΔZ − r)`, each
    /// kept only if it shrinks the mismatch (a solve can do worse: on one step of the hybrid
    /// run conjugate gradients left a mismatch of 1e-4 where refinement had left 1e-7, and
    /// the warm start failed). Checking costs one adjoint per block.
    fn corrected(&self, sigma_mu: f64, corr: &[Vec<f64>]) -> Direction {
        let rhs = self.rhs(sigma_mu, Some(corr));
        let candidate = |dy: Vec<f64>| {
            let mut e: Vec<f64> = self.rp.iter().map(|v| -v).collect();
            let slack = |i: usize| self.slack(i, &dy, sigma_mu, Some(corr));
            let each = self.plan.map_with_adjoint(self.blocks, slack, |t| &t.1, &mut e);
            let (ds, dz) = each.into_iter().map(|(ds, dz, _)| (ds, dz)).unzip();
            let size = norm2(&e).sqrt();
            ((dy, ds, dz), e, size)
        };
        let mut best = candidate(self.m.solve_refined(&rhs, None));
        if best.2 > self.enough && self.m.shifted() {
            let cg = candidate(self.m.solve_refined(&rhs, Some(self.enough)));
            if cg.2 < best.2 {
                best = cg;
            }
        }
        for _ in 0..CONSISTENCY_STEPS {
            if best.2 <= self.enough {
                break;
            }
            // A* ΔZ(Δy + δ) = A* ΔZ(Δy) − M δ
            let mut dy = best.0.0.clone();
            axpy(&mut dy, 1.0, &self.m.solve_refined(&best.1, Some(self.enough)));
            let next = candidate(dy);
            // Less than halved: the mismatch is the round-off of forming ΔZ (S⁻¹ large),
            // which another solve with M does not remove.
            let halved = next.2 <= 0.5 * best.2;
            if next.2 < best.2 {
                best = next;
            }
            if !halved {
                break;
            }
        }
        best.0
    }

    /// `ΔS = Σ F_k Δy_k + Rd` and the HKM `ΔZ = σμ S⁻¹ − Z − sym(S⁻¹ ΔS Z + corr)` per block.
    fn slacks(&self, dy: &[f64], sigma_mu: f64, corr: Option<&[Vec<f64>]>) -> Slacks {
        let each = self.plan.map(self.blocks.len(), |i| self.slack(i, dy, sigma_mu, corr));
        let mut out = Slacks::default();
        for (ds, dz, s_inv_ds) in each {
            out.ds.push(ds);
            out.dz.push(dz);
            out.s_inv_ds.push(s_inv_ds);
        }
        out
    }

    /// Block i's `(ΔS, ΔZ, S⁻¹ ΔS)` of [`Newton::slacks`].
    fn slack(&self, i: usize, dy: &[f64], sigma_mu: f64, corr: Option<&[Vec<f64>]>) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (b, fac) = (self.blocks[i], &self.fac[i]);
        let n = b.n;
        let mut dsb = b.linear(dy);
        axpy(&mut dsb, 1.0, &self.rd[i]);
        let s_inv_ds = matmul(&fac.s_inv, &dsb, n);
        let mut dzb = matmul(&s_inv_ds, &self.z[i], n);
        if let Some(cr) = corr {
            axpy(&mut dzb, 1.0, &cr[i]);
        }
        symmetrize(&mut dzb, n);
        for v in dzb.iter_mut() {
            *v = -*v;
        }
        axpy(&mut dzb, sigma_mu, &fac.s_inv);
        axpy(&mut dzb, -1.0, &self.z[i]);
        (dsb, dzb, s_inv_ds)
    }

    /// The longest primal and dual steps that keep S and Z positive definite, and the blocks
    /// that limit them. Only the smallest step over the blocks matters, so a block is first
    /// tested at the shortest step found so far (one Cholesky factorization, n³/6) and its
    /// own step computed (about 3n³) only if that test fails. The blocks that limited the
    /// last steps (`first`, primal and dual) are tried first: they usually limit again.
    /// Steps longer than `cap` are reported as `cap`.
    fn steps(
        &self,
        s: &[Vec<f64>],
        ds: &[Vec<f64>],
        dz: &[Vec<f64>],
        first: [usize; 2],
        cap: f64,
    ) -> ((f64, f64), [usize; 2]) {
        let mut limits = [(cap, first[0]), (cap, first[1])];
        let mut work = Vec::new();
        let nb = self.blocks.len();
        for (side, lim) in limits.iter_mut().enumerate() {
            let start = first[side].min(nb.saturating_sub(1));
            for i in std::iter::once(start).chain((0..nb).filter(|&i| i != start)) {
                let n = self.blocks[i].n;
                let a = match side {
                    0 => max_step(&s[i], &self.fac[i].s_linv, &ds[i], n, &mut work, lim.0),
                    _ => max_step(&self.z[i], &self.fac[i].z_linv, &dz[i], n, &mut work, lim.0),
                };
                if a < lim.0 {
                    *lim = (a, i);
                }
            }
        }
        ((limits[0].0, limits[1].0), [limits[0].1, limits[1].1])
    }

    /// Mehrotra's predictor (affine scaling) and corrector (centring with the second-order
    /// term `S⁻¹ ΔS_a ΔZ_a`); returns the direction and the primal and dual step lengths.
    fn predictor_corrector(
        &self,
        s: &[Vec<f64>],
        z: &[Vec<f64>],
        (gap, mu): (f64, f64),
        limiting: &mut [usize; 2],
    ) -> (Direction, f64, f64) {
        let Slacks {
            ds: ds_a,
            dz: dz_a,
            s_inv_ds,
        } = self.affine();
        // the predictor's steps only set σ, and are capped at 1
        let ((ap, ad), lim) = self.steps(s, &ds_a, &dz_a, *limiting, 1.0);
        let mut gap_aff = 0.0;
        for i in 0..self.blocks.len() {
            let mut sa = s[i].clone();
            axpy(&mut sa, ap, &ds_a[i]);
            let mut za = z[i].clone();
            axpy(&mut za, ad, &dz_a[i]);
            gap_aff += dot(&sa, &za);
        }
        let sigma = (gap_aff / gap).clamp(0.0, 1.0).powi(3);
        let corr = self
            .plan
            .map(self.blocks.len(), |i| matmul(&s_inv_ds[i], &dz_a[i], self.blocks[i].n));
        let (dy, ds, dz) = self.corrected(sigma * mu, &corr);
        let ((ap, ad), lim) = self.steps(s, &ds, &dz, lim, f64::INFINITY);
        *limiting = lim;
        // Step-length factor after SDPT3: closer to the boundary when the steps are long.
        let t = 0.9 + 0.09 * ap.min(ad).min(1.0);
        ((dy, ds, dz), (t * ap).min(1.0), (t * ad).min(1.0))
    }
}
/// The interior-point solver with a memory, for a sequence of similar problems (one online
/// MPC step per sample): each solve starts from the iterate saved by the previous solve of
/// the same shape, and runs again from the default point if that start does not converge.
#[derive(Debug, Default)]
pub struct WarmStarted {
    /// The solver and its settings.
    pub solver: InteriorPointSolver,
    state: Mutex<WarmState>,
}

#[derive(Debug, Default)]
struct WarmState {
    saved: Option<Iterate>,
    /// The last answer came from a warm start (not from the default point).
    answered_warm: bool,
    /// The blocks of the last problem's shared constraints, kept with the `Arc` they were
    /// built from (so that it cannot be freed and its address reused).
    shared: Option<SharedBlocks>,
}

/// Blocks built from a problem's shared constraints. Why: rebuilding the state-independent
/// blocks of the online MPC problem every sample took about 4 % of the hybrid run (`perf`),
/// and copying them into each step's problem about as much again.
struct SharedBlocks {
    from: std::sync::Arc<[super::LmiConstraint]>,
    blocks: Vec<Block>,
}

impl std::fmt::Debug for SharedBlocks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SharedBlocks({} blocks)", self.blocks.len())
    }
}

impl WarmState {
    /// The blocks of `problem`'s shared constraints, built only when they are not the last
    /// problem's.
    fn shared_blocks(&mut self, problem: &LmiProblem) -> &[Block] {
        let current = problem.shared_constraints();
        let kept = match self.shared.take() {
            Some(s) if std::sync::Arc::ptr_eq(&s.from, current) => s,
            _ => SharedBlocks {
                from: current.clone(),
                blocks: blocks_of(current),
            },
        };
        &self.shared.insert(kept).blocks
    }
}

impl WarmStarted {
    fn state(&self) -> std::sync::MutexGuard<'_, WarmState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Drops the saved iterate (the next solve starts cold), e.g. after an answer failed
    /// verification.
    pub fn forget(&self) {
        self.state().saved = None;
    }

    /// Whether the last answer came from a warm start. A cold answer that failed
    /// verification would only repeat itself when solved again cold.
    pub fn answered_warm(&self) -> bool {
        self.state().answered_warm
    }
}

impl SdpSolver for WarmStarted {
    fn name(&self) -> &str {
        "tsfc-ipm (warm-started)"
    }
    fn factorization(&self) -> Factorization {
        Factorization::DenseSchur
    }

    fn solve(&self, problem: &LmiProblem) -> Result<SdpSolution> {
        let mut guard = self.state();
        let state = &mut *guard;
        let saved = state.saved.take();
        let shared = Some(state.shared_blocks(problem));
        let (mut sol, mut next) = self.solver.solve_with(problem, saved.as_ref(), shared);
        let mut answered_warm = saved.is_some();
        if !sol.status.is_converged() && saved.is_some() {
            let spent = sol.iterations;
            (sol, next) = self.solver.solve_with(problem, None, shared);
            sol.iterations += spent;
            answered_warm = false;
        }
        state.answered_warm = answered_warm;
        state.saved = if sol.status.is_converged() { next } else { None };
        Ok(sol)
    }
}

/// `(‖c‖, ‖F_0‖)` (Frobenius over all blocks), the scales of [`Measures`]' relative
/// residuals.
fn data_scales(blocks: &[&Block], c: &[f64]) -> (f64, f64) {
    (norm2(c).sqrt(), blocks.iter().map(|b| norm2(&b.f0)).sum::<f64>().sqrt())
}

/// Default starting point (after SDPT3): multiples of I scaled to the data of each block.
fn default_start(blocks: &[&Block], c: &[f64], nvar: usize) -> Iterate {
    let mut s = Vec::with_capacity(blocks.len());
    let mut z = Vec::with_capacity(blocks.len());
    for b in blocks {
        let fk = b
            .coefs()
            .map(|(k, e)| (1.0 + c[k].abs()) / (1.0 + e.norm()))
            .fold(0.0, f64::max);
        let fmax = b.coefs().map(|(_, e)| e.norm()).fold(0.0, f64::max);
        let nn = (b.n as f64).sqrt();
        s.push(identity(b.n, 10f64.max(nn).max(norm2(&b.f0).sqrt()).max(fmax)));
        z.push(identity(b.n, 10f64.max(nn).max(b.n as f64 * fk)));
    }
    Iterate {
        y: vec![0.0; nvar],
        s,
        z,
    }
}

/// Blocks that share one scalar, from which [`rebalance_start`] scales the start's Z.
const REBALANCE_FAN_IN: usize = 200;
/// Largest ratio of the start's relative residuals, dual over primal, that
/// [`rebalance_start`] leaves alone.
const REBALANCE_RATIO: f64 = 100.0;
/// Smallest factor [`rebalance_start`] applies: a start whose primal residual is 0 would
/// otherwise get Z = 0, where M vanishes. On the 64-rule model a single scale of 1e-3 took
/// 32 iterations and 1e-4 took 83 ("2026-12-23 (4)").
const REBALANCE_FLOOR: f64 = 1e-3;

/// Scales the default start's Z down when one scalar is shared by many blocks.
///
/// Why: `Z_b = ζ_b I` in every block puts `Σ_b ⟨F_bk, Z_b⟩` of a scalar shared by K blocks
/// at K times one block's share, so the start's dual residual grows with the block count
/// (8.2e4 relative on the 64-rule Tanaka–Wang model, where X is in all 2,082 blocks,
/// against 11 for the primal one), and the run spends its middle iterations on short dual
/// steps. Scaling every Z_b by one factor keeps the start centred (S_b Z_b stays a multiple
/// of I) and brings the dual residual to `REBALANCE_RATIO` times the primal one. Measured in
/// docs/benchmarks.md "2026-12-24 (3)": the 64-rule models of three seeds took 28 / 35 / 33
/// iterations instead of 39 / 39 / 40, and 128 rules 36 instead of 46. Below
/// `REBALANCE_FAN_IN` (every shipped design shares a scalar among at most 64 blocks) the
/// same rule changed the paths of quad solves and weakened their certified optimality bounds
/// (one solve's bound fell to 1.70e-4 under its objective of 2.26e-4), so the SDPT3 start is
/// kept there.
fn rebalance_start(plan: &Plan, blocks: &[&Block], c: &[f64], start: &mut Iterate, scales: (f64, f64)) {
    let mut shared = vec![0usize; start.y.len()];
    blocks.iter().flat_map(|b| &b.vars).for_each(|&k| shared[k] += 1);
    if shared.iter().all(|&n| n < REBALANCE_FAN_IN) {
        return;
    }
    let ms = Measures::at(plan, blocks, c, &start.y, &start.s, &start.z, scales);
    if ms.pinf > REBALANCE_RATIO * ms.dinf {
        let factor = (REBALANCE_RATIO * ms.dinf / ms.pinf).max(REBALANCE_FLOOR);
        start.z.iter_mut().flatten().for_each(|v| *v *= factor);
    }
}

/// Which of M's columns [`schur_columns`] adds a block's terms to: those of the block's
/// scalars `vars[l]`, `l` in `local`, into a part of M that starts at column `start`.
struct Columns {
    local: std::ops::Range<usize>,
    start: usize,
    nvar: usize,
}

/// Work space of [`schur_columns`], reused from block to block.
#[derive(Default)]
struct SchurScratch {
    t: Vec<f64>,
    t_sym: Vec<f64>,
    su: Vec<f64>,
    zu: Vec<f64>,
}

/// Adds block b's contribution `⟨F_k, S⁻¹ F_j Z⟩` to some of M's columns (upper triangle),
/// into `m = M[:, start..]` (column-major, `nvar` rows); [`Plan::schur_into`] sums the blocks.
fn schur_columns(b: &Block, s_inv: &[f64], z: &[f64], cols: Columns, m: &mut [f64], scratch: &mut SchurScratch) {
    let (n, nvar, start) = (b.n, cols.nvar, cols.start);
    let SchurScratch { t, t_sym, su, zu } = scratch;
    t.resize(n * n, 0.0);
    su.resize(n, 0.0);
    zu.resize(n, 0.0);
    for (lj, ej) in cols.local.clone().zip(b.arrows.coefs_in(cols.local)) {
        let j = b.vars[lj];
        // T = S⁻¹ F_j Z, two rank-one terms per arrow of F_j (the first writes T over)
        let mut arrows = ej.arrows();
        match arrows.next() {
            Some(a) => arrow::add_product::<true>(t, &a, s_inv, z, n, su, zu),
            None => t.iter_mut().for_each(|v| *v = 0.0),
        }
        for a in arrows {
            arrow::add_product::<false>(t, &a, s_inv, z, n, su, zu);
        }
        // M_kj += ⟨F_k, T⟩ for the block's pairs, into the upper triangle only (all that
        // SchurFactor reads): a column of M takes the block's variables in a few runs of
        // adjacent rows, where the mirrored writes fell on one cache line each. On the
        // 64-rule model (a 5 MB M) `run`, where this loop is inlined, went from 28 % to 23 %
        // of the samples in `perf`, though the solve's wall time did not change measurably
        // (half the writes, and SchurFactor keeps only the upper triangle). M is bit-identical.
        let col = &mut m[(j - start) * nvar..(j - start + 1) * nvar];
        let earlier = b.vars[..=lj].iter().zip(b.arrows.coefs_in(0..lj + 1));
        if b.arrows.sym_pays(lj) {
            arrow::sym_sum(t, n, t_sym);
            earlier.for_each(|(&k, ek)| col[k] += ek.dot_sym(t_sym));
        } else {
            earlier.for_each(|(&k, ek)| col[k] += ek.dot(t));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::clarabel::ClarabelSolver;
    use crate::lmi::test_problems::{capped_step, lyapunov, random_pairs, stable_chain, tiny};
    use crate::lmi::{AffineMat, VarId};
    use faer::Mat;
    use std::sync::Arc;

    /// A block with a large constant (an inactive size cap) is scaled down before the run:
    /// the answer is the known one either way, and the capped run needs fewer iterations
    /// than the same blocks left as built.
    #[test]
    fn a_block_with_a_large_constant_is_scaled_down_without_changing_the_answer() {
        let p = capped_step(2.5e7);
        let blocks = |cap: bool| -> Vec<Block> {
            let b = p.constraints().map(|c| Block::from_constraint(&c.expr));
            b.map(|b| if cap { b.capped() } else { b }).collect()
        };
        let capped = blocks(true);
        assert!((capped[2].f0[0] - BLOCK_DATA_CAP).abs() < 1e-9 * BLOCK_DATA_CAP);
        let mut f1 = [0.0];
        capped[2].coefs().next().unwrap().1.add_half(1.0, &mut f1);
        add_transpose(&mut f1, 1);
        assert_eq!(f1[0], -BLOCK_DATA_CAP / 2.5e7);
        let solver = InteriorPointSolver::default();
        let c = p.objective();
        let runs: Vec<Run> = [false, true]
            .map(|cap| {
                solver.run(
                    &blocks(cap).iter().collect::<Vec<_>>(),
                    &c,
                    p.n_scalars(),
                    None,
                    &mut Vec::new(),
                )
            })
            .into();
        for r in &runs {
            assert!(r.status.is_converged(), "{:?}", r.status);
            assert!(
                (r.y[1] - 0.04).abs() < 1e-6 && (r.y[0] - 25.0).abs() < 1e-3,
                "{:?}",
                r.y
            );
        }
        assert!(
            runs[1].iterations < runs[0].iterations,
            "{} vs {}",
            runs[1].iterations,
            runs[0].iterations
        );
        let sol = solver.solve(&p).unwrap();
        assert_eq!(sol.iterations, runs[1].iterations);
    }

    #[test]
    fn tiny_sdp() {
        let sol = InteriorPointSolver::default().solve(&tiny()).unwrap();
        assert_eq!(sol.status, SolverStatus::Solved);
        assert!((sol.x[0] - 1.0).abs() < 1e-7, "t = {}", sol.x[0]);
    }

    /// The proposed dual point certifies the known optimum (checked by `lmi::dual`, which
    /// reads the problem, not the solver's blocks): of `tiny` (1), of a bounded Lyapunov
    /// problem (its own objective) and of `capped_step` (1/25, an inactive size cap). On a
    /// block the solver scales down and that is active, its dual is given in the problem's
    /// scaling (not undoing the scale would leave a residual of 9). Without `propose_dual`
    /// there is none.
    #[test]
    fn the_proposed_dual_certifies_the_optimum() {
        let solver = InteriorPointSolver {
            propose_dual: true,
            ..Default::default()
        };
        let (lyap, _) = lyapunov(&stable_chain(3, 1.0), true);
        for (p, optimum) in [(tiny(), Some(1.0)), (lyap, None), (capped_step(2.5e7), Some(0.04))] {
            let sol = solver.solve(&p).unwrap();
            assert_eq!(sol.status, SolverStatus::Solved);
            let b = crate::lmi::dual::lower_bound(&p, sol.dual.as_ref().unwrap()).unwrap();
            let norm = dot(&sol.x, &sol.x).sqrt();
            let lb = b.within(norm);
            let reference = optimum.unwrap_or(sol.objective);
            assert!(b.residual < 1e-9, "{b:?}");
            assert!(
                lb <= reference + 1e-12 && reference - lb < 1e-7 * (1.0 + reference),
                "{lb} vs {reference}"
            );
        }
        // min x s.t. 1e6 (x − 1) ≥ 0: an active block the solver scales by 1e5 / 1e6, with
        // the dual 1e-6
        let mut p = LmiProblem::new();
        let x = p.scalar("x");
        let minus = Mat::from_fn(1, 1, |_, _| -1e6);
        p.require_psd("big", p.var(x).scale_by(1e6).plus_const(&minus));
        p.minimize_scalar(x, 1.0);
        let mut z = solver.solve(&p).unwrap().dual.unwrap();
        assert!((z[0][(0, 0)] - 1e-6).abs() < 1e-12, "{z:?}");
        z[0] *= faer::Scale(10.0);
        let off = crate::lmi::dual::lower_bound(&p, &z).unwrap();
        assert!((off.residual - 9.0).abs() < 1e-6, "{off:?}");
        assert!(InteriorPointSolver::default().solve(&p).unwrap().dual.is_none());
    }

    /// The first solve starts cold, the next from the saved iterate, and `forget` goes cold
    /// again; each answer says which it was.
    #[test]
    fn warm_started_reports_where_each_answer_started() {
        let (p, _) = lyapunov(&stable_chain(3, 1.0), true);
        let warm = WarmStarted::default();
        let mut answered = Vec::new();
        for forget in [false, false, true] {
            if forget {
                warm.forget();
            }
            let sol = warm.solve(&p).unwrap();
            assert_eq!(sol.status, SolverStatus::Solved);
            answered.push(warm.answered_warm());
        }
        assert_eq!(answered, [false, true, false]);
    }

    /// The start is rebalanced only when a scalar is shared by `REBALANCE_FAN_IN` blocks:
    /// 19 rules (192 blocks with X in each) keep the SDPT3 start; 20 rules (212 blocks) have
    /// every Z_b scaled by one factor below 1, S left alone, and the start's dual residual
    /// brought to `REBALANCE_RATIO` times its primal one (to the part that `c` adds).
    #[test]
    fn a_start_with_a_widely_shared_scalar_has_its_dual_scaled_down() {
        for (rules, rebalanced) in [(19, false), (20, true)] {
            let problem = random_pairs(rules, 5);
            let blocks = blocks_of(problem.own_constraints());
            let refs: Vec<&Block> = blocks.iter().collect();
            let (c, nvar) = (problem.objective(), problem.n_scalars());
            let plan = Plan::new(&refs, nvar);
            let scales = data_scales(&refs, &c);
            let before = default_start(&refs, &c, nvar);
            let mut after = default_start(&refs, &c, nvar);
            rebalance_start(&plan, &refs, &c, &mut after, scales);
            assert_eq!(before.s, after.s);
            let factor = after.z[0][0] / before.z[0][0];
            for (zb, za) in before.z.iter().zip(&after.z) {
                zb.iter()
                    .zip(za)
                    .for_each(|(b, a)| assert!((a - factor * b).abs() <= 1e-12 * b.abs()));
            }
            let ratio = |it: &Iterate| {
                let ms = Measures::at(&plan, &refs, &c, &it.y, &it.s, &it.z, scales);
                ms.pinf / ms.dinf
            };
            if rebalanced {
                assert!(factor < 0.1, "factor {factor}");
                let r = ratio(&after);
                assert!(
                    (r / REBALANCE_RATIO - 1.0).abs() < 0.01,
                    "ratio {r}, before {}",
                    ratio(&before)
                );
            } else {
                assert_eq!(factor, 1.0);
                assert!(
                    ratio(&before) > REBALANCE_RATIO,
                    "the rule would have applied but for the fan-in"
                );
            }
        }
    }

    /// A start that is already primal feasible (`S = F_0` in 250 blocks of `50 + y ≥ 0`,
    /// which share y) has no primal residual to balance: its Z is scaled by the floor, not
    /// to 0, and the run finds the known optimum y = −50.
    #[test]
    fn a_rebalanced_start_keeps_its_dual_positive() {
        let mut p = LmiProblem::new();
        let y = p.scalar("y");
        let fifty = Mat::<f64>::identity(1, 1) * faer::Scale(50.0);
        for i in 0..250 {
            p.require_psd(format!("y >= -50 ({i})"), p.var(y).plus_const(&fifty));
        }
        p.minimize_scalar(y, 1.0);
        let blocks = blocks_of(p.own_constraints());
        let refs: Vec<&Block> = blocks.iter().collect();
        let c = p.objective();
        let plan = Plan::new(&refs, 1);
        let scales = data_scales(&refs, &c);
        let mut start = default_start(&refs, &c, 1);
        assert_eq!(start.s[0], blocks[0].f0, "the start is meant to be primal feasible");
        let before = start.z[0][0];
        rebalance_start(&plan, &refs, &c, &mut start, scales);
        assert_eq!(start.z[0][0], before * REBALANCE_FLOOR);
        let sol = InteriorPointSolver::default().solve(&p).unwrap();
        assert_eq!(sol.status, SolverStatus::Solved);
        assert!((sol.x[0] + 50.0).abs() < 1e-6, "{}", sol.x[0]);
    }

    /// A problem above [`par`]'s threshold runs its per-block work on both threads of a
    /// two-thread pool and gives the one-thread answer bit for bit: every scalar, the
    /// iteration count, the status and the proposed dual point.
    #[test]
    fn two_threads_give_the_one_thread_answer_bit_for_bit() {
        let problem = random_pairs(16, 3);
        let pool = |threads| rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let blocks = blocks_of(problem.own_constraints());
        let refs: Vec<&Block> = blocks.iter().collect();
        let parallel = |threads: usize| pool(threads).install(|| Plan::new(&refs, problem.n_scalars()).is_parallel());
        assert!(!parallel(1) && parallel(2));
        let solver = InteriorPointSolver {
            propose_dual: true,
            ..Default::default()
        };
        let solve = |threads: usize| pool(threads).install(|| solver.solve(&problem).unwrap());
        let (one, two) = (solve(1), solve(2));
        assert!(one.iterations > 5, "{} iterations", one.iterations);
        assert_eq!((one.status, one.iterations), (two.status, two.iterations));
        let differ = |a: &[f64], b: &[f64]| a.iter().zip(b).filter(|(u, v)| u.to_bits() != v.to_bits()).count();
        assert_eq!(differ(&one.x, &two.x), 0, "scalars that differ, of {}", one.x.len());
        let dual_entries = |d: &Option<Vec<Mat<f64>>>| {
            d.iter()
                .flatten()
                .flat_map(|z| (0..z.nrows()).flat_map(move |i| (0..z.ncols()).map(move |j| z[(i, j)])))
                .collect::<Vec<f64>>()
        };
        assert!(one.dual.is_some());
        let (d1, d2) = (dual_entries(&one.dual), dual_entries(&two.dual));
        assert_eq!(d1.len(), d2.len());
        assert_eq!(differ(&d1, &d2), 0, "dual entries that differ, of {}", d1.len());
    }

    /// [`Plan::map_with_adjoint`] gives, bit for bit, serial and on two threads, what the
    /// blocks' inner products added one block after the other give.
    #[test]
    fn the_fused_adjoint_is_the_separate_passes_bit_for_bit() {
        let problem = random_pairs(16, 3);
        let blocks = blocks_of(problem.own_constraints());
        let refs: Vec<&Block> = blocks.iter().collect();
        let g: Vec<Vec<f64>> = (refs.iter().enumerate())
            .map(|(i, b)| {
                (0..b.n * b.n)
                    .map(|k| ((i * 31 + k * 7) % 13) as f64 / 7.0 - 0.9)
                    .collect()
            })
            .collect();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let plan = Plan::new(&refs, problem.n_scalars());
                assert_eq!(plan.is_parallel(), threads > 1);
                let mut apart = vec![0.25; problem.n_scalars()];
                for (b, gb) in refs.iter().zip(&g) {
                    for (&k, v) in b.vars.iter().zip(b.inner_products(gb, &mut Vec::new())) {
                        apart[k] += v;
                    }
                }
                let mut fused = vec![0.25; problem.n_scalars()];
                let kept = plan.map_with_adjoint(&refs, |i| g[i].clone(), |t| t.as_slice(), &mut fused);
                assert_eq!(kept, g);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
                assert_eq!(bits(&apart), bits(&fused), "{threads} threads");
            });
        }
    }

    /// Problems that share constraints (one `Arc`) and add their own: the warm-started
    /// solver builds the shared blocks once and answers each problem as a cold solve of the
    /// same constraints, unshared, does; a problem with other shared constraints is not
    /// answered from the kept blocks.
    #[test]
    fn shared_constraints_are_built_once_and_answer_like_unshared_ones() {
        let floor = |p: &mut LmiProblem, t: VarId, v: f64| {
            let konst = AffineMat::constant(Mat::from_fn(1, 1, |_, _| v));
            p.require_psd("t >= v", p.var(t).minus(&konst));
        };
        let warm = WarmStarted::default();
        let cold = InteriorPointSolver::default();
        for coupling in [1.0, 3.0] {
            let (mut base, _) = lyapunov(&stable_chain(3, coupling), true);
            let t = VarId(1);
            assert_eq!(base.var_name(t), "t");
            let unshared = base.clone();
            base.share_constraints();
            assert_eq!(base.own_constraints().len(), 0);
            assert_eq!(base.n_constraints(), unshared.n_constraints());
            for v in [0.0, 20.0, 40.0] {
                let (mut p, mut q) = (base.clone(), unshared.clone());
                assert!(Arc::ptr_eq(p.shared_constraints(), base.shared_constraints()));
                floor(&mut p, t, v);
                floor(&mut q, t, v);
                let names: Vec<&str> = p.constraints().map(|c| c.name.as_str()).collect();
                assert_eq!(names, q.constraints().map(|c| c.name.as_str()).collect::<Vec<_>>());
                let (ours, want) = (warm.solve(&p).unwrap(), cold.solve(&q).unwrap());
                assert_eq!(ours.status, SolverStatus::Solved);
                assert!(
                    (ours.objective - want.objective).abs() < 1e-6 * (1.0 + want.objective.abs()),
                    "coupling {coupling}, floor {v}: {} vs {}",
                    ours.objective,
                    want.objective
                );
                if v == 40.0 {
                    assert!((ours.objective - 40.0).abs() < 1e-6, "{}", ours.objective);
                }
            }
            let kept = warm.state().shared.as_ref().map(|s| s.from.clone()).unwrap();
            assert!(Arc::ptr_eq(&kept, base.shared_constraints()));
        }
    }

    /// Lyapunov LMIs: the same optimum as Clarabel for a stable A, a certificate of
    /// infeasibility for −A.
    #[test]
    fn lyapunov_and_infeasibility_agree_with_clarabel() {
        let a = stable_chain(4, 2.0);
        let (p, _) = lyapunov(&a, true);
        let ours = InteriorPointSolver::default().solve(&p).unwrap();
        let theirs = ClarabelSolver::default().solve(&p).unwrap();
        assert_eq!(ours.status, SolverStatus::Solved);
        assert!(
            (ours.objective - theirs.objective).abs() < 1e-6 * theirs.objective.abs(),
            "{} vs {}",
            ours.objective,
            theirs.objective
        );
        let (q, _) = lyapunov(&(&a * faer::Scale(-1.0)), true);
        let sol = InteriorPointSolver::default().solve(&q).unwrap();
        assert!(sol.status.claims_infeasible(), "{:?}", sol.status);
        // the claim comes with its certificate, which the checker accepts
        let farkas = crate::lmi::dual::infeasibility(&q, sol.dual.as_ref().unwrap()).unwrap();
        assert!(farkas.radius() > 1e6, "{farkas:?}");
    }
}
