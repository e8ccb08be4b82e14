//! The rotor chain of theory.md §2: commanded inputs → (limits) → rotor speeds by the inverse
//! of `U = mix · Ω²` (thesis A.21–A.22, unrealizable negative squares clamped at 0) → motor
//! lag `gain / (lag s + 1)` per rotor → the inputs and external signals (Ω_r) the plant sees.
use crate::control_law::{allocate, mix_inverse};
use crate::error::{Result, TsfcError};
use crate::expr::BoundExpr;
use crate::spec::{RotorChain, Spec};

/// A rotor chain as the simulator runs it.
pub struct Rotors {
    /// Rotor speed signal names.
    pub names: Vec<String>,
    /// Spec input index per mix row.
    inputs: Vec<usize>,
    mix: Vec<Vec<f64>>,
    inv: Vec<Vec<f64>>,
    lag: f64,
    gain: f64,
    precompensate: bool,
    /// `(position in the chain's inputs, lo, hi)`.
    limits: Vec<(usize, f64, f64)>,
    /// (spec external index, expression over the actual speeds)
    signals: Vec<(usize, BoundExpr)>,
}

/// The commanded side of the chain for one command vector.
#[derive(Debug, Clone, Default)]
pub struct Command {
    /// Rotor speed commands sent to the motors (after pre-compensation).
    pub speeds: Vec<f64>,
    /// The spec inputs whose limit clipped.
    pub limited_inputs: Vec<usize>,
    /// Number of rotors whose squared speed came out negative and was clamped to 0.
    pub clamped_rotors: usize,
}

impl Command {
    /// An input limit clipped the command.
    pub fn limited(&self) -> bool {
        !self.limited_inputs.is_empty()
    }
}

impl Rotors {
    /// The chain of `[actuators.NAME]` with the spec's signals.
    pub fn new(spec: &Spec, chain: &RotorChain) -> Result<Self> {
        let inv = mix_inverse(&chain.mix)
            .ok_or_else(|| TsfcError::Usage(format!("actuator '{}': the mix matrix cannot be inverted", chain.name)))?;
        let signals = chain
            .signals
            .iter()
            .map(|(i, e)| {
                let b = BoundExpr::bind_parameters(e.clone(), &spec.parameters, |name| {
                    chain.speeds.iter().position(|s| s == name)
                })
                .map_err(|n| TsfcError::Internal(format!("actuator signal reads unknown '{n}'")))?;
                Ok((*i, b))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Rotors {
            names: chain.speeds.clone(),
            inputs: chain.inputs.clone(),
            mix: chain.mix.clone(),
            inv,
            lag: chain.lag,
            gain: chain.gain,
            precompensate: chain.precompensate,
            limits: chain
                .limits
                .iter()
                .filter_map(|&(i, lo, hi)| chain.inputs.iter().position(|&x| x == i).map(|k| (k, lo, hi)))
                .collect(),
            signals,
        })
    }

    /// Number of rotors.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the chain distorts input `i` for this command: its limit clipped, or a rotor
    /// was clamped (which changes every input the mix produces).
    pub fn saturates(&self, c: &Command, i: usize) -> bool {
        c.limited_inputs.contains(&i) || (c.clamped_rotors > 0 && self.inputs.contains(&i))
    }

    /// Whether the chain has no rotors.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Commanded inputs (all spec inputs) → motor speed commands.
    pub fn command(&self, u: &[f64]) -> Command {
        let uc: Vec<f64> = self.inputs.iter().map(|&i| u[i]).collect();
        let (speeds, limited, clamped_rotors) =
            allocate(&self.inv, &self.limits, self.precompensate.then_some(self.gain), &uc);
        let limited_inputs: Vec<usize> = limited.iter().map(|&k| self.inputs[k]).collect();
        Command {
            speeds,
            limited_inputs,
            clamped_rotors,
        }
    }

    /// Motor lag: `Ω' = (gain Ω_cmd − Ω) / lag`.
    pub fn deriv(&self, cmd: &[f64], actual: &[f64], d: &mut [f64]) {
        for ((d, c), a) in d.iter_mut().zip(cmd).zip(actual) {
            *d = (self.gain * c - a) / self.lag;
        }
    }

    /// The speeds the motors settle at for a command (the initial condition of a run).
    pub fn steady(&self, cmd: &[f64]) -> Vec<f64> {
        cmd.iter().map(|c| self.gain * c).collect()
    }

    /// Plant inputs and external signals from the actual speeds.
    pub fn outputs(&self, actual: &[f64], inputs: &mut [f64], external: &mut [f64]) {
        for (row, &i) in self.mix.iter().zip(&self.inputs) {
            inputs[i] = row.iter().zip(actual).map(|(a, s)| a * s * s).sum();
        }
        for (i, e) in &self.signals {
            external[*i] = e.eval(actual);
        }
    }
}
