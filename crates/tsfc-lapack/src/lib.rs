//! Fortran-ABI BLAS/LAPACK routines implemented on faer.
//!
//! Clarabel's PSD cones call BLAS/LAPACK through the `blas`/`lapack` FFI crates, which only
//! declare the symbols. This crate defines them (`dgemm_`, `dsyevr_`, ...) so that the build
//! needs nothing but cargo. It is the one place in tsfc that needs `unsafe`: every routine
//! turns the raw Fortran pointers into faer views, honouring column-major storage with a
//! leading dimension, `uplo`/`trans` flags, `alpha`/`beta`, `info`, and workspace queries.
//!
//! Every routine checks its arguments first, as reference LAPACK does: LAPACK routines
//! return `info = -i` for the first illegal argument `i`, BLAS routines (which have no
//! `info`) report it on stderr and return without touching their outputs. `unsafe` is
//! confined to reading the scalar arguments and turning checked pointers into views, each
//! with a `// SAFETY:` note.
//!
//! Conventions follow the reference LAPACK documentation. A binary must reference this crate
//! (`use tsfc_lapack as _;`) or the linker drops it.
//!
//! Scope (checked against the call sites in clarabel 0.11): all of `trans` for the BLAS
//! routines; `dpotrf`/`dpotrs` with either triangle; `dsyevr` with `jobz` N/V and `range`
//! A/V/I; `dgesdd` with `jobz` N/S/A; `dgesvd` with `jobu`/`jobvt` N/S/A. The overwrite modes
//! (`'O'`) are rejected with the LAPACK-style negative `info` naming the argument.

use core::ffi::{c_char, c_int};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::{Accum, Conj, Mat, MatMut, MatRef, Par};

// Small SDPs: threads would cost more than they save, and Clarabel is single-threaded.
const PAR: Par = Par::Seq;

/// Reads a Fortran scalar argument.
///
/// # Safety
/// `p` points to a valid, initialized value (Fortran passes scalars by reference).
unsafe fn arg<T: Copy>(p: *const T) -> T {
    unsafe { *p }
}

/// A Fortran CHARACTER flag, upper-cased.
///
/// # Safety
/// As for [`arg`].
unsafe fn flag(c: *const c_char) -> u8 {
    (unsafe { arg(c) } as u8).to_ascii_uppercase()
}

/// `trans`: `Some(false)` for N, `Some(true)` for T or C, `None` otherwise.
fn trans_flag(t: u8) -> Option<bool> {
    match t {
        b'N' => Some(false),
        b'T' | b'C' => Some(true),
        _ => None,
    }
}

/// `uplo`: `Some(true)` for L, `Some(false)` for U, `None` otherwise.
fn uplo_flag(u: u8) -> Option<bool> {
    match u {
        b'L' => Some(true),
        b'U' => Some(false),
        _ => None,
    }
}

/// The position of the first failed argument check, in LAPACK's order.
fn first_bad(checks: &[(bool, c_int)]) -> Option<c_int> {
    checks.iter().find(|(ok, _)| !ok).map(|&(_, pos)| pos)
}

/// A BLAS routine called with an illegal argument: reported on stderr like reference BLAS's
/// XERBLA, and the routine returns without touching its outputs (instead of stopping).
fn xerbla(routine: &str, position: c_int) {
    eprintln!("tsfc-lapack: on entry to {routine} parameter number {position} had an illegal value");
}

/// The head of a LAPACK driver with a workspace: `info` names the first failed check, or a
/// workspace query is answered; returns whether the routine goes on to compute.
fn checked_or_answered(checks: &[(bool, c_int)], query: bool, info: &mut c_int, answer: impl FnOnce()) -> bool {
    if let Some(bad) = first_bad(checks) {
        *info = -bad;
        return false;
    }
    *info = 0;
    if query {
        answer();
        return false;
    }
    true
}

/// Writes a LAPACK `info` result (a function so that `return set_info(..)` reads as one step).
fn set_info(info: &mut c_int, value: c_int) {
    *info = value;
}

/// The storage of a BLAS vector of `n` elements with increment `inc != 0`.
///
/// # Safety
/// `x` points to at least `1 + (n - 1)|inc|` elements when `n > 0`.
unsafe fn vector<'a>(x: *const f64, n: usize, inc: c_int) -> &'a [f64] {
    let len = if n == 0 {
        0
    } else {
        1 + (n - 1) * inc.unsigned_abs() as usize
    };
    if len == 0 {
        &[]
    } else {
        unsafe { core::slice::from_raw_parts(x, len) }
    }
}

/// Mutable counterpart of [`vector`].
///
/// # Safety
/// As for [`vector`], and the memory is not aliased while the slice lives.
unsafe fn vector_mut<'a>(y: *mut f64, n: usize, inc: c_int) -> &'a mut [f64] {
    let len = if n == 0 {
        0
    } else {
        1 + (n - 1) * inc.unsigned_abs() as usize
    };
    if len == 0 {
        &mut []
    } else {
        unsafe { core::slice::from_raw_parts_mut(y, len) }
    }
}

