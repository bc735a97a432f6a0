//! The second-order check of a KKT point, and the step that leaves a saddle.
//!
//! A point that passes the first-order test may be a saddle or a maximum: a start within the
//! tolerance of a stationary point (x = 0.001 for f = -x1 x2 x3), or a KKT point reached from
//! the wrong side (the maximum of a linear function on a circle). Before a problem small
//! enough for dense algebra (at most `MAX_DENSE` variables) whose NLP has an exact Hessian is
//! declared solved, the Hessian of the scaled Lagrangian is reduced to a null space of active
//! constraints' gradients, twice:
//!
//! * `Subspace::Strong`: equalities, and inequalities and bounds within `ACTIVE` of their bound
//!   whose multiplier is not negligible. Weakly active ones are left free, so the subspace
//!   reaches the directions that leave such a constraint (the critical cone's), as HS116 from
//!   its lower corner needs; a direction found here may point out of the feasible set, so
//!   both signs are tried.
//! * `Subspace::AllActive`: every active row and bound held. The subspace lies inside the
//!   critical cone, so negative curvature here proves that the point is not a local minimum.
//!
//! A clearly negative eigenvalue (below -`RELATIVE` times the largest magnitude, and below
//! -`ABSOLUTE`) gives a direction of descent to second order; a flat one (below `FLAT`) a
//! direction that second order cannot judge, probed for an actual decrease. The SQP steps along it
//! (backtracking on the l1 merit from one nominal unit, each trial projected back onto the
//! held rows by one minimum-norm Gauss-Newton step over the free variables) and iterates on. The
//! verdict (`Verdict`) is a step, a minimum, or a proven saddle (negative curvature in the
//! held subspace that no step could use, or escapes exhausted): the last ends the solve with
//! `SqpStatus::NotAMinimum`, never `converged`. This module decides nothing about first-order
//! convergence and keeps no state between calls.

use super::inf_norm;
use super::state::State;
use crate::nlp::CscPattern;
use crate::sqp::merit::{merit, row_violations};
use crate::sqp::qp::QpBounds;
use crate::sqp::scaling::ScaledNlp;
use nalgebra::{DMatrix, DVector};

/// Free variables beyond which the check is skipped (dense eigen-decompositions).
pub(super) const MAX_DENSE: usize = 200;
/// Escapes from saddle points in one solve (each also counts as an SQP iteration).
pub(super) const MAX_ESCAPES: usize = 20;
/// A multiplier below this times the largest one (and 1) counts as negligible: its row or
/// bound is weakly active.
const NEGLIGIBLE: f64 = 1e-6;
/// A row or bound this close to its bound (scaled) counts as active.
const ACTIVE: f64 = 1e-6;
/// Negative curvature must be below -RELATIVE x the largest eigenvalue magnitude...
const RELATIVE: f64 = 1e-6;
/// ...and below -ABSOLUTE (rounding in an all-but-zero Hessian is not curvature).
const ABSOLUTE: f64 = 1e-14;
/// A least curvature below this (scaled) is flat: a degenerate point (HS116 from its lower
/// corner: 14 active gradients in 13 variables, zero curvature on the one free direction)
/// where only a probe along the direction can tell.
const FLAT: f64 = 1e-8;
/// Along a flat direction a step must lower the merit by this much relative to max(1, |phi|).
const FLAT_DECREASE: f64 = 1e-8;

/// The direction of least curvature (scaled variables, unit infinity norm), when it is
/// clearly negative or flat.
pub(super) struct Curvature {
    pub eigenvalue: f64,
    pub direction: Vec<f64>,
    /// Clearly negative (module doc); otherwise flat: second order cannot tell, and only an
    /// actual decrease of the merit along it shows that the point is no minimum.
    pub negative: bool,
}

/// Which active constraints the reduced Hessian holds (module doc).
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Subspace {
    Strong,
    AllActive,
}

/// The outcome of the check at a point about to be declared a solution.
pub(super) enum Verdict {
    /// No clear negative curvature: a local minimum as far as second order can tell.
    Minimum,
    /// A step along negative curvature lowered the merit: iterate on from here.
    Escape(State, f64),
    /// Negative curvature (this eigenvalue) where every active constraint is held, and no
    /// usable step: not a local minimum.
    Saddle(f64),
}

/// The dense symmetric matrix of a lower-triangle CSC pattern's values.
fn dense(pattern: &CscPattern, values: &[f64], n: usize) -> DMatrix<f64> {
    let mut h = DMatrix::zeros(n, n);
    for j in 0..pattern.n_cols {
        for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
            let i = pattern.row_idx[k];
            h[(i, j)] = values[k];
            h[(j, i)] = values[k];
        }
    }
    h
}

