//! Lowering: typed IR expressions into the tape's expression graph (functions inlined, lets
//! shared, constants folded by the graph), one tape per model function.
//!
//! A model's right-hand side becomes a tape with the inputs, in this order,
//! `[t, states..., controls..., model args..., mission params...]` (see [`ModelInputs`]) and one
//! output per state derivative. Model arguments are inputs because a phase may bind them to
//! expressions of `t` and the parameters; the transcription evaluates those and passes them.
//!
//! This module reads the IR and writes the graph; it knows nothing of syntax, and it does not
//! evaluate anything itself. Errors (E10xx) are diagnostics on the expression's span.

use crate::builtins::BuiltinLibrary;
use crate::diag::{Diagnostic, Span};
use crate::ir::{self, ExprKind, Local, ModelId, Program};
use crate::tape::{self, Graph, NodeId, Table};
use std::collections::HashMap;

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

/// The right-hand side `der x = f(t, x, u, args, params)` of `model` as a tape, with its input
/// layout. Outputs are named `der_<state>`.
pub fn lower_model_rhs(
    program: &Program,
    model_id: ModelId,
    library: &BuiltinLibrary,
) -> Result<(tape::Tape, ModelInputs), Diagnostic> {
    let model = program.models.get(model_id).ok_or_else(|| {
        Diagnostic::error("E1001", format!("model index {model_id} does not exist"))
    })?;
    let layout = ModelInputs {
        n_states: model.states.len(),
        n_controls: model.controls.len(),
        n_args: model.args.len(),
        n_params: program.params.len(),
    };
    let mut graph = Graph::new(layout.len());
    graph.named_input(layout.time(), "t");
    for (i, s) in model.states.iter().enumerate() {
        graph.named_input(layout.state(i), &s.name);
    }
    for (i, c) in model.controls.iter().enumerate() {
        graph.named_input(layout.control(i), &c.name);
    }
    for (i, a) in model.args.iter().enumerate() {
        graph.named_input(layout.arg(i), &a.name);
    }
    for (i, p) in program.params.iter().enumerate() {
        graph.named_input(layout.param(i), &p.name);
    }
    let mut lowering = Lowering {
        program,
        model,
        layout,
        graph,
        model_lets: vec![None; model.lets.len()],
        tables: HashMap::new(),
        library,
        builtins: HashMap::new(),
    };
    let mut outputs = Vec::with_capacity(model.ders.len());
    for der in &model.ders {
        outputs.push(lowering.expr(der, &mut None)?);
    }
    let names: Vec<String> = model
        .states
        .iter()
        .map(|s| format!("der_{}", s.name))
        .collect();
    let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let tape = tape::compile(&lowering.graph, &outputs)
        .map_err(|e| Diagnostic::error("E1002", format!("internal lowering error: {e}")))?
        .with_output_names(&name_refs);
    Ok((tape, layout))
}

/// The scope of one inlined function call: its arguments and its lets (lowered on first use).
struct FnScope {
    function: usize,
    params: Vec<NodeId>,
    lets: Vec<Option<NodeId>>,
}

struct Lowering<'a> {
    program: &'a Program,
    model: &'a ir::Model,
    layout: ModelInputs,
    graph: Graph,
    model_lets: Vec<Option<NodeId>>,
    tables: HashMap<usize, tape::TableId>,
    library: &'a BuiltinLibrary,
    /// Each Rust builtin is registered in the graph once, on first use.
    builtins: HashMap<&'static str, tape::BuiltinId>,
}

fn unsupported(span: Span, what: &str) -> Diagnostic {
    Diagnostic::error(
        "E1003",
        format!("{what} cannot be used in a model's dynamics"),
    )
    .with_primary(span, "not available here")
}

