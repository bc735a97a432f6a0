//! Table knots in time are step ends: a thrust table in `t` of a phase with fixed times cuts
//! every shooting interval at its knots (sub-interval boundaries, so no step straddles a
//! kink), the derivatives still match finite differences, and the integrated mass is exact
//! (piecewise-linear mass flow: the trapezoid rule per knot interval, computed by hand).

mod transcribe_support;

use ocp::nlp::Nlp;
use transcribe_support::{check_block_structure, derivative_error, shooting_of};

const MISSION: &str = r#"
table thrust(t [s]) -> [N] linear clamp { 0: 1000, 0.7: 3000, 1.3: 2000, 2.1: 2500, 3: 500 }
const c = 1000 [m/s]

model rocket {
  state h [m] nominal 10
  state v [m/s] nominal 10
  state m [kg] nominal 10 in [1, 20]
  control k [1] in [0, 1]
  der h = v
  der v = k * thrust(t) / m - 9.81 [m/s^2]
  der m = -k * thrust(t) / c
}

phase burn: rocket {
  start = 0 [s]
  end = 3 [s]
  initial { h = 0 [m]; v = 0 [m/s]; m = 10 [kg] }
  nodes 4
  control k: constant 4
  guess { k = 1 }
}

maximize burn.end.h
"#;

#[test]
fn time_table_knots_cut_the_intervals_and_keep_exact_derivatives() {
    let dir = std::env::temp_dir().join(format!("ocp-knots-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("knots.ocp");
    std::fs::write(&path, MISSION).expect("write mission");
    let program = transcribe_support::program(path.to_str().expect("utf-8"));
    let mut nlp = shooting_of(&program, true);
    // Every knot strictly inside the phase is a sub-interval boundary.
    let ends: Vec<f64> = nlp
        .plan()
        .groups
        .iter()
        .flat_map(|g| g.subs.iter().map(|s| s.tau_b))
        .collect();
    for knot in [0.7, 1.3, 2.1] {
        let tau = knot / 3.0;
        assert!(
            ends.iter().any(|e| (e - tau).abs() < 1e-12),
            "no step end at t = {knot} s: {ends:?}"
        );
    }
    // With k = 1 the mass drops by the integral of the thrust / c: trapezoids between knots.
    let x0 = nlp.initial_point();
    let (xv, _) = nlp.reintegrate(&x0).expect("the guess integrates");
    let p = &nlp.plan().phases[0];
    let m_last = p.node_var[p.node_var.len() - 1] + 2;
    let (m_end, m_guess) = (xv[m_last], x0[m_last]);
    assert!(
        (m_guess - m_end).abs() < 1e-7,
        "the guess simulation agrees: {m_guess} vs {m_end}"
    );
    let knots = [
        (0.0, 1000.0),
        (0.7, 3000.0),
        (1.3, 2000.0),
        (2.1, 2500.0),
        (3.0, 500.0),
    ];
    let impulse: f64 = knots
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum();
    assert!(
        (m_end - (10.0 - impulse / 1000.0)).abs() < 1e-9,
        "m(3 s) = {m_end}"
    );
    let worst = derivative_error(&mut nlp);
    assert!(worst < 1e-5, "worst derivative error {worst:e}");
    check_block_structure(&nlp);
    let _ = std::fs::remove_dir_all(&dir);
}
