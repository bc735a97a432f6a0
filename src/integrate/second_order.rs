//! The exact second derivative of one interval's discrete step map on a given (frozen) step
//! sequence: the Hessian of `Φ = λᵀ x(t_end) + Σ_k μ_kᵀ x(t_k)` (adjoint seeds on the end
//! state and on the states at the output times) with respect to `y = (x_start, p)`.
//!
//! An explicit Runge–Kutta step is linear operations around the evaluations `k_i = f(t_i, Y_i,
//! p)`, so (second-order adjoint) `∇²Φ = Σ_stages W_iᵀ ∇²_y(ν_iᵀ f)(t_i, Y_i, p) W_i`, where
//! `ν_i` is the adjoint of `k_i` from the discrete backward pass and `W_i = [dY_i/dy; 0 I]` the
//! stage's sensitivities (the same internal numerical differentiation as `stepper`). A forward
//! pass stores every stage's state, sensitivity and Jacobians; a backward pass forms the
//! adjoints and the Hessian. The stage equations mirror `stepper::attempt_step` (same
//! coefficients, stage times and order of summation), so the map differentiated here is the one
//! whose first derivatives `Integrator` returns.
//!
//! Owns `SecondOrder` and its buffers (they grow to the longest sequence and are reused: no
//! allocation once warmed up). Does not choose steps: the caller passes the sequence an
//! `Integrator` recorded. Knows nothing of tapes or the NLP.

use super::error::IntegrateError;
use super::output::{IntervalRequest, StepSequence};
use super::problem::OdeRhs;
use super::settings::Method;
use super::tableau::{Tableau, DOPRI5, MAX_STAGES, RK4};

/// Buffers and results of the second-order pass for one problem size.
#[derive(Clone, Debug)]
pub struct SecondOrder {
    tableau: &'static Tableau,
    n: usize,
    np: usize,
    /// Per stored stage (step-major): state `Y` (n), sensitivity `Z = dY/dy` (n × m), Jacobians
    /// `∂f/∂x` (n × n) and `∂f/∂p` (n × np), stage time.
    ys: Vec<f64>,
    zs: Vec<f64>,
    jxs: Vec<f64>,
    jps: Vec<f64>,
    ts: Vec<f64>,
    x: Vec<f64>,
    sens: Vec<f64>,
    k: Vec<f64>,
    k_sens: Vec<f64>,
    x_bar: Vec<f64>,
    x_bar_start: Vec<f64>,
    k_bar: Vec<f64>,
    y_bar: Vec<f64>,
    p_bar: Vec<f64>,
    stage_hessian: Vec<f64>,
    product: Vec<f64>,
    hessian: Vec<f64>,
    output_step: Vec<usize>,
}

fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

impl SecondOrder {
    pub fn new(method: &Method, n_states: usize, n_params: usize) -> SecondOrder {
        let tableau = match method {
            Method::Dopri5(_) => &DOPRI5,
            Method::Rk4(_) => &RK4,
        };
        let (n, np) = (n_states, n_params);
        let m = n + np;
        SecondOrder {
            tableau,
            n,
            np,
            ys: Vec::new(),
            zs: Vec::new(),
            jxs: Vec::new(),
            jps: Vec::new(),
            ts: Vec::new(),
            x: vec![0.0; n],
            sens: vec![0.0; n * m],
            k: vec![0.0; MAX_STAGES * n],
            k_sens: vec![0.0; MAX_STAGES * n * m],
            x_bar: vec![0.0; n],
            x_bar_start: vec![0.0; n],
            k_bar: vec![0.0; MAX_STAGES * n],
            y_bar: vec![0.0; n],
            p_bar: vec![0.0; np],
            stage_hessian: vec![0.0; m * m],
            product: vec![0.0; m * m],
            hessian: vec![0.0; m * m],
            output_step: Vec::new(),
        }
    }

    /// The Hessian of `Φ` with respect to `(x_start, p)`, `(n + np)²`, column-major, symmetric.
    pub fn hessian(&self) -> &[f64] {
        &self.hessian
    }

