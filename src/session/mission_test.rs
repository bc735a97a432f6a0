//! Snapshot tests of missions, shared by `ocp test` and the project's tests/missions harness:
//! finding the missions under some paths (files that another found file includes or imports
//! are parts, not missions), checking their `// expect:` lines, solving them in parallel and
//! comparing each with its snapshot. Reads through the world only; writing a new snapshot is
//! the caller's.

use super::expect::{parse_expectations, Expectation, Quantity};
use super::snapshot::{line_diff, snapshot_body, snapshot_file, snapshot_path, snapshot_text};
use super::Session;
use crate::solve::solution::status_word;
use crate::solve::MissionOutcome;
use crate::world::World;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Folders never searched for missions.
const SKIPPED_DIRS: &[&str] = &["target", "node_modules"];

/// The `.ocp` files under `paths` (a file names itself, a folder is searched recursively,
/// hidden folders and `target` skipped), sorted, without those another found file includes or
/// imports by a quoted path, and, with `filter`, only those whose file stem contains it.
/// A path that is neither an `.ocp` file nor a folder with files is an error.
pub fn find_missions(
    world: &dyn World,
    paths: &[PathBuf],
    filter: Option<&str>,
) -> Result<Vec<PathBuf>, String> {
    let mut files = Vec::new();
    for path in paths {
        if path.extension().is_some_and(|e| e == "ocp") {
            world
                .read(path)
                .map_err(|_| format!("{}: cannot read the file", path.display()))?;
            files.push(path.clone());
        } else {
            let names = world.file_names(path);
            if names.is_empty() {
                return Err(format!("{}: not a mission file or folder", path.display()));
            }
            search(world, path, names, &mut files);
        }
    }
    files.sort();
    files.dedup();
    let parts: Vec<PathBuf> = files
        .iter()
        .flat_map(|f| quoted_imports(world, f))
        .collect();
    files.retain(|f| !parts.contains(&normal(f)));
    if let Some(filter) = filter {
        files.retain(|f| {
            f.file_stem()
                .is_some_and(|s| s.to_string_lossy().contains(filter))
        });
    }
    Ok(files)
}

/// Adds the `.ocp` files of `dir` (whose entries are `names`) and of its subfolders.
fn search(world: &dyn World, dir: &Path, names: Vec<String>, files: &mut Vec<PathBuf>) {
    for name in names {
        let path = dir.join(&name);
        if name.ends_with(".ocp") {
            files.push(path);
        } else if !name.starts_with('.') && !SKIPPED_DIRS.contains(&name.as_str()) {
            let inner = world.file_names(&path);
            search(world, &path, inner, files);
        }
    }
}

/// The files `file` includes or imports by a quoted path, resolved beside it.
fn quoted_imports(world: &dyn World, file: &Path) -> Vec<PathBuf> {
    let text = world
        .read(file)
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .unwrap_or_default();
    let dir = file.parent().unwrap_or(Path::new(""));
    text.lines()
        .filter_map(|line| {
            let line = line.trim_start();
            let rest = line
                .strip_prefix("include")
                .or_else(|| line.strip_prefix("import"))?;
            let quoted = rest.trim_start().strip_prefix('"')?;
            let (target, _) = quoted.split_once('"')?;
            Some(normal(&dir.join(target)))
        })
        .collect()
}

