//! Evaluation of a tape with caller-owned buffers ([`TapeWorkspace`], sized once per tape):
//! the sweeps over a [`Tape`] (the layer above the data, beside the Jacobian plan): forward
//! mode with many tangent directions in one sweep; reverse mode with one or many adjoint
//! directions; forward-over-reverse second order (Hessian–vector products of `w^T f`); the
//! dense Jacobian by dense forward or reverse mode; and one instruction's value and partials
//! (`eval_instr`, which the program of `fused.rs` calls too). No call allocates, except to
//! build an error. What needs the Jacobian plan (values alone, the sparse-forward Jacobian)
//! and the check that a workspace belongs to its function are in `function.rs`, the public
//! entry points; the methods here expect that check done.
//!
//! Forward, reverse and second-order modes first run one sweep that computes the values and the
//! local partials of every instruction into the workspace (see `op.rs` for where those are
//! defined), then propagate. Values alone ([`super::Function::eval`]) and the sparse-forward
//! Jacobian (the strategy `compile` picks on the models measured, and
//! [`super::Function::jacobian_sparse`]) run the scheduled program of `fused.rs` instead, which
//! computes values, partials and tangents in one pass. Contributions through a zero local
//! partial are skipped, so that the untaken branch of a `select` (which may hold a NaN, e.g.
//! `sqrt` of a negative in a guarded branch) never reaches a derivative.
//!
//! A workspace holds what is the same at every evaluation of its tape (the constants'
//! slots, constant coefficients and tangents), so it is checked to belong to the tape (by
//! the tape's fingerprint) on every call.
//!
//! Errors: non-finite results are detected cheaply on the outputs only; then (cold path) the
//! first instruction that produced a non-finite value or partial, among those the outputs
//! really depend on, is located and reported with its span and what went wrong.

use super::data::{Instr, Tape};
use super::op::{tri_index, tri_len, Op, FIRST_ORDER, SECOND_ORDER};

/// A failed evaluation: what went wrong, the source span and the tape instruction.
pub use crate::diag::EvalError;

pub(super) fn usage_error(message: String) -> EvalError {
    EvalError {
        message,
        span: None,
        instruction: None,
    }
}

/// Buffers for evaluating one tape, sized once.
#[derive(Clone, Debug)]
pub struct TapeWorkspace {
    /// The tape's fingerprint: the workspace holds the tape's constants and seeds.
    pub(super) fingerprint: u64,
    pub(super) n_slots: usize,
    pub(super) max_directions: usize,
    pub(super) values: Vec<f64>,
    /// Local partials, then (for the Jacobian plan) coefficients and compact tangents.
    pub(super) d: Vec<f64>,
    pub(super) dd: Vec<f64>,
    tangents: Vec<f64>,
    adjoints: Vec<f64>,
    adjoint_tangents: Vec<f64>,
    pub(super) call_scratch: Vec<f64>,
}

impl TapeWorkspace {
    /// A workspace for `tape` with a partials buffer of `partials_len` entries (zero: the
    /// caller seeds what its Jacobian plan needs) and room for `max_directions` directions
    /// (at least as many as the tape's inputs and outputs).
    pub(super) fn sized(tape: &Tape, partials_len: usize, max_directions: usize) -> TapeWorkspace {
        let k = max_directions
            .max(tape.n_inputs)
            .max(tape.outputs.len())
            .max(1);
        let d = vec![0.0; partials_len];
        let mut values = vec![0.0; tape.n_slots];
        let n_in = tape.n_inputs;
        values[n_in..n_in + tape.constants.len()].copy_from_slice(&tape.constants);
        TapeWorkspace {
            fingerprint: tape.fingerprint,
            n_slots: tape.n_slots,
            max_directions: k,
            values,
            d,
            dd: vec![0.0; tape.dd_len],
            tangents: vec![0.0; tape.n_slots * k],
            adjoints: vec![0.0; tape.n_slots * k],
            adjoint_tangents: vec![0.0; tape.n_slots * k],
            call_scratch: vec![0.0; tape.max_call_args],
        }
    }

    /// The value of every slot after the last evaluation (for printouts and debugging).
    pub fn slot_values(&self) -> &[f64] {
        &self.values
    }
}

