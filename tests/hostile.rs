//! Hostile inputs: deep nesting, very long expressions, empty, binary, non-UTF-8, missing,
//! directory and oversized inputs all end in a clear diagnostic, never a crash; a copy of a
//! mission under another name checks exactly like the original.

use ocp::world::StdlibSource;
use ocp::{FsWorld, Program, Session};
use std::path::{Path, PathBuf};

/// A session over the stdlib of this checkout.
fn session() -> Session {
    let stdlib = Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib");
    Session::new(FsWorld::new(StdlibSource::Dir(stdlib)))
}

fn check_text(text: &str) -> Result<Program, Vec<ocp::diag::Diagnostic>> {
    session()
        .check_source(Path::new("hostile.ocp"), text)
        .map(|m| m.program)
}

fn check_file(path: &Path) -> Result<Program, Vec<ocp::diag::Diagnostic>> {
    session().check(path).map(|m| m.program)
}

fn codes(text: &str) -> Vec<&'static str> {
    match check_text(text) {
        Ok(_) => Vec::new(),
        Err(d) => d.iter().map(|d| d.code).collect(),
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ocp-hostile-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn hundred_thousand_parentheses_are_nested_too_deeply() {
    let text = format!(
        "const x = {}1{}\n",
        "(".repeat(100_000),
        ")".repeat(100_000)
    );
    let diags = check_text(&text).expect_err("too deep");
    assert_eq!(diags.len(), 1);
    assert_eq!(diags[0].code, "E0906");
    assert!(diags[0].message.contains("nested too deeply"));
    assert!(diags[0].primary_span().is_some());
}

#[test]
fn long_prefix_and_power_chains_are_nested_too_deeply() {
    assert_eq!(
        codes(&format!("const x = {}1\n", "- ".repeat(100_000))),
        vec!["E0906"]
    );
    assert_eq!(
        codes(&format!("const x = 1{}\n", " ^ 1".repeat(100_000))),
        vec!["E0906"]
    );
    assert_eq!(
        codes(&format!(
            "const x = {}1{}\n",
            "if 1 > 0 then ".repeat(50_000),
            " else 0".repeat(50_000)
        )),
        vec!["E0906"]
    );
}

#[test]
fn nesting_just_under_the_limit_checks() {
    let depth = ocp::MAX_NESTING - 2;
    let text = format!("const x = {}1{}\n", "(".repeat(depth), ")".repeat(depth));
    let program = check_text(&text).expect("checks");
    assert_eq!(program.consts[0].value, 1.0);
}

#[test]
fn a_200_000_term_sum_checks_and_folds() {
    let mut text = String::from("const x = 1");
    for _ in 1..200_000 {
        text.push_str(" + 1");
    }
    text.push_str("\nconst y = 2 [m]");
    for _ in 1..200_000 {
        text.push_str(" * 1");
    }
    text.push('\n');
    let program = check_text(&text).expect("checks");
    assert_eq!(program.consts[0].value, 200_000.0);
    assert_eq!(program.consts[1].value, 2.0);
    assert_eq!(program.consts[1].dim, ocp::ir::Dim::LENGTH);
}

#[test]
fn a_200_000_term_sum_in_a_model_checks() {
    let mut text = String::from("model m {\n  state x [m]\n  der x = 1 [m/s]");
    for _ in 1..200_000 {
        text.push_str(" + x / 1 [s]");
    }
    text.push_str("\n}\n");
    let program = check_text(&text).expect("checks");
    assert_eq!(program.models[0].ders.len(), 1);
}

#[test]
fn empty_binary_and_non_utf8_files() {
    let dir = temp_dir("files");
    let cases: [(&str, &[u8], &str); 4] = [
        ("empty.ocp", b"", "E0901"),
        ("blank.ocp", b"  \n\n ", "E0901"),
        ("binary.ocp", b"\x7fELF\x00\x00\x01", "E0902"),
        ("latin1.ocp", b"const caf\xe9 = 1\n", "E0903"),
    ];
    for (name, bytes, code) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).expect("write");
        let diags = check_file(&path).expect_err(name);
        assert_eq!(
            diags.iter().map(|d| d.code).collect::<Vec<_>>(),
            vec![code],
            "{name}"
        );
        assert!(diags[0].message.contains(&path.display().to_string()));
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn missing_file_directory_and_oversized_file() {
    let dir = temp_dir("paths");
    let missing = check_file(&dir.join("nope.ocp")).expect_err("missing");
    assert_eq!(missing[0].code, "E0904");
    let directory = check_file(&dir).expect_err("directory");
    assert_eq!(directory[0].code, "E0905");
    let big = dir.join("big.ocp");
    let line = "// padding padding padding padding padding padding padding padding padding\n";
    let text = line.repeat((17 * 1024 * 1024) / line.len());
    std::fs::write(&big, text).expect("write");
    let large = check_file(&big).expect_err("too large");
    assert_eq!(large[0].code, "E0907");
    std::fs::remove_dir_all(&dir).ok();
}

/// Every mission in models/ checks identically when copied under another name beside it.
#[test]
fn a_copy_under_another_name_checks_the_same() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let mut missions = Vec::new();
    for group in std::fs::read_dir(&root).expect("models/ exists") {
        let group = group.expect("entry").path();
        if let Ok(rd) = std::fs::read_dir(&group) {
            for f in rd.filter_map(|e| e.ok()).map(|e| e.path()) {
                if f.extension().is_some_and(|x| x == "ocp") {
                    missions.push(f);
                }
            }
        }
    }
    assert!(!missions.is_empty());
    for original in missions {
        let text = std::fs::read_to_string(&original).expect("read");
        // Same folder, so relative imports and CSV files resolve the same way.
        let copy = original.with_file_name(format!(
            "zz_copy_{}_{}",
            std::process::id(),
            original.file_name().and_then(|n| n.to_str()).unwrap_or("x")
        ));
        std::fs::write(&copy, &text).expect("write copy");
        let a = check_file(&original);
        let b = check_file(&copy);
        std::fs::remove_file(&copy).ok();
        match (a, b) {
            (Ok(pa), Ok(pb)) => assert_eq!(pa, pb, "{}", original.display()),
            (Err(da), Err(db)) => assert_eq!(da, db, "{}", original.display()),
            _ => panic!("{} and its copy check differently", original.display()),
        }
    }
}

