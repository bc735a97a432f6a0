//! The exact Hessian made usable by Clarabel without changing the QP's step: the
//! augmented-Lagrangian term rho * sum_r a_r a_r' over the QP's equality rows (the ZeroCone
//! rows: equality constraints and fixed variables) is added to P.
//!
//! On the QP's feasible set every equality row has a_r' d = b_r, so the added term is the
//! constant rho/2 |b|^2 there and the QP keeps its minimiser; by Finsler's lemma
//! H + rho A_E'A_E is positive definite for some rho exactly when H is positive definite on
//! the null space of A_E, the second-order condition of a minimum with equality
//! constraints. Eigenvalue clipping of each block instead changes the step wherever the
//! Lagrangian Hessian is indefinite off that null space (every block of the brachistochrone)
//! and costs Newton's rate. The candidate rho = 0, 1e-2, 1, ..., 1e6 (times the largest
//! diagonal entry) are tried in turn with a sparse Cholesky factorisation of faer, whose
//! symbolic part is computed once; `delta I` (the clipping floor) is added to every candidate
//! so that zero-curvature directions (linear dynamics, singular arcs) pass as they do under
//! clipping. The multipliers of the augmented QP are those of the original one shifted by
//! rho a_r'd (`QpLayout::solve` applies it, given rho in `QpData`).
//!
//! This module owns the augmented P pattern and its values; it knows nothing of Hessian
//! updates, line searches or Clarabel's settings.

use super::qp::QpLayout;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::Side;

/// An equality row couples all pairs of its columns; when that makes P's pattern this many
/// times larger than the blocks' (a dense row, such as one constraint on every node) the
/// augmentation is not built.
const MAX_GROWTH: usize = 4;

/// The inertia correction's first delta and its largest, relative to the scale.
const FIRST_DELTA: f64 = 1e-4;
const LARGEST_DELTA: f64 = 1e2;

/// rho (relative to the scale) of the inertia-correction steps: large enough that the
/// equality rows' directions rarely need delta, small enough not to cost Clarabel
/// interior-point iterations (1e4 took 10-40 % more on Goddard, orbit raising and Delta III;
/// 1 made orbit raising take 122 SQP iterations; docs/solver.md).
const DELTA_RHO: f64 = 1e2;

/// Multiples of the largest diagonal entry tried as rho, in order.
const RHO_FACTORS: [f64; 6] = [0.0, 1e-2, 1.0, 1e2, 1e4, 1e6];

/// Which one-sided rows join the augmented pattern (by their entries: column, A index).
type RowFilter = dyn Fn(&[(usize, usize)]) -> bool;

/// One product a_k a_l of two entries (indices into A's values) of one equality row, added
/// to the P value at `pos`.
#[derive(Clone, Copy, Debug)]
struct Pair {
    pos: usize,
    a: usize,
    b: usize,
}

pub struct Augmentation {
    n: usize,
    n_zero_rows: usize,
    /// The augmented upper-triangle pattern (CSC, rows sorted, diagonal present).
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Position of every value of the layout's block pattern in the augmented pattern.
    block_pos: Vec<usize>,
    diag_pos: Vec<usize>,
    pairs: Vec<Pair>,
    /// The pairs of every NonnegativeCone row that may be held (`choose`), in row order:
    /// row r's are `held_pairs[held_ptr[r - n_zero_rows]..held_ptr[r - n_zero_rows + 1]]`;
    /// a row whose pairs would have grown the pattern beyond `MAX_GROWTH` has none and is
    /// not held (`holdable`).
    held_pairs: Vec<Pair>,
    held_ptr: Vec<usize>,
    holdable: Vec<bool>,
    symbolic: Option<SymbolicLlt<usize>>,
    /// The last inertia-correction delta relative to the scale (0: none yet).
    last_delta: f64,
}

