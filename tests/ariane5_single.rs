//! The Ariane 5 single-payload study (issue 8, the seed paper's Tables 6 and 7): the compile
//! summaries of the five missions in `models/ariane5/` are snapshotted (text only), and
//! `single_a` is solved from its own file on its full grid and checked against the paper's
//! Table 7 with the tolerances: status `Converged`, verification passed, payload
//! within 10 % of 14 162 kg, splash-down longitude within 0.1 deg of 54 deg, perigee altitude
//! at stage separation within 150 km of -1 286 km.

use ocp::check::check_file;
use ocp::diag::SourceMap;
use ocp::nlp::Nlp;
use ocp::solve::{solve_mission, SolveConfig};
use ocp::transcribe::{transcribe, IntegratorChoice, TranscribeOptions};
use std::fmt::Write;
use std::path::{Path, PathBuf};

fn library() -> ocp::builtins::BuiltinLibrary {
    ocp::cli::builtin_library(&ocp::cli::options_from_env())
        .expect("the stdlib's coast field loads")
}

fn mission(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models/ariane5")
        .join(format!("{name}.ocp"))
}

fn compile(path: &Path) -> ocp::ir::Program {
    let mut sources = SourceMap::new();
    match check_file(path, &ocp::cli::options_from_env(), &mut sources) {
        Ok(p) => p,
        Err(d) => panic!(
            "{} does not check:\n{}",
            path.display(),
            ocp::diag::render_plain(&sources, &d)
        ),
    }
}

/// The compile summary (as `tests/missions.rs`): the checker's one-line summary, each phase's
/// model, link and node count, the solve steps with the constraints they leave out, and the
/// size of the full NLP (every constraint in).
fn compile_summary(path: &Path) -> String {
    let program = compile(path);
    let mut text = String::new();
    let _ = writeln!(text, "compile: {}", ocp::cli::summary(&program));
    let (nlp, _) = transcribe(
        &program,
        &library(),
        &TranscribeOptions::default(),
        &IntegratorChoice::default(),
    )
    .unwrap_or_else(|d| panic!("{} does not transcribe: {}", path.display(), d.message));
    for p in &nlp.plan().phases {
        let phase = &program.phases[p.phase];
        let link = phase.link.as_ref().map_or(String::new(), |l| {
            let kind = match l.kind {
                ocp::ir::LinkKind::After => "after",
                ocp::ir::LinkKind::Branch => "branch from",
            };
            format!(" {kind} {}", program.phases[l.predecessor].name)
        });
        let _ = writeln!(
            text,
            "phase {}: {}{link}, {} nodes",
            p.name,
            p.model,
            p.node_tau.len()
        );
    }
    for step in &program.solve_steps {
        let _ = writeln!(text, "step {} without {:?}", step.name, step.without);
    }
    let _ = writeln!(
        text,
        "nlp: {} variables, {} constraints, {} Jacobian nonzeros, {} Hessian blocks",
        nlp.n_vars(),
        nlp.n_cons(),
        nlp.jacobian_pattern().nnz(),
        nlp.hessian_blocks().len()
    );
    text
}

#[test]
fn compile_summaries_of_the_five_single_payload_missions() {
    for name in [
        "single_free",
        "single_a",
        "single_b",
        "single_c",
        "single_d",
    ] {
        insta::assert_snapshot!(format!("ariane5_{name}"), compile_summary(&mission(name)));
    }
}

fn output(outputs: &[(String, f64, String)], name: &str) -> f64 {
    outputs
        .iter()
        .find(|(n, _, _)| n == name)
        .map(|(_, v, _)| *v)
        .unwrap_or_else(|| panic!("output `{name}` missing"))
}

#[test]
fn single_a_converges_from_its_file_near_the_papers_table_7() {
    let path = mission("single_a");
    let program = compile(&path);
    let library = library();
    let config = SolveConfig::from_program(&program).expect("the mission's settings are valid");
    let outcome = solve_mission(&program, &library, &config, None, &mut std::io::sink())
        .unwrap_or_else(|d| panic!("single_a does not transcribe: {}", d.message));
    assert_eq!(
        outcome.result.status,
        ocp::sqp::SqpStatus::Converged,
        "last step's status"
    );
    assert!(
        outcome.verification.passed,
        "verification: {}",
        outcome.verification.message
    );
    // Paper, Table 7, case a.
    let payload = output(&outcome.outputs, "payload_kg");
    assert!(
        (payload - 14162.0).abs() <= 0.10 * 14162.0,
        "payload {payload} kg against the paper's 14 162 kg"
    );
    let lon = output(&outcome.outputs, "splash_lon_deg");
    assert!(
        (lon - 54.0).abs() <= 0.1,
        "splash-down longitude {lon} deg against 54 deg"
    );
    let perigee = output(&outcome.outputs, "sep_perigee_km");
    assert!(
        (perigee + 1286.0).abs() <= 150.0,
        "perigee altitude at separation {perigee} km against the paper's -1 286 km"
    );
    // The splash-down point must be at sea (the coast distance is positive at sea).
    assert!(output(&outcome.outputs, "splash_coast_km") > 0.0);
}
