//! The mission snapshot harness: every `.ocp` file in `tests/missions/` is compiled and
//! solved; its compile summary (phases, graph, variable and constraint counts) and solve
//! summary (status, iterations, objective to 6 significant digits, verification) are
//! snapshotted with insta, and an `// expect: objective VALUE rel TOL` line in the file is
//! checked against the solution. How to add a mission: docs/testing.md.

use std::fmt::Write;
use std::path::Path;

/// `value` to 6 significant digits, stable across platforms.
fn rounded(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return format!("{value}");
    }
    format!("{:.5e}", value)
}

/// The `// expect: objective VALUE rel TOL` line, if the mission has one.
fn expectation(source: &str) -> Option<(f64, f64)> {
    source.lines().find_map(|l| {
        let rest = l.trim().strip_prefix("// expect: objective ")?;
        let mut words = rest.split_whitespace();
        let value = words.next()?.parse().ok()?;
        (words.next() == Some("rel")).then_some(())?;
        Some((value, words.next()?.parse().ok()?))
    })
}

fn run(path: &Path) -> String {
    let mut session = ocp::Session::from_env();
    let mission = match session.check(path) {
        Ok(m) => m,
        Err(d) => panic!("{} does not check:\n{}", path.display(), session.render(&d)),
    };
    let config = session
        .config(&mission)
        .expect("the mission's settings are valid");
    let outcome = session
        .solve(&mission, &config, None, &mut std::io::sink())
        .unwrap_or_else(|d| panic!("{} does not transcribe: {}", path.display(), d.message));
    let mut text = ocp::session::compile_summary(&mission.program, &outcome.shooting);
    for s in &outcome.steps {
        let _ = writeln!(
            text,
            "step {}: {:?}, {} iterations, objective {}",
            s.name,
            s.status,
            s.iterations,
            rounded(s.objective)
        );
    }
    let _ = writeln!(text, "objective: {}", rounded(outcome.objective));
    for o in &outcome.outputs {
        let _ = writeln!(text, "output {} = {} {}", o.name, rounded(o.value), o.unit);
    }
    let _ = writeln!(text, "verification passed: {}", outcome.verification.passed);
    let source = std::fs::read_to_string(path).expect("the mission reads");
    if let Some((value, tol)) = expectation(&source) {
        let rel = ((outcome.objective - value) / value).abs();
        assert!(
            rel <= tol,
            "{}: objective {} against the expected {value} (rel {rel:e} > {tol:e})",
            path.display(),
            outcome.objective
        );
    }
    assert!(
        outcome.result.status.is_success(),
        "{}: {:?}",
        path.display(),
        outcome.result.status
    );
    assert!(
        outcome.verification.passed,
        "{}: {}",
        path.display(),
        outcome.verification.message
    );
    text
}

#[test]
fn every_mission_in_tests_missions_matches_its_snapshot() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/missions");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("tests/missions exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "ocp"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    for path in files {
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("mission")
            .to_string();
        let summary = run(&path);
        insta::assert_snapshot!(format!("mission_{stem}"), summary);
    }
}
