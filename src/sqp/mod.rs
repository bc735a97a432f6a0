//! The SQP solver: minimise f(x) s.t. g_l <= g(x) <= g_u, x_l <= x <= x_u for an
//! `nlp::Nlp`, with QP subproblems solved by Clarabel.
//!
//! Files: `settings` (the settings struct and string keys), `status` (named outcomes),
//! `result` (the result and the multiplier sign convention), `scaling` (scale factors and
//! the scaled view of the NLP), `qp` (Clarabel QPs: layout, data, status), `hessian` (block
//! quasi-Newton and exact Hessians, convexification), `merit` (l1 merit, penalty, step
//! lengths), `least_norm` (the least-norm multipliers of a QP's active rows), `termination` (KKT measures), `log` (iteration table), `stop` (the Ctrl-C stop request), `start` (cold-start
//! multipliers), `solver` (the solver object: its set-up, the named steps of its loop, one
//! `recover` for every retry and fallback) with `solver/restoration` (feasibility restoration
//! before a point is called infeasible) and `solver/second_order` (the second-order check of a
//! KKT point and the step out of a saddle). The algorithm is described in docs/solver.md. The solver knows nothing of the
//! language or of how the NLP was built.

pub mod augment;
pub mod hessian;
pub mod least_norm;
pub mod log;
pub mod merit;
pub mod qp;
pub mod result;
pub mod scaling;
pub mod settings;
pub mod solver;
pub mod start;
pub mod status;
pub mod stop;
pub mod termination;

pub use result::{HessianStats, SqpResult};
pub use settings::{HessianKind, SettingValue, SettingsError, SqpSettings};
pub use solver::{solve, solve_from, StartPoint};
pub use status::SqpStatus;
