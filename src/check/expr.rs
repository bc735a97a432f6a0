//! Expressions: name resolution and dimensional analysis of one AST expression into an IR
//! expression. `Ty::Error` marks an expression already reported, so one mistake gives one
//! diagnostic; `Ty::Zero` is the unit-less literal `0`, which fits any dimension.
//!
//! Recursion follows only real nesting (bounded by the parser's nesting guard): sums,
//! products and logic chains are n-ary and handled by loops.
//!
//! This file dispatches on the kind of expression and resolves names; the operators are in
//! `expr/operators.rs`, calls (functions, tables, built-ins, phase integrals) in
//! `expr/calls.rs`.

mod calls;
mod operators;

use super::{builtins, suggest, Checker, ModuleId, Symbol};
use crate::diag::{Diagnostic, Span};
use crate::ir::{self, Dim, ExprKind, Local};
use crate::syntax::ast;

/// The type of a checked expression.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Ty {
    Num(Dim),
    /// The literal `0` without a unit: compatible with every dimension.
    Zero,
    Bool,
    /// Already reported.
    Error,
}

impl Ty {
    pub fn describe(self) -> String {
        match self {
            Ty::Num(d) => d.describe(),
            Ty::Zero => "zero".to_string(),
            Ty::Bool => "a condition".to_string(),
            Ty::Error => "unknown".to_string(),
        }
    }

    /// Whether a value of this type may stand where `dim` is expected.
    pub fn fits(self, dim: Dim) -> bool {
        match self {
            Ty::Num(d) => d == dim,
            Ty::Zero | Ty::Error => true,
            Ty::Bool => false,
        }
    }

    pub fn dim(self) -> Dim {
        match self {
            Ty::Num(d) => d,
            _ => Dim::NONE,
        }
    }
}

/// A local name: function parameter, model state, etc.
#[derive(Clone, Debug)]
pub(crate) struct LocalName {
    pub name: String,
    pub local: Local,
    pub dim: Dim,
}

/// What names mean and what is allowed where an expression sits.
#[derive(Clone, Debug)]
pub(crate) struct Ctx {
    pub module: ModuleId,
    pub locals: Vec<LocalName>,
    /// `t` (mission time) is available.
    pub time: bool,
    /// Mission parameters may be used.
    pub params: bool,
    /// `P.start.x`, `P.end.x`, `P.duration`, `P.integral(e)` may be used.
    pub phase_refs: bool,
    /// `inf` may be used (bounds).
    pub inf: bool,
    /// Names that exist but may not be used here, with the reason (E0505).
    pub forbidden: Vec<(String, &'static str)>,
    /// What is being checked, for messages: "a constant", "a model argument".
    pub place: &'static str,
    /// The model whose states and controls the locals are (in a phase or its blocks).
    pub model: Option<ir::ModelId>,
    /// Locals whose definition failed (a let with an error): their uses are errors already
    /// reported, not dimensionless values that would add errors of their own.
    pub failed: Vec<Local>,
    /// Lets defined further down (not yet in scope), to say so when one is used too early.
    pub later: Vec<(String, Span)>,
}

impl Ctx {
    pub fn new(module: ModuleId, place: &'static str) -> Ctx {
        Ctx {
            module,
            locals: Vec::new(),
            time: false,
            params: false,
            phase_refs: false,
            inf: false,
            forbidden: Vec::new(),
            place,
            model: None,
            failed: Vec::new(),
            later: Vec::new(),
        }
    }

    pub fn with_inf(&self) -> Ctx {
        Ctx {
            inf: true,
            ..self.clone()
        }
    }
}

fn ir_expr(kind: ExprKind, ty: Ty, span: Span) -> ir::Expr {
    ir::Expr {
        kind,
        dim: ty.dim(),
        span,
    }
}

pub(crate) fn error_expr(span: Span) -> (ir::Expr, Ty) {
    (ir_expr(ExprKind::Number(0.0), Ty::Error, span), Ty::Error)
}

/// A plain number (or `inf`), possibly negated: what a declared unit applies to.
pub(crate) fn plain_number(e: &ast::Expr) -> Option<f64> {
    match &e.kind {
        ast::ExprKind::Number { value, unit: None } => Some(*value),
        ast::ExprKind::Name(p) if p.parts.len() == 1 && p.parts[0].name == "inf" => {
            Some(f64::INFINITY)
        }
        ast::ExprKind::Unary {
            op: ast::UnaryOp::Neg,
            operand,
        } => plain_number(operand).map(|v| -v),
        _ => None,
    }
}

/// A declared unit with its dimension: what [`Checker::expr_in_unit`] applies to a plain
/// number.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct UnitOf {
    pub unit: ir::DeclaredUnit,
    pub dim: Dim,
}

