//! Every way the SQP gets out of trouble, in one method: `Solver::recover` is told why it is
//! called (`Trouble`: a failed QP, a zero step, a failed line search, an infeasible
//! linearisation, a saddle to step out of) and says what it did (`Recovered`: the Hessian
//! reset for a retry at the same point, the acceptable point made the candidate, a
//! feasibility restoration, an escape, or the status that ends the solve). Also the tests for
//! diverging and runaway iterates (`Unbounded`).
//!
//! The order of the fallbacks for each trouble is the algorithm (docs/solver.md); this file
//! computes no step of its own (restoration.rs and second_order.rs do).

use super::restoration::{self, Restored};
use super::state::State;
use super::{inf_norm, Pass, Solver};
use crate::sqp::hessian::UpdateSummary;
use crate::sqp::settings::SqpSettings;
use crate::sqp::status::SqpStatus;
use crate::sqp::termination::{violation, KktBounds};
use clarabel::solver::SolverStatus;

/// Restoration phases in one solve: a problem that keeps leaving the feasible set after
/// each is declared infeasible at the next stationary point of its violation.
const MAX_RESTORATIONS: usize = 5;

/// Beyond this a scaled objective (below minus it) or a scaled variable is diverging: IPOPT's
/// `diverging_iterates_tol`.
const DIVERGING: f64 = 1e20;
/// A failed solve whose scaled objective fell by this many times its starting size has run
/// away rather than failed.
const RUNAWAY: f64 = 1e10;

/// Why `recover` is called.
pub(super) enum Trouble {
    /// Clarabel failed on the normal QP and its elastic retry, with this status.
    QpFailed(SolverStatus),
    /// The QP sees no move but the KKT test failed.
    ZeroStep,
    /// The line search found no acceptable point; `theta` is the l1 violation at the
    /// current point.
    LineSearchFailed { theta: f64 },
    /// The linearisation is inconsistent and no step reduces the violation: the point is
    /// stationary for the violation to first order.
    Infeasible,
    /// The second-order check found negative curvature and a step along it to `next`.
    Saddle { next: State, eigenvalue: f64 },
}

/// What `recover` did.
pub(super) enum Recovered {
    /// The Hessian was reset: the iteration is repeated at the same point.
    HessianReset,
    /// The point passes the acceptable level: it is the next pass's candidate.
    Acceptable,
    /// The feasibility restoration found a feasible point; the SQP resumes there (Hessian
    /// reset, multipliers zero).
    Restored,
    /// The point moved out of a saddle; the SQP iterates on from there.
    Escaped,
    /// The solve ends with this status.
    Stop(SqpStatus),
}

impl From<Recovered> for Pass {
    fn from(r: Recovered) -> Pass {
        match r {
            Recovered::Stop(status) => Pass::Stop(status),
            Recovered::HessianReset
            | Recovered::Acceptable
            | Recovered::Restored
            | Recovered::Escaped => Pass::Again,
        }
    }
}

