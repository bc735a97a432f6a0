//! The fast path for "values + Jacobian with respect to all inputs" (the integrator's hot
//! loop): forward mode in which each tangent holds only its structural nonzeros, with the
//! single-use intermediates eliminated.
//!
//! At compile time:
//! * every slot gets its dependency set (sorted input indices);
//! * a slot is *materialised* (gets a tangent) if it is an input, an output, or used more than
//!   once; a slot used exactly once is *eliminated*: its consumer multiplies the local partials
//!   along the chain instead (vertex elimination, as a hand-written Jacobian does: the
//!   derivative of `rho0 * exp(-(|r| - Re) / H)` is one scalar times the gradient of `|r|`,
//!   not five vector operations);
//! * each materialised slot becomes a few entries of a coefficient program (products of local
//!   partials along its tree of eliminated slots, sums where two paths reach the same source);
//!   partials that are constant (`add`, `sub`, `neg`, a product or quotient by a constant) are
//!   multiplied at compile time, so they cost nothing at run time
//!   and, for each of its tangent positions, a list of terms (coefficient, source position).
//!
//! At run time this is two flat loops — scalar products, then one dot product per tangent
//! position — with no search, no zero filling and no dispatch per vector operation.
//! Coefficients live in the same buffer as the local partials (after them).
//!
//! A zero partial or coefficient ends its path even if what lies below is NaN, exactly as the
//! other modes skip contributions through a zero partial (the untaken branch of a `select`).

use super::compile::{JacobianStrategy, Tape};
use super::op::Op;
use super::sparsity::slot_dependencies;
use std::collections::HashMap;

/// One scalar operation of the coefficient program.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum CoefOp {
    /// `buf[dst] = buf[a] * buf[b] * scale` (0 if either is 0).
    Mul {
        dst: u32,
        a: u32,
        b: u32,
        scale: f64,
    },
    /// `buf[dst] = buf[a] * scale` (0 if `buf[a]` is 0).
    Scale { dst: u32, a: u32, scale: f64 },
    /// `buf[dst] = buf[a] + buf[b]`.
    Add { dst: u32, a: u32, b: u32 },
}

/// The coefficient of a path from a materialised slot down its tree of eliminated slots.
#[derive(Clone, Copy, Debug)]
enum Coef {
    /// A compile-time constant: only constant partials (unit, or by a constant) so far.
    Const(f64),
    /// `buf[index] * scale`.
    Buf { index: u32, scale: f64 },
}

#[derive(Clone, Debug, Default)]
pub(crate) struct JacobianPlan {
    /// `deps[offsets[s]..offsets[s + 1]]`: the inputs materialised slot `s` depends on; the
    /// same range of the compact tangent array holds its tangent (empty for other slots).
    offsets: Vec<u32>,
    deps: Vec<u32>,
    /// The coefficient program, run once after the local partials are known.
    coef_ops: Vec<CoefOp>,
    /// For every tangent position after the inputs', in order, the terms
    /// `terms[term_ends[p - 1]..term_ends[p]]`: (coefficient in `buf`, tangent position).
    terms: Vec<(u32, u32)>,
    term_ends: Vec<u32>,
    /// Coefficient slots needed after the local partials.
    n_coefficients: usize,
    /// Coefficient slots holding compile-time constants (seeded once per workspace).
    constant_coefficients: Vec<(u32, f64)>,
    /// Scalar products plus tangent multiply-adds per evaluation (cost estimate).
    n_operations: usize,
    /// Instructions' partial counts summed (cost of one dense direction).
    n_partials: usize,
    /// Dense Jacobian (row-major) from the output tangents: for every dense entry, the
    /// tangent position it copies (structural zeros copy the always-zero position after the
    /// tangents), so the scatter is one sequential loop with no branch.
    dense_gather: Vec<u32>,
}

