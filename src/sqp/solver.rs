//! The SQP main loop: set-up checks, then per iteration: KKT test (scaled and unscaled, then
//! the second-order check of `second_order`), QP (normal, or elastic when the linearisation is
//! inconsistent), local-infeasibility test (with the feasibility restoration of
//! `restoration`), penalty update, l1-merit line search with a second-order correction, the
//! block Hessian update, and the tests for diverging iterates (`Unbounded`).
//!
//! Every failure ends in an `SqpStatus`; nothing here panics or prints (the log is a
//! writer passed in).

// Loops index several parallel arrays (rows, bounds, scale factors) at once.
#![allow(clippy::needless_range_loop)]
// `vec![0..n]` is one Hessian block covering all variables, as intended.
#![allow(clippy::single_range_in_vec_init)]

mod restoration;
mod second_order;

use second_order::Verdict;

use super::augment::Augmentation;
use super::hessian::{blocks_covering, is_partition, HessianApprox, UpdateSummary};
use super::log::{IterationLog, LogRow};
use super::merit::{
    directional_derivative, merit, next_step_length, row_violations, update_weights,
};
use super::qp::{KeptSolver, QpBounds, QpData, QpLayout, QpOptions, QpSolution};
use super::result::SqpResult;
use super::scaling::{ScaledNlp, Scaling};
use super::settings::{HessianKind, SqpSettings};
use super::start::{determined_multipliers, StartBounds};
use super::status::SqpStatus;
use super::termination::{
    both_measures, lagrangian_gradient, violation, BothMeasures, KktBounds, KktLevel, KktMeasures,
    KktPoint, KktTolerances, KktWork, UnscaledView,
};
use crate::nlp::{CscPattern, Nlp};
use clarabel::solver::SolverStatus;
use restoration::Restored;
use std::io::Write;
use std::time::Instant;

/// A starting point with optional multipliers (unscaled, sign convention of `result.rs`),
/// e.g. the solution of a previous solve step.
#[derive(Clone, Debug, Default)]
pub struct StartPoint {
    pub x: Vec<f64>,
    pub constraint_multipliers: Option<Vec<f64>>,
    pub bound_multipliers: Option<Vec<f64>>,
}

/// Solves the NLP from its own initial point.
pub fn solve(nlp: &mut dyn Nlp, settings: &SqpSettings, log: &mut dyn Write) -> SqpResult {
    solve_from(nlp, settings, None, log)
}

fn empty_result(status: SqpStatus, n: usize, m: usize, started: Instant) -> SqpResult {
    SqpResult {
        status,
        x: vec![f64::NAN; n],
        objective: f64::NAN,
        constraint_values: vec![f64::NAN; m],
        constraint_multipliers: vec![0.0; m],
        bound_multipliers: vec![0.0; n],
        primal_infeasibility: f64::NAN,
        dual_infeasibility: f64::NAN,
        scaled_primal_infeasibility: f64::NAN,
        scaled_stationarity: f64::NAN,
        scaled_complementarity: f64::NAN,
        relative: KktMeasures {
            primal: f64::NAN,
            stationarity: f64::NAN,
            complementarity: f64::NAN,
        },
        iterations: 0,
        qp_solves: 0,
        qp_iterations: 0,
        qp_predicted: 0,
        function_evaluations: 0,
        derivative_evaluations: 0,
        hessian_evaluations: 0,
        hessian_stats: Default::default(),
        elastic_iterations: 0,
        second_order_corrections: 0,
        merit_penalty: 0.0,
        solve_time: started.elapsed().as_secs_f64(),
        qp_time: 0.0,
        evaluation_time: 0.0,
    }
}

/// Checks dimensions, the Jacobian pattern and the bounds; returns a message on failure.
fn check_problem(nlp: &dyn Nlp, x0: &[f64]) -> Result<(), String> {
    let n = nlp.n_vars();
    let m = nlp.n_cons();
    let (xl, xu) = nlp.var_bounds();
    let (gl, gu) = nlp.con_bounds();
    if xl.len() != n || xu.len() != n {
        return Err(format!(
            "variable bounds have lengths {} and {}, expected {n}",
            xl.len(),
            xu.len()
        ));
    }
    if gl.len() != m || gu.len() != m {
        return Err(format!(
            "constraint bounds have lengths {} and {}, expected {m}",
            gl.len(),
            gu.len()
        ));
    }
    if x0.len() != n {
        return Err(format!(
            "initial point has length {}, expected {n}",
            x0.len()
        ));
    }
    if let Some(j) = x0.iter().position(|v| !v.is_finite()) {
        return Err(format!("initial point entry {j} is {}", x0[j]));
    }
    for (what, lo, hi) in [("variable", xl, xu), ("constraint", gl, gu)] {
        for i in 0..lo.len() {
            if lo[i].is_nan() || hi[i].is_nan() {
                return Err(format!("{what} {i} has a NaN bound"));
            }
            if lo[i] > hi[i] {
                return Err(format!(
                    "{what} {i} has lower bound {} above upper bound {}",
                    lo[i], hi[i]
                ));
            }
            if lo[i] == f64::INFINITY || hi[i] == f64::NEG_INFINITY {
                return Err(format!("{what} {i} has an impossible infinite bound"));
            }
        }
    }
    let p = nlp.jacobian_pattern();
    if p.n_rows != m || p.n_cols != n || p.col_ptr.len() != n + 1 {
        return Err("Jacobian pattern dimensions do not match the NLP".into());
    }
    if p.col_ptr[0] != 0 || p.col_ptr[n] != p.row_idx.len() {
        return Err("Jacobian pattern column pointers are inconsistent".into());
    }
    for j in 0..n {
        if p.col_ptr[j] > p.col_ptr[j + 1] {
            return Err("Jacobian pattern column pointers decrease".into());
        }
        let rows = &p.row_idx[p.col_ptr[j]..p.col_ptr[j + 1]];
        if rows.iter().any(|&r| r >= m) || rows.windows(2).any(|w| w[0] >= w[1]) {
            return Err(format!("Jacobian pattern column {j} has bad row indices"));
        }
    }
    if let Some(h) = nlp.hessian_pattern() {
        if h.n_rows != n
            || h.n_cols != n
            || h.col_ptr.len() != n + 1
            || h.col_ptr[n] != h.row_idx.len()
        {
            return Err("Hessian pattern dimensions do not match the NLP".into());
        }
        for j in 0..n {
            if h.col_ptr[j] > h.col_ptr[j + 1]
                || h.row_idx[h.col_ptr[j]..h.col_ptr[j + 1]]
                    .iter()
                    .any(|&r| r < j || r >= n)
            {
                return Err(format!(
                    "Hessian pattern column {j} is not lower triangular"
                ));
            }
        }
    }
    Ok(())
}

/// The QP layouts and Clarabel bookkeeping of one solve.
struct Qps {
    normal: QpLayout,
    elastic: QpLayout,
    max_iterations: u32,
    /// This iteration's tolerance of the normal QP and its second-order correction.
    tolerance: f64,
    /// The elastic and feasibility QPs, which decide local infeasibility, always use the
    /// tightest tolerance (`qp_tolerance`).
    tight_tolerance: f64,
    solves: usize,
    iterations: usize,
    seconds: f64,
    prediction: Prediction,
}

/// When a normal QP is first tried on the last one's active set (`qp/predict.rs`).
struct Prediction {
    enabled: bool,
    /// The active set of the last normal QP answer; empty before the first.
    active: Vec<bool>,
    kept: KeptSolver,
    /// Normal QPs still to be solved in full before the next try.
    skip: u32,
    /// Failed tries in a row: after k of them the next 2^k normal QPs (at most
    /// `MAX_PREDICTION_SKIP`) skip the prediction, so a solve whose active set keeps
    /// changing (Goddard's singular arc) pays for few failed tries.
    failures: u32,
    hits: usize,
}

/// Longest run of normal QPs solved in full after failed predictions.
const MAX_PREDICTION_SKIP: u32 = 8;

