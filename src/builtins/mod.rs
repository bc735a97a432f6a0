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

/// Where the coast field's bytes come from when a mission first calls `coast_distance`.
pub type CoastLoader = Box<dyn Fn() -> Result<Vec<u8>, String> + Send + Sync>;

/// The Rust-implemented builtins a lowering may call, looked up by their `.ocp` name. The coast
/// distance is present only when its field was given or a loader for it: decoding the field
/// takes milliseconds and about 12 MB, so a loader runs only when a mission calls it.
pub struct BuiltinLibrary {
    functions: Vec<std::sync::Arc<dyn Builtin>>,
    coast_loader: Option<CoastLoader>,
    /// The loader's outcome, kept: the first call decodes, later calls share it.
    coast: std::sync::OnceLock<Result<std::sync::Arc<dyn Builtin>, String>>,
}

impl BuiltinLibrary {
    /// The atmosphere builtins, plus `coast_distance` when `coast_field` holds the bytes of
    /// `stdlib/data/coast_field.bin` (decoded now; an error is returned now).
    pub fn new(coast_field: Option<&[u8]>) -> Result<BuiltinLibrary, String> {
        let mut library = BuiltinLibrary::without_coast();
        if let Some(bytes) = coast_field {
            let field = CoastField::from_bytes(bytes).map_err(|e| e.to_string())?;
            let function: std::sync::Arc<dyn Builtin> =
                std::sync::Arc::new(CoastDistance::new(field));
            library.functions.push(function);
        }
        Ok(library)
    }

    /// The atmosphere builtins, plus `coast_distance` read through `loader` on its first use
    /// (`get`); a failing loader or an invalid field makes `get` report why.
    pub fn with_coast_loader(loader: CoastLoader) -> BuiltinLibrary {
        BuiltinLibrary {
            coast_loader: Some(loader),
            ..BuiltinLibrary::without_coast()
        }
    }

    fn without_coast() -> BuiltinLibrary {
        BuiltinLibrary {
            functions: vec![
                std::sync::Arc::new(Us76Density),
                std::sync::Arc::new(Us76Pressure),
                std::sync::Arc::new(Us76Temperature),
                std::sync::Arc::new(Us76SoundSpeed),
            ],
            coast_loader: None,
            coast: std::sync::OnceLock::new(),
        }
    }

    /// The builtin called `name` in `.ocp` code; `Err` says why this library does not have
    /// it (no such builtin, or the coast field could not be loaded).
    pub fn get(&self, name: &str) -> Result<std::sync::Arc<dyn Builtin>, String> {
        if let Some(f) = self.functions.iter().find(|f| f.name() == name) {
            return Ok(f.clone());
        }
        match &self.coast_loader {
            Some(loader) if name == "coast_distance" => self
                .coast
                .get_or_init(|| {
                    let bytes = loader()?;
                    let field = CoastField::from_bytes(&bytes)
                        .map_err(|e| format!("stdlib/data/coast_field.bin: {e}"))?;
                    let function: std::sync::Arc<dyn Builtin> =
                        std::sync::Arc::new(CoastDistance::new(field));
                    Ok(function)
                })
                .clone(),
            _ => Err(format!(
                "this library has no `{name}` (its data was not given)"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;

    /// The loader runs on the first `coast_distance` lookup only, once, and its error reaches
    /// the caller; the atmosphere never touches it.
    #[test]
    fn the_coast_loader_runs_once_on_first_use() {
        let calls = Arc::new(AtomicUsize::new(0));
        let counter = calls.clone();
        let library = BuiltinLibrary::with_coast_loader(Box::new(move || {
            counter.fetch_add(1, Ordering::SeqCst);
            Err("no field here".to_string())
        }));
        assert!(library.get("us76_density").is_ok());
        assert_eq!(calls.load(Ordering::SeqCst), 0);
        let first = library.get("coast_distance").err();
        let second = library.get("coast_distance").err();
        assert_eq!(first.as_deref(), Some("no field here"));
        assert_eq!(second, first);
        assert_eq!(calls.load(Ordering::SeqCst), 1);
        assert!(library.get("no_such_builtin").is_err());
    }

    /// Bytes that are not a field give the decoder's message, prefixed with the file name.
    #[test]
    fn an_invalid_field_is_reported_at_the_lookup() {
        let library = BuiltinLibrary::with_coast_loader(Box::new(|| Ok(vec![0u8; 4])));
        let why = library.get("coast_distance").err().unwrap_or_default();
        assert!(why.starts_with("stdlib/data/coast_field.bin: "), "{why}");
    }
}
