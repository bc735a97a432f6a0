//! Reading input files: the checks that turn a path (read through the `World`) into source
//! text or a clear E09xx diagnostic (missing, directory, empty, binary, non-UTF-8, too large).

use crate::diag::{Diagnostic, Span};
use crate::world::{ReadError, World, MAX_FILE_BYTES};
use std::path::Path;

/// Reads a file through the world. `at` is where the file was named (an import), or `DUMMY`
/// for a file named on the command line.
pub fn read(world: &dyn World, path: &Path, at: Span) -> Result<String, Diagnostic> {
    let shown = path.display();
    let bytes = match world.read(path) {
        Ok(bytes) => bytes,
        Err(ReadError::NotFound) => {
            let d = located(
                Diagnostic::error("E0904", format!("cannot find file `{shown}`")),
                at,
                "no such file",
            );
            return Err(match similar_file(world, path) {
                    Some(name) => d.with_help(format!("did you mean `{name}`? (a file in the same folder)")),
                    None => d.with_help("check the path; relative imports are resolved from the importing file's folder"),
                });
        }
        Err(ReadError::Directory) => {
            return Err(located(
                Diagnostic::error("E0905", format!("`{shown}` is a directory, not a file")),
                at,
                "a directory",
            )
            .with_help("name a `.ocp` file"))
        }
        Err(ReadError::TooLarge(len)) => {
            return Err(located(
                Diagnostic::error("E0907", format!("`{shown}` is too large ({len} bytes)")),
                at,
                "too large",
            )
            .with_note(format!("the limit is {MAX_FILE_BYTES} bytes")))
        }
        Err(ReadError::Io(e)) => {
            return Err(located(
                Diagnostic::error("E0904", format!("cannot read `{shown}`: {e}")),
                at,
                "cannot be read",
            ))
        }
    };
    decode(&shown.to_string(), bytes, at)
}

/// Checks that bytes are non-empty UTF-8 text.
pub fn decode(shown: &str, bytes: Vec<u8>, at: Span) -> Result<String, Diagnostic> {
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(located(
            Diagnostic::error("E0907", format!("`{shown}` is too large")),
            at,
            "too large",
        ));
    }
    if bytes.contains(&0) {
        let offset = bytes.iter().position(|b| *b == 0).unwrap_or(0);
        return Err(located(
            Diagnostic::error(
                "E0902",
                format!("`{shown}` is a binary file, not `.ocp` text"),
            ),
            at,
            "binary file",
        )
        .with_note(format!("a NUL byte is at offset {offset}")));
    }
    let text = match String::from_utf8(bytes) {
        Ok(t) => t,
        Err(e) => {
            let offset = e.utf8_error().valid_up_to();
            return Err(located(
                Diagnostic::error("E0903", format!("`{shown}` is not valid UTF-8")),
                at,
                "not UTF-8",
            )
            .with_note(format!("the first invalid byte is at offset {offset}"))
            .with_help("save the file as UTF-8"));
        }
    };
    if text.trim().is_empty() {
        return Err(located(
            Diagnostic::error("E0901", format!("`{shown}` is empty")),
            at,
            "empty file",
        )
        .with_help(
            "a mission needs at least one item, e.g. `param x in [0, 1]` and `minimize x`",
        ));
    }
    Ok(text)
}

fn located(diag: Diagnostic, at: Span, label: &str) -> Diagnostic {
    if at.is_dummy() {
        diag
    } else {
        diag.with_primary(at, label)
    }
}

/// A file beside the missing `path` whose name is close to its name (`dual_gto_comon.ocp` →
/// `dual_gto_common.ocp`).
fn similar_file(world: &dyn World, path: &Path) -> Option<String> {
    let name = path.file_name()?.to_str()?;
    let names = world.file_names(path.parent()?);
    crate::diag::suggest::closest(name, names.iter().map(String::as_str)).map(str::to_string)
}
