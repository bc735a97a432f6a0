//! The expression graph: a hash-consed DAG of operations over indexed inputs, built node by
//! node with constant folding and common-subexpression elimination at construction.
//!
//! Every node is created once per distinct (operation, arguments) pair: asking twice for
//! `mul(a, b)` (or `mul(b, a)`: commutative operations put their arguments in a canonical
//! order) returns the same node. Nodes are numbered in creation order, which is a topological
//! order (arguments always exist before the node using them).
//!
//! Folding rules, all exact in IEEE arithmetic including NaN propagation:
//! * an operation whose arguments are all constants is evaluated now, but only if the result
//!   is finite — `sqrt(-1)` stays an instruction so that evaluation reports it with its span;
//! * `x + 0`, `0 + x`, `x - 0`, `x * 1`, `x / 1`, `x^1` become `x`; `0 - x`, `x * -1` and
//!   `x / -1` become `neg x`; `neg (neg x)` becomes `x`; `a + neg b` and `neg b + a` become
//!   `a - b`, `a - neg b` becomes `a + b` (the `neg` is then dead unless used elsewhere);
//!   `x^c` with an integer `c` becomes
//!   `powi`, `x^0.5` becomes `sqrt x`;
//! * `select` with a constant condition becomes the branch taken, `select(c, a, a)` becomes `a`;
//! * `x * 0` and `x^0` are NOT folded: a NaN or infinity in `x` must still be reported, and
//!   `0 * inf` is NaN. (`x - x` and `x / x` are kept for the same reason.)
//!
//! Each node may carry a `Span` (its origin in the source), used by evaluation errors; a node
//! found again by hash-consing keeps the span it was first created with. The graph knows
//! nothing of the language: lowering sets the span with [`Graph::set_span`] before building
//! the nodes of a source expression.

use super::builtin::Builtin;
use super::op::{Op, VALUE_ONLY};
use super::table::Table;
use crate::diag::Span;
use std::collections::HashMap;
use std::sync::Arc;

/// A node of a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(pub(crate) u32);

impl NodeId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A table registered in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TableId(pub(crate) u32);

/// A builtin registered in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct BuiltinId(pub(crate) u32);

/// What a node computes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NodeKind {
    /// The input with this index.
    Input(u32),
    Constant(f64),
    Op(Op),
}

#[derive(Clone, Debug)]
pub struct Node {
    pub kind: NodeKind,
    pub args: Vec<NodeId>,
    pub span: Option<Span>,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum Key {
    Input(u32),
    Constant(u64),
    Op(Op, Vec<NodeId>),
}

/// Why a node could not be built (programming errors of the caller, reported as values).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GraphError {
    #[error("`{op}` takes {expected} arguments, found {found}")]
    WrongArity {
        op: String,
        expected: usize,
        found: usize,
    },
    #[error("node %{0} does not belong to this graph")]
    UnknownNode(u32),
    #[error("unknown table or builtin index {0}")]
    UnknownFunction(u32),
}

/// The hash-consed expression DAG.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Key, NodeId>,
    n_inputs: usize,
    input_names: Vec<Option<String>>,
    pub(crate) tables: Vec<Arc<Table>>,
    pub(crate) builtins: Vec<Arc<dyn Builtin>>,
    current_span: Option<Span>,
}

impl Graph {
    /// A graph with at least `n_inputs` inputs (asking for a higher input index adds more).
    pub fn new(n_inputs: usize) -> Graph {
        Graph {
            n_inputs,
            input_names: vec![None; n_inputs],
            ..Graph::default()
        }
    }

    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    pub fn node(&self, id: NodeId) -> Option<&Node> {
        self.nodes.get(id.index())
    }

    pub fn input_name(&self, index: usize) -> Option<&str> {
        self.input_names.get(index).and_then(|n| n.as_deref())
    }

    pub fn table(&self, id: TableId) -> Option<&Table> {
        self.tables.get(id.0 as usize).map(|t| t.as_ref())
    }

    pub fn builtin(&self, id: BuiltinId) -> Option<&dyn Builtin> {
        self.builtins.get(id.0 as usize).map(|b| b.as_ref())
    }

    /// The span given to the nodes created from now on (`None`: no source).
    pub fn set_span(&mut self, span: Option<Span>) {
        self.current_span = span;
    }

