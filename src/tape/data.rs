//! The flat tape as data, the bottom layer of `tape/`: [`Instr`] and [`Tape`] (instructions,
//! constants, outputs, tables, builtins, names) and the questions answered from them alone
//! (arguments, names of operations, structural partials). Nothing here evaluates or plans;
//! `compile.rs` makes a tape, everything else reads it.
//!
//! Work-vector layout: slots `0..n_inputs` are the inputs (all of them, used or not, so that
//! the tape's input vector is the graph's), then the live constants, then one slot per
//! instruction in order. Every instruction writes its own slot (single assignment), so an
//! instruction's arguments always sit in lower slots.
//!
//! Each instruction also owns a range of the local-partials buffer (one entry per argument)
//! and of the second-partials buffer (a lower triangle per instruction), so that evaluation
//! stores local derivatives once and every propagation mode reuses them.

use super::builtin::Builtin;
use super::op::Op;
use super::table::Table;
use crate::diag::Span;
use std::sync::Arc;

/// One instruction: `slot[out] = op(slot[args...])`.
#[derive(Clone, Debug, PartialEq)]
pub struct Instr {
    pub op: Op,
    /// The argument slots (`n_args` of them; builtins with more than 3 arguments keep theirs
    /// in the tape's `call_args`, and this holds `[offset, n, 0]`).
    pub(crate) args: [u32; 3],
    pub(crate) n_args: u32,
    pub out: u32,
    /// Offsets of this instruction's first and second partials in the workspace buffers.
    pub(crate) d_offset: u32,
    pub(crate) dd_offset: u32,
    pub span: Option<Span>,
}

/// A compiled tape: the instructions over a work vector, the constants, the outputs' slots,
/// the tables and builtins the instructions call, and the names of inputs and outputs. Plain
/// data: the Jacobian plan and the evaluation take it by reference, and a
/// [`super::Function`] owns it with its plan.
#[derive(Clone, Debug)]
pub struct Tape {
    pub(crate) n_inputs: usize,
    pub(crate) n_slots: usize,
    /// Constants in slots `n_inputs..n_inputs + constants.len()`.
    pub(crate) constants: Vec<f64>,
    pub(crate) instrs: Vec<Instr>,
    pub(crate) call_args: Vec<u32>,
    /// The slot of each output.
    pub(crate) outputs: Vec<u32>,
    pub(crate) tables: Vec<Arc<Table>>,
    pub(crate) builtins: Vec<Arc<dyn Builtin>>,
    pub(crate) input_names: Vec<Option<String>>,
    pub(crate) output_names: Vec<Option<String>>,
    pub(crate) d_len: usize,
    pub(crate) dd_len: usize,
    /// The widest builtin call or table lookup (scratch size).
    pub(crate) max_call_args: usize,
    /// A hash of what a workspace is made from (slots, constants, instructions, outputs): a
    /// workspace seeds constants, coefficients and tangents once, so it must be used with the
    /// tape it was made for, or an identical one.
    pub(crate) fingerprint: u64,
}

impl Tape {
    /// The knots of every table looked up directly at input `input` (a thrust table in `t`):
    /// where the tape's derivatives may jump, so an integrator should end a step there.
    /// Sorted, without repeats.
    pub fn knots_of_input(&self, input: usize) -> Vec<f64> {
        let mut knots: Vec<f64> = self
            .instrs
            .iter()
            .filter_map(|i| match i.op {
                Op::Table(k) if i.n_args >= 1 && i.args[0] as usize == input => {
                    self.tables.get(k as usize)
                }
                _ => None,
            })
            .flat_map(|t| t.axis(0).iter().copied())
            .collect();
        knots.sort_by(f64::total_cmp);
        knots.dedup();
        knots
    }

    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    pub fn n_instructions(&self) -> usize {
        self.instrs.len()
    }

    pub fn n_constants(&self) -> usize {
        self.constants.len()
    }

    pub fn instructions(&self) -> &[Instr] {
        &self.instrs
    }

    /// The argument slots of an instruction.
    #[inline]
    pub fn args_of<'a>(&'a self, instr: &'a Instr) -> &'a [u32] {
        if matches!(instr.op, Op::Builtin(_)) && instr.n_args > 3 {
            let (start, n) = (instr.args[0] as usize, instr.args[1] as usize);
            &self.call_args[start..start + n]
        } else {
            &instr.args[..instr.n_args as usize]
        }
    }

    /// The name an op has in printouts and errors (tables and builtins by their own names).
    pub fn op_name(&self, op: Op) -> String {
        op.name_in(&self.tables, &self.builtins)
    }

    /// Whether the partial of `instr` with respect to its argument `arg` can be nonzero.
    pub(crate) fn has_partial(&self, instr: &Instr, arg: usize) -> bool {
        instr.op.has_partial(arg)
    }

    /// Whether second partial (i, j), i >= j, of `instr` can be nonzero.
    pub(crate) fn has_second_partial(&self, instr: &Instr, i: usize, j: usize) -> bool {
        match instr.op {
            Op::Table(k) => self
                .tables
                .get(k as usize)
                .is_none_or(|t| t.has_second_partial(i, j)),
            op => op.has_second_partial(i, j),
        }
    }
}
