//! Builds the multiple-shooting NLP layout from a checked mission: phase times as affine
//! functions of duration variables, shooting nodes (event times become nodes), control knots,
//! quadratures, the Hessian blocks with their local copies, every row with its bounds and label,
//! every variable with its label and `VarMeaning`, and the tapes each group evaluates.
//!
//! `assemble` runs the stages of an `Assembler` in order, one method per stage, in the files of
//! `assemble/`: the globals (`times.rs`), the mission tape's items (`mission.rs`), the phases'
//! nodes, controls, quadratures and tapes (`phases.rs`), the shooting blocks (`nodes.rs`), links,
//! start values and time rows (`links.rs`), and the mission block (`mission.rs`). The order of
//! the stages is the order of the NLP's variables and rows. This file holds the entry, the
//! Assembler's state, the one iterator of the rows of the constraints the mission wrote, and
//! the small helpers the stages share.
//!
//! Reads the typed IR and calls `lower`; never evaluates a trajectory (that is `shooting`) and
//! never guesses values beyond bounds-derived defaults (that is `guess`). Errors are E11xx
//! diagnostics on the source span that cannot be transcribed.

mod implied;
mod links;
mod mission;
mod nodes;
mod phases;
mod times;

use super::affine::Affine;
use super::layout::{Localiser, Nominal, RowKind, Rows, Variables};
use super::plan::{Group, PhasePlan, Plan};
use crate::builtins::BuiltinLibrary;
use crate::diag::{Diagnostic, Span};
use crate::ir::{self, eval_const, EvalEnv, Expr, PhaseId, Program};
use crate::lower::{self, MissionInput};
use crate::nlp::{NominalSource, RowLabel};
use mission::{MissionEntry, StartItem};
use phases::KnotSpec;
use std::collections::HashMap;
use times::Times;

/// How the NLP is laid out.
#[derive(Clone, Debug)]
pub struct TranscribeOptions {
    /// Local copies of shared quantities per shooting interval, so that the Lagrangian Hessian
    /// is block-diagonal (`transcription.separable`, default true). Off: one dense block.
    pub separable: bool,
    /// Names of constraints left out (a solve step's `without`).
    pub without: Vec<String>,
    /// Parameters fixed to a value (SI), e.g. from `--set payload2=2000`.
    pub fixed_params: Vec<(usize, f64)>,
}

impl Default for TranscribeOptions {
    fn default() -> TranscribeOptions {
        TranscribeOptions {
            separable: true,
            without: Vec::new(),
            fixed_params: Vec::new(),
        }
    }
}

const TAU_EPS: f64 = 1e-12;

/// Marks a knot whose variable is not allocated yet.
const UNALLOCATED: usize = usize::MAX;

fn error(code: &'static str, span: Span, message: String, label: &str) -> Diagnostic {
    Diagnostic::error(code, message).with_primary(span, label)
}

fn constant(program: &Program, e: &Expr, what: &str) -> Result<f64, Diagnostic> {
    eval_const(program, e, &EvalEnv::default()).ok_or_else(|| {
        error(
            "E1101",
            e.span,
            format!("{what} must be a constant to be transcribed"),
            "not a compile-time constant",
        )
        .with_help("write it with constants only (parameters, states and `t` are not allowed here)")
    })
}

fn bounds_of(program: &Program, b: &Option<ir::Bounds>) -> (f64, f64) {
    match b {
        Some(b) => (
            eval_const(program, &b.lower, &EvalEnv::default()).unwrap_or(f64::NEG_INFINITY),
            eval_const(program, &b.upper, &EvalEnv::default()).unwrap_or(f64::INFINITY),
        ),
        None => (f64::NEG_INFINITY, f64::INFINITY),
    }
}

/// A value inside `bounds` when nothing better is known.
pub fn default_in(bounds: (f64, f64)) -> f64 {
    match (bounds.0.is_finite(), bounds.1.is_finite()) {
        (true, true) => 0.5 * (bounds.0 + bounds.1),
        (true, false) => bounds.0.max(0.0),
        (false, true) => bounds.1.min(0.0),
        (false, false) => 0.0,
    }
}

