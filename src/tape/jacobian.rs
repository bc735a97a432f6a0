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
//!   multiplied at compile time, so they cost nothing at run time; the two equal partials of a
//!   square (`x * x`, `x * x + c`) are taken as one, doubled;
//! * and, for each of its tangent positions, a list of terms (coefficient, source position).
//!
//! What is the same at every point is done once, when the workspace is made: constant
//! coefficients, and tangent positions whose terms are all constant (`v - w * r` has the
//! constant tangent `(1, -w)`), are seeded and have no step. A position with one term from an
//! input (whose tangent is 1) is that term's coefficient: it is read where the coefficient is,
//! with no step. Coefficients and tangents live in the same buffer as the local partials
//! (after them), so any of them can stand for a tangent position.
//!
//! At run time all of it is one program (`fused.rs`): for every instruction its value and
//! local partials, by the operation's own definition (`Op::local`), and for every materialised
//! slot its coefficients and tangent positions, scheduled together by level. There is no
//! separate sweep: the values of a Jacobian evaluation come from the same program, and
//! [`super::Function::eval`] runs the program's value steps alone.
//!
//! The plan is built from a [`Tape`] and runs on it (taken by reference); the
//! [`super::Function`] owns both.
//!
//! A zero partial or coefficient ends its path even if what lies below is NaN, exactly as the
//! other modes skip contributions through a zero partial (the untaken branch of a `select`).

use super::data::{Instr, Tape};
use super::eval::EvalError;
use super::fused::{term, Program, Step};
use super::op::{Op, FIRST_ORDER, VALUE_ONLY};
use super::sparsity::slot_dependencies;
use std::collections::HashMap;

/// How [`super::Function::jacobian`] computes the dense Jacobian (chosen by
/// [`super::compile`] from the plan's cost estimate; see docs/performance.md for the
/// measurements behind it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianStrategy {
    /// Forward mode restricted to the structural nonzeros of every tangent.
    SparseForward,
    /// Forward mode with one dense tangent direction per input, in one sweep.
    DenseForward,
    /// Reverse mode with one adjoint direction per output, in one sweep.
    Reverse,
}

/// One scalar operation of the coefficient program (built per slot, then turned into steps).
#[derive(Clone, Copy, Debug, PartialEq)]
enum CoefOp {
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
    /// `deps[offsets[s]..offsets[s + 1]]`: the inputs materialised slot `s` depends on (empty
    /// for other slots); the same range of `location` says where its tangent is.
    offsets: Vec<u32>,
    deps: Vec<u32>,
    /// While building: every instruction's value step, each followed by the coefficient and
    /// tangent steps of its slot if it is materialised; the terms of the `TanN` steps.
    steps: Vec<Step>,
    terms: Vec<(u32, u32)>,
    /// Coefficient slots needed after the local partials.
    n_coefficients: usize,
    /// Coefficients that are the same at every point (seeded once per workspace).
    coefficient_seeds: Vec<(u32, f64)>,
    /// Tangent positions that are the same at every point: the inputs' (1) and those whose
    /// terms are all constant (seeded once per workspace).
    tangent_seeds: Vec<(u32, f64)>,
    /// Coefficient operations and tangent terms run per evaluation (after folding).
    n_coef_steps: usize,
    n_terms: usize,
    /// Scalar products plus tangent multiply-adds per evaluation, before folding constants
    /// (the cost estimate of `choose_strategy`).
    n_operations: usize,
    /// Instructions' partial counts summed (cost of one dense direction).
    n_partials: usize,
    /// The dense Jacobian's structural nonzeros: (index in the partials buffer, row-major
    /// dense index); every other dense entry is zero.
    dense_entries: Vec<(u32, u32)>,
    /// Where each compact tangent position lives in the partials buffer, and while building,
    /// the positions that are a coefficient.
    location: Vec<u32>,
    alias: Vec<Option<u32>>,
    /// The run-time program, and the program of its value steps alone (for values without
    /// derivatives).
    program: Program,
    values_program: Program,
}

