//! Operators: literals with units, `-` and `!`, sums, products, powers, comparisons, `&&` /
//! `||` chains and `if`: the operands checked in order, then their dimensions against what
//! the operator needs. Sums, products and logic chains are n-ary (loops, not recursion).

use super::super::{units, Checker};
use super::{cmp_op, error_expr, ir_expr, Ctx, Ty};
use crate::diag::{Diagnostic, Span};
use crate::ir::{self, Dim, ExprKind};
use crate::syntax::ast;

impl Checker<'_> {
    /// A number, with its unit (in SI) if it has one.
    pub(super) fn number(
        &mut self,
        value: f64,
        unit: Option<&ast::Unit>,
        span: Span,
    ) -> (ir::Expr, Ty) {
        match unit {
            None => {
                let ty = if value == 0.0 {
                    Ty::Zero
                } else {
                    Ty::Num(Dim::NONE)
                };
                (ir_expr(ExprKind::Number(value), ty, span), ty)
            }
            Some(u) => match units::evaluate(u) {
                Ok((factor, dim)) => {
                    let v = value * factor;
                    (
                        ir_expr(ExprKind::Number(v), Ty::Num(dim), span),
                        Ty::Num(dim),
                    )
                }
                Err(ds) => {
                    self.diags.extend(ds);
                    error_expr(span)
                }
            },
        }
    }

    /// `-x` (of a quantity) and `!c` (of a condition).
    pub(super) fn unary(
        &mut self,
        op: ast::UnaryOp,
        operand: &ast::Expr,
        span: Span,
        ctx: &Ctx,
    ) -> (ir::Expr, Ty) {
        let (inner, ty) = self.expr(operand, ctx);
        match op {
            ast::UnaryOp::Neg => {
                if ty == Ty::Bool {
                    self.report(
                        Diagnostic::error("E0308", "a condition cannot be negated with `-`")
                            .with_primary(operand.span, "this is a condition")
                            .with_help("use `!` to negate a condition"),
                    );
                    return error_expr(span);
                }
                (
                    ir_expr(ExprKind::Unary(ir::UnaryOp::Neg, Box::new(inner)), ty, span),
                    ty,
                )
            }
            ast::UnaryOp::Not => {
                if !matches!(ty, Ty::Bool | Ty::Error) {
                    self.report(
                        Diagnostic::error("E0308", "`!` needs a condition")
                            .with_primary(operand.span, format!("this is {}", ty.describe())),
                    );
                    return error_expr(span);
                }
                (
                    ir_expr(ExprKind::Unary(ir::UnaryOp::Not, Box::new(inner)), ty, span),
                    ty,
                )
            }
        }
    }

    /// `lhs op rhs`: both sides of one dimension.
    pub(super) fn compare(
        &mut self,
        op: ast::CmpOp,
        lhs: &ast::Expr,
        rhs: &ast::Expr,
        span: Span,
        ctx: &Ctx,
    ) -> (ir::Expr, Ty) {
        let (l, lt) = self.num_expr(lhs, ctx);
        let (r, rt) = self.num_expr(rhs, ctx);
        if let (Ty::Num(a), Ty::Num(b)) = (lt, rt) {
            if a != b {
                self.mismatch(
                    &format!("cannot compare {} with {}", lt.describe(), rt.describe()),
                    (lhs.span, lt),
                    (rhs.span, rt),
                    "both sides of a comparison must have the same dimension",
                );
                return error_expr(span);
            }
        }
        if lt == Ty::Error || rt == Ty::Error {
            return error_expr(span);
        }
        let op = cmp_op(op);
        (
            ir_expr(
                ExprKind::Compare(op, Box::new(l), Box::new(r)),
                Ty::Bool,
                span,
            ),
            Ty::Bool,
        )
    }

    /// A chain of `&&` or `||`: every operand a condition.
    pub(super) fn logic(
        &mut self,
        op: ast::LogicOp,
        operands: &[ast::Expr],
        span: Span,
        ctx: &Ctx,
    ) -> (ir::Expr, Ty) {
        let mut out = Vec::with_capacity(operands.len());
        let mut failed = false;
        for o in operands {
            let (ie, ty) = self.expr(o, ctx);
            match ty {
                Ty::Bool => {}
                Ty::Error => failed = true,
                _ => {
                    self.report(
                        Diagnostic::error("E0308", "`&&` and `||` join conditions")
                            .with_primary(o.span, format!("this is {}", ty.describe()))
                            .with_help("compare it with something, e.g. `x > 0 [m]`"),
                    );
                    failed = true;
                }
            }
            out.push(ie);
        }
        if failed {
            return error_expr(span);
        }
        let op = match op {
            ast::LogicOp::And => ir::LogicOp::And,
            ast::LogicOp::Or => ir::LogicOp::Or,
        };
        (ir_expr(ExprKind::Logic(op, out), Ty::Bool, span), Ty::Bool)
    }

    /// `if cond then a else b`: a condition, and branches of one dimension.
    pub(super) fn if_expr(
        &mut self,
        cond: &ast::Expr,
        then_branch: &ast::Expr,
        else_branch: &ast::Expr,
        span: Span,
        ctx: &Ctx,
    ) -> (ir::Expr, Ty) {
        let (c, ct) = self.expr(cond, ctx);
        if !matches!(ct, Ty::Bool | Ty::Error) {
            self.report(
                Diagnostic::error("E0308", "the condition of `if` must be a comparison")
                    .with_primary(cond.span, format!("this is {}", ct.describe()))
                    .with_help("write a comparison such as `h > 10 [km]`"),
            );
        }
        let (a, at) = self.num_expr(then_branch, ctx);
        let (b, bt) = self.num_expr(else_branch, ctx);
        let ty = match (at, bt) {
            (Ty::Num(x), Ty::Num(y)) if x != y => {
                self.mismatch(
                    "the branches of `if` have different dimensions",
                    (then_branch.span, at),
                    (else_branch.span, bt),
                    "both branches of `if` must have the same dimension",
                );
                return error_expr(span);
            }
            (Ty::Error, _) | (_, Ty::Error) => return error_expr(span),
            (Ty::Zero, other) | (other, Ty::Zero) => other,
            (x, _) => x,
        };
        if ct != Ty::Bool {
            return error_expr(span);
        }
        (
            ir_expr(
                ExprKind::If(Box::new(c), Box::new(a), Box::new(b)),
                ty,
                span,
            ),
            ty,
        )
    }

    pub(super) fn sum(&mut self, terms: &[ast::SumTerm], span: Span, ctx: &Ctx) -> (ir::Expr, Ty) {
        let mut out = Vec::with_capacity(terms.len());
        let mut reference: Option<(Dim, Span)> = None;
        let mut failed = false;
        for term in terms {
            let (ie, ty) = self.num_expr(&term.expr, ctx);
            match ty {
                Ty::Num(d) => match reference {
                    Some((rd, rs)) if rd != d => {
                        self.mismatch(
                            &format!(
                                "cannot add {} and {}",
                                Ty::Num(rd).describe(),
                                ty.describe()
                            ),
                            (rs, Ty::Num(rd)),
                            (term.expr.span, ty),
                            "the terms of `+` and `-` must have the same dimension",
                        );
                        failed = true;
                    }
                    Some(_) => {}
                    None => reference = Some((d, term.expr.span)),
                },
                Ty::Error => failed = true,
                _ => {}
            }
            out.push((term.negate, ie));
        }
        if failed {
            return error_expr(span);
        }
        let ty = reference.map_or(Ty::Zero, |(d, _)| Ty::Num(d));
        (ir_expr(ExprKind::Sum(out), ty, span), ty)
    }

    pub(super) fn product(
        &mut self,
        factors: &[ast::ProductFactor],
        span: Span,
        ctx: &Ctx,
    ) -> (ir::Expr, Ty) {
        let mut out = Vec::with_capacity(factors.len());
        let mut dim = Dim::NONE;
        let mut zero = false;
        let mut failed = false;
        for f in factors {
            let (ie, ty) = self.num_expr(&f.expr, ctx);
            match ty {
                Ty::Num(d) => dim = if f.divide { dim.per(d) } else { dim.times(d) },
                Ty::Zero => zero |= !f.divide,
                Ty::Error => failed = true,
                Ty::Bool => failed = true,
            }
            out.push((f.divide, ie));
        }
        if failed {
            return error_expr(span);
        }
        let ty = if zero { Ty::Zero } else { Ty::Num(dim) };
        (ir_expr(ExprKind::Product(out), ty, span), ty)
    }

    pub(super) fn pow(
        &mut self,
        base: &ast::Expr,
        exponent: &ast::Expr,
        span: Span,
        ctx: &Ctx,
    ) -> (ir::Expr, Ty) {
        let (b, bt) = self.num_expr(base, ctx);
        let (x, xt) = self.num_expr(exponent, ctx);
        if let Ty::Num(d) = xt {
            if !d.is_none() {
                self.report(
                    Diagnostic::error("E0304", "the exponent of `^` must be dimensionless")
                        .with_primary(exponent.span, format!("this is {}", xt.describe()))
                        .with_help("divide the exponent by a reference value of its unit"),
                );
                return error_expr(span);
            }
        }
        if bt == Ty::Error || xt == Ty::Error {
            return error_expr(span);
        }
        let ty = match bt {
            Ty::Num(d) if !d.is_none() => {
                let Some(k) = ir::eval_const(&self.program, &x, &ir::EvalEnv::default()) else {
                    self.report(
                        Diagnostic::error("E0304", format!("a quantity with a dimension ({}) needs a constant exponent", d.describe()))
                            .with_primary(exponent.span, "this exponent is not a constant")
                            .with_secondary(base.span, format!("this is {}", bt.describe()))
                            .with_help("make the base dimensionless (divide by a reference value) or use a constant exponent"),
                    );
                    return error_expr(span);
                };
                match d.powf(k) {
                    Some(r) => Ty::Num(r),
                    None => {
                        self.report(
                            Diagnostic::error(
                                "E0304",
                                format!("`{d}` to the power {k} has no integer dimension"),
                            )
                            .with_primary(span, "the result's unit exponents are not integers")
                            .with_help(
                                "dimensions must have integer exponents, e.g. `(m^2)^0.5` is `m`",
                            ),
                        );
                        return error_expr(span);
                    }
                }
            }
            Ty::Zero => Ty::Zero,
            _ => Ty::Num(Dim::NONE),
        };
        (
            ir_expr(ExprKind::Pow(Box::new(b), Box::new(x)), ty, span),
            ty,
        )
    }
}
