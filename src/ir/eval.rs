//! Constant evaluation of IR expressions (SI values): what the checker needs to fold
//! constants, exponents, bounds and grids, and what later stages may use for the same.
//! Only constant expressions evaluate; anything depending on states, controls, parameters,
//! time, tables or built-ins whose implementation lives elsewhere gives `None`.

use super::{Builtin, CmpOp, Expr, ExprKind, Local, LogicOp, Program, UnaryOp};

/// Values of the function parameters and lets visible to an expression.
#[derive(Clone, Debug, Default)]
pub struct EvalEnv {
    pub fn_params: Vec<f64>,
    pub fn_lets: Vec<f64>,
}

/// How deep function calls may nest in constant evaluation (recursion is rejected by the
/// checker; this only bounds the work on pathological input).
const MAX_CALL_DEPTH: usize = 64;

/// The value of a constant expression, or `None` if it is not constant (or not finite).
/// Negative zero folds to zero (`-0` is 0: no bound, time or guess carries the sign).
pub fn eval_const(program: &Program, expr: &Expr, env: &EvalEnv) -> Option<f64> {
    eval_const_raw(program, expr, env).filter(|v| !v.is_nan())
}

/// The value of a constant expression, NaN and infinities included (`0/0`, `1e308 * 10`), or
/// `None` if it is not constant: lets the checker tell "not constant" from "not finite".
pub fn eval_const_raw(program: &Program, expr: &Expr, env: &EvalEnv) -> Option<f64> {
    // `-0.0 + 0.0` is `+0.0`; every other value is unchanged.
    eval(program, expr, env, 0).map(|v| v + 0.0)
}

fn bool_value(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

fn eval(program: &Program, expr: &Expr, env: &EvalEnv, depth: usize) -> Option<f64> {
    let ev = |e: &Expr| eval(program, e, env, depth);
    Some(match &expr.kind {
        ExprKind::Number(v) => *v,
        ExprKind::Const(id) => program.consts.get(*id)?.value,
        ExprKind::Local(Local::FnParam(i)) => *env.fn_params.get(*i)?,
        ExprKind::Local(Local::FnLet(i)) => *env.fn_lets.get(*i)?,
        ExprKind::Unary(UnaryOp::Neg, e) => -ev(e)?,
        ExprKind::Unary(UnaryOp::Not, e) => bool_value(ev(e)? == 0.0),
        ExprKind::Sum(terms) => {
            let mut s = 0.0;
            for (neg, e) in terms {
                let v = ev(e)?;
                s += if *neg { -v } else { v };
            }
            s
        }
        ExprKind::Product(factors) => {
            let mut p = 1.0;
            for (div, e) in factors {
                let v = ev(e)?;
                p = if *div { p / v } else { p * v };
            }
            p
        }
        ExprKind::Pow(b, e) => ev(b)?.powf(ev(e)?),
        ExprKind::Compare(op, a, b) => {
            let (a, b) = (ev(a)?, ev(b)?);
            bool_value(match op {
                CmpOp::Eq => a == b,
                CmpOp::Ne => a != b,
                CmpOp::Lt => a < b,
                CmpOp::Le => a <= b,
                CmpOp::Gt => a > b,
                CmpOp::Ge => a >= b,
            })
        }
        ExprKind::Logic(op, operands) => {
            let mut acc = matches!(op, LogicOp::And);
            for e in operands {
                let v = ev(e)? != 0.0;
                acc = match op {
                    LogicOp::And => acc && v,
                    LogicOp::Or => acc || v,
                };
            }
            bool_value(acc)
        }
        ExprKind::If(c, a, b) => {
            if ev(c)? != 0.0 {
                ev(a)?
            } else {
                ev(b)?
            }
        }
        ExprKind::Builtin(f, args) => {
            let a: Option<Vec<f64>> = args.iter().map(ev).collect();
            let a = a?;
            let arg = |i: usize| a.get(i).copied();
            match f {
                Builtin::Sqrt => arg(0)?.sqrt(),
                Builtin::Exp => arg(0)?.exp(),
                Builtin::Log => arg(0)?.ln(),
                Builtin::Sin => arg(0)?.sin(),
                Builtin::Cos => arg(0)?.cos(),
                Builtin::Tan => arg(0)?.tan(),
                Builtin::Asin => arg(0)?.asin(),
                Builtin::Acos => arg(0)?.acos(),
                Builtin::Atan => arg(0)?.atan(),
                Builtin::Atan2 => arg(0)?.atan2(arg(1)?),
                Builtin::Hypot => arg(0)?.hypot(arg(1)?),
                Builtin::Abs => arg(0)?.abs(),
                Builtin::Min => arg(0)?.min(arg(1)?),
                Builtin::Max => arg(0)?.max(arg(1)?),
                // Smooth variants and the atmosphere/coast models are implemented by the
                // back end; they are never folded here.
                _ => return None,
            }
        }
        ExprKind::Call(id, args) => {
            if depth >= MAX_CALL_DEPTH {
                return None;
            }
            let f = program.functions.get(*id)?;
            let params: Option<Vec<f64>> = args.iter().map(ev).collect();
            let mut inner = EvalEnv {
                fn_params: params?,
                fn_lets: Vec::new(),
            };
            for l in &f.lets {
                let v = eval(program, &l.value, &inner, depth + 1)?;
                inner.fn_lets.push(v);
            }
            eval(program, &f.body, &inner, depth + 1)?
        }
        _ => return None,
    })
}
