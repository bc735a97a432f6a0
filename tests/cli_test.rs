//! `ocp test` through the binary on a temporary folder of missions: a passing mission, a
//! failing one with its diff, a failed expectation (a value, a status), a malformed `// expect:` line (exit 2),
//! `--update` writing a missing snapshot, `--filter`, and an included part left out.

mod cli_common;

use cli_common::{ocp, scratch};
use std::fs;
use std::path::{Path, PathBuf};

/// A fresh folder holding copies of the given `tests/missions` files (`.ocp` and `.snap`).
fn folder(name: &str, files: &[&str]) -> PathBuf {
    let dir = scratch(name);
    fs::create_dir_all(&dir).expect("the scratch folder is created");
    let missions = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/missions");
    for f in files {
        fs::copy(missions.join(f), dir.join(f)).expect("the mission copies");
    }
    dir
}

fn test_in(dir: &Path, extra: &[&str]) -> (i32, String, String) {
    let shown = dir.display().to_string();
    let mut args = vec!["test", shown.as_str()];
    args.extend_from_slice(extra);
    ocp(&args)
}

#[test]
fn a_matching_mission_passes_with_exit_0() {
    let dir = folder("pass", &["min_time.ocp", "min_time.snap"]);
    let (code, stdout, stderr) = test_in(&dir, &[]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("ok      "), "{stdout}");
    assert!(stdout.ends_with("1 passed, 0 failed\n"), "{stdout}");
}

#[test]
fn a_changed_snapshot_fails_with_its_diff() {
    let dir = folder(
        "fail",
        &[
            "min_time.ocp",
            "min_time.snap",
            "min_energy.ocp",
            "min_energy.snap",
        ],
    );
    let snap = dir.join("min_energy.snap");
    let text = fs::read_to_string(&snap).expect("the snapshot reads");
    let changed = text.replace("Converged, 2 iterations", "Converged, 3 iterations");
    assert_ne!(changed, text);
    fs::write(&snap, changed).expect("the snapshot writes");
    let (code, stdout, stderr) = test_in(&dir, &[]);
    assert_eq!(code, 1, "{stdout}{stderr}");
    assert!(stdout.contains("FAILED  "), "{stdout}");
    assert!(stdout.contains("min_energy.snap differs"), "{stdout}");
    assert!(
        stdout.contains("- step solve: Converged, 3 iterations, objective 6.00000e0\n")
            && stdout.contains("+ step solve: Converged, 2 iterations, objective 6.00000e0\n")
            && stdout.contains("  objective: 6.00000e0\n"),
        "{stdout}"
    );
    assert!(stdout.ends_with("1 passed, 1 failed\n"), "{stdout}");
    let after = fs::read_to_string(&snap).expect("the snapshot reads");
    assert!(
        after.contains("3 iterations"),
        "without --update the stored snapshot stays"
    );
    // The new one waits for review as insta's pending file, and goes once the mission passes.
    let pending = dir.join("min_energy.snap.new");
    let new = fs::read_to_string(&pending).expect("the pending snapshot is written");
    assert!(new.contains("Converged, 2 iterations"), "{new}");
    fs::write(&snap, new).expect("accepting the pending snapshot");
    let (code, stdout, _) = test_in(&dir, &[]);
    assert_eq!(code, 0, "{stdout}");
    assert!(
        !pending.exists(),
        "a passing mission leaves no pending snapshot"
    );
}

#[test]
fn an_unmet_expectation_fails_with_its_line() {
    let dir = folder("expect", &["min_time.ocp", "min_time.snap"]);
    let mission = dir.join("min_time.ocp");
    let text = fs::read_to_string(&mission).expect("the mission reads");
    let wrong = text.replace(
        "// expect: objective 2 rel 1e-6",
        "// expect: objective 3 abs 0.1",
    );
    fs::write(&mission, wrong).expect("the mission writes");
    let (code, stdout, _) = test_in(&dir, &[]);
    assert_eq!(code, 1, "{stdout}");
    assert!(
        stdout.contains("line 6: objective is 2") && stdout.contains("expected 3 abs"),
        "{stdout}"
    );
    assert!(stdout.ends_with("0 passed, 1 failed\n"), "{stdout}");
    let status = text.replace(
        "// expect: objective 2 rel 1e-6",
        "// expect: status infeasible",
    );
    fs::write(&mission, status).expect("the mission writes");
    let (code, stdout, _) = test_in(&dir, &[]);
    assert_eq!(code, 1, "{stdout}");
    assert!(
        stdout.contains("line 6: the solve ended converged, expected infeasible"),
        "{stdout}"
    );
}

