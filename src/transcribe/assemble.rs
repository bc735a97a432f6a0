//! Builds the multiple-shooting NLP layout from a checked mission: phase times as affine
//! functions of duration variables, shooting nodes (event times become nodes), control knots,
//! quadratures, the Hessian blocks with their local copies, every row with its bounds and label,
//! and the tapes each group evaluates.
//!
//! Reads the typed IR and calls `lower`; never evaluates a trajectory (that is `shooting`) and
//! never guesses values beyond bounds-derived defaults (that is `guess`). Errors are E11xx
//! diagnostics on the source span that cannot be transcribed.

use super::affine::Affine;
use super::controls::{ControlGrid, Kind};
use super::layout::{Localiser, Nominal, RowKind, Rows, Variables};
use super::phase_rhs::ControlLaw;
use super::plan::{Group, MissionGroup, PhasePlan, Plan, PointEval, StartRule, StartValues, Sub};
use crate::builtins::BuiltinLibrary;
use crate::diag::{Diagnostic, Span};
use crate::ir::{self, eval_const, EvalEnv, Expr, ExprKind, JumpOp, PhaseId, Program, TimeSpec};
use crate::lower::{self, MissionInput, MissionItem};
use crate::nlp::{NominalSource, RowLabel};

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

/// Where a mission item's value goes.
enum Target {
    Row(usize, f64),
    Objective(f64),
}

/// A mission-tape item before lowering: expression, context, name and destination.
type OwnedItem = (Expr, Option<(PhaseId, f64)>, String, Target);
/// A start-value item: expression, context, name.
type StartItem<'a> = (&'a Expr, Option<(PhaseId, f64)>, String);
/// A time specification read off: (fixed value, bounds, guess).
type TimeValue = (Option<f64>, (f64, f64), Option<f64>);

struct Times {
    t0: Vec<Affine>,
    duration: Vec<Affine>,
}

