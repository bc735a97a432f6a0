//! Compilation of a graph and a choice of outputs into a flat [`Tape`]: the live nodes only
//! (dead code removed), in a topological order (by depth, then by operation), as
//! instructions over a work vector.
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
use super::graph::{Graph, GraphError, Node, NodeId, NodeKind};
use super::jacobian::JacobianPlan;
use super::op::{tri_len, Op};
use super::table::Table;
use crate::diag::Span;
use std::collections::HashMap;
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

/// How [`Tape::jacobian`] computes the dense Jacobian (chosen by [`compile`] from a cost
/// estimate; see docs/performance.md for the measurements behind it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianStrategy {
    /// Forward mode restricted to the structural nonzeros of every tangent.
    SparseForward,
    /// Forward mode with one dense tangent direction per input, in one sweep.
    DenseForward,
    /// Reverse mode with one adjoint direction per output, in one sweep.
    Reverse,
}

/// A compiled tape. Evaluate it with a [`super::TapeWorkspace`].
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
    pub(crate) jacobian_plan: JacobianPlan,
    pub(crate) strategy: JacobianStrategy,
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

    /// Names the outputs (for printouts); extra names are ignored.
    pub fn with_output_names(mut self, names: &[&str]) -> Tape {
        for (slot, name) in self.output_names.iter_mut().zip(names) {
            *slot = Some(name.to_string());
        }
        self
    }

    /// Size of the sparse-forward Jacobian plan: (scalar coefficient products and sums,
    /// tangent multiply-adds) per evaluation.
    pub fn jacobian_plan_size(&self) -> (usize, usize) {
        self.jacobian_plan.size()
    }

    /// Size of the program that runs the sparse-forward Jacobian (values, partials,
    /// coefficients and tangents): (steps, dispatches per evaluation; a dispatch runs up to 4
    /// steps of one kind, see `fused.rs`).
    pub fn jacobian_program_size(&self) -> (usize, usize) {
        self.jacobian_plan.program_size()
    }

    pub fn jacobian_strategy(&self) -> JacobianStrategy {
        self.strategy
    }

    /// Overrides the strategy chosen by `compile` (benchmarks compare them).
    pub fn set_jacobian_strategy(&mut self, strategy: JacobianStrategy) {
        self.strategy = strategy;
    }

    /// The name an op has in printouts and errors (tables and builtins by their own names).
    pub fn op_name(&self, op: Op) -> String {
        match op {
            Op::Table(k) => self
                .tables
                .get(k as usize)
                .map_or(op.name(), |t| t.name().to_string()),
            Op::Builtin(k) => self
                .builtins
                .get(k as usize)
                .map_or(op.name(), |b| b.name().to_string()),
            _ => op.name(),
        }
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

/// Compiles `outputs` of `graph` into a tape.
pub fn compile(graph: &Graph, outputs: &[NodeId]) -> Result<Tape, GraphError> {
    let n_nodes = graph.n_nodes();
    if let Some(bad) = outputs.iter().find(|o| o.index() >= n_nodes) {
        return Err(GraphError::UnknownNode(bad.0));
    }
    // Liveness: node ids are a topological order, so one backward pass suffices.
    let mut live = vec![false; n_nodes];
    for o in outputs {
        live[o.index()] = true;
    }
    for id in (0..n_nodes).rev() {
        if live[id] {
            if let Some(node) = graph.node(NodeId(id as u32)) {
                for a in &node.args {
                    live[a.index()] = true;
                }
            }
        }
    }
    let fused = fuse_multiply_adds(graph, &mut live, outputs);
    let n_inputs = graph.n_inputs();
    let mut slot_of = vec![u32::MAX; n_nodes];
    let mut constants = Vec::new();
    let mut op_nodes = Vec::new();
    for id in 0..n_nodes {
        let Some(node) = graph.node(NodeId(id as u32)) else {
            continue;
        };
        match node.kind {
            NodeKind::Input(k) => slot_of[id] = k,
            NodeKind::Constant(v) if live[id] => {
                slot_of[id] = (n_inputs + constants.len()) as u32;
                constants.push(v);
            }
            NodeKind::Op(_) if live[id] => op_nodes.push(id),
            _ => {}
        }
    }
    // Schedule by depth, then by operation: every instruction still follows its arguments,
    // and runs of the same operation keep the evaluator's dispatch branch predictable (on
    // the Delta III right-hand side this alone is worth about a third of the sweep's time).
    let mut level = vec![0u32; n_nodes];
    let effective = |id: usize| -> Option<(Op, Vec<NodeId>)> {
        if let Some(f) = fused.get(&id) {
            return Some(f.clone());
        }
        match graph.node(NodeId(id as u32)) {
            Some(Node {
                kind: NodeKind::Op(op),
                args,
                ..
            }) => Some((*op, args.clone())),
            _ => None,
        }
    };
    let mut effective_ops: Vec<(usize, Op, Vec<NodeId>)> = Vec::with_capacity(op_nodes.len());
    for &id in &op_nodes {
        if let Some((op, args)) = effective(id) {
            level[id] = 1 + args.iter().map(|a| level[a.index()]).max().unwrap_or(0);
            effective_ops.push((id, op, args));
        }
    }
    effective_ops.sort_by_key(|(id, op, _)| (level[*id], *op, *id));
    let first_instr_slot = n_inputs + constants.len();
    let mut instrs = Vec::with_capacity(effective_ops.len());
    let mut call_args = Vec::new();
    let (mut d_len, mut dd_len, mut max_call_args) = (0usize, 0usize, 0usize);
    for (k, (id, op, node_args)) in effective_ops.iter().enumerate() {
        let (id, op) = (*id, *op);
        let out = (first_instr_slot + k) as u32;
        slot_of[id] = out;
        let span = graph.node(NodeId(id as u32)).and_then(|n| n.span);
        let arg_slots: Vec<u32> = node_args.iter().map(|a| slot_of[a.index()]).collect();
        let n = arg_slots.len();
        let mut args = [0u32; 3];
        if n > 3 {
            args = [call_args.len() as u32, n as u32, 0];
            call_args.extend_from_slice(&arg_slots);
        } else {
            args[..n].copy_from_slice(&arg_slots);
        }
        if matches!(op, Op::Builtin(_) | Op::Table(_)) {
            max_call_args = max_call_args.max(n);
        }
        instrs.push(Instr {
            op,
            args,
            n_args: n as u32,
            out,
            d_offset: d_len as u32,
            dd_offset: dd_len as u32,
            span,
        });
        // At least 3 and 6 entries each, so that pure operations see fixed-size arrays.
        d_len += n.max(3);
        dd_len += tri_len(n).max(6);
    }
    let output_slots: Vec<u32> = outputs.iter().map(|o| slot_of[o.index()]).collect();
    let mut tape = Tape {
        n_inputs,
        n_slots: first_instr_slot + instrs.len(),
        constants,
        instrs,
        call_args,
        outputs: output_slots,
        tables: graph.tables.clone(),
        builtins: graph.builtins.clone(),
        input_names: (0..n_inputs)
            .map(|i| graph.input_name(i).map(str::to_string))
            .collect(),
        output_names: vec![None; outputs.len()],
        d_len,
        dd_len,
        max_call_args,
        jacobian_plan: JacobianPlan::default(),
        strategy: JacobianStrategy::SparseForward,
        fingerprint: 0,
    };
    tape.fingerprint = fingerprint(&tape);
    tape.jacobian_plan = JacobianPlan::build(&tape);
    tape.strategy = tape.jacobian_plan.choose_strategy(&tape);
    Ok(tape)
}

/// The `fingerprint` of a [`Tape`] (see the field).
fn fingerprint(tape: &Tape) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (tape.n_inputs, tape.n_slots, &tape.outputs, &tape.call_args).hash(&mut h);
    for c in &tape.constants {
        c.to_bits().hash(&mut h);
    }
    for instr in &tape.instrs {
        (instr.op, instr.args, instr.n_args, instr.out).hash(&mut h);
    }
    h.finish()
}

