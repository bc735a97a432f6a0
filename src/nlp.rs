//! The NLP interface between the transcription (producer) and the SQP solver (consumer).
//!
//! Problem form: minimise f(x) subject to g_l <= g(x) <= g_u and x_l <= x <= x_u.
//! Infinite bounds are `f64::INFINITY` / `f64::NEG_INFINITY` (never huge finite numbers);
//! an equality row has g_l == g_u. The constraint Jacobian has a fixed sparsity pattern in
//! compressed sparse column (CSC) form, computed once. The variables are partitioned into
//! Hessian blocks: the Lagrangian Hessian has no entry between two different blocks, so a
//! block-wise quasi-Newton approximation is exact in structure.
//!
//! This module only defines the contract and small helpers; it knows neither how an NLP is
//! built (transcription) nor how it is solved (sqp).

use crate::diag::Span;
use std::ops::Range;

/// Sparsity pattern of an `n_rows x n_cols` matrix in CSC form: the row indices of column `j`
/// are `row_idx[col_ptr[j]..col_ptr[j+1]]`, strictly increasing within a column.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct CscPattern {
    pub n_rows: usize,
    pub n_cols: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
}

impl CscPattern {
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Builds a pattern from (row, col) pairs in any order; duplicates are merged.
    pub fn from_triplets(n_rows: usize, n_cols: usize, entries: &[(usize, usize)]) -> CscPattern {
        let mut sorted: Vec<(usize, usize)> = entries.iter().map(|&(r, c)| (c, r)).collect();
        sorted.sort_unstable();
        sorted.dedup();
        let mut col_ptr = vec![0usize; n_cols + 1];
        let mut row_idx = Vec::with_capacity(sorted.len());
        for &(c, r) in &sorted {
            col_ptr[c + 1] += 1;
            row_idx.push(r);
        }
        for j in 0..n_cols {
            col_ptr[j + 1] += col_ptr[j];
        }
        CscPattern {
            n_rows,
            n_cols,
            col_ptr,
            row_idx,
        }
    }

    /// Position of entry (row, col) in the value array, if it is in the pattern.
    pub fn find(&self, row: usize, col: usize) -> Option<usize> {
        let range = self.col_ptr[col]..self.col_ptr[col + 1];
        self.row_idx[range.clone()]
            .binary_search(&row)
            .ok()
            .map(|k| range.start + k)
    }
}

/// What a variable or a constraint row is, for reports and infeasibility messages:
/// e.g. phase `boost`, node 3, `continuity of m`, with the source span of its declaration.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct RowLabel {
    /// Phase name, or empty for mission-level rows and variables.
    pub phase: String,
    /// Shooting node or interval index within the phase, if the row belongs to one.
    pub node: Option<usize>,
    /// Human-readable name, e.g. `continuity of m`, `final perigee_alt == 600 [km]`, `payload2`.
    pub name: String,
    /// Where the row or variable was declared, if it came from source.
    pub span: Option<Span>,
    /// The unit its values are reported in (e.g. `kg`, `m/s`), empty when dimensionless.
    pub unit: String,
}

impl RowLabel {
    /// Where it is, for a log line: `phase boost node 3 continuity of m`, or the name alone.
    pub fn place(&self) -> String {
        let mut s = String::new();
        if !self.phase.is_empty() {
            s.push_str(&format!("phase {} ", self.phase));
        }
        if let Some(n) = self.node {
            s.push_str(&format!("node {n} "));
        }
        s.push_str(&self.name);
        s
    }
}

/// Why an evaluation failed (the one error value of every evaluating stage, `diag::EvalError`).
pub use crate::diag::EvalError;

/// Where a variable's nominal value (its scale) comes from; the SQP's log counts them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NominalSource {
    /// Given by the NLP (a declared `nominal`, or a generic NLP's own value).
    Given,
    /// The largest finite bound (or the guess, where it is larger).
    Bounds,
    /// The guess's magnitude: the variable has no finite non-zero bound.
    Guess,
    /// One declared unit: the guess is zero or smaller than one unit and there are no bounds,
    /// so a tiny guess does not make a tiny scale.
    UnitFloor,
}

impl NominalSource {
    pub fn describe(self) -> &'static str {
        match self {
            NominalSource::Given => "declared",
            NominalSource::Bounds => "bounds",
            NominalSource::Guess => "guess",
            NominalSource::UnitFloor => "one unit",
        }
    }
}

/// The NLP as the SQP sees it. All slices passed in have the documented lengths; an
/// implementation may cache work between `eval_functions` and `eval_derivatives` at the same
/// `x` but must return correct values whatever the call order.
pub trait Nlp {
    fn n_vars(&self) -> usize;
    fn n_cons(&self) -> usize;

