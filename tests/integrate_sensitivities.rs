//! Sensitivities of whole integrations against central finite differences of the discrete map
//! with the step sequence frozen: smooth (Kepler), across table kinks in time forced as step
//! ends, and on normalised time with a free start and duration and a kinked control, for both
//! integrators, at the end and at output times.

mod integrate_support;

use integrate_support::{
    all_sensitivities, check_jacobian, frozen_finite_differences, kepler_start,
    max_scaled_relative_difference, FreeDurationPhase, Kepler, ThrustTable,
};
use ocp::integrate::{
    Dopri5Settings, Integrator, IntervalRequest, Method, OdeRhs, Rk4Settings, SensitivityMode,
};

const TOLERANCE: f64 = 1e-7;

fn methods() -> Vec<(&'static str, Method)> {
    vec![
        (
            "dopri5",
            Method::Dopri5(Dopri5Settings::with_tolerances(1e-9, 1e-9)),
        ),
        ("rk4", Method::Rk4(Rk4Settings { max_step: 0.02 })),
    ]
}

/// Integrates with sensitivities, replays the recorded steps bit for bit, and compares every
/// sensitivity matrix with central finite differences of the frozen map. Returns the largest
/// relative difference.
fn check_against_frozen_differences(
    method: Method,
    rhs: &mut dyn OdeRhs,
    request: &IntervalRequest,
) -> f64 {
    let nominal = vec![1.0; rhs.n_states() + rhs.n_params()];
    check_scaled_against_frozen_differences(method, rhs, request, &nominal, 1e-5)
}

/// As above, with nominal magnitudes for the states and then the parameters: they set the
/// states' absolute tolerances, the finite-difference steps (`relative_step` times the nominal)
/// and the scaling of the comparison.
fn check_scaled_against_frozen_differences(
    method: Method,
    rhs: &mut dyn OdeRhs,
    request: &IntervalRequest,
    input_nominal: &[f64],
    relative_step: f64,
) -> f64 {
    let n = rhs.n_states();
    let state_nominal = &input_nominal[..n];
    let mut integrator = Integrator::new(method, n, rhs.n_params(), state_nominal).unwrap();
    let mut out = integrator.new_output();
    integrator.integrate(rhs, request, &mut out).unwrap();
    let steps = out.steps.clone();
    for knot in request.forced_step_ends {
        assert!(steps.times.contains(knot), "forced step end {knot} not hit");
    }
    for t in request.output_times {
        assert!(steps.times.contains(t), "output time {t} not a step end");
    }

    // The replay at the same inputs is the same computation.
    let mut replay = integrator.new_output();
    integrator
        .integrate_frozen(rhs, request, &steps, &mut replay)
        .unwrap();
    assert_eq!(replay.x_end(), out.x_end());
    assert_eq!(all_sensitivities(&replay), all_sensitivities(&out));
    assert_eq!(replay.stats.steps_rejected, 0);
    assert_eq!(replay.stats.steps_accepted, out.stats.steps_accepted);

    let finite_differences = frozen_finite_differences(
        &mut integrator,
        rhs,
        request,
        &steps,
        relative_step,
        input_nominal,
    );
    let exact = all_sensitivities(&out);
    let mut worst: f64 = 0.0;
    for (a, b) in exact.iter().zip(&finite_differences) {
        worst = worst.max(max_scaled_relative_difference(
            a,
            b,
            state_nominal,
            input_nominal,
        ));
    }
    eprintln!("largest scaled relative difference to frozen finite differences: {worst:e}");
    worst
}

#[test]
fn test_right_hand_sides_have_correct_jacobians() {
    check_jacobian(&mut Kepler, 0.0, &[0.7, -0.2, 0.3, 1.1], &[1.3]);
    let mut table = ThrustTable::standard();
    check_jacobian(&mut table, 0.4, &[1.0, 2.0, 10.0], &[1.5, 3.0, 0.02]);
    check_jacobian(&mut table, 0.7, &[1.0, -2.0, 8.0], &[1.5, 3.0, 0.02]);
    let p = [0.3, 1.7, 0.9, 0.6, 0.8, 1.0];
    check_jacobian(&mut FreeDurationPhase, 0.25, &[0.1, 0.5, 10.0], &p);
    check_jacobian(&mut FreeDurationPhase, 0.75, &[0.1, 0.5, 10.0], &p);
}

#[test]
fn kepler_sensitivities_match_frozen_finite_differences() {
    let x0 = kepler_start(1.0, 0.4);
    let output_times = [1.0, 2.5];
    let request = IntervalRequest {
        t_start: 0.0,
        t_end: 4.0,
        x_start: &x0,
        params: &[1.0],
        forced_step_ends: &[],
        output_times: &output_times,
        sensitivities: SensitivityMode::WithSensitivities,
    };
    // A smaller difference step than elsewhere: the orbit's sensitivities grow to ~10 and their
    // third derivatives with them, so a 1e-5 step leaves a truncation error of ~2e-8.
    let nominal = [1.0; 5];
    for (name, method) in methods() {
        let worst =
            check_scaled_against_frozen_differences(method, &mut Kepler, &request, &nominal, 1e-6);
        assert!(
            worst < TOLERANCE,
            "{name}: largest relative difference {worst:e}"
        );
    }
}

