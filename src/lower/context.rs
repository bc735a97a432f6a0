//! The expression lowering shared by every tape kind: one IR expression into graph nodes at a
//! [`Place`] (which phase point plain names refer to), with user functions inlined, and model
//! lets and phase arguments lowered once per place.
//!
//! Only the leaves differ between tape kinds ([`Layout`]): time, states, controls, model
//! arguments, parameters and the phase values become inputs of the model tape, of a phase
//! point tape, or (created on first use) of the mission tape. This file does not decide what is
//! lowered, in which order, or how outputs are named (the entry points `model.rs`, `point.rs`
//! and `mission.rs` do), and it evaluates nothing.

use super::same::same_expr;
use super::{MissionInput, ModelInputs, PointInputs};
use crate::builtins::BuiltinLibrary;
use crate::diag::{Diagnostic, Span};
use crate::ir::{self, ExprKind, Local, ModelId, PhaseId, PhasePoint, PhaseVar, Program};
use crate::tape::{self, Graph, NodeId};
use std::collections::HashMap;

/// Where the plain names of an expression (states, controls, lets, arguments, `t`) are
/// evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Place {
    /// The one point of a model tape: model arguments are inputs.
    Model(ModelId),
    /// The one point of a phase point tape: model arguments are the phase's expressions.
    Point(PhaseId),
    /// A phase at normalised time tau, in the mission tape.
    PhaseAt(PhaseId, f64),
    /// Mission level (costs, mission constraints, outputs): plain names mean nothing.
    Mission,
}

/// [`Place`] as a hash key; tau by its bit pattern (`-0` taken as `0`), so that places are
/// the same exactly when their tau values are equal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum PlaceKey {
    Model(ModelId),
    Point(PhaseId),
    PhaseAt(PhaseId, u64),
    Mission,
}

pub(crate) fn tau_bits(tau: f64) -> u64 {
    (tau + 0.0).to_bits()
}

impl Place {
    fn key(self) -> PlaceKey {
        match self {
            Place::Model(m) => PlaceKey::Model(m),
            Place::Point(p) => PlaceKey::Point(p),
            Place::PhaseAt(p, tau) => PlaceKey::PhaseAt(p, tau_bits(tau)),
            Place::Mission => PlaceKey::Mission,
        }
    }
}

/// A value lowered once per place and reused: a model let or a phase's model argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Shared {
    Let(usize),
    Arg(usize),
}

/// The mission tape's inputs, created on first use.
#[derive(Debug, Default)]
pub(crate) struct MissionInputs {
    pub inputs: Vec<MissionInput>,
    index: HashMap<InputKey, usize>,
    pub integrands: Vec<(PhaseId, ir::Expr)>,
}

/// [`MissionInput`] as a hash key (tau compared as in [`PlaceKey`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum InputKey {
    Param(usize),
    Time(PhaseId, u64),
    State(PhaseId, u64, usize),
    Control(PhaseId, u64, usize),
    Duration(PhaseId),
    Integral(PhaseId, usize),
}

fn input_key(input: MissionInput) -> InputKey {
    match input {
        MissionInput::Param(k) => InputKey::Param(k),
        MissionInput::Time { phase, tau } => InputKey::Time(phase, tau_bits(tau)),
        MissionInput::State { phase, tau, index } => InputKey::State(phase, tau_bits(tau), index),
        MissionInput::Control { phase, tau, index } => {
            InputKey::Control(phase, tau_bits(tau), index)
        }
        MissionInput::Duration(p) => InputKey::Duration(p),
        MissionInput::Integral { phase, integrand } => InputKey::Integral(phase, integrand),
    }
}

/// `boost.start`, `boost.end`, `boost@0.25`: a phase point in input names.
fn point_name(program: &Program, phase: PhaseId, tau: f64) -> String {
    let name = program.phases.get(phase).map_or("?", |p| p.name.as_str());
    if tau == 0.0 {
        format!("{name}.start")
    } else if tau == 1.0 {
        format!("{name}.end")
    } else {
        format!("{name}@{tau}")
    }
}