impl Solver<'_> {
    /// Handles `trouble` (module doc); the fallbacks of each trouble are tried in order.
    pub(super) fn recover(&mut self, trouble: Trouble) -> Recovered {
        let iteration = self.info.iteration;
        match trouble {
            Trouble::QpFailed(status) => {
                // An unbounded QP at a feasible point counts the second time (a spurious
                // DualInfeasible from Clarabel first gets the retry with a reset Hessian).
                let unbounded_qp =
                    status == SolverStatus::DualInfeasible && self.running_away(false);
                self.info.unbounded_qps += usize::from(unbounded_qp);
                if self.running_away(true) || self.info.unbounded_qps >= 2 {
                    return Recovered::Stop(SqpStatus::Unbounded { iteration });
                }
                if !self.info.just_reset {
                    let r = self.reset_hessian();
                    self.log
                        .detail(&format!("QP failed: {r} Hessian blocks reset, QP repeated"));
                    return Recovered::HessianReset;
                }
                if self.info.acceptable_now {
                    return self.acceptable();
                }
                Recovered::Stop(SqpStatus::QpFailure { status, iteration })
            }
            Trouble::ZeroStep => {
                if self.info.acceptable_now {
                    return self.acceptable();
                }
                if !self.info.just_reset {
                    self.reset_hessian();
                    return Recovered::HessianReset;
                }
                Recovered::Stop(SqpStatus::LineSearchFailure { iteration })
            }
            Trouble::LineSearchFailed { theta } => {
                if !self.info.just_reset {
                    let r = self.reset_hessian();
                    self.log
                        .detail(&format!("line search failed: {r} Hessian blocks reset"));
                    return Recovered::HessianReset;
                }
                if self.info.acceptable_now {
                    return self.acceptable();
                }
                if self.running_away(true) {
                    return Recovered::Stop(SqpStatus::Unbounded { iteration });
                }
                // A failed line search at an infeasible point, stationary for the violation
                // or not, gets the restoration (as IPOPT's): the merit may simply weigh the
                // objective against a violation it cannot trade.
                if theta > self.settings.feasibility_tolerance
                    && self.info.restorations < MAX_RESTORATIONS
                {
                    return self.restore();
                }
                Recovered::Stop(SqpStatus::LineSearchFailure { iteration })
            }
            Trouble::Infeasible => self.restore(),
            Trouble::Saddle { next, eigenvalue } => {
                self.log.note(&format!(
                    "second-order check: curvature {eigenvalue:.2e} on the null space of \
                     the active constraints (not a minimum); a step along it"
                ));
                self.state = next;
                self.info.history.clear();
                self.info.acceptable_count = 0;
                self.info.escapes += 1;
                self.info.iteration += 1;
                Recovered::Escaped
            }
        }
    }

    /// Resets every Hessian block for a retry at the same point; gives the blocks reset.
    fn reset_hessian(&mut self) -> usize {
        let r = self.hessian.approx.reset_all();
        self.info.just_reset = true;
        self.info.last.hessian = UpdateSummary {
            resets: r,
            ..UpdateSummary::default()
        };
        r
    }

    /// The acceptable point becomes the candidate of the next pass.
    fn acceptable(&mut self) -> Recovered {
        self.info.candidate = Some(SqpStatus::Acceptable);
        Recovered::Acceptable
    }

    /// Runs a feasibility restoration from the current point (restoration.rs): from the
    /// feasible point it finds the SQP resumes (Hessian reset, multipliers zero); any other
    /// outcome ends the solve at the point it gives. After `MAX_RESTORATIONS` the
    /// first-order verdict stands.
    fn restore(&mut self) -> Recovered {
        let time_left = self.settings.time_limit - self.timers.elapsed();
        if self.info.restorations >= MAX_RESTORATIONS {
            return Recovered::Stop(SqpStatus::LocallyInfeasible);
        }
        self.info.restorations += 1;
        self.log
            .detail("locally infeasible to first order: feasibility restoration");
        let budget = self
            .settings
            .max_iterations
            .saturating_sub(self.info.iteration);
        let r = restoration::restore(
            &mut self.problem,
            &mut self.qps,
            &self.bounds.qp(),
            self.state.clone(),
            (self.settings, budget),
            time_left,
            &mut self.log,
        );
        self.info.iteration += r.iterations;
        let (state, status) = match r.outcome {
            Restored::Feasible(s) => {
                self.state = s;
                self.hessian.approx.reset_all();
                self.hessian.lambda.fill(0.0);
                self.info.history.clear();
                self.info.just_reset = true;
                return Recovered::Restored;
            }
            Restored::Stationary(s) => (s, SqpStatus::LocallyInfeasible),
            Restored::Budget(s) => (s, SqpStatus::IterationLimit),
            Restored::Time(s) => (s, SqpStatus::TimeLimit),
            Restored::Failed(e, s) => (s, SqpStatus::EvaluationError(e)),
        };
        self.state = state;
        Recovered::Stop(status)
    }

    /// At a failure: the feasible iterate's objective fell by `RUNAWAY` times its starting
    /// size (`fallen`), or any feasible point (`!fallen`, for an unbounded QP).
    fn running_away(&self, fallen: bool) -> bool {
        let (state, bounds) = (&self.state, &self.bounds.kkt());
        let f_start = self.info.f_start;
        let far = state.f <= f_start - RUNAWAY * f_start.abs().max(1.0);
        (far || !fallen) && feasible_enough(state, bounds, self.settings)
            || diverging(state, bounds, self.settings)
    }
}

/// Feasible at the acceptable level (the violation of a diverging iterate is large in
/// absolute terms only through its size).
fn feasible_enough(state: &State, bounds: &KktBounds<'_>, settings: &SqpSettings) -> bool {
    let (v, _) = violation(&state.g, bounds.g_lower, bounds.g_upper);
    v <= settings.feasibility_tolerance * settings.acceptable_factor.sqrt()
}

/// A feasible iterate with a scaled objective below -1e20 or a scaled variable beyond 1e20.
pub(super) fn diverging(state: &State, bounds: &KktBounds<'_>, settings: &SqpSettings) -> bool {
    (state.f <= -DIVERGING || inf_norm(&state.x) >= DIVERGING)
        && feasible_enough(state, bounds, settings)
}