    /// `∂Φ/∂x_start`.
    pub fn x_adjoint(&self) -> &[f64] {
        &self.x_bar
    }

    /// `∂Φ/∂p`.
    pub fn p_adjoint(&self) -> &[f64] {
        &self.p_bar
    }

    /// Runs the forward and backward passes of `request` on `steps` with the seeds
    /// `end_adjoint` (n) on `x(t_end)` and `output_adjoints` (n per output time of the
    /// request) on the output states.
    pub fn run(
        &mut self,
        rhs: &mut dyn OdeRhs,
        request: &IntervalRequest,
        steps: &StepSequence,
        end_adjoint: &[f64],
        output_adjoints: &[f64],
    ) -> Result<(), IntegrateError> {
        let times = &steps.times;
        if rhs.n_states() != self.n
            || rhs.n_params() != self.np
            || request.x_start.len() != self.n
            || request.params.len() != self.np
            || end_adjoint.len() != self.n
            || output_adjoints.len() != self.n * request.output_times.len()
            || times.first() != Some(&request.t_start)
            || times.last() != Some(&request.t_end)
        {
            return Err(IntegrateError::invalid(
                "second-order pass: sizes or step sequence do not match the request",
            ));
        }
        self.reserve(times.len() - 1);
        self.forward(rhs, request, times)?;
        self.backward(rhs, request, times, end_adjoint, output_adjoints)?;
        let m = self.n + self.np;
        if let Some(e) = self.hessian.iter().position(|v| !v.is_finite()) {
            return Err(IntegrateError::NonFiniteSensitivity {
                t: request.t_start,
                row: e % m,
                column: e / m,
            });
        }
        Ok(())
    }

    /// The stages evaluated per step (the last stage of an FSAL tableau is the next step's
    /// first).
    fn used_stages(&self) -> usize {
        let tab = self.tableau;
        if tab.fsal {
            tab.n_stages - 1
        } else {
            tab.n_stages
        }
    }

    /// Grows the stage stores to `n_steps` steps (they never shrink).
    fn reserve(&mut self, n_steps: usize) {
        let (n, np) = (self.n, self.np);
        let m = n + np;
        let stages = n_steps * self.used_stages();
        grow(&mut self.ys, stages * n);
        grow(&mut self.zs, stages * n * m);
        grow(&mut self.jxs, stages * n * n);
        grow(&mut self.jps, stages * n * np);
        grow(&mut self.ts, stages);
    }

    /// The forward pass: every stage's state, sensitivity and Jacobians stored, and the step
    /// after which each output time falls.
    fn forward(
        &mut self,
        rhs: &mut dyn OdeRhs,
        request: &IntervalRequest,
        times: &[f64],
    ) -> Result<(), IntegrateError> {
        let (n, np) = (self.n, self.np);
        let m = n + np;
        let tab = self.tableau;
        let used = self.used_stages();
        let n_steps = times.len() - 1;
        let n_out = request.output_times.len();
        self.output_step.clear();
        self.x.copy_from_slice(request.x_start);
        self.sens.fill(0.0);
        for i in 0..n {
            self.sens[i + i * n] = 1.0;
        }
        let mut cursor = 0;
        while cursor < n_out && request.output_times[cursor] <= request.t_start {
            self.output_step.push(0);
            cursor += 1;
        }
        for step in 0..n_steps {
            let (t, t_next) = (times[step], times[step + 1]);
            let h = t_next - t;
            for i in 0..used {
                self.forward_stage(rhs, request.params, step * used + i, i, (t, t_next))?;
            }
            for i in 0..used {
                let b = tab.b[i];
                if b != 0.0 {
                    axpy(h * b, &self.k[i * n..(i + 1) * n], &mut self.x);
                    axpy(
                        h * b,
                        &self.k_sens[i * n * m..(i + 1) * n * m],
                        &mut self.sens,
                    );
                }
            }
            while cursor < n_out && request.output_times[cursor] <= t_next {
                self.output_step.push(step + 1);
                cursor += 1;
            }
        }
        while self.output_step.len() < n_out {
            self.output_step.push(n_steps);
        }
        Ok(())
    }

