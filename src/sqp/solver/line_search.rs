//! The line search of one iteration: backtracking on the l1 merit with the nonmonotone Armijo
//! test, and the second-order correction tried when the full step is rejected. Gives the
//! accepted trial point or nothing; it moves no iterate and resets nothing (`recover.rs`
//! decides what a failed search leads to).

use super::qps::{usable, QpHessian, Qps};
use super::state::State;
use super::step::Step;
use crate::nlp::CscPattern;
use crate::sqp::log::IterationLog;
use crate::sqp::merit::{directional_derivative, merit, next_step_length, row_violations};
use crate::sqp::qp::{QpBounds, QpData};
use crate::sqp::scaling::ScaledNlp;
use crate::sqp::settings::SqpSettings;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// J d for the CSC Jacobian values.
fn jac_times(pattern: &CscPattern, jac: &[f64], d: &[f64], out: &mut [f64]) {
    out.iter_mut().for_each(|v| *v = 0.0);
    for j in 0..pattern.n_cols {
        for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
            out[pattern.row_idx[k]] += jac[k] * d[j];
        }
    }
}

/// The trial point the line search accepted.
pub(super) struct Accepted {
    pub x: Vec<f64>,
    pub f: f64,
    pub g: Vec<f64>,
    pub alpha: f64,
    pub merit: f64,
    /// The point of the second-order correction.
    pub second_order: bool,
}

/// Stage 5: backtracking on the l1 merit with the Armijo test; when the full step is
/// rejected, one second-order correction (a QP with the constraint constant
/// g(x + d) - J d) is tried first. Trial points where the NLP cannot be evaluated are
/// rejected like points of higher merit. `Ok(None)` is a failed search.
#[allow(clippy::too_many_arguments)]
pub(super) fn line_search(
    problem: &mut ScaledNlp<'_>,
    qps: &mut Qps,
    bounds: &QpBounds<'_>,
    state: &State,
    step: &Step,
    hessian: &QpHessian<'_>,
    weights: &[f64],
    violations: &[f64],
    reference_merit: f64,
    settings: &SqpSettings,
    time_left: f64,
    log: &mut IterationLog<'_>,
) -> Result<Option<Accepted>, crate::nlp::EvalError> {
    let n = state.x.len();
    let m = state.g.len();
    let phi_0 = merit(state.f, violations, weights);
    let mut derivative = directional_derivative(
        dot(&state.grad, &step.d),
        violations,
        &step.linear_violations,
        weights,
    );
    let mut trial_violations = Vec::with_capacity(m);
    if derivative >= 0.0 {
        // Rounding in the QP answer: fall back on the curvature term, which is negative
        // for any nonzero step of a convex QP.
        derivative = -1e-12 * (1.0 + phi_0.abs());
    }
    let clamp = |j: usize, v: f64| v.clamp(bounds.x_lower[j], bounds.x_upper[j]);
    let mut alpha = 1.0;
    let mut g_trial = vec![0.0; m];
    let mut x_trial = vec![0.0; n];
    let mut tried_soc = !settings.second_order_correction;
    // Nonmonotone Armijo test against the largest merit of the last few points.
    let phi_ref = reference_merit.max(phi_0);
    loop {
        for j in 0..n {
            x_trial[j] = clamp(j, state.x[j] + alpha * step.d[j]);
        }
        let trial = problem.eval_functions(&x_trial, &mut g_trial);
        let phi_trial = match trial {
            Ok(f) => {
                row_violations(
                    &g_trial,
                    bounds.g_lower,
                    bounds.g_upper,
                    &mut trial_violations,
                );
                let phi = merit(f, &trial_violations, weights);
                if phi <= phi_ref + settings.armijo_constant * alpha * derivative {
                    return Ok(Some(Accepted {
                        x: x_trial,
                        f,
                        g: g_trial,
                        alpha,
                        merit: phi,
                        second_order: false,
                    }));
                }
                log.detail(&format!(
                    "alpha {alpha:.3e}: merit {phi:.8e} rejected (phi0 {phi_0:.8e})"
                ));
                phi
            }
            Err(e) => {
                log.detail(&format!("alpha {alpha:.3e}: evaluation failed: {e}"));
                f64::NAN
            }
        };
        if !tried_soc && alpha == 1.0 && phi_trial.is_finite() && !step.elastic {
            tried_soc = true;
            // Second-order correction: constraint constant g(x + d) - J d.
            let mut jd = vec![0.0; m];
            jac_times(&problem.pattern, &state.jac, &step.d, &mut jd);
            let constant: Vec<f64> = (0..m).map(|i| g_trial[i] - jd[i]).collect();
            let data = QpData {
                x: &state.x,
                constraint_constant: &constant,
                jac_values: &state.jac,
                gradient: &state.grad,
                hessian_upper: hessian.normal,
                slack_weight: 0.0,
                augmentation: hessian.rho,
                held: hessian.held,
            };
            let soc = qps.solve(false, &data, bounds, time_left);
            if usable(soc.status) {
                let mut x_soc = vec![0.0; n];
                for j in 0..n {
                    x_soc[j] = clamp(j, state.x[j] + soc.step[j]);
                }
                let mut g_soc = vec![0.0; m];
                if let Ok(f) = problem.eval_functions(&x_soc, &mut g_soc) {
                    row_violations(
                        &g_soc,
                        bounds.g_lower,
                        bounds.g_upper,
                        &mut trial_violations,
                    );
                    let phi = merit(f, &trial_violations, weights);
                    if phi <= phi_ref + settings.armijo_constant * derivative {
                        return Ok(Some(Accepted {
                            x: x_soc,
                            f,
                            g: g_soc,
                            alpha: 1.0,
                            merit: phi,
                            second_order: true,
                        }));
                    }
                    log.detail(&format!(
                        "second-order correction rejected: merit {phi:.8e}"
                    ));
                }
            }
        }
        alpha = if phi_trial.is_finite() {
            next_step_length(alpha, phi_0, derivative, phi_trial)
        } else {
            0.5 * alpha
        };
        if alpha < settings.min_step_length {
            return Ok(None);
        }
    }
}
