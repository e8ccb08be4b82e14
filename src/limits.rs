//! The documented caps (docs/spec.md "Limits"): beyond them the numerics mean nothing (an
//! overflowing width, norm or exponential) or the work has no end in sight, so the input is
//! refused with its key or flag before any solver or integrator runs. The work caps can be
//! raised by a flag; the magnitude caps cannot.

/// Largest magnitude of a spec number, a parameter, a premise bound or a model entry at a
/// vertex. With unit-size data next to it, an entry beyond 1e15 is below the 16 digits of a
/// double, and its square (LMI products, the verifier's eigenvalue tests) loses every digit
/// of the data it is added to.
pub const MAX_MAGNITUDE: f64 = 1e15;

/// Largest `‖A‖ T` of a sampled model: `exp(A T)` overflows a double beyond e^709.
pub const MAX_EXPONENT: f64 = 700.0;

/// Default cap on the rows a simulation records (`duration / output_step`); `--max-rows`.
pub const MAX_ROWS: f64 = 1e6;

/// Default cap on fixed integration steps (`duration / step` for `rk4`, `validate`);
/// `--max-steps`.
pub const MAX_STEPS: f64 = 1e8;

/// Cap on the rules of a designed subsystem: the conditions pair every two rules, so the
/// work grows with the square of the rules (64 rules: 2,082 LMIs, 3–6 s on tsfc-ipm on the
/// project machine; 256 rules: 32,896 pair LMIs).
pub const MAX_DESIGN_RULES: usize = 256;

/// Cap on the worker threads of one run (`--threads`): beyond it the threads' stacks, not
/// the cores, set the pace.
pub const MAX_THREADS: usize = 1024;

/// Cap on the grid points one `map` run evaluates (`--shard k/N` splits a larger grid).
pub const MAX_MAP_POINTS: usize = 1_000_000;

/// `None` when `x` is a finite number within [`MAX_MAGNITUDE`], else what is wrong with it.
pub fn magnitude_problem(x: f64) -> Option<String> {
    if !x.is_finite() {
        Some(format!("{x} is not a finite number"))
    } else if x.abs() > MAX_MAGNITUDE {
        Some(format!(
            "{x:e} is beyond the magnitude tsfc can compute with ({MAX_MAGNITUDE:e}); rescale the units"
        ))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magnitudes_are_refused_beyond_the_cap_and_accepted_within() {
        assert!(magnitude_problem(1e15).is_none() && magnitude_problem(-3.0).is_none());
        assert!(magnitude_problem(1.0000001e15).unwrap().contains("rescale"));
        assert!(magnitude_problem(f64::NAN).unwrap().contains("not a finite"));
        assert!(magnitude_problem(f64::NEG_INFINITY).is_some());
    }
}
