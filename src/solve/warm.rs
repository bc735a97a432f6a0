//! Warm starts: carry a point from one NLP layout to another by the meaning of its variables
//! (phase, node, name), not by index, so a solve step that leaves out or adds constraints (and
//! so changes the mission block's copies) starts where the previous step ended. Local copies
//! take their original's value.
//!
//! Also reads an earlier solution (`from_solution`, the `--warm-start` file's document) into
//! values by variable meaning. Reading the file is the caller's business.

use super::{SolveConfig, WarmValues};
use crate::builtins::BuiltinLibrary;
use crate::ir::Program;
use crate::nlp::{Nlp, RowLabel};
use crate::report::{self, Solution};
use crate::sqp::{SqpResult, StartPoint};
use crate::transcribe::{
    self, controls::Kind, layout::VarMeaning, FrozenSteps, IntegratorChoice, Plan, Shooting,
};
use std::collections::HashMap;

fn key(label: &RowLabel) -> (String, Option<usize>, String) {
    (label.phase.clone(), label.node, label.name.clone())
}

/// Values of every non-copy variable of `plan` at `x`, keyed by label.
pub fn by_label(plan: &Plan, x: &[f64]) -> HashMap<(String, Option<usize>, String), f64> {
    (0..x.len())
        .filter(|&v| plan.vars.copy_of[v].is_none())
        .map(|v| (key(&plan.vars.labels[v]), x[v]))
        .collect()
}

/// The multipliers of a solved step by the meaning of their rows and variables, for the next
/// step of the solve sequence: a row or bound that both steps have starts at its multiplier,
/// so the next step does not begin with the stationarity error of zero multipliers. Rows that
/// share a label (a local copy's row in every node block, `copy of duration`) are told apart by
/// their order among those rows.
#[derive(Clone, Debug, Default)]
pub struct WarmMultipliers {
    rows: HashMap<Occurrence, f64>,
    bounds: HashMap<Occurrence, f64>,
}

/// A label and how many rows (or variables) before it carry the same label.
type Occurrence = ((String, Option<usize>, String), usize);

/// Each label's occurrence key, in order.
fn occurrences<'a>(labels: impl Iterator<Item = &'a RowLabel>) -> Vec<Occurrence> {
    let mut seen: HashMap<(String, Option<usize>, String), usize> = HashMap::new();
    labels
        .map(|label| {
            let k = key(label);
            let count = seen.entry(k.clone()).or_insert(0);
            *count += 1;
            (k, *count - 1)
        })
        .collect()
}

impl WarmMultipliers {
    /// The multipliers `lambda` (rows) and `nu` (variable bounds) of a point of `plan`,
    /// unscaled as the SQP's result gives them.
    pub fn of(plan: &Plan, lambda: &[f64], nu: &[f64]) -> Option<WarmMultipliers> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if lambda.len() != plan.rows.labels.len()
            || nu.len() != plan.vars.labels.len()
            || !finite(lambda)
            || !finite(nu)
        {
            return None;
        }
        let rows = occurrences(plan.rows.labels.iter());
        let bounds = occurrences(plan.vars.labels.iter());
        Some(WarmMultipliers {
            rows: rows.into_iter().zip(lambda.iter().copied()).collect(),
            bounds: bounds.into_iter().zip(nu.iter().copied()).collect(),
        })
    }

    /// Start multipliers for `plan` (rows, bounds): the carried value where the label is in
    /// both steps, zero elsewhere.
    pub fn apply(&self, plan: &Plan) -> (Vec<f64>, Vec<f64>) {
        let lookup =
            |map: &HashMap<Occurrence, f64>, at: Occurrence| map.get(&at).copied().unwrap_or(0.0);
        let rows = occurrences(plan.rows.labels.iter())
            .into_iter()
            .map(|at| lookup(&self.rows, at))
            .collect();
        let bounds = occurrences(plan.vars.labels.iter())
            .into_iter()
            .map(|at| lookup(&self.bounds, at))
            .collect();
        (rows, bounds)
    }
}

/// What one solve step hands the next: the point by variable meaning, the multipliers by row
/// and variable meaning, and the frozen integrator steps (taken when the grid and the
/// integrator settings are the same, so that the next step starts on the same functions).
#[derive(Default)]
pub struct Carry {
    values: Option<super::WarmValues>,
    multipliers: Option<WarmMultipliers>,
    /// The frozen steps and the integrator they were chosen by.
    steps: Option<(FrozenSteps, IntegratorChoice)>,
}

impl Carry {
    /// A first step's start: the values of a warm-start file, if any.
    pub fn from_values(values: Option<super::WarmValues>) -> Carry {
        Carry {
            values,
            ..Carry::default()
        }
    }

    /// The start of the next step's NLP `shooting`, integrated by `integrator` (whose initial
    /// point it also sets).
    pub fn start(&self, shooting: &mut Shooting, integrator: &IntegratorChoice) -> StartPoint {
        match &self.steps {
            Some((steps, chosen_by)) if chosen_by == integrator => {
                shooting.adopt_steps(steps);
            }
            _ => {}
        }
        let mut x = shooting.initial_point();
        if let Some(values) = &self.values {
            apply(shooting.plan(), values, &mut x);
            shooting.set_initial_point(x.clone());
        }
        let (constraint_multipliers, bound_multipliers) =
            match self.multipliers.as_ref().map(|m| m.apply(shooting.plan())) {
                Some((rows, bounds)) => (Some(rows), Some(bounds)),
                None => (None, None),
            };
        StartPoint {
            x,
            constraint_multipliers,
            bound_multipliers,
        }
    }

