//! One phase's body: `check_phase` walks the statements (times, `initial`, `final`, `at tau`,
//! `path`, `bounds`, `nodes`, `path_points`, `control`, `guess`, `jump`) in source order, one
//! step per kind of statement, then assembles the phase (default control parametrisations,
//! `end` against `duration`, events in τ order, the link to the predecessor).
//!
//! Diagnostics come out in the order of the statements and, within one, in the order of its
//! parts: the steps must not reorder them (the snapshot tests hold the order).

use super::super::expr::{Ctx, Ty, UnitOf};
use super::super::{suggest, Checker, ModuleId};
use super::{uniform, SetTarget, DEFAULT_NODES};
use crate::diag::{Diagnostic, Span};
use crate::ir::{self, Dim};
use crate::syntax::ast;
use std::collections::HashMap;

/// What does not change while one phase body is checked: the phase, its model and the
/// contexts of its expressions.
struct PhaseScope<'p> {
    module: ModuleId,
    p: &'p ast::PhaseDecl,
    /// The phase has a predecessor (it may not set `start`).
    linked: bool,
    m: ir::Model,
    /// Phase expressions (states, controls, lets, `t`, parameters).
    ctx: Ctx,
    /// Event constraints: `ctx` with phase references.
    event_ctx: Ctx,
    path_ctx: Ctx,
}

/// What the statements collect on the way: the phase being filled, and what is assembled
/// after the last statement.
struct PhaseBody<'p> {
    phase: ir::Phase,
    /// The first `start`, `end`, `duration` line of each.
    time_seen: HashMap<&'static str, Span>,
    final_events: Vec<ir::Event>,
    at_events: Vec<ir::Event>,
    initial: Vec<ir::Constraint>,
    jumps: Vec<&'p ast::Jump>,
    jump_block_span: Option<Span>,
    /// The first `control` line of each control.
    control_lines: HashMap<usize, Span>,
}

/// A phase with nothing checked yet: what a phase whose model does not resolve stays.
fn empty_phase(p: &ast::PhaseDecl, model: Option<ir::ModelId>) -> ir::Phase {
    ir::Phase {
        name: p.name.name.clone(),
        model: model.unwrap_or(0),
        args: Vec::new(),
        start: None,
        end: None,
        duration: None,
        link: None,
        initial_fixed: Vec::new(),
        events: Vec::new(),
        path: Vec::new(),
        node_bounds: Vec::new(),
        nodes: ir::Grid {
            points: uniform(DEFAULT_NODES),
            span: p.name.span,
        },
        path_points: 1,
        controls: Vec::new(),
        guesses: Vec::new(),
        span: p.name.span,
    }
}

