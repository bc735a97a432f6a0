//! Phase point tapes: functions of one point of a phase, `f(t, states, controls, params)`, with
//! the model's arguments inlined from the phase's argument expressions. The transcription uses
//! them for the phase's right-hand side (the model's `der`s, then the integrands of the phase's
//! integrals), path constraints, node bounds and guess laws. Phase values (`P.end.x`),
//! durations and integrals have no value at a single point and are errors here (E1003).

use super::context::{missing, Layout, Lowerer, Place};
use super::PointInputs;
use crate::builtins::BuiltinLibrary;
use crate::diag::Diagnostic;
use crate::ir::{self, PhaseId, Program};
use crate::tape::{Function, Graph};

/// `exprs` (in the context of the phase's model: `Local::State`, `Control`, `ModelLet`, `Arg`
/// index that model; `t` is the point's absolute time) as one tape with the inputs of
/// [`PointInputs`] and one output per expression, named by `names`.
pub fn lower_phase_functions(
    program: &Program,
    phase: PhaseId,
    exprs: &[&ir::Expr],
    names: &[&str],
    library: &BuiltinLibrary,
) -> Result<(Function, PointInputs), Diagnostic> {
    let ph = program
        .phases
        .get(phase)
        .ok_or_else(|| missing(format!("phase index {phase}")))?;
    let model = program
        .models
        .get(ph.model)
        .ok_or_else(|| missing(format!("model index {} of phase `{}`", ph.model, ph.name)))?;
    if names.len() != exprs.len() {
        return Err(Diagnostic::error(
            "E1002",
            format!(
                "internal lowering error: {} expressions of phase `{}` but {} names",
                exprs.len(),
                ph.name,
                names.len()
            ),
        ));
    }
    let layout = PointInputs {
        n_states: model.states.len(),
        n_controls: model.controls.len(),
        n_params: program.params.len(),
    };
    let mut graph = Graph::new(layout.len());
    graph.named_input(layout.time(), "t");
    for (i, s) in model.states.iter().enumerate() {
        graph.named_input(layout.state(i), &s.name);
    }
    for (i, c) in model.controls.iter().enumerate() {
        graph.named_input(layout.control(i), &c.name);
    }
    for (i, p) in program.params.iter().enumerate() {
        graph.named_input(layout.param(i), &p.name);
    }
    let mut lowerer = Lowerer::new(program, library, graph, Layout::Point(layout));
    let mut outputs = Vec::with_capacity(exprs.len());
    for e in exprs {
        outputs.push(lowerer.lower(e, Place::Point(phase))?);
    }
    Ok((lowerer.compile(&outputs, names)?, layout))
}
