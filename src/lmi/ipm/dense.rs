//! Small dense kernels on column-major `n × n` slices for the interior-point solver. At the
//! sizes of tsfc's LMI blocks (1 to a few dozen rows) the setup of general library calls
//! dominates (a faer eigenvalue call on a 21×21 block cost more than the whole Schur
//! assembly), so these are plain loops; the large Schur system is factored by faer and
//! solved here (one right-hand side at a time: with these loops, a `dot` of four partial
//! sums and M kept as a plain slice, the attitude_pdlf solve went from 20.9 to 19.4 ms,
//! criterion medians, `solve/quad/attitude_pdlf/tsfc-ipm`).

pub fn matmul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    for j in 0..n {
        for k in 0..n {
            let bkj = b[k + j * n];
            if bkj != 0.0 {
                let (col, ak) = (&mut c[j * n..(j + 1) * n], &a[k * n..(k + 1) * n]);
                for (ci, ai) in col.iter_mut().zip(ak) {
                    *ci += ai * bkj;
                }
            }
        }
    }
    c
}

/// `(a + a') / 2` in place.
pub fn symmetrize(a: &mut [f64], n: usize) {
    for j in 0..n {
        for i in 0..j {
            let v = 0.5 * (a[i + j * n] + a[j + i * n]);
            a[i + j * n] = v;
            a[j + i * n] = v;
        }
    }
}

/// `a + a'` in place.
pub fn add_transpose(a: &mut [f64], n: usize) {
    for j in 0..n {
        a[j + j * n] *= 2.0;
        for i in 0..j {
            let v = a[i + j * n] + a[j + i * n];
            a[i + j * n] = v;
            a[j + i * n] = v;
        }
    }
}

/// `Σ a_i b_i` with four partial sums: a single running sum is a dependency chain the
/// compiler may not reorder (IEEE addition is not associative), four independent ones
/// vectorize.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    for (x, y) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        for i in 0..4 {
            acc[i] += x[i] * y[i];
        }
    }
    let tail: f64 = (n - n % 4..n).map(|i| a[i] * b[i]).sum();
    (acc[0] + acc[2]) + (acc[1] + acc[3]) + tail
}

/// The lower Cholesky factor of a symmetric positive definite `m` (column-major, lower
/// triangle read; the strict upper triangle of the result is zero), or `None`: faer's
/// factorization (the one large dense kernel of an iteration), copied out for
/// [`cholesky_solve`].
pub fn cholesky(m: &[f64], n: usize) -> Option<Vec<f64>> {
    let llt = faer::MatRef::from_column_major_slice(m, n, n)
        .llt(faer::Side::Lower)
        .ok()?;
    let f = llt.L();
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        for (i, v) in l[j * n + j..(j + 1) * n].iter_mut().enumerate() {
            *v = f[(i + j, j)];
        }
    }
    Some(l)
}

/// Solves `L L' x = b` in place for a lower-triangular `L` (column-major, n × n).
pub fn cholesky_solve(l: &[f64], b: &mut [f64], n: usize) {
    for j in 0..n {
        let col = &l[j * n..(j + 1) * n];
        b[j] /= col[j];
        let bj = b[j];
        axpy(&mut b[j + 1..], -bj, &col[j + 1..]);
    }
    for j in (0..n).rev() {
        let col = &l[j * n..(j + 1) * n];
        b[j] = (b[j] - dot(&col[j + 1..], &b[j + 1..])) / col[j];
    }
}

/// `M x` for a column-major n × n matrix.
pub fn matvec(m: &[f64], x: &[f64], n: usize) -> Vec<f64> {
    let mut out = vec![0.0; n];
    for (j, &xj) in x.iter().enumerate() {
        if xj != 0.0 {
            axpy(&mut out, xj, &m[j * n..(j + 1) * n]);
        }
    }
    out
}

pub fn axpy(y: &mut [f64], alpha: f64, x: &[f64]) {
    for (a, b) in y.iter_mut().zip(x) {
        *a += alpha * b;
    }
}

pub fn identity(n: usize, s: f64) -> Vec<f64> {
    let mut a = vec![0.0; n * n];
    for i in 0..n {
        a[i + i * n] = s;
    }
    a
}

