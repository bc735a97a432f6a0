//! Bench: the Delta III right-hand side, and the right-hand side with its full Jacobian
//! (7 x 10), on the tape and in hand-written Rust of the same equations, in the same run.
//! The tape is built with the graph API (`tests/tape_common`); the same dynamics lowered from
//! `models/classic/delta3.ocp` (what the integrator runs: 13 inputs, thrust and mass flow being
//! arguments, so a 7 x 13 Jacobian) are timed too.
//! Prints nanoseconds per call and the tape / hand-written ratios.
//!
//! Run: `cargo bench --bench tape_delta3` (add `-- --quick` for a short run).

#[path = "../tests/tape_common/mod.rs"]
mod tape_common;

use ocp::lower::lower_model_rhs;
use ocp::tape::{Function, JacobianStrategy, TapeWorkspace};
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;
use tape_common::{delta3_point, delta3_rhs, delta3_rhs_jacobian, delta3_tape, MDOT, THRUST};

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

/// The Delta III dynamics lowered from the model file, and its input vector at
/// `delta3_point()` (states, controls, then thrust and mass flow as arguments).
fn lowered_delta3() -> (Function, Vec<f64>, usize) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/classic/delta3.ocp");
    let program = match ocp::Session::new(ocp::FsWorld::default()).check(&root) {
        Ok(mission) => mission.program,
        Err(diagnostics) => panic!("delta3.ocp does not check: {diagnostics:?}"),
    };
    let id = program
        .models
        .iter()
        .position(|m| m.name == "delta3")
        .expect("the file defines the delta3 model");
    let library = ocp::builtins::BuiltinLibrary::new(None).expect("no data to load");
    let (tape, layout) = lower_model_rhs(&program, id, &library).expect("delta3 lowers");
    let x = delta3_point();
    let mut inputs = vec![0.0; tape.n_inputs()];
    for (i, &v) in x.iter().enumerate() {
        let at = if i < 7 {
            layout.state(i)
        } else {
            layout.control(i - 7)
        };
        inputs[at] = v;
    }
    inputs[layout.arg(0)] = THRUST;
    inputs[layout.arg(1)] = MDOT;
    (tape, inputs, layout.state(3))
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
    let (lowered, mut inputs, vx) = lowered_delta3();
    let mut lowered_ws = TapeWorkspace::new(&lowered);
    let (m, n) = (lowered.n_outputs(), lowered.n_inputs());
    let (mut f, mut jac) = (vec![0.0; m], vec![0.0; m * n]);
    let vx0 = inputs[vx];
    let lowered_rhs = time_per_call(rounds, |i| {
        inputs[vx] = vx0 + (i & 1023) as f64 * 1e-3;
        lowered
            .eval(&mut lowered_ws, black_box(&inputs), &mut f)
            .expect("finite");
        sink += black_box(&f)[4];
    });
    let lowered_jac = time_per_call(rounds, |i| {
        inputs[vx] = vx0 + (i & 1023) as f64 * 1e-3;
        lowered
            .jacobian(&mut lowered_ws, black_box(&inputs), &mut f, &mut jac)
            .expect("finite");
        sink += black_box(&jac)[33];
    });

    println!(
        "Delta III phase-1 dynamics: {} instructions, {} inputs, {} outputs",
        tape.n_instructions(),
        tape.n_inputs(),
        tape.n_outputs()
    );
    let (n_coef, n_terms) = tape.jacobian_plan_size();
    let (n_steps, n_dispatches) = tape.jacobian_program_size();
    println!(
        "sparse Jacobian plan: {n_coef} coefficient operations, {n_terms} tangent multiply-adds; \
         program: {n_steps} steps in {n_dispatches} dispatches"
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
    println!(
        "{:<34} {:>10.1} {:>8.2}",
        "lowered delta3.ocp RHS",
        lowered_rhs,
        lowered_rhs / hand_rhs
    );
    println!(
        "{:<34} {:>10.1} {:>8.2}",
        format!("lowered delta3.ocp RHS + Jacobian ({m} x {n})"),
        lowered_jac,
        lowered_jac / hand_jac
    );
    black_box(sink);
}
