//! Interpolating cubic splines on uniform grids: the 1-D C2 spline behind the upper atmosphere
//! and the 80–86 km molar-mass ratio, and the periodic cubic B-spline prefilter behind the coast
//! field.
//!
//! Pure numerics: knows nothing of what the tabulated quantities mean.

/// How a 1-D spline ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EndCondition {
    /// Zero second derivative at the end.
    Natural,
    /// Prescribed first derivative at the end (per unit of the abscissa).
    Slope(f64),
}

/// A C2 cubic spline through values on the uniform grid `x0 + k * step`, k = 0..n.
#[derive(Clone, Debug)]
pub struct UniformSpline {
    x0: f64,
    step: f64,
    values: Vec<f64>,
    /// Second derivatives at the knots.
    curvatures: Vec<f64>,
}

/// Value and first two derivatives of a 1-D function at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet {
    pub value: f64,
    pub d1: f64,
    pub d2: f64,
}

impl UniformSpline {
    /// Builds the spline; `values` needs at least 2 entries and `step > 0` (checked by the
    /// callers, which build it from their own constant tables).
    pub fn new(
        x0: f64,
        step: f64,
        values: Vec<f64>,
        start: EndCondition,
        end: EndCondition,
    ) -> Self {
        let n = values.len();
        let inv_h2 = 6.0 / (step * step);
        // Tridiagonal system sub[k] m[k-1] + diag[k] m[k] + sup[k] m[k+1] = rhs[k].
        let mut sub = vec![1.0; n];
        let mut diag = vec![4.0; n];
        let mut sup = vec![1.0; n];
        let mut rhs = vec![0.0; n];
        for k in 1..n - 1 {
            rhs[k] = inv_h2 * (values[k - 1] - 2.0 * values[k] + values[k + 1]);
        }
        match start {
            EndCondition::Natural => {
                diag[0] = 1.0;
                sup[0] = 0.0;
                rhs[0] = 0.0;
            }
            EndCondition::Slope(slope) => {
                diag[0] = 2.0;
                sup[0] = 1.0;
                rhs[0] = 6.0 / step * ((values[1] - values[0]) / step - slope);
            }
        }
        match end {
            EndCondition::Natural => {
                diag[n - 1] = 1.0;
                sub[n - 1] = 0.0;
                rhs[n - 1] = 0.0;
            }
            EndCondition::Slope(slope) => {
                diag[n - 1] = 2.0;
                sub[n - 1] = 1.0;
                rhs[n - 1] = 6.0 / step * (slope - (values[n - 1] - values[n - 2]) / step);
            }
        }
        // Thomas algorithm: the matrix is strictly diagonally dominant, no pivoting needed.
        for k in 1..n {
            let factor = sub[k] / diag[k - 1];
            diag[k] -= factor * sup[k - 1];
            rhs[k] -= factor * rhs[k - 1];
        }
        let mut curvatures = vec![0.0; n];
        curvatures[n - 1] = rhs[n - 1] / diag[n - 1];
        for k in (0..n - 1).rev() {
            curvatures[k] = (rhs[k] - sup[k] * curvatures[k + 1]) / diag[k];
        }
        UniformSpline {
            x0,
            step,
            values,
            curvatures,
        }
    }

    /// First knot.
    pub fn x_start(&self) -> f64 {
        self.x0
    }

    /// Last knot.
    pub fn x_end(&self) -> f64 {
        self.x0 + self.step * (self.values.len() - 1) as f64
    }