/// `y_i := alpha · dot(i) + beta · y_i` over a strided vector (`beta = 0`: y is not read;
/// `alpha = 0`: `dot` is not evaluated).
fn strided_update(y: &mut [f64], n: usize, inc: c_int, alpha: f64, beta: f64, dot: impl Fn(usize) -> f64) {
    for i in 0..n {
        let yi = &mut y[vidx(i, n, inc as isize) as usize];
        let s = if alpha != 0.0 { dot(i) } else { 0.0 };
        let old = if beta == 0.0 { 0.0 } else { beta * *yi };
        *yi = old + alpha * s;
    }
}

/// Rows of V' a job asks for: n for A, min(m, n) for S, none for N.
fn vt_rows(job: SvdJob, m: c_int, n: c_int) -> c_int {
    match job {
        SvdJob::Full => n,
        SvdJob::Thin => m.min(n),
        SvdJob::None => 1,
    }
}

/// Eigenvalues (ascending) and, if asked, eigenvectors of the symmetric matrix whose lower
/// triangle is `lower`; `None` when faer does not converge.
fn symmetric_evd(lower: MatRef<'_, f64>, vectors: bool) -> Option<(Vec<f64>, Option<Mat<f64>>)> {
    let n = lower.nrows();
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = vectors.then(|| Mat::<f64>::zeros(n, n));
    let compute = if vectors {
        faer::linalg::evd::ComputeEigenvectors::Yes
    } else {
        faer::linalg::evd::ComputeEigenvectors::No
    };
    let req = faer::linalg::evd::self_adjoint_evd_scratch::<f64>(n, compute, PAR, Default::default());
    let mut buf = MemBuffer::new(req);
    faer::linalg::evd::self_adjoint_evd(
        lower,
        s.as_mut(),
        u.as_mut().map(|u| u.as_mut()),
        PAR,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .ok()?;
    let values = (0..n).map(|i| s.column_vector()[i]).collect();
    Some((values, u))
}

/// LU with partial pivoting in place; returns faer's row permutation (row i of P A is row
/// `perm[i]` of A).
fn lu_in_place(mut a: MatMut<'_, f64>) -> Vec<usize> {
    let n = a.nrows();
    let mut perm = vec![0usize; n];
    let mut perm_inv = vec![0usize; n];
    let req =
        faer::linalg::lu::partial_pivoting::factor::lu_in_place_scratch::<usize, f64>(n, n, PAR, Default::default());
    let mut buf = MemBuffer::new(req);
    faer::linalg::lu::partial_pivoting::factor::lu_in_place(
        a.as_mut(),
        &mut perm,
        &mut perm_inv,
        PAR,
        MemStack::new(&mut buf),
        Default::default(),
    );
    perm
}

/// LAPACK's `ipiv` (1-based "swap row i with row ipiv[i]", applied in order) for a row
/// permutation.
fn interchanges(perm: &[usize], ipiv: &mut [c_int]) {
    let n = perm.len();
    let mut at: Vec<usize> = (0..n).collect(); // at[r]: original row now at position r
    let mut pos: Vec<usize> = (0..n).collect(); // pos[orig]: current position of orig
    for i in 0..n {
        let j = pos[perm[i]];
        ipiv[i] = j as c_int + 1;
        let (ri, rj) = (at[i], at[j]);
        at.swap(i, j);
        pos[ri] = j;
        pos[rj] = i;
    }
}

/// A column-major `rows x cols` view with leading dimension `ld`.
///
/// # Safety
/// `ptr` must point to at least `ld * (cols - 1) + rows` valid elements when rows, cols > 0.
unsafe fn view<'a>(ptr: *const f64, rows: usize, cols: usize, ld: usize) -> MatRef<'a, f64> {
    if rows == 0 || cols == 0 {
        return MatRef::from_column_major_slice(&[], rows, cols);
    }
    unsafe { MatRef::from_raw_parts(ptr, rows, cols, 1, ld as isize) }
}

/// Mutable counterpart of [`view`].
///
/// # Safety
/// As for [`view`], and the memory must not be aliased for the view's lifetime.
unsafe fn view_mut<'a>(ptr: *mut f64, rows: usize, cols: usize, ld: usize) -> MatMut<'a, f64> {
    if rows == 0 || cols == 0 {
        return MatMut::from_column_major_slice_mut(&mut [], rows, cols);
    }
    unsafe { MatMut::from_raw_parts_mut(ptr, rows, cols, 1, ld as isize) }
}

/// Scales `c` by `beta`; with `beta == 0` it is overwritten with zeros (BLAS semantics: C is
/// not read, so NaN in it does not propagate).
fn scale_in_place(mut c: MatMut<'_, f64>, beta: f64) {
    if beta == 0.0 {
        c.fill(0.0);
    } else if beta != 1.0 {
        for j in 0..c.ncols() {
            for i in 0..c.nrows() {
                c[(i, j)] *= beta;
            }
        }
    }
}

/// `C := alpha op(A) op(B) + beta C`.
///
/// # Safety
/// Fortran BLAS contract: all pointers valid for the given sizes and leading dimensions.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgemm_(
    transa: *const c_char,
    transb: *const c_char,
    m: *const c_int,
    n: *const c_int,
    k: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    b: *const f64,
    ldb: *const c_int,
    beta: *const f64,
    c: *mut f64,
    ldc: *const c_int,
) {
    // SAFETY: Fortran passes every scalar argument by reference to a valid value.
    let (ta, tb) = unsafe { (flag(transa), flag(transb)) };
    let (m, n, k, lda, ldb, ldc) = unsafe { (arg(m), arg(n), arg(k), arg(lda), arg(ldb), arg(ldc)) };
    let (ta, tb) = (trans_flag(ta), trans_flag(tb));
    let (Some(ta), Some(tb)) = (ta, tb) else {
        return xerbla("DGEMM", if ta.is_none() { 1 } else { 2 });
    };
    let (ar, ac) = if ta { (k, m) } else { (m, k) };
    let (br, bc) = if tb { (n, k) } else { (k, n) };
    let checks = [
        (m >= 0, 3),
        (n >= 0, 4),
        (k >= 0, 5),
        (lda >= ar.max(1), 8),
        (ldb >= br.max(1), 10),
        (ldc >= m.max(1), 13),
    ];
    if let Some(bad) = first_bad(&checks) {
        return xerbla("DGEMM", bad);
    }
    // SAFETY: the dimensions are non-negative and each leading dimension covers its rows, so
    // the caller's arrays (of the sizes the BLAS contract requires) contain these views.
    let (av, bv, cv) = unsafe {
        (
            view(a, ar as usize, ac as usize, lda as usize),
            view(b, br as usize, bc as usize, ldb as usize),
            view_mut(c, m as usize, n as usize, ldc as usize),
        )
    };
    let av = if ta { av.transpose() } else { av };
    let bv = if tb { bv.transpose() } else { bv };
    // SAFETY: scalars by reference, as above.
    let (alpha, beta) = unsafe { (arg(alpha), arg(beta)) };
    gemm_into(cv, alpha, av, bv, beta);
}