/// The largest multiplier magnitude (scaled), at least 1: the reference for "negligible".
fn multiplier_scale(state: &State) -> f64 {
    state
        .lambda
        .iter()
        .chain(&state.nu)
        .fold(1.0f64, |m, v| m.max(v.abs()))
}

/// Rows held at `state`: equalities, and inequalities at a bound (with a multiplier that is
/// not negligible, for `Subspace::Strong`).
fn held_rows(state: &State, bounds: &QpBounds<'_>, subspace: Subspace) -> Vec<usize> {
    let negligible = NEGLIGIBLE * multiplier_scale(state);
    (0..state.g.len())
        .filter(|&i| {
            let (lo, hi, v) = (bounds.g_lower[i], bounds.g_upper[i], state.g[i]);
            let at_bound = (v - lo).abs() <= ACTIVE || (hi - v).abs() <= ACTIVE;
            lo == hi
                || at_bound
                    && (subspace == Subspace::AllActive || state.lambda[i].abs() > negligible)
        })
        .collect()
}

/// Variables not held at a bound (a weakly active bound is free for `Subspace::Strong`).
fn free_variables(state: &State, bounds: &QpBounds<'_>, subspace: Subspace) -> Vec<usize> {
    let negligible = NEGLIGIBLE * multiplier_scale(state);
    (0..state.x.len())
        .filter(|&j| {
            let at_bound = (state.x[j] - bounds.x_lower[j]).abs() <= ACTIVE
                || (bounds.x_upper[j] - state.x[j]).abs() <= ACTIVE;
            !at_bound || subspace == Subspace::Strong && state.nu[j].abs() <= negligible
        })
        .collect()
}

/// The dense Jacobian of `rows`, columns `free`.
fn jacobian(pattern: &CscPattern, jac: &[f64], rows: &[usize], free: &[usize]) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(rows.len(), free.len());
    for (c, &j) in free.iter().enumerate() {
        for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
            if let Ok(r) = rows.binary_search(&pattern.row_idx[k]) {
                a[(r, c)] = jac[k];
            }
        }
    }
    a
}

/// The most negative curvature of the reduced Hessian at `state`, if clearly negative.
fn negative_curvature(
    h_full: &DMatrix<f64>,
    problem: &ScaledNlp<'_>,
    state: &State,
    bounds: &QpBounds<'_>,
    subspace: Subspace,
) -> Option<Curvature> {
    let n = state.x.len();
    let free = free_variables(state, bounds, subspace);
    if free.is_empty() || free.len() > MAX_DENSE {
        return None;
    }
    let h = h_full.select_rows(&free).select_columns(&free);
    let rows = held_rows(state, bounds, subspace);
    // The null space of the active gradients: eigenvectors of A'A with (numerically) zero
    // eigenvalue; all of the free space without active rows.
    let z = if rows.is_empty() {
        DMatrix::identity(free.len(), free.len())
    } else {
        let a = jacobian(&problem.pattern, &state.jac, &rows, &free);
        let ata = a.transpose() * &a;
        let eigen = ata.symmetric_eigen();
        let largest = eigen.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let null: Vec<usize> = (0..free.len())
            .filter(|&k| eigen.eigenvalues[k].abs() <= 1e-12 * largest.max(f64::MIN_POSITIVE))
            .collect();
        if null.is_empty() {
            return None;
        }
        eigen.eigenvectors.select_columns(&null)
    };
    let reduced = z.transpose() * &h * &z;
    let eigen = reduced.clone().symmetric_eigen();
    let (k, &smallest) = eigen
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let largest = eigen.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let negative = smallest < -RELATIVE * largest && smallest < -ABSOLUTE;
    let flat = !negative && (smallest <= FLAT || smallest <= RELATIVE * largest);
    if !negative && !flat {
        return None;
    }
    let v: DVector<f64> = &z * eigen.eigenvectors.column(k);
    let mut direction = vec![0.0; n];
    for (c, &j) in free.iter().enumerate() {
        direction[j] = v[c];
    }
    let norm = inf_norm(&direction);
    if norm == 0.0 || !norm.is_finite() {
        return None;
    }
    // Downhill (or level) for the objective.
    let slope: f64 = direction.iter().zip(&state.grad).map(|(d, g)| d * g).sum();
    let sign = if slope > 0.0 { -1.0 } else { 1.0 };
    for d in &mut direction {
        *d *= sign / norm;
    }
    Some(Curvature {
        eigenvalue: smallest,
        direction,
        negative,
    })
}

