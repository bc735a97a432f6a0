//! Control parametrisation of one control in one phase: fixed segments, then piecewise
//! constant or piecewise linear values on the control's own grid, all in the phase's
//! normalised time τ. The knot values are NLP variables (allocated by `assemble`).
//!
//! Owns the geometry (where segments start and end, which knot a point uses) and nothing
//! else: no integration, no rows.

use super::affine::Affine;
use super::phase_rhs::ControlLaw;

/// Where a control value sits against its bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Lower,
    Interior,
    Upper,
}

impl Side {
    /// `v` against `(lo, hi)`, on a bound within a millionth of the bounds' span (of the
    /// value's size, at least 1, when a bound is infinite). The one test of saturation for the
    /// mesh error estimate, the refinement's switch search and the switching structure.
    pub fn of(v: f64, (lo, hi): (f64, f64)) -> Side {
        let span = if (hi - lo).is_finite() {
            (hi - lo).abs()
        } else {
            v.abs().max(1.0)
        };
        let near = |b: f64| b.is_finite() && (v - b).abs() <= 1e-6 * span;
        if near(lo) {
            Side::Lower
        } else if near(hi) {
            Side::Upper
        } else {
            Side::Interior
        }
    }

    /// The word of the report's switching structure.
    pub fn word(self) -> &'static str {
        match self {
            Side::Lower => "lower",
            Side::Interior => "interior",
            Side::Upper => "upper",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    Constant,
    Linear,
}

/// What a control does on one segment `[tau_a, tau_b]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    Fixed(f64),
    /// Knot value index (into `ControlGrid::knot_vars`).
    Constant(usize),
    Linear(usize, usize),
}

#[derive(Clone, Debug)]
pub struct ControlGrid {
    pub name: String,
    pub kind: Kind,
    /// Fixed segments: (end τ, value), in order, starting at τ = 0.
    pub fixed: Vec<(f64, f64)>,
    /// Knot times in τ of the free part (first = end of the fixed part, last = 1).
    pub knots: Vec<f64>,
    /// One variable per knot (linear) or per segment (constant).
    pub knot_vars: Vec<usize>,
    pub bounds: (f64, f64),
}

impl ControlGrid {
    /// τ where the free part starts.
    pub fn free_start(&self) -> f64 {
        self.fixed.last().map_or(0.0, |f| f.0)
    }

    /// Every segment boundary strictly inside (0, 1).
    pub fn breakpoints(&self) -> Vec<f64> {
        self.fixed
            .iter()
            .map(|f| f.0)
            .chain(self.knots.iter().copied())
            .filter(|&t| t > 0.0 && t < 1.0)
            .collect()
    }

    /// The segments in order: (tau_a, tau_b, piece).
    pub fn pieces(&self) -> Vec<(f64, f64, Piece)> {
        let mut out = Vec::new();
        let mut start = 0.0;
        for &(end, value) in &self.fixed {
            if end > start {
                out.push((start, end, Piece::Fixed(value)));
            }
            start = end;
        }
        for k in 0..self.knots.len().saturating_sub(1) {
            let piece = match self.kind {
                Kind::Constant => Piece::Constant(k),
                Kind::Linear => Piece::Linear(k, k + 1),
            };
            out.push((self.knots[k], self.knots[k + 1], piece));
        }
        out
    }

    /// The piece that governs the open interval around `tau_mid`.
    /// The same as the first piece of `pieces()` holding `tau_mid`, found without building
    /// the list (a bisection over the knots): assembly calls this once per sub-interval, so a
    /// linear scan made grids of 10^5 knots take minutes (found by tests/fuzz_frontend.rs).
    pub fn piece_at(&self, tau_mid: f64) -> (f64, f64, Piece) {
        let mut start = 0.0;
        for &(end, value) in &self.fixed {
            if end > start && tau_mid >= start && tau_mid < end {
                return (start, end, Piece::Fixed(value));
            }
            start = end;
        }
        let n = self.knots.len();
        let piece = |k: usize| match self.kind {
            Kind::Constant => Piece::Constant(k),
            Kind::Linear => Piece::Linear(k, k + 1),
        };
        if n >= 2 {
            // Knots increase: the last knot at or below tau_mid starts the piece holding it.
            let k = self.knots.partition_point(|&x| x <= tau_mid);
            if (1..n).contains(&k) {
                return (self.knots[k - 1], self.knots[k], piece(k - 1));
            }
            return (self.knots[n - 2], self.knots[n - 1], piece(n - 2));
        }
        let pieces = self.pieces();
        let last = pieces.len().saturating_sub(1);
        pieces
            .iter()
            .position(|&(a, b, _)| tau_mid >= a && tau_mid < b)
            .map_or(pieces[last], |i| pieces[i])
    }

