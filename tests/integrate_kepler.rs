//! Kepler orbit, 10 revolutions with adaptive DOPRI5 at tight tolerance: energy and angular
//! momentum conserved to better than 1e-9 relative, and the final state against the closed form.

mod integrate_support;

use integrate_support::{kepler_exact, kepler_start, Kepler};
use ocp::integrate::{Dopri5Settings, Integrator, IntervalRequest, Method, SensitivityMode};

fn energy(mu: f64, x: &[f64]) -> f64 {
    0.5 * (x[2] * x[2] + x[3] * x[3]) - mu / (x[0] * x[0] + x[1] * x[1]).sqrt()
}

fn angular_momentum(x: &[f64]) -> f64 {
    x[0] * x[3] - x[1] * x[2]
}

#[test]
fn kepler_ten_revolutions_conserve_energy_and_angular_momentum() {
    let (mu, e) = (1.0, 0.5);
    let period = 2.0 * std::f64::consts::PI;
    let x0 = kepler_start(mu, e);
    let output_times: Vec<f64> = (1..=10).map(|k| k as f64 * period).collect();
    let method = Method::Dopri5(Dopri5Settings::with_tolerances(1e-13, 1e-13));
    let mut integrator = Integrator::new(method, 4, 1, &[1.0; 4]).unwrap();
    let mut out = integrator.new_output();
    let request = IntervalRequest {
        t_start: 0.0,
        t_end: 10.0 * period,
        x_start: &x0,
        params: &[mu],
        forced_step_ends: &[],
        output_times: &output_times,
        sensitivities: SensitivityMode::StatesOnly,
    };
    integrator
        .integrate(&mut Kepler, &request, &mut out)
        .unwrap();
    assert_eq!(out.stats.jacobian_evaluations, 0);
    let energy0 = energy(mu, &x0);
    let momentum0 = angular_momentum(&x0);
    for k in 0..10 {
        let x = out.output_state(k).unwrap();
        let energy_drift = ((energy(mu, x) - energy0) / energy0).abs();
        let momentum_drift = ((angular_momentum(x) - momentum0) / momentum0).abs();
        assert!(
            energy_drift < 1e-9,
            "revolution {}: energy drift {energy_drift:e}",
            k + 1
        );
        assert!(
            momentum_drift < 1e-9,
            "revolution {}: angular momentum drift {momentum_drift:e}",
            k + 1
        );
    }
    // Back at periapsis after each revolution (closed form), to a tolerance allowing the phase
    // error accumulated over 10 revolutions.
    let exact = kepler_exact(mu, e, 10.0 * period);
    for (a, b) in out.x_end().iter().zip(&exact) {
        assert!(
            (a - b).abs() < 1e-8,
            "final state {:?} vs {exact:?}",
            out.x_end()
        );
    }
    assert_eq!(out.output_state(9).unwrap(), out.x_end());
}
