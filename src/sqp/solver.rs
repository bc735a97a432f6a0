//! The SQP solver object: `Solver` holds the settings, the scaled problem, the iterate
//! (`State`), the work buffers, the counters and history (`Info`), the clock, the Hessian
//! (`Curvature`) and the QP state (`Qps`); `solve_from` builds it (`setup.rs`) and runs its
//! loop. One pass of the loop is a fixed sequence of named steps (`steps.rs`): the KKT test
//! (scaled and unscaled, then the second-order check of `second_order`), the limits, the QP's
//! Hessian, the QP (normal, or elastic when the linearisation is inconsistent, `step.rs`), the
//! test with the QP's multipliers, the penalty update, the l1-merit line search with a
//! second-order correction (`line_search.rs`), and the move with the block Hessian update and
//! the test for diverging iterates (`Unbounded`). Every way out of trouble (a Hessian reset and
//! retry, the feasibility restoration of `restoration`, the escape from a saddle, the
//! fallbacks of a failed QP or line search) is one method, `Solver::recover` (`recover.rs`).
//! The converged point's final correction and the result are `finish.rs`'s.
//!
//! Every failure ends in an `SqpStatus`; nothing here panics or prints (the log is a
//! writer passed in).

// Loops index several parallel arrays (rows, bounds, scale factors) at once.
#![allow(clippy::needless_range_loop)]
// `vec![0..n]` is one Hessian block covering all variables, as intended.
#![allow(clippy::single_range_in_vec_init)]

mod finish;
mod line_search;
mod qps;
mod recover;
mod restoration;
mod second_order;
mod setup;
mod state;
mod step;
mod steps;

use super::augment::Augmentation;
use super::hessian::HessianApprox;
use super::log::IterationLog;
use super::qp::QpBounds;
use super::result::SqpResult;
use super::scaling::ScaledNlp;
use super::settings::SqpSettings;
use super::status::SqpStatus;
use super::termination::{KktBounds, KktTolerances, KktWork, UnscaledView};
use crate::nlp::{CscPattern, Nlp};
use qps::{QpHessian, Qps};
use state::{LastIteration, State};
use std::collections::VecDeque;
use std::io::Write;
use std::ops::ControlFlow;
use std::time::Instant;

/// A starting point with optional multipliers (unscaled, sign convention of `result.rs`),
/// e.g. the solution of a previous solve step.
#[derive(Clone, Debug, Default)]
pub struct StartPoint {
    pub x: Vec<f64>,
    pub constraint_multipliers: Option<Vec<f64>>,
    pub bound_multipliers: Option<Vec<f64>>,
}

/// Solves the NLP from its own initial point.
pub fn solve(nlp: &mut dyn Nlp, settings: &SqpSettings, log: &mut dyn Write) -> SqpResult {
    solve_from(nlp, settings, None, log)
}

/// Solves the NLP from `start` (or the NLP's initial point), logging to `log`.
pub fn solve_from(
    nlp: &mut dyn Nlp,
    settings: &SqpSettings,
    start: Option<&StartPoint>,
    log: &mut dyn Write,
) -> SqpResult {
    match Solver::new(nlp, settings, start, log) {
        Ok(solver) => solver.solve(),
        Err(early) => *early,
    }
}

/// The SQP of one solve (module doc). Built by `Solver::new` (`setup.rs`), consumed by
/// `Solver::solve`.
struct Solver<'a> {
    settings: &'a SqpSettings,
    /// The NLP seen through the scaling; it counts the evaluations.
    problem: ScaledNlp<'a>,
    bounds: Bounds,
    tolerances: KktTolerances,
    /// The current iterate.
    state: State,
    work: Work,
    info: Info,
    penalty: Penalty,
    timers: Timers,
    hessian: Curvature,
    qps: Qps,
    /// The exact Hessian's pattern for the second-order check (second_order.rs), on problems
    /// small enough for it.
    second_order_pattern: Option<CscPattern>,
    log: IterationLog<'a>,
}

