//! The weighted l1 exact-penalty merit function phi(x) = f(x) + sum_i w_i v_i(x), with
//! v_i the violation of constraint row i (scaled) and one penalty weight w_i per row, its
//! directional derivative along a QP step, the weight update and the step-length
//! interpolation of the backtracking line search. It knows nothing of QPs.
//!
//! Why one weight per row: the step is a descent direction of phi when w_i >= |lambda_i| for
//! every row (lambda the QP multipliers). A single weight has to exceed the largest multiplier
//! of any row; a degenerate QP (an equality that duplicates an active bound, such as Goddard's
//! `final m == m_final` next to `m >= m_final`) can return a multiplier of 1e6 on one linear,
//! exactly satisfied row, and a single weight of that size multiplies the integrator noise of
//! every continuity row until the line search cannot see the objective any more. Per row the
//! large weight sits on the row that has it.

/// Violation of each row: `max(g_l - g, g - g_u, 0)`.
pub fn row_violations(g: &[f64], lower: &[f64], upper: &[f64], out: &mut Vec<f64>) {
    out.clear();
    out.extend(
        g.iter()
            .zip(lower.iter().zip(upper))
            .map(|(v, (l, u))| (l - v).max(v - u).max(0.0)),
    );
}

/// phi = f + sum_i w_i v_i.
pub fn merit(objective: f64, violations: &[f64], weights: &[f64]) -> f64 {
    objective
        + violations
            .iter()
            .zip(weights)
            .map(|(v, w)| v * w)
            .sum::<f64>()
}

/// Directional derivative of phi along d, for a step that leaves the linearised violation
/// `linear_violations` (elastic slacks per row; empty for a step of the normal QP):
/// D phi = grad' d - sum_i w_i (v_i - v_lin_i).
pub fn directional_derivative(
    grad_dot_step: f64,
    violations: &[f64],
    linear_violations: &[f64],
    weights: &[f64],
) -> f64 {
    let mut decrease = 0.0;
    for (i, (v, w)) in violations.iter().zip(weights).enumerate() {
        let lin = linear_violations.get(i).copied().unwrap_or(0.0);
        decrease += w * (v - lin).max(0.0);
    }
    grad_dot_step - decrease
}

/// Powell's rule per row: a weight below 1.1 |lambda_i| is raised to 1.5 times that (so that
/// the step is a descent direction with a margin); a larger weight moves half-way down to
/// that target, so that a multiplier spike of one degenerate QP does not stay in the merit
/// for the rest of the solve. Returns the largest weight and the row it belongs to.
pub fn update_weights(weights: &mut [f64], multipliers: &[f64]) -> (f64, usize) {
    let mut largest = (0.0f64, 0usize);
    for (i, (w, l)) in weights.iter_mut().zip(multipliers).enumerate() {
        let needed = 1.1 * l.abs() + 1e-8;
        let target = 1.5 * needed;
        *w = if *w < needed {
            target
        } else {
            target.max(0.5 * (*w + target))
        };
        if *w > largest.0 {
            largest = (*w, i);
        }
    }
    largest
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
    fn weights_follow_their_own_row_and_decay_after_a_spike() {
        let mut w = vec![0.0; 2];
        update_weights(&mut w, &[2.0, 1e6]);
        assert!(
            w[0] >= 2.2 && w[0] < 1e3,
            "row 0 keeps its own size: {}",
            w[0]
        );
        assert!(w[1] >= 1.1e6);
        // The spike is gone: row 1's weight halves its excess per update.
        let before = w[1];
        update_weights(&mut w, &[2.0, 1.0]);
        assert!(w[1] < 0.6 * before && w[1] > 1.65);
        // Descent: with w_i >= |lambda_i| the linearised decrease outweighs grad'd = sum
        // |lambda_i| v_i (the worst case of a QP step).
        let v = [0.5, 0.25];
        let lam = [2.0, 1.0];
        let mut w = vec![0.0; 2];
        update_weights(&mut w, &lam);
        let gd = lam[0] * v[0] + lam[1] * v[1];
        assert!(directional_derivative(gd, &v, &[], &w) < 0.0);
        assert_eq!(merit(1.0, &v, &[2.0, 4.0]), 3.0);
    }
}
