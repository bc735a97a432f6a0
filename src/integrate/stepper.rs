//! One explicit Runge–Kutta step of the nominal state and, once the step is accepted, of its
//! sensitivities, on buffers owned by `Workspace` (sized once per problem, no allocation here).
//!
//! The sensitivities are the exact derivatives of the step map (internal numerical
//! differentiation): with stage states `y_i = x + h Σ_j a_ij k_j` and `k_i = f(t_i, y_i, p)`,
//! the stage sensitivities are `K_i = J_x(i) (S + h Σ_j a_ij K_j) + [0 | J_p(i)]` and
//! `S_new = S + h Σ_i b_i K_i`, with the Jacobians taken at the nominal stages. The step size is
//! a constant of the map, so chaining steps gives the derivative of the whole discrete trajectory
//! for its step sequence. This file does not choose steps; the driver does.

use super::error::IntegrateError;
use super::output::IntegratorStats;
use super::problem::OdeRhs;
use super::tableau::{Tableau, MAX_STAGES};

/// Every buffer one integration needs, for one problem size.
#[derive(Clone, Debug)]
pub(crate) struct Workspace {
    pub n_states: usize,
    pub n_params: usize,
    /// Current state.
    pub x: Vec<f64>,
    /// Current sensitivity matrix `[S_x | S_p]`, `n × (n + np)` column-major.
    pub sens: Vec<f64>,
    /// State at the end of the attempted step.
    pub x_new: Vec<f64>,
    /// Absolute tolerance of each state (tolerance times nominal).
    pub atol: Vec<f64>,
    pub(super) stage_state: Vec<f64>,
    /// Stage derivatives `k_i`, `MAX_STAGES × n`.
    pub(super) k: Vec<f64>,
    /// Stage Jacobians ∂f/∂x, `MAX_STAGES × n × n`.
    jx: Vec<f64>,
    /// Stage Jacobians ∂f/∂p, `MAX_STAGES × n × np`.
    jp: Vec<f64>,
    /// Stage sensitivities `K_i`, `MAX_STAGES × n × (n + np)`.
    stage_sens: Vec<f64>,
    /// Sensitivity of the stage state being formed, `n × (n + np)`.
    z: Vec<f64>,
    pub stats: IntegratorStats,
}

impl Workspace {
    pub fn new(n_states: usize, n_params: usize) -> Workspace {
        let n = n_states;
        let m = n_states + n_params;
        Workspace {
            n_states,
            n_params,
            x: vec![0.0; n],
            sens: vec![0.0; n * m],
            x_new: vec![0.0; n],
            atol: vec![0.0; n],
            stage_state: vec![0.0; n],
            k: vec![0.0; MAX_STAGES * n],
            jx: vec![0.0; MAX_STAGES * n * n],
            jp: vec![0.0; MAX_STAGES * n * n_params],
            stage_sens: vec![0.0; MAX_STAGES * n * m],
            z: vec![0.0; n * m],
            stats: IntegratorStats::default(),
        }
    }

    fn n_sens_columns(&self) -> usize {
        self.n_states + self.n_params
    }

    /// Sets the state and the sensitivities `[I | 0]` at the start of an interval.
    pub fn start(&mut self, x_start: &[f64]) {
        self.x.copy_from_slice(x_start);
        self.sens.fill(0.0);
        let n = self.n_states;
        for i in 0..n {
            self.sens[i + i * n] = 1.0;
        }
        self.stats = IntegratorStats::default();
    }

    /// Evaluates the first stage at the current state: at the start of an interval, and after
    /// every accepted step of a method without FSAL.
    pub fn eval_first_stage(
        &mut self,
        rhs: &mut dyn OdeRhs,
        t: f64,
        p: &[f64],
        with_jacobian: bool,
    ) -> Result<(), IntegrateError> {
        let n = self.n_states;
        let np = self.n_params;
        evaluate(
            rhs,
            t,
            &self.x,
            p,
            with_jacobian,
            &mut self.k[..n],
            &mut self.jx[..n * n],
            &mut self.jp[..n * np],
            &mut self.stats,
        )
    }

