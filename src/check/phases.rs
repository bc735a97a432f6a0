//! Phases and the phase graph: model instantiation, times, events, path constraints,
//! grids, control parametrisations, guesses, links (`after`, `branch`) with jumps and state
//! mapping, and the graph checks (unknown targets, cycles, two predecessors or successors,
//! time bounds that cannot be met). One phase's body, statement by statement, is in
//! `phases/body.rs`; constraints (of phases and of the mission) in `phases/constraints.rs`.

mod body;
mod constraints;

use super::expr::{Ctx, UnitOf};
use super::{suggest, Checker, ModuleId, Symbol};
use crate::diag::{Diagnostic, Span};
use crate::ir;
use crate::syntax::ast;
use std::collections::HashMap;

/// Shooting intervals of a phase without a `nodes` line.
pub const DEFAULT_NODES: usize = 20;

fn uniform(n: usize) -> Vec<f64> {
    (0..=n).map(|k| k as f64 / n as f64).collect()
}

/// What sets a model variable in a phase: the targets of E0506.
#[derive(Clone, Copy, Debug)]
pub(crate) enum SetTarget {
    Guess,
    Initial,
    Jump,
}

impl Checker<'_> {
    /// Resolves the model of every phase (before any phase body is checked, so that
    /// `P.end.x` works in any order).
    pub(crate) fn resolve_phase_models(&mut self, module: ModuleId, phases: &[&ast::PhaseDecl]) {
        self.phase_models = vec![None; phases.len()];
        for (i, p) in phases.iter().enumerate() {
            let path = &p.model;
            let first = &path.parts[0];
            let sym = match self.modules[module].scope.get(&first.name).map(|(s, _)| *s) {
                Some(Symbol::Module(m)) if path.parts.len() == 2 => self.modules[m]
                    .exports
                    .get(&path.parts[1].name)
                    .map(|(s, _)| *s),
                Some(s) if path.parts.len() == 1 => Some(s),
                _ => None,
            };
            match sym {
                Some(Symbol::Model(m)) => self.phase_models[i] = Some(m),
                Some(other) => self.report(
                    Diagnostic::error(
                        "E0402",
                        format!("`{}` is {}, not a model", first.name, other.kind_name()),
                    )
                    .with_primary(path.span, "not a model"),
                ),
                None => {
                    let models: Vec<String> = self.modules[module]
                        .scope
                        .iter()
                        .filter(|(_, (s, _))| matches!(s, Symbol::Model(_)))
                        .map(|(n, _)| n.clone())
                        .collect();
                    let mut diag = Diagnostic::error(
                        "E0201",
                        format!(
                            "cannot find model `{}`",
                            path.parts
                                .iter()
                                .map(|p| p.name.as_str())
                                .collect::<Vec<_>>()
                                .join(".")
                        ),
                    )
                    .with_primary(path.span, "not found");
                    if let Some(s) =
                        suggest::closest(&first.name, models.iter().map(String::as_str))
                    {
                        diag = diag.with_help(format!("did you mean `{s}`?"));
                    }
                    self.report(diag);
                }
            }
        }
    }

    /// The predecessor of each phase, checking the graph's shape.
    fn resolve_links(
        &mut self,
        phases: &[&ast::PhaseDecl],
    ) -> Vec<Option<(ir::PhaseId, ir::LinkKind, Span)>> {
        // A name defined twice (E0202, reported already) means its first phase: links to it
        // then add no follow-on errors (a cycle through the second definition).
        let mut index: HashMap<&str, usize> = HashMap::new();
        for (i, p) in phases.iter().enumerate() {
            index.entry(p.name.name.as_str()).or_insert(i);
        }
        let names: Vec<&str> = phases.iter().map(|p| p.name.name.as_str()).collect();
        let mut preds = vec![None; phases.len()];
        let mut after_successor: HashMap<usize, Span> = HashMap::new();
        for (i, p) in phases.iter().enumerate() {
            match &p.link {
                ast::Link::None => {}
                ast::Link::After(list) => {
                    if list.len() > 1 {
                        self.report(
                            Diagnostic::error(
                                "E0603",
                                format!("phase `{}` has {} predecessors", p.name.name, list.len()),
                            )
                            .with_primary(list[1].span, "a second predecessor")
                            .with_secondary(list[0].span, "the first predecessor")
                            .with_help(
                                "a phase starts from exactly one phase; the graph is a tree",
                            ),
                        );
                    }
                    let target = &list[0];
                    match index.get(target.name.as_str()) {
                        Some(&j) => {
                            if let Some(first) = after_successor.get(&j) {
                                self.report(
                                    Diagnostic::error("E0604", format!("phase `{}` has two `after` successors", target.name))
                                        .with_primary(target.span, "second phase after it")
                                        .with_secondary(*first, "first phase after it")
                                        .with_help("one chain continues with `after`; others start with `branch NAME: MODEL from P.end`"),
                                );
                            } else {
                                after_successor.insert(j, target.span);
                            }
                            preds[i] = Some((j, ir::LinkKind::After, target.span));
                        }
                        None => {
                            let mut diag = Diagnostic::error(
                                "E0601",
                                format!("`after {}`: no phase `{}`", target.name, target.name),
                            )
                            .with_primary(target.span, "unknown phase");
                            if let Some(s) = suggest::closest(&target.name, names.iter().copied()) {
                                diag = diag.with_help(format!("did you mean `{s}`?"));
                            }
                            self.report(diag);
                        }
                    }
                }
                ast::Link::Branch(path) => {
                    let ok_shape = path.parts.len() == 2 && path.parts[1].name == "end";
                    if !ok_shape {
                        self.report(
                            Diagnostic::error(
                                "E0605",
                                "a branch starts from the end of a phase: `from P.end`",
                            )
                            .with_primary(path.span, "expected `P.end`"),
                        );
                        continue;
                    }
                    let target = &path.parts[0];
                    match index.get(target.name.as_str()) {
                        Some(&j) => preds[i] = Some((j, ir::LinkKind::Branch, target.span)),
                        None => {
                            let mut diag = Diagnostic::error(
                                "E0605",
                                format!(
                                    "branch `{}` starts from a missing phase `{}`",
                                    p.name.name, target.name
                                ),
                            )
                            .with_primary(target.span, "unknown phase");
                            if let Some(s) = suggest::closest(&target.name, names.iter().copied()) {
                                diag = diag.with_help(format!("did you mean `{s}`?"));
                            }
                            self.report(diag);
                        }
                    }
                }
            }
        }
        // Cycles: walk up from every phase; a walk longer than the phase count loops. A
        // phase defined twice is not walked from: only the first of the names is linked to.
        let mut in_cycle = vec![false; phases.len()];
        for start in (0..phases.len()).filter(|&i| index.get(names[i]) == Some(&i)) {
            let mut cur = start;
            let mut steps = 0;
            while let Some((p, _, _)) = preds[cur] {
                cur = p;
                steps += 1;
                if cur == start {
                    if !in_cycle[start] {
                        let mut members = vec![start];
                        let mut c = preds[start].map(|x| x.0);
                        while let Some(m) = c {
                            if m == start {
                                break;
                            }
                            members.push(m);
                            c = preds[m].map(|x| x.0);
                        }
                        for &m in &members {
                            in_cycle[m] = true;
                        }
                        let chain: Vec<&str> = members.iter().rev().map(|&m| names[m]).collect();
                        let span = preds[start].map_or(phases[start].name.span, |x| x.2);
                        self.report(
                            Diagnostic::error("E0602", format!("the phase graph has a cycle: {} -> {}", chain.join(" -> "), names[members[members.len() - 1]]))
                                .with_primary(span, "this link closes the cycle")
                                .with_help("every chain of phases must start at a root phase (one without `after`)"),
                        );
                    }
                    break;
                }
                if steps > phases.len() {
                    break;
                }
            }
        }
        for (i, c) in in_cycle.iter().enumerate() {
            if *c {
                preds[i] = None;
            }
        }
        preds
    }

    /// Checks every phase of the mission into `program.phases`.
    pub(crate) fn check_phases(&mut self, module: ModuleId, phases: &[&ast::PhaseDecl]) {
        let preds = self.resolve_links(phases);
        for (i, p) in phases.iter().enumerate() {
            self.constraint_scope = i;
            let phase = self.check_phase(module, i, p, preds[i]);
            self.program.phases.push(phase);
        }
        self.check_times(phases);
        self.constraint_scope = usize::MAX;
    }

    fn phase_ctx(&self, module: ModuleId, model: Option<ir::ModelId>, place: &'static str) -> Ctx {
        let mut ctx = Ctx::new(module, place);
        if let Some(m) = model {
            ctx.locals = self.model_locals(m);
        }
        ctx.model = model;
        ctx.time = true;
        ctx.params = true;
        ctx
    }

    fn time_spec(&mut self, spec: &ast::TimeSpec, ctx: &Ctx, what: &str) -> Option<ir::TimeSpec> {
        let unit = UnitOf::seconds();
        Some(match spec {
            ast::TimeSpec::Fixed(e) => ir::TimeSpec::Fixed(
                self.expr_in_unit(e, ctx, &unit, ir::UnitSite::PhaseTime, what)
                    .0,
            ),
            ast::TimeSpec::Bounded { bounds, guess } => {
                let b = self.bounds(bounds, ctx, &unit, ir::UnitSite::PhaseTimeBound, what)?;
                let g = guess.as_ref().map(|g| {
                    self.expr_in_unit(g, ctx, &unit, ir::UnitSite::PhaseTimeGuess, what)
                        .0
                });
                let g = g.map(|g| self.project_guess(g, &b, &unit.unit, what));
                ir::TimeSpec::Bounded {
                    bounds: b,
                    guess: g,
                }
            }
            ast::TimeSpec::Free { guess } => ir::TimeSpec::Free {
                guess: self
                    .expr_in_unit(guess, ctx, &unit, ir::UnitSite::PhaseTimeGuess, what)
                    .0,
            },
        })
    }

    /// A constant guess outside its constant bounds is projected onto the nearer bound, as
    /// IPOPT projects its starting point, with W0702 naming the value the solve starts from
    /// (in the declared unit). Anything else is returned as it is.
    pub(crate) fn project_guess(
        &mut self,
        guess: ir::Expr,
        bounds: &ir::Bounds,
        unit: &ir::DeclaredUnit,
        what: &str,
    ) -> ir::Expr {
        let env = ir::EvalEnv::default();
        let g = ir::eval_const(&self.program, &guess, &env);
        let lo = ir::eval_const(&self.program, &bounds.lower, &env);
        let hi = ir::eval_const(&self.program, &bounds.upper, &env);
        let (Some(g), Some(lo), Some(hi)) = (g, lo, hi) else {
            return guess;
        };
        if (lo..=hi).contains(&g) {
            return guess;
        }
        let projected = g.clamp(lo, hi);
        let shown = |v: f64| {
            let v = v / unit.factor;
            if unit.text.is_empty() {
                format!("{v}")
            } else {
                format!("{v} [{}]", unit.text)
            }
        };
        self.report(
            Diagnostic::warning(
                "W0702",
                format!(
                    "the guess of {what} is outside its bounds: the solve starts from {}",
                    shown(projected)
                ),
            )
            .with_primary(guess.span, format!("the guess, {}", shown(g)))
            .with_secondary(bounds.span, "the bounds")
            .with_note("the guess is projected onto the nearer bound")
            .with_help("choose a guess between the bounds to start elsewhere"),
        );
        ir::Expr {
            kind: ir::ExprKind::Number(projected),
            ..guess
        }
    }

    fn grid(&mut self, grid: &ast::Grid, what: &str) -> Option<ir::Grid> {
        match grid {
            ast::Grid::Count { n, span } => {
                if *n == 0 || *n > 1_000_000 {
                    self.report(
                        Diagnostic::error(
                            "E0703",
                            if *n == u64::MAX {
                                // The parser saturates counts that do not fit in 64 bits.
                                format!("{what} needs between 1 and 1000000 intervals, found a number beyond 2^64")
                            } else {
                                format!("{what} needs between 1 and 1000000 intervals, found {n}")
                            },
                        )
                        .with_primary(*span, "not a usable count"),
                    );
                    return None;
                }
                Some(ir::Grid {
                    points: uniform(*n as usize),
                    span: *span,
                })
            }
            ast::Grid::Points { points, span } => {
                let starts = points.first() == Some(&0.0);
                let ends = points.last() == Some(&1.0);
                let increasing = points.windows(2).all(|w| w[1] > w[0]);
                if points.len() < 2 || !starts || !ends || !increasing {
                    self.report(
                        Diagnostic::error(
                            "E0703",
                            format!("{what} must increase strictly from 0 to 1"),
                        )
                        .with_primary(
                            *span,
                            if !increasing {
                                "not strictly increasing"
                            } else if !starts {
                                "does not start at 0"
                            } else {
                                "does not end at 1"
                            },
                        )
                        .with_help(
                            "grids are in normalised time τ ∈ [0, 1], e.g. `[0, 0.1, 0.5, 1]`",
                        ),
                    );
                    return None;
                }
                Some(ir::Grid {
                    points: points.clone(),
                    span: *span,
                })
            }
        }
    }

    /// E0506: `name` is set by `target` (a guess, an `initial` fixing, a jump) but is not
    /// what the target sets; the message says what the name is (a let, a constant...).
    pub(crate) fn not_a_state(
        &mut self,
        name: &ast::Ident,
        m: &ir::Model,
        module: ModuleId,
        target: SetTarget,
    ) {
        let (action, sets, with_controls) = match target {
            SetTarget::Guess => ("a guess", "sets a state or a control", true),
            SetTarget::Initial => ("`initial`", "fixes a state (`x = v`)", false),
            SetTarget::Jump => ("a jump", "sets a state", false),
        };
        let of_model = |what: &str| format!("{what} of model `{}`", m.name);
        let n = &name.name;
        let what = if m.controls.iter().any(|c| c.name == *n) {
            Some(of_model("a control"))
        } else if m.lets.iter().any(|l| l.name == *n) {
            Some(of_model("a let"))
        } else if m.args.iter().any(|a| a.name == *n) {
            Some(of_model("an argument"))
        } else {
            self.modules[module]
                .scope
                .get(&name.name)
                .map(|(sym, _)| sym.kind_name().to_string())
        };
        let message = match &what {
            Some(what) => format!("`{}` is {what}; {action} {sets}", name.name),
            None => format!(
                "model `{}` has no state{} `{}`; {action} {sets}",
                m.name,
                if with_controls { " or control" } else { "" },
                name.name
            ),
        };
        let label = match &what {
            Some(what) => what.split(" of model").next().unwrap_or("").to_string(),
            None => "not in the model".to_string(),
        };
        let names: Vec<&str> = m
            .states
            .iter()
            .map(|s| s.name.as_str())
            .chain(
                m.controls
                    .iter()
                    .filter(|_| with_controls)
                    .map(|c| c.name.as_str()),
            )
            .collect();
        let mut diag = Diagnostic::error("E0506", message).with_primary(name.span, label);
        // A variable of the model is no typo: say what to write instead.
        let of_the_model = what.as_ref().is_some_and(|w| w.contains(" of model "));
        let is_control = m.controls.iter().any(|c| c.name == name.name);
        let suggestion = (!of_the_model)
            .then(|| suggest::closest_or_prefix(&name.name, names.iter().copied()))
            .flatten();
        if let (SetTarget::Initial, true) = (target, is_control) {
            diag = diag.with_help(format!(
                "a control's value at the start is a constraint: `{} == ...`",
                name.name
            ));
        } else if let Some(s) = suggestion {
            diag = diag.with_help(format!("did you mean `{s}`?"));
        } else if !names.is_empty() {
            let list: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
            diag = diag.with_help(format!(
                "the {} of model `{}`: {}",
                if with_controls {
                    "states and controls"
                } else {
                    "states"
                },
                m.name,
                list.join(", ")
            ));
        }
        self.report(diag);
    }

    /// Model arguments of a phase, in the model's order, defaults filled in.
    fn model_use_args(
        &mut self,
        module: ModuleId,
        model: ir::ModelId,
        p: &ast::PhaseDecl,
    ) -> Vec<ir::Expr> {
        let m = self.program.models[model].clone();
        let mut ctx = Ctx::new(module, "a model argument");
        ctx.time = true;
        ctx.params = true;
        ctx.forbidden = m
            .states
            .iter()
            .map(|s| (s.name.clone(), "a state"))
            .chain(m.controls.iter().map(|c| (c.name.clone(), "a control")))
            .collect();
        let mut given: Vec<Option<ir::Expr>> = vec![None; m.args.len()];
        let mut positional = 0;
        for a in &p.args {
            let idx = match &a.name {
                Some(n) => match m.args.iter().position(|x| x.name == n.name) {
                    Some(i) => i,
                    None => {
                        let names: Vec<&str> = m.args.iter().map(|x| x.name.as_str()).collect();
                        let mut diag = Diagnostic::error(
                            "E0504",
                            format!("model `{}` has no argument `{}`", m.name, n.name),
                        )
                        .with_primary(n.span, "unknown argument");
                        if let Some(s) = suggest::closest(&n.name, names.into_iter()) {
                            diag = diag.with_help(format!("did you mean `{s}`?"));
                        } else if !m.args.is_empty() {
                            diag = diag.with_help(format!(
                                "its arguments are: {}",
                                m.args
                                    .iter()
                                    .map(|x| x.name.as_str())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ));
                        }
                        self.report(diag);
                        continue;
                    }
                },
                None => {
                    positional += 1;
                    if positional > m.args.len() {
                        self.report(
                            Diagnostic::error(
                                "E0504",
                                format!("model `{}` takes {} argument(s)", m.name, m.args.len()),
                            )
                            .with_primary(a.value.span, "one argument too many"),
                        );
                        continue;
                    }
                    positional - 1
                }
            };
            if given[idx].is_some() {
                self.report(
                    Diagnostic::error(
                        "E0504",
                        format!("argument `{}` is given twice", m.args[idx].name),
                    )
                    .with_primary(a.value.span, "given again"),
                );
                continue;
            }
            let unit = UnitOf::declared(&m.args[idx].unit, m.args[idx].dim);
            let (e, _) = self.expr_in_unit(
                &a.value,
                &ctx,
                &unit,
                ir::UnitSite::ModelArgument,
                &format!("argument `{}`", m.args[idx].name),
            );
            given[idx] = Some(e);
        }
        let mut out = Vec::new();
        for (i, g) in given.into_iter().enumerate() {
            match g.or_else(|| m.args[i].default.clone()) {
                Some(e) => out.push(e),
                None => {
                    self.report(
                        Diagnostic::error(
                            "E0504",
                            format!(
                                "phase `{}` does not give argument `{}` of model `{}`",
                                p.name.name, m.args[i].name, m.name
                            ),
                        )
                        .with_primary(p.args_span, "missing argument")
                        .with_secondary(m.args[i].span, "declared here without a default")
                        .with_help(format!("write `{}({} = ...)`", m.name, m.args[i].name)),
                    );
                    out.push(super::expr::error_expr(p.args_span).0);
                }
            }
        }
        out
    }

    #[allow(clippy::too_many_arguments)]
    fn link(
        &mut self,
        module: ModuleId,
        p: &ast::PhaseDecl,
        m: &ir::Model,
        pred: ir::PhaseId,
        kind: ir::LinkKind,
        span: Span,
        jumps: &[&ast::Jump],
    ) -> Option<ir::Link> {
        let pred_model = self.phase_models[pred]?;
        let pm = self.program.models[pred_model].clone();
        // Right-hand sides of jumps see the predecessor's end values.
        let mut ctx = Ctx::new(module, "a jump");
        ctx.locals = self.model_locals(pred_model);
        ctx.time = true;
        ctx.params = true;
        let mut ir_jumps = Vec::new();
        let mut set_states = vec![false; m.states.len()];
        for j in jumps {
            let Some(si) = m.states.iter().position(|s| s.name == j.name.name) else {
                self.not_a_state(&j.name, m, module, SetTarget::Jump);
                continue;
            };
            if j.op != ast::JumpOp::Set && !pm.states.iter().any(|s| s.name == j.name.name) {
                self.report(
                    Diagnostic::error(
                        "E0606",
                        format!(
                            "`{} {}=` needs `{}` in the predecessor's model `{}`",
                            j.name.name,
                            if j.op == ast::JumpOp::Add { "+" } else { "-" },
                            j.name.name,
                            pm.name
                        ),
                    )
                    .with_primary(j.span, "no such state before the jump")
                    .with_help(format!("set it with `{} = ...`", j.name.name)),
                );
                continue;
            }
            let unit = UnitOf::declared(&m.states[si].unit, m.states[si].dim);
            let (value, _) = self.expr_in_unit(
                &j.value,
                &ctx,
                &unit,
                ir::UnitSite::Jump,
                &format!("the jump of `{}`", j.name.name),
            );
            set_states[si] = true;
            let op = match j.op {
                ast::JumpOp::Set => ir::JumpOp::Set,
                ast::JumpOp::Add => ir::JumpOp::Add,
                ast::JumpOp::Sub => ir::JumpOp::Sub,
            };
            ir_jumps.push(ir::Jump {
                state: si,
                op,
                value,
                span: j.span,
            });
        }
        // Only states no jump touches are continuous: a `+=` / `-=` state starts from its
        // jump (the predecessor's value changed), so that each start state has one rule.
        let mut continuous = Vec::new();
        for (si, s) in m.states.iter().enumerate() {
            let jumped = ir_jumps
                .iter()
                .any(|j| j.state == si && j.op == ir::JumpOp::Set);
            if jumped {
                continue;
            }
            match pm.states.iter().position(|x| x.name == s.name) {
                Some(pi) => {
                    if pm.states[pi].dim != s.dim {
                        self.report(
                            Diagnostic::error(
                                "E0606",
                                format!(
                                    "state `{}` is {} in `{}` but {} in `{}`",
                                    s.name,
                                    pm.states[pi].dim.describe(),
                                    pm.name,
                                    s.dim.describe(),
                                    m.name
                                ),
                            )
                            .with_primary(p.name.span, "cannot be continuous across this link")
                            .with_secondary(s.span, "here")
                            .with_secondary(pm.states[pi].span, "and here")
                            .with_help(format!("set it in `jump {{ {} = ... }}`", s.name)),
                        );
                        continue;
                    }
                    if !set_states[si] {
                        continuous.push((si, pi));
                    }
                }
                None if !set_states[si] => {
                    self.report(
                        Diagnostic::error(
                            "E0606",
                            format!(
                                "state `{}` of model `{}` has no counterpart in `{}`",
                                s.name, m.name, pm.name
                            ),
                        )
                        .with_primary(
                            p.name.span,
                            format!("`{}` is not set at the start of this phase", s.name),
                        )
                        .with_secondary(s.span, "the state")
                        .with_help(format!(
                            "set it in the phase: `jump {{ {} = ... }}`",
                            s.name
                        )),
                    );
                }
                None => {}
            }
        }
        Some(ir::Link {
            predecessor: pred,
            kind,
            continuous,
            jumps: ir_jumps,
            span,
        })
    }

    /// Start and end time intervals along the graph: reports times that cannot be met.
    fn check_times(&mut self, phases: &[&ast::PhaseDecl]) {
        let order = self.program.phase_order();
        let n = self.program.phases.len();
        let mut end_range: Vec<Option<(f64, f64)>> = vec![None; n];
        let env = ir::EvalEnv::default();
        let range = |this: &Self, spec: &Option<ir::TimeSpec>| -> Option<(f64, f64, Span)> {
            match spec.as_ref()? {
                ir::TimeSpec::Fixed(e) => {
                    let v = ir::eval_const(&this.program, e, &env)?;
                    Some((v, v, e.span))
                }
                ir::TimeSpec::Bounded { bounds, .. } => Some((
                    ir::eval_const(&this.program, &bounds.lower, &env)?,
                    ir::eval_const(&this.program, &bounds.upper, &env)?,
                    bounds.span,
                )),
                ir::TimeSpec::Free { .. } => None,
            }
        };
        for &i in &order {
            let ph = &self.program.phases[i];
            let start = match &ph.link {
                Some(l) => {
                    end_range[l.predecessor].map(|(a, b)| (a, b, phases[l.predecessor].name.span))
                }
                None => range(self, &ph.start).or(Some((0.0, 0.0, ph.span))),
            };
            let Some((s_lo, s_hi, s_span)) = start else {
                continue;
            };
            let dur = range(self, &ph.duration);
            if let Some((d_lo, _, d_span)) = dur {
                if d_lo < 0.0 {
                    self.report(
                        Diagnostic::error(
                            "E0607",
                            format!("phase `{}` has a negative duration", ph.name),
                        )
                        .with_primary(d_span, "durations are positive"),
                    );
                    continue;
                }
            }
            let mut end = (s_lo, f64::INFINITY);
            if let Some((d_lo, d_hi, _)) = dur {
                end = (s_lo + d_lo, s_hi + d_hi);
            }
            if let Some((e_lo, e_hi, e_span)) = range(self, &ph.end) {
                if e_hi <= s_lo {
                    let what = if ph.link.is_some() {
                        "its predecessor ends"
                    } else {
                        "it starts"
                    };
                    self.report(
                        Diagnostic::error("E0607", format!("phase `{}` must end after it starts, but its end time cannot be met", ph.name))
                            .with_primary(e_span, format!("ends at the latest at {e_hi} s"))
                            .with_secondary(s_span, format!("{what} at the earliest at {s_lo} s"))
                            .with_help("widen the end-time bounds or shorten the earlier phases"),
                    );
                    continue;
                }
                end = (end.0.max(e_lo), end.1.min(e_hi));
            }
            end_range[i] = Some(end);
        }
    }
}
