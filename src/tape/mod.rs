//! Expression graphs and automatic-differentiation tapes.
//!
//! Build expressions with a [`Graph`] (hash-consed, constant-folded), choose outputs and
//! [`compile`] them into a flat [`Tape`], then evaluate with a [`TapeWorkspace`] sized once:
//! values ([`Tape::eval`]), forward mode with many directions ([`Tape::forward`]), reverse
//! mode ([`Tape::reverse`]), dense or sparse Jacobians ([`Tape::jacobian`],
//! [`Tape::jacobian_sparse`]), forward-over-reverse second order ([`Tape::hessian_vector`],
//! [`Tape::hessian`]) and structural sparsity ([`Tape::jacobian_pattern`],
//! [`Tape::hessian_pattern`]).
//!
//! Files: `op.rs` (every operation's value and derivatives, in one place), `table.rs`
//! (interpolation tables), `builtin.rs` (the [`Builtin`] trait), `graph.rs` (the DAG
//! builder), `compile.rs` (the flat tape), `eval.rs` (evaluation), `jacobian.rs` (the
//! sparse-forward Jacobian fast path), `fused.rs` (the scheduled program that runs it, and the
//! values alone), `sparsity.rs` (patterns), `print.rs` (the printout).
//!
//! This module knows nothing of the language: it takes plain numbers and `diag::Span`s.

mod builtin;
mod compile;
mod eval;
mod fused;
mod graph;
mod jacobian;
mod op;
mod print;
mod sparsity;
mod table;

pub use builtin::Builtin;
pub use compile::{compile, Instr, JacobianStrategy, Tape};
pub use eval::{EvalError, TapeWorkspace};
pub use graph::{BuiltinId, Graph, GraphError, Node, NodeId, NodeKind, TableId};
pub use op::{
    format_number, tri_index, tri_len, Op, FIRST_ORDER, PURE_OPS, SECOND_ORDER, VALUE_ONLY,
};
pub use sparsity::SparsityPattern;
pub use table::{natural_spline_slopes, pchip_slopes, Interpolation, Outside, Table, TableError};
