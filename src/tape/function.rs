//! The top of `tape/`: a [`Function`] owns a [`Tape`], the tape's [`JacobianPlan`] and the
//! strategy its dense Jacobian uses, and offers the evaluation methods: values
//! ([`Function::eval`]), forward mode with many directions ([`Function::forward`]), reverse
//! mode ([`Function::reverse`]), dense or sparse Jacobians ([`Function::jacobian`],
//! [`Function::jacobian_sparse`]), forward-over-reverse second order
//! ([`Function::hessian_vector`], [`Function::hessian`]) and structural sparsity
//! ([`Function::jacobian_pattern`], [`Function::hessian_pattern`]).
//!
//! What belongs here is only what needs the tape and its plan together: checking that a
//! workspace was made for this function, choosing between the plan's program and the sweeps
//! of `eval.rs`, and reading the plan's results. The arithmetic lives below (`eval.rs`,
//! `fused.rs`); this file adds no work per instruction.

use super::data::{Instr, Tape};
use super::eval::{check_len, usage_error, EvalError, Seeds, Stage, TapeWorkspace};
use super::jacobian::{JacobianPlan, JacobianStrategy};
use super::op::Op;
use super::sparsity::SparsityPattern;
use std::fmt;

/// A compiled function: its tape, the tape's sparse-forward Jacobian plan, and the strategy
/// of [`Function::jacobian`]. Made by [`super::compile`]; evaluate it with a
/// [`TapeWorkspace`] made for it.
#[derive(Clone, Debug)]
pub struct Function {
    tape: Tape,
    plan: JacobianPlan,
    strategy: JacobianStrategy,
}

impl Function {
    /// The function of `tape`: plans its Jacobian and chooses the strategy from the plan's
    /// cost estimate.
    pub(crate) fn new(tape: Tape) -> Function {
        let plan = JacobianPlan::build(&tape);
        let strategy = plan.choose_strategy(&tape);
        Function {
            tape,
            plan,
            strategy,
        }
    }

    /// The tape (the instructions, constants, outputs and names).
    pub fn tape(&self) -> &Tape {
        &self.tape
    }

    /// The knots of every table looked up directly at input `input` (see
    /// [`Tape::knots_of_input`]).
    pub fn knots_of_input(&self, input: usize) -> Vec<f64> {
        self.tape.knots_of_input(input)
    }

    pub fn n_inputs(&self) -> usize {
        self.tape.n_inputs()
    }

    pub fn n_outputs(&self) -> usize {
        self.tape.n_outputs()
    }

    pub fn n_instructions(&self) -> usize {
        self.tape.n_instructions()
    }

    pub fn n_constants(&self) -> usize {
        self.tape.n_constants()
    }

    pub fn instructions(&self) -> &[Instr] {
        self.tape.instructions()
    }

    /// The argument slots of an instruction.
    #[inline]
    pub fn args_of<'a>(&'a self, instr: &'a Instr) -> &'a [u32] {
        self.tape.args_of(instr)
    }

    /// The name an op has in printouts and errors (tables and builtins by their own names).
    pub fn op_name(&self, op: Op) -> String {
        self.tape.op_name(op)
    }

    /// Names the outputs (for printouts); extra names are ignored.
    pub fn with_output_names(mut self, names: &[&str]) -> Function {
        for (slot, name) in self.tape.output_names.iter_mut().zip(names) {
            *slot = Some(name.to_string());
        }
        self
    }

    /// Size of the sparse-forward Jacobian plan: (scalar coefficient products and sums,
    /// tangent multiply-adds) per evaluation.
    pub fn jacobian_plan_size(&self) -> (usize, usize) {
        self.plan.size()
    }

    /// Size of the program that runs the sparse-forward Jacobian (values, partials,
    /// coefficients and tangents): (steps, dispatches per evaluation; a dispatch runs up to 4
    /// steps of one kind, see `fused.rs`).
    pub fn jacobian_program_size(&self) -> (usize, usize) {
        self.plan.program_size()
    }

    pub fn jacobian_strategy(&self) -> JacobianStrategy {
        self.strategy
    }

    /// Overrides the strategy chosen by `compile` (benchmarks compare them).
    pub fn set_jacobian_strategy(&mut self, strategy: JacobianStrategy) {
        self.strategy = strategy;
    }

