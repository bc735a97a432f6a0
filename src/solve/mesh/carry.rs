//! The warm start of a refinement round: a solved point and its multipliers carried onto the
//! next round's grid by time, not by index.
//!
//! Node states are the old trajectory's, integrated to the new node from the old node before
//! it (interpolated linearly between the old nodes where that fails); control knots take the old
//! control's value at their place (a segment's value at its midpoint, a linear control
//! between its knots); everything not on a grid (parameters, durations, integrals) goes by
//! label. Multipliers follow the same rule per row name: the continuity rows' (the costates)
//! are interpolated, those of the rows and bounds that hold at one node or on one segment
//! (path and node bounds, knot bounds) are interpolated per unit of τ and multiplied by the
//! new node's or segment's width, since they approximate a measure. Rows off any grid
//! (events, links, mission constraints) go by label and occurrence.
//!
//! Owns this interpolation only; the grids come from `grid.rs`.

use crate::nlp::RowLabel;
use crate::sqp::StartPoint;
use crate::transcribe::controls::{ControlGrid, Kind};
use crate::transcribe::layout::{RowKind, VarMeaning};
use crate::transcribe::plan::PhasePlan;
use crate::transcribe::{Plan, Shooting};
use std::collections::HashMap;

/// The old trajectory's states at each new node: (phase id, node) -> states.
type NodeStates = HashMap<(usize, usize), Vec<f64>>;

/// Integrates the old solution to every node of `new` (linear interpolation between the old
/// nodes where that fails).
fn node_states(new: &Plan, old_nlp: &mut Shooting, x: &[f64]) -> NodeStates {
    let mut out = NodeStates::new();
    for np in &new.phases {
        let Some(pi) = old_nlp
            .plan()
            .phases
            .iter()
            .position(|p| p.phase == np.phase)
        else {
            continue;
        };
        if let Ok(states) = old_nlp.states_at(x, pi, &np.node_tau) {
            for (j, s) in states.into_iter().enumerate() {
                if !s.is_empty() {
                    out.insert((np.phase, j), s);
                }
            }
        }
    }
    out
}

/// A solved point: values, row multipliers and bound multipliers.
pub struct Point<'a> {
    pub x: &'a [f64],
    pub lambda: &'a [f64],
    pub nu: &'a [f64],
}

/// A solved point of a plan.
struct Solved<'a> {
    plan: &'a Plan,
    x: &'a [f64],
    lambda: &'a [f64],
    nu: &'a [f64],
}

/// The start of `new` from the point `at` of `old_nlp`.
pub fn start_on(new: &Plan, old_nlp: &mut Shooting, at: &Point) -> StartPoint {
    let states = node_states(new, old_nlp, at.x);
    let old = &Solved {
        plan: old_nlp.plan(),
        x: at.x,
        lambda: at.lambda,
        nu: at.nu,
    };
    let x = values(new, old, &states);
    let multipliers_ok = old.lambda.len() == old.plan.rows.len()
        && old.nu.len() == old.plan.vars.len()
        && old.lambda.iter().chain(old.nu).all(|v| v.is_finite());
    let (rows, bounds) = match multipliers_ok {
        true => (
            Some(row_multipliers(new, old)),
            Some(bound_multipliers(new, old)),
        ),
        false => (None, None),
    };
    StartPoint {
        x,
        constraint_multipliers: rows,
        bound_multipliers: bounds,
    }
}

fn phase_of(plan: &Plan, phase: usize) -> Option<&PhasePlan> {
    plan.phases.iter().find(|p| p.phase == phase)
}

/// A series `(tau, value)` sorted by tau, split for `warm::interpolate`.
fn sorted(mut pairs: Vec<(f64, f64)>) -> (Vec<f64>, Vec<f64>) {
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    pairs.into_iter().unzip()
}

fn interpolate((tau, values): &(Vec<f64>, Vec<f64>), t: f64) -> Option<f64> {
    crate::solve::warm::interpolate(tau, values, t)
}

