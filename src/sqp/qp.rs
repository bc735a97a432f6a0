//! QP subproblems in Clarabel: the structure (cones, row layout, sparse patterns) built
//! once per solve, the data filled in per iteration, and Clarabel's answer mapped back to a
//! step and multipliers.
//!
//! The QP in the step d (scaled variables):
//!   minimise 1/2 d' B d + grad' d (+ weight * sum of elastic slacks)
//!   s.t. g_l - c <= J d (+ s_lo - s_up) <= g_u - c,   x_l - x <= d <= x_u - x,
//! with c = g(x) (or the second-order-correction constant). Clarabel's form is
//! A z + s = b, s in K: equality rows and fixed variables go to the ZeroCone; every finite
//! one-sided bound is one NonnegativeCone row (a two-sided row is two rows, one per finite
//! side); infinite bounds have no row. Clarabel does not warm-start and its data updates keep
//! the set-up scaling, so a fresh solver is set up for every QP (the symbolic work is cheap
//! next to the numeric factorisations). A QP may first be tried on the last QP's active set
//! (`predict.rs`). This module knows nothing of line searches.

// Loops index several parallel arrays (rows, bounds, scale factors) at once.
#![allow(clippy::needless_range_loop)]
// `vec![0..n]` is one Hessian block covering all variables, as intended.
#![allow(clippy::single_range_in_vec_init)]

use super::least_norm::Activity;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use std::ops::Range;

mod predict;
pub use predict::KeptSolver;

/// Where an entry of A takes its value from.
#[derive(Clone, Copy, Debug)]
enum Source {
    /// Jacobian value number k, negated or not.
    Jacobian {
        k: usize,
        negate: bool,
    },
    Constant(f64),
}

/// The row and column structure of one kind of QP (normal or elastic).
pub struct QpLayout {
    pub n_vars: usize,
    pub n_cons: usize,
    /// Elastic slack columns (after the n_vars step columns).
    pub n_slacks: usize,
    pub n_rows: usize,
    pub n_zero_rows: usize,
    eq_row: Vec<Option<usize>>,
    up_row: Vec<Option<usize>>,
    lo_row: Vec<Option<usize>>,
    fix_row: Vec<Option<usize>>,
    ub_row: Vec<Option<usize>>,
    lb_row: Vec<Option<usize>>,
    /// Elastic slack columns of each row's lower and upper side (elastic layout only).
    slack_lo: Vec<Option<usize>>,
    slack_up: Vec<Option<usize>>,
    a_col_ptr: Vec<usize>,
    a_row_idx: Vec<usize>,
    a_source: Vec<Source>,
    p_col_ptr: Vec<usize>,
    p_row_idx: Vec<usize>,
}

/// Bounds of the scaled problem, as the layout needs them.
pub struct QpBounds<'a> {
    pub x_lower: &'a [f64],
    pub x_upper: &'a [f64],
    pub g_lower: &'a [f64],
    pub g_upper: &'a [f64],
}

/// What the QP data are built from at one iteration.
pub struct QpData<'a> {
    pub x: &'a [f64],
    /// The constraint constant c (g(x), or the second-order-correction constant).
    pub constraint_constant: &'a [f64],
    pub jac_values: &'a [f64],
    /// Linear term on the step variables.
    pub gradient: &'a [f64],
    /// Upper triangle of B in the order of the layout's P pattern.
    pub hessian_upper: &'a [f64],
    /// Weight of every elastic slack (ignored by the normal layout).
    pub slack_weight: f64,
    /// The rho of an augmented P (`augment.rs`: `hessian_upper` then holds
    /// B + rho A_E'A_E + delta I): the equality rows' multipliers are shifted by
    /// rho a_r'd back to those of B. Zero otherwise.
    pub augmentation: f64,
    /// The held rows of an augmented P (`augment.rs`): NonnegativeCone row r (a one-sided
    /// constraint row or a variable bound) and its right-hand side b_r. P holds
    /// rho a_r a_r' and the linear term -rho b_r a_r, the proximal term
    /// rho/2 (a_r'd - b_r)^2, which is zero with a zero gradient where the answer holds the
    /// row: its multiplier is B's, up to the shift rho (a_r'd - b_r) of an answer near the
    /// row's bound rather than on it.
    pub held: &'a [(usize, f64)],
}

