//! Integrators of the closed loop between two events (a sample, a reference step, an output
//! time): the explicit and implicit error-controlled methods of the `diffsol` crate, and the
//! fixed-step RK4 tsfc used before them. Every method restarts at each event, because the
//! right-hand side may jump there (a held command changes); a method's failure is reported as
//! such, never as a divergence of the loop.
use crate::spec::{Integration, IntegratorChoice};
use diffsol::{NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod, OdeSolverStopReason, Vector};
use serde::Serialize;

type M = NalgebraMat<f64>;
type Lu = NalgebraLU<f64>;

/// The closed loop's right-hand side `dy = f(y)` (time enters through the held signals).
pub type Rhs<'f> = dyn Fn(&[f64], &mut [f64]) + 'f;

/// The method that ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Fixed-step classical Runge–Kutta with a step-doubling check.
    Rk4,
    /// Tsitouras 5(4), explicit, error-controlled.
    Tsit45,
    /// ESDIRK 3(4), L-stable, error-controlled, Newton on a finite-difference Jacobian.
    Esdirk34,
}

impl Method {
    /// Its name in specs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rk4 => "rk4",
            Method::Tsit45 => "tsit45",
            Method::Esdirk34 => "esdirk34",
        }
    }
}

/// `auto` picks the implicit method when the explicit one would need steps this many times
/// shorter than the scenario's `step` just to stay stable: `ρ(J) · step > STIFF_RATIO`, with
/// ρ(J) the spectral radius of the loop's Jacobian at the start. Tsit45's stability region
/// reaches about 3.5 on the negative real axis.
const STIFF_RATIO: f64 = 3.0;
/// RK4: accepted step-doubling estimate of the local error (relative to 1 + |y|), and at most
/// this many halvings of the scenario's step per interval.
const RK4_TOLERANCE: f64 = 1e-9;
const RK4_REFINE: u32 = 8;
/// An adaptive method that needs more steps than this in one interval has failed.
const MAX_STEPS_PER_INTERVAL: usize = 1_000_000;

/// What the integrator did over a run.
#[derive(Debug, Clone, Serialize)]
pub struct IntegrationInfo {
    /// The method that ran.
    pub method: Method,
    /// Why it ran (the scenario's choice, or `auto`'s stiffness test).
    pub chosen: String,
    /// The spectral radius of the loop's Jacobian at the start (1/s), when `auto` measured it.
    pub stiffness: Option<f64>,
    /// The tolerances (adaptive methods), relative and absolute.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// The scenario's step (s): RK4's step, the adaptive methods' first step.
    pub max_step: f64,
    /// Smallest step taken (s).
    pub min_step: f64,
    /// Steps taken.
    pub steps: usize,
    /// Steps rejected by the error test (adaptive methods).
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: usize,
    /// RK4 only: the largest step-doubling estimate of the local error (first step of every
    /// interval), relative to 1 + |state|.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_local_error: Option<f64>,
}

/// The integrator failed (not the loop): where and why.
#[derive(Debug, Clone)]
pub struct Failure {
    /// The method.
    pub method: Method,
    /// Start of the interval it could not cross (s).
    pub t: f64,
    /// The integrator's own message.
    pub message: String,
}

/// Advances the state across one interval between events.
pub trait Advance {
    /// Integrates `y` from `t0` to `t1` in place. On failure `y` holds the last state reached
    /// and the failure its time.
    fn advance(&mut self, y: &mut [f64], t0: f64, t1: f64) -> Result<(), Failure>;
    /// What it did so far.
    fn info(&self) -> IntegrationInfo;
}

