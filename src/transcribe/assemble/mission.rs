//! The mission-tape stages of the `Assembler`: its items (event constraints with their rows,
//! mission constraints with theirs, the cost, jump values and non-constant `initial` values
//! whose rows the links stage makes), the tape itself, and, last of all, the mission block
//! (the inputs of the tape as affine maps of the variables, local copies when separable) and
//! the finished `Plan`.
//!
//! Owns the mapping from the tape's outputs to rows and the objective; the tape's contents are
//! `lower`'s business.

use super::{constraint_rows, Affine, Assembler, UNALLOCATED};
use crate::diag::Diagnostic;
use crate::ir::{self, eval_const, EvalEnv, Expr, JumpOp, PhaseId};
use crate::lower::{self, MissionItem, MissionTape};
use crate::transcribe::layout::RowKind;
use crate::transcribe::plan::{MissionGroup, Plan};

/// Marks the row of a start item the links stage has not made yet.
const ROW_PENDING: usize = usize::MAX;

/// Where a mission item's value goes.
pub(super) enum Target {
    /// Into `row`, times `weight`.
    Row { row: usize, weight: f64 },
    /// The objective, times `sign` (+1 minimise, -1 maximise).
    Objective { sign: f64 },
}

/// A mission-tape item before lowering: expression, where its plain names are evaluated, name
/// and destination.
pub(super) struct MissionEntry {
    expr: Expr,
    at: Option<(PhaseId, f64)>,
    name: String,
    target: Target,
}

/// A start value (jump or non-constant `initial`) among the mission items: its item, and the
/// phase and state whose link row takes it.
pub(super) struct StartItem {
    item: usize,
    phase: PhaseId,
    state: usize,
}