    /// Evaluates `f` at an arbitrary state into the second stage's buffer (scratch for the
    /// initial-step estimate; overwritten by the first attempted step).
    pub fn eval_scratch(
        &mut self,
        rhs: &mut dyn OdeRhs,
        t: f64,
        y: &[f64],
        p: &[f64],
    ) -> Result<(), IntegrateError> {
        let n = self.n_states;
        evaluate(
            rhs,
            t,
            y,
            p,
            false,
            &mut self.k[n..2 * n],
            &mut [],
            &mut [],
            &mut self.stats,
        )
    }

    /// Computes stages 2..s of a step from `(t, x)` to `t_next` and the new state `x_new`; the
    /// first stage must already be evaluated at `(t, x)`. With FSAL the last stage is evaluated
    /// at `x_new`; its Jacobian serves only the next step.
    pub fn attempt_step(
        &mut self,
        rhs: &mut dyn OdeRhs,
        tableau: &Tableau,
        (t, t_next): (f64, f64),
        p: &[f64],
        jacobians: StageJacobians,
    ) -> Result<(), IntegrateError> {
        let n = self.n_states;
        let np = self.n_params;
        let s = tableau.n_stages;
        let h = t_next - t;
        for i in 1..s {
            self.stage_state.copy_from_slice(&self.x);
            for j in 0..i {
                let a = tableau.a[i][j];
                if a != 0.0 {
                    axpy(h * a, &self.k[j * n..(j + 1) * n], &mut self.stage_state);
                }
            }
            // Stages at the step's end use its exact end time, so a forced step end (a table
            // knot) is evaluated exactly there.
            let t_stage = if tableau.c[i] == 1.0 {
                t_next
            } else {
                t + tableau.c[i] * h
            };
            let last = i == s - 1;
            let stage_jacobian = match jacobians {
                StageJacobians::None => false,
                StageJacobians::AllStages => true,
                StageJacobians::NotAtNewState => !(last && tableau.fsal),
            };
            evaluate(
                rhs,
                t_stage,
                &self.stage_state,
                p,
                stage_jacobian,
                &mut self.k[i * n..(i + 1) * n],
                &mut self.jx[i * n * n..(i + 1) * n * n],
                &mut self.jp[i * n * np..(i + 1) * n * np],
                &mut self.stats,
            )?;
        }
        if tableau.fsal {
            // The last row of the tableau is b, so the last stage state is the new state.
            self.x_new.copy_from_slice(&self.stage_state);
        } else {
            self.x_new.copy_from_slice(&self.x);
            for i in 0..s {
                let b = tableau.b[i];
                if b != 0.0 {
                    axpy(h * b, &self.k[i * n..(i + 1) * n], &mut self.x_new);
                }
            }
        }
        Ok(())
    }

    /// The root-mean-square scaled local error of the attempted step and the state with the
    /// largest scaled error.
    pub fn error_norm(
        &self,
        error_weights: &[f64; MAX_STAGES],
        n_stages: usize,
        h: f64,
        rtol: f64,
    ) -> (f64, usize) {
        let n = self.n_states;
        if n == 0 {
            return (0.0, 0);
        }
        let mut sum = 0.0;
        let mut worst = (0.0, 0);
        for i in 0..n {
            let mut e = 0.0;
            for (j, w) in error_weights.iter().enumerate().take(n_stages) {
                if *w != 0.0 {
                    e += w * self.k[j * n + i];
                }
            }
            let scale = self.atol[i] + rtol * self.x[i].abs().max(self.x_new[i].abs());
            let ratio = (h * e / scale).abs();
            sum += ratio * ratio;
            // A NaN ratio must win, so that it is the one reported.
            if ratio.is_nan() || ratio > worst.0 {
                worst = (ratio, i);
            }
        }
        ((sum / n as f64).sqrt(), worst.1)
    }

    /// The first non-finite entry of the attempted new state.
    pub fn non_finite_new_state(&self) -> Option<usize> {
        self.x_new.iter().position(|v| !v.is_finite())
    }