    /// Value and derivatives at `x`, which the caller keeps inside [x_start, x_end] (points
    /// outside are evaluated on the end cubic, still finite).
    pub fn eval(&self, x: f64) -> Jet {
        let n_intervals = self.values.len() - 1;
        let position = (x - self.x0) / self.step;
        let k = (position.floor().max(0.0) as usize).min(n_intervals - 1);
        let t = position - k as f64;
        let a = 1.0 - t;
        let b = t;
        let (y0, y1) = (self.values[k], self.values[k + 1]);
        let (m0, m1) = (self.curvatures[k], self.curvatures[k + 1]);
        let h = self.step;
        Jet {
            value: a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0,
            d1: (y1 - y0) / h + (-(3.0 * a * a - 1.0) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0,
            d2: a * m0 + b * m1,
        }
    }
}

/// Turns samples on a periodic uniform grid into cubic B-spline coefficients in place, so that
/// the B-spline through the coefficients interpolates the samples: solves the circulant system
/// (c[k-1] + 4 c[k] + c[k+1]) / 6 = s[k] with the recursive filter of Unser et al. (pole
/// z = sqrt(3) - 2), exact up to z^n (negligible for n > 40, and computed in full below that).
pub fn periodic_bspline_prefilter(samples: &mut [f64]) {
    let n = samples.len();
    if n < 3 {
        return;
    }
    let pole = 3.0_f64.sqrt() - 2.0;
    let gain = (1.0 - pole) * (1.0 - 1.0 / pole);
    for sample in samples.iter_mut() {
        *sample *= gain;
    }
    // Causal initial value: sum over one period of the periodic extension, c+[0] =
    // (sum_{k=0}^{n-1} z^k s[-k]) / (1 - z^n).
    let mut causal_start = samples[0];
    let mut power = pole;
    for k in 1..n {
        causal_start += power * samples[n - k];
        power *= pole;
    }
    samples[0] = causal_start / (1.0 - power);
    for k in 1..n {
        samples[k] += pole * samples[k - 1];
    }
    // Anticausal initial value: c-[n-1] = -z/(1 - z^n) * sum_{k=0}^{n-1} z^k c+[k mod n].
    let mut anticausal = samples[n - 1];
    let mut power = pole;
    for sample in samples.iter().take(n - 1) {
        anticausal += power * sample;
        power *= pole;
    }
    samples[n - 1] = -pole * anticausal / (1.0 - power);
    for k in (0..n - 1).rev() {
        samples[k] = pole * (samples[k + 1] - samples[k]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_reproduces_cubic_with_exact_end_slopes() {
        let f = |x: f64| 0.5 * x * x * x - 2.0 * x * x + x - 3.0;
        let df = |x: f64| 1.5 * x * x - 4.0 * x + 1.0;
        let d2f = |x: f64| 3.0 * x - 4.0;
        let values: Vec<f64> = (0..11).map(|k| f(-1.0 + 0.3 * k as f64)).collect();
        let spline = UniformSpline::new(
            -1.0,
            0.3,
            values,
            EndCondition::Slope(df(-1.0)),
            EndCondition::Slope(df(2.0)),
        );
        for x in [-1.0, -0.77, 0.0, 0.5, 1.234, 2.0] {
            let jet = spline.eval(x);
            assert!((jet.value - f(x)).abs() < 1e-12, "value at {x}");
            assert!((jet.d1 - df(x)).abs() < 1e-11, "slope at {x}");
            assert!((jet.d2 - d2f(x)).abs() < 1e-10, "curvature at {x}");
        }
    }

    #[test]
    fn natural_spline_has_zero_end_curvature_and_interpolates() {
        let values: Vec<f64> = (0..8).map(|k| (k as f64 * 0.7).sin()).collect();
        let spline = UniformSpline::new(
            0.0,
            0.7,
            values.clone(),
            EndCondition::Natural,
            EndCondition::Natural,
        );
        assert!(spline.eval(0.0).d2.abs() < 1e-14);
        assert!(spline.eval(spline.x_end()).d2.abs() < 1e-12);
        for (k, value) in values.iter().enumerate() {
            assert!((spline.eval(0.7 * k as f64).value - value).abs() < 1e-13);
        }
    }

    #[test]
    fn periodic_prefilter_inverts_the_bspline_sampling() {
        for n in [3usize, 5, 16, 100] {
            let samples: Vec<f64> = (0..n)
                .map(|k| ((k * 7 % n) as f64).cos() + k as f64 * 0.1)
                .collect();
            let mut coefficients = samples.clone();
            periodic_bspline_prefilter(&mut coefficients);
            for k in 0..n {
                let resampled = (coefficients[(k + n - 1) % n]
                    + 4.0 * coefficients[k]
                    + coefficients[(k + 1) % n])
                    / 6.0;
                assert!((resampled - samples[k]).abs() < 1e-12, "n {n} k {k}");
            }
        }
    }
}