#[test]
fn a_malformed_expect_line_exits_2_with_file_and_line() {
    let dir = folder("malformed", &["min_time.ocp", "min_time.snap"]);
    let mission = dir.join("min_time.ocp");
    let text = fs::read_to_string(&mission).expect("the mission reads");
    let bad = text.replace(
        "// expect: objective 2 rel 1e-6",
        "// expect: objective 2 within 1e-6",
    );
    fs::write(&mission, bad).expect("the mission writes");
    let (code, stdout, stderr) = test_in(&dir, &[]);
    assert_eq!(code, 2, "{stdout}{stderr}");
    let at = format!("{}:6: malformed `// expect:` line", mission.display());
    assert!(stderr.contains(&at), "{stderr}");
    assert!(!stdout.contains("passed"), "nothing runs: {stdout}");
}

#[test]
fn update_writes_a_missing_snapshot_and_then_it_passes() {
    let dir = folder("update", &["min_time.ocp"]);
    let (code, stdout, _) = test_in(&dir, &[]);
    assert_eq!(code, 1, "{stdout}");
    assert!(stdout.contains("no snapshot"), "{stdout}");
    assert!(stdout.contains("+ objective: 2.00000e0\n"), "{stdout}");
    let (code, stdout, _) = test_in(&dir, &["--update"]);
    assert_eq!(code, 0, "{stdout}");
    assert!(stdout.contains("updated "), "{stdout}");
    let written = fs::read_to_string(dir.join("min_time.snap")).expect("--update wrote it");
    let stored = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/missions/min_time.snap");
    assert_eq!(
        written,
        fs::read_to_string(stored).expect("the stored snapshot")
    );
    let leftovers: Vec<_> = fs::read_dir(&dir)
        .expect("the folder lists")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "no temporary file is left");
    let (code, stdout, _) = test_in(&dir, &[]);
    assert_eq!(code, 0, "{stdout}");
}

#[test]
fn filter_runs_the_missions_whose_stem_contains_the_name() {
    let dir = folder(
        "filter",
        &["min_time.ocp", "min_time.snap", "min_energy.ocp"],
    );
    let (code, stdout, _) = test_in(&dir, &["--filter", "time"]);
    assert_eq!(code, 0, "min_energy (no snapshot) is not run: {stdout}");
    assert!(
        stdout.contains("min_time.ocp") && !stdout.contains("min_energy"),
        "{stdout}"
    );
    assert!(stdout.ends_with("1 passed, 0 failed\n"), "{stdout}");
    let (code, stdout, _) = test_in(&dir, &["--filter", "nothing"]);
    assert_eq!(code, 0, "{stdout}");
    assert!(stdout.ends_with("0 passed, 0 failed\n"), "{stdout}");
}

#[test]
fn an_included_part_is_not_a_mission_and_a_bad_path_exits_2() {
    let dir = folder("include", &["min_time.ocp", "min_time.snap"]);
    let mission = dir.join("min_time.ocp");
    let text = fs::read_to_string(&mission).expect("the mission reads");
    let (head, model_on) = text.split_at(text.find("model cart").expect("the model"));
    let (model, rest) = model_on.split_at(model_on.find("phase move").expect("the phase"));
    fs::create_dir_all(dir.join("parts")).expect("the parts folder");
    fs::write(dir.join("parts/cart.ocp"), model).expect("the part writes");
    let joined = format!("{head}include \"parts/cart.ocp\"\n{rest}");
    fs::write(&mission, joined).expect("the mission writes");
    let (code, stdout, _) = test_in(&dir, &[]);
    assert_eq!(code, 0, "{stdout}");
    assert!(!stdout.contains("cart.ocp"), "{stdout}");
    assert!(stdout.ends_with("1 passed, 0 failed\n"), "{stdout}");
    let (code, _, stderr) = ocp(&["test", "no/such/folder"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("not a mission file or folder"), "{stderr}");
}
