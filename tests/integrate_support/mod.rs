//! Shared pieces of the integrator tests: hand-written right-hand sides with analytic
//! Jacobians, a finite-difference Jacobian check (`common_fd`), and central finite differences of a frozen
//! step sequence. Each test binary uses a subset.
// Each binary uses a subset; index expressions spell out (row + column * n) even for row 0.
#![allow(dead_code, clippy::identity_op, clippy::erasing_op)]

#[path = "../common_fd/mod.rs"]
mod common_fd;
pub mod launcher;

use common_fd::{check_rhs_jacobian, Tolerance};

use ocp::integrate::{
    Integrator, IntervalOutput, IntervalRequest, OdeRhs, RhsError, SensitivityMode, StepSequence,
};

/// x' = x cos t, exact x(t) = x0 exp(sin t − sin t0).
pub struct ExpSin;

impl OdeRhs for ExpSin {
    fn n_states(&self) -> usize {
        1
    }
    fn n_params(&self) -> usize {
        0
    }
    fn rhs(&mut self, t: f64, x: &[f64], _p: &[f64], xdot: &mut [f64]) -> Result<(), RhsError> {
        xdot[0] = x[0] * t.cos();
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
        jx[0] = t.cos();
        Ok(())
    }
}

/// Planar two-body problem, states (x, y, vx, vy), parameter μ.
pub struct Kepler;

impl OdeRhs for Kepler {
    fn n_states(&self) -> usize {
        4
    }
    fn n_params(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, x: &[f64], p: &[f64], xdot: &mut [f64]) -> Result<(), RhsError> {
        let r2 = x[0] * x[0] + x[1] * x[1];
        let r3 = r2 * r2.sqrt();
        xdot[0] = x[2];
        xdot[1] = x[3];
        xdot[2] = -p[0] * x[0] / r3;
        xdot[3] = -p[0] * x[1] / r3;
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
        let n = 4;
        jx.fill(0.0);
        jp.fill(0.0);
        let r2 = x[0] * x[0] + x[1] * x[1];
        let r = r2.sqrt();
        let r3 = r2 * r;
        let r5 = r3 * r2;
        let mu = p[0];
        jx[0 + 2 * n] = 1.0;
        jx[1 + 3 * n] = 1.0;
        // ∂(−μ x_i / r³)/∂x_j = −μ (δ_ij / r³ − 3 x_i x_j / r⁵)
        for i in 0..2 {
            for j in 0..2 {
                let delta = if i == j { 1.0 } else { 0.0 };
                jx[(2 + i) + j * n] = -mu * (delta / r3 - 3.0 * x[i] * x[j] / r5);
            }
        }
        jp[2] = -x[0] / r3;
        jp[3] = -x[1] / r3;
        Ok(())
    }
}

/// The exact Kepler state at time t for the orbit with semi-major axis 1, eccentricity `e`,
/// starting at periapsis at t = 0, with μ = `mu`.
pub fn kepler_exact(mu: f64, e: f64, t: f64) -> [f64; 4] {
    let a = 1.0;
    let mean_motion = (mu / (a * a * a)).sqrt();
    let mean_anomaly = mean_motion * t;
    let mut ecc_anomaly = mean_anomaly;
    for _ in 0..50 {
        let step =
            (ecc_anomaly - e * ecc_anomaly.sin() - mean_anomaly) / (1.0 - e * ecc_anomaly.cos());
        ecc_anomaly -= step;
        if step.abs() < 1e-16 {
            break;
        }
    }
    let (s, c) = ecc_anomaly.sin_cos();
    let b = a * (1.0 - e * e).sqrt();
    let edot = mean_motion / (1.0 - e * c);
    [a * (c - e), b * s, -a * s * edot, b * c * edot]
}

/// The periapsis state of the Kepler orbit above.
pub fn kepler_start(mu: f64, e: f64) -> [f64; 4] {
    kepler_exact(mu, e, 0.0)
}

/// A vertical ascent with a thrust table linear in time between knots (kinks at the knots):
/// states (h, v, m), parameters (g, ve, c_drag):
/// h' = v, v' = F(t)/m − g − c v|v|/m, m' = −F(t)/ve.
pub struct ThrustTable {
    pub knots: Vec<f64>,
    pub values: Vec<f64>,
}

impl ThrustTable {
    pub fn standard() -> ThrustTable {
        ThrustTable {
            knots: vec![0.0, 0.3, 0.55, 0.8, 2.0],
            values: vec![30.0, 26.0, 34.0, 12.0, 12.0],
        }
    }

    /// The table value; at a knot both sides agree (the table is continuous).
    pub fn thrust(&self, t: f64) -> f64 {
        let last = self.knots.len() - 1;
        if t <= self.knots[0] {
            return self.values[0];
        }
        for k in 0..last {
            if t <= self.knots[k + 1] {
                let w = (t - self.knots[k]) / (self.knots[k + 1] - self.knots[k]);
                return self.values[k] + w * (self.values[k + 1] - self.values[k]);
            }
        }
        self.values[last]
    }

