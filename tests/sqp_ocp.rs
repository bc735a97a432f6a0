//! NLPs with optimal-control structure, written directly as NLPs with their stage blocks:
//! a discretised double integrator (checked against the closed-form solution of its KKT
//! system) and a forced pendulum with control bounds (nonlinear dynamics; checked across
//! the Hessian options and by an independent feasibility evaluation). Both exercise the
//! per-block quasi-Newton updates.

// Loops index several parallel arrays at once.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};
use ocp::nlp::{CscPattern, EvalError, Nlp};
use ocp::sqp::{solve, HessianKind, SqpSettings, SqpStatus};
use std::ops::Range;

/// Stage k holds (position, velocity, control) for k < N and (position, velocity) at N.
/// Explicit Euler: p+ = p + h v, v+ = v + h (u - c sin p); c = 0 is the double integrator.
/// Objective h * sum u^2. p_0 = v_0 = 0 and the final state are fixed by bounds.
struct Stages {
    n_intervals: usize,
    h: f64,
    gravity: f64,
    x_lower: Vec<f64>,
    x_upper: Vec<f64>,
    g_bounds: Vec<f64>,
    pattern: CscPattern,
}

impl Stages {
    fn new(n_intervals: usize, duration: f64, gravity: f64, final_p: f64, u_max: f64) -> Stages {
        let n = 3 * n_intervals + 2;
        let m = 2 * n_intervals;
        let mut x_lower = vec![f64::NEG_INFINITY; n];
        let mut x_upper = vec![f64::INFINITY; n];
        for k in 0..n_intervals {
            x_lower[3 * k + 2] = -u_max;
            x_upper[3 * k + 2] = u_max;
        }
        for j in [0, 1] {
            x_lower[j] = 0.0;
            x_upper[j] = 0.0;
        }
        x_lower[n - 2] = final_p;
        x_upper[n - 2] = final_p;
        x_lower[n - 1] = 0.0;
        x_upper[n - 1] = 0.0;
        let mut entries = Vec::new();
        for k in 0..n_intervals {
            let (rp, rv) = (2 * k, 2 * k + 1);
            let (p, v, u, p1, v1) = (3 * k, 3 * k + 1, 3 * k + 2, 3 * k + 3, 3 * k + 4);
            entries.extend([(rp, p1), (rp, p), (rp, v), (rv, v1), (rv, v), (rv, u)]);
            if gravity != 0.0 {
                entries.push((rv, p));
            }
        }
        Stages {
            n_intervals,
            h: duration / n_intervals as f64,
            gravity,
            x_lower,
            x_upper,
            g_bounds: vec![0.0; m],
            pattern: CscPattern::from_triplets(m, n, &entries),
        }
    }

    fn residuals(&self, x: &[f64], g: &mut [f64]) {
        for k in 0..self.n_intervals {
            let (p, v, u, p1, v1) = (
                x[3 * k],
                x[3 * k + 1],
                x[3 * k + 2],
                x[3 * k + 3],
                x[3 * k + 4],
            );
            g[2 * k] = p1 - p - self.h * v;
            g[2 * k + 1] = v1 - v - self.h * (u - self.gravity * p.sin());
        }
    }
}

