//! A results file's design as a [`Claim`] for the independent verifier: its own `A_i`, `B_i`,
//! `K_i`, certificate matrices and condition parameters, nothing recomputed from a spec. This
//! is what `tsfc verify` and `codegen` re-check, so a hand-edited gain or a stale file is
//! caught before it becomes code.
use super::{DesignResult, Rows, Verdict};
use crate::certificate::{Claim, Claimed, Lyapunov, MpcClaim};
use crate::error::{Result, TsfcError};
use crate::linalg::from_rows;
use crate::spec::Theorem;
use crate::verify::{Verification, verify};
use faer::Mat;
use serde::Serialize;

fn mat(rows: &Rows) -> Mat<f64> {
    from_rows(rows, rows.first().map_or(0, Vec::len))
}

/// The claim a design of a results file makes (its shapes already checked by
/// [`super::check`]); `Err` names what is missing.
pub fn claim_of(d: &DesignResult) -> std::result::Result<Claim, String> {
    let gains = d
        .rules
        .iter()
        .map(|r| {
            r.k.as_ref()
                .map(mat)
                .ok_or_else(|| format!("rule {}: K is missing", r.index))
        })
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let cert = d.lyapunov.as_ref().ok_or("the certificate (lyapunov) is missing")?;
    let get = |name: &str| {
        cert.get(name)
            .map(mat)
            .ok_or_else(|| format!("certificate matrix {name} is missing"))
    };
    let relaxation = || d.relaxation.ok_or_else(|| "the relaxation is missing".to_string());
    let ellipsoid = d.constraints.as_ref().map(|c| c.limits(d)).transpose()?;
    let (lyapunov, condition) = match d.theorem {
        Theorem::TanakaWang => (
            Lyapunov::Quadratic { x: get("X")? },
            Claimed::Quadratic {
                relaxation: relaxation()?,
                alpha: d.settings.get("alpha").copied().unwrap_or(0.0),
                ellipsoid,
            },
        ),
        Theorem::DRegion => {
            let setting = |k: &str| {
                d.settings
                    .get(k)
                    .copied()
                    .ok_or_else(|| format!("settings.{k} is missing"))
            };
            let (center, radius) = (setting("center")?, setting("radius")?);
            (
                Lyapunov::Quadratic { x: get("X")? },
                Claimed::DRegion {
                    center,
                    radius,
                    alpha: d.settings.get("alpha").copied().unwrap_or(0.0),
                    ellipsoid,
                },
            )
        }
        Theorem::KlugPdlf => {
            let q = if cert.contains_key("Q") {
                vec![get("Q")?]
            } else {
                (1..=d.rules.len())
                    .map(|i| get(&format!("Q{i}")))
                    .collect::<std::result::Result<_, _>>()?
            };
            let lambda = d.decay.as_ref().ok_or("decay (lambda) is missing")?.lambda;
            (
                Lyapunov::Pdlf {
                    q,
                    u: get("U")?,
                    lambda,
                },
                Claimed::Pdlf {
                    relaxation: relaxation()?,
                    ellipsoid,
                },
            )
        }
        Theorem::FengMpc => mpc_claim(d, get("X")?, get("P")?)?,
    };
    Ok(Claim {
        a: d.rules.iter().map(|r| mat(&r.a)).collect(),
        b: d.rules.iter().map(|r| mat(&r.b)).collect(),
        gains,
        lyapunov,
        condition,
    })
}

fn mpc_claim(d: &DesignResult, x: Mat<f64>, p: Mat<f64>) -> std::result::Result<(Lyapunov, Claimed), String> {
    let m = d.mpc.as_ref().ok_or("the mpc section is missing")?;
    let output_bounds = m
        .output_bounds
        .iter()
        .map(|(name, b)| {
            let i = d.states.iter().position(|s| s == name);
            i.map(|i| (i, name.clone(), *b))
                .ok_or_else(|| format!("mpc.output_bounds names '{name}', which is not a state"))
        })
        .collect::<std::result::Result<_, _>>()?;
    let (q, r) = (mat(&m.q), mat(&m.r));
    Ok((
        Lyapunov::Mpc {
            x,
            p,
            gamma: m.gamma,
            cost_bound: m.cost_bound,
        },
        Claimed::Mpc(MpcClaim {
            q,
            r,
            x0: m.x0.clone(),
            u_max: m.input_bound_imposed.clone(),
            output_bounds,
        }),
    ))
}

