//! The QP on a predicted active set: the last QP's active inequality rows become equalities,
//! the others are dropped, and Clarabel solves the equality-constrained QP. With only a
//! ZeroCone Clarabel's interior-point method ends at its starting point (one KKT
//! factorisation, zero iterations) where the full QP takes 10-15 factorisations. The answer
//! is the full QP's solution only when it passes the full QP's KKT test; otherwise the
//! prediction is corrected (primal-dual active-set rounds) or given up, and the caller
//! solves the full QP. This module decides nothing about when to predict (`solver/qps.rs`).

use super::QpSolution;
use super::{clarabel_settings, inf_norm, Answer, QpBounds, QpData, QpLayout, QpOptions};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Equality-constrained solves one prediction may take (the first guess and its
/// corrections). Goddard's degenerate sets and Delta III's need two or three; each round
/// costs a factorisation.
const ROUNDS: usize = 4;

/// Rows leave a prediction when their multiplier is below this fraction of the most
/// negative one (and below the tolerance). In a degenerate set only the clearly wrong rows
/// leave at first. On Goddard's coast the thrust's lower bounds and the mass's lower bounds
/// fix the same thing (mass cannot fall below 0.6 nor rise, so thrust is 0); the equality
/// QP splits their multipliers with wrong signs, about -1e-3 on the thrust bounds and -5e-6
/// on the mass bounds. The thrust bounds leave, and with the mass bounds alone the next
/// round's multipliers are unique and right; both leaving freed thrust and mass and cycled.
const LEAVE_FRACTION: f64 = 0.1;

/// Interior-point iterations an equality-constrained solve may take. A well-posed one needs
/// none; more means the predicted rows leave the KKT matrix (nearly) singular.
const MAX_ITERATIONS: u32 = 3;

/// The Clarabel solver of the last equality QP, kept for the next one on the same active
/// set: Clarabel's data updates keep the set-up's ordering (AMD), symbolic factorisation
/// and equilibration (orbit raising's QP time 0.11 -> 0.05 s, docs/solver.md). The kept
/// equilibration is the first solve's; a later one may then take an iteration or two.
#[derive(Default)]
pub struct KeptSolver {
    active: Vec<bool>,
    solver: Option<DefaultSolver<f64>>,
    /// Clarabel set-ups so far (the solves that could not update the kept solver).
    set_ups: usize,
}

/// What one equality-constrained solve says.
enum Round {
    /// The full QP's solution.
    Solution(QpSolution),
    /// The next guess: rows whose multiplier has the wrong sign leave; when none does, the
    /// violated rows join.
    Corrected(Vec<bool>),
}

impl QpLayout {
    /// Solves the QP on the predicted active set `active` (one flag per NonnegativeCone row,
    /// as `QpSolution::active`). `Some` is the full QP's solution (within
    /// `options.tolerance`); `None` when the prediction failed (the caller then solves the
    /// full QP). Elastic layouts are never predicted.
    pub fn solve_predicted(
        &self,
        data: &QpData<'_>,
        bounds: &QpBounds<'_>,
        options: &QpOptions,
        active: &[bool],
        kept_solver: &mut KeptSolver,
    ) -> Option<QpSolution> {
        if self.n_slacks > 0 || active.len() != self.n_rows - self.n_zero_rows {
            return None;
        }
        let a_values = self.a_values(data.jac_values);
        let b = self.rhs(data, bounds);
        if data
            .gradient
            .iter()
            .chain(&b)
            .chain(data.hessian_upper)
            .chain(&a_values)
            .any(|v| !v.is_finite())
        {
            return None;
        }
        let mut guess = active.to_vec();
        let mut iterations = 0;
        for _ in 0..ROUNDS {
            let round = self.solve_on(
                data,
                options,
                &a_values,
                &b,
                &guess,
                kept_solver,
                &mut iterations,
            )?;
            match round {
                Round::Solution(sol) => return Some(sol),
                Round::Corrected(next) => guess = next,
            }
        }
        None
    }

    /// One equality-constrained solve on `active`; `None` when Clarabel gives no usable
    /// answer. `iterations` accumulates Clarabel's iterations over the rounds.
    #[allow(clippy::too_many_arguments)]
    fn solve_on(
        &self,
        data: &QpData<'_>,
        options: &QpOptions,
        a_values: &[f64],
        b: &[f64],
        active: &[bool],
        kept_solver: &mut KeptSolver,
        iterations: &mut u32,
    ) -> Option<Round> {
        let n = self.n_vars;
        // Row r of the full QP is row kept_as[r] of the reduced one.
        let mut kept_as = vec![None; self.n_rows];
        let mut kept = 0;
        for r in 0..self.n_rows {
            if r < self.n_zero_rows || active[r - self.n_zero_rows] {
                kept_as[r] = Some(kept);
                kept += 1;
            }
        }
        if kept == 0 {
            return None;
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(self.a_row_idx.len());
        let mut values = Vec::with_capacity(self.a_row_idx.len());
        col_ptr.push(0);
        for j in 0..n {
            for k in self.a_col_ptr[j]..self.a_col_ptr[j + 1] {
                if let Some(r) = kept_as[self.a_row_idx[k]] {
                    row_idx.push(r);
                    values.push(a_values[k]);
                }
            }
            col_ptr.push(row_idx.len());
        }
        let reduced_b: Vec<f64> = (0..self.n_rows)
            .filter(|&r| kept_as[r].is_some())
            .map(|r| b[r])
            .collect();
        // Equilibrated even for an augmented P (which the full QP is not, qp.rs): what
        // equilibration costs there is interior-point iterations, and here there are none;
        // without it ascent2d's equality QPs missed the tolerance (AlmostSolved, or no
        // answer in MAX_ITERATIONS) and no prediction held.
        let mut settings = clarabel_settings(options, true);
        settings.max_iter = MAX_ITERATIONS;
        let q = self.linear_term(data, a_values);
        let solver = match &mut kept_solver.solver {
            Some(solver) if kept_solver.active == active => {
                // The same rows as last time: new values in the set-up's structure.
                solver.update_settings(settings).ok()?;
                solver.update_P(&data.hessian_upper.to_vec()).ok()?;
                solver.update_A(&values).ok()?;
                solver.update_q(&q).ok()?;
                solver.update_b(&reduced_b).ok()?;
                solver
            }
            _ => {
                let a = CscMatrix::new(kept, n, col_ptr, row_idx, values);
                let p = CscMatrix::new(
                    n,
                    n,
                    self.p_col_ptr.clone(),
                    self.p_row_idx.clone(),
                    data.hessian_upper.to_vec(),
                );
                let cones = [SupportedConeT::ZeroConeT(kept)];
                kept_solver.active = active.to_vec();
                kept_solver.solver = None;
                kept_solver.set_ups += 1;
                let solver = DefaultSolver::new(&p, &q, &a, &reduced_b, &cones, settings).ok()?;
                kept_solver.solver.insert(solver)
            }
        };
        solver.solve();
        let sol = &solver.solution;
        *iterations += sol.iterations;
        if sol.status != SolverStatus::Solved
            || sol.x.len() != n
            || sol.x.iter().chain(&sol.z).any(|v| !v.is_finite())
        {
            return None;
        }

        // The full QP's KKT conditions. Stationarity and the kept rows hold by the reduced
        // solve; left to test are the dropped rows (A x <= b) and the kept inequality rows'
        // multipliers (z >= 0).
        let mut ax = vec![0.0; self.n_rows];
        for j in 0..n {
            for k in self.a_col_ptr[j]..self.a_col_ptr[j + 1] {
                ax[self.a_row_idx[k]] += a_values[k] * sol.x[j];
            }
        }
        // Absolute in the primal (the rows are scaled): b also holds distances to far
        // bounds, and a tolerance relative to |b| would accept a row violated by more than
        // the feasibility tolerance. Relative to the gradient in the dual.
        let primal_tol = options.tolerance;
        let dual_tol = options.tolerance * inf_norm(&q).max(1.0);
        let most_negative = (self.n_zero_rows..self.n_rows)
            .filter_map(|r| kept_as[r].map(|k| sol.z[k]))
            .fold(0.0f64, f64::min);
        let leave_below = -dual_tol.max(LEAVE_FRACTION * -most_negative);
        let wrong_sign = |r: usize| kept_as[r].is_some_and(|k| sol.z[k] < -dual_tol);
        let leaves = |r: usize| kept_as[r].is_some_and(|k| sol.z[k] < leave_below);
        let violated = |r: usize| kept_as[r].is_none() && b[r] - ax[r] < -primal_tol;
        let inequalities = self.n_zero_rows..self.n_rows;
        if inequalities.clone().any(wrong_sign) {
            // Removing first: a degenerate set (Goddard's, LEAVE_FRACTION) sheds its clearly
            // wrong-signed rows, and the next round tests the rest.
            let next = inequalities.map(|r| kept_as[r].is_some() && !leaves(r));
            return Some(Round::Corrected(next.collect()));
        }
        if inequalities.clone().any(violated) {
            let next = inequalities.map(|r| kept_as[r].is_some() || violated(r));
            return Some(Round::Corrected(next.collect()));
        }
        let mut z = vec![0.0; self.n_rows];
        for r in 0..self.n_rows {
            if let Some(k) = kept_as[r] {
                z[r] = if r < self.n_zero_rows {
                    sol.z[k]
                } else {
                    sol.z[k].max(0.0)
                };
            }
        }
        Some(Round::Solution(self.answer(
            data,
            a_values,
            &sol.x,
            z,
            Answer {
                status: sol.status,
                iterations: *iterations,
                primal_residual: sol.r_prim,
                dual_residual: sol.r_dual,
                active: active.to_vec(),
                predicted: true,
            },
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{options, small_qp};
    use super::super::{QpBounds, QpData, QpLayout};
    use super::KeptSolver;
    use crate::nlp::CscPattern;
    use clarabel::solver::SolverStatus;

    fn assert_kkt_point(sol: &super::QpSolution) {
        assert_eq!(sol.status, SolverStatus::Solved);
        assert!(sol.predicted);
        assert!((sol.step[0] - 0.6).abs() < 1e-8, "{:?}", sol.step);
        assert!((sol.step[1] - 0.4).abs() < 1e-8, "{:?}", sol.step);
        assert!((sol.lambda[0] - 1.0).abs() < 1e-7, "{:?}", sol.lambda);
        assert!((sol.lambda[1] - 0.4).abs() < 1e-7, "{:?}", sol.lambda);
        assert!(sol.nu[1].abs() < 1e-12, "{:?}", sol.nu);
        assert_eq!(sol.active, vec![true, false]);
    }

    #[test]
    fn the_full_qps_active_set_gives_its_solution_from_the_equality_qp() {
        small_qp(|layout, data, bounds| {
            let full = layout.solve(data, bounds, &options());
            assert!(!full.predicted);
            assert_eq!(full.active, vec![true, false]);
            let sol = layout
                .solve_predicted(
                    data,
                    bounds,
                    &options(),
                    &full.active,
                    &mut KeptSolver::default(),
                )
                .expect("the right active set verifies");
            assert_kkt_point(&sol);
            assert_eq!(sol.iterations, 0);
        });
    }

    #[test]
    fn a_missing_row_joins_and_an_inconsistent_set_is_given_up() {
        small_qp(|layout, data, bounds| {
            // Nothing active: d = (1, 0) violates row 1, which joins in the second round.
            let sol = layout
                .solve_predicted(
                    data,
                    bounds,
                    &options(),
                    &[false, false],
                    &mut KeptSolver::default(),
                )
                .expect("one correction suffices");
            assert_kkt_point(&sol);
            // Both active: three rows on two variables, inconsistent; Clarabel finds no
            // answer and the prediction is given up.
            assert!(layout
                .solve_predicted(
                    data,
                    bounds,
                    &options(),
                    &[true, true],
                    &mut KeptSolver::default()
                )
                .is_none());
        });
    }

    #[test]
    fn the_kept_solver_takes_the_next_qps_data() {
        // Row 1 active: d = (0.6, 0.4) whatever the gradient; stationarity
        // d + grad + J' lambda = 0 gives lambda = (1, 0.4) for grad = (-2, -1) and
        // (1.5, 0.9) for grad = (-3, -1). The second solve updates the first's Clarabel
        // solver (same rows) instead of setting up a new one.
        small_qp(|layout, data, bounds| {
            let mut kept = KeptSolver::default();
            let first = layout
                .solve_predicted(data, bounds, &options(), &[true, false], &mut kept)
                .expect("the right active set verifies");
            assert_kkt_point(&first);
            assert_eq!(kept.set_ups, 1);
            let steeper = QpData {
                gradient: &[-3.0, -1.0],
                ..*data
            };
            let second = layout
                .solve_predicted(&steeper, bounds, &options(), &[true, false], &mut kept)
                .expect("the right active set verifies");
            assert_eq!(kept.set_ups, 1);
            assert!((second.step[0] - 0.6).abs() < 1e-8, "{:?}", second.step);
            assert!((second.step[1] - 0.4).abs() < 1e-8, "{:?}", second.step);
            assert!((second.lambda[0] - 1.5).abs() < 1e-7, "{:?}", second.lambda);
            assert!((second.lambda[1] - 0.9).abs() < 1e-7, "{:?}", second.lambda);
        });
    }

    #[test]
    fn bounds_join_and_leave_over_the_rounds() {
        // min -d0 - d1 + 1e-3/2 (d0^2 + d1^2) + 1/2 d2^2 with 0 <= d0, d1 <= 1 and the
        // equality d2 = 0. From nothing active the minimiser (1000, 1000, 0) violates both
        // upper bounds; they join, and the answer is d = (1, 1, 0) with bound multipliers
        // 1 - 1e-3.
        let pattern = CscPattern::from_triplets(1, 3, &[(0, 2)]);
        let bounds = QpBounds {
            x_lower: &[0.0, 0.0, f64::NEG_INFINITY],
            x_upper: &[1.0, 1.0, f64::INFINITY],
            g_lower: &[0.0],
            g_upper: &[0.0],
        };
        let layout = QpLayout::new(&pattern, &bounds, &[0..3], false);
        let data = QpData {
            x: &[0.0, 0.0, 0.0],
            constraint_constant: &[0.0],
            jac_values: &[1.0],
            gradient: &[-1.0, -1.0, 0.0],
            hessian_upper: &[1e-3, 0.0, 1e-3, 0.0, 0.0, 1.0],
            slack_weight: 0.0,
            augmentation: 0.0,
            held: &[],
        };
        // NonnegativeCone rows: d0's upper and lower bound, then d1's.
        let at_the_upper_bounds = |sol: &super::QpSolution| {
            assert!((sol.step[0] - 1.0).abs() < 1e-8, "{:?}", sol.step);
            assert!((sol.step[1] - 1.0).abs() < 1e-8, "{:?}", sol.step);
            assert!((sol.nu[0] - 0.999).abs() < 1e-8, "{:?}", sol.nu);
            assert!((sol.nu[1] - 0.999).abs() < 1e-8, "{:?}", sol.nu);
            assert_eq!(sol.active, vec![true, false, true, false]);
        };
        let sol = layout
            .solve_predicted(
                &data,
                &bounds,
                &options(),
                &[false; 4],
                &mut KeptSolver::default(),
            )
            .expect("the bounds join in one round");
        at_the_upper_bounds(&sol);
        // Both lower bounds active: their multipliers are -1, they leave; the
        // unconstrained minimiser violates the upper bounds, which join: three rounds.
        let sol = layout
            .solve_predicted(
                &data,
                &bounds,
                &options(),
                &[false, true, false, true],
                &mut KeptSolver::default(),
            )
            .expect("three rounds suffice");
        at_the_upper_bounds(&sol);
    }

    #[test]
    fn an_unbounded_equality_qp_is_given_up() {
        // min -d0 - d1 s.t. d0 - d1 = 0, P = 0, no bounds: unbounded along (1, 1).
        let pattern = CscPattern::from_triplets(1, 2, &[(0, 0), (0, 1)]);
        let bounds = QpBounds {
            x_lower: &[f64::NEG_INFINITY; 2],
            x_upper: &[f64::INFINITY; 2],
            g_lower: &[0.0],
            g_upper: &[0.0],
        };
        let layout = QpLayout::new(&pattern, &bounds, &[0..2], false);
        let data = QpData {
            x: &[0.0, 0.0],
            constraint_constant: &[0.0],
            jac_values: &[1.0, -1.0],
            gradient: &[-1.0, -1.0],
            hessian_upper: &[0.0, 0.0, 0.0],
            slack_weight: 0.0,
            augmentation: 0.0,
            held: &[],
        };
        assert!(layout
            .solve_predicted(&data, &bounds, &options(), &[], &mut KeptSolver::default())
            .is_none());
    }
}