impl Nlp for Stages {
    fn n_vars(&self) -> usize {
        3 * self.n_intervals + 2
    }
    fn n_cons(&self) -> usize {
        2 * self.n_intervals
    }
    fn var_bounds(&self) -> (&[f64], &[f64]) {
        (&self.x_lower, &self.x_upper)
    }
    fn con_bounds(&self) -> (&[f64], &[f64]) {
        (&self.g_bounds, &self.g_bounds)
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.0; self.n_vars()]
    }
    fn eval_functions(&mut self, x: &[f64], g: &mut [f64]) -> Result<f64, EvalError> {
        self.residuals(x, g);
        Ok((0..self.n_intervals)
            .map(|k| self.h * x[3 * k + 2] * x[3 * k + 2])
            .sum())
    }
    fn eval_derivatives(
        &mut self,
        x: &[f64],
        grad: &mut [f64],
        jac: &mut [f64],
    ) -> Result<(), EvalError> {
        grad.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..self.n_intervals {
            grad[3 * k + 2] = 2.0 * self.h * x[3 * k + 2];
        }
        for j in 0..self.n_vars() {
            for idx in self.pattern.col_ptr[j]..self.pattern.col_ptr[j + 1] {
                let row = self.pattern.row_idx[idx];
                let k = row / 2;
                let (p, v, u, p1, v1) = (3 * k, 3 * k + 1, 3 * k + 2, 3 * k + 3, 3 * k + 4);
                jac[idx] = if row.is_multiple_of(2) {
                    match j {
                        _ if j == p1 => 1.0,
                        _ if j == p => -1.0,
                        _ if j == v => -self.h,
                        _ => 0.0,
                    }
                } else {
                    match j {
                        _ if j == v1 => 1.0,
                        _ if j == v => -1.0,
                        _ if j == u => -self.h,
                        _ if j == p => self.h * self.gravity * x[p].cos(),
                        _ => 0.0,
                    }
                };
            }
        }
        Ok(())
    }
    fn jacobian_pattern(&self) -> &CscPattern {
        &self.pattern
    }
    fn hessian_blocks(&self) -> Vec<Range<usize>> {
        let mut blocks: Vec<Range<usize>> =
            (0..self.n_intervals).map(|k| 3 * k..3 * k + 3).collect();
        blocks.push(3 * self.n_intervals..3 * self.n_intervals + 2);
        blocks
    }
}

/// The exact Hessian of the pendulum, by hand: d2/du2 of h u^2 is 2h, d2/dp2 of the
/// velocity row is -h c sin p (times its multiplier).
struct WithHessian {
    inner: Stages,
    pattern: CscPattern,
}

impl WithHessian {
    fn new(inner: Stages) -> WithHessian {
        let n = inner.n_vars();
        let entries: Vec<(usize, usize)> = (0..n).map(|j| (j, j)).collect();
        WithHessian {
            pattern: CscPattern::from_triplets(n, n, &entries),
            inner,
        }
    }
}

impl Nlp for WithHessian {
    fn n_vars(&self) -> usize {
        self.inner.n_vars()
    }
    fn n_cons(&self) -> usize {
        self.inner.n_cons()
    }
    fn var_bounds(&self) -> (&[f64], &[f64]) {
        self.inner.var_bounds()
    }
    fn con_bounds(&self) -> (&[f64], &[f64]) {
        self.inner.con_bounds()
    }
    fn initial_point(&self) -> Vec<f64> {
        self.inner.initial_point()
    }
    fn eval_functions(&mut self, x: &[f64], g: &mut [f64]) -> Result<f64, EvalError> {
        self.inner.eval_functions(x, g)
    }
    fn eval_derivatives(
        &mut self,
        x: &[f64],
        grad: &mut [f64],
        jac: &mut [f64],
    ) -> Result<(), EvalError> {
        self.inner.eval_derivatives(x, grad, jac)
    }
    fn jacobian_pattern(&self) -> &CscPattern {
        self.inner.jacobian_pattern()
    }
    fn hessian_blocks(&self) -> Vec<Range<usize>> {
        self.inner.hessian_blocks()
    }
    fn hessian_pattern(&self) -> Option<&CscPattern> {
        Some(&self.pattern)
    }
    fn eval_hessian(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        values.iter_mut().for_each(|v| *v = 0.0);
        let s = &self.inner;
        for k in 0..s.n_intervals {
            values[3 * k + 2] = obj_factor * 2.0 * s.h;
            values[3 * k] = lambda[2 * k + 1] * (-s.h * s.gravity * x[3 * k].sin());
        }
        Ok(())
    }
}

