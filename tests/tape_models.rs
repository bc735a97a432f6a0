//! The Goddard (COPS) and Delta III dynamics built with the graph API: the tape's values and
//! Jacobians (every strategy) equal the hand-written equations and hand-derived Jacobians of
//! `tape_common`, and the derivatives pass the finite-difference checks.

mod tape_common;

use ocp::tape::{JacobianStrategy, TapeWorkspace};
use tape_common::*;

#[test]
fn goddard_tape_jacobian_equals_the_hand_derived_one() {
    let tape = goddard_tape();
    let mut ws = TapeWorkspace::new(&tape);
    // Points along a typical COPS trajectory: lift-off, max drag, near burnout.
    let points = [
        [1.0, 0.0, 1.0, 3.5],
        [1.005, 0.08, 0.85, 2.0],
        [1.01, 0.05, 0.62, 0.3],
    ];
    for x in points {
        let (f_hand, j_hand) = goddard_hand(&x);
        for strategy in [
            JacobianStrategy::SparseForward,
            JacobianStrategy::DenseForward,
            JacobianStrategy::Reverse,
        ] {
            let mut f = [0.0; 3];
            let mut jac = [0.0; 12];
            tape.jacobian_with(strategy, &mut ws, &x, &mut f, &mut jac)
                .expect("finite at these points");
            for k in 0..3 {
                assert!(
                    close(f[k], f_hand[k], 1e-14, 1e-300),
                    "f[{k}] {} vs {}",
                    f[k],
                    f_hand[k]
                );
            }
            for k in 0..12 {
                assert!(
                    close(jac[k], j_hand[k], 1e-13, 1e-12),
                    "{strategy:?} J[{k}] {} vs {}",
                    jac[k],
                    j_hand[k]
                );
            }
        }
        check_derivatives(&tape, &x, &[0.3, -1.0, 2.0], 1e-5).expect("derivatives agree");
    }
    // Structure: h' = v only, m' = -T/c only, v' on everything.
    let pattern = tape.jacobian_pattern();
    assert_eq!(pattern.row(0), &[1]);
    assert_eq!(pattern.row(1), &[0, 1, 2, 3]);
    assert_eq!(pattern.row(2), &[3]);
}

#[test]
fn delta3_tape_jacobian_equals_the_hand_derived_one() {
    let tape = delta3_tape();
    let mut ws = TapeWorkspace::new(&tape);
    let base = delta3_point();
    let mut high = base;
    high[0] *= 1.05; // 340 km up: thin air, same equations
    high[4] = 7000.0;
    high[6] = 180_000.0;
    for x in [base, high] {
        let mut f_hand = [0.0; 7];
        let mut j_hand = [0.0; 70];
        delta3_rhs_jacobian(&x, &mut f_hand, &mut j_hand);
        let mut f_rhs = [0.0; 7];
        delta3_rhs(&x, &mut f_rhs);
        assert_eq!(f_rhs, f_hand, "the two hand-written functions agree");
        let j_scale = j_hand.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for strategy in [
            JacobianStrategy::SparseForward,
            JacobianStrategy::DenseForward,
            JacobianStrategy::Reverse,
        ] {
            let mut f = [0.0; 7];
            let mut jac = [0.0; 70];
            tape.jacobian_with(strategy, &mut ws, &x, &mut f, &mut jac)
                .expect("finite");
            for k in 0..7 {
                assert!(
                    close(f[k], f_hand[k], 1e-13, 1e-12),
                    "f[{k}] {} vs {}",
                    f[k],
                    f_hand[k]
                );
            }
            for k in 0..70 {
                // Entries range over many orders of magnitude (gravity gradient ~1e-6,
                // thrust/m ~20): each to 1e-11 of itself, plus 1e-14 of the largest.
                assert!(
                    close(jac[k], j_hand[k], 1e-11, 1e-3 * j_scale),
                    "{strategy:?} J[{}, {}] {} vs {}",
                    k / 10,
                    k % 10,
                    jac[k],
                    j_hand[k]
                );
            }
        }
        let w = [0.1, -0.2, 0.3, 1.0, -1.0, 0.5, 2.0];
        check_derivatives(&tape, &x, &w, 1e-5).expect("derivatives agree");
    }
    let pattern = tape.jacobian_pattern();
    assert_eq!(pattern.row(0), &[3]);
    assert_eq!(pattern.row(3), &[0, 1, 2, 3, 4, 5, 6, 7]);
    assert_eq!(pattern.row(5), &[0, 1, 2, 3, 4, 5, 6, 9]);
    assert!(pattern.row(6).is_empty(), "the mass rate is a constant");
    // Hessian structure, from the equations: u enters as (T / m) u, so u_j pairs with m only.
    let hessian = tape.hessian_pattern();
    for j in 7..10 {
        assert!(hessian.contains(j, 6), "u{} x m", j - 7);
        assert_eq!(hessian.row(j), &[6], "u{} pairs with m only", j - 7);
    }
    assert!(hessian.contains(6, 6), "1 / m is nonlinear in m");
    assert!(
        hessian.contains(2, 0),
        "gravity couples the position components"
    );
    assert!(
        hessian.contains(5, 3),
        "drag couples the velocity components"
    );
}