impl Lowering<'_> {
    fn expr(&mut self, e: &ir::Expr, scope: &mut Option<FnScope>) -> Result<NodeId, Diagnostic> {
        let node = match &e.kind {
            ExprKind::Number(v) => self.graph.constant(*v),
            ExprKind::Const(id) => {
                let c = self
                    .program
                    .consts
                    .get(*id)
                    .ok_or_else(|| unsupported(e.span, "an unknown constant"))?;
                self.graph.constant(c.value)
            }
            ExprKind::Param(id) => self.graph.input(self.layout.param(*id)),
            ExprKind::Time => self.graph.input(self.layout.time()),
            ExprKind::Local(local) => self.local(*local, e.span, scope)?,
            ExprKind::Unary(op, a) => {
                let a = self.expr(a, scope)?;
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
                    let t = self.expr(term, scope)?;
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
                let base = self.expr(a, scope)?;
                let exponent = self.expr(b, scope)?;
                self.graph.set_span(Some(e.span));
                // powf with a constant integer exponent becomes powi in the graph.
                self.graph.powf(base, exponent)
            }
            ExprKind::Compare(op, a, b) => {
                let (a, b) = (self.expr(a, scope)?, self.expr(b, scope)?);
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
                    let x = self.expr(item, scope)?;
                    self.graph.set_span(Some(e.span));
                    acc = Some(match (acc, op) {
                        (None, _) => x,
                        (Some(a), ir::LogicOp::And) => self.graph.and(a, x),
                        (Some(a), ir::LogicOp::Or) => self.graph.or(a, x),
                    });
                }
                acc.ok_or_else(|| unsupported(e.span, "an empty condition"))?
            }
            ExprKind::If(c, a, b) => {
                let (c, a, b) = (
                    self.expr(c, scope)?,
                    self.expr(a, scope)?,
                    self.expr(b, scope)?,
                );
                self.graph.set_span(Some(e.span));
                self.graph.select(c, a, b)
            }
            ExprKind::Call(fn_id, args) => {
                let function = self
                    .program
                    .functions
                    .get(*fn_id)
                    .ok_or_else(|| unsupported(e.span, "an unknown function"))?;
                let mut params = Vec::with_capacity(args.len());
                for a in args {
                    params.push(self.expr(a, scope)?);
                }
                let mut inner = Some(FnScope {
                    function: *fn_id,
                    params,
                    lets: vec![None; function.lets.len()],
                });
                self.expr(&function.body, &mut inner)?
            }
            ExprKind::Builtin(b, args) => {
                let mut x = Vec::with_capacity(args.len());
                for a in args {
                    x.push(self.expr(a, scope)?);
                }
                self.graph.set_span(Some(e.span));
                self.builtin(*b, &x, e.span)?
            }
            ExprKind::Table(id, args) => {
                let mut x = Vec::with_capacity(args.len());
                for a in args {
                    x.push(self.expr(a, scope)?);
                }
                let table = self.table(*id, e.span)?;
                self.graph.set_span(Some(e.span));
                self.graph.lookup(table, &x).map_err(|err| {
                    Diagnostic::error("E1004", format!("table call: {err}"))
                        .with_primary(e.span, "here")
                })?
            }
            _ => return Err(unsupported(e.span, "a phase-level quantity")),
        };
        Ok(node)
    }

    fn local(
        &mut self,
        local: Local,
        span: Span,
        scope: &mut Option<FnScope>,
    ) -> Result<NodeId, Diagnostic> {
        Ok(match local {
            Local::State(i) => self.graph.input(self.layout.state(i)),
            Local::Control(i) => self.graph.input(self.layout.control(i)),
            Local::Arg(i) => self.graph.input(self.layout.arg(i)),
            Local::ModelLet(i) => {
                if let Some(node) = self.model_lets.get(i).copied().flatten() {
                    return Ok(node);
                }
                let value = &self
                    .model
                    .lets
                    .get(i)
                    .ok_or_else(|| unsupported(span, "an unknown let"))?
                    .value;
                let node = self.expr(value, &mut None)?;
                self.model_lets[i] = Some(node);
                node
            }
            Local::FnParam(i) => scope
                .as_ref()
                .and_then(|s| s.params.get(i).copied())
                .ok_or_else(|| unsupported(span, "a function parameter outside its function"))?,
            Local::FnLet(i) => {
                let Some(s) = scope.as_ref() else {
                    return Err(unsupported(span, "a function let outside its function"));
                };
                if let Some(node) = s.lets.get(i).copied().flatten() {
                    return Ok(node);
                }
                let function = s.function;
                let value = &self
                    .program
                    .functions
                    .get(function)
                    .and_then(|f| f.lets.get(i))
                    .ok_or_else(|| unsupported(span, "an unknown function let"))?
                    .value;
                let node = self.expr(value, scope)?;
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
                        let function = self.library.get(name).ok_or_else(|| {
                            Diagnostic::error(
                                "E1006",
                                format!("`{name}` is not available: its data could not be loaded"),
                            )
                            .with_primary(span, "this builtin")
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
            .ok_or_else(|| unsupported(span, "an unknown table"))?;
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
            [x] => Table::new_1d(
                &t.name,
                x.values.clone(),
                t.values.clone(),
                interpolation,
                outside,
            ),
            [x, y] => Table::new_2d(
                &t.name,
                x.values.clone(),
                y.values.clone(),
                t.values.clone(),
                interpolation,
                outside,
            ),
            _ => return Err(unsupported(t.span, "a table with more than two axes")),
        }
        .map_err(|err| {
            Diagnostic::error("E1007", err.to_string()).with_primary(t.span, "this table")
        })?;
        let tid = self.graph.add_table(built);
        self.tables.insert(id, tid);
        Ok(tid)
    }
}