/// Clarabel's answer, in SQP terms.
pub struct QpSolution {
    pub status: SolverStatus,
    pub step: Vec<f64>,
    /// Constraint multipliers lambda (sign convention of `result.rs`).
    pub lambda: Vec<f64>,
    /// Bound multipliers nu.
    pub nu: Vec<f64>,
    /// Sum of the elastic slacks (0 for the normal QP).
    pub slack_sum: f64,
    /// The elastic slacks of each row, both sides added (empty for the normal QP).
    pub row_slacks: Vec<f64>,
    pub iterations: u32,
    pub primal_residual: f64,
    pub dual_residual: f64,
    /// Per NonnegativeCone row (in layout order): whether the answer holds it active
    /// (multiplier above slack). Empty when Clarabel gave no answer.
    pub active: Vec<bool>,
    /// Whether the answer came from a predicted active set (`predict.rs`).
    pub predicted: bool,
}

/// The Clarabel settings used for every QP (documented in docs/solver.md).
pub struct QpOptions {
    pub max_iterations: u32,
    pub tolerance: f64,
    pub time_limit: f64,
}

/// The rows of Clarabel's A that each side of a constraint and each variable bound takes
/// (`None`: no row), in cone order: the zero cone (equality rows, then fixed variables), then
/// one NonnegativeCone row per finite side of the other rows, then of the other variables.
struct Rows {
    eq_row: Vec<Option<usize>>,
    up_row: Vec<Option<usize>>,
    lo_row: Vec<Option<usize>>,
    fix_row: Vec<Option<usize>>,
    ub_row: Vec<Option<usize>>,
    lb_row: Vec<Option<usize>>,
    n_zero_rows: usize,
    /// Rows so far (the slacks' sign rows follow).
    n_rows: usize,
}

impl Rows {
    fn new(bounds: &QpBounds<'_>, n: usize, m: usize) -> Rows {
        let mut n_rows = 0usize;
        fn next_row(counter: &mut usize) -> usize {
            *counter += 1;
            *counter - 1
        }
        let mut eq_row = vec![None; m];
        let mut up_row = vec![None; m];
        let mut lo_row = vec![None; m];
        let mut fix_row = vec![None; n];
        let mut ub_row = vec![None; n];
        let mut lb_row = vec![None; n];
        // Zero cone first: equality rows, then fixed variables.
        for i in 0..m {
            if bounds.g_lower[i] == bounds.g_upper[i] {
                eq_row[i] = Some(next_row(&mut n_rows));
            }
        }
        for j in 0..n {
            if bounds.x_lower[j] == bounds.x_upper[j] {
                fix_row[j] = Some(next_row(&mut n_rows));
            }
        }
        let n_zero_rows = n_rows;
        for i in 0..m {
            if eq_row[i].is_none() {
                if bounds.g_upper[i].is_finite() {
                    up_row[i] = Some(next_row(&mut n_rows));
                }
                if bounds.g_lower[i].is_finite() {
                    lo_row[i] = Some(next_row(&mut n_rows));
                }
            }
        }
        for j in 0..n {
            if fix_row[j].is_none() {
                if bounds.x_upper[j].is_finite() {
                    ub_row[j] = Some(next_row(&mut n_rows));
                }
                if bounds.x_lower[j].is_finite() {
                    lb_row[j] = Some(next_row(&mut n_rows));
                }
            }
        }
        Rows {
            eq_row,
            up_row,
            lo_row,
            fix_row,
            ub_row,
            lb_row,
            n_zero_rows,
            n_rows,
        }
    }

    /// The rows of constraint `i`'s sides in the order eq, up, lo, each with whether its
    /// entries are negated (the lower side's row holds -J d).
    fn of_constraint(&self, i: usize) -> [(Option<usize>, bool); 3] {
        [
            (self.eq_row[i], false),
            (self.up_row[i], false),
            (self.lo_row[i], true),
        ]
    }
}

/// The elastic slack columns of each row's lower and upper side (elastic layout only).
struct Slacks {
    lo: Vec<Option<usize>>,
    up: Vec<Option<usize>>,
    count: usize,
}