impl UnitOf {
    /// Seconds: phase times, `until`, time limits.
    pub fn seconds() -> UnitOf {
        UnitOf {
            unit: ir::DeclaredUnit {
                text: "s".into(),
                factor: 1.0,
            },
            dim: Dim::TIME,
        }
    }

    /// The declared unit of a state, control, model argument or parameter.
    pub fn declared(unit: &ir::DeclaredUnit, dim: Dim) -> UnitOf {
        UnitOf {
            unit: unit.clone(),
            dim,
        }
    }
}

/// True when `e` is built of numbers written without a unit only (`2 * 45`, `90 - 10`), but
/// is not itself a plain number: no declared unit applies to it, and in a unit that is a
/// dimensionless factor (`deg`) it could mean either.
fn unitless_literals_only(e: &ast::Expr) -> bool {
    match &e.kind {
        ast::ExprKind::Number { unit, .. } => unit.is_none(),
        ast::ExprKind::Unary { operand, .. } => unitless_literals_only(operand),
        ast::ExprKind::Sum(terms) => terms.iter().all(|t| unitless_literals_only(&t.expr)),
        ast::ExprKind::Product(factors) => factors.iter().all(|f| unitless_literals_only(&f.expr)),
        ast::ExprKind::Pow { base, exponent } => {
            unitless_literals_only(base) && unitless_literals_only(exponent)
        }
        _ => false,
    }
}

