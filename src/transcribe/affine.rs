//! `Affine`: a quantity that is an affine function `c + Σ w·x[v]` of NLP variables.
//!
//! Phase start times and durations, controls at a point (a knot value or an interpolation of
//! two), the absolute time `t0 + τ·T` and the inputs of every tape the NLP evaluates are all
//! affine in the variables; the chain rule through them is the only place the transcription
//! differentiates by hand. Plain data, no knowledge of phases.

/// `constant + Σ weight · x[var]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Affine {
    pub constant: f64,
    pub terms: Vec<(usize, f64)>,
}

impl Affine {
    pub fn constant(value: f64) -> Affine {
        Affine {
            constant: value,
            terms: Vec::new(),
        }
    }

    pub fn var(index: usize) -> Affine {
        Affine {
            constant: 0.0,
            terms: vec![(index, 1.0)],
        }
    }

    /// The value when it does not depend on any variable.
    pub fn as_constant(&self) -> Option<f64> {
        self.terms.is_empty().then_some(self.constant)
    }

    pub fn eval(&self, x: &[f64]) -> f64 {
        self.terms
            .iter()
            .fold(self.constant, |acc, &(v, w)| acc + w * x[v])
    }

    /// `self + scale · other`, with repeated variables merged.
    pub fn add_scaled(&self, other: &Affine, scale: f64) -> Affine {
        let mut out = self.clone();
        out.constant += scale * other.constant;
        for &(v, w) in &other.terms {
            match out.terms.iter_mut().find(|(u, _)| *u == v) {
                Some(entry) => entry.1 += scale * w,
                None => out.terms.push((v, scale * w)),
            }
        }
        out.terms.retain(|&(_, w)| w != 0.0);
        out
    }

    pub fn scaled(&self, scale: f64) -> Affine {
        Affine::constant(0.0).add_scaled(self, scale)
    }

    /// The same function with every variable renamed by `map`.
    pub fn renamed(&self, mut map: impl FnMut(usize) -> usize) -> Affine {
        let mut out = Affine::constant(self.constant);
        for &(v, w) in &self.terms {
            out = out.add_scaled(&Affine::var(map(v)), w);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_merge_variables_and_drop_zero_weights() {
        let a = Affine::var(3).add_scaled(&Affine::constant(2.0), 1.0);
        let b = a.add_scaled(&Affine::var(3), -1.0);
        assert_eq!(b, Affine::constant(2.0));
        let c = a.add_scaled(&Affine::var(1), 0.5);
        assert_eq!(c.eval(&[0.0, 4.0, 0.0, 10.0]), 14.0);
    }
}
