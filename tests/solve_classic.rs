//! Every classic mission solved end to end as a user runs it: check, transcribe and solve
//! with the mission's own settings and guess (`Session::solve`), then the status, the
//! verification by re-integration and the optimum against its published value.
//!
//! Published values and their sources are in each mission's header comment; the tolerances
//! are those of issue 6, Goddard's of issue 21 (1e-5; the CasADi multiple-shooting peer on
//! the same grid gives 1.012837).

use ocp::sqp::SqpStatus;
use ocp::MissionOutcome;
use std::path::Path;

fn solve(path: &str) -> MissionOutcome {
    let mut session = ocp::Session::new(ocp::FsWorld::default());
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let mission = match session.check(&root) {
        Ok(m) => m,
        Err(d) => panic!("{path} does not check: {d:?}"),
    };
    let config = match session.config(&mission) {
        Ok(c) => c,
        Err(m) => panic!("{path}: settings: {m}"),
    };
    match session.solve(&mission, &config, None, &mut std::io::sink()) {
        Ok(o) => o,
        Err(d) => panic!("{path} does not transcribe: {d:?}"),
    }
}

/// Status first, then the verification, then the optimum (docs/style.md, rule 8).
fn check(path: &str, accepted: &[SqpStatus], published: f64, tolerance: f64) {
    let outcome = solve(path);
    let status = &outcome.result.status;
    let summary = format!(
        "{path}: status {status}, {} iterations, objective {:.10}, verification {}",
        outcome.iterations, outcome.objective, outcome.verification.message
    );
    assert!(accepted.contains(status), "{summary}");
    assert!(
        outcome.steps.iter().all(|s| accepted.contains(&s.status)),
        "{summary}"
    );
    assert!(
        outcome.verification.passed,
        "{summary}: largest violation {:.2e} of the scale (tolerance {:.0e})",
        outcome.verification.max_violation, outcome.verification.tolerance
    );
    let error = ((outcome.objective - published) / published).abs();
    assert!(
        error <= tolerance,
        "{summary}: published {published}, relative error {error:.2e} > {tolerance:.0e}"
    );
}

const CONVERGED: &[SqpStatus] = &[SqpStatus::Converged];

#[test]
fn brachistochrone() {
    check(
        "models/classic/brachistochrone.ocp",
        CONVERGED,
        0.824759143,
        1e-6,
    );
}

/// Newton's rate with an indefinite exact Hessian (every brachistochrone block is
/// indefinite): the augmented QP (src/sqp/augment.rs) keeps the exact step, 6 iterations;
/// with the blocks' eigenvalues clipped the solve converged linearly in 26.
#[test]
fn brachistochrone_exact_hessian_converges_superlinearly() {
    let outcome = solve("models/classic/brachistochrone.ocp");
    assert_eq!(outcome.result.status, SqpStatus::Converged);
    // The solve on the mission's own grid (later steps are mesh refinement rounds).
    let first = &outcome.steps[0];
    assert!(
        first.iterations <= 10,
        "{} SQP iterations (clipped blocks: 26)",
        first.iterations
    );
}

#[test]
fn goddard() {
    check("models/classic/goddard.ocp", CONVERGED, 1.01283, 1e-5);
}

/// Newton's rate on Goddard's exact Hessian, which is negative along the thrust where it
/// sits on a bound (full thrust, coast): the held bounds take it into the augmentation
/// (src/sqp/augment.rs), 6 iterations; with the inertia correction's delta instead the solve
/// crept for 58 and ended `acceptable`.
#[test]
fn goddard_exact_hessian_converges_superlinearly() {
    let outcome = solve("models/classic/goddard.ocp");
    assert_eq!(outcome.result.status, SqpStatus::Converged);
    let first = &outcome.steps[0];
    assert!(
        first.iterations <= 12,
        "{} SQP iterations (inertia correction: 58)",
        first.iterations
    );
}

#[test]
fn orbit_raising() {
    check(
        "models/classic/orbit_raising.ocp",
        CONVERGED,
        1.5252777,
        2e-5,
    );
}

#[test]
fn moon_lander() {
    check("models/classic/moon_lander.ocp", CONVERGED, 0.3953, 1e-3);
}

#[test]
fn bryson_denham() {
    check("models/classic/bryson_denham.ocp", CONVERGED, 4.0, 1e-3);
}

/// Cold-start multipliers (src/sqp/start.rs): the cost reads the integral of u^2 / 2, so
/// stationarity fixes its tie row's multiplier at the cost's weight, and the first exact
/// Hessian has the integrand's curvature. Bryson-Denham is linear in everything else, so
/// the first QP is Newton's step on the whole problem: 2 iterations (without: 3, the first
/// QP had no curvature in u and its step was rejected).
#[test]
fn bryson_denham_first_hessian_sees_the_cost_curvature() {
    let outcome = solve("models/classic/bryson_denham.ocp");
    assert_eq!(outcome.result.status, SqpStatus::Converged);
    let first = &outcome.steps[0];
    assert!(
        first.iterations <= 2,
        "{} SQP iterations (zero starting multipliers: 3)",
        first.iterations
    );
}

#[test]
fn hypersensitive() {
    check(
        "models/classic/hypersensitive.ocp",
        CONVERGED,
        1.6730939784,
        1e-5,
    );
}

#[test]
fn delta3() {
    check("models/classic/delta3.ocp", CONVERGED, 7529.712, 1e-4);
}

#[test]
fn ascent2d() {
    // The peer's value (CasADi + IPOPT, N = 100, measured 2026-12-14; docs/sources.md);
    // the problem is made up, so there is no published optimum.
    check("models/classic/ascent2d.ocp", CONVERGED, 2592.7, 1e-3);
}

/// Active-set prediction (src/sqp/qp/predict.rs): once orbit raising's active set has
/// settled, its QPs are answered on the last QP's active set (21 of 32 QP solves), and the
/// solve still reaches the published optimum (`orbit_raising` above).
#[test]
fn orbit_raising_qps_are_answered_on_the_predicted_active_set() {
    let outcome = solve("models/classic/orbit_raising.ocp");
    let result = &outcome.result;
    assert_eq!(result.status, SqpStatus::Converged);
    assert!(
        2 * result.qp_predicted >= result.qp_solves,
        "{} of {} QP solves predicted",
        result.qp_predicted,
        result.qp_solves
    );
    let error = ((outcome.objective - 1.5252777) / 1.5252777).abs();
    assert!(error <= 2e-5, "objective {}", outcome.objective);
}
