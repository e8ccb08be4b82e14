//! Theorem 5, TS fuzzy MPC (theory.md §7, Feng 2010 after Kothare et al. 1996).
//!
//! Offline: minimize γ subject to (a) `[1 x0'; x0 X] ⪰ 0`, (b) the cost block for every rule,
//! (c) its double-sum pair form (dropped with a common B, theory.md §4), (d) input bounds
//! `[Uc Y_j; Y_j' X] ⪰ 0`, `Uc_rr ≤ u_max²`, and optional state/output bounds
//! `[Z C(A_j X + B_j Y_j); * X] ⪰ 0`, `Z_rr ≤ y_max²`. `Y_j = −K_j X` (law `u = −K(h) x`).
//!
//! Online ([`OnlineMpc`]): the same (b)–(d) with (a) replaced by the one-step cost block in
//! the current state and memberships, `u(k|k)` a decision variable. Everything that does not
//! depend on the state is built once; a step only adds the state-dependent constraints. Where
//! each Y_j is in its own block (b) only, the online problem leaves the Y_j out and recovers
//! the gains from X and γ (theory.md §7).
use super::{BlockRows, BuiltProblem, Certificate, Condition, Definiteness, Lyapunov, RequiredLmi, fro};
use crate::error::{Result, TsfcError};
use crate::linalg::{from_rows, inverse_spd, right_solve_spd, sym_sqrt};
use crate::lmi::dual::lower_bound;
use crate::lmi::{AffineMat, LmiProblem, SdpSolver, SolverStatus, VarId};
use crate::model::TsModel;
use crate::spec::MpcSpec;
use faer::Mat;

/// Theorem 5 (theory.md §7): the fuzzy MPC of Feng, offline and online.
pub struct FengMpc {
    /// The design state.
    pub x0: Vec<f64>,
    /// State weight Q.
    pub q: Mat<f64>,
    /// Input weight R.
    pub r: Mat<f64>,
    /// `Q^{1/2}`.
    pub q_half: Mat<f64>,
    /// `R^{1/2}`.
    pub r_half: Mat<f64>,
    /// Symmetric bound on the feedback part per input: `min(hi − u_ff, u_ff − lo)` (theory.md §7).
    pub u_max: Option<Vec<f64>>,
    /// (design-state index, name, bound).
    pub output_bounds: Vec<(usize, String, f64)>,
}

impl FengMpc {
    /// The condition of a spec's MPC settings.
    pub fn new(spec: &MpcSpec) -> Self {
        let q = from_rows(&spec.q, spec.q.len());
        let r = from_rows(&spec.r, spec.r.len());
        // Spec validation guarantees symmetry; a non-PSD weight has no square root and is
        // reported by `synth` before the solve (see `weights_ok`).
        let q_half = sym_sqrt(q.as_ref()).unwrap_or_else(|| Mat::zeros(q.nrows(), q.ncols()));
        let r_half = sym_sqrt(r.as_ref()).unwrap_or_else(|| Mat::zeros(r.nrows(), r.ncols()));
        let u_max = spec.input_bounds.as_ref().map(|b| {
            b.iter()
                .zip(&spec.feedforward)
                .map(|(&(lo, hi), &ff)| f64::min(hi - ff, ff - lo))
                .collect()
        });
        FengMpc {
            x0: spec.x0.clone(),
            q,
            r,
            q_half,
            r_half,
            u_max,
            output_bounds: spec.output_bounds.clone(),
        }
    }

    /// Q ⪰ 0 and R ≻ 0 (checked, with a message, before any solve).
    pub fn weights_ok(&self) -> std::result::Result<(), String> {
        if sym_sqrt(self.q.as_ref()).is_none() {
            return Err("Q must be positive semidefinite".into());
        }
        let rmin = crate::linalg::sym_eigenvalues(self.r.as_ref())
            .map_err(|e| e.to_string())?
            .first()
            .copied()
            .unwrap_or(0.0);
        if rmin <= 0.0 {
            return Err("R must be positive definite".into());
        }
        Ok(())
    }
}

/// Handles of the variables shared by the offline and online problems.
struct MpcVars {
    x: VarId,
    ys: Vec<VarId>,
    gamma: VarId,
    uc: Option<VarId>,
    z: Option<VarId>,
}

fn unit_row(n: usize, k: usize) -> Mat<f64> {
    Mat::from_fn(1, n, |_, j| if j == k { 1.0 } else { 0.0 })
}

