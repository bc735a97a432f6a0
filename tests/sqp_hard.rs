//! Hard cases: an infeasible problem, linearly dependent equality constraints, a start
//! infeasible by orders of magnitude, a badly scaled problem, evaluation failures during the
//! line search, invalid input, and the iteration limit. Expected values are closed forms.

mod sqp_support;

use ocp::sqp::{solve, SettingValue, SqpSettings, SqpStatus};
use sqp_support::ad::Ad;
use sqp_support::{AdProblem, INF};

const NINF: f64 = f64::NEG_INFINITY;

fn run(problem: &mut AdProblem, settings: &SqpSettings) -> (ocp::sqp::SqpResult, String) {
    let mut log = Vec::new();
    let r = solve(problem, settings, &mut log);
    (r, String::from_utf8_lossy(&log).into_owned())
}

#[test]
fn disjoint_disc_and_half_plane_is_locally_infeasible() {
    // x0^2 + x1^2 <= 1 and x0 + x1 >= 3 cannot both hold.
    let mut p = AdProblem::new(
        "infeasible",
        vec![0.0, 0.0],
        vec![NINF; 2],
        vec![INF; 2],
        vec![NINF, 3.0],
        vec![1.0, INF],
        |x| x[0] + x[1],
        |x| vec![x[0] * x[0] + x[1] * x[1], x[0] + x[1]],
        f64::NAN,
    );
    let (r, log) = run(&mut p, &SqpSettings::default());
    assert_eq!(r.status, SqpStatus::LocallyInfeasible, "{log}");
    assert!(r.primal_infeasibility > 0.5);
    // The stationary points of the l1 violation lie on the segment x0 = x1 = t,
    // 1/sqrt(2) <= t <= 1.5 ... the least violation 3 - sqrt(2) is at t = 1/sqrt(2).
    let total =
        (r.x[0] * r.x[0] + r.x[1] * r.x[1] - 1.0).max(0.0) + (3.0 - r.x[0] - r.x[1]).max(0.0);
    assert!(total < 3.0 - 2f64.sqrt() + 1e-3, "violation {total}\n{log}");
}

#[test]
fn linearly_dependent_equalities_are_handled() {
    // Row 1 is twice row 0; min |x|^2 on x0 + x1 + x2 = 3, x0 = x1: x = (1, 1, 1), f = 3.
    let mut p = AdProblem::new(
        "dependent",
        vec![3.0, -1.0, 2.0],
        vec![NINF; 3],
        vec![INF; 3],
        vec![3.0, 6.0, 0.0],
        vec![3.0, 6.0, 0.0],
        |x| x[0] * x[0] + x[1] * x[1] + x[2] * x[2],
        |x| {
            vec![
                x[0] + x[1] + x[2],
                2.0 * x[0] + 2.0 * x[1] + 2.0 * x[2],
                x[0] - x[1],
            ]
        },
        3.0,
    );
    let (r, log) = run(&mut p, &SqpSettings::default());
    assert!(r.status.is_success(), "{}\n{log}", r.status);
    for v in &r.x {
        assert!((v - 1.0).abs() < 1e-6, "{:?}", r.x);
    }
    assert!((r.objective - 3.0).abs() < 1e-6);
    assert!(p.violation(&r.x) < 1e-8);
}

#[test]
fn nonlinear_dependent_equalities_at_the_solution() {
    // The circle x0^2 + x1^2 = 2 twice (second copy scaled by 3): min x0 + x1 at (-1, -1).
    let mut p = AdProblem::new(
        "dependent_nonlinear",
        vec![-2.0, 0.5],
        vec![NINF; 2],
        vec![INF; 2],
        vec![2.0, 6.0],
        vec![2.0, 6.0],
        |x| x[0] + x[1],
        |x| {
            let c = x[0] * x[0] + x[1] * x[1];
            vec![c, 3.0 * c]
        },
        -2.0,
    );
    let (r, log) = run(&mut p, &SqpSettings::default());
    assert!(r.status.is_success(), "{}\n{log}", r.status);
    assert!((r.objective + 2.0).abs() < 1e-6, "{log}");
    assert!(p.violation(&r.x) < 1e-8);
}

#[test]
fn start_infeasible_by_orders_of_magnitude() {
    // min x0 + x1 s.t. x0^2 + x1^2 = 2 from (1e4, -3e4): violation 1e9 at the start.
    let mut p = AdProblem::new(
        "far_start",
        vec![1e4, -3e4],
        vec![NINF; 2],
        vec![INF; 2],
        vec![2.0],
        vec![2.0],
        |x| x[0] + x[1],
        |x| vec![x[0] * x[0] + x[1] * x[1]],
        -2.0,
    );
    let (r, log) = run(&mut p, &SqpSettings::default());
    assert_eq!(r.status, SqpStatus::Converged, "{log}");
    assert!((r.objective + 2.0).abs() < 1e-6, "{log}");
    // The row's gradient-based scale factor comes from the start (100 / 6e4), so the scaled
    // tolerance 1e-8 allows an unscaled violation of 6e-6.
    assert!(p.violation(&r.x) < 1e-5, "{log}");
}

// HS071 with variables in wildly different units: y = s x with s below (nine orders of
// magnitude apart), the product constraint multiplied by ROW0, the sphere by ROW1, the
// objective by 1e3.
const S: [f64; 4] = [1e4, 1e-3, 1e2, 1e-5];
const ROW0: f64 = 1e2;
const ROW1: f64 = 1e-2;

