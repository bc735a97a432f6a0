//! The malformed-mission corpus: every `tests/ui/*.ocp` is checked and its plain-text
//! diagnostics are snapshotted together with the source (`tests/ui/snapshots/`). Each file
//! must fail to check (or, for a warning's code, check with that warning), a file named after a
//! code (`e0302_...`) must report that code first (the cause comes first), and every checker
//! code of `ocp explain` must appear in some snapshot.

use ocp::world::StdlibSource;
use ocp::{FsWorld, Session};
use std::collections::BTreeSet;
use std::path::Path;

/// A session over the stdlib of this checkout.
fn session() -> Session {
    let stdlib = Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib");
    Session::new(FsWorld::new(StdlibSource::Dir(stdlib)))
}

#[test]
fn ui_corpus() {
    let dir = Path::new("tests/ui");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .expect("tests/ui exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == "ocp"))
        .collect();
    files.sort();
    assert!(files.len() >= 40, "the corpus has {} files", files.len());
    let mut codes_seen = BTreeSet::new();
    let mut clean = Vec::new();
    let mut wrong_first = Vec::new();
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("ui/snapshots");
    settings.set_prepend_module_to_snapshot(false);
    settings.bind(|| {
        for path in &files {
            let mut session = session();
            let diags = match session.check(path) {
                Ok(mission) if mission.warnings.is_empty() => {
                    clean.push(path.display().to_string());
                    continue;
                }
                Ok(mission) => mission.warnings,
                Err(d) => d,
            };
            for d in &diags {
                codes_seen.insert(d.code);
            }
            // A file named after a code (`e0302_...`) must report that code first: the first
            // error (or, for a warning's file, the first warning) is the cause.
            let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
            let named = stem.get(..5).filter(|c| {
                c.starts_with(['e', 'w']) && c[1..].bytes().all(|b| b.is_ascii_digit())
            });
            if let Some(named) = named {
                let warning = named.starts_with('w');
                let first = diags
                    .iter()
                    .find(|d| d.is_error() != warning)
                    .map(|d| d.code.to_ascii_lowercase());
                if first.as_deref() != Some(named) {
                    wrong_first.push(format!("{stem}: first {first:?}"));
                }
            }
            // Control bytes (the binary test file) are shown escaped so snapshots stay text.
            let source: String = String::from_utf8_lossy(&std::fs::read(path).unwrap_or_default())
                .chars()
                .map(|c| {
                    if c.is_control() && c != '\n' {
                        format!("\\x{:02x}", c as u32)
                    } else {
                        c.to_string()
                    }
                })
                .collect();
            let rendered = session.render(&diags);
            let name = path
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("unnamed")
                .to_string();
            insta::assert_snapshot!(name, format!("{source}\n---\n{rendered}"));
        }
    });
    assert!(
        wrong_first.is_empty(),
        "these ui files do not report the code they are named after first: {wrong_first:?}"
    );
    assert!(
        clean.is_empty(),
        "these ui files check clean, but every ui file must give a diagnostic: {clean:?}"
    );
    // E0907 (file too large) is covered by tests/hostile.rs.
    // Codes from E1000 on are the lowering's, the transcription's and the solver's, not
    // the checker's (tests/explain.rs covers their examples).
    let missing: Vec<&str> = ocp::error_codes()
        .filter(|c| c[1..] < *"1000")
        .filter(|c| !codes_seen.contains(c) && *c != "E0907")
        .collect();
    assert!(missing.is_empty(), "codes without a ui test: {missing:?}");
}
