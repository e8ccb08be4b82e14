//! Level 2: the blended closed loop `G(h) = A(h) − B(h) K(h)` at sampled membership vectors —
//! every corner, every pair midpoint and random points of the simplex — checked against the
//! Lyapunov decrease itself, not against any split of the double sum. For the PDLF the next
//! memberships differ from the current ones (`V(k+1) = x' G' Q(h+)⁻¹ G x`).
use super::vertex::{abs, abs_norm, kothare_block, norm, weight_roots};
use crate::certificate::{Claim, Claimed};
use crate::certificate::{Definiteness, Lyapunov, RequiredLmi, check};
use crate::linalg::symmetrize;
use faer::Mat;
use faer::Side;
use faer::linalg::solvers::Solve;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// Random membership vectors per check, on top of the corners and midpoints.
pub const RANDOM_POINTS: usize = 64;
/// Pair midpoints are all listed up to this many; beyond, this many random pairs.
pub const MAX_MIDPOINTS: usize = 2016;

/// The outcome of the sampled check.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SampledCheck {
    /// Whether the decrease held at every sample.
    pub passed: bool,
    /// Membership vectors (PDLF: `(h, h+)` transitions) checked.
    pub samples: usize,
    /// Samples where a condition failed.
    pub failed_samples: usize,
    /// The smallest relative margin over all samples.
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub worst_relative_margin: f64,
    /// The condition and memberships of that margin.
    pub worst_label: String,
}

/// Corners, pair midpoints and random points of the r-simplex (fixed seed: reproducible).
pub(crate) fn memberships(r: usize) -> Vec<Vec<f64>> {
    let unit = |i: usize| (0..r).map(|k| f64::from(u8::from(k == i))).collect::<Vec<f64>>();
    let mut out: Vec<Vec<f64>> = (0..r).map(unit).collect();
    let mut rng = StdRng::seed_from_u64(0x75_f0c);
    let mid = |i: usize, j: usize| (0..r).map(|k| if k == i || k == j { 0.5 } else { 0.0 }).collect();
    if r * r.saturating_sub(1) / 2 <= MAX_MIDPOINTS {
        out.extend(
            (0..r)
                .flat_map(|i| (i + 1..r).map(move |j| (i, j)))
                .map(|(i, j)| mid(i, j)),
        );
    } else {
        out.extend((0..MAX_MIDPOINTS).map(|_| {
            let i = rng.random_range(0..r);
            mid(i, (i + 1 + rng.random_range(0..r - 1)) % r)
        }));
    }
    for _ in 0..RANDOM_POINTS {
        // Uniform on the simplex: normalized exponentials.
        let e: Vec<f64> = (0..r).map(|_| -(1.0 - rng.random::<f64>()).ln()).collect();
        let s: f64 = e.iter().sum();
        out.push(e.iter().map(|v| v / s).collect());
    }
    out
}

/// `Σ h_i M_i`.
fn blend(h: &[f64], ms: &[Mat<f64>]) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(ms[0].nrows(), ms[0].ncols());
    for (w, m) in h.iter().zip(ms) {
        out += m * faer::Scale(*w);
    }
    out
}

/// The blended closed loop, its gain and the entrywise bound `|A| + |B||K|` of what formed
/// it (tolerances are relative to products with it; see `vertex::closed_loop`).
fn blended(c: &Claim, h: &[f64]) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
    let (a, b, k) = (blend(h, &c.a), blend(h, &c.b), blend(h, &c.gains));
    let g_abs = abs(&a) + abs(&b) * abs(&k);
    (&a - &b * &k, k, g_abs)
}

/// A membership vector for a label: in full up to [`FULL_H`] rules; beyond, its nonzero
/// weights by rule number (`h3 = 0.500`), the largest [`FULL_H`] of them when there are more
/// (a 64-rule label listed 64 weights on one summary line).
fn fmt_h(h: &[f64]) -> String {
    if h.len() <= FULL_H {
        let v: Vec<String> = h.iter().map(|w| format!("{w:.3}")).collect();
        return format!("[{}]", v.join(", "));
    }
    let mut nonzero: Vec<(usize, f64)> = h.iter().copied().enumerate().filter(|(_, w)| *w != 0.0).collect();
    let all = nonzero.len();
    nonzero.sort_by(|a, b| b.1.total_cmp(&a.1));
    nonzero.truncate(FULL_H);
    let least = nonzero.last().map_or(0.0, |e| e.1);
    nonzero.sort_by_key(|e| e.0);
    let v: Vec<String> = nonzero.iter().map(|(i, w)| format!("h{} = {w:.3}", i + 1)).collect();
    let rest = match all - nonzero.len() {
        0 => String::new(),
        more => format!(", and {more} more of at most {least:.3}"),
    };
    let zeros = if all < h.len() { "; the other rules 0" } else { "" };
    format!("[{}{rest}{zeros}]", v.join(", "))
}

