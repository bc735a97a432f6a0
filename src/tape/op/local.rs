//! The value and local partials of every pure operation, one function per operation (or per
//! pair that shares a formula), grouped by family: elementary functions, trigonometry,
//! piecewise functions, arithmetic, binary functions, conditions and selection, smooth
//! variants. [`Op::local`](super::Op::local) dispatches to them in one `match`.
//!
//! Every function has the contract of `Op::local`: it writes `d[..arity]` when
//! `ORDER >= FIRST_ORDER` and `dd[..tri_len(arity)]` when `ORDER == SECOND_ORDER`, and returns
//! the value. They are `#[inline(always)]` so that the hot loops, which call `Op::local` with
//! a constant operation, still compile to the one formula with no call and no second
//! dispatch. Nothing here may change an operation's arithmetic (the order of the floating-point
//! operations decides the solver's iterates).

use super::{truth, Op, FIRST_ORDER, SECOND_ORDER};

// Elementary functions.

#[inline(always)]
pub(super) fn neg<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    if ORDER >= FIRST_ORDER {
        d[0] = -1.0;
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = 0.0;
    }
    -x[0]
}

#[inline(always)]
pub(super) fn sqrt<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    let s = x[0].sqrt();
    if ORDER >= FIRST_ORDER {
        d[0] = 0.5 / s;
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = -0.25 / (s * x[0]);
    }
    s
}

#[inline(always)]
pub(super) fn exp<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    let e = x[0].exp();
    if ORDER >= FIRST_ORDER {
        d[0] = e;
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = e;
    }
    e
}

#[inline(always)]
pub(super) fn log<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    if ORDER >= FIRST_ORDER {
        d[0] = 1.0 / x[0];
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = -1.0 / (x[0] * x[0]);
    }
    x[0].ln()
}

// Trigonometry.

#[inline(always)]
pub(super) fn sin<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    let (s, c) = x[0].sin_cos();
    if ORDER >= FIRST_ORDER {
        d[0] = c;
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = -s;
    }
    s
}

#[inline(always)]
pub(super) fn cos<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    let (s, c) = x[0].sin_cos();
    if ORDER >= FIRST_ORDER {
        d[0] = -s;
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = -c;
    }
    c
}

#[inline(always)]
pub(super) fn tan<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    let t = x[0].tan();
    let sec2 = 1.0 + t * t;
    if ORDER >= FIRST_ORDER {
        d[0] = sec2;
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = 2.0 * t * sec2;
    }
    t
}

/// `asin` (`op == Asin`) or `acos`.
#[inline(always)]
pub(super) fn asin_acos<const ORDER: u8>(
    op: Op,
    x: &[f64; 3],
    d: &mut [f64; 3],
    dd: &mut [f64; 6],
) -> f64 {
    let sign = if op == Op::Asin { 1.0 } else { -1.0 };
    let q = 1.0 - x[0] * x[0];
    if ORDER >= FIRST_ORDER {
        d[0] = sign / q.sqrt();
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = sign * x[0] / (q * q.sqrt());
    }
    if op == Op::Asin {
        x[0].asin()
    } else {
        x[0].acos()
    }
}

#[inline(always)]
pub(super) fn atan<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    let q = 1.0 + x[0] * x[0];
    if ORDER >= FIRST_ORDER {
        d[0] = 1.0 / q;
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = -2.0 * x[0] / (q * q);
    }
    x[0].atan()
}

// Piecewise functions.

#[inline(always)]
pub(super) fn abs<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    if ORDER >= FIRST_ORDER {
        d[0] = if x[0] > 0.0 {
            1.0
        } else if x[0] < 0.0 {
            -1.0
        } else {
            0.0
        };
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = 0.0;
    }
    x[0].abs()
}

