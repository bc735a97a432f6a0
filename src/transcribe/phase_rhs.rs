//! `PhaseRhs`: a phase's dynamics on normalised time τ ∈ [0, 1] as an `integrate::OdeRhs`.
//!
//! `dx/dτ = T · f(t0 + τ·T, x, u(τ), params)` where the ODE parameters are
//! `p = [q_0 .. q_{nq-1}, t0, T, params...]`: `q` are the control values the current
//! sub-interval uses (knot values), and `u(τ)` is the sub-interval's control law (fixed, constant
//! or linear between two knots), set with `set_controls` before each integration. States beyond
//! the model's are quadrature states (integrands of `P.integral(e)` terms; the tape's extra
//! outputs). The tape's inputs are the phase point layout `[t, states, controls, params]`.
//!
//! Owns the tape, its workspace and scratch buffers, sized once: no call allocates except to
//! build an error. Knows nothing of shooting nodes or NLP rows.

use crate::integrate::{OdeRhs, RhsError};
use crate::tape::{EvalError, Function, TapeWorkspace};

/// How one control behaves on the current sub-interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlLaw {
    /// A fixed segment's value.
    Fixed(f64),
    /// Piecewise constant: the value is parameter `q[slot]`.
    Constant(usize),
    /// Linear from `q[a]` at `tau_a` to `q[b]` at `tau_b`.
    Linear {
        a: usize,
        b: usize,
        tau_a: f64,
        tau_b: f64,
    },
}

impl ControlLaw {
    /// The control value and its weights on the `q` slots (at most two).
    pub fn eval(&self, tau: f64, q: &[f64]) -> (f64, [(usize, f64); 2], usize) {
        match *self {
            ControlLaw::Fixed(v) => (v, [(0, 0.0); 2], 0),
            ControlLaw::Constant(s) => (q[s], [(s, 1.0), (0, 0.0)], 1),
            ControlLaw::Linear { a, b, tau_a, tau_b } => {
                let w = (tau - tau_a) / (tau_b - tau_a);
                (q[a] * (1.0 - w) + q[b] * w, [(a, 1.0 - w), (b, w)], 2)
            }
        }
    }
}

#[derive(Debug)]
pub struct PhaseRhs {
    tape: Function,
    workspace: TapeWorkspace,
    n_model_states: usize,
    n_quadratures: usize,
    n_controls: usize,
    n_params: usize,
    n_q: usize,
    laws: Vec<ControlLaw>,
    inputs: Vec<f64>,
    outputs: Vec<f64>,
    jacobian: Vec<f64>,
    /// Second order: the gradient and Hessian of `wᵀ f` over the tape's inputs.
    gradient: Vec<f64>,
    tape_hessian: Vec<f64>,
    /// `Zᵀ gradient` over `y = (x, p)`.
    y_gradient: Vec<f64>,
}

fn rhs_error(e: EvalError) -> RhsError {
    let error = RhsError::new(e.message);
    match e.span {
        Some(s) => error.with_span(s),
        None => error,
    }
}

impl PhaseRhs {
    /// `tape` has inputs `[t, x (n_model_states), u (n_controls), params (n_params)]` and outputs
    /// `[der x..., integrands...]`; `n_q` is the number of control-value slots in `p`.
    pub fn new(
        tape: Function,
        n_model_states: usize,
        n_controls: usize,
        n_params: usize,
        n_q: usize,
    ) -> Result<PhaseRhs, String> {
        let n_inputs = 1 + n_model_states + n_controls + n_params;
        if tape.n_inputs() != n_inputs || tape.n_outputs() < n_model_states {
            return Err(format!(
                "phase tape has {} inputs and {} outputs, expected {n_inputs} inputs and at least {n_model_states} outputs",
                tape.n_inputs(),
                tape.n_outputs()
            ));
        }
        let n_out = tape.n_outputs();
        Ok(PhaseRhs {
            workspace: TapeWorkspace::new(&tape),
            n_model_states,
            n_quadratures: n_out - n_model_states,
            n_controls,
            n_params,
            n_q,
            laws: vec![ControlLaw::Fixed(0.0); n_controls],
            inputs: vec![0.0; n_inputs],
            outputs: vec![0.0; n_out],
            jacobian: vec![0.0; n_out * n_inputs],
            gradient: vec![0.0; n_inputs],
            tape_hessian: vec![0.0; n_inputs * n_inputs],
            y_gradient: vec![0.0; n_out + n_q + 2 + n_params],
            tape,
        })
    }

    pub fn n_q(&self) -> usize {
        self.n_q
    }

    /// Index of `t0` in the ODE parameters; `T` follows, then the mission parameters.
    pub fn t0_index(&self) -> usize {
        self.n_q
    }

    pub fn tape(&self) -> &Function {
        &self.tape
    }

    pub fn set_controls(&mut self, laws: &[ControlLaw]) {
        self.laws.copy_from_slice(laws);
    }

    fn fill_inputs(&mut self, tau: f64, x: &[f64], p: &[f64]) -> f64 {
        let (t0, duration) = (p[self.n_q], p[self.n_q + 1]);
        self.inputs[0] = t0 + tau * duration;
        self.inputs[1..1 + self.n_model_states].copy_from_slice(&x[..self.n_model_states]);
        let q = &p[..self.n_q];
        for (c, law) in self.laws.iter().enumerate() {
            self.inputs[1 + self.n_model_states + c] = law.eval(tau, q).0;
        }
        let first_param = 1 + self.n_model_states + self.n_controls;
        self.inputs[first_param..].copy_from_slice(&p[self.n_q + 2..]);
        duration
    }

