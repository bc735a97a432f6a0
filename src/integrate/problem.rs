//! The right-hand side contract between an ODE producer (the transcription, on top of AD tapes)
//! and the integrators.
//!
//! Owns `OdeRhs` and `RhsError`. Knows nothing of tapes, phases or the language: a right-hand
//! side is a function `xdot = f(t, x, p)` with exact Jacobians, and an error it may return names
//! the source expression by a plain `Span` value.

use crate::diag::Span;

/// A failed right-hand-side evaluation (a domain error such as `sqrt` of a negative number, a
/// table argument out of range), with the span of the expression that failed when known.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct RhsError {
    pub message: String,
    pub span: Option<Span>,
}

impl RhsError {
    pub fn new(message: impl Into<String>) -> RhsError {
        RhsError {
            message: message.into(),
            span: None,
        }
    }

    pub fn with_span(mut self, span: Span) -> RhsError {
        self.span = Some(span);
        self
    }
}

/// An ODE right-hand side `xdot = f(t, x, p)` with exact first derivatives.
///
/// Contract: `rhs_jacobian` writes into `xdot` exactly (bit for bit) what `rhs` writes for the same
/// arguments, because the adaptive step sequence is chosen from nominal values only and must not
/// depend on whether sensitivities are requested. The integrators check every output for NaN and
/// infinities themselves; an implementation need not, but may return an `RhsError` with a span to
/// name the failing expression.
pub trait OdeRhs {
    fn n_states(&self) -> usize;
    fn n_params(&self) -> usize;
    /// xdot = f(t, x, p)
    fn rhs(&mut self, t: f64, x: &[f64], p: &[f64], xdot: &mut [f64]) -> Result<(), RhsError>;
    /// xdot plus Jacobians: jx = ∂f/∂x (n×n, column-major), jp = ∂f/∂p (n×np, column-major).
    /// `jx[i + j * n] = ∂f_i/∂x_j` and `jp[i + k * n] = ∂f_i/∂p_k`; every entry is written.
    fn rhs_jacobian(
        &mut self,
        t: f64,
        x: &[f64],
        p: &[f64],
        xdot: &mut [f64],
        jx: &mut [f64],
        jp: &mut [f64],
    ) -> Result<(), RhsError>;

    /// Second derivatives for the exact Hessian of a shooting NLP (`SecondOrder`): the dense
    /// Hessian of `Σ_i weights[i] f_i(t, x, p)` with respect to `y = (x, p)`, `(n + np)²`
    /// entries, column-major (`hessian[a + b * (n + np)] = ∂²/∂y_a∂y_b`, both triangles).
    /// The default has none and returns an error.
    fn rhs_hessian(
        &mut self,
        _t: f64,
        _x: &[f64],
        _p: &[f64],
        _weights: &[f64],
        _hessian: &mut [f64],
    ) -> Result<(), RhsError> {
        Err(RhsError::new(
            "this right-hand side provides no second derivatives",
        ))
    }
}