    pub fn interior_knots(&self, t_start: f64, t_end: f64) -> Vec<f64> {
        self.knots
            .iter()
            .copied()
            .filter(|k| *k > t_start && *k < t_end)
            .collect()
    }
}

impl OdeRhs for ThrustTable {
    fn n_states(&self) -> usize {
        3
    }
    fn n_params(&self) -> usize {
        3
    }
    fn rhs(&mut self, t: f64, x: &[f64], p: &[f64], xdot: &mut [f64]) -> Result<(), RhsError> {
        let f = self.thrust(t);
        let (v, m) = (x[1], x[2]);
        xdot[0] = v;
        xdot[1] = f / m - p[0] - p[2] * v * v.abs() / m;
        xdot[2] = -f / p[1];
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
        let n = 3;
        let f = self.thrust(t);
        let (v, m) = (x[1], x[2]);
        jx.fill(0.0);
        jp.fill(0.0);
        jx[0 + 1 * n] = 1.0;
        jx[1 + 1 * n] = -p[2] * 2.0 * v.abs() / m;
        jx[1 + 2 * n] = -f / (m * m) + p[2] * v * v.abs() / (m * m);
        jp[1 + 0 * n] = -1.0;
        jp[1 + 2 * n] = -v * v.abs() / m;
        jp[2 + 1 * n] = f / (p[1] * p[1]);
        Ok(())
    }
}

/// A phase on normalised time τ ∈ [0, 1] with free start and duration: parameters
/// (t0, T, u0, u1, u2, g), physical time t = t0 + τ T, a throttle u(τ) linear between
/// (0, u0), (0.5, u1), (1, u2) — a kink at τ = 0.5 — and a thrust varying smoothly in physical
/// time. States (h, v, m); f(τ, x, p) = T · g(t, x, u(τ)) with
/// h' = v, v' = F(t) u / m − g, m' = −F(t) u / 3, F(t) = 20 (1 + 0.1 sin t).
pub struct FreeDurationPhase;

impl FreeDurationPhase {
    pub const KNOT: f64 = 0.5;

    fn throttle(tau: f64, p: &[f64]) -> (f64, [f64; 3]) {
        if tau <= Self::KNOT {
            let w = tau / Self::KNOT;
            (p[2] + w * (p[3] - p[2]), [1.0 - w, w, 0.0])
        } else {
            let w = (tau - Self::KNOT) / (1.0 - Self::KNOT);
            (p[3] + w * (p[4] - p[3]), [0.0, 1.0 - w, w])
        }
    }
}

impl OdeRhs for FreeDurationPhase {
    fn n_states(&self) -> usize {
        3
    }
    fn n_params(&self) -> usize {
        6
    }
    fn rhs(&mut self, tau: f64, x: &[f64], p: &[f64], xdot: &mut [f64]) -> Result<(), RhsError> {
        let duration = p[1];
        let t = p[0] + tau * duration;
        let (u, _) = Self::throttle(tau, p);
        let force = 20.0 * (1.0 + 0.1 * t.sin());
        xdot[0] = duration * x[1];
        xdot[1] = duration * (force * u / x[2] - p[5]);
        xdot[2] = duration * (-force * u / 3.0);
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        tau: f64,
        x: &[f64],
        p: &[f64],
        xdot: &mut [f64],
        jx: &mut [f64],
        jp: &mut [f64],
    ) -> Result<(), RhsError> {
        self.rhs(tau, x, p, xdot)?;
        let n = 3;
        let duration = p[1];
        let t = p[0] + tau * duration;
        let (u, du) = Self::throttle(tau, p);
        let force = 20.0 * (1.0 + 0.1 * t.sin());
        let dforce_dt = 2.0 * t.cos();
        let m = x[2];
        jx.fill(0.0);
        jp.fill(0.0);
        jx[0 + 1 * n] = duration;
        jx[1 + 2 * n] = -duration * force * u / (m * m);
        // Unscaled derivatives g, and ∂g/∂t for the start-time and duration columns.
        let g = [x[1], force * u / m - p[5], -force * u / 3.0];
        let dg_dt = [0.0, dforce_dt * u / m, -dforce_dt * u / 3.0];
        for i in 0..3 {
            jp[i + 0 * n] = duration * dg_dt[i];
            jp[i + 1 * n] = g[i] + duration * dg_dt[i] * tau;
        }
        for (k, dk) in du.iter().enumerate() {
            jp[1 + (2 + k) * n] = duration * force * dk / m;
            jp[2 + (2 + k) * n] = -duration * force * dk / 3.0;
        }
        jp[1 + 5 * n] = -duration;
        Ok(())
    }
}

