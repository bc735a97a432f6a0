//! House rules checked mechanically: every source file opens with a `//!` module doc, no test
//! is ignored or expects a panic, modules import only what the layer table allows (the binary
//! only the public API), no function is longer than the limit, and nothing points outside the
//! repository.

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

/// Which module of the library may import which: the layers of docs/architecture.md, lowest
/// first. A module may import only what its row names (`crate::x` outside comments and test
/// modules); a module of `src/` without a row fails, so a new module is placed on purpose.
const IMPORTS: &[(&str, &[&str])] = &[
    ("diag", &[]),
    ("settings", &[]),
    ("world", &[]),
    ("report", &[]),
    ("syntax", &["diag"]),
    ("ir", &["diag"]),
    ("nlp", &["diag"]),
    ("integrate", &["diag"]),
    ("tape", &["diag"]),
    ("builtins", &["tape"]),
    ("sqp", &["diag", "nlp", "settings"]),
    ("check", &["diag", "ir", "settings", "syntax", "world"]),
    ("lower", &["builtins", "diag", "ir", "tape"]),
    (
        "transcribe",
        &[
            "builtins",
            "diag",
            "integrate",
            "ir",
            "lower",
            "nlp",
            "tape",
        ],
    ),
    (
        "solve",
        &[
            "builtins",
            "diag",
            "ir",
            "lower",
            "nlp",
            "report",
            "settings",
            "sqp",
            "tape",
            "transcribe",
        ],
    ),
    (
        "session",
        &[
            "builtins",
            "check",
            "diag",
            "ir",
            "lower",
            "nlp",
            "report",
            "solve",
            "transcribe",
            "world",
        ],
    ),
];

/// The public API the binary (`src/main.rs`, `src/cli/`) may use: the front door, not the
/// stages.
const BINARY_USES: &[&str] = &["diag", "report", "session", "sqp"];

/// The top-level module a file of `src/` belongs to (`src/check/expr.rs` → `check`).
fn module_of(path: &Path) -> Option<String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let rel = path.strip_prefix(&src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    Some(first.trim_end_matches(".rs").to_string())
}

/// The lines of a source file that are code outside its test module: comments dropped,
/// everything from the first `#[cfg(test)]` on left out (test modules close the files here).
fn code_lines(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if trimmed.starts_with("#[cfg(test)]") {
            break;
        }
        if trimmed.starts_with("//") {
            continue;
        }
        out.push((i + 1, line.split(" // ").next().unwrap_or("").to_string()));
    }
    out
}

/// The module names after `prefix` on a line (`crate::check::x` → `check`).
fn imported(line: &str, prefix: &str) -> Vec<String> {
    line.match_indices(prefix)
        .map(|(at, _)| {
            line[at + prefix.len()..]
                .chars()
                .take_while(|c| c.is_ascii_lowercase() || *c == '_')
                .collect()
        })
        .filter(|m: &String| !m.is_empty())
        .collect()
}

#[test]
fn imports_follow_the_layer_table() {
    let mut found = Vec::new();
    let mut unplaced = Vec::new();
    for path in project_files(&["src"]) {
        let Some(module) = module_of(&path) else {
            continue;
        };
        let text = fs::read_to_string(&path).unwrap_or_default();
        if module == "main" || module == "cli" {
            for (n, line) in code_lines(&text) {
                for m in imported(&line, "ocp::") {
                    if m.chars().next().is_some_and(|c| c.is_ascii_lowercase())
                        && !BINARY_USES.contains(&m.as_str())
                        && !is_root_item(&m)
                    {
                        found.push(format!("{}:{n}: the binary uses ocp::{m}", path.display()));
                    }
                }
            }
            continue;
        }
        if module == "lib" || module == "bin" {
            continue;
        }
        let Some((_, allowed)) = IMPORTS.iter().find(|(m, _)| *m == module) else {
            unplaced.push(module);
            continue;
        };
        for (n, line) in code_lines(&text) {
            for m in imported(&line, "crate::") {
                if m != module && !allowed.contains(&m.as_str()) {
                    found.push(format!("{}:{n}: {module} imports {m}", path.display()));
                }
            }
        }
    }
    unplaced.sort();
    unplaced.dedup();
    assert!(
        unplaced.is_empty(),
        "modules without a row in IMPORTS (place them in a layer): {unplaced:?}"
    );
    assert!(
        found.is_empty(),
        "imports against the layer table: {found:#?}"
    );
}

/// Functions re-exported at the crate root that the binary may call (`ocp::explain`).
fn is_root_item(name: &str) -> bool {
    ["explain", "error_codes"].contains(&name)
}

/// The longest a non-test function of `src/` may be, in lines: past it a function does
/// several things and is split into named steps.
const MAX_FUNCTION_LINES: usize = 150;

