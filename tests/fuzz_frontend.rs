//! Fuzzing the front end and compilation: parse → check → lower → tape. Every `.ocp` file of
//! `models/`, `stdlib/` and `tests/ui/` seeds mutations (byte and token deletion, duplication,
//! splicing between files, numbers replaced by `1e999`, `nan`, huge integers, `-0`, nothing,
//! deep nesting, swapped tokens, a unit bracket's contents replaced); each mutant is checked and, when it checks, every model is lowered to its
//! right-hand-side tape and the whole mission is assembled (every phase point tape and the
//! mission tape compiled). Nothing may panic, and every failure must be a diagnostic with an
//! error code and a primary span inside its file.
//!
//! CI runs a bounded proptest suite (`OCP_FUZZ_CASES`, default 48 cases) and 300 cases of
//! `fuzz_long`, which keeps going after a crash and saves every crashing input; with more
//! cases it is the long local run:
//!
//! ```text
//! OCP_FUZZ_LONG_CASES=100000000 OCP_FUZZ_SECONDS=3600 OCP_FUZZ_SEED=1 OCP_FUZZ_OUT=target/fuzz \
//!     nice cargo test --release --test fuzz_frontend -- fuzz_long
//! ```
//!
//! It writes `crash-<n>.ocp`, `failure-<n>.ocp` (an unlocated diagnostic) and `slow-<n>.ocp`
//! (cases over 10 s) into `OCP_FUZZ_OUT` and a progress line to `OCP_FUZZ_OUT/progress.txt`
//! every 1000 cases; it stops after `OCP_FUZZ_LONG_CASES` cases or `OCP_FUZZ_SECONDS` seconds. A crash found there becomes
//! a `tests/ui/` case once fixed.

use ocp::diag::{Diagnostic, SourceMap};
use ocp::world::StdlibSource;
use ocp::{FsWorld, Session};
use proptest::prelude::*;
use proptest::test_runner::{RngAlgorithm, TestRng};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn base() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A session over the stdlib of this checkout.
fn session() -> Session {
    Session::new(FsWorld::new(StdlibSource::Dir(base().join("stdlib"))))
}

/// The builtins, shared by every case: the coast field is decoded once.
fn library() -> &'static ocp::builtins::BuiltinLibrary {
    static SESSION: OnceLock<Session> = OnceLock::new();
    SESSION.get_or_init(session).library()
}

/// Every `.ocp` file under the seed folders (recursively), sorted by path.
fn corpus() -> &'static [(PathBuf, String)] {
    static CORPUS: OnceLock<Vec<(PathBuf, String)>> = OnceLock::new();
    CORPUS.get_or_init(|| {
        fn walk(dir: &Path, out: &mut Vec<(PathBuf, String)>) {
            let Ok(rd) = std::fs::read_dir(dir) else {
                return;
            };
            for p in rd.filter_map(|e| e.ok()).map(|e| e.path()) {
                if p.is_dir() {
                    walk(&p, out);
                } else if p.extension().is_some_and(|x| x == "ocp") {
                    // Non-UTF-8 seeds (tests/ui/e0903) enter as their lossy text.
                    let bytes = std::fs::read(&p).unwrap_or_default();
                    out.push((p, String::from_utf8_lossy(&bytes).into_owned()));
                }
            }
        }
        let mut out = Vec::new();
        for dir in ["models", "stdlib", "tests/ui"] {
            walk(&base().join(dir), &mut out);
        }
        out.sort();
        out
    })
}

/// Byte ranges of tokens: identifiers, numbers and single punctuation characters.
fn tokens(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c.is_ascii_alphanumeric() || c == b'_' {
            let s = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_' || b[i] == b'.') {
                i += 1;
            }
            out.push((s, i));
        } else {
            if !c.is_ascii_whitespace() && c.is_ascii() {
                out.push((i, i + 1));
            }
            i += 1;
        }
    }
    out
}

/// Byte ranges of numeric literals (a digit run with an optional fraction and exponent).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if !starts {
            i += 1;
            continue;
        }
        let s = i;
        while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
            i += 1;
        }
        if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
            let mut j = i + 1;
            if j < b.len() && (b[j] == b'-' || b[j] == b'+') {
                j += 1;
            }
            if j < b.len() && b[j].is_ascii_digit() {
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                i = j;
            }
        }
        out.push((s, i));
    }
    out
}