impl Checker<'_> {
    pub(super) fn check_phase(
        &mut self,
        module: ModuleId,
        index: usize,
        p: &ast::PhaseDecl,
        pred: Option<(ir::PhaseId, ir::LinkKind, Span)>,
    ) -> ir::Phase {
        let model = self.phase_models[index];
        let mut phase = empty_phase(p, model);
        let Some(model) = model else { return phase };
        phase.args = self.model_use_args(module, model, p);
        let ctx = self.phase_ctx(module, Some(model), "a phase");
        let mut event_ctx = ctx.clone();
        event_ctx.phase_refs = true;
        event_ctx.place = "an event constraint";
        let mut path_ctx = ctx.clone();
        path_ctx.place = "a path constraint";
        let scope = PhaseScope {
            module,
            p,
            linked: pred.is_some(),
            m: self.program.models[model].clone(),
            ctx,
            event_ctx,
            path_ctx,
        };
        let mut body = PhaseBody {
            phase,
            time_seen: HashMap::new(),
            final_events: Vec::new(),
            at_events: Vec::new(),
            initial: Vec::new(),
            jumps: Vec::new(),
            jump_block_span: None,
            control_lines: HashMap::new(),
        };
        for stmt in &p.body {
            self.phase_stmt(&scope, &mut body, stmt);
        }
        self.finish_phase(&scope, body, pred)
    }

    /// One statement of a phase body.
    fn phase_stmt<'p>(
        &mut self,
        scope: &PhaseScope<'p>,
        body: &mut PhaseBody<'p>,
        stmt: &'p ast::PhaseStmt,
    ) {
        match stmt {
            ast::PhaseStmt::Time(t) => self.phase_time(scope, body, t),
            ast::PhaseStmt::Initial(cs, _) => self.phase_initial(scope, body, cs),
            ast::PhaseStmt::Final(cs, span) => {
                let cs = self.constraints(cs, &scope.event_ctx, "a final constraint");
                body.final_events.push(ir::Event {
                    tau: 1.0,
                    constraints: cs,
                    span: *span,
                });
            }
            ast::PhaseStmt::At {
                tau,
                constraints,
                span,
            } => self.phase_at(scope, body, tau, constraints, *span),
            ast::PhaseStmt::Path(cs, _) => {
                let cs = self.constraints(cs, &scope.path_ctx, "a path constraint");
                body.phase.path.extend(cs);
            }
            ast::PhaseStmt::Bounds(cs, _) => {
                let mut bctx = scope.path_ctx.clone();
                bctx.place = "a node bound";
                let cs = self.constraints(cs, &bctx, "a node bound");
                body.phase.node_bounds.extend(cs);
            }
            ast::PhaseStmt::Nodes(g) => {
                if let Some(g) = self.grid(g, "the shooting grid") {
                    body.phase.nodes = g;
                }
            }
            ast::PhaseStmt::PathPoints { n, span } => self.phase_path_points(body, *n, *span),
            ast::PhaseStmt::Control(cp) => self.phase_control(scope, body, cp),
            ast::PhaseStmt::Guess(list) => self.phase_guesses(scope, body, list),
            ast::PhaseStmt::Jump(list, span) => {
                body.jumps.extend(list.iter());
                body.jump_block_span.get_or_insert(*span);
            }
        }
    }

    /// A `start`, `end` or `duration` line.
    fn phase_time(&mut self, scope: &PhaseScope, body: &mut PhaseBody, t: &ast::TimeStmt) {
        let p = scope.p;
        let key = match t.which {
            ast::TimeWhich::Start => "start",
            ast::TimeWhich::End => "end",
            ast::TimeWhich::Duration => "duration",
        };
        if let Some(first) = body.time_seen.get(key) {
            self.report(
                Diagnostic::error(
                    "E0608",
                    format!("`{key}` is given twice in phase `{}`", p.name.name),
                )
                .with_primary(t.span, "given again")
                .with_secondary(*first, "first given here"),
            );
            return;
        }
        body.time_seen.insert(key, t.span);
        if key == "start" && scope.linked {
            self.report(
                Diagnostic::error(
                    "E0608",
                    format!(
                        "phase `{}` starts when its predecessor ends; it cannot set `start`",
                        p.name.name
                    ),
                )
                .with_primary(t.span, "a start time on a linked phase")
                .with_help("remove `start`, or bound the predecessor's end instead"),
            );
            return;
        }
        let mut tctx = scope.ctx.clone();
        tctx.locals.clear();
        tctx.time = false;
        tctx.place = "a phase time";
        let spec = self.time_spec(&t.spec, &tctx, &format!("the {key} time"));
        let phase = &mut body.phase;
        match t.which {
            ast::TimeWhich::Start => phase.start = spec,
            ast::TimeWhich::End => phase.end = spec,
            ast::TimeWhich::Duration => phase.duration = spec,
        }
    }

    /// An `initial` block: fixed values (`x = v`) and constraints.
    fn phase_initial(&mut self, scope: &PhaseScope, body: &mut PhaseBody, cs: &[ast::Constraint]) {
        let m = &scope.m;
        for c in cs {
            if let ast::ConstraintForm::Fix { name, value } = &c.form {
                match m.states.iter().position(|s| s.name == name.name) {
                    Some(i) => {
                        let unit = UnitOf::declared(&m.states[i].unit, m.states[i].dim);
                        let (e, _) = self.expr_in_unit(
                            value,
                            &scope.event_ctx,
                            &unit,
                            ir::UnitSite::InitialValue,
                            &format!("the initial value of `{}`", name.name),
                        );
                        body.phase.initial_fixed.push((i, e));
                    }
                    None => self.not_a_state(name, m, scope.module, SetTarget::Initial),
                }
            } else if let Some(ic) = self.constraint(c, &scope.event_ctx, "an initial constraint") {
                body.initial.push(ic);
            }
        }
    }

    /// An `at tau = ... { ... }` block (an interior event).
    fn phase_at(
        &mut self,
        scope: &PhaseScope,
        body: &mut PhaseBody,
        tau: &ast::Expr,
        constraints: &[ast::Constraint],
        span: Span,
    ) {
        let mut tctx = Ctx::new(scope.module, "`at tau`");
        tctx.params = false;
        let (e, ty) = self.num_expr(tau, &tctx);
        if ty == Ty::Error {
            return;
        }
        self.expect_dim(ty, Dim::NONE, tau.span, "`tau` (normalised time)");
        let v = ir::eval_const(&self.program, &e, &ir::EvalEnv::default());
        let Some(v) = v.filter(|v| (0.0..=1.0).contains(v)) else {
            self.report(
                Diagnostic::error("E0703", "`at tau = ...` needs a constant between 0 and 1")
                    .with_primary(tau.span, "not a normalised time in [0, 1]")
                    .with_help("τ = 0 is the phase start and τ = 1 its end"),
            );
            return;
        };
        let cs = self.constraints(
            constraints,
            &scope.event_ctx,
            "an interior event constraint",
        );
        body.at_events.push(ir::Event {
            tau: v,
            constraints: cs,
            span,
        });
    }

    /// A `path_points` line.
    fn phase_path_points(&mut self, body: &mut PhaseBody, n: u64, span: Span) {
        if n == 0 || n > 1000 {
            self.report(
                Diagnostic::error(
                    "E0703",
                    if n == u64::MAX {
                        "`path_points` needs between 1 and 1000 points, found a number beyond 2^64"
                            .to_string()
                    } else {
                        format!("`path_points` needs between 1 and 1000 points, found {n}")
                    },
                )
                .with_primary(span, "not a usable count"),
            );
        } else {
            body.phase.path_points = n as usize;
        }
    }

    /// A `control` line: the parametrisation of one or more controls.
    fn phase_control(&mut self, scope: &PhaseScope, body: &mut PhaseBody, cp: &ast::ControlParam) {
        let m = &scope.m;
        let kind = match cp.kind.name.as_str() {
            "linear" => Some(ir::ControlKind::Linear),
            "constant" => Some(ir::ControlKind::Constant),
            other => {
                self.report(
                    Diagnostic::error(
                        "E0707",
                        format!("unknown control parametrisation `{other}`"),
                    )
                    .with_primary(cp.kind.span, "expected `linear` or `constant`")
                    .with_help(match suggest::closest(other, ["linear", "constant"].into_iter()) {
                        Some(s) => format!("did you mean `{s}`?"),
                        None => "a control is `linear` (piecewise linear) or `constant` (piecewise constant) between its knots".to_string(),
                    }),
                );
                None
            }
        };
        let grid = self.grid(&cp.grid, "a control grid");
        for c in &cp.controls {
            let Some(ci) = m.controls.iter().position(|x| x.name == c.name) else {
                let names: Vec<&str> = m.controls.iter().map(|x| x.name.as_str()).collect();
                let mut diag = Diagnostic::error(
                    "E0506",
                    format!("`{}` is not a control of model `{}`", c.name, m.name),
                )
                .with_primary(c.span, "not a control");
                if let Some(s) = suggest::closest_or_prefix(&c.name, names.iter().copied()) {
                    diag = diag.with_help(format!("did you mean `{s}`?"));
                } else if !names.is_empty() {
                    let list: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
                    diag = diag.with_help(format!(
                        "the controls of model `{}`: {}",
                        m.name,
                        list.join(", ")
                    ));
                }
                self.report(diag);
                continue;
            };
            if let Some(first) = body.control_lines.get(&ci) {
                self.report(
                    Diagnostic::error(
                        "E0202",
                        format!("control `{}` is parametrised twice", c.name),
                    )
                    .with_primary(c.span, "second `control` line")
                    .with_secondary(*first, "first `control` line"),
                );
                continue;
            }
            body.control_lines.insert(ci, c.span);
            let fixed = self.fixed_segments(scope, cp, ci);
            if let (Some(kind), Some(grid)) = (kind, grid.clone()) {
                body.phase.controls.push(ir::ControlParam {
                    control: ci,
                    fixed,
                    kind,
                    grid,
                    span: cp.span,
                });
            }
        }
    }

    /// The fixed segments (`value` until `until`) of a `control` line, for control `ci`.
    fn fixed_segments(
        &mut self,
        scope: &PhaseScope,
        cp: &ast::ControlParam,
        ci: usize,
    ) -> Vec<ir::FixedSegment> {
        let m = &scope.m;
        let mut fixed = Vec::new();
        for seg in &cp.fixed {
            let mut fctx = scope.ctx.clone();
            fctx.locals.clear();
            fctx.place = "a fixed control segment";
            let unit = UnitOf::declared(&m.controls[ci].unit, m.controls[ci].dim);
            let (value, _) = self.expr_in_unit(
                &seg.value,
                &fctx,
                &unit,
                ir::UnitSite::FixedControlValue,
                "the fixed control value",
            );
            let (until, _) = self.expr_in_unit(
                &seg.until,
                &fctx,
                &UnitOf::seconds(),
                ir::UnitSite::FixedControlUntil,
                "`until` (time since the phase start)",
            );
            fixed.push(ir::FixedSegment {
                value,
                until,
                span: seg.span,
            });
        }
        fixed
    }

    /// A `guess` line: expressions of `t` for states and controls, projected into their
    /// bounds.
    fn phase_guesses(
        &mut self,
        scope: &PhaseScope,
        body: &mut PhaseBody,
        list: &[(ast::Ident, ast::Expr)],
    ) {
        let m = &scope.m;
        let mut gctx = scope.ctx.clone();
        gctx.place = "a guess";
        for (name, value) in list {
            let target = if let Some(i) = m.states.iter().position(|s| s.name == name.name) {
                Some((
                    ir::GuessTarget::State(i),
                    UnitOf::declared(&m.states[i].unit, m.states[i].dim),
                    ir::UnitSite::StateGuess,
                ))
            } else {
                m.controls
                    .iter()
                    .position(|s| s.name == name.name)
                    .map(|i| {
                        (
                            ir::GuessTarget::Control(i),
                            UnitOf::declared(&m.controls[i].unit, m.controls[i].dim),
                            ir::UnitSite::ControlGuess,
                        )
                    })
            };
            match target {
                Some((t, unit, site)) => {
                    let (e, _) = self.expr_in_unit(
                        value,
                        &gctx,
                        &unit,
                        site,
                        &format!("the guess of `{}`", name.name),
                    );
                    let bounds = match t {
                        ir::GuessTarget::State(i) => m.states[i].bounds.clone(),
                        ir::GuessTarget::Control(i) => m.controls[i].bounds.clone(),
                    };
                    let e = match bounds {
                        Some(b) => {
                            self.project_guess(e, &b, &unit.unit, &format!("`{}`", name.name))
                        }
                        None => e,
                    };
                    body.phase.guesses.push(ir::Guess {
                        target: t,
                        value: e,
                        span: name.span,
                    });
                }
                None => self.not_a_state(name, m, scope.module, SetTarget::Guess),
            }
        }
    }

    /// The phase after its last statement: default control parametrisations, `end` against
    /// `duration`, the events in τ order, and the link to the predecessor.
    fn finish_phase(
        &mut self,
        scope: &PhaseScope,
        body: PhaseBody,
        pred: Option<(ir::PhaseId, ir::LinkKind, Span)>,
    ) -> ir::Phase {
        let (p, m) = (scope.p, &scope.m);
        let PhaseBody {
            mut phase,
            time_seen,
            final_events,
            mut at_events,
            initial,
            jumps,
            jump_block_span,
            ..
        } = body;
        // Controls without a `control` line: piecewise constant on the shooting grid.
        for ci in 0..m.controls.len() {
            if !phase.controls.iter().any(|c| c.control == ci) {
                phase.controls.push(ir::ControlParam {
                    control: ci,
                    fixed: Vec::new(),
                    kind: ir::ControlKind::Constant,
                    grid: phase.nodes.clone(),
                    span: phase.nodes.span,
                });
            }
        }
        phase.controls.sort_by_key(|c| c.control);
        if let (Some(_), Some(end)) = (&phase.duration, time_seen.get("end")) {
            self.report(
                Diagnostic::error(
                    "E0608",
                    format!("phase `{}` gives both `end` and `duration`", p.name.name),
                )
                .with_primary(*end, "`end` given")
                .with_secondary(time_seen["duration"], "`duration` given")
                .with_help("give one of them"),
            );
        }
        if !initial.is_empty() {
            phase.events.push(ir::Event {
                tau: 0.0,
                constraints: initial,
                span: p.name.span,
            });
        }
        at_events.sort_by(|a, b| a.tau.total_cmp(&b.tau));
        phase.events.extend(at_events);
        phase.events.extend(final_events);
        // The link to the predecessor: jumps and state mapping.
        match pred {
            None => {
                if let Some(span) = jump_block_span {
                    self.report(
                        Diagnostic::error(
                            "E0609",
                            format!("phase `{}` has no predecessor to jump from", p.name.name),
                        )
                        .with_primary(span, "a jump on a root phase")
                        .with_help("set the start state in `initial { x = ... }` instead"),
                    );
                }
            }
            Some((pid, kind, span)) => {
                phase.link = self.link(scope.module, p, m, pid, kind, span, &jumps);
            }
        }
        phase
    }
}