/// Scalar entry (k, k) of a symmetric matrix expression as a 1x1 expression.
fn diag_entry(e: &AffineMat, k: usize) -> AffineMat {
    let n = e.rows();
    e.lmul(&unit_row(n, k)).rmul(&unit_row(n, k).transpose().to_owned())
}

fn one() -> AffineMat {
    AffineMat::constant(Mat::identity(1, 1))
}

/// Whether the online problem can leave out the Y_j (theory.md §7, "Online, with the Y_j eliminated"): each
/// Y_j is then in its rule's cost block (b) only, which holds with a common B (no pair blocks)
/// and without input or output bounds (whose blocks (d) and (e) hold Y_j too).
fn y_eliminable(mpc: &FengMpc, model: &TsModel) -> bool {
    mpc.u_max.is_none() && mpc.output_bounds.is_empty() && model.common_b()
}

/// The cost blocks (b) with Y_j eliminated (theory.md §7): for every rule,
/// `[X, *, *; D A_j X, D (X + γ B_j R⁻¹ B_j') D, *; Q½ X, 0, γI] ⪰ 0` with a positive diagonal
/// D, 3n × 3n in X and γ only, which holds exactly when some Y_j makes (b) hold. `None` when
/// R is not invertible.
fn build_eliminated(mpc: &FengMpc, model: &TsModel, p: &mut LmiProblem) -> Option<MpcVars> {
    let n = model.states.len();
    let r_inv = inverse_spd(mpc.r.as_ref())?;
    let x = p.symmetric("X", n);
    let gamma = p.scalar("gamma");
    let xe = p.var(x);
    let ge = p.var(gamma);
    let zeros = AffineMat::zeros(n, n);
    for (j, v) in model.rules.iter().enumerate() {
        let brb = &v.b * &r_inv * v.b.transpose();
        // The congruence diag(I, D, I) keeps the set and balances the block: at X = I, γ = 1
        // its middle diagonal is 1 like the others' (B R⁻¹ B' reaches 43 on the quad). Hybrid
        // run, attitude iterations: 1,642 unscaled, 1,373 with D (the full problem: 1,417).
        let d = Mat::from_fn(n, n, |i, k| if i == k { 1.0 / (1.0 + brb[(i, i)]).sqrt() } else { 0.0 });
        let ax = xe.lmul(&(&d * &v.a));
        let qx = xe.lmul(&mpc.q_half);
        let lower = xe.lmul(&d).rmul(&d).plus(&ge.times_identity(n).lmul(&(&d * &brb * &d)));
        p.require_psd(
            format!("(b) rule {}, Y_{} eliminated", j + 1, j + 1),
            AffineMat::block(&[
                vec![xe.clone(), ax.t(), qx.t()],
                vec![ax, lower, zeros.clone()],
                vec![qx, zeros.clone(), ge.times_identity(n)],
            ]),
        );
    }
    Some(MpcVars {
        x,
        ys: Vec::new(),
        gamma,
        uc: None,
        z: None,
    })
}

/// The gains that make every cost block (b) hold when its eliminated form does (theory.md
/// §7): with `P = γ X⁻¹`, `K_j = (B_j' P B_j + R)⁻¹ B_j' P A_j`, the Y_j = −K_j X that
/// minimizes the block's Schur complement. `None` when X or `B_j' P B_j + R` is not
/// positive definite.
fn eliminated_gains(mpc: &FengMpc, model: &TsModel, x: &Mat<f64>, gamma: f64) -> Option<Vec<Mat<f64>>> {
    let p = inverse_spd(x.as_ref())? * faer::Scale(gamma);
    model
        .rules
        .iter()
        .map(|v| {
            let bp = v.b.transpose() * &p;
            let m = &bp * &v.b + &mpc.r;
            // K = M⁻¹ B'PA, as (A'PB M⁻¹)' with M symmetric
            let kt = right_solve_spd((&bp * &v.a).transpose(), m.as_ref())?;
            Some(kt.transpose().to_owned())
        })
        .collect()
}

