//! Functions implemented in Rust with exact first and second derivatives, for the tape to call:
//! the US Standard Atmosphere 1976 (`us76_*`) and the signed distance to the continental coast
//! (`coast_distance`).
//!
//! This module owns the physics and the data behind those functions and the [`Builtin`] shape
//! through which the tape sees them. It knows nothing of syntax, tapes or solvers, and does no IO:
//! the coast field arrives as bytes (`coast::CoastField::from_bytes`), the caller decides where
//! they come from. The coast-field generator (`coastgen`, used by `src/bin/coastgen.rs`) lives
//! here too because it shares the geometry with the tests that check the shipped field.

pub mod coast;
pub mod coastgen;
pub mod spline;
pub mod us76;
mod us76_upper;

pub use coast::{CoastDistance, CoastField, CoastFieldError, CoastFieldHeader, CoastSample};
pub use us76::{
    Atmosphere, Derivatives, State, Us76Density, Us76Pressure, Us76SoundSpeed, Us76Temperature,
};

/// The tape's built-in function interface: value, gradient and lower-triangle Hessian.
pub use crate::tape::Builtin;

/// Checks the buffer lengths a [`Builtin::eval`] caller passed, so every builtin reports a
/// mismatch the same way instead of panicking on an index.
pub(crate) fn check_buffers(
    name: &str,
    n_args: usize,
    args: &[f64],
    grad: &[f64],
    hess: &[f64],
) -> Result<(), String> {
    let n_hess = n_args * (n_args + 1) / 2;
    if args.len() != n_args || grad.len() != n_args || hess.len() != n_hess {
        return Err(format!(
            "{name}: expected {n_args} argument(s), gradient of {n_args} and Hessian of {n_hess}, \
             got {}, {} and {}",
            args.len(),
            grad.len(),
            hess.len()
        ));
    }
    if let Some(bad) = args.iter().find(|value| !value.is_finite()) {
        return Err(format!("{name}: argument is not finite ({bad})"));
    }
    Ok(())
}

/// Every builtin of this module that needs no data, by name (the coast distance needs its field
/// bytes and is constructed by the caller).
pub fn atmosphere_builtins() -> Vec<Box<dyn Builtin>> {
    vec![
        Box::new(Us76Density),
        Box::new(Us76Pressure),
        Box::new(Us76Temperature),
        Box::new(Us76SoundSpeed),
    ]
}

/// The Rust-implemented builtins a lowering may call, looked up by their `.ocp` name. The coast
/// distance is present only when its field was given: loading it takes tens of milliseconds,
/// so callers load it only for missions that use it.
pub struct BuiltinLibrary {
    functions: Vec<std::sync::Arc<dyn Builtin>>,
}

impl BuiltinLibrary {
    /// The atmosphere builtins, plus `coast_distance` when `coast_field` holds the bytes of
    /// `stdlib/data/coast_field.bin`.
    pub fn new(coast_field: Option<&[u8]>) -> Result<BuiltinLibrary, String> {
        let mut functions: Vec<std::sync::Arc<dyn Builtin>> = vec![
            std::sync::Arc::new(Us76Density),
            std::sync::Arc::new(Us76Pressure),
            std::sync::Arc::new(Us76Temperature),
            std::sync::Arc::new(Us76SoundSpeed),
        ];
        if let Some(bytes) = coast_field {
            let field = CoastField::from_bytes(bytes).map_err(|e| e.to_string())?;
            functions.push(std::sync::Arc::new(CoastDistance::new(field)));
        }
        Ok(BuiltinLibrary { functions })
    }

    /// The builtin called `name` in `.ocp` code, if this library has it.
    pub fn get(&self, name: &str) -> Option<std::sync::Arc<dyn Builtin>> {
        self.functions.iter().find(|f| f.name() == name).cloned()
    }
}
