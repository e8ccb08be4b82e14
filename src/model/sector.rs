//! Sector nonlinearity (theory.md §1): the 2^p vertex models of a subsystem, memberships,
//! the exactness check and redundant-premise detection; integral augmentation (§3).
use crate::error::{Result, TsfcError};
use crate::model::discretize;
use crate::spec::{Discretization, Entry, Subsystem, TimeDomain};
use faer::Mat;
use faer::linalg::solvers::Solve;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// A premise and its box `[lo, hi]`.
#[derive(Debug, Clone, Serialize)]
pub struct PremiseBounds {
    /// The premise's name.
    pub name: String,
    /// Its expression.
    pub expr: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// Which bound of a premise a rule sits at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum CornerSide {
    /// The upper bound.
    Hi,
    /// The lower bound.
    Lo,
}

impl std::fmt::Display for CornerSide {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CornerSide::Hi => "hi",
            CornerSide::Lo => "lo",
        })
    }
}

/// Where a rule sits on one premise axis.
#[derive(Debug, Clone, Serialize)]
pub struct Corner {
    /// The premise.
    pub premise: String,
    /// Which bound.
    pub side: CornerSide,
    /// The bound's value.
    pub value: f64,
}

/// One rule of the TS model: the plant matrices at a corner of the premise box.
#[derive(Debug, Clone)]
pub struct VertexModel {
    /// 1-based rule number in the thesis ordering (first premise varies slowest, hi first).
    pub index: usize,
    /// The rule's corner, one entry per premise.
    pub corner: Vec<Corner>,
    /// `A_i`.
    pub a: Mat<f64>,
    /// `B_i`.
    pub b: Mat<f64>,
    /// `G_i`, when the subsystem has G.
    pub g: Option<Mat<f64>>,
    /// The constant term `c_i`, when the subsystem has c.
    pub c: Option<Vec<f64>>,
    /// The continuous `(A_i, B_i)` this rule was sampled from (Euler or ZOH), with the
    /// actuator states and without integral states; `None` when nothing was sampled. Why:
    /// the results file states it, so that `verify` can re-derive the sampled matrices from
    /// the period and catch an edited period (`A_d = I + T A` fits any T otherwise).
    pub continuous: Option<(Mat<f64>, Mat<f64>)>,
}

/// The result of the exactness check (thesis Annex B).
#[derive(Debug, Clone, Serialize)]
pub struct Exactness {
    /// Random points checked.
    pub points: usize,
    /// max |M(z) − Σ h_i(z) M_i| / (1 + max_i |M_i|) over entries and sample points.
    pub max_rel_error: f64,
    /// The largest error accepted.
    pub tolerance: f64,
}

/// The TS model of one subsystem (plus integral augmentation, if the spec asks for it).
#[derive(Debug, Clone)]
pub struct TsModel {
    /// The subsystem's name.
    pub subsystem: String,
    /// States of the design model: plant states, actuator outputs `act_<u>` when the actuator
    /// is in the design (theory.md §11), integral states `int_<y>` last.
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// External signals G multiplies.
    pub external: Vec<String>,
    /// Premises and their boxes.
    pub premises: Vec<PremiseBounds>,
    /// The rules, in thesis order.
    pub rules: Vec<VertexModel>,
    /// Outputs with integral action (state names of the plant).
    pub integral_outputs: Vec<String>,
    /// The exactness check.
    pub exactness: Exactness,
    /// Premises the vertex matrices do not depend on (theory.md §1).
    pub redundant_premises: Vec<String>,
    /// Continuous, or discrete with period and discretization (theory.md §2).
    pub time: TimeDomain,
    /// For ZOH: max relative error between the ZOH of the blended model and the blend of the
    /// ZOH vertices (the TS form of a ZOH model is only approximate; theory.md §2).
    pub zoh_blend_error: Option<f64>,
    /// Measured-input compensation, when the subsystem has a `G` term.
    pub compensation: Option<Compensation>,
    /// The actuator the design model contains (theory.md §11): its outputs `act_<u>` follow
    /// the plant states, and the model's input is the command.
    pub actuator: Option<crate::spec::Actuator>,
}

