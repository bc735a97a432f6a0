//! The named steps of one pass of the SQP loop (`Solver::iterate`), in their order: the
//! second-order check of a candidate (`confirm`), the KKT measures and the log row, the
//! termination test, the limits, the QP's Hessian (`build_qp`), the QP (`solve_qp`), the test
//! with the QP's multipliers, the penalty update, the zero-step test, the line search and the
//! move (`accept`, with `update_hessian`).
//!
//! A step that cannot go on ends the pass (`Flow`); every retry or fallback goes through
//! `Solver::recover` (`recover.rs`), never decided here.

use super::line_search::{line_search, Accepted};
use super::qps::{qp_tolerance, status_name};
use super::recover::{diverging, Trouble};
use super::second_order::{self, Verdict};
use super::state::{LastIteration, State};
use super::step::{compute_step, Step, StepOutcome};
use super::{inf_norm, Flow, Pass, Solver};
use crate::sqp::least_norm::Projection;
use crate::sqp::log::LogRow;
use crate::sqp::merit::{merit, row_violations, update_weights};
use crate::sqp::status::SqpStatus;
use crate::sqp::termination::{
    both_measures, lagrangian_gradient, violation, BothMeasures, KktLevel, KktPoint,
};
use std::ops::ControlFlow::{Break, Continue};

/// The acceptable level ends a solve after `acceptable_iterations` iterations in a row only
/// while the objective moves by less than this times `tolerance`, relative, per iteration
/// (Goddard's singular arc at the end: 3e-7; a quasi-Newton crawl down MGH's penalty
/// function I: 1e-3).
const ACCEPTABLE_OBJECTIVE_CHANGE: f64 = 10.0;

/// Accepted points whose merit the nonmonotone line search may compare against.
const NONMONOTONE_MEMORY: usize = 4;