    /// Keeps what a solved step hands on (nothing of a point that is not finite).
    pub fn keep(&mut self, shooting: &Shooting, integrator: &IntegratorChoice, result: &SqpResult) {
        if !result.x.iter().all(|v| v.is_finite()) {
            return;
        }
        let plan = shooting.plan();
        self.values = Some(by_label(plan, &result.x));
        self.steps = shooting
            .frozen_steps()
            .map(|steps| (steps.clone(), integrator.clone()));
        self.multipliers = WarmMultipliers::of(
            plan,
            &result.constraint_multipliers,
            &result.bound_multipliers,
        );
    }
}

/// Overwrites `x` (a point of `plan`) with the values `from` has for the same labels; copies
/// then follow their originals. Returns how many variables were carried over.
pub fn apply(
    plan: &Plan,
    from: &HashMap<(String, Option<usize>, String), f64>,
    x: &mut [f64],
) -> usize {
    let mut carried = 0;
    for (v, value) in x.iter_mut().enumerate() {
        if plan.vars.copy_of[v].is_some() {
            continue;
        }
        if let Some(&from_value) = from.get(&key(&plan.vars.labels[v])) {
            let (lo, hi) = (plan.vars.lower[v], plan.vars.upper[v]);
            *value = from_value.clamp(lo.min(hi), hi.max(lo));
            carried += 1;
        }
    }
    for v in 0..x.len() {
        if let Some(orig) = plan.vars.copy_of[v] {
            x[v] = x[orig];
        }
    }
    carried
}

/// Linear interpolation of (tau, values) at `t` (clamped to the ends; `tau` increasing).
/// Also the mesh refinement's (`mesh/carry.rs`).
pub(super) fn interpolate(tau: &[f64], values: &[f64], t: f64) -> Option<f64> {
    let n = tau.len().min(values.len());
    if n == 0 {
        return None;
    }
    if t <= tau[0] {
        return Some(values[0]);
    }
    if t >= tau[n - 1] {
        return Some(values[n - 1]);
    }
    let k = tau[..n].partition_point(|&x| x < t).max(1);
    let w = match tau[k] > tau[k - 1] {
        true => (t - tau[k - 1]) / (tau[k] - tau[k - 1]),
        false => 0.0,
    };
    Some(values[k - 1] * (1.0 - w) + values[k] * w)
}

/// A solution file's values for the variables of the mission's first layout, by meaning:
/// node states interpolated in τ (the grid may differ), control values at the knots,
/// parameters by name, phase durations from the phase times.
pub fn from_solution(
    sol: &Solution,
    program: &Program,
    library: &BuiltinLibrary,
    config: &SolveConfig,
) -> Result<WarmValues, String> {
    let options = config.transcribe_options(&[]);
    let plan = transcribe::assemble(program, library, &options).map_err(|d| d.message)?;
    let mut values = WarmValues::new();
    let mut put = |plan: &Plan, var: usize, value: f64| {
        let l = &plan.vars.labels[var];
        values.insert((l.phase.clone(), l.node, l.name.clone()), value);
    };
    for (k, &var) in plan.param_vars.iter().enumerate() {
        if let Some(p) = sol
            .parameters
            .iter()
            .find(|p| p.name == plan.param_names[k])
        {
            put(&plan, var, p.value);
        }
    }
    for p in &plan.phases {
        let Some(sp) = sol.phases.iter().find(|s| s.name == p.name) else {
            continue;
        };
        for (i, name) in p.state_names.iter().enumerate() {
            let Some(series) = sp.nodes.states.iter().find(|s| &s.name == name) else {
                continue;
            };
            for (j, &tau) in p.node_tau.iter().enumerate() {
                if let Some(v) = interpolate(&sp.nodes.tau, &series.values, tau) {
                    put(&plan, p.node_var[j] + i, v);
                }
            }
        }
        for grid in &p.controls {
            let Some(ck) = sp.control_knots.iter().find(|c| c.name == grid.name) else {
                continue;
            };
            for (k, &var) in grid.knot_vars.iter().enumerate() {
                let tau = match grid.kind {
                    Kind::Linear => grid.knots[k],
                    Kind::Constant => 0.5 * (grid.knots[k] + grid.knots[k + 1]),
                };
                let v = if ck.kind == report::solution::CONTROL_CONSTANT {
                    let seg = ck
                        .tau
                        .windows(2)
                        .position(|w| tau >= w[0] && tau <= w[1])
                        .unwrap_or(0);
                    ck.values.get(seg).copied()
                } else {
                    interpolate(&ck.tau, &ck.values, tau)
                };
                if let Some(v) = v {
                    put(&plan, var, v);
                }
            }
        }
        if let Some(var) = plan.vars.find(VarMeaning::Duration { phase: p.phase }) {
            put(&plan, var, sp.t_end - sp.t_start);
        }
    }
    Ok(values)
}
