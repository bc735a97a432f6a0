//! The elementary operations of the tape: each one's value, first partials and second partials
//! (one function per operation in `op/local.rs`, dispatched by one `match` in [`Op::local`]),
//! plus its structural derivative pattern and the words used to explain a domain error.
//! Adding an operation touches this file and `op/local.rs` only (and the graph builder's
//! convenience method, if it wants one).
//!
//! Tables and builtins are operations too, but their derivatives live with their data
//! (`table.rs`, the `Builtin` trait); this file only names them.
//!
//! Conventions: partials are with respect to the arguments in order; second partials are the
//! lower triangle of the symmetric matrix, row-major: (0,0), (1,0), (1,1), (2,0), (2,1), (2,2).

mod local;

use super::builtin::Builtin;
use super::table::Table;
use std::fmt;
use std::sync::Arc;

/// An elementary operation. Conditions (comparisons, `and`, `or`, `not`) have the values 1.0
/// (true) and 0.0 (false) and zero derivatives; `select(c, a, b)` is `a` when `c != 0`.
/// A NaN argument of a condition, or a NaN condition of a `select`, gives NaN (so that it is
/// reported, instead of silently choosing a branch).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Op {
    // Unary.
    Neg,
    Sqrt,
    Exp,
    Log,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    /// `|x|`; derivative `sign(x)`, taken as 0 at `x = 0`.
    Abs,
    /// `x^n` for an integer `n`.
    Powi(i32),
    Not,
    // Binary.
    Add,
    Sub,
    Mul,
    Div,
    /// `a^b` for real `b` (`a >= 0`).
    Powf,
    /// `atan2(y, x)`, arguments in that order.
    Atan2,
    Hypot,
    /// `min(a, b)`: NaN if either is NaN; the derivative of `a` on a tie.
    Min,
    /// `max(a, b)`: NaN if either is NaN; the derivative of `a` on a tie.
    Max,
    /// `smooth_abs(x, eps) = sqrt(x^2 + eps^2)`.
    SmoothAbs,
    Lt,
    Le,
    Eq,
    Ne,
    And,
    Or,
    // Ternary.
    /// `select(c, a, b)`: `a` if `c != 0`, else `b`; the derivative of the branch taken.
    Select,
    /// `smooth_max(a, b, eps) = (a + b + sqrt((a - b)^2 + eps^2)) / 2`.
    SmoothMax,
    /// `smooth_min(a, b, eps) = (a + b - sqrt((a - b)^2 + eps^2)) / 2`.
    SmoothMin,
    /// `a * b + c`: made by `compile` from an addition of a product used nowhere else.
    MulAdd,
    /// `a * b - c`: made by `compile` from a subtraction of a product used nowhere else.
    MulSub,
    // With data kept outside the op.
    /// A table lookup (1 or 2 arguments); the index is into the tape's tables.
    Table(u32),
    /// A builtin call; the index is into the tape's builtins.
    Builtin(u32),
}

/// How far [`Op::local`] differentiates (a const generic, so that each evaluation mode gets
/// its own specialised copy of the operation table).
pub const VALUE_ONLY: u8 = 0;
pub const FIRST_ORDER: u8 = 1;
pub const SECOND_ORDER: u8 = 2;