/// `c := alpha a b + beta c`, BLAS semantics for `beta == 0` and `alpha == 0`.
fn gemm_into(mut c: MatMut<'_, f64>, alpha: f64, a: MatRef<'_, f64>, b: MatRef<'_, f64>, beta: f64) {
    if c.nrows() == 0 || c.ncols() == 0 {
        return;
    }
    if alpha == 0.0 || a.ncols() == 0 {
        scale_in_place(c, beta);
        return;
    }
    if beta == 0.0 {
        matmul(c, Accum::Replace, a, b, alpha, PAR);
    } else {
        scale_in_place(c.as_mut(), beta);
        matmul(c, Accum::Add, a, b, alpha, PAR);
    }
}

/// Index of element `i` of a BLAS vector with `n` elements and increment `inc`
/// (a negative increment walks the storage backwards).
fn vidx(i: usize, n: usize, inc: isize) -> isize {
    if inc >= 0 {
        i as isize * inc
    } else {
        (n as isize - 1 - i as isize) * (-inc)
    }
}

/// `y := alpha op(A) x + beta y`.
///
/// # Safety
/// Fortran BLAS contract.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgemv_(
    trans: *const c_char,
    m: *const c_int,
    n: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    x: *const f64,
    incx: *const c_int,
    beta: *const f64,
    y: *mut f64,
    incy: *const c_int,
) {
    // SAFETY: Fortran passes every scalar argument by reference to a valid value.
    let (t, m, n, lda, incx, incy, alpha, beta) = unsafe {
        (
            trans_flag(flag(trans)),
            arg(m),
            arg(n),
            arg(lda),
            arg(incx),
            arg(incy),
            arg(alpha),
            arg(beta),
        )
    };
    let Some(t) = t else { return xerbla("DGEMV", 1) };
    let checks = [
        (m >= 0, 2),
        (n >= 0, 3),
        (lda >= m.max(1), 6),
        (incx != 0, 8),
        (incy != 0, 11),
    ];
    if let Some(bad) = first_bad(&checks) {
        return xerbla("DGEMV", bad);
    }
    // SAFETY: m, n >= 0 and lda >= max(1, m): A (lda x n) contains the view.
    let av = unsafe { view(a, m as usize, n as usize, lda as usize) };
    let av = if t { av.transpose() } else { av };
    let (ny, nx) = (av.nrows(), av.ncols());
    // SAFETY: x has 1 + (nx - 1)|incx| and y 1 + (ny - 1)|incy| elements (BLAS contract), and
    // incx, incy != 0; the two vectors do not overlap.
    let (xs, ys) = unsafe { (vector(x, nx, incx), vector_mut(y, ny, incy)) };
    strided_update(ys, ny, incy, alpha, beta, |i| {
        (0..nx)
            .map(|j| av[(i, j)] * xs[vidx(j, nx, incx as isize) as usize])
            .sum()
    });
}

