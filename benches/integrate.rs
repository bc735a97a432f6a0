//! Integrator speed on a 7-state launcher-like right-hand side (hand-written Jacobian, 8
//! parameters): one shooting interval of a 200 s phase cut into 10 intervals, with and without
//! sensitivities, adaptive DOPRI5 and fixed-step RK4. Prints steps per second and time per
//! interval; the numbers are recorded in docs/integrators.md.
//!
//! Run: `cargo bench --bench integrate`.

#[path = "../tests/integrate_support/launcher.rs"]
mod launcher;

use launcher::Launcher;
use ocp::integrate::{
    Dopri5Settings, Integrator, IntervalOutput, IntervalRequest, Method, Rk4Settings,
    SensitivityMode,
};
use std::time::{Duration, Instant};

fn measure(name: &str, method: Method, sensitivities: SensitivityMode) {
    let x0 = Launcher::initial_state();
    let p = Launcher::params();
    let mut integrator =
        Integrator::new(method, 7, 8, &Launcher::state_nominal()).expect("valid settings");
    let mut out: IntervalOutput = integrator.new_output();
    let mut rhs = Launcher;
    // The ten shooting intervals of the phase, each from the same start state (the work per
    // interval, not a trajectory, is measured).
    let grid: Vec<f64> = (0..=10).map(|k| k as f64 / 10.0).collect();
    let run_phase = |integrator: &mut Integrator, rhs: &mut Launcher, out: &mut IntervalOutput| {
        let mut steps = 0;
        let mut jacobians = 0;
        for w in grid.windows(2) {
            let request = IntervalRequest {
                t_start: w[0],
                t_end: w[1],
                x_start: &x0,
                params: &p,
                forced_step_ends: &[],
                output_times: &[],
                sensitivities,
            };
            integrator
                .integrate(rhs, &request, out)
                .expect("interval integrates");
            steps += out.stats.steps_accepted;
            jacobians += out.stats.jacobian_evaluations;
        }
        (steps, jacobians)
    };
    // Warm-up, then enough repetitions for about a second.
    run_phase(&mut integrator, &mut rhs, &mut out);
    let mut repetitions = 0usize;
    let mut total_steps = 0usize;
    let mut total_jacobians = 0usize;
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(1000) {
        let (steps, jacobians) = run_phase(&mut integrator, &mut rhs, &mut out);
        total_steps += steps;
        total_jacobians += jacobians;
        repetitions += 1;
    }
    let elapsed = start.elapsed().as_secs_f64();
    let intervals = repetitions * 10;
    println!(
        "{name:<34} {:>8.1} µs/interval {:>10.0} steps/s  {:>5.1} steps/interval  {:>5.1} jacobians/interval",
        1e6 * elapsed / intervals as f64,
        total_steps as f64 / elapsed,
        total_steps as f64 / intervals as f64,
        total_jacobians as f64 / intervals as f64,
    );
}

fn main() {
    println!("7-state launcher RHS, 8 parameters, phase of 200 s in 10 shooting intervals");
    for tol in [1e-6, 1e-8, 1e-10] {
        let method = Method::Dopri5(Dopri5Settings::with_tolerances(tol, tol));
        measure(
            &format!("dopri5 rtol {tol:e} + sens"),
            method.clone(),
            SensitivityMode::WithSensitivities,
        );
        measure(
            &format!("dopri5 rtol {tol:e} states only"),
            method,
            SensitivityMode::StatesOnly,
        );
    }
    let rk4 = Method::Rk4(Rk4Settings { max_step: 0.01 });
    measure(
        "rk4 10 steps/interval + sens",
        rk4.clone(),
        SensitivityMode::WithSensitivities,
    );
    measure(
        "rk4 10 steps/interval states only",
        rk4,
        SensitivityMode::StatesOnly,
    );
}