/// `G(z) w` matched by the input: per rule `B_i Γ_i = −G_i`, so `u = … + Σ h_i Γ_i w`
/// cancels it (theory.md §2, thesis eq. 3.21).
#[derive(Debug, Clone)]
pub struct Compensation {
    /// Γ_i (inputs × external), or `None` for all when some rule is unmatched.
    pub gammas: Option<Vec<Mat<f64>>>,
    /// max_i ‖B_i Γ_i + G_i‖ / (1 + ‖G_i‖) (least-squares residual).
    pub max_residual: f64,
    /// The largest residual accepted as matched.
    pub tolerance: f64,
    /// First unmatched rule (1-based), if any.
    pub unmatched_rule: Option<usize>,
}

/// Side of premise `j` (0-based) in rule `i` (0-based) of `p` premises: the first premise
/// varies slowest, upper vertex first (theory.md §1).
pub fn corner_side(i: usize, j: usize, p: usize) -> CornerSide {
    if (i >> (p - 1 - j)) & 1 == 0 {
        CornerSide::Hi
    } else {
        CornerSide::Lo
    }
}

/// Rule weights `h_i(z)` with each premise clamped to its box (theory.md §1).
pub fn memberships(premises: &[PremiseBounds], z: &[f64]) -> Vec<f64> {
    let p = premises.len();
    let w_hi: Vec<f64> = premises
        .iter()
        .zip(z)
        .map(|(pb, &zj)| (zj.clamp(pb.lo, pb.hi) - pb.lo) / (pb.hi - pb.lo))
        .collect();
    (0..1usize << p)
        .map(|i| {
            (0..p)
                .map(|j| match corner_side(i, j, p) {
                    CornerSide::Hi => w_hi[j],
                    CornerSide::Lo => 1.0 - w_hi[j],
                })
                .product()
        })
        .collect()
}

/// The bounds of a subsystem's premises.
pub fn premise_bounds(sub: &Subsystem) -> Vec<PremiseBounds> {
    sub.premises
        .iter()
        .map(|pr| PremiseBounds {
            name: pr.name.clone(),
            expr: pr.expr.text().to_string(),
            lo: pr.lo,
            hi: pr.hi,
        })
        .collect()
}

/// The premise values at corner `i` (rule `i + 1`): every premise at its hi or lo bound.
pub fn corner_point(i: usize, bounds: &[PremiseBounds]) -> Vec<f64> {
    let p = bounds.len();
    (0..p)
        .map(|j| match corner_side(i, j, p) {
            CornerSide::Hi => bounds[j].hi,
            CornerSide::Lo => bounds[j].lo,
        })
        .collect()
}

fn eval_matrix(entries: &[Vec<Entry>], z: &[f64]) -> Mat<f64> {
    let rows = entries.len();
    let cols = entries.first().map_or(0, |r| r.len());
    Mat::from_fn(rows, cols, |i, j| entries[i][j].expr.eval(z))
}

/// Every matrix entry of the subsystem with its key, in a fixed order (A, B, G, c).
fn all_entries(sub: &Subsystem) -> Vec<&Entry> {
    let mut v: Vec<&Entry> = sub.a.iter().flatten().chain(sub.b.iter().flatten()).collect();
    if let Some(g) = &sub.g {
        v.extend(g.iter().flatten());
    }
    if let Some(c) = &sub.c {
        v.extend(c.iter());
    }
    v
}

