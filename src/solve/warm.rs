//! Warm starts: carry a point from one NLP layout to another by the meaning of its variables
//! (phase, node, name), not by index, so a solve step that leaves out or adds constraints (and
//! so changes the mission block's copies) starts where the previous step ended. Local copies
//! take their original's value.
//!
//! Knows only variable labels; reading a solution file is the caller's business.

use crate::nlp::RowLabel;
use crate::transcribe::Plan;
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