impl Slacks {
    fn new(bounds: &QpBounds<'_>, m: usize, elastic: bool) -> Slacks {
        let mut lo = vec![None; m];
        let mut up = vec![None; m];
        let mut count = 0;
        if elastic {
            for i in 0..m {
                if bounds.g_lower[i].is_finite() {
                    lo[i] = Some(count);
                    count += 1;
                }
                if bounds.g_upper[i].is_finite() {
                    up[i] = Some(count);
                    count += 1;
                }
            }
        }
        Slacks { lo, up, count }
    }
}

/// A in CSC form with the source of every entry.
struct AMatrix {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    source: Vec<Source>,
}

impl AMatrix {
    /// The step columns: the Jacobian's entries in the constraint rows, the unit entries of
    /// the bound rows; entries sorted by row within each column.
    fn step_columns(pattern: &crate::nlp::CscPattern, rows: &Rows, n_slacks: usize) -> AMatrix {
        let n = pattern.n_cols;
        let mut a = AMatrix {
            col_ptr: Vec::with_capacity(n + n_slacks + 1),
            row_idx: Vec::new(),
            source: Vec::new(),
        };
        a.col_ptr.push(0);
        let mut column: Vec<(usize, Source)> = Vec::new();
        for j in 0..n {
            column.clear();
            for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                let i = pattern.row_idx[k];
                for (row, negate) in rows.of_constraint(i) {
                    if let Some(r) = row {
                        column.push((r, Source::Jacobian { k, negate }));
                    }
                }
            }
            if let Some(r) = rows.fix_row[j] {
                column.push((r, Source::Constant(1.0)));
            }
            if let Some(r) = rows.ub_row[j] {
                column.push((r, Source::Constant(1.0)));
            }
            if let Some(r) = rows.lb_row[j] {
                column.push((r, Source::Constant(-1.0)));
            }
            column.sort_by_key(|e| e.0);
            for &(r, s) in &column {
                a.row_idx.push(r);
                a.source.push(s);
            }
            a.col_ptr.push(a.row_idx.len());
        }
        a
    }

    /// The slack columns: J d + s_lo - s_up within the bounds, and s >= 0 (the sign rows
    /// from `slack_row_start` on).
    fn add_slack_columns(&mut self, rows: &Rows, slacks: &Slacks, slack_row_start: usize) {
        let mut slack_columns: Vec<Vec<(usize, f64)>> = vec![Vec::new(); slacks.count];
        for i in 0..slacks.lo.len() {
            // The lower side's slack enters with +1 (the lower row's negation: -1), the
            // upper side's with -1 (+1).
            for (slack, sign) in [(slacks.lo[i], 1.0), (slacks.up[i], -1.0)] {
                if let Some(s) = slack {
                    for (row, negate) in rows.of_constraint(i) {
                        if let Some(r) = row {
                            slack_columns[s].push((r, if negate { -sign } else { sign }));
                        }
                    }
                }
            }
        }
        for (s, col) in slack_columns.iter_mut().enumerate() {
            col.push((slack_row_start + s, -1.0));
            col.sort_by_key(|e| e.0);
            for &(r, v) in col.iter() {
                self.row_idx.push(r);
                self.source.push(Source::Constant(v));
            }
            self.col_ptr.push(self.row_idx.len());
        }
    }
}

/// P's pattern: upper triangle, dense within each block, nothing for the slacks.
fn p_pattern(blocks: &[Range<usize>], n_columns: usize) -> (Vec<usize>, Vec<usize>) {
    let mut p_col_ptr = vec![0usize; n_columns + 1];
    let mut p_row_idx = Vec::new();
    for block in blocks {
        for j in block.clone() {
            for i in block.start..=j {
                p_row_idx.push(i);
            }
            p_col_ptr[j + 1] = p_row_idx.len();
        }
    }
    // Columns outside any block (none when blocks partition 0..n) stay empty.
    for j in 0..n_columns {
        if p_col_ptr[j + 1] < p_col_ptr[j] {
            p_col_ptr[j + 1] = p_col_ptr[j];
        }
    }
    (p_col_ptr, p_row_idx)
}