    /// Accepts the attempted step of size `h`: propagates the sensitivities through its stages
    /// (when `with_sensitivities`), then makes `x_new` the current state. Returns the first
    /// non-finite sensitivity entry as (row, column), if any.
    pub fn accept_step(
        &mut self,
        tableau: &Tableau,
        h: f64,
        with_sensitivities: bool,
    ) -> Option<(usize, usize)> {
        let n = self.n_states;
        let np = self.n_params;
        let m = self.n_sens_columns();
        let s = tableau.n_stages;
        let mut bad = None;
        if with_sensitivities {
            // With FSAL the last stage has weight 0 and feeds no other stage.
            let used_stages = if tableau.fsal { s - 1 } else { s };
            for i in 0..used_stages {
                self.z.copy_from_slice(&self.sens);
                for j in 0..i {
                    let a = tableau.a[i][j];
                    if a != 0.0 {
                        axpy(
                            h * a,
                            &self.stage_sens[j * n * m..(j + 1) * n * m],
                            &mut self.z,
                        );
                    }
                }
                let jx = &self.jx[i * n * n..(i + 1) * n * n];
                let jp = &self.jp[i * n * np..(i + 1) * n * np];
                let k_sens = &mut self.stage_sens[i * n * m..(i + 1) * n * m];
                k_sens.fill(0.0);
                for column in 0..m {
                    let target = &mut k_sens[column * n..(column + 1) * n];
                    for l in 0..n {
                        let z_l = self.z[l + column * n];
                        if z_l != 0.0 {
                            axpy(z_l, &jx[l * n..(l + 1) * n], target);
                        }
                    }
                    if column >= n {
                        let q = column - n;
                        axpy(1.0, &jp[q * n..(q + 1) * n], target);
                    }
                }
            }
            for i in 0..used_stages {
                let b = tableau.b[i];
                if b != 0.0 {
                    axpy(
                        h * b,
                        &self.stage_sens[i * n * m..(i + 1) * n * m],
                        &mut self.sens,
                    );
                }
            }
            bad = self
                .sens
                .iter()
                .position(|v| !v.is_finite())
                .map(|e| (e % n, e / n));
        }
        std::mem::swap(&mut self.x, &mut self.x_new);
        if tableau.fsal {
            let last = s - 1;
            self.k.copy_within(last * n..(last + 1) * n, 0);
            if with_sensitivities {
                self.jx.copy_within(last * n * n..(last + 1) * n * n, 0);
                self.jp.copy_within(last * n * np..(last + 1) * n * np, 0);
            }
        }
        bad
    }
}

/// Which stages of an attempted step evaluate Jacobians.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum StageJacobians {
    /// States only.
    None,
    /// Every stage, including (FSAL) the one at the new state, for the next step.
    AllStages,
    /// Every stage but the one at the new state: the interval's last step.
    NotAtNewState,
}

/// y += alpha * x
fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// One right-hand-side evaluation with every output checked for NaN and infinities.
#[allow(clippy::too_many_arguments)]
fn evaluate(
    rhs: &mut dyn OdeRhs,
    t: f64,
    y: &[f64],
    p: &[f64],
    with_jacobian: bool,
    k: &mut [f64],
    jx: &mut [f64],
    jp: &mut [f64],
    stats: &mut IntegratorStats,
) -> Result<(), IntegrateError> {
    let n = k.len();
    if with_jacobian {
        stats.jacobian_evaluations += 1;
        rhs.rhs_jacobian(t, y, p, k, jx, jp)
            .map_err(|error| IntegrateError::Rhs { t, error })?;
    } else {
        stats.rhs_evaluations += 1;
        rhs.rhs(t, y, p, k)
            .map_err(|error| IntegrateError::Rhs { t, error })?;
    }
    if let Some(state_index) = k.iter().position(|v| !v.is_finite()) {
        return Err(IntegrateError::NonFiniteDerivative { t, state_index });
    }
    if with_jacobian {
        if let Some(e) = jx.iter().position(|v| !v.is_finite()) {
            return Err(IntegrateError::NonFiniteJacobian {
                t,
                row: e % n,
                column: e / n,
            });
        }
        if let Some(e) = jp.iter().position(|v| !v.is_finite()) {
            return Err(IntegrateError::NonFiniteJacobian {
                t,
                row: e % n,
                column: n + e / n,
            });
        }
    }
    Ok(())
}
