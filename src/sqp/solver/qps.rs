//! The solver's QP state: the normal and elastic layouts of one solve, Clarabel's counters and
//! time, the active-set prediction (`qp/predict.rs`) and when it is tried, this iteration's QP
//! tolerance, the P values the QPs take (`QpHessian`), the pure feasibility QP, and the names
//! of Clarabel's statuses in the log.
//!
//! It decides nothing about steps: `step.rs` chooses between the normal and the elastic QP,
//! `recover.rs` what a failed QP leads to.

use super::state::State;
use crate::sqp::least_norm::{Activity, LeastNorm, Projection};
use crate::sqp::qp::{KeptSolver, QpBounds, QpData, QpLayout, QpOptions, QpSolution};
use crate::sqp::settings::SqpSettings;
use crate::sqp::termination::KktMeasures;
use clarabel::solver::SolverStatus;
use std::time::Instant;

/// The QP layouts and Clarabel bookkeeping of one solve.
pub(super) struct Qps {
    pub normal: QpLayout,
    pub elastic: QpLayout,
    pub max_iterations: u32,
    /// This iteration's tolerance of the normal QP and its second-order correction.
    pub tolerance: f64,
    /// The elastic and feasibility QPs, which decide local infeasibility, always use the
    /// tightest tolerance (`qp_tolerance`).
    pub tight_tolerance: f64,
    pub solves: usize,
    pub iterations: usize,
    pub seconds: f64,
    pub prediction: Prediction,
    pub least_norm: LeastNormState,
}

/// The least-norm multipliers of the normal QP's active rows (`least_norm.rs`) and the
/// activity buffers they are computed with.
pub(super) struct LeastNormState {
    /// `None` when `sqp.least_norm_multipliers` is off or the Jacobian is too dense for it.
    pub projection: Option<LeastNorm>,
    pub constraints: Vec<Activity>,
    pub variables: Vec<Activity>,
    /// QPs whose multipliers were replaced.
    pub replaced: usize,
}

impl Qps {
    /// Replaces a normal QP answer's multipliers by the least-norm ones of its active set
    /// `active` (`QpSolution::active`) where those are smaller (`LeastNorm::project`).
    pub fn least_norm_multipliers(
        &mut self,
        jac: &[f64],
        active: &[bool],
        lambda: &mut [f64],
        nu: &mut [f64],
    ) -> Projection {
        let ln = &mut self.least_norm;
        let Some(projection) = &mut ln.projection else {
            return Projection::Kept;
        };
        if active.len() != self.normal.n_rows - self.normal.n_zero_rows {
            return Projection::Kept;
        }
        self.normal
            .activities(active, &mut ln.constraints, &mut ln.variables);
        let result = projection.project(jac, &ln.constraints, &ln.variables, lambda, nu);
        if matches!(result, Projection::Replaced { .. }) {
            ln.replaced += 1;
        }
        result
    }
}

/// When a normal QP is first tried on the last one's active set (`qp/predict.rs`).
pub(super) struct Prediction {
    pub enabled: bool,
    /// The active set of the last normal QP answer; empty before the first.
    pub active: Vec<bool>,
    pub kept: KeptSolver,
    /// Normal QPs still to be solved in full before the next try.
    pub skip: u32,
    /// Failed tries in a row: after k of them the next 2^k normal QPs (at most
    /// `MAX_PREDICTION_SKIP`) skip the prediction, so a solve whose active set keeps
    /// changing (Goddard's singular arc) pays for few failed tries.
    pub failures: u32,
    pub hits: usize,
}

/// Longest run of normal QPs solved in full after failed predictions.
const MAX_PREDICTION_SKIP: u32 = 8;

impl Qps {
    /// Solves the normal (`elastic` false) or the elastic QP, first on the predicted active
    /// set when the prediction is due, and counts the solve.
    pub fn solve(
        &mut self,
        elastic: bool,
        data: &QpData<'_>,
        bounds: &QpBounds<'_>,
        time_left: f64,
    ) -> QpSolution {
        let start = Instant::now();
        let options = QpOptions {
            max_iterations: self.max_iterations,
            tolerance: if elastic {
                self.tight_tolerance
            } else {
                self.tolerance
            },
            time_limit: time_left,
        };
        let prediction = &mut self.prediction;
        if !elastic && prediction.enabled && !prediction.active.is_empty() {
            if prediction.skip > 0 {
                prediction.skip -= 1;
            } else {
                let predicted = self.normal.solve_predicted(
                    data,
                    bounds,
                    &options,
                    &prediction.active,
                    &mut prediction.kept,
                );
                if let Some(sol) = predicted {
                    let prediction = &mut self.prediction;
                    prediction.hits += 1;
                    prediction.failures = 0;
                    prediction.active.clone_from(&sol.active);
                    self.solves += 1;
                    self.iterations += sol.iterations as usize;
                    self.seconds += start.elapsed().as_secs_f64();
                    return sol;
                }
                prediction.failures += 1;
                prediction.skip = (1 << prediction.failures.min(4)).min(MAX_PREDICTION_SKIP);
            }
        }
        let layout = if elastic { &self.elastic } else { &self.normal };
        let sol = layout.solve(data, bounds, &options);
        if !elastic && usable(sol.status) {
            self.prediction.active.clone_from(&sol.active);
        }
        self.solves += 1;
        self.iterations += sol.iterations as usize;
        self.seconds += start.elapsed().as_secs_f64();
        sol
    }
}

