//! The KKT measures on the scaled problem and the termination tests built on them.
//!
//! Stationarity is || grad f + J' lambda + nu ||_inf / s_d with
//! s_d = max(s_max, (||lambda||_1 + ||nu||_1) / (m + n)) / s_max, s_max = 100 (as in
//! IPOPT), so that large multipliers of a degenerate problem do not make the test
//! unreachable. Primal feasibility is the largest violation of a constraint or bound;
//! complementarity the largest |multiplier| x distance to its bound (a multiplier on a side
//! without a finite bound counts with distance 1). This module knows nothing of QPs.
//!
//! The scaled measures are only as good as the scaling, which is chosen at the starting
//! point: an objective scaled by 1e-8 because its gradient was huge there, or a variable
//! scaled by a tiny guess, lets a point far from the optimum pass. So a point must also pass
//! the same tolerances in the *unscaled* measures (`unscaled_measures`), which are relative
//! to the sizes of the quantities in their own units: each stationarity component to the
//! largest of its terms (|df/dx_j|, |lambda_i dg_i/dx_j|, |nu_j|) or, where all are small, to
//! the gradient that would change the objective by 100 % over the variable's own size
//! (max(|f|, 1) / max(|x_j|, nominal_j)); a violation to the size of its bound, its value
//! and its sensitivity (how much it moves when a variable moves by its nominal, as
//! verification measures rows; rows with a declared nominal: to the nominal, as scaled);
//! complementarity to max(|f|, 1).

// Loops index several parallel arrays (rows, bounds, scale factors) at once.
#![allow(clippy::needless_range_loop)]

use crate::nlp::CscPattern;

/// Scaled KKT measures at one point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KktMeasures {
    pub primal: f64,
    pub stationarity: f64,
    pub complementarity: f64,
}

/// The scaled measures and the unscaled ones (module doc) at one point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BothMeasures {
    pub scaled: KktMeasures,
    pub unscaled: KktMeasures,
    /// The largest multiplier term |lambda_i dg_i/dx_j| (or |nu_j|) over the largest
    /// objective gradient component: far above 1 where the constraint qualification fails
    /// (a cusp, dependent active gradients) and the KKT test is met only by huge multipliers
    /// that cancel each other.
    pub multiplier_ratio: f64,
}

/// Which level a point reaches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KktLevel {
    Converged,
    Acceptable,
    No,
}

/// Largest violation and l1 violation of `lower <= v <= upper`.
pub fn violation(v: &[f64], lower: &[f64], upper: &[f64]) -> (f64, f64) {
    let mut max = 0.0f64;
    let mut sum = 0.0;
    for i in 0..v.len() {
        let e = (lower[i] - v[i]).max(v[i] - upper[i]).max(0.0);
        max = max.max(e);
        sum += e;
    }
    (max, sum)
}

/// grad + J' lambda + nu (the Lagrangian gradient, with bound multipliers when given).
pub fn lagrangian_gradient(
    grad: &[f64],
    pattern: &CscPattern,
    jac_values: &[f64],
    lambda: &[f64],
    nu: Option<&[f64]>,
    out: &mut [f64],
) {
    for j in 0..pattern.n_cols {
        let mut r = grad[j];
        for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
            r += jac_values[k] * lambda[pattern.row_idx[k]];
        }
        if let Some(nu) = nu {
            r += nu[j];
        }
        out[j] = r;
    }
}

fn complementarity(value: f64, lower: f64, upper: f64, multiplier: f64) -> f64 {
    if lower == upper {
        return 0.0;
    }
    let distance = |bound: f64, gap: f64| if bound.is_finite() { gap.abs() } else { 1.0 };
    if multiplier > 0.0 {
        multiplier * distance(upper, upper - value)
    } else if multiplier < 0.0 {
        -multiplier * distance(lower, value - lower)
    } else {
        0.0
    }
}

/// The largest |multiplier| x distance to its bound over rows and variables.
fn largest_complementarity(point: &KktPoint<'_>, bounds: &KktBounds<'_>) -> f64 {
    let rows = (0..point.g.len()).map(|i| {
        complementarity(
            point.g[i],
            bounds.g_lower[i],
            bounds.g_upper[i],
            point.lambda[i],
        )
    });
    let vars = (0..point.x.len()).map(|j| {
        complementarity(
            point.x[j],
            bounds.x_lower[j],
            bounds.x_upper[j],
            point.nu[j],
        )
    });
    rows.chain(vars).fold(0.0, f64::max)
}