/// Chooses the method (measuring the stiffness at `y0` for `auto`) and gives `body` an
/// integrator of `f` to run the whole loop with.
pub fn with_integrator<R>(
    f: &Rhs<'_>,
    y0: &[f64],
    settings: &Integration,
    step: f64,
    body: impl FnOnce(&mut dyn Advance) -> R,
) -> Result<R, Failure> {
    let (method, chosen, stiffness) = choose(f, y0, settings.method, step);
    let base = IntegrationInfo {
        method,
        chosen,
        stiffness,
        rtol: settings.rtol,
        atol: settings.atol,
        max_step: step,
        min_step: f64::INFINITY,
        steps: 0,
        rejected: 0,
        rhs_evaluations: 0,
        max_local_error: (method == Method::Rk4).then_some(0.0),
    };
    match method {
        Method::Rk4 => Ok(body(&mut Rk4::new(f, y0.len(), base))),
        Method::Tsit45 | Method::Esdirk34 => adaptive(f, y0.len(), base, body),
    }
}

fn choose(f: &Rhs<'_>, y0: &[f64], choice: IntegratorChoice, step: f64) -> (Method, String, Option<f64>) {
    match choice {
        IntegratorChoice::Rk4 => (Method::Rk4, "integrator = \"rk4\"".into(), None),
        IntegratorChoice::Tsit45 => (Method::Tsit45, "integrator = \"tsit45\"".into(), None),
        IntegratorChoice::Esdirk34 => (Method::Esdirk34, "integrator = \"esdirk34\"".into(), None),
        IntegratorChoice::Auto => {
            let rho = spectral_radius(f, y0);
            let stiff = !rho.is_finite() || rho * step > STIFF_RATIO;
            let why = format!(
                "auto: rho(J) * step = {:.3e} at the start {} {STIFF_RATIO}",
                rho * step,
                if stiff { ">" } else { "<=" }
            );
            let method = if stiff { Method::Esdirk34 } else { Method::Tsit45 };
            (method, why, Some(rho))
        }
    }
}

/// Spectral radius of the finite-difference Jacobian of `f` at `y` (∞ when it cannot be
/// computed, which makes `auto` choose the implicit method).
pub fn spectral_radius(f: &Rhs<'_>, y: &[f64]) -> f64 {
    let n = y.len();
    let (mut f0, mut f1, mut yp) = (vec![0.0; n], vec![0.0; n], y.to_vec());
    f(y, &mut f0);
    let mut jac = faer::Mat::<f64>::zeros(n, n);
    for j in 0..n {
        let h = f64::EPSILON.sqrt() * (1.0 + y[j].abs());
        yp[j] = y[j] + h;
        f(&yp, &mut f1);
        yp[j] = y[j];
        for i in 0..n {
            jac[(i, j)] = (f1[i] - f0[i]) / h;
        }
    }
    match crate::linalg::eigenvalues(jac.as_ref()) {
        Ok(ev) => ev.iter().map(|(re, im)| re.hypot(*im)).fold(0.0, f64::max),
        Err(_) => f64::INFINITY,
    }
}

/// `J(y) v` by a forward difference, the step scaled to `y` and `v` (diffsol's Newton
/// iteration needs only these products; it assembles the dense Jacobian from them).
fn jacobian_product(f: &Rhs<'_>, y: &[f64], v: &[f64], out: &mut [f64]) {
    let vn = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if vn == 0.0 {
        out.fill(0.0);
        return;
    }
    let yn = y.iter().map(|x| x * x).sum::<f64>().sqrt();
    let eps = f64::EPSILON.sqrt() * (1.0 + yn) / vn;
    let yp: Vec<f64> = y.iter().zip(v).map(|(a, b)| a + eps * b).collect();
    let mut fp = vec![0.0; y.len()];
    f(&yp, &mut fp);
    f(y, out);
    for (o, p) in out.iter_mut().zip(&fp) {
        *o = (p - *o) / eps;
    }
}