impl Qps {
    fn solve(
        &mut self,
        elastic: bool,
        data: &QpData<'_>,
        bounds: &QpBounds<'_>,
        time_left: f64,
    ) -> QpSolution {
        let start = Instant::now();
        let options = QpOptions {
            max_iterations: self.max_iterations,
            tolerance: if elastic {
                self.tight_tolerance
            } else {
                self.tolerance
            },
            time_limit: time_left,
        };
        let prediction = &mut self.prediction;
        if !elastic && prediction.enabled && !prediction.active.is_empty() {
            if prediction.skip > 0 {
                prediction.skip -= 1;
            } else {
                let predicted = self.normal.solve_predicted(
                    data,
                    bounds,
                    &options,
                    &prediction.active,
                    &mut prediction.kept,
                );
                if let Some(sol) = predicted {
                    let prediction = &mut self.prediction;
                    prediction.hits += 1;
                    prediction.failures = 0;
                    prediction.active.clone_from(&sol.active);
                    self.solves += 1;
                    self.iterations += sol.iterations as usize;
                    self.seconds += start.elapsed().as_secs_f64();
                    return sol;
                }
                prediction.failures += 1;
                prediction.skip = (1 << prediction.failures.min(4)).min(MAX_PREDICTION_SKIP);
            }
        }
        let layout = if elastic { &self.elastic } else { &self.normal };
        let sol = layout.solve(data, bounds, &options);
        if !elastic && usable(sol.status) {
            self.prediction.active.clone_from(&sol.active);
        }
        self.solves += 1;
        self.iterations += sol.iterations as usize;
        self.seconds += start.elapsed().as_secs_f64();
        sol
    }
}

/// The QP tolerance of one iteration (inexact QP solves, docs/solver.md): a fixed fraction
/// of the largest scaled KKT measure at the current point, within [`qp_tolerance`,
/// `qp_loose_tolerance`]. Far from the solution a loose QP gives a step as good for the SQP
/// as an exact one, at fewer interior-point iterations; near it the tolerance tightens with
/// the KKT measures, so the final steps and multipliers are as accurate as before. At the
/// acceptable level the tightest tolerance is used (a solve that stalls there, as HS116
/// does, must end at the point a tight QP gives).
fn qp_tolerance(settings: &SqpSettings, measures: &KktMeasures) -> f64 {
    let largest = measures
        .primal
        .max(measures.stationarity)
        .max(measures.complementarity);
    let loose = settings.qp_loose_tolerance.max(settings.qp_tolerance);
    if largest.is_finite() {
        (settings.qp_tolerance_factor * largest).clamp(settings.qp_tolerance, loose)
    } else {
        settings.qp_tolerance
    }
}

/// The final correction runs when the scaled violation of a converged point is above this
/// fraction of `feasibility_tolerance`.
const FINAL_CORRECTION_FRACTION: f64 = 1e-2;

/// Accepted points whose merit the nonmonotone line search may compare against.
const NONMONOTONE_MEMORY: usize = 4;

fn usable(status: SolverStatus) -> bool {
    matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
}

fn infeasible(status: SolverStatus) -> bool {
    matches!(
        status,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
    )
}

/// An inexact answer (iteration limit, insufficient progress, numerical error) is still a
/// step when Clarabel's residuals are small.
fn usable_inexact(sol: &QpSolution) -> bool {
    !sol.step.is_empty() && sol.primal_residual <= 1e-6 && sol.dual_residual <= 1e-6
}

/// The QP column of the log; `predicted`: solved on the last QP's active set.
fn status_name(status: SolverStatus, elastic: bool, predicted: bool) -> String {
    let base = match status {
        SolverStatus::Solved if predicted => "predicted",
        SolverStatus::Solved => "solved",
        SolverStatus::AlmostSolved => "almost",
        SolverStatus::PrimalInfeasible => "infeasible",
        SolverStatus::AlmostPrimalInfeasible => "almost_inf",
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => "unbounded",
        SolverStatus::MaxIterations => "max_iter",
        SolverStatus::MaxTime => "max_time",
        SolverStatus::NumericalError => "num_error",
        SolverStatus::InsufficientProgress => "no_progress",
        SolverStatus::Unsolved | SolverStatus::CallbackTerminated => "unsolved",
    };
    if elastic {
        format!("E:{base}")
    } else {
        base.to_string()
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// J d for the CSC Jacobian values.
fn jac_times(pattern: &CscPattern, jac: &[f64], d: &[f64], out: &mut [f64]) {
    out.iter_mut().for_each(|v| *v = 0.0);
    for j in 0..pattern.n_cols {
        for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
            out[pattern.row_idx[k]] += jac[k] * d[j];
        }
    }
}

/// P's values of this iteration: the normal QP's (augmented or the clipped blocks, in the
/// normal layout's order) and the elastic QP's (the clipped blocks).
struct QpHessian<'a> {
    normal: &'a [f64],
    elastic: &'a [f64],
    /// rho of the normal QP's augmentation (0 when it is not augmented).
    rho: f64,
}

impl<'a> QpHessian<'a> {
    /// `augmented_upper` serves the normal QP when the layout is augmented, the clipped
    /// blocks `clipped_upper` otherwise; the elastic QP always takes the clipped blocks.
    fn new(
        augmented: bool,
        augmented_upper: &'a [f64],
        clipped_upper: &'a [f64],
        rho: f64,
    ) -> QpHessian<'a> {
        QpHessian {
            normal: if augmented {
                augmented_upper
            } else {
                clipped_upper
            },
            elastic: clipped_upper,
            rho,
        }
    }
}

/// The step the QP stage chose for this iteration.
struct Step {
    d: Vec<f64>,
    lambda: Vec<f64>,
    nu: Vec<f64>,
    /// Linearised violation the step leaves in each row (elastic slacks; empty for a step of
    /// the normal QP).
    linear_violations: Vec<f64>,
    elastic: bool,
    status: SolverStatus,
    qp_iterations: u32,
    /// Solved on the last QP's active set (`qp/predict.rs`).
    predicted: bool,
}

enum StepOutcome {
    Step(Step),
    /// The linearisation is inconsistent and no step reduces the violation.
    Infeasible,
    /// The wall-time limit ran out inside a QP.
    TimeLimit,
    /// Clarabel failed on the normal QP and its elastic retry, with this status.
    QpFailed(SolverStatus),
}

/// Solves one SQP iteration's solver state.
#[derive(Clone)]
struct State {
    x: Vec<f64>,
    f: f64,
    g: Vec<f64>,
    grad: Vec<f64>,
    jac: Vec<f64>,
    lambda: Vec<f64>,
    nu: Vec<f64>,
}

impl State {
    /// The functions and derivatives at scaled `x`, with these multipliers: a point the
    /// solver moves to outside its line search (a correction, a restoration, an escape).
    fn at(
        problem: &mut ScaledNlp<'_>,
        x: Vec<f64>,
        lambda: Vec<f64>,
        nu: Vec<f64>,
    ) -> Result<State, crate::nlp::EvalError> {
        let mut g = vec![0.0; problem.n_cons];
        let f = problem.eval_functions(&x, &mut g)?;
        let mut grad = vec![0.0; problem.n_vars];
        let mut jac = vec![0.0; problem.pattern.nnz()];
        problem.eval_derivatives(&x, &mut grad, &mut jac)?;
        Ok(State {
            x,
            f,
            g,
            grad,
            jac,
            lambda,
            nu,
        })
    }
}

