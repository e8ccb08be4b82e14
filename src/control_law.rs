//! Control-law arithmetic shared by the simulator's controller and the reference evaluation
//! that generated code is tested against, so both apply the same law: the PDC blend
//! (theory.md §3) and the rotor allocation (theory.md §2, thesis A.21–A.22).
use faer::Mat;
use faer::linalg::solvers::DenseSolveCore;

/// `u += sign · Σ_i h_i M_i v` with each `M_i` given by rows, accumulated in the order of the
/// generated code (per rule, per input, `acc = Σ_c M_i[r][c] v_c`).
pub fn blend(h: &[f64], mats: &[Vec<Vec<f64>>], v: &[f64], sign: f64, u: &mut [f64]) {
    for (hi, m) in h.iter().zip(mats) {
        for (ur, row) in u.iter_mut().zip(m) {
            let mut acc = 0.0;
            for (mc, vc) in row.iter().zip(v) {
                acc += mc * vc;
            }
            *ur += sign * hi * acc;
        }
    }
}

/// The inverse of a square mix matrix (rows: inputs, columns: squared speeds), or `None` when
/// it is singular.
pub fn mix_inverse(mix: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let n = mix.len();
    if mix.iter().any(|r| r.len() != n) {
        return None;
    }
    let inv = Mat::from_fn(n, n, |i, j| mix[i][j]).partial_piv_lu().inverse();
    let rows: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| inv[(i, j)]).collect()).collect();
    rows.iter().flatten().all(|v| v.is_finite()).then_some(rows)
}

/// The allocation (theory.md §2, A.22) on inputs in the chain's own order: clamp input `k` to
/// `[lo, hi]` for each `(k, lo, hi)`, `Ω² = inv · u`, negative squares clamped to 0, square
/// root, divided by `gain` with pre-compensation. Returns the speeds, the positions whose limit
/// clipped and the number of clamped rotors. The simulator and the reference for generated code
/// both use it.
pub fn allocate(
    inv: &[Vec<f64>],
    limits: &[(usize, f64, f64)],
    gain: Option<f64>,
    u: &[f64],
) -> (Vec<f64>, Vec<usize>, usize) {
    let mut uc = u.to_vec();
    let mut limited = Vec::new();
    for &(k, lo, hi) in limits {
        let v = uc[k].clamp(lo, hi);
        if v != uc[k] {
            limited.push(k);
        }
        uc[k] = v;
    }
    let mut clamped = 0;
    let speeds = inv
        .iter()
        .map(|row| {
            let mut sq = 0.0;
            for (c, v) in row.iter().zip(&uc) {
                sq += c * v;
            }
            if sq < 0.0 {
                clamped += 1;
                sq = 0.0;
            }
            let s = sq.sqrt();
            gain.map_or(s, |g| s / g)
        })
        .collect();
    (speeds, limited, clamped)
}