impl JacobianPlan {
    pub(crate) fn build(tape: &Tape) -> JacobianPlan {
        let deps = slot_dependencies(tape);
        let (materialised, n_partials) = materialised_slots(tape, &deps);
        let mut plan = JacobianPlan::with_tangent_ranges(tape, &deps, &materialised, n_partials);
        // Tangent positions known at compile time (the inputs' are 1).
        let mut known_tangent: Vec<Option<f64>> = vec![None; plan.deps.len()];
        for slot in 0..tape.n_inputs {
            for q in plan.range_of(slot) {
                known_tangent[q] = Some(1.0);
                plan.tangent_seeds.push((q as u32, 1.0));
            }
        }
        let mut elimination = Elimination {
            tape,
            deps: &deps,
            materialised: &materialised,
            next_coef: tape.d_len as u32,
            known_coef: HashMap::new(),
            constant_slots: HashMap::new(),
            coef_ops: Vec::new(),
        };
        for (k, instr) in tape.instrs.iter().enumerate() {
            plan.steps.push(value_step(tape, k));
            let out = instr.out as usize;
            if !materialised[out] || out < tape.n_inputs {
                continue;
            }
            elimination.coef_ops.clear();
            let leaves = elimination.leaves(k, &mut plan.coefficient_seeds);
            let sources = elimination.sources(leaves);
            plan.n_operations += elimination.coef_ops.len();
            for &op in &elimination.coef_ops {
                plan.push_coef_op(op, &mut elimination.known_coef);
            }
            plan.push_tangent_steps(
                out,
                &sources,
                &deps,
                &elimination.known_coef,
                &mut known_tangent,
            );
        }
        plan.n_coefficients = elimination.next_coef as usize - tape.d_len;
        plan.finish(tape);
        plan
    }

    /// A plan with the tangent ranges of the materialised slots (their dependencies) and
    /// nothing else yet.
    fn with_tangent_ranges(
        tape: &Tape,
        deps: &[Vec<u32>],
        materialised: &[bool],
        n_partials: usize,
    ) -> JacobianPlan {
        let n_slots = tape.n_slots;
        let mut offsets = Vec::with_capacity(n_slots + 1);
        let mut flat = Vec::new();
        offsets.push(0u32);
        for s in 0..n_slots {
            if materialised[s] {
                flat.extend_from_slice(&deps[s]);
            }
            offsets.push(flat.len() as u32);
        }
        let n_positions = flat.len();
        JacobianPlan {
            offsets,
            deps: flat,
            n_partials,
            alias: vec![None; n_positions],
            ..JacobianPlan::default()
        }
    }

    /// Places the tangents, then turns the steps into the run-time programs and the dense
    /// entries of the outputs.
    fn finish(&mut self, tape: &Tape) {
        let n_inputs = tape.n_inputs;
        // Tangents live in the partials buffer after the coefficients, except positions that
        // are a coefficient (aliased while building).
        let tangent_base = (tape.d_len + self.n_coefficients) as u32;
        self.location = (0..self.deps.len())
            .map(|q| self.alias[q].unwrap_or(tangent_base + q as u32))
            .collect();
        self.relocate();
        for (row, &slot) in tape.outputs.iter().enumerate() {
            let range = self.range_of(slot as usize);
            for (q, &col) in range.clone().zip(&self.deps[range]) {
                self.dense_entries
                    .push((self.location[q], (row * n_inputs) as u32 + col));
            }
        }
        self.program = Program::schedule(tape, &self.steps, &self.terms);
        let value_steps: Vec<Step> = self.steps.iter().copied().filter(Step::is_value).collect();
        self.values_program = Program::schedule(tape, &value_steps, &[]);
        self.steps = Vec::new();
        self.terms = Vec::new();
    }

