//! Shared driver of the whole-mission benches (`ariane_single`, `ariane_dual`): each mission of
//! `models/ariane5/` checked, transcribed, solved through its solve sequence and verified, as
//! `ocp solve` does, in a CHILD PROCESS of its own (the bench binary re-run with `--child STEM`),
//! so that the peak resident memory (VmHWM of /proc/self/status) belongs to that mission alone.
//! The child reports wall time, CPU time (utime + stime of /proc/self/stat), status, SQP
//! iterations per step, interval integrations, the last step's QP / evaluation split, the
//! verification, the objective and the mission's headline output as one JSON line; the parent
//! prints a Markdown table, preceded by the load average.
//!
//! This module must not hold solver logic: it only drives `Session::solve` and measures it. It
//! lives in a folder (`benches/common/mod.rs`) so that Cargo does not take it for a bench.

use ocp::Session;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// Clock ticks per second of /proc/self/stat (USER_HZ, 100 on every Linux configuration that
/// exposes it to user space).
const USER_HZ: f64 = 100.0;

/// The outputs shown in the table's last column, the first one a mission has.
const HEADLINES: [&str; 3] = ["payload_kg", "payload2_kg", "incl2_deg"];

/// `--child STEM` runs that mission here; otherwise the missions (or the subset named by the
/// arguments that do not start with `-`) each in a child, as a table.
pub fn main_with(missions: &[&str], args: &[String]) {
    if let Some(i) = args.iter().position(|a| a == "--child") {
        let Some(stem) = args.get(i + 1) else {
            fail("--child needs a mission")
        };
        child(stem);
        return;
    }
    let only: Vec<&String> = args.iter().filter(|a| !a.starts_with('-')).collect();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("load average (1, 5, 15 min): {}", load.trim());
    println!();
    println!("| mission | status | iterations per step | integrations | wall [s] | CPU [s] | peak memory [MB] | QP [s] (last step) | evaluation [s] (last step) | verification | objective | headline output |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => fail(&format!("cannot find the bench executable: {e}")),
    };
    for stem in missions {
        if !only.is_empty() && !only.iter().any(|o| o.as_str() == *stem) {
            continue;
        }
        let empty = "| | | | | | | | | |";
        let out = Command::new(&exe).args(["--child", stem]).output();
        let line = match &out {
            Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).trim().to_string(),
            Ok(o) => {
                println!("| {stem} | child failed ({}) {empty}", o.status);
                continue;
            }
            Err(e) => {
                println!("| {stem} | cannot spawn ({e}) {empty}");
                continue;
            }
        };
        let v: serde_json::Value = match serde_json::from_str(&line) {
            Ok(v) => v,
            Err(e) => {
                println!("| {stem} | unreadable child report ({e}) {empty}");
                continue;
            }
        };
        let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
        println!(
            "| {stem} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {} ({:.1e}) | {:.6e} | {} = {:.2} |",
            v["status"].as_str().unwrap_or("?"),
            v["steps"].as_str().unwrap_or("?"),
            f("integrations"),
            f("wall_s"),
            f("cpu_s"),
            f("peak_kb") / 1024.0,
            f("qp_s"),
            f("evaluation_s"),
            if v["verified"].as_bool() == Some(true) { "passed" } else { "FAILED" },
            f("max_violation"),
            f("objective"),
            v["headline"].as_str().unwrap_or("?"),
            f("headline_value"),
        );
    }
}

/// Solves one mission in this process and prints its measurements as one JSON line.
fn child(stem: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/ariane5/{stem}.ocp"));
    let start = Instant::now();
    let mut session = Session::from_env();
    let Ok(mission) = session.check(&path) else {
        fail("does not check")
    };
    let Ok(config) = session.config(&mission) else {
        fail("invalid settings")
    };
    let outcome = match session.solve(&mission, &config, None, &mut std::io::sink()) {
        Ok(o) => o,
        Err(_) => fail("solve failed"),
    };
    let wall = start.elapsed().as_secs_f64();
    let steps: Vec<String> = outcome
        .steps
        .iter()
        .map(|s| format!("{} {}", s.name, s.iterations))
        .collect();
    let headline = HEADLINES
        .iter()
        .find_map(|h| outcome.outputs.iter().find(|o| o.name == *h));
    let r = &outcome.result;
    let report = serde_json::json!({
        "mission": stem,
        "status": r.status.to_string(),
        "steps": steps.join(", "),
        "iterations": outcome.iterations,
        "integrations": outcome.shooting.integrations,
        "wall_s": wall,
        "cpu_s": cpu_seconds(),
        "peak_kb": peak_kb(),
        "qp_s": r.qp_time,
        "qp_solves": r.qp_solves,
        "qp_predicted": r.qp_predicted,
        "evaluation_s": r.evaluation_time,
        "verified": outcome.verification.passed,
        "max_violation": outcome.verification.max_violation,
        "objective": outcome.objective,
        "headline": headline.map_or("-", |h| h.name.as_str()),
        "headline_value": headline.map_or(f64::NAN, |h| h.value),
        // Kept for the single-payload study's scripts (docs/performance.md).
        "payload_kg": outcome.outputs.iter().find(|o| o.name == "payload_kg").map_or(f64::NAN, |o| o.value),
    });
    println!("{report}");
}

/// Prints `why` to stderr and exits with status 1.
pub fn fail(why: &str) -> ! {
    eprintln!("{why}");
    std::process::exit(1);
}

/// utime + stime of this process from /proc/self/stat (fields 14 and 15, after the command
/// name in parentheses, which may contain spaces).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let Some(after) = stat.rfind(')').map(|i| &stat[i + 1..]) else {
        return f64::NAN;
    };
    let fields: Vec<&str> = after.split_whitespace().collect();
    // After the name: field 3 (state) is index 0, so utime (14) is index 11, stime (15) 12.
    let tick = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) / USER_HZ
}

/// Peak resident set size of this process in kB (VmHWM of /proc/self/status).
fn peak_kb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN)
}
