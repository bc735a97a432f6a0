//! Interpolation tables: 1-D and 2-D, with their value, first and second derivatives.
//!
//! Every kind is a piecewise Hermite form over the grid cells: on a cell of width `h`, with
//! `t = (x - x_i) / h`, the value is `y_i H00(t) + y_{i+1} H01(t) + h m_i H10(t) + h m_{i+1} H11(t)`
//! with the knot slopes `m` chosen by the kind:
//!
//! * `Linear`: the basis is `1 - t`, `t` (continuous, kinks at the knots; bilinear in 2-D).
//! * `Pchip`: Fritsch–Carlson monotone cubic (C1): interior slopes are the weighted harmonic mean
//!   of the neighbouring secants (zero at a local extremum), end slopes the three-point formula
//!   with its monotonicity fixes (as in Fritsch & Carlson 1980 and SciPy's `PchipInterpolator`).
//!   In 2-D, bicubic Hermite (C1): `z_x` and `z_y` are the 1-D pchip slopes along each grid
//!   line, the cross derivative `z_xy` the three-point finite difference of `z_x` along y.
//! * `Spline`: natural cubic spline (C2, second derivative zero at both ends); 1-D only.
//!
//! Outside the grid, per table: `Clamp` holds the end value (derivative zero), `Extrapolate`
//! continues the end cell — linearly for `Linear`; for the cubic kinds along the tangent at the
//! end knot (value and slope continuous; for the natural spline also the zero curvature) rather
//! than the cubic itself, which would grow without bound — and `Strict` is an evaluation error
//! naming the table and the value.
//!
//! This file knows nothing of the language or of CSV files: it takes validated numbers.

use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Interpolation {
    Linear,
    Pchip,
    Spline,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Outside {
    Clamp,
    Extrapolate,
    Strict,
}

/// Why a table could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TableError {
    #[error("table `{table}`: axis {axis} needs at least 2 values, found {found}")]
    TooFewKnots {
        table: String,
        axis: usize,
        found: usize,
    },
    #[error("table `{table}`: axis {axis} must increase strictly (value {index} is {value})")]
    NotIncreasing {
        table: String,
        axis: usize,
        index: usize,
        value: f64,
    },
    #[error("table `{table}`: expected {expected} values, found {found}")]
    WrongLength {
        table: String,
        expected: usize,
        found: usize,
    },
    #[error("table `{table}`: value {index} is not finite")]
    NotFinite { table: String, index: usize },
    #[error("table `{table}`: natural spline interpolation is 1-D only")]
    SplineIn2d { table: String },
}

/// A 1-D or 2-D interpolation table with precomputed knot slopes.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    name: String,
    interpolation: Interpolation,
    outside: Outside,
    /// One axis (1-D) or two (2-D), each strictly increasing.
    axes: Vec<Vec<f64>>,
    /// Values at the knots; 2-D: row-major, `values[i * n_y + j]` at `(x_i, y_j)`.
    values: Vec<f64>,
    /// Knot slopes along the first axis (same layout as `values`); empty for `Linear`.
    slope_x: Vec<f64>,
    /// 2-D cubic only: slopes along the second axis and cross derivatives.
    slope_y: Vec<f64>,
    slope_xy: Vec<f64>,
}

impl Table {
    /// A 1-D table `y(x)`.
    pub fn new_1d(
        name: &str,
        x: Vec<f64>,
        y: Vec<f64>,
        interpolation: Interpolation,
        outside: Outside,
    ) -> Result<Table, TableError> {
        check_axis(name, 0, &x)?;
        check_values(name, x.len(), &y)?;
        let slope_x = match interpolation {
            Interpolation::Linear => Vec::new(),
            Interpolation::Pchip => pchip_slopes(&x, &y),
            Interpolation::Spline => natural_spline_slopes(&x, &y),
        };
        Ok(Table {
            name: name.to_string(),
            interpolation,
            outside,
            axes: vec![x],
            values: y,
            slope_x,
            slope_y: Vec::new(),
            slope_xy: Vec::new(),
        })
    }

