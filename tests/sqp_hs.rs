//! Hock-Schittkowski problems solved by the SQP solver from their standard starting
//! points. Each test checks the status first, then the objective against the published
//! optimum (relative 1e-6; absolute 1e-8 where the optimum is 0) and the constraints and
//! bounds by an independent evaluation (violation <= 1e-8). The optimal values are cited in
//! `sqp_support/hs.rs` next to each problem.

mod sqp_support;

use ocp::nlp::Nlp;
use ocp::sqp::{solve, solve_from, HessianKind, SqpResult, SqpSettings, SqpStatus, StartPoint};
use sqp_support::ad::Ad;
use sqp_support::{hs, pseudo_random, AdProblem};

fn solve_problem(problem: &mut AdProblem, settings: &SqpSettings) -> (SqpResult, String) {
    let mut log = Vec::new();
    let result = solve(problem, settings, &mut log);
    (result, String::from_utf8_lossy(&log).into_owned())
}

fn check_solution(problem: &AdProblem, result: &SqpResult, log: &str) {
    assert_eq!(
        result.status,
        SqpStatus::Converged,
        "{}: status {}\n{log}",
        problem.name,
        result.status
    );
    let f = problem.objective_value(&result.x);
    let error = if problem.f_star == 0.0 {
        f.abs()
    } else {
        ((f - problem.f_star) / problem.f_star).abs()
    };
    let limit = if problem.f_star == 0.0 { 1e-8 } else { 1e-6 };
    assert!(
        error <= limit,
        "{}: objective {f:.12e}, published {:.12e}, error {error:.2e}\n{log}",
        problem.name,
        problem.f_star
    );
    let violation = problem.violation(&result.x);
    assert!(
        violation <= 1e-8,
        "{}: violation {violation:.2e}\n{log}",
        problem.name
    );
    assert!((result.objective - f).abs() <= 1e-9 * (1.0 + f.abs()));
}

fn check(mut problem: AdProblem) {
    let settings = SqpSettings::default();
    let (result, log) = solve_problem(&mut problem, &settings);
    check_solution(&problem, &result, &log);
}

macro_rules! hs_tests {
    ($($name:ident),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                check(hs::$name());
            }
        )*
    };
}

hs_tests!(
    hs006, hs007, hs010, hs011, hs012, hs014, hs015, hs018, hs021, hs022, hs023, hs027, hs028,
    hs029, hs030, hs031, hs032, hs034, hs035, hs036, hs037, hs039, hs040, hs042, hs043, hs044,
    hs048, hs051, hs052, hs053, hs060, hs061, hs063, hs064, hs065, hs066, hs071, hs076, hs077,
    hs078, hs079, hs080, hs081, hs093, hs100, hs104, hs106, hs113, hs118,
);

// Not solved (kept in the collection, reported in docs/solver.md): HS033 converges from its
// standard start to the KKT point x = (0, 0, 2), f = -4 (a local minimum; published
// optimum sqrt(2) - 6).

/// HS108 (the largest small hexagon) reaches its optimum -sqrt(3)/2 to 1e-9, but the QP's
/// bound multiplier of x9 >= 0 is -8.9e7, cancelling against the rows' terms: the KKT test is
/// met only through multipliers 4e8 times the objective's gradient, which marks a point that
/// is not a regular KKT point (sqp/termination.rs, `IRREGULAR`), so it ends acceptable.
#[test]
fn hs108() {
    let mut problem = hs::hs108();
    let (result, log) = solve_problem(&mut problem, &SqpSettings::default());
    assert!(result.status.is_success(), "{}\n{log}", result.status);
    let f = problem.objective_value(&result.x);
    assert!(
        ((f - problem.f_star) / problem.f_star).abs() <= 1e-6,
        "{f}\n{log}"
    );
    assert!(problem.violation(&result.x) <= 1e-8);
}

/// HS116 reaches the corrected optimum 97.5875096 to 1e-9 with the constraints satisfied,
/// but its stationarity measure stalls near 3e-4 (large multipliers of nearly dependent
/// active constraints), so the solve ends at the acceptable level, not `Converged`.
#[test]
fn hs116() {
    let mut problem = hs::hs116();
    let (result, log) = solve_problem(&mut problem, &SqpSettings::default());
    assert!(result.status.is_success(), "{}\n{log}", result.status);
    let f = problem.objective_value(&result.x);
    assert!(
        ((f - problem.f_star) / problem.f_star).abs() <= 1e-6,
        "{f}\n{log}"
    );
    assert!(problem.violation(&result.x) <= 1e-8);
}

/// The exact-Hessian path (`sqp.hessian = "exact"`, Hessians from the AD type).
#[test]
fn hs071_hs035_hs100_hs113_with_the_exact_hessian() {
    for mut problem in [hs::hs071(), hs::hs035(), hs::hs100(), hs::hs113()] {
        let settings = SqpSettings {
            hessian: HessianKind::Exact,
            ..SqpSettings::default()
        };
        let (result, log) = solve_problem(&mut problem, &settings);
        check_solution(&problem, &result, &log);
        assert!(result.hessian_evaluations > 0);
    }
}

#[test]
fn hs071_hs076_hs118_with_block_and_dense_bfgs() {
    for kind in [HessianKind::BlockBfgs, HessianKind::DenseBfgs] {
        for mut problem in [hs::hs071(), hs::hs076(), hs::hs118()] {
            let settings = SqpSettings {
                hessian: kind,
                ..SqpSettings::default()
            };
            let (result, log) = solve_problem(&mut problem, &settings);
            check_solution(&problem, &result, &log);
            assert_eq!(result.hessian_stats.sr1_updates, 0);
        }
    }
}

