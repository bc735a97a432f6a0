//! Shared helpers of the Ariane 5 mission tests (`ariane5_single.rs`, `ariane5_dual.rs`):
//! locating and checking a mission of `models/ariane5/`, its compile summary (text for the
//! snapshots), solving it from its file with the checks every solve must pass (status
//! `Converged`, verification), and reading an output. It must not check a mission's numbers
//! (each test checks them against the paper).

use ocp::{Mission, MissionOutcome, Session};
use std::path::{Path, PathBuf};

pub fn mission(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models/ariane5")
        .join(format!("{name}.ocp"))
}

/// A session and the checked mission in `path`.
pub fn compile(path: &Path) -> (Session, Mission) {
    let mut session = Session::from_env();
    match session.check(path) {
        Ok(mission) => (session, mission),
        Err(d) => panic!("{} does not check:\n{}", path.display(), session.render(&d)),
    }
}

/// The compile summary (`ocp::session::compile_summary`, as `tests/missions.rs`) of the full
/// NLP (every constraint in).
pub fn compile_summary(path: &Path) -> String {
    let (session, mission) = compile(path);
    let config = session
        .config(&mission)
        .expect("the mission's settings are valid");
    let nlp = session
        .transcribe(&mission, &config)
        .unwrap_or_else(|d| panic!("{} does not transcribe: {}", path.display(), d.message));
    ocp::session::compile_summary(&mission.program, &nlp)
}

pub fn output(outputs: &[ocp::OutputValue], name: &str) -> f64 {
    outputs
        .iter()
        .find(|o| o.name == name)
        .map(|o| o.value)
        .unwrap_or_else(|| panic!("output `{name}` missing"))
}

/// Solves `models/ariane5/NAME.ocp` from its file with its own settings and solve steps, and
/// asserts that the last step converged and the solution passes verification.
pub fn solve_converged_and_verified(name: &str) -> MissionOutcome {
    solve_and_verify(name, &[ocp::sqp::SqpStatus::Converged])
}

fn solve_and_verify(name: &str, statuses: &[ocp::sqp::SqpStatus]) -> MissionOutcome {
    let (session, mission) = compile(&mission(name));
    let config = session
        .config(&mission)
        .expect("the mission's settings are valid");
    let outcome = session
        .solve(&mission, &config, None, &mut std::io::sink())
        .unwrap_or_else(|d| panic!("{name} does not transcribe: {}", d.message));
    assert!(
        statuses.contains(&outcome.result.status),
        "{name}: last step's status {:?}",
        outcome.result.status
    );
    assert!(
        outcome.verification.passed,
        "{name}: verification: {}",
        outcome.verification.message
    );
    outcome
}
