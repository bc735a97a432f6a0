//! The built-in function mechanism: functions implemented in Rust with their exact first and
//! second derivatives, called from a tape like any other operation (the atmosphere and the
//! coast distance of `crate::builtins` implement this trait).
//!
//! This file only defines the contract; it knows no particular builtin.

/// A function of `n_args()` real arguments with exact derivatives.
///
/// `eval` must be pure (the same arguments give the same results), must not allocate on the
/// hot path, must write every entry of `grad` and `hess` when it succeeds (the tape always
/// asks for both), and reports domain problems (an argument outside the function's range) as
/// `Err(message)`: the tape adds the builtin's name and the source span of the call, so the
/// message need not repeat the name (e.g. "altitude 1.2e6 m is above 1000 km").
pub trait Builtin: Send + Sync {
    fn name(&self) -> &str;
    fn n_args(&self) -> usize;
    /// Value; gradient (len n_args); Hessian lower triangle, row-major, len n(n+1)/2.
    fn eval(&self, args: &[f64], grad: &mut [f64], hess: &mut [f64]) -> Result<f64, String>;
}

impl std::fmt::Debug for dyn Builtin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Builtin({}, {} args)", self.name(), self.n_args())
    }
}