/// Replacements for a numeric literal.
const NUMBERS: &[&str] = &[
    "1e999",
    "-1e999",
    "1e-999",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "99999999999999999999999999999999",
    "18446744073709551616",
    "4294967297",
    "-0",
    "-0.0",
    "0",
    "0.0",
    "",
    "1e308",
    "2.2250738585072014e-308",
    "5e-324",
    "1.7976931348623157e308",
    "1e400 - 1e400",
    "(0/0)",
    "1/0",
    "-(-0)",
];

/// Units put into unit brackets: right ones in the wrong place, a dimensionless one, an
/// unknown one.
const UNITS: &[&str] = &[
    "m", "s", "kg", "km", "N", "deg", "m/s", "kg/s", "1", "W/m^2", "furlong",
];

fn floor_char(text: &str, mut i: usize) -> usize {
    i = i.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// A random range of `text` of at most `max` bytes, on character boundaries.
fn range(rng: &mut TestRng, text: &str, max: usize) -> (usize, usize) {
    if text.is_empty() {
        return (0, 0);
    }
    let s = floor_char(text, rng.random_range(0..text.len()));
    let e = floor_char(text, s + rng.random_range(0..=max));
    (s, e.max(s))
}

/// One mutant: a seed file's path (imports resolve beside it) and the mutated text.
fn mutant(rng: &mut TestRng) -> (PathBuf, String) {
    let corpus = corpus();
    // Half the mutants start from a mission or library that checks, so that they reach the
    // tapes more often than mutants of the malformed corpus do.
    let valid: Vec<&(PathBuf, String)> = corpus
        .iter()
        .filter(|(p, _)| !p.starts_with(base().join("tests/ui")))
        .collect();
    let (path, text) = if rng.random_range(0u8..2) == 0 && !valid.is_empty() {
        valid[rng.random_range(0..valid.len())]
    } else {
        &corpus[rng.random_range(0..corpus.len())]
    };
    let mut text = text.clone();
    // One to three mutations stacked.
    for _ in 0..rng.random_range(1..=3) {
        text = mutate_once(rng, &text);
    }
    (path.clone(), text)
}

fn mutate_once(rng: &mut TestRng, text: &str) -> String {
    let toks = tokens(text);
    let pick_token = |rng: &mut TestRng| -> Option<(usize, usize)> {
        (!toks.is_empty()).then(|| toks[rng.random_range(0..toks.len())])
    };
    match rng.random_range(0u8..11) {
        // Delete a byte range.
        0 => {
            let (s, e) = range(rng, text, 16);
            format!("{}{}", &text[..s], &text[e..])
        }
        // Delete one token.
        1 => match pick_token(rng) {
            Some((s, e)) => format!("{}{}", &text[..s], &text[e..]),
            None => text.to_string(),
        },
        // Duplicate one token.
        2 => match pick_token(rng) {
            Some((s, e)) => format!("{}{}{}", &text[..e], &text[s..e], &text[e..]),
            None => text.to_string(),
        },
        // Duplicate a byte range (lines, blocks).
        3 => {
            let (s, e) = range(rng, text, 400);
            format!("{}{}{}", &text[..e], &text[s..e], &text[e..])
        }
        // Splice a range of another file in.
        4 | 5 => {
            let corpus = corpus();
            let (_, other) = &corpus[rng.random_range(0..corpus.len())];
            let (s, e) = range(rng, other, 600);
            let at = if text.is_empty() {
                0
            } else {
                floor_char(text, rng.random_range(0..=text.len()))
            };
            format!("{}{}{}", &text[..at], &other[s..e], &text[at..])
        }
        // Replace a number.
        6 | 7 => {
            let nums = numbers(text);
            if nums.is_empty() {
                return text.to_string();
            }
            let (s, e) = nums[rng.random_range(0..nums.len())];
            let with = NUMBERS[rng.random_range(0..NUMBERS.len())];
            format!("{}{}{}", &text[..s], with, &text[e..])
        }
        // Deep nesting around a token: parentheses, prefix minus or a power chain.
        8 => match pick_token(rng) {
            Some((s, e)) => {
                let depth = rng.random_range(1..400);
                let token = &text[s..e];
                let nested = match rng.random_range(0u8..3) {
                    0 => format!("{}{token}{}", "(".repeat(depth), ")".repeat(depth)),
                    1 => format!("{}{token}", "-".repeat(depth)),
                    _ => format!("{token}{}", "^1".repeat(depth)),
                };
                format!("{}{nested}{}", &text[..s], &text[e..])
            }
            None => text.to_string(),
        },
        // Replace the contents of one unit bracket (wrong, unknown or dimensionless units).
        9 => {
            let brackets: Vec<usize> = text.match_indices('[').map(|(i, _)| i).collect();
            if brackets.is_empty() {
                return text.to_string();
            }
            let s = brackets[rng.random_range(0..brackets.len())] + 1;
            let Some(len) = text[s..].find(']') else {
                return text.to_string();
            };
            let unit = UNITS[rng.random_range(0..UNITS.len())];
            format!("{}{unit}{}", &text[..s], &text[s + len..])
        }
        // Swap two tokens.
        _ => {
            let (Some(mut x), Some(mut y)) = (pick_token(rng), pick_token(rng)) else {
                return text.to_string();
            };
            if x.0 > y.0 {
                std::mem::swap(&mut x, &mut y);
            }
            if x.1 > y.0 {
                return text.to_string();
            }
            format!(
                "{}{}{}{}{}",
                &text[..x.0],
                &text[y.0..y.1],
                &text[x.1..y.0],
                &text[x.0..x.1],
                &text[y.1..]
            )
        }
    }
}

/// Diagnostics about a whole file, which name it in the message and have no span.
const WHOLE_FILE_CODES: &[&str] = &["E0901", "E0902", "E0903", "E0907"];

/// Why a mutant failed the test: a diagnostic that is not located, or a bad span.
fn check_diagnostics(sources: &SourceMap, diags: &[Diagnostic]) -> Result<(), String> {
    if diags.is_empty() {
        return Err("an error result with no diagnostic".into());
    }
    for d in diags.iter().filter(|d| d.is_error()) {
        if !(d.code.starts_with('E') && d.code.len() == 5) {
            return Err(format!("code `{}`: {}", d.code, d.message));
        }
        if d.message.trim().is_empty() {
            return Err(format!("{}: empty message", d.code));
        }
        let Some(span) = d.primary_span().filter(|s| !s.is_dummy()) else {
            // Whole-file errors (empty, binary, not UTF-8, too large) name the file instead.
            if WHOLE_FILE_CODES.contains(&d.code) {
                continue;
            }
            return Err(format!("{} without a span: {}", d.code, d.message));
        };
        let Some(file) = sources.get(span.file) else {
            return Err(format!("{}: span in an unknown file", d.code));
        };
        let r = span.range();
        if r.start > r.end
            || r.end > file.text.len()
            || !file.text.is_char_boundary(r.start)
            || !file.text.is_char_boundary(r.end)
        {
            return Err(format!(
                "{}: span {r:?} outside its file of {} bytes",
                d.code,
                file.text.len()
            ));
        }
    }
    Ok(())
}

/// The whole front end on one text: check, then lower every model and assemble the mission.
/// `Ok(true)` when the text checked (and so reached the tapes).
fn run_front_end(path: &Path, text: &str) -> Result<bool, String> {
    let mut session = session();
    let program = match session.check_source(path, text) {
        Ok(m) => m.program,
        Err(diags) => return check_diagnostics(session.sources(), &diags).map(|()| false),
    };
    let sources = session.sources();
    let library = library();
    for model in 0..program.models.len() {
        if let Err(d) = ocp::lower::lower_model_rhs(&program, model, library) {
            check_diagnostics(sources, &[d])?;
        }
    }
    if !program.phases.is_empty() {
        let options = ocp::transcribe::TranscribeOptions::default();
        if let Err(d) = ocp::transcribe::assemble(&program, library, &options) {
            check_diagnostics(sources, &[d])?;
        }
    }
    Ok(true)
}

fn env_number(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: env_number("OCP_FUZZ_CASES", 48) as u32,
        max_shrink_iters: 64,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]
    #[test]
    fn mutants_never_panic_and_every_failure_is_a_located_diagnostic(seed in any::<[u8; 32]>()) {
        let mut rng = TestRng::from_seed(RngAlgorithm::ChaCha, &seed);
        let (path, text) = mutant(&mut rng);
        let outcome = run_front_end(&path, &text);
        prop_assert!(outcome.is_ok(), "{}: {}\n--- mutant ---\n{text}", path.display(), outcome.unwrap_err());
    }
}

