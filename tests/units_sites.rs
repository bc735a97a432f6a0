//! Plain numbers and declared units (issue 19, §1): at every site where the language gives a
//! plain number the declared unit (docs/language.md §1), a mission written in a non-SI unit
//! (km, deg, ft, min, kN, t) must put the SI value into the IR.
//!
//! The list of sites is not written here by hand: it is `ir::UnitSite`, which every call of
//! the checker that applies a unit names. `every_site_has_a_row` reads the enum's variants
//! from `src/ir/mod.rs` and the sites the checker uses from `src/check/`, and fails when one
//! of them has no row in `ROWS` — a new site cannot go untested.

use ocp::ir::{self, eval_const, EvalEnv, Program, UnitSite};
use std::collections::BTreeSet;
use std::f64::consts::PI;
use std::path::Path;

const KM: f64 = 1000.0;
const DEG: f64 = PI / 180.0;
const FT: f64 = 0.3048;
const MIN: f64 = 60.0;
const KN: f64 = 1000.0;
const TONNE: f64 = 1000.0;

/// A mission with one model and phase; `{..}` slots are filled by the rows.
fn mission(model_args: &str, phase_args: &str, phase_body: &str, extra: &str) -> String {
    format!(
        "model craft({model_args}) {{
  state x [km] nominal 3 in [0, 10]
  state m [t] in [0, 50]
  state gamma [deg]
  control alpha [deg] in [-10, 20]
  control thrust [kN] in [0, 5]
  der x = 1 [km/s] * cos(gamma) + 0 [m/s] * alpha
  der m = -thrust / 3000 [m/s]
  der gamma = 0 [deg/s]
}}
phase climb: craft({phase_args}) {{
{phase_body}
}}
{extra}
minimize climb.end.t
"
    )
}

fn plain_mission(phase_body: &str) -> String {
    mission("", "", phase_body, "")
}

const TIMES: &str = "  end in [1, 100] guess 5 [s]";

fn check(text: &str) -> Program {
    let mut session = ocp::Session::from_env();
    match session
        .check_source(Path::new("tests/inline.ocp"), text)
        .map(|m| m.program)
    {
        Ok(p) => p,
        Err(d) => panic!(
            "the mission does not check:\n{}\n{text}",
            session.render(&d)
        ),
    }
}

fn value(program: &Program, e: &ir::Expr) -> f64 {
    eval_const(program, e, &EvalEnv::default()).expect("a constant value")
}

fn time_spec_value(program: &Program, spec: &Option<ir::TimeSpec>, part: &str) -> f64 {
    match (spec, part) {
        (Some(ir::TimeSpec::Fixed(e)), "fixed") => value(program, e),
        (Some(ir::TimeSpec::Bounded { bounds, .. }), "upper") => value(program, &bounds.upper),
        (Some(ir::TimeSpec::Bounded { guess: Some(g), .. }), "guess") => value(program, g),
        (Some(ir::TimeSpec::Free { guess }), "guess") => value(program, guess),
        other => panic!("unexpected time spec {other:?}"),
    }
}

struct Row {
    site: UnitSite,
    /// What the row writes, for messages.
    written: &'static str,
    mission: fn() -> String,
    /// The SI value the IR holds for it.
    si_in_ir: fn(&Program) -> f64,
    expected: f64,
}

