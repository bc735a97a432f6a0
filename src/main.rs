//! The `ocp` binary: a thin wrapper over `ocp::cli`, which owns argument parsing and exit codes.

fn main() {
    std::process::exit(ocp::cli::main());
}