/// Inverse of the lower Cholesky factor of `a` (`a = L L'`, returns `L⁻¹`, lower
/// triangular), or `None` if `a` is not numerically positive definite.
pub fn cholesky_inverse_factor(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        let mut d = a[j + j * n];
        for k in 0..j {
            d -= l[j + k * n] * l[j + k * n];
        }
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let djj = d.sqrt();
        l[j + j * n] = djj;
        for i in j + 1..n {
            let mut s = a[i + j * n];
            for k in 0..j {
                s -= l[i + k * n] * l[j + k * n];
            }
            l[i + j * n] = s / djj;
        }
    }
    // Forward substitution column by column: L X = I.
    let mut x = vec![0.0; n * n];
    for c in 0..n {
        x[c + c * n] = 1.0 / l[c + c * n];
        for i in c + 1..n {
            let mut s = 0.0;
            for k in c..i {
                s -= l[i + k * n] * x[k + c * n];
            }
            x[i + c * n] = s / l[i + i * n];
        }
    }
    Some(x)
}

/// `a⁻¹ = L⁻ᵀ L⁻¹` from the inverse factor.
pub fn inverse_from_factor(linv: &[f64], n: usize) -> Vec<f64> {
    let mut out = vec![0.0; n * n];
    for j in 0..n {
        for i in j..n {
            // (L⁻ᵀ L⁻¹)_ij = Σ_k L⁻¹_ki L⁻¹_kj, k ≥ max(i, j) = i
            let mut s = 0.0;
            for k in i..n {
                s += linv[k + i * n] * linv[k + j * n];
            }
            out[i + j * n] = s;
            out[j + i * n] = s;
        }
    }
    out
}

/// Eigenvalues of the step matrix at or above this never limit a step: the solver's
/// step-length factor is at least 0.9 and steps are capped at 1, so `α_max ≥ 1/0.9` acts
/// like `α_max = ∞` and needs no bisection.
const NEVER_LIMITS: f64 = -0.9;

/// Largest α with `A + α D ⪰ 0`, for `A ≻ 0` (also given by its inverse Cholesky factor):
/// `−1/λmin(L⁻¹ D L⁻ᵀ)` when that is below `1/0.9`, infinite otherwise (see
/// [`NEVER_LIMITS`]). Most blocks do not limit a step; a Cholesky factorization of
/// `A − D / NEVER_LIMITS` (n³/6 multiply-adds) shows that before the congruence and
/// tridiagonalization (about 2n³) are paid for.
pub fn max_step(a: &[f64], linv: &[f64], d: &[f64], n: usize) -> f64 {
    if positive_definite_along(a, d, -1.0 / NEVER_LIMITS, n) {
        return f64::INFINITY;
    }
    match smallest_eigenvalue_below(congruence_lower(linv, d, n), n, NEVER_LIMITS, 1e-9) {
        Some(lmin) => -1.0 / lmin,
        None => f64::INFINITY,
    }
}

/// Whether `A + t D` is numerically positive definite (its Cholesky factorization
/// succeeds); the factor is kept by rows so that every inner product is contiguous.
fn positive_definite_along(a: &[f64], d: &[f64], t: f64, n: usize) -> bool {
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        let (done, rest) = l.split_at_mut(j * n + n);
        let lj = &done[j * n..j * n + j];
        let pivot = a[j + j * n] + t * d[j + j * n] - dot(lj, lj);
        if pivot.is_nan() || pivot <= 0.0 {
            return false;
        }
        // (the diagonal is never read again: later rows use only their entries below it)
        let ljj = pivot.sqrt();
        for i in j + 1..n {
            let li = &mut rest[(i - j - 1) * n..(i - j) * n];
            li[j] = (a[i + j * n] + t * d[i + j * n] - dot(&li[..j], lj)) / ljj;
        }
    }
    true
}