const ROWS: &[Row] = &[
    Row {
        site: UnitSite::StateBound,
        written: "state x [km] in [0, 10]",
        mission: || plain_mission(TIMES),
        si_in_ir: |p| value(p, &p.models[0].states[0].bounds.as_ref().unwrap().upper),
        expected: 10.0 * KM,
    },
    Row {
        site: UnitSite::StateNominal,
        written: "state x [km] nominal 3",
        mission: || plain_mission(TIMES),
        si_in_ir: |p| value(p, p.models[0].states[0].nominal.as_ref().unwrap()),
        expected: 3.0 * KM,
    },
    Row {
        site: UnitSite::ControlBound,
        written: "control alpha [deg] in [-10, 20]",
        mission: || plain_mission(TIMES),
        si_in_ir: |p| value(p, &p.models[0].controls[0].bounds.as_ref().unwrap().upper),
        expected: 20.0 * DEG,
    },
    Row {
        site: UnitSite::ModelArgDefault,
        written: "model craft(lift [kN] = 2)",
        mission: || mission("lift [kN] = 2", "", TIMES, ""),
        si_in_ir: |p| value(p, &p.phases[0].args[0]),
        expected: 2.0 * KN,
    },
    Row {
        site: UnitSite::ModelArgument,
        written: "phase climb: craft(lift = 3) with lift [kN]",
        mission: || mission("lift [kN]", "lift = 3", TIMES, ""),
        si_in_ir: |p| value(p, &p.phases[0].args[0]),
        expected: 3.0 * KN,
    },
    Row {
        site: UnitSite::ParamBound,
        written: "param load [t] in [0, 2]",
        mission: || mission("", "", TIMES, "param load [t] in [0, 2] guess 1"),
        si_in_ir: |p| value(p, &p.params[0].bounds.as_ref().unwrap().upper),
        expected: 2.0 * TONNE,
    },
    Row {
        site: UnitSite::ParamGuess,
        written: "param burn [min] in [1 [min], 10 [min]] guess 2",
        mission: || {
            mission(
                "",
                "",
                TIMES,
                "param burn [min] in [1 [min], 10 [min]] guess 2",
            )
        },
        si_in_ir: |p| value(p, p.params[0].guess.as_ref().unwrap()),
        expected: 2.0 * MIN,
    },
    Row {
        site: UnitSite::ParamNominal,
        written: "param span [ft] guess 30 [ft] nominal 10",
        mission: || mission("", "", TIMES, "param span [ft] guess 30 [ft] nominal 10"),
        si_in_ir: |p| value(p, p.params[0].nominal.as_ref().unwrap()),
        expected: 10.0 * FT,
    },
    Row {
        site: UnitSite::PhaseTime,
        written: "end = 129 (seconds)",
        mission: || plain_mission("  end = 129"),
        si_in_ir: |p| time_spec_value(p, &p.phases[0].end, "fixed"),
        expected: 129.0,
    },
    Row {
        site: UnitSite::PhaseTimeBound,
        written: "end in [1, 100] (seconds)",
        mission: || plain_mission("  end in [1, 100] guess 5 [s]"),
        si_in_ir: |p| time_spec_value(p, &p.phases[0].end, "upper"),
        expected: 100.0,
    },
    Row {
        site: UnitSite::PhaseTimeGuess,
        written: "end in [1 [min], 10 [min]] guess 300 (seconds)",
        mission: || plain_mission("  end in [1 [min], 10 [min]] guess 300"),
        si_in_ir: |p| time_spec_value(p, &p.phases[0].end, "guess"),
        expected: 300.0,
    },
    Row {
        site: UnitSite::InitialValue,
        written: "initial { x = 5 } with x [km]",
        mission: || plain_mission("  end in [1, 100] guess 5 [s]\n  initial { x = 5 }"),
        si_in_ir: |p| value(p, &p.phases[0].initial_fixed[0].1),
        expected: 5.0 * KM,
    },
    Row {
        site: UnitSite::Jump,
        written: "jump { m -= 2 } with m [t]",
        mission: || {
            plain_mission(TIMES).replace(
                "minimize climb.end.t",
                "phase coast: craft after climb {\n  end in [1, 100] guess 5 [s]\n  jump { m -= 2 }\n}\nminimize coast.end.t",
            )
        },
        si_in_ir: |p| value(p, &p.phases[1].link.as_ref().unwrap().jumps[0].value),
        expected: 2.0 * TONNE,
    },
    Row {
        site: UnitSite::StateGuess,
        written: "guess { x = 3 } with x [km]",
        mission: || plain_mission("  end in [1, 100] guess 5 [s]\n  guess { x = 3 }"),
        si_in_ir: |p| value(p, &p.phases[0].guesses[0].value),
        expected: 3.0 * KM,
    },
    Row {
        site: UnitSite::ControlGuess,
        written: "guess { alpha = 17 } with alpha [deg]",
        mission: || plain_mission("  end in [1, 100] guess 5 [s]\n  guess { alpha = 17 }"),
        si_in_ir: |p| value(p, &p.phases[0].guesses[0].value),
        expected: 17.0 * DEG,
    },
    Row {
        site: UnitSite::FixedControlValue,
        written: "control alpha: fixed 15 until 5 then linear 4 with alpha [deg]",
        mission: || {
            plain_mission(
                "  end in [10, 100] guess 20 [s]\n  control alpha: fixed 15 until 5 then linear 4",
            )
        },
        si_in_ir: |p| value(p, &p.phases[0].controls[0].fixed[0].value),
        expected: 15.0 * DEG,
    },
    Row {
        site: UnitSite::FixedControlUntil,
        written: "control alpha: fixed 15 until 5 (seconds)",
        mission: || {
            plain_mission(
                "  end in [10, 100] guess 20 [s]\n  control alpha: fixed 15 until 5 then linear 4",
            )
        },
        si_in_ir: |p| value(p, &p.phases[0].controls[0].fixed[0].until),
        expected: 5.0,
    },
    Row {
        site: UnitSite::SettingValue,
        written: "settings { sqp.time_limit = 90 } (seconds)",
        mission: || mission("", "", TIMES, "settings { sqp.time_limit = 90 }"),
        si_in_ir: |p| match p.settings[0].value {
            ir::SettingValue::Number(v) => v,
            ref other => panic!("{other:?}"),
        },
        expected: 90.0,
    },
    Row {
        site: UnitSite::TableAxis,
        written: "table push(h [km]) -> [kN] { 0: 1, 2: 3 }",
        mission: || {
            mission(
                "",
                "",
                TIMES,
                "table push(h [km]) -> [kN] linear { 0: 1, 2: 3 }",
            )
        },
        si_in_ir: |p| p.tables[0].axes[0].values[1],
        expected: 2.0 * KM,
    },
    Row {
        site: UnitSite::TableValue,
        written: "table push(h [km]) -> [kN] { 0: 1, 2: 3 }",
        mission: || {
            mission(
                "",
                "",
                TIMES,
                "table push(h [km]) -> [kN] linear { 0: 1, 2: 3 }",
            )
        },
        si_in_ir: |p| p.tables[0].values[1],
        expected: 3.0 * KN,
    },
];

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn every_row_puts_the_si_value_into_the_ir() {
    for row in ROWS {
        let text = (row.mission)();
        let program = check(&text);
        let got = (row.si_in_ir)(&program);
        assert!(
            close(got, row.expected),
            "{:?} (`{}`): the IR holds {got}, expected {} (SI)",
            row.site,
            row.written,
            row.expected
        );
        // The row exercises its own site: the checker recorded a plain number there (for a
        // table, once per axis and values, with the first number).
        let table = matches!(row.site, UnitSite::TableAxis | UnitSite::TableValue);
        let recorded = program
            .plain_numbers
            .iter()
            .any(|n| n.site == row.site && (table || close(n.si, row.expected)));
        assert!(
            recorded,
            "{:?} (`{}`): no plain number recorded at this site: {:?}",
            row.site, row.written, program.plain_numbers
        );
    }
}

