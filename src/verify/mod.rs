//! Independent verification of a design's claim. Nothing the solver or the SDP builder said
//! is used: from the claim's own `A_i`, `B_i`, `K_i` and certificate matrices this module
//! forms the closed loops `G_ij = A_i − B_i K_j` and checks, with its own code,
//!
//! 1. the vertex conditions — the double sum split by `vertex`'s own list, written in
//!    closed-loop form (theory.md §4–§7);
//! 2. the blended closed loop `G(h)` at sampled membership vectors against the Lyapunov
//!    decrease itself ([`sampled`]);
//! 3. optionally, the theorem's own rebuild of its SDP conditions (labelled as such: it
//!    shares the builder's condition list, so it is a cross-check, not the proof).
//!
//! A design is verified only when every level run passes. faer computes every eigenvalue;
//! the closed-loop poles of every local and cross loop are reported.
mod ellipsoid;
pub mod infeasibility;
pub mod online;
pub mod optimality;
pub mod sampled;
mod vertex;

use crate::certificate::RequiredLmi;
pub use crate::certificate::{BoundCheck, LmiCheck, PSD_TOLERANCE, RELATIVE_TOLERANCE, check};
pub use crate::certificate::{Claim, Claimed, MpcClaim};
use crate::error::{Result, TsfcError};
use crate::linalg::eigenvalues;
pub use sampled::SampledCheck;
use serde::{Deserialize, Serialize};

/// The closed-loop poles of one loop `A_i − B_i K_j`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LoopPoles {
    /// 1-based rule of the A, B pair.
    pub rule: usize,
    /// 1-based rule of the gain K.
    pub gain: usize,
    /// `[re, im]`, sorted by real part.
    pub poles: Vec<[f64; 2]>,
    /// Largest real part (the continuous-time stability measure).
    pub max_real: f64,
    /// Spectral radius (the stability measure in discrete time).
    pub max_modulus: f64,
}

/// Where the local poles lie against the theorem's disk.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RegionCheck {
    /// "s" (continuous D-region) or "z" (discrete decay disk |z| < sqrt(lambda)).
    pub plane: String,
    /// The disk's center.
    pub center: f64,
    /// The disk's radius.
    pub radius: f64,
    /// max over local poles of |λ − center| / radius (< 1: inside).
    pub max_distance_ratio: f64,
    /// Whether every local pole is inside (required by the theorem).
    pub local_poles_inside: bool,
    /// Cross loops are not constrained by the theorems; reported for information.
    pub cross_poles_inside: bool,
}

/// The independent re-check of one design.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Verification {
    /// Whether every level run passed (vertex conditions, samples, bounds, rebuild).
    pub passed: bool,
    /// Tolerance of the strict conditions, relative to their scale.
    pub relative_tolerance: f64,
    /// Tolerance of the non-strict conditions, relative to their scale.
    pub psd_tolerance: f64,
    /// Smallest margin over all checked matrices (absolute).
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub worst_margin: f64,
    /// The smallest relative margin.
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub worst_relative_margin: f64,
    /// The condition with the smallest relative margin.
    pub worst_label: String,
    /// How many vertex conditions were checked.
    pub lmis_checked: usize,
    /// Level 1: each closed-loop vertex condition, formed by the verifier.
    pub lmis: Vec<LmiCheck>,
    /// Level 2: the blended closed loop at sampled memberships (absent in files written
    /// before it existed; `tsfc verify` recomputes it).
    #[serde(default)]
    pub sampled: Option<SampledCheck>,
    /// Level 3: the theorem's own rebuild of its SDP conditions (synth only).
    #[serde(default)]
    pub theorem_rebuild: Option<Vec<LmiCheck>>,
    /// Each scalar bound's check.
    pub bounds: Vec<BoundCheck>,
    /// Poles of the local loops `A_i − B_i K_i`.
    pub local_poles: Vec<LoopPoles>,
    /// Poles of every cross loop `A_i − B_i K_j`, i ≠ j (not certified individually): r(r−1)
    /// loops, so a results file keeps them only on request (`synth --cross-loops full`), else
    /// null with the summary below.
    #[serde(default)]
    pub cross_poles: Option<Vec<LoopPoles>>,
    /// The least stable cross loop (largest real part in continuous time, largest modulus in
    /// discrete time); null for one rule.
    #[serde(default)]
    pub worst_cross_loop: Option<LoopPoles>,
    /// Largest real part over the local loops.
    pub max_local_real: f64,
    /// Largest real part over the cross loops.
    pub max_cross_real: f64,
    /// Largest spectral radius over the local loops.
    pub max_local_radius: f64,
    /// Largest spectral radius over the cross loops.
    pub max_cross_radius: f64,
    /// The pole region check, for theorems that place poles.
    pub region: Option<RegionCheck>,
}

fn loop_poles(c: &Claim, i: usize, j: usize) -> Result<LoopPoles> {
    let (cl, _) = vertex::closed_loop(c, i, j);
    let ev = eigenvalues(cl.as_ref())?;
    let max_real = ev.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max);
    let max_modulus = ev.iter().map(|e| e.0.hypot(e.1)).fold(0.0, f64::max);
    Ok(LoopPoles {
        rule: i + 1,
        gain: j + 1,
        poles: ev.iter().map(|&(re, im)| [re, im]).collect(),
        max_real,
        max_modulus,
    })
}