/// (b)/(c), (d) and the output blocks — everything that does not depend on x0 or on the
/// state scale. Bounds on the diagonals of Uc and Z are added by the caller (they scale).
fn build_common(mpc: &FengMpc, model: &TsModel, p: &mut LmiProblem) -> (MpcVars, usize, usize) {
    let n = model.states.len();
    let m = model.inputs.len();
    let r = model.rules.len();
    let x = p.symmetric("X", n);
    let ys: Vec<VarId> = (0..r).map(|j| p.full(&format!("Y{}", j + 1), m, n)).collect();
    let gamma = p.scalar("gamma");
    let uc = mpc.u_max.as_ref().map(|_| p.symmetric("Uc", m));
    let z = (!mpc.output_bounds.is_empty()).then(|| p.symmetric("Z", mpc.output_bounds.len()));
    let xe = p.var(x);
    let ye: Vec<AffineMat> = ys.iter().map(|y| p.var(*y)).collect();
    let ge = p.var(gamma);
    let mut lmis = 0;
    // (G_jl + G_lj) X / 2 (G_jj X when j == l): the closed loop of a rule or the pair average,
    // the vertices of the blend Σ h_i h_j G_ij.
    let averaged_loop = |j: usize, l: usize| -> AffineMat {
        let (vj, vl) = (&model.rules[j], &model.rules[l]);
        xe.lmul(&vj.a)
            .plus(&ye[l].lmul(&vj.b))
            .plus(&xe.lmul(&vl.a))
            .plus(&ye[j].lmul(&vl.b))
            .scale_by(0.5)
    };
    // The cost block of (b) (j == l) and (c) (j < l): averaged closed-loop terms.
    let cost_block = |j: usize, l: usize| -> AffineMat {
        let g21 = averaged_loop(j, l);
        let g41 = ye[j].plus(&ye[l]).scale_by(0.5).lmul(&mpc.r_half);
        let g31 = xe.lmul(&mpc.q_half);
        let z_nn = AffineMat::zeros(n, n);
        let z_mn = AffineMat::zeros(m, n);
        AffineMat::block(&[
            vec![xe.clone(), g21.t(), g31.t(), g41.t()],
            vec![g21, xe.clone(), z_nn.clone(), z_mn.t()],
            vec![g31, z_nn, ge.times_identity(n), AffineMat::zeros(n, m)],
            vec![g41, z_mn, AffineMat::zeros(m, n), ge.times_identity(m)],
        ])
    };
    for j in 0..r {
        p.require_psd(format!("(b) rule {}", j + 1), cost_block(j, j));
        lmis += 1;
    }
    let mut pairs_dropped = 0;
    if model.common_b() {
        pairs_dropped = r * (r - 1) / 2;
    } else {
        for j in 0..r {
            for l in j + 1..r {
                p.require_psd(format!("(c) pair ({}, {})", j + 1, l + 1), cost_block(j, l));
                lmis += 1;
            }
        }
    }
    if let Some(uc) = uc {
        let uce = p.var(uc);
        for (j, y) in ye.iter().enumerate() {
            p.require_psd(
                format!("(d) rule {}", j + 1),
                AffineMat::block(&[vec![uce.clone(), y.clone()], vec![y.t(), xe.clone()]]),
            );
            lmis += 1;
        }
    }
    if let Some(z) = z {
        let ze = p.var(z);
        let c = Mat::from_fn(mpc.output_bounds.len(), n, |i, k| {
            if mpc.output_bounds[i].0 == k { 1.0 } else { 0.0 }
        });
        // x(k+1) = Σ h_i h_j G_ij x: the rules and the pair averages (G_jl + G_lj)/2 are the
        // vertices of the blend (theory.md §7; as the cost block's pairs).
        for j in 0..r {
            for l in j..r {
                let cx = averaged_loop(j, l).lmul(&c);
                let which = if j == l {
                    format!("rule {}", j + 1)
                } else {
                    format!("pair ({}, {})", j + 1, l + 1)
                };
                p.require_psd(
                    format!("output bounds, {which}"),
                    AffineMat::block(&[vec![ze.clone(), cx.clone()], vec![cx.t(), xe.clone()]]),
                );
                lmis += 1;
            }
        }
    }
    (MpcVars { x, ys, gamma, uc, z }, lmis, pairs_dropped)
}

/// Relative margin by which the SDP tightens every input and output bound. An active bound
/// is met by the solver only to its accuracy, and the verifier's peak `√(g X g')` from
/// `K = Y X⁻¹` amplifies that (measured: 1.000001 of 1 on an active state bound, past the
/// verifier's 1e-6 slack); 1e-5 leaves room for it and costs nothing a user can see.
const BOUND_MARGIN: f64 = 1e-5;