/// `L D L'` for lower-triangular `L` and symmetric `D`; only the lower triangle of the
/// result is formed (what [`min_eigenvalue`] reads).
fn congruence_lower(l: &[f64], d: &[f64], n: usize) -> Vec<f64> {
    // H = L D: column j of H is Σ_k D[k, j] L[:, k], and L[:, k] is zero above row k.
    let mut h = vec![0.0; n * n];
    for j in 0..n {
        for k in 0..n {
            let dkj = d[k + j * n];
            if dkj != 0.0 {
                let (col, lk) = (&mut h[j * n..(j + 1) * n], &l[k * n..(k + 1) * n]);
                for i in k..n {
                    col[i] += lk[i] * dkj;
                }
            }
        }
    }
    // G = H L': column j of G is Σ_{k ≤ j} L[j, k] H[:, k]; rows i ≥ j only.
    let mut g = vec![0.0; n * n];
    for j in 0..n {
        for k in 0..=j {
            let ljk = l[j + k * n];
            if ljk != 0.0 {
                let (col, hk) = (&mut g[j * n..(j + 1) * n], &h[k * n..(k + 1) * n]);
                for i in j..n {
                    col[i] += hk[i] * ljk;
                }
            }
        }
    }
    g
}

/// Smallest eigenvalue of a symmetric matrix given by its lower triangle (relative
/// accuracy ~1e-12).
#[cfg(test)]
pub fn min_eigenvalue(a: Vec<f64>, n: usize) -> f64 {
    smallest_eigenvalue_below(a, n, f64::INFINITY, 1e-12).unwrap_or(f64::INFINITY)
}

