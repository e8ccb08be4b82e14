//! Level 1: the closed-loop Lyapunov conditions at the vertices, formed here from the closed
//! loops `G_ij = A_i − B_i K_j` and the certificate. Nothing comes from `theorems`: the double
//! sum is split by this file's own [`split`], and where a condition has an equivalent form
//! without the SDP's variables (the disk, the MPC decrease) that form is used.
use crate::certificate::{BoundCheck, Definiteness, Lyapunov, RequiredLmi};
use crate::certificate::{Claim, Claimed, MpcClaim};
use crate::linalg::sym_sqrt;
use crate::spec::Relaxation;
use faer::Mat;

/// One vertex condition of a split double sum `Σ_i Σ_j h_i h_j L_ij < 0` (theory.md §4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Term {
    /// `L_ii < 0`.
    Own(usize),
    /// `L_ij + L_ji < 0`, i < j (Tanaka–Wang).
    Pair(usize, usize),
    /// `2/(r−1) L_ii + L_ij + L_ji < 0`, i ≠ j (Tuan et al. 2001).
    Tuan(usize, usize),
}

/// The vertex conditions whose joint truth implies the double sum is negative for every
/// membership vector. Tanaka–Wang: the sum is `Σ h_i² L_ii + Σ_{i<j} h_i h_j (L_ij + L_ji)`,
/// a nonnegative combination of the conditions. Tuan: Tuan, Apkarian, Narikiyo and Yamamoto
/// (2001), Theorem 2.2.
pub(crate) fn split(r: usize, relaxation: Relaxation) -> Vec<Term> {
    let own = (0..r).map(Term::Own);
    let off: Vec<Term> = match relaxation {
        Relaxation::TanakaWang => (0..r).flat_map(|i| (i + 1..r).map(move |j| Term::Pair(i, j))).collect(),
        Relaxation::Tuan => (0..r)
            .flat_map(|i| (0..r).filter(move |&j| j != i).map(move |j| Term::Tuan(i, j)))
            .collect(),
    };
    own.chain(off).collect()
}

impl Term {
    /// `(weight, i, j)` of each `L_ij` the condition adds.
    fn parts(self, r: usize) -> Vec<(f64, usize, usize)> {
        match self {
            Term::Own(i) => vec![(1.0, i, i)],
            Term::Pair(i, j) => vec![(1.0, i, j), (1.0, j, i)],
            Term::Tuan(i, j) => vec![(2.0 / (r as f64 - 1.0), i, i), (1.0, i, j), (1.0, j, i)],
        }
    }
    fn name(self) -> String {
        match self {
            Term::Own(i) => format!("rule {}", i + 1),
            Term::Pair(i, j) => format!("pair ({}, {})", i + 1, j + 1),
            Term::Tuan(i, j) => format!("Tuan ({}, {})", i + 1, j + 1),
        }
    }
}

/// The closed loop `A_i − B_i K_j` and the entrywise bound `|A_i| + |B_i| |K_j|` of what
/// formed it: the round-off of a product with G is at most `n ε` times the entries of
/// `(|A| + |B||K|) |X|` (Higham, ch. 3), so tolerances are relative to that, not to the
/// (much larger) product of norms.
pub(crate) fn closed_loop(c: &Claim, i: usize, j: usize) -> (Mat<f64>, Mat<f64>) {
    let bk = &c.b[i] * &c.gains[j];
    (&c.a[i] - &bk, abs(&c.a[i]) + abs(&c.b[i]) * abs(&c.gains[j]))
}

/// Frobenius norm. Why not always faer's `norm_l2`: it rescales to avoid overflow, which
/// took 2.4 % of the hybrid online-MPC run (`perf`) in the per-sample check; the plain sum of
/// squares is exact enough whenever no entry is near the overflow or underflow range, and
/// faer's is used otherwise.
pub(crate) fn norm(m: &Mat<f64>) -> f64 {
    let mut sum = 0.0;
    let mut top = 0.0f64;
    for j in 0..m.ncols() {
        for v in m.col(j).iter() {
            sum += v * v;
            top = top.max(v.abs());
        }
    }
    if (1e-100..=1e100).contains(&top) || top == 0.0 {
        sum.sqrt()
    } else {
        m.norm_l2()
    }
}