/// `(bound (1 − margin))² − E_kk ≥ 0` for each diagonal entry of a bound matrix (input or
/// output bounds), with the bounds divided by `scale` (the online problem is solved on x/‖x‖).
fn add_diag_bounds(p: &mut LmiProblem, var: Option<VarId>, bounds: &[f64], scale: f64, what: &str) -> usize {
    let Some(v) = var else { return 0 };
    let e = p.var(v);
    for (k, b) in bounds.iter().enumerate() {
        let lim = (b * (1.0 - BOUND_MARGIN) / scale).powi(2);
        p.require_psd(
            format!("{what} {}", k + 1),
            diag_entry(&e, k)
                .scale_by(-1.0)
                .plus_const(&Mat::from_fn(1, 1, |_, _| lim)),
        );
    }
    bounds.len()
}

fn output_limits(mpc: &FengMpc) -> Vec<f64> {
    mpc.output_bounds.iter().map(|b| b.2).collect()
}

impl Condition for FengMpc {
    fn id(&self) -> crate::spec::Theorem {
        crate::spec::Theorem::FengMpc
    }

    fn build(&self, model: &TsModel) -> BuiltProblem {
        let n = model.states.len();
        let mut p = LmiProblem::new();
        let (v, mut lmis, pairs_dropped) = build_common(self, model, &mut p);
        // (a) [1 x0'; x0 X] ⪰ 0
        let x0 = Mat::from_fn(n, 1, |i, _| self.x0[i]);
        p.require_psd(
            "(a) [1 x0'; x0 X]",
            AffineMat::block(&[
                vec![one(), AffineMat::constant(x0.transpose().to_owned())],
                vec![AffineMat::constant(x0), p.var(v.x)],
            ]),
        );
        lmis += 1;
        lmis += add_diag_bounds(
            &mut p,
            v.uc,
            self.u_max.as_deref().unwrap_or(&[]),
            1.0,
            "Uc_rr <= u_max^2, input",
        );
        lmis += add_diag_bounds(&mut p, v.z, &output_limits(self), 1.0, "Z_rr <= y_max^2, output");
        p.minimize_scalar(v.gamma, 1.0);
        let mut vars = vec![("X".to_string(), v.x), ("gamma".to_string(), v.gamma)];
        vars.extend(v.ys.iter().enumerate().map(|(j, y)| (format!("Y{}", j + 1), *y)));
        BuiltProblem {
            problem: p,
            vars,
            lmis,
            pairs_dropped,
            scale_bound: None,
            rule_vars: v.ys.iter().map(|y| vec![*y]).collect(),
        }
    }

    fn certificate(&self, built: &BuiltProblem, x: &[f64]) -> Option<Certificate> {
        let xm = built.value("X", x);
        let gamma = built.value("gamma", x)[(0, 0)];
        let r = built.vars.iter().filter(|(n, _)| n.starts_with('Y')).count();
        let gains = (0..r)
            .map(|j| {
                right_solve_spd(
                    (built.value(&format!("Y{}", j + 1), x) * faer::Scale(-1.0)).as_ref(),
                    xm.as_ref(),
                )
            })
            .collect::<Option<Vec<_>>>()?;
        let p = inverse_spd(xm.as_ref())? * faer::Scale(gamma);
        let x0 = Mat::from_fn(self.x0.len(), 1, |i, _| self.x0[i]);
        let cost_bound = (x0.transpose() * &p * &x0)[(0, 0)];
        Some(Certificate {
            gains,
            lyapunov: Lyapunov::Mpc {
                x: xm,
                p,
                gamma,
                cost_bound,
            },
        })
    }

    fn claimed(&self) -> super::Claimed {
        super::Claimed::Mpc(super::MpcClaim {
            q: self.q.clone(),
            r: self.r.clone(),
            x0: self.x0.clone(),
            u_max: self.u_max.clone(),
            output_bounds: self.output_bounds.clone(),
        })
    }

    fn required(&self, model: &TsModel, cert: &Certificate) -> Vec<RequiredLmi> {
        let Lyapunov::Mpc { x, gamma, .. } = &cert.lyapunov else {
            return vec![RequiredLmi::unusable("Theorem 5", cert)];
        };
        let (gamma, n) = (*gamma, x.nrows());
        let x0 = Mat::from_fn(n, 1, |i, _| self.x0[i]);
        let mut out = vec![RequiredLmi {
            label: "X > 0".into(),
            matrix: x.clone(),
            kind: Definiteness::PositiveDefinite,
            scale: fro(x),
        }];
        let mut a = BlockRows::new(&[1, n]);
        a.set(0, 0, &Mat::identity(1, 1));
        a.set(1, 0, &x0);
        a.set(1, 1, x);
        out.push(RequiredLmi {
            label: "(a) [1 x0'; x0 X] >= 0".into(),
            matrix: a.finish(),
            kind: Definiteness::PositiveSemidefinite,
            scale: 1.0 + fro(&x0) + fro(x),
        });
        out.extend(cost_and_decrease(self, model, &cert.gains, x, gamma));
        out
    }
}

