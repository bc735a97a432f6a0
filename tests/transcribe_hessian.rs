//! The exact Lagrangian Hessian of the shooting NLP (`Nlp::eval_hessian`) against central
//! finite differences (`common_fd`) of `obj_factor ∇f + Jᵀλ`, the analytic first derivatives,
//! with the step sequences frozen at the point (so both differentiate one discrete map): on
//! classic missions with free final times, interior path points, integrals, piecewise-linear
//! controls and several phases, with DOPRI5 and RK4, separable and not. The multipliers are
//! fixed pseudo-random numbers of the rows' own scale; a sample of columns is checked (every
//! variable of the first two and the last shooting intervals, every fifth elsewhere).

mod transcribe_support;

use ocp::nlp::Nlp;
use ocp::transcribe::{transcribe, IntegratorChoice, Shooting, TranscribeOptions};
use transcribe_support::common_fd::{check_columns, Tolerance};
use transcribe_support::{library, program};

fn shooting(path: &str, separable: bool, integrator: &IntegratorChoice) -> Shooting {
    let options = TranscribeOptions {
        separable,
        ..TranscribeOptions::default()
    };
    match transcribe(&program(path), &library(), &options, integrator) {
        Ok((s, _)) => s,
        Err(d) => panic!("{path} does not transcribe: {d:?}"),
    }
}

/// `obj_factor ∇f(x) + J(x)ᵀ λ`.
fn lagrangian_gradient(nlp: &mut Shooting, x: &[f64], obj: f64, lambda: &[f64], out: &mut [f64]) {
    let pattern = nlp.jacobian_pattern().clone();
    let mut grad = vec![0.0; nlp.n_vars()];
    let mut jac = vec![0.0; pattern.nnz()];
    nlp.eval_derivatives(x, &mut grad, &mut jac)
        .expect("the perturbed point differentiates");
    for j in 0..nlp.n_vars() {
        out[j] = obj * grad[j];
        for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
            out[j] += lambda[pattern.row_idx[k]] * jac[k];
        }
    }
}

