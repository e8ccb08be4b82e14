//! Small dense kernels on column-major `n × n` slices for the interior-point solver. At the
//! sizes of tsfc's LMI blocks (1 to a few dozen rows) the setup of general library
//! decompositions dominates (faer's tridiagonalization of a 21×21 block takes 31 µs, the
//! loop here 4.4 µs; a faer eigenvalue call cost more than the whole Schur assembly), so the
//! factorizations and the step length are plain loops. faer's matrix products are fast at
//! these sizes and are used (products, congruences), and so is its Cholesky factorization of
//! the large Schur system, which is solved here (one right-hand side at a time: with these
//! loops, a `dot` of four partial sums and M kept as a plain slice, the attitude_pdlf solve
//! went from 20.9 to 19.4 ms, criterion medians, `solve/quad/attitude_pdlf/tsfc-ipm`).

/// `A B` for column-major n × n slices: faer's kernel, which at n = 21 is three times as fast as
/// a loop of column updates (1.2 µs against 3.4 µs, this machine).
pub fn matmul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    faer::linalg::matmul::matmul(
        faer::MatMut::from_column_major_slice_mut(&mut c, n, n),
        faer::Accum::Replace,
        faer::MatRef::from_column_major_slice(a, n, n),
        faer::MatRef::from_column_major_slice(b, n, n),
        1.0,
        faer::Par::Seq,
    );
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

/// The Schur matrix M and its Cholesky factor: M's upper triangle packed by columns (for
/// products with M and for a retry with a shift), the factor in an n² buffer. Why: the
/// earlier copy of M, a copy for the factor and two more for a shifted retry took 5 MB each
/// at the 790 variables of a 64-rule model, past the memory target of issue 16; now 1.5 n²
/// values in all. The factorization is faer's, in place (at n = 97 it takes 39 µs, faer's
/// allocating `llt` 44 µs, this machine); it reads the lower triangle and uses the upper one
/// as workspace.
pub struct SchurFactor {
    l: Vec<f64>,
    packed: Vec<f64>,
    n: usize,
    /// The factor is of `M + shift I` with a nonzero shift.
    shifted: bool,
}

/// Order of M from which its factorization uses the threads of the rayon pool.
const PARALLEL_FACTOR_FROM: usize = 256;

/// Where column j of a packed upper triangle starts.
fn packed_start(j: usize) -> usize {
    j * (j + 1) / 2
}

impl SchurFactor {
    /// M given by the upper triangle and diagonal of `m` (column-major n × n); the buffer
    /// becomes the factor's.
    pub fn new(m: Vec<f64>, n: usize) -> Self {
        let mut packed = Vec::with_capacity(packed_start(n));
        for j in 0..n {
            packed.extend_from_slice(&m[j * n..j * n + j + 1]);
        }
        SchurFactor {
            l: m,
            packed,
            n,
            shifted: false,
        }
    }

    /// Whether the factor is of M plus a nonzero shift.
    pub fn shifted(&self) -> bool {
        self.shifted
    }

    /// The round-off of M's products at `x`, `8 n ε max M_ii ‖x‖`: a residual below it
    /// cannot be refined (see [`SchurFactor::solve_refined`]).
    pub fn round_off_floor(&self, x: &[f64]) -> f64 {
        8.0 * f64::EPSILON * (self.n as f64) * self.top() * dot(x, x).sqrt()
    }

    /// The largest diagonal entry of M.
    pub fn top(&self) -> f64 {
        (0..self.n)
            .map(|j| self.packed[packed_start(j) + j])
            .fold(0.0, f64::max)
    }

