//! Property test: mutate the valid missions and libraries (delete a token, swap two
//! identifiers, change a unit) and check that checking never panics and either succeeds or
//! reports diagnostics that are all located (an error code and a primary span).

use ocp::check::{self, CheckOptions, StdlibSource};
use ocp::diag::SourceMap;
use proptest::prelude::*;
use std::path::{Path, PathBuf};

fn options() -> CheckOptions {
    CheckOptions {
        stdlib: StdlibSource::Dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib")),
    }
}

fn corpus() -> Vec<(PathBuf, String)> {
    let base = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    for dir in ["models/classic", "models/ariane5", "stdlib"] {
        let Ok(rd) = std::fs::read_dir(base.join(dir)) else {
            continue;
        };
        for p in rd.filter_map(|e| e.ok()).map(|e| e.path()) {
            if p.extension().is_some_and(|x| x == "ocp") {
                let text = std::fs::read_to_string(&p).expect("readable");
                out.push((p, text));
            }
        }
    }
    out.sort();
    out
}

/// Byte ranges of tokens: identifiers, numbers and single punctuation characters.
fn tokens(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if c.is_ascii_alphanumeric()
            || c == b'_'
            || c == b'.' && b.get(i + 1).is_some_and(u8::is_ascii_digit)
        {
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

fn is_ident(s: &str) -> bool {
    s.chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
}

const UNITS: &[&str] = &[
    "m", "s", "kg", "km", "N", "deg", "m/s", "kg/s", "1", "W/m^2", "furlong",
];

fn mutate(text: &str, kind: u8, a: usize, b: usize, unit: usize) -> String {
    let toks = tokens(text);
    if toks.is_empty() {
        return text.to_string();
    }
    match kind {
        // Delete one token.
        0 => {
            let (s, e) = toks[a % toks.len()];
            format!("{}{}", &text[..s], &text[e..])
        }
        // Swap two identifiers.
        1 => {
            let idents: Vec<(usize, usize)> = toks
                .iter()
                .copied()
                .filter(|(s, e)| is_ident(&text[*s..*e]))
                .collect();
            if idents.len() < 2 {
                return text.to_string();
            }
            let mut x = idents[a % idents.len()];
            let mut y = idents[b % idents.len()];
            if x.0 > y.0 {
                std::mem::swap(&mut x, &mut y);
            }
            if x == y {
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
        // Replace the contents of one unit bracket.
        _ => {
            let brackets: Vec<usize> = text.match_indices('[').map(|(i, _)| i).collect();
            if brackets.is_empty() {
                return text.to_string();
            }
            let s = brackets[a % brackets.len()] + 1;
            let Some(len) = text[s..].find(']') else {
                return text.to_string();
            };
            format!(
                "{}{}{}",
                &text[..s],
                UNITS[unit % UNITS.len()],
                &text[s + len..]
            )
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]
    #[test]
    fn mutated_missions_never_panic_and_errors_are_located(
        file in 0usize..64, kind in 0u8..3, a in 0usize..100_000, b in 0usize..100_000, unit in 0usize..64,
    ) {
        let corpus = corpus();
        prop_assume!(!corpus.is_empty());
        let (path, text) = &corpus[file % corpus.len()];
        let mutated = mutate(text, kind, a, b, unit);
        let mut sources = SourceMap::new();
        // Checked as the same path, so imports and CSV files beside it resolve.
        if let Err(diags) = check::check_source(path, &mutated, &options(), &mut sources) {
            prop_assert!(!diags.is_empty());
            for d in diags.iter().filter(|d| d.is_error()) {
                prop_assert!(d.code.starts_with('E') && d.code.len() == 5, "code {}", d.code);
                let span = d.primary_span();
                prop_assert!(span.is_some_and(|s| !s.is_dummy()), "unlocated: {} {}", d.code, d.message);
                // The span lies inside its file.
                let s = span.unwrap_or_default();
                let file = sources.get(s.file);
                prop_assert!(file.is_some_and(|f| (s.end as usize) <= f.text.len()), "span outside file");
            }
        }
    }
}

#[test]
fn the_unmutated_corpus_checks_clean() {
    let corpus = corpus();
    assert!(corpus.len() >= 9, "models/ and stdlib/ hold the missions");
    for (path, text) in corpus {
        let mut sources = SourceMap::new();
        if let Err(d) = check::check_source(&path, &text, &options(), &mut sources) {
            panic!(
                "{}:\n{}",
                path.display(),
                ocp::diag::render_plain(&sources, &d)
            );
        }
    }
}