/// Builds the vertex models, checks exactness and detects redundant premises.
// Length: the model stage in order (vertices, exactness, redundancy, compensation, integral
// augmentation, discretization), each step a few lines on the same intermediate data.
pub fn build(sub: &Subsystem, file: &std::path::Path) -> Result<TsModel> {
    let p = sub.premises.len();
    if p > 16 {
        return Err(TsfcError::Spec {
            file: file.to_path_buf(),
            key: format!("subsystems.{}.premises", sub.name),
            location: None,
            message: format!("{p} premises would give 2^{p} rules; at most 16 premises are supported"),
        });
    }
    let premises = premise_bounds(sub);
    let corner_z = |i: usize| corner_point(i, &premises);
    let entries = all_entries(sub);
    let spec_err = |e: &Entry, message: String| TsfcError::Spec {
        file: file.to_path_buf(),
        key: e.key.clone(),
        location: e.location,
        message,
    };

    if let Some(vs) = &sub.vertices {
        return from_explicit_vertices(sub, vs, file);
    }
    let mut rules = Vec::with_capacity(1 << p);
    for i in 0..1usize << p {
        let z = corner_z(i);
        for e in &entries {
            let v = e.expr.eval(&z);
            if let Some(problem) = crate::limits::magnitude_problem(v) {
                return Err(spec_err(
                    e,
                    format!(
                        "'{}' at the corner {}: {problem}",
                        e.expr.text(),
                        fmt_point(&premises, &z)
                    ),
                ));
            }
        }
        rules.push(VertexModel {
            index: i + 1,
            corner: (0..p)
                .map(|j| Corner {
                    premise: premises[j].name.clone(),
                    side: corner_side(i, j, p),
                    value: z[j],
                })
                .collect(),
            a: eval_matrix(&sub.a, &z),
            b: eval_matrix(&sub.b, &z),
            g: sub.g.as_ref().map(|g| eval_matrix(g, &z)),
            continuous: None,
            c: sub.c.as_ref().map(|c| c.iter().map(|e| e.expr.eval(&z)).collect()),
        });
    }

    // Exactness (theory.md §1, thesis Annex B): each entry at random points of the box must
    // equal the membership-weighted vertex values. Entries are checked one by one so that a
    // failure names the entry that is not multi-affine.
    let points = 200;
    let tolerance = 1e-10;
    let mut rng = StdRng::seed_from_u64(0x75fc);
    let samples: Vec<Vec<f64>> = (0..points)
        .map(|_| premises.iter().map(|pb| rng.random_range(pb.lo..=pb.hi)).collect())
        .collect();
    // Each entry is evaluated once per sample and must be a number there before anything else
    // (theory.md §12: a NaN inside the box is its own error, not a failure of
    // multi-affinity). The memberships are computed once per sample for all entries:
    // recomputing them per entry was 12 % of the instructions of `tsfc synth specs/quad.toml
    // --design attitude_pdlf` (callgrind: 394 M before, 345 M after).
    let values: Vec<Vec<f64>> = entries
        .iter()
        .map(|e| samples.iter().map(|z| e.expr.eval(z)).collect())
        .collect();
    if let Some((e, problem)) = first_undefined(&entries, &values, &samples, &premises) {
        return Err(spec_err(e, problem));
    }
    let sample_h: Vec<Vec<f64>> = samples.iter().map(|z| memberships(&premises, z)).collect();
    let corners: Vec<Vec<f64>> = (0..1usize << p).map(corner_z).collect();
    let mut max_rel_error: f64 = 0.0;
    for (e, direct_values) in entries.iter().zip(&values) {
        let at_corners: Vec<f64> = corners.iter().map(|z| e.expr.eval(z)).collect();
        let scale = 1.0 + at_corners.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for ((z, h), &direct) in samples.iter().zip(&sample_h).zip(direct_values) {
            let blended: f64 = h.iter().zip(&at_corners).map(|(hi, v)| hi * v).sum();
            let rel = (direct - blended).abs() / scale;
            if rel.is_nan() || rel > tolerance {
                return Err(spec_err(
                    e,
                    format!(
                        "'{}' is not multi-affine in the premises ({}): at {} it is {direct:.6e} but the TS blend of the vertices gives {blended:.6e} (relative error {rel:.2e}); sector nonlinearity needs degree ≤ 1 in each premise — declare the nonlinear factor as a premise",
                        e.expr.text(),
                        premises.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", "),
                        fmt_point(&premises, z)
                    ),
                ));
            }
            max_rel_error = max_rel_error.max(rel);
        }
    }

    let redundant_premises = (0..p)
        .filter(|&j| {
            let bit = 1usize << (p - 1 - j);
            (0..1usize << p)
                .filter(|i| i & bit == 0)
                .all(|i| same_vertex(&rules[i], &rules[i | bit]))
        })
        .map(|j| premises[j].name.clone())
        .collect();

    let mut model = TsModel {
        subsystem: sub.name.clone(),
        states: sub.states.clone(),
        inputs: sub.inputs.clone(),
        external: sub.external.clone(),
        premises,
        rules,
        integral_outputs: sub.integral.iter().map(|&k| sub.states[k].clone()).collect(),
        exactness: Exactness {
            points,
            max_rel_error,
            tolerance,
        },
        redundant_premises,
        time: sub.time,
        zoh_blend_error: None,
        compensation: None,
        actuator: None,
    };
    augment_actuator(&mut model, sub);
    if let TimeDomain::Discrete {
        period,
        method: Some(method),
    } = sub.time
    {
        for r in &mut model.rules {
            discretize_vertex(r, period, method);
        }
        if method == Discretization::Zoh {
            model.zoh_blend_error = Some(zoh_blend_error(sub, &model, period, &samples));
        }
    }
    model.compensation = sub.g.as_ref().map(|_| compensation(&model.rules));
    augment_integral(&mut model, &sub.integral);
    Ok(model)
}