    /// Variable bounds (`x_l`, `x_u`), each of length `n_vars`.
    fn var_bounds(&self) -> (&[f64], &[f64]);
    /// Constraint bounds (`g_l`, `g_u`), each of length `n_cons`.
    fn con_bounds(&self) -> (&[f64], &[f64]);

    /// The starting point (the guess), length `n_vars`.
    fn initial_point(&self) -> Vec<f64>;

    /// Objective value and constraint values `g` (length `n_cons`) at `x`.
    fn eval_functions(&mut self, x: &[f64], g: &mut [f64]) -> Result<f64, EvalError>;

    /// Objective gradient (length `n_vars`) and the Jacobian values in the order of
    /// `jacobian_pattern()` (length `nnz`) at `x`.
    fn eval_derivatives(
        &mut self,
        x: &[f64],
        grad_f: &mut [f64],
        jac_values: &mut [f64],
    ) -> Result<(), EvalError>;

    /// The fixed CSC pattern of the constraint Jacobian (`n_cons x n_vars`).
    fn jacobian_pattern(&self) -> &CscPattern;

    /// Called by the solver at its starting point and at every point it moves to, before it
    /// evaluates the derivatives there. An NLP whose functions rest on a discretisation it
    /// chooses itself (the shooting NLP's adaptive step sequences) keeps that discretisation
    /// fixed between calls, so that the functions are smooth and their derivatives exact along
    /// the solver's line search, and may re-choose it here: `Ok(true)` says it did, and the
    /// functions at `x` have changed (the solver evaluates them again). The default keeps
    /// nothing and returns `Ok(false)`.
    fn refresh(&mut self, _x: &[f64]) -> Result<bool, EvalError> {
        Ok(false)
    }

    /// Partition of `0..n_vars` into Hessian blocks, as contiguous ranges in increasing order.
    /// The default is one dense block (an unstructured NLP).
    // A one-element vector holding one range is meant here, not a vector of indices.
    #[allow(clippy::single_range_in_vec_init)]
    fn hessian_blocks(&self) -> Vec<Range<usize>> {
        vec![0..self.n_vars()]
    }

    /// Nominal magnitude of each variable (positive; 1.0 when nothing is known), used for
    /// scaling: the solver works with x / nominal.
    fn var_nominal(&self) -> Vec<f64> {
        vec![1.0; self.n_vars()]
    }

    /// Where each nominal value comes from (for the log); default: all given.
    fn var_nominal_sources(&self) -> Vec<NominalSource> {
        vec![NominalSource::Given; self.n_vars()]
    }

    /// Nominal magnitude of each constraint row, or `None` to let the solver choose
    /// (clipped gradient-based scaling). Continuity rows take their state's nominal value.
    fn con_nominal(&self) -> Vec<Option<f64>> {
        vec![None; self.n_cons()]
    }

    /// Labels of the variables (length `n_vars`); default: `x[i]`.
    fn var_labels(&self) -> Vec<RowLabel> {
        (0..self.n_vars())
            .map(|i| RowLabel {
                name: format!("x[{i}]"),
                ..Default::default()
            })
            .collect()
    }

    /// Labels of the constraint rows (length `n_cons`); default: `g[i]`.
    fn con_labels(&self) -> Vec<RowLabel> {
        (0..self.n_cons())
            .map(|i| RowLabel {
                name: format!("g[{i}]"),
                ..Default::default()
            })
            .collect()
    }

    /// Variables that stand for an integral the rows define (each enters one equality row,
    /// possibly through local copies). The SQP starts their rows' multipliers from
    /// stationarity (sqp/start.rs). Default: none.
    fn integral_vars(&self) -> Vec<usize> {
        Vec::new()
    }

    /// Lower-triangle CSC pattern of the exact Lagrangian Hessian, if the NLP provides one.
    fn hessian_pattern(&self) -> Option<&CscPattern> {
        None
    }

    /// Values of the exact Hessian of `obj_factor * f + sum(lambda_i * g_i)` in the order of
    /// `hessian_pattern()`. Only called when `hessian_pattern()` is `Some`.
    fn eval_hessian(
        &mut self,
        _x: &[f64],
        _obj_factor: f64,
        _lambda: &[f64],
        _values: &mut [f64],
    ) -> Result<(), EvalError> {
        Err(EvalError {
            instruction: None,
            message: "this NLP provides no exact Hessian".into(),
            span: None,
        })
    }
}