/// Every function of a source file outside its test module with its first line and length,
/// by brace matching (strings and comments blanked first).
fn function_lengths(text: &str) -> Vec<(usize, String, usize)> {
    let lines: Vec<String> = text
        .lines()
        .take_while(|l| !l.trim_start().starts_with("#[cfg(test)]"))
        .map(blank_strings_and_comments)
        .collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let Some(name) = function_name(&lines[i]) else {
            i += 1;
            continue;
        };
        let (mut depth, mut opened, mut j) = (0i64, false, i);
        while j < lines.len() {
            for c in lines[j].chars() {
                match c {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    _ => {}
                }
            }
            if (opened && depth <= 0) || (!opened && lines[j].trim_end().ends_with(';')) {
                break;
            }
            j += 1;
        }
        if opened {
            out.push((i + 1, name, j - i + 1));
            i = j + 1;
        } else {
            i += 1;
        }
    }
    out
}

/// The name of the function a line declares, if it does.
fn function_name(line: &str) -> Option<String> {
    let mut words = line.split_whitespace().peekable();
    while let Some(w) = words.peek() {
        if w.starts_with("pub") || ["const", "unsafe", "async", "extern"].contains(w) {
            words.next();
        } else {
            break;
        }
    }
    (words.next()? == "fn").then_some(())?;
    let name: String = words
        .next()?
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    (!name.is_empty()).then_some(name)
}

/// A line with its string and character literals emptied and its `//` comment cut, so that
/// braces inside them do not count.
fn blank_strings_and_comments(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut chars = line.chars().peekable();
    let mut in_string = false;
    while let Some(c) = chars.next() {
        if in_string {
            match c {
                '\\' => {
                    chars.next();
                }
                '"' => {
                    in_string = false;
                    out.push('"');
                }
                _ => {}
            }
            continue;
        }
        match c {
            '"' => {
                in_string = true;
                out.push('"');
            }
            '\'' => {
                // A char literal ('{', '\n') is blanked; a lifetime ('a) is kept.
                let rest: String = chars.clone().take(3).collect();
                if let Some(escaped) = rest.strip_prefix('\\') {
                    if let Some(end) = escaped.find('\'') {
                        for _ in 0..end + 2 {
                            chars.next();
                        }
                    }
                } else if rest.chars().nth(1) == Some('\'') {
                    chars.next();
                    chars.next();
                }
                out.push('\'');
            }
            '/' if chars.peek() == Some(&'/') => break,
            _ => out.push(c),
        }
    }
    out
}

#[test]
fn no_function_is_longer_than_the_limit() {
    let mut long = Vec::new();
    for path in project_files(&["src"]) {
        let text = fs::read_to_string(&path).unwrap_or_default();
        for (line, name, length) in function_lengths(&text) {
            if length > MAX_FUNCTION_LINES {
                long.push(format!(
                    "{}:{line}: {name} ({length} lines)",
                    path.display()
                ));
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions longer than {MAX_FUNCTION_LINES} lines (split them into named steps): {long:#?}"
    );
}

#[test]
fn the_function_length_count_sees_nested_braces_strings_and_chars() {
    let text =
        "fn a() {\n    let s = \"}}\";\n    let c = '{';\n    if x { y } // }\n}\nfn b() {}\n";
    assert_eq!(
        function_lengths(text),
        vec![(1, "a".to_string(), 5), (6, "b".to_string(), 1)]
    );
}

/// Every text file git would ship (sources, stdlib, models, docs, benches, scripts).
fn text_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
            // The peer bench's virtual environment and logs are git-ignored, not shipped.
            if name.starts_with('.') || ["target", "results", "venv", "logs"].contains(&name) {
                continue;
            }
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| {
                ["rs", "md", "ocp", "py", "sh", "toml", "pest"].contains(&e.to_str().unwrap_or(""))
            }) {
                out.push(path);
            }
        }
    }
    for d in [
        "src", "tests", "benches", "docs", "models", "stdlib", "grammar",
    ] {
        walk(&root.join(d), &mut out);
    }
    for f in ["README.md", "Cargo.toml"] {
        out.push(root.join(f));
    }
    out.sort();
    out
}

/// The repository stands alone: no absolute path of the machine it was written on, and no
/// file of the folders beside it (a clone has neither); sources are cited, and the facts
/// relied on are in docs/sources.md.
#[test]
fn no_paths_outside_the_repository() {
    // Spelled in pieces so that this file does not match itself.
    let banned = [
        concat!("/wo", "rk/"),
        concat!("../sh", "ared"),
        concat!("/ho", "me/"),
        concat!("shared/ref", "erence"),
        concat!("shared/pe", "ers"),
    ];
    let mut found = Vec::new();
    for path in text_files() {
        let text = fs::read_to_string(&path).unwrap_or_default();
        for (i, line) in text.lines().enumerate() {
            if banned.iter().any(|b| line.contains(b)) {
                found.push(format!("{}:{}", path.display(), i + 1));
            }
        }
    }
    assert!(found.is_empty(), "paths outside the repository: {found:#?}");
}