/// The QP tolerance of one iteration (inexact QP solves, docs/solver.md): a fixed fraction
/// of the largest scaled KKT measure at the current point, within [`qp_tolerance`,
/// `qp_loose_tolerance`]. Far from the solution a loose QP gives a step as good for the SQP
/// as an exact one, at fewer interior-point iterations; near it the tolerance tightens with
/// the KKT measures, so the final steps and multipliers are as accurate as before. At the
/// acceptable level the tightest tolerance is used (a solve that stalls there, as HS116
/// does, must end at the point a tight QP gives).
pub(super) fn qp_tolerance(settings: &SqpSettings, measures: &KktMeasures) -> f64 {
    let largest = measures
        .primal
        .max(measures.stationarity)
        .max(measures.complementarity);
    let loose = settings.qp_loose_tolerance.max(settings.qp_tolerance);
    if largest.is_finite() {
        (settings.qp_tolerance_factor * largest).clamp(settings.qp_tolerance, loose)
    } else {
        settings.qp_tolerance
    }
}

pub(super) fn usable(status: SolverStatus) -> bool {
    matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
}

pub(super) fn infeasible(status: SolverStatus) -> bool {
    matches!(
        status,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
    )
}

/// An inexact answer (iteration limit, insufficient progress, numerical error) is still a
/// step when Clarabel's residuals are small.
pub(super) fn usable_inexact(sol: &QpSolution) -> bool {
    !sol.step.is_empty() && sol.primal_residual <= 1e-6 && sol.dual_residual <= 1e-6
}

/// The QP column of the log; `predicted`: solved on the last QP's active set.
pub(super) fn status_name(status: SolverStatus, elastic: bool, predicted: bool) -> String {
    let base = match status {
        SolverStatus::Solved if predicted => "predicted",
        SolverStatus::Solved => "solved",
        SolverStatus::AlmostSolved => "almost",
        SolverStatus::PrimalInfeasible => "infeasible",
        SolverStatus::AlmostPrimalInfeasible => "almost_inf",
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => "unbounded",
        SolverStatus::MaxIterations => "max_iter",
        SolverStatus::MaxTime => "max_time",
        SolverStatus::NumericalError => "num_error",
        SolverStatus::InsufficientProgress => "no_progress",
        SolverStatus::Unsolved | SolverStatus::CallbackTerminated => "unsolved",
    };
    if elastic {
        format!("E:{base}")
    } else {
        base.to_string()
    }
}

/// P's values of this iteration: the normal QP's (augmented or the clipped blocks, in the
/// normal layout's order) and the elastic QP's (the clipped blocks).
pub(super) struct QpHessian<'a> {
    pub normal: &'a [f64],
    pub elastic: &'a [f64],
    /// rho of the normal QP's augmentation (0 when it is not augmented).
    pub rho: f64,
    /// The rows the augmentation holds (`QpData::held`).
    pub held: &'a [(usize, f64)],
}

impl<'a> QpHessian<'a> {
    /// `augmented_upper` serves the normal QP when the layout is augmented, the clipped
    /// blocks `clipped_upper` otherwise; the elastic QP always takes the clipped blocks.
    pub fn new(
        augmented: bool,
        augmented_upper: &'a [f64],
        clipped_upper: &'a [f64],
        rho: f64,
        held: &'a [(usize, f64)],
    ) -> QpHessian<'a> {
        QpHessian {
            normal: if augmented {
                augmented_upper
            } else {
                clipped_upper
            },
            elastic: clipped_upper,
            rho,
            held,
        }
    }

    /// The normal QP's data at `state`: the step from its point, with its constraints,
    /// Jacobian and gradient.
    pub fn normal_data<'s>(&self, state: &'s State) -> QpData<'s>
    where
        'a: 's,
    {
        QpData {
            x: &state.x,
            constraint_constant: &state.g,
            jac_values: &state.jac,
            gradient: &state.grad,
            hessian_upper: self.normal,
            slack_weight: 0.0,
            augmentation: self.rho,
            held: self.held,
        }
    }
}

/// Upper-triangle values of the identity in the layout's P order (the diagonal is the
/// last entry of every column).
fn identity_upper(qps: &Qps) -> Vec<f64> {
    let mut values = Vec::new();
    for count in qps.elastic.p_column_counts() {
        for r in 0..count {
            values.push(if r + 1 == count { 1.0 } else { 0.0 });
        }
    }
    values
}

/// The pure feasibility QP at `state`: identity Hessian, unit slack weight, no objective (its
/// step minimises the linearised l1 violation plus a proximal term).
pub(super) fn feasibility_qp(
    qps: &mut Qps,
    bounds: &QpBounds<'_>,
    state: &State,
    time_left: f64,
) -> QpSolution {
    let identity = identity_upper(qps);
    let zero = vec![0.0; state.x.len()];
    let data = QpData {
        x: &state.x,
        constraint_constant: &state.g,
        jac_values: &state.jac,
        gradient: &zero,
        hessian_upper: &identity,
        slack_weight: 1.0,
        augmentation: 0.0,
        held: &[],
    };
    qps.solve(true, &data, bounds, time_left)
}