/// (b), all (c) pairs, and the strict Lyapunov decrease `Acl' X^{-1} Acl ≺ X^{-1}` of every
/// vertex loop and pair average (which proves quadratic stability of the blended loop by
/// matrix convexity), rebuilt from the gains with `Y_j = −K_j X`.
fn cost_and_decrease(mpc: &FengMpc, model: &TsModel, gains: &[Mat<f64>], x: &Mat<f64>, gamma: f64) -> Vec<RequiredLmi> {
    let n = x.nrows();
    let m = model.inputs.len();
    let r = model.rules.len();
    let ys: Vec<Mat<f64>> = gains.iter().map(|k| k * x * faer::Scale(-1.0)).collect();
    let p = inverse_spd(x.as_ref()).unwrap_or_else(|| Mat::zeros(n, n));
    let mut out = Vec::new();
    for j in 0..r {
        for l in j..r {
            let (vj, vl) = (&model.rules[j], &model.rules[l]);
            let g21 = (&vj.a * x + &vj.b * &ys[l] + &vl.a * x + &vl.b * &ys[j]) * faer::Scale(0.5);
            let g41 = &mpc.r_half * (&ys[j] + &ys[l]) * faer::Scale(0.5);
            let g31 = &mpc.q_half * x;
            let mut b = BlockRows::new(&[n, n, n, m]);
            b.set(0, 0, x);
            b.set(1, 0, &g21);
            b.set(1, 1, x);
            b.set(2, 0, &g31);
            b.set(2, 2, &(Mat::<f64>::identity(n, n) * faer::Scale(gamma)));
            b.set(3, 0, &g41);
            b.set(3, 3, &(Mat::<f64>::identity(m, m) * faer::Scale(gamma)));
            let scale = 2.0 * fro(x) + fro(&g21) + fro(&g31) + fro(&g41) + gamma * ((n + m) as f64).sqrt();
            let label = if j == l {
                format!("(b) rule {} >= 0", j + 1)
            } else {
                format!("(c) pair ({}, {}) >= 0", j + 1, l + 1)
            };
            out.push(RequiredLmi {
                label,
                matrix: b.finish(),
                kind: Definiteness::PositiveSemidefinite,
                scale,
            });
            let acl = ((&vj.a - &vj.b * &gains[l]) + (&vl.a - &vl.b * &gains[j])) * faer::Scale(0.5);
            let dec = acl.transpose() * &p * &acl - &p;
            let label = if j == l {
                format!("strict decrease, rule {}: Acl' X^-1 Acl - X^-1 < 0", j + 1)
            } else {
                format!("strict decrease, pair ({}, {}) average loop", j + 1, l + 1)
            };
            out.push(RequiredLmi {
                label,
                matrix: dec,
                kind: Definiteness::NegativeDefinite,
                scale: fro(&(acl.transpose() * &p * &acl)) + fro(&p),
            });
        }
    }
    out
}

/// One online (receding-horizon) MPC step: the solver's answer, unverified (the caller checks
/// it with `verify::online`, which shares no code with this builder).
#[derive(Debug, Clone)]
pub struct OnlineStep {
    /// Input `u(k|k)` to apply (feedback part; add the feedforward).
    pub u: Vec<f64>,
    /// The cost bound γ.
    pub gamma: f64,
    /// A certified lower bound on the optimal γ of this step (docs/theory.md §13), when the
    /// solver proposed a dual point and it passed [`crate::lmi::dual::lower_bound`]: no
    /// feasible point of the step's problem with norm up to the answer's has a lower cost.
    /// `γ − gamma_lower_bound` bounds how far γ is from the optimum.
    pub gamma_lower_bound: Option<f64>,
    /// The gains `K_j`.
    pub gains: Vec<Mat<f64>>,
    /// `x/‖x‖`, the state the problem was solved at.
    pub x_normalized: Vec<f64>,
    /// `u(k|k)/‖x‖`.
    pub u_normalized: Vec<f64>,
    /// `X` of the normalized problem.
    pub lyapunov: Mat<f64>,
    /// `γ` of the normalized problem.
    pub gamma_normalized: f64,
    /// `‖x‖` (0 at the origin, where `u = 0` without a solve).
    pub scale: f64,
    /// The solver's status.
    pub status: SolverStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall time (s).
    pub solve_time_s: f64,
}

