//! Structural equality of IR expressions with spans ignored: two `P.integral(u^2)` written in
//! different places are one integral, and `lo == x` stored with the bound twice is one bound.
//!
//! Kinds, dimensions, ids and numbers (by bit pattern, so `0` and `-0` differ: never merging
//! too much is what matters) must all agree. Knows nothing of what the expressions mean.

use crate::ir::{Expr, ExprKind};

pub(crate) fn same_expr(a: &Expr, b: &Expr) -> bool {
    a.dim == b.dim && same_kind(&a.kind, &b.kind)
}

fn same_list(a: &[Expr], b: &[Expr]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same_expr(x, y))
}

fn same_terms(a: &[(bool, Expr)], b: &[(bool, Expr)]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|((i, x), (j, y))| i == j && same_expr(x, y))
}

fn same_kind(a: &ExprKind, b: &ExprKind) -> bool {
    use ExprKind as K;
    match (a, b) {
        (K::Number(x), K::Number(y)) => x.to_bits() == y.to_bits(),
        (K::Const(x), K::Const(y)) | (K::Param(x), K::Param(y)) => x == y,
        (K::Time, K::Time) => true,
        (K::Local(x), K::Local(y)) => x == y,
        (K::Unary(o, x), K::Unary(p, y)) => o == p && same_expr(x, y),
        (K::Sum(x), K::Sum(y)) | (K::Product(x), K::Product(y)) => same_terms(x, y),
        (K::Pow(a1, b1), K::Pow(a2, b2)) => same_expr(a1, a2) && same_expr(b1, b2),
        (K::Compare(o, a1, b1), K::Compare(p, a2, b2)) => {
            o == p && same_expr(a1, a2) && same_expr(b1, b2)
        }
        (K::Logic(o, x), K::Logic(p, y)) => o == p && same_list(x, y),
        (K::If(c1, a1, b1), K::If(c2, a2, b2)) => {
            same_expr(c1, c2) && same_expr(a1, a2) && same_expr(b1, b2)
        }
        (K::Call(f, x), K::Call(g, y)) | (K::Table(f, x), K::Table(g, y)) => {
            f == g && same_list(x, y)
        }
        (K::Builtin(f, x), K::Builtin(g, y)) => f == g && same_list(x, y),
        (
            K::PhaseValue {
                phase: p1,
                point: t1,
                var: v1,
            },
            K::PhaseValue {
                phase: p2,
                point: t2,
                var: v2,
            },
        ) => p1 == p2 && t1 == t2 && v1 == v2,
        (K::PhaseDuration(p), K::PhaseDuration(q)) => p == q,
        (K::PhaseIntegral(p, x), K::PhaseIntegral(q, y)) => p == q && same_expr(x, y),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::{FileId, Span};
    use crate::ir::{Dim, Local};

    fn at(kind: ExprKind, start: usize) -> Expr {
        Expr {
            kind,
            dim: Dim::NONE,
            span: Span::new(FileId(0), start..start + 1),
        }
    }

    fn u_squared(start: usize) -> Expr {
        at(
            ExprKind::Pow(
                Box::new(at(ExprKind::Local(Local::Control(0)), start)),
                Box::new(at(ExprKind::Number(2.0), start + 2)),
            ),
            start,
        )
    }

    #[test]
    fn spans_do_not_matter_but_everything_else_does() {
        assert!(same_expr(&u_squared(0), &u_squared(40)));
        let mut cubed = u_squared(0);
        if let ExprKind::Pow(_, e) = &mut cubed.kind {
            e.kind = ExprKind::Number(3.0);
        }
        assert!(!same_expr(&u_squared(0), &cubed));
        let mut state = u_squared(0);
        if let ExprKind::Pow(b, _) = &mut state.kind {
            b.kind = ExprKind::Local(Local::State(0));
        }
        assert!(!same_expr(&u_squared(0), &state));
        let mut other_dim = u_squared(0);
        other_dim.dim = Dim::TIME;
        assert!(!same_expr(&u_squared(0), &other_dim));
    }
}
