//! Compilation of a graph and a choice of outputs into a [`Function`]: the live nodes only
//! (dead code removed), in a topological order (by depth, then by operation), as
//! instructions over a work vector (the [`Tape`]; its layout is described in `data.rs`), then
//! the Jacobian plan of that tape. The top of `tape/` with `function.rs`: it builds the data
//! and hands it to [`Function::new`].

use super::data::{Instr, Tape};
use super::function::Function;
use super::graph::{Graph, GraphError, Node, NodeId, NodeKind};
use super::op::{tri_len, Op};
use std::collections::HashMap;

/// Compiles `outputs` of `graph` into a function: its tape and the tape's Jacobian plan.
pub fn compile(graph: &Graph, outputs: &[NodeId]) -> Result<Function, GraphError> {
    flatten(graph, outputs).map(Function::new)
}

/// The tape of `outputs` of `graph`.
fn flatten(graph: &Graph, outputs: &[NodeId]) -> Result<Tape, GraphError> {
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
        fingerprint: 0,
    };
    tape.fingerprint = fingerprint(&tape);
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