/// Entrywise absolute value.
pub(crate) fn abs(m: &Mat<f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)].abs())
}

/// `‖ |a| |b| ‖`: the size a product's round-off is relative to.
pub(crate) fn abs_norm(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    norm(&(abs(a) * abs(b)))
}

fn positive(label: &str, m: &Mat<f64>) -> RequiredLmi {
    RequiredLmi {
        label: label.into(),
        matrix: m.clone(),
        kind: Definiteness::PositiveDefinite,
        scale: norm(m),
    }
}

/// Every level-1 condition of the claim, and its scalar bounds.
pub(crate) fn conditions(c: &Claim) -> (Vec<RequiredLmi>, Vec<BoundCheck>) {
    match (&c.condition, &c.lyapunov) {
        (
            Claimed::Quadratic {
                relaxation,
                alpha,
                ellipsoid,
            },
            Lyapunov::Quadratic { x },
        ) => (quadratic(c, x, *relaxation, *alpha), limit_checks(c, x, ellipsoid)),
        (
            Claimed::DRegion {
                center,
                radius,
                alpha,
                ellipsoid,
            },
            Lyapunov::Quadratic { x },
        ) => {
            let mut out = quadratic(c, x, Relaxation::TanakaWang, *alpha);
            out.extend(disk(c, x, *center, *radius));
            (out, limit_checks(c, x, ellipsoid))
        }
        (Claimed::Pdlf { relaxation, ellipsoid }, Lyapunov::Pdlf { q, u, lambda }) => {
            let shapes: Vec<&Mat<f64>> = q.iter().collect();
            let bounds = ellipsoid
                .as_ref()
                .map_or_else(Vec::new, |e| super::ellipsoid::checks(c, &shapes, e));
            (pdlf(c, q, u, *lambda, *relaxation), bounds)
        }
        (Claimed::Mpc(m), Lyapunov::Mpc { x, gamma, .. }) => {
            let mut out = vec![positive("X > 0", x)];
            out.push(initial_state(&m.x0, x));
            out.extend(mpc_cost(c, m, x, *gamma));
            let mut bounds = ellipsoid_bounds(c, m, x, 1.0);
            if let Lyapunov::Mpc { cost_bound, .. } = &c.lyapunov {
                bounds.push(stated_cost(m, x, *gamma, *cost_bound));
            }
            (out, bounds)
        }
        // `Claim::check_consistent` refuses mismatched kinds before this is reached.
        _ => (Vec::new(), Vec::new()),
    }
}

fn limit_checks(c: &Claim, x: &Mat<f64>, e: &Option<crate::certificate::EllipsoidLimits>) -> Vec<BoundCheck> {
    e.as_ref()
        .map_or_else(Vec::new, |e| super::ellipsoid::checks(c, &[x], e))
}

/// Theorem 1 in closed-loop form: `X ≻ 0` and the split of `Σ h_i h_j (He(G_ij X) + 2αX) < 0`
/// (with Σ h_i h_j = 1 the decay term is `2αX` for every blend: `V̇ ≤ −2αV`).
fn quadratic(c: &Claim, x: &Mat<f64>, relaxation: Relaxation, alpha: f64) -> Vec<RequiredLmi> {
    let r = c.a.len();
    let mut out = vec![positive("X > 0", x)];
    for term in split(r, relaxation) {
        let (mut sum, mut scale) = (Mat::<f64>::zeros(x.nrows(), x.nrows()), 0.0);
        for (w, i, j) in term.parts(r) {
            let (g, g_abs) = closed_loop(c, i, j);
            let gx = &g * x;
            sum += (&gx + gx.transpose() + x * faer::Scale(2.0 * alpha)) * faer::Scale(w);
            scale += w * (2.0 * abs_norm(&g_abs, x) + 2.0 * alpha * norm(x));
        }
        out.push(RequiredLmi {
            label: format!(
                "closed loop, {}: He(G_ij X) + 2 alpha X summed < 0 (G_ij = A_i - B_i K_j, alpha = {alpha})",
                term.name()
            ),
            matrix: sum,
            kind: Definiteness::NegativeDefinite,
            scale,
        });
    }
    out
}