/// A variable's scale when no `nominal` is declared. Two finite bounds give it: the larger
/// magnitude. Otherwise the largest of the one finite bound, the guess and one declared unit
/// (`unit`, in SI): a one-sided bound is often only a sign (`in [1e-5, inf]`), and a guess
/// of 0.001 must not make a scale of 0.001, under which the scaled gradient shrinks a
/// thousandfold and a point far from the optimum passes the convergence test.
fn nominal_of(bounds: (f64, f64), guess: f64, unit: f64) -> Nominal {
    let unit = if unit.is_finite() && unit > 0.0 {
        unit
    } else {
        1.0
    };
    let (lo, hi) = bounds;
    if lo.is_finite() && hi.is_finite() && lo.abs().max(hi.abs()) > 0.0 {
        return Nominal {
            value: lo.abs().max(hi.abs()),
            from: NominalSource::Bounds,
        };
    }
    let bound = [lo, hi]
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |a, v| a.max(v.abs()));
    let guess = if guess.is_finite() { guess.abs() } else { 0.0 };
    let (value, from) = [
        (bound, NominalSource::Bounds),
        (guess, NominalSource::Guess),
        (unit, NominalSource::UnitFloor),
    ]
    .into_iter()
    .fold((0.0, NominalSource::UnitFloor), |best, c| {
        if c.0 > best.0 {
            c
        } else {
            best
        }
    });
    Nominal { value, from }
}

fn label(
    phase: &str,
    node: Option<usize>,
    name: String,
    span: Option<Span>,
    unit: String,
) -> RowLabel {
    RowLabel {
        phase: phase.to_string(),
        node,
        name,
        span,
        unit,
    }
}

pub fn unit_of(dim: ir::Dim) -> String {
    if dim.is_none() {
        String::new()
    } else {
        dim.to_string()
    }
}

/// The NLP layout of `program`: its variables, rows, phases, groups and mission tape.
pub fn assemble(
    program: &Program,
    library: &BuiltinLibrary,
    options: &TranscribeOptions,
) -> Result<Plan, Diagnostic> {
    let order = program.phase_order();
    let mut a = Assembler::new(program, library, options, &order);
    // The globals block: parameters, phase times, integrals.
    a.params();
    let times = a.phase_times()?;
    a.event_items();
    a.mission_constraint_items();
    a.objective_item();
    a.start_items();
    let mission_tape = a.lower_mission_tape()?;
    a.phase_plans(&mission_tape, &times)?;
    a.shooting_blocks()?;
    a.pad_control_slots();
    a.links()?;
    a.start_values()?;
    a.patch_start_items();
    a.duration_rows();
    let input_affine = a.mission_block(&mission_tape)?;
    Ok(a.finish(mission_tape, input_affine))
}

/// The layout in progress: what the stages of `assemble` read and add to. Each stage is one
/// method, run once, in the order of `assemble`.
struct Assembler<'p> {
    program: &'p Program,
    library: &'p BuiltinLibrary,
    options: &'p TranscribeOptions,
    /// The program's phases, predecessors first: the order of every per-phase stage.
    order: &'p [PhaseId],
    vars: Variables,
    rows: Rows,
    /// The variable of each parameter.
    param_vars: Vec<usize>,
    /// The mission tape's items, in output order, and where each value goes.
    items: Vec<MissionEntry>,
    /// The items of start values whose rows the links stage makes.
    start_items: Vec<StartItem>,
    /// Per phase in plan order.
    phases: Vec<PhasePlan>,
    /// Per phase in plan order, per control: what its knot variables are made from.
    knot_specs: Vec<Vec<KnotSpec>>,
    /// Index into `phases` of each program phase.
    plan_of_phase: Vec<usize>,
    loc: Localiser,
    groups: Vec<Group>,
    /// The row of each (phase, state) start value set by a link or a non-constant `initial`.
    link_rows: HashMap<(PhaseId, usize), usize>,
}

impl<'p> Assembler<'p> {
    fn new(
        program: &'p Program,
        library: &'p BuiltinLibrary,
        options: &'p TranscribeOptions,
        order: &'p [PhaseId],
    ) -> Assembler<'p> {
        Assembler {
            program,
            library,
            options,
            order,
            vars: Variables::default(),
            rows: Rows::default(),
            param_vars: Vec::new(),
            items: Vec::new(),
            start_items: Vec::new(),
            phases: Vec::new(),
            knot_specs: Vec::new(),
            plan_of_phase: vec![usize::MAX; program.phases.len()],
            loc: Localiser::new(options.separable),
            groups: Vec::new(),
            link_rows: HashMap::new(),
        }
    }
}

