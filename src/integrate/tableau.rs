//! Butcher tableaux of the explicit Runge–Kutta methods: the only place their coefficients live.
//!
//! Dormand–Prince 5(4) with the coefficients of Hairer, Nørsett and Wanner (Solving ODEs I,
//! Table 5.2), propagating the 5th-order solution (local extrapolation), and classical RK4.

/// An explicit Runge–Kutta tableau with at most `MAX_STAGES` stages.
#[derive(Debug)]
pub struct Tableau {
    pub n_stages: usize,
    /// Strictly lower-triangular `a[i][j]`, j < i.
    pub a: [[f64; MAX_STAGES]; MAX_STAGES],
    /// Weights of the propagated solution.
    pub b: [f64; MAX_STAGES],
    pub c: [f64; MAX_STAGES],
    /// `b − b̂`: weights of the embedded error estimate, `None` for methods without one.
    pub error_weights: Option<[f64; MAX_STAGES]>,
    /// First same as last: the last stage is evaluated at the new state, so it is the next step's
    /// first stage.
    pub fsal: bool,
    /// Order of the lower-order solution of the embedded pair, which sets the controller's
    /// exponent (4 for DOPRI5).
    pub error_order: u32,
}

pub const MAX_STAGES: usize = 7;

pub static DOPRI5: Tableau = Tableau {
    n_stages: 7,
    a: [
        [0.0; 7],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
            0.0,
        ],
    ],
    b: [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    c: [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    error_weights: Some([
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
        -1.0 / 40.0,
    ]),
    fsal: true,
    error_order: 4,
};

pub static RK4: Tableau = Tableau {
    n_stages: 4,
    a: [
        [0.0; 7],
        [0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
    ],
    b: [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0, 0.0, 0.0, 0.0],
    c: [0.0, 0.5, 0.5, 1.0, 0.0, 0.0, 0.0],
    error_weights: None,
    fsal: false,
    error_order: 4,
};

#[cfg(test)]
mod tests {
    use super::*;

    /// Order conditions up to order 5 for the propagated weights, order 4 for the embedded ones:
    /// checked against the tableau itself, independent of any integration.
    fn check_conditions(tableau: &Tableau, b: &[f64], order: u32) {
        let s = tableau.n_stages;
        let a = &tableau.a;
        let c = &tableau.c;
        for i in 0..s {
            let row: f64 = a[i][..s].iter().sum();
            assert!((row - c[i]).abs() < 1e-14, "row sum {i}");
        }
        let sum = |f: &dyn Fn(usize) -> f64| (0..s).map(|i| b[i] * f(i)).sum::<f64>();
        let ac = |i: usize| (0..s).map(|j| a[i][j] * c[j]).sum::<f64>();
        let ac2 = |i: usize| (0..s).map(|j| a[i][j] * c[j] * c[j]).sum::<f64>();
        let aac = |i: usize| (0..s).map(|j| a[i][j] * ac(j)).sum::<f64>();
        let mut conditions: Vec<(f64, f64)> = vec![(sum(&|_| 1.0), 1.0)];
        if order >= 2 {
            conditions.push((sum(&|i| c[i]), 0.5));
        }
        if order >= 3 {
            conditions.push((sum(&|i| c[i] * c[i]), 1.0 / 3.0));
            conditions.push((sum(&ac), 1.0 / 6.0));
        }
        if order >= 4 {
            conditions.push((sum(&|i| c[i].powi(3)), 0.25));
            conditions.push((sum(&|i| c[i] * ac(i)), 1.0 / 8.0));
            conditions.push((sum(&ac2), 1.0 / 12.0));
            conditions.push((sum(&aac), 1.0 / 24.0));
        }
        if order >= 5 {
            conditions.push((sum(&|i| c[i].powi(4)), 0.2));
            conditions.push((sum(&|i| c[i] * c[i] * ac(i)), 1.0 / 10.0));
            conditions.push((sum(&|i| ac(i) * ac(i)), 1.0 / 20.0));
            conditions.push((sum(&|i| c[i] * ac2(i)), 1.0 / 15.0));
            conditions.push((
                sum(&|i| (0..s).map(|j| a[i][j] * c[j].powi(3)).sum::<f64>()),
                1.0 / 20.0,
            ));
            conditions.push((sum(&|i| c[i] * aac(i)), 1.0 / 30.0));
            conditions.push((
                sum(&|i| (0..s).map(|j| a[i][j] * c[j] * ac(j)).sum::<f64>()),
                1.0 / 40.0,
            ));
            conditions.push((
                sum(&|i| (0..s).map(|j| a[i][j] * ac2(j)).sum::<f64>()),
                1.0 / 60.0,
            ));
            conditions.push((
                sum(&|i| (0..s).map(|j| a[i][j] * aac(j)).sum::<f64>()),
                1.0 / 120.0,
            ));
        }
        for (k, (value, expected)) in conditions.iter().enumerate() {
            assert!(
                (value - expected).abs() < 1e-13,
                "condition {k}: {value} vs {expected}"
            );
        }
    }

    #[test]
    fn dopri5_satisfies_order_conditions() {
        check_conditions(&DOPRI5, &DOPRI5.b, 5);
        let errors = DOPRI5.error_weights.expect("DOPRI5 has an embedded pair");
        let b_hat: Vec<f64> = (0..7).map(|i| DOPRI5.b[i] - errors[i]).collect();
        check_conditions(&DOPRI5, &b_hat, 4);
        // The last row equals b, which makes the last stage the new state (FSAL).
        assert_eq!(DOPRI5.a[6], DOPRI5.b);
    }

    #[test]
    fn rk4_satisfies_order_conditions() {
        check_conditions(&RK4, &RK4.b, 4);
    }
}
