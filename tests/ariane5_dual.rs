//! The Ariane 5 dual-payload missions (issue 9, the seed paper's cases 1, 1a and 2, Tables 1,
//! 3, 4 and 5): the compile summaries of `models/ariane5/case1.ocp`, `case1a.ocp` and
//! `case2.ocp` are snapshotted (text only), and cases 1 and 2 are solved from their own files
//! on their full grids (case 1's is the one the README's main command solves) and checked
//! against the paper with the tolerances: status `Converged`, verification passed,
//! payload 2 within 10 % of Table 5's 2 020 kg (case 1), the second orbit's inclination within
//! 1.5 deg of 93.9 deg (case 2), the empty main stage's splash-down at least 200 km from a
//! continental coast (the coast distance is signed, positive at sea, so the point is also on
//! no land).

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

#[test]
fn case2_solves_from_its_file_near_the_papers_table_5() {
    // Full grid (the file as it is; 28 + 0 SQP iterations and one at the tighter re-solve,
    // about 4.5 s of CPU with the exact Hessian, docs/results.md; with block SR1 its steps
    // ended at the acceptable level after 500 + 76 iterations, crawling along the direction
    // that slides the second burn along the orbit).
    let outcome = solve_converged_and_verified("case2");
    // Paper, Table 5, case 2: inclination of the second orbit 93.9 deg; the issue's
    // acceptance is 1.5 deg.
    let incl = output(&outcome.outputs, "incl2_deg");
    assert!(
        (incl - 93.9).abs() <= 1.5,
        "inclination of orbit 2 {incl} deg against the paper's 93.9 deg"
    );
    // The first orbit is the sun-synchronous one (an equality of the file, here as a check
    // that the solution is the mission's).
    let incl1 = output(&outcome.outputs, "incl1_deg");
    assert!(
        (incl1 - 98.6).abs() <= 1e-6,
        "orbit 1 inclination {incl1} deg"
    );
    // Splash-down at least 200 km from a continental coast, to the SQP's feasibility
    // tolerance; the signed distance is positive at sea, so the point is on no land.
    let coast = output(&outcome.outputs, "splash_coast_km");
    assert!(
        coast >= 200.0 - 1e-3,
        "splash-down {coast} km from the nearest continental coast"
    );
}
