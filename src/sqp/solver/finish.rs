//! The end of a solve: the final correction of a converged point, the closing notes of the
//! log, and the `SqpResult` in the NLP's own units (also the results of a solve that ends
//! before its first iteration).
//!
//! It changes no decision of the loop: the status it is given is the status returned.

use super::qps::{usable, QpHessian, Qps};
use super::state::{LastIteration, State};
use super::Solver;
use crate::sqp::qp::QpBounds;
use crate::sqp::result::SqpResult;
use crate::sqp::scaling::ScaledNlp;
use crate::sqp::status::SqpStatus;
use crate::sqp::termination::{
    violation, BothMeasures, KktBounds, KktLevel, KktMeasures, KktTolerances, KktWork, UnscaledView,
};
use std::time::Instant;

/// The final correction runs when the scaled violation of a converged point is above this
/// fraction of `feasibility_tolerance`.
const FINAL_CORRECTION_FRACTION: f64 = 1e-2;

impl Solver<'_> {
    /// The final correction (for a converged point), the closing notes and the result.
    pub(super) fn finish(mut self, status: SqpStatus) -> SqpResult {
        if status.is_success() {
            self.final_correction(status == SqpStatus::Converged);
        }
        let measures = self.measure();
        let settings = self.settings;
        if settings.print_level >= 1 {
            let iteration = self.info.iteration;
            self.log.note(&format!(
                "SQP finished after {iteration} iterations: {status}"
            ));
            let (a, b) = (&measures.scaled, &measures.unscaled);
            self.log.note(&format!(
                "KKT measures: scaled {:.1e} / {:.1e} / {:.1e}, unscaled (relative) {:.1e} / {:.1e} / \
                 {:.1e} (stationarity / feasibility / complementarity; tolerances {:.0e} / {:.0e} / {:.0e})",
                a.stationarity,
                a.primal,
                a.complementarity,
                b.stationarity,
                b.primal,
                b.complementarity,
                settings.tolerance,
                settings.feasibility_tolerance,
                settings.complementarity_tolerance
            ));
            if status != SqpStatus::Converged && a.stationarity > settings.tolerance {
                self.log_largest_residual();
            }
        }
        self.result(status, &measures)
    }

    /// Where a point that did not converge misses stationarity most: the variable with the
    /// largest Lagrangian-gradient component (after `measure`), so a user sees whether it is
    /// one variable (a flat direction, a badly scaled one) or the whole trajectory.
    fn log_largest_residual(&mut self) {
        let residual = self.work.kkt.residual();
        let Some((j, r)) = residual
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        else {
            return;
        };
        let (j, r) = (j, *r);
        let large = residual.iter().filter(|v| v.abs() > 0.1 * r.abs()).count();
        let label = self.problem.var_label(j);
        self.log.note(&format!(
            "stationarity is largest at {} (scaled residual {r:.1e}; {large} of {} variables \
             within a tenth of it)",
            label.place(),
            residual.len()
        ));
    }

    /// Final correction: a converged (or acceptable) point that is not exactly feasible gets
    /// one full QP step (a Newton step on the active set, which squares the violation), kept
    /// only when the new point passes the same test as well (`converged`: the convergence
    /// test; otherwise the acceptable level). An acceptable point's node gaps are what the
    /// verification's single shooting amplifies along an unstable trajectory. Without it the last iterate's violation is
    /// whatever the previous step left below the scaled tolerance: on HS106, whose rows hold
    /// terms of 1e7, 1.2e-8 in the rows' own units.
    fn final_correction(&mut self, converged: bool) {
        let elapsed = self.timers.elapsed();
        let before = self.measure().scaled;
        // Below a hundredth of the tolerance squaring the violation buys nothing a user
        // can see, and the QP and the evaluation are a fifth of a four-iteration solve.
        let settings = self.settings;
        let worth_it = before.primal > FINAL_CORRECTION_FRACTION * settings.feasibility_tolerance;
        if !(worth_it && elapsed < settings.time_limit) {
            return;
        }
        let correction = correction_step(
            &mut self.problem,
            &mut self.qps,
            &self.bounds.qp(),
            (&self.bounds.kkt(), &self.bounds.view()),
            &self.state,
            &self.hessian.qp(),
            (&self.tolerances, converged),
            settings.time_limit - elapsed,
            &mut self.work.kkt,
        );
        if let Some((corrected, qp_iterations)) = correction {
            self.state = corrected;
            self.info.iteration += 1;
            self.info.last = LastIteration {
                qp_status: "final".into(),
                qp_iterations,
                step_length: 1.0,
                merit: self.state.f,
                ..LastIteration::default()
            };
            let measures = self.measure();
            self.log_row(&measures);
        }
    }

    /// The result in the NLP's units: the point, values and multipliers unscaled, the
    /// measures and the counters.
    fn result(&mut self, status: SqpStatus, measures: &BothMeasures) -> SqpResult {
        let (_, dual) = self.unscaled_infeasibilities();
        let (problem, state, bounds) = (&self.problem, &self.state, &self.bounds);
        let s = &problem.scaling;
        let n = problem.n_vars;
        let m = problem.n_cons;
        let x: Vec<f64> = (0..n).map(|j| state.x[j] * s.var_scale[j]).collect();
        let g: Vec<f64> = (0..m).map(|i| state.g[i] / s.con_scale[i]).collect();
        let lambda = (0..m)
            .map(|i| state.lambda[i] * s.con_scale[i] / s.obj_scale)
            .collect();
        let nu = (0..n)
            .map(|j| state.nu[j] / (s.obj_scale * s.var_scale[j]))
            .collect();
        let (g_viol, _) = violation(&g, &bounds.unscaled_g_lower, &bounds.unscaled_g_upper);
        let (x_viol, _) = violation(&x, &bounds.unscaled_x_lower, &bounds.unscaled_x_upper);
        let (qps, info) = (&self.qps, &self.info);
        SqpResult {
            status,
            x,
            objective: state.f / s.obj_scale,
            constraint_values: g,
            constraint_multipliers: lambda,
            bound_multipliers: nu,
            primal_infeasibility: g_viol.max(x_viol),
            dual_infeasibility: dual,
            scaled_primal_infeasibility: measures.scaled.primal,
            scaled_stationarity: measures.scaled.stationarity,
            scaled_complementarity: measures.scaled.complementarity,
            relative: measures.unscaled,
            iterations: info.iteration,
            qp_solves: qps.solves,
            qp_iterations: qps.iterations,
            qp_predicted: qps.prediction.hits,
            function_evaluations: problem.counts.functions,
            derivative_evaluations: problem.counts.derivatives,
            hessian_evaluations: problem.counts.hessians,
            hessian_stats: self.hessian.approx.stats.clone(),
            elastic_iterations: info.elastic_iterations,
            second_order_corrections: info.soc_accepted,
            merit_penalty: self.penalty.largest,
            solve_time: self.timers.elapsed(),
            qp_time: qps.seconds,
            evaluation_time: problem.counts.seconds,
        }
    }
}

