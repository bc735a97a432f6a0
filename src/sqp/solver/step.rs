//! The QP stage of one iteration: the normal QP, the elastic QP when the linearisation is
//! inconsistent (its weight raised while it leaves most of the violation), and the
//! local-infeasibility test by the pure feasibility QP. Gives a `Step` or says why there is
//! none (`StepOutcome`); what follows a failure is `recover.rs`'s decision, not this file's.

use super::inf_norm;
use super::qps::{feasibility_qp, infeasible, usable, usable_inexact, QpHessian, Qps};
use super::state::State;
use crate::sqp::log::IterationLog;
use crate::sqp::qp::{QpBounds, QpData, QpSolution};
use crate::sqp::settings::SqpSettings;
use clarabel::solver::SolverStatus;

/// The step the QP stage chose for this iteration.
pub(super) struct Step {
    pub d: Vec<f64>,
    pub lambda: Vec<f64>,
    pub nu: Vec<f64>,
    /// Linearised violation the step leaves in each row (elastic slacks; empty for a step of
    /// the normal QP).
    pub linear_violations: Vec<f64>,
    pub elastic: bool,
    pub status: SolverStatus,
    pub qp_iterations: u32,
    /// Solved on the last QP's active set (`qp/predict.rs`).
    pub predicted: bool,
    /// The normal QP's active NonnegativeCone rows (`QpSolution::active`; empty for an
    /// elastic step).
    pub active: Vec<bool>,
}

/// What the QP stage gives.
pub(super) enum StepOutcome {
    Step(Step),
    /// The linearisation is inconsistent and no step reduces the violation.
    Infeasible,
    /// The wall-time limit ran out inside a QP.
    TimeLimit,
    /// Clarabel failed on the normal QP and its elastic retry, with this status.
    QpFailed(SolverStatus),
}

/// Stage 3: the QP decisions. Normal QP first; Clarabel's statuses map to:
/// Solved / AlmostSolved -> step; PrimalInfeasible (or almost) -> elastic QP (with the
/// local-infeasibility test); MaxTime -> TimeLimit; other failures -> the inexact step if its
/// residuals are small, else the elastic QP, else QpFailed(status).
#[allow(clippy::too_many_arguments)]
pub(super) fn compute_step(
    qps: &mut Qps,
    bounds: &QpBounds<'_>,
    state: &State,
    hessian: &QpHessian<'_>,
    elastic_weight: &mut f64,
    settings: &SqpSettings,
    theta: f64,
    time_left: f64,
    log: &mut IterationLog<'_>,
) -> StepOutcome {
    let data = hessian.normal_data(state);
    let sol = qps.solve(false, &data, bounds, time_left);
    let normal_status = sol.status;
    if usable(sol.status) || (!infeasible(sol.status) && usable_inexact(&sol)) {
        if !usable(sol.status) {
            log.detail(&format!(
                "QP {:?}: inexact step used (residuals {:.1e}, {:.1e})",
                sol.status, sol.primal_residual, sol.dual_residual
            ));
        }
        return StepOutcome::Step(Step {
            d: sol.step,
            lambda: sol.lambda,
            nu: sol.nu,
            linear_violations: Vec::new(),
            elastic: false,
            status: sol.status,
            qp_iterations: sol.iterations,
            predicted: sol.predicted,
            active: sol.active,
        });
    }
    if sol.status == SolverStatus::MaxTime {
        return StepOutcome::TimeLimit;
    }
    log.detail(&format!(
        "QP {:?}: elastic mode (weight {:.1e})",
        sol.status, elastic_weight
    ));

    // Elastic QP; the weight grows tenfold while the QP leaves most of the violation in
    // place (it prefers the objective to feasibility), up to max_elastic_penalty.
    let mut iterations = sol.iterations;
    let mut best: Option<QpSolution> = None;
    loop {
        let data = QpData {
            slack_weight: *elastic_weight,
            hessian_upper: hessian.elastic,
            augmentation: 0.0,
            held: &[],
            ..data
        };
        let sol = qps.solve(true, &data, bounds, time_left);
        iterations += sol.iterations;
        if !(usable(sol.status) || usable_inexact(&sol)) {
            if sol.status == SolverStatus::MaxTime {
                return StepOutcome::TimeLimit;
            }
            if best.is_none() {
                return StepOutcome::QpFailed(if infeasible(normal_status) {
                    sol.status
                } else {
                    normal_status
                });
            }
            break;
        }
        let reduction = theta - sol.slack_sum;
        best = Some(sol);
        if reduction >= 0.1 * theta || *elastic_weight >= settings.max_elastic_penalty {
            break;
        }
        *elastic_weight = (*elastic_weight * 10.0).min(settings.max_elastic_penalty);
        log.detail(&format!("elastic weight raised to {:.1e}", elastic_weight));
    }
    let Some(sol) = best else {
        return StepOutcome::QpFailed(normal_status);
    };

    // Local infeasibility: a pure feasibility QP (identity Hessian, unit slack weight, no
    // objective) finds no step, i.e. x is a stationary point of the l1 violation.
    if theta > settings.feasibility_tolerance && sol.slack_sum > settings.feasibility_tolerance {
        let feas = feasibility_qp(qps, bounds, state, time_left);
        if (usable(feas.status) || usable_inexact(&feas))
            && inf_norm(&feas.step) <= settings.tolerance
        {
            log.detail(&format!(
                "feasibility QP: no step reduces the violation {:.3e} (step {:.1e})",
                theta,
                inf_norm(&feas.step)
            ));
            return StepOutcome::Infeasible;
        }
    }
    StepOutcome::Step(Step {
        d: sol.step,
        lambda: sol.lambda,
        nu: sol.nu,
        linear_violations: sol.row_slacks,
        elastic: true,
        status: sol.status,
        qp_iterations: iterations,
        predicted: false,
        active: Vec::new(),
    })
}