#[test]
fn the_seed_corpus_is_read() {
    let corpus = corpus();
    assert!(corpus
        .iter()
        .any(|(p, _)| p.ends_with("models/ariane5/case1.ocp")));
    assert!(corpus.iter().any(|(p, _)| p.ends_with("stdlib/orbit.ocp")));
    assert!(
        corpus
            .iter()
            .filter(|(p, _)| p.starts_with(base().join("tests/ui")))
            .count()
            >= 40
    );
    // The unmutated seeds run through the whole front end as well.
    for (path, text) in corpus {
        if let Err(e) = run_front_end(path, text) {
            panic!("{}: {e}", path.display());
        }
    }
}

/// The valid seeds (every mission under `models/`, every library under `stdlib/`) check
/// without a diagnostic: mutants of them start from a mission that works.
#[test]
fn the_valid_seeds_check_clean() {
    let valid: Vec<_> = corpus()
        .iter()
        .filter(|(p, _)| !p.starts_with(base().join("tests/ui")))
        .collect();
    assert!(valid.len() >= 20, "models/ and stdlib/ hold the missions");
    for (path, text) in valid {
        let mut session = session();
        if let Err(d) = session.check_source(path, text) {
            panic!("{}:\n{}", path.display(), session.render(&d));
        }
    }
}

