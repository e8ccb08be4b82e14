//! A run against the certificate (theory.md §9): whether the design-model state entered each
//! reference step (and the start) inside the certified set, and whether a run that entered
//! inside then left the premise box — impossible in continuous time with an exact TS model
//! unless a stated assumption (an external premise) was violated, and a measure of the
//! inter-sample gap for a sampled-data loop.
use serde::Serialize;

/// One entry into a reference step (or the start).
#[derive(Debug, Clone, Serialize)]
pub struct CertifiedEntry {
    /// The time (s): 0 or a reference step.
    pub t: f64,
    /// V of the design-model error at that time.
    pub v: f64,
    /// Whether it lies in the certified set.
    pub inside: bool,
}

/// What the certificate says about one controller's run.
#[derive(Debug, Clone, Serialize)]
pub struct CertificateTrace {
    /// The design.
    pub design: String,
    /// The certified level (null: unbounded by the premises).
    pub level: Option<f64>,
    /// Whether the certificate is conditional (external premises, assumed limits).
    pub conditional: bool,
    /// Each entry.
    pub entries: Vec<CertifiedEntry>,
    /// First time the premises left their box after an entry inside the certified set
    /// (null: never) — the contradiction the flag below names.
    pub left_box_after_certified_entry: Option<f64>,
    /// What that means, when it happened.
    pub flag: Option<String>,
    /// The kind of that contradiction (`bug` makes `simulate` exit 1).
    pub flag_kind: Option<FlagKind>,
}

/// Why a run that entered the certified set could leave the premise box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FlagKind {
    /// Continuous time, exact TS model, no assumptions: impossible unless tsfc is wrong.
    Bug,
    /// Continuous time: a stated assumption (a premise on other signals, a limit) was violated.
    AssumptionViolated,
    /// Discrete time without assumptions: the sampled-data plant between samples.
    InterSampleGap,
    /// Discrete time with assumptions: either of the two.
    AssumptionOrInterSampleGap,
}

impl FlagKind {
    /// The kind for a controller's period (None: continuous) and whether its certificate is
    /// conditional.
    pub fn of(period: Option<f64>, conditional: bool) -> Self {
        match (period, conditional) {
            (None, false) => FlagKind::Bug,
            (None, true) => FlagKind::AssumptionViolated,
            (Some(_), false) => FlagKind::InterSampleGap,
            (Some(_), true) => FlagKind::AssumptionOrInterSampleGap,
        }
    }
}

/// A controller's certified set and whether the certificate is conditional on assumptions.
pub struct Certified {
    /// The set.
    pub set: crate::region::CertifiedSet,
    /// Whether the region states assumptions.
    pub conditional: bool,
}

/// Records the entries during the run.
#[derive(Debug, Clone, Default)]
pub(super) struct EntryLog {
    pub(super) entries: Vec<Vec<CertifiedEntry>>,
}

/// The traces, from the entries and the recorded `<design>.outside` columns.
pub(super) fn traces(
    log: EntryLog,
    ctrls: &[super::controller::Controller],
    columns: &[String],
    rows: &[Vec<f64>],
) -> Vec<CertificateTrace> {
    let mut out = Vec::new();
    for (c, entries) in ctrls.iter().zip(log.entries) {
        let Some(cert) = &c.certified else { continue };
        let (set, cond) = (&cert.set, cert.conditional);
        let col = columns.iter().position(|n| n == &format!("{}.outside", c.design));
        let outside_times: Vec<f64> = match col {
            Some(k) => rows.iter().filter(|r| r[k] != 0.0).map(|r| r[0]).collect(),
            None => Vec::new(),
        };
        let mut left = None;
        for (i, e) in entries.iter().enumerate() {
            let end = entries.get(i + 1).map_or(f64::INFINITY, |n| n.t);
            if e.inside
                && let Some(&t) = outside_times.iter().find(|&&t| t >= e.t && t < end)
            {
                left = Some(t);
                break;
            }
        }
        let flag_kind = left.map(|_| FlagKind::of(c.period, cond));
        let flag = left.zip(flag_kind).map(|(t, kind)| match kind {
            FlagKind::Bug => format!(
                "BUG: at t = {t} s the premises left their box although the run entered the certified set of a continuous design with an exact TS model and no assumptions; please report it"
            ),
            FlagKind::AssumptionViolated => format!(
                "at t = {t} s the premises left their box after a certified entry: a stated assumption of the certificate (a premise on other signals, an input limit) was violated"
            ),
            FlagKind::InterSampleGap => format!(
                "at t = {t} s the premises left their box after a certified entry: the certificate is for the discrete design model at T = {} s, and the sampled-data plant between samples is not covered (inter-sample gap)",
                c.period.unwrap_or_default()
            ),
            FlagKind::AssumptionOrInterSampleGap => format!(
                "at t = {t} s the premises left their box after a certified entry: a stated assumption was violated, or the sampled-data plant left between samples (the certificate is for the discrete model at T = {} s)",
                c.period.unwrap_or_default()
            ),
        });
        out.push(CertificateTrace {
            design: c.design.clone(),
            level: set.level,
            conditional: cond,
            entries,
            left_box_after_certified_entry: left,
            flag,
            flag_kind,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::FlagKind;

    #[test]
    fn only_an_unconditional_continuous_certificate_calls_a_box_exit_a_bug() {
        assert_eq!(FlagKind::of(None, false), FlagKind::Bug);
        assert_eq!(FlagKind::of(None, true), FlagKind::AssumptionViolated);
        assert_eq!(FlagKind::of(Some(0.05), false), FlagKind::InterSampleGap);
        assert_eq!(FlagKind::of(Some(0.05), true), FlagKind::AssumptionOrInterSampleGap);
    }
}
