//! The l1 exact-penalty merit function phi(x) = f(x) + mu * sum of constraint violations
//! (scaled), its directional derivative along a QP step, the penalty update rule and the
//! step-length interpolation of the backtracking line search. It knows nothing of QPs.

/// phi = f + mu * theta, with theta the l1 violation.
pub fn merit(objective: f64, violation_l1: f64, penalty: f64) -> f64 {
    objective + penalty * violation_l1
}

/// Directional derivative of phi along d, for a step whose linearised violation is
/// `linear_violation` (zero unless the step came from the elastic QP):
/// D phi = grad' d - mu (theta - theta_lin).
pub fn directional_derivative(
    grad_dot_step: f64,
    violation_l1: f64,
    linear_violation: f64,
    penalty: f64,
) -> f64 {
    grad_dot_step - penalty * (violation_l1 - linear_violation).max(0.0)
}

/// The penalty must exceed the largest QP multiplier for the step to be a descent
/// direction of phi; it grows to 1.5 times what is needed (at least by a factor 1.5) and
/// never decreases, so that it does not oscillate.
pub fn update_penalty(penalty: f64, largest_multiplier: f64) -> f64 {
    let needed = 1.1 * largest_multiplier + 1e-8;
    if penalty >= needed {
        penalty
    } else {
        (1.5 * needed).max(1.5 * penalty)
    }
}

/// Next trial step length after `alpha` was rejected with merit `phi_trial`, by minimising
/// the quadratic through phi(0), D phi(0) and phi(alpha), kept within [0.1, 0.5] alpha.
pub fn next_step_length(alpha: f64, phi_0: f64, derivative: f64, phi_trial: f64) -> f64 {
    let curvature = phi_trial - phi_0 - derivative * alpha;
    let candidate = if curvature > 0.0 && phi_trial.is_finite() {
        -derivative * alpha * alpha / (2.0 * curvature)
    } else {
        0.5 * alpha
    };
    candidate.clamp(0.1 * alpha, 0.5 * alpha)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_finds_the_minimiser_of_a_quadratic() {
        // phi(a) = 1 - 2a + 4a^2: minimiser 0.25; from alpha = 1 (phi = 3).
        let next = next_step_length(1.0, 1.0, -2.0, 3.0);
        assert!((next - 0.25).abs() < 1e-15);
        // Non-finite trial merit halves the step.
        assert_eq!(next_step_length(1.0, 1.0, -2.0, f64::NAN), 0.5);
    }

    #[test]
    fn penalty_grows_only_when_needed() {
        assert_eq!(update_penalty(10.0, 2.0), 10.0);
        let p = update_penalty(1.0, 10.0);
        assert!(p >= 11.0);
        assert!(directional_derivative(1.0, 2.0, 0.0, p) < 0.0);
    }
}
