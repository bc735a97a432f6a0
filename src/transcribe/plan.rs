//! The transcribed mission as data: per phase its times, nodes, controls and tapes, and the
//! evaluation groups whose outputs fill the NLP rows. Built by `assemble`, evaluated by
//! `shooting`, read by `guess` and by reports. Plain data plus small accessors.

use super::affine::Affine;
use super::controls::ControlGrid;
use super::layout::{Rows, Variables};
use super::phase_rhs::ControlLaw;
use crate::lower::{MissionInput, PointInputs};
use crate::tape::Function;

/// One phase of the mission as transcribed.
#[derive(Debug)]
pub struct PhasePlan {
    /// Index into `Program::phases`.
    pub phase: usize,
    pub name: String,
    pub model: String,
    pub n_states: usize,
    pub n_controls: usize,
    /// Quadrature states (one per distinct `P.integral(e)`), after the model's states.
    pub n_quadratures: usize,
    pub state_names: Vec<String>,
    pub state_units: Vec<String>,
    pub control_names: Vec<String>,
    pub control_units: Vec<String>,
    pub state_nominal: Vec<f64>,
    /// Start time and duration, affine in the (global) variables.
    pub t0: Affine,
    pub duration: Affine,
    /// Shooting node times in τ, from 0 to 1 (event times included).
    pub node_tau: Vec<f64>,
    /// First variable of each node's states.
    pub node_var: Vec<usize>,
    pub controls: Vec<ControlGrid>,
    /// One variable per quadrature: the integral over the phase.
    pub integral_vars: Vec<usize>,
    /// Index of each quadrature's integrand in the mission tape's integrand list.
    pub integrand_ids: Vec<usize>,
    /// `[der x..., integrands...]` over the point layout.
    pub rhs_tape: Function,
    /// `[path..., node bounds...]` over the point layout, when the phase has any.
    pub point_tape: Option<Function>,
    pub n_path: usize,
    /// The guessed control laws (one output per control) over the point layout.
    pub guess_tape: Function,
    /// Which controls have a guess law (the others start at a default value).
    pub control_guessed: Vec<bool>,
    pub layout: PointInputs,
    /// Largest number of control-value slots any sub-interval needs.
    pub n_q: usize,
    /// Start states taken over from the predecessor: (state, predecessor's end variable).
    pub start_continuous: Vec<(usize, usize)>,
    /// Jump values and non-constant `initial` values, for the guess.
    pub start_values: Option<StartValues>,
    /// Forced step ends beyond the control breakpoints (none yet: kept for table knots).
    pub path_points: usize,
}

/// How a start state follows from output `k` of `StartValues::tape`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StartRule {
    Set(usize),
    /// (state, predecessor end variable): `x = pred + value`.
    AddTo(usize, usize),
    SubtractFrom(usize, usize),
}

#[derive(Debug)]
pub struct StartValues {
    pub tape: Function,
    pub inputs: Vec<MissionInput>,
    pub rules: Vec<StartRule>,
}

/// A stretch of one shooting interval on which every control follows one law.
#[derive(Clone, Debug)]
pub struct Sub {
    pub tau_a: f64,
    pub tau_b: f64,
    pub laws: Vec<ControlLaw>,
    /// Path-point times strictly inside (tau_a, tau_b]: integrator output times.
    pub outputs: Vec<f64>,
}

/// Where a point evaluation of the phase's point tape takes its state.
#[derive(Clone, Debug)]
pub struct PointEval {
    pub tau: f64,
    /// Which sub-interval's laws give the controls.
    pub sub: usize,
    /// `None`: the group's start node state; `Some((sub, k))`: output `k` of sub-interval `sub`.
    pub source: Option<(usize, usize)>,
    /// (point tape output, row).
    pub rows: Vec<(usize, usize)>,
}

/// One shooting interval (or a phase's terminal node when `subs` is empty): the start node's
/// states and the parameters `p = [q..., t0, T, params...]` as affine functions of the
/// variables local to its Hessian block.
#[derive(Clone, Debug)]
pub struct Group {
    pub plan: usize,
    pub node: usize,
    /// The phase's last node: no integration, `subs` holds one entry with the laws at τ = 1.
    pub terminal: bool,
    pub x_var: usize,
    pub params: Vec<Affine>,
    pub subs: Vec<Sub>,
    /// First row of the continuity constraints `x_end - x_next == 0` (n_states rows).
    pub continuity_row: Option<usize>,
    pub next_x_var: usize,
    /// The integral tie row of each quadrature (the increment enters with weight -1).
    pub quadrature_rows: Vec<usize>,
    pub points: Vec<PointEval>,
}

/// The mission tape and where its inputs and outputs go.
#[derive(Debug)]
pub struct MissionGroup {
    pub tape: Function,
    pub inputs: Vec<MissionInput>,
    /// Each input as an affine function of the variables (mission-block copies when separable).
    pub input_affine: Vec<Affine>,
    /// (tape output, row, weight).
    pub rows: Vec<(usize, usize, f64)>,
    /// The objective's tape output and sign (+1 minimise, -1 maximise).
    pub objective: Option<(usize, f64)>,
}

#[derive(Debug)]
pub struct Plan {
    pub vars: Variables,
    pub rows: Rows,
    pub phases: Vec<PhasePlan>,
    /// Index into `phases` of each `Program::phases` entry (the inverse of `PhasePlan::phase`;
    /// `usize::MAX` for a phase without a plan).
    pub plan_of_phase: Vec<usize>,
    pub groups: Vec<Group>,
    pub mission: MissionGroup,
    pub param_vars: Vec<usize>,
    pub param_names: Vec<String>,
    pub separable: bool,
}