/// `path` with `.` dropped and `dir/..` folded, to compare paths as written.
fn normal(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if out.file_name().is_some() => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// A malformed `// expect:` line of a mission.
#[derive(Clone, Debug)]
pub struct MalformedExpect {
    pub path: PathBuf,
    pub line: usize,
    pub message: String,
}

/// The result of one mission's test.
#[derive(Clone, Debug)]
pub struct MissionTest {
    pub path: PathBuf,
    /// Its snapshot file (`NAME.snap` beside it).
    pub snapshot_path: PathBuf,
    /// What failed apart from the snapshot: the check, the solve's status, the verification,
    /// an expectation.
    pub problems: Vec<String>,
    /// When the snapshot is missing or differs: the new file's contents and the diff from the
    /// stored text (from nothing when missing).
    pub new_snapshot: Option<(String, String)>,
}

impl MissionTest {
    /// Whether the test passed; with `update`, a differing snapshot does not fail (the caller
    /// writes the new one).
    pub fn passed(&self, update: bool) -> bool {
        self.problems.is_empty() && (update || self.new_snapshot.is_none())
    }
}

/// Tests `missions` on `threads` threads (at least one); `done` sees each result as it is
/// ready (from its thread), the results come back in the order given. Every `// expect:` line
/// is checked first: any malformed one is returned and nothing is solved.
pub fn run_missions(
    world: Arc<dyn World>,
    missions: &[PathBuf],
    threads: usize,
    done: &(dyn Fn(&MissionTest) + Sync),
) -> Result<Vec<MissionTest>, Vec<MalformedExpect>> {
    let mut expectations = Vec::new();
    let mut malformed = Vec::new();
    for path in missions {
        let text = world
            .read(path)
            .map(|b| String::from_utf8_lossy(&b).into_owned())
            .unwrap_or_default();
        match parse_expectations(&text) {
            Ok(found) => expectations.push(found),
            Err(errors) => malformed.extend(errors.into_iter().map(|e| MalformedExpect {
                path: path.clone(),
                line: e.line,
                message: e.message,
            })),
        }
    }
    if !malformed.is_empty() {
        return Err(malformed);
    }
    let next = AtomicUsize::new(0);
    let results = Mutex::new(vec![None; missions.len()]);
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, missions.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(path) = missions.get(i) else { break };
                let test = run_mission(world.clone(), path, &expectations[i]);
                done(&test);
                if let Ok(mut all) = results.lock() {
                    all[i] = Some(test);
                }
            });
        }
    });
    let results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    Ok(results.into_iter().flatten().collect())
}

/// Checks, solves and compares one mission.
fn run_mission(world: Arc<dyn World>, path: &Path, expected: &[Expectation]) -> MissionTest {
    let mut test = MissionTest {
        path: path.to_path_buf(),
        snapshot_path: snapshot_path(path),
        problems: Vec::new(),
        new_snapshot: None,
    };
    let mut session = Session::over(world.clone());
    let mission = match session.check(path) {
        Ok(m) => m,
        Err(d) => {
            test.problems
                .push(format!("does not check:\n{}", session.render(&d)));
            return test;
        }
    };
    let outcome = match session.config(&mission) {
        Ok(config) => session.solve(&mission, &config, None, &mut std::io::sink()),
        Err(e) => {
            test.problems.push(format!("invalid settings: {e}"));
            return test;
        }
    };
    let outcome = match outcome {
        Ok(o) => o,
        Err(d) => {
            test.problems
                .push(format!("does not transcribe: {}", d.message));
            return test;
        }
    };
    test.problems.extend(outcome_problems(&outcome, expected));
    let text = snapshot_text(&mission.program, &outcome);
    let stored = world
        .read(&test.snapshot_path)
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .ok();
    let old = stored.as_deref().map(snapshot_body);
    if old != Some(text.trim_end()) {
        let diff = line_diff(old.unwrap_or(""), &text);
        test.new_snapshot = Some((snapshot_file(path, &text), diff));
    }
    test
}

/// What is wrong with a solve's outcome: a failed status or verification (unless a
/// `status WORD` line expects that status), and every unmet expectation.
fn outcome_problems(outcome: &MissionOutcome, expected: &[Expectation]) -> Vec<String> {
    let mut problems = Vec::new();
    let word = status_word(&outcome.result.status);
    let wanted = expected.iter().find_map(|e| match e {
        Expectation::Status { line, word } => Some((line, word)),
        Expectation::Value(_) => None,
    });
    match wanted {
        Some((line, want)) if want != word => {
            problems.push(format!(
                "line {line}: the solve ended {word}, expected {want}"
            ));
        }
        Some(_) => {}
        None => {
            if !outcome.result.status.is_success() {
                problems.push(format!("the solve ended {word}: {}", outcome.result.status));
            }
            if !outcome.verification.passed {
                let why = &outcome.verification.message;
                problems.push(format!("verification failed: {why}"));
            }
        }
    }
    for e in expected {
        let Expectation::Value(e) = e else { continue };
        let actual = match &e.quantity {
            Quantity::Objective => Some(outcome.objective),
            Quantity::Output(name) => outcome
                .outputs
                .iter()
                .find(|o| &o.name == name)
                .map(|o| o.value),
        };
        match actual {
            Some(actual) => problems.extend(e.check(actual).err()),
            None => problems.push(format!("line {}: no such output", e.line)),
        }
    }
    problems
}