/// The online problem with everything state-independent built once (theory.md §7 online).
pub struct OnlineMpc {
    mpc: FengMpc,
    model: TsModel,
    base: LmiProblem,
    vars: MpcVars,
    u: VarId,
}

impl OnlineMpc {
    /// Builds the state-independent part once; the weights must be valid (Q ⪰ 0, R ≻ 0) and
    /// match the model's dimensions. Where each Y_j would be in its rule's cost block only,
    /// the problem leaves the Y_j out (theory.md §7, "Online, with the Y_j eliminated"): the quad's attitude
    /// step then has 25 scalars instead of 97 and cost blocks of 18 rows instead of 21, and
    /// the gains come from X and γ (docs/benchmarks.md "2026-12-24 (4)").
    pub fn new(model: &TsModel, spec: &MpcSpec) -> Result<Self> {
        Self::build(model, spec, true)
    }

    /// [`OnlineMpc::new`], with the Y_j left out only when `eliminate` (and possible).
    fn build(model: &TsModel, spec: &MpcSpec, eliminate: bool) -> Result<Self> {
        crate::linalg::sequential_kernels();
        let mpc = FengMpc::new(spec);
        mpc.weights_ok()
            .map_err(|m| TsfcError::Usage(format!("online MPC: {m}")))?;
        if mpc.q.nrows() != model.states.len() || mpc.r.nrows() != model.inputs.len() {
            return Err(TsfcError::Usage(format!(
                "online MPC: Q is {0}x{0} and R {1}x{1}, but the model has {2} states and {3} inputs",
                mpc.q.nrows(),
                mpc.r.nrows(),
                model.states.len(),
                model.inputs.len()
            )));
        }
        let mut base = LmiProblem::new();
        let eliminated = (eliminate && y_eliminable(&mpc, model))
            .then(|| build_eliminated(&mpc, model, &mut base))
            .flatten();
        let vars = match eliminated {
            Some(vars) => vars,
            None => build_common(&mpc, model, &mut base).0,
        };
        let u = base.full("u", model.inputs.len(), 1);
        base.minimize_scalar(vars.gamma, 1.0);
        // a step's clone shares them, and the warm-started solver builds their blocks once
        base.share_constraints();
        Ok(OnlineMpc {
            mpc,
            model: model.clone(),
            base,
            vars,
            u,
        })
    }

    /// The weights and bounds (for the step's verification).
    pub fn weights(&self) -> &FengMpc {
        &self.mpc
    }

    /// The vertex models the steps are solved on.
    pub fn model(&self) -> &TsModel {
        &self.model
    }