    /// Stage `i` of the step over `(t, t_next)`, stored as stage `s`: its state and
    /// sensitivity, the right-hand side and Jacobians there, and `K_i = jx Z + [0 | jp]`.
    fn forward_stage(
        &mut self,
        rhs: &mut dyn OdeRhs,
        p: &[f64],
        s: usize,
        i: usize,
        (t, t_next): (f64, f64),
    ) -> Result<(), IntegrateError> {
        let (n, np) = (self.n, self.np);
        let m = n + np;
        let tab = self.tableau;
        let h = t_next - t;
        let y = &mut self.ys[s * n..(s + 1) * n];
        let z = &mut self.zs[s * n * m..(s + 1) * n * m];
        y.copy_from_slice(&self.x);
        z.copy_from_slice(&self.sens);
        for j in 0..i {
            let a = tab.a[i][j];
            if a != 0.0 {
                axpy(h * a, &self.k[j * n..(j + 1) * n], y);
                axpy(h * a, &self.k_sens[j * n * m..(j + 1) * n * m], z);
            }
        }
        let t_stage = if tab.c[i] == 1.0 {
            t_next
        } else {
            t + tab.c[i] * h
        };
        self.ts[s] = t_stage;
        let jx = &mut self.jxs[s * n * n..(s + 1) * n * n];
        let jp = &mut self.jps[s * n * np..(s + 1) * n * np];
        rhs.rhs_jacobian(t_stage, y, p, &mut self.k[i * n..(i + 1) * n], jx, jp)
            .map_err(|error| IntegrateError::Rhs { t: t_stage, error })?;
        // K_i = jx Z + [0 | jp]
        let k_sens = &mut self.k_sens[i * n * m..(i + 1) * n * m];
        k_sens.fill(0.0);
        for column in 0..m {
            let target = &mut k_sens[column * n..(column + 1) * n];
            for l in 0..n {
                let z_l = z[l + column * n];
                if z_l != 0.0 {
                    axpy(z_l, &jx[l * n..(l + 1) * n], target);
                }
            }
            if column >= n {
                let q = column - n;
                axpy(1.0, &jp[q * n..(q + 1) * n], target);
            }
        }
        Ok(())
    }

    /// The backward pass: the stage adjoints from the end state's and the outputs' seeds,
    /// the adjoints of the start and the parameters, and the Hessian.
    fn backward(
        &mut self,
        rhs: &mut dyn OdeRhs,
        request: &IntervalRequest,
        times: &[f64],
        end_adjoint: &[f64],
        output_adjoints: &[f64],
    ) -> Result<(), IntegrateError> {
        let n = self.n;
        let tab = self.tableau;
        let used = self.used_stages();
        let n_steps = times.len() - 1;
        self.hessian.fill(0.0);
        self.p_bar.fill(0.0);
        self.x_bar.copy_from_slice(end_adjoint);
        self.add_output_seeds(n_steps, output_adjoints);
        for step in (0..n_steps).rev() {
            let h = times[step + 1] - times[step];
            for i in 0..used {
                let kb = &mut self.k_bar[i * n..(i + 1) * n];
                kb.fill(0.0);
                axpy(h * tab.b[i], &self.x_bar, kb);
            }
            self.x_bar_start.copy_from_slice(&self.x_bar);
            for i in (0..used).rev() {
                self.backward_stage(rhs, request.params, step * used + i, i, h)?;
            }
            self.x_bar.copy_from_slice(&self.x_bar_start);
            self.add_output_seeds(step, output_adjoints);
        }
        Ok(())
    }

