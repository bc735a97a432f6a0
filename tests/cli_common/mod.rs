//! Shared by the tests that run the `ocp` binary as a user does (`cli.rs`, `cli_solve.rs`,
//! `failures.rs`): one run with its exit code and output, and a per-process scratch folder.
//! It must not check anything itself; each test states what it expects.
// Each test binary uses a subset.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// Runs `ocp ARGS` in the crate root: (exit code, stdout, stderr); a signal death is -1.
pub fn ocp(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_ocp"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the ocp binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// An empty folder path in the temp directory, unique to this test process and `name`
/// (removed first if a previous run left it).
pub fn scratch(name: &str) -> PathBuf {
    let test = std::env::current_exe()
        .ok()
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "ocp-test".into());
    let dir = std::env::temp_dir().join(format!("{test}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}