#[test]
fn double_integrator_matches_the_closed_form_kkt_solution() {
    let n_intervals = 40;
    let mut nlp = Stages::new(n_intervals, 1.0, 0.0, 1.0, f64::INFINITY);
    let mut log = Vec::new();
    let result = solve(&mut nlp, &SqpSettings::default(), &mut log);
    let log = String::from_utf8_lossy(&log);
    assert_eq!(result.status, SqpStatus::Converged, "{log}");
    assert_eq!(result.hessian_stats.n_blocks, n_intervals + 1);
    assert!(result.hessian_stats.sr1_updates + result.hessian_stats.bfgs_updates > 0);

    // Independent solution: the equality-constrained QP's KKT system, with the fixed
    // variables as equality rows, solved densely by nalgebra.
    let n = nlp.n_vars();
    let m = nlp.n_cons();
    let fixed: Vec<usize> = (0..n)
        .filter(|&j| nlp.x_lower[j] == nlp.x_upper[j])
        .collect();
    let rows = m + fixed.len();
    let mut kkt = DMatrix::zeros(n + rows, n + rows);
    let mut rhs = DVector::zeros(n + rows);
    for k in 0..n_intervals {
        kkt[(3 * k + 2, 3 * k + 2)] = 2.0 * nlp.h;
    }
    let mut jac = vec![0.0; nlp.pattern.nnz()];
    let mut grad = vec![0.0; n];
    nlp.eval_derivatives(&vec![0.0; n], &mut grad, &mut jac)
        .unwrap();
    for j in 0..n {
        for idx in nlp.pattern.col_ptr[j]..nlp.pattern.col_ptr[j + 1] {
            let i = nlp.pattern.row_idx[idx];
            kkt[(n + i, j)] = jac[idx];
            kkt[(j, n + i)] = jac[idx];
        }
    }
    for (r, &j) in fixed.iter().enumerate() {
        kkt[(n + m + r, j)] = 1.0;
        kkt[(j, n + m + r)] = 1.0;
        rhs[n + m + r] = nlp.x_lower[j];
    }
    let solution = kkt.lu().solve(&rhs).expect("the KKT matrix is nonsingular");
    for j in 0..n {
        let error = (result.x[j] - solution[j]).abs() / (1.0 + solution[j].abs());
        assert!(error < 1e-5, "x[{j}]: {} vs {}", result.x[j], solution[j]);
    }
    let objective: f64 = (0..n_intervals)
        .map(|k| nlp.h * solution[3 * k + 2].powi(2))
        .sum();
    assert!(((result.objective - objective) / objective).abs() < 1e-6);
}

#[test]
fn forced_pendulum_with_control_bounds_agrees_across_hessians() {
    let n_intervals = 30;
    let build = || Stages::new(n_intervals, 3.0, 1.0, std::f64::consts::FRAC_PI_2, 0.9);
    let mut objectives = Vec::new();
    for kind in [
        HessianKind::BlockSr1,
        HessianKind::BlockBfgs,
        HessianKind::DenseBfgs,
        HessianKind::Exact,
    ] {
        let mut nlp = WithHessian::new(build());
        let settings = SqpSettings {
            hessian: kind,
            ..SqpSettings::default()
        };
        let mut log = Vec::new();
        let result = solve(&mut nlp, &settings, &mut log);
        let log = String::from_utf8_lossy(&log);
        assert_eq!(result.status, SqpStatus::Converged, "{kind:?}\n{log}");
        // Independent feasibility check.
        let mut g = vec![0.0; nlp.n_cons()];
        nlp.inner.residuals(&result.x, &mut g);
        assert!(
            g.iter().all(|v| v.abs() < 1e-8),
            "{kind:?}: continuity residual"
        );
        let u: Vec<f64> = (0..n_intervals).map(|k| result.x[3 * k + 2]).collect();
        assert!(u.iter().all(|v| v.abs() <= 0.9 + 1e-9));
        if kind == HessianKind::BlockSr1 {
            assert_eq!(result.hessian_stats.n_blocks, n_intervals + 1);
            assert!(
                result.hessian_stats.sr1_updates > 0,
                "{:?}",
                result.hessian_stats
            );
        }
        objectives.push(result.objective);
    }
    for o in &objectives {
        assert!(
            ((o - objectives[0]) / objectives[0]).abs() < 1e-6,
            "{objectives:?}"
        );
    }
}