impl JacobianPlan {
    pub(crate) fn build(tape: &Tape) -> JacobianPlan {
        let deps = slot_dependencies(tape);
        let n_slots = tape.n_slots;
        let first_instr_slot = n_slots - tape.instrs.len();
        // Uses through nonzero partials.
        let mut uses = vec![0usize; n_slots];
        let mut n_partials = 0;
        for instr in &tape.instrs {
            for (j, &a) in tape.args_of(instr).iter().enumerate() {
                if tape.has_partial(instr, j) {
                    uses[a as usize] += 1;
                    n_partials += 1;
                }
            }
        }
        let mut is_output = vec![false; n_slots];
        for &s in &tape.outputs {
            is_output[s as usize] = true;
        }
        let materialised: Vec<bool> = (0..n_slots)
            .map(|s| !deps[s].is_empty() && (s < tape.n_inputs || is_output[s] || uses[s] > 1))
            .collect();
        let mut offsets = Vec::with_capacity(n_slots + 1);
        let mut flat = Vec::new();
        offsets.push(0u32);
        for s in 0..n_slots {
            if materialised[s] {
                flat.extend_from_slice(&deps[s]);
            }
            offsets.push(flat.len() as u32);
        }
        let mut plan = JacobianPlan {
            offsets,
            deps: flat,
            n_partials,
            ..JacobianPlan::default()
        };
        let n_inputs = tape.n_inputs;
        let constant_of = |slot: u32| -> Option<f64> {
            let slot = slot as usize;
            (slot >= n_inputs && slot < first_instr_slot).then(|| tape.constants[slot - n_inputs])
        };
        // Partials that are the same at every point: unit ones, and products or quotients by
        // a constant (computed exactly as the evaluator computes them).
        let constant_partial = |node: &super::compile::Instr, j: usize| -> Option<f64> {
            if let Some(unit) = node.op.unit_partial(j) {
                return Some(unit);
            }
            let args = tape.args_of(node);
            match (node.op, j) {
                (Op::Mul | Op::MulAdd | Op::MulSub, 0) => constant_of(args[1]),
                (Op::Mul | Op::MulAdd | Op::MulSub, 1) => constant_of(args[0]),
                (Op::Div, 0) => constant_of(args[1]).map(|c| 1.0 / c),
                _ => None,
            }
        };
        let mut next_coef = tape.d_len as u32;
        let mut constant_slots: HashMap<u64, u32> = HashMap::new();
        for (k, instr) in tape.instrs.iter().enumerate() {
            let out = instr.out as usize;
            if !materialised[out] || out < tape.n_inputs {
                continue;
            }
            // Leaves (source slot, coefficient) of the tree of eliminated slots under `out`.
            let mut leaves: Vec<(usize, u32)> = Vec::new();
            let mut stack: Vec<(usize, Coef)> = vec![(k, Coef::Const(1.0))];
            while let Some((instr_index, parent)) = stack.pop() {
                let node = &tape.instrs[instr_index];
                for (j, &a) in tape.args_of(node).iter().enumerate() {
                    let a = a as usize;
                    if !tape.has_partial(node, j) || deps[a].is_empty() {
                        continue;
                    }
                    let partial = node.d_offset + j as u32;
                    let coef = match (constant_partial(node, j), parent) {
                        (Some(c), Coef::Const(v)) => Coef::Const(v * c),
                        (Some(c), Coef::Buf { index, scale }) => Coef::Buf {
                            index,
                            scale: scale * c,
                        },
                        (None, Coef::Const(0.0)) => Coef::Const(0.0),
                        (None, Coef::Const(v)) => Coef::Buf {
                            index: partial,
                            scale: v,
                        },
                        (None, Coef::Buf { index, scale }) => {
                            let dst = next_coef;
                            next_coef += 1;
                            plan.coef_ops.push(CoefOp::Mul {
                                dst,
                                a: index,
                                b: partial,
                                scale,
                            });
                            Coef::Buf {
                                index: dst,
                                scale: 1.0,
                            }
                        }
                    };
                    let coef = match coef {
                        Coef::Buf { scale: 0.0, .. } => Coef::Const(0.0),
                        other => other,
                    };
                    if materialised[a] {
                        let index = match coef {
                            Coef::Const(v) => {
                                *constant_slots.entry(v.to_bits()).or_insert_with(|| {
                                    let dst = next_coef;
                                    next_coef += 1;
                                    plan.constant_coefficients.push((dst, v));
                                    dst
                                })
                            }
                            Coef::Buf { index, scale: 1.0 } => index,
                            Coef::Buf { index, scale } => {
                                let dst = next_coef;
                                next_coef += 1;
                                plan.coef_ops.push(CoefOp::Scale {
                                    dst,
                                    a: index,
                                    scale,
                                });
                                dst
                            }
                        };
                        leaves.push((a, index));
                    } else {
                        stack.push((a - first_instr_slot, coef));
                    }
                }
            }
            // One coefficient per source slot.
            leaves.sort_by_key(|&(slot, _)| slot);
            let mut sources: Vec<(usize, u32)> = Vec::new();
            for (slot, coef) in leaves {
                match sources.last_mut() {
                    Some((last, c)) if *last == slot => {
                        let dst = next_coef;
                        next_coef += 1;
                        plan.coef_ops.push(CoefOp::Add {
                            dst,
                            a: *c,
                            b: coef,
                        });
                        *c = dst;
                    }
                    _ => sources.push((slot, coef)),
                }
            }
            plan.emit_terms(out, &sources, &deps);
        }
        let zero_position = plan.deps.len() as u32;
        for &slot in &tape.outputs {
            let range = plan.range_of(slot as usize);
            let cols = &plan.deps[range.clone()];
            for col in 0..n_inputs {
                plan.dense_gather
                    .push(match cols.binary_search(&(col as u32)) {
                        Ok(q) => (range.start + q) as u32,
                        Err(_) => zero_position,
                    });
            }
        }
        plan.n_coefficients = next_coef as usize - tape.d_len;
        plan.n_operations = plan.coef_ops.len() + plan.terms.len();
        plan
    }

