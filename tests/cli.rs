//! The `ocp` binary: exit codes (0 clean, 1 errors, 2 usage), plain diagnostics when piped,
//! the one-line summary, and `ocp explain`.

mod cli_common;

use cli_common::ocp;

#[test]
fn a_clean_mission_exits_0_with_a_summary() {
    let (code, stdout, _) = ocp(&["check", "models/classic/brachistochrone.ocp"]);
    assert_eq!(code, 0);
    assert!(
        stdout.starts_with("models/classic/brachistochrone.ocp: ok (1 model, 1 phase"),
        "{stdout}"
    );
}

#[test]
fn errors_exit_1_and_are_plain_when_piped() {
    let (code, _, stderr) = ocp(&[
        "check",
        "tests/ui/e0301_add_length_speed.ocp",
        "models/classic/goddard.ocp",
    ]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("error[E0301]: dimension mismatch"),
        "{stderr}"
    );
    assert!(
        stderr.contains("tests/ui/e0301_add_length_speed.ocp:3:17"),
        "{stderr}"
    );
    assert!(!stderr.contains('\u{1b}'), "no colour codes when piped");
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(ocp(&[]).0, 2);
    assert_eq!(ocp(&["check"]).0, 2);
    assert_eq!(ocp(&["frobnicate"]).0, 2);
    assert_eq!(ocp(&["explain", "E9999"]).0, 2);
}

#[test]
fn explain_prints_the_long_text() {
    let (code, stdout, _) = ocp(&["explain", "E0301"]);
    assert_eq!(code, 0);
    assert!(stdout.starts_with("E0301: dimension mismatch"), "{stdout}");
}

#[test]
fn a_missing_file_exits_1_with_e0904() {
    let (code, _, stderr) = ocp(&["check", "no/such/mission.ocp"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("error[E0904]"), "{stderr}");
}
