//! Central finite-difference checks of Jacobians, the one implementation the tests share: the
//! NLP Jacobian of the transcription (`transcribe_support`), hand-written and tape
//! right-hand sides (`integrate_support`, the unit tests of `transcribe::model_rhs`).
//!
//! Uses `std` only, so that the library's unit tests include this same file (`src/lib.rs`,
//! `#[cfg(test)]` with `#[path]`) without the library's API carrying test code. Knows nothing
//! of what it differentiates: functions and analytic Jacobians arrive as closures and slices.
// Each test binary uses a subset.
#![allow(dead_code)]

/// Relative steps, tried in this order. Central differences truncate like h² f''' and round
/// off like eps |f| / h: a correct derivative agrees at some step of this decade-spaced range,
/// a wrong one at none.
pub const STEPS: [f64; 4] = [1e-4, 1e-5, 1e-3, 1e-6];

/// How close an analytic entry must come to its finite difference.
#[derive(Clone, Copy, Debug)]
pub struct Tolerance {
    /// An entry fails when its error exceeds this at every step.
    pub fail: f64,
    /// A column tries no further steps once every entry's error is at most this.
    pub enough: f64,
    /// Relative round-off of one function value: row r is allowed `roundoff · size_r / h`
    /// more, `size_r` being the row's nominal size (round-off accumulated over an
    /// integration, ~1e-12, in a difference of two values of size |g| is 1e-12 |g| / h).
    pub roundoff: f64,
}

/// An entry that agrees at no step: its analytic value and the finite difference of its
/// best step.
#[derive(Clone, Debug, PartialEq)]
pub struct Mismatch {
    pub row: usize,
    pub column: usize,
    pub exact: f64,
    pub fd: f64,
    pub error: f64,
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "entry ({}, {}): analytic {}, finite differences {} (error {:e})",
            self.row, self.column, self.exact, self.fd, self.error
        )
    }
}

/// Checks the Jacobian of `f: R^n -> R^m` at `x0` column by column. Column j is
/// differentiated with the steps `h = rel · scale[j]`, `rel` in `STEPS`; an entry's error at a
/// step is `|fd - exact| / (1 + max(|fd|, |exact|) + roundoff · size[r] / h)` and its best
/// step counts. `exact(j, column)` writes column j of the analytic Jacobian (m values),
/// `f(x, values)` the m function values (`size` has m entries). Returns the largest error, or
/// the first entry (by column, then row) above `tolerance.fail`.
pub fn check_columns(
    x0: &[f64],
    scale: &[f64],
    size: &[f64],
    tolerance: Tolerance,
    mut exact: impl FnMut(usize, &mut [f64]),
    mut f: impl FnMut(&[f64], &mut [f64]),
) -> Result<f64, Mismatch> {
    let m = size.len();
    let mut column = vec![0.0; m];
    let (mut plus, mut minus) = (vec![0.0; m], vec![0.0; m]);
    let mut best = vec![f64::INFINITY; m];
    let mut fd_best = vec![0.0; m];
    let mut x = x0.to_vec();
    let mut worst: f64 = 0.0;
    for j in 0..x0.len() {
        exact(j, &mut column);
        best.fill(f64::INFINITY);
        for &rel in &STEPS {
            let h = rel * scale[j];
            x[j] = x0[j] + h;
            f(&x, &mut plus);
            x[j] = x0[j] - h;
            f(&x, &mut minus);
            x[j] = x0[j];
            for r in 0..m {
                let fd = (plus[r] - minus[r]) / (2.0 * h);
                let roundoff = tolerance.roundoff * size[r] / h;
                let err = (fd - column[r]).abs() / (1.0 + fd.abs().max(column[r].abs()) + roundoff);
                if err < best[r] {
                    best[r] = err;
                    fd_best[r] = fd;
                }
            }
            if best.iter().all(|&e| e <= tolerance.enough) {
                break;
            }
        }
        for r in 0..m {
            if best[r] > tolerance.fail {
                return Err(Mismatch {
                    row: r,
                    column: j,
                    exact: column[r],
                    fd: fd_best[r],
                    error: best[r],
                });
            }
            worst = worst.max(best[r]);
        }
    }
    Ok(worst)
}

/// Checks the Jacobian split of a right-hand side `x' = f(x, p)` at one point: `jx` (n x n)
/// and `jp` (n x np, both column-major) against `rhs(x, p, xdot)`, inputs differentiated with
/// steps relative to `max(|input|, 1)` and the round-off allowed relative to `|f|`. Columns
/// are numbered states first, then parameters.
pub fn check_rhs_jacobian(
    x: &[f64],
    p: &[f64],
    jx: &[f64],
    jp: &[f64],
    tolerance: Tolerance,
    mut rhs: impl FnMut(&[f64], &[f64], &mut [f64]),
) -> Result<f64, Mismatch> {
    let n = x.len();
    let z0: Vec<f64> = x.iter().chain(p).copied().collect();
    let scale: Vec<f64> = z0.iter().map(|v| v.abs().max(1.0)).collect();
    let mut f0 = vec![0.0; n];
    rhs(x, p, &mut f0);
    let size: Vec<f64> = f0.iter().map(|v| v.abs()).collect();
    let exact = |j: usize, column: &mut [f64]| {
        let source = if j < n {
            &jx[j * n..]
        } else {
            &jp[(j - n) * n..]
        };
        column.copy_from_slice(&source[..n]);
    };
    check_columns(&z0, &scale, &size, tolerance, exact, |z, out| {
        rhs(&z[..n], &z[n..], out)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TIGHT: Tolerance = Tolerance {
        fail: 1e-8,
        enough: 1e-10,
        roundoff: 1e-15,
    };

    /// f = (x0 x1 + sin p, x1² p): Jacobians by hand.
    fn rhs(x: &[f64], p: &[f64], out: &mut [f64]) {
        out[0] = x[0] * x[1] + p[0].sin();
        out[1] = x[1] * x[1] * p[0];
    }

    #[test]
    fn a_right_jacobian_passes_and_a_wrong_entry_is_named() {
        let (x, p) = ([1.5_f64, -2.0], [0.3_f64]);
        let jx = [x[1], 0.0, x[0], 2.0 * x[1] * p[0]];
        let jp = [p[0].cos(), x[1] * x[1]];
        let worst = check_rhs_jacobian(&x, &p, &jx, &jp, TIGHT, rhs).expect("right");
        assert!(worst <= 1e-8, "{worst:e}");
        let mut wrong = jp;
        wrong[1] *= 1.0 + 1e-6;
        let m = check_rhs_jacobian(&x, &p, &jx, &wrong, TIGHT, rhs).expect_err("wrong entry");
        assert_eq!((m.row, m.column), (1, 2));
    }
}