/// Element (i, j) of a symmetric matrix stored in the `uplo` triangle of `a`.
fn sym_at(a: MatRef<'_, f64>, lower: bool, i: usize, j: usize) -> f64 {
    let (r, c) = if (i >= j) == lower { (i, j) } else { (j, i) };
    a[(r, c)]
}

/// `y := alpha A x + beta y` with A symmetric, read from the `uplo` triangle only.
///
/// # Safety
/// Fortran BLAS contract.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsymv_(
    uplo: *const c_char,
    n: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    x: *const f64,
    incx: *const c_int,
    beta: *const f64,
    y: *mut f64,
    incy: *const c_int,
) {
    // SAFETY: Fortran passes every scalar argument by reference to a valid value.
    let (ul, n, lda, incx, incy, alpha, beta) = unsafe {
        (
            flag(uplo),
            arg(n),
            arg(lda),
            arg(incx),
            arg(incy),
            arg(alpha),
            arg(beta),
        )
    };
    let Some(lower) = uplo_flag(ul) else {
        return xerbla("DSYMV", 1);
    };
    let checks = [(n >= 0, 2), (lda >= n.max(1), 5), (incx != 0, 7), (incy != 0, 10)];
    if let Some(bad) = first_bad(&checks) {
        return xerbla("DSYMV", bad);
    }
    let nn = n as usize;
    // SAFETY: n >= 0 and lda >= max(1, n); the vectors as in `dgemv_`.
    let (av, xs, ys) = unsafe {
        (
            view(a, nn, nn, lda as usize),
            vector(x, nn, incx),
            vector_mut(y, nn, incy),
        )
    };
    strided_update(ys, nn, incy, alpha, beta, |i| {
        (0..nn)
            .map(|j| sym_at(av, lower, i, j) * xs[vidx(j, nn, incx as isize) as usize])
            .sum()
    });
}

/// Writes `alpha * p + beta * C` into the `uplo` triangle of `c` (the other triangle is left
/// untouched, as BLAS requires).
fn update_triangle(mut c: MatMut<'_, f64>, lower: bool, alpha: f64, p: MatRef<'_, f64>, beta: f64) {
    let n = c.nrows();
    for j in 0..n {
        let (lo, hi) = if lower { (j, n) } else { (0, j + 1) };
        for i in lo..hi {
            let old = if beta == 0.0 { 0.0 } else { beta * c[(i, j)] };
            c[(i, j)] = old + alpha * p[(i, j)];
        }
    }
}

/// `C := alpha A A' + beta C` (`trans = N`, A is n x k) or `alpha A' A + beta C` (`trans = T`,
/// A is k x n), updating only the `uplo` triangle of C.
///
/// # Safety
/// Fortran BLAS contract.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsyrk_(
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    beta: *const f64,
    c: *mut f64,
    ldc: *const c_int,
) {
    // SAFETY: Fortran passes every scalar argument by reference to a valid value.
    let (ul, t, n, k, lda, ldc, alpha, beta) = unsafe {
        (
            flag(uplo),
            flag(trans),
            arg(n),
            arg(k),
            arg(lda),
            arg(ldc),
            arg(alpha),
            arg(beta),
        )
    };
    let Some(lower) = uplo_flag(ul) else {
        return xerbla("DSYRK", 1);
    };
    let Some(t) = trans_flag(t) else {
        return xerbla("DSYRK", 2);
    };
    let nrowa = if t { k } else { n };
    let checks = [
        (n >= 0, 3),
        (k >= 0, 4),
        (lda >= nrowa.max(1), 7),
        (ldc >= n.max(1), 10),
    ];
    if let Some(bad) = first_bad(&checks) {
        return xerbla("DSYRK", bad);
    }
    let (n, k) = (n as usize, k as usize);
    // SAFETY: non-negative sizes, leading dimensions checked above.
    let (av, cv) = unsafe {
        let av = if t {
            view(a, k, n, lda as usize).transpose()
        } else {
            view(a, n, k, lda as usize)
        };
        (av, view_mut(c, n, n, ldc as usize))
    };
    let mut p = Mat::<f64>::zeros(n, n);
    if k > 0 && n > 0 {
        matmul(p.as_mut(), Accum::Replace, av, av.transpose(), 1.0, PAR);
    }
    update_triangle(cv, lower, alpha, p.as_ref(), beta);
}