    /// Appends the step of one coefficient operation, or folds it if its arguments are known.
    fn push_coef_op(&mut self, op: CoefOp, known: &mut HashMap<u32, f64>) {
        let step = match op {
            // Only sums can have known arguments: a product or a scaling always has a
            // partial that is not constant (constant partials were multiplied at build).
            CoefOp::Add { dst, a, b } => match (known.get(&a), known.get(&b)) {
                (Some(&x), Some(&y)) => {
                    known.insert(dst, x + y);
                    self.coefficient_seeds.push((dst, x + y));
                    return;
                }
                _ => Step::CoefAdd { dst, a, b },
            },
            CoefOp::Mul { dst, a, b, scale } => Step::CoefMul { dst, a, b, scale },
            CoefOp::Scale { dst, a, scale } => Step::CoefScale { dst, a, scale },
        };
        self.n_coef_steps += 1;
        self.steps.push(step);
    }

    /// The steps of every tangent position of materialised slot `out` from its `sources`
    /// (slot, coefficient); positions whose terms are all known are seeded instead.
    fn push_tangent_steps(
        &mut self,
        out: usize,
        sources: &[(usize, u32)],
        deps: &[Vec<u32>],
        known_coef: &HashMap<u32, f64>,
        known_tangent: &mut [Option<f64>],
    ) {
        for (q, input) in deps[out].iter().enumerate() {
            let dst = self.offsets[out] + q as u32;
            let mut terms: Vec<(u32, u32)> = Vec::new();
            for &(slot, coef) in sources {
                if let Ok(p) = deps[slot].binary_search(input) {
                    let position = self.offsets[slot] + p as u32;
                    // A known zero coefficient contributes 0 whatever the tangent: no term.
                    if known_coef.get(&coef) != Some(&0.0) {
                        terms.push((coef, position));
                    }
                }
            }
            self.n_operations += terms.len();
            // The same sum as at run time, in the same order, if every term is known.
            let folded = terms.iter().try_fold(0.0, |acc, &(c, t)| {
                let c = known_coef.get(&c)?;
                let t = known_tangent[t as usize]?;
                Some(acc + term(*c, t))
            });
            if let Some(value) = folded {
                known_tangent[dst as usize] = Some(value);
                self.tangent_seeds.push((dst, value));
                continue;
            }
            // A single term from a tangent that is 1 (an input's): the position is the
            // coefficient itself (up to the sign of a zero), so it is read from there.
            if let [(c, t)] = terms[..] {
                if known_tangent[t as usize] == Some(1.0) {
                    self.alias[dst as usize] = Some(c);
                    continue;
                }
            }
            self.n_terms += terms.len();
            self.steps.push(match terms[..] {
                [(c, t)] => Step::Tan1 { dst, c, t },
                [(c1, t1), (c2, t2)] => Step::Tan2 {
                    dst,
                    c1,
                    t1,
                    c2,
                    t2,
                },
                [(c1, t1), (c2, t2), (c3, t3)] => Step::Tan3 {
                    dst,
                    c: [c1, c2, c3],
                    t: [t1, t2, t3],
                },
                _ => {
                    let start = self.terms.len() as u32;
                    self.terms.extend_from_slice(&terms);
                    Step::TanN {
                        dst,
                        start,
                        end: self.terms.len() as u32,
                    }
                }
            });
        }
    }

    pub(crate) fn deps_of(&self, slot: usize) -> &[u32] {
        &self.deps[self.range_of(slot)]
    }

    pub(crate) fn range_of(&self, slot: usize) -> std::ops::Range<usize> {
        self.offsets[slot] as usize..self.offsets[slot + 1] as usize
    }

    /// Length of the compact tangent array.
    /// Length of the partials buffer the plan needs: the local partials, the coefficients,
    /// then the compact tangents.
    pub(crate) fn buffer_len(&self, tape: &Tape) -> usize {
        tape.d_len + self.n_coefficients + self.deps.len()
    }

    /// Where the tangent of materialised `slot` lives in the partials buffer, position by
    /// position (in the order of its dependencies).
    pub(crate) fn tangent_of(&self, slot: usize) -> &[u32] {
        &self.location[self.range_of(slot)]
    }

