//! Forward-mode automatic differentiation with exact first and second derivatives, for
//! writing test NLPs once as f and g and getting their gradients, Jacobians and Hessians.
//!
//! `Ad` carries a value, its gradient and its Hessian (lower triangle, packed) with respect
//! to up to `MAX_VARS` variables. The derivative rules are written by hand below, one per
//! operation, and are checked against central finite differences in `tests/sqp_hs.rs`.

#![allow(dead_code)]
// Division is multiplication by the reciprocal, on purpose (one derivative rule).
#![allow(clippy::suspicious_arithmetic_impl)]

use std::ops::{Add, Div, Mul, Neg, Sub};

pub const MAX_VARS: usize = 16;
const PACKED: usize = MAX_VARS * (MAX_VARS + 1) / 2;

#[inline]
fn packed(i: usize, j: usize) -> usize {
    // i >= j
    i * (i + 1) / 2 + j
}

#[derive(Clone, Copy, Debug)]
pub struct Ad {
    pub v: f64,
    pub g: [f64; MAX_VARS],
    pub h: [f64; PACKED],
}

impl Ad {
    pub fn constant(v: f64) -> Ad {
        Ad {
            v,
            g: [0.0; MAX_VARS],
            h: [0.0; PACKED],
        }
    }

    pub fn variable(v: f64, index: usize) -> Ad {
        let mut a = Ad::constant(v);
        a.g[index] = 1.0;
        a
    }

    /// Seeds the variables of a point.
    pub fn variables(x: &[f64]) -> Vec<Ad> {
        assert!(
            x.len() <= MAX_VARS,
            "test problems have at most {MAX_VARS} variables"
        );
        x.iter()
            .enumerate()
            .map(|(i, &v)| Ad::variable(v, i))
            .collect()
    }

    /// Hessian entry (i, j).
    pub fn hess(&self, i: usize, j: usize) -> f64 {
        if i >= j {
            self.h[packed(i, j)]
        } else {
            self.h[packed(j, i)]
        }
    }

    /// phi(self) given phi, phi' and phi'' at self.v.
    fn chain(&self, value: f64, d1: f64, d2: f64) -> Ad {
        let mut r = Ad::constant(value);
        for i in 0..MAX_VARS {
            r.g[i] = d1 * self.g[i];
        }
        for i in 0..MAX_VARS {
            if self.g[i] == 0.0 && d2 == 0.0 {
                for j in 0..=i {
                    r.h[packed(i, j)] = d1 * self.h[packed(i, j)];
                }
                continue;
            }
            for j in 0..=i {
                r.h[packed(i, j)] = d1 * self.h[packed(i, j)] + d2 * self.g[i] * self.g[j];
            }
        }
        r
    }

    pub fn powi(self, n: i32) -> Ad {
        let v = self.v;
        let d1 = if n == 0 {
            0.0
        } else {
            n as f64 * v.powi(n - 1)
        };
        let d2 = if n == 0 || n == 1 {
            0.0
        } else {
            (n * (n - 1)) as f64 * v.powi(n - 2)
        };
        self.chain(v.powi(n), d1, d2)
    }

    pub fn powf(self, p: f64) -> Ad {
        let v = self.v;
        self.chain(
            v.powf(p),
            p * v.powf(p - 1.0),
            p * (p - 1.0) * v.powf(p - 2.0),
        )
    }

    pub fn sqrt(self) -> Ad {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s, -0.25 / (s * self.v))
    }

    pub fn exp(self) -> Ad {
        let e = self.v.exp();
        self.chain(e, e, e)
    }

    pub fn ln(self) -> Ad {
        let v = self.v;
        self.chain(v.ln(), 1.0 / v, -1.0 / (v * v))
    }

    pub fn sin(self) -> Ad {
        let (s, c) = self.v.sin_cos();
        self.chain(s, c, -s)
    }

    pub fn cos(self) -> Ad {
        let (s, c) = self.v.sin_cos();
        self.chain(c, -s, -c)
    }

    pub fn recip(self) -> Ad {
        let v = self.v;
        self.chain(1.0 / v, -1.0 / (v * v), 2.0 / (v * v * v))
    }
}

impl Add for Ad {
    type Output = Ad;
    fn add(self, o: Ad) -> Ad {
        let mut r = self;
        r.v += o.v;
        for i in 0..MAX_VARS {
            r.g[i] += o.g[i];
        }
        for k in 0..PACKED {
            r.h[k] += o.h[k];
        }
        r
    }
}

impl Sub for Ad {
    type Output = Ad;
    fn sub(self, o: Ad) -> Ad {
        self + (-o)
    }
}

impl Neg for Ad {
    type Output = Ad;
    fn neg(self) -> Ad {
        let mut r = self;
        r.v = -r.v;
        r.g.iter_mut().for_each(|v| *v = -*v);
        r.h.iter_mut().for_each(|v| *v = -*v);
        r
    }
}

impl Mul for Ad {
    type Output = Ad;
    fn mul(self, o: Ad) -> Ad {
        let mut r = Ad::constant(self.v * o.v);
        for i in 0..MAX_VARS {
            r.g[i] = self.v * o.g[i] + o.v * self.g[i];
        }
        for i in 0..MAX_VARS {
            for j in 0..=i {
                let k = packed(i, j);
                r.h[k] =
                    self.v * o.h[k] + o.v * self.h[k] + self.g[i] * o.g[j] + self.g[j] * o.g[i];
            }
        }
        r
    }
}

impl Div for Ad {
    type Output = Ad;
    fn div(self, o: Ad) -> Ad {
        self * o.recip()
    }
}

impl Add<f64> for Ad {
    type Output = Ad;
    fn add(self, c: f64) -> Ad {
        let mut r = self;
        r.v += c;
        r
    }
}

impl Sub<f64> for Ad {
    type Output = Ad;
    fn sub(self, c: f64) -> Ad {
        self + (-c)
    }
}

impl Mul<f64> for Ad {
    type Output = Ad;
    fn mul(self, c: f64) -> Ad {
        let mut r = self;
        r.v *= c;
        r.g.iter_mut().for_each(|v| *v *= c);
        r.h.iter_mut().for_each(|v| *v *= c);
        r
    }
}

impl Div<f64> for Ad {
    type Output = Ad;
    fn div(self, c: f64) -> Ad {
        self * (1.0 / c)
    }
}

impl Add<Ad> for f64 {
    type Output = Ad;
    fn add(self, a: Ad) -> Ad {
        a + self
    }
}

impl Sub<Ad> for f64 {
    type Output = Ad;
    fn sub(self, a: Ad) -> Ad {
        (-a) + self
    }
}

impl Mul<Ad> for f64 {
    type Output = Ad;
    fn mul(self, a: Ad) -> Ad {
        a * self
    }
}

impl Div<Ad> for f64 {
    type Output = Ad;
    fn div(self, a: Ad) -> Ad {
        a.recip() * self
    }
}