/// The bounds of the scaled problem as the QPs and the KKT tests take them, the unscaled
/// ones for the result, and the scale factors of the unscaled KKT measures. Copies of the
/// scaled problem's, so that they can be lent while the problem is evaluated.
struct Bounds {
    pattern: CscPattern,
    x_lower: Vec<f64>,
    x_upper: Vec<f64>,
    g_lower: Vec<f64>,
    g_upper: Vec<f64>,
    unscaled_x_lower: Vec<f64>,
    unscaled_x_upper: Vec<f64>,
    unscaled_g_lower: Vec<f64>,
    unscaled_g_upper: Vec<f64>,
    obj_scale: f64,
    var_scale: Vec<f64>,
    con_scale: Vec<f64>,
    row_from_nominal: Vec<bool>,
}

impl Bounds {
    /// The scaled bounds for the QPs.
    fn qp(&self) -> QpBounds<'_> {
        QpBounds {
            x_lower: &self.x_lower,
            x_upper: &self.x_upper,
            g_lower: &self.g_lower,
            g_upper: &self.g_upper,
        }
    }

    /// The scaled bounds and the Jacobian pattern for the KKT measures.
    fn kkt(&self) -> KktBounds<'_> {
        KktBounds {
            pattern: &self.pattern,
            x_lower: &self.x_lower,
            x_upper: &self.x_upper,
            g_lower: &self.g_lower,
            g_upper: &self.g_upper,
        }
    }

    /// The scale factors for the unscaled KKT measures.
    fn view(&self) -> UnscaledView<'_> {
        UnscaledView {
            obj_scale: self.obj_scale,
            var_scale: &self.var_scale,
            con_scale: &self.con_scale,
            row_from_nominal: &self.row_from_nominal,
        }
    }
}

/// Buffers reused by every iteration.
struct Work {
    /// The KKT measures' buffers.
    kkt: KktWork,
    /// One per variable: the Lagrangian gradient of the log's and the result's
    /// infeasibilities.
    unscaled: Vec<f64>,
    /// The violation of each row at the current point (the line search's start).
    violations: Vec<f64>,
}

/// Counters, flags and history of the solve.
struct Info {
    iteration: usize,
    elastic_iterations: usize,
    /// Elastic steps in a row, and the violation before the first of them (`solve_qp`).
    elastic_streak: usize,
    streak_violation: f64,
    /// Accepted points of the second-order correction.
    soc_accepted: usize,
    restorations: usize,
    /// Unbounded QPs at a feasible point (the second ends the solve).
    unbounded_qps: usize,
    /// Steps out of a saddle (second_order.rs).
    escapes: usize,
    /// Iterations in a row at the acceptable level with a stalled objective.
    acceptable_count: usize,
    /// Whether a stall at the acceptable level has had its fresh start (steps.rs).
    fresh_start_done: bool,
    /// The acceptable iterate the fresh start began at, the result if what follows fails.
    before_fresh_start: Option<State>,
    previous_f: Option<f64>,
    /// The scaled objective at the start, for the runaway test.
    f_start: f64,
    /// The Hessian was reset (or the point restored) and no step accepted since: the next
    /// failure is not retried with another reset.
    just_reset: bool,
    /// This pass's point passes the acceptable level (the fallback of a failure).
    acceptable_now: bool,
    /// A status the point has earned to first order; the next pass makes the second-order
    /// check (second_order.rs) before it is given.
    candidate: Option<SqpStatus>,
    /// What the next log row shows of the last iteration.
    last: LastIteration,
    /// (objective, violation of each row) of the last accepted points, for the nonmonotone
    /// reference merit of the line search (a remedy for the Maratos effect next to the
    /// second-order correction).
    history: VecDeque<(f64, Vec<f64>)>,
}