/// One minimum-norm Gauss-Newton step from `x` back onto the rows of `rows` (their values
/// `g` at `x`, targets the nearer bound): x - A'(AA')^-1 r.
fn project(
    problem: &mut ScaledNlp<'_>,
    x: &mut [f64],
    g: &[f64],
    (rows, free): (&[usize], &[usize]),
    bounds: &QpBounds<'_>,
) -> Option<()> {
    if rows.is_empty() {
        return Some(());
    }
    let n = x.len();
    let mut grad = vec![0.0; n];
    let mut jac = vec![0.0; problem.pattern.nnz()];
    problem.eval_derivatives(x, &mut grad, &mut jac).ok()?;
    let a = jacobian(&problem.pattern, &jac, rows, free);
    let r = DVector::from_iterator(
        rows.len(),
        rows.iter().map(|&i| {
            let (lo, hi) = (bounds.g_lower[i], bounds.g_upper[i]);
            let target = if (g[i] - lo).abs() <= (g[i] - hi).abs() {
                lo
            } else {
                hi
            };
            g[i] - target
        }),
    );
    let aat = &a * a.transpose();
    let y = aat.pseudo_inverse(1e-12).ok()? * r;
    let dx = a.transpose() * y;
    for (c, &j) in free.iter().enumerate() {
        x[j] = (x[j] - dx[c]).clamp(bounds.x_lower[j], bounds.x_upper[j]);
    }
    Some(())
}

/// A point along the negative curvature (either sign: in `Subspace::Strong` one sign may
/// leave a weakly active constraint the wrong way) that lowers the l1 merit (with `weights`,
/// raised to twice the multipliers), or `None`. The new point's derivatives are evaluated; its
/// multipliers are the old ones.
fn escape(
    problem: &mut ScaledNlp<'_>,
    state: &State,
    curvature: &Curvature,
    weights: &[f64],
    bounds: &QpBounds<'_>,
    subspace: Subspace,
) -> Option<State> {
    let n = state.x.len();
    let m = state.g.len();
    let weights: Vec<f64> = weights
        .iter()
        .zip(&state.lambda)
        .map(|(w, l)| w.max(2.0 * l.abs()))
        .collect();
    let mut violations = Vec::with_capacity(m);
    row_violations(&state.g, bounds.g_lower, bounds.g_upper, &mut violations);
    let phi_0 = merit(state.f, &violations, &weights);
    let rows = held_rows(state, bounds, subspace);
    let free = free_variables(state, bounds, subspace);
    let mut g = vec![0.0; m];
    for sign in [1.0, -1.0] {
        let mut alpha = 1.0;
        for _ in 0..13 {
            let mut x: Vec<f64> = (0..n)
                .map(|j| {
                    (state.x[j] + sign * alpha * curvature.direction[j])
                        .clamp(bounds.x_lower[j], bounds.x_upper[j])
                })
                .collect();
            let projected = problem.eval_functions(&x, &mut g).is_ok()
                && project(problem, &mut x, &g, (&rows, &free), bounds).is_some();
            if let (true, Ok(f)) = (projected, problem.eval_functions(&x, &mut g)) {
                row_violations(&g, bounds.g_lower, bounds.g_upper, &mut violations);
                let phi = merit(f, &violations, &weights);
                // Sufficient decrease for a curvature step: a tenth of what the quadratic
                // model promises (half of alpha^2 times the eigenvalue); along a flat
                // direction, a decrease clear of rounding.
                let enough = if curvature.negative {
                    phi < phi_0 + 0.05 * alpha * alpha * curvature.eigenvalue
                } else {
                    phi < phi_0 - FLAT_DECREASE * phi_0.abs().max(1.0)
                };
                if enough {
                    return State::at(problem, x, state.lambda.clone(), state.nu.clone()).ok();
                }
            }
            alpha *= 0.5;
        }
    }
    None
}

/// The second-order verdict at `state` (module doc). `escapes_left`: whether a step may still
/// be taken; without one, negative curvature in the held subspace is still a saddle.
pub(super) fn verdict(
    problem: &mut ScaledNlp<'_>,
    hessian_pattern: &CscPattern,
    state: &State,
    weights: &[f64],
    bounds: &QpBounds<'_>,
    escapes_left: bool,
) -> Verdict {
    let n = state.x.len();
    if n > MAX_DENSE {
        return Verdict::Minimum;
    }
    let mut values = vec![0.0; hessian_pattern.nnz()];
    if problem
        .eval_hessian(&state.x, &state.lambda, hessian_pattern, &mut values)
        .is_err()
    {
        return Verdict::Minimum;
    }
    let h = dense(hessian_pattern, &values, n);
    for subspace in [Subspace::Strong, Subspace::AllActive] {
        let Some(curvature) = negative_curvature(&h, problem, state, bounds, subspace) else {
            continue;
        };
        if escapes_left {
            if let Some(next) = escape(problem, state, &curvature, weights, bounds, subspace) {
                return Verdict::Escape(next, curvature.eigenvalue);
            }
        }
        if subspace == Subspace::AllActive && curvature.negative {
            return Verdict::Saddle(curvature.eigenvalue);
        }
    }
    Verdict::Minimum
}