impl Solver<'_> {
    /// The second-order check of a point that earned `status` to first order: the status
    /// stands at a minimum, a proven saddle ends the solve, an escape moves the point
    /// (`recover`) and starts the next pass.
    pub(super) fn confirm(&mut self, status: SqpStatus) -> Flow {
        let pattern = self.second_order_pattern.as_ref();
        let escapes_left = self.info.escapes < second_order::MAX_ESCAPES;
        let verdict = pattern.map_or(Verdict::Minimum, |p| {
            second_order::verdict(
                &mut self.problem,
                p,
                &self.state,
                &self.penalty.weights,
                &self.bounds.qp(),
                escapes_left,
            )
        });
        match verdict {
            Verdict::Minimum => Break(Pass::Stop(status)),
            Verdict::Saddle(eigenvalue) => {
                self.log.note(&format!(
                    "second-order check: curvature {eigenvalue:.2e} on the null space of \
                     the active constraints, and no step along it lowers the merit: not a \
                     minimum"
                ));
                Break(Pass::Stop(SqpStatus::NotAMinimum {
                    iteration: self.info.iteration,
                }))
            }
            Verdict::Escape(next, eigenvalue) => {
                Break(self.recover(Trouble::Saddle { next, eigenvalue }).into())
            }
        }
    }

    /// The KKT measures at the current point with the current multipliers.
    pub(super) fn measure(&mut self) -> BothMeasures {
        self.state
            .measure(&self.bounds.kkt(), &self.bounds.view(), &mut self.work.kkt)
    }

    /// One row of the iteration table for the current point.
    pub(super) fn log_row(&mut self, measures: &BothMeasures) {
        if self.log.level == 0 {
            return;
        }
        let (primal, dual) = self.unscaled_infeasibilities();
        let iteration = self.info.iteration;
        let last = &self.info.last;
        self.log.row(&LogRow {
            iteration,
            objective: self.state.f / self.problem.scaling.obj_scale,
            primal_infeasibility: primal,
            dual_infeasibility: dual,
            complementarity: measures.scaled.complementarity,
            step_length: if iteration == 0 {
                f64::NAN
            } else {
                last.step_length
            },
            merit: if iteration == 0 {
                self.state.f
            } else {
                last.merit
            },
            penalty: self.penalty.largest,
            qp_status: if iteration == 0 && last.qp_status.is_empty() {
                "-"
            } else {
                &last.qp_status
            },
            qp_iterations: last.qp_iterations,
            hessian: last.hessian,
            hessian_clipped: last.clipped,
            seconds: self.timers.elapsed(),
        });
    }

    /// Largest unscaled constraint violation and unscaled Lagrangian-gradient norm at the
    /// current point.
    pub(super) fn unscaled_infeasibilities(&mut self) -> (f64, f64) {
        let problem = &self.problem;
        let state = &self.state;
        let s = &problem.scaling;
        let mut primal = 0.0f64;
        for i in 0..problem.n_cons {
            let c = s.con_scale[i];
            let e = ((problem.g_lower[i] - state.g[i]) / c)
                .max((state.g[i] - problem.g_upper[i]) / c)
                .max(0.0);
            primal = primal.max(e);
        }
        let work = &mut self.work.unscaled;
        lagrangian_gradient(
            &state.grad,
            &problem.pattern,
            &state.jac,
            &state.lambda,
            Some(&state.nu),
            work,
        );
        let mut dual = 0.0f64;
        for j in 0..problem.n_vars {
            dual = dual.max((work[j] / (s.obj_scale * s.var_scale[j])).abs());
        }
        (primal, dual)
    }

    /// The KKT test at the current point: a converged point, or an acceptable one whose
    /// objective has stalled long enough, becomes the candidate of the next pass. Records
    /// whether the point is acceptable (the fallback of a failure in this pass).
    pub(super) fn check_termination(&mut self, measures: &BothMeasures) -> Flow {
        let level = self.tolerances.level_of_both(measures);
        let info = &mut self.info;
        let stopping = match level {
            KktLevel::Converged => Some(SqpStatus::Converged),
            KktLevel::Acceptable => {
                // Only while the objective has stalled: a slow but steady descent (a
                // quasi-Newton crawl along a valley) is not yet at its optimum.
                let f = self.state.f;
                let stalled = info.previous_f.is_some_and(|p: f64| {
                    (f - p).abs()
                        <= ACCEPTABLE_OBJECTIVE_CHANGE
                            * self.settings.tolerance
                            * f.abs().max(p.abs())
                });
                info.acceptable_count = if stalled {
                    info.acceptable_count + 1
                } else {
                    0
                };
                (info.acceptable_count >= self.settings.acceptable_iterations)
                    .then_some(SqpStatus::Acceptable)
            }
            KktLevel::No => {
                info.acceptable_count = 0;
                None
            }
        };
        info.previous_f = Some(self.state.f);
        if stopping == Some(SqpStatus::Acceptable) && !info.fresh_start_done {
            self.fresh_start();
            return Break(Pass::Again);
        }
        let info = &mut self.info;
        if let Some(status) = stopping {
            info.candidate = Some(status);
            return Break(Pass::Again);
        }
        info.acceptable_now = level != KktLevel::No;
        Continue(())
    }

    /// The first stall at the acceptable level starts afresh at the same point, once: the
    /// Hessian blocks reset and the multipliers zero, so that the next QP's multipliers are
    /// the QP's own and not the damped history of the iterations that stalled (what a
    /// mission's extra `polish` step used to do by hand). A point that is a regular KKT point
    /// then passes the test at the tolerance; one that is not stalls again and ends
    /// `Acceptable`.
    fn fresh_start(&mut self) {
        self.info.fresh_start_done = true;
        self.info.before_fresh_start = Some(self.state.clone());
        self.info.acceptable_count = 0;
        self.info.history.clear();
        let r = self.hessian.approx.reset_all();
        self.info.just_reset = true;
        self.state.lambda.fill(0.0);
        self.state.nu.fill(0.0);
        self.hessian.lambda.fill(0.0);
        self.log.note(&format!(
            "acceptable level for {} iterations with the objective stalled: a fresh start \
             at this point ({r} Hessian blocks reset, multipliers from the next QP)",
            self.settings.acceptable_iterations
        ));
    }

    /// The iteration and time limits and the stop request; gives the time left.
    pub(super) fn check_limits(&mut self) -> Flow<f64> {
        if self.info.iteration >= self.settings.max_iterations {
            return Break(Pass::Stop(SqpStatus::IterationLimit));
        }
        let elapsed = self.timers.elapsed();
        if elapsed >= self.settings.time_limit {
            return Break(Pass::Stop(SqpStatus::TimeLimit));
        }
        if crate::sqp::stop::requested() {
            return Break(Pass::Stop(SqpStatus::Interrupted));
        }
        Continue(self.settings.time_limit - elapsed)
    }

    /// The QPs' Hessian of this iteration: the exact Hessian evaluated (when used), the
    /// blocks clipped, the normal QP's augmented where it can be; and the QP tolerance.
    pub(super) fn build_qp(&mut self, measures: &BothMeasures) -> Flow {
        let h = &mut self.hessian;
        if let Some(hp) = &h.pattern {
            match self
                .problem
                .eval_hessian(&self.state.x, &h.lambda, hp, &mut h.values)
            {
                Ok(()) => h.approx.set_exact(hp, &h.values),
                Err(e) => return Break(Pass::Stop(SqpStatus::EvaluationError(e))),
            }
        }
        h.clipped = h.approx.qp_upper_values(&mut h.upper);
        h.rho = 0.0;
        if let Some(aug) = &mut h.augmentation {
            h.approx.raw_upper_values(&mut h.raw_upper);
            let a_values = self.qps.normal.a_values(&self.state.jac);
            let min_eigenvalue = self.settings.hessian_min_eigenvalue;
            self.qps.normal.held_rows(
                &self.qps.prediction.active,
                &self.state.x,
                &self.state.g,
                &self.bounds.qp(),
                HELD_DISTANCE,
                &mut h.held,
            );
            aug.retain_holdable(&mut h.held);
            match aug.choose(
                &h.raw_upper,
                &a_values,
                min_eigenvalue,
                &h.held,
                &mut h.normal_upper,
            ) {
                Some(chosen) => {
                    h.rho = chosen.rho;
                    h.clipped = 0;
                    if !chosen.with_held {
                        h.held.clear();
                    }
                    if self.log.level >= 2 {
                        self.log.detail(&format!(
                            "exact Hessian augmented with rho {:.1e}, delta {:.1e}{}",
                            chosen.rho,
                            chosen.delta,
                            if chosen.with_held {
                                format!(" ({} held rows)", h.held.len())
                            } else {
                                String::new()
                            }
                        ));
                    }
                }
                None => {
                    h.held.clear();
                    aug.fill(&h.upper, &a_values, 0.0, 0.0, &[], &mut h.normal_upper);
                    if self.log.level >= 2 {
                        self.log.detail("exact Hessian not positive on the equality rows' null space: blocks clipped");
                    }
                }
            }
        }
        self.qps.tolerance = if self.info.acceptable_now {
            self.settings.qp_tolerance
        } else {
            qp_tolerance(self.settings, &measures.scaled)
        };
        Continue(())
    }

    /// The l1 violation of the constraints at the current point (scaled).
    pub(super) fn violation(&self) -> f64 {
        let (_, theta) = violation(&self.state.g, &self.bounds.g_lower, &self.bounds.g_upper);
        theta
    }

    /// The QP step (normal, or elastic when the linearisation is inconsistent); without one
    /// the pass ends in `recover`.
    pub(super) fn solve_qp(&mut self, theta: f64, time_left: f64) -> Flow<Step> {
        let outcome = compute_step(
            &mut self.qps,
            &self.bounds.qp(),
            &self.state,
            &self.hessian.qp(),
            &mut self.penalty.elastic,
            self.settings,
            theta,
            time_left,
            &mut self.log,
        );
        let mut step = match outcome {
            StepOutcome::Step(s) => s,
            StepOutcome::Infeasible => return Break(self.recover(Trouble::Infeasible).into()),
            StepOutcome::TimeLimit => return Break(Pass::Stop(SqpStatus::TimeLimit)),
            StepOutcome::QpFailed(status) => {
                return Break(self.recover(Trouble::QpFailed(status)).into())
            }
        };
        if step.elastic {
            self.info.elastic_iterations += 1;
            self.elastic_streak(theta);
        } else {
            self.info.elastic_streak = 0;
            let projection = self.qps.least_norm_multipliers(
                &self.state.jac,
                &step.active,
                &mut step.lambda,
                &mut step.nu,
            );
            if let (Projection::Replaced { before, after }, true) =
                (projection, self.log.level >= 2)
            {
                self.log.detail(&format!(
                    "least-norm multipliers of the active rows: largest {before:.3e} -> {after:.3e}"
                ));
            }
        }
        Continue(step)
    }

    /// The elastic weight against a violation that persists: every `ELASTIC_STREAK` elastic
    /// steps in a row that have not halved the (nonlinear) violation `theta` raise the weight
    /// tenfold. Each elastic QP raises it only while its *linearised* reduction is below a
    /// tenth, and a weight below the constraints' multipliers lets the l1 merit settle at an
    /// infeasible point whose every step still reduces the linearisation that much: single_d
    /// with the exact Hessian crept for 500 iterations at weight 1e3 with the payload at its
    /// bound, the orbit out of reach (67 iterations with the rule; 124 when it waited ten
    /// steps).
    fn elastic_streak(&mut self, theta: f64) {
        let info = &mut self.info;
        info.elastic_streak += 1;
        if info.elastic_streak == 1 {
            info.streak_violation = theta;
            return;
        }
        if !info.elastic_streak.is_multiple_of(ELASTIC_STREAK) {
            return;
        }
        let weight = &mut self.penalty.elastic;
        if theta > 0.5 * info.streak_violation && *weight < self.settings.max_elastic_penalty {
            *weight = (*weight * 10.0).min(self.settings.max_elastic_penalty);
            self.log.note(&format!(
                "{ELASTIC_STREAK} elastic steps have not halved the violation ({:.2e} -> {theta:.2e}): \
                 elastic weight raised to {weight:.1e}",
                info.streak_violation
            ));
        }
        info.streak_violation = theta;
    }

    /// The KKT test at the current point with the QP's multipliers (exact for a zero
    /// step): when it passes, the point with those multipliers is the next candidate.
    pub(super) fn check_qp_multipliers(&mut self, step: &Step) -> Flow {
        if step.elastic {
            return Continue(());
        }
        let state = &self.state;
        let trial = KktPoint {
            x: &state.x,
            f_scaled: state.f,
            g: &state.g,
            grad: &state.grad,
            jac_values: &state.jac,
            lambda: &step.lambda,
            nu: &step.nu,
        };
        let kkt = (self.bounds.kkt(), self.bounds.view());
        let m_qp = both_measures(&trial, &kkt.0, &kkt.1, &mut self.work.kkt);
        if self.tolerances.level_of_both(&m_qp) != KktLevel::Converged {
            return Continue(());
        }
        self.state.lambda.copy_from_slice(&step.lambda);
        self.state.nu.copy_from_slice(&step.nu);
        self.info.last = LastIteration {
            qp_status: status_name(step.status, false, step.predicted),
            qp_iterations: step.qp_iterations,
            step_length: 0.0,
            ..LastIteration::default()
        };
        let measures = self.measure();
        self.log_row(&measures);
        self.info.candidate = Some(SqpStatus::Converged);
        Break(Pass::Again)
    }

    /// The merit's penalty weights from the QP's multipliers.
    pub(super) fn update_penalty(&mut self, step: &Step) {
        let (largest, row) = update_weights(&mut self.penalty.weights, &step.lambda);
        if largest > self.penalty.largest && self.log.level >= 2 {
            self.log.detail(&format!(
                "largest penalty weight {largest:.3e}: row {row} (multiplier {:.3e})",
                step.lambda.get(row).copied().unwrap_or(0.0)
            ));
        }
        self.penalty.largest = largest;
    }

    /// A QP step too short to move while the KKT test failed goes to `recover`: its
    /// multipliers are not accurate enough, or the tolerances are below what the problem
    /// allows.
    pub(super) fn check_step_size(&mut self, step: &Step) -> Flow {
        let d_norm = inf_norm(&step.d);
        let x_norm = inf_norm(&self.state.x);
        if d_norm <= 1e-15 * (1.0 + x_norm) && !step.elastic {
            return Break(self.recover(Trouble::ZeroStep).into());
        }
        Continue(())
    }

    /// The line search on the l1 merit against the nonmonotone reference; a failed one goes
    /// to `recover`.
    pub(super) fn line_search(
        &mut self,
        step: &Step,
        theta: f64,
        time_left: f64,
    ) -> Flow<Accepted> {
        let violations = &mut self.work.violations;
        row_violations(
            &self.state.g,
            &self.bounds.g_lower,
            &self.bounds.g_upper,
            violations,
        );
        let history = &mut self.info.history;
        history.push_front((self.state.f, violations.clone()));
        history.truncate(NONMONOTONE_MEMORY);
        let weights = &self.penalty.weights;
        let reference = history
            .iter()
            .map(|(f, v)| merit(*f, v, weights))
            .fold(f64::NEG_INFINITY, f64::max);
        let search = line_search(
            &mut self.problem,
            &mut self.qps,
            &self.bounds.qp(),
            &self.state,
            step,
            &self.hessian.qp(),
            weights,
            violations,
            reference,
            self.settings,
            time_left,
            &mut self.log,
        );
        match search {
            Ok(Some(accepted)) => Continue(accepted),
            Ok(None) => Break(self.recover(Trouble::LineSearchFailed { theta }).into()),
            Err(e) => Break(Pass::Stop(SqpStatus::EvaluationError(e))),
        }
    }

    /// The move to the accepted point: damped multipliers, new derivatives, the Hessian
    /// update, the divergence test and the log's record of the iteration.
    pub(super) fn accept(&mut self, step: Step, mut accepted: Accepted) -> Flow {
        self.info.just_reset = false;
        // The NLP may re-choose its discretisation here (frozen integrator steps that no
        // longer fit): the functions at the new point are then those of the new one.
        let refreshed = self.problem.refresh(&accepted.x).and_then(|changed| {
            if changed {
                self.log
                    .detail("the NLP re-chose its discretisation here (integrator steps)");
                accepted.f = self.problem.eval_functions(&accepted.x, &mut accepted.g)?;
            }
            Ok(())
        });
        if let Err(e) = refreshed {
            return Break(Pass::Stop(SqpStatus::EvaluationError(e)));
        }
        if accepted.second_order {
            self.info.soc_accepted += 1;
        }
        let state = &self.state;
        let (n, m) = (state.x.len(), state.g.len());
        let alpha = accepted.alpha;
        let s: Vec<f64> = (0..n).map(|j| accepted.x[j] - state.x[j]).collect();
        let mut new_lambda = state.lambda.clone();
        for i in 0..m {
            new_lambda[i] += alpha * (step.lambda[i] - state.lambda[i]);
        }
        let mut new_nu = state.nu.clone();
        for j in 0..n {
            new_nu[j] += alpha * (step.nu[j] - state.nu[j]);
        }
        let mut new_grad = vec![0.0; n];
        let mut new_jac = vec![0.0; state.jac.len()];
        let summary =
            match self.update_hessian(&accepted, &s, &new_lambda, &mut new_grad, &mut new_jac) {
                Ok(summary) => summary,
                Err(e) => {
                    self.state.x = accepted.x;
                    self.state.f = accepted.f;
                    self.state.g = accepted.g;
                    return Break(Pass::Stop(SqpStatus::EvaluationError(e)));
                }
            };
        // The exact Hessian is evaluated at the last QP's multipliers in full: the damped
        // `lambda` moves only by the step length, and on a short step it would keep the
        // curvature of the starting multipliers (zero at a cold start: no curvature at all in
        // rows such as an integral's tie row, where a Lagrange cost's second derivatives are).
        self.hessian.lambda.copy_from_slice(&step.lambda);
        self.state = State {
            x: accepted.x,
            f: accepted.f,
            g: accepted.g,
            grad: new_grad,
            jac: new_jac,
            lambda: new_lambda,
            nu: new_nu,
        };
        self.info.iteration += 1;
        if diverging(&self.state, &self.bounds.kkt(), self.settings) {
            return Break(Pass::Stop(SqpStatus::Unbounded {
                iteration: self.info.iteration,
            }));
        }
        self.info.last = LastIteration {
            qp_status: status_name(step.status, step.elastic, step.predicted)
                + if accepted.second_order { "+soc" } else { "" },
            qp_iterations: step.qp_iterations,
            step_length: alpha,
            hessian: summary,
            clipped: self.hessian.clipped,
            merit: accepted.merit,
        };
        Continue(())
    }

    /// The derivatives at the accepted point (into `grad`, `jac`) and the quasi-Newton
    /// update with the step `s` and the change of the Lagrangian gradient at the new
    /// multipliers `lambda`.
    fn update_hessian(
        &mut self,
        accepted: &Accepted,
        s: &[f64],
        lambda: &[f64],
        grad: &mut [f64],
        jac: &mut [f64],
    ) -> Result<crate::sqp::hessian::UpdateSummary, crate::nlp::EvalError> {
        let state = &self.state;
        let n = state.x.len();
        let pattern = &self.bounds.pattern;
        // Lagrangian gradient at the old point with the new multipliers.
        let mut grad_lagrangian_old = vec![0.0; n];
        lagrangian_gradient(
            &state.grad,
            pattern,
            &state.jac,
            lambda,
            None,
            &mut grad_lagrangian_old,
        );
        self.problem.eval_derivatives(&accepted.x, grad, jac)?;
        let mut y = vec![0.0; n];
        lagrangian_gradient(grad, pattern, jac, lambda, None, &mut y);
        for j in 0..n {
            y[j] -= grad_lagrangian_old[j];
        }
        Ok(self.hessian.approx.update(s, &y))
    }
}

/// Elastic steps in a row after which a violation that has not halved raises the elastic
/// weight (`elastic_streak`).
const ELASTIC_STREAK: usize = 5;

/// How near its bound a row the last QP held must be (relative to the bound's size, scaled)
/// for the augmentation to hold it: a variable or row the line search left short of it is
/// not pulled there with the weight rho (up to 1e6 times the Hessian's scale), which took
/// Delta III and ascent2d to QP failures.
const HELD_DISTANCE: f64 = 1e-8;