/// The merit's penalty weights, one per row (merit.rs), and the elastic QP's slack weight.
struct Penalty {
    weights: Vec<f64>,
    /// The largest weight, for the log and the result.
    largest: f64,
    elastic: f64,
}

/// The solve's clock (the QPs and the evaluations keep their own times).
struct Timers {
    started: Instant,
}

impl Timers {
    fn elapsed(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

/// The Hessian of the QPs: the block approximation (or the exact Hessian's blocks), the exact
/// Hessian's pattern, values and multipliers, the augmentation of the normal QP and this
/// iteration's P values.
struct Curvature {
    approx: HessianApprox,
    /// The exact Hessian's pattern (`sqp.hessian = "exact"` only).
    pattern: Option<CscPattern>,
    values: Vec<f64>,
    /// The multipliers the exact Hessian is evaluated at (the last QP's).
    lambda: Vec<f64>,
    /// The exact Hessian goes to the normal QP augmented (augment.rs) where the layout allows
    /// it; the elastic and feasibility QPs keep the clipped blocks.
    augmentation: Option<Augmentation>,
    /// The clipped blocks (elastic layout's P order).
    upper: Vec<f64>,
    raw_upper: Vec<f64>,
    /// The normal QP's P when augmented.
    normal_upper: Vec<f64>,
    rho: f64,
    /// The rows the augmentation holds (`Augmentation::choose`): NonnegativeCone row and
    /// right-hand side.
    held: Vec<(usize, f64)>,
    /// Blocks clipped for this iteration's QP.
    clipped: usize,
}

impl Curvature {
    /// This iteration's P values for the QPs.
    fn qp(&self) -> QpHessian<'_> {
        QpHessian::new(
            self.augmentation.is_some(),
            &self.normal_upper,
            &self.upper,
            self.rho,
            &self.held,
        )
    }
}

/// How a pass of the main loop ends before its last step.
enum Pass {
    /// The next pass starts (a candidate to check, a retry, a restored or escaped point).
    Again,
    /// The solve ends with this status.
    Stop(SqpStatus),
}

/// The steps' answer: go on (with a value) or end the pass.
type Flow<T = ()> = ControlFlow<Pass, T>;

impl Solver<'_> {
    /// Runs the main loop, then the final correction, and gives the result.
    fn solve(mut self) -> SqpResult {
        let status = loop {
            match self.iterate() {
                ControlFlow::Continue(()) | ControlFlow::Break(Pass::Again) => {}
                ControlFlow::Break(Pass::Stop(status)) => break status,
            }
        };
        let status = self.after_fresh_start(status);
        self.finish(status)
    }

    /// A solve that failed after its fresh start (steps.rs) ends where the fresh start began,
    /// at the acceptable point with its multipliers: the first-order verdict stands.
    fn after_fresh_start(&mut self, status: SqpStatus) -> SqpStatus {
        let failed = !status.is_success() && status != SqpStatus::Interrupted;
        match self.info.before_fresh_start.take() {
            Some(state) if failed => {
                self.log.note(&format!(
                    "after the fresh start: {status}; the solve ends at the acceptable point \
                     where it began"
                ));
                self.state = state;
                SqpStatus::Acceptable
            }
            _ => status,
        }
    }

    /// One pass: the steps of one iteration at the current point (`steps.rs`).
    fn iterate(&mut self) -> Flow {
        if let Some(status) = self.info.candidate.take() {
            self.confirm(status)?;
        }
        let measures = self.measure();
        self.log_row(&measures);
        self.check_termination(&measures)?;
        let time_left = self.check_limits()?;
        self.build_qp(&measures)?;
        let theta = self.violation();
        let step = self.solve_qp(theta, time_left)?;
        self.check_qp_multipliers(&step)?;
        self.update_penalty(&step);
        self.check_step_size(&step)?;
        let accepted = self.line_search(&step, theta, time_left)?;
        self.accept(step, accepted)
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}
