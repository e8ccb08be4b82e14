//! Each routine is checked against a naive column-major reference or the defining identity
//! (A v = λ v, U S V' = A, L L' = A), with leading dimensions larger than the matrix so that
//! stride bugs show, and with both triangles / transposes.
// Index loops over several column-major buffers read most clearly in these reference checks.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]
use super::*;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const PAD: f64 = 12345.0; // fills the rows between n and lda: must never be read or written

fn rng() -> StdRng {
    StdRng::seed_from_u64(7)
}

/// Column-major storage of a rows x cols matrix with leading dimension ld, padding = PAD.
fn random_storage(r: &mut StdRng, rows: usize, cols: usize, ld: usize) -> Vec<f64> {
    let mut v = vec![PAD; ld * cols.max(1)];
    for j in 0..cols {
        for i in 0..rows {
            v[i + j * ld] = r.random_range(-1.0..1.0);
        }
    }
    v
}

fn at(v: &[f64], ld: usize, i: usize, j: usize) -> f64 {
    v[i + j * ld]
}

fn assert_padding_intact(v: &[f64], rows: usize, cols: usize, ld: usize) {
    for j in 0..cols {
        for i in rows..ld {
            assert_eq!(v[i + j * ld], PAD, "padding at ({i},{j}) was touched");
        }
    }
}

fn c(ch: u8) -> c_char {
    ch as c_char
}

fn naive_op(v: &[f64], ld: usize, t: bool, i: usize, j: usize) -> f64 {
    if t { at(v, ld, j, i) } else { at(v, ld, i, j) }
}

#[test]
fn dgemm_all_transposes_and_beta() {
    let mut r = rng();
    let (m, n, k) = (5, 4, 3);
    for (ta, tb) in [(b'N', b'N'), (b'T', b'N'), (b'N', b'T'), (b'T', b'T'), (b'C', b'N')] {
        for beta in [0.0, 1.0, -0.5] {
            let (ar, ac) = if ta == b'N' { (m, k) } else { (k, m) };
            let (br, bc) = if tb == b'N' { (k, n) } else { (n, k) };
            let (lda, ldb, ldc) = (ar + 2, br + 1, m + 3);
            let a = random_storage(&mut r, ar, ac, lda);
            let b = random_storage(&mut r, br, bc, ldb);
            let mut cst = random_storage(&mut r, m, n, ldc);
            if beta == 0.0 {
                cst[0] = f64::NAN; // beta = 0 means C is not read
            }
            let c0 = cst.clone();
            let alpha = 1.7;
            let (mi, ni, ki, ldai, ldbi, ldci) = (m as i32, n as i32, k as i32, lda as i32, ldb as i32, ldc as i32);
            unsafe {
                dgemm_(
                    &c(ta),
                    &c(tb),
                    &mi,
                    &ni,
                    &ki,
                    &alpha,
                    a.as_ptr(),
                    &ldai,
                    b.as_ptr(),
                    &ldbi,
                    &beta,
                    cst.as_mut_ptr(),
                    &ldci,
                );
            }
            for i in 0..m {
                for j in 0..n {
                    let mut s = 0.0;
                    for l in 0..k {
                        s += naive_op(&a, lda, ta != b'N', i, l) * naive_op(&b, ldb, tb != b'N', l, j);
                    }
                    let old = if beta == 0.0 { 0.0 } else { beta * at(&c0, ldc, i, j) };
                    let want = alpha * s + old;
                    assert!((at(&cst, ldc, i, j) - want).abs() < 1e-13, "{ta} {tb} beta={beta}");
                }
            }
            assert_padding_intact(&cst, m, n, ldc);
        }
    }
}