    /// The columns of `y = (x, p)` (n states, then the ODE parameters) that tape input `z`
    /// depends on, with their weights (at most two): `t = t0 + τ T`, states, control laws,
    /// parameters.
    fn input_terms(&self, z: usize, tau: f64, p: &[f64]) -> ([(usize, f64); 2], usize) {
        let n = self.n_model_states + self.n_quadratures;
        let nx = self.n_model_states;
        let first_param = 1 + nx + self.n_controls;
        if z == 0 {
            ([(n + self.n_q, 1.0), (n + self.n_q + 1, tau)], 2)
        } else if z < 1 + nx {
            ([(z - 1, 1.0), (0, 0.0)], 1)
        } else if z < first_param {
            let (_, weights, count) = self.laws[z - 1 - nx].eval(tau, &p[..self.n_q]);
            let mut out = [(0, 0.0); 2];
            for (o, &(slot, w)) in out.iter_mut().zip(&weights[..count]) {
                *o = (n + slot, w);
            }
            (out, count)
        } else {
            ([(n + self.n_q + 2 + (z - first_param), 1.0), (0, 0.0)], 1)
        }
    }
}

impl OdeRhs for PhaseRhs {
    fn n_states(&self) -> usize {
        self.n_model_states + self.n_quadratures
    }

    fn n_params(&self) -> usize {
        self.n_q + 2 + self.n_params
    }

    fn rhs(&mut self, tau: f64, x: &[f64], p: &[f64], xdot: &mut [f64]) -> Result<(), RhsError> {
        let duration = self.fill_inputs(tau, x, p);
        self.tape
            .eval(&mut self.workspace, &self.inputs, &mut self.outputs)
            .map_err(rhs_error)?;
        for (d, f) in xdot.iter_mut().zip(&self.outputs) {
            *d = duration * f;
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
        let duration = self.fill_inputs(tau, x, p);
        self.tape
            .jacobian(
                &mut self.workspace,
                &self.inputs,
                &mut self.outputs,
                &mut self.jacobian,
            )
            .map_err(rhs_error)?;
        let n = self.n_model_states + self.n_quadratures;
        let n_in = self.inputs.len();
        let nx = self.n_model_states;
        let first_control = 1 + nx;
        let first_param = first_control + self.n_controls;
        jx.fill(0.0);
        jp.fill(0.0);
        for i in 0..n {
            let row = &self.jacobian[i * n_in..(i + 1) * n_in];
            xdot[i] = duration * self.outputs[i];
            for j in 0..nx {
                jx[i + j * n] = duration * row[1 + j];
            }
            for (c, law) in self.laws.iter().enumerate() {
                let (_, weights, count) = law.eval(tau, &p[..self.n_q]);
                for &(slot, w) in &weights[..count] {
                    jp[i + slot * n] += duration * row[first_control + c] * w;
                }
            }
            jp[i + self.n_q * n] = duration * row[0];
            jp[i + (self.n_q + 1) * n] = self.outputs[i] + duration * tau * row[0];
            for k in 0..self.n_params {
                jp[i + (self.n_q + 2 + k) * n] = duration * row[first_param + k];
            }
        }
        Ok(())
    }

    /// `∇²_y (wᵀ T f(z(y)))` with `z = [t0 + τ T, x, u(τ, q), params]` linear in `y = (x, p)`:
    /// `T Zᵀ H_f Z` plus the cross terms of `T` with `Zᵀ ∇(wᵀ f)`.
    fn rhs_hessian(
        &mut self,
        tau: f64,
        x: &[f64],
        p: &[f64],
        weights: &[f64],
        hessian: &mut [f64],
    ) -> Result<(), RhsError> {
        let duration = self.fill_inputs(tau, x, p);
        self.tape
            .hessian(
                &mut self.workspace,
                &self.inputs,
                weights,
                &mut self.outputs,
                &mut self.gradient,
                &mut self.tape_hessian,
            )
            .map_err(rhs_error)?;
        let n_in = self.inputs.len();
        let m = self.y_gradient.len();
        hessian.fill(0.0);
        self.y_gradient.fill(0.0);
        for z1 in 0..n_in {
            let (terms1, c1) = self.input_terms(z1, tau, p);
            for &(y1, w1) in &terms1[..c1] {
                self.y_gradient[y1] += w1 * self.gradient[z1];
            }
            for z2 in 0..n_in {
                let h = self.tape_hessian[z1 * n_in + z2];
                if h == 0.0 {
                    continue;
                }
                let (terms2, c2) = self.input_terms(z2, tau, p);
                for &(y1, w1) in &terms1[..c1] {
                    for &(y2, w2) in &terms2[..c2] {
                        hessian[y1 + y2 * m] += duration * h * w1 * w2;
                    }
                }
            }
        }
        let t_col = self.n_model_states + self.n_quadratures + self.n_q + 1;
        for y in 0..m {
            let g = self.y_gradient[y];
            hessian[t_col + y * m] += g;
            hessian[y + t_col * m] += g;
        }
        Ok(())
    }
}