    /// Solves the online problem at state `x` with rule weights `h` (Σ h = 1). The problem
    /// is homogeneous in the state scale, so it is solved for x/‖x‖ with the bounds divided
    /// by ‖x‖, and scaled back (theory.md §7, Numerics). At x = 0 the answer is u = 0.
    // Length: the online problem (theory.md §7) is built, solved, read back and checked in one
    // place so that the normalization by ‖x‖ is undone exactly where it was applied.
    pub fn step(&self, x: &[f64], h: &[f64], solver: &dyn SdpSolver) -> Result<OnlineStep> {
        let n = self.model.states.len();
        let m = self.model.inputs.len();
        if x.len() != n || h.len() != self.model.rules.len() {
            return Err(TsfcError::Usage(format!(
                "online MPC step: expected {n} states and {} weights",
                self.model.rules.len()
            )));
        }
        let s = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if s == 0.0 {
            return Ok(OnlineStep {
                u: vec![0.0; m],
                gamma: 0.0,
                gamma_lower_bound: Some(0.0),
                gains: Vec::new(),
                x_normalized: vec![0.0; n],
                u_normalized: vec![0.0; m],
                lyapunov: Mat::zeros(n, n),
                gamma_normalized: 0.0,
                scale: 0.0,
                status: SolverStatus::Solved,
                iterations: 0,
                solve_time_s: 0.0,
            });
        }
        let xh = Mat::from_fn(n, 1, |i, _| x[i] / s);
        let mut ah = Mat::<f64>::zeros(n, n);
        let mut bh = Mat::<f64>::zeros(n, m);
        for (w, v) in h.iter().zip(&self.model.rules) {
            ah += &v.a * faer::Scale(*w);
            bh += &v.b * faer::Scale(*w);
        }
        let mut p = self.base.clone();
        let ue = p.var(self.u);
        let xe = p.var(self.vars.x);
        let ge = p.var(self.vars.gamma);
        // [1 *; A x + B u, X; Q½ x, 0, γI; R½ u, 0, 0, γI] ⪰ 0
        let next = ue.lmul(&bh).plus_const(&(&ah * &xh));
        let qx = AffineMat::constant(&self.mpc.q_half * &xh);
        let ru = ue.lmul(&self.mpc.r_half);
        p.require_psd(
            "(a') online cost",
            AffineMat::block(&[
                vec![one(), next.t(), qx.t(), ru.t()],
                vec![next, xe, AffineMat::zeros(n, n), AffineMat::zeros(n, m)],
                vec![qx, AffineMat::zeros(n, n), ge.times_identity(n), AffineMat::zeros(n, m)],
                vec![ru, AffineMat::zeros(m, n), AffineMat::zeros(m, n), ge.times_identity(m)],
            ]),
        );
        if let Some(umax) = &self.mpc.u_max {
            for (k, b) in umax.iter().enumerate() {
                let uk = ue.lmul(&unit_row(m, k));
                let lim = Mat::from_fn(1, 1, |_, _| b / s);
                p.require_psd(format!("u{} <= u_max", k + 1), uk.scale_by(-1.0).plus_const(&lim));
                p.require_psd(format!("u{} >= -u_max", k + 1), uk.plus_const(&lim));
            }
        }
        add_diag_bounds(
            &mut p,
            self.vars.uc,
            self.mpc.u_max.as_deref().unwrap_or(&[]),
            s,
            "Uc_rr <= u_max^2, input",
        );
        add_diag_bounds(
            &mut p,
            self.vars.z,
            &output_limits(&self.mpc),
            s,
            "Z_rr <= y_max^2, output",
        );
        let sol = solver.solve(&p)?;
        let uh = p.value(self.u, &sol.x);
        let xs = p.value(self.vars.x, &sol.x);
        let gamma_h = p.value(self.vars.gamma, &sol.x)[(0, 0)];
        let u: Vec<f64> = (0..m).map(|k| uh[(k, 0)] * s).collect();
        let gains: Option<Vec<Mat<f64>>> = if self.vars.ys.is_empty() {
            eliminated_gains(&self.mpc, &self.model, &xs, gamma_h)
        } else {
            self.vars
                .ys
                .iter()
                .map(|y| right_solve_spd((p.value(*y, &sol.x) * faer::Scale(-1.0)).as_ref(), xs.as_ref()))
                .collect()
        };
        let gamma_lower_bound = sol
            .dual
            .as_ref()
            .and_then(|z| lower_bound(&p, z).ok())
            .map(|b| b.within(sol.x.iter().map(|v| v * v).sum::<f64>().sqrt()) * s * s);
        Ok(OnlineStep {
            u,
            gamma: gamma_h * s * s,
            gamma_lower_bound,
            gains: gains.unwrap_or_default(),
            x_normalized: (0..n).map(|i| xh[(i, 0)]).collect(),
            u_normalized: (0..m).map(|k| uh[(k, 0)]).collect(),
            lyapunov: xs,
            gamma_normalized: gamma_h,
            scale: s,
            status: sol.status,
            iterations: sol.iterations,
            solve_time_s: sol.solve_time_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::ipm::InteriorPointSolver;
    use crate::model::sector::memberships;
    use crate::spec::TheoremSpec;

    fn attitude_mpc() -> (TsModel, MpcSpec) {
        let spec = crate::spec::load(std::path::Path::new("specs/quad.toml")).unwrap();
        let d = spec.designs.iter().find(|d| d.name == "attitude_mpc").unwrap();
        let TheoremSpec::FengMpc(m) = &d.theorem else {
            unreachable!()
        };
        let sub = &spec.subsystems[d.subsystem];
        (crate::model::sector::build(sub, &spec.file).unwrap(), (**m).clone())
    }

    /// Leaving the Y_j out changes the problem's size, not its optimum: at three states the
    /// eliminated and the full online problem have the same optimal γ to their certified
    /// bounds, and the gains computed from X and γ make every rule's full cost block (b) hold
    /// and are its minimizer. (The blocks alone hold with gains 10 % off too: not every rule
    /// block is tight at the online optimum.)
    #[test]
    fn eliminating_y_keeps_the_online_optimum_and_gives_gains_that_hold() {
        let (model, m) = attitude_mpc();
        let (full, reduced) = (
            OnlineMpc::build(&model, &m, false).unwrap(),
            OnlineMpc::build(&model, &m, true).unwrap(),
        );
        assert_eq!((full.base.n_scalars(), reduced.base.n_scalars()), (97, 25));
        let solver = InteriorPointSolver {
            propose_dual: true,
            ..Default::default()
        };
        let h = memberships(&model.premises, &[1.5, -2.0]);
        for x in [
            [0.8, 0.1, 0.8, -0.2, -0.3, 0.05],
            [0.1, -2.0, 0.0, 0.4, 0.0, 1.0],
            [-0.5, 0.0, 0.2, 0.0, 0.9, 0.0],
        ] {
            let (a, b) = (
                full.step(&x, &h, &solver).unwrap(),
                reduced.step(&x, &h, &solver).unwrap(),
            );
            // each answer's γ is above the other problem's certified lower bound (theory.md
            // §13): the brackets [bound, γ] of the two optima overlap (measured: the γ 1e-7
            // apart, each bracket up to 1.2e-6 wide)
            let (la, lb) = (a.gamma_lower_bound.unwrap(), b.gamma_lower_bound.unwrap());
            assert!(
                a.gamma >= lb && b.gamma >= la,
                "{} >= {la}, {} >= {lb}",
                a.gamma,
                b.gamma
            );
            assert!(a.gamma - la <= 1e-5 * a.gamma && b.gamma - lb <= 1e-5 * b.gamma);
            assert_eq!(b.gains.len(), model.rules.len());
            // the full blocks (b) as the theorem's own rebuild forms them from the gains
            let full_blocks = cost_and_decrease(&reduced.mpc, &model, &b.gains, &b.lyapunov, b.gamma_normalized);
            let rules: Vec<&RequiredLmi> = full_blocks.iter().filter(|r| r.label.starts_with("(b)")).collect();
            assert_eq!(rules.len(), model.rules.len());
            for r in rules {
                let low = crate::linalg::sym_eigenvalues(r.matrix.as_ref()).unwrap()[0];
                assert!(
                    low >= -1e-7 * fro(&r.matrix),
                    "{}: smallest eigenvalue {low:e}",
                    r.label
                );
            }
            // and the gain is the minimizer: (b)'s Schur complement term at it is the reduced
            // block's, (AX)'(X + γ B R⁻¹ B')⁻¹(AX) (Woodbury), which a gain 10 % off is not
            let (x, g) = (&b.lyapunov, b.gamma_normalized);
            let x_inv = inverse_spd(x.as_ref()).unwrap();
            let r_inv = inverse_spd(reduced.mpc.r.as_ref()).unwrap();
            for (v, k) in model.rules.iter().zip(&b.gains) {
                let y = k * x * faer::Scale(-1.0);
                let next = &v.a * x + &v.b * &y;
                let full =
                    next.transpose() * &x_inv * &next + y.transpose() * &reduced.mpc.r * &y * faer::Scale(1.0 / g);
                let ax = &v.a * x;
                let lower = inverse_spd((x + &v.b * &r_inv * v.b.transpose() * faer::Scale(g)).as_ref()).unwrap();
                let eliminated = ax.transpose() * lower * &ax;
                assert!(fro(&(&full - &eliminated)) <= 1e-9 * fro(&eliminated));
            }
        }
    }

    /// The gain formula on a scalar plant `x+ = a x + b u` with `P = γ/X`:
    /// `K = b P a / (b² P + r)`, the Riccati gain.
    #[test]
    fn the_eliminated_gain_is_the_riccati_gain_of_p() {
        let (mut model, _) = attitude_mpc();
        let (a, b, q, r) = (1.2, 0.5, 2.0, 0.3);
        model.rules.truncate(1);
        model.rules[0].a = Mat::from_fn(1, 1, |_, _| a);
        model.rules[0].b = Mat::from_fn(1, 1, |_, _| b);
        let mpc = FengMpc {
            x0: vec![1.0],
            q: Mat::from_fn(1, 1, |_, _| q),
            r: Mat::from_fn(1, 1, |_, _| r),
            q_half: Mat::from_fn(1, 1, |_, _| q.sqrt()),
            r_half: Mat::from_fn(1, 1, |_, _| r.sqrt()),
            u_max: None,
            output_bounds: Vec::new(),
        };
        let (x, gamma) = (Mat::from_fn(1, 1, |_, _| 4.0), 10.0);
        let k = eliminated_gains(&mpc, &model, &x, gamma).unwrap();
        let p = gamma / 4.0;
        assert!((k[0][(0, 0)] - b * p * a / (b * b * p + r)).abs() < 1e-14);
    }
}
