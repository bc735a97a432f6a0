//! `ModelRhs`: a lowered model tape seen as an ODE right-hand side `xdot = f(t, x, p)` for the
//! integrators.
//!
//! The tape's inputs are `[t, states, controls, model args, mission params]` (see
//! `lower::ModelInputs`); the ODE state is the model's states and the ODE parameters are
//! `p = [controls, model args, mission params]`, in that order, so a transcription can pass
//! piecewise-constant control values as parameters. Owns the tape, its workspace and scratch
//! buffers, sized once: no call allocates (except to build an error). Tape evaluation errors
//! become `RhsError`s carrying the failing expression's span. Must not know about phases,
//! grids or the NLP.

use crate::integrate::{OdeRhs, RhsError};
use crate::lower::ModelInputs;
use crate::tape::{EvalError, Function, TapeWorkspace};

/// A model's lowered right-hand side as an `OdeRhs`.
#[derive(Debug)]
pub struct ModelRhs {
    tape: Function,
    workspace: TapeWorkspace,
    n_states: usize,
    n_params: usize,
    /// Tape inputs `[t, x, p]`, rebuilt on each call.
    inputs: Vec<f64>,
    /// The tape's dense row-major Jacobian, `n_states × n_inputs`.
    dense_jacobian: Vec<f64>,
}

/// The tape and layout disagree: the tape was not lowered for this layout.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("model tape has {tape_inputs} inputs and {tape_outputs} outputs, the layout wants {layout_inputs} inputs and {layout_states} outputs")]
pub struct LayoutMismatch {
    pub tape_inputs: usize,
    pub tape_outputs: usize,
    pub layout_inputs: usize,
    pub layout_states: usize,
}

impl ModelRhs {
    /// Wraps a tape from `lower::lower_model_rhs` with its input layout.
    pub fn new(tape: Function, layout: &ModelInputs) -> Result<ModelRhs, LayoutMismatch> {
        if tape.n_inputs() != layout.len() || tape.n_outputs() != layout.n_states {
            return Err(LayoutMismatch {
                tape_inputs: tape.n_inputs(),
                tape_outputs: tape.n_outputs(),
                layout_inputs: layout.len(),
                layout_states: layout.n_states,
            });
        }
        let workspace = TapeWorkspace::new(&tape);
        let n_inputs = tape.n_inputs();
        Ok(ModelRhs {
            n_states: layout.n_states,
            n_params: layout.n_controls + layout.n_args + layout.n_params,
            inputs: vec![0.0; n_inputs],
            dense_jacobian: vec![0.0; layout.n_states * n_inputs],
            workspace,
            tape,
        })
    }

    pub fn tape(&self) -> &Function {
        &self.tape
    }

    fn fill_inputs(&mut self, t: f64, x: &[f64], p: &[f64]) -> Result<(), RhsError> {
        if x.len() != self.n_states || p.len() != self.n_params {
            return Err(RhsError::new(format!(
                "model right-hand side called with {} states and {} parameters, it has {} and {}",
                x.len(),
                p.len(),
                self.n_states,
                self.n_params
            )));
        }
        self.inputs[0] = t;
        self.inputs[1..1 + self.n_states].copy_from_slice(x);
        self.inputs[1 + self.n_states..].copy_from_slice(p);
        Ok(())
    }
}

fn rhs_error(e: EvalError) -> RhsError {
    let error = RhsError::new(e.message);
    match e.span {
        Some(span) => error.with_span(span),
        None => error,
    }
}

impl OdeRhs for ModelRhs {
    fn n_states(&self) -> usize {
        self.n_states
    }

    fn n_params(&self) -> usize {
        self.n_params
    }