/// The re-check of one design of a results file.
#[derive(Debug, Clone, Serialize)]
pub struct DesignCheck {
    /// The design.
    pub design: String,
    /// The verdict the file states.
    pub stated_verdict: Verdict,
    /// Whether the file claims the design verified (only those are re-checked).
    pub claims_verified: bool,
    /// Whether the re-check passed (false when the claim could not even be formed).
    pub passed: bool,
    /// What failed, naming the condition.
    pub failures: Vec<String>,
    /// The verifier's full report (null when the claim could not be formed or was not made).
    pub verification: Option<Verification>,
    /// The certified region rebuilt from the file (what `codegen` embeds; not printed).
    #[serde(skip)]
    pub region: Option<crate::region::CertifiedRegion>,
    /// What was not compared, and why (not failures).
    pub notes: Vec<String>,
    /// What the file states from the run that the re-check does not re-derive (the
    /// theorem's own rebuild, the optimality bound's dual): its scope, said so that a passed
    /// check is not read as re-proving them.
    pub stated_only: Vec<String>,
    /// The file's plant and settings compared with what a spec states (`verify --spec`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spec_match: Option<SpecMatch>,
}

/// Whether a design's plant and settings in a results file are the ones a spec states:
/// parameters, design, subsystem, theorem, time, signals, premises, every rule's corner and
/// vertex matrices, the compensation, and the settings the certificate is re-checked with
/// (`settings`, `relaxation`, the constraints' limits, MPC's weights and bounds, λ).
#[derive(Debug, Clone, Serialize)]
pub struct SpecMatch {
    /// The spec file.
    pub spec: String,
    /// No differences.
    pub passed: bool,
    /// Numbers compared.
    pub compared: usize,
    /// The largest difference of a compared number, relative to its matrix's largest entry
    /// (or to the value).
    pub largest_relative_difference: f64,
    /// What differs, naming the item (the first few, then a count).
    pub differences: Vec<String>,
}

/// Re-verifies every design a results file claims verified, from the file's own matrices;
/// checks the verification block the file states against the recomputed one
/// ([`crate::results::verification_mismatches`]), its stated decay against its λ
/// ([`crate::results::decay_mismatches`]) and its compensation against its G_i
/// ([`crate::results::compensation_mismatches`]), its actuator lag, redundant premises and
/// common-B flag against its matrices ([`crate::results::actuator_mismatches`],
/// [`crate::results::redundancy_mismatches`], [`crate::results::common_b_mismatches`]), its
/// sampled matrices against its continuous vertices and period
/// ([`crate::results::sampling_mismatches`]), its objective, decay search, MPC bounds and
/// law against its certificate ([`crate::results::objective_mismatches`]), and
/// rebuilds its certified region to check
/// the one the file states ([`crate::results::region_mismatches`]).
pub fn reverify(d: &DesignResult, file: &super::ResultsFile) -> Result<DesignCheck> {
    reverify_with(d, file, None)
}

fn reverify_with(d: &DesignResult, file: &super::ResultsFile, regions: Option<&Regions>) -> Result<DesignCheck> {
    let claims_verified = d.verdict == Verdict::Feasible;
    let mut check = DesignCheck {
        design: d.name.clone(),
        stated_verdict: d.verdict,
        claims_verified,
        passed: false,
        failures: Vec::new(),
        verification: None,
        region: None,
        notes: Vec::new(),
        stated_only: Vec::new(),
        spec_match: None,
    };
    if !claims_verified {
        return Ok(check);
    }
    let claim = match claim_of(d) {
        Ok(c) => c,
        Err(m) => {
            check.failures.push(m);
            return Ok(check);
        }
    };
    // Another version may form other conditions or word its claims otherwise: its
    // verification block and the region's words are not compared.
    let same_version = file.written_by_this_version();
    match verify(&claim, None) {
        Ok(v) => {
            check.passed = v.passed;
            check.failures = v.failures();
            match &d.verification {
                Some(_) if !same_version => check.notes.push(format!(
                    "the stated verification block is not compared: the file was written by tsfc {}, this is tsfc {}",
                    file.tsfc_version,
                    env!("CARGO_PKG_VERSION")
                )),
                Some(stated) => {
                    let differ = super::verification_mismatches(stated, &v);
                    check.passed &= differ.is_empty();
                    check.failures.extend(differ);
                }
                None => {}
            }
            check.verification = Some(v);
        }
        Err(TsfcError::Usage(m)) => check.failures.push(m),
        Err(e) => return Err(e),
    }
    let mut beyond = super::objective_mismatches(d, &claim);
    beyond.extend(super::equilibrium_mismatches(d, same_version));
    check.passed &= beyond.is_empty();
    check.failures.extend(beyond);
    stated_claims(d, &mut check);
    let mismatches = match rebuilt_region(d, file, regions) {
        Ok(rebuilt) => {
            let found = match (&d.certified_region, &rebuilt) {
                (Some(stated), Some(r)) => super::region_mismatches(stated, r, same_version),
                _ => Vec::new(),
            };
            check.region = rebuilt;
            found
        }
        Err(e) => vec![format!("certified region: {e}")],
    };
    check.passed &= mismatches.is_empty();
    check.failures.extend(mismatches);
    Ok(check)
}

