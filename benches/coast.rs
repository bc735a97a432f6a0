//! Bench: one `coast_distance` evaluation with gradient and Hessian, through the builtin
//! interface, at scattered points (cache-cold rows) and along a ground track (cache-warm).
//! Target: under 200 ns per evaluation. Run: `cargo bench --bench coast`.
//!
//! Reports wall-clock time and, on Linux, the time this thread actually ran on a CPU (from
//! `/proc/thread-self/schedstat`), which stays meaningful when the machine is shared; the
//! verdict uses the on-CPU time when it is available.

use std::hint::black_box;
use std::time::Instant;

use ocp::builtins::{Builtin, CoastDistance, CoastField};

/// Nanoseconds this thread has run on a CPU, if the kernel reports it.
fn on_cpu_ns() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse::<f64>().ok()
}

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib/data/coast_field.bin");
    let bytes = match std::fs::read(&path) {
        Ok(bytes) => bytes,
        Err(error) => {
            eprintln!("cannot read {}: {error}", path.display());
            std::process::exit(1);
        }
    };
    let load_start = Instant::now();
    let field = match CoastField::from_bytes(&bytes) {
        Ok(field) => field,
        Err(error) => {
            eprintln!("{error}");
            std::process::exit(1);
        }
    };
    println!(
        "load + prefilter: {:.1} ms (wall)",
        load_start.elapsed().as_secs_f64() * 1e3
    );
    let builtin = CoastDistance::new(field);
    let n = 1 << 20;
    let mut state: u64 = 0x2545_F491_4F6C_DD1D;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let scattered: Vec<[f64; 2]> = (0..n)
        .map(|_| {
            [
                (2.0 * uniform() - 1.0).asin(),
                std::f64::consts::PI * (2.0 * uniform() - 1.0),
            ]
        })
        .collect();
    let track: Vec<[f64; 2]> = (0..n)
        .map(|k| [0.09 + 1e-6 * k as f64, -0.92 + 3e-6 * k as f64])
        .collect();
    let mut worst: f64 = 0.0;
    for (label, points) in [("scattered", &scattered), ("ground track", &track)] {
        let mut grad = [0.0; 2];
        let mut hess = [0.0; 3];
        let mut sum = 0.0;
        let cpu_start = on_cpu_ns();
        let start = Instant::now();
        for args in points.iter() {
            sum += builtin
                .eval(black_box(args), &mut grad, &mut hess)
                .unwrap_or(0.0)
                + grad[0]
                + hess[2];
        }
        let wall_ns = start.elapsed().as_secs_f64() * 1e9 / points.len() as f64;
        let cpu_ns = match (cpu_start, on_cpu_ns()) {
            (Some(before), Some(after)) => Some((after - before) / points.len() as f64),
            _ => None,
        };
        black_box(sum);
        worst = worst.max(cpu_ns.unwrap_or(wall_ns));
        match cpu_ns {
            Some(cpu) => println!(
                "coast_distance with derivatives, {label}: {cpu:.1} ns on CPU, {wall_ns:.1} ns wall"
            ),
            None => println!("coast_distance with derivatives, {label}: {wall_ns:.1} ns wall"),
        }
    }
    println!(
        "{} (target < 200 ns)",
        if worst < 200.0 { "PASS" } else { "FAIL" }
    );
}
