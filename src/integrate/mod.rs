//! Integrators with exact sensitivities: adaptive Dormand–Prince 5(4) and fixed-step RK4 for one
//! shooting interval, propagating the state together with `S_x = ∂x/∂x_start` and
//! `S_p = ∂x/∂p` by internal numerical differentiation (the variational equations of the
//! discrete step map, driven by `OdeRhs::rhs_jacobian` on exactly the nominal step sequence).
//!
//! Owns the right-hand-side trait, the methods, step control, the interval driver and its
//! errors. Knows nothing of tapes, phases or syntax: the transcription implements `OdeRhs` on top
//! of its tapes (normalised time, start time, duration and controls among the parameters) and
//! adds the phase to errors. `SecondOrder` gives the exact Hessian of an interval's discrete
//! map on a frozen step sequence (second-order adjoint). See `docs/integrators.md`.

mod driver;
mod error;
mod output;
mod problem;
mod second_order;
mod settings;
mod step_control;
mod stepper;
mod tableau;

pub use driver::Integrator;
pub use error::IntegrateError;
pub use output::{IntegratorStats, IntervalOutput, IntervalRequest, StepSequence};
pub use problem::{OdeRhs, RhsError};
pub use second_order::SecondOrder;
pub use settings::{Dopri5Settings, Method, Rk4Settings, SensitivityMode};
