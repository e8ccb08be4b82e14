//! The plant integrated by the simulator: the spec's nonlinear state-dependent subsystem models
//! (`xdot = A(z) x + B(z) u + G(z) w + c` with the premises evaluated at the true state, not
//! clamped and not interpolated; theory.md §1) or an explicit `[plants.*]` ODE.
//!
//! Every signal lives in one environment vector: `[plant states | derived signals | inputs |
//! external]`, so expressions are bound once to indices.
use crate::error::{Result, TsfcError};
use crate::expr::{BoundExpr, Expr};
use crate::spec::{Entry, PlantChoice, Spec};

/// Names and offsets of the environment vector.
#[derive(Debug, Clone)]
pub struct Layout {
    /// Every signal name, in environment order: states, derived signals, inputs, external.
    pub names: Vec<String>,
    /// Plant states.
    pub n_states: usize,
    /// Derived signals (e.g. the rotors' Ω_r).
    pub n_derived: usize,
    /// Inputs.
    pub inputs: usize,
    /// External signals.
    pub external: usize,
}

impl Layout {
    /// The environment index of a name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
    /// Length of the environment.
    pub fn len(&self) -> usize {
        self.names.len()
    }
    /// Whether the environment is empty.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    /// Binds an expression over signal names and spec parameters to environment slots.
    pub fn bind(&self, spec: &Spec, e: &Expr, what: &str) -> Result<BoundExpr> {
        BoundExpr::bind_parameters(e.clone(), &spec.parameters, |n| self.index(n)).map_err(|n| {
            TsfcError::Usage(format!(
                "{what}: '{n}' in '{}' is not provided by the plant (signals: {})",
                e.text(),
                self.names.join(", ")
            ))
        })
    }
}

struct SubsystemModel {
    states: Vec<usize>,
    inputs: Vec<usize>,
    external: Vec<usize>,
    premises: Vec<BoundExpr>,
    /// Entries over the premise values; `None` marks a zero entry (skipped).
    a: Vec<Vec<Option<BoundExpr>>>,
    b: Vec<Vec<Option<BoundExpr>>>,
    g: Option<Vec<Vec<Option<BoundExpr>>>>,
    c: Option<Vec<Option<BoundExpr>>>,
}

enum Kind {
    Subsystems(Vec<SubsystemModel>),
    Model {
        signals: Vec<BoundExpr>,
        dynamics: Vec<BoundExpr>,
    },
}

/// A plant ready to integrate.
pub struct Plant {
    /// The plant's name.
    pub name: String,
    /// Its signal layout.
    pub layout: Layout,
    kind: Kind,
}

fn entries(rows: &[Vec<Entry>]) -> Vec<Vec<Option<BoundExpr>>> {
    rows.iter()
        .map(|r| {
            r.iter()
                .map(|e| match e.expr.constant_value() {
                    Some(0.0) => None,
                    _ => Some(e.expr.clone()),
                })
                .collect()
        })
        .collect()
}