/// A model from explicit vertices (no premises: the exactness check does not apply, and the
/// rules carry no corner). Discretization and integral action apply as for premise models.
fn from_explicit_vertices(
    sub: &Subsystem,
    vs: &[crate::spec::ExplicitVertex],
    file: &std::path::Path,
) -> Result<TsModel> {
    let mut rules = Vec::new();
    for (i, (a, b)) in vs.iter().enumerate() {
        for e in a.iter().chain(b).flatten() {
            let v = e.expr.eval(&[]);
            if !v.is_finite() {
                return Err(TsfcError::Spec {
                    file: file.to_path_buf(),
                    key: e.key.clone(),
                    location: e.location,
                    message: format!("'{}' evaluates to {v}; expected a finite number", e.expr.text()),
                });
            }
        }
        rules.push(VertexModel {
            index: i + 1,
            corner: Vec::new(),
            a: eval_matrix(a, &[]),
            b: eval_matrix(b, &[]),
            g: None,
            c: sub.c.as_ref().map(|c| c.iter().map(|e| e.expr.eval(&[])).collect()),
            continuous: None,
        });
    }
    let mut model = TsModel {
        subsystem: sub.name.clone(),
        states: sub.states.clone(),
        inputs: sub.inputs.clone(),
        external: sub.external.clone(),
        premises: Vec::new(),
        rules,
        integral_outputs: sub.integral.iter().map(|&k| sub.states[k].clone()).collect(),
        exactness: Exactness {
            points: 0,
            max_rel_error: 0.0,
            tolerance: 0.0,
        },
        redundant_premises: Vec::new(),
        time: sub.time,
        zoh_blend_error: None,
        compensation: None,
        actuator: None,
    };
    augment_actuator(&mut model, sub);
    if let TimeDomain::Discrete {
        period,
        method: Some(method),
    } = sub.time
    {
        for r in &mut model.rules {
            discretize_vertex(r, period, method);
        }
    }
    augment_integral(&mut model, &sub.integral);
    Ok(model)
}

/// The actuator outputs appended to the continuous vertices' state (theory.md §11), before
/// any discretization: the sampled model is then the ZOH (or Euler) of the augmented one.
fn augment_actuator(model: &mut TsModel, sub: &Subsystem) {
    let Some(act) = sub.design_actuator() else { return };
    for r in &mut model.rules {
        super::actuator::augment_vertex(r, act);
    }
    model
        .states
        .extend(sub.inputs.iter().map(|u| super::actuator::state_name(u)));
    model.actuator = Some(act);
}

