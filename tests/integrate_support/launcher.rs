//! A 7-state launcher-like right-hand side with a hand-written Jacobian, on normalised time:
//! states r (3, m), v (3, m/s), mass (kg); parameters (t0, T, u0 (3), u1 (3)): the phase start
//! and duration, and the thrust direction's values at τ = 0 and τ = 1 (linear in between,
//! normalised). Inverse-square gravity, constant thrust and mass flow, drag in an exponential
//! atmosphere. Shared by the integrator tests and `benches/integrate.rs`.
#![allow(dead_code)]

use ocp::integrate::{OdeRhs, RhsError};

pub const MU: f64 = 3.986004418e14;
pub const EARTH_RADIUS: f64 = 6_378_137.0;
const THRUST: f64 = 6.0e6;
const ISP_G0: f64 = 400.0 * 9.80665;
const RHO0: f64 = 1.225;
const SCALE_HEIGHT: f64 = 7200.0;
/// ½ · Cd · A, m².
const DRAG_FACTOR: f64 = 3.0;

pub struct Launcher;

impl Launcher {
    pub fn initial_state() -> [f64; 7] {
        [
            EARTH_RADIUS + 12_000.0,
            0.0,
            0.0,
            350.0,
            700.0,
            20.0,
            400_000.0,
        ]
    }

    pub fn params() -> [f64; 8] {
        [100.0, 200.0, 1.0, 1.0, 0.0, 0.3, 1.0, 0.1]
    }

    pub fn state_nominal() -> [f64; 7] {
        [1e6, 1e6, 1e6, 1e3, 1e3, 1e3, 1e5]
    }

    /// The unscaled dynamics g(x, d) and, when `jacobian` is given, ∂g/∂x (7×7) and ∂g/∂d (7×3).
    fn dynamics(
        x: &[f64],
        d: [f64; 3],
        g: &mut [f64],
        jacobian: Option<(&mut [f64], &mut [f64; 21])>,
    ) {
        let r = [x[0], x[1], x[2]];
        let v = [x[3], x[4], x[5]];
        let m = x[6];
        let r_norm = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        let v_norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let d_norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let rho = RHO0 * (-(r_norm - EARTH_RADIUS) / SCALE_HEIGHT).exp();
        let r3 = r_norm * r_norm * r_norm;
        for i in 0..3 {
            g[i] = v[i];
            g[3 + i] = -MU * r[i] / r3 + THRUST / m * d[i] / d_norm
                - DRAG_FACTOR * rho * v_norm * v[i] / m;
        }
        g[6] = -THRUST / ISP_G0;
        let Some((jx, jd)) = jacobian else { return };
        let n = 7;
        jx.fill(0.0);
        jd.fill(0.0);
        let r5 = r3 * r_norm * r_norm;
        for i in 0..3 {
            jx[i + (3 + i) * n] = 1.0;
            for j in 0..3 {
                let delta = if i == j { 1.0 } else { 0.0 };
                let gravity = -MU * (delta / r3 - 3.0 * r[i] * r[j] / r5);
                // ρ' = −ρ/H · r̂
                let drag_r = DRAG_FACTOR * v_norm * v[i] / m * rho / SCALE_HEIGHT * r[j] / r_norm;
                jx[(3 + i) + j * n] = gravity + drag_r;
                let drag_v = -DRAG_FACTOR * rho / m * (v_norm * delta + v[i] * v[j] / v_norm);
                jx[(3 + i) + (3 + j) * n] = drag_v;
                jd[(3 + i) + j * n] =
                    THRUST / m * (delta - d[i] * d[j] / (d_norm * d_norm)) / d_norm;
            }
            jx[(3 + i) + 6 * n] =
                -THRUST / (m * m) * d[i] / d_norm + DRAG_FACTOR * rho * v_norm * v[i] / (m * m);
        }
    }

    fn direction(tau: f64, p: &[f64]) -> [f64; 3] {
        [
            (1.0 - tau) * p[2] + tau * p[5],
            (1.0 - tau) * p[3] + tau * p[6],
            (1.0 - tau) * p[4] + tau * p[7],
        ]
    }
}

impl OdeRhs for Launcher {
    fn n_states(&self) -> usize {
        7
    }
    fn n_params(&self) -> usize {
        8
    }
    fn rhs(&mut self, tau: f64, x: &[f64], p: &[f64], xdot: &mut [f64]) -> Result<(), RhsError> {
        Self::dynamics(x, Self::direction(tau, p), xdot, None);
        for value in xdot.iter_mut() {
            *value *= p[1];
        }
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
        let n = 7;
        let mut jd = [0.0; 21];
        Self::dynamics(x, Self::direction(tau, p), xdot, Some((&mut *jx, &mut jd)));
        let duration = p[1];
        jp.fill(0.0);
        for i in 0..n {
            // No explicit time dependence: ∂f/∂t0 = 0, ∂f/∂T = g.
            jp[i + n] = xdot[i];
            for j in 0..3 {
                jp[i + (2 + j) * n] = duration * (1.0 - tau) * jd[i + j * n];
                jp[i + (5 + j) * n] = duration * tau * jd[i + j * n];
            }
        }
        for value in xdot.iter_mut() {
            *value *= duration;
        }
        for value in jx.iter_mut() {
            *value *= duration;
        }
        Ok(())
    }
}
