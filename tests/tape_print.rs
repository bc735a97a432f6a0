//! Snapshot tests of printed tapes for two small models: the printouts show common
//! subexpressions computed once and constant expressions folded to one constant. Each test
//! also counts the instructions directly, so the sharing is checked independently of the text.

mod tape_common;

use ocp::tape::{compile, Graph, Op};

#[test]
fn goddard_tape_printout() {
    let tape = tape_common::goddard_tape();
    // h0 = 1 folds away: (h - 1) * 500 / 1 keeps no division, h0 / h stays (1 / h).
    let divs = tape
        .instructions()
        .iter()
        .filter(|i| i.op == Op::Div)
        .count();
    assert_eq!(divs, 3, "1/h, (T - D - m g)/m and T/c");
    insta::assert_snapshot!(tape.to_string());
}

/// Brachistochrone, written the way a user would: `g` as a constant expression, `cos(theta)`
/// written twice, `v * sin(theta)` and `sin(theta) * v` both used.
#[test]
fn brachistochrone_tape_shows_cse_and_folding() {
    let mut g = Graph::new(3);
    let _x = g.named_input(0, "x");
    let v = g.named_input(1, "v");
    let theta = g.named_input(2, "theta");
    let two = g.constant(2.0);
    let half_g = g.constant(4.903325);
    let gravity = g.mul(two, half_g); // folds to 9.80665
    let s = g.sin(theta);
    let x_dot = g.mul(v, s);
    let c1 = g.cos(theta);
    let y_dot = g.mul(v, c1);
    let c2 = g.cos(theta); // the same node as c1
    let v_dot = g.mul(gravity, c2);
    let s_again = g.sin(theta);
    let check = g.mul(s_again, v); // commutative: the same node as x_dot
    assert_eq!(c1, c2);
    assert_eq!(check, x_dot);
    let zero = g.constant(0.0);
    let x_dot_plus_0 = g.add(x_dot, zero);
    let tape = compile(&g, &[x_dot_plus_0, y_dot, v_dot, check])
        .expect("outputs belong to the graph")
        .with_output_names(&["der_x", "der_y", "der_v", "check"]);
    assert_eq!(tape.n_instructions(), 5, "sin, cos and three products");
    assert_eq!(tape.n_constants(), 1, "only the folded g remains");
    insta::assert_snapshot!(tape.to_string());
}

#[test]
fn dead_code_is_removed() {
    let mut g = Graph::new(2);
    let (a, b) = (g.input(0), g.input(1));
    let unused = g.exp(a);
    let _also_unused = g.mul(unused, b);
    let y = g.add(a, b);
    let tape = compile(&g, &[y]).expect("outputs belong to the graph");
    assert_eq!(tape.n_instructions(), 1);
    assert_eq!(tape.to_string(), "tape: 2 inputs, 0 constants, 1 instructions, 1 outputs\n%0 = input 0\n%1 = input 1\n%2 = add %0 %1\nout 0 = %2\n");
}