impl QpLayout {
    /// Builds the structure once. `blocks` partition the step variables (P is dense within
    /// a block, empty across blocks); `elastic` adds the slack columns.
    pub fn new(
        pattern: &crate::nlp::CscPattern,
        bounds: &QpBounds<'_>,
        blocks: &[Range<usize>],
        elastic: bool,
    ) -> QpLayout {
        let n = pattern.n_cols;
        let m = pattern.n_rows;
        let rows = Rows::new(bounds, n, m);
        let slacks = Slacks::new(bounds, m, elastic);
        let slack_row_start = rows.n_rows;
        let n_rows = rows.n_rows + slacks.count;
        let mut a = AMatrix::step_columns(pattern, &rows, slacks.count);
        a.add_slack_columns(&rows, &slacks, slack_row_start);
        let (p_col_ptr, p_row_idx) = p_pattern(blocks, n + slacks.count);
        QpLayout {
            n_vars: n,
            n_cons: m,
            n_slacks: slacks.count,
            n_rows,
            n_zero_rows: rows.n_zero_rows,
            eq_row: rows.eq_row,
            up_row: rows.up_row,
            lo_row: rows.lo_row,
            fix_row: rows.fix_row,
            ub_row: rows.ub_row,
            lb_row: rows.lb_row,
            slack_lo: slacks.lo,
            slack_up: slacks.up,
            a_col_ptr: a.col_ptr,
            a_row_idx: a.row_idx,
            a_source: a.source,
            p_col_ptr,
            p_row_idx,
        }
    }

    /// Entries of each step column in the upper triangle of P (the diagonal is the last).
    pub fn p_column_counts(&self) -> Vec<usize> {
        (0..self.n_vars)
            .map(|j| self.p_col_ptr[j + 1] - self.p_col_ptr[j])
            .collect()
    }

    /// Number of values in the upper triangle of P.
    pub fn p_nnz(&self) -> usize {
        self.p_row_idx.len()
    }

    /// A's pattern (column pointers, row indices; the ZeroCone rows come first).
    pub fn a_pattern(&self) -> (&[usize], &[usize]) {
        (&self.a_col_ptr, &self.a_row_idx)
    }

    /// P's upper-triangle pattern (column pointers, row indices).
    pub fn p_pattern(&self) -> (&[usize], &[usize]) {
        (&self.p_col_ptr, &self.p_row_idx)
    }

    /// Replaces P's pattern (the augmented one of `augment.rs`, a superset of the blocks'
    /// over the step columns); `hessian_upper` is then given in its order.
    pub fn set_p_pattern(&mut self, col_ptr: Vec<usize>, row_idx: Vec<usize>) {
        debug_assert_eq!(col_ptr.len(), self.n_vars + self.n_slacks + 1);
        self.p_col_ptr = col_ptr;
        self.p_row_idx = row_idx;
    }

    /// A's values for the Jacobian values `jac_values`.
    pub fn a_values(&self, jac_values: &[f64]) -> Vec<f64> {
        self.a_source
            .iter()
            .map(|s| match *s {
                Source::Jacobian { k, negate } => {
                    if negate {
                        -jac_values[k]
                    } else {
                        jac_values[k]
                    }
                }
                Source::Constant(v) => v,
            })
            .collect()
    }

    /// Right-hand side of every row.
    fn rhs(&self, data: &QpData<'_>, bounds: &QpBounds<'_>) -> Vec<f64> {
        let mut b = vec![0.0; self.n_rows];
        let c = data.constraint_constant;
        for i in 0..self.n_cons {
            if let Some(r) = self.eq_row[i] {
                b[r] = bounds.g_upper[i] - c[i];
            }
            if let Some(r) = self.up_row[i] {
                b[r] = bounds.g_upper[i] - c[i];
            }
            if let Some(r) = self.lo_row[i] {
                b[r] = c[i] - bounds.g_lower[i];
            }
        }
        for j in 0..self.n_vars {
            if let Some(r) = self.fix_row[j] {
                b[r] = bounds.x_upper[j] - data.x[j];
            }
            if let Some(r) = self.ub_row[j] {
                b[r] = bounds.x_upper[j] - data.x[j];
            }
            if let Some(r) = self.lb_row[j] {
                b[r] = data.x[j] - bounds.x_lower[j];
            }
        }
        b
    }