/// `C := alpha (A B' + B A') + beta C` (`trans = N`) or `alpha (A' B + B' A) + beta C`
/// (`trans = T`), updating only the `uplo` triangle of C.
///
/// # Safety
/// Fortran BLAS contract.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsyr2k_(
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    b: *const f64,
    ldb: *const c_int,
    beta: *const f64,
    c: *mut f64,
    ldc: *const c_int,
) {
    // SAFETY: Fortran passes every scalar argument by reference to a valid value.
    let (ul, t, n, k, lda, ldb, ldc, alpha, beta) = unsafe {
        (
            flag(uplo),
            flag(trans),
            arg(n),
            arg(k),
            arg(lda),
            arg(ldb),
            arg(ldc),
            arg(alpha),
            arg(beta),
        )
    };
    let Some(lower) = uplo_flag(ul) else {
        return xerbla("DSYR2K", 1);
    };
    let Some(t) = trans_flag(t) else {
        return xerbla("DSYR2K", 2);
    };
    let nrowa = if t { k } else { n };
    let checks = [
        (n >= 0, 3),
        (k >= 0, 4),
        (lda >= nrowa.max(1), 7),
        (ldb >= nrowa.max(1), 9),
        (ldc >= n.max(1), 12),
    ];
    if let Some(bad) = first_bad(&checks) {
        return xerbla("DSYR2K", bad);
    }
    let (n, k) = (n as usize, k as usize);
    // SAFETY: non-negative sizes, leading dimensions checked above.
    let (av, bv, cv) = unsafe {
        let (av, bv) = if t {
            (
                view(a, k, n, lda as usize).transpose(),
                view(b, k, n, ldb as usize).transpose(),
            )
        } else {
            (view(a, n, k, lda as usize), view(b, n, k, ldb as usize))
        };
        (av, bv, view_mut(c, n, n, ldc as usize))
    };
    let mut p = Mat::<f64>::zeros(n, n);
    if k > 0 && n > 0 {
        matmul(p.as_mut(), Accum::Replace, av, bv.transpose(), 1.0, PAR);
        matmul(p.as_mut(), Accum::Add, bv, av.transpose(), 1.0, PAR);
    }
    update_triangle(cv, lower, alpha, p.as_ref(), beta);
}

/// Copies the strict triangle opposite to `uplo` so it can be restored: faer's in-place
/// Cholesky uses it as scratch (from n = 4), while LAPACK leaves it untouched and Clarabel
/// relies on that.
fn save_other_triangle(a: MatRef<'_, f64>, lower: bool) -> Vec<f64> {
    let n = a.nrows();
    let mut saved = Vec::with_capacity(n * n.saturating_sub(1) / 2);
    for j in 0..n {
        for i in 0..n {
            if (lower && i < j) || (!lower && i > j) {
                saved.push(a[(i, j)]);
            }
        }
    }
    saved
}

fn restore_other_triangle(mut a: MatMut<'_, f64>, lower: bool, saved: &[f64]) {
    let n = a.nrows();
    let mut it = saved.iter();
    for j in 0..n {
        for i in 0..n {
            if (lower && i < j) || (!lower && i > j) {
                a[(i, j)] = *it.next().expect("saved triangle has n(n-1)/2 entries");
            }
        }
    }
}

/// Cholesky factorization `A = L L'` (`uplo = L`) or `A = U' U` (`uplo = U`), in place.
/// `info = k > 0` when the leading minor of order k is not positive definite.
///
/// # Safety
/// Fortran LAPACK contract.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dpotrf_(
    uplo: *const c_char,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: every LAPACK routine receives `info` as a valid output scalar.
    let info = unsafe { &mut *info };
    // SAFETY: Fortran passes every scalar argument by reference to a valid value.
    let (ul, n, lda) = unsafe { (flag(uplo), arg(n), arg(lda)) };
    let Some(lower) = uplo_flag(ul) else {
        return set_info(info, -1);
    };
    if let Some(bad) = first_bad(&[(n >= 0, 2), (lda >= n.max(1), 4)]) {
        return set_info(info, -bad);
    }
    set_info(info, 0);
    let n = n as usize;
    if n == 0 {
        return;
    }
    // SAFETY: n > 0 and lda >= n: A (lda x n) contains the view; nothing else aliases it.
    let full = unsafe { view_mut(a, n, n, lda as usize) };
    // faer factors the lower triangle; the upper case is the lower one of A'.
    let mut work = if lower { full } else { full.transpose_mut() };
    let saved = save_other_triangle(work.as_ref(), true);
    let req = faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(n, PAR, Default::default());
    let mut buf = MemBuffer::new(req);
    let res = faer::linalg::cholesky::llt::factor::cholesky_in_place(
        work.as_mut(),
        Default::default(),
        PAR,
        MemStack::new(&mut buf),
        Default::default(),
    );
    restore_other_triangle(work.as_mut(), true, &saved);
    if let Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) = res {
        set_info(info, index as c_int + 1);
    }
}

/// Solves `A X = B` with the factor from [`dpotrf_`]; B (n x nrhs) is overwritten by X.
///
/// # Safety
/// Fortran LAPACK contract.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dpotrs_(
    uplo: *const c_char,
    n: *const c_int,
    nrhs: *const c_int,
    a: *const f64,
    lda: *const c_int,
    b: *mut f64,
    ldb: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: every LAPACK routine receives `info` as a valid output scalar.
    let info = unsafe { &mut *info };
    // SAFETY: Fortran passes every scalar argument by reference to a valid value.
    let (ul, n, nrhs, lda, ldb) = unsafe { (flag(uplo), arg(n), arg(nrhs), arg(lda), arg(ldb)) };
    let Some(lower) = uplo_flag(ul) else {
        return set_info(info, -1);
    };
    let checks = [(n >= 0, 2), (nrhs >= 0, 3), (lda >= n.max(1), 5), (ldb >= n.max(1), 7)];
    if let Some(bad) = first_bad(&checks) {
        return set_info(info, -bad);
    }
    set_info(info, 0);
    let (n, nrhs) = (n as usize, nrhs as usize);
    if n == 0 || nrhs == 0 {
        return;
    }
    // SAFETY: positive sizes and leading dimensions >= n: both arrays contain their views.
    let (full, rhs) = unsafe { (view(a, n, n, lda as usize), view_mut(b, n, nrhs, ldb as usize)) };
    let l = if lower { full } else { full.transpose() };
    faer::linalg::cholesky::llt::solve::solve_in_place_with_conj(l, Conj::No, rhs, PAR, MemStack::new(&mut []));
}

