//! The shooting-interval driver: integrates one interval `[t_start, t_end]` with DOPRI5
//! (adaptive), RK4 (fixed steps) or a recorded step sequence (frozen replay), hitting every
//! forced step end and output time exactly, and returns states, sensitivities, the accepted step
//! sequence and statistics.
//!
//! Owns `Integrator` (settings plus workspace, built once per problem). It chooses the step
//! ends; `stepper` computes the steps, `step_control` sizes them. It knows nothing of phases or
//! the NLP: the transcription maps its results into shooting constraints.

use super::error::IntegrateError;
use super::output::{IntervalOutput, IntervalRequest, StepSequence};
use super::problem::OdeRhs;
use super::settings::{Dopri5Settings, Method, Rk4Settings, SensitivityMode};
use super::step_control::{initial_step, smallest_step, StepController};
use super::stepper::{StageJacobians, Workspace};
use super::tableau::{Tableau, DOPRI5, RK4};

/// More steps than this in one fixed-step interval means a mistaken `max_step`.
const MAX_FIXED_STEPS: f64 = 1e8;

/// An integrator for one problem size: its method, the states' absolute tolerances and every
/// buffer the steps use.
#[derive(Clone, Debug)]
pub struct Integrator {
    method: Method,
    n_states: usize,
    n_params: usize,
    work: Workspace,
    /// Sorted distinct step ends that must be hit, after `t_start`, ending with `t_end`.
    boundaries: Vec<f64>,
}