    /// Factors `M + shift I`; `false` when that is not numerically positive definite (it
    /// can be factored again with another shift).
    pub fn factor(&mut self, shift: f64) -> bool {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::linalg::cholesky::llt::factor;
        let n = self.n;
        // the lower triangle of column j is row j of the upper, M_ij = packed(col i, row j),
        // copied in tiles so that the strided side stays in cache
        const TILE: usize = 32;
        for jt in (0..n).step_by(TILE) {
            for it in (jt..n).step_by(TILE) {
                for i in it..(it + TILE).min(n) {
                    let col = &self.packed[packed_start(i)..packed_start(i + 1)];
                    for (j, &v) in col.iter().enumerate().take(jt + TILE).skip(jt) {
                        self.l[i + j * n] = v;
                    }
                }
            }
        }
        for j in 0..n {
            self.l[j + j * n] += shift;
        }
        self.shifted = shift != 0.0;
        // faer splits the updates of a large factor over the pool by blocks of the output,
        // so each entry is computed as on one thread (the test
        // `a_large_factor_is_the_same_on_two_threads` checks the bits)
        let par = if n >= PARALLEL_FACTOR_FROM && rayon::current_num_threads() > 1 {
            faer::Par::rayon(0)
        } else {
            faer::Par::Seq
        };
        let mut scratch = MemBuffer::new(factor::cholesky_in_place_scratch::<f64>(n, par, Default::default()));
        factor::cholesky_in_place(
            faer::MatMut::from_column_major_slice_mut(&mut self.l, n, n),
            Default::default(),
            par,
            MemStack::new(&mut scratch),
            Default::default(),
        )
        .is_ok()
    }

    /// Solves `(M + shift I) x = b` in place with the factor.
    pub fn solve(&self, b: &mut [f64]) {
        cholesky_solve(&self.l, b, self.n);
    }

    /// `x` with `M x ≈ b`, refined against M itself. With an unshifted factor at most two
    /// steps of iterative refinement reach round-off (none when the first residual is
    /// there). A shifted factor (M numerically indefinite) is off by the shift in M's
    /// smallest eigenvalues, where refinement converges at `shift / (λ + shift)` per step:
    /// on `minimal_discrete`'s PDLF design two steps left `|M x − b|` at 2e-6 |b|, which went
    /// straight into the dual residual (1e-6 where 1e-8 is asked for). There, when `enough`
    /// is given, the factor preconditions conjugate gradients instead, until the residual is
    /// below `enough` or M's round-off (at most 30 steps). It keeps the best iterate, since a
    /// numerically indefinite M can make the method stall or break down.
    pub fn solve_refined(&self, b: &[f64], enough: Option<f64>) -> Vec<f64> {
        let mut x = b.to_vec();
        self.solve(&mut x);
        let residual = |x: &[f64]| -> Vec<f64> {
            let mut r = self.apply(x);
            r.iter_mut().zip(b).for_each(|(r, b)| *r = b - *r);
            r
        };
        let Some(enough) = enough.filter(|_| self.shifted) else {
            // A residual already at the round-off of M's products cannot be refined: stop.
            // Measured: 519 iterations over the 34 shipped designs against 524 (none took
            // more), the online attitude step 10–15 % faster, but 39 against 37 on the 64-rule
            // model; other constants than 8 change counts chaotically (docs/benchmarks.md).
            for _ in 0..2 {
                let mut r = residual(&x);
                if dot(&r, &r).sqrt() <= self.round_off_floor(&x) {
                    break;
                }
                self.solve(&mut r);
                axpy(&mut x, 1.0, &r);
            }
            return x;
        };
        self.conjugate_gradients(b, x, residual, enough)
    }

    /// Preconditioned conjugate gradients from `x` (see [`SchurFactor::solve_refined`]).
    fn conjugate_gradients(
        &self,
        b: &[f64],
        mut x: Vec<f64>,
        residual: impl Fn(&[f64]) -> Vec<f64>,
        enough: f64,
    ) -> Vec<f64> {
        const MAX_STEPS: usize = 30;
        let mut r = residual(&x);
        let mut best = (dot(&r, &r), x.clone());
        // below this |r|² the residual is round-off of M's products
        let floor = (1e-15 * (self.top() * dot(&x, &x).sqrt() + dot(b, b).sqrt()))
            .max(enough)
            .powi(2);
        let mut pr = r.clone();
        self.solve(&mut pr);
        let mut p = pr.clone();
        let mut rz = dot(&r, &pr);
        for _ in 0..MAX_STEPS {
            if best.0 <= floor || rz.is_nan() || rz <= 0.0 {
                break;
            }
            let q = self.apply(&p);
            let pq = dot(&p, &q);
            if pq.is_nan() || pq <= 0.0 {
                break;
            }
            let a = rz / pq;
            axpy(&mut x, a, &p);
            axpy(&mut r, -a, &q);
            let rr = dot(&r, &r);
            if rr < best.0 {
                best = (rr, x.clone());
            } else if rr > 100.0 * best.0 {
                break;
            }
            pr.copy_from_slice(&r);
            self.solve(&mut pr);
            let rz_next = dot(&r, &pr);
            let beta = rz_next / rz;
            rz = rz_next;
            p.iter_mut().zip(&pr).for_each(|(p, z)| *p = z + beta * *p);
        }
        best.1
    }

