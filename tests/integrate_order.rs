//! Convergence order of the integrators against exact solutions: RK4 order 4, DOPRI5's
//! 5th-order solution on frozen uniform steps order 5, adaptive DOPRI5 error proportional to the
//! tolerance.

mod integrate_support;

use integrate_support::{kepler_exact, kepler_start, ExpSin, Kepler};
use ocp::integrate::{
    Dopri5Settings, Integrator, IntervalRequest, Method, OdeRhs, Rk4Settings, SensitivityMode,
    StepSequence,
};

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

/// Observed orders log2(e(h) / e(h/2)) over the last two halvings of a sequence (the first
/// steps may be too coarse to be in the asymptotic regime).
fn observed_orders(errors: &[f64]) -> Vec<f64> {
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    orders[orders.len() - 2..].to_vec()
}

#[test]
fn rk4_converges_with_order_four() {
    let t_end: f64 = 3.0;
    let exact = t_end.sin().exp();
    let mut state_errors = Vec::new();
    let mut sensitivity_errors = Vec::new();
    for n_steps in [32, 64, 128, 256] {
        let method = Method::Rk4(Rk4Settings {
            max_step: t_end / n_steps as f64,
        });
        let mut integrator = Integrator::new(method, 1, 0, &[1.0]).unwrap();
        let mut out = integrator.new_output();
        integrator
            .integrate(&mut ExpSin, &request(t_end, &[1.0], &[]), &mut out)
            .unwrap();
        assert_eq!(out.stats.steps_accepted, n_steps);
        state_errors.push((out.x_end()[0] - exact).abs());
        // ∂x/∂x0 = exp(sin t) as well.
        sensitivity_errors.push((out.s_x_end().unwrap()[0] - exact).abs());
    }
    for order in observed_orders(&state_errors)
        .into_iter()
        .chain(observed_orders(&sensitivity_errors))
    {
        assert!(
            (3.85..4.15).contains(&order),
            "observed order {order}, errors {state_errors:?}"
        );
    }
}

#[test]
fn dopri5_on_frozen_uniform_steps_converges_with_order_five() {
    let t_end: f64 = 3.0;
    let exact = t_end.sin().exp();
    let mut integrator =
        Integrator::new(Method::Dopri5(Dopri5Settings::default()), 1, 0, &[1.0]).unwrap();
    let mut out = integrator.new_output();
    let mut errors = Vec::new();
    for n_steps in [12, 24, 48, 96] {
        let steps = StepSequence::uniform(0.0, t_end, n_steps);
        integrator
            .integrate_frozen(&mut ExpSin, &request(t_end, &[1.0], &[]), &steps, &mut out)
            .unwrap();
        assert_eq!(out.steps, steps);
        errors.push((out.x_end()[0] - exact).abs());
    }
    for order in observed_orders(&errors) {
        assert!(
            (4.75..5.25).contains(&order),
            "observed order {order}, errors {errors:?}"
        );
    }
}

#[test]
fn dopri5_order_five_on_kepler() {
    // A vector problem as well: a quarter of an eccentric orbit.
    let (mu, e) = (1.0, 0.3);
    let t_end = std::f64::consts::FRAC_PI_2;
    let x0 = kepler_start(mu, e);
    let exact = kepler_exact(mu, e, t_end);
    let mut integrator =
        Integrator::new(Method::Dopri5(Dopri5Settings::default()), 4, 1, &[1.0; 4]).unwrap();
    let mut out = integrator.new_output();
    let mut errors = Vec::new();
    for n_steps in [20, 40, 80, 160] {
        let steps = StepSequence::uniform(0.0, t_end, n_steps);
        integrator
            .integrate_frozen(&mut Kepler, &request(t_end, &x0, &[mu]), &steps, &mut out)
            .unwrap();
        let error = out
            .x_end()
            .iter()
            .zip(&exact)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        errors.push(error);
    }
    for order in observed_orders(&errors) {
        assert!(
            (4.6..5.4).contains(&order),
            "observed order {order}, errors {errors:?}"
        );
    }
}

#[test]
fn adaptive_dopri5_error_scales_with_tolerance() {
    // One full eccentric orbit; the global error should fall with the tolerance, roughly in
    // proportion (a factor 100 in tolerance gives a factor between 15 and 700 in error) and
    // stay within a modest multiple of it.
    let (mu, e) = (1.0, 0.6);
    let t_end = 2.0 * std::f64::consts::PI;
    let x0 = kepler_start(mu, e);
    let exact = kepler_exact(mu, e, t_end);
    let mut errors = Vec::new();
    let mut accepted = Vec::new();
    let tolerances = [1e-5, 1e-7, 1e-9, 1e-11];
    for tol in tolerances {
        let method = Method::Dopri5(Dopri5Settings::with_tolerances(tol, tol));
        let mut integrator = Integrator::new(method, 4, 1, &[1.0; 4]).unwrap();
        let mut out = integrator.new_output();
        let mut rhs = Kepler;
        assert_eq!(rhs.n_states(), 4);
        let params = [mu];
        let req = IntervalRequest {
            sensitivities: SensitivityMode::StatesOnly,
            ..request(t_end, &x0, &params)
        };
        integrator.integrate(&mut rhs, &req, &mut out).unwrap();
        let error = out
            .x_end()
            .iter()
            .zip(&exact)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(error < 1000.0 * tol, "tol {tol}: error {error}");
        errors.push(error);
        accepted.push(out.stats.steps_accepted);
    }
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!((15.0..700.0).contains(&ratio), "errors {errors:?}");
    }
    // Work grows like tol^(-1/5): a factor 100 in tolerance costs a factor 100^(1/5) ≈ 2.5.
    for w in accepted.windows(2) {
        let ratio = w[1] as f64 / w[0] as f64;
        assert!((1.8..3.5).contains(&ratio), "accepted steps {accepted:?}");
    }
}

#[test]
fn adaptive_sensitivities_approach_the_ode_sensitivity() {
    // For x' = x cos t, ∂x(t)/∂x0 = exp(sin t) exactly: the discrete map's exact derivative is
    // within the integration error of the ODE's.
    let t_end: f64 = 3.0;
    let exact = t_end.sin().exp();
    for tol in [1e-6, 1e-9, 1e-12] {
        let method = Method::Dopri5(Dopri5Settings::with_tolerances(tol, tol));
        let mut integrator = Integrator::new(method, 1, 0, &[1.0]).unwrap();
        let mut out = integrator.new_output();
        integrator
            .integrate(&mut ExpSin, &request(t_end, &[1.0], &[]), &mut out)
            .unwrap();
        let error = (out.s_x_end().unwrap()[0] - exact).abs();
        assert!(
            error < 100.0 * tol,
            "tol {tol}: sensitivity error {error:e}"
        );
    }
}