impl Augmentation {
    /// The augmented pattern of `layout`'s P (its step columns); `None` when the layout has
    /// no equality row, slack columns, or equality rows so dense that the pattern would grow
    /// beyond `MAX_GROWTH` times the blocks' pattern. The one-sided rows' couplings join the
    /// pattern where that keeps it within `MAX_GROWTH` (all of them, else the single-entry
    /// rows: the variable bounds, on the diagonal).
    pub fn new(layout: &QpLayout) -> Option<Augmentation> {
        let n = layout.n_vars;
        if layout.n_zero_rows == 0 || layout.n_slacks > 0 {
            return None;
        }
        let (a_col_ptr, a_row_idx) = layout.a_pattern();
        let (p_col_ptr, p_row_idx) = layout.p_pattern();
        // Entries of every row: (column, index into A's values).
        let mut rows: Vec<Vec<(usize, usize)>> = vec![Vec::new(); layout.n_rows];
        for j in 0..n {
            for (k, &r) in a_row_idx
                .iter()
                .enumerate()
                .take(a_col_ptr[j + 1])
                .skip(a_col_ptr[j])
            {
                rows[r].push((j, k));
            }
        }
        let (equality, one_sided) = rows.split_at(layout.n_zero_rows);
        let union = |with: &RowFilter| {
            let mut columns: Vec<Vec<usize>> = (0..n)
                .map(|j| {
                    let mut c = p_row_idx[p_col_ptr[j]..p_col_ptr[j + 1]].to_vec();
                    c.push(j);
                    c
                })
                .collect();
            for row in equality.iter().chain(one_sided.iter().filter(|r| with(r))) {
                for (x, &(cj, _)) in row.iter().enumerate() {
                    for &(ci, _) in &row[..=x] {
                        let (i, j) = if ci <= cj { (ci, cj) } else { (cj, ci) };
                        columns[j].push(i);
                    }
                }
            }
            compress_columns(&mut columns)
        };
        let limit = MAX_GROWTH * (p_row_idx.len() + n);
        let all = |_: &[(usize, usize)]| true;
        let single = |r: &[(usize, usize)]| r.len() == 1;
        let (mut col_ptr, mut row_idx) = union(&all);
        let mut holdable: Vec<bool> = vec![true; one_sided.len()];
        if row_idx.len() > limit {
            (col_ptr, row_idx) = union(&single);
            holdable = one_sided.iter().map(|r| single(r)).collect();
        }
        if row_idx.len() > limit {
            return None;
        }
        let position = |i: usize, j: usize| -> usize {
            let col = &row_idx[col_ptr[j]..col_ptr[j + 1]];
            // Every (i, j) looked up here was inserted into column j above.
            col_ptr[j] + col.binary_search(&i).unwrap_or_else(|p| p)
        };
        let mut block_pos = Vec::with_capacity(p_row_idx.len());
        for j in 0..n {
            for &i in &p_row_idx[p_col_ptr[j]..p_col_ptr[j + 1]] {
                block_pos.push(position(i, j));
            }
        }
        let diag_pos = (0..n).map(|j| position(j, j)).collect();
        // Off-diagonal pairs appear once for the symmetric pair (i, j), (j, i): the upper
        // triangle holds their single value.
        let pairs_of = |row: &[(usize, usize)], out: &mut Vec<Pair>| {
            for (x, &(cj, kj)) in row.iter().enumerate() {
                for &(ci, ki) in &row[..=x] {
                    let (i, j) = if ci <= cj { (ci, cj) } else { (cj, ci) };
                    out.push(Pair {
                        pos: position(i, j),
                        a: ki,
                        b: kj,
                    });
                }
            }
        };
        let mut pairs = Vec::new();
        for row in equality {
            pairs_of(row, &mut pairs);
        }
        let mut held_pairs = Vec::new();
        let mut held_ptr = Vec::with_capacity(one_sided.len() + 1);
        held_ptr.push(0);
        for (row, &h) in one_sided.iter().zip(&holdable) {
            if h {
                pairs_of(row, &mut held_pairs);
            }
            held_ptr.push(held_pairs.len());
        }
        let symbolic = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = SymbolicLlt::try_new(symbolic, Side::Upper).ok();
        Some(Augmentation {
            n,
            n_zero_rows: layout.n_zero_rows,
            col_ptr,
            row_idx,
            block_pos,
            diag_pos,
            pairs,
            held_pairs,
            held_ptr,
            holdable,
            symbolic,
            last_delta: 0.0,
        })
    }