impl Checker<'_> {
    /// The declared unit of a quantity that a constraint bounds by a plain number: a
    /// parameter, a state or control of the context's model, `P.start.x` / `P.end.x`
    /// (possibly negated). `None` for anything else (an expression is in SI).
    pub(crate) fn declared_unit_of(&self, e: &ir::Expr, ctx: &Ctx) -> Option<ir::DeclaredUnit> {
        let of_model = |model: ir::ModelId, var: Local| {
            let m = self.program.models.get(model)?;
            match var {
                Local::State(i) => m.states.get(i).map(|s| s.unit.clone()),
                Local::Control(i) => m.controls.get(i).map(|c| c.unit.clone()),
                _ => None,
            }
        };
        match &e.kind {
            ExprKind::Param(p) => self.program.params.get(*p).map(|p| p.unit.clone()),
            ExprKind::Local(l) => of_model(ctx.model?, *l),
            ExprKind::PhaseValue { phase, var, .. } => {
                let model = self.phase_models.get(*phase).copied().flatten()?;
                match var {
                    ir::PhaseVar::State(i) => of_model(model, Local::State(*i)),
                    ir::PhaseVar::Control(i) => of_model(model, Local::Control(*i)),
                    _ => None,
                }
            }
            ExprKind::Unary(ir::UnaryOp::Neg, inner) => self.declared_unit_of(inner, ctx),
            _ => None,
        }
    }

    /// E0309 when a constraint bounds a quantity declared in a dimensionless unit with a
    /// factor (`state gamma [deg]`) by a plain number other than 0: `gamma <= 30` could mean
    /// degrees or radians. `parts` are the constraint's sides, as written and as checked.
    pub(crate) fn ambiguous_plain_bound(
        &mut self,
        parts: &[(&ast::Expr, &ir::Expr)],
        ctx: &Ctx,
        what: &str,
    ) -> bool {
        let declared = parts.iter().find_map(|(a, e)| {
            let u = self.declared_unit_of(e, ctx)?;
            (e.dim == Dim::NONE && u.factor != 1.0).then_some((a.span, u))
        });
        let Some((quantity, unit)) = declared else {
            return false;
        };
        let Some((number, v)) = parts.iter().find_map(|(a, _)| {
            plain_number(a)
                .filter(|v| *v != 0.0 && v.is_finite())
                .map(|v| (a.span, v))
        }) else {
            return false;
        };
        self.report(
            Diagnostic::error(
                "E0309",
                format!(
                    "ambiguous number: {what} bounds a quantity declared in `[{}]` by a number without a unit",
                    unit.text
                ),
            )
            .with_primary(number, "degrees or radians?")
            .with_secondary(quantity, format!("declared in `[{}]`", unit.text))
            .with_help(format!(
                "write the unit: `{v} [{}]` (or `{v} [rad]`)",
                unit.text
            )),
        );
        true
    }

    /// Checks an expression where a value of a declared unit is expected (`[kg]` on a state:
    /// its bounds, nominal, guess). A plain number is taken in that unit (and recorded in
    /// `program.plain_numbers` with its site); anything else must have the unit's dimension.
    /// In a dimensionless unit with a factor (`deg`), an expression of unitless numbers
    /// (`2 * 45`) could be degrees or radians: E0309.
    pub(crate) fn expr_in_unit(
        &mut self,
        e: &ast::Expr,
        ctx: &Ctx,
        unit: &UnitOf,
        site: ir::UnitSite,
        what: &str,
    ) -> (ir::Expr, Ty) {
        if let Some(v) = plain_number(e) {
            if v.is_infinite() && !ctx.inf {
                return self.expr(e, ctx);
            }
            let si = v * unit.unit.factor;
            self.program.plain_numbers.push(ir::PlainNumber {
                site,
                written: v,
                si,
                unit: unit.unit.text.clone(),
                span: e.span,
            });
            return (
                ir_expr(ExprKind::Number(si), Ty::Num(unit.dim), e.span),
                Ty::Num(unit.dim),
            );
        }
        if unit.dim == Dim::NONE && unit.unit.factor != 1.0 && unitless_literals_only(e) {
            let (ie, _) = self.expr(e, ctx);
            let value = ir::eval_const(&self.program, &ie, &ir::EvalEnv::default());
            let u = &unit.unit.text;
            let help = match value {
                Some(v) => format!(
                    "write one number, `{v}` (taken in {u}), or give the unit: `{v} [{u}]`, `{v} [rad]`"
                ),
                None => format!("give the numbers a unit, e.g. `[{u}]` or `[rad]`"),
            };
            self.report(
                Diagnostic::error(
                    "E0309",
                    format!(
                        "ambiguous number: {what} is declared in `[{u}]`, but only a plain number takes that unit"
                    ),
                )
                .with_primary(e.span, "an expression of numbers without a unit")
                .with_help(help),
            );
            return error_expr(e.span);
        }
        let (ie, ty) = self.expr(e, ctx);
        self.expect_dim(ty, unit.dim, e.span, what);
        (ie, ty)
    }

    /// Reports E0307 unless `ty` fits `dim`.
    pub(crate) fn expect_dim(&mut self, ty: Ty, dim: Dim, span: Span, what: &str) -> bool {
        if ty == Ty::Bool {
            self.report(
                Diagnostic::error("E0308", format!("{what} must be a number, not a condition"))
                    .with_primary(span, "this is a condition"),
            );
            return false;
        }
        if ty.fits(dim) {
            return true;
        }
        self.report(
            Diagnostic::error(
                "E0307",
                format!(
                    "dimension mismatch: {what} is {}, found {}",
                    dim.describe(),
                    ty.describe()
                ),
            )
            .with_primary(span, format!("this is {}", ty.describe()))
            .with_help(format!("express it in a unit of `{dim}`")),
        );
        false
    }

    /// Checks a number-valued expression (not a condition).
    pub(crate) fn num_expr(&mut self, e: &ast::Expr, ctx: &Ctx) -> (ir::Expr, Ty) {
        let (ie, ty) = self.expr(e, ctx);
        if ty == Ty::Bool {
            self.report(
                Diagnostic::error("E0308", "expected a number, found a condition")
                    .with_primary(e.span, "this is a condition")
                    .with_help("comparisons only appear in `if` conditions and in constraints"),
            );
            return error_expr(e.span);
        }
        (ie, ty)
    }

    /// Checks an expression; a constant operation whose value is not finite although its
    /// operands are (`0/0`, `1e308 * 10`, `log(0)`, `sqrt(-1)`, `f(0)` with `f(x) = 1/x`) is
    /// E0213 and becomes an error expression, so it is reported once, where it arises.
    pub(crate) fn expr(&mut self, e: &ast::Expr, ctx: &Ctx) -> (ir::Expr, Ty) {
        let (ie, ty) = self.expr_unfolded(e, ctx);
        if ty == Ty::Error || ty == Ty::Bool {
            return (ie, ty);
        }
        let operands: Vec<&ir::Expr> = match &ie.kind {
            ExprKind::Unary(_, a) => vec![a],
            ExprKind::Sum(t) | ExprKind::Product(t) => t.iter().map(|(_, x)| x).collect(),
            ExprKind::Pow(a, b) => vec![a, b],
            ExprKind::Call(_, args) | ExprKind::Builtin(_, args) => args.iter().collect(),
            _ => return (ie, ty),
        };
        let env = ir::EvalEnv::default();
        let Some(v) = ir::eval_const_raw(&self.program, &ie, &env) else {
            return (ie, ty);
        };
        let operands_finite = operands
            .iter()
            .all(|o| ir::eval_const_raw(&self.program, o, &env).is_some_and(f64::is_finite));
        if v.is_nan() || (v.is_infinite() && operands_finite) {
            let what = if v.is_nan() {
                "this evaluates to NaN (not a number)".to_string()
            } else {
                format!("this evaluates to {v}")
            };
            self.report(
                Diagnostic::error("E0213", "constant expression is not a finite number")
                    .with_primary(e.span, what)
                    .with_help("an overflow, a division by zero, a logarithm of 0 or a square root of a negative number has no value; check the expression"),
            );
            return error_expr(e.span);
        }
        (ie, ty)
    }

    fn expr_unfolded(&mut self, e: &ast::Expr, ctx: &Ctx) -> (ir::Expr, Ty) {
        let span = e.span;
        match &e.kind {
            ast::ExprKind::Error => error_expr(span),
            ast::ExprKind::Number { value, unit } => self.number(*value, unit.as_ref(), span),
            ast::ExprKind::Name(path) => self.name(path, ctx),
            ast::ExprKind::Call { callee, args } => self.call(callee, args, span, ctx),
            ast::ExprKind::Unary { op, operand } => self.unary(*op, operand, span, ctx),
            ast::ExprKind::Sum(terms) => self.sum(terms, span, ctx),
            ast::ExprKind::Product(factors) => self.product(factors, span, ctx),
            ast::ExprKind::Pow { base, exponent } => self.pow(base, exponent, span, ctx),
            ast::ExprKind::Compare { op, lhs, rhs } => self.compare(*op, lhs, rhs, span, ctx),
            ast::ExprKind::Logic { op, operands } => self.logic(*op, operands, span, ctx),
            ast::ExprKind::If {
                cond,
                then_branch,
                else_branch,
            } => self.if_expr(cond, then_branch, else_branch, span, ctx),
        }
    }

    /// Reports E0301 with a label on each side.
    pub(crate) fn mismatch(
        &mut self,
        message: &str,
        first: (Span, Ty),
        second: (Span, Ty),
        help: &str,
    ) {
        self.report(
            Diagnostic::error("E0301", format!("dimension mismatch: {message}"))
                .with_primary(second.0, format!("this is {}", second.1.describe()))
                .with_secondary(first.0, format!("this is {}", first.1.describe()))
                .with_help(help.to_string()),
        );
    }

    fn unresolved(&mut self, name: &ast::Ident, ctx: &Ctx, extra: &[&str]) {
        let mut candidates: Vec<String> = ctx.locals.iter().map(|l| l.name.clone()).collect();
        candidates.extend(self.modules[ctx.module].scope.keys().cloned());
        candidates.extend(extra.iter().map(|s| s.to_string()));
        if ctx.time {
            candidates.push("t".into());
        }
        let mut diag = Diagnostic::error(
            "E0201",
            format!("cannot find `{}` in this scope", name.name),
        )
        .with_primary(name.span, "not found");
        if let Some((_, at)) = ctx.later.iter().find(|(n, _)| *n == name.name) {
            self.report(
                diag.with_secondary(*at, "defined here, further down")
                    .with_help(format!(
                        "lets are defined in order: move `let {}` above its first use",
                        name.name
                    )),
            );
            return;
        }
        // A typo of any name; failing that, an abbreviation or extension of a local name
        // (`mass` for the state `m`), with the states and controls in scope listed.
        let locals = ctx
            .locals
            .iter()
            .map(|l| l.name.as_str())
            .chain(ctx.time.then_some("t"));
        if let Some(s) = suggest::closest(&name.name, candidates.iter().map(String::as_str)) {
            diag = diag.with_help(format!("did you mean `{s}`?"));
        } else {
            if let Some(note) = variables_in_scope(ctx) {
                diag = diag.with_note(note);
            }
            if let Some(s) = suggest::closest_or_prefix(&name.name, locals) {
                diag = diag.with_help(format!("did you mean `{s}`?"));
            }
        }
        self.report(diag);
    }

    fn name(&mut self, path: &ast::NamePath, ctx: &Ctx) -> (ir::Expr, Ty) {
        let span = path.span;
        let first = &path.parts[0];
        if path.parts.len() == 1 {
            if let Some(l) = ctx.locals.iter().rev().find(|l| l.name == first.name) {
                if ctx.failed.contains(&l.local) {
                    return error_expr(span);
                }
                let ty = Ty::Num(l.dim);
                return (ir_expr(ExprKind::Local(l.local), ty, span), ty);
            }
            if let Some((_, why)) = ctx.forbidden.iter().find(|(n, _)| *n == first.name) {
                self.report(
                    Diagnostic::error(
                        "E0505",
                        format!("`{}` cannot be used in {}", first.name, ctx.place),
                    )
                    .with_primary(span, why.to_string())
                    .with_help("model arguments may depend on constants, parameters and `t` only"),
                );
                return error_expr(span);
            }
        }
        let symbol = self.modules[ctx.module]
            .scope
            .get(&first.name)
            .map(|(s, _)| *s);
        match symbol {
            None if path.parts.len() == 1 => match first.name.as_str() {
                "t" if ctx.time => (
                    ir_expr(ExprKind::Time, Ty::Num(Dim::TIME), span),
                    Ty::Num(Dim::TIME),
                ),
                "t" => {
                    self.report(
                        Diagnostic::error("E0209", format!("time `t` is not available in {}", ctx.place))
                            .with_primary(span, "no time here")
                            .with_help("`t` exists inside models and phases; use `P.end.t` for a phase's end time"),
                    );
                    error_expr(span)
                }
                "pi" => (
                    ir_expr(
                        ExprKind::Number(std::f64::consts::PI),
                        Ty::Num(Dim::NONE),
                        span,
                    ),
                    Ty::Num(Dim::NONE),
                ),
                "inf" if ctx.inf => (
                    ir_expr(ExprKind::Number(f64::INFINITY), Ty::Zero, span),
                    Ty::Zero,
                ),
                "inf" => {
                    self.report(
                        Diagnostic::error("E0210", "`inf` is only allowed as a bound")
                            .with_primary(span, "not a bound")
                            .with_help("use `inf` in an interval such as `in [0, inf]`"),
                    );
                    error_expr(span)
                }
                _ if builtins::lookup(&first.name).is_some() => {
                    self.report(
                        Diagnostic::error(
                            "E0402",
                            format!("`{}` is a function; call it with arguments", first.name),
                        )
                        .with_primary(span, "a function used as a value"),
                    );
                    error_expr(span)
                }
                _ => {
                    self.unresolved(first, ctx, &["pi"]);
                    error_expr(span)
                }
            },
            None => {
                self.unresolved(first, ctx, &[]);
                error_expr(span)
            }
            Some(Symbol::Module(m)) => {
                if path.parts.len() != 2 {
                    return self.bad_path(path, "`module.name`");
                }
                let member = &path.parts[1];
                match self.modules[m].exports.get(&member.name).map(|(s, _)| *s) {
                    Some(sym) => self.symbol_value(sym, member, span, ctx),
                    None => {
                        let names: Vec<String> = self.modules[m].exports.keys().cloned().collect();
                        let mut diag = Diagnostic::error(
                            "E0206",
                            format!("`{}` is not defined in `{}`", member.name, first.name),
                        )
                        .with_primary(member.span, "not found in that module");
                        if let Some(s) =
                            suggest::closest(&member.name, names.iter().map(String::as_str))
                        {
                            diag = diag.with_help(format!("did you mean `{s}`?"));
                        }
                        self.report(diag);
                        error_expr(span)
                    }
                }
            }
            Some(Symbol::Phase(p)) => self.phase_ref(p, path, ctx),
            Some(sym) => {
                if path.parts.len() != 1 {
                    return self.bad_path(path, "a plain name");
                }
                self.symbol_value(sym, first, span, ctx)
            }
        }
    }

    fn bad_path(&mut self, path: &ast::NamePath, expected: &str) -> (ir::Expr, Ty) {
        self.report(
            Diagnostic::error(
                "E0209",
                format!("`{}` cannot be used with a `.` here", path.parts[0].name),
            )
            .with_primary(path.span, format!("expected {expected}")),
        );
        error_expr(path.span)
    }

    fn symbol_value(
        &mut self,
        sym: Symbol,
        name: &ast::Ident,
        span: Span,
        ctx: &Ctx,
    ) -> (ir::Expr, Ty) {
        match sym {
            Symbol::Const(c) => {
                if !self.ensure_const(c) {
                    return error_expr(span);
                }
                let ty = Ty::Num(self.program.consts[c].dim);
                (ir_expr(ExprKind::Const(c), ty, span), ty)
            }
            Symbol::Param(p) if ctx.params => {
                let ty = Ty::Num(self.program.params[p].dim);
                (ir_expr(ExprKind::Param(p), ty, span), ty)
            }
            Symbol::Param(_) => {
                self.report(
                    Diagnostic::error("E0209", format!("parameter `{}` cannot be used in {}", name.name, ctx.place))
                        .with_primary(span, "a mission parameter")
                        .with_help("parameters are decision variables; constants, tables and grids must be known when compiling"),
                );
                error_expr(span)
            }
            other => {
                self.report(
                    Diagnostic::error(
                        "E0402",
                        format!("`{}` is {}, not a value", name.name, other.kind_name()),
                    )
                    .with_primary(span, format!("{} used as a value", other.kind_name()))
                    .with_help(match other {
                        Symbol::Fn(_) | Symbol::Table(_) => "call it with arguments: `name(x)`",
                        _ => "use a constant, a parameter, a state or another value here",
                    }),
                );
                error_expr(span)
            }
        }
    }

    /// `P.start.x`, `P.end.x`, `P.duration`.
    fn phase_ref(&mut self, phase: ir::PhaseId, path: &ast::NamePath, ctx: &Ctx) -> (ir::Expr, Ty) {
        let span = path.span;
        if !ctx.phase_refs {
            self.report(
                Diagnostic::error("E0209", format!("phase values cannot be used in {}", ctx.place))
                    .with_primary(span, "a phase value")
                    .with_help("`P.end.x`, `P.duration` and `P.integral(e)` belong in event constraints, costs, mission constraints and outputs"),
            );
            return error_expr(span);
        }
        let parts = &path.parts;
        let member = parts.get(1).map(|p| p.name.as_str());
        match (member, parts.len()) {
            (Some("duration"), 2) => (
                ir_expr(ExprKind::PhaseDuration(phase), Ty::Num(Dim::TIME), span),
                Ty::Num(Dim::TIME),
            ),
            (Some(point @ ("start" | "end")), 3) => {
                let point = if point == "start" {
                    ir::PhasePoint::Start
                } else {
                    ir::PhasePoint::End
                };
                let var = &parts[2];
                let Some(model) = self.phase_models.get(phase).copied().flatten() else {
                    return error_expr(span);
                };
                if var.name == "t" {
                    let ty = Ty::Num(Dim::TIME);
                    return (
                        ir_expr(
                            ExprKind::PhaseValue {
                                phase,
                                point,
                                var: ir::PhaseVar::Time,
                            },
                            ty,
                            span,
                        ),
                        ty,
                    );
                }
                let locals = self.model_locals(model);
                match locals.iter().find(|l| l.name == var.name) {
                    Some(l) => {
                        let pv = match l.local {
                            Local::State(i) => Some(ir::PhaseVar::State(i)),
                            Local::Control(i) => Some(ir::PhaseVar::Control(i)),
                            Local::ModelLet(i) => Some(ir::PhaseVar::ModelLet(i)),
                            _ => None,
                        };
                        match pv {
                            Some(v) => {
                                let ty = Ty::Num(l.dim);
                                (
                                    ir_expr(
                                        ExprKind::PhaseValue {
                                            phase,
                                            point,
                                            var: v,
                                        },
                                        ty,
                                        span,
                                    ),
                                    ty,
                                )
                            }
                            None => {
                                self.report(
                                    Diagnostic::error(
                                        "E0209",
                                        format!(
                                            "`{}` is a model argument, not a phase value",
                                            var.name
                                        ),
                                    )
                                    .with_primary(var.span, "a model argument")
                                    .with_help("phase values are states, controls, lets and `t`"),
                                );
                                error_expr(span)
                            }
                        }
                    }
                    None => {
                        let names: Vec<&str> = locals
                            .iter()
                            .map(|l| l.name.as_str())
                            .chain(["t"])
                            .collect();
                        let mut diag = Diagnostic::error(
                            "E0201",
                            format!(
                                "phase `{}` has no state, control or let `{}`",
                                parts[0].name, var.name
                            ),
                        )
                        .with_primary(var.span, "not in the phase's model");
                        if let Some(s) = suggest::closest_or_prefix(&var.name, names.into_iter()) {
                            diag = diag.with_help(format!("did you mean `{s}`?"));
                        }
                        let phase_ctx = Ctx {
                            locals: locals.clone(),
                            ..Ctx::new(ctx.module, "a phase")
                        };
                        if let Some(note) = variables_in_scope(&phase_ctx) {
                            diag = diag
                                .with_note(note.replace("in scope here", "in the phase's model"));
                        }
                        self.report(diag);
                        error_expr(span)
                    }
                }
            }
            _ => {
                // `ascent.h` for a variable `h` of the phase's model: the point is missing.
                let var =
                    member.filter(|m| {
                        parts.len() == 2
                            && self.phase_models.get(phase).copied().flatten().is_some_and(
                                |model| self.model_locals(model).iter().any(|l| l.name == *m),
                            )
                    });
                let help = match var {
                    Some(v) => format!(
                        "did you mean `{0}.end.{v}` (or `{0}.start.{v}`)?",
                        parts[0].name
                    ),
                    None => "phase values are `P.start.NAME`, `P.end.NAME`, `P.duration` and `P.integral(EXPR)`".to_string(),
                };
                self.report(
                    Diagnostic::error(
                        "E0209",
                        format!(
                            "`{}` is a phase; use `{0}.start.x`, `{0}.end.x` or `{0}.duration`",
                            parts[0].name
                        ),
                    )
                    .with_primary(span, "not a phase value")
                    .with_help(help),
                );
                error_expr(span)
            }
        }
    }

    /// The locals of a model (args, states, controls, lets) as phase expressions see them.
    pub(crate) fn model_locals(&self, model: ir::ModelId) -> Vec<LocalName> {
        let m = &self.program.models[model];
        let mut out = Vec::new();
        for (i, a) in m.args.iter().enumerate() {
            out.push(LocalName {
                name: a.name.clone(),
                local: Local::Arg(i),
                dim: a.dim,
            });
        }
        for (i, s) in m.states.iter().enumerate() {
            out.push(LocalName {
                name: s.name.clone(),
                local: Local::State(i),
                dim: s.dim,
            });
        }
        for (i, c) in m.controls.iter().enumerate() {
            out.push(LocalName {
                name: c.name.clone(),
                local: Local::Control(i),
                dim: c.dim,
            });
        }
        for (i, l) in m.lets.iter().enumerate() {
            out.push(LocalName {
                name: l.name.clone(),
                local: Local::ModelLet(i),
                dim: l.value.dim,
            });
        }
        out
    }
}