/// The variant names of `pub enum UnitSite { ... }` in `src/ir/mod.rs`.
fn declared_sites() -> BTreeSet<String> {
    let src = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/ir/mod.rs"))
        .expect("src/ir/mod.rs");
    let start = src.find("pub enum UnitSite {").expect("the UnitSite enum");
    let body = &src[start..];
    let body = &body[body.find('{').unwrap() + 1..body.find('}').unwrap()];
    body.lines()
        .map(|l| l.trim().trim_end_matches(','))
        .filter(|l| !l.is_empty() && !l.starts_with("//"))
        .map(str::to_string)
        .collect()
}

/// Every `UnitSite::NAME` written in `src/check/` and its subfolders.
fn sites_used_by_the_checker() -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut dirs = vec![Path::new(env!("CARGO_MANIFEST_DIR")).join("src/check")];
    let mut files = Vec::new();
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).expect("a folder of src/check") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|x| x == "rs") {
                files.push(path);
            }
        }
    }
    for path in files {
        let src = std::fs::read_to_string(&path).expect("a source file");
        for (i, _) in src.match_indices("UnitSite::") {
            let name: String = src[i + "UnitSite::".len()..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            out.insert(name);
        }
    }
    out
}

#[test]
fn every_site_has_a_row() {
    let rows: BTreeSet<String> = ROWS.iter().map(|r| format!("{:?}", r.site)).collect();
    let declared = declared_sites();
    let used = sites_used_by_the_checker();
    assert!(
        declared.len() >= 20,
        "sites read from src/ir/mod.rs: {declared:?}"
    );
    let missing: Vec<_> = declared
        .union(&used)
        .filter(|s| !rows.contains(*s))
        .collect();
    assert!(
        missing.is_empty(),
        "unit sites without a row in ROWS: {missing:?}"
    );
    let unused: Vec<_> = declared.difference(&used).collect();
    assert!(
        unused.is_empty(),
        "sites the checker never names: {unused:?}"
    );
}

#[test]
fn a_number_with_a_unit_is_converted_once() {
    let text = plain_mission(
        "  end in [1, 100] guess 5 [s]\n  initial { x = 5000 [m] }\n  guess { alpha = 0.1 [rad] }",
    );
    let program = check(&text);
    assert!(close(
        value(&program, &program.phases[0].initial_fixed[0].1),
        5000.0
    ));
    assert!(close(
        value(&program, &program.phases[0].guesses[0].value),
        0.1
    ));
}

#[test]
fn ambiguous_numbers_are_errors() {
    let cases = [
        "  end in [1, 100] guess 5 [s]\n  initial { gamma = 2 * 45 }",
        "  end in [1, 100] guess 5 [s]\n  path { alpha <= 15 }",
        "  end in [1, 100] guess 5 [s]\n  final { climb.end.gamma >= 30 }",
        "  end in [1, 100] guess 5 [s]\n  final { gamma in [10, 20] }",
    ];
    for body in cases {
        let text = plain_mission(body);
        let mut session = ocp::Session::from_env();
        let result = session
            .check_source(Path::new("tests/inline.ocp"), &text)
            .map(|m| m.program);
        let diags = result.expect_err(body);
        assert!(
            diags.iter().any(|d| d.code == "E0309"),
            "{body}: {}",
            session.render(&diags)
        );
    }
    // Zero needs no unit, and a unit removes the ambiguity.
    check(&plain_mission(
        "  end in [1, 100] guess 5 [s]\n  path { alpha <= 15 [deg]; alpha >= 0 }",
    ));
}
