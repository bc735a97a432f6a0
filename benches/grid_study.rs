//! Grid study of Delta III and Goddard (issue 6, docs/results.md): the mission file with its
//! shooting grid replaced (`nodes` lines, and Goddard's control grid with it) is checked,
//! solved and verified as `ocp solve` does, for each total interval count N; prints a Markdown
//! table of N, status, iterations, objective, its error against the published value, wall
//! and CPU time. Delta III splits N as the peer does (N/5, N/5, N/5, 2N/5 over its four
//! phases), so N must be a multiple of 5; Goddard uses N intervals with N constant thrust
//! pieces.
//! Each grid is solved twice: with the mesh refinement off (the grid as given) and on (the
//! default; the table gives the final node count): issue 21's objective error against solve
//! time, refinement on and off.
//! Run with `cargo bench --bench grid_study` (default N = 20 50 100 200; `-- 20 50` for
//! others, `-- goddard` or `-- delta3` for one mission).

use ocp::Session;
use std::path::Path;
use std::time::Instant;

/// Node counts per phase (in `nodes`-line order) for a total of N intervals.
type Split = fn(usize) -> Vec<usize>;

/// CPU time of the calling thread in seconds (first field of /proc/thread-self/schedstat,
/// nanoseconds; NaN where it is missing).
fn thread_cpu_time() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

/// The mission text with its `nodes` lines (in file order) set to `counts`, and each
/// `control NAME: constant K` line set to the node count of its phase (the last `nodes` line
/// before it). None when the file has a different number of `nodes` lines.
fn regrid(text: &str, counts: &[usize]) -> Option<String> {
    let mut out = String::with_capacity(text.len());
    let mut k = 0;
    for line in text.lines() {
        let t = line.trim_start();
        let indent = &line[..line.len() - t.len()];
        if t.starts_with("nodes ") {
            out.push_str(&format!("{indent}nodes {}\n", counts.get(k)?));
            k += 1;
        } else if t.starts_with("control ") && t.contains(": constant ") {
            let head = &t[..t.find(": constant ")?];
            let count = counts.get(k.checked_sub(1)?)?;
            out.push_str(&format!("{indent}{head}: constant {count}\n"));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    (k == counts.len()).then_some(out)
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let mut grids: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    if grids.is_empty() {
        grids = vec![20, 50, 100, 200];
    }
    let names: Vec<&String> = args
        .iter()
        .filter(|a| a.parse::<usize>().is_err())
        .collect();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("load average (1, 5, 15 min): {}", load.trim());
    println!();
    println!("| mission | N | refinement | final nodes | status | iterations | objective | published | rel. error | verification | wall [s] | CPU [s] |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let missions: [(&str, f64, Split); 2] = [
        ("delta3", 7529.712, |n| vec![n / 5, n / 5, n / 5, 2 * n / 5]),
        ("goddard", 1.01283, |n| vec![n]),
    ];
    for (stem, published, split) in missions {
        if !names.is_empty() && !names.iter().any(|n| *n == stem) {
            continue;
        }
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/classic/{stem}.ocp"));
        let original = std::fs::read_to_string(&path).expect("the mission file is readable");
        for &n in &grids {
            let Some(text) = regrid(&original, &split(n)) else {
                println!("| {stem} | {n} | | | cannot regrid | | | | | | | |");
                continue;
            };
            for refine in [false, true] {
                study_row(stem, n, published, &path, &text, refine);
            }
        }
    }
}

/// One solve of the regridded mission `text`, refinement `refine`, as a table row.
fn study_row(stem: &str, n: usize, published: f64, path: &Path, text: &str, refine: bool) {
    let start = Instant::now();
    let cpu_start = thread_cpu_time();
    let mut session = Session::from_env();
    let Ok(mission) = session.check_source(path, text) else {
        println!("| {stem} | {n} | {refine} | | does not check | | | | | | | |");
        return;
    };
    let mut config = session.config(&mission).expect("valid settings");
    config.mesh.refine = refine;
    let outcome = session.solve(&mission, &config, None, &mut std::io::sink());
    let (cpu, wall) = (thread_cpu_time() - cpu_start, start.elapsed().as_secs_f64());
    match outcome {
        Ok(o) => {
            let nodes: usize = o
                .shooting
                .plan()
                .phases
                .iter()
                .map(|p| p.node_tau.len())
                .sum();
            println!(
                "| {stem} | {n} | {} | {nodes} | {} | {} | {:.9} | {published} | {:+.1e} | {} ({:.1e}) | {wall:.2} | {cpu:.2} |",
                if refine { "on" } else { "off" },
                o.result.status,
                o.iterations,
                o.objective,
                (o.objective - published) / published,
                if o.verification.passed { "passed" } else { "FAILED" },
                o.verification.max_violation,
            )
        }
        Err(_) => {
            println!("| {stem} | {n} | {refine} | | solve error | | | | | | {wall:.2} | {cpu:.2} |")
        }
    }
}
