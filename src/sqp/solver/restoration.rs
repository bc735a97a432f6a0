//! Feasibility restoration: what the SQP does before it calls a point locally infeasible.
//!
//! A point where the linearised constraints are inconsistent and no QP step reduces the
//! violation is a stationary point of the l1 violation *to first order* only. It may be a
//! maximum or a saddle of the violation (a start where a violated constraint's gradient
//! vanishes: x = 0 for x1^2 + x2^2 = 1), or the main iteration may have stalled there (a line
//! search that fails at an infeasible point comes here too). So the violation
//! theta(x) = sum_i viol_i(x) (scaled) is minimised from the point on its own: feasibility QPs
//! (identity Hessian, unit slack weight, no objective) with a backtracking line search on
//! theta, within what is left of `sqp.max_iterations`. Where no QP step predicts a decrease of
//! more than `sqp.tolerance` times theta, the point is probed by small displacements (a tenth
//! of max(|x~|, 1) per scaled variable, three sign patterns) that do not raise the violation
//! by more than a tenth: from a maximum or saddle of the violation the next QP then sees the
//! way down; a minimum draws the iteration back.
//!
//! The outcome: feasible to `sqp.feasibility_tolerance` (the SQP resumes from there), a
//! stationary point of the violation with the violation above the tolerance (then, and only
//! then, `LocallyInfeasible`), the iteration budget or the time spent. A stationary point or
//! a spent budget returns the least violated point seen. It owns no state between calls and
//! knows nothing of the objective.

use super::inf_norm;
use super::qps::{feasibility_qp, usable, usable_inexact, Qps};
use super::state::State;
use crate::nlp::EvalError;
use crate::sqp::log::IterationLog;
use crate::sqp::qp::QpBounds;
use crate::sqp::scaling::ScaledNlp;
use crate::sqp::settings::SqpSettings;
use crate::sqp::termination::violation;

/// Displacements tried at a first-order stationary point of the violation.
const PROBES: usize = 3;
/// The displacement, in nominal units (the variables are scaled).
const PROBE_SIZE: f64 = 0.1;
/// A probe is taken when the violation there is below this factor times the current one.
const PROBE_GROWTH: f64 = 1.1;

pub(super) enum Restored {
    /// The constraints hold to the feasibility tolerance at this point.
    Feasible(State),
    /// A stationary point of the violation (no QP step, no probe reduces it).
    Stationary(State),
    /// Its iteration budget spent without either.
    Budget(State),
    /// The time limit ran out.
    Time(State),
    /// The NLP could not be evaluated at an accepted point.
    Failed(EvalError, State),
}

/// The restoration's result and the iterations it took.
pub(super) struct Restoration {
    pub outcome: Restored,
    pub iterations: usize,
}

fn theta(g: &[f64], bounds: &QpBounds<'_>) -> (f64, f64) {
    violation(g, bounds.g_lower, bounds.g_upper)
}

/// The k-th probe around `x`: each variable moved by `PROBE_SIZE` of its size, with signs
/// alternating by index (k = 0), the opposite (k = 1), or all positive (k = 2), kept in the box.
fn probe(x: &[f64], k: usize, bounds: &QpBounds<'_>) -> Vec<f64> {
    (0..x.len())
        .map(|j| {
            let sign = match k {
                0 if j % 2 == 1 => -1.0,
                1 if j % 2 == 0 => -1.0,
                _ => 1.0,
            };
            let v = x[j] + sign * PROBE_SIZE * x[j].abs().max(1.0);
            v.clamp(bounds.x_lower[j], bounds.x_upper[j])
        })
        .collect()
}

