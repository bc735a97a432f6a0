//! `ocp`: a compiler and solver for multiphase optimal control problems.
//!
//! The front door is a [`Session`]: it reads files through a [`World`] (the disk and the
//! embedded stdlib, [`FsWorld`], or files held in memory, [`MemoryWorld`]), checks a mission,
//! transcribes and solves it, and gives the [`Solution`] the reports render:
//!
//! ```no_run
//! let mut session = ocp::Session::from_env();
//! let mission = session
//!     .check(std::path::Path::new("models/classic/brachistochrone.ocp"))
//!     .map_err(|d| session.render(&d))
//!     .expect("the mission checks");
//! let config = session.config(&mission).expect("valid settings");
//! let mut outcome = session
//!     .solve(&mission, &config, None, &mut std::io::stdout())
//!     .expect("the mission transcribes");
//! let solution = session.solution(&mission, &mut outcome);
//! print!("{}", ocp::report::summary_text(&solution));
//! ```
//!
//! The pipeline behind it, one module per stage, data flowing forward only: `syntax` (parse) →
//! `check` (names, dimensions; produces `ir`) → `lower` (IR → expression DAG) → `tape` (AD
//! tapes) → `transcribe` (multiple-shooting NLP, using `integrate`) → `sqp` (solve, QPs in
//! Clarabel) → `solve` (the solve sequence, verification, the `Solution`) → `report` (summary,
//! JSON, CSV, SVG). `diag` is the shared diagnostic type, `nlp` the contract between
//! transcription and solver, `builtins` the Rust-implemented functions (atmosphere, coast
//! distance), `settings` the one table of settings. The stages are private (those that the project's stage tests drive alone — `builtins`,
//! `ir`, `lower`, `transcribe`, `solve` — are reachable but hidden from the documentation and not API);
//! the public modules are the front door's types and the parts that stand alone: [`tape`] (automatic
//! differentiation), [`integrate`] (Runge-Kutta with sensitivities), [`nlp`] and [`sqp`] (an
//! NLP and its solver), [`report`] (rendering a solution) and [`diag`] (diagnostics). The
//! command line is the binary's own; the library does no IO beyond reading through its world.

#[doc(hidden)]
pub mod builtins;
mod check;
pub mod diag;
pub mod integrate;
#[doc(hidden)]
pub mod ir;
#[doc(hidden)]
pub mod lower;
pub mod nlp;
pub mod report;
pub mod session;
mod settings;
#[doc(hidden)]
pub mod solve;
pub mod sqp;
mod syntax;
pub mod tape;
#[doc(hidden)]
pub mod transcribe;
pub mod world;

pub use ir::Program;
pub use report::Solution;
pub use session::{Mission, Session};
pub use solve::{
    MissionOutcome, OutputValue, SimulateError, SolveConfig, StepReport, VerifyReport, Violation,
    WarmValues,
};
pub use syntax::MAX_NESTING;
pub use world::{FsWorld, MemoryWorld, World};

/// Every error and warning code that `ocp explain` knows, in order (`E0101`, ...).
pub fn error_codes() -> impl Iterator<Item = &'static str> {
    check::explain::CODES.iter().map(|c| c.code)
}

/// The wrong and the fixed example of a code's explanation (`ocp explain CODE`), for the
/// tests that check that each wrong example gives its code.
pub fn error_examples(code: &str) -> Option<(&'static str, &'static str)> {
    check::explain::CODES
        .iter()
        .find(|c| c.code == code)
        .map(|c| (c.wrong, c.fixed))
}

/// The long explanation of an error code (`E0301`) or a setting key (`sqp.tolerance`), as
/// `ocp explain` prints it.
pub fn explain(code: &str) -> Option<String> {
    check::explain::explain(code).or_else(|| settings::explain(code))
}

/// The finite-difference Jacobian checks the integration tests share, for the unit tests.
#[cfg(test)]
#[path = "../tests/common_fd/mod.rs"]
mod common_fd;
