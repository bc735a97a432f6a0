//! Lowering: typed IR expressions into the tape's expression graph (functions inlined, lets
//! shared, constants folded by the graph). Three kinds of tape, each with its input layout:
//!
//! * the model tape (`lower_model_rhs`): a model's right-hand side over
//!   `[t, states..., controls..., model args..., mission params...]` ([`ModelInputs`]);
//! * phase point tapes (`lower_phase_functions`): any functions of one point of one phase over
//!   `[t, states..., controls..., mission params...]` ([`PointInputs`]), the phase's model
//!   arguments inlined (right-hand side and integrands, path constraints, node bounds,
//!   guesses);
//! * the mission tape (`lower_mission`): the expressions evaluated at phase end points or
//!   across phases, over inputs created on first use ([`MissionInput`]).
//!
//! `constraint_function` turns a constraint into an expression with constant bounds;
//! `constraint_rows` does the same for the NLP, splitting a two-sided constraint with a
//! varying bound into one row per bound.
//!
//! Files: `context.rs` (the expression lowering at a place, shared by all tapes), `model.rs`,
//! `point.rs`, `mission.rs` (the entry points), `constraint.rs`, `same.rs` (structural
//! equality). This module reads the IR and writes the graph; it knows nothing of syntax, and
//! it evaluates nothing itself. Errors (E10xx) are diagnostics on the expression's span.

mod constraint;
mod context;
mod mission;
mod model;
mod point;
mod same;

pub use constraint::{constraint_function, constraint_rows, ConstraintFunction};
pub use mission::lower_mission;
pub use model::lower_model_rhs;
pub use point::lower_phase_functions;
pub(crate) use same::same_expr;

use crate::ir::{self, ParamId, PhaseId};
use crate::tape::Function;

/// Where each kind of input sits in a model tape's input vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ModelInputs {
    pub n_states: usize,
    pub n_controls: usize,
    pub n_args: usize,
    pub n_params: usize,
}

impl ModelInputs {
    pub fn time(&self) -> usize {
        0
    }
    pub fn state(&self, i: usize) -> usize {
        1 + i
    }
    pub fn control(&self, i: usize) -> usize {
        1 + self.n_states + i
    }
    pub fn arg(&self, i: usize) -> usize {
        1 + self.n_states + self.n_controls + i
    }
    pub fn param(&self, i: usize) -> usize {
        1 + self.n_states + self.n_controls + self.n_args + i
    }
    pub fn len(&self) -> usize {
        1 + self.n_states + self.n_controls + self.n_args + self.n_params
    }
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// Inputs of a phase point tape: `[t, states..., controls..., mission params...]` (model
/// arguments are inlined from the phase's argument expressions, which may use `t` and the
/// parameters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PointInputs {
    pub n_states: usize,
    pub n_controls: usize,
    pub n_params: usize,
}

impl PointInputs {
    pub fn time(&self) -> usize {
        0
    }
    pub fn state(&self, i: usize) -> usize {
        1 + i
    }
    pub fn control(&self, i: usize) -> usize {
        1 + self.n_states + i
    }
    pub fn param(&self, k: usize) -> usize {
        1 + self.n_states + self.n_controls + k
    }
    pub fn len(&self) -> usize {
        1 + self.n_states + self.n_controls + self.n_params
    }
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// One input of the mission tape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MissionInput {
    Param(ParamId),
    /// Absolute time at normalised time tau of a phase (tau 0.0 = start, 1.0 = end, else an
    /// `at tau` event).
    Time {
        phase: PhaseId,
        tau: f64,
    },
    State {
        phase: PhaseId,
        tau: f64,
        index: usize,
    },
    Control {
        phase: PhaseId,
        tau: f64,
        index: usize,
    },
    Duration(PhaseId),
    /// The integral over the phase of `MissionTape::integrands[integrand].1`.
    Integral {
        phase: PhaseId,
        integrand: usize,
    },
}

/// One output of the mission tape. `at` gives the context of plain names (states, controls,
/// lets, model arguments, `t`): phase `at.0` at normalised time `at.1`. Use the event's tau
/// for event constraints, `(predecessor, 1.0)` for a jump's value (the checker resolves it in
/// the predecessor's model), `(phase, 0.0)` for an `initial { x = v }` value, and `None` for
/// the objective, mission constraints and outputs (they only name phase values: `P.end.x`).
#[derive(Clone, Debug)]
pub struct MissionItem<'a> {
    pub expr: &'a ir::Expr,
    pub at: Option<(PhaseId, f64)>,
    pub name: String,
}

/// The mission tape and what its inputs are.
#[derive(Clone, Debug)]
pub struct MissionTape {
    pub tape: Function,
    /// Tape input k is `inputs[k]`; only the inputs the items use, in order of first use
    /// (tau compared exactly).
    pub inputs: Vec<MissionInput>,
    /// The integrands of the `P.integral(e)` in the items, in the context of phase P's model
    /// (lower them with `lower_phase_functions`). Integrals of one phase whose integrands are
    /// equal up to spans share one entry, which keeps the span of the first.
    pub integrands: Vec<(PhaseId, ir::Expr)>,
}