#[inline(always)]
pub(super) fn powi<const ORDER: u8>(
    n: i32,
    x: &[f64; 3],
    d: &mut [f64; 3],
    dd: &mut [f64; 6],
) -> f64 {
    if ORDER >= FIRST_ORDER {
        d[0] = if n == 0 {
            0.0
        } else {
            n as f64 * x[0].powi(n - 1)
        };
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = if n == 0 || n == 1 {
            0.0
        } else {
            (n as f64) * ((n - 1) as f64) * x[0].powi(n - 2)
        };
    }
    x[0].powi(n)
}

/// `min` (`op == Min`) or `max`.
#[inline(always)]
pub(super) fn min_max<const ORDER: u8>(
    op: Op,
    x: &[f64; 3],
    d: &mut [f64; 3],
    dd: &mut [f64; 6],
) -> f64 {
    let (a, b) = (x[0], x[1]);
    let take_a = if op == Op::Min { a <= b } else { a >= b };
    if ORDER >= FIRST_ORDER {
        d[0] = truth(take_a);
        d[1] = truth(!take_a);
    }
    if ORDER >= SECOND_ORDER {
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

// Arithmetic.

/// `a + b` (`op == Add`) or `a - b`.
#[inline(always)]
pub(super) fn add_sub<const ORDER: u8>(
    op: Op,
    x: &[f64; 3],
    d: &mut [f64; 3],
    dd: &mut [f64; 6],
) -> f64 {
    let sign = if op == Op::Add { 1.0 } else { -1.0 };
    if ORDER >= FIRST_ORDER {
        d[0] = 1.0;
        d[1] = sign;
    }
    if ORDER >= SECOND_ORDER {
        dd[..3].fill(0.0);
    }
    x[0] + sign * x[1]
}

#[inline(always)]
pub(super) fn mul<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    if ORDER >= FIRST_ORDER {
        d[0] = x[1];
        d[1] = x[0];
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = 0.0;
        dd[1] = 1.0;
        dd[2] = 0.0;
    }
    x[0] * x[1]
}

/// `a * b + c` (`op == MulAdd`) or `a * b - c`.
#[inline(always)]
pub(super) fn mul_add_sub<const ORDER: u8>(
    op: Op,
    x: &[f64; 3],
    d: &mut [f64; 3],
    dd: &mut [f64; 6],
) -> f64 {
    let sign = if op == Op::MulAdd { 1.0 } else { -1.0 };
    if ORDER >= FIRST_ORDER {
        d[0] = x[1];
        d[1] = x[0];
        d[2] = sign;
    }
    if ORDER >= SECOND_ORDER {
        *dd = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
    }
    x[0] * x[1] + sign * x[2]
}

#[inline(always)]
pub(super) fn div<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    let inv = 1.0 / x[1];
    let q = x[0] * inv;
    if ORDER >= FIRST_ORDER {
        d[0] = inv;
        d[1] = -q * inv;
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = 0.0;
        dd[1] = -inv * inv;
        dd[2] = 2.0 * q * inv * inv;
    }
    q
}

// Binary functions.

#[inline(always)]
pub(super) fn powf<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    let (a, b) = (x[0], x[1]);
    let p = a.powf(b);
    // At a = 0 the terms with ln(a) are taken at their limit a -> 0+ (0 for b > 0),
    // so that a constant exponent does not poison the base's derivative.
    let ln_a = if a == 0.0 { 0.0 } else { a.ln() };
    if ORDER >= FIRST_ORDER {
        d[0] = b * a.powf(b - 1.0);
        d[1] = p * ln_a;
    }
    if ORDER >= SECOND_ORDER {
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

#[inline(always)]
pub(super) fn atan2<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    let (y, xx) = (x[0], x[1]);
    let r2 = y * y + xx * xx;
    if ORDER >= FIRST_ORDER {
        d[0] = xx / r2;
        d[1] = -y / r2;
    }
    if ORDER >= SECOND_ORDER {
        let r4 = r2 * r2;
        dd[0] = -2.0 * xx * y / r4;
        dd[1] = (y * y - xx * xx) / r4;
        dd[2] = 2.0 * xx * y / r4;
    }
    y.atan2(xx)
}

