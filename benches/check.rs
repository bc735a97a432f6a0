//! Time of `check` on the largest mission in models/ (target: under 20 ms).
//! Run with `cargo bench --bench check`.

use ocp::{FsWorld, Session};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn main() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut missions: Vec<(u64, PathBuf)> = Vec::new();
    for dir in ["models/classic", "models/ariane5"] {
        let Ok(rd) = std::fs::read_dir(base.join(dir)) else {
            continue;
        };
        for p in rd.filter_map(|e| e.ok()).map(|e| e.path()) {
            if p.extension().is_some_and(|x| x == "ocp") {
                let size = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
                missions.push((size, p));
            }
        }
    }
    missions.sort();
    let Some((size, largest)) = missions.pop() else {
        eprintln!("no missions in models/");
        std::process::exit(1);
    };
    let runs = 50;
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let start = Instant::now();
        let result = Session::new(FsWorld::default()).check(&largest);
        times.push(start.elapsed().as_secs_f64() * 1e3);
        if result.is_err() {
            eprintln!("{} does not check clean", largest.display());
            std::process::exit(1);
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "check {} ({size} bytes + imports): median {:.3} ms, min {:.3} ms, max {:.3} ms over {runs} runs (target < 20 ms)",
        largest.display(),
        times[runs / 2],
        times[0],
        times[runs - 1]
    );
}
