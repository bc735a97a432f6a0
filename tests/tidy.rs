//! House rules checked mechanically: every source file opens with a `//!` module doc, no test
//! is ignored or expects a panic, and the back-end stages never import the front end.

use std::fs;
use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn project_files(folders: &[&str]) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for f in folders {
        rust_files(&root.join(f), &mut files);
    }
    files.sort();
    files
}

#[test]
fn every_source_file_has_a_module_doc() {
    let mut missing = Vec::new();
    for path in project_files(&["src", "tests", "benches"]) {
        let text = fs::read_to_string(&path).unwrap_or_default();
        let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
        if !first.starts_with("//!") {
            missing.push(path.display().to_string());
        }
    }
    assert!(
        missing.is_empty(),
        "files without a `//!` module doc: {missing:#?}"
    );
}

#[test]
fn no_ignored_or_should_panic_tests() {
    // Spelled in pieces so that this file does not match itself.
    let banned = [concat!("#[", "ignore"), concat!("#[", "should_panic")];
    let mut found = Vec::new();
    for path in project_files(&["src", "tests", "benches"]) {
        let text = fs::read_to_string(&path).unwrap_or_default();
        for (i, line) in text.lines().enumerate() {
            if banned.iter().any(|b| line.trim_start().starts_with(b)) {
                found.push(format!("{}:{}", path.display(), i + 1));
            }
        }
    }
    assert!(
        found.is_empty(),
        "ignored or should_panic tests: {found:#?}"
    );
}

#[test]
fn back_end_does_not_import_the_front_end() {
    let back_end = [
        "src/tape",
        "src/integrate",
        "src/transcribe",
        "src/sqp",
        "src/builtins",
    ];
    let front = ["crate::syntax", "crate::check"];
    let mut found = Vec::new();
    for path in project_files(&back_end) {
        let text = fs::read_to_string(&path).unwrap_or_default();
        for (i, line) in text.lines().enumerate() {
            if front.iter().any(|f| line.contains(f)) {
                found.push(format!("{}:{}: {}", path.display(), i + 1, line.trim()));
            }
        }
    }
    let nlp = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/nlp.rs");
    let text = fs::read_to_string(&nlp).unwrap_or_default();
    if front.iter().any(|f| text.contains(f)) {
        found.push("src/nlp.rs".into());
    }
    assert!(
        found.is_empty(),
        "back-end modules reaching into the front end: {found:#?}"
    );
}