#[test]
fn dgemv_and_dsymv_with_strides() {
    let mut r = rng();
    let (m, n) = (4, 3);
    let lda = 6;
    let a = random_storage(&mut r, m, n, lda);
    for t in [b'N', b'T'] {
        let (ny, nx) = if t == b'N' { (m, n) } else { (n, m) };
        let x: Vec<f64> = (0..2 * nx).map(|_| r.random_range(-1.0..1.0)).collect();
        let mut y: Vec<f64> = (0..3 * ny).map(|_| r.random_range(-1.0..1.0)).collect();
        let y0 = y.clone();
        let (alpha, beta) = (0.3, 2.0);
        let (mi, ni, ldai, incx, incy) = (m as i32, n as i32, lda as i32, 2, 3);
        unsafe {
            dgemv_(
                &c(t),
                &mi,
                &ni,
                &alpha,
                a.as_ptr(),
                &ldai,
                x.as_ptr(),
                &incx,
                &beta,
                y.as_mut_ptr(),
                &incy,
            )
        };
        for i in 0..ny {
            let s: f64 = (0..nx).map(|j| naive_op(&a, lda, t == b'T', i, j) * x[2 * j]).sum();
            assert!((y[3 * i] - (alpha * s + beta * y0[3 * i])).abs() < 1e-13);
            assert_eq!(y[3 * i + 1], y0[3 * i + 1], "gap between strided elements touched");
        }
    }
    // symv: only the uplo triangle may be read; poison the other one.
    let n = 5;
    let lda = 7;
    let full = random_storage(&mut r, n, n, lda);
    for uplo in [b'L', b'U'] {
        let mut a = full.clone();
        for j in 0..n {
            for i in 0..n {
                let other = if uplo == b'L' { i < j } else { i > j };
                if other {
                    a[i + j * lda] = f64::NAN;
                }
            }
        }
        let sym = |i: usize, j: usize| {
            let (p, q) = if (uplo == b'L') == (i >= j) { (i, j) } else { (j, i) };
            at(&full, lda, p, q)
        };
        let x: Vec<f64> = (0..n).map(|_| r.random_range(-1.0..1.0)).collect();
        let mut y = vec![f64::NAN; n]; // beta = 0: y is not read
        let (ni, ldai, one, alpha, beta) = (n as i32, lda as i32, 1, 1.5, 0.0);
        unsafe {
            dsymv_(
                &c(uplo),
                &ni,
                &alpha,
                a.as_ptr(),
                &ldai,
                x.as_ptr(),
                &one,
                &beta,
                y.as_mut_ptr(),
                &one,
            )
        };
        for i in 0..n {
            let s: f64 = (0..n).map(|j| sym(i, j) * x[j]).sum();
            assert!((y[i] - alpha * s).abs() < 1e-13);
        }
    }
}

#[test]
fn dsyrk_and_dsyr2k_touch_only_their_triangle() {
    let mut r = rng();
    let (n, k) = (5, 3);
    for uplo in [b'L', b'U'] {
        for t in [b'N', b'T'] {
            let (ar, ac) = if t == b'N' { (n, k) } else { (k, n) };
            let lda = ar + 2;
            let a = random_storage(&mut r, ar, ac, lda);
            let b = random_storage(&mut r, ar, ac, lda);
            let ldc = n + 1;
            let c0 = random_storage(&mut r, n, n, ldc);
            let (alpha, beta) = (0.7, -1.25);
            let (ni, ki, ldai, ldci) = (n as i32, k as i32, lda as i32, ldc as i32);
            let mut c1 = c0.clone();
            let mut c2 = c0.clone();
            unsafe {
                dsyrk_(
                    &c(uplo),
                    &c(t),
                    &ni,
                    &ki,
                    &alpha,
                    a.as_ptr(),
                    &ldai,
                    &beta,
                    c1.as_mut_ptr(),
                    &ldci,
                );
                dsyr2k_(
                    &c(uplo),
                    &c(t),
                    &ni,
                    &ki,
                    &alpha,
                    a.as_ptr(),
                    &ldai,
                    b.as_ptr(),
                    &ldai,
                    &beta,
                    c2.as_mut_ptr(),
                    &ldci,
                );
            }
            let op = |v: &[f64], i: usize, l: usize| naive_op(v, lda, t == b'T', i, l);
            for j in 0..n {
                for i in 0..n {
                    let in_tri = if uplo == b'L' { i >= j } else { i <= j };
                    if !in_tri {
                        assert_eq!(at(&c1, ldc, i, j), at(&c0, ldc, i, j));
                        assert_eq!(at(&c2, ldc, i, j), at(&c0, ldc, i, j));
                        continue;
                    }
                    let p: f64 = (0..k).map(|l| op(&a, i, l) * op(&a, j, l)).sum();
                    let q: f64 = (0..k)
                        .map(|l| op(&a, i, l) * op(&b, j, l) + op(&b, i, l) * op(&a, j, l))
                        .sum();
                    assert!((at(&c1, ldc, i, j) - (alpha * p + beta * at(&c0, ldc, i, j))).abs() < 1e-13);
                    assert!((at(&c2, ldc, i, j) - (alpha * q + beta * at(&c0, ldc, i, j))).abs() < 1e-13);
                }
            }
            assert_padding_intact(&c1, n, n, ldc);
        }
    }
}