    /// `M x` (without the shift), with every entry summed in the order of a column-by-column
    /// product of the full M (`out_i = Σ_j M_ij x_j`, j ascending): the refined steps are
    /// bit-identical to those from a full copy of M. Why in groups of [`APPLY_CHAINS`]
    /// columns: a column's terms above the diagonal (`Σ_{k<j} M_kj x_k`) are one chain of
    /// dependent additions, so the group's chains run side by side (each still in ascending
    /// k), and each entry above the group is read once for its column's sum and for
    /// `out_k`. At the 790 variables of the 64-rule model a product took 0.16 ms against
    /// 0.37 ms one column at a time (this machine), and a step of conjugate gradients
    /// (a product and a solve) about 0.45 ms against 0.8 ms.
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut out = vec![0.0; n];
        let grouped = n - n % APPLY_CHAINS;
        for j0 in (0..grouped).step_by(APPLY_CHAINS) {
            let cols: [&[f64]; APPLY_CHAINS] = std::array::from_fn(|l| &self.packed[packed_start(j0 + l)..]);
            let xs: [f64; APPLY_CHAINS] = std::array::from_fn(|l| x[j0 + l]);
            let mut above = [0.0; APPLY_CHAINS];
            // out_k takes the group's columns in ascending j, as the full product does
            for (k, (&xk, o)) in x[..j0].iter().zip(&mut out[..j0]).enumerate() {
                for l in 0..APPLY_CHAINS {
                    let m = cols[l][k];
                    above[l] += xk * m;
                    *o += xs[l] * m;
                }
            }
            // the group's own rows, column by column
            for l in 0..APPLY_CHAINS {
                let j = j0 + l;
                let sum = (j0..j).fold(above[l], |s, k| s + x[k] * cols[l][k]);
                out[j] = sum + xs[l] * cols[l][j];
                axpy(&mut out[j0..j], xs[l], &cols[l][j0..j]);
            }
        }
        for j in grouped..n {
            let (upper, diag) = self.packed[packed_start(j)..packed_start(j + 1)].split_at(j);
            let above = x[..j].iter().zip(upper).fold(0.0, |s, (xk, m)| s + xk * m);
            out[j] = above + x[j] * diag[0];
            axpy(&mut out[..j], x[j], upper);
        }
        out
    }
}

