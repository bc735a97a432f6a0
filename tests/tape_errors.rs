//! Domain problems are errors naming the instruction's span and what went wrong, never panics
//! and never NaNs passed on; a NaN in an untaken branch is not an error.

use ocp::diag::{FileId, Span};
use ocp::tape::{compile, Builtin, Graph, Interpolation, Outside, Table, TapeWorkspace};
use std::sync::Arc;

fn span(start: usize, end: usize) -> Span {
    Span::new(FileId(0), start..end)
}

/// `f(x) = op(x) + 1` with the op's node carrying span 10..20; evaluated at `x`.
fn first_error(
    build: impl Fn(&mut Graph, ocp::tape::NodeId) -> ocp::tape::NodeId,
    x: f64,
    derivative: bool,
) -> ocp::tape::EvalError {
    let mut g = Graph::new(1);
    let input = g.named_input(0, "h");
    g.set_span(Some(span(10, 20)));
    let y = build(&mut g, input);
    g.set_span(Some(span(30, 40)));
    let one = g.constant(1.0);
    let out = g.add(y, one);
    let tape = compile(&g, &[out]).expect("outputs belong to the graph");
    let mut ws = TapeWorkspace::new(&tape);
    let mut f = [0.0];
    let mut jac = [0.0];
    let result = if derivative {
        tape.jacobian(&mut ws, &[x], &mut f, &mut jac)
    } else {
        tape.eval(&mut ws, &[x], &mut f)
    };
    result.expect_err("the evaluation must fail")
}

#[test]
fn sqrt_of_a_negative_names_the_span() {
    let e = first_error(|g, x| g.sqrt(x), -4.0, false);
    assert_eq!(e.message, "sqrt of a negative number (-4.0)");
    assert_eq!(e.span, Some(span(10, 20)));
}

#[test]
fn log_of_zero_and_acos_out_of_range() {
    assert_eq!(
        first_error(|g, x| g.log(x), 0.0, false).message,
        "log of zero"
    );
    assert_eq!(
        first_error(|g, x| g.acos(x), 1.5, false).message,
        "acos of a value outside [-1, 1] (1.5)"
    );
    assert_eq!(
        first_error(
            |g, x| {
                let one = g.constant(1.0);
                g.div(one, x)
            },
            0.0,
            false
        )
        .message,
        "division by zero"
    );
}

#[test]
fn infinite_derivative_is_an_error_of_the_derivative() {
    // sqrt(0) = 0 is a fine value; its derivative is not.
    let e = first_error(|g, x| g.sqrt(x), 0.0, true);
    assert_eq!(e.message, "sqrt is not differentiable at 0");
    assert_eq!(e.span, Some(span(10, 20)));
}

#[test]
fn nan_input_is_named() {
    let e = first_error(|g, x| g.exp(x), f64::NAN, false);
    assert_eq!(e.message, "input 0 (h) is NaN");
}

#[test]
fn strict_table_out_of_range_names_the_table_and_value() {
    let table = Table::new_1d(
        "cd0",
        vec![0.0, 1.0, 2.0],
        vec![0.3, 0.5, 0.4],
        Interpolation::Pchip,
        Outside::Strict,
    )
    .expect("valid table");
    let e = first_error(
        |g, x| {
            let id = g.add_table(table.clone());
            g.lookup(id, &[x]).expect("one argument")
        },
        2.5,
        false,
    );
    assert_eq!(e.message, "table `cd0`: argument 1 = 2.5 is outside [0, 2]");
    assert_eq!(e.span, Some(span(10, 20)));
}

struct Picky;

impl Builtin for Picky {
    fn name(&self) -> &str {
        "us76_density"
    }
    fn n_args(&self) -> usize {
        1
    }
    fn eval(&self, args: &[f64], grad: &mut [f64], hess: &mut [f64]) -> Result<f64, String> {
        if args[0] > 1.0e6 {
            return Err(format!("altitude {} m is above 1000 km", args[0]));
        }
        grad[0] = 1.0;
        hess[0] = 0.0;
        Ok(args[0])
    }
}

#[test]
fn builtin_errors_carry_the_builtin_name_and_span() {
    let e = first_error(
        |g, x| {
            let id = g.add_builtin(Arc::new(Picky));
            g.call(id, &[x]).expect("one argument")
        },
        2.0e6,
        false,
    );
    assert_eq!(
        e.message,
        "us76_density: altitude 2000000 m is above 1000 km"
    );
    assert_eq!(e.span, Some(span(10, 20)));
}