// The problem, its solver and the closures that step it share one borrow scope.
fn adaptive<R>(
    f: &Rhs<'_>,
    n: usize,
    base: IntegrationInfo,
    body: impl FnOnce(&mut dyn Advance) -> R,
) -> Result<R, Failure> {
    let fail = |message: String| Failure {
        method: base.method,
        t: 0.0,
        message,
    };
    let evals = std::cell::Cell::new(0usize);
    let counted = |y: &[f64], dy: &mut [f64]| {
        evals.set(evals.get() + 1);
        f(y, dy)
    };
    let mut problem = OdeBuilder::<M>::new()
        .rtol(base.rtol)
        .atol([base.atol])
        .h0(base.max_step)
        .rhs_implicit(
            |y, _p, _t, dy| counted(y, dy),
            |y, _p, _t, v, out| jacobian_product(&counted, y, v, out),
        )
        .init(|_p, _t, y| y.fill(0.0), n)
        .build()
        .map_err(|e| fail(e.to_string()))?;
    problem.ode_options.max_number_timesteps = usize::MAX;
    match base.method {
        Method::Esdirk34 => {
            let solver = problem.esdirk34::<Lu>().map_err(|e| fail(e.to_string()))?;
            Ok(body(&mut Adaptive::new(solver, &counted, &evals, base)))
        }
        _ => {
            let solver = problem.tsit45().map_err(|e| fail(e.to_string()))?;
            Ok(body(&mut Adaptive::new(solver, &counted, &evals, base)))
        }
    }
}

/// A diffsol solver restarted at every event.
struct Adaptive<'s, S, Eqn> {
    solver: S,
    f: &'s Rhs<'s>,
    evals: &'s std::cell::Cell<usize>,
    info: IntegrationInfo,
    equations: std::marker::PhantomData<Eqn>,
}

impl<'s, S, Eqn> Adaptive<'s, S, Eqn> {
    fn new(solver: S, f: &'s Rhs<'s>, evals: &'s std::cell::Cell<usize>, info: IntegrationInfo) -> Self {
        Adaptive {
            solver,
            f,
            evals,
            info,
            equations: std::marker::PhantomData,
        }
    }
}

impl<'a, 's, S, Eqn> Advance for Adaptive<'s, S, Eqn>
where
    Eqn: diffsol::OdeEquations<T = f64, V = diffsol::NalgebraVec<f64>> + 'a,
    S: OdeSolverMethod<'a, Eqn>,
{
    fn advance(&mut self, y: &mut [f64], t0: f64, t1: f64) -> Result<(), Failure> {
        let fail = |message: String| Failure {
            method: self.info.method,
            t: t0,
            message,
        };
        {
            // The first stage reuses dy from the last step: after an event it must be f(y).
            let st = self.solver.state_mut();
            let mut dy = vec![0.0; y.len()];
            (self.f)(y, &mut dy);
            for i in 0..y.len() {
                st.y.set_index(i, y[i]);
                st.dy.set_index(i, dy[i]);
            }
            *st.t = t0;
            if st.h.is_nan() || *st.h <= 0.0 || *st.h > t1 - t0 {
                *st.h = (t1 - t0).min(self.info.max_step);
            }
        }
        self.solver.set_stop_time(t1).map_err(|e| fail(e.to_string()))?;
        let start = self.solver.get_statistics().number_of_steps;
        let mut t_prev = t0;
        let outcome = loop {
            let reason = match self.solver.step() {
                Ok(r) => r,
                Err(e) => break Err(e.to_string()),
            };
            let t = self.solver.state().t;
            let stopped = matches!(reason, OdeSolverStopReason::TstopReached);
            // A step cut short to land on the event says nothing about the error control.
            if !stopped || t_prev == t0 {
                self.info.min_step = self.info.min_step.min(t - t_prev);
            }
            t_prev = t;
            if stopped {
                break Ok(());
            }
            if self.solver.get_statistics().number_of_steps - start > MAX_STEPS_PER_INTERVAL {
                break Err(format!("more than {MAX_STEPS_PER_INTERVAL} steps in one interval"));
            }
        };
        let st = self.solver.state();
        for (i, v) in y.iter_mut().enumerate() {
            *v = st.y.get_index(i);
        }
        let stats = self.solver.get_statistics();
        self.info.steps = stats.number_of_steps;
        self.info.rejected = stats.number_of_error_test_failures;
        outcome.map_err(|message| Failure {
            method: self.info.method,
            t: t_prev,
            message,
        })
    }

    fn info(&self) -> IntegrationInfo {
        IntegrationInfo {
            rhs_evaluations: self.evals.get(),
            ..self.info.clone()
        }
    }
}