impl Plant {
    /// The plant a scenario chooses.
    pub fn new(spec: &Spec, choice: &PlantChoice) -> Result<Self> {
        let tail = |names: &mut Vec<String>| {
            names.extend(spec.inputs.iter().cloned());
            names.extend(spec.external.iter().cloned());
        };
        match choice {
            PlantChoice::Model(i) => {
                let pm = &spec.plants[*i];
                let mut names: Vec<String> = pm.states.clone();
                names.extend(pm.signals.iter().map(|s| s.0.clone()));
                tail(&mut names);
                let layout = Layout {
                    n_states: pm.states.len(),
                    n_derived: pm.signals.len(),
                    inputs: spec.inputs.len(),
                    external: spec.external.len(),
                    names,
                };
                let signals = pm
                    .signals
                    .iter()
                    .map(|(n, e)| layout.bind(spec, e, &format!("plants.{}.signals.{n}", pm.name)))
                    .collect::<Result<Vec<_>>>()?;
                let dynamics = pm
                    .dynamics
                    .iter()
                    .zip(&pm.states)
                    .map(|(e, n)| layout.bind(spec, e, &format!("plants.{}.dynamics.{n}", pm.name)))
                    .collect::<Result<Vec<_>>>()?;
                Ok(Plant {
                    name: pm.name.clone(),
                    layout,
                    kind: Kind::Model { signals, dynamics },
                })
            }
            PlantChoice::Subsystems(subs) => {
                let mut names: Vec<String> = subs.iter().flat_map(|&i| spec.subsystems[i].states.clone()).collect();
                let n_states = names.len();
                tail(&mut names);
                let layout = Layout {
                    n_states,
                    n_derived: 0,
                    inputs: spec.inputs.len(),
                    external: spec.external.len(),
                    names,
                };
                let mut models = Vec::new();
                for &i in subs {
                    let sub = &spec.subsystems[i];
                    let idx = |n: &String| layout.index(n).expect("plant layout holds every subsystem signal");
                    let premises = sub
                        .premises
                        .iter()
                        .map(|p| layout.bind(spec, &p.expr, &format!("subsystems.{}.premises.{}", sub.name, p.name)))
                        .collect::<Result<Vec<_>>>()?;
                    let is_plant_state = |n: &String| layout.index(n).is_some_and(|k| k < n_states);
                    if let Some(missing) = sub
                        .premises
                        .iter()
                        .flat_map(|p| p.expr.names().iter())
                        .find(|n| spec.states.contains(n) && !is_plant_state(n))
                    {
                        return Err(TsfcError::Usage(format!(
                            "subsystem '{}': its premises read state '{missing}', which no plant subsystem models",
                            sub.name
                        )));
                    }
                    models.push(SubsystemModel {
                        states: sub.states.iter().map(idx).collect(),
                        inputs: sub.inputs.iter().map(idx).collect(),
                        external: sub.external.iter().map(idx).collect(),
                        premises,
                        a: entries(&sub.a),
                        b: entries(&sub.b),
                        g: sub.g.as_deref().map(entries),
                        c: sub
                            .c
                            .as_ref()
                            .map(|c| entries(std::slice::from_ref(c)).into_iter().next().unwrap_or_default()),
                    });
                }
                let name = subs
                    .iter()
                    .map(|&i| spec.subsystems[i].name.as_str())
                    .collect::<Vec<_>>()
                    .join("+");
                Ok(Plant {
                    name,
                    layout,
                    kind: Kind::Subsystems(models),
                })
            }
        }
    }

    /// Number of integrated plant states.
    pub fn n_states(&self) -> usize {
        self.layout.n_states
    }

    /// Fills the derived signals of `env` from its states (and external signals).
    pub fn derive(&self, env: &mut [f64]) {
        if let Kind::Model { signals, .. } = &self.kind {
            let n = self.layout.n_states;
            for (k, s) in signals.iter().enumerate() {
                env[n + k] = s.eval(env);
            }
        }
    }

    /// The state derivative for a complete environment (states, derived signals, inputs and
    /// external signals filled in).
    pub fn deriv(&self, env: &[f64], dx: &mut [f64]) {
        match &self.kind {
            Kind::Model { dynamics, .. } => {
                for (d, e) in dx.iter_mut().zip(dynamics) {
                    *d = e.eval(env);
                }
            }
            Kind::Subsystems(models) => {
                let mut z = [0.0; 32];
                for m in models {
                    let p = m.premises.len();
                    for (zj, e) in z.iter_mut().zip(&m.premises) {
                        *zj = e.eval(env);
                    }
                    let z = &z[..p];
                    let dot = |row: &[Option<BoundExpr>], idx: &[usize]| -> f64 {
                        row.iter()
                            .zip(idx)
                            .filter_map(|(e, &k)| e.as_ref().map(|e| e.eval(z) * env[k]))
                            .sum::<f64>()
                    };
                    for (r, &si) in m.states.iter().enumerate() {
                        let mut v = dot(&m.a[r], &m.states) + dot(&m.b[r], &m.inputs);
                        if let Some(g) = &m.g {
                            v += dot(&g[r], &m.external);
                        }
                        if let Some(Some(c)) = m.c.as_ref().map(|c| &c[r]) {
                            v += c.eval(z);
                        }
                        dx[si] = v;
                    }
                }
            }
        }
    }
}
