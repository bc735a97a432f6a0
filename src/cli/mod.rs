//! Command-line interface: argument parsing (clap derive), reading files, rendering
//! diagnostics, exit codes. The only module that touches the terminal.

/// Runs the CLI and returns the process exit code.
pub fn main() -> i32 {
    eprintln!("ocp: the command line is being built (see issue 2)");
    2
}