    /// The structural pattern of the Jacobian (n_outputs x n_inputs).
    pub fn jacobian_pattern(&self) -> SparsityPattern {
        let plan = &self.plan;
        let rows = self
            .tape
            .outputs
            .iter()
            .map(|&s| {
                plan.deps_of(s as usize)
                    .iter()
                    .map(|&c| c as usize)
                    .collect()
            })
            .collect();
        SparsityPattern::from_rows(self.tape.n_inputs, rows)
    }

    /// The structural pattern of the lower triangle (row >= col) of the Hessian of `w^T f`
    /// (n_inputs x n_inputs), valid for every weight vector `w`.
    pub fn hessian_pattern(&self) -> SparsityPattern {
        self.tape.hessian_pattern()
    }

    fn check_workspace(&self, ws: &TapeWorkspace, n_directions: usize) -> Result<(), EvalError> {
        let tape = &self.tape;
        if ws.fingerprint != tape.fingerprint
            || ws.n_slots != tape.n_slots
            || ws.d.len() != self.plan.buffer_len(tape)
        {
            return Err(usage_error(
                "workspace was made for another tape".to_string(),
            ));
        }
        if n_directions > ws.max_directions {
            return Err(usage_error(format!(
                "{n_directions} directions asked, the workspace has room for {}",
                ws.max_directions
            )));
        }
        Ok(())
    }

    /// Values of the outputs at `inputs`.
    pub fn eval(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        outputs: &mut [f64],
    ) -> Result<(), EvalError> {
        let tape = &self.tape;
        self.check_workspace(ws, 1)?;
        check_len("outputs", outputs.len(), tape.outputs.len())?;
        // The value steps of the scheduled program (see `fused.rs`): faster than the sweep.
        tape.load_inputs(ws, inputs)?;
        let TapeWorkspace {
            values,
            d,
            dd,
            call_scratch,
            ..
        } = ws;
        self.plan.run_values(tape, values, d, dd, call_scratch)?;
        tape.check_output_values(ws)?;
        tape.copy_outputs(ws, outputs);
        Ok(())
    }

    /// Forward mode: values and `n_directions` directional derivatives in one sweep.
    /// `seeds[i * n_directions + k]` is component `i` of direction `k`;
    /// `out_tangents[m * n_directions + k]` receives the derivative of output `m` along it.
    pub fn forward(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        seeds: &[f64],
        n_directions: usize,
        outputs: &mut [f64],
        out_tangents: &mut [f64],
    ) -> Result<(), EvalError> {
        self.check_workspace(ws, n_directions)?;
        self.tape
            .forward(ws, inputs, seeds, n_directions, outputs, out_tangents)
    }

    /// Reverse mode with `n_directions` adjoint directions in one sweep:
    /// `gradients[i * n_directions + k] = sum_m weights[m * n_directions + k] * df_m/dx_i`
    /// (vector–Jacobian products; with one direction, the gradient of `w^T f`).
    pub fn reverse(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        weights: &[f64],
        n_directions: usize,
        outputs: &mut [f64],
        gradients: &mut [f64],
    ) -> Result<(), EvalError> {
        self.check_workspace(ws, n_directions)?;
        self.tape
            .reverse(ws, inputs, weights, n_directions, outputs, gradients)
    }

    /// Values and the dense Jacobian `jacobian[m * n_inputs + i] = df_m/dx_i`, by the
    /// strategy chosen at compile time (the integrator's hot loop).
    pub fn jacobian(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        outputs: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), EvalError> {
        self.jacobian_with(self.strategy, ws, inputs, outputs, jacobian)
    }

    /// As [`Function::jacobian`], with the strategy given.
    pub fn jacobian_with(
        &self,
        strategy: JacobianStrategy,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        outputs: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), EvalError> {
        let tape = &self.tape;
        let (n, m) = (tape.n_inputs, tape.outputs.len());
        self.check_workspace(ws, n.max(m))?;
        check_len("outputs", outputs.len(), m)?;
        check_len("jacobian", jacobian.len(), m * n)?;
        match strategy {
            JacobianStrategy::SparseForward => {
                // The fast path: one program computes the values too (no sweep).
                self.sparse_forward(ws, inputs)?;
                tape.copy_outputs(ws, outputs);
                if !self.plan.dense(&ws.d, jacobian) {
                    return Err(tape.diagnose(ws, Stage::First));
                }
                Ok(())
            }
            JacobianStrategy::DenseForward => {
                tape.jacobian_dense_forward(ws, inputs, outputs, jacobian)
            }
            JacobianStrategy::Reverse => tape.jacobian_reverse(ws, inputs, outputs, jacobian),
        }
    }

