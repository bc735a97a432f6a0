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

#[test]
fn check_json_prints_the_diagnostics_of_every_file() {
    let (code, stdout, _) = ocp(&[
        "check",
        "--json",
        "tests/ui/e0301_add_length_speed.ocp",
        "models/classic/goddard.ocp",
    ]);
    assert_eq!(code, 1, "errors still exit 1 with --json");
    let doc: serde_json::Value =
        serde_json::from_str(&stdout).expect("stdout is exactly one JSON document");
    assert_eq!(doc["status"], "compile_error");
    let files = doc["files"].as_array().expect("files");
    assert_eq!(files.len(), 2);
    assert_eq!(files[0]["status"], "compile_error");
    assert_eq!(files[1]["status"], "ok");
    let d = &files[0]["diagnostics"][0];
    assert_eq!(d["code"], "E0301");
    assert_eq!(d["severity"], "error");
    assert_eq!(d["file"], "tests/ui/e0301_add_length_speed.ocp");
    assert_eq!(
        (d["line"].as_u64(), d["column"].as_u64()),
        (Some(3), Some(17))
    );
    assert!(d["message"]
        .as_str()
        .unwrap_or("")
        .starts_with("dimension mismatch"));
    assert!(d["labels"].as_array().is_some_and(|l| l.len() == 2), "{d}");
    assert!(d["help"].is_string(), "{d}");
    assert!(d["notes"].is_array(), "{d}");
    let (code, stdout, _) = ocp(&["check", "--json", "models/classic/goddard.ocp"]);
    assert_eq!(code, 0);
    let doc: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON document");
    assert_eq!(doc["status"], "ok");
}

#[test]
fn solve_json_on_a_compile_error_prints_the_diagnostics() {
    let (code, stdout, stderr) = ocp(&["solve", "--json", "tests/ui/e0302_unknown_unit.ocp"]);
    assert_eq!(code, 1, "compile errors exit 1 (docs/errors.md)");
    assert!(stderr.contains("error[E0302]"), "{stderr}");
    let doc: serde_json::Value =
        serde_json::from_str(&stdout).expect("stdout is exactly one JSON document");
    assert_eq!(doc["status"], "compile_error");
    assert_eq!(doc["mission"], "tests/ui/e0302_unknown_unit.ocp");
    assert_eq!(doc["errors"].as_u64(), Some(1));
    let d = &doc["diagnostics"][0];
    assert_eq!(d["code"], "E0302");
    assert!(d["line"].is_u64() && d["column"].is_u64(), "{d}");
    assert_eq!(d["labels"][0]["primary"], true);
}

#[test]
fn set_with_a_misspelled_key_suggests_the_setting() {
    let (code, _, stderr) = ocp(&[
        "solve",
        "models/classic/goddard.ocp",
        "--set",
        "sqp.max_iter=3",
    ]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("did you mean `sqp.max_iterations`?"),
        "{stderr}"
    );
}

#[test]
fn explain_knows_every_code_with_examples_wrapped_to_the_terminal() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ocp"))
        .args(["explain", "E1110"])
        .env("COLUMNS", "50")
        .output()
        .expect("the ocp binary runs");
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.starts_with("E1110: the guess could not be simulated\n"),
        "{text}"
    );
    assert!(text.contains("\nWrong:\n\n    model m {\n"), "{text}");
    assert!(text.contains("\nFixed:\n\n"), "{text}");
    for line in text.lines().filter(|l| !l.starts_with(' ')) {
        assert!(
            line.chars().count() <= 50,
            "longer than 50 columns: {line:?}"
        );
    }
    for code in ocp::error_codes() {
        let (code_out, stdout, _) = ocp(&["explain", code]);
        assert_eq!(code_out, 0, "{code}");
        assert!(
            stdout.contains("Wrong:") && stdout.contains("Fixed:"),
            "{code}"
        );
    }
}

#[test]
fn solve_json_on_a_transcription_error_prints_the_diagnostic() {
    let dir = cli_common::scratch("transcription-json");
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let file = dir.join("no_end.ocp");
    std::fs::write(
        &file,
        "model m {\n  state x [m]\n  control u [m/s] in [-1, 1]\n  der x = u\n}\nphase p: m {\n  start = 0 [s]\n}\nminimize p.end.x\n",
    )
    .expect("write");
    let path = file.display().to_string();
    let (code, stdout, _) = ocp(&["solve", "--json", &path]);
    assert_eq!(code, 1);
    let doc: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON document");
    assert_eq!(doc["status"], "transcription_error");
    assert_eq!(doc["diagnostics"][0]["code"], "E1106");
    assert_eq!(doc["diagnostics"][0]["line"].as_u64(), Some(6));
    let _ = std::fs::remove_dir_all(&dir);
}