    /// The value of a constant node, if it is one.
    pub fn constant_value(&self, id: NodeId) -> Option<f64> {
        match self.nodes.get(id.index())?.kind {
            NodeKind::Constant(v) => Some(v),
            _ => None,
        }
    }

    /// The input with this index.
    pub fn input(&mut self, index: usize) -> NodeId {
        if index >= self.n_inputs {
            self.n_inputs = index + 1;
            self.input_names.resize(self.n_inputs, None);
        }
        self.intern(
            Key::Input(index as u32),
            NodeKind::Input(index as u32),
            Vec::new(),
        )
    }

    /// The input with this index, named for printouts (e.g. `h`, `v`).
    pub fn named_input(&mut self, index: usize, name: &str) -> NodeId {
        let id = self.input(index);
        self.input_names[index] = Some(name.to_string());
        id
    }

    pub fn constant(&mut self, value: f64) -> NodeId {
        self.intern(
            Key::Constant(value.to_bits()),
            NodeKind::Constant(value),
            Vec::new(),
        )
    }

    pub fn add_table(&mut self, table: Table) -> TableId {
        self.tables.push(Arc::new(table));
        TableId((self.tables.len() - 1) as u32)
    }

    pub fn add_builtin(&mut self, builtin: Arc<dyn Builtin>) -> BuiltinId {
        self.builtins.push(builtin);
        BuiltinId((self.builtins.len() - 1) as u32)
    }

    /// The node `op(args)`, folded and hash-consed; the general entry point (lowering uses
    /// it). Checks the arity and that the arguments belong to this graph.
    pub fn apply(&mut self, op: Op, args: &[NodeId]) -> Result<NodeId, GraphError> {
        let expected = match op {
            Op::Table(k) => self
                .tables
                .get(k as usize)
                .ok_or(GraphError::UnknownFunction(k))?
                .n_args(),
            Op::Builtin(k) => self
                .builtins
                .get(k as usize)
                .ok_or(GraphError::UnknownFunction(k))?
                .n_args(),
            _ => op.fixed_arity().unwrap_or(0),
        };
        if args.len() != expected {
            return Err(GraphError::WrongArity {
                op: self.op_name(op),
                expected,
                found: args.len(),
            });
        }
        if let Some(bad) = args.iter().find(|a| a.index() >= self.nodes.len()) {
            return Err(GraphError::UnknownNode(bad.0));
        }
        Ok(self.make(op, args))
    }

    /// A table lookup `table(args)` (1 or 2 arguments, as the table has axes).
    pub fn lookup(&mut self, table: TableId, args: &[NodeId]) -> Result<NodeId, GraphError> {
        self.apply(Op::Table(table.0), args)
    }

    /// A builtin call `builtin(args)`.
    pub fn call(&mut self, builtin: BuiltinId, args: &[NodeId]) -> Result<NodeId, GraphError> {
        self.apply(Op::Builtin(builtin.0), args)
    }

    pub(crate) fn op_name(&self, op: Op) -> String {
        op.name_in(&self.tables, &self.builtins)
    }

    fn intern(&mut self, key: Key, kind: NodeKind, args: Vec<NodeId>) -> NodeId {
        if let Some(&id) = self.index.get(&key) {
            if self.nodes[id.index()].span.is_none() {
                self.nodes[id.index()].span = self.current_span;
            }
            return id;
        }
        let id = NodeId(self.nodes.len() as u32);
        self.nodes.push(Node {
            kind,
            args,
            span: self.current_span,
        });
        self.index.insert(key, id);
        id
    }

    /// Folds and interns `op(args)`; the arguments are valid ids of this graph and of the
    /// right number (checked by `apply`, or fixed by the typed helpers below).
    fn make(&mut self, op: Op, args: &[NodeId]) -> NodeId {
        let mut args: Vec<NodeId> = args.to_vec();
        if op.is_commutative() {
            args.sort_unstable();
        }
        let consts: Vec<Option<f64>> = args.iter().map(|&a| self.constant_value(a)).collect();
        if consts.iter().all(|c| c.is_some()) {
            let x: Vec<f64> = consts.iter().map(|c| c.unwrap_or(f64::NAN)).collect();
            if let Some(v) = self.fold_constant(op, &x) {
                return self.constant(v);
            }
        }
        if let Some(id) = self.simplify(op, &args, &consts) {
            return id;
        }
        self.intern(Key::Op(op, args.clone()), NodeKind::Op(op), args)
    }