    /// Tangent positions to partials-buffer indices in every step (`location`).
    fn relocate(&mut self) {
        let at = |q: u32| self.location[q as usize];
        for step in &mut self.steps {
            match step {
                Step::Tan1 { dst, t, .. } => {
                    *dst = at(*dst);
                    *t = at(*t);
                }
                Step::Tan2 { dst, t1, t2, .. } => {
                    *dst = at(*dst);
                    *t1 = at(*t1);
                    *t2 = at(*t2);
                }
                Step::Tan3 { dst, t, .. } => {
                    *dst = at(*dst);
                    for tj in t {
                        *tj = at(*tj);
                    }
                }
                Step::TanN { dst, .. } => *dst = at(*dst),
                _ => {}
            }
        }
        for (_, t) in &mut self.terms {
            *t = self.location[*t as usize];
        }
        for (q, _) in &mut self.tangent_seeds {
            *q = self.location[*q as usize];
        }
    }

    /// (scalar coefficient operations, tangent terms) per evaluation.
    pub(crate) fn size(&self) -> (usize, usize) {
        (self.n_coef_steps, self.n_terms)
    }

    /// (steps, dispatches) of the run-time program.
    pub(crate) fn program_size(&self) -> (usize, usize) {
        self.program.size()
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

    /// Writes what is the same at every point into the partials buffer: the constant
    /// coefficients and tangent positions (the inputs' among them).
    pub(crate) fn seed(&self, buf: &mut [f64]) {
        for &(index, value) in self.coefficient_seeds.iter().chain(&self.tangent_seeds) {
            buf[index as usize] = value;
        }
    }

    /// The dense row-major Jacobian from the output tangents in the partials buffer; returns
    /// whether every entry is finite (checked in the same pass, with no branch and no chain
    /// of floating-point additions).
    pub(crate) fn dense(&self, d: &[f64], jacobian: &mut [f64]) -> bool {
        jacobian.fill(0.0);
        let mut finite = true;
        for &(at, entry) in &self.dense_entries {
            let v = d[at as usize];
            jacobian[entry as usize] = v;
            finite &= v.is_finite();
        }
        finite
    }

    /// Runs the program (see `fused.rs`): values into `values`, local partials, coefficients
    /// and tangents into `d`.
    pub(crate) fn run(
        &self,
        tape: &Tape,
        values: &mut [f64],
        d: &mut [f64],
        dd: &mut [f64],
        scratch: &mut [f64],
    ) -> Result<(), EvalError> {
        self.program
            .run::<FIRST_ORDER>(tape, values, d, dd, scratch)
    }

    /// Runs the value steps only, without partials.
    pub(crate) fn run_values(
        &self,
        tape: &Tape,
        values: &mut [f64],
        d: &mut [f64],
        dd: &mut [f64],
        scratch: &mut [f64],
    ) -> Result<(), EvalError> {
        self.values_program
            .run::<VALUE_ONLY>(tape, values, d, dd, scratch)
    }
}

/// Which slots get a tangent (inputs, outputs, and slots used more than once through a
/// nonzero partial, among those that depend on an input), and the number of partials of all
/// instructions together.
fn materialised_slots(tape: &Tape, deps: &[Vec<u32>]) -> (Vec<bool>, usize) {
    let n_slots = tape.n_slots;
    // Uses through nonzero partials (a square `x * x` uses `x` once: see `is_square`).
    let mut uses = vec![0usize; n_slots];
    let mut n_partials = 0;
    for instr in &tape.instrs {
        for (j, &a) in tape.args_of(instr).iter().enumerate() {
            if tape.has_partial(instr, j) {
                n_partials += 1;
                if !(j == 1 && is_square(tape, instr)) {
                    uses[a as usize] += 1;
                }
            }
        }
    }
    let mut is_output = vec![false; n_slots];
    for &s in &tape.outputs {
        is_output[s as usize] = true;
    }
    let materialised = (0..n_slots)
        .map(|s| !deps[s].is_empty() && (s < tape.n_inputs || is_output[s] || uses[s] > 1))
        .collect();
    (materialised, n_partials)
}

/// The value of `slot` if it is a constant's.
fn constant_of(tape: &Tape, slot: u32) -> Option<f64> {
    let (slot, n_inputs) = (slot as usize, tape.n_inputs);
    let first_instr_slot = tape.n_slots - tape.instrs.len();
    (slot >= n_inputs && slot < first_instr_slot).then(|| tape.constants[slot - n_inputs])
}

/// Partial `j` of `node` if it is the same at every point: a unit one, or a product or
/// quotient by a constant (computed exactly as the evaluator computes it).
fn constant_partial(tape: &Tape, node: &Instr, j: usize) -> Option<f64> {
    if let Some(unit) = node.op.unit_partial(j) {
        return Some(unit);
    }
    let args = tape.args_of(node);
    match (node.op, j) {
        (Op::Mul | Op::MulAdd | Op::MulSub, 0) => constant_of(tape, args[1]),
        (Op::Mul | Op::MulAdd | Op::MulSub, 1) => constant_of(tape, args[0]),
        (Op::Div, 0) => constant_of(tape, args[1]).map(|c| 1.0 / c),
        _ => None,
    }
}

/// The elimination of single-use slots while the plan is built: the coefficient buffer
/// entries handed out so far and what is known of them, and the coefficient operations of the
/// materialised slot being planned.
struct Elimination<'a> {
    tape: &'a Tape,
    deps: &'a [Vec<u32>],
    materialised: &'a [bool],
    /// The next free coefficient entry of the partials buffer.
    next_coef: u32,
    /// Coefficients known at compile time, by partials-buffer index.
    known_coef: HashMap<u32, f64>,
    /// The entry of each constant coefficient (by its bits), seeded once.
    constant_slots: HashMap<u64, u32>,
    /// The coefficient operations of the current materialised slot, in order.
    coef_ops: Vec<CoefOp>,
}

