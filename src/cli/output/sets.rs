//! Atomic result files, from outside the writer: a file set is written and rewritten whole, a
//! failure leaves the old files exactly as they were and no staging folder behind, and every
//! error names its path.

use super::{write_solution_dir, OutputError, STAGING_PREFIX};
use std::path::{Path, PathBuf};

/// A fresh scratch directory for one test, removed when the test ends.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("ocp-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("the scratch directory can be made");
        Scratch(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Every entry of a directory with its contents ("<dir>" for a directory), sorted.
fn snapshot(dir: &Path) -> Vec<(String, String)> {
    let mut entries: Vec<(String, String)> = std::fs::read_dir(dir)
        .expect("the directory exists")
        .map(|e| {
            let e = e.expect("a directory entry");
            let path = e.path();
            let content = if path.is_dir() {
                "<dir>".to_string()
            } else {
                std::fs::read_to_string(&path).expect("a text file")
            };
            (e.file_name().to_string_lossy().into_owned(), content)
        })
        .collect();
    entries.sort();
    entries
}

fn files(pairs: &[(&str, &str)]) -> Vec<(String, Vec<u8>)> {
    pairs
        .iter()
        .map(|(name, text)| (name.to_string(), text.as_bytes().to_vec()))
        .collect()
}

#[test]
fn writes_a_set_into_a_new_directory_and_rewrites_it() {
    let scratch = Scratch::new("rewrite");
    let dir = scratch.0.join("runs/case1"); // parents are created too
    write_solution_dir(
        &dir,
        &files(&[("solution.json", "{1}"), ("boost.csv", "t [s]\n")]),
    )
    .expect("first write");
    assert_eq!(
        snapshot(&dir),
        [
            ("boost.csv".to_string(), "t [s]\n".to_string()),
            ("solution.json".to_string(), "{1}".to_string())
        ]
    );
    // A user's own file in the directory is left alone; named files are replaced.
    std::fs::write(dir.join("notes.txt"), "mine").expect("a user file");
    write_solution_dir(
        &dir,
        &files(&[("solution.json", "{2}"), ("boost.csv", "t [s]\n0\n")]),
    )
    .expect("rewrite");
    assert_eq!(
        snapshot(&dir),
        [
            ("boost.csv".to_string(), "t [s]\n0\n".to_string()),
            ("notes.txt".to_string(), "mine".to_string()),
            ("solution.json".to_string(), "{2}".to_string())
        ]
    );
}

#[test]
fn a_target_that_is_a_directory_fails_before_anything_changes() {
    let scratch = Scratch::new("directory-target");
    let dir = scratch.0.join("out");
    write_solution_dir(&dir, &files(&[("a.txt", "old a"), ("c.txt", "old c")]))
        .expect("first write");
    std::fs::create_dir(dir.join("b.txt")).expect("a directory where a file will go");
    let before = snapshot(&dir);
    let error = write_solution_dir(
        &dir,
        &files(&[("a.txt", "new a"), ("b.txt", "new b"), ("c.txt", "new c")]),
    )
    .expect_err("b.txt is a directory");
    assert!(
        matches!(error, OutputError::TargetIsDirectory { .. }),
        "{error:?}"
    );
    assert!(error.to_string().contains("b.txt"), "{error}");
    assert_eq!(
        snapshot(&dir),
        before,
        "the old files are exactly as they were"
    );
    assert!(
        !snapshot(&dir)
            .iter()
            .any(|(n, _)| n.starts_with(STAGING_PREFIX)),
        "no staging folder is left behind"
    );
}

#[test]
fn a_directory_that_cannot_be_created_is_an_error_with_its_path() {
    let scratch = Scratch::new("not-a-directory");
    let file = scratch.0.join("plain-file");
    std::fs::write(&file, "x").expect("a file");
    let error = write_solution_dir(&file.join("out"), &files(&[("a.txt", "a")]))
        .expect_err("a file is in the way");
    assert!(matches!(error, OutputError::CreateDir { .. }), "{error:?}");
    assert!(error.to_string().contains("plain-file"), "{error}");
    assert_eq!(std::fs::read_to_string(&file).expect("still there"), "x");
}