pub fn assemble(
    program: &Program,
    library: &BuiltinLibrary,
    options: &TranscribeOptions,
) -> Result<Plan, Diagnostic> {
    let mut vars = Variables::default();
    let mut rows = Rows::default();
    let order = program.phase_order();
    let skipped = |c: &ir::Constraint| c.name.as_ref().is_some_and(|n| options.without.contains(n));

    // ---- Globals: parameters, phase times, integrals (one block) -------------------------
    let mut param_vars = Vec::new();
    for (k, p) in program.params.iter().enumerate() {
        let fixed = options
            .fixed_params
            .iter()
            .find(|(i, _)| *i == k)
            .map(|f| f.1);
        let bounds = fixed.map_or_else(|| bounds_of(program, &p.bounds), |v| (v, v));
        let guess = p
            .guess
            .as_ref()
            .and_then(|g| eval_const(program, g, &EvalEnv::default()))
            .unwrap_or_else(|| default_in(bounds));
        let nominal = p
            .nominal
            .as_ref()
            .and_then(|g| eval_const(program, g, &EvalEnv::default()))
            .map_or_else(|| nominal_of(bounds, guess, p.unit.factor), Nominal::given);
        param_vars.push(vars.add(
            bounds,
            guess,
            nominal,
            label("", None, p.name.clone(), Some(p.span), unit_of(p.dim)),
        ));
    }
    let times = phase_times(program, &order, &mut vars, &mut rows)?;

    // ---- The mission tape: events, jumps, non-constant initial values, constraints, cost --
    let mut owned: Vec<OwnedItem> = Vec::new();
    for &pid in &order {
        let phase = &program.phases[pid];
        for event in &phase.events {
            for (k, c) in event.constraints.iter().enumerate() {
                if skipped(c) {
                    continue;
                }
                let (place, node) = if event.tau == 0.0 {
                    ("initial".to_string(), Some(0))
                } else if event.tau == 1.0 {
                    ("final".to_string(), None)
                } else {
                    (format!("at tau = {}", event.tau), None)
                };
                for f in lower::constraint_rows(program, c) {
                    let (expr, lo, hi) = (f.expr.into_owned(), f.lower, f.upper);
                    let name = c
                        .name
                        .clone()
                        .unwrap_or_else(|| format!("{place} constraint {}", k + 1));
                    let row = rows.add_constraint(
                        RowKind::Event { tau: event.tau },
                        c.name.is_some(),
                        (lo, hi),
                        label(
                            &phase.name,
                            node,
                            name.clone(),
                            Some(c.span),
                            unit_of(c.expr.dim),
                        ),
                    );
                    owned.push((expr, Some((pid, event.tau)), name, Target::Row(row, 1.0)));
                }
            }
        }
    }
    // An unnamed mission constraint is numbered by its place among the mission's constraints
    // (as written, skipped ones counted), so its rows share one name and two constraints never do.
    for (k, c) in program.constraints.iter().enumerate() {
        if skipped(c) {
            continue;
        }
        for f in lower::constraint_rows(program, c) {
            let (expr, lo, hi) = (f.expr.into_owned(), f.lower, f.upper);
            let name = c
                .name
                .clone()
                .unwrap_or_else(|| format!("mission constraint {}", k + 1));
            let row = rows.add_constraint(
                RowKind::Mission,
                c.name.is_some(),
                (lo, hi),
                label("", None, name.clone(), Some(c.span), unit_of(c.expr.dim)),
            );
            owned.push((expr, None, name, Target::Row(row, 1.0)));
        }
    }
    if let Some(obj) = &program.objective {
        let sign = match obj.sense {
            ir::Sense::Minimize => 1.0,
            ir::Sense::Maximize => -1.0,
        };
        owned.push((
            obj.expr.clone(),
            None,
            "objective".into(),
            Target::Objective(sign),
        ));
    }
    // Links and initial values need node variables; their rows are made below, and their
    // non-constant values are mission items whose rows are patched in then.
    let mut link_items: Vec<(usize, PhaseId, usize)> = Vec::new(); // (owned index, phase, state)
    for &pid in &order {
        let phase = &program.phases[pid];
        for (i, value) in &phase.initial_fixed {
            if eval_const(program, value, &EvalEnv::default()).is_none() {
                link_items.push((owned.len(), pid, *i));
                let name = format!("initial {}", program.models[phase.model].states[*i].name);
                owned.push((
                    value.clone(),
                    Some((pid, 0.0)),
                    name,
                    Target::Row(usize::MAX, -1.0),
                ));
            }
        }
        if let Some(link) = &phase.link {
            for jump in &link.jumps {
                link_items.push((owned.len(), pid, jump.state));
                let weight = if jump.op == JumpOp::Sub { 1.0 } else { -1.0 };
                let name = format!(
                    "jump of {}",
                    program.models[phase.model].states[jump.state].name
                );
                owned.push((
                    jump.value.clone(),
                    Some((link.predecessor, 1.0)),
                    name,
                    Target::Row(usize::MAX, weight),
                ));
            }
        }
    }
    let items: Vec<MissionItem> = owned
        .iter()
        .map(|(expr, at, name, _)| MissionItem {
            expr,
            at: *at,
            name: name.clone(),
        })
        .collect();
    let mission_tape = lower::lower_mission(program, &items, library)?;
    drop(items);

    // ---- Phases: nodes, controls, integrals, tapes ---------------------------------------
    let mut phases: Vec<PhasePlan> = Vec::new();
    // Per phase in plan order, per control.
    let mut knot_specs: Vec<Vec<KnotSpec>> = Vec::new();
    let mut plan_of_phase = vec![usize::MAX; program.phases.len()];
    for &pid in &order {
        let phase = &program.phases[pid];
        let model = &program.models[phase.model];
        let mut node_tau = phase.nodes.points.clone();
        for event in &phase.events {
            if !node_tau.iter().any(|&t| (t - event.tau).abs() <= TAU_EPS) {
                node_tau.push(event.tau);
            }
        }
        for input in &mission_tape.inputs {
            if let MissionInput::State { phase: p, tau, .. }
            | MissionInput::Control { phase: p, tau, .. }
            | MissionInput::Time { phase: p, tau } = *input
            {
                if p == pid && !node_tau.iter().any(|&t| (t - tau).abs() <= TAU_EPS) {
                    node_tau.push(tau);
                }
            }
        }
        node_tau.sort_by(f64::total_cmp);
        let duration_const = times.duration[pid].as_constant();
        let mut controls = Vec::new();
        let mut phase_knot_specs = Vec::new();
        for cp in &phase.controls {
            let c = &model.controls[cp.control];
            let bounds = bounds_of(program, &c.bounds);
            let mut fixed = Vec::new();
            for seg in &cp.fixed {
                let value = constant(program, &seg.value, "a fixed control value")?;
                let until = constant(program, &seg.until, "the end of a fixed control segment")?;
                let Some(d) = duration_const.filter(|d| *d > 0.0) else {
                    return Err(error(
                        "E1102",
                        seg.span,
                        format!(
                            "the fixed segment of `{}` needs phase `{}` to have a fixed duration",
                            c.name, phase.name
                        ),
                        "fixed segment in a phase of free duration",
                    )
                    .with_help(
                        "fix the phase's end time, or parametrise the control without `fixed`",
                    ));
                };
                let tau = until / d;
                if !(tau > 0.0 && tau < 1.0) {
                    return Err(error(
                        "E1103",
                        seg.span,
                        format!(
                            "the fixed segment of `{}` ends at {until} s, outside phase `{}` ({d} s long)",
                            c.name, phase.name
                        ),
                        "segment end outside the phase",
                    ));
                }
                fixed.push((tau, value));
            }
            let start = fixed.last().map_or(0.0, |f: &(f64, f64)| f.0);
            let knots: Vec<f64> = cp
                .grid
                .points
                .iter()
                .map(|s| start + s * (1.0 - start))
                .collect();
            let kind = match cp.kind {
                ir::ControlKind::Constant => Kind::Constant,
                ir::ControlKind::Linear => Kind::Linear,
            };
            let n_values = ControlGrid::n_values(kind, knots.len());
            // The knot variables are allocated in the Hessian block of the first shooting
            // interval that uses them (`allocate_knots`), not among the globals: a knot used
            // by one interval then needs no local copy, and the global block holds no
            // variables that enter the NLP only linearly (whose zero curvature made a dense
            // block of the QP's Hessian, and whose copies doubled the control variables).
            phase_knot_specs.push(KnotSpec {
                nominal: nominal_of(bounds, 0.0, 1.0),
                label: label(
                    &phase.name,
                    None,
                    c.name.clone(),
                    Some(cp.span),
                    unit_of(c.dim),
                ),
            });
            let knot_vars = vec![UNALLOCATED; n_values];
            controls.push(ControlGrid {
                name: c.name.clone(),
                kind,
                fixed,
                knots,
                knot_vars,
                bounds,
            });
        }
        let integrand_ids: Vec<usize> = (0..mission_tape.integrands.len())
            .filter(|&k| mission_tape.integrands[k].0 == pid)
            .collect();
        let integrands: Vec<&Expr> = integrand_ids
            .iter()
            .map(|&k| &mission_tape.integrands[k].1)
            .collect();
        let integral_vars = integrands
            .iter()
            .enumerate()
            .map(|(k, e)| {
                vars.add(
                    (f64::NEG_INFINITY, f64::INFINITY),
                    0.0,
                    Nominal::given(1.0),
                    label(
                        &phase.name,
                        None,
                        format!("integral {}", k + 1),
                        Some(e.span),
                        String::new(),
                    ),
                )
            })
            .collect();
        // Tapes over the point layout.
        let mut rhs_exprs: Vec<&Expr> = model.ders.iter().collect();
        rhs_exprs.extend(integrands.iter().copied());
        let mut rhs_names: Vec<String> = model
            .states
            .iter()
            .map(|s| format!("der_{}", s.name))
            .collect();
        rhs_names.extend((0..integrands.len()).map(|k| format!("integrand_{}", k + 1)));
        let rhs_name_refs: Vec<&str> = rhs_names.iter().map(String::as_str).collect();
        let (rhs_tape, layout) =
            lower::lower_phase_functions(program, pid, &rhs_exprs, &rhs_name_refs, library)?;
        let guess_exprs: Vec<Expr> = model
            .controls
            .iter()
            .enumerate()
            .map(|(ci, c)| {
                phase
                    .guesses
                    .iter()
                    .find(|g| g.target == ir::GuessTarget::Control(ci))
                    .map(|g| g.value.clone())
                    .unwrap_or(Expr {
                        kind: ExprKind::Number(default_in(bounds_of(program, &c.bounds))),
                        dim: c.dim,
                        span: phase.span,
                    })
            })
            .collect();
        let control_guessed = (0..model.controls.len())
            .map(|ci| {
                phase
                    .guesses
                    .iter()
                    .any(|g| g.target == ir::GuessTarget::Control(ci))
            })
            .collect();
        let guess_refs: Vec<&Expr> = guess_exprs.iter().collect();
        let guess_names: Vec<String> = model
            .controls
            .iter()
            .map(|c| format!("guess_{}", c.name))
            .collect();
        let guess_name_refs: Vec<&str> = guess_names.iter().map(String::as_str).collect();
        let (guess_tape, _) =
            lower::lower_phase_functions(program, pid, &guess_refs, &guess_name_refs, library)?;
        plan_of_phase[pid] = phases.len();
        knot_specs.push(phase_knot_specs);
        phases.push(PhasePlan {
            phase: pid,
            name: phase.name.clone(),
            model: model.name.clone(),
            n_states: model.states.len(),
            n_controls: model.controls.len(),
            n_quadratures: integrands.len(),
            state_names: model.states.iter().map(|s| s.name.clone()).collect(),
            state_units: model.states.iter().map(|s| unit_of(s.dim)).collect(),
            control_names: model.controls.iter().map(|c| c.name.clone()).collect(),
            control_units: model.controls.iter().map(|c| unit_of(c.dim)).collect(),
            state_nominal: model
                .states
                .iter()
                .map(|s| {
                    s.nominal
                        .as_ref()
                        .and_then(|n| eval_const(program, n, &EvalEnv::default()))
                        .filter(|n| n.is_finite() && *n > 0.0)
                        .unwrap_or_else(|| {
                            // States keep the SI floor of 1 (the scale of every mission's
                            // results so far); their nominal never comes from a guess.
                            nominal_of(bounds_of(program, &s.bounds), 0.0, 1.0).value
                        })
                })
                .collect(),
            t0: times.t0[pid].clone(),
            duration: times.duration[pid].clone(),
            node_tau,
            node_var: Vec::new(),
            controls,
            integral_vars,
            integrand_ids,
            rhs_tape,
            point_tape: None,
            n_path: 0,
            guess_tape,
            control_guessed,
            layout,
            n_q: 0,
            path_points: phase.path_points.max(1),
            start_continuous: Vec::new(),
            start_values: None,
        });
    }
    vars.end_block();

    // ---- Shooting blocks, phase by phase ----------------------------------------------------
    let mut loc = Localiser::new(options.separable);
    let mut groups = Vec::new();
    #[allow(clippy::needless_range_loop)] // phases[plan_index] is mutated inside the loop
    for plan_index in 0..phases.len() {
        let pid = phases[plan_index].phase;
        let phase = &program.phases[pid];
        let model = &program.models[phase.model];
        // Path and node-bound rows share one tape.
        let mut point_exprs: Vec<Expr> = Vec::new();
        let mut point_rows: Vec<PointRow> = Vec::new();
        for (k, c) in phase.path.iter().enumerate() {
            if skipped(c) {
                continue;
            }
            for f in lower::constraint_rows(program, c) {
                let (expr, lo, hi) = (f.expr.into_owned(), f.lower, f.upper);
                let name = c
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("path constraint {}", k + 1));
                point_rows.push(PointRow {
                    output: point_exprs.len(),
                    bounds: (lo, hi),
                    kind: RowKind::Path,
                    name,
                    named: c.name.is_some(),
                    span: c.span,
                    dim: c.expr.dim,
                });
                point_exprs.push(expr);
            }
        }
        let n_path = point_exprs.len();
        for (k, c) in phase.node_bounds.iter().enumerate() {
            if skipped(c) {
                continue;
            }
            for f in lower::constraint_rows(program, c) {
                let (expr, lo, hi) = (f.expr.into_owned(), f.lower, f.upper);
                let name = c
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("node bound {}", k + 1));
                point_rows.push(PointRow {
                    output: point_exprs.len(),
                    bounds: (lo, hi),
                    kind: RowKind::NodeBound,
                    name,
                    named: c.name.is_some(),
                    span: c.span,
                    dim: c.expr.dim,
                });
                point_exprs.push(expr);
            }
        }
        if !point_exprs.is_empty() {
            let refs: Vec<&Expr> = point_exprs.iter().collect();
            let names: Vec<String> = point_rows.iter().map(|r| r.name.clone()).collect();
            let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
            let (tape, _) = lower::lower_phase_functions(program, pid, &refs, &name_refs, library)?;
            phases[plan_index].point_tape = Some(tape);
        }
        phases[plan_index].n_path = n_path;
        let p = &phases[plan_index];
        let uses_time = tape_uses_input(&p.rhs_tape, 0)
            || p.point_tape.as_ref().is_some_and(|t| tape_uses_input(t, 0));
        let used_params: Vec<bool> = (0..program.params.len())
            .map(|k| {
                let input = p.layout.param(k);
                tape_uses_input(&p.rhs_tape, input)
                    || p.point_tape
                        .as_ref()
                        .is_some_and(|t| tape_uses_input(t, input))
            })
            .collect();
        let n_nodes = p.node_tau.len();
        let state_bounds: Vec<(f64, f64)> = model
            .states
            .iter()
            .map(|s| bounds_of(program, &s.bounds))
            .collect();
        let mut initial_const = vec![None; model.states.len()];
        for (i, value) in &phase.initial_fixed {
            initial_const[*i] = eval_const(program, value, &EvalEnv::default());
        }
        let quadrature_rows: Vec<usize> = (0..p.n_quadratures)
            .map(|k| {
                let row = rows.add(
                    RowKind::Integral,
                    (0.0, 0.0),
                    None,
                    label(
                        &p.name,
                        None,
                        format!("integral {} of the phase", k + 1),
                        None,
                        String::new(),
                    ),
                );
                rows.add_linear(row, p.integral_vars[k], 1.0);
                row
            })
            .collect();
        let mut node_var = Vec::with_capacity(n_nodes);
        let mut pending_continuity: Option<usize> = None;
        let mut n_q_max = 0;
        for j in 0..n_nodes {
            let p = &phases[plan_index];
            loc.start_block(&vars);
            let first = vars.len();
            for (i, s) in model.states.iter().enumerate() {
                let mut b = state_bounds[i];
                let mut g = default_in(b);
                if j == 0 {
                    if let Some(v) = initial_const[i] {
                        b = (v, v);
                        g = v;
                    }
                }
                let from = if s.nominal.is_some() {
                    NominalSource::Given
                } else {
                    nominal_of(state_bounds[i], 0.0, 1.0).from
                };
                vars.add(
                    b,
                    g,
                    Nominal {
                        value: p.state_nominal[i],
                        from,
                    },
                    label(
                        &p.name,
                        Some(j),
                        s.name.clone(),
                        Some(s.span),
                        unit_of(s.dim),
                    ),
                );
            }
            node_var.push(first);
            if let Some(row) = pending_continuity.take() {
                for i in 0..model.states.len() {
                    rows.add_linear(row + i, first + i, -1.0);
                }
            }
            let tau_a = p.node_tau[j];
            let terminal = j + 1 == n_nodes;
            let tau_b = if terminal { 1.0 } else { p.node_tau[j + 1] };
            // Sub-intervals between control breakpoints.
            let mut cuts: Vec<f64> = vec![tau_a];
            if !terminal {
                // Table knots in time are kinks of the dynamics: step ends, where they are
                // fixed in τ (a phase of fixed start and duration).
                let time_knots: Vec<f64> = match (p.t0.as_constant(), p.duration.as_constant()) {
                    (Some(t0), Some(d)) if d > 0.0 => p
                        .rhs_tape
                        .knots_of_input(0)
                        .iter()
                        .map(|k| (k - t0) / d)
                        .collect(),
                    _ => Vec::new(),
                };
                for &t in &time_knots {
                    if t > tau_a + TAU_EPS
                        && t < tau_b - TAU_EPS
                        && !cuts.iter().any(|&u| (u - t).abs() <= TAU_EPS)
                    {
                        cuts.push(t);
                    }
                }
                for c in &p.controls {
                    for t in c.breakpoints() {
                        if t > tau_a + TAU_EPS
                            && t < tau_b - TAU_EPS
                            && !cuts.iter().any(|&u| (u - t).abs() <= TAU_EPS)
                        {
                            cuts.push(t);
                        }
                    }
                }
                cuts.push(tau_b);
                cuts.sort_by(f64::total_cmp);
            }
            // Pieces per sub-interval (the terminal node uses the last piece).
            let pieces: Vec<Vec<(f64, f64, super::controls::Piece)>> = if terminal {
                vec![p
                    .controls
                    .iter()
                    .map(|c| c.piece_at(1.0 - TAU_EPS))
                    .collect()]
            } else {
                cuts.windows(2)
                    .map(|w| {
                        p.controls
                            .iter()
                            .map(|c| c.piece_at(0.5 * (w[0] + w[1])))
                            .collect()
                    })
                    .collect()
            };
            // Knots first used here become variables of this block.
            allocate_knots(
                &mut phases[plan_index],
                &pieces,
                &knot_specs[plan_index],
                &mut vars,
            );
            let p = &phases[plan_index];
            // q slots: the knot variables these pieces use, in first-use order.
            let mut slots: Vec<usize> = Vec::new();
            for sub in &pieces {
                for (c, piece) in p.controls.iter().zip(sub) {
                    for v in piece_vars(c, piece) {
                        if !slots.contains(&v) {
                            slots.push(v);
                        }
                    }
                }
            }
            n_q_max = n_q_max.max(slots.len());
            let mut params: Vec<Affine> = slots
                .iter()
                .map(|&v| Affine::var(loc.local(&mut vars, &mut rows, v)))
                .collect();
            let localise =
                |a: &Affine, vars: &mut Variables, rows: &mut Rows, loc: &mut Localiser| {
                    a.renamed(|v| loc.local(vars, rows, v))
                };
            let t0 = if uses_time {
                localise(&p.t0, &mut vars, &mut rows, &mut loc)
            } else {
                Affine::constant(p.t0.constant)
            };
            let duration = localise(&p.duration, &mut vars, &mut rows, &mut loc);
            params.push(t0);
            params.push(duration);
            for (k, &used) in used_params.iter().enumerate() {
                params.push(if used {
                    Affine::var(loc.local(&mut vars, &mut rows, param_vars[k]))
                } else {
                    Affine::constant(0.0)
                });
            }
            let slot_of = |v: usize| slots.iter().position(|&s| s == v).unwrap_or(0);
            let mut subs: Vec<Sub> = pieces
                .iter()
                .enumerate()
                .map(|(s, sub)| Sub {
                    tau_a: if terminal { 1.0 } else { cuts[s] },
                    tau_b: if terminal { 1.0 } else { cuts[s + 1] },
                    laws: p
                        .controls
                        .iter()
                        .zip(sub)
                        .map(|(c, piece)| c.law(*piece, slot_of))
                        .collect::<Vec<ControlLaw>>(),
                    outputs: Vec::new(),
                })
                .collect();
            // Point evaluations: path and node bounds at the node, path at interior points.
            let mut points = Vec::new();
            if p.point_tape.is_some() {
                let mut at_node = Vec::new();
                for r in &point_rows {
                    let row = rows.add_constraint(
                        r.kind,
                        r.named,
                        r.bounds,
                        label(
                            &p.name,
                            Some(j),
                            r.name.clone(),
                            Some(r.span),
                            unit_of(r.dim),
                        ),
                    );
                    at_node.push((r.output, row));
                }
                points.push(PointEval {
                    tau: tau_a,
                    sub: 0,
                    source: None,
                    rows: at_node,
                });
                if !terminal && n_path > 0 {
                    let n_points = p.path_points;
                    for k in 1..n_points {
                        let tau = tau_a + (tau_b - tau_a) * k as f64 / n_points as f64;
                        let s = (0..subs.len())
                            .find(|&s| tau <= subs[s].tau_b + TAU_EPS)
                            .unwrap_or(subs.len() - 1);
                        subs[s].outputs.push(tau);
                        let mut here = Vec::new();
                        for r in point_rows.iter().filter(|r| r.kind == RowKind::Path) {
                            let row = rows.add_constraint(
                                r.kind,
                                r.named,
                                r.bounds,
                                label(
                                    &p.name,
                                    Some(j),
                                    format!("{} (interior point {k})", r.name),
                                    Some(r.span),
                                    unit_of(r.dim),
                                ),
                            );
                            here.push((r.output, row));
                        }
                        points.push(PointEval {
                            tau,
                            sub: s,
                            source: Some((s, subs[s].outputs.len() - 1)),
                            rows: here,
                        });
                    }
                }
            }
            let continuity_row = if terminal {
                None
            } else {
                let first_row = rows.len();
                for (i, s) in model.states.iter().enumerate() {
                    rows.add(
                        RowKind::Continuity,
                        (0.0, 0.0),
                        Some(p.state_nominal[i]),
                        label(
                            &p.name,
                            Some(j),
                            format!("continuity of {}", s.name),
                            Some(s.span),
                            unit_of(s.dim),
                        ),
                    );
                }
                pending_continuity = Some(first_row);
                Some(first_row)
            };
            groups.push(Group {
                plan: plan_index,
                node: j,
                terminal,
                x_var: first,
                params,
                subs,
                continuity_row,
                next_x_var: 0,
                quadrature_rows: if terminal {
                    Vec::new()
                } else {
                    quadrature_rows.clone()
                },
                points,
            });
            vars.end_block();
        }
        let count = groups.len();
        for g in groups
            .iter_mut()
            .take(count)
            .filter(|g| g.plan == plan_index)
        {
            if g.node + 1 < n_nodes {
                g.next_x_var = node_var[g.node + 1];
            }
        }
        phases[plan_index].node_var = node_var;
        phases[plan_index].n_q = n_q_max;
    }
    // Every group's parameter vector has the phase's size: pad the q slots.
    for g in &mut groups {
        let p = &phases[g.plan];
        let n_q_here = g.params.len() - 2 - program.params.len();
        if n_q_here < p.n_q {
            let pad = vec![Affine::constant(0.0); p.n_q - n_q_here];
            g.params.splice(n_q_here..n_q_here, pad);
        }
    }

    // ---- Links and initial values ----------------------------------------------------------
    let mut link_rows = std::collections::HashMap::new();
    for &pid in &order {
        let phase = &program.phases[pid];
        let model = &program.models[phase.model];
        let p = &phases[plan_of_phase[pid]];
        let s0 = p.node_var[0];
        for (i, value) in &phase.initial_fixed {
            if eval_const(program, value, &EvalEnv::default()).is_none() {
                let row = rows.add(
                    RowKind::Link,
                    (0.0, 0.0),
                    Some(p.state_nominal[*i]),
                    label(
                        &p.name,
                        Some(0),
                        format!("initial {}", model.states[*i].name),
                        Some(value.span),
                        unit_of(model.states[*i].dim),
                    ),
                );
                rows.add_linear(row, s0 + i, 1.0);
                link_rows.insert((pid, *i), row);
            }
        }
        if let Some(link) = &phase.link {
            let pred = &phases[plan_of_phase[link.predecessor]];
            let pred_model = &program.models[program.phases[link.predecessor].model];
            let s_n = pred.node_var[pred.node_var.len() - 1];
            // The checker lists every state of the same name; a jumped one follows its jump.
            for &(si, pi) in link
                .continuous
                .iter()
                .filter(|(si, _)| !link.jumps.iter().any(|j| j.state == *si))
            {
                let row = rows.add(
                    RowKind::Link,
                    (0.0, 0.0),
                    Some(p.state_nominal[si]),
                    label(
                        &p.name,
                        Some(0),
                        format!("link of {} from {}", model.states[si].name, pred.name),
                        Some(link.span),
                        unit_of(model.states[si].dim),
                    ),
                );
                rows.add_linear(row, s0 + si, 1.0);
                rows.add_linear(row, s_n + pi, -1.0);
            }
            for jump in &link.jumps {
                let row = rows.add(
                    RowKind::Link,
                    (0.0, 0.0),
                    Some(p.state_nominal[jump.state]),
                    label(
                        &p.name,
                        Some(0),
                        format!("jump of {}", model.states[jump.state].name),
                        Some(jump.span),
                        unit_of(model.states[jump.state].dim),
                    ),
                );
                rows.add_linear(row, s0 + jump.state, 1.0);
                if jump.op != JumpOp::Set {
                    let name = &model.states[jump.state].name;
                    let Some(pi) = pred_model.states.iter().position(|s| &s.name == name) else {
                        return Err(error(
                            "E1104",
                            jump.span,
                            format!(
                                "`{name}` has no value at the end of `{}` to change",
                                pred.name
                            ),
                            "use `=` to set it",
                        ));
                    };
                    rows.add_linear(row, s_n + pi, -1.0);
                }
                link_rows.insert((pid, jump.state), row);
            }
        }
    }
    for &pid in &order {
        let phase = &program.phases[pid];
        let model = &program.models[phase.model];
        let mut exprs: Vec<StartItem> = Vec::with_capacity(4);
        let mut rules = Vec::new();
        for (i, value) in &phase.initial_fixed {
            if eval_const(program, value, &EvalEnv::default()).is_none() {
                exprs.push((
                    value,
                    Some((pid, 0.0)),
                    format!("initial_{}", model.states[*i].name),
                ));
                rules.push(StartRule::Set(*i));
            }
        }
        let mut continuous = Vec::new();
        if let Some(link) = &phase.link {
            let pred = &phases[plan_of_phase[link.predecessor]];
            let pred_model = &program.models[program.phases[link.predecessor].model];
            let s_n = pred.node_var[pred.node_var.len() - 1];
            // The checker lists every state of the same name; a jumped one follows its jump.
            for &(si, pi) in link
                .continuous
                .iter()
                .filter(|(si, _)| !link.jumps.iter().any(|j| j.state == *si))
            {
                continuous.push((si, s_n + pi));
            }
            for jump in &link.jumps {
                let name = &model.states[jump.state].name;
                let pi = pred_model
                    .states
                    .iter()
                    .position(|s| &s.name == name)
                    .unwrap_or(0);
                exprs.push((
                    &jump.value,
                    Some((link.predecessor, 1.0)),
                    format!("jump_{name}"),
                ));
                rules.push(match jump.op {
                    JumpOp::Set => StartRule::Set(jump.state),
                    JumpOp::Add => StartRule::AddTo(jump.state, s_n + pi),
                    JumpOp::Sub => StartRule::SubtractFrom(jump.state, s_n + pi),
                });
            }
        }
        let start_values = if exprs.is_empty() {
            None
        } else {
            let items: Vec<MissionItem> = exprs
                .iter()
                .map(|(e, at, name)| MissionItem {
                    expr: e,
                    at: *at,
                    name: name.clone(),
                })
                .collect();
            let t = lower::lower_mission(program, &items, library)?;
            Some(StartValues {
                tape: t.tape,
                inputs: t.inputs,
                rules,
            })
        };
        let plan = &mut phases[plan_of_phase[pid]];
        plan.start_continuous = continuous;
        plan.start_values = start_values;
    }
    for (index, pid, state) in link_items {
        if let Target::Row(row, _) = &mut owned[index].3 {
            *row = link_rows[&(pid, state)];
        }
    }
    // Durations must not be negative where they are not plain bounded variables.
    for p in &phases {
        let plain_var = p.duration.terms.len() == 1
            && p.duration.terms[0].1 == 1.0
            && p.duration.constant == 0.0;
        if p.duration.as_constant().is_none() && !plain_var {
            let row = rows.add(
                RowKind::Time,
                (0.0, f64::INFINITY),
                None,
                label(
                    &p.name,
                    None,
                    "duration >= 0".into(),
                    Some(program.phases[p.phase].span),
                    "s".into(),
                ),
            );
            for &(v, w) in &p.duration.terms {
                rows.add_linear(row, v, w);
            }
            rows.constant[row] += p.duration.constant;
        }
    }

    // ---- Mission block ---------------------------------------------------------------------
    // Local copies keep the Hessian block-diagonal when phases share the globals; a plain NLP
    // (parameters only) has one block anyway, and copies there would only add rows (and
    // repeated active gradients) to the problem.
    if phases.is_empty() {
        loc.separable = false;
    }
    loc.start_block(&vars);
    // Knots no interval uses (none for the grids the checker accepts) still get a variable.
    for (phase, specs) in phases.iter_mut().zip(&knot_specs) {
        for (grid, spec) in phase.controls.iter_mut().zip(specs) {
            for k in 0..grid.knot_vars.len() {
                if grid.knot_vars[k] == UNALLOCATED {
                    grid.knot_vars[k] = add_knot(grid, k, spec, &mut vars);
                }
            }
        }
    }
    let mut input_affine = Vec::new();
    for input in &mission_tape.inputs {
        let a = mission_input_affine(input, &phases, &plan_of_phase, &param_vars)?;
        input_affine.push(a.renamed(|v| loc.local(&mut vars, &mut rows, v)));
    }
    vars.end_block();
    let mut mission_rows = Vec::new();
    let mut objective = None;
    for (k, (_, _, _, target)) in owned.iter().enumerate() {
        match *target {
            Target::Row(row, w) => mission_rows.push((k, row, w)),
            Target::Objective(sign) => objective = Some((k, sign)),
        }
    }
    Ok(Plan {
        vars,
        rows,
        phases,
        plan_of_phase,
        groups,
        mission: MissionGroup {
            tape: mission_tape.tape,
            inputs: mission_tape.inputs,
            input_affine,
            rows: mission_rows,
            objective,
        },
        param_vars,
        param_names: program.params.iter().map(|p| p.name.clone()).collect(),
        separable: options.separable,
    })
}