/// Random SPD matrix M M' + n I in padded column-major storage.
fn spd_storage(r: &mut StdRng, n: usize, ld: usize) -> Vec<f64> {
    let g = random_storage(r, n, n, n);
    let mut v = vec![PAD; ld * n];
    for j in 0..n {
        for i in 0..n {
            let s: f64 = (0..n).map(|l| g[i + l * n] * g[j + l * n]).sum();
            v[i + j * ld] = s + if i == j { n as f64 } else { 0.0 };
        }
    }
    v
}

#[test]
fn dpotrf_dpotrs_both_triangles_preserve_the_other_triangle() {
    let mut r = rng();
    for n in [1, 3, 4, 9, 17] {
        let lda = n + 3;
        let a0 = spd_storage(&mut r, n, lda);
        for uplo in [b'L', b'U'] {
            let mut a = a0.clone();
            let (ni, ldai) = (n as i32, lda as i32);
            let mut info = -99;
            unsafe { dpotrf_(&c(uplo), &ni, a.as_mut_ptr(), &ldai, &mut info) };
            assert_eq!(info, 0);
            // factor F: L (lower) or U (upper); check F F' or U' U reproduces A
            for j in 0..n {
                for i in 0..n {
                    let in_tri = if uplo == b'L' { i >= j } else { i <= j };
                    if !in_tri {
                        assert_eq!(
                            at(&a, lda, i, j),
                            at(&a0, lda, i, j),
                            "n={n} {uplo}: other triangle changed"
                        );
                    }
                    let f = |p: usize, q: usize| {
                        let inside = if uplo == b'L' { p >= q } else { p <= q };
                        if inside { at(&a, lda, p, q) } else { 0.0 }
                    };
                    let s: f64 = if uplo == b'L' {
                        (0..n).map(|l| f(i, l) * f(j, l)).sum()
                    } else {
                        (0..n).map(|l| f(l, i) * f(l, j)).sum()
                    };
                    assert!((s - at(&a0, lda, i, j)).abs() < 1e-10 * n as f64, "n={n} {uplo}");
                }
            }
            assert_padding_intact(&a, n, n, lda);
            // solve with two right-hand sides
            let nrhs = 2;
            let ldb = n + 1;
            let b0 = random_storage(&mut r, n, nrhs, ldb);
            let mut x = b0.clone();
            let (nr, ldbi) = (nrhs as i32, ldb as i32);
            unsafe { dpotrs_(&c(uplo), &ni, &nr, a.as_ptr(), &ldai, x.as_mut_ptr(), &ldbi, &mut info) };
            assert_eq!(info, 0);
            for col in 0..nrhs {
                for i in 0..n {
                    let s: f64 = (0..n).map(|l| at(&a0, lda, i, l) * at(&x, ldb, l, col)).sum();
                    assert!((s - at(&b0, ldb, i, col)).abs() < 1e-10, "n={n} {uplo}: A x != b");
                }
            }
        }
    }
}