    /// Keeps in `held` ((NonnegativeCone row, right-hand side), `QpLayout::held_rows`) the
    /// rows whose couplings P's pattern has.
    pub fn retain_holdable(&self, held: &mut Vec<(usize, f64)>) {
        held.retain(|&(r, _)| self.holdable.get(r - self.n_zero_rows) == Some(&true));
    }

    /// The augmented upper-triangle pattern (column pointers, row indices).
    pub fn pattern(&self) -> (&[usize], &[usize]) {
        (&self.col_ptr, &self.row_idx)
    }

    /// P = B + rho (sum_{r equality or held} a_r a_r') + delta I in the augmented pattern,
    /// from the block values `block_upper` (the layout's block order) and A's values; `held`
    /// are the one-sided rows (NonnegativeCone row, right-hand side) the QP is expected to
    /// hold (`choose`).
    pub fn fill(
        &self,
        block_upper: &[f64],
        a_values: &[f64],
        rho: f64,
        delta: f64,
        held: &[(usize, f64)],
        out: &mut Vec<f64>,
    ) {
        out.clear();
        out.resize(self.row_idx.len(), 0.0);
        for (v, &p) in block_upper.iter().zip(&self.block_pos) {
            out[p] += v;
        }
        if rho > 0.0 {
            for pair in &self.pairs {
                out[pair.pos] += rho * a_values[pair.a] * a_values[pair.b];
            }
            for &(r, _) in held {
                let row = r - self.n_zero_rows;
                for pair in &self.held_pairs[self.held_ptr[row]..self.held_ptr[row + 1]] {
                    out[pair.pos] += rho * a_values[pair.a] * a_values[pair.b];
                }
            }
        }
        if delta > 0.0 {
            for &p in &self.diag_pos {
                out[p] += delta;
            }
        }
    }

    /// Whether the upper-triangle `values` form a positive definite matrix (sparse
    /// Cholesky; false also when faer reports any other error).
    fn positive_definite(&self, values: &[f64]) -> bool {
        let Some(symbolic) = &self.symbolic else {
            return false;
        };
        if values.iter().any(|v| !v.is_finite()) {
            return false;
        }
        let structure = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        let matrix = SparseColMatRef::new(structure, values);
        Llt::try_new_with_symbolic(symbolic.clone(), matrix, Side::Upper).is_ok()
    }

