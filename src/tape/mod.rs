//! Expression graphs and automatic-differentiation tapes.
//!
//! Build expressions with a [`Graph`] (hash-consed, constant-folded), choose outputs and
//! [`compile`] them into a [`Function`], then evaluate with a [`TapeWorkspace`] sized once:
//! values ([`Function::eval`]), forward mode with many directions ([`Function::forward`]),
//! reverse mode ([`Function::reverse`]), dense or sparse Jacobians ([`Function::jacobian`],
//! [`Function::jacobian_sparse`]), forward-over-reverse second order
//! ([`Function::hessian_vector`], [`Function::hessian`]) and structural sparsity
//! ([`Function::jacobian_pattern`], [`Function::hessian_pattern`]).
//!
//! Files, in layers (a file uses only files of its own layer or below, never above):
//! * operations: `op.rs` (every operation's value and derivatives, `op/local.rs` the
//!   formulas), `table.rs` (interpolation tables), `builtin.rs` (the [`Builtin`] trait);
//! * data: `graph.rs` (the DAG builder), `data.rs` (the flat [`Tape`]: instructions,
//!   constants, outputs, names), `print.rs` (the tape's printout);
//! * analyses and evaluation, which take a `&Tape`: `sparsity.rs` (dependencies and
//!   patterns), `eval.rs` (the workspace, the sweeps, one instruction's value and partials),
//!   `fused.rs` (the scheduled program that runs the Jacobian plan, and the values alone),
//!   `jacobian.rs` (the sparse-forward Jacobian plan, and the [`JacobianStrategy`]);
//! * the function: `function.rs` (a [`Function`] owns a tape, its plan and its strategy, and
//!   offers the evaluation methods) and `compile.rs` (graph → tape → function).
//!
//! This module knows nothing of the language: it takes plain numbers and `diag::Span`s.

mod builtin;
mod compile;
mod data;
mod eval;
mod function;
mod fused;
mod graph;
mod jacobian;
mod op;
mod print;
mod sparsity;
mod table;

pub use builtin::Builtin;
pub use compile::compile;
pub use data::{Instr, Tape};
pub use eval::{EvalError, TapeWorkspace};
pub use function::Function;
pub use graph::{BuiltinId, Graph, GraphError, Node, NodeId, NodeKind, TableId};
pub use jacobian::JacobianStrategy;
pub use op::{
    format_number, tri_index, tri_len, Op, FIRST_ORDER, PURE_OPS, SECOND_ORDER, VALUE_ONLY,
};
pub use sparsity::SparsityPattern;
pub use table::{natural_spline_slopes, pchip_slopes, Interpolation, Outside, Table, TableError};