/// Columns whose sums [`SchurFactor::apply`] forms side by side (a floating-point addition
/// takes about four cycles before the next one in its chain can start).
const APPLY_CHAINS: usize = 4;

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
#[cfg(test)]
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
    // L by rows, then L⁻¹ by rows: every loop below runs along contiguous entries.
    let mut l = vec![0.0; n * n];
    if !cholesky_by_rows(|k| a[k], n, &mut l) {
        return None;
    }
    // L X = I by rows of X: row k is (e_k − Σ_{j<k} L_kj X_j) / L_kk, a sum of rows. Solved
    // by columns, a chain of dependent divisions down strided rows, the whole factor took
    // 2.3 µs at n = 18 against 1.9 µs now (this machine).
    let mut xr = vec![0.0; n * n];
    for k in 0..n {
        let (above, row) = xr.split_at_mut(k * n);
        let row = &mut row[..k + 1];
        row[k] = 1.0;
        for (j, &lkj) in l[k * n..k * n + k].iter().enumerate() {
            axpy(&mut row[..j + 1], -lkj, &above[j * n..j * n + j + 1]);
        }
        let r = 1.0 / l[k * n + k];
        row.iter_mut().for_each(|v| *v *= r);
    }
    // X by rows is X' by columns: transpose into the column-major factor.
    let mut x = vec![0.0; n * n];
    for k in 0..n {
        for j in 0..=k {
            x[k + j * n] = xr[k * n + j];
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
            let s = dot(&linv[i + i * n..(i + 1) * n], &linv[i + j * n..(j + 1) * n]);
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

/// Relative accuracy of a step length (its smallest eigenvalue, read on the short side).
/// Measured over the 34 shipped designs (`--solver ipm`): 1e-6 saves about three Sturm passes
/// per step but took attitude_fastest from 22 to 40 iterations (536 in all against 516).
const STEP_RTOL: f64 = 1e-9;

/// Room above a step length already found before a block is tested against it (see
/// [`max_step`]): a block whose `A + α D` is positive definite at `(1 + SKIP_MARGIN) α` would
/// not have given a shorter step. The margin keeps the answer the same as computing every
/// block's step except where the two tests disagree by more than it (5 times in the 2,298
/// online solves' iterations of the quad's hybrid run: the congruence loses accuracy on
/// ill-conditioned blocks).
const SKIP_MARGIN: f64 = 1e-6;

/// Largest α with `A + α D ⪰ 0`, for `A ≻ 0` (also given by its inverse Cholesky factor),
/// when it is below `shortest` and below `1/0.9`: `−1/λmin(L⁻¹ D L⁻ᵀ)`; infinite otherwise
/// (see [`NEVER_LIMITS`]). `shortest` is the step the other blocks allow so far (infinite
/// for the first): a step is the minimum over the blocks, and most blocks do not limit it.
/// A Cholesky factorization of `A + t D` at the smaller of the two (n³/6 multiply-adds)
/// shows that before the congruence and tridiagonalization (about 2n³) are paid for.
pub fn max_step(a: &[f64], linv: &[f64], d: &[f64], n: usize, work: &mut Vec<f64>, shortest: f64) -> f64 {
    // one buffer for every temporary (a step computes up to twenty per iteration)
    work.resize(3 * n * n + 5 * n, 0.0);
    let (factor, rest) = work.split_at_mut(n * n);
    let test_at = (shortest * (1.0 + SKIP_MARGIN)).min(-1.0 / NEVER_LIMITS);
    if positive_definite_along(a, d, test_at, n, factor) {
        return f64::INFINITY;
    }
    let (h, rest) = rest.split_at_mut(n * n);
    let (g, vectors) = rest.split_at_mut(n * n);
    congruence(linv, d, n, h, g);
    match smallest_eigenvalue_below(g, n, NEVER_LIMITS, STEP_RTOL, vectors) {
        Some(lmin) => -1.0 / lmin,
        None => f64::INFINITY,
    }
}

/// Whether `A + t D` is numerically positive definite (its Cholesky factorization
/// succeeds); `l` is n² scratch.
fn positive_definite_along(a: &[f64], d: &[f64], t: f64, n: usize, l: &mut [f64]) -> bool {
    cholesky_by_rows(|k| a[k] + t * d[k], n, l)
}

/// The Cholesky factor of the n × n matrix with column-major entries `entry(k)`, by rows in
/// `l` (n², every entry read is written first) so that every inner product is contiguous;
/// false when a pivot is not positive (or NaN).
#[inline(always)]
fn cholesky_by_rows(entry: impl Fn(usize) -> f64, n: usize, l: &mut [f64]) -> bool {
    for j in 0..n {
        let (done, rest) = l.split_at_mut(j * n + n);
        let (lj, diag) = done[j * n..].split_at_mut(j);
        let pivot = entry(j + j * n) - dot(lj, lj);
        if pivot.is_nan() || pivot <= 0.0 {
            return false;
        }
        let ljj = pivot.sqrt();
        diag[0] = ljj;
        for i in j + 1..n {
            let li = &mut rest[(i - j - 1) * n..(i - j) * n];
            li[j] = (entry(i + j * n) - dot(&li[..j], lj)) / ljj;
        }
    }
    true
}

/// `L D L'` for lower-triangular `L` (zeros above its diagonal) and symmetric `D`: two
/// plain products. Why not faer's triangular products: at n = 18 they took 3.0 µs against
/// 1.7 µs for the plain ones, which do twice the multiply-adds (this machine).
/// `h` and `g` are n² buffers; `g` receives the result.
fn congruence(l: &[f64], d: &[f64], n: usize, h: &mut [f64], g: &mut [f64]) {
    use faer::linalg::matmul::matmul;
    let lm = faer::MatRef::from_column_major_slice(l, n, n);
    matmul(
        faer::MatMut::from_column_major_slice_mut(h, n, n),
        faer::Accum::Replace,
        lm,
        faer::MatRef::from_column_major_slice(d, n, n),
        1.0,
        faer::Par::Seq,
    );
    matmul(
        faer::MatMut::from_column_major_slice_mut(g, n, n),
        faer::Accum::Replace,
        faer::MatRef::from_column_major_slice(h, n, n),
        lm.transpose(),
        1.0,
        faer::Par::Seq,
    );
    // exactly symmetric, as the tridiagonalization assumes
    for j in 0..n {
        for i in j + 1..n {
            g[j + i * n] = g[i + j * n];
        }
    }
}

/// A reproducible stream of uniform numbers in [−0.5, 0.5) for the solver's tests (a
/// 64-bit LCG).
#[cfg(test)]
pub fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

/// Smallest eigenvalue of a symmetric matrix (relative accuracy ~1e-12).
#[cfg(test)]
pub fn min_eigenvalue(mut a: Vec<f64>, n: usize) -> f64 {
    let mut vectors = vec![0.0; 5 * n];
    smallest_eigenvalue_below(&mut a, n, f64::INFINITY, 1e-12, &mut vectors).unwrap_or(f64::INFINITY)
}

/// The smallest eigenvalue of a symmetric matrix (both triangles stored) if it is below
/// `cap`: a lower bound within relative accuracy `rtol` (so that a step length read from it
/// errs on the short side). Householder tridiagonalization, then multisection on Sturm
/// counts.
/// `a` is overwritten; `vectors` is scratch of 5n (every entry read is written first).
fn smallest_eigenvalue_below(a: &mut [f64], n: usize, cap: f64, rtol: f64, vectors: &mut [f64]) -> Option<f64> {
    if n == 1 {
        return (a[0] < cap).then_some(a[0]);
    }
    let (d, rest) = vectors.split_at_mut(n);
    let (e, rest) = rest.split_at_mut(n);
    let (v, rest) = rest.split_at_mut(n);
    let (p, e2) = rest.split_at_mut(n);
    let e = &mut e[..n - 1];
    for k in 0..n - 2 {
        let x = &a[k * n + k + 1..(k + 1) * n];
        let norm = dot(x, x).sqrt();
        d[k] = a[k + k * n];
        if norm == 0.0 {
            e[k] = 0.0;
            continue;
        }
        let alpha = if x[0] > 0.0 { -norm } else { norm };
        e[k] = alpha;
        // v = (x − α e1) / ‖x − α e1‖ on rows k+1..n
        let vk = &mut v[k + 1..];
        vk.copy_from_slice(x);
        vk[0] -= alpha;
        let vn = dot(vk, vk).sqrt();
        let r = 1.0 / vn;
        vk.iter_mut().for_each(|vi| *vi *= r);
        // A ← H A H with H = I − 2 v v':  A − 2 v w' − 2 w v', w = p − (v'p) v, p = A v,
        // on both triangles, several columns to a loop: at n = 18 most loops are a few
        // entries long and their start-up costs more than their multiply-adds (this and the
        // bisection took 4.5 µs one column to a loop, 3.9 µs now).
        let pk = &mut p[k + 1..];
        trailing_product(a, n, k + 1, vk, pk);
        let vp = dot(vk, pk);
        axpy(pk, -vp, vk);
        trailing_update(a, n, k + 1, vk, pk);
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
    e2[..n - 1].iter_mut().zip(e.iter()).for_each(|(s, v)| *s = v * v);
    let sturm = SturmCounts {
        d,
        e2: &e2[..n - 1],
        guard: f64::EPSILON * scale,
    };
    let mut hi = cap.min(top);
    if hi < top && !sturm.any_below([hi; SECTIONS])[0] {
        return None;
    }
    // Invariant: no eigenvalue below lo, at least one at or below hi.
    for _ in 0..200 {
        if hi - lo <= rtol * lo.abs().max(hi.abs()).max(1e-300) {
            break;
        }
        let w = (hi - lo) / (SECTIONS + 1) as f64;
        let shifts: [f64; SECTIONS] = std::array::from_fn(|l| lo + w * (l + 1) as f64);
        let below = sturm.any_below(shifts);
        match below.iter().position(|&b| b) {
            Some(0) => hi = shifts[0],
            Some(l) => (lo, hi) = (shifts[l - 1], shifts[l]),
            None => lo = shifts[SECTIONS - 1],
        }
    }
    Some(lo)
}

/// `p = A[s.., s..] v` for the trailing block of the column-major n × n matrix `a` from
/// row and column `s`, four columns to a pass.
fn trailing_product(a: &[f64], n: usize, s: usize, v: &[f64], p: &mut [f64]) {
    let col = |j: usize| &a[(s + j) * n + s..(s + j + 1) * n];
    p.iter_mut().for_each(|x| *x = 0.0);
    let m = n - s;
    let mut j = 0;
    while j + 4 <= m {
        let (c0, c1, c2, c3) = (col(j), col(j + 1), col(j + 2), col(j + 3));
        let (v0, v1, v2, v3) = (v[j], v[j + 1], v[j + 2], v[j + 3]);
        for (i, x) in p.iter_mut().enumerate() {
            *x += c0[i] * v0 + c1[i] * v1 + c2[i] * v2 + c3[i] * v3;
        }
        j += 4;
    }
    for (j, &vj) in v.iter().enumerate().take(m).skip(j) {
        axpy(p, vj, col(j));
    }
}

/// `A[s.., s..] −= 2 (v w' + w v')` on the trailing block of the column-major n × n matrix
/// `a` from row and column `s`, two columns to a pass.
fn trailing_update(a: &mut [f64], n: usize, s: usize, v: &[f64], w: &[f64]) {
    let m = n - s;
    let mut j = 0;
    while j + 2 <= m {
        let (lo, hi) = a[(s + j) * n..(s + j + 2) * n].split_at_mut(n);
        let (c0, c1) = (&mut lo[s..], &mut hi[s..]);
        let (v0, w0, v1, w1) = (2.0 * v[j], 2.0 * w[j], 2.0 * v[j + 1], 2.0 * w[j + 1]);
        for (i, (x0, x1)) in c0.iter_mut().zip(c1.iter_mut()).enumerate() {
            *x0 -= v[i] * w0 + w[i] * v0;
            *x1 -= v[i] * w1 + w[i] * v1;
        }
        j += 2;
    }
    if j < m {
        let (vj, wj) = (2.0 * v[j], 2.0 * w[j]);
        let c = &mut a[(s + j) * n + s..(s + j + 1) * n];
        for (i, x) in c.iter_mut().enumerate() {
            *x -= v[i] * wj + w[i] * vj;
        }
    }
}

/// Shifts tried at once in the search for the smallest eigenvalue. Why: one Sturm count is a
/// chain of n dependent divisions, so its time is the division's latency; independent
/// counts at several shifts overlap in the pipeline and cut the interval by `SECTIONS + 1`
/// per pass instead of 2.
const SECTIONS: usize = 8;

/// Sturm counts of a symmetric tridiagonal matrix (diagonal `d`, squared off-diagonal
/// `e2`): whether it has an eigenvalue below each shift (the LDL' pivots `q_i` of
/// `T − xI`; a zero pivot is replaced by `guard`, as in LAPACK's dstebz).
struct SturmCounts<'a> {
    d: &'a [f64],
    e2: &'a [f64],
    guard: f64,
}

impl SturmCounts<'_> {
    fn any_below(&self, x: [f64; SECTIONS]) -> [bool; SECTIONS] {
        let mut q: [f64; SECTIONS] = std::array::from_fn(|l| self.d[0] - x[l]);
        let mut neg = q.map(|v| v < 0.0);
        for (di, e2) in self.d[1..].iter().zip(self.e2) {
            for l in 0..SECTIONS {
                let qq = if q[l] == 0.0 { self.guard } else { q[l] };
                q[l] = di - x[l] - e2 / qq;
                neg[l] |= q[l] < 0.0;
            }
        }
        neg
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn random_sym(n: usize, seed: u64) -> Vec<f64> {
        let mut next = lcg(seed);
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

    /// A factor large enough for the pool's threads has the bits of a one-thread factor.
    #[test]
    fn a_large_factor_is_the_same_on_two_threads() {
        let n = PARALLEL_FACTOR_FROM + 57;
        let b = random_sym(n, 11);
        let mut a = matmul(&b, &b, n);
        axpy(&mut a, 1.0, &identity(n, 0.5));
        let factor = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut sf = SchurFactor::new(a.clone(), n);
            assert!(pool.install(|| sf.factor(0.0)));
            sf.l.iter().map(|v| v.to_bits()).collect::<Vec<u64>>()
        };
        assert_eq!(factor(1), factor(2));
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
        // M from its upper triangle alone: L L' = M, the solve inverts M, the product is M's
        let upper: Vec<f64> = (0..n * n)
            .map(|i| if i % n <= i / n { a[i] } else { f64::NAN })
            .collect();
        let mut sf = SchurFactor::new(upper, n);
        assert!(sf.factor(0.0));
        let l: Vec<f64> = (0..n * n).map(|i| if i % n >= i / n { sf.l[i] } else { 0.0 }).collect();
        let lt: Vec<f64> = (0..n * n).map(|i| l[i / n + (i % n) * n]).collect();
        let llt = matmul(&l, &lt, n);
        assert!(llt.iter().zip(&a).all(|(x, y)| (x - y).abs() < 1e-12));
        let mut x: Vec<f64> = (0..n).map(|i| i as f64 - 2.0).collect();
        let b = matvec(&a, &x, n);
        assert_eq!(sf.apply(&x), b, "bit-identical to the full product");
        let want = x.clone();
        x.copy_from_slice(&b);
        sf.solve(&mut x);
        assert!(x.iter().zip(&want).all(|(u, v)| (u - v).abs() < 1e-10), "{x:?}");
        // an indefinite M fails, and factors once shifted past its smallest eigenvalue
        let mut neg = SchurFactor::new(identity(3, -1.0), 3);
        assert!(!neg.factor(0.0));
        assert!(neg.factor(1.5));
        // The step is the one to the boundary, read on the short side within STEP_RTOL:
        // A + α D stays positive definite, A + α (1 + 2 STEP_RTOL) D does not.
        let d = random_sym(n, 10);
        let alpha = max_step(&a, &linv, &d, n, &mut Vec::new(), f64::INFINITY);
        assert!(alpha.is_finite());
        let along = |t: f64| {
            let mut at = a.clone();
            axpy(&mut at, t, &d);
            min_eigenvalue(at, n)
        };
        assert!(along(alpha) > 0.0 && along(alpha * (1.0 + 2.0 * STEP_RTOL)) < 0.0);
        assert_eq!(
            max_step(&a, &linv, &identity(n, 1.0), n, &mut Vec::new(), f64::INFINITY),
            f64::INFINITY
        );
        // A step the Cholesky pre-test lets through is one the eigenvalue would not limit
        // (α ≥ 1/0.9), and one it stops is decided by the eigenvalue.
        let mut limited = 0;
        for (scale, seed) in [(0.01, 11), (0.3, 12), (1.0, 13), (5.0, 14)] {
            let mut dd = random_sym(n, seed);
            dd.iter_mut().for_each(|v| *v *= scale);
            let (mut h, mut g) = (vec![0.0; n * n], vec![0.0; n * n]);
            congruence(&linv, &dd, n, &mut h, &mut g);
            let lmin = min_eigenvalue(g, n);
            let want = if lmin >= NEVER_LIMITS {
                f64::INFINITY
            } else {
                -1.0 / lmin
            };
            let got = max_step(&a, &linv, &dd, n, &mut Vec::new(), f64::INFINITY);
            assert!(
                got == want || (got <= want && want - got < 2.0 * STEP_RTOL * want),
                "{got} vs {want}"
            );
            // Against a shorter step found on another block, this one does not limit;
            // against a longer one, its own step is the one computed without it.
            if got.is_finite() {
                limited += 1;
                let bounded = |shortest: f64| max_step(&a, &linv, &dd, n, &mut Vec::new(), shortest);
                assert_eq!(bounded(0.5 * got), f64::INFINITY, "scale {scale}");
                assert_eq!(bounded(got * (1.0 + 1e-3)), got, "scale {scale}");
                assert_eq!(bounded(f64::INFINITY), got, "scale {scale}");
            }
        }
        assert!(limited > 0, "some direction limits the step");
    }

    /// At a size where faer's factorization is blocked (and uses the upper triangle as
    /// workspace), a failed factorization leaves M intact: the retry with a shift solves
    /// `(M + shift I) x = b`, and the product is still M's.
    #[test]
    fn a_shifted_retry_of_the_schur_factor_uses_the_original_matrix() {
        let n = 120;
        let b = random_sym(n, 21);
        let mut a = matmul(&b, &b, n);
        axpy(&mut a, 1.0, &identity(n, 0.1));
        let shift = 1.0 + min_eigenvalue(a.clone(), n);
        let mut m = a.clone();
        axpy(&mut m, -1.0, &identity(n, shift));
        let mut sf = SchurFactor::new(m.clone(), n);
        assert!(!sf.factor(0.0), "M has a negative eigenvalue");
        assert!(sf.factor(shift));
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut y = matvec(&a, &x, n);
        sf.solve(&mut y);
        assert!(y.iter().zip(&x).all(|(u, v)| (u - v).abs() < 1e-8));
        let mx = matvec(&m, &x, n);
        assert!(sf.apply(&x).iter().zip(&mx).all(|(u, v)| (u - v).abs() < 1e-10));
    }

    /// `apply`'s grouped column sums add each entry's terms in the full product's order:
    /// bit-identical to `matvec` for orders below, at and around multiples of the group
    /// size. With zeros in x: `matvec` skips their columns, `apply` adds their zero terms,
    /// which changes no value.
    #[test]
    fn the_packed_product_is_the_full_product_bit_for_bit() {
        for n in [1, 3, 4, 5, 8, 11, 33] {
            let m = random_sym(n, 7 + n as u64);
            let sf = SchurFactor::new(m.clone(), n);
            let mut next = lcg(n as u64);
            let x: Vec<f64> = (0..n).map(|i| if i % 3 == 1 { 0.0 } else { next() * 1e3 }).collect();
            assert_eq!(sf.apply(&x), matvec(&m, &x, n), "n = {n}");
        }
    }

    /// With a shifted factor (M numerically indefinite near the optimum) the refined solve
    /// still reaches M's own residual, where two steps of refinement from the shifted factor
    /// leave M's small eigenvalues almost untouched; and on an indefinite M it returns
    /// nothing worse than where it started.
    #[test]
    fn a_refined_solve_from_a_shifted_factor_reaches_the_residual_of_m() {
        let n = 60;
        let r = random_sym(n, 31);
        let evd = Mat::from_fn(n, n, |i, j| r[i + j * n])
            .self_adjoint_eigen(faer::Side::Lower)
            .unwrap();
        let v = evd.U();
        // eigenvalues 1 … 1e-11, a sixth of them below the shift (1e-9)
        let lambda: Vec<f64> = (0..n).map(|k| 10f64.powf(-11.0 * k as f64 / (n - 1) as f64)).collect();
        let m: Vec<f64> = (0..n * n)
            .map(|p| (0..n).map(|k| v[(p % n, k)] * lambda[k] * v[(p / n, k)]).sum())
            .collect();
        let b = matvec(&m, &(0..n).map(|i| (i as f64).cos()).collect::<Vec<_>>(), n);
        let residual = |m: &[f64], y: &[f64]| {
            let my = matvec(m, y, n);
            my.iter().zip(&b).map(|(u, w)| (u - w).powi(2)).sum::<f64>().sqrt()
        };
        let stationary = |sf: &SchurFactor| {
            let mut y = b.clone();
            sf.solve(&mut y);
            for _ in 0..2 {
                let mut r = sf.apply(&y);
                r.iter_mut().zip(&b).for_each(|(r, b)| *r = b - *r);
                sf.solve(&mut r);
                axpy(&mut y, 1.0, &r);
            }
            y
        };
        let mut sf = SchurFactor::new(m.clone(), n);
        assert!(sf.factor(1e-9));
        let (two_steps, refined) = (
            residual(&m, &stationary(&sf)),
            residual(&m, &sf.solve_refined(&b, Some(0.0))),
        );
        assert!(refined < 1e-3 * two_steps, "{refined:e} vs {two_steps:e}");
        assert!(refined < 1e-12, "{refined:e}");
        // unshifted: refinement stops once the residual is at the round-off of M's products
        // (here the first solve's already is, so refining would only move x within its
        // forward error, cond(M) ε ≈ 1e-5)
        assert!(sf.factor(0.0));
        let x = sf.solve_refined(&b, Some(0.0));
        let floor = sf.round_off_floor(&x);
        assert!(residual(&m, &x) <= floor, "{:e} vs {floor:e}", residual(&m, &x));
        // an indefinite M (one eigenvalue −1e-6) factored with a shift: no worse than the
        // shifted solve itself
        let mut neg = m.clone();
        (0..n * n).for_each(|p| neg[p] -= (1.0 + 1e-6) * v[(p % n, 0)] * v[(p / n, 0)]);
        let mut sf = SchurFactor::new(neg.clone(), n);
        assert!(!sf.factor(0.0) && sf.factor(1e-3));
        let mut plain = b.clone();
        sf.solve(&mut plain);
        assert!(residual(&neg, &sf.solve_refined(&b, Some(0.0))) <= residual(&neg, &plain));
    }
}
