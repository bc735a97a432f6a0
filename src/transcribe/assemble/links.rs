//! The links stages of the `Assembler`: the rows that tie a phase's first node to its
//! non-constant `initial` values and to its predecessor's last node (continuity and jumps,
//! E1104), the start values the guess simulation applies (`StartValues`, their own small
//! mission tape), and the `duration >= 0` rows of durations that are not plain variables.
//!
//! Makes rows only (no variables); runs after every phase has its node variables.

use super::{label, unit_of, Assembler};
use crate::diag::Diagnostic;
use crate::ir::{eval_const, EvalEnv, Expr, JumpOp, Link, PhaseId};
use crate::lower::{self, MissionItem};
use crate::transcribe::layout::{RowKind, VarMeaning};
use crate::transcribe::plan::{StartRule, StartValues};

/// A start value to evaluate for the guess: its expression, where its plain names are
/// evaluated, and its name on the start-value tape.
struct StartExpr<'a> {
    expr: &'a Expr,
    at: Option<(PhaseId, f64)>,
    name: String,
}

impl Assembler<'_> {
    /// Link and initial-value rows, predecessors first.
    pub(super) fn links(&mut self) -> Result<(), Diagnostic> {
        let program = self.program;
        for &pid in self.order {
            self.initial_rows(pid);
            if let Some(link) = &program.phases[pid].link {
                self.link_rows(pid, link)?;
            }
        }
        Ok(())
    }

    /// `x_0 = value` for each non-constant `initial` value of phase `pid` (its value comes
    /// from the mission tape).
    fn initial_rows(&mut self, pid: PhaseId) {
        let program = self.program;
        let phase = &program.phases[pid];
        let model = &program.models[phase.model];
        let p = &self.phases[self.plan_of_phase[pid]];
        let s0 = p.node_var[0];
        for (i, value) in &phase.initial_fixed {
            if eval_const(program, value, &EvalEnv::default()).is_none() {
                let row = self.rows.add(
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
                self.rows.add_linear(row, s0 + i, 1.0);
                self.link_rows.insert((pid, *i), row);
            }
        }
    }

    /// The start of phase `pid` from its predecessor's end: continuous states, then jumps.
    fn link_rows(&mut self, pid: PhaseId, link: &Link) -> Result<(), Diagnostic> {
        let program = self.program;
        let model = &program.models[program.phases[pid].model];
        let p = &self.phases[self.plan_of_phase[pid]];
        let s0 = p.node_var[0];
        let pred = &self.phases[self.plan_of_phase[link.predecessor]];
        let pred_model = &program.models[program.phases[link.predecessor].model];
        let s_n = pred.node_var[pred.node_var.len() - 1];
        for (si, pi) in continuous_states(link) {
            let row = self.rows.add(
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
            self.rows.add_linear(row, s0 + si, 1.0);
            self.rows.add_linear(row, s_n + pi, -1.0);
        }
        for jump in &link.jumps {
            let row = self.rows.add(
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
            self.rows.add_linear(row, s0 + jump.state, 1.0);
            if jump.op != JumpOp::Set {
                let name = &model.states[jump.state].name;
                let Some(pi) = pred_model.states.iter().position(|s| &s.name == name) else {
                    return Err(super::error(
                        "E1104",
                        jump.span,
                        format!(
                            "`{name}` has no value at the end of `{}` to change",
                            pred.name
                        ),
                        "use `=` to set it",
                    ));
                };
                self.rows.add_linear(row, s_n + pi, -1.0);
            }
            self.link_rows.insert((pid, jump.state), row);
        }
        Ok(())
    }

    /// Every phase's start rules for the guess: the states continuous from its predecessor,
    /// and the start-value tape of its jumps and non-constant `initial` values.
    pub(super) fn start_values(&mut self) -> Result<(), Diagnostic> {
        for &pid in self.order {
            self.start_values_of(pid)?;
        }
        Ok(())
    }

    fn start_values_of(&mut self, pid: PhaseId) -> Result<(), Diagnostic> {
        let program = self.program;
        let phase = &program.phases[pid];
        let model = &program.models[phase.model];
        let mut exprs: Vec<StartExpr> = Vec::with_capacity(4);
        let mut rules = Vec::new();
        for (i, value) in &phase.initial_fixed {
            if eval_const(program, value, &EvalEnv::default()).is_none() {
                exprs.push(StartExpr {
                    expr: value,
                    at: Some((pid, 0.0)),
                    name: format!("initial_{}", model.states[*i].name),
                });
                rules.push(StartRule::Set(*i));
            }
        }
        let mut continuous = Vec::new();
        if let Some(link) = &phase.link {
            let pred = &self.phases[self.plan_of_phase[link.predecessor]];
            let pred_model = &program.models[program.phases[link.predecessor].model];
            let s_n = pred.node_var[pred.node_var.len() - 1];
            for (si, pi) in continuous_states(link) {
                continuous.push((si, s_n + pi));
            }
            for jump in &link.jumps {
                let name = &model.states[jump.state].name;
                let pi = pred_model
                    .states
                    .iter()
                    .position(|s| &s.name == name)
                    .unwrap_or(0);
                exprs.push(StartExpr {
                    expr: &jump.value,
                    at: Some((link.predecessor, 1.0)),
                    name: format!("jump_{name}"),
                });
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
                .map(|e| MissionItem {
                    expr: e.expr,
                    at: e.at,
                    name: e.name.clone(),
                })
                .collect();
            let t = lower::lower_mission(program, &items, self.library)?;
            Some(StartValues {
                tape: t.tape,
                inputs: t.inputs,
                rules,
            })
        };
        let plan = &mut self.phases[self.plan_of_phase[pid]];
        plan.start_continuous = continuous;
        plan.start_values = start_values;
        Ok(())
    }

    /// Durations must not be negative where they are not a phase's duration variable (whose
    /// lower bound is at least 0).
    pub(super) fn duration_rows(&mut self) {
        for p in &self.phases {
            let duration_var = VarMeaning::Duration { phase: p.phase };
            if p.duration.as_constant().is_none() && self.vars.find(duration_var).is_none() {
                let row = self.rows.add(
                    RowKind::Time,
                    (0.0, f64::INFINITY),
                    None,
                    label(
                        &p.name,
                        None,
                        "duration >= 0".into(),
                        Some(self.program.phases[p.phase].span),
                        "s".into(),
                    ),
                );
                for &(v, w) in &p.duration.terms {
                    self.rows.add_linear(row, v, w);
                }
                self.rows.constant[row] += p.duration.constant;
            }
        }
    }
}

/// The (state, predecessor state) pairs that carry over a link unchanged. The checker lists
/// every state of the same name; a jumped one follows its jump instead.
fn continuous_states(link: &Link) -> impl Iterator<Item = (usize, usize)> + '_ {
    link.continuous
        .iter()
        .copied()
        .filter(|(si, _)| !link.jumps.iter().any(|j| j.state == *si))
}
