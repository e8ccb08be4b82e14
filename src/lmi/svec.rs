//! Clarabel's PSD-cone vectorization: the upper triangle stacked by columns, off-diagonal
//! entries scaled by √2, so that `<svec(A), svec(B)> = trace(A B)`.
use faer::Mat;
use std::f64::consts::SQRT_2;

/// `n(n+1)/2`, the length of `svec` of an n × n matrix.
pub fn svec_len(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Position of entry (i, j), i ≤ j, in the svec of an n x n matrix.
pub fn svec_index(i: usize, j: usize) -> usize {
    debug_assert!(i <= j);
    j * (j + 1) / 2 + i
}

/// `svec` of the symmetric part of `m` (the upper triangle is read).
pub fn svec(m: faer::MatRef<'_, f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut v = Vec::with_capacity(svec_len(n));
    for j in 0..n {
        for i in 0..=j {
            v.push(if i == j { m[(i, j)] } else { SQRT_2 * m[(i, j)] });
        }
    }
    v
}

/// Inverse of [`svec`].
pub fn smat(v: &[f64], n: usize) -> Mat<f64> {
    assert_eq!(v.len(), svec_len(n));
    let mut m = Mat::zeros(n, n);
    for j in 0..n {
        for i in 0..=j {
            let x = v[svec_index(i, j)];
            let x = if i == j { x } else { x / SQRT_2 };
            m[(i, j)] = x;
            m[(j, i)] = x;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_inner_product() {
        let a = Mat::from_fn(4, 4, |i, j| ((i + 1) * (j + 1)) as f64 + if i == j { 0.5 } else { 0.0 });
        let b = Mat::from_fn(4, 4, |i, j| (i as f64 - j as f64).powi(2) - 1.0);
        assert_eq!(smat(&svec(a.as_ref()), 4), a);
        let tr: f64 = (0..4).map(|i| (&a * &b)[(i, i)]).sum();
        let ip: f64 = svec(a.as_ref()).iter().zip(svec(b.as_ref())).map(|(x, y)| x * y).sum();
        assert!((tr - ip).abs() < 1e-12);
        assert_eq!(svec_index(1, 2), 4);
        assert_eq!(svec(a.as_ref())[svec_index(0, 0)], a[(0, 0)]);
    }
}
