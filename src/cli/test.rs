//! `ocp test`: finds the missions under the given paths, runs their snapshot tests in parallel
//! (the library's `session::run_missions`), prints one line per mission as it finishes, then
//! the problems and the snapshot diff of each failure and the summary line; with `--update`,
//! writes the new snapshots (each atomically: a temporary file beside it, then a rename);
//! without it, a failing snapshot's new text waits beside it as `NAME.snap.new` (insta's
//! pending file, for `cargo insta review`), removed once the mission passes.

use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use ocp::session::{find_missions, run_missions, MissionTest};
use ocp::{FsWorld, World};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// `ocp test PATHS [--update] [--filter NAME]`: exit 0 when every mission passes, 1 when one
/// fails, 2 for a path that holds no mission or a malformed `// expect:` line.
pub fn run_test(paths: &[PathBuf], update: bool, filter: Option<&str>) -> i32 {
    let world: Arc<dyn World> = Arc::new(FsWorld::from_env());
    let default = [PathBuf::from(".")];
    let paths = if paths.is_empty() {
        &default[..]
    } else {
        paths
    };
    let missions = match find_missions(world.as_ref(), paths, filter) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_USAGE;
        }
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    // Missions whose new snapshot could not be written: failures too.
    let unwritten = Mutex::new(Vec::new());
    let done = |test: &MissionTest| {
        if !finish(test, update) {
            if let Ok(mut u) = unwritten.lock() {
                u.push(test.path.clone());
            }
        }
    };
    let tests = match run_missions(world, &missions, threads, &done) {
        Ok(t) => t,
        Err(malformed) => {
            for m in &malformed {
                eprintln!(
                    "error: {}:{}: malformed `// expect:` line: {}",
                    m.path.display(),
                    m.line,
                    m.message
                );
            }
            return EXIT_USAGE;
        }
    };
    let unwritten = unwritten.into_inner().unwrap_or_else(|e| e.into_inner());
    let failed: Vec<&MissionTest> = tests
        .iter()
        .filter(|t| !t.passed(update) || unwritten.contains(&t.path))
        .collect();
    for test in &failed {
        print_failure(test, update);
    }
    let passed = tests.len() - failed.len();
    println!("\n{passed} passed, {} failed", failed.len());
    if failed.is_empty() {
        EXIT_OK
    } else {
        EXIT_ERRORS
    }
}

/// Prints a finished mission's line (`ok`, `updated`, `FAILED`) as soon as it is ready and,
/// with `--update`, writes its new snapshot; false if that write failed.
fn finish(test: &MissionTest, update: bool) -> bool {
    let shown = test.path.display();
    let pending = pending_path(&test.snapshot_path);
    if !test.passed(update) {
        println!("FAILED  {shown}");
        // insta's review flow: the new snapshot waits beside the stored one as `.snap.new`,
        // which `cargo insta review` (or `ocp test --update`) accepts.
        if let (Some((file, _)), false) = (&test.new_snapshot, update) {
            if let Err(e) = write_atomically(&pending, file) {
                eprintln!("error: {}: {e}", pending.display());
                return false;
            }
        }
        return true;
    }
    if pending.exists() {
        let _ = std::fs::remove_file(&pending);
    }
    match (&test.new_snapshot, update) {
        (Some((file, _)), true) => match write_atomically(&test.snapshot_path, file) {
            Ok(()) => println!("updated {shown} ({})", test.snapshot_path.display()),
            Err(e) => {
                println!("FAILED  {shown}");
                eprintln!("error: {}: {e}", test.snapshot_path.display());
                return false;
            }
        },
        _ => println!("ok      {shown}"),
    }
    true
}

/// A failure's problems and, unless `--update` writes it, its snapshot diff.
fn print_failure(test: &MissionTest, update: bool) {
    println!("\n---- {} ----", test.path.display());
    for p in &test.problems {
        println!("{}", p.trim_end());
    }
    if let (Some((_, diff)), false) = (&test.new_snapshot, update) {
        let snap = test.snapshot_path.display();
        let pending = pending_path(&test.snapshot_path);
        if test.snapshot_path.exists() {
            println!(
                "snapshot {snap} differs (- stored, + new, written to {}; `ocp test --update` \
                 or `cargo insta review` accepts):",
                pending.display()
            );
        } else {
            println!(
                "no snapshot {snap} (the new one is in {}; `ocp test --update` or `cargo insta \
                 review` accepts it):",
                pending.display()
            );
        }
        print!("{diff}");
    }
}

/// Where a failing mission's new snapshot waits for review (insta's `.snap.new`).
fn pending_path(snapshot: &Path) -> std::path::PathBuf {
    let name = snapshot
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    snapshot.with_file_name(format!("{name}.new"))
}

/// Writes `text` to `path` through a temporary file beside it and a rename, so a reader sees
/// the old snapshot or the new one, never part of one.
fn write_atomically(path: &Path, text: &str) -> std::io::Result<()> {
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let temp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    std::fs::write(&temp, text)?;
    std::fs::rename(&temp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&temp);
    })
}
