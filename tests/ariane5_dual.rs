//! The Ariane 5 dual-payload missions (issue 9, the seed paper's cases 1 and 1a, Tables 1, 3
//! and 5): the compile summaries of `models/ariane5/case1.ocp`, `case1a.ocp` and `case2.ocp`
//! are snapshotted (text only), and case 1 is solved from its own file on its full grid (the
//! one the README's main command solves) and checked against the paper with the issue's
//! tolerances: status `Converged`, verification passed, payload 2 within 10 % of Table 5's
//! 2 020 kg, the empty main stage's splash-down at least 200 km from a continental coast
//! (the coast distance is signed, positive at sea, so the point is also on no land).

mod ariane5_support;

use ariane5_support::{compile_summary, mission, output, solve_converged_and_verified};

#[test]
fn compile_summaries_of_the_dual_payload_missions() {
    for name in ["case1", "case1a", "case2"] {
        insta::assert_snapshot!(format!("ariane5_{name}"), compile_summary(&mission(name)));
    }
}

#[test]
fn case1_converges_from_its_file_near_the_papers_table_5() {
    let outcome = solve_converged_and_verified("case1");
    // Paper, Table 5, case 1.
    let payload2 = output(&outcome.outputs, "payload2_kg");
    assert!(
        (payload2 - 2020.0).abs() <= 0.10 * 2020.0,
        "payload 2 {payload2} kg against the paper's 2 020 kg"
    );
    // The splash-down condition (>= 200 km from a continental coast), to the SQP's
    // feasibility tolerance (1 m on 200 km); positive distances are at sea.
    let coast = output(&outcome.outputs, "splash_coast_km");
    assert!(
        coast >= 200.0 - 1e-3,
        "splash-down {coast} km from the nearest continental coast"
    );
}
