//! The least-norm multipliers of a QP's active rows: among all multipliers that give the
//! QP's stationarity `J_A' lambda_A + nu_A = r` on its active constraint rows and bounds,
//! the one of smallest Euclidean norm.
//!
//! Why: when active rows are linearly dependent (an event equality and a path bound at the
//! next phase's first node, tied by the link rows; a bound equal to an equality's value; a
//! row written twice) the QP's dual optimal set is unbounded, and Clarabel's interior point
//! returns some point far out on it (1e15 on Ariane's heat-flux rows). Every multiplier of
//! that set gives the same l1-merit descent (`(y - y~)' J d = 0` for two stationary
//! multipliers of the active rows), so the merit's weights and the iterate's multipliers only
//! need the smallest one. It is computed by iterated Tikhonov regularisation,
//! `w <- w + (M M' + eps I)^-1 (r - M M' w)`, `y = M' w` with `M = [J_A' E_A]` (each
//! iteration is one solve with a sparse Cholesky factor of faer, whose symbolic part is
//! computed once per solve); its iterates stay in the row space of `M`, so they converge to
//! the least-norm solution, also for a rank-deficient `M`.
//!
//! This module owns the pattern of `sum_r a_r a_r'` over all constraint rows and the
//! projection. It does not decide when the projection is used (`solver/steps.rs`) and knows
//! nothing of Clarabel.

use crate::nlp::CscPattern;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{MatMut, Side};

/// When `sum_r a_r a_r'` would have more than this many times the entries of the Jacobian
/// and the diagonal (a dense row couples every pair of its columns), no projection is built.
const MAX_GROWTH: usize = 20;

/// The Tikhonov weight relative to the largest diagonal entry of `M M'`.
const REGULARISATION: f64 = 1e-14;

/// Refinement iterations at most; each costs one triangular solve pair.
const MAX_REFINEMENTS: usize = 20;

/// The projection is kept when the stationarity it reproduces is this close (relative to
/// the largest entry of `r`, or 1) to the QP's.
const RESIDUAL_TOLERANCE: f64 = 1e-10;

/// A multiplier of the wrong sign is tolerated up to this fraction of the largest one (the
/// precision of the projection) and clipped to zero; beyond it the row leaves the set.
const SIGN_TOLERANCE: f64 = 1e-8;

/// Relative rounding error of `r = J_A' lambda_A + nu_A` per unit of the largest multiplier.
const ROUNDING: f64 = 1e-14;

/// Projections with a smaller set (wrong-sign inequalities out) at most.
const ROUNDS: usize = 4;

/// The projection replaces the QP's multipliers only when it shrinks the largest by at
/// least this factor.
const SMALLER: f64 = 0.5;

/// What the QP's answer says of a constraint row or a variable bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activity {
    /// Not active: its multiplier is left as the QP gave it.
    Inactive,
    /// An equality row, a fixed variable, or both sides active: a multiplier of either sign.
    Equality,
    /// Active at its upper side: a multiplier >= 0.
    Upper,
    /// Active at its lower side: a multiplier <= 0.
    Lower,
}

/// What `LeastNorm::project` did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// The multipliers were replaced; the largest active one before and after.
    Replaced { before: f64, after: f64 },
    /// The QP's multipliers were kept (they are the least-norm ones already, or the
    /// projection was not accurate or not sign-feasible).
    Kept,
}

/// The symbolic structure of `sum_r a_r a_r' + I` and the buffers of the projection.
pub struct LeastNorm {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    diag_pos: Vec<usize>,
    /// Per constraint row, its entries (column, index into the Jacobian's values) and the
    /// positions of its products a_k a_l in the pattern, in `pairs[pair_ptr[i]..]`.
    row_entries: Vec<Vec<(usize, usize)>>,
    pair_ptr: Vec<usize>,
    pairs: Vec<(usize, usize, usize)>,
    symbolic: SymbolicLlt<usize>,
    values: Vec<f64>,
    r: Vec<f64>,
    w: Vec<f64>,
    residual: Vec<f64>,
    y_cons: Vec<f64>,
    y_vars: Vec<f64>,
    /// The set being projected on: the QP's activities less the rows dropped for their sign.
    cons_now: Vec<Activity>,
    vars_now: Vec<Activity>,
    /// The QP's own activities (for the rows that were dropped).
    cons_start: Vec<bool>,
    vars_start: Vec<bool>,
}