/// Symmetric eigenvalues (and optionally eigenvectors) of the `uplo` triangle of A.
/// `range` A (all), V (in `(vl, vu]`) or I (indices `il..=iu`, 1-based). Eigenvalues ascending.
/// Workspace query with `lwork = -1` or `liwork = -1` returns LAPACK's minimal sizes.
///
/// # Safety
/// Fortran LAPACK contract.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsyevr_(
    jobz: *const c_char,
    range: *const c_char,
    uplo: *const c_char,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    vl: *const f64,
    vu: *const f64,
    il: *const c_int,
    iu: *const c_int,
    _abstol: *const f64,
    m: *mut c_int,
    w: *mut f64,
    z: *mut f64,
    ldz: *const c_int,
    isuppz: *mut c_int,
    work: *mut f64,
    lwork: *const c_int,
    iwork: *mut c_int,
    liwork: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: every LAPACK routine receives `info` as a valid output scalar.
    let info = unsafe { &mut *info };
    // SAFETY: Fortran passes every scalar argument by reference to a valid value.
    let (jz, rg, ul, n, lda, vl, vu, il, iu, ldz, lwork, liwork) = unsafe {
        (
            flag(jobz),
            flag(range),
            flag(uplo),
            arg(n),
            arg(lda),
            arg(vl),
            arg(vu),
            arg(il),
            arg(iu),
            arg(ldz),
            arg(lwork),
            arg(liwork),
        )
    };
    let vectors = jz == b'V';
    let lower = uplo_flag(ul);
    let min_lwork = (26 * n.max(0)).max(1);
    let min_liwork = (10 * n.max(0)).max(1);
    let query = lwork == -1 || liwork == -1;
    let checks = [
        (vectors || jz == b'N', 1),
        (matches!(rg, b'A' | b'V' | b'I'), 2),
        (lower.is_some(), 3),
        (n >= 0, 4),
        (lda >= n.max(1), 6),
        (rg != b'V' || n == 0 || vl < vu, 8),
        (rg != b'I' || (il >= 1 && il <= n.max(1)), 9),
        (rg != b'I' || (iu >= il.min(n) && iu <= n), 10),
        (ldz >= 1 && (!vectors || ldz >= n), 15),
        (query || lwork >= min_lwork, 18),
        (query || liwork >= min_liwork, 20),
    ];
    // SAFETY: a workspace query passes work and iwork with at least one element.
    let answer = || unsafe {
        *work = min_lwork as f64;
        *iwork = min_liwork;
    };
    if !checked_or_answered(&checks, query, info, answer) {
        return;
    }
    // SAFETY: m is an output scalar.
    unsafe { *m = 0 };
    let nn = n as usize;
    if nn == 0 {
        return;
    }
    // SAFETY: n > 0 and lda >= n: A contains the view.
    let full = unsafe { view(a, nn, nn, lda as usize) };
    // faer reads the lower triangle; the upper triangle of A is the lower one of A'.
    let lower = if lower == Some(true) { full } else { full.transpose() };
    let Some((values, u)) = symmetric_evd(lower, vectors) else {
        return set_info(info, n + 1);
    };
    let selected: Vec<usize> = match rg {
        b'A' => (0..nn).collect(),
        b'V' => (0..nn).filter(|&i| values[i] > vl && values[i] <= vu).collect(),
        _ => (il as usize - 1..iu as usize).collect(),
    };
    // SAFETY: w has n elements (LAPACK contract) and selected.len() <= n; m is an output scalar.
    unsafe {
        *m = selected.len() as c_int;
        let w = core::slice::from_raw_parts_mut(w, nn);
        for (out, &i) in selected.iter().enumerate() {
            w[out] = values[i];
        }
    }
    if let Some(u) = u {
        // SAFETY: with jobz = V, Z is ldz x (at least m) with ldz >= n, and isuppz has 2 max(1, m)
        // elements (LAPACK contract).
        let (mut zv, isuppz) = unsafe {
            (
                view_mut(z, nn, selected.len(), ldz as usize),
                core::slice::from_raw_parts_mut(isuppz, 2 * selected.len()),
            )
        };
        for (out, &i) in selected.iter().enumerate() {
            for r in 0..nn {
                zv[(r, out)] = u[(r, i)];
            }
            // Dense eigenvectors: support is the whole index range.
            isuppz[2 * out] = 1;
            isuppz[2 * out + 1] = n;
        }
    }
}