fn scaled_hs071() -> AdProblem {
    let x0 = [1.0, 5.0, 5.0, 1.0];
    let mut p = AdProblem::new(
        "hs071_badly_scaled",
        (0..4).map(|j| x0[j] * S[j]).collect(),
        (0..4).map(|j| S[j]).collect(),
        (0..4).map(|j| 5.0 * S[j]).collect(),
        vec![25.0 * ROW0, 40.0 * ROW1],
        vec![INF, 40.0 * ROW1],
        |y| {
            let x: Vec<Ad> = (0..4).map(|j| y[j] / S[j]).collect();
            1e3 * (x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
        },
        |y| {
            let x: Vec<Ad> = (0..4).map(|j| y[j] / S[j]).collect();
            vec![
                ROW0 * (x[0] * x[1] * x[2] * x[3]),
                ROW1 * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]),
            ]
        },
        1e3 * 17.0140173,
    );
    p.var_nominal = Some(S.to_vec());
    p
}

#[test]
fn badly_scaled_problem_converges_with_nominal_values() {
    let mut p = scaled_hs071();
    let (r, log) = run(&mut p, &SqpSettings::default());
    assert_eq!(r.status, SqpStatus::Converged, "{log}");
    assert!(
        ((r.objective - p.f_star) / p.f_star).abs() < 1e-6,
        "{}\n{log}",
        r.objective
    );
    // Feasibility relative to the row magnitudes.
    let g = p.constraint_values(&r.x);
    assert!(g[0] >= 25.0 * ROW0 * (1.0 - 1e-8));
    assert!((g[1] - 40.0 * ROW1).abs() <= 40.0 * ROW1 * 1e-8);
    assert!(log.contains("scaling: on"), "the log reports the scaling");
}

#[test]
fn line_search_backs_off_where_the_objective_cannot_be_evaluated() {
    // min x - ln x (minimum 1 at x = 1) from x = 10 without bounds: full steps leave the
    // domain of ln, where the evaluation fails (NaN).
    let mut p = AdProblem::new(
        "log_domain",
        vec![10.0],
        vec![NINF],
        vec![INF],
        vec![],
        vec![],
        |x| x[0] - x[0].ln(),
        |_| vec![],
        1.0,
    );
    let (r, log) = run(&mut p, &SqpSettings::default());
    assert_eq!(r.status, SqpStatus::Converged, "{log}");
    assert!((r.x[0] - 1.0).abs() < 1e-5);
    assert!((r.objective - 1.0).abs() < 1e-9);
}

#[test]
fn evaluation_error_at_the_start_is_reported() {
    let mut p = AdProblem::new(
        "bad_start",
        vec![-1.0],
        vec![NINF],
        vec![INF],
        vec![],
        vec![],
        |x| x[0].ln(),
        |_| vec![],
        f64::NAN,
    );
    let (r, _) = run(&mut p, &SqpSettings::default());
    assert!(
        matches!(r.status, SqpStatus::EvaluationError(_)),
        "{}",
        r.status
    );
}

#[test]
fn inconsistent_bounds_are_an_invalid_problem() {
    let mut p = AdProblem::new(
        "bad_bounds",
        vec![0.0],
        vec![1.0],
        vec![0.0],
        vec![],
        vec![],
        |x| x[0] * x[0],
        |_| vec![],
        0.0,
    );
    let (r, _) = run(&mut p, &SqpSettings::default());
    assert!(
        matches!(r.status, SqpStatus::InvalidProblem(_)),
        "{}",
        r.status
    );
}

#[test]
fn iteration_limit_and_time_limit_are_reported() {
    let mut settings = SqpSettings::default();
    settings
        .set("sqp.max_iterations", SettingValue::Number(2.0))
        .unwrap();
    let mut p = sqp_support::hs::hs106();
    let (r, log) = run(&mut p, &settings);
    assert_eq!(r.status, SqpStatus::IterationLimit, "{log}");
    assert_eq!(r.iterations, 2);
    settings
        .set("sqp.max_iterations", SettingValue::Number(500.0))
        .unwrap();
    settings
        .set("sqp.time_limit", SettingValue::Number(1e-9))
        .unwrap();
    let (r, log) = run(&mut p, &settings);
    assert_eq!(r.status, SqpStatus::TimeLimit, "{log}");
}

#[test]
fn the_log_has_one_row_per_iteration_with_every_column() {
    let mut p = sqp_support::hs::hs071();
    let (r, log) = run(&mut p, &SqpSettings::default());
    assert_eq!(r.status, SqpStatus::Converged);
    for column in [
        "iter",
        "objective",
        "inf_pr",
        "inf_du",
        "step",
        "merit",
        "penalty",
        "qp",
        "qp_it",
        "hess",
        "time",
    ] {
        assert!(log.contains(column), "column {column} missing:\n{log}");
    }
    let rows = log
        .lines()
        .filter(|l| {
            l.trim_start()
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_digit())
        })
        .count();
    assert!(rows > r.iterations, "{log}");
    let silent = SqpSettings {
        print_level: 0,
        ..SqpSettings::default()
    };
    let (_, quiet) = run(&mut p, &silent);
    assert!(quiet.is_empty());
}