#[test]
fn nan_in_the_untaken_branch_is_not_an_error() {
    // if x > 0 then sqrt(x) else -x, at x = -4: sqrt(-4) is NaN but not selected.
    let mut g = Graph::new(1);
    let x = g.input(0);
    let zero = g.constant(0.0);
    let cond = g.gt(x, zero);
    let root = g.sqrt(x);
    let minus = g.neg(x);
    let y = g.select(cond, root, minus);
    let tape = compile(&g, &[y]).expect("outputs belong to the graph");
    let mut ws = TapeWorkspace::new(&tape);
    let (mut f, mut jac) = ([0.0], [0.0]);
    for strategy in [
        ocp::tape::JacobianStrategy::SparseForward,
        ocp::tape::JacobianStrategy::DenseForward,
        ocp::tape::JacobianStrategy::Reverse,
    ] {
        tape.jacobian_with(strategy, &mut ws, &[-4.0], &mut f, &mut jac)
            .expect("the taken branch is finite");
        assert_eq!((f[0], jac[0]), (4.0, -1.0));
    }
    let (mut grad, mut hess) = ([0.0], [0.0]);
    tape.hessian(&mut ws, &[-4.0], &[1.0], &mut f, &mut grad, &mut hess)
        .expect("finite");
    assert_eq!((grad[0], hess[0]), (-1.0, 0.0));
    // The other branch, at x = 4: sqrt(4) = 2, derivative 1/4, second derivative -1/32.
    tape.hessian(&mut ws, &[4.0], &[1.0], &mut f, &mut grad, &mut hess)
        .expect("finite");
    assert_eq!((f[0], grad[0], hess[0]), (2.0, 0.25, -1.0 / 32.0));
}

#[test]
fn wrong_buffer_sizes_are_errors() {
    let mut g = Graph::new(2);
    let (a, b) = (g.input(0), g.input(1));
    let y = g.mul(a, b);
    let tape = compile(&g, &[y]).expect("outputs belong to the graph");
    let mut ws = TapeWorkspace::new(&tape);
    let mut f = [0.0];
    assert!(tape.eval(&mut ws, &[1.0], &mut f).is_err());
    let mut jac = [0.0; 3];
    assert!(tape
        .jacobian(&mut ws, &[1.0, 2.0], &mut f, &mut jac)
        .is_err());
    let other = compile(&g, &[a]).expect("outputs belong to the graph");
    assert!(
        other.eval(&mut ws, &[1.0, 2.0], &mut f).is_err(),
        "a workspace of another tape"
    );
}

#[test]
fn nan_condition_is_reported_not_branched_on() {
    // if x > 0 then 1 else 2, at x = NaN: the comparison has no truth value.
    let mut g = Graph::new(1);
    let x = g.input(0);
    g.set_span(Some(span(5, 9)));
    let zero = g.constant(0.0);
    let cond = g.gt(x, zero);
    g.set_span(None);
    let (one, two) = (g.constant(1.0), g.constant(2.0));
    let y = g.select(cond, one, two);
    let tape = compile(&g, &[y]).expect("outputs belong to the graph");
    let mut ws = TapeWorkspace::new(&tape);
    let mut f = [0.0];
    let e = tape
        .eval(&mut ws, &[f64::NAN], &mut f)
        .expect_err("NaN must not pick a branch");
    assert_eq!(e.message, "input 0 is NaN");
    let mut g2 = Graph::new(1);
    let x2 = g2.input(0);
    let minus = g2.constant(-1.0);
    g2.set_span(Some(span(5, 9)));
    let root = g2.sqrt(x2);
    let cond2 = g2.lt(root, minus);
    g2.set_span(None);
    let y2 = g2.select(cond2, minus, x2);
    let tape2 = compile(&g2, &[y2]).expect("outputs belong to the graph");
    let mut ws2 = TapeWorkspace::new(&tape2);
    let e2 = tape2
        .eval(&mut ws2, &[-4.0], &mut f)
        .expect_err("sqrt(-4) feeds the condition");
    assert_eq!(e2.message, "sqrt of a negative number (-4.0)");
    assert_eq!(e2.span, Some(span(5, 9)));
}

#[test]
fn the_error_is_blamed_on_the_taken_branch() {
    // if x > 0 then sqrt(x) else log(x), at x = -1: both branches are NaN, log is the one used.
    let mut g = Graph::new(1);
    let x = g.input(0);
    let zero = g.constant(0.0);
    let cond = g.gt(x, zero);
    g.set_span(Some(span(1, 2)));
    let root = g.sqrt(x);
    g.set_span(Some(span(3, 4)));
    let log = g.log(x);
    let y = g.select(cond, root, log);
    let tape = compile(&g, &[y]).expect("outputs belong to the graph");
    let mut ws = TapeWorkspace::new(&tape);
    let mut f = [0.0];
    let e = tape.eval(&mut ws, &[-1.0], &mut f).expect_err("log(-1)");
    assert_eq!(
        (e.message.as_str(), e.span),
        ("log of a negative number (-1.0)", Some(span(3, 4)))
    );
}