/// Minimises the l1 violation from `state` (module doc), in at most `budget` iterations (what
/// is left of `sqp.max_iterations`). A stationary point or a spent budget returns the least violated
/// point seen, not the last one (a probe may have raised the violation a little).
pub(super) fn restore(
    problem: &mut ScaledNlp<'_>,
    qps: &mut Qps,
    bounds: &QpBounds<'_>,
    mut state: State,
    (settings, budget): (&SqpSettings, usize),
    time_left: f64,
    log: &mut IterationLog<'_>,
) -> Restoration {
    let started = std::time::Instant::now();
    let n = state.x.len();
    let m = state.g.len();
    let mut probes_left = PROBES;
    let mut g_trial = vec![0.0; m];
    let iterations = budget;
    let mut best: Option<(f64, State)> = None;
    for iteration in 0..iterations {
        let (worst, sum) = theta(&state.g, bounds);
        if best.as_ref().is_none_or(|(b, _)| sum < *b) {
            best = Some((sum, state.clone()));
        }
        if worst <= settings.feasibility_tolerance {
            log.detail(&format!(
                "restoration: feasible after {iteration} iterations (violation {worst:.1e})"
            ));
            return Restoration {
                outcome: Restored::Feasible(state),
                iterations: iteration,
            };
        }
        let left = time_left - started.elapsed().as_secs_f64();
        if left <= 0.0 {
            return Restoration {
                outcome: Restored::Time(least_violated(best, state)),
                iterations: iteration,
            };
        }
        let qp = feasibility_qp(qps, bounds, &state, left);
        let step_ok = usable(qp.status) || usable_inexact(&qp);
        // The linear model's decrease of the violation (the proximal term aside).
        let predicted = if step_ok { sum - qp.slack_sum } else { 0.0 };
        let mut accepted = None;
        if step_ok && inf_norm(&qp.step) > 0.0 && predicted > settings.tolerance * sum {
            let mut alpha = 1.0;
            while alpha >= settings.min_step_length {
                let x: Vec<f64> = (0..n)
                    .map(|j| {
                        (state.x[j] + alpha * qp.step[j])
                            .clamp(bounds.x_lower[j], bounds.x_upper[j])
                    })
                    .collect();
                if problem.eval_functions(&x, &mut g_trial).is_ok() {
                    let (_, trial) = theta(&g_trial, bounds);
                    if trial <= sum - 1e-4 * alpha * predicted {
                        accepted = Some(x);
                        break;
                    }
                }
                alpha *= 0.5;
            }
        }
        if accepted.is_none() {
            // First-order stationary for the violation: a minimum, or a maximum or saddle
            // that a small displacement leaves.
            while probes_left > 0 && accepted.is_none() {
                let k = PROBES - probes_left;
                probes_left -= 1;
                let x = probe(&state.x, k, bounds);
                if problem.eval_functions(&x, &mut g_trial).is_ok() {
                    let (_, trial) = theta(&g_trial, bounds);
                    // Not only a decrease: at a maximum of a constraint with a vanishing
                    // gradient the other rows may grow a little, and what the probe buys is
                    // a linearisation that sees the way down (the next QP decides).
                    if trial < PROBE_GROWTH * sum {
                        log.detail(&format!(
                            "restoration: probe {k} leaves a stationary point of the violation \
                             ({sum:.3e} -> {trial:.3e})"
                        ));
                        accepted = Some(x);
                    }
                }
            }
        }
        let Some(x) = accepted else {
            log.detail(&format!(
                "restoration: stationary point of the violation {sum:.3e} after {iteration} \
                 iterations"
            ));
            return Restoration {
                outcome: Restored::Stationary(least_violated(best, state)),
                iterations: iteration,
            };
        };
        match State::at(problem, x, vec![0.0; m], vec![0.0; n]) {
            Ok(s) => state = s,
            Err(e) => {
                return Restoration {
                    outcome: Restored::Failed(e, state),
                    iterations: iteration,
                }
            }
        }
    }
    Restoration {
        outcome: Restored::Budget(least_violated(best, state)),
        iterations,
    }
}

/// The least violated of the best point seen and `last`.
fn least_violated(best: Option<(f64, State)>, last: State) -> State {
    match best {
        Some((_, b)) => b,
        None => last,
    }
}