/// Theorem 3's disk without its block form: the poles of `G_ii` lie in the disk (center c,
/// radius ρ) with the common X iff `(G_ii − cI) X (G_ii − cI)' − ρ² X < 0` (the Schur
/// complement of theory.md §5's block).
fn disk(c: &Claim, x: &Mat<f64>, center: f64, radius: f64) -> Vec<RequiredLmi> {
    (0..c.a.len())
        .map(|i| {
            let (g, g_abs) = closed_loop(c, i, i);
            let eye = Mat::<f64>::identity(g.nrows(), g.nrows());
            let shifted = &g - &eye * faer::Scale(center);
            let m = &shifted * x * shifted.transpose() - x * faer::Scale(radius * radius);
            let shifted_abs = g_abs + &eye * faer::Scale(center.abs());
            let s = norm(&(&shifted_abs * abs(x) * shifted_abs.transpose())) + radius * radius * norm(x);
            RequiredLmi {
                label: format!(
                    "closed loop, rule {}: (G_ii - c I) X (G_ii - c I)' - radius^2 X < 0 (poles in the disk)",
                    i + 1
                ),
                matrix: m,
                kind: Definiteness::NegativeDefinite,
                scale: s,
            }
        })
        .collect()
}

/// Theorem 4 in closed-loop form: `Q_i > 0` and, for every `Q_q`, the split of the sum of
/// `[−Q_q, G_ij U; U' G_ij', λ((Q_i + Q_j)/2 − U − U')]` (theory.md §6).
fn pdlf(c: &Claim, q: &[Mat<f64>], u: &Mat<f64>, lambda: f64, relaxation: Relaxation) -> Vec<RequiredLmi> {
    let (n, r) = (u.nrows(), c.a.len());
    let qi = |i: usize| if q.len() == 1 { &q[0] } else { &q[i] };
    let mut out: Vec<RequiredLmi> = q
        .iter()
        .enumerate()
        .map(|(k, m)| positive(&format!("Q{} > 0", k + 1), m))
        .collect();
    let he_u = u + u.transpose();
    for (qq, q_next) in q.iter().enumerate() {
        for term in split(r, relaxation) {
            let (mut sum, mut scale) = (Mat::<f64>::zeros(2 * n, 2 * n), 0.0);
            for (w, i, j) in term.parts(r) {
                let (g, g_abs) = closed_loop(c, i, j);
                let gu = &g * u;
                let corner = ((qi(i) + qi(j)) * faer::Scale(0.5) - &he_u) * faer::Scale(lambda);
                let mut blk = Mat::<f64>::zeros(2 * n, 2 * n);
                blk.as_mut()
                    .submatrix_mut(0, 0, n, n)
                    .copy_from(q_next * faer::Scale(-1.0));
                blk.as_mut().submatrix_mut(0, n, n, n).copy_from(&gu);
                blk.as_mut().submatrix_mut(n, 0, n, n).copy_from(gu.transpose());
                blk.as_mut().submatrix_mut(n, n, n, n).copy_from(&corner);
                sum += blk * faer::Scale(w);
                scale +=
                    w * (2.0 * abs_norm(&g_abs, u) + norm(q_next) + lambda * (norm(qi(i)) + norm(qi(j)) + norm(&he_u)));
            }
            out.push(RequiredLmi {
                label: format!(
                    "closed loop, next Q{}, {}: [-Q_next, G_ij U; *, lambda((Q_i + Q_j)/2 - U - U')] summed < 0",
                    qq + 1,
                    term.name()
                ),
                matrix: sum,
                kind: Definiteness::NegativeDefinite,
                scale,
            });
        }
    }
    out
}