/// Where the tangent seeds come from.
pub(super) enum Seeds<'a> {
    /// The identity over the inputs (one direction per input).
    Identity,
    /// Input-major: `seeds[i * n_directions + k]`.
    Given(&'a [f64]),
}

/// What was being computed when a non-finite number appeared.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Stage {
    Value,
    First,
    Second,
}

pub(super) fn check_len(what: &str, found: usize, expected: usize) -> Result<(), EvalError> {
    if found != expected {
        return Err(usage_error(format!(
            "{what}: expected {expected} numbers, found {found}"
        )));
    }
    Ok(())
}

impl Tape {
    /// Forward mode (see [`super::Function::forward`]), once the workspace is checked.
    pub(super) fn forward(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        seeds: &[f64],
        n_directions: usize,
        outputs: &mut [f64],
        out_tangents: &mut [f64],
    ) -> Result<(), EvalError> {
        check_len("seeds", seeds.len(), self.n_inputs * n_directions)?;
        check_len("outputs", outputs.len(), self.outputs.len())?;
        check_len(
            "output tangents",
            out_tangents.len(),
            self.outputs.len() * n_directions,
        )?;
        self.sweep::<FIRST_ORDER>(ws, inputs)?;
        self.copy_outputs(ws, outputs);
        self.propagate_forward(ws, Seeds::Given(seeds), n_directions);
        let k = n_directions;
        for (m, &s) in self.outputs.iter().enumerate() {
            let s = s as usize;
            out_tangents[m * k..(m + 1) * k].copy_from_slice(&ws.tangents[s * k..(s + 1) * k]);
        }
        self.check_finite(ws, out_tangents, Stage::First)
    }

    /// Reverse mode (see [`super::Function::reverse`]), once the workspace is checked.
    pub(super) fn reverse(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        weights: &[f64],
        n_directions: usize,
        outputs: &mut [f64],
        gradients: &mut [f64],
    ) -> Result<(), EvalError> {
        check_len("weights", weights.len(), self.outputs.len() * n_directions)?;
        check_len("outputs", outputs.len(), self.outputs.len())?;
        check_len("gradients", gradients.len(), self.n_inputs * n_directions)?;
        self.sweep::<FIRST_ORDER>(ws, inputs)?;
        self.copy_outputs(ws, outputs);
        self.propagate_reverse(ws, weights, n_directions);
        gradients.copy_from_slice(&ws.adjoints[..self.n_inputs * n_directions]);
        self.check_finite(ws, gradients, Stage::First)
    }

    /// Values and the dense Jacobian by forward mode with one direction per input, once the
    /// workspace and the lengths are checked.
    pub(super) fn jacobian_dense_forward(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        outputs: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), EvalError> {
        let n = self.n_inputs;
        self.sweep::<FIRST_ORDER>(ws, inputs)?;
        self.copy_outputs(ws, outputs);
        self.propagate_forward(ws, Seeds::Identity, n);
        for (row, &s) in self.outputs.iter().enumerate() {
            let s = s as usize;
            jacobian[row * n..(row + 1) * n].copy_from_slice(&ws.tangents[s * n..(s + 1) * n]);
        }
        self.check_finite(ws, jacobian, Stage::First)
    }

    /// Values and the dense Jacobian by reverse mode with one direction per output, once the
    /// workspace and the lengths are checked.
    pub(super) fn jacobian_reverse(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        outputs: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), EvalError> {
        let (n, m) = (self.n_inputs, self.outputs.len());
        self.sweep::<FIRST_ORDER>(ws, inputs)?;
        self.copy_outputs(ws, outputs);
        // Identity weights: adjoint direction k seeds output k.
        ws.adjoints[..self.n_slots * m].fill(0.0);
        for (row, &s) in self.outputs.iter().enumerate() {
            ws.adjoints[s as usize * m + row] += 1.0;
        }
        self.reverse_sweep(ws, m);
        for row in 0..m {
            for i in 0..n {
                jacobian[row * n + i] = ws.adjoints[i * m + row];
            }
        }
        self.check_finite(ws, jacobian, Stage::First)
    }

