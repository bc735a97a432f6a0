//! The `ocp` binary: the command line (`cli`, private to the binary) over the library's
//! `Session`.

mod cli;

fn main() {
    std::process::exit(cli::main());
}