    /// A 2-D table `z(x, y)` with `z[i * y.len() + j]` at `(x[i], y[j])`.
    pub fn new_2d(
        name: &str,
        x: Vec<f64>,
        y: Vec<f64>,
        z: Vec<f64>,
        interpolation: Interpolation,
        outside: Outside,
    ) -> Result<Table, TableError> {
        check_axis(name, 0, &x)?;
        check_axis(name, 1, &y)?;
        check_values(name, x.len() * y.len(), &z)?;
        let (nx, ny) = (x.len(), y.len());
        let (mut slope_x, mut slope_y, mut slope_xy) = (Vec::new(), Vec::new(), Vec::new());
        match interpolation {
            Interpolation::Linear => {}
            Interpolation::Spline => {
                return Err(TableError::SplineIn2d {
                    table: name.to_string(),
                })
            }
            Interpolation::Pchip => {
                slope_x = vec![0.0; nx * ny];
                slope_y = vec![0.0; nx * ny];
                slope_xy = vec![0.0; nx * ny];
                for j in 0..ny {
                    let column: Vec<f64> = (0..nx).map(|i| z[i * ny + j]).collect();
                    for (i, m) in pchip_slopes(&x, &column).into_iter().enumerate() {
                        slope_x[i * ny + j] = m;
                    }
                }
                for i in 0..nx {
                    let row = &z[i * ny..(i + 1) * ny];
                    slope_y[i * ny..(i + 1) * ny].copy_from_slice(&pchip_slopes(&y, row));
                    let row_x = &slope_x[i * ny..(i + 1) * ny];
                    slope_xy[i * ny..(i + 1) * ny].copy_from_slice(&three_point_slopes(&y, row_x));
                }
            }
        }
        Ok(Table {
            name: name.to_string(),
            interpolation,
            outside,
            axes: vec![x, y],
            values: z,
            slope_x,
            slope_y,
            slope_xy,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// The knots of axis `i` (empty if there is no such axis).
    pub fn axis(&self, i: usize) -> &[f64] {
        self.axes.get(i).map_or(&[], |a| a.as_slice())
    }

    pub fn n_args(&self) -> usize {
        self.axes.len()
    }

    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    pub fn outside(&self) -> Outside {
        self.outside
    }

    /// Whether the second partial (i, j), i >= j, can be nonzero.
    pub fn has_second_partial(&self, i: usize, j: usize) -> bool {
        match self.interpolation {
            // Piecewise linear in each argument: only the bilinear cross term survives.
            Interpolation::Linear => i != j,
            _ => true,
        }
    }

    /// Value at `args`, with the gradient in `d[..n]` and the Hessian lower triangle in
    /// `dd[..n(n+1)/2]` when asked. `Err` only for a `Strict` table outside its grid.
    pub fn eval(
        &self,
        args: &[f64],
        want_first: bool,
        want_second: bool,
        d: &mut [f64],
        dd: &mut [f64],
    ) -> Result<f64, String> {
        let cubic = self.interpolation != Interpolation::Linear;
        let bx = self.axis_basis(0, args[0], cubic)?;
        if self.axes.len() == 1 {
            let i = bx.cell;
            let c = [
                self.values[i],
                self.values[i + 1],
                if cubic { bx.h * self.slope_x[i] } else { 0.0 },
                if cubic {
                    bx.h * self.slope_x[i + 1]
                } else {
                    0.0
                },
            ];
            let value = dot4(&c, &bx.value);
            if want_first {
                d[0] = dot4(&c, &bx.first);
            }
            if want_second {
                dd[0] = dot4(&c, &bx.second);
            }
            return Ok(value);
        }
        let by = self.axis_basis(1, args[1], cubic)?;
        let ny = self.axes[1].len();
        let (i, j) = (bx.cell, by.cell);
        // Coefficients c[a][b] against basis a in x and b in y (0, 1: values; 2, 3: slopes).
        let mut c = [[0.0; 4]; 4];
        for a in 0..2 {
            for b in 0..2 {
                let k = (i + a) * ny + (j + b);
                c[a][b] = self.values[k];
                if cubic {
                    c[a + 2][b] = bx.h * self.slope_x[k];
                    c[a][b + 2] = by.h * self.slope_y[k];
                    c[a + 2][b + 2] = bx.h * by.h * self.slope_xy[k];
                }
            }
        }
        let sum = |wx: &[f64; 4], wy: &[f64; 4]| -> f64 {
            let mut s = 0.0;
            for a in 0..4 {
                s += wx[a] * dot4(&c[a], wy);
            }
            s
        };
        let value = sum(&bx.value, &by.value);
        if want_first {
            d[0] = sum(&bx.first, &by.value);
            d[1] = sum(&bx.value, &by.first);
        }
        if want_second {
            dd[0] = sum(&bx.second, &by.value);
            dd[1] = sum(&bx.first, &by.first);
            dd[2] = sum(&bx.value, &by.second);
        }
        Ok(value)
    }

    /// The cell containing `x` on axis `axis` and the basis weights there (derivatives with
    /// respect to `x`, i.e. already divided by the cell width), outside behaviour applied.
    fn axis_basis(&self, axis: usize, x: f64, cubic: bool) -> Result<Basis, String> {
        let knots = &self.axes[axis];
        let n = knots.len();
        let (lo, hi) = (knots[0], knots[n - 1]);
        if x.is_nan() {
            return Err(format!(
                "table `{}`: argument {} is NaN",
                self.name,
                axis + 1
            ));
        }
        let below = x < lo;
        let above = x > hi;
        if (below || above) && self.outside == Outside::Strict {
            return Err(format!(
                "table `{}`: argument {} = {} is outside [{}, {}]",
                self.name,
                axis + 1,
                x,
                lo,
                hi
            ));
        }
        // Cell index by binary search: the last knot <= x, kept inside 0..n-1.
        let cell = match knots.partition_point(|&k| k <= x) {
            0 => 0,
            p => (p - 1).min(n - 2),
        };
        let h = knots[cell + 1] - knots[cell];
        if !(below || above) {
            return Ok(Basis::at(cell, h, (x - knots[cell]) / h, cubic));
        }
        let t_end = if below { 0.0 } else { 1.0 };
        let end = Basis::at(cell, h, t_end, cubic);
        match self.outside {
            Outside::Clamp => Ok(Basis {
                first: [0.0; 4],
                second: [0.0; 4],
                ..end
            }),
            _ => {
                // Tangent continuation: B(x) = B(x_end) + B'(x_end) (x - x_end).
                let dx = x - if below { lo } else { hi };
                let mut value = end.value;
                for (v, d) in value.iter_mut().zip(end.first.iter()) {
                    *v += d * dx;
                }
                Ok(Basis {
                    value,
                    second: [0.0; 4],
                    ..end
                })
            }
        }
    }
}

/// Basis weights on one axis: 0 and 1 weigh the values at the cell's left and right knots,
/// 2 and 3 the slopes times the cell width.
struct Basis {
    cell: usize,
    h: f64,
    value: [f64; 4],
    first: [f64; 4],
    second: [f64; 4],
}

impl Basis {
    fn at(cell: usize, h: f64, t: f64, cubic: bool) -> Basis {
        if !cubic {
            return Basis {
                cell,
                h,
                value: [1.0 - t, t, 0.0, 0.0],
                first: [-1.0 / h, 1.0 / h, 0.0, 0.0],
                second: [0.0; 4],
            };
        }
        let (t2, t3) = (t * t, t * t * t);
        let value = [
            2.0 * t3 - 3.0 * t2 + 1.0,
            -2.0 * t3 + 3.0 * t2,
            t3 - 2.0 * t2 + t,
            t3 - t2,
        ];
        let dt = [
            6.0 * t2 - 6.0 * t,
            -6.0 * t2 + 6.0 * t,
            3.0 * t2 - 4.0 * t + 1.0,
            3.0 * t2 - 2.0 * t,
        ];
        let ddt = [
            12.0 * t - 6.0,
            -12.0 * t + 6.0,
            6.0 * t - 4.0,
            6.0 * t - 2.0,
        ];
        Basis {
            cell,
            h,
            value,
            first: dt.map(|v| v / h),
            second: ddt.map(|v| v / (h * h)),
        }
    }
}

fn dot4(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

fn check_axis(name: &str, axis: usize, knots: &[f64]) -> Result<(), TableError> {
    if knots.len() < 2 {
        return Err(TableError::TooFewKnots {
            table: name.to_string(),
            axis,
            found: knots.len(),
        });
    }
    for (index, &value) in knots.iter().enumerate() {
        if !value.is_finite() || (index > 0 && value <= knots[index - 1]) {
            return Err(TableError::NotIncreasing {
                table: name.to_string(),
                axis,
                index,
                value,
            });
        }
    }
    Ok(())
}

fn check_values(name: &str, expected: usize, values: &[f64]) -> Result<(), TableError> {
    if values.len() != expected {
        return Err(TableError::WrongLength {
            table: name.to_string(),
            expected,
            found: values.len(),
        });
    }
    if let Some(index) = values.iter().position(|v| !v.is_finite()) {
        return Err(TableError::NotFinite {
            table: name.to_string(),
            index,
        });
    }
    Ok(())
}

/// Fritsch–Carlson monotone knot slopes (the formulas of SciPy's `PchipInterpolator`).
pub fn pchip_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
    let delta: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    if n == 2 {
        return vec![delta[0]; 2];
    }
    let mut m = vec![0.0; n];
    for i in 1..n - 1 {
        let (d0, d1) = (delta[i - 1], delta[i]);
        if d0 * d1 > 0.0 {
            let w1 = 2.0 * h[i] + h[i - 1];
            let w2 = h[i] + 2.0 * h[i - 1];
            m[i] = (w1 + w2) / (w1 / d0 + w2 / d1);
        }
    }
    m[0] = pchip_end_slope(h[0], h[1], delta[0], delta[1]);
    m[n - 1] = pchip_end_slope(h[n - 2], h[n - 3], delta[n - 2], delta[n - 3]);
    m
}

/// The non-centred three-point end slope, with the monotonicity-preserving fixes.
fn pchip_end_slope(h0: f64, h1: f64, d0: f64, d1: f64) -> f64 {
    let m = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if m.signum() != d0.signum() || d0 == 0.0 {
        0.0
    } else if d0.signum() != d1.signum() && m.abs() > 3.0 * d0.abs() {
        3.0 * d0
    } else {
        m
    }
}

/// Knot slopes of the natural cubic spline (C2, zero second derivative at the ends), from the
/// tridiagonal system of second-derivative continuity, solved by the Thomas algorithm (the
/// matrix is strictly diagonally dominant, so no pivoting is needed).
pub fn natural_spline_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
    let delta: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    let (mut lower, mut diag, mut upper, mut rhs) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    diag[0] = 2.0;
    upper[0] = 1.0;
    rhs[0] = 3.0 * delta[0];
    for i in 1..n - 1 {
        lower[i] = h[i];
        diag[i] = 2.0 * (h[i - 1] + h[i]);
        upper[i] = h[i - 1];
        rhs[i] = 3.0 * (h[i] * delta[i - 1] + h[i - 1] * delta[i]);
    }
    lower[n - 1] = 1.0;
    diag[n - 1] = 2.0;
    rhs[n - 1] = 3.0 * delta[n - 2];
    for i in 1..n {
        let w = lower[i] / diag[i - 1];
        diag[i] -= w * upper[i - 1];
        rhs[i] -= w * rhs[i - 1];
    }
    let mut m = vec![0.0; n];
    m[n - 1] = rhs[n - 1] / diag[n - 1];
    for i in (0..n - 1).rev() {
        m[i] = (rhs[i] - upper[i] * m[i + 1]) / diag[i];
    }
    m
}

/// Three-point finite-difference slopes (weighted centred differences, one-sided at the ends).
fn three_point_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
    let delta: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    let mut m = vec![0.0; n];
    m[0] = delta[0];
    m[n - 1] = delta[n - 2];
    for i in 1..n - 1 {
        m[i] = (h[i] * delta[i - 1] + h[i - 1] * delta[i]) / (h[i - 1] + h[i]);
    }
    m
}

impl fmt::Display for Interpolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Interpolation::Linear => "linear",
            Interpolation::Pchip => "pchip",
            Interpolation::Spline => "spline",
        })
    }
}

