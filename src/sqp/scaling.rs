//! Scaling of variables, objective and constraint rows, and the scaled view of the NLP the
//! rest of the solver works with.
//!
//! Variables: x = D x~ with D the NLP's `var_nominal()` (never Jacobian row norms, which
//! would break the identity blocks of continuity rows). Constraint rows: g~ = c g with
//! c = 1 / nominal where `con_nominal()` gives one, otherwise the clipped gradient-based factor
//! c = max(min_factor, min(1, max_gradient / ||row of J D||_inf)) at the starting point, as
//! IPOPT does; the objective gets the same gradient-based factor. Tolerances apply to the
//! scaled problem; this module converts results back. It knows nothing of QPs or Hessians.

// Loops index several parallel arrays (rows, bounds, scale factors) at once.
#![allow(clippy::needless_range_loop)]

use super::settings::SqpSettings;
use crate::nlp::{CscPattern, EvalError, Nlp, RowLabel};
use std::time::Instant;

/// Scale factors: x = var_scale * x~, f~ = obj_scale * f, g~ = con_scale * g.
#[derive(Clone, Debug, PartialEq)]
pub struct Scaling {
    pub var_scale: Vec<f64>,
    pub obj_scale: f64,
    pub con_scale: Vec<f64>,
    /// The rows whose factor is 1 / `con_nominal()` (the others are gradient-based).
    pub row_from_nominal: Vec<bool>,
}

impl Scaling {
    pub fn identity(n_vars: usize, n_cons: usize) -> Scaling {
        Scaling {
            var_scale: vec![1.0; n_vars],
            obj_scale: 1.0,
            con_scale: vec![1.0; n_cons],
            row_from_nominal: vec![false; n_cons],
        }
    }

    /// How many rows took their factor from `con_nominal()`.
    pub fn rows_from_nominal(&self) -> usize {
        self.row_from_nominal.iter().filter(|b| **b).count()
    }

    /// Computes the factors from the nominal values and the derivatives at the start
    /// (`grad_f`, `jac_values` unscaled, in the order of `pattern`).
    pub fn compute(
        settings: &SqpSettings,
        var_nominal: &[f64],
        con_nominal: &[Option<f64>],
        pattern: &CscPattern,
        grad_f: &[f64],
        jac_values: &[f64],
    ) -> Scaling {
        let n = pattern.n_cols;
        let m = pattern.n_rows;
        let var_scale: Vec<f64> = (0..n)
            .map(|j| {
                let v = var_nominal.get(j).copied().unwrap_or(1.0).abs();
                if v.is_finite() && v > 0.0 {
                    v
                } else {
                    1.0
                }
            })
            .collect();
        let clip = |norm: f64| -> f64 {
            if !(norm.is_finite()) || norm <= settings.scaling_max_gradient {
                1.0
            } else {
                (settings.scaling_max_gradient / norm).max(settings.scaling_min_factor)
            }
        };
        let grad_norm = grad_f
            .iter()
            .zip(&var_scale)
            .map(|(g, d)| (g * d).abs())
            .fold(0.0, f64::max);
        let obj_scale = clip(grad_norm);
        let mut row_norm = vec![0.0f64; m];
        for j in 0..n {
            for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                let i = pattern.row_idx[k];
                row_norm[i] = row_norm[i].max((jac_values[k] * var_scale[j]).abs());
            }
        }
        let mut row_from_nominal = vec![false; m];
        let con_scale = (0..m)
            .map(|i| match con_nominal.get(i).copied().flatten() {
                Some(v) if v.is_finite() && v.abs() > 0.0 => {
                    row_from_nominal[i] = true;
                    1.0 / v.abs()
                }
                _ => clip(row_norm[i]),
            })
            .collect();
        Scaling {
            var_scale,
            obj_scale,
            con_scale,
            row_from_nominal,
        }
    }
}