impl Elimination<'_> {
    fn new_coef(&mut self) -> u32 {
        let dst = self.next_coef;
        self.next_coef += 1;
        dst
    }

    /// The leaves (source slot, coefficient entry) of the tree of eliminated slots under the
    /// output of instruction `k`, in the order the walk reaches them; constant coefficients
    /// new to the plan are appended to `coefficient_seeds`.
    fn leaves(&mut self, k: usize, coefficient_seeds: &mut Vec<(u32, f64)>) -> Vec<(usize, u32)> {
        let tape = self.tape;
        let first_instr_slot = tape.n_slots - tape.instrs.len();
        let mut leaves: Vec<(usize, u32)> = Vec::new();
        let mut stack: Vec<(usize, Coef)> = vec![(k, Coef::Const(1.0))];
        while let Some((instr_index, parent)) = stack.pop() {
            let node = &tape.instrs[instr_index];
            let square = is_square(tape, node);
            for (j, &a) in tape.args_of(node).iter().enumerate() {
                let a = a as usize;
                if !tape.has_partial(node, j) || self.deps[a].is_empty() || (square && j == 1) {
                    continue;
                }
                // The two equal partials of a square as one, doubled: `2 (p x)` is
                // `p x + p x` exactly, so this is the sum the two paths would give.
                let parent = match parent {
                    _ if !(square && j == 0) => parent,
                    Coef::Const(v) => Coef::Const(2.0 * v),
                    Coef::Buf { index, scale } => Coef::Buf {
                        index,
                        scale: 2.0 * scale,
                    },
                };
                let coef = self.chain(parent, node, j);
                if self.materialised[a] {
                    let index = self.coefficient_entry(coef, coefficient_seeds);
                    leaves.push((a, index));
                } else {
                    stack.push((a - first_instr_slot, coef));
                }
            }
        }
        leaves
    }

    /// The coefficient of the path `parent` continued through partial `j` of `node`.
    fn chain(&mut self, parent: Coef, node: &Instr, j: usize) -> Coef {
        let partial = node.d_offset + j as u32;
        let coef = match (constant_partial(self.tape, node, j), parent) {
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
                let dst = self.new_coef();
                self.coef_ops.push(CoefOp::Mul {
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
        match coef {
            Coef::Buf { scale: 0.0, .. } => Coef::Const(0.0),
            other => other,
        }
    }

    /// The partials-buffer entry holding `coef` at a leaf: one seeded entry per constant
    /// value, the entry itself when unscaled, else a new scaled entry.
    fn coefficient_entry(&mut self, coef: Coef, coefficient_seeds: &mut Vec<(u32, f64)>) -> u32 {
        match coef {
            Coef::Const(v) => {
                if let Some(&dst) = self.constant_slots.get(&v.to_bits()) {
                    return dst;
                }
                let dst = self.new_coef();
                self.constant_slots.insert(v.to_bits(), dst);
                coefficient_seeds.push((dst, v));
                self.known_coef.insert(dst, v);
                dst
            }
            Coef::Buf { index, scale: 1.0 } => index,
            Coef::Buf { index, scale } => {
                let dst = self.new_coef();
                self.coef_ops.push(CoefOp::Scale {
                    dst,
                    a: index,
                    scale,
                });
                dst
            }
        }
    }

    /// One coefficient per source slot: the leaves sorted by slot, those of one slot summed.
    fn sources(&mut self, mut leaves: Vec<(usize, u32)>) -> Vec<(usize, u32)> {
        leaves.sort_by_key(|&(slot, _)| slot);
        let mut sources: Vec<(usize, u32)> = Vec::new();
        for (slot, coef) in leaves {
            match sources.last_mut() {
                Some((last, c)) if *last == slot => {
                    let dst = self.new_coef();
                    self.coef_ops.push(CoefOp::Add {
                        dst,
                        a: *c,
                        b: coef,
                    });
                    *c = dst;
                }
                _ => sources.push((slot, coef)),
            }
        }
        sources
    }
}

/// Whether `instr` multiplies a slot by itself (`x * x`, `x * x + c`, `x * x - c`): its
/// partials with respect to its first two arguments are both `x`, so the Jacobian plan takes
/// them as one partial, doubled.
fn is_square(tape: &Tape, instr: &Instr) -> bool {
    let args = tape.args_of(instr);
    matches!(instr.op, Op::Mul | Op::MulAdd | Op::MulSub) && args[0] == args[1]
}

/// The value step of instruction `k`: its own kind for the frequent pure operations.
fn value_step(tape: &Tape, k: usize) -> Step {
    let instr = &tape.instrs[k];
    let (out, d, a) = (instr.out, instr.d_offset, instr.args);
    match instr.op {
        Op::Mul => Step::Mul {
            out,
            a: a[0],
            b: a[1],
            d,
        },
        Op::MulAdd => Step::MulAdd {
            out,
            a: a[0],
            b: a[1],
            c: a[2],
            d,
        },
        Op::MulSub => Step::MulSub {
            out,
            a: a[0],
            b: a[1],
            c: a[2],
            d,
        },
        Op::Add => Step::Add {
            out,
            a: a[0],
            b: a[1],
            d,
        },
        Op::Sub => Step::Sub {
            out,
            a: a[0],
            b: a[1],
            d,
        },
        Op::Div => Step::Div {
            out,
            a: a[0],
            b: a[1],
            d,
        },
        Op::Neg => Step::Neg { out, a: a[0], d },
        Op::Sqrt => Step::Sqrt { out, a: a[0], d },
        Op::Exp => Step::Exp { out, a: a[0], d },
        Op::Sin => Step::Sin { out, a: a[0], d },
        Op::Cos => Step::Cos { out, a: a[0], d },
        Op::Select => Step::Select {
            out,
            a: a[0],
            b: a[1],
            c: a[2],
            d,
        },
        Op::Powi(2) => Step::Square { out, a: a[0], d },
        Op::Powi(3) => Step::Cube { out, a: a[0], d },
        _ => Step::Other { instr: k as u32 },
    }
}
