//! The process-wide stop request: `ocp solve` sets it on SIGINT (Ctrl-C); the SQP main loop
//! reads it once per iteration and ends with `SqpStatus::Interrupted` at the next iteration
//! boundary, so the point it returns is an accepted iterate. Owns the flag only; installing a
//! signal handler is the command line's business.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

fn cell() -> &'static Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)))
}

/// The flag itself, for a signal handler to set (`signal_hook::flag::register`).
pub fn flag() -> Arc<AtomicBool> {
    Arc::clone(cell())
}

/// Asks every running and later solve of this process to stop after its current iteration.
pub fn request() {
    cell().store(true, Ordering::SeqCst);
}

/// True once a stop was requested.
pub fn requested() -> bool {
    cell().load(Ordering::SeqCst)
}