/// Fixed-step RK4: on the first step of each interval a step-doubling estimate
/// `|y_h − y_{h/2,h/2}| / 15` halves the interval's step while it exceeds `RK4_TOLERANCE`
/// (down to step / 2^RK4_REFINE).
struct Rk4<'f, 'g> {
    f: &'f Rhs<'g>,
    info: IntegrationInfo,
    k: [Vec<f64>; 5],
    y_half: Vec<f64>,
    y_full: Vec<f64>,
}

impl<'f, 'g> Rk4<'f, 'g> {
    fn new(f: &'f Rhs<'g>, n: usize, info: IntegrationInfo) -> Self {
        Rk4 {
            f,
            info,
            k: std::array::from_fn(|_| vec![0.0; n]),
            y_half: vec![0.0; n],
            y_full: vec![0.0; n],
        }
    }
}

/// One RK4 step of `f`, counted in `evals`.
fn counted_rk4(f: &Rhs<'_>, y: &mut [f64], h: f64, k: &mut [Vec<f64>; 5], evals: &mut usize) {
    rk4_step(&mut |y, dy| f(y, dy), y, h, k);
    *evals += 4;
}

impl Advance for Rk4<'_, '_> {
    fn advance(&mut self, y: &mut [f64], t0: f64, t1: f64) -> Result<(), Failure> {
        let dt = t1 - t0;
        let mut n = (dt / self.info.max_step - 1e-9).ceil().max(1.0) as usize;
        let mut refinements = 0;
        let h = loop {
            let h = dt / n as f64;
            let evals = &mut self.info.rhs_evaluations;
            self.y_full.copy_from_slice(y);
            counted_rk4(self.f, &mut self.y_full, h, &mut self.k, evals);
            self.y_half.copy_from_slice(y);
            counted_rk4(self.f, &mut self.y_half, 0.5 * h, &mut self.k, evals);
            counted_rk4(self.f, &mut self.y_half, 0.5 * h, &mut self.k, evals);
            let err = self
                .y_full
                .iter()
                .zip(&self.y_half)
                .map(|(a, b)| (a - b).abs() / 15.0 / (1.0 + b.abs()))
                .fold(0.0, f64::max);
            if err <= RK4_TOLERANCE || refinements == RK4_REFINE || !err.is_finite() {
                self.info.min_step = self.info.min_step.min(h);
                self.info.max_local_error = self.info.max_local_error.map(|e| e.max(err));
                break h;
            }
            n *= 2;
            refinements += 1;
        };
        y.copy_from_slice(&self.y_half);
        self.info.steps += 1;
        for _ in 1..n {
            counted_rk4(self.f, y, h, &mut self.k, &mut self.info.rhs_evaluations);
            self.info.steps += 1;
        }
        Ok(())
    }

    fn info(&self) -> IntegrationInfo {
        self.info.clone()
    }
}