impl fmt::Display for Outside {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Outside::Clamp => "clamp",
            Outside::Extrapolate => "extrapolate",
            Outside::Strict => "strict",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_table_interpolates_and_clamps() {
        let t = Table::new_1d(
            "t",
            vec![0.0, 1.0, 3.0],
            vec![0.0, 2.0, 6.0],
            Interpolation::Linear,
            Outside::Clamp,
        )
        .expect("valid table");
        let (mut d, mut dd) = ([0.0; 1], [0.0; 1]);
        assert_eq!(t.eval(&[0.5], true, true, &mut d, &mut dd), Ok(1.0));
        assert_eq!(d[0], 2.0);
        assert_eq!(t.eval(&[2.0], true, true, &mut d, &mut dd), Ok(4.0));
        assert_eq!(t.eval(&[5.0], true, true, &mut d, &mut dd), Ok(6.0));
        assert_eq!(d[0], 0.0);
    }

    #[test]
    fn extrapolation_continues_the_end_segment() {
        let t = Table::new_1d(
            "t",
            vec![0.0, 1.0],
            vec![1.0, 3.0],
            Interpolation::Linear,
            Outside::Extrapolate,
        )
        .expect("valid table");
        let (mut d, mut dd) = ([0.0; 1], [0.0; 1]);
        assert_eq!(t.eval(&[-1.0], true, true, &mut d, &mut dd), Ok(-1.0));
        assert_eq!(t.eval(&[2.0], true, true, &mut d, &mut dd), Ok(5.0));
    }

