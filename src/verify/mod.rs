//! Independent verification of a candidate design. Nothing the solver said is used: the
//! theorem rebuilds every required matrix from the model and the certificate (with the
//! gain-dependent products recomputed from the gains that will be shipped), faer computes
//! the extreme eigenvalue of each, and the closed-loop poles of every local and cross loop
//! are computed.
use crate::certificate::{BoundCheck, Certificate};
pub use crate::certificate::{LmiCheck, PSD_TOLERANCE, RELATIVE_TOLERANCE, check};
use crate::error::Result;
use crate::linalg::eigenvalues;
use crate::model::TsModel;
use crate::theorems::Condition;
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
    /// Whether every required matrix and bound passed.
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
    /// How many matrices were checked.
    pub lmis_checked: usize,
    /// Each matrix's check.
    pub lmis: Vec<LmiCheck>,
    /// Each scalar bound's check.
    pub bounds: Vec<BoundCheck>,
    /// Poles of the local loops `A_i − B_i K_i`.
    pub local_poles: Vec<LoopPoles>,
    /// Poles of the cross loops `A_i − B_i K_j`, i ≠ j (not certified individually).
    pub cross_poles: Vec<LoopPoles>,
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

fn loop_poles(model: &TsModel, cert: &Certificate, i: usize, j: usize) -> Result<LoopPoles> {
    let v = &model.rules[i];
    let cl = &v.a - &v.b * &cert.gains[j];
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

/// Re-checks a certificate: every matrix the condition requires, rebuilt from the model and
/// the gains, and the closed-loop poles of every local and cross loop.
pub fn verify(model: &TsModel, condition: &dyn Condition, cert: &Certificate) -> Result<Verification> {
    let lmis: Vec<LmiCheck> = condition.required(model, cert).iter().map(check).collect();
    let bounds = condition.bounds(model, cert);
    let worst = lmis
        .iter()
        .min_by(|a, b| a.relative_margin.total_cmp(&b.relative_margin))
        .expect("every theorem requires at least X > 0");
    let worst_margin = lmis.iter().map(|c| c.margin).fold(f64::INFINITY, f64::min);
    let (worst_relative_margin, worst_label) = (worst.relative_margin, worst.label.clone());

    let r = model.rules.len();
    let mut local_poles = Vec::new();
    let mut cross_poles = Vec::new();
    for i in 0..r {
        for j in 0..r {
            let lp = loop_poles(model, cert, i, j)?;
            if i == j {
                local_poles.push(lp)
            } else {
                cross_poles.push(lp)
            }
        }
    }
    let fold = |v: &[LoopPoles], f: fn(&LoopPoles) -> f64, init: f64| v.iter().map(f).fold(init, f64::max);
    let discrete = model.time.period().is_some();
    let region = condition.disk().map(|d| {
        let ratio = |v: &[LoopPoles]| {
            v.iter()
                .flat_map(|p| p.poles.iter())
                .map(|z| (z[0] - d.center).hypot(z[1]) / d.radius)
                .fold(0.0f64, f64::max)
        };
        let local = ratio(&local_poles);
        RegionCheck {
            plane: if discrete { "z" } else { "s" }.into(),
            center: d.center,
            radius: d.radius,
            max_distance_ratio: local,
            local_poles_inside: local < 1.0,
            cross_poles_inside: ratio(&cross_poles) < 1.0,
        }
    });
    let passed = lmis.iter().all(|c| c.passed) && bounds.iter().all(|b| b.passed);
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
        bounds,
        local_poles,
        cross_poles,
        region,
    })
}
