//! Starting multipliers for a cold start: the rows whose multipliers stationarity already
//! fixes at the starting point.
//!
//! Stationarity reads, column by column, `grad_j + sum_r a_rj lambda_r = 0` for a variable
//! `j` strictly inside its bounds. When all of a column's rows are equalities and all but one
//! of their multipliers are known, that column fixes the last one. The propagation starts
//! from the variables the NLP names as integrals (`Nlp::integral_vars`): the cost reads an
//! integral's variable, which enters one row (its local copy's tie); the copy enters that
//! tie and the integral's own row, so the integral row's multiplier is the cost's weight.
//! The exact Hessian of the first iteration then sees the integrand's curvature instead of
//! none at all. From there a control in one continuity row and the integral row fixes that
//! continuity row (hypersensitive: one state, one control).
//!
//! Why only from integrals: a cost on a final state fixes the last interval's continuity
//! multiplier the same way, but with every other costate still zero the first Hessian gets
//! one interval's curvature, which costs iterations (moon lander 4 -> 5, Goddard 41 -> 42).
//!
//! The identities hold at every KKT point whose bounds on those variables are inactive; at
//! the start they are an estimate. A row two columns would fix differently keeps the first
//! value. This file must not touch multipliers the caller supplied (a warm start is left
//! alone by the solver), and it evaluates nothing.

// The CSC loops index the pattern's row indices and the Jacobian values together.
#![allow(clippy::needless_range_loop)]

use crate::nlp::CscPattern;

/// The bounds the rule reads (scaled, as the solver holds them).
pub struct StartBounds<'a> {
    pub x_lower: &'a [f64],
    pub x_upper: &'a [f64],
    pub g_lower: &'a [f64],
    pub g_upper: &'a [f64],
}

/// Sets the multipliers stationarity determines (module doc), starting from the `seeds`
/// columns (the NLP's `integral_vars`) and counting only the Jacobian entries nonzero at `x`:
/// the mission's event tapes list every mission input they might read. Returns the number of
/// rows set to a nonzero value.
pub fn determined_multipliers(
    pattern: &CscPattern,
    jac: &[f64],
    grad: &[f64],
    x: &[f64],
    bounds: &StartBounds<'_>,
    seeds: &[usize],
    lambda: &mut [f64],
) -> usize {
    let (n, m) = (pattern.n_cols, lambda.len());
    let equality = |r: usize| bounds.g_lower[r] == bounds.g_upper[r];
    // A column takes part when it is strictly inside its bounds and all its rows are
    // equalities: an inequality's multiplier is unknown until its activity is.
    let usable: Vec<bool> = (0..n)
        .map(|j| {
            bounds.x_lower[j] < x[j]
                && x[j] < bounds.x_upper[j]
                && (pattern.col_ptr[j]..pattern.col_ptr[j + 1])
                    .all(|k| jac[k] == 0.0 || equality(pattern.row_idx[k]))
        })
        .collect();
    // The usable columns of each row (the transpose, for the propagation).
    let mut row_ptr = vec![0usize; m + 1];
    for j in (0..n).filter(|&j| usable[j]) {
        for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
            if jac[k] != 0.0 {
                row_ptr[pattern.row_idx[k] + 1] += 1;
            }
        }
    }
    for r in 0..m {
        row_ptr[r + 1] += row_ptr[r];
    }
    let mut fill = row_ptr.clone();
    let mut row_cols = vec![0usize; row_ptr[m]];
    let mut unknown = vec![0usize; n];
    for j in (0..n).filter(|&j| usable[j]) {
        for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
            if jac[k] != 0.0 {
                let r = pattern.row_idx[k];
                row_cols[fill[r]] = j;
                fill[r] += 1;
                unknown[j] += 1;
            }
        }
    }
    let mut known = vec![false; m];
    let mut queue: Vec<usize> = seeds
        .iter()
        .copied()
        .filter(|&j| j < n && usable[j] && unknown[j] == 1)
        .collect();
    let mut set = 0;
    while let Some(j) = queue.pop() {
        if unknown[j] != 1 {
            // Its last row was fixed by another column meanwhile.
            continue;
        }
        let mut residual = grad[j];
        let mut last = None;
        for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
            let r = pattern.row_idx[k];
            if jac[k] == 0.0 {
                continue;
            }
            if known[r] {
                residual += jac[k] * lambda[r];
            } else {
                last = Some((r, jac[k]));
            }
        }
        let Some((r, a)) = last else { continue };
        let value = -residual / a;
        known[r] = true;
        if value.is_finite() {
            lambda[r] = value;
            if value != 0.0 {
                set += 1;
            }
        }
        for &c in &row_cols[row_ptr[r]..row_ptr[r + 1]] {
            unknown[c] -= 1;
            if unknown[c] == 1 {
                queue.push(c);
            }
        }
    }
    set
}

