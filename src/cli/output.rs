//! Writing result files atomically: a set of files into a directory (`--out DIR`) and a single
//! file. The only place the program writes result files.
//!
//! `write_solution_dir` writes every file into a staging folder inside the target directory
//! (`.ocp-staging-<pid>-<n>`, same file system, so renames are atomic), checks that every
//! target name can be replaced, then renames each file into place and removes the staging
//! folder. Any failure before the renames removes the staging folder and leaves the directory
//! exactly as it was; each rename is atomic, so a reader never sees a half-written file. A
//! failure during the renames themselves (the directory changed underneath) leaves the files
//! renamed so far new and the rest old; the error says which. No fsync: a crash of the machine
//! may lose the new files, never corrupt the old ones beyond what the file system allows.
//!
//! Knows nothing of what the files contain (`report::render_all` makes them).

use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Why result files could not be written; every message names the path.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot create directory {}: {source}", path.display())]
    CreateDir { path: PathBuf, source: io::Error },
    #[error("cannot write {}: {source}", path.display())]
    Write { path: PathBuf, source: io::Error },
    #[error("cannot replace {}: it is a directory", path.display())]
    TargetIsDirectory { path: PathBuf },
    #[error("cannot move {} to {}: {source} (files renamed before it are new, the others old)", from.display(), to.display())]
    Rename {
        from: PathBuf,
        to: PathBuf,
        source: io::Error,
    },
    #[error("invalid output file name `{name}` for {}: {reason}", dir.display())]
    BadName {
        dir: PathBuf,
        name: String,
        reason: &'static str,
    },
    #[error("files written, but the staging folder {} could not be removed: {source}", path.display())]
    Cleanup { path: PathBuf, source: io::Error },
}

/// Distinguishes the staging folders and temporary files of one process.
static SEQUENCE: AtomicUsize = AtomicUsize::new(0);

/// Prefix of the staging folders inside an output directory.
pub const STAGING_PREFIX: &str = ".ocp-staging-";