/// Solves the NLP from `start` (or the NLP's initial point), logging to `log`.
pub fn solve_from(
    nlp: &mut dyn Nlp,
    settings: &SqpSettings,
    start: Option<&StartPoint>,
    log: &mut dyn Write,
) -> SqpResult {
    let started = Instant::now();
    let n = nlp.n_vars();
    let m = nlp.n_cons();
    if let Err(e) = settings.validate() {
        return empty_result(SqpStatus::InvalidProblem(e.to_string()), n, m, started);
    }
    let x_start = match start {
        Some(s) => s.x.clone(),
        None => nlp.initial_point(),
    };
    if let Err(message) = check_problem(nlp, &x_start) {
        return empty_result(SqpStatus::InvalidProblem(message), n, m, started);
    }
    if settings.hessian == HessianKind::Exact && nlp.hessian_pattern().is_none() {
        return empty_result(
            SqpStatus::InvalidProblem(
                "sqp.hessian = \"exact\" but the NLP provides no Hessian".into(),
            ),
            n,
            m,
            started,
        );
    }
    let mut log = IterationLog::new(log, settings.print_level);
    let (xl, xu) = nlp.var_bounds();
    let (x_lower_unscaled, x_upper_unscaled) = (xl.to_vec(), xu.to_vec());
    let (gl, gu) = nlp.con_bounds();
    let (g_lower_unscaled, g_upper_unscaled) = (gl.to_vec(), gu.to_vec());
    let var_nominal = nlp.var_nominal();
    let nominal_sources = nlp.var_nominal_sources();
    let con_nominal = nlp.con_nominal();
    let nlp_blocks = nlp.hessian_blocks();
    let seeds = nlp.integral_vars();
    let pattern = nlp.jacobian_pattern().clone();
    let nnz = pattern.nnz();

    // Starting point: inside the variable bounds.
    let x0: Vec<f64> = (0..n)
        .map(|j| x_start[j].clamp(x_lower_unscaled[j], x_upper_unscaled[j]))
        .collect();

    // Scaling from the derivatives at the start (unscaled evaluation through an identity
    // scaling).
    let mut problem = ScaledNlp::new(nlp, pattern.clone(), Scaling::identity(n, m));
    let mut grad = vec![0.0; n];
    let mut jac = vec![0.0; nnz];
    if let Err(e) = problem.eval_derivatives(&x0, &mut grad, &mut jac) {
        // The starting point is the result: with its values when they can be evaluated.
        let mut r = empty_result(SqpStatus::EvaluationError(e), n, m, started);
        r.derivative_evaluations = 1;
        let mut g0 = vec![0.0; m];
        if let Ok(f0) = problem.eval_functions(&x0, &mut g0) {
            r.objective = f0;
            r.constraint_values = g0;
        }
        r.function_evaluations = 1;
        r.x = x0;
        return r;
    }
    let scaling = if settings.scaling {
        Scaling::compute(settings, &var_nominal, &con_nominal, &pattern, &grad, &jac)
    } else {
        Scaling::identity(n, m)
    };
    let counts = problem.counts.clone();
    drop(problem);
    let mut problem = ScaledNlp::new(nlp, pattern.clone(), scaling);
    problem.counts = counts;
    let x_lower = problem.x_lower.clone();
    let x_upper = problem.x_upper.clone();
    let g_lower = problem.g_lower.clone();
    let g_upper = problem.g_upper.clone();

    // Hessian blocks.
    let mut blocks_note = None;
    let mut blocks = match settings.hessian {
        HessianKind::DenseBfgs => vec![0..n],
        _ if is_partition(&nlp_blocks, n) => nlp_blocks,
        _ => {
            blocks_note =
                Some("the NLP's Hessian blocks do not partition the variables: one dense block");
            vec![0..n]
        }
    };
    if n == 0 {
        blocks.clear();
    }
    let hessian_pattern = if settings.hessian == HessianKind::Exact {
        problem.hessian_pattern()
    } else {
        None
    };
    if let Some(hp) = &hessian_pattern {
        blocks = blocks_covering(&blocks, hp);
    }
    let mut hessian = HessianApprox::new(
        settings.hessian,
        blocks.clone(),
        settings.hessian_min_eigenvalue,
    );
    log.header(n, m, blocks.len(), settings.hessian.key_value());
    if let Some(note) = blocks_note {
        log.note(note);
    }
    log.scaling(settings.scaling, &problem.scaling, &nominal_sources);

    let qp_bounds_owned = (
        x_lower.clone(),
        x_upper.clone(),
        g_lower.clone(),
        g_upper.clone(),
    );
    let qp_bounds = QpBounds {
        x_lower: &qp_bounds_owned.0,
        x_upper: &qp_bounds_owned.1,
        g_lower: &qp_bounds_owned.2,
        g_upper: &qp_bounds_owned.3,
    };
    let mut qps = Qps {
        normal: QpLayout::new(&pattern, &qp_bounds, &blocks, false),
        elastic: QpLayout::new(&pattern, &qp_bounds, &blocks, true),
        max_iterations: settings.qp_max_iterations,
        tolerance: settings.qp_tolerance,
        tight_tolerance: settings.qp_tolerance,
        solves: 0,
        iterations: 0,
        seconds: 0.0,
        prediction: Prediction {
            // Quasi-Newton Hessians are not predicted: with block SR1 the predicted steps
            // cost Ariane case 1 four more iterations (41 -> 45) at the same time, and at
            // HS116's iteration 9 the predicted multipliers certified a KKT point 3.6e-5
            // above the published optimum, which the interior-point QPs leave.
            enabled: settings.qp_prediction && settings.hessian == HessianKind::Exact,
            active: Vec::new(),
            kept: KeptSolver::default(),
            skip: 0,
            failures: 0,
            hits: 0,
        },
    };
    let tolerances = KktTolerances {
        stationarity: settings.tolerance,
        feasibility: settings.feasibility_tolerance,
        complementarity: settings.complementarity_tolerance,
        acceptable_factor: settings.acceptable_factor,
    };

    // Initial point, scaled.
    let mut x: Vec<f64> = (0..n)
        .map(|j| x0[j] / problem.scaling.var_scale[j])
        .collect();
    for j in 0..n {
        // Rounding of the division must not leave the scaled box.
        x[j] = x[j].clamp(x_lower[j], x_upper[j]);
    }
    let mut g = vec![0.0; m];
    let f = match problem.eval_functions(&x, &mut g) {
        Ok(f) => f,
        Err(e) => {
            return finish_early(SqpStatus::EvaluationError(e), &problem, &qps, n, m, started)
        }
    };
    if let Err(e) = problem.eval_derivatives(&x, &mut grad, &mut jac) {
        return finish_early(SqpStatus::EvaluationError(e), &problem, &qps, n, m, started);
    }
    let mut lambda = vec![0.0; m];
    let mut nu = vec![0.0; n];
    if let Some(s) = start {
        let sf = problem.scaling.obj_scale;
        if let Some(l) = &s.constraint_multipliers {
            if l.len() == m && l.iter().all(|v| v.is_finite()) {
                for i in 0..m {
                    lambda[i] = l[i] * sf / problem.scaling.con_scale[i];
                }
            }
        }
        if let Some(b) = &s.bound_multipliers {
            if b.len() == n && b.iter().all(|v| v.is_finite()) {
                for j in 0..n {
                    nu[j] = b[j] * sf * problem.scaling.var_scale[j];
                }
            }
        }
    }
    if settings.start_multipliers {
        // Only a cold start: a supplied start keeps its multipliers.
        let cold = start.is_none_or(|s| s.constraint_multipliers.is_none());
        if cold {
            let bounds = StartBounds {
                x_lower: &x_lower,
                x_upper: &x_upper,
                g_lower: &g_lower,
                g_upper: &g_upper,
            };
            let set =
                determined_multipliers(&pattern, &jac, &grad, &x, &bounds, &seeds, &mut lambda);
            if set > 0 && settings.print_level >= 2 {
                log.note(&format!(
                    "starting multipliers: {set} rows determined by stationarity (start.rs)"
                ));
            }
        }
    }
    let mut state = State {
        x,
        f,
        g,
        grad,
        jac,
        lambda,
        nu,
    };

    let f_start = state.f;
    // One dense quasi-Newton block (an unstructured NLP) starts from the identity times the
    // gradient's size, so that the first step, which knows no curvature yet, is one nominal
    // unit long: from the plain identity a gradient of 100 throws the first step 100 units
    // out, where an exponential may have underflowed and the gradient vanished.
    if blocks.len() == 1 && settings.hessian != HessianKind::Exact {
        hessian.start_scaled(inf_norm(&state.grad).max(1.0));
    }
    let kkt_bounds_owned = (pattern.clone(), x_lower, x_upper, g_lower, g_upper);
    let kkt_bounds = KktBounds {
        pattern: &kkt_bounds_owned.0,
        x_lower: &kkt_bounds_owned.1,
        x_upper: &kkt_bounds_owned.2,
        g_lower: &kkt_bounds_owned.3,
        g_upper: &kkt_bounds_owned.4,
    };
    let view_owned = (
        problem.scaling.var_scale.clone(),
        problem.scaling.con_scale.clone(),
        problem.scaling.row_from_nominal.clone(),
    );
    let kkt_view = UnscaledView {
        obj_scale: problem.scaling.obj_scale,
        var_scale: &view_owned.0,
        con_scale: &view_owned.1,
        row_from_nominal: &view_owned.2,
    };
    let mut work = vec![0.0; n];
    let mut kkt_work = KktWork::new(n, m);
    // The exact Hessian goes to the normal QP augmented (augment.rs) where the layout allows
    // it; the elastic and feasibility QPs keep the clipped blocks.
    let mut augmentation = if hessian_pattern.is_some() && settings.hessian_augmentation {
        Augmentation::new(&qps.normal)
    } else {
        None
    };
    if let Some(aug) = &augmentation {
        let (col_ptr, row_idx) = aug.pattern();
        qps.normal.set_p_pattern(col_ptr.to_vec(), row_idx.to_vec());
    }
    let mut hessian_upper = Vec::with_capacity(qps.elastic.p_nnz());
    let mut raw_upper = Vec::new();
    let mut normal_upper = Vec::with_capacity(qps.normal.p_nnz());
    let mut rho = 0.0;
    let mut hessian_values = vec![0.0; hessian_pattern.as_ref().map_or(0, |p| p.nnz())];
    let mut hessian_lambda = state.lambda.clone();

    // Penalty weights of the merit, one per row (merit.rs); `penalty` is the largest, for the
    // log and the result.
    let mut weights = vec![0.0f64; m];
    let mut penalty = 0.0f64;
    let mut violations = Vec::with_capacity(m);
    let mut elastic_weight = settings.elastic_penalty;
    let mut iteration = 0usize;
    let mut acceptable_count = 0usize;
    let mut previous_f: Option<f64> = None;
    let mut elastic_iterations = 0usize;
    let mut soc_accepted = 0usize;
    let mut just_reset = false;
    let mut restorations = 0usize;
    let mut unbounded_qps = 0usize;
    let mut escapes = 0usize;
    // The exact Hessian's pattern for the second-order check (second_order.rs), on problems
    // small enough for it.
    let second_order_pattern = if n <= second_order::MAX_DENSE {
        problem.hessian_pattern()
    } else {
        None
    };
    let mut last = LastIteration::default();
    // (objective, violation of each row) of the last accepted points, for the nonmonotone
    // reference merit of the line search (a remedy for the Maratos effect next to the
    // second-order correction).
    let mut history: std::collections::VecDeque<(f64, Vec<f64>)> =
        std::collections::VecDeque::new();
    log.table_header();

    // Set where the point is stationary for the violation to first order: the next pass
    // runs the feasibility restoration before anything else.
    let mut restore = false;
    // A status the point has earned to first order; the next pass makes the second-order
    // check (second_order.rs) before it is given.
    let mut candidate: Option<SqpStatus> = None;
    let status = loop {
        if let Some(status) = candidate.take() {
            let pattern = second_order_pattern.as_ref();
            let escapes_left = escapes < second_order::MAX_ESCAPES;
            let verdict = pattern.map_or(Verdict::Minimum, |p| {
                second_order::verdict(&mut problem, p, &state, &weights, &qp_bounds, escapes_left)
            });
            match verdict {
                Verdict::Minimum => break status,
                Verdict::Saddle(eigenvalue) => {
                    log.note(&format!(
                        "second-order check: curvature {eigenvalue:.2e} on the null space of \
                         the active constraints, and no step along it lowers the merit: not a \
                         minimum"
                    ));
                    break SqpStatus::NotAMinimum { iteration };
                }
                Verdict::Escape(next, eigenvalue) => {
                    log.note(&format!(
                        "second-order check: curvature {eigenvalue:.2e} on the null space of \
                         the active constraints (not a minimum); a step along it"
                    ));
                    state = next;
                    history.clear();
                    acceptable_count = 0;
                    escapes += 1;
                    iteration += 1;
                }
            }
        }
        if std::mem::take(&mut restore) {
            let resumed = Resume {
                hessian: &mut hessian,
                hessian_lambda: &mut hessian_lambda,
                history: &mut history,
                restorations: &mut restorations,
                iteration: &mut iteration,
            };
            let restored = (&mut problem, &mut qps, &qp_bounds);
            let time_left = settings.time_limit - started.elapsed().as_secs_f64();
            if let Some(status) =
                restore_or_stop(restored, &mut state, resumed, settings, time_left, &mut log)
            {
                break status;
            }
            just_reset = true;
        }
        // Stage 1: KKT test at the current point with the current multipliers.
        let measures = measure(&state, &kkt_bounds, &kkt_view, &mut kkt_work);
        log_row(
            &mut log, &problem, &state, &measures, &last, penalty, iteration, started, &mut work,
        );
        let level = tolerances.level_of_both(&measures);
        let stopping = match level {
            KktLevel::Converged => Some(SqpStatus::Converged),
            KktLevel::Acceptable => {
                // Only while the objective has stalled: a slow but steady descent (a
                // quasi-Newton crawl along a valley) is not yet at its optimum.
                let stalled = previous_f.is_some_and(|p: f64| {
                    (state.f - p).abs()
                        <= ACCEPTABLE_OBJECTIVE_CHANGE
                            * settings.tolerance
                            * state.f.abs().max(p.abs())
                });
                acceptable_count = if stalled { acceptable_count + 1 } else { 0 };
                (acceptable_count >= settings.acceptable_iterations)
                    .then_some(SqpStatus::Acceptable)
            }
            KktLevel::No => {
                acceptable_count = 0;
                None
            }
        };
        previous_f = Some(state.f);
        if let Some(status) = stopping {
            candidate = Some(status);
            continue;
        }
        let acceptable_now = tolerances.level_of_both(&measures) != KktLevel::No;
        if iteration >= settings.max_iterations {
            break SqpStatus::IterationLimit;
        }
        let elapsed = started.elapsed().as_secs_f64();
        if elapsed >= settings.time_limit {
            break SqpStatus::TimeLimit;
        }
        if super::stop::requested() {
            break SqpStatus::Interrupted;
        }
        let time_left = settings.time_limit - elapsed;

        // Stage 2: the Hessian for this QP.
        if let Some(hp) = &hessian_pattern {
            match problem.eval_hessian(&state.x, &hessian_lambda, hp, &mut hessian_values) {
                Ok(()) => hessian.set_exact(hp, &hessian_values),
                Err(e) => break SqpStatus::EvaluationError(e),
            }
        }
        let mut clipped = hessian.qp_upper_values(&mut hessian_upper);
        rho = 0.0;
        if let Some(aug) = &mut augmentation {
            hessian.raw_upper_values(&mut raw_upper);
            let a_values = qps.normal.a_values(&state.jac);
            let min_eigenvalue = settings.hessian_min_eigenvalue;
            match aug.choose(&raw_upper, &a_values, min_eigenvalue, &mut normal_upper) {
                Some((r, delta)) => {
                    rho = r;
                    clipped = 0;
                    if log.level >= 2 {
                        log.detail(&format!(
                            "exact Hessian augmented with rho {r:.1e}, delta {delta:.1e}"
                        ));
                    }
                }
                None => {
                    aug.fill(&hessian_upper, &a_values, 0.0, 0.0, &mut normal_upper);
                    if log.level >= 2 {
                        log.detail("exact Hessian not positive on the equality rows' null space: blocks clipped");
                    }
                }
            }
        }
        let qp_hessian = QpHessian::new(augmentation.is_some(), &normal_upper, &hessian_upper, rho);
        qps.tolerance = if acceptable_now {
            settings.qp_tolerance
        } else {
            qp_tolerance(settings, &measures.scaled)
        };

        // Stage 3: the QP step (normal, or elastic when the linearisation is inconsistent).
        let (_, theta) = violation(&state.g, kkt_bounds.g_lower, kkt_bounds.g_upper);
        let outcome = compute_step(
            &mut qps,
            &qp_bounds,
            &state,
            &qp_hessian,
            &mut elastic_weight,
            settings,
            theta,
            time_left,
            &mut log,
        );
        let step = match outcome {
            StepOutcome::Step(s) => s,
            StepOutcome::Infeasible => {
                restore = true;
                continue;
            }
            StepOutcome::TimeLimit => break SqpStatus::TimeLimit,
            StepOutcome::QpFailed(status) => {
                // An unbounded QP at a feasible point counts the second time (a spurious
                // DualInfeasible from Clarabel first gets the retry with a reset Hessian).
                let unbounded_qp = status == SolverStatus::DualInfeasible
                    && running_away(&state, &kkt_bounds, settings, f_start, false);
                unbounded_qps += usize::from(unbounded_qp);
                if running_away(&state, &kkt_bounds, settings, f_start, true) || unbounded_qps >= 2
                {
                    break SqpStatus::Unbounded { iteration };
                }
                if !just_reset {
                    let r = hessian.reset_all();
                    log.detail(&format!("QP failed: {r} Hessian blocks reset, QP repeated"));
                    just_reset = true;
                    last.hessian = UpdateSummary {
                        resets: r,
                        ..UpdateSummary::default()
                    };
                    continue;
                }
                if acceptable_now {
                    candidate = Some(SqpStatus::Acceptable);
                    continue;
                }
                break SqpStatus::QpFailure { status, iteration };
            }
        };
        if step.elastic {
            elastic_iterations += 1;
        }

        // Stage 4: KKT test at the current point with the QP multipliers (exact for a
        // zero step).
        if !step.elastic {
            let trial = KktPoint {
                x: &state.x,
                f_scaled: state.f,
                g: &state.g,
                grad: &state.grad,
                jac_values: &state.jac,
                lambda: &step.lambda,
                nu: &step.nu,
            };
            let m_qp = both_measures(&trial, &kkt_bounds, &kkt_view, &mut kkt_work);
            if tolerances.level_of_both(&m_qp) == KktLevel::Converged {
                state.lambda.copy_from_slice(&step.lambda);
                state.nu.copy_from_slice(&step.nu);
                last = LastIteration {
                    qp_status: status_name(step.status, false, step.predicted),
                    qp_iterations: step.qp_iterations,
                    step_length: 0.0,
                    ..LastIteration::default()
                };
                let measures = measure(&state, &kkt_bounds, &kkt_view, &mut kkt_work);
                log_row(
                    &mut log, &problem, &state, &measures, &last, penalty, iteration, started,
                    &mut work,
                );
                candidate = Some(SqpStatus::Converged);
                continue;
            }
        }

        // Stage 5: penalty update and line search on the l1 merit.
        let (largest, row) = update_weights(&mut weights, &step.lambda);
        if largest > penalty && log.level >= 2 {
            log.detail(&format!(
                "largest penalty weight {largest:.3e}: row {row} (multiplier {:.3e})",
                step.lambda.get(row).copied().unwrap_or(0.0)
            ));
        }
        penalty = largest;
        let d_norm = inf_norm(&step.d);
        let x_norm = inf_norm(&state.x);
        if d_norm <= 1e-15 * (1.0 + x_norm) && !step.elastic {
            // The QP sees no move but the KKT test failed: its multipliers are not accurate
            // enough, or the tolerances are below what the problem allows.
            if acceptable_now {
                candidate = Some(SqpStatus::Acceptable);
                continue;
            }
            if !just_reset {
                let r = hessian.reset_all();
                just_reset = true;
                last.hessian = UpdateSummary {
                    resets: r,
                    ..UpdateSummary::default()
                };
                continue;
            }
            break SqpStatus::LineSearchFailure { iteration };
        }
        row_violations(
            &state.g,
            kkt_bounds.g_lower,
            kkt_bounds.g_upper,
            &mut violations,
        );
        history.push_front((state.f, violations.clone()));
        history.truncate(NONMONOTONE_MEMORY);
        let reference = history
            .iter()
            .map(|(f, v)| merit(*f, v, &weights))
            .fold(f64::NEG_INFINITY, f64::max);
        let search = line_search(
            &mut problem,
            &mut qps,
            &qp_bounds,
            &state,
            &step,
            &qp_hessian,
            &weights,
            &violations,
            reference,
            settings,
            time_left,
            &mut log,
        );
        let accepted = match search {
            Ok(a) => a,
            Err(e) => break SqpStatus::EvaluationError(e),
        };
        let Some(accepted) = accepted else {
            if !just_reset {
                let r = hessian.reset_all();
                log.detail(&format!("line search failed: {r} Hessian blocks reset"));
                just_reset = true;
                last.hessian = UpdateSummary {
                    resets: r,
                    ..UpdateSummary::default()
                };
                continue;
            }
            if acceptable_now {
                candidate = Some(SqpStatus::Acceptable);
                continue;
            }
            if running_away(&state, &kkt_bounds, settings, f_start, true) {
                break SqpStatus::Unbounded { iteration };
            }
            // A failed line search at an infeasible point, stationary for the violation or
            // not, gets the restoration (as IPOPT's): the merit may simply weigh the
            // objective against a violation it cannot trade.
            if theta > settings.feasibility_tolerance && restorations < MAX_RESTORATIONS {
                restore = true;
                continue;
            }
            break SqpStatus::LineSearchFailure { iteration };
        };
        just_reset = false;
        if accepted.second_order {
            soc_accepted += 1;
        }

        // Stage 6: move, new derivatives, multipliers, Hessian update.
        let alpha = accepted.alpha;
        let s: Vec<f64> = (0..n).map(|j| accepted.x[j] - state.x[j]).collect();
        let mut new_lambda = state.lambda.clone();
        for i in 0..m {
            new_lambda[i] += alpha * (step.lambda[i] - state.lambda[i]);
        }
        let mut new_nu = state.nu.clone();
        for j in 0..n {
            new_nu[j] += alpha * (step.nu[j] - state.nu[j]);
        }
        // Lagrangian gradient at the old point with the new multipliers.
        let mut grad_lagrangian_old = vec![0.0; n];
        lagrangian_gradient(
            &state.grad,
            &pattern,
            &state.jac,
            &new_lambda,
            None,
            &mut grad_lagrangian_old,
        );
        let mut new_grad = vec![0.0; n];
        let mut new_jac = vec![0.0; nnz];
        if let Err(e) = problem.eval_derivatives(&accepted.x, &mut new_grad, &mut new_jac) {
            state.x = accepted.x;
            state.f = accepted.f;
            state.g = accepted.g;
            break SqpStatus::EvaluationError(e);
        }
        let mut y = vec![0.0; n];
        lagrangian_gradient(&new_grad, &pattern, &new_jac, &new_lambda, None, &mut y);
        for j in 0..n {
            y[j] -= grad_lagrangian_old[j];
        }
        let summary = hessian.update(&s, &y);
        // The exact Hessian is evaluated at the last QP's multipliers in full: the damped
        // `lambda` moves only by the step length, and on a short step it would keep the
        // curvature of the starting multipliers (zero at a cold start: no curvature at all in
        // rows such as an integral's tie row, where a Lagrange cost's second derivatives are).
        hessian_lambda.copy_from_slice(&step.lambda);
        state = State {
            x: accepted.x,
            f: accepted.f,
            g: accepted.g,
            grad: new_grad,
            jac: new_jac,
            lambda: new_lambda,
            nu: new_nu,
        };
        iteration += 1;
        if diverging(&state, &kkt_bounds, settings) {
            break SqpStatus::Unbounded { iteration };
        }
        last = LastIteration {
            qp_status: status_name(step.status, step.elastic, step.predicted)
                + if accepted.second_order { "+soc" } else { "" },
            qp_iterations: step.qp_iterations,
            step_length: alpha,
            hessian: summary,
            clipped,
            merit: accepted.merit,
        };
    };

    // Final correction: a converged point that is not exactly feasible gets one full QP step
    // (a Newton step on the active set, which squares the violation), kept only when the new
    // point passes the convergence test as well. Without it the last iterate's violation is
    // whatever the previous step left below the scaled tolerance: on HS106, whose rows hold
    // terms of 1e7, 1.2e-8 in the rows' own units.
    if status == SqpStatus::Converged {
        let elapsed = started.elapsed().as_secs_f64();
        let before = measure(&state, &kkt_bounds, &kkt_view, &mut kkt_work).scaled;
        // Below a hundredth of the tolerance squaring the violation buys nothing a user
        // can see, and the QP and the evaluation are a fifth of a four-iteration solve.
        let worth_it = before.primal > FINAL_CORRECTION_FRACTION * settings.feasibility_tolerance;
        if worth_it && elapsed < settings.time_limit {
            let correction = final_correction(
                &mut problem,
                &mut qps,
                &qp_bounds,
                (&kkt_bounds, &kkt_view),
                &state,
                &QpHessian::new(augmentation.is_some(), &normal_upper, &hessian_upper, rho),
                &tolerances,
                settings.time_limit - elapsed,
                &mut kkt_work,
            );
            if let Some((corrected, qp_iterations)) = correction {
                state = corrected;
                iteration += 1;
                let last = LastIteration {
                    qp_status: "final".into(),
                    qp_iterations,
                    step_length: 1.0,
                    merit: state.f,
                    ..LastIteration::default()
                };
                let measures = measure(&state, &kkt_bounds, &kkt_view, &mut kkt_work);
                log_row(
                    &mut log, &problem, &state, &measures, &last, penalty, iteration, started,
                    &mut work,
                );
            }
        }
    }

    let measures = measure(&state, &kkt_bounds, &kkt_view, &mut kkt_work);
    if settings.print_level >= 1 {
        log.note(&format!(
            "SQP finished after {iteration} iterations: {status}"
        ));
        let (a, b) = (&measures.scaled, &measures.unscaled);
        log.note(&format!(
            "KKT measures: scaled {:.1e} / {:.1e} / {:.1e}, unscaled (relative) {:.1e} / {:.1e} / \
             {:.1e} (stationarity / feasibility / complementarity; tolerances {:.0e} / {:.0e} / {:.0e})",
            a.stationarity,
            a.primal,
            a.complementarity,
            b.stationarity,
            b.primal,
            b.complementarity,
            settings.tolerance,
            settings.feasibility_tolerance,
            settings.complementarity_tolerance
        ));
    }
    build_result(
        status,
        &problem,
        &state,
        &measures,
        &qps,
        &hessian,
        Unscaled {
            x_lower: &x_lower_unscaled,
            x_upper: &x_upper_unscaled,
            g_lower: &g_lower_unscaled,
            g_upper: &g_upper_unscaled,
        },
        Totals {
            iteration,
            elastic_iterations,
            soc_accepted,
            penalty,
        },
        started,
        &mut work,
    )
}