/// The point data the measures need (all scaled).
pub struct KktPoint<'a> {
    pub x: &'a [f64],
    /// The scaled objective (for the unscaled measures' sizes).
    pub f_scaled: f64,
    pub g: &'a [f64],
    pub grad: &'a [f64],
    pub jac_values: &'a [f64],
    pub lambda: &'a [f64],
    pub nu: &'a [f64],
}

pub struct KktBounds<'a> {
    pub pattern: &'a CscPattern,
    pub x_lower: &'a [f64],
    pub x_upper: &'a [f64],
    pub g_lower: &'a [f64],
    pub g_upper: &'a [f64],
}

/// The scaled measures, from the Lagrangian gradient `residual` at the point.
fn scaled_measures(point: &KktPoint<'_>, bounds: &KktBounds<'_>, residual: &[f64]) -> KktMeasures {
    let n = point.x.len();
    let m = point.g.len();
    let (g_viol, _) = violation(point.g, bounds.g_lower, bounds.g_upper);
    let (x_viol, _) = violation(point.x, bounds.x_lower, bounds.x_upper);
    let largest = residual.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let s_max: f64 = 100.0;
    let multiplier_mean = (point.lambda.iter().map(|v| v.abs()).sum::<f64>()
        + point.nu.iter().map(|v| v.abs()).sum::<f64>())
        / ((m + n).max(1) as f64);
    let s_d = s_max.max(multiplier_mean) / s_max;
    KktMeasures {
        primal: g_viol.max(x_viol),
        stationarity: largest / s_d,
        complementarity: largest_complementarity(point, bounds),
    }
}

/// What the unscaled measures need beyond the scaled point: the scale factors.
pub struct UnscaledView<'a> {
    pub obj_scale: f64,
    pub var_scale: &'a [f64],
    pub con_scale: &'a [f64],
    /// Rows whose factor is 1 / a declared nominal (their scaled violation is already in
    /// the row's own scale).
    pub row_from_nominal: &'a [bool],
}

/// Buffers of the measures, kept by the caller (the measures run twice an iteration).
pub struct KktWork {
    /// The Lagrangian gradient, one per variable.
    residual: Vec<f64>,
    /// Each row's sensitivity, one per row.
    row_size: Vec<f64>,
}

impl KktWork {
    /// The Lagrangian gradient (scaled) of the last measured point, one per variable.
    pub fn residual(&self) -> &[f64] {
        &self.residual
    }

    pub fn new(n_vars: usize, n_cons: usize) -> KktWork {
        KktWork {
            residual: vec![0.0; n_vars],
            row_size: vec![0.0; n_cons],
        }
    }
}

/// Infinite measures: what a point with a non-finite value or multiplier gets, so that no
/// max-fold drops a NaN and passes it.
const UNUSABLE: KktMeasures = KktMeasures {
    primal: f64::INFINITY,
    stationarity: f64::INFINITY,
    complementarity: f64::INFINITY,
};

/// Both sets of measures at one point, and the multiplier ratio.
pub fn both_measures(
    point: &KktPoint<'_>,
    bounds: &KktBounds<'_>,
    view: &UnscaledView<'_>,
    work: &mut KktWork,
) -> BothMeasures {
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !(finite(point.x)
        && finite(point.g)
        && finite(point.grad)
        && finite(point.jac_values)
        && finite(point.lambda)
        && finite(point.nu)
        && point.f_scaled.is_finite())
    {
        return BothMeasures {
            scaled: UNUSABLE,
            unscaled: UNUSABLE,
            multiplier_ratio: f64::INFINITY,
        };
    }
    lagrangian_gradient(
        point.grad,
        bounds.pattern,
        point.jac_values,
        point.lambda,
        Some(point.nu),
        &mut work.residual,
    );
    let (unscaled, largest_term) = unscaled_measures(point, bounds, view, work);
    let largest_gradient = point.grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    BothMeasures {
        scaled: scaled_measures(point, bounds, &work.residual),
        unscaled,
        // A gradient below 1e-6 (scaled: the tolerance's size) is no reference; there the
        // multipliers are compared with 1e-6 itself.
        multiplier_ratio: largest_term / largest_gradient.max(1e-6),
    }
}