fn check(path: &str, separable: bool, integrator: &IntegratorChoice) {
    let mut nlp = shooting(path, separable, integrator);
    let x0 = nlp.initial_point();
    nlp.freeze_steps(&x0).expect("the guess evaluates");
    let (n, m) = (nlp.n_vars(), nlp.n_cons());
    let mut g0 = vec![0.0; m];
    nlp.eval_functions(&x0, &mut g0)
        .expect("the guess evaluates");
    // Multipliers of each row's scale: a row of nominal c gets values of size 1/c.
    let nominal = nlp.con_nominal();
    let lambda: Vec<f64> = (0..m)
        .map(|i| {
            let size = nominal[i].unwrap_or(1.0).max(1e-300);
            (0.5 + (1.7 * i as f64).sin()) / size
        })
        .collect();
    let obj = 0.8;
    let pattern = nlp
        .hessian_pattern()
        .expect("the shooting NLP has a Hessian")
        .clone();
    let mut values = vec![0.0; pattern.nnz()];
    nlp.eval_hessian(&x0, obj, &lambda, &mut values)
        .expect("the Hessian at the guess");
    let mut dense = vec![0.0; n * n];
    for j in 0..n {
        let range = pattern.col_ptr[j]..pattern.col_ptr[j + 1];
        for (&i, &value) in pattern.row_idx[range.clone()].iter().zip(&values[range]) {
            assert!(i >= j, "{path}: the pattern is the lower triangle");
            dense[i + j * n] = value;
            dense[j + i * n] = value;
        }
    }
    // Columns checked: the first two and last intervals' blocks whole, every fifth elsewhere.
    let blocks = nlp.hessian_blocks();
    let mut columns: Vec<usize> = Vec::new();
    for (bi, b) in blocks.iter().enumerate() {
        let whole = bi < 3 || bi + 2 >= blocks.len();
        columns.extend(b.clone().filter(|v| whole || v % 5 == 0));
    }
    columns.sort_unstable();
    columns.dedup();
    // Row sizes for the round-off allowance: Σ |λ_i J_ij| + |obj ∇f_j|.
    let jp = nlp.jacobian_pattern().clone();
    let mut grad = vec![0.0; n];
    let mut jac = vec![0.0; jp.nnz()];
    nlp.eval_derivatives(&x0, &mut grad, &mut jac)
        .expect("derivatives");
    let size: Vec<f64> = (0..n)
        .map(|j| {
            (jp.col_ptr[j]..jp.col_ptr[j + 1])
                .map(|k| (lambda[jp.row_idx[k]] * jac[k]).abs())
                .sum::<f64>()
                + (obj * grad[j]).abs()
        })
        .collect();
    let nominal_x = nlp.var_nominal();
    let sub0: Vec<f64> = columns.iter().map(|&v| x0[v]).collect();
    let scale: Vec<f64> = columns
        .iter()
        .map(|&v| nominal_x[v].max(x0[v].abs()))
        .collect();
    let tolerance = Tolerance {
        fail: 1e-5,
        enough: 1e-7,
        roundoff: 1e-11,
    };
    let mut x = x0.clone();
    let exact = |c: usize, column: &mut [f64]| {
        let v = columns[c];
        column.copy_from_slice(&dense[v * n..(v + 1) * n]);
    };
    let result = check_columns(&sub0, &scale, &size, tolerance, exact, |xs, out| {
        for (&v, &value) in columns.iter().zip(xs) {
            x[v] = value;
        }
        lagrangian_gradient(&mut nlp, &x, obj, &lambda, out);
    });
    let labels = nlp.var_labels();
    match result {
        Ok(worst) => {
            eprintln!(
                "{path} separable={separable} {integrator:?}: {n} vars, {} Hessian entries, {} columns checked, worst {worst:e}",
                pattern.nnz(),
                columns.len()
            );
        }
        Err(e) => {
            let (r, v) = (e.row, columns[e.column]);
            panic!(
                "{path} separable={separable} {integrator:?}: d²L / d {} ({} node {:?}) d {} ({} node {:?}): analytic {}, finite differences {}",
                labels[r].name, labels[r].phase, labels[r].node,
                labels[v].name, labels[v].phase, labels[v].node, e.exact, e.fd
            );
        }
    }
}

fn dopri5() -> IntegratorChoice {
    IntegratorChoice::default()
}

fn rk4() -> IntegratorChoice {
    IntegratorChoice::Rk4 {
        steps_per_interval: 4,
    }
}

#[test]
fn goddard_hessian_matches_finite_differences() {
    check("models/classic/goddard.ocp", true, &dopri5());
    check("models/classic/goddard.ocp", true, &rk4());
}

#[test]
fn orbit_raising_hessian_matches_finite_differences() {
    check("models/classic/orbit_raising.ocp", true, &dopri5());
}

#[test]
fn delta3_hessian_matches_finite_differences() {
    check("models/classic/delta3.ocp", true, &dopri5());
    check("models/classic/delta3.ocp", false, &rk4());
}

#[test]
fn bryson_denham_hessian_matches_finite_differences() {
    // Interior path points, an integral objective.
    check("models/classic/bryson_denham.ocp", true, &rk4());
    check("models/classic/bryson_denham.ocp", true, &dopri5());
}

#[test]
fn brachistochrone_hessian_matches_finite_differences() {
    // Piecewise-linear controls, free final time.
    check("models/classic/brachistochrone.ocp", true, &dopri5());
}

#[test]
fn hessian_pattern_is_inside_the_hessian_blocks() {
    let nlp = shooting("models/classic/delta3.ocp", true, &dopri5());
    let blocks = nlp.hessian_blocks();
    let pattern = nlp.hessian_pattern().expect("a Hessian").clone();
    for j in 0..pattern.n_cols {
        let b = transcribe_support::block_of(&blocks, j);
        for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
            assert_eq!(transcribe_support::block_of(&blocks, pattern.row_idx[k]), b);
        }
    }
}
