//! Property tests: for every operation, table kind and builtin, and for random compositions,
//! the tape's forward, reverse and second-order derivatives agree with each other (relative
//! 1e-12) and with central finite differences (relative 1e-5, step 1e-6 (1 + |x|)).

mod tape_common;

use ocp::tape::{
    compile, Builtin, Function, Graph, Interpolation, NodeId, Op, Outside, Table, TapeWorkspace,
};
use proptest::prelude::*;
use std::sync::Arc;
use tape_common::{check_derivatives, near_kink};

const FD_REL: f64 = 1e-5;

/// A point inside each operation's domain and away from its kinks, from raw numbers in
/// [-1, 1]; `None` when the raw numbers fall too close to a kink.
fn point_for(op: Op, raw: &[f64; 3]) -> Option<Vec<f64>> {
    let [a, b, c] = *raw;
    let p = match op {
        Op::Sqrt | Op::Log => vec![0.1 + 5.0 * (a + 1.0)],
        Op::Asin | Op::Acos => vec![0.9 * a],
        Op::Tan => vec![1.2 * a],
        Op::Powi(_) | Op::Abs => {
            if a.abs() < 0.05 {
                return None;
            }
            vec![3.0 * a]
        }
        Op::Powf => vec![0.1 + 2.5 * (a + 1.0), 3.0 * b],
        Op::Div => {
            if b.abs() < 0.05 {
                return None;
            }
            vec![4.0 * a, 4.0 * b]
        }
        Op::Atan2 | Op::Hypot => {
            // atan2(y, x) jumps by 2 pi across y = 0 for x < 0: keep finite differences off
            // the branch cut as well as off the origin.
            if a.abs() + b.abs() < 0.1 || (op == Op::Atan2 && b < 0.0 && a.abs() < 0.05) {
                return None;
            }
            vec![3.0 * a, 3.0 * b]
        }
        Op::Min | Op::Max | Op::Lt | Op::Le | Op::Eq | Op::Ne => {
            if (a - b).abs() < 0.05 {
                return None;
            }
            vec![3.0 * a, 3.0 * b]
        }
        Op::And | Op::Or | Op::Not => {
            // Away from 0 and from +-0.5 alike, so a perturbation changes no truth value;
            // a value of exactly 0 cannot be drawn this way, `false` comes in compositions.
            vec![a.signum() * (0.5 + a.abs()), b.signum() * (0.5 + b.abs())]
        }
        Op::Select => vec![if a > 0.0 { 1.0 } else { -1.0 }, 3.0 * b, 3.0 * c],
        Op::SmoothAbs => vec![3.0 * a, 0.1 + (b + 1.0)],
        Op::SmoothMax | Op::SmoothMin => vec![3.0 * a, 3.0 * b, 0.1 + (c + 1.0)],
        _ => vec![3.0 * a, 3.0 * b, 3.0 * c],
    };
    let n = op.fixed_arity().unwrap_or(p.len());
    Some(p.into_iter().take(n).collect())
}