/// The smallest eigenvalue of a symmetric matrix (lower triangle read) if it is below
/// `cap`, to relative accuracy `rtol`: Householder tridiagonalization, then bisection on
/// the Sturm count.
fn smallest_eigenvalue_below(mut a: Vec<f64>, n: usize, cap: f64, rtol: f64) -> Option<f64> {
    if n == 1 {
        return (a[0] < cap).then_some(a[0]);
    }
    let mut d = vec![0.0; n];
    let mut e = vec![0.0; n - 1];
    let mut v = vec![0.0; n];
    let mut p = vec![0.0; n];
    for k in 0..n - 2 {
        let norm = (k + 1..n).map(|i| a[i + k * n] * a[i + k * n]).sum::<f64>().sqrt();
        d[k] = a[k + k * n];
        if norm == 0.0 {
            e[k] = 0.0;
            continue;
        }
        let x0 = a[k + 1 + k * n];
        let alpha = if x0 > 0.0 { -norm } else { norm };
        e[k] = alpha;
        // v = (x − α e1) / ‖x − α e1‖ on rows k+1..n
        for i in k + 1..n {
            v[i] = a[i + k * n];
        }
        v[k + 1] -= alpha;
        let vn = (k + 1..n).map(|i| v[i] * v[i]).sum::<f64>().sqrt();
        for vi in &mut v[k + 1..n] {
            *vi /= vn;
        }
        // A ← H A H with H = I − 2 v v':  A − 2 v w' − 2 w v', w = p − (v'p) v, p = A v
        // (A's lower triangle is the stored half).
        for pi in &mut p[k + 1..n] {
            *pi = 0.0;
        }
        for j in k + 1..n {
            let vj = v[j];
            let mut acc = a[j + j * n] * vj;
            for i in j + 1..n {
                let aij = a[i + j * n];
                p[i] += aij * vj;
                acc += aij * v[i];
            }
            p[j] += acc;
        }
        let vp: f64 = (k + 1..n).map(|i| v[i] * p[i]).sum();
        for i in k + 1..n {
            p[i] -= vp * v[i];
        }
        for j in k + 1..n {
            for i in j..n {
                a[i + j * n] -= 2.0 * (v[i] * p[j] + p[i] * v[j]);
            }
        }
    }
    d[n - 2] = a[n - 2 + (n - 2) * n];
    d[n - 1] = a[n - 1 + (n - 1) * n];
    e[n - 2] = a[n - 1 + (n - 2) * n];
    // Gershgorin lower bound, then bisection for the smallest eigenvalue.
    let mut lo = f64::INFINITY;
    let mut top = f64::NEG_INFINITY;
    for i in 0..n {
        let r = if i > 0 { e[i - 1].abs() } else { 0.0 } + if i + 1 < n { e[i].abs() } else { 0.0 };
        lo = lo.min(d[i] - r);
        top = top.max(d[i] + r);
    }
    let scale = lo.abs().max(top.abs()).max(f64::MIN_POSITIVE);
    let any_below = |x: f64| -> bool {
        let mut q = d[0] - x;
        if q < 0.0 {
            return true;
        }
        for i in 1..n {
            let qq = if q == 0.0 { f64::EPSILON * scale } else { q };
            q = d[i] - x - e[i - 1] * e[i - 1] / qq;
            if q < 0.0 {
                return true;
            }
        }
        false
    };
    let mut hi = cap.min(top);
    if hi < top && !any_below(hi) {
        return None;
    }
    // Invariant: no eigenvalue below lo, at least one at or below hi.
    for _ in 0..200 {
        if hi - lo <= rtol * lo.abs().max(hi.abs()).max(1e-300) {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if any_below(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn random_sym(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut a: Vec<f64> = (0..n * n).map(|_| next()).collect();
        symmetrize(&mut a, n);
        a
    }

    #[test]
    fn min_eigenvalue_matches_faer() {
        for (n, seed) in [(1, 1), (2, 2), (3, 3), (7, 4), (21, 5), (40, 6)] {
            let a = random_sym(n, seed);
            let m = Mat::from_fn(n, n, |i, j| a[i + j * n]);
            let want = crate::linalg::sym_eigenvalues(m.as_ref()).unwrap()[0];
            let got = min_eigenvalue(a, n);
            assert!((got - want).abs() < 1e-11, "n = {n}: {got} vs {want}");
        }
        // repeated and zero eigenvalues, an already diagonal matrix
        let d = vec![2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, -3.0];
        assert!((min_eigenvalue(d, 3) + 3.0).abs() < 1e-11);
        assert!((min_eigenvalue(identity(5, 1.0), 5) - 1.0).abs() < 1e-11);
    }

    #[test]
    fn factor_inverse_and_step() {
        let n = 6;
        let b = random_sym(n, 9);
        let a: Vec<f64> = {
            let mut a = matmul(&b, &b, n);
            axpy(&mut a, 1.0, &identity(n, 0.5));
            a
        };
        let linv = cholesky_inverse_factor(&a, n).unwrap();
        let inv = inverse_from_factor(&linv, n);
        let prod = matmul(&a, &inv, n);
        for i in 0..n {
            for j in 0..n {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((prod[i + j * n] - want).abs() < 1e-12);
            }
        }
        assert!(cholesky_inverse_factor(&identity(3, -1.0), 3).is_none());
        // L L' = A, and the solve inverts it
        let l = cholesky(&a, n).unwrap();
        let lt: Vec<f64> = (0..n * n).map(|i| l[i / n + (i % n) * n]).collect();
        let llt = matmul(&l, &lt, n);
        assert!(llt.iter().zip(&a).all(|(x, y)| (x - y).abs() < 1e-12));
        let mut x: Vec<f64> = (0..n).map(|i| i as f64 - 2.0).collect();
        let b = matvec(&a, &x, n);
        let want = x.clone();
        x.copy_from_slice(&b);
        cholesky_solve(&l, &mut x, n);
        assert!(x.iter().zip(&want).all(|(u, v)| (u - v).abs() < 1e-10), "{x:?}");
        assert!(cholesky(&identity(3, -1.0), 3).is_none());
        // The step to the boundary leaves A + α D singular.
        let d = random_sym(n, 10);
        let alpha = max_step(&a, &linv, &d, n);
        assert!(alpha.is_finite());
        let mut at = a.clone();
        axpy(&mut at, alpha, &d);
        assert!(min_eigenvalue(at, n).abs() < 1e-9);
        assert_eq!(max_step(&a, &linv, &identity(n, 1.0), n), f64::INFINITY);
        // A step the Cholesky pre-test lets through is one the eigenvalue would not limit
        // (α ≥ 1/0.9), and one it stops is decided by the eigenvalue.
        for (scale, seed) in [(0.01, 11), (0.3, 12), (1.0, 13), (5.0, 14)] {
            let mut dd = random_sym(n, seed);
            dd.iter_mut().for_each(|v| *v *= scale);
            let lmin = min_eigenvalue(congruence_lower(&linv, &dd, n), n);
            let want = if lmin >= NEVER_LIMITS {
                f64::INFINITY
            } else {
                -1.0 / lmin
            };
            let got = max_step(&a, &linv, &dd, n);
            assert!(got == want || (got - want).abs() < 1e-8 * want, "{got} vs {want}");
        }
    }
}