#[cfg(test)]
mod tests {
    use super::*;

    const INF: f64 = f64::INFINITY;

    /// min 0.5 p s.t. p - q = 0 (row 0, a local copy), q - u^2 = 0 (row 1), u = 3 (row 2):
    /// p fixes row 0 (-0.5), then q fixes row 1 (-0.5) through the chain; u's rows are 1
    /// (now known) and 2, so u's stationarity 0 + (-2u)(-0.5) + lambda_2 = 0 fixes row 2
    /// (-3 at u = 3).
    #[test]
    fn a_chain_of_ties_reaches_the_integral_row() {
        // Columns: p (row 0), q (rows 0, 1), u (rows 1, 2).
        let pattern = CscPattern {
            n_rows: 3,
            n_cols: 3,
            col_ptr: vec![0, 1, 3, 5],
            row_idx: vec![0, 0, 1, 1, 2],
        };
        let u = 3.0;
        let jac = vec![1.0, -1.0, 1.0, -2.0 * u, 1.0];
        let grad = vec![0.5, 0.0, 0.0];
        let bounds = StartBounds {
            x_lower: &[-INF; 3],
            x_upper: &[INF; 3],
            g_lower: &[0.0, 0.0, 3.0],
            g_upper: &[0.0, 0.0, 3.0],
        };
        let mut lambda = vec![0.0; 3];
        let set = determined_multipliers(
            &pattern,
            &jac,
            &grad,
            &[9.0, 9.0, u],
            &bounds,
            &[0],
            &mut lambda,
        );
        assert_eq!(set, 3);
        assert_eq!(lambda, vec![-0.5, -0.5, -3.0]);
        // The Lagrangian gradient vanishes: these are the KKT multipliers of the problem.
        for j in 0..3 {
            let r: f64 = (pattern.col_ptr[j]..pattern.col_ptr[j + 1])
                .map(|k| jac[k] * lambda[pattern.row_idx[k]])
                .sum();
            assert!((grad[j] + r).abs() < 1e-15);
        }
    }

    /// Inequality rows, variables at a bound and structural zeros stop the propagation.
    #[test]
    fn inequalities_and_active_bounds_are_not_used() {
        // Columns: 0 -> row 0 (an inequality), 1 -> row 1 (the variable at its lower bound),
        // 2 -> rows 2 and 3 with a structural zero in row 3.
        let pattern = CscPattern {
            n_rows: 4,
            n_cols: 3,
            col_ptr: vec![0, 1, 2, 4],
            row_idx: vec![0, 1, 2, 3],
        };
        let jac = vec![1.0, 1.0, 2.0, 0.0];
        let grad = vec![1.0, 1.0, 1.0];
        let bounds = StartBounds {
            x_lower: &[-INF, 0.0, -INF],
            x_upper: &[INF; 3],
            g_lower: &[-INF, 0.0, 0.0, 0.0],
            g_upper: &[0.0; 4],
        };
        let mut lambda = vec![0.0; 4];
        let x = [0.5, 0.0, 0.5];
        let set =
            determined_multipliers(&pattern, &jac, &grad, &x, &bounds, &[0, 1, 2], &mut lambda);
        assert_eq!(set, 1);
        assert_eq!(lambda, vec![0.0, 0.0, -0.5, 0.0]);
    }
}