/// `[1 x0'; x0 X] ⪰ 0`: the design state lies in the ellipsoid `x' X⁻¹ x ≤ 1`.
pub(crate) fn initial_state(x0: &[f64], x: &Mat<f64>) -> RequiredLmi {
    let n = x.nrows();
    let mut m = Mat::<f64>::zeros(n + 1, n + 1);
    m[(0, 0)] = 1.0;
    for i in 0..n {
        m[(0, i + 1)] = x0[i];
        m[(i + 1, 0)] = x0[i];
    }
    m.as_mut().submatrix_mut(1, 1, n, n).copy_from(x);
    let s = 1.0 + norm(&m);
    RequiredLmi {
        label: "design state inside the ellipsoid: [1 x0'; x0 X] >= 0".into(),
        matrix: m,
        kind: Definiteness::PositiveSemidefinite,
        scale: s,
    }
}

/// Theorem 5's cost condition for every rule pair j ≤ l, from the averaged closed loop
/// `S = (G_jl + G_lj)/2` and gain `K̄ = (K_j + K_l)/2` (theory.md §7 (b), (c)): the
/// Kothare block `[X, X S', X Q½, X K̄' R½; S X, X, 0, 0; Q½ X, 0, γI, 0; R½ K̄ X, 0, 0, γI] ⪰ 0`,
/// and the strict decrease `X − S X S' > 0` (the Schur form of `S' X⁻¹ S < X⁻¹`).
pub(crate) fn mpc_cost(c: &Claim, m: &MpcClaim, x: &Mat<f64>, gamma: f64) -> Vec<RequiredLmi> {
    mpc_cost_with(c, weight_roots(m).as_ref(), x, gamma)
}

/// `(Q½, R½)` of MPC weights, `None` when one is not positive semidefinite.
pub(crate) fn weight_roots(m: &MpcClaim) -> Option<(Mat<f64>, Mat<f64>)> {
    sym_sqrt(m.q.as_ref()).zip(sym_sqrt(m.r.as_ref()))
}

/// [`mpc_cost`] with the weights' square roots given (the online check computes them once
/// for every sample).
pub(crate) fn mpc_cost_with(
    c: &Claim,
    roots: Option<&(Mat<f64>, Mat<f64>)>,
    x: &Mat<f64>,
    gamma: f64,
) -> Vec<RequiredLmi> {
    let (n, mm, r) = c.dims();
    let Some((qh, rh)) = roots else {
        return vec![RequiredLmi {
            label: "the weights Q and R must be positive semidefinite".into(),
            matrix: Mat::from_fn(1, 1, |_, _| f64::NAN),
            kind: Definiteness::PositiveDefinite,
            scale: 1.0,
        }];
    };
    let mut out = Vec::new();
    for j in 0..r {
        for l in j..r {
            let (g1, a1) = closed_loop(c, j, l);
            let (g2, a2) = closed_loop(c, l, j);
            let s = (&g1 + &g2) * faer::Scale(0.5);
            let s_abs = (a1 + a2) * faer::Scale(0.5);
            let kbar = (&c.gains[j] + &c.gains[l]) * faer::Scale(0.5);
            let (sx, qx, rkx) = (&s * x, qh * x, rh * &kbar * x);
            let blk = kothare_block(x, &sx, &qx, &rkx, gamma);
            let scale = 2.0 * norm(x)
                + 2.0 * abs_norm(&s_abs, x)
                + abs_norm(qh, x)
                + norm(&(abs(rh) * abs(&kbar) * abs(x)))
                + gamma * ((n + mm) as f64).sqrt();
            let which = if j == l {
                format!("rule {}", j + 1)
            } else {
                format!("pair ({}, {})", j + 1, l + 1)
            };
            out.push(RequiredLmi {
                label: format!("closed loop, {which}: cost block [X, X S', X Q^1/2, X K' R^1/2; ...] >= 0"),
                matrix: blk,
                kind: Definiteness::PositiveSemidefinite,
                scale,
            });
            let decrease = x - &s * x * s.transpose();
            out.push(RequiredLmi {
                label: format!("closed loop, {which}: strict decrease X - S X S' > 0"),
                matrix: decrease,
                kind: Definiteness::PositiveDefinite,
                scale: norm(x) + norm(&(&s_abs * abs(x) * s_abs.transpose())),
            });
        }
    }
    out
}

