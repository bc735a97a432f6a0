//! Whole-mission solve times of the Ariane 5 single-payload study (issue 8): each mission of
//! `models/ariane5/` (single_free, single_a ... single_d) checked, transcribed, solved through
//! its solve sequence and verified, as `ocp solve` does, in a CHILD PROCESS of its own, so that
//! the peak resident memory (VmHWM of /proc/self/status, the getrusage ru_maxrss) belongs to
//! that mission alone. The child reports wall time, CPU time (utime + stime of /proc/self/stat),
//! SQP iterations per step, interval integrations, the last step's QP / evaluation split and
//! the payload as one JSON line; the parent prints a Markdown table. Compare with the CasADi +
//! IPOPT peer `benches/peers/ariane_single.py` in the same session (docs/performance.md,
//! "Ariane 5 single-payload").
//!
//! Run with `cargo bench --bench ariane_single` (`-- single_a single_free` for a subset).
//! `-- --us76-table FILE` instead writes our US 1976 atmosphere (ρ, p, a every 25 m from -5 to
//! 1000 km) for the peer's interpolation tables and exits. Single runs (no repeats: one mission
//! takes 10-60 s); the load average is printed first, on a shared machine it matters most.
//! This file must not hold solver logic: it only drives `solve_mission` and measures it.

use ocp::builtins::Atmosphere;
use ocp::check::check_file;
use ocp::diag::SourceMap;
use ocp::solve::{solve_mission, SolveConfig};
use std::io::Write;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// The missions, in the order of the paper's Table 7 after the preliminary solution.
const MISSIONS: [&str; 5] = [
    "single_free",
    "single_a",
    "single_b",
    "single_c",
    "single_d",
];

/// Clock ticks per second of /proc/self/stat (USER_HZ, 100 on every Linux configuration that
/// exposes it to user space).
const USER_HZ: f64 = 100.0;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(i) = args.iter().position(|a| a == "--us76-table") {
        let Some(file) = args.get(i + 1) else {
            eprintln!("--us76-table needs a file name");
            std::process::exit(2);
        };
        write_us76_table(file);
        return;
    }
    if let Some(i) = args.iter().position(|a| a == "--child") {
        let Some(stem) = args.get(i + 1) else {
            eprintln!("--child needs a mission");
            std::process::exit(2);
        };
        child(stem);
        return;
    }
    let only: Vec<&String> = args.iter().filter(|a| !a.starts_with('-')).collect();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("load average (1, 5, 15 min): {}", load.trim());
    println!();
    println!("| mission | status | iterations per step | integrations | wall [s] | CPU [s] | peak memory [MB] | QP [s] (last step) | evaluation [s] (last step) | verification | payload [kg] |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("cannot find the bench executable: {e}");
            std::process::exit(2);
        }
    };
    for stem in MISSIONS {
        if !only.is_empty() && !only.iter().any(|o| o.as_str() == stem) {
            continue;
        }
        let out = Command::new(&exe).args(["--child", stem]).output();
        let line = match &out {
            Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).trim().to_string(),
            Ok(o) => {
                println!("| {stem} | child failed ({}) | | | | | | | | | |", o.status);
                continue;
            }
            Err(e) => {
                println!("| {stem} | cannot spawn ({e}) | | | | | | | | | |");
                continue;
            }
        };
        let v: serde_json::Value = match serde_json::from_str(&line) {
            Ok(v) => v,
            Err(e) => {
                println!("| {stem} | unreadable child report ({e}) | | | | | | | | | |");
                continue;
            }
        };
        let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
        println!(
            "| {stem} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {} ({:.1e}) | {:.1} |",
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
            f("payload_kg"),
        );
    }
}

/// Solves one mission in this process and prints its measurements as one JSON line.
fn child(stem: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/ariane5/{stem}.ocp"));
    let start = Instant::now();
    let options = ocp::cli::options_from_env();
    let library = match ocp::cli::builtin_library(&options) {
        Ok(l) => l,
        Err(e) => fail(&format!("the stdlib does not load: {e:?}")),
    };
    let mut sources = SourceMap::new();
    let Ok(program) = check_file(&path, &options, &mut sources) else {
        fail("does not check")
    };
    let Ok(config) = SolveConfig::from_program(&program) else {
        fail("invalid settings")
    };
    let outcome = match solve_mission(&program, &library, &config, None, &mut std::io::sink()) {
        Ok(o) => o,
        Err(_) => fail("solve failed"),
    };
    let wall = start.elapsed().as_secs_f64();
    let steps: Vec<String> = outcome
        .steps
        .iter()
        .map(|s| format!("{} {}", s.name, s.iterations))
        .collect();
    let payload = outcome
        .outputs
        .iter()
        .find(|o| o.name == "payload_kg")
        .map_or(f64::NAN, |o| o.value);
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
        "evaluation_s": r.evaluation_time,
        "verified": outcome.verification.passed,
        "max_violation": outcome.verification.max_violation,
        "payload_kg": payload,
    });
    println!("{report}");
}

fn fail(why: &str) -> ! {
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

/// Writes h [m], ρ [kg/m³], p [Pa], a [m/s] every 25 m from -5 km to 1000 km.
fn write_us76_table(file: &str) {
    let atmosphere = Atmosphere::standard();
    let mut out = match std::fs::File::create(file) {
        Ok(f) => std::io::BufWriter::new(f),
        Err(e) => fail(&format!("cannot create {file}: {e}")),
    };
    let mut text = String::from("h_m,rho,p,a\n");
    for i in 0..=(1_005_000 / 25) {
        let h = -5000.0 + 25.0 * f64::from(i);
        match atmosphere.eval(h) {
            Ok(s) => text.push_str(&format!(
                "{h},{:e},{:e},{:e}\n",
                s.density.value, s.pressure.value, s.sound_speed.value
            )),
            Err(e) => fail(&format!("us76 at {h} m: {e}")),
        }
    }
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        fail(&format!("cannot write {file}: {e}"));
    }
}