/// Where the step ends come from.
enum Schedule<'a> {
    Adaptive(&'a Dopri5Settings),
    Fixed(&'a Rk4Settings),
    Frozen(&'a [f64]),
}

/// A schedule with what it remembers across one interval's steps.
enum Plan<'a> {
    Adaptive(&'a Dopri5Settings, Adaptive),
    /// RK4's settings and the stretch being cut into equal steps.
    Fixed(&'a Rk4Settings, Segment),
    /// The recorded step ends and the index of the next one.
    Frozen(&'a [f64], usize),
}

/// DOPRI5's step-size control over one interval.
struct Adaptive {
    controller: StepController,
    h_proposal: f64,
    h_max: f64,
    /// Why the last attempt failed, reported if the step size then underflows.
    last_failure: Option<IntegrateError>,
    /// The state with the largest error at the last attempt.
    worst_state: usize,
    attempts: usize,
}

/// The stretch between two boundaries that fixed steps cut into equal steps.
struct Segment {
    start: f64,
    steps: usize,
    done: usize,
}

/// The step loop's position in one interval (on the stack: nothing is allocated per step).
struct Walk<'a> {
    t: f64,
    plan: Plan<'a>,
    tableau: &'static Tableau,
    with_sens: bool,
    output_cursor: usize,
    boundary_cursor: usize,
    /// The largest scaled error estimate of the accepted steps so far.
    max_error: f64,
}

/// The end of the step being attempted.
#[derive(Clone, Copy)]
struct StepEnd {
    t_next: f64,
    h: f64,
    /// The next step end that must be hit.
    boundary: f64,
}

impl<'a> Walk<'a> {
    /// At the interval's start, before any step (DOPRI5's first proposal is set by
    /// `Integrator::start_adaptive`).
    fn new(
        request: &IntervalRequest,
        schedule: &Schedule<'a>,
        tableau: &'static Tableau,
        with_sens: bool,
    ) -> Walk<'a> {
        let t = request.t_start;
        let plan = match *schedule {
            Schedule::Adaptive(settings) => Plan::Adaptive(
                settings,
                Adaptive {
                    controller: StepController::new(settings, tableau.error_order),
                    h_proposal: 0.0,
                    h_max: settings
                        .max_step
                        .unwrap_or(f64::INFINITY)
                        .min(request.t_end - t),
                    last_failure: None,
                    worst_state: 0,
                    attempts: 0,
                },
            ),
            Schedule::Fixed(settings) => Plan::Fixed(
                settings,
                Segment {
                    start: t,
                    steps: 0,
                    done: 0,
                },
            ),
            Schedule::Frozen(times) => Plan::Frozen(times, 1),
        };
        Walk {
            t,
            plan,
            tableau,
            with_sens,
            output_cursor: 0,
            boundary_cursor: 0,
            max_error: 0.0,
        }
    }

    /// The next step end: DOPRI5's proposal (or the boundary within 1 % of it), the next of
    /// the equal fixed steps to the boundary, or the next recorded one.
    fn step_end(&mut self, boundary: f64, t_end: f64) -> Result<f64, IntegrateError> {
        let t = self.t;
        match &mut self.plan {
            Plan::Adaptive(settings, adaptive) => {
                let h_try = adaptive.h_proposal.min(adaptive.h_max);
                // Within 1 % of a boundary, go to it rather than leave a sliver step.
                if t + 1.01 * h_try >= boundary {
                    return Ok(boundary);
                }
                if h_try < smallest_step(settings, t, t_end) {
                    return Err(adaptive.last_failure.take().unwrap_or(
                        IntegrateError::StepSizeUnderflow {
                            t,
                            step: h_try,
                            state_index: adaptive.worst_state,
                        },
                    ));
                }
                Ok(t + h_try)
            }
            Plan::Fixed(settings, segment) => {
                if segment.done == segment.steps {
                    segment.start = t;
                    segment.done = 0;
                    let ratio = (boundary - segment.start) / settings.max_step;
                    if ratio > MAX_FIXED_STEPS {
                        return Err(IntegrateError::invalid(format!(
                            "rk4 `max_step` {} needs more than {MAX_FIXED_STEPS:e} steps",
                            settings.max_step
                        )));
                    }
                    // The tolerance keeps an exact multiple of max_step from gaining a step.
                    segment.steps = ((ratio * (1.0 - 1e-12)).ceil() as usize).max(1);
                }
                segment.done += 1;
                if segment.done == segment.steps {
                    Ok(boundary)
                } else {
                    Ok(segment.start
                        + (boundary - segment.start) * (segment.done as f64)
                            / (segment.steps as f64))
                }
            }
            Plan::Frozen(times, cursor) => {
                let t_next = times[*cursor];
                if t_next > boundary {
                    return Err(IntegrateError::FrozenStepsMismatch {
                        message: format!("required step end {boundary} is not in the sequence"),
                    });
                }
                *cursor += 1;
                Ok(t_next)
            }
        }
    }
}

impl Integrator {
    /// `state_nominal` are the states' typical magnitudes (positive): DOPRI5's absolute tolerance
    /// of state i is `atol · state_nominal[i]`.
    pub fn new(
        method: Method,
        n_states: usize,
        n_params: usize,
        state_nominal: &[f64],
    ) -> Result<Integrator, IntegrateError> {
        method.validate()?;
        if state_nominal.len() != n_states {
            return Err(IntegrateError::invalid(format!(
                "{} state nominal values given for {n_states} states",
                state_nominal.len()
            )));
        }
        if let Some(i) = state_nominal
            .iter()
            .position(|v| !(v.is_finite() && *v > 0.0))
        {
            return Err(IntegrateError::invalid(format!(
                "nominal value of state {i} must be positive and finite, got {}",
                state_nominal[i]
            )));
        }
        let mut work = Workspace::new(n_states, n_params);
        let atol = match &method {
            Method::Dopri5(settings) => settings.atol,
            Method::Rk4(_) => 0.0,
        };
        for (a, nominal) in work.atol.iter_mut().zip(state_nominal) {
            *a = atol * nominal;
        }
        Ok(Integrator {
            method,
            n_states,
            n_params,
            work,
            boundaries: Vec::with_capacity(16),
        })
    }

    pub fn method(&self) -> &Method {
        &self.method
    }

    pub fn n_states(&self) -> usize {
        self.n_states
    }

    pub fn n_params(&self) -> usize {
        self.n_params
    }

    /// An output buffer of the right size for this integrator.
    pub fn new_output(&self) -> IntervalOutput {
        IntervalOutput::new(self.n_states, self.n_params)
    }

    /// Integrates one interval, choosing the steps (DOPRI5) or cutting it into equal steps
    /// (RK4). `out.steps` records the accepted step ends for a later frozen replay.
    pub fn integrate(
        &mut self,
        rhs: &mut dyn OdeRhs,
        request: &IntervalRequest,
        out: &mut IntervalOutput,
    ) -> Result<(), IntegrateError> {
        let method = self.method.clone();
        match &method {
            Method::Dopri5(settings) => self.run(rhs, request, Schedule::Adaptive(settings), out),
            Method::Rk4(settings) => self.run(rhs, request, Schedule::Fixed(settings), out),
        }
    }

    /// Integrates one interval on the given step ends, without step control, with this
    /// integrator's method (DOPRI5's 5th-order solution or RK4). Replaying the sequence an
    /// `integrate` call recorded, at the same inputs, reproduces its results bit for bit; at
    /// perturbed inputs it evaluates the same discrete map, whose exact derivatives the
    /// sensitivities are. Every forced step end and output time must be in the sequence.
    pub fn integrate_frozen(
        &mut self,
        rhs: &mut dyn OdeRhs,
        request: &IntervalRequest,
        steps: &StepSequence,
        out: &mut IntervalOutput,
    ) -> Result<(), IntegrateError> {
        self.run(rhs, request, Schedule::Frozen(&steps.times), out)
    }

    fn run(
        &mut self,
        rhs: &mut dyn OdeRhs,
        request: &IntervalRequest,
        schedule: Schedule,
        out: &mut IntervalOutput,
    ) -> Result<(), IntegrateError> {
        self.check_request(rhs, request)?;
        if let Schedule::Frozen(times) = &schedule {
            check_frozen(times, request)?;
        }
        self.build_boundaries(request);
        let with_sens = request.sensitivities == SensitivityMode::WithSensitivities;
        prepare_output(out, self.n_states, self.n_params, request, with_sens);
        self.work.start(request.x_start);
        let result = self.run_steps(rhs, request, &schedule, out, with_sens);
        out.stats = self.work.stats;
        result?;
        out.x_end.copy_from_slice(&self.work.x);
        if with_sens {
            out.sensitivity_end.copy_from_slice(&self.work.sens);
        }
        Ok(())
    }

    /// The step loop of one interval: choose the step end (`Walk::step_end`), attempt and
    /// judge the step (`try_step`), take it (`take_step`), until `t_end`.
    fn run_steps(
        &mut self,
        rhs: &mut dyn OdeRhs,
        request: &IntervalRequest,
        schedule: &Schedule,
        out: &mut IntervalOutput,
        with_sens: bool,
    ) -> Result<(), IntegrateError> {
        let t_end = request.t_end;
        let tableau: &'static Tableau = match &self.method {
            Method::Dopri5(_) => &DOPRI5,
            Method::Rk4(_) => &RK4,
        };
        let mut walk = Walk::new(request, schedule, tableau, with_sens);
        self.emit_outputs(walk.t, request, &mut walk.output_cursor, out, with_sens);
        if t_end == walk.t {
            return Ok(());
        }
        self.work
            .eval_first_stage(rhs, walk.t, request.params, with_sens)?;
        self.start_adaptive(rhs, request, &mut walk);
        while walk.t < t_end {
            let boundary = self.boundaries[walk.boundary_cursor];
            let t_next = walk.step_end(boundary, t_end)?;
            let step = StepEnd {
                t_next,
                h: t_next - walk.t,
                boundary,
            };
            if self.try_step(rhs, request, &mut walk, step)? {
                self.take_step(rhs, request, &mut walk, step, out)?;
            }
        }
        if let Plan::Frozen(times, cursor) = walk.plan {
            if cursor != times.len() {
                return Err(IntegrateError::FrozenStepsMismatch {
                    message: "the sequence has steps beyond the interval end".into(),
                });
            }
        }
        out.max_step_error = walk.max_error;
        out.next_step_proposal = match walk.plan {
            Plan::Adaptive(_, adaptive) => Some(adaptive.h_proposal),
            Plan::Fixed(..) | Plan::Frozen(..) => None,
        };
        Ok(())
    }

    /// DOPRI5's first step proposal: the setting's initial step, or the estimate from the
    /// first stage (which must have been evaluated).
    fn start_adaptive(&mut self, rhs: &mut dyn OdeRhs, request: &IntervalRequest, walk: &mut Walk) {
        let Plan::Adaptive(settings, adaptive) = &mut walk.plan else {
            return;
        };
        adaptive.h_proposal = match settings.initial_step {
            Some(h) => h.min(adaptive.h_max),
            None => initial_step(
                &mut self.work,
                rhs,
                walk.t,
                request.params,
                settings.rtol,
                walk.tableau.error_order,
                adaptive.h_max,
            ),
        };
    }

    /// Attempts the step and, when adaptive, accepts or rejects it on the nominal error
    /// only: `Ok(false)` is a rejected step (the next try is shorter).
    fn try_step(
        &mut self,
        rhs: &mut dyn OdeRhs,
        request: &IntervalRequest,
        walk: &mut Walk,
        step: StepEnd,
    ) -> Result<bool, IntegrateError> {
        let (t, t_next) = (walk.t, step.t_next);
        if let Plan::Adaptive(settings, adaptive) = &mut walk.plan {
            if adaptive.attempts == settings.max_steps {
                return Err(IntegrateError::MaxStepsExceeded {
                    t,
                    max_steps: settings.max_steps,
                });
            }
            adaptive.attempts += 1;
        }
        let jacobians = match (walk.with_sens, t_next < request.t_end) {
            (false, _) => StageJacobians::None,
            (true, true) => StageJacobians::AllStages,
            (true, false) => StageJacobians::NotAtNewState,
        };
        let attempt =
            self.work
                .attempt_step(rhs, walk.tableau, (t, t_next), request.params, jacobians);
        let tableau = walk.tableau;
        if let Plan::Adaptive(settings, adaptive) = &mut walk.plan {
            return self.judge(
                attempt,
                tableau,
                settings,
                adaptive,
                step,
                &mut walk.max_error,
            );
        }
        attempt?;
        if let Some(state_index) = self.work.non_finite_new_state() {
            return Err(IntegrateError::NonFiniteState {
                t: t_next,
                state_index,
            });
        }
        // A replayed DOPRI5 step still has its embedded estimate: how far the recorded step
        // is from what the step control would accept at these inputs.
        if let (Plan::Frozen(..), Method::Dopri5(settings), Some(weights)) =
            (&walk.plan, &self.method, tableau.error_weights.as_ref())
        {
            let (err, _) = self
                .work
                .error_norm(weights, tableau.n_stages, step.h, settings.rtol);
            // A NaN estimate (a non-finite stage the state did not show) counts as stale.
            walk.max_error = if err.is_nan() {
                f64::INFINITY
            } else {
                walk.max_error.max(err)
            };
        }
        Ok(true)
    }

    /// Accepts or rejects an adaptive step on its error norm and proposes the next step size;
    /// a failed stage evaluation or a non-finite state is a rejection too (unless the input
    /// is invalid).
    fn judge(
        &mut self,
        attempt: Result<(), IntegrateError>,
        tableau: &Tableau,
        settings: &Dopri5Settings,
        adaptive: &mut Adaptive,
        step: StepEnd,
        max_error: &mut f64,
    ) -> Result<bool, IntegrateError> {
        let (h, t_next) = (step.h, step.t_next);
        let verdict = attempt.and_then(|()| {
            let weights = tableau.error_weights.as_ref().ok_or_else(|| {
                IntegrateError::invalid("adaptive stepping needs an embedded error estimate")
            })?;
            let (err, worst) = self
                .work
                .error_norm(weights, tableau.n_stages, h, settings.rtol);
            adaptive.worst_state = worst;
            if err.is_finite() {
                Ok(err)
            } else {
                let state_index = self.work.non_finite_new_state().unwrap_or(worst);
                Err(IntegrateError::NonFiniteState {
                    t: t_next,
                    state_index,
                })
            }
        });
        let controller = &mut adaptive.controller;
        match verdict {
            Err(failure @ IntegrateError::InvalidInput { .. }) => Err(failure),
            Err(failure) => {
                self.work.stats.steps_rejected += 1;
                self.work.stats.stage_failures += 1;
                adaptive.h_proposal = controller.failed(h);
                adaptive.last_failure = Some(failure);
                Ok(false)
            }
            Ok(err) if err > 1.0 => {
                self.work.stats.steps_rejected += 1;
                adaptive.h_proposal = controller.rejected(h, err);
                Ok(false)
            }
            Ok(err) => {
                *max_error = max_error.max(err);
                let h_new = controller.accepted(h, err);
                // A step shortened to reach a boundary says little about the natural
                // step size: keep the earlier proposal if it was larger.
                adaptive.h_proposal = if t_next == step.boundary {
                    h_new.max(adaptive.h_proposal)
                } else {
                    h_new
                };
                adaptive.last_failure = None;
                Ok(true)
            }
        }
    }

    /// The step is accepted: sensitivities, bookkeeping, outputs, next first stage.
    fn take_step(
        &mut self,
        rhs: &mut dyn OdeRhs,
        request: &IntervalRequest,
        walk: &mut Walk,
        step: StepEnd,
        out: &mut IntervalOutput,
    ) -> Result<(), IntegrateError> {
        let t_next = step.t_next;
        let (tableau, with_sens) = (walk.tableau, walk.with_sens);
        if let Some((row, column)) = self.work.accept_step(tableau, step.h, with_sens) {
            return Err(IntegrateError::NonFiniteSensitivity {
                t: t_next,
                row,
                column,
            });
        }
        self.work.stats.steps_accepted += 1;
        walk.t = t_next;
        out.steps.times.push(walk.t);
        if walk.t == step.boundary {
            walk.boundary_cursor += 1;
            self.emit_outputs(walk.t, request, &mut walk.output_cursor, out, with_sens);
        }
        if !tableau.fsal && walk.t < request.t_end {
            self.work
                .eval_first_stage(rhs, walk.t, request.params, with_sens)?;
        }
        Ok(())
    }

    /// Copies the current state (and sensitivities) into every output slot due at `t`.
    fn emit_outputs(
        &self,
        t: f64,
        request: &IntervalRequest,
        cursor: &mut usize,
        out: &mut IntervalOutput,
        with_sens: bool,
    ) {
        let n = self.n_states;
        let size = n * (n + self.n_params);
        while *cursor < request.output_times.len() && request.output_times[*cursor] <= t {
            let k = *cursor;
            out.output_states[k * n..(k + 1) * n].copy_from_slice(&self.work.x);
            if with_sens {
                out.output_sensitivities[k * size..(k + 1) * size].copy_from_slice(&self.work.sens);
            }
            *cursor += 1;
        }
    }

    fn build_boundaries(&mut self, request: &IntervalRequest) {
        let (t_start, t_end) = (request.t_start, request.t_end);
        self.boundaries.clear();
        let inside = |t: &&f64| **t > t_start && **t < t_end;
        self.boundaries
            .extend(request.forced_step_ends.iter().filter(inside));
        self.boundaries
            .extend(request.output_times.iter().filter(inside));
        self.boundaries.push(t_end);
        self.boundaries.sort_unstable_by(f64::total_cmp);
        self.boundaries.dedup();
    }

    fn check_request(
        &self,
        rhs: &dyn OdeRhs,
        request: &IntervalRequest,
    ) -> Result<(), IntegrateError> {
        let (n, np) = (self.n_states, self.n_params);
        if rhs.n_states() != n || rhs.n_params() != np {
            return Err(IntegrateError::invalid(format!(
                "right-hand side has {} states and {} parameters, the integrator was built for {n} and {np}",
                rhs.n_states(),
                rhs.n_params()
            )));
        }
        if request.x_start.len() != n || request.params.len() != np {
            return Err(IntegrateError::invalid(format!(
                "request has {} states and {} parameters, expected {n} and {np}",
                request.x_start.len(),
                request.params.len()
            )));
        }
        let (t_start, t_end) = (request.t_start, request.t_end);
        if !(t_start.is_finite() && t_end.is_finite() && t_end >= t_start) {
            return Err(IntegrateError::invalid(format!(
                "interval [{t_start}, {t_end}] must be finite and not reversed"
            )));
        }
        if let Some(state_index) = request.x_start.iter().position(|v| !v.is_finite()) {
            return Err(IntegrateError::NonFiniteState {
                t: t_start,
                state_index,
            });
        }
        if let Some(k) = request.params.iter().position(|v| !v.is_finite()) {
            return Err(IntegrateError::invalid(format!(
                "parameter {k} is not finite"
            )));
        }
        let in_interval = |t: f64| t.is_finite() && t >= t_start && t <= t_end;
        if let Some(t) = request.forced_step_ends.iter().find(|t| !in_interval(**t)) {
            return Err(IntegrateError::invalid(format!(
                "forced step end {t} is outside the interval [{t_start}, {t_end}]"
            )));
        }
        if let Some(t) = request.output_times.iter().find(|t| !in_interval(**t)) {
            return Err(IntegrateError::invalid(format!(
                "output time {t} is outside the interval [{t_start}, {t_end}]"
            )));
        }
        if request.output_times.windows(2).any(|w| w[1] < w[0]) {
            return Err(IntegrateError::invalid(
                "output times must be non-decreasing",
            ));
        }
        Ok(())
    }
}

fn check_frozen(times: &[f64], request: &IntervalRequest) -> Result<(), IntegrateError> {
    let mismatch = |message: String| Err(IntegrateError::FrozenStepsMismatch { message });
    match (times.first(), times.last()) {
        (Some(&first), Some(&last)) if first == request.t_start && last == request.t_end => {}
        _ => {
            return mismatch(format!(
                "the sequence must start at {} and end at {}",
                request.t_start, request.t_end
            ))
        }
    }
    if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
        return mismatch("step ends must be strictly increasing".into());
    }
    Ok(())
}