fn input_name(program: &Program, input: MissionInput) -> String {
    let model_of = |p: PhaseId| {
        program
            .phases
            .get(p)
            .and_then(|ph| program.models.get(ph.model))
    };
    match input {
        MissionInput::Param(k) => program
            .params
            .get(k)
            .map_or_else(|| format!("param{k}"), |p| p.name.clone()),
        MissionInput::Time { phase, tau } => format!("{}.t", point_name(program, phase, tau)),
        MissionInput::State { phase, tau, index } => {
            let state = model_of(phase).and_then(|m| m.states.get(index));
            let name = state.map_or("?", |s| s.name.as_str());
            format!("{}.{name}", point_name(program, phase, tau))
        }
        MissionInput::Control { phase, tau, index } => {
            let control = model_of(phase).and_then(|m| m.controls.get(index));
            let name = control.map_or("?", |c| c.name.as_str());
            format!("{}.{name}", point_name(program, phase, tau))
        }
        MissionInput::Duration(p) => {
            let name = program.phases.get(p).map_or("?", |ph| ph.name.as_str());
            format!("{name}.duration")
        }
        MissionInput::Integral { phase, integrand } => {
            let name = program.phases.get(phase).map_or("?", |ph| ph.name.as_str());
            format!("{name}.integral#{integrand}")
        }
    }
}

impl MissionInputs {
    /// The node of `input`, created (as the next tape input) the first time it is asked for.
    fn input(&mut self, graph: &mut Graph, program: &Program, input: MissionInput) -> NodeId {
        let key = input_key(input);
        if let Some(&k) = self.index.get(&key) {
            return graph.input(k);
        }
        let k = self.inputs.len();
        self.inputs.push(input);
        self.index.insert(key, k);
        graph.named_input(k, &input_name(program, input))
    }

    /// The integral of `integrand` over `phase`; structurally equal integrands of one phase
    /// (spans ignored) share one input.
    fn integral(
        &mut self,
        graph: &mut Graph,
        program: &Program,
        phase: PhaseId,
        integrand: &ir::Expr,
    ) -> NodeId {
        let k = match self
            .integrands
            .iter()
            .position(|(p, e)| *p == phase && same_expr(e, integrand))
        {
            Some(k) => k,
            None => {
                self.integrands.push((phase, integrand.clone()));
                self.integrands.len() - 1
            }
        };
        self.input(
            graph,
            program,
            MissionInput::Integral {
                phase,
                integrand: k,
            },
        )
    }
}

/// How leaves become inputs in the tape being built.
pub(crate) enum Layout {
    Model(ModelInputs),
    Point(PointInputs),
    Mission(MissionInputs),
}

/// The scope of one inlined function call: its arguments and its lets (lowered on first use).
struct FnScope {
    function: usize,
    params: Vec<NodeId>,
    lets: Vec<Option<NodeId>>,
}

/// One tape being built: the graph, its input layout, and what was already lowered.
pub(crate) struct Lowerer<'a> {
    program: &'a Program,
    graph: Graph,
    pub layout: Layout,
    library: &'a BuiltinLibrary,
    tables: HashMap<usize, tape::TableId>,
    /// Each Rust builtin is registered in the graph once, on first use.
    builtins: HashMap<&'static str, tape::BuiltinId>,
    /// Lets and arguments lowered per place (let chains would otherwise be inlined again at
    /// every use); `None` while one is being lowered, so that a cycle is an error, not a
    /// stack overflow.
    shared: HashMap<(PlaceKey, Shared), Option<NodeId>>,
}

/// An index or place that does not exist: the IR or the caller is inconsistent.
pub(crate) fn missing(what: String) -> Diagnostic {
    Diagnostic::error(
        "E1001",
        format!("internal lowering error: {what} does not exist"),
    )
}

fn missing_at(span: Span, what: String) -> Diagnostic {
    missing(what).with_primary(span, "in this expression")
}

fn internal(span: Span, what: String) -> Diagnostic {
    Diagnostic::error("E1002", format!("internal lowering error: {what}"))
        .with_primary(span, "while lowering this")
}

