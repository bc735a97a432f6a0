//! The readable printout of a compiled tape (`impl Display for Tape`; a `Function`
//! prints its tape), stable for snapshot
//! tests: one line per slot (`%3 = mul %0 %1`), constants in shortest round-trip form (they
//! read back exactly), tables and builtins by name, then the outputs.

use super::data::Tape;
use super::op::format_number;
use std::fmt;

impl fmt::Display for Tape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "tape: {} inputs, {} constants, {} instructions, {} outputs",
            self.n_inputs,
            self.constants.len(),
            self.instrs.len(),
            self.outputs.len()
        )?;
        for i in 0..self.n_inputs {
            match &self.input_names[i] {
                Some(name) => writeln!(f, "%{i} = input {i} ({name})")?,
                None => writeln!(f, "%{i} = input {i}")?,
            }
        }
        for (k, &c) in self.constants.iter().enumerate() {
            writeln!(f, "%{} = const {}", self.n_inputs + k, format_number(c))?;
        }
        for instr in &self.instrs {
            write!(f, "%{} = {}", instr.out, self.op_name(instr.op))?;
            for a in self.args_of(instr) {
                write!(f, " %{a}")?;
            }
            writeln!(f)?;
        }
        for (m, &s) in self.outputs.iter().enumerate() {
            match &self.output_names[m] {
                Some(name) => writeln!(f, "out {m} ({name}) = %{s}")?,
                None => writeln!(f, "out {m} = %{s}")?,
            }
        }
        Ok(())
    }
}