/// Rules up to which a membership vector is shown in full.
const FULL_H: usize = 8;

/// The decrease conditions at one sample: `(what, matrices)`.
/// `Q½`, `R½` of an MPC claim (computed once per check).
type Roots = (Mat<f64>, Mat<f64>);

fn at_sample(c: &Claim, h: &[f64], h_next: &[f64], roots: Option<&Roots>) -> Vec<RequiredLmi> {
    let (g, k, g_abs) = blended(c, h);
    let req = |label: &str, matrix: Mat<f64>, kind, scale| RequiredLmi {
        label: label.into(),
        matrix,
        kind,
        scale,
    };
    match (&c.condition, &c.lyapunov) {
        (Claimed::Quadratic { .. } | Claimed::DRegion { .. }, Lyapunov::Quadratic { x }) => {
            let alpha = match c.condition {
                Claimed::Quadratic { alpha, .. } | Claimed::DRegion { alpha, .. } => alpha,
                _ => 0.0,
            };
            let gx = &g * x;
            let he = &gx + gx.transpose() + x * faer::Scale(2.0 * alpha);
            let scale = 2.0 * abs_norm(&g_abs, x) + 2.0 * alpha * norm(x);
            vec![req(
                "He(G(h) X) + 2 alpha X < 0",
                he,
                Definiteness::NegativeDefinite,
                scale,
            )]
        }
        (Claimed::Pdlf { .. }, Lyapunov::Pdlf { q, lambda, .. }) => {
            let qb = |w: &[f64]| if q.len() == 1 { q[0].clone() } else { blend(w, q) };
            vec![pdlf_at(&qb(h), &qb(h_next), &g, *lambda)]
        }
        (Claimed::Mpc(_), Lyapunov::Mpc { x, gamma, .. }) => match roots {
            Some(r) => mpc_at(r, x, *gamma, &g, &k, &g_abs),
            None => Vec::new(),
        },
        _ => Vec::new(),
    }
}

/// `V(k+1) < λ V(k)` for `V = x' Q(h)⁻¹ x`, in the metric of `V` so the margin is a ratio:
/// with `Q(h) = L L'`, the largest eigenvalue of `L' G' Q(h+)⁻¹ G L` is the worst
/// `V(k+1)/V(k)` over x, and `λ I − L' G' Q(h+)⁻¹ G L > 0` is required (theory.md §6).
fn pdlf_at(q_now: &Mat<f64>, q_next: &Mat<f64>, g: &Mat<f64>, lambda: f64) -> RequiredLmi {
    let n = g.nrows();
    let (Ok(now), Ok(next)) = (
        symmetrize(q_now.as_ref()).llt(Side::Lower),
        symmetrize(q_next.as_ref()).llt(Side::Lower),
    ) else {
        return RequiredLmi {
            label: "Q(h) and Q(h+) must be positive definite".into(),
            matrix: Mat::from_fn(1, 1, |_, _| f64::NAN),
            kind: Definiteness::PositiveDefinite,
            scale: 1.0,
        };
    };
    let gl = g * now.L();
    let ratio = gl.transpose() * next.solve(&gl);
    let m = Mat::<f64>::identity(n, n) * faer::Scale(lambda) - &ratio;
    RequiredLmi {
        label: "V(k+1)/V(k) < lambda: lambda I - L' G(h)' Q(h+)^-1 G(h) L > 0 (Q(h) = L L')".into(),
        matrix: m,
        kind: Definiteness::PositiveDefinite,
        scale: lambda + norm(&ratio),
    }
}