    #[test]
    fn strict_table_names_itself_and_the_value() {
        let t = Table::new_1d(
            "cd0",
            vec![0.0, 1.0],
            vec![1.0, 3.0],
            Interpolation::Pchip,
            Outside::Strict,
        )
        .expect("valid table");
        let (mut d, mut dd) = ([0.0; 1], [0.0; 1]);
        let err = t.eval(&[1.5], true, true, &mut d, &mut dd).unwrap_err();
        assert!(err.contains("`cd0`") && err.contains("1.5"), "{err}");
    }

    #[test]
    fn natural_spline_reproduces_a_line_and_has_zero_end_curvature() {
        let x = vec![0.0, 0.5, 2.0, 3.0];
        let m = natural_spline_slopes(&x, &[1.0, 2.0, 5.0, 7.0]);
        for v in m {
            assert!((v - 2.0).abs() < 1e-12);
        }
        let t = Table::new_1d(
            "s",
            x,
            vec![0.0, 1.0, -1.0, 2.0],
            Interpolation::Spline,
            Outside::Clamp,
        )
        .expect("valid");
        let (mut d, mut dd) = ([0.0; 1], [0.0; 1]);
        for end in [0.0, 3.0] {
            t.eval(&[end], true, true, &mut d, &mut dd).expect("inside");
            assert!(dd[0].abs() < 1e-12, "curvature {} at {end}", dd[0]);
        }
    }