/// `ascent.end.h`, `ascent.duration`, `ascent.integral(...)`: a phase quantity as written.
fn phase_quantity_text(program: &Program, kind: &ExprKind) -> String {
    let phase_name = |p: PhaseId| program.phases.get(p).map_or("?", |ph| ph.name.as_str());
    match kind {
        ExprKind::PhaseValue { phase, point, var } => {
            let model = program
                .phases
                .get(*phase)
                .and_then(|ph| program.models.get(ph.model));
            let var = match var {
                PhaseVar::State(i) => model.and_then(|m| m.states.get(*i)).map(|s| &s.name),
                PhaseVar::Control(i) => model.and_then(|m| m.controls.get(*i)).map(|c| &c.name),
                PhaseVar::ModelLet(i) => model.and_then(|m| m.lets.get(*i)).map(|l| &l.name),
                PhaseVar::Time => None,
            }
            .map_or("t", String::as_str);
            let point = match point {
                PhasePoint::Start => "start",
                PhasePoint::End => "end",
            };
            format!("`{}.{point}.{var}`", phase_name(*phase))
        }
        ExprKind::PhaseDuration(p) => format!("`{}.duration`", phase_name(*p)),
        ExprKind::PhaseIntegral(p, _) => format!("`{}.integral(...)`", phase_name(*p)),
        _ => "this value".to_string(),
    }
}

