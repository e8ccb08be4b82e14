//! What a design claims, as plain numbers: the vertex models, the gains, the certificate and
//! the condition's own parameters. The verifier reads nothing else — not the theorem objects
//! that built the SDP, not the solver's report — so a claim can come from `synth` or from a
//! results file written elsewhere. (A leaf beside the certificate: theorems say what they
//! claim, `verify` checks it, results files store it.)
use super::Lyapunov;
use crate::spec::Relaxation;
use faer::Mat;

/// The condition a design claims to satisfy, with the parameters that condition needs.
#[derive(Debug, Clone)]
pub enum Claimed {
    /// Theorem 1 (theory.md §4): continuous time, `V = x' X⁻¹ x`, double sum by `relaxation`.
    Quadratic {
        /// How the double sum is split into vertex conditions.
        relaxation: Relaxation,
        /// The guaranteed decay rate: `V̇ ≤ −2α V` (0: plain stability; theory.md §10).
        alpha: f64,
        /// Limits on the invariant ellipsoid `{e' X⁻¹ e ≤ 1}` (constrained designs).
        ellipsoid: Option<EllipsoidLimits>,
    },
    /// Theorem 3 (theory.md §5): Theorem 1 (Tanaka–Wang split) plus the local poles in the
    /// disk of this center and radius in the s-plane.
    DRegion {
        /// The disk's center (negative).
        center: f64,
        /// The disk's radius.
        radius: f64,
        /// The guaranteed decay rate of the Theorem 1 part (0: none).
        alpha: f64,
        /// Limits on the invariant ellipsoid `{e' X⁻¹ e ≤ 1}` (constrained designs).
        ellipsoid: Option<EllipsoidLimits>,
    },
    /// Theorem 4 (theory.md §6): discrete time, `V = x' Q(h)⁻¹ x`, decay λ of the certificate.
    Pdlf {
        /// How the double sum is split into vertex conditions.
        relaxation: Relaxation,
        /// Limits on every ellipsoid `{e' Q_i⁻¹ e ≤ 1}` (constrained designs).
        ellipsoid: Option<EllipsoidLimits>,
    },
    /// Theorem 5 (theory.md §7): discrete time, the cost bound `γ` of the certificate.
    Mpc(MpcClaim),
}

/// What a constrained design claims of its invariant ellipsoid `E = {e : e' X⁻¹ e ≤ 1}`
/// (theory.md §10), in design-model coordinates (error from the reference).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EllipsoidLimits {
    /// `(state k, d)`: `|e_k| ≤ d` on E (E inside that face of the premise box).
    pub faces: Vec<(usize, f64)>,
    /// `(input j, d)`: the feedback part of input j stays within `±d` on E, for every rule's
    /// gain (d is the room between the feedforward and the nearer limit).
    pub input_room: Vec<(usize, f64)>,
    /// Errors that must lie in E (required initial errors or reference steps).
    pub required: Vec<Vec<f64>>,
}

impl EllipsoidLimits {
    /// Shapes and finiteness against `n` states and `m` inputs.
    pub fn check(&self, n: usize, m: usize) -> Result<(), String> {
        for &(k, d) in &self.faces {
            if k >= n || !(d.is_finite() && d > 0.0) {
                return Err(format!(
                    "ellipsoid face on state {k} with half-width {d}: expected a state index below {n} and a finite d > 0"
                ));
            }
        }
        for &(j, d) in &self.input_room {
            if j >= m || !(d.is_finite() && d > 0.0) {
                return Err(format!(
                    "ellipsoid input room {d} on input {j}: expected an input index below {m} and a finite room > 0"
                ));
            }
        }
        if let Some(e) = self
            .required
            .iter()
            .find(|e| e.len() != n || e.iter().any(|v| !v.is_finite()))
        {
            return Err(format!(
                "a required error has {} entries, expected {n} finite ones",
                e.len()
            ));
        }
        Ok(())
    }
}

/// The quantities a Theorem 5 design is verified against.
#[derive(Debug, Clone)]
pub struct MpcClaim {
    /// State weight Q.
    pub q: Mat<f64>,
    /// Input weight R.
    pub r: Mat<f64>,
    /// The design state.
    pub x0: Vec<f64>,
    /// Symmetric bound on the feedback part of each input.
    pub u_max: Option<Vec<f64>>,
    /// `(state index, name, bound)`: `|x_k(k+1)| ≤ bound` on the invariant ellipsoid.
    pub output_bounds: Vec<(usize, String, f64)>,
}

/// A design's claim: everything verification needs.
#[derive(Debug, Clone)]
pub struct Claim {
    /// `A_i` per rule.
    pub a: Vec<Mat<f64>>,
    /// `B_i` per rule.
    pub b: Vec<Mat<f64>>,
    /// `K_i` per rule, for `u = −Σ h_i K_i x`.
    pub gains: Vec<Mat<f64>>,
    /// The Lyapunov certificate.
    pub lyapunov: Lyapunov,
    /// The condition and its parameters.
    pub condition: Claimed,
}

