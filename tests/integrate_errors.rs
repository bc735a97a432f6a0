//! Failure cases: NaN and `RhsError`s from the right-hand side (reported with time, state and
//! span), step-size underflow at a singularity, exceeding the step limit, invalid requests and
//! mismatched frozen step sequences. Also the evaluation counts of fixed-step runs.

mod integrate_support;

use integrate_support::{ExpSin, Kepler};
use ocp::diag::{FileId, Span};
use ocp::integrate::{
    Dopri5Settings, IntegrateError, Integrator, IntervalRequest, Method, OdeRhs, RhsError,
    Rk4Settings, SensitivityMode, StepSequence,
};

/// x' = −x, y' = −y, failing for t > `t_bad`: with an `RhsError` carrying a span, or by
/// returning NaN in the second component.
struct FailsAfter {
    t_bad: f64,
    with_error: bool,
}

const BAD_SPAN: Span = Span {
    file: FileId(0),
    start: 10,
    end: 17,
};

impl OdeRhs for FailsAfter {
    fn n_states(&self) -> usize {
        2
    }
    fn n_params(&self) -> usize {
        0
    }
    fn rhs(&mut self, t: f64, x: &[f64], _p: &[f64], xdot: &mut [f64]) -> Result<(), RhsError> {
        xdot[0] = -x[0];
        xdot[1] = -x[1];
        if t > self.t_bad {
            if self.with_error {
                return Err(RhsError::new("sqrt of a negative number").with_span(BAD_SPAN));
            }
            xdot[1] = f64::NAN;
        }
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        t: f64,
        x: &[f64],
        p: &[f64],
        xdot: &mut [f64],
        jx: &mut [f64],
        _jp: &mut [f64],
    ) -> Result<(), RhsError> {
        self.rhs(t, x, p, xdot)?;
        jx.copy_from_slice(&[-1.0, 0.0, 0.0, -1.0]);
        Ok(())
    }
}

/// x' = x², blowing up at t = 1/x0.
struct BlowUp;

impl OdeRhs for BlowUp {
    fn n_states(&self) -> usize {
        1
    }
    fn n_params(&self) -> usize {
        0
    }
    fn rhs(&mut self, _t: f64, x: &[f64], _p: &[f64], xdot: &mut [f64]) -> Result<(), RhsError> {
        xdot[0] = x[0] * x[0];
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        t: f64,
        x: &[f64],
        p: &[f64],
        xdot: &mut [f64],
        jx: &mut [f64],
        _jp: &mut [f64],
    ) -> Result<(), RhsError> {
        self.rhs(t, x, p, xdot)?;
        jx[0] = 2.0 * x[0];
        Ok(())
    }
}

fn request<'a>(t_end: f64, x: &'a [f64], p: &'a [f64]) -> IntervalRequest<'a> {
    IntervalRequest {
        t_start: 0.0,
        t_end,
        x_start: x,
        params: p,
        forced_step_ends: &[],
        output_times: &[],
        sensitivities: SensitivityMode::WithSensitivities,
    }
}

fn dopri5() -> Method {
    Method::Dopri5(Dopri5Settings::default())
}

#[test]
fn rhs_error_is_reported_with_its_time_and_span() {
    let mut rhs = FailsAfter {
        t_bad: 0.4,
        with_error: true,
    };
    let mut integrator = Integrator::new(dopri5(), 2, 0, &[1.0, 1.0]).unwrap();
    let mut out = integrator.new_output();
    let error = integrator
        .integrate(&mut rhs, &request(1.0, &[1.0, 1.0], &[]), &mut out)
        .unwrap_err();
    // The adaptive integrator retries with shorter steps until it cannot get closer.
    let t = error.time().expect("error has a time");
    assert!(t > 0.4 && t < 0.4 + 1e-9, "reported at t = {t}");
    assert_eq!(error.span(), Some(BAD_SPAN));
    assert!(
        matches!(&error, IntegrateError::Rhs { error, .. } if error.message == "sqrt of a negative number")
    );
    assert!(out.stats.stage_failures > 0);

    // RK4 stops at the first failing stage.
    let mut integrator = Integrator::new(
        Method::Rk4(Rk4Settings { max_step: 0.1 }),
        2,
        0,
        &[1.0, 1.0],
    )
    .unwrap();
    let error = integrator
        .integrate(&mut rhs, &request(1.0, &[1.0, 1.0], &[]), &mut out)
        .unwrap_err();
    let t = error.time().unwrap();
    assert!(t > 0.4 && t <= 0.5 + 1e-12, "reported at t = {t}");
    assert_eq!(error.span(), Some(BAD_SPAN));
}