impl LeastNorm {
    /// The structure for the Jacobian `pattern` (rows: constraints, columns: variables);
    /// `None` when it would be too dense (`MAX_GROWTH`) or faer cannot analyse it.
    pub fn new(pattern: &CscPattern) -> Option<LeastNorm> {
        let (m, n) = (pattern.n_rows, pattern.n_cols);
        let mut row_entries: Vec<Vec<(usize, usize)>> = vec![Vec::new(); m];
        for j in 0..n {
            for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                row_entries[pattern.row_idx[k]].push((j, k));
            }
        }
        let products: usize = row_entries
            .iter()
            .map(|r| r.len() * (r.len() + 1) / 2)
            .sum();
        if products > MAX_GROWTH * (pattern.nnz() + n) {
            return None;
        }
        let mut columns: Vec<Vec<usize>> = (0..n).map(|j| vec![j]).collect();
        for row in &row_entries {
            for (x, &(cj, _)) in row.iter().enumerate() {
                for &(ci, _) in &row[..=x] {
                    columns[cj.max(ci)].push(cj.min(ci));
                }
            }
        }
        let (col_ptr, row_idx) = super::augment::compress_columns(&mut columns);
        let position = |i: usize, j: usize| -> usize {
            let col = &row_idx[col_ptr[j]..col_ptr[j + 1]];
            // Every (i, j) looked up here was inserted into column j above.
            col_ptr[j] + col.binary_search(&i).unwrap_or_else(|p| p)
        };
        let diag_pos = (0..n).map(|j| position(j, j)).collect();
        let mut pair_ptr = Vec::with_capacity(m + 1);
        let mut pairs = Vec::with_capacity(products);
        pair_ptr.push(0);
        for row in &row_entries {
            for (x, &(cj, kj)) in row.iter().enumerate() {
                for &(ci, ki) in &row[..=x] {
                    pairs.push((position(cj.min(ci), cj.max(ci)), ki, kj));
                }
            }
            pair_ptr.push(pairs.len());
        }
        let structure = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = SymbolicLlt::try_new(structure, Side::Upper).ok()?;
        let nnz = row_idx.len();
        Some(LeastNorm {
            n,
            col_ptr,
            row_idx,
            diag_pos,
            row_entries,
            pair_ptr,
            pairs,
            symbolic,
            values: vec![0.0; nnz],
            r: vec![0.0; n],
            w: vec![0.0; n],
            residual: vec![0.0; n],
            y_cons: vec![0.0; m],
            y_vars: vec![0.0; n],
            cons_now: Vec::with_capacity(m),
            vars_now: Vec::with_capacity(n),
            cons_start: Vec::with_capacity(m),
            vars_start: Vec::with_capacity(n),
        })
    }

    /// Replaces the active rows' and bounds' multipliers (`lambda`, `nu`) by the least-norm
    /// ones with the same `J_A' lambda_A + nu_A`, when that is accurate, keeps every sign
    /// the activities require, and is smaller than the given ones; inactive ones stay. An
    /// inequality whose least-norm multiplier has the wrong sign leaves the set (its
    /// multiplier 0) and the projection is repeated, up to `ROUNDS` times.
    pub fn project(
        &mut self,
        jac: &[f64],
        cons: &[Activity],
        vars: &[Activity],
        lambda: &mut [f64],
        nu: &mut [f64],
    ) -> Projection {
        // r = J_A' lambda_A + nu_A.
        self.r.iter_mut().for_each(|v| *v = 0.0);
        let mut before = 0.0f64;
        for (i, row) in self.row_entries.iter().enumerate() {
            if cons[i] != Activity::Inactive {
                before = before.max(lambda[i].abs());
                for &(j, k) in row {
                    self.r[j] += jac[k] * lambda[i];
                }
            }
        }
        for j in 0..self.n {
            if vars[j] != Activity::Inactive {
                before = before.max(nu[j].abs());
                self.r[j] += nu[j];
            }
        }
        if !self.r.iter().all(|v| v.is_finite()) {
            return Projection::Kept;
        }
        // The residual floor: r's own rounding error grows with the multipliers it sums.
        let r_norm = self.r.iter().fold(1.0f64, |s, v| s.max(v.abs()));
        let tolerance = RESIDUAL_TOLERANCE * r_norm + ROUNDING * before;
        self.cons_start.clear();
        self.cons_start
            .extend(cons.iter().map(|&a| a != Activity::Inactive));
        self.vars_start.clear();
        self.vars_start
            .extend(vars.iter().map(|&a| a != Activity::Inactive));
        self.cons_now.clear();
        self.cons_now.extend_from_slice(cons);
        self.vars_now.clear();
        self.vars_now.extend_from_slice(vars);
        for _ in 0..ROUNDS {
            if !self.least_norm_of_set(jac, tolerance) {
                return Projection::Kept;
            }
            if !self.drop_wrong_signs() {
                return self.accept(lambda, nu, before);
            }
        }
        Projection::Kept
    }

    /// The least-norm multipliers of the current set (`cons_now`, `vars_now`) for `r` into
    /// `y_cons`, `y_vars`; false when the factorisation fails or the refinement does not
    /// reproduce `r` within `tolerance`.
    fn least_norm_of_set(&mut self, jac: &[f64], tolerance: f64) -> bool {
        let n = self.n;
        // M M' = sum over the set's rows of a_r a_r' + E_A E_A', + eps I.
        self.values.iter_mut().for_each(|v| *v = 0.0);
        for (i, a) in self.cons_now.iter().enumerate() {
            if *a != Activity::Inactive {
                for &(pos, a, b) in &self.pairs[self.pair_ptr[i]..self.pair_ptr[i + 1]] {
                    self.values[pos] += jac[a] * jac[b];
                }
            }
        }
        for j in 0..n {
            if self.vars_now[j] != Activity::Inactive {
                self.values[self.diag_pos[j]] += 1.0;
            }
        }
        let scale = self
            .diag_pos
            .iter()
            .fold(0.0f64, |s, &p| s.max(self.values[p]));
        if scale == 0.0 || !self.values.iter().all(|v| v.is_finite()) {
            return false;
        }
        for &p in &self.diag_pos {
            self.values[p] += REGULARISATION * scale;
        }
        let structure =
            SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let matrix = SparseColMatRef::new(structure, &self.values);
        let Ok(llt) = Llt::try_new_with_symbolic(self.symbolic.clone(), matrix, Side::Upper) else {
            return false;
        };
        self.w.iter_mut().for_each(|v| *v = 0.0);
        self.residual.copy_from_slice(&self.r);
        for _ in 0..MAX_REFINEMENTS {
            llt.solve_in_place(MatMut::from_column_major_slice_mut(
                &mut self.residual,
                n,
                1,
            ));
            for j in 0..n {
                self.w[j] += self.residual[j];
            }
            self.multipliers_of_w(jac);
            if self.stationarity_residual(jac) <= tolerance {
                return true;
            }
        }
        false
    }

    /// Takes the set's inequalities whose multiplier has the wrong sign (beyond the
    /// projection's precision) out of the set; whether there were any.
    fn drop_wrong_signs(&mut self) -> bool {
        let largest = self
            .y_cons
            .iter()
            .chain(&self.y_vars)
            .fold(0.0f64, |s, v| s.max(v.abs()));
        let slack = SIGN_TOLERANCE * largest;
        let wrong = |a: Activity, y: f64| match a {
            Activity::Upper => y < -slack,
            Activity::Lower => y > slack,
            Activity::Equality | Activity::Inactive => false,
        };
        let mut dropped = false;
        for (a, &y) in self
            .cons_now
            .iter_mut()
            .zip(&self.y_cons)
            .chain(self.vars_now.iter_mut().zip(&self.y_vars))
        {
            if wrong(*a, y) {
                *a = Activity::Inactive;
                dropped = true;
            }
        }
        dropped
    }

    /// `y = M' w`: each active row's `a_r' w`, each active bound's `w_j`.
    fn multipliers_of_w(&mut self, jac: &[f64]) {
        for (i, row) in self.row_entries.iter().enumerate() {
            self.y_cons[i] = if self.cons_now[i] == Activity::Inactive {
                0.0
            } else {
                row.iter().map(|&(j, k)| jac[k] * self.w[j]).sum()
            };
        }
        for j in 0..self.n {
            self.y_vars[j] = if self.vars_now[j] == Activity::Inactive {
                0.0
            } else {
                self.w[j]
            };
        }
    }

    /// `r - M y` into `residual`; gives its largest entry.
    fn stationarity_residual(&mut self, jac: &[f64]) -> f64 {
        self.residual.copy_from_slice(&self.r);
        for (i, row) in self.row_entries.iter().enumerate() {
            if self.cons_now[i] != Activity::Inactive {
                for &(j, k) in row {
                    self.residual[j] -= jac[k] * self.y_cons[i];
                }
            }
        }
        for j in 0..self.n {
            self.residual[j] -= self.y_vars[j];
        }
        self.residual.iter().fold(0.0f64, |s, v| s.max(v.abs()))
    }

    /// Writes the projected multipliers of the original set (those that left it get 0)
    /// when they are smaller than the given ones by a margin: a unique multiplier is the
    /// QP's own, exactly complementary, and stays.
    fn accept(&self, lambda: &mut [f64], nu: &mut [f64], before: f64) -> Projection {
        let after = self
            .y_cons
            .iter()
            .chain(&self.y_vars)
            .fold(0.0f64, |s, v| s.max(v.abs()));
        if after >= SMALLER * before {
            return Projection::Kept;
        }
        for (i, &a) in self.cons_now.iter().enumerate() {
            if self.cons_start[i] {
                lambda[i] = clip_sign(a, self.y_cons[i]);
            }
        }
        for (j, &a) in self.vars_now.iter().enumerate() {
            if self.vars_start[j] {
                nu[j] = clip_sign(a, self.y_vars[j]);
            }
        }
        Projection::Replaced { before, after }
    }
}

