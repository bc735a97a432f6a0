//! The model tape: a model's right-hand side `der x = f(t, x, u, args, params)` with the model
//! arguments as inputs, so that one tape serves every phase flying the model (the caller
//! evaluates the phase's argument expressions). Does not know phases; `point.rs` inlines the
//! arguments instead.

use super::context::{missing, Layout, Lowerer, Place};
use super::ModelInputs;
use crate::builtins::BuiltinLibrary;
use crate::diag::Diagnostic;
use crate::ir::{ModelId, Program};
use crate::tape::{Function, Graph};

/// The right-hand side `der x = f(t, x, u, args, params)` of `model` as a tape, with its input
/// layout. Outputs are named `der_<state>`.
pub fn lower_model_rhs(
    program: &Program,
    model_id: ModelId,
    library: &BuiltinLibrary,
) -> Result<(Function, ModelInputs), Diagnostic> {
    let model = program
        .models
        .get(model_id)
        .ok_or_else(|| missing(format!("model index {model_id}")))?;
    let layout = ModelInputs {
        n_states: model.states.len(),
        n_controls: model.controls.len(),
        n_args: model.args.len(),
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
    for (i, a) in model.args.iter().enumerate() {
        graph.named_input(layout.arg(i), &a.name);
    }
    for (i, p) in program.params.iter().enumerate() {
        graph.named_input(layout.param(i), &p.name);
    }
    let mut lowerer = Lowerer::new(program, library, graph, Layout::Model(layout));
    let mut outputs = Vec::with_capacity(model.ders.len());
    for der in &model.ders {
        outputs.push(lowerer.lower(der, Place::Model(model_id))?);
    }
    let names: Vec<String> = model
        .states
        .iter()
        .map(|s| format!("der_{}", s.name))
        .collect();
    let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
    Ok((lowerer.compile(&outputs, &name_refs)?, layout))
}