/// `[B G c]` as one input matrix, discretized together with A.
fn discretize_vertex(r: &mut VertexModel, t: f64, method: Discretization) {
    let n = r.a.nrows();
    let (mb, mg) = (r.b.ncols(), r.g.as_ref().map_or(0, |g| g.ncols()));
    let mc = usize::from(r.c.is_some());
    let e = Mat::from_fn(n, mb + mg + mc, |i, j| {
        if j < mb {
            r.b[(i, j)]
        } else if j < mb + mg {
            r.g.as_ref().expect("mg > 0")[(i, j - mb)]
        } else {
            r.c.as_ref().expect("mc > 0")[i]
        }
    });
    let (ad, ed) = match method {
        Discretization::Euler => discretize::euler(&r.a, &e, t),
        Discretization::Zoh => discretize::zoh(&r.a, &e, t),
    };
    r.continuous = Some((std::mem::replace(&mut r.a, ad), r.b.clone()));
    r.b = ed.as_ref().submatrix(0, 0, n, mb).to_owned();
    if let Some(g) = &mut r.g {
        *g = ed.as_ref().submatrix(0, mb, n, mg).to_owned();
    }
    if let Some(c) = &mut r.c {
        *c = (0..n).map(|i| ed[(i, mb + mg)]).collect();
    }
}

/// ZOH of the state-dependent model at sample points vs the blend of the ZOH vertices.
fn zoh_blend_error(sub: &Subsystem, model: &TsModel, t: f64, samples: &[Vec<f64>]) -> f64 {
    let mut worst: f64 = 0.0;
    for z in samples.iter().take(50) {
        let (mut a, mut b) = (eval_matrix(&sub.a, z), eval_matrix(&sub.b, z));
        if let Some(act) = sub.design_actuator() {
            (a, b) = super::actuator::augment(&a, &b, act);
        }
        let (ad, bd) = discretize::zoh(&a, &b, t);
        let h = memberships(&model.premises, z);
        let mut ab = Mat::<f64>::zeros(ad.nrows(), ad.ncols());
        let mut bb = Mat::<f64>::zeros(bd.nrows(), bd.ncols());
        for (hi, r) in h.iter().zip(&model.rules) {
            ab += &r.a * faer::Scale(*hi);
            bb += &r.b * faer::Scale(*hi);
        }
        let scale = 1.0 + crate::linalg::max_abs(ad.as_ref()).max(crate::linalg::max_abs(bd.as_ref()));
        let err = crate::linalg::max_abs((&ad - &ab).as_ref()).max(crate::linalg::max_abs((&bd - &bb).as_ref()));
        worst = worst.max(err / scale);
    }
    worst
}

/// Least-squares Γ_i with `B_i Γ_i = −G_i` per rule, and whether it is exact.
fn compensation(rules: &[VertexModel]) -> Compensation {
    let tolerance = 1e-9;
    let mut gammas = Vec::new();
    let mut max_residual: f64 = 0.0;
    let mut unmatched_rule = None;
    for r in rules {
        let g = r.g.as_ref().expect("compensation needs G");
        let neg_g = g * faer::Scale(-1.0);
        // Minimum-norm least squares through the SVD-based pseudo-inverse of B.
        let gamma = match r.b.thin_svd() {
            Ok(svd) => {
                let (u, s, v) = (svd.U(), svd.S(), svd.V());
                let smax = (0..s.dim()).map(|k| s[k]).fold(0.0, f64::max);
                let cutoff = smax * 1e-12 * r.b.nrows().max(r.b.ncols()) as f64;
                let mut ut_g = u.transpose() * &neg_g;
                for k in 0..s.dim() {
                    let inv = if s[k] > cutoff { 1.0 / s[k] } else { 0.0 };
                    for c in 0..ut_g.ncols() {
                        ut_g[(k, c)] *= inv;
                    }
                }
                v * ut_g
            }
            Err(_) => Mat::zeros(r.b.ncols(), g.ncols()),
        };
        let resid = crate::linalg::max_abs((&r.b * &gamma + g).as_ref()) / (1.0 + crate::linalg::max_abs(g.as_ref()));
        max_residual = max_residual.max(resid);
        if resid > tolerance && unmatched_rule.is_none() {
            unmatched_rule = Some(r.index);
        }
        gammas.push(gamma);
    }
    Compensation {
        gammas: unmatched_rule.is_none().then_some(gammas),
        max_residual,
        tolerance,
        unmatched_rule,
    }
}