/// A multiplier within the sign tolerance of zero on the wrong side is zero.
fn clip_sign(a: Activity, y: f64) -> f64 {
    match a {
        Activity::Upper => y.max(0.0),
        Activity::Lower => y.min(0.0),
        Activity::Equality | Activity::Inactive => y,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two copies of the row x0 + x1 = 1 and the bound x0 >= 0 active.
    fn repeated_rows() -> (CscPattern, Vec<f64>) {
        let pattern = CscPattern::from_triplets(2, 2, &[(0, 0), (0, 1), (1, 0), (1, 1)]);
        (pattern, vec![1.0, 1.0, 1.0, 1.0])
    }

    #[test]
    fn a_repeated_row_shares_its_multiplier() {
        let (pattern, jac) = repeated_rows();
        let mut ln = LeastNorm::new(&pattern).expect("small pattern");
        // The QP split 3 = 1e6 + (3 - 1e6) between the copies.
        let mut lambda = vec![1e6, 3.0 - 1e6];
        let mut nu = vec![0.0, 0.0];
        let cons = [Activity::Equality, Activity::Equality];
        let vars = [Activity::Inactive, Activity::Inactive];
        let p = ln.project(&jac, &cons, &vars, &mut lambda, &mut nu);
        assert!(matches!(p, Projection::Replaced { .. }), "{p:?}");
        assert!((lambda[0] - 1.5).abs() < 1e-8 && (lambda[1] - 1.5).abs() < 1e-8);
    }

    #[test]
    fn unique_multipliers_are_kept_and_wrong_signs_leave_the_set() {
        let (pattern, jac) = repeated_rows();
        let mut ln = LeastNorm::new(&pattern).expect("small pattern");
        let cons = [Activity::Equality, Activity::Inactive];
        let mut lambda = vec![2.0, 0.0];
        let mut nu = vec![0.0, 0.0];
        let vars = [Activity::Inactive; 2];
        let p = ln.project(&jac, &cons, &vars, &mut lambda, &mut nu);
        assert_eq!(p, Projection::Kept);
        assert_eq!(lambda, vec![2.0, 0.0]);
        // The row and the bound x0 <= u: M = [a e0] has full rank, the split is unique.
        let cons = [Activity::Upper, Activity::Inactive];
        let vars = [Activity::Upper, Activity::Inactive];
        let mut lambda = vec![5.0, 0.0];
        let mut nu = vec![-1.0, 0.0];
        let p = ln.project(&jac, &cons, &vars, &mut lambda, &mut nu);
        assert_eq!(p, Projection::Kept);
        assert_eq!((lambda[0], nu[0]), (5.0, -1.0));
        // x0 + x1 <= 1 and x0 + x1 >= 1 written as two inequality rows: the least-norm split
        // (1.5, 1.5) has the wrong sign on the lower one, which leaves the set; the upper one
        // then carries the whole stationarity alone.
        let cons = [Activity::Upper, Activity::Lower];
        let vars = [Activity::Inactive; 2];
        let mut lambda = vec![1e6, 3.0 - 1e6];
        let mut nu = vec![0.0, 0.0];
        let p = ln.project(&jac, &cons, &vars, &mut lambda, &mut nu);
        assert!(matches!(p, Projection::Replaced { .. }), "{p:?}");
        assert!(
            (lambda[0] - 3.0).abs() < 1e-8 && lambda[1] == 0.0,
            "{lambda:?}"
        );
    }
}