    #[test]
    fn pchip_is_monotone_on_monotone_data() {
        let x = vec![0.0, 1.0, 2.0, 3.0, 4.0];
        let y = vec![0.0, 0.1, 0.2, 5.0, 5.1];
        let t = Table::new_1d("p", x, y, Interpolation::Pchip, Outside::Clamp).expect("valid");
        let (mut d, mut dd) = ([0.0; 1], [0.0; 1]);
        let mut previous = f64::NEG_INFINITY;
        for k in 0..=400 {
            let v = t
                .eval(&[k as f64 * 0.01], true, false, &mut d, &mut dd)
                .expect("inside");
            assert!(v >= previous - 1e-15 && d[0] >= -1e-15);
            previous = v;
        }
    }

    #[test]
    fn two_knots_are_the_straight_line_for_every_method() {
        // With two knots the pchip and natural-spline slopes are the secant: the cubic is the
        // line through the two points, as `linear` (the checker accepts two points for all).
        let line = |x: f64| 1.0 + 0.5 * (x + 2.0);
        for kind in [
            Interpolation::Linear,
            Interpolation::Pchip,
            Interpolation::Spline,
        ] {
            let t = Table::new_1d(
                "t",
                vec![-2.0, 2.0],
                vec![line(-2.0), line(2.0)],
                kind,
                Outside::Clamp,
            )
            .expect("valid");
            let (mut d, mut dd) = ([0.0; 1], [0.0; 1]);
            for x in [-2.0, -1.3, 0.0, 0.7, 2.0] {
                let v = t.eval(&[x], true, true, &mut d, &mut dd).expect("inside");
                assert!((v - line(x)).abs() < 1e-14, "{kind} at {x}: {v}");
                assert!(
                    (d[0] - 0.5).abs() < 1e-14 && dd[0].abs() < 1e-14,
                    "{kind} at {x}"
                );
            }
        }
        let t = Table::new_2d(
            "z",
            vec![0.0, 1.0],
            vec![0.0, 2.0],
            vec![0.0, 2.0, 1.0, 5.0],
            Interpolation::Pchip,
            Outside::Clamp,
        )
        .expect("valid");
        let (mut d, mut dd) = ([0.0; 2], [0.0; 3]);
        // The bilinear z = x + y + x y through the four corners.
        let v = t
            .eval(&[0.25, 1.5], true, true, &mut d, &mut dd)
            .expect("inside");
        assert!((v - (0.25 + 1.5 + 0.375)).abs() < 1e-14, "{v}");
        assert!((d[0] - 2.5).abs() < 1e-14 && (d[1] - 1.25).abs() < 1e-14);
        assert!(dd[0].abs() < 1e-14 && (dd[1] - 1.0).abs() < 1e-14 && dd[2].abs() < 1e-14);
    }

