//! The mission tape: everything evaluated at phase end points or across phases (the objective,
//! mission constraints, outputs, event constraints, jump values, initial values) as one tape
//! whose inputs, created on first use, are parameters and phase quantities ([`MissionInput`]).
//!
//! Which expressions go in, in which order, is the caller's choice ([`MissionItem`]); this
//! file only gives each item its place and collects the integrands of `P.integral(e)` for the
//! caller to integrate (it does not lower them: they are phase point functions).

use super::context::{missing, Layout, Lowerer, MissionInputs, Place};
use super::{MissionItem, MissionTape};
use crate::builtins::BuiltinLibrary;
use crate::diag::Diagnostic;
use crate::ir::Program;
use crate::tape::Graph;

/// The items as one tape, output k being `items[k].expr` named `items[k].name`.
pub fn lower_mission(
    program: &Program,
    items: &[MissionItem],
    library: &BuiltinLibrary,
) -> Result<MissionTape, Diagnostic> {
    let mut lowerer = Lowerer::new(
        program,
        library,
        Graph::new(0),
        Layout::Mission(MissionInputs::default()),
    );
    let mut outputs = Vec::with_capacity(items.len());
    for item in items {
        let place = match item.at {
            None => Place::Mission,
            Some((phase, tau)) => {
                if phase >= program.phases.len() {
                    return Err(missing(format!(
                        "phase index {phase} of item `{}`",
                        item.name
                    )));
                }
                if !(0.0..=1.0).contains(&tau) {
                    return Err(missing(format!(
                        "normalised time {tau} (outside [0, 1]) of item `{}`",
                        item.name
                    )));
                }
                Place::PhaseAt(phase, tau)
            }
        };
        outputs.push(lowerer.lower(item.expr, place)?);
    }
    let names: Vec<&str> = items.iter().map(|i| i.name.as_str()).collect();
    let tape = lowerer.compile(&outputs, &names)?;
    let Layout::Mission(inputs) = lowerer.layout else {
        return Err(missing("the mission inputs".into()));
    };
    Ok(MissionTape {
        tape,
        inputs: inputs.inputs,
        integrands: inputs.integrands,
    })
}
