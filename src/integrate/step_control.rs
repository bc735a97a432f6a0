//! Step-size control of the adaptive integrator: the (PI) controller, the initial-step estimate
//! and the smallest admissible step. Works on nominal states only — sensitivities never
//! influence the step sequence, so that it is a constant of the discrete map.

use super::problem::OdeRhs;
use super::settings::Dopri5Settings;
use super::stepper::Workspace;

/// The step-size controller of Hairer's DOPRI5: `h_new = h · safety · err^-α · err_old^β`,
/// `α = 1/(q+1) − 0.75 β` for an embedded pair of order q, the factor clamped to
/// `[min_factor, max_factor]`, and no increase right after a rejection.
#[derive(Clone, Debug)]
pub(crate) struct StepController {
    safety: f64,
    min_factor: f64,
    max_factor: f64,
    alpha: f64,
    beta: f64,
    err_old: f64,
    last_rejected: bool,
}

impl StepController {
    pub fn new(settings: &Dopri5Settings, error_order: u32) -> StepController {
        StepController {
            safety: settings.safety,
            min_factor: settings.min_factor,
            max_factor: settings.max_factor,
            alpha: 1.0 / (error_order as f64 + 1.0) - 0.75 * settings.pi_beta,
            beta: settings.pi_beta,
            err_old: 1e-4,
            last_rejected: false,
        }
    }

    /// The next step size after accepting a step of size `h` with scaled error `err <= 1`.
    pub fn accepted(&mut self, h: f64, err: f64) -> f64 {
        let err = err.max(1e-16);
        let factor = (self.safety * err.powf(-self.alpha) * self.err_old.powf(self.beta))
            .clamp(self.min_factor, self.max_factor);
        self.err_old = err.max(1e-4);
        let h_new = h * factor;
        let h_new = if self.last_rejected {
            h_new.min(h)
        } else {
            h_new
        };
        self.last_rejected = false;
        h_new
    }

    /// The retry step size after rejecting a step of size `h` with scaled error `err > 1`.
    pub fn rejected(&mut self, h: f64, err: f64) -> f64 {
        self.last_rejected = true;
        h * (self.safety * err.powf(-self.alpha)).clamp(self.min_factor, 1.0)
    }

    /// The retry step size after a step whose trial stages failed (NaN, `RhsError`): the
    /// solution may be fine with a shorter step that keeps the stages in the valid domain.
    pub fn failed(&mut self, h: f64) -> f64 {
        self.last_rejected = true;
        h * self.min_factor.min(0.25)
    }
}

/// The smallest step the controller may propose at `t`: below it `t + h` no longer resolves.
pub(crate) fn smallest_step(settings: &Dopri5Settings, t: f64, t_end: f64) -> f64 {
    settings
        .min_step
        .max(16.0 * f64::EPSILON * t.abs().max(t_end.abs()))
}

/// Hairer's initial step estimate (Solving ODEs I, II.4): a step whose explicit Euler error
/// would be about 1 % of the tolerance, from `f` at the start (already in the first stage) and one
/// extra evaluation. A failing extra evaluation only makes the estimate cruder.
pub(crate) fn initial_step(
    work: &mut Workspace,
    rhs: &mut dyn OdeRhs,
    t: f64,
    p: &[f64],
    rtol: f64,
    order: u32,
    h_max: f64,
) -> f64 {
    let n = work.n_states;
    if n == 0 {
        return h_max;
    }
    let mut norm_f0 = 0.0;
    let mut norm_x0 = 0.0;
    for i in 0..n {
        let scale = work.atol[i] + rtol * work.x[i].abs();
        norm_f0 += (work.k[i] / scale).powi(2);
        norm_x0 += (work.x[i] / scale).powi(2);
    }
    let norm_f0 = (norm_f0 / n as f64).sqrt();
    let norm_x0 = (norm_x0 / n as f64).sqrt();
    let h0 = if norm_f0 <= 1e-5 || norm_x0 <= 1e-5 {
        1e-6 * h_max
    } else {
        0.01 * norm_x0 / norm_f0
    };
    let h0 = h0.min(h_max);
    // The trial Euler state goes into the stage-state buffer, the trial derivative into the
    // second stage: both are overwritten by the first step.
    for i in 0..n {
        work.stage_state[i] = work.x[i] + h0 * work.k[i];
    }
    let trial = std::mem::take(&mut work.stage_state);
    let evaluated = work.eval_scratch(rhs, t + h0, &trial, p);
    work.stage_state = trial;
    if evaluated.is_err() {
        return h0 * 0.01;
    }
    let mut norm_df = 0.0;
    for i in 0..n {
        let scale = work.atol[i] + rtol * work.x[i].abs();
        norm_df += ((work.k[n + i] - work.k[i]) / scale).powi(2);
    }
    let second_derivative = (norm_df / n as f64).sqrt() / h0;
    let largest = second_derivative.max(norm_f0);
    let h1 = if largest <= 1e-15 {
        (h0 * 1e-3).max(1e-6 * h_max)
    } else {
        (0.01 / largest).powf(1.0 / (order as f64 + 1.0))
    };
    (100.0 * h0).min(h1).min(h_max)
}