/// Marks a knot whose variable is not allocated yet.
const UNALLOCATED: usize = usize::MAX;

/// One row of a phase's point tape (a path constraint or a node bound), before it is placed
/// at the nodes and interior points.
struct PointRow {
    /// The point tape's output.
    output: usize,
    bounds: (f64, f64),
    kind: RowKind,
    name: String,
    named: bool,
    span: Span,
    dim: ir::Dim,
}

/// What a control's knot variables are made from when they are allocated.
struct KnotSpec {
    nominal: Nominal,
    /// Phase, control name (the knot number is added), span and unit.
    label: RowLabel,
}

fn add_knot(c: &ControlGrid, k: usize, spec: &KnotSpec, vars: &mut Variables) -> usize {
    let mut label = spec.label.clone();
    label.node = Some(k);
    label.name = format!("{} knot {k}", spec.label.name);
    vars.add(c.bounds, default_in(c.bounds), spec.nominal, label)
}

/// Allocates, in the current block, the knot variables of `pieces` not allocated yet.
fn allocate_knots(
    phase: &mut PhasePlan,
    pieces: &[Vec<(f64, f64, super::controls::Piece)>],
    specs: &[KnotSpec],
    vars: &mut Variables,
) {
    use super::controls::Piece;
    for sub in pieces {
        for (ci, piece) in sub.iter().enumerate() {
            let knots = match piece.2 {
                Piece::Fixed(_) => vec![],
                Piece::Constant(k) => vec![k],
                Piece::Linear(a, b) => vec![a, b],
            };
            for k in knots {
                if phase.controls[ci].knot_vars[k] == UNALLOCATED {
                    phase.controls[ci].knot_vars[k] =
                        add_knot(&phase.controls[ci], k, &specs[ci], vars);
                }
            }
        }
    }
}