#[test]
fn nan_derivative_is_reported_with_time_and_state() {
    let mut rhs = FailsAfter {
        t_bad: 0.4,
        with_error: false,
    };
    for method in [dopri5(), Method::Rk4(Rk4Settings { max_step: 0.1 })] {
        let mut integrator = Integrator::new(method, 2, 0, &[1.0, 1.0]).unwrap();
        let mut out = integrator.new_output();
        let error = integrator
            .integrate(&mut rhs, &request(1.0, &[1.0, 1.0], &[]), &mut out)
            .unwrap_err();
        match error {
            IntegrateError::NonFiniteDerivative { t, state_index } => {
                assert_eq!(state_index, 1);
                assert!(t > 0.4 && t <= 0.5 + 1e-12, "reported at t = {t}");
            }
            other => panic!("expected a non-finite derivative, got {other:?}"),
        }
    }
}

#[test]
fn failure_at_the_start_is_reported_immediately() {
    let mut rhs = FailsAfter {
        t_bad: -1.0,
        with_error: true,
    };
    let mut integrator = Integrator::new(dopri5(), 2, 0, &[1.0, 1.0]).unwrap();
    let mut out = integrator.new_output();
    let error = integrator
        .integrate(&mut rhs, &request(1.0, &[1.0, 1.0], &[]), &mut out)
        .unwrap_err();
    assert_eq!(error.time(), Some(0.0));
    assert_eq!(error.span(), Some(BAD_SPAN));
    assert_eq!(out.stats.jacobian_evaluations, 1);
}

#[test]
fn step_size_underflow_at_a_singularity() {
    let mut integrator = Integrator::new(dopri5(), 1, 0, &[1.0]).unwrap();
    let mut out = integrator.new_output();
    let error = integrator
        .integrate(&mut BlowUp, &request(2.0, &[1.0], &[]), &mut out)
        .unwrap_err();
    match error {
        IntegrateError::StepSizeUnderflow {
            t,
            step,
            state_index,
        } => {
            assert!((t - 1.0).abs() < 1e-6, "underflow at t = {t}");
            assert!(step < 1e-13, "step {step}");
            assert_eq!(state_index, 0);
        }
        other => panic!("expected step-size underflow, got {other:?}"),
    }
}

#[test]
fn min_step_setting_reports_underflow_earlier() {
    let settings = Dopri5Settings {
        min_step: 1e-6,
        ..Dopri5Settings::default()
    };
    let mut integrator = Integrator::new(Method::Dopri5(settings), 1, 0, &[1.0]).unwrap();
    let mut out = integrator.new_output();
    let error = integrator
        .integrate(&mut BlowUp, &request(2.0, &[1.0], &[]), &mut out)
        .unwrap_err();
    match error {
        IntegrateError::StepSizeUnderflow { t, step, .. } => {
            assert!(step < 1e-6 && t < 1.0 && t > 0.99, "t = {t}, step {step}");
        }
        other => panic!("expected step-size underflow, got {other:?}"),
    }
}

#[test]
fn max_steps_exceeded() {
    let settings = Dopri5Settings {
        max_steps: 50,
        ..Dopri5Settings::with_tolerances(1e-10, 1e-10)
    };
    let mut integrator = Integrator::new(Method::Dopri5(settings), 4, 1, &[1.0; 4]).unwrap();
    let mut out = integrator.new_output();
    let x0 = [1.0, 0.0, 0.0, 1.0];
    let error = integrator
        .integrate(&mut Kepler, &request(100.0, &x0, &[1.0]), &mut out)
        .unwrap_err();
    match error {
        IntegrateError::MaxStepsExceeded { t, max_steps } => {
            assert_eq!(max_steps, 50);
            assert!(t > 0.0 && t < 100.0);
        }
        other => panic!("expected max steps exceeded, got {other:?}"),
    }
    assert_eq!(out.stats.steps_accepted + out.stats.steps_rejected, 50);
}