    /// The QP's linear term: the gradient, the held rows' proximal terms -rho b_r a_r
    /// (`QpData::held`; `a_values` in A's order), the elastic slacks' weight.
    pub(super) fn linear_term(&self, data: &QpData<'_>, a_values: &[f64]) -> Vec<f64> {
        let mut q = Vec::with_capacity(self.n_vars + self.n_slacks);
        q.extend_from_slice(data.gradient);
        if !data.held.is_empty() {
            let mut held_b = vec![None; self.n_rows];
            for &(r, b) in data.held {
                held_b[r] = Some(b);
            }
            for j in 0..self.n_vars {
                for k in self.a_col_ptr[j]..self.a_col_ptr[j + 1] {
                    if let Some(b) = held_b[self.a_row_idx[k]] {
                        q[j] -= data.augmentation * b * a_values[k];
                    }
                }
            }
        }
        q.resize(self.n_vars + self.n_slacks, data.slack_weight);
        q
    }

    /// A x over every row (`a_values` in A's order, `x` the step columns and slacks).
    fn row_products(&self, a_values: &[f64], x: &[f64]) -> Vec<f64> {
        let mut ax = vec![0.0; self.n_rows];
        for (j, &xj) in x.iter().enumerate().take(self.a_col_ptr.len() - 1) {
            for k in self.a_col_ptr[j]..self.a_col_ptr[j + 1] {
                ax[self.a_row_idx[k]] += a_values[k] * xj;
            }
        }
        ax
    }

    /// The rows the last answer held active (`active`, one flag per NonnegativeCone row)
    /// whose bound the point (`x`, constraint values `g`) sits on within `distance` times
    /// max(1, |bound|): (row, right-hand side b_r) in `out`, for `augment.rs`.
    pub fn held_rows(
        &self,
        active: &[bool],
        x: &[f64],
        g: &[f64],
        bounds: &QpBounds<'_>,
        distance: f64,
        out: &mut Vec<(usize, f64)>,
    ) {
        out.clear();
        if active.len() != self.n_rows - self.n_zero_rows {
            return;
        }
        let mut hold = |row: Option<usize>, b: f64, bound: f64| {
            if let Some(r) = row {
                if active[r - self.n_zero_rows] && b.abs() <= distance * bound.abs().max(1.0) {
                    out.push((r, b));
                }
            }
        };
        for i in 0..self.n_cons {
            hold(self.up_row[i], bounds.g_upper[i] - g[i], bounds.g_upper[i]);
            hold(self.lo_row[i], g[i] - bounds.g_lower[i], bounds.g_lower[i]);
        }
        for j in 0..self.n_vars {
            hold(self.ub_row[j], bounds.x_upper[j] - x[j], bounds.x_upper[j]);
            hold(self.lb_row[j], x[j] - bounds.x_lower[j], bounds.x_lower[j]);
        }
        out.sort_unstable_by_key(|&(r, _)| r);
    }