    fn rhs(&mut self, t: f64, x: &[f64], p: &[f64], xdot: &mut [f64]) -> Result<(), RhsError> {
        self.fill_inputs(t, x, p)?;
        self.tape
            .eval(&mut self.workspace, &self.inputs, xdot)
            .map_err(rhs_error)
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
        self.fill_inputs(t, x, p)?;
        self.tape
            .jacobian(
                &mut self.workspace,
                &self.inputs,
                xdot,
                &mut self.dense_jacobian,
            )
            .map_err(rhs_error)?;
        let n = self.n_states;
        let n_inputs = self.inputs.len();
        // Row-major tape Jacobian [d/dt, d/dx, d/dp] to column-major jx and jp; d/dt is dropped.
        for row in 0..n {
            let dense_row = &self.dense_jacobian[row * n_inputs..(row + 1) * n_inputs];
            for (j, value) in dense_row[1..1 + n].iter().enumerate() {
                jx[row + j * n] = *value;
            }
            for (k, value) in dense_row[1 + n..].iter().enumerate() {
                jp[row + k * n] = *value;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common_fd::{check_rhs_jacobian, Tolerance};
    use crate::diag::{FileId, Span};
    use crate::tape::{compile, Graph};

    /// Two states, one control, one model arg, one mission param: every input block is used.
    fn layout() -> ModelInputs {
        ModelInputs {
            n_states: 2,
            n_controls: 1,
            n_args: 1,
            n_params: 1,
        }
    }

    const SQRT_SPAN: Span = Span {
        file: FileId(0),
        start: 3,
        end: 11,
    };

    /// f0 = x1 u + sin(t) x0 ;  f1 = -a x0 x1 + q sqrt(x1), the sqrt carrying `SQRT_SPAN`.
    fn model_rhs() -> ModelRhs {
        let layout = layout();
        let mut g = Graph::new(layout.len());
        let t = g.input(layout.time());
        let x0 = g.input(layout.state(0));
        let x1 = g.input(layout.state(1));
        let u = g.input(layout.control(0));
        let a = g.input(layout.arg(0));
        let q = g.input(layout.param(0));
        let x1u = g.mul(x1, u);
        let sin_t = g.sin(t);
        let sx0 = g.mul(sin_t, x0);
        let f0 = g.add(x1u, sx0);
        let ax0 = g.mul(a, x0);
        let ax0x1 = g.mul(ax0, x1);
        g.set_span(Some(SQRT_SPAN));
        let root = g.sqrt(x1);
        g.set_span(None);
        let q_root = g.mul(q, root);
        let f1 = g.sub(q_root, ax0x1);
        let tape = compile(&g, &[f0, f1]).expect("outputs belong to the graph");
        ModelRhs::new(tape, &layout).expect("the tape was built for this layout")
    }

    #[test]
    fn values_follow_the_parameter_order_controls_args_params() {
        let mut rhs = model_rhs();
        assert_eq!((rhs.n_states(), rhs.n_params()), (2, 3));
        let (t, x, p) = (0.3, [1.5, 4.0], [0.7, 2.0, 3.0]);
        let mut xdot = [0.0; 2];
        rhs.rhs(t, &x, &p, &mut xdot).expect("evaluates");
        let expected = [
            4.0 * 0.7 + 0.3_f64.sin() * 1.5,
            -2.0 * 1.5 * 4.0 + 3.0 * 2.0,
        ];
        for (a, b) in xdot.iter().zip(expected) {
            assert!((a - b).abs() <= 1e-14, "{a} vs {b}");
        }
    }

    #[test]
    fn jacobian_split_matches_central_finite_differences() {
        let mut rhs = model_rhs();
        let (t, x, p) = (0.3, [1.5, 4.0], [0.7, 2.0, 3.0]);
        let mut xdot = [0.0; 2];
        let mut jx = [f64::NAN; 4];
        let mut jp = [f64::NAN; 6];
        rhs.rhs_jacobian(t, &x, &p, &mut xdot, &mut jx, &mut jp)
            .expect("evaluates");
        let mut xdot_values = [0.0; 2];
        rhs.rhs(t, &x, &p, &mut xdot_values).expect("evaluates");
        assert_eq!(xdot, xdot_values, "rhs_jacobian must write the same xdot");
        // Smooth functions: at the best step, central differences agree to ~1e-10.
        let tolerance = Tolerance {
            fail: 1e-8,
            enough: 1e-10,
            roundoff: 1e-15,
        };
        let checked = check_rhs_jacobian(&x, &p, &jx, &jp, tolerance, |x, p, xdot| {
            rhs.rhs(t, x, p, xdot).expect("evaluates");
        });
        if let Err(e) = checked {
            panic!("{e}");
        }
        // Spot checks of the layout against hand derivatives: df1/dx0 = -a x1, df0/du = x1.
        assert!((jx[1] - (-2.0 * 4.0)).abs() <= 1e-14);
        assert!((jp[0] - 4.0).abs() <= 1e-14);
    }

    #[test]
    fn a_domain_error_becomes_an_rhs_error_with_its_span() {
        let mut rhs = model_rhs();
        let mut xdot = [0.0; 2];
        let error = rhs
            .rhs(0.0, &[1.0, -1.0], &[0.0, 1.0, 1.0], &mut xdot)
            .expect_err("sqrt of a negative state");
        assert_eq!(error.span, Some(SQRT_SPAN));
        let (mut jx, mut jp) = ([0.0; 4], [0.0; 6]);
        let error = rhs
            .rhs_jacobian(
                0.0,
                &[1.0, -1.0],
                &[0.0, 1.0, 1.0],
                &mut xdot,
                &mut jx,
                &mut jp,
            )
            .expect_err("sqrt of a negative state");
        assert_eq!(error.span, Some(SQRT_SPAN));
    }

    #[test]
    fn wrong_sizes_are_errors_not_panics() {
        let mut rhs = model_rhs();
        let mut xdot = [0.0; 2];
        assert!(rhs.rhs(0.0, &[1.0], &[0.0; 3], &mut xdot).is_err());
        let other = ModelInputs {
            n_states: 3,
            ..layout()
        };
        let tape = rhs.tape().clone();
        assert!(ModelRhs::new(tape, &other).is_err());
    }
}