/// The measures of module doc's second paragraph, from the scaled point and its Lagrangian
/// gradient (`work.residual`); also the largest multiplier term |lambda_i dg_i/dx_j|, |nu_j|.
fn unscaled_measures(
    point: &KktPoint<'_>,
    bounds: &KktBounds<'_>,
    view: &UnscaledView<'_>,
    work: &mut KktWork,
) -> (KktMeasures, f64) {
    let n = point.x.len();
    let m = point.g.len();
    let s_f = view.obj_scale;
    let f = point.f_scaled / s_f;
    let f_size = f.abs().max(1.0);
    // Stationarity: all terms of component j carry the same factor 1 / (s_f D_j) in the
    // unscaled problem, so their ratios are taken in the scaled one. The same pass gives
    // each row's sensitivity (scaled): how much it changes when one variable moves by its
    // nominal value, max_j |dg~_i/dx~_j|, as verification measures a row.
    work.row_size.iter_mut().for_each(|v| *v = 0.0);
    let mut stationarity = 0.0f64;
    let mut largest_term = 0.0f64;
    for j in 0..n {
        let mut size = point.grad[j].abs().max(point.nu[j].abs());
        largest_term = largest_term.max(point.nu[j].abs());
        for k in bounds.pattern.col_ptr[j]..bounds.pattern.col_ptr[j + 1] {
            let i = bounds.pattern.row_idx[k];
            let term = (point.jac_values[k] * point.lambda[i]).abs();
            size = size.max(term);
            largest_term = largest_term.max(term);
            work.row_size[i] = work.row_size[i].max(point.jac_values[k].abs());
        }
        let floor = s_f * f_size / point.x[j].abs().max(1.0);
        stationarity = stationarity.max(work.residual[j].abs() / size.max(floor));
    }
    let mut primal = 0.0f64;
    for i in 0..m {
        let (lo, hi, v) = (bounds.g_lower[i], bounds.g_upper[i], point.g[i]);
        let e = (lo - v).max(v - hi);
        if e <= 0.0 {
            continue;
        }
        let relative = if view.row_from_nominal.get(i).copied().unwrap_or(false) {
            e
        } else {
            let bound = if v < lo { lo } else { hi };
            let c = view.con_scale[i];
            (e / c)
                / (bound / c)
                    .abs()
                    .max((v / c).abs())
                    .max(work.row_size[i] / c)
                    .max(1.0)
        };
        primal = primal.max(relative);
    }
    for j in 0..n {
        let (lo, hi, v) = (bounds.x_lower[j], bounds.x_upper[j], point.x[j]);
        let e = (lo - v).max(v - hi);
        if e > 0.0 {
            let d = view.var_scale[j];
            let bound = if v < lo { lo } else { hi };
            primal = primal.max((e * d) / ((bound * d).abs().max((v * d).abs()).max(1.0)));
        }
    }
    let comp = largest_complementarity(point, bounds);
    let measures = KktMeasures {
        primal,
        stationarity,
        complementarity: comp / (s_f * f_size),
    };
    (measures, largest_term)
}

/// A multiplier ratio (`BothMeasures`) above this marks a point that is not a regular KKT
/// point: HS013's cusp converges with a ratio of 1e11, the missions' optima stay below 1e3.
pub const IRREGULAR: f64 = 1e8;

/// Tolerances of the convergence test; the acceptable level multiplies them by `factor`
/// (the feasibility tolerance by its square root).
pub struct KktTolerances {
    pub stationarity: f64,
    pub feasibility: f64,
    pub complementarity: f64,
    pub acceptable_factor: f64,
}

impl KktTolerances {
    /// The level both the scaled and the unscaled measures reach.
    pub fn level_of_both(&self, m: &BothMeasures) -> KktLevel {
        match (self.level(&m.scaled), self.level(&m.unscaled)) {
            // Met only through huge multipliers: not a regular KKT point, at most acceptable.
            (KktLevel::Converged, KktLevel::Converged) if m.multiplier_ratio > IRREGULAR => {
                KktLevel::Acceptable
            }
            (KktLevel::Converged, KktLevel::Converged) => KktLevel::Converged,
            (KktLevel::No, _) | (_, KktLevel::No) => KktLevel::No,
            _ => KktLevel::Acceptable,
        }
    }