    /// The terms of every tangent position of materialised slot `out` from its `sources`
    /// (slot, coefficient).
    fn emit_terms(&mut self, out: usize, sources: &[(usize, u32)], deps: &[Vec<u32>]) {
        for input in &deps[out] {
            for &(slot, coef) in sources {
                if let Ok(q) = deps[slot].binary_search(input) {
                    self.terms
                        .push((coef, (self.offsets[slot] as usize + q) as u32));
                }
            }
            self.term_ends.push(self.terms.len() as u32);
        }
    }

    pub(crate) fn deps_of(&self, slot: usize) -> &[u32] {
        &self.deps[self.range_of(slot)]
    }

    pub(crate) fn range_of(&self, slot: usize) -> std::ops::Range<usize> {
        self.offsets[slot] as usize..self.offsets[slot + 1] as usize
    }

    /// Length of the compact tangent array: the tangents, then one position that stays 0.
    pub(crate) fn n_tangents(&self) -> usize {
        self.deps.len() + 1
    }

    /// (scalar coefficient operations, tangent terms) per evaluation.
    pub(crate) fn size(&self) -> (usize, usize) {
        (self.coef_ops.len(), self.terms.len())
    }

    pub(crate) fn n_coefficients(&self) -> usize {
        self.n_coefficients
    }

    /// Cost model: operations of this plan against one reverse sweep per output (each a
    /// multiply-add per partial). See docs/performance.md for the measurements.
    pub(crate) fn choose_strategy(&self, tape: &Tape) -> JacobianStrategy {
        let reverse = self.n_partials * tape.outputs.len().max(1);
        if 2 * reverse < self.n_operations {
            JacobianStrategy::Reverse
        } else {
            JacobianStrategy::SparseForward
        }
    }

    /// The dense row-major Jacobian from the output tangents; returns whether every entry is
    /// finite (checked in the same pass: `v * 0` is 0 for finite `v`, NaN otherwise).
    pub(crate) fn gather_dense(&self, tan: &[f64], jacobian: &mut [f64]) -> bool {
        let mut check = 0.0;
        for (entry, &pos) in jacobian.iter_mut().zip(&self.dense_gather) {
            let v = tan[pos as usize];
            *entry = v;
            check += v * 0.0;
        }
        check == 0.0
    }

    /// Writes the constant coefficients into the partials buffer.
    pub(crate) fn seed_coefficients(&self, buf: &mut [f64]) {
        for &(index, value) in &self.constant_coefficients {
            buf[index as usize] = value;
        }
    }

    /// Seeds the compact tangents of the inputs (each depends on itself only, with tangent 1).
    pub(crate) fn seed(&self, n_inputs: usize, tan: &mut [f64]) {
        for slot in 0..n_inputs {
            for v in &mut tan[self.range_of(slot)] {
                *v = 1.0;
            }
        }
    }

    /// Runs the plan; `buf` holds the local partials followed by room for the coefficients,
    /// `tan` the compact tangents (inputs seeded).
    #[inline]
    pub(crate) fn propagate(&self, buf: &mut [f64], tan: &mut [f64]) {
        for op in &self.coef_ops {
            match *op {
                CoefOp::Mul { dst, a, b, scale } => {
                    let (x, y) = (buf[a as usize], buf[b as usize]);
                    // Branch-free "0 if either is 0": the pattern of zeros varies per call.
                    let product = x * y * scale;
                    buf[dst as usize] = if x == 0.0 || y == 0.0 { 0.0 } else { product };
                }
                CoefOp::Scale { dst, a, scale } => {
                    let x = buf[a as usize];
                    buf[dst as usize] = if x == 0.0 { 0.0 } else { x * scale };
                }
                CoefOp::Add { dst, a, b } => buf[dst as usize] = buf[a as usize] + buf[b as usize],
            }
        }
        // Tangent positions are computed in order, each from earlier ones only. One flat loop
        // over the terms; the running sum is stored after every term (the last store of a
        // position is its value), so no branch depends on how many terms a position has.
        let first = self.deps.len() - self.term_ends.len();
        let mut acc = 0.0;
        let mut position = 0usize;
        let mut next_end = self.term_ends.first().copied().unwrap_or(0) as usize;
        for (t, &(coef, pos)) in self.terms.iter().enumerate() {
            let c = buf[coef as usize];
            let contribution = c * tan[pos as usize];
            acc += if c != 0.0 { contribution } else { 0.0 };
            tan[first + position] = acc;
            if t + 1 == next_end {
                acc = 0.0;
                position += 1;
                next_end = self.term_ends.get(position).copied().unwrap_or(0) as usize;
            }
        }
    }
}