/// Writes `files` (name, bytes) into `dir` (created with its parents if missing) atomically as
/// described in the module doc. Names are plain file names: no path separators, not `.` or
/// `..`, not a staging name, each at most once. Files in `dir` not named are left alone.
pub fn write_solution_dir(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<(), OutputError> {
    write_solution_dir_with(dir, files, &mut |path, bytes| std::fs::write(path, bytes))
}

/// `write_solution_dir` with the staging write as a parameter, so tests can make it fail.
fn write_solution_dir_with(
    dir: &Path,
    files: &[(String, Vec<u8>)],
    write: &mut dyn FnMut(&Path, &[u8]) -> io::Result<()>,
) -> Result<(), OutputError> {
    for (i, (name, _)) in files.iter().enumerate() {
        check_name(dir, name)?;
        if files[..i].iter().any(|(other, _)| other == name) {
            return Err(OutputError::BadName {
                dir: dir.to_path_buf(),
                name: name.clone(),
                reason: "given twice",
            });
        }
    }
    std::fs::create_dir_all(dir).map_err(|source| OutputError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let staging = create_staging(dir)?;
    match stage_and_check(dir, &staging, files, write) {
        Ok(()) => {}
        Err(error) => {
            // The error being reported matters more than a failed clean-up of the staging
            // folder (which holds only our own partial files).
            let _ = std::fs::remove_dir_all(&staging);
            return Err(error);
        }
    }
    for (name, _) in files {
        let from = staging.join(name);
        let to = dir.join(name);
        if let Err(source) = std::fs::rename(&from, &to) {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(OutputError::Rename { from, to, source });
        }
    }
    std::fs::remove_dir(&staging).map_err(|source| OutputError::Cleanup {
        path: staging,
        source,
    })
}

fn check_name(dir: &Path, name: &str) -> Result<(), OutputError> {
    let bad = |reason| {
        Err(OutputError::BadName {
            dir: dir.to_path_buf(),
            name: name.to_string(),
            reason,
        })
    };
    if name.is_empty() {
        return bad("empty");
    }
    if name == "." || name == ".." {
        return bad("not a file name");
    }
    if name.contains(['/', '\\', '\0']) {
        return bad("a file name may not contain a path separator");
    }
    if name.starts_with(STAGING_PREFIX) {
        return bad("reserved for staging folders");
    }
    Ok(())
}

/// A new, empty staging folder inside `dir`.
fn create_staging(dir: &Path) -> Result<PathBuf, OutputError> {
    let pid = std::process::id();
    // A folder left by a crashed run of a process with the same pid is skipped, not reused.
    let mut last_error = None;
    for _ in 0..100 {
        let n = SEQUENCE.fetch_add(1, Ordering::Relaxed);
        let staging = dir.join(format!("{STAGING_PREFIX}{pid}-{n}"));
        match std::fs::create_dir(&staging) {
            Ok(()) => return Ok(staging),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last_error = Some(e),
            Err(source) => {
                return Err(OutputError::CreateDir {
                    path: staging,
                    source,
                })
            }
        }
    }
    Err(OutputError::CreateDir {
        path: dir.join(format!("{STAGING_PREFIX}{pid}-*")),
        source: last_error.unwrap_or_else(|| io::Error::other("no free staging name")),
    })
}

/// Writes every file into `staging`, then checks that no target is a directory (a rename
/// onto it would fail half-way through the set).
fn stage_and_check(
    dir: &Path,
    staging: &Path,
    files: &[(String, Vec<u8>)],
    write: &mut dyn FnMut(&Path, &[u8]) -> io::Result<()>,
) -> Result<(), OutputError> {
    for (name, bytes) in files {
        let path = staging.join(name);
        write(&path, bytes).map_err(|source| OutputError::Write {
            path: dir.join(name),
            source,
        })?;
    }
    for (name, _) in files {
        let target = dir.join(name);
        // `symlink_metadata`: a symbolic link is replaced by the rename, whatever it points to.
        if std::fs::symlink_metadata(&target).is_ok_and(|m| m.is_dir()) {
            return Err(OutputError::TargetIsDirectory { path: target });
        }
    }
    Ok(())
}

#[cfg(test)]
mod sets;

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh directory under the target dir's temp space, removed at the end of the test.
    struct Scratch(PathBuf);

    impl Scratch {
        fn new(name: &str) -> Scratch {
            let dir =
                std::env::temp_dir().join(format!("ocp-output-unit-{name}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            Scratch(dir)
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .map(|rd| {
                rd.filter_map(|e| e.ok())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        names.sort();
        names
    }

    #[test]
    fn a_failed_staging_write_leaves_the_old_files() {
        let scratch = Scratch::new("staging-failure");
        let dir = scratch.0.join("out");
        let old = vec![
            ("a.txt".to_string(), b"old a".to_vec()),
            ("b.txt".to_string(), b"old b".to_vec()),
        ];
        write_solution_dir(&dir, &old).expect("first write");
        let new = vec![
            ("a.txt".to_string(), b"new a".to_vec()),
            ("b.txt".to_string(), b"new b".to_vec()),
        ];
        let mut calls = 0;
        let result = write_solution_dir_with(&dir, &new, &mut |path, bytes| {
            calls += 1;
            if calls == 2 {
                Err(io::Error::other("disk full"))
            } else {
                std::fs::write(path, bytes)
            }
        });
        let error = result.expect_err("the second write fails");
        assert!(error.to_string().contains("b.txt"), "{error}");
        assert!(error.to_string().contains("disk full"), "{error}");
        assert_eq!(entries(&dir), ["a.txt", "b.txt"]);
        assert_eq!(std::fs::read(dir.join("a.txt")).expect("a.txt"), b"old a");
        assert_eq!(std::fs::read(dir.join("b.txt")).expect("b.txt"), b"old b");
    }

    #[test]
    fn bad_names_are_refused_before_anything_is_written() {
        let scratch = Scratch::new("bad-names");
        for name in ["", "..", "a/b", ".ocp-staging-1-2"] {
            let result = write_solution_dir(&scratch.0, &[(name.to_string(), vec![])]);
            assert!(
                matches!(result, Err(OutputError::BadName { .. })),
                "{name}: {result:?}"
            );
        }
        let twice = [("x".to_string(), vec![]), ("x".to_string(), vec![])];
        assert!(write_solution_dir(&scratch.0, &twice).is_err());
        assert!(!scratch.0.exists(), "nothing was created");
    }
}
