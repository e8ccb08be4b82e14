//! The embedded control law (thesis Algorithm 1) as data read from a results file, and tsfc's
//! own evaluation of it — the reference the generated C and Rust are tested against.
//!
//! Per step: premises `z_j(x, w, s)` clamped to `[lo_j, hi_j]`; memberships
//! `w_j = (z_j − lo_j)/(hi_j − lo_j)`, rule weights `h_i = Π_j (w_j | 1 − w_j)` (theory.md §1);
//! `u = −Σ h_i K_i [x − x_ref; ξ] + Σ h_i Γ_i w + u_ff`, clamped to the input bounds; then the
//! integral update `ξ += T (y − r)` (theory.md §3).
use crate::control_law::blend;
use crate::error::{Result, TsfcError};
use crate::expr::tree::{self as expr, Node};
use crate::results::{DesignResult, Verdict};
use indexmap::IndexMap;

/// A premise as the generated code evaluates it.
#[derive(Debug, Clone)]
pub struct Premise {
    /// Its name.
    pub name: String,
    /// Its expression as written.
    pub text: String,
    /// Its parsed tree.
    pub node: Node,
    /// Lower bound of its box.
    pub lo: f64,
    /// Upper bound of its box.
    pub hi: f64,
}

/// The law of one verified design, read from a results file: what generated code implements
/// and what the tests evaluate it against.
#[derive(Debug, Clone)]
pub struct PdcLaw {
    /// The design's name.
    pub design: String,
    /// Its theorem.
    pub theorem: crate::spec::Theorem,
    /// Its subsystem.
    pub subsystem: String,
    /// Sampling period (discrete designs, or the host period given for a continuous one).
    pub period: Option<f64>,
    /// Whether the design is continuous-time.
    pub continuous: bool,
    /// Plant states of the design model (the controller's `x`).
    pub states: Vec<String>,
    /// Positions in `states` of the outputs with integral action.
    pub integral: Vec<usize>,
    /// The actuator in the design model (theory.md §11): the law's memory starts with its
    /// estimated outputs, advanced by the exact sampled lag on the command.
    pub actuator: Option<crate::results::LagInfo>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Measured external inputs (`w`), compensated by Γ.
    pub external: Vec<String>,
    /// Other signals the premises read (`s`), e.g. the attitude angles for the altitude.
    pub signals: Vec<String>,
    /// The premises.
    pub premises: Vec<Premise>,
    /// `K_i`: rules × inputs × (states + integral states).
    pub gains: Vec<Vec<Vec<f64>>>,
    /// `Γ_i`: rules × inputs × external.
    pub gammas: Option<Vec<Vec<Vec<f64>>>>,
    /// Feedforward per input.
    pub feedforward: Vec<f64>,
    /// Bounds `[lo, hi]` on each input, if the design has them.
    pub input_bounds: Option<Vec<[f64; 2]>>,
    /// The verification's worst relative margin (for the provenance header).
    pub worst_relative_margin: f64,
    /// Its strict tolerance.
    pub relative_tolerance: f64,
    /// Its non-strict tolerance.
    pub psd_tolerance: f64,
    /// Each rule's corner, as text for the header.
    pub corners: Vec<String>,
    /// The certified region (theory.md §9) as header lines, recomputed from the file.
    pub region: Vec<String>,
    /// Notes for the header (e.g. a host period that does not apply to this design).
    pub notes: Vec<String>,
}

/// A bound far outside any physical input, standing for "unbounded" in the generated
/// `U_LO`/`U_HI` arrays (finite in f32 too).
pub(super) const UNBOUNDED: f64 = 1e30;

/// The design's own bounds on its total input: the MPC's `input_bounds`, or a constrained
/// design's (inputs it does not bound get ±[`UNBOUNDED`]); `None` when it has none.
fn design_bounds(r: &DesignResult) -> Option<Vec<[f64; 2]>> {
    if let Some(b) = r.mpc.as_ref().and_then(|m| m.input_bounds.clone()) {
        return Some(b);
    }
    let c = r.constraints.as_ref().filter(|c| !c.input_bounds.is_empty())?;
    Some(
        r.inputs
            .iter()
            .map(|u| {
                c.input_bounds
                    .iter()
                    .find(|b| b.input == *u)
                    .map_or([-UNBOUNDED, UNBOUNDED], |b| b.bounds)
            })
            .collect(),
    )
}

/// Refuses a design that the results file does not state verified.
pub fn require_verified(r: &DesignResult) -> Result<()> {
    if r.verdict != Verdict::Feasible || !r.verification.as_ref().is_some_and(|v| v.passed) {
        return Err(TsfcError::Refused(format!(
            "design '{}': verdict '{}': only verified designs are turned into code",
            r.name,
            r.verdict.as_str()
        )));
    }
    Ok(())
}