/// One classical Runge–Kutta step of `y' = f(y)` in place; `k` is scratch (five vectors of
/// `y.len()`).
pub fn rk4_step(f: &mut dyn FnMut(&[f64], &mut [f64]), y: &mut [f64], h: f64, k: &mut [Vec<f64>; 5]) {
    let n = y.len();
    let [k1, k2, k3, k4, tmp] = k;
    f(y, k1);
    for i in 0..n {
        tmp[i] = y[i] + 0.5 * h * k1[i];
    }
    f(tmp, k2);
    for i in 0..n {
        tmp[i] = y[i] + 0.5 * h * k2[i];
    }
    f(tmp, k3);
    for i in 0..n {
        tmp[i] = y[i] + h * k3[i];
    }
    f(tmp, k4);
    for i in 0..n {
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(method: IntegratorChoice, rtol: f64) -> Integration {
        Integration {
            method,
            rtol,
            atol: rtol * 1e-3,
        }
    }

    /// y1' = −y1, y2' = −1e5 (y2 − y1): eigenvalues −1 and −1e5, closed form
    /// y1 = e^{−t}, y2 = c e^{−t} + (y2(0) − c) e^{−1e5 t}, c = 1e5 / (1e5 − 1).
    fn stiff(y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0];
        dy[1] = -1e5 * (y[1] - y[0]);
    }

    fn run(choice: IntegratorChoice, rtol: f64, events: usize) -> (Vec<f64>, IntegrationInfo) {
        let mut y = vec![1.0, 0.0];
        let info = with_integrator(&stiff, &y.clone(), &settings(choice, rtol), 1e-3, |adv| {
            for k in 0..events {
                let (t0, t1) = (k as f64 * 5.0 / events as f64, (k + 1) as f64 * 5.0 / events as f64);
                adv.advance(&mut y, t0, t1).unwrap();
            }
            adv.info()
        })
        .unwrap();
        (y, info)
    }

    #[test]
    fn a_stiff_linear_system_is_integrated_to_its_tolerance_in_few_steps() {
        let (y, info) = run(IntegratorChoice::Auto, 1e-8, 50);
        assert_eq!(info.method, Method::Esdirk34, "{}", info.chosen);
        let c = 1e5 / (1e5 - 1.0);
        let exact = [(-5.0f64).exp(), c * (-5.0f64).exp()];
        for i in 0..2 {
            assert!((y[i] - exact[i]).abs() < 1e-7, "y{i} = {} vs {}", y[i], exact[i]);
        }
        // An explicit method would need more than 5 / (3.5e-5) ≈ 143,000 steps to stay stable.
        assert!(info.steps < 3_000, "{} steps", info.steps);
    }

    #[test]
    fn the_explicit_method_runs_a_non_stiff_system_and_meets_its_tolerance() {
        let slow = |y: &[f64], dy: &mut [f64]| {
            dy[0] = y[1];
            dy[1] = -y[0];
        };
        let mut y = vec![1.0, 0.0];
        let info = with_integrator(
            &slow,
            &y.clone(),
            &settings(IntegratorChoice::Auto, 1e-9),
            1e-3,
            |adv| {
                for k in 0..100 {
                    adv.advance(&mut y, k as f64 * 0.1, (k + 1) as f64 * 0.1).unwrap();
                }
                adv.info()
            },
        )
        .unwrap();
        assert_eq!(info.method, Method::Tsit45, "{}", info.chosen);
        assert!(
            (y[0] - 10f64.cos()).abs() < 1e-7 && (y[1] + 10f64.sin()).abs() < 1e-7,
            "{y:?}"
        );
    }

    #[test]
    fn tightening_the_tolerance_tightens_the_error() {
        let c = 1e5 / (1e5 - 1.0);
        let err = |rtol| {
            let (y, _) = run(IntegratorChoice::Esdirk34, rtol, 10);
            (y[1] - c * (-5.0f64).exp()).abs()
        };
        let (loose, tight) = (err(1e-4), err(1e-9));
        assert!(tight < loose && tight < 1e-8, "{loose:e} vs {tight:e}");
    }

    #[test]
    fn rk4_is_kept_and_reports_its_steps() {
        let (_, info) = run(IntegratorChoice::Rk4, 1e-6, 10);
        assert_eq!(info.method, Method::Rk4);
        assert!(info.steps > 0 && info.rhs_evaluations >= 4 * info.steps);
    }
}