/// The acceptable level ends a solve after `acceptable_iterations` iterations in a row only
/// while the objective moves by less than this times `tolerance`, relative, per iteration
/// (Goddard's singular arc at the end: 3e-7; a quasi-Newton crawl down MGH's penalty
/// function I: 1e-3).
const ACCEPTABLE_OBJECTIVE_CHANGE: f64 = 10.0;

/// Restoration phases in one solve: a problem that keeps leaving the feasible set after
/// each is declared infeasible at the next stationary point of its violation.
const MAX_RESTORATIONS: usize = 5;

/// What a resumed solve starts afresh after a restoration, and the counters it moves.
struct Resume<'a> {
    hessian: &'a mut HessianApprox,
    hessian_lambda: &'a mut Vec<f64>,
    history: &'a mut std::collections::VecDeque<(f64, Vec<f64>)>,
    restorations: &'a mut usize,
    iteration: &'a mut usize,
}

/// Runs a feasibility restoration from `state` (restoration.rs) and says how the solve goes
/// on: `None` resumes the SQP from the feasible point it found (now in `state`, the Hessian
/// reset, the multipliers zero), a status ends the solve at `state`. After
/// `MAX_RESTORATIONS` the first-order verdict stands.
fn restore_or_stop(
    (problem, qps, bounds): (&mut ScaledNlp<'_>, &mut Qps, &QpBounds<'_>),
    state: &mut State,
    resume: Resume<'_>,
    settings: &SqpSettings,
    time_left: f64,
    log: &mut IterationLog<'_>,
) -> Option<SqpStatus> {
    if *resume.restorations >= MAX_RESTORATIONS {
        return Some(SqpStatus::LocallyInfeasible);
    }
    *resume.restorations += 1;
    log.detail("locally infeasible to first order: feasibility restoration");
    let budget = settings.max_iterations.saturating_sub(*resume.iteration);
    let limits = (settings, budget);
    let r = restoration::restore(problem, qps, bounds, state.clone(), limits, time_left, log);
    *resume.iteration += r.iterations;
    let status = match r.outcome {
        Restored::Feasible(s) => {
            *state = s;
            resume.hessian.reset_all();
            resume.hessian_lambda.fill(0.0);
            resume.history.clear();
            return None;
        }
        Restored::Stationary(s) => {
            *state = s;
            SqpStatus::LocallyInfeasible
        }
        Restored::Budget(s) => {
            *state = s;
            SqpStatus::IterationLimit
        }
        Restored::Time(s) => {
            *state = s;
            SqpStatus::TimeLimit
        }
        Restored::Failed(e, s) => {
            *state = s;
            SqpStatus::EvaluationError(e)
        }
    };
    Some(status)
}