    /// The gradient of `w^T f` and its Hessian times the `k` directions of `seeds`
    /// (forward-over-reverse), once the workspace is checked.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn second_order(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
        weights: &[f64],
        seeds: Seeds,
        k: usize,
        outputs: &mut [f64],
        gradient: &mut [f64],
        hv: &mut [f64],
    ) -> Result<(), EvalError> {
        check_len("weights", weights.len(), self.outputs.len())?;
        check_len("outputs", outputs.len(), self.outputs.len())?;
        check_len("gradient", gradient.len(), self.n_inputs)?;
        check_len("hessian-vector products", hv.len(), self.n_inputs * k)?;
        self.sweep::<SECOND_ORDER>(ws, inputs)?;
        self.copy_outputs(ws, outputs);
        self.propagate_forward(ws, seeds, k);
        let n_slots = self.n_slots;
        let adj = &mut ws.adjoints[..n_slots];
        adj.fill(0.0);
        let b = &mut ws.adjoint_tangents[..n_slots * k];
        b.fill(0.0);
        for (m, &s) in self.outputs.iter().enumerate() {
            adj[s as usize] += weights[m];
        }
        let t = &ws.tangents[..n_slots * k];
        for instr in self.instrs.iter().rev() {
            let o = instr.out as usize;
            let a_out = adj[o];
            let (b_lo, b_hi) = b.split_at_mut(o * k);
            let b_out = &b_hi[..k];
            if a_out == 0.0 && b_out.iter().all(|&v| v == 0.0) {
                continue;
            }
            let args = self.args_of(instr);
            let d = &ws.d[instr.d_offset as usize..][..args.len()];
            let dd = &ws.dd[instr.dd_offset as usize..][..tri_len(args.len())];
            for (j, &aj) in args.iter().enumerate() {
                if !self.has_partial(instr, j) {
                    continue;
                }
                let aj = aj as usize;
                let b_arg = &mut b_lo[aj * k..(aj + 1) * k];
                let dj = d[j];
                if dj != 0.0 {
                    adj[aj] += dj * a_out;
                    for (x, y) in b_arg.iter_mut().zip(b_out) {
                        *x += dj * y;
                    }
                }
                if a_out != 0.0 {
                    for (l, &al) in args.iter().enumerate() {
                        let (hi, lo) = if j >= l { (j, l) } else { (l, j) };
                        if !self.has_second_partial(instr, hi, lo) {
                            continue;
                        }
                        let c = dd[tri_index(hi, lo)];
                        if c == 0.0 {
                            continue;
                        }
                        let w = a_out * c;
                        let t_arg = &t[al as usize * k..(al as usize + 1) * k];
                        for (x, y) in b_arg.iter_mut().zip(t_arg) {
                            *x += w * y;
                        }
                    }
                }
            }
        }
        gradient.copy_from_slice(&adj[..self.n_inputs]);
        hv.copy_from_slice(&b[..self.n_inputs * k]);
        self.check_finite(ws, gradient, Stage::First)?;
        self.check_finite(ws, hv, Stage::Second)
    }

    pub(super) fn copy_outputs(&self, ws: &TapeWorkspace, outputs: &mut [f64]) {
        for (o, &s) in outputs.iter_mut().zip(&self.outputs) {
            *o = ws.values[s as usize];
        }
    }

    /// The inputs into their slots (the constants' slots are filled when the workspace is
    /// made, and nothing writes them).
    pub(super) fn load_inputs(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
    ) -> Result<(), EvalError> {
        check_len("inputs", inputs.len(), self.n_inputs)?;
        ws.values[..self.n_inputs].copy_from_slice(inputs);
        Ok(())
    }

    /// Fails with the first non-finite value the outputs depend on, if an output is not finite.
    pub(super) fn check_output_values(&self, ws: &TapeWorkspace) -> Result<(), EvalError> {
        for &s in &self.outputs {
            if !ws.values[s as usize].is_finite() {
                return Err(self.diagnose(ws, Stage::Value));
            }
        }
        Ok(())
    }

    /// The values and (to `ORDER`) local partials of every instruction.
    fn sweep<const ORDER: u8>(
        &self,
        ws: &mut TapeWorkspace,
        inputs: &[f64],
    ) -> Result<(), EvalError> {
        self.load_inputs(ws, inputs)?;
        {
            // Plain slices, so that the loop does not reload the vectors through `ws`.
            let TapeWorkspace {
                values,
                d,
                dd,
                call_scratch,
                ..
            } = ws;
            let (values, d, dd) = (&mut values[..], &mut d[..], &mut dd[..]);
            for instr in &self.instrs {
                values[instr.out as usize] =
                    self.eval_instr::<ORDER>(instr, values, d, dd, call_scratch)?;
            }
        }
        self.check_output_values(ws)
    }

    /// The value of one instruction; its local partials (to `ORDER`) into `d` and `dd`.
    #[inline(always)]
    pub(super) fn eval_instr<const ORDER: u8>(
        &self,
        instr: &Instr,
        values: &[f64],
        d: &mut [f64],
        dd: &mut [f64],
        call_scratch: &mut [f64],
    ) -> Result<f64, EvalError> {
        let (d_off, dd_off) = (instr.d_offset as usize, instr.dd_offset as usize);
        match instr.op {
            Op::Table(_) | Op::Builtin(_) => self.call::<ORDER>(instr, values, d, dd, call_scratch),
            op => {
                let x = [
                    values[instr.args[0] as usize],
                    values[instr.args[1] as usize],
                    values[instr.args[2] as usize],
                ];
                // `compile` gives every instruction at least 3 partials and 6 second
                // partials, so these conversions of exact-length slices cannot fail.
                let d3: &mut [f64; 3] = (&mut d[d_off..d_off + 3]).try_into().expect("3 partials");
                let dd6: &mut [f64; 6] = (&mut dd[dd_off..dd_off + 6])
                    .try_into()
                    .expect("6 second partials");
                Ok(op.local::<ORDER>(&x, d3, dd6))
            }
        }
    }

    /// A table lookup or builtin call inside the sweep.
    fn call<const ORDER: u8>(
        &self,
        instr: &Instr,
        values: &[f64],
        d: &mut [f64],
        dd: &mut [f64],
        scratch: &mut [f64],
    ) -> Result<f64, EvalError> {
        let args = self.args_of(instr);
        let n = args.len();
        let d = &mut d[instr.d_offset as usize..][..n];
        let dd = &mut dd[instr.dd_offset as usize..][..tri_len(n)];
        let x = &mut scratch[..n];
        for (xi, &a) in x.iter_mut().zip(args) {
            *xi = values[a as usize];
        }
        match instr.op {
            Op::Builtin(k) => {
                let builtin = &self.builtins[k as usize];
                builtin.eval(x, d, dd).map_err(|message| {
                    self.error_at(instr, format!("{}: {message}", builtin.name()))
                })
            }
            Op::Table(k) => self.tables[k as usize]
                .eval(x, ORDER >= FIRST_ORDER, ORDER >= SECOND_ORDER, d, dd)
                .map_err(|message| self.error_at(instr, message)),
            _ => Err(self.error_at(instr, "not a call".to_string())),
        }
    }

    /// Tangents of every slot along `k` directions (slot-major: `tangents[s * k + q]`).
    fn propagate_forward(&self, ws: &mut TapeWorkspace, seeds: Seeds, k: usize) {
        let n_in = self.n_inputs;
        let t = &mut ws.tangents[..self.n_slots * k];
        match seeds {
            Seeds::Given(s) => t[..n_in * k].copy_from_slice(s),
            Seeds::Identity => {
                t[..n_in * k].fill(0.0);
                for i in 0..n_in {
                    t[i * k + i] = 1.0;
                }
            }
        }
        t[n_in * k..(n_in + self.constants.len()) * k].fill(0.0);
        for instr in &self.instrs {
            let o = instr.out as usize;
            let (lo, hi) = t.split_at_mut(o * k);
            let t_out = &mut hi[..k];
            t_out.fill(0.0);
            let args = self.args_of(instr);
            for (j, &a) in args.iter().enumerate() {
                let dj = ws.d[instr.d_offset as usize + j];
                if dj == 0.0 || !self.has_partial(instr, j) {
                    continue;
                }
                let t_arg = &lo[a as usize * k..(a as usize + 1) * k];
                for (x, y) in t_out.iter_mut().zip(t_arg) {
                    *x += dj * y;
                }
            }
        }
    }

    fn propagate_reverse(&self, ws: &mut TapeWorkspace, weights: &[f64], k: usize) {
        ws.adjoints[..self.n_slots * k].fill(0.0);
        for (m, &s) in self.outputs.iter().enumerate() {
            let s = s as usize;
            for q in 0..k {
                ws.adjoints[s * k + q] += weights[m * k + q];
            }
        }
        self.reverse_sweep(ws, k);
    }

    /// Accumulates seeded adjoints (slot-major, `k` directions) down to the inputs.
    fn reverse_sweep(&self, ws: &mut TapeWorkspace, k: usize) {
        let a = &mut ws.adjoints[..self.n_slots * k];
        for instr in self.instrs.iter().rev() {
            let o = instr.out as usize;
            let (lo, hi) = a.split_at_mut(o * k);
            let a_out = &hi[..k];
            if a_out.iter().all(|&v| v == 0.0) {
                continue;
            }
            for (j, &arg) in self.args_of(instr).iter().enumerate() {
                let dj = ws.d[instr.d_offset as usize + j];
                if dj == 0.0 || !self.has_partial(instr, j) {
                    continue;
                }
                let a_arg = &mut lo[arg as usize * k..(arg as usize + 1) * k];
                for (x, y) in a_arg.iter_mut().zip(a_out) {
                    *x += dj * y;
                }
            }
        }
    }

    pub(super) fn check_finite(
        &self,
        ws: &TapeWorkspace,
        results: &[f64],
        stage: Stage,
    ) -> Result<(), EvalError> {
        if results.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(self.diagnose(ws, stage))
        }
    }

    fn error_at(&self, instr: &Instr, message: String) -> EvalError {
        let index = self.instrs.iter().position(|i| std::ptr::eq(i, instr));
        EvalError {
            message,
            span: instr.span,
            instruction: index,
        }
    }

    /// Cold path: finds the first instruction the outputs depend on (through the branches
    /// taken) whose value, or partial, or second partial is not finite.
    pub(super) fn diagnose(&self, ws: &TapeWorkspace, stage: Stage) -> EvalError {
        let mut live = vec![false; self.n_slots];
        for &s in &self.outputs {
            live[s as usize] = true;
        }
        for instr in self.instrs.iter().rev() {
            if !live[instr.out as usize] {
                continue;
            }
            let args = self.args_of(instr);
            for (j, &a) in args.iter().enumerate() {
                // The branch not taken by a select, read from the condition's value (a
                // values-only sweep computes no partials).
                let condition = ws.values[args[0] as usize];
                let untaken = instr.op == Op::Select
                    && ((j == 1 && condition == 0.0)
                        || (j == 2 && condition != 0.0 && !condition.is_nan()));
                if !untaken {
                    live[a as usize] = true;
                }
            }
        }
        for (i, &is_live) in live.iter().enumerate().take(self.n_inputs) {
            if is_live && !ws.values[i].is_finite() {
                let name = self.input_names[i]
                    .as_deref()
                    .map(|n| format!(" ({n})"))
                    .unwrap_or_default();
                return usage_error(format!("input {i}{name} is {}", ws.values[i]));
            }
        }
        for (k, instr) in self.instrs.iter().enumerate() {
            if !live[instr.out as usize] {
                continue;
            }
            let args = self.args_of(instr);
            let x: Vec<f64> = args.iter().map(|&a| ws.values[a as usize]).collect();
            let value_bad = !ws.values[instr.out as usize].is_finite();
            let d = &ws.d[instr.d_offset as usize..][..args.len()];
            let dd = &ws.dd[instr.dd_offset as usize..][..tri_len(args.len())];
            let first_bad = stage != Stage::Value
                && d.iter()
                    .enumerate()
                    .any(|(j, v)| self.has_partial(instr, j) && !v.is_finite());
            let second_bad = stage == Stage::Second && dd.iter().any(|v| !v.is_finite());
            if !(value_bad || first_bad || second_bad) {
                continue;
            }
            let message = match instr.op {
                Op::Table(_) | Op::Builtin(_) => {
                    let what = if value_bad { "value" } else { "derivative" };
                    format!("`{}` gave a non-finite {what}", self.op_name(instr.op))
                }
                op => op.domain_problem(&x, !value_bad),
            };
            return EvalError {
                message,
                span: instr.span,
                instruction: Some(k),
            };
        }
        let what = match stage {
            Stage::Value => "a value",
            Stage::First => "a derivative",
            Stage::Second => "a second derivative",
        };
        usage_error(format!("{what} overflowed to infinity"))
    }
}
