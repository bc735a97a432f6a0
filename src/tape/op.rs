//! The elementary operations of the tape: each one's value, first partials and second partials,
//! defined side by side in one `match` ([`Op::local`]), plus its structural derivative pattern
//! and the words used to explain a domain error. Adding an operation touches this file only
//! (and the graph builder's convenience method, if it wants one).
//!
//! Tables and builtins are operations too, but their derivatives live with their data
//! (`table.rs`, the `Builtin` trait); this file only names them.
//!
//! Conventions: partials are with respect to the arguments in order; second partials are the
//! lower triangle of the symmetric matrix, row-major: (0,0), (1,0), (1,1), (2,0), (2,1), (2,2).

use std::fmt;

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
        let first = ORDER >= FIRST_ORDER;
        let second = ORDER >= SECOND_ORDER;
        match *self {
            Neg => {
                if first {
                    d[0] = -1.0;
                }
                if second {
                    dd[0] = 0.0;
                }
                -x[0]
            }
            Sqrt => {
                let s = x[0].sqrt();
                if first {
                    d[0] = 0.5 / s;
                }
                if second {
                    dd[0] = -0.25 / (s * x[0]);
                }
                s
            }
            Exp => {
                let e = x[0].exp();
                if first {
                    d[0] = e;
                }
                if second {
                    dd[0] = e;
                }
                e
            }
            Log => {
                if first {
                    d[0] = 1.0 / x[0];
                }
                if second {
                    dd[0] = -1.0 / (x[0] * x[0]);
                }
                x[0].ln()
            }
            Sin => {
                let (s, c) = x[0].sin_cos();
                if first {
                    d[0] = c;
                }
                if second {
                    dd[0] = -s;
                }
                s
            }
            Cos => {
                let (s, c) = x[0].sin_cos();
                if first {
                    d[0] = -s;
                }
                if second {
                    dd[0] = -c;
                }
                c
            }
            Tan => {
                let t = x[0].tan();
                let sec2 = 1.0 + t * t;
                if first {
                    d[0] = sec2;
                }
                if second {
                    dd[0] = 2.0 * t * sec2;
                }
                t
            }
            Asin | Acos => {
                let sign = if *self == Asin { 1.0 } else { -1.0 };
                let q = 1.0 - x[0] * x[0];
                if first {
                    d[0] = sign / q.sqrt();
                }
                if second {
                    dd[0] = sign * x[0] / (q * q.sqrt());
                }
                if *self == Asin {
                    x[0].asin()
                } else {
                    x[0].acos()
                }
            }
            Atan => {
                let q = 1.0 + x[0] * x[0];
                if first {
                    d[0] = 1.0 / q;
                }
                if second {
                    dd[0] = -2.0 * x[0] / (q * q);
                }
                x[0].atan()
            }
            Abs => {
                if first {
                    d[0] = if x[0] > 0.0 {
                        1.0
                    } else if x[0] < 0.0 {
                        -1.0
                    } else {
                        0.0
                    };
                }
                if second {
                    dd[0] = 0.0;
                }
                x[0].abs()
            }
            Powi(n) => {
                if first {
                    d[0] = if n == 0 {
                        0.0
                    } else {
                        n as f64 * x[0].powi(n - 1)
                    };
                }
                if second {
                    dd[0] = if n == 0 || n == 1 {
                        0.0
                    } else {
                        (n as f64) * ((n - 1) as f64) * x[0].powi(n - 2)
                    };
                }
                x[0].powi(n)
            }
            Not => {
                if first {
                    d[0] = 0.0;
                }
                if second {
                    dd[0] = 0.0;
                }
                if x[0].is_nan() {
                    f64::NAN
                } else {
                    truth(x[0] == 0.0)
                }
            }
            Add | Sub => {
                let sign = if *self == Add { 1.0 } else { -1.0 };
                if first {
                    d[0] = 1.0;
                    d[1] = sign;
                }
                if second {
                    dd[..3].fill(0.0);
                }
                x[0] + sign * x[1]
            }
            Mul => {
                if first {
                    d[0] = x[1];
                    d[1] = x[0];
                }
                if second {
                    dd[0] = 0.0;
                    dd[1] = 1.0;
                    dd[2] = 0.0;
                }
                x[0] * x[1]
            }
            MulAdd | MulSub => {
                let sign = if *self == MulAdd { 1.0 } else { -1.0 };
                if first {
                    d[0] = x[1];
                    d[1] = x[0];
                    d[2] = sign;
                }
                if second {
                    *dd = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
                }
                x[0] * x[1] + sign * x[2]
            }
            Div => {
                let inv = 1.0 / x[1];
                let q = x[0] * inv;
                if first {
                    d[0] = inv;
                    d[1] = -q * inv;
                }
                if second {
                    dd[0] = 0.0;
                    dd[1] = -inv * inv;
                    dd[2] = 2.0 * q * inv * inv;
                }
                q
            }
            Powf => {
                let (a, b) = (x[0], x[1]);
                let p = a.powf(b);
                // At a = 0 the terms with ln(a) are taken at their limit a -> 0+ (0 for b > 0),
                // so that a constant exponent does not poison the base's derivative.
                let ln_a = if a == 0.0 { 0.0 } else { a.ln() };
                if first {
                    d[0] = b * a.powf(b - 1.0);
                    d[1] = p * ln_a;
                }
                if second {
                    dd[0] = b * (b - 1.0) * a.powf(b - 2.0);
                    dd[1] = if a == 0.0 {
                        0.0
                    } else {
                        a.powf(b - 1.0) * (1.0 + b * ln_a)
                    };
                    dd[2] = p * ln_a * ln_a;
                }
                p
            }
            Atan2 => {
                let (y, xx) = (x[0], x[1]);
                let r2 = y * y + xx * xx;
                if first {
                    d[0] = xx / r2;
                    d[1] = -y / r2;
                }
                if second {
                    let r4 = r2 * r2;
                    dd[0] = -2.0 * xx * y / r4;
                    dd[1] = (y * y - xx * xx) / r4;
                    dd[2] = 2.0 * xx * y / r4;
                }
                y.atan2(xx)
            }
            Hypot => {
                let (a, b) = (x[0], x[1]);
                let h = a.hypot(b);
                if first {
                    d[0] = a / h;
                    d[1] = b / h;
                }
                if second {
                    let h3 = h * h * h;
                    dd[0] = b * b / h3;
                    dd[1] = -a * b / h3;
                    dd[2] = a * a / h3;
                }
                h
            }
            Min | Max => {
                let (a, b) = (x[0], x[1]);
                let take_a = if *self == Min { a <= b } else { a >= b };
                if first {
                    d[0] = truth(take_a);
                    d[1] = truth(!take_a);
                }
                if second {
                    dd[..3].fill(0.0);
                }
                if a.is_nan() || b.is_nan() {
                    f64::NAN
                } else if take_a {
                    a
                } else {
                    b
                }
            }
            SmoothAbs => {
                let (v, e) = (x[0], x[1]);
                let s = (v * v + e * e).sqrt();
                if first {
                    d[0] = v / s;
                    d[1] = e / s;
                }
                if second {
                    let s3 = s * s * s;
                    dd[0] = e * e / s3;
                    dd[1] = -v * e / s3;
                    dd[2] = v * v / s3;
                }
                s
            }
            Lt | Le | Eq | Ne | And | Or => {
                let (a, b) = (x[0], x[1]);
                if first {
                    d[..2].fill(0.0);
                }
                if second {
                    dd[..3].fill(0.0);
                }
                if a.is_nan() || b.is_nan() {
                    // A comparison with NaN has no truth value: propagate, do not pick a branch.
                    return f64::NAN;
                }
                truth(match *self {
                    Lt => a < b,
                    Le => a <= b,
                    Eq => a == b,
                    Ne => a != b,
                    And => a != 0.0 && b != 0.0,
                    _ => a != 0.0 || b != 0.0,
                })
            }
            Select => {
                let take_a = x[0] != 0.0;
                if first {
                    d[0] = 0.0;
                    d[1] = truth(take_a);
                    d[2] = truth(!take_a);
                }
                if second {
                    dd[..6].fill(0.0);
                }
                if x[0].is_nan() {
                    f64::NAN
                } else if take_a {
                    x[1]
                } else {
                    x[2]
                }
            }
            SmoothMax | SmoothMin => {
                // f = (a + b + sign * s) / 2, s = sqrt(delta^2 + eps^2), delta = a - b.
                let sign = if *self == SmoothMax { 1.0 } else { -1.0 };
                let (a, b, e) = (x[0], x[1], x[2]);
                let delta = a - b;
                let s = (delta * delta + e * e).sqrt();
                if first {
                    d[0] = 0.5 * (1.0 + sign * delta / s);
                    d[1] = 0.5 * (1.0 - sign * delta / s);
                    d[2] = 0.5 * sign * e / s;
                }
                if second {
                    let s3 = s * s * s;
                    let s_dd = 0.5 * sign * e * e / s3; // d2 s / d delta2, halved and signed
                    let s_de = -0.5 * sign * delta * e / s3;
                    let s_ee = 0.5 * sign * delta * delta / s3;
                    dd[0] = s_dd; // (a, a)
                    dd[1] = -s_dd; // (b, a)
                    dd[2] = s_dd; // (b, b)
                    dd[3] = s_de; // (eps, a)
                    dd[4] = -s_de; // (eps, b)
                    dd[5] = s_ee; // (eps, eps)
                }
                0.5 * (a + b + sign * s)
            }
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