/// Number of lower-triangle entries of an `n x n` symmetric matrix.
pub const fn tri_len(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Index of entry (i, j), i >= j, in a row-major lower triangle.
pub const fn tri_index(i: usize, j: usize) -> usize {
    i * (i + 1) / 2 + j
}

impl Op {
    /// The name in printouts and errors: a table or builtin by its own name (from the
    /// tape's or graph's lists), any other op by `name`.
    pub(crate) fn name_in(&self, tables: &[Arc<Table>], builtins: &[Arc<dyn Builtin>]) -> String {
        match *self {
            Op::Table(k) => tables
                .get(k as usize)
                .map_or(self.name(), |t| t.name().to_string()),
            Op::Builtin(k) => builtins
                .get(k as usize)
                .map_or(self.name(), |b| b.name().to_string()),
            _ => self.name(),
        }
    }

    /// The number of arguments; `None` for tables and builtins (their data decides).
    pub fn fixed_arity(&self) -> Option<usize> {
        use Op::*;
        Some(match self {
            Neg | Sqrt | Exp | Log | Sin | Cos | Tan | Asin | Acos | Atan | Abs | Powi(_) | Not => {
                1
            }
            Add | Sub | Mul | Div | Powf | Atan2 | Hypot | Min | Max | SmoothAbs | Lt | Le | Eq
            | Ne | And | Or => 2,
            Select | SmoothMax | SmoothMin | MulAdd | MulSub => 3,
            Table(_) | Builtin(_) => return None,
        })
    }

    /// Operations whose arguments may be swapped without changing anything (used to put the
    /// arguments in a canonical order before hash-consing).
    pub fn is_commutative(&self) -> bool {
        matches!(
            self,
            Op::Add | Op::Mul | Op::Min | Op::Max | Op::Hypot | Op::Eq | Op::Ne | Op::And | Op::Or
        )
    }

    /// Conditions: piecewise constant, zero derivative everywhere they have one.
    pub fn is_condition(&self) -> bool {
        matches!(
            self,
            Op::Lt | Op::Le | Op::Eq | Op::Ne | Op::And | Op::Or | Op::Not
        )
    }

    /// Whether the partial with respect to argument `arg` can be nonzero (structurally).
    /// Tables and builtins: always (the caller refines tables).
    pub fn has_partial(&self, arg: usize) -> bool {
        match self {
            op if op.is_condition() => false,
            Op::Select => arg != 0,
            _ => true,
        }
    }

    /// The partial with respect to argument `arg` when it is the constant +1 or -1 at every
    /// point (`add`, `sub`, `neg`), so that the Jacobian plan can skip multiplying by it.
    pub fn unit_partial(&self, arg: usize) -> Option<f64> {
        match (self, arg) {
            (Op::Add, _) | (Op::Sub, 0) | (Op::MulAdd, 2) => Some(1.0),
            (Op::Sub, 1) | (Op::Neg, 0) | (Op::MulSub, 2) => Some(-1.0),
            _ => None,
        }
    }

    /// Whether second partial (i, j), i >= j, can be nonzero (structurally). Tables and
    /// builtins answer `true`; the caller refines tables.
    pub fn has_second_partial(&self, i: usize, j: usize) -> bool {
        use Op::*;
        match self {
            Neg | Abs | Add | Sub | Min | Max | Select | Lt | Le | Eq | Ne | And | Or | Not => {
                false
            }
            Powi(n) => *n != 0 && *n != 1,
            Mul => i != j,
            MulAdd | MulSub => i == 1 && j == 0,
            Div => !(i == 0 && j == 0),
            _ => true,
        }
    }

    /// The name used in printouts and error messages.
    pub fn name(&self) -> String {
        use Op::*;
        let s = match self {
            Neg => "neg",
            Sqrt => "sqrt",
            Exp => "exp",
            Log => "log",
            Sin => "sin",
            Cos => "cos",
            Tan => "tan",
            Asin => "asin",
            Acos => "acos",
            Atan => "atan",
            Abs => "abs",
            Powi(n) => return format!("powi[{n}]"),
            Not => "not",
            Add => "add",
            Sub => "sub",
            Mul => "mul",
            Div => "div",
            Powf => "powf",
            Atan2 => "atan2",
            Hypot => "hypot",
            Min => "min",
            Max => "max",
            SmoothAbs => "smooth_abs",
            Lt => "lt",
            Le => "le",
            Eq => "eq",
            Ne => "ne",
            And => "and",
            Or => "or",
            Select => "select",
            MulAdd => "muladd",
            MulSub => "mulsub",
            SmoothMax => "smooth_max",
            SmoothMin => "smooth_min",
            Table(k) => return format!("table[{k}]"),
            Builtin(k) => return format!("builtin[{k}]"),
        };
        s.to_string()
    }

    /// Value and local derivatives of a pure operation (not a table or builtin) at `x`
    /// (arguments in order; unused entries ignored). Writes `d[..arity]` when
    /// `ORDER >= FIRST_ORDER` and `dd[..tri_len(arity)]` when `ORDER == SECOND_ORDER`;
    /// returns the value.
    ///
    /// Out-of-domain arguments give NaN or infinities here; the evaluator turns those into
    /// errors (see [`Op::domain_problem`]).
    #[inline(always)]
    pub fn local<const ORDER: u8>(&self, x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
        use Op::*;
        let op = *self;
        match op {
            Neg => local::neg::<ORDER>(x, d, dd),
            Sqrt => local::sqrt::<ORDER>(x, d, dd),
            Exp => local::exp::<ORDER>(x, d, dd),
            Log => local::log::<ORDER>(x, d, dd),
            Sin => local::sin::<ORDER>(x, d, dd),
            Cos => local::cos::<ORDER>(x, d, dd),
            Tan => local::tan::<ORDER>(x, d, dd),
            Asin | Acos => local::asin_acos::<ORDER>(op, x, d, dd),
            Atan => local::atan::<ORDER>(x, d, dd),
            Abs => local::abs::<ORDER>(x, d, dd),
            Powi(n) => local::powi::<ORDER>(n, x, d, dd),
            Not => local::not::<ORDER>(x, d, dd),
            Add | Sub => local::add_sub::<ORDER>(op, x, d, dd),
            Mul => local::mul::<ORDER>(x, d, dd),
            MulAdd | MulSub => local::mul_add_sub::<ORDER>(op, x, d, dd),
            Div => local::div::<ORDER>(x, d, dd),
            Powf => local::powf::<ORDER>(x, d, dd),
            Atan2 => local::atan2::<ORDER>(x, d, dd),
            Hypot => local::hypot::<ORDER>(x, d, dd),
            Min | Max => local::min_max::<ORDER>(op, x, d, dd),
            SmoothAbs => local::smooth_abs::<ORDER>(x, d, dd),
            Lt | Le | Eq | Ne | And | Or => local::condition::<ORDER>(op, x, d, dd),
            Select => local::select::<ORDER>(x, d, dd),
            SmoothMax | SmoothMin => local::smooth_max_min::<ORDER>(op, x, d, dd),
            Table(_) | Builtin(_) => f64::NAN,
        }
    }

    /// Why this operation gave a non-finite value or derivative at `x`, in words for the user
    /// (e.g. "sqrt of a negative number (-2)"); a generic sentence when nothing specific applies.
    pub fn domain_problem(&self, x: &[f64], derivative: bool) -> String {
        use Op::*;
        if let Some(bad) = x
            .iter()
            .take(self.fixed_arity().unwrap_or(x.len()))
            .find(|v| !v.is_finite())
        {
            return format!(
                "{} of a non-finite argument ({})",
                self.name(),
                format_number(*bad)
            );
        }
        let a = x.first().copied().unwrap_or(f64::NAN);
        let b = x.get(1).copied().unwrap_or(f64::NAN);
        let specific = match *self {
            Sqrt if a < 0.0 => Some(format!("sqrt of a negative number ({})", format_number(a))),
            Sqrt if a == 0.0 && derivative => Some("sqrt is not differentiable at 0".to_string()),
            Log if a < 0.0 => Some(format!("log of a negative number ({})", format_number(a))),
            Log if a == 0.0 => Some("log of zero".to_string()),
            Asin | Acos if a.abs() > 1.0 => Some(format!(
                "{} of a value outside [-1, 1] ({})",
                self.name(),
                format_number(a)
            )),
            Asin | Acos if derivative => Some(format!(
                "{} is not differentiable at {}",
                self.name(),
                format_number(a)
            )),
            Div if b == 0.0 => Some("division by zero".to_string()),
            Powi(n) if n < 0 && a == 0.0 => Some(format!("zero raised to the power {n}")),
            Powf if a < 0.0 => Some(format!(
                "negative number ({}) raised to a real power",
                format_number(a)
            )),
            Powf if a == 0.0 => Some(format!("zero raised to the power {}", format_number(b))),
            Atan2 | Hypot if a == 0.0 && b == 0.0 && derivative => {
                Some(format!("{} is not differentiable at (0, 0)", self.name()))
            }
            SmoothAbs | SmoothMax | SmoothMin if derivative => Some(format!(
                "{} with eps = 0 is not differentiable here",
                self.name()
            )),
            _ => None,
        };
        specific.unwrap_or_else(|| {
            let what = if derivative {
                "a non-finite derivative"
            } else {
                "a non-finite value"
            };
            format!("{} gave {what}", self.name())
        })
    }
}

#[inline]
fn truth(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// A number with enough digits to read it back exactly (shortest round-trip form).
pub fn format_number(v: f64) -> String {
    format!("{v:?}")
}

impl fmt::Display for Op {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// All pure operations, for tests that must cover every one.
pub const PURE_OPS: &[Op] = &[
    Op::Neg,
    Op::Sqrt,
    Op::Exp,
    Op::Log,
    Op::Sin,
    Op::Cos,
    Op::Tan,
    Op::Asin,
    Op::Acos,
    Op::Atan,
    Op::Abs,
    Op::Powi(3),
    Op::Powi(-2),
    Op::Not,
    Op::Add,
    Op::Sub,
    Op::Mul,
    Op::Div,
    Op::Powf,
    Op::Atan2,
    Op::Hypot,
    Op::Min,
    Op::Max,
    Op::SmoothAbs,
    Op::Lt,
    Op::Le,
    Op::Eq,
    Op::Ne,
    Op::And,
    Op::Or,
    Op::Select,
    Op::SmoothMax,
    Op::SmoothMin,
    Op::MulAdd,
    Op::MulSub,
];