    /// Sets up and solves one QP. Never panics: Clarabel's set-up errors come back as
    /// `NumericalError` with an empty step.
    pub fn solve(
        &self,
        data: &QpData<'_>,
        bounds: &QpBounds<'_>,
        options: &QpOptions,
    ) -> QpSolution {
        let n_cols = self.n_vars + self.n_slacks;
        let a_values = self.a_values(data.jac_values);
        let q = self.linear_term(data, &a_values);
        let mut b = self.rhs(data, bounds);
        let mut a_col_ptr = self.a_col_ptr.clone();
        let mut a_row_idx = self.a_row_idx.clone();
        let mut a_values = a_values;
        let mut n_rows = self.n_rows;
        let mut cones = Vec::with_capacity(2);
        if self.n_zero_rows > 0 {
            cones.push(SupportedConeT::ZeroConeT(self.n_zero_rows));
        }
        if self.n_rows > self.n_zero_rows {
            cones.push(SupportedConeT::NonnegativeConeT(
                self.n_rows - self.n_zero_rows,
            ));
        }
        if n_rows == 0 {
            // Clarabel wants at least one cone: an empty row 0 <= 1 changes nothing.
            n_rows = 1;
            b.push(1.0);
            cones.push(SupportedConeT::NonnegativeConeT(1));
            a_col_ptr = vec![0; n_cols + 1];
            a_row_idx.clear();
            a_values.clear();
        }
        let a = CscMatrix::new(n_rows, n_cols, a_col_ptr, a_row_idx, a_values);
        let p = CscMatrix::new(
            n_cols,
            n_cols,
            self.p_col_ptr.clone(),
            self.p_row_idx.clone(),
            data.hessian_upper.to_vec(),
        );

        let failed = |status: SolverStatus| QpSolution {
            status,
            step: Vec::new(),
            lambda: Vec::new(),
            nu: Vec::new(),
            slack_sum: 0.0,
            row_slacks: Vec::new(),
            iterations: 0,
            primal_residual: f64::INFINITY,
            dual_residual: f64::INFINITY,
            active: Vec::new(),
            predicted: false,
        };
        if q.iter()
            .chain(&b)
            .chain(&p.nzval)
            .chain(&a.nzval)
            .any(|v| !v.is_finite())
        {
            return failed(SolverStatus::NumericalError);
        }
        // An augmented P (rho A_E'A_E, augment.rs) holds the equality rows a second time,
        // weighted by rho up to 1e6 times the Hessian's scale; Clarabel's Ruiz equilibration
        // of that KKT matrix cost interior-point iterations on the missions (orbit raising
        // 358 -> 299 without it, Delta III 191 -> 153; docs/solver.md). The SQP has
        // scaled the problem already (scaling.rs). A QP that does not end `Solved` without
        // it is solved again with it.
        let unequilibrated = data.augmentation > 0.0;
        let mut solver = match DefaultSolver::new(
            &p,
            &q,
            &a,
            &b,
            &cones,
            clarabel_settings(options, !unequilibrated),
        ) {
            Ok(s) => s,
            Err(_) => return failed(SolverStatus::NumericalError),
        };
        solver.solve();
        let mut spent = 0;
        if unequilibrated && solver.solution.status != SolverStatus::Solved {
            spent = solver.solution.iterations;
            solver = match DefaultSolver::new(
                &p,
                &q,
                &a,
                &b,
                &cones,
                clarabel_settings(options, true),
            ) {
                Ok(s) => s,
                Err(_) => return failed(SolverStatus::NumericalError),
            };
            solver.solve();
        }
        let sol = &solver.solution;
        // Non-finite duals would become multipliers that every max-fold of the KKT
        // measures drops silently.
        if sol.x.len() != n_cols || sol.x.iter().chain(&sol.z).any(|v| !v.is_finite()) {
            return QpSolution {
                iterations: spent + sol.iterations,
                ..failed(sol.status)
            };
        }
        let active = (self.n_zero_rows..self.n_rows)
            .map(|r| sol.z[r] > sol.s[r])
            .collect();
        self.answer(
            data,
            &a.nzval,
            &sol.x,
            sol.z.clone(),
            Answer {
                status: sol.status,
                iterations: spent + sol.iterations,
                primal_residual: sol.r_prim,
                dual_residual: sol.r_dual,
                active,
                predicted: false,
            },
        )
    }

    /// The activity of every constraint row (`cons`) and variable bound (`vars`) in a QP
    /// answer's `active` flags (one per NonnegativeCone row, `QpSolution::active`).
    pub fn activities(&self, active: &[bool], cons: &mut Vec<Activity>, vars: &mut Vec<Activity>) {
        let on = |r: Option<usize>| {
            r.is_some_and(|r| {
                r >= self.n_zero_rows && active.get(r - self.n_zero_rows) == Some(&true)
            })
        };
        let of = |eq: Option<usize>, up: Option<usize>, lo: Option<usize>| match (
            eq.is_some(),
            on(up),
            on(lo),
        ) {
            (true, _, _) | (false, true, true) => Activity::Equality,
            (false, true, false) => Activity::Upper,
            (false, false, true) => Activity::Lower,
            (false, false, false) => Activity::Inactive,
        };
        cons.clear();
        cons.extend((0..self.n_cons).map(|i| of(self.eq_row[i], self.up_row[i], self.lo_row[i])));
        vars.clear();
        vars.extend((0..self.n_vars).map(|j| of(self.fix_row[j], self.ub_row[j], self.lb_row[j])));
    }