/// Negative zero is zero: a `-0` bound, start time or constant folds to +0, so no sign of
/// zero reaches the NLP or the solution files.
#[test]
fn negative_zero_is_zero() {
    let text = "const z = -0 [m]\nconst w = -0.0 * 5\nmodel m {\n  state x [m] in [-0, 1]\n  control u in [-0, 1]\n  der x = u * 1 [m/s]\n}\nphase p: m {\n  start = -0 [s]\n  end = 1 [s]\n  initial { x = -0 [m] }\n}\nminimize p.end.x\n";
    let program = check_text(text).expect("-0 checks");
    for c in &program.consts {
        assert!(
            c.value == 0.0 && c.value.is_sign_positive(),
            "{}: {}",
            c.name,
            c.value
        );
    }
    let env = ocp::ir::EvalEnv::default();
    let bounds = program.models[0].states[0].bounds.as_ref().expect("bounds");
    let lower = ocp::ir::eval_const(&program, &bounds.lower, &env).expect("constant");
    assert!(lower == 0.0 && lower.is_sign_positive(), "{lower}");
    let Some(ocp::ir::TimeSpec::Fixed(start)) = &program.phases[0].start else {
        panic!("fixed start");
    };
    let start = ocp::ir::eval_const(&program, start, &env).expect("constant");
    assert!(start == 0.0 && start.is_sign_positive(), "{start}");
}
