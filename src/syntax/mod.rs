//! Parsing: `.ocp` text → AST (`ast`), with syntax diagnostics (E01xx) built from pest's
//! error positions and the nesting guard (E0906) that runs before pest.
//!
//! Owns the pest binding of `grammar/ocp.pest`, the Pratt parsing of operators and the
//! rendering of pest's expectations in the user's words. Knows nothing of names, units or
//! dimensions: those are `check`'s job.

pub mod ast;
mod build;
mod depth;
mod errors;
mod hints;

pub use depth::MAX_NESTING;

use crate::diag::{Diagnostics, FileId};
use pest::Parser;

/// The pest parser generated from `grammar/ocp.pest`.
#[derive(pest_derive::Parser)]
#[grammar = "../grammar/ocp.pest"]
pub struct OcpParser;

/// Parses one file. On a syntax error the AST holds what could be built (possibly nothing)
/// and the diagnostics say why; callers check `diagnostics` for errors.
pub fn parse_file(file: FileId, text: &str) -> (ast::File, Diagnostics) {
    if let Some(diag) = depth::check_nesting(file, text) {
        return (ast::File::default(), vec![diag]);
    }
    match OcpParser::parse(Rule::file, text) {
        Ok(mut pairs) => {
            let builder = build::Builder::new(file);
            let ast = match pairs.next() {
                Some(file_pair) => builder.file(file_pair),
                None => ast::File::default(),
            };
            (ast, builder.into_diagnostics())
        }
        Err(error) => (
            ast::File::default(),
            vec![errors::from_pest(file, text, &error)],
        ),
    }
}