/// The Kothare cost block `[X, (SX)', (Q½X)', (R½KX)'; SX, X, 0, 0; Q½X, 0, γI, 0; R½KX, 0, 0,
/// γI]` from its products (theory.md §7 (b)): for a vertex pair's averaged loop or a blend.
pub(crate) fn kothare_block(x: &Mat<f64>, sx: &Mat<f64>, qx: &Mat<f64>, rkx: &Mat<f64>, gamma: f64) -> Mat<f64> {
    let (n, m) = (x.nrows(), rkx.nrows());
    let mut blk = Blocks::new(&[n, n, n, m]);
    blk.set(0, 0, x);
    blk.set(1, 0, sx);
    blk.set(1, 1, x);
    blk.set(2, 0, qx);
    blk.set(2, 2, &(Mat::<f64>::identity(n, n) * faer::Scale(gamma)));
    blk.set(3, 0, rkx);
    blk.set(3, 3, &(Mat::<f64>::identity(m, m) * faer::Scale(gamma)));
    blk.finish()
}

/// Peaks over the invariant ellipsoid `x' X⁻¹ x ≤ 1`: `|k_jr x| ≤ sqrt(k_jr X k_jr')` per
/// rule and input, `|e_k' G x|` per output bound for every rule's and pair's closed loop
/// (Kothare et al.; the peaks are convex, so these vertices bound every blend). `scale` divides the bounds (the online problem is solved at
/// x/‖x‖). Non-strict: a peak may exceed its bound by the solver's accuracy (1e-6).
pub(crate) fn ellipsoid_bounds(c: &Claim, m: &MpcClaim, x: &Mat<f64>, scale: f64) -> Vec<BoundCheck> {
    let peak = |row: Mat<f64>| (&row * x * row.transpose())[(0, 0)].max(0.0).sqrt();
    let within = |p: f64, b: f64| p <= b * (1.0 + 1e-6);
    let mut out = Vec::new();
    for (j, k) in c.gains.iter().enumerate() {
        for (rr, b) in m.u_max.iter().flatten().enumerate() {
            let p = peak(k.as_ref().submatrix(rr, 0, 1, k.ncols()).to_owned());
            out.push(BoundCheck {
                label: format!("rule {}: max |u{}| (feedback part) on the ellipsoid", j + 1, rr + 1),
                peak: p,
                bound: b / scale,
                passed: within(p, b / scale),
            });
        }
    }
    // The blended closed loop Σ_i Σ_j h_i h_j G_ij is a convex combination of G_jj and of the
    // pair averages (G_jl + G_lj)/2 (weights h_j², 2 h_j h_l), and the peak is convex in the
    // row: these vertices bound every blend.
    let r = c.gains.len();
    for j in 0..r {
        for l in j..r {
            let g = if j == l {
                closed_loop(c, j, j).0
            } else {
                (closed_loop(c, j, l).0 + closed_loop(c, l, j).0) * faer::Scale(0.5)
            };
            let which = if j == l {
                format!("rule {}", j + 1)
            } else {
                format!("pair ({}, {})", j + 1, l + 1)
            };
            for (idx, name, b) in &m.output_bounds {
                let p = peak(g.as_ref().submatrix(*idx, 0, 1, g.ncols()).to_owned());
                out.push(BoundCheck {
                    label: format!("{which}: max |{name}(k+1)| on the ellipsoid"),
                    peak: p,
                    bound: b / scale,
                    passed: within(p, b / scale),
                });
            }
        }
    }
    out
}

