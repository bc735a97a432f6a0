//! Whole-mission solve times of the classic benchmarks: check, transcribe (with the guess
//! simulation), solve every step and verify, as `ocp solve` does, timed with
//! `std::time::Instant`; medians of `REPEATS` runs (default 3). Prints a Markdown table with
//! status, SQP iterations, interval integrations, the SQP's split into QP and NLP evaluation
//! time, the verification and the objective beside the published value.
//! Run with `cargo bench --bench solve_classic` (`-- goddard delta3` for a subset); compare with
//! the CasADi + IPOPT peers (`bash benches/peers/run_all.sh`) in the same session on the same
//! machine, as docs/performance.md does. The load average is printed first: on a shared machine
//! it matters more than repetition.

use ocp::check::check_file;
use ocp::diag::SourceMap;
use ocp::solve::{solve_mission, SolveConfig};
use std::path::Path;
use std::time::Instant;

/// (file stem, published objective as written, source of the value).
const MISSIONS: [(&str, f64, &str); 8] = [
    ("brachistochrone", 0.824759143, "analytic"),
    ("goddard", 1.01283, "COPS"),
    ("orbit_raising", 1.5252777, "Bryson-Ho / PSOPT"),
    ("moon_lander", 0.3953, "benchmarks.md"),
    ("bryson_denham", 4.0, "analytic"),
    ("hypersensitive", 1.6730939784, "Rao"),
    ("delta3", 7529.712, "GPOPS-II"),
    ("ascent2d", 2592.7, "peer N=100"),
];

fn main() {
    let repeats: usize = std::env::var("REPEATS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(3)
        .max(1);
    let only: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("load average (1, 5, 15 min): {}", load.trim());
    println!();
    let library =
        ocp::cli::builtin_library(&ocp::cli::options_from_env()).expect("the stdlib loads");
    println!("| mission | status | iterations | integrations | wall time [s] (median of {repeats}) | QP [s] | QPs | evaluation [s] | verification | objective | published | rel. error |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (stem, published, source) in MISSIONS {
        if !only.is_empty() && !only.iter().any(|o| o == stem) {
            continue;
        }
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/classic/{stem}.ocp"));
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..repeats {
            let start = Instant::now();
            let mut sources = SourceMap::new();
            let program = match check_file(&path, &ocp::cli::options_from_env(), &mut sources) {
                Ok(p) => p,
                Err(_) => {
                    println!("| {stem} | does not check | | | | | | | | | | |");
                    break;
                }
            };
            let config = SolveConfig::from_program(&program).expect("valid settings");
            let outcome = solve_mission(&program, &library, &config, None, &mut std::io::sink());
            times.push(start.elapsed().as_secs_f64());
            last = outcome.ok();
        }
        let Some(outcome) = last else {
            continue;
        };
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let r = &outcome.result;
        println!(
            "| {stem} | {} | {} | {} | {median:.3} | {:.2} | {} | {:.2} | {} ({:.1e}) | {:.9} | {published} ({source}) | {:.1e} |",
            r.status,
            outcome.iterations,
            outcome.shooting.integrations,
            r.qp_time,
            r.qp_solves,
            r.evaluation_time,
            if outcome.verification.passed { "passed" } else { "FAILED" },
            outcome.verification.max_violation,
            outcome.objective,
            ((outcome.objective - published) / published).abs()
        );
    }
}