impl<'a> Lowerer<'a> {
    pub fn new(
        program: &'a Program,
        library: &'a BuiltinLibrary,
        graph: Graph,
        layout: Layout,
    ) -> Lowerer<'a> {
        Lowerer {
            program,
            graph,
            layout,
            library,
            tables: HashMap::new(),
            builtins: HashMap::new(),
            shared: HashMap::new(),
        }
    }

    /// `e` lowered at `place`.
    pub fn lower(&mut self, e: &ir::Expr, place: Place) -> Result<NodeId, Diagnostic> {
        self.expr(e, place, &mut None)
    }

    /// The tape computing `outputs`, named.
    pub fn compile(
        &self,
        outputs: &[NodeId],
        names: &[&str],
    ) -> Result<tape::Function, Diagnostic> {
        Ok(tape::compile(&self.graph, outputs)
            .map_err(|e| Diagnostic::error("E1002", format!("internal lowering error: {e}")))?
            .with_output_names(names))
    }

    /// The model whose names an expression at `place` uses.
    fn model_at(&self, place: Place) -> Result<&'a ir::Model, Diagnostic> {
        let program = self.program;
        let id = match place {
            Place::Model(m) => m,
            Place::Point(p) | Place::PhaseAt(p, _) => {
                program
                    .phases
                    .get(p)
                    .ok_or_else(|| missing(format!("phase index {p}")))?
                    .model
            }
            Place::Mission => return Err(missing("a model at mission level".into())),
        };
        program
            .models
            .get(id)
            .ok_or_else(|| missing(format!("model index {id}")))
    }

    /// A plain name used at mission level, where no phase point gives it a value.
    fn no_point(&self, span: Span, what: &str) -> Diagnostic {
        Diagnostic::error(
            "E1003",
            format!("{what} has no meaning in a cost, a mission constraint or an output"),
        )
        .with_primary(span, "not at any phase point")
        .with_help("name the phase point: `P.start.x`, `P.end.x`, `P.end.t`")
    }

    /// A phase value, duration or integral where only one phase point is known.
    fn not_a_point_value(&self, e: &ir::Expr) -> Diagnostic {
        let what = phase_quantity_text(self.program, &e.kind);
        let kind = match e.kind {
            ExprKind::PhaseDuration(_) => "a phase duration",
            ExprKind::PhaseIntegral(..) => "a phase integral",
            _ => "a phase value",
        };
        match self.layout {
            Layout::Model(_) => Diagnostic::error(
                "E1003",
                format!("{what} cannot be used in a model's dynamics"),
            )
            .with_primary(e.span, kind),
            _ => Diagnostic::error(
                "E1003",
                format!(
                    "{what} cannot be used here: this expression is evaluated at every point of a phase"
                ),
            )
            .with_primary(e.span, kind)
            .with_help(
                "phase values, durations and integrals are only allowed in event constraints, \
                 costs, mission constraints and outputs, not in dynamics, path constraints, \
                 node bounds, guesses or integrands",
            ),
        }
    }

    fn time(&mut self, place: Place, span: Span) -> Result<NodeId, Diagnostic> {
        let program = self.program;
        match (place, &mut self.layout) {
            (Place::Model(_), Layout::Model(l)) => Ok(self.graph.input(l.time())),
            (Place::Point(_), Layout::Point(l)) => Ok(self.graph.input(l.time())),
            (Place::PhaseAt(phase, tau), Layout::Mission(m)) => {
                Ok(m.input(&mut self.graph, program, MissionInput::Time { phase, tau }))
            }
            (Place::Mission, _) => Err(Diagnostic::error(
                "E1003",
                "absolute time `t` has no meaning in a cost, a mission constraint or an output",
            )
            .with_primary(span, "no phase point here")
            .with_help("write `P.end.t` (or `P.start.t`) for the time at an end of phase `P`")),
            _ => Err(internal(span, format!("a place {place:?} of another tape"))),
        }
    }

    fn param(&mut self, k: usize, span: Span) -> Result<NodeId, Diagnostic> {
        let program = self.program;
        if k >= program.params.len() {
            return Err(missing_at(span, format!("parameter index {k}")));
        }
        Ok(match &mut self.layout {
            Layout::Model(l) => self.graph.input(l.param(k)),
            Layout::Point(l) => self.graph.input(l.param(k)),
            Layout::Mission(m) => m.input(&mut self.graph, program, MissionInput::Param(k)),
        })
    }

    /// A state (`control == false`) or control of the model at `place`.
    fn state_or_control(
        &mut self,
        place: Place,
        index: usize,
        control: bool,
        span: Span,
    ) -> Result<NodeId, Diagnostic> {
        if place == Place::Mission {
            let what = if control {
                "a model's control"
            } else {
                "a model's state"
            };
            return Err(self.no_point(span, what));
        }
        let model = self.model_at(place)?;
        let count = if control {
            model.controls.len()
        } else {
            model.states.len()
        };
        if index >= count {
            let kind = if control { "control" } else { "state" };
            return Err(missing_at(
                span,
                format!("{kind} index {index} of model `{}`", model.name),
            ));
        }
        let program = self.program;
        match (place, &mut self.layout) {
            (Place::Model(_), Layout::Model(l)) => Ok(self.graph.input(if control {
                l.control(index)
            } else {
                l.state(index)
            })),
            (Place::Point(_), Layout::Point(l)) => Ok(self.graph.input(if control {
                l.control(index)
            } else {
                l.state(index)
            })),
            (Place::PhaseAt(phase, tau), Layout::Mission(m)) => {
                let input = if control {
                    MissionInput::Control { phase, tau, index }
                } else {
                    MissionInput::State { phase, tau, index }
                };
                Ok(m.input(&mut self.graph, program, input))
            }
            _ => Err(internal(span, format!("a place {place:?} of another tape"))),
        }
    }

    /// A model argument: an input of a model tape, else the phase's argument expression.
    fn arg(&mut self, place: Place, index: usize, span: Span) -> Result<NodeId, Diagnostic> {
        match (place, &self.layout) {
            (Place::Mission, _) => Err(self.no_point(span, "a model's argument")),
            (Place::Model(m), Layout::Model(l)) => {
                let n_args = self.model_at(place)?.args.len();
                if index >= n_args {
                    return Err(missing_at(
                        span,
                        format!("argument index {index} of model {m}"),
                    ));
                }
                Ok(self.graph.input(l.arg(index)))
            }
            (Place::Point(_), Layout::Point(_)) | (Place::PhaseAt(..), Layout::Mission(_)) => {
                self.shared(place, Shared::Arg(index), span)
            }
            _ => Err(internal(span, format!("a place {place:?} of another tape"))),
        }
    }

    /// A model let or a phase argument at `place`, lowered once.
    fn shared(&mut self, place: Place, what: Shared, span: Span) -> Result<NodeId, Diagnostic> {
        if place == Place::Mission {
            return Err(self.no_point(span, "a model's let"));
        }
        let key = (place.key(), what);
        match self.shared.get(&key) {
            Some(Some(node)) => return Ok(*node),
            Some(None) => {
                return Err(internal(
                    span,
                    "a let or model argument that depends on itself".into(),
                ))
            }
            None => {}
        }
        let program = self.program;
        let value: &'a ir::Expr = match (what, place) {
            (Shared::Let(i), _) => {
                let model = self.model_at(place)?;
                &model
                    .lets
                    .get(i)
                    .ok_or_else(|| {
                        missing_at(span, format!("let index {i} of model `{}`", model.name))
                    })?
                    .value
            }
            (Shared::Arg(i), Place::Point(p) | Place::PhaseAt(p, _)) => program
                .phases
                .get(p)
                .and_then(|ph| ph.args.get(i))
                .ok_or_else(|| missing_at(span, format!("argument {i} of phase index {p}")))?,
            (Shared::Arg(_), _) => {
                return Err(internal(span, "a model argument outside a phase".into()))
            }
        };
        self.shared.insert(key, None);
        let node = self.lower(value, place)?;
        self.shared.insert(key, Some(node));
        Ok(node)
    }

    /// `P.start.x`, `P.end.x`, `P.duration`, `P.integral(e)`: inputs of the mission tape only.
    fn phase_quantity(&mut self, e: &ir::Expr) -> Result<NodeId, Diagnostic> {
        let program = self.program;
        if !matches!(self.layout, Layout::Mission(_)) {
            return Err(self.not_a_point_value(e));
        }
        let check_phase = |p: PhaseId| -> Result<(), Diagnostic> {
            if p < program.phases.len() {
                Ok(())
            } else {
                Err(missing_at(e.span, format!("phase index {p}")))
            }
        };
        match &e.kind {
            ExprKind::PhaseValue { phase, point, var } => {
                check_phase(*phase)?;
                let tau = match point {
                    PhasePoint::Start => 0.0,
                    PhasePoint::End => 1.0,
                };
                let place = Place::PhaseAt(*phase, tau);
                match var {
                    PhaseVar::State(i) => self.state_or_control(place, *i, false, e.span),
                    PhaseVar::Control(i) => self.state_or_control(place, *i, true, e.span),
                    PhaseVar::ModelLet(i) => self.shared(place, Shared::Let(*i), e.span),
                    PhaseVar::Time => self.time(place, e.span),
                }
            }
            ExprKind::PhaseDuration(p) => {
                check_phase(*p)?;
                let Layout::Mission(m) = &mut self.layout else {
                    return Err(self.not_a_point_value(e));
                };
                Ok(m.input(&mut self.graph, program, MissionInput::Duration(*p)))
            }
            ExprKind::PhaseIntegral(p, integrand) => {
                check_phase(*p)?;
                let Layout::Mission(m) = &mut self.layout else {
                    return Err(self.not_a_point_value(e));
                };
                Ok(m.integral(&mut self.graph, program, *p, integrand))
            }
            _ => Err(internal(e.span, "not a phase quantity".into())),
        }
    }

    fn expr(
        &mut self,
        e: &ir::Expr,
        place: Place,
        scope: &mut Option<FnScope>,
    ) -> Result<NodeId, Diagnostic> {
        let node = match &e.kind {
            ExprKind::Number(v) => self.graph.constant(*v),
            ExprKind::Const(id) => {
                let c = self
                    .program
                    .consts
                    .get(*id)
                    .ok_or_else(|| missing_at(e.span, format!("constant index {id}")))?;
                self.graph.constant(c.value)
            }
            ExprKind::Param(id) => self.param(*id, e.span)?,
            ExprKind::Time => self.time(place, e.span)?,
            ExprKind::Local(local) => self.local(*local, place, e.span, scope)?,
            ExprKind::Unary(op, a) => {
                let a = self.expr(a, place, scope)?;
                self.graph.set_span(Some(e.span));
                match op {
                    ir::UnaryOp::Neg => self.graph.neg(a),
                    ir::UnaryOp::Not => self.graph.not(a),
                }
            }
            ExprKind::Sum(terms) | ExprKind::Product(terms) => {
                let is_sum = matches!(e.kind, ExprKind::Sum(_));
                let mut acc: Option<NodeId> = None;
                for (inverted, term) in terms {
                    let t = self.expr(term, place, scope)?;
                    self.graph.set_span(Some(e.span));
                    acc = Some(match (acc, is_sum, *inverted) {
                        (None, true, false) | (None, false, false) => t,
                        (None, true, true) => self.graph.neg(t),
                        (None, false, true) => {
                            let one = self.graph.constant(1.0);
                            self.graph.div(one, t)
                        }
                        (Some(a), true, false) => self.graph.add(a, t),
                        (Some(a), true, true) => self.graph.sub(a, t),
                        (Some(a), false, false) => self.graph.mul(a, t),
                        (Some(a), false, true) => self.graph.div(a, t),
                    });
                }
                match acc {
                    Some(node) => node,
                    None => self.graph.constant(if is_sum { 0.0 } else { 1.0 }),
                }
            }
            ExprKind::Pow(a, b) => {
                let base = self.expr(a, place, scope)?;
                let exponent = self.expr(b, place, scope)?;
                self.graph.set_span(Some(e.span));
                // powf with a constant integer exponent becomes powi in the graph.
                self.graph.powf(base, exponent)
            }
            ExprKind::Compare(op, a, b) => {
                let a = self.expr(a, place, scope)?;
                let b = self.expr(b, place, scope)?;
                self.graph.set_span(Some(e.span));
                match op {
                    ir::CmpOp::Eq => self.graph.eq(a, b),
                    ir::CmpOp::Ne => self.graph.ne(a, b),
                    ir::CmpOp::Lt => self.graph.lt(a, b),
                    ir::CmpOp::Le => self.graph.le(a, b),
                    ir::CmpOp::Gt => self.graph.gt(a, b),
                    ir::CmpOp::Ge => self.graph.ge(a, b),
                }
            }
            ExprKind::Logic(op, items) => {
                let mut acc: Option<NodeId> = None;
                for item in items {
                    let x = self.expr(item, place, scope)?;
                    self.graph.set_span(Some(e.span));
                    acc = Some(match (acc, op) {
                        (None, _) => x,
                        (Some(a), ir::LogicOp::And) => self.graph.and(a, x),
                        (Some(a), ir::LogicOp::Or) => self.graph.or(a, x),
                    });
                }
                acc.ok_or_else(|| internal(e.span, "an empty condition".into()))?
            }
            ExprKind::If(c, a, b) => {
                let c = self.expr(c, place, scope)?;
                let a = self.expr(a, place, scope)?;
                let b = self.expr(b, place, scope)?;
                self.graph.set_span(Some(e.span));
                self.graph.select(c, a, b)
            }
            ExprKind::Call(fn_id, args) => {
                let function = self
                    .program
                    .functions
                    .get(*fn_id)
                    .ok_or_else(|| missing_at(e.span, format!("function index {fn_id}")))?;
                let mut params = Vec::with_capacity(args.len());
                for a in args {
                    params.push(self.expr(a, place, scope)?);
                }
                let mut inner = Some(FnScope {
                    function: *fn_id,
                    params,
                    lets: vec![None; function.lets.len()],
                });
                self.expr(&function.body, place, &mut inner)?
            }
            ExprKind::Builtin(b, args) => {
                let mut x = Vec::with_capacity(args.len());
                for a in args {
                    x.push(self.expr(a, place, scope)?);
                }
                self.graph.set_span(Some(e.span));
                self.builtin(*b, &x, e.span)?
            }
            ExprKind::Table(id, args) => {
                let mut x = Vec::with_capacity(args.len());
                for a in args {
                    x.push(self.expr(a, place, scope)?);
                }
                let table = self.table(*id, e.span)?;
                self.graph.set_span(Some(e.span));
                self.graph.lookup(table, &x).map_err(|err| {
                    Diagnostic::error("E1004", format!("table call: {err}"))
                        .with_primary(e.span, "here")
                })?
            }
            ExprKind::PhaseValue { .. }
            | ExprKind::PhaseDuration(_)
            | ExprKind::PhaseIntegral(..) => self.phase_quantity(e)?,
        };
        Ok(node)
    }

    fn local(
        &mut self,
        local: Local,
        place: Place,
        span: Span,
        scope: &mut Option<FnScope>,
    ) -> Result<NodeId, Diagnostic> {
        Ok(match local {
            Local::State(i) => self.state_or_control(place, i, false, span)?,
            Local::Control(i) => self.state_or_control(place, i, true, span)?,
            Local::Arg(i) => self.arg(place, i, span)?,
            Local::ModelLet(i) => self.shared(place, Shared::Let(i), span)?,
            Local::FnParam(i) => scope
                .as_ref()
                .and_then(|s| s.params.get(i).copied())
                .ok_or_else(|| {
                    internal(span, "a function parameter outside its function".into())
                })?,
            Local::FnLet(i) => {
                let Some(s) = scope.as_ref() else {
                    return Err(internal(span, "a function let outside its function".into()));
                };
                if let Some(node) = s.lets.get(i).copied().flatten() {
                    return Ok(node);
                }
                let program = self.program;
                let value = &program
                    .functions
                    .get(s.function)
                    .and_then(|f| f.lets.get(i))
                    .ok_or_else(|| {
                        missing_at(span, format!("let {i} of function index {}", s.function))
                    })?
                    .value;
                let node = self.expr(value, place, scope)?;
                if let Some(s) = scope.as_mut() {
                    s.lets[i] = Some(node);
                }
                node
            }
        })
    }

    fn builtin(&mut self, b: ir::Builtin, x: &[NodeId], span: Span) -> Result<NodeId, Diagnostic> {
        use ir::Builtin as B;
        let arity = |n: usize| -> Result<(), Diagnostic> {
            if x.len() == n {
                Ok(())
            } else {
                Err(
                    Diagnostic::error("E1005", format!("`{}` takes {n} arguments", b.name()))
                        .with_primary(span, "here"),
                )
            }
        };
        let g = &mut self.graph;
        Ok(match b {
            B::Sqrt
            | B::Exp
            | B::Log
            | B::Sin
            | B::Cos
            | B::Tan
            | B::Asin
            | B::Acos
            | B::Atan
            | B::Abs => {
                arity(1)?;
                match b {
                    B::Sqrt => g.sqrt(x[0]),
                    B::Exp => g.exp(x[0]),
                    B::Log => g.log(x[0]),
                    B::Sin => g.sin(x[0]),
                    B::Cos => g.cos(x[0]),
                    B::Tan => g.tan(x[0]),
                    B::Asin => g.asin(x[0]),
                    B::Acos => g.acos(x[0]),
                    B::Atan => g.atan(x[0]),
                    _ => g.abs(x[0]),
                }
            }
            B::Atan2 | B::Hypot | B::Min | B::Max | B::SmoothAbs => {
                arity(2)?;
                match b {
                    B::Atan2 => g.atan2(x[0], x[1]),
                    B::Hypot => g.hypot(x[0], x[1]),
                    B::Min => g.min(x[0], x[1]),
                    B::Max => g.max(x[0], x[1]),
                    _ => g.smooth_abs(x[0], x[1]),
                }
            }
            B::SmoothMax | B::SmoothMin => {
                arity(3)?;
                if b == B::SmoothMax {
                    g.smooth_max(x[0], x[1], x[2])
                } else {
                    g.smooth_min(x[0], x[1], x[2])
                }
            }
            B::Us76Density
            | B::Us76Pressure
            | B::Us76Temperature
            | B::Us76SoundSpeed
            | B::CoastDistance => {
                let name = b.name();
                let id = match self.builtins.get(name) {
                    Some(&id) => id,
                    None => {
                        let function = self.library.get(name).map_err(|why| {
                            Diagnostic::error(
                                "E1006",
                                format!("`{name}` is not available: its data could not be loaded"),
                            )
                            .with_primary(span, "this builtin")
                            .with_note(why)
                            .with_note("coast_distance needs the field stdlib/data/coast_field.bin")
                        })?;
                        arity(function.n_args())?;
                        let id = self.graph.add_builtin(function);
                        self.builtins.insert(name, id);
                        id
                    }
                };
                self.graph.call(id, x).map_err(|e| {
                    Diagnostic::error("E1002", format!("internal lowering error: {e}"))
                        .with_primary(span, "in this call")
                })?
            }
        })
    }

    fn table(&mut self, id: usize, span: Span) -> Result<tape::TableId, Diagnostic> {
        if let Some(&t) = self.tables.get(&id) {
            return Ok(t);
        }
        let t = self
            .program
            .tables
            .get(id)
            .ok_or_else(|| missing_at(span, format!("table index {id}")))?;
        let interpolation = match t.method {
            ir::Interpolation::Linear => tape::Interpolation::Linear,
            ir::Interpolation::Pchip => tape::Interpolation::Pchip,
            ir::Interpolation::Spline => tape::Interpolation::Spline,
        };
        let outside = match t.outside {
            ir::Outside::Clamp => tape::Outside::Clamp,
            ir::Outside::Extrapolate => tape::Outside::Extrapolate,
            ir::Outside::Strict => tape::Outside::Strict,
        };
        let built = match t.axes.as_slice() {
            [x] => tape::Table::new_1d(
                &t.name,
                x.values.clone(),
                t.values.clone(),
                interpolation,
                outside,
            ),
            [x, y] => tape::Table::new_2d(
                &t.name,
                x.values.clone(),
                y.values.clone(),
                t.values.clone(),
                interpolation,
                outside,
            ),
            _ => {
                return Err(Diagnostic::error(
                    "E1007",
                    format!("table `{}` has more than two axes", t.name),
                )
                .with_primary(t.span, "this table")
                .with_secondary(span, "called here"))
            }
        }
        .map_err(|err| {
            Diagnostic::error("E1007", err.to_string()).with_primary(t.span, "this table")
        })?;
        let tid = self.graph.add_table(built);
        self.tables.insert(id, tid);
        Ok(tid)
    }
}