/// Theorem 5 at one sample: the cost block `[X, X G', X Q½, X K' R½; G X, X, 0, 0; Q½ X, 0,
/// γI, 0; R½ K X, 0, 0, γI] ⪰ 0` of the blended loop (the Schur form of `P − G'PG − Q −
/// K'RK ⪰ 0`, `P = γ X⁻¹`, without the inverse) and the strict decrease `X − G X G' > 0`.
fn mpc_at(
    (qh, rh): &Roots,
    x: &Mat<f64>,
    gamma: f64,
    g: &Mat<f64>,
    k: &Mat<f64>,
    g_abs: &Mat<f64>,
) -> Vec<RequiredLmi> {
    let (n, m) = (x.nrows(), k.nrows());
    let (gx, qx, rkx) = (g * x, qh * x, rh * k * x);
    let blk = kothare_block(x, &gx, &qx, &rkx, gamma);
    let scale = 2.0 * norm(x)
        + abs_norm(g_abs, x)
        + abs_norm(qh, x)
        + norm(&(abs(rh) * abs(k) * abs(x)))
        + gamma * ((n + m) as f64).sqrt();
    vec![
        RequiredLmi {
            label: "cost decrease of G(h), K(h): Kothare block >= 0".into(),
            matrix: blk,
            kind: Definiteness::PositiveSemidefinite,
            scale,
        },
        RequiredLmi {
            label: "X - G(h) X G(h)' > 0".into(),
            matrix: x - &gx * g.transpose(),
            kind: Definiteness::PositiveDefinite,
            scale: norm(x) + norm(&(g_abs * abs(x) * g_abs.transpose())),
        },
    ]
}

/// Checks the blended decrease at every sample.
pub(crate) fn check_samples(c: &Claim) -> SampledCheck {
    let r = c.a.len();
    let points = memberships(r);
    // (h, h+): the same h for a common Lyapunov function; for the PDLF every corner to
    // every corner, and each sample to the next one.
    let mut pairs: Vec<(&[f64], &[f64])> = points.iter().map(|h| (h.as_slice(), h.as_slice())).collect();
    if matches!(c.lyapunov, Lyapunov::Pdlf { ref q, .. } if q.len() > 1) {
        pairs = (0..r)
            .flat_map(|i| (0..r).map(move |j| (i, j)))
            .map(|(i, j)| (points[i].as_slice(), points[j].as_slice()))
            .chain((0..points.len()).map(|k| (points[k].as_slice(), points[(k + 1) % points.len()].as_slice())))
            .collect();
    }
    // An MPC claim whose weights have no square root fails every sample (no check is formed).
    let roots = match &c.condition {
        Claimed::Mpc(mc) => weight_roots(mc),
        _ => None,
    };
    let mut out = SampledCheck {
        passed: true,
        samples: pairs.len(),
        failed_samples: 0,
        worst_relative_margin: f64::INFINITY,
        worst_label: String::new(),
    };
    for (h, h_next) in pairs {
        let checks: Vec<_> = at_sample(c, h, h_next, roots.as_ref()).iter().map(check).collect();
        if checks.is_empty() || checks.iter().any(|k| !k.passed) {
            out.passed = false;
            out.failed_samples += 1;
        }
        for k in checks {
            let (m, w) = (k.relative_margin, out.worst_relative_margin);
            if (m.is_nan() && !w.is_nan()) || m < w {
                out.worst_relative_margin = k.relative_margin;
                out.worst_label = if std::ptr::eq(h, h_next) {
                    format!("{} at h = {}", k.label, fmt_h(h))
                } else {
                    format!("{} at h = {}, h+ = {}", k.label, fmt_h(h), fmt_h(h_next))
                };
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_membership_vectors_are_shown_by_their_largest_weights() {
        assert_eq!(fmt_h(&[0.25, 0.75]), "[0.250, 0.750]");
        let mut corner = vec![0.0; 64];
        corner[2] = 0.5;
        corner[40] = 0.5;
        assert_eq!(fmt_h(&corner), "[h3 = 0.500, h41 = 0.500; the other rules 0]");
        let spread: Vec<f64> = (0..20).map(|i| (i + 1) as f64 / 210.0).collect();
        let label = fmt_h(&spread);
        assert!(label.starts_with("[h13 = 0.062, h14 = 0.067"), "{label}");
        assert!(label.ends_with("h20 = 0.095, and 12 more of at most 0.062]"), "{label}");
    }

    #[test]
    fn samples_cover_corners_midpoints_and_the_simplex() {
        let pts = memberships(3);
        assert_eq!(pts.len(), 3 + 3 + RANDOM_POINTS);
        assert_eq!(pts[0], [1.0, 0.0, 0.0]);
        assert_eq!(pts[3], [0.5, 0.5, 0.0]);
        for h in &pts {
            assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12 && h.iter().all(|&w| w >= 0.0));
        }
        // Many rules: the midpoints are capped, not r²/2.
        assert_eq!(memberships(128).len(), 128 + MAX_MIDPOINTS + RANDOM_POINTS);
    }
}