/// Which premises one matrix entry depends on (by comparing its values at corners that
/// differ in one premise only).
#[derive(Debug, Clone, Serialize)]
pub struct EntryDependence {
    /// The entry's key path.
    pub key: String,
    /// Its expression.
    pub expr: String,
    /// The premises it depends on.
    pub premises: Vec<String>,
}

/// The premise dependence of every state-dependent entry of a subsystem (constant entries
/// are left out), for `tsfc rules`.
pub fn entry_dependence(sub: &Subsystem) -> Vec<EntryDependence> {
    let p = sub.premises.len();
    let bounds = premise_bounds(sub);
    let corners: Vec<Vec<f64>> = (0..1usize << p).map(|i| corner_point(i, &bounds)).collect();
    all_entries(sub)
        .into_iter()
        .filter_map(|e| {
            let vals: Vec<f64> = corners.iter().map(|z| e.expr.eval(z)).collect();
            let premises: Vec<String> = (0..p)
                .filter(|&j| {
                    let bit = 1usize << (p - 1 - j);
                    (0..1usize << p)
                        .filter(|i| i & bit == 0)
                        .any(|i| !close(vals[i], vals[i | bit]))
                })
                .map(|j| sub.premises[j].name.clone())
                .collect();
            (!premises.is_empty()).then(|| EntryDependence {
                key: e.key.clone(),
                expr: e.expr.text().to_string(),
                premises,
            })
        })
        .collect()
}

/// The first entry that is not a usable number at one of the sample points (`values[entry]
/// [sample]`), with the message.
fn first_undefined<'a>(
    entries: &[&'a Entry],
    values: &[Vec<f64>],
    samples: &[Vec<f64>],
    premises: &[PremiseBounds],
) -> Option<(&'a Entry, String)> {
    entries.iter().zip(values).find_map(|(e, vals)| {
        samples.iter().zip(vals).find_map(|(z, &v)| {
            crate::limits::magnitude_problem(v).map(|problem| {
                let message = format!(
                    "'{}' at the sample point {} inside the premise box: {problem} (every entry must be a number on the whole box)",
                    e.expr.text(),
                    fmt_point(premises, z)
                );
                (*e, message)
            })
        })
    })
}

