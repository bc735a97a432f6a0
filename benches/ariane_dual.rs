//! Whole-mission solve times of the Ariane 5 dual-payload missions (issue 9): case1, case1a and
//! case2 of `models/ariane5/`, each solved through its solve sequence and verified in a child
//! process of its own by the shared driver `benches/common/mod.rs` (wall time, CPU time, status,
//! SQP iterations per step, interval integrations, peak memory, verification, objective and
//! the headline output as a Markdown table). Compare with the CasADi + IPOPT peer
//! `benches/peers/ariane_dual.py` in the same session (docs/performance.md, "Ariane 5
//! dual-payload").
//!
//! Run with `cargo bench --bench ariane_dual` (`-- case1` for a subset). `-- --coast-table FILE
//! LAT0 LAT1 LON0 LON1` instead writes our coast distance (`coast_distance`, the B-spline of
//! stdlib/data/coast_field.bin) at that field's grid points inside the window [deg], for the
//! peer's interpolation table, and exits. Single runs (case 1 takes 30-80 s); the load average
//! is printed first. This file must not hold solver logic.

mod common;

use common::fail;
use std::io::Write;

/// The missions, in the paper's order.
const MISSIONS: [&str; 3] = ["case1", "case1a", "case2"];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(i) = args.iter().position(|a| a == "--coast-table") {
        let window: Vec<f64> = args
            .iter()
            .skip(i + 2)
            .take(4)
            .filter_map(|a| a.parse().ok())
            .collect();
        match (args.get(i + 1), window.as_slice()) {
            (Some(file), &[lat0, lat1, lon0, lon1]) => {
                write_coast_table(file, [lat0, lat1], [lon0, lon1]);
            }
            _ => fail("--coast-table needs FILE LAT0 LAT1 LON0 LON1 (degrees)"),
        }
        return;
    }
    common::main_with(&MISSIONS, &args);
}

/// Writes lat [deg], lon [deg], distance [m] at the coast field's grid points in the window
/// (row-major, latitude outer): the values of our interpolant there, i.e. the field's samples.
fn write_coast_table(file: &str, lat: [f64; 2], lon: [f64; 2]) {
    let bytes = match ocp::World::stdlib(&ocp::FsWorld::from_env(), "data/coast_field.bin") {
        Some(Ok(b)) => b,
        _ => fail("cannot read stdlib/data/coast_field.bin"),
    };
    let field = match ocp::builtins::CoastField::from_bytes(&bytes) {
        Ok(f) => f,
        Err(e) => fail(&format!("coast field: {e}")),
    };
    let h = *field.header();
    let dlat = 180.0 / (h.n_lat - 1) as f64;
    let dlon = 360.0 / h.n_lon as f64;
    let grid = |lo: f64, hi: f64, d: f64| -> Vec<f64> {
        let first = (lo / d).ceil() as i64;
        let last = (hi / d).floor() as i64;
        (first..=last).map(|k| k as f64 * d).collect()
    };
    let mut text = String::from("lat_deg,lon_deg,distance_m\n");
    for &la in &grid(lat[0], lat[1], dlat) {
        for &lo in &grid(lon[0], lon[1], dlon) {
            let s = field.eval(la.to_radians(), lo.to_radians());
            text.push_str(&format!("{la},{lo},{}\n", s.distance_m));
        }
    }
    let written = std::fs::File::create(file).and_then(|mut f| f.write_all(text.as_bytes()));
    if let Err(e) = written {
        fail(&format!("cannot write {file}: {e}"));
    }
}
