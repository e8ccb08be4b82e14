//! A first-order actuator inside the design model (theory.md §11): the state is augmented
//! with the actuator outputs, `ξ = [x; u_a]`, and the design's input is the command `u_c`.
use super::sector::VertexModel;
use crate::spec::Actuator;
use faer::Mat;

/// `[A B; 0 −I/τ]` and `[0; (g/τ) I]`: the plant driven by `u_a`, and `τ u_a' = g u_c − u_a`
/// (theory.md §11). Used by the design model and by sweep-ts's evaluation plant.
pub fn augment(a: &Mat<f64>, b: &Mat<f64>, act: Actuator) -> (Mat<f64>, Mat<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let aa = Mat::from_fn(n + m, n + m, |i, j| match (i < n, j < n) {
        (true, true) => a[(i, j)],
        (true, false) => b[(i, j - n)],
        (false, false) if i == j => -1.0 / act.lag,
        _ => 0.0,
    });
    let ba = Mat::from_fn(
        n + m,
        m,
        |i, j| {
            if i >= n && i - n == j { act.gain / act.lag } else { 0.0 }
        },
    );
    (aa, ba)
}

/// One continuous vertex augmented in place: A and B as [`augment`], and the plant-row terms
/// `G` and `c` padded with zero actuator rows.
pub fn augment_vertex(r: &mut VertexModel, act: Actuator) {
    let n = r.a.nrows();
    let m = r.b.ncols();
    let (a, b) = augment(&r.a, &r.b, act);
    r.a = a;
    r.b = b;
    if let Some(g) = &r.g {
        r.g = Some(Mat::from_fn(
            n + m,
            g.ncols(),
            |i, j| if i < n { g[(i, j)] } else { 0.0 },
        ));
    }
    if let Some(c) = &mut r.c {
        c.resize(n + m, 0.0);
    }
}

/// Name of the actuator state of input `u`.
pub fn state_name(u: &str) -> String {
    Actuator::state_name(u)
}

/// The steady state of the lag under a constant command: `u_a = g u_c` (also under ZOH
/// sampling, whatever the period).
pub fn steady_output(act: Actuator, command: f64) -> f64 {
    act.gain * command
}

/// The exact sampled lag over a period `t` with the command held (ZOH):
/// `u_a(k+1) = e^{−t/τ} u_a(k) + g (1 − e^{−t/τ}) u_c(k)` — the estimator the controller runs.
pub fn sampled_step(act: Actuator, t: f64, output: f64, command: f64) -> f64 {
    let decay = (-t / act.lag).exp();
    decay * output + act.gain * (1.0 - decay) * command
}

/// The lag's derivative `(g u_c − u_a) / τ` (the continuous estimator).
pub fn derivative(act: Actuator, output: f64, command: f64) -> f64 {
    (act.gain * command - output) / act.lag
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::discretize;

    const ACT: Actuator = Actuator {
        lag: 0.2,
        gain: 0.9,
        in_design: true,
    };

    /// The double integrator `x'' = u_a` with the lag, against its closed form
    /// (theory.md §11): A = [0 1 0; 0 0 1; 0 0 −1/τ], B = [0; 0; g/τ].
    #[test]
    fn double_integrator_matches_its_closed_form() {
        let a = Mat::from_fn(2, 2, |i, j| if i == 0 && j == 1 { 1.0 } else { 0.0 });
        let b = Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 });
        let (aa, ba) = augment(&a, &b, ACT);
        let want_a = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -5.0]];
        let want_b = [0.0, 0.0, 4.5];
        for i in 0..3 {
            for (j, w) in want_a[i].iter().enumerate() {
                assert_eq!(aa[(i, j)], *w, "A[{i},{j}]");
            }
            assert_eq!(ba[(i, 0)], want_b[i], "B[{i}]");
        }
        // ZOH of the augmented model: the actuator row is the exact sampled lag, and the
        // position row is the closed-form response to a unit command from rest:
        // x(t) = g (t²/2 − τ t + τ² (1 − e^{−t/τ})).
        let t = 0.05;
        let (ad, bd) = discretize::zoh(&aa, &ba, t);
        let decay = (-t / ACT.lag).exp();
        assert!((ad[(2, 2)] - decay).abs() < 1e-12);
        assert!((bd[(2, 0)] - sampled_step(ACT, t, 0.0, 1.0)).abs() < 1e-12);
        let tau = ACT.lag;
        let x = ACT.gain * (t * t / 2.0 - tau * t + tau * tau * (1.0 - decay));
        assert!((bd[(0, 0)] - x).abs() < 1e-12, "{} vs {x}", bd[(0, 0)]);
        let v = ACT.gain * (t - tau * (1.0 - decay));
        assert!((bd[(1, 0)] - v).abs() < 1e-12, "{} vs {v}", bd[(1, 0)]);
    }

    #[test]
    fn the_sampled_lag_converges_to_its_steady_output() {
        let mut y = 0.0;
        for _ in 0..400 {
            y = sampled_step(ACT, 0.01, y, 2.0);
        }
        assert!((y - steady_output(ACT, 2.0)).abs() < 1e-6);
        assert_eq!(derivative(ACT, steady_output(ACT, 2.0), 2.0), 0.0);
    }
}