    /// The control at `tau` on `piece` as an affine function of the knot variables.
    pub fn affine_at(&self, tau: f64, piece: (f64, f64, Piece)) -> Affine {
        match piece.2 {
            Piece::Fixed(v) => Affine::constant(v),
            Piece::Constant(k) => Affine::var(self.knot_vars[k]),
            Piece::Linear(a, b) => {
                let w = (tau - piece.0) / (piece.1 - piece.0);
                Affine::var(self.knot_vars[a])
                    .scaled(1.0 - w)
                    .add_scaled(&Affine::var(self.knot_vars[b]), w)
            }
        }
    }

    /// The control's value at a node τ: the piece starting there (the last piece at τ = 1).
    pub fn affine_at_node(&self, tau: f64) -> Affine {
        let piece = self.piece_at(tau);
        self.affine_at(tau, piece)
    }

    /// The law of `piece` for `PhaseRhs`, with knot variables mapped to q slots by `slot`.
    pub fn law(
        &self,
        piece: (f64, f64, Piece),
        mut slot: impl FnMut(usize) -> usize,
    ) -> ControlLaw {
        match piece.2 {
            Piece::Fixed(v) => ControlLaw::Fixed(v),
            Piece::Constant(k) => ControlLaw::Constant(slot(self.knot_vars[k])),
            Piece::Linear(a, b) => ControlLaw::Linear {
                a: slot(self.knot_vars[a]),
                b: slot(self.knot_vars[b]),
                tau_a: piece.0,
                tau_b: piece.1,
            },
        }
    }

    /// Number of knot variables for a free grid of `n_points` points.
    pub fn n_values(kind: Kind, n_points: usize) -> usize {
        match kind {
            Kind::Constant => n_points.saturating_sub(1),
            Kind::Linear => n_points,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> ControlGrid {
        ControlGrid {
            name: "pitch".into(),
            kind: Kind::Linear,
            fixed: vec![(0.2, 1.5)],
            knots: vec![0.2, 0.6, 1.0],
            knot_vars: vec![10, 11, 12],
            bounds: (0.0, 2.0),
        }
    }

    #[test]
    fn pieces_cover_the_phase_in_order() {
        let g = grid();
        let p = g.pieces();
        assert_eq!(p.len(), 3);
        assert_eq!(p[0], (0.0, 0.2, Piece::Fixed(1.5)));
        assert_eq!(p[2], (0.6, 1.0, Piece::Linear(1, 2)));
        assert_eq!(g.breakpoints(), vec![0.2, 0.2, 0.6]);
    }

    #[test]
    fn node_values_are_right_continuous_and_the_end_uses_the_last_piece() {
        let g = grid();
        assert_eq!(g.affine_at_node(0.0), Affine::constant(1.5));
        assert_eq!(g.affine_at_node(0.2), Affine::var(10));
        assert_eq!(g.affine_at_node(1.0), Affine::var(12));
        let mid = g.affine_at_node(0.4);
        assert!(
            (mid.eval(
                &[0.0; 10]
                    .iter()
                    .chain(&[1.0, 3.0, 0.0])
                    .copied()
                    .collect::<Vec<_>>()
            ) - 2.0)
                .abs()
                < 1e-15
        );
    }

    #[test]
    fn piece_at_is_the_first_piece_holding_the_point() {
        let mut g = grid();
        let constant = ControlGrid {
            kind: Kind::Constant,
            fixed: vec![(0.1, 0.5), (0.3, 0.7)],
            knots: vec![0.3, 0.35, 0.8, 1.0],
            knot_vars: vec![1, 2, 3],
            ..grid()
        };
        for grid in [&mut g, &mut constant.clone()] {
            let pieces = grid.pieces();
            let reference = |tau: f64| {
                pieces
                    .iter()
                    .copied()
                    .find(|&(a, b, _)| tau >= a && tau < b)
                    .unwrap_or(pieces[pieces.len() - 1])
            };
            for i in 0..=1000 {
                let tau = i as f64 / 1000.0;
                assert_eq!(grid.piece_at(tau), reference(tau), "tau {tau}");
            }
            for tau in [-1.0, 2.0, f64::NAN, 0.6, 0.2, 1.0] {
                assert_eq!(grid.piece_at(tau), reference(tau), "tau {tau}");
            }
        }
    }
}