/// Beyond this a scaled objective (below minus it) or a scaled variable is diverging: IPOPT's
/// `diverging_iterates_tol`.
const DIVERGING: f64 = 1e20;
/// A failed solve whose scaled objective fell by this many times its starting size has run
/// away rather than failed.
const RUNAWAY: f64 = 1e10;

/// Feasible at the acceptable level (the violation of a diverging iterate is large in
/// absolute terms only through its size).
fn feasible_enough(state: &State, bounds: &KktBounds<'_>, settings: &SqpSettings) -> bool {
    let (v, _) = violation(&state.g, bounds.g_lower, bounds.g_upper);
    v <= settings.feasibility_tolerance * settings.acceptable_factor.sqrt()
}

/// A feasible iterate with a scaled objective below -1e20 or a scaled variable beyond 1e20.
fn diverging(state: &State, bounds: &KktBounds<'_>, settings: &SqpSettings) -> bool {
    (state.f <= -DIVERGING || inf_norm(&state.x) >= DIVERGING)
        && feasible_enough(state, bounds, settings)
}

/// At a failure: the feasible iterate's objective fell by `RUNAWAY` times its starting size
/// (`fallen`), or any feasible point (`!fallen`, for an unbounded QP).
fn running_away(
    state: &State,
    bounds: &KktBounds<'_>,
    settings: &SqpSettings,
    f_start: f64,
    fallen: bool,
) -> bool {
    let far = state.f <= f_start - RUNAWAY * f_start.abs().max(1.0);
    (far || !fallen) && feasible_enough(state, bounds, settings)
        || diverging(state, bounds, settings)
}