    /// Stage `i` (stored as stage `s`) of a step of length `h` in the backward pass: its
    /// adjoint `nu` passed to the state, the parameters and the earlier stages, and its
    /// term `Z' (nu' f)'' Z` of the Hessian.
    fn backward_stage(
        &mut self,
        rhs: &mut dyn OdeRhs,
        p: &[f64],
        s: usize,
        i: usize,
        h: f64,
    ) -> Result<(), IntegrateError> {
        let (n, np) = (self.n, self.np);
        let m = n + np;
        let tab = self.tableau;
        let nu = &self.k_bar[i * n..(i + 1) * n];
        if nu.iter().all(|&v| v == 0.0) {
            return Ok(());
        }
        let jx = &self.jxs[s * n * n..(s + 1) * n * n];
        let jp = &self.jps[s * n * np..(s + 1) * n * np];
        for l in 0..n {
            self.y_bar[l] = jx[l * n..(l + 1) * n]
                .iter()
                .zip(nu)
                .map(|(a, b)| a * b)
                .sum();
        }
        for q in 0..np {
            self.p_bar[q] += jp[q * n..(q + 1) * n]
                .iter()
                .zip(nu)
                .map(|(a, b)| a * b)
                .sum::<f64>();
        }
        let y = &self.ys[s * n..(s + 1) * n];
        rhs.rhs_hessian(self.ts[s], y, p, nu, &mut self.stage_hessian)
            .map_err(|error| IntegrateError::Rhs {
                t: self.ts[s],
                error,
            })?;
        let z = &self.zs[s * n * m..(s + 1) * n * m];
        congruence(
            &self.stage_hessian,
            z,
            n,
            m,
            &mut self.product,
            &mut self.hessian,
        );
        axpy(1.0, &self.y_bar, &mut self.x_bar_start);
        for j in 0..i {
            let a = tab.a[i][j];
            if a != 0.0 {
                axpy(h * a, &self.y_bar, &mut self.k_bar[j * n..(j + 1) * n]);
            }
        }
        Ok(())
    }

    fn add_output_seeds(&mut self, step: usize, output_adjoints: &[f64]) {
        let n = self.n;
        for (k, &s) in self.output_step.iter().enumerate() {
            if s == step {
                axpy(1.0, &output_adjoints[k * n..(k + 1) * n], &mut self.x_bar);
            }
        }
    }
}

fn grow(v: &mut Vec<f64>, len: usize) {
    if v.len() < len {
        v.resize(len, 0.0);
    }
}