    /// P's values for this iteration in `out` and what they use: the smallest candidate rho
    /// for which B + rho A_E'A_E + delta0 I is positive definite, with
    /// delta0 = `min_eigenvalue` * scale (scale: max(1, largest |diagonal entry of B|)); when
    /// none is, the same with the held rows (below); when none is either, B is not
    /// positive on the equality rows' null space and, as IPOPT's inertia correction does,
    /// delta grows tenfold from a tenth of the last such delta (first 1e-4 scale) with
    /// rho = `DELTA_RHO` scale, up to 1e2 scale, without the held rows. `None` (and `out`
    /// unspecified) when that fails too.
    ///
    /// `held`: the one-sided rows and variable bounds the last QP held active and whose
    /// bound the point sits on, (row r, right-hand side b_r). The QP gets the proximal term
    /// rho/2 (a_r'd - b_r)^2 (rho a_r a_r' in P here, -rho b_r a_r in the linear term,
    /// `QpData::held`), zero with a zero gradient wherever the QP holds the row again, so it
    /// changes neither that QP's step nor its multipliers; and it takes the held rows into
    /// Finsler's lemma as equality rows: B then needs to be positive only on the null space
    /// of the equality rows and the held rows, the second-order condition at a point with
    /// those rows active. The Ariane missions need the rows too (a path constraint on its
    /// bound: the heat flux, the azimuth): with bounds alone case 1 took the inertia
    /// correction at every iteration, crept linearly and ended in a line-search failure;
    /// with the rows it converges in 9 + 0 + 3 iterations. Without them a control at a bound
    /// whose curvature is negative there (Goddard's thrust on its full-thrust and coast arcs:
    /// the dynamics are linear in it) forced the inertia correction's delta at every
    /// iteration and cost Newton's rate (58 iterations, `acceptable`, against 6). A QP that
    /// releases such a bound takes a step of the convexified QP, as every inertia correction
    /// does; they are tried only where the equality rows alone do not serve, and not with a
    /// delta, whose step is not Newton's anyway (Delta III needs one: held bounds with rho
    /// up to 1e6 then only pulled its steps).
    pub fn choose(
        &mut self,
        block_upper: &[f64],
        a_values: &[f64],
        min_eigenvalue: f64,
        held: &[(usize, f64)],
        out: &mut Vec<f64>,
    ) -> Option<Augmented> {
        // The largest diagonal entry of B, read from P's values without the additions.
        self.fill(block_upper, a_values, 0.0, 0.0, &[], out);
        let scale = self
            .diag_pos
            .iter()
            .fold(1.0f64, |m, &p| m.max(out[p].abs()));
        let delta0 = min_eigenvalue * scale;
        for (with_held, factors) in [(false, &RHO_FACTORS[..]), (true, &RHO_FACTORS[1..])] {
            if with_held && held.is_empty() {
                break;
            }
            let bounds = if with_held { held } else { &[] };
            for &factor in factors {
                let rho = factor * scale;
                self.fill(block_upper, a_values, rho, delta0, bounds, out);
                if self.positive_definite(out) {
                    return Some(Augmented {
                        rho,
                        delta: delta0,
                        with_held,
                    });
                }
            }
        }
        let rho = DELTA_RHO * scale;
        let mut relative = if self.last_delta > 0.0 {
            (self.last_delta / 10.0).max(FIRST_DELTA / 100.0)
        } else {
            FIRST_DELTA
        };
        while relative <= LARGEST_DELTA {
            let delta = relative * scale;
            self.fill(block_upper, a_values, rho, delta, &[], out);
            if self.positive_definite(out) {
                self.last_delta = relative;
                return Some(Augmented {
                    rho,
                    delta,
                    with_held: false,
                });
            }
            relative *= 10.0;
        }
        None
    }
}

/// What `Augmentation::choose` put into P.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Augmented {
    pub rho: f64,
    pub delta: f64,
    /// Whether the held rows take rho too (else the QP must not get their proximal term).
    pub with_held: bool,
}

/// The CSC column pointers and row indices of a pattern given as one list of row indices per
/// column (each list sorted and deduplicated in place).
pub(super) fn compress_columns(columns: &mut [Vec<usize>]) -> (Vec<usize>, Vec<usize>) {
    let mut col_ptr = Vec::with_capacity(columns.len() + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0);
    for c in columns.iter_mut() {
        c.sort_unstable();
        c.dedup();
        row_idx.extend_from_slice(c);
        col_ptr.push(row_idx.len());
    }
    (col_ptr, row_idx)
}

#[cfg(test)]
// `&[0..2]` is one Hessian block covering both variables, as intended.
#[allow(clippy::single_range_in_vec_init)]
mod tests {
    use super::*;
    use crate::nlp::CscPattern;
    use crate::sqp::qp::{QpBounds, QpData, QpLayout, QpOptions, QpSolution};
    use clarabel::solver::SolverStatus;