fn prepare_output(
    out: &mut IntervalOutput,
    n_states: usize,
    n_params: usize,
    request: &IntervalRequest,
    with_sens: bool,
) {
    let size = n_states * (n_states + n_params);
    let n_outputs = request.output_times.len();
    out.n_states = n_states;
    out.n_params = n_params;
    out.has_sensitivities = with_sens;
    out.n_outputs = n_outputs;
    out.x_end.resize(n_states, 0.0);
    out.sensitivity_end
        .resize(if with_sens { size } else { 0 }, 0.0);
    out.output_states.resize(n_states * n_outputs, 0.0);
    out.output_sensitivities
        .resize(if with_sens { size * n_outputs } else { 0 }, 0.0);
    out.steps.times.clear();
    out.steps.times.push(request.t_start);
    out.next_step_proposal = None;
    out.max_step_error = 0.0;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::problem::RhsError;

    /// x' = λ x with λ = p[0]: one step of an explicit RK method is x1 = R(hλ) x0 with the
    /// method's stability polynomial R, so S_x = R(hλ) and S_p = h R'(hλ) x0 in closed form.
    struct Linear;

    impl OdeRhs for Linear {
        fn n_states(&self) -> usize {
            1
        }
        fn n_params(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, x: &[f64], p: &[f64], xdot: &mut [f64]) -> Result<(), RhsError> {
            xdot[0] = p[0] * x[0];
            Ok(())
        }
        fn rhs_jacobian(
            &mut self,
            t: f64,
            x: &[f64],
            p: &[f64],
            xdot: &mut [f64],
            jx: &mut [f64],
            jp: &mut [f64],
        ) -> Result<(), RhsError> {
            self.rhs(t, x, p, xdot)?;
            jx[0] = p[0];
            jp[0] = x[0];
            Ok(())
        }
    }

    fn one_step(method: Method, h: f64, lambda: f64, x0: f64) -> IntervalOutput {
        let mut integrator = Integrator::new(method, 1, 1, &[1.0]).expect("valid settings");
        let mut out = integrator.new_output();
        let request = IntervalRequest {
            t_start: 0.0,
            t_end: h,
            x_start: &[x0],
            params: &[lambda],
            forced_step_ends: &[],
            output_times: &[],
            sensitivities: SensitivityMode::WithSensitivities,
        };
        let steps = StepSequence {
            times: vec![0.0, h],
        };
        integrator
            .integrate_frozen(&mut Linear, &request, &steps, &mut out)
            .expect("step succeeds");
        out
    }

    /// Value and derivative of the polynomial with the given coefficients at z.
    fn polynomial(coefficients: &[f64], z: f64) -> (f64, f64) {
        let value = coefficients
            .iter()
            .enumerate()
            .map(|(k, c)| c * z.powi(k as i32))
            .sum();
        let slope = coefficients
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, c)| c * k as f64 * z.powi(k as i32 - 1))
            .sum();
        (value, slope)
    }

    fn check(method: Method, coefficients: &[f64]) {
        let (h, lambda, x0) = (0.3, -1.7, 2.5);
        let out = one_step(method, h, lambda, x0);
        let (r, r_slope) = polynomial(coefficients, h * lambda);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-14 * b.abs().max(1.0);
        assert!(
            close(out.x_end()[0], r * x0),
            "{} vs {}",
            out.x_end()[0],
            r * x0
        );
        assert!(close(out.s_x_end().unwrap()[0], r));
        assert!(close(out.s_p_end().unwrap()[0], h * r_slope * x0));
    }

    #[test]
    fn rk4_step_and_sensitivities_follow_its_stability_polynomial() {
        check(
            Method::Rk4(Rk4Settings { max_step: 1.0 }),
            &[1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0],
        );
    }

    #[test]
    fn dopri5_step_and_sensitivities_follow_its_stability_polynomial() {
        // R(z) = Σ_{k≤5} z^k/k! + z^6/600 (Hairer & Wanner, Solving ODEs I, II.5).
        let coefficients = [
            1.0,
            1.0,
            0.5,
            1.0 / 6.0,
            1.0 / 24.0,
            1.0 / 120.0,
            1.0 / 600.0,
        ];
        check(Method::Dopri5(Dopri5Settings::default()), &coefficients);
    }
}