/// `hessian += Wᵀ G W` with `W = [Z; 0 I]` (`Z` n × m, `G` m × m, all column-major), through
/// `product = G W`.
fn congruence(g: &[f64], z: &[f64], n: usize, m: usize, product: &mut [f64], hessian: &mut [f64]) {
    for c in 0..m {
        let column = &mut product[c * m..(c + 1) * m];
        if c >= n {
            column.copy_from_slice(&g[c * m..(c + 1) * m]);
        } else {
            column.fill(0.0);
        }
        for b in 0..n {
            let zb = z[b + c * n];
            if zb != 0.0 {
                axpy(zb, &g[b * m..(b + 1) * m], column);
            }
        }
    }
    for c2 in 0..m {
        let t = &product[c2 * m..(c2 + 1) * m];
        for c1 in 0..m {
            let mut sum: f64 = z[c1 * n..(c1 + 1) * n]
                .iter()
                .zip(&t[..n])
                .map(|(a, b)| a * b)
                .sum();
            if c1 >= n {
                sum += t[c1];
            }
            hessian[c1 + c2 * m] += sum;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::{Dopri5Settings, RhsError};
    use crate::integrate::{Integrator, Rk4Settings, SensitivityMode};

    /// x' = p0 x y, y' = -x² + p1 sin(y): nonlinear in states and parameters.
    struct Toy;

    impl OdeRhs for Toy {
        fn n_states(&self) -> usize {
            2
        }
        fn n_params(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, x: &[f64], p: &[f64], d: &mut [f64]) -> Result<(), RhsError> {
            d[0] = p[0] * x[0] * x[1];
            d[1] = -x[0] * x[0] + p[1] * x[1].sin();
            Ok(())
        }
        fn rhs_jacobian(
            &mut self,
            t: f64,
            x: &[f64],
            p: &[f64],
            d: &mut [f64],
            jx: &mut [f64],
            jp: &mut [f64],
        ) -> Result<(), RhsError> {
            self.rhs(t, x, p, d)?;
            jx.copy_from_slice(&[p[0] * x[1], -2.0 * x[0], p[0] * x[0], p[1] * x[1].cos()]);
            jp.copy_from_slice(&[x[0] * x[1], 0.0, 0.0, x[1].sin()]);
            Ok(())
        }
        fn rhs_hessian(
            &mut self,
            _t: f64,
            x: &[f64],
            p: &[f64],
            w: &[f64],
            h: &mut [f64],
        ) -> Result<(), RhsError> {
            // y = (x0, x1, p0, p1)
            h.fill(0.0);
            let mut set = |a: usize, b: usize, v: f64| {
                h[a + b * 4] += v;
                if a != b {
                    h[b + a * 4] += v;
                }
            };
            set(0, 1, w[0] * p[0]);
            set(0, 2, w[0] * x[1]);
            set(1, 2, w[0] * x[0]);
            set(0, 0, -2.0 * w[1]);
            set(1, 1, -w[1] * p[1] * x[1].sin());
            set(1, 3, w[1] * x[1].cos());
            Ok(())
        }
    }

    /// The gradient of Φ by the first-order sensitivities, for finite differences of it.
    fn gradient(method: &Method, steps: &StepSequence, y: &[f64], lambda: &[f64]) -> Vec<f64> {
        let mut integrator = Integrator::new(method.clone(), 2, 2, &[1.0, 1.0]).unwrap();
        let mut out = integrator.new_output();
        let request = IntervalRequest {
            t_start: 0.0,
            t_end: 0.8,
            x_start: &y[..2],
            params: &y[2..],
            forced_step_ends: &[],
            output_times: &[],
            sensitivities: SensitivityMode::WithSensitivities,
        };
        integrator
            .integrate_frozen(&mut Toy, &request, steps, &mut out)
            .unwrap();
        let s = out.sensitivity_end().unwrap();
        (0..4)
            .map(|c| lambda[0] * s[c * 2] + lambda[1] * s[1 + c * 2])
            .collect()
    }

    fn check(method: Method) {
        let y = [0.7, -0.4, 1.3, 0.9];
        let lambda = [0.6, -1.1];
        let mut integrator = Integrator::new(method.clone(), 2, 2, &[1.0, 1.0]).unwrap();
        let mut out = integrator.new_output();
        let request = IntervalRequest {
            t_start: 0.0,
            t_end: 0.8,
            x_start: &y[..2],
            params: &y[2..],
            forced_step_ends: &[],
            output_times: &[],
            sensitivities: SensitivityMode::StatesOnly,
        };
        integrator.integrate(&mut Toy, &request, &mut out).unwrap();
        let steps = out.steps.clone();
        assert!(steps.n_steps() >= 2);
        let mut so = SecondOrder::new(&method, 2, 2);
        so.run(&mut Toy, &request, &steps, &lambda, &[]).unwrap();
        let g0 = gradient(&method, &steps, &y, &lambda);
        for (a, b) in so.x_adjoint().iter().chain(so.p_adjoint()).zip(&g0) {
            assert!((a - b).abs() < 1e-13, "adjoint {a} vs {b}");
        }
        let eps = 1e-6;
        for c in 0..4 {
            let (mut yp, mut ym) = (y, y);
            yp[c] += eps;
            ym[c] -= eps;
            let (gp, gm) = (
                gradient(&method, &steps, &yp, &lambda),
                gradient(&method, &steps, &ym, &lambda),
            );
            for r in 0..4 {
                let fd = (gp[r] - gm[r]) / (2.0 * eps);
                let exact = so.hessian()[r + c * 4];
                assert!((fd - exact).abs() < 1e-7, "H[{r},{c}] = {exact}, fd {fd}");
            }
        }
    }

    #[test]
    fn rk4_hessian_matches_finite_differences_of_the_sensitivities() {
        check(Method::Rk4(Rk4Settings { max_step: 0.1 }));
    }

    #[test]
    fn dopri5_hessian_matches_finite_differences_of_the_sensitivities() {
        check(Method::Dopri5(Dopri5Settings::with_tolerances(1e-6, 1e-6)));
    }
}