    /// Maps Clarabel's primal x and duals z (full row order; `a_values` in the layout's A
    /// order) to the SQP's step and multipliers.
    fn answer(
        &self,
        data: &QpData<'_>,
        a_values: &[f64],
        x: &[f64],
        mut z: Vec<f64>,
        answer: Answer,
    ) -> QpSolution {
        if data.augmentation > 0.0 {
            // Px + q + A'z = 0 with P = B + rho sum a_r a_r' (ZeroCone rows r): the
            // multipliers of B are z_r + rho a_r'x.
            for j in 0..self.n_vars {
                for k in self.a_col_ptr[j]..self.a_col_ptr[j + 1] {
                    let r = self.a_row_idx[k];
                    if r < self.n_zero_rows {
                        z[r] += data.augmentation * a_values[k] * x[j];
                    }
                }
            }
            // A held row the answer holds: the interior point ends near its bound, not on
            // it, and rho (a_r'd - b_r) is B's multiplier less the answer's. Where the answer
            // releases it, it has none.
            if !data.held.is_empty() {
                let ax = self.row_products(a_values, x);
                for &(r, b) in data.held {
                    if answer.active.get(r - self.n_zero_rows) == Some(&true) {
                        z[r] += data.augmentation * (ax[r] - b);
                    }
                }
            }
        }
        let zr = |r: Option<usize>| r.map_or(0.0, |r| z[r]);
        let lambda = (0..self.n_cons)
            .map(|i| zr(self.eq_row[i]) + zr(self.up_row[i]) - zr(self.lo_row[i]))
            .collect();
        let nu = (0..self.n_vars)
            .map(|j| zr(self.fix_row[j]) + zr(self.ub_row[j]) - zr(self.lb_row[j]))
            .collect();
        let slack_sum = x[self.n_vars..].iter().map(|s| s.max(0.0)).sum();
        let slack = |c: Option<usize>| c.map_or(0.0, |c| x[self.n_vars + c].max(0.0));
        let row_slacks = if self.n_slacks == 0 {
            Vec::new()
        } else {
            (0..self.n_cons)
                .map(|i| slack(self.slack_lo[i]) + slack(self.slack_up[i]))
                .collect()
        };
        QpSolution {
            status: answer.status,
            step: x[..self.n_vars].to_vec(),
            lambda,
            nu,
            slack_sum,
            row_slacks,
            iterations: answer.iterations,
            primal_residual: answer.primal_residual,
            dual_residual: answer.dual_residual,
            active: answer.active,
            predicted: answer.predicted,
        }
    }
}

/// Clarabel's bookkeeping of one answer, passed through to `QpSolution`.
struct Answer {
    status: SolverStatus,
    iterations: u32,
    primal_residual: f64,
    dual_residual: f64,
    active: Vec<bool>,
    predicted: bool,
}