/// Where knot `k` of `g` sits in τ, and the width it stands for.
fn knot_place(g: &ControlGrid, k: usize) -> Option<(f64, f64)> {
    let n = g.knots.len();
    match g.kind {
        Kind::Constant if k + 1 < n => Some((
            0.5 * (g.knots[k] + g.knots[k + 1]),
            g.knots[k + 1] - g.knots[k],
        )),
        Kind::Linear if k < n => {
            let left = if k > 0 {
                g.knots[k] - g.knots[k - 1]
            } else {
                0.0
            };
            let right = if k + 1 < n {
                g.knots[k + 1] - g.knots[k]
            } else {
                0.0
            };
            Some((g.knots[k], 0.5 * (left + right)))
        }
        _ => None,
    }
}

/// The width of τ node `j` stands for: half of each neighbouring interval.
fn node_width(p: &PhasePlan, j: usize) -> f64 {
    let t = &p.node_tau;
    let left = if j > 0 { t[j] - t[j - 1] } else { 0.0 };
    let right = if j + 1 < t.len() {
        t[j + 1] - t[j]
    } else {
        0.0
    };
    (0.5 * (left + right)).max(1e-300)
}

/// A row's or variable's label as a key: (phase, node, name).
type Key = (String, Option<usize>, String);

fn key(l: &RowLabel) -> Key {
    (l.phase.clone(), l.node, l.name.clone())
}

/// The values of `new`'s variables from `old`.
fn values(new: &Plan, old: &Solved, states: &NodeStates) -> Vec<f64> {
    let by_label = crate::solve::warm::by_label(old.plan, old.x);
    let mut x = new.vars.guess.clone();
    for (v, meaning) in new.vars.meaning.iter().enumerate() {
        let value = match *meaning {
            VarMeaning::Copy { .. } => continue,
            VarMeaning::NodeState { phase, node, state } => match states.get(&(phase, node)) {
                Some(s) => s.get(state).copied(),
                None => node_value(new, old, phase, node, state),
            },
            VarMeaning::ControlKnot {
                phase,
                control,
                knot,
            } => knot_value(new, old, phase, control, knot),
            _ => by_label.get(&key(&new.vars.labels[v])).copied(),
        };
        if let Some(value) = value.filter(|v| v.is_finite()) {
            let (lo, hi) = (new.vars.lower[v], new.vars.upper[v]);
            x[v] = value.clamp(lo.min(hi), hi.max(lo));
        }
    }
    for v in 0..x.len() {
        if let Some(orig) = new.vars.copy_of[v] {
            x[v] = x[orig];
        }
    }
    x
}

fn node_value(new: &Plan, old: &Solved, phase: usize, node: usize, state: usize) -> Option<f64> {
    let (np, op) = (phase_of(new, phase)?, phase_of(old.plan, phase)?);
    let values: Vec<f64> = op.node_var.iter().map(|&var| old.x[var + state]).collect();
    crate::solve::warm::interpolate(&op.node_tau, &values, *np.node_tau.get(node)?)
}

fn knot_value(new: &Plan, old: &Solved, phase: usize, control: usize, knot: usize) -> Option<f64> {
    let (np, op) = (phase_of(new, phase)?, phase_of(old.plan, phase)?);
    let (tau, _) = knot_place(np.controls.get(control)?, knot)?;
    let g = op.controls.get(control)?;
    Some(g.affine_at(tau, g.piece_at(tau)).eval(old.x))
}

/// A multiplier series per (phase, name, occurrence at its node), with each value's τ; for
/// measure-like rows the value per unit of τ.
type Series = HashMap<(String, String, usize), Vec<(f64, f64)>>;

/// Each row's place on a grid: (τ, width when measure-like), or `None` off the grids.
fn row_place(plan: &Plan, row: usize) -> Option<(f64, Option<f64>)> {
    let l = &plan.rows.labels[row];
    let node = l.node?;
    let p = plan.phases.iter().find(|p| p.name == l.phase)?;
    let tau = *p.node_tau.get(node)?;
    let measure = matches!(plan.rows.kind[row], RowKind::Path | RowKind::NodeBound);
    Some((tau, measure.then(|| node_width(p, node))))
}