/// The cost bound the design states is not below `γ x0' X⁻¹ x0`, recomputed here.
fn stated_cost(m: &MpcClaim, x: &Mat<f64>, gamma: f64, stated: f64) -> BoundCheck {
    let x0 = Mat::from_fn(m.x0.len(), 1, |i, _| m.x0[i]);
    let quad = crate::linalg::inverse_spd(x.as_ref()).map_or(f64::NAN, |p| (x0.transpose() * p * &x0)[(0, 0)]);
    let actual = gamma * quad;
    BoundCheck {
        label: "worst-case cost x0' P x0 (P = gamma X^-1) at most the stated cost bound".into(),
        peak: actual,
        bound: stated,
        passed: actual.is_finite() && actual <= stated * (1.0 + 1e-6) + 1e-12,
    }
}

/// A dense symmetric matrix assembled from lower blocks.
pub(crate) struct Blocks {
    at: Vec<usize>,
    m: Mat<f64>,
}

impl Blocks {
    pub(crate) fn new(sizes: &[usize]) -> Self {
        let at: Vec<usize> = std::iter::once(0)
            .chain(sizes.iter().scan(0, |acc, s| {
                *acc += s;
                Some(*acc)
            }))
            .collect();
        let n = at[sizes.len()];
        Blocks {
            at,
            m: Mat::zeros(n, n),
        }
    }
    /// Block (i, j), i ≥ j, and its transpose at (j, i).
    pub(crate) fn set(&mut self, i: usize, j: usize, b: &Mat<f64>) {
        let (r, c) = (self.at[i], self.at[j]);
        self.m.as_mut().submatrix_mut(r, c, b.nrows(), b.ncols()).copy_from(b);
        self.m
            .as_mut()
            .submatrix_mut(c, r, b.ncols(), b.nrows())
            .copy_from(b.transpose());
    }
    pub(crate) fn finish(self) -> Mat<f64> {
        self.m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain sum of squares where it is safe, faer's rescaled norm where it is not: no
    /// overflow to ∞ (which would make every tolerance infinite) or underflow to 0.
    #[test]
    fn the_frobenius_norm_survives_extreme_magnitudes() {
        for scale in [1.0, 1e-200, 1e200, 1e-120, 1e120] {
            let m = Mat::from_fn(2, 2, |i, j| [3.0, 4.0, 12.0, 0.0][i + 2 * j] * scale);
            let got = norm(&m);
            assert!((got / (13.0 * scale) - 1.0).abs() < 1e-14, "{got} at {scale}");
        }
        assert_eq!(norm(&Mat::zeros(3, 3)), 0.0);
        let mut m = Mat::<f64>::identity(2, 2);
        m[(0, 1)] = f64::NAN;
        assert!(norm(&m).is_nan());
        m[(0, 1)] = f64::INFINITY;
        assert_eq!(norm(&m), f64::INFINITY);
    }

    #[test]
    fn the_splits_list_every_condition_once() {
        use Term::*;
        assert_eq!(
            split(3, Relaxation::TanakaWang),
            [Own(0), Own(1), Own(2), Pair(0, 1), Pair(0, 2), Pair(1, 2)]
        );
        assert_eq!(split(2, Relaxation::Tuan), [Own(0), Own(1), Tuan(0, 1), Tuan(1, 0)]);
        assert_eq!(split(3, Relaxation::Tuan).len(), 3 + 6);
        assert_eq!(Tuan(0, 2).parts(3), [(1.0, 0, 0), (1.0, 0, 2), (1.0, 2, 0)]);
    }
}
