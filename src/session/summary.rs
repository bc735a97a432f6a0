//! The summaries of a mission as text for people and snapshot tests: the checker's one-line
//! summary (`ocp check`), and the compile summary: each phase's model, link and node count,
//! the solve steps with the constraints they leave out, and the size of the transcribed NLP
//! (every constraint in).
//!
//! Reads the checked program and its transcription only; it solves nothing and must not
//! print numbers that depend on a solve (those belong to the solve summary).

use crate::ir::{LinkKind, Program, Sense};
use crate::nlp::Nlp;
use crate::transcribe::Shooting;
use std::fmt::Write;

/// The summary, one fact per line; `tests/missions.rs` and the Ariane tests snapshot it.
pub fn compile_summary(program: &Program, nlp: &Shooting) -> String {
    let mut text = String::new();
    let _ = writeln!(text, "compile: {}", program_summary(program));
    for p in &nlp.plan().phases {
        let phase = &program.phases[p.phase];
        let link = phase.link.as_ref().map_or(String::new(), |l| {
            let kind = match l.kind {
                LinkKind::After => "after",
                LinkKind::Branch => "branch from",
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

/// A one-line summary of a checked program.
pub fn program_summary(program: &Program) -> String {
    let plural = |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
    let intervals: usize = program
        .phases
        .iter()
        .map(|p| p.nodes.points.len() - 1)
        .sum();
    let mut parts = vec![
        plural(program.models.len(), "model"),
        plural(program.phases.len(), "phase"),
    ];
    if !program.phases.is_empty() {
        parts.push(plural(intervals, "shooting interval"));
    }
    parts.push(plural(program.params.len(), "parameter"));
    let n_constraints: usize = program.constraints.len()
        + program
            .phases
            .iter()
            .map(|p| {
                p.events.iter().map(|e| e.constraints.len()).sum::<usize>()
                    + p.path.len()
                    + p.node_bounds.len()
            })
            .sum::<usize>();
    parts.push(plural(n_constraints, "constraint"));
    if let Some(o) = &program.objective {
        parts.push(match o.sense {
            Sense::Minimize => "minimize".into(),
            Sense::Maximize => "maximize".into(),
        });
    }
    if !program.outputs.is_empty() {
        parts.push(plural(program.outputs.len(), "output"));
    }
    parts.join(", ")
}