/// The NLP rows of `constraints` (of one phase or of the mission) that the solve step does not
/// leave out (`options.without`), in order; an unnamed one is called `default_name(k)`, `k` its
/// place among `constraints` (left-out ones counted), so its rows share one name and two
/// constraints never do. Every stage that places the mission's constraints reads them here.
fn constraint_rows<'c>(
    program: &'c Program,
    options: &'c TranscribeOptions,
    constraints: &'c [ir::Constraint],
    default_name: impl Fn(usize) -> String + 'c,
) -> impl Iterator<Item = ConstraintRow> + 'c {
    let left_out =
        move |c: &ir::Constraint| c.name.as_ref().is_some_and(|n| options.without.contains(n));
    constraints
        .iter()
        .enumerate()
        .filter(move |(_, c)| !left_out(c))
        .flat_map(move |(k, c)| {
            let name = c.name.clone().unwrap_or_else(|| default_name(k));
            lower::constraint_rows(program, c)
                .into_iter()
                .map(move |f| ConstraintRow {
                    expr: f.expr.into_owned(),
                    row: WrittenRow {
                        bounds: (f.lower, f.upper),
                        name: name.clone(),
                        named: c.name.is_some(),
                        span: c.span,
                        dim: c.expr.dim,
                    },
                })
        })
}

/// One NLP row of a constraint the mission wrote: its function and how the row is made.
struct ConstraintRow {
    expr: Expr,
    row: WrittenRow,
}

/// A row of a constraint the mission wrote, before it is placed: bounds, name, whether the
/// mission named it, source span and dimension.
#[derive(Clone, Debug)]
struct WrittenRow {
    bounds: (f64, f64),
    name: String,
    named: bool,
    span: Span,
    dim: ir::Dim,
}

impl WrittenRow {
    /// Adds the row of kind `kind` at (`phase`, `node`) under `name`.
    fn add(
        &self,
        rows: &mut Rows,
        kind: RowKind,
        phase: &str,
        node: Option<usize>,
        name: String,
    ) -> usize {
        rows.add_constraint(
            kind,
            self.named,
            self.bounds,
            label(phase, node, name, Some(self.span), unit_of(self.dim)),
        )
    }
}

/// A mission-tape input in terms of the variables.
pub fn mission_input_affine(
    input: &MissionInput,
    phases: &[PhasePlan],
    plan_of_phase: &[usize],
    param_vars: &[usize],
) -> Result<Affine, Diagnostic> {
    let node_of =
        |p: &PhasePlan, tau: f64| p.node_tau.iter().position(|&t| (t - tau).abs() <= TAU_EPS);
    let missing = || {
        Diagnostic::error(
            "E1105",
            "internal transcription error: a mission input has no node".to_string(),
        )
    };
    Ok(match *input {
        MissionInput::Param(k) => Affine::var(param_vars[k]),
        MissionInput::Duration(pid) => phases[plan_of_phase[pid]].duration.clone(),
        MissionInput::Time { phase, tau } => {
            let p = &phases[plan_of_phase[phase]];
            p.t0.add_scaled(&p.duration, tau)
        }
        MissionInput::State { phase, tau, index } => {
            let p = &phases[plan_of_phase[phase]];
            let j = node_of(p, tau).ok_or_else(missing)?;
            Affine::var(p.node_var[j] + index)
        }
        MissionInput::Control { phase, tau, index } => {
            let p = &phases[plan_of_phase[phase]];
            let at = if tau >= 1.0 { 1.0 - TAU_EPS } else { tau };
            let piece = p.controls[index].piece_at(at);
            p.controls[index].affine_at(tau, piece)
        }
        MissionInput::Integral { phase, integrand } => {
            let p = &phases[plan_of_phase[phase]];
            let k = p
                .integrand_ids
                .iter()
                .position(|&i| i == integrand)
                .ok_or_else(missing)?;
            Affine::var(p.integral_vars[k])
        }
    })
}