/// The certified regions of a file's designs rebuilt from the file ([`super::region_of`];
/// `None` for a design without one or whose region cannot be rebuilt), without cascades.
pub type Regions = Vec<Option<crate::region::CertifiedRegion>>;

fn rebuilt_regions(file: &super::ResultsFile) -> Regions {
    (file.designs.iter())
        .map(|o| super::region_of(o, &file.spec).ok().flatten())
        .collect()
}

/// The certified region of `d` rebuilt from the file, with its cascade checks over the other
/// designs' rebuilt regions ([`super::cascade_of`]; `others`: those regions when the caller
/// has them, else they are rebuilt here when `d` needs them).
fn rebuilt_region(
    d: &DesignResult,
    file: &super::ResultsFile,
    others: Option<&Regions>,
) -> std::result::Result<Option<crate::region::CertifiedRegion>, String> {
    let at = (file.designs.iter().position(|o| std::ptr::eq(o, d)))
        .or_else(|| file.designs.iter().position(|o| o.name == d.name));
    let known = others.zip(at).and_then(|(r, i)| r[i].clone());
    let Some(mut region) = known.map_or_else(|| super::region_of(d, &file.spec), |r| Ok(Some(r)))? else {
        return Ok(None);
    };
    if let Some(i) = at.filter(|_| super::has_cascade(d, &file.spec)) {
        let built;
        let regions = match others {
            Some(r) => r,
            None => {
                built = rebuilt_regions(file);
                &built
            }
        };
        region.cascade = super::cascade_of(i, &file.designs, regions, &file.spec);
    }
    Ok(Some(region))
}

/// [`reverify`] for every design of the file, each design's region rebuilt once.
pub fn reverify_all(file: &super::ResultsFile) -> Result<Vec<DesignCheck>> {
    let regions = rebuilt_regions(file);
    (file.designs.iter())
        .map(|d| reverify_with(d, file, Some(&regions)))
        .collect()
}

/// The claims beside the certificate checked against the file's own matrices
/// ([`super::stated`]): the compensation, the actuator lag, the redundant premises, the
/// common-B flag, a Theorem 4 decay, the sampled matrices against the continuous
/// vertices and the period (with the integral rows), and the uncontrollable rules.
fn stated_claims(d: &DesignResult, check: &mut DesignCheck) {
    let mut failures = [
        super::actuator_mismatches(d),
        super::redundancy_mismatches(d),
        super::common_b_mismatches(d),
    ]
    .concat();
    if let Some(c) = &d.compensation {
        let (differ, note) = super::compensation_mismatches(c, &d.rules);
        failures.extend(differ);
        check.notes.extend(note);
    }
    if let Some(decay) = &d.decay {
        failures.extend(super::decay_mismatches(decay, d.period));
    }
    let (differ, note) = super::sampling_mismatches(d);
    failures.extend(differ);
    check.notes.extend(note);
    let (differ, notes) = super::controllability_mismatches(d);
    failures.extend(differ);
    check.notes.extend(notes);
    check.stated_only = stated_only(d);
    check.passed &= failures.is_empty();
    check.failures.extend(failures);
}

/// What the file states from the run that `verify` does not re-derive: the theorem's own
/// rebuild of its conditions (it needs the theorem code, which verification shares nothing
/// with), the optimality bound's dual point (not stored; its arithmetic is checked in
/// [`super::objective_mismatches`]), and the run's reports (the model's sampled exactness,
/// the solver's status, the warnings): a file that drops a warning still verifies.
fn stated_only(d: &DesignResult) -> Vec<String> {
    let mut parts = Vec::new();
    if let Some(r) = d.verification.as_ref().and_then(|v| v.theorem_rebuild.as_ref()) {
        parts.push(format!("the theorem's own rebuild ({} conditions)", r.len()));
    }
    if let Some(o) = &d.optimality {
        parts.push(format!(
            "the optimality bound {} >= {:.6e} (its arithmetic and objective are checked; the file stores no dual point)",
            o.minimized, o.lower_bound
        ));
    }
    let warnings = match d.warnings.len() {
        0 => String::new(),
        n => format!(" and the run's warnings ({n})"),
    };
    parts.push(format!(
        "the model's exactness at random points ({:.1e}), the solver's report ({}){warnings}",
        d.model.exactness_max_rel_error,
        d.solver.status.as_str()
    ));
    parts
}
