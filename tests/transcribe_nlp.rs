//! The multiple-shooting NLP of every classic mission: the Jacobian and objective gradient
//! match central finite differences of the NLP functions with the step sequences frozen, every
//! nonlinear function depends on the variables of one Hessian block only, and every variable
//! and row carries a label (the checks are in `transcribe_support`; the branching mission is
//! in `transcribe_branch.rs`).

mod transcribe_support;

use transcribe_support::check_mission;

#[test]
fn brachistochrone_jacobian_matches_finite_differences() {
    check_mission("models/classic/brachistochrone.ocp");
}

#[test]
fn goddard_jacobian_matches_finite_differences() {
    check_mission("models/classic/goddard.ocp");
}

#[test]
fn orbit_raising_jacobian_matches_finite_differences() {
    check_mission("models/classic/orbit_raising.ocp");
}

#[test]
fn moon_lander_jacobian_matches_finite_differences() {
    check_mission("models/classic/moon_lander.ocp");
}

#[test]
fn bryson_denham_jacobian_matches_finite_differences() {
    check_mission("models/classic/bryson_denham.ocp");
}

#[test]
fn hypersensitive_jacobian_matches_finite_differences() {
    check_mission("models/classic/hypersensitive.ocp");
}

#[test]
fn delta3_jacobian_matches_finite_differences() {
    check_mission("models/classic/delta3.ocp");
}

#[test]
fn ascent2d_jacobian_matches_finite_differences() {
    check_mission("models/classic/ascent2d.ocp");
}

/// Unnamed mission constraints are numbered by constraint, not by row: a two-sided one keeps
/// one name for its rows, and the next constraint gets the next number.
#[test]
fn unnamed_mission_constraints_are_numbered_by_constraint() {
    use ocp::nlp::Nlp;
    let nlp = transcribe_support::shooting(
        "tests/transcribe_labels/unnamed_mission_constraints.ocp",
        true,
    );
    let mut names: Vec<String> = nlp
        .con_labels()
        .iter()
        .filter(|l| l.name.starts_with("mission constraint"))
        .map(|l| l.name.clone())
        .collect();
    names.dedup();
    assert_eq!(names, ["mission constraint 1", "mission constraint 2"]);
}