/// Which singular vectors a LAPACK job letter asks for.
#[derive(Clone, Copy, PartialEq)]
enum SvdJob {
    None,
    Thin,
    Full,
}

fn svd_job(c: u8) -> Option<SvdJob> {
    match c {
        b'N' => Some(SvdJob::None),
        b'S' => Some(SvdJob::Thin),
        b'A' => Some(SvdJob::Full),
        _ => None,
    }
}

/// Shared body of `dgesdd`/`dgesvd`: singular values into `s`, U and V' into `u`/`vt` per job.
///
/// # Safety
/// Fortran LAPACK contract for the given jobs.
#[allow(clippy::too_many_arguments)]
unsafe fn svd_common(
    ju: SvdJob,
    jv: SvdJob,
    m: usize,
    n: usize,
    a: *mut f64,
    lda: usize,
    s: *mut f64,
    u: *mut f64,
    ldu: usize,
    vt: *mut f64,
    ldvt: usize,
) -> c_int {
    let k = m.min(n);
    if k == 0 {
        return 0;
    }
    // SAFETY: the caller checked m, n and lda >= max(1, m).
    let av = unsafe { view(a, m, n, lda) };
    let ucols = |j: SvdJob, full: usize| match j {
        SvdJob::Full => full,
        _ => k,
    };
    let mut umat = (ju != SvdJob::None).then(|| Mat::<f64>::zeros(m, ucols(ju, m)));
    let mut vmat = (jv != SvdJob::None).then(|| Mat::<f64>::zeros(n, ucols(jv, n)));
    let cu = match ju {
        SvdJob::None => faer::linalg::svd::ComputeSvdVectors::No,
        SvdJob::Thin => faer::linalg::svd::ComputeSvdVectors::Thin,
        SvdJob::Full => faer::linalg::svd::ComputeSvdVectors::Full,
    };
    let cv = match jv {
        SvdJob::None => faer::linalg::svd::ComputeSvdVectors::No,
        SvdJob::Thin => faer::linalg::svd::ComputeSvdVectors::Thin,
        SvdJob::Full => faer::linalg::svd::ComputeSvdVectors::Full,
    };
    let mut sd = faer::diag::Diag::<f64>::zeros(k);
    let req = faer::linalg::svd::svd_scratch::<f64>(m, n, cu, cv, PAR, Default::default());
    let mut buf = MemBuffer::new(req);
    let res = faer::linalg::svd::svd(
        av,
        sd.as_mut(),
        umat.as_mut().map(|x| x.as_mut()),
        vmat.as_mut().map(|x| x.as_mut()),
        PAR,
        MemStack::new(&mut buf),
        Default::default(),
    );
    if res.is_err() {
        return 1;
    }
    let sc = sd.column_vector();
    // SAFETY: s has min(m, n) elements (LAPACK contract).
    let s = unsafe { core::slice::from_raw_parts_mut(s, k) };
    for (i, si) in s.iter_mut().enumerate() {
        *si = sc[i];
    }
    if let Some(um) = umat {
        // SAFETY: the caller checked ldu >= m for the job that asked for U.
        let mut uv = unsafe { view_mut(u, m, um.ncols(), ldu) };
        uv.copy_from(um.as_ref());
    }
    if let Some(vm) = vmat {
        // SAFETY: the caller checked ldvt against the rows of V' the job asks for.
        let mut vv = unsafe { view_mut(vt, vm.ncols(), n, ldvt) };
        vv.copy_from(vm.as_ref().transpose());
    }
    0
}

/// Singular value decomposition (divide-and-conquer interface), `jobz` N, S or A.
///
/// # Safety
/// Fortran LAPACK contract.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgesdd_(
    jobz: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    s: *mut f64,
    u: *mut f64,
    ldu: *const c_int,
    vt: *mut f64,
    ldvt: *const c_int,
    work: *mut f64,
    lwork: *const c_int,
    _iwork: *mut c_int,
    info: *mut c_int,
) {
    // SAFETY: every LAPACK routine receives `info` as a valid output scalar.
    let info = unsafe { &mut *info };
    // SAFETY: Fortran passes every scalar argument by reference to a valid value.
    let (jz, m, n, lda, ldu, ldvt, lwork) =
        unsafe { (flag(jobz), arg(m), arg(n), arg(lda), arg(ldu), arg(ldvt), arg(lwork)) };
    let Some(job) = svd_job(jz) else {
        return set_info(info, -1);
    };
    let (mn, mx) = (m.min(n).max(0), m.max(n).max(0));
    // LAPACK's documented minimum, so callers sizing from the query stay compatible.
    let min_lwork = match job {
        SvdJob::None => 3 * mn + mx.max(7 * mn),
        _ => 3 * mn + mx.max(4 * mn * mn + 4 * mn),
    }
    .max(1);
    let checks = [
        (m >= 0, 2),
        (n >= 0, 3),
        (lda >= m.max(1), 5),
        (ldu >= 1 && (job == SvdJob::None || ldu >= m), 8),
        (ldvt >= 1 && ldvt >= vt_rows(job, m, n), 10),
        (lwork == -1 || lwork >= min_lwork, 12),
    ];
    // SAFETY: a workspace query passes work with at least one element.
    let answer = || unsafe { *work = min_lwork as f64 };
    if !checked_or_answered(&checks, lwork == -1, info, answer) {
        return;
    }
    // SAFETY: sizes and leading dimensions were checked against the jobs above.
    let status = unsafe {
        svd_common(
            job,
            job,
            m as usize,
            n as usize,
            a,
            lda as usize,
            s,
            u,
            ldu as usize,
            vt,
            ldvt as usize,
        )
    };
    set_info(info, status);
}

