//! Calls: the callee resolved (a user function, a table, a built-in, `P.integral(e)`), its
//! arguments checked in order, then their number and dimensions against what the callee
//! takes; the result's dimension (for built-ins by their `Rule`, `check/builtins.rs`).
//!
//! Diagnostics come out in the order of these steps (callee, arguments, arity, dimensions),
//! which the snapshot tests hold.

use super::super::builtins::{self, Rule as BuiltinRule};
use super::super::{suggest, Checker, Symbol};
use super::{error_expr, ir_expr, Ctx, Ty};
use crate::diag::{Diagnostic, Span};
use crate::ir::{self, Dim, ExprKind};
use crate::syntax::ast;
use std::ops::ControlFlow;

/// One call being checked: the name it calls (the last part of the path), the path as written,
/// its arguments and the span of the whole call.
struct CallSite<'a> {
    name: &'a ast::Ident,
    callee: &'a ast::NamePath,
    args: &'a [ast::Expr],
    span: Span,
}

impl Checker<'_> {
    pub(super) fn call(
        &mut self,
        callee: &ast::NamePath,
        args: &[ast::Expr],
        span: Span,
        ctx: &Ctx,
    ) -> (ir::Expr, Ty) {
        let (target, name) = match self.resolve_callee(callee, args, span, ctx) {
            ControlFlow::Continue(resolved) => resolved,
            ControlFlow::Break(done) => return done,
        };
        let site = CallSite {
            name,
            callee,
            args,
            span,
        };
        let mut checked = Vec::with_capacity(args.len());
        for a in args {
            checked.push(self.num_expr(a, ctx));
        }
        match target {
            Some(Symbol::Fn(f)) => self.call_fn(&site, f, checked),
            Some(Symbol::Table(t)) => self.call_table(&site, t, checked),
            Some(other) => {
                self.report(
                    Diagnostic::error(
                        "E0402",
                        format!("`{}` is {}, not a function", name.name, other.kind_name()),
                    )
                    .with_primary(callee.span, "cannot be called"),
                );
                error_expr(span)
            }
            None => self.call_builtin(&site, checked, ctx),
        }
    }

    /// The symbol a callee names (`None`: a built-in or nothing) and the name it is called
    /// by; a `P.integral(e)` is checked here whole, and an unusable path is reported (both
    /// `Break` with the call's result).
    fn resolve_callee<'c>(
        &mut self,
        callee: &'c ast::NamePath,
        args: &[ast::Expr],
        span: Span,
        ctx: &Ctx,
    ) -> ControlFlow<(ir::Expr, Ty), (Option<Symbol>, &'c ast::Ident)> {
        let first = &callee.parts[0];
        let symbol = self.modules[ctx.module]
            .scope
            .get(&first.name)
            .map(|(s, _)| *s);
        match (symbol, callee.parts.len()) {
            (Some(Symbol::Phase(p)), 2) if callee.parts[1].name == "integral" => {
                ControlFlow::Break(self.integral(p, args, span, ctx))
            }
            (Some(Symbol::Module(m)), 2) => {
                let member = &callee.parts[1];
                match self.modules[m].exports.get(&member.name).map(|(s, _)| *s) {
                    Some(sym) => ControlFlow::Continue((Some(sym), member)),
                    None => {
                        self.report(
                            Diagnostic::error(
                                "E0206",
                                format!("`{}` is not defined in `{}`", member.name, first.name),
                            )
                            .with_primary(member.span, "not found in that module"),
                        );
                        ControlFlow::Break(error_expr(span))
                    }
                }
            }
            (Some(sym), 1) => ControlFlow::Continue((Some(sym), first)),
            (None, 1) => ControlFlow::Continue((None, first)),
            _ => {
                self.report(
                    Diagnostic::error(
                        "E0402",
                        format!(
                            "`{}` cannot be called",
                            callee
                                .parts
                                .iter()
                                .map(|p| p.name.as_str())
                                .collect::<Vec<_>>()
                                .join(".")
                        ),
                    )
                    .with_primary(callee.span, "not a function"),
                );
                ControlFlow::Break(error_expr(span))
            }
        }
    }

    /// A call of user function `f` (to be inlined by the lowering).
    fn call_fn(
        &mut self,
        site: &CallSite,
        f: ir::FnId,
        checked: Vec<(ir::Expr, Ty)>,
    ) -> (ir::Expr, Ty) {
        let (name, args, span) = (site.name, site.args, site.span);
        let any_error = checked.iter().any(|(_, t)| *t == Ty::Error);
        if !self.ensure_fn(f) {
            return error_expr(span);
        }
        let params = self.program.functions[f].params.clone();
        let result = self.program.functions[f].result_dim;
        if !self.arity(&name.name, params.len(), args.len(), site.callee.span, span) || any_error {
            return error_expr(span);
        }
        let mut ok = true;
        for ((pname, pdim), (a, (_, ty))) in params.iter().zip(args.iter().zip(&checked)) {
            if !ty.fits(*pdim) {
                self.report(
                    Diagnostic::error(
                        "E0301",
                        format!(
                            "dimension mismatch: parameter `{pname}` of `{}` is {}, found {}",
                            name.name,
                            pdim.describe(),
                            ty.describe()
                        ),
                    )
                    .with_primary(a.span, format!("this is {}", ty.describe()))
                    .with_help(format!("pass a value in a unit of `{pdim}`")),
                );
                ok = false;
            }
        }
        if !ok {
            return error_expr(span);
        }
        let ty = Ty::Num(result);
        (
            ir_expr(
                ExprKind::Call(f, checked.into_iter().map(|(e, _)| e).collect()),
                ty,
                span,
            ),
            ty,
        )
    }

    /// A lookup in table `t`, one argument per axis.
    fn call_table(
        &mut self,
        site: &CallSite,
        t: ir::TableId,
        checked: Vec<(ir::Expr, Ty)>,
    ) -> (ir::Expr, Ty) {
        let (name, args, span) = (site.name, site.args, site.span);
        let any_error = checked.iter().any(|(_, t)| *t == Ty::Error);
        if !self.ensure_table(t) {
            return error_expr(span);
        }
        let axes: Vec<(String, Dim)> = self.program.tables[t]
            .axes
            .iter()
            .map(|a| (a.name.clone(), a.dim))
            .collect();
        let result = self.program.tables[t].result_dim;
        if !self.arity(&name.name, axes.len(), args.len(), site.callee.span, span) || any_error {
            return error_expr(span);
        }
        let mut ok = true;
        for ((aname, adim), (a, (_, ty))) in axes.iter().zip(args.iter().zip(&checked)) {
            if !ty.fits(*adim) {
                self.report(
                    Diagnostic::error(
                        "E0301",
                        format!(
                            "dimension mismatch: axis `{aname}` of table `{}` is {}, found {}",
                            name.name,
                            adim.describe(),
                            ty.describe()
                        ),
                    )
                    .with_primary(a.span, format!("this is {}", ty.describe())),
                );
                ok = false;
            }
        }
        if !ok {
            return error_expr(span);
        }
        let ty = Ty::Num(result);
        (
            ir_expr(
                ExprKind::Table(t, checked.into_iter().map(|(e, _)| e).collect()),
                ty,
                span,
            ),
            ty,
        )
    }

    /// A call of a name that is no symbol: a built-in, or a local called by mistake, or
    /// nothing known.
    fn call_builtin(
        &mut self,
        site: &CallSite,
        checked: Vec<(ir::Expr, Ty)>,
        ctx: &Ctx,
    ) -> (ir::Expr, Ty) {
        let (name, callee, args, span) = (site.name, site.callee, site.args, site.span);
        let any_error = checked.iter().any(|(_, t)| *t == Ty::Error);
        if ctx.locals.iter().any(|l| l.name == name.name) {
            self.report(
                Diagnostic::error(
                    "E0402",
                    format!("`{}` is a value, not a function", name.name),
                )
                .with_primary(callee.span, "cannot be called")
                .with_help("write `*` for a product: `a * (b)`"),
            );
            return error_expr(span);
        }
        let Some((builtin, arity, rule)) = builtins::lookup(&name.name) else {
            self.unknown_function(name, callee, ctx);
            return error_expr(span);
        };
        if !self.arity(
            builtins::signature(builtin),
            arity,
            args.len(),
            callee.span,
            span,
        ) || any_error
        {
            return error_expr(span);
        }
        let ty = self.builtin_ty(builtin, rule, args, &checked, span);
        if ty == Ty::Error {
            return error_expr(span);
        }
        (
            ir_expr(
                ExprKind::Builtin(builtin, checked.into_iter().map(|(e, _)| e).collect()),
                ty,
                span,
            ),
            ty,
        )
    }

    /// E0201 for a call of a name that is nothing, with the closest name in scope or among
    /// the built-ins.
    fn unknown_function(&mut self, name: &ast::Ident, callee: &ast::NamePath, ctx: &Ctx) {
        let builtin_names: Vec<&str> = crate::ir::Builtin::ALL.iter().map(|b| b.name()).collect();
        let mut candidates: Vec<String> = self.modules[ctx.module].scope.keys().cloned().collect();
        candidates.extend(builtin_names.iter().map(|s| s.to_string()));
        let mut diag = Diagnostic::error("E0201", format!("cannot find function `{}`", name.name))
            .with_primary(callee.span, "not found");
        if let Some(s) = suggest::closest(&name.name, candidates.iter().map(String::as_str)) {
            diag = diag.with_help(format!("did you mean `{s}`?"));
        }
        self.report(diag);
    }

    fn arity(
        &mut self,
        name: &str,
        expected: usize,
        found: usize,
        _callee: Span,
        span: Span,
    ) -> bool {
        if expected == found {
            return true;
        }
        self.report(
            Diagnostic::error(
                "E0401",
                format!(
                    "`{name}` takes {expected} argument{}, found {found}",
                    if expected == 1 { "" } else { "s" }
                ),
            )
            .with_primary(
                span,
                format!(
                    "{found} argument{} given",
                    if found == 1 { "" } else { "s" }
                ),
            ),
        );
        false
    }

    fn builtin_ty(
        &mut self,
        b: ir::Builtin,
        rule: BuiltinRule,
        args: &[ast::Expr],
        checked: &[(ir::Expr, Ty)],
        span: Span,
    ) -> Ty {
        match rule {
            BuiltinRule::Dimensionless => {
                for (a, (_, ty)) in args.iter().zip(checked) {
                    if !ty.fits(Dim::NONE) {
                        self.report(
                            Diagnostic::error("E0303", format!("`{}` needs a dimensionless argument, found {}", b.name(), ty.describe()))
                                .with_primary(a.span, format!("this is {}", ty.describe()))
                                .with_help("divide by a reference value to make it dimensionless (angles are dimensionless)"),
                        );
                        return Ty::Error;
                    }
                }
                Ty::Num(Dim::NONE)
            }
            BuiltinRule::Sqrt => match checked[0].1 {
                Ty::Num(d) => match d.powf(0.5) {
                    Some(r) => Ty::Num(r),
                    None => {
                        self.report(
                            Diagnostic::error("E0305", format!("`sqrt` of `{d}` has no integer dimension"))
                                .with_primary(args[0].span, format!("this is {}", d.describe()))
                                .with_help("the unit exponents under `sqrt` must be even, e.g. `m^2` or `m^2/s^2`"),
                        );
                        Ty::Error
                    }
                },
                other => other,
            },
            BuiltinRule::Same | BuiltinRule::SameToNone => {
                let mut reference: Option<(Dim, Span)> = None;
                for (a, (_, ty)) in args.iter().zip(checked) {
                    if let Ty::Num(d) = ty {
                        match reference {
                            Some((rd, rs)) if rd != *d => {
                                self.mismatch(
                                    &format!(
                                        "the arguments of `{}` have different dimensions",
                                        b.name()
                                    ),
                                    (rs, Ty::Num(rd)),
                                    (a.span, *ty),
                                    &format!(
                                        "`{}` needs arguments of one dimension",
                                        builtins::signature(b)
                                    ),
                                );
                                return Ty::Error;
                            }
                            Some(_) => {}
                            None => reference = Some((*d, a.span)),
                        }
                    }
                }
                let _ = span;
                match rule {
                    BuiltinRule::SameToNone => Ty::Num(Dim::NONE),
                    _ => reference.map_or(Ty::Zero, |(d, _)| Ty::Num(d)),
                }
            }
            BuiltinRule::Fixed(arg_dims, result) => {
                for ((a, (_, ty)), d) in args.iter().zip(checked).zip(arg_dims) {
                    if !ty.fits(*d) {
                        self.report(
                            Diagnostic::error(
                                "E0301",
                                format!(
                                    "dimension mismatch: `{}` needs {}, found {}",
                                    builtins::signature(b),
                                    d.describe(),
                                    ty.describe()
                                ),
                            )
                            .with_primary(a.span, format!("this is {}", ty.describe())),
                        );
                        return Ty::Error;
                    }
                }
                Ty::Num(result)
            }
        }
    }

    /// `P.integral(e)`: `e` in the context of P's model; the result is `dim(e) * s`.
    fn integral(
        &mut self,
        phase: ir::PhaseId,
        args: &[ast::Expr],
        span: Span,
        ctx: &Ctx,
    ) -> (ir::Expr, Ty) {
        if !ctx.phase_refs {
            self.report(
                Diagnostic::error("E0209", format!("phase integrals cannot be used in {}", ctx.place))
                    .with_primary(span, "a phase integral")
                    .with_help("`P.integral(e)` belongs in costs, mission constraints, event constraints and outputs"),
            );
            return error_expr(span);
        }
        if args.len() != 1 {
            self.arity("P.integral(e)", 1, args.len(), span, span);
            return error_expr(span);
        }
        let Some(model) = self.phase_models.get(phase).copied().flatten() else {
            return error_expr(span);
        };
        // The integrand's names are P's model's states, controls and lets, and the mission's.
        let mut inner = Ctx::new(ctx.module, "an integrand");
        inner.locals = self.model_locals(model);
        inner.time = true;
        inner.params = true;
        let (e, ty) = self.num_expr(&args[0], &inner);
        if ty == Ty::Error {
            return error_expr(span);
        }
        let ty = match ty {
            Ty::Num(d) => Ty::Num(d.times(Dim::TIME)),
            other => other,
        };
        (
            ir_expr(ExprKind::PhaseIntegral(phase, Box::new(e)), ty, span),
            ty,
        )
    }
}
