//! Degenerate constraints are the solver's job (issue 20, docs/solver.md "Linearly dependent
//! active rows"): per pattern a mission in tests/degenerate/ and its non-degenerate twin, both
//! solved as a user runs them. Each must converge to the problem's analytic optimum, in no more
//! iterations than its twin plus 20 %.
//!
//! These problems are small; the Ariane-sized case of the last pattern (the fairing jettison
//! event repeating the core phase's heat-flux bound, models/ariane5/single_common.ocp) is
//! solved by `tests/ariane5_single.rs` and `tests/ariane5_dual.rs` with the bound as written:
//! the transcription leaves the implied row out (docs/transcription.md, "Rows implied at a
//! phase's first node"), which the last test here checks on the small twin pair.

use ocp::sqp::SqpStatus;
use std::path::Path;

/// Status, iterations and objective of the mission at `path`.
fn solve(path: &str) -> (SqpStatus, usize, f64) {
    let mut session = ocp::Session::new(ocp::FsWorld::default());
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let mission = session.check(&root).expect("the mission checks");
    let config = session.config(&mission).expect("its settings are valid");
    let outcome = session
        .solve(&mission, &config, None, &mut std::io::sink())
        .expect("the mission transcribes");
    assert!(
        outcome.verification.passed,
        "{path}: {}",
        outcome.verification.message
    );
    (outcome.result.status, outcome.iterations, outcome.objective)
}

fn compare(degenerate: &str, twin: &str, optimum: f64, tolerance: f64) {
    let (status, iterations, objective) = solve(degenerate);
    let (twin_status, twin_iterations, _) = solve(twin);
    assert_eq!(twin_status, SqpStatus::Converged, "{twin}");
    assert_eq!(status, SqpStatus::Converged, "{degenerate}");
    let error = ((objective - optimum) / optimum).abs();
    assert!(
        error <= tolerance,
        "{degenerate}: {objective} against {optimum}"
    );
    let allowed = (1.2 * twin_iterations as f64).ceil() as usize;
    assert!(
        iterations <= allowed,
        "{degenerate}: {iterations} iterations, its twin {twin_iterations}"
    );
}

const BRACHISTOCHRONE: f64 = 0.824759143157;

#[test]
fn a_constraint_written_twice() {
    let twin = "tests/degenerate/brachistochrone.ocp";
    compare("tests/degenerate/repeated.ocp", twin, BRACHISTOCHRONE, 1e-7);
}

#[test]
fn a_constraint_that_is_a_multiple_of_another() {
    let twin = "tests/degenerate/brachistochrone.ocp";
    compare("tests/degenerate/multiple.ocp", twin, BRACHISTOCHRONE, 1e-7);
}

#[test]
fn a_bound_at_the_value_an_equality_fixes() {
    let twin = "tests/degenerate/bound_off_equality.ocp";
    compare(
        "tests/degenerate/bound_at_equality.ocp",
        twin,
        BRACHISTOCHRONE,
        1e-7,
    );
}

#[test]
fn an_event_equal_to_a_path_bound_across_a_phase_link() {
    // J* = 4 / (9 l) = 4; the piecewise-constant control on 100 intervals is 2.3e-4 above it
    // (models/classic/bryson_denham.ocp: 4.000893 on the same grid).
    let twin = "tests/degenerate/split.ocp";
    compare("tests/degenerate/event_at_path_bound.ocp", twin, 4.0, 5e-4);
}

/// Rows labelled `path constraint 1` at node 0 of phase `b` in the NLP of `path`.
fn path_rows_at_the_first_node(path: &str) -> usize {
    use ocp::nlp::Nlp;
    let mut session = ocp::Session::new(ocp::FsWorld::default());
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let mission = session.check(&root).expect("the mission checks");
    let config = session.config(&mission).expect("its settings are valid");
    let nlp = session
        .transcribe(&mission, &config)
        .expect("the mission transcribes");
    nlp.con_labels()
        .iter()
        .filter(|l| l.phase == "b" && l.node == Some(0) && l.name == "path constraint 1")
        .count()
}

#[test]
fn a_path_row_the_predecessors_final_event_fixes_is_left_out_at_the_first_node() {
    assert_eq!(path_rows_at_the_first_node("tests/degenerate/split.ocp"), 1);
    assert_eq!(
        path_rows_at_the_first_node("tests/degenerate/event_at_path_bound.ocp"),
        0
    );
}
