//! What an interval integration is asked for and what it returns: the request, the outputs
//! (states and sensitivities at the end and at output times), the recorded step sequence and
//! the evaluation statistics. Plain data; the driver fills it.

use super::settings::SensitivityMode;

/// One interval to integrate: from `t_start` to `t_end` (`t_end >= t_start`), starting at
/// `x_start`, with parameters `params`.
#[derive(Clone, Copy, Debug)]
pub struct IntervalRequest<'a> {
    pub t_start: f64,
    pub t_end: f64,
    pub x_start: &'a [f64],
    pub params: &'a [f64],
    /// Times strictly inside the interval that must be step ends (table knots, stage cut-offs,
    /// path-constraint points), in any order; times equal to an interval end are allowed and
    /// ignored.
    pub forced_step_ends: &'a [f64],
    /// Times in `[t_start, t_end]`, non-decreasing, at which states (and sensitivities) are
    /// returned. They are step ends too.
    pub output_times: &'a [f64],
    pub sensitivities: SensitivityMode,
}

/// The step ends of one integration, starting with `t_start` and ending with `t_end`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepSequence {
    pub times: Vec<f64>,
}

impl StepSequence {
    /// `n_steps` equal steps from `t_start` to `t_end`, both ends exact.
    pub fn uniform(t_start: f64, t_end: f64, n_steps: usize) -> StepSequence {
        let n = n_steps.max(1);
        let mut times: Vec<f64> = (0..n)
            .map(|k| t_start + (t_end - t_start) * (k as f64) / (n as f64))
            .collect();
        times.push(t_end);
        StepSequence { times }
    }

    pub fn n_steps(&self) -> usize {
        self.times.len().saturating_sub(1)
    }
}

/// Evaluation counts of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IntegratorStats {
    pub steps_accepted: usize,
    pub steps_rejected: usize,
    /// Calls of `OdeRhs::rhs` (including the initial-step estimate).
    pub rhs_evaluations: usize,
    /// Calls of `OdeRhs::rhs_jacobian`.
    pub jacobian_evaluations: usize,
    /// Rejected steps whose trial stages failed (an `RhsError` or a non-finite value).
    pub stage_failures: usize,
}

impl IntegratorStats {
    pub fn add(&mut self, other: &IntegratorStats) {
        self.steps_accepted += other.steps_accepted;
        self.steps_rejected += other.steps_rejected;
        self.rhs_evaluations += other.rhs_evaluations;
        self.jacobian_evaluations += other.jacobian_evaluations;
        self.stage_failures += other.stage_failures;
    }
}

/// Results of one interval integration. Buffers are reused across calls: build one per problem
/// with `Integrator::new_output` and pass it to every call.
///
/// Sensitivity matrices are `n × (n + np)`, column-major: the first `n` columns are
/// `S_x = ∂x/∂x_start`, the last `np` columns `S_p = ∂x/∂p`.
#[derive(Clone, Debug, Default)]
pub struct IntervalOutput {
    pub(crate) n_states: usize,
    pub(crate) n_params: usize,
    pub(crate) has_sensitivities: bool,
    pub(crate) x_end: Vec<f64>,
    pub(crate) sensitivity_end: Vec<f64>,
    pub(crate) n_outputs: usize,
    pub(crate) output_states: Vec<f64>,
    pub(crate) output_sensitivities: Vec<f64>,
    /// The accepted step sequence: replaying it with `Integrator::integrate_frozen` reproduces
    /// these results exactly.
    pub steps: StepSequence,
    pub stats: IntegratorStats,
    /// The step size the controller proposes after the last accepted step (DOPRI5), a good
    /// `initial_step` for the following interval.
    pub next_step_proposal: Option<f64>,
    /// The largest scaled local error estimate of the steps (DOPRI5's embedded estimate in the
    /// norm of its step control, where 1 is the tolerance): at most 1 when the steps were
    /// chosen, and on a frozen replay how well the recorded steps still fit the trajectory
    /// (0 for RK4, which has no estimate).
    pub max_step_error: f64,
}

impl IntervalOutput {
    pub fn new(n_states: usize, n_params: usize) -> IntervalOutput {
        IntervalOutput {
            n_states,
            n_params,
            ..IntervalOutput::default()
        }
    }

    pub fn n_states(&self) -> usize {
        self.n_states
    }

    pub fn n_params(&self) -> usize {
        self.n_params
    }

    pub fn x_end(&self) -> &[f64] {
        &self.x_end
    }

    /// The whole `n × (n + np)` sensitivity matrix at `t_end`, if sensitivities were requested.
    pub fn sensitivity_end(&self) -> Option<&[f64]> {
        self.has_sensitivities.then_some(&self.sensitivity_end[..])
    }

    /// `∂x(t_end)/∂x_start`, `n × n` column-major.
    pub fn s_x_end(&self) -> Option<&[f64]> {
        self.sensitivity_end()
            .map(|s| &s[..self.n_states * self.n_states])
    }

    /// `∂x(t_end)/∂p`, `n × np` column-major.
    pub fn s_p_end(&self) -> Option<&[f64]> {
        self.sensitivity_end()
            .map(|s| &s[self.n_states * self.n_states..])
    }

    pub fn n_outputs(&self) -> usize {
        self.n_outputs
    }

    /// The state at output time `k` (the order of `IntervalRequest::output_times`).
    pub fn output_state(&self, k: usize) -> Option<&[f64]> {
        let n = self.n_states;
        (k < self.n_outputs).then(|| &self.output_states[k * n..(k + 1) * n])
    }

    /// The `n × (n + np)` sensitivity matrix at output time `k`.
    pub fn output_sensitivity(&self, k: usize) -> Option<&[f64]> {
        let size = self.n_states * (self.n_states + self.n_params);
        (self.has_sensitivities && k < self.n_outputs)
            .then(|| &self.output_sensitivities[k * size..(k + 1) * size])
    }

    pub fn output_s_x(&self, k: usize) -> Option<&[f64]> {
        self.output_sensitivity(k)
            .map(|s| &s[..self.n_states * self.n_states])
    }

    pub fn output_s_p(&self, k: usize) -> Option<&[f64]> {
        self.output_sensitivity(k)
            .map(|s| &s[self.n_states * self.n_states..])
    }
}