#[inline(always)]
pub(super) fn hypot<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    let (a, b) = (x[0], x[1]);
    let h = a.hypot(b);
    if ORDER >= FIRST_ORDER {
        d[0] = a / h;
        d[1] = b / h;
    }
    if ORDER >= SECOND_ORDER {
        let h3 = h * h * h;
        dd[0] = b * b / h3;
        dd[1] = -a * b / h3;
        dd[2] = a * a / h3;
    }
    h
}

// Conditions and selection.

#[inline(always)]
pub(super) fn not<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    if ORDER >= FIRST_ORDER {
        d[0] = 0.0;
    }
    if ORDER >= SECOND_ORDER {
        dd[0] = 0.0;
    }
    if x[0].is_nan() {
        f64::NAN
    } else {
        truth(x[0] == 0.0)
    }
}

/// The binary conditions: `lt`, `le`, `eq`, `ne`, `and`, `or` (`op` says which).
#[inline(always)]
pub(super) fn condition<const ORDER: u8>(
    op: Op,
    x: &[f64; 3],
    d: &mut [f64; 3],
    dd: &mut [f64; 6],
) -> f64 {
    let (a, b) = (x[0], x[1]);
    if ORDER >= FIRST_ORDER {
        d[..2].fill(0.0);
    }
    if ORDER >= SECOND_ORDER {
        dd[..3].fill(0.0);
    }
    if a.is_nan() || b.is_nan() {
        // A comparison with NaN has no truth value: propagate, do not pick a branch.
        return f64::NAN;
    }
    truth(match op {
        Op::Lt => a < b,
        Op::Le => a <= b,
        Op::Eq => a == b,
        Op::Ne => a != b,
        Op::And => a != 0.0 && b != 0.0,
        _ => a != 0.0 || b != 0.0,
    })
}

#[inline(always)]
pub(super) fn select<const ORDER: u8>(x: &[f64; 3], d: &mut [f64; 3], dd: &mut [f64; 6]) -> f64 {
    let take_a = x[0] != 0.0;
    if ORDER >= FIRST_ORDER {
        d[0] = 0.0;
        d[1] = truth(take_a);
        d[2] = truth(!take_a);
    }
    if ORDER >= SECOND_ORDER {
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

// Smooth variants.

#[inline(always)]
pub(super) fn smooth_abs<const ORDER: u8>(
    x: &[f64; 3],
    d: &mut [f64; 3],
    dd: &mut [f64; 6],
) -> f64 {
    let (v, e) = (x[0], x[1]);
    let s = (v * v + e * e).sqrt();
    if ORDER >= FIRST_ORDER {
        d[0] = v / s;
        d[1] = e / s;
    }
    if ORDER >= SECOND_ORDER {
        let s3 = s * s * s;
        dd[0] = e * e / s3;
        dd[1] = -v * e / s3;
        dd[2] = v * v / s3;
    }
    s
}

/// `smooth_max` (`op == SmoothMax`) or `smooth_min`.
#[inline(always)]
pub(super) fn smooth_max_min<const ORDER: u8>(
    op: Op,
    x: &[f64; 3],
    d: &mut [f64; 3],
    dd: &mut [f64; 6],
) -> f64 {
    // f = (a + b + sign * s) / 2, s = sqrt(delta^2 + eps^2), delta = a - b.
    let sign = if op == Op::SmoothMax { 1.0 } else { -1.0 };
    let (a, b, e) = (x[0], x[1], x[2]);
    let delta = a - b;
    let s = (delta * delta + e * e).sqrt();
    if ORDER >= FIRST_ORDER {
        d[0] = 0.5 * (1.0 + sign * delta / s);
        d[1] = 0.5 * (1.0 - sign * delta / s);
        d[2] = 0.5 * sign * e / s;
    }
    if ORDER >= SECOND_ORDER {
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
