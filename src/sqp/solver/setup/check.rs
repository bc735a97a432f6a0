//! The checks before a solve starts: the settings, the dimensions, the Jacobian and Hessian
//! patterns, the bounds and the starting point. A failed check is the solve's result
//! (`SqpStatus::InvalidProblem`); nothing here evaluates the NLP.

use super::super::finish::empty_result;
use super::super::StartPoint;
use crate::nlp::Nlp;
use crate::sqp::result::SqpResult;
use crate::sqp::settings::{HessianKind, SqpSettings};
use crate::sqp::status::SqpStatus;
use std::time::Instant;

/// The starting point (`start`'s or the NLP's initial point) once the settings and the
/// problem pass their checks; otherwise the result of the solve.
pub(super) fn validate(
    nlp: &dyn Nlp,
    settings: &SqpSettings,
    start: Option<&StartPoint>,
    started: Instant,
) -> Result<Vec<f64>, Box<SqpResult>> {
    let n = nlp.n_vars();
    let m = nlp.n_cons();
    let invalid = |message: String| {
        Box::new(empty_result(
            SqpStatus::InvalidProblem(message),
            n,
            m,
            started,
        ))
    };
    if let Err(e) = settings.validate() {
        return Err(invalid(e.to_string()));
    }
    let x_start = match start {
        Some(s) => s.x.clone(),
        None => nlp.initial_point(),
    };
    if let Err(message) = check_problem(nlp, &x_start) {
        return Err(invalid(message));
    }
    if settings.hessian == HessianKind::Exact && nlp.hessian_pattern().is_none() {
        return Err(invalid(
            "sqp.hessian = \"exact\" but the NLP provides no Hessian".into(),
        ));
    }
    Ok(x_start)
}

/// Checks dimensions, the Jacobian pattern and the bounds; returns a message on failure.
fn check_problem(nlp: &dyn Nlp, x0: &[f64]) -> Result<(), String> {
    let n = nlp.n_vars();
    let m = nlp.n_cons();
    let (xl, xu) = nlp.var_bounds();
    let (gl, gu) = nlp.con_bounds();
    if xl.len() != n || xu.len() != n {
        return Err(format!(
            "variable bounds have lengths {} and {}, expected {n}",
            xl.len(),
            xu.len()
        ));
    }
    if gl.len() != m || gu.len() != m {
        return Err(format!(
            "constraint bounds have lengths {} and {}, expected {m}",
            gl.len(),
            gu.len()
        ));
    }
    if x0.len() != n {
        return Err(format!(
            "initial point has length {}, expected {n}",
            x0.len()
        ));
    }
    if let Some(j) = x0.iter().position(|v| !v.is_finite()) {
        return Err(format!("initial point entry {j} is {}", x0[j]));
    }
    for (what, lo, hi) in [("variable", xl, xu), ("constraint", gl, gu)] {
        for i in 0..lo.len() {
            if lo[i].is_nan() || hi[i].is_nan() {
                return Err(format!("{what} {i} has a NaN bound"));
            }
            if lo[i] > hi[i] {
                return Err(format!(
                    "{what} {i} has lower bound {} above upper bound {}",
                    lo[i], hi[i]
                ));
            }
            if lo[i] == f64::INFINITY || hi[i] == f64::NEG_INFINITY {
                return Err(format!("{what} {i} has an impossible infinite bound"));
            }
        }
    }
    let p = nlp.jacobian_pattern();
    if p.n_rows != m || p.n_cols != n || p.col_ptr.len() != n + 1 {
        return Err("Jacobian pattern dimensions do not match the NLP".into());
    }
    if p.col_ptr[0] != 0 || p.col_ptr[n] != p.row_idx.len() {
        return Err("Jacobian pattern column pointers are inconsistent".into());
    }
    for j in 0..n {
        if p.col_ptr[j] > p.col_ptr[j + 1] {
            return Err("Jacobian pattern column pointers decrease".into());
        }
        let rows = &p.row_idx[p.col_ptr[j]..p.col_ptr[j + 1]];
        if rows.iter().any(|&r| r >= m) || rows.windows(2).any(|w| w[0] >= w[1]) {
            return Err(format!("Jacobian pattern column {j} has bad row indices"));
        }
    }
    if let Some(h) = nlp.hessian_pattern() {
        if h.n_rows != n
            || h.n_cols != n
            || h.col_ptr.len() != n + 1
            || h.col_ptr[n] != h.row_idx.len()
        {
            return Err("Hessian pattern dimensions do not match the NLP".into());
        }
        for j in 0..n {
            if h.col_ptr[j] > h.col_ptr[j + 1]
                || h.row_idx[h.col_ptr[j]..h.col_ptr[j + 1]]
                    .iter()
                    .any(|&r| r < j || r >= n)
            {
                return Err(format!(
                    "Hessian pattern column {j} is not lower triangular"
                ));
            }
        }
    }
    Ok(())
}