#[derive(Default)]
struct LastIteration {
    qp_status: String,
    qp_iterations: u32,
    step_length: f64,
    hessian: UpdateSummary,
    clipped: usize,
    merit: f64,
}

fn measure(
    state: &State,
    bounds: &KktBounds<'_>,
    view: &UnscaledView<'_>,
    work: &mut KktWork,
) -> BothMeasures {
    let point = KktPoint {
        x: &state.x,
        f_scaled: state.f,
        g: &state.g,
        grad: &state.grad,
        jac_values: &state.jac,
        lambda: &state.lambda,
        nu: &state.nu,
    };
    both_measures(&point, bounds, view, work)
}

#[allow(clippy::too_many_arguments)]
fn log_row(
    log: &mut IterationLog<'_>,
    problem: &ScaledNlp<'_>,
    state: &State,
    measures: &BothMeasures,
    last: &LastIteration,
    penalty: f64,
    iteration: usize,
    started: Instant,
    work: &mut [f64],
) {
    if log.level == 0 {
        return;
    }
    let s = &problem.scaling;
    let (primal, dual) = unscaled_infeasibilities(problem, state, work);
    let _ = s;
    log.row(&LogRow {
        iteration,
        objective: state.f / problem.scaling.obj_scale,
        primal_infeasibility: primal,
        dual_infeasibility: dual,
        complementarity: measures.scaled.complementarity,
        step_length: if iteration == 0 {
            f64::NAN
        } else {
            last.step_length
        },
        merit: if iteration == 0 { state.f } else { last.merit },
        penalty,
        qp_status: if iteration == 0 && last.qp_status.is_empty() {
            "-"
        } else {
            &last.qp_status
        },
        qp_iterations: last.qp_iterations,
        hessian: last.hessian,
        hessian_clipped: last.clipped,
        seconds: started.elapsed().as_secs_f64(),
    });
}