/// The Clarabel settings of every QP solve (docs/solver.md).
fn clarabel_settings(options: &QpOptions, equilibrate: bool) -> DefaultSettings<f64> {
    DefaultSettings::<f64> {
        max_iter: options.max_iterations,
        time_limit: options.time_limit.max(1e-3),
        verbose: false,
        tol_gap_abs: options.tolerance,
        tol_gap_rel: options.tolerance,
        tol_feas: options.tolerance,
        tol_ktratio: 1e-8,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        direct_solve_method: "qdldl".to_string(),
        max_threads: 1,
        // At most four refinement steps per KKT solve (Clarabel: 10). Each step is a
        // product with K and two triangular solves; the ill-conditioned late
        // interior-point systems took several each for accuracy that cost no
        // interior-point iterations when cut. Two were cheaper still with clipped
        // Hessian blocks but cost SQP iterations with the augmented exact Hessian
        // (orbit raising 23 -> 35; docs/performance.md).
        iterative_refinement_max_iter: 4,
        equilibrate_enable: equilibrate,
        ..DefaultSettings::default()
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nlp::CscPattern;

    pub(super) fn options() -> QpOptions {
        QpOptions {
            max_iterations: 200,
            tolerance: 1e-10,
            time_limit: f64::INFINITY,
        }
    }

    /// min 1/2 (d0^2 + d1^2) - 2 d0 - d1 s.t. d0 + d1 = 1 (row 0), d0 - d1 <= 0.2 (row 1),
    /// d1 <= 0.5 (bound). On the equality alone the minimiser is (1, 0), which violates
    /// row 1; with row 1 active d = (0.6, 0.4), lambda = (1, 0.4), nu = 0. NonnegativeCone
    /// rows: row 1's upper side, then d1's upper bound.
    pub(super) fn small_qp(solve: impl Fn(&QpLayout, &QpData<'_>, &QpBounds<'_>)) {
        let pattern = CscPattern::from_triplets(2, 2, &[(0, 0), (0, 1), (1, 0), (1, 1)]);
        let bounds = QpBounds {
            x_lower: &[f64::NEG_INFINITY, f64::NEG_INFINITY],
            x_upper: &[f64::INFINITY, 0.5],
            g_lower: &[1.0, f64::NEG_INFINITY],
            g_upper: &[1.0, 0.2],
        };
        let layout = QpLayout::new(&pattern, &bounds, &[0..2], false);
        let data = QpData {
            x: &[0.0, 0.0],
            constraint_constant: &[0.0, 0.0],
            jac_values: &[1.0, 1.0, 1.0, -1.0],
            gradient: &[-2.0, -1.0],
            hessian_upper: &[1.0, 0.0, 1.0],
            slack_weight: 0.0,
            augmentation: 0.0,
            held: &[],
        };
        solve(&layout, &data, &bounds);
    }

    #[test]
    fn small_qp_matches_its_closed_form_kkt_point() {
        small_qp(|layout, data, bounds| {
            assert_eq!(layout.n_zero_rows, 1);
            assert_eq!(layout.n_rows, 3);
            let sol = layout.solve(data, bounds, &options());
            assert_eq!(sol.status, SolverStatus::Solved);
            assert!((sol.step[0] - 0.6).abs() < 1e-8);
            assert!((sol.step[1] - 0.4).abs() < 1e-8);
            // Stationarity: B d + grad + J' lambda + nu = 0.
            let (grad, jac) = (data.gradient, data.jac_values);
            for j in 0..2 {
                let mut r = sol.step[j] + grad[j] + sol.nu[j];
                r += jac[2 * j] * sol.lambda[0] + jac[2 * j + 1] * sol.lambda[1];
                assert!(r.abs() < 1e-8, "stationarity {j}: {r}");
            }
            assert!((sol.lambda[0] - 1.0).abs() < 1e-7);
            assert!((sol.lambda[1] - 0.4).abs() < 1e-7);
            assert!(sol.nu[1].abs() < 1e-7);
        });
    }

    #[test]
    fn inconsistent_rows_are_infeasible_and_the_elastic_qp_finds_the_least_violation() {
        // d0 >= 1 and d0 <= -1 (both rows on the same function).
        let pattern = CscPattern::from_triplets(2, 1, &[(0, 0), (1, 0)]);
        let jac = [1.0, 1.0];
        let bounds = QpBounds {
            x_lower: &[f64::NEG_INFINITY],
            x_upper: &[f64::INFINITY],
            g_lower: &[1.0, f64::NEG_INFINITY],
            g_upper: &[f64::INFINITY, -1.0],
        };
        let data = QpData {
            x: &[0.0],
            constraint_constant: &[0.0, 0.0],
            jac_values: &jac,
            gradient: &[0.0],
            hessian_upper: &[1.0],
            slack_weight: 10.0,
            augmentation: 0.0,
            held: &[],
        };
        let normal = QpLayout::new(&pattern, &bounds, &[0..1], false);
        let sol = normal.solve(&data, &bounds, &options());
        assert!(matches!(
            sol.status,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
        ));
        let elastic = QpLayout::new(&pattern, &bounds, &[0..1], true);
        assert_eq!(elastic.n_slacks, 2);
        let sol = elastic.solve(&data, &bounds, &options());
        assert_eq!(sol.status, SolverStatus::Solved);
        // The violation 2 cannot be reduced; the step splits it: d0 = 0.
        assert!((sol.slack_sum - 2.0).abs() < 1e-7);
        assert!(sol.step[0].abs() < 1e-7);
    }
}
