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
use crate::nlp::RowLabel;
use crate::report::{self, Solution};
use crate::transcribe::{self, controls::Kind, layout::VarMeaning, Plan};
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

/// Linear interpolation of (tau, values) at `t` (clamped to the ends).
fn interpolate(tau: &[f64], values: &[f64], t: f64) -> Option<f64> {
    if tau.is_empty() || values.is_empty() {
        return None;
    }
    let n = tau.len().min(values.len());
    if t <= tau[0] {
        return Some(values[0]);
    }
    for k in 1..n {
        if t <= tau[k] {
            let w = (t - tau[k - 1]) / (tau[k] - tau[k - 1]);
            return Some(values[k - 1] * (1.0 - w) + values[k] * w);
        }
    }
    Some(values[n - 1])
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