/// Checks `rhs_jacobian` against central differences of `rhs` at one point (`common_fd`).
pub fn check_jacobian(rhs: &mut dyn OdeRhs, t: f64, x: &[f64], p: &[f64]) {
    let n = rhs.n_states();
    let np = rhs.n_params();
    let mut xdot = vec![0.0; n];
    let mut jx = vec![f64::NAN; n * n];
    let mut jp = vec![f64::NAN; n * np];
    rhs.rhs_jacobian(t, x, p, &mut xdot, &mut jx, &mut jp)
        .expect("jacobian evaluates");
    let tolerance = Tolerance {
        fail: 1e-6,
        enough: 1e-8,
        roundoff: 1e-15,
    };
    let checked = check_rhs_jacobian(x, p, &jx, &jp, tolerance, |x, p, xdot| {
        rhs.rhs(t, x, p, xdot).expect("rhs evaluates");
    });
    if let Err(e) = checked {
        panic!("jacobian {e}");
    }
}

/// Central finite differences of the frozen discrete map (x_start, p) ↦ (x(t_end), x at every
/// output time), one column per input, input j perturbed by `relative_step · input_nominal[j]`:
/// returns, per output (the end first, then the
/// output times), the `n × (n + np)` column-major matrix.
pub fn frozen_finite_differences(
    integrator: &mut Integrator,
    rhs: &mut dyn OdeRhs,
    request: &IntervalRequest,
    steps: &StepSequence,
    relative_step: f64,
    input_nominal: &[f64],
) -> Vec<Vec<f64>> {
    let n = integrator.n_states();
    let np = integrator.n_params();
    let m = n + np;
    let n_out = request.output_times.len();
    let mut result = vec![vec![0.0; n * m]; 1 + n_out];
    let mut out_plus = integrator.new_output();
    let mut out_minus = integrator.new_output();
    for column in 0..m {
        let (mut xp, mut xm) = (request.x_start.to_vec(), request.x_start.to_vec());
        let (mut pp, mut pm) = (request.params.to_vec(), request.params.to_vec());
        let delta;
        if column < n {
            delta = relative_step * input_nominal[column];
            xp[column] += delta;
            xm[column] -= delta;
        } else {
            delta = relative_step * input_nominal[column];
            pp[column - n] += delta;
            pm[column - n] -= delta;
        }
        let plus = IntervalRequest {
            x_start: &xp,
            params: &pp,
            sensitivities: SensitivityMode::StatesOnly,
            ..*request
        };
        let minus = IntervalRequest {
            x_start: &xm,
            params: &pm,
            sensitivities: SensitivityMode::StatesOnly,
            ..*request
        };
        integrator
            .integrate_frozen(rhs, &plus, steps, &mut out_plus)
            .expect("perturbed replay");
        integrator
            .integrate_frozen(rhs, &minus, steps, &mut out_minus)
            .expect("perturbed replay");
        for row in 0..n {
            result[0][row + column * n] =
                (out_plus.x_end()[row] - out_minus.x_end()[row]) / (2.0 * delta);
            for k in 0..n_out {
                let (a, b) = (
                    out_plus.output_state(k).unwrap(),
                    out_minus.output_state(k).unwrap(),
                );
                result[1 + k][row + column * n] = (a[row] - b[row]) / (2.0 * delta);
            }
        }
    }
    result
}

/// The largest difference between two `n × m` column-major sensitivity matrices, compared in
/// scaled variables (`S_ij · nominal_j / nominal_i`, inputs and states at their nominal scales)
/// and relative to the largest scaled entry of each column (at least 1e-6 of the largest scaled
/// entry of the matrix, for columns that are zero but for rounding).
pub fn max_scaled_relative_difference(
    exact: &[f64],
    approx: &[f64],
    state_nominal: &[f64],
    input_nominal: &[f64],
) -> f64 {
    let n = state_nominal.len();
    let scaled = |s: &[f64], e: usize| s[e] * input_nominal[e / n] / state_nominal[e % n];
    let overall = (0..exact.len()).fold(0.0_f64, |acc, e| acc.max(scaled(exact, e).abs()));
    let mut worst: f64 = 0.0;
    for column in 0..exact.len() / n {
        let entries = column * n..(column + 1) * n;
        let column_max = entries
            .clone()
            .fold(0.0_f64, |acc, e| acc.max(scaled(exact, e).abs()));
        let scale = column_max.max(1e-6 * overall).max(1e-300);
        for e in entries {
            worst = worst.max((scaled(exact, e) - scaled(approx, e)).abs() / scale);
        }
    }
    worst
}

/// The sensitivity matrices of an output: the end first, then every output time.
pub fn all_sensitivities(out: &IntervalOutput) -> Vec<Vec<f64>> {
    let mut all = vec![out
        .sensitivity_end()
        .expect("sensitivities requested")
        .to_vec()];
    for k in 0..out.n_outputs() {
        all.push(
            out.output_sensitivity(k)
                .expect("sensitivities requested")
                .to_vec(),
        );
    }
    all
}
