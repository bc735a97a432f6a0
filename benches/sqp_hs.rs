//! Iterations and wall time of the SQP solver on the Hock-Schittkowski problems of the
//! tests. Run with `cargo bench --bench sqp_hs`; prints a Markdown table (the one in
//! docs/solver.md). Times are medians of 5 solves (std::time::Instant around `solve`);
//! the other columns come from the median run.

#[path = "../tests/sqp_support/mod.rs"]
mod sqp_support;

use ocp::sqp::{solve, HessianKind, SqpSettings};
use std::time::Instant;

fn main() {
    let hessian =
        match std::env::args().find_map(|a| a.strip_prefix("--hessian=").map(str::to_string)) {
            Some(h) if h == "exact" => HessianKind::Exact,
            Some(h) if h == "block_bfgs" => HessianKind::BlockBfgs,
            Some(h) if h == "dense_bfgs" => HessianKind::DenseBfgs,
            _ => HessianKind::BlockSr1,
        };
    let settings = SqpSettings {
        hessian,
        print_level: 0,
        ..SqpSettings::default()
    };
    println!("Hessian: {}", hessian.key_value());
    println!();
    println!("| problem | n | m | status | iterations | QPs | QP iterations | f evals | time [ms] | eval [ms] | f | f* (published) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut total_ms = 0.0;
    let mut converged = 0;
    let problems = sqp_support::hs::all();
    let count = problems.len();
    for problem in problems {
        let mut runs = Vec::new();
        let mut problem = problem;
        for _ in 0..5 {
            let mut sink = std::io::sink();
            let start = Instant::now();
            let result = solve(&mut problem, &settings, &mut sink);
            runs.push((start.elapsed().as_secs_f64() * 1e3, result));
        }
        // The median run by wall time; its counts and evaluation time are reported.
        runs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (median, r) = runs.swap_remove(runs.len() / 2);
        total_ms += median;
        let ok = r.status == ocp::sqp::SqpStatus::Converged
            && (if problem.f_star == 0.0 {
                r.objective.abs() <= 1e-8
            } else {
                ((r.objective - problem.f_star) / problem.f_star).abs() <= 1e-6
            })
            && problem.violation(&r.x) <= 1e-8;
        if ok {
            converged += 1;
        }
        println!(
            "| {} | {} | {} | {}{} | {} | {} | {} | {} | {:.2} | {:.2} | {:.9e} | {:.9e} |",
            problem.name,
            problem.x0.len(),
            problem.g_lower.len(),
            r.status,
            if ok { "" } else { " (FAILS CHECK)" },
            r.iterations,
            r.qp_solves,
            r.qp_iterations,
            r.function_evaluations,
            median,
            r.evaluation_time * 1e3,
            r.objective,
            problem.f_star
        );
    }
    println!();
    println!("{converged} of {count} problems meet the test criteria; total of median times {total_ms:.1} ms");
}