#[test]
fn dpotrf_reports_the_failing_minor() {
    // leading 2x2 minor is indefinite: [[1, 2], [2, 1]]
    let mut a = vec![1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    let (n, lda) = (3, 3);
    let mut info = 0;
    unsafe { dpotrf_(&c(b'L'), &n, a.as_mut_ptr(), &lda, &mut info) };
    assert_eq!(info, 2);
    unsafe { dpotrf_(&c(b'X'), &n, a.as_mut_ptr(), &lda, &mut info) };
    assert_eq!(info, -1);
}

#[test]
fn dsyevr_query_values_vectors_and_ranges() {
    let mut r = rng();
    let n = 7;
    let lda = 9;
    let sym = random_storage(&mut r, n, n, lda);
    let full = |i: usize, j: usize| {
        if i >= j {
            at(&sym, lda, i, j)
        } else {
            at(&sym, lda, j, i)
        }
    };
    // workspace query
    let (ni, ldai) = (n as i32, lda as i32);
    let (mut m, mut info) = (0, 0);
    let mut w = vec![0.0; n];
    let mut z = vec![0.0; n * n];
    let mut isuppz = vec![0; 2 * n];
    let mut work = vec![0.0; 1];
    let mut iwork = vec![0; 1];
    let (vl, vu, il, iu, tol, q) = (0.0, 0.0, 0, 0, 0.0, -1);
    unsafe {
        dsyevr_(
            &c(b'N'),
            &c(b'A'),
            &c(b'U'),
            &ni,
            std::ptr::null_mut(),
            &ldai,
            &vl,
            &vu,
            &il,
            &iu,
            &tol,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &ni,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &q,
            iwork.as_mut_ptr(),
            &q,
            &mut info,
        );
    }
    assert_eq!(info, 0);
    assert_eq!(work[0] as usize, 26 * n);
    assert_eq!(iwork[0] as usize, 10 * n);
    let lw = work[0] as i32;
    let liw = iwork[0];
    let mut work = vec![0.0; lw as usize];
    let mut iwork = vec![0; liw as usize];
    let mut all_w = Vec::new();
    for uplo in [b'U', b'L'] {
        // store only the uplo triangle (poison the other)
        let mut a = vec![PAD; lda * n];
        for j in 0..n {
            for i in 0..n {
                let in_tri = if uplo == b'L' { i >= j } else { i <= j };
                a[i + j * lda] = if in_tri { full(i, j) } else { f64::NAN };
            }
        }
        let ldz = n + 2;
        let mut z = vec![0.0; ldz * n];
        let ldzi = ldz as i32;
        unsafe {
            dsyevr_(
                &c(b'V'),
                &c(b'A'),
                &c(uplo),
                &ni,
                a.as_mut_ptr(),
                &ldai,
                &vl,
                &vu,
                &il,
                &iu,
                &tol,
                &mut m,
                w.as_mut_ptr(),
                z.as_mut_ptr(),
                &ldzi,
                isuppz.as_mut_ptr(),
                work.as_mut_ptr(),
                &lw,
                iwork.as_mut_ptr(),
                &liw,
                &mut info,
            );
        }
        assert_eq!((info, m as usize), (0, n));
        for k in 1..n {
            assert!(w[k] >= w[k - 1], "ascending order");
        }
        for k in 0..n {
            for i in 0..n {
                let av: f64 = (0..n).map(|j| full(i, j) * z[j + k * ldz]).sum();
                assert!((av - w[k] * z[i + k * ldz]).abs() < 1e-12, "A v = lambda v");
            }
        }
        all_w.push(w.clone());
    }
    assert!(all_w[0].iter().zip(&all_w[1]).all(|(a, b)| (a - b).abs() < 1e-13));
    // trace check against the matrix itself
    let tr: f64 = (0..n).map(|i| full(i, i)).sum();
    assert!((all_w[0].iter().sum::<f64>() - tr).abs() < 1e-12);
    // range I and V select subsets
    let mut a = sym.clone();
    let (il2, iu2) = (2, 4);
    unsafe {
        dsyevr_(
            &c(b'N'),
            &c(b'I'),
            &c(b'L'),
            &ni,
            a.as_mut_ptr(),
            &ldai,
            &vl,
            &vu,
            &il2,
            &iu2,
            &tol,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &ni,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &lw,
            iwork.as_mut_ptr(),
            &liw,
            &mut info,
        );
    }
    assert_eq!(m, 3);
    assert!((w[0] - all_w[0][1]).abs() < 1e-13 && (w[2] - all_w[0][3]).abs() < 1e-13);
    let mut a = sym.clone();
    let (vl2, vu2) = (all_w[0][0] + 1e-9, all_w[0][2] + 1e-9);
    unsafe {
        dsyevr_(
            &c(b'N'),
            &c(b'V'),
            &c(b'L'),
            &ni,
            a.as_mut_ptr(),
            &ldai,
            &vl2,
            &vu2,
            &il,
            &iu,
            &tol,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &ni,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &lw,
            iwork.as_mut_ptr(),
            &liw,
            &mut info,
        );
    }
    assert_eq!(m, 2);
    // too small a workspace is an argument error, as in LAPACK
    let small = 1;
    unsafe {
        dsyevr_(
            &c(b'N'),
            &c(b'A'),
            &c(b'L'),
            &ni,
            a.as_mut_ptr(),
            &ldai,
            &vl,
            &vu,
            &il,
            &iu,
            &tol,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &ni,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &small,
            iwork.as_mut_ptr(),
            &liw,
            &mut info,
        );
    }
    assert_eq!(info, -18);
}

fn check_svd(m: usize, n: usize, a0: &[f64], lda: usize, s: &[f64], u: &[f64], ldu: usize, vt: &[f64], ldvt: usize) {
    let k = m.min(n);
    for i in 1..k {
        assert!(s[i] <= s[i - 1] && s[i] >= 0.0);
    }
    for i in 0..m {
        for j in 0..n {
            let r: f64 = (0..k).map(|l| u[i + l * ldu] * s[l] * vt[l + j * ldvt]).sum();
            assert!((r - at(a0, lda, i, j)).abs() < 1e-12, "U S V' != A at ({i},{j})");
        }
    }
}

#[test]
fn dgesdd_and_dgesvd_thin_full_and_values() {
    let mut r = rng();
    for (m, n) in [(6, 4), (4, 6), (5, 5)] {
        let k = m.min(n);
        let lda = m + 2;
        let a0 = random_storage(&mut r, m, n, lda);
        let (mi, ni, ldai) = (m as i32, n as i32, lda as i32);
        for job in [b'S', b'A', b'N'] {
            let ucols = if job == b'A' { m } else { k };
            let vrows = if job == b'A' { n } else { k };
            let (ldu, ldvt) = (m + 1, vrows + 1);
            let mut s = vec![0.0; k];
            let mut u = vec![0.0; ldu * ucols];
            let mut vt = vec![0.0; ldvt * n];
            let mut iwork = vec![0; 8 * k];
            let mut info = 0;
            let (ldui, ldvti) = (ldu as i32, ldvt as i32);
            // query, then solve with the queried size
            let mut q = [0.0];
            let qn = -1;
            let mut a = a0.clone();
            unsafe {
                dgesdd_(
                    &c(job),
                    &mi,
                    &ni,
                    a.as_mut_ptr(),
                    &ldai,
                    s.as_mut_ptr(),
                    u.as_mut_ptr(),
                    &ldui,
                    vt.as_mut_ptr(),
                    &ldvti,
                    q.as_mut_ptr(),
                    &qn,
                    iwork.as_mut_ptr(),
                    &mut info,
                );
            }
            assert_eq!(info, 0);
            let lw = q[0] as i32;
            let mut work = vec![0.0; lw as usize];
            unsafe {
                dgesdd_(
                    &c(job),
                    &mi,
                    &ni,
                    a.as_mut_ptr(),
                    &ldai,
                    s.as_mut_ptr(),
                    u.as_mut_ptr(),
                    &ldui,
                    vt.as_mut_ptr(),
                    &ldvti,
                    work.as_mut_ptr(),
                    &lw,
                    iwork.as_mut_ptr(),
                    &mut info,
                );
            }
            assert_eq!(info, 0);
            let s_dd = s.clone();
            if job != b'N' {
                check_svd(m, n, &a0, lda, &s, &u, ldu, &vt, ldvt);
            }
            if job == b'A' {
                // full U is orthogonal
                for p in 0..m {
                    for q2 in 0..m {
                        let d: f64 = (0..m).map(|l| u[l + p * ldu] * u[l + q2 * ldu]).sum();
                        assert!((d - if p == q2 { 1.0 } else { 0.0 }).abs() < 1e-12);
                    }
                }
            }
            let mut a = a0.clone();
            unsafe {
                dgesvd_(
                    &c(job),
                    &c(job),
                    &mi,
                    &ni,
                    a.as_mut_ptr(),
                    &ldai,
                    s.as_mut_ptr(),
                    u.as_mut_ptr(),
                    &ldui,
                    vt.as_mut_ptr(),
                    &ldvti,
                    q.as_mut_ptr(),
                    &qn,
                    &mut info,
                );
            }
            let lw = q[0] as i32;
            let mut work = vec![0.0; lw as usize];
            unsafe {
                dgesvd_(
                    &c(job),
                    &c(job),
                    &mi,
                    &ni,
                    a.as_mut_ptr(),
                    &ldai,
                    s.as_mut_ptr(),
                    u.as_mut_ptr(),
                    &ldui,
                    vt.as_mut_ptr(),
                    &ldvti,
                    work.as_mut_ptr(),
                    &lw,
                    &mut info,
                );
            }
            assert_eq!(info, 0);
            assert!(s.iter().zip(&s_dd).all(|(a, b)| (a - b).abs() < 1e-12));
            if job != b'N' {
                check_svd(m, n, &a0, lda, &s, &u, ldu, &vt, ldvt);
            }
        }
        // sum of squared singular values = Frobenius norm squared
        let mut s = vec![0.0; k];
        let mut a = a0.clone();
        let mut work = vec![0.0; 1000];
        let (mut info, lw, one) = (0, 1000, 1);
        unsafe {
            dgesdd_(
                &c(b'N'),
                &mi,
                &ni,
                a.as_mut_ptr(),
                &ldai,
                s.as_mut_ptr(),
                std::ptr::null_mut(),
                &one,
                std::ptr::null_mut(),
                &one,
                work.as_mut_ptr(),
                &lw,
                std::ptr::null_mut(),
                &mut info,
            );
        }
        let fro: f64 = (0..n)
            .flat_map(|j| (0..m).map(move |i| (i, j)))
            .map(|(i, j)| at(&a0, lda, i, j).powi(2))
            .sum();
        assert!((s.iter().map(|x| x * x).sum::<f64>() - fro).abs() < 1e-12);
    }
    let mut info = 0;
    let (one, m1) = (1, -1);
    unsafe {
        dgesdd_(
            &c(b'O'),
            &one,
            &one,
            std::ptr::null_mut(),
            &one,
            std::ptr::null_mut(),
            std::ptr::null_mut(),
            &one,
            std::ptr::null_mut(),
            &one,
            std::ptr::null_mut(),
            &m1,
            std::ptr::null_mut(),
            &mut info,
        );
    }
    assert_eq!(info, -1, "overwrite mode is rejected, not silently mis-handled");
}

#[test]
fn dgesv_solves_and_pivots_like_lapack() {
    let mut r = rng();
    for n in [1, 2, 5, 12] {
        let lda = n + 2;
        let a0 = random_storage(&mut r, n, n, lda);
        let ldb = n + 1;
        let nrhs = 3;
        let b0 = random_storage(&mut r, n, nrhs, ldb);
        let mut a = a0.clone();
        let mut b = b0.clone();
        let mut ipiv = vec![0; n];
        let (ni, nr, ldai, ldbi) = (n as i32, nrhs as i32, lda as i32, ldb as i32);
        let mut info = -5;
        unsafe {
            dgesv_(
                &ni,
                &nr,
                a.as_mut_ptr(),
                &ldai,
                ipiv.as_mut_ptr(),
                b.as_mut_ptr(),
                &ldbi,
                &mut info,
            )
        };
        assert_eq!(info, 0);
        for col in 0..nrhs {
            for i in 0..n {
                let s: f64 = (0..n).map(|l| at(&a0, lda, i, l) * at(&b, ldb, l, col)).sum();
                assert!((s - at(&b0, ldb, i, col)).abs() < 1e-10, "n={n}");
            }
        }
        // P A = L U with P from applying ipiv's interchanges in order
        let mut rows: Vec<usize> = (0..n).collect();
        for i in 0..n {
            assert!(ipiv[i] as usize > i && ipiv[i] as usize <= n);
            rows.swap(i, ipiv[i] as usize - 1);
        }
        for i in 0..n {
            for j in 0..n {
                let lu: f64 = (0..=i.min(j))
                    .map(|l| {
                        let lv = if l == i { 1.0 } else { at(&a, lda, i, l) };
                        lv * at(&a, lda, l, j)
                    })
                    .sum();
                assert!((lu - at(&a0, lda, rows[i], j)).abs() < 1e-12, "n={n}: P A != L U");
            }
        }
        assert_padding_intact(&a, n, n, lda);
    }
    // singular: info names the zero pivot
    let mut a = vec![1.0, 2.0, 2.0, 4.0];
    let mut b = vec![1.0, 1.0];
    let mut ipiv = vec![0; 2];
    let (n, one, mut info) = (2, 1, 0);
    unsafe {
        dgesv_(
            &n,
            &one,
            a.as_mut_ptr(),
            &n,
            ipiv.as_mut_ptr(),
            b.as_mut_ptr(),
            &n,
            &mut info,
        )
    };
    assert_eq!(info, 2);
}

/// Each LAPACK routine with one illegal argument at a time: `info` names its position and
/// nothing is read beyond the (tiny) arrays passed.
#[test]
fn lapack_routines_reject_illegal_arguments_with_negative_info() {
    let mut a = vec![4.0, 1.0, 1.0, 3.0];
    let mut b = vec![1.0, 2.0];
    let mut info: c_int = 0;
    let (two, neg, one) = (2 as c_int, -1 as c_int, 1 as c_int);
    unsafe {
        dpotrf_(&c(b'X'), &two, a.as_mut_ptr(), &two, &mut info);
        assert_eq!(info, -1);
        dpotrf_(&c(b'L'), &neg, a.as_mut_ptr(), &two, &mut info);
        assert_eq!(info, -2);
        dpotrf_(&c(b'L'), &two, a.as_mut_ptr(), &one, &mut info);
        assert_eq!(info, -4);
        for (n, nrhs, lda, ldb, want) in [
            (neg, one, two, two, -2),
            (two, neg, two, two, -3),
            (two, one, one, two, -5),
            (two, one, two, one, -7),
        ] {
            dpotrs_(&c(b'L'), &n, &nrhs, a.as_ptr(), &lda, b.as_mut_ptr(), &ldb, &mut info);
            assert_eq!(info, want, "dpotrs n={n} nrhs={nrhs} lda={lda} ldb={ldb}");
        }
        let mut ipiv = [0 as c_int; 2];
        for (n, nrhs, lda, ldb, want) in [
            (neg, one, two, two, -1),
            (two, neg, two, two, -2),
            (two, one, one, two, -4),
            (two, one, two, one, -7),
        ] {
            dgesv_(
                &n,
                &nrhs,
                a.as_mut_ptr(),
                &lda,
                ipiv.as_mut_ptr(),
                b.as_mut_ptr(),
                &ldb,
                &mut info,
            );
            assert_eq!(info, want, "dgesv n={n} nrhs={nrhs} lda={lda} ldb={ldb}");
        }
        let (mut s, mut u, mut vt, mut work) = ([0.0; 2], [0.0; 4], [0.0; 4], [0.0; 64]);
        let lwork = 64 as c_int;
        let mut iwork = [0 as c_int; 16];
        dgesdd_(
            &c(b'A'),
            &neg,
            &two,
            a.as_mut_ptr(),
            &two,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &two,
            vt.as_mut_ptr(),
            &two,
            work.as_mut_ptr(),
            &lwork,
            iwork.as_mut_ptr(),
            &mut info,
        );
        assert_eq!(info, -2);
        dgesdd_(
            &c(b'A'),
            &two,
            &two,
            a.as_mut_ptr(),
            &two,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &one,
            vt.as_mut_ptr(),
            &two,
            work.as_mut_ptr(),
            &lwork,
            iwork.as_mut_ptr(),
            &mut info,
        );
        assert_eq!(info, -8);
        dgesvd_(
            &c(b'S'),
            &c(b'A'),
            &two,
            &two,
            a.as_mut_ptr(),
            &two,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &two,
            vt.as_mut_ptr(),
            &one,
            work.as_mut_ptr(),
            &lwork,
            &mut info,
        );
        assert_eq!(info, -11);
    }
    // dsyevr with one illegal argument per case: (jobz, range, il, iu, ldz, expected info).
    let mut a = vec![4.0, 1.0, 1.0, 3.0];
    let cases = [
        (b'V', b'V', 1, 1, 2, -8, "vu <= vl"),
        (b'V', b'I', 2, 1, 2, -10, "iu < il"),
        (b'V', b'A', 1, 1, 1, -15, "ldz < n"),
        (b'Q', b'X', 1, 1, 2, -1, "the first bad argument is named"),
    ];
    for (jobz, range, il, iu, ldz, want, what) in cases {
        let (mut w, mut z, mut isuppz, mut m) = ([0.0; 2], [0.0; 4], [0 as c_int; 4], 0 as c_int);
        let (mut work, mut iwork, mut info) = ([0.0; 64], [0 as c_int; 16], 0 as c_int);
        let (two, lwork, liwork, vl, vu) = (2 as c_int, 64 as c_int, 16 as c_int, 1.0, 0.0);
        unsafe {
            dsyevr_(
                &c(jobz),
                &c(range),
                &c(b'L'),
                &two,
                a.as_mut_ptr(),
                &two,
                &vl,
                &vu,
                &(il as c_int),
                &(iu as c_int),
                &0.0,
                &mut m,
                w.as_mut_ptr(),
                z.as_mut_ptr(),
                &(ldz as c_int),
                isuppz.as_mut_ptr(),
                work.as_mut_ptr(),
                &lwork,
                iwork.as_mut_ptr(),
                &liwork,
                &mut info,
            );
        }
        assert_eq!(info, want, "dsyevr: {what}");
    }
}

/// BLAS routines have no `info`: with an illegal argument they return and leave C and y
/// untouched (reference BLAS would stop the program in XERBLA).
#[test]
fn blas_routines_leave_outputs_untouched_on_illegal_arguments() {
    let a = [1.0, 2.0, 3.0, 4.0];
    let x = [1.0, 1.0];
    let (two, neg, one, zero) = (2 as c_int, -3 as c_int, 1 as c_int, 0 as c_int);
    let (alpha, beta) = (1.0, 0.0);
    unsafe {
        for (m, n, k, lda) in [
            (neg, two, two, two),
            (two, neg, two, two),
            (two, two, neg, two),
            (two, two, two, one),
        ] {
            let mut cm = [PAD; 4];
            dgemm_(
                &c(b'N'),
                &c(b'N'),
                &m,
                &n,
                &k,
                &alpha,
                a.as_ptr(),
                &lda,
                a.as_ptr(),
                &two,
                &beta,
                cm.as_mut_ptr(),
                &two,
            );
            assert_eq!(cm, [PAD; 4], "dgemm m={m} n={n} k={k} lda={lda}");
        }
        let mut cm = [PAD; 4];
        dgemm_(
            &c(b'Z'),
            &c(b'N'),
            &two,
            &two,
            &two,
            &alpha,
            a.as_ptr(),
            &two,
            a.as_ptr(),
            &two,
            &beta,
            cm.as_mut_ptr(),
            &two,
        );
        assert_eq!(cm, [PAD; 4], "dgemm with an unknown trans flag");
        for (m, inc) in [(neg, one), (two, zero)] {
            let mut y = [PAD; 2];
            dgemv_(
                &c(b'N'),
                &m,
                &two,
                &alpha,
                a.as_ptr(),
                &two,
                x.as_ptr(),
                &inc,
                &beta,
                y.as_mut_ptr(),
                &one,
            );
            assert_eq!(y, [PAD; 2], "dgemv m={m} incx={inc}");
            dsymv_(
                &c(b'L'),
                &m,
                &alpha,
                a.as_ptr(),
                &two,
                x.as_ptr(),
                &inc,
                &beta,
                y.as_mut_ptr(),
                &one,
            );
            assert_eq!(y, [PAD; 2], "dsymv n={m} incx={inc}");
        }
        let mut cm = [PAD; 4];
        dsyrk_(
            &c(b'L'),
            &c(b'N'),
            &neg,
            &two,
            &alpha,
            a.as_ptr(),
            &two,
            &beta,
            cm.as_mut_ptr(),
            &two,
        );
        dsyr2k_(
            &c(b'U'),
            &c(b'T'),
            &two,
            &two,
            &alpha,
            a.as_ptr(),
            &one,
            a.as_ptr(),
            &two,
            &beta,
            cm.as_mut_ptr(),
            &two,
        );
        dsyrk_(
            &c(b'Q'),
            &c(b'N'),
            &two,
            &two,
            &alpha,
            a.as_ptr(),
            &two,
            &beta,
            cm.as_mut_ptr(),
            &two,
        );
        assert_eq!(cm, [PAD; 4]);
    }
}