#[test]
fn sensitivities_across_table_kinks_match_frozen_finite_differences() {
    let mut table = ThrustTable::standard();
    let knots = table.interior_knots(0.0, 1.2);
    assert_eq!(knots.len(), 3);
    let output_times = [0.55, 1.0];
    let x0 = [0.0, 0.5, 10.0];
    let p = [1.5, 3.0, 0.02];
    let request = IntervalRequest {
        t_start: 0.0,
        t_end: 1.2,
        x_start: &x0,
        params: &p,
        forced_step_ends: &knots,
        output_times: &output_times,
        sensitivities: SensitivityMode::WithSensitivities,
    };
    for (name, method) in methods() {
        let worst = check_against_frozen_differences(method, &mut table, &request);
        assert!(
            worst < TOLERANCE,
            "{name}: largest relative difference {worst:e}"
        );
    }
}

#[test]
fn sensitivities_with_free_duration_match_frozen_finite_differences() {
    // Normalised time: start time, duration and the throttle's three node values are parameters;
    // the throttle's kink at τ = 0.5 is a forced step end.
    let x0 = [0.0, 0.2, 10.0];
    let p = [0.3, 1.7, 0.9, 0.6, 0.8, 1.0];
    let output_times = [0.25];
    let request = IntervalRequest {
        t_start: 0.0,
        t_end: 1.0,
        x_start: &x0,
        params: &p,
        forced_step_ends: &[FreeDurationPhase::KNOT],
        output_times: &output_times,
        sensitivities: SensitivityMode::WithSensitivities,
    };
    for (name, method) in methods() {
        let worst = check_against_frozen_differences(method, &mut FreeDurationPhase, &request);
        assert!(
            worst < TOLERANCE,
            "{name}: largest relative difference {worst:e}"
        );
    }
}

#[test]
fn sensitivities_on_a_sub_interval_of_a_shooting_grid() {
    // A later shooting interval [0.4, 0.7] of the same phase, the knot inside it.
    let x0 = [0.3, 0.9, 9.0];
    let p = [0.3, 1.7, 0.9, 0.6, 0.8, 1.0];
    let request = IntervalRequest {
        t_start: 0.4,
        t_end: 0.7,
        x_start: &x0,
        params: &p,
        forced_step_ends: &[FreeDurationPhase::KNOT],
        output_times: &[],
        sensitivities: SensitivityMode::WithSensitivities,
    };
    for (name, method) in methods() {
        let worst = check_against_frozen_differences(method, &mut FreeDurationPhase, &request);
        assert!(
            worst < TOLERANCE,
            "{name}: largest relative difference {worst:e}"
        );
    }
}

#[test]
fn states_only_gives_the_same_trajectory_without_jacobians() {
    let mut table = ThrustTable::standard();
    let knots = table.interior_knots(0.0, 1.2);
    let x0 = [0.0, 0.5, 10.0];
    let p = [1.5, 3.0, 0.02];
    let with = IntervalRequest {
        t_start: 0.0,
        t_end: 1.2,
        x_start: &x0,
        params: &p,
        forced_step_ends: &knots,
        output_times: &[],
        sensitivities: SensitivityMode::WithSensitivities,
    };
    let without = IntervalRequest {
        sensitivities: SensitivityMode::StatesOnly,
        ..with
    };
    for (name, method) in methods() {
        let mut integrator = Integrator::new(method, 3, 3, &[1.0; 3]).unwrap();
        let mut a = integrator.new_output();
        let mut b = integrator.new_output();
        integrator.integrate(&mut table, &with, &mut a).unwrap();
        integrator.integrate(&mut table, &without, &mut b).unwrap();
        assert_eq!(a.steps, b.steps, "{name}");
        assert_eq!(a.x_end(), b.x_end(), "{name}");
        assert!(b.sensitivity_end().is_none());
        assert_eq!(b.stats.jacobian_evaluations, 0);
        assert_eq!(a.stats.steps_accepted, b.stats.steps_accepted);
    }
}

#[test]
fn launcher_sensitivities_match_frozen_finite_differences() {
    use integrate_support::launcher::Launcher;
    let x0 = Launcher::initial_state();
    let p = Launcher::params();
    check_jacobian(&mut Launcher, 0.35, &x0, &p);
    let request = IntervalRequest {
        t_start: 0.3,
        t_end: 0.4,
        x_start: &x0,
        params: &p,
        forced_step_ends: &[],
        output_times: &[0.35],
        sensitivities: SensitivityMode::WithSensitivities,
    };
    let methods = [
        (
            "dopri5",
            Method::Dopri5(Dopri5Settings::with_tolerances(1e-8, 1e-8)),
        ),
        ("rk4", Method::Rk4(Rk4Settings { max_step: 0.01 })),
    ];
    // Positions perturbed by 1 m, small against the atmosphere's 7.2 km scale height, so that
    // the truncation error of the differences stays far below the tolerance.
    let mut nominal = Launcher::state_nominal().to_vec();
    nominal.extend([100.0, 100.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
    for (name, method) in methods {
        let worst = check_scaled_against_frozen_differences(
            method,
            &mut Launcher,
            &request,
            &nominal,
            1e-6,
        );
        assert!(
            worst < TOLERANCE,
            "{name}: largest relative difference {worst:e}"
        );
    }
}