/// The collecting run (see the module doc): every crash is saved, the run goes on. CI runs
/// 300 cases; `OCP_FUZZ_LONG_CASES` and `OCP_FUZZ_SECONDS` make it the long local run.
#[test]
fn fuzz_long() {
    let cases = env_number("OCP_FUZZ_LONG_CASES", 300);
    let seed = env_number("OCP_FUZZ_SEED", 1);
    let seconds_limit = env_number("OCP_FUZZ_SECONDS", u64::MAX) as f64;
    let out = PathBuf::from(std::env::var("OCP_FUZZ_OUT").unwrap_or_else(|_| "target/fuzz".into()));
    std::fs::create_dir_all(&out).expect("fuzz output folder");
    let mut seed_bytes = [0u8; 32];
    seed_bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let mut rng = TestRng::from_seed(RngAlgorithm::ChaCha, &seed_bytes);
    // Panics are counted, not printed as they happen.
    std::panic::set_hook(Box::new(|_| {}));
    let started = std::time::Instant::now();
    let (mut crashes, mut failures, mut slow, mut checked) = (0usize, 0usize, 0usize, 0usize);
    for case in 0..cases {
        if started.elapsed().as_secs_f64() >= seconds_limit {
            break;
        }
        let (path, text) = mutant(&mut rng);
        let t = std::time::Instant::now();
        let outcome = std::panic::catch_unwind(|| run_front_end(&path, &text));
        let seconds = t.elapsed().as_secs_f64();
        let header = format!("// seed file: {}\n", path.display());
        match outcome {
            Ok(Ok(ok)) => checked += usize::from(ok),
            Ok(Err(why)) => {
                failures += 1;
                let _ = std::fs::write(
                    out.join(format!("failure-{case}.ocp")),
                    format!("{header}// {why}\n{text}"),
                );
            }
            Err(panic) => {
                crashes += 1;
                let why = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                let _ = std::fs::write(
                    out.join(format!("crash-{case}.ocp")),
                    format!("{header}// panic: {why}\n{text}"),
                );
            }
        }
        if seconds > 10.0 {
            slow += 1;
            let _ = std::fs::write(
                out.join(format!("slow-{case}.ocp")),
                format!("{header}// {seconds:.1} s\n{text}"),
            );
        }
        if (case + 1) % 1000 == 0 || case + 1 == cases {
            let line = format!(
                "{} cases ({checked} checked and compiled), {crashes} crashes, {failures} \
                 unlocated failures, {slow} slow, {:.0} s\n",
                case + 1,
                started.elapsed().as_secs_f64()
            );
            let _ = std::fs::write(out.join("progress.txt"), &line);
        }
    }
    let _ = std::panic::take_hook();
    assert_eq!((crashes, failures), (0, 0), "see {}", out.display());
}