/// Singular value decomposition (QR iteration interface), `jobu`/`jobvt` N, S or A.
///
/// # Safety
/// Fortran LAPACK contract.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgesvd_(
    jobu: *const c_char,
    jobvt: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    s: *mut f64,
    u: *mut f64,
    ldu: *const c_int,
    vt: *mut f64,
    ldvt: *const c_int,
    work: *mut f64,
    lwork: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: every LAPACK routine receives `info` as a valid output scalar.
    let info = unsafe { &mut *info };
    // SAFETY: Fortran passes every scalar argument by reference to a valid value.
    let (fu, fv, m, n, lda, ldu, ldvt, lwork) = unsafe {
        (
            flag(jobu),
            flag(jobvt),
            arg(m),
            arg(n),
            arg(lda),
            arg(ldu),
            arg(ldvt),
            arg(lwork),
        )
    };
    let Some(ju) = svd_job(fu) else {
        return set_info(info, -1);
    };
    let Some(jv) = svd_job(fv) else {
        return set_info(info, -2);
    };
    let (mn, mx) = (m.min(n).max(0), m.max(n).max(0));
    let min_lwork = (3 * mn + mx).max(5 * mn).max(1);
    let checks = [
        (m >= 0, 3),
        (n >= 0, 4),
        (lda >= m.max(1), 6),
        (ldu >= 1 && (ju == SvdJob::None || ldu >= m), 9),
        (ldvt >= 1 && ldvt >= vt_rows(jv, m, n), 11),
        (lwork == -1 || lwork >= min_lwork, 13),
    ];
    // SAFETY: a workspace query passes work with at least one element.
    let answer = || unsafe { *work = min_lwork as f64 };
    if !checked_or_answered(&checks, lwork == -1, info, answer) {
        return;
    }
    // SAFETY: sizes and leading dimensions were checked against the jobs above.
    let status = unsafe {
        svd_common(
            ju,
            jv,
            m as usize,
            n as usize,
            a,
            lda as usize,
            s,
            u,
            ldu as usize,
            vt,
            ldvt as usize,
        )
    };
    set_info(info, status);
}

/// Solves `A X = B` by LU with partial pivoting. On exit A holds L and U of `P A = L U`,
/// `ipiv` the row interchanges (1-based, LAPACK order) and B the solution.
/// `info = i > 0` when `U(i,i)` is exactly zero (no solution is computed).
///
/// # Safety
/// Fortran LAPACK contract.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgesv_(
    n: *const c_int,
    nrhs: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    ipiv: *mut c_int,
    b: *mut f64,
    ldb: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: every LAPACK routine receives `info` as a valid output scalar.
    let info = unsafe { &mut *info };
    // SAFETY: Fortran passes every scalar argument by reference to a valid value.
    let (n, nrhs, lda, ldb) = unsafe { (arg(n), arg(nrhs), arg(lda), arg(ldb)) };
    let checks = [(n >= 0, 1), (nrhs >= 0, 2), (lda >= n.max(1), 4), (ldb >= n.max(1), 7)];
    if let Some(bad) = first_bad(&checks) {
        return set_info(info, -bad);
    }
    set_info(info, 0);
    let (nn, nr) = (n as usize, nrhs as usize);
    if nn == 0 {
        return;
    }
    // SAFETY: n > 0 and lda, ldb >= n: A and B contain their views; ipiv has n elements.
    let (mut av, ipiv) = unsafe {
        (
            view_mut(a, nn, nn, lda as usize),
            core::slice::from_raw_parts_mut(ipiv, nn),
        )
    };
    let perm = lu_in_place(av.as_mut());
    interchanges(&perm, ipiv);
    if let Some(i) = (0..nn).find(|&i| av[(i, i)] == 0.0) {
        return set_info(info, i as c_int + 1);
    }
    if nr == 0 {
        return;
    }
    // SAFETY: as above, B is ldb x nrhs with ldb >= n.
    let mut bv = unsafe { view_mut(b, nn, nr, ldb as usize) };
    for i in 0..nn {
        let j = ipiv[i] as usize - 1;
        if j != i {
            for c in 0..nr {
                let t = bv[(i, c)];
                bv[(i, c)] = bv[(j, c)];
                bv[(j, c)] = t;
            }
        }
    }
    faer::linalg::triangular_solve::solve_unit_lower_triangular_in_place(av.as_ref(), bv.as_mut(), PAR);
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(av.as_ref(), bv.as_mut(), PAR);
}

#[cfg(test)]
mod tests;