#[test]
fn invalid_requests_are_errors_not_panics() {
    let mut integrator = Integrator::new(dopri5(), 1, 0, &[1.0]).unwrap();
    let mut out = integrator.new_output();
    let x = [1.0];
    let bad = [
        IntervalRequest {
            x_start: &[1.0, 2.0],
            ..request(1.0, &x, &[])
        },
        IntervalRequest {
            t_end: -1.0,
            ..request(1.0, &x, &[])
        },
        IntervalRequest {
            t_end: f64::NAN,
            ..request(1.0, &x, &[])
        },
        IntervalRequest {
            forced_step_ends: &[1.5],
            ..request(1.0, &x, &[])
        },
        IntervalRequest {
            output_times: &[0.7, 0.3],
            ..request(1.0, &x, &[])
        },
        IntervalRequest {
            output_times: &[f64::NAN],
            ..request(1.0, &x, &[])
        },
    ];
    for req in &bad {
        let error = integrator
            .integrate(&mut ExpSin, req, &mut out)
            .unwrap_err();
        assert!(
            matches!(error, IntegrateError::InvalidInput { .. }),
            "{error:?}"
        );
    }
    let nan_state = integrator
        .integrate(&mut ExpSin, &request(1.0, &[f64::NAN], &[]), &mut out)
        .unwrap_err();
    assert!(matches!(
        nan_state,
        IntegrateError::NonFiniteState {
            t: 0.0,
            state_index: 0
        }
    ));
    // Settings and sizes.
    let wrong_rhs = integrator
        .integrate(&mut Kepler, &request(1.0, &x, &[]), &mut out)
        .unwrap_err();
    assert!(matches!(wrong_rhs, IntegrateError::InvalidInput { .. }));
    assert!(Integrator::new(
        Method::Dopri5(Dopri5Settings::with_tolerances(0.0, 1e-8)),
        1,
        0,
        &[1.0]
    )
    .is_err());
    assert!(Integrator::new(Method::Rk4(Rk4Settings { max_step: -1.0 }), 1, 0, &[1.0]).is_err());
    assert!(Integrator::new(dopri5(), 1, 0, &[0.0]).is_err());
    assert!(Integrator::new(dopri5(), 2, 0, &[1.0]).is_err());
}

#[test]
fn frozen_sequence_must_fit_the_request() {
    let mut integrator = Integrator::new(dopri5(), 1, 0, &[1.0]).unwrap();
    let mut out = integrator.new_output();
    let x = [1.0];
    let mismatched = [
        StepSequence {
            times: vec![0.0, 0.5],
        },
        StepSequence {
            times: vec![0.1, 1.0],
        },
        StepSequence {
            times: vec![0.0, 0.6, 0.4, 1.0],
        },
        StepSequence { times: vec![] },
    ];
    for steps in &mismatched {
        let error = integrator
            .integrate_frozen(&mut ExpSin, &request(1.0, &x, &[]), steps, &mut out)
            .unwrap_err();
        assert!(
            matches!(error, IntegrateError::FrozenStepsMismatch { .. }),
            "{error:?}"
        );
    }
    // An output time that is not a recorded step end.
    let req = IntervalRequest {
        output_times: &[0.3],
        ..request(1.0, &x, &[])
    };
    let error = integrator
        .integrate_frozen(
            &mut ExpSin,
            &req,
            &StepSequence::uniform(0.0, 1.0, 4),
            &mut out,
        )
        .unwrap_err();
    assert!(
        matches!(error, IntegrateError::FrozenStepsMismatch { .. }),
        "{error:?}"
    );
}

#[test]
fn evaluation_counts_of_fixed_and_frozen_steps() {
    // RK4: four Jacobian evaluations per step, no plain ones; 10 steps of 0.1 exactly.
    let mut integrator =
        Integrator::new(Method::Rk4(Rk4Settings { max_step: 0.1 }), 1, 0, &[1.0]).unwrap();
    let mut out = integrator.new_output();
    integrator
        .integrate(&mut ExpSin, &request(1.0, &[1.0], &[]), &mut out)
        .unwrap();
    assert_eq!(
        (
            out.stats.steps_accepted,
            out.stats.jacobian_evaluations,
            out.stats.rhs_evaluations
        ),
        (10, 40, 0)
    );
    // A forced end at 0.25 splits the interval into [0, 0.25] (3 steps) and [0.25, 1] (8 steps).
    let req = IntervalRequest {
        forced_step_ends: &[0.25],
        ..request(1.0, &[1.0], &[])
    };
    integrator.integrate(&mut ExpSin, &req, &mut out).unwrap();
    assert_eq!(out.stats.steps_accepted, 11);
    assert!(out.steps.times.contains(&0.25));
    // DOPRI5 on N frozen steps: the first stage, six more per step (FSAL), the very last of them
    // without a Jacobian because no step follows.
    let mut integrator = Integrator::new(dopri5(), 1, 0, &[1.0]).unwrap();
    integrator
        .integrate_frozen(
            &mut ExpSin,
            &request(1.0, &[1.0], &[]),
            &StepSequence::uniform(0.0, 1.0, 7),
            &mut out,
        )
        .unwrap();
    assert_eq!(
        (out.stats.jacobian_evaluations, out.stats.rhs_evaluations),
        (42, 1)
    );
    // A zero-length interval returns the start state and identity sensitivities.
    let req = IntervalRequest {
        t_end: 0.0,
        output_times: &[0.0],
        ..request(0.0, &[2.0], &[])
    };
    integrator.integrate(&mut ExpSin, &req, &mut out).unwrap();
    assert_eq!(out.x_end(), &[2.0]);
    assert_eq!(out.s_x_end().unwrap(), &[1.0]);
    assert_eq!(out.output_state(0).unwrap(), &[2.0]);
    assert_eq!(out.stats.steps_accepted, 0);
}
