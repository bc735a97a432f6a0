//! The default table method (issue 20): a table that names no method is checked as pchip, and
//! the stdlib's c_D0 table, read through a lowered model's tape, is C1 across its knots while
//! the same data interpolated linearly has a jump in slope there. The expected slopes are
//! computed here from the CSV file itself (the secants, and the Fritsch–Carlson harmonic mean
//! of Fritsch & Carlson 1980 for the interior knots), not taken from the program's output.

use ocp::ir;
use ocp::lower::lower_model_rhs;
use ocp::tape::TapeWorkspace;
use std::path::{Path, PathBuf};

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `text` checked as if it were the file `path` (relative to the crate), so that a table's
/// `csv(...)` is read beside that path.
fn program_at(path: &Path, text: &str) -> ir::Program {
    let mut session = ocp::Session::new(ocp::FsWorld::default());
    match session.check_source(path, text).map(|m| m.program) {
        Ok(p) => p,
        Err(d) => panic!("{}", session.render(&d)),
    }
}

fn table<'a>(p: &'a ir::Program, name: &str) -> &'a ir::Table {
    p.tables.iter().find(|t| t.name == name).expect(name)
}

#[test]
fn a_table_without_a_method_is_checked_as_pchip() {
    let p = program_at(
        Path::new("table_default.ocp"),
        "table a(x) -> [1] { 0: 0, 1: 1, 3: 0 }\n\
         table b(x) -> [1] clamp { 0: 0, 1: 1, 3: 0 }\n\
         table c(x) -> [1] extrapolate { 0: 0, 1: 1 }\n\
         table d(x, y) -> [1] {\n  y: [0, 1, 2]\n  0: [0, 1, 0]\n  1: [1, 2, 1]\n}\n\
         table e(x) -> [1] linear { 0: 0, 1: 1, 3: 0 }\n\
         table f(x) -> [1] spline clamp { 0: 0, 1: 1, 3: 0 }\n",
    );
    let method = |n: &str| (table(&p, n).method, table(&p, n).outside);
    use ir::Interpolation::{Linear, Pchip, Spline};
    use ir::Outside::{Clamp, Extrapolate};
    assert_eq!(method("a"), (Pchip, Clamp));
    assert_eq!(method("b"), (Pchip, Clamp));
    assert_eq!(method("c"), (Pchip, Extrapolate));
    assert_eq!(method("d"), (Pchip, Clamp));
    assert_eq!(
        method("e"),
        (Linear, Clamp),
        "a written `linear` stays linear"
    );
    assert_eq!(method("f"), (Spline, Clamp));
}

/// The c_D0 data as written in the stdlib's CSV file (header row skipped).
fn castellini_csv() -> (Vec<f64>, Vec<f64>) {
    let path = manifest().join("stdlib/data/cd0_vs_mach_castellini.csv");
    let text = std::fs::read_to_string(&path).expect("the c_D0 table ships in stdlib/data");
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let mut cols = line.split(',').map(|c| c.trim().parse::<f64>());
        match (cols.next(), cols.next()) {
            (Some(Ok(a)), Some(Ok(b))) => {
                x.push(a);
                y.push(b);
            }
            _ => panic!("not two numbers: {line}"),
        }
    }
    (x, y)
}

/// d(rate)/d(mach) of the probe model `der mach = table(mach) / 1 s` at `mach`.
fn slope(tape: &ocp::tape::Function, state: usize, mach: f64) -> f64 {
    let mut ws = TapeWorkspace::new(tape);
    let n = tape.n_inputs();
    let mut inputs = vec![0.0; n];
    inputs[state] = mach;
    let (mut f, mut jac) = (vec![0.0; tape.n_outputs()], vec![0.0; tape.n_outputs() * n]);
    tape.jacobian(&mut ws, &inputs, &mut f, &mut jac)
        .expect("finite");
    jac[state]
}

#[test]
fn the_stdlib_drag_table_is_c1_across_its_knots_and_the_linear_one_kinks() {
    // Checked as a file in stdlib/, so that the linear twin reads the same CSV file.
    let probe = "import ariane5.{cd0_castellini}\n\
        table cd0_linear(mach) -> [1] linear clamp = csv(\"data/cd0_vs_mach_castellini.csv\")\n\
        model smooth {\n  state mach [1]\n  der mach = cd0_castellini(mach) / 1 [s]\n}\n\
        model kinked {\n  state mach [1]\n  der mach = cd0_linear(mach) / 1 [s]\n}\n";
    let p = program_at(&manifest().join("stdlib/table_default_probe.ocp"), probe);
    assert_eq!(
        table(&p, "cd0_castellini").method,
        ir::Interpolation::Pchip,
        "the stdlib names pchip for its drag table"
    );
    let library = ocp::builtins::BuiltinLibrary::new(None).expect("no data to load");
    let lowered = |name: &str| {
        let id = p.models.iter().position(|m| m.name == name).expect(name);
        lower_model_rhs(&p, id, &library).expect("lowers")
    };
    let (smooth, smooth_layout) = lowered("smooth");
    let (kinked, kinked_layout) = lowered("kinked");
    let (x, y) = castellini_csv();
    assert!(x.len() > 20, "the whole table: {} knots", x.len());
    let secant = |i: usize| (y[i + 1] - y[i]) / (x[i + 1] - x[i]);
    let mut largest_jump: f64 = 0.0;
    for i in 1..x.len() - 1 {
        // Far enough from the knot that the cell is the neighbour's, close enough that the
        // cubic's slope moves by less than 1e-12 (|second derivative| < 1e3 on this data).
        let tiny = 1e-13 * x[i].max(1.0);
        let (below, above) = (x[i] - tiny, x[i] + tiny);
        let (left, right) = (
            slope(&smooth, smooth_layout.state(0), below),
            slope(&smooth, smooth_layout.state(0), above),
        );
        let (d0, d1) = (secant(i - 1), secant(i));
        // Fritsch–Carlson: the weighted harmonic mean of the secants, zero at an extremum.
        let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
        let expected = if d0 * d1 > 0.0 {
            let (w1, w2) = (2.0 * h1 + h0, h1 + 2.0 * h0);
            (w1 + w2) / (w1 / d0 + w2 / d1)
        } else {
            0.0
        };
        let tol = 1e-9 * d0.abs().max(d1.abs()) + 1e-12;
        assert!(
            (left - right).abs() <= tol,
            "pchip knot {i} (Mach {}): left slope {left}, right slope {right}",
            x[i]
        );
        assert!(
            (left - expected).abs() <= tol,
            "pchip knot {i} (Mach {}): slope {left}, Fritsch–Carlson {expected}",
            x[i]
        );
        let (kl, kr) = (
            slope(&kinked, kinked_layout.state(0), below),
            slope(&kinked, kinked_layout.state(0), above),
        );
        assert!(
            (kl - d0).abs() <= tol && (kr - d1).abs() <= tol,
            "linear knot {i} (Mach {}): slopes {kl}, {kr}; secants {d0}, {d1}",
            x[i]
        );
        largest_jump = largest_jump.max((kr - kl).abs());
    }
    // The transonic rise: the secants around Mach 0.975 are 0.767 and 3.389 (from the CSV).
    assert!(
        largest_jump > 2.0,
        "the linear table's largest slope jump is {largest_jump}"
    );
}
