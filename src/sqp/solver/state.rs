//! The iterate of the SQP (`State`: point, values, derivatives, multipliers, all scaled) and
//! what the log remembers of the last iteration (`LastIteration`).
//!
//! Owns no decision: the solver's steps move the state, `recover` and the restoration replace
//! it. Nothing here evaluates the NLP except `State::at`.

use crate::nlp::EvalError;
use crate::sqp::hessian::UpdateSummary;
use crate::sqp::scaling::ScaledNlp;
use crate::sqp::termination::{
    both_measures, BothMeasures, KktBounds, KktPoint, KktWork, UnscaledView,
};

/// One SQP iterate: the scaled point, its functions and derivatives, and the multipliers.
#[derive(Clone)]
pub(super) struct State {
    pub x: Vec<f64>,
    pub f: f64,
    pub g: Vec<f64>,
    pub grad: Vec<f64>,
    pub jac: Vec<f64>,
    pub lambda: Vec<f64>,
    pub nu: Vec<f64>,
}

impl State {
    /// The functions and derivatives at scaled `x`, with these multipliers: a point the
    /// solver moves to outside its line search (a correction, a restoration, an escape).
    pub fn at(
        problem: &mut ScaledNlp<'_>,
        x: Vec<f64>,
        lambda: Vec<f64>,
        nu: Vec<f64>,
    ) -> Result<State, EvalError> {
        problem.refresh(&x)?;
        let mut g = vec![0.0; problem.n_cons];
        let f = problem.eval_functions(&x, &mut g)?;
        let mut grad = vec![0.0; problem.n_vars];
        let mut jac = vec![0.0; problem.pattern.nnz()];
        problem.eval_derivatives(&x, &mut grad, &mut jac)?;
        Ok(State {
            x,
            f,
            g,
            grad,
            jac,
            lambda,
            nu,
        })
    }

    /// The scaled and unscaled KKT measures at this point with its own multipliers.
    pub fn measure(
        &self,
        bounds: &KktBounds<'_>,
        view: &UnscaledView<'_>,
        work: &mut KktWork,
    ) -> BothMeasures {
        let point = KktPoint {
            x: &self.x,
            f_scaled: self.f,
            g: &self.g,
            grad: &self.grad,
            jac_values: &self.jac,
            lambda: &self.lambda,
            nu: &self.nu,
        };
        both_measures(&point, bounds, view, work)
    }
}

/// What the log's next row shows of the iteration that led to the current point.
#[derive(Default)]
pub(super) struct LastIteration {
    pub qp_status: String,
    pub qp_iterations: u32,
    pub step_length: f64,
    pub hessian: UpdateSummary,
    pub clipped: usize,
    pub merit: f64,
}