/// Occurrence of each row's (phase, node, name) among the rows before it.
fn occurrences(labels: &[RowLabel]) -> Vec<usize> {
    let mut seen: HashMap<(String, Option<usize>, String), usize> = HashMap::new();
    labels
        .iter()
        .map(|l| {
            let c = seen.entry(key(l)).or_insert(0);
            *c += 1;
            *c - 1
        })
        .collect()
}

fn row_multipliers(new: &Plan, old: &Solved) -> Vec<f64> {
    let old_occ = occurrences(&old.plan.rows.labels);
    let mut series: Series = HashMap::new();
    let mut off_grid: HashMap<(Key, usize), f64> = HashMap::new();
    for (r, l) in old.plan.rows.labels.iter().enumerate() {
        match row_place(old.plan, r) {
            Some((tau, width)) => series
                .entry((l.phase.clone(), l.name.clone(), old_occ[r]))
                .or_default()
                .push((tau, old.lambda[r] / width.unwrap_or(1.0))),
            None => {
                off_grid.insert((key(l), old_occ[r]), old.lambda[r]);
            }
        }
    }
    let series: HashMap<_, _> = series.into_iter().map(|(k, v)| (k, sorted(v))).collect();
    let new_occ = occurrences(&new.rows.labels);
    (0..new.rows.len())
        .map(|r| {
            let l = &new.rows.labels[r];
            match row_place(new, r) {
                Some((tau, width)) => series
                    .get(&(l.phase.clone(), l.name.clone(), new_occ[r]))
                    .and_then(|s| interpolate(s, tau))
                    .map_or(0.0, |v| v * width.unwrap_or(1.0)),
                None => off_grid.get(&(key(l), new_occ[r])).copied().unwrap_or(0.0),
            }
        })
        .collect()
}

/// A variable's place on a grid: (phase, τ, width, which series), for node states and knots.
fn var_place(plan: &Plan, v: usize) -> Option<(usize, f64, f64, usize)> {
    match plan.vars.meaning[v] {
        VarMeaning::NodeState { phase, node, state } => {
            let p = phase_of(plan, phase)?;
            Some((phase, *p.node_tau.get(node)?, node_width(p, node), state))
        }
        VarMeaning::ControlKnot {
            phase,
            control,
            knot,
        } => {
            let p = phase_of(plan, phase)?;
            let (tau, width) = knot_place(p.controls.get(control)?, knot)?;
            Some((phase, tau, width.max(1e-300), p.n_states + control))
        }
        _ => None,
    }
}

fn bound_multipliers(new: &Plan, old: &Solved) -> Vec<f64> {
    let mut series: HashMap<(usize, usize), Vec<(f64, f64)>> = HashMap::new();
    let mut off_grid: HashMap<(String, Option<usize>, String), f64> = HashMap::new();
    for v in 0..old.plan.vars.len() {
        match var_place(old.plan, v) {
            Some((phase, tau, width, which)) => series
                .entry((phase, which))
                .or_default()
                .push((tau, old.nu[v] / width)),
            None if old.plan.vars.copy_of[v].is_none() => {
                off_grid.insert(key(&old.plan.vars.labels[v]), old.nu[v]);
            }
            None => {}
        }
    }
    let series: HashMap<_, _> = series.into_iter().map(|(k, v)| (k, sorted(v))).collect();
    (0..new.vars.len())
        .map(|v| match var_place(new, v) {
            Some((phase, tau, width, which)) => series
                .get(&(phase, which))
                .and_then(|s| interpolate(s, tau))
                .map_or(0.0, |m| m * width),
            None if new.vars.copy_of[v].is_none() => off_grid
                .get(&key(&new.vars.labels[v]))
                .copied()
                .unwrap_or(0.0),
            None => 0.0,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{interpolate, sorted};

    #[test]
    fn interpolation_is_linear_inside_and_constant_beyond_the_ends() {
        let s = sorted(vec![(1.0, 0.0), (0.0, 1.0), (0.5, 2.0)]);
        assert_eq!(interpolate(&s, -1.0), Some(1.0));
        assert_eq!(interpolate(&s, 0.25), Some(1.5));
        assert_eq!(interpolate(&s, 0.75), Some(1.0));
        assert_eq!(interpolate(&s, 2.0), Some(0.0));
        assert_eq!(interpolate(&sorted(vec![]), 0.3), None);
    }
}
