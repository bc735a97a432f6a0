//! The adaptive integrator's frozen step sequences during a solve (docs/integrators.md,
//! "Frozen steps during the solve"): `Nlp::refresh` freezes them at the start and re-chooses
//! them only where they no longer fit; a solve step hands its steps and multipliers to the
//! next; a verification that fails at the default tolerance re-solves tighter.

use ocp::nlp::Nlp;
use ocp::sqp::SqpStatus;
use ocp::MissionOutcome;
use std::path::Path;

fn solve(path: &str) -> MissionOutcome {
    let mut session = ocp::Session::new(ocp::FsWorld::default());
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let mission = session.check(&root).expect("the mission checks");
    let config = session.config(&mission).expect("its settings are valid");
    session
        .solve(&mission, &config, None, &mut std::io::sink())
        .expect("the mission transcribes")
}

#[test]
fn refresh_freezes_the_steps_and_rechooses_them_only_when_they_no_longer_fit() {
    let mut session = ocp::Session::new(ocp::FsWorld::default());
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/classic/brachistochrone.ocp");
    let mission = session.check(&root).expect("the mission checks");
    let config = session.config(&mission).expect("its settings are valid");
    let mut nlp = session
        .transcribe(&mission, &config)
        .expect("the mission transcribes");
    let x0 = nlp.initial_point();
    assert!(
        nlp.refresh(&x0).expect("the guess evaluates"),
        "the first call freezes"
    );
    assert!(
        !nlp.refresh(&x0).expect("evaluates"),
        "the same point keeps them"
    );
    // A point close by: the steps still fit, and the functions are those of the same map.
    let mut near = x0.clone();
    for v in near.iter_mut() {
        *v *= 1.0 + 1e-6;
    }
    let mut g = vec![0.0; nlp.n_cons()];
    let f_before = nlp.eval_functions(&near, &mut g).expect("evaluates");
    assert!(
        !nlp.refresh(&near).expect("evaluates"),
        "a small move keeps them"
    );
    assert_eq!(
        f_before,
        nlp.eval_functions(&near, &mut g).expect("evaluates")
    );
    // The slope angle swept from 0 to pi within every interval (it moved by a few degrees):
    // the recorded steps, chosen for a nearly polynomial trajectory, no longer fit it.
    let labels = nlp.var_labels();
    let mut far = x0.clone();
    let mut knots = 0;
    for (v, label) in labels.iter().enumerate() {
        if label.name.starts_with("theta knot") {
            far[v] = if knots % 2 == 0 {
                0.0
            } else {
                std::f64::consts::PI
            };
            knots += 1;
        }
    }
    assert!(
        knots > 10,
        "the control knots are variables named `theta knot k`"
    );
    assert!(
        nlp.refresh(&far).expect("evaluates"),
        "stale steps are re-chosen"
    );
}

#[test]
fn a_second_step_of_the_same_problem_starts_converged() {
    let outcome = solve("tests/solve_frozen/two_steps.ocp");
    assert_eq!(outcome.steps.len(), 2);
    assert!(outcome
        .steps
        .iter()
        .all(|s| s.status == SqpStatus::Converged));
    assert_eq!(
        outcome.steps[1].iterations, 0,
        "the first step's point, multipliers and steps are a KKT point of the second"
    );
    let published = 0.824759143157;
    assert!((outcome.objective - published).abs() <= 1e-6 * published);
}

#[test]
fn a_failed_verification_at_the_default_tolerance_solves_again_tighter() {
    let outcome = solve("tests/solve_frozen/oscillator.ocp");
    let names: Vec<&str> = outcome.steps.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["solve", "solve (integrator.rtol 1e-10)"]);
    assert_eq!(outcome.result.status, SqpStatus::Converged);
    assert!(
        outcome.verification.passed,
        "{}",
        outcome.verification.message
    );
    // The closed form of the file's header comment.
    let (w, t_end) = (200.0f64, 5.0f64);
    let b = 0.5 - (w * t_end).cos();
    let c: Vec<f64> = [(0.0, 2.5), (2.5, 5.0)]
        .iter()
        .map(|(ta, tb): &(f64, f64)| ((w * (t_end - tb)).cos() - (w * (t_end - ta)).cos()) / w)
        .collect();
    let optimum = 2.5 * b * b / (c[0] * c[0] + c[1] * c[1]);
    let error = ((outcome.objective - optimum) / optimum).abs();
    assert!(
        error <= 1e-6,
        "objective {} against {optimum}",
        outcome.objective
    );
}
