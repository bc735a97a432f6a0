//! Bench: the Delta III right-hand side, and the right-hand side with its full Jacobian
//! (7 x 10), on the tape and in hand-written Rust of the same equations, in the same run.
//! Prints nanoseconds per call and the tape / hand-written ratios.
//!
//! Run: `cargo bench --bench tape_delta3` (add `-- --quick` for a short run).

#[path = "../tests/tape_common/mod.rs"]
mod tape_common;

use ocp::tape::{JacobianStrategy, TapeWorkspace};
use std::hint::black_box;
use std::time::Instant;
use tape_common::{delta3_point, delta3_rhs, delta3_rhs_jacobian, delta3_tape};

/// Best of `rounds` timings, in nanoseconds per call. Each round is short (about 0.2 ms) so
/// that on a shared, loaded machine some rounds run without being preempted; the minimum over
/// many rounds is then the cost of the code, not of the neighbours.
fn time_per_call(rounds: usize, mut f: impl FnMut(usize)) -> f64 {
    let calibrate = Instant::now();
    let mut iterations = 0;
    while calibrate.elapsed().as_micros() < 200 {
        f(iterations);
        iterations += 1;
    }
    let mut best = f64::INFINITY;
    for _ in 0..rounds {
        let start = Instant::now();
        for i in 0..iterations {
            f(i);
        }
        best = best.min(start.elapsed().as_nanos() as f64 / iterations as f64);
    }
    best
}

fn main() {
    // `cargo bench` passes `--bench`; without it (e.g. `cargo test --all-targets` running this
    // binary as a smoke test) or with `--quick`, do a short run.
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick") || !args.iter().any(|a| a == "--bench");
    let rounds = if quick { 200 } else { 2000 };
    let tape = delta3_tape();
    let mut ws = TapeWorkspace::new(&tape);
    let base = delta3_point();
    // Inputs vary a little per call so that nothing is hoisted out of the loop.
    let point = |i: usize| {
        let mut x = base;
        x[3] += (i & 1023) as f64 * 1e-3;
        black_box(x)
    };
    let mut sink = 0.0;

    let hand_rhs = time_per_call(rounds, |i| {
        let mut f = [0.0; 7];
        delta3_rhs(&point(i), &mut f);
        sink += black_box(f)[4];
    });
    let tape_rhs = time_per_call(rounds, |i| {
        let mut f = [0.0; 7];
        tape.eval(&mut ws, &point(i), &mut f).expect("finite");
        sink += black_box(f)[4];
    });
    let hand_jac = time_per_call(rounds, |i| {
        let mut f = [0.0; 7];
        let mut jac = [0.0; 70];
        delta3_rhs_jacobian(&point(i), &mut f, &mut jac);
        sink += black_box(jac)[33];
    });
    let mut tape_jac = Vec::new();
    for strategy in [
        JacobianStrategy::SparseForward,
        JacobianStrategy::DenseForward,
        JacobianStrategy::Reverse,
    ] {
        let t = time_per_call(rounds, |i| {
            let mut f = [0.0; 7];
            let mut jac = [0.0; 70];
            tape.jacobian_with(strategy, &mut ws, &point(i), &mut f, &mut jac)
                .expect("finite");
            sink += black_box(jac)[33];
        });
        tape_jac.push((strategy, t));
    }
    let chosen = tape.jacobian_strategy();
    let tape_chosen = time_per_call(rounds, |i| {
        let mut f = [0.0; 7];
        let mut jac = [0.0; 70];
        tape.jacobian(&mut ws, &point(i), &mut f, &mut jac)
            .expect("finite");
        sink += black_box(jac)[33];
    });

    println!(
        "Delta III phase-1 dynamics: {} instructions, {} inputs, {} outputs",
        tape.n_instructions(),
        tape.n_inputs(),
        tape.n_outputs()
    );
    let (n_coef, n_terms) = tape.jacobian_plan_size();
    println!(
        "sparse Jacobian plan: {n_coef} coefficient operations, {n_terms} tangent multiply-adds"
    );
    println!("{:<34} {:>10} {:>8}", "", "ns/call", "ratio");
    println!("{:<34} {:>10.1}", "hand-written RHS", hand_rhs);
    println!(
        "{:<34} {:>10.1} {:>8.2}",
        "tape RHS",
        tape_rhs,
        tape_rhs / hand_rhs
    );
    println!("{:<34} {:>10.1}", "hand-written RHS + Jacobian", hand_jac);
    for (strategy, t) in &tape_jac {
        println!(
            "{:<34} {:>10.1} {:>8.2}",
            format!("tape RHS + Jacobian ({strategy:?})"),
            t,
            t / hand_jac
        );
    }
    println!(
        "{:<34} {:>10.1} {:>8.2}",
        format!("tape RHS + Jacobian (chosen: {chosen:?})"),
        tape_chosen,
        tape_chosen / hand_jac
    );
    black_box(sink);
}
