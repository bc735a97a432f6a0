//! Integrator settings: which method, its tolerances and step-size control, validated up front.
//!
//! Owns `Method`, `Dopri5Settings`, `Rk4Settings`. Values are in the units of the integration
//! variable `t` (normalised time τ when the transcription drives the integrator).

use super::error::IntegrateError;

/// The integration method of an interval.
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    /// Adaptive Dormand–Prince 5(4), propagating the 5th-order solution.
    Dopri5(Dopri5Settings),
    /// Classical fixed-step Runge–Kutta of order 4.
    Rk4(Rk4Settings),
}

impl Method {
    pub fn validate(&self) -> Result<(), IntegrateError> {
        match self {
            Method::Dopri5(settings) => settings.validate(),
            Method::Rk4(settings) => settings.validate(),
        }
    }
}

/// Settings of the adaptive Dormand–Prince 5(4) integrator.
///
/// The local error of state i is accepted when, in the root-mean-square norm over the states,
/// `err_i / (atol * nominal_i + rtol * max(|x_i|, |x_i_new|)) <= 1`; `nominal_i` are the states'
/// nominal magnitudes given to `Integrator::new`.
#[derive(Clone, Debug, PartialEq)]
pub struct Dopri5Settings {
    /// Relative tolerance (dimensionless). Default 1e-8.
    pub rtol: f64,
    /// Absolute tolerance as a fraction of each state's nominal value. Default 1e-8.
    pub atol: f64,
    /// Safety factor on the optimal step-size factor, in (0, 1). Default 0.9.
    pub safety: f64,
    /// Smallest step-size change factor per step, in (0, 1). Default 0.2.
    pub min_factor: f64,
    /// Largest step-size change factor per step, > 1. Default 10.
    pub max_factor: f64,
    /// Exponent β of the PI controller (`h_new = h · safety · err^-(0.2 − 0.75 β) · err_old^β`);
    /// 0 gives the classical controller. Default 0.04 (Hairer's DOPRI5).
    pub pi_beta: f64,
    /// Largest number of attempted (accepted plus rejected) steps per interval. Default 100 000.
    pub max_steps: usize,
    /// First step size; `None` estimates it from the right-hand side (one extra evaluation).
    pub initial_step: Option<f64>,
    /// Largest step size; `None` allows the whole interval.
    pub max_step: Option<f64>,
    /// Smallest step size the controller may propose before reporting underflow (steps shortened
    /// to reach a forced step end are exempt). Default 0: only the floating-point limit
    /// `16 ε |t|` applies.
    pub min_step: f64,
}

impl Default for Dopri5Settings {
    fn default() -> Dopri5Settings {
        Dopri5Settings {
            rtol: 1e-8,
            atol: 1e-8,
            safety: 0.9,
            min_factor: 0.2,
            max_factor: 10.0,
            pi_beta: 0.04,
            max_steps: 100_000,
            initial_step: None,
            max_step: None,
            min_step: 0.0,
        }
    }
}

impl Dopri5Settings {
    /// Settings with the given tolerances and the other fields at their defaults.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Dopri5Settings {
        Dopri5Settings {
            rtol,
            atol,
            ..Dopri5Settings::default()
        }
    }

    pub fn validate(&self) -> Result<(), IntegrateError> {
        let positive = |name: &str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(IntegrateError::invalid(format!(
                    "dopri5 `{name}` must be positive and finite, got {value}"
                )))
            }
        };
        positive("rtol", self.rtol)?;
        positive("atol", self.atol)?;
        if !(self.safety > 0.0 && self.safety < 1.0) {
            return Err(IntegrateError::invalid(format!(
                "dopri5 `safety` must be in (0, 1), got {}",
                self.safety
            )));
        }
        if !(self.min_factor > 0.0 && self.min_factor < 1.0) {
            return Err(IntegrateError::invalid(format!(
                "dopri5 `min_factor` must be in (0, 1), got {}",
                self.min_factor
            )));
        }
        if !(self.max_factor > 1.0 && self.max_factor.is_finite()) {
            return Err(IntegrateError::invalid(format!(
                "dopri5 `max_factor` must be finite and > 1, got {}",
                self.max_factor
            )));
        }
        if !(0.0..=0.2).contains(&self.pi_beta) {
            return Err(IntegrateError::invalid(format!(
                "dopri5 `pi_beta` must be in [0, 0.2], got {}",
                self.pi_beta
            )));
        }
        if self.max_steps == 0 {
            return Err(IntegrateError::invalid(
                "dopri5 `max_steps` must be at least 1",
            ));
        }
        if let Some(h) = self.initial_step {
            positive("initial_step", h)?;
        }
        if let Some(h) = self.max_step {
            positive("max_step", h)?;
        }
        if !(self.min_step.is_finite() && self.min_step >= 0.0) {
            return Err(IntegrateError::invalid(format!(
                "dopri5 `min_step` must be >= 0, got {}",
                self.min_step
            )));
        }
        Ok(())
    }
}

/// Settings of the fixed-step RK4 integrator: every stretch between consecutive step ends that
/// must be hit (interval ends, forced step ends, output times) is cut into the fewest equal steps
/// no longer than `max_step`.
#[derive(Clone, Debug, PartialEq)]
pub struct Rk4Settings {
    /// Largest step size, in units of t.
    pub max_step: f64,
}

impl Rk4Settings {
    pub fn validate(&self) -> Result<(), IntegrateError> {
        if self.max_step.is_finite() && self.max_step > 0.0 {
            Ok(())
        } else {
            Err(IntegrateError::invalid(format!(
                "rk4 `max_step` must be positive and finite, got {}",
                self.max_step
            )))
        }
    }
}

/// Whether an integration also propagates the sensitivities ∂x/∂x0 and ∂x/∂p.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SensitivityMode {
    /// Nominal states only (simulation, a-posteriori checks): `rhs` is called, never
    /// `rhs_jacobian`.
    StatesOnly,
    /// States and sensitivities with respect to the initial state and the parameters.
    WithSensitivities,
}