/// Evaluation counters and time spent in the NLP.
#[derive(Clone, Debug, Default)]
pub struct EvalCounts {
    pub functions: usize,
    pub derivatives: usize,
    pub hessians: usize,
    pub seconds: f64,
}

/// The NLP seen through the scaling: all vectors here are scaled unless named `unscaled`.
pub struct ScaledNlp<'a> {
    nlp: &'a mut dyn Nlp,
    pub scaling: Scaling,
    pub n_vars: usize,
    pub n_cons: usize,
    pub pattern: CscPattern,
    pub x_lower: Vec<f64>,
    pub x_upper: Vec<f64>,
    pub g_lower: Vec<f64>,
    pub g_upper: Vec<f64>,
    pub counts: EvalCounts,
    x_unscaled: Vec<f64>,
    lambda_unscaled: Vec<f64>,
}

fn first_non_finite(values: &[f64]) -> Option<usize> {
    values.iter().position(|v| !v.is_finite())
}

impl<'a> ScaledNlp<'a> {
    /// The NLP's label of variable `j` (for the log's closing notes).
    pub fn var_label(&self, j: usize) -> RowLabel {
        self.nlp.var_labels().swap_remove(j)
    }

    pub fn new(nlp: &'a mut dyn Nlp, pattern: CscPattern, scaling: Scaling) -> ScaledNlp<'a> {
        let n = pattern.n_cols;
        let m = pattern.n_rows;
        let (xl, xu) = nlp.var_bounds();
        let x_lower = (0..n).map(|j| xl[j] / scaling.var_scale[j]).collect();
        let x_upper = (0..n).map(|j| xu[j] / scaling.var_scale[j]).collect();
        let (gl, gu) = nlp.con_bounds();
        let g_lower = (0..m).map(|i| gl[i] * scaling.con_scale[i]).collect();
        let g_upper = (0..m).map(|i| gu[i] * scaling.con_scale[i]).collect();
        ScaledNlp {
            nlp,
            scaling,
            n_vars: n,
            n_cons: m,
            pattern,
            x_lower,
            x_upper,
            g_lower,
            g_upper,
            counts: EvalCounts::default(),
            x_unscaled: vec![0.0; n],
            lambda_unscaled: vec![0.0; m],
        }
    }

    pub fn unscale_x(&self, x: &[f64], out: &mut [f64]) {
        for j in 0..self.n_vars {
            out[j] = x[j] * self.scaling.var_scale[j];
        }
    }

    fn load_x(&mut self, x: &[f64]) {
        for j in 0..self.n_vars {
            self.x_unscaled[j] = x[j] * self.scaling.var_scale[j];
        }
    }

    /// Scaled objective and constraints at scaled `x`; a NaN or infinity is an error.
    pub fn eval_functions(&mut self, x: &[f64], g: &mut [f64]) -> Result<f64, EvalError> {
        self.load_x(x);
        let start = Instant::now();
        self.counts.functions += 1;
        let result = self.nlp.eval_functions(&self.x_unscaled, g);
        self.counts.seconds += start.elapsed().as_secs_f64();
        let f = result?;
        if !f.is_finite() {
            return Err(EvalError {
                instruction: None,
                message: format!("objective is {f}"),
                span: None,
            });
        }
        if let Some(i) = first_non_finite(g) {
            return Err(EvalError {
                instruction: None,
                message: format!("constraint {i} is {}", g[i]),
                span: None,
            });
        }
        for i in 0..self.n_cons {
            g[i] *= self.scaling.con_scale[i];
        }
        Ok(f * self.scaling.obj_scale)
    }

    /// `Nlp::refresh` at scaled `x`: whether the functions there changed.
    pub fn refresh(&mut self, x: &[f64]) -> Result<bool, EvalError> {
        self.load_x(x);
        let start = Instant::now();
        let result = self.nlp.refresh(&self.x_unscaled);
        self.counts.seconds += start.elapsed().as_secs_f64();
        result
    }

    /// Scaled objective gradient and Jacobian values at scaled `x`.
    pub fn eval_derivatives(
        &mut self,
        x: &[f64],
        grad_f: &mut [f64],
        jac_values: &mut [f64],
    ) -> Result<(), EvalError> {
        self.load_x(x);
        let start = Instant::now();
        self.counts.derivatives += 1;
        let result = self
            .nlp
            .eval_derivatives(&self.x_unscaled, grad_f, jac_values);
        self.counts.seconds += start.elapsed().as_secs_f64();
        result?;
        if let Some(j) = first_non_finite(grad_f) {
            return Err(EvalError {
                instruction: None,
                message: format!("objective gradient entry {j} is {}", grad_f[j]),
                span: None,
            });
        }
        if let Some(k) = first_non_finite(jac_values) {
            return Err(EvalError {
                instruction: None,
                message: format!("Jacobian entry {k} is {}", jac_values[k]),
                span: None,
            });
        }
        let s = &self.scaling;
        for j in 0..self.n_vars {
            grad_f[j] *= s.obj_scale * s.var_scale[j];
            for k in self.pattern.col_ptr[j]..self.pattern.col_ptr[j + 1] {
                jac_values[k] *= s.con_scale[self.pattern.row_idx[k]] * s.var_scale[j];
            }
        }
        Ok(())
    }

    pub fn hessian_pattern(&self) -> Option<CscPattern> {
        self.nlp.hessian_pattern().cloned()
    }

    /// Exact Hessian of the scaled Lagrangian f~ + lambda~' g~ in scaled variables, in the
    /// order of the NLP's lower-triangle `hessian_pattern`.
    pub fn eval_hessian(
        &mut self,
        x: &[f64],
        lambda: &[f64],
        pattern: &CscPattern,
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        self.load_x(x);
        for i in 0..self.n_cons {
            self.lambda_unscaled[i] = lambda[i] * self.scaling.con_scale[i];
        }
        let start = Instant::now();
        self.counts.hessians += 1;
        let result = self.nlp.eval_hessian(
            &self.x_unscaled,
            self.scaling.obj_scale,
            &self.lambda_unscaled,
            values,
        );
        self.counts.seconds += start.elapsed().as_secs_f64();
        result?;
        if let Some(k) = first_non_finite(values) {
            return Err(EvalError {
                instruction: None,
                message: format!("Hessian entry {k} is {}", values[k]),
                span: None,
            });
        }
        for j in 0..pattern.n_cols {
            for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                let i = pattern.row_idx[k];
                values[k] *= self.scaling.var_scale[i] * self.scaling.var_scale[j];
            }
        }
        Ok(())
    }

    pub fn hessian_blocks(&self) -> Vec<std::ops::Range<usize>> {
        self.nlp.hessian_blocks()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominal_rows_keep_their_factor_and_large_gradients_are_clipped() {
        // 2 x 2 Jacobian [[1e4, 0], [1, 2]] with x nominal (10, 1).
        let pattern = CscPattern::from_triplets(2, 2, &[(0, 0), (1, 0), (1, 1)]);
        let jac = [1e4, 1.0, 2.0];
        let grad = [1e3, 0.5];
        let s = Scaling::compute(
            &SqpSettings::default(),
            &[10.0, 1.0],
            &[None, Some(4.0)],
            &pattern,
            &grad,
            &jac,
        );
        assert_eq!(s.var_scale, vec![10.0, 1.0]);
        // ||grad D||_inf = 1e4 -> 100 / 1e4.
        assert!((s.obj_scale - 1e-2).abs() < 1e-15);
        // Row 0: ||J D|| = 1e5 -> 1e-3; row 1 from its nominal 4.
        assert!((s.con_scale[0] - 1e-3).abs() < 1e-15);
        assert_eq!(s.con_scale[1], 0.25);
        assert_eq!(s.rows_from_nominal(), 1);
    }
}