impl Claim {
    /// States, inputs and rules.
    pub fn dims(&self) -> (usize, usize, usize) {
        let n = self.a.first().map_or(0, |a| a.nrows());
        let m = self.b.first().map_or(0, |b| b.ncols());
        (n, m, self.a.len())
    }

    /// Whether the time axis is discrete (Theorems 4 and 5).
    pub fn discrete(&self) -> bool {
        matches!(self.condition, Claimed::Pdlf { .. } | Claimed::Mpc(_))
    }

    /// Every matrix of the claim has the shape the states, inputs and rules imply, every
    /// number is finite, and the certificate is of the condition's kind; otherwise what is
    /// wrong, naming the rule and matrix.
    pub fn check_consistent(&self) -> Result<(), String> {
        let (n, m, r) = self.dims();
        if n == 0 || m == 0 || r == 0 {
            return Err(format!(
                "{n} states, {m} inputs, {r} rules: expected at least one of each"
            ));
        }
        if self.b.len() != r || self.gains.len() != r {
            return Err(format!(
                "{r} A matrices, {} B and {} gains: expected one of each per rule",
                self.b.len(),
                self.gains.len()
            ));
        }
        for i in 0..r {
            let at = |what: &str, e: String| format!("rule {}: {what} {e}", i + 1);
            shape(&self.a[i], n, n).map_err(|e| at("A", e))?;
            shape(&self.b[i], n, m).map_err(|e| at("B", e))?;
            shape(&self.gains[i], m, n).map_err(|e| at("K", e))?;
        }
        match (&self.condition, &self.lyapunov) {
            (
                Claimed::Quadratic { alpha, ellipsoid, .. } | Claimed::DRegion { alpha, ellipsoid, .. },
                Lyapunov::Quadratic { x },
            ) => {
                shape(x, n, n).map_err(|e| format!("X {e}"))?;
                if !(alpha.is_finite() && *alpha >= 0.0) {
                    return Err(format!("alpha = {alpha}, expected a finite value >= 0"));
                }
                ellipsoid.as_ref().map_or(Ok(()), |e| e.check(n, m))
            }
            (Claimed::Pdlf { ellipsoid, .. }, Lyapunov::Pdlf { q, u, lambda }) => {
                if q.len() != 1 && q.len() != r {
                    return Err(format!("{} Q matrices, expected 1 (common Q) or {r}", q.len()));
                }
                if let Some(e) = ellipsoid {
                    e.check(n, m)?;
                }
                for (k, qk) in q.iter().enumerate() {
                    shape(qk, n, n).map_err(|e| format!("Q{} {e}", k + 1))?;
                }
                shape(u, n, n).map_err(|e| format!("U {e}"))?;
                finite_in(*lambda, "lambda", 0.0, 1.0)
            }
            (Claimed::Mpc(c), Lyapunov::Mpc { x, gamma, .. }) => {
                shape(x, n, n).map_err(|e| format!("X {e}"))?;
                shape(&c.q, n, n).map_err(|e| format!("the weight Q {e}"))?;
                shape(&c.r, m, m).map_err(|e| format!("the weight R {e}"))?;
                if c.x0.len() != n || c.x0.iter().any(|v| !v.is_finite()) {
                    return Err(format!("x0 has {} entries, expected {n} finite ones", c.x0.len()));
                }
                if c.u_max.as_ref().is_some_and(|u| u.len() != m) {
                    return Err(format!("the input bound has the wrong length, expected {m}"));
                }
                if c.output_bounds.iter().any(|b| b.0 >= n) {
                    return Err("an output bound names a state outside the model".into());
                }
                finite_in(*gamma, "gamma", 0.0, f64::INFINITY)
            }
            (c, l) => Err(format!(
                "{} needs its own certificate, got {}",
                condition_name(c),
                kind_name(l)
            )),
        }
    }
}

fn condition_name(c: &Claimed) -> &'static str {
    match c {
        Claimed::Quadratic { .. } => "Theorem 1",
        Claimed::DRegion { .. } => "Theorem 3",
        Claimed::Pdlf { .. } => "Theorem 4",
        Claimed::Mpc(_) => "Theorem 5",
    }
}

fn kind_name(l: &Lyapunov) -> &'static str {
    match l {
        Lyapunov::Quadratic { .. } => "a quadratic one",
        Lyapunov::Pdlf { .. } => "a PDLF one",
        Lyapunov::Mpc { .. } => "an MPC one",
    }
}

fn shape(m: &Mat<f64>, rows: usize, cols: usize) -> Result<(), String> {
    if (m.nrows(), m.ncols()) != (rows, cols) {
        return Err(format!("is {}×{}, expected {rows}×{cols}", m.nrows(), m.ncols()));
    }
    if !(0..rows).all(|i| (0..cols).all(|j| m[(i, j)].is_finite())) {
        return Err("has a non-finite entry".into());
    }
    Ok(())
}

/// `lo < v ≤ hi` and finite.
fn finite_in(v: f64, what: &str, lo: f64, hi: f64) -> Result<(), String> {
    if v.is_finite() && v > lo && v <= hi {
        Ok(())
    } else {
        Err(format!("{what} = {v}, expected a finite value in ({lo}, {hi}]"))
    }
}
