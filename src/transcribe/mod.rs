//! Transcription: a checked mission into the multiple-shooting NLP the SQP solves.
//!
//! `assemble` lays out variables, rows, Hessian blocks and tapes (a `Plan`); `shooting`
//! evaluates it as an `nlp::Nlp`; `guess` simulates the guessed control laws into a starting
//! point; `phase_rhs` is a phase's dynamics on normalised time for the integrators; `model_rhs`
//! a bare model's right-hand side. Knows nothing of syntax: it reads the typed IR and calls
//! `lower`, and never reaches back into the front end. See docs/transcription.md.

pub mod affine;
pub mod assemble;
pub mod controls;
pub mod guess;
pub mod interval_error;
pub mod layout;
pub mod model_rhs;
pub mod phase_rhs;
pub mod plan;
pub mod shooting;

pub use assemble::{assemble, TranscribeOptions};
pub use guess::{simulate_guess, GuessError, SimulatedPhase};
pub use plan::Plan;
pub use shooting::{FrozenSteps, IntegratorChoice, Shooting};

use crate::builtins::BuiltinLibrary;
use crate::diag::Diagnostic;
use crate::ir::Program;

/// Transcribes `program` and fills the starting point by simulating the guess.
pub fn transcribe(
    program: &Program,
    library: &BuiltinLibrary,
    options: &TranscribeOptions,
    integrator: &IntegratorChoice,
) -> Result<(Shooting, Vec<SimulatedPhase>), Diagnostic> {
    let plan = assemble(program, library, options)?;
    let mut x0 = plan.vars.guess.clone();
    let simulated = simulate_guess(&plan, &mut x0, 50).map_err(|e| {
        let d = Diagnostic::error("E1110", e.message);
        match e.span {
            Some(s) => d.with_primary(s, "while simulating the guess"),
            None => d,
        }
    })?;
    let mut shooting = Shooting::new(plan, integrator)
        .map_err(|m| Diagnostic::error("E1111", format!("internal transcription error: {m}")))?;
    shooting.set_initial_point(x0);
    Ok((shooting, simulated))
}