    #[test]
    fn indefinite_hessian_positive_on_the_constraint_gives_the_newton_step() {
        // H = [[1, 2], [2, 1]] (eigenvalues 3 and -1), grad = (1, 2), s.t. d0 - d1 = 0:
        // on d = (t, t) the objective is 3 t^2 + 3 t, so t = -1/2, H d = (-3/2, -3/2), and
        // H d + grad + J' lambda = 0 gives lambda = 1/2 in both components.
        let pattern = CscPattern::from_triplets(1, 2, &[(0, 0), (0, 1)]);
        let jac = [1.0, -1.0];
        let bounds = QpBounds {
            x_lower: &[f64::NEG_INFINITY, f64::NEG_INFINITY],
            x_upper: &[f64::INFINITY, f64::INFINITY],
            g_lower: &[0.0],
            g_upper: &[0.0],
        };
        let mut layout = QpLayout::new(&pattern, &bounds, &[0..2], false);
        let mut aug = Augmentation::new(&layout).expect("one equality row");
        let (cp, ri) = aug.pattern();
        layout.set_p_pattern(cp.to_vec(), ri.to_vec());
        let block = [1.0, 2.0, 1.0];
        let a_values = layout.a_values(&jac);
        let mut p = Vec::new();
        let rho = aug
            .choose(&block, &a_values, 1e-8, &[], &mut p)
            .expect("positive on the row")
            .rho;
        assert!(rho > 0.0, "H itself is indefinite");
        let data = QpData {
            x: &[0.0, 0.0],
            constraint_constant: &[0.0],
            jac_values: &jac,
            gradient: &[1.0, 2.0],
            hessian_upper: &p,
            slack_weight: 0.0,
            augmentation: rho,
            held: &[],
        };
        let options = QpOptions {
            max_iterations: 200,
            tolerance: 1e-10,
            time_limit: f64::INFINITY,
        };
        let sol = layout.solve(&data, &bounds, &options);
        assert_eq!(sol.status, SolverStatus::Solved);
        assert!((sol.step[0] + 0.5).abs() < 1e-7, "{:?}", sol.step);
        assert!((sol.step[1] + 0.5).abs() < 1e-7, "{:?}", sol.step);
        // Stationarity of the original (unaugmented) QP with the shifted multiplier.
        let hd = [-1.5, -1.5];
        let r0 = hd[0] + 1.0 + jac[0] * sol.lambda[0];
        let r1 = hd[1] + 2.0 + jac[1] * sol.lambda[0];
        assert!(
            r0.abs() < 1e-7 && r1.abs() < 1e-7,
            "{r0} {r1} {:?}",
            sol.lambda
        );
    }

    /// The QP at x = 0 with B = diag(1, -1, 1) in (u, v, w) and grad = (1, 1, 0) over three
    /// one-variable blocks, its one NonnegativeCone row active in the last QP and on its
    /// bound: asserts that no rho serves without holding that row and that holding it does
    /// (no delta), and gives the QP's answer.
    fn held_qp(pattern: &CscPattern, jac: &[f64], bounds: &QpBounds<'_>) -> QpSolution {
        let blocks = [0..1, 1..2, 2..3];
        let mut layout = QpLayout::new(pattern, bounds, &blocks, false);
        let mut aug = Augmentation::new(&layout).expect("one equality row");
        let (cp, ri) = aug.pattern();
        layout.set_p_pattern(cp.to_vec(), ri.to_vec());
        let block = [1.0, -1.0, 1.0];
        let a_values = layout.a_values(jac);
        let mut p = Vec::new();
        assert!(
            aug.choose(&block, &a_values, 1e-8, &[], &mut p)
                .is_some_and(|c| c.delta > 1e-6),
            "without the held row only a delta serves"
        );
        let g = vec![0.0; pattern.n_rows];
        let mut held = Vec::new();
        layout.held_rows(&[true], &[0.0; 3], &g, bounds, 1e-8, &mut held);
        aug.retain_holdable(&mut held);
        assert_eq!(held, vec![(1, 0.0)], "Clarabel row 1 held, on its bound");
        let chosen = aug
            .choose(&block, &a_values, 1e-8, &held, &mut p)
            .expect("positive with the held row");
        assert!(chosen.with_held && chosen.delta < 1e-6, "{chosen:?}");
        let data = QpData {
            x: &[0.0; 3],
            constraint_constant: &g,
            jac_values: jac,
            gradient: &[1.0, 1.0, 0.0],
            hessian_upper: &p,
            slack_weight: 0.0,
            augmentation: chosen.rho,
            held: &held,
        };
        let options = QpOptions {
            max_iterations: 200,
            tolerance: 1e-10,
            time_limit: f64::INFINITY,
        };
        let sol = layout.solve(&data, bounds, &options);
        assert_eq!(sol.status, SolverStatus::Solved);
        // The exact step of B at the held row: u = -1, v = w = 0.
        assert!((sol.step[0] + 1.0).abs() < 1e-7, "{:?}", sol.step);
        assert!(
            sol.step[1].abs() < 1e-7 && sol.step[2].abs() < 1e-7,
            "{:?}",
            sol.step
        );
        sol
    }