    fn fold_constant(&self, op: Op, x: &[f64]) -> Option<f64> {
        let n = x.len();
        let (mut d, mut dd) = (vec![0.0; n], vec![0.0; super::op::tri_len(n)]);
        let value = match op {
            Op::Table(k) => self
                .tables
                .get(k as usize)?
                .eval(x, false, false, &mut d, &mut dd)
                .ok()?,
            Op::Builtin(k) => self
                .builtins
                .get(k as usize)?
                .eval(x, &mut d, &mut dd)
                .ok()?,
            _ => {
                let mut args = [0.0; 3];
                for (a, v) in args.iter_mut().zip(x) {
                    *a = *v;
                }
                op.local::<VALUE_ONLY>(&args, &mut [0.0; 3], &mut [0.0; 6])
            }
        };
        value.is_finite().then_some(value)
    }

    /// Algebraic identities that are exact in IEEE arithmetic (see the module doc).
    fn simplify(&mut self, op: Op, args: &[NodeId], consts: &[Option<f64>]) -> Option<NodeId> {
        let is = |k: usize, v: f64| consts.get(k).copied().flatten() == Some(v);
        match op {
            Op::Add if is(1, 0.0) => Some(args[0]),
            Op::Add if is(0, 0.0) => Some(args[1]),
            Op::Sub if is(1, 0.0) => Some(args[0]),
            Op::Sub if is(0, 0.0) => Some(self.make(Op::Neg, &[args[1]])),
            Op::Mul if is(1, 1.0) => Some(args[0]),
            Op::Mul if is(0, 1.0) => Some(args[1]),
            Op::Mul if is(1, -1.0) => Some(self.make(Op::Neg, &[args[0]])),
            Op::Mul if is(0, -1.0) => Some(self.make(Op::Neg, &[args[1]])),
            Op::Div if is(1, 1.0) => Some(args[0]),
            Op::Div if is(1, -1.0) => Some(self.make(Op::Neg, &[args[0]])),
            Op::Add => {
                if let Some(a) = self.negated(args[0]) {
                    Some(self.make(Op::Sub, &[args[1], a]))
                } else {
                    self.negated(args[1])
                        .map(|b| self.make(Op::Sub, &[args[0], b]))
                }
            }
            Op::Sub => self
                .negated(args[1])
                .map(|b| self.make(Op::Add, &[args[0], b])),
            Op::Powi(1) => Some(args[0]),
            Op::Neg => self.negated(args[0]),
            Op::Powf => {
                let c = consts[1]?;
                if c == 0.5 {
                    Some(self.make(Op::Sqrt, &[args[0]]))
                } else if c.fract() == 0.0 && c.abs() <= 1024.0 && c != 0.0 {
                    Some(self.make(Op::Powi(c as i32), &[args[0]]))
                } else {
                    None
                }
            }
            Op::Select => match consts[0] {
                Some(c) => Some(if c != 0.0 { args[1] } else { args[2] }),
                None if args[1] == args[2] => Some(args[1]),
                None => None,
            },
            _ => None,
        }
    }

    /// `x` if `id` is `neg x`.
    fn negated(&self, id: NodeId) -> Option<NodeId> {
        match self.nodes[id.index()] {
            Node {
                kind: NodeKind::Op(Op::Neg),
                ref args,
                ..
            } => Some(args[0]),
            _ => None,
        }
    }

    // Typed helpers. Their arguments must be nodes of this graph: an id from another graph
    // is a programming error and panics on indexing; `apply` checks ids and arity instead.

