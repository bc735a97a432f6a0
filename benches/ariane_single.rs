//! Whole-mission solve times of the Ariane 5 single-payload study (issue 8): each mission of
//! `models/ariane5/` (single_free, single_a ... single_d) solved and verified in a child process
//! of its own by the shared driver `benches/common/mod.rs` (wall time, CPU time, status, SQP
//! iterations per step, interval integrations, the last step's QP / evaluation split, peak
//! memory, objective and payload, as a Markdown table). Compare with the CasADi + IPOPT peer
//! `benches/peers/ariane_single.py` in the same session (docs/performance.md, "Ariane 5
//! single-payload"); the dual-payload missions are `benches/ariane_dual.rs`.
//!
//! Run with `cargo bench --bench ariane_single` (`-- single_a single_free` for a subset).
//! `-- --us76-table FILE` instead writes our US 1976 atmosphere (ρ, p, a every 25 m from -5 to
//! 1000 km) for the peers' interpolation tables and exits. Single runs (no repeats: one mission
//! takes 10-60 s); the load average is printed first, on a shared machine it matters most.
//! This file must not hold solver logic.

mod common;

use common::fail;
use ocp::builtins::Atmosphere;
use std::io::Write;

/// The missions, in the order of the paper's Table 7 after the preliminary solution.
const MISSIONS: [&str; 5] = [
    "single_free",
    "single_a",
    "single_b",
    "single_c",
    "single_d",
];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(i) = args.iter().position(|a| a == "--us76-table") {
        let Some(file) = args.get(i + 1) else {
            fail("--us76-table needs a file name")
        };
        write_us76_table(file);
        return;
    }
    common::main_with(&MISSIONS, &args);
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