impl PdcLaw {
    /// The law of a verified design. `feedforward` overrides per input (else the MPC design's
    /// own, else 0); `period` is required for a continuous design with integral action (the
    /// host's integration step for ξ).
    // Length: reading and checking every part of a results design the law needs, field by field.
    pub fn from_result(
        r: &DesignResult,
        parameters: &IndexMap<String, f64>,
        feedforward: &[(String, f64)],
        period: Option<f64>,
    ) -> Result<Self> {
        let refuse = |m: String| TsfcError::Refused(format!("design '{}': {m}", r.name));
        require_verified(r)?;
        let ni = r.model.integral_outputs.len();
        let na = r.model.actuator.map_or(0, |_| r.inputs.len());
        let states: Vec<String> = r.states[..r.states.len() - ni - na].to_vec();
        let integral = r
            .model
            .integral_outputs
            .iter()
            .map(|o| {
                states.iter().position(|s| s == o).ok_or_else(|| TsfcError::Results {
                    file: "results".into(),
                    message: format!("design '{}': integral output '{o}' is not a state", r.name),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let continuous = r.period.is_none();
        let period = r.period.or(period);
        if continuous && ni + na > 0 && period.is_none() {
            return Err(TsfcError::Usage(format!(
                "design '{}' is continuous with {}: give --period T (the step at which the generated code advances it)",
                r.name,
                if ni > 0 {
                    "integral action"
                } else {
                    "the actuator in its model"
                }
            )));
        }
        let external: Vec<String> = r.compensation.as_ref().map(|c| c.external.clone()).unwrap_or_default();
        let mut premises = Vec::new();
        let mut signals = Vec::new();
        for p in &r.premises {
            let node = expr::parse(&p.expr)
                .map_err(|m| {
                    TsfcError::Usage(format!("design '{}', premise '{}' = '{}': {m}", r.name, p.name, p.expr))
                })?
                .substitute(&|n| parameters.get(n).copied());
            let mut vs = Vec::new();
            node.vars(&mut vs);
            for v in vs {
                if !states.contains(&v) && !external.contains(&v) && !signals.contains(&v) {
                    signals.push(v);
                }
            }
            premises.push(Premise {
                name: p.name.clone(),
                text: p.expr.clone(),
                node,
                lo: p.bounds[0],
                hi: p.bounds[1],
            });
        }
        if premises.is_empty() && r.rules.len() > 1 {
            return Err(TsfcError::Usage(format!(
                "design '{}' is on {} explicit vertices without premises: its memberships are not modeled, so no control law can be generated",
                r.name,
                r.rules.len()
            )));
        }
        let gains = r
            .rules
            .iter()
            .map(|rule| rule.k.clone())
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| refuse("a verified design without gains".into()))?;
        let gammas = r
            .compensation
            .as_ref()
            .map(|c| c.rules.iter().map(|g| g.gamma.clone()).collect());
        let mut ff = r.feedforward();
        // Overrides for inputs this design does not drive belong to another design.
        for (name, v) in feedforward {
            if let Some(k) = r.inputs.iter().position(|u| u == name) {
                ff[k] = *v;
            }
        }
        let v = r.verification.as_ref().expect("checked");
        let corners = r
            .rules
            .iter()
            .map(|rule| {
                let c: Vec<String> = rule.corner_side.iter().map(|(p, side)| format!("{p}={side}")).collect();
                format!(
                    "rule {}: {}",
                    rule.index,
                    if c.is_empty() { "-".into() } else { c.join(", ") }
                )
            })
            .collect();
        Ok(PdcLaw {
            design: r.name.clone(),
            theorem: r.theorem,
            subsystem: r.subsystem.clone(),
            period,
            continuous,
            states,
            integral,
            actuator: r.model.actuator,
            inputs: r.inputs.clone(),
            external,
            signals,
            premises,
            gains,
            gammas,
            feedforward: ff,
            input_bounds: design_bounds(r),
            worst_relative_margin: v.worst_relative_margin,
            relative_tolerance: v.relative_tolerance,
            psd_tolerance: v.psd_tolerance,
            corners,
            region: Vec::new(),
            notes: Vec::new(),
        })
    }

    /// Number of rules.
    pub fn n_rules(&self) -> usize {
        self.gains.len()
    }

    /// Premise values for the given `x`, `w`, `s` (unclamped).
    pub fn premise_values(&self, x: &[f64], w: &[f64], s: &[f64]) -> Vec<f64> {
        let lookup = |n: &str| -> f64 {
            if let Some(i) = self.states.iter().position(|v| v == n) {
                x[i]
            } else if let Some(i) = self.external.iter().position(|v| v == n) {
                w[i]
            } else {
                self.signals.iter().position(|v| v == n).map_or(f64::NAN, |i| s[i])
            }
        };
        self.premises.iter().map(|p| p.node.eval(&lookup)).collect()
    }

    /// Rule weights of the clamped premises (theory.md §1; the generated code multiplies in
    /// the same order).
    pub fn weights(&self, z: &[f64]) -> Vec<f64> {
        let bounds: Vec<crate::model::PremiseBounds> = self
            .premises
            .iter()
            .map(|p| crate::model::PremiseBounds {
                name: p.name.clone(),
                expr: p.text.clone(),
                lo: p.lo,
                hi: p.hi,
            })
            .collect();
        crate::model::sector::memberships(&bounds, z)
    }

    /// Length of the law's memory: actuator estimates, then integral states.
    pub fn n_memory(&self) -> usize {
        self.n_actuator() + self.integral.len()
    }

    /// Number of actuator estimates (0 unless the actuator is in the design model).
    pub fn n_actuator(&self) -> usize {
        self.actuator.map_or(0, |_| self.inputs.len())
    }

    /// The memory a controller starts with: estimates at the steady state of the feedforward
    /// (`g u_ff`, the hover thrust for the altitude), integral states 0.
    pub fn initial_memory(&self) -> Vec<f64> {
        let mut m = vec![0.0; self.n_memory()];
        if let Some(a) = self.actuator {
            for (k, f) in self.feedforward.iter().enumerate() {
                m[k] = a.gain * f;
            }
        }
        m
    }

    /// `e^{−T/τ}`, the sampled lag's decay per step (theory.md §11).
    pub fn actuator_decay(&self) -> Option<f64> {
        Some((-self.period? / self.actuator?.lag).exp())
    }

    /// One control step: returns `u` and whether a bound clipped it; advances the memory
    /// `xi = [û_a; ξ]`.
    pub fn step(&self, x: &[f64], w: &[f64], s: &[f64], r: &[f64], xi: &mut [f64]) -> (Vec<f64>, bool) {
        // A NaN premise becomes its box midpoint, as in the generated code (which counts it).
        let z: Vec<f64> = self
            .premise_values(x, w, s)
            .iter()
            .zip(&self.premises)
            .map(|(v, p)| if v.is_nan() { 0.5 * (p.lo + p.hi) } else { *v })
            .collect();
        let h = self.weights(&z);
        let na = self.n_actuator();
        let mut e: Vec<f64> = x.iter().zip(r).map(|(a, b)| a - b).collect();
        if let Some(a) = self.actuator {
            // At the equilibrium the actuator outputs g u_ff (theory.md §11).
            e.extend((0..na).map(|k| xi[k] - a.gain * self.feedforward[k]));
        }
        e.extend_from_slice(&xi[na..]);
        let mut u = self.feedforward.clone();
        blend(&h, &self.gains, &e, -1.0, &mut u);
        if let Some(gs) = &self.gammas {
            blend(&h, gs, w, 1.0, &mut u);
        }
        let mut clipped = false;
        if let Some(b) = &self.input_bounds {
            for (ur, [lo, hi]) in u.iter_mut().zip(b) {
                if *ur < *lo || *ur > *hi {
                    clipped = true;
                    *ur = ur.clamp(*lo, *hi);
                }
            }
        }
        // Conditional integration: ξ holds while a bound clips u (as the simulator's
        // anti_windup), so a saturated loop does not wind up.
        if let Some(t) = self.period.filter(|_| !clipped) {
            for (x_i, &k) in xi[na..].iter_mut().zip(&self.integral) {
                *x_i += t * (x[k] - r[k]);
            }
        }
        // The estimate follows the command actually sent, clipped or not.
        if let (Some(a), Some(d)) = (self.actuator, self.actuator_decay()) {
            for k in 0..na {
                xi[k] = d * xi[k] + a.gain * (1.0 - d) * u[k];
            }
        }
        (u, clipped)
    }

    /// Floating-point operations of one step and bytes of constant data (f64 or f32).
    pub fn cost(&self, float_bytes: usize) -> (usize, usize) {
        let (r, m) = (self.n_rules(), self.inputs.len());
        let na = self.states.len() + self.n_memory();
        let nw = self.external.len();
        let p = self.premises.len();
        let premise_flops: usize = self.premises.iter().map(|q| q.node.flops() + 2 + 2).sum();
        let weight_flops = r * p.saturating_sub(0) + p;
        let feedback = r * m * (2 * na + 2) + self.states.len();
        let comp = self.gammas.as_ref().map_or(0, |_| r * m * (2 * nw + 2));
        let integral = 3 * self.integral.len() + 6 * self.n_actuator();
        let clamp = self.input_bounds.as_ref().map_or(0, |_| 2 * m);
        let flops = premise_flops + weight_flops + feedback + comp + integral + clamp;
        let consts = r * m * na
            + self.gammas.as_ref().map_or(0, |_| r * m * nw)
            + 2 * p
            + m
            + self.input_bounds.as_ref().map_or(0, |_| 2 * m);
        (flops, consts * float_bytes)
    }
}