pub(crate) fn cmp_op(op: ast::CmpOp) -> ir::CmpOp {
    match op {
        ast::CmpOp::Eq => ir::CmpOp::Eq,
        ast::CmpOp::Ne => ir::CmpOp::Ne,
        ast::CmpOp::Lt => ir::CmpOp::Lt,
        ast::CmpOp::Le => ir::CmpOp::Le,
        ast::CmpOp::Gt => ir::CmpOp::Gt,
        ast::CmpOp::Ge => ir::CmpOp::Ge,
    }
}

/// "in scope here: states `h`, `v`, `m`; control `T`", for an unresolved name where a model's
/// variables are in scope.
fn variables_in_scope(ctx: &Ctx) -> Option<String> {
    let list = |want: fn(&Local) -> bool| -> Vec<String> {
        ctx.locals
            .iter()
            .filter(|l| want(&l.local))
            .map(|l| format!("`{}`", l.name))
            .collect()
    };
    let states = list(|l| matches!(l, Local::State(_)));
    let controls = list(|l| matches!(l, Local::Control(_)));
    let part = |v: &[String], one: &str, many: &str| match v.len() {
        0 => None,
        1 => Some(format!("{one} {}", v[0])),
        _ => Some(format!("{many} {}", v.join(", "))),
    };
    let parts: Vec<String> = [
        part(&states, "state", "states"),
        part(&controls, "control", "controls"),
    ]
    .into_iter()
    .flatten()
    .collect();
    (!parts.is_empty()).then(|| format!("in scope here: {}", parts.join("; ")))
}
