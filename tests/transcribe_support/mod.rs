//! Shared by the transcription tests (`transcribe_nlp.rs`, `transcribe_branch.rs`): loading
//! and transcribing a mission of `models/`, the check of the NLP Jacobian and objective
//! gradient against central finite differences (`common_fd`) with frozen step sequences, the Hessian block
//! structure and the labels of every variable and row.
// Each test binary uses a subset.
#![allow(dead_code)]

#[path = "../common_fd/mod.rs"]
pub mod common_fd;

use common_fd::{check_columns, Tolerance};
use ocp::builtins::BuiltinLibrary;
use ocp::ir::Program;
use ocp::nlp::Nlp;
use ocp::transcribe::{transcribe, IntegratorChoice, Shooting, TranscribeOptions};
use std::ops::Range;
use std::path::Path;

pub fn library() -> BuiltinLibrary {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib/data/coast_field.bin");
    let bytes = std::fs::read(path).expect("the coast field ships in stdlib/data");
    BuiltinLibrary::new(Some(&bytes)).expect("the shipped field decodes")
}

/// The checked program of `path` (relative to the crate root).
pub fn program(path: &str) -> Program {
    let mut session = ocp::Session::new(ocp::FsWorld::default());
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    match session.check(&root).map(|m| m.program) {
        Ok(p) => p,
        Err(d) => panic!("{path} does not check: {d:?}"),
    }
}

/// The NLP of `program` at its simulated guess, with the default integrator.
pub fn shooting_of(program: &Program, separable: bool) -> Shooting {
    let options = TranscribeOptions {
        separable,
        ..TranscribeOptions::default()
    };
    match transcribe(program, &library(), &options, &IntegratorChoice::default()) {
        Ok((s, _)) => s,
        Err(d) => panic!("the mission does not transcribe: {d:?}"),
    }
}

pub fn shooting(path: &str, separable: bool) -> Shooting {
    shooting_of(&program(path), separable)
}

/// Largest relative disagreement between the analytic Jacobian (and gradient) and central
/// differences (`common_fd`, steps relative to each variable's nominal value), with frozen
/// steps, at the guess. Panics naming the row and variable of the first derivative that
/// agrees at no step.
pub fn derivative_error(nlp: &mut Shooting) -> f64 {
    let x0 = nlp.initial_point();
    nlp.freeze_steps(&x0).expect("the guess evaluates");
    let (n, m) = (nlp.n_vars(), nlp.n_cons());
    let pattern = nlp.jacobian_pattern().clone();
    let mut grad = vec![0.0; n];
    let mut jac = vec![0.0; pattern.nnz()];
    nlp.eval_derivatives(&x0, &mut grad, &mut jac)
        .expect("derivatives at the guess");
    let mut g0 = vec![0.0; m];
    nlp.eval_functions(&x0, &mut g0)
        .expect("the guess evaluates");
    // Rows 0..m are the constraints, row m the objective. A continuity row is a difference of
    // two states of the size of its nominal value.
    let mut size: Vec<f64> = nlp
        .con_nominal()
        .iter()
        .zip(&g0)
        .map(|(n, g)| n.unwrap_or(0.0).max(g.abs()))
        .collect();
    size.push(0.0);
    let scale: Vec<f64> = nlp
        .var_nominal()
        .iter()
        .zip(&x0)
        .map(|(n, x)| n.max(x.abs()))
        .collect();
    let tolerance = Tolerance {
        fail: 1e-5,
        enough: 1e-6,
        roundoff: 1e-12,
    };
    let exact = |v: usize, column: &mut [f64]| {
        column.fill(0.0);
        for k in pattern.col_ptr[v]..pattern.col_ptr[v + 1] {
            column[pattern.row_idx[k]] = jac[k];
        }
        column[m] = grad[v];
    };
    let result = check_columns(&x0, &scale, &size, tolerance, exact, |x, values| {
        values[m] = nlp
            .eval_functions(x, &mut values[..m])
            .expect("perturbed point evaluates");
    });
    match result {
        Ok(worst) => worst,
        Err(e) => {
            let (labels, vl) = (nlp.con_labels(), nlp.var_labels());
            let (r, v) = (e.row, e.column);
            let what = if r == m {
                "objective".to_string()
            } else {
                format!(
                    "row {r} ({} / {} node {:?})",
                    labels[r].phase, labels[r].name, labels[r].node
                )
            };
            panic!(
                "d {what} / d var {v} ({} {} node {:?}): analytic {}, finite differences {}",
                vl[v].phase, vl[v].name, vl[v].node, e.exact, e.fd
            );
        }
    }
}

pub fn block_of(blocks: &[Range<usize>], v: usize) -> usize {
    blocks
        .iter()
        .position(|b| b.contains(&v))
        .expect("every variable is in a block")
}

/// Every nonlinear function (a group's integration and points, the mission tape) reads the
/// variables of one block, and the blocks partition the variables in order.
pub fn check_block_structure(nlp: &Shooting) {
    let blocks = nlp.hessian_blocks();
    let mut end = 0;
    for b in &blocks {
        assert_eq!(b.start, end, "blocks are contiguous and ordered");
        end = b.end;
    }
    assert_eq!(end, nlp.n_vars());
    let plan = nlp.plan();
    for g in &plan.groups {
        let p = &plan.phases[g.plan];
        let mut vars: Vec<usize> = (g.x_var..g.x_var + p.n_states).collect();
        for a in &g.params {
            vars.extend(a.terms.iter().map(|t| t.0));
        }
        let b0 = block_of(&blocks, vars[0]);
        for &v in &vars {
            assert_eq!(
                block_of(&blocks, v),
                b0,
                "phase {} node {}: variable {v} outside its block",
                p.name,
                g.node
            );
        }
    }
    let mission: Vec<usize> = plan
        .mission
        .input_affine
        .iter()
        .flat_map(|a| a.terms.iter().map(|t| t.0))
        .collect();
    if let Some(&first) = mission.first() {
        let b0 = block_of(&blocks, first);
        assert!(
            mission.iter().all(|&v| block_of(&blocks, v) == b0),
            "the mission tape reads one block"
        );
    }
}

/// Every variable and row has a name; every row points at source, except the rows the
/// transcription makes itself (copies, integral ties, duration signs).
pub fn check_labels(nlp: &Shooting) {
    for (i, l) in nlp.var_labels().iter().enumerate() {
        assert!(!l.name.is_empty(), "variable {i} has no label");
    }
    for (i, l) in nlp.con_labels().iter().enumerate() {
        assert!(!l.name.is_empty(), "row {i} has no label");
        assert!(
            l.span.is_some()
                || l.name.contains("copy")
                || l.name.contains("integral")
                || l.name.contains("duration"),
            "row {i} ({}) has no source span",
            l.name
        );
    }
}

/// The derivative, block and label checks, separable and not.
pub fn check_mission(path: &str) {
    let program = program(path);
    for separable in [true, false] {
        let mut nlp = shooting_of(&program, separable);
        let worst = derivative_error(&mut nlp);
        eprintln!(
            "{path} separable={separable}: {} vars, {} rows, {} nonzeros, {} blocks, worst {worst:e}",
            nlp.n_vars(),
            nlp.n_cons(),
            nlp.jacobian_pattern().nnz(),
            nlp.hessian_blocks().len()
        );
        assert!(worst < 1e-5, "{path}: worst derivative error {worst:e}");
        check_labels(&nlp);
        if separable {
            check_block_structure(&nlp);
        } else {
            assert_eq!(nlp.hessian_blocks().len(), 1);
        }
    }
}
