//! Whole-mission solve times of the classic benchmarks: check, transcribe (with the guess
//! simulation), solve every step and verify, as `ocp solve` does; medians of `REPEATS` runs
//! (default 3) of wall time (`std::time::Instant`) and of the thread's CPU time (nanoseconds
//! from `/proc/thread-self/schedstat`; the solve is single-threaded). Prints a Markdown table
//! with status, SQP iterations, interval integrations, the SQP's split into QP and NLP
//! evaluation time, the verification and the objective beside the published value; with
//! `OCP_BENCH_JSON=FILE` it also appends one JSON object per mission to FILE (read by
//! `benches/peers/compare.py`).
//! Run with `cargo bench --bench solve_classic` (`-- goddard delta3` for a subset); the
//! comparison with CasADi + IPOPT in the same session is `bash benches/peers/compare.sh`
//! (docs/performance.md). The load average is printed first: on a shared machine it matters
//! more than repetition.

use ocp::Session;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

/// (file stem, published objective as written, source of the value).
const MISSIONS: [(&str, f64, &str); 8] = [
    ("brachistochrone", 0.824759143, "analytic"),
    ("goddard", 1.01283, "COPS"),
    ("orbit_raising", 1.5252777, "Bryson-Ho / PSOPT"),
    ("moon_lander", 0.3953, "dymos"),
    ("bryson_denham", 4.0, "analytic"),
    ("hypersensitive", 1.6730939784, "Rao"),
    ("delta3", 7529.712, "GPOPS-II"),
    ("ascent2d", 2592.7, "peer N=100"),
];

/// CPU time of the calling thread in seconds (NaN where /proc/thread-self/schedstat is
/// missing; its first field is the time on a CPU in nanoseconds).
fn thread_cpu_time() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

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
    let mut json = std::env::var_os("OCP_BENCH_JSON").map(|p| {
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&p)
            .expect("OCP_BENCH_JSON names a writable file")
    });
    // Settings applied over each mission's own, as `--set` does: `key=value` items separated
    // by spaces (e.g. `OCP_BENCH_SET="sqp.hessian=exact"`).
    let overrides = std::env::var("OCP_BENCH_SET").unwrap_or_default();
    if !overrides.is_empty() {
        println!("settings: {overrides}");
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("load average (1, 5, 15 min): {}", load.trim());
    println!();
    println!("| mission | status | iterations | integrations | wall [s] | CPU [s] | QP [s] | QPs (predicted) | QP iterations | evaluation [s] | verification | objective | published | rel. error |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (stem, published, source) in MISSIONS {
        if !only.is_empty() && !only.iter().any(|o| o == stem) {
            continue;
        }
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/classic/{stem}.ocp"));
        let mut walls = Vec::new();
        let mut cpus = Vec::new();
        let mut sqps = Vec::new();
        let mut last = None;
        for _ in 0..repeats {
            let start = Instant::now();
            let cpu_start = thread_cpu_time();
            let mut session = Session::from_env();
            let mission = match session.check(&path) {
                Ok(m) => m,
                Err(_) => {
                    println!("| {stem} | does not check | | | | | | | | | | | | |");
                    break;
                }
            };
            let mut config = session.config(&mission).expect("valid settings");
            for item in overrides.split_whitespace() {
                config
                    .set_from_text(&mission.program, item)
                    .expect("OCP_BENCH_SET holds valid key=value settings");
            }
            let outcome = session.solve(&mission, &config, None, &mut std::io::sink());
            cpus.push(thread_cpu_time() - cpu_start);
            walls.push(start.elapsed().as_secs_f64());
            if let Ok(o) = &outcome {
                sqps.push(o.result.solve_time);
            }
            last = outcome.ok();
        }
        let Some(outcome) = last else {
            continue;
        };
        let (wall, cpu) = (median(walls.clone()), median(cpus.clone()));
        let r = &outcome.result;
        let rel_error = ((outcome.objective - published) / published).abs();
        println!(
            "| {stem} | {} | {} | {} | {wall:.3} | {cpu:.3} | {:.3} | {} ({}) | {} | {:.3} | {} ({:.1e}) | {:.9} | {published} ({source}) | {rel_error:.1e} |",
            r.status,
            outcome.iterations,
            outcome.shooting.integrations,
            r.qp_time,
            r.qp_solves,
            r.qp_predicted,
            r.qp_iterations,
            r.evaluation_time,
            if outcome.verification.passed { "passed" } else { "FAILED" },
            outcome.verification.max_violation,
            outcome.objective,
        );
        if let Some(file) = json.as_mut() {
            let record = serde_json::json!({
                "mission": stem,
                "status": r.status.to_string(),
                "verified": outcome.verification.passed,
                "iterations": outcome.iterations,
                "wall": wall,
                "cpu": cpu,
                "wall_all": walls,
                "cpu_all": cpus,
                "sqp_wall": median(sqps.clone()),
                "sqp_wall_all": sqps,
                "qp_time": r.qp_time,
                "qp_iterations": r.qp_iterations,
                "qp_solves": r.qp_solves,
                "qp_predicted": r.qp_predicted,
                "evaluation_time": r.evaluation_time,
                "objective": outcome.objective,
                "published": published,
                "rel_error": rel_error,
            });
            writeln!(file, "{record}").expect("OCP_BENCH_JSON is writable");
        }
    }
}