    #[test]
    fn bad_tables_are_errors() {
        assert!(matches!(
            Table::new_1d(
                "t",
                vec![0.0, 0.0],
                vec![1.0, 2.0],
                Interpolation::Linear,
                Outside::Clamp
            ),
            Err(TableError::NotIncreasing { .. })
        ));
        assert!(matches!(
            Table::new_2d(
                "t",
                vec![0.0, 1.0],
                vec![0.0, 1.0],
                vec![1.0; 3],
                Interpolation::Linear,
                Outside::Clamp
            ),
            Err(TableError::WrongLength { .. })
        ));
        assert!(matches!(
            Table::new_2d(
                "t",
                vec![0.0, 1.0],
                vec![0.0, 1.0],
                vec![1.0; 4],
                Interpolation::Spline,
                Outside::Clamp
            ),
            Err(TableError::SplineIn2d { .. })
        ));
    }

    #[test]
    fn bicubic_reproduces_a_bilinear_function() {
        // z = 1 + 2x + 3y + 4xy on an uneven grid: pchip slopes of a linear function are exact,
        // and so is the bicubic Hermite patch.
        let x = vec![0.0, 1.0, 2.5];
        let y = vec![-1.0, 0.0, 2.0, 3.0];
        let f = |a: f64, b: f64| 1.0 + 2.0 * a + 3.0 * b + 4.0 * a * b;
        let z: Vec<f64> = x
            .iter()
            .flat_map(|&a| y.iter().map(move |&b| f(a, b)))
            .collect();
        for kind in [Interpolation::Linear, Interpolation::Pchip] {
            let t = Table::new_2d("z", x.clone(), y.clone(), z.clone(), kind, Outside::Clamp)
                .expect("valid");
            let (mut d, mut dd) = ([0.0; 2], [0.0; 3]);
            let v = t
                .eval(&[1.7, 0.4], true, true, &mut d, &mut dd)
                .expect("inside");
            assert!((v - f(1.7, 0.4)).abs() < 1e-12, "{kind}: {v}");
            assert!((d[0] - (2.0 + 4.0 * 0.4)).abs() < 1e-12);
            assert!((d[1] - (3.0 + 4.0 * 1.7)).abs() < 1e-12);
            assert!((dd[1] - 4.0).abs() < 1e-12);
        }
    }
}