/// Largest unscaled constraint violation and unscaled Lagrangian-gradient norm.
fn unscaled_infeasibilities(
    problem: &ScaledNlp<'_>,
    state: &State,
    work: &mut [f64],
) -> (f64, f64) {
    let s = &problem.scaling;
    let mut primal = 0.0f64;
    for i in 0..problem.n_cons {
        let c = s.con_scale[i];
        let e = ((problem.g_lower[i] - state.g[i]) / c)
            .max((state.g[i] - problem.g_upper[i]) / c)
            .max(0.0);
        primal = primal.max(e);
    }
    lagrangian_gradient(
        &state.grad,
        &problem.pattern,
        &state.jac,
        &state.lambda,
        Some(&state.nu),
        work,
    );
    let mut dual = 0.0f64;
    for j in 0..problem.n_vars {
        dual = dual.max((work[j] / (s.obj_scale * s.var_scale[j])).abs());
    }
    (primal, dual)
}

/// Stage 3: the QP decisions. Normal QP first; Clarabel's statuses map to:
/// Solved / AlmostSolved -> step; PrimalInfeasible (or almost) -> elastic QP (with the
/// local-infeasibility test); MaxTime -> TimeLimit; other failures -> the inexact step if its
/// residuals are small, else the elastic QP, else QpFailed(status).
#[allow(clippy::too_many_arguments)]
fn compute_step(
    qps: &mut Qps,
    bounds: &QpBounds<'_>,
    state: &State,
    hessian: &QpHessian<'_>,
    elastic_weight: &mut f64,
    settings: &SqpSettings,
    theta: f64,
    time_left: f64,
    log: &mut IterationLog<'_>,
) -> StepOutcome {
    let data = QpData {
        x: &state.x,
        constraint_constant: &state.g,
        jac_values: &state.jac,
        gradient: &state.grad,
        hessian_upper: hessian.normal,
        slack_weight: 0.0,
        augmentation: hessian.rho,
    };
    let sol = qps.solve(false, &data, bounds, time_left);
    let normal_status = sol.status;
    if usable(sol.status) || (!infeasible(sol.status) && usable_inexact(&sol)) {
        if !usable(sol.status) {
            log.detail(&format!(
                "QP {:?}: inexact step used (residuals {:.1e}, {:.1e})",
                sol.status, sol.primal_residual, sol.dual_residual
            ));
        }
        return StepOutcome::Step(Step {
            d: sol.step,
            lambda: sol.lambda,
            nu: sol.nu,
            linear_violations: Vec::new(),
            elastic: false,
            status: sol.status,
            qp_iterations: sol.iterations,
            predicted: sol.predicted,
        });
    }
    if sol.status == SolverStatus::MaxTime {
        return StepOutcome::TimeLimit;
    }
    log.detail(&format!(
        "QP {:?}: elastic mode (weight {:.1e})",
        sol.status, elastic_weight
    ));

    // Elastic QP; the weight grows tenfold while the QP leaves most of the violation in
    // place (it prefers the objective to feasibility), up to max_elastic_penalty.
    let mut iterations = sol.iterations;
    let mut best: Option<QpSolution> = None;
    loop {
        let data = QpData {
            slack_weight: *elastic_weight,
            hessian_upper: hessian.elastic,
            augmentation: 0.0,
            ..data
        };
        let sol = qps.solve(true, &data, bounds, time_left);
        iterations += sol.iterations;
        if !(usable(sol.status) || usable_inexact(&sol)) {
            if sol.status == SolverStatus::MaxTime {
                return StepOutcome::TimeLimit;
            }
            if best.is_none() {
                return StepOutcome::QpFailed(if infeasible(normal_status) {
                    sol.status
                } else {
                    normal_status
                });
            }
            break;
        }
        let reduction = theta - sol.slack_sum;
        best = Some(sol);
        if reduction >= 0.1 * theta || *elastic_weight >= settings.max_elastic_penalty {
            break;
        }
        *elastic_weight = (*elastic_weight * 10.0).min(settings.max_elastic_penalty);
        log.detail(&format!("elastic weight raised to {:.1e}", elastic_weight));
    }
    let Some(sol) = best else {
        return StepOutcome::QpFailed(normal_status);
    };

    // Local infeasibility: a pure feasibility QP (identity Hessian, unit slack weight, no
    // objective) finds no step, i.e. x is a stationary point of the l1 violation.
    if theta > settings.feasibility_tolerance && sol.slack_sum > settings.feasibility_tolerance {
        let feas = feasibility_qp(qps, bounds, state, time_left);
        if (usable(feas.status) || usable_inexact(&feas))
            && inf_norm(&feas.step) <= settings.tolerance
        {
            log.detail(&format!(
                "feasibility QP: no step reduces the violation {:.3e} (step {:.1e})",
                theta,
                inf_norm(&feas.step)
            ));
            return StepOutcome::Infeasible;
        }
    }
    StepOutcome::Step(Step {
        d: sol.step,
        lambda: sol.lambda,
        nu: sol.nu,
        linear_violations: sol.row_slacks,
        elastic: true,
        status: sol.status,
        qp_iterations: iterations,
        predicted: false,
    })
}

/// Upper-triangle values of the identity in the layout's P order (the diagonal is the
/// last entry of every column).
fn identity_upper(qps: &Qps) -> Vec<f64> {
    let mut values = Vec::new();
    for count in qps.elastic.p_column_counts() {
        for r in 0..count {
            values.push(if r + 1 == count { 1.0 } else { 0.0 });
        }
    }
    values
}

/// True when the feasibility QP at the current point finds no step.
/// The pure feasibility QP at `state`: identity Hessian, unit slack weight, no objective (its
/// step minimises the linearised l1 violation plus a proximal term).
fn feasibility_qp(
    qps: &mut Qps,
    bounds: &QpBounds<'_>,
    state: &State,
    time_left: f64,
) -> QpSolution {
    let identity = identity_upper(qps);
    let zero = vec![0.0; state.x.len()];
    let data = QpData {
        x: &state.x,
        constraint_constant: &state.g,
        jac_values: &state.jac,
        gradient: &zero,
        hessian_upper: &identity,
        slack_weight: 1.0,
        augmentation: 0.0,
    };
    qps.solve(true, &data, bounds, time_left)
}

struct Accepted {
    x: Vec<f64>,
    f: f64,
    g: Vec<f64>,
    alpha: f64,
    merit: f64,
    second_order: bool,
}