impl Assembler<'_> {
    /// Event constraints: rows and items, phase by phase, event by event.
    pub(super) fn event_items(&mut self) {
        let program = self.program;
        for &pid in self.order {
            let phase = &program.phases[pid];
            for event in &phase.events {
                let (place, node) = if event.tau == 0.0 {
                    ("initial".to_string(), Some(0))
                } else if event.tau == 1.0 {
                    ("final".to_string(), None)
                } else {
                    (format!("at tau = {}", event.tau), None)
                };
                let default_name = move |k: usize| format!("{place} constraint {}", k + 1);
                for c in constraint_rows(program, self.options, &event.constraints, default_name) {
                    let kind = RowKind::Event { tau: event.tau };
                    let name = c.row.name.clone();
                    let row = c.row.add(&mut self.rows, kind, &phase.name, node, name);
                    self.items.push(MissionEntry {
                        expr: c.expr,
                        at: Some((pid, event.tau)),
                        name: c.row.name,
                        target: Target::Row { row, weight: 1.0 },
                    });
                }
            }
        }
    }

    /// The mission's `constraints`: rows and items.
    pub(super) fn mission_constraint_items(&mut self) {
        let (program, options) = (self.program, self.options);
        let default_name = |k: usize| format!("mission constraint {}", k + 1);
        for c in constraint_rows(program, options, &program.constraints, default_name) {
            let name = c.row.name.clone();
            let row = c.row.add(&mut self.rows, RowKind::Mission, "", None, name);
            self.items.push(MissionEntry {
                expr: c.expr,
                at: None,
                name: c.row.name,
                target: Target::Row { row, weight: 1.0 },
            });
        }
    }

    pub(super) fn objective_item(&mut self) {
        if let Some(obj) = &self.program.objective {
            let sign = match obj.sense {
                ir::Sense::Minimize => 1.0,
                ir::Sense::Maximize => -1.0,
            };
            self.items.push(MissionEntry {
                expr: obj.expr.clone(),
                at: None,
                name: "objective".into(),
                target: Target::Objective { sign },
            });
        }
    }

    /// Links and initial values need node variables; their rows are made by the links stage,
    /// and their non-constant values are mission items whose rows are patched in then
    /// (`patch_start_items`).
    pub(super) fn start_items(&mut self) {
        let program = self.program;
        for &pid in self.order {
            let phase = &program.phases[pid];
            let states = &program.models[phase.model].states;
            for (i, value) in &phase.initial_fixed {
                if eval_const(program, value, &EvalEnv::default()).is_none() {
                    self.start_item(pid, *i);
                    self.items.push(MissionEntry {
                        expr: value.clone(),
                        at: Some((pid, 0.0)),
                        name: format!("initial {}", states[*i].name),
                        target: Target::Row {
                            row: ROW_PENDING,
                            weight: -1.0,
                        },
                    });
                }
            }
            if let Some(link) = &phase.link {
                for jump in &link.jumps {
                    self.start_item(pid, jump.state);
                    let weight = if jump.op == JumpOp::Sub { 1.0 } else { -1.0 };
                    self.items.push(MissionEntry {
                        expr: jump.value.clone(),
                        at: Some((link.predecessor, 1.0)),
                        name: format!("jump of {}", states[jump.state].name),
                        target: Target::Row {
                            row: ROW_PENDING,
                            weight,
                        },
                    });
                }
            }
        }
    }

    /// Records that the next item is the start value of (`phase`, `state`).
    fn start_item(&mut self, phase: PhaseId, state: usize) {
        self.start_items.push(StartItem {
            item: self.items.len(),
            phase,
            state,
        });
    }

    pub(super) fn lower_mission_tape(&self) -> Result<MissionTape, Diagnostic> {
        let items: Vec<MissionItem> = self
            .items
            .iter()
            .map(|e| MissionItem {
                expr: &e.expr,
                at: e.at,
                name: e.name.clone(),
            })
            .collect();
        lower::lower_mission(self.program, &items, self.library)
    }

    /// The start items' rows, now that the links stage has made them.
    pub(super) fn patch_start_items(&mut self) {
        for s in &self.start_items {
            if let Target::Row { row, .. } = &mut self.items[s.item].target {
                *row = self.link_rows[&(s.phase, s.state)];
            }
        }
    }

    /// The mission block: knots no interval uses, and the tape's inputs as affine functions of
    /// the variables (local copies in this block when separable).
    pub(super) fn mission_block(&mut self, tape: &MissionTape) -> Result<Vec<Affine>, Diagnostic> {
        // Local copies keep the Hessian block-diagonal when phases share the globals; a plain
        // NLP (parameters only) has one block anyway, and copies there would only add rows
        // (and repeated active gradients) to the problem.
        if self.phases.is_empty() {
            self.loc.separable = false;
        }
        self.loc.start_block(&self.vars);
        // Knots no interval uses (none for the grids the checker accepts) still get a variable.
        for (phase, specs) in self.phases.iter_mut().zip(&self.knot_specs) {
            for (grid, spec) in phase.controls.iter_mut().zip(specs) {
                for k in 0..grid.knot_vars.len() {
                    if grid.knot_vars[k] == UNALLOCATED {
                        grid.knot_vars[k] = spec.add_knot(grid, k, &mut self.vars);
                    }
                }
            }
        }
        let mut input_affine = Vec::new();
        for input in &tape.inputs {
            let a = super::mission_input_affine(
                input,
                &self.phases,
                &self.plan_of_phase,
                &self.param_vars,
            )?;
            input_affine.push(a.renamed(|v| self.loc.local(&mut self.vars, &mut self.rows, v)));
        }
        self.vars.end_block();
        Ok(input_affine)
    }

    /// The finished plan.
    pub(super) fn finish(self, tape: MissionTape, input_affine: Vec<Affine>) -> Plan {
        let mut mission_rows = Vec::new();
        let mut objective = None;
        for (k, item) in self.items.iter().enumerate() {
            match item.target {
                Target::Row { row, weight } => mission_rows.push((k, row, weight)),
                Target::Objective { sign } => objective = Some((k, sign)),
            }
        }
        Plan {
            vars: self.vars,
            rows: self.rows,
            phases: self.phases,
            plan_of_phase: self.plan_of_phase,
            groups: self.groups,
            mission: MissionGroup {
                tape: tape.tape,
                inputs: tape.inputs,
                input_affine,
                rows: mission_rows,
                objective,
            },
            param_vars: self.param_vars,
            param_names: self.program.params.iter().map(|p| p.name.clone()).collect(),
            separable: self.options.separable,
        }
    }
}