/// The disk the claim places the local poles in: the s-plane disk of Theorem 3, or
/// `|z| < √λ` of Theorem 4.
fn claimed_disk(c: &Claim) -> Option<(f64, f64)> {
    match (&c.condition, &c.lyapunov) {
        (Claimed::DRegion { center, radius, .. }, _) => Some((*center, *radius)),
        (Claimed::Pdlf { .. }, crate::certificate::Lyapunov::Pdlf { lambda, .. }) => Some((0.0, lambda.sqrt())),
        _ => None,
    }
}

fn region_check(c: &Claim, local: &[LoopPoles], cross: &[LoopPoles]) -> Option<RegionCheck> {
    let (center, radius) = claimed_disk(c)?;
    let ratio = |v: &[LoopPoles]| {
        v.iter()
            .flat_map(|p| p.poles.iter())
            .map(|z| (z[0] - center).hypot(z[1]) / radius)
            .fold(0.0f64, f64::max)
    };
    let l = ratio(local);
    Some(RegionCheck {
        plane: if c.discrete() { "z" } else { "s" }.into(),
        center,
        radius,
        max_distance_ratio: l,
        local_poles_inside: l < 1.0,
        cross_poles_inside: ratio(cross) < 1.0,
    })
}

/// Verifies a claim: the vertex conditions and the sampled blend (always), and `rebuild`,
/// the theorem's own rebuild of its conditions, when given. An inconsistent claim (wrong
/// shapes, a certificate of another kind) is an error naming the matrix.
pub fn verify(claim: &Claim, rebuild: Option<&[RequiredLmi]>) -> Result<Verification> {
    crate::linalg::sequential_kernels();
    claim
        .check_consistent()
        .map_err(|m| TsfcError::Usage(format!("cannot verify the design: {m}")))?;
    let (required, bounds) = vertex::conditions(claim);
    let lmis: Vec<LmiCheck> = required.iter().map(check).collect();
    let sampled = sampled::check_samples(claim);
    let theorem_rebuild = rebuild.map(|r| r.iter().map(check).collect::<Vec<_>>());
    let worst = lmis
        .iter()
        .min_by(|a, b| a.relative_margin.total_cmp(&b.relative_margin));
    let worst_margin = lmis.iter().map(|c| c.margin).fold(f64::INFINITY, f64::min);
    let (worst_relative_margin, worst_label) =
        worst.map_or((f64::NAN, String::new()), |w| (w.relative_margin, w.label.clone()));

    let r = claim.a.len();
    let (mut local_poles, mut cross_poles) = (Vec::new(), Vec::new());
    for i in 0..r {
        for j in 0..r {
            let lp = loop_poles(claim, i, j)?;
            if i == j {
                local_poles.push(lp)
            } else {
                cross_poles.push(lp)
            }
        }
    }
    let fold = |v: &[LoopPoles], f: fn(&LoopPoles) -> f64, init: f64| v.iter().map(f).fold(init, f64::max);
    let region = region_check(claim, &local_poles, &cross_poles);
    let measure: fn(&LoopPoles) -> f64 = if claim.discrete() {
        |p| p.max_modulus
    } else {
        |p| p.max_real
    };
    let worst_cross_loop = cross_poles
        .iter()
        .max_by(|a, b| measure(a).total_cmp(&measure(b)))
        .cloned();
    let passed = !lmis.is_empty()
        && lmis.iter().all(|c| c.passed)
        && bounds.iter().all(|b| b.passed)
        && sampled.passed
        && theorem_rebuild.as_ref().is_none_or(|t| t.iter().all(|c| c.passed));
    Ok(Verification {
        passed,
        relative_tolerance: RELATIVE_TOLERANCE,
        psd_tolerance: PSD_TOLERANCE,
        worst_margin,
        worst_relative_margin,
        worst_label,
        lmis_checked: lmis.len(),
        max_local_real: fold(&local_poles, |p| p.max_real, f64::NEG_INFINITY),
        max_cross_real: fold(&cross_poles, |p| p.max_real, f64::NEG_INFINITY),
        max_local_radius: fold(&local_poles, |p| p.max_modulus, 0.0),
        max_cross_radius: fold(&cross_poles, |p| p.max_modulus, 0.0),
        lmis,
        sampled: Some(sampled),
        theorem_rebuild,
        bounds,
        local_poles,
        cross_poles: Some(cross_poles),
        worst_cross_loop,
        region,
    })
}

impl Verification {
    /// Drops the list of every cross loop's poles, keeping the maxima and the worst loop.
    pub fn summarize_cross_loops(&mut self) {
        self.cross_poles = None;
    }

    /// Every check that failed, by level, naming the condition.
    pub fn failures(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .lmis
            .iter()
            .filter(|c| !c.passed)
            .map(|c| {
                format!(
                    "vertex condition failed: {} (relative margin {:.3e})",
                    c.label, c.relative_margin
                )
            })
            .collect();
        out.extend(self.bounds.iter().filter(|b| !b.passed).map(|b| {
            format!(
                "bound failed: {} (peak {:.6e} > bound {:.6e})",
                b.label, b.peak, b.bound
            )
        }));
        if let Some(s) = self.sampled.as_ref().filter(|s| !s.passed) {
            out.push(format!(
                "blended closed loop failed at {} of {} sampled memberships; worst: {} (relative margin {:.3e})",
                s.failed_samples, s.samples, s.worst_label, s.worst_relative_margin
            ));
        }
        for c in self.theorem_rebuild.iter().flatten().filter(|c| !c.passed) {
            out.push(format!(
                "theorem rebuild failed: {} (relative margin {:.3e})",
                c.label, c.relative_margin
            ));
        }
        if self.lmis.is_empty() {
            out.push("no vertex condition was checked".into());
        }
        out
    }
}