/// `op` applied to the inputs directly, and also composed with itself through a smooth inner
/// map so the chain rule is exercised: outputs `op(x)` and `op(x) * sin(x0) + op(x)^2`.
fn single_op_tape(op: Op, n: usize) -> Function {
    let mut g = Graph::new(n);
    let inputs: Vec<NodeId> = (0..n).map(|i| g.input(i)).collect();
    let y = g.apply(op, &inputs).expect("arity from fixed_arity");
    let s = g.sin(inputs[0]);
    let ys = g.mul(y, s);
    let y2 = g.powi(y, 2);
    let z = g.add(ys, y2);
    compile(&g, &[y, z]).expect("outputs belong to the graph")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn every_operation_agrees_with_finite_differences(
        raw in prop::array::uniform3(-1.0f64..1.0),
        w in prop::array::uniform2(-2.0f64..2.0),
    ) {
        for &op in ocp::tape::PURE_OPS {
            let Some(x) = point_for(op, &raw) else { continue };
            let tape = single_op_tape(op, x.len());
            if let Err(message) = check_derivatives(&tape, &x, &w, FD_REL) {
                return Err(TestCaseError::fail(format!("{op} at {x:?}: {message}")));
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Tables.

fn tables() -> Vec<Table> {
    let x = vec![0.0, 0.7, 1.5, 2.0, 3.2, 4.0];
    let y = vec![1.0, 1.4, 0.9, 0.2, 0.5, 2.0];
    let gx = vec![0.0, 1.0, 2.5, 4.0];
    let gy = vec![-1.0, 0.0, 0.5, 2.0];
    let z: Vec<f64> = gx
        .iter()
        .flat_map(|&a: &f64| {
            gy.iter()
                .map(move |&b: &f64| (a * 0.7).sin() + b * b * 0.3 - a * b * 0.2)
        })
        .collect();
    let mut out = Vec::new();
    for outside in [Outside::Clamp, Outside::Extrapolate] {
        for kind in [
            Interpolation::Linear,
            Interpolation::Pchip,
            Interpolation::Spline,
        ] {
            out.push(
                Table::new_1d("t1", x.clone(), y.clone(), kind, outside).expect("valid table"),
            );
        }
        for kind in [Interpolation::Linear, Interpolation::Pchip] {
            out.push(
                Table::new_2d("t2", gx.clone(), gy.clone(), z.clone(), kind, outside)
                    .expect("valid table"),
            );
        }
    }
    out
}

fn distance_to_knots(v: f64, knots: &[f64]) -> f64 {
    knots
        .iter()
        .map(|k| (v - k).abs())
        .fold(f64::INFINITY, f64::min)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn every_table_kind_agrees_with_finite_differences(
        a in -1.0f64..5.0,
        b in -2.0f64..3.0,
        w in prop::array::uniform2(-2.0f64..2.0),
    ) {
        // Piecewise forms: away from the knots (and the clamp boundaries, which are knots).
        prop_assume!(distance_to_knots(a, &[0.0, 0.7, 1.5, 2.0, 3.2, 4.0, 1.0, 2.5]) > 1e-3);
        prop_assume!(distance_to_knots(b, &[-1.0, 0.0, 0.5, 2.0]) > 1e-3);
        for table in tables() {
            let label = format!("{} {} {}", table.name(), table.interpolation(), table.outside());
            let n = table.n_args();
            let mut g = Graph::new(n);
            let inputs: Vec<NodeId> = (0..n).map(|i| g.input(i)).collect();
            let id = g.add_table(table);
            let y = g.lookup(id, &inputs).expect("arity matches");
            let e = g.exp(y);
            let tape = compile(&g, &[y, e]).expect("outputs belong to the graph");
            let x = if n == 1 { vec![a] } else { vec![a, b] };
            if let Err(message) = check_derivatives(&tape, &x, &w, FD_REL) {
                return Err(TestCaseError::fail(format!("{label} at {x:?}: {message}")));
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Builtins (test implementations with closed-form derivatives).

/// `f(x, y) = x exp(-y^2)`.
struct Bump;

impl Builtin for Bump {
    fn name(&self) -> &str {
        "bump"
    }
    fn n_args(&self) -> usize {
        2
    }
    fn eval(&self, args: &[f64], grad: &mut [f64], hess: &mut [f64]) -> Result<f64, String> {
        let (x, y) = (args[0], args[1]);
        let e = (-y * y).exp();
        grad[0] = e;
        grad[1] = -2.0 * x * y * e;
        hess[0] = 0.0;
        hess[1] = -2.0 * y * e;
        hess[2] = x * (4.0 * y * y - 2.0) * e;
        Ok(x * e)
    }
}

/// `f(a, b, c, d) = a b c + sin(d) a + exp(0.1 b d)`: four arguments, to exercise calls
/// wider than an instruction's inline argument slots.
struct Blend4;

impl Builtin for Blend4 {
    fn name(&self) -> &str {
        "blend4"
    }
    fn n_args(&self) -> usize {
        4
    }
    fn eval(&self, args: &[f64], grad: &mut [f64], hess: &mut [f64]) -> Result<f64, String> {
        let [a, b, c, d] = [args[0], args[1], args[2], args[3]];
        let e = (0.1 * b * d).exp();
        let (s, co) = d.sin_cos();
        grad.copy_from_slice(&[b * c + s, a * c + 0.1 * d * e, a * b, co * a + 0.1 * b * e]);
        hess.copy_from_slice(&[
            0.0,
            c,
            0.01 * d * d * e,
            b,
            a,
            0.0,
            co,
            0.1 * e + 0.01 * b * d * e,
            0.0,
            -s * a + 0.01 * b * b * e,
        ]);
        Ok(a * b * c + s * a + e)
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn builtins_agree_with_finite_differences(
        x in prop::array::uniform4(-2.0f64..2.0),
        w in prop::array::uniform2(-2.0f64..2.0),
    ) {
        let builtins: Vec<Arc<dyn Builtin>> = vec![Arc::new(Bump), Arc::new(Blend4)];
        for builtin in builtins {
            let n = builtin.n_args();
            let name = builtin.name().to_string();
            let mut g = Graph::new(n);
            let inputs: Vec<NodeId> = (0..n).map(|i| g.input(i)).collect();
            let id = g.add_builtin(builtin);
            // Call it on inputs and on a composed argument (chain rule through the builtin).
            let y = g.call(id, &inputs).expect("arity matches");
            let s = g.sin(inputs[0]);
            let mut shifted = inputs.clone();
            shifted[0] = g.mul(s, inputs[1]);
            let z0 = g.call(id, &shifted).expect("arity matches");
            let z = g.mul(z0, y);
            let tape = compile(&g, &[y, z]).expect("outputs belong to the graph");
            if let Err(message) = check_derivatives(&tape, &x[..n], &w, FD_REL) {
                return Err(TestCaseError::fail(format!("{name} at {x:?}: {message}")));
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Random compositions.

#[derive(Clone, Debug)]
enum Expr {
    Input(usize),
    Constant(f64),
    Unary(usize, Box<Expr>),
    Binary(usize, Box<Expr>, Box<Expr>),
    /// `if a < b then c else d`
    IfLess(Box<Expr>, Box<Expr>, Box<Expr>, Box<Expr>),
}

const N_INPUTS: usize = 3;
const N_UNARY: usize = 12;
const N_BINARY: usize = 11;

fn expr_strategy() -> impl Strategy<Value = Expr> {
    let leaf = prop_oneof![
        (0..N_INPUTS).prop_map(Expr::Input),
        (-2.0f64..2.0).prop_map(Expr::Constant),
    ];
    leaf.prop_recursive(4, 24, 4, |inner| {
        prop_oneof![
            (0..N_UNARY, inner.clone()).prop_map(|(k, e)| Expr::Unary(k, Box::new(e))),
            (0..N_BINARY, inner.clone(), inner.clone()).prop_map(|(k, a, b)| Expr::Binary(
                k,
                Box::new(a),
                Box::new(b)
            )),
            (inner.clone(), inner.clone(), inner.clone(), inner).prop_map(|(a, b, c, d)| {
                Expr::IfLess(Box::new(a), Box::new(b), Box::new(c), Box::new(d))
            }),
        ]
    })
}

/// Builds `e` with every operation kept inside its domain by a smooth guard.
fn build(g: &mut Graph, e: &Expr) -> NodeId {
    match e {
        Expr::Input(i) => g.input(*i),
        Expr::Constant(c) => g.constant(*c),
        Expr::Unary(k, a) => {
            let a = build(g, a);
            let one = g.constant(1.0);
            match k {
                0 => g.neg(a),
                1 => g.sin(a),
                2 => g.cos(a),
                3 => g.atan(a),
                4 => {
                    let a2 = g.powi(a, 2);
                    let s = g.add(a2, one);
                    g.sqrt(s)
                }
                5 => {
                    let a2 = g.mul(a, a);
                    let s = g.add(one, a2);
                    g.log(s)
                }
                6 => {
                    let s = g.sin(a);
                    g.exp(s)
                }
                7 => g.powi(a, 3),
                8 => {
                    let s = g.sin(a);
                    let c = g.constant(0.9);
                    let t = g.mul(c, s);
                    g.asin(t)
                }
                9 => {
                    let s = g.cos(a);
                    let c = g.constant(0.8);
                    let t = g.mul(c, s);
                    g.acos(t)
                }
                10 => {
                    let t = g.atan(a);
                    g.tan(t)
                }
                _ => {
                    let one = g.constant(1.0);
                    let s = g.smooth_abs(a, one);
                    g.powi(s, -1)
                }
            }
        }
        Expr::Binary(k, a, b) => {
            let (a, b) = (build(g, a), build(g, b));
            let one = g.constant(1.0);
            match k {
                0 => g.add(a, b),
                1 => g.sub(a, b),
                2 => g.mul(a, b),
                3 => {
                    let s = g.smooth_abs(b, one);
                    g.div(a, s)
                }
                4 => {
                    let half = g.constant(0.5);
                    let s = g.smooth_abs(b, half);
                    g.hypot(a, s)
                }
                5 => {
                    let s = g.smooth_abs(b, one);
                    g.atan2(a, s)
                }
                6 => {
                    let base = g.smooth_abs(a, one);
                    let s = g.sin(b);
                    g.powf(base, s)
                }
                7 => {
                    let eps = g.constant(0.3);
                    g.smooth_max(a, b, eps)
                }
                8 => {
                    let eps = g.constant(0.3);
                    g.smooth_min(a, b, eps)
                }
                9 => g.min(a, b),
                _ => g.max(a, b),
            }
        }
        Expr::IfLess(a, b, c, d) => {
            let (a, b, c, d) = (build(g, a), build(g, b), build(g, c), build(g, d));
            let cond = g.lt(a, b);
            g.select(cond, c, d)
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn random_compositions_agree_with_finite_differences(
        e1 in expr_strategy(),
        e2 in expr_strategy(),
        x in prop::array::uniform3(-2.0f64..2.0),
        w in prop::array::uniform2(-2.0f64..2.0),
    ) {
        let mut g = Graph::new(N_INPUTS);
        let (y1, y2) = (build(&mut g, &e1), build(&mut g, &e2));
        let tape = compile(&g, &[y1, y2]).expect("outputs belong to the graph");
        let mut ws = TapeWorkspace::new(&tape);
        prop_assume!(!near_kink(&tape, &mut ws, &x, 1e-3));
        if let Err(message) = check_derivatives(&tape, &x, &w, FD_REL) {
            return Err(TestCaseError::fail(format!("{message}\n{tape}")));
        }
    }
}