fn fmt_point(premises: &[PremiseBounds], z: &[f64]) -> String {
    let parts: Vec<String> = premises
        .iter()
        .zip(z)
        .map(|(p, v)| format!("{}={v:.4}", p.name))
        .collect();
    if parts.is_empty() {
        "(no premises)".into()
    } else {
        parts.join(", ")
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
}

fn same_mat(a: &Mat<f64>, b: &Mat<f64>) -> bool {
    (0..a.nrows()).all(|i| (0..a.ncols()).all(|j| close(a[(i, j)], b[(i, j)])))
}

fn same_vertex(x: &VertexModel, y: &VertexModel) -> bool {
    same_mat(&x.a, &y.a)
        && same_mat(&x.b, &y.b)
        && match (&x.g, &y.g) {
            (Some(p), Some(q)) => same_mat(p, q),
            _ => true,
        }
        && match (&x.c, &y.c) {
            (Some(p), Some(q)) => p.iter().zip(q).all(|(a, b)| close(*a, *b)),
            _ => true,
        }
}

/// Integral action (theory.md §3, continuous): `xi' = y − r` with `y = C x` selecting the
/// outputs, `A~ = [A 0; C 0]`, `B~ = [B; 0]`, `G~ = [G; 0]`, `c~ = [c; 0]` (the reference
/// enters the error dynamics, not the design model).
/// Discrete time: `xi(k+1) = xi(k) + T (y(k) − r)`, `A~ = [A 0; T C I]` (theory.md §3, §8 item 6).
fn augment_integral(model: &mut TsModel, outputs: &[usize]) {
    if outputs.is_empty() {
        return;
    }
    let (coupling, self_loop) = match model.time.period() {
        None => (1.0, 0.0),
        Some(t) => (t, 1.0),
    };
    let n = model.states.len();
    let q = outputs.len();
    for r in &mut model.rules {
        let a = &r.a;
        r.a = Mat::from_fn(n + q, n + q, |i, j| {
            if i < n && j < n {
                a[(i, j)]
            } else if i >= n && j < n && outputs[i - n] == j {
                coupling
            } else if i >= n && j >= n && i == j {
                self_loop
            } else {
                0.0
            }
        });
        let b = &r.b;
        r.b = Mat::from_fn(n + q, b.ncols(), |i, j| if i < n { b[(i, j)] } else { 0.0 });
        if let Some(g) = &r.g {
            r.g = Some(Mat::from_fn(
                n + q,
                g.ncols(),
                |i, j| {
                    if i < n { g[(i, j)] } else { 0.0 }
                },
            ));
        }
        if let Some(c) = &mut r.c {
            c.resize(n + q, 0.0);
        }
    }
    for &o in outputs {
        model.states.push(format!("int_{}", model.states[o]));
    }
}

impl VertexModel {
    /// The plant rows `(A_11, B_eff, c_1)` of this rule for equilibria: the first `n` (plant)
    /// states, without integral rows; with the actuator in the design model its steady state
    /// `u_a = g u_c` is folded into the input matrix, `B_eff = g A_12 + B_1` (theory.md §11;
    /// continuous `B_1 = 0`, sampled both blocks are nonzero).
    pub fn plant_rows(
        &self,
        n: usize,
        m: usize,
        act: Option<crate::spec::Actuator>,
    ) -> (Mat<f64>, Mat<f64>, Option<Vec<f64>>) {
        let a = self.a.as_ref().submatrix(0, 0, n, n).to_owned();
        let mut b = self.b.as_ref().submatrix(0, 0, n, m).to_owned();
        if let Some(act) = act {
            b += self.a.as_ref().submatrix(0, n, n, m) * faer::Scale(act.gain);
        }
        (a, b, self.c.as_ref().map(|c| c[..n].to_vec()))
    }
}

impl TsModel {
    /// Number of plant states (without actuator and integral states).
    pub fn n_plant(&self) -> usize {
        let na = self.actuator.map_or(0, |_| self.inputs.len());
        self.states.len() - na - self.integral_outputs.len()
    }

    /// Per rule, the input that holds the plant at `x = 0` against its constant term,
    /// `u = −B_eff⁺ c` (least squares; e.g. the hover thrust `m g / cc` of the altitude);
    /// `None` when the model has no constant term.
    pub fn equilibrium_input(&self) -> Option<Vec<Vec<f64>>> {
        let (n, m) = (self.n_plant(), self.inputs.len());
        self.rules
            .iter()
            .map(|r| {
                let (_, b, c) = r.plant_rows(n, m, self.actuator);
                let c = c?;
                let cm = Mat::from_fn(n, 1, |i, _| c[i]);
                let btb = b.transpose() * &b;
                let u = btb.partial_piv_lu().solve(b.transpose() * &cm);
                Some((0..m).map(|k| -u[(k, 0)]).collect::<Vec<f64>>())
            })
            .collect::<Option<Vec<_>>>()
            .filter(|us| us.iter().flatten().all(|v| v.is_finite()))
    }
    /// A state row where `B_eff,i u_ff + c_i` has one strict sign in every rule: then no blend
    /// of the rules holds the plant at `x = 0` with the feedforward `u_ff` (the row is a
    /// separating hyperplane, theory.md §3). `None` when some blend may.
    pub fn feedforward_offset(&self, ff: &[f64]) -> Option<usize> {
        let (n, m) = (self.n_plant(), self.inputs.len());
        let u = Mat::from_fn(m, 1, |k, _| ff[k]);
        let rows: Vec<Vec<f64>> = (self.rules.iter())
            .map(|r| {
                let (_, b, c) = r.plant_rows(n, m, self.actuator);
                let bu = &b * &u;
                let scale =
                    b.norm_l2() * u.norm_l2() + c.as_ref().map_or(0.0, |c| c.iter().map(|v| v * v).sum::<f64>().sqrt());
                let tol = 1e-9 * scale;
                (0..n)
                    .map(|i| {
                        let v = bu[(i, 0)] + c.as_ref().map_or(0.0, |c| c[i]);
                        if v.abs() > tol { v.signum() } else { 0.0 }
                    })
                    .collect()
            })
            .collect();
        (0..n).find(|&i| rows[0][i] != 0.0 && rows.iter().all(|r| r[i] == rows[0][i]))
    }

    /// A model from given vertex matrices (for benchmarks, tests and tools that produce
    /// vertices themselves). `vertices.len()` must be a power of two; the premises are
    /// synthetic `z1..zp` on `[0, 1]`, and the exactness check is vacuous (reported as 0 points).
    pub fn from_vertices(name: &str, vertices: Vec<(Mat<f64>, Mat<f64>)>) -> TsModel {
        let r = vertices.len();
        assert!(r.is_power_of_two(), "vertex count must be a power of two, got {r}");
        let p = r.trailing_zeros() as usize;
        let n = vertices[0].0.nrows();
        let m = vertices[0].1.ncols();
        let premises: Vec<PremiseBounds> = (0..p)
            .map(|j| PremiseBounds {
                name: format!("z{}", j + 1),
                expr: format!("z{}", j + 1),
                lo: 0.0,
                hi: 1.0,
            })
            .collect();
        let rules = vertices
            .into_iter()
            .enumerate()
            .map(|(i, (a, b))| VertexModel {
                index: i + 1,
                corner: (0..p)
                    .map(|j| {
                        let side = corner_side(i, j, p);
                        Corner {
                            premise: premises[j].name.clone(),
                            side,
                            value: if side == CornerSide::Hi { 1.0 } else { 0.0 },
                        }
                    })
                    .collect(),
                a,
                b,
                g: None,
                c: None,
                continuous: None,
            })
            .collect();
        TsModel {
            subsystem: name.to_string(),
            states: (1..=n).map(|i| format!("x{i}")).collect(),
            inputs: (1..=m).map(|i| format!("u{i}")).collect(),
            external: Vec::new(),
            premises,
            rules,
            integral_outputs: Vec::new(),
            exactness: Exactness {
                points: 0,
                max_rel_error: 0.0,
                tolerance: 0.0,
            },
            redundant_premises: Vec::new(),
            time: TimeDomain::Continuous,
            zoh_blend_error: None,
            compensation: None,
            actuator: None,
        }
    }

    /// True when every rule has the same B (exactly, up to round-off): then the pair
    /// conditions of Theorems 1 and 3 are implied by the diagonal ones (theory.md §4).
    pub fn common_b(&self) -> bool {
        self.rules.windows(2).all(|w| same_mat(&w[0].b, &w[1].b))
    }

    /// For every rule, the first rule with exactly the same `A_i` and `B_i` (itself when it
    /// has no earlier twin). The design conditions depend on a rule only through `(A_i, B_i)`,
    /// so twins may share their variables (theory.md §1, "Duplicate rules"). Exact: a twin up
    /// to round-off would make the tied SDP a different one.
    pub fn first_twin(&self) -> Vec<usize> {
        let same = |x: &VertexModel, y: &VertexModel| x.a == y.a && x.b == y.b;
        (0..self.rules.len())
            .map(|i| (0..=i).find(|&j| same(&self.rules[j], &self.rules[i])).unwrap_or(i))
            .collect()
    }
}

#[cfg(test)]
mod tests;