/// Fuses `a * b + c` and `a * b - c` where the product is used nowhere else (not an output,
/// one use) into one instruction (`muladd`, `mulsub`: two roundings, as the graph has).
/// Returns the replacement (op, arguments) of each fused node; the products become dead.
fn fuse_multiply_adds(
    graph: &Graph,
    live: &mut [bool],
    outputs: &[NodeId],
) -> HashMap<usize, (Op, Vec<NodeId>)> {
    let n = live.len();
    let mut uses = vec![0usize; n];
    for o in outputs {
        uses[o.index()] += 2; // an output is never fused away
    }
    for (id, &is_live) in live.iter().enumerate() {
        if is_live {
            if let Some(node) = graph.node(NodeId(id as u32)) {
                for a in &node.args {
                    uses[a.index()] += 1;
                }
            }
        }
    }
    let single_use_product = |id: NodeId, uses: &[usize]| -> Option<Vec<NodeId>> {
        match graph.node(id) {
            Some(Node {
                kind: NodeKind::Op(Op::Mul),
                args,
                ..
            }) if uses[id.index()] == 1 => Some(args.clone()),
            _ => None,
        }
    };
    let mut fused = HashMap::new();
    for id in 0..n {
        if !live[id] {
            continue;
        }
        let Some(Node {
            kind: NodeKind::Op(op),
            args,
            ..
        }) = graph.node(NodeId(id as u32))
        else {
            continue;
        };
        let candidate = match op {
            Op::Add => single_use_product(args[0], &uses)
                .map(|p| (Op::MulAdd, p, args[0], args[1]))
                .or_else(|| {
                    single_use_product(args[1], &uses).map(|p| (Op::MulAdd, p, args[1], args[0]))
                }),
            Op::Sub => {
                single_use_product(args[0], &uses).map(|p| (Op::MulSub, p, args[0], args[1]))
            }
            _ => None,
        };
        if let Some((fused_op, product_args, product, other)) = candidate {
            live[product.index()] = false;
            uses[product.index()] = 0;
            fused.insert(
                id,
                (fused_op, vec![product_args[0], product_args[1], other]),
            );
        }
    }
    fused
}
