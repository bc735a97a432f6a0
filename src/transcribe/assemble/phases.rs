//! The phases stage of the `Assembler`: per phase, its shooting node times (event and
//! mission-tape times included), its control grids (fixed segments, knots; E1102, E1103), its
//! integral variables, its right-hand side and guess tapes, as a `PhasePlan`.
//!
//! Allocates the integral variables (globals block) and describes the knot variables, which
//! the shooting blocks allocate where they are first used; makes no rows.

use super::{
    bounds_of, constant, default_in, error, label, nominal_of, unit_of, Assembler, Times, TAU_EPS,
    UNALLOCATED,
};
use crate::diag::Diagnostic;
use crate::ir::{self, eval_const, EvalEnv, Expr, ExprKind, PhaseId, Program};
use crate::lower::{self, MissionInput, MissionTape};
use crate::nlp::RowLabel;
use crate::tape::Function;
use crate::transcribe::controls::{ControlGrid, Kind};
use crate::transcribe::layout::{Nominal, VarMeaning, Variables};
use crate::transcribe::plan::PhasePlan;

/// What a control's knot variables are made from when they are allocated.
pub(super) struct KnotSpec {
    nominal: Nominal,
    /// Phase, control name (the knot number is added), span and unit.
    label: RowLabel,
    phase: PhaseId,
    control: usize,
}

impl KnotSpec {
    /// The variable of knot `k` of `grid`.
    pub(super) fn add_knot(&self, grid: &ControlGrid, k: usize, vars: &mut Variables) -> usize {
        let mut label = self.label.clone();
        label.node = Some(k);
        label.name = format!("{} knot {k}", self.label.name);
        let meaning = VarMeaning::ControlKnot {
            phase: self.phase,
            control: self.control,
            knot: k,
        };
        vars.add(
            grid.bounds,
            default_in(grid.bounds),
            self.nominal,
            label,
            meaning,
        )
    }
}

/// Phase `pid`'s node times: its grid, its event times and the times the mission tape reads
/// it at, in order.
fn node_times(program: &Program, pid: PhaseId, mission_tape: &MissionTape) -> Vec<f64> {
    let phase = &program.phases[pid];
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
    node_tau
}

/// The scale of each state: its `nominal`, or from its bounds.
fn state_nominals(program: &Program, model: &ir::Model) -> Vec<f64> {
    model
        .states
        .iter()
        .map(|s| {
            s.nominal
                .as_ref()
                .and_then(|n| eval_const(program, n, &EvalEnv::default()))
                .filter(|n| n.is_finite() && *n > 0.0)
                .unwrap_or_else(|| {
                    // States keep the SI floor of 1 (the scale of every mission's results so
                    // far); their nominal never comes from a guess.
                    nominal_of(bounds_of(program, &s.bounds), 0.0, 1.0).value
                })
        })
        .collect()
}

impl Assembler<'_> {
    /// One `PhasePlan` per phase, predecessors first; the integral variables close the globals
    /// block.
    pub(super) fn phase_plans(
        &mut self,
        mission_tape: &MissionTape,
        times: &Times,
    ) -> Result<(), Diagnostic> {
        for &pid in self.order {
            self.phase_plan(pid, mission_tape, times)?;
        }
        self.vars.end_block();
        Ok(())
    }

    fn phase_plan(
        &mut self,
        pid: PhaseId,
        mission_tape: &MissionTape,
        times: &Times,
    ) -> Result<(), Diagnostic> {
        let program = self.program;
        let phase = &program.phases[pid];
        let model = &program.models[phase.model];
        let node_tau = node_times(program, pid, mission_tape);
        let duration_const = times.duration[pid].as_constant();
        let mut controls = Vec::new();
        let mut knot_specs = Vec::new();
        for (ci, cp) in phase.controls.iter().enumerate() {
            let (grid, spec) = self.control_grid(pid, ci, cp, duration_const)?;
            controls.push(grid);
            knot_specs.push(spec);
        }
        let integrand_ids: Vec<usize> = (0..mission_tape.integrands.len())
            .filter(|&k| mission_tape.integrands[k].0 == pid)
            .collect();
        let integrands: Vec<&Expr> = integrand_ids
            .iter()
            .map(|&k| &mission_tape.integrands[k].1)
            .collect();
        let integral_vars = self.integral_vars(pid, &integrands);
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
            lower::lower_phase_functions(program, pid, &rhs_exprs, &rhs_name_refs, self.library)?;
        let (guess_tape, control_guessed) = self.guess_tape(pid)?;
        self.plan_of_phase[pid] = self.phases.len();
        self.knot_specs.push(knot_specs);
        self.phases.push(PhasePlan {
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
            state_nominal: state_nominals(program, model),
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
        Ok(())
    }

    /// Control `ci` of phase `pid` on its grid after its fixed segments (knots not allocated
    /// yet) and what its knot variables are made from.
    fn control_grid(
        &self,
        pid: PhaseId,
        ci: usize,
        cp: &ir::ControlParam,
        duration_const: Option<f64>,
    ) -> Result<(ControlGrid, KnotSpec), Diagnostic> {
        let program = self.program;
        let phase = &program.phases[pid];
        let c = &program.models[phase.model].controls[cp.control];
        let bounds = bounds_of(program, &c.bounds);
        let fixed = self.fixed_segments(pid, cp, duration_const)?;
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
        let spec = KnotSpec {
            nominal: nominal_of(bounds, 0.0, 1.0),
            label: label(
                &phase.name,
                None,
                c.name.clone(),
                Some(cp.span),
                unit_of(c.dim),
            ),
            phase: pid,
            control: ci,
        };
        let grid = ControlGrid {
            name: c.name.clone(),
            kind,
            fixed,
            knots,
            knot_vars: vec![UNALLOCATED; n_values],
            bounds,
        };
        Ok((grid, spec))
    }

    /// The fixed segments of `cp` as (end τ, value); they need a fixed duration.
    fn fixed_segments(
        &self,
        pid: PhaseId,
        cp: &ir::ControlParam,
        duration_const: Option<f64>,
    ) -> Result<Vec<(f64, f64)>, Diagnostic> {
        let program = self.program;
        let phase = &program.phases[pid];
        let c = &program.models[phase.model].controls[cp.control];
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
        Ok(fixed)
    }

    /// One variable per quadrature of phase `pid`: its integral over the phase.
    fn integral_vars(&mut self, pid: PhaseId, integrands: &[&Expr]) -> Vec<usize> {
        let phase = &self.program.phases[pid];
        integrands
            .iter()
            .enumerate()
            .map(|(k, e)| {
                self.vars.add(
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
                    VarMeaning::Integral {
                        phase: pid,
                        index: k,
                    },
                )
            })
            .collect()
    }

    /// The guessed control laws of phase `pid` (a default value for a control without one)
    /// and which controls have a law.
    fn guess_tape(&self, pid: PhaseId) -> Result<(Function, Vec<bool>), Diagnostic> {
        let program = self.program;
        let phase = &program.phases[pid];
        let model = &program.models[phase.model];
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
        let (guess_tape, _) = lower::lower_phase_functions(
            program,
            pid,
            &guess_refs,
            &guess_name_refs,
            self.library,
        )?;
        Ok((guess_tape, control_guessed))
    }
}