    pub fn neg(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Neg, &[a])
    }
    pub fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Add, &[a, b])
    }
    pub fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Sub, &[a, b])
    }
    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Mul, &[a, b])
    }
    pub fn div(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Div, &[a, b])
    }
    pub fn powi(&mut self, a: NodeId, n: i32) -> NodeId {
        self.make(Op::Powi(n), &[a])
    }
    pub fn powf(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Powf, &[a, b])
    }
    pub fn sqrt(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Sqrt, &[a])
    }
    pub fn exp(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Exp, &[a])
    }
    pub fn log(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Log, &[a])
    }
    pub fn sin(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Sin, &[a])
    }
    pub fn cos(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Cos, &[a])
    }
    pub fn tan(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Tan, &[a])
    }
    pub fn asin(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Asin, &[a])
    }
    pub fn acos(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Acos, &[a])
    }
    pub fn atan(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Atan, &[a])
    }
    /// `atan2(y, x)`.
    pub fn atan2(&mut self, y: NodeId, x: NodeId) -> NodeId {
        self.make(Op::Atan2, &[y, x])
    }
    pub fn hypot(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Hypot, &[a, b])
    }
    pub fn abs(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Abs, &[a])
    }
    pub fn min(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Min, &[a, b])
    }
    pub fn max(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Max, &[a, b])
    }
    pub fn smooth_abs(&mut self, a: NodeId, eps: NodeId) -> NodeId {
        self.make(Op::SmoothAbs, &[a, eps])
    }
    pub fn smooth_max(&mut self, a: NodeId, b: NodeId, eps: NodeId) -> NodeId {
        self.make(Op::SmoothMax, &[a, b, eps])
    }
    pub fn smooth_min(&mut self, a: NodeId, b: NodeId, eps: NodeId) -> NodeId {
        self.make(Op::SmoothMin, &[a, b, eps])
    }
    pub fn lt(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Lt, &[a, b])
    }
    pub fn le(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Le, &[a, b])
    }
    /// `a > b`, stored as `b < a`.
    pub fn gt(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Lt, &[b, a])
    }
    /// `a >= b`, stored as `b <= a`.
    pub fn ge(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Le, &[b, a])
    }
    pub fn eq(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Eq, &[a, b])
    }
    pub fn ne(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Ne, &[a, b])
    }
    pub fn and(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::And, &[a, b])
    }
    pub fn or(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Or, &[a, b])
    }
    pub fn not(&mut self, a: NodeId) -> NodeId {
        self.make(Op::Not, &[a])
    }
    /// `if condition then a else b`.
    pub fn select(&mut self, condition: NodeId, a: NodeId, b: NodeId) -> NodeId {
        self.make(Op::Select, &[condition, a, b])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_consing_shares_commutative_nodes() {
        let mut g = Graph::new(2);
        let (x, y) = (g.input(0), g.input(1));
        let a = g.mul(x, y);
        let b = g.mul(y, x);
        assert_eq!(a, b);
        let s1 = g.sub(x, y);
        let s2 = g.sub(y, x);
        assert_ne!(s1, s2);
    }

    #[test]
    fn folding_is_exact_and_keeps_domain_errors() {
        let mut g = Graph::new(1);
        let x = g.input(0);
        let zero = g.constant(0.0);
        let one = g.constant(1.0);
        let two = g.constant(2.0);
        assert_eq!(g.add(x, zero), x);
        assert_eq!(g.mul(one, x), x);
        let three = g.add(one, two);
        assert_eq!(g.constant_value(three), Some(3.0));
        // x * 0 stays: a NaN in x must still show.
        let x0 = g.mul(x, zero);
        assert_eq!(g.constant_value(x0), None);
        // sqrt(-1) of constants stays an instruction.
        let minus = g.constant(-1.0);
        let bad = g.sqrt(minus);
        assert_eq!(g.constant_value(bad), None);
        // Double negation and constant selection.
        let nx = g.neg(x);
        assert_eq!(g.neg(nx), x);
        assert_eq!(g.select(one, x, two), x);
        let p = g.powf(x, two);
        assert!(matches!(
            g.node(p).map(|n| n.kind),
            Some(NodeKind::Op(Op::Powi(2)))
        ));
    }

    #[test]
    fn apply_checks_arity_and_ids() {
        let mut g = Graph::new(1);
        let x = g.input(0);
        assert!(matches!(
            g.apply(Op::Add, &[x]),
            Err(GraphError::WrongArity { .. })
        ));
        assert!(matches!(
            g.apply(Op::Neg, &[NodeId(99)]),
            Err(GraphError::UnknownNode(99))
        ));
        assert!(matches!(
            g.apply(Op::Table(0), &[x]),
            Err(GraphError::UnknownFunction(0))
        ));
    }
}
