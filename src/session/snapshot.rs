//! A mission's snapshot: the text (compile summary and the solution's key figures, numbers to
//! 6 significant digits), the snapshot file next to the mission (insta's `.snap` layout: a
//! `---` header, then the text) and a line diff between two snapshots.

use super::summary::compile_summary;
use crate::solve::MissionOutcome;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// `value` to 6 significant digits, stable across platforms.
fn rounded(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return format!("{value}");
    }
    format!("{value:.5e}")
}

/// The snapshot text of a solved mission: the compile summary, each solve step's status,
/// iterations and objective, the objective, the outputs and the verification's verdict.
pub fn snapshot_text(program: &crate::ir::Program, outcome: &MissionOutcome) -> String {
    let mut text = compile_summary(program, &outcome.shooting);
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
    text
}

/// The snapshot file of a mission: `NAME.snap` beside `NAME.ocp`.
pub fn snapshot_path(mission: &Path) -> PathBuf {
    mission.with_extension("snap")
}

/// The snapshot file's contents for `text`: insta's header naming the mission, then the text.
pub fn snapshot_file(mission: &Path, text: &str) -> String {
    let name = mission
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    format!("---\nsource: {name}\n---\n{}\n", text.trim_end())
}

/// The text of a snapshot file: what follows its `---` header (a file without a header is all
/// text), trailing blank lines dropped.
pub fn snapshot_body(file: &str) -> &str {
    let body = file
        .strip_prefix("---\n")
        .and_then(|rest| rest.split_once("\n---\n").map(|(_, body)| body))
        .unwrap_or(file);
    body.trim_end()
}

/// A line diff from `old` to `new`: every line, prefixed `-` (only in old), `+` (only in new)
/// or two spaces (in both), by a longest common subsequence of lines.
pub fn line_diff(old: &str, new: &str) -> String {
    let a: Vec<&str> = old.lines().collect();
    let b: Vec<&str> = new.lines().collect();
    // common[i][j]: the longest common subsequence of a[i..] and b[j..].
    let mut common = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for i in (0..a.len()).rev() {
        for j in (0..b.len()).rev() {
            common[i][j] = if a[i] == b[j] {
                common[i + 1][j + 1] + 1
            } else {
                common[i + 1][j].max(common[i][j + 1])
            };
        }
    }
    let (mut i, mut j, mut out) = (0, 0, String::new());
    while i < a.len() || j < b.len() {
        if i < a.len() && j < b.len() && a[i] == b[j] {
            let _ = writeln!(out, "  {}", a[i]);
            i += 1;
            j += 1;
        } else if i < a.len() && (j == b.len() || common[i + 1][j] >= common[i][j + 1]) {
            let _ = writeln!(out, "- {}", a[i]);
            i += 1;
        } else {
            let _ = writeln!(out, "+ {}", b[j]);
            j += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_round_trips_and_insta_headers_are_read() {
        let file = snapshot_file(Path::new("dir/m.ocp"), "a\nb\n");
        assert_eq!(file, "---\nsource: m.ocp\n---\na\nb\n");
        assert_eq!(snapshot_body(&file), "a\nb");
        let insta = "---\nsource: tests/missions.rs\nexpression: summary\n---\nx\n";
        assert_eq!(snapshot_body(insta), "x");
        assert_eq!(snapshot_path(Path::new("d/m.ocp")), Path::new("d/m.snap"));
    }

    #[test]
    fn the_diff_marks_changed_lines() {
        let diff = line_diff("a\nb\nc\n", "a\nB\nc\nd\n");
        assert_eq!(diff, "  a\n- b\n+ B\n  c\n+ d\n");
    }
}
