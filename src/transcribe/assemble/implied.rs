//! Path rows implied at a phase's first node: a path constraint whose function an equality
//! fixes at that very point — the phase's own `initial` event, or its predecessor's `final`
//! event carried over by the link — is not placed at the first node. The two rows would be
//! one function at one point (through the link's continuity rows): dependent active gradients
//! with no unique multipliers, on which the SQP crawls (issue 20; the Ariane fairing jettison
//! `heat_flux == heat_flux_max` and the core phase's `heat_flux <= heat_flux_max`). The
//! equality's row is kept, and its multiplier is the pair's.
//!
//! Decides from the IR only (structural equality of the lowered functions, constant bounds);
//! adds no rows or variables.

use super::{constraint_rows, TranscribeOptions};
use crate::ir::{self, Expr, ExprKind, Link, Local, PhaseId, Program};
use crate::lower::same_expr;

/// Whether the path row `expr` with bounds `(lo, hi)` of phase `pid` holds at the phase's
/// first node whenever the rows that fix it there hold.
pub(super) fn implied_at_start(
    program: &Program,
    options: &TranscribeOptions,
    pid: PhaseId,
    expr: &Expr,
    (lo, hi): (f64, f64),
) -> bool {
    let phase = &program.phases[pid];
    let fixed_by = |events: &[ir::Event], tau: f64| {
        events
            .iter()
            .filter(|e| e.tau == tau)
            .any(|e| fixes(program, options, &e.constraints, expr, (lo, hi)))
    };
    if fixed_by(&phase.events, 0.0) {
        return true;
    }
    let Some(link) = &phase.link else {
        return false;
    };
    let predecessor = &program.phases[link.predecessor];
    let same_model = predecessor.model == phase.model
        && predecessor.args.len() == phase.args.len()
        && predecessor
            .args
            .iter()
            .zip(&phase.args)
            .all(|(a, b)| same_expr(a, b));
    same_model
        && carried_over(program, phase.model, expr, link)
        && fixed_by(&predecessor.events, 1.0)
}

/// Whether one of `constraints` is an equality row of the same function at a value inside
/// `(lo, hi)`.
fn fixes(
    program: &Program,
    options: &TranscribeOptions,
    constraints: &[ir::Constraint],
    expr: &Expr,
    (lo, hi): (f64, f64),
) -> bool {
    constraint_rows(program, options, constraints, |_| String::new()).any(|c| {
        let (el, eu) = c.row.bounds;
        el == eu && lo <= el && el <= hi && same_expr(&c.expr, expr)
    })
}

/// Whether `expr` (in the context of `model`) has the same value at the predecessor's end as
/// at this phase's start: it reads the time, constants, parameters, the model's arguments and
/// states the link carries over unchanged, never a control (each phase has its own) or
/// another phase's values.
fn carried_over(program: &Program, model: usize, expr: &Expr, link: &Link) -> bool {
    let recurse = |e: &Expr| carried_over(program, model, e, link);
    match &expr.kind {
        ExprKind::Number(_) | ExprKind::Const(_) | ExprKind::Param(_) | ExprKind::Time => true,
        ExprKind::Local(Local::State(i)) => {
            link.continuous.iter().any(|&(a, b)| a == *i && b == *i)
        }
        ExprKind::Local(Local::ModelLet(k)) => program.models[model]
            .lets
            .get(*k)
            .is_some_and(|l| recurse(&l.value)),
        ExprKind::Local(Local::Arg(_)) => true,
        ExprKind::Local(_) => false,
        ExprKind::Unary(_, a) => recurse(a),
        ExprKind::Sum(terms) | ExprKind::Product(terms) => terms.iter().all(|(_, e)| recurse(e)),
        ExprKind::Pow(a, b) | ExprKind::Compare(_, a, b) => recurse(a) && recurse(b),
        ExprKind::If(c, a, b) => recurse(c) && recurse(a) && recurse(b),
        ExprKind::Logic(_, items)
        | ExprKind::Call(_, items)
        | ExprKind::Builtin(_, items)
        | ExprKind::Table(_, items) => items.iter().all(recurse),
        ExprKind::PhaseValue { .. } | ExprKind::PhaseDuration(_) | ExprKind::PhaseIntegral(..) => {
            false
        }
    }
}