#[test]
fn hs071_multipliers_satisfy_kkt_in_physical_units() {
    let mut problem = hs::hs071();
    let (result, log) = solve_problem(&mut problem, &SqpSettings::default());
    check_solution(&problem, &result, &log);
    // Independent check of the sign convention: grad f + J' lambda + nu = 0 at x.
    let xa = Ad::variables(&result.x);
    let fa = (problem.f)(&xa);
    let ga = (problem.g)(&xa);
    for j in 0..4 {
        let mut r = fa.g[j] + result.bound_multipliers[j];
        for (i, gi) in ga.iter().enumerate() {
            r += result.constraint_multipliers[i] * gi.g[j];
        }
        assert!(r.abs() < 1e-5, "stationarity {j}: {r:.3e}");
    }
    // g_0 = x1 x2 x3 x4 >= 25 is active at its lower bound (lambda_0 < 0) and x_1 = 1 at
    // its lower bound (nu_0 < 0). Published values (IPOPT's hs071 example output, same
    // Lagrangian f + lambda' g): lambda = (-0.5522937, 0.1614686), z_L[0] = 1.087871.
    assert!((result.constraint_multipliers[0] + 0.55229366).abs() < 1e-5);
    assert!((result.constraint_multipliers[1] - 0.16146856).abs() < 1e-5);
    assert!((result.bound_multipliers[0] + 1.087871).abs() < 1e-5);
}

/// The AD type's hand-written derivative rules against central finite differences, for the
/// objective and every constraint of every problem, at the start and at a perturbed point.
#[test]
fn hs_derivatives_match_central_finite_differences() {
    let mut seed = 99u64;
    for problem in hs::all() {
        let n = problem.n_vars();
        let mut points = vec![problem.x0.clone()];
        points.push(
            (0..n)
                .map(|j| {
                    let v = problem.x0[j]
                        + 0.1 * pseudo_random(&mut seed) * (1.0 + problem.x0[j].abs());
                    v.clamp(problem.x_lower[j].max(-1e6), problem.x_upper[j].min(1e6))
                })
                .collect(),
        );
        for x in &points {
            let xa = Ad::variables(x);
            let mut values = vec![(problem.f)(&xa)];
            values.extend((problem.g)(&xa));
            for (row, a) in values.iter().enumerate() {
                for j in 0..n {
                    let h = 1e-6 * (1.0 + x[j].abs());
                    let mut xp = x.clone();
                    let mut xm = x.clone();
                    xp[j] += h;
                    xm[j] -= h;
                    let eval = |p: &[f64]| {
                        let pa = Ad::variables(p);
                        let mut v = vec![(problem.f)(&pa)];
                        v.extend((problem.g)(&pa));
                        v[row]
                    };
                    let (ap, am) = (eval(&xp), eval(&xm));
                    let fd = (ap.v - am.v) / (2.0 * h);
                    let scale = 1.0 + a.g[j].abs() + a.v.abs() * 1e-3;
                    assert!(
                        (fd - a.g[j]).abs() <= 1e-5 * scale,
                        "{} row {row} d/dx{j}: AD {} FD {fd}",
                        problem.name,
                        a.g[j]
                    );
                    for i in 0..n {
                        let fd2 = (ap.g[i] - am.g[i]) / (2.0 * h);
                        let scale = 1.0 + a.hess(i, j).abs() + a.v.abs() * 1e-3;
                        assert!(
                            (fd2 - a.hess(i, j)).abs() <= 1e-5 * scale,
                            "{} row {row} d2/dx{i}dx{j}: AD {} FD {fd2}",
                            problem.name,
                            a.hess(i, j)
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn at_least_thirty_hs_problems_including_the_required_ones() {
    let names: Vec<String> = hs::all().into_iter().map(|p| p.name).collect();
    assert!(names.len() >= 30);
    for required in [
        "hs071", "hs035", "hs044", "hs076", "hs100", "hs106", "hs108", "hs113", "hs116", "hs118",
    ] {
        assert!(names.iter().any(|n| n == required), "{required} missing");
    }
}

#[test]
fn hs071_warm_start_from_its_solution_converges_at_once() {
    let mut problem = hs::hs071();
    let (first, log) = solve_problem(&mut problem, &SqpSettings::default());
    check_solution(&problem, &first, &log);
    let start = StartPoint {
        x: first.x.clone(),
        constraint_multipliers: Some(first.constraint_multipliers.clone()),
        bound_multipliers: Some(first.bound_multipliers.clone()),
    };
    let mut log = Vec::new();
    let again = solve_from(
        &mut problem,
        &SqpSettings::default(),
        Some(&start),
        &mut log,
    );
    let log = String::from_utf8_lossy(&log);
    check_solution(&problem, &again, &log);
    assert!(again.iterations <= 1, "{log}");
}

/// A solve stopped before it converged names the variable where stationarity misses most
/// (its label: `x[j]` for a problem without labels), and a converged one does not.
#[test]
fn an_unconverged_solve_names_its_largest_stationarity_residual() {
    let mut problem = hs::hs071();
    let stopped = SqpSettings {
        max_iterations: 2,
        ..SqpSettings::default()
    };
    let (result, log) = solve_problem(&mut problem, &stopped);
    assert_eq!(result.status, SqpStatus::IterationLimit, "{log}");
    assert!(log.contains("stationarity is largest at x["), "{log}");
    let (result, log) = solve_problem(&mut problem, &SqpSettings::default());
    assert_eq!(result.status, SqpStatus::Converged, "{log}");
    assert!(!log.contains("stationarity is largest"), "{log}");
}
