//! The Ariane 5 single-payload study (issue 8, the seed paper's Tables 6 and 7): the compile
//! summaries of the five missions in `models/ariane5/` are snapshotted (text only), and
//! `single_a` is solved from its own file on its full grid and checked against the paper's
//! Table 7 with the tolerances: status `Converged`, verification passed, payload
//! within 10 % of 14 162 kg, splash-down longitude within 0.1 deg of 54 deg, perigee altitude
//! at stage separation within 150 km of -1 286 km.

mod ariane5_support;

use ariane5_support::{compile_summary, mission, output, solve_converged_and_verified};

#[test]
fn compile_summaries_of_the_five_single_payload_missions() {
    for name in [
        "single_free",
        "single_a",
        "single_b",
        "single_c",
        "single_d",
    ] {
        insta::assert_snapshot!(format!("ariane5_{name}"), compile_summary(&mission(name)));
    }
}

#[test]
fn single_a_converges_from_its_file_near_the_papers_table_7() {
    let outcome = solve_converged_and_verified("single_a");
    // Paper, Table 7, case a.
    let payload = output(&outcome.outputs, "payload_kg");
    assert!(
        (payload - 14162.0).abs() <= 0.10 * 14162.0,
        "payload {payload} kg against the paper's 14 162 kg"
    );
    let lon = output(&outcome.outputs, "splash_lon_deg");
    assert!(
        (lon - 54.0).abs() <= 0.1,
        "splash-down longitude {lon} deg against 54 deg"
    );
    let perigee = output(&outcome.outputs, "sep_perigee_km");
    assert!(
        (perigee + 1286.0).abs() <= 150.0,
        "perigee altitude at separation {perigee} km against the paper's -1 286 km"
    );
    // The splash-down point must be at sea (the coast distance is positive at sea).
    assert!(output(&outcome.outputs, "splash_coast_km") > 0.0);
}

/// The farthest splash-down site (260 deg, a reentry of more than 4 900 s), the mission that
/// ended `acceptable` with block SR1: with the exact Hessian it converges (docs/results.md,
/// "The exact Hessian by default").
#[test]
fn single_d_converges_from_its_file_near_the_papers_table_7() {
    let outcome = solve_converged_and_verified("single_d");
    // Paper, Table 7, case d.
    let payload = output(&outcome.outputs, "payload_kg");
    assert!(
        (payload - 10790.0).abs() <= 0.10 * 10790.0,
        "payload {payload} kg against the paper's 10 790 kg"
    );
    // The output is in (-180, 180]: 260 deg east is -100 deg.
    let lon = output(&outcome.outputs, "splash_lon_deg");
    assert!(
        (lon - 260.0)
            .rem_euclid(360.0)
            .min((260.0 - lon).rem_euclid(360.0))
            <= 0.1,
        "splash-down longitude {lon} deg against 260 deg"
    );
    assert!(output(&outcome.outputs, "splash_coast_km") > 0.0);
}