    #[test]
    fn a_held_bound_makes_negative_curvature_along_it_exact() {
        // Row w = 0, bound v >= 0: on the row's null space B is indefinite (v); with the
        // bound held, B + rho e_v e_v' is positive. Stationarity of B at the exact step gives
        // the bound's multiplier nu_v = -1 (lower side).
        let sol = held_qp(
            &CscPattern::from_triplets(1, 3, &[(0, 2)]),
            &[1.0],
            &QpBounds {
                x_lower: &[f64::NEG_INFINITY, 0.0, f64::NEG_INFINITY],
                x_upper: &[f64::INFINITY; 3],
                g_lower: &[0.0],
                g_upper: &[0.0],
            },
        );
        assert!((sol.nu[1] + 1.0).abs() < 1e-7, "{:?}", sol.nu);
    }

    #[test]
    fn a_held_constraint_row_makes_negative_curvature_along_it_exact() {
        // Rows w = 0 and v + w >= 0 (two entries: its couplings join P's pattern). With the
        // second held only u is free on the rows' null space. Stationarity of B: v:
        // 1 + lambda_1 = 0, w: lambda_0 + lambda_1 = 0, so lambda = (1, -1) (the lower
        // side's multiplier is negative).
        let sol = held_qp(
            &CscPattern::from_triplets(2, 3, &[(0, 2), (1, 1), (1, 2)]),
            &[1.0, 1.0, 1.0],
            &QpBounds {
                x_lower: &[f64::NEG_INFINITY; 3],
                x_upper: &[f64::INFINITY; 3],
                g_lower: &[0.0, 0.0],
                g_upper: &[0.0, f64::INFINITY],
            },
        );
        assert!((sol.lambda[0] - 1.0).abs() < 1e-6, "{:?}", sol.lambda);
        assert!((sol.lambda[1] + 1.0).abs() < 1e-6, "{:?}", sol.lambda);
    }

    #[test]
    fn negative_curvature_on_the_null_space_gets_the_inertia_correction() {
        // H = diag(-c, 1), row d1 = 0: on the null space (d0 free) the curvature is -c, which
        // no rho removes; delta must exceed c (scale max(1, c) = c here).
        let pattern = CscPattern::from_triplets(1, 2, &[(0, 1)]);
        let jac = [1.0];
        let bounds = QpBounds {
            x_lower: &[f64::NEG_INFINITY, f64::NEG_INFINITY],
            x_upper: &[f64::INFINITY, f64::INFINITY],
            g_lower: &[0.0],
            g_upper: &[0.0],
        };
        let layout = QpLayout::new(&pattern, &bounds, &[0..2], false);
        let a_values = layout.a_values(&jac);
        let mut p = Vec::new();
        let mut aug = Augmentation::new(&layout).expect("one equality row");
        let delta = aug
            .choose(&[-3.0, 0.0, 1.0], &a_values, 1e-8, &[], &mut p)
            .expect("delta up to 1e2 x scale")
            .delta;
        // Tenfold steps from 1e-4 x 3: delta = 3 leaves d0 singular, 30 is the first that
        // passes.
        assert!((delta - 30.0).abs() < 1e-9, "{delta}");
        // The next iteration starts from a tenth of the last delta (3, singular), then 30.
        let again = aug
            .choose(&[-3.0, 0.0, 1.0], &a_values, 1e-8, &[], &mut p)
            .expect("as before")
            .delta;
        assert!((again - 30.0).abs() < 1e-9, "{again}");
    }
}