/// The final correction step at a converged (or acceptable) `state`: the full step of the
/// normal QP, with the QP's multipliers. `None` when the QP or an evaluation fails, or when
/// the new point does not pass the same test or is not less violated.
#[allow(clippy::too_many_arguments)]
fn correction_step(
    problem: &mut ScaledNlp<'_>,
    qps: &mut Qps,
    bounds: &QpBounds<'_>,
    kkt: (&KktBounds<'_>, &UnscaledView<'_>),
    state: &State,
    hessian: &QpHessian<'_>,
    (tolerances, converged): (&KktTolerances, bool),
    time_left: f64,
    work: &mut KktWork,
) -> Option<(State, u32)> {
    if hessian.normal.len() != qps.normal.p_nnz() {
        return None;
    }
    let data = hessian.normal_data(state);
    let sol = qps.solve(false, &data, bounds, time_left);
    if !usable(sol.status) {
        return None;
    }
    let n = state.x.len();
    let x: Vec<f64> = (0..n)
        .map(|j| (state.x[j] + sol.step[j]).clamp(bounds.x_lower[j], bounds.x_upper[j]))
        .collect();
    let corrected = State::at(problem, x, sol.lambda, sol.nu).ok()?;
    let (kkt_bounds, kkt_view) = kkt;
    let before = state.measure(kkt_bounds, kkt_view, work);
    let after = corrected.measure(kkt_bounds, kkt_view, work);
    let level = tolerances.level_of_both(&after);
    let passes = match converged {
        true => level == KktLevel::Converged,
        false => level != KktLevel::No,
    };
    (passes && after.scaled.primal < before.scaled.primal).then_some((corrected, sol.iterations))
}

/// The result of a solve that ends before its first iteration: no point, no values.
pub(super) fn empty_result(status: SqpStatus, n: usize, m: usize, started: Instant) -> SqpResult {
    SqpResult {
        status,
        x: vec![f64::NAN; n],
        objective: f64::NAN,
        constraint_values: vec![f64::NAN; m],
        constraint_multipliers: vec![0.0; m],
        bound_multipliers: vec![0.0; n],
        primal_infeasibility: f64::NAN,
        dual_infeasibility: f64::NAN,
        scaled_primal_infeasibility: f64::NAN,
        scaled_stationarity: f64::NAN,
        scaled_complementarity: f64::NAN,
        relative: KktMeasures {
            primal: f64::NAN,
            stationarity: f64::NAN,
            complementarity: f64::NAN,
        },
        iterations: 0,
        qp_solves: 0,
        qp_iterations: 0,
        qp_predicted: 0,
        function_evaluations: 0,
        derivative_evaluations: 0,
        hessian_evaluations: 0,
        hessian_stats: Default::default(),
        elastic_iterations: 0,
        second_order_corrections: 0,
        merit_penalty: 0.0,
        solve_time: started.elapsed().as_secs_f64(),
        qp_time: 0.0,
        evaluation_time: 0.0,
    }
}

/// The result of a solve whose starting point could not be evaluated, with the counters.
pub(super) fn finish_early(
    status: SqpStatus,
    problem: &ScaledNlp<'_>,
    qps: &Qps,
    started: Instant,
) -> SqpResult {
    let mut r = empty_result(status, problem.n_vars, problem.n_cons, started);
    r.function_evaluations = problem.counts.functions;
    r.derivative_evaluations = problem.counts.derivatives;
    r.evaluation_time = problem.counts.seconds;
    r.qp_solves = qps.solves;
    r
}