/// Stage 5: backtracking on the l1 merit with the Armijo test; when the full step is
/// rejected, one second-order correction (a QP with the constraint constant
/// g(x + d) - J d) is tried first. Trial points where the NLP cannot be evaluated are
/// rejected like points of higher merit. `Ok(None)` is a failed search.
#[allow(clippy::too_many_arguments)]
fn line_search(
    problem: &mut ScaledNlp<'_>,
    qps: &mut Qps,
    bounds: &QpBounds<'_>,
    state: &State,
    step: &Step,
    hessian: &QpHessian<'_>,
    weights: &[f64],
    violations: &[f64],
    reference_merit: f64,
    settings: &SqpSettings,
    time_left: f64,
    log: &mut IterationLog<'_>,
) -> Result<Option<Accepted>, crate::nlp::EvalError> {
    let n = state.x.len();
    let m = state.g.len();
    let phi_0 = merit(state.f, violations, weights);
    let mut derivative = directional_derivative(
        dot(&state.grad, &step.d),
        violations,
        &step.linear_violations,
        weights,
    );
    let mut trial_violations = Vec::with_capacity(m);
    if derivative >= 0.0 {
        // Rounding in the QP answer: fall back on the curvature term, which is negative
        // for any nonzero step of a convex QP.
        derivative = -1e-12 * (1.0 + phi_0.abs());
    }
    let clamp = |j: usize, v: f64| v.clamp(bounds.x_lower[j], bounds.x_upper[j]);
    let mut alpha = 1.0;
    let mut g_trial = vec![0.0; m];
    let mut x_trial = vec![0.0; n];
    let mut tried_soc = !settings.second_order_correction;
    // Nonmonotone Armijo test against the largest merit of the last few points.
    let phi_ref = reference_merit.max(phi_0);
    loop {
        for j in 0..n {
            x_trial[j] = clamp(j, state.x[j] + alpha * step.d[j]);
        }
        let trial = problem.eval_functions(&x_trial, &mut g_trial);
        let phi_trial = match trial {
            Ok(f) => {
                row_violations(
                    &g_trial,
                    bounds.g_lower,
                    bounds.g_upper,
                    &mut trial_violations,
                );
                let phi = merit(f, &trial_violations, weights);
                if phi <= phi_ref + settings.armijo_constant * alpha * derivative {
                    return Ok(Some(Accepted {
                        x: x_trial,
                        f,
                        g: g_trial,
                        alpha,
                        merit: phi,
                        second_order: false,
                    }));
                }
                log.detail(&format!(
                    "alpha {alpha:.3e}: merit {phi:.8e} rejected (phi0 {phi_0:.8e})"
                ));
                phi
            }
            Err(e) => {
                log.detail(&format!("alpha {alpha:.3e}: evaluation failed: {e}"));
                f64::NAN
            }
        };
        if !tried_soc && alpha == 1.0 && phi_trial.is_finite() && !step.elastic {
            tried_soc = true;
            // Second-order correction: constraint constant g(x + d) - J d.
            let mut jd = vec![0.0; m];
            jac_times(&problem.pattern, &state.jac, &step.d, &mut jd);
            let constant: Vec<f64> = (0..m).map(|i| g_trial[i] - jd[i]).collect();
            let data = QpData {
                x: &state.x,
                constraint_constant: &constant,
                jac_values: &state.jac,
                gradient: &state.grad,
                hessian_upper: hessian.normal,
                slack_weight: 0.0,
                augmentation: hessian.rho,
            };
            let soc = qps.solve(false, &data, bounds, time_left);
            if usable(soc.status) {
                let mut x_soc = vec![0.0; n];
                for j in 0..n {
                    x_soc[j] = clamp(j, state.x[j] + soc.step[j]);
                }
                let mut g_soc = vec![0.0; m];
                if let Ok(f) = problem.eval_functions(&x_soc, &mut g_soc) {
                    row_violations(
                        &g_soc,
                        bounds.g_lower,
                        bounds.g_upper,
                        &mut trial_violations,
                    );
                    let phi = merit(f, &trial_violations, weights);
                    if phi <= phi_ref + settings.armijo_constant * derivative {
                        return Ok(Some(Accepted {
                            x: x_soc,
                            f,
                            g: g_soc,
                            alpha: 1.0,
                            merit: phi,
                            second_order: true,
                        }));
                    }
                    log.detail(&format!(
                        "second-order correction rejected: merit {phi:.8e}"
                    ));
                }
            }
        }
        alpha = if phi_trial.is_finite() {
            next_step_length(alpha, phi_0, derivative, phi_trial)
        } else {
            0.5 * alpha
        };
        if alpha < settings.min_step_length {
            return Ok(None);
        }
    }
}

/// The final correction step at a converged `state`: the full step of the normal QP, with
/// the QP's multipliers. `None` when the QP or an evaluation fails, or when the new point is
/// not converged or not less violated.
#[allow(clippy::too_many_arguments)]
fn final_correction(
    problem: &mut ScaledNlp<'_>,
    qps: &mut Qps,
    bounds: &QpBounds<'_>,
    kkt: (&KktBounds<'_>, &UnscaledView<'_>),
    state: &State,
    hessian: &QpHessian<'_>,
    tolerances: &KktTolerances,
    time_left: f64,
    work: &mut KktWork,
) -> Option<(State, u32)> {
    if hessian.normal.len() != qps.normal.p_nnz() {
        return None;
    }
    let data = QpData {
        x: &state.x,
        constraint_constant: &state.g,
        jac_values: &state.jac,
        gradient: &state.grad,
        hessian_upper: hessian.normal,
        slack_weight: 0.0,
        augmentation: hessian.rho,
    };
    let sol = qps.solve(false, &data, bounds, time_left);
    if !usable(sol.status) {
        return None;
    }
    let n = state.x.len();
    let x: Vec<f64> = (0..n)
        .map(|j| (state.x[j] + sol.step[j]).clamp(bounds.x_lower[j], bounds.x_upper[j]))
        .collect();
    let corrected = State::at(problem, x, sol.lambda, sol.nu).ok()?;
    let (kkt_bounds, kkt_view) = kkt;
    let before = measure(state, kkt_bounds, kkt_view, work);
    let after = measure(&corrected, kkt_bounds, kkt_view, work);
    (tolerances.level_of_both(&after) == KktLevel::Converged
        && after.scaled.primal < before.scaled.primal)
        .then_some((corrected, sol.iterations))
}

fn finish_early(
    status: SqpStatus,
    problem: &ScaledNlp<'_>,
    qps: &Qps,
    n: usize,
    m: usize,
    started: Instant,
) -> SqpResult {
    let mut r = empty_result(status, n, m, started);
    r.function_evaluations = problem.counts.functions;
    r.derivative_evaluations = problem.counts.derivatives;
    r.evaluation_time = problem.counts.seconds;
    r.qp_solves = qps.solves;
    r
}

struct Unscaled<'a> {
    x_lower: &'a [f64],
    x_upper: &'a [f64],
    g_lower: &'a [f64],
    g_upper: &'a [f64],
}

struct Totals {
    iteration: usize,
    elastic_iterations: usize,
    soc_accepted: usize,
    penalty: f64,
}

#[allow(clippy::too_many_arguments)]
fn build_result(
    status: SqpStatus,
    problem: &ScaledNlp<'_>,
    state: &State,
    measures: &BothMeasures,
    qps: &Qps,
    hessian: &HessianApprox,
    unscaled: Unscaled<'_>,
    totals: Totals,
    started: Instant,
    work: &mut [f64],
) -> SqpResult {
    let s = &problem.scaling;
    let n = problem.n_vars;
    let m = problem.n_cons;
    let x: Vec<f64> = (0..n).map(|j| state.x[j] * s.var_scale[j]).collect();
    let g: Vec<f64> = (0..m).map(|i| state.g[i] / s.con_scale[i]).collect();
    let lambda = (0..m)
        .map(|i| state.lambda[i] * s.con_scale[i] / s.obj_scale)
        .collect();
    let nu = (0..n)
        .map(|j| state.nu[j] / (s.obj_scale * s.var_scale[j]))
        .collect();
    let (g_viol, _) = violation(&g, unscaled.g_lower, unscaled.g_upper);
    let (x_viol, _) = violation(&x, unscaled.x_lower, unscaled.x_upper);
    let (_, dual) = unscaled_infeasibilities(problem, state, work);
    SqpResult {
        status,
        x,
        objective: state.f / s.obj_scale,
        constraint_values: g,
        constraint_multipliers: lambda,
        bound_multipliers: nu,
        primal_infeasibility: g_viol.max(x_viol),
        dual_infeasibility: dual,
        scaled_primal_infeasibility: measures.scaled.primal,
        scaled_stationarity: measures.scaled.stationarity,
        scaled_complementarity: measures.scaled.complementarity,
        relative: measures.unscaled,
        iterations: totals.iteration,
        qp_solves: qps.solves,
        qp_iterations: qps.iterations,
        qp_predicted: qps.prediction.hits,
        function_evaluations: problem.counts.functions,
        derivative_evaluations: problem.counts.derivatives,
        hessian_evaluations: problem.counts.hessians,
        hessian_stats: hessian.stats.clone(),
        elastic_iterations: totals.elastic_iterations,
        second_order_corrections: totals.soc_accepted,
        merit_penalty: totals.penalty,
        solve_time: started.elapsed().as_secs_f64(),
        qp_time: qps.seconds,
        evaluation_time: problem.counts.seconds,
    }
}