fn piece_vars(c: &ControlGrid, piece: &(f64, f64, super::controls::Piece)) -> Vec<usize> {
    use super::controls::Piece;
    match piece.2 {
        Piece::Fixed(_) => vec![],
        Piece::Constant(k) => vec![c.knot_vars[k]],
        Piece::Linear(a, b) => vec![c.knot_vars[a], c.knot_vars[b]],
    }
}

fn tape_uses_input(tape: &crate::tape::Function, input: usize) -> bool {
    let pattern = tape.jacobian_pattern();
    (0..pattern.n_rows).any(|r| pattern.contains(r, input))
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

/// Phase start times and durations as affine functions of duration (and free start) variables.
fn phase_times(
    program: &Program,
    order: &[PhaseId],
    vars: &mut Variables,
    rows: &mut Rows,
) -> Result<Times, Diagnostic> {
    let n = program.phases.len();
    let mut t0 = vec![Affine::constant(0.0); n];
    let mut duration = vec![Affine::constant(0.0); n];
    let mut guess_t0 = vec![0.0; n];
    let spec_value = |spec: &TimeSpec| -> Result<TimeValue, Diagnostic> {
        Ok(match spec {
            TimeSpec::Fixed(e) => {
                let v = constant(program, e, "a phase time")?;
                (Some(v), (v, v), Some(v))
            }
            TimeSpec::Bounded { bounds, guess } => {
                let lo = constant(program, &bounds.lower, "a phase time bound")?;
                let hi = constant(program, &bounds.upper, "a phase time bound")?;
                let g = match guess {
                    Some(g) => Some(constant(program, g, "a phase time guess")?),
                    None => None,
                };
                (None, (lo, hi), g)
            }
            TimeSpec::Free { guess } => (
                None,
                (f64::NEG_INFINITY, f64::INFINITY),
                Some(constant(program, guess, "a phase time guess")?),
            ),
        })
    };
    for &pid in order {
        let phase = &program.phases[pid];
        let name = &phase.name;
        let (start, start_guess) = match &phase.link {
            Some(link) => {
                let p = link.predecessor;
                (
                    t0[p].add_scaled(&duration[p], 1.0),
                    guess_t0[p] + duration[p].eval(&vars.guess),
                )
            }
            None => match &phase.start {
                None => (Affine::constant(0.0), 0.0),
                Some(spec) => match spec_value(spec)? {
                    (Some(v), _, _) => (Affine::constant(v), v),
                    (None, b, g) => {
                        let g = g.unwrap_or_else(|| default_in(b));
                        let v = vars.add(
                            b,
                            g,
                            nominal_of(b, g, 1.0),
                            label(
                                name,
                                None,
                                "start time".into(),
                                Some(phase.span),
                                "s".into(),
                            ),
                        );
                        (Affine::var(v), g)
                    }
                },
            },
        };
        let dur = if let Some(spec) = &phase.duration {
            match spec_value(spec)? {
                (Some(v), _, _) => Affine::constant(v),
                (None, b, g) => {
                    let b = (b.0.max(0.0), b.1);
                    let g = g.unwrap_or_else(|| default_in(b));
                    Affine::var(vars.add(
                        b,
                        g,
                        nominal_of(b, g, 1.0),
                        label(name, None, "duration".into(), Some(phase.span), "s".into()),
                    ))
                }
            }
        } else if let Some(spec) = &phase.end {
            match spec_value(spec)? {
                (Some(v), _, _) => Affine::constant(v).add_scaled(&start, -1.0),
                (None, b, g) => {
                    let end_guess = g.unwrap_or_else(|| default_in(b));
                    let g = (end_guess - start_guess).max(0.0);
                    match start.as_constant() {
                        Some(s) => {
                            let db = ((b.0 - s).max(0.0), b.1 - s);
                            Affine::var(vars.add(
                                db,
                                g,
                                nominal_of(db, g, 1.0),
                                label(name, None, "duration".into(), Some(phase.span), "s".into()),
                            ))
                        }
                        None => {
                            let v = vars.add(
                                (0.0, f64::INFINITY),
                                g,
                                nominal_of((0.0, f64::INFINITY), g, 1.0),
                                label(name, None, "duration".into(), Some(phase.span), "s".into()),
                            );
                            let dur = Affine::var(v);
                            let end = start.add_scaled(&dur, 1.0);
                            let row = rows.add(
                                RowKind::Time,
                                b,
                                None,
                                label(name, None, "end time".into(), Some(phase.span), "s".into()),
                            );
                            for &(var, w) in &end.terms {
                                rows.add_linear(row, var, w);
                            }
                            rows.constant[row] = end.constant;
                            dur
                        }
                    }
                }
            }
        } else {
            return Err(error(
                "E1106",
                phase.span,
                format!("phase `{name}` has neither `end` nor `duration`"),
                "no end time",
            )
            .with_help("add `end = ...`, `end in [a, b] guess g` or `duration = ...`"));
        };
        t0[pid] = start;
        guess_t0[pid] = start_guess;
        duration[pid] = dur;
    }
    Ok(Times { t0, duration })
}
