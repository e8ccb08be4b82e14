//! What a simulation run must achieve for `simulate` to exit 0 (CI gates): per-output
//! tracking tolerances, settling of every reference step, and an allowed saturation time.
use serde::Serialize;

/// The requirements of a scenario (and of the command line, which adds to them).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Requirements {
    /// `(output, tol)`: `|y − r| ≤ tol` at the end of every reference segment (just before
    /// each step of the output's reference, and at the end of the run; r = 0 without one).
    pub tolerances: Vec<(String, f64)>,
    /// Every reference step settles to its 2 % band before the next step or the end.
    pub settle: bool,
    /// Largest allowed time with an input limit, rotor clamp or MPC bound active (s).
    pub max_saturation: Option<f64>,
}

impl Requirements {
    /// Whether nothing is required.
    pub fn is_empty(&self) -> bool {
        self.tolerances.is_empty() && !self.settle && self.max_saturation.is_none()
    }

    /// Adds `other`'s requirements; a tolerance for the same output replaces this one's.
    pub fn merge(&mut self, other: &Requirements) {
        for (y, tol) in &other.tolerances {
            match self.tolerances.iter_mut().find(|(n, _)| n == y) {
                Some(t) => t.1 = *tol,
                None => self.tolerances.push((y.clone(), *tol)),
            }
        }
        self.settle |= other.settle;
        if other.max_saturation.is_some() {
            self.max_saturation = other.max_saturation;
        }
    }
}