    /// Values and the Jacobian's structural nonzeros, in the order of
    /// [`Function::jacobian_pattern`] (row by row).
    pub fn jacobian_sparse(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        outputs: &mut [f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        let tape = &self.tape;
        self.check_workspace(ws, 1)?;
        check_len("outputs", outputs.len(), tape.outputs.len())?;
        let plan = &self.plan;
        let nnz: usize = tape
            .outputs
            .iter()
            .map(|&s| plan.deps_of(s as usize).len())
            .sum();
        check_len("jacobian values", values.len(), nnz)?;
        self.sparse_forward(ws, inputs)?;
        tape.copy_outputs(ws, outputs);
        let entries = tape
            .outputs
            .iter()
            .flat_map(|&s| plan.tangent_of(s as usize));
        for (v, &at) in values.iter_mut().zip(entries) {
            *v = ws.d[at as usize];
        }
        tape.check_finite(ws, values, Stage::First)
    }

    /// Second order by forward-over-reverse: the gradient of `w^T f` and the Hessian–vector
    /// products `hv[i * n_directions + k] = sum_j H_ij v[j * n_directions + k]` where `H` is
    /// the Hessian of `w^T f` (weights `w`, one per output).
    #[allow(clippy::too_many_arguments)]
    pub fn hessian_vector(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        weights: &[f64],
        directions: &[f64],
        n_directions: usize,
        outputs: &mut [f64],
        gradient: &mut [f64],
        hv: &mut [f64],
    ) -> Result<(), EvalError> {
        check_len(
            "directions",
            directions.len(),
            self.tape.n_inputs * n_directions,
        )?;
        self.check_workspace(ws, n_directions)?;
        self.tape.second_order(
            ws,
            inputs,
            weights,
            Seeds::Given(directions),
            n_directions,
            outputs,
            gradient,
            hv,
        )
    }

    /// The gradient and the dense Hessian (`hessian[i * n_inputs + j]`, both triangles) of
    /// `w^T f`, by forward-over-reverse with the identity as directions.
    pub fn hessian(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        weights: &[f64],
        outputs: &mut [f64],
        gradient: &mut [f64],
        hessian: &mut [f64],
    ) -> Result<(), EvalError> {
        let n = self.tape.n_inputs;
        self.check_workspace(ws, n)?;
        self.tape.second_order(
            ws,
            inputs,
            weights,
            Seeds::Identity,
            n,
            outputs,
            gradient,
            hessian,
        )
    }

    /// Values, local partials, coefficients and tangents of the sparse-forward plan, in one
    /// pass (see `jacobian.rs`, `fused.rs`).
    fn sparse_forward(&self, ws: &mut TapeWorkspace, inputs: &[f64]) -> Result<(), EvalError> {
        let tape = &self.tape;
        tape.load_inputs(ws, inputs)?;
        let TapeWorkspace {
            values,
            d,
            dd,
            call_scratch,
            ..
        } = ws;
        self.plan.run(tape, values, d, dd, call_scratch)?;
        tape.check_output_values(ws)
    }
}

impl TapeWorkspace {
    /// A workspace for `function`, with room for as many directions as it has inputs or
    /// outputs (enough for full Jacobians and Hessians).
    pub fn new(function: &Function) -> TapeWorkspace {
        let tape = &function.tape;
        TapeWorkspace::with_directions(function, tape.n_inputs.max(tape.outputs.len()).max(1))
    }

    /// A workspace with room for `max_directions` tangent or adjoint directions at once
    /// (at least as many as the function's inputs and outputs).
    pub fn with_directions(function: &Function, max_directions: usize) -> TapeWorkspace {
        let (tape, plan) = (&function.tape, &function.plan);
        let mut ws = TapeWorkspace::sized(tape, plan.buffer_len(tape), max_directions);
        plan.seed(&mut ws.d);
        ws
    }
}

impl fmt::Display for Function {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.tape.fmt(f)
    }
}
