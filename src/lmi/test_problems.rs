//! Small LMI problems with known answers, shared by the solvers' unit tests.
use super::{AffineMat, LmiProblem, VarId};
use faer::Mat;

/// min t  s.t.  [[t, 1], [1, t]] ⪰ 0  (eigenvalues t ± 1): optimum t = 1.
pub fn tiny() -> LmiProblem {
    let mut p = LmiProblem::new();
    let t = p.scalar("t");
    let one = AffineMat::constant(Mat::identity(1, 1));
    p.require_psd(
        "lmi",
        AffineMat::block(&[vec![p.var(t), one.clone()], vec![one, p.var(t)]]),
    );
    p.minimize_scalar(t, 1.0);
    p
}

/// An `n × n` stable chain: diagonal −1, −2, …, `coupling` on the superdiagonal.
pub fn stable_chain(n: usize, coupling: f64) -> Mat<f64> {
    Mat::from_fn(n, n, |i, j| {
        if i == j {
            -1.0 - i as f64
        } else if j == i + 1 {
            coupling
        } else {
            0.0
        }
    })
}

/// Lyapunov LMIs `X ⪰ I`, `A X + X A' ⪯ −I`; with `bounded`, also `X ⪯ t I` and min t.
/// Feasible iff A is Hurwitz.
pub fn lyapunov(a: &Mat<f64>, bounded: bool) -> (LmiProblem, VarId) {
    let n = a.nrows();
    let mut p = LmiProblem::new();
    let x = p.symmetric("X", n);
    p.require_psd(
        "X >= I",
        p.var(x).plus_const(&(Mat::<f64>::identity(n, n) * faer::Scale(-1.0))),
    );
    p.require_nsd("AX + XA' <= -I", p.var(x).lmul(a).he().plus_const(&Mat::identity(n, n)));
    if bounded {
        let t = p.scalar("t");
        p.require_psd("tI - X", p.var(x).scale_by(-1.0).plus(&p.var(t).times_identity(n)));
        p.minimize_scalar(t, 1.0);
    }
    (p, x)
}

/// The certified-step shape of theory.md §10 in one dimension: min τ subject to
/// `[τ, 1; 1, s] ⪰ 0` (τ ≥ 1/s), a face `25 − s ≥ 0` and a size cap `cap − s ≥ 0`:
/// optimum s = 25, τ = 1/25 whatever the (inactive) cap.
pub fn capped_step(cap: f64) -> LmiProblem {
    let mut p = LmiProblem::new();
    let s = p.scalar("s");
    let tau = p.scalar("tau");
    let one = AffineMat::constant(Mat::identity(1, 1));
    let konst = |v: f64| AffineMat::constant(Mat::from_fn(1, 1, |_, _| v));
    p.require_psd(
        "step",
        AffineMat::block(&[vec![p.var(tau), one.clone()], vec![one, p.var(s)]]),
    );
    p.require_psd("face", konst(25.0).minus(&p.var(s)));
    p.require_psd("cap", konst(cap).minus(&p.var(s)));
    p.minimize_scalar(tau, 1.0);
    p
}

/// A Tanaka–Wang-shaped problem large enough for [`crate::lmi::ipm`]'s parallel iterations:
/// `rules` random 6-state, 2-input vertices `(A_i, B_i)`, a common `X ⪰ I`, gains `M_i`
/// and, for every pair `i ≤ j`, `He(A_i X + B_i M_j + A_j X + B_j M_i) ⪯ −I` (one condition
/// per vertex for `i = j`), with `X ⪯ t I` and min t. Deterministic in `seed`; whether it is
/// feasible does not matter to the tests that use it.
pub fn random_pairs(rules: usize, seed: u64) -> LmiProblem {
    let (n, m) = (6, 2);
    let mut state = seed;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut random = |rows: usize, cols: usize, shift: f64| {
        Mat::from_fn(rows, cols, |i, j| 2.0 * next() - 1.0 - if i == j { shift } else { 0.0 })
    };
    let vertices: Vec<(Mat<f64>, Mat<f64>)> = (0..rules).map(|_| (random(n, n, 1.5), random(n, m, 0.0))).collect();
    let mut p = LmiProblem::new();
    let x = p.symmetric("X", n);
    let gains: Vec<VarId> = (0..rules).map(|i| p.full(&format!("M{i}"), m, n)).collect();
    let t = p.scalar("t");
    let identity = Mat::<f64>::identity(n, n);
    p.require_psd("X >= I", p.var(x).plus_const(&(&identity * faer::Scale(-1.0))));
    p.require_psd("tI - X", p.var(x).scale_by(-1.0).plus(&p.var(t).times_identity(n)));
    let closed = |p: &LmiProblem, i: usize, j: usize| {
        let (a, b) = &vertices[i];
        p.var(x).lmul(a).plus(&p.var(gains[j]).lmul(b))
    };
    for i in 0..rules {
        for j in i..rules {
            let sum = closed(&p, i, j).plus(&closed(&p, j, i)).he();
            p.require_nsd(format!("pair {i} {j}"), sum.plus_const(&identity));
        }
    }
    p.minimize_scalar(t, 1.0);
    p
}