    pub fn level(&self, m: &KktMeasures) -> KktLevel {
        if m.primal <= self.feasibility
            && m.stationarity <= self.stationarity
            && m.complementarity <= self.complementarity
        {
            KktLevel::Converged
        } else if m.primal <= self.feasibility * self.acceptable_factor.sqrt()
            && m.stationarity <= self.stationarity * self.acceptable_factor
            && m.complementarity <= self.complementarity * self.acceptable_factor
        {
            KktLevel::Acceptable
        } else {
            KktLevel::No
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity_view(n: usize, m: usize) -> (Vec<f64>, Vec<f64>, Vec<bool>) {
        (vec![1.0; n], vec![1.0; m], vec![false; m])
    }

    #[test]
    fn measures_of_a_known_kkt_point() {
        // min x0 + x1 s.t. x0^2 + x1^2 <= 2 at x = (-1, -1): grad = (1, 1), J = (-2, -2),
        // lambda = 0.5 (upper bound active), nu = 0.
        let pattern = CscPattern::from_triplets(1, 2, &[(0, 0), (0, 1)]);
        let point = KktPoint {
            x: &[-1.0, -1.0],
            f_scaled: -2.0,
            g: &[2.0],
            grad: &[1.0, 1.0],
            jac_values: &[-2.0, -2.0],
            lambda: &[0.5],
            nu: &[0.0, 0.0],
        };
        let bounds = KktBounds {
            pattern: &pattern,
            x_lower: &[f64::NEG_INFINITY; 2],
            x_upper: &[f64::INFINITY; 2],
            g_lower: &[f64::NEG_INFINITY],
            g_upper: &[2.0],
        };
        let (d, c, r) = identity_view(2, 1);
        let view = UnscaledView {
            obj_scale: 1.0,
            var_scale: &d,
            con_scale: &c,
            row_from_nominal: &r,
        };
        let mut work = KktWork::new(2, 1);
        let m = both_measures(&point, &bounds, &view, &mut work);
        let zero = KktMeasures {
            primal: 0.0,
            stationarity: 0.0,
            complementarity: 0.0,
        };
        assert_eq!(m.scaled, zero);
        assert_eq!(m.unscaled, zero);
        // A wrong-signed multiplier shows up in complementarity (no lower bound: distance 1).
        let wrong = KktPoint {
            lambda: &[-0.5],
            ..point
        };
        let m = both_measures(&wrong, &bounds, &view, &mut work);
        assert_eq!(m.scaled.complementarity, 0.5);
        assert_eq!(m.scaled.stationarity, 2.0);
        // A NaN multiplier makes every measure infinite: it never passes.
        let nan = KktPoint {
            lambda: &[f64::NAN],
            ..point
        };
        let m = both_measures(&nan, &bounds, &view, &mut work);
        assert_eq!(m.scaled, UNUSABLE);
        assert_eq!(m.unscaled, UNUSABLE);
        let tolerances = KktTolerances {
            stationarity: 1e-6,
            feasibility: 1e-8,
            complementarity: 1e-6,
            acceptable_factor: 1e3,
        };
        assert_eq!(tolerances.level_of_both(&m), KktLevel::No);
    }

    /// The unscaled measures against a hand computation in the unscaled problem. Unscaled:
    /// min 1000 x s.t. x >= 1 at x = 0.999 (violated by 1e-3), lambda = -999 (so the
    /// Lagrangian gradient is 1000 - 999 = 1). Scales: s_f = 1e-3, D = 2, c = 0.5.
    ///   stationarity: 1 / max(|df/dx| = 1000, |lambda dg/dx| = 999,
    ///                         max(|f|, 1) / max(|x|, D) = 999 / 2) = 1e-3;
    ///   feasibility: 1e-3 / max(1, |bound| = 1, |g| = 0.999, |dg/dx| D = 2) = 5e-4;
    ///   complementarity: |lambda| |g - bound| / max(|f|, 1) = 999 * 1e-3 / 999 = 1e-3.
    #[test]
    fn unscaled_measures_match_the_unscaled_problem() {
        let (s_f, d, c) = (1e-3, 2.0, 0.5);
        let (x, f, g, grad, jac, lambda) = (0.999, 999.0, 0.999, 1000.0, 1.0, -999.0);
        let pattern = CscPattern::from_triplets(1, 1, &[(0, 0)]);
        let point = KktPoint {
            x: &[x / d],
            f_scaled: s_f * f,
            g: &[c * g],
            grad: &[s_f * d * grad],
            jac_values: &[c * jac * d],
            lambda: &[lambda * s_f / c],
            nu: &[0.0],
        };
        let bounds = KktBounds {
            pattern: &pattern,
            x_lower: &[f64::NEG_INFINITY],
            x_upper: &[f64::INFINITY],
            g_lower: &[c * 1.0],
            g_upper: &[f64::INFINITY],
        };
        let view = UnscaledView {
            obj_scale: s_f,
            var_scale: &[d],
            con_scale: &[c],
            row_from_nominal: &[false],
        };
        let mut work = KktWork::new(1, 1);
        let m = both_measures(&point, &bounds, &view, &mut work).unscaled;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        assert!(close(m.stationarity, 1e-3), "{m:?}");
        assert!(close(m.primal, 5e-4), "{m:?}");
        assert!(close(m.complementarity, 1e-3), "{m:?}");
    }
}
