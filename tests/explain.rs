//! `ocp explain`: every code the program can emit has an explanation with a wrong and a fixed
//! example; each checker-level wrong example gives its code when checked and its fixed example
//! checks; the transcription's examples give their codes when simulated.

use ocp::world::StdlibSource;
use ocp::{FsWorld, Session, SimulateError};
use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Every `"E0000"` / `"W0000"` literal of `src/` outside test modules and the explanation
/// table itself.
fn emitted_codes() -> BTreeSet<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    let mut codes = BTreeSet::new();
    for path in files {
        if path.components().any(|c| c.as_os_str() == "explain") {
            continue;
        }
        let text = fs::read_to_string(&path).unwrap_or_default();
        let code_part = text.split("#[cfg(test)]").next().unwrap_or("");
        let bytes = code_part.as_bytes();
        for (i, _) in code_part.match_indices('"') {
            let lit = bytes.get(i + 1..i + 7);
            if let Some(l) = lit {
                if (l[0] == b'E' || l[0] == b'W')
                    && l[1..5].iter().all(u8::is_ascii_digit)
                    && l[5] == b'"'
                {
                    codes.insert(String::from_utf8_lossy(&l[..5]).into_owned());
                }
            }
        }
    }
    codes
}

#[test]
fn every_emitted_code_has_an_explanation_with_examples() {
    let emitted = emitted_codes();
    assert!(emitted.len() > 80, "found only {} codes", emitted.len());
    let known: BTreeSet<String> = ocp::error_codes().map(str::to_string).collect();
    let missing: Vec<&String> = emitted.difference(&known).collect();
    assert!(
        missing.is_empty(),
        "codes without `ocp explain`: {missing:?}"
    );
    for code in &known {
        let text = ocp::explain(code).unwrap_or_default();
        assert!(
            text.contains("\nWrong:\n") && text.contains("\nFixed:\n"),
            "{code}"
        );
        let (wrong, fixed) = ocp::error_examples(code).unwrap_or_default();
        assert!(!fixed.trim().is_empty(), "{code} has no fixed example");
        assert!(
            code == "E0901" || !wrong.trim().is_empty(),
            "{code}: no wrong example"
        );
        assert_ne!(wrong, fixed, "{code}");
    }
}

/// A folder with the files the examples name, and `example.ocp` holding `text`.
fn example_dir(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ocp-explain-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    let lib = dir.join("lib");
    fs::create_dir_all(&lib).expect("temp folder");
    for f in [dir.join("vehicle.ocp"), lib.join("vehicle.ocp")] {
        fs::write(f, "const isp = 300 [s]\n").expect("write");
    }
    fs::write(
        dir.join("parts.ocp"),
        "param payload [kg] in [0, 5000] guess 1000\n",
    )
    .expect("write");
    fs::write(dir.join("example.ocp"), text).expect("write");
    dir
}

fn session() -> Session {
    let stdlib = Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib");
    Session::new(FsWorld::new(StdlibSource::Dir(stdlib)))
}

/// Codes of the checker whose example cannot be a checked file: invalid UTF-8, a nesting
/// of 201 levels and a 16 MiB file are described, not written out.
const DESCRIBED: &[&str] = &["E0903", "E0906", "E0907"];

#[test]
fn each_wrong_example_gives_its_code_and_each_fixed_one_checks() {
    let mut failures = Vec::new();
    for code in ocp::error_codes() {
        let checker_level = code[1..] < *"1000";
        if !checker_level || DESCRIBED.contains(&code) {
            continue;
        }
        let (wrong, fixed) = ocp::error_examples(code).unwrap_or_default();
        let dir = example_dir(code, wrong);
        let mut s = session();
        // An error must be the first error (the cause); a warning must be among the warnings.
        let (codes, gives) = match s.check(&dir.join("example.ocp")) {
            Ok(m) => {
                let codes: Vec<&str> = m.warnings.iter().map(|d| d.code).collect();
                let gives = code.starts_with('W') && codes.contains(&code);
                (codes, gives)
            }
            Err(d) => {
                let codes: Vec<&str> = d.iter().map(|d| d.code).collect();
                let first_error = d.iter().find(|d| d.is_error()).map(|d| d.code);
                let gives =
                    first_error == Some(code) || (code.starts_with('W') && codes.contains(&code));
                (codes, gives)
            }
        };
        if !gives {
            failures.push(format!("{code}: the wrong example gives {codes:?}"));
        }
        let dir = example_dir(code, fixed);
        let mut s = session();
        match s.check(&dir.join("example.ocp")) {
            Ok(m) if m.warnings.iter().all(|d| d.code != code) => {}
            Ok(m) => failures.push(format!(
                "{code}: the fixed example warns: {}",
                s.render(&m.warnings)
            )),
            Err(d) => failures.push(format!(
                "{code}: the fixed example fails:\n{}",
                s.render(&d)
            )),
        }
        let _ = fs::remove_dir_all(&dir);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Codes of the transcription whose examples are simulated: the wrong one gives the code,
/// the fixed one simulates.
const SIMULATED: &[&str] = &["E1101", "E1102", "E1103", "E1106", "E1110"];

#[test]
fn the_transcription_examples_give_their_codes_when_simulated() {
    let mut failures = Vec::new();
    for &code in SIMULATED {
        let (wrong, fixed) = ocp::error_examples(code).unwrap_or_default();
        for (text, want) in [(wrong, Some(code)), (fixed, None)] {
            let dir = example_dir(code, text);
            let mut s = session();
            let mission = match s.check(&dir.join("example.ocp")) {
                Ok(m) => m,
                Err(d) => {
                    failures.push(format!("{code}: does not check:\n{}", s.render(&d)));
                    continue;
                }
            };
            let got = match s.simulate(&mission) {
                Ok(_) => None,
                Err(SimulateError::Transcription(d) | SimulateError::Simulation(d)) => Some(d.code),
            };
            if got != want {
                failures.push(format!(
                    "{code}: simulating gives {got:?}, expected {want:?}"
                ));
            }
            let _ = fs::remove_dir_all(&dir);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
